"""The NumPy reference twin of the WebGL2 pipeline (``web/lib/linemaps.js``, ``web/shaders/``).

Every stage computes what its fragment pass computes, vectorised over pixels, with the same
integer rules where a comparison decides (so starts, bins and lengths match the GPU exactly) and
float32 where it does not (the least-squares geometry, within a documented tolerance).
See ``docs/ALGORITHM.md`` for the algorithm in the talk's words.

Stages, in the order of the talk:

1. ``luminance``  integer BT.601 luma.
2. ``gradient``   integer Sobel gradient (gx, gy), computed once.
3. ``atoms``      line atoms: an edge across the hypothesis (|g| ≥ threshold), none along it
                  (non-maximum suppression across the edge), the angle bin from exact integer
                  sector tests, and the sub-pixel edge offset.
4. ``link``       fill-in and successor: each atom's next atom along its layer's direction,
                  bridging up to ``gap`` missing atoms; ``winner``: one predecessor per atom
                  (the GPU tests the same rule from the successor's side, in scan_init.frag
                  and scan_last.frag: predecessor.glsl).
5. ``scan``       segmented scan by pointer jumping: every atom of the line segment map gets
                  the moments and the end of the run from it to the end.
6. ``starts``     segment starts (no predecessor, long enough, in the central half of their
                  layer), ordered as the HistoPyramid traversal orders them.
7. ``line list``  least-squares segment geometry per start.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .images import luminance

FIELDS = (
    "x1",
    "y1",
    "x2",
    "y2",
    "length",
    "angle",
    "bin",
    "score",
    "contrast",
    "polarity",
    "atoms",
    "rms",
)

DEFAULT_OPTIONS: dict[str, Any] = {
    "angleBins": 16,
    "threshold": 30.0,
    "minLength": 6,
    "minScore": 2.2,
    "gap": 1,
    "blur": 2,
    "mergeGap": 4,
    "maxSegments": 4096,
}

OPTION_LIMITS: dict[str, tuple[float, float, type]] = {
    "angleBins": (8, 64, int),
    "threshold": (1.0, 1442.0, float),
    "minLength": (2, 100000, int),
    "minScore": (0.0, 1e9, float),
    "gap": (0, 3, int),
    "blur": (0, 2, int),
    "mergeGap": (-1, 64, float),
    "maxSegments": (1, 65536, int),
}

FIXED_ONE = 16384  # fixed-point scale of the sector boundary vectors
TAN_22_5 = 13573  # round(tan(22.5°) · 2^15): NMS direction classes, integer-exact
TAN_67_5 = 79109  # round(tan(67.5°) · 2^15)
NONE = -1


def validate_options(options: dict[str, Any] | None = None) -> dict[str, Any]:
    """Options merged over the defaults; unknown keys and out-of-range values raise ValueError."""
    return validate_against(options, DEFAULT_OPTIONS, OPTION_LIMITS, "option")


def _as_js(x: float) -> str:
    """A limit as JavaScript prints it (web/lib/options.js), so both sides' messages agree."""
    x = float(x)
    if not math.isfinite(x):
        return "NaN" if math.isnan(x) else ("Infinity" if x > 0 else "-Infinity")
    return str(int(x)) if x.is_integer() else repr(x)


def validate_against(
    options: dict[str, Any] | None,
    defaults: dict[str, Any],
    limits: dict[str, tuple[float, float, type]],
    what: str,
) -> dict[str, Any]:
    """``options`` merged over ``defaults``, each checked against its ``(low, high, kind)`` in
    ``limits``; errors name the key (``what`` says which kind of option it is)."""
    merged = dict(defaults)
    for key, value in (options or {}).items():
        if key not in defaults:
            known = ", ".join(defaults)
            raise ValueError(f'unknown {what} "{key}" (known: {known})')
        low, high, kind = limits[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f'{what} "{key}" must be a number, got {value!r}')
        if not math.isfinite(value):
            raise ValueError(f'{what} "{key}" must be a finite number, got {_as_js(value)}')
        if kind is int and int(value) != value:
            raise ValueError(f'{what} "{key}" must be an integer, got {value!r}')
        if not low <= value <= high:
            span = f"[{_as_js(low)}, {_as_js(high)}]"
            raise ValueError(f'{what} "{key}" must be in {span}, got {value!r}')
        merged[key] = kind(value)
    return merged


# --- tables shared with the GPU (web/lib/tables.js computes the same) -------------------------


def sector_boundaries(bins: int) -> np.ndarray:
    """(bins, 2) int32: fixed-point unit vectors at angles j·Δ, Δ = 360°/bins.

    Angle bin j is the sector [B_j, B_j+1), centred on (j + 0.5)·Δ; membership is decided with
    integer cross products, so the GPU and this reference agree on every pixel. The axis
    directions are sector boundaries, hence layer centres (see ``layer_directions``): an
    axis-aligned edge sits in the middle of one layer's central half, far from the tie.
    """
    delta = 2.0 * math.pi / bins
    out = np.empty((bins, 2), np.int32)
    for j in range(bins):
        a = j * delta
        out[j] = (round(math.cos(a) * FIXED_ONE), round(math.sin(a) * FIXED_ONE))
    return out


