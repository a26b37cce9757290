// @include common/nodes.glsl
// @include common/packed.glsl
// @include 4-scan/predecessor.glsl
// @include 4-scan/scan.glsl
// @include common/pointer_jump.glsl
// Pass "scan.last": the segmented scan's last pass (a leap, as "scan.leap": scan.glsl), which
// also decides, per node and slot, whether its run starts a segment — while it holds the run's
// final state, so no pass reads the map again for it. A start is a run at least minLength long,
// with a start-to-end direction in the central half of its layer (between the centres of the
// layer's two bins, an exact integer test) — so a run that two layers share is reported by one
// only — and no predecessor. The predecessor search (which tries every offset where there is
// none) runs last, only for the runs that pass the other two tests. "starts" then counts the
// flags into the line list's HistoPyramid.
// Out: the state (A, B) and, per node code, 1 where it starts a segment (startMask).
uniform isampler2D u_nodes;
uniform int u_offsetCount;
uniform sampler2D u_bins;   // row 0: (B_j, fixed-point centre of bin j)
uniform int u_minLength2;   // (minLength - 1)²
layout(location = 0) out ivec4 o_a;
layout(location = 1) out ivec4 o_b;
layout(location = 2) out ivec4 o_start;

bool isStart(ivec2 p, int layer, ivec4 a) {
  ivec2 e = texelFetch(u_nodes, codeNodeTexel(a.y), 0).xy - p;
  if (e.x * e.x + e.y * e.y < u_minLength2) return false;
  ivec2 c0 = ivec2(texelFetch(u_bins, ivec2(layer, 0), 0).zw);
  ivec2 c1 = ivec2(texelFetch(u_bins, ivec2(wrapBin(layer + 1), 0), 0).zw);
  return c0.x * e.y - c0.y * e.x >= 0 && c1.x * e.y - c1.y * e.x < 0;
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
  if (isStart(node.xy, layer, a) && firstPredecessor(node.xy, layer, u_offsetCount) == 0) {
    o_start = ivec4(1, 0, 0, 0);
  }
}
