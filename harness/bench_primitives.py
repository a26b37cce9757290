"""``python -m harness bench-primitives``: quadrilateral figures on synthetic marker scenes.

Recall and precision of the quadrilaterals, the corner error of matched ones, duplicates, and
the extra milliseconds the primitive stage adds per frame (WebGL, SwiftShader here). Writes
``docs/PRIMITIVES.md`` (the figures) and overlays of the real photos into ``docs/img/``.

Matching: a detection matches a ground-truth quad when the mean distance between their corners
(best of the four cyclic alignments; both are clockwise on screen) is at most ``MATCH_PX``; each
ground truth is matched once, further matches count as duplicates. Detections inside a marker
(its inner pattern) are neither true nor false positives.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from .markers import QuadScene, quad_set

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "docs" / "PRIMITIVES.md"
PHOTOS = ROOT / "tests" / "data" / "photos"
OVERLAY_PHOTOS = ("left01.jpg", "sudoku.png", "box.png")
MATCH_PX = 3.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--count", type=int, default=20, help="scenes per noise level (20)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the Markdown file")
    parser.add_argument("--no-write", action="store_true", help="print the figures, write nothing")


def align(det: np.ndarray, gt: np.ndarray) -> tuple[float, np.ndarray]:
    """Mean corner distance of the best cyclic alignment, and the per-corner distances."""
    best = (np.inf, np.zeros(4))
    for shift in range(4):
        d = np.hypot(*(np.roll(det, shift, axis=0) - gt).T)
        if d.mean() < best[0]:
            best = (float(d.mean()), d)
    return best


def _inside(points: np.ndarray, quad: np.ndarray, margin: float = 1.0) -> bool:
    e = np.roll(quad, -1, axis=0) - quad
    rel = points[:, None, :] - quad[None, :, :]
    cross = e[None, :, 0] * rel[..., 1] - e[None, :, 1] * rel[..., 0]
    norm = np.hypot(e[:, 0], e[:, 1])[None, :]
    return bool(np.all(cross / norm >= margin))


def score_scene(scene: QuadScene, corners: np.ndarray) -> dict[str, Any]:
    """tp / fp / fn / duplicates and matched corner errors for one scene."""
    matched = np.zeros(len(scene.corners), bool)
    errors: list[float] = []
    tp = fp = dup = 0
    hits = np.zeros(len(scene.corners), bool)
    for det in corners:
        best, best_k, best_d = np.inf, -1, None
        for k, gt in enumerate(scene.corners):
            m, d = align(det, gt)
            if m < best:
                best, best_k, best_d = m, k, d
        if best <= MATCH_PX:
            if matched[best_k]:
                dup += 1
            else:
                matched[best_k] = True
                tp += 1
                errors.extend(best_d.tolist())
            hits[best_k] = True
        elif any(
            kind == "marker" and _inside(det, gt)
            for kind, gt in zip(scene.kind, scene.corners, strict=True)
        ):
            continue  # the marker's inner pattern
        else:
            fp += 1
    return {
        "tp": tp,
        "fp": fp,
        "dup": dup,
        "matched": matched,
        "errors": errors,
    }


# The option sets the table reports: the defaults, and a wider turn range for strong perspective.
SETTINGS: dict[str, dict[str, Any]] = {
    "70–110° (default)": {},
    "60–120°": {"minAngle": 60, "maxAngle": 120},
}


def evaluate(h: Any, scenes: list[QuadScene], options: dict[str, Any]) -> dict[str, Any]:
    rows = []
    extra_ms = []
    both_ms = []
    for scene in scenes:
        found = h.detect(scene.image, None, ["quads"], options)
        extra_ms.append(found.timings["primitives"])
        rows.append((scene, score_scene(scene, found.quads.corners)))
        if not options:
            both = h.detect(scene.image, None, ["quads", "parallel"], options)
            both_ms.append(both.timings["primitives"])
    return {"rows": rows, "ms": extra_ms, "both_ms": both_ms}


def summarise(rows: list[tuple[QuadScene, dict[str, Any]]], min_side: float = 0.0) -> dict:
    tp = fp = dup = n_gt = 0
    errors: list[float] = []
    marker_hits = marker_total = 0
    for scene, r in rows:
        keep = scene.side >= min_side
        n_gt += int(keep.sum())
        tp += int((r["matched"] & keep).sum())
        fp += r["fp"]
        dup += r["dup"]
        errors.extend(r["errors"])
        for k, kind in enumerate(scene.kind):
            if kind == "marker" and keep[k]:
                marker_total += 1
                marker_hits += int(r["matched"][k])
    return {
        "gt": n_gt,
        "recall": tp / max(n_gt, 1),
        "precision": tp / max(tp + fp, 1),
        "marker_recall": marker_hits / max(marker_total, 1),
        "markers": marker_total,
        "median_error": float(np.median(errors)) if errors else float("nan"),
        "p90_error": float(np.percentile(errors, 90)) if errors else float("nan"),
        "duplicates": dup,
    }


def overlays(h: Any, out_dir: Path) -> list[tuple[str, int, int, Path, dict[str, float]]]:
    """Overlay PNGs of the photos, and the stage's time on each (median of 5 frames)."""
    from .images import load_image
    from .overlay import draw_overlay

    out_dir.mkdir(parents=True, exist_ok=True)
    made = []
    for name in OVERLAY_PHOTOS:
        image = load_image(PHOTOS / name)
        ms: dict[str, float] = {}
        for label, kinds in (("quads", ["quads"]), ("both", ["quads", "parallel"])):
            runs = [h.detect(image, None, kinds).timings for _ in range(5)]
            ms[label] = float(np.median([t["primitives"] for t in runs]))
            ms["frame"] = float(np.median([t["upload"] + t["pipeline"] for t in runs]))
        det = h.detect(image, None, ["quads", "parallel"])
        path = out_dir / f"primitives-{Path(name).stem}.png"
        draw_overlay(
            image, det.lines, quads=det.quads, parallel=det.parallel, segments=det.segments
        ).save(path)
        ms["segments"] = len(det)
        made.append((name, len(det.quads), len(det.parallel), path, ms))
    return made


