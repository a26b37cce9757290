"""Markers: the dictionaries (proven equal to OpenCV's tables), decoding and pose."""

from __future__ import annotations

import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from harness import HarnessError
from harness.images import luminance
from harness.markers_decode import find_markers, validate_marker_options
from harness.markers_dictionaries import DICTIONARY_DIR, DICTIONARY_NAMES, load_dictionary
from harness.markers_pose import marker_pose, object_points
from harness.markers_scenes import (
    OPENCV_DICTS,
    default_camera,
    marker_scene,
    match_truth,
    pose_facing,
)

from .conftest import ROOT, photo, run_cli

browser = pytest.mark.browser
# Marked `engines`: run in every engine of the matrix (tests/conftest.py).
engines = pytest.mark.engines

IN_CI = bool(os.environ.get("CI"))


def _cv2():
    """OpenCV (the bench extra). CI installs it (scripts/dev.sh test), so there a missing
    cv2 fails instead of skipping: the proof below must run where it matters."""
    if IN_CI:
        import cv2

        return cv2
    return pytest.importorskip("cv2")


def test_every_dictionary_is_shipped_with_its_licence() -> None:
    assert sorted(OPENCV_DICTS) == sorted(DICTIONARY_NAMES)
    shipped = sorted(p.stem for p in DICTIONARY_DIR.glob("*.json"))
    assert shipped == sorted(DICTIONARY_NAMES)
    notice = (DICTIONARY_DIR / "NOTICE").read_text()
    for name in DICTIONARY_NAMES:
        assert name in notice, f"{name} has no licence note in {DICTIONARY_DIR / 'NOTICE'}"


@pytest.mark.parametrize("name", DICTIONARY_NAMES)
def test_dictionary_equals_opencv_bytes_list(name: str) -> None:
    """Every code, in all four rotations, packed as OpenCV packs it, equals OpenCV's
    ``bytesList`` byte for byte; the correction bound is OpenCV's too."""
    cv2 = _cv2()
    theirs = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, OPENCV_DICTS[name]))
    ours = load_dictionary(name)
    assert ours.size == theirs.markerSize
    assert ours.max_correction == theirs.maxCorrectionBits
    assert len(ours) == theirs.bytesList.shape[0]
    packed = np.concatenate([cv2.aruco.Dictionary.getByteListFromBits(bits) for bits in ours.bits])
    assert packed.shape == theirs.bytesList.shape
    differ = np.flatnonzero((packed != theirs.bytesList).any(axis=(1, 2)))
    assert differ.size == 0, f"{name}: ids {differ[:10].tolist()} differ from OpenCV's"
    # our own rotations (used by the decoder's four-rotation match) agree with OpenCV's
    for r, turned in enumerate(ours.rotations()):
        for m in (0, len(ours) // 2, len(ours) - 1):
            # marker m's bytes in memory are 4 runs, rotation r's the r-th: its cells row-major,
            # 8 a byte, first cell the most significant bit, the last byte's few bits at its
            # low end (numpy's (nbytes, 4) shape is only a view)
            run = theirs.bytesList[m].reshape(4, -1)[r]
            n, tail = ours.size**2, ours.size**2 % 8
            cells = np.unpackbits(run)[: n - tail]
            if tail:
                cells = np.concatenate([cells, np.unpackbits(run[-1:])[8 - tail :]])
            bits = cells.reshape(ours.size, ours.size)
            assert np.array_equal(turned[m], bits), (name, r, m)


def _js_aruco2_tables() -> dict[str, list[int]]:
    node = shutil.which("node")
    module = ROOT / "node_modules" / "js-aruco2" / "src" / "aruco.js"
    if not node or not module.exists():
        if IN_CI:
            pytest.fail("node or the npm dev package js-aruco2 is missing (npm ci installs it)")
        pytest.skip("node or node_modules/js-aruco2 missing (run npm ci)")
    script = (
        f"const {{ AR }} = require({json.dumps(str(module))});"
        "const out = {};"
        "for (const [k, d] of Object.entries(AR.DICTIONARIES)) out[k] = d.codeList;"
        "process.stdout.write(JSON.stringify(out));"
    )
    done = subprocess.run(
        [node, "-e", script], capture_output=True, text=True, timeout=60, check=True, cwd=ROOT
    )
    return json.loads(done.stdout)


@pytest.mark.parametrize(
    ("ours", "theirs"), [("ARUCO_MIP_36h12", "ARUCO_MIP_36h12"), ("ARUCO_ORIGINAL", "ARUCO")]
)
def test_dictionary_reads_as_js_aruco2_reads_it(ours: str, theirs: str) -> None:
    """js-aruco2 (the browser anchor) numbers the same codes the same way: its ``codeList``
    integers are our hex codes (same cell order, 1 = white). Its ARUCO table lacks the last
    of the 1024 ARUCO_ORIGINAL ids."""
    table = _js_aruco2_tables()[theirs]
    codes = [int(c, 16) for c in json.loads((DICTIONARY_DIR / f"{ours}.json").read_text())["codes"]]
    assert len(table) in (len(codes), len(codes) - 1)
    assert table == codes[: len(table)]


# ------------------------------------------------------------------ pose (no browser)


def _project(R, t, pts, cam):
    p = pts @ R.T + t
    return np.stack(
        [cam["fx"] * p[:, 0] / p[:, 2] + cam["cx"], cam["fy"] * p[:, 1] / p[:, 2] + cam["cy"]], 1
    )


def _rotation_error(a: np.ndarray, b: np.ndarray) -> float:
    """Degrees of the rotation between two rotation matrices."""
    c = (np.trace(a.T @ b) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(c, -1, 1))))


