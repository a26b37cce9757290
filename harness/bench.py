"""``python -m harness bench``: accuracy and speed of the detector next to OpenCV's.

Accuracy: our detector (WebGL2 in headless Chromium), OpenCV's LSD, FLD and EDLines and
pytlsd (:mod:`harness.baselines`) on the synthetic sets of :mod:`harness.synthetic` (the
original ``low`` and ``high`` sets, and the broadened scenes at both camera levels for the
tuning seed and, reported apart, the held-out seed) and, when it is present, the YorkUrban
dev set with Cho's annotations. Every set is scored twice: with every ground truth segment,
and with ground truth shorter than 10 px counted neither as hit nor as miss; and broken
down by ground truth length, contrast and scene element.
Scores come from :mod:`harness.scoring`: structural AP and precision / recall / F at 5 and
10 px endpoint distance, greedy one-to-one matching in each detector's rank order (ours: the
``score`` column; the baselines: what :mod:`harness.baselines` returns).

Speed: milliseconds per frame of a real photo resized to 640x480 and 1280x720, the median of
many frames: our pipeline alone and with upload and read-back, the per-pass profile, OpenCV's
native detectors on the same pixels, and OpenCV.js's Canny + HoughLinesP in the same headless
Chromium when ``@techstark/opencv-js`` is in ``node_modules``.

The figures are printed and written to ``docs/BENCHMARKS.md`` with plots in ``docs/img/``.
Nothing here is a test; ``tests/test_bench.py`` checks the aggregation and the report writer.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import datetime as dt
import itertools
import os
import platform
import re
import shutil
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from . import baselines, bench_engines, reference, scoring, synthetic
from .browser import ChromiumNotFoundError, Harness, HarnessError, encode, to_rgba
from .engines import matrix_names
from .images import IMAGE_SUFFIXES, load_image, luminance

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "docs" / "BENCHMARKS.md"


def _shared_yorkurban(root: Path = ROOT) -> Path:
    """``shared/data/yorkurban-dev`` beside the checkout, or beside the nearest folder above it
    that has one (a git worktree nested under the main checkout's parent still finds it); the
    path beside the checkout when none has it (the benchmark then says it is missing)."""
    for folder in root.parents:
        candidate = folder / "shared" / "data" / "yorkurban-dev"
        if candidate.is_dir():
            return candidate
    return root.parent / "shared" / "data" / "yorkurban-dev"


YORKURBAN = _shared_yorkurban()
SPEED_PHOTO = ROOT / "tests" / "data" / "photos" / "building.jpg"
OPENCVJS = ROOT / "node_modules" / "@techstark" / "opencv-js" / "dist" / "opencv.js"
OPENCVJS_PACKAGE = OPENCVJS.parent.parent / "package.json"

SIZES: tuple[tuple[int, int], ...] = ((640, 480), (1280, 720))
THRESHOLDS: tuple[float, ...] = (5.0, 10.0)
CURVE_THRESHOLD = 10.0
# The second scoring convention, beside "every ground truth segment counts": ground truth
# shorter than this counts neither as hit nor as miss (harness.scoring.score_image).
SHORT_GT = 10.0
# Bins for the breakdowns (recall of ground truth, precision of detections), in px and
# gray levels; the last bin is open.
LENGTH_BINS: tuple[float, ...] = (0.0, 10.0, 20.0, 40.0, 80.0)
CONTRAST_BINS: tuple[float, ...] = (0.0, 10.0, 20.0, 40.0, 80.0)

OURS = "ours (WebGL)"
OURS_ASYNC = "ours (WebGL, detectAsync)"
BASELINE_NAMES = {
    "opencv_lsd": "LSD",
    "opencv_fld": "FLD",
    "opencv_edlines": "EDLines",
    "pytlsd": "pytlsd",
}
HOUGH = "OpenCV.js Canny+HoughLinesP"

# Canny + probabilistic Hough as commonly used for line segments (OpenCV's tutorial values;
# minLength is replaced by our detector's default minimum length, see hough_params()).
HOUGH_PARAMS: dict[str, float] = {
    "low": 50.0,
    "high": 150.0,
    "aperture": 3,
    "rho": 1.0,
    "theta": float(np.pi / 180.0),
    "votes": 50,
    "minLength": 10.0,
    "maxGap": 3.0,
}

Segments = np.ndarray
DetectFn = Callable[[np.ndarray], tuple[Segments, np.ndarray | None]]
Item = tuple[str, np.ndarray, np.ndarray]  # (name, image, gt (M, 4))


def log(message: str) -> None:
    """Progress and notes go to stderr; the figures go to stdout."""
    print(message, file=sys.stderr, flush=True)


# --------------------------------------------------------------------------- accuracy


@dataclass
class Dataset:
    """A named list of ``(name, image, gt)``; optionally, per item, an ignore mask (bool
    H x W, see :func:`harness.scoring.score_image`) and a label per ground truth segment
    (the scene element it belongs to); ``seeds`` says whether tuning may see it."""

    name: str
    items: list[Item]
    description: str = ""
    masks: list[np.ndarray | None] | None = None
    labels: list[np.ndarray] | None = None
    seeds: str = ""
    _contrast: list[np.ndarray] | None = field(default=None, repr=False)

    def gt_contrast(self) -> list[np.ndarray]:
        """Per item, the measured gray-level step across each ground truth segment."""
        if self._contrast is None:
            self._contrast = [
                scoring.segment_contrast(gray_of(image), gt) for _, image, gt in self.items
            ]
        return self._contrast


@dataclass
class ImageDetail:
    """One image of one detector matched at 10 px with every ground truth segment counted:
    what the breakdowns by length, contrast and scene element are aggregated from."""

    score: scoring.ImageScore
    det_length: np.ndarray
    gt_length: np.ndarray
    gt_contrast: np.ndarray | None
    gt_label: np.ndarray | None
    gt_error: np.ndarray  # per gt: endpoint distance to the detection that took it, or nan


@dataclass
class AccuracyResult:
    """One detector on one set: the set's totals and its PR curve at 10 px."""

    dataset: str
    detector: str
    images: int
    n_gt: int
    n_det: int
    sap: dict[float, float]
    prf: dict[float, scoring.PRF]
    precision: np.ndarray = field(repr=False)
    recall: np.ndarray = field(repr=False)
    duplicates: int = 0  # false positives at 10 px that lie within 10 px of a matched gt
    # sAP10 and P/R/F at 10 px with ground truth shorter than SHORT_GT ignored.
    sap_short_ignored: float = float("nan")
    prf_short_ignored: scoring.PRF | None = None
    seeds: str = ""
    details: list[ImageDetail] = field(default_factory=list, repr=False)


def _sap(
    detections: Sequence[tuple[Segments, np.ndarray, np.ndarray | None]],
    threshold: float,
    masks: Sequence[np.ndarray | None] | None,
    matched: Sequence[scoring.ImageScore],
    min_gt_length: float = 0.0,
) -> float:
    try:
        return scoring.structural_ap(
            detections,
            threshold,
            min_gt_length=min_gt_length,
            ignore_masks=masks,
            matched=matched,
        )
    except ValueError:  # no ground truth at all
        return float("nan")


def _match_all(
    detections: Sequence[tuple[Segments, np.ndarray, np.ndarray | None]],
    threshold: float,
    masks: Sequence[np.ndarray | None],
    min_gt_length: float = 0.0,
) -> list[scoring.ImageScore]:
    """Each image matched once per threshold and convention (the slow part on YorkUrban);
    scores default to lengths, as in :func:`harness.scoring.pr_curve`."""
    out = []
    for (det, gt, scores), mask in zip(detections, masks, strict=True):
        d = np.asarray(det, np.float64).reshape(-1, 4)
        key = scoring.segment_lengths(d) if scores is None else scores
        out.append(
            scoring.score_image(
                d, gt, threshold, key, min_gt_length=min_gt_length, ignore_mask=mask
            )
        )
    return out


def _prf_of(matched: Sequence[scoring.ImageScore]) -> scoring.PRF:
    return scoring.aggregate(
        {
            "tp": int(r.tp.sum()),
            "n_det": int(r.det_counted.sum()),
            "n_gt": int(r.gt_counted.sum()),
        }
        for r in matched
    )


def image_details(
    detections: Sequence[tuple[Segments, np.ndarray, np.ndarray | None]],
    matched: Sequence[scoring.ImageScore],
    contrast: Sequence[np.ndarray] | None = None,
    labels: Sequence[np.ndarray] | None = None,
) -> list[ImageDetail]:
    """Per image, the 10 px matching with every ground truth counted, for the breakdowns."""
    out = []
    for k, ((det, gt, _scores), r) in enumerate(zip(detections, matched, strict=True)):
        d = np.asarray(det, np.float64).reshape(-1, 4)
        g = np.asarray(gt, np.float64).reshape(-1, 4)
        error = np.full(g.shape[0], np.nan)
        hit = np.flatnonzero(r.matched >= 0)
        if hit.size:
            dist = scoring.endpoint_distance(d[hit], g[r.matched[hit]])
            error[r.matched[hit]] = np.diagonal(dist)
        out.append(
            ImageDetail(
                score=r,
                det_length=scoring.segment_lengths(d),
                gt_length=scoring.segment_lengths(g),
                gt_contrast=None if contrast is None else np.asarray(contrast[k]),
                gt_label=None if labels is None else np.asarray(labels[k]),
                gt_error=error,
            )
        )
    return out


def score_set(
    dataset: str,
    detector: str,
    detections: Sequence[tuple[Segments, np.ndarray, np.ndarray | None]],
    masks: Sequence[np.ndarray | None] | None = None,
    contrast: Sequence[np.ndarray] | None = None,
    labels: Sequence[np.ndarray] | None = None,
    seeds: str = "",
) -> AccuracyResult:
    """Scores ``(det, gt, scores)`` per image: sAP and micro-averaged P/R/F per threshold,
    both with every ground truth segment and with those shorter than ``SHORT_GT`` ignored;
    ``masks`` (one per image, or None) are ignore regions."""
    mask_of = list(masks) if masks is not None else [None] * len(detections)
    sap: dict[float, float] = {}
    prf: dict[float, scoring.PRF] = {}
    matched: dict[float, list[scoring.ImageScore]] = {}
    for t in THRESHOLDS:
        matched[t] = _match_all(detections, t, mask_of)
        sap[t] = _sap(detections, t, mask_of, matched[t])
        prf[t] = _prf_of(matched[t])
    at10 = matched.get(CURVE_THRESHOLD) or _match_all(detections, CURVE_THRESHOLD, mask_of)
    short = _match_all(detections, CURVE_THRESHOLD, mask_of, SHORT_GT)
    precision, recall = scoring.pr_curve(
        detections, CURVE_THRESHOLD, ignore_masks=mask_of, matched=at10
    )
    return AccuracyResult(
        sap_short_ignored=_sap(detections, CURVE_THRESHOLD, mask_of, short, SHORT_GT),
        prf_short_ignored=_prf_of(short),
        seeds=seeds,
        details=image_details(detections, at10, contrast, labels),
        duplicates=count_duplicates(detections, CURVE_THRESHOLD, at10),
        dataset=dataset,
        detector=detector,
        images=len(detections),
        n_gt=sum(int(np.asarray(gt).reshape(-1, 4).shape[0]) for _, gt, _ in detections),
        n_det=sum(int(np.asarray(det).reshape(-1, 4).shape[0]) for det, _, _ in detections),
        sap=sap,
        prf=prf,
        precision=precision,
        recall=recall,
    )


def count_duplicates(
    detections: Sequence[tuple[Segments, np.ndarray, np.ndarray | None]],
    threshold: float,
    matched: Sequence[scoring.ImageScore] | None = None,
) -> int:
    """False positives that are within ``threshold`` of some ground truth segment: they lost
    only because a better-ranked detection had already taken it (double reports).
    ``matched``: the images' matching at ``threshold``, when the caller has it."""
    total = 0
    for k, (det, gt, scores) in enumerate(detections):
        d = np.asarray(det, np.float64).reshape(-1, 4)
        g = np.asarray(gt, np.float64).reshape(-1, 4)
        if d.shape[0] == 0 or g.shape[0] == 0:
            continue
        if matched is not None:
            tp, counted = matched[k].tp, matched[k].det_counted
        else:
            tp, _ = scoring.match(d, g, threshold, scores)
            counted = np.ones(d.shape[0], dtype=bool)
        near = scoring.endpoint_distance(d, g).min(axis=1) < threshold
        total += int(np.count_nonzero(near & ~tp & counted))
    return total


def evaluate(dataset: Dataset, detector: str, detect: DetectFn) -> AccuracyResult:
    """Runs ``detect`` on every image of ``dataset`` and scores the lot."""
    detections = []
    for _name, image, gt in dataset.items:
        segments, scores = detect(image)
        detections.append((np.asarray(segments, np.float64).reshape(-1, 4), gt, scores))
    return score_set(
        dataset.name,
        detector,
        detections,
        masks=dataset.masks,
        contrast=dataset.gt_contrast(),
        labels=dataset.labels,
        seeds=dataset.seeds,
    )


def our_options() -> dict[str, Any]:
    """The options our detector runs with: the defaults, sent explicitly (and reported)."""
    return dict(reference.DEFAULT_OPTIONS)


def hough_params() -> dict[str, float]:
    return {**HOUGH_PARAMS, "minLength": float(our_options()["minLength"])}


def gray_of(image: np.ndarray) -> np.ndarray:
    """The gray image the baselines see: the same BT.601 luma as our GPU pass."""
    return image if image.ndim == 2 else luminance(image)


def ours_detector(harness: Harness, options: dict[str, Any]) -> DetectFn:
    def detect(image: np.ndarray) -> tuple[Segments, np.ndarray]:
        result = harness.detect(image, options)
        return result.lines.astype(np.float64), result.column("score").astype(np.float64)

    return detect


def baseline_detector(name: str) -> DetectFn:
    fn = baselines.DETECTORS[name]

    def detect(image: np.ndarray) -> tuple[Segments, np.ndarray]:
        return fn(gray_of(image))

    return detect


def synthetic_sets(count: int) -> list[Dataset]:
    out = []
    for level in ("low", "high"):
        spec = synthetic.DEGRADATIONS[level]
        assert spec is not None
        out.append(
            Dataset(
                name=f"synthetic-{level}",
                items=synthetic.benchmark_set(level, count),
                seeds="tuning",
                description=(
                    f"{count} scenes 640×480, blur σ {spec.blur_sigma:g}, noise σ "
                    f"{spec.noise_sigma:g}, JPEG q{spec.jpeg_quality}"
                ),
            )
        )
    return out


def broad_sets(count: int) -> list[Dataset]:
    """The broadened scenes (``harness.synthetic.broad_set``) at both camera levels, for the
    tuning seed and, reported apart, the held-out seed."""
    out = []
    for level in synthetic.CAMERAS:
        cam = synthetic.CAMERAS[level]
        for seeds, seed in (
            ("tuning", synthetic.TUNING_SEED),
            ("held-out", synthetic.HELD_OUT_SEED),
        ):
            scenes = synthetic.broad_set(level, count, seed=seed)
            out.append(
                Dataset(
                    name=f"broad-{level}-s{seed}",
                    items=[(name, sc.image, sc.gt) for name, sc in scenes],
                    masks=[sc.ignore for _, sc in scenes],
                    labels=[sc.labels for _, sc in scenes],
                    seeds=seeds,
                    description=(
                        f"{count} broadened scenes 640×480 (seed {seed}, {seeds}): blur σ "
                        f"{cam.blur_sigma[0]:g}–{cam.blur_sigma[1]:g}, vignetting "
                        f"{cam.vignetting[0]:g}–{cam.vignetting[1]:g}, Bayer shot noise "
                        f"{cam.shot[0]:g}–{cam.shot[1]:g}·signal + read σ "
                        f"{cam.read[0]:g}–{cam.read[1]:g}, demosaicked, colour JPEG "
                        f"q{cam.jpeg_quality[0]}–{cam.jpeg_quality[1]}"
                    ),
                )
            )
    return out


def load_yorkurban(root: Path, limit: int | None = None) -> Dataset | None:
    """YorkUrban images with Cho's annotations (0-based, pixel centres), or None if absent."""
    images_dir, table = root / "images", root / "cho_gt.csv"
    if not images_dir.is_dir() or not table.is_file():
        return None
    gt: dict[str, list[list[float]]] = defaultdict(list)
    with open(table, newline="") as handle:
        for row in csv.DictReader(handle):
            gt[row["image"]].append([float(row[k]) for k in ("x1", "y1", "x2", "y2")])
    names = sorted(
        p.name for p in images_dir.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES
    )
    if limit is not None:
        names = names[:limit]
    items = [
        (
            name,
            load_image(images_dir / name),
            np.asarray(gt.get(name, []), np.float64).reshape(-1, 4),
        )
        for name in names
    ]
    return Dataset(
        name="yorkurban",
        items=items,
        seeds="dev half",
        description=f"{len(items)} images of the dev set, Cho et al. annotations",
    )


# --------------------------------------------------------------------------- speed


@dataclass
class SpeedResult:
    """Median milliseconds per frame of one method at one size.

    ``pipeline_ms``: the detection alone (ours: the passes and the one read-back of the counts
    and the line list that waits for them; native OpenCV: ``detect`` on the gray image;
    OpenCV.js: cvtColor→Canny→HoughLinesP).
    ``total_ms``: with getting the RGBA frame in and the segments out (ours: texture upload and
    segment read-back; native: with cvtColor RGBA→gray; OpenCV.js: copy into the wasm heap
    and copy of the lines out).
    """

    method: str
    width: int
    height: int
    pipeline_ms: float
    total_ms: float
    frames: int
    segments: int | None = None
    total_iqr: tuple[float, float] | None = None  # 25th and 75th percentile of total ms


@dataclass
class ProfileResult:
    """Our per-pass medians with ``profile: true`` (each pass waits for the GPU)."""

    width: int
    height: int
    passes: dict[str, float]
    pipeline_ms: float
    frames: int


OUR_TIMING_KEYS = ("upload", "pipeline", "readback", "total")


def speed_frame(width: int, height: int, photo: Path = SPEED_PHOTO) -> np.ndarray:
    """The speed test frame: ``photo`` resized (Lanczos) to ``width`` × ``height``, RGBA."""
    with Image.open(photo) as image:
        rgb = image.convert("RGB").resize((width, height), Image.Resampling.LANCZOS)
    return to_rgba(np.asarray(rgb, dtype=np.uint8))


def _median(values: Sequence[float]) -> float:
    return float(np.median(np.asarray(values, dtype=np.float64))) if values else float("nan")


def _iqr(values: Sequence[float]) -> tuple[float, float] | None:
    if not values:
        return None
    q1, q3 = np.percentile(np.asarray(values, dtype=np.float64), [25, 75])
    return float(q1), float(q3)


def time_ours(
    harness: Harness,
    rgba: np.ndarray,
    options: dict[str, Any],
    frames: int,
    warmup: int,
    profile: bool,
    method: str = "detect",
) -> list[dict[str, float]]:
    """Timings of ``frames`` runs of our detector on ``rgba`` (after ``warmup`` runs)."""
    if warmup:
        harness.benchmark(rgba, options, warmup, profile, method)
    runs = harness.benchmark(rgba, options, frames, profile, method)
    return [{k: float(v) for k, v in run.items()} for run in runs]


def time_native(
    name: str, rgba: np.ndarray, frames: int, warmup: int
) -> tuple[list[float], list[float], int]:
    """(pipeline ms, total ms per frame, segments) of a native OpenCV detector."""
    import cv2

    fn = baselines.DETECTORS[name]
    pipeline, total = [], []
    count = 0
    for i in range(warmup + frames):
        t0 = time.perf_counter()
        gray = cv2.cvtColor(rgba, cv2.COLOR_RGBA2GRAY)
        t1 = time.perf_counter()
        segments, _ = fn(gray)
        t2 = time.perf_counter()
        count = int(segments.shape[0])
        if i >= warmup:
            pipeline.append((t2 - t1) * 1000.0)
            total.append((t2 - t0) * 1000.0)
    return pipeline, total, count


OPENCVJS_HTML = """<!doctype html>
<html lang="en">
<head><meta charset="utf-8"><title>OpenCV.js Canny + HoughLinesP benchmark</title></head>
<body>
  <!-- Written by harness/bench.py into a temporary copy of web/; not part of the app. -->
  <script>window.harnessPage = { state: 'loading', error: null };</script>
  <script src="opencv.js"></script>
  <script src="opencvjs-bench.js"></script>
</body>
</html>
"""

OPENCVJS_SCRIPT = r"""
(function () {
  const page = window.harnessPage;
  function fromBase64(b64) {
    const binary = atob(b64);
    const bytes = new Uint8Array(binary.length);
    for (let i = 0; i < binary.length; i++) bytes[i] = binary.charCodeAt(i);
    return bytes;
  }
  // opencv.js 4.5 returns an Emscripten Module with a `then` that passes the Module itself,
  // a thenable, so awaiting it never settles: poll for the embind classes instead.
  function whenReady() {
    return new Promise((resolve, reject) => {
      const started = performance.now();
      const poll = () => {
        if (window.cv && window.cv.Mat) { resolve(); return; }
        if (performance.now() - started > 120000) {
          reject(new Error('opencv.js did not initialise within 120 s'));
          return;
        }
        setTimeout(poll, 20);
      };
      poll();
    });
  }
  whenReady().then(() => {
    const cv = window.cv;
    page.info = () => {
      const build = cv.getBuildInformation ? cv.getBuildInformation() : '';
      const line = build.split('\n').find((l) => l.includes('Version control')) || '';
      return { version: line.split(':').slice(1).join(':').trim() };
    };
    // The same RGBA frame `frames` times: copy in, cvtColor → Canny → HoughLinesP, copy out.
    page.benchmark = (b64, width, height, p, frames) => {
      const bytes = fromBase64(b64);
      const src = new cv.Mat(height, width, cv.CV_8UC4);
      const gray = new cv.Mat();
      const edges = new cv.Mat();
      const lines = new cv.Mat();
      const runs = [];
      try {
        for (let i = 0; i < frames; i++) {
          const t0 = performance.now();
          src.data.set(bytes);
          const t1 = performance.now();
          cv.cvtColor(src, gray, cv.COLOR_RGBA2GRAY);
          cv.Canny(gray, edges, p.low, p.high, p.aperture, false);
          cv.HoughLinesP(edges, lines, p.rho, p.theta, p.votes, p.minLength, p.maxGap);
          const t2 = performance.now();
          const out = new Int32Array(lines.data32S);
          const t3 = performance.now();
          runs.push({ upload: t1 - t0, pipeline: t2 - t1, readback: t3 - t2, total: t3 - t0,
            count: out.length / 4 });
        }
      } finally {
        src.delete(); gray.delete(); edges.delete(); lines.delete();
      }
      return runs;
    };
    page.state = 'ready';
  }, (error) => {
    page.state = 'error';
    page.error = String(error && error.message ? error.message : error);
  });
})();
"""


@contextlib.contextmanager
def web_root_with_opencvjs(opencvjs: Path = OPENCVJS) -> Iterator[Path]:
    """A temporary copy of ``web/`` plus ``opencv.js`` and the ``opencvjs.html`` page."""
    tmp = Path(tempfile.mkdtemp(prefix="linemaps-bench-"))
    try:
        root = tmp / "web"
        shutil.copytree(ROOT / "web", root)
        shutil.copyfile(opencvjs, root / "opencv.js")
        (root / "opencvjs.html").write_text(OPENCVJS_HTML)
        (root / "opencvjs-bench.js").write_text(OPENCVJS_SCRIPT)
        yield root
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def opencvjs_version() -> str | None:
    if not OPENCVJS_PACKAGE.is_file():
        return None
    import json

    return str(json.loads(OPENCVJS_PACKAGE.read_text()).get("version"))


# --------------------------------------------------------------------------- tables


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub markdown table; the first column left-aligned, the others right-aligned."""
    align = [":---"] + ["---:"] * (len(headers) - 1)
    lines = ["| " + " | ".join(headers) + " |", "| " + " | ".join(align) + " |"]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def _f3(value: float) -> str:
    return "–" if value != value else f"{value:.3f}"


def _pct(value: float) -> str:
    return "–" if value != value else f"{value * 100:.1f}"


def _ms(value: float) -> str:
    if value != value:
        return "–"
    return f"{value:.1f}" if value >= 10 else f"{value:.2f}"


ACCURACY_HEADERS = (
    "Set",
    "Detector",
    "Images",
    "GT",
    "Det/img",
    "sAP5",
    "sAP10",
    "P@5",
    "R@5",
    "F@5",
    "P@10",
    "R@10",
    "F@10",
    "Dup@10",
)


def accuracy_table(results: Sequence[AccuracyResult]) -> str:
    rows = []
    for r in results:
        p5, p10 = r.prf[5.0], r.prf[10.0]
        rows.append(
            [
                r.dataset,
                r.detector,
                r.images,
                r.n_gt,
                f"{r.n_det / max(r.images, 1):.1f}",
                _pct(r.sap[5.0]),
                _pct(r.sap[10.0]),
                _f3(p5["precision"]),
                _f3(p5["recall"]),
                _f3(p5["f"]),
                _f3(p10["precision"]),
                _f3(p10["recall"]),
                _f3(p10["f"]),
                _f3(r.duplicates / r.n_det if r.n_det else float("nan")),
            ]
        )
    return markdown_table(ACCURACY_HEADERS, rows)


CONVENTION_HEADERS = (
    "Set",
    "Seeds",
    "Detector",
    "GT",
    "Det/img",
    "P@10",
    "R@10",
    "F@10",
    "sAP10",
    "GT ≥10 px",
    "F@10 (GT ≥10)",
    "sAP10 (GT ≥10)",
)


def convention_table(results: Sequence[AccuracyResult]) -> str:
    """F@10 and sAP10 under both conventions: every ground truth segment counts, and
    ground truth shorter than ``SHORT_GT`` counts neither as hit nor as miss."""
    rows = []
    for r in results:
        p10 = r.prf[10.0]
        short = r.prf_short_ignored
        rows.append(
            [
                r.dataset,
                r.seeds or "–",
                r.detector,
                p10["n_gt"],
                f"{r.n_det / max(r.images, 1):.1f}",
                _f3(p10["precision"]),
                _f3(p10["recall"]),
                _f3(p10["f"]),
                _pct(r.sap[10.0]),
                "–" if short is None else short["n_gt"],
                "–" if short is None else _f3(short["f"]),
                _pct(r.sap_short_ignored),
            ]
        )
    return markdown_table(CONVENTION_HEADERS, rows)


def _bin_labels(edges: Sequence[float]) -> list[str]:
    """``a–b`` for each pair of edges (a ≤ value < b), ``≥last`` for the open bin."""
    return [*(f"{a:g}–{b:g}" for a, b in itertools.pairwise(edges)), f"≥{edges[-1]:g}"]


def _bin_index(values: np.ndarray, edges: Sequence[float]) -> np.ndarray:
    return np.searchsorted(np.asarray(edges[1:], np.float64), values, side="right")


def binned_recall(
    result: AccuracyResult, key: str, edges: Sequence[float] = ()
) -> dict[str, tuple[int, int]]:
    """Ground truth found at 10 px (every segment counted) per bin: ``{bin: (tp, n_gt)}``.

    ``key`` is ``length`` or ``contrast`` (binned by ``edges``) or ``element`` (the
    dataset's per-segment labels). Bins without ground truth are left out."""
    counts: dict[str, list[int]] = {}
    names = _bin_labels(edges) if edges else []
    for detail in result.details:
        if key == "length":
            values = detail.gt_length
        elif key == "contrast":
            if detail.gt_contrast is None:
                return {}
            values = detail.gt_contrast
        elif key == "element":
            if detail.gt_label is None:
                return {}
            values = detail.gt_label
        else:
            raise ValueError(f"unknown breakdown {key!r}")
        found = np.zeros(detail.gt_length.shape[0], dtype=bool)
        taken = detail.score.matched[detail.score.tp]
        found[taken] = True
        groups = values if key == "element" else np.asarray(names)[_bin_index(values, edges)]
        for group, hit in zip(groups.tolist(), found.tolist(), strict=True):
            c = counts.setdefault(str(group), [0, 0])
            c[0] += int(hit)
            c[1] += 1
    order = names if key != "element" else sorted(counts)
    return {g: (counts[g][0], counts[g][1]) for g in order if g in counts}


def binned_precision(
    result: AccuracyResult, edges: Sequence[float] = LENGTH_BINS
) -> dict[str, tuple[int, int]]:
    """Counted detections that matched at 10 px, per detection length bin:
    ``{bin: (tp, n_det)}``."""
    names = _bin_labels(edges)
    counts = {n: [0, 0] for n in names}
    for detail in result.details:
        counted = detail.score.det_counted
        idx = _bin_index(detail.det_length[counted], edges)
        tp = detail.score.tp[counted]
        for i, hit in zip(idx.tolist(), tp.tolist(), strict=True):
            counts[names[i]][0] += int(hit)
            counts[names[i]][1] += 1
    return {n: (c[0], c[1]) for n, c in counts.items() if c[1]}


def median_endpoint_error(result: AccuracyResult) -> dict[str, float]:
    """Per scene element, the median endpoint distance of found ground truth (px)."""
    errors: dict[str, list[float]] = defaultdict(list)
    for detail in result.details:
        if detail.gt_label is None:
            return {}
        found = np.zeros(detail.gt_length.shape[0], dtype=bool)
        found[detail.score.matched[detail.score.tp]] = True
        for label, err in zip(
            detail.gt_label[found].tolist(), detail.gt_error[found].tolist(), strict=True
        ):
            errors[str(label)].append(err)
    return {k: float(np.median(v)) for k, v in sorted(errors.items())}


def breakdown_table(
    results: Sequence[AccuracyResult], key: str, edges: Sequence[float] = ()
) -> str:
    """Rows: set and detector; columns: bins, each ``recall (n)`` (``precision (n)`` for
    ``det-length``); ``element`` adds the median endpoint error of found ground truth."""
    cells: list[tuple[AccuracyResult, dict[str, tuple[int, int]]]] = []
    for r in results:
        is_det = key == "det-length"
        table = binned_precision(r, edges) if is_det else binned_recall(r, key, edges)
        if table:
            cells.append((r, table))
    if not cells:
        return ""
    bins: list[str] = []
    for _, table in cells:
        bins += [b for b in table if b not in bins]
    if key != "element":
        ref = _bin_labels(edges)
        bins = [b for b in ref if b in bins]
    rows = []
    for r, table in cells:
        row = [r.dataset, r.detector]
        for b in bins:
            hit, n = table.get(b, (0, 0))
            row.append(f"{hit / n:.2f} ({n})" if n else "–")
        if key == "element":
            err = median_endpoint_error(r)
            row += [f"{err[b]:.2f}" if b in err else "–" for b in bins]
        rows.append(row)
    headers = ["Set", "Detector", *bins]
    if key == "element":
        headers += [f"err {b}" for b in bins]
    return markdown_table(headers, rows)


SPEED_HEADERS = (
    "Method",
    "Size",
    "Pipeline ms",
    "Total ms",
    "Total IQR ms",
    "Frames",
    "Segments",
)


def speed_table(results: Sequence[SpeedResult]) -> str:
    rows = [
        [
            r.method,
            f"{r.width}×{r.height}",
            _ms(r.pipeline_ms),
            _ms(r.total_ms),
            "–" if r.total_iqr is None else f"{_ms(r.total_iqr[0])}–{_ms(r.total_iqr[1])}",
            r.frames,
            "–" if r.segments is None else r.segments,
        ]
        for r in results
    ]
    return markdown_table(SPEED_HEADERS, rows)


RATIO_HEADERS = (
    "Comparator",
    "Size",
    "Their total ms",
    "Our total ms",
    "Speed-up (total)",
    "Speed-up (pipeline)",
)


def ratio_table(results: Sequence[SpeedResult]) -> str:
    """Their ms / our ms per size: above 1 means ours is faster."""
    ours = {(r.width, r.height): r for r in results if r.method == OURS}
    rows = []
    for r in results:
        mine = ours.get((r.width, r.height))
        if r.method in (OURS, OURS_ASYNC) or mine is None:
            continue
        rows.append(
            [
                r.method,
                f"{r.width}×{r.height}",
                _ms(r.total_ms),
                _ms(mine.total_ms),
                f"{r.total_ms / mine.total_ms:.2f}×",
                f"{r.pipeline_ms / mine.pipeline_ms:.2f}×",
            ]
        )
    return markdown_table(RATIO_HEADERS, rows)


def profile_table(profiles: Sequence[ProfileResult]) -> str:
    names: list[str] = []
    for p in profiles:
        names += [n for n in p.passes if n not in names]
    headers = ["Pass", *(f"{p.width}×{p.height} ms" for p in profiles)]
    rows = [[n, *(_ms(p.passes.get(n, float("nan"))) for p in profiles)] for n in names]
    rows.append(["**sum of passes**", *(_ms(sum(p.passes.values())) for p in profiles)])
    rows.append(["pipeline (profiled run)", *(_ms(p.pipeline_ms) for p in profiles)])
    return markdown_table(headers, rows)


# --------------------------------------------------------------------------- plots


def plot_pr(results: Sequence[AccuracyResult], dataset: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.5), dpi=110)
    for r in results:
        if r.dataset != dataset:
            continue
        label = f"{r.detector} (sAP10 {r.sap[10.0] * 100:.1f}, F {r.prf[10.0]['f']:.2f})"
        ax.plot(r.recall, r.precision, label=label, linewidth=1.4)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_title(f"{dataset}: precision / recall at {CURVE_THRESHOLD:g} px")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_speed(results: Sequence[SpeedResult], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5), dpi=110)
    methods = list(dict.fromkeys(r.method for r in results))
    for method in methods:
        rows = sorted((r for r in results if r.method == method), key=lambda r: r.width * r.height)
        mpx = [r.width * r.height / 1e6 for r in rows]
        (line,) = ax.plot(mpx, [r.total_ms for r in rows], marker="o", label=f"{method} total")
        if method == OURS:
            ax.plot(
                mpx,
                [r.pipeline_ms for r in rows],
                marker="s",
                linestyle="--",
                color=line.get_color(),
                label=f"{method} pipeline",
            )
    ax.set_yscale("log")
    ax.set_xlabel("megapixels (640×480, 1280×720)")
    ax.set_ylabel("ms per frame (median)")
    ax.set_title("Time per frame vs image size")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# --------------------------------------------------------------------------- report


