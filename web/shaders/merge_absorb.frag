// @include histopyramid.glsl
// @include merge.glsl
// Pass "merge.absorb": a segment that lies within a longer one (same direction, both ends on
// its line: a double report of part of the same edge) is absorbed by it; at equal length the
// earlier one wins. The longer one starts in the cone behind this one's start: only the blocks
// of that cone are searched. Out: (1 when absorbed, 0, 0, 0).
out ivec4 o_absorbed;

void main() {
  int j = int(gl_FragCoord.y) * u_outWidth + int(gl_FragCoord.x);
  o_absorbed = ivec4(0);
  int count = listCount();
  if (j >= count) return;
  vec4 b = texelFetch(u_ends, listTexel(j), 0);
  vec2 vb = unitOf(b);
  vec4 shapeB = texelFetch(u_shape, listTexel(j), 0);
  float lb = shapeB.x;
  Band band = coneBehind(b, vb);
  ivec2 columns = bandColumns(band);
  for (int c = columns.x; c <= columns.y; c++) {
    ivec2 rows = bandRows(band, c);
    for (int r = rows.x; r <= rows.y; r++) {
      ivec2 range = bandBlock(band, c, r, count);
      for (int i = range.x; i < range.y; i++) {
        if (i == j) continue;
        vec4 shapeA = texelFetch(u_shape, listTexel(i), 0);
        float la = shapeA.x;
        if (la < lb || (la == lb && i > j) || !roughlyParallel(shapeA.y, shapeB.y)) continue;
        if (!nearStart(i)) continue;
        vec4 a = texelFetch(u_ends, listTexel(i), 0);
        if (relate(a, unitOf(a), la, b, vb).inside) {
          o_absorbed.x = 1;
          return;
        }
      }
    }
  }
}
