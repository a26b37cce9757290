"""The WebGL2 detector through the harness: stage-by-stage and end-to-end parity with the NumPy
reference, geometry at every angle, determinism across launches, bad input."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from harness import Harness, HarnessError, synthetic
from harness import reference as ref

from .conftest import (
    clean_rectangle,
    dark_phone_frame,
    photo,
    photo_names,
    reports_per_side,
    with_noise,
)

pytestmark = pytest.mark.browser
# The tests marked `engines` run in every engine of the matrix (tests/conftest.py): a
# representative subset (whole-pipeline parity, every stage, async read-back, errors), so that
# the matrix fits CI's time.
engines = pytest.mark.engines

INTS = ref.INT_FIELDS
# Float fields: both sides compute in float32 with the same operation order; the GPU's atan
# and its evaluation of the contrast samples differ in the last bits. Measured on the parity
# images in every engine of the matrix: endpoints, length and rms bit-identical; angle
# ≤ 2.2e-4° (Mesa llvmpipe; SwiftShader 6.1e-5°), score ≤ 6.1e-5, contrast ≤ 3.1e-5. The
# tolerances leave 5–50× that for GPUs not measured (README: what is the same everywhere).
FLOAT_TOLERANCE = {
    "x1": 1e-3,
    "y1": 1e-3,
    "x2": 1e-3,
    "y2": 1e-3,
    "length": 2e-3,
    "angle": 1e-2,
    "score": 1e-2,
    "contrast": 1e-2,
    "rms": 1e-3,
    "nfa": 1e-2,  # -log10 NFA: the GPU's log and exp (the score's weight) differ in the last bits
}


def parity_images() -> list[tuple[str, np.ndarray]]:
    cases = [(name, photo(name)) for name in photo_names()]
    for level, count in (("clean", 4), ("low", 6), ("high", 4)):
        for name, image, _ in synthetic.benchmark_set(level, count=count, seed=3):
            cases.append((f"{level}-{name}", image))
    cases.append(("edge-33", synthetic.edge_at_angle(33).image))
    cases.append(("circle", synthetic.circle(radius=70)))
    return cases


_REFERENCE: dict[str, np.ndarray] = {}


def reference_segments(label: str, image: np.ndarray) -> np.ndarray:
    """The NumPy twin's line list of a parity image, computed once for every engine."""
    if label not in _REFERENCE:
        _REFERENCE[label] = ref.detect(image)
    return _REFERENCE[label]


def assert_same_segments(
    gpu: np.ndarray, cpu: np.ndarray, label: str, seen: dict[str, float] | None = None
) -> None:
    """Same count and integer fields, floats within FLOAT_TOLERANCE (the largest difference of
    each float field goes into ``seen``)."""
    assert gpu.shape == cpu.shape, f"{label}: {len(gpu)} segments on the GPU, {len(cpu)} in NumPy"
    for i, name in enumerate(ref.FIELDS):
        if name in INTS:
            np.testing.assert_array_equal(gpu[:, i], cpu[:, i], err_msg=f"{label}: {name}")
        else:
            diff = np.abs(gpu[:, i] - cpu[:, i])
            if name == "angle":
                diff = np.minimum(diff, 360.0 - diff)
            worst = float(diff.max(initial=0.0))
            if seen is not None:
                seen[name] = max(seen.get(name, 0.0), worst)
            assert worst <= FLOAT_TOLERANCE[name], f"{label}: {name} differs by {worst}"


@engines
def test_gpu_matches_reference_on_twenty_images(
    harness: Harness, engine: str, float_differences: dict[str, dict[str, float]]
) -> None:
    cases = parity_images()
    assert len(cases) >= 20
    total = 0
    seen = float_differences.setdefault(engine, {})
    for label, image in cases:
        gpu = harness.detect(image)
        cpu = reference_segments(label, image)
        assert_same_segments(gpu.segments, cpu, label, seen)
        total += len(cpu)
    assert total > 2000, "the parity set should hold many segments"


@engines
def test_gpu_reports_sides_at_a_layer_boundary_exactly_once(harness: Harness, engine: str) -> None:
    # The start flag's exact axis test (scan.last) on every engine: see test_reference.
    image, sides = synthetic.squares_at_layer_boundary(28)
    counts = reports_per_side(harness.detect(image).segments, sides)
    assert counts.min() == 1, f"{(counts == 0).sum()} of {len(sides)} sides not reported"
    assert counts.max() == 1, f"{(counts > 1).sum()} of {len(sides)} sides reported twice"


FAINT = {"faintThreshold": 14}


@functools.cache
def faint_cases() -> tuple[tuple[str, np.ndarray, np.ndarray, int], ...]:
    """The photos and low-noise scenes with faintThreshold 14: image, the twin's line list and
    its length at the default (no adaptation), computed once for every engine."""
    cases = [(label, image) for label, image in parity_images() if not label.startswith("high")]
    return tuple(
        (label, image, ref.detect(image, FAINT), len(reference_segments(label, image)))
        for label, image in cases
    )


