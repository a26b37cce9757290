// @include views/view.glsl
// View "luminance": the luma the gradient pass computes from the frame texture (stage 1).
uniform sampler2D u_frame;
out vec4 o_colour;

void main() {
  o_colour = vec4(vec3(frameLuma(u_frame, imagePixel())), 1.0);
}