def main(args: argparse.Namespace) -> int:
    from .browser import Harness

    levels = ("clean", "low", "high")
    results = {}
    with Harness() as h:
        renderer = h.info.renderer_string
        for level in levels:
            t0 = time.perf_counter()
            scenes = quad_set(level, count=args.count, seed=args.seed)
            for label, options in SETTINGS.items():
                results[level, label] = evaluate(h, scenes, options)
            print(f"[bench-primitives] {level}: {time.perf_counter() - t0:.1f} s", flush=True)
        made = [] if args.no_write else overlays(h, ROOT / "docs" / "img")
    lines = [
        "| level | turn range | quads | recall | precision | markers ≥ 50 px: recall |"
        " median corner error | 90th pct | duplicates | ms/frame: quads | quads + parallel |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for level in levels:
        for label in SETTINGS:
            r = results[level, label]
            s = summarise(r["rows"])
            m = summarise(r["rows"], min_side=50.0)
            both = f"{np.median(r['both_ms']):.1f}" if r["both_ms"] else "–"
            lines.append(
                f"| {level} | {label} | {s['gt']} | {s['recall']:.3f} | {s['precision']:.3f} | "
                f"{m['marker_recall']:.3f} ({m['markers']}) | {s['median_error']:.3f} px | "
                f"{s['p90_error']:.3f} px | {s['duplicates']} | {np.median(r['ms']):.1f} | "
                f"{both} |"
            )
    table = "\n".join(lines)
    print(table)
    for name, nq, npar, path, ms in made:
        print(f"{name}: {nq} quads, {npar} parallel pairs → {path.relative_to(ROOT)} {ms}")
    if not args.no_write:
        write_doc(args.out, table, made, renderer, args)
    return 0


# Measured by hand (r22-grid); not recomputed by this benchmark, kept verbatim in its output.
SUDOKU_DIAGNOSIS = """\
## Why the sudoku cells are not closed (issue 22, measured on the twin)

`sudoku.png` shows 81 grid cells; the end-to-start quad search closes 2 (13 with
`--merge-gap -1`). No option is the cause (NumPy twin, `harness.primitives.find_quads` on
`reference.detect`'s line list, `crossReach` 0; merge gap 4 / −1): `window` 6 gives 3 / 21,
8 gives 4 / 27; turns 30°–150° 2 / 13; `minSide` 10 2 / 13; all three loosened 8 / 31;
`maxQuads` is far off. The cause is where the cells' sides end. A side is a segment along a
whole row or column of the grid (the thin crossing lines barely interrupt the edge under blur
2, and the merge joins what they do), so a cell's corner lies at neither segment's end. Of the
311 segments ≥ 20 px, 81 have a turning start within ±3 px of their end (all `quads.next` can
see), 113 others have a turning segment running through that point instead.
The fix, now in the detector (`crossReach`, default 3 px; `docs/ALGORITHM.md`, "Quads by
crossings"; GPU passes `quads.cross` and `quads.chain`, identical in the twin): intersect lines
rather than look up ends. A chain enters a segment where it crosses the previous side and
leaves at the nearest crossing at least `minSide` further on, with a segment that turns
70°–110° in the chain's sense, reaches the crossing within r px and runs on at least `minSide`
past it (without that condition a piece of the same edge that ends just past the corner is
taken, and 45 cells are found). With r = 3: 77 chains, 72 distinct cells of the 81 after the
duplicates are dropped (a quad whose corners all lie within ¼ side of an earlier one: most
such pairs are one cell by the inner edges of its four grid lines and, the other sense, by
their outer edges); `detect` on sudoku.png gives 2 + 72 quads, every added one on a cell
(corners within ¼ cell of the cell's, by a homography from the grid's outer corners). With
r = 6: 2 + 79 quads, 79 distinct cells. Of the r = 3 chains' 308 corners only 44
are an end meeting a start; 224 have one side ending or starting there (a T), 40 have both running
through (an X). Without the merge there are fewer X corners (3 of 296), but accepting a T only
at a side's end (the next side passes within r px) closes 3 (9 without the merge): most T
corners are the other way round, the next side starting on a side that runs on — a side's
successor depends on where along it the chain entered, which one successor list per segment
end cannot hold. The 9 cells still missed were not diagnosed one by one.
"""


def write_doc(out: Path, table: str, made: list, renderer: str, args: argparse.Namespace) -> None:
    photos = "\n".join(
        f"| `{name}` | {ms['segments']} | {nq} | {npar} | {ms['frame']:.0f} | "
        f"{ms['quads']:.1f} | {ms['both']:.1f} |"
        for name, nq, npar, path, ms in made
    )
    images = "\n".join(f"![{name}](img/{path.name})" for name, _, _, path, _ in made)
    text = f"""# Primitives — measured

Reproduce with `python -m harness bench-primitives` (`--count {args.count} --seed {args.seed}`;
renderer: {renderer}). The rules are in `docs/ALGORITHM.md` ("6. primitives").

## Quadrilaterals on synthetic scenes

{args.count} scenes of 640×480 per level, each with up to four quadrilaterals — square markers
(black border, 3×3 inner cells; 60 %) and plain rectangles — under random perspective-like
warps, sides 30–300 px (log-uniform), with thin clutter bars; degraded as the line benchmark's
levels (`clean`; `low`: blur 0.6, noise 2, JPEG 90; `high`: blur 1.5, noise 12, JPEG 40).
A detection matches when its mean corner distance to a ground-truth quad is ≤ {MATCH_PX:g} px;
detections inside a marker (its pattern) are not counted. Corner error: per corner of the
matched quads. The times are the medians of what `detect(…, {{primitives: ['quads']}})` (and
`['quads', 'parallel']`) adds to a frame: queueing the passes and reading the compact lists
back (`timings.primitives`).

{table}

Targets: recall ≥ 0.95 for markers with sides ≥ 50 px at low noise, median corner
error ≤ 0.5 px, no quadrilateral reported twice.

What the misses are (counted on the 40 scenes of each set, default turns, 2026-12-24): in
`clean` and `low` 7 of the 10 and 9 misses turn a corner by less than 70° or more than 110°
(the 60°–120° rows find them), the others have their four sides in the line list but no
chain links them, or lack a side the open chain of three does not close. A side missing
from the line list (cut by an occluder, too faint, or an edge within a small fraction of a
degree of the boundary between two layers' central halves, a limit of the detector: see
`ALGORITHM.md`) is closed by the open chain of three when the luma shows its edge. In
`high` most of the 34 misses (2026-12-24, on the 7×7 kernel) lacked one side or more (broken
by noise into pieces the merge does not join, or too faint); since `blur` 3 takes the 9×9
kernel on these frames (noise σ 12), 15 are left (recall 0.787 → 0.906), not recounted by
cause. Precision: in `clean` and `low` every reported quad is a real
one (inner marker patterns are not counted, see above); in `high` the false positives, when
counted (two, 2026-12-24), were real rectangles with one corner 11 px off (an open chain whose
first side stops short of the corner, so the fitted closing side follows it). None is
reported twice.

## Photos

Time of the stage per frame on the photos (median of 5; SwiftShader, so the CPU's): the
parallel pairs cost most, for the coverage map's points (one vertex per pixel of the longest
segment, for every segment).

| photo | segments | quads | pairs | frame ms | + quads ms | + quads + parallel ms |
|---|---|---|---|---|---|---|
{photos}

Quadrilaterals in green (corner 0 marked), parallel pairs in yellow (their two segments and a
thin line between their midpoints), the line segments underneath in their direction's colour.
In `left01.jpg` the chessboard's inner squares are found, black and white (their green
outlines coincide); the squares on the board's rim have no edge towards the white frame.

{images}

{SUDOKU_DIAGNOSIS}"""
    out.write_text(text)
