// The gradient kernels of the `blur` option (7 taps, zero-padded), as harness/reference/atoms.py's
// GRADIENT_KERNELS: smoothing S (KS0..KS6), derivative D (KD0..KD6, KD3 = 0), the right shift
// that rounds the result, and the radius of the non-zero taps. BLUR is a compile-time define.
// S is symmetric (KS6-i = KSi) and D antisymmetric (KD6-i = -KDi): the gradient passes rely on
// it.
#if BLUR == 0
#define KS0 0
#define KS1 0
#define KS2 16
#define KS3 32
#define KS4 16
#define KS5 0
#define KS6 0
#define KD0 0
#define KD1 0
#define KD2 -1
#define KD4 1
#define KD5 0
#define KD6 0
#define KERNEL_SHIFT 0
#define KERNEL_RADIUS 1
#elif BLUR == 1
#define KS0 0
#define KS1 1
#define KS2 4
#define KS3 6
#define KS4 4
#define KS5 1
#define KS6 0
#define KD0 0
#define KD1 -1
#define KD2 -2
#define KD4 2
#define KD5 1
#define KD6 0
#define KERNEL_SHIFT 0
#define KERNEL_RADIUS 2
#else
#define KS0 1
#define KS1 6
#define KS2 15
#define KS3 20
#define KS4 15
#define KS5 6
#define KS6 1
#define KD0 -1
#define KD1 -4
#define KD2 -5
#define KD4 5
#define KD5 4
#define KD6 1
#define KERNEL_SHIFT 4
#define KERNEL_RADIUS 3
#endif
