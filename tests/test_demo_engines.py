"""The demo page in every engine of the matrix, through the harness's engine-neutral page
interface (goto, evaluate, wait_for): a representative subset of tests/test_demo.py, which
drives Chromium alone through Playwright's own page API (file picker, clicks, screenshots).

Each test borrows the engine's session browser and puts harness.html back afterwards.
"""

from __future__ import annotations

import base64
import io
from collections.abc import Iterator

import numpy as np
import pytest
from PIL import Image

from harness import Harness
from harness import reference as ref

from .test_demo import EDGES, HEIGHT, WIDTH, known_frame, unmatched_edges

pytestmark = [pytest.mark.browser, pytest.mark.engines]

READY = "() => window.lineMapsDemo && window.lineMapsDemo.ready.then(() => true)"


@pytest.fixture
def demo(harness: Harness) -> Iterator[Harness]:
    """The engine's browser on the demo page; harness.html again afterwards."""
    start = len(harness.console)
    harness.goto("index.html")
    harness.wait_for(READY)
    try:
        yield harness
        errors = [m for m in harness.console[start:] if m.startswith(("error", "pageerror"))]
        assert errors == [], f"the demo page logged errors in {harness.info.browser}"
    finally:
        harness.open("harness.html")


def frames_after(h: Harness, start: int, source: str) -> dict:
    return h.wait_for(
        """([start, source]) => {
            const d = window.lineMapsDemo;
            return d.stats.frames > start && d.lastResult && d.lastResult.source === source
                && d.lastResult;
        }""",
        [start, source],
    )


def test_demo_plays_the_clip_and_finds_lines(demo: Harness) -> None:
    assert demo.evaluate("() => window.lineMapsDemo.source") == "clip"
    assert demo.evaluate("() => window.lineMapsDemo.stats.renderer"), "no WebGL renderer shown"
    frames = demo.evaluate("() => window.lineMapsDemo.stats.frames")
    t0 = demo.evaluate("() => document.querySelector('#stage video').currentTime")
    result = frames_after(demo, frames + 2, "clip")
    assert (result["width"], result["height"]) == (640, 360)
    assert result["count"] > 10
    assert len(result["segments"]) == result["count"]
    assert result["fields"] == list(ref.FIELDS)
    # It plays (WebKitGTK may read 0 for a while after the clip loops: poll, don't sample).
    demo.wait_for("(t0) => document.querySelector('#stage video').currentTime !== t0", t0, 30)
    assert demo.evaluate("() => document.getElementById('alert').hidden")


def test_demo_image_gives_the_harness_line_list(demo: Harness) -> None:
    gray = known_frame()
    buffer = io.BytesIO()
    Image.fromarray(gray).convert("RGB").save(buffer, format="PNG")
    url = "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")
    frames = demo.evaluate("() => window.lineMapsDemo.stats.frames")
    demo.evaluate("(url) => window.lineMapsDemo.setSource('image', url, 'rectangle.png')", url)
    result = frames_after(demo, frames, "image")
    assert (result["width"], result["height"]) == (WIDTH, HEIGHT)
    assert len(EDGES) == 4
    assert unmatched_edges(result["segments"]) == []
    # The page's line list is the harness's, to the bit: the same library, the same frame.
    shown = np.array(result["segments"], np.float32).reshape(-1, len(ref.FIELDS))
    stat = demo.evaluate("() => document.getElementById('stat-kernel').textContent")
    demo.open("harness.html")
    direct = demo.detect(np.repeat(gray[:, :, None], 3, axis=2))
    np.testing.assert_array_equal(shown, direct.segments)
    # …and the kernel and threshold the frame took, shown on the page too.
    assert (result["kernel"], result["threshold"]) == (direct.kernel, direct.threshold)
    assert stat == f"{direct.kernel}×{direct.kernel}, threshold {direct.threshold:g}"
    demo.goto("index.html")
    demo.wait_for(READY)


def test_demo_reads_its_options_from_the_address(demo: Harness) -> None:
    # A query string makes it a new document (a hash alone would stay in the loaded one).
    demo.goto("index.html?fresh#minLength=300&blur=0&threshold=abc")
    demo.wait_for(READY)
    options = demo.evaluate("() => window.lineMapsDemo.options")
    assert options["minLength"] == 300
    assert options["blur"] == 0
    assert options["threshold"] == ref.DEFAULT_OPTIONS["threshold"], "a bad value is dropped"
    alert = demo.evaluate("() => document.getElementById('alert').textContent")
    assert "threshold=abc" in alert
    frames = demo.evaluate("() => window.lineMapsDemo.stats.frames")
    result = frames_after(demo, frames, "clip")
    lengths = np.array(result["segments"], np.float64).reshape(-1, len(ref.FIELDS))[:, 4]
    assert (lengths >= 300 - 1e-3).all()
