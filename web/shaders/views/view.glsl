// Shared by the debug views. The views draw
// into the canvas, whose row 0 is the bottom; the detector's textures have the image's top row
// first, so every view flips y. u_size is the frame size in pixels.
uniform ivec2 u_size;

ivec2 imagePixel() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  return ivec2(p.x, u_size.y - 1 - p.y);
}

// Node i of the detector's dense node list lives at texel (i % NODE_WIDTH, i / NODE_WIDTH).
ivec2 nodeTexel(int index) {
  return ivec2(index % int(NODE_WIDTH), index / int(NODE_WIDTH));
}

// Luma as the detector computes it (BT.601 in 8-bit fixed point), 0..1.
float frameLuma(sampler2D frame, ivec2 p) {
  uvec3 c = uvec3(round(texelFetch(frame, p, 0).rgb * 255.0));
  return float((77u * c.r + 150u * c.g + 29u * c.b + 128u) >> 8u) / 255.0;
}

// A hue (0..1 around the circle) at full saturation: the colour of an angle in every view.
vec3 hueColour(float h) {
  vec3 k = clamp(abs(mod(h * 6.0 + vec3(0.0, 4.0, 2.0), 6.0) - 3.0) - 1.0, 0.0, 1.0);
  return k;
}

// A dark-to-bright ramp (blue → magenta → yellow) for counts and lengths, t in 0..1.
vec3 ramp(float t) {
  t = clamp(t, 0.0, 1.0);
  return mix(mix(vec3(0.1, 0.1, 0.5), vec3(0.85, 0.2, 0.55), smoothstep(0.0, 0.5, t)),
             vec3(1.0, 0.95, 0.3), smoothstep(0.5, 1.0, t));
}
