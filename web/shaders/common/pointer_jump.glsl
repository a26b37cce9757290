// The pointer-jumping loop of the segmented scan (scan.glsl) and of the merge's chains
// (merge_chain.glsl), included at the end of one of them. The includer gives the type of the state's second texel (JUMP_B, and JUMP_B_SAMPLER
// for its texture), where a pointer's state lies (jumpTexel) and absorb(), which takes in the
// state that a's pointer reaches and jumps to that state's pointer.
uniform isampler2D u_a;  // the previous pass's state
uniform JUMP_B_SAMPLER u_b;
//
// This fragment's state after the pass: JUMPS jumps, every one read from the previous pass's
// state, so what a node holds grows (JUMPS + 1)-fold. A node whose chain has ended (a.x < 0)
// leaves the loop. That is cheap where a whole 2×2 group has ended, as in most groups of the
// later passes: SwiftShader runs a loop's body once for every group, masked, but no further
// iteration once no lane needs one (see jumpSchedule in linemaps.js).
void jump(out ivec4 a, out JUMP_B b) {
  ivec2 t = ivec2(gl_FragCoord.xy);
  a = texelFetch(u_a, t, 0);
  b = texelFetch(u_b, t, 0);
  for (int i = 0; i < JUMPS; i++) {
    if (a.x < 0) break;
    ivec2 q = jumpTexel(a.x);
    absorb(a, b, texelFetch(u_a, q, 0), texelFetch(u_b, q, 0));
  }
}
