"""Stage 3, segment-map: the line segment map, one layer per angle bin, each atom linked to its
successor along the layer, with the fill-in bridging ``gap`` missing atoms (GPU passes
``pyramid``, ``gather``, ``blocks``, ``rank``, ``link``).

The GPU first compacts the atoms into a node list (the HistoPyramid over the atom mask, then
gather, blocks and rank build the pixel → node map) so that every later pass runs over atoms
only; the twin works in image space, where that compaction is the identity. What both compute
is ``link`` (the first forward offset of the layer that holds an atom of the layer) and the
one-predecessor rule that keeps runs from branching (``predecessor``).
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


def predecessor(at: Atoms, succ: np.ndarray, bins: int, gap: int) -> np.ndarray:
    """One predecessor per atom: the first atom, in the layer's order of offsets, whose
    successor it is, so runs never branch or merge (predecessor.glsl's firstPredecessor, which
    the GPU evaluates in scan.init and scan.last; 0 none, i+1 = offset i)."""

    def chose_me(x: np.ndarray, y: np.ndarray, layer: np.ndarray, i: int) -> np.ndarray:
        rb = at.bin[y, x]
        return in_layer(rb, layer, bins) & (succ[y, x, slot_in(rb, layer)] == i + 1)

    return first_offset(at, bins, gap, -1, chose_me)