FAR = 1 << 15  # padding offset: always outside the image, so it never links


def layer_offsets(bins: int, gap: int) -> np.ndarray:
    """(bins, K, 2) int32: per layer k, the forward neighbour offsets in order of preference.

    Layer k holds the atoms of bins k and k+1; its direction is the angle (k + 1)·Δ. Ring 1
    contributes every neighbour less than 90° off that direction (so a run only ever moves
    forward: no cycles), the axis steps first — a 4-connected staircase is then walked pixel by
    pixel as one run, instead of as two interleaved runs that cut each other at every merge.
    Ring r = 2 .. gap+1 contributes its 2r+1 offsets nearest in angle: the fill-in, bridging up
    to ``gap`` missing atoms. Layers with fewer offsets are padded with (FAR, FAR).
    """
    delta = 360.0 / bins
    per_layer = []
    for k in range(bins):
        direction = (k + 1) * delta
        chosen: list[tuple[int, int]] = []
        for r in range(1, gap + 2):
            ring = [
                (dx, dy)
                for dy in range(-r, r + 1)
                for dx in range(-r, r + 1)
                if max(abs(dx), abs(dy)) == r
            ]

            def distance(
                o: tuple[int, int], direction: float = direction, r: int = r
            ) -> tuple[float, int]:
                a = math.degrees(math.atan2(o[1], o[0]))
                d = abs((a - direction + 180.0) % 360.0 - 180.0)
                return (round(d, 9), (o[1] + r) * (2 * r + 1) + (o[0] + r))

            ring.sort(key=distance)
            if r == 1:
                ring = [o for o in ring if distance(o)[0] < 90.0 - 1e-6]
                ring.sort(key=lambda o: o[0] != 0 and o[1] != 0)  # stable: axis steps first
            else:
                ring = ring[: 2 * r + 1]
            chosen.extend(ring)
        per_layer.append(chosen)
    width = max(len(c) for c in per_layer)
    padded = [c + [(FAR, FAR)] * (width - len(c)) for c in per_layer]
    return np.asarray(padded, np.int32)


def layer_directions(bins: int) -> np.ndarray:
    """(bins, 2) float32 unit vectors of the layer directions (k + 1)·Δ."""
    a = (np.arange(bins) + 1.0) * (2.0 * np.pi / bins)
    return np.stack([np.cos(a), np.sin(a)], axis=1).astype(np.float32)


def bin_centres(bins: int) -> np.ndarray:
    """(bins, 2) int32: fixed-point unit vectors of the bin centres (j + 0.5)·Δ.

    Layer k's central half lies between the centres of its bins k and k+1; a segment's side of
    them is decided with integer cross products on its start-to-end pixel vector, so a run that
    two layers share is reported by exactly one, on every GPU and here.
    """
    delta = 2.0 * math.pi / bins
    out = np.empty((bins, 2), np.int32)
    for j in range(bins):
        a = (j + 0.5) * delta
        out[j] = (round(math.cos(a) * FIXED_ONE), round(math.sin(a) * FIXED_ONE))
    return out


# --- stages -------------------------------------------------------------------------------------


def _shift(a: np.ndarray, dx: int, dy: int) -> np.ndarray:
    """a[y + dy, x + dx] with coordinates clamped to the image (texelFetch of clamped coords)."""
    h, w = a.shape[:2]
    ys = np.clip(np.arange(h) + dy, 0, h - 1)
    xs = np.clip(np.arange(w) + dx, 0, w - 1)
    return a[ys][:, xs]


# Separable gradient kernels, 7 taps (zero-padded): smoothing S across the derivative D, and a
# right shift after the second pass. All three have the same gain (128 per gray level of slope),
# so one threshold means the same edge strength: blur 0 is Sobel ×16, blur 1 a binomial (σ ≈ 1)
# and its derivative, blur 2 a wider binomial (σ ≈ 1.2).
GRADIENT_KERNELS: dict[int, tuple[tuple[int, ...], tuple[int, ...], int]] = {
    0: ((0, 0, 16, 32, 16, 0, 0), (0, 0, -1, 0, 1, 0, 0), 0),
    1: ((0, 1, 4, 6, 4, 1, 0), (0, -1, -2, 0, 2, 1, 0), 0),
    2: ((1, 6, 15, 20, 15, 6, 1), (-1, -4, -5, 0, 5, 4, 1), 4),
}


