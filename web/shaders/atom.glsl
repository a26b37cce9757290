// The line atom test and its geometry (prepended by the loader: see "@include" in gl.js),
// shared by "atoms" (the mask, at every pixel) and "gather" (each atom's bin and sub-pixel
// offset, once per node of the dense list: the costly part runs on atoms only). Reads
// gradient.y's four-pixel texels (packed.glsl): the gradient, and the row sums that add up to
// the 5×5 sum giving the bin. Integer decisions: every GPU and the NumPy reference agree.
// Needs packed.glsl included before it (includes do not nest).
uniform isampler2D u_gradient;
uniform isampler2D u_orientation;
uniform int u_width;          // the image width in pixels

const int TAN_22_5 = 13573;   // round(tan(22.5°)·2^15)
const int TAN_67_5 = 79109;   // round(tan(67.5°)·2^15)
const int ORIENTATION_RADIUS = 2;
const int ORIENTATION_SHIFT = 3;  // after the ÷4 of each row sum: ÷32 in all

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
