// @include 6-primitives/primitives.glsl
// Pass "quads.chain": chains over crossings. One thread per (segment i, sense, slot a of i's
// crossing list, quads.cross): the chain leaves i at that crossing into k = j, enters j there
// (at t_k) and leaves it at j's first crossing at least u_minSide px further along j, three
// times; it closes when it is back on i and i's first crossing u_minSide px past the entry is
// slot a again. The four sides must differ and i be the lowest (each chain is reported once,
// by its lowest side and the slot it leaves that side by). Texel (x, y): row y % u_rows, block
// y / u_rows = sense · CROSS_SLOTS + a. Out: the HistoPyramid base (1: a clockwise quad, 2: a
// counter-clockwise one) and the chain (i, j, k, l). harness/primitives.py's crossing_chains.
#define CROSS_SLOTS 8
uniform int u_rows;
uniform float u_minSide;
uniform sampler2D u_cross0;  // quads.cross's slots 2c, 2c + 1 in u_cross<c>
uniform sampler2D u_cross1;
uniform sampler2D u_cross2;
uniform sampler2D u_cross3;
layout(location = 0) out ivec4 o_mask;
layout(location = 1) out ivec4 o_chain;

// Slot m of j's list: (k, t along j, t along k), k = -1: none.
vec3 slotOf(int j, int sense, int m) {
  ivec2 p = listTexel(j);
  p.y += sense * u_rows;
  int c = m / 2;
  vec4 v = c == 0 ? texelFetch(u_cross0, p, 0) : c == 1 ? texelFetch(u_cross1, p, 0)
         : c == 2 ? texelFetch(u_cross2, p, 0) : texelFetch(u_cross3, p, 0);
  vec2 s = (m & 1) == 0 ? v.xy : v.zw;
  if (s.x < 0.0) return vec3(-1.0);
  int k = int(s.x);
  return vec3(s, crossingAlong(segmentEnds(j), segmentEnds(k), segmentShape(k).x));
}

// j's first slot at least u_minSide px past t0 along j, or -1.
int nextSlot(int j, int sense, float t0) {
  for (int m = 0; m < CROSS_SLOTS; m++) {
    vec3 s = slotOf(j, sense, m);
    if (s.x >= 0.0 && s.y >= t0 + u_minSide) return m;
  }
  return -1;
}

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  int row = t.y % u_rows;
  int block = t.y / u_rows;
  int sense = block / CROSS_SLOTS;
  int a = block % CROSS_SLOTS;
  int i = row * u_outWidth + t.x;
  o_mask = ivec4(0);
  o_chain = ivec4(-1);
  if (i >= listCount()) return;
  vec3 start = slotOf(i, sense, a);
  if (start.x < 0.0) return;
  int chain[4];
  chain[0] = i;
  int cur = int(start.x);
  float t0 = start.z;
  for (int step = 1; step < 4; step++) {
    int m = nextSlot(cur, sense, t0);
    if (m < 0) return;
    chain[step] = cur;
    vec3 s = slotOf(cur, sense, m);
    cur = int(s.x);
    t0 = s.z;
  }
  if (cur != i) return;
  for (int p = 1; p < 4; p++) {
    if (chain[p] <= i) return;  // i lowest, and so distinct from the others
    for (int q = 1; q < p; q++) {
      if (chain[p] == chain[q]) return;
    }
  }
  if (nextSlot(i, sense, t0) != a) return;
  o_mask = ivec4(1 << sense, 0, 0, 0);
  o_chain = ivec4(chain[0], chain[1], chain[2], chain[3]);
}
