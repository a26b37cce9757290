"""``python -m harness``: the command line.

``python -m harness detect [options] IMAGE...`` prints ONE JSON document on stdout (or one result
per line with ``--jsonl``); messages and the progress bar go to stderr. Exit codes: 0 all images
processed, 1 some inputs failed (each named on stderr), 2 no browser engine (or its driver, or
Xvfb) installed, or bad usage, 3 the browser side failed.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import nullcontext
from pathlib import Path
from typing import Any, ClassVar, TextIO

from . import options as schema
from . import primitives, reference
from .browser import EngineMissingError, Harness, HarnessError
from .engines import ENGINES, RENDERERS
from .images import ImageError, expand_inputs, load_image
from .overlay import draw_overlay
from .result import Detection


class ReferenceBackend:
    """The NumPy twin, without a browser: same options, same records."""

    header: ClassVar[dict[str, Any]] = {
        "renderer": "numpy-reference",
        "browser": None,
        "webgl": None,
    }

    def detect(
        self,
        image: Any,
        options: dict[str, Any],
        kinds: list[str] | None = None,
        primitive_options: dict[str, Any] | None = None,
    ) -> Detection:
        start = time.perf_counter()
        segments = reference.detect(image, options)
        found: dict[str, Any] = {}
        if kinds:
            h, w = image.shape[:2]
            found = primitives.detect_primitives(segments, w, h, kinds, primitive_options)
        return Detection(
            width=int(image.shape[1]),
            height=int(image.shape[0]),
            segments=segments,
            fields=list(reference.FIELDS),
            ms=(time.perf_counter() - start) * 1000.0,
            quads=found.get("quads"),
            parallel=found.get("parallel"),
        )

    def __enter__(self) -> ReferenceBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_BROWSER = 0, 1, 2, 3


class Progress:
    """A one-line progress bar on stderr, only when stderr is a terminal."""

    def __init__(self, total: int, stream: TextIO = sys.stderr) -> None:
        self.total = total
        self.stream = stream
        self.enabled = total > 1 and stream.isatty()
        self.start = time.monotonic()

    def update(self, done: int, name: str) -> None:
        if not self.enabled:
            return
        width = 30
        filled = int(width * done / self.total)
        rate = done / max(time.monotonic() - self.start, 1e-9)
        self.stream.write(
            f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{self.total} "
            f"{rate:.1f} img/s {Path(name).name[:30]:<30}"
        )
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def add_option_flags(group: Any, schema_group: str, dest_prefix: str = "") -> None:
    """One flag per option of the schema's group (``--min-length`` for ``minLength``), its help
    text, unit and default from web/lib/options.schema.json. A flag left out stays None, so only
    the options given travel on; the defaults are merged once, by the validator."""
    for name, spec in schema.specs(schema_group).items():
        unit = f"{spec['unit']}, " if spec["unit"] else ""
        group.add_argument(
            schema.flag_name(name),
            dest=dest_prefix + name,
            type=schema.kind_of(spec),
            default=None,
            metavar="N",
            help=f"{spec['help']} ({unit}default {schema.as_js(spec['default'])})",
        )


def add_engine_arguments(parser: argparse.ArgumentParser) -> None:
    """--browser and --renderer (shared by detect and bench)."""
    parser.add_argument(
        "--browser",
        choices=ENGINES,
        default="chromium",
        help="browser engine: chromium (Playwright), firefox (WebDriver BiDi), webkit "
        "(WebKitGTK's WebDriver); firefox and webkit need an X display: Xvfb is started when "
        "$DISPLAY is unset (default chromium)",
    )
    offered = sorted({r for rs in RENDERERS.values() for r in rs})
    parser.add_argument(
        "--renderer",
        choices=offered,
        default=None,
        help="WebGL rasteriser, checked against the renderer string: swiftshader (Chromium's "
        "default) or llvmpipe (Mesa, through an X display; Chromium, Firefox, WebKit)",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m harness",
        description="Line Segment Maps: GPU line segment detection in a browser (WebGL2).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    detect = sub.add_parser(
        "detect",
        help="detect line segments in images and print JSON",
        description="Detect line segments; prints one JSON document on stdout.",
    )
    detect.add_argument("images", nargs="+", metavar="IMAGE", help="image files, folders or globs")
    detect.add_argument(
        "--overlay", metavar="DIR", type=Path, help="write PNGs with segments drawn"
    )
    detect.add_argument(
        "--jsonl", action="store_true", help="stream one JSON result per line instead"
    )
    detect.add_argument(
        "--chromium", metavar="PATH", help="Chromium binary (or $LINEMAPS_CHROMIUM)"
    )
    add_engine_arguments(detect)
    detect.add_argument(
        "--timeout", type=float, default=60.0, help="seconds for the page to become ready"
    )
    detect.add_argument("--indent", type=int, default=None, help="indent the JSON document")
    detect.add_argument(
        "--backend",
        choices=("webgl", "reference"),
        default="webgl",
        help="webgl: the GPU pipeline in the --browser (default); reference: the NumPy twin",
    )
    detect.add_argument(
        "--output", metavar="FILE", type=Path, help="write the output to FILE instead of stdout"
    )
    dask = detect.add_argument_group(
        "on a Dask cluster (pip install 'line-segment-maps[dask]'; see harness/distributed.py)"
    )
    dask.add_argument("--scheduler", metavar="ADDRESS", help="the scheduler, tcp://HOST:8786")
    dask.add_argument(
        "--workers", type=int, metavar="N", help="a cluster of N local worker processes"
    )
    dask.add_argument(
        "--resume",
        action="store_true",
        help="with --output and --jsonl: skip the images whose records FILE already holds",
    )
    group = detect.add_argument_group("detector options (defaults in parentheses)")
    add_option_flags(group, "detector")
    prims = detect.add_argument_group("primitives (run only when asked for)")
    prims.add_argument("--quads", action="store_true", help="find quadrilaterals (JSON 'quads')")
    prims.add_argument(
        "--parallel", action="store_true", help="find parallel line pairs (JSON 'parallel')"
    )
    add_option_flags(prims, "primitives", dest_prefix="prim_")
    bench_parser = sub.add_parser(
        "bench",
        help="accuracy and speed figures next to OpenCV; writes docs/BENCHMARKS.md",
        description="Benchmark the detector against OpenCV (LSD, FLD, EDLines, OpenCV.js).",
    )
    from .bench import add_arguments as add_bench_arguments

    add_bench_arguments(bench_parser)
    prim_bench = sub.add_parser(
        "bench-primitives",
        help="quadrilateral figures on synthetic marker scenes; writes docs/PRIMITIVES.md",
        description="Benchmark the primitive stage (quadrilaterals) on synthetic scenes.",
    )
    from .bench_primitives import add_arguments as add_prim_bench_arguments

    add_prim_bench_arguments(prim_bench)
    return parser


def harness_options(args: argparse.Namespace) -> dict[str, Any]:
    """The :class:`Harness` keyword arguments the flags ask for (also the Dask workers')."""
    return {
        "browser": args.browser,
        "renderer": args.renderer,
        "chromium": args.chromium,
        "ready_timeout": args.timeout,
    }


def backend_header(harness: Any) -> dict[str, Any]:
    """What renders: the header fields of the CLI's output."""
    if isinstance(harness, Harness):
        info = harness.info
        return {
            "renderer": info.renderer_string,
            "browser": info.browser_json(),
            "webgl": info.version,
        }
    return dict(harness.header)


def error_record(path: str, error: object) -> dict[str, Any]:
    """The record of an input that has no result."""
    return {"image": path, "error": str(error)}


def result_record(path: str, detection: Detection, overlay: Path | None = None) -> dict[str, Any]:
    """The record of one detection (and where its overlay PNG went)."""
    result = detection.to_json(path)
    if overlay is not None:
        result["overlay"] = str(overlay)
    return result


def overlay_paths(paths: list[str], overlay: Path | None) -> list[Path | None]:
    """Each input's overlay PNG in ``overlay``: its stem, numbered when a stem repeats."""
    if overlay is None:
        return [None] * len(paths)
    used_names: set[str] = set()
    out: list[Path | None] = []
    for path in paths:
        name = Path(path).stem
        candidate, n = name, 1
        while candidate in used_names:
            n += 1
            candidate = f"{name}-{n}"
        used_names.add(candidate)
        out.append(overlay / f"{candidate}.png")
    return out


def save_overlay(image: Any, detection: Detection, out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    draw_overlay(image, detection.lines, quads=detection.quads, parallel=detection.parallel).save(
        out
    )


def _results(
    paths: list[str],
    harness: Any,
    options: dict[str, Any],
    overlay: Path | None,
    kinds: list[str] | None = None,
    primitive_options: dict[str, Any] | None = None,
) -> Iterator[tuple[dict[str, Any], bool]]:
    """(JSON result, ok) per input path; a bad input yields an error record and goes on."""
    for path, out in zip(paths, overlay_paths(paths, overlay), strict=True):
        try:
            image = load_image(path)
        except ImageError as error:
            print(f"error: {error}", file=sys.stderr)
            yield error_record(path, error), False
            continue
        try:
            detection = (
                harness.detect(image, options, kinds, primitive_options)
                if kinds
                else harness.detect(image, options)
            )
        except HarnessError as error:
            print(f"error: {path}: {error}", file=sys.stderr)
            yield error_record(path, error), False
            continue
        if out is not None:
            save_overlay(image, detection, out)
        yield result_record(path, detection, out), True


def run_detect(args: argparse.Namespace) -> int:
    paths = expand_inputs(args.images)
    if not paths:
        print("error: no images given (folders and globs matched nothing)", file=sys.stderr)
        return EXIT_INPUT
    given = {
        name: getattr(args, name)
        for name in schema.DEFAULT_OPTIONS
        if getattr(args, name) is not None
    }
    kinds = [k for k in primitives.PRIMITIVE_KINDS if getattr(args, k)]
    given_prims = {
        name: getattr(args, f"prim_{name}")
        for name in schema.PRIMITIVE_DEFAULTS
        if getattr(args, f"prim_{name}") is not None
    }
    try:
        options = schema.validate_options(given)
        primitive_options = schema.validate_primitive_options(given_prims)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_USAGE
    if args.scheduler or args.workers is not None or args.resume:
        try:
            from . import distributed
        except ImportError as error:
            print(f"error: {error}", file=sys.stderr)
            return EXIT_USAGE
        return distributed.run_cli(args, paths, options, kinds, primitive_options)
    harness: Any
    if args.backend == "reference":
        harness = ReferenceBackend()
    else:
        try:
            harness = Harness(**harness_options(args))
        except EngineMissingError as error:
            print(f"error: {error}", file=sys.stderr)
            return EXIT_USAGE
        except HarnessError as error:  # a renderer the engine does not offer
            print(f"error: {error}", file=sys.stderr)
            return EXIT_USAGE
    failed = 0
    progress = Progress(len(paths))
    try:
        sink = open(args.output, "w", encoding="utf-8") if args.output else nullcontext(sys.stdout)  # noqa: SIM115
        with sink as out, harness:
            header = backend_header(harness)
            header["options"] = options
            if kinds:
                header["primitives"] = kinds
                header["primitiveOptions"] = primitive_options
            results: list[dict[str, Any]] = []
            if args.jsonl:
                _emit({"header": header}, None, out)
            for done, (result, ok) in enumerate(
                # Only the options given travel on: the page (or the twin) merges them over the
                # schema's defaults, once; the header reports the merged set.
                _results(paths, harness, given, args.overlay, kinds, given_prims),
                start=1,
            ):
                failed += not ok
                progress.update(done, result["image"])
                if args.jsonl:
                    _emit(result, None, out)
                else:
                    results.append(result)
            progress.close()
            if not args.jsonl:
                _emit({**header, "results": results}, args.indent, out)
    except HarnessError as error:
        progress.close()
        print(f"error: {error}", file=sys.stderr)
        return EXIT_BROWSER
    if failed:
        print(f"{failed} of {len(paths)} inputs failed", file=sys.stderr)
        return EXIT_INPUT
    return EXIT_OK


def _emit(document: dict[str, Any], indent: int | None, out: TextIO | None = None) -> None:
    out = out or sys.stdout
    out.write(json.dumps(document, indent=indent) + "\n")
    out.flush()


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "detect":
            return run_detect(args)
        if args.command == "bench":
            from . import bench

            return bench.main(args)
        if args.command == "bench-primitives":
            from . import bench_primitives

            return bench_primitives.main(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return EXIT_USAGE
