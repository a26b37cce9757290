// @include common/histopyramid/histopyramid.glsl
// @include 1-luminance/luma.glsl
// Pass "nfa": the a-contrario validation of the final line list (after merge.out, or after
// linelist when the merge is off), one fragment per entry: LSD's number of false alarms (von
// Gioi et al., IPOL 2012). Along the segment, one sample per pixel of length (m = ⌊length⌋
// samples, at the centres of m equal steps) on each of two lines 0.5 px either side of it.
// Each sample takes the 2×2 block of pixels nearest it and LSD's gradient of the luma there
// (integer), and is aligned when gx² + gy² ≥ NFA_MIN_GRADIENT2 (LSD's quantisation bound;
// NFA_MIN_GRADIENT2_CLEAN where pass noise found the frame clean) and its edge direction
// (-gy, gx) lies within one bin of the segment's direction p1 → p2 (a cos² test, polarity
// kept). Three rectangles are tried, as LSD tries widths: both lines
// (n = 2m: an edge that blur spreads over two pixels) and either line alone (n = m: a sharp
// edge, whose gradient only the one row of blocks straddling it sees; the two lines' blocks
// lie one pixel apart, so one of them is that row). For each, k aligned of n; under the
// a-contrario model each sample is aligned with probability p = 2 / bins, and
// the binomial tail is bounded by Chernoff's B(n, k, p) ≤ exp(-n·KL(k/n ‖ p)) (exact at
// k = n; a closed form, robust in float32: no log-gamma, no sum over the tail). log10 NFA =
// log10 N_tests - n·KL / ln 10 with N_tests = W·H·bins·3 (one candidate per start pixel and
// layer, three rectangles); the best rectangle counts. The entry is kept when log10 NFA ≤
// u_logEpsilon, else written as zeros (length 0: dropped on read-back, like a merged-away
// piece). A kept entry is ranked — its score becomes (strength + ½ · -log10 NFA · contrast /
// 255) × a straightness weight, its polarity channel carries -log10 NFA — and its ends are
// walked on to a tip (extensionLength). harness/reference/line_list.py (nfa_counts, log10_nfa,
// rank_segments, extend_ends) computes the same in the same float32 order.
uniform sampler2D u_ends;   // the list being validated: (x1, y1, x2, y2)
uniform sampler2D u_shape;  // (length, angle, bin, score)
uniform sampler2D u_extra;  // (contrast, polarity, atoms, rms)
uniform sampler2D u_frame;  // its luma
uniform int u_maxSegments;
uniform float u_p;          // 2 / bins: the share of directions within one bin either side
uniform float u_cos2;       // cos²(360° / bins)
uniform float u_logTests;   // log10(W·H·bins·3)
uniform float u_logEpsilon;
uniform float u_minScore;       // the strength cut before the test (merged chains: summed)
uniform float u_cleanMinScore;  // the same where the noise texel's y is 1
uniform isampler2D u_noise; // pass noise: y = 1 where the frame is clean
layout(location = 0) out vec4 o_ends;
layout(location = 1) out vec4 o_shape;
layout(location = 2) out vec4 o_extra;  // (contrast, -log10 NFA, atoms, rms)

const float END_SEARCH_STEP = 0.25;  // linelist.frag's quarter pixels

// px an end moves for `steps` kept quarter pixels: half a step past the last one.
float extensionLength(int steps) {
  return steps > 0 ? (float(steps) + 0.5) * END_SEARCH_STEP : 0.0;
}

const int NFA_MIN_GRADIENT2 = 110;  // 4·(2 / sin 22.5°)² = 109.3: LSD's ρ for q = 2
const int NFA_MIN_GRADIENT2_CLEAN = 40;  // 4·(1.2 / sin 22.5°)² = 39.3: q = 1.2, a clean frame
const float INV_LN10 = 0.4342944819;
// The rank: the weight of the NFA's evidence beside the strength (NFA_RANK_WEIGHT in the twin),
// and the straightness weight exp(-(rms / 0.75 px)²)'s 1 / 0.75² (STRAIGHT_RMS).
const float NFA_RANK_WEIGHT = 0.5;
const float INV_STRAIGHT_RMS2 = 1.7777778;

