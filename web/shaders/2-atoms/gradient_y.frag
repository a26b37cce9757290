// Pass "gradient.y": the second, vertical half of the gradient, four pixels per fragment (the
// target is ⌈W/4⌉ wide, as gradient.x's): gx = S·(D·L), gy = D·(S·L) down the column, rounded
// by a right shift. The gradient is computed once; the line atoms are its projections.
// Out, lane c = pixel 4x + c: the pair (gx, gy) (packed.glsl; |gx|, |gy| ≤ 64·255 < 2^15).
// @include 2-atoms/kernels.glsl
// @include common/packed.glsl
uniform isampler2D u_half;
out ivec4 o_gradient;

// high4(a) - high4(b) with one shift instead of two (a shift costs about seven additions on
// SwiftShader, packed.glsl): v = (v >> 16) · 2^16 + (v & 0xffff) for every int v, so the
// difference less that of the low halves is exactly (high4(a) - high4(b)) · 2^16 (< 2^31:
// the s halves lie in [0, 2^14)).
ivec4 highDifference(ivec4 a, ivec4 b) {
  return ((a - b) - ((a & 0xffff) - (b & 0xffff))) >> 16;
}

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  int y1 = textureSize(u_half, 0).y - 1;
  ivec4 r0 = KERNEL_RADIUS >= 3 ? texelFetch(u_half, ivec2(o.x, max(o.y - 3, 0)), 0) : ivec4(0);
  ivec4 r1 = KERNEL_RADIUS >= 2 ? texelFetch(u_half, ivec2(o.x, max(o.y - 2, 0)), 0) : ivec4(0);
  ivec4 r2 = texelFetch(u_half, ivec2(o.x, max(o.y - 1, 0)), 0);
  ivec4 r3 = texelFetch(u_half, o, 0);
  ivec4 r4 = texelFetch(u_half, ivec2(o.x, min(o.y + 1, y1)), 0);
  ivec4 r5 = KERNEL_RADIUS >= 2 ? texelFetch(u_half, ivec2(o.x, min(o.y + 2, y1)), 0) : ivec4(0);
  ivec4 r6 = KERNEL_RADIUS >= 3 ? texelFetch(u_half, ivec2(o.x, min(o.y + 3, y1)), 0) : ivec4(0);
  // (s, d) per row: gx smooths d down the column, gy differentiates s. S is symmetric and D
  // antisymmetric (kernels.glsl): one multiplication per pair of rows (SwiftShader's JIT does
  // not factor them itself). The d halves of two rows add in their packed form, since the low
  // 16 bits of a sum are the sum of the low halves and |d| ≤ 20·255, so two fit; the s halves
  // subtract after their shift.
  ivec4 gx = KS0 * low4(r0 + r6) + KS1 * low4(r1 + r5) + KS2 * low4(r2 + r4) + KS3 * low4(r3);
  ivec4 gy = KD4 * highDifference(r4, r2) + KD5 * highDifference(r5, r1) +
             KD6 * highDifference(r6, r0);
  if (KERNEL_SHIFT > 0) {
    // Rounded by a right shift; gx's folds into its packing, as ((x + h) >> s) · 2^16 =
    // ((x + h) & -2^s) · 2^(16 - s): masks and a multiplication instead of a shift (packed.glsl).
    const int half_ = 1 << (KERNEL_SHIFT - 1);
    o_gradient = ((gx + half_) & -(1 << KERNEL_SHIFT)) * (65536 >> KERNEL_SHIFT) +
                 (((gy + half_) >> KERNEL_SHIFT) & 0xffff);
  } else {
    o_gradient = pack2(gx, gy);
  }
}
