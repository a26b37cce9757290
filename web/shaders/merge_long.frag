// @include histopyramid.glsl
// @include merge.glsl
// Pass "merge.long": the list of the long segments that can absorb or precede another (start
// flag set, longer than LONG_SPLIT px), for merge.absorb and merge.winner: as partners they
// would make the cones of every segment of their direction reach far behind it, so those
// passes test them all from this short list instead and end their cones where a partner of
// at most LONG_SPLIT px could still start.
// u_stage 0: fragment (0, r) counts them in row r of the line list (u_longRows).
// u_stage 1: fragment k is the k-th of them in list order: (list index or -1, their total,
// its length, its angle), so merge.absorb's test reads one texel a segment.
// A fixed order and no atomics, as everywhere.
uniform int u_stage;
uniform sampler2D u_longRows;
out vec4 o_long;

bool isLong(int i) {
  return lengthOf(i) > LONG_SPLIT && nearStart(i);
}

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  int count = listCount();
  int rows = (count + u_outWidth - 1) / u_outWidth;  // the rows of the list, not its capacity
  if (u_stage == 0) {
    int n = 0;
    int end = min((t.y + 1) * u_outWidth, count);
    for (int i = t.y * u_outWidth; i < end; i++) n += int(isLong(i));
    o_long = vec4(float(n), 0.0, 0.0, 0.0);
    return;
  }
  int total = 0, row = -1, before = 0;
  for (int r = 0; r < rows; r++) {
    int n = int(texelFetch(u_longRows, ivec2(0, r), 0).x);
    if (row < 0 && t.x < total + n) {
      row = r;
      before = total;
    }
    total += n;
  }
  int index = -1;
  if (row >= 0) {
    int k = t.x - before;
    int end = min((row + 1) * u_outWidth, count);
    for (int i = row * u_outWidth; i < end; i++) {
      if (!isLong(i)) continue;
      if (k == 0) {
        index = i;
        break;
      }
      k--;
    }
  }
  vec4 shape = index >= 0 ? texelFetch(u_shape, listTexel(index), 0) : vec4(0.0);
  o_long = vec4(float(index), float(total), shape.xy);  // indices < 2^24: exact
}
