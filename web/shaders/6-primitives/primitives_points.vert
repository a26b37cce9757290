// @include 6-primitives/primitives.glsl
// Vertex shader of the two lookup maps of the primitive stage, drawn as gl.POINTS with no
// vertex buffer: the vertex id says which segment (and which block of points along it) it is.
// Points that are not drawn go outside the clip volume. Overlapping points are written in
// primitive order, so where several segments cover one pixel the highest id wins:
// deterministic.
//   u_mode 0, start map: one 1-px point per segment at its start, drawn once per quadrant of
//     the angle (u_quadrant; the channel is picked with colorMask), for segments ≥ u_minLength.
//   u_mode 1, coverage map: the segment's points p(t) = p1 + (p2 - p1) · t / steps, t = 0 …
//     steps = ⌈max(|dx|, |dy|)⌉ (one per step of the major axis), COVER_BLOCK of them per
//     vertex: a point sprite over their bounding box, whose fragments keep exactly the pixels
//     of those points (primitives_id.frag). u_steps blocks per segment.
uniform int u_mode;
uniform int u_quadrant;
uniform int u_steps;
uniform float u_minLength;
uniform ivec2 u_size;
flat out int v_id;
flat out vec4 v_line;   // p1, p2 - p1
flat out ivec2 v_range; // first t of the block, steps

#ifndef COVER_BLOCK
#define COVER_BLOCK 8  // points per sprite; the loader sets it from ALIASED_POINT_SIZE_RANGE
#endif

void main() {
  int v = gl_VertexID;
  int i = u_mode == 0 ? v : v / u_steps;
  int block = u_mode == 0 ? 0 : v - i * u_steps;
  gl_PointSize = 1.0;
  gl_Position = vec4(2.0, 2.0, 0.0, 1.0);
  v_id = i;
  v_line = vec4(0.0);
  v_range = ivec2(-1);
  if (i >= listCount()) return;
  vec4 e = segmentEnds(i);
  vec4 s = segmentShape(i);
  if (s.x < u_minLength) return;
  if (u_mode == 0) {
    if (clamp(int(floor(s.y / 90.0)), 0, 3) != u_quadrant) return;
    ivec2 c = pixelOf(e.xy);
    if (!inImage(c, u_size)) return;
    gl_Position = vec4((vec2(c) + 0.5) / vec2(u_size) * 2.0 - 1.0, 0.0, 1.0);
    return;
  }
  vec2 d = e.zw - e.xy;
  int steps = int(ceil(max(abs(d.x), abs(d.y))));
  int t0 = block * COVER_BLOCK;
  if (t0 > steps) return;
  int t1 = min(t0 + COVER_BLOCK - 1, steps);
  ivec2 a = pixelOf(e.xy + d * (float(t0) / float(max(steps, 1))));
  ivec2 b = pixelOf(e.xy + d * (float(t1) / float(max(steps, 1))));
  int margin = COVER_BLOCK > 1 ? 1 : 0;  // a pixel of margin for rounding
  ivec2 lo = min(a, b) - margin;
  ivec2 hi = max(a, b) + margin;
  ivec2 extent = hi - lo + 1;
  gl_PointSize = float(max(extent.x, extent.y));
  vec2 centre = (vec2(lo) + vec2(hi + 1)) * 0.5;
  gl_Position = vec4(centre / vec2(u_size) * 2.0 - 1.0, 0.0, 1.0);
  v_line = vec4(e.xy, d);
  v_range = ivec2(t0, steps);
}
