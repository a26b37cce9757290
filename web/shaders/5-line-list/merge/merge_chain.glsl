// Pointer jumping over the merged chains (passes "merge.step" and "merge.out"), as the scan's
// over the atoms: each segment absorbs the sums of the chain its pointer reaches and jumps on,
// JUMPS (64, mergeSchedule in schedules.js) times, all from the previous pass's state, so a
// chain's covered length grows 65-fold per pass. Most chains are one or two pieces long: a
// pass costs little more than one jump. The state lies in the line list (listTexel,
// merge.glsl). The loop itself, and the state's textures u_a and u_b, are pointer_jump.glsl's,
// included at the end: it needs the JUMP_B types, jumpTexel and absorb defined here.
// @include 5-line-list/merge/merge.glsl
//   A = (next or -1, last, atoms, head: 1 when no predecessor)
//   B = (score, contrast × length, length, rms)
#define JUMP_B vec4
#define JUMP_B_SAMPLER sampler2D

// Where the state of list position `pointer` lies.
ivec2 jumpTexel(int pointer) {
  return listTexel(pointer);
}

// Absorbs the previous pass's state (aq, bq) of list position a.x into (a, b).
void absorb(inout ivec4 a, inout vec4 b, ivec4 aq, vec4 bq) {
  a = ivec4(aq.x, aq.y, a.z + aq.z, a.w);
  b = vec4(b.x + bq.x, b.y + bq.y, b.z + bq.z, max(b.w, bq.w));
}

// @include common/pointer_jump.glsl