def gradient(luma: np.ndarray, blur: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Integer gradient (gx, gy), x right and y down, in two separable passes; borders clamp to
    the edge. Pass x: (S·L, D·L) along rows; pass y: gx = S·(D·L), gy = D·(S·L) along columns,
    then ``(v + half) >> shift``. Every intermediate stays below 2^31 (|g| ≤ 24480)."""
    smooth_k, diff_k, shift = GRADIENT_KERNELS[blur]
    y = luma.astype(np.int32)
    rows = [_shift(y, d - 3, 0) for d in range(7)]
    smooth_x = sum(k * r for k, r in zip(smooth_k, rows, strict=True))
    diff_x = sum(k * r for k, r in zip(diff_k, rows, strict=True))
    gx = sum(k * _shift(diff_x, 0, d - 3) for d, k in enumerate(smooth_k))
    gy = sum(k * _shift(smooth_x, 0, d - 3) for d, k in enumerate(diff_k))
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


def atoms(gx: np.ndarray, gy: np.ndarray, threshold: float, bins: int) -> Atoms:
    """Line atoms: edge across (|g|² ≥ threshold²), a maximum across the edge, and its bin
    (from the window-summed gradient, see ``orientation_gradient``)."""
    mag2 = gx.astype(np.int32) ** 2 + gy.astype(np.int32) ** 2  # < 2^31: |g| ≤ 24480
    dx, dy = nms_direction(gx, gy)
    h, w = gx.shape
    yy, xx = np.mgrid[0:h, 0:w]
    xp, yp = np.clip(xx + dx, 0, w - 1), np.clip(yy + dy, 0, h - 1)
    xm, ym = np.clip(xx - dx, 0, w - 1), np.clip(yy - dy, 0, h - 1)
    m_plus, m_minus = mag2[yp, xp], mag2[ym, xm]
    t2 = np.int64(math.ceil((16.0 * threshold) ** 2))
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
    return Atoms(bin=b, offset=offset, magnitude=np.where(is_atom, m0, 0).astype(np.float32))


def slot_layer(bin_: np.ndarray, slot: int, bins: int) -> np.ndarray:
    """Layer of an atom's slot: slot 0 → layer bin (as its lower bin), slot 1 → layer bin-1."""
    return (bin_ - slot) % bins


def in_layer(bin_: np.ndarray, layer: np.ndarray, bins: int) -> np.ndarray:
    return (bin_ >= 0) & (((bin_ - layer) % bins) <= 1)


def first_offset(
    at: Atoms, bins: int, gap: int, sign: int, accept: Callable[..., np.ndarray]
) -> np.ndarray:
    """HxWx2 int32 code per atom and slot: the first offset o of the slot's layer, in the
    layer's order, whose neighbour p + sign·o lies inside the image and passes
    ``accept(x, y, layer, i)`` (0 none, i+1 = offset i). Both the successor (link) and the
    predecessor (winner) are such a search, as in link.frag and predecessor.glsl."""
    offsets = layer_offsets(bins, gap)
    h, w = at.bin.shape
    yy, xx = np.mgrid[0:h, 0:w]
    out = np.zeros((h, w, 2), np.int32)
    for slot in (0, 1):
        layer = slot_layer(at.bin, slot, bins)
        pending = at.bin >= 0
        for i in range(offsets.shape[1]):
            o = offsets[layer, i]
            qx, qy = xx + sign * o[..., 0], yy + sign * o[..., 1]
            inside = (qx >= 0) & (qx < w) & (qy >= 0) & (qy < h)
            qx, qy = np.clip(qx, 0, w - 1), np.clip(qy, 0, h - 1)
            ok = pending & inside & accept(qx, qy, layer, i)
            out[..., slot][ok] = i + 1
            pending &= ~ok
    return out


def link(at: Atoms, bins: int, gap: int) -> np.ndarray:
    """Fill-in + successor: the first atom of the same layer among the forward offsets."""
    return first_offset(
        at, bins, gap, 1, lambda x, y, layer, _i: in_layer(at.bin[y, x], layer, bins)
    )


def slot_in(bin_: np.ndarray, layer: np.ndarray) -> np.ndarray:
    """Which slot of an atom holds layer ``layer`` (0 if its bin is the layer's lower bin)."""
    return np.where(bin_ == layer, 0, 1)


def winner(at: Atoms, succ: np.ndarray, bins: int, gap: int) -> np.ndarray:
    """One predecessor per atom: the first, in the layer's order, whose successor it is."""

    def chose_me(x: np.ndarray, y: np.ndarray, layer: np.ndarray, i: int) -> np.ndarray:
        rb = at.bin[y, x]
        return in_layer(rb, layer, bins) & (succ[y, x, slot_in(rb, layer)] == i + 1)

    return first_offset(at, bins, gap, -1, chose_me)


@dataclass
class ScanState:
    """Per atom and slot: the run from it to the end of its segment (after the full scan).

    ``nxt`` / ``last`` are node codes ``(y·W + x)·2 + slot`` (-1 none); ``n`` the atom count;
    ``mean`` the centroid in image coordinates; ``cov`` the centred second moments (xx, xy, yy),
    combined with Chan's parallel formula (stable in float32: no large sums cancel).
    """

    nxt: np.ndarray  # int32 HxWx2
    last: np.ndarray  # int32 HxWx2
    n: np.ndarray  # int32 HxWx2
    mean: np.ndarray  # float32 HxWx2x2
    cov: np.ndarray  # float32 HxWx2x3


LEAP_JUMPS = 8  # jumps of a leap pass (scan.leap, scan.last): the span grows ninefold
SCAN_DOUBLINGS = 3  # passes of two jumps that the scan starts with
MERGE_JUMPS = 64  # jumps of each pass over the merge's chains (merge.step, merge.out)


def jump_schedule(length: int, doublings: float, leap: int = LEAP_JUMPS) -> list[int]:
    """Jumps of each pointer-jumping pass for chains of ``length`` (as linemaps.js's
    jumpSchedule): the first ``doublings`` passes jump twice (span ×3), the rest ``leap``
    times (LEAP_JUMPS: ×9), until the span covers ``length``, and the last pass leaps; at
    least one pass."""
    schedule: list[int] = []
    covered = 1
    while covered < length or not schedule:
        jumps = 2 if len(schedule) < doublings else leap
        schedule.append(jumps)
        covered *= jumps + 1
    schedule[-1] = leap  # the last pass leaps (scan_last.frag does)
    return schedule


def merge_schedule(length: int) -> list[int]:
    """The merge's schedule for a list of ``length`` entries (as linemaps.js's mergeSchedule)."""
    return jump_schedule(length, 0, MERGE_JUMPS)


def scan_schedule(width: int, height: int) -> list[int]:
    """The segmented scan's schedule: enough for a run of width + height atoms."""
    return jump_schedule(width + height, SCAN_DOUBLINGS)


def scan_init(at: Atoms, succ: np.ndarray, pred: np.ndarray, bins: int, gap: int) -> ScanState:
    """Keeps a successor only where that successor chose this atom as its one predecessor."""
    offsets = layer_offsets(bins, gap)
    h, w = at.bin.shape
    yy, xx = np.mgrid[0:h, 0:w]
    idx = yy * w + xx
    nxt = np.full((h, w, 2), NONE, np.int32)
    for slot in (0, 1):
        layer = slot_layer(at.bin, slot, bins)
        code = succ[..., slot]
        has = (at.bin >= 0) & (code > 0)
        o = offsets[layer, np.maximum(code - 1, 0)]
        qx = np.clip(xx + o[..., 0], 0, w - 1)
        qy = np.clip(yy + o[..., 1], 0, h - 1)
        qslot = slot_in(at.bin[qy, qx], layer)
        valid = has & (pred[qy, qx, qslot] == code)
        nxt[..., slot] = np.where(valid, (qy * w + qx) * 2 + qslot, NONE)
    atom = (at.bin >= 0)[..., None]
    last = np.where(atom, idx[..., None] * 2 + np.array([0, 1]), NONE).astype(np.int32)
    n = np.broadcast_to(np.where(atom, 1, 0), (h, w, 2)).astype(np.int32)
    position = np.stack([xx + at.offset[..., 0], yy + at.offset[..., 1]], axis=2)
    mean = np.where(atom[..., None], position[:, :, None, :].astype(np.float32), 0)
    mean = np.broadcast_to(mean, (h, w, 2, 2)).copy()
    cov = np.zeros((h, w, 2, 3), np.float32)
    return ScanState(nxt=nxt, last=last, n=n, mean=mean, cov=cov)


def scan_step(state: ScanState, width: int, jumps: int) -> ScanState:
    """One pointer-jumping pass: each run absorbs the run its pointer reaches and jumps,
    ``jumps`` times, every time reading the runs of the state before the pass (as the GPU reads
    its textures)."""
    out = state
    for _ in range(jumps):
        out = _absorb(out, state, width)
    return out


def _absorb(state: ScanState, runs: ScanState, width: int) -> ScanState:
    """Each run of ``state`` absorbs the run of ``runs`` its pointer reaches, then jumps."""
    nxt = state.nxt
    has = nxt >= 0
    q = np.where(has, nxt, 0)
    qi, qs = q // 2, q % 2
    qy, qx = qi // width, qi % width
    f32 = np.float32

    n_p = state.n
    n_q = np.where(has, runs.n[qy, qx, qs], 0)
    n = n_p + n_q
    np_f, nq_f, n_f = n_p.astype(f32), n_q.astype(f32), np.maximum(n, 1).astype(f32)
    mq = runs.mean[qy, qx, qs]
    mp = state.mean
    dmx = mq[..., 0] - mp[..., 0]
    dmy = mq[..., 1] - mp[..., 1]
    frac = nq_f / n_f
    g = (np_f * nq_f) / n_f
    mean = np.stack([mp[..., 0] + dmx * frac, mp[..., 1] + dmy * frac], axis=-1)
    cq = runs.cov[qy, qx, qs]
    cp = state.cov
    cov = np.stack(
        [
            (cp[..., 0] + cq[..., 0]) + (dmx * dmx) * g,
            (cp[..., 1] + cq[..., 1]) + (dmx * dmy) * g,
            (cp[..., 2] + cq[..., 2]) + (dmy * dmy) * g,
        ],
        axis=-1,
    )
    h3 = has[..., None]
    return ScanState(
        nxt=np.where(has, runs.nxt[qy, qx, qs], nxt).astype(np.int32),
        last=np.where(has, runs.last[qy, qx, qs], state.last).astype(np.int32),
        n=np.where(has, n, n_p).astype(np.int32),
        mean=np.where(h3, mean, mp).astype(f32),
        cov=np.where(h3, cov, cp).astype(f32),
    )


def fitted_direction(cov: np.ndarray, toward: np.ndarray) -> np.ndarray:
    """Principal axis of centred moments (…, 3), oriented along ``toward`` (…, 2); float32."""
    f32 = np.float32
    cxx, cxy, cyy = cov[..., 0], cov[..., 1], cov[..., 2]
    half = (cxx - cyy) * f32(0.5)
    lam = (cxx + cyy) * f32(0.5) + np.sqrt(half * half + cxy * cxy)
    ax, ay = cxy, lam - cxx
    bx, by = lam - cyy, cxy
    use_a = (ax * ax + ay * ay) >= (bx * bx + by * by)
    vx, vy = np.where(use_a, ax, bx), np.where(use_a, ay, by)
    norm = np.sqrt(vx * vx + vy * vy)
    degenerate = norm <= f32(1e-12)
    with np.errstate(divide="ignore", invalid="ignore"):
        vx = np.where(degenerate, toward[..., 0], vx / norm)
        vy = np.where(degenerate, toward[..., 1], vy / norm)
    flip = (vx * toward[..., 0] + vy * toward[..., 1]) < 0
    return np.stack([np.where(flip, -vx, vx), np.where(flip, -vy, vy)], axis=-1).astype(f32)


def starts(at: Atoms, pred: np.ndarray, state: ScanState, bins: int, min_length: int) -> np.ndarray:
    """HxWx2 bool: segment starts — no predecessor, long enough, and the start-to-end direction in
    the layer's central half (between the centres of its two bins, exact integer test), so a
    segment found in both layers that hold its atoms is reported once."""
    h, w = at.bin.shape
    yy, xx = np.mgrid[0:h, 0:w]
    out = np.zeros((h, w, 2), bool)
    centres = bin_centres(bins).astype(np.int64)
    for slot in (0, 1):
        layer = slot_layer(at.bin, slot, bins)
        last = np.maximum(state.last[..., slot], 0) // 2
        dx, dy = (last % w - xx).astype(np.int64), (last // w - yy).astype(np.int64)
        long_enough = dx * dx + dy * dy >= (min_length - 1) ** 2
        c0, c1 = centres[layer], centres[(layer + 1) % bins]
        cross0 = c0[..., 0] * dy - c0[..., 1] * dx
        cross1 = c1[..., 0] * dy - c1[..., 1] * dx
        central = (cross0 >= 0) & (cross1 < 0)
        out[..., slot] = (at.bin >= 0) & (pred[..., slot] == 0) & long_enough & central
    return out


def morton_order(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Sort key of the HistoPyramid traversal: children (0,0), (1,0), (0,1), (1,1) per level."""
    key = np.zeros(xs.shape, np.int64)
    for bit in range(16):
        key |= ((xs >> bit) & 1).astype(np.int64) << (2 * bit)
        key |= ((ys >> bit) & 1).astype(np.int64) << (2 * bit + 1)
    return key


def sample_bilinear(luma: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear luma at sub-pixel positions (pixel centres at integers, clamped), float32."""
    h, w = luma.shape
    f32 = np.float32
    x = np.clip(x.astype(f32), 0, w - 1)
    y = np.clip(y.astype(f32), 0, h - 1)
    x0 = np.floor(x).astype(np.int32)
    y0 = np.floor(y).astype(np.int32)
    fx, fy = x - x0, y - y0
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    lf = luma.astype(f32)
    top = lf[y0, x0] + (lf[y0, x1] - lf[y0, x0]) * fx
    bottom = lf[y1, x0] + (lf[y1, x1] - lf[y1, x0]) * fx
    return top + (bottom - top) * fy


# The first and last atoms of a run sit about one pixel inside the true ends (the 3×3 gradient
# support blurs the corner out of the layer's angle window), plus half a sample spacing.
END_EXTENSION = 1.5
CONTRAST_SAMPLES = 16
END_SEARCH_STEP = 0.25  # px along the line
END_SEARCH_STEPS = 17  # from 1 px inside the end atom to 3 px beyond it (ALGORITHM.md, step 6)
CONTRAST_REACH = 1.5  # px either side of the line, where the two regions are


def line_list(
    luma: np.ndarray,
    at: Atoms,
    state: ScanState,
    start: np.ndarray,
    bins: int,
    max_segments: int,
) -> np.ndarray:
    """(N, len(FIELDS)) float32: one record per start, in HistoPyramid order."""
    w = at.bin.shape[1]
    ys, xs, slots = np.nonzero(start)
    order = np.lexsort((slots, morton_order(xs, ys)))
    ys, xs, slots = ys[order], xs[order], slots[order]
    ys, xs, slots = ys[:max_segments], xs[:max_segments], slots[:max_segments]
    f32 = np.float32
    layer = slot_layer(at.bin[ys, xs], slots, bins)
    directions = layer_directions(bins)
    cov = state.cov[ys, xs, slots]
    v = fitted_direction(cov, directions[layer])
    px, py = xs.astype(f32), ys.astype(f32)
    cx = state.mean[ys, xs, slots, 0]
    cy = state.mean[ys, xs, slots, 1]
    sx, sy = px + at.offset[ys, xs, 0], py + at.offset[ys, xs, 1]
    last = state.last[ys, xs, slots] // 2
    ex_i, ey_i = last % w, last // w
    ex = ex_i.astype(f32) + at.offset[ey_i, ex_i, 0]
    ey = ey_i.astype(f32) + at.offset[ey_i, ex_i, 1]
    a1 = (sx - cx) * v[:, 0] + (sy - cy) * v[:, 1]
    a2 = (ex - cx) * v[:, 0] + (ey - cy) * v[:, 1]
    t1, t2 = a1 - f32(END_EXTENSION), a2 + f32(END_EXTENSION)
    angle = (np.degrees(np.arctan2(v[:, 1], v[:, 0])).astype(f32) + f32(360.0)) % f32(360.0)
    angle = np.where((v[:, 1] == 0) & (v[:, 0] < 0), f32(180.0), angle)  # atan2(±0, -1)
    n = state.n[ys, xs, slots].astype(f32)
    c = cov
    half = (c[:, 0] - c[:, 2]) * f32(0.5)
    lam_min = (c[:, 0] + c[:, 2]) * f32(0.5) - np.sqrt(half * half + c[:, 1] * c[:, 1])
    rms = np.sqrt(np.maximum(lam_min, 0) / np.maximum(n, 1)).astype(f32)

    # Mean contrast across the line: the bright side is on the left of the direction.
    nx, ny = v[:, 1:2] * f32(CONTRAST_REACH), -v[:, 0:1] * f32(CONTRAST_REACH)

    def contrast_at(t: np.ndarray) -> np.ndarray:
        qx, qy = cx[:, None] + v[:, 0:1] * t, cy[:, None] + v[:, 1:2] * t
        return sample_bilinear(luma, qx + nx, qy + ny) - sample_bilinear(luma, qx - nx, qy - ny)

    k = (np.arange(CONTRAST_SAMPLES, dtype=f32) + f32(0.5)) / f32(CONTRAST_SAMPLES)
    contrast = np.mean(contrast_at(t1[:, None] + (t2 - t1)[:, None] * k[None, :]), axis=1)
    contrast = contrast.astype(f32)
    t1 = refine_end(contrast_at, contrast, a1, f32(-1.0), t1)
    t2 = refine_end(contrast_at, contrast, a2, f32(1.0), t2)
    x1, y1 = cx + v[:, 0] * t1, cy + v[:, 1] * t1
    x2, y2 = cx + v[:, 0] * t2, cy + v[:, 1] * t2
    length = t2 - t1
    score = (length * np.maximum(contrast, 0) / f32(255.0)).astype(f32)
    polarity = np.where(angle < 180.0, 1.0, -1.0).astype(f32)
    return np.stack(
        [x1, y1, x2, y2, length, angle, layer.astype(f32), score, contrast, polarity, n, rms],
        axis=1,
    ).astype(f32)


def refine_end(
    contrast_at: Any,
    contrast: np.ndarray,
    atom_t: np.ndarray,
    sign: np.float32,
    fallback: np.ndarray,
) -> np.ndarray:
    """Sub-pixel end of a segment along its line: from one pixel inside the end atom outwards in
    quarter pixels, the first place where the contrast across falls below half the segment's
    mean contrast (at a corner, or where an edge fades, that is the end by symmetry)."""
    f32 = np.float32
    steps = (np.arange(END_SEARCH_STEPS, dtype=f32) * f32(END_SEARCH_STEP)) - f32(1.0)
    ts = atom_t[:, None] + sign * steps[None, :]
    below = contrast_at(ts) < (contrast * f32(0.5))[:, None]
    first = np.argmax(below, axis=1)
    found = below.any(axis=1) & (contrast > 0)
    end = ts[np.arange(len(ts)), first] - sign * f32(END_SEARCH_STEP * 0.5)
    return np.where(found, end, fallback).astype(f32)


MERGE_COS = 0.99863  # cos 3°: pieces of one line point the same way (same polarity too)
MERGE_ACROSS = 1.5  # px: each piece's end lies on the other's line
MERGE_GAP_RATIO = 0.1  # a gap is bridged only up to a tenth of the shorter piece's length
MERGE_OVERLAP = 2.0  # px: the next piece may start this far before the end of the previous
# px: the GPU finds merge partners through the blocks their start pixels lie in (merge.glsl), so
# only segments whose start pixel lies this close to their fitted start can absorb, precede or
# follow another (nearly all: a few with a curved first run are left as they are).
MERGE_SLACK = 8.0


def start_pixels(start: np.ndarray, max_segments: int) -> np.ndarray:
    """(N, 2) int: the start pixel (x, y) of each record of ``line_list``, in its order."""
    ys, xs, slots = np.nonzero(start)
    order = np.lexsort((slots, morton_order(xs, ys)))
    return np.stack([xs[order], ys[order]], axis=1)[:max_segments]


def merge_segments(seg: np.ndarray, bridge: float, starts: np.ndarray | None = None) -> np.ndarray:
    """Joins collinear pieces of one line into one segment: one thread per segment on the GPU.

    Segment j follows segment i when it points the same way (within 3°), starts at most
    ``bridge`` px after i's end, and no more than a tenth of the shorter one's length (or
    overlaps it by up to 2 px), and each one's junction end lies
    within 1.5 px of the other's line; i takes the nearest such j, and j keeps the nearest i
    (ties: lower index), so chains never branch. With ``starts`` (the start pixels, see
    ``start_pixels``), a segment whose start pixel lies more than ``MERGE_SLACK`` px from its p1
    neither absorbs, precedes nor follows another, as on the GPU. Pointer jumping over the list
    then gives every chain head its tail; heads are reported from their start to the tail's end
    with summed score and atoms, length-weighted contrast and the largest rms. ``bridge < 0``
    turns merging off.
    """
    f32 = np.float32
    n = len(seg)
    if bridge < 0 or n == 0:
        return seg
    p1, p2 = seg[:, 0:2], seg[:, 2:4]
    d = p2 - p1
    norm = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
    v = (d / np.maximum(norm, f32(1e-6))[:, None]).astype(f32)
    length0 = seg[:, FIELDS.index("length")]
    if starts is None:
        near = np.ones(n, bool)
    else:
        gap = p1 - starts.astype(f32)
        near = gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1] <= f32(MERGE_SLACK * MERGE_SLACK)
    # pair (i, j): how j lies along i's line
    g = p1[None, :, :] - p2[:, None, :]  # p1_j - p2_i
    h = p2[None, :, :] - p2[:, None, :]  # p2_j - p2_i
    along = g[..., 0] * v[:, None, 0] + g[..., 1] * v[:, None, 1]
    beyond = h[..., 0] * v[:, None, 0] + h[..., 1] * v[:, None, 1]
    across_i = np.abs(v[:, None, 0] * g[..., 1] - v[:, None, 1] * g[..., 0])
    across_j = np.abs(v[None, :, 0] * g[..., 1] - v[None, :, 1] * g[..., 0])
    across_e = np.abs(v[:, None, 0] * h[..., 1] - v[:, None, 1] * h[..., 0])
    cos = v[:, None, 0] * v[None, :, 0] + v[:, None, 1] * v[None, :, 1]
    same = (cos >= f32(MERGE_COS)) & (across_i <= f32(MERGE_ACROSS))
    # j lies inside i (a double report of part of the same edge): i absorbs it, the longer
    # (or, at equal length, the earlier) of the two winning.
    inside = (
        same
        & (across_e <= f32(MERGE_ACROSS))
        & (along >= -length0[:, None] - f32(MERGE_ACROSS))
        & (beyond <= f32(MERGE_ACROSS))
    )
    idx = np.arange(n)
    longer = (length0[:, None] > length0[None, :]) | (
        (length0[:, None] == length0[None, :]) & (idx[:, None] < idx[None, :])
    )
    absorbed = (inside & longer & near[:, None]).any(axis=0)
    alive = ~absorbed
    ok = (
        same
        & (across_j <= f32(MERGE_ACROSS))
        & (along >= -length0[:, None])
        & (along <= f32(bridge))
        & (along <= f32(MERGE_GAP_RATIO) * np.minimum(length0[:, None], length0[None, :]))
        & (beyond > f32(MERGE_ACROSS))
        & alive[:, None]
        & alive[None, :]
        & near[:, None]
        & near[None, :]
    )
    np.fill_diagonal(ok, False)
    big = f32(1e30)
    cost = np.where(ok, along, big)
    succ = np.where(ok.any(axis=1), np.argmin(cost, axis=1), -1)  # argmin: lowest index on ties
    chosen = np.zeros((n, n), bool)
    chosen[np.arange(n)[succ >= 0], succ[succ >= 0]] = True
    back = np.where(chosen, along, big)  # (i, j)
    pred = np.where(chosen.any(axis=0), np.argmin(back, axis=0), -1)
    nxt = np.where((succ >= 0) & (pred[np.maximum(succ, 0)] == np.arange(n)), succ, -1)

    fields = {name: i for i, name in enumerate(FIELDS)}
    last = np.arange(n)
    atoms = seg[:, fields["atoms"]].astype(np.int64)
    score = seg[:, fields["score"]].astype(f32)
    weighted = (seg[:, fields["contrast"]] * seg[:, fields["length"]]).astype(f32)
    length = seg[:, fields["length"]].astype(f32)
    rms = seg[:, fields["rms"]].astype(f32)
    # Pointer jumping as merge_step.frag: MERGE_JUMPS jumps a pass, all read from the pass's
    # start.
    for jumps in merge_schedule(n + 1):
        a_atoms, a_score, a_weighted, a_length, a_rms, a_last, a_nxt = (
            atoms,
            score,
            weighted,
            length,
            rms,
            last,
            nxt,
        )
        for _jump in range(jumps):
            has = nxt >= 0
            if not has.any():
                break  # every chain is covered: the GPU's further jumps change nothing
            q = np.maximum(nxt, 0)
            atoms = np.where(has, atoms + a_atoms[q], atoms)
            score = np.where(has, score + a_score[q], score)
            weighted = np.where(has, weighted + a_weighted[q], weighted)
            length = np.where(has, length + a_length[q], length)
            rms = np.where(has, np.maximum(rms, a_rms[q]), rms)
            last = np.where(has, a_last[q], last)
            nxt = np.where(has, a_nxt[q], nxt)
    head = (pred < 0) & alive
    out = seg.copy()
    out[:, 2:4] = seg[last, 2:4]
    e = out[:, 2:4] - out[:, 0:2]
    out[:, fields["length"]] = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1])
    angle = (np.degrees(np.arctan2(e[:, 1], e[:, 0])).astype(f32) + f32(360.0)) % f32(360.0)
    angle = np.where((e[:, 1] == 0) & (e[:, 0] < 0), f32(180.0), angle)
    out[:, fields["angle"]] = angle
    out[:, fields["score"]] = score
    out[:, fields["contrast"]] = weighted / np.maximum(length, f32(1e-6))
    out[:, fields["atoms"]] = atoms
    out[:, fields["rms"]] = rms
    out[:, fields["polarity"]] = np.where(angle < 180.0, 1.0, -1.0)
    return out[head].astype(f32)


