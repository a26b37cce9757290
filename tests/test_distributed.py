"""Batches on Dask: the single-machine CLI's records from a cluster, nothing lost or doubled.

The cluster tests run real worker processes with real browsers on this machine: a 2-worker
`--workers 2` cluster with one worker killed by its pid mid-run, and an external `dask
scheduler` + `dask worker` pair whose scheduler is killed mid-run and restarted for `--resume`.
Records are compared with the single-machine CLI's with the timing fields left out: ``ms`` and
``timings`` are wall-clock measurements and differ from run to run; every other byte is equal.
"""

from __future__ import annotations

import contextlib
import http.server
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from harness import Harness, load_image
from harness import reference as ref

from .conftest import PHOTOS, ROOT, run_cli

distributed = pytest.importorskip("distributed", reason="the dask extra is not installed")
psutil = pytest.importorskip("psutil")
dask = pytest.importorskip("dask")

from harness import distributed as hd  # noqa: E402

TIMING_FIELDS = ("ms", "timings")
N_IMAGES = 24


def comparable(line: str) -> str:
    """A record's JSON line without its timing fields, other bytes as written."""
    record = json.loads(line)
    for name in TIMING_FIELDS:
        record.pop(name, None)
    return json.dumps(record)


def make_folder(folder: Path, count: int = N_IMAGES, size: tuple[int, int] = (160, 120)) -> None:
    """``count`` small crops of the test photos (PNG, lossless: what the workers read is exact)."""
    folder.mkdir(parents=True, exist_ok=True)
    photos = sorted(p for p in PHOTOS.iterdir() if p.suffix in {".png", ".jpg"})
    w, h = size
    for k in range(count):
        with Image.open(photos[k % len(photos)]) as im:
            rgb = im.convert("RGB")
        j = k // len(photos)
        x = (j * 41) % max(1, rgb.width - w)
        y = (j * 29) % max(1, rgb.height - h)
        rgb.crop((x, y, x + w, y + h)).save(folder / f"img{k:03d}.png")


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("batch") / "images"
    make_folder(path)
    return path


