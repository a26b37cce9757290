// Pass "gradient.x": luma of the frame (exactly as luminance.frag) and the first, horizontal
// half of the separable gradient: (S·L, D·L) along the row, S smoothing and D derivative.
// Integer taps, so the GPU and the NumPy reference agree bit for bit. Four pixels per fragment
// (the target is ⌈W/4⌉ wide): 4 + 2r luma fetches serve four outputs instead of 4·(1 + 2r).
// Component c holds pixel 4x + c as the pair (S·L, D·L) (packed.glsl): 0 ≤ S·L ≤ 64·255 and
// |D·L| ≤ 10·255 fit 16 bits each. The kernel of the `blur` option is compiled in (BLUR, see
// kernels.glsl), so everything unrolls into registers; `blur` 3 compiles two and reads which
// one the frame takes from pass noise (u_noise).
// @include 2-atoms/kernels.glsl
// @include 1-luminance/luma.glsl
// @include common/packed.glsl
uniform sampler2D u_frame;
#if BLUR == 3
uniform isampler2D u_noise;  // z: 1 where the frame takes the 5×5 kernel, 0 the 7×7
#endif
out ivec4 o_half;

int luma(int x, int y, int x1) {
  return lumaAt(u_frame, ivec2(clamp(x, 0, x1), y));
}

// One output (S·L, D·L) packed, from row samples L[0..6] = luma at c - 3 .. c + 3. S is
// symmetric and D antisymmetric (kernels.glsl): one multiplication per pair of samples.
#define TAPS(L, s0, s1, s2, s3, s4, s5, s6, d0, d1, d2, d4, d5, d6) pack2( \
  s0 * (L[0] + L[6]) + s1 * (L[1] + L[5]) + s2 * (L[2] + L[4]) + s3 * L[3], \
  d4 * (L[4] - L[2]) + d5 * (L[5] - L[1]) + d6 * (L[6] - L[0]))
// The four outputs of a fragment from its samples l0..l9, for kernels.glsl's KERNEL_k(M).
#define ROW(s0, s1, s2, s3, s4, s5, s6, d0, d1, d2, d4, d5, d6, shift) ivec4( \
  TAPS(int[7](l0, l1, l2, l3, l4, l5, l6), s0, s1, s2, s3, s4, s5, s6, d0, d1, d2, d4, d5, d6), \
  TAPS(int[7](l1, l2, l3, l4, l5, l6, l7), s0, s1, s2, s3, s4, s5, s6, d0, d1, d2, d4, d5, d6), \
  TAPS(int[7](l2, l3, l4, l5, l6, l7, l8), s0, s1, s2, s3, s4, s5, s6, d0, d1, d2, d4, d5, d6), \
  TAPS(int[7](l3, l4, l5, l6, l7, l8, l9), s0, s1, s2, s3, s4, s5, s6, d0, d1, d2, d4, d5, d6))

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  int x1 = textureSize(u_frame, 0).x - 1;
  int x0 = o.x * 4 - 3;
  // Samples x0 .. x0 + 9; the zero taps of the smaller kernels are never fetched.
  int l0 = KERNEL_RADIUS >= 3 ? luma(x0, o.y, x1) : 0;
  int l1 = KERNEL_RADIUS >= 2 ? luma(x0 + 1, o.y, x1) : 0;
  int l2 = luma(x0 + 2, o.y, x1);
  int l3 = luma(x0 + 3, o.y, x1);
  int l4 = luma(x0 + 4, o.y, x1);
  int l5 = luma(x0 + 5, o.y, x1);
  int l6 = luma(x0 + 6, o.y, x1);
  int l7 = luma(x0 + 7, o.y, x1);
  int l8 = KERNEL_RADIUS >= 2 ? luma(x0 + 8, o.y, x1) : 0;
  int l9 = KERNEL_RADIUS >= 3 ? luma(x0 + 9, o.y, x1) : 0;
#if BLUR == 3
  FRAME_TAPS(u_noise)
  o_half = FRAME_KERNEL(ROW);
#elif BLUR == 0
  o_half = KERNEL_0(ROW);
#elif BLUR == 1
  o_half = KERNEL_1(ROW);
#else
  o_half = KERNEL_2(ROW);
#endif
}
