"""``python -m harness``: the command line.

``python -m harness detect [options] IMAGE...`` prints ONE JSON document on stdout (or one result
per line with ``--jsonl``); messages and the progress bar go to stderr. Every input gets exactly
one record, in input order: its result, or an error naming it. Exit codes: 0 all inputs
processed, 1 some inputs failed (each named on stderr and in its record), 2 bad usage or no
browser engine (or its driver, or Xvfb) installed (nothing on stdout), 3 the browser could not
be started or restarted (the inputs it left get error records), 4 the output could not be
written (stdout closed, a broken pipe, a full disk), 130 interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import importlib
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar, TextIO

from . import markers_decode, primitives, reference
from . import options as schema
from .browser import BrowserStartError, EngineMissingError, Harness, HarnessError
from .engines import ENGINES, RENDERERS
from .images import ImageError, expand_inputs, load_image, luminance
from .markers_cli import add_marker_arguments, marker_request
from .overlay import draw_overlay
from .result import Detection


def positive_seconds(text: str) -> float:
    """A time limit: a finite number of seconds above 0 (``nan``, ``inf``, ``-1`` refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text}")
    return value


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
        marker_options: dict[str, Any] | None = None,
    ) -> Detection:
        start = time.perf_counter()
        stages = reference.run(image, options)
        segments = stages.segments
        found: dict[str, Any] = {}
        h, w = image.shape[:2]
        plain = [k for k in (kinds or []) if k != "markers"]
        if plain:
            found = primitives.detect_primitives(
                segments, w, h, plain, primitive_options, luma=luminance(image)
            )
        if kinds and "markers" in kinds:  # the marker search's own quads, then the decode
            quads = primitives.find_quads(
                segments,
                w,
                h,
                markers_decode.quad_options(marker_options, primitive_options),
                luma=luminance(image),
                marker_search=True,
            )
            found["markers"] = markers_decode.find_markers(
                luminance(image), quads.corners, marker_options
            )
        return Detection(
            width=int(image.shape[1]),
            height=int(image.shape[0]),
            segments=segments,
            fields=list(reference.FIELDS),
            ms=(time.perf_counter() - start) * 1000.0,
            kernel=stages.kernel,
            threshold=stages.threshold,
            quads=found.get("quads"),
            parallel=found.get("parallel"),
            markers=found.get("markers"),
        )

    def __enter__(self) -> ReferenceBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


#: Exit codes (README, "The batch promise"). 2 and 4 before any input write nothing on stdout.
EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_BROWSER, EXIT_OUTPUT = 0, 1, 2, 3, 4
EXIT_INTERRUPTED = 130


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


