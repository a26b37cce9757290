"""Stage 6, primitives: the NumPy twin of ``web/lib/primitives.js`` (GPU passes ``quads.*``,
``parallel.*``, ``primitives.*``), one section per kind below.

It consumes a line list (``(N, len(reference.FIELDS))`` float32 records, the GPU's read-back or
``reference.detect``'s) and applies exactly the rules of the GPU passes in ``web/shaders/``
(``quads_*``, ``parallel_*``), vectorised over segments:

- **Quadrilaterals.** Every segment of at least ``minSide`` px writes its id at the pixel of
  its start into a *start map* (one channel per 90° quadrant of its angle, so up to four starts
  share a pixel; where more land on one pixel and channel the highest id wins — the GPU draws
  them as points in list order). One thread per segment then looks at the ±``window`` px around
  its end for segments that start there and turn by ``minAngle``…``maxAngle`` degrees, and
  keeps the two nearest per turning sense (clockwise / counter-clockwise on screen; ties: the
  lower id). A second thread per segment follows those candidates for three steps (2³ chains
  per sense) and keeps the chains that come back to it; it reports a chain only when it is the
  chain's lowest segment index, so every quadrilateral is reported once, from one thread. The
  best chain per sense is the one with the highest summed score (ties: the first in (a, b, c)
  order). Corners are the intersections of the four fitted lines, clockwise on screen from the
  top-left-most (smallest x + y). Given the luma (the GPU always has it), a segment through
  which no chain of four closes reports an open chain of three sides instead, closed where the
  luma shows the fourth side's edge (:func:`closing_side`); their fourth side is -1. The quads
  request lists them after the chains of four.
- **Quads by crossings** (``crossReach`` > 0, the quads request only): per segment and sense
  the ``CROSS_SLOTS`` crossings nearest its start with turning segments that reach the
  crossing within ``crossReach`` px and run on ``minSide`` past it (:func:`crossing_lists`),
  and chains over (segment, crossing) (:func:`crossing_chains`), listed after the end-to-start
  quads; :func:`drop_duplicates` removes the same cell found twice.
- **Parallel pairs.** Every segment of at least ``minParallelLength`` px is drawn into a
  *coverage map* (a point per step of its major axis, highest id wins). One thread per segment
  casts 8 rays along its normal on each side, up to ``maxDistance`` px; a ray stops at the
  first segment it meets whose direction is within ``parallelAngle`` of its own or of the
  opposite. The segment met by most rays (ties: lower id) is that side's partner if its
  midpoint lies ``minDistance``…``maxDistance`` px from the line and the two overlap along it
  by at least ``minOverlap`` of the shorter one. Pairs are mutual partners, reported once from
  the lower index.

Decisions are integer pixel lookups and comparisons of float32 values computed in the GPU's
operation order; the tests compare ids exactly and geometry within ``CORNER_TOLERANCE``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .options import PRIMITIVE_DEFAULTS as PRIMITIVE_DEFAULTS  # re-exported for callers
from .options import PRIMITIVE_LIMITS as PRIMITIVE_LIMITS
from .options import validate_primitive_options as validate_primitive_options
from .reference import FIELDS
from .reference.line_list import sample_bilinear

F32 = np.float32

PRIMITIVE_KINDS = ("quads", "parallel")

RAYS = 8  # per side of a segment, at fractions (k + 0.5) / RAYS of its length
CANDIDATES = 2  # successors kept per end and turning sense
CORNER_TOLERANCE = 1e-2  # px: GPU vs reference (float32 both; the GPU may fuse multiply-adds)


def validate_kinds(kinds: Any) -> list[str]:
    if isinstance(kinds, str) or not all(isinstance(k, str) for k in kinds):
        raise ValueError(f"primitives must be a list of names, got {kinds!r}")
    for kind in kinds:
        if kind not in PRIMITIVE_KINDS:
            raise ValueError(f'unknown primitive "{kind}" (known: {", ".join(PRIMITIVE_KINDS)})')
    return [k for k in PRIMITIVE_KINDS if k in kinds]


@dataclass
class Quads:
    """Quadrilaterals: ``corners`` (Q, 4, 2) clockwise on screen from the top-left-most,
    ``segments`` (Q, 4) the line-list indices of the sides in chain order from the lowest,
    ``sense`` (Q,) 0 when the chain turns clockwise (a dark quad on a bright ground), 1 when it
    turns counter-clockwise, ``score`` (Q,) the summed scores of the four sides."""

    corners: np.ndarray
    segments: np.ndarray
    sense: np.ndarray
    score: np.ndarray

    def __len__(self) -> int:
        return len(self.score)


@dataclass
class Parallels:
    """Parallel pairs: ``segments`` (P, 2) line-list indices (lower first), ``opposite`` (P,)
    True when they point opposite ways (the two sides of a bar), ``distance`` (P,) px from the
    first's line to the second's midpoint, ``overlap`` (P,) fraction of the shorter one."""

    segments: np.ndarray
    opposite: np.ndarray
    distance: np.ndarray
    overlap: np.ndarray

    def __len__(self) -> int:
        return len(self.distance)


def _columns(seg: np.ndarray) -> dict[str, np.ndarray]:
    seg = np.asarray(seg, F32).reshape(-1, len(FIELDS))
    return {name: seg[:, i] for i, name in enumerate(FIELDS)}


def _rounded(x: np.ndarray) -> np.ndarray:
    """The pixel holding a point: floor(x + 0.5), as the shaders compute it."""
    return np.floor(x.astype(F32) + F32(0.5)).astype(np.int64)


def _wrap180(d: np.ndarray) -> np.ndarray:
    d = d.astype(F32)
    d = np.where(d > F32(180.0), d - F32(360.0), d)
    return np.where(d <= F32(-180.0), d + F32(360.0), d)


# --- quads: primitives.map (start map), quads.next, quads.close, pyramid, quads.out ------------


def start_map(seg: np.ndarray, width: int, height: int, min_side: float) -> np.ndarray:
    """(4, H, W) int: per quadrant of the angle, the highest id starting at each pixel, or -1."""
    c = _columns(seg)
    n = len(c["x1"])
    out = np.full((4, height, width), -1, np.int64)
    ids = np.arange(n)
    x, y = _rounded(c["x1"]), _rounded(c["y1"])
    quadrant = np.clip(np.floor(c["angle"] / F32(90.0)).astype(np.int64), 0, 3)
    ok = (c["length"] >= F32(min_side)) & (x >= 0) & (x < width) & (y >= 0) & (y < height)
    np.maximum.at(out, (quadrant[ok], y[ok], x[ok]), ids[ok])
    return out


def successors(seg: np.ndarray, starts: np.ndarray, opts: dict[str, Any]) -> np.ndarray:
    """(N, 2, CANDIDATES) int: per turning sense the nearest segments starting at each end."""
    c = _columns(seg)
    n = len(c["x1"])
    _, height, width = starts.shape
    w = opts["window"]
    dy, dx = np.mgrid[-w : w + 1, -w : w + 1]
    dx, dy = dx.ravel(), dy.ravel()
    ex, ey = _rounded(c["x2"]), _rounded(c["y2"])
    px = ex[:, None] + dx[None, :]
    py = ey[:, None] + dy[None, :]
    inside = (px >= 0) & (px < width) & (py >= 0) & (py < height)
    cand = starts[:, np.clip(py, 0, height - 1), np.clip(px, 0, width - 1)]  # (4, N, K)
    cand = np.where(inside[None], cand, -1).transpose(1, 2, 0).reshape(n, -1)
    dist2 = np.repeat(dx * dx + dy * dy, 4)[None, :]
    ids = np.arange(n)
    j = np.maximum(cand, 0)
    turn = _wrap180(c["angle"][j] - c["angle"][:, None])
    lo, hi = F32(opts["minAngle"]), F32(opts["maxAngle"])
    valid = (cand >= 0) & (cand != ids[:, None]) & (c["length"][:, None] >= F32(opts["minSide"]))
    key = dist2 * 65536 + cand
    big = np.int64(1) << 40
    out = np.full((n, 2, CANDIDATES), -1, np.int64)
    for sense, t in enumerate((turn, -turn)):
        k = np.where(valid & (t >= lo) & (t <= hi), key, big)
        best = np.sort(k, axis=1)[:, :CANDIDATES]
        out[:, sense, :] = np.where(best < big, best % 65536, -1)
    return out


def _intersect(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Intersections of the lines through segments a and b ((..., 4) x1 y1 x2 y2), float32."""
    a, b = a.astype(F32), b.astype(F32)
    dax, day = a[..., 2] - a[..., 0], a[..., 3] - a[..., 1]
    dbx, dby = b[..., 2] - b[..., 0], b[..., 3] - b[..., 1]
    cross = dax * dby - day * dbx
    wx, wy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    t = (wx * dby - wy * dbx) / cross
    return np.stack([a[..., 0] + dax * t, a[..., 1] + day * t], axis=-1)


