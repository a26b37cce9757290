// @include histopyramid.glsl
// @include merge.glsl
// Pass "merge.winner": each segment keeps one predecessor among those that chose it — the
// nearest (ties: lower index) — so merged chains never branch. A predecessor starts in the cone
// behind this segment's start: only the blocks of that cone are searched, and only by the
// segments that merge.mark marked as some segment's successor (most have no predecessor).
// Out: (predecessor or -1, …).
uniform isampler2D u_links;
uniform isampler2D u_marks;
out ivec4 o_winner;

void main() {
  int j = int(gl_FragCoord.y) * u_outWidth + int(gl_FragCoord.x);
  o_winner = ivec4(-1, 0, 0, 0);
  int count = listCount();
  if (j >= count || texelFetch(u_marks, listTexel(j), 0).x == 0) return;
  vec4 b = texelFetch(u_ends, listTexel(j), 0);
  vec2 vb = unitOf(b);
  float lb = lengthOf(j);
  float best = 1e30;
  Band band = coneBehind(b, vb);
  ivec2 columns = bandColumns(band);
  for (int c = columns.x; c <= columns.y; c++) {
    ivec2 rows = bandRows(band, c);
    for (int r = rows.x; r <= rows.y; r++) {
      ivec2 range = bandBlock(band, c, r, count);
      for (int i = range.x; i < range.y; i++) {
        if (texelFetch(u_links, listTexel(i), 0).x != j) continue;
        vec4 a = texelFetch(u_ends, listTexel(i), 0);
        float along = relate(a, unitOf(a), lengthOf(i), b, vb, lb).along;
        if (along < best || (along == best && i < o_winner.x)) {
          best = along;
          o_winner.x = i;
        }
      }
    }
  }
}
