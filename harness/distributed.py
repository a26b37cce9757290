"""Batches on a Dask cluster: one browser per worker, the single-machine CLI's records.

Why Dask (``distributed``): it is pure Python and pip-installable, runs unchanged from a laptop's
``LocalCluster`` to Slurm, Kubernetes or a cloud (the cluster engines people who process datasets
already have), and its scheduler already does what a batch needs from a cluster — it moves a
task off a worker that died, retries, and lets workers join and leave. Ray would do too, but
brings a large native runtime and its own object store for what is, here, a queue of file names.
It is an optional extra (``pip install 'line-segment-maps[dask]'``): the library and the
single-machine CLI never import this module.

The parts:

- :class:`BrowserPlugin` is a Dask worker plugin: it gives each worker ONE harness (the same
  engine and options as the single-machine CLI's), started on the worker's first image, reused
  for every image after it and closed with the worker. When the browser side fails on an image
  the plugin closes that browser and tries the image once more in a fresh one; an image that
  fails twice gets an error record, and the next image gets a fresh browser.
- :func:`detect_many` sends images to the cluster and returns :class:`~harness.result.Detection`
  results (or :class:`Failure`) in input order, or ``(index, result)`` pairs as they finish.
  At most a window of images is in flight (a few per worker thread), so a million images never
  become a million futures at once and results are in memory only until they are handed out.
- :func:`run_cli` is ``python -m harness detect --scheduler ADDRESS | --workers N``: the same
  header and records as the single-machine CLI (built by the same functions in
  :mod:`harness.cli`), written in input order to stdout or ``--output FILE``, with ``--resume``
  skipping the inputs whose records that file already holds.

Nothing is lost: a worker that dies mid-image has its images run again elsewhere by the
scheduler (Dask gives up on an image that has taken ``allowed-failures`` + 1 workers down with
it, and that image gets an error record); a lost scheduler stops the run with exit code 3 after
every finished record has been written, and ``--resume`` continues it.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
import uuid
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

try:
    import dask
    import distributed
    from distributed import WorkerPlugin
except ImportError as error:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "harness.distributed needs Dask's distributed scheduler: "
        "pip install 'line-segment-maps[dask]'"
    ) from error

from .images import ImageError, load_image
from .result import Detection

PLUGIN_NAME = "linemaps-browser"

# Exit codes as the single-machine CLI's (harness.cli).
EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_BROWSER = 0, 1, 2, 3


@dataclass
class Failure:
    """One input that has no result: its name and why, as the CLI's error record says it."""

    image: str
    error: str

    def to_json(self) -> dict[str, Any]:
        from .cli import error_record

        return error_record(self.image, self.error)


def is_url(name: str) -> bool:
    return name.startswith(("http://", "https://"))


def read_image(name: str, location: str | None = None, max_side: int | None = None) -> Any:
    """The image ``name`` as an RGBA array, read from ``location`` (an absolute path) if given.

    Errors are :class:`ImageError` naming ``name`` — as given by the user, so that a record's
    message is the single-machine CLI's, whatever directory the worker runs in.
    """
    if is_url(name):
        try:
            with urllib.request.urlopen(name, timeout=60) as response:
                data = response.read()
        except (urllib.error.URLError, OSError, ValueError) as error:
            reason = getattr(error, "reason", error)
            raise ImageError(f"{name}: cannot fetch: {reason}") from None
        with tempfile.NamedTemporaryFile(suffix=Path(name).suffix or ".img") as tmp:
            tmp.write(data)
            tmp.flush()
            try:
                return load_image(tmp.name, max_side=max_side)
            except ImageError as error:
                raise ImageError(str(error).replace(tmp.name, name, 1)) from None
    path = location or name
    try:
        return load_image(path, max_side=max_side)
    except ImageError as error:
        raise ImageError(str(error).replace(str(path), name, 1)) from None


def _first_line(error: BaseException) -> str:
    text = str(error).strip().split("\n")[0]
    return text or type(error).__name__


