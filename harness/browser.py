"""Drives a real browser engine — Chromium, Firefox or WebKitGTK — from Python.

One browser serves many images: :class:`AsyncHarness` starts the aiohttp app of ``server.py`` on
a free loopback port, launches the engine (see :mod:`harness.engines`: Playwright for Chromium,
WebDriver BiDi for Firefox, W3C WebDriver for WebKitGTK) with a fresh temporary profile, starts
a private Xvfb when the engine needs an X display and none is set, opens a page of ``web/``,
waits for its ready signal, checks that a real WebGL2 context exists and that it renders with
the renderer asked for, and records the renderer. Images go in as raw bytes that the page
fetches from the harness's server, results come out as base64 of typed arrays
(``numpy.frombuffer``). Everything it started — browser, driver, Xvfb, server, profile
directory — is cleaned up on errors, timeouts and Ctrl-C.

:class:`Harness` is the same thing for synchronous code: it runs the async harness on an event
loop in a background thread, so it also works where a loop is already running (Jupyter).
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import itertools
import math
import os
import threading
import time
from collections.abc import Callable, Coroutine
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from aiohttp import web

from . import engines, server
from .display import DisplayError, Xvfb, reap
from .engines import EngineError, EngineNotFoundError, PageError
from .markers_decode import Markers
from .primitives import Parallels, Quads
from .result import Detection

T = TypeVar("T")

DEFAULT_PAGE = "harness.html"
LAUNCH_TIMEOUT = 60.0  # s: at least this long for the browser (and its driver) to start
INSTALL_HINT = (
    "install it with `apt-get install chromium` (Debian/Ubuntu), or point --chromium / "
    "LINEMAPS_CHROMIUM at a Chromium or Chrome binary"
)


def fake_camera_args(video: str | os.PathLike[str], *, allow: bool = True) -> list[str]:
    """Chromium flags for a fake camera that plays ``video`` (a .y4m or .mjpeg file) in a loop.

    With ``allow`` the camera permission prompt is answered yes, as a person would; without it
    the page's ``getUserMedia`` fails as when the camera is denied.
    """
    args = [
        "--use-fake-device-for-media-stream",
        f"--use-file-for-fake-video-capture={Path(video).resolve()}",
    ]
    return [*args, "--use-fake-ui-for-media-stream"] if allow else args


class HarnessError(RuntimeError):
    """The browser side failed: no WebGL2, a page error, a time-out.

    Every error the harness's API raises is one of these (never a raw Playwright or engine
    error): the subclasses below say which failures a restart can cure.
    """


class EngineMissingError(HarnessError):
    """The browser engine, its driver or the X server it needs is not installed."""


class ChromiumNotFoundError(EngineMissingError):
    """No Chromium binary could be found."""


class HarnessClosedError(HarnessError):
    """The harness was used before ``start()`` or after ``close()``."""


class BrowserStartError(HarnessError):
    """The browser or its page could not be started (or restarted after a crash)."""


class BrowserCrashedError(HarnessError):
    """The browser, its page or its driver died (or stopped answering) during a call.

    A restart (``close()`` then ``start()``) gives a working harness again.
    """


class ContextLostError(HarnessError):
    """The page's WebGL context was lost (GPU process crash, driver reset, ``WEBGL_lose_context``).

    The page throws its ``ContextLostError`` instead of returning empty results; a restart gives
    a fresh context.
    """


def find_chromium(explicit: str | os.PathLike[str] | None = None) -> Path:
    """The Chromium executable: ``explicit``, else $LINEMAPS_CHROMIUM, else the system's.

    Debian's ``/usr/bin/chromium`` is a wrapper script; the real binary is
    ``/usr/lib/chromium/chromium``, which Playwright can drive directly.
    """
    try:
        return engines.executable_for("chromium", explicit)
    except EngineNotFoundError as error:
        raise ChromiumNotFoundError(f"{error}; or point --chromium at a Chrome binary") from None


def encode(array: np.ndarray) -> str:
    """Base64 of an array's raw bytes (C order)."""
    return base64.b64encode(np.ascontiguousarray(array).tobytes()).decode("ascii")


def decode(b64: str, dtype: np.dtype | type) -> np.ndarray:
    """The inverse of :func:`encode` for a flat array of ``dtype``."""
    return np.frombuffer(base64.b64decode(b64), dtype=dtype)


