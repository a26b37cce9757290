// @include nodes.glsl
// @include histopyramid.glsl
// Pass "rank": the node index map, pixel → (node index, bin). A pixel's node index is its
// rank in the HistoPyramid order: the counts of the cells before it among its siblings, summed
// up the pyramid (one fetch a level: the parent's texel) — inside its block, plus the block's
// prefix from "blocks". The inverse of "gather", without a scatter.
// Out: (node, bin, 0, 0), or (-1, -1) where there is no atom.
uniform isampler2D u_nodes;  // gather's node list: (x, y, bin, 0)
uniform isampler2D u_blockPrefix;
uniform int u_blockLevel;
uniform int u_capacity;  // nodes the node list can hold; atoms beyond it are left out
out ivec4 o_index;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  o_index = ivec4(-1, -1, 0, 0);
  if (texelFetch(u_base, p, 0).r == 0) return;  // no atom: one fetch and out
  // A block is 16×16 pixels (u_blockLevel 4; less on an image smaller than that, see
  // pyramid.blockLevel): at most four steps, unrolled.
  int rank = siblingsBefore(p, 0);
  if (u_blockLevel > 1) rank += siblingsBefore(p >> 1, 1);
  if (u_blockLevel > 2) rank += siblingsBefore(p >> 2, 2);
  if (u_blockLevel > 3) rank += siblingsBefore(p >> 3, 3);
  rank += texelFetch(u_blockPrefix, p >> u_blockLevel, 0).r;
  if (rank < u_capacity) o_index = ivec4(rank, texelFetch(u_nodes, nodeTexel(rank), 0).z, 0, 0);
}
