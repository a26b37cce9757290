// @include common/histopyramid/histopyramid.glsl
// @include 6-primitives/primitives.glsl
// @include 6-primitives/closing.glsl
// Pass "quads.out": the compact quadrilateral list, one fragment per quad, found by a
// HistoPyramid traversal of quads.close's mask. Corners are the intersections of consecutive
// fitted lines (side m ∩ side m+1), clockwise on screen from the top-left-most (smallest
// x + y; the first on ties). Out: (x0, y0, x1, y1), (x2, y2, x3, y3), the four side indices
// in chain order from the lowest (an open chain of three: from its first, the fourth -1, its
// fourth side the line from the third's end to the first's start, fitted: closing.glsl), (summed score, sense, 0, 0).
uniform isampler2D u_base;  // the list's HistoPyramid base: one or two bits per pixel
uniform isampler2D u_cw;
uniform isampler2D u_ccw;
uniform int u_maxQuads;
#ifdef CROSS_LIST
uniform int u_rows;
#endif
layout(location = 0) out vec4 o_c01;
layout(location = 1) out vec4 o_c23;
layout(location = 2) out ivec4 o_ids;
layout(location = 3) out vec4 o_info;

vec2 intersectLines(vec4 a, vec4 b) {
  vec2 da = a.zw - a.xy;
  vec2 db = b.zw - b.xy;
  float cross_ = da.x * db.y - da.y * db.x;
  vec2 w = b.xy - a.xy;
  float t = (w.x * db.y - w.y * db.x) / cross_;
  return a.xy + da * t;
}

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  int q = o.y * u_outWidth + o.x;
  o_c01 = o_c23 = o_info = vec4(0.0);
  o_ids = ivec4(-1);
  if (q >= min(pyramidTotal(), u_maxQuads)) return;
  int rest;
  ivec2 p = pyramidFind(q, rest);
  int m = texelFetch(u_base, p, 0).r;
  int sense = m == 3 ? rest : (m == 1 ? 0 : 1);
#ifdef CROSS_LIST
  // quads.chain's list: one chain (i, j, k, l) per texel, block y / u_rows = sense · 8 + slot
  ivec4 full = texelFetch(u_cw, p, 0);
  int slot = (p.y / u_rows) % 8;
  ivec4 ch = full.yzwx;
  int i = full.x;
#else
  int i = p.y * u_outWidth + p.x;
  ivec4 ch = sense == 0 ? texelFetch(u_cw, p, 0) : texelFetch(u_ccw, p, 0);
#endif
  int ids[4] = int[4](i, ch.x, ch.y, ch.z);
  vec4 lines[4];
  for (int k = 0; k < 3; k++) lines[k] = segmentEnds(ids[k]);
  if (ch.z < 0) {  // an open chain: its closing side, fitted to the luma's edge
    float strength;
    vec4 side = vec4(lines[2].zw, lines[0].xy);
    side = fitClosingSide(side.xy, side.zw - side.xy, 3.0, 0.5, strength);  // FIT_PASSES
    side = fitClosingSide(side.xy, side.zw - side.xy, 2.0, 0.25, strength);
    lines[3] = side;
  } else {
    lines[3] = segmentEnds(ch.z);
  }
  vec2 c[4];
  for (int k = 0; k < 4; k++) {
    c[k] = intersectLines(lines[k], lines[(k + 1) % 4]);
  }
  if (sense == 1) {  // a counter-clockwise chain: walk it backwards
    vec2 tmp = c[1];
    c[1] = c[3];
    c[3] = tmp;
  }
  int first = 0;
  float least = c[0].x + c[0].y;
  for (int k = 1; k < 4; k++) {
    if (c[k].x + c[k].y < least) {
      least = c[k].x + c[k].y;
      first = k;
    }
  }
  o_c01 = vec4(c[first], c[(first + 1) % 4]);
  o_c23 = vec4(c[(first + 2) % 4], c[(first + 3) % 4]);
  o_ids = ivec4(ids[0], ids[1], ids[2], ids[3]);
  float total = (segmentShape(ids[0]).w + segmentShape(ids[1]).w) + segmentShape(ids[2]).w;
  if (ch.z >= 0) total += segmentShape(ids[3]).w;
#ifdef CROSS_LIST
  o_info = vec4(total, float(sense), float(slot), 1.0);
#else
  o_info = vec4(total, float(sense), 0.0, 0.0);
#endif
}
