// Four pixels per texel. The gradient
// passes keep a row's pixels 4x .. 4x+3 in the four components of one ivec4 texel, each a pair
// of 16-bit signed halves: high · 2^16 + (low & 0xffff). The pairs fit: |half| < 2^15 by the
// bounds in gradient_x.frag and gradient_y.frag.
// SwiftShader's JIT shifts each lane on its own: a shift costs about seven additions (an AND
// or XOR one, a multiplication three, a select four; docs/COST-MODEL.md). So these pack by
// multiplying and sign-extend a low half by masks, ((v & 0xffff) ^ 0x8000) - 0x8000; only a
// high half takes a shift.

int pack2(int high, int low) {
  return high * 65536 + (low & 0xffff);
}

ivec4 pack2(ivec4 high, ivec4 low) {
  return high * 65536 + (low & 0xffff);
}

// (high, low) of a packed pair, sign-extended.
ivec2 unpack2(int v) {
  return ivec2(v >> 16, ((v & 0xffff) ^ 0x8000) - 0x8000);
}

ivec4 high4(ivec4 v) {
  return v >> 16;
}

ivec4 low4(ivec4 v) {
  return ((v & 0xffff) ^ 0x8000) - 0x8000;
}

// Component `lane` (0..3) of a texel: selects, not a dynamic index (slow on SwiftShader).
int laneOf(ivec4 t, int lane) {
  return lane < 2 ? (lane == 0 ? t.x : t.y) : (lane == 2 ? t.z : t.w);
}


// The node index map ("rank") keeps four pixels per texel too: lane c of texel (x, y) is pixel
// (4x + c, y)'s node · 128 + bin (node < 2^24, bin < 64), or -1 where there is no atom. The
// node decodes as v >> 7, the bin as the sign-extended low 7 bits, so -1 decodes as (-1, -1)
// with no select.
const int INDEX_BIN_BITS = 7;
const int INDEX_BIN_MASK = (1 << INDEX_BIN_BITS) - 1;  // constants: no shift at run time
const int INDEX_BIN_SIGN = 1 << (INDEX_BIN_BITS - 1);

int indexEntryOf(int node, int bin) {
  return node * (1 << INDEX_BIN_BITS) + bin;
}

// The bin of an index map entry, -1 for none (the sign-extended low bits: no shift).
int indexBin(int v) {
  return ((v & INDEX_BIN_MASK) ^ INDEX_BIN_SIGN) - INDEX_BIN_SIGN;
}

// (node, bin) of an index map entry; (-1, -1) for none.
ivec2 indexEntry(int v) {
  return ivec2(v >> INDEX_BIN_BITS, indexBin(v));
}

// The index map's size in pixels (four a texel), and whether pixel p lies inside it (its
// pixels past the image hold -1). The searches take the size once, outside their loops.
ivec2 indexPixels(isampler2D index) {
  return textureSize(index, 0) * ivec2(4, 1);
}

bool insidePixels(ivec2 p, ivec2 size) {
  return all(lessThan(uvec2(p), uvec2(size)));  // a negative coordinate is a huge uint
}

// The index map entry of pixel p, which must lie inside the index map's texels.
int indexValueAt(isampler2D index, ivec2 p) {
  return laneOf(texelFetch(index, ivec2(p.x >> 2, p.y), 0), p.x & 3);
}

// (node, bin) of pixel p, which must lie inside the index map's texels.
ivec2 indexAt(isampler2D index, ivec2 p) {
  return indexEntry(indexValueAt(index, p));
}
