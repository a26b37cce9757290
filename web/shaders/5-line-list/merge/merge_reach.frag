// @include common/histopyramid/histopyramid.glsl
// @include 5-line-list/merge/merge.glsl
// Pass "merge.reach": what bounds the reach of merge.absorb's and merge.winner's cones, for
// the segments that can absorb or precede another (start flag set), in two stages (REACH_STAGE
// 0, pass "merge.reach.rows": per row of the line list; 1, "merge.reach": over the rows).
// One program a stage: SwiftShader runs every path's arithmetic, so a uniform choosing the
// stage would pay for both.
// - The longest segment per direction (dirLongest in merge.glsl): DIR_BUCKETS buckets of
//   360° / DIR_BUCKETS by the segment's angle, four a texel (bucket k: texel k / 4, lane
//   k % 4). Stage 0: fragment (g, r) takes row r for buckets 4g .. 4g + 3 (each row is read by
//   a quarter as many fragments as buckets); stage 1: fragment (g, 0), g < DIR_BUCKETS / 4,
//   the maximum over those rows (u_dirRows).
// - The list of the long ones (longer than LONG_SPLIT px): as partners they would make the
//   cones of every segment of their direction reach far behind it, so those passes test them
//   all from this short list instead and end their cones where a partner of at most
//   LONG_SPLIT px could still start. Stage 0: fragment (0, r) counts them in row r
//   (u_longRows); stage 1: fragment k is the k-th of them in list order: (list index or -1,
//   their total, its length, its angle), so merge.absorb's test reads one texel a segment.
// The two share each stage's pass (two targets of one size each stage: a pass costs ≈ 0.15 ms
// however small). A fixed order and no atomics, as everywhere.
#ifndef REACH_STAGE
#define REACH_STAGE 0
#endif
layout(location = 0) out vec4 o_dir;
layout(location = 1) out vec4 o_long;

bool isLong(int i) {
  return lengthOf(i) > LONG_SPLIT && nearStart(i);
}

#if REACH_STAGE == 0
// Stage 0 of the direction maxima: buckets 4g .. 4g + 3 over row r of the list.
vec4 rowDirections(int g, int r, int count) {
  vec4 longest = vec4(0.0);
  int end = min((r + 1) * u_outWidth, count);
  for (int i = r * u_outWidth; i < end; i++) {
    vec4 shape = texelFetch(u_shape, listTexel(i), 0);
    int lane = dirBucket(shape.y) - 4 * g;
    if (lane < 0 || lane > 3 || !nearStart(i)) continue;
    longest = max(longest, vec4(equal(ivec4(lane), ivec4(0, 1, 2, 3))) * shape.x);
  }
  return longest;
}

// Stage 0 of the long list: the long ones in row r of the list.
int rowLongs(int r, int count) {
  int n = 0;
  int end = min((r + 1) * u_outWidth, count);
  for (int i = r * u_outWidth; i < end; i++) n += int(isLong(i));
  return n;
}

#else
uniform sampler2D u_dirRows;   // stage 0's targets
uniform sampler2D u_longRows;

// Stage 1 of the long list: the k-th long segment in list order, from the rows' counts.
vec4 longEntry(int k, int rows, int count) {
  int total = 0, row = -1, before = 0;
  for (int r = 0; r < rows; r++) {
    int n = int(texelFetch(u_longRows, ivec2(0, r), 0).x);
    if (row < 0 && k < total + n) {
      row = r;
      before = total;
    }
    total += n;
  }
  int index = -1;
  if (row >= 0) {
    int left = k - before;
    int end = min((row + 1) * u_outWidth, count);
    for (int i = row * u_outWidth; i < end; i++) {
      if (!isLong(i)) continue;
      if (left == 0) {
        index = i;
        break;
      }
      left--;
    }
  }
  vec4 shape = index >= 0 ? texelFetch(u_shape, listTexel(index), 0) : vec4(0.0);
  return vec4(float(index), float(total), shape.xy);  // indices < 2^24: exact
}
#endif

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  int count = listCount();
  int rows = (count + u_outWidth - 1) >> OUT_SHIFT;  // the rows of the list, not its capacity
  o_dir = o_long = vec4(0.0);
#if REACH_STAGE == 0
  o_dir = rowDirections(t.x, t.y, count);
  if (t.x == 0) o_long.x = float(rowLongs(t.y, count));
#else
  if (t.x < DIR_BUCKETS / 4) {
    for (int r = 0; r < rows; r++) o_dir = max(o_dir, texelFetch(u_dirRows, ivec2(t.x, r), 0));
  }
  o_long = longEntry(t.x, rows, count);
#endif
}
