// @include common/nodes.glsl
// @include common/packed.glsl
// @include 4-scan/predecessor.glsl
// Pass "scan.init": the segmented scan's starting state, one fragment per node and slot (the
// target has two rows per row of nodes: codeTexel in nodes.glsl). A successor q, found at
// offset k, is kept only where this node is q's one predecessor: no offset before k holds an
// atom of the layer whose successor q is (firstPredecessor). Most successors lie at the first
// offsets, so this test is short, and a node without a successor makes none — cheaper than
// a predecessor search from every node, which would try every offset at each run's head.
// Per node code, two targets:
//   A = (next node code, last node code, atom count n, bits(mean x))
//   B = bits(mean y, cov xx, cov xy, cov yy)
// Node code: nodeCode in nodes.glsl, the address of its texel; -1 = none. The mean is in image
// coordinates.
uniform isampler2D u_nodes;
uniform sampler2D u_geometry;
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
  int self = c.y * int(NODE_WIDTH) + c.x;  // this texel's address: its node code
  ivec4 l = texelFetch(u_links, t, 0);
  int succ = slot == 0 ? l.x : l.y;
  int next = slot == 0 ? l.z : l.w;  // the successor's node code (link), -1 for none
  // A successor at the first offset has no offset before it to test (as most have): only the
  // others take the successor's pixel, this node's plus the offset.
  if (succ > 1) {
    int layer = slotLayer(node.z, slot);
    ivec2 q = node.xy + texelFetch(u_offsets, ivec2(succ - 1, layer), 0).xy;
    if (firstPredecessor(q, layer, succ - 1) != 0) next = -1;
  }
  vec2 mean = vec2(node.xy) + texelFetch(u_geometry, t, 0).xy;
  o_a = ivec4(next, self, 1, floatBitsToInt(mean.x));
  o_b = ivec4(floatBitsToInt(mean.y), 0, 0, 0);
}
