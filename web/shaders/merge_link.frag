// @include histopyramid.glsl
// @include merge.glsl
// Pass "merge.link": one thread per segment of the line list looks for the segment that
// continues it (see relate() in merge.glsl) and takes the nearest (ties: lower index);
// absorbed segments take no part. Out: (successor index or -1, 0, 0, 0).
uniform isampler2D u_absorbed;
out ivec4 o_link;

void main() {
  int i = int(gl_FragCoord.y) * u_outWidth + int(gl_FragCoord.x);
  o_link = ivec4(-1, 0, 0, 0);
  int count = listCount();
  if (i >= count || texelFetch(u_absorbed, listTexel(i), 0).x != 0) return;
  vec4 a = texelFetch(u_ends, listTexel(i), 0);
  vec2 va = unitOf(a);
  float la = lengthOf(i);
  float best = 1e30;
  for (int j = 0; j < count; j++) {
    if (j == i || texelFetch(u_absorbed, listTexel(j), 0).x != 0) continue;
    vec4 b = texelFetch(u_ends, listTexel(j), 0);
    Relation r = relate(a, va, la, b, unitOf(b));
    if (r.follows && r.along < best) {
      best = r.along;
      o_link.x = j;
    }
  }
}
