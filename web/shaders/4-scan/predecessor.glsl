// The one-predecessor rule of the line segment map (passes "scan.init" and "scan.last"):
// a node's predecessor in a layer is the first atom, in the layer's order of offsets, whose
// successor ("link") it is. So runs never branch or merge.
// @include common/nodes.glsl
// @include common/packed.glsl
uniform isampler2D u_index;    // pixel -> (node, bin), -1 where there is no atom (indexAt)
uniform isampler2D u_links;    // per node: successor offset codes and node codes ("link")
uniform isampler2D u_offsets;  // (i, layer) -> (dx, dy)

// 1 + the first offset i < count at which an atom of the layer lies whose successor is the
// node at p by that same offset; 0 when there is none.
int firstPredecessor(ivec2 p, int layer, int count) {
  ivec2 size = indexPixels(u_index);
  int second = wrapBin(layer + 1);
  for (int i = 0; i < count; i++) {
    ivec2 r = p - texelFetch(u_offsets, ivec2(i, layer), 0).xy;
    if (!insidePixels(r, size)) continue;
    ivec2 m = indexAt(u_index, r);
    if (!inLayer(m.y, layer, second)) continue;
    ivec4 l = texelFetch(u_links, nodeTexel(m.x), 0);
    if ((m.y == layer ? l.x : l.y) == i + 1) return i + 1;
  }
  return 0;
}
