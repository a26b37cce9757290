// @include 6-primitives/primitives.glsl
// Pass "parallel.mutual": a pair is two segments that are each other's partner; the lower
// index reports it. Out: the HistoPyramid base, bit 0 for the pair on the +normal side, bit 1
// for the -normal side.
uniform isampler2D u_partners;
out ivec4 o_mask;

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  int i = t.y * u_outWidth + t.x;
  o_mask = ivec4(0);
  if (i >= listCount()) return;
  ivec4 p = texelFetch(u_partners, t, 0);
  int mask = 0;
  for (int side = 0; side < 2; side++) {
    int j = side == 0 ? p.x : p.y;
    if (j <= i) continue;
    ivec4 q = texelFetch(u_partners, listTexel(j), 0);
    if (q.x == i || q.y == i) mask |= 1 << side;
  }
  o_mask = ivec4(mask, 0, 0, 0);
}
