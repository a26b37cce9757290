// @include nodes.glsl
// Pass "scan.init": the segmented scan's starting state, per node. A successor is kept only
// where that successor chose this node as its one predecessor. Per slot s, two targets:
//   A = (next node code, last node code, atom count n, bits(mean x))
//   B = bits(mean y, cov xx, cov xy, cov yy)
// Node code = node·2 + slot, -1 = none; the mean is in image coordinates.
uniform isampler2D u_nodes;
uniform sampler2D u_geometry;
uniform isampler2D u_links;
uniform isampler2D u_winners;
layout(location = 0) out ivec4 o_a0;
layout(location = 1) out ivec4 o_b0;
layout(location = 2) out ivec4 o_a1;
layout(location = 3) out ivec4 o_b1;

int nextCode(int layer, int succ, int q) {
  if (succ == 0) return -1;
  ivec4 w = texelFetch(u_winners, nodeTexel(q), 0);
  int qslot = w.z == layer ? 0 : 1;
  return (qslot == 0 ? w.x : w.y) == succ ? q * 2 + qslot : -1;
}

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  ivec4 node = texelFetch(u_nodes, t, 0);
  if (node.x < 0) {
    o_a0 = o_a1 = ivec4(-1, -1, 0, 0);
    o_b0 = o_b1 = ivec4(0);
    return;
  }
  int self = (t.y * int(NODE_WIDTH) + t.x) * 2;
  ivec4 l = texelFetch(u_links, t, 0);
  vec2 mean = vec2(node.xy) + texelFetch(u_geometry, t, 0).xy;
  ivec4 b = ivec4(floatBitsToInt(mean.y), 0, 0, 0);
  o_a0 = ivec4(nextCode(slotLayer(node.z, 0), l.x, l.z), self, 1, floatBitsToInt(mean.x));
  o_a1 = ivec4(nextCode(slotLayer(node.z, 1), l.y, l.w), self + 1, 1, floatBitsToInt(mean.x));
  o_b0 = b;
  o_b1 = b;
}
