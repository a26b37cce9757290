// @include nodes.glsl
// @include histopyramid.glsl
// Pass "starts": level 1 of the line list's HistoPyramid, drawn straight from the start flags
// ("starts.flags", per node). That pyramid runs over the node list in node order (mortonKey
// in histopyramid.glsl): cell c holds nodes 4·mortonKey(c) .. +3, four neighbours in one row
// of the node list, and counts their starts (one per set flag bit; x, y, z, w in order, as
// pyramid.frag writes them). Node order is the atoms' HistoPyramid order, so the line list
// comes out in Morton order of the start pixels, then slot, as from a pyramid over pixels, but
// with one cell per four atoms rather than per four pixels, and no base texture.
uniform isampler2D u_flags;
uniform int u_nodeCount;  // the node list's capacity (u_pyramid: the atoms' HistoPyramid)
out ivec4 o_count;

void main() {
  int first = mortonKey(ivec2(gl_FragCoord.xy)) * 4;
  // The nodes of this frame: the rows past them hold an earlier frame's.
  int nodes = min(pyramidTotal(), u_nodeCount);
  o_count = ivec4(0);
  if (first >= nodes) return;
  ivec2 t = nodeTexel(first);  // NODE_WIDTH is a multiple of 4: the four share a row
  ivec4 flags = ivec4(texelFetch(u_flags, t, 0).r, texelFetch(u_flags, t + ivec2(1, 0), 0).r,
                      texelFetch(u_flags, t + ivec2(2, 0), 0).r,
                      texelFetch(u_flags, t + ivec2(3, 0), 0).r);
  ivec4 live = ivec4(lessThan(ivec4(first) + ivec4(0, 1, 2, 3), ivec4(nodes)));
  o_count = ((flags & 1) + (flags >> 1)) * live;
}
