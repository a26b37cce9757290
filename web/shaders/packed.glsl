// Four pixels per texel (prepended by the loader: see "@include" in gl.js). The gradient
// passes keep a row's pixels 4x .. 4x+3 in the four components of one ivec4 texel, each a pair
// of 16-bit signed halves: high << 16 | (low & 0xffff). The pairs fit: |half| < 2^15 by the
// bounds in gradient_x.frag and gradient_y.frag.

int pack2(int high, int low) {
  return int((uint(high) << 16) | (uint(low) & 0xffffu));
}

ivec4 pack2(ivec4 high, ivec4 low) {
  return ivec4((uvec4(high) << 16) | (uvec4(low) & 0xffffu));
}

// (high, low) of a packed pair, sign-extended.
ivec2 unpack2(int v) {
  return ivec2(v >> 16, (v << 16) >> 16);
}

ivec4 high4(ivec4 v) {
  return v >> 16;
}

ivec4 low4(ivec4 v) {
  return (v << 16) >> 16;
}

// Component `lane` (0..3) of a texel: selects, not a dynamic index (slow on SwiftShader).
int laneOf(ivec4 t, int lane) {
  return lane < 2 ? (lane == 0 ? t.x : t.y) : (lane == 2 ? t.z : t.w);
}

// The packed pair of pixel p in a four-pixels-per-texel texture.
ivec2 pixelPair(isampler2D tex, ivec2 p) {
  return unpack2(laneOf(texelFetch(tex, ivec2(p.x >> 2, p.y), 0), p.x & 3));
}