# (command, module, help, description) of the benchmark subcommands.
BENCH_COMMANDS = [
    (
        "bench",
        ".bench",
        "accuracy and speed figures next to OpenCV; writes docs/BENCHMARKS.md",
        "Benchmark the detector against OpenCV (LSD, FLD, EDLines, OpenCV.js).",
    ),
    (
        "bench-primitives",
        ".bench_primitives",
        "quadrilateral figures on synthetic marker scenes; writes docs/PRIMITIVES.md",
        "Benchmark the primitive stage (quadrilaterals) on synthetic scenes.",
    ),
    (
        "soak",
        ".soak",
        "many frames through detectAsync, the browser's memory every 1000 (a benchmark)",
        "Soak: frames through detectAsync; the browser's memory as it goes.",
    ),
    (
        "bench-markers",
        ".bench_markers",
        "marker figures beside OpenCV and js-aruco2; writes docs/MARKERS.md",
        "Benchmark marker decoding against OpenCV ArucoDetector and js-aruco2.",
    ),
    (
        "bench-paired",
        ".bench_paired",
        "the speed of a change: web/ at --base against this checkout's, alternating, per engine",
        "Time web/ at a base commit against this checkout's web/ in one run, rounds alternating.",
    ),
]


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
        "--timeout",
        type=positive_seconds,
        default=60.0,
        help="seconds for the browser and its page to become ready (60)",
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
    add_marker_arguments(detect)
    # The benchmark commands: each module adds its own flags (imported only here, so that
    # `detect` does not load them).
    for command, module, help_text, description in BENCH_COMMANDS:
        bench = sub.add_parser(command, help=help_text, description=description)
        importlib.import_module(module, __package__).add_arguments(bench)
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
            "maxTextureSize": info.max_texture_size,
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
    """Writes one overlay PNG; an OSError names the file (no half-written PNG is left)."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise NotADirectoryError(errno.ENOTDIR, f"{out.parent} is not a folder") from None
    picture = draw_overlay(
        image,
        detection.lines,
        quads=detection.quads,
        parallel=detection.parallel,
        markers=detection.markers,
    )
    try:
        picture.save(out)
    except OSError as error:
        with contextlib.suppress(OSError):
            out.unlink()  # a full disk leaves a truncated file
        raise OSError(error.errno, f"{out}: {error.strerror or error}") from None


class OutputError(Exception):
    """stdout could not be written (closed, a broken pipe, a full disk)."""


class Output:
    """Where the records go: the JSON document at the end, or JSONL as they come.

    Whatever happens to the browser, each input gets exactly one record, in input order; the
    JSON document is written once, whole, and a JSONL stream is valid up to its last line.
    """

    def __init__(self, jsonl: bool, indent: int | None, stream: TextIO, name: str) -> None:
        self.jsonl, self.indent = jsonl, indent
        self.stream, self.name = stream, name
        self.header: dict[str, Any] = {}
        self.records: list[dict[str, Any]] = []
        self.failed = 0

    def start(self, header: dict[str, Any]) -> None:
        self.header = header
        if self.jsonl:
            self.write(json.dumps({"header": header}) + "\n")

    def add(self, record: dict[str, Any]) -> None:
        self.failed += "error" in record
        self.records.append(record)
        if self.jsonl:
            self.write(json.dumps(record) + "\n")

    def write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError) as error:  # ValueError: the stream is already closed
            if self.stream is sys.stdout:
                # Nothing more can reach stdout; point it at /dev/null so that the interpreter's
                # own flush at exit does not print a second traceback.
                with contextlib.suppress(OSError, ValueError):
                    devnull = os.open(os.devnull, os.O_WRONLY)
                    os.dup2(devnull, sys.stdout.fileno())
            reason = getattr(error, "strerror", None) or str(error)
            raise OutputError(f"cannot write to {self.name}: {reason}") from None

    def finish(self) -> None:
        if not self.jsonl:
            document = {**self.header, "results": self.records}
            self.write(json.dumps(document, indent=self.indent) + "\n")


def _error_record(path: str, message: str) -> dict[str, Any]:
    print(f"error: {message}", file=sys.stderr)
    return error_record(path, message)


def _one_record(
    path: str,
    harness: Any,
    options: dict[str, Any],
    overlay: Path | None,
    kinds: list[str] | None,
    primitive_options: dict[str, Any] | None,
    max_side: int | None,
    marker_options: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The record of one input: its result, or an error naming it (never an exception, except
    BrowserStartError: no browser for this input or any after it)."""
    try:
        image = load_image(path, max_side=max_side)
    except ImageError as error:
        return _error_record(path, str(error))
    restarts = len(getattr(harness, "restarts", ()))
    try:
        if marker_options is not None:
            detection = harness.detect(image, options, kinds, primitive_options, marker_options)
        elif kinds:
            detection = harness.detect(image, options, kinds, primitive_options)
        else:
            detection = harness.detect(image, options)
    except BrowserStartError:
        raise
    except HarnessError as error:
        _say_restarts(harness, restarts, path)
        return _error_record(path, f"{path}: {error}")
    _say_restarts(harness, restarts, path)
    result = result_record(path, detection)
    if overlay is not None:
        try:
            save_overlay(image, detection, overlay)
            result["overlay"] = str(overlay)
        except OSError as error:
            result["error"] = f"{path}: overlay not written: {error}"
            print(f"error: {result['error']}", file=sys.stderr)
    return result


