// @include 6-primitives/primitives.glsl
// Pass "quads.next": one thread per segment of the line list looks up the start map within
// ±u_window px of its end for segments that start there and turn by u_minAngle…u_maxAngle
// degrees, and keeps the two nearest (squared pixel offset, then the lower id) per turning
// sense: clockwise on screen (the sides of a dark quad on a bright ground) and counter-
// clockwise (a bright quad on a dark ground). Out: (cw0, cw1, ccw0, ccw1), -1 = none.
uniform isampler2D u_starts;  // per quadrant of the angle, the id starting at each pixel
uniform int u_window;
uniform float u_minSide;
uniform float u_minAngle;
uniform float u_maxAngle;
out ivec4 o_next;

const int NONE_KEY = 0x7fffffff;

void keep(inout int k0, inout int k1, int key) {
  if (key < k0) {
    k1 = k0;
    k0 = key;
  } else if (key < k1) {
    k1 = key;
  }
}

int idOf(int key) {
  return key == NONE_KEY ? -1 : key % 65536;
}

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  int i = t.y * u_outWidth + t.x;
  o_next = ivec4(-1);
  if (i >= listCount()) return;
  vec4 s = segmentShape(i);
  if (s.x < u_minSide) return;
  ivec2 end = pixelOf(segmentEnds(i).zw);
  ivec2 size = textureSize(u_starts, 0);
  int cw0 = NONE_KEY, cw1 = NONE_KEY, ccw0 = NONE_KEY, ccw1 = NONE_KEY;
  for (int dy = -u_window; dy <= u_window; dy++) {
    for (int dx = -u_window; dx <= u_window; dx++) {
      ivec2 p = end + ivec2(dx, dy);
      if (!inImage(p, size)) continue;
      ivec4 v = texelFetch(u_starts, p, 0);
      for (int c = 0; c < 4; c++) {
        int j = v[c];
        if (j < 0 || j == i) continue;
        float turn = wrap180(segmentShape(j).y - s.y);
        int key = (dx * dx + dy * dy) * 65536 + j;
        if (turn >= u_minAngle && turn <= u_maxAngle) keep(cw0, cw1, key);
        if (-turn >= u_minAngle && -turn <= u_maxAngle) keep(ccw0, ccw1, key);
      }
    }
  }
  o_next = ivec4(idOf(cw0), idOf(cw1), idOf(ccw0), idOf(ccw1));
}
