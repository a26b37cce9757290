// Pass "smooth.y": vertical binomial sum of smooth.x, rounded back to 1/16 gray levels.
uniform isampler2D u_smoothX;
uniform int u_blur;
out ivec4 o_level;

int at(ivec2 p) { return texelFetch(u_smoothX, p, 0).r; }

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  int y1 = textureSize(u_smoothX, 0).y - 1;
  ivec4 c = texelFetch(u_smoothX, p, 0);
  int level = c.r;
  if (u_blur != 0) {
    int sum = at(ivec2(p.x, max(p.y - 2, 0))) + 4 * at(ivec2(p.x, max(p.y - 1, 0))) + 6 * c.r +
              4 * at(ivec2(p.x, min(p.y + 1, y1))) + at(ivec2(p.x, min(p.y + 2, y1)));
    level = (sum + 8) >> 4;
  }
  o_level = ivec4(level, c.g, 0, 0);  // g: the unsmoothed luma, for the contrast score
}
