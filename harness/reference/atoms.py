"""Stage 2, atoms: line hypotheses at every pixel and angle bin (GPU passes ``gradient.x``,
``gradient.y``, ``atoms``).

A line atom is an edge across the hypothesis (|g| ≥ threshold) and none along it (non-maximum
suppression across the edge); its angle bin comes from exact integer sector tests on the
window-summed gradient, its sub-pixel offset from a parabola through the magnitudes across.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..options import uniform_value
from .common import TAN_22_5, TAN_67_5, sector_boundaries
from .common import shift as _shift

# Separable gradient kernels, 9 taps (zero-padded): smoothing S across the derivative D, and a
# right shift after the second pass. All four have the same gain (128 per gray level of slope),
# so one threshold means the same edge strength: kernel 0 is Sobel ×16, 1 a binomial (σ ≈ 1)
# and its derivative, 2 a wider binomial (σ ≈ 1.2), 3 the widest (σ ≈ 1.6: the binomial of 11
# taps ÷ 8, rounded, its outer taps 0, and the derivative of the binomial of 9 ÷ 4, its first
# moment made 128 again). Options ``blur`` 0–2 name kernels 0–2; ``blur`` 3 (per frame) takes
# 1, 2 or 3 by the frame's edge width and noise (``frame_kernel``). Kernel 3's S sums to 128
# (S·L ≤ 128·255 < 2^15, the packed half's bound) and D's positive taps to 32.
GRADIENT_KERNELS: dict[int, tuple[tuple[int, ...], tuple[int, ...], int]] = {
    0: ((0, 0, 0, 16, 32, 16, 0, 0, 0), (0, 0, 0, -1, 0, 1, 0, 0, 0), 0),
    1: ((0, 0, 1, 4, 6, 4, 1, 0, 0), (0, 0, -1, -2, 0, 2, 1, 0, 0), 0),
    2: ((0, 1, 6, 15, 20, 15, 6, 1, 0), (0, -1, -4, -5, 0, 5, 4, 1, 0), 4),
    3: ((1, 6, 15, 26, 32, 26, 15, 6, 1), (-2, -7, -12, -11, 0, 11, 12, 7, 2), 7),
}
KERNEL_TAPS = 9
WIDEST_KERNEL = 3  # ``blur`` 3 takes it on a noisy frame (frame_kernel)


def gradient(luma: np.ndarray, blur: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Integer gradient (gx, gy) of kernel ``blur`` (0–3, GRADIENT_KERNELS), x right and y
    down, in two separable passes; borders clamp to the edge. Pass x: (S·L, D·L) along rows;
    pass y: gx = S·(D·L), gy = D·(S·L) along columns, then ``(v + half) >> shift``. Every
    intermediate stays below 2^31 (|g| ≤ 24480)."""
    smooth_k, diff_k, shift = GRADIENT_KERNELS[blur]
    y = luma.astype(np.int32)
    r = KERNEL_TAPS // 2
    rows = [_shift(y, d - r, 0) for d in range(KERNEL_TAPS)]
    smooth_x = sum(k * q for k, q in zip(smooth_k, rows, strict=True) if k)
    diff_x = sum(k * q for k, q in zip(diff_k, rows, strict=True) if k)
    gx = sum(k * _shift(diff_x, 0, d - r) for d, k in enumerate(smooth_k) if k)
    gy = sum(k * _shift(smooth_x, 0, d - r) for d, k in enumerate(diff_k) if k)
    if shift:
        half = 1 << (shift - 1)
        gx, gy = (gx + half) >> shift, (gy + half) >> shift
    return gx.astype(np.int32), gy.astype(np.int32)


@dataclass
class Atoms:
    """The line atoms of a frame: ``bin`` is -1 where there is none."""

    bin: np.ndarray  # int32 HxW
    offset: np.ndarray  # float32 HxWx2, sub-pixel edge position relative to the pixel centre
    magnitude: np.ndarray  # float32 HxW, |g|
    # int32 HxWx2, the window-summed gradient the bin comes from, shifted right until both
    # components fit in [-128, 127] (``reduced_direction``); the corner test compares these.
    # None (atoms made by hand): no corner is ever cut.
    direction: np.ndarray | None = None
    # bool HxW, |g|² ≥ 9 × threshold² (an edge of 3× the threshold; exact, |g|² // 9), on a
    # clean frame 4 × threshold² (2×): only there is a corner cut (segment_map.cut_corners).
    # None: no corner is ever cut.
    strong: np.ndarray | None = None


