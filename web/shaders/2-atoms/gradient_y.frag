// Pass "gradient.y": the second, vertical half of the gradient, four pixels per fragment (the
// target is ⌈W/4⌉ wide, as gradient.x's): gx = S·(D·L), gy = D·(S·L) down the column, rounded
// by a right shift. The gradient is computed once; the line atoms are its projections.
// Out, lane c = pixel 4x + c: the pair (gx, gy) (packed.glsl; |gx|, |gy| ≤ 64·255 < 2^15).
// @include 2-atoms/kernels.glsl
// @include common/packed.glsl
uniform isampler2D u_half;
#if BLUR == 3
uniform isampler2D u_noise;  // z: the kernel the frame takes, 1–3 (kernels.glsl)
#endif
out ivec4 o_gradient;

// high4(a) - high4(b) with one shift instead of two (a shift costs about seven additions on
// SwiftShader, packed.glsl): v = (v >> 16) · 2^16 + (v & 0xffff) for every int v, so the
// difference less that of the low halves is exactly (high4(a) - high4(b)) · 2^16 (a and b lie
// in [0, 2^31), since the s halves lie in [0, 128·255]).
ivec4 highDifference(ivec4 a, ivec4 b) {
  return ((a - b) - ((a & 0xffff) - (b & 0xffff))) >> 16;
}

// (s, d) per row: gx smooths d down the column, gy differentiates s. S is symmetric and D
// antisymmetric (kernels.glsl): one multiplication per pair of rows (SwiftShader's JIT does
// not factor them itself). The d halves of two rows add in their packed form, since the low
// 16 bits of a sum are the sum of the low halves and |d| ≤ 48·255, so two fit (dPair: the
// second row's low half alone, so that the sum stays below 2^31 whatever the s halves); the s
// halves subtract after their shift. Then the rounding right shift (a zero shift: none); gx's
// folds into its packing, as ((x + h) >> s) · 2^16 = ((x + h) & -2^s) · 2^(16 - s): masks and
// a multiplication instead of a shift (packed.glsl). For kernels.glsl's KERNEL_k(M).
#define COLUMN(c, s1, s2, s3, s4, d1, d2, d3, d4, shift) columnPass( \
  c * low4(r4) + s1 * dPair(r3, r5) + s2 * dPair(r2, r6) + s3 * dPair(r1, r7) \
    + s4 * dPair(r0, r8), \
  d1 * highDifference(r5, r3) + d2 * highDifference(r6, r2) + d3 * highDifference(r7, r1) \
    + d4 * highDifference(r8, r0), \
  shift)

// The sum of two rows' d halves: low4 of a + the low half of b (≥ 0, < 2^16), below 2^31.
ivec4 dPair(ivec4 a, ivec4 b) {
  return low4(a + (b & 0xffff));
}

ivec4 columnPass(ivec4 gx, ivec4 gy, int shift) {
  if (shift == 0) return pack2(gx, gy);
  int half_ = 1 << (shift - 1);
  return ((gx + half_) & -(1 << shift)) * (65536 >> shift) + (((gy + half_) >> shift) & 0xffff);
}

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  int y1 = textureSize(u_half, 0).y - 1;
  ivec4 zero = ivec4(0);
  ivec4 r0 = KERNEL_RADIUS >= 4 ? texelFetch(u_half, ivec2(o.x, max(o.y - 4, 0)), 0) : zero;
  ivec4 r1 = KERNEL_RADIUS >= 3 ? texelFetch(u_half, ivec2(o.x, max(o.y - 3, 0)), 0) : zero;
  ivec4 r2 = KERNEL_RADIUS >= 2 ? texelFetch(u_half, ivec2(o.x, max(o.y - 2, 0)), 0) : zero;
  ivec4 r3 = texelFetch(u_half, ivec2(o.x, max(o.y - 1, 0)), 0);
  ivec4 r4 = texelFetch(u_half, o, 0);
  ivec4 r5 = texelFetch(u_half, ivec2(o.x, min(o.y + 1, y1)), 0);
  ivec4 r6 = KERNEL_RADIUS >= 2 ? texelFetch(u_half, ivec2(o.x, min(o.y + 2, y1)), 0) : zero;
  ivec4 r7 = KERNEL_RADIUS >= 3 ? texelFetch(u_half, ivec2(o.x, min(o.y + 3, y1)), 0) : zero;
  ivec4 r8 = KERNEL_RADIUS >= 4 ? texelFetch(u_half, ivec2(o.x, min(o.y + 4, y1)), 0) : zero;
#if BLUR == 3
  FRAME_TAPS(u_noise)
  o_gradient = FRAME_KERNEL(COLUMN);
#elif BLUR == 0
  o_gradient = KERNEL_0(COLUMN);
#elif BLUR == 1
  o_gradient = KERNEL_1(COLUMN);
#else
  o_gradient = KERNEL_2(COLUMN);
#endif
}
