// @include common/histopyramid/histopyramid.glsl
// @include 5-line-list/merge/merge.glsl
// Pass "merge.link": one thread per segment of the line list looks for the segment that
// continues it (see relate() in merge.glsl) and takes the nearest (ties: lower index);
// absorbed segments take no part. A successor starts on this segment's line, between its start
// and u_bridge px after its end: only the blocks of that band are searched.
// Out: (successor index or -1, 0, 0, 0).
uniform isampler2D u_absorbed;
out ivec4 o_link;

void main() {
  int i = int(gl_FragCoord.y) * u_outWidth + int(gl_FragCoord.x);
  o_link = ivec4(-1, 0, 0, 0);
  int count = listCount();
  if (i >= count || texelFetch(u_absorbed, listTexel(i), 0).x != 0 || !nearStart(i)) return;
  vec4 a = texelFetch(u_ends, listTexel(i), 0);
  vec2 va = unitOf(a);
  vec4 shapeA = texelFetch(u_shape, listTexel(i), 0);
  float la = shapeA.x;
  float best = 1e30;
  Band band = Band(a.zw, va, -la - MERGE_SLACK - 1.0, max(u_bridge, 0.0) + MERGE_SLACK + 1.0,
                   MERGE_ACROSS + MERGE_SLACK, 0.0);
  ivec2 columns = bandColumns(band);
  for (int c = columns.x; c <= columns.y; c++) {
    ivec2 rows = bandRows(band, c);
    for (int r = rows.x; r <= rows.y; r++) {
      ivec2 range = bandBlock(band, c, r, count);
      for (int j = range.x; j < range.y; j++) {
        vec4 shapeB = texelFetch(u_shape, listTexel(j), 0);
        if (j == i || !roughlyParallel(shapeA.y, shapeB.y)) continue;
        if (texelFetch(u_absorbed, listTexel(j), 0).x != 0 || !nearStart(j)) continue;
        vec4 b = texelFetch(u_ends, listTexel(j), 0);
        Relation rel = relate(a, va, la, b, unitOf(b), shapeB.x);
        if (rel.follows && (rel.along < best || (rel.along == best && j < o_link.x))) {
          best = rel.along;
          o_link.x = j;
        }
      }
    }
  }
}
