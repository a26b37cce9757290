// Shared by the merge passes: the line list as one segment per texel of the u_ends plane
// (x1, y1, x2, y2), row-major, u_outWidth wide; its length is the HistoPyramid's total
// (pyramidTotal), capped at u_maxSegments.
// @include common/histopyramid/histopyramid.glsl
uniform sampler2D u_ends;
uniform int u_maxSegments;
uniform int u_outWidth;
uniform float u_bridge;
uniform ivec2 u_imageSize;  // the frame, pixels

const float MERGE_COS = 0.99863;   // cos 3°
const float MERGE_ACROSS = 1.5;    // px
const float MERGE_GAP_RATIO = 0.1;  // a gap is bridged only up to a tenth of the shorter piece

int listCount() {
  return min(pyramidTotal(), u_maxSegments);
}

ivec2 listTexel(int i) {
  return ivec2(i & ((1 << OUT_SHIFT) - 1), i >> OUT_SHIFT);  // u_outWidth = 2^OUT_SHIFT
}

vec2 unitOf(vec4 e) {
  vec2 d = e.zw - e.xy;
  float norm = sqrt(d.x * d.x + d.y * d.y);
  return d / max(norm, 1e-6);
}

uniform sampler2D u_shape;  // (length, angle, bin, score) per segment

// How segment b lies along segment a's line (lengths la, lb): `along` is how far b starts
// after a ends. follows(): b continues a — same direction (3°), b starts on a's line no earlier
// than a's start and at most u_bridge px (and a tenth of the shorter piece) after its end, a's
// end lies on b's line, and b ends beyond a's end; -1e30 otherwise. inside(): b lies within a
// (a double report of part of a).
struct Relation {
  float along;
  bool follows;
  bool inside;
};

Relation relate(vec4 a, vec2 va, float la, vec4 b, vec2 vb, float lb) {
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
              along <= MERGE_GAP_RATIO * min(la, lb) && beyond > MERGE_ACROSS;
  r.inside = same && acrossE <= MERGE_ACROSS && along >= -la - MERGE_ACROSS &&
             beyond <= MERGE_ACROSS;
  return r;
}

float lengthOf(int i) {
  return texelFetch(u_shape, listTexel(i), 0).x;
}

// A cheap first test on the (length, angle°, …) record: relate() can only hold for segments
// whose angles differ by less than 3° (MERGE_COS), so the others are skipped with one fetch.
bool roughlyParallel(float angleA, float angleB) {
  float d = abs(angleA - angleB);
  return min(d, 360.0 - d) <= 3.25;
}

// --- The spatial lookup: no all-pairs search. ---
// The line list is in HistoPyramid order of the segments' start pixels (Morton order), so the
// segments starting in one block of 2^u_blockLevel pixels square are a contiguous range of it:
// [first, first + count), from pass "merge.blocks" (u_blocks). A thread walks
// only the blocks that a band around a line can touch. The start pixel of a segment lies within
// MERGE_SLACK of its p1 when its flag (u_starts.z) is set; only flagged segments can absorb,
// precede or follow another (harness/reference/line_list.py has the same rule), so the bands, widened by
// MERGE_SLACK, hold every candidate.
uniform isampler2D u_blocks;  // per block: (first list index, count) of its segments
uniform int u_blockLevel;
uniform sampler2D u_starts;  // (start pixel x, y, flag, 0) per segment

const float MERGE_SLACK = 8.0;
const float MERGE_CONE = 0.06;  // > tan 3°: how fast a cone around a line widens, px per px

// Direction buckets of merge.reach (angle in degrees, [0, 360)).
// Component `lane` (0..3) of a texel, by selects (a dynamic index is slow on SwiftShader).
float laneOfF(vec4 t, int lane) {
  return lane < 2 ? (lane == 0 ? t.x : t.y) : (lane == 2 ? t.z : t.w);
}

int dirBucket(float angle) {
  return clamp(int(floor(angle * (float(DIR_BUCKETS) / 360.0))), 0, DIR_BUCKETS - 1);
}

// merge.reach lists the segments longer than LONG_SPLIT px that may absorb or precede another
// (at most LONG_CAP of them; with more, merge.absorb and merge.winner search their whole
// cones, as without the list).
const float LONG_SPLIT = 128.0;

// The number of merge.reach's entries, or -1 when it could not list them all (then the cones
// must reach as far as before).
int longListed(sampler2D longList) {
  int n = int(texelFetch(longList, ivec2(0), 0).y);
  return n <= LONG_CAP ? n : -1;
}

