// @include common/histopyramid/histopyramid.glsl
// @include common/nodes.glsl
// @include common/packed.glsl
// @include 2-atoms/atom.glsl
// Pass "gather": stream compaction of the line atoms. Node i of the dense node list (row-major
// in a CW-wide texture) finds its atom by a HistoPyramid traversal, then works out what only
// an atom needs (atom.glsl), once per atom: its angle bin — the edge direction t = (-gy, gx)
// (bright side on the left: polarity kept, 360° of bins) of the gradient summed over 3×3
// pixels, binned by exact integer sector tests — and its sub-pixel offset across the edge (a
// parabola through the three magnitudes of the non-maximum suppression). Every later pass of
// the segmented scan runs over these nodes only, so pixels without an atom cost nothing there.
// Out: (x, y, bin, direction) and (sub-pixel offset x, y, |g|, 0); x = -1 past the last node;
// direction: the summed gradient reduced to 8 bits a component, and bit 16 set where the edge
// is strong (|g|² ≥ 9 × the frame's threshold², from pass noise), for the corner test
// (corner.frag, packDirection). The node list is drawn only as far as it is allocated: atoms
// beyond it are left out (see rank).
uniform sampler2D u_bins;     // row 0: (boundary B_j x, y) fixed point
uniform isampler2D u_noise;   // pass noise: x = the frame's threshold², as atoms.frag; w clean
layout(location = 0) out ivec4 o_node;
layout(location = 1) out vec4 o_geometry;

ivec2 boundary(int j) {
  return ivec2(texelFetch(u_bins, ivec2(wrapBin(j), 0), 0).xy);
}

// The summed gradient shifted right (arithmetically, both components by the same amount) until
// the larger magnitude is below 2^7, packed as (x + 128) | (y + 128) << 8: its direction to
// within half a degree, small enough that corner.frag's exact products stay inside int32
// (reduced_direction in harness/reference/atoms.py).
int packDirection(ivec2 v) {
  int big = max(abs(v.x), abs(v.y));  // < 2^15
  // The least s with big >> s < 2^7: how many of 2^7 … 2^14 big reaches (compares are cheap on
  // SwiftShader, shifts are not).
  int s = int(big > 127) + int(big > 255) + int(big > 511) + int(big > 1023) +
          int(big > 2047) + int(big > 4095) + int(big > 8191) + int(big > 16383);
  ivec2 r = v >> s;
  return (r.x + 128) | ((r.y + 128) << 8);
}

int crossB(int j, ivec2 t) {
  ivec2 b = boundary(j);
  return b.x * t.y - b.y * t.x;
}

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  int index = o.y * int(NODE_WIDTH) + o.x;
  o_node = ivec4(-1, -1, -1, 0);
  o_geometry = vec4(0.0);
  if (index >= pyramidTotal()) return;
  int rest;
  ivec2 p = pyramidFind(index, rest);

  // The 3×3 window of gradient texels serves the magnitudes of the non-maximum suppression
  // (p and its neighbours across the edge) and the orientation sum: six fetches.
  Window3 w = window3(p);
  ivec3 g = windowMagnitude(w, p, ivec2(0));
  ivec2 d = acrossEdge(g);
  float m0 = sqrt(float(g.z));
  float mp = sqrt(float(windowMagnitude(w, p, d).z));
  float mm = sqrt(float(windowMagnitude(w, p, -d).z));
  float denom = mm - 2.0 * m0 + mp;
  float delta = denom < 0.0 ? 0.5 * (mm - mp) / denom : 0.0;
  delta = clamp(delta, -0.5, 0.5);

  // The bin's direction: the gradient summed over 3×3 pixels (pixels outside the image count 0;
  // rounded by 1/32 to keep the exact tests inside int32), which averages a noisy edge's angle
  // so its atoms keep to their layer (atom.glsl).
  ivec2 sum = orientationSum(w, p);
  if (sum == ivec2(0)) sum = g.xy;
  ivec2 t = ivec2(-sum.y, sum.x);
  float phi = mod(degrees(atan(float(t.y), float(t.x))), 360.0);
  int j = wrapBin(int(floor(phi / (360.0 / float(ANGLE_BINS)))));
  if (crossB(j, t) < 0) {
    j -= 1;
  } else if (crossB(j + 1, t) >= 0) {
    j += 1;
  }
  j = wrapBin(j);
  // |g|² ≥ 9·threshold² without overflow; 4·threshold² on a clean frame (noise w), whose
  // directions are exact enough for weaker edges (atoms.py's STRONG, STRONG_CLEAN)
  ivec4 noise = texelFetch(u_noise, ivec2(0), 0);
  int strong = g.z / (noise.w == 1 ? 4 : 9) >= noise.x ? 1 << 16 : 0;
  o_node = ivec4(p, j, packDirection(sum) | strong);
  o_geometry = vec4(delta * vec2(d), m0, 0.0);
}
