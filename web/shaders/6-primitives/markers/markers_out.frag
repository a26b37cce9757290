// @include common/histopyramid/histopyramid.glsl
// @include 6-primitives/markers/markers.glsl
// Pass "markers.out": the compact marker list, one fragment per marker, found by a
// HistoPyramid traversal of markers.decode's mask (in its layout's order: markers.js sorts
// the list back into quad order). A code read with
// rotation r (the grid turned r quarter turns counter-clockwise, as OpenCV's bytesList holds
// it) has the marker's own top-left at the quad's corner (4 − r) mod 4: the corners are
// turned so the first is the marker's top-left, clockwise on screen (OpenCV's order).
// Out: corners (x0, y0, x1, y1), (x2, y2, x3, y3) and (id, hamming, quad index, rotation).
uniform isampler2D u_base;
uniform isampler2D u_code;
uniform int u_maxMarkers;
layout(location = 0) out vec4 o_c01;
layout(location = 1) out vec4 o_c23;
layout(location = 2) out ivec4 o_marker;

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  int k = o.y * u_outWidth + o.x;
  o_c01 = o_c23 = vec4(0.0);
  o_marker = ivec4(-1);
  if (k >= min(pyramidTotal(), u_maxMarkers)) return;
  int rest;
  ivec2 p = pyramidFind(k, rest);
  ivec4 code = texelFetch(u_code, p, 0);
  int index = decodeIndex(p);
  vec2 c[4];
  quadCorners(quadTexel(index), c);
  int first = (4 - code.y) & 3;
  o_c01 = vec4(c[first], c[(first + 1) & 3]);
  o_c23 = vec4(c[(first + 2) & 3], c[(first + 3) & 3]);
  o_marker = ivec4(code.x, code.z, index, code.y);
}
