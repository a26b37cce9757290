// @include histopyramid.glsl
// @include merge.glsl
// Pass "merge.absorb": a segment that lies within a longer one (same direction, both ends on
// its line: a double report of part of the same edge) is absorbed by it; at equal length the
// earlier one wins. Out: (1 when absorbed, 0, 0, 0).
out ivec4 o_absorbed;

void main() {
  int j = int(gl_FragCoord.y) * u_outWidth + int(gl_FragCoord.x);
  o_absorbed = ivec4(0);
  int count = listCount();
  if (j >= count) return;
  vec4 b = texelFetch(u_ends, listTexel(j), 0);
  vec2 vb = unitOf(b);
  float lb = lengthOf(j);
  for (int i = 0; i < count; i++) {
    if (i == j) continue;
    float la = lengthOf(i);
    if (la < lb || (la == lb && i > j)) continue;
    vec4 a = texelFetch(u_ends, listTexel(i), 0);
    if (relate(a, unitOf(a), la, b, vb).inside) {
      o_absorbed.x = 1;
      return;
    }
  }
}
