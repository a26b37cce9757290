// @include histopyramid.glsl
// @include merge.glsl
// Pass "merge.dirmax": the longest segment per direction, for the reach of merge.absorb's and
// merge.winner's cones (dirLongest in merge.glsl). DIR_BUCKETS buckets of 360° / DIR_BUCKETS by
// the segment's angle, four a texel (bucket k: texel k / 4, lane k % 4); only segments that can
// absorb or precede (start flag set) count. u_stage 0: fragment (g, r) takes row r of the line
// list for buckets 4g .. 4g + 3; u_stage 1: fragment (g, 0) takes the maximum over those rows
// (in u_dirRows). Four buckets a fragment: each row is read by a quarter as many fragments.
// Out: the longest length per bucket, 0 for none.
uniform int u_stage;
uniform sampler2D u_dirRows;
out vec4 o_max;

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  o_max = vec4(0.0);
  int count = listCount();
  if (u_stage == 1) {
    int rows = (count + u_outWidth - 1) / u_outWidth;  // the rows of the list, not its capacity
    for (int r = 0; r < rows; r++) o_max = max(o_max, texelFetch(u_dirRows, ivec2(t.x, r), 0));
    return;
  }
  int end = min((t.y + 1) * u_outWidth, count);
  for (int i = t.y * u_outWidth; i < end; i++) {
    vec4 shape = texelFetch(u_shape, listTexel(i), 0);
    int lane = dirBucket(shape.y) - 4 * t.x;
    if (lane < 0 || lane > 3 || !nearStart(i)) continue;
    o_max = max(o_max, vec4(equal(ivec4(lane), ivec4(0, 1, 2, 3))) * shape.x);
  }
}
