// @include common/nodes.glsl
// @include common/histopyramid/histopyramid.glsl
// @include common/packed.glsl
// Pass "rank": the node index map, pixel → (node index, bin), four pixels per fragment (the
// target is ⌈W/4⌉ wide; lane c holds pixel 4x + c as node · 128 + bin, see indexEntry in
// packed.glsl). A pixel's node index is its rank in the HistoPyramid order: the counts of the
// cells before it among its siblings, summed up the pyramid (one fetch a level: the parent's
// texel) — inside its block, plus the block's prefix from "blocks". The fragment's four pixels
// lie in two sibling cells of level 1, so one walk serves all four: the inverse of "gather",
// without a scatter.
// Out: per lane node << 7 | bin, or -1 where there is no atom (or it is beyond the node list).
uniform isampler2D u_nodes;  // gather's node list: (x, y, bin, 0)
uniform isampler2D u_blockPrefix;
uniform int u_blockLevel;
uniform int u_capacity;  // nodes the node list can hold; atoms beyond it are left out
out ivec4 o_index;

// Lane c's entry for the atom of rank r (mask 1), or -1 (mask 0, or beyond the node list).
// The bin is fetched behind the test: SwiftShader skips a fetch that no fragment of a 2×2
// group needs (its arithmetic runs anyway), and atoms are sparse.
int entry(int mask, int r) {
  int v = -1;
  if (mask != 0 && r < u_capacity) v = indexEntryOf(r, texelFetch(u_nodes, nodeTexel(r), 0).z);
  return v;
}

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  // The level-1 cells of pixels 4x, 4x+1 (c) and 4x+2, 4x+3 (c + (1, 0)): their texels of mip
  // 0 hold the four pixels' own masks (Morton order: the row's pair is x, y or z, w).
  ivec2 c = ivec2(2 * o.x, o.y >> 1);
  ivec2 size = ivec2(pyramidBaseWidth(), textureSize(u_pyramid, 0).y);  // not the atlas
  ivec4 k0 = texelFetch(u_pyramid, min(c, size - 1), 0);
  ivec4 k1 = texelFetch(u_pyramid, min(c + ivec2(1, 0), size - 1), 0) * int(c.x + 1 < size.x);
  bool odd = (o.y & 1) == 1;
  ivec4 mask = odd ? ivec4(k0.zw, k1.zw) : ivec4(k0.xy, k1.xy);
  o_index = ivec4(-1);
  if (all(equal(mask, ivec4(0)))) return;  // no atom among the four: two fetches and out
  // Rank of cell c: its siblings before it at levels 1 .. blockLevel-1 (at most three steps),
  // then its block's prefix. Cell c + (1, 0) is c's next sibling: it follows c's count. The
  // ancestors are shifted once each (a shift costs as much as seven additions, packed.glsl).
  ivec2 c1 = c >> 1, c2 = c1 >> 1, c3 = c2 >> 1;
  int rank = 0;
  if (u_blockLevel > 1) rank += siblingsBefore(c, c1, 1);
  if (u_blockLevel > 2) rank += siblingsBefore(c1, c2, 2);
  if (u_blockLevel > 3) rank += siblingsBefore(c2, c3, 3);
  // The block: c >> (u_blockLevel - 1), u_blockLevel ≤ 4.
  ivec2 block = u_blockLevel > 3 ? c3 : (u_blockLevel > 2 ? c2 : (u_blockLevel > 1 ? c1 : c));
  rank += texelFetch(u_blockPrefix, block, 0).r;
  int rank1 = rank + total4(k0);
  // Within a cell, the pixels before one: on an odd row, the whole even row of the cell first.
  ivec2 before = odd ? ivec2(k0.x + k0.y, k1.x + k1.y) : ivec2(0);
  o_index = ivec4(entry(mask.x, rank + before.x), entry(mask.y, rank + before.x + mask.x),
                  entry(mask.z, rank1 + before.y), entry(mask.w, rank1 + before.y + mask.z));
}
