"""Fault injection (issue 20): a batch survives GPU, browser and driver crashes, a lost WebGL
context, hostile files and unwritable outputs, and nothing else is lost.

Each test injects one fault into a batch of small good images and asserts the batch promise:
records in = records out, in input order, the good images' segments equal to a clean run, the
faulty input (if any) named in one line, the documented exit code. Kills are real (SIGKILL of
the process found under the CLI's own process tree); the full output folder is a real 64 KiB
tmpfs where this machine lets us mount one (root), otherwise a mocked ENOSPC.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import json
import os
import signal
import stat
import struct
import subprocess
import sys
import threading
import time
import zlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from harness import Harness, HarnessError, load_image, processes
from harness import reference as ref
from harness.browser import BrowserCrashedError, ContextLostError, HarnessClosedError

from .conftest import PHOTOS, ROOT, run_cli

GOOD = PHOTOS / "box.png"  # 324×223, a few hundred segments: quick on SwiftShader
COPIES = 4
FAULT_AFTER = 1  # records read before the fault is injected


def essentials(record: dict[str, Any]) -> dict[str, Any]:
    """What a clean run and a faulty run must agree on (times and paths differ)."""
    return {k: v for k, v in record.items() if k not in {"image", "ms", "timings", "overlay"}}


def good_folder(tmp_path: Path, n: int = COPIES) -> Path:
    folder = tmp_path / "batch"
    folder.mkdir()
    for i in range(n):
        (folder / f"img{i:02d}.png").write_bytes(GOOD.read_bytes())
    return folder


@pytest.fixture(scope="module")
def clean_webgl() -> dict[str, Any]:
    """The record of GOOD from a clean CLI run (the browser's results)."""
    proc = run_cli("detect", str(GOOD))
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)["results"][0]
    assert record["count"] > 100
    return essentials(record)


@pytest.fixture(scope="module")
def clean_reference() -> dict[str, Any]:
    proc = run_cli("detect", "--backend", "reference", str(GOOD))
    assert proc.returncode == 0, proc.stderr
    return essentials(json.loads(proc.stdout)["results"][0])


def png_declaring(path: Path, width: int, height: int) -> Path:
    """A tiny valid-looking PNG whose header declares width × height (a decompression bomb)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    rows = zlib.compress(b"\0" * (width + 1) * min(height, 4), 9)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", rows) + chunk(b"IEND", b"")
    )
    return path


# --------------------------------------------------------------------------- running a batch


def run_with_fault(
    args: list[str], fault: Callable[[int], None], after: int = FAULT_AFTER
) -> tuple[int, list[dict[str, Any]], str]:
    """``python -m harness detect --jsonl ARGS``; ``fault(cli_pid)`` once ``after`` records have
    arrived. Returns (exit code, the JSONL lines parsed, stderr)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness", "detect", "--jsonl", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    watchdog = threading.Timer(240, proc.kill)
    watchdog.start()
    errors: list[str] = []
    reader = threading.Thread(target=lambda: errors.append(proc.stderr.read()), daemon=True)
    reader.start()
    lines: list[dict[str, Any]] = []
    try:
        assert proc.stdout is not None
        for raw in proc.stdout:
            lines.append(json.loads(raw))  # every line is valid JSON, whatever happened
            if len(lines) == 1 + after:
                fault(proc.pid)
        proc.wait()
    finally:
        watchdog.cancel()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(10)
    return proc.returncode, lines, "".join(errors)


def kill_all(kind: str) -> Callable[[int], None]:
    def fault(root: int) -> None:
        victims = processes.find(kind, root)
        assert victims, f"no {kind} process under the CLI ({processes.descendants(root)})"
        for victim in victims:
            with contextlib.suppress(ProcessLookupError):
                os.kill(victim.pid, signal.SIGKILL)

    return fault


