// @include nodes.glsl
// Pass "starts.flags": per node (dense, so the work runs on atoms only, not on every pixel of
// a 2×2 group that holds one), whether each slot starts a segment: no predecessor, a run at
// least minLength long, and a start-to-end direction in the central half of its layer (between
// the centres of the layer's two bins, an exact integer test) — so a run that two layers share
// is reported by one only. "starts" then maps the flags to pixels.
// Out: bit 0 = slot 0 starts a segment, bit 1 = slot 1.
uniform isampler2D u_nodes;
uniform isampler2D u_winners;
uniform isampler2D u_a;       // the scan's state A per node code (codeTexel)
uniform sampler2D u_bins;   // row 0: (B_j, fixed-point centre of bin j)
uniform int u_minLength2;   // (minLength - 1)²
out ivec4 o_flags;

bool isStart(ivec2 p, int layer, ivec4 a) {
  ivec2 e = texelFetch(u_nodes, nodeTexel(a.y >> 1), 0).xy - p;
  if (e.x * e.x + e.y * e.y < u_minLength2) return false;
  ivec2 c0 = ivec2(texelFetch(u_bins, ivec2(layer, 0), 0).zw);
  ivec2 c1 = ivec2(texelFetch(u_bins, ivec2((layer + 1) % ANGLE_BINS, 0), 0).zw);
  return c0.x * e.y - c0.y * e.x >= 0 && c1.x * e.y - c1.y * e.x < 0;
}

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  ivec4 node = texelFetch(u_nodes, t, 0);
  o_flags = ivec4(0);
  if (node.x < 0) return;  // past the last node
  ivec4 w = texelFetch(u_winners, t, 0);
  int code = (t.y * int(NODE_WIDTH) + t.x) * 2;
  int mask = 0;
  if (w.x == 0 && isStart(node.xy, slotLayer(w.z, 0), texelFetch(u_a, codeTexel(code), 0))) {
    mask |= 1;
  }
  if (w.y == 0 && isStart(node.xy, slotLayer(w.z, 1), texelFetch(u_a, codeTexel(code + 1), 0))) {
    mask |= 2;
  }
  o_flags = ivec4(mask, 0, 0, 0);
}
