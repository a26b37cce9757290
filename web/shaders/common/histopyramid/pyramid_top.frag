// Pass "pyramid.top": every mip of a HistoPyramid from PYRAMID_ATLAS on, in one pass. They lie
// side by side in an atlas right of mip 0 (histopyramid.js; pyramidTexel in histopyramid.glsl
// reads them): mip m at x = mip 0's width - (S >> (m - 1)), an (S >> m)-square, S = 2^(levels-1).
// u_below is the pyramid restricted to mip PYRAMID_ATLAS - 1 (TEXTURE_BASE/MAX_LEVEL), the last
// one pyramid.frag reduces; an atlas texel's four counts are the sums of that mip's texels under
// each of its children. The top mips are tiny: where there are many texels each sums few, and
// the one texel of the top sums the whole mip below the atlas. One pass instead of one a mip
// (each ≈ 0.15 ms on SwiftShader however small).
uniform isampler2D u_below;
uniform int u_levels;
uniform int u_atlasX;  // the atlas's first column in mip 0
out ivec4 o_count;

// The count under a k×k block of u_below from `first` (texels past its size count 0).
int blockCount(ivec2 first, int k, ivec2 size) {
  int n = 0;
  ivec2 end = min(first + k, size);
  for (int y = first.y; y < end.y; y++) {
    for (int x = first.x; x < end.x; x++) {
      ivec4 v = texelFetch(u_below, ivec2(x, y), 0);
      n += v.x + v.y + v.z + v.w;
    }
  }
  return n;
}

void main() {
  ivec2 f = ivec2(gl_FragCoord.xy);
  int side = 1 << (u_levels - 1);
  // Mip m's columns are those with side >> m < fromEnd ≤ side >> (m - 1), counted from the end
  // of mip 0; the last column (fromEnd 1) belongs to none.
  int fromEnd = u_atlasX + (side >> (PYRAMID_ATLAS - 1)) - f.x;
  o_count = ivec4(0);
  if (fromEnd <= 1) return;
  int m = PYRAMID_ATLAS;
  while ((side >> m) >= fromEnd) m++;
  ivec2 c = ivec2((side >> (m - 1)) - fromEnd, f.y);
  // Child d of cell c (mip m - 1) covers k×k texels of mip PYRAMID_ATLAS - 1 from d·k.
  int k = 1 << (m - PYRAMID_ATLAS);
  ivec2 size = textureSize(u_below, 0);
  ivec2 d = c * 2;
  o_count = ivec4(blockCount(d * k, k, size), blockCount((d + ivec2(1, 0)) * k, k, size),
                  blockCount((d + ivec2(0, 1)) * k, k, size),
                  blockCount((d + ivec2(1, 1)) * k, k, size));
}