def assert_nothing_lost(
    lines: list[dict[str, Any]], paths: list[str], clean: dict[str, Any], bad: dict[str, str]
) -> None:
    """One record per input, in order; good ones equal the clean run; bad ones name the input
    and the reason (``bad``: path → words the error must hold)."""
    assert "header" in lines[0]
    records = lines[1:]
    assert [r["image"] for r in records] == paths  # records in = records out, in order
    for record in records:
        if record["image"] in bad:
            assert "error" in record, record
            assert record["error"].startswith(record["image"])
            assert bad[record["image"]] in record["error"]
            assert "\n" not in record["error"]
        else:
            assert "error" not in record, record["error"]
            assert essentials(record) == clean  # no segment lost or changed


# --------------------------------------------------------------------------- the browser


pytestmark = pytest.mark.browser


@pytest.mark.parametrize(
    ("kind", "words"),
    [
        ("gpu-process", "ContextLostError"),  # finding 1: 0 segments, exit 0, nothing said
        ("browser", "BrowserCrashedError"),  # finding 3: TargetClosedError traceback, exit 1
        ("driver", "BrowserCrashedError"),  # finding 3: Playwright's driver killed
    ],
)
def test_a_kill_mid_batch_loses_nothing(
    tmp_path: Path, clean_webgl: dict[str, Any], kind: str, words: str
) -> None:
    folder = good_folder(tmp_path)
    paths = [str(p) for p in sorted(folder.iterdir())]
    code, lines, stderr = run_with_fault([str(folder)], kill_all(kind))
    assert code == 0, stderr
    assert_nothing_lost(lines, paths, clean_webgl, bad={})
    assert f"browser restarted after {words}" in stderr
    assert "Traceback" not in stderr


def test_a_browser_kill_in_json_mode_still_gives_the_whole_document(
    tmp_path: Path, clean_webgl: dict[str, Any]
) -> None:
    # The default mode printed no JSON at all after a crash (finding 3). Progress is seen
    # through the overlays, written one per image as the batch goes.
    folder = good_folder(tmp_path)
    overlay = tmp_path / "overlay"
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness", "detect", str(folder), "--overlay", str(overlay)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and len(list(overlay.glob("*.png"))) < FAULT_AFTER:
        time.sleep(0.05)
    kill_all("browser")(proc.pid)
    stdout, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 0, stderr
    document = json.loads(stdout)
    paths = [str(p) for p in sorted(folder.iterdir())]
    assert_nothing_lost([{"header": 1}, *document["results"]], paths, clean_webgl, bad={})
    assert len(list(overlay.glob("*.png"))) == COPIES
    assert "browser restarted after BrowserCrashedError" in stderr


@pytest.fixture
def own_harness() -> Iterator[Harness]:
    """A harness of its own: these tests kill or break it."""
    with Harness(call_timeout=60) as h:
        yield h


def browser_of(h: Harness) -> processes.Process:
    wanted = f"--user-data-dir={h.profile_dir}"
    found = [p for p in processes.find("browser") if wanted in p.argv]
    assert len(found) == 1, found
    return found[0]


def lose_context(h: Harness) -> None:
    lost = h.evaluate(
        """() => {
            const gl = document.getElementById('gl').getContext('webgl2');
            gl.getExtension('WEBGL_lose_context').loseContext();
            return gl.isContextLost();
        }"""
    )
    assert lost


def test_a_lost_context_mid_batch_is_recovered(own_harness: Harness) -> None:
    # Finding 1: after WEBGL_lose_context, detect() returned count 0 and never threw.
    image = load_image(GOOD)
    clean = own_harness.detect(image)
    assert len(clean) > 100
    results = []
    for i in range(4):
        if i == 2:
            lose_context(own_harness)
        results.append(own_harness.detect(image))
    for result in results:
        np.testing.assert_array_equal(result.segments, clean.segments)
    assert len(own_harness.restarts) == 1
    assert own_harness.restarts[0].startswith("ContextLostError")


