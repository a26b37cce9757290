// @include nodes.glsl
// @include packed.glsl
// @include predecessor.glsl
// Pass "starts.flags": per node (dense, so the work runs on atoms only, not on every pixel of
// a 2×2 group that holds one), whether each slot starts a segment: a run at least minLength
// long, a start-to-end direction in the central half of its layer (between the centres of the
// layer's two bins, an exact integer test) — so a run that two layers share is reported by
// one only — and no predecessor. The predecessor search (which tries every offset where there
// is none) runs last, only for the runs that pass the other two tests. "starts" then maps the
// flags to pixels.
// Out: bit 0 = slot 0 starts a segment, bit 1 = slot 1.
uniform isampler2D u_nodes;
uniform int u_offsetCount;
uniform isampler2D u_a;       // the scan's state A per node code (codeTexel)
uniform sampler2D u_bins;   // row 0: (B_j, fixed-point centre of bin j)
uniform int u_minLength2;   // (minLength - 1)²
out ivec4 o_flags;

bool isStart(ivec2 p, int layer, ivec4 a) {
  ivec2 e = texelFetch(u_nodes, nodeTexel(a.y >> 1), 0).xy - p;
  if (e.x * e.x + e.y * e.y < u_minLength2) return false;
  ivec2 c0 = ivec2(texelFetch(u_bins, ivec2(layer, 0), 0).zw);
  ivec2 c1 = ivec2(texelFetch(u_bins, ivec2(wrapBin(layer + 1), 0), 0).zw);
  return c0.x * e.y - c0.y * e.x >= 0 && c1.x * e.y - c1.y * e.x < 0;
}

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  ivec4 node = texelFetch(u_nodes, t, 0);
  o_flags = ivec4(0);
  if (node.x < 0) return;  // past the last node
  int code = (t.y * int(NODE_WIDTH) + t.x) * 2;
  int mask = 0;
  for (int slot = 0; slot < 2; slot++) {
    int layer = slotLayer(node.z, slot);
    if (isStart(node.xy, layer, texelFetch(u_a, codeTexel(code + slot), 0)) &&
        firstPredecessor(node.xy, layer, u_offsetCount) == 0) {
      mask |= 1 << slot;
    }
  }
  o_flags = ivec4(mask, 0, 0, 0);
}
