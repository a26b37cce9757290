"""``python -m harness.bench_dask``: batch throughput on local Dask clusters, and what bounds it.

Measures, on the same images and in one run (alternating, since the machine may be shared):

- the single-machine CLI's loop (one browser, images in turn) in images/s;
- ``--workers N`` clusters (N worker processes, one browser each) in images/s, with each run's
  records checked against the single-machine ones (timing fields ``ms``/``timings`` left out);
- the scheduler's cost per task (a no-op task through the same windowed submission), the
  client's cost per record (building and writing its JSON line), and the size of a result as it
  travels (a pickled :class:`~harness.result.Detection`) and as it is written (its JSON line).

Throughput excludes starting the cluster and its browsers (reported apart): a batch of a
million images pays them once. The figures go to stdout and, unless ``--no-write``, into their
own section of ``docs/BENCHMARKS.md`` (``python -m harness bench`` keeps that section).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import pickle
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import distributed

from . import cli
from . import distributed as hd
from .bench import DEFAULT_OUT, YORKURBAN, _git_state
from .browser import Harness
from .images import load_image
from .reference import validate_options

SECTION = "bench-dask"
TIMING_FIELDS = ("ms", "timings")


def log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def comparable(record: dict[str, Any]) -> str:
    return json.dumps({k: v for k, v in record.items() if k not in TIMING_FIELDS})


@contextlib.contextmanager
def image_folder(count: int, source: Path) -> Iterator[list[str]]:
    """``count`` 640×480 frames: YorkUrban's, then their mirror images if more are asked for."""
    from PIL import Image, ImageOps

    files = sorted(source.glob("images/*.jpg")) or sorted(source.glob("*.jpg"))
    if not files:
        raise SystemExit(f"error: no YorkUrban images in {source} (give --yorkurban PATH)")
    tmp = Path(tempfile.mkdtemp(prefix="linemaps-bench-dask-"))
    try:
        paths = []
        for k in range(count):
            src = files[k % len(files)]
            out = tmp / f"{k:04d}-{src.stem}.jpg"
            if k < len(files):
                shutil.copyfile(src, out)
            else:
                with Image.open(src) as im:
                    ImageOps.mirror(im.convert("RGB")).save(out, quality=95)
            paths.append(str(out))
        yield paths
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def run_single(paths: list[str], options: dict[str, Any]) -> tuple[float, list[str], float]:
    """The single-machine CLI's loop: (images/s, comparable records, start-up s)."""
    start = time.perf_counter()
    with Harness(ready_timeout=120.0) as harness:
        harness.detect(load_image(paths[0]), options)  # compile and allocate before timing
        ready = time.perf_counter() - start
        records = []
        t0 = time.perf_counter()
        for record, _ok in cli._results(paths, harness, options, None):
            json.dumps(record)
            records.append(comparable(record))
        rate = len(paths) / (time.perf_counter() - t0)
    return rate, records, ready


