// @include common/nodes.glsl
// Pass "corner": runs are cut at corners, one fragment per node. Layer k holds bins k and k+1
// (45° at 16 bins), so its run would follow a turn of up to about 45° and the fitted segment
// would span two sides. Per slot, the node follows its layer's raw links ("link": none cut
// yet, so no node's result depends on another's) CORNER_NEAR and CORNER_FAR links ahead. Its
// link is removed — its run ends here and its successor starts the next — where the chain
// reaches that far, the direction (the summed gradient that gather packs into the node's w)
// at both look-aheads has turned from this node's by more than 15°, the two agree within 5°
// (the far side is straight) and the edge is strong (bit 16 of w: |g|² ≥ 9·threshold², on a
// clean frame 4·threshold², gather.frag). 8 links, not 4:
// the kernel and the direction's 3×3 window round a corner over about their width (±4 px
// with the 7×7), and a node and the node 4 links on both lie inside that zone, so the turn
// between them is a fraction of the corner's. A look-ahead sees forward only, so at a corner
// rounded by the kernel every node whose look-aheads lie past the turn is cut: the few atoms
// of the rounded corner fall out as runs too short to report, and linelist's end refinement
// and extension walk the ends back to the corner. The last two conditions keep noise, which
// makes a weak or crowded edge's direction wander by more than 15°, from cutting straight
// edges. Exact integer tests (cut_corners in harness/reference/segment_map.py).
// Out: link's (offset code slot 0, slot 1, node code slot 0, slot 1), a cut slot's set to
// (0, -1), none.
uniform isampler2D u_nodes;
uniform isampler2D u_links;  // link's successors
out ivec4 o_link;

const int CORNER_NEAR = 8;  // the look-aheads, in links from the node
const int CORNER_FAR = 12;
const int CORNER_TAN = 274;   // round(1024 · tan 15°)
const int CORNER_AGREE = 90;  // round(1024 · tan 5°)

ivec2 unpackDirection(int w) {
  return ivec2((w & 255) - 128, ((w >> 8) & 255) - 128);
}

// Whether d has turned from d0 by more than atan(tan / 1024): |d0 × d| · 1024 > (d0 · d) · tan.
// |components| ≤ 128, so the products stay below 2^15 · 1024.
bool turned(ivec2 d0, ivec2 d, int tan_) {
  int dot_ = d0.x * d.x + d0.y * d.y;
  int cross_ = abs(d0.x * d.y - d0.y * d.x);
  return dot_ <= 0 || cross_ * 1024 > dot_ * tan_;
}

bool atCorner(int w, int code) {
  if (code < 0 || (w & (1 << 16)) == 0) return false;
  ivec2 d0 = unpackDirection(w);
  ivec2 near = ivec2(0);
  ivec2 t;
  for (int j = 1; j <= CORNER_FAR; j++) {  // t: the node j links on
    t = codeNodeTexel(code);
    if (j == CORNER_NEAR) {
      near = unpackDirection(texelFetch(u_nodes, t, 0).w);
      if (!turned(d0, near, CORNER_TAN)) return false;
    }
    if (j < CORNER_FAR) {
      ivec4 l = texelFetch(u_links, t, 0);
      code = ((code >> NODE_SHIFT) & 1) == 0 ? l.z : l.w;  // the next node in this layer
      if (code < 0) return false;
    }
  }
  ivec2 far = unpackDirection(texelFetch(u_nodes, t, 0).w);
  return turned(d0, far, CORNER_TAN) && !turned(near, far, CORNER_AGREE);
}

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy);
  ivec4 node = texelFetch(u_nodes, t, 0);
  ivec4 l = texelFetch(u_links, t, 0);
  if (node.x < 0) {
    o_link = l;
    return;
  }
  bool c0 = atCorner(node.w, l.z);
  bool c1 = atCorner(node.w, l.w);
  o_link = ivec4(c0 ? 0 : l.x, c1 ? 0 : l.y, c0 ? -1 : l.z, c1 ? -1 : l.w);
}