@engines
def test_gpu_matches_reference_with_the_faint_threshold(harness: Harness, engine: str) -> None:
    # The quiet-frame switch (passes noise.tiles, noise) is off by default: this is its parity.
    # The result reports the threshold each frame took (14 on a quiet one, else 30).
    changed, took = 0, set()
    for label, image, cpu, default_count in faint_cases():
        gpu = harness.detect(image, FAINT)
        assert_same_segments(gpu.segments, cpu, f"{label} (faintThreshold 14)")
        quiet = ref.frame_noise(ref.luminance(image))[0]
        assert gpu.threshold == (14 if quiet else 30), label
        took.add(gpu.threshold)
        changed += len(cpu) != default_count
    assert changed >= 3, "faintThreshold 14 should change the line list of several quiet frames"
    assert took == {14, 30}, "both thresholds should be taken"


@engines
def test_a_clean_frame_takes_the_clean_threshold_on_the_gpu(harness: Harness) -> None:
    # A rectangle 10 grey levels above a noiseless ground (a clean frame): by default it takes
    # cleanThreshold (14) and its four sides are found, as in the twin; with cleanThreshold at
    # threshold it takes 30 and finds none. A frame with noise of σ 2 (quiet, not clean) keeps
    # 30 whatever cleanThreshold says.
    clean = clean_rectangle()
    found = harness.detect(clean)
    assert_same_segments(found.segments, ref.detect(clean), "clean rectangle")
    assert found.threshold == 14
    assert len(found.segments) == 4
    off = harness.detect(clean, {"cleanThreshold": 30})
    assert off.threshold == 30
    assert len(off.segments) == 0
    assert harness.detect(with_noise(clean), {"cleanThreshold": 1}).threshold == 30


@engines
def test_a_clean_frame_takes_the_clean_strength_cut_on_the_gpu(harness: Harness) -> None:
    # As the twin's test: a 14 px square 10 grey levels up on a clean frame, whose sides'
    # strength (≈ 0.56) is under minScore, is kept by cleanMinScore (0) and pass nfa's test, on
    # the merged list and on the fitted one (mergeGap -1); cleanMinScore 0.75 cuts it again, and
    # a frame that is not clean ignores cleanMinScore.
    clean = clean_rectangle(square=True)
    for options, count in (({}, 8), ({"mergeGap": -1}, 8), ({"cleanMinScore": 0.75}, 4)):
        found = harness.detect(clean, options).segments
        assert_same_segments(found, ref.detect(clean, options), f"clean square {options}")
        assert len(found) == count, options
    quiet = with_noise(clean)
    ignored = harness.detect(quiet, {"cleanMinScore": 1e6}).segments
    assert_same_segments(ignored, harness.detect(quiet).segments, "σ 2: not clean")


STAGES = [
    "gradient",
    "atoms",
    "index",
    "links",
    "scan.a0",
    "scan.b0",
    "scan.a1",
    "scan.b1",
]


@functools.cache
def stage_case(name: str) -> tuple[np.ndarray, ref.Stages]:
    """An image and the NumPy twin's stages of it (computed once for every engine)."""
    if name == "scene":
        image = synthetic.benchmark_set("low", count=1, seed=5)[0][1]
    else:
        image = photo(name)
    return image, ref.run(image)


@engines
@pytest.mark.parametrize("name", ["building.jpg", "left01.jpg", "scene"])
def test_every_stage_matches_the_reference(harness: Harness, name: str) -> None:
    image, st = stage_case(name)
    gpu = harness.stages(image, STAGES)
    g = gpu["gradient"]
    np.testing.assert_array_equal(g[..., 0], st.gx)
    np.testing.assert_array_equal(g[..., 1], st.gy)
    a = gpu["atoms"]
    np.testing.assert_array_equal(a[..., 2].astype(np.int32), st.atoms.bin)
    np.testing.assert_allclose(a[..., :2], st.atoms.offset, atol=1e-6)
    np.testing.assert_array_equal(gpu["links"][..., :2], st.succ)
    atom = st.atoms.bin >= 0
    assert atom.sum() > 1000
    # The index map (four pixels per texel on the GPU): each atom's rank in HistoPyramid (Morton)
    # order and its bin; -1 elsewhere.
    index = gpu["index"]
    ys, xs = np.nonzero(atom)
    rank = np.empty(len(xs), np.int64)
    rank[np.argsort(ref.morton_order(xs, ys), kind="stable")] = np.arange(len(xs))
    np.testing.assert_array_equal(index[ys, xs, 0], rank)
    np.testing.assert_array_equal(index[..., 1], st.atoms.bin)
    assert (index[..., 0][~atom] == -1).all()
    for slot in (0, 1):
        sa, sb = gpu[f"scan.a{slot}"], gpu[f"scan.b{slot}"]
        np.testing.assert_array_equal(sa[..., 0][atom], st.scan.nxt[..., slot][atom])
        np.testing.assert_array_equal(sa[..., 1][atom], st.scan.last[..., slot][atom])
        np.testing.assert_array_equal(sa[..., 2][atom], st.scan.n[..., slot][atom])
        mean_x = sa[..., 3].view(np.float32)[atom]
        np.testing.assert_allclose(mean_x, st.scan.mean[..., slot, 0][atom], atol=1e-3)
        cov = sb[..., 1:].view(np.float32)[atom]
        np.testing.assert_allclose(cov, st.scan.cov[..., slot, :][atom], rtol=1e-4, atol=1e-2)


