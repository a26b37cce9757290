"""``python -m harness bench-markers``: marker figures beside OpenCV and js-aruco2.

On synthetic frames of OpenCV-generated markers (``cv2.aruco.generateImageMarker``'s cells)
placed by known camera poses (:mod:`harness.markers_scenes`: sides 20–300 px, tilts 0–75°,
then one condition per frame: clean, blur, noise, uneven light, partial occlusion, heavy
clutter, and marker-free clutter frames), three detectors run on the same frames:

- ours: ``detect(frame, {primitives: ['markers'], markerOptions})`` in headless Chromium,
  pose from our corners (pose.js);
- OpenCV ``cv2.aruco.ArucoDetector`` with default parameters (native), pose from its corners
  through ``cv2.solvePnP(..., SOLVEPNP_IPPE_SQUARE)``;
- js-aruco2 (the npm dev package) in the same page as ours, default parameters.

A detection is a hit when it has the marker's id and its corners' centre lies within a third
of the marker's side of the true centre; every other detection is a false id. Corner error:
mean distance of the four corners in each detector's own order (ours and OpenCV's start at the
marker's top-left); rotation error: the angle between the poses' rotations. Speed: paired in
one page, frame by frame: lines only, lines + the marker search's quads, lines + markers, and
js-aruco2.

Set (b), real photos: the ArUco tutorial's photos from Debian's ``opencv-doc``
(``tests/data/markers/``, 6X6_250: six loose markers, a GridBoard, a ChArUco board), with the
ids OpenCV's ``ArucoDetector`` reports on them as the reference
(``tests/data/markers/opencv_ids.json``; rerun here when OpenCV is installed, and any change
is printed). Per photo: how many of the reference ids each detector reports, and the ids it
reports beyond them. js-aruco2 reads them with its ``ARUCO_6X6_1000`` table (OpenCV's
6X6_1000, whose first 250 codes are 6X6_250). Writes ``docs/MARKERS.md`` and its plot
``docs/img/markers-recall.png``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .markers_scenes import MarkerScene, marker_scene, opencv_cells

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "docs" / "MARKERS.md"
IMG = ROOT / "docs" / "img"
JS_ARUCO = ROOT / "node_modules" / "js-aruco2" / "src"
PHOTO_DIR = ROOT / "tests" / "data" / "markers"
JS_DICTIONARIES = {"6X6_250": ("ARUCO_6X6_1000", "aruco_6x6_1000.js")}  # ours → js-aruco2's
DICTIONARY = "ARUCO_MIP_36h12"  # the one all three detectors ship
CV_DICT = "DICT_ARUCO_MIP_36h12"
TILT_BINS = [(0, 15), (15, 30), (30, 45), (45, 60), (60, 70), (70, 76)]
SIDE_BINS = [(0, 20), (20, 30), (30, 40), (40, 60), (60, 120), (120, 400)]
CONDITIONS = {
    "clean": {},
    "blur": {"blur": 1.2},
    "noise": {"noise": 6.0},
    "uneven": {"uneven": 0.6},
    "occluded": {"occlude": 0.6},
    "clutter": {"clutter": 18},
}

PAGE_HTML = """<!doctype html>
<html lang="en">
<head><meta charset="utf-8"><title>Markers: ours and js-aruco2, one page</title></head>
<body>
  <!-- Written by harness/bench_markers.py into a temporary copy of web/; not part of the app. -->
  <canvas id="gl" width="1" height="1"></canvas>
  <script src="js-aruco2/cv.js"></script>
  <script src="js-aruco2/aruco.js"></script>
  <script src="js-aruco2/aruco_6x6_1000.js"></script>
  <script type="module" src="markers-bench.js"></script>
</body>
</html>
"""

PAGE_SCRIPT = r"""
import { createLineDetector } from './lib/linemaps.js';

const page = { state: 'loading', error: null };
window.harnessPage = page;

