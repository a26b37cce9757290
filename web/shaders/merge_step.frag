// @include histopyramid.glsl
// @include merge.glsl
// Pass "merge.step": pointer jumping over the merged chains (as scan.leap over the atoms):
// each segment absorbs the sums of the chain its pointer reaches and jumps on, JUMPS (8)
// times, all from the previous pass's state, so a chain's covered length grows ninefold per
// pass. Most chains are one or two pieces long: the passes cost little more than one jump.
uniform isampler2D u_a;
uniform sampler2D u_b;
layout(location = 0) out ivec4 o_a;
layout(location = 1) out vec4 o_b;

// Absorbs the previous step's state of list position a.x (when there is one) into (a, b).
void absorb(inout ivec4 a, inout vec4 b) {
  ivec2 q = listTexel(a.x);
  ivec4 aq = texelFetch(u_a, q, 0);
  vec4 bq = texelFetch(u_b, q, 0);
  a = ivec4(aq.x, aq.y, a.z + aq.z, a.w);
  b = vec4(b.x + bq.x, b.y + bq.y, b.z + bq.z, max(b.w, bq.w));
}

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  ivec4 a = texelFetch(u_a, t, 0);
  vec4 b = texelFetch(u_b, t, 0);
  for (int i = 0; i < JUMPS; i++) {
    if (a.x < 0) break;
    absorb(a, b);
  }
  o_a = a;
  o_b = b;
}
