// Pass "gradient.x": luma of the frame (exactly as luminance.frag) and the first, horizontal
// half of the separable gradient: (S·L, D·L) along the row, S smoothing and D derivative.
// Integer taps, so the GPU and the NumPy reference agree bit for bit.
uniform sampler2D u_frame;
uniform int u_smooth[7];
uniform int u_diff[7];
uniform int u_radius;          // taps 3-r .. 3+r are non-zero
out ivec4 o_half;

int luma(ivec2 p) {
  uvec3 c = uvec3(round(texelFetch(u_frame, p, 0).rgb * 255.0));
  return int((77u * c.r + 150u * c.g + 29u * c.b + 128u) >> 8u);
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  int x1 = textureSize(u_frame, 0).x - 1;
  int s = 0, d = 0, centre = 0;
  for (int i = 3 - u_radius; i <= 3 + u_radius; i++) {
    int y = luma(ivec2(clamp(p.x + i - 3, 0, x1), p.y));
    s += u_smooth[i] * y;
    d += u_diff[i] * y;
    if (i == 3) centre = y;
  }
  o_half = ivec4(s, d, centre, 0);
}