@dataclass
class Report:
    meta: dict[str, str] = field(default_factory=dict)
    accuracy: list[AccuracyResult] = field(default_factory=list)
    datasets: list[Dataset] = field(default_factory=list)
    speed: list[SpeedResult] = field(default_factory=list)
    profiles: list[ProfileResult] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    plots: dict[str, str] = field(default_factory=dict)  # caption -> path relative to report
    accuracy_notes: list[str] = field(default_factory=list)  # shown inside the accuracy block
    command: str = ""
    engines: list[str] = field(default_factory=list)  # the per-engine block (bench_engines)


def profile_comparison(report: Report) -> str:
    """One sentence: the sum of the profiled passes against the unprofiled pipeline."""
    ours = {(r.width, r.height): r.pipeline_ms for r in report.speed if r.method == OURS}
    parts, ratios = [], []
    for p in report.profiles:
        base = ours.get((p.width, p.height))
        if base:
            total = sum(p.passes.values())
            ratios.append(total / base)
            parts.append(
                f"{p.width}×{p.height}: {total:.0f} ms summed vs {base:.0f} ms unprofiled "
                f"({total / base:.2f}×)"
            )
    if not parts:
        return ""
    text = "Measured here: " + "; ".join(parts)
    if all(0.9 <= r <= 1.1 for r in ratios):
        text += " — equal within noise, so on this renderer the syncs cost next to nothing"
    return text + "."


