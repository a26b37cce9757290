"""Stage 3, segment-map: the line segment map, one layer per angle bin, each atom linked to its
successor along the layer, with the fill-in bridging ``gap`` missing atoms (GPU passes
``pyramid``, ``gather``, ``blocks``, ``rank``, ``link``, ``corner``).

The GPU first compacts the atoms into a node list (the HistoPyramid over the atom mask, then
gather, blocks and rank build the pixel → node map) so that every later pass runs over atoms
only; the twin works in image space, where that compaction is the identity. What both compute
is ``link`` (the first forward offset of the layer that holds an atom of the layer), the cut of
the links at corners (``cut_corners``) and the one-predecessor rule that keeps runs from
branching (``predecessor``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .atoms import Atoms
from .common import in_layer, layer_offsets, slot_in, slot_layer


def first_offset(
    at: Atoms, bins: int, gap: int, sign: int, accept: Callable[..., np.ndarray]
) -> np.ndarray:
    """HxWx2 int32 code per atom and slot: the first offset o of the slot's layer, in the
    layer's order, whose neighbour p + sign·o lies inside the image and passes
    ``accept(x, y, layer, i)`` (0 none, i+1 = offset i). Both the successor (link) and the
    predecessor are such a search, as in link.frag and predecessor.glsl."""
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


# Corners (cut_corners): a run is cut where its atoms' direction has turned by more than
# atan(CORNER_TAN / 1024) = 15° from an atom to the atoms CORNER_NEAR and CORNER_FAR links
# ahead, those two agreeing with each other within atan(CORNER_AGREE / 1024) = 5°, on edges of
# at least 3× the threshold (2× on a clean frame, Atoms.strong).
# Why 8 links, not 4: the kernel and the 3×3 window of the direction round a corner over
# about their width (±2 px with the 5×5, ±4 px with the 7×7), and a node and the node 4 links
# on both lie inside that zone for every node near the corner, so the turn between them is a
# fraction of the corner's; a 22° turn went uncut on the 7×7. 8 links on reaches past the zone
# from a node before it; CORNER_FAR, 4 further, says the far side is straight.
CORNER_NEAR = 8
CORNER_FAR = 12
CORNER_TAN = 274  # round(1024 · tan 15°)
CORNER_AGREE = 90  # round(1024 · tan 5°)


def _turn(d1: np.ndarray, d2: np.ndarray, tan: int) -> np.ndarray:
    """Whether direction d2 has turned from d1 by more than atan(tan / 1024): exact integers,
    dot ≤ 0 or |cross| · 1024 > dot · tan (components < 2^7: inside int32 on the GPU)."""
    dot = d1[..., 0] * d2[..., 0] + d1[..., 1] * d2[..., 1]
    cross = np.abs(d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0])
    return (dot <= 0) | (cross * 1024 > dot * tan)


def cut_corners(at: Atoms, succ: np.ndarray, bins: int, gap: int) -> np.ndarray:
    """``succ`` with the links of the atoms at a corner removed (GPU pass ``corner``).

    Layer k holds bins k and k + 1 (45° at 16 bins), so a run would follow a turn of up to
    about 45° and its fit would span two sides. Per atom and slot, the layer's raw links (none
    cut yet, so no atom's result depends on another's) are followed CORNER_NEAR and CORNER_FAR
    links ahead. The link is removed — the run ends at this atom and its successor starts the
    next — where the chain reaches that far, the direction (``Atoms.direction``) at both
    look-aheads has turned from this atom's by more than 15°, the two agree within 5° (the far
    side is straight), and the edge is strong (``Atoms.strong``). A look-ahead only sees
    forward, so at a corner rounded by the kernel every atom whose look-aheads lie past the
    turn is cut: the few atoms of the rounded corner fall out as runs too short to report, and
    the end refinement and extension (line_list) walk the ends back to the corner. The last
    two conditions keep noise, which makes an edge's direction wander by more than 15° where
    it is weak (a step under 3× the threshold) or crowded by a parallel edge, from cutting
    straight edges: a wandering direction does not agree with itself 4 atoms on. Exact
    integer tests."""
    if at.direction is None or at.strong is None:
        return succ
    offsets = layer_offsets(bins, gap)
    h, w = at.bin.shape
    yy, xx = np.mgrid[0:h, 0:w]
    out = succ.copy()
    d = at.direction.astype(np.int64)
    for slot in (0, 1):
        layer = slot_layer(at.bin, slot, bins)
        x, y = xx.copy(), yy.copy()
        code = succ[..., slot].copy()
        alive = (at.bin >= 0) & (code > 0)  # the chain reaches this far
        cut = alive & at.strong
        near = d
        for i in range(1, CORNER_FAR + 1):
            o = offsets[layer, np.maximum(code - 1, 0)]
            x = np.where(alive, x + o[..., 0], x)
            y = np.where(alive, y + o[..., 1], y)
            if i == CORNER_NEAR:
                near = d[y, x]
                cut &= _turn(d, near, CORNER_TAN)
            if i < CORNER_FAR:
                code = np.where(alive, succ[y, x, slot_in(at.bin[y, x], layer)], 0)
                alive &= code > 0
        far = d[y, x]
        cut &= _turn(d, far, CORNER_TAN) & ~_turn(near, far, CORNER_AGREE)
        out[..., slot] = np.where(cut & alive, 0, succ[..., slot])
    return out


def predecessor(at: Atoms, succ: np.ndarray, bins: int, gap: int) -> np.ndarray:
    """One predecessor per atom: the first atom, in the layer's order of offsets, whose
    successor it is, so runs never branch or merge (predecessor.glsl's firstPredecessor, which
    the GPU evaluates in scan.init and scan.last; 0 none, i+1 = offset i)."""

    def chose_me(x: np.ndarray, y: np.ndarray, layer: np.ndarray, i: int) -> np.ndarray:
        rb = at.bin[y, x]
        return in_layer(rb, layer, bins) & (succ[y, x, slot_in(rb, layer)] == i + 1)

    return first_offset(at, bins, gap, -1, chose_me)
