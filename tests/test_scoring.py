"""Tests for harness.scoring: endpoint distance, greedy matching, P/R/F and sAP."""

from __future__ import annotations

import numpy as np
import pytest

from harness import scoring


def test_endpoint_distance_either_endpoint_order() -> None:
    gt = np.array([[0.0, 0.0, 10.0, 0.0]])
    same = np.array([[0.0, 3.0, 10.0, 4.0]])  # offsets 3 and 4 -> sqrt(9 + 16) = 5
    flipped = same[:, [2, 3, 0, 1]]
    assert scoring.endpoint_distance(same, gt)[0, 0] == pytest.approx(5.0)
    assert scoring.endpoint_distance(flipped, gt)[0, 0] == pytest.approx(5.0)
    assert scoring.endpoint_distance(gt, gt[:, [2, 3, 0, 1]])[0, 0] == 0.0


def test_endpoint_distance_shape_and_values() -> None:
    rng = np.random.default_rng(3)
    det = rng.uniform(0, 100, (7, 4))
    gt = rng.uniform(0, 100, (5, 4))
    d = scoring.endpoint_distance(det, gt)
    assert d.shape == (7, 5)
    for i in range(7):
        for j in range(5):
            p1, p2, g1, g2 = det[i, :2], det[i, 2:], gt[j, :2], gt[j, 2:]
            a = np.sum((p1 - g1) ** 2) + np.sum((p2 - g2) ** 2)
            b = np.sum((p1 - g2) ** 2) + np.sum((p2 - g1) ** 2)
            assert d[i, j] == pytest.approx(np.sqrt(min(a, b)))
    assert scoring.endpoint_distance(np.zeros((0, 4)), gt).shape == (0, 5)
    assert scoring.endpoint_distance(det, []).shape == (7, 0)


def test_two_detections_on_one_gt_give_one_tp() -> None:
    gt = np.array([[0.0, 0.0, 100.0, 0.0]])
    det = np.array([[0.0, 1.0, 100.0, 1.0], [0.0, -2.0, 100.0, -2.0]])
    tp, matched = scoring.match(det, gt, threshold=10)
    assert tp.sum() == 1
    assert tp.tolist() == [True, False]  # equal length: the lower index ranks first
    assert matched.tolist() == [0, -1]
    r = scoring.precision_recall_f(det, gt, 10)
    assert (r["tp"], r["n_det"], r["n_gt"]) == (1, 2, 1)
    assert r["precision"] == pytest.approx(0.5)
    assert r["recall"] == pytest.approx(1.0)
    assert r["f"] == pytest.approx(2 / 3)


def test_ranking_by_score_decides_which_detection_matches() -> None:
    gt = np.array([[0.0, 0.0, 100.0, 0.0]])
    det = np.array([[0.0, 1.0, 100.0, 1.0], [0.0, -2.0, 100.0, -2.0]])
    tp, matched = scoring.match(det, gt, 10, scores=np.array([0.1, 0.9]))
    assert tp.tolist() == [False, True]
    assert matched.tolist() == [-1, 0]


def test_ranking_by_length_without_scores() -> None:
    gt = np.array([[0.0, 0.0, 100.0, 0.0]])
    det = np.array([[2.0, 1.0, 98.0, 1.0], [0.0, 3.0, 100.0, 3.0]])  # second is longer
    tp, _ = scoring.match(det, gt, 10)
    assert tp.tolist() == [False, True]


def test_detection_takes_nearest_unmatched_gt() -> None:
    gt = np.array([[0.0, 0.0, 100.0, 0.0], [0.0, 4.0, 100.0, 4.0]])
    det = np.array([[0.0, 1.0, 100.0, 1.0], [0.0, 1.5, 100.0, 1.5]])
    tp, matched = scoring.match(det, gt, 10, scores=[2.0, 1.0])
    assert tp.all()
    assert matched.tolist() == [0, 1]  # the second one falls back to the free gt


def test_threshold_is_strict() -> None:
    gt = np.array([[0.0, 0.0, 100.0, 0.0]])
    det = np.array([[0.0, 3.0, 100.0, 4.0]])  # distance exactly 5
    assert not scoring.match(det, gt, 5.0)[0].any()
    assert scoring.match(det, gt, 5.0001)[0].all()


def test_empty_cases() -> None:
    none = np.zeros((0, 4))
    gt = np.array([[0.0, 0.0, 10.0, 0.0]])
    both = scoring.precision_recall_f(none, none, 10)
    assert (both["precision"], both["recall"], both["f"]) == (1.0, 1.0, 1.0)
    no_det = scoring.precision_recall_f(none, gt, 10)
    assert (no_det["precision"], no_det["recall"], no_det["f"]) == (0.0, 0.0, 0.0)
    assert no_det["n_gt"] == 1
    no_gt = scoring.precision_recall_f(gt, none, 10)
    assert (no_gt["precision"], no_gt["f"]) == (0.0, 0.0)
    tp, matched = scoring.match([], [], 10)
    assert tp.shape == (0,)
    assert matched.shape == (0,)