@dataclass
class BrowserInfo:
    """What rendered: recorded with every run (and in every golden file).

    ``chromium`` is the browser's product string (``HeadlessChrome/156.…``, ``Firefox/153.9.0``,
    ``WebKitGTK/2.50.6``), the name kept from when Chromium was the only engine.
    """

    chromium: str
    renderer: str
    unmasked_renderer: str | None
    vendor: str
    version: str
    max_texture_size: int
    user_agent: str
    raw: dict[str, Any] = field(default_factory=dict, repr=False)
    browser: str = "chromium"
    browser_version: str = ""
    rasteriser: str | None = None

    @property
    def renderer_string(self) -> str:
        """The most specific renderer name (the unmasked one names the WebGL implementation)."""
        return self.unmasked_renderer or self.renderer

    @property
    def product(self) -> str:
        return self.chromium

    def browser_json(self) -> dict[str, str]:
        """``{"name", "version"}`` as the CLI's JSON reports the engine."""
        return {"name": self.browser, "version": self.browser_version}


def to_rgba(image: np.ndarray) -> np.ndarray:
    """An HxW, HxWx3 or HxWx4 uint8 array as contiguous HxWx4 RGBA."""
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise TypeError(f"image must be uint8, got {image.dtype}")
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise ValueError(f"image must be HxW, HxWx3 or HxWx4, got shape {image.shape}")
    if image.shape[2] == 3:
        alpha = np.full((*image.shape[:2], 1), 255, np.uint8)
        image = np.concatenate([image, alpha], axis=2)
    return np.ascontiguousarray(image)


# What each renderer's WebGL renderer string must contain: the flag alone proves nothing
# (Chromium without a display silently falls back from llvmpipe to SwiftShader).
RENDERER_MARK = {"swiftshader": "swiftshader", "llvmpipe": "llvmpipe"}
# WebKit reports "Apple GPU" whatever renders; the Mesa driver its web process loaded tells.
MESA_SOFTWARE_DRIVERS = ("swrast_dri.so", "libgallium", "llvmpipe")


