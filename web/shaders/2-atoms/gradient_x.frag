// Pass "gradient.x": luma of the frame (exactly as luminance.frag) and the first, horizontal
// half of the separable gradient: (S·L, D·L) along the row, S smoothing and D derivative.
// Integer taps, so the GPU and the NumPy reference agree bit for bit. Four pixels per fragment
// (the target is ⌈W/4⌉ wide): 4 + 2r luma fetches serve four outputs instead of 4·(1 + 2r).
// Component c holds pixel 4x + c as the pair (S·L, D·L) (packed.glsl): 0 ≤ S·L ≤ 64·255 and
// |D·L| ≤ 10·255 fit 16 bits each. The kernel of the `blur` option is compiled in (BLUR, see
// kernels.glsl), so everything unrolls into registers.
// @include 2-atoms/kernels.glsl
// @include 1-luminance/luma.glsl
// @include common/packed.glsl
uniform sampler2D u_frame;
out ivec4 o_half;

int luma(int x, int y, int x1) {
  return lumaAt(u_frame, ivec2(clamp(x, 0, x1), y));
}

// Tap i (0..6) of the kernels, row sample k = c + i.
#define TAPS(S, D, L) \
  S = KS0 * L[0] + KS1 * L[1] + KS2 * L[2] + KS3 * L[3] + KS4 * L[4] + KS5 * L[5] + KS6 * L[6]; \
  D = KD0 * L[0] + KD1 * L[1] + KD2 * L[2] + KD4 * L[4] + KD5 * L[5] + KD6 * L[6];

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
  int s, d;
  ivec4 out_;
  int w0[7] = int[7](l0, l1, l2, l3, l4, l5, l6);
  TAPS(s, d, w0) out_.x = pack2(s, d);
  int w1[7] = int[7](l1, l2, l3, l4, l5, l6, l7);
  TAPS(s, d, w1) out_.y = pack2(s, d);
  int w2[7] = int[7](l2, l3, l4, l5, l6, l7, l8);
  TAPS(s, d, w2) out_.z = pack2(s, d);
  int w3[7] = int[7](l3, l4, l5, l6, l7, l8, l9);
  TAPS(s, d, w3) out_.w = pack2(s, d);
  o_half = out_;
}