@pytest.fixture(scope="module")
def single_machine(folder: Path, tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    """The single-machine CLI's JSON lines for the folder (header first)."""
    out = tmp_path_factory.mktemp("single") / "single.jsonl"
    proc = run_cli("detect", "--jsonl", str(folder), "--output", str(out))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "", "with --output the records go to the file, not stdout"
    lines = out.read_text().splitlines()
    assert len(lines) == N_IMAGES + 1
    return lines


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def _wait_for_records(path: Path, n: int, proc: subprocess.Popen[str], limit: float) -> None:
    deadline = time.monotonic() + limit
    while len(_lines(path)) < n + 1:
        assert proc.poll() is None, f"the run ended before {n} records: {proc.communicate()}"
        assert time.monotonic() < deadline, f"fewer than {n} records after {limit:g} s"
        time.sleep(0.2)


def _cli(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "harness", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(proc: subprocess.Popen[str], limit: float = 300) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=limit)
    except subprocess.TimeoutExpired:
        _kill_tree(proc.pid)
        out, err = proc.communicate()
        raise AssertionError(f"the run did not finish within {limit:g} s: {err[-2000:]}") from None
    return proc.returncode, out, err


def _kill_tree(pid: int) -> None:
    with contextlib.suppress(psutil.NoSuchProcess):
        parent = psutil.Process(pid)
        for child in parent.children(recursive=True):
            with contextlib.suppress(psutil.NoSuchProcess):
                child.kill()
        parent.kill()


@pytest.mark.browser
@pytest.mark.slow
def test_two_local_workers_give_the_single_machine_records_even_when_one_is_killed(
    folder: Path, single_machine: list[str], tmp_path: Path
) -> None:
    out = tmp_path / "cluster.jsonl"
    proc = _cli("detect", "--workers", "2", "--jsonl", str(folder), "--output", str(out))
    try:
        _wait_for_records(out, 6, proc, limit=240)
        me = psutil.Process(proc.pid)
        # LocalCluster's worker processes are the CLI's multiprocessing children.
        workers = [c for c in me.children() if any("spawn_main" in a for a in c.cmdline())]
        assert len(workers) == 2, [c.cmdline() for c in me.children()]
        victim = workers[0]
        browsers = [c for c in victim.children(recursive=True) if "chrom" in c.name()]
        assert browsers, "each worker runs its own browser"
        # ... in the single-machine CLI's environment, not the one Dask gives its workers.
        assert "MALLOC_TRIM_THRESHOLD_" in victim.environ()
        assert "MALLOC_TRIM_THRESHOLD_" not in browsers[0].environ()
        os.kill(victim.pid, signal.SIGKILL)
        code, stdout, stderr = _finish(proc)
    finally:
        _kill_tree(proc.pid)
    assert code == 0, stderr
    assert stdout == ""
    lines = _lines(out)
    # The same records, byte for byte but for timings, in the same (input) order: the images
    # the killed worker held were run again, and none was written twice.
    assert [comparable(x) for x in lines] == [comparable(x) for x in single_machine]
    assert f"{N_IMAGES}/{N_IMAGES} done, 0 failed" in stderr
    assert "img/s" in stderr
    # The killed worker's browser went with it.
    time.sleep(1)
    assert not [b for b in browsers if b.is_running() and b.status() != psutil.STATUS_ZOMBIE]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(*args: str, log: Path) -> subprocess.Popen[str]:
    dask = Path(sys.executable).with_name("dask")
    return subprocess.Popen(
        [str(dask), *args],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=open(log, "a"),
        text=True,
    )


@contextlib.contextmanager
def dask_cluster(port: int, logs: Path) -> Iterator[tuple[subprocess.Popen, subprocess.Popen]]:
    """``dask scheduler`` and one ``dask worker`` as a user starts them, killed on the way out."""
    address = f"tcp://127.0.0.1:{port}"
    scheduler = _dask(
        "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard", log=logs
    )
    worker = _dask(
        "worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard", log=logs
    )
    try:
        yield scheduler, worker
    finally:
        for proc in (worker, scheduler):
            _kill_tree(proc.pid)
            proc.wait(30)


@pytest.mark.browser
@pytest.mark.slow
def test_resume_after_losing_the_scheduler_ends_with_each_image_once(
    folder: Path, single_machine: list[str], tmp_path: Path
) -> None:
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    out = tmp_path / "resumed.jsonl"
    logs = tmp_path / "dask.log"
    command = ("detect", "--scheduler", address, "--jsonl", str(folder), "--output", str(out))
    with dask_cluster(port, logs) as (scheduler, _worker):
        proc = _cli(*command)
        try:
            _wait_for_records(out, 5, proc, limit=240)
            os.kill(scheduler.pid, signal.SIGKILL)
            code, _, stderr = _finish(proc, limit=120)
        finally:
            _kill_tree(proc.pid)
    assert code == 3, stderr
    assert "--resume" in stderr
    first = _lines(out)
    assert 5 < len(first) < N_IMAGES + 1, "the interruption should come mid-run"
    # A writer killed mid-line leaves half a record: the resumed run must drop it, not keep it.
    half = first[-1][: len(first[-1]) // 2]
    out.write_text("\n".join(first[:-1]) + "\n" + half)

    with dask_cluster(port, logs):
        proc = _cli(*command, "--resume")
        try:
            code, _, stderr = _finish(proc)
        finally:
            _kill_tree(proc.pid)
    assert code == 0, stderr
    lines = _lines(out)
    images = [json.loads(x).get("image") for x in lines[1:]]
    assert sorted(images) == sorted(set(images)), "an image was written twice"
    assert [comparable(x) for x in lines] == [comparable(x) for x in single_machine]
    assert f"{N_IMAGES}/{N_IMAGES} done, 0 failed" in stderr


# --- the Python API, on an in-process cluster ----------------------------------------------


@pytest.fixture
def client() -> Iterator[object]:
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as c,
    ):
        yield c


@contextlib.contextmanager
def serve(folder: Path) -> Iterator[str]:
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *args: object, **kwargs: object) -> None:
            super().__init__(*args, directory=str(folder), **kwargs)  # type: ignore[misc]

        def log_message(self, *args: object) -> None:
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    finally:
        httpd.shutdown()
        httpd.server_close()