def test_aggregate_sums_counts() -> None:
    results = [
        scoring.PRF(precision=1.0, recall=0.5, f=2 / 3, tp=2, n_det=2, n_gt=4),
        scoring.PRF(precision=0.25, recall=1.0, f=0.4, tp=1, n_det=4, n_gt=1),
    ]
    total = scoring.aggregate(results)
    assert (total["tp"], total["n_det"], total["n_gt"]) == (3, 6, 5)
    assert total["precision"] == pytest.approx(0.5)
    assert total["recall"] == pytest.approx(0.6)
    assert total["f"] == pytest.approx(2 * 0.5 * 0.6 / 1.1)
    assert scoring.aggregate([])["f"] == 1.0


def _random_segments(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(0, 500, (n, 4))


def test_sap_perfect_detector_is_one() -> None:
    rng = np.random.default_rng(0)
    images = []
    for _ in range(3):
        gt = _random_segments(rng, 10)
        images.append((gt[:, [2, 3, 0, 1]], gt, rng.uniform(0, 1, 10)))
    assert scoring.structural_ap(images, 10) == pytest.approx(1.0)
    precision, recall = scoring.pr_curve(images, 10)
    assert np.all(precision == 1.0)
    assert recall[-1] == pytest.approx(1.0)


def test_sap_false_positives_only_is_zero() -> None:
    gt = np.array([[0.0, 0.0, 100.0, 0.0]])
    det = np.array([[0.0, 50.0, 100.0, 50.0], [0.0, 80.0, 100.0, 80.0]])
    assert scoring.structural_ap([(det, gt, None)], 10) == 0.0
    assert scoring.structural_ap([(np.zeros((0, 4)), gt, None)], 10) == 0.0


def test_sap_ranks_across_images() -> None:
    gt = np.array([[0.0, 0.0, 100.0, 0.0]])
    far = np.array([[0.0, 50.0, 100.0, 50.0]])
    # Image A: a confident false positive; image B: a less confident true positive.
    images = [(far, gt, [0.9]), (gt, gt, [0.5])]
    precision, recall = scoring.pr_curve(images, 10)
    assert precision.tolist() == pytest.approx([0.0, 0.5])
    assert recall.tolist() == pytest.approx([0.0, 0.5])
    assert scoring.structural_ap(images, 10) == pytest.approx(0.25)
    # The same detections with the true positive ranked first: precision 1 up to 0.5.
    images = [(far, gt, [0.1]), (gt, gt, [0.5])]
    assert scoring.structural_ap(images, 10) == pytest.approx(0.5)


def test_average_precision_uses_monotone_envelope() -> None:
    # TP, FP, TP over 2 gt: precision 1, .5, .667 at recall .5, .5, 1.
    ap = scoring.average_precision([1.0, 0.5, 2 / 3], [0.5, 0.5, 1.0])
    assert ap == pytest.approx(0.5 * 1.0 + 0.5 * 2 / 3)


def test_sap_without_gt_raises() -> None:
    with pytest.raises(ValueError, match="ground truth"):
        scoring.structural_ap([(np.zeros((1, 4)), np.zeros((0, 4)), None)])


def test_bad_shapes_raise() -> None:
    with pytest.raises(ValueError, match="shape"):
        scoring.endpoint_distance(np.zeros((3, 3)), np.zeros((1, 4)))
    with pytest.raises(ValueError, match="scores"):
        scoring.match(np.zeros((2, 4)), np.zeros((1, 4)), 10, scores=[1.0])


# ---------------------------------------------------------------- ignored short ground truth


def test_short_gt_counts_neither_as_hit_nor_miss() -> None:
    """GT shorter than the minimum leaves the GT count, and so does the detection on it."""
    gt = np.array([[0.0, 0.0, 100.0, 0.0], [0.0, 50.0, 6.0, 50.0], [0.0, 80.0, 8.0, 80.0]])
    det = np.array([[0.0, 1.0, 100.0, 1.0], [0.0, 51.0, 6.0, 51.0], [50.0, 200.0, 90.0, 200.0]])
    every = scoring.precision_recall_f(det, gt, 10)
    assert (every["tp"], every["n_det"], every["n_gt"]) == (2, 3, 3)
    short = scoring.precision_recall_f(det, gt, 10, min_gt_length=10)
    # The long edge is a hit; the 6 px detection took an ignored GT (no TP, no FP); the
    # far detection is a false positive; the missed 8 px GT is not a miss.
    assert (short["tp"], short["n_det"], short["n_gt"]) == (1, 2, 1)
    assert short["precision"] == pytest.approx(0.5)
    assert short["recall"] == pytest.approx(1.0)


def test_counted_gt_is_preferred_over_an_ignored_one() -> None:
    """A detection within reach of a long and a short GT takes the long one even when the
    short one is nearer, so ignoring short GT never costs a hit."""
    long_gt = [0.0, 0.0, 12.0, 0.0]
    short_gt = [0.0, 1.0, 9.0, 1.0]
    det = np.array([[0.0, 1.0, 10.0, 1.0]])
    r = scoring.score_image(det, [long_gt, short_gt], 10, min_gt_length=10)
    assert r.tp.tolist() == [True]
    assert r.matched.tolist() == [0]
    assert r.gt_counted.tolist() == [True, False]
    plain = scoring.score_image(det, [long_gt, short_gt], 10)
    assert plain.matched.tolist() == [1]  # the nearest, without the convention


def test_default_score_image_is_match() -> None:
    rng = np.random.default_rng(11)
    gt = rng.uniform(0, 60, (30, 4))
    det = gt[rng.permutation(30)[:20]] + rng.normal(0, 3, (20, 4))
    det = np.vstack([det, rng.uniform(0, 60, (10, 4))])
    scores = rng.uniform(0, 1, 30)
    tp, matched = scoring.match(det, gt, 8, scores)
    r = scoring.score_image(det, gt, 8, scores)
    assert np.array_equal(tp, r.tp)
    assert np.array_equal(matched, r.matched)
    assert r.det_counted.all()
    assert r.gt_counted.all()


def test_ignore_mask_drops_unmatched_detections_inside_it() -> None:
    mask = np.zeros((50, 100), dtype=bool)
    mask[10:20, :] = True  # a band where the scene has no straight ground truth
    gt = np.array([[0.0, 40.0, 90.0, 40.0]])
    det = np.array(
        [
            [5.0, 15.0, 60.0, 15.0],  # inside the band: ignored
            [5.0, 15.0, 60.0, 30.0],  # leaves the band: a false positive
            [0.0, 41.0, 90.0, 41.0],  # a hit
        ]
    )
    r = scoring.score_image(det, gt, 10, ignore_mask=mask)
    assert r.det_counted.tolist() == [False, True, True]
    prf = scoring.precision_recall_f(det, gt, 10, ignore_mask=mask)
    assert (prf["tp"], prf["n_det"], prf["n_gt"]) == (1, 2, 1)
    with pytest.raises(ValueError, match="ignore_mask"):
        scoring.score_image(det, gt, 10, ignore_mask=np.zeros(5, bool))


def test_sap_with_short_gt_ignored() -> None:
    """The ignored detection leaves the PR curve: a perfect ranking of the counted ones."""
    gt = np.array([[0.0, 0.0, 100.0, 0.0], [0.0, 50.0, 5.0, 50.0]])
    det = np.array([[0.0, 50.0, 5.0, 50.0], [0.0, 1.0, 100.0, 1.0]])
    scores = np.array([2.0, 1.0])  # the short one ranks first
    images = [(det, gt, scores)]
    assert scoring.structural_ap(images, 10) == pytest.approx(1.0)
    precision, recall = scoring.pr_curve(images, 10, min_gt_length=10)
    assert precision.tolist() == [1.0]
    assert recall.tolist() == [1.0]
    assert scoring.structural_ap(images, 10, min_gt_length=10) == pytest.approx(1.0)
    junk_first = [(np.vstack([[0.0, 200.0, 50.0, 200.0], det]), gt, np.array([3.0, 2.0, 1.0]))]
    assert scoring.structural_ap(junk_first, 10, min_gt_length=10) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="undefined"):
        scoring.structural_ap([(det, gt[1:], None)], 10, min_gt_length=10)


def test_segment_contrast_reads_the_step() -> None:
    image = np.full((40, 60), 100.0)
    image[:, 30:] = 160.0  # a vertical step between x = 29 and x = 30
    rng = np.random.default_rng(0)
    noisy = image + rng.normal(0, 10, image.shape)
    on_edge = np.array([[29.5, 2.0, 29.5, 37.0]])
    off_edge = np.array([[10.0, 2.0, 10.0, 37.0]])
    assert scoring.segment_contrast(image, on_edge)[0] == pytest.approx(60.0)
    assert scoring.segment_contrast(noisy, on_edge)[0] == pytest.approx(60.0, abs=8)
    assert scoring.segment_contrast(image, off_edge)[0] == 0.0
