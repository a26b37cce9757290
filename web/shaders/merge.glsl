// Shared by the merge passes (prepended after histopyramid.glsl): the line list as one segment
// per texel of the u_ends plane (x1, y1, x2, y2), row-major, u_outWidth wide; its length is the
// HistoPyramid's total, capped at u_maxSegments.
uniform sampler2D u_ends;
uniform int u_maxSegments;
uniform int u_outWidth;
uniform float u_bridge;

const float MERGE_COS = 0.99863;   // cos 3°
const float MERGE_ACROSS = 1.5;    // px

int listCount() {
  return min(pyramidTotal(), u_maxSegments);
}

ivec2 listTexel(int i) {
  return ivec2(i % u_outWidth, i / u_outWidth);
}

vec2 unitOf(vec4 e) {
  vec2 d = e.zw - e.xy;
  float norm = sqrt(d.x * d.x + d.y * d.y);
  return d / max(norm, 1e-6);
}

uniform sampler2D u_shape;  // (length, angle, bin, score) per segment

// How segment b lies along segment a's line (a has length la): `along` is how far b starts
// after a ends. follows(): b continues a — same direction (3°), b starts on a's line no earlier
// than a's start and at most u_bridge px after its end, a's end lies on b's line, and b ends
// beyond a's end; -1e30 otherwise. inside(): b lies within a (a double report of part of a).
struct Relation {
  float along;
  bool follows;
  bool inside;
};

Relation relate(vec4 a, vec2 va, float la, vec4 b, vec2 vb) {
  vec2 g = b.xy - a.zw;
  vec2 h = b.zw - a.zw;
  float along = g.x * va.x + g.y * va.y;
  float beyond = h.x * va.x + h.y * va.y;
  float acrossA = abs(va.x * g.y - va.y * g.x);
  float acrossB = abs(vb.x * g.y - vb.y * g.x);
  float acrossE = abs(va.x * h.y - va.y * h.x);
  float cosine = va.x * vb.x + va.y * vb.y;
  bool same = cosine >= MERGE_COS && acrossA <= MERGE_ACROSS;
  Relation r;
  r.along = along;
  r.follows = same && acrossB <= MERGE_ACROSS && along >= -la && along <= u_bridge &&
              beyond > MERGE_ACROSS;
  r.inside = same && acrossE <= MERGE_ACROSS && along >= -la - MERGE_ACROSS &&
             beyond <= MERGE_ACROSS;
  return r;
}

float lengthOf(int i) {
  return texelFetch(u_shape, listTexel(i), 0).x;
}