async function fetchBytes(key) {
  const response = await fetch(`/_harness/blob/${encodeURIComponent(key)}`);
  if (!response.ok) throw new Error(`image bytes ${key}: HTTP ${response.status}`);
  return new Uint8Array(await response.arrayBuffer());
}

function plain(markers) {
  const out = { ids: Array.from(markers.ids), corners: Array.from(markers.corners) };
  if (markers.rotation) {
    out.rotation = Array.from(markers.rotation);
    out.translation = Array.from(markers.translation);
  }
  return out;
}

const median = (v) => [...v].sort((a, b) => a - b)[v.length >> 1];

async function start() {
  const detector = await createLineDetector(document.getElementById('gl'));
  const aruco = new window.AR.Detector({ dictionaryName: 'ARUCO_MIP_36h12' });
  page.info = () => detector.info();
  // One frame: each detector's result, and with frames > 0 the per-frame times of each
  // variant, the variants alternating frame by frame (paired on a loaded machine).
  page.run = async (key, width, height, markerOptions, quadOptions, frames) => {
    const data = await fetchBytes(key);
    const frame = { data, width, height };
    const image = { data: new Uint8ClampedArray(data.buffer), width, height };
    const ours = detector.detect(frame, { primitives: ['markers'], markerOptions });
    const theirs = aruco.detect(image).map((m) => ({ id: m.id,
      corners: m.corners.flatMap((c) => [c.x, c.y]) }));
    const variants = {
      lines: () => detector.detect(frame),
      quads: () => detector.detect(frame, { primitives: ['quads'], primitiveOptions: quadOptions }),
      markers: () => detector.detect(frame, { primitives: ['markers'], markerOptions }),
      jsaruco: () => aruco.detect(image),
    };
    const times = Object.fromEntries(Object.keys(variants).map((k) => [k, []]));
    for (let i = 0; i < frames; i++) {
      for (const [name, run] of Object.entries(variants)) {
        const t0 = performance.now();
        run();
        times[name].push(performance.now() - t0);
      }
    }
    const ms = frames ? Object.fromEntries(Object.entries(times).map(([k, v]) => [k, median(v)]))
      : null;
    return { ours: plain(ours.markers), theirs, ms, times };
  };
  // A photo of set (b): each detector's ids (js-aruco2 with its table `jsDictionary`).
  page.photo = async (key, width, height, markerOptions, jsDictionary) => {
    const data = await fetchBytes(key);
    const ours = detector.detect({ data, width, height }, { primitives: ['markers'],
      markerOptions });
    const js = new window.AR.Detector({ dictionaryName: jsDictionary });
    const theirs = js.detect({ data: new Uint8ClampedArray(data.buffer), width, height });
    return { ours: Array.from(ours.markers.ids), theirs: theirs.map((m) => m.id) };
  };
  // Warm up: SwiftShader compiles each pipeline on its first draw.
  const warm = { data: new Uint8Array(64 * 64 * 4).fill(128), width: 64, height: 64 };
  detector.detect(warm, { primitives: ['markers', 'quads', 'parallel'] });
  page.state = 'ready';
}

start().catch((error) => {
  page.state = 'error';
  page.error = String(error && error.message ? error.message : error);
  console.error(error);
});
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--count", type=int, default=12, help="frames per condition (12)")
    parser.add_argument("--empty", type=int, default=12, help="marker-free frames (12)")
    parser.add_argument("--speed-frames", type=int, default=5, help="timed runs per frame (5)")
    parser.add_argument("--speed-scenes", type=int, default=12, help="frames timed (12)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the Markdown file")
    parser.add_argument("--no-write", action="store_true", help="print the figures, write nothing")