class BrowserPlugin(WorkerPlugin):
    """One harness per Dask worker, started on first use, closed with the worker.

    ``backend`` is ``"webgl"`` (a :class:`~harness.Harness` built with ``harness_options``, the
    single-machine CLI's keyword arguments) or ``"reference"`` (the NumPy twin). ``factory``
    replaces the harness class (tests inject faults with it). Images run one at a time per
    worker, whatever its thread count: one browser page does one detection at a time.
    """

    name = PLUGIN_NAME
    idempotent = True  # registering it again under its name keeps the running browsers

    def __init__(
        self,
        backend: str = "webgl",
        harness_options: dict[str, Any] | None = None,
        factory: Callable[..., Any] | None = None,
    ) -> None:
        self.backend = backend
        self.harness_options = dict(harness_options or {})
        self.factory = factory
        self._harness: Any = None
        self._lock = threading.Lock()
        self.launches = 0

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_harness"] = None
        state.pop("_lock", None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._lock = threading.Lock()

    def setup(self, worker: Any) -> None:
        self._harness = None

    def teardown(self, worker: Any) -> None:
        with self._lock:
            self._close()

    def _open(self) -> Any:
        if self._harness is None:
            # This plugin restarts and retries itself (below): the harness's own restart off.
            options = {"restart_on_crash": False, **self.harness_options}
            if self.factory is not None:
                harness = self.factory(**options)
            elif self.backend == "reference":
                from .cli import ReferenceBackend

                harness = ReferenceBackend()
            else:
                from .browser import Harness

                harness = Harness(**options)
            with _browser_environ():
                harness.__enter__()
            self._harness = harness
            self.launches += 1
        return self._harness

    def _close(self) -> None:
        harness, self._harness = self._harness, None
        if harness is not None:
            with contextlib.suppress(Exception):
                harness.__exit__(None, None, None)

    def header(self) -> dict[str, Any]:
        """What renders on this worker (the single-machine CLI's header fields); starts it."""
        from .cli import backend_header

        with self._lock:
            return backend_header(self._open())

    def detect(
        self,
        name: str,
        location: str | None,
        options: dict[str, Any],
        kinds: list[str] | None,
        primitive_options: dict[str, Any] | None,
        overlay: str | None,
        marker_options: dict[str, Any] | None = None,
    ) -> Detection | Failure:
        from .cli import backend_header

        with self._lock:
            # As the single-machine CLI: an image larger than the renderer's textures is an
            # input error, read against the worker's own browser's limit.
            max_side = backend_header(self._open()).get("maxTextureSize")
            try:
                image = read_image(name, location, max_side)
            except ImageError as error:
                return Failure(name, str(error))
            failure: BaseException | None = None
            for _attempt in range(2):
                # A browser that cannot start raises here: the task fails and Dask runs it
                # again (on another worker, if one is free), instead of recording an error.
                harness = self._open()
                try:
                    # The single-machine CLI's calls (cli._one_record): markers with their
                    # options, other kinds with theirs.
                    if marker_options is not None:
                        detection = harness.detect(
                            image, options, kinds, primitive_options, marker_options
                        )
                    elif kinds:
                        detection = harness.detect(image, options, kinds, primitive_options)
                    else:
                        detection = harness.detect(image, options)
                except Exception as error:
                    # A crash, a lost context, a time-out or an error in the page: this
                    # browser may be unusable, so it is closed and the image retried once in a
                    # fresh one (the next image, too, gets a fresh browser).
                    failure = error
                    self._close()
                    continue
                break
            else:
                assert failure is not None
                from .browser import HarnessError

                if isinstance(failure, HarnessError):
                    return Failure(name, f"{name}: {failure}")
                return Failure(name, f"{name}: browser failed twice: {_first_line(failure)}")
        if overlay is not None:
            from .cli import save_overlay

            save_overlay(image, detection, Path(overlay))
        return detection


@contextlib.contextmanager
def _browser_environ() -> Iterator[None]:
    """The environment of the single-machine CLI's browser, while a worker starts its own.

    Dask's nanny starts worker processes with variables meant for NumPy work in them
    (``distributed.nanny.pre-spawn-environ``: ``MALLOC_TRIM_THRESHOLD_``, one OpenMP/BLAS
    thread); a browser started from the worker would inherit them — glibc trimming its heap at
    64 KiB, say — and not run as the single-machine one does. The values the nanny set are
    taken out for the launch (the worker's own allocator and BLAS read them long before).
    """
    nanny = dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {}
    saved = {k: os.environ[k] for k, v in nanny.items() if os.environ.get(k) == str(v)}
    for key in saved:
        del os.environ[key]
    try:
        yield
    finally:
        os.environ.update(saved)


def _plugin(plugin: str) -> BrowserPlugin:
    worker = distributed.get_worker()
    found = worker.plugins.get(plugin)
    if found is None:
        raise RuntimeError(f"worker {worker.address} has no {plugin} plugin")
    return found


def _detect_task(
    plugin: str,
    name: str,
    location: str | None,
    options: dict[str, Any],
    kinds: list[str] | None,
    primitive_options: dict[str, Any] | None,
    overlay: str | None,
    marker_options: dict[str, Any] | None = None,
) -> Detection | Failure:
    return _plugin(plugin).detect(
        name, location, options, kinds, primitive_options, overlay, marker_options
    )


def _header_task(plugin: str) -> dict[str, Any]:
    return _plugin(plugin).header()


class LostSchedulerError(RuntimeError):
    """The client lost its scheduler (or the scheduler lost the task's state) mid-run."""


def _locations(names: Sequence[str]) -> list[str | None]:
    # Workers may run in another directory: they read a path as the client resolved it.
    return [None if is_url(n) else str(Path(n).absolute()) for n in names]


def register(
    client: Any,
    backend: str = "webgl",
    harness_options: dict[str, Any] | None = None,
    factory: Callable[..., Any] | None = None,
) -> str:
    """Installs the browser plugin on every worker of ``client``'s cluster, and on later ones;
    returns its name.

    The name is the configuration's digest: a second batch with the same configuration finds
    the workers' browsers already running (registering is idempotent), one with another
    configuration gets browsers of its own beside them (two batches may share a cluster).
    """
    import hashlib

    import cloudpickle

    config = (backend, sorted((harness_options or {}).items()), factory)
    digest = hashlib.sha1(cloudpickle.dumps(config), usedforsecurity=False).hexdigest()[:12]
    name = f"{PLUGIN_NAME}-{digest}"
    client.register_plugin(BrowserPlugin(backend, harness_options, factory), name=name)
    return name


def worker_headers(
    client: Any, plugin: str, timeout: float = 300.0
) -> dict[str, dict[str, Any] | BaseException]:
    """Starts the browser of every current worker (in parallel); its header, or why it failed."""
    client.wait_for_workers(1, timeout=timeout)
    addresses = list(client.scheduler_info(n_workers=-1)["workers"])
    futures = {
        a: client.submit(_header_task, plugin, workers=[a], allow_other_workers=False, pure=False)
        for a in addresses
    }
    out: dict[str, dict[str, Any] | BaseException] = {}
    for address, future in futures.items():
        try:
            out[address] = future.result(timeout=timeout)
        except Exception as error:
            out[address] = error
    return out


def stream(
    names: Sequence[str],
    client: Any,
    plugin: str,
    options: dict[str, Any] | None = None,
    primitives: Sequence[str] | None = None,
    primitive_options: dict[str, Any] | None = None,
    *,
    ordered: bool = False,
    overlays: Sequence[str | None] | None = None,
    window: int | None = None,
    marker_options: dict[str, Any] | None = None,
) -> Iterator[tuple[int, Detection | Failure]]:
    """``(index, result)`` for each of ``names`` (in input order if ``ordered``).

    ``marker_options`` (validated, as :func:`harness.markers_decode.validate_marker_options`
    gives them) decodes markers too: ``"markers"`` must then be among ``primitives``.

    ``plugin`` is the name :func:`register` returned. At most ``window`` images are in flight
    (default: four per worker thread, so none waits for its next image); in ordered mode
    finished results wait at most ``8 × window`` images ahead of the oldest unfinished one.
    """
    from distributed import as_completed
    from distributed.client import FutureCancelledError

    kinds = list(primitives) if primitives else None
    options = dict(options or {})
    locations = _locations(names)
    overlays = list(overlays) if overlays is not None else [None] * len(names)
    run = uuid.uuid4().hex[:8]
    pending = as_completed()
    in_flight: dict[str, tuple[int, Any]] = {}  # key: (index, future)
    done: dict[int, Detection | Failure] = {}
    next_submit = next_out = 0
    checked, size = 0.0, window or 8

    again: set[int] = set()  # images sent a second time after a KilledWorker

    def submit(i: int, key: str) -> None:
        future = client.submit(
            _detect_task,
            plugin,
            names[i],
            locations[i],
            options,
            kinds,
            primitive_options,
            overlays[i],
            marker_options,
            key=key,
            retries=2,
        )
        in_flight[future.key] = (i, future)
        pending.add(future)

    def refill() -> None:
        nonlocal next_submit, checked, size
        if window is None and time.monotonic() - checked > 2.0:
            # The cluster may grow or shrink while a batch runs.
            size = max(4, 4 * sum(client.nthreads().values()))
            checked = time.monotonic()
        while next_submit < len(names) and len(in_flight) < size:
            if ordered and next_submit - next_out >= 8 * size:
                break
            submit(next_submit, f"linemaps-{run}-{next_submit}")
            next_submit += 1

    refill()
    try:
        for future in pending:
            i, _ = in_flight.pop(future.key)
            try:
                result: Detection | Failure = future.result()
            except (FutureCancelledError, distributed.CancelledError, OSError) as error:
                raise LostSchedulerError(
                    f"lost while {names[i]} was running: {_first_line(error)}"
                ) from error
            except distributed.scheduler.KilledWorker as error:
                # Dask counts a dead worker against every task it held, the queued ones too:
                # an image that kills workers takes its neighbours' tries with it. So an image
                # gets a second round before it is given up on.
                if i not in again:
                    again.add(i)
                    submit(i, f"linemaps-{run}-{i}-again")
                    future.release()
                    continue
                result = Failure(
                    names[i],
                    f"{names[i]}: every worker that ran it died "
                    f"({2 * (error.allowed_failures + 1)} tries)",
                )
            except Exception as error:
                # The task itself failed, three times: a worker whose browser cannot start.
                why = f"{names[i]}: no worker could run it: {_first_line(error)}"
                result = Failure(names[i], why)
            future.release()
            if ordered:
                done[i] = result
                while next_out in done:
                    yield next_out, done.pop(next_out)
                    next_out += 1
            else:
                next_out += 1
                yield i, result
            refill()
    finally:
        if in_flight:
            with contextlib.suppress(Exception):
                client.cancel([f for _, f in in_flight.values()])


def detect_many(
    paths_or_urls: Iterable[str],
    client: Any = None,
    options: dict[str, Any] | None = None,
    primitives: Sequence[str] | None = None,
    primitive_options: dict[str, Any] | None = None,
    *,
    as_completed: bool = False,
    backend: str = "webgl",
    harness_options: dict[str, Any] | None = None,
    marker_options: dict[str, Any] | None = None,
) -> list[Detection | Failure] | Iterator[tuple[int, Detection | Failure]]:
    """Detects line segments in many images on a Dask cluster.

    ``paths_or_urls``: file paths every worker can read (a shared file system: relative paths
    are resolved here, on the client) or http(s) URLs. ``client``: a ``distributed.Client``
    (default: the current one, ``distributed.get_client()``). ``options`` and ``primitives``
    (``["quads", "parallel"]``) and ``primitive_options`` are the detector's, as for
    :meth:`harness.Harness.detect`; ``harness_options`` are :class:`~harness.Harness`'s keyword
    arguments for the workers' browsers. ``marker_options`` (``{"dictionary": "4X4_50",
    "size": 0.05, "camera": {...}}``) decodes markers, as ``primitives=["markers"]`` with
    :meth:`harness.Harness.detect`'s ``marker_options``: each result's ``markers``.

    Returns one result per input, in input order: a :class:`~harness.result.Detection`, or a
    :class:`Failure` naming why that input has none. With ``as_completed=True``, an iterator of
    ``(index, result)`` as they finish instead.
    """
    from .primitives import validate_primitive_options
    from .reference import validate_options

    names = [str(p) for p in paths_or_urls]
    options = validate_options(options or {})
    kinds = list(primitives) if primitives else None
    if marker_options is not None:
        from .markers_decode import validate_marker_options

        marker_options = validate_marker_options(marker_options)
        kinds = [*(k for k in kinds or [] if k != "markers"), "markers"]
    if kinds:
        primitive_options = validate_primitive_options(primitive_options or {})
    client = client if client is not None else distributed.get_client()
    plugin = register(client, backend, harness_options)
    results = stream(
        names, client, plugin, options, kinds, primitive_options, marker_options=marker_options
    )
    if as_completed:
        return results
    out: list[Detection | Failure | None] = [None] * len(names)
    for i, result in results:
        out[i] = result
    return out  # type: ignore[return-value]


# --- the command line ---------------------------------------------------------------------


class ClusterProgress:
    """A progress line on stderr: done and failed of total, images/s, ETA.

    On a terminal it redraws one line; otherwise (a batch job's log) it prints a line every
    ``every`` seconds. ``skipped`` inputs (resumed) count as done but not towards the rate.
    """

    def __init__(
        self, total: int, skipped: int = 0, stream: TextIO = sys.stderr, every: float = 30.0
    ) -> None:
        self.total, self.skipped, self.stream, self.every = total, skipped, stream, every
        self.tty = stream.isatty()
        self.start = self.last = time.monotonic()
        self.done = skipped
        self.failed = 0

    def line(self) -> str:
        elapsed = max(time.monotonic() - self.start, 1e-9)
        ran = self.done - self.skipped
        rate = ran / elapsed
        left = self.total - self.done
        eta = "--:--" if rate <= 0 else _clock(left / rate)
        width = 24
        filled = int(width * self.done / max(self.total, 1))
        return (
            f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} done, "
            f"{self.failed} failed, {rate:.2f} img/s, ETA {eta}"
        )

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += not ok
        now = time.monotonic()
        if self.tty:
            self.stream.write("\r" + self.line())
            self.stream.flush()
        elif now - self.last >= self.every:
            self.last = now
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def close(self) -> None:
        self.stream.write(("\r" if self.tty else "") + self.line() + "\n")
        self.stream.flush()


