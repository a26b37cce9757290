// Shared by the primitive passes: the final
// line list — merged when merging is on — as one segment per texel of the u_ends and u_shape
// planes, row-major, u_outWidth wide. Its length is the top of the detector's HistoPyramid
// (u_listPyramid's texel u_listTop of mip u_listLevel: histopyramid.js's top), capped at u_maxSegments; merged-away pieces have length 0
// and fail every length test below.
uniform sampler2D u_ends;          // (x1, y1, x2, y2)
uniform sampler2D u_shape;         // (length, angle°, bin, score)
uniform isampler2D u_listPyramid;
uniform ivec2 u_listTop;
uniform int u_listLevel;
uniform int u_maxSegments;
uniform int u_outWidth;
uniform int u_outShift;  // log2(u_outWidth), a power of two: SwiftShader divides lane by lane

int listCount() {
  ivec4 top = texelFetch(u_listPyramid, u_listTop, u_listLevel);  // its children's counts
  return min(top.x + top.y + top.z + top.w, u_maxSegments);
}

ivec2 listTexel(int i) {
  return ivec2(i & (u_outWidth - 1), i >> u_outShift);
}

vec4 segmentEnds(int i) {
  return texelFetch(u_ends, listTexel(i), 0);
}

vec4 segmentShape(int i) {
  return texelFetch(u_shape, listTexel(i), 0);
}

// The pixel holding a point (pixel centres at integers).
ivec2 pixelOf(vec2 p) {
  return ivec2(floor(p + 0.5));
}

bool inImage(ivec2 p, ivec2 size) {
  return p.x >= 0 && p.y >= 0 && p.x < size.x && p.y < size.y;
}

// A difference of angles in degrees, wrapped to (-180, 180].
float wrap180(float d) {
  if (d > 180.0) d -= 360.0;
  if (d <= -180.0) d += 360.0;
  return d;
}

// How far two directions are from parallel, in degrees [0, 90]; `opposite` when they point
// opposite ways (the two sides of a bar).
float parallelDeviation(float a, float b, out bool opposite) {
  float delta = abs(b - a);
  if (delta > 180.0) delta = 360.0 - delta;
  opposite = delta > 90.0;
  return opposite ? 180.0 - delta : delta;
}

// Segment j seen from segment i's line: the distance of j's midpoint from it, and the overlap
// of their projections on it as a fraction of the shorter segment.
vec2 pairGeometry(int i, int j) {
  vec4 a = segmentEnds(i);
  vec4 b = segmentEnds(j);
  vec2 d = a.zw - a.xy;
  float norm = sqrt(d.x * d.x + d.y * d.y);
  vec2 u = d / max(norm, 1e-6);
  vec2 db = b.zw - b.xy;
  float normB = sqrt(db.x * db.x + db.y * db.y);
  vec2 mid = (b.xy + b.zw) * 0.5;
  float distance_ = abs(-u.y * (mid.x - a.x) + u.x * (mid.y - a.y));
  float s1 = u.x * (b.x - a.x) + u.y * (b.y - a.y);
  float s2 = u.x * (b.z - a.x) + u.y * (b.w - a.y);
  float lo = max(0.0, min(s1, s2));
  float hi = min(norm, max(s1, s2));
  return vec2(distance_, max(0.0, hi - lo) / max(min(norm, normB), 1e-6));
}

// Where the line of segment b (ends eb, length lb) crosses the line of segment a (ends ea), in
// px along b from its start (quads.cross, quads.chain; harness/primitives.py's crossing_lists).
float crossingAlong(vec4 ea, vec4 eb, float lb) {
  vec2 da = ea.zw - ea.xy;
  vec2 db = eb.zw - eb.xy;
  float cross_ = da.x * db.y - da.y * db.x;
  vec2 w = eb.xy - ea.xy;
  return (w.x * da.y - w.y * da.x) / cross_ * lb;
}
