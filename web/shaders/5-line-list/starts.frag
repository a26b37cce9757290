// @include common/nodes.glsl
// @include common/histopyramid/histopyramid.glsl
// Pass "starts": level 1 of the line list's HistoPyramid, drawn straight from the start flags
// ("scan.last", per node and slot). That pyramid runs over the node list in node order (mortonKey
// in histopyramid.glsl): cell c holds nodes 4·mortonKey(c) .. +3, four neighbours in one row
// of the node list, and counts their starts (one per set flag bit; x, y, z, w in order, as
// pyramid.frag writes them). Node order is the atoms' HistoPyramid order, so the line list
// comes out in Morton order of the start pixels, then slot, as from a pyramid over pixels, but
// with one cell per four atoms rather than per four pixels, and no base texture.
uniform isampler2D u_flags;  // per node code: 1 = starts a segment (scan.last)
uniform int u_nodeCount;  // the node list's capacity (u_pyramid: the atoms' HistoPyramid)
out ivec4 o_count;

void main() {
  int first = mortonKey(ivec2(gl_FragCoord.xy)) * 4;
  // The nodes of this frame: the rows past them hold an earlier frame's.
  int nodes = min(pyramidTotal(), u_nodeCount);
  o_count = ivec4(0);
  if (first >= nodes) return;
  // NODE_WIDTH is a multiple of 4: the four share a row of nodes, and so two rows of flags
  // (one per slot: codeTexel).
  ivec2 t0 = codeTexel(nodeCode(first, 0)), t1 = t0 + ivec2(0, 1);
  ivec4 slot0 = ivec4(texelFetch(u_flags, t0, 0).r, texelFetch(u_flags, t0 + ivec2(1, 0), 0).r,
                      texelFetch(u_flags, t0 + ivec2(2, 0), 0).r,
                      texelFetch(u_flags, t0 + ivec2(3, 0), 0).r);
  ivec4 slot1 = ivec4(texelFetch(u_flags, t1, 0).r, texelFetch(u_flags, t1 + ivec2(1, 0), 0).r,
                      texelFetch(u_flags, t1 + ivec2(2, 0), 0).r,
                      texelFetch(u_flags, t1 + ivec2(3, 0), 0).r);
  ivec4 live = ivec4(lessThan(ivec4(first) + ivec4(0, 1, 2, 3), ivec4(nodes)));
  o_count = (slot0 + slot1) * live;
}
