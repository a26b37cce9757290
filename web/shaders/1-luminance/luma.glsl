// Luma of the frame, as the NumPy reference computes it (stage 1; gradient.x and linelist
// compute it where they read the frame): Y = (77 R + 150 G + 29 B + 128) >> 8, BT.601
// weights in 8-bit fixed point (they sum to 256, so white stays 255), R, G, B the frame's 8-bit values. Computed in
// float from the fetched unorms (c = k/255): the weighted sum S = 77 R + 150 G + 29 B is an
// integer below 2^16 that float32 reaches within a few hundredths, and (S + 128) >> 8 =
// floor((S + 128.5) / 256) for any error under half a unit — so the result is the integer
// formula's, bit for bit, on any GPU (checked for all 2^24 colours in float32), in half the
// instructions of rounding each channel back to an integer first.
int lumaAt(sampler2D frame, ivec2 p) {
  float s = dot(texelFetch(frame, p, 0).rgb, vec3(77.0 * 255.0, 150.0 * 255.0, 29.0 * 255.0));
  return int(floor((s + 128.5) * (1.0 / 256.0)));
}

// LSD's 2×2 gradient (gx, gy) of the lumas a b / c d (top-left, top-right / bottom-left,
// bottom-right), integers: com1 = d - a, com2 = b - c, gx = com1 + com2, gy = com1 - com2.
// Pass nfa tests its direction, pass noise.tiles its |g|² (the frame's noise).
ivec2 lsdGradient(int a, int b, int c, int d) {
  int com1 = d - a, com2 = b - c;
  return ivec2(com1 + com2, com1 - com2);
}
