// @include 1-luminance/luma.glsl
// @include 6-primitives/markers/markers.glsl
// Pass "markers.decode": one thread per quad of the quad list reads it as a marker (in the
// layout of decodeIndex, markers.glsl). Through
// the quad's homography, each cell of the (n + 2)² grid (the black border and the n × n code)
// is sampled at 3 × 3 points over its middle half, bilinearly on the frame's integer luma
// (pixel centres at integers). The quad's own contrast sets the threshold: black is the mean
// of the border cells, white the brighter of a ring just outside the quad and the brightest
// code cell, the threshold their midpoint. A quad is a marker when its mean opposite sides
// differ by at most u_maxAspect (a square tilted ~73° from the line of sight), white − black
// and ring − black are both at least u_minContrast (a dark border on a brighter surround), at
// most u_borderErrors border cells read white, at most u_maxUncertain code cells lie in the
// middle half between black and white (a marker's cells are black or white; text and texture
// give grays), and its code lies within u_maxHamming bits of a dictionary code in one of its
// four rotations (nearest first; ties: the lower id, then the lower rotation).
// Out, in decodeIndex's layout (markers.js reads back the texels of the frame's quads and
// takes their corners from the quad list it read already): (id, hamming, quad index,
// rotation), id -1 where the quad is no marker.
uniform sampler2D u_frame;
uniform usampler2D u_dictionary;  // texel (m, 0): rotations 0, 1 as (lo, hi) words; (m, 1): 2, 3
// MARKER_SIZE (a loader define, one program per dictionary size: 4, 5 or 6): n, the code
// cells per side. A constant n gives the loops constant bounds and the cell arrays their
// exact sizes, so a compiler can unroll the loops and keep the arrays in registers (a
// software rasteriser otherwise indexes them in memory, lane by lane).
uniform int u_dictionarySize;     // M codes
uniform int u_maxHamming;
uniform int u_borderErrors;
uniform int u_maxUncertain;
uniform float u_minContrast;
uniform float u_maxAspect;
uniform int u_capacity;           // entries of the quad list
layout(location = 0) out ivec4 o_marker;

// Luma at a point, bilinear between the four pixels around it, the point clamped to the
// image (harness/reference/line_list.py's sample_bilinear, in its operation order).
float lumaBilinear(vec2 p, ivec2 size) {
  vec2 q = clamp(p, vec2(0.0), vec2(size - 1));
  vec2 f = floor(q);
  vec2 w = q - f;
  ivec2 lo = ivec2(f);
  ivec2 hi = min(lo + 1, size - 1);
  float a = float(lumaAt(u_frame, lo));
  float b = float(lumaAt(u_frame, ivec2(hi.x, lo.y)));
  float c = float(lumaAt(u_frame, ivec2(lo.x, hi.y)));
  float d = float(lumaAt(u_frame, hi));
  float top = a + (b - a) * w.x;
  float bottom = c + (d - c) * w.x;
  return top + (bottom - top) * w.y;
}

// Set bits of the 64-bit word (lo, hi) (GLSL ES 3.00 has no bitCount): the SWAR sums of bit
// pairs and nibbles of each half, then the two halves' nibble sums added (each at most
// 4 + 4 = 8, so a nibble still holds it) and summed over bytes once — the same count as two
// 32-bit counts added, in fewer operations.
int popCount64(uint lo, uint hi) {
  lo = lo - ((lo >> 1) & 0x55555555u);
  hi = hi - ((hi >> 1) & 0x55555555u);
  lo = (lo & 0x33333333u) + ((lo >> 2) & 0x33333333u);
  hi = (hi & 0x33333333u) + ((hi >> 2) & 0x33333333u);
  uint v = lo + hi;
  return int((((v & 0x0f0f0f0fu) + ((v >> 4) & 0x0f0f0f0fu)) * 0x01010101u) >> 24);
}

// Mean luma of grid cell (col, row) of `cells` per side: 3 × 3 samples at ±1/4 cell.
float cellMean(mat3 H, float col, float row, float cells, ivec2 size) {
  float sum = 0.0;
  for (int sy = -1; sy <= 1; sy++) {
    for (int sx = -1; sx <= 1; sx++) {
      vec2 uv = (vec2(col, row) + 0.5 + 0.25 * vec2(float(sx), float(sy))) / cells;
      sum += lumaBilinear(warp(H, uv), size);
    }
  }
  return sum / 9.0;
}

