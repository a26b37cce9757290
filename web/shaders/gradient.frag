// Pass "gradient": integer Sobel gradient of the smoothed luma, computed once per pixel.
// The line atoms are projections of it (edge across / none along each hypothesis).
uniform isampler2D u_level;
out ivec4 o_gradient;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  ivec2 hi = textureSize(u_level, 0) - 1;
  int x0 = max(p.x - 1, 0), x2 = min(p.x + 1, hi.x);
  int y0 = max(p.y - 1, 0), y2 = min(p.y + 1, hi.y);
  int a = texelFetch(u_level, ivec2(x0, y0), 0).r;
  int b = texelFetch(u_level, ivec2(p.x, y0), 0).r;
  int c = texelFetch(u_level, ivec2(x2, y0), 0).r;
  int d = texelFetch(u_level, ivec2(x0, p.y), 0).r;
  int f = texelFetch(u_level, ivec2(x2, p.y), 0).r;
  int g = texelFetch(u_level, ivec2(x0, y2), 0).r;
  int h = texelFetch(u_level, ivec2(p.x, y2), 0).r;
  int i = texelFetch(u_level, ivec2(x2, y2), 0).r;
  int gx = (c + 2 * f + i) - (a + 2 * d + g);
  int gy = (g + 2 * h + i) - (a + 2 * b + c);
  o_gradient = ivec4(gx, gy, gx * gx + gy * gy, 0);
}