def _clock(seconds: float) -> str:
    seconds = int(seconds + 0.5)
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


@dataclass
class Resumed:
    """What an earlier run left in ``--output``: its header, how often each image has a record."""

    header: dict[str, Any] | None
    counts: Counter[str]
    records: int


def read_output(path: Path, repair: bool = True) -> Resumed:
    """Reads a JSON-lines output file of an earlier run; drops a half-written last line.

    An interrupted writer leaves at most one incomplete line, the last (records are written
    whole, in order): with ``repair`` the file is cut back to its last complete line, so that
    the records appended next start on a line of their own.
    """
    if not path.exists():
        return Resumed(None, Counter(), 0)
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end < len(data) and repair:
        with open(path, "r+b") as f:
            f.truncate(end)
    header: dict[str, Any] | None = None
    counts: Counter[str] = Counter()
    records = 0
    for number, raw in enumerate(data[:end].splitlines(), start=1):
        if not raw.strip():
            continue
        try:
            record = json.loads(raw)
        except ValueError:
            raise ValueError(f"{path}:{number}: not a JSON record; cannot resume") from None
        if "header" in record:
            header = header or record["header"]
            continue
        if "image" not in record:
            raise ValueError(f"{path}:{number}: a record without 'image'; cannot resume")
        counts[record["image"]] += 1
        records += 1
    return Resumed(header, counts, records)


