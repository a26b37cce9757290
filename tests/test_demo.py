"""The demo page (web/index.html), its automation hook window.lineMapsDemo, web/examples/embed.html
and the npm package, in headless Chromium.

One browser serves the whole module: it is launched with Chromium's fake camera playing a .y4m
the test writes (a dark rectangle on white: four known edges), so the webcam source can be
checked against known segments. Other failure cases (camera denied, no WebGL2, a broken shader)
are staged in the page by overriding the browser API or the shader response.
"""

from __future__ import annotations

import io
import json
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from harness import Harness
from harness.browser import fake_camera_args
from harness.reference import DEFAULT_OPTIONS

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parent.parent
WIDTH, HEIGHT = 640, 480
# The dark rectangle covers pixels x0..x1-1, y0..y1-1: its step edges lie half a pixel outside
# the pixel centres, in the detector's convention (pixel centres at integers).
X0, Y0, X1, Y1 = 160, 120, 480, 360
EDGES = [
    ((X0 - 0.5, Y0 - 0.5), (X1 - 0.5, Y0 - 0.5)),  # top
    ((X1 - 0.5, Y0 - 0.5), (X1 - 0.5, Y1 - 0.5)),  # right
    ((X1 - 0.5, Y1 - 0.5), (X0 - 0.5, Y1 - 0.5)),  # bottom
    ((X0 - 0.5, Y1 - 0.5), (X0 - 0.5, Y0 - 0.5)),  # left
]
TOLERANCE = 6.0  # px: endpoint distance of a match (ends of a corner are rounded by the blur)


def known_frame() -> np.ndarray:
    """The fake camera's frame: 8-bit gray, white with the dark rectangle."""
    gray = np.full((HEIGHT, WIDTH), 230, np.uint8)
    gray[Y0:Y1, X0:X1] = 30
    return gray


