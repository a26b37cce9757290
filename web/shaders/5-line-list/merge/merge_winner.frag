// @include common/histopyramid/histopyramid.glsl
// @include 5-line-list/merge/merge.glsl
// Pass "merge.winner": each segment keeps one predecessor among those that chose it — the
// nearest (ties: lower index) — so merged chains never branch. A predecessor starts in the cone
// behind this segment's start: only the blocks of that cone are searched, and only by the
// segments that merge.mark marked as some segment's successor (most have no predecessor).
// Out: (predecessor or -1, …).
uniform isampler2D u_links;
uniform isampler2D u_marks;
uniform sampler2D u_dirMax;  // the longest segment per direction bucket (merge.reach)
uniform sampler2D u_long;    // the long segments (merge.reach)
// merge.mark drew a point for the list's first u_marked entries: where the list is longer
// (the points are bounded by the last frame's list), the marks may miss a predecessor,
// and every segment searches.
uniform int u_marked;
out ivec4 o_winner;

// Segment i as a predecessor of j (b): kept when it is nearer (ties: the lower index).
void consider(int i, int j, vec4 b, vec2 vb, float lb, inout float best) {
  if (texelFetch(u_links, listTexel(i), 0).x != j) return;
  vec4 a = texelFetch(u_ends, listTexel(i), 0);
  float along = relate(a, unitOf(a), lengthOf(i), b, vb, lb).along;
  if (along < best || (along == best && i < o_winner.x)) {
    best = along;
    o_winner.x = i;
  }
}

void main() {
  int j = int(gl_FragCoord.y) * u_outWidth + int(gl_FragCoord.x);
  o_winner = ivec4(-1, 0, 0, 0);
  int count = listCount();
  if (j >= count || (count <= u_marked && texelFetch(u_marks, listTexel(j), 0).x == 0)) return;
  vec4 b = texelFetch(u_ends, listTexel(j), 0);
  vec2 vb = unitOf(b);
  vec4 shapeB = texelFetch(u_shape, listTexel(j), 0);
  float lb = shapeB.x;
  float best = 1e30;
  Band band = coneBehind(b, vb);
  // A predecessor points the same way within 3° and starts at most its length + u_bridge
  // behind this start along its own direction (+ MERGE_SLACK for its start pixel): with
  // merge.reach's list complete, the long ones are tested from it and the cone only has to
  // reach as far as a predecessor of at most LONG_SPLIT px (and of this direction) could.
  int longs = longListed(u_long);
  if (longs >= 0) {
    for (int k = 0; k < longs; k++) {
      int i = int(texelFetch(u_long, ivec2(k, 0), 0).x);
      consider(i, j, b, vb, lb, best);
    }
    float longest = min(dirLongest(u_dirMax, shapeB.y), LONG_SPLIT);
    band.u1 = min(band.u1, coneEnd(longest + u_bridge));
  }
  ivec2 columns = bandColumns(band);
  for (int c = columns.x; c <= columns.y; c++) {
    ivec2 rows = bandRows(band, c);
    for (int r = rows.x; r <= rows.y; r++) {
      ivec2 range = bandBlock(band, c, r, count);
      for (int i = range.x; i < range.y; i++) consider(i, j, b, vb, lb, best);
    }
  }
}