def _same_job(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    keys = ("options", "primitives", "primitiveOptions", "markerOptions")
    return [k for k in keys if old.get(k) != new.get(k)]


def run_cli(
    args: Any,
    paths: list[str],
    options: dict[str, Any],
    kinds: list[str],
    primitive_options: dict[str, Any],
    marker_options: dict[str, Any] | None = None,
) -> int:
    """``detect --scheduler ADDRESS | --workers N``: the single-machine CLI's output, on Dask."""
    from .cli import error_record, harness_options, overlay_paths, result_record

    if args.resume and args.output is None:
        print("error: --resume needs --output FILE (the records to resume from)", file=sys.stderr)
        return EXIT_USAGE
    if args.resume and not args.jsonl:
        print(
            "error: --resume needs --jsonl (a JSON document cannot be appended to)", file=sys.stderr
        )
        return EXIT_USAGE
    if args.workers is not None and args.workers < 1:
        print("error: --workers needs at least 1", file=sys.stderr)
        return EXIT_USAGE

    todo = list(range(len(paths)))
    resumed = Resumed(None, Counter(), 0)
    if args.resume:
        try:
            resumed = read_output(args.output)
        except (OSError, ValueError) as error:
            print(f"error: {error}", file=sys.stderr)
            return EXIT_USAGE
        left = Counter(resumed.counts)
        todo = []
        for i, name in enumerate(paths):
            if left[name] > 0:
                left[name] -= 1  # the same image given twice has two records
            else:
                todo.append(i)
        extra = sum(left.values())
        if extra:
            print(
                f"warning: {args.output} holds {extra} records of images not in this run",
                file=sys.stderr,
            )

    job: dict[str, Any] = {"options": options}
    if kinds:
        job["primitives"] = kinds
        job["primitiveOptions"] = primitive_options
    if marker_options is not None:
        job["markerOptions"] = marker_options
    if resumed.header is not None and (differs := _same_job(resumed.header, job)):
        # Checked before any cluster starts: mixing two jobs' records in one file is never meant.
        print(
            f"error: {args.output} was written with other {', '.join(differs)}; "
            "resume with the same options, or write to a new --output",
            file=sys.stderr,
        )
        return EXIT_USAGE

    overlays_all = overlay_paths(paths, args.overlay)
    header: dict[str, Any] = {}
    progress: ClusterProgress | None = None
    failed = 0
    cluster = None
    out: TextIO | None = None
    try:
        try:
            cluster, client = _connect(args)
        except ValueError as error:  # an address Dask cannot parse
            print(f"error: --scheduler {args.scheduler}: {_first_line(error)}", file=sys.stderr)
            return EXIT_USAGE
        plugin = register(client, args.backend, harness_options(args))
        headers = worker_headers(client, plugin)
        good = {a: h for a, h in headers.items() if isinstance(h, dict)}
        for address, why in headers.items():
            if not isinstance(why, dict):
                print(
                    f"warning: worker {address} has no browser: {_first_line(why)}",
                    file=sys.stderr,
                )
        if not good:
            from .browser import EngineMissingError

            why = next(iter(headers.values()), RuntimeError("no workers"))
            print(f"error: no worker could start a browser: {_first_line(why)}", file=sys.stderr)
            return EXIT_USAGE if isinstance(why, EngineMissingError) else EXIT_BROWSER
        first = next(iter(good.values()))
        for address, h in good.items():
            if h != first:
                print(f"warning: worker {address} renders with {h}, not {first}", file=sys.stderr)
        header = {**first, **job}
        if args.output is not None:
            args.output.parent.mkdir(parents=True, exist_ok=True)
            out = open(args.output, "a" if args.resume else "w", encoding="utf-8")  # noqa: SIM115
        sink = out or sys.stdout
        if args.jsonl and resumed.header is None:
            _write(sink, {"header": header}, None)
        progress = ClusterProgress(len(paths), skipped=len(paths) - len(todo))
        names = [paths[i] for i in todo]
        # Records name the overlay as given; workers write it where the client means it.
        overlays = [None if (o := overlays_all[i]) is None else str(o.absolute()) for i in todo]
        results: list[dict[str, Any]] = []
        for k, result in stream(
            names,
            client,
            plugin,
            options,
            kinds,
            primitive_options,
            ordered=True,
            overlays=overlays,
            marker_options=marker_options,
        ):
            i = todo[k]
            if isinstance(result, Failure):
                record = error_record(paths[i], result.error)
                print(f"error: {result.error}", file=sys.stderr)  # it names the input
                failed += 1
            else:
                record = result_record(paths[i], result, overlays_all[i])
            progress.update(isinstance(result, Detection))
            if args.jsonl:
                _write(sink, record, None)
            else:
                results.append(record)
        progress.close()
        if not args.jsonl:
            _write(sink, {**header, "results": results}, args.indent)
    except (LostSchedulerError, OSError) as error:
        if progress is not None:
            progress.close()
        what = error if isinstance(error, LostSchedulerError) else _first_line(error)
        hint = "; rerun with --resume to continue" if args.output and progress else ""
        print(f"error: the Dask scheduler: {what}{hint}", file=sys.stderr)
        return EXIT_BROWSER
    finally:
        if out is not None:
            out.close()
        _disconnect(cluster)
    if failed:
        print(f"{failed} of {len(paths)} inputs failed", file=sys.stderr)
        return EXIT_INPUT
    return EXIT_OK


_clients: list[Any] = []


def _connect(args: Any) -> tuple[Any, Any]:
    if args.scheduler:
        client = distributed.Client(args.scheduler, timeout=30)
        _clients.append(client)
        return None, client
    # A cluster on this machine: N worker processes (1 for --resume alone: the single-machine
    # CLI's one browser), one thread each, restarted by their nannies when they die. A worker
    # holds one image at a time (worker-saturation 1: none queued behind it), so one that dies
    # takes no other image's try with it.
    dask.config.set({"distributed.scheduler.worker-saturation": 1.0})
    cluster = distributed.LocalCluster(
        n_workers=args.workers or 1,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    client = distributed.Client(cluster)
    _clients.append(client)
    return cluster, client


def _disconnect(cluster: Any) -> None:
    while _clients:
        with contextlib.suppress(Exception):
            _clients.pop().close()
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close()


def _write(sink: TextIO, document: dict[str, Any], indent: int | None) -> None:
    # One write per record, flushed: an interrupted run leaves at most its last line half done.
    sink.write(json.dumps(document, indent=indent) + "\n")
    sink.flush()


__all__ = [
    "BrowserPlugin",
    "ClusterProgress",
    "Failure",
    "detect_many",
    "read_output",
    "register",
    "run_cli",
    "stream",
    "worker_headers",
]
