// Pass "primitives.map": writes the segment id of a point of primitives_points.vert. A
// coverage-map sprite keeps only the pixels of its block's points p(t) (the same expression
// as the vertex shader and harness/primitives.py), found from the pixel's major-axis
// coordinate: the points step at most 1 px along that axis, so t lies within ±2 of t*.
flat in int v_id;
flat in vec4 v_line;
flat in ivec2 v_range;
out ivec4 o_id;

#ifndef COVER_BLOCK
#define COVER_BLOCK 8
#endif

void main() {
  o_id = ivec4(v_id);
  if (v_range.x < 0) return;  // the start map: one pixel per point
  ivec2 q = ivec2(gl_FragCoord.xy);
  vec2 p1 = v_line.xy;
  vec2 d = v_line.zw;
  int steps = v_range.y;
  bool xMajor = abs(d.x) >= abs(d.y);
  float major = xMajor ? d.x : d.y;
  float offset = xMajor ? float(q.x) - p1.x : float(q.y) - p1.y;
  int guess = major == 0.0 ? 0 : int(floor(offset / major * float(steps)));
  int first = max(max(guess - 2, v_range.x), 0);
  int last = min(min(guess + 2, v_range.x + COVER_BLOCK - 1), steps);
  for (int t = first; t <= last; t++) {
    vec2 p = p1 + d * (float(t) / float(max(steps, 1)));
    if (ivec2(floor(p + 0.5)) == q) return;
  }
  discard;
}
