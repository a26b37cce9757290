// Luma of the frame, as the NumPy reference computes it (prepended by the loader: see
// "@include" in gl.js): Y = (77 R + 150 G + 29 B + 128) >> 8, BT.601 weights in 8-bit fixed
// point (they sum to 256, so white stays 255). Integer arithmetic: bit-exact on every GPU.
int lumaAt(sampler2D frame, ivec2 p) {
  uvec3 c = uvec3(round(texelFetch(frame, p, 0).rgb * 255.0));
  return int((77u * c.r + 150u * c.g + 29u * c.b + 128u) >> 8u);
}
