// Shared HistoPyramid traversal (prepended by the loader: see "@include" in gl.js).
// Level 0 is u_base (a W×H bit mask); level l ≥ 1 is mip l-1 of u_pyramid; u_levels is the
// top (1×1). One walk per output element: no atomics, so the order is fixed (Morton order of
// the base pixels, then slot).
uniform isampler2D u_base;
uniform isampler2D u_pyramid;
uniform int u_levels;

int pyramidCell(ivec2 c, int level) {
  ivec2 size = level == 0 ? textureSize(u_base, 0) : textureSize(u_pyramid, level - 1);
  if (c.x >= size.x || c.y >= size.y) return 0;
  if (level == 0) {
    int v = texelFetch(u_base, c, 0).r;
    return (v & 1) + (v >> 1);
  }
  return texelFetch(u_pyramid, c, level - 1).r;
}

int pyramidTotal() {
  return texelFetch(u_pyramid, ivec2(0), u_levels - 1).r;
}

// The base pixel holding element `index`; `rest` is its rank among that pixel's set bits.
// The four children are tested one after the other, unrolled (loops over them are slow on
// SwiftShader); the last needs no test for a valid index.
ivec2 pyramidFind(int index, out int rest) {
  ivec2 node = ivec2(0);
  int r = index;
  for (int level = u_levels - 1; level >= 0; level--) {
    node *= 2;
    int v = pyramidCell(node, level);
    if (r < v) continue;
    r -= v;
    v = pyramidCell(node + ivec2(1, 0), level);
    if (r < v) {
      node.x += 1;
      continue;
    }
    r -= v;
    v = pyramidCell(node + ivec2(0, 1), level);
    if (r < v) {
      node.y += 1;
      continue;
    }
    r -= v;
    node += 1;
  }
  rest = r;
  return node;
}
