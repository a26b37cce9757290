"""``python -m harness soak``: many frames through ``detectAsync``, the browser's memory as it goes.

A benchmark, not a test: it prints a table (and, with ``--out``, writes it as Markdown). Every
``--every`` frames it records, for the browser process, the page's renderer and the GPU process,
the resident set (``VmRSS``) split into anonymous memory and shared memory (``RssShmem``: the
command buffer's transfer buffers and mapped read-back memory, which the renderer and the GPU
process both map), and the page's JavaScript heap (used / allocated, CDP
``Runtime.getHeapUsage``). At the end the page's heap is collected (``HeapProfiler.
collectGarbage``) and everything is read once more, so that garbage waiting for a collection is
told apart from memory that is really held.

Memory is read from ``/proc`` (Linux) for the processes under this one (:mod:`.processes`).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from .browser import ChromiumNotFoundError, Harness, HarnessError, to_rgba
from .images import load_image
from .processes import PROC, Process, find

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_IMAGE = ROOT / "tests" / "data" / "photos" / "building.jpg"
MB = 1 << 20


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--frames", type=int, default=10_000, help="frames in all (10000)")
    parser.add_argument("--every", type=int, default=1_000, help="frames between samples (1000)")
    parser.add_argument(
        "--warmup-every",
        type=int,
        default=100,
        help="frames between samples during the first --every frames (100; 0: as --every)",
    )
    parser.add_argument("--size", default="320x240", help="frame size WxH (320x240)")
    parser.add_argument("--image", type=Path, default=DEFAULT_IMAGE, help="photo to resize")
    parser.add_argument("--method", choices=("detectAsync", "detect"), default="detectAsync")
    parser.add_argument(
        "--gc-each",
        action="store_true",
        help="collect the page's garbage before every sample (what is held, not what waits)",
    )
    parser.add_argument("--out", type=Path, help="also write the table as Markdown here")


def memory(pid: int) -> dict[str, int]:
    """VmRSS, RssAnon, RssFile and RssShmem of one process, in bytes (0 when it is gone)."""
    out = {"VmRSS": 0, "RssAnon": 0, "RssFile": 0, "RssShmem": 0}
    try:
        for line in (PROC / str(pid) / "status").read_text().splitlines():
            key, _, value = line.partition(":")
            if key in out:
                out[key] = int(value.split()[0]) * 1024
    except OSError:
        pass
    return out


def browser_of(h: Harness) -> Process:
    wanted = f"--user-data-dir={h.profile_dir}"
    found = [p for p in find("browser") if wanted in p.argv]
    if len(found) != 1:
        raise HarnessError(f"cannot tell this harness's browser among {len(found)} processes")
    return found[0]


def sample(h: Harness, frames: int, seconds: float) -> dict[str, Any]:
    browser = browser_of(h)
    gpu = find("gpu-process", browser.pid)
    # The page's renderer is the one that holds the most: the others are idle spares and the
    # headless shell's own UI.
    renderers = [p for p in find("renderer", browser.pid) if "--top-chrome-webui" not in p.argv]
    renderer = max((memory(p.pid) for p in renderers), key=lambda m: m["VmRSS"], default=None)
    heap = h.run(_heap_usage(h))
    return {
        "frames": frames,
        "seconds": seconds,
        "browser": memory(browser.pid),
        "renderer": renderer or memory(-1),
        "gpu": memory(gpu[0].pid) if gpu else memory(-1),
        "heapUsed": heap["usedSize"],
        "heapTotal": heap["totalSize"],
    }


async def _heap_usage(h: Harness, collect: bool = False) -> dict[str, Any]:
    cdp = await h.context.new_cdp_session(h.page)
    try:
        if collect:
            await cdp.send("HeapProfiler.enable")
            await cdp.send("HeapProfiler.collectGarbage")
        return await cdp.send("Runtime.getHeapUsage")
    finally:
        await cdp.detach()


def frame(image: Path, size: str) -> np.ndarray:
    width, height = (int(v) for v in size.lower().split("x"))
    rgba = load_image(image)
    return to_rgba(np.asarray(Image.fromarray(rgba).resize((width, height), Image.LANCZOS)))


def row(s: dict[str, Any]) -> str:
    def mb(value: int) -> str:
        return f"{value / MB:.0f}"

    r, g = s["renderer"], s["gpu"]
    return (
        f"| {s['frames']} | {s['seconds']:.0f} | {mb(r['VmRSS'])} | {mb(r['RssAnon'])} | "
        f"{mb(r['RssShmem'])} | {mb(s['heapUsed'])} / {mb(s['heapTotal'])} | {mb(g['VmRSS'])} | "
        f"{mb(g['RssAnon'])} | {mb(g['RssShmem'])} | {mb(s['browser']['VmRSS'])} |"
    )


HEADER = (
    "| frames | s | renderer RSS | anon | shmem | JS heap used / total | GPU RSS | anon | shmem "
    "| browser RSS |\n|---|---|---|---|---|---|---|---|---|---|"
)


def main(args: argparse.Namespace) -> int:
    if args.frames <= 0 or args.every <= 0:
        print("error: --frames and --every must be > 0", file=sys.stderr)
        return 2
    rgba = frame(args.image, args.size)
    try:
        harness = Harness()
    except ChromiumNotFoundError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    samples: list[dict[str, Any]] = []
    with harness as h:
        print(f"{h.info.renderer_string}; {args.size}, {args.method}, {args.frames} frames")
        print(HEADER)
        done, start = 0, time.monotonic()
        samples.append(sample(h, 0, 0.0))
        print(row(samples[-1]), flush=True)
        while done < args.frames:
            step = args.every
            if args.warmup_every and done < args.every:
                step = args.warmup_every
            step = min(step, args.frames - done)
            h.benchmark(rgba, frames=step, method=args.method)
            done += step
            if args.gc_each:
                h.run(_heap_usage(h, collect=True))
            samples.append(sample(h, done, time.monotonic() - start))
            print(row(samples[-1]), flush=True)
        h.run(_heap_usage(h, collect=True))
        after = sample(h, done, time.monotonic() - start)
        print(row(after).replace(f"| {done} |", f"| {done}, after a GC |", 1), flush=True)
        renderer = h.info.renderer_string
    if args.out is not None:
        gc = " (a GC before each sample)" if args.gc_each else ""
        lines = [
            f"Soak: {args.frames} frames of {args.size} through `{args.method}`{gc} on {renderer}.",
            "Memory in MB (RSS: resident; anon: private heap; shmem: shared memory mapped).",
            "",
            HEADER,
            *(row(s) for s in samples),
            row(after).replace(f"| {done} |", f"| {done}, after a GC |", 1),
        ]
        args.out.write_text("\n".join(lines) + "\n")
    return 0
