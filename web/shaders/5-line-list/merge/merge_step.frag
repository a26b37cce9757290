// @include common/histopyramid/histopyramid.glsl
// @include 5-line-list/merge/merge.glsl
// @include 5-line-list/merge/merge_chain.glsl
// @include common/pointer_jump.glsl
// Pass "merge.step": a pass of pointer jumping over the merged chains (merge_chain.glsl); the
// schedule's last pass is "merge.out", which writes the merged list instead of the state.
layout(location = 0) out ivec4 o_a;
layout(location = 1) out vec4 o_b;

void main() {
  ivec4 a;
  vec4 b;
  jump(a, b);
  o_a = a;
  o_b = b;
}
