// Pass "scan.init": the segmented scan's starting state. A successor is kept only where that
// successor chose this atom as its one predecessor. Per slot s, two targets:
//   A = (next node code, last node code, atom count n, bits(mean x))
//   B = bits(mean y, cov xx, cov xy, cov yy)
// Node code = (y·W + x)·2 + slot; -1 = none. Means are relative to the node's pixel centre.
uniform sampler2D u_atoms;
uniform isampler2D u_links;
uniform isampler2D u_winners;
uniform isampler2D u_offsets;
layout(location = 0) out ivec4 o_a0;
layout(location = 1) out ivec4 o_b0;
layout(location = 2) out ivec4 o_a1;
layout(location = 3) out ivec4 o_b1;

int nextCode(ivec2 p, int bin, int slot, int succ, int width) {
  if (succ == 0) return -1;
  int layer = (bin - slot + ANGLE_BINS) % ANGLE_BINS;
  ivec2 q = p + texelFetch(u_offsets, ivec2(succ - 1, layer), 0).xy;
  ivec4 w = texelFetch(u_winners, q, 0);
  int qslot = w.z == layer ? 0 : 1;
  int pred = qslot == 0 ? w.x : w.y;
  return pred == succ ? (q.y * width + q.x) * 2 + qslot : -1;
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  ivec4 l = texelFetch(u_links, p, 0);
  if (l.z < 0) {
    o_a0 = o_a1 = ivec4(-1, -1, 0, 0);
    o_b0 = o_b1 = ivec4(0);
    return;
  }
  int width = textureSize(u_links, 0).x;
  vec2 offset = texelFetch(u_atoms, p, 0).xy;
  int self = (p.y * width + p.x) * 2;
  ivec4 b = ivec4(floatBitsToInt(offset.y), 0, 0, 0);
  o_a0 = ivec4(nextCode(p, l.z, 0, l.x, width), self, 1, floatBitsToInt(offset.x));
  o_a1 = ivec4(nextCode(p, l.z, 1, l.y, width), self + 1, 1, floatBitsToInt(offset.x));
  o_b0 = b;
  o_b1 = b;
}