void main() {
  int index = decodeIndex(ivec2(gl_FragCoord.xy));
  o_marker = ivec4(-1);
  if (index >= u_capacity) return;
  ivec2 t = quadTexel(index);
  if (texelFetch(u_ids, t, 0).x < 0) return;  // past the quad list's end
  vec2 c[4];
  quadCorners(t, c);
  float a = 0.5 * (distance(c[0], c[1]) + distance(c[2], c[3]));
  float b = 0.5 * (distance(c[1], c[2]) + distance(c[3], c[0]));
  if (max(a, b) > u_maxAspect * min(a, b)) return;
  mat3 H = squareToQuad(c);
  ivec2 size = textureSize(u_frame, 0);
  const int n = MARKER_SIZE;
  const int cells = n + 2;
  const float fc = float(cells);
  // black: the border cells; white: the ring half a cell outside the quad, or the code's
  // brightest cell (a neighbour touching the border darkens the ring).
  float border[4 * (n + 1)];
  float black = 0.0;
  float ring = 0.0;
  const float last = fc - 1.0;
  for (int k = 0; k < cells - 1; k++) {
    float fk = float(k);
    border[4 * k] = cellMean(H, fk, 0.0, fc, size);
    border[4 * k + 1] = cellMean(H, last, fk, fc, size);
    border[4 * k + 2] = cellMean(H, last - fk, last, fc, size);
    border[4 * k + 3] = cellMean(H, 0.0, last - fk, fc, size);
    black += ((border[4 * k] + border[4 * k + 1]) + border[4 * k + 2]) + border[4 * k + 3];
    ring += ((lumaBilinear(warp(H, vec2((fk + 0.5) / fc, -0.5 / fc)), size) +
              lumaBilinear(warp(H, vec2(1.0 + 0.5 / fc, (fk + 0.5) / fc)), size)) +
             lumaBilinear(warp(H, vec2(1.0 - (fk + 0.5) / fc, 1.0 + 0.5 / fc)), size)) +
            lumaBilinear(warp(H, vec2(-0.5 / fc, 1.0 - (fk + 0.5) / fc)), size);
  }
  const int borderCells = 4 * (cells - 1);
  black /= float(borderCells);
  ring /= float(borderCells);
  // A border no darker than its surround is no marker: most false quads stop here, before
  // their code cells are sampled (white ≥ ring, so the test below would reject them too).
  if (ring - black < u_minContrast) return;
  float code[n * n];
  float brightest = 0.0;
  for (int r = 0; r < n; r++) {
    for (int k = 0; k < n; k++) {
      float v = cellMean(H, float(k + 1), float(r + 1), fc, size);
      code[r * n + k] = v;
      brightest = max(brightest, v);
    }
  }
  float white = max(ring, brightest);
  if (white - black < u_minContrast) return;
  float threshold = 0.5 * (black + white);
  float quarter = 0.25 * (white - black);
  int uncertain = 0;
  for (int k = 0; k < n * n; k++) {
    uncertain += int(code[k] > black + quarter && code[k] < white - quarter);
  }
  if (uncertain > u_maxUncertain) return;
  int errors = 0;
  for (int k = 0; k < borderCells; k++) errors += int(border[k] > threshold);
  if (errors > u_borderErrors) return;
  // The code, row-major from the quad's first corner, first cell the most significant bit:
  // bits 0..31 in lo, the rest in hi.
  uvec2 bits = uvec2(0u);
  const int total = n * n;
  for (int k = 0; k < total; k++) {
    int b = total - 1 - k;
    uint one = uint(code[k] > threshold);
    if (b < 32) bits.x |= one << uint(b); else bits.y |= one << uint(b - 32);
  }
  int best = 1 << 20;
  int bestId = -1;
  int bestRotation = 0;
  for (int m = 0; m < u_dictionarySize; m++) {
    uvec4 r01 = texelFetch(u_dictionary, ivec2(m, 0), 0);
    uvec4 r23 = texelFetch(u_dictionary, ivec2(m, 1), 0);
    int d0 = popCount64(bits.x ^ r01.x, bits.y ^ r01.y);
    int d1 = popCount64(bits.x ^ r01.z, bits.y ^ r01.w);
    int d2 = popCount64(bits.x ^ r23.x, bits.y ^ r23.y);
    int d3 = popCount64(bits.x ^ r23.z, bits.y ^ r23.w);
    int d = min(min(d0, d1), min(d2, d3));
    if (d < best) {
      best = d;
      bestId = m;
      bestRotation = d0 == d ? 0 : (d1 == d ? 1 : (d2 == d ? 2 : 3));
      // No later code can be nearer than an exact match (and ties keep the lower id).
      if (d == 0) break;
    }
  }
  if (bestId < 0 || best > u_maxHamming) return;
  o_marker = ivec4(bestId, best, index, bestRotation);
}
