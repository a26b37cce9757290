// @include nodes.glsl
// Pass "scan.step" / "scan.leap": one pass of the segmented scan by pointer jumping, one
// fragment per node and slot (codeTexel in nodes.glsl: no branch chooses a slot's texture).
// Each node absorbs the run its pointer reaches (Chan's parallel formula for mean and centred
// moments) and jumps to that run's pointer, JUMPS times (2 in "scan.step", 8 in "scan.leap"):
// every run is read from the previous pass's state, so a node's run grows (JUMPS + 1)-fold per
// pass. A node whose run has ended skips the rest (a branch: cheap where a 2×2 group's runs
// have all ended, as in most groups of the later passes; see jumpSchedule in linemaps.js).
// After the schedule's passes every node holds the count, centroid, second moments and last
// node of the run from it to the end of its segment: the line segment map
// (… 0 5 4 3 2 1 0 …, with a least-squares line attached).
uniform isampler2D u_a;
uniform isampler2D u_b;
layout(location = 0) out ivec4 o_a;
layout(location = 1) out ivec4 o_b;

void absorb(inout ivec4 a, inout ivec4 b) {
  ivec2 q = codeTexel(a.x);
  ivec4 aq = texelFetch(u_a, q, 0);
  ivec4 bq = texelFetch(u_b, q, 0);
  int n = a.z + aq.z;
  float npf = float(a.z), nqf = float(aq.z), nf = float(max(n, 1));
  vec2 mp = vec2(intBitsToFloat(a.w), intBitsToFloat(b.x));
  vec2 mq = vec2(intBitsToFloat(aq.w), intBitsToFloat(bq.x));
  vec3 cp = intBitsToFloat(b.yzw);
  vec3 cq = intBitsToFloat(bq.yzw);
  float dmx = mq.x - mp.x;
  float dmy = mq.y - mp.y;
  float frac = nqf / nf;
  float g = (npf * nqf) / nf;
  vec2 mean = vec2(mp.x + dmx * frac, mp.y + dmy * frac);
  vec3 cov = vec3((cp.x + cq.x) + (dmx * dmx) * g,
                  (cp.y + cq.y) + (dmx * dmy) * g,
                  (cp.z + cq.z) + (dmy * dmy) * g);
  a = ivec4(aq.x, aq.y, n, floatBitsToInt(mean.x));
  b = ivec4(floatBitsToInt(mean.y), floatBitsToInt(cov));
}

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  ivec4 a = texelFetch(u_a, t, 0);
  ivec4 b = texelFetch(u_b, t, 0);
  for (int i = 0; i < JUMPS; i++) {
    if (a.x < 0) break;
    absorb(a, b);
  }
  o_a = a;
  o_b = b;
}
