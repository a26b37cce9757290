// @include common/histopyramid/histopyramid.glsl
// @include 6-primitives/primitives.glsl
// Pass "parallel.out": the compact list of parallel pairs, one fragment per pair, found by a
// HistoPyramid traversal of parallel.mutual's mask.
// Out: (i, j, opposite, side), (distance, overlap, deviation°, 0), measured along i's line.
uniform isampler2D u_base;  // the list's HistoPyramid base: one or two bits per pixel
uniform isampler2D u_partners;
uniform int u_maxParallel;
layout(location = 0) out ivec4 o_ids;
layout(location = 1) out vec4 o_info;

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  int q = o.y * u_outWidth + o.x;
  o_ids = ivec4(-1);
  o_info = vec4(0.0);
  if (q >= min(pyramidTotal(), u_maxParallel)) return;
  int rest;
  ivec2 p = pyramidFind(q, rest);
  int m = texelFetch(u_base, p, 0).r;
  int side = m == 3 ? rest : (m == 1 ? 0 : 1);
  int i = p.y * u_outWidth + p.x;
  ivec4 partner = texelFetch(u_partners, p, 0);
  int j = side == 0 ? partner.x : partner.y;
  bool opposite;
  float deviation = parallelDeviation(segmentShape(i).y, segmentShape(j).y, opposite);
  vec2 g = pairGeometry(i, j);
  o_ids = ivec4(i, j, opposite ? 1 : 0, side);
  o_info = vec4(g, deviation, 0.0);
}
