// @include histopyramid.glsl
// @include merge.glsl
// Pass "merge.blockmax": per block of the image (2^u_blockLevel pixels square), the
// length of the longest segment starting there that can absorb another (its start flag set),
// 0 for none. merge.absorb skips the blocks whose longest segment is too short to reach it.
// Out: (longest length, 0, 0, 0).
out vec4 o_max;

void main() {
  ivec2 block = ivec2(gl_FragCoord.xy);
  o_max = vec4(0.0);
  ivec2 range = texelFetch(u_blocks, block, 0).xy;
  if (range.y == 0) return;
  int first = range.x;
  int end = min(first + range.y, listCount());
  for (int i = first; i < end; i++) {
    if (nearStart(i)) o_max.x = max(o_max.x, lengthOf(i));
  }
}
