// @include primitives.glsl
// Vertex shader of the two lookup maps of the primitive stage, drawn as gl.POINTS with no
// vertex buffer: the vertex id says which segment (and which point along it) it is. Points
// that are not drawn go outside the clip volume. Overlapping points are written in primitive
// order, so where several land on one pixel the highest segment id wins: deterministic.
//   u_mode 0, start map: one point per segment at its start, drawn once per quadrant of the
//     angle (u_quadrant; the channel is picked with colorMask), for segments ≥ u_minLength.
//   u_mode 1, coverage map: u_steps points per segment, one per step of its major axis.
uniform int u_mode;
uniform int u_quadrant;
uniform int u_steps;
uniform float u_minLength;
uniform ivec2 u_size;
flat out int v_id;

void main() {
  int v = gl_VertexID;
  int i = u_mode == 0 ? v : v / u_steps;
  int t = u_mode == 0 ? 0 : v - i * u_steps;
  gl_PointSize = 1.0;
  gl_Position = vec4(2.0, 2.0, 0.0, 1.0);
  v_id = i;
  if (i >= listCount()) return;
  vec4 e = segmentEnds(i);
  vec4 s = segmentShape(i);
  if (s.x < u_minLength) return;
  vec2 p = e.xy;
  if (u_mode == 0) {
    if (clamp(int(floor(s.y / 90.0)), 0, 3) != u_quadrant) return;
  } else {
    vec2 d = e.zw - e.xy;
    int steps = int(ceil(max(abs(d.x), abs(d.y))));
    if (t > steps) return;
    float f = float(t) / float(max(steps, 1));
    p = e.xy + d * f;
  }
  ivec2 c = pixelOf(p);
  if (!inImage(c, u_size)) return;
  gl_Position = vec4((vec2(c) + 0.5) / vec2(u_size) * 2.0 - 1.0, 0.0, 1.0);
}
