// Pass "gradient.y": the second, vertical half of the gradient, four pixels per fragment (the
// target is ⌈W/4⌉ wide, as gradient.x's): gx = S·(D·L), gy = D·(S·L) down the column, rounded
// by a right shift. The gradient is computed once; the line atoms are its projections.
// Out 0, lane c = pixel 4x + c: the pair (gx, gy) (packed.glsl; |gx|, |gy| ≤ 64·255 < 2^15).
// Out 1, the same lanes: the gradient summed over the pixel's row from x-2 to x+2 (pixels
// outside the image count 0), each sum rounded by ÷4 — the horizontal half of the 5×5 sum
// that gives an atom its angle bin (atoms.frag sums five of these down the column). A sum of
// five values is at most 5·64·255, so the quarter fits 16 bits.
// Seven rows of three gradient.x texels (the fragment's own and its neighbours) serve the 4
// outputs and the 8 columns x-2 .. x+5 their sums need: 21 fetches for 4 pixels, where one
// pixel at a time took 8 for the gradient and 25 more in atoms for the sum.
// @include kernels.glsl
// @include packed.glsl
uniform isampler2D u_half;
uniform int u_width;  // the image width in pixels (the texture holds ⌈W/4⌉ texels a row)
layout(location = 0) out ivec4 o_gradient;
layout(location = 1) out ivec4 o_orientation;

// (gx, gy) of the four pixels of gradient.x texel column tx, rows y-3 .. y+3 (clamped).
void column(int tx, int y, int y1, out ivec4 gx, out ivec4 gy) {
  ivec4 r0 = KERNEL_RADIUS >= 3 ? texelFetch(u_half, ivec2(tx, clamp(y - 3, 0, y1)), 0) : ivec4(0);
  ivec4 r1 = KERNEL_RADIUS >= 2 ? texelFetch(u_half, ivec2(tx, clamp(y - 2, 0, y1)), 0) : ivec4(0);
  ivec4 r2 = texelFetch(u_half, ivec2(tx, clamp(y - 1, 0, y1)), 0);
  ivec4 r3 = texelFetch(u_half, ivec2(tx, y), 0);
  ivec4 r4 = texelFetch(u_half, ivec2(tx, clamp(y + 1, 0, y1)), 0);
  ivec4 r5 = KERNEL_RADIUS >= 2 ? texelFetch(u_half, ivec2(tx, clamp(y + 2, 0, y1)), 0) : ivec4(0);
  ivec4 r6 = KERNEL_RADIUS >= 3 ? texelFetch(u_half, ivec2(tx, clamp(y + 3, 0, y1)), 0) : ivec4(0);
  // (s, d) per row: gx smooths d down the column, gy differentiates s.
  gx = KS0 * low4(r0) + KS1 * low4(r1) + KS2 * low4(r2) + KS3 * low4(r3) + KS4 * low4(r4) +
       KS5 * low4(r5) + KS6 * low4(r6);
  gy = KD0 * high4(r0) + KD1 * high4(r1) + KD2 * high4(r2) + KD4 * high4(r4) +
       KD5 * high4(r5) + KD6 * high4(r6);
  if (KERNEL_SHIFT > 0) {
    gx = (gx + (1 << (KERNEL_SHIFT - 1))) >> KERNEL_SHIFT;
    gy = (gy + (1 << (KERNEL_SHIFT - 1))) >> KERNEL_SHIFT;
  }
}

// Lanes whose pixel column (first + lane) lies outside the image count 0 in the sums.
ivec4 inside(ivec4 v, int first) {
  ivec4 x = ivec4(first) + ivec4(0, 1, 2, 3);
  return v * ivec4(greaterThanEqual(x, ivec4(0))) * ivec4(lessThan(x, ivec4(u_width)));
}

// The sums over columns c-2 .. c+2 for the 4 lanes c of the middle texel; l, m, r are the
// left, middle and right texels' values (columns 4x-4 .. 4x+7).
ivec4 rowSum5(ivec4 l, ivec4 m, ivec4 r) {
  return ivec4(l.zw, m.xy) + ivec4(l.w, m.xyz) + m + ivec4(m.yzw, r.x) + ivec4(m.zw, r.xy);
}

void main() {
  ivec2 o = ivec2(gl_FragCoord.xy);
  int y1 = textureSize(u_half, 0).y - 1;
  int x1 = textureSize(u_half, 0).x - 1;
  ivec4 lx, ly, mx, my, rx, ry;
  column(max(o.x - 1, 0), o.y, y1, lx, ly);
  column(o.x, o.y, y1, mx, my);
  column(min(o.x + 1, x1), o.y, y1, rx, ry);
  o_gradient = pack2(mx, my);
  int first = o.x * 4;
  lx = inside(lx, first - 4);
  ly = inside(ly, first - 4);
  mx = inside(mx, first);
  my = inside(my, first);
  rx = inside(rx, first + 4);
  ry = inside(ry, first + 4);
  o_orientation = pack2((rowSum5(lx, mx, rx) + 2) >> 2, (rowSum5(ly, my, ry) + 2) >> 2);
}
