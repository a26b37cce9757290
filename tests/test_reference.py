"""The NumPy reference twin on its own: the rules of each stage, without a browser."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from harness import reference as ref
from harness import synthetic

from .conftest import (
    clean_rectangle,
    dark_phone_frame,
    end_errors,
    photo,
    reports_per_side,
    with_noise,
)


def test_float_luma_of_the_shaders_is_the_integer_formula_for_every_colour() -> None:
    # luma.glsl computes Y = (77 R + 150 G + 29 B + 128) >> 8 in float from the fetched unorms
    # k / 255: floor((S + 128.5) / 256) with S the weighted sum. It must give the integer
    # formula (the reference's) for all 2^24 colours, whichever order a GPU sums in, and with
    # unorms a few ulps off k / 255 (a GPU's conversion need not be correctly rounded).
    f32 = np.float32
    k = np.arange(256)
    w = np.array([77 * 255, 150 * 255, 29 * 255], f32)
    for off in (0.0, 4e-7, -4e-7):  # ≈ ±3 ulps
        unorm = (k / f32(255.0) * f32(1.0 + off)).astype(f32)
        r, g = unorm[:, None], unorm[None, :]
        for b in range(256):
            blue = f32(unorm[b] * w[2])
            exact = (77 * k[:, None] + 150 * k[None, :] + 29 * b + 128) >> 8
            sums = (
                (r * w[0] + g * w[1]).astype(f32) + blue,  # left to right
                r * w[0] + (g * w[1] + blue).astype(f32),  # right to left
                (r.astype(np.float64) * w[0] + g * w[1] + blue).astype(f32),  # fused
            )
            for s in sums:
                y = np.floor((s.astype(f32) + f32(128.5)) * f32(1.0 / 256.0)).astype(np.int64)
                np.testing.assert_array_equal(y, exact, err_msg=f"blue {b}, unorm error {off}")


def test_options_are_validated_by_name() -> None:
    with pytest.raises(ValueError, match='unknown option "bogus"'):
        ref.validate_options({"bogus": 1})
    with pytest.raises(ValueError, match=r'option "gap" must be in \[0, 3\], got 9'):
        ref.validate_options({"gap": 9})
    with pytest.raises(ValueError, match='option "minLength" must be an integer'):
        ref.validate_options({"minLength": 2.5})
    with pytest.raises(ValueError, match='option "threshold" must be a number'):
        ref.validate_options({"threshold": "high"})
    assert ref.validate_options({"gap": 0})["gap"] == 0


def test_angle_bins_are_exact_sectors() -> None:
    bins = 24
    angles = np.radians(np.arange(0.3, 360, 1.0))
    # Integer gradients whose edge direction t = (-gy, gx) points at each angle.
    tx, ty = np.round(np.cos(angles) * 500), np.round(np.sin(angles) * 500)
    gx, gy = ty.astype(np.int32), (-tx).astype(np.int32)
    b = ref.angle_bins(gx, gy, bins)
    expected = np.floor(np.degrees(np.arctan2(ty, tx)) % 360 / (360 / bins)).astype(int)
    np.testing.assert_array_equal(b, expected)


def test_layer_offsets_only_move_forward() -> None:
    for bins, gap in [(24, 2), (32, 1), (8, 0)]:
        offsets = ref.layer_offsets(bins, gap)
        for k in range(bins):
            a = np.radians((k + 1) * 360.0 / bins)
            d = np.array([np.cos(a), np.sin(a)])
            real = offsets[k][offsets[k, :, 0] != ref.FAR]
            assert (real @ d > 0).all(), "a backward step could close a cycle"
            ring1 = real[np.abs(real).max(axis=1) == 1]
            assert not (ring1[0] != 0).all(), "ring 1 starts with an axis step"


def segments_near(seg: np.ndarray, p1: tuple, p2: tuple, tol: float = 3.0) -> np.ndarray:
    a, b = np.asarray(p1, float), np.asarray(p2, float)
    d1 = np.hypot(*(seg[:, 0:2] - a).T) + np.hypot(*(seg[:, 2:4] - b).T)
    d2 = np.hypot(*(seg[:, 0:2] - b).T) + np.hypot(*(seg[:, 2:4] - a).T)
    return seg[np.minimum(d1, d2) < 2 * tol]


def row_of_atoms(pattern: str, bins: int = 24) -> ref.Atoms:
    """Atoms along row 5 of a 12×16 map, edge direction 0° (bin 0), '1' = atom."""
    b = np.full((12, 16), -1, np.int32)
    for x, c in enumerate(pattern):
        if c == "1":
            b[5, x] = 0
    return ref.Atoms(
        bin=b, offset=np.zeros((12, 16, 2), np.float32), magnitude=(b >= 0).astype(np.float32)
    )


def runs(pattern: str, gap: int) -> list[tuple[float, float, int]]:
    """(x of the first atom, x of the last atom, atom count) of each reported segment."""
    at = row_of_atoms(pattern)
    luma = np.zeros(at.bin.shape, np.uint8)
    # a row of atoms without an image behind it: no gradient, so the NFA test is off here
    opts = ref.validate_options(
        {"gap": gap, "minLength": 2, "mergeGap": -1, "minScore": 0, "logEpsilon": 1000}
    )
    st = ref.from_atoms(luma, luma.astype(np.int32), luma.astype(np.int32), at, opts)
    seg = st.segments
    ext = ref.END_EXTENSION
    n = ref.FIELDS.index("atoms")
    return sorted((float(s[0] + ext), float(s[2] - ext), int(s[n])) for s in seg)


def test_fill_in_bridges_gaps_of_up_to_gap_atoms() -> None:
    # The talk's example: 0 0 1 1 1 0 1 1 0 0 -> 0 0 1 1 1 1 1 1 0 0 (one segment of 6).
    assert runs("0011101100", gap=1) == [(2.0, 7.0, 5)]
    assert runs("0011101100", gap=0) == [(2.0, 4.0, 3), (6.0, 7.0, 2)]
    assert runs("0011100110", gap=1) == [(2.0, 4.0, 3), (7.0, 8.0, 2)]
    assert runs("0011100110", gap=2) == [(2.0, 8.0, 5)]


def test_segmented_scan_holds_the_run_length_at_every_position() -> None:
    at = row_of_atoms("0111110")
    opts = ref.validate_options({"gap": 0, "minLength": 2})
    luma = np.zeros(at.bin.shape, np.uint8)
    st = ref.from_atoms(luma, luma.astype(np.int32), luma.astype(np.int32), at, opts)
    # Slot 1 of bin 0 is layer 23, whose direction is 0°: … 0 5 4 3 2 1 0 …
    counts = st.scan.n[5, :7, 1]
    assert counts.tolist() == [0, 5, 4, 3, 2, 1, 0]
    assert st.start[5, :7, 1].tolist() == [False, True, False, False, False, False, False]


def test_polarity_two_sides_of_a_thin_bar_are_two_segments() -> None:
    image = np.full((80, 200), 40, np.uint8)
    image[38:43, 20:180] = 220  # a 5-px bright bar
    seg = ref.detect(image)
    long = seg[seg[:, 4] > 100]
    assert len(long) == 2
    angles = sorted(long[:, 5])
    assert abs((angles[1] - angles[0]) - 180.0) < 1.0
    assert sorted(long[:, ref.FIELDS.index("polarity")]) == [-1.0, 1.0]
    # The bright side is on the left of the direction: both contrasts are positive.
    assert (long[:, ref.FIELDS.index("contrast")] > 100).all()


def test_non_maximum_suppression_gives_one_segment_per_blurred_edge() -> None:
    image = np.full((100, 300), 30, np.uint8)
    image[50:, 30:270] = 220
    blurred = synthetic.gaussian_blur(image, 4.0)
    seg = ref.detect(blurred)
    assert len(seg[seg[:, 4] > 100]) == 1


@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (9, 1), (2, 2), (40, 40)])
def test_empty_and_uniform_images_have_no_segments(shape: tuple[int, int]) -> None:
    assert len(ref.detect(np.full(shape, 128, np.uint8))) == 0
    assert len(ref.detect(np.zeros(shape, np.uint8))) == 0


def test_a_circle_is_many_short_chords_on_the_circle() -> None:
    # A run stays inside one layer's angle window (two bins, 45° at 16 bins), so a circle is a
    # polygon of chords spanning at most that much arc: never a few long chords.
    radius = 80.0
    image = synthetic.circle(radius=radius, size=256)
    seg = ref.detect(image)
    centre = np.array([127.5, 127.5])
    # Many chords, not a few long ones. (Not one per 42° of arc all round: a chord spans up to
    # 42° of arc, whose normals reach the NFA test's ±22.5° tolerance, so whether the chords
    # centred on the axes pass is borderline — the 7×7 kernel's pass, the 5×5's, which this
    # clean frame takes, do not.)
    assert len(seg) >= 8
    for x1, y1, x2, y2 in seg[:, :4]:
        mid = np.array([(x1 + x2) / 2, (y1 + y2) / 2])
        assert abs(np.hypot(*(mid - centre)) - radius) < 2.5
        for p in ((x1, y1), (x2, y2)):
            assert abs(np.hypot(*(np.asarray(p) - centre)) - radius) < 4.0
    window = np.radians(2 * 360.0 / ref.DEFAULT_OPTIONS["angleBins"])
    assert seg[:, 4].max() < 2 * radius * np.sin(window / 2) + 3.0


@pytest.mark.parametrize("side", [20, 28, 34])
def test_sides_at_a_layer_boundary_are_reported_exactly_once(side: int) -> None:
    # Both layers that hold a bin hold the side's atoms, each with its own outer bin's end
    # atoms. The start-to-end chord decided who reports it and missed 9–13 of these 192 sides:
    # one end atom turns a short chord by degrees, across the boundary in both layers.
    image, sides = synthetic.squares_at_layer_boundary(side)
    counts = reports_per_side(ref.detect(image), sides)
    assert counts.min() == 1, f"{(counts == 0).sum()} of {len(sides)} sides not reported"
    assert counts.max() == 1, f"{(counts > 1).sum()} of {len(sides)} sides reported twice"


def record(x1: float, y1: float, x2: float, y2: float) -> list[float]:
    """A line-list record (FIELDS order) for the merge tests: contrast 50, rms 0.2."""
    length = float(np.hypot(x2 - x1, y2 - y1))
    angle = float(np.degrees(np.arctan2(y2 - y1, x2 - x1)) % 360)
    return [x1, y1, x2, y2, length, angle, 0, length, 50.0, 1.0, length, 0.2]


def test_merge_joins_collinear_pieces_and_only_those() -> None:
    seg = np.array(
        [
            record(10, 10, 70, 10),  # a line broken in three pieces …
            record(75, 10.5, 135, 10.5),
            record(139, 10, 200, 10),
            record(10, 40, 50, 40),  # … a piece too far from the next (20 px) …
            record(70, 40, 100, 40),
            record(10, 70, 50, 70),  # … one turned by 10° …
            record(52, 70, 52 + 40 * np.cos(0.17), 70 + 40 * np.sin(0.17)),
            record(50, 100, 10, 100),  # … the opposite direction: another polarity …
            record(10, 130, 30, 130),  # … and a gap of 4 px between two 20 px pieces: more
            record(34, 130, 54, 130),  # than a tenth of the shorter, so they stay apart
        ],
        np.float32,
    )
    merged = ref.merge_segments(seg, bridge=10)
    assert len(merged) == 8
    first = merged[0]
    np.testing.assert_allclose(first[:4], [10, 10, 200, 10], atol=1e-4)
    assert first[ref.FIELDS.index("atoms")] == (60 + 60 + 61)
    assert len(ref.merge_segments(seg[-2:], bridge=10)) == 2
    longer = np.array([record(10, 130, 55, 130), record(59, 130, 104, 130)], np.float32)
    assert len(ref.merge_segments(longer, bridge=10)) == 1  # 4 px: under a tenth of 45 px
    np.testing.assert_array_equal(ref.merge_segments(seg, bridge=-1), seg)


def test_merge_joins_a_chain_longer_than_one_pass_of_jumps() -> None:
    # 100 pieces of 20 px, 1 px apart (under a tenth of 20 px): one chain, longer than the 64
    # jumps of one pass (merge_schedule), so the second pass has to carry it to the end.
    pieces = 100
    assert ref.merge_schedule(pieces + 1) == [ref.MERGE_JUMPS, ref.MERGE_JUMPS]
    assert pieces > ref.MERGE_JUMPS + 1
    seg = np.array([record(10 + 21 * k, 10, 30 + 21 * k, 10) for k in range(pieces)], np.float32)
    merged = ref.merge_segments(seg, bridge=4)
    assert len(merged) == 1
    np.testing.assert_allclose(merged[0][:4], [10, 10, 30 + 21 * (pieces - 1), 10], atol=1e-3)
    assert merged[0][ref.FIELDS.index("atoms")] == 20 * pieces


def test_merge_absorbs_a_double_report_inside_a_longer_segment() -> None:
    seg = np.array(
        [
            record(20, 10.6, 60, 10.6),  # a piece of the long one, 0.6 px off its line
            record(10, 10, 130, 10),
            record(40, 30, 90, 30),  # parallel but 20 px away: stays
            record(60, 10, 25, 10),  # inside, but the other way round: another polarity
        ],
        np.float32,
    )
    merged = ref.merge_segments(seg, bridge=10)
    np.testing.assert_allclose(merged[:, :4], seg[1:, :4])


# --- the a-contrario test (pass nfa) --------------------------------------------------------------


def test_nfa_bound_is_chernoffs_and_never_below_the_binomial_tail() -> None:
    # log10 NFA = log10 N_tests + log10 of a bound on B(n, k, p) = P[Binomial(n, p) ≥ k]: it
    # must never claim a segment is less likely than it is (the bound is conservative), be exact
    # where every sample is aligned (B = p^n) and give B ≤ 1 when k ≤ np.
    import math

    p = np.float32(0.125)
    for n in (2, 16, 24, 60, 400):
        k = np.arange(n + 1)
        bound = ref.log10_nfa(k, np.full_like(k, n), p, np.float32(0.0)).astype(np.float64)
        # the log of each binomial term, in float64 (0.125^400 underflows as a product)
        terms = [
            math.lgamma(n + 1)
            - math.lgamma(j + 1)
            - math.lgamma(n - j + 1)
            + j * math.log(0.125)
            + (n - j) * math.log(0.875)
            for j in range(n + 1)
        ]
        for kk in range(n + 1):
            top = max(terms[kk:])
            tail = (top + math.log(sum(math.exp(t - top) for t in terms[kk:]))) / math.log(10)
            assert bound[kk] >= tail - 1e-4 * max(1.0, abs(tail))
            if kk <= n * 0.125:
                assert bound[kk] == 0.0
        assert abs(bound[n] - n * math.log10(0.125)) <= 1e-5 * n
        assert (np.diff(bound) <= 0).all()  # more aligned samples: never less significant


def faint_squares(contrast: float) -> np.ndarray:
    """Four 12 px squares, `contrast` grey levels above the background, slightly blurred."""
    image = np.full((100, 200), 100.0)
    for i in range(4):
        y, x = 20 + (i // 2) * 40, 30 + (i % 2) * 80
        image[y : y + 12, x : x + 12] += contrast
    return np.clip(np.rint(synthetic.gaussian_blur(image, 0.7)), 0, 255).astype(np.uint8)


def test_short_clean_faint_sides_are_found_and_were_not_before() -> None:
    # A 12 px side at contrast 30 scores 12 × 30 / 255 ≈ 1.4: below the old fixed cut (2.2),
    # but its aligned gradients make it very unlikely by chance, so the NFA test keeps it.
    image = faint_squares(30)
    seg = ref.detect(image)
    sides = seg[(seg[:, 4] > 10) & (seg[:, 4] < 14)]
    # Every side is found, both ends within 1 px (a side's corners are half a pixel outside
    # the square's 12 pixels); a slanted double report of a side may come with it.
    truth = [
        (x0 + a, y0 + b, x0 + c, y0 + d)
        for x0 in (29.5, 109.5)
        for y0 in (19.5, 59.5)
        for a, b, c, d in ((0, 0, 12, 0), (12, 0, 12, 12), (12, 12, 0, 12), (0, 12, 0, 0))
    ]
    for t, err in zip(truth, end_errors(sides, np.asarray(truth)).T, strict=True):
        assert err.min() < 1.0, f"no segment on the side {t}"
    for x1, y1, x2, y2 in sides[:, :4]:
        # each lies on a side of a square: along one of its four border lines
        on_x = min(abs(x1 - (x0 + d)) for x0 in (30, 110) for d in (-0.5, 11.5)) < 1.0
        on_y = min(abs(y1 - (y0 + d)) for y0 in (20, 60) for d in (-0.5, 11.5)) < 1.0
        assert (on_x and abs(x2 - x1) < 1.0) or (on_y and abs(y2 - y1) < 1.0)
    # the old default cut (on a clean frame it is cleanMinScore's)
    assert len(ref.detect(image, {"cleanMinScore": 2.2, "logEpsilon": 1000})) == 0


@pytest.mark.parametrize("sigma", [12.0, 20.0])
def test_runs_in_pure_noise_are_rejected(sigma: float) -> None:
    # Noise lays down many short runs of atoms (hundreds at σ 20 with every filter off); their
    # gradients are not aligned beyond chance, so the NFA test rejects every one of them even
    # with no score cut at all. On the 7x7 kernel: the default's kernel per frame may average
    # most of the runs away before any test (the 9x9 at σ 12).
    rng = np.random.default_rng(1)
    noise = np.clip(np.rint(128 + rng.normal(0, sigma, (240, 320))), 0, 255).astype(np.uint8)
    assert len(ref.detect(noise, {"minScore": 0, "logEpsilon": 1000, "blur": 2})) > 20
    assert len(ref.detect(noise, {"minScore": 0, "blur": 2})) == 0
    assert len(ref.detect(noise, {"minScore": 0})) == 0


@pytest.mark.parametrize(
    ("sigma", "quiet", "clean"), [(0.5, True, True), (3.0, True, False), (12.0, False, False)]
)
def test_frame_noise_is_read_from_the_median_block_gradient(
    sigma: float, quiet: bool, clean: bool
) -> None:
    # Median |g|² ≈ 5.5σ² (atoms.noise_counts): 1.4 at σ 0.5 (≤ 8: clean), 50 at σ 3
    # (≤ 160: quiet), 790 at σ 12 (noisy).
    rng = np.random.default_rng(1)
    noise = np.clip(np.rint(128 + rng.normal(0, sigma, (120, 160))), 0, 255).astype(np.uint8)
    assert ref.frame_noise(ref.luminance(noise)) == (quiet, clean)


def test_noise_that_jpeg_and_demosaicking_spread_is_not_clean(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # A flat dark frame through the broadened high-noise camera (σ ≈ 6 per photosite, bilinear
    # demosaicking, JPEG at quality 35-60): fewer than half its 2×2 blocks have |g|² above the
    # clean bound, since the smoothing moved the noise to lower frequencies, but the 4×4
    # blocks' sums keep it (atoms.NOISE_CLEAN_COARSE2), so it is not clean. Noise of σ 0.5
    # stays clean at both scales.
    atoms = sys.modules["harness.reference.atoms"]
    rng = np.random.default_rng(1)
    calm = np.clip(np.rint(60 + rng.normal(0, 0.5, (120, 160))), 0, 255).astype(np.uint8)
    frames = [dark_phone_frame(), dark_phone_frame((241, 322), seed=4)]
    lumas = [ref.luminance(f) for f in frames]
    assert [ref.frame_noise(luma) for luma in lumas] == [(True, False)] * 2
    assert ref.frame_noise(ref.luminance(calm)) == (True, True)
    monkeypatch.setattr(atoms, "NOISE_CLEAN_COARSE2", 2**31 - 1)  # the 2×2 blocks alone
    assert [ref.frame_noise(luma) for luma in lumas] == [(True, True)] * 2


def blurred(image: np.ndarray, sigma: float) -> np.ndarray:
    return np.clip(np.rint(synthetic.gaussian_blur(image, sigma)), 0, 255).astype(np.uint8)


def test_the_per_frame_kernel_follows_the_edges_width() -> None:
    # box.png's edges are about a pixel wide: most of its strong samples keep |g5| / |g7| (each
    # normalised to a step) near 1, so `blur` 3 takes the 5x5 kernel, and its line list is the
    # 5x5 kernel's. Blurred by σ 1.5 its edges are wider than both kernels and the ratio falls
    # towards 40/48: not the 5x5 kernel — unless the frame is clean (noise σ ≲ 1.2,
    # frame_noise), where the 7x7's averaging is not needed: a flat frame. A wide-edged frame
    # takes the 7x7 where it is quiet (σ ≲ 5.4: a drawn square blurred, with noise σ 3) and the
    # 9x9 where it is not (the blurred box: its texture and JPEG noise leave more than half of
    # its blocks' |g|² above 160).
    sharp = ref.luminance(photo("box.png"))
    soft = blurred(sharp, 1.5)
    assert ref.frame_noise(soft) == (False, False)
    drawn = np.full((120, 160), 60.0)
    drawn[30:90, 40:120] = 200
    rng = np.random.default_rng(0)
    drawn = np.clip(
        np.rint(synthetic.gaussian_blur(drawn, 1.5) + rng.normal(0, 3, drawn.shape)), 0, 255
    ).astype(np.uint8)
    assert ref.frame_noise(drawn) == (True, False)
    flat = np.full((40, 50), 90, np.uint8)
    for luma, kernel in ((sharp, 1), (soft, 3), (drawn, 2), (flat, 1)):
        assert ref.frame_kernel(luma, 3) == kernel
        assert ref.frame_kernel(luma, 0) == 0  # the fixed kernels stay as they are
        np.testing.assert_array_equal(
            ref.detect(luma, {"blur": 3}), ref.detect(luma, {"blur": kernel})
        )
    n_sharp, n_strong = ref.edge_width_counts(sharp)
    assert 2 * n_sharp >= n_strong > 50
    n_sharp, n_strong = ref.edge_width_counts(soft)
    assert 0 < 2 * n_sharp < n_strong
    assert ref.edge_width_counts(flat) == (0, 0)
    assert not ref.frame_sharp(flat)
    assert ref.frame_noise(flat)[1]  # clean: hence the 5x5 kernel


def test_edge_width_counts_are_the_normalised_ratio_on_a_16_px_grid() -> None:
    # The integer test (250 |g5|² >= 324 |g7|² after a shift) against the ratio in floats: the
    # samples at (8 + 16i, 8 + 16j) whose 7x7 step-normalised |g| is at least 20 grey levels,
    # sharp where (|g5| / 48) / (|g7| / 40) >= sqrt(0.9), away from the boundary itself.
    luma = ref.luminance(photo("home.jpg"))
    g5 = np.hypot(*ref.gradient(luma, 1))[8::16, 8::16] / 48
    g7 = np.hypot(*ref.gradient(luma, 2))[8::16, 8::16] / 40
    strong = g7 >= 20
    ratio = g5[strong] / g7[strong]
    n_sharp, n_strong = ref.edge_width_counts(luma)
    assert n_strong == strong.sum() > 50
    tau = np.sqrt(0.9)
    assert (ratio >= tau * 1.001).sum() <= n_sharp <= (ratio >= tau * 0.999).sum()


def test_a_clean_frame_takes_the_clean_threshold() -> None:
    # A rectangle 10 grey levels above the background without noise: a clean frame (σ ≲ 1.2),
    # which takes cleanThreshold (14) by default, so its sides are found; with cleanThreshold
    # at threshold (off) they are not (the 5×5's |g| at a step of 10 blurred by σ 0.7 is under
    # 16 × 30: 48 per grey level at an ideal step); a lower faintThreshold wins there too.
    clean = clean_rectangle()
    assert ref.frame_noise(ref.luminance(clean)) == (True, True)
    found = ref.run(clean)
    assert found.threshold == 14
    assert (np.abs(np.sort(found.segments[:, 4]) - [60, 60, 80, 80]) < 2).all()
    assert len(ref.detect(clean, {"cleanThreshold": 30})) == 0, "cleanThreshold 30 is off"
    assert ref.run(clean, {"faintThreshold": 10}).threshold == 10
    # On a quiet frame that is not clean (σ 2), cleanThreshold does nothing.
    quiet = with_noise(clean)
    assert ref.frame_noise(ref.luminance(quiet)) == (True, False)
    np.testing.assert_array_equal(ref.detect(quiet, {"cleanThreshold": 1}), ref.detect(quiet))


def test_a_clean_frame_takes_the_clean_strength_cut() -> None:
    # A clean frame (as above) with a 14 px square 10 grey levels above the background: its
    # sides' strength, length × contrast / 255 ≈ 0.56, is under minScore (0.75), but a clean
    # frame takes cleanMinScore (0) and its NFA test alone keeps them. cleanMinScore at
    # minScore cuts them again; a clean frame ignores minScore, a frame that is not clean
    # ignores cleanMinScore.
    clean = clean_rectangle(square=True)
    found = ref.detect(clean)
    lengths = np.sort(found[:, ref.FIELDS.index("length")])
    assert (np.abs(lengths - [14, 14, 14, 14, 60, 60, 80, 80]) < 1).all(), lengths
    short = found[found[:, ref.FIELDS.index("length")] < 20]
    assert (
        short[:, ref.FIELDS.index("length")] * short[:, ref.FIELDS.index("contrast")] < 0.75 * 255
    ).all()
    assert len(ref.detect(clean, {"cleanMinScore": 0.75})) == 4
    np.testing.assert_array_equal(ref.detect(clean, {"minScore": 1e6}), found)
    assert len(ref.detect(clean, {"cleanMinScore": 1e6})) == 0
    quiet = with_noise(clean)
    assert ref.frame_noise(ref.luminance(quiet)) == (True, False)
    np.testing.assert_array_equal(ref.detect(quiet, {"cleanMinScore": 1e6}), ref.detect(quiet))


def test_a_quiet_frame_takes_the_faint_threshold_and_a_noisy_one_not() -> None:
    # A rectangle 12 grey levels above the background under noise of σ 2 (a quiet frame): its
    # edges stay under threshold (30) and above a faintThreshold of 14.
    rng = np.random.default_rng(2)
    image = np.full((120, 160), 100.0)
    image[30:90, 40:120] += 12
    image = synthetic.gaussian_blur(image, 0.7) + rng.normal(0, 2.0, image.shape)
    quiet = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    sides = ref.detect(quiet, {"faintThreshold": 14})[:, 4]
    assert len(sides) == 4
    assert (np.abs(np.sort(sides) - [60, 60, 80, 80]) < 2).all()
    assert len(ref.detect(quiet)) == 0, "the default faintThreshold (= threshold) adapts nothing"
    # On a noisy frame (σ 12) faintThreshold does nothing, even with every filter off.
    noise = np.clip(np.rint(128 + rng.normal(0, 12, (120, 160))), 0, 255).astype(np.uint8)
    everything = {"minScore": 0, "logEpsilon": 1000}
    np.testing.assert_array_equal(
        ref.detect(noise, {**everything, "faintThreshold": 1}), ref.detect(noise, everything)
    )
