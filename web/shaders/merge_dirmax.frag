// @include histopyramid.glsl
// @include merge.glsl
// Pass "merge.dirmax": the longest segment per direction, for the reach of merge.absorb's
// cone. DIR_BUCKETS buckets of 360° / DIR_BUCKETS by the segment's angle; only segments that
// can absorb (start flag set) count. u_stage 0: fragment (k, r) takes row r of the line list;
// u_stage 1: fragment (k, 0) takes the maximum over those rows (in u_dirRows).
// Out: (longest length, 0, 0, 0), 0 for none.
uniform int u_stage;
uniform sampler2D u_dirRows;
out vec4 o_max;

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  o_max = vec4(0.0);
  int count = listCount();
  if (u_stage == 1) {
    int rows = (count + u_outWidth - 1) / u_outWidth;  // the rows of the list, not its capacity
    for (int r = 0; r < rows; r++) {
      o_max.x = max(o_max.x, texelFetch(u_dirRows, ivec2(t.x, r), 0).x);
    }
    return;
  }
  int end = min((t.y + 1) * u_outWidth, count);
  for (int i = t.y * u_outWidth; i < end; i++) {
    vec4 shape = texelFetch(u_shape, listTexel(i), 0);
    if (dirBucket(shape.y) == t.x && nearStart(i)) o_max.x = max(o_max.x, shape.x);
  }
}
