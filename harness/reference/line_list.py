"""Stage 5, line-list: every run value ≥ T preceded by a zero is a segment start; the starts are
compacted by a HistoPyramid, and each is fitted, refined, merged and scored (GPU passes
``starts``, ``pyramid`` over the starts, ``linelist``, ``merge.*``).

Sections, named as the GPU passes: start flags (the rule scan.last applies; ``starts`` counts
them), the start order (the HistoPyramid traversal's), ``linelist`` (least-squares geometry,
contrast across the line, sub-pixel ends), ``merge`` (collinear pieces joined; merge.blocks,
merge.reach, merge.absorb, merge.link, merge.mark, merge.winner, merge.init, merge.step,
merge.out), the score filter (merge.out, or linelist when the merge is off) and the
a-contrario validation with the final rank (pass nfa).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..options import uniform_value
from .atoms import Atoms, lsd_gradient
from .common import (
    bin_axes,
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
    "nfa",
)
# The record's fields that hold integers (a layer, ±1, an atom count) though stored as float32:
# JSON writes them as ints, and comparisons take them exactly.
INT_FIELDS = ("bin", "polarity", "atoms")


# --- start flags (scan.last) ---------------------------------------------------------------------


def start_flags(
    at: Atoms, pred: np.ndarray, state: ScanState, bins: int, min_length: int
) -> np.ndarray:
    """HxWx2 bool, the start flags: the atoms that start a segment — no predecessor, long
    enough (the squared start-to-end distance against u_minLength2), and the run's fitted axis
    in the layer's central half (between the centres of its two bins), so a segment found in
    both layers that hold its atoms is reported once. The GPU's scan.last writes these flags;
    its pass ``starts`` counts them into the line list's HistoPyramid.

    Why the fitted axis and not the start-to-end chord: the two layers that share a bin hold
    runs that differ in their end atoms (each also takes its own outer bin's), and one end atom
    turns a 25 px chord by about 2°. A side near a bin centre then had its chord on the far
    side of the boundary in *both* layers, and neither reported it; or on the near side in
    both, and both did. The least-squares axis of the same atoms moves a fraction of that.
    The test is exact and the same everywhere: the doubled axis of the moments (cxx − cyy,
    2·cxy) against the bins' doubled centre vectors (``bin_axes``), each side of the test one
    float32 product against another (correctly rounded on every GPU, no sum to fuse)."""
    h, w = at.bin.shape
    yy, xx = np.mgrid[0:h, 0:w]
    out = np.zeros((h, w, 2), bool)
    axes = bin_axes(bins).astype(np.float32)
    f32 = np.float32
    for slot in (0, 1):
        layer = slot_layer(at.bin, slot, bins)
        last = np.maximum(state.last[..., slot], 0) // 2
        dx, dy = (last % w - xx).astype(np.int64), (last // w - yy).astype(np.int64)
        long_enough = dx * dx + dy * dy >= uniform_value("detector", "minLength", min_length)
        cov = state.cov[:, :, slot].astype(f32)
        vx, vy = cov[..., 0] - cov[..., 2], cov[..., 1] * f32(2)
        a0, a1 = axes[layer], axes[(layer + 1) % bins]
        left0 = a0[..., 0] * vy >= a0[..., 1] * vx
        right1 = a1[..., 0] * vy < a1[..., 1] * vx
        central = left0 & right1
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

    The ends are the refined ones; with ``details``, also the merge's start test per record
    (``merge_segments``' ``near``) and the (N, 2) quarter pixels each end walks on to a tip
    (``extend_steps``; on the GPU bits 6-10 and 11-15 of the bin field), which
    ``extend_ends`` applies after the NFA test. ``extend``: apply them here (for callers of
    the line list alone)."""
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
    score = ((t2 - t1) * np.maximum(contrast, 0) / f32(255.0)).astype(f32)
    x1, y1 = cx + v[:, 0] * t1, cy + v[:, 1] * t1
    x2, y2 = cx + v[:, 0] * t2, cy + v[:, 1] * t2
    length = t2 - t1
    polarity = np.where(angle < 180.0, 1.0, -1.0).astype(f32)
    # nfa is 0 until pass nfa measures it; score is the strength until pass nfa ranks the
    # segment (rank_segments): the merge sums it, minScore cuts it.
    nfa = np.zeros_like(rms)
    records = np.stack(
        [x1, y1, x2, y2, length, angle, layer.astype(f32), score, contrast, polarity, n, rms, nfa],
        axis=1,
    ).astype(f32)
    steps = np.stack([k1, k2], axis=1).astype(np.int32)
    if extend:
        records = extend_ends(records, steps)
    return (records, near, steps) if details else records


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


def extend_ends(seg: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """The segments' ends walked on to a tip along each segment, by ``steps`` (N, 2) quarter
    pixels at p1 and p2 (``extend_steps``), and their lengths: pass nfa does this to the
    segments it keeps, so the test judges the refined segment."""
    f32 = np.float32
    out = seg.astype(f32).copy()
    if len(out) == 0:
        return out
    length = out[:, FIELDS.index("length")]
    e = out[:, 2:4] - out[:, 0:2]
    v = (e / np.maximum(length, f32(1e-6))[:, None]).astype(f32)
    out[:, 0:2] = out[:, 0:2] - v * extension_length(steps[:, 0])[:, None]
    out[:, 2:4] = out[:, 2:4] + v * extension_length(steps[:, 1])[:, None]
    f = out[:, 2:4] - out[:, 0:2]
    out[:, FIELDS.index("length")] = np.sqrt(f[:, 0] * f[:, 0] + f[:, 1] * f[:, 1])
    return out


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
    directly. With ``steps`` (likewise: each record's extension steps) the result is a pair,
    the chains and their outer ends' steps (the head's at p1, the tail's at p2, as merge.out
    keeps them). ``bridge < 0`` turns merging off.
    """
    f32 = np.float32
    n = len(seg)
    if bridge < 0 or n == 0:
        return seg if steps is None else (seg, steps)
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
    out[:, fields["length"]] = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1])
    angle = (np.degrees(np.arctan2(e[:, 1], e[:, 0])).astype(f32) + f32(360.0)) % f32(360.0)
    angle = np.where((e[:, 1] == 0) & (e[:, 0] < 0), f32(180.0), angle)
    out[:, fields["angle"]] = angle
    out[:, fields["score"]] = score
    out[:, fields["contrast"]] = weighted / np.maximum(length, f32(1e-6))
    out[:, fields["atoms"]] = atoms
    out[:, fields["rms"]] = rms
    out[:, fields["polarity"]] = np.where(angle < 180.0, 1.0, -1.0)
    if steps is not None:
        chain_steps = np.stack([steps[:, 0], steps[last, 1]], axis=1).astype(np.int32)
        return out[head].astype(f32), chain_steps[head]
    return out[head].astype(f32)


def keep_scored(seg: np.ndarray, min_score: float) -> np.ndarray:
    """The segments (merged chains, when merging is on) whose score reaches ``min_score``:
    the last filter, after the merge, so that weak pieces can still join a strong chain."""
    return seg[seg[:, FIELDS.index("score")] >= np.float32(min_score)]


# --- the a-contrario validation (pass nfa) --------------------------------------------------------

# A segment is kept when it is unlikely to arise by chance: LSD's number of false alarms (von
# Gioi et al., "LSD: a Line Segment Detector", IPOL 2012), per entry of the final list. The
# statistic is LSD's, not the atoms': the atoms of a run are aligned by construction, and the
# 7×7 gradient correlates neighbouring directions, so counting atoms measured a weaker test
# (docs/HISTORY.md). Along the segment, one sample per pixel of length (m = ⌊length⌋, at the
# centres of m equal steps) on two lines 0.5 px either side of it. Each sample takes the 2×2
# block of pixels nearest it, LSD's gradient of the luma there (com1 = d - a, com2 = b - c,
# gx = com1 + com2, gy = com1 - com2, integer), and is aligned when |g| is above LSD's
# quantisation bound (‖g‖/2 ≥ 2 / sin 22.5°, i.e. gx² + gy² ≥ 110) and its edge direction
# (-gy, gx) lies within one bin either side of the segment's direction p1 → p2 (polarity
# kept: the layer's tolerance, p = 2 / bins of all directions). Three rectangles are tried,
# as LSD tries widths: both lines (n = 2m: an edge that blur spreads over two pixels) and
# either line alone (n = m: a sharp edge, which only the one row of blocks straddling it
# sees; the two lines' blocks lie a pixel apart, so one of them is that row). k aligned of n;
# under the a-contrario model (independent, uniformly distributed directions) P[≥ k of n] =
# B(n, k, p), bounded by Chernoff's relative-entropy bound B ≤ exp(-n·KL(k/n ‖ p)) for k > np
# (exact at k = n; a closed form, so float32 on the GPU needs no log-gamma nor a sum over the
# tail). NFA = N_tests · B with N_tests = W·H·bins·3: one candidate per start pixel and layer
# (the run from a start is fixed by the line segment map, so, unlike LSD's (W·H)^{5/2}
# rectangles, the candidates are not every pair of endpoints and every width), times the
# three rectangles. The best rectangle counts; kept when log10 NFA ≤ logEpsilon.
NFA_OFFSETS = (-0.5, 0.5)  # px across the line: the two sample lines (see nfa_counts)
NFA_WIDTHS = 3  # the rectangles tried per segment: both lines, or either one
NFA_MIN_GRADIENT2 = 110  # gx² + gy² ≥ 4·(2 / sin 22.5°)² = 109.3: LSD's ρ for q = 2 grey levels
# On a clean frame (atoms.frame_noise: the noise is at most σ ≈ 1.2 grey levels) the bound is
# LSD's ρ for q = 1.2, 4·(1.2 / sin 22.5°)² = 39.3: a step of 10 grey levels blurred by σ 1
# gives |g|² ≈ 60 on the block across it, below q = 2's bound but well above this one.
NFA_MIN_GRADIENT2_CLEAN = 40
INV_LN10 = 0.4342944819  # 1 / ln 10, as the shader's constant


def nfa_tolerance(bins: int) -> tuple[np.float32, np.float32]:
    """(p, cos² τ): the share of directions within τ = one bin either side (2 / bins), and the
    squared cosine the alignment test compares with (the uniforms u_p and u_cos2)."""
    return np.float32(2.0 / bins), np.float32(math.cos(2.0 * math.pi / bins) ** 2)


def nfa_log_tests(width: int, height: int, bins: int) -> np.float32:
    """log10 N_tests = log10(W·H·bins·NFA_WIDTHS) (the uniform u_logTests)."""
    return np.float32(math.log10(float(width * height * bins * NFA_WIDTHS)))


def nfa_counts(
    seg: np.ndarray, luma: np.ndarray, bins: int, min_gradient2: int = NFA_MIN_GRADIENT2
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(k on the line at offset -0.5 px, k on the line at +0.5 px, m) per segment, the offsets
    along the normal (-v.y, v.x) of p1 → p2: aligned samples of m = ⌊length⌋ per line (see
    above), in the shader's float32 operation order (nfa.frag's minus, plus). ``min_gradient2``:
    the bound on gx² + gy² (NFA_MIN_GRADIENT2, or NFA_MIN_GRADIENT2_CLEAN on a clean frame)."""
    f32 = np.float32
    h, w = luma.shape
    count = len(seg)
    zeros = np.zeros(count, np.int64)
    if count == 0:
        return zeros, zeros, zeros
    _, cos2 = nfa_tolerance(bins)
    length = seg[:, FIELDS.index("length")].astype(f32)
    e = (seg[:, 2:4] - seg[:, 0:2]).astype(f32)
    v = (e / np.maximum(length, f32(1e-6))[:, None]).astype(f32)
    m = np.maximum(1, np.floor(length).astype(np.int64))
    inv = (f32(0.5) / m.astype(f32)).astype(f32)
    owner = np.repeat(np.arange(count), m)
    step = np.arange(owner.size) - np.repeat(np.cumsum(m) - m, m)
    fr = (2 * step + 1).astype(f32) * inv[owner]
    qx = seg[owner, 0] + e[owner, 0] * fr
    qy = seg[owner, 1] + e[owner, 1] * fr
    lum = luma.astype(np.int32)
    minus, plus = zeros.copy(), zeros.copy()
    for j in NFA_OFFSETS:
        x = np.floor(qx - v[owner, 1] * f32(j)).astype(np.int64)
        y = np.floor(qy + v[owner, 0] * f32(j)).astype(np.int64)
        inside = (x >= 0) & (x < w - 1) & (y >= 0) & (y < h - 1)
        x0, y0 = np.clip(x, 0, max(w - 2, 0)), np.clip(y, 0, max(h - 2, 0))
        x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
        gx, gy = lsd_gradient(lum[y0, x0], lum[y0, x1], lum[y1, x0], lum[y1, x1])
        mag2 = gx * gx + gy * gy
        dot = (-gy).astype(f32) * v[owner, 0] + gx.astype(f32) * v[owner, 1]
        aligned = inside & (mag2 >= min_gradient2) & (dot > 0)
        aligned &= dot * dot >= cos2 * mag2.astype(f32)
        hits = np.bincount(owner[aligned], minlength=count)
        if j < 0:
            minus += hits
        else:
            plus += hits
    return minus, plus, m


def log10_nfa(k: np.ndarray, n: np.ndarray, p: np.float32, log_tests: np.float32) -> np.ndarray:
    """log10 NFA ≤ log10 N_tests - n·KL(k/n ‖ p) / ln 10 (Chernoff), float32 as the shader:
    kl = k ln(k / np) + (n - k) ln((n - k) / (n - np)) for k > np, else 0 (B ≤ 1)."""
    f32 = np.float32
    kf, nf = k.astype(f32), n.astype(f32)
    npf = nf * p
    with np.errstate(divide="ignore", invalid="ignore"):
        head = kf * np.log(kf / npf)
        tail = np.where(kf < nf, (nf - kf) * np.log((nf - kf) / (nf - npf)), f32(0.0))
    kl = np.where(kf > npf, head + tail, f32(0.0)).astype(f32)
    return (log_tests - kl * f32(INV_LN10)).astype(f32)


def segment_log10_nfa(
    seg: np.ndarray, luma: np.ndarray, bins: int, min_gradient2: int = NFA_MIN_GRADIENT2
) -> np.ndarray:
    """Per segment, the best (lowest) log10 NFA of its three rectangles: both lines (2m
    samples: an edge that blur spreads over two pixels), or either line alone (m samples: a
    sharp edge, whose gradient only the one row of blocks straddling it sees)."""
    h, w = luma.shape
    minus, plus, m = nfa_counts(seg, luma, bins, min_gradient2)
    p, _ = nfa_tolerance(bins)
    t = nfa_log_tests(w, h, bins)
    both = log10_nfa(minus + plus, 2 * m, p, t)
    return np.minimum(both, np.minimum(log10_nfa(minus, m, p, t), log10_nfa(plus, m, p, t)))


def keep_valid(
    seg: np.ndarray,
    luma: np.ndarray,
    bins: int,
    log_epsilon: float,
    min_gradient2: int = NFA_MIN_GRADIENT2,
) -> np.ndarray:
    """The segments whose number of false alarms is at most 10^log_epsilon (pass nfa, after
    merge.out, or after linelist when the merge is off), ranked (``rank_segments``)."""
    log_nfa = segment_log10_nfa(seg, luma, bins, min_gradient2)
    valid = log_nfa <= np.float32(log_epsilon)
    return rank_segments(seg[valid], log_nfa[valid])


# --- the rank (pass nfa) -------------------------------------------------------------------------

# The score a reported segment is ranked by: how strong its edge is, how significant, and how
# straight its atoms lie. score = (strength + NFA_RANK_WEIGHT · nfa · contrast / 255) ·
# exp(-(rms / STRAIGHT_RMS)²), with strength = length × contrast / 255 before the extension (a
# merged chain's: the sum over its pieces, as the merge and minScore see it) and nfa = -log10
# NFA of the best rectangle. For one piece that is contrast / 255 · (length + nfa / 2) · weight.
# nfa grows with the aligned samples (about 1.6 per pixel of length on a clean edge, 0.7 at
# high noise or on photos, as noise and texture misalign them), so the half of it added to the
# length credits an edge whose samples all agree over a run of the same length and step that
# noise breaks up. The weight takes a bent run down: the atoms of a straight edge lie within
# their sub-pixel error of the fitted line (rms 0.05-0.2 px on clean scenes, 0.2-0.6 px at high
# noise: weight 0.93-0.53), while a run that follows a corner or a curve has atoms a pixel or
# more off (rms 1.2: weight 0.08), and its ends are not the ground truth's. Measured with the
# twin on the tuning sets (docs/HISTORY.md): nfa in place of the length (nfa · contrast ·
# weight) ranks the photos better still but loses at high noise, the strength alone loses on
# the broadened sets and the photos; this one loses on none.
NFA_RANK_WEIGHT = 0.5
STRAIGHT_RMS = 0.75  # px
INV_STRAIGHT_RMS2 = 1.7777778  # 1 / STRAIGHT_RMS², as the shader's constant


def rank_segments(seg: np.ndarray, log_nfa: np.ndarray) -> np.ndarray:
    """The segments with their fields ``nfa`` = -log10 NFA (``log_nfa``, per segment: the
    value the test judged) and ``score`` = the rank (see above; ``seg``'s score is the
    strength), in nfa.frag's float32 order."""
    f32 = np.float32
    out = seg.astype(f32).copy()
    nfa = (-np.asarray(log_nfa, f32)).astype(f32)
    strength = out[:, FIELDS.index("score")]
    contrast = np.maximum(out[:, FIELDS.index("contrast")], f32(0.0))
    rms = out[:, FIELDS.index("rms")]
    weight = np.exp(-(rms * rms) * f32(INV_STRAIGHT_RMS2)).astype(f32)
    evidence = (f32(NFA_RANK_WEIGHT) * nfa * contrast / f32(255.0)).astype(f32)
    out[:, FIELDS.index("score")] = ((strength + evidence) * weight).astype(f32)
    out[:, FIELDS.index("nfa")] = nfa
    return out
