// @include views/view.glsl
// View "frame": the uploaded frame as the detector saw it (its RGBA8 texture).
uniform sampler2D u_frame;
out vec4 o_colour;

void main() {
  o_colour = vec4(texelFetch(u_frame, imagePixel(), 0).rgb, 1.0);
}