ACCURACY_BEGIN = "<!-- bench:accuracy:begin (python -m harness bench --no-speed rewrites this) -->"
ACCURACY_END = "<!-- bench:accuracy:end -->"


def loss_lines(results: Sequence[AccuracyResult], margin: float = 0.05) -> list[str]:
    """Where ours finds less than the best classical peer: per set and breakdown, the bins
    with at least 20 ground truth segments where our recall trails by more than ``margin``."""
    lines = []
    by_set: dict[str, list[AccuracyResult]] = defaultdict(list)
    for r in results:
        by_set[r.dataset].append(r)
    for name, rs in by_set.items():
        ours = next((r for r in rs if r.detector == OURS), None)
        peers = [r for r in rs if r.detector != OURS]
        if ours is None or not peers:
            continue
        for key, edges in (("length", LENGTH_BINS), ("contrast", CONTRAST_BINS), ("element", ())):
            mine = binned_recall(ours, key, edges)
            gaps = []
            for b, (hit, n) in mine.items():
                if n < 20:
                    continue
                best = max(
                    ((binned_recall(p, key, edges).get(b, (0, 1)), p.detector) for p in peers),
                    key=lambda t: t[0][0] / max(t[0][1], 1),
                )
                (phit, pn), who = best
                if phit / max(pn, 1) - hit / n > margin:
                    gaps.append(f"{b}: {hit / n:.2f} vs {who} {phit / max(pn, 1):.2f} (n {n})")
            if gaps:
                lines.append(f"**{name}**, by {key}: " + "; ".join(gaps))
    return lines


