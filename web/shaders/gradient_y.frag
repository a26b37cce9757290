// Pass "gradient.y": the second, vertical half: gx = S·(D·L), gy = D·(S·L), rounded by a
// right shift. The gradient is computed once; the line atoms are its projections.
// Reads gradient.x's four-pixel texels (see gradient_x.frag). Out: (gx, gy, |g|², luma).
// @include kernels.glsl
uniform isampler2D u_half;
uniform sampler2D u_frame;
out ivec4 o_gradient;

ivec2 sd(ivec2 p, int dy, int y1) {
  ivec4 t = texelFetch(u_half, ivec2(p.x >> 2, clamp(p.y + dy, 0, y1)), 0);
  int lane = p.x & 3;  // a select, not a dynamic index (slow on SwiftShader)
  uint h = uint(lane < 2 ? (lane == 0 ? t.x : t.y) : (lane == 2 ? t.z : t.w));
  return ivec2(int(h >> 16), int(h << 16) >> 16);
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  int y1 = textureSize(u_half, 0).y - 1;
  ivec2 r0 = KERNEL_RADIUS >= 3 ? sd(p, -3, y1) : ivec2(0);
  ivec2 r1 = KERNEL_RADIUS >= 2 ? sd(p, -2, y1) : ivec2(0);
  ivec2 r2 = sd(p, -1, y1);
  ivec2 r3 = sd(p, 0, y1);
  ivec2 r4 = sd(p, 1, y1);
  ivec2 r5 = KERNEL_RADIUS >= 2 ? sd(p, 2, y1) : ivec2(0);
  ivec2 r6 = KERNEL_RADIUS >= 3 ? sd(p, 3, y1) : ivec2(0);
  // (s, d) per row: gx smooths d down the column, gy differentiates s.
  int gx = KS0 * r0.y + KS1 * r1.y + KS2 * r2.y + KS3 * r3.y + KS4 * r4.y + KS5 * r5.y +
           KS6 * r6.y;
  int gy = KD0 * r0.x + KD1 * r1.x + KD2 * r2.x + KD4 * r4.x + KD5 * r5.x + KD6 * r6.x;
  if (KERNEL_SHIFT > 0) {
    gx = (gx + (1 << (KERNEL_SHIFT - 1))) >> KERNEL_SHIFT;
    gy = (gy + (1 << (KERNEL_SHIFT - 1))) >> KERNEL_SHIFT;
  }
  uvec3 c = uvec3(round(texelFetch(u_frame, p, 0).rgb * 255.0));
  int luma = int((77u * c.r + 150u * c.g + 29u * c.b + 128u) >> 8u);
  o_gradient = ivec4(gx, gy, gx * gx + gy * gy, luma);
}
