// Pass "smooth.x": luma of the frame (as luminance.frag) and its horizontal binomial sum.
// With u_blur = 0 it passes 16·Y through, so both paths end in 1/16 gray levels.
uniform sampler2D u_frame;
uniform int u_blur;
out ivec4 o_level;

int luma(ivec2 p) {
  uvec3 c = uvec3(round(texelFetch(u_frame, p, 0).rgb * 255.0));
  return int((77u * c.r + 150u * c.g + 29u * c.b + 128u) >> 8u);
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  int x1 = textureSize(u_frame, 0).x - 1;
  int y = luma(p);
  int sum = 16 * y;
  if (u_blur != 0) {
    sum = luma(ivec2(max(p.x - 2, 0), p.y)) + 4 * luma(ivec2(max(p.x - 1, 0), p.y)) + 6 * y +
          4 * luma(ivec2(min(p.x + 1, x1), p.y)) + luma(ivec2(min(p.x + 2, x1), p.y));
  }
  o_level = ivec4(sum, y, 0, 0);
}
