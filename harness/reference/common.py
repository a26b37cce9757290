"""What the stages of the twin share, as web/shaders/common/ does for the GPU: the fixed-point
angle tables (web/lib/tables.js computes the same), the slot/layer rules of the line segment
map, pointer jumping's schedules, the HistoPyramid's order and the line fit.
"""

from __future__ import annotations

import math

import numpy as np

FIXED_ONE = 16384  # fixed-point scale of the sector boundary vectors
TAN_22_5 = 13573  # round(tan(22.5°) · 2^15): NMS direction classes, integer-exact
TAN_67_5 = 79109  # round(tan(67.5°) · 2^15)
NONE = -1


# --- angle tables (tables.js) -------------------------------------------------------------------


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


def bin_axes(bins: int) -> np.ndarray:
    """(bins, 2) int32: fixed-point doubled-angle vectors (cos 2φ, sin 2φ) of the bin centres
    φ = (j + 0.5)·Δ.

    Layer k's central half lies between the centres of its bins k and k+1; a run is reported by
    the layer whose half holds its fitted axis (``start_flags``). An axis has no sense (θ and
    θ + 180° are one line), so the test is on doubled angles: θ lies in [φ_k, φ_k+1) mod 180°
    exactly when 2θ lies in [2φ_k, 2φ_k+1), i.e. when the doubled axis is on the left of the
    first vector and the right of the second (2Δ < 180° for more than 4 bins, so the arc is
    less than a half turn and the two sides pick it alone).
    """
    delta = 2.0 * math.pi / bins
    out = np.empty((bins, 2), np.int32)
    for j in range(bins):
        a = 2.0 * (j + 0.5) * delta
        out[j] = (round(math.cos(a) * FIXED_ONE), round(math.sin(a) * FIXED_ONE))
    return out


# --- layers and slots: an atom of bin b lies in layers b (slot 0) and b - 1 (slot 1) ------------


def slot_layer(bin_: np.ndarray, slot: int, bins: int) -> np.ndarray:
    """Layer of an atom's slot: slot 0 → layer bin (as its lower bin), slot 1 → layer bin-1."""
    return (bin_ - slot) % bins


def in_layer(bin_: np.ndarray, layer: np.ndarray, bins: int) -> np.ndarray:
    return (bin_ >= 0) & (((bin_ - layer) % bins) <= 1)


def slot_in(bin_: np.ndarray, layer: np.ndarray) -> np.ndarray:
    """Which slot of an atom holds layer ``layer`` (0 if its bin is the layer's lower bin)."""
    return np.where(bin_ == layer, 0, 1)


# --- image access -------------------------------------------------------------------------------


def shift(a: np.ndarray, dx: int, dy: int) -> np.ndarray:
    """a[y + dy, x + dx] with coordinates clamped to the image (texelFetch of clamped coords)."""
    h, w = a.shape[:2]
    ys = np.clip(np.arange(h) + dy, 0, h - 1)
    xs = np.clip(np.arange(w) + dx, 0, w - 1)
    return a[ys][:, xs]


# --- pointer jumping (pointer_jump.glsl): the scan's and the merge's schedules -------------------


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


# --- the HistoPyramid's order (histopyramid.glsl's mortonKey) ------------------------------------


def morton_order(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Sort key of the HistoPyramid traversal: children (0,0), (1,0), (0,1), (1,1) per level."""
    key = np.zeros(xs.shape, np.int64)
    for bit in range(16):
        key |= ((xs >> bit) & 1).astype(np.int64) << (2 * bit)
        key |= ((ys >> bit) & 1).astype(np.int64) << (2 * bit + 1)
    return key


# --- the line fit (fit.glsl) ---------------------------------------------------------------------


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
