"""Stage 5, line-list: every run value ≥ T preceded by a zero is a segment start; the starts are
compacted by a HistoPyramid, and each is fitted, refined, merged and scored (GPU passes
``starts``, ``pyramid`` over the starts, ``linelist``, ``merge.*``).

Sections, named as the GPU passes: start flags (the rule scan.last applies; ``starts`` counts
them), the start order (the HistoPyramid traversal's), ``linelist`` (least-squares geometry,
contrast across the line, sub-pixel ends), ``merge`` (collinear pieces joined; merge.blocks,
merge.reach, merge.absorb, merge.link, merge.mark, merge.winner, merge.init, merge.step,
merge.out) and the score filter (merge.out, or linelist when the merge is off).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..options import uniform_value
from .atoms import Atoms
from .common import (
    bin_centres,
    fitted_direction,
    layer_directions,
    merge_schedule,
    morton_order,
    slot_layer,
)
from .scan import ScanState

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
# The record's fields that hold integers (a layer, ±1, an atom count) though stored as float32:
# JSON writes them as ints, and comparisons take them exactly.
INT_FIELDS = ("bin", "polarity", "atoms")


# --- start flags (scan.last) ---------------------------------------------------------------------


def start_flags(
    at: Atoms, pred: np.ndarray, state: ScanState, bins: int, min_length: int
) -> np.ndarray:
    """HxWx2 bool, the start flags: the atoms that start a segment — no predecessor, long
    enough (the squared start-to-end distance against u_minLength2), and the start-to-end
    direction in the layer's central half (between the centres of its two bins, exact integer
    test), so a segment found in both layers that hold its atoms is reported once. The GPU's
    scan.last writes these flags; its pass ``starts`` counts them into the line list's
    HistoPyramid."""
    h, w = at.bin.shape
    yy, xx = np.mgrid[0:h, 0:w]
    out = np.zeros((h, w, 2), bool)
    centres = bin_centres(bins).astype(np.int64)
    for slot in (0, 1):
        layer = slot_layer(at.bin, slot, bins)
        last = np.maximum(state.last[..., slot], 0) // 2
        dx, dy = (last % w - xx).astype(np.int64), (last // w - yy).astype(np.int64)
        long_enough = dx * dx + dy * dy >= uniform_value("detector", "minLength", min_length)
        c0, c1 = centres[layer], centres[(layer + 1) % bins]
        cross0 = c0[..., 0] * dy - c0[..., 1] * dx
        cross1 = c1[..., 0] * dy - c1[..., 1] * dx
        central = (cross0 >= 0) & (cross1 < 0)
        out[..., slot] = (at.bin >= 0) & (pred[..., slot] == 0) & long_enough & central
    return out


# --- linelist: one thread per start, in HistoPyramid order ---------------------------------------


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
END_SEARCH_STEPS = 17  # from 1 px inside the end atom to 3 px beyond it, in quarter pixels
CONTRAST_REACH = 1.5  # px either side of the line, where the two regions are
# The extension to a tip (extend_steps): the contrast 0.5 px either side of the line, followed
# outwards in quarter pixels up to 6 px past the refined end while it keeps half its mean.
FINE_REACH = 0.5
EXTEND_STEPS = 24
EXTEND_FRACTION = 0.5


def line_list(
    luma: np.ndarray,
    at: Atoms,
    state: ScanState,
    start: np.ndarray,
    bins: int,
    max_segments: int,
    extend: bool = True,
    details: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, len(FIELDS)) float32: one record per start, in HistoPyramid order.

    ``extend``: the ends are walked on to a tip here (``extend_steps``), as linelist does when
    the merge is off; otherwise the merge applies the steps to its chains' ends. With
    ``details``, also the merge's start test per record (``merge_segments``' ``near``: the
    start pixel within MERGE_SLACK of p1 before any extension) and the (N, 2) extension steps
    at p1 and p2 (linelist's o_start.w, k1 + 32·k2)."""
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

    fx, fy = v[:, 1:2] * f32(FINE_REACH), -v[:, 0:1] * f32(FINE_REACH)

    def contrast_at(t: np.ndarray, ax: np.ndarray = nx, ay: np.ndarray = ny) -> np.ndarray:
        qx, qy = cx[:, None] + v[:, 0:1] * t, cy[:, None] + v[:, 1:2] * t
        return sample_bilinear(luma, qx + ax, qy + ay) - sample_bilinear(luma, qx - ax, qy - ay)

    def fine_at(t: np.ndarray) -> np.ndarray:
        return contrast_at(t, fx, fy)

    k = (np.arange(CONTRAST_SAMPLES, dtype=f32) + f32(0.5)) / f32(CONTRAST_SAMPLES)
    along = t1[:, None] + (t2 - t1)[:, None] * k[None, :]
    contrast = np.mean(contrast_at(along), axis=1).astype(f32)
    fine = np.mean(fine_at(along), axis=1).astype(f32)
    t1 = refine_end(contrast_at, contrast, a1, f32(-1.0), t1)
    t2 = refine_end(contrast_at, contrast, a2, f32(1.0), t2)
    gx_, gy_ = cx + v[:, 0] * t1 - px, cy + v[:, 1] * t1 - py
    near = gx_ * gx_ + gy_ * gy_ <= f32(MERGE_SLACK * MERGE_SLACK)
    ok = contrast > 0
    k1 = np.where(ok, extend_steps(fine_at, fine, t1, f32(-1.0)), 0)
    k2 = np.where(ok, extend_steps(fine_at, fine, t2, f32(1.0)), 0)
    # The score is the refined segment's: the extension is not evidence of an edge.
    score = ((t2 - t1) * np.maximum(contrast, 0) / f32(255.0)).astype(f32)
    if extend:
        t1 = (t1 - extension_length(k1)).astype(f32)
        t2 = (t2 + extension_length(k2)).astype(f32)
    x1, y1 = cx + v[:, 0] * t1, cy + v[:, 1] * t1
    x2, y2 = cx + v[:, 0] * t2, cy + v[:, 1] * t2
    length = t2 - t1
    polarity = np.where(angle < 180.0, 1.0, -1.0).astype(f32)
    records = np.stack(
        [x1, y1, x2, y2, length, angle, layer.astype(f32), score, contrast, polarity, n, rms],
        axis=1,
    ).astype(f32)
    return (records, near, np.stack([k1, k2], axis=1)) if details else records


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


