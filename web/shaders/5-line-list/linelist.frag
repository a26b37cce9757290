// @include common/nodes.glsl
// @include common/fit.glsl
// @include common/histopyramid/histopyramid.glsl
// @include 1-luminance/luma.glsl
// Pass "linelist": one fragment per output segment. It finds its start by a HistoPyramid
// traversal (of the starts' pyramid over the node list, see starts.frag), then fits the
// segment from the run's moments: the endpoints are the first and last atoms projected on the
// least-squares line, then refined to where the contrast across the line ends. Only this
// compact list is read back.
// Out, per segment: (x1, y1, x2, y2), (length, angle°, bin, score), (contrast, polarity, n, rms),
// and its start pixel for the merge's spatial lookup (see merge.glsl). The bin field carries, in
// its bits 6-10 and 11-15, the quarter pixels each end walks on to a tip (extendSteps): merge.out
// keeps its chains' outer ones, and nfa moves the ends by them once a segment is validated.
uniform int u_maxSegments;
uniform int u_outWidth;
uniform isampler2D u_nodes;
uniform sampler2D u_geometry;
uniform isampler2D u_flags;  // per node code: 1 = starts a segment (scan.last, startMask)
uniform isampler2D u_a;  // the scan's state per node code (codeTexel)
uniform isampler2D u_b;
uniform sampler2D u_bins;
uniform sampler2D u_frame;  // its luma, for the contrast across the line
layout(location = 0) out vec4 o_ends;
layout(location = 1) out vec4 o_shape;
layout(location = 2) out vec4 o_extra;
layout(location = 3) out vec4 o_start;  // (start pixel x, y, 1 when it lies near p1, 0)

const float END_EXTENSION = 1.5;
const float MERGE_SLACK2 = 64.0;  // (8 px)²: see MERGE_SLACK in merge.glsl
const int CONTRAST_SAMPLES = 16;
const float CONTRAST_REACH = 1.5;
const float END_SEARCH_STEP = 0.25;
const int END_SEARCH_STEPS = 17;  // 1 px inside the end atom .. 3 px beyond it
// The extension to a tip (extendEnd): the contrast FINE_REACH px either side of the line, up
// to EXTEND_STEPS quarter pixels past the refined end, while it keeps EXTEND_FRACTION of its
// mean over the segment.
const float FINE_REACH = 0.5;
const int EXTEND_STEPS = 24;
const float EXTEND_FRACTION = 0.5;

float luma(ivec2 p, ivec2 hi) {
  return float(lumaAt(u_frame, clamp(p, ivec2(0), hi)));
}

float bilinear(vec2 s, ivec2 hi) {
  s = clamp(s, vec2(0.0), vec2(hi));
  ivec2 i0 = ivec2(floor(s));
  vec2 f = s - vec2(i0);
  ivec2 i1 = min(i0 + 1, hi);
  float a = luma(i0, hi), b = luma(ivec2(i1.x, i0.y), hi);
  float c = luma(ivec2(i0.x, i1.y), hi), d = luma(i1, hi);
  float top = a + (b - a) * f.x;
  float bottom = c + (d - c) * f.x;
  return top + (bottom - top) * f.y;
}

float contrastAt(vec2 c, vec2 v, vec2 across, float t, ivec2 hi) {
  vec2 q = vec2(c.x + v.x * t, c.y + v.y * t);
  return bilinear(q + across, hi) - bilinear(q - across, hi);
}

// The lumas of the 3×3 pixels from b (clamped to the image), by rows: they hold the 2×2
// cells of every bilinear sample whose position, clamped, lies within 1 px of b's cell.
struct Lumas3 {
  vec3 r0, r1, r2;
};

Lumas3 lumas3(ivec2 b, ivec2 hi) {
  Lumas3 k;
  k.r0 = vec3(luma(b, hi), luma(b + ivec2(1, 0), hi), luma(b + ivec2(2, 0), hi));
  k.r1 = vec3(luma(b + ivec2(0, 1), hi), luma(b + ivec2(1, 1), hi), luma(b + ivec2(2, 1), hi));
  k.r2 = vec3(luma(b + ivec2(0, 2), hi), luma(b + ivec2(1, 2), hi), luma(b + ivec2(2, 2), hi));
  return k;
}