@contextlib.contextmanager
def local_cluster(workers: int) -> Iterator[Any]:
    with (
        distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        yield client


def run_cluster(
    workers: int, paths: list[str], options: dict[str, Any]
) -> tuple[float, list[str], float]:
    """``--workers N``'s path: (images/s, comparable records, start-up s incl. browsers)."""
    start = time.perf_counter()
    with local_cluster(workers) as client:
        plugin = hd.register(client, "webgl", {"ready_timeout": 120.0})
        headers = hd.worker_headers(client, plugin)
        bad = [h for h in headers.values() if not isinstance(h, dict)]
        if bad:
            raise SystemExit(f"error: a worker has no browser: {bad[0]}")
        # One image per worker first, so every browser has compiled its programs.
        for _ in hd.stream(paths[:workers], client, plugin, options):
            pass
        ready = time.perf_counter() - start
        records: list[str] = []
        t0 = time.perf_counter()
        for i, result in hd.stream(paths, client, plugin, options, ordered=True):
            if isinstance(result, hd.Failure):
                record = cli.error_record(paths[i], result.error)
            else:
                record = cli.result_record(paths[i], result)
            json.dumps(record)
            records.append(comparable(record))
        rate = len(paths) / (time.perf_counter() - t0)
    return rate, records, ready


def _noop(i: int) -> int:
    return i


def scheduler_overhead(tasks: int, workers: int = 2) -> float:
    """Milliseconds per no-op task through a windowed submission like :func:`hd.stream`."""
    with local_cluster(workers) as client:
        client.wait_for_workers(workers)
        window = 4 * workers
        pending = distributed.as_completed()
        submitted = 0
        t0 = time.perf_counter()
        while submitted < min(window, tasks):
            pending.add(client.submit(_noop, submitted, pure=False))
            submitted += 1
        for future in pending:
            future.result()
            future.release()
            if submitted < tasks:
                pending.add(client.submit(_noop, submitted, pure=False))
                submitted += 1
        return (time.perf_counter() - t0) * 1000.0 / tasks


def result_sizes(paths: list[str], options: dict[str, Any]) -> dict[str, float]:
    """Mean bytes of a pickled Detection and of its JSON line; client ms per record."""
    pickled, lines, build = [], [], []
    with Harness(ready_timeout=120.0) as harness:
        for path in paths:
            detection = harness.detect(load_image(path), options)
            pickled.append(len(pickle.dumps(detection, protocol=5)))
            t0 = time.perf_counter()
            line = json.dumps(cli.result_record(path, detection)) + "\n"
            build.append((time.perf_counter() - t0) * 1000.0)
            lines.append(len(line.encode()))
    return {
        "pickled": statistics.mean(pickled),
        "json": statistics.mean(lines),
        "client_ms": statistics.median(build),
    }


def render(results: dict[str, Any]) -> str:
    rows = results["rows"]
    out = [
        f"<!-- section:{SECTION} -->",
        "## On a Dask cluster",
        "",
        f"Generated by `python -m harness.bench_dask` (harness/bench_dask.py), "
        f"{results['date']}, {results['source']}; `python -m harness bench` keeps this section.",
        f"{results['images']} YorkUrban frames of 640×480 (JPEG, mirrored copies past the 51 "
        f"originals), default options, on this {os.cpu_count()}-core machine; load average "
        f"{results['load_start']} at the start, {results['load_end']} at the end "
        "(the machine was shared: other sessions' browsers and tests ran meanwhile). Each "
        f"configuration ran {results['rounds']} times, alternating; images/s are each run's "
        "images over the time from the first image sent to the last record built, after the "
        "cluster and its browsers started (start-up apart). Records: the run's records equal "
        "to the single-machine CLI's, timing fields `ms` and `timings` left out.",
        "",
        "| run | images/s (each run) | median | start-up s | records |",
        "| --- | --- | ---: | ---: | --- |",
    ]
    for row in rows:
        runs = ", ".join(f"{r:.2f}" for r in row["rates"])
        same = "identical" if all(row["same"]) else "DIFFER"
        out.append(
            f"| {row['name']} | {runs} | {statistics.median(row['rates']):.2f} | "
            f"{statistics.median(row['ready']):.1f} | {same} |"
        )
    s = results["sizes"]
    per_worker = results["per_worker"]
    overhead = results["overhead_ms"]
    client_ms = s["client_ms"]
    out += [
        "",
        "### What bounds a cluster",
        "",
        f"- **Per-worker rate:** {per_worker:.2f} images/s for one worker here (one browser on "
        "a software rasteriser sharing 2 cores). On this machine more workers than cores only "
        "share the same 2 cores, so the table shows the cost of the split, not scaling. On a "
        "cluster each worker brings its own cores (or GPU), so W workers give about W × its "
        "own per-worker rate until one of the bounds below is reached.",
        f"- **Scheduler:** {overhead:.1f} ms per task measured here (a no-op task through the "
        "same windowed submission on a 2-worker local cluster, the scheduler sharing the 2 "
        "loaded cores with everything else); Dask documents about 1 ms per task for its "
        "scheduler (distributed.dask.org, 'Low latency'). At 1 ms, one scheduler hands out "
        "about 1000 tasks/s, shared by all workers: at 20 images/s a worker (50 ms a 640×480 "
        "frame) that is about 50 workers; at this machine's per-worker rate about "
        f"{1000 / per_worker:.0f}.",
        f"- **Client:** {client_ms:.1f} ms to build and write one record (median over 640×480 "
        "results: the JSON of every segment's fields, in the one process that runs the CLI), "
        f"about {1000 / client_ms:.0f} records/s. It is CPU work, measured on the loaded "
        "machine (several times less on a free core), and the first ceiling a large cluster "
        "meets: fewer records/s than the scheduler's tasks/s.",
        f"- **Result size:** {s['pickled'] / 1024:.1f} KiB per image as it travels from a "
        f"worker (a pickled Detection: float32 segments), {s['json'] / 1024:.1f} KiB as its "
        "JSON line. At 1 Gbit/s the client takes in about "
        f"{125e6 / s['pickled']:.0f} results/s: not the bound while the scheduler is.",
        "- **Input:** workers read the images themselves (a shared file system or URLs), so the "
        "scheduler and the client carry only names; reading and decoding are part of each "
        "worker's rate.",
        "",
        "On paper: images/s ≈ min(W × per-worker rate, 1 / scheduler cost per task, 1 / client "
        "cost per record). A cluster scales about linearly with its workers' rates until the "
        "client's record writing or the scheduler saturates (tens to hundreds of images/s for "
        "one CLI run, from the figures above); past that, split the input over several CLI "
        "runs, each with its own `--output`.",
        f"<!-- /section:{SECTION} -->",
    ]
    return "\n".join(out) + "\n"


def write_section(path: Path, text: str) -> None:
    old = path.read_text() if path.exists() else ""
    start, end = f"<!-- section:{SECTION} -->", f"<!-- /section:{SECTION} -->"
    if start in old and end in old:
        before = old[: old.index(start)]
        after = old[old.index(end) + len(end) :].lstrip("\n")
        new = before + text + ("\n" + after if after else "")
    else:
        new = old.rstrip("\n") + "\n\n" + text
    path.write_text(new)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m harness.bench_dask", description=__doc__)
    parser.add_argument("--images", type=int, default=40, help="images per run (40)")
    parser.add_argument("--workers", default="1,2,3", help="worker counts (1,2,3)")
    parser.add_argument("--rounds", type=int, default=2, help="runs per configuration (2)")
    parser.add_argument("--tasks", type=int, default=500, help="no-op tasks for the overhead")
    parser.add_argument("--yorkurban", type=Path, default=YORKURBAN)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    counts = [int(x) for x in args.workers.split(",")]
    options = validate_options({})
    load_start = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    if 1 not in counts:
        parser.error("--workers must include 1 (the per-worker rate)")
    configs: list[int] = [0, *counts]  # 0: the single-machine loop
    rows: dict[int, dict[str, list[Any]]] = {
        c: {"rates": [], "ready": [], "same": []} for c in configs
    }
    with image_folder(args.images, args.yorkurban) as paths:
        baseline: list[str] = []
        for round_ in range(args.rounds):
            order = configs if round_ % 2 == 0 else configs[::-1]
            for c in order:
                if c == 0:
                    rate, records, ready = run_single(paths, options)
                else:
                    rate, records, ready = run_cluster(c, paths, options)
                baseline = baseline or records  # round 0 starts with the single machine
                rows[c]["rates"].append(rate)
                rows[c]["ready"].append(ready)
                rows[c]["same"].append(records == baseline)
                name = "single machine" if c == 0 else f"{c} workers"
                log(f"{name}: {rate:.2f} images/s (start-up {ready:.1f} s)")
        log("scheduler overhead:")
        overhead = scheduler_overhead(args.tasks)
        log(f"  {overhead:.3f} ms per task")
        sizes = result_sizes(paths[:10], options)
        log(f"  result {sizes['pickled']:.0f} B pickled, {sizes['json']:.0f} B JSON")
    results = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "source": _git_state(),
        "images": args.images,
        "rounds": args.rounds,
        "load_start": load_start,
        "load_end": ", ".join(f"{x:.2f}" for x in os.getloadavg()),
        "rows": [
            {"name": "single machine (the CLI's loop)" if c == 0 else f"`--workers {c}`", **rows[c]}
            for c in configs
        ],
        "per_worker": statistics.median(rows[1]["rates"]),
        "overhead_ms": overhead,
        "sizes": sizes,
    }
    text = render(results)
    print(text)
    if not args.no_write:
        write_section(args.out, text)
        log(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
