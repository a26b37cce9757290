// Shared by the passes over the dense node list (prepended by the loader).
// Node i lives at texel (i % NODE_WIDTH, i / NODE_WIDTH); a node code is i·2 + slot.
ivec2 nodeTexel(int index) {
  return ivec2(index % int(NODE_WIDTH), index / int(NODE_WIDTH));
}

// The segmented scan's state (the line segment map) has one texel per node and slot: node code
// c = i·2 + slot lives at (i % NODE_WIDTH, 2·(i / NODE_WIDTH) + slot), the slots' rows
// interleaved, so a lookup needs no choice between textures.
ivec2 codeTexel(int code) {
  int index = code >> 1;
  return ivec2(index % int(NODE_WIDTH), (index / int(NODE_WIDTH)) * 2 + (code & 1));
}

// Layer k of the line segment map holds the atoms of bins k and k+1.
bool inLayer(int bin, int layer) {
  return bin >= 0 && ((bin - layer + ANGLE_BINS) % ANGLE_BINS) <= 1;
}

// Slot 0 holds the layer of the atom's own bin, slot 1 the layer below (bin - 1).
int slotLayer(int bin, int slot) {
  return (bin - slot + ANGLE_BINS) % ANGLE_BINS;
}

// The line list's HistoPyramid runs over the node list in node order: its base texel c is node
// mortonKey(c) (histopyramid.glsl), so a level-1 cell c holds nodes 4·mortonKey(c) .. +3, and a
// traversal visits the nodes in index order (see starts.frag).
