"""The issue's 'done when' at full size, by hand: N images (default 100, 640×480 YorkUrban frames),
the single-machine CLI against `--workers 2` with one worker killed by its pid mid-run, then a
run interrupted (SIGKILL of the CLI, a half-written last line) and finished with `--resume`.

    .venv/bin/python scripts/check-dask.py [N]

Prints what it did and whether each output equals the single-machine CLI's records (timing
fields `ms` and `timings` left out); exits 1 if one does not.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from harness.bench_dask import YORKURBAN, image_folder  # noqa: E402


def cli(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "harness", "detect", *args],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def comparable(path: Path) -> list[str]:
    out = []
    for line in path.read_text().splitlines():
        record = json.loads(line)
        record.pop("ms", None)
        record.pop("timings", None)
        out.append(json.dumps(record))
    return out


def lines(path: Path) -> int:
    return len(path.read_text().splitlines()) if path.exists() else 0


def wait_lines(path: Path, n: int, proc: subprocess.Popen[str]) -> None:
    while lines(path) < n:
        if proc.poll() is not None:
            raise SystemExit(f"ended early: {proc.stderr.read() if proc.stderr else ''}")
        time.sleep(0.2)


def kill_tree(pid: int) -> None:
    try:
        parent = psutil.Process(pid)
    except psutil.NoSuchProcess:
        return
    for child in [*parent.children(recursive=True), parent]:
        with contextlib.suppress(psutil.NoSuchProcess):
            child.kill()


def main() -> int:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100
    ok = True
    with image_folder(n, YORKURBAN) as paths, tempfile.TemporaryDirectory() as tmp:
        folder = str(Path(paths[0]).parent)
        single, cluster, resumed = (Path(tmp) / f for f in ("single", "cluster", "resumed"))
        t0 = time.perf_counter()
        proc = cli("--jsonl", folder, "--output", str(single))
        assert proc.wait() == 0, proc.stderr.read() if proc.stderr else ""
        print(f"single machine: {n} images in {time.perf_counter() - t0:.0f} s")

        t0 = time.perf_counter()
        proc = cli("--workers", "2", "--jsonl", folder, "--output", str(cluster))
        wait_lines(cluster, n // 3, proc)
        me = psutil.Process(proc.pid)
        workers = [c for c in me.children() if any("spawn_main" in a for a in c.cmdline())]
        os.kill(workers[0].pid, signal.SIGKILL)
        print(f"--workers 2: killed worker pid {workers[0].pid} at {lines(cluster) - 1} records")
        code = proc.wait()
        same = comparable(cluster) == comparable(single)
        ok &= code == 0 and same
        print(
            f"--workers 2: exit {code}, {lines(cluster) - 1} records in "
            f"{time.perf_counter() - t0:.0f} s, "
            + ("identical to the single machine's" if same else "DIFFERENT")
        )

        proc = cli("--workers", "2", "--jsonl", folder, "--output", str(resumed))
        wait_lines(resumed, n // 2, proc)
        kill_tree(proc.pid)  # the CLI and its whole local cluster, as a lost machine would
        proc.wait()
        text = resumed.read_text()
        cut = text.rstrip("\n").rfind("\n") + 1
        last = text[cut:]
        resumed.write_text(text[:cut] + last[: len(last) // 2])
        print(f"interrupted at {lines(resumed) - 2} whole records and half of one")
        proc = cli("--workers", "2", "--jsonl", folder, "--output", str(resumed), "--resume")
        code = proc.wait()
        images = [json.loads(x).get("image") for x in resumed.read_text().splitlines()[1:]]
        once = len(images) == len(set(images)) == n
        same = comparable(resumed) == comparable(single)
        ok &= code == 0 and once and same
        print(
            f"--resume: exit {code}, {len(images)} records, each image once: {once}, "
            + ("identical to the single machine's" if same else "DIFFERENT")
        )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