def extend_steps(fine_at: Any, fine: np.ndarray, end: np.ndarray, sign: np.float32) -> np.ndarray:
    """How far the refined end walks on to a tip, in quarter pixels (0 … EXTEND_STEPS): the
    steps outwards before the first where the contrast FINE_REACH px either side of the line
    (``fine_at``) falls below EXTEND_FRACTION of its mean over the segment (``fine``). At an
    acute tip the other side's edge comes within 1.5 px of this one's line d·sin(tip) px before
    the tip (8.6 px at 10°), and the 1.5 px contrast of ``refine_end`` falls there; 0.5 px
    either side keeps it to a third of that. Where the edge simply ends, or turns at a right or
    obtuse corner, both fall at the same place and nothing moves."""
    f32 = np.float32
    steps = (np.arange(1, EXTEND_STEPS + 1, dtype=f32)) * f32(END_SEARCH_STEP)
    ts = end[:, None] + sign * steps[None, :]
    keep = fine_at(ts) >= (fine * f32(EXTEND_FRACTION))[:, None]
    keep &= (fine > 0)[:, None]
    return np.cumprod(keep, axis=1).sum(axis=1).astype(np.int32)


def extension_length(steps: np.ndarray) -> np.ndarray:
    """px an end moves for ``steps`` kept quarter pixels: to half a step past the last one."""
    f32 = np.float32
    return np.where(steps > 0, (steps.astype(f32) + f32(0.5)) * f32(END_SEARCH_STEP), f32(0))


# --- merge (merge.*) -----------------------------------------------------------------------------


MERGE_COS = 0.99863  # cos 3°: pieces of one line point the same way (same polarity too)
MERGE_ACROSS = 1.5  # px: each piece's end lies on the other's line
MERGE_GAP_RATIO = 0.1  # a gap is bridged only up to a tenth of the shorter piece's length
# px: the GPU finds merge partners through the blocks their start pixels lie in (merge.glsl), so
# only segments whose start pixel lies this close to their fitted start can absorb, precede or
# follow another (nearly all: a few with a curved first run are left as they are).
MERGE_SLACK = 8.0


def start_pixels(start: np.ndarray, max_segments: int) -> np.ndarray:
    """(N, 2) int: the start pixel (x, y) of each record of ``line_list``, in its order."""
    ys, xs, slots = np.nonzero(start)
    order = np.lexsort((slots, morton_order(xs, ys)))
    return np.stack([xs[order], ys[order]], axis=1)[:max_segments]


def merge_segments(
    seg: np.ndarray,
    bridge: float,
    starts: np.ndarray | None = None,
    near: np.ndarray | None = None,
    steps: np.ndarray | None = None,
) -> np.ndarray:
    """Joins collinear pieces of one line into one segment: one thread per segment on the GPU.

    Segment j follows segment i when it points the same way (within 3°), starts no more than
    ``bridge`` px and a tenth of the shorter one's length after i's end (or anywhere before it,
    down to i's start: pieces may overlap), ends more than 1.5 px beyond i's end, and each
    one's junction end lies within 1.5 px of the other's line (merge.glsl's relate); i takes
    the nearest such j, and j keeps the nearest i (ties: lower index; GPU pass merge.winner),
    so chains never branch. A segment that lies inside a longer one along the same line (a
    double report of part of one edge) is absorbed by it first (merge.absorb). With ``starts``
    (the start pixels, see ``start_pixels``), a segment whose start pixel lies more than
    ``MERGE_SLACK`` px from its p1 neither absorbs, precedes nor follows another, as on the GPU.
    Pointer jumping over the list then gives every chain head its tail; heads are reported from
    their start to the tail's end with summed score and atoms, length-weighted contrast and the
    largest rms. ``near`` (from ``line_list``'s details) gives that start test per record
    directly; ``steps`` (likewise) walks each chain's ends on to a tip along its chord, its
    head's p1 and its tail's p2 (merge.out). ``bridge < 0`` turns merging off.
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
    if near is not None:
        near = np.asarray(near, bool)
    elif starts is None:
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
    if steps is not None:
        # Each chain's ends walked on to a tip (extend_steps): its head's p1, its tail's p2,
        # along the chain's chord.
        norm = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1])
        u = (e / np.maximum(norm, f32(1e-6))[:, None]).astype(f32)
        s1 = extension_length(steps[:, 0])[:, None]
        s2 = extension_length(steps[last, 1])[:, None]
        out[:, 0:2] = out[:, 0:2] - u * s1
        out[:, 2:4] = out[:, 2:4] + u * s2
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
