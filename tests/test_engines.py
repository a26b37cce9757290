"""Every engine as the harness and the CLI drive it: the JSON shape, the renderer that really
renders, missing engines, and the private X display that leaves nothing behind."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from harness import AsyncHarness, Harness, HarnessError
from harness.display import Xvfb, process_tree

from .conftest import PHOTOS, ROOT, run_cli

browser = pytest.mark.browser


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has exited


def _all_pids(pids: dict[str, list[int]]) -> list[int]:
    return sorted({pid for group in pids.values() for pid in group})


@browser
@pytest.mark.parametrize("browser_name", ["firefox", "webkit"])
def test_detect_prints_the_same_json_shape_in_every_engine(browser_name: str) -> None:
    image = str(PHOTOS / "box.png")
    chromium = run_cli("detect", image)
    other = run_cli("detect", image, "--browser", browser_name)
    assert chromium.returncode == 0, chromium.stderr
    assert other.returncode == 0, other.stderr
    want, got = json.loads(chromium.stdout), json.loads(other.stdout)
    assert sorted(got) == sorted(want)
    assert sorted(got["results"][0]) == sorted(want["results"][0])
    assert got["browser"]["name"] == browser_name
    assert got["browser"]["version"][0].isdigit()
    assert want["browser"]["name"] == "chromium"
    assert got["webgl"].startswith("WebGL 2")
    # the same line list: counts equal (the float tolerance is the matrix tests' business)
    assert len(got["results"][0]["segments"]) == len(want["results"][0]["segments"]) > 50


@pytest.mark.parametrize(
    ("variable", "browser_name", "line"),
    [
        ("LINEMAPS_FIREFOX", "firefox", "apt-get install firefox-esr"),
        ("LINEMAPS_WEBKIT_DRIVER", "webkit", "apt-get install webkit2gtk-driver"),
    ],
)
def test_a_missing_engine_exits_2_with_the_install_line(
    tmp_path: Path, variable: str, browser_name: str, line: str
) -> None:
    proc = run_cli(
        "detect", str(PHOTOS / "box.png"), "--browser", browser_name,
        env={variable: str(tmp_path / "nope")},
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert line in proc.stderr
    assert proc.stdout == ""


def test_a_renderer_the_engine_lacks_is_a_usage_error() -> None:
    proc = run_cli("detect", str(PHOTOS / "box.png"), "--browser", "firefox", "--renderer",
                   "swiftshader")  # fmt: skip
    assert proc.returncode == 2
    assert "firefox has no renderer 'swiftshader'" in proc.stderr
    with pytest.raises(HarnessError, match="unknown browser 'opera'"):
        Harness(browser="opera")


@browser
async def test_chromium_falling_back_to_swiftshader_is_an_error() -> None:
    # Chromium given --use-angle=gl without an X display renders with SwiftShader, silently:
    # the harness checks the renderer string, not the flag.
    harness = AsyncHarness(browser="chromium", renderer="llvmpipe", display=False)
    with pytest.raises(HarnessError, match=r"asked for llvmpipe, but WebGL renders with .*Swift"):
        async with harness:
            pass


@browser
def test_chromium_llvmpipe_renders_with_mesa_through_its_own_display() -> None:
    env_display = os.environ.pop("DISPLAY", None)
    try:
        with Harness(browser="chromium", renderer="llvmpipe") as h:
            assert "llvmpipe" in h.info.renderer_string
            xvfb = h._async.xvfb
            assert xvfb is not None
            assert xvfb.process is not None
            xvfb_pid = xvfb.process.pid
            pids = _all_pids(h.pids())
            assert len(h.pids()["gpu"]) == 1, "Chromium renders WebGL in its GPU process"
        assert not _alive(xvfb_pid), "the harness's Xvfb was left running"
        assert [p for p in pids if _alive(p)] == [], "a browser process was left running"
    finally:
        if env_display is not None:
            os.environ["DISPLAY"] = env_display


def test_xvfb_picks_a_free_display_and_stops() -> None:
    with Xvfb() as one, Xvfb() as two:
        assert one.name != two.name
        assert Path(f"/tmp/.X11-unix/X{one.name[1:]}").exists()
        pids = [one.process.pid, two.process.pid]  # type: ignore[union-attr]
    assert not any(_alive(pid) for pid in pids)


# A child that starts a harness, prints its processes and waits: the parent interrupts it.
# It takes Python's own SIGINT handler first: started from a background job of a shell without
# job control (a CI runner's, `cmd &` in a script) it inherits SIGINT ignored, and Python then
# keeps it ignored, so Ctrl-C would never reach the harness.
CHILD = """
import json, signal, sys, time
signal.signal(signal.SIGINT, signal.default_int_handler)
from harness import Harness
with Harness(browser=sys.argv[1]) as h:
    pids = h.pids()
    pids["xvfb"] = [h._async.xvfb.process.pid]
    print(json.dumps(pids), flush=True)
    time.sleep(120)
