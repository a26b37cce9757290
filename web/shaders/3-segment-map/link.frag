// @include common/nodes.glsl
// @include common/packed.glsl
// Pass "link" — fill-in and successor, one fragment per node. Every atom sits in two layers
// (slot 0: layer = its bin, slot 1: bin - 1). Per slot, the successor is the first atom of the
// same layer among the layer's forward offsets, in their fixed order of preference; offsets
// beyond ring 1 bridge up to `gap` missing atoms (the fill-in).
// Out: (successor offset code slot 0, slot 1, successor node code slot 0, slot 1);
// offset code 0 = none, i+1 = offset i of the layer's list; node code -1 = none, else the
// successor's slot in this layer (nodeCode in nodes.glsl), which scan.init takes as it is.
uniform isampler2D u_nodes;
uniform isampler2D u_index;    // pixel -> (node, bin), -1 where there is no atom (indexAt)
uniform isampler2D u_offsets;  // (i, layer) -> (dx, dy)
uniform int u_offsetCount;
out ivec4 o_link;

ivec2 successor(ivec2 p, int layer) {
  ivec2 size = indexPixels(u_index);
  int found = -1;  // the index map entry of the successor
  int code = 0;
  int second = wrapBin(layer + 1);
  for (int i = 0; i < u_offsetCount; i++) {
    ivec2 q = p + texelFetch(u_offsets, ivec2(i, layer), 0).xy;
    if (!insidePixels(q, size)) continue;
    int v = indexValueAt(u_index, q);
    if (inLayer(indexBin(v), layer, second)) {
      found = v;
      code = i + 1;
      break;
    }
  }
  // Its node code is worked out once, after the loop: every iteration runs all of the loop's
  // body on SwiftShader (masked), and the decode is a shift (packed.glsl). Its bin is the
  // layer's first (slot 0) or second (slot 1).
  ivec2 entry = indexEntry(found);
  return ivec2(code, found < 0 ? -1 : nodeCode(entry.x, entry.y == layer ? 0 : 1));
}

void main() {
  ivec4 node = texelFetch(u_nodes, ivec2(gl_FragCoord.xy), 0);
  if (node.x < 0) {
    o_link = ivec4(0, 0, -1, -1);
    return;
  }
  ivec2 s0 = successor(node.xy, slotLayer(node.z, 0));
  ivec2 s1 = successor(node.xy, slotLayer(node.z, 1));
  o_link = ivec4(s0.x, s1.x, s0.y, s1.y);
}
