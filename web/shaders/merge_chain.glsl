// Pointer jumping over the merged chains (prepended by the loader; passes "merge.step" and
// "merge.out"), as the scan's over the atoms: each segment absorbs the sums of the chain its
// pointer reaches and jumps on, JUMPS (8) times, all from the previous pass's state, so a
// chain's covered length grows ninefold per pass. Most chains are one or two pieces long: a
// pass costs little more than one jump. Needs merge.glsl (listTexel) included before it.
//   A = (next or -1, last, atoms, head: 1 when no predecessor)
//   B = (score, contrast × length, length, rms)
uniform isampler2D u_a;
uniform sampler2D u_b;
#define JUMP_B vec4  // the loop itself: pointer_jump.glsl, included after this file

// Absorbs the previous pass's state of list position a.x into (a, b).
void absorb(inout ivec4 a, inout vec4 b) {
  ivec2 q = listTexel(a.x);
  ivec4 aq = texelFetch(u_a, q, 0);
  vec4 bq = texelFetch(u_b, q, 0);
  a = ivec4(aq.x, aq.y, a.z + aq.z, a.w);
  b = vec4(b.x + bq.x, b.y + bq.y, b.z + bq.z, max(b.w, bq.w));
}