PER_FRAME = {"blur": 3}


@functools.cache
def per_frame_cases() -> tuple[tuple[str, np.ndarray], ...]:
    """Frames for `blur` 3: a noisy one (the 9x9), two sharp photos, two that keep the 7x7,
    box.png blurred (its texture reads as noise: the 9x9), a flat frame (clean, no strong
    sample: the 5x5) and sizes that are not multiples of the 16 px sample grid."""
    rng = np.random.default_rng(4)
    soft_box = synthetic.gaussian_blur(photo("box.png"), 1.5)
    small = np.where(rng.random((13, 21)) < 0.5, 40, 200).astype(np.uint8)
    # A noisy frame (σ 12) that takes the 9x9: a blurred black-to-white step whose white side
    # drives the 9x9's S·L to its bound, 128 × 255, and dark and bright squares.
    step = np.zeros((90, 131))
    step[:, 60:] = 255
    step[20:50, 10:40], step[40:70, 80:110] = 200, 40
    noisy = synthetic.gaussian_blur(step, 2.0) + rng.normal(0, 12, step.shape)
    return (
        ("noisy step", np.clip(np.rint(noisy), 0, 255).astype(np.uint8)),
        ("dark phone frame", dark_phone_frame()),  # clean by the 2×2 blocks, not by the 4×4's
        ("box.png", photo("box.png")),
        ("sudoku.png", photo("sudoku.png")),
        ("left01.jpg", photo("left01.jpg")),
        ("building.jpg", photo("building.jpg")),
        ("box.png blurred", np.clip(np.rint(soft_box), 0, 255).astype(np.uint8)),
        ("flat", np.full((37, 45), 90, np.uint8)),
        ("13x21", small),
        ("1x9", small[:9, :1]),
    )


@engines
def test_the_per_frame_kernel_matches_the_reference(harness: Harness) -> None:
    # `blur` 3: passes noise.tiles and noise count the frame's noise blocks and edge width, and
    # the gradient passes take the 5x5, the 7x7 or the 9x9 kernel from the noise texel's z, as
    # the twin's noise_counts, edge_width_counts and frame_kernel decide. All three are taken,
    # and the result says which (its `kernel`: the width, 5, 7 or 9).
    kernels = set()
    for label, image in per_frame_cases():
        out = harness.stages(image, ["gradient", "noise.tiles", "noise"], PER_FRAME)
        luma = ref.luminance(image)
        kernel = ref.frame_kernel(luma, 3)
        kernels.add(kernel)
        counts = out["noise.tiles"].reshape(-1, 4).sum(axis=0)
        assert tuple(counts[:2]) == ref.noise_counts(luma)[:2], label  # the clean bound's
        assert tuple(counts[2:]) == ref.edge_width_counts(luma), label
        assert out["noise"][0, 0, 2] == kernel, label
        gx, gy = ref.gradient(luma, kernel)
        np.testing.assert_array_equal(out["gradient"][..., 0], gx, err_msg=f"{label} gx")
        np.testing.assert_array_equal(out["gradient"][..., 1], gy, err_msg=f"{label} gy")
        gpu, cpu = harness.detect(image, PER_FRAME), ref.run(image, PER_FRAME)
        assert_same_segments(gpu.segments, cpu.segments, label)
        assert gpu.kernel == cpu.kernel == 2 * kernel + 3, label
    assert kernels == {1, 2, 3}