// bilinear(s, hi), its four lumas taken from k (floor of the clamped s is b or b + 1 in each
// axis): the same arithmetic, so the same value.
float bilinearFrom(Lumas3 k, ivec2 b, vec2 s, ivec2 hi) {
  s = clamp(s, vec2(0.0), vec2(hi));
  ivec2 i0 = ivec2(floor(s));
  vec2 f = s - vec2(i0);
  ivec2 o = i0 - b;
  vec3 upper = o.y == 0 ? k.r0 : k.r1;
  vec3 lower = o.y == 0 ? k.r1 : k.r2;
  float a = o.x == 0 ? upper.x : upper.y, b1 = o.x == 0 ? upper.y : upper.z;
  float c = o.x == 0 ? lower.x : lower.y, d = o.x == 0 ? lower.y : lower.z;
  float top = a + (b1 - a) * f.x;
  float bottom = c + (d - c) * f.x;
  return top + (bottom - top) * f.y;
}

// The cell base (floor of the clamped position) of the first of two samples whose positions
// differ by at most 0.75 px per axis: every sample between them has b or b + 1.
ivec2 blockBase(vec2 s0, vec2 s1, ivec2 hi) {
  return ivec2(floor(min(clamp(s0, vec2(0.0), vec2(hi)), clamp(s1, vec2(0.0), vec2(hi)))));
}

// Sub-pixel end along the line: from one pixel inside the end atom outwards in quarter pixels,
// the first place where the contrast across falls below half the segment's mean contrast (at a
// corner, or where an edge fades, that is the end by symmetry). Four steps at a time span at
// most 0.75 px, so their samples on each side share one 3×3 block of lumas: 18 fetches for
// four steps instead of 32, with the same values and the same first step found.
float refineEnd(vec2 c, vec2 v, vec2 across, float contrast, float atomT, float sign_,
                float fallback, ivec2 hi) {
  if (contrast <= 0.0) return fallback;
  for (int i = 0; i < END_SEARCH_STEPS; i += 4) {
    float t0 = atomT + sign_ * (float(i) * END_SEARCH_STEP - 1.0);
    float t3 = atomT + sign_ * (float(i + 3) * END_SEARCH_STEP - 1.0);
    vec2 q0 = vec2(c.x + v.x * t0, c.y + v.y * t0);
    vec2 q3 = vec2(c.x + v.x * t3, c.y + v.y * t3);
    ivec2 bp = blockBase(q0 + across, q3 + across, hi);
    ivec2 bm = blockBase(q0 - across, q3 - across, hi);
    Lumas3 kp = lumas3(bp, hi);
    Lumas3 km = lumas3(bm, hi);
    for (int j = i; j < min(i + 4, END_SEARCH_STEPS); j++) {
      float t = atomT + sign_ * (float(j) * END_SEARCH_STEP - 1.0);
      vec2 q = vec2(c.x + v.x * t, c.y + v.y * t);
      float across_ = bilinearFrom(kp, bp, q + across, hi) - bilinearFrom(km, bm, q - across, hi);
      if (across_ < contrast * 0.5) return t - sign_ * (END_SEARCH_STEP * 0.5);
    }
  }
  return fallback;
}

