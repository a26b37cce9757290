// @include views/view.glsl
// @include common/packed.glsl
// View "lineSegmentMap": one layer of the line segment map (stage 4). Every atom of the layer
// (bins k and k+1) shows the length of the run from it to its segment's end — the segmented
// scan's "… 0 5 4 3 2 1 0 …" — bright at a segment's start, dark at its end. The map lives on
// the dense node list: u_index maps a pixel to (node, bin); the scan state of node i, slot s
// is u_a's texel (i % NODE_WIDTH, 2·(i / NODE_WIDTH) + s) = (next code, last code, atom
// count, ·); slot 0 is the layer of the atom's own bin, slot 1 the layer below.
uniform sampler2D u_frame;
uniform isampler2D u_index;
uniform isampler2D u_a;
uniform int u_bins;
uniform int u_layer;
uniform float u_scale;  // run length shown at full brightness
out vec4 o_colour;

void main() {
  ivec2 p = imagePixel();
  vec3 colour = vec3(0.2 * frameLuma(u_frame, p));
  ivec2 m = indexAt(u_index, p);
  if (m.x >= 0) {
    int slot = m.y == u_layer ? 0 : (m.y == (u_layer + 1) % u_bins ? 1 : -1);
    if (slot < 0) {
      colour = vec3(0.32);  // an atom of another layer
    } else {
      ivec2 t = nodeTexel(m.x);
      ivec4 a = texelFetch(u_a, ivec2(t.x, t.y * 2 + slot), 0);
      colour = ramp(float(a.z) / u_scale);
    }
  }
  o_colour = vec4(colour, 1.0);
}
