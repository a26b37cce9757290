"""``python -m harness bench-paired --base REV``: the speed of a change, paired in one run.

A speed claim holds only when the code before and after the change is timed on the same
machine at the same time: a shared machine's load drifts by more than most changes gain. This
command exports ``web/`` as it was at ``--base`` (``git archive``) next to this checkout's
``web/``, opens one browser page on each, per engine of :data:`harness.engines.MATRIX`, and
times them in alternating rounds (base, head, head, base, ...) so that drift falls on both
alike. Per engine and image it prints the median ``timings.total`` of each, the ratio
head ÷ base, and whether the two give the same line list (bytes), which tells a pure speed
change from one that changes the output.

It measures; it asserts nothing (speed goals live in benchmarks, never in tests).
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .browser import Harness, HarnessError
from .engines import MATRIX, matrix_names
from .images import load_image

ROOT = Path(__file__).resolve().parent.parent


@dataclass
class PairedRow:
    """One engine and image: median ms of base and head, and whether their outputs agree."""

    engine: str
    renderer: str
    image: str
    base_ms: float
    head_ms: float
    same_output: bool
    base_segments: int
    head_segments: int

    @property
    def ratio(self) -> float:
        return self.head_ms / self.base_ms if self.base_ms > 0 else float("nan")


@dataclass(frozen=True)
class PairSettings:
    """How each side is timed: ``rounds`` alternating rounds of ``frames`` timed frames after
    ``warmup`` untimed ones, with these detector ``options`` and (optionally) ``primitives``
    (``{"kinds": [...], "options": {...}, "markerOptions": {...}}``), through ``method``."""

    rounds: int
    frames: int
    warmup: int
    options: dict[str, Any]
    primitives: dict[str, Any] | None = None
    method: str = "detect"


@contextlib.contextmanager
def exported_web(rev: str, repo: Path = ROOT) -> Iterator[Path]:
    """``web/`` as it was at ``rev``, in a temporary directory removed afterwards.

    ValueError naming ``rev`` when it is not a commit of ``repo`` (or ``repo`` is no git
    checkout, as in an installed package)."""
    try:
        archive = subprocess.run(
            ["git", "-C", str(repo), "archive", "--format=tar", rev, "web"],
            capture_output=True,
            check=False,
        )
    except FileNotFoundError:
        raise ValueError("bench-paired needs git on PATH to export --base") from None
    if archive.returncode != 0:
        why = archive.stderr.decode(errors="replace").strip().splitlines()
        raise ValueError(f"--base {rev}: not a commit of {repo} ({why[-1] if why else 'git'})")
    tmp = Path(tempfile.mkdtemp(prefix="linemaps-paired-"))
    try:
        with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
            tar.extractall(tmp, filter="data")
        yield tmp / "web"
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _images(paths: Sequence[str]) -> list[tuple[str, np.ndarray]]:
    """The frames to time: the given files, or by default a 640×480 synthetic scene and the
    640×480 photo ``left01.jpg`` (edges everywhere, as a camera sees them)."""
    if paths:
        return [(Path(p).name, load_image(p)) for p in paths]
    from .synthetic import make_scene

    scene, _ = make_scene(np.random.default_rng(0))
    out = [("synthetic 640×480", scene)]
    photo = ROOT / "tests" / "data" / "photos" / "left01.jpg"
    if photo.is_file():
        out.append(("left01 640×480", load_image(photo)))
    return out


def _digest(detection: Any) -> str:
    """The line list's bytes, and the primitives' JSON when they ran (timings left out, and
    what the frame took: a base commit's page may not report it)."""
    digest = hashlib.sha256(np.ascontiguousarray(detection.segments).tobytes())
    record = detection.to_json("")
    for key in ("ms", "timings", "segments", "kernel", "threshold"):
        record.pop(key, None)
    digest.update(json.dumps(record, sort_keys=True).encode())
    return digest.hexdigest()


def run_pairs(
    engines: Sequence[str],
    base_root: Path,
    head_root: Path,
    images: Sequence[tuple[str, np.ndarray]],
    settings: PairSettings,
    log: Callable[[str], None],
) -> tuple[list[PairedRow], list[str]]:
    """Times every engine's base and head pages; (rows, one note per engine that failed)."""
    rows: list[PairedRow] = []
    notes: list[str] = []
    for engine in engines:
        browser, renderer = MATRIX[engine]
        try:
            with (
                Harness(browser=browser, renderer=renderer, root=base_root) as base,
                Harness(browser=browser, renderer=renderer, root=head_root) as head,
            ):
                info = head.info.renderer_string
                log(f"{engine}: {info}")
                for name, image in images:
                    rows.append(_pair(engine, info, name, image, (base, head), settings))
                    log(f"  {name}: {rows[-1].base_ms:.1f} → {rows[-1].head_ms:.1f} ms")
        except HarnessError as error:
            notes.append(f"{engine}: {error}")
            log(f"{engine}: not measured: {error}")
    return rows, notes


def _pair(
    engine: str,
    renderer: str,
    name: str,
    image: np.ndarray,
    sides: tuple[Harness, Harness],
    settings: PairSettings,
) -> PairedRow:
    prims = settings.primitives or {}
    detections = [
        h.detect(
            image,
            settings.options,
            primitives=prims.get("kinds"),
            primitive_options=prims.get("options"),
            marker_options=prims.get("markerOptions"),
        )
        for h in sides
    ]

    def timed(side: Harness, frames: int) -> list[dict[str, float]]:
        return side.benchmark(
            image, settings.options, frames, method=settings.method, primitives=settings.primitives
        )

    for side in sides:
        timed(side, settings.warmup)
    times: list[list[float]] = [[], []]
    for r in range(settings.rounds):
        # ABBA: the order flips every round, so neither side always runs first (warm caches).
        for k in (0, 1) if r % 2 == 0 else (1, 0):
            times[k].extend(float(t["total"]) for t in timed(sides[k], settings.frames))
    return PairedRow(
        engine=engine,
        renderer=renderer,
        image=name,
        base_ms=float(np.median(times[0])),
        head_ms=float(np.median(times[1])),
        same_output=_digest(detections[0]) == _digest(detections[1]),
        base_segments=len(detections[0].segments),
        head_segments=len(detections[1].segments),
    )


def table(rows: Sequence[PairedRow], base: str) -> str:
    lines = [
        f"| engine | image | base {base} (ms) | head (ms) | head ÷ base | same output |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        same = "yes" if row.same_output else f"no ({row.base_segments} → {row.head_segments})"
        lines.append(
            f"| {row.engine} | {row.image} | {row.base_ms:.1f} | {row.head_ms:.1f} | "
            f"{row.ratio:.3f}× | {same} |"
        )
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--base", required=True, metavar="REV", help="the commit to compare with")
    parser.add_argument(
        "--engines",
        default="chromium",
        help=f"comma-separated, of {', '.join(MATRIX)}, or all (default: chromium)",
    )
    parser.add_argument("--rounds", type=int, default=6, help="alternating rounds (6)")
    parser.add_argument("--frames", type=int, default=5, help="timed frames per round (5)")
    parser.add_argument("--warmup", type=int, default=3, help="untimed frames first (3)")
    parser.add_argument(
        "--method", choices=("detect", "detectAsync"), default="detect", help="(detect)"
    )
    parser.add_argument(
        "--options", type=json.loads, default={}, metavar="JSON", help="detector options"
    )
    parser.add_argument("--quads", action="store_true", help="time quadrilaterals too")
    parser.add_argument("--markers", metavar="DICT", help="time marker decoding too (4X4_50, …)")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    parser.add_argument("images", nargs="*", metavar="IMAGE", help="default: synthetic + left01")
    parser.epilog = (
        "'same output' compares the line list's bytes (and the quads' or markers' JSON when "
        "they are timed) of one detect on each side: a pure speed change says yes."
    )


def main(args: argparse.Namespace) -> int:
    try:
        engines = matrix_names(args.engines)
    except ValueError as error:
        print(f"bench-paired: {error}", file=sys.stderr)
        return 2
    if min(args.rounds, args.frames) < 1 or args.warmup < 0:
        print("bench-paired: --rounds and --frames must be ≥ 1, --warmup ≥ 0", file=sys.stderr)
        return 2
    kinds = (["quads"] if args.quads else []) + (["markers"] if args.markers else [])
    primitives = None
    if kinds:
        primitives = {"kinds": kinds, "options": {}, "markerOptions": {}}
        if args.markers:
            primitives["markerOptions"] = {"dictionary": args.markers}

    def log(text: str) -> None:
        print(text, file=sys.stderr, flush=True)

    try:
        images = _images(args.images)
        with exported_web(args.base) as base_root:
            load = os.getloadavg()
            settings = PairSettings(
                args.rounds, args.frames, args.warmup, args.options, primitives, args.method
            )
            rows, notes = run_pairs(engines, base_root, ROOT / "web", images, settings, log)
            load_end = os.getloadavg()
    except (ValueError, OSError) as error:
        print(f"bench-paired: {error}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps([{**row.__dict__, "ratio": row.ratio} for row in rows], indent=1))
    else:
        print(table(rows, args.base))
        print(
            f"\n{args.method}, median of {args.rounds} rounds × {args.frames} frames each side; "
            f"load average {load[0]:.2f} at the start, {load_end[0]:.2f} at the end."
        )
    for note in notes:
        print(f"not measured: {note}")
    return 0 if rows else 1