@pytest.mark.parametrize("blur", [0, 1, 2])
def test_gradient_matches_the_reference_for_every_kernel(harness: Harness, blur: int) -> None:
    # Widths that are not multiples of 4: the gradient passes pack four pixels per texel and
    # clamp the row at the border; a 1-pixel-wide image has three empty lanes. Full-contrast
    # noise drives the gradient to its largest values, which must still fit their 16 bits.
    rng = np.random.default_rng(blur)
    for width, height in ((83, 61), (1, 9), (6, 5), (4, 3), (9, 7)):
        image = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
        image[:, : width // 2] //= 3  # an edge, so there are atoms and segments too
        if width == 9:
            image = np.where(rng.random((height, width)) < 0.5, 0, 255).astype(np.uint8)
        out = harness.stages(image, ["gradient", "atoms"], {"blur": blur})
        gpu = out["gradient"]
        luma = ref.luminance(image)
        gx, gy = ref.gradient(luma, blur)
        size = f"{width}x{height}"
        np.testing.assert_array_equal(gpu[..., 0], gx, err_msg=f"{size} gx")
        np.testing.assert_array_equal(gpu[..., 1], gy, err_msg=f"{size} gy")
        np.testing.assert_array_equal(gpu[..., 2], gx * gx + gy * gy)
        # The bins come from 3×3 sums that reach past the border and across texels.
        bins = ref.run(image, {"blur": blur}).atoms.bin
        np.testing.assert_array_equal(out["atoms"][..., 2].astype(np.int32), bins, err_msg=size)
    photo_image = photo("building.jpg")
    options = {"blur": blur}
    found = harness.detect(photo_image, options)
    assert_same_segments(
        found.segments, ref.detect(photo_image, options), f"building.jpg blur {blur}"
    )
    assert found.kernel == 2 * blur + 3  # a fixed kernel's width, reported as the frame's


def test_tables_are_the_same_in_javascript_and_python(harness: Harness) -> None:
    for bins, gap in [(24, 2), (32, 1), (8, 0), (64, 3)]:
        js = harness.evaluate(
            """async ([bins, gap]) => {
                    const t = await import('./lib/tables.js');
                    return {offsets: t.layerOffsets(bins, gap),
                            boundaries: t.sectorBoundaries(bins),
                            axes: t.binVectors(bins).axes};
                }""",
            [bins, gap],
        )
        np.testing.assert_array_equal(np.array(js["offsets"]), ref.layer_offsets(bins, gap))
        np.testing.assert_array_equal(np.array(js["boundaries"]), ref.sector_boundaries(bins))
        np.testing.assert_array_equal(np.array(js["axes"]), ref.bin_axes(bins))


def test_pointer_jumping_schedules_are_the_same_in_javascript_and_python(
    harness: Harness,
) -> None:
    # The float moments combine in the schedule's order, so parity needs the same schedule; and
    # each must cover its longest chain, or a long run would come out cut.
    sizes = [(1, 1), (2, 1), (5, 3), (16, 16), (37, 23), (640, 480), (1280, 720), (4096, 4096)]
    lengths = [1, 2, 3, 4, 9, 10, 81, 82, 4097, 65537]
    js = harness.evaluate(
        """async ([sizes, lengths]) => {
                const m = await import('./lib/linemaps.js');
                return {scan: sizes.map(([w, h]) => m.scanSchedule(w, h)),
                        merge: lengths.map((n) => m.mergeSchedule(n))};
            }""",
        [sizes, lengths],
    )
    for (w, h), schedule in zip(sizes, js["scan"], strict=True):
        assert schedule == ref.scan_schedule(w, h), (w, h)
        assert int(np.prod(np.array(schedule) + 1)) >= w + h, (w, h, schedule)
        assert schedule[-1] == ref.LEAP_JUMPS  # scan.last leaps and flags the starts
    for n, schedule in zip(lengths, js["merge"], strict=True):
        assert schedule == ref.merge_schedule(n), n
        assert int(np.prod(np.array(schedule) + 1)) >= n, (n, schedule)
    assert ref.scan_schedule(640, 480) == [2, 2, 2, 8, 8]
    assert ref.merge_schedule(4097) == [64, 64]  # merge.step, merge.out


def test_an_edge_at_every_degree_is_one_accurate_segment(harness: Harness) -> None:
    failures = []
    for angle in range(360):
        scene = synthetic.edge_at_angle(angle, length=300, size=400)
        d = harness.detect(scene.image)
        # The bright rectangle lies right of the edge's direction; the detector keeps the
        # bright side on the left, so it reports the edge from its second end to its first.
        (ex2, ey2), (ex1, ey1) = np.asarray(scene.edge, float).reshape(2, 2)
        lines = d.lines.astype(float)
        # Same orientation only: the direction carries the polarity.
        err = np.maximum(
            np.hypot(lines[:, 0] - ex1, lines[:, 1] - ey1),
            np.hypot(lines[:, 2] - ex2, lines[:, 3] - ey2),
        )
        near = np.nonzero(err < 20)[0]
        truth = np.degrees(np.arctan2(ey2 - ey1, ex2 - ex1)) % 360
        if len(near) != 1:
            failures.append(f"{angle}°: {len(near)} segments on the edge")
            continue
        i = near[0]
        angle_error = abs((d.column("angle")[i] - truth + 180) % 360 - 180)
        if err[i] >= 1.0 or angle_error >= 0.5:
            failures.append(f"{angle}°: endpoint error {err[i]:.2f} px, angle {angle_error:.3f}°")
    assert not failures, f"{len(failures)} of 360 angles fail: " + "; ".join(failures[:20])


def broken_edge(angle: float, notch_at: float) -> tuple[np.ndarray, np.ndarray]:
    """A 700 px step edge across a 1000×760 image, notched 6 px wide at ``notch_at`` of its
    length: two collinear pieces, one of them long, for the merge's spatial lookup."""
    a = np.deg2rad(angle)
    d, n = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    c = np.array([499.5, 379.5])
    p1, p2 = c - d * 350, c + d * 350
    body = np.array([p1, p2, p2 + n * 40, p1 + n * 40])
    q = p1 + d * 700 * notch_at
    notch = np.array([q - d * 3 - n, q + d * 3 - n, q + d * 3 + n * 8, q - d * 3 + n * 8])
    image = synthetic.render_polygons(1000, 760, 60.0, [(body, 190.0), (notch, 60.0)])
    return image, np.concatenate([p1, p2])


@pytest.mark.parametrize(("angle", "notch_at"), [(37.0, 0.85), (37.0, 0.15), (270.0, 0.9)])
def test_merge_finds_a_partner_that_starts_far_away(
    harness: Harness, angle: float, notch_at: float
) -> None:
    # The long piece starts ~600 px behind the short one's start: the predecessor search (a
    # cone behind the start, walked block by block) must reach that far, as all pairs would.
    image, edge = broken_edge(angle, notch_at)
    truth = edge.reshape(2, 2)

    def error(segments: np.ndarray) -> float:
        """Endpoint error of the segment nearest the whole notched edge."""
        return min(
            min(np.abs(e - truth).max(), np.abs(e[::-1] - truth).max())
            for e in segments[:, :4].reshape(-1, 2, 2)
        )

    assert error(harness.detect(image, {"mergeGap": -1}).segments) > 20, "the notch splits it"
    merged = harness.detect(image, {"mergeGap": 12}).segments
    assert_same_segments(merged, ref.detect(image, {"mergeGap": 12}), f"{angle}° {notch_at}")
    assert error(merged) < 2.0, f"no segment spans the notched edge {edge}: {merged[:, :4]}"


def test_merge_joins_chains_longer_than_one_pass_of_jumps(harness: Harness) -> None:
    # A bar cut every 32 px by a 2 px gap (Sobel, no fill-in): each of its long edges is 70
    # pieces, more than one pass of the merge's pointer jumping reaches (65), so its second
    # pass must carry every chain to its end.
    image = np.full((60, 2300), 40, np.uint8)
    image[20:40, 20:2280] = 200
    for x in range(40, 2280, 32):
        image[16:44, x : x + 2] = 40
    options = {"gap": 0, "blur": 0}
    pieces = harness.detect(image, {**options, "mergeGap": -1}).segments
    assert (pieces[:, 4] >= 25).sum() == 2 * 70
    merged = harness.detect(image, options).segments
    assert_same_segments(merged, ref.detect(image, options), "cut bar")
    long = merged[merged[:, 4] > 2000]
    assert len(long) == 2, merged[:, :5]  # the bar's top and bottom edges, whole
    np.testing.assert_allclose(np.sort(long[:, [0, 2]], axis=1), [[19.5, 2279.5]] * 2, atol=1.0)


def test_merge_is_exact_with_more_long_segments_than_its_long_list_holds(
    harness: Harness,
) -> None:
    # merge.reach lists at most LONG_CAP (256) absorbers longer than LONG_SPLIT (128 px); with
    # more, merge.absorb and merge.winner search their whole cones instead. Slightly tilted
    # stripes with noise give ~500 such edges (and short double reports along them).
    rng = np.random.default_rng(5)
    stripes = []
    for k in range(250):
        y = 6.0 + 6.0 * k
        stripes.append(([(20.0, y), (980.0, y + 9.0), (980.0, y + 12.0), (20.0, y + 3.0)], 200.0))
    clean = synthetic.render_polygons(1000, 1530, 60.0, stripes)
    image = synthetic.degrade(clean, "low", rng)
    unmerged = ref.detect(image, {"mergeGap": -1})
    long = int((unmerged[:, ref.FIELDS.index("length")] > 128.0).sum())
    assert long > 256, f"only {long} long segments: the fallback is not exercised"
    assert_same_segments(harness.detect(image).segments, ref.detect(image), "stripes")


def test_min_score_drops_short_faint_segments_only(harness: Harness) -> None:
    # Two 16 px squares: one faint (contrast 30: each side scores about 16 × 30 / 255 ≈ 1.9,
    # above minScore's default but below 2.2), one strong (contrast 120), and a long faint edge
    # (200 px at contrast 30 scores ≈ 24). All are clean, so the NFA test keeps every side, and
    # the frame is clean, so its strength cut is cleanMinScore's, and minScore does not count.
    image = np.full((120, 300), 100, np.uint8)
    image[30:46, 30:46] = 130
    image[30:46, 90:106] = 220
    image[80:120, 50:250] = 130

    def sides(segments: np.ndarray, x0: int, x1: int, y0: int, y1: int) -> int:
        mid = (segments[:, 0:2] + segments[:, 2:4]) / 2
        inside = (mid[:, 0] >= x0) & (mid[:, 0] <= x1) & (mid[:, 1] >= y0) & (mid[:, 1] <= y1)
        return int(np.count_nonzero(inside))

    for options in (
        {},
        {"cleanMinScore": 0.75},
        {"cleanMinScore": 2.2},
        {"cleanMinScore": 2.2, "mergeGap": -1},
        {"minScore": 2.2},
        {"mergeGap": -1},
    ):
        got = harness.detect(image, options).segments
        assert_same_segments(got, ref.detect(image, options), f"{options}")
        # minScore cuts the strength (length × contrast / 255, before the NFA test), not the
        # reported score (the rank): what it cuts shows in which sides are left.
        opts = ref.validate_options(options)
        faint = sides(got, 25, 51, 25, 51)
        assert sides(got, 85, 111, 25, 51) == 4, f"{options}: the strong square has 4 sides"
        assert sides(got, 45, 255, 75, 85) == 1, f"{options}: the long faint edge is kept"
        cut = opts["cleanMinScore"]
        assert faint == (4 if cut < 1.9 else 0), f"{options}: {faint} faint sides"


@engines
def test_the_rank_puts_straight_edges_before_bent_runs(harness: Harness) -> None:
    # A square of 60 px sides at contrast 40 beside a disc of radius 75 at contrast 150, with
    # a little noise. A layer holds 45° of directions, so runs follow the disc's outline and
    # their fitted segments are chords a pixel or more off the curve (rms ≈ 1.1): no line of
    # the scene. By strength (length × contrast / 255, the rank before) such a chord outranks
    # the square's sides; by the rank, whose straightness weight takes it down to 0.1, it comes
    # after all of them (12 against 3 on the twin). nfa is -log10 NFA: at least 1 (the test's
    # ε = 0.1) on every reported segment, and far above it on a clean side. On the 7x7 kernel:
    # this unblurred frame is sharp, and the 5x5 kernel, which `blur` 3 would take, breaks the
    # disc's outline into 25 px chords straight to 0.1 px rms, high-contrast lines by any
    # local measure, which no straightness weight can tell from the square's sides.
    h, w = 160, 320
    yy, xx = np.mgrid[0:h, 0:w]
    image = np.full((h, w), 100.0)
    image[(xx - 80) ** 2 + (yy - 80) ** 2 <= 75 * 75] += 150
    image[50:110, 210:270] += 40
    image += np.random.default_rng(0).normal(0, 4, image.shape)
    image = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    options = {"blur": 2}
    got = harness.detect(image, options)
    assert_same_segments(got.segments, ref.detect(image, options), "square and disc")
    x = np.minimum(got.column("x1"), got.column("x2"))
    square, disc = x > 180, x < 160
    assert square.sum() == 4, f"{square.sum()} sides"
    assert disc.sum() >= 2, f"{disc.sum()} chords"
    score, nfa = got.column("score"), got.column("nfa")
    strength = got.column("length") * got.column("contrast") / 255
    assert strength[disc].max() > strength[square].min(), "the probe must need the new rank"
    assert score[square].min() > 3 * score[disc].max()
    assert (nfa >= 1).all()
    assert nfa[square].min() > 20


@engines
def test_nfa_keeps_what_the_twin_keeps_at_every_epsilon(harness: Harness) -> None:
    # The NFA decision on the GPU is the twin's: k and n are integer counts from the same
    # sample positions, log10 NFA the same float32 formula (the GPU's log differs in the last
    # bits). At thresholds between consecutive values of log10 NFA over the list (taken on the
    # final segments; the test itself judges them before their ends are extended, which moves
    # the values a little) the GPU must keep exactly the entries the twin keeps, and each
    # threshold must cut: more segments at every larger one.
    image = synthetic.benchmark_set("high", count=1, seed=3)[0][1]
    every = ref.run(image, {"logEpsilon": 1000})
    lognfa = np.unique(ref.segment_log10_nfa(every.segments, every.luma, 16))
    assert len(lognfa) > 40, "too few distinct values to test thresholds between them"
    kept = []
    for q in (0.1, 0.3, 0.5, 0.7, 0.9):
        j = int(q * (len(lognfa) - 1))
        assert float(lognfa[j + 1] - lognfa[j]) > 1e-3, "thresholds need room for the GPU's log"
        epsilon = float(lognfa[j] + lognfa[j + 1]) / 2
        got = harness.detect(image, {"logEpsilon": epsilon}).segments
        assert_same_segments(got, ref.detect(image, {"logEpsilon": epsilon}), f"{epsilon:.4f}")
        kept.append(len(got))
    assert kept == sorted(set(kept)), f"kept {kept}: every larger threshold keeps more"


def test_same_bytes_across_launches() -> None:
    image = photo("building.jpg")
    results = []
    for _ in range(2):
        with Harness() as h:
            results.append(h.detect(image).segments.tobytes())
            results.append(h.detect(image).segments.tobytes())
    assert len(results[0]) > 1000
    assert len(set(results)) == 1


@engines
def test_bad_options_are_named(harness: Harness) -> None:
    image = photo("box.png")
    with pytest.raises(HarnessError, match='unknown option "bogus"'):
        harness.detect(image, {"bogus": 1})
    with pytest.raises(HarnessError, match=r'option "gap" must be in \[0, 3\], got 7'):
        harness.detect(image, {"gap": 7})
    with pytest.raises(HarnessError, match='option "angleBins" must be an integer'):
        harness.detect(image, {"angleBins": 12.5})
    # A refused option leaves the detector as it was.
    assert len(harness.detect(image)) > 0


@pytest.mark.parametrize("shape", [(1, 1), (1, 5), (7, 1), (3, 3), (64, 48)])
def test_empty_and_uniform_images(harness: Harness, shape: tuple[int, int]) -> None:
    for value in (0, 128, 255):
        d = harness.detect(np.full(shape, value, np.uint8))
        assert len(d) == 0
        assert (d.width, d.height) == (shape[1], shape[0])


def test_max_segments_caps_the_line_list(harness: Harness) -> None:
    image = photo("sudoku.png")
    # The cap applies to the list before the score cut and the NFA test: turn both off
    # (logEpsilon 1000 keeps every segment) to compare prefixes.
    unfiltered = {"mergeGap": -1, "minScore": 0, "logEpsilon": 1000}
    full = harness.detect(image, unfiltered)
    capped = harness.detect(image, {**unfiltered, "maxSegments": 10})
    assert len(full) > 10
    np.testing.assert_array_equal(capped.segments, full.segments[:10])


@pytest.mark.slow
def test_a_4096_square_image(harness: Harness) -> None:
    image = np.full((4096, 4096), 60, np.uint8)
    image[1000:3000, 1200:2600] = 200
    d = harness.detect(image)
    assert len(d) == 4
    corners = {(1199.5, 999.5), (2599.5, 999.5), (1199.5, 2999.5), (2599.5, 2999.5)}
    for x1, y1, x2, y2 in d.lines:
        for x, y in ((x1, y1), (x2, y2)):
            assert min(np.hypot(x - cx, y - cy) for cx, cy in corners) < 1.5


@engines
def test_async_read_back_gives_the_same_line_list(harness: Harness) -> None:
    harness.call("recreate", {})  # a fresh detector: its node list starts small
    image = photo("sudoku.png")
    expected = harness.detect_raw(image)
    first = harness.detect_raw(image, method="detectAsync")
    second = harness.detect_raw(image, method="detectAsync")
    assert second["truncated"] is False
    np.testing.assert_array_equal(second["segments"], expected["segments"])
    for key in ("kernel", "threshold"):  # what the frame took, read with the list
        assert first[key] == second[key] == expected[key], key
    if not first["truncated"]:
        np.testing.assert_array_equal(first["segments"], expected["segments"])


def test_async_merge_is_exact_when_a_frame_has_more_segments_than_the_last(
    harness: Harness,
) -> None:
    # detectAsync scatters merge.mark's points only for as many segments as the last frame
    # had (and a margin), and reads that many rows of the list with the counts first; a frame
    # with many more must still merge and read back exactly as detect() does.
    big = photo("building.jpg")
    small = np.full(big.shape[:2], 40, np.uint8)
    small[200:240, 300:340] = 220  # one small square: four short segments
    for image in (small, big, big, small):
        want = harness.detect_raw(image)
        got = harness.detect_raw(image, method="detectAsync")
        assert got["truncated"] is False
        np.testing.assert_array_equal(got["segments"], want["segments"])


def test_detect_is_exact_after_smaller_frames(harness: Harness) -> None:
    # detect() does not wait for the atom count on the way: it runs over the node list the
    # frames before needed (and runs once more when this frame has more atoms), scatters
    # merge.mark's points for the last frame's list and reads as many rows of the list with
    # the counts as the last frame's filled (and the rest once more). A frame with many more
    # atoms and segments than the one before must still give exactly what a fresh detector
    # gives.
    big = photo("building.jpg")
    small = np.full(big.shape[:2], 40, np.uint8)
    small[200:240, 300:340] = 220  # one small square: few atoms, four short segments
    harness.call("recreate", {})
    want = harness.detect_raw(big)
    harness.call("recreate", {})
    assert len(harness.detect_raw(small)["segments"]) == 4
    got = harness.detect_raw(big)
    assert got["atoms"] == want["atoms"] > 10 * 4 * 40
    assert len(want["segments"]) > 500
    np.testing.assert_array_equal(got["segments"], want["segments"])


def test_image_larger_than_the_gpu_allows_is_a_clear_error(harness: Harness) -> None:
    limit = harness.info.max_texture_size
    with pytest.raises(HarnessError, match=rf"larger than this GPU's MAX_TEXTURE_SIZE \({limit}\)"):
        harness.detect(np.zeros((1, limit + 1), np.uint8))
    assert len(harness.detect(photo("box.png"))) > 0  # and the detector still works


SOURCES_JS = """async () => {
    const { createLineDetector } = await import('./lib/linemaps.js');
    const canvas = document.createElement('canvas');
    canvas.width = 160; canvas.height = 120;
    const ctx = canvas.getContext('2d');
    ctx.fillStyle = '#333'; ctx.fillRect(0, 0, 160, 120);
    ctx.fillStyle = '#ddd'; ctx.fillRect(30, 25, 90, 60);
    const imageData = ctx.getImageData(0, 0, 160, 120);
    const image = new Image();
    image.src = canvas.toDataURL('image/png');
    await image.decode();
    const bitmap = await createImageBitmap(canvas);
    const detector = await createLineDetector(document.createElement('canvas'));
    const sources = {
        typedArray: { data: new Uint8Array(imageData.data.buffer), width: 160, height: 120 },
        imageData, canvas, image, bitmap,
    };
    const out = {};
    for (const [name, source] of Object.entries(sources)) {
        out[name] = Array.from(detector.detect(source).segments);
    }
    const errors = {};
    const video = document.createElement('video');
    for (const [name, bad] of [['video', video], ['null', null], ['number', 7],
                               ['short', { data: new Uint8Array(10), width: 4, height: 4 }]]) {
        try { detector.detect(bad); errors[name] = null; } catch (e) { errors[name] = e.message; }
    }
    detector.dispose();
    return { out, errors };
}"""


def test_every_kind_of_source_gives_the_same_segments(harness: Harness) -> None:
    result = harness.evaluate(SOURCES_JS)
    out, errors = result["out"], result["errors"]
    reference_list = out["typedArray"]
    assert len(reference_list) >= 4 * 12, "the rectangle's four sides"
    for name, segments in out.items():
        assert segments == reference_list, f"{name} differs from the typed array"
    assert "no frame yet" in errors["video"]
    assert "got null" in errors["null"]
    assert "got number" in errors["number"]
    assert "expected 4×4×4 = 64" in errors["short"]


def regular_polygon(
    sides: int, rotation: float, radius: float = 60.0, size: int = 200, contrast: float = 60.0
):
    """A bright regular polygon on a dark ground, and its sides as (K, 4)."""
    ang = rotation + 2 * np.pi * np.arange(sides) / sides
    poly = size / 2 + radius * np.column_stack([np.cos(ang), np.sin(ang)])
    image = synthetic.render_polygons(size, size, 100.0, [(poly, 100.0 + contrast)])
    return image, np.hstack([poly, np.roll(poly, -1, axis=0)])


def side_found(segments: np.ndarray, side: np.ndarray, tol: float) -> bool:
    """Whether a segment has both ends within ``tol`` px of the side's, in either order."""
    e = segments[:, :4].reshape(-1, 2, 2)
    s = side.reshape(2, 2)
    for ends in (s, s[::-1]):
        d = np.hypot(e[:, :, 0] - ends[:, 0], e[:, :, 1] - ends[:, 1]).max(axis=1)
        if (d < tol).any():
            return True
    return False


@pytest.mark.parametrize("sides", [10, 12])
def test_every_side_of_a_many_sided_polygon_is_its_own_segment(
    harness: Harness, sides: int
) -> None:
    # Turns of 36° and 30°: a layer (two bins, 45°) holds both sides of each corner, so a run
    # would go round it; the corner pass cuts it there. Every side is found to 3 px, and no
    # segment spans two sides.
    for rotation in (0.1, 0.37, 0.71):
        image, truth = regular_polygon(sides, rotation)
        got = harness.detect(image).segments
        assert_same_segments(got, ref.detect(image), f"{sides}-gon at {rotation}")
        side = np.hypot(truth[0, 2] - truth[0, 0], truth[0, 3] - truth[0, 1])
        assert (got[:, 4] < 1.2 * side).all(), f"a segment spans two sides: {got[:, 4].max()}"
        missed = [k for k, t in enumerate(truth) if not side_found(got, t, 3.0)]
        assert not missed, f"{sides}-gon at {rotation}: sides {missed} not found"


@pytest.mark.parametrize(("sides", "contrast", "noise"), [(16, 60.0, 3.0), (12, 24.0, 0.0)])
def test_a_shallow_or_faint_corner_is_cut(
    harness: Harness, sides: int, contrast: float, noise: float
) -> None:
    # A 16-gon turns by 22.5°; with noise (σ 3: the 7×7 kernel) the kernel rounds each corner
    # over about ±4 px, so the corner pass must compare a node's direction with one 8 links
    # on, past the rounding (4 links on, both lay inside it and a run went round the corner).
    # A 12-gon of 24 grey levels on a clean frame is below 3× the threshold; a clean frame's
    # strong edges start at 2×. Every side is its own segment, found to 4 px.
    rng = np.random.default_rng(sides)
    for rotation in (0.1, 0.37, 0.71):
        image, truth = regular_polygon(sides, rotation, contrast=contrast)
        if noise:
            image = np.clip(image + rng.normal(0.0, noise, image.shape), 0, 255).astype(np.uint8)
        label = f"{sides}-gon of {contrast:g} at {rotation}, noise {noise:g}"
        got = harness.detect(image).segments
        assert_same_segments(got, ref.detect(image), label)
        side = np.hypot(truth[0, 2] - truth[0, 0], truth[0, 3] - truth[0, 1])
        assert (got[:, 4] < 1.4 * side).all(), f"{label}: a segment spans two sides"
        missed = [k for k, t in enumerate(truth) if not side_found(got, t, 4.0)]
        assert not missed, f"{label}: sides {missed} not found"


@pytest.mark.parametrize("tip", [10.0, 20.0])
def test_a_segment_reaches_an_acute_tip(harness: Harness, tip: float) -> None:
    # Near a tip the other edge comes within the 1.5 px contrast reach of this one's line, so
    # the end refinement alone stops 3.5-6.5 px short (5.4-6.2 px at 10°, 3.6-3.7 px at 20°
    # before the extension); walking on while the contrast 0.5 px either side holds gets closer.
    reach = {10.0: 4.5, 20.0: 3.0}[tip]
    for rotation in (0.2, 1.1, 2.3):
        t = np.deg2rad(tip)
        pts = np.array([[0.0, 0.0], [80.0, 0.0], [80 * np.cos(t), 80 * np.sin(t)]])
        pts = pts @ synthetic._rotation(rotation).T
        pts += 100.0 - pts.mean(axis=0)
        image = synthetic.render_polygons(200, 200, 100.0, [(pts, 170.0)])
        got = harness.detect(image).segments
        assert_same_segments(got, ref.detect(image), f"{tip}° tip at {rotation}")
        ends = np.concatenate([got[:, 0:2], got[:, 2:4]])
        nearest = np.hypot(*(ends - pts[0]).T).min()
        assert nearest < reach, f"{tip}° tip at {rotation}: nearest end {nearest:.2f} px away"
