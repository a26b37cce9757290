// @include 1-luminance/luma.glsl
// Pass "noise.tiles": the first half of the frame's noise estimate (pass "noise" sums it).
// LSD's 2×2 gradient of the luma (as pass nfa computes it: com1 = d - a, com2 = b - c,
// gx = com1 + com2, gy = com1 - com2) on the blocks whose top-left pixel lies on a
// NOISE_STEP grid; most blocks hold no edge, so their median |g|² is the noise's (i.i.d.
// noise of σ grey levels: |g|² exponential with mean 8σ², median ≈ 5.5σ²). One fragment per
// tile of u_tile blocks (a fixed 16×16 grid of tiles over u_blocks blocks) counts the blocks
// with |g|² above NOISE_QUIET_MEDIAN2 (x) and the blocks that are not clean (y): |g|² above
// NOISE_CLEAN_MEDIAN2, or the same gradient of the four 2×2 sums of the 4×4 block from that
// pixel above NOISE_CLEAN_COARSE2 (noise that JPEG or demosaicking spreads over a few pixels
// hides from the 2×2 gradient but not from the sums'; atoms.py has the bound's maths).
// harness/reference/atoms.py (noise_counts) counts the same.
// The same fragment counts the frame's edge width on its tile of u_sampleTile samples, pixels
// (8 + 16i, 8 + 16j): the *strong* samples (w; a 7×7 |g₇| of a step of at least EDGE_STRONG_STEP
// grey levels) and, among them, the *sharp* ones (z; |g₅| / |g₇|, normalised to a step, at
// least τ ≈ 0.949), as atoms.py's edge_width_counts (which has the maths). Each sample takes
// both kernels' full gradient on a 7×7 window of luma, as gradient.x and gradient.y compute it.
// @include 2-atoms/kernels.glsl
uniform sampler2D u_frame;
uniform ivec2 u_blocks;      // the sampled blocks: ⌊(W - 2) / NOISE_STEP⌋ + 1 by ⌊(H - 2) / …⌋ + 1
uniform ivec2 u_tile;        // blocks per tile: ⌈u_blocks / 16⌉
uniform ivec2 u_samples;     // the edge-width samples: ⌊(W - 9) / EDGE_STEP⌋ + 1 by …
uniform ivec2 u_sampleTile;  // samples per tile: ⌈u_samples / 16⌉
out ivec4 o_count;

const int NOISE_STEP = 4;
const int NOISE_QUIET_MEDIAN2 = 160;  // 5.5σ² at σ = 5.4 grey levels
const int NOISE_CLEAN_MEDIAN2 = 8;    // 5.5σ² at σ = 1.2 grey levels
const int NOISE_CLEAN_COARSE2 = 512;  // the 2×2 sums' |g|²: σ of the 2×2 means ≲ 2.4
const int EDGE_STEP = 16;
const int EDGE_STRONG2 = 640000;   // (40 · EDGE_STRONG_STEP)², EDGE_STRONG_STEP = 20
const int EDGE_SQUARE_SHIFT = 8;   // both squares < 2^30 before, so 324 · (b >> 8) < 2^31
const int EDGE_SHARP_G5 = 250;     // sharp: 250 |g₅|² ≥ 324 |g₇|² (ρ² ≥ 9/10)
const int EDGE_SHARP_G7 = 324;

// A kernel's taps at offsets -3 .. 3 as arrays (kernels.glsl's KERNEL_k(M); the 5×5's and
// the 7×7's taps at ±4 are 0).
#define SMOOTH(c, s1, s2, s3, s4, d1, d2, d3, d4, shift) int[7](s3, s2, s1, c, s1, s2, s3)
#define DERIVATIVE(c, s1, s2, s3, s4, d1, d2, d3, d4, shift) int[7](-d3, -d2, -d1, 0, d1, d2, d3)
const int S5[7] = KERNEL_1(SMOOTH), D5[7] = KERNEL_1(DERIVATIVE);
const int S7[7] = KERNEL_2(SMOOTH), D7[7] = KERNEL_2(DERIVATIVE);

