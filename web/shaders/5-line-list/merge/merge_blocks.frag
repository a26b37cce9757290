// @include common/histopyramid/histopyramid.glsl
// @include 5-line-list/merge/merge.glsl
// Pass "merge.blocks": per block of the image (2^u_blockLevel pixels square), the range of the
// line list whose segments start there — the merge's spatial lookup (see merge.glsl) — and
// the length of the longest of them that can absorb another (its start flag set; 0 for none):
// merge.absorb skips the blocks whose longest segment is too short to reach it. The list is in
// Morton order of the start pixels (u_starts), and a block's pixels are one range of Morton
// keys, so two binary searches over the list find its segments.
// Out: (first list index, count, 0, 0) and (longest length, 0, 0, 0).
layout(location = 0) out ivec4 o_range;
layout(location = 1) out vec4 o_max;

// The first list index whose start pixel's key is at least `key` (count when none).
int lowerBound(int key, int count) {
  int lo = 0, hi = count;
  while (lo < hi) {
    int mid = (lo + hi) >> 1;
    bool before = mortonKey(ivec2(texelFetch(u_starts, listTexel(mid), 0).xy)) < key;
    lo = before ? mid + 1 : lo;
    hi = before ? hi : mid;
  }
  return lo;
}

void main() {
  int block = mortonKey(ivec2(gl_FragCoord.xy));
  int count = listCount();
  int first = lowerBound(block << (2 * u_blockLevel), count);
  int end = lowerBound((block + 1) << (2 * u_blockLevel), count);
  o_range = ivec4(first, end - first, 0, 0);
  o_max = vec4(0.0);
  for (int i = first; i < end; i++) {
    if (nearStart(i)) o_max.x = max(o_max.x, lengthOf(i));
  }
}
