// The line atom test and its geometry,
// shared by "atoms" (the mask, at every pixel) and "gather" (each atom's bin and sub-pixel
// offset, once per node of the dense list: the costly part runs on atoms only). Reads
// gradient.y's four-pixel texels (packed.glsl). Integer decisions: every GPU and the NumPy
// reference agree.
// @include common/packed.glsl
uniform isampler2D u_gradient;
uniform int u_width;          // the image width in pixels

const int TAN_22_5 = 13573;   // round(tan(22.5°)·2^15)
const int TAN_67_5 = 79109;   // round(tan(67.5°)·2^15)
const int ORIENTATION_RADIUS = 1;  // Window3 below holds exactly this 3×3 window
const int ORIENTATION_ROW_SHIFT = 2;  // each row's sum of 3 rounded by 1/4 …
const int ORIENTATION_SHIFT = 3;  // … and the column's sum of them by 1/8: 1/32 in all

// (gx, gy, |g|²) of a gradient g.
ivec3 withMagnitude(ivec2 g) {
  return ivec3(g, g.x * g.x + g.y * g.y);
}

// The neighbour offset across the edge: the gradient quantised to 4 directions by integer
// tangent tests.
ivec2 acrossEdge(ivec3 g) {
  int ax = abs(g.x), ay = abs(g.y);
  bool horizontal = ay * 32768 <= TAN_22_5 * ax;
  bool vertical = ay * 32768 >= TAN_67_5 * ax;
  return ivec2(vertical ? 0 : 1, horizontal ? 0 : (vertical ? 1 : (g.x * g.y > 0 ? 1 : -1)));
}

// acrossEdge's cases for four pixels at once (atoms.frag): d = (0, 1) where `vertical`, else
// (1, 0) where `horizontal`, else (1, 1) where `rising`, else (1, -1). (Both tests hold only
// for g = 0.)
void acrossEdge4(ivec4 gx, ivec4 gy, out bvec4 horizontal, out bvec4 vertical,
                 out bvec4 rising) {
  ivec4 ax = abs(gx), ay = abs(gy);
  horizontal = lessThanEqual(ay * 32768, TAN_22_5 * ax);
  vertical = greaterThanEqual(ay * 32768, TAN_67_5 * ax);
  rising = greaterThan(gx * gy, ivec4(0));
}

// The six gradient texels around p: rows p.y - 1 .. p.y + 1 (clamped to the image), each the
// texel of column p.x - 1 and the next one (clamped to the texture): every pixel of p's 3×3
// window, clamped to the image, lies in them.
struct Window3 {
  ivec4 a0, b0, a1, b1, a2, b2;  // row p.y + dy + 1: (texel tx, texel tx + 1)
  int tx;  // the first texel's column, unclamped: (p.x - 1) >> 2
};

Window3 window3(ivec2 p) {
  Window3 w;
  w.tx = (p.x - ORIENTATION_RADIUS) >> 2;  // floor, also for -1 and -2
  int last = textureSize(u_gradient, 0).x - 1;
  int x0 = clamp(w.tx, 0, last), x1 = clamp(w.tx + 1, 0, last);
  int y1 = textureSize(u_gradient, 0).y - 1;
  int ym = max(p.y - 1, 0), yp = min(p.y + 1, y1);
  w.a0 = texelFetch(u_gradient, ivec2(x0, ym), 0);
  w.b0 = texelFetch(u_gradient, ivec2(x1, ym), 0);
  w.a1 = texelFetch(u_gradient, ivec2(x0, p.y), 0);
  w.b1 = texelFetch(u_gradient, ivec2(x1, p.y), 0);
  w.a2 = texelFetch(u_gradient, ivec2(x0, yp), 0);
  w.b2 = texelFetch(u_gradient, ivec2(x1, yp), 0);
  return w;
}

// (gx, gy, |g|²) of pixel clamp(p + o) (|o| ≤ 1 per axis; clamped to the image), from the
// window. Row o.y's texels are those of the clamped row; the clamped column lies in texel tx or
// tx + 1.
ivec3 windowMagnitude(Window3 w, ivec2 p, ivec2 o) {
  int cx = clamp(p.x + o.x, 0, u_width - 1);
  bool first = cx < w.tx * 4 + 4;  // cx >> 2 == w.tx, as cx ≥ 4·w.tx (no shift: packed.glsl)
  ivec4 t = o.y < 0 ? (first ? w.a0 : w.b0) : (o.y == 0 ? (first ? w.a1 : w.b1)
                                                         : (first ? w.a2 : w.b2));
  return withMagnitude(unpack2(laneOf(t, cx & 3)));
}

// One row of the orientation sum: the pixels of the row's two texels that lie in the window
// (of the second texel only lanes x and y can: the window ends at most 6 columns after the
// first texel's first column).
ivec2 windowRow(ivec4 t0, ivec4 t1, ivec4 w0, ivec2 w1) {
  ivec4 sx = high4(t0) & w0;  // the masks are -1 or 0: an AND is cheaper than a product
  ivec4 sy = low4(t0) & w0;
  ivec2 sx1 = (t1.xy >> 16) & w1;
  ivec2 sy1 = low4(t1).xy & w1;
  return ivec2(sx.x + sx.y + sx.z + sx.w + sx1.x + sx1.y,
               sy.x + sy.y + sy.z + sy.w + sy1.x + sy1.y);
}

// The gradient summed over the 3×3 pixels around p (pixels outside the image count 0), each
// row's sum rounded by 1/4 and then their sum by 1/8, as harness/reference/atoms.py's
// orientation_gradient, from the window. A row's three columns lie in one or two texels;
// which lanes count is the same for every row.
ivec2 orientationSum(Window3 w, ivec2 p) {
  int first = p.x - ORIENTATION_RADIUS;
  ivec4 c0 = ivec4(w.tx * 4) + ivec4(0, 1, 2, 3);  // the columns of the first texel's lanes
  ivec2 c1 = c0.xy + 4;
  ivec4 end = ivec4(min(first + 2 * ORIENTATION_RADIUS, u_width - 1));  // the window's last column
  ivec4 w0 = -(ivec4(greaterThanEqual(c0, ivec4(max(first, 0)))) * ivec4(lessThanEqual(c0, end)));
  ivec2 w1 = -ivec2(lessThanEqual(c1, end.xy));
  int height = textureSize(u_gradient, 0).y;
  int rounding = 1 << (ORIENTATION_ROW_SHIFT - 1);
  ivec2 sum = ((windowRow(w.a0, w.b0, w0, w1) + rounding) >> ORIENTATION_ROW_SHIFT) *
              int(p.y > 0);  // rows outside the image count 0
  sum += (windowRow(w.a1, w.b1, w0, w1) + rounding) >> ORIENTATION_ROW_SHIFT;
  sum += ((windowRow(w.a2, w.b2, w0, w1) + rounding) >> ORIENTATION_ROW_SHIFT) *
         int(p.y < height - 1);
  return (sum + (1 << (ORIENTATION_SHIFT - 1))) >> ORIENTATION_SHIFT;
}
