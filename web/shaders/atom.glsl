// The line atom test and its geometry (prepended by the loader: see "@include" in gl.js),
// shared by "atoms" (the mask, at every pixel) and "gather" (each atom's bin and sub-pixel
// offset, once per node of the dense list: the costly part runs on atoms only). Reads
// gradient.y's four-pixel texels (packed.glsl). Integer decisions: every GPU and the NumPy
// reference agree.
// Needs packed.glsl included before it (includes do not nest).
uniform isampler2D u_gradient;
uniform int u_width;          // the image width in pixels

const int TAN_22_5 = 13573;   // round(tan(22.5°)·2^15)
const int TAN_67_5 = 79109;   // round(tan(67.5°)·2^15)
const int ORIENTATION_RADIUS = 1;
const int ORIENTATION_ROW_SHIFT = 2;  // each row's sum of 3 rounded by 1/4 …
const int ORIENTATION_SHIFT = 3;  // … and the column's sum of them by 1/8: 1/32 in all

ivec2 imageMax() {
  return ivec2(u_width, textureSize(u_gradient, 0).y) - 1;
}

// (gx, gy, |g|²) of pixel p.
ivec3 magnitude(ivec2 p) {
  ivec2 g = pixelPair(u_gradient, p);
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

// The gradient summed over the 3×3 pixels around p (pixels outside the image count 0), each
// row's sum rounded by 1/4 and then their sum by 1/8, as harness/reference.py's
// orientation_gradient. A row's three columns lie in one or two texels; which lanes count is
// the same for every row.
ivec2 orientationSum(ivec2 p) {
  int first = p.x - ORIENTATION_RADIUS;
  int tx = first >> 2;  // floor, also for -1 and -2
  int last = textureSize(u_gradient, 0).x - 1;
  int x0 = clamp(tx, 0, last), x1 = clamp(tx + 1, 0, last);
  ivec4 c0 = ivec4(tx * 4) + ivec4(0, 1, 2, 3);  // the columns of the first texel's lanes
  ivec4 c1 = c0 + 4;
  ivec4 end = ivec4(min(first + 2 * ORIENTATION_RADIUS, u_width - 1));  // the window's last column
  ivec4 w0 = ivec4(greaterThanEqual(c0, ivec4(max(first, 0)))) * ivec4(lessThanEqual(c0, end));
  ivec4 w1 = ivec4(lessThanEqual(c1, end));
  int height = textureSize(u_gradient, 0).y;
  int rounding = 1 << (ORIENTATION_ROW_SHIFT - 1);
  ivec2 sum = ivec2(0);
  for (int dy = -ORIENTATION_RADIUS; dy <= ORIENTATION_RADIUS; dy++) {
    int y = p.y + dy;
    int yc = clamp(y, 0, height - 1);
    ivec4 t0 = texelFetch(u_gradient, ivec2(x0, yc), 0);
    ivec4 t1 = texelFetch(u_gradient, ivec2(x1, yc), 0);
    ivec4 sx = high4(t0) * w0 + high4(t1) * w1;
    ivec4 sy = low4(t0) * w0 + low4(t1) * w1;
    ivec2 row = ivec2(sx.x + sx.y + sx.z + sx.w, sy.x + sy.y + sy.z + sy.w);
    sum += ((row + rounding) >> ORIENTATION_ROW_SHIFT) * int(y == yc);
  }
  return (sum + (1 << (ORIENTATION_SHIFT - 1))) >> ORIENTATION_SHIFT;
}