// Where a cone behind a start ends for partners that start at most `behind` px behind it along
// their own direction (within 3° of this one: × 1.06), their start pixel within MERGE_SLACK of
// their start, across the line within MERGE_ACROSS (+ 2 px against rounding).
float coneEnd(float behind) {
  return behind * 1.06 + MERGE_SLACK + MERGE_ACROSS + 2.0;
}

// The longest segment of merge.reach (four buckets a texel) in the bucket of `angle` and its
// two neighbours: a segment within 3° of that angle can be no longer.
float dirLongest(sampler2D dirMax, float angle) {
  int k = dirBucket(angle);
  int kp = (k + 1) & (DIR_BUCKETS - 1), km = (k + DIR_BUCKETS - 1) & (DIR_BUCKETS - 1);
  return max(laneOfF(texelFetch(dirMax, ivec2(k >> 2, 0), 0), k & 3),
             max(laneOfF(texelFetch(dirMax, ivec2(kp >> 2, 0), 0), kp & 3),
                 laneOfF(texelFetch(dirMax, ivec2(km >> 2, 0), 0), km & 3)));
}

bool nearStart(int i) {
  return texelFetch(u_starts, listTexel(i), 0).z > 0.5;
}

// The band {P + u·v + s·n : u0 ≤ u ≤ u1, |s| ≤ w0 + k·(u − u0)} (v a unit vector), walked
// column by column of blocks along the major axis of v: every block it touches, once.
struct Band {
  vec2 p;
  vec2 v;
  float u0;
  float u1;
  float w0;
  float k;
};

float bandWidth(Band b, float u) {
  return b.w0 + b.k * (u - b.u0) + 1.0;  // + 1 px against rounding
}

bool bandXMajor(Band b) {
  return abs(b.v.x) >= abs(b.v.y);
}

// The blocks that hold image pixels (the pyramid is padded to powers of two).
ivec2 blockGrid() {
  return ((u_imageSize - 1) >> u_blockLevel) + 1;
}

// (first, last) column of blocks along the major axis.
ivec2 bandColumns(Band b) {
  ivec2 grid = blockGrid();
  float size = float(1 << u_blockLevel);
  bool xm = bandXMajor(b);
  float pm = xm ? b.p.x : b.p.y;
  float vm = xm ? b.v.x : b.v.y;
  float w = bandWidth(b, b.u1);
  float m0 = pm + vm * b.u0, m1 = pm + vm * b.u1;
  int lo = int(floor((min(m0, m1) - w) / size));
  int hi = int(floor((max(m0, m1) + w) / size));
  return ivec2(max(lo, 0), min(hi, (xm ? grid.x : grid.y) - 1));
}

// (first, last) block along the minor axis in column c; first > last when none.
ivec2 bandRows(Band b, int c) {
  ivec2 grid = blockGrid();
  float size = float(1 << u_blockLevel);
  bool xm = bandXMajor(b);
  float pm = xm ? b.p.x : b.p.y, vm = xm ? b.v.x : b.v.y;
  float pn = xm ? b.p.y : b.p.x, vn = xm ? b.v.y : b.v.x;
  float wMax = bandWidth(b, b.u1);
  float ua = (float(c) * size - wMax - pm) / vm;
  float ub = (float(c + 1) * size + wMax - pm) / vm;
  float uLo = max(min(ua, ub), b.u0), uHi = min(max(ua, ub), b.u1);
  if (uLo > uHi) return ivec2(1, 0);
  float w = bandWidth(b, uHi);
  float n0 = pn + vn * uLo, n1 = pn + vn * uHi;
  int lo = int(floor((min(n0, n1) - w) / size));
  int hi = int(floor((max(n0, n1) + w) / size));
  return ivec2(max(lo, 0), min(hi, (xm ? grid.y : grid.x) - 1));
}

// The block (image-space block coordinates) at column c, row r of band b's walk.
ivec2 bandBlockAt(Band b, int c, int r) {
  return bandXMajor(b) ? ivec2(c, r) : ivec2(r, c);
}

// The list indices [first, end) of the segments that start in block (c, r) of band b.
ivec2 bandBlock(Band b, int c, int r, int count) {
  ivec2 range = texelFetch(u_blocks, bandBlockAt(b, c, r), 0).xy;
  return ivec2(range.x, min(range.x + range.y, count));
}

// Where a longer segment that absorbs b, or one that b follows, can start: behind b's start,
// within a cone (the two point the same way within 3° and b's start lies on the other's line).
Band coneBehind(vec4 b, vec2 vb) {
  float reach = float(u_imageSize.x + u_imageSize.y);
  return Band(b.xy, -vb, -MERGE_ACROSS - MERGE_SLACK - 1.0, reach,
              MERGE_ACROSS + MERGE_SLACK + 0.5, MERGE_CONE);
}