// (sharp, strong) of the sample at p: (|g₅|², |g₇|²) of the two kernels' gradients there,
// borders clamped as the gradient passes clamp them; the 7×7's rounding shift of 4.
ivec2 edgeSample(ivec2 p, ivec2 last) {
  ivec2 g5 = ivec2(0), g7 = ivec2(0);
  for (int j = 0; j < 7; j++) {
    int y = clamp(p.y + j - 3, 0, last.y);
    ivec2 row5 = ivec2(0), row7 = ivec2(0);  // (S·L, D·L) along the row
    for (int i = 0; i < 7; i++) {
      int l = lumaAt(u_frame, ivec2(clamp(p.x + i - 3, 0, last.x), y));
      row5 += ivec2(S5[i], D5[i]) * l;
      row7 += ivec2(S7[i], D7[i]) * l;
    }
    g5 += ivec2(S5[j] * row5.y, D5[j] * row5.x);  // gx = S·(D·L), gy = D·(S·L)
    g7 += ivec2(S7[j] * row7.y, D7[j] * row7.x);
  }
  g7 = (g7 + 8) >> 4;
  int a = g5.x * g5.x + g5.y * g5.y, b = g7.x * g7.x + g7.y * g7.y;
  bool strong = b >= EDGE_STRONG2;
  a >>= EDGE_SQUARE_SHIFT;
  b >>= EDGE_SQUARE_SHIFT;
  return ivec2(int(strong && EDGE_SHARP_G5 * a >= EDGE_SHARP_G7 * b), int(strong));
}

// LSD's 2×2 |g|² of a b / c d (luma.glsl's lsdGradient, as pass nfa takes it).
int gradient2(int a, int b, int c, int d) {
  ivec2 g = lsdGradient(a, b, c, d);
  return g.x * g.x + g.y * g.y;
}

// The 2×2 sum of lumas from p, pixels beyond the frame clamped to its last row and column.
int sum2x2(ivec2 p, ivec2 last) {
  return lumaAt(u_frame, min(p, last)) + lumaAt(u_frame, min(p + ivec2(1, 0), last)) +
         lumaAt(u_frame, min(p + ivec2(0, 1), last)) + lumaAt(u_frame, min(p + ivec2(1, 1), last));
}

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  ivec2 first = o * u_tile, last = min(first + u_tile, u_blocks);
  ivec2 corner = textureSize(u_frame, 0) - 1;  // the frame's last pixel
  ivec2 above = ivec2(0);
  for (int by = first.y; by < last.y; by++) {
    for (int bx = first.x; bx < last.x; bx++) {
      ivec2 b = ivec2(bx, by) * NOISE_STEP;
      int a = lumaAt(u_frame, b), r = lumaAt(u_frame, b + ivec2(1, 0));
      int c = lumaAt(u_frame, b + ivec2(0, 1)), d = lumaAt(u_frame, b + ivec2(1, 1));
      int mag2 = gradient2(a, r, c, d);
      int coarse2 = gradient2(a + r + c + d, sum2x2(b + ivec2(2, 0), corner),
                              sum2x2(b + ivec2(0, 2), corner), sum2x2(b + ivec2(2, 2), corner));
      bool unclean = mag2 > NOISE_CLEAN_MEDIAN2 || coarse2 > NOISE_CLEAN_COARSE2;
      above += ivec2(int(mag2 > NOISE_QUIET_MEDIAN2), int(unclean));
    }
  }
  ivec2 edges = ivec2(0);
  ivec2 firstSample = o * u_sampleTile, lastSample = min(firstSample + u_sampleTile, u_samples);
  for (int sy = firstSample.y; sy < lastSample.y; sy++) {
    for (int sx = firstSample.x; sx < lastSample.x; sx++) {
      edges += edgeSample(ivec2(sx, sy) * EDGE_STEP + EDGE_STEP / 2, corner);
    }
  }
  o_count = ivec4(above, edges);
}
