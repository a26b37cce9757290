// Pass "gradient.y": the second, vertical half: gx = S·(D·L), gy = D·(S·L), rounded by a
// right shift. The gradient is computed once; the line atoms are its projections.
// Out: (gx, gy, |g|², luma).
uniform isampler2D u_half;
uniform int u_smooth[7];
uniform int u_diff[7];
uniform int u_radius;
uniform int u_shift;
out ivec4 o_gradient;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  int y1 = textureSize(u_half, 0).y - 1;
  int gx = 0, gy = 0, centre = 0;
  for (int i = 3 - u_radius; i <= 3 + u_radius; i++) {
    ivec4 h = texelFetch(u_half, ivec2(p.x, clamp(p.y + i - 3, 0, y1)), 0);
    gx += u_smooth[i] * h.y;
    gy += u_diff[i] * h.x;
    if (i == 3) centre = h.z;
  }
  if (u_shift > 0) {
    int half_ = 1 << (u_shift - 1);
    gx = (gx + half_) >> u_shift;
    gy = (gy + half_) >> u_shift;
  }
  o_gradient = ivec4(gx, gy, gx * gx + gy * gy, centre);
}
