// Shared HistoPyramid traversal.
// Level 0 is the base mask (the atoms' is packed four pixels a texel, see atoms.frag; the line
// list's pyramid has none: starts.frag draws its level 1 from the node flags), read only where
// level 1 is drawn; level l ≥ 1 is mip l-1 of u_pyramid, whose texel c holds the counts of
// cell c's four children at level l-1 (x, y, z, w: Morton order; see pyramid.frag), so one
// fetch serves a step of a walk; u_levels is the top (1×1). One walk per output element: no
// atomics, so the order is fixed (Morton order of the base cells, then slot).
// Mips from PYRAMID_ATLAS on lie in an atlas right of mip 0 (histopyramid.js, filled by
// pyramid_top.frag): pyramidTexel reads any of them.
uniform isampler2D u_pyramid;
uniform int u_levels;

// Where mip m ≥ PYRAMID_ATLAS lies in mip 0: x = mip 0's width - (S >> (m - 1)), S the side
// of a square mip 0 (2^(u_levels - 1)), that is width - 2^(u_levels - m); its texels are an
// (S >> m)-square from there.
int atlasX(int m) {
  return textureSize(u_pyramid, 0).x - (1 << (u_levels - m));
}

// Texel c of mip m (pyramid level m + 1): the counts of cell c's four children.
ivec4 pyramidTexel(ivec2 c, int m) {
  if (m >= PYRAMID_ATLAS) return texelFetch(u_pyramid, ivec2(atlasX(m) + c.x, c.y), 0);
  return texelFetch(u_pyramid, c, m);
}

// The width of mip 0 without the atlas: the base cells' columns.
int pyramidBaseWidth() {
  return u_levels > PYRAMID_ATLAS ? atlasX(PYRAMID_ATLAS) : textureSize(u_pyramid, 0).x;
}

// The traversal order as a number: the bits of c.x and c.y interleaved, x lowest (Morton order,
// as harness/reference/common.py's morton_order), c < 2^15. Children (0,0), (1,0), (0,1), (1,1) of a
// cell are its keys ·4 + 0 .. 3.
int mortonKey(ivec2 c) {
  ivec2 v = c;  // multiplications, not shifts: cheaper on SwiftShader (packed.glsl)
  v = (v | (v * 256)) & 0x00ff00ff;
  v = (v | (v * 16)) & 0x0f0f0f0f;
  v = (v | (v * 4)) & 0x33333333;
  v = (v | (v * 2)) & 0x55555555;
  return v.x | (v.y * 2);
}

int total4(ivec4 v) {
  return v.x + v.y + v.z + v.w;
}

int pyramidTotal() {
  return total4(pyramidTexel(ivec2(0), u_levels - 1));
}

// The counts of the cells before cell c (of `level`) among its siblings: their parent's
// texel (at `parent` = c >> 1, which the caller's walk up has at hand), the components before
// c's (Morton order).
int siblingsBefore(ivec2 c, ivec2 parent, int level) {
  ivec4 v = pyramidTexel(parent, level);
  int odd = c.y & 1;  // (1, 0): x; (0, 1): x + y; (1, 1): x + y + z (no shift, no division)
  return (v.x + v.y) * odd + (c.x & 1) * (odd != 0 ? v.z : v.x);
}

// One step down: of the children (counts v.x, v.y, v.z and the rest) of the cell `node`, the
// one holding element r, and r's rank inside it — without branches.
void descend(inout ivec2 node, inout int r, ivec4 v) {
  int s2 = v.x + v.y, s3 = s2 + v.z;
  bool b1 = r >= v.x, b2 = r >= s2, b3 = r >= s3;
  r -= b3 ? s3 : (b2 ? s2 : (b1 ? v.x : 0));
  // The child is c = b1 + b2 + b3 (b3 implies b2, b2 implies b1): x bit c & 1, y bit c >> 1.
  node = node + node + ivec2(int(b1 != b2 || b3), int(b2));
}

// The base pixel holding element `index` (< pyramidTotal()); `rest` is its rank among that
// pixel's set bits. One fetch a level: the children's counts of the cell the walk is in.
ivec2 pyramidFind(int index, out int rest) {
  ivec2 node = ivec2(0);
  int r = index;
  // The atlas's mips (pyramidTexel), with the atlas's geometry taken once, not per level.
  // atlasX(level) = end - 2^(u_levels - level): that width doubles as the walk goes down a
  // level (a running value: a shift costs as much as seven additions, packed.glsl).
  int end = textureSize(u_pyramid, 0).x;
  int width = 2;  // 2^(u_levels - level) at the top, level = u_levels - 1
  for (int level = u_levels - 1; level >= PYRAMID_ATLAS; level--) {
    descend(node, r, texelFetch(u_pyramid, ivec2(end - width + node.x, node.y), 0));
    width += width;
  }
  for (int level = min(u_levels, PYRAMID_ATLAS) - 1; level >= 0; level--) {
    descend(node, r, texelFetch(u_pyramid, node, level));
  }
  rest = r;
  return node;
}