CAM = {"fx": 554.3, "fy": 554.3, "cx": 319.5, "cy": 239.5}


def _poses(count: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    cam = default_camera()
    for _ in range(count):
        centre = (rng.uniform(150, 490), rng.uniform(120, 360))
        R, t = pose_facing(cam, centre, rng.uniform(40, 200), rng.uniform(0, 70), rng)
        yield R, t * 0.05, rng


def test_pose_recovers_a_known_pose_in_opencvs_convention() -> None:
    """Exact corners give back the pose they were projected from; the marker frame is
    OpenCV's (a marker facing the camera upright has x right, y up: R ≈ diag(1, −1, −1))."""
    for R, t, _ in _poses(20):
        corners = _project(R, t, object_points(0.05), CAM)
        R2, t2, err = marker_pose(corners, 0.05, CAM)
        assert _rotation_error(R, R2) < 1e-4  # degrees (arccos near 1 limits it)
        np.testing.assert_allclose(t2, t, atol=1e-9)
        assert err < 1e-6
    upright = _project(np.diag([1.0, -1.0, -1.0]), np.array([0, 0, 1.0]), object_points(0.1), CAM)
    assert upright[0, 0] < upright[1, 0]  # top-left first, then top-right …
    assert upright[0, 1] < upright[3, 1]  # … and bottom-left below it


def test_pose_agrees_with_opencv_ippe_square_on_noisy_corners() -> None:
    cv2 = _cv2()
    K = np.array([[CAM["fx"], 0, CAM["cx"]], [0, CAM["fy"], CAM["cy"]], [0, 0, 1]])
    worse = 0
    for R, t, rng in _poses(40, seed=5):
        corners = _project(R, t, object_points(0.05), CAM) + rng.normal(0, 0.3, (4, 2))
        _, _, err = marker_pose(corners, 0.05, CAM)
        ok, rvec, tvec = cv2.solvePnP(
            object_points(0.05), corners, K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE
        )
        assert ok
        theirs = _project(cv2.Rodrigues(rvec)[0], tvec.ravel(), object_points(0.05), CAM)
        their_err = float(np.sqrt(((theirs - corners) ** 2).sum() / 4))
        # both minimise the same reprojection error: ours is never much worse
        assert err <= their_err + 1e-3
        worse += err > their_err + 1e-6
    assert worse == 0


def test_js_pose_and_rotations_are_the_python_twins() -> None:
    node = shutil.which("node")
    if not node:
        pytest.skip("node missing")
    R, t, rng = next(_poses(1, seed=11))
    corners = _project(R, t, object_points(0.05), CAM) + rng.normal(0, 0.3, (4, 2))
    codes = json.loads((DICTIONARY_DIR / "6X6_250.json").read_text())["codes"][:5]
    script = (
        "import('./web/lib/pose.js').then(async ({ markerPose }) => {"
        "const { codeRotations } = await import('./web/lib/markers.js');"
        f"const pose = markerPose({json.dumps(corners.tolist())}, 0.05, {json.dumps(CAM)});"
        f"const rot = {json.dumps(codes)}.map((c) => codeRotations(c, 6));"
        "process.stdout.write(JSON.stringify({ pose, rot }));});"
    )
    done = subprocess.run(
        [node, "--input-type=module", "-e", script],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
        cwd=ROOT,
    )
    out = json.loads(done.stdout)
    R2, t2, err = marker_pose(corners, 0.05, CAM)
    np.testing.assert_allclose(np.array(out["pose"]["rotation"]).reshape(3, 3), R2, atol=1e-9)
    np.testing.assert_allclose(out["pose"]["translation"], t2, atol=1e-12)
    assert out["pose"]["reprojection"] == pytest.approx(err, abs=1e-9)
    table = load_dictionary("6X6_250").rotations()
    for m, words in enumerate(out["rot"]):
        for r in range(4):
            value = words[2 * r] + (words[2 * r + 1] << 32)
            bits = [(value >> (35 - k)) & 1 for k in range(36)]
            assert np.array_equal(np.array(bits).reshape(6, 6), table[r, m]), (m, r)


def test_marker_options_are_validated_by_name() -> None:
    with pytest.raises(ValueError, match=r"unknown dictionary '7X7_50'"):
        validate_marker_options({"dictionary": "7X7_50"})
    with pytest.raises(ValueError, match='"size" must be a positive number'):
        validate_marker_options({"size": 0})
    with pytest.raises(ValueError, match=r'"camera\.fx" must be a positive number'):
        validate_marker_options({"camera": {"fx": -1, "fy": 1, "cx": 0, "cy": 0}})
    with pytest.raises(ValueError, match='unknown marker option "hamming"'):
        validate_marker_options({"hamming": 1})
    assert validate_marker_options({})["dictionary"] == "4X4_50"


# ------------------------------------------------------------------ the GPU stage


def _scene(seed: int, dictionary: str = "4X4_50", **kw):
    kw = {"count": 5, "sides": (40.0, 200.0), "tilts": (0.0, 60.0), "blur": 0.6, "noise": 2.0, **kw}
    return marker_scene(np.random.default_rng([seed, 22]), dictionary, **kw)


@browser
@pytest.mark.parametrize("dictionary", DICTIONARY_NAMES)
def test_gpu_decodes_every_dictionary_with_accurate_corners(harness, dictionary: str) -> None:
    """Markers of 40–200 px, tilts to 60°, light blur and noise: at least 85 % found (a
    miss is a border side the line detector lost), none falsely, each found one's corners
    from its own top-left, clockwise, within 0.3 px of the truth."""
    truths, hits = 0, 0
    for seed in (1, 2, 3):
        scene = _scene(seed, dictionary)
        got = harness.detect(
            scene.image, primitives=["markers"], marker_options={"dictionary": dictionary}
        ).markers
        assert got.dictionary == dictionary
        found, false = match_truth(scene.markers, got.ids, got.corners)
        assert false == [], f"{scene.name}: false ids {got.ids[false].tolist()}"
        for m, k in zip(scene.markers, found, strict=True):
            truths += 1
            if k is None:
                continue
            hits += 1
            assert np.abs(got.corners[k] - m.corners).max() < 0.3, (m.id, got.corners[k])
    assert truths >= 12
    assert hits >= 0.85 * truths, f"{hits} of {truths} markers found"


@browser
def test_detect_async_gives_the_markers_detect_gives(harness) -> None:
    """The fenced read-back (detectAsync) reports the same markers as detect(), also right
    after a busier frame (the decode's read-back covers only this frame's quads)."""
    busy = marker_scene(np.random.default_rng([9, 1]), "4X4_50", count=5, clutter=20)
    scene = _scene(3, sides=(60.0, 160.0), count=4)
    request = {"primitives": ["markers"], "marker_options": {"dictionary": "4X4_50",
               "camera": scene.camera.as_dict(), "size": 0.05}}  # fmt: skip
    want = harness.detect_raw(scene.image, **request)["markers"]
    assert len(want) >= 3
    for method in ("detectAsync", "detect"):
        harness.detect_raw(busy.image, method=method, **request)
        got = harness.detect_raw(scene.image, method=method, **request)["markers"]
        np.testing.assert_array_equal(got.ids, want.ids)
        np.testing.assert_array_equal(got.corners, want.corners)
        np.testing.assert_array_equal(got.hamming, want.hamming)
        np.testing.assert_array_equal(got.rotation, want.rotation)


@browser
def test_gpu_pose_is_accurate_for_large_markers(harness) -> None:
    scene = _scene(2, sides=(80.0, 250.0), count=4)
    cam = scene.camera.as_dict()
    got = harness.detect(
        scene.image, primitives=["markers"], marker_options={"camera": cam, "size": 1.0}
    ).markers
    found, _ = match_truth(scene.markers, got.ids, got.corners)
    for m, k in zip(scene.markers, found, strict=True):
        assert k is not None
        assert _rotation_error(got.rotation[k], m.rotation) < 1.0, m.id
        assert np.linalg.norm(got.translation[k] - m.translation) < 0.01 * np.linalg.norm(
            m.translation
        )
        assert got.reprojection[k] < 0.5


@browser
def test_numpy_twin_decodes_the_same_ids_from_the_same_quads(harness) -> None:
    total = 0
    for seed in range(4):
        scene = _scene(10 + seed, tilts=(0.0, 75.0), sides=(20.0, 300.0), occlude=0.3, uneven=0.4)
        r = harness.detect(scene.image, primitives=["quads", "markers"])
        twin = find_markers(luminance(scene.image), r.quads.corners, {})
        assert twin.ids.tolist() == r.markers.ids.tolist(), scene.name
        assert twin.quads.tolist() == r.markers.quads.tolist()
        np.testing.assert_allclose(twin.corners, r.markers.corners, atol=1e-4)
        total += len(twin)
    assert total >= 12


@browser
def test_no_marker_on_marker_free_photos(harness) -> None:
    for name in ("sudoku.png", "building.jpg", "home.jpg", "left01.jpg", "box.png"):
        image = photo(name)
        for dictionary in ("4X4_50", "ARUCO_ORIGINAL", "APRILTAG_36h11"):
            got = harness.detect(
                image, primitives=["markers"], marker_options={"dictionary": dictionary}
            ).markers
            assert len(got) == 0, f"{name} {dictionary}: false ids {got.ids.tolist()}"


# Set (b) of bench-markers: OpenCV's ArUco tutorial photos (tests/data/markers/, see NOTICE)
# and the ids OpenCV's ArucoDetector reports on them. Ours on each: all of those ids (98 in
# singlemarkersoriginal.jpg, a marker seen at a steep tilt, came with the three-sided quads
# of dc1928b), and no id beyond them, nor twice.
PHOTO_IDS = json.loads((ROOT / "tests" / "data" / "markers" / "opencv_ids.json").read_text())
PHOTO_FLOORS = {"singlemarkersoriginal.jpg": 6, "board.jpg": 35, "charucoboard.jpg": 17}


@browser
@pytest.mark.parametrize("name", sorted(PHOTO_FLOORS))
def test_real_photos_give_opencvs_ids(harness, name: str) -> None:
    from harness.images import load_image

    entry = PHOTO_IDS["photos"][name]
    image = load_image(ROOT / "tests" / "data" / "markers" / name)
    got = harness.detect(
        image, primitives=["markers"], marker_options={"dictionary": entry["dictionary"]}
    ).markers
    ids = got.ids.tolist()
    reference = set(entry["ids"])
    assert len(ids) == len(set(ids)), f"an id reported twice: {sorted(ids)}"
    assert set(ids) <= reference, f"ids OpenCV does not see: {sorted(set(ids) - reference)}"
    assert len(set(ids) & reference) >= PHOTO_FLOORS[name], f"{sorted(ids)} of {sorted(reference)}"


def test_photo_reference_ids_are_opencvs() -> None:
    """The committed reference is what OpenCV's ArucoDetector reports (with the bench extra)."""
    from harness.bench_markers import opencv_ids, photo_set
    from harness.images import load_image

    _cv2()
    for path, dictionary, reference in photo_set():
        assert opencv_ids(load_image(path), dictionary) == reference, path.name


@browser
def test_bad_marker_options_are_named_by_the_page(harness) -> None:
    image = _scene(1).image
    with pytest.raises(HarnessError, match='marker option "dictionary"'):
        harness.detect(image, primitives=["markers"], marker_options={"dictionary": "nope"})
    with pytest.raises(HarnessError, match='unknown marker option "hamming"'):
        harness.detect(image, primitives=["markers"], marker_options={"hamming": 2})
    plain = harness.detect(image)  # the page goes on working
    assert plain.markers is None
    assert len(plain) > 0


# ------------------------------------------------------------------ the CLI


def test_cli_reports_markers_with_pose(tmp_path) -> None:
    from PIL import Image

    scene = _scene(2, sides=(80.0, 200.0), count=3)
    path = tmp_path / "scene.png"
    Image.fromarray(scene.image).save(path)
    cam = scene.camera
    for backend in ("reference", "browser"):
        extra = ["--backend", "reference"] if backend == "reference" else []
        done = run_cli(
            "detect", str(path), "--markers", "4X4_50", "--marker-size", "1",
            "--camera", f"{cam.fx},{cam.fy},{cam.cx},{cam.cy}", *extra,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
        doc = json.loads(done.stdout)
        assert doc["markerOptions"]["dictionary"] == "4X4_50"
        records = doc["results"][0]["markers"]
        assert sorted(r["id"] for r in records) == sorted(m.id for m in scene.markers), backend
        for r in records:
            m = next(m for m in scene.markers if m.id == r["id"])
            assert np.abs(np.array(r["corners"]) - m.corners).max() < 0.3
            assert _rotation_error(np.array(r["rotation"]), m.rotation) < 1.0
            assert set(r) == {
                "id",
                "dictionary",
                "corners",
                "hamming",
                "rotation",
                "translation",
                "reprojection",
            }


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--markers", "7X7_50"], "unknown dictionary '7X7_50'"),
        (["--markers", "4X4_50", "--camera", "1,2,3"], "--camera wants fx,fy,cx,cy"),
        (["--camera", "1,1,0,0"], "need --markers"),
        (["--markers", "4X4_50", "--marker-size", "-1"], '"size" must be a positive number'),
    ],
)
def test_cli_names_bad_marker_flags(args: list[str], message: str) -> None:
    done = run_cli("detect", "tests/data/photos/box.png", "--backend", "reference", *args)
    assert done.returncode == 2
    assert message in done.stderr
    assert done.stderr.count("\n") == 1  # one line