def breakdown_section(report: Report) -> list[str]:
    """Both scoring conventions, then recall by ground truth length, contrast and scene
    element and precision by detection length, all at 10 px."""
    out = [
        "## Accuracy by convention, length, contrast and scene element",
        "",
        f"F@10 and sAP10 under two conventions: every ground truth segment counts (as above), "
        f"and ground truth shorter than {SHORT_GT:g} px counts neither as hit nor as miss (a "
        "detection that takes such a segment is left out of the detection count too). "
        "*Seeds*: `tuning` sets may be looked at while tuning the detector, `held-out` ones "
        "only to report (see `harness.synthetic.HELD_OUT_SEED`). The breakdowns are at 10 px "
        "with every segment counted; a cell is `recall (ground truth count)`, or "
        "`precision (detection count)` for detection length. Contrast is the gray-level step "
        "measured in the image across the middle 60 % of each ground truth segment, ±1.5 px "
        "off the line (`harness.scoring.segment_contrast`; bars thinner than 3 px read low). "
        "`err` columns: median endpoint distance (px) of the found ground truth. What these "
        "figures say about where our detector loses, and what to change: `docs/ACCURACY.md`.",
        "",
        convention_table(report.accuracy),
        "",
    ]
    for title, key, edges in (
        ("Recall by ground truth length (px)", "length", LENGTH_BINS),
        ("Recall by ground truth contrast (gray levels)", "contrast", CONTRAST_BINS),
        ("Recall and endpoint error by scene element (synthetic)", "element", ()),
        ("Precision by detection length (px)", "det-length", LENGTH_BINS),
    ):
        table = breakdown_table(report.accuracy, key, edges)
        if table:
            out += [f"### {title}", "", table, ""]
    gaps = loss_lines(report.accuracy)
    if gaps:
        out += [
            "### Where ours trails the best classical peer (recall, by more than 0.05)",
            "",
            *(f"- {g}" for g in gaps),
            "",
        ]
    return out