@contextlib.contextmanager
def web_root_with_jsaruco() -> Iterator[Path]:
    """A temporary copy of ``web/`` plus js-aruco2's two scripts and the bench page."""
    tmp = Path(tempfile.mkdtemp(prefix="linemaps-markers-"))
    try:
        root = tmp / "web"
        shutil.copytree(ROOT / "web", root)
        (root / "js-aruco2").mkdir()
        for name in ("cv.js", "aruco.js"):
            shutil.copyfile(JS_ARUCO / name, root / "js-aruco2" / name)
        for _, script in JS_DICTIONARIES.values():
            shutil.copyfile(JS_ARUCO / "dictionaries" / script, root / "js-aruco2" / script)
        (root / "markers-bench.html").write_text(PAGE_HTML)
        (root / "markers-bench.js").write_text(PAGE_SCRIPT)
        yield root
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def scenes(count: int, empty: int, seed: int) -> list[tuple[str, MarkerScene]]:
    out = []
    for cond, kw in CONDITIONS.items():
        for i in range(count):
            rng = np.random.default_rng([seed, i, 2201 + list(CONDITIONS).index(cond)])
            s = marker_scene(
                rng, DICTIONARY, count=5, cells_of=opencv_cells, blur=kw.get("blur", 0.5),
                noise=kw.get("noise", 2.0), uneven=kw.get("uneven", 0.0),
                occlude=kw.get("occlude", 0.0), clutter=kw.get("clutter", 6),
                name=f"{cond}-{i:02d}",
            )  # fmt: skip
            out.append((cond, s))
    for i in range(empty):
        rng = np.random.default_rng([seed, i, 2299])
        s = marker_scene(rng, DICTIONARY, count=0, clutter=30, blur=0.5, noise=2.0,
                         name=f"empty-{i:02d}")  # fmt: skip
        out.append(("marker-free", s))
    return out


def rotation_error(a: np.ndarray, b: np.ndarray) -> float:
    c = (np.trace(np.asarray(a).T @ np.asarray(b)) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(c, -1, 1))))


def match(scene: MarkerScene, ids: list[int], corners: np.ndarray) -> tuple[list, int]:
    """Per true marker the detection index (or None); the count of false ids."""
    used: set[int] = set()
    found: list[int | None] = []
    for m in scene.markers:
        centre = m.corners.mean(axis=0)
        best, best_d = None, m.side / 3
        for k, mid in enumerate(ids):
            if mid != m.id or k in used:
                continue
            d = float(np.linalg.norm(corners[k].mean(axis=0) - centre))
            if d < best_d:
                best, best_d = k, d
        if best is not None:
            used.add(best)
        found.append(best)
    return found, len(ids) - len(used)


def photo_set() -> list[tuple[Path, str, list[int]]]:
    """Set (b): (photo, dictionary, OpenCV's ids on it) for each committed marker photo."""
    import json

    table = json.loads((PHOTO_DIR / "opencv_ids.json").read_text())["photos"]
    return [(PHOTO_DIR / name, e["dictionary"], e["ids"]) for name, e in table.items()]


def opencv_ids(image: np.ndarray, dictionary: str) -> list[int]:
    """The ids OpenCV's ArucoDetector (default parameters) reports on an RGB or gray image."""
    import cv2

    from .markers_scenes import OPENCV_DICTS

    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, OPENCV_DICTS[dictionary]))
    _, ids, _ = cv2.aruco.ArucoDetector(d, cv2.aruco.DetectorParameters()).detectMarkers(gray)
    return [] if ids is None else sorted(int(i) for i in ids.ravel())


