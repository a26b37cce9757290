"""Tests for harness.synthetic (scenes with exact ground truth) and harness.baselines."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from harness import scoring, synthetic


def _sample_nearest(image: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Gray levels (as int) of the pixels whose centres are nearest to ``pts``."""
    h, w = image.shape
    ix = np.clip(np.rint(pts[:, 0]).astype(int), 0, w - 1)
    iy = np.clip(np.rint(pts[:, 1]).astype(int), 0, h - 1)
    return image[iy, ix].astype(int)


@pytest.fixture(scope="module")
def clean_set() -> list[tuple[str, np.ndarray, np.ndarray]]:
    return synthetic.benchmark_set("clean", count=4, seed=0)


def test_make_scene_is_deterministic_for_a_seed() -> None:
    img_a, gt_a = synthetic.make_scene(np.random.default_rng(7))
    img_b, gt_b = synthetic.make_scene(np.random.default_rng(7))
    img_c, _ = synthetic.make_scene(np.random.default_rng(8))
    assert np.array_equal(img_a, img_b)
    assert np.array_equal(gt_a, gt_b)
    assert not np.array_equal(img_a, img_c)


def test_benchmark_set_is_deterministic_and_shares_scenes_across_levels() -> None:
    low_a = synthetic.benchmark_set("low", count=2, seed=3)
    low_b = synthetic.benchmark_set("low", count=2, seed=3)
    high = synthetic.benchmark_set("high", count=2, seed=3)
    for (name_a, img_a, gt_a), (name_b, img_b, gt_b), (_, img_h, gt_h) in zip(
        low_a, low_b, high, strict=True
    ):
        assert name_a == name_b
        assert np.array_equal(img_a, img_b)
        assert np.array_equal(gt_a, gt_b)
        assert np.array_equal(gt_a, gt_h)
        assert not np.array_equal(img_a, img_h)
    assert len({name for name, _, _ in low_a}) == 2


def test_scene_shape_dtype_and_gt(clean_set: list) -> None:
    for _, image, gt in clean_set:
        assert image.shape == (480, 640)
        assert image.dtype == np.uint8
        assert gt.dtype == np.float64
        assert gt.ndim == 2
        assert gt.shape[0] > 0
        assert gt.shape[1] == 4
        lengths = np.hypot(gt[:, 2] - gt[:, 0], gt[:, 3] - gt[:, 1])
        assert lengths.min() >= 15.0


def test_gt_endpoints_inside_image(clean_set: list) -> None:
    for _, image, gt in clean_set:
        h, w = image.shape
        xs, ys = gt[:, [0, 2]], gt[:, [1, 3]]
        assert xs.min() >= -0.5
        assert xs.max() <= w - 0.5
        assert ys.min() >= -0.5
        assert ys.max() <= h - 0.5


def test_gt_segments_are_edges(clean_set: list) -> None:
    """The pixels 2 px either side of each GT midpoint differ by at least 30 levels."""
    for name, image, gt in clean_set:
        p1, p2 = gt[:, :2], gt[:, 2:]
        mid = (p1 + p2) / 2
        d = (p2 - p1) / np.linalg.norm(p2 - p1, axis=1, keepdims=True)
        n = np.column_stack([-d[:, 1], d[:, 0]])
        diff = np.abs(_sample_nearest(image, mid + 2 * n) - _sample_nearest(image, mid - 2 * n))
        assert diff.min() >= 30, f"{name}: weakest GT edge differs by {diff.min()}"


def test_gt_has_no_duplicates(clean_set: list) -> None:
    for _, _, gt in clean_set:
        d = scoring.endpoint_distance(gt, gt)
        np.fill_diagonal(d, np.inf)
        assert d.min() > 1.0


def test_supersampling_pixel_aligned_rectangle_is_exact() -> None:
    rect = np.array([[9.5, 4.5], [19.5, 4.5], [19.5, 12.5], [9.5, 12.5]])
    image = synthetic.render_polygons(32, 24, 0.0, [(rect, 255.0)])
    expected = np.zeros((24, 32), dtype=np.uint8)
    expected[5:13, 10:20] = 255
    assert np.array_equal(image, expected)


