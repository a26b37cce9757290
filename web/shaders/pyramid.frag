// Pass "pyramid": one HistoPyramid reduction level — each texel sums its 2×2 children.
// Level 1 reads the base level, a W×H bit mask (atoms: bit 0; starts: bits 0 and 1 for the two
// slots of a pixel), and counts bits; higher levels read the mip level below in the same
// texture, restricted to it with TEXTURE_BASE/MAX_LEVEL.
uniform isampler2D u_below;
uniform int u_fromMask;
out ivec4 o_count;

int count(ivec2 c, ivec2 size) {
  if (c.x >= size.x || c.y >= size.y) return 0;
  int v = texelFetch(u_below, c, 0).r;
  return u_fromMask != 0 ? (v & 1) + (v >> 1) : v;
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy) * 2;
  ivec2 size = textureSize(u_below, 0);
  o_count = ivec4(count(p, size) + count(p + ivec2(1, 0), size) +
                  count(p + ivec2(0, 1), size) + count(p + ivec2(1, 1), size), 0, 0, 0);
}
