// @include nodes.glsl
// Pass "starts": level 1 of the line list's HistoPyramid, drawn straight from the start flags
// ("starts.flags", per node): each texel holds the counts of its 2×2 pixels' starts (one per
// set flag bit; x, y, z, w in Morton order, as pyramid.frag writes them). No base mask is
// drawn: the pixels' own flags are the node's, found through the index map.
uniform isampler2D u_index;
uniform isampler2D u_flags;
out ivec4 o_count;

// The number of slots of pixel q that start a segment (0 outside the image or off the atoms).
int starts(ivec2 q, ivec2 size) {
  ivec4 m = texelFetch(u_index, min(q, size - 1), 0);
  int flags = texelFetch(u_flags, nodeTexel(max(m.x, 0)), 0).r;
  return ((flags & 1) + (flags >> 1)) * int(m.x >= 0 && all(lessThan(q, size)));
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy) * 2;
  ivec2 size = textureSize(u_index, 0);
  o_count = ivec4(starts(p, size), starts(p + ivec2(1, 0), size), starts(p + ivec2(0, 1), size),
                  starts(p + ivec2(1, 1), size));
}
