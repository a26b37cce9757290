// The gradient kernels, as harness/reference/atoms.py's GRADIENT_KERNELS (9 taps, zero-padded):
// smoothing S, symmetric, and derivative D, antisymmetric, given by their halves — S[0] = c,
// S[±i] = si, D[±i] = ±di — with the right shift that rounds the result. KERNEL_k(M) applies
// the function-like macro M to kernel k's taps, M(c, s1, s2, s3, s4, d1, d2, d3, d4, shift),
// so a pass writes its arithmetic once and every tap stays a literal the compiler folds (a
// zero tap costs nothing). Kernel 0 is Sobel, 1 the 5×5 binomial, 2 the 7×7, 3 the widest
// (9 taps, σ ≈ 1.6). BLUR (a compile-time define) 0–2 compiles kernel BLUR in. BLUR 3 reads the
// kernel that pass noise chose for the frame (its texel's z, 1–3: atoms.py's frame_kernel) and
// passes its taps to M as values: FRAME_KERNEL(M), after FRAME_TAPS has declared them. Values
// and not a branch between literal kernels: SwiftShader ran both sides of that branch
// (gradient.y 6.8 ms against 4.1), although every fragment of a frame takes the same one.
#define KERNEL_0(M) M(32, 16, 0, 0, 0, 1, 0, 0, 0, 0)
#define KERNEL_1(M) M(6, 4, 1, 0, 0, 2, 1, 0, 0, 0)
#define KERNEL_2(M) M(20, 15, 6, 1, 0, 5, 4, 1, 0, 4)
#define KERNEL_3(M) M(32, 26, 15, 6, 1, 11, 12, 7, 2, 7)
#if BLUR == 0
#define KERNEL_RADIUS 1
#elif BLUR == 1
#define KERNEL_RADIUS 2
#elif BLUR == 2
#define KERNEL_RADIUS 3
#else
#define KERNEL_RADIUS 4
#endif

// A kernel's taps as values, all three scaled to the widest one's shift, 7, so that the shift
// stays a literal (a shift by a value costs SwiftShader about seven additions per lane,
// packed.glsl): S by 2^⌊b/2⌋ and D by 2^⌈b/2⌉, b = 7 - shift, so (2^b·v + 64) >> 7 is the
// kernel's own (v + half) >> shift exactly. Scaled, S sums to 128 in every one (S·L ≤ 128·255
// < 2^15, the packed half's bound) and D's positive taps to 48, 40 and 32 (|D·L| ≤ 48·255:
// two rows' d halves still add in their packed form, gradient_y.frag).
#define SMOOTH_HALF(c, s1, s2, s3, s4, d1, d2, d3, d4, shift) \
  (ivec4(s1, s2, s3, s4) << ((7 - shift) / 2))
#define SMOOTH_CENTRE(c, s1, s2, s3, s4, d1, d2, d3, d4, shift) (c << ((7 - shift) / 2))
#define DERIVATIVE_HALF(c, s1, s2, s3, s4, d1, d2, d3, d4, shift) \
  (ivec4(d1, d2, d3, d4) << ((8 - shift) / 2))
#define FRAME_TAPS(noise) \
  int kernel_ = texelFetch(noise, ivec2(0), 0).z; \
  int c_ = kernel_ == 1 ? KERNEL_1(SMOOTH_CENTRE) \
    : kernel_ == 2 ? KERNEL_2(SMOOTH_CENTRE) : KERNEL_3(SMOOTH_CENTRE); \
  ivec4 s_ = kernel_ == 1 ? KERNEL_1(SMOOTH_HALF) \
    : kernel_ == 2 ? KERNEL_2(SMOOTH_HALF) : KERNEL_3(SMOOTH_HALF); \
  ivec4 d_ = kernel_ == 1 ? KERNEL_1(DERIVATIVE_HALF) \
    : kernel_ == 2 ? KERNEL_2(DERIVATIVE_HALF) : KERNEL_3(DERIVATIVE_HALF);
#define FRAME_KERNEL(M) M(c_, s_.x, s_.y, s_.z, s_.w, d_.x, d_.y, d_.z, d_.w, 7)