def opencv_detect(image: np.ndarray, camera: dict[str, float]) -> dict[str, Any]:
    import cv2

    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, CV_DICT))
    det = cv2.aruco.ArucoDetector(d, cv2.aruco.DetectorParameters())
    t0 = time.perf_counter()
    corners, ids, _ = det.detectMarkers(image)
    ms = (time.perf_counter() - t0) * 1000
    ids = [] if ids is None else [int(i) for i in ids.ravel()]
    corners = np.array(corners, float).reshape(-1, 4, 2)
    K = np.array([[camera["fx"], 0, camera["cx"]], [0, camera["fy"], camera["cy"]], [0, 0, 1]])
    obj = np.array([[-0.5, 0.5, 0], [0.5, 0.5, 0], [0.5, -0.5, 0], [-0.5, -0.5, 0]])
    rotations = []
    for c in corners:
        ok, rvec, _ = cv2.solvePnP(obj, c, K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        rotations.append(cv2.Rodrigues(rvec)[0] if ok else np.full((3, 3), np.nan))
    return {"ids": ids, "corners": corners, "rotation": rotations, "ms": ms}


def run(args: argparse.Namespace) -> dict[str, Any]:
    from .browser import Harness, to_rgba
    from .images import load_image

    frames = scenes(args.count, args.empty, args.seed)
    rows: list[dict[str, Any]] = []  # one per (true marker, detector)
    false_ids: dict[str, dict[str, int]] = {}
    speed: list[dict[str, float]] = []
    paired: list[float] = []
    cv_ms: list[float] = []
    with web_root_with_jsaruco() as root, Harness(root=root, ready_timeout=120.0) as h:
        h.open("markers-bench.html")
        renderer = h.info.renderer_string
        for n, (cond, s) in enumerate(frames):
            cam = s.camera.as_dict()
            rgba = to_rgba(s.image)
            timed = args.speed_frames if n % max(1, len(frames) // args.speed_scenes) == 0 else 0
            out = h.call(
                "run", h._async._blob(rgba), s.image.shape[1], s.image.shape[0],
                {"dictionary": DICTIONARY, "camera": cam, "size": 1.0},
                # the marker search's quads: its turns, and no quads by crossings (those run
                # for the quads request only), so that markers − quads is the decode
                {"minAngle": 30, "maxAngle": 150, "minSide": 10, "window": 6, "crossReach": 0},
                timed,
            )  # fmt: skip
            if out["ms"]:
                speed.append(out["ms"])
                # the decode paired run by run: the same frame, the two variants adjacent
                t = out["times"]
                paired.extend(m - q for m, q in zip(t["markers"], t["quads"], strict=True))
            cv = opencv_detect(s.image, cam)
            cv_ms.append(cv["ms"])
            results = {
                "ours": (
                    out["ours"]["ids"],
                    np.array(out["ours"]["corners"], float).reshape(-1, 4, 2),
                    np.array(out["ours"].get("rotation", []), float).reshape(-1, 3, 3),
                ),
                "opencv": (cv["ids"], cv["corners"], cv["rotation"]),
                "js-aruco2": (
                    [m["id"] for m in out["theirs"]],
                    np.array([m["corners"] for m in out["theirs"]], float).reshape(-1, 4, 2),
                    None,
                ),
            }
            for name, (ids, corners, rots) in results.items():
                found, false = match(s, ids, corners)
                false_ids.setdefault(name, {}).setdefault(cond, 0)
                false_ids[name][cond] += false
                for m, k in zip(s.markers, found, strict=True):
                    row = {"detector": name, "cond": cond, "side": m.side, "tilt": m.tilt,
                           "hit": k is not None, "corner": np.nan, "rot": np.nan}  # fmt: skip
                    if k is not None:
                        row["corner"] = float(np.linalg.norm(corners[k] - m.corners, axis=1).mean())
                        if rots is not None and len(rots) > k:
                            row["rot"] = rotation_error(rots[k], m.rotation)
                    rows.append(row)
            if n % 10 == 0:
                print(f"  {n + 1}/{len(frames)} frames", flush=True)
        photos = []
        for path, dictionary, reference in photo_set():
            image = load_image(path)
            now = opencv_ids(image, dictionary)
            if now != reference:
                print(f"  note: OpenCV now reports {now} on {path.name}, the table {reference}")
            js_name, _ = JS_DICTIONARIES[dictionary]
            got = h.call("photo", h._async._blob(to_rgba(image)), image.shape[1],
                         image.shape[0], {"dictionary": dictionary}, js_name)  # fmt: skip
            photos.append({"name": path.name, "size": image.shape[1::-1],
                           "reference": reference, "ours": got["ours"],
                           "js-aruco2": got["theirs"], "opencv": now})  # fmt: skip
    return {"rows": rows, "false": false_ids, "speed": speed, "cv_ms": cv_ms, "paired": paired,
            "renderer": renderer, "frames": frames, "photos": photos}  # fmt: skip


def _table(rows: list[dict[str, Any]], key: str, bins: list[tuple[float, float]]) -> list[str]:
    names = ["ours", "opencv", "js-aruco2"]
    head = f"| {key} | markers | " + " | ".join(names) + " |"
    lines = [head, "|" + "---|" * (2 + len(names))]
    for lo, hi in bins:
        sel = [r for r in rows if lo <= r[key] < hi]
        n = len(sel) // len(names)
        if n == 0:
            continue
        cells = []
        for name in names:
            hits = [r["hit"] for r in sel if r["detector"] == name]
            cells.append(f"{np.mean(hits):.3f}")
        unit = "°" if key == "tilt" else " px"
        lines.append(f"| {lo}–{hi}{unit} | {n} | " + " | ".join(cells) + " |")
    return lines


def render(res: dict[str, Any], args: argparse.Namespace) -> str:
    rows = res["rows"]
    names = ["ours", "opencv", "js-aruco2"]
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    out = [
        "# Markers: ours beside OpenCV and js-aruco2",
        "",
        "Written by `python -m harness bench-markers` (harness/bench_markers.py); the method is in",
        "that module's docstring. Dictionary: ARUCO_MIP_36h12, the one all three detectors ship.",
        f"Renderer: {res['renderer']}. Load average at the end: {load} (2 cores shared with other",
        "jobs: timings are noisy; the variants are timed alternating, frame by frame).",
        "",
        f"Frames: {args.count} per condition × {len(CONDITIONS)} conditions "
        f"({', '.join(CONDITIONS)}) with up to 5 markers each, and {args.empty} marker-free "
        "frames of clutter; 640×480, sides 20–300 px before the tilt, tilts 0–75°.",
        "",
        "## ID recall",
        "",
        "| detector | overall | ≥ 40 px and ≤ 60° | false ids (all frames) | false ids per frame |",
        "|---|---|---|---|---|",
    ]
    n_frames = len(res["frames"])
    for name in names:
        mine = [r for r in rows if r["detector"] == name]
        big = [r["hit"] for r in mine if r["side"] >= 40 and r["tilt"] <= 60]
        false = sum(res["false"][name].values())
        out.append(f"| {name} | {np.mean([r['hit'] for r in mine]):.3f} | {np.mean(big):.3f} | "
                   f"{false} | {false / n_frames:.3f} |")  # fmt: skip
    out += ["", "By tilt (all conditions):", "", *_table(rows, "tilt", TILT_BINS), ""]
    out += ["By shortest projected side (all conditions):", "", *_table(rows, "side", SIDE_BINS)]
    out += ["", "By condition:", "", "| condition | " + " | ".join(names) + " |",
            "|---|" + "---|" * len(names)]  # fmt: skip
    for cond in CONDITIONS:
        cells = [
            f"{np.mean([r['hit'] for r in rows if r['detector'] == n and r['cond'] == cond]):.3f}"
            for n in names
        ]
        out.append(f"| {cond} | " + " | ".join(cells) + " |")
    out += ["", "False ids by condition (marker-free: frames of clutter only):", "",
            "| condition | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]  # fmt: skip
    for cond in [*CONDITIONS, "marker-free"]:
        out.append(
            f"| {cond} | " + " | ".join(str(res["false"][n].get(cond, 0)) for n in names) + " |"
        )
    out += ["", "## Corners and pose", "",
            "| detector | median corner error (px) | median rotation error, sides ≥ 60 px |",
            "|---|---|---|"]  # fmt: skip
    for name in names:
        mine = [r for r in rows if r["detector"] == name and r["hit"]]
        corner = np.nanmedian([r["corner"] for r in mine]) if mine else np.nan
        rot = [r["rot"] for r in mine if r["side"] >= 60 and not np.isnan(r["rot"])]
        rot_s = f"{np.median(rot):.2f}°" if rot else "–"
        out.append(f"| {name} | {corner:.3f} | {rot_s} |")
    out += [
        "",
        "OpenCV runs with its default parameters (no corner refinement); its pose is",
        "`solvePnP(SOLVEPNP_IPPE_SQUARE)` on its corners. js-aruco2 reports no pose here.",
        "",
    ]
    if res.get("photos"):
        out += [
            "## Real photos (set b)",
            "",
            "The ArUco tutorial's photos from Debian's `opencv-doc` (tests/data/markers/, "
            "dictionary 6X6_250), OpenCV's ids as the reference: reference ids found, and ids "
            "reported beyond them (js-aruco2 through its ARUCO_6X6_1000 table).",
            "",
            "| photo | size | reference ids | ours | ours, other ids | js-aruco2 | "
            "js-aruco2, other ids |",
            "|---|---|---|---|---|---|---|",
        ]
        for p in res["photos"]:
            ref = set(p["reference"])
            cells = [p["name"], f"{p['size'][0]}×{p['size'][1]}", str(len(ref))]
            for name in ("ours", "js-aruco2"):
                got = p[name]
                other = sorted(set(got) - ref)
                cells += [f"{len(ref & set(got))}", ", ".join(map(str, other)) or "–"]
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    sp = res["speed"]
    if sp:
        med = {k: float(np.median([s[k] for s in sp])) for k in sp[0]}
        cv_med = float(np.median(res["cv_ms"]))
        out += [
            "## Speed (ms per 640×480 frame, medians; one page, variants alternating)",
            "",
            "| lines only | lines + the marker search's quads | lines + markers | js-aruco2 "
            "(same page, CPU) | OpenCV native (Python process) |",
            "|---|---|---|---|---|",
            f"| {med['lines']:.1f} | {med['quads']:.1f} | {med['markers']:.1f} | "
            f"{med['jsaruco']:.1f} | {cv_med:.1f} |",
            "",
            "Marker decoding itself (markers − quads): "
            f"{med['markers'] - med['quads']:.1f} ms (paired run by run on the same frame: "
            f"median {np.median(res['paired']):.1f} ms over {len(res['paired'])} pairs); the "
            f"whole marker request over lines alone: {med['markers'] - med['lines']:.1f} ms. "
            f"Whole detection ÷ js-aruco2: {med['markers'] / med['jsaruco']:.1f}× on this "
            "software rasteriser (SwiftShader), where the GPU pipeline costs more than "
            "js-aruco2's CPU code.",
            "",
        ]
    out += [
        "## Where it falls short, and why",
        "",
        "- What the misses were (measured with the NumPy twin, which decodes exactly what the",
        "  GPU does, on these frames before the open chains of three, with the line detector of",
        "  10554bd: 63 misses of 360, ours 0.825; with today's detector — the NFA test, corner",
        "  cuts, ends walked to tips — and no open chains, 0.819): **minScore played no part**",
        "  (rerun with minScore 0, every missed side stayed missed). 25 misses, nearly all of",
        "  the occluded condition's, had a segment on every",
        "  border side, but the occluded side in two pieces (the longer covering 51–65 % of it):",
        "  the occluder (≈ 12 % of the side, plus the blur) is wider than the merge bridges",
        "  (`mergeGap` 4 px and a tenth of the shorter piece), so the chain of four broke at the",
        "  occluder. 22 lacked one side (no piece, or one covering under half of it) with the",
        "  other three whole: small (mostly under 30 px) and steeply tilted markers, whose outer",
        "  edge lies 2–4 px from the quiet zone's and the code's edges of the other polarity, so",
        "  under blur the detector returns a short piece of it or none; and at 74° a corner can",
        "  turn by more than the search's 150°. 13 lacked two or more sides (all under 20 px),",
        "  and 3 had the right quad but a code 6–8 bits off even at the true corners (17–24 px",
        "  under blur σ 1.2: cells of 2 px).",
        "- The fix, on the marker side (one thread per segment, looking around its chain's ends):",
        "  a segment through which no chain of four closes reports its best open chain of three",
        "  when the fourth side, from the third's end to the first's start, turns within the",
        "  range and the luma shows an edge along it; that side is fitted to the edge (profiles",
        "  across it) and the decode rejects what is no marker. It closes the occluded sides,",
        "  most lost ones, and markers whose borders touch in a T-junction.",
        "- What is left: markers under 20 px (sides the detector does not return; gray cells),",
        "  blurred 17–24 px codes, and sides lost on both sides of a corner. Two markers side by",
        "  side with borders touching along a whole side are one black region with no edge",
        "  between them (neither detector finds them).",
        "- Strong tilts (60°–75°) shrink the foreshortened sides and cells. Quads more elongated",
        "  than 3.5 : 1 (≈ 73°) are rejected, which keeps text boxes out (sudoku.png's title",
        "  decodes as 4X4_50 id 17 otherwise).",
        "- js-aruco2's default for ARUCO_MIP_36h12 accepts codes up to 11 bits away, hence its",
        "  false ids on clutter; ours and OpenCV's bound (⌊0.6 · maxCorrectionBits⌋) give none.",
        "- Speed: on a loaded machine the milliseconds are upper bounds (see the load above),",
        "  and markers − quads is a difference of two medians of ~100 ms each: a few ms either",
        "  way is noise. `scripts/pair-markers.py` pairs the marker stage of two commits in one",
        "  page, frame by frame and round by round (docs/HISTORY.md, the decode's speed).",
        "",
    ]
    return "\n".join(out) + "\n"


def plot(res: dict[str, Any], out: Path) -> None:
    """ID recall by tilt and by side, the three detectors side by side (matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = res["rows"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    for ax, key, bins, unit in (
        (axes[0], "tilt", TILT_BINS, "°"),
        (axes[1], "side", SIDE_BINS, " px"),
    ):
        labels = [f"{lo}–{hi}{unit}" for lo, hi in bins]
        for k, name in enumerate(["ours", "opencv", "js-aruco2"]):
            values = []
            for lo, hi in bins:
                hits = [r["hit"] for r in rows if r["detector"] == name and lo <= r[key] < hi]
                values.append(np.mean(hits) if hits else np.nan)
            ax.bar(np.arange(len(bins)) + (k - 1) * 0.27, values, 0.27, label=name)
        ax.set_xticks(np.arange(len(bins)), labels, rotation=30)
        ax.set_xlabel("tilt" if key == "tilt" else "shortest projected side")
        ax.set_ylim(0, 1)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("ID recall")
    axes[0].legend(loc="lower left")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)


def main(args: argparse.Namespace) -> int:
    try:
        import cv2  # noqa: F401
    except ImportError:
        print("error: OpenCV is not installed; pip install -e '.[bench]'")
        return 2
    if not (JS_ARUCO / "aruco.js").is_file():
        print("error: js-aruco2 is missing from node_modules; run npm ci")
        return 2
    started = time.perf_counter()
    res = run(args)
    text = render(res, args)
    print(text)
    if not args.no_write:
        plot(res, IMG / "markers-recall.png")
        text = text.replace(
            "## ID recall\n",
            "## ID recall\n\n![ID recall by tilt and side](img/markers-recall.png)\n",
            1,
        )
        args.out.write_text(text)
        print(f"wrote {args.out} in {time.perf_counter() - started:.0f} s")
    return 0