class AsyncHarness:
    """One browser engine with one page of ``web/``; use ``async with``.

    ``browser`` is ``"chromium"`` (default), ``"firefox"`` or ``"webkit"``; ``renderer`` is
    ``"swiftshader"`` (Chromium's default) or ``"llvmpipe"``, or None for the engine's default.
    ``display`` is an X display (``":3"``) for the engines that need one; by default
    ``$DISPLAY``, else a private Xvfb the harness starts and stops; ``False``: none at all
    (to see what an engine does without one).
    """

    def __init__(
        self,
        *,
        browser: str = "chromium",
        renderer: str | None = None,
        chromium: str | os.PathLike[str] | None = None,
        executable: str | os.PathLike[str] | None = None,
        display: str | bool | None = None,
        root: Path | None = None,
        page: str = DEFAULT_PAGE,
        ready_timeout: float = 30.0,
        call_timeout: float = 300.0,
        extra_args: list[str] | None = None,
        restart_on_crash: bool = True,
    ) -> None:
        try:
            self.renderer = engines.check_choice(browser, renderer)
        except ValueError as error:
            raise HarnessError(str(error)) from None
        self.browser = browser
        if browser == "chromium":
            self.executable = find_chromium(executable or chromium)
        else:
            try:
                self.executable = engines.executable_for(browser, executable)
            except EngineNotFoundError as error:
                raise EngineMissingError(str(error)) from None
            if extra_args:
                raise HarnessError(f"extra_args are Chromium flags; {browser} takes none")
        self.needs_display = browser != "chromium" or self.renderer == "llvmpipe"
        if display is False:
            self.needs_display = False
        self.display = (display if isinstance(display, str) else None) or os.environ.get("DISPLAY")
        if self.needs_display and not self.display:
            try:
                from .display import find_xvfb

                find_xvfb()
            except DisplayError as error:
                raise EngineMissingError(f"{browser} needs an X display: {error}") from None
        self.root = root
        self.page_path = page
        self.ready_timeout = ready_timeout
        self.call_timeout = call_timeout
        self.extra_args = list(extra_args or [])
        self.restart_on_crash = restart_on_crash
        #: One line per restart after a crash or a lost context (the CLI prints them).
        self.restarts: list[str] = []
        self.info: BrowserInfo | None = None
        self.console: list[str] = []
        self.base_url: str | None = None
        self.driver: engines.EnginePage | None = None
        self.xvfb: Xvfb | None = None
        self._runner: web.AppRunner | None = None
        self._blobs: dict[str, bytes] = {}
        self._blob_ids = itertools.count()

    async def __aenter__(self) -> AsyncHarness:
        try:
            await self.start()
        except BaseException:
            await self.close()
            raise
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    @property
    def profile_dir(self) -> Path | None:
        """The engine's temporary profile directory (removed by :meth:`close`)."""
        return self.driver.profile_dir if self.driver is not None else None

    async def start(self) -> None:
        """Server, display, browser, page; then the page's ready signal and the WebGL2 check.

        After :meth:`close` it may be called again: a fresh browser on a fresh server. Any
        failure is a :class:`BrowserStartError`; what was started is left for :meth:`close`.
        """
        try:
            await self._start()
        except BrowserStartError:
            raise
        except HarnessError as error:
            # One line: Playwright appends its call log and the browser's log (~90 lines).
            raise BrowserStartError(_one_line(error)) from error
        except Exception as error:
            raise BrowserStartError(
                f"could not start {self.browser} ({self.executable}): {_one_line(error)}"
            ) from error

    async def restart(self) -> None:
        """``close()`` then ``start()``: a fresh browser, profile, server and page."""
        await self.close()
        await self.start()

    async def _start(self) -> None:
        routes = [web.get("/_harness/blob/{key}", self._serve_blob)]
        self._runner = web.AppRunner(
            server.create_app(self.root, access_log=False, routes=routes), access_log=None
        )
        await self._runner.setup()
        site = web.TCPSite(self._runner, "127.0.0.1", 0)
        await site.start()
        port = self._runner.addresses[0][1]
        self.base_url = f"http://127.0.0.1:{port}/"

        env = dict(os.environ)
        if self.needs_display:
            display = self.display
            if not display:
                self.xvfb = Xvfb()
                try:
                    display = await asyncio.to_thread(self.xvfb.start)
                except DisplayError as error:
                    raise HarnessError(str(error)) from error
            env["DISPLAY"] = display
        else:
            # SwiftShader needs no display; without one Chromium cannot pick a GL one by accident.
            env.pop("DISPLAY", None)
        self.console = []
        if self.browser == "chromium":
            self.driver = engines.ChromiumPage(
                self.executable, renderer=self.renderer, env=env, extra_args=self.extra_args
            )
        elif self.browser == "firefox":
            self.driver = engines.FirefoxPage(self.executable, renderer=self.renderer, env=env)
        else:
            self.driver = engines.WebKitPage(self.executable, renderer=self.renderer, env=env)
        self.driver.console = self.console
        try:
            # ready_timeout is the page's; a browser on a loaded machine may need longer.
            await self.driver.launch(max(self.ready_timeout, LAUNCH_TIMEOUT))
        except (EngineError, TimeoutError) as error:
            raise HarnessError(
                f"could not launch {self.browser} ({self.executable}): {error}"
            ) from error
        await self.open(self.page_path)

    async def _serve_blob(self, request: web.Request) -> web.Response:
        # Image bytes for the page: a binary fetch is far faster than base64 through the protocol.
        data = self._blobs.pop(request.match_info["key"], None)
        if data is None:
            raise web.HTTPNotFound()
        return web.Response(body=data, content_type="application/octet-stream")

    def _blob(self, array: np.ndarray) -> str:
        key = f"{next(self._blob_ids)}"
        self._blobs[key] = np.ascontiguousarray(array).tobytes()
        return key

    def _driver(self) -> engines.EnginePage:
        if self.driver is None:
            raise HarnessClosedError(CLOSED_MESSAGE)
        return self.driver

    async def open(self, page: str) -> None:
        """Navigates to a page of ``web/`` and waits until it says it is ready."""
        driver = self._driver()
        assert self.base_url is not None
        self.page_path = page
        url = self.base_url + page.lstrip("/")
        deadline = time.monotonic() + self.ready_timeout
        try:
            await driver.goto(url, self.ready_timeout)
            remaining = max(0.1, deadline - time.monotonic())
            await driver.wait_for(
                "() => window.harnessPage && window.harnessPage.state !== 'loading'", remaining
            )
        except TimeoutError as error:
            detail = "; ".join(self.console[-5:]) or "no console errors"
            raise HarnessError(
                f"page {page} did not become ready within {self.ready_timeout:g} s ({detail})"
            ) from error
        except Exception as error:
            if "Timeout" in type(error).__name__ or "Timeout" in str(error):
                detail = "; ".join(self.console[-5:]) or "no console errors"
                raise HarnessError(
                    f"page {page} did not become ready within {self.ready_timeout:g} s ({detail})"
                ) from error
            raise HarnessError(f"page {page} failed to load: {error}") from error
        state = await driver.evaluate(
            "() => ({state: window.harnessPage.state, error: window.harnessPage.error})"
        )
        if state["state"] != "ready":
            raise HarnessError(f"page {page} failed: {state['error']}")
        await self._record_info()

    async def _record_info(self) -> None:
        # Prove that a real WebGL2 context exists, independently of the page's own code.
        driver = self._driver()
        probe = await driver.evaluate(
            """() => {
                const gl = document.createElement('canvas').getContext('webgl2');
                if (!gl) return null;
                const debug = gl.getExtension('WEBGL_debug_renderer_info');
                return {
                    renderer: gl.getParameter(gl.RENDERER),
                    vendor: gl.getParameter(gl.VENDOR),
                    version: gl.getParameter(gl.VERSION),
                    unmaskedRenderer: debug && gl.getParameter(debug.UNMASKED_RENDERER_WEBGL),
                    maxTextureSize: gl.getParameter(gl.MAX_TEXTURE_SIZE),
                    userAgent: navigator.userAgent,
                };
            }"""
        )
        if probe is None or not str(probe.get("version", "")).startswith("WebGL 2"):
            hint = {
                "chromium": "Chromium needs --enable-unsafe-swiftshader without a GPU",
                "firefox": "Firefox needs an X display for WebGL2",
                "webkit": "WebKitGTK needs an X display for WebGL2",
            }[self.browser]
            raise HarnessError(
                f"no WebGL2 context in {self.browser} (getContext('webgl2') returned null); {hint}"
            )
        self.info = BrowserInfo(
            chromium=driver.product,
            renderer=probe["renderer"],
            unmasked_renderer=probe.get("unmaskedRenderer"),
            vendor=probe["vendor"],
            version=probe["version"],
            max_texture_size=int(probe["maxTextureSize"]),
            user_agent=probe["userAgent"],
            raw=probe,
            browser=self.browser,
            browser_version=driver.version,
            rasteriser=self.renderer,
        )
        self._check_renderer()

    def _check_renderer(self) -> None:
        """The renderer asked for is the one that renders (not merely the flag that was given)."""
        assert self.info is not None
        wanted = self.renderer
        if wanted is None:
            return
        got = self.info.renderer_string
        if self.browser == "webkit":
            # WebKit masks the renderer ("Apple GPU"): look at the GL driver its web process
            # mapped instead. Under Xvfb Mesa loads its software driver, llvmpipe.
            loaded = self._mapped_gl_drivers()
            if not any(d in lib for lib in loaded for d in MESA_SOFTWARE_DRIVERS):
                raise HarnessError(
                    f"webkit: asked for {wanted}, but its web process loaded no Mesa software "
                    f"driver ({', '.join(sorted(loaded)) or 'no GL driver'})"
                )
            return
        if RENDERER_MARK[wanted] not in got.lower():
            why = " (Chromium falls back to SwiftShader without an X display)"
            raise HarnessError(
                f"{self.browser}: asked for {wanted}, but WebGL renders with {got!r}"
                + (why if self.browser == "chromium" and wanted == "llvmpipe" else "")
            )

    def _mapped_gl_drivers(self) -> set[str]:
        found: set[str] = set()
        for pid in self._driver().pids().get("content", []):
            with contextlib.suppress(OSError):
                for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
                    path = line.split()[-1] if line.count("/") else ""
                    name = Path(path).name
                    if "_dri.so" in name or "libgallium" in name:
                        found.add(name)
        return found

    def pids(self) -> dict[str, list[int]]:
        """The browser's processes by role — ``browser``, ``gpu`` (where WebGL runs apart),
        ``content`` (the pages; WebKitGTK and Firefox on Linux run WebGL there), ``other``."""
        return self._driver().pids()

    async def call(self, method: str, *args: Any, timeout: float | None = None) -> Any:  # noqa: ASYNC109
        """Calls ``window.harnessPage[method](...args)`` and returns its (awaited) result.

        Failures are :class:`HarnessError`: :class:`ContextLostError` when the page's WebGL
        context is lost, :class:`BrowserCrashedError` when the browser, page or driver died or
        the call did not answer within ``timeout`` (``call_timeout``), a plain
        :class:`HarnessError` with the page's one-line message otherwise.
        """
        driver = self._driver()
        script = "([method, args]) => window.harnessPage[method](...args)"
        limit = self.call_timeout if timeout is None else timeout
        try:
            return await asyncio.wait_for(driver.evaluate(script, [method, list(args)]), limit)
        except TimeoutError as error:
            raise BrowserCrashedError(f"{method} did not answer within {limit:g} s") from error
        except Exception as error:
            raise self._classify(method, error) from error

    def _classify(self, method: str, error: Exception) -> HarnessError:
        """An engine's or Playwright's error of a call as the harness's own."""
        if isinstance(error, HarnessError):
            return error
        if isinstance(error, PageError):
            if error.name == "ContextLostError":
                return ContextLostError(_one_line(error))
            return HarnessError(f"{method} failed in the page: {_one_line(error)}")
        # The engine or its driver going away: Playwright's TargetClosedError, "Connection
        # closed" when its driver dies, "Target crashed", a WebDriver session gone, ...
        text = str(error)
        alive = self.driver is not None and self.driver.root_pid() is not None
        if not alive or type(error).__name__ == "TargetClosedError" or any(g in text for g in GONE):
            return BrowserCrashedError(
                f"{self.browser} went away during {method} (crashed or killed): {_one_line(error)}"
            )
        return HarnessError(f"{method}: {self.browser} failed: {_one_line(error)}")

    async def _recovering(self, attempt: Callable[[], Coroutine[Any, Any, T]]) -> T:
        """``attempt()``; after a crash or a lost context, a restart and one more try.

        A second failure of the same call is raised (the harness is restarted again first, so
        the next call finds a working browser); a restart that fails raises
        :class:`BrowserStartError` and leaves the harness closed.
        """
        try:
            return await attempt()
        except (BrowserCrashedError, ContextLostError) as first:
            if not self.restart_on_crash:
                raise
            await self._restart_after(first)
            try:
                return await attempt()
            except (BrowserCrashedError, ContextLostError) as second:
                await self._restart_after(second)
                raise type(second)(f"{second} (again after a restart: given up)") from second

    async def _restart_after(self, error: HarnessError) -> None:
        self.restarts.append(f"{type(error).__name__}: {error}")
        try:
            await self.restart()
        except BrowserStartError:
            await self.close()
            raise

    @property
    def page(self) -> Any:
        """The Playwright page (async API) the harness drives: Chromium only."""
        if self.browser != "chromium":
            raise HarnessError(
                f"harness.page is Playwright's, for Chromium; {self.browser}: use evaluate()"
            )
        return self.driver.page if self.driver is not None else None

    @property
    def context(self) -> Any:
        """The Playwright browser context: ``await harness.context.new_page()`` for another."""
        if self.browser != "chromium":
            raise HarnessError(
                f"harness.context is Playwright's, for Chromium; {self.browser} has none"
            )
        return self.driver.context if self.driver is not None else None

    async def goto(self, page: str) -> None:
        """Navigates to a page of ``web/`` (``index.html#minLength=30``) without waiting for
        anything but its load; :meth:`wait_for` what the page signals."""
        assert self.base_url is not None
        try:
            await self._driver().goto(self.base_url + page.lstrip("/"), self.ready_timeout)
        except (EngineError, TimeoutError) as error:
            raise HarnessError(f"page {page} failed to load: {error}") from error

    async def wait_for(self, script: str, arg: Any = None, timeout: float = 60.0) -> Any:  # noqa: ASYNC109
        """Evaluates a JS function (of ``arg``) until it returns something truthy; returns it."""
        try:
            return await self._driver().wait_for(script, timeout, arg)
        except TimeoutError as error:
            detail = "; ".join(self.console[-3:]) or "no console errors"
            raise HarnessError(f"waited {timeout:g} s in vain for {script} ({detail})") from error
        except PageError as error:
            raise HarnessError(f"wait_for failed in the page: {error}") from error

    async def evaluate(self, script: str, arg: Any = None) -> Any:
        """Evaluates a JavaScript function of one JSON argument in the page and returns its
        awaited result as JSON (its modules import as './lib/…'); the same in every engine."""
        driver = self._driver()
        try:
            return await driver.evaluate(script, arg)
        except Exception as error:
            raise self._classify("evaluate", error) from error

    async def luminance(self, image: np.ndarray) -> np.ndarray:
        """The GPU luminance pass of an image, read back: HxW uint8."""
        rgba = to_rgba(image)
        height, width = rgba.shape[:2]
        b64 = await self.call("luminance", self._blob(rgba), width, height)
        return decode(b64, np.uint8).reshape(height, width)

    async def detect_raw(
        self,
        image: np.ndarray,
        options: dict[str, Any] | None = None,
        *,
        method: str = "detect",
        primitives: list[str] | None = None,
        primitive_options: dict[str, Any] | None = None,
        marker_options: dict[str, Any] | None = None,
    ) -> dict:
        """Runs the detector on one image; segments as an (N, stride) float32 array.

        ``method="detectAsync"`` uses the page's non-blocking read-back (fence + PBO) instead.
        ``primitives`` (``["quads", "parallel"]``) also runs the primitive stage: the result
        then has ``quads`` (:class:`Quads`) and ``parallel`` (:class:`Parallels`); ``"markers"``
        decodes the quads with ``marker_options`` (``dictionary``, ``size``, ``camera``, …) into
        ``markers`` (:class:`harness.markers_decode.Markers`).
        """
        _check_finite(method, options, "option")
        _check_finite(method, primitive_options, "primitive option")
        rgba = to_rgba(image)
        height, width = rgba.shape[:2]
        request = (
            None
            if primitives is None
            else {
                "kinds": list(primitives),
                "options": primitive_options or {},
                "markerOptions": marker_options or {},
            }
        )
        # Each try registers the bytes again: the page fetches a blob once, and a restart
        # starts a new server.
        result = await self._recovering(
            lambda: self.call(method, self._blob(rgba), width, height, options or {}, request)
        )
        stride = int(result["stride"])
        flat = decode(result["segments"], np.float32)
        result["segments"] = flat[: int(result["count"]) * stride].reshape(-1, stride)
        if "quads" in result:
            result["quads"] = _decode_quads(result["quads"])
        if "parallel" in result:
            result["parallel"] = _decode_parallel(result["parallel"])
        if "markers" in result:
            result["markers"] = _decode_markers(result["markers"])
        return result

    async def stages(
        self, image: np.ndarray, names: list[str], options: dict[str, Any] | None = None
    ) -> dict[str, np.ndarray]:
        """Intermediate textures in image space (HxWx4 arrays, int32 or float32 per stage);
        ``noise.tiles`` (16x16x4: per tile, the noise and edge-width counts) and ``noise``
        (1x1x4: threshold², clean, sharp) at their own size."""
        rgba = to_rgba(image)
        height, width = rgba.shape[:2]
        out = await self.call("stages", self._blob(rgba), width, height, options or {}, names)
        floats = {"atoms"}
        shapes = {"noise.tiles": (16, 16, 4), "noise": (1, 1, 4)}
        return {
            name: decode(out[name], np.float32 if name in floats else np.int32).reshape(
                shapes.get(name, (height, width, 4))
            )
            for name in names
        }

    async def benchmark(
        self,
        image: np.ndarray,
        options: dict[str, Any] | None = None,
        frames: int = 30,
        profile: bool = False,
        method: str = "detect",
        primitives: dict[str, Any] | None = None,
    ) -> list[dict[str, float]]:
        """Timings of ``frames`` runs of the pipeline on the same frame (uploaded each time),
        through ``detect`` or, one frame at a time, ``detectAsync`` (timings queue, wait, total;
        no profile). ``primitives`` (``{"kinds": [...], "options": {...}, "markerOptions":
        {...}}``) times the primitive stage too."""
        if method not in ("detect", "detectAsync"):
            raise ValueError(f"benchmark: unknown method {method!r} (detect or detectAsync)")
        rgba = to_rgba(image)
        height, width = rgba.shape[:2]
        key = self._blob(rgba)
        return await self.call(
            "benchmark", key, width, height, options or {}, frames, profile, primitives, method
        )

    async def detect(
        self,
        image: np.ndarray,
        options: dict[str, Any] | None = None,
        primitives: list[str] | None = None,
        primitive_options: dict[str, Any] | None = None,
        marker_options: dict[str, Any] | None = None,
    ) -> Detection:
        """The line list of one image (and the primitives asked for), as a :class:`Detection`."""
        raw = await self.detect_raw(
            image,
            options,
            primitives=primitives,
            primitive_options=primitive_options,
            marker_options=marker_options,
        )
        return Detection(
            width=int(raw["width"]),
            height=int(raw["height"]),
            segments=raw["segments"],
            fields=list(raw["fields"]),
            ms=float(raw["ms"]),
            timings={k: float(v) for k, v in raw.get("timings", {}).items()},
            # None from a page older than these fields (bench-paired runs web/ at a base commit)
            kernel=None if raw.get("kernel") is None else int(raw["kernel"]),
            threshold=None if raw.get("threshold") is None else float(raw["threshold"]),
            quads=raw.get("quads"),
            parallel=raw.get("parallel"),
            markers=raw.get("markers"),
        )

    async def primitive_maps(
        self, image: np.ndarray, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The primitive stage's lookup maps of one frame: (segments (N, stride), start map
        (4, H, W), coverage map (H, W)), ids as GPU list positions (-1: none)."""
        rgba = to_rgba(image)
        height, width = rgba.shape[:2]
        request = {"kinds": ["quads", "parallel"], "options": {}}
        out = await self.call(
            "primitiveMaps", self._blob(rgba), width, height, options or {}, request
        )
        segments = decode(out["segments"], np.float32).reshape(-1, int(out["stride"]))
        starts = decode(out["starts"], np.int32).reshape(height, width, 4).transpose(2, 0, 1)
        cover = decode(out["cover"], np.int32).reshape(height, width, 4)[..., 0]
        return segments, starts, cover

    async def close(self) -> None:
        """Closes the browser (and its driver), the Xvfb it started, the server and the
        profile; never raises. :meth:`start` may follow."""
        if self.driver is not None:
            started: list[int] = []
            with contextlib.suppress(Exception):
                started = sorted({p for group in self.driver.pids().values() for p in group})
            with contextlib.suppress(Exception):
                await self.driver.close()
            self.driver = None
            # Returns only once every process of the engine has gone (a page's process may
            # outlive its driver by a moment): what a restart or a fault test relies on.
            await asyncio.to_thread(reap, started)
        if self.xvfb is not None:
            await asyncio.to_thread(self.xvfb.stop)
            self.xvfb = None
        if self._runner is not None:
            with contextlib.suppress(Exception):
                await self._runner.cleanup()
            self._runner = None
        self._blobs.clear()


def _decode_quads(raw: dict[str, Any]) -> Quads:
    n = int(raw["count"])
    return Quads(
        corners=decode(raw["corners"], np.float32).reshape(n, 4, 2),
        segments=decode(raw["segments"], np.int32).reshape(n, 4).astype(np.int64),
        sense=decode(raw["sense"], np.int32).astype(np.int64),
        score=decode(raw["score"], np.float32),
    )


def _decode_markers(raw: dict[str, Any]) -> Markers:
    n = int(raw["count"])
    out = Markers(
        dictionary=str(raw["dictionary"]),
        ids=decode(raw["ids"], np.int32).astype(np.int64),
        corners=decode(raw["corners"], np.float32).reshape(n, 4, 2),
        hamming=decode(raw["hamming"], np.int32).astype(np.int64),
        quads=decode(raw["quads"], np.int32).astype(np.int64),
    )
    if "rotation" in raw:
        out.rotation = decode(raw["rotation"], np.float64).reshape(n, 3, 3)
        out.translation = decode(raw["translation"], np.float64).reshape(n, 3)
        out.reprojection = decode(raw["reprojection"], np.float64)
    return out


def _decode_parallel(raw: dict[str, Any]) -> Parallels:
    n = int(raw["count"])
    return Parallels(
        segments=decode(raw["segments"], np.int32).reshape(n, 2).astype(np.int64),
        opposite=decode(raw["opposite"], np.uint8).astype(bool),
        distance=decode(raw["distance"], np.float32),
        overlap=decode(raw["overlap"], np.float32),
    )


# The engines' words for a browser, page or driver that went away mid-call.
GONE = (
    "Target page, context or browser has been closed",
    "Target crashed",
    "Browser has been closed",
    "Connection closed",
    "has disconnected",
    "Execution context was destroyed",
    "is not running",
    "closed the WebDriver BiDi connection",
    "exited with",
)

CLOSED_MESSAGE = "the harness is closed (use it inside `with Harness() as h:` or start() it)"


def _check_finite(method: str, options: dict[str, Any] | None, what: str) -> None:
    """NaN and ±Infinity cannot travel as JSON to the page: refused here, in the page's words."""
    for key, value in (options or {}).items():
        if isinstance(value, float) and not math.isfinite(value):
            words = "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
            raise HarnessError(f'{method}: {what} "{key}" must be a finite number, got {words}')