# ------------------------------------------------------------------ markers a quad of four misses


def _frontal_markers(centres, side: float = 100.0, dictionary: str = "4X4_50", extra=()):
    """Markers facing the camera (no quiet zone: their black borders may touch), ids 3, 10, …,
    on a light ground, with ``extra`` (polygon, gray) pairs drawn over them; light blur."""
    from harness.markers_scenes import dictionary_cells, marker_polygons
    from harness.synthetic import gaussian_blur, render_polygons

    cam = default_camera()
    polys, truth = [], []
    for n, (cx, cy) in enumerate(centres):
        ray = np.array([(cx - cam.cx) / cam.fx, (cy - cam.cy) / cam.fy, 1.0])
        mid = 3 + 7 * n
        mp, corners = marker_polygons(
            dictionary_cells(dictionary, mid),
            cam,
            np.diag([1.0, -1.0, -1.0]),
            ray * cam.fx / side,
            1.0,
        )
        polys += mp[1:]  # without the white quiet zone
        truth.append((mid, corners))
    image = render_polygons(640, 480, 200.0, [*polys, *extra]).astype(np.float64)
    return np.clip(np.rint(gaussian_blur(image, 0.6)), 0, 255).astype(np.uint8), truth


def _assert_found(got, truth, tol: float = 0.5) -> None:
    assert sorted(got.ids.tolist()) == sorted(m for m, _ in truth), got.ids.tolist()
    for mid, corners in truth:
        k = got.ids.tolist().index(mid)
        assert np.abs(got.corners[k] - corners).max() < tol, (mid, got.corners[k], corners)


