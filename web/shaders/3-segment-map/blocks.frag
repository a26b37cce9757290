// @include common/histopyramid/histopyramid.glsl
// Pass "blocks": for each block of the pyramid at level u_blockLevel (16×16 pixels), the number
// of atoms before it in HistoPyramid order — the counts of the cells before it among its
// siblings, summed up the pyramid. "rank" then only walks the levels inside a block.
uniform int u_blockLevel;
out ivec4 o_prefix;

void main() {
  ivec2 cell = ivec2(gl_FragCoord.xy);
  int prefix = 0;
  for (int level = u_blockLevel; level < u_levels; level++) {
    ivec2 parent = cell >> 1;
    prefix += siblingsBefore(cell, parent, level);
    cell = parent;
  }
  o_prefix = ivec4(prefix, 0, 0, 0);
}
