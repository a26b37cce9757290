// @include histopyramid.glsl
// Pass "gather": stream compaction of the line atoms. Node i of the dense node list (row-major
// in a CW-wide texture) finds its atom by a HistoPyramid traversal. Every later pass of the
// segmented scan runs over these nodes only, so pixels without an atom cost nothing there.
// Out: (x, y, bin, 0) and (sub-pixel offset x, y, |g|, 0); x = -1 past the last node. The
// node list is drawn only as far as it is allocated: atoms beyond it are left out (see rank).
uniform sampler2D u_atoms;
layout(location = 0) out ivec4 o_node;
layout(location = 1) out vec4 o_geometry;

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  int index = o.y * int(NODE_WIDTH) + o.x;
  o_node = ivec4(-1, -1, -1, 0);
  o_geometry = vec4(0.0);
  if (index >= pyramidTotal()) return;
  int rest;
  ivec2 p = pyramidFind(index, rest);
  vec4 atom = texelFetch(u_atoms, p, 0);
  o_node = ivec4(p, int(atom.z), 0);
  o_geometry = vec4(atom.xy, atom.w, 0.0);
}
