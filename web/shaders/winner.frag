// @include nodes.glsl
// @include packed.glsl
// Pass "winner": one predecessor per node and layer — the first atom, in the layer's order of
// offsets, whose successor this node is. Runs therefore never branch or merge.
// Out: (predecessor code slot 0, slot 1, bin, 0); code 0 = none (a run starts here).
uniform isampler2D u_nodes;
uniform isampler2D u_index;
uniform isampler2D u_links;
uniform isampler2D u_offsets;
uniform int u_offsetCount;
out ivec4 o_winner;

int predecessor(ivec2 p, int layer) {
  for (int i = 0; i < u_offsetCount; i++) {
    ivec2 r = p - texelFetch(u_offsets, ivec2(i, layer), 0).xy;
    if (!insideIndex(u_index, r)) continue;
    ivec2 m = indexAt(u_index, r);
    if (!inLayer(m.y, layer)) continue;
    ivec4 l = texelFetch(u_links, nodeTexel(m.x), 0);
    if ((m.y == layer ? l.x : l.y) == i + 1) return i + 1;
  }
  return 0;
}

void main() {
  ivec4 node = texelFetch(u_nodes, ivec2(gl_FragCoord.xy), 0);
  if (node.x < 0) {
    o_winner = ivec4(0, 0, -1, 0);
    return;
  }
  o_winner = ivec4(predecessor(node.xy, slotLayer(node.z, 0)),
                   predecessor(node.xy, slotLayer(node.z, 1)), node.z, 0);
}
