// @include 1-luminance/luma.glsl
// Pass "luminance": RGBA8 frame -> integer luma, exactly as the NumPy reference computes it
// (luma.glsl). The gradient and the line list compute the same luma where they need it.
uniform sampler2D u_frame;
out vec4 o_luma;

void main() {
  o_luma = vec4(float(lumaAt(u_frame, ivec2(gl_FragCoord.xy))), 0.0, 0.0, 1.0);
}