def test_supersampling_half_pixel_edge_is_half_gray() -> None:
    """An edge through pixel centres (x = 10) covers half of column 10."""
    rect = np.array([[10.0, -0.5], [31.5, -0.5], [31.5, 23.5], [10.0, 23.5]])
    image = synthetic.render_polygons(32, 24, 0.0, [(rect, 200.0)])
    assert np.all(image[:, 10] == 100)
    assert np.all(image[:, 11:] == 200)
    assert np.all(image[:, :10] == 0)


def test_degrade_levels_change_image_and_keep_dtype_shape() -> None:
    image, _ = synthetic.make_scene(np.random.default_rng(0))
    outputs = {}
    for level in ("low", "high"):
        out = synthetic.degrade(image, level, np.random.default_rng(1))
        assert out.dtype == np.uint8
        assert out.shape == image.shape
        assert not np.array_equal(out, image)
        outputs[level] = np.abs(out.astype(int) - image.astype(int)).mean()
    assert outputs["high"] > outputs["low"]
    assert np.array_equal(synthetic.degrade(image, "clean", np.random.default_rng(1)), image)
    rgb = np.dstack([image] * 3)
    assert synthetic.degrade(rgb, "low", np.random.default_rng(1)).shape == rgb.shape


def test_gaussian_blur_preserves_flat_and_mean() -> None:
    flat = np.full((20, 30), 77, dtype=np.uint8)
    assert np.allclose(synthetic.gaussian_blur(flat, 1.5), 77)
    rng = np.random.default_rng(0)
    noise = rng.uniform(0, 255, (64, 64))
    blurred = synthetic.gaussian_blur(noise, 1.5)
    assert blurred.std() < noise.std() / 2


@pytest.mark.parametrize("angle", [0.0, 17.0, 45.0, 90.0, 133.0, 200.0])
def test_edge_at_angle_geometry(angle: float) -> None:
    scene = synthetic.edge_at_angle(angle)
    assert scene.image.shape == (512, 512)
    assert scene.gt.shape == (4, 4)
    assert np.array_equal(scene.gt[0], scene.edge)
    p1, p2 = scene.edge[:2], scene.edge[2:]
    assert np.linalg.norm(p2 - p1) == pytest.approx(300.0)
    assert (p1 + p2) / 2 == pytest.approx([255.5, 255.5])
    a = np.deg2rad(angle)
    assert (p2 - p1) / 300.0 == pytest.approx([np.cos(a), np.sin(a)])
    # Fill (190) on the (-sin a, cos a) side, background (60) on the other.
    n = np.array([-np.sin(a), np.cos(a)])
    inside = np.rint((p1 + p2) / 2 + 5 * n).astype(int)
    outside = np.rint((p1 + p2) / 2 - 5 * n).astype(int)
    assert scene.image[inside[1], inside[0]] == 190
    assert scene.image[outside[1], outside[0]] == 60


def test_circle_is_antialiased_disc() -> None:
    image = synthetic.circle(radius=80, size=256)
    assert image.shape == (256, 256)
    assert image[128, 128] == 190
    assert image[0, 0] == 60
    edge_values = np.unique(image)
    assert len(edge_values) > 5  # intermediate levels on the rim
    area = (image.astype(float) - 60).sum() / (190 - 60)
    assert area == pytest.approx(np.pi * 80**2, rel=1e-3)


def test_lsd_finds_main_edge() -> None:
    pytest.importorskip("cv2")
    from harness import baselines

    if not baselines.available()["opencv_lsd"]:
        pytest.skip("this OpenCV build has no LSD")
    for angle in (0.0, 30.0, 77.0, 135.0):
        scene = synthetic.edge_at_angle(angle)
        segments, scores = baselines.opencv_lsd(scene.image)
        assert segments.shape[0] == scores.shape[0] > 0
        d = scoring.endpoint_distance(segments, scene.edge[None, :])
        assert d.min() < 2.0, f"angle {angle}: nearest LSD segment is {d.min():.2f} px away"