def test_detect_many_returns_results_in_input_order_and_names_failures(
    client: object, tmp_path: Path
) -> None:
    make_folder(tmp_path, count=4, size=(96, 80))
    (tmp_path / "broken.png").write_text("not a PNG")
    names = [str(tmp_path / f"img{k:03d}.png") for k in range(3)]
    options = {"minLength": 8}
    with serve(tmp_path) as url:
        inputs = [
            names[0],
            str(tmp_path / "broken.png"),
            url + "img003.png",
            url + "missing.png",
            *names[1:],
        ]
        results = hd.detect_many(inputs, client, options=options, backend="reference")
    assert len(results) == len(inputs)
    assert isinstance(results[1], hd.Failure)
    assert results[1].to_json() == {
        "image": inputs[1],
        "error": f"{inputs[1]}: not an image (or a format Pillow cannot read)",
    }
    assert isinstance(results[3], hd.Failure)
    assert results[3].error.startswith(f"{inputs[3]}: cannot fetch")
    full = ref.validate_options(options)
    for k, path in [(0, names[0]), (2, str(tmp_path / "img003.png")), (4, names[1])]:
        expected = ref.detect(load_image(path), full)
        assert np.array_equal(results[k].segments, expected), k


def test_detect_many_as_completed_yields_each_index_once(client: object, tmp_path: Path) -> None:
    make_folder(tmp_path, count=6, size=(64, 48))
    names = [str(tmp_path / f"img{k:03d}.png") for k in range(6)]
    pairs = list(hd.detect_many(names, client, as_completed=True, backend="reference"))
    assert sorted(i for i, _ in pairs) == list(range(6))
    for i, result in pairs:
        assert (result.width, result.height) == (64, 48), names[i]
    # A second batch with the same configuration reuses the workers' harnesses.
    hd.detect_many(names[:2], client, backend="reference")
    worker = next(iter(client.cluster.workers.values()))
    (plugin,) = [p for n, p in worker.plugins.items() if n.startswith(hd.PLUGIN_NAME)]
    assert plugin.launches == 1


class CrashingHarness(Harness):
    """A real browser that crashes (chrome://crash) on every 97-pixel-wide image."""

    def detect(self, image: np.ndarray, *args: object, **kwargs: object):  # type: ignore[override]
        if image.shape[1] == 97:
            with contextlib.suppress(Exception):
                self.run(self.page.goto("chrome://crash", timeout=5000))
        return super().detect(image, *args, **kwargs)


@pytest.mark.browser
def test_an_image_that_crashes_the_browser_twice_gets_an_error_record(
    client: object, tmp_path: Path
) -> None:
    make_folder(tmp_path, count=2, size=(96, 80))
    with Image.open(tmp_path / "img000.png") as im:
        im.crop((0, 0, 97, 80)).save(tmp_path / "crash.png")
    names = [
        str(tmp_path / "img000.png"),
        str(tmp_path / "crash.png"),
        str(tmp_path / "img001.png"),
    ]
    plugin = hd.register(client, factory=CrashingHarness)
    results = list(hd.stream(names, client, plugin, ref.validate_options({}), ordered=True))
    assert [i for i, _ in results] == [0, 1, 2]
    crashed = results[1][1]
    assert isinstance(crashed, hd.Failure)
    assert crashed.image == names[1]
    assert crashed.error.startswith(f"{names[1]}: ")
    assert "Target crashed" in crashed.error
    # The image after it ran in a fresh browser: three launches (first, retry, after).
    assert isinstance(results[2][1], hd.Detection)
    assert len(results[2][1]) > 0
    worker = next(iter(client.cluster.workers.values()))
    assert worker.plugins[plugin].launches == 3


