// @include histopyramid.glsl
// @include merge.glsl
// Pass "merge.link": one thread per segment of the line list looks for the segment that
// continues it — same direction (3°), starting at most `mergeGap` px after its end, each
// junction end on the other's line (1.5 px) — and takes the nearest (ties: lower index).
// Out: (successor index or -1, 0, 0, 0).
out ivec4 o_link;

void main() {
  int i = int(gl_FragCoord.y) * u_outWidth + int(gl_FragCoord.x);
  o_link = ivec4(-1, 0, 0, 0);
  int count = listCount();
  if (i >= count) return;
  vec4 a = texelFetch(u_ends, listTexel(i), 0);
  vec2 va = unitOf(a);
  float best = 1e30;
  for (int j = 0; j < count; j++) {
    if (j == i) continue;
    vec4 b = texelFetch(u_ends, listTexel(j), 0);
    float along = follows(a, va, b, unitOf(b));
    if (along > -1e29 && along < best) {
      best = along;
      o_link.x = j;
    }
  }
}