def test_without_restarts_a_lost_context_is_a_named_error(own_harness: Harness) -> None:
    own_harness._async.restart_on_crash = False
    lose_context(own_harness)
    image = load_image(GOOD)
    for method in ("detect", "detectAsync"):
        with pytest.raises(ContextLostError, match="WebGL context is lost"):
            own_harness.detect_raw(image, method=method)


def test_the_library_throws_a_named_error_when_its_context_is_lost(harness: Harness) -> None:
    # Finding 1 in the library: detect() returned count 0, detectAsync a misleading
    # 'framebuffer "gather" is incomplete', and after restoreContext() the detector stayed broken.
    out = harness.evaluate(
        """async () => {
            const { createLineDetector } = await import('./lib/linemaps.js');
            const canvas = document.body.appendChild(document.createElement('canvas'));
            const t = window.__lostTest = { canvas, restored: false };
            canvas.addEventListener('webglcontextlost', (e) => e.preventDefault());
            canvas.addEventListener('webglcontextrestored', () => { t.restored = true; });
            const frame = t.frame = { data: new Uint8Array(64 * 64 * 4), width: 64, height: 64 };
            for (let y = 16; y < 48; y++) {
              frame.data.fill(255, (y * 64 + 16) * 4, (y * 64 + 48) * 4);
            }
            const detector = t.detector = await createLineDetector(canvas);
            const before = detector.detect(frame).count;
            t.ext = detector.gl.getExtension('WEBGL_lose_context');
            t.ext.loseContext();
            const errors = {};
            for (const [name, run] of [['detect', () => detector.detect(frame)],
              ['detectAsync', () => detector.detectAsync(frame)],
              ['luminance', () => detector.luminance(frame)]]) {
              try { await run(); errors[name] = null; }
              catch (e) { errors[name] = [e.name, e.message]; }
            }
            return { before, errors };
        }"""
    )
    assert out["before"] >= 4
    for name, error in out["errors"].items():
        assert error is not None, f"{name} returned instead of throwing"
        assert error[0] == "ContextLostError", (name, error)
        assert "context is lost" in error[1]
    # As the demo does it: the restore in a task of its own, after the loss was told.
    harness.evaluate("() => { window.__lostTest.ext.restoreContext(); return true; }")
    deadline = time.monotonic() + 60
    while not harness.evaluate("() => window.__lostTest.restored"):
        assert time.monotonic() < deadline, "no webglcontextrestored event"
        time.sleep(0.2)
    after = harness.evaluate(
        """async () => {
            const { createLineDetector } = await import('./lib/linemaps.js');
            const t = window.__lostTest;
            let afterRestore = null;
            try { t.detector.detect(t.frame); }
            catch (e) { afterRestore = [e.name, e.message, e.restored]; }
            const fresh = await createLineDetector(t.canvas);
            const again = fresh.detect(t.frame).count;
            fresh.dispose();
            t.canvas.remove();
            return { afterRestore, again };
        }"""
    )
    assert after["afterRestore"][0] == "ContextLostError"
    assert "create a new one" in after["afterRestore"][1]
    assert after["afterRestore"][2] is True
    assert after["again"] == out["before"]


def test_an_image_that_kills_the_browser_twice_fails_alone(own_harness: Harness) -> None:
    # A real kill of the browser each time the poisoned image is sent (it is 7 px wide).
    image = load_image(GOOD)
    poison = np.zeros((9, 7, 4), np.uint8)
    inner = own_harness._async
    original = inner.call

    async def call(method: str, *args: Any, **kwargs: Any) -> Any:
        if method == "detect" and args[1] == 7:
            os.kill(browser_of(own_harness).pid, signal.SIGKILL)
            await asyncio.sleep(0.2)
        return await original(method, *args, **kwargs)

    inner.call = call  # type: ignore[method-assign]
    before = own_harness.detect(image)
    with pytest.raises(BrowserCrashedError, match="given up"):
        own_harness.detect(poison)
    after = own_harness.detect(image)  # the batch goes on, on a fresh browser
    np.testing.assert_array_equal(after.segments, before.segments)
    assert len(own_harness.restarts) == 2