def accuracy_run_note(report: Report) -> str:
    """One line naming the accuracy-only run, for a block spliced into an older report."""
    keys = ("Date", "Source", "Renderer", "Load average at start", "Run time")
    return "Accuracy block from a separate `--no-speed` run: " + "; ".join(
        f"{k.lower()} {report.meta[k]}" for k in keys if k in report.meta
    )


def splice_accuracy(old: str, new: str) -> str:
    """``old`` with its accuracy block replaced by ``new``'s (for runs without speed).

    The block lies between ``ACCURACY_BEGIN`` and ``ACCURACY_END``; a report written before
    the markers existed has it from ``## Accuracy`` up to the next section that is not about
    accuracy. Without an accuracy block in ``old`` the new one goes before ``## Speed`` (or
    at the end)."""
    nb, ne = new.find(ACCURACY_BEGIN), new.find(ACCURACY_END)
    if nb < 0 or ne < 0:
        return old
    block = new[nb : ne + len(ACCURACY_END)]
    ob, oe = old.find(ACCURACY_BEGIN), old.find(ACCURACY_END)
    if ob >= 0 and oe > ob:
        return old[:ob] + block + old[oe + len(ACCURACY_END) :]
    start = old.find("\n## Accuracy\n")
    if start >= 0:
        end = old.find("\n## ", start + 1)
        while end >= 0 and old.startswith("\n## Accuracy", end):
            end = old.find("\n## ", end + 1)
        end = len(old) if end < 0 else end
        return old[: start + 1] + block + "\n" + old[end:]
    speed = old.find("\n## Speed\n")
    if speed >= 0:
        return old[: speed + 1] + block + "\n" + old[speed:]
    return old.rstrip("\n") + "\n\n" + block + "\n"


