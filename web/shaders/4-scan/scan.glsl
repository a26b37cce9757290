// One pass of the segmented scan by pointer jumping (passes "scan.step", "scan.leap" and
// "scan.last"): the state of the previous pass, one texel per node and slot (codeTexel in
// nodes.glsl). The loop itself, and the state's textures u_a and u_b, are pointer_jump.glsl's,
// included at the end: it needs the JUMP_B types, jumpTexel and absorb defined here.
// @include common/nodes.glsl
//   A = (next node code, last node code, atom count n, bits(mean x))
//   B = bits(mean y, cov xx, cov xy, cov yy)
#define JUMP_B ivec4
#define JUMP_B_SAMPLER isampler2D

// Where the state of node code `pointer` lies.
ivec2 jumpTexel(int pointer) {
  return codeTexel(pointer);
}

// Absorbs the run (aq, bq) that (a, b)'s pointer reaches (Chan's parallel formula for the mean
// and the centred moments) and jumps to that run's pointer.
void absorb(inout ivec4 a, inout ivec4 b, ivec4 aq, ivec4 bq) {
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

// @include common/pointer_jump.glsl