def _one_line(error: BaseException) -> str:
    """The first line of an error's message (Playwright appends call logs and browser logs)."""
    lines = str(error).strip().splitlines()
    return lines[0].strip() if lines else type(error).__name__


def _quiet_driver_loss(loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
    # When Playwright's driver dies, its reader future fails with nobody awaiting it; the call
    # that noticed has already raised BrowserCrashedError, so the traceback is only noise.
    error = context.get("exception")
    if error is not None and "Connection closed" in str(error):
        return
    loop.default_exception_handler(context)


class Harness:
    """Synchronous facade: ``with Harness() as h: h.detect(image)``.

    The async harness runs on its own event loop in a daemon thread; each call blocks until the
    page answers. Ctrl-C in the calling thread still closes the browser and server.
    """

    def __init__(self, **kwargs: Any) -> None:
        self._async = AsyncHarness(**kwargs)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None

    def _run(self, coro: Coroutine[Any, Any, T]) -> T:
        if self._loop is None:
            coro.close()
            raise HarnessClosedError(CLOSED_MESSAGE)
        future = asyncio.run_coroutine_threadsafe(coro, self._loop)
        try:
            return future.result()
        except BaseException:
            future.cancel()
            raise

    def run(self, coro: Coroutine[Any, Any, T]) -> T:
        """Runs a coroutine that uses :attr:`page` or :attr:`context` on the harness's loop."""
        return self._run(coro)

    @property
    def page(self) -> Any:
        """The Playwright page (async API): use it inside coroutines passed to :meth:`run`."""
        return self._async.page

    @property
    def context(self) -> Any:
        """The Playwright browser context (async API), for :meth:`run` coroutines."""
        return self._async.context

    @property
    def base_url(self) -> str:
        """Where the harness's server serves ``web/`` (``http://127.0.0.1:PORT/``)."""
        assert self._async.base_url is not None
        return self._async.base_url

    def __enter__(self) -> Harness:
        self._loop = asyncio.new_event_loop()
        self._loop.set_exception_handler(_quiet_driver_loss)
        self._thread = threading.Thread(
            target=self._loop.run_forever, name="linemaps-harness", daemon=True
        )
        self._thread.start()
        try:
            self._run(self._async.start())
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._loop is None:
            return
        with contextlib.suppress(Exception):
            asyncio.run_coroutine_threadsafe(self._async.close(), self._loop).result(30)
        self._loop.call_soon_threadsafe(self._loop.stop)
        if self._thread is not None:
            self._thread.join(10)
        self._loop.close()
        self._loop = None
        self._thread = None

    @property
    def info(self) -> BrowserInfo:
        if self._async.info is None:
            raise HarnessClosedError(CLOSED_MESSAGE)
        return self._async.info

    @property
    def restarts(self) -> list[str]:
        """One line per restart after a crash or a lost context."""
        return self._async.restarts

    def restart(self) -> None:
        """A fresh browser and page (``close()`` and ``start()`` of the async harness)."""
        self._run(self._async.restart())

    @property
    def profile_dir(self) -> Path | None:
        return self._async.profile_dir

    @property
    def console(self) -> list[str]:
        return self._async.console

    def pids(self) -> dict[str, list[int]]:
        return self._async.pids()

    def luminance(self, image: np.ndarray) -> np.ndarray:
        return self._run(self._async.luminance(image))

    def detect_raw(
        self,
        image: np.ndarray,
        options: dict[str, Any] | None = None,
        *,
        method: str = "detect",
        primitives: list[str] | None = None,
        primitive_options: dict[str, Any] | None = None,
        marker_options: dict[str, Any] | None = None,
    ) -> dict:
        return self._run(
            self._async.detect_raw(
                image,
                options,
                method=method,
                primitives=primitives,
                primitive_options=primitive_options,
                marker_options=marker_options,
            )
        )

    def detect(
        self,
        image: np.ndarray,
        options: dict[str, Any] | None = None,
        primitives: list[str] | None = None,
        primitive_options: dict[str, Any] | None = None,
        marker_options: dict[str, Any] | None = None,
    ) -> Detection:
        return self._run(
            self._async.detect(image, options, primitives, primitive_options, marker_options)
        )

    def stages(
        self, image: np.ndarray, names: list[str], options: dict[str, Any] | None = None
    ) -> dict[str, np.ndarray]:
        return self._run(self._async.stages(image, names, options))

    def benchmark(
        self,
        image: np.ndarray,
        options: dict[str, Any] | None = None,
        frames: int = 30,
        profile: bool = False,
        method: str = "detect",
        primitives: dict[str, Any] | None = None,
    ) -> list[dict[str, float]]:
        return self._run(self._async.benchmark(image, options, frames, profile, method, primitives))

    def primitive_maps(
        self, image: np.ndarray, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._run(self._async.primitive_maps(image, options))

    def call(self, method: str, *args: Any, timeout: float | None = None) -> Any:
        return self._run(self._async.call(method, *args, timeout=timeout))

    def evaluate(self, script: str, arg: Any = None) -> Any:
        return self._run(self._async.evaluate(script, arg))

    def open(self, page: str) -> None:
        self._run(self._async.open(page))

    def goto(self, page: str) -> None:
        self._run(self._async.goto(page))

    def wait_for(self, script: str, arg: Any = None, timeout: float = 60.0) -> Any:
        return self._run(self._async.wait_for(script, arg, timeout))
