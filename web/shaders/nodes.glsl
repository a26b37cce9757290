// Shared by the passes over the dense node list (prepended by the loader).
// Node i lives at texel (i % NODE_WIDTH, i / NODE_WIDTH); a node code is i·2 + slot.
// NODE_WIDTH = 2^NODE_SHIFT: masks and shifts, since SwiftShader divides an int by a constant
// with a real division, lane by lane (so do the selects below instead of % ANGLE_BINS).
ivec2 nodeTexel(int index) {
  return ivec2(index & (NODE_WIDTH - 1), index >> NODE_SHIFT);
}

// The segmented scan's state (the line segment map) has one texel per node and slot: node code
// c = i·2 + slot lives at (i % NODE_WIDTH, 2·(i / NODE_WIDTH) + slot), the slots' rows
// interleaved, so a lookup needs no choice between textures.
ivec2 codeTexel(int code) {
  int index = code >> 1;
  return ivec2(index & (NODE_WIDTH - 1), ((index >> NODE_SHIFT) << 1) + (code & 1));
}

// Layer k of the line segment map holds the atoms of bins k and k+1.
bool inLayer(int bin, int layer) {
  int d = bin - layer;  // both in [0, ANGLE_BINS): (bin - layer) mod ANGLE_BINS, by a select
  return bin >= 0 && (d < 0 ? d + ANGLE_BINS : d) <= 1;
}

// Slot 0 holds the layer of the atom's own bin, slot 1 the layer below (bin - 1).
int slotLayer(int bin, int slot) {
  int layer = bin - slot;  // bin in [-1, ANGLE_BINS), slot 0 or 1
  return layer < 0 ? layer + ANGLE_BINS : layer;
}

// The line list's HistoPyramid runs over the node list in node order: its base texel c is node
// mortonKey(c) (histopyramid.glsl), so a level-1 cell c holds nodes 4·mortonKey(c) .. +3, and a
// traversal visits the nodes in index order (see starts.frag).