def _say_restarts(harness: Any, before: int, path: str) -> None:
    for line in getattr(harness, "restarts", [])[before:]:
        print(f"warning: {path}: browser restarted after {line}", file=sys.stderr)


def run_detect(args: argparse.Namespace) -> int:
    if sys.stdout is None:  # started with stdout closed (`>&-`)
        print("error: stdout is closed; nothing would be written", file=sys.stderr)
        return EXIT_OUTPUT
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
        marker_options = marker_request(args)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_USAGE
    if marker_options is not None:
        kinds.append("markers")
    if args.overlay is not None and args.overlay.exists() and not args.overlay.is_dir():
        print(f"error: --overlay {args.overlay}: not a folder", file=sys.stderr)
        return EXIT_USAGE
    if args.scheduler or args.workers is not None or args.resume:
        try:
            from . import distributed
        except ImportError as error:
            print(f"error: {error}", file=sys.stderr)
            return EXIT_USAGE
        return distributed.run_cli(args, paths, options, kinds, primitive_options, marker_options)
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
    if args.output is not None:
        try:
            stream: TextIO = open(args.output, "w", encoding="utf-8")  # noqa: SIM115
        except OSError as error:
            print(f"error: --output {args.output}: {error.strerror or error}", file=sys.stderr)
            return EXIT_USAGE
        out = Output(args.jsonl, args.indent, stream, str(args.output))
    else:
        out = Output(args.jsonl, args.indent, sys.stdout, "stdout")
    overlays = overlay_paths(paths, args.overlay)
    progress = Progress(len(paths))
    done = 0
    code = EXIT_OK
    try:
        try:
            with harness:
                header = backend_header(harness)
                max_side: int | None = header.get("maxTextureSize")
                header["options"] = options
                if kinds:
                    header["primitives"] = kinds
                    header["primitiveOptions"] = primitive_options
                if marker_options is not None:
                    header["markerOptions"] = marker_options
                out.start(header)
                for path, overlay in zip(paths, overlays, strict=True):
                    out.add(
                        _one_record(
                            path,
                            harness,
                            given,
                            overlay,
                            kinds,
                            given_prims,
                            max_side,
                            marker_options,
                        )
                    )
                    done += 1
                    progress.update(done, path)
        except BrowserStartError as error:
            # No browser for the rest: each remaining input still gets its record.
            print(f"error: {error}", file=sys.stderr)
            if not out.header:
                out.start({"renderer": None, "browser": None, "webgl": None, "options": options})
            for path in paths[done:]:
                out.add({"image": path, "error": f"{path}: not processed: {error}"})
            code = EXIT_BROWSER
        except KeyboardInterrupt:
            print("interrupted", file=sys.stderr)
            if not out.jsonl and out.header:
                for path in paths[done:]:
                    out.add({"image": path, "error": f"{path}: not processed: interrupted"})
            else:
                raise
            code = EXIT_INTERRUPTED
        progress.close()
        out.finish()
    except OutputError as error:
        progress.close()
        print(f"error: {error}; stopped after {done} of {len(paths)} inputs", file=sys.stderr)
        return EXIT_OUTPUT
    finally:
        if out.stream is not sys.stdout:
            with contextlib.suppress(OSError):
                out.stream.close()
    if code != EXIT_OK:
        return code
    if out.failed:
        print(f"{out.failed} of {len(paths)} inputs failed", file=sys.stderr)
        return EXIT_INPUT
    return EXIT_OK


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
        if args.command == "bench-markers":
            from . import bench_markers

            return bench_markers.main(args)
        if args.command == "bench-paired":
            from . import bench_paired

            return bench_paired.main(args)
        if args.command == "soak":
            from . import soak

            return soak.main(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_USAGE
