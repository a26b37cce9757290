// Shared by the passes over the dense node list (prepended by the loader).
// Node i lives at texel (i % NODE_WIDTH, i / NODE_WIDTH); a node code is i·2 + slot.
ivec2 nodeTexel(int index) {
  return ivec2(index % int(NODE_WIDTH), index / int(NODE_WIDTH));
}

// Layer k of the line segment map holds the atoms of bins k and k+1.
bool inLayer(int bin, int layer) {
  return bin >= 0 && ((bin - layer + ANGLE_BINS) % ANGLE_BINS) <= 1;
}

// Slot 0 holds the layer of the atom's own bin, slot 1 the layer below (bin - 1).
int slotLayer(int bin, int slot) {
  return (bin - slot + ANGLE_BINS) % ANGLE_BINS;
}
