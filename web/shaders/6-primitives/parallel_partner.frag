// @include 6-primitives/primitives.glsl
// Pass "parallel.partner": one thread per segment casts RAYS rays along its normal on each
// side (from the points at (k + 0.5) / RAYS of its length), up to u_maxDistance px through the
// coverage map; a ray stops at the first segment whose direction is within u_angle of its own
// or of the opposite one, and at the image border. Per side, the segment most rays met (ties:
// the lower id) is the partner when its midpoint lies u_minDistance…u_maxDistance px from the
// line and they overlap by at least u_minOverlap of the shorter one.
// Out: (partner on the +normal side, partner on the -normal side, 0, 0), -1 = none.
uniform isampler2D u_cover;
uniform float u_minLength;
uniform float u_angle;
uniform float u_minDistance;
uniform int u_maxDistance;
uniform float u_minOverlap;
out ivec4 o_partner;

const int RAYS = 8;

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  int i = t.y * u_outWidth + t.x;
  o_partner = ivec4(-1, -1, 0, 0);
  if (i >= listCount()) return;
  vec4 e = segmentEnds(i);
  vec4 s = segmentShape(i);
  if (s.x < u_minLength) return;
  vec2 d = e.zw - e.xy;
  float norm = sqrt(d.x * d.x + d.y * d.y);
  vec2 u = d / max(norm, 1e-6);
  vec2 n = vec2(-u.y, u.x);
  ivec2 size = textureSize(u_cover, 0);
  for (int side = 0; side < 2; side++) {
    float sign_ = side == 0 ? 1.0 : -1.0;
    int hits[RAYS];
    for (int k = 0; k < RAYS; k++) {
      vec2 m = e.xy + d * ((float(k) + 0.5) / float(RAYS));
      hits[k] = -1;
      for (int r = 1; r <= u_maxDistance; r++) {
        ivec2 p = pixelOf(m + n * (sign_ * float(r)));
        if (!inImage(p, size)) break;
        int j = texelFetch(u_cover, p, 0).r;
        if (j < 0 || j == i) continue;
        bool opposite;
        if (parallelDeviation(s.y, segmentShape(j).y, opposite) <= u_angle) {
          hits[k] = j;
          break;
        }
      }
    }
    int pick = -1;
    int bestKey = -1;
    for (int k = 0; k < RAYS; k++) {
      if (hits[k] < 0) continue;
      int count = 0;
      for (int m = 0; m < RAYS; m++) count += hits[m] == hits[k] ? 1 : 0;
      int key = count * 131072 - hits[k];
      if (key > bestKey) {
        bestKey = key;
        pick = hits[k];
      }
    }
    if (pick < 0) continue;
    vec2 g = pairGeometry(i, pick);
    if (g.x < u_minDistance || g.x > float(u_maxDistance) || g.y < u_minOverlap) continue;
    if (side == 0) o_partner.x = pick; else o_partner.y = pick;
  }
}