// Whether the 2×2 block nearest s (its top-left pixel floor(s)) has a gradient aligned with v
// and |g|² ≥ bound.
bool aligned(vec2 s, vec2 v, ivec2 size, int bound) {
  ivec2 b = ivec2(floor(s));
  if (b.x < 0 || b.y < 0 || b.x >= size.x - 1 || b.y >= size.y - 1) return false;
  int a = lumaAt(u_frame, b), r = lumaAt(u_frame, b + ivec2(1, 0));
  int c = lumaAt(u_frame, b + ivec2(0, 1)), d = lumaAt(u_frame, b + ivec2(1, 1));
  ivec2 g = lsdGradient(a, r, c, d);
  int mag2 = g.x * g.x + g.y * g.y;
  float dot_ = float(-g.y) * v.x + float(g.x) * v.y;
  return mag2 >= bound && dot_ > 0.0 && dot_ * dot_ >= u_cos2 * float(mag2);
}

// log10 N_tests - n·KL(k/n ‖ p) / ln 10: kl = k ln(k / np) + (n - k) ln((n - k) / (n - np))
// for k > np, else 0 (the bound B ≤ 1).
float log10Nfa(int k, int n) {
  float nf = float(n), kf = float(k);
  float npf = nf * u_p;
  float kl = 0.0;  // n·KL(k/n ‖ p), nats
  if (kf > npf) {
    kl = kf * log(kf / npf);
    if (kf < nf) kl += (nf - kf) * log((nf - kf) / (nf - npf));
  }
  return u_logTests - kl * INV_LN10;
}

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  int i = t.y * (1 << OUT_SHIFT) + t.x;
  o_ends = o_shape = o_extra = vec4(0.0);
  if (i >= min(pyramidTotal(), u_maxSegments)) return;
  vec4 shape = texelFetch(u_shape, t, 0);
  if (shape.x <= 0.0) return;  // merged away
  // A clean frame whose threshold is below threshold (the noise texel's y): the NFA counts
  // fainter gradients and the strength cut is cleanMinScore's (no noise lays down faint runs
  // there, so the test alone judges); elsewhere LSD's bound and minScore.
  bool clean = texelFetch(u_noise, ivec2(0), 0).y == 1;
  if (shape.w < (clean ? u_cleanMinScore : u_minScore)) return;
  vec4 ends = texelFetch(u_ends, t, 0);
  int bound = clean ? NFA_MIN_GRADIENT2_CLEAN : NFA_MIN_GRADIENT2;
  vec2 e = ends.zw - ends.xy;
  vec2 v = e / max(shape.x, 1e-6);
  int m = max(1, int(floor(shape.x)));
  float inv = 0.5 / float(m);
  vec2 across = vec2(-v.y, v.x) * 0.5;
  ivec2 size = textureSize(u_frame, 0);
  int minus = 0, plus = 0;  // aligned samples on the lines q - across and q + across
  // Every sample is counted (no early decision): the NFA is a field of the result and the
  // rank, so a segment's whole length enters it, not only the part that decided the test.
  for (int j = 0; j < m; j++) {
    float fr = float(2 * j + 1) * inv;
    vec2 q = vec2(ends.x + e.x * fr, ends.y + e.y * fr);
    minus += int(aligned(q - across, v, size, bound));
    plus += int(aligned(q + across, v, size, bound));
  }
  float logNfa = min(log10Nfa(minus + plus, 2 * m), min(log10Nfa(minus, m), log10Nfa(plus, m)));
  if (logNfa > u_logEpsilon) return;
  // A valid segment's ends walk on to a tip along it, by the quarter pixels linelist found
  // (bin field bits 6-10 at p1, 11-15 at p2; extendSteps in linelist.frag): after the test,
  // which judges the refined segment.
  int packed = int(shape.z);
  vec2 p1 = ends.xy - v * extensionLength((packed >> 6) & 31);
  vec2 p2 = ends.zw + v * extensionLength((packed >> 11) & 31);
  vec2 f = p2 - p1;
  // The rank (rank_segments in the twin): the strength (length × contrast / 255 before the
  // extension, summed over a merged chain's pieces: shape.w) plus half the a-contrario
  // evidence -log10 NFA times the contrast in grey levels / 255, weighted by how straight the
  // atoms lie (a run bent round a corner or along a curve has rms of a pixel or more).
  vec4 extra = texelFetch(u_extra, t, 0);
  float nfa = -logNfa;
  float straight = exp(-(extra.w * extra.w) * INV_STRAIGHT_RMS2);
  float score = (shape.w + NFA_RANK_WEIGHT * nfa * max(extra.x, 0.0) / 255.0) * straight;
  o_ends = vec4(p1, p2);
  o_shape = vec4(sqrt(f.x * f.x + f.y * f.y), shape.y, float(packed & 63), score);
  // The polarity channel carries the NFA: polarity is the sign of the angle's half-turn
  // (+1 below 180°), so the read-back derives it from the angle (records.js interleave) and
  // the list keeps its three planes.
  o_extra = vec4(extra.x, nfa, extra.z, extra.w);
}
