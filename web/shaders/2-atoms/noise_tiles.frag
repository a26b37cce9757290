// @include 1-luminance/luma.glsl
// Pass "noise.tiles": the first half of the frame's noise estimate (pass "noise" sums it).
// LSD's 2×2 gradient of the luma (as pass nfa computes it: com1 = d - a, com2 = b - c,
// gx = com1 + com2, gy = com1 - com2) on the blocks whose top-left pixel lies on a
// NOISE_STEP grid; most blocks hold no edge, so their median |g|² is the noise's (i.i.d.
// noise of σ grey levels: |g|² exponential with mean 8σ², median ≈ 5.5σ²). One fragment per
// tile of u_tile blocks (a fixed 16×16 grid of tiles over u_blocks blocks) counts the blocks
// with |g|² above NOISE_QUIET_MEDIAN2 (x) and above NOISE_CLEAN_MEDIAN2 (y).
// harness/reference/atoms.py (noise_counts) counts the same.
uniform sampler2D u_frame;
uniform ivec2 u_blocks;  // the sampled blocks: ⌊(W - 2) / NOISE_STEP⌋ + 1 by ⌊(H - 2) / …⌋ + 1
uniform ivec2 u_tile;    // blocks per tile: ⌈u_blocks / 16⌉
out ivec4 o_count;

const int NOISE_STEP = 4;
const int NOISE_QUIET_MEDIAN2 = 160;  // 5.5σ² at σ = 5.4 grey levels
const int NOISE_CLEAN_MEDIAN2 = 8;    // 5.5σ² at σ = 1.2 grey levels

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  ivec2 first = o * u_tile, last = min(first + u_tile, u_blocks);
  ivec2 above = ivec2(0);
  for (int by = first.y; by < last.y; by++) {
    for (int bx = first.x; bx < last.x; bx++) {
      ivec2 b = ivec2(bx, by) * NOISE_STEP;
      int a = lumaAt(u_frame, b), r = lumaAt(u_frame, b + ivec2(1, 0));
      int c = lumaAt(u_frame, b + ivec2(0, 1)), d = lumaAt(u_frame, b + ivec2(1, 1));
      int com1 = d - a, com2 = r - c;
      int gx = com1 + com2, gy = com1 - com2;
      int mag2 = gx * gx + gy * gy;
      above += ivec2(int(mag2 > NOISE_QUIET_MEDIAN2), int(mag2 > NOISE_CLEAN_MEDIAN2));
    }
  }
  o_count = ivec4(above, 0, 0);
}