@browser
def test_gpu_finds_a_marker_whose_border_a_finger_crosses(harness) -> None:
    """A finger across one side of the border (skin-gray, from outside to a cell deep): that
    side's edge is cut in two and no quad of four closes; the three other sides and the edge
    the luma still shows on either side of the finger close it. Every side, both ways."""
    for k in range(4):
        _, (corners,) = zip(*_frontal_markers([(320, 240)])[1], strict=True)
        a, b = corners[k], corners[(k + 1) % 4]
        u = (b - a) / np.linalg.norm(b - a)
        out = np.array([u[1], -u[0]])  # the side's outward normal (corners run clockwise)
        mid = a + (b - a) * 0.45
        finger = np.array([mid - u * 8 + out * 60, mid + u * 8 + out * 60,
                           mid + u * 8 - out * 12, mid - u * 8 - out * 12])  # fmt: skip
        image, truth = _frontal_markers([(320, 240)], extra=[(finger, 150.0)])
        got = harness.detect(image, primitives=["markers"]).markers
        _assert_found(got, truth, tol=1.0)


@browser
def test_gpu_finds_two_markers_whose_borders_touch(harness) -> None:
    """Two markers, the second half a side lower, its border touching the first's right side:
    neither outline is a closed quad of four segments (their sides meet in T-junctions); both
    are found, each from three sides and the edge the luma shows for the fourth."""
    image, truth = _frontal_markers([(260, 220), (360, 270)])
    got = harness.detect(image, primitives=["markers"]).markers
    _assert_found(got, truth, tol=1.0)


