// @include common/histopyramid/histopyramid.glsl
// @include 5-line-list/merge/merge.glsl
// Pass "merge.init": the merge scan's starting state per segment. A successor is kept where it
// kept this segment as its predecessor; a head has no predecessor and is not absorbed.
//   A = (next or -1, last, atoms, head: 1 when no predecessor)
//   B = (score, contrast × length, length, rms)
uniform isampler2D u_links;
uniform isampler2D u_winners;
uniform isampler2D u_absorbed;
uniform sampler2D u_extra;  // (contrast, polarity, atoms, rms)
layout(location = 0) out ivec4 o_a;
layout(location = 1) out vec4 o_b;

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  int i = t.y * u_outWidth + t.x;
  o_a = ivec4(-1, i, 0, 0);
  o_b = vec4(0.0);
  int count = listCount();
  if (i >= count) return;
  int succ = texelFetch(u_links, t, 0).x;
  int next = succ >= 0 && texelFetch(u_winners, listTexel(succ), 0).x == i ? succ : -1;
  vec4 shape = texelFetch(u_shape, t, 0);
  vec4 extra = texelFetch(u_extra, t, 0);
  bool head = texelFetch(u_winners, t, 0).x < 0 && texelFetch(u_absorbed, t, 0).x == 0;
  o_a = ivec4(next, i, int(extra.z), head ? 1 : 0);
  o_b = vec4(shape.w, extra.x * shape.x, shape.x, extra.w);
}
