// @include common/nodes.glsl
// @include common/packed.glsl
// @include 4-scan/predecessor.glsl
// @include 4-scan/scan.glsl
// @include common/pointer_jump.glsl
// Pass "scan.last": the segmented scan's last pass (a leap, as "scan.leap": scan.glsl), which
// also decides, per node and slot, whether its run starts a segment — while it holds the run's
// final state, so no pass reads the map again for it. A start is a run at least minLength long,
// with its fitted axis in the central half of its layer (between the centres of the layer's
// two bins) — so a run that two layers share is reported by one only — and no predecessor.
// The axis, not the start-to-end chord: the two layers' runs differ in their end atoms, which
// turn a short chord by degrees, so near a bin centre both chords could fall on the far side
// of the boundary (the side lost) or on the near side (reported twice); the least-squares axis
// barely moves. Exact and the same on every GPU: θ ∈ [φ0, φ1) mod 180° is tested on doubled
// angles, the moments' doubled axis (cxx − cyy, 2·cxy) against the bins' doubled centre
// vectors (reference/common.py bin_axes), each side one float product compared with another
// (correctly rounded; no sum a compiler could fuse). The predecessor search (which tries every
// offset where there is none) runs last, only for the runs that pass the other two tests.
// "starts" then counts the flags into the line list's HistoPyramid.
// Out: the state (A, B) and, per node code, 1 where it starts a segment (startMask).
uniform isampler2D u_nodes;
uniform int u_offsetCount;
uniform sampler2D u_bins;   // row 0: (B_j, fixed-point doubled centre of bin j)
uniform int u_minLength2;   // (minLength - 1)²
layout(location = 0) out ivec4 o_a;
layout(location = 1) out ivec4 o_b;
layout(location = 2) out ivec4 o_start;

bool isStart(ivec2 p, int layer, ivec4 a, ivec4 b) {
  ivec2 e = texelFetch(u_nodes, codeNodeTexel(a.y), 0).xy - p;
  if (e.x * e.x + e.y * e.y < u_minLength2) return false;
  vec3 cov = intBitsToFloat(b.yzw);
  float vx = cov.x - cov.z;
  float vy = 2.0 * cov.y;
  vec2 a0 = texelFetch(u_bins, ivec2(layer, 0), 0).zw;
  vec2 a1 = texelFetch(u_bins, ivec2(wrapBin(layer + 1), 0), 0).zw;
  return a0.x * vy >= a0.y * vx && a1.x * vy < a1.y * vx;
}

void main() {
  ivec4 a, b;
  jump(a, b);
  o_a = a;
  o_b = b;
  o_start = ivec4(0);
  if (a.z == 0) return;  // no atom: past the last node
  ivec2 t = ivec2(gl_FragCoord.xy);
  ivec2 nt = ivec2(t.x, t.y >> 1);
  ivec4 node = texelFetch(u_nodes, nt, 0);
  int layer = slotLayer(node.z, t.y & 1);
  if (isStart(node.xy, layer, a, b) && firstPredecessor(node.xy, layer, u_offsetCount) == 0) {
    o_start = ivec4(1, 0, 0, 0);
  }
}
