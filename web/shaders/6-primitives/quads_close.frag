// @include 6-primitives/closing.glsl
// @include 6-primitives/primitives.glsl
// Pass "quads.close": one thread per segment i follows its successors (quads.next) for three
// steps, 2³ chains per turning sense, and keeps those that come back to i. Only the chain's
// lowest index reports it (so each quadrilateral comes from one thread, once); of several, the
// highest summed score wins (ties: the first in (a, b, c) order).
// A segment through which no chain of four closes at all in a sense reports its best open
// chain i → j → k instead (ties: the first in (a, b) order), closed by the side from k's end
// to i's start when that side is at least u_minSide long, turns from k and into i by
// u_minAngle…u_maxAngle, and the luma shows an edge along it (closing.glsl) at least half as
// strong as the three sides' mean contrast. That is a side the line list lacks (crossed by an
// occluder, running into a T-junction, or lost by the detector: too faint, broken by noise,
// or at the boundary between two layers' central halves) while its edge is there; the marker
// search's decode rejects the chains that are no marker.
// Out: the HistoPyramid base (bit 0: a clockwise quad, bit 1: a counter-clockwise one) and
// per sense the chain's other three segments (j, k, l, 0), -1 = none (l = -1: open).
uniform isampler2D u_next;
uniform float u_minSide;
uniform float u_minAngle;
uniform float u_maxAngle;
uniform sampler2D u_extra;  // the final list's (contrast, nfa, atoms, rms): nfa.frag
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

float contrastOf(int j) {
  return texelFetch(u_extra, listTexel(j), 0).x;
}

// Whether the side from k's end to i's start closes the open chain i → j → k in `sense`
// (harness/primitives.py's closing_side, in its operation order): long enough, turning
// within the range at both ends, and an edge along it.
bool closes(int i, int j, int k, int sense) {
  vec4 ek = segmentEnds(k);
  vec2 p = ek.zw;
  vec2 v = segmentEnds(i).xy - p;
  float length_ = sqrt(v.x * v.x + v.y * v.y);
  float angle = mod(degrees(atan(v.y, v.x)) + 360.0, 360.0);
  if (v.y == 0.0 && v.x < 0.0) angle = 180.0;
  float sign_ = sense == 0 ? 1.0 : -1.0;
  float t1 = sign_ * wrap180(angle - segmentShape(k).y);
  float t2 = sign_ * wrap180(segmentShape(i).y - angle);
  if (!(length_ >= u_minSide && t1 >= u_minAngle && t1 <= u_maxAngle && t2 >= u_minAngle &&
        t2 <= u_maxAngle)) return false;
  float strength;
  fitClosingSide(p, v, 3.0, 0.5, strength);
  float theirs = ((contrastOf(i) + contrastOf(j)) + contrastOf(k)) / 3.0;
  return strength >= 0.5 * theirs;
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
    bool anyClosed = false;  // a chain of four through i, whichever side is the lowest
    for (int a = 0; a < 2; a++) {
      int j = si[a];
      if (j < 0 || j == i) continue;
      ivec2 sj = nextOf(j, sense);
      for (int b = 0; b < 2; b++) {
        int k = sj[b];
        if (k < 0 || k == i || k == j) continue;
        ivec2 sk = nextOf(k, sense);
        for (int c = 0; c < 2; c++) {
          int l = sk[c];
          if (l < 0 || l == i || l == j || l == k) continue;
          ivec2 sl = nextOf(l, sense);
          if (sl.x != i && sl.y != i) continue;
          anyClosed = true;
          if (j < i || k < i || l < i) continue;
          float total = ((scoreOf(i) + scoreOf(j)) + scoreOf(k)) + scoreOf(l);
          if (total > best) {
            best = total;
            chain = ivec3(j, k, l);
          }
        }
      }
    }
    if (!anyClosed) {
      for (int a = 0; a < 2; a++) {
        int j = si[a];
        if (j < 0 || j == i) continue;
        ivec2 sj = nextOf(j, sense);
        for (int b = 0; b < 2; b++) {
          int k = sj[b];
          if (k < 0 || k == i || k == j || !closes(i, j, k, sense)) continue;
          float total = (scoreOf(i) + scoreOf(j)) + scoreOf(k);
          if (total > best) {
            best = total;
            chain = ivec3(j, k, -1);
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