// How far the refined end walks on to a tip, in quarter pixels (0 .. EXTEND_STEPS): the steps
// outwards before the first where the contrast FINE_REACH px either side of the line falls
// below EXTEND_FRACTION of its mean over the segment (`fine`). At an acute tip the other side's edge comes within
// 1.5 px of this one's line d·sin(tip) px before the tip (8.6 px at 10°), and refineEnd's
// 1.5 px contrast falls there; 0.5 px either side keeps it to a third of that. Where the edge
// simply ends, or turns at a right or obtuse corner, both fall at the same place and the end
// stays (extend_steps in harness/reference/line_list.py).
int extendSteps(vec2 c, vec2 v, vec2 fineAcross, float limit, float end, float sign_, ivec2 hi) {
  // Four steps at a time share one 3×3 block of lumas a side, as in refineEnd: the same values.
  for (int i = 1; i <= EXTEND_STEPS; i += 4) {
    float t0 = end + sign_ * (float(i) * END_SEARCH_STEP);
    float t3 = end + sign_ * (float(i + 3) * END_SEARCH_STEP);
    vec2 q0 = vec2(c.x + v.x * t0, c.y + v.y * t0);
    vec2 q3 = vec2(c.x + v.x * t3, c.y + v.y * t3);
    ivec2 bp = blockBase(q0 + fineAcross, q3 + fineAcross, hi);
    ivec2 bm = blockBase(q0 - fineAcross, q3 - fineAcross, hi);
    Lumas3 kp = lumas3(bp, hi);
    Lumas3 km = lumas3(bm, hi);
    for (int j = i; j < min(i + 4, EXTEND_STEPS + 1); j++) {
      float t = end + sign_ * (float(j) * END_SEARCH_STEP);
      vec2 q = vec2(c.x + v.x * t, c.y + v.y * t);
      float fine = bilinearFrom(kp, bp, q + fineAcross, hi) -
                   bilinearFrom(km, bm, q - fineAcross, hi);
      if (fine < limit) return j - 1;
    }
  }
  return EXTEND_STEPS;
}

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  int index = o.y * u_outWidth + o.x;
  o_ends = o_shape = o_extra = o_start = vec4(0.0);
  if (index >= min(pyramidTotal(), u_maxSegments)) return;

  int rest;
  int node = mortonKey(pyramidFind(index, rest));
  ivec2 t = nodeTexel(node);
  int mask = startMask(u_flags, node);  // the node's start flags
  int slot = mask == 3 ? rest : (mask == 1 ? 0 : 1);
  ivec3 pn = texelFetch(u_nodes, t, 0).xyz;  // (pixel, bin)
  ivec2 p = pn.xy;
  ivec2 code = codeTexel(nodeCode(node, slot));
  ivec4 a = texelFetch(u_a, code, 0);
  ivec4 b = texelFetch(u_b, code, 0);
  int layer = slotLayer(pn.z, slot);
  vec3 cov = intBitsToFloat(b.yzw);
  vec2 v = fittedDirection(cov, texelFetch(u_bins, ivec2(layer, 1), 0).xy);

  ivec2 hi = textureSize(u_frame, 0) - 1;
  vec2 c = vec2(intBitsToFloat(a.w), intBitsToFloat(b.x));
  vec2 s = vec2(p) + texelFetch(u_geometry, t, 0).xy;
  ivec2 lt = codeNodeTexel(a.y);
  vec2 e = vec2(texelFetch(u_nodes, lt, 0).xy) + texelFetch(u_geometry, lt, 0).xy;
  float a1 = (s.x - c.x) * v.x + (s.y - c.y) * v.y;
  float a2 = (e.x - c.x) * v.x + (e.y - c.y) * v.y;
  float t1 = a1 - END_EXTENSION;
  float t2 = a2 + END_EXTENSION;
  float angle = mod(degrees(atan(v.y, v.x)) + 360.0, 360.0);
  if (v.y == 0.0 && v.x < 0.0) angle = 180.0;  // atan(±0, -1): GPUs differ on the zero's sign
  float n = float(a.z);
  float rms = sqrt(max(residual(cov), 0.0) / max(n, 1.0));

  // Mean contrast across the line; the bright side is on the left of the direction.
  vec2 across = vec2(v.y, -v.x) * CONTRAST_REACH;
  vec2 fineAcross = vec2(v.y, -v.x) * FINE_REACH;
  float sum = 0.0;
  float fineSum = 0.0;
  for (int i = 0; i < CONTRAST_SAMPLES; i++) {
    float k = (float(i) + 0.5) / float(CONTRAST_SAMPLES);
    sum += contrastAt(c, v, across, t1 + (t2 - t1) * k, hi);
    fineSum += contrastAt(c, v, fineAcross, t1 + (t2 - t1) * k, hi);
  }
  float contrast = sum / float(CONTRAST_SAMPLES);
  float fine = fineSum / float(CONTRAST_SAMPLES);
  t1 = refineEnd(c, v, across, contrast, a1, -1.0, t1, hi);
  t2 = refineEnd(c, v, across, contrast, a2, 1.0, t2, hi);
  vec2 gap = vec2(c.x + v.x * t1, c.y + v.y * t1) - vec2(p);
  int k1 = 0, k2 = 0;
  if (contrast > 0.0 && fine > 0.0) {
    float limit = fine * EXTEND_FRACTION;
    k1 = extendSteps(c, v, fineAcross, limit, t1, -1.0, hi);
    k2 = extendSteps(c, v, fineAcross, limit, t2, 1.0, hi);
  }
  float score = (t2 - t1) * max(contrast, 0.0) / 255.0;
  vec2 p1 = vec2(c.x + v.x * t1, c.y + v.y * t1);
  vec2 p2 = vec2(c.x + v.x * t2, c.y + v.y * t2);
  float length_ = t2 - t1;

  o_ends = vec4(p1, p2);
  o_shape = vec4(length_, angle, float(layer | (k1 << 6) | (k2 << 11)), score);
  o_extra = vec4(contrast, angle < 180.0 ? 1.0 : -1.0, n, rms);
  o_start = vec4(vec2(p), gap.x * gap.x + gap.y * gap.y <= MERGE_SLACK2 ? 1.0 : 0.0, 0.0);
}
