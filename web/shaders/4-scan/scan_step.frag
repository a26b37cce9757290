// @include common/nodes.glsl
// @include 4-scan/scan.glsl
// @include common/pointer_jump.glsl
// Pass "scan.step" / "scan.leap": one pass of the segmented scan by pointer jumping, one
// fragment per node and slot (codeTexel in nodes.glsl: no branch chooses a slot's texture),
// JUMPS jumps (2 in "scan.step", 8 in "scan.leap"; scan.glsl). The schedule's last pass is
// "scan.last", which also flags the segment starts. After it every node holds the count,
// centroid, second moments and last node of the run from it to the end of its segment: the
// line segment map (… 0 5 4 3 2 1 0 …, with a least-squares line attached).
layout(location = 0) out ivec4 o_a;
layout(location = 1) out ivec4 o_b;

void main() {
  ivec4 a, b;
  jump(a, b);
  o_a = a;
  o_b = b;
}
