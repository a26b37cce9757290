// @include nodes.glsl
// @include packed.glsl
// Pass "starts": level 1 of the line list's HistoPyramid, drawn straight from the start flags
// ("starts.flags", per node): each texel holds the counts of its 2×2 pixels' starts (one per
// set flag bit; x, y, z, w in Morton order, as pyramid.frag writes them). No base mask is
// drawn: the pixels' own flags are the node's, found through the index map (four pixels per
// texel: a cell's two rows are two fetches).
uniform isampler2D u_index;
uniform isampler2D u_flags;
out ivec4 o_count;

// The number of slots of the index map entry v that start a segment (0 off the atoms).
int starts(int v) {
  int node = indexEntry(v).x;
  int flags = texelFetch(u_flags, nodeTexel(max(node, 0)), 0).r;
  return ((flags & 1) + (flags >> 1)) * int(node >= 0);
}

void main() {
  ivec2 cell = ivec2(gl_FragCoord.xy);
  ivec2 size = textureSize(u_index, 0);
  int y = cell.y * 2;
  ivec4 top = texelFetch(u_index, ivec2(cell.x >> 1, y), 0);
  ivec4 bottom = y + 1 < size.y ? texelFetch(u_index, ivec2(cell.x >> 1, y + 1), 0) : ivec4(-1);
  bool right = (cell.x & 1) == 1;  // the cell's pixels are lanes z, w of the texel, else x, y
  ivec4 v = right ? ivec4(top.zw, bottom.zw) : ivec4(top.xy, bottom.xy);
  o_count = ivec4(starts(v.x), starts(v.y), starts(v.z), starts(v.w));
}
