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
  return ivec2((code >> 1) & (NODE_WIDTH - 1), (code >> (NODE_SHIFT + 1)) * 2 + (code & 1));
}

// j mod ANGLE_BINS for j in [-ANGLE_BINS, 2·ANGLE_BINS), by selects.
int wrapBin(int j) {
  return j < 0 ? j + ANGLE_BINS : (j >= ANGLE_BINS ? j - ANGLE_BINS : j);
}

// Layer k of the line segment map holds the atoms of bins k and k+1: `second` is wrapBin(k + 1),
// which a loop over one layer's candidates takes once (bin -1, no atom, is neither).
bool inLayer(int bin, int layer, int second) {
  return bin == layer || bin == second;
}

// Slot 0 holds the layer of the atom's own bin, slot 1 the layer below (bin - 1).
int slotLayer(int bin, int slot) {
  return wrapBin(bin - slot);
}

// The line list's HistoPyramid runs over the node list in node order: its base texel c is node
// mortonKey(c) (histopyramid.glsl), so a level-1 cell c holds nodes 4·mortonKey(c) .. +3, and a
// traversal visits the nodes in index order (see starts.frag).

// The start flags of node i ("scan.last" writes one texel per node code, 1 where that slot's
// run starts a segment): bit s = slot s.
int startMask(isampler2D flags, int node) {
  return texelFetch(flags, codeTexel(node * 2), 0).r |
         (texelFetch(flags, codeTexel(node * 2 + 1), 0).r * 2);
}