def test_api_errors_are_harness_errors_never_playwright_ones(own_harness: Harness) -> None:
    os.kill(browser_of(own_harness).pid, signal.SIGKILL)
    time.sleep(0.2)
    own_harness._async.restart_on_crash = False
    with pytest.raises(BrowserCrashedError) as caught:
        own_harness.detect(load_image(GOOD))
    assert isinstance(caught.value, HarnessError)
    assert "\n" not in str(caught.value)
    with pytest.raises(HarnessError) as again:
        own_harness.evaluate("() => 1")
    assert type(again.value).__module__ == "harness.browser"


def test_use_after_close_is_a_clear_error() -> None:
    h = Harness()
    with h:
        assert len(h.detect(load_image(GOOD))) > 0
    image = load_image(GOOD)
    for use in (lambda: h.detect(image), lambda: h.evaluate("1"), lambda: h.call("info")):
        with pytest.raises(HarnessClosedError, match="the harness is closed"):
            use()


def test_a_page_error_is_one_line_without_the_javascript_stack(harness: Harness) -> None:
    with pytest.raises(HarnessError) as caught:
        harness.detect(np.zeros((8, 8), np.uint8), {"gap": 9})
    message = str(caught.value)
    assert message == 'detect failed in the page: option "gap" must be in [0, 3], got 9'


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_nan_and_infinity_options_are_named_as_such(harness: Harness, value: str) -> None:
    # Finding 7: they were reported as "got null" (JSON.stringify(NaN)).
    number = float(value)
    words = {"nan": "NaN", "inf": "Infinity", "-inf": "-Infinity"}[value]
    expected = f'option "threshold" must be a finite number, got {words}'
    with pytest.raises(HarnessError, match=expected):
        harness.detect(np.zeros((8, 8), np.uint8), {"threshold": number})
    with pytest.raises(ValueError, match=expected):
        ref.validate_options({"threshold": number})
    proc = run_cli("detect", "--backend", "reference", f"--threshold={value}", str(GOOD))
    assert proc.returncode == 2
    assert expected in proc.stderr


# --------------------------------------------------------------------------- hostile files


def test_a_bomb_between_good_images_is_refused_from_its_header(
    tmp_path: Path, clean_webgl: dict[str, Any]
) -> None:
    # Finding 2: DecompressionBombError traceback, exit 1, no JSON; a 10000² PNG decoded in
    # full (5.5 s, 1.9 GB) before the page refused it.
    bomb = png_declaring(tmp_path / "bomb.png", 30000, 30000)
    big = png_declaring(tmp_path / "big.png", 10000, 10000)
    wide = png_declaring(tmp_path / "wide.png", 100_000, 2)  # 200 k pixels, but too wide
    assert bomb.stat().st_size < 1000
    paths = [str(GOOD), str(bomb), str(big), str(wide), str(GOOD)]
    proc = run_cli("detect", *paths)
    assert proc.returncode == 1, proc.stderr
    document = json.loads(proc.stdout)
    limit = document["maxTextureSize"]
    assert_nothing_lost(
        [{"header": 1}, *document["results"]],
        paths,
        clean_webgl,
        bad={
            str(bomb): "decompression bomb",
            str(big): "declares 10000×10000 pixels",
            str(wide): f"more than the renderer's MAX_TEXTURE_SIZE ({limit})",
        },
    )
    assert "Traceback" not in proc.stderr


def test_sixteen_bit_and_other_modes_decode_as_the_browser_shows_them(harness: Harness) -> None:
    # Finding 5: a 16-bit grey PNG was clipped to white (0 segments; the demo found 5).
    rng = np.random.default_rng(20)
    wide = np.full((60, 80), 20000, np.uint16)
    wide[15:45, 20:60] = 50000
    wide += rng.integers(0, 255, wide.shape, dtype=np.uint16)
    images = {
        "grey16.png": Image.fromarray(wide),
        "palette.png": Image.fromarray((wide >> 8).astype(np.uint8)).convert("P"),
        "grey-alpha.png": Image.fromarray((wide >> 8).astype(np.uint8)).convert("LA"),
    }
    folder = Path(harness.profile_dir or ".") / "modes"
    folder.mkdir(exist_ok=True)
    for name, image in images.items():
        path = folder / name
        image.save(path)
        ours = load_image(path)
        shown = decode_in_browser(harness, path)
        assert np.abs(ours.astype(int) - shown.astype(int)).max() <= 1, name
    segments = harness.detect(load_image(folder / "grey16.png"))
    assert len(segments) >= 4  # the square's four sides