# --- resuming, without a cluster ------------------------------------------------------------


def test_read_output_drops_a_half_written_last_line(tmp_path: Path) -> None:
    out = tmp_path / "out.jsonl"
    header = {"header": {"renderer": "x", "options": {"gap": 1}}}
    records = [{"image": "a.png", "count": 0}, {"image": "b.png", "error": "b.png: no"}]
    text = "".join(json.dumps(r) + "\n" for r in [header, *records])
    out.write_text(text + '{"image": "c.png", "cou')
    resumed = hd.read_output(out)
    assert resumed.header == header["header"]
    assert dict(resumed.counts) == {"a.png": 1, "b.png": 1}
    assert out.read_text() == text, "the half line is cut off, so the next record starts clean"


def test_read_output_refuses_a_file_that_is_not_records(tmp_path: Path) -> None:
    out = tmp_path / "out.jsonl"
    out.write_text('{"image": "a.png"}\nnot json\n{"image": "b.png"}\n')
    with pytest.raises(ValueError, match=r"out.jsonl:2: not a JSON record"):
        hd.read_output(out)


def test_progress_line_names_done_failed_rate_and_eta() -> None:
    class Stream:
        text = ""

        def isatty(self) -> bool:
            return True

        def write(self, s: str) -> None:
            self.text += s

        def flush(self) -> None:
            pass

    stream = Stream()
    progress = hd.ClusterProgress(10, skipped=4, stream=stream)  # type: ignore[arg-type]
    progress.update(True)
    progress.update(False)
    line = stream.text.split("\r")[-1]
    assert "6/10 done, 1 failed" in line
    assert "img/s" in line
    assert "ETA" in line


def test_resume_needs_an_output_file(folder: Path) -> None:
    proc = run_cli("detect", "--workers", "1", "--jsonl", "--resume", str(folder))
    assert proc.returncode == 2
    assert "--resume needs --output" in proc.stderr


class DyingBackend:
    """The NumPy twin in a worker that dies (exits at once) on every 97-pixel-wide image."""

    def __init__(self, **_options: object) -> None:
        from harness.cli import ReferenceBackend

        self.backend = ReferenceBackend()
        self.header = self.backend.header

    def __enter__(self) -> DyingBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def detect(self, image: np.ndarray, *args: object):  # type: ignore[no-untyped-def]
        if image.shape[1] == 97:
            os._exit(1)
        return self.backend.detect(image, *args)


@pytest.mark.slow
def test_an_image_that_kills_every_worker_it_meets_gets_an_error_record(tmp_path: Path) -> None:
    make_folder(tmp_path, count=3, size=(96, 80))
    with Image.open(tmp_path / "img000.png") as im:
        im.crop((0, 0, 97, 80)).save(tmp_path / "deadly.png")
    names = [str(tmp_path / n) for n in ("img000.png", "deadly.png", "img001.png", "img002.png")]
    with (
        dask.config.set(
            {
                "distributed.scheduler.allowed-failures": 0,
                "distributed.scheduler.worker-saturation": 1.0,
            }
        ),
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as c,
    ):
        plugin = hd.register(c, factory=DyingBackend)
        results = list(hd.stream(names, c, plugin, ref.validate_options({}), ordered=True))
    assert [i for i, _ in results] == [0, 1, 2, 3]
    deadly = results[1][1]
    assert isinstance(deadly, hd.Failure)
    assert deadly.error == f"{names[1]}: every worker that ran it died (2 tries)"
    assert all(isinstance(r, hd.Detection) for k, r in results if k != 1)