def test_baselines_return_segments_and_scores() -> None:
    pytest.importorskip("cv2")
    from harness import baselines

    scene = synthetic.edge_at_angle(20.0)
    for name, ok in baselines.available().items():
        if not ok:
            continue
        segments, scores = baselines.DETECTORS[name](scene.image)
        assert segments.dtype == np.float64
        assert segments.ndim == 2
        assert segments.shape[1] == 4
        assert scores.shape == (segments.shape[0],)
        result = scoring.precision_recall_f(segments, scene.gt, 10, scores)
        assert result["recall"] > 0, name


def test_pytlsd_puts_pixel_centres_at_integers() -> None:
    """pytlsd's C code counts from the corner of pixel (0, 0); shifted by 0.5, an
    axis-aligned step at x = 52.5 (between pixel centres 52 and 53) is found within LSD's
    own sub-pixel bias, not 0.5 px off to one side."""
    pytest.importorskip("pytlsd")
    from harness import baselines

    scene = synthetic.edge_at_angle(0.0, length=150.0, size=256, width=60.0)
    segments, scores = baselines.pytlsd(scene.image)
    assert segments.shape == (4, 4)
    np.testing.assert_array_equal(scores, scoring.segment_lengths(segments))
    for side in scene.gt:
        d = scoring.endpoint_distance(segments, side[None, :])[:, 0]
        nearest = segments[int(np.argmin(d))]
        if side[1] == side[3]:  # horizontal: compare y
            offset = (nearest[1] + nearest[3]) / 2 - side[1]
        else:
            offset = (nearest[0] + nearest[2]) / 2 - side[0]
        assert abs(offset) < 0.3, f"side {side}: off by {offset:.2f} px"


def test_baselines_without_cv2_raise_with_install_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    from harness import baselines

    monkeypatch.setitem(sys.modules, "cv2", None)  # makes `import cv2` fail
    monkeypatch.setitem(sys.modules, "pytlsd", None)
    assert baselines.available() == dict.fromkeys(baselines.DETECTORS, False)
    image = synthetic.edge_at_angle(0.0).image
    for detector in baselines.DETECTORS.values():
        with pytest.raises(RuntimeError, match=r"pip install -e '\.\[bench\]'"):
            detector(image)


# ---------------------------------------------------------------- broadened scenes


@pytest.fixture(scope="module")
def broad_clean() -> list[tuple[str, synthetic.BroadScene]]:
    return synthetic.broad_set("clean", count=2, seed=synthetic.TUNING_SEED)


def test_broad_set_is_deterministic_and_shares_scenes_across_levels() -> None:
    ((name_a, a),) = synthetic.broad_set("low", count=1, seed=5)
    ((name_b, b),) = synthetic.broad_set("low", count=1, seed=5)
    ((_, high),) = synthetic.broad_set("high", count=1, seed=5)
    assert name_a == name_b == "broad-s5-000-low"
    assert np.array_equal(a.image, b.image)
    assert np.array_equal(a.gt, b.gt)
    assert np.array_equal(a.gt, high.gt)
    assert np.array_equal(a.labels, high.labels)
    assert np.array_equal(a.ignore, high.ignore)
    assert not np.array_equal(a.image, high.image)
    assert a.image.shape == (480, 640, 3)
    assert a.image.dtype == np.uint8


def test_held_out_seed_gives_other_scenes(broad_clean: list) -> None:
    held = synthetic.broad_set("clean", count=2, seed=synthetic.HELD_OUT_SEED)
    assert synthetic.HELD_OUT_SEED != synthetic.TUNING_SEED
    for (_, tuning), (name, other) in zip(broad_clean, held, strict=True):
        assert name.startswith(f"broad-s{synthetic.HELD_OUT_SEED}-")
        assert not np.array_equal(tuning.image, other.image)
        assert tuning.gt.shape != other.gt.shape or not np.allclose(tuning.gt, other.gt)
    # Nor does it share a random stream with the original generator's scenes.
    old_image, _ = synthetic.make_scene(np.random.default_rng([synthetic.HELD_OUT_SEED, 0]))
    assert not np.array_equal(old_image, held[0][1].image[:, :, 0])


