// @include packed.glsl
// @include atom.glsl
// Pass "atoms": the line atom mask, four pixels per fragment (the target is ⌈W/4⌉ wide, as the
// gradient's: bit c is pixel 4x + c). An atom is a pixel with an edge across its hypothesis
// (|g| ≥ threshold) and no stronger edge beside it across the edge (non-maximum suppression:
// a blurred edge gives one line of atoms, not a band; ties keep exactly one pixel). The mask
// is the HistoPyramid base from which the atoms are compacted into a dense node list (pyramid
// level 1 reads it packed); "gather" gives each its angle bin and sub-pixel offset (atom.glsl).
// Out: the four pixels' atom bits.
uniform int u_threshold2;     // ceil((16·threshold)²)
out ivec4 o_mask;

// Whether pixel p (gradient g, |g|² = g.z) is an atom, given that |g| reaches the threshold.
int atomBit(ivec2 p, ivec3 g, ivec2 hi) {
  ivec2 d = acrossEdge(g);
  int mPlus = magnitude(clamp(p + d, ivec2(0), hi)).z;
  int mMinus = magnitude(clamp(p - d, ivec2(0), hi)).z;
  return int(g.z > mMinus && g.z >= mPlus);
}

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  ivec4 t = texelFetch(u_gradient, o, 0);
  ivec4 gx = high4(t), gy = low4(t);
  ivec4 m = gx * gx + gy * gy;
  // Lanes past the image's last column hold the clamped border's gradient: never atoms.
  ivec4 column = ivec4(o.x * 4) + ivec4(0, 1, 2, 3);
  bvec4 strong = bvec4(ivec4(greaterThanEqual(m, ivec4(u_threshold2))) *
                       ivec4(lessThan(column, ivec4(u_width))));
  o_mask = ivec4(0);
  if (!any(strong)) return;  // most fragments leave here, after one fetch
  ivec2 hi = imageMax();
  int bits = 0;
  if (strong.x) bits |= atomBit(ivec2(column.x, o.y), ivec3(gx.x, gy.x, m.x), hi);
  if (strong.y) bits |= atomBit(ivec2(column.y, o.y), ivec3(gx.y, gy.y, m.y), hi) * 2;
  if (strong.z) bits |= atomBit(ivec2(column.z, o.y), ivec3(gx.z, gy.z, m.z), hi) * 4;
  if (strong.w) bits |= atomBit(ivec2(column.w, o.y), ivec3(gx.w, gy.w, m.w), hi) * 8;
  o_mask = ivec4(bits, 0, 0, 0);
}
