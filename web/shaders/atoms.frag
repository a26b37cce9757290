// @include packed.glsl
// @include atom.glsl
// Pass "atoms": the line atom mask. An atom is a pixel with an edge across its hypothesis
// (|g| ≥ threshold) and no stronger edge beside it across the edge (non-maximum suppression:
// a blurred edge gives one line of atoms, not a band; ties keep exactly one pixel). The mask
// is the HistoPyramid base from which the atoms are compacted into a dense node list; "gather"
// gives each its angle bin and sub-pixel offset (atom.glsl).
// Out: the atom mask (bit 0).
uniform int u_threshold2;     // ceil((16·threshold)²)
out ivec4 o_mask;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  ivec3 g = magnitude(p);
  o_mask = ivec4(0);
  if (g.z < u_threshold2) return;  // most pixels leave here, after one fetch
  ivec2 d = acrossEdge(g);
  ivec2 hi = imageMax();
  int mPlus = magnitude(clamp(p + d, ivec2(0), hi)).z;
  int mMinus = magnitude(clamp(p - d, ivec2(0), hi)).z;
  o_mask = ivec4(int(g.z > mMinus && g.z >= mPlus), 0, 0, 0);
}
