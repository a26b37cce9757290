// Shared by the passes over the dense node list.
// Node i lives at texel (i % NODE_WIDTH, i / NODE_WIDTH); a node code names node i's slot
// (nodeCode below).
// NODE_WIDTH = 2^NODE_SHIFT: masks and shifts, since SwiftShader divides an int by a constant
// with a real division, lane by lane (so do the selects below instead of % ANGLE_BINS).
ivec2 nodeTexel(int index) {
  return ivec2(index & (NODE_WIDTH - 1), index >> NODE_SHIFT);
}

// The segmented scan's state (the line segment map) has one texel per node and slot: slot s of
// node i lives at (i % NODE_WIDTH, 2·(i / NODE_WIDTH) + s), the slots' rows interleaved, so a
// lookup needs no choice between textures. A node code is that texel's address, row ·
// NODE_WIDTH + column: a pointer jump finds its texel with one shift (a shift is dear on
// SwiftShader, packed.glsl), and node i's code for slot s is i + (i & ~(NODE_WIDTH - 1)) +
// s · NODE_WIDTH, with no shift.
int nodeCode(int index, int slot) {
  return index + (index & ~(NODE_WIDTH - 1)) + slot * NODE_WIDTH;
}

ivec2 codeTexel(int code) {
  return ivec2(code & (NODE_WIDTH - 1), code >> NODE_SHIFT);
}

// The texel of the node (in the node list's textures) that node code `code` names.
ivec2 codeNodeTexel(int code) {
  return ivec2(code & (NODE_WIDTH - 1), code >> (NODE_SHIFT + 1));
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
  ivec2 t = codeTexel(nodeCode(node, 0));
  return texelFetch(flags, t, 0).r | (texelFetch(flags, t + ivec2(0, 1), 0).r * 2);
}