def decode_in_browser(harness: Harness, path: Path) -> np.ndarray:
    """The RGBA pixels Chromium shows for an image file (drawn on a 2D canvas)."""
    data = list(path.read_bytes())
    out = harness.evaluate(
        """async (bytes) => {
            const blob = new Blob([new Uint8Array(bytes)], { type: 'image/png' });
            const bitmap = await createImageBitmap(blob, { colorSpaceConversion: 'none',
              premultiplyAlpha: 'none' });
            const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
            const ctx = canvas.getContext('2d');
            ctx.drawImage(bitmap, 0, 0);
            const pixels = ctx.getImageData(0, 0, bitmap.width, bitmap.height).data;
            return { width: bitmap.width, height: bitmap.height, pixels: Array.from(pixels) };
        }""",
        data,
    )
    return np.array(out["pixels"], np.uint8).reshape(out["height"], out["width"], 4)


def test_an_unreadable_file_a_fifo_and_a_folder_are_named(
    tmp_path: Path, clean_reference: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    unreadable = tmp_path / "locked.png"
    unreadable.write_bytes(GOOD.read_bytes())
    unreadable.chmod(0)
    fifo = tmp_path / "pipe.png"
    os.mkfifo(fifo)  # finding 7: a FIFO on the command line hung the batch
    folder = tmp_path / "folder.png"
    folder.mkdir()
    paths = [str(GOOD), str(unreadable), str(fifo), str(folder), str(GOOD)]
    bad = {
        str(unreadable): "permission denied",
        str(fifo): "not a regular file (a FIFO)",
        str(folder): "is a folder with no images",
    }
    if os.geteuid() == 0:
        # root reads a mode-000 file anyway: in process, the file's open fails as for a user.
        from harness import cli

        real_open = Image.open

        def refusing_open(fp: Any, *args: Any, **kwargs: Any) -> Any:
            if Path(fp) == unreadable:
                raise PermissionError(errno.EACCES, "Permission denied", str(fp))
            return real_open(fp, *args, **kwargs)

        monkeypatch.setattr("harness.images.Image.open", refusing_open)
        code, stdout = run_in_process(cli, ["detect", "--backend", "reference", *paths])
    else:
        proc = run_cli("detect", "--backend", "reference", *paths)
        code, stdout = proc.returncode, proc.stdout
    assert code == 1
    document = json.loads(stdout)
    assert_nothing_lost([{"header": 1}, *document["results"]], paths, clean_reference, bad)


def run_in_process(cli: Any, argv: list[str]) -> tuple[int, str]:
    """``cli.main(argv)`` with stdout captured through a pipe-backed file."""
    read_fd, write_fd = os.pipe()
    saved = sys.stdout
    chunks: list[bytes] = []
    pump = threading.Thread(
        target=lambda: chunks.extend(iter(lambda: os.read(read_fd, 65536), b""))
    )
    pump.start()
    try:
        with os.fdopen(write_fd, "w") as stream:
            sys.stdout = stream
            code = cli.main(argv)
    finally:
        sys.stdout = saved
    pump.join(10)
    os.close(read_fd)
    return code, b"".join(chunks).decode()


# --------------------------------------------------------------------------- outputs


@contextlib.contextmanager
def mounted_tmpfs(path: Path, options: str) -> Iterator[bool]:
    """A tmpfs at ``path`` (True) where mounting is allowed here, else nothing (False)."""
    path.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
        capture_output=True,
        check=False,
    )
    try:
        yield done.returncode == 0
    finally:
        if done.returncode == 0:
            subprocess.run(["umount", "-l", str(path)], check=False)