def canonical_corners(corners: np.ndarray, sense: np.ndarray) -> np.ndarray:
    """Chain-order corners (Q, 4, 2) → clockwise on screen, from the smallest x + y (first on
    ties)."""
    corners = np.asarray(corners, F32)
    rev = corners[:, [0, 3, 2, 1]]
    cw = np.where((np.asarray(sense) == 1)[:, None, None], rev, corners)
    first = np.argmin(cw[..., 0] + cw[..., 1], axis=1)
    order = (first[:, None] + np.arange(4)[None, :]) % 4
    return np.take_along_axis(cw, order[..., None], axis=1)


def _angle(vx: np.ndarray, vy: np.ndarray) -> np.ndarray:
    """Direction in degrees [0, 360), as linelist.frag computes a segment's angle."""
    a = (np.degrees(np.arctan2(vy, vx)).astype(F32) + F32(360.0)) % F32(360.0)
    return np.where((vy == 0) & (vx < 0), F32(180.0), a).astype(F32)


def closing_side(
    seg: np.ndarray,
    luma: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    k: np.ndarray,
    sense: int,
    opts: dict[str, Any],
) -> np.ndarray:
    """Whether the side from k's end to i's start closes the open chain i → j → k: at least
    ``minSide`` long, turning from k and into i by ``minAngle``…``maxAngle`` in the chain's
    sense (so the four sides are convex), and an edge along it in the luma: its strength (see
    :func:`fit_closing_side`) at least half the mean contrast of the three sides."""
    c = _columns(seg)
    px, py = c["x2"][k], c["y2"][k]
    vx, vy = c["x1"][i] - px, c["y1"][i] - py
    length = np.sqrt(vx * vx + vy * vy)
    angle = _angle(vx, vy)
    sign = F32(1.0) if sense == 0 else F32(-1.0)
    t1 = sign * _wrap180(angle - c["angle"][k])
    t2 = sign * _wrap180(c["angle"][i] - angle)
    lo, hi = F32(opts["minAngle"]), F32(opts["maxAngle"])
    ok = (length >= F32(opts["minSide"])) & (t1 >= lo) & (t1 <= hi) & (t2 >= lo) & (t2 <= hi)
    _, strength = fit_closing_side(luma, np.stack([px, py, c["x1"][i], c["y1"][i]], axis=1))
    theirs = ((c["contrast"][i] + c["contrast"][j]) + c["contrast"][k]) / F32(3.0)
    return ok & (strength >= F32(0.5) * theirs)