"""


@browser
@pytest.mark.parametrize("browser_name", ["firefox", "webkit"])
@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGKILL], ids=["ctrl-c", "kill-9"])
def test_interrupted_harness_leaves_no_process(
    browser_name: str, how: signal.Signals, tmp_path: Path
) -> None:
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    # The child's stderr goes to a file, not a pipe: nobody reads a pipe while the child shuts
    # down, and a browser that logs more than the pipe holds (64 KiB) would block it there.
    log = tmp_path / "child.log"
    with log.open("w") as stderr:
        child = subprocess.Popen(
            [sys.executable, "-c", CHILD, browser_name], cwd=ROOT, env=env,
            stdout=subprocess.PIPE, stderr=stderr, text=True,
        )  # fmt: skip
    try:
        assert child.stdout is not None
        line = child.stdout.readline()
        assert line, log.read_text()
        pids = json.loads(line)
        everything = _all_pids(pids)
        assert pids["browser"]
        assert pids["xvfb"]
        child.send_signal(how)
        try:
            child.wait(60)
        except subprocess.TimeoutExpired:
            tail = log.read_text()[-2000:]
            pytest.fail(f"the child did not exit within 60 s of {how.name}: {tail}")
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and any(_alive(p) for p in everything):
            time.sleep(0.2)
        left = [p for p in everything if _alive(p)]
        assert left == [], f"left running after {how.name}: {left}"
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()


@browser
@pytest.mark.parametrize("browser_name", ["firefox", "webkit"])
def test_start_after_close_is_a_fresh_browser(browser_name: str) -> None:
    h = AsyncHarness(browser=browser_name)

    async def twice() -> list[int]:
        roots = []
        for _ in range(2):
            await h.start()
            try:
                assert await h.evaluate("(x) => x + 1", 41) == 42
                roots.append(h.pids()["browser"][0])
            finally:
                await h.close()
        return roots

    import asyncio

    first, second = asyncio.run(twice())
    assert first != second
    assert not _alive(first)
    assert not _alive(second)
    assert process_tree(second) == []


def test_the_per_engine_block_is_spliced_into_the_report_alone() -> None:
    from harness.bench_engines import (
        ENGINES_BEGIN,
        ENGINES_END,
        EngineSpeed,
        engines_section,
        splice_engines,
    )

    row = EngineSpeed("webkit", "WebKitGTK/2.50.6", "Apple GPU", 640, 480, 9.0, 10.0, 8.0, 30,
                      5, True, {"angle": 1e-4})  # fmt: skip
    block = "\n".join(engines_section([row], [], "Measured now.", busy=True))
    assert "| webkit | 640×480 | 9.0 | 10.0 | 8.0 | 1.00× | 30 | 5 |" in block
    assert "angle ≤ 1.0e-04" in block
    assert "busy" in block
    old = "# Benchmarks\n\nintro\n\n## Reproduce\n\nsteps\n"
    once = splice_engines(old, block)
    assert once.index(ENGINES_BEGIN) < once.index("## Reproduce")
    again = splice_engines(once, block.replace("9.0", "7.0"))
    assert again.count(ENGINES_BEGIN) == again.count(ENGINES_END) == 1
    assert "| 7.0 |" in again
    assert again.startswith("# Benchmarks\n\nintro\n")
    assert again.endswith("steps\n")
