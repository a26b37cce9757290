// Pass "luminance": RGBA8 frame -> integer luma, exactly as the NumPy reference computes it.
// Y = (77 R + 150 G + 29 B + 128) >> 8 (BT.601 weights in 8-bit fixed point; they sum to 256,
// so white stays 255). Integer arithmetic keeps the result bit-exact on every GPU.
uniform sampler2D u_frame;
out vec4 o_luma;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  uvec3 c = uvec3(round(texelFetch(u_frame, p, 0).rgb * 255.0));
  uint y = (77u * c.r + 150u * c.g + 29u * c.b + 128u) >> 8u;
  o_luma = vec4(float(y), 0.0, 0.0, 1.0);
}
