// @include common/packed.glsl
// @include 2-atoms/atom.glsl
// Pass "atoms": the line atom mask, four pixels per fragment (the target is ⌈W/4⌉ wide, as the
// gradient's: bit c is pixel 4x + c). An atom is a pixel with an edge across its hypothesis
// (|g| ≥ the frame's threshold, from pass noise) and no stronger edge beside it across the
// edge (non-maximum suppression: a blurred edge gives one line of atoms, not a band; ties
// keep exactly one pixel). The mask is the HistoPyramid base from which the atoms are
// compacted into a dense node list (pyramid level 1 reads it packed); "gather" gives each its
// angle bin and sub-pixel offset (atom.glsl).
// Out: the four pixels' atom bits.
uniform isampler2D u_noise;   // pass noise: x = the frame's threshold², ceil((16·threshold)²)
out ivec4 o_mask;

// |g|² of the four pixels of a gradient texel, and of one lane's pair (packed.glsl).
ivec4 magnitudes(ivec4 t) {
  ivec4 x = high4(t), y = low4(t);
  return x * x + y * y;
}

int magnitudeOf(int v) {
  return withMagnitude(unpack2(v)).z;
}

// Per lane, a where c holds, else b (selects: GLSL ES 3.00's mix takes no ints).
ivec4 choose(bvec4 c, ivec4 a, ivec4 b) {
  return ivec4(c.x ? a.x : b.x, c.y ? a.y : b.y, c.z ? a.z : b.z, c.w ? a.w : b.w);
}

// The row's magnitudes one column to the right of each lane (column 4x + c + 1; `next` is
// the right texel's first lane), clamped to the image: the last pixel's neighbour is itself.
ivec4 rightOf(ivec4 row, int next, bvec4 last) {
  return choose(last, row, ivec4(row.yzw, next));
}

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  ivec4 t = texelFetch(u_gradient, o, 0);
  ivec4 gx = high4(t), gy = low4(t);
  ivec4 m = gx * gx + gy * gy;
  // Lanes past the image's last column hold the clamped border's gradient: never atoms.
  ivec4 column = ivec4(o.x * 4) + ivec4(0, 1, 2, 3);
  int threshold2 = texelFetch(u_noise, ivec2(0), 0).x;
  bvec4 strong = bvec4(ivec4(greaterThanEqual(m, ivec4(threshold2))) *
                       ivec4(lessThan(column, ivec4(u_width))));
  o_mask = ivec4(0);
  if (!any(strong)) return;  // most groups leave here: the fetches below are then skipped
  // Non-maximum suppression for the four pixels at once (|g|² at clamp(p ± d), d from
  // acrossEdge in atom.glsl): the neighbours across the edge of pixel 4x + c lie in rows
  // y - 1 .. y + 1 and columns 4x + c - 1 .. 4x + c + 1, both clamped to the image — the
  // texels above and below, and one lane of the texels left and right of each row. One set of
  // vector operations instead of a test per pixel: SwiftShader runs every test's arithmetic
  // for every group (masked), whichever pixels are strong.
  ivec2 size = textureSize(u_gradient, 0);
  int ym = max(o.y - 1, 0), yp = min(o.y + 1, size.y - 1);
  int xl = max(o.x - 1, 0), xr = min(o.x + 1, size.x - 1);
  ivec4 mu = magnitudes(texelFetch(u_gradient, ivec2(o.x, ym), 0));
  ivec4 md = magnitudes(texelFetch(u_gradient, ivec2(o.x, yp), 0));
  bool first = o.x == 0;  // column -1 clamps to column 0
  int lu = magnitudeOf(texelFetch(u_gradient, ivec2(xl, ym), 0).w);
  int lm = magnitudeOf(texelFetch(u_gradient, ivec2(xl, o.y), 0).w);
  int ld = magnitudeOf(texelFetch(u_gradient, ivec2(xl, yp), 0).w);
  ivec4 leftU = ivec4(first ? mu.x : lu, mu.xyz);
  ivec4 leftM = ivec4(first ? m.x : lm, m.xyz);
  ivec4 leftD = ivec4(first ? md.x : ld, md.xyz);
  bvec4 last = equal(column, ivec4(u_width - 1));
  ivec4 rightU = rightOf(mu, magnitudeOf(texelFetch(u_gradient, ivec2(xr, ym), 0).x), last);
  ivec4 rightM = rightOf(m, magnitudeOf(texelFetch(u_gradient, ivec2(xr, o.y), 0).x), last);
  ivec4 rightD = rightOf(md, magnitudeOf(texelFetch(u_gradient, ivec2(xr, yp), 0).x), last);
  // d per lane (acrossEdge4). Where both tests hold (g = 0: never an atom, whichever
  // neighbours it is compared with) the vertical one is taken.
  bvec4 horizontal, vertical, rising;
  acrossEdge4(gx, gy, horizontal, vertical, rising);
  // The magnitudes at p + d and p - d.
  ivec4 plus = choose(vertical, md, choose(horizontal, rightM, choose(rising, rightD, rightU)));
  ivec4 minus = choose(vertical, mu, choose(horizontal, leftM, choose(rising, leftU, leftD)));
  ivec4 atom = ivec4(strong) * ivec4(greaterThan(m, minus)) * ivec4(greaterThanEqual(m, plus));
  o_mask = ivec4(atom.x + atom.y * 2 + atom.z * 4 + atom.w * 8, 0, 0, 0);
}
