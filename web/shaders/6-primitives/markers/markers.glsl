// Included by the marker pass: the quad
// list of quads.out (u_c01, u_c23: corners clockwise on screen from the top-left-most; u_ids:
// its four sides, -1 past the list's end), u_outWidth wide, and the homography of a quad.
uniform sampler2D u_c01;
uniform sampler2D u_c23;
uniform isampler2D u_ids;
uniform int u_outWidth;
uniform int u_decodeRows;  // rows of markers.decode's target (even)

// markers.decode runs in its own layout, not the quad list's: quad k sits at texel
// (2 (g / P) + (k & 1), 2 (g % P) + (k >> 1 & 1)) for its group g = k / 4 of four, P = u_decodeRows
// / 2 row pairs. A software rasteriser shades 2 × 2 texels together and deals row pairs out
// to its threads: four consecutive quads fill one such block (in the quad list's rows, the
// half of each block in the empty row below idled), and consecutive blocks go to different
// threads (in the quad list, a frame's few dozen quads all lie in row 0). The quad-list
// index of decode texel p:
int decodeIndex(ivec2 p) {
  int pairs = u_decodeRows >> 1;
  return (((p.x >> 1) * pairs + (p.y >> 1)) << 2) + ((p.y & 1) << 1) + (p.x & 1);
}

// The quad list's texel of quad-list index k.
ivec2 quadTexel(int k) {
  return ivec2(k % u_outWidth, k / u_outWidth);
}

// The homography that takes the unit square's (0,0), (1,0), (1,1), (0,1) to corners c[0..3]
// (Heckbert's square-to-quad closed form; affine quads give g = h = 0). Applied by warp().
mat3 squareToQuad(vec2 c[4]) {
  vec2 d1 = c[1] - c[2];
  vec2 d2 = c[3] - c[2];
  vec2 d3 = c[0] - c[1] + c[2] - c[3];
  float den = d1.x * d2.y - d2.x * d1.y;
  float g = (d3.x * d2.y - d2.x * d3.y) / den;
  float h = (d1.x * d3.y - d3.x * d1.y) / den;
  // columns: (a, d, g), (b, e, h), (c, f, 1)
  return mat3(vec3(c[1].x - c[0].x + g * c[1].x, c[1].y - c[0].y + g * c[1].y, g),
              vec3(c[3].x - c[0].x + h * c[3].x, c[3].y - c[0].y + h * c[3].y, h),
              vec3(c[0], 1.0));
}

vec2 warp(mat3 H, vec2 uv) {
  vec3 p = H * vec3(uv, 1.0);
  return p.xy / p.z;
}

void quadCorners(ivec2 t, out vec2 c[4]) {
  vec4 a = texelFetch(u_c01, t, 0);
  vec4 b = texelFetch(u_c23, t, 0);
  c[0] = a.xy;
  c[1] = a.zw;
  c[2] = b.xy;
  c[3] = b.zw;
}
