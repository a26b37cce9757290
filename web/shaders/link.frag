// Pass "link" — fill-in and successor. Layer k of the line segment map holds the atoms of
// bins k and k+1, so every atom sits in two layers (slot 0: layer = its bin, slot 1: bin - 1).
// Per slot, the successor is the first atom of the same layer among the layer's forward
// offsets, in their fixed order of preference; offsets beyond ring 1 bridge up to GAP missing
// atoms. Out: (successor code slot 0, slot 1, bin, 0); code 0 = none, i+1 = offset i.
uniform sampler2D u_atoms;
uniform isampler2D u_offsets;  // (i, layer) -> (dx, dy)
uniform int u_offsetCount;
out ivec4 o_link;

bool inLayer(int bin, int layer) {
  return bin >= 0 && ((bin - layer + ANGLE_BINS) % ANGLE_BINS) <= 1;
}

int successor(ivec2 p, int layer, ivec2 size) {
  for (int i = 0; i < u_offsetCount; i++) {
    ivec2 q = p + texelFetch(u_offsets, ivec2(i, layer), 0).xy;
    if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
    if (inLayer(int(texelFetch(u_atoms, q, 0).z), layer)) return i + 1;
  }
  return 0;
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  int bin = int(texelFetch(u_atoms, p, 0).z);
  if (bin < 0) {
    o_link = ivec4(0, 0, -1, 0);
    return;
  }
  ivec2 size = textureSize(u_atoms, 0);
  o_link = ivec4(successor(p, bin, size),
                 successor(p, (bin + ANGLE_BINS - 1) % ANGLE_BINS, size), bin, 0);
}
