// @include common/histopyramid/histopyramid.glsl
// Vertex shader of pass "merge.mark", drawn as gl.POINTS with no vertex buffer, one point per
// entry of the line list (gl_VertexID): a segment with a successor marks it, a 1-px point at
// the successor's texel of the list. merge.winner then searches its cone for predecessors only
// where a mark says that one exists. Every mark writes the same value, so the order of the
// points does not matter. Segments without a successor go outside the clip volume.
uniform isampler2D u_links;
uniform int u_maxSegments;
uniform ivec2 u_size;  // the list's texture: 2^OUT_SHIFT × rows

void main() {
  int i = gl_VertexID;
  gl_PointSize = 1.0;
  gl_Position = vec4(2.0, 2.0, 0.0, 1.0);
  if (i >= min(pyramidTotal(), u_maxSegments)) return;
  int next = texelFetch(u_links, ivec2(i & ((1 << OUT_SHIFT) - 1), i >> OUT_SHIFT), 0).x;
  if (next < 0) return;
  vec2 texel = vec2(float(next & ((1 << OUT_SHIFT) - 1)), float(next >> OUT_SHIFT)) + 0.5;
  gl_Position = vec4(texel / vec2(u_size) * 2.0 - 1.0, 0.0, 1.0);
}