FIT_SAMPLES = 16  # profiles across an open chain's closing side
# (reach px either side, step px between a profile's luma samples) per fit: the first about
# the line from the ends (its strength is the closing evidence), the second, narrower, about
# the first's line, where the neighbouring edges weigh less
FIT_PASSES = ((3.0, 0.5), (2.0, 0.25))


def fit_closing_side(
    luma: np.ndarray, ends: np.ndarray, reach: float = 3.0, step: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """The closing side (Q, 4) x1 y1 x2 y2 of open chains, moved onto the edge the luma shows,
    and the edge's strength (Q,): the mean over the profiles of their summed rises.

    k's and i's refined ends stop short of a blurred corner, so the line through them lies off
    the true side by up to a pixel or so. Across it, at ``FIT_SAMPLES`` points, a profile of the
    luma every ``step`` px over ±``reach`` px: the edge is the centroid of the profile's
    rising differences (dark to bright toward the side's left, where every segment has its
    bright side; the falling ones are the quiet zone's and the code's edges). A weighted
    straight-line fit of those offsets against the position along the side gives the line.
    The quads take the fits of ``FIT_PASSES``, each about the last one's line."""
    ends = np.asarray(ends, F32)
    px, py = ends[:, 0], ends[:, 1]
    vx, vy = ends[:, 2] - px, ends[:, 3] - py
    length = np.maximum(np.sqrt(vx * vx + vy * vy), F32(1e-6))
    nx, ny = vy / length, -(vx / length)
    steps = round(2 * reach / step)
    sw = np.zeros(len(px), F32)
    st = np.zeros(len(px), F32)
    so = np.zeros(len(px), F32)
    stt = np.zeros(len(px), F32)
    sto = np.zeros(len(px), F32)
    for s in range(FIT_SAMPLES):  # the shader's loop and sum order
        f = (F32(s) + F32(0.5)) / F32(FIT_SAMPLES)
        qx, qy = px + vx * f, py + vy * f
        prev = None
        w = np.zeros(len(px), F32)
        wo = np.zeros(len(px), F32)
        for m in range(steps + 1):
            o = F32(-reach) + F32(step) * F32(m)
            value = sample_bilinear(luma, qx + nx * o, qy + ny * o)
            if prev is not None:
                rise = np.maximum(value - prev, F32(0.0))
                w = w + rise
                wo = wo + rise * (o - F32(step * 0.5))
            prev = value
        offset = wo / np.maximum(w, F32(1e-6))
        sw = sw + w
        st = st + w * f
        so = so + w * offset
        stt = stt + w * (f * f)
        sto = sto + w * (f * offset)
    det = sw * stt - st * st
    ok = (det > F32(1e-6) * sw * sw) & (sw > F32(0.0))
    safe = np.where(ok, det, F32(1.0))
    b = np.where(ok, (sw * sto - st * so) / safe, F32(0.0))
    a = np.where(ok, (so - b * st) / np.maximum(sw, F32(1e-6)), F32(0.0))
    e = a + b
    line = np.stack([px + nx * a, py + ny * a, px + vx + nx * e, py + vy + ny * e], axis=1)
    return line, sw / F32(FIT_SAMPLES)


def find_quads(
    seg: np.ndarray,
    width: int,
    height: int,
    options: dict[str, Any] | None = None,
    luma: np.ndarray | None = None,
    marker_search: bool = False,
) -> Quads:
    """The quadrilaterals of a line list (see the module docstring for the rules). Given the
    frame's ``luma`` (the GPU always has it), a segment through which no chain of four closes
    in a sense reports its best open chain of three whose closing side passes
    :func:`closing_side` instead; its fourth side is -1. The quads request (not
    ``marker_search``) lists the open chains after the chains of four and then the crossing
    chains, and drops the same quad found twice (:func:`drop_duplicates`); the marker search
    keeps every chain in side order (its decode tells markers apart) and has no crossings."""
    opts = validate_primitive_options(options)
    c = _columns(seg)
    n = len(c["x1"])
    empty = Quads(
        np.zeros((0, 4, 2), F32),
        np.zeros((0, 4), np.int64),
        np.zeros(0, np.int64),
        np.zeros(0, F32),
    )
    if n == 0:
        return empty
    nxt = successors(seg, start_map(seg, width, height, opts["minSide"]), opts)
    ids = np.arange(n)
    score = c["score"]
    found = []
    for sense in (0, 1):
        s = nxt[:, sense, :]  # (N, 2)
        best_score = np.full(n, -np.inf, F32)
        best = np.full((n, 3), -1, np.int64)
        any_closed = np.zeros(n, bool)
        for a in range(CANDIDATES):
            j = s[:, a]
            for b in range(CANDIDATES):
                k = np.where(j >= 0, s[np.maximum(j, 0), b], -1)
                for cc in range(CANDIDATES):
                    l_ = np.where(k >= 0, s[np.maximum(k, 0), cc], -1)
                    lq = np.maximum(l_, 0)
                    closed = (s[lq] == ids[:, None]).any(axis=1)
                    distinct = (
                        (j >= 0) & (k >= 0) & (l_ >= 0) & (j != ids) & (k != ids) & (l_ != ids)
                    )
                    distinct &= (j != k) & (k != l_) & (l_ != j)
                    any_closed |= distinct & closed
                    ok = distinct & (j > ids) & (k > ids) & (l_ > ids) & closed
                    jq, kq = np.maximum(j, 0), np.maximum(k, 0)
                    total = ((score + score[jq]) + score[kq]) + score[lq]
                    better = ok & (total > best_score)
                    best_score = np.where(better, total, best_score)
                    best[better] = np.stack([j, k, l_], axis=1)[better]
        if luma is not None:
            # open chains i → j → k, only where no chain of four closes through i at all (a
            # closed quad is reported from its lowest side; its other sides stay silent)
            open_score = np.full(n, -np.inf, F32)
            open_best = np.full((n, 2), -1, np.int64)
            for a in range(CANDIDATES):
                j = s[:, a]
                for b in range(CANDIDATES):
                    k = np.where(j >= 0, s[np.maximum(j, 0), b], -1)
                    jq, kq = np.maximum(j, 0), np.maximum(k, 0)
                    ok = (j >= 0) & (k >= 0) & (j != ids) & (k != ids) & (k != j)
                    ok &= closing_side(seg, luma, ids, jq, kq, sense, opts)
                    ok &= ~any_closed & (best[:, 0] < 0)
                    total = (score + score[jq]) + score[kq]
                    better = ok & (total > open_score)
                    open_score = np.where(better, total, open_score)
                    open_best[better] = np.stack([j, k], axis=1)[better]
            has_open = open_best[:, 0] >= 0
            best[has_open] = np.concatenate(
                [open_best[has_open], np.full((int(has_open.sum()), 1), -1)], axis=1
            )
            best_score = np.where(has_open, open_score, best_score)
        has = best[:, 0] >= 0
        for i in ids[has]:
            found.append((i, sense, best[i], best_score[i]))
    found.sort(key=lambda f: (f[0], f[1]))
    found = found[: opts["maxQuads"]]  # the GPU keeps the first in its pyramid order instead
    first = len(found)  # the quads every quad after them is checked against (drop_duplicates)
    crossed = []
    if not marker_search:
        # the open chains after the chains of four: a quad whose four sides are all in the list
        # but do not link (a side a pixel past the window) gives an open chain from two of them
        found.sort(key=lambda f: f[2][2] < 0)  # stable: side order within each part
        first = sum(f[2][2] >= 0 for f in found)
        if opts["crossReach"] > 0:
            crossed = crossing_chains(seg, opts)[: opts["maxQuads"]]
            found += [(f[0], f[1], np.array(f[3][1:]), F32(0.0)) for f in crossed]
    if not found:
        return empty
    chain = np.array([[f[0], *f[2]] for f in found], np.int64)
    sense_arr = np.array([f[1] for f in found], np.int64)
    lines = np.stack([c["x1"], c["y1"], c["x2"], c["y2"]], axis=1)[np.maximum(chain, 0)]
    open_ = chain[:, 3] < 0
    if open_.any():  # the closing side of an open chain: k's end → i's start
        ends = np.stack(
            [lines[open_, 2, 2], lines[open_, 2, 3], lines[open_, 0, 0], lines[open_, 0, 1]], 1
        )
        for reach, step in FIT_PASSES:
            ends = fit_closing_side(luma, ends, reach, step)[0]
        lines[open_, 3] = ends
    corners = _intersect(lines, np.roll(lines, -1, axis=1))  # c_m = side m ∩ side m+1
    corners = canonical_corners(corners, sense_arr)
    scores = c["score"][chain]
    score = ((scores[:, 0] + scores[:, 1]) + scores[:, 2]) + np.where(open_, 0, scores[:, 3])
    keep = drop_duplicates(corners, first)[: opts["maxQuads"]]
    return Quads(
        corners=corners[keep], segments=chain[keep], sense=sense_arr[keep], score=score[keep]
    )


DUPLICATE = F32(0.25)  # of the kept quad's shortest side: corners this close are the same quad


def drop_duplicates(corners: np.ndarray, first: int) -> np.ndarray:
    """Indices of the quads kept, in order: the first ``first`` (the chains of four) all, each
    later one (an open chain, a crossing chain) unless every corner lies within ``DUPLICATE`` ×
    the shortest side of a quad kept before it (in x and in y), corner m against that quad's
    corner m + r for one r of 0…3: the same cell found by the other edges of its grid lines
    (the other sense) or by the end-to-start search, the same quad's open chain found from two
    of its sides. The rotation: both lists run clockwise from the smallest x + y, and a corner
    a few px off (an open chain's fitted one) can move which corner that is. web/lib/
    primitives.js's read() applies the same rule to the read-back lists."""
    corners = np.asarray(corners, F32)
    sides = np.sqrt((((np.roll(corners, -1, axis=1) - corners) ** 2).sum(-1)).astype(F32))
    reach = DUPLICATE * sides.min(axis=1)
    kept: list[int] = list(range(first))
    for q in range(first, len(corners)):
        prev = np.asarray(kept, np.int64)
        near = np.zeros(len(prev), bool)
        for r in range(4):
            turned = np.roll(corners[prev], -r, axis=1)
            near |= (np.abs(turned - corners[q]) <= reach[prev, None, None]).all(axis=(1, 2))
        if not near.any():
            kept.append(q)
    return np.asarray(kept, np.int64)


# --- quads by crossings: quads.cross (crossing lists), quads.crosschain, quads.out ------------

CROSS_SLOTS = 8  # crossings kept per segment and turning sense, nearest its start first


def crossing_lists(seg: np.ndarray, opts: dict[str, Any]) -> np.ndarray:
    """(N, 2, CROSS_SLOTS, 3) float32 (k, t along the segment, t along k; k = -1: none)."""
    c = _columns(seg)
    n = len(c["x1"])
    r, side = F32(opts["crossReach"]), F32(opts["minSide"])
    x1, y1, x2, y2 = c["x1"], c["y1"], c["x2"], c["y2"]
    length = c["length"]
    djx, djy = (x2 - x1)[:, None], (y2 - y1)[:, None]
    dkx, dky = (x2 - x1)[None, :], (y2 - y1)[None, :]
    wx, wy = x1[None, :] - x1[:, None], y1[None, :] - y1[:, None]
    cross = djx * dky - djy * dkx
    with np.errstate(all="ignore"):
        tj = (wx * dky - wy * dkx) / cross * length[:, None]
        tk = (wx * djy - wy * djx) / cross * length[None, :]
    turn = _wrap180(c["angle"][None, :] - c["angle"][:, None])
    long_ = length >= side
    ok = long_[:, None] & long_[None, :] & (cross != F32(0.0))
    ok &= (tj >= -r) & (tj <= length[:, None] + r)
    ok &= (tk >= -r) & (tk <= (length[None, :] + r) - side)
    ok &= ~np.eye(n, dtype=bool)
    lo, hi = F32(opts["minAngle"]), F32(opts["maxAngle"])
    out = np.full((n, 2, CROSS_SLOTS, 3), -1, F32)
    ks = np.arange(n)
    for sense, t in enumerate((turn, -turn)):
        good = ok & (t >= lo) & (t <= hi)
        for j in range(n):
            kk = ks[good[j]]
            order = np.lexsort((kk, tj[j, kk]))[:CROSS_SLOTS]
            kk = kk[order]
            out[j, sense, : len(kk)] = np.stack([kk.astype(F32), tj[j, kk], tk[j, kk]], 1)
    return out


def _next_crossing(lists: np.ndarray, j: int, sense: int, t0: F32, side: F32) -> int:
    """The first slot of j's list at least ``side`` px past t0 along j, or -1."""
    row = lists[j, sense]
    hit = (row[:, 0] >= 0) & (row[:, 1] >= t0 + side)
    return int(np.argmax(hit)) if hit.any() else -1


def crossing_chains(seg: np.ndarray, opts: dict[str, Any]) -> list[tuple[int, int, int, list]]:
    """(i, sense, slot, [i, j, k, l]) per closed chain over crossings, reported by its lowest."""
    lists = crossing_lists(seg, opts)
    n = len(lists)
    side = F32(opts["minSide"])
    found = []
    for i in range(n):
        for sense in (0, 1):
            for a in range(CROSS_SLOTS):
                if lists[i, sense, a, 0] < 0:
                    break
                chain = [i]
                cur, t0 = int(lists[i, sense, a, 0]), lists[i, sense, a, 2]
                ok = True
                for _ in range(3):
                    m = _next_crossing(lists, cur, sense, t0, side)
                    if m < 0:
                        ok = False
                        break
                    chain.append(cur)
                    cur, t0 = int(lists[cur, sense, m, 0]), lists[cur, sense, m, 2]
                if not ok or cur != i or len(set(chain)) < 4 or min(chain) != i:
                    continue
                if _next_crossing(lists, i, sense, t0, side) != a:
                    continue
                found.append((i, sense, a, chain))
    return found


# --- parallel: primitives.map (coverage map), parallel.partner, parallel.mutual, parallel.out --


def coverage_map(seg: np.ndarray, width: int, height: int, min_length: float) -> np.ndarray:
    """(H, W) int: the highest id of the segments drawn through each pixel, or -1."""
    c = _columns(seg)
    out = np.full((height, width), -1, np.int64)
    for i in np.flatnonzero(c["length"] >= F32(min_length)):
        x1, y1 = c["x1"][i], c["y1"][i]
        dx, dy = c["x2"][i] - x1, c["y2"][i] - y1
        steps = int(np.ceil(max(abs(dx), abs(dy))))
        f = np.arange(steps + 1, dtype=F32) / F32(max(steps, 1))
        x, y = _rounded(x1 + dx * f), _rounded(y1 + dy * f)
        ok = (x >= 0) & (x < width) & (y >= 0) & (y < height)
        out[y[ok], x[ok]] = np.maximum(out[y[ok], x[ok]], i)
    return out


def _geometry(c: dict[str, np.ndarray]) -> tuple[np.ndarray, ...]:
    dx, dy = c["x2"] - c["x1"], c["y2"] - c["y1"]
    norm = np.sqrt(dx * dx + dy * dy)
    inv = np.maximum(norm, F32(1e-6))
    return dx, dy, norm, dx / inv, dy / inv


def _parallel_dev(ai: np.ndarray, aj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    delta = np.abs(aj.astype(F32) - ai.astype(F32))
    delta = np.where(delta > F32(180.0), F32(360.0) - delta, delta)
    opposite = delta > F32(90.0)
    return np.where(opposite, F32(180.0) - delta, delta), opposite


def partners(seg: np.ndarray, cover: np.ndarray, opts: dict[str, Any]) -> np.ndarray:
    """(N, 2) int: each segment's partner on the +normal and the -normal side, or -1."""
    c = _columns(seg)
    n = len(c["x1"])
    height, width = cover.shape
    dx, dy, norm, ux, uy = _geometry(c)
    nx, ny = -uy, ux
    frac = ((np.arange(RAYS, dtype=F32) + F32(0.5)) / F32(RAYS))[None, :]
    mx = c["x1"][:, None] + dx[:, None] * frac  # (N, RAYS)
    my = c["y1"][:, None] + dy[:, None] * frac
    reach = np.arange(1, opts["maxDistance"] + 1, dtype=F32)
    ids = np.arange(n)
    valid_i = c["length"] >= F32(opts["minParallelLength"])
    out = np.full((n, 2), -1, np.int64)
    for side, sign in enumerate((F32(1.0), F32(-1.0))):
        step = sign * reach  # (R,)
        px = _rounded(mx[..., None] + nx[:, None, None] * step)
        py = _rounded(my[..., None] + ny[:, None, None] * step)
        inside = (px >= 0) & (px < width) & (py >= 0) & (py < height)
        hit = np.where(inside, cover[np.clip(py, 0, height - 1), np.clip(px, 0, width - 1)], -1)
        dev, _ = _parallel_dev(c["angle"][:, None, None], c["angle"][np.maximum(hit, 0)])
        good = (hit >= 0) & (hit != ids[:, None, None]) & (dev <= F32(opts["parallelAngle"]))
        # GLSL walks r = 1..maxDistance and stops at the first good hit; leaving the image ends it
        stopped = np.cumsum(~inside, axis=2) > 0
        good &= ~stopped
        first = np.argmax(good, axis=2)
        ray = np.where(good.any(axis=2), np.take_along_axis(hit, first[..., None], 2)[..., 0], -1)
        counts = (ray[:, :, None] == ray[:, None, :]).sum(axis=2)
        key = np.where(ray >= 0, counts * 131072 - ray, -1)
        pick = np.take_along_axis(ray, np.argmax(key, axis=1)[:, None], 1)[:, 0]
        j = np.maximum(pick, 0)
        # distance and overlap along i's line
        mid_x = (c["x1"][j] + c["x2"][j]) * F32(0.5)
        mid_y = (c["y1"][j] + c["y2"][j]) * F32(0.5)
        distance = np.abs(nx * (mid_x - c["x1"]) + ny * (mid_y - c["y1"]))
        s1 = ux * (c["x1"][j] - c["x1"]) + uy * (c["y1"][j] - c["y1"])
        s2 = ux * (c["x2"][j] - c["x1"]) + uy * (c["y2"][j] - c["y1"])
        lo = np.maximum(F32(0.0), np.minimum(s1, s2))
        hi = np.minimum(norm, np.maximum(s1, s2))
        overlap = np.maximum(F32(0.0), hi - lo) / np.maximum(np.minimum(norm, norm[j]), F32(1e-6))
        ok = (
            valid_i
            & (pick >= 0)
            & (distance >= F32(opts["minDistance"]))
            & (distance <= F32(opts["maxDistance"]))
            & (overlap >= F32(opts["minOverlap"]))
        )
        out[:, side] = np.where(ok, pick, -1)
    return out


def pair_geometry(seg: np.ndarray, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, ...]:
    """(distance, overlap, opposite) of pairs (i, j), measured along i's line."""
    c = _columns(seg)
    _, _, norm, ux, uy = _geometry(c)
    nx, ny = -uy[i], ux[i]
    mid_x = (c["x1"][j] + c["x2"][j]) * F32(0.5)
    mid_y = (c["y1"][j] + c["y2"][j]) * F32(0.5)
    distance = np.abs(nx * (mid_x - c["x1"][i]) + ny * (mid_y - c["y1"][i]))
    s1 = ux[i] * (c["x1"][j] - c["x1"][i]) + uy[i] * (c["y1"][j] - c["y1"][i])
    s2 = ux[i] * (c["x2"][j] - c["x1"][i]) + uy[i] * (c["y2"][j] - c["y1"][i])
    lo = np.maximum(F32(0.0), np.minimum(s1, s2))
    hi = np.minimum(norm[i], np.maximum(s1, s2))
    overlap = np.maximum(F32(0.0), hi - lo) / np.maximum(np.minimum(norm[i], norm[j]), F32(1e-6))
    _, opposite = _parallel_dev(c["angle"][i], c["angle"][j])
    return distance, overlap, opposite


def find_parallel(
    seg: np.ndarray, width: int, height: int, options: dict[str, Any] | None = None
) -> Parallels:
    """The parallel pairs of a line list (see the module docstring for the rules)."""
    opts = validate_primitive_options(options)
    n = len(np.asarray(seg).reshape(-1, len(FIELDS)))
    if n == 0:
        z = np.zeros(0, F32)
        return Parallels(np.zeros((0, 2), np.int64), np.zeros(0, bool), z, z)
    cover = coverage_map(seg, width, height, opts["minParallelLength"])
    part = partners(seg, cover, opts)
    ids = np.arange(n)
    pairs = []
    for side in (0, 1):
        j = part[:, side]
        jq = np.maximum(j, 0)
        mutual = (j > ids) & ((part[jq, 0] == ids) | (part[jq, 1] == ids))
        pairs.extend((i, side, j[i]) for i in ids[mutual])
    pairs = sorted(pairs)[: opts["maxParallel"]]
    if not pairs:
        z = np.zeros(0, F32)
        return Parallels(np.zeros((0, 2), np.int64), np.zeros(0, bool), z, z)
    pi = np.array([p[0] for p in pairs], np.int64)
    pj = np.array([p[2] for p in pairs], np.int64)
    distance, overlap, opposite = pair_geometry(seg, pi, pj)
    return Parallels(np.stack([pi, pj], axis=1), opposite, distance, overlap)


# --- the stage: the kinds asked for, on one line list ---------------------------------------


def detect_primitives(
    seg: np.ndarray,
    width: int,
    height: int,
    kinds: Any = PRIMITIVE_KINDS,
    options: dict[str, Any] | None = None,
    luma: np.ndarray | None = None,
) -> dict[str, Any]:
    """``{"quads": Quads, "parallel": Parallels}`` for the kinds asked for. The GPU's quads
    are these given the frame's ``luma`` (``reference.luminance``: open chains of three)."""
    out: dict[str, Any] = {}
    for kind in validate_kinds(kinds):
        if kind == "quads":
            out[kind] = find_quads(seg, width, height, options, luma)
        else:
            out[kind] = find_parallel(seg, width, height, options)
    return out
