// @include 6-primitives/primitives.glsl
// Pass "quads.close": one thread per segment i follows its successors (quads.next) for three
// steps, 2³ chains per turning sense, and keeps those that come back to i. Only the chain's
// lowest index reports it (so each quadrilateral comes from one thread, once); of several, the
// highest summed score wins (ties: the first in (a, b, c) order).
// Out: the HistoPyramid base (bit 0: a clockwise quad, bit 1: a counter-clockwise one) and
// per sense the chain's other three segments (j, k, l, 0), -1 = none.
uniform isampler2D u_next;
layout(location = 0) out ivec4 o_mask;
layout(location = 1) out ivec4 o_cw;
layout(location = 2) out ivec4 o_ccw;

ivec2 nextOf(int j, int sense) {
  ivec4 v = texelFetch(u_next, listTexel(j), 0);
  return sense == 0 ? v.xy : v.zw;
}

float scoreOf(int j) {
  return segmentShape(j).w;
}

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  int i = t.y * u_outWidth + t.x;
  o_mask = ivec4(0);
  o_cw = o_ccw = ivec4(-1);
  if (i >= listCount()) return;
  int mask = 0;
  for (int sense = 0; sense < 2; sense++) {
    ivec2 si = nextOf(i, sense);
    float best = -1e30;
    ivec3 chain = ivec3(-1);
    for (int a = 0; a < 2; a++) {
      int j = si[a];
      if (j <= i) continue;
      ivec2 sj = nextOf(j, sense);
      for (int b = 0; b < 2; b++) {
        int k = sj[b];
        if (k <= i || k == j) continue;
        ivec2 sk = nextOf(k, sense);
        for (int c = 0; c < 2; c++) {
          int l = sk[c];
          if (l <= i || l == j || l == k) continue;
          ivec2 sl = nextOf(l, sense);
          if (sl.x != i && sl.y != i) continue;
          float total = ((scoreOf(i) + scoreOf(j)) + scoreOf(k)) + scoreOf(l);
          if (total > best) {
            best = total;
            chain = ivec3(j, k, l);
          }
        }
      }
    }
    if (chain.x < 0) continue;
    mask |= 1 << sense;
    if (sense == 0) o_cw = ivec4(chain, 0); else o_ccw = ivec4(chain, 0);
  }
  o_mask = ivec4(mask, 0, 0, 0);
}
