// @include view.glsl
// View "atoms": the line atoms (stage 2), coloured by angle bin like the segments, brighter for
// a stronger edge, over the dimmed luma. The atoms texture holds (dx, dy, bin or -1, |g|).
uniform sampler2D u_frame;
uniform sampler2D u_atoms;
uniform int u_bins;
out vec4 o_colour;

void main() {
  ivec2 p = imagePixel();
  vec4 atom = texelFetch(u_atoms, p, 0);
  vec3 colour = vec3(0.2 * frameLuma(u_frame, p));
  if (atom.z >= 0.0) {
    float strength = clamp(atom.w / 400.0, 0.35, 1.0);  // |g| in Sobel units ×16
    colour = hueColour((atom.z + 0.5) / float(u_bins)) * strength;
  }
  o_colour = vec4(colour, 1.0);
}
