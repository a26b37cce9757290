// @include 6-primitives/primitives.glsl
// Pass "quads.cross": the crossing lists. A grid's cells share sides that run along a whole
// row or column, so a cell's corner lies at neither side's end and quads.next (which looks only
// around ends) cannot see it. One thread per (segment j, turning sense) intersects j's line
// with every other segment k of at least u_minSide px that turns by u_minAngle…u_maxAngle in
// that sense, and keeps the CROSS_SLOTS crossings nearest j's start (t along j, then the lower
// id) where the crossing lies within u_reach px of j (t_j in [-reach, length_j + reach]) and k
// runs on at least u_minSide px past it (t_k in [-reach, length_k + reach - minSide]: k
// reaches the corner and is the next side, not a piece that ends there). Texel (x, y): row
// y % u_rows of the list, sense y / u_rows. Out: slots 2c and 2c + 1 in attachment c, each
// (k, t_j), k = -1: none (quads.chain recomputes t_k, the crossing's place along k).
// harness/primitives.py's crossing_lists, in its operation order; an all-pairs loop over the
// list (no lookup map: a segment's crossings lie anywhere along it).
#define CROSS_SLOTS 8
uniform int u_rows;
uniform float u_reach;
uniform float u_minSide;
uniform float u_minAngle;
uniform float u_maxAngle;
layout(location = 0) out vec4 o_slot0;
layout(location = 1) out vec4 o_slot1;
layout(location = 2) out vec4 o_slot2;
layout(location = 3) out vec4 o_slot3;

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  int row = t.y % u_rows;
  int sense = t.y / u_rows;
  int j = row * u_outWidth + t.x;
  vec2 none = vec2(-1.0);
  o_slot0 = o_slot1 = o_slot2 = o_slot3 = vec4(none, none);
  if (j >= listCount()) return;
  vec4 sj = segmentShape(j);
  if (sj.x < u_minSide) return;
  vec4 ej = segmentEnds(j);
  vec2 dj = ej.zw - ej.xy;
  vec2 slots[CROSS_SLOTS];
  for (int m = 0; m < CROSS_SLOTS; m++) slots[m] = none;
  int n = listCount();
  for (int k = 0; k < n; k++) {
    if (k == j) continue;
    vec4 sk = segmentShape(k);
    if (sk.x < u_minSide) continue;
    float turn = wrap180(sk.y - sj.y);
    if (sense == 1) turn = -turn;
    if (!(turn >= u_minAngle && turn <= u_maxAngle)) continue;
    vec4 ek = segmentEnds(k);
    vec2 dk = ek.zw - ek.xy;
    float cross_ = dj.x * dk.y - dj.y * dk.x;
    if (cross_ == 0.0) continue;
    vec2 w = ek.xy - ej.xy;
    float tj = (w.x * dk.y - w.y * dk.x) / cross_ * sj.x;
    float tk = crossingAlong(ej, ek, sk.x);
    if (!(tj >= -u_reach && tj <= sj.x + u_reach && tk >= -u_reach &&
          tk <= (sk.x + u_reach) - u_minSide)) continue;
    // insert, keeping the list ordered by t_j (ids ascend, so a tie goes after)
    vec2 item = vec2(float(k), tj);
    for (int m = 0; m < CROSS_SLOTS; m++) {
      if (slots[m].x < 0.0 || item.y < slots[m].y) {
        vec2 tmp = slots[m];
        slots[m] = item;
        item = tmp;
        if (item.x < 0.0) break;
      }
    }
  }
  o_slot0 = vec4(slots[0], slots[1]);
  o_slot1 = vec4(slots[2], slots[3]);
  o_slot2 = vec4(slots[4], slots[5]);
  o_slot3 = vec4(slots[6], slots[7]);
}
