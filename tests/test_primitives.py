"""The primitive stage: quadrilaterals and parallel pairs from the line list, on the GPU and in the
NumPy reference (harness/primitives.py), which must make the same choices on the same list."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from harness import Harness, HarnessError, markers, synthetic
from harness import primitives as prim
from harness import reference as ref
from harness.bench_primitives import align, score_scene

from .conftest import PHOTOS, end_errors, photo, run_cli

browser = pytest.mark.browser
# Marked `engines`: run in every engine of the matrix (tests/conftest.py).
engines = pytest.mark.engines
BOTH = ["quads", "parallel"]
SIZE = 256


def render(polys: list[tuple[np.ndarray, float]], background: float = 200.0, size: int = SIZE):
    return synthetic.render_polygons(size, size, background, polys)


def square(centre: tuple[float, float], side: float, angle_deg: float = 0.0) -> np.ndarray:
    a = np.deg2rad(angle_deg)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    half = (markers.UNIT - 0.5) * side
    return np.asarray(centre) + half @ rot.T


def gpu(harness: Harness, image: np.ndarray, options=None, prim_options=None, kinds=BOTH):
    # the page keeps the detector options of the previous call: always give them all
    return harness.detect(image, {**ref.DEFAULT_OPTIONS, **(options or {})}, kinds, prim_options)


def assert_corners(found: np.ndarray, truth: np.ndarray, tol: float = 0.5) -> None:
    mean, per_corner = align(found, truth)
    assert per_corner.max() <= tol, f"corners {found.tolist()} vs {truth.tolist()}"
    assert mean <= tol


def assert_parity(det, label: str, image: np.ndarray) -> None:
    """The reference, run on the GPU's own line list and the image's luma, makes the same
    choices."""
    cpu = prim.detect_primitives(
        det.segments, det.width, det.height, BOTH, luma=ref.luminance(image)
    )
    q, cq = det.quads, cpu["quads"]
    np.testing.assert_array_equal(q.segments, cq.segments, err_msg=f"{label}: quad sides")
    np.testing.assert_array_equal(q.sense, cq.sense, err_msg=f"{label}: quad senses")
    if len(q):
        worst = float(np.abs(q.corners - cq.corners).max())
        assert worst <= prim.CORNER_TOLERANCE, f"{label}: corners differ by {worst}"
        np.testing.assert_allclose(q.score, cq.score, rtol=1e-5, err_msg=label)
    p, cp = det.parallel, cpu["parallel"]
    np.testing.assert_array_equal(p.segments, cp.segments, err_msg=f"{label}: pairs")
    np.testing.assert_array_equal(p.opposite, cp.opposite, err_msg=f"{label}: opposite")
    np.testing.assert_allclose(p.distance, cp.distance, atol=1e-3, err_msg=label)
    np.testing.assert_allclose(p.overlap, cp.overlap, atol=1e-3, err_msg=label)


# ------------------------------------------------------------------ reference on made-up lists


def records(lines: list[list[float]], score: float = 10.0) -> np.ndarray:
    """Line-list records (reference.FIELDS) for segments given as x1, y1, x2, y2."""
    out = np.zeros((len(lines), len(ref.FIELDS)), np.float32)
    for k, (x1, y1, x2, y2) in enumerate(lines):
        d = np.array([x2 - x1, y2 - y1])
        angle = (np.degrees(np.arctan2(d[1], d[0])) + 360.0) % 360.0
        out[k, :4] = x1, y1, x2, y2
        out[k, 4] = np.hypot(*d)
        out[k, 5] = angle
        out[k, 7] = score
    return out


def test_reference_closes_a_chain_of_four_once_from_its_lowest_index() -> None:
    # sides listed out of chain order, each ending within 2 px of the next one's start
    seg = records([[100, 20, 100, 99], [20, 20, 99, 21], [99, 100, 21, 99], [20, 100, 21, 21]])
    q = prim.find_quads(seg, 128, 128)
    assert len(q) == 1
    assert q.segments.tolist() == [[0, 2, 3, 1]]  # chain from the lowest index
    assert q.sense.tolist() == [0]  # clockwise on screen
    # corner 0 (top-left-most) is where side 3, (20, 100) → (21, 21), meets side 1
    a = np.array([[-1 / 79, 1.0], [1.0, 1 / 79]])
    corner = np.linalg.solve(a, [20 - 20 / 79, 20 + 100 / 79])
    assert q.corners[0, 0].tolist() == pytest.approx(corner.tolist(), abs=1e-3)
    assert q.score[0] == pytest.approx(40.0)


def test_reference_rejects_ends_beyond_the_window_and_wrong_turns() -> None:
    sides = [[20, 20, 100, 20], [100, 20, 100, 100], [100, 100, 20, 100], [20, 100, 20, 20]]
    assert len(prim.find_quads(records(sides), 128, 128)) == 1
    gapped = [list(s) for s in sides]
    gapped[2][0] = 95.0  # starts 5 px before the corner: outside ±3 px …
    assert len(prim.find_quads(records(gapped), 128, 128)) == 0
    assert len(prim.find_quads(records(gapped), 128, 128, {"window": 5})) == 1  # … inside ±5
    reversed_side = [list(s) for s in sides]
    reversed_side[1] = [100, 100, 100, 20]  # one side of the other polarity: no closed chain
    assert len(prim.find_quads(records(reversed_side), 128, 128)) == 0
    short = [list(s) for s in sides]
    short[0] = [85, 20, 100, 20]  # 15 px < minSide 20 (and it no longer reaches the corner)
    assert len(prim.find_quads(records(short), 128, 128)) == 0


def grid_lines(at: tuple[float, ...], lo: float, hi: float) -> list[list[float]]:
    """A grid of dark lines 3 px wide: each line's two edges, pointing opposite ways, all of
    them running from lo to hi (past every crossing: no side ends at a cell's corner)."""
    out = []
    for g in at:
        out += [[lo, g - 1.5, hi, g - 1.5], [hi, g + 1.5, lo, g + 1.5]]
        out += [[g + 1.5, lo, g + 1.5, hi], [g - 1.5, hi, g - 1.5, lo]]
    return out


def test_reference_closes_grid_cells_by_crossings_once_each() -> None:
    seg = records(grid_lines((20, 60, 100, 140), 10, 150))
    assert len(prim.find_quads(seg, 160, 160, {"crossReach": 0})) == 0  # no end meets a start
    # each cell closes twice, by its lines' inner edges and by their outer edges (the other
    # sense); the second is dropped as a duplicate
    assert len(prim.crossing_chains(seg, prim.validate_primitive_options({}))) == 18
    q = prim.find_quads(seg, 160, 160)
    centres = sorted(map(tuple, np.round(q.corners.mean(axis=1)).tolist()))
    assert centres == [(x, y) for x in (40.0, 80.0, 120.0) for y in (40.0, 80.0, 120.0)]
    # a side must reach the crossing (within crossReach): cut every line 4.5 px short of the
    # last one's edges, and with a reach of 3 px the last row and column of cells lose a side
    short = records(grid_lines((20, 60, 100, 140), 10, 134))
    assert len(prim.find_quads(short, 160, 160, {"crossReach": 3})) == 4
    assert len(prim.find_quads(short, 160, 160, {"crossReach": 6})) == 9


def test_reference_pairs_are_mutual_nearest_and_reported_once() -> None:
    seg = records([[20, 50, 200, 50], [200, 60, 20, 60], [20, 90, 200, 90], [20, 200, 60, 120]])
    p = prim.find_parallel(seg, 256, 256)
    # 0–1 (a bar, opposite directions, 10 px) and 1–2 (same side of 1? no: 1 sees 0 and 2)
    pairs = {tuple(s) for s in p.segments.tolist()}
    assert (0, 1) in pairs
    assert (1, 2) in pairs
    assert (0, 2) not in pairs  # 1 lies between them: rays stop at the nearest parallel line
    k = p.segments.tolist().index([0, 1])
    assert bool(p.opposite[k])
    assert p.distance[k] == pytest.approx(10.0, abs=1e-4)
    assert p.overlap[k] == pytest.approx(1.0)
    assert len(pairs) == len(p)  # no pair twice


def test_options_are_validated_by_name() -> None:
    with pytest.raises(ValueError, match='unknown primitive option "minSides"'):
        prim.validate_primitive_options({"minSides": 3})
    with pytest.raises(ValueError, match='"window" must be in'):
        prim.validate_primitive_options({"window": 9})
    with pytest.raises(ValueError, match='"window" must be an integer'):
        prim.validate_primitive_options({"window": 1.5})
    with pytest.raises(ValueError, match='"minAngle"'):
        prim.validate_primitive_options({"minAngle": 100, "maxAngle": 80})
    with pytest.raises(ValueError, match='unknown primitive "circles"'):
        prim.validate_kinds(["quads", "circles"])
    assert prim.validate_primitive_options({"minSide": 30})["minSide"] == 30.0


# ------------------------------------------------------------------ the GPU stage on images


@browser
@pytest.mark.parametrize("angle", [0.0, 17.0, 45.0 - 7.0, 71.0])
def test_squares_axis_aligned_and_rotated(harness: Harness, angle: float) -> None:
    truth = square((128, 128), 120, angle)
    image = render([(truth, 40.0)])
    det = gpu(harness, image)
    assert len(det.quads) == 1
    assert det.quads.sense.tolist() == [0]  # a dark quad: its sides turn clockwise
    assert_corners(det.quads.corners[0], truth)
    assert_parity(det, f"square {angle}", image)


@browser
def test_bright_quad_on_dark_ground_turns_the_other_way(harness: Harness) -> None:
    truth = square((128, 128), 100, 10.0)
    det = gpu(harness, render([(truth, 220.0)], background=50.0))
    assert det.quads.sense.tolist() == [1]
    assert_corners(det.quads.corners[0], truth)
    # corners come clockwise on screen from the top-left-most either way
    c = det.quads.corners[0]
    area = np.sum(c[:, 0] * np.roll(c[:, 1], -1) - np.roll(c[:, 0], -1) * c[:, 1])
    assert area > 0
    assert int(np.argmin(c.sum(axis=1))) == 0


@browser
def test_perspective_quads(harness: Harness) -> None:
    rng = np.random.default_rng(4)
    for k in range(3):
        truth = markers._random_quad(rng, np.array([128.0, 128.0]), 130.0, 0.8, 0.12)
        image = render(markers.marker_polygons(truth, rng))
        det = gpu(harness, image)
        outer = [c for c in det.quads.corners if align(c, truth)[0] <= 0.5]
        assert len(outer) == 1, f"warp {k}: {det.quads.corners.tolist()}"
        assert_parity(det, f"warp {k}", image)


@browser
def test_partly_occluded_side_is_found_with_gap_fill_only(harness: Harness) -> None:
    truth = square((125, 125), 130)
    for width, fill, without in (
        (2.0, {"gap": 2, "mergeGap": -1}, {"gap": 0, "mergeGap": -1}),  # the fill-in bridges it
        (4.0, {}, {"mergeGap": -1}),  # the merge of collinear pieces (mergeGap 4) bridges it
    ):
        occluder = np.array([[120, 40], [120 + width, 40], [120 + width, 80], [120, 80]], float)
        image = render([(truth, 40.0), (occluder, 200.0)])
        found = gpu(harness, image, fill)
        assert len(found.quads) == 1, f"occluder {width} px with {fill}"
        assert found.quads.segments[0, 3] >= 0, "a chain of four sides"
        assert_corners(found.quads.corners[0], truth)
        # without the fill or merge the side is two pieces and no chain of four closes; the
        # open chain of three does, by the edge the luma shows across the occluder
        open_ = gpu(harness, image, without).quads
        assert open_.segments[:, 3].tolist() == [-1], f"occluder {width} px, {without}"
        assert_corners(open_.corners[0], truth)


@browser
def test_two_quads_sharing_a_side(harness: Harness) -> None:
    dark = np.array([[40, 60], [128, 60], [128, 190], [40, 190]], float)
    bright = np.array([[128, 60], [215, 60], [215, 190], [128, 190]], float)
    image = render([(dark, 30.0), (bright, 230.0)], background=128.0)
    det = gpu(harness, image)
    assert len(det.quads) == 2
    by_sense = dict(zip(det.quads.sense.tolist(), det.quads.corners, strict=True))
    assert_corners(by_sense[0], dark)  # darker than all around it
    assert_corners(by_sense[1], bright)  # brighter than all around it
    shared = set(det.quads.segments[0]) & set(det.quads.segments[1])
    assert len(shared) == 1, "the common side is one segment of both"
    assert_parity(det, "shared side", image)


@browser
def test_nested_quads_marker_border_inside_a_sheet(harness: Harness) -> None:
    sheet = square((128, 128), 210, 6.0)
    border = square((128, 128), 120, 6.0)
    inner = square((128, 128), 70, 6.0)
    image = render([(sheet, 235.0), (border, 20.0), (inner, 235.0)], background=90.0)
    det = gpu(harness, image)
    assert len(det.quads) == 3
    for truth, sense in ((sheet, 1), (border, 0), (inner, 1)):
        match = [k for k, c in enumerate(det.quads.corners) if align(c, truth)[0] <= 0.5]
        assert len(match) == 1
        assert det.quads.sense[match[0]] == sense
    assert_parity(det, "nested", image)


@browser
def test_lines_that_almost_close_are_no_quad(harness: Harness) -> None:
    # a chamfered corner (a pentagon) and a square with one side missing (three bars' edges)
    pentagon = np.array([[50, 50], [200, 50], [200, 185], [185, 200], [50, 200]], float)
    u_shape = [
        (np.array([[50, 50], [60, 50], [60, 200], [50, 200]], float), 40.0),
        (np.array([[60, 190], [200, 190], [200, 200], [60, 200]], float), 40.0),
        (np.array([[190, 50], [200, 50], [200, 190], [190, 190]], float), 40.0),
    ]
    for label, image in (("pentagon", render([(pentagon, 40.0)])), ("U", render(u_shape))):
        det = gpu(harness, image)
        assert len(det) >= 4, label
        outer = [c for c in det.quads.corners if np.ptp(c[:, 0]) > 120]
        assert outer == [], f"{label}: {det.quads.corners.tolist()}"
        assert_parity(det, label, image)


@browser
@pytest.mark.parametrize("angle", [0.0, 33.0, 90.0, 131.0])
def test_parallel_pairs_at_several_angles(harness: Harness, angle: float) -> None:
    a = np.deg2rad(angle)
    d, n = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    c = np.array([128.0, 128.0])

    def bar(offset: float, width: float) -> np.ndarray:
        p = c + n * offset - d * 80
        return np.array([p, p + d * 160, p + d * 160 + n * width, p + n * width])

    image = render([(bar(-20, 8.0), 40.0), (bar(12, 6.0), 40.0)])
    det = gpu(harness, image)
    p = det.parallel
    assert len(p) == 3, f"{angle}°: {p}"  # each bar's two sides, and the 24 px gap between bars
    widths = sorted(np.round(p.distance).tolist())
    assert widths == pytest.approx([6, 8, 24], abs=1.0)
    assert p.opposite.all()  # a bar's sides point opposite ways (the bright gap is a bar too)
    assert np.all(p.overlap >= 0.9)
    assert_parity(det, f"parallel {angle}", image)
    # a step of two edges with the bright side the same way: a same-direction pair, 20 px
    image = render([(bar(-20, 80.0), 120.0), (bar(0, 60.0), 40.0)])
    det = gpu(harness, image)
    p = det.parallel
    assert len(p) == 1, f"{angle}°: {p}"
    assert not p.opposite[0]
    assert p.distance[0] == pytest.approx(20.0, abs=0.5)
    assert_parity(det, f"steps {angle}", image)


@engines
@browser
def test_gpu_matches_reference_on_photos_and_marker_scenes(harness: Harness) -> None:
    cases = [(name, photo(name)) for name in ("left01.jpg", "sudoku.png", "box.png")]
    cases += [(s.name, s.image) for s in markers.quad_set("low", count=3, seed=11)]
    quads = pairs = 0
    for label, image in cases:
        det = gpu(harness, image)
        assert_parity(det, label, image)
        quads += len(det.quads)
        pairs += len(det.parallel)
    assert quads > 40, "the parity set should hold many quadrilaterals"
    assert pairs > 200


# The sudoku grid's outer corners (TL, TR, BR, BL), read off tests/data/photos/sudoku.png.
SUDOKU_GRID = np.array([[75.5, 88.5], [488.0, 72.5], [516.0, 517.0], [38.0, 512.0]])


def sudoku_cells(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per quad the grid cell (column, row) holding its centre and the largest distance of a
    corner from that cell's corner, in cells (a homography from SUDOKU_GRID to 9 × 9)."""
    a = []
    for (x, y), (u, v) in zip(SUDOKU_GRID, [(0, 0), (9, 0), (9, 9), (0, 9)], strict=True):
        a += [[x, y, 1, 0, 0, 0, -u * x, -u * y, -u], [0, 0, 0, x, y, 1, -v * x, -v * y, -v]]
    h = np.linalg.svd(np.asarray(a, float))[2][-1].reshape(3, 3)
    p = np.c_[corners.reshape(-1, 2), np.ones(corners.size // 2)] @ h.T
    g = (p[:, :2] / p[:, 2:]).reshape(-1, 4, 2)
    cell = np.floor(g.mean(axis=1)).astype(int)
    expected = cell[:, None, :] + np.array([[0, 0], [1, 0], [1, 1], [0, 1]])[None]
    return cell, np.abs(g - expected).max(axis=(1, 2))


@engines
@browser
def test_sudoku_cells_are_closed_by_crossings(harness: Harness) -> None:
    image = photo("sudoku.png")
    det = gpu(harness, image, kinds=["quads", "parallel"])
    assert_parity(det, "sudoku", image)
    ends = gpu(harness, image, prim_options={"crossReach": 0}, kinds=["quads", "parallel"])
    # the end-to-start quads stay as they are, first; the crossings add the cells after them
    first = len(ends.quads)
    np.testing.assert_array_equal(det.quads.segments[:first], ends.quads.segments)
    cell, err = sudoku_cells(det.quads.corners[first:])
    # A cell's quad may run along the inner edges of the thick lines (the outer border and the
    # 3x3 boxes' lines, 5-10 px): up to 0.26 cells from the lines' centres, which the
    # homography of the grid's outer corners puts at whole cells; a quad across two cells is
    # half a cell off or more.
    assert err.max() <= 0.3, (
        f"a crossing quad that is no cell: {det.quads.corners[first:][err > 0.3]}"
    )
    assert (cell >= 0).all()
    assert (cell <= 8).all()
    distinct = {tuple(c) for c in cell.tolist()}
    assert len(distinct) == len(cell), "a cell reported twice"
    assert len(distinct) >= 60, f"{len(distinct)} of 81 cells"


@browser
@pytest.mark.parametrize(
    "name", ["left01.jpg", "box.png", "building.jpg", "home.jpg", "camera.png"]
)
def test_crossings_add_few_quads_to_other_photos(harness: Harness, name: str) -> None:
    det = gpu(harness, photo(name))
    assert_parity(det, name, photo(name))
    ends = gpu(harness, photo(name), prim_options={"crossReach": 0})
    first = len(ends.quads)
    np.testing.assert_array_equal(det.quads.segments[:first], ends.quads.segments)
    added = det.quads.corners[first:]
    if name != "left01.jpg":
        assert len(added) <= 2, f"{name}: {added.tolist()}"
        return
    # the chessboard: squares on the board's rim, their outer side the frame's edge; each is
    # a board square (sides like the inner squares') and none is one found already
    assert len(added) <= 12
    if len(added) == 0:  # crossReach 3: none (6 px: the six rim squares)
        return

    def sides(c: np.ndarray) -> np.ndarray:
        return np.linalg.norm(np.roll(c, -1, axis=-2) - c, axis=-1)

    board = float(np.median(sides(ends.quads.corners)))
    assert (sides(added) >= 0.7 * board).all()
    assert (sides(added) <= 1.4 * board).all()
    centres = det.quads.corners.mean(axis=1)
    gaps = np.linalg.norm(centres[:, None] - centres[None], axis=-1) + np.eye(len(centres)) * 1e9
    assert gaps[first:].min() >= 0.5 * board, "a square reported twice"


@engines
@browser
@pytest.mark.parametrize("name", ["left01.jpg", "markers"])
def test_lookup_maps_match_the_reference_pixel_for_pixel(harness: Harness, name: str) -> None:
    image = photo(name) if name != "markers" else markers.quad_set("low", 1, seed=2)[0].image
    seg, starts, cover = harness.primitive_maps(image, dict(ref.DEFAULT_OPTIONS))
    h, w = cover.shape
    opts = prim.validate_primitive_options({})
    # the same pixels are covered …
    np.testing.assert_array_equal(
        prim.start_map(seg, w, h, opts["minSide"]) >= 0, starts >= 0, err_msg="start map"
    )
    ref_cover = prim.coverage_map(seg, w, h, opts["minParallelLength"])
    np.testing.assert_array_equal(ref_cover >= 0, cover >= 0, err_msg="coverage map")
    assert (cover >= 0).sum() > 1000
    # … by the same segment: GPU ids are list positions (with the merge's holes), so they are
    # ranked among the ids present before they are compared with the read-back indices
    for gpu_map, cpu_map in (
        (starts, prim.start_map(seg, w, h, opts["minSide"])),
        (cover, ref_cover),
    ):
        ids = np.unique(gpu_map[gpu_map >= 0])
        rank = np.full(ids.max() + 1, -1)
        rank[ids] = np.searchsorted(ids, ids)
        cpu_ids = np.unique(cpu_map[cpu_map >= 0])
        assert len(ids) == len(cpu_ids)
        np.testing.assert_array_equal(
            np.where(gpu_map >= 0, cpu_ids[rank[np.maximum(gpu_map, 0)]], -1), cpu_map
        )


@browser
def test_markers_are_found_with_accurate_corners(harness: Harness) -> None:
    hits = total = 0
    errors: list[float] = []
    for scene in markers.quad_set("low", count=4, seed=5):
        det = gpu(harness, scene.image)
        r = score_scene(scene, det.quads.corners)
        big = scene.side >= 50
        hits += int((r["matched"] & big).sum())
        total += int(big.sum())
        errors += r["errors"]
        assert r["dup"] == 0
    assert total >= 5
    assert hits / total >= 0.9
    assert float(np.median(errors)) <= 0.5


def assert_same_primitives(got: dict, want: dict, label: str) -> None:
    """Every array of both primitive lists of two detect_raw results is equal."""
    for kind in BOTH:
        for name, value in vars(want[kind]).items():
            assert np.array_equal(value, getattr(got[kind], name)), f"{label} {kind}.{name}"


@browser
def test_primitives_are_deterministic_and_only_run_when_asked(harness: Harness) -> None:
    image = photo("left01.jpg")
    a = harness.detect_raw(image, primitives=BOTH)
    b = harness.detect_raw(image, primitives=BOTH)
    assert_same_primitives(b, a, "again")
    plain = harness.detect_raw(image)
    assert "quads" not in plain
    assert "parallel" not in plain
    assert "primitives" not in plain["timings"]
    np.testing.assert_array_equal(plain["segments"], a["segments"])
    # the asynchronous read-back gives the same primitives
    c = harness.detect_raw(image, method="detectAsync", primitives=BOTH)
    assert_same_primitives(c, a, "async")


@browser
def test_primitives_do_not_depend_on_the_frame_before(harness: Harness) -> None:
    # The line list's textures keep a larger earlier frame's segments past this frame's count
    # (the passes draw only the rows they need): the primitives must read only this frame's,
    # in both modes, also when detectAsync bounds its draws by the last frame's larger list.
    image, larger = photo("left01.jpg"), photo("building.jpg")
    harness.detect_raw(larger)
    want = harness.detect_raw(image, primitives=BOTH)
    for method in ("detectAsync", "detect", "detectAsync"):
        got = harness.detect_raw(image, method=method, primitives=BOTH)
        np.testing.assert_array_equal(got["segments"], want["segments"])
        assert_same_primitives(got, want, f"{method} after a larger frame")
        harness.detect_raw(larger, method=method, primitives=BOTH)


@browser
def test_async_primitives_match_when_a_frame_outgrows_the_last(harness: Harness) -> None:
    # detectAsync bounds the primitives' draws by the last frame's list: a frame with more and
    # longer segments than the one before must still give exactly what detect() gives.
    big = photo("left01.jpg")
    small = np.full(big.shape[:2], 40, np.uint8)
    small[200:240, 300:340] = 220  # one small square: four short segments
    for image in (small, big, small, big, big):
        want = harness.detect_raw(image, primitives=BOTH)
        got = harness.detect_raw(image, method="detectAsync", primitives=BOTH)
        np.testing.assert_array_equal(got["segments"], want["segments"])
        assert_same_primitives(got, want, "async")


@browser
def test_concurrent_async_calls_with_primitives_each_get_their_own_frame(
    harness: Harness,
) -> None:
    # A page may start the next frame before the last one resolves. The primitive stage's
    # textures and the line list are shared, so the detector must not let a later call
    # overwrite what an earlier one still reads: every result is that of its own frame.
    images = [photo("left01.jpg"), photo("sudoku.png"), photo("left01.jpg")[::-1].copy()]
    want = [harness.detect_raw(image, primitives=BOTH) for image in images]

    async def all_at_once() -> list[dict]:
        calls = [
            harness._async.detect_raw(image, method="detectAsync", primitives=BOTH)
            for image in images
        ]
        calls.append(harness._async.detect_raw(images[1], method="detectAsync"))
        return await asyncio.gather(*calls)

    got = harness._run(all_at_once())
    for i, (g, w) in enumerate(zip(got, [*want, want[1]], strict=True)):
        np.testing.assert_array_equal(g["segments"], w["segments"], err_msg=f"call {i}")
        if i < len(images):
            assert_same_primitives(g, w, f"call {i}")
    assert len(want[0]["quads"]) != len(want[1]["quads"])  # frames that can be told apart


@browser
def test_detect_refuses_while_async_primitives_are_in_flight(harness: Harness) -> None:
    # detect() cannot wait, so it says why it will not run rather than overwrite the textures
    # an unfinished detectAsync() call with primitives is about to read; afterwards it runs.
    out = harness.evaluate(
        """async () => {
            const { createLineDetector } = await import('./lib/linemaps.js');
            const detector = await createLineDetector(document.createElement('canvas'));
            const frame = { data: new Uint8Array(64 * 64 * 4).fill(200), width: 64, height: 64 };
            // A long timeout: the first call compiles the primitive passes, which a loaded
            // machine's software rasteriser can take seconds over; this test is not timed.
            const pending = detector.detectAsync(frame, { primitives: ['quads'], timeout: 60000 });
            let refused = null;
            try { detector.detect(frame); } catch (error) { refused = error.message; }
            const first = await pending;
            const after = detector.detect(frame).count;
            detector.dispose();
            return { refused, first: first.count, after };
        }"""
    )
    assert "detectAsync() call with primitives is still in flight" in out["refused"]
    assert out["first"] == out["after"] == 0


@browser
def test_capacities_cap_the_compact_lists(harness: Harness) -> None:
    image = photo("left01.jpg")
    full = gpu(harness, image)
    capped = gpu(harness, image, prim_options={"maxQuads": 5, "maxParallel": 7})
    assert len(full.quads) > 5
    assert len(full.parallel) > 7
    assert len(capped.quads) == 5
    assert len(capped.parallel) == 7
    assert {tuple(s) for s in capped.quads.segments} <= {tuple(s) for s in full.quads.segments}
    assert "primitives" in capped.timings


@browser
def test_bad_primitive_options_are_named(harness: Harness) -> None:
    image = render([(square((128, 128), 100), 40.0)])
    with pytest.raises(HarnessError, match='unknown primitive option "sides"'):
        harness.detect(image, None, ["quads"], {"sides": 4})
    with pytest.raises(HarnessError, match='"maxAngle" must be in'):
        harness.detect(image, None, ["quads"], {"maxAngle": 200})
    with pytest.raises(HarnessError, match='unknown primitive "circles"'):
        harness.detect(image, None, ["circles"])
    assert len(harness.detect(image, None, ["quads"]).quads) == 1  # still works afterwards


# ------------------------------------------------------------------ the CLI


@browser
def test_cli_quads_and_parallel_json_and_overlay(tmp_path: Path) -> None:
    out = run_cli(
        "detect", str(PHOTOS / "left01.jpg"), "--quads", "--parallel", "--overlay", str(tmp_path)
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["primitives"] == BOTH
    result = doc["results"][0]
    assert len(result["quads"]) > 20
    quad = result["quads"][0]
    assert set(quad) == {"corners", "score", "segments", "sense"}
    assert np.array(quad["corners"]).shape == (4, 2)
    assert all(0 <= s < result["count"] for s in quad["segments"])
    pair = result["parallel"][0]
    assert set(pair) == {"segments", "lines", "distance", "overlap", "opposite"}
    assert pair["lines"][0] == [
        result["segments"][pair["segments"][0]][k] for k in ("x1", "y1", "x2", "y2")
    ]
    with Image.open(result["overlay"]) as im:
        pixels = np.asarray(im.convert("RGB"))
    green = (pixels[..., 1] == 255) & (pixels[..., 0] == 0) & (pixels[..., 2] == 60)
    assert green.sum() > 500, "quadrilaterals are drawn"
    plain = json.loads(run_cli("detect", str(PHOTOS / "box.png")).stdout)["results"][0]
    assert "quads" not in plain
    assert "parallel" not in plain


def test_cli_reference_backend_and_bad_primitive_flag() -> None:
    out = run_cli("detect", str(PHOTOS / "box.png"), "--backend", "reference", "--parallel")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)["results"][0]
    assert "quads" not in result
    assert len(result["parallel"]) > 5
    bad = run_cli("detect", str(PHOTOS / "box.png"), "--quads", "--min-angle", "120")
    assert bad.returncode == 2
    assert '"minAngle"' in bad.stderr


def test_an_open_chain_of_three_closes_only_where_the_luma_shows_the_fourth_side() -> None:
    """Given the luma (the GPU has it), three sides of a dark square close a quad when the
    image has an edge along the missing fourth side, and not when it has none (the dark region
    runs on: a U, a T-junction, a glyph)."""
    truth = square((128.0, 128.0), 80.0)
    sides = [[*truth[k], *truth[(k + 1) % 4]] for k in range(3)]  # clockwise, the 4th missing
    seg = records(sides)
    seg[:, ref.FIELDS.index("contrast")] = 150.0
    closed = render([(truth, 40.0)])
    found = prim.find_quads(seg, SIZE, SIZE, luma=closed)
    assert len(found) == 1
    assert found.segments[0, 3] == -1
    assert_corners(found.corners[0], truth)
    assert len(prim.find_quads(seg, SIZE, SIZE)) == 0  # without the luma: chains of four only
    runs_on = truth.copy()
    runs_on[[0, 3], 0] -= 60.0  # the dark region goes on past the missing (left) side
    assert len(prim.find_quads(seg, SIZE, SIZE, luma=render([(runs_on, 40.0)]))) == 0


# The outline of a marker of the clean quad benchmark (quad_set("clean")[7], quad 3), moved to
# the middle of a 256 px frame, dark on bright, with a 3 px bar (grey 120) across its side from
# corner 3 to corner 0, as a finger would lie: the line list holds that side in two pieces, so
# no chain of four closes. (Until 5a0fc63 the same outline lost its side from corner 2 to 3
# at a layer boundary, 0.65° from 326.25°; the start flag's fitted axis now reports it.)
OCCLUDED_QUAD = np.array([[155.3, 132.48], [125.1, 152.96], [99.16, 124.64], [132.96, 101.53]])


def occluded_quad_image() -> np.ndarray:
    a, b = OCCLUDED_QUAD[3], OCCLUDED_QUAD[0]
    d = (b - a) / np.linalg.norm(b - a)
    n = np.array([-d[1], d[0]])
    m = (a + b) / 2
    bar = m + np.array([-d * 1.5 - n * 8, d * 1.5 - n * 8, d * 1.5 + n * 8, -d * 1.5 + n * 8])
    return render([(OCCLUDED_QUAD, 40.0), (bar, 120.0)])


def spans(segments: np.ndarray, p: np.ndarray, q: np.ndarray, tol: float = 1.5) -> bool:
    """Whether some segment runs from p to q (either way), both ends within ``tol`` px."""
    return bool((end_errors(segments, np.array([[*p, *q]])) < tol).any())


def test_a_quad_whose_side_is_missing_from_the_line_list_is_found() -> None:
    """The quads request closes the chain of three by the luma's edge along the fourth side
    (the recall bench-primitives lost with the corner cut: clean 0.912 → 0.863)."""
    from harness.cli import ReferenceBackend

    found = ReferenceBackend().detect(occluded_quad_image(), {}, ["quads"])
    premise = "the scene's premise: the occluded side is missing from the list"
    assert not spans(found.segments, OCCLUDED_QUAD[3], OCCLUDED_QUAD[0]), premise
    assert found.quads.segments[:, 3].tolist() == [-1]  # one quad, an open chain
    assert_corners(found.quads.corners[0], OCCLUDED_QUAD, tol=0.1)


@browser
def test_gpu_finds_the_quad_whose_side_is_missing_from_the_line_list(harness: Harness) -> None:
    image = occluded_quad_image()
    det = gpu(harness, image)
    assert not spans(det.segments, OCCLUDED_QUAD[3], OCCLUDED_QUAD[0])
    assert det.quads.segments[:, 3].tolist() == [-1]  # one quad, an open chain
    assert_corners(det.quads.corners[0], OCCLUDED_QUAD, tol=0.1)
    assert_parity(det, "side missing", image)


def test_duplicates_are_found_whichever_corner_comes_first() -> None:
    """Two open chains of one quad (quad_set("high")[25], from sides 14 and 15): the second's
    fitted corner lies 6 px off, which moves its smallest x + y to another corner, so the
    corners match only turned by one."""
    first = np.array([[78.0, 225.0], [110.5, 256.1], [83.3, 286.1], [50.9, 256.2]])
    second = np.array([[49.7, 255.1], [82.8, 229.3], [110.5, 256.0], [83.3, 286.1]])
    assert prim.drop_duplicates(np.stack([first, second]), 1).tolist() == [0]
    apart = second + 20.0  # a neighbouring quad of the same size is kept
    assert prim.drop_duplicates(np.stack([first, apart]), 1).tolist() == [0, 1]


@browser
def test_the_quad_of_two_open_chains_is_reported_once(harness: Harness) -> None:
    scene = markers.quad_set("high", count=26)[25]
    det = gpu(harness, scene.image)
    assert score_scene(scene, det.quads.corners)["dup"] == 0
    assert_parity(det, "two open chains", scene.image)
