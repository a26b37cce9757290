// @include nodes.glsl
// Pass "scan.init": the segmented scan's starting state, one fragment per node and slot (the
// target has two rows per row of nodes: codeTexel in nodes.glsl). A successor is kept only
// where that successor chose this node as its one predecessor. Per node code, two targets:
//   A = (next node code, last node code, atom count n, bits(mean x))
//   B = bits(mean y, cov xx, cov xy, cov yy)
// Node code = node·2 + slot, -1 = none; the mean is in image coordinates.
uniform isampler2D u_nodes;
uniform sampler2D u_geometry;
uniform isampler2D u_links;
uniform isampler2D u_winners;
layout(location = 0) out ivec4 o_a;
layout(location = 1) out ivec4 o_b;

void main() {
  ivec2 c = ivec2(gl_FragCoord.xy);
  ivec2 t = ivec2(c.x, c.y >> 1);
  int slot = c.y & 1;
  ivec4 node = texelFetch(u_nodes, t, 0);
  if (node.x < 0) {
    o_a = ivec4(-1, -1, 0, 0);
    o_b = ivec4(0);
    return;
  }
  int self = (t.y * int(NODE_WIDTH) + t.x) * 2 + slot;
  ivec4 l = texelFetch(u_links, t, 0);
  int succ = slot == 0 ? l.x : l.y;
  int q = slot == 0 ? l.z : l.w;
  int next = -1;
  if (succ != 0) {
    // Kept only where q chose this node: q's slot in this layer, and its predecessor there.
    int layer = slotLayer(node.z, slot);
    ivec4 w = texelFetch(u_winners, nodeTexel(q), 0);
    int qslot = w.z == layer ? 0 : 1;
    next = (qslot == 0 ? w.x : w.y) == succ ? q * 2 + qslot : -1;
  }
  vec2 mean = vec2(node.xy) + texelFetch(u_geometry, t, 0).xy;
  o_a = ivec4(next, self, 1, floatBitsToInt(mean.x));
  o_b = ivec4(floatBitsToInt(mean.y), 0, 0, 0);
}