def test_broad_scenes_hold_every_element(broad_clean: list) -> None:
    labels = set()
    for _, scene in broad_clean:
        assert scene.gt.shape == (scene.labels.shape[0], 4)
        lengths = scoring.segment_lengths(scene.gt)
        assert lengths.min() >= synthetic.BROAD_MIN_GT
        labels |= set(scene.labels.tolist())
        short = lengths[scene.labels == "short sides"]
        assert short.size > 0
        assert short.max() <= 32.0  # small polygons of radius up to 16 px
        assert scene.ignore.any()  # the curved outlines
    assert labels == set(synthetic.BROAD_KINDS) - {"ellipse"}


def test_broad_gt_lies_on_edges_and_outside_the_ignore_band(broad_clean: list) -> None:
    """On the clean render every straight side other than a thin bar's is a step of at
    least 6 gray levels (12 minus the gradients), and no side midpoint is in the mask."""
    for name, scene in broad_clean:
        gray = scene.image[:, :, 0]
        contrast = scoring.segment_contrast(gray, scene.gt)
        wide = scene.labels != "thin bars"
        assert contrast[wide].min() >= 6, f"{name}: weakest side {contrast[wide].min():.1f}"
        mid = (scene.gt[:, :2] + scene.gt[:, 2:]) / 2
        ix, iy = np.rint(mid[:, 0]).astype(int), np.rint(mid[:, 1]).astype(int)
        assert not scene.ignore[iy, ix].any()
        # Off every side, 4 px out, the image is not masked either (the band is narrow).
        assert scene.ignore.mean() < 0.05


def test_thin_bars_are_one_to_three_px_wide(broad_clean: list) -> None:
    for _, scene in broad_clean:
        bars = scene.gt[scene.labels == "thin bars"]
        assert bars.shape[0] % 2 == 0
        for k in range(0, bars.shape[0], 2):
            a, b = bars[k], bars[k + 1]  # the two long sides of one bar, in order
            d = np.array([a[2] - a[0], a[3] - a[1]])
            n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
            width = abs(float(np.dot(b[:2] - a[:2], n)))
            assert 1.0 <= width <= 3.0


def test_broad_rectangle_renders_exactly_where_its_ground_truth_is() -> None:
    """The region renderer and its sides agree: a pixel-aligned square comes out exact."""
    canvas = np.full((40 * 4, 40 * 4), 100.0, dtype=np.float32)
    square = np.array([[9.5, 9.5], [29.5, 9.5], [29.5, 29.5], [9.5, 29.5]])
    synthetic._fill_regions(canvas, [synthetic._polygon_region(square, 200.0, (0.0, 0.0))], 4)
    image = canvas.reshape(40, 4, 40, 4).mean(axis=(1, 3))
    assert np.all(image[10:30, 10:30] == 200.0)
    assert image[9, 10:30].max() == 100.0
    assert image[10:30, 30].max() == 100.0


def _distance_to_segments(pts: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Distance from each point (K, 2) to the nearest of the segments (M, 4)."""
    a, b = seg[None, :, :2], seg[None, :, 2:]
    ab = b - a
    t = np.sum((pts[:, None, :] - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-12)
    foot = a + np.clip(t, 0, 1)[..., None] * ab
    return np.linalg.norm(pts[:, None, :] - foot, axis=-1).min(axis=1)


def test_every_broad_edge_is_ground_truth_or_ignored(broad_clean: list) -> None:
    """Nothing else in a clean broadened scene is an edge: every pixel with a strong
    gradient lies on a ground truth side or inside the ignore band of a curved outline
    (short of the corners of sides under 6 px and the 1-3 px ends of thin bars)."""
    for name, scene in broad_clean:
        gray = scene.image[:, :, 0].astype(np.float64)
        gy, gx = np.gradient(gray)
        ys, xs = np.nonzero(np.hypot(gx, gy) > 4.0)
        edge = np.column_stack([xs, ys]).astype(np.float64)
        explained = scene.ignore[ys, xs] | (_distance_to_segments(edge, scene.gt) <= 2.0)
        share = explained.mean()
        assert share >= 0.98, f"{name}: {1 - share:.1%} of edge pixels have no ground truth"
        # The background (gradient, texture, grain) alone has no such edges.
        far = _distance_to_segments(edge, scene.gt) > 6.0
        assert (far & ~scene.ignore[ys, xs]).mean() < 0.02