def render_report(report: Report) -> str:
    out = ["# Benchmarks", ""]
    out += [
        "Generated by `python -m harness bench` (harness/bench.py); do not edit by hand, "
        "re-run it. Figures are measured, not timed tests.",
        "",
        "## Machine",
        "",
    ]
    out += [f"- **{key}:** {value}" for key, value in report.meta.items()]
    out.append("")
    if report.notes:
        out += ["## Notes", ""]
        out += [f"- {note}" for note in report.notes]
        out.append("")
    if report.accuracy:
        out += [
            ACCURACY_BEGIN,
            "## Accuracy",
            "",
            *(f"- {note}" for note in report.accuracy_notes),
            *([""] if report.accuracy_notes else []),
            "Greedy one-to-one matching by each detector's ranking (ours: the `score` column; "
            "LSD: NFA when OpenCV reports it, else length; FLD, EDLines: length), endpoint "
            "distance in pixels (`harness.scoring`). sAP*t* is the structural AP ×100 at *t* "
            "px, computed over the whole set; P/R/F are micro-averaged over the set at 5 and "
            "10 px with every segment each detector returns. These sAP figures use the image's "
            "own pixels and the square root of the summed squared endpoint distances, so they "
            "compare detectors here but not with published sAP10 numbers. Dup@10 is the "
            "share of detections that are false positives at 10 px although they lie within "
            "10 px of a ground truth segment (taken by a better-ranked detection): mostly "
            "double reports of one edge.",
            "",
        ]
        for d in report.datasets:
            out.append(f"- **{d.name}:** {d.description}")
        out += ["", accuracy_table(report.accuracy), ""]
        out += breakdown_section(report)
        out += [ACCURACY_END, ""]
    if report.speed:
        out += [
            "## Speed",
            "",
            "Median milliseconds per frame on `tests/data/photos/building.jpg` (868×600) "
            "resized with Lanczos to each size. *Pipeline*: ours = the passes from the "
            "uploaded frame to the one synchronous read-back of the counts and the line list "
            "(`timings.pipeline`); "
            "native OpenCV = `detect` on the gray image; OpenCV.js = cvtColor → Canny → "
            "HoughLinesP. *Total*: ours = texture upload + pipeline + segment read-back "
            "(`timings.total`); native = with `cvtColor` RGBA→gray; OpenCV.js = with the "
            "copy of the RGBA bytes into the wasm heap and of the lines out. *ours "
            "(detectAsync)*: the non-blocking call a page showing video makes, one frame at a "
            "time: total = from queueing the frame to the resolved promise (the fence is polled "
            "every millisecond, then the read-back); no pipeline figure, since nothing waits in "
            "between. Speed-up = their ms / our ms (`detect`): above 1 ours is faster.",
            "",
            speed_table(report.speed),
            "",
        ]
        if any(r.method not in (OURS, OURS_ASYNC) for r in report.speed):
            out += [ratio_table(report.speed), ""]
    if report.engines:
        out += [*report.engines, ""]
    if report.profiles:
        out += [
            "### Per pass (ours, `profile: true`)",
            "",
            "Each pass is followed by a GPU sync (a 1-pixel read) so that it can be timed on "
            "its own. That serialises the passes and adds a round trip per pass, so on a GPU "
            "the per-pass figures sum to more than the unprofiled pipeline; they show where "
            "the time goes, not what a frame costs. `pyramid` covers both HistoPyramid "
            "reductions, `scan.step` all pointer-jumping steps. " + profile_comparison(report),
            "",
            profile_table(report.profiles),
            "",
        ]
    if report.plots:
        out += ["## Plots", ""]
        for caption, rel in report.plots.items():
            out += [f"![{caption}]({rel})", ""]
    out += [
        "## Reproduce",
        "",
        "```sh",
        "apt-get install chromium                 # Debian/Ubuntu; or set LINEMAPS_CHROMIUM",
        "python3 -m venv .venv && .venv/bin/pip install -e '.[test,bench]'",
        "npm ci                                   # includes @techstark/opencv-js (dev only)",
        report.command or ".venv/bin/python -m harness bench",
        "```",
        "",
        "`--quick` is a smoke test (3 images per set, 3 frames; writes only with `--out`); "
        "`--no-speed` / `--no-accuracy` skip a part; `--images N` sets the synthetic set "
        "size, `--frames N` the timed frames per measurement. YorkUrban is read from "
        "`../shared/data/yorkurban-dev` (or `--yorkurban PATH`) and is never copied here.",
        "",
    ]
    return "\n".join(out)


def write_report(report: Report, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render_report(report) + _kept_sections(path))