def test_no_browser_on_the_workers_exits_2_with_install_hint(folder: Path, tmp_path: Path) -> None:
    proc = run_cli(
        "detect",
        "--workers",
        "1",
        "--jsonl",
        str(folder),
        env={"LINEMAPS_CHROMIUM": str(tmp_path / "nope")},
    )
    assert proc.returncode == 2, proc.stderr
    assert "no worker could start a browser" in proc.stderr
    assert "apt-get install chromium" in proc.stderr
    assert proc.stdout == ""


def test_resume_refuses_a_file_written_with_other_options(folder: Path, tmp_path: Path) -> None:
    out = tmp_path / "out.jsonl"
    header = {"header": {"renderer": "x", "options": ref.validate_options({"minLength": 50})}}
    text = json.dumps(header) + "\n" + json.dumps({"image": "a.png", "count": 0}) + "\n"
    out.write_text(text)
    proc = run_cli("detect", "--jsonl", "--resume", "--output", str(out), str(folder))
    assert proc.returncode == 2
    assert f"{out} was written with other options" in proc.stderr
    assert out.read_text() == text, "the file is left as it was"


@pytest.mark.browser
@pytest.mark.slow
def test_markers_on_dask_give_the_single_machine_records(tmp_path: Path) -> None:
    """``detect --markers … --workers 1``: each record's markers (ids, corners, pose) as the
    single-machine CLI writes them, and the header names the marker options."""
    from harness.markers_scenes import marker_scene

    folder = tmp_path / "markers"
    folder.mkdir()
    truth = []
    for k in range(3):
        scene = marker_scene(
            np.random.default_rng([7, k]), "4X4_50", count=3, sides=(60.0, 140.0),
            tilts=(0.0, 40.0), clutter=3, blur=0.5, noise=2.0,
        )  # fmt: skip
        Image.fromarray(scene.image).save(folder / f"m{k}.png")
        truth.append(sorted(m.id for m in scene.markers))
    cam = scene.camera
    flags = ["--markers", "4X4_50", "--marker-size", "0.05",
             "--camera", f"{cam.fx},{cam.fy},{cam.cx},{cam.cy}"]  # fmt: skip
    single = run_cli("detect", "--jsonl", *flags, str(folder))
    assert single.returncode == 0, single.stderr
    cluster = run_cli("detect", "--workers", "1", "--jsonl", *flags, str(folder))
    assert cluster.returncode == 0, cluster.stderr
    lines = cluster.stdout.splitlines()
    assert [comparable(x) for x in lines] == [comparable(x) for x in single.stdout.splitlines()]
    header = json.loads(lines[0])["header"]
    assert header["markerOptions"]["dictionary"] == "4X4_50"
    assert "markers" in header["primitives"]
    records = [json.loads(x) for x in lines[1:]]
    # the markers are there (not an empty list on both sides): the scenes' ids, with a pose
    assert [sorted(m["id"] for m in r["markers"]) for r in records] == truth
    assert all(len(m["translation"]) == 3 for r in records for m in r["markers"])


def test_resume_refuses_a_file_written_with_other_marker_options(
    folder: Path, tmp_path: Path
) -> None:
    from harness import options as schema
    from harness.markers_decode import validate_marker_options

    out = tmp_path / "out.jsonl"
    job = {
        "options": schema.validate_options({}),
        "primitives": ["markers"],
        "primitiveOptions": schema.validate_primitive_options({}),
        "markerOptions": validate_marker_options({"dictionary": "5X5_100"}),
    }
    header = {"header": {"renderer": "x", **job}}
    text = json.dumps(header) + "\n" + json.dumps({"image": "a.png", "count": 0}) + "\n"
    out.write_text(text)
    args = ["detect", "--jsonl", "--resume", "--output", str(out), str(folder)]
    proc = run_cli(*args, "--markers", "4X4_50")
    assert proc.returncode == 2, proc.stderr
    assert f"{out} was written with other markerOptions;" in proc.stderr
    assert out.read_text() == text, "the file is left as it was"
