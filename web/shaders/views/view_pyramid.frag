// @include views/view.glsl
// @include common/packed.glsl
// @include common/histopyramid/histopyramid.glsl
// View "pyramid": one level of the HistoPyramid (stage 5). Level l ≥ 1 is mip l-1 of the
// count texture (pyramidTexel: the top mips lie in an atlas), whose texels hold their four
// children's counts; level 0 (each pixel's count) is a component of mip 0; each cell of level
// l covers 2^l × 2^l pixels. It counts the atoms (the segment starts have their own pyramid,
// over the node list). Counts on a log scale, 0 shows the dimmed luma.
uniform sampler2D u_frame;
uniform int u_level;
out vec4 o_colour;

void main() {
  ivec2 p = imagePixel();
  ivec2 c = p >> u_level;
  int count;
  if (u_level == 0) {
    // The pixel and its three siblings.
    count = laneOf(texelFetch(u_pyramid, p >> 1, 0), (p.x & 1) + 2 * (p.y & 1));
  } else {
    ivec4 v = pyramidTexel(c, u_level - 1);  // the counts of its four children
    count = v.x + v.y + v.z + v.w;
  }
  vec3 colour = vec3(0.2 * frameLuma(u_frame, p));
  if (count > 0) {
    float full = log2(1.0 + 2.0 * exp2(2.0 * float(u_level)));
    colour = ramp(0.25 + 0.75 * log2(1.0 + float(count)) / full);
  }
  // Cell borders, so the level's grid is visible from level 3 up.
  ivec2 inCell = p - (c << u_level);
  if (u_level >= 3 && (inCell.x == 0 || inCell.y == 0)) colour = mix(colour, vec3(0.5), 0.35);
  o_colour = vec4(colour, 1.0);
}
