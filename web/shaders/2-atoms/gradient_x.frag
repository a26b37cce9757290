// Pass "gradient.x": luma of the frame (exactly as luminance.frag) and the first, horizontal
// half of the separable gradient: (S·L, D·L) along the row, S smoothing and D derivative.
// Integer taps, so the GPU and the NumPy reference agree bit for bit. Four pixels per fragment
// (the target is ⌈W/4⌉ wide): 4 + 2r luma fetches serve four outputs instead of 4·(1 + 2r).
// Component c holds pixel 4x + c as the pair (S·L, D·L) (packed.glsl): 0 ≤ S·L ≤ 128·255 and
// |D·L| ≤ 48·255 fit 16 bits each. The kernel of the `blur` option is compiled in (BLUR, see
// kernels.glsl), so everything unrolls into registers; `blur` 3 takes the taps of the one the
// frame takes from pass noise (u_noise) as values.
// @include 2-atoms/kernels.glsl
// @include 1-luminance/luma.glsl
// @include common/packed.glsl
uniform sampler2D u_frame;
#if BLUR == 3
uniform isampler2D u_noise;  // z: the kernel the frame takes, 1–3 (kernels.glsl)
#endif
out ivec4 o_half;

int luma(int x, int y, int x1) {
  return lumaAt(u_frame, ivec2(clamp(x, 0, x1), y));
}

// One output (S·L, D·L) packed, from row samples L[0..8] = luma at c - 4 .. c + 4. S is
// symmetric and D antisymmetric (kernels.glsl): one multiplication per pair of samples.
#define TAPS(L, c, s1, s2, s3, s4, d1, d2, d3, d4) pack2( \
  c * L[4] + s1 * (L[3] + L[5]) + s2 * (L[2] + L[6]) + s3 * (L[1] + L[7]) + s4 * (L[0] + L[8]), \
  d1 * (L[5] - L[3]) + d2 * (L[6] - L[2]) + d3 * (L[7] - L[1]) + d4 * (L[8] - L[0]))
// The four outputs of a fragment from its samples l0..l11, for kernels.glsl's KERNEL_k(M).
#define ROW(c, s1, s2, s3, s4, d1, d2, d3, d4, shift) ivec4( \
  TAPS(int[9](l0, l1, l2, l3, l4, l5, l6, l7, l8), c, s1, s2, s3, s4, d1, d2, d3, d4), \
  TAPS(int[9](l1, l2, l3, l4, l5, l6, l7, l8, l9), c, s1, s2, s3, s4, d1, d2, d3, d4), \
  TAPS(int[9](l2, l3, l4, l5, l6, l7, l8, l9, l10), c, s1, s2, s3, s4, d1, d2, d3, d4), \
  TAPS(int[9](l3, l4, l5, l6, l7, l8, l9, l10, l11), c, s1, s2, s3, s4, d1, d2, d3, d4))

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  int x1 = textureSize(u_frame, 0).x - 1;
  int x0 = o.x * 4 - 4;
  // Samples x0 .. x0 + 11; the zero taps of the smaller kernels are never fetched.
  int l0 = KERNEL_RADIUS >= 4 ? luma(x0, o.y, x1) : 0;
  int l1 = KERNEL_RADIUS >= 3 ? luma(x0 + 1, o.y, x1) : 0;
  int l2 = KERNEL_RADIUS >= 2 ? luma(x0 + 2, o.y, x1) : 0;
  int l3 = luma(x0 + 3, o.y, x1);
  int l4 = luma(x0 + 4, o.y, x1);
  int l5 = luma(x0 + 5, o.y, x1);
  int l6 = luma(x0 + 6, o.y, x1);
  int l7 = luma(x0 + 7, o.y, x1);
  int l8 = luma(x0 + 8, o.y, x1);
  int l9 = KERNEL_RADIUS >= 2 ? luma(x0 + 9, o.y, x1) : 0;
  int l10 = KERNEL_RADIUS >= 3 ? luma(x0 + 10, o.y, x1) : 0;
  int l11 = KERNEL_RADIUS >= 4 ? luma(x0 + 11, o.y, x1) : 0;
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