def overlay_batch(overlay: Path, clean: dict[str, Any], words: str) -> None:
    paths = [str(GOOD)] * 3
    proc = run_cli("detect", "--backend", "reference", *paths, "--overlay", str(overlay))
    assert proc.returncode == 1, proc.stderr
    records = json.loads(proc.stdout)["results"]
    assert len(records) == 3
    for record in records:
        # The detection is kept: only the overlay is missing, and said.
        assert {k: v for k, v in essentials(record).items() if k != "error"} == clean
        assert words in record["error"]
    assert "Traceback" not in proc.stderr


def test_a_read_only_overlay_folder_keeps_every_record(
    tmp_path: Path, clean_reference: dict[str, Any]
) -> None:
    # Finding 4: a traceback and no JSON.
    overlay = tmp_path / "ro"
    with mounted_tmpfs(overlay, "ro,size=64k") as mounted:
        if not mounted:
            overlay.chmod(stat.S_IRUSR | stat.S_IXUSR)
            if os.geteuid() == 0:
                pytest.skip("root without mount: a read-only folder cannot be made")
        overlay_batch(overlay, clean_reference, "overlay not written")


def test_a_full_overlay_folder_keeps_every_record(
    tmp_path: Path, clean_reference: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    overlay = tmp_path / "full"
    with mounted_tmpfs(overlay, "size=64k") as mounted:
        if mounted:
            (overlay / "filler").write_bytes(b"\0" * (60 << 10))  # room for no PNG
            overlay_batch(overlay, clean_reference, "No space left on device")
            assert sorted(p.name for p in overlay.iterdir()) == ["filler"]  # no half PNGs
            return
    # No mount here: ENOSPC mocked in process.
    from harness import cli

    def full(*args: Any, **kwargs: Any) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Image.Image, "save", full)
    code, stdout = run_in_process(
        cli, ["detect", "--backend", "reference", str(GOOD), "--overlay", str(overlay)]
    )
    assert code == 1
    assert "No space left on device" in json.loads(stdout)["results"][0]["error"]


def test_overlay_onto_a_file_is_refused_before_anything_runs(tmp_path: Path) -> None:
    target = tmp_path / "out.png"
    target.write_bytes(b"x")
    proc = run_cli("detect", "--backend", "reference", str(GOOD), "--overlay", str(target))
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"error: --overlay {target}: not a folder"
    assert proc.stdout == ""


def test_a_closed_or_full_stdout_is_said_in_one_line(tmp_path: Path) -> None:
    # Finding 7: `| head -c 100` and a closed stdout gave tracebacks.
    base = [sys.executable, "-m", "harness", "detect", "--backend", "reference"]
    folder = good_folder(tmp_path, 3)
    piped = subprocess.run(
        f"{' '.join(base)} --jsonl {folder} | head -c 100 > /dev/null; "
        'echo "exit=${PIPESTATUS[0]}" >&2',
        shell=True,
        executable="/bin/bash",
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert "exit=4" in piped.stderr, piped.stderr
    assert "cannot write to stdout" in piped.stderr
    assert "Traceback" not in piped.stderr
    for shell_redirect, words in (("1>&-", "stdout is closed"), ("> /dev/full", "No space left")):
        proc = subprocess.run(
            f"{' '.join(base)} {GOOD} {shell_redirect}",
            shell=True,
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        assert proc.returncode == 4, (shell_redirect, proc.stderr)
        assert words in proc.stderr
        assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("value", ["nan", "-1", "0", "inf"])
def test_a_timeout_that_is_not_a_positive_number_is_refused(value: str) -> None:
    proc = run_cli("detect", str(GOOD), "--timeout", value)
    assert proc.returncode == 2
    assert "--timeout: must be a finite number of seconds > 0" in proc.stderr
    assert proc.stdout == ""