def write_y4m(path: Path, gray: np.ndarray, frames: int = 2) -> None:
    """A 4:2:0 YUV4MPEG2 file of a gray frame (neutral chroma), as Chromium's fake camera reads."""
    height, width = gray.shape
    chroma = np.full((height // 2) * (width // 2), 128, np.uint8).tobytes()
    with open(path, "wb") as out:
        out.write(f"YUV4MPEG2 W{width} H{height} F30:1 Ip A1:1 C420jpeg\n".encode())
        for _ in range(frames):
            out.write(b"FRAME\n" + gray.tobytes() + chroma + chroma)


def png_bytes(gray: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(gray).convert("RGB").save(buffer, format="PNG")
    return buffer.getvalue()


def endpoint_distance(segment: list[float], edge: tuple) -> float:
    a, b = np.array(segment[0:2]), np.array(segment[2:4])
    p, q = np.array(edge[0]), np.array(edge[1])
    return float(
        np.sqrt(min(np.sum((a - p) ** 2 + (b - q) ** 2), np.sum((a - q) ** 2 + (b - p) ** 2)))
    )


def unmatched_edges(segments: list[list[float]]) -> list[tuple[int, float]]:
    """Known edges without a segment within TOLERANCE, with the best distance found."""
    missing = []
    for i, edge in enumerate(EDGES):
        best = min((endpoint_distance(s, edge) for s in segments), default=float("inf"))
        if best > TOLERANCE:
            missing.append((i, best))
    return missing


class Demo:
    """The demo page in the module's browser, driven through window.lineMapsDemo."""

    def __init__(self, harness: Harness) -> None:
        self.h = harness
        self.page = harness.page

    def run(self, coro: Any) -> Any:
        return self.h.run(coro)

    def js(self, script: str, arg: Any = None) -> Any:
        return self.run(self.page.evaluate(script, arg))

    def open(self, hash_: str = "", *, reload: bool = False) -> None:
        """Loads index.html (with a hash) and waits for the hook's `ready`."""

        async def go() -> None:
            await self.page.goto(self.h.base_url + "index.html" + hash_)
            if reload:  # a hash-only goto stays in the document; a reload reads the hash anew
                await self.page.reload()
            await self.page.wait_for_function("() => window.lineMapsDemo", timeout=30000)
            await self.page.evaluate("() => window.lineMapsDemo.ready")

        self.run(go())

    def result(self) -> dict:
        return self.js("() => window.lineMapsDemo.lastResult")

    def wait_frames(self, more: int = 1, *, source: str | None = None) -> dict:
        """Waits until `more` further frames have been processed (of `source`, if given).

        Only for sources that keep delivering frames (clip, camera): an image is processed once.
        """
        start = self.js("() => window.lineMapsDemo.stats.frames")
        self.run(
            self.page.wait_for_function(
                """([start, more, source]) => {
                    const d = window.lineMapsDemo;
                    return d.stats.frames >= start + more && d.lastResult &&
                        (!source || d.lastResult.source === source);
                }""",
                arg=[start, more, source],
                timeout=60000,
            )
        )
        return self.result()

    def alert(self) -> str:
        return self.js(
            "() => { const a = document.getElementById('alert');"
            " return a.hidden ? '' : a.textContent; }"
        )

    def set_image(self, gray: np.ndarray, name: str = "rectangle.png") -> dict:
        """Opens an image through the page's file picker, as a person would."""
        start = self.js("() => window.lineMapsDemo.stats.frames")
        self.run(
            self.page.set_input_files(
                "#file", files=[{"name": name, "mimeType": "image/png", "buffer": png_bytes(gray)}]
            )
        )
        self.run(
            self.page.wait_for_function(
                "(start) => window.lineMapsDemo.stats.frames > start &&"
                " window.lineMapsDemo.lastResult.source === 'image'",
                arg=start,
                timeout=60000,
            )
        )
        return self.result()

    def stage_shot(self) -> np.ndarray:
        """A screenshot of the view (frame + overlay) scaled back to frame pixels, RGB."""
        png = self.run(self.page.locator("#stage").screenshot())
        result = self.result()
        image = Image.open(io.BytesIO(png)).convert("RGB")
        return np.asarray(image.resize((result["width"], result["height"]), Image.NEAREST))


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Demo]:
    folder = tmp_path_factory.mktemp("camera")
    y4m = folder / "rectangle.y4m"
    write_y4m(y4m, known_frame())
    with Harness(extra_args=fake_camera_args(y4m)) as h:
        page = Demo(h)
        page.open()
        yield page


def coloured(rgb: np.ndarray) -> np.ndarray:
    """Pixels of the overlay's strokes: strongly saturated (the frames here are gray)."""
    rgb = rgb.astype(int)
    return (rgb.max(axis=-1) - rgb.min(axis=-1)) > 80


def test_page_loads_plays_clip_and_finds_lines(demo: Demo) -> None:
    console_before = 0  # the module's browser opened the demo first: all its messages count
    assert demo.h.info.version.startswith("WebGL 2")
    renderer = demo.js("() => window.lineMapsDemo.stats.renderer")
    assert renderer, "the page recorded no WebGL renderer"
    print("renderer:", renderer)
    assert demo.js("() => window.lineMapsDemo.source") == "clip"
    first = demo.result()
    assert (first["width"], first["height"]) == (640, 360)
    t0 = demo.js("() => document.querySelector('#stage video').currentTime")
    later = demo.wait_frames(3, source="clip")
    assert later["count"] > 10, later["count"]
    assert len(later["segments"]) == later["count"]
    assert len(later["segments"][0]) == later["stride"] == len(later["fields"])
    assert later["fields"][:4] == ["x1", "y1", "x2", "y2"]
    assert demo.js("() => document.querySelector('#stage video').currentTime") != t0  # it plays
    stats = demo.js("() => window.lineMapsDemo.stats")
    print(f"demo loop on the clip: {stats['fps']:.1f} FPS, {later['timings']}")
    assert stats["fps"] > 0
    assert demo.alert() == ""
    errors = [m for m in demo.h.console[console_before:] if m.startswith(("error", "pageerror"))]
    assert errors == []


def test_fake_camera_finds_the_known_edges_and_draws_them(demo: Demo) -> None:
    kind = demo.js("() => window.lineMapsDemo.setSource('webcam')")
    assert kind == "webcam"
    demo.wait_frames(1, source="webcam")
    # Pause (the camera too can be frozen): the screenshot then shows the frame of lastResult.
    demo.run(demo.page.click("#pause"))
    demo.run(demo.page.wait_for_function("() => !window.lineMapsDemo.stats.busy"))
    result = demo.result()
    assert (result["width"], result["height"]) == (WIDTH, HEIGHT)
    assert unmatched_edges(result["segments"]) == []
    # The overlay: strokes along every known edge, none in the middle of the rectangle or far
    # outside it.
    shot = coloured(demo.stage_shot())
    for (px, py), (qx, qy) in EDGES:
        for t in np.linspace(0.2, 0.8, 7):
            x, y = round(px + t * (qx - px)), round(py + t * (qy - py))
            assert shot[y - 3 : y + 4, x - 3 : x + 4].any(), f"no overlay near ({x}, {y})"
    assert not shot[Y0 + 30 : Y1 - 30, X0 + 30 : X1 - 30].any()
    assert not shot[: Y0 - 30, :].any()
    label = demo.js("() => document.getElementById('status').textContent")
    assert "Camera" in label
    demo.run(demo.page.click("#pause"))


@pytest.mark.parametrize(
    ("name", "words"),
    [("NotAllowedError", "denied"), ("NotFoundError", "No camera"), ("NotReadableError", "in use")],
)
def test_camera_failure_says_why_and_falls_back_to_the_clip(
    demo: Demo, name: str, words: str
) -> None:
    demo.set_image(known_frame())  # away from the clip, so the fallback has to bring it back
    message = demo.js(
        """async (name) => {
            const media = navigator.mediaDevices;
            const real = media.getUserMedia;
            media.getUserMedia = () => Promise.reject(new DOMException('refused (test)', name));
            try {
                await window.lineMapsDemo.setSource('webcam');
                return null;
            } catch (error) {
                return error.message;
            } finally {
                media.getUserMedia = real;
            }
        }""",
        name,
    )
    assert message is not None
    assert words in message
    assert words in demo.alert()
    assert demo.js("() => window.lineMapsDemo.source") == "clip"
    demo.wait_frames(1, source="clip")


def test_option_from_the_ui_changes_the_result_and_the_hash_restores_it(demo: Demo) -> None:
    before = demo.set_image(known_frame())
    assert unmatched_edges(before["segments"]) == []
    # 320 px and 240 px edges: a minimum length of 300 keeps the two long ones only.
    frames = demo.js("() => window.lineMapsDemo.stats.frames")
    demo.run(demo.page.fill("#opt-minLength", "300"))
    demo.run(demo.page.dispatch_event("#opt-minLength", "change"))
    demo.run(
        demo.page.wait_for_function(
            "(n) => window.lineMapsDemo.options.minLength === 300 &&"
            " window.lineMapsDemo.stats.frames > n",
            arg=frames,
        )
    )
    after = demo.result()
    assert 0 < after["count"] < before["count"]
    assert all(s[4] >= 299 for s in after["segments"])  # length
    url = demo.page.url
    assert "minLength=300" in url
    # The blur select too.
    demo.run(demo.page.select_option("#opt-blur", "0"))
    demo.run(demo.page.wait_for_function("() => window.lineMapsDemo.options.blur === 0"))
    assert "blur=0" in demo.page.url
    # Editing the address in place (hashchange) applies it too.
    demo.js("() => { location.hash = '#minLength=300&blur=0&threshold=60'; }")
    demo.run(demo.page.wait_for_function("() => window.lineMapsDemo.options.threshold === 60"))
    assert demo.js("() => document.getElementById('opt-threshold').value") == "60"
    # A fresh load with that address restores all three.
    demo.open("#" + demo.page.url.split("#", 1)[1], reload=True)
    options = demo.js("() => window.lineMapsDemo.options")
    assert options["minLength"] == 300
    assert options["blur"] == 0
    assert options["threshold"] == 60
    assert demo.js("() => document.getElementById('opt-minLength').value") == "300"
    assert demo.result()["count"] >= 0
    assert demo.alert() == ""
    # Bad values in the address: said, and the defaults used.
    demo.open("#threshold=abc&minLength=1&bogus=2", reload=True)
    alert = demo.alert()
    assert "threshold=abc" in alert
    assert "minLength=1" in alert
    assert "bogus" in alert
    options = demo.js("() => window.lineMapsDemo.options")
    assert options["threshold"] == DEFAULT_OPTIONS["threshold"]
    assert options["minLength"] == DEFAULT_OPTIONS["minLength"]


def test_quadrilaterals_and_parallel_pairs_are_found_drawn_and_kept_in_the_hash(
    demo: Demo,
) -> None:
    demo.open()
    gray = known_frame()
    gray[420:432, 100:540] = 30  # a bar below the rectangle: two parallel edges 12 px apart
    assert "quads" not in demo.set_image(gray)

    def toggle(box: str, key: str) -> dict:
        frames = demo.js("() => window.lineMapsDemo.stats.frames")
        demo.run(demo.page.check(box))
        demo.run(
            demo.page.wait_for_function(
                "([n, key]) => window.lineMapsDemo.stats.frames > n &&"
                " window.lineMapsDemo.lastResult[key] !== undefined",
                arg=[frames, key],
            )
        )
        return demo.result()

    result = toggle("#show-quads", "quads")
    corners = [
        (X0 - 0.5, Y0 - 0.5),
        (X1 - 0.5, Y0 - 0.5),
        (X1 - 0.5, Y1 - 0.5),
        (X0 - 0.5, Y1 - 0.5),
    ]
    assert len(result["quads"]) == 1, result["quads"]  # the bar's ends are too short for a quad
    found = np.array(result["quads"][0]["corners"])
    assert np.abs(found - np.array(corners)).max() < 1.5, found  # clockwise from top-left
    assert "quads=1" in demo.page.url
    shot = demo.stage_shot()
    green = (shot[..., 1] > 200) & (shot[..., 0] < 120)
    assert green[Y0 + 20 : Y1 - 20, X0 - 4 : X0 + 4].sum() > 50, "the quad is drawn in green"
    assert green[Y0 + 20 : Y1 - 20, X0 + 40 : X1 - 40].sum() == 0

    result = toggle("#show-parallel", "parallel")
    segments = result["segments"]
    bar = [
        p
        for p in result["parallel"]
        if np.allclose(sorted(segments[i][1] for i in p["segments"]), [419.5, 431.5], atol=1)
    ]
    assert len(bar) == 1, result["parallel"]
    assert abs(bar[0]["distance"] - 12) < 1
    assert "parallel=1" in demo.page.url
    yellow = (shot := demo.stage_shot())[..., 0] > 200
    yellow &= (shot[..., 1] > 200) & (shot[..., 2] < 80)
    assert yellow[418:434, 120:520].sum() > 100, "the pair is drawn in yellow"

    # The address restores both, and the clip's frames then carry them too.
    demo.open("#quads=1&parallel=1", reload=True)
    assert demo.js("() => document.getElementById('show-quads').checked")
    assert demo.js("() => document.getElementById('show-parallel').checked")
    clip = demo.wait_frames(1, source="clip")
    assert isinstance(clip["quads"], list)
    assert isinstance(clip["parallel"], list)
    demo.open("#quads=2", reload=True)
    assert "quads=2" in demo.alert()
    demo.open()


def test_a_bad_value_in_an_option_field_is_said_and_not_applied(demo: Demo) -> None:
    demo.run(demo.page.fill("#opt-threshold", "5000"))
    demo.run(demo.page.dispatch_event("#opt-threshold", "change"))
    text = demo.js("() => document.getElementById('options-error').textContent")
    assert "threshold" in text
    assert "1442" in text
    assert demo.js("() => document.getElementById('opt-threshold').ariaInvalid") == "true"
    assert demo.js("() => window.lineMapsDemo.options.threshold") == DEFAULT_OPTIONS["threshold"]


def test_export_json_equals_the_last_result_and_png_is_the_view(demo: Demo) -> None:
    demo.set_image(known_frame())

    async def download(button: str) -> Path:
        async with demo.page.expect_download() as info:
            await demo.page.click(button)
        return Path(await (await info.value).path())

    exported = json.loads(demo.run(download("#export-json")).read_bytes())
    last = demo.result()
    assert {key: exported[key] for key in last} == last
    assert exported["options"] == demo.js("() => window.lineMapsDemo.options")
    assert "SwiftShader" in exported["renderer"] or exported["renderer"]
    assert exported["count"] == len(exported["segments"]) > 0
    image = Image.open(demo.run(download("#export-png")))
    assert image.size == (WIDTH, HEIGHT)
    assert coloured(np.asarray(image.convert("RGB"))).sum() > 500  # the strokes are in it


def test_files_that_are_not_images_or_too_large_are_said(demo: Demo) -> None:
    demo.set_image(known_frame())
    # Dropped on the page.
    demo.js(
        """() => {
            const data = new DataTransfer();
            data.items.add(new File(['just words'], 'notes.txt', {type: 'text/plain'}));
            document.getElementById('stage').dispatchEvent(
                new DragEvent('drop', {dataTransfer: data, bubbles: true, cancelable: true}));
        }"""
    )
    assert "“notes.txt” is not an image or a video" in demo.alert()
    assert demo.js("() => window.lineMapsDemo.source") == "image"  # the source stays
    # Chosen in the picker.
    demo.run(demo.page.click("#alert-close"))
    demo.run(
        demo.page.set_input_files(
            "#file", files=[{"name": "list.csv", "mimeType": "text/csv", "buffer": b"1,2\n"}]
        )
    )
    demo.run(demo.page.wait_for_function("() => !document.getElementById('alert').hidden"))
    assert "“list.csv” is not an image or a video" in demo.alert()
    # An image wider than MAX_TEXTURE_SIZE.
    message = demo.js(
        """async () => {
            const max = window.lineMapsDemo.stats.maxTextureSize;
            const canvas = document.createElement('canvas');
            canvas.width = max + 1;
            canvas.height = 2;
            const blob = await new Promise((resolve) => canvas.toBlob(resolve, 'image/png'));
            try {
                await window.lineMapsDemo.setSource('image', URL.createObjectURL(blob));
                return null;
            } catch (error) {
                return error.message;
            }
        }"""
    )
    assert message is not None
    assert "MAX_TEXTURE_SIZE" in message
    assert "larger than this GPU allows" in demo.alert()
    assert demo.js("() => window.lineMapsDemo.source") == "image"


def test_stage_views_draw_from_the_gpu_textures(demo: Demo) -> None:
    demo.set_image(known_frame())
    demo.run(demo.page.uncheck("#show-segments"))
    shots = {}
    for view in ["frame", "luminance", "atoms", "lineSegmentMap", "pyramid"]:
        demo.run(demo.page.select_option("#view", view))
        shots[view] = demo.stage_shot().astype(int)
    assert demo.alert() == ""
    assert "view=pyramid" in demo.page.url
    frame = shots["frame"]
    assert abs(frame[240, 320].mean() - 30) < 12  # the dark rectangle, as it was sent
    assert abs(frame[20, 20].mean() - 230) < 12
    # Atoms: coloured on the edges only.
    atoms = coloured(shots["atoms"])
    assert atoms[Y0 - 2 : Y0 + 2, X0 + 20 : X1 - 20].any(axis=0).mean() > 0.9
    assert not atoms[Y0 + 20 : Y1 - 20, X0 + 20 : X1 - 20].any()
    # The line segment map: some layer holds the rectangle's runs (which one depends on the
    # edge's direction; the bright side is on a run's left).
    demo.run(demo.page.select_option("#view", "lineSegmentMap"))
    for layer in range(16):
        demo.run(demo.page.fill("#layer", str(layer)))
        demo.run(demo.page.dispatch_event("#layer", "change"))
        shot = demo.stage_shot().astype(int)
        lit = coloured(shot)
        if lit.sum() > 200:
            break
    else:
        pytest.fail("no layer of the line segment map shows a run")
    # A run is bright at one end and dark at the other: the lengths count down along it.
    ys, xs = np.nonzero(lit)
    values = shot[ys, xs].sum(axis=1)
    assert values.max() - values.min() > 150
    # The HistoPyramid: the base level marks the segment starts, a few pixels.
    demo.run(demo.page.select_option("#view", "pyramid"))
    demo.run(demo.page.fill("#level", "0"))
    demo.run(demo.page.dispatch_event("#level", "change"))
    starts = coloured(demo.stage_shot()).sum()
    demo.run(demo.page.fill("#level", "4"))
    demo.run(demo.page.dispatch_event("#level", "change"))
    cells = coloured(demo.stage_shot()).sum()
    assert 0 < starts < cells  # a level-4 cell covers 16×16 pixels
    demo.run(demo.page.select_option("#view", "frame"))
    demo.run(demo.page.check("#show-segments"))


def test_context_loss_is_said_and_the_page_recovers(demo: Demo) -> None:
    demo.set_image(known_frame())
    demo.js("() => { document.getElementById('alert').hidden = true; }")
    demo.js(
        "() => { window.__lose = document.getElementById('gl').getContext('webgl2')"
        ".getExtension('WEBGL_lose_context'); window.__lose.loseContext(); }"
    )
    demo.run(demo.page.wait_for_function("() => !document.getElementById('alert').hidden"))
    assert "context was lost" in demo.alert()
    frames = demo.js("() => window.lineMapsDemo.stats.frames")
    demo.js("() => window.__lose.restoreContext()")
    # A new detector on the restored context processes the frame again, and the message goes.
    demo.run(
        demo.page.wait_for_function(
            "(n) => window.lineMapsDemo.stats.frames > n", arg=frames, timeout=60000
        )
    )
    assert demo.alert() == ""
    assert unmatched_edges(demo.result()["segments"]) == []


def test_no_webgl2_and_a_broken_shader_are_said(demo: Demo) -> None:
    async def stage(setup: Any) -> str:
        page = await demo.h.context.new_page()
        try:
            await setup(page)
            await page.goto(demo.h.base_url + "index.html")
            await page.wait_for_function("() => !document.getElementById('alert').hidden")
            ready = await page.evaluate(
                "() => window.lineMapsDemo.ready.then(() => 'resolved', (e) => e.message)"
            )
            assert ready != "resolved"
            return await page.text_content("#alert")
        finally:
            await page.close()

    async def no_webgl2(page: Any) -> None:
        await page.add_init_script(
            """(() => {
                const get = HTMLCanvasElement.prototype.getContext;
                HTMLCanvasElement.prototype.getContext = function (kind, ...rest) {
                    return kind === 'webgl2' ? null : get.call(this, kind, ...rest);
                };
            })()"""
        )

    async def broken_shader(page: Any) -> None:
        await page.route(
            "**/shaders/2-atoms/atoms.frag",
            lambda route: route.fulfill(body="void main() { this is not GLSL; }"),
        )

    text = demo.run(stage(no_webgl2))
    assert "needs WebGL2" in text
    assert "a WebGL2 context" in text  # which feature is missing
    text = demo.run(stage(broken_shader))
    assert "failed to build" in text
    assert "atoms.frag" in text


def test_layout_fits_a_phone_and_every_control_is_labelled(demo: Demo) -> None:
    demo.run(demo.page.set_viewport_size({"width": 360, "height": 740}))
    try:
        overflow = demo.js("() => document.documentElement.scrollWidth")
        assert overflow <= 360
        canvas = demo.js("() => document.getElementById('gl').getBoundingClientRect().width")
        assert canvas <= 360
    finally:
        demo.run(demo.page.set_viewport_size({"width": 1280, "height": 800}))
    unlabelled = demo.js(
        """() => [...document.querySelectorAll('input, select, button')].filter((el) => {
            if (el.tagName === 'BUTTON') return !el.textContent.trim() && !el.ariaLabel;
            return el.labels.length === 0 && !el.ariaLabel;
        }).map((el) => el.id)"""
    )
    assert unlabelled == []
    # Keyboard: Tab reaches the first control, and focus is drawn.
    demo.run(demo.page.focus("#source-clip"))
    demo.run(demo.page.keyboard.press("Tab"))
    focused = demo.js("() => document.activeElement.id")
    assert focused == "source-camera"
    outline = demo.js("() => getComputedStyle(document.activeElement).outlineStyle")
    assert outline != "none"


def test_embed_example_finds_lines(demo: Demo) -> None:
    async def run() -> tuple[int, int]:
        page = await demo.h.context.new_page()
        try:
            await page.goto(demo.h.base_url + "examples/embed.html")
            await page.wait_for_function(
                "() => /^[1-9]\\d* segments/.test(document.getElementById('count').textContent)",
                timeout=60000,
            )
            count = int((await page.text_content("#count")).split()[0])
            # The canvas holds the frame the lines came from (opaque, gray) and the lines over
            # it (saturated colours): never a line over a later frame of the video.
            strokes, opaque, size = await page.evaluate(
                """() => {
                    const c = document.getElementById('view');
                    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
                    let n = 0, opaque = 0;
                    for (let i = 0; i < d.length; i += 4) {
                        opaque += d[i + 3] === 255;
                        const hi = Math.max(d[i], d[i + 1], d[i + 2]);
                        n += hi - Math.min(d[i], d[i + 1], d[i + 2]) > 80;
                    }
                    return [n, opaque, c.width * c.height];
                }"""
            )
            assert opaque == size, "the frame is drawn under the lines"
            return count, strokes
        finally:
            await page.close()

    count, strokes = demo.run(run())
    assert count > 10
    assert strokes > 1000
    script = (ROOT / "web" / "examples" / "embed.html").read_text(encoding="utf-8")
    body = script.split('<script type="module">')[1].split("</script>")[0].strip("\n")
    assert len(body.splitlines()) <= 30


def test_embed_example_says_when_a_frame_fails_and_goes_on(demo: Demo) -> None:
    """A frame that cannot be taken (here: createImageBitmap rejects twice) shows a message
    naming the error, and the next frames are detected again: the page does not stall."""

    async def run() -> tuple[str, str]:
        page = await demo.h.context.new_page()
        try:
            await page.add_init_script(
                """(() => {
                    const real = window.createImageBitmap.bind(window);
                    let failures = 2;
                    window.createImageBitmap = (...args) => failures-- > 0
                        ? Promise.reject(new Error('test: no frame')) : real(...args);
                })()"""
            )
            await page.goto(demo.h.base_url + "examples/embed.html")
            status = "document.getElementById('count').textContent"
            await page.wait_for_function(f"() => {status}.startsWith('Detection failed')")
            failed = await page.text_content("#count")
            await page.wait_for_function(
                f"() => /^[1-9]\\d* segments/.test({status})", timeout=60000
            )
            return failed, await page.text_content("#count")
        finally:
            await page.close()

    failed, recovered = demo.run(run())
    assert failed == "Detection failed: test: no frame"
    assert recovered.endswith(" segments")


@pytest.mark.skipif(shutil.which("npm") is None, reason="npm is not installed")
def test_npm_pack_contains_the_library_and_its_shaders() -> None:
    out = subprocess.run(
        ["npm", "pack", "--dry-run", "--json", "--ignore-scripts"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    ).stdout
    files = {entry["path"] for entry in json.loads(out)[0]["files"]}
    shaders = {
        p.relative_to(ROOT).as_posix() for p in (ROOT / "web" / "shaders").rglob("*") if p.is_file()
    }
    library = {p.relative_to(ROOT).as_posix() for p in (ROOT / "web" / "lib").rglob("*.js")}
    assert shaders <= files
    assert library <= files
    assert {"package.json", "README.md", "LICENSE"} <= files
    assert not {f for f in files if f.startswith(("tests/", "harness/", "web/assets/"))}
    assert "web/demo.js" not in files
    package = json.loads((ROOT / "package.json").read_text(encoding="utf-8"))
    for target in package["exports"].values():
        path = target.removeprefix("./")
        if "*" in path:
            assert any(f.startswith(path.split("*")[0]) for f in files), target
        else:
            assert path in files, target
    # Every module the library imports (relative to the importing module) is in the package.
    for module in library:
        text = (ROOT / module).read_text(encoding="utf-8")
        for name in {line.split("'")[1] for line in text.splitlines() if " from '." in line}:
            path = ((ROOT / module).parent / name).resolve().relative_to(ROOT).as_posix()
            assert path in files, (module, name)


def test_the_playing_clip_is_off_the_page_and_back_when_the_browser_pauses_it(
    demo: Demo,
) -> None:
    video = "document.querySelector('#stage video')"
    demo.js("() => window.lineMapsDemo.setSource('clip')")
    demo.wait_frames(2, source="clip")
    # Off the page (nothing for the browser to convert and composite), still playing and detected.
    assert demo.js(f"() => getComputedStyle({video}).display") == "none"
    t0 = demo.js(f"() => {video}.currentTime")
    demo.wait_frames(2, source="clip")
    assert demo.js(f"() => {video}.currentTime") != t0
    # A browser that pauses a video nobody sees (iOS Safari): it is put back and plays on.
    demo.js(f"() => {video}.pause()")
    demo.run(
        demo.page.wait_for_function(
            f"() => !{video}.paused && getComputedStyle({video}).display !== 'none'",
            timeout=10000,
        )
    )
    demo.wait_frames(2, source="clip")
    assert demo.js("() => window.lineMapsDemo.stats.paused") is False
    assert demo.js("() => document.getElementById('pause').getAttribute('aria-pressed')") == "false"


def test_pause_single_step_and_per_pass_profile(demo: Demo) -> None:
    demo.js("() => window.lineMapsDemo.setSource('clip')")
    demo.run(demo.page.click("#pause"))
    assert demo.js("() => document.querySelector('#stage video').paused")
    assert demo.js("() => document.getElementById('pause').getAttribute('aria-pressed')") == "true"
    demo.run(demo.page.wait_for_function("() => !window.lineMapsDemo.stats.busy"))
    demo.run(demo.page.wait_for_timeout(300))
    frames = demo.js("() => window.lineMapsDemo.stats.frames")
    t0 = demo.js("() => document.querySelector('#stage video').currentTime")
    demo.run(demo.page.wait_for_timeout(500))
    assert demo.js("() => window.lineMapsDemo.stats.frames") == frames  # paused: no detection
    demo.run(demo.page.click("#step"))
    demo.run(
        demo.page.wait_for_function(
            "(n) => window.lineMapsDemo.stats.frames > n", arg=frames, timeout=30000
        )
    )
    t1 = demo.js("() => document.querySelector('#stage video').currentTime")
    assert abs((t1 - t0) - 1 / 30) < 0.01
    # Per-pass milliseconds: detect(source, {profile: true}) on the paused frame.
    demo.run(demo.page.check("#profile"))
    demo.run(
        demo.page.wait_for_function(
            "() => document.querySelectorAll('#profile-table tbody tr').length > 5"
        )
    )
    passes = demo.js(
        "() => [...document.querySelectorAll('#profile-table tbody td:first-child')]"
        ".map((td) => td.textContent)"
    )
    assert {"atoms", "scan.step", "linelist", "total"} <= set(passes)
    assert "profiled" in demo.js("() => document.getElementById('stat-ms').textContent")
    demo.run(demo.page.uncheck("#profile"))
    demo.run(demo.page.click("#pause"))
    assert not demo.js("() => document.querySelector('#stage video').paused")


def test_both_clip_encodings_decode(demo: Demo) -> None:
    """The WebM (VP9) plays in Chromium; the MP4 (H.264) fallback wherever H.264 is built in."""
    sizes = {p.name: p.stat().st_size for p in (ROOT / "web" / "assets").glob("clip.*")}
    assert set(sizes) == {"clip.webm", "clip.mp4"}
    assert all(size < 2_000_000 for size in sizes.values())
    decoded = demo.js(
        """async () => {
            const out = {};
            for (const [name, type] of [['clip.webm', 'video/webm; codecs="vp9"'],
                                        ['clip.mp4', 'video/mp4; codecs="avc1.4d401e"']]) {
                const video = document.createElement('video');
                if (!video.canPlayType(type)) { out[name] = 'unsupported'; continue; }
                video.muted = true;
                video.src = `assets/${name}`;
                out[name] = await new Promise((resolve) => {
                    video.onloadeddata = () => resolve(`${video.videoWidth}x${video.videoHeight}`);
                    video.onerror = () => resolve(`error ${video.error && video.error.code}`);
                });
            }
            return out;
        }"""
    )
    assert decoded["clip.webm"] == "640x360"
    assert decoded["clip.mp4"] in ("640x360", "unsupported")
    print("clip decoding:", decoded)


def test_camera_picker_and_front_back_switch_with_several_cameras(demo: Demo) -> None:
    # Chromium's fake camera is one device: a second one is added to enumerateDevices, and the
    # constraints the page asks for are recorded (then passed on without the device id).
    demo.js(
        """() => {
            const media = navigator.mediaDevices;
            const gum = media.getUserMedia.bind(media);
            const list = media.enumerateDevices.bind(media);
            window.__asked = [];
            media.getUserMedia = (constraints) => {
                window.__asked.push(JSON.parse(JSON.stringify(constraints)));
                const video = { ...constraints.video };
                delete video.deviceId;
                return gum({ ...constraints, video });
            };
            media.enumerateDevices = async () => [...await list(),
                { kind: 'videoinput', deviceId: 'second', label: 'Back camera', groupId: 'g' }];
        }"""
    )
    try:
        assert demo.js("() => window.lineMapsDemo.setSource('webcam')") == "webcam"
        demo.run(demo.page.wait_for_function("() => !document.getElementById('camera-row').hidden"))
        asked = demo.js("() => window.__asked")
        assert asked[-1]["video"]["width"] == {"ideal": 1280}
        assert asked[-1]["video"]["height"] == {"ideal": 720}
        assert asked[-1]["video"]["facingMode"] == {"ideal": "environment"}
        labels = demo.js(
            "() => [...document.getElementById('camera-select').options].map((o) => o.text)"
        )
        assert labels[-1] == "Back camera"
        assert len(labels) == 2
        demo.run(demo.page.select_option("#camera-select", "second"))
        demo.run(demo.page.wait_for_function("() => window.__asked.length >= 2"))
        assert demo.js("() => window.__asked.at(-1).video.deviceId") == {"exact": "second"}
        demo.run(demo.page.click("#camera-facing"))
        demo.run(demo.page.wait_for_function("() => window.__asked.length >= 3"))
        assert demo.js("() => window.__asked.at(-1).video.facingMode") == {"ideal": "user"}
        demo.wait_frames(1, source="webcam")
    finally:
        demo.open()  # the real mediaDevices again


def test_a_video_file_from_the_picker_is_played_and_detected(demo: Demo) -> None:
    clip = (ROOT / "web" / "assets" / "clip.webm").read_bytes()
    demo.run(
        demo.page.set_input_files(
            "#file", files=[{"name": "holiday.webm", "mimeType": "video/webm", "buffer": clip}]
        )
    )
    demo.run(
        demo.page.wait_for_function("() => window.lineMapsDemo.source === 'video'", timeout=30000)
    )
    result = demo.wait_frames(2, source="video")
    assert result["count"] > 10
    assert "holiday.webm" in demo.js("() => document.getElementById('status').textContent")
    demo.js("() => window.lineMapsDemo.setSource('clip')")


def test_option_controls_come_from_the_schema(demo: Demo) -> None:
    """One control per detector option of web/lib/options.schema.json, with its label, its
    help text and default, and (for numbers) its limits."""
    from harness import options as schema

    controls = demo.js(
        """() => [...document.querySelectorAll('#options [id^="opt-"]')]
            .filter((el) => !el.id.endsWith('-help'))
            .map((el) => ({ key: el.name, label: el.labels[0].textContent, min: el.min,
              max: el.max, step: el.step, tag: el.tagName,
              help: document.getElementById(`${el.id}-help`).textContent }))"""
    )
    specs = schema.specs("detector")
    assert [c["key"] for c in controls] == list(specs)
    for control in controls:
        spec = specs[control["key"]]
        assert control["label"] == spec["label"]
        assert spec["help"][1:] in control["help"]
        assert f"Default {schema.as_js(spec['default'])}." in control["help"]
        if "choices" in spec:
            assert control["tag"] == "SELECT"
        else:
            assert (control["min"], control["max"]) == (
                schema.as_js(spec["min"]),
                schema.as_js(spec["max"]),
            )
            assert control["step"] == ("1" if spec["type"] == "integer" else "any")


def test_markers_mode_decodes_draws_and_keeps_the_dictionary_in_the_hash(demo: Demo) -> None:
    from harness.markers_scenes import marker_scene, match_truth

    demo.open("#dictionary=5X5_100", reload=True)
    assert demo.js("() => document.getElementById('marker-dictionary').value") == "5X5_100"
    options = demo.js(
        "() => [...document.getElementById('marker-dictionary').options].map((o) => o.value)"
    )
    assert "APRILTAG_36h11" in options
    assert "ARUCO_MIP_36h12" in options
    scene = marker_scene(
        np.random.default_rng([3, 22]), "5X5_100", count=3, sides=(80.0, 160.0), tilts=(0, 40)
    )
    assert "markers" not in demo.set_image(scene.image, "markers.png")
    frames = demo.js("() => window.lineMapsDemo.stats.frames")
    demo.run(demo.page.check("#show-markers"))
    demo.run(
        demo.page.wait_for_function(
            "(n) => window.lineMapsDemo.stats.frames > n && window.lineMapsDemo.lastResult.markers",
            arg=frames,
        )
    )
    got = demo.result()["markers"]
    ids = np.array([m["id"] for m in got])
    corners = np.array([m["corners"] for m in got]).reshape(-1, 4, 2)
    found, false = match_truth(scene.markers, ids, corners)
    assert false == []
    assert all(k is not None for k in found), (ids, [m.id for m in scene.markers])
    assert all(len(m["rotation"]) == 9 for m in got)  # a pose from the guessed camera
    assert "markers=1" in demo.page.url
    assert "dictionary=5X5_100" in demo.page.url
    shot = demo.stage_shot()
    pink = (shot[..., 0] > 200) & (shot[..., 2] > 150) & (shot[..., 1] < 120)
    for m in scene.markers:
        x, y = np.round(m.corners.mean(axis=0)).astype(int)
        r = int(m.side * 0.8)
        assert pink[y - r : y + r, x - r : x + r].sum() > 50, f"marker {m.id} is outlined"
    demo.open()


# ------------------------------------------------------------------ issue 20, finding 7


def test_a_good_source_clears_a_stale_alert(demo: Demo) -> None:
    with pytest.raises(Exception, match="could not be decoded"):
        demo.js("() => window.lineMapsDemo.setSource('image', 'data:image/png;base64,AAAA')")
    assert "could not be decoded" in demo.alert()
    demo.js("() => window.lineMapsDemo.setSource('clip')")
    assert demo.alert() == ""


def test_set_source_while_the_context_is_lost_settles(demo: Demo) -> None:
    demo.open()
    demo.js(
        "() => { window.__lose = document.getElementById('gl').getContext('webgl2')"
        ".getExtension('WEBGL_lose_context'); window.__lose.loseContext(); }"
    )
    demo.run(demo.page.wait_for_function("() => !document.getElementById('alert').hidden"))
    # It was pending for as long as the context was away; now it says why, at once.
    settled = demo.js(
        """() => Promise.race([
            window.lineMapsDemo.setSource('clip').then(() => 'resolved', (e) => e.message),
            new Promise((r) => setTimeout(() => r('still pending after 10 s'), 10000)),
        ])"""
    )
    assert "context is lost" in settled
    frames = demo.js("() => window.lineMapsDemo.stats.frames")
    demo.js("() => window.__lose.restoreContext()")
    demo.run(
        demo.page.wait_for_function(
            "(n) => window.lineMapsDemo.stats.frames > n", arg=frames, timeout=60000
        )
    )
    assert demo.result()["source"] == "clip"


def test_angle_bins_change_in_the_segment_map_view_logs_no_webgl_errors(demo: Demo) -> None:
    demo.open("#view=lineSegmentMap&layer=3")
    demo.wait_frames(2, source="clip")
    demo.h.console.clear()
    for bins in ("32", "8", "16"):
        frames = demo.js("() => window.lineMapsDemo.stats.frames")
        demo.run(demo.page.fill("#opt-angleBins", bins))
        demo.run(demo.page.dispatch_event("#opt-angleBins", "change"))
        demo.run(
            demo.page.wait_for_function(
                "([n, bins]) => window.lineMapsDemo.options.angleBins === bins &&"
                " window.lineMapsDemo.stats.frames > n + 3",
                arg=[frames, int(bins)],
                timeout=60000,
            )
        )
    gl_errors = [line for line in demo.h.console if "GL_" in line or "WebGL" in line]
    assert gl_errors == [], gl_errors[:5]
    assert demo.alert() == ""
