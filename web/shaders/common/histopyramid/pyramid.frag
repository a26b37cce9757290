// Pass "pyramid": one HistoPyramid reduction level. Each texel holds the counts of its 2×2
// children (x, y, z, w = the children (0,0), (1,0), (0,1), (1,1): Morton order), so a walk
// down the pyramid reads one texel per level, and the texel's own count is their sum.
// Level 1 reads the base level, a W×H bit mask (PYRAMID_BASE 1; bits 0 and 1: the primitive
// stage's lists), or the atoms' mask of four pixels per texel (PYRAMID_BASE 2), and counts
// bits; higher levels (PYRAMID_BASE 0) read the mip level below in the same texture, restricted
// to it with TEXTURE_BASE/MAX_LEVEL. One program for each: SwiftShader runs both sides of a
// branch (masked), so a uniform choosing between them would pay for both.
#ifndef PYRAMID_BASE
#define PYRAMID_BASE 0
#endif
uniform isampler2D u_below;
out ivec4 o_count;

int count(ivec2 c, ivec2 size) {
  ivec4 v = texelFetch(u_below, min(c, size - 1), 0);
  int n = PYRAMID_BASE != 0 ? (v.x & 1) + (v.x >> 1) : v.x + v.y + v.z + v.w;
  return n * int(all(lessThan(c, size)));
}

// Level 1 over a base of four pixels per texel (PYRAMID_BASE 2: bit c of texel (x, y) is pixel
// (4x + c, y), see atoms.frag): the cell's two rows are two fetches.
ivec4 packedCounts(ivec2 cell, ivec2 size) {
  ivec2 t = ivec2(cell.x >> 1, cell.y * 2);
  int shift = (cell.x & 1) * 2;
  int top = texelFetch(u_below, t, 0).x >> shift;
  int bottom = (texelFetch(u_below, min(t + ivec2(0, 1), size - 1), 0).x >> shift) *
               int(t.y + 1 < size.y);
  return ivec4(top, top >> 1, bottom, bottom >> 1) & 1;
}

void main() {
  ivec2 cell = ivec2(gl_FragCoord.xy);
  ivec2 p = cell * 2;
  ivec2 size = textureSize(u_below, 0);
#if PYRAMID_BASE == 2
  o_count = packedCounts(cell, size);
#else
  o_count = ivec4(count(p, size), count(p + ivec2(1, 0), size), count(p + ivec2(0, 1), size),
                  count(p + ivec2(1, 1), size));
#endif
}