def _kept_sections(path: Path) -> str:
    """Sections other benchmarks wrote into the report (``<!-- section:NAME -->`` to
    ``<!-- /section:NAME -->``, e.g. harness/bench_dask.py's), kept when it is re-generated."""
    old = path.read_text() if path.exists() else ""
    kept = re.findall(r"<!-- section:([\w-]+) -->.*?<!-- /section:\1 -->\n?", old, re.S)
    out = ""
    for name in kept:
        start = old.index(f"<!-- section:{name} -->")
        end = old.index(f"<!-- /section:{name} -->") + len(f"<!-- /section:{name} -->")
        out += "\n" + old[start:end] + "\n"
    return out


# --------------------------------------------------------------------------- driver


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--quick", action="store_true", help="smoke test: 3 images per set, 3 frames"
    )
    parser.add_argument("--no-speed", action="store_true", help="skip the speed part")
    parser.add_argument("--no-accuracy", action="store_true", help="skip the accuracy part")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help=f"report path, plots go to its img/ folder (default {DEFAULT_OUT.relative_to(ROOT)}"
        "; with --quick nothing is written unless --out is given)",
    )
    parser.add_argument(
        "--images", type=int, default=None, help="images per synthetic set (20; --quick 3)"
    )
    parser.add_argument(
        "--frames", type=int, default=None, help="timed frames per measurement (30; --quick 3)"
    )
    parser.add_argument(
        "--yorkurban",
        type=Path,
        default=YORKURBAN,
        help="YorkUrban folder with images/ and cho_gt.csv (default ../shared/data/yorkurban-dev)",
    )
    parser.add_argument(
        "--chromium", metavar="PATH", help="Chromium binary (or $LINEMAPS_CHROMIUM)"
    )
    parser.add_argument(
        "--engines",
        default="all",
        metavar="LIST",
        help="engines of the per-engine speed table: all (default), none, or a comma-separated "
        "list of chromium, chromium-llvmpipe, firefox, webkit",
    )
    parser.add_argument(
        "--engines-only",
        action="store_true",
        help="only the per-engine table: rewrites that block of the report, keeps the rest",
    )


def _cpu_model() -> str:
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def _git_state() -> str:
    """The commit the figures were measured on (read-only git queries)."""
    import subprocess

    def git(*cmd: str) -> str:
        return subprocess.run(
            ["git", *cmd], cwd=ROOT, capture_output=True, text=True, check=True, timeout=10
        ).stdout.strip()

    try:
        commit = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return "unknown (not a git checkout)"
    return f"commit {commit}" + (" with uncommitted changes" if dirty else "")


def _machine_meta(harness: Harness | None, cv2_version: str | None) -> dict[str, str]:
    meta = {
        "Date": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "CPU": f"{_cpu_model()}, {os.cpu_count()} logical CPUs",
        "Load average at start": ", ".join(f"{x:.2f}" for x in os.getloadavg()),
        "OS": platform.platform(),
        "Python": platform.python_version() + f", NumPy {np.__version__}",
        "OpenCV (native)": cv2_version or "not installed",
        "OpenCV.js": opencvjs_version() or "not installed",
    }
    if harness is not None:
        info = harness.info
        meta["Chromium"] = f"{info.chromium} (headless, {info.version})"
        meta["Renderer"] = f"`{info.renderer_string}`"
    options = ", ".join(f"{k} {v}" for k, v in our_options().items())
    meta["Our options"] = f"defaults, passed explicitly ({options})"
    meta["Source"] = _git_state()
    return meta


def run_accuracy(
    harness: Harness, report: Report, count: int, york: Path, york_limit: int | None
) -> None:
    datasets = synthetic_sets(count) + broad_sets(count)
    yorkset = load_yorkurban(york, york_limit)
    if yorkset is None:
        note = f"YorkUrban not found at {york} (needs images/ and cho_gt.csv): skipped."
        log(f"note: {note}")
        report.notes.append(note)
    else:
        datasets.append(yorkset)
    detectors: dict[str, DetectFn] = {OURS: ours_detector(harness, our_options())}
    available = baselines.available()
    for name, label in BASELINE_NAMES.items():
        if available[name]:
            detectors[label] = baseline_detector(name)
    missing = [label for name, label in BASELINE_NAMES.items() if not available[name]]
    if missing:
        note = (
            f"OpenCV baselines unavailable ({', '.join(missing)}): install the bench extra, "
            "`.venv/bin/pip install -e '.[bench]'`; only our detector is reported for those."
        )
        log(f"note: {note}")
        report.notes.append(note)
    report.datasets = datasets
    for dataset in datasets:
        for label, detect in detectors.items():
            start = time.perf_counter()
            result = evaluate(dataset, label, detect)
            report.accuracy.append(result)
            log(
                f"  {dataset.name:<16} {label:<14} sAP10 {result.sap[10.0] * 100:5.1f}  "
                f"F@10 {result.prf[10.0]['f']:.3f}  ({time.perf_counter() - start:.1f} s)"
            )
    print("\n## Accuracy\n")
    print(accuracy_table(report.accuracy))
    print()
    print("\n".join(breakdown_section(report)))


def run_speed(harness: Harness, report: Report, frames: int, warmup: int, opencvjs: bool) -> None:
    available = baselines.available()
    options = our_options()
    frames_rgba = {size: speed_frame(*size) for size in SIZES}
    for (width, height), rgba in frames_rgba.items():
        log(f"  ours {width}×{height}: {frames} frames, then {frames} profiled")
        count = len(harness.detect(rgba, options))
        runs = time_ours(harness, rgba, options, frames, warmup, profile=False)
        report.speed.append(
            SpeedResult(
                OURS,
                width,
                height,
                _median([r["pipeline"] for r in runs]),
                _median([r["total"] for r in runs]),
                frames,
                count,
                _iqr([r["total"] for r in runs]),
            )
        )
        # detectAsync, as a page showing video runs it: no pipeline figure (nothing waits
        # between queueing and the read-back), the total from queueing to the resolved promise.
        runs = time_ours(
            harness, rgba, options, frames, warmup, profile=False, method="detectAsync"
        )
        totals = [r["total"] for r in runs]
        report.speed.append(
            SpeedResult(
                OURS_ASYNC,
                width,
                height,
                float("nan"),
                _median(totals),
                frames,
                count,
                _iqr(totals),
            )
        )
        prof = time_ours(harness, rgba, options, frames, warmup, profile=True)
        names = [k for k in prof[0] if k not in OUR_TIMING_KEYS]
        report.profiles.append(
            ProfileResult(
                width,
                height,
                {n: _median([r.get(n, 0.0) for r in prof]) for n in names},
                _median([r["pipeline"] for r in prof]),
                frames,
            )
        )
        for name, label in BASELINE_NAMES.items():
            if not available[name]:
                continue
            log(f"  {label} (native) {width}×{height}: {frames} frames")
            pipeline, total, n = time_native(name, rgba, frames, warmup)
            report.speed.append(
                SpeedResult(
                    f"{label} (native)",
                    width,
                    height,
                    _median(pipeline),
                    _median(total),
                    frames,
                    n,
                    _iqr(total),
                )
            )
    if not any(available.values()):
        report.notes.append("OpenCV is not installed: no native timings.")
    if opencvjs:
        try:
            harness.open("opencvjs.html")
        except HarnessError as error:
            note = f"OpenCV.js page failed: {error}"
            log(f"note: {note}")
            report.notes.append(note)
        else:
            hough = hough_params()
            for (width, height), rgba in frames_rgba.items():
                log(f"  {HOUGH} {width}×{height}: {frames} frames")
                b64 = encode(rgba)
                harness.call("benchmark", b64, width, height, hough, max(warmup, 1))
                runs = harness.call("benchmark", b64, width, height, hough, frames)
                report.speed.append(
                    SpeedResult(
                        HOUGH,
                        width,
                        height,
                        _median([r["pipeline"] for r in runs]),
                        _median([r["total"] for r in runs]),
                        frames,
                        int(runs[-1]["count"]),
                        _iqr([r["total"] for r in runs]),
                    )
                )
            params = ", ".join(f"{k} {v:g}" for k, v in hough.items())
            report.notes.append(
                f"OpenCV.js {opencvjs_version()} (wasm, single thread) runs in the same "
                f"headless Chromium as ours; Canny + HoughLinesP parameters: {params}."
            )
    # Sort: per size, ours first.
    order = {OURS: 0, OURS_ASYNC: 1}
    report.speed.sort(key=lambda r: (r.width * r.height, order.get(r.method, 2)))
    print("\n## Speed\n")
    print(speed_table(report.speed))
    if any(r.method not in (OURS, OURS_ASYNC) for r in report.speed):
        print()
        print(ratio_table(report.speed))
    print("\n### Per pass (profile: true; each pass synchronised, so they sum to more)\n")
    print(profile_table(report.profiles))


