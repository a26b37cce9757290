// Pass "noise": one fragment sums noise.tiles' 16×16 counts. At most half the sampled blocks
// above a bound: their median |g|² is at most that bound (harness/reference/atoms.py
// frame_noise). A clean frame (median ≤ NOISE_CLEAN_MEDIAN2, noise σ ≲ 1.2 grey levels)
// takes the lower of cleanThreshold and faintThreshold, a quiet one (median ≤
// NOISE_QUIET_MEDIAN2, σ ≲ 5.4) faintThreshold, a noisier one threshold (the twin's
// frame_threshold); where a clean frame's threshold is below threshold its NFA test counts
// fainter gradients too. faintThreshold is off by default (= threshold; its cost:
// docs/ALGORITHM.md, "The frame's noise"), cleanThreshold on (14: noise of σ 1.2 lays down no
// runs). Out: x = the frame's threshold², read by atoms (the atom test) and gather (the
// strong edges of the corner cut); y = 1 on a clean frame whose threshold is below threshold,
// read by nfa (its gradient bound); z = the kernel `blur` 3 takes (kernels.glsl), read by the
// gradient passes: 1, the 5×5, on a sharp frame (at least half its strong edge-width samples
// sharp, and at least one strong: atoms.py's frame_sharp) or a clean one; else 3, the 9×9, on
// a noisy one (not quiet); else 2, the 7×7 (frame_kernel); w = 1 on a clean frame, read by
// gather (the corner cut's strong edges: 2× the threshold where a frame is clean, not 3×;
// atoms.py's STRONG_CLEAN).
uniform isampler2D u_tiles;
uniform int u_total;            // the blocks sampled: u_blocks.x · u_blocks.y of noise.tiles
uniform int u_threshold2;       // ceil((16·threshold)²)
uniform int u_faintThreshold2;  // ceil((16·faintThreshold)²)
uniform int u_cleanThreshold2;  // ceil((16·cleanThreshold)²)
out ivec4 o_noise;

void main() {
  ivec4 above = ivec4(0);  // (quiet, clean, sharp, strong) counts
  for (int y = 0; y < 16; y++) {
    for (int x = 0; x < 16; x++) above += texelFetch(u_tiles, ivec2(x, y), 0);
  }
  bvec2 atMost = lessThanEqual(2 * above.xy, ivec2(u_total));  // (quiet, clean)
  int threshold2 = atMost.y ? min(u_cleanThreshold2, u_faintThreshold2)
                            : (atMost.x ? u_faintThreshold2 : u_threshold2);
  bool fainter = atMost.y && threshold2 < u_threshold2;
  // The 5×5 kernel where the edges are sharp, or where the noise is too low to need the 7×7's
  // averaging (the clean bound, whether or not the faint-edge mode is on); the 9×9 where the
  // noise is above the quiet bound (σ ≳ 5.4), whose runs of atoms the 7×7 leaves broken.
  bool fine = (above.w > 0 && 2 * above.z >= above.w) || atMost.y;
  int kernel = fine ? 1 : (atMost.x ? 2 : 3);
  o_noise = ivec4(threshold2, int(fainter), kernel, int(atMost.y));
}
