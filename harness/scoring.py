"""Line segment matching and the benchmark's scores (pure numpy).

Conventions: a segment is a row ``x1, y1, x2, y2`` in pixels, origin top-left, x right,
y down, pixel centres at integer coordinates. Detections may carry a score per segment;
higher means more confident. Without scores a detector is ranked by segment length,
since long segments are what most detectors are most sure of.

Matching is one-to-one and greedy in the detector's rank order, so the result does not
depend on the order the detector happened to emit its segments, only on its ranking.

Relation to the wireframe / L-CNN structural AP (sAP): L-CNN scales segments to a
128x128 frame, uses the *sum of squared* endpoint distances (no square root) against
thresholds 5/10/15, and lets each detection compete only for its single nearest ground
truth segment. Here the distance is ``sqrt`` of that sum, in the image's own pixels, and
a detection takes the nearest ground truth segment that is *still unmatched* and within
the threshold. ``structural_ap(..., threshold=10)`` is therefore "sAP@10 px" for this
benchmark, comparable between detectors here but not numerically with published sAP10.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import TypedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "PRF",
    "aggregate",
    "average_precision",
    "endpoint_distance",
    "match",
    "pr_curve",
    "precision_recall_f",
    "rank_order",
    "segment_lengths",
    "structural_ap",
]

FloatArray = NDArray[np.float64]


class PRF(TypedDict):
    """Precision, recall and F-score of one image or a set, with the counts behind them."""

    precision: float
    recall: float
    f: float
    tp: int
    n_det: int
    n_gt: int


def _as_segments(segments: ArrayLike, name: str) -> FloatArray:
    """Return ``segments`` as a float64 (N, 4) array; an empty input becomes (0, 4)."""
    arr = np.asarray(segments, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 4), dtype=np.float64)
    if arr.ndim == 3 and arr.shape[1] == 1:  # OpenCV's (N, 1, 4)
        arr = arr[:, 0, :]
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise ValueError(f"{name} must have shape (N, 4), got {arr.shape}")
    return arr


def _as_scores(scores: ArrayLike | None, n: int) -> FloatArray | None:
    if scores is None:
        return None
    arr = np.asarray(scores, dtype=np.float64).reshape(-1)
    if arr.shape[0] != n:
        raise ValueError(f"scores has {arr.shape[0]} entries for {n} segments")
    return arr


def segment_lengths(segments: ArrayLike) -> FloatArray:
    """Euclidean length of each segment."""
    seg = _as_segments(segments, "segments")
    return np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])


def endpoint_distance(det: ArrayLike, gt: ArrayLike) -> FloatArray:
    """Endpoint distance between every detection and every ground truth segment.

    ``d = sqrt(min(|p1-g1|^2 + |p2-g2|^2, |p1-g2|^2 + |p2-g1|^2))``: segments have no
    direction, so both endpoint pairings are tried and the better one is kept. Returns
    an (N, M) array.
    """
    d = _as_segments(det, "det")
    g = _as_segments(gt, "gt")
    p1 = d[:, None, 0:2]
    p2 = d[:, None, 2:4]
    g1 = g[None, :, 0:2]
    g2 = g[None, :, 2:4]
    same = np.sum((p1 - g1) ** 2, axis=-1) + np.sum((p2 - g2) ** 2, axis=-1)
    swap = np.sum((p1 - g2) ** 2, axis=-1) + np.sum((p2 - g1) ** 2, axis=-1)
    return np.sqrt(np.minimum(same, swap))


def rank_order(det: ArrayLike, scores: ArrayLike | None = None) -> NDArray[np.intp]:
    """Indices of ``det`` from most to least confident.

    By ``scores`` descending, or by length descending without scores. The sort is stable,
    so ties keep the original index order and the ranking is deterministic.
    """
    d = _as_segments(det, "det")
    s = _as_scores(scores, d.shape[0])
    key = segment_lengths(d) if s is None else s
    return np.argsort(-key, kind="stable")


def match(
    det: ArrayLike,
    gt: ArrayLike,
    threshold: float,
    scores: ArrayLike | None = None,
) -> tuple[NDArray[np.bool_], NDArray[np.intp]]:
    """Greedy one-to-one matching of detections to ground truth.

    Detections are visited in rank order (see :func:`rank_order`); each one takes the
    nearest ground truth segment that is not matched yet and whose endpoint distance is
    strictly below ``threshold`` (ties in distance go to the lower gt index). A duplicate
    of an already matched segment is therefore a false positive, which is what makes
    over-segmenting or double-reporting edges cost precision.

    Returns ``(tp_mask, matched_gt)``, both indexed like ``det``: ``tp_mask[i]`` is True
    when detection ``i`` matched, and ``matched_gt[i]`` is the gt index or -1.
    """
    d = _as_segments(det, "det")
    g = _as_segments(gt, "gt")
    n, m = d.shape[0], g.shape[0]
    tp = np.zeros(n, dtype=bool)
    matched = np.full(n, -1, dtype=np.intp)
    if n == 0 or m == 0:
        return tp, matched
    dist = endpoint_distance(d, g)
    dist[~(dist < threshold)] = np.inf  # also discards NaN
    gt_taken = np.zeros(m, dtype=bool)
    order = rank_order(d, scores)
    # Only detections with some candidate can match; visiting just those keeps the
    # Python loop short when most detections are far from any ground truth.
    has_candidate = np.isfinite(dist).any(axis=1)
    for i in order[has_candidate[order]]:
        row = np.where(gt_taken, np.inf, dist[i])
        j = int(np.argmin(row))
        if np.isfinite(row[j]):
            gt_taken[j] = True
            tp[i] = True
            matched[i] = j
    return tp, matched


def _prf(tp: int, n_det: int, n_gt: int) -> PRF:
    """P/R/F from counts, defined for empty sets.

    Nothing detected and nothing to detect is perfect (all 1). With no detections but
    some ground truth, precision is 0 (nothing useful was said) and so is recall. With
    detections but no ground truth, recall is 1 (nothing was missed) and precision 0.
    """
    if n_det == 0 and n_gt == 0:
        return PRF(precision=1.0, recall=1.0, f=1.0, tp=0, n_det=0, n_gt=0)
    precision = tp / n_det if n_det > 0 else 0.0
    recall = tp / n_gt if n_gt > 0 else 1.0
    denom = precision + recall
    f = 2.0 * precision * recall / denom if denom > 0 else 0.0
    return PRF(
        precision=float(precision),
        recall=float(recall),
        f=float(f),
        tp=int(tp),
        n_det=int(n_det),
        n_gt=int(n_gt),
    )


def precision_recall_f(
    det: ArrayLike,
    gt: ArrayLike,
    threshold: float,
    scores: ArrayLike | None = None,
) -> PRF:
    """Precision, recall and F-score of one image at a distance threshold in pixels."""
    d = _as_segments(det, "det")
    g = _as_segments(gt, "gt")
    tp, _ = match(d, g, threshold, scores)
    return _prf(int(tp.sum()), d.shape[0], g.shape[0])


def aggregate(per_image_results: Iterable[Mapping[str, float | int]]) -> PRF:
    """Totals over a set: sum ``tp``, ``n_det`` and ``n_gt``, then P/R/F from the sums.

    This is micro-averaging: every segment counts the same, so an image with many
    segments weighs more than a nearly empty one.
    """
    tp = n_det = n_gt = 0
    for r in per_image_results:
        tp += int(r["tp"])
        n_det += int(r["n_det"])
        n_gt += int(r["n_gt"])
    return _prf(tp, n_det, n_gt)


ImageDetections = tuple[ArrayLike, ArrayLike, ArrayLike | None]


def pr_curve(
    images: Sequence[ImageDetections],
    threshold: float,
) -> tuple[FloatArray, FloatArray]:
    """Precision/recall curve over a whole set, the standard sAP way.

    ``images`` holds ``(det, gt, scores)`` per image (``scores`` may be None: ranked by
    length). Each image is matched on its own (see :func:`match`); then all detections
    of all images are sorted by score, descending, and cumulative TP / FP give one
    (precision, recall) point per detection, with recall = cumTP / total_gt. Ties in
    score keep image order, then the in-image rank order.

    Scores must be comparable across images for the curve to mean anything; lengths are.
    """
    all_scores: list[FloatArray] = []
    all_tp: list[NDArray[np.bool_]] = []
    total_gt = 0
    for det, gt, scores in images:
        d = _as_segments(det, "det")
        g = _as_segments(gt, "gt")
        s = _as_scores(scores, d.shape[0])
        key = segment_lengths(d) if s is None else s
        tp, _ = match(d, g, threshold, key)
        order = rank_order(d, key)
        all_scores.append(key[order])
        all_tp.append(tp[order])
        total_gt += g.shape[0]
    if not all_scores:
        return np.zeros(0), np.zeros(0)
    scores_cat = np.concatenate(all_scores)
    tp_cat = np.concatenate(all_tp)
    order = np.argsort(-scores_cat, kind="stable")
    tp_sorted = tp_cat[order].astype(np.float64)
    cum_tp = np.cumsum(tp_sorted)
    cum_fp = np.cumsum(1.0 - tp_sorted)
    precision = cum_tp / np.maximum(cum_tp + cum_fp, 1.0)
    recall = cum_tp / total_gt if total_gt > 0 else np.zeros_like(cum_tp)
    return precision, recall


def average_precision(precision: ArrayLike, recall: ArrayLike) -> float:
    """Area under a PR curve with the monotone (interpolated) precision envelope.

    The same computation as L-CNN's ``ap()``: pad the curve with (recall 0, precision 0)
    and (recall 1, precision 0), replace each precision by the maximum precision at any
    higher recall, and sum precision times recall steps. Recall beyond the last point
    contributes nothing, so a detector that never reaches full recall is penalised.
    """
    p = np.concatenate(([0.0], np.asarray(precision, dtype=np.float64), [0.0]))
    r = np.concatenate(([0.0], np.asarray(recall, dtype=np.float64), [1.0]))
    p = np.maximum.accumulate(p[::-1])[::-1]
    steps = np.flatnonzero(r[1:] != r[:-1])
    return float(np.sum((r[steps + 1] - r[steps]) * p[steps + 1]))


def structural_ap(images: Sequence[ImageDetections], threshold: float = 10.0) -> float:
    """Structural average precision over a set: :func:`average_precision` of
    :func:`pr_curve`. ``threshold`` is the endpoint distance in pixels (see the module
    docstring for how this differs from L-CNN's sAP10). Raises ValueError when the set
    has no ground truth at all, since recall is then undefined.
    """
    if sum(_as_segments(gt, "gt").shape[0] for _, gt, _ in images) == 0:
        raise ValueError("structural AP is undefined without ground truth segments")
    precision, recall = pr_curve(images, threshold)
    return average_precision(precision, recall)
