// @include common/histopyramid/histopyramid.glsl
// @include 5-line-list/merge/merge.glsl
// @include 5-line-list/merge/merge_chain.glsl
// @include common/pointer_jump.glsl
// Pass "merge.out": the last pass of pointer jumping over the merged chains
// (merge_chain.glsl), which writes the merged line list from each chain's final state (so no
// pass reads the state again). A chain head reports from its own start to its tail's end, with
// summed score and atoms, length-weighted contrast and the largest rms; the other pieces of a
// chain write zeros (length 0) and are dropped when the list is read back (pass nfa cuts
// the chains whose summed score is below minScore). The bin field keeps the head's bin and
// the extension steps of the chain's outer ends (bits 6-10: the head's at p1, 11-15: the
// tail's at p2; see linelist.frag), which nfa applies.
layout(location = 0) out vec4 o_ends;
layout(location = 1) out vec4 o_shape;
layout(location = 2) out vec4 o_extra;

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  int i = t.y * u_outWidth + t.x;
  o_ends = o_shape = o_extra = vec4(0.0);
  int count = listCount();
  if (i >= count) return;
  ivec4 a;
  vec4 b;
  jump(a, b);
  if (a.w == 0) return;
  ivec2 tail = listTexel(a.y);
  vec2 p1 = texelFetch(u_ends, t, 0).xy;
  vec2 p2 = texelFetch(u_ends, tail, 0).zw;
  vec2 e = p2 - p1;
  float length_ = sqrt(e.x * e.x + e.y * e.y);
  float angle = mod(degrees(atan(e.y, e.x)) + 360.0, 360.0);
  if (e.y == 0.0 && e.x < 0.0) angle = 180.0;
  vec4 shape = texelFetch(u_shape, t, 0);
  o_ends = vec4(p1, p2);
  int packed = (int(shape.z) & 2047) | (int(texelFetch(u_shape, tail, 0).z) & (31 << 11));
  o_shape = vec4(length_, angle, float(packed), b.x);
  o_extra = vec4(b.y / max(b.z, 1e-6), angle < 180.0 ? 1.0 : -1.0, float(a.z), b.w);
}
