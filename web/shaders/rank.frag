// @include histopyramid.glsl
// Pass "rank": the node index map, pixel → (node index, bin). A pixel's node index is its
// rank in the HistoPyramid order: the counts of the cells before it among its siblings, summed
// up the pyramid (at most 3 fetches a level) — inside its block, plus the block's prefix from
// "blocks". The inverse of "gather", without a scatter.
// Out: (node, bin, 0, 0), or (-1, -1) where there is no atom.
uniform sampler2D u_atoms;
uniform isampler2D u_blockPrefix;
uniform int u_blockLevel;
uniform int u_capacity;  // nodes the node list can hold; atoms beyond it are left out
out ivec4 o_index;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  o_index = ivec4(-1, -1, 0, 0);
  if (texelFetch(u_base, p, 0).r == 0) return;  // no atom: one fetch and out
  int rank = 0;
  ivec2 cell = p;
  for (int level = 0; level < u_blockLevel; level++) {
    ivec2 first = (cell >> 1) << 1;
    int self = (cell.x & 1) + 2 * (cell.y & 1);
    for (int c = 0; c < self; c++) rank += pyramidCell(first + ivec2(c & 1, c >> 1), level);
    cell >>= 1;
  }
  rank += texelFetch(u_blockPrefix, cell, 0).r;
  if (rank < u_capacity) o_index = ivec4(rank, int(texelFetch(u_atoms, p, 0).z), 0, 0);
}