def nms_direction(gx: np.ndarray, gy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer neighbour offset (dx, dy) across the edge: the gradient quantised to 4 classes."""
    ax = np.abs(gx).astype(np.int64)
    ay = np.abs(gy).astype(np.int64)
    horizontal = ay * 32768 <= TAN_22_5 * ax
    vertical = ay * 32768 >= TAN_67_5 * ax
    same_sign = (gx.astype(np.int64) * gy) > 0
    dx = np.where(vertical, 0, 1)
    dy = np.where(horizontal, 0, np.where(vertical, 1, np.where(same_sign, 1, -1)))
    return dx.astype(np.int32), dy.astype(np.int32)


def angle_bins(gx: np.ndarray, gy: np.ndarray, bins: int) -> np.ndarray:
    """Angle bin of the edge direction t = (-gy, gx) (bright side on the left), exact."""
    boundaries = sector_boundaries(bins)
    tx = (-gy).astype(np.int64)
    ty = gx.astype(np.int64)
    phi = np.degrees(np.arctan2(ty.astype(np.float32), tx.astype(np.float32))) % 360.0
    j = np.floor(phi / (360.0 / bins)).astype(np.int64) % bins

    def cross(idx: np.ndarray) -> np.ndarray:
        b = boundaries[idx % bins].astype(np.int64)
        return b[..., 0] * ty - b[..., 1] * tx

    j = np.where(cross(j) < 0, j - 1, np.where(cross(j + 1) >= 0, j + 1, j))
    return (j % bins).astype(np.int32)


ORIENTATION_RADIUS = 1  # the angle bin comes from the gradient summed over 3×3 pixels
ORIENTATION_ROW_SHIFT = 2  # … each row's sum of 3 rounded by 1/4 (see atom.glsl)
ORIENTATION_SHIFT = 3  # … and the column's sum of 3 by 1/8 (1/32 in all): the exact integer
#                        bin tests then fit in int32


def _sum_window(a: np.ndarray, axis: int, r: int) -> np.ndarray:
    """Sum over a[k - r .. k + r] along ``axis``, where values outside the image count 0."""
    pad = [(0, 0)] * a.ndim
    pad[axis] = (r, r)
    c = np.cumsum(np.pad(a.astype(np.int64), pad), axis=axis)
    c = np.concatenate([np.zeros_like(np.take(c, [0], axis=axis)), c], axis=axis)
    n = a.shape[axis]
    hi = np.take(c, np.arange(2 * r + 1, n + 2 * r + 1), axis=axis)
    lo = np.take(c, np.arange(0, n), axis=axis)
    return hi - lo


def orientation_rows(g: np.ndarray) -> np.ndarray:
    """g summed over the row from x - r to x + r (r = ORIENTATION_RADIUS), rounded by 1/4."""
    half = 1 << (ORIENTATION_ROW_SHIFT - 1)
    rows = _sum_window(g, 1, ORIENTATION_RADIUS)
    return ((rows + half) >> ORIENTATION_ROW_SHIFT).astype(np.int32)


def orientation_gradient(gx: np.ndarray, gy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The gradient summed over a (2r+1)² window (pixels outside the image count 0), rounded
    down by shifts (the rows' sums by 1/4, their column's sum by 1/8): its direction is the
    edge's, with the noise of one pixel's gradient averaged out, so the atoms of a noisy edge
    keep to their layer. Where the sum rounds to zero, the pixel's own gradient is used."""
    r = ORIENTATION_RADIUS
    half = 1 << (ORIENTATION_SHIFT - 1)
    sx = (_sum_window(orientation_rows(gx), 0, r) + half) >> ORIENTATION_SHIFT
    sy = (_sum_window(orientation_rows(gy), 0, r) + half) >> ORIENTATION_SHIFT
    zero = (sx == 0) & (sy == 0)
    return np.where(zero, gx, sx).astype(np.int32), np.where(zero, gy, sy).astype(np.int32)


DIRECTION_BITS = 7  # the reduced direction's components lie in [-2^7, 2^7)


def reduced_direction(ox: np.ndarray, oy: np.ndarray) -> np.ndarray:
    """HxWx2 int32: (ox, oy) shifted right (arithmetically, both by the same amount) until the
    larger magnitude is below 2^7. Its direction is the vector's to within half a degree at
    that size, and the corner test's cross and dot products of two such vectors (< 2^15) times
    a fixed-point tangent stay inside int32 (gather.frag packs it into the node's w)."""
    big = np.maximum(np.abs(ox), np.abs(oy)).astype(np.int64)  # < 2^15
    s = np.zeros_like(big)
    for _ in range(8):
        s += (big >> s) >= (1 << DIRECTION_BITS)
    return np.stack([ox.astype(np.int64) >> s, oy.astype(np.int64) >> s], axis=2).astype(np.int32)


# The frame's noise (passes noise.tiles, noise): LSD's 2×2 gradient of the luma (as pass nfa
# computes it) on the blocks whose top-left pixel lies on a 4 px grid. Most blocks of a frame
# hold no edge, so the median of gx² + gy² is the noise's: i.i.d. noise of σ grey levels gives
# gx, gy of variance 4σ², |g|² exponential with mean 8σ², median 8σ²·ln 2 ≈ 5.5σ². Counting the
# blocks above a bound tells whether the median is at most that bound, i.e. σ at most:
# - NOISE_QUIET_MEDIAN2, σ ≲ 5.4 grey levels: a *quiet* frame, whose atoms take the lower
#   threshold ``faintThreshold``; noisier frames (a camera at high gain) keep ``threshold``,
#   which noise of σ ≈ 7 needs (on the 7×7 kernel's gradient, noise alone reaches 14 Sobel
#   units often enough to lay down runs the NFA test must then reject one by one);
# - NOISE_CLEAN_MEDIAN2, σ ≲ 1.2 grey levels: a *clean* frame, whose atoms take the lower of
#   ``cleanThreshold`` (14) and ``faintThreshold`` (noise that low lays down no runs at 14), and
#   where the NFA test takes the lower gradient bound (line_list.NFA_MIN_GRADIENT2_CLEAN), so
#   edges of 8–15 grey levels count.
# A textured photo's median is its texture's as well as its noise's: a frame of foliage or
# brick (median |g|² 200–400) keeps ``threshold``, as before.
# Noise that is correlated over a few pixels hides from the 2×2 gradient: JPEG at low quality
# keeps an 8×8 block's low frequencies and drops its high ones, and demosaicking averages
# neighbouring photosites, so a dark, noisy phone frame (σ ≈ 6) can show a 2×2 median of 8.
# So a block counts as clean only when the same gradient one scale up is small too: on the
# 4×4 block from the same top-left pixel, the 2×2 gradient of its four 2×2 sums. The sums of
# noise of σ have σ 2σ and lie 2 px apart, so |g|² of the sums is 16× that of 2×2 means;
# NOISE_CLEAN_COARSE2 = 512 bounds the means' |g|² by 32, σ of the means ≲ 2.4 grey levels
# (i.i.d. noise: σ ≲ 4.8, so it never decides for white noise, which the fine bound catches
# first). The tuning frames: broadened low-noise coarse medians 64–260, broadened high-noise
# 576–1090 (its one 2×2-clean frame, JPEG-flattened, at 576); 352–700 all decide the same.
NOISE_STEP = 4  # the sampled blocks' top-left pixels: every 4th column and row
NOISE_QUIET_MEDIAN2 = 160  # 5.5σ² at σ = 5.4 grey levels
NOISE_CLEAN_MEDIAN2 = 8  # 5.5σ² at σ = 1.2 grey levels
NOISE_CLEAN_COARSE2 = 512  # the 2×2 sums' |g|²: 16 × 32, σ of the 2×2 means ≲ 2.4


def lsd_gradient(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """LSD's 2×2 gradient (gx, gy) of the values a b / c d (top-left, top-right / bottom-left,
    bottom-right), luma.glsl's lsdGradient: the NFA test's (line_list) and the noise's."""
    com1, com2 = d - a, b - c
    return com1 + com2, com1 - com2


def lsd_gradient2(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """LSD's 2×2 |g|² of a b / c d (see lsd_gradient)."""
    gx, gy = lsd_gradient(a, b, c, d)
    return gx * gx + gy * gy


def noise_counts(luma: np.ndarray) -> tuple[int, int, int]:
    """(blocks with |g|² > NOISE_QUIET_MEDIAN2, blocks not clean, blocks sampled): the 2×2
    blocks with top-left pixel (x, y), x and y multiples of NOISE_STEP, x ≤ W - 2, y ≤ H - 2.
    A block is not clean when its |g|² > NOISE_CLEAN_MEDIAN2 or its 4×4 block's (the 2×2
    gradient of the 2×2 sums, pixels beyond the image clamped to its last row and column)
    > NOISE_CLEAN_COARSE2."""
    y = luma.astype(np.int32)
    h, w = y.shape
    xs, ys = np.arange(0, w - 1, NOISE_STEP), np.arange(0, h - 1, NOISE_STEP)

    def at(dy: int, dx: int) -> np.ndarray:
        return y[np.ix_(np.minimum(ys + dy, h - 1), np.minimum(xs + dx, w - 1))]

    def sums(dy: int, dx: int) -> np.ndarray:
        return at(dy, dx) + at(dy, dx + 1) + at(dy + 1, dx) + at(dy + 1, dx + 1)

    mag2 = lsd_gradient2(at(0, 0), at(0, 1), at(1, 0), at(1, 1))
    coarse2 = lsd_gradient2(sums(0, 0), sums(0, 2), sums(2, 0), sums(2, 2))
    quiet = int(np.count_nonzero(mag2 > NOISE_QUIET_MEDIAN2))
    unclean = (mag2 > NOISE_CLEAN_MEDIAN2) | (coarse2 > NOISE_CLEAN_COARSE2)
    return quiet, int(np.count_nonzero(unclean)), int(mag2.size)


def frame_noise(luma: np.ndarray) -> tuple[bool, bool]:
    """(quiet, clean): whether the median block |g|² is at most NOISE_QUIET_MEDIAN2, and at
    most NOISE_CLEAN_MEDIAN2 (see noise_counts)."""
    quiet, clean, total = noise_counts(luma)
    return 2 * quiet <= total, 2 * clean <= total


# The frame's edge width (passes noise.tiles, noise; ``blur`` 3): which kernel suits the frame.
# The 5×5 kernel keeps a sharp edge's corners and short sides that the 7×7 one rounds away, and
# the 7×7 one averages more noise. Which wins follows how wide the frame's edges are, and, on a
# clean frame (frame_noise: σ ≲ 1.2), there is no noise for the 7×7 to average; the noise
# statistic alone cannot pick it, since a textured photo's blocks read as noisy as a noisy
# frame's (docs/HISTORY.md, "The 5×5 kernel on quiet frames"). Both kernels have the same gain
# on a ramp (128 per grey level of slope) but not on an ideal step: 48 per grey level for the
# 5×5, 40 for the 7×7 (the sums of D's positive taps times S's sum, 3·16 and 10·64 / 16). So on
# an edge wider than both kernels |g₅| / |g₇| → 1, and on an ideal step it is 48 / 40 = 1.2:
# normalised to a step, ρ = (40 |g₅|) / (48 |g₇|) runs from 0.83 (wide) to 1 (sharp).
# The frame is *sharp* when at least half of its *strong* samples (7×7 |g| of a step of at least
# EDGE_STRONG_STEP grey levels) have ρ ≥ τ, τ² = 9/10 (τ ≈ 0.949): exactly, in integers,
# 40²·|g₅|² ≥ 48²·τ²·|g₇|², i.e. (÷ 6.4) 250·|g₅|² ≥ 324·|g₇|², both squares shifted right by
# EDGE_SQUARE_SHIFT first so that the products stay below 2^31 (|g|² < 2^30; a strong sample's
# |g₇|² ≥ 640 000, so the shift changes ρ² by less than 4·10⁻⁴). The samples are the pixels
# (8 + 16i, 8 + 16j): 40 × 30 at 640×480, each a 7×7 window of luma (an 8 px grid decides the
# same on every synthetic frame and scores the same on YorkUrban, at 4× the cost). τ lies
# inside the plateau that the tuning frames showed (0.93–0.965; docs/HISTORY.md).
EDGE_STEP = 16  # the samples' spacing, px (the first at EDGE_STEP / 2)
EDGE_STRONG_STEP = 20  # grey levels of an ideal step: strong where 40 |g₇| is at least this
EDGE_STRONG2 = (40 * EDGE_STRONG_STEP) ** 2  # |g₇|² of that step: 640 000
EDGE_SQUARE_SHIFT = 8
EDGE_SHARP_G5 = 250  # 250 |g₅|² ≥ 324 |g₇|²: ρ² ≥ 9/10
EDGE_SHARP_G7 = 324


def edge_width_counts(luma: np.ndarray) -> tuple[int, int]:
    """(sharp samples, strong samples) of the frame's edge width (see EDGE_STEP)."""
    g5 = gradient(luma, 1)
    g7 = gradient(luma, 2)
    sample = (slice(EDGE_STEP // 2, None, EDGE_STEP),) * 2
    a = g5[0][sample].astype(np.int64) ** 2 + g5[1][sample].astype(np.int64) ** 2
    b = g7[0][sample].astype(np.int64) ** 2 + g7[1][sample].astype(np.int64) ** 2
    strong = b >= EDGE_STRONG2
    a, b = a >> EDGE_SQUARE_SHIFT, b >> EDGE_SQUARE_SHIFT
    sharp = strong & (EDGE_SHARP_G5 * a >= EDGE_SHARP_G7 * b)
    return int(np.count_nonzero(sharp)), int(np.count_nonzero(strong))


def frame_sharp(luma: np.ndarray) -> bool:
    """Whether the frame's edges are sharp: at least half of its strong samples (and at least
    one) are (``edge_width_counts``); ``blur`` 3 then takes the 5×5 kernel, else the 7×7."""
    sharp, strong = edge_width_counts(luma)
    return strong > 0 and 2 * sharp >= strong


def frame_kernel(luma: np.ndarray, blur: int, noise: tuple[bool, bool] | None = None) -> int:
    """The gradient kernel that option ``blur`` gives this frame: 0–2 as they are; 3 (per
    frame) 1 on a sharp or a clean frame (``frame_noise``), else 3 (the widest) on a noisy one
    (not quiet: noise σ ≳ 5.4 grey levels, where the 7×7 leaves runs of atoms broken by the
    noise), else 2. ``noise``: ``frame_noise(luma)`` where the caller has it already."""
    if blur != 3:
        return blur
    quiet, clean = frame_noise(luma) if noise is None else noise
    if frame_sharp(luma) or clean:
        return 1
    return 2 if quiet else WIDEST_KERNEL


# The corner cut's strong edges (segment_map.cut_corners), |g|² against a multiple of the
# threshold²: 9 (a step of 3× the threshold), where noise makes a weaker edge's direction
# wander past the cut's 15°; 4 (2×) on a clean frame (σ ≲ 1.2), where a step of 2× the
# threshold, 24 grey levels, still has its direction to well under a degree (so a faint
# polygon's corners are cut too).
STRONG = 9
STRONG_CLEAN = 4


def atoms(
    gx: np.ndarray, gy: np.ndarray, threshold: float, bins: int, clean: bool = False
) -> Atoms:
    """Line atoms: edge across (|g|² ≥ threshold²), a maximum across the edge, and its bin
    (from the window-summed gradient, see ``orientation_gradient``). ``clean``: the frame is
    clean (``frame_noise``), which lowers the corner cut's strong bound (``Atoms.strong``)."""
    mag2 = gx.astype(np.int32) ** 2 + gy.astype(np.int32) ** 2  # < 2^31: |g| ≤ 24480
    dx, dy = nms_direction(gx, gy)
    h, w = gx.shape
    yy, xx = np.mgrid[0:h, 0:w]
    xp, yp = np.clip(xx + dx, 0, w - 1), np.clip(yy + dy, 0, h - 1)
    xm, ym = np.clip(xx - dx, 0, w - 1), np.clip(yy - dy, 0, h - 1)
    m_plus, m_minus = mag2[yp, xp], mag2[ym, xm]
    t2 = np.int64(uniform_value("detector", "threshold", threshold))  # u_threshold2
    is_atom = (mag2 >= t2) & (mag2 > m_minus) & (mag2 >= m_plus)

    m0 = np.sqrt(mag2.astype(np.float32))
    mp = np.sqrt(m_plus.astype(np.float32))
    mm = np.sqrt(m_minus.astype(np.float32))
    denom = mm - np.float32(2.0) * m0 + mp
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.where(denom < 0, np.float32(0.5) * (mm - mp) / denom, np.float32(0.0))
    delta = np.clip(delta, -0.5, 0.5).astype(np.float32)
    offset = np.stack([delta * dx, delta * dy], axis=2).astype(np.float32)

    ox, oy = orientation_gradient(gx, gy)
    b = np.where(is_atom, angle_bins(ox, oy, bins), -1).astype(np.int32)
    offset[~is_atom] = 0.0
    direction = np.where(is_atom[..., None], reduced_direction(ox, oy), 0).astype(np.int32)
    strong = is_atom & (mag2 // (STRONG_CLEAN if clean else STRONG) >= t2)
    return Atoms(
        bin=b,
        offset=offset,
        magnitude=np.where(is_atom, m0, 0).astype(np.float32),
        direction=direction,
        strong=strong,
    )
