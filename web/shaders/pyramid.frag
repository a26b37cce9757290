// Pass "pyramid": one HistoPyramid reduction level. Each texel holds the counts of its 2×2
// children (x, y, z, w = the children (0,0), (1,0), (0,1), (1,1): Morton order), so a walk
// down the pyramid reads one texel per level, and the texel's own count is their sum.
// Level 1 reads the base level, a W×H bit mask (atoms: bit 0; starts: bits 0 and 1 for the two
// slots of a pixel), and counts bits; higher levels read the mip level below in the same
// texture, restricted to it with TEXTURE_BASE/MAX_LEVEL.
uniform isampler2D u_below;
uniform int u_fromMask;
out ivec4 o_count;

int count(ivec2 c, ivec2 size) {
  ivec4 v = texelFetch(u_below, min(c, size - 1), 0);
  int n = u_fromMask != 0 ? (v.x & 1) + (v.x >> 1) : v.x + v.y + v.z + v.w;
  return n * int(all(lessThan(c, size)));
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy) * 2;
  ivec2 size = textureSize(u_below, 0);
  o_count = ivec4(count(p, size), count(p + ivec2(1, 0), size), count(p + ivec2(0, 1), size),
                  count(p + ivec2(1, 1), size));
}
