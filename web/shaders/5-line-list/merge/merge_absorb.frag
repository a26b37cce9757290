// @include common/histopyramid/histopyramid.glsl
// @include 5-line-list/merge/merge.glsl
// Pass "merge.absorb": a segment that lies within a longer one (same direction, both ends on
// its line: a double report of part of the same edge) is absorbed by it; at equal length the
// earlier one wins. The longer one starts in the cone behind this one's start: only the blocks
// of that cone are searched, and of those only the blocks whose longest segment (u_blockMax)
// is at least as long as this one and long enough to reach it. Out: (1 when absorbed, 0, 0, 0).
uniform sampler2D u_blockMax;
uniform sampler2D u_dirMax;  // the longest segment per direction bucket (merge.reach)
uniform sampler2D u_long;    // the long absorbers (merge.reach)
out ivec4 o_absorbed;

// A segment a that absorbs b starts at most la + 1.5 px behind b's start along a's direction,
// and its start pixel lies within MERGE_SLACK of its start; along b's direction (within 3°)
// that is at most (la + 1.5) · 1.06 + MERGE_SLACK. So a block whose nearest corner lies u px
// behind b's start can hold an absorber only if its longest segment reaches
// (u - MERGE_SLACK) / 1.06 - 1.5 (less 1 px against rounding).
bool mayHoldAbsorber(Band band, int c, int r, float lb) {
  ivec2 block = bandBlockAt(band, c, r);
  float longest = texelFetch(u_blockMax, block, 0).x;
  if (longest < lb) return false;  // empty blocks too: one fetch
  float size = float(1 << u_blockLevel);
  vec2 o = vec2(block) * size - band.p;
  float s = size - 1.0;  // start pixels are integers in [o, o + s]
  float u = min(min(dot(o, band.v), dot(o + vec2(s, 0.0), band.v)),
                min(dot(o + vec2(0.0, s), band.v), dot(o + vec2(s, s), band.v)));
  return longest >= (u - MERGE_SLACK) / 1.06 - MERGE_ACROSS - 1.0;
}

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
  // An absorber points the same way within 3.25° (roughlyParallel), so it lies in this
  // segment's direction bucket or a neighbour (buckets are 5.6° wide); its start pixel lies at
  // most its length + 9.6 px behind this start (see mayHoldAbsorber): the cone ends there.
  float longest = dirLongest(u_dirMax, shapeB.y);
  if (longest < lb) return;
  // The absorbers longer than LONG_SPLIT: all of them, from merge.reach's list (the same test
  // for every fragment, so the loop costs little); the cone then only has to reach as far as
  // a shorter one could (with more than LONG_CAP long ones, the list is not used).
  int longs = longListed(u_long);
  if (longs >= 0) {
    for (int k = 0; k < longs; k++) {
      vec4 entry = texelFetch(u_long, ivec2(k, 0), 0);  // (index, total, length, angle)
      int i = int(entry.x);
      float la = entry.z;
      if (i == j || la < lb || (la == lb && i > j) || !roughlyParallel(entry.w, shapeB.y)) {
        continue;
      }
      vec4 a = texelFetch(u_ends, listTexel(i), 0);
      if (relate(a, unitOf(a), la, b, vb, lb).inside) {
        o_absorbed.x = 1;
        return;
      }
    }
    longest = min(longest, LONG_SPLIT);
  }
  band.u1 = min(band.u1, coneEnd(longest));
  ivec2 columns = bandColumns(band);
  for (int c = columns.x; c <= columns.y; c++) {
    ivec2 rows = bandRows(band, c);
    for (int r = rows.x; r <= rows.y; r++) {
      if (!mayHoldAbsorber(band, c, r, lb)) continue;
      ivec2 range = bandBlock(band, c, r, count);
      for (int i = range.x; i < range.y; i++) {
        if (i == j) continue;
        vec4 shapeA = texelFetch(u_shape, listTexel(i), 0);
        float la = shapeA.x;
        if (la < lb || (la == lb && i > j) || !roughlyParallel(shapeA.y, shapeB.y)) continue;
        if (!nearStart(i)) continue;
        vec4 a = texelFetch(u_ends, listTexel(i), 0);
        if (relate(a, unitOf(a), la, b, vb, lb).inside) {
          o_absorbed.x = 1;
          return;
        }
      }
    }
  }
}