@browser
def test_gpu_decodes_small_markers_tilted_70_degrees(harness) -> None:
    """Markers of 30–60 px tilted 70° from the line of sight (sides foreshortened to a third,
    corners turning by 35°–145°), light blur and noise: each decoded with its own id, corners
    within 0.5 px."""
    for seed in range(6):
        scene = marker_scene(
            np.random.default_rng([seed, 70]), "4X4_50", count=1, sides=(30.0, 60.0),
            tilts=(70.0, 70.0), blur=0.6, noise=2.0, clutter=0,
        )  # fmt: skip
        got = harness.detect(scene.image, primitives=["markers"]).markers
        found, false = match_truth(scene.markers, got.ids, got.corners)
        assert false == [], (seed, got.ids.tolist())
        assert found[0] is not None, (seed, got.ids.tolist())
        assert np.abs(got.corners[found[0]] - scene.markers[0].corners).max() < 0.5


@engines
@browser
def test_marker_search_quads_are_the_twins(harness) -> None:
    """The marker search's quads (chains of four, and open chains of three closed by the luma's
    edge) are the NumPy twin's on the GPU's own line list: same sides, senses and corners."""
    from harness.markers_decode import quad_options
    from harness.primitives import CORNER_TOLERANCE, find_quads

    cases = [(s.name, s.image) for s in (
        _scene(30 + k, tilts=(0.0, 75.0), sides=(20.0, 300.0), occlude=0.5) for k in range(3)
    )]  # fmt: skip
    cases += [(name, photo(name)) for name in ("sudoku.png", "left01.jpg")]
    opened = 0
    for label, image in cases:
        r = harness.detect(image, primitives=["quads", "markers"])
        h, w = image.shape[:2]
        twin = find_quads(
            r.segments, w, h, quad_options({}), luma=luminance(image), marker_search=True
        )
        np.testing.assert_array_equal(r.quads.segments, twin.segments, err_msg=label)
        np.testing.assert_array_equal(r.quads.sense, twin.sense, err_msg=label)
        if len(twin):
            assert float(np.abs(r.quads.corners - twin.corners).max()) <= CORNER_TOLERANCE, label
        opened += int((twin.segments[:, 3] < 0).sum())
    assert opened >= 5, "the set should hold open chains of three"
