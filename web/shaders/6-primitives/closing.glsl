// @include 1-luminance/luma.glsl
// Shared by quads.close and quads.out: the side that closes an open chain of three, fitted to
// the edge the frame's luma shows (harness/primitives.py's fit_closing_side, in its operation
// order). The chain's two outer sides stop short of a blurred corner, so the line from one's
// end to the other's start lies off the true side by up to a pixel or so. Across it, at
// FIT_SAMPLES points, a profile of the luma every `step` px over ±`reach` px: the edge is
// the centroid of the profile's rising differences (dark to bright toward the side's left,
// where every segment has its bright side; the falling ones are a marker's quiet zone's and
// code's edges). A weighted straight-line fit of those offsets against the position along the
// side gives the line; the mean of the profiles' summed rises is the edge's strength. The first
// fit (±3 px every ½ px, about the line from the ends) gives the strength; quads.out fits a
// second time, ±2 px every ¼ px about the first fit's line, where the neighbouring edges
// weigh less.
uniform sampler2D u_frame;

const int FIT_SAMPLES = 16;

// Luma at a point, bilinear, clamped to the image (harness/reference sample_bilinear).
float closingLuma(vec2 s, ivec2 hi) {
  s = clamp(s, vec2(0.0), vec2(hi));
  ivec2 i0 = ivec2(floor(s));
  vec2 f = s - vec2(i0);
  ivec2 i1 = min(i0 + 1, hi);
  float a = float(lumaAt(u_frame, i0));
  float b = float(lumaAt(u_frame, ivec2(i1.x, i0.y)));
  float c = float(lumaAt(u_frame, ivec2(i0.x, i1.y)));
  float d = float(lumaAt(u_frame, i1));
  float top = a + (b - a) * f.x;
  float bottom = c + (d - c) * f.x;
  return top + (bottom - top) * f.y;
}

// The closing side from p to p + v moved onto the luma's edge (x1, y1, x2, y2); `strength`
// gets the edge's strength.
vec4 fitClosingSide(vec2 p, vec2 v, float reach, float step, out float strength) {
  float length_ = max(sqrt(v.x * v.x + v.y * v.y), 1e-6);
  vec2 n = vec2(v.y / length_, -(v.x / length_));
  ivec2 hi = textureSize(u_frame, 0) - 1;
  float sw = 0.0, st = 0.0, so = 0.0, stt = 0.0, sto = 0.0;
  for (int s = 0; s < FIT_SAMPLES; s++) {
    float f = (float(s) + 0.5) / float(FIT_SAMPLES);
    vec2 q = vec2(p.x + v.x * f, p.y + v.y * f);
    float prev = 0.0;
    float w = 0.0, wo = 0.0;
    int steps = int(round(2.0 * reach / step));
    for (int m = 0; m <= steps; m++) {
      float o = -reach + step * float(m);
      float value = closingLuma(vec2(q.x + n.x * o, q.y + n.y * o), hi);
      if (m > 0) {
        float rise = max(value - prev, 0.0);
        w = w + rise;
        wo = wo + rise * (o - step * 0.5);
      }
      prev = value;
    }
    float offset = wo / max(w, 1e-6);
    sw = sw + w;
    st = st + w * f;
    so = so + w * offset;
    stt = stt + w * (f * f);
    sto = sto + w * (f * offset);
  }
  strength = sw / float(FIT_SAMPLES);
  float det = sw * stt - st * st;
  float a = 0.0, b = 0.0;
  if (det > 1e-6 * sw * sw && sw > 0.0) {
    b = (sw * sto - st * so) / det;
    a = (so - b * st) / max(sw, 1e-6);
  }
  float e = a + b;
  return vec4(p.x + n.x * a, p.y + n.y * a, p.x + v.x + n.x * e, p.y + v.y + n.y * e);
}