def context_notes(renderer: str) -> list[str]:
    """What a reader must know to read the timings: a CPU renderer, a busy machine."""
    notes = []
    cpus = os.cpu_count() or 1
    soft = next((n for n in ("SwiftShader", "llvmpipe") if n.lower() in renderer.lower()), None)
    if soft:
        notes.append(
            f"The WebGL renderer is {soft}, a CPU implementation of the GPU API, on {cpus} "
            "CPU cores: our timings measure CPU emulation of the pipeline and say nothing "
            "about its speed on a GPU. The OpenCV comparators run natively (or as wasm) on "
            "the same cores."
        )
    load = os.getloadavg()[0]
    if load > 0.5 * cpus:
        notes.append(
            f"The machine was shared: load average {load:.2f} on {cpus} CPUs at the start, "
            "so the timings are noisy (medians of many frames limit, but do not remove, that)."
        )
    return notes


def _write_plots(report: Report, out: Path) -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        note = "matplotlib is not installed (`.venv/bin/pip install -e '.[bench]'`): no plots."
        log(f"note: {note}")
        report.notes.append(note)
        return
    img = out.parent / "img"
    img.mkdir(parents=True, exist_ok=True)
    for dataset in dict.fromkeys(r.dataset for r in report.accuracy):
        path = img / f"pr-{dataset}.png"
        plot_pr(report.accuracy, dataset, path)
        report.plots[f"PR curves at 10 px, {dataset}"] = f"img/{path.name}"
    if report.speed:
        path = img / "speed.png"
        plot_speed(report.speed, path)
        report.plots["ms per frame vs image size"] = f"img/{path.name}"


def engines_block(
    names: Sequence[str], frames: int, warmup: int, reuse: dict[str, Harness] | None = None
) -> list[str]:
    """The per-engine section (harness.bench_engines), also printed."""
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    frames_rgba = {size: speed_frame(*size) for size in SIZES}
    rows, notes = bench_engines.run_engines(names, frames_rgba, frames, warmup, log, reuse)
    load_end = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    meta = (
        f"Measured {dt.datetime.now(dt.UTC).strftime('%Y-%m-%d %H:%M UTC')} on "
        f"{_cpu_model()} ({os.cpu_count()} logical CPUs), load average {load} at the start "
        f"and {load_end} at the end."
    )
    print("\n### Per engine\n")
    print(bench_engines.engine_table(rows))
    busy = max(os.getloadavg()[0], float(load.split(",")[0])) > (os.cpu_count() or 1)
    return bench_engines.engines_section(rows, notes, meta, busy)


def run_engines_only(names: Sequence[str], frames: int, warmup: int, out: Path) -> int:
    """``--engines-only``: the per-engine block alone, spliced into ``out``."""
    if not names:
        log("error: --engines-only with --engines none measures nothing")
        return 2
    block = "\n".join(engines_block(names, frames, warmup))
    old = out.read_text() if out.is_file() else "# Benchmarks\n"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(bench_engines.splice_engines(old, block))
    log(f"rewrote the per-engine block of {out}")
    return 0


def main(args: argparse.Namespace) -> int:
    quick = bool(args.quick)
    count = args.images if args.images is not None else (3 if quick else 20)
    frames = args.frames if args.frames is not None else (3 if quick else 30)
    warmup = 1 if quick else 3
    york_limit = count if quick else None
    out: Path | None = args.out if args.out is not None else (None if quick else DEFAULT_OUT)
    if count < 1 or frames < 1:
        log("error: --images and --frames must be at least 1")
        return 2

    try:
        import cv2

        cv2_version: str | None = cv2.__version__
    except ImportError:
        cv2_version = None
        log("note: OpenCV (cv2) is not installed: only our detector is reported.")

    use_opencvjs = not args.no_speed and OPENCVJS.is_file()
    report = Report()
    argv = ["python -m harness bench", *sys.argv[2:]] if sys.argv[1:2] == ["bench"] else []
    report.command = ".venv/bin/" + " ".join(argv) if argv else ""
    if not args.no_speed and not OPENCVJS.is_file():
        note = (
            f"OpenCV.js not found ({OPENCVJS.relative_to(ROOT)}): run `npm ci`; "
            "Canny + HoughLinesP skipped."
        )
        log(f"note: {note}")
        report.notes.append(note)
    if cv2_version is None:
        report.notes.append("OpenCV (cv2) is not installed: only our detector is reported.")

    try:
        engine_names = [] if args.engines == "none" else matrix_names(args.engines)
    except ValueError as error:
        log(f"error: --engines: {error}")
        return 2
    if args.engines_only:
        return run_engines_only(engine_names, frames, warmup, out or DEFAULT_OUT)

    started = time.perf_counter()
    with contextlib.ExitStack() as stack:
        root = stack.enter_context(web_root_with_opencvjs()) if use_opencvjs else None
        try:
            harness = stack.enter_context(
                Harness(chromium=args.chromium, root=root, ready_timeout=120.0)
            )
        except ChromiumNotFoundError as error:
            log(f"error: {error}")
            return 2
        except HarnessError as error:
            log(f"error: {error}")
            return 3
        report.meta = _machine_meta(harness, cv2_version)
        report.notes.extend(context_notes(harness.info.renderer_string))
        log(f"renderer: {harness.info.renderer_string}")
        try:
            if not args.no_accuracy:
                log("accuracy:")
                run_accuracy(harness, report, count, args.yorkurban, york_limit)
            if not args.no_speed:
                log("speed:")
                run_speed(harness, report, frames, warmup, use_opencvjs)
                if engine_names:
                    log("speed per engine:")
                    if use_opencvjs:
                        harness.open("harness.html")
                    report.engines = engines_block(
                        engine_names, frames, warmup, {"chromium": harness}
                    )
        except HarnessError as error:
            log(f"error: {error}")
            return 3
    elapsed = time.perf_counter() - started
    report.meta["Load average at end"] = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    report.meta["Run time"] = f"{elapsed:.0f} s"
    if out is None:
        log(f"done in {elapsed:.0f} s (--quick: no report written; give --out to write one)")
        return 0
    if args.no_speed and out.is_file():
        # Only the accuracy block is new: keep the speed figures (and the machine they were
        # measured on) that the file already has; the block names its own run.
        report.accuracy_notes = [accuracy_run_note(report), *report.notes]
        out.write_text(splice_accuracy(out.read_text(), render_report(report)))
        log(f"done in {elapsed:.0f} s; rewrote the accuracy block of {out}")
        return 0
    _write_plots(report, out)
    write_report(report, out)
    log(
        f"done in {elapsed:.0f} s; wrote {out}"
        + (f" and {len(report.plots)} plots" if report.plots else "")
    )
    return 0
