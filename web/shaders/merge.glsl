// Shared by the merge passes (prepended after histopyramid.glsl): the line list as one segment
// per texel of the u_ends plane (x1, y1, x2, y2), row-major, u_outWidth wide; its length is the
// HistoPyramid's total, capped at u_maxSegments.
uniform sampler2D u_ends;
uniform int u_maxSegments;
uniform int u_outWidth;
uniform float u_bridge;

const float MERGE_COS = 0.99863;   // cos 3°
const float MERGE_ACROSS = 1.5;    // px
const float MERGE_OVERLAP = 2.0;   // px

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

// How far segment b starts after segment a ends, along a; -1e30 when b cannot follow a.
float follows(vec4 a, vec2 va, vec4 b, vec2 vb) {
  vec2 g = b.xy - a.zw;
  float along = g.x * va.x + g.y * va.y;
  float acrossA = abs(va.x * g.y - va.y * g.x);
  float acrossB = abs(vb.x * g.y - vb.y * g.x);
  float cosine = va.x * vb.x + va.y * vb.y;
  bool ok = cosine >= MERGE_COS && along >= -MERGE_OVERLAP && along <= u_bridge &&
            acrossA <= MERGE_ACROSS && acrossB <= MERGE_ACROSS;
  return ok ? along : -1e30;
}