def keep_scored(seg: np.ndarray, min_score: float) -> np.ndarray:
    """The segments (merged chains, when merging is on) whose score reaches ``min_score``:
    the last filter, after the merge, so that weak pieces can still join a strong chain."""
    return seg[seg[:, FIELDS.index("score")] >= np.float32(min_score)]


@dataclass
class Stages:
    """Every intermediate of one frame, for stage-by-stage comparison with the GPU."""

    luma: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    atoms: Atoms
    succ: np.ndarray
    pred: np.ndarray
    scan: ScanState
    start: np.ndarray
    segments: np.ndarray
    options: dict[str, Any] = field(default_factory=dict)


def run(image: np.ndarray, options: dict[str, Any] | None = None) -> Stages:
    """The whole pipeline on one image (gray HxW or RGB(A) uint8)."""
    opts = validate_options(options)
    luma = luminance(image)
    gx, gy = gradient(luma, opts["blur"])
    at = atoms(gx, gy, opts["threshold"], opts["angleBins"])
    return from_atoms(luma, gx, gy, at, opts)


def from_atoms(
    luma: np.ndarray, gx: np.ndarray, gy: np.ndarray, at: Atoms, opts: dict[str, Any]
) -> Stages:
    """Stages 4–7 (fill-in, scan, starts, line list) from given line atoms."""
    bins, gap = opts["angleBins"], opts["gap"]
    h, w = at.bin.shape
    succ = link(at, bins, gap)
    pred = winner(at, succ, bins, gap)
    state = scan_init(at, succ, pred, bins, gap)
    for jumps in scan_schedule(w, h):
        state = scan_step(state, w, jumps)
    start = starts(at, pred, state, bins, opts["minLength"])
    listed = line_list(luma, at, state, start, bins, opts["maxSegments"])
    starts_xy = start_pixels(start, opts["maxSegments"])
    segments = keep_scored(merge_segments(listed, opts["mergeGap"], starts_xy), opts["minScore"])
    return Stages(luma, gx, gy, at, succ, pred, state, start, segments, opts)


def detect(image: np.ndarray, options: dict[str, Any] | None = None) -> np.ndarray:
    """The line list: (N, len(FIELDS)) float32 records (see ``FIELDS``)."""
    return run(image, options).segments
