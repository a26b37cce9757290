// @include nodes.glsl
// Pass "starts": the base level of the line list's HistoPyramid, per pixel: the start flags
// "starts.flags" computed for the pixel's node (the pyramid orders the line list by pixel).
// Out: bit 0 = slot 0 starts a segment, bit 1 = slot 1.
uniform isampler2D u_index;
uniform isampler2D u_flags;
out ivec4 o_mask;

void main() {
  ivec4 m = texelFetch(u_index, ivec2(gl_FragCoord.xy), 0);
  o_mask = ivec4(0);
  if (m.x < 0) return;  // no atom: one fetch and out
  o_mask = ivec4(texelFetch(u_flags, nodeTexel(m.x), 0).r, 0, 0, 0);
}
