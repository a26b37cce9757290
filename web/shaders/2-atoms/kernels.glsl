// The gradient kernels of the `blur` option (7 taps, zero-padded), as harness/reference/atoms.py's
// GRADIENT_KERNELS: smoothing S (s0..s6), derivative D (d0..d6, d3 = 0), the right shift that
// rounds the result, and the radius of the non-zero taps. KERNEL_k(M) applies the function-like
// macro M to kernel k's taps, M(s0, s1, s2, s3, s4, s5, s6, d0, d1, d2, d4, d5, d6, shift), so a
// pass writes its arithmetic once and every tap stays a literal the compiler folds (a zero tap
// costs nothing). S is symmetric (s6-i = si) and D antisymmetric (d6-i = -di): the gradient
// passes rely on it. BLUR (a compile-time define) 0–2 compiles one kernel in. BLUR 3 reads the
// kernel that pass noise chose for the frame (its texel's z: atoms.py's frame_kernel) and
// passes its taps to M as values: FRAME_KERNEL(M), after FRAME_TAPS has declared them. Values
// and not a branch between two literal kernels: SwiftShader ran both sides of that branch
// (gradient.y 6.8 ms against 4.1), although every fragment of a frame takes the same one.
#define KERNEL_0(M) M(0, 0, 16, 32, 16, 0, 0, 0, 0, -1, 1, 0, 0, 0)
#define KERNEL_1(M) M(0, 1, 4, 6, 4, 1, 0, 0, -1, -2, 2, 1, 0, 0)
#define KERNEL_2(M) M(1, 6, 15, 20, 15, 6, 1, -1, -4, -5, 5, 4, 1, 4)
#if BLUR == 0
#define KERNEL_RADIUS 1
#elif BLUR == 1
#define KERNEL_RADIUS 2
#else
#define KERNEL_RADIUS 3
#endif

// A kernel's taps as values: S's first half, D's second half (the rest by symmetry), and the
// shift. The 5×5 kernel's taps go in ×4 each (its S·L ≤ 64·255 and |D·L| ≤ 12·255 still fit
// the packed halves, and two rows' d halves still add in their packed form), so that both
// kernels take the same shift, 4: (16·v + 8) >> 4 = v exactly, and the shift stays a literal
// (a shift by a value costs SwiftShader about seven additions per lane, packed.glsl).
#define SMOOTH_HALF(s0, s1, s2, s3, s4, s5, s6, d0, d1, d2, d4, d5, d6, shift) \
  (ivec4(s0, s1, s2, s3) << ((4 - shift) / 2))
#define DERIVATIVE_HALF(s0, s1, s2, s3, s4, s5, s6, d0, d1, d2, d4, d5, d6, shift) \
  (ivec3(d4, d5, d6) << ((4 - shift) / 2))
#define FRAME_TAPS(noise) \
  bool sharp_ = texelFetch(noise, ivec2(0), 0).z != 0; \
  ivec4 s_ = sharp_ ? KERNEL_1(SMOOTH_HALF) : KERNEL_2(SMOOTH_HALF); \
  ivec3 d_ = sharp_ ? KERNEL_1(DERIVATIVE_HALF) : KERNEL_2(DERIVATIVE_HALF);
#define FRAME_KERNEL(M) M(s_.x, s_.y, s_.z, s_.w, s_.z, s_.y, s_.x, -d_.z, -d_.y, -d_.x, \
  d_.x, d_.y, d_.z, 4)
