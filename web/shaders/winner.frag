// Pass "winner": one predecessor per atom and layer — the first atom, in the layer's order of
// offsets, whose successor this atom is. Runs therefore never branch or merge.
// Out: (predecessor code slot 0, slot 1, bin, 0); code 0 = none (a run starts here).
uniform isampler2D u_links;
uniform isampler2D u_offsets;
uniform int u_offsetCount;
out ivec4 o_winner;

int predecessor(ivec2 p, int layer, ivec2 size) {
  for (int i = 0; i < u_offsetCount; i++) {
    ivec2 r = p - texelFetch(u_offsets, ivec2(i, layer), 0).xy;
    if (any(lessThan(r, ivec2(0))) || any(greaterThanEqual(r, size))) continue;
    ivec4 l = texelFetch(u_links, r, 0);
    if (l.z < 0 || ((l.z - layer + ANGLE_BINS) % ANGLE_BINS) > 1) continue;
    int succ = l.z == layer ? l.x : l.y;
    if (succ == i + 1) return i + 1;
  }
  return 0;
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  ivec4 l = texelFetch(u_links, p, 0);
  if (l.z < 0) {
    o_winner = ivec4(0, 0, -1, 0);
    return;
  }
  ivec2 size = textureSize(u_links, 0);
  o_winner = ivec4(predecessor(p, l.z, size),
                   predecessor(p, (l.z + ANGLE_BINS - 1) % ANGLE_BINS, size), l.z, 0);
}
