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

Ignored ground truth and ignore regions (``min_gt_length``, ``ignore_mask``): human
annotations such as YorkUrban's mark many edges a few pixels long that no detector with a
minimum length reports, and curved outlines have no single right polyline. With
``min_gt_length = L`` a ground truth segment shorter than ``L`` counts neither as a hit
nor as a miss: it is left out of the ground truth count, and a detection that matches it
(greedily, after no counted segment was within the threshold) is left out of the
detection count, so it is not a false positive either. With an ``ignore_mask`` (bool,
H x W, True where the scene has no straight ground truth, e.g. a band along an ellipse) an
unmatched detection whose samples lie mostly (``IGNORE_FRACTION``) inside the mask is
left out of the detection count. Both default off, which is the original convention.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import NamedTuple, TypedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "IGNORE_FRACTION",
    "PRF",
    "ImageScore",
    "aggregate",
    "average_precision",
    "endpoint_distance",
    "match",
    "pr_curve",
    "precision_recall_f",
    "rank_order",
    "score_image",
    "segment_contrast",
    "segment_lengths",
    "structural_ap",
]

IGNORE_FRACTION = 0.8
"""Share of a detection's samples inside the ignore mask that makes it ignored."""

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
    result = score_image(det, gt, threshold, scores)
    return result.tp, result.matched


class ImageScore(NamedTuple):
    """One image matched at one threshold (see :func:`score_image`)."""

    tp: NDArray[np.bool_]
    """Per detection: matched a counted ground truth segment."""
    matched: NDArray[np.intp]
    """Per detection: the ground truth index it took (counted or not), or -1."""
    det_counted: NDArray[np.bool_]
    """Per detection: counts towards precision (False: matched ignored gt, or in the mask)."""
    gt_counted: NDArray[np.bool_]
    """Per ground truth segment: counts towards recall (False: shorter than the minimum)."""


def _in_mask_fraction(seg: FloatArray, mask: NDArray[np.bool_]) -> FloatArray:
    """Per segment, the share of points sampled about 1 px apart that fall on a True pixel
    (nearest pixel centre; points outside the image count as outside the mask)."""
    h, w = mask.shape
    out = np.zeros(seg.shape[0])
    for k, (x1, y1, x2, y2) in enumerate(seg):
        n = max(2, int(np.ceil(np.hypot(x2 - x1, y2 - y1))) + 1)
        t = np.linspace(0.0, 1.0, n)
        ix = np.rint(x1 + t * (x2 - x1)).astype(np.int64)
        iy = np.rint(y1 + t * (y2 - y1)).astype(np.int64)
        ok = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
        hit = np.zeros(n, dtype=bool)
        hit[ok] = mask[iy[ok], ix[ok]]
        out[k] = hit.mean()
    return out


def score_image(
    det: ArrayLike,
    gt: ArrayLike,
    threshold: float,
    scores: ArrayLike | None = None,
    *,
    min_gt_length: float = 0.0,
    ignore_mask: ArrayLike | None = None,
) -> ImageScore:
    """Greedy one-to-one matching with ignored ground truth and an ignore mask.

    Detections are visited in rank order; each takes the nearest *counted* ground truth
    segment still free and strictly within ``threshold``; failing that, the nearest free
    ignored one (shorter than ``min_gt_length``), which drops the detection from the
    counts. Unmatched detections mostly inside ``ignore_mask`` are dropped too. Without
    ``min_gt_length`` and mask this is exactly :func:`match`.
    """
    d = _as_segments(det, "det")
    g = _as_segments(gt, "gt")
    n, m = d.shape[0], g.shape[0]
    tp = np.zeros(n, dtype=bool)
    matched = np.full(n, -1, dtype=np.intp)
    gt_counted = segment_lengths(g) >= min_gt_length if min_gt_length > 0 else np.ones(m, bool)
    det_counted = np.ones(n, dtype=bool)
    if n > 0 and m > 0:
        dist = endpoint_distance(d, g)
        dist[~(dist < threshold)] = np.inf  # also discards NaN
        gt_taken = np.zeros(m, dtype=bool)
        order = rank_order(d, scores)
        # Only detections with some candidate can match; visiting just those keeps the
        # Python loop short when most detections are far from any ground truth.
        has_candidate = np.isfinite(dist).any(axis=1)
        for i in order[has_candidate[order]]:
            row = np.where(gt_taken, np.inf, dist[i])
            counted_row = np.where(gt_counted, row, np.inf)
            j = int(np.argmin(counted_row))
            if not np.isfinite(counted_row[j]):
                j = int(np.argmin(row))
                if not np.isfinite(row[j]):
                    continue
            gt_taken[j] = True
            matched[i] = j
            tp[i] = bool(gt_counted[j])
            det_counted[i] = bool(gt_counted[j])
    if ignore_mask is not None and n > 0:
        mask = np.asarray(ignore_mask, dtype=bool)
        if mask.ndim != 2:
            raise ValueError(f"ignore_mask must be (H, W), got shape {mask.shape}")
        free = np.flatnonzero(matched < 0)
        if free.size:
            inside = _in_mask_fraction(d[free], mask) >= IGNORE_FRACTION
            det_counted[free[inside]] = False
    return ImageScore(tp, matched, det_counted, gt_counted)


