// Pass "atoms": the line atoms. An atom is a pixel with an edge across its hypothesis
// (|g| ≥ threshold) and no stronger edge beside it across the edge (non-maximum suppression:
// a blurred edge gives one line of atoms, not a band). Its angle bin comes from exact integer
// sector tests, so every GPU and the NumPy reference agree; polarity is kept (360° of bins).
// Reads gradient.y's four-pixel texels (packed.glsl): the gradient, and the row sums that add
// up to the 5×5 sum giving the bin.
// Out: (sub-pixel offset x, y, bin or -1, |g|), and the atom mask: the HistoPyramid base
// from which the atoms are compacted into a dense node list.
// @include packed.glsl
uniform isampler2D u_gradient;
uniform isampler2D u_orientation;
uniform sampler2D u_bins;     // row 0: (boundary B_j x, y) fixed point
uniform int u_threshold2;     // ceil((16·threshold)²)
uniform int u_width;          // the image width in pixels
layout(location = 0) out vec4 o_atom;
layout(location = 1) out ivec4 o_mask;

const int TAN_22_5 = 13573;   // round(tan(22.5°)·2^15)
const int TAN_67_5 = 79109;   // round(tan(67.5°)·2^15)
const int ORIENTATION_RADIUS = 2;
const int ORIENTATION_SHIFT = 3;  // after the ÷4 of each row sum: ÷32 in all

ivec2 boundary(int j) {
  return ivec2(texelFetch(u_bins, ivec2((j + ANGLE_BINS) % ANGLE_BINS, 0), 0).xy);
}

int crossB(int j, ivec2 t) {
  ivec2 b = boundary(j);
  return b.x * t.y - b.y * t.x;
}

// (gx, gy, |g|²) of pixel p.
ivec3 magnitude(ivec2 p) {
  ivec2 g = pixelPair(u_gradient, p);
  return ivec3(g, g.x * g.x + g.y * g.y);
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  ivec2 hi = ivec2(u_width, textureSize(u_gradient, 0).y) - 1;
  ivec3 g = magnitude(p);
  o_atom = vec4(0.0, 0.0, -1.0, 0.0);
  o_mask = ivec4(0);
  if (g.z < u_threshold2) return;  // most pixels leave here, after one fetch

  int ax = abs(g.x), ay = abs(g.y);
  bool horizontal = ay * 32768 <= TAN_22_5 * ax;
  bool vertical = ay * 32768 >= TAN_67_5 * ax;
  ivec2 d = ivec2(vertical ? 0 : 1,
                  horizontal ? 0 : (vertical ? 1 : (g.x * g.y > 0 ? 1 : -1)));
  int mPlus = magnitude(clamp(p + d, ivec2(0), hi)).z;
  int mMinus = magnitude(clamp(p - d, ivec2(0), hi)).z;
  if (!(g.z > mMinus && g.z >= mPlus)) return;

  float m0 = sqrt(float(g.z));
  float mp = sqrt(float(mPlus));
  float mm = sqrt(float(mMinus));
  float denom = mm - 2.0 * m0 + mp;
  float delta = denom < 0.0 ? 0.5 * (mm - mp) / denom : 0.0;
  delta = clamp(delta, -0.5, 0.5);

  // The bin's direction: the gradient summed over 5×5 pixels (pixels outside the image count 0;
  // rounded by 1/32 to keep the exact tests inside int32), which averages a noisy edge's angle
  // so its atoms keep to their layer. gradient.y summed the rows; here five of them are added.
  ivec2 sum = ivec2(0);
  for (int dy = -ORIENTATION_RADIUS; dy <= ORIENTATION_RADIUS; dy++) {
    int y = p.y + dy;
    if (y >= 0 && y <= hi.y) sum += pixelPair(u_orientation, ivec2(p.x, y));
  }
  sum = (sum + (1 << (ORIENTATION_SHIFT - 1))) >> ORIENTATION_SHIFT;
  if (sum == ivec2(0)) sum = g.xy;
  // Edge direction t = (-gy, gx): the bright side is on its left.
  ivec2 t = ivec2(-sum.y, sum.x);
  float phi = mod(degrees(atan(float(t.y), float(t.x))), 360.0);
  int j = int(floor(phi / (360.0 / float(ANGLE_BINS)))) % ANGLE_BINS;
  if (crossB(j, t) < 0) {
    j -= 1;
  } else if (crossB(j + 1, t) >= 0) {
    j += 1;
  }
  j = (j + ANGLE_BINS) % ANGLE_BINS;
  o_atom = vec4(delta * vec2(d), float(j), m0);
  o_mask = ivec4(1, 0, 0, 0);
}
