// @include fit.glsl
// Pass "linelist": one fragment per output segment. It finds its start by traversing the
// HistoPyramid from the top (one walk per output element: no atomics, no ordering races),
// then fits the segment from the run's moments: endpoints are the first and last atoms
// projected on the least-squares line. Only this compact list is read back.
// Out, per segment: (x1, y1, x2, y2), (length, angle°, bin, score), (contrast, polarity, n, rms)
uniform isampler2D u_pyramid;  // all levels; level u_levels is 1×1
uniform int u_levels;
uniform int u_maxSegments;
uniform int u_outWidth;
uniform sampler2D u_atoms;
uniform isampler2D u_winners;
uniform isampler2D u_a0;
uniform isampler2D u_b0;
uniform isampler2D u_a1;
uniform isampler2D u_b1;
uniform sampler2D u_bins;
uniform isampler2D u_level;    // .g: luma, for the contrast across the line
layout(location = 0) out vec4 o_ends;
layout(location = 1) out vec4 o_shape;
layout(location = 2) out vec4 o_extra;

const float END_EXTENSION = 1.5;
const int CONTRAST_SAMPLES = 16;
const float CONTRAST_REACH = 1.5;

int cell(ivec2 c, int level) {
  ivec2 size = textureSize(u_pyramid, level);
  if (c.x >= size.x || c.y >= size.y) return 0;
  int v = texelFetch(u_pyramid, c, level).r;
  return level == 0 ? (v & 1) + (v >> 1) : v;
}

float luma(ivec2 p, ivec2 hi) {
  return float(texelFetch(u_level, clamp(p, ivec2(0), hi), 0).g);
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

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  int index = o.y * u_outWidth + o.x;
  o_ends = o_shape = o_extra = vec4(0.0);
  int total = texelFetch(u_pyramid, ivec2(0), u_levels).r;
  if (index >= min(total, u_maxSegments)) return;

  // HistoPyramid traversal: descend into the child whose running count passes `index`.
  ivec2 node = ivec2(0);
  int r = index;
  for (int level = u_levels - 1; level >= 0; level--) {
    node *= 2;
    for (int c = 0; c < 4; c++) {
      ivec2 child = node + ivec2(c & 1, c >> 1);
      int v = cell(child, level);
      if (r < v) {
        node = child;
        break;
      }
      r -= v;
    }
  }
  int mask = texelFetch(u_pyramid, node, 0).r;
  int slot = mask == 3 ? r : (mask == 1 ? 0 : 1);

  ivec2 size = textureSize(u_atoms, 0);
  ivec2 hi = size - 1;
  ivec4 a = slot == 0 ? texelFetch(u_a0, node, 0) : texelFetch(u_a1, node, 0);
  ivec4 b = slot == 0 ? texelFetch(u_b0, node, 0) : texelFetch(u_b1, node, 0);
  int bin = texelFetch(u_winners, node, 0).z;
  int layer = (bin - slot + ANGLE_BINS) % ANGLE_BINS;
  vec3 cov = intBitsToFloat(b.yzw);
  vec2 v = fittedDirection(cov, texelFetch(u_bins, ivec2(layer, 1), 0).xy);

  vec2 pf = vec2(node);
  vec2 c = pf + vec2(intBitsToFloat(a.w), intBitsToFloat(b.x));
  vec2 s = pf + texelFetch(u_atoms, node, 0).xy;
  int last = a.y >> 1;
  ivec2 ei = ivec2(last % size.x, last / size.x);
  vec2 e = vec2(ei) + texelFetch(u_atoms, ei, 0).xy;
  float t1 = (s.x - c.x) * v.x + (s.y - c.y) * v.y - END_EXTENSION;
  float t2 = (e.x - c.x) * v.x + (e.y - c.y) * v.y + END_EXTENSION;
  vec2 p1 = vec2(c.x + v.x * t1, c.y + v.y * t1);
  vec2 p2 = vec2(c.x + v.x * t2, c.y + v.y * t2);
  float length_ = t2 - t1;
  float angle = mod(degrees(atan(v.y, v.x)) + 360.0, 360.0);
  float n = float(a.z);
  float rms = sqrt(max(residual(cov), 0.0) / max(n, 1.0));

  // Mean contrast across the line; the bright side is on the left of the direction.
  vec2 across = vec2(v.y, -v.x) * CONTRAST_REACH;
  float sum = 0.0;
  for (int i = 0; i < CONTRAST_SAMPLES; i++) {
    float k = (float(i) + 0.5) / float(CONTRAST_SAMPLES);
    vec2 q = vec2(p1.x + (p2.x - p1.x) * k, p1.y + (p2.y - p1.y) * k);
    sum += bilinear(q + across, hi) - bilinear(q - across, hi);
  }
  float contrast = sum / float(CONTRAST_SAMPLES);
  float score = length_ * max(contrast, 0.0) / 255.0;

  o_ends = vec4(p1, p2);
  o_shape = vec4(length_, angle, float(layer), score);
  o_extra = vec4(contrast, angle < 180.0 ? 1.0 : -1.0, n, rms);
}