def segment_contrast(gray: ArrayLike, segments: ArrayLike, offset: float = 1.5) -> FloatArray:
    """Gray-level step across each segment, measured in the image.

    At points from 20 % to 80 % along the segment (away from corners, at least 3, about
    1 px apart), bilinear samples ``offset`` px either side along the normal; the contrast
    is ``|mean(left - right)|``. The signed mean cancels noise along a straight edge, so
    this reads the edge's step rather than the noise level. A bar thinner than
    ``2 * offset`` reads low, since both samples may land off the bar.
    """
    img = np.asarray(gray, dtype=np.float64)
    if img.ndim != 2:
        raise ValueError(f"expected a gray image (H, W), got shape {img.shape}")
    seg = _as_segments(segments, "segments")
    h, w = img.shape

    def bilinear(x: FloatArray, y: FloatArray) -> FloatArray:
        x = np.clip(x, 0.0, w - 1.0)
        y = np.clip(y, 0.0, h - 1.0)
        x0 = np.minimum(np.floor(x).astype(np.int64), w - 2 if w > 1 else 0)
        y0 = np.minimum(np.floor(y).astype(np.int64), h - 2 if h > 1 else 0)
        x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
        fx, fy = x - x0, y - y0
        top = img[y0, x0] * (1 - fx) + img[y0, x1] * fx
        bottom = img[y1, x0] * (1 - fx) + img[y1, x1] * fx
        return top * (1 - fy) + bottom * fy

    out = np.zeros(seg.shape[0])
    for k, (x1, y1, x2, y2) in enumerate(seg):
        length = float(np.hypot(x2 - x1, y2 - y1))
        if length == 0:
            continue
        t = np.linspace(0.2, 0.8, max(3, int(np.ceil(0.6 * length))))
        px, py = x1 + t * (x2 - x1), y1 + t * (y2 - y1)
        nx, ny = -(y2 - y1) / length, (x2 - x1) / length
        left = bilinear(px + offset * nx, py + offset * ny)
        right = bilinear(px - offset * nx, py - offset * ny)
        out[k] = abs(float(np.mean(left - right)))
    return out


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
    *,
    min_gt_length: float = 0.0,
    ignore_mask: ArrayLike | None = None,
) -> PRF:
    """Precision, recall and F-score of one image at a distance threshold in pixels,
    counting only what :func:`score_image` counts."""
    r = score_image(
        det, gt, threshold, scores, min_gt_length=min_gt_length, ignore_mask=ignore_mask
    )
    return _prf(int(r.tp.sum()), int(r.det_counted.sum()), int(r.gt_counted.sum()))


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
    *,
    min_gt_length: float = 0.0,
    ignore_masks: Sequence[ArrayLike | None] | None = None,
    matched: Sequence[ImageScore] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Precision/recall curve over a whole set, the standard sAP way.

    ``images`` holds ``(det, gt, scores)`` per image (``scores`` may be None: ranked by
    length). Each image is matched on its own (see :func:`match`); then all detections
    of all images are sorted by score, descending, and cumulative TP / FP give one
    (precision, recall) point per detection, with recall = cumTP / total_gt. Ties in
    score keep image order, then the in-image rank order.

    Scores must be comparable across images for the curve to mean anything; lengths are.
    ``min_gt_length`` and ``ignore_masks`` (one per image, or None) leave out what
    :func:`score_image` does not count. ``matched``: the :func:`score_image` results
    of these images at this threshold and convention, when the caller has them already.
    """
    all_scores: list[FloatArray] = []
    all_tp: list[NDArray[np.bool_]] = []
    total_gt = 0
    masks = list(ignore_masks) if ignore_masks is not None else [None] * len(images)
    if len(masks) != len(images):
        raise ValueError(f"{len(masks)} ignore masks for {len(images)} images")
    for (det, gt, scores), mask in zip(images, masks, strict=True):
        d = _as_segments(det, "det")
        s = _as_scores(scores, d.shape[0])
        key = segment_lengths(d) if s is None else s
        r = (
            matched[len(all_scores)]
            if matched is not None
            else score_image(d, gt, threshold, key, min_gt_length=min_gt_length, ignore_mask=mask)
        )
        order = rank_order(d, key)
        order = order[r.det_counted[order]]
        all_scores.append(key[order])
        all_tp.append(r.tp[order])
        total_gt += int(r.gt_counted.sum())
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


def structural_ap(
    images: Sequence[ImageDetections],
    threshold: float = 10.0,
    *,
    min_gt_length: float = 0.0,
    ignore_masks: Sequence[ArrayLike | None] | None = None,
    matched: Sequence[ImageScore] | None = None,
) -> float:
    """Structural average precision over a set: :func:`average_precision` of
    :func:`pr_curve`. ``threshold`` is the endpoint distance in pixels (see the module
    docstring for how this differs from L-CNN's sAP10). Raises ValueError when the set
    has no (counted) ground truth at all, since recall is then undefined.
    """
    counted = sum(
        int(np.count_nonzero(segment_lengths(gt) >= min_gt_length)) for _, gt, _ in images
    )
    if counted == 0:
        raise ValueError("structural AP is undefined without ground truth segments")
    precision, recall = pr_curve(
        images, threshold, min_gt_length=min_gt_length, ignore_masks=ignore_masks, matched=matched
    )
    return average_precision(precision, recall)
