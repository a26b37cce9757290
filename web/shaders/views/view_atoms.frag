// @include views/view.glsl
// @include common/packed.glsl
// View "atoms": the line atoms (stage 2), coloured by angle bin like the segments, brighter for
// a stronger edge, over the dimmed luma. u_index maps a pixel to (node, bin), -1 where there is
// no atom; the node's geometry holds (dx, dy, |g|).
uniform sampler2D u_frame;
uniform isampler2D u_index;
uniform sampler2D u_geometry;
uniform int u_bins;
out vec4 o_colour;

void main() {
  ivec2 p = imagePixel();
  ivec2 m = indexAt(u_index, p);
  vec3 colour = vec3(0.2 * frameLuma(u_frame, p));
  if (m.x >= 0) {
    float magnitude = texelFetch(u_geometry, nodeTexel(m.x), 0).z;
    float strength = clamp(magnitude / 400.0, 0.35, 1.0);  // |g| in Sobel units ×16
    colour = hueColour((float(m.y) + 0.5) / float(u_bins)) * strength;
  }
  o_colour = vec4(colour, 1.0);
}
