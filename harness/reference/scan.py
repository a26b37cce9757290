"""Stage 4, scan: the segmented scan, runs of atoms into lengths (… 0 5 4 3 2 1 0 …) (GPU passes
``scan.init``, ``scan.step``, ``scan.leap``, ``scan.last``).

``scan_init`` keeps each atom's successor only where that successor chose it as its one
predecessor; pointer jumping (``scan_step``, on the schedule of ``scan_schedule``) then gives
every atom the moments (count, centroid, centred second moments) and the end of the run from
it to the end, in a logarithmic number of passes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .atoms import Atoms
from .common import NONE, layer_offsets, slot_in, slot_layer
from .common import scan_schedule as scan_schedule  # re-exported: the scan's own schedule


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
