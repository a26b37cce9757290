"""One page in a real browser engine, behind one small interface for every engine.

The harness needs little of a browser: open a URL, evaluate a JavaScript function with one
argument and get its (awaited) result, collect console errors, close, and name its processes.
:class:`EnginePage` is that interface; each engine is driven through its own standard automation
protocol:

- **Chromium**: Playwright (pinned in pyproject.toml) over the DevTools protocol, as before.
- **Firefox** (Debian's ``firefox-esr``): the W3C **WebDriver BiDi** protocol, served by
  Firefox's built-in remote agent (``--remote-debugging-port``), spoken by :class:`BiDiClient`
  over aiohttp's websocket client.
- **WebKitGTK** (Debian's ``webkit2gtk-driver``): W3C **WebDriver** (classic, HTTP) against
  ``WebKitWebDriver``, which starts MiniBrowser, spoken by :class:`WebDriverClient` over
  aiohttp's HTTP client.

Why these clients: Playwright drives only its own Firefox and WebKit builds, which are downloads
from outside the package registries (and patched engines, not the ones users run); Selenium's
Firefox needs geckodriver, which is not packaged in Debian; Selenium could drive
``WebKitWebDriver`` but is a blocking client of ~10 MB for four HTTP requests. The two protocols
are W3C standards and the harness uses five commands of each, so two clients of some fifty lines
on aiohttp (already a dependency) add no dependency and keep one asyncio model for all engines.

Every engine evaluates the same way: the argument goes in as JSON, the function may be async,
and its result comes back through ``JSON.stringify`` — so ``undefined`` and ``NaN`` become
``null`` in every engine alike, and a page exception is a :class:`PageError` with the
exception's message.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import os
import re
import shutil
import socket
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import aiohttp

from .display import die_with_parent, process_tree, stop_process

ENGINES = ("chromium", "firefox", "webkit")
RENDERERS = {
    # Chromium: SwiftShader (its default, needs no display) or ANGLE on Mesa's llvmpipe.
    "chromium": ("swiftshader", "llvmpipe"),
    # Firefox and WebKitGTK render through the display's GL: Mesa llvmpipe under Xvfb.
    "firefox": ("llvmpipe",),
    "webkit": ("llvmpipe",),
}
DEFAULT_RENDERER = {"chromium": "swiftshader", "firefox": None, "webkit": None}

# The engine × rasteriser configurations this machine kind has, by name (the test matrix's and
# the per-engine benchmark's): name -> (browser, renderer).
MATRIX = {
    "chromium": ("chromium", "swiftshader"),
    "chromium-llvmpipe": ("chromium", "llvmpipe"),
    "firefox": ("firefox", "llvmpipe"),
    "webkit": ("webkit", "llvmpipe"),
}


def matrix_names(text: str | None) -> list[str]:
    """``"all"`` or a comma-separated list of MATRIX names; ValueError naming an unknown one."""
    text = (text or "all").strip()
    names = list(MATRIX) if text == "all" else [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in MATRIX]
    if unknown:
        raise ValueError(f"unknown engine {', '.join(unknown)} (of {', '.join(MATRIX)}, or all)")
    return names


INSTALL = {
    "chromium": "apt-get install chromium",
    "firefox": "apt-get install firefox-esr xvfb",
    "webkit": "apt-get install webkit2gtk-driver xvfb",
}

# Flags that give a working WebGL2 (SwiftShader when there is no GPU) in a closed sandbox.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-quic",
    "--ignore-gpu-blocklist",
    # SwiftShader, also as llvmpipe's fallback: a fallback then shows in the renderer string
    # (and is refused by the harness) rather than as a page without WebGL2.
    "--enable-unsafe-swiftshader",
]
RENDERER_ARGS = {
    "swiftshader": [],
    # ANGLE's desktop-GL back end: Mesa's GLSL compiler and llvmpipe, given an X display.
    "llvmpipe": ["--use-angle=gl"],
}

# A fresh Firefox profile: no first-run pages, updates or telemetry (the remote agent sets its
# own "recommended" automation prefs on top).
FIREFOX_PREFS = {
    "app.update.auto": False,
    "app.update.enabled": False,
    "browser.aboutwelcome.enabled": False,
    "browser.shell.checkDefaultBrowser": False,
    "browser.startup.homepage_override.mstone": "ignore",
    "datareporting.policy.dataSubmissionEnabled": False,
    "toolkit.telemetry.reportingpolicy.firstRun": False,
    "browser.sessionstore.resume_from_crash": False,
    # performance.now() to the microsecond (Firefox rounds it to 1 ms by default): for timings.
    "privacy.reduceTimerPrecision": False,
}

# Collects console errors and warnings in pages of an engine whose protocol has no console
# events (WebDriver classic): installed by the first evaluation after a navigation, drained by
# every evaluation.
CONSOLE_HOOK = """
if (!window.__linemapsConsole) {
  const log = (window.__linemapsConsole = []);
  const text = (x) => (x && x.message !== undefined ? x.message : String(x));
  for (const [level, name] of [['error', 'error'], ['warn', 'warning']]) {
    const original = console[level].bind(console);
    console[level] = (...args) => {
      log.push(name + ': ' + args.map(String).join(' '));
      original(...args);
    };
  }
  addEventListener('error', (e) => log.push('pageerror: ' + text(e.error || e)));
  addEventListener('unhandledrejection', (e) => log.push('pageerror: ' + text(e.reason)));
}
"""


class EngineError(RuntimeError):
    """The engine failed to start or to answer."""


class EngineNotFoundError(EngineError):
    """The engine's browser or driver is not installed."""


class PageError(EngineError):
    """JavaScript evaluated in the page threw; the message is the exception's, ``name`` its
    class's (``RangeError``, the page's ``ContextLostError``, ...)."""

    def __init__(self, message: str, name: str | None = None) -> None:
        super().__init__(message)
        self.name = name


def wrap(fn: str) -> str:
    """``fn`` (JS function source) as one taking its argument as JSON and returning JSON:
    ``{"ok": value}``, or ``{"error": message}`` when it threw (in no engine a protocol error,
    so that every engine reports a page's exception alike)."""
    return (
        "async (json) => { try { const value = await (" + fn + ")(JSON.parse(json));"
        " return JSON.stringify({ok: value === undefined ? null : value}); }"
        " catch (e) {"
        " return JSON.stringify({error: e instanceof Error ? e.message : String(e),"
        " name: e instanceof Error ? e.name : null}); } }"
    )


def unwrap(text: str) -> Any:
    """The value of a :func:`wrap`-ed function's answer; PageError for a thrown one."""
    reply = json.loads(text)
    if "error" in reply:
        raise PageError(str(reply["error"]), reply.get("name"))
    return reply.get("ok")


def find_executable(
    engine: str, explicit: str | os.PathLike[str] | None, env: str, names: list[str]
) -> Path:
    """``explicit``, else ``$env``, else the first of ``names`` found (absolute or on PATH)."""
    hint = f"install it with `{INSTALL[engine]}` (Debian/Ubuntu), or set {env}"
    wanted = explicit or os.environ.get(env)
    for name in [wanted] if wanted else names:
        path = Path(name)
        if not path.is_file():
            found = shutil.which(str(name))
            if found is None:
                continue
            path = Path(found)
        if os.access(path, os.X_OK):
            return path
        if wanted:
            raise EngineNotFoundError(f"{path} is not executable: {hint}")
    where = f" at {wanted}" if wanted else ""
    raise EngineNotFoundError(f"{engine} not found{where}: {hint}")


class EnginePage:
    """One page of one engine. Subclasses implement launch, goto, evaluate and close."""

    engine = ""
    needs_display = True

    def __init__(self, executable: Path, *, renderer: str | None, env: dict[str, str]) -> None:
        self.executable = executable
        self.renderer = renderer
        self.env = env
        self.console: list[str] = []
        self.product = "unknown"  # "Name/version", as Chromium's Browser.getVersion gives it
        self.version = "unknown"
        self.profile_dir: Path | None = None
        self.on_disconnect: Callable[[], None] | None = None

    async def launch(self, timeout: float) -> None:  # noqa: ASYNC109
        raise NotImplementedError

    def _disconnected(self) -> None:
        if self.on_disconnect is not None:
            self.on_disconnect()

    async def goto(self, url: str, timeout: float) -> None:  # noqa: ASYNC109
        raise NotImplementedError

    async def evaluate(self, fn: str, arg: Any = None) -> Any:
        """Calls the JS function ``fn`` with ``arg`` (JSON) in the page; awaits and returns."""
        raise NotImplementedError

    async def wait_for(
        self,
        fn: str,
        timeout: float,  # noqa: ASYNC109
        arg: Any = None,
        interval: float = 0.05,
    ) -> Any:
        """Evaluates ``fn`` until it returns something truthy (TimeoutError after ``timeout``)."""
        async with asyncio.timeout(timeout):
            while True:
                value = await self.evaluate(fn, arg)
                if value:
                    return value
                await asyncio.sleep(interval)

    def root_pid(self) -> int | None:
        raise NotImplementedError

    def pids(self) -> dict[str, list[int]]:
        """The engine's processes by role: ``browser`` (the main one), ``gpu`` (the process
        that runs WebGL, where it is separate), ``content`` (pages), ``other``."""
        roles: dict[str, list[int]] = {"browser": [], "gpu": [], "content": [], "other": []}
        root = self.root_pid()
        if root is None:
            return roles
        for pid, argv in process_tree(root):
            roles[self.role(pid, argv, root)].append(pid)
        return roles

    def role(self, pid: int, argv: list[str], root: int) -> str:
        return "browser" if pid == root else "other"

    async def close(self) -> None:
        raise NotImplementedError

    def _make_profile(self) -> Path:
        self.profile_dir = Path(tempfile.mkdtemp(prefix=f"linemaps-{self.engine}-"))
        return self.profile_dir

    def _remove_profile(self) -> None:
        if self.profile_dir is not None:
            shutil.rmtree(self.profile_dir, ignore_errors=True)
            self.profile_dir = None


class ChromiumPage(EnginePage):
    """Chromium through Playwright (persistent context, one page)."""

    engine = "chromium"

    def __init__(
        self,
        executable: Path,
        *,
        renderer: str | None,
        env: dict[str, str],
        extra_args: list[str] | None = None,
        viewport: dict[str, int] | None = None,
    ) -> None:
        super().__init__(executable, renderer=renderer, env=env)
        self.needs_display = renderer == "llvmpipe"
        self.extra_args = list(extra_args or [])
        self.viewport = viewport or {"width": 1280, "height": 800}
        self.playwright: Any = None
        self.context: Any = None
        self.page: Any = None

    async def launch(self, timeout: float) -> None:  # noqa: ASYNC109
        from playwright.async_api import async_playwright

        profile = self._make_profile()
        self.playwright = await async_playwright().start()
        args = CHROMIUM_ARGS + RENDERER_ARGS[self.renderer or "swiftshader"] + self.extra_args
        try:
            self.context = await self.playwright.chromium.launch_persistent_context(
                str(profile),
                executable_path=str(self.executable),
                headless=True,
                args=args,
                env=self.env,
                viewport=self.viewport,
                timeout=timeout * 1000,
            )
        except Exception as error:
            raise EngineError(f"could not launch {self.executable}: {error}") from error
        self.page = self.context.pages[0] if self.context.pages else await self.context.new_page()
        self.page.on("console", self._on_console)
        self.page.on("pageerror", lambda error: self.console.append(f"pageerror: {error}"))
        self.context.on("close", lambda _: self._disconnected())
        cdp = await self.context.new_cdp_session(self.page)
        try:
            self.product = (await cdp.send("Browser.getVersion")).get("product", "unknown")
        finally:
            await cdp.detach()
        self.version = self.product.split("/", 1)[-1]

    def _on_console(self, message: Any) -> None:
        if message.type in ("error", "warning"):
            self.console.append(f"{message.type}: {message.text}")

    async def goto(self, url: str, timeout: float) -> None:  # noqa: ASYNC109
        await self.page.goto(url, timeout=timeout * 1000)

    async def evaluate(self, fn: str, arg: Any = None) -> Any:
        try:
            text = await self.page.evaluate(wrap(fn), json.dumps(arg))
        except Exception as error:
            if type(error).__name__ == "Error":  # a syntax error in fn, a closed page
                raise EngineError(_playwright_message(error)) from error
            raise
        return unwrap(text)

    def root_pid(self) -> int | None:
        # The browser process is the one started with this harness's profile and no --type.
        marker = f"--user-data-dir={self.profile_dir}"
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                argv = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            words = [a.decode(errors="replace") for a in argv]
            if marker in words and not any(w.startswith("--type=") for w in words):
                return int(entry.name)
        return None

    def role(self, pid: int, argv: list[str], root: int) -> str:
        argv = " ".join(argv).split()  # Chromium rewrites its children's titles as one string
        if pid == root:
            return "browser"
        if "--type=gpu-process" in argv:
            return "gpu"
        if "--type=renderer" in argv:
            return "content"
        return "other"

    async def close(self) -> None:
        if self.context is not None:
            with contextlib.suppress(Exception):
                await self.context.close()
            self.context = self.page = None
        if self.playwright is not None:
            with contextlib.suppress(Exception):
                await self.playwright.stop()
            self.playwright = None
        self._remove_profile()


def _playwright_message(error: Exception) -> str:
    text = str(error).split("\nCall log:")[0]  # Playwright appends a call log
    for prefix in ("Page.evaluate: ", "Error: "):
        if text.startswith(prefix):
            text = text[len(prefix) :]
    return text.strip()


CLOSED = "Firefox closed the WebDriver BiDi connection"


class BiDiClient:
    """A minimal WebDriver BiDi client: commands by id over one websocket, events to a callback."""

    def __init__(
        self,
        ws: aiohttp.ClientWebSocketResponse,
        on_event: Callable[[dict], None],
        on_close: Callable[[], None],
    ) -> None:
        self.ws = ws
        self.on_event = on_event
        self.on_close = on_close
        self.pending: dict[int, asyncio.Future[dict]] = {}
        self.ids = itertools.count(1)
        self.reader = asyncio.create_task(self._read())

    async def _read(self) -> None:
        try:
            async for message in self.ws:
                if message.type != aiohttp.WSMsgType.TEXT:
                    continue
                data = json.loads(message.data)
                future = self.pending.pop(data.get("id"), None) if "id" in data else None
                if future is not None and not future.done():
                    future.set_result(data)
                elif data.get("type") == "event":
                    self.on_event(data)
        finally:
            for future in self.pending.values():
                if not future.done():
                    future.set_exception(
                        EngineError("Firefox closed the WebDriver BiDi connection")
                    )
            self.pending.clear()
            self.on_close()

    async def send(self, method: str, params: dict[str, Any]) -> dict[str, Any]:
        if self.ws.closed:
            raise EngineError(CLOSED)
        key = next(self.ids)
        future: asyncio.Future[dict] = asyncio.get_running_loop().create_future()
        self.pending[key] = future
        await self.ws.send_str(json.dumps({"id": key, "method": method, "params": params}))
        try:
            reply = await future
        finally:
            self.pending.pop(key, None)
        if reply.get("type") == "error":
            raise EngineError(f"{method}: {reply.get('error')}: {reply.get('message')}")
        return reply["result"]

    async def close(self) -> None:
        with contextlib.suppress(Exception):
            await self.ws.close()
        self.reader.cancel()
        with contextlib.suppress(BaseException):
            await self.reader


class FirefoxPage(EnginePage):
    """Firefox (ESR) through its built-in WebDriver BiDi agent; headless, with an X display
    (headless Firefox without one has no WebGL2)."""

    engine = "firefox"

    def __init__(self, executable: Path, *, renderer: str | None, env: dict[str, str]) -> None:
        super().__init__(executable, renderer=renderer, env=env)
        self.process: asyncio.subprocess.Process | None = None
        self.http: aiohttp.ClientSession | None = None
        self.bidi: BiDiClient | None = None
        self.context_id: str | None = None
        self.browser_pid: int | None = None
        self.stderr_tail: list[str] = []
        self._drain: asyncio.Task[None] | None = None

    async def launch(self, timeout: float) -> None:  # noqa: ASYNC109
        profile = self._make_profile()
        (profile / "user.js").write_text(
            "".join(
                f"user_pref({json.dumps(k)}, {json.dumps(v)});\n" for k, v in FIREFOX_PREFS.items()
            )
        )
        self.process = await asyncio.create_subprocess_exec(
            str(self.executable),
            "--headless",
            "--no-remote",
            "--profile",
            str(profile),
            "--remote-debugging-port=0",
            "about:blank",
            env=self.env,
            stdin=asyncio.subprocess.DEVNULL,
            stdout=asyncio.subprocess.DEVNULL,
            stderr=asyncio.subprocess.PIPE,
            start_new_session=True,
            preexec_fn=die_with_parent,
        )
        self.browser_pid = self.process.pid
        url = await self._agent_url(timeout)
        self._drain = asyncio.create_task(self._drain_stderr())
        self.http = aiohttp.ClientSession(timeout=aiohttp.ClientTimeout(total=None))
        async with asyncio.timeout(timeout):
            ws = await self.http.ws_connect(url + "/session", max_msg_size=0)
        self.bidi = BiDiClient(
            ws, self._on_event, lambda: self.on_disconnect and self.on_disconnect()
        )
        session = await self.bidi.send("session.new", {"capabilities": {}})
        caps = session["capabilities"]
        self.version = str(caps.get("browserVersion", "unknown"))
        self.product = f"Firefox/{self.version}"
        self.browser_pid = int(caps.get("moz:processID", self.process.pid))
        await self.bidi.send("session.subscribe", {"events": ["log.entryAdded"]})
        tree = await self.bidi.send("browsingContext.getTree", {"maxDepth": 0})
        self.context_id = tree["contexts"][0]["context"]

    async def _agent_url(self, timeout: float) -> str:  # noqa: ASYNC109
        assert self.process is not None
        assert self.process.stderr is not None
        try:
            async with asyncio.timeout(timeout):
                while True:
                    line = (await self.process.stderr.readline()).decode(errors="replace")
                    if not line:
                        break
                    self.stderr_tail = [*self.stderr_tail[-19:], line.rstrip()]
                    found = re.search(r"WebDriver BiDi listening on (ws://\S+)", line)
                    if found:
                        return found.group(1)
        except TimeoutError:
            pass
        detail = "; ".join(self.stderr_tail[-3:]) or "no output"
        raise EngineError(f"{self.executable} did not start its WebDriver BiDi agent ({detail})")

    async def _drain_stderr(self) -> None:
        assert self.process is not None
        assert self.process.stderr is not None
        while line := await self.process.stderr.readline():
            self.stderr_tail = [*self.stderr_tail[-19:], line.decode(errors="replace").rstrip()]

    def _on_event(self, event: dict[str, Any]) -> None:
        if event.get("method") != "log.entryAdded":
            return
        entry = event["params"]
        if entry.get("type") == "javascript":
            self.console.append(f"pageerror: {entry.get('text')}")
        elif entry.get("level") in ("error", "warn"):
            level = "warning" if entry["level"] == "warn" else "error"
            self.console.append(f"{level}: {entry.get('text')}")

    async def goto(self, url: str, timeout: float) -> None:  # noqa: ASYNC109
        assert self.bidi is not None
        async with asyncio.timeout(timeout):
            await self.bidi.send(
                "browsingContext.navigate",
                {"context": self.context_id, "url": url, "wait": "complete"},
            )

    async def evaluate(self, fn: str, arg: Any = None) -> Any:
        if self.bidi is None:
            raise EngineError("Firefox is not running")
        reply = await self.bidi.send(
            "script.callFunction",
            {
                "functionDeclaration": wrap(fn),
                "arguments": [{"type": "string", "value": json.dumps(arg)}],
                "target": {"context": self.context_id},
                "awaitPromise": True,
                "resultOwnership": "none",
            },
        )
        if reply.get("type") == "exception":  # a syntax error in fn
            details = reply.get("exceptionDetails", {})
            raise EngineError(str(details.get("text", "unknown error")))
        return unwrap(reply["result"]["value"])

    def root_pid(self) -> int | None:
        return self.browser_pid

    def role(self, pid: int, argv: list[str], root: int) -> str:
        # Firefox's child processes end their command line (one string) with their type. With
        # no GPU process (Linux's default) WebGL runs out of the page, in the browser process.
        argv = " ".join(argv).split()
        if pid == root:
            return "browser"
        kind = argv[-1] if argv and "-contentproc" in argv else ""
        if kind == "gpu":
            return "gpu"
        if kind == "tab":
            return "content"
        return "other"

    async def close(self) -> None:
        if self.bidi is not None:
            with contextlib.suppress(Exception):
                async with asyncio.timeout(5):
                    await self.bidi.send("browser.close", {})
            await self.bidi.close()
            self.bidi = None
        if self.http is not None:
            with contextlib.suppress(Exception):
                await self.http.close()
            self.http = None
        if self.process is not None:
            with contextlib.suppress(Exception):
                async with asyncio.timeout(10):
                    await self.process.wait()
            if self.process.returncode is None:
                await asyncio.to_thread(stop_process, self.process.pid)
                with contextlib.suppress(Exception):
                    await self.process.wait()
            self.process = None
        if self._drain is not None:
            self._drain.cancel()
            self._drain = None
        self._remove_profile()


class WebDriverClient:
    """A minimal W3C WebDriver (classic) client: one session, JSON over HTTP."""

    def __init__(self, base: str) -> None:
        self.base = base
        self.http = aiohttp.ClientSession(timeout=aiohttp.ClientTimeout(total=None))
        self.session: str | None = None

    async def request(self, method: str, path: str, body: Any = None) -> Any:
        url = self.base + (f"/session/{self.session}" if self.session else "") + path
        async with self.http.request(method, url, json=body) as response:
            data = await response.json(content_type=None)
        value = data.get("value") if isinstance(data, dict) else None
        if response.status >= 400 or (isinstance(value, dict) and "error" in value):
            error = value if isinstance(value, dict) else {}
            raise EngineError(
                f"WebDriver {method} {path or '/'}: {error.get('error', response.status)}: "
                f"{error.get('message', '')}"
            )
        return value

    async def close(self) -> None:
        await self.http.close()


class WebKitPage(EnginePage):
    """WebKitGTK's MiniBrowser through ``WebKitWebDriver`` (W3C WebDriver), with an X display."""

    engine = "webkit"

    def __init__(self, executable: Path, *, renderer: str | None, env: dict[str, str]) -> None:
        super().__init__(executable, renderer=renderer, env=env)
        self.process: asyncio.subprocess.Process | None = None
        self.client: WebDriverClient | None = None

    async def launch(self, timeout: float) -> None:  # noqa: ASYNC109
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            port = probe.getsockname()[1]
        self.process = await asyncio.create_subprocess_exec(
            str(self.executable),
            f"--port={port}",
            "--host=127.0.0.1",
            env=self.env,
            stdin=asyncio.subprocess.DEVNULL,
            stdout=asyncio.subprocess.DEVNULL,
            stderr=asyncio.subprocess.DEVNULL,
            start_new_session=True,
            preexec_fn=die_with_parent,
        )
        self.client = WebDriverClient(f"http://127.0.0.1:{port}")
        async with asyncio.timeout(timeout):
            while True:
                if self.process.returncode is not None:
                    raise EngineError(f"{self.executable} exited with {self.process.returncode}")
                try:
                    status = await self.client.request("GET", "/status")
                    if status and status.get("ready", True):
                        break
                except (aiohttp.ClientError, EngineError):
                    pass
                await asyncio.sleep(0.05)
            capabilities = {"alwaysMatch": {"webkitgtk:browserOptions": {"args": ["--automation"]}}}
            value = await self.client.request("POST", "/session", {"capabilities": capabilities})
        self.client.session = value["sessionId"]
        caps = value.get("capabilities", {})
        self.version = str(caps.get("browserVersion", "unknown"))
        self.product = f"WebKitGTK/{self.version}"
        # No script time-out: the harness applies its own per call.
        await self.client.request("POST", "/timeouts", {"script": None})

    async def goto(self, url: str, timeout: float) -> None:  # noqa: ASYNC109
        assert self.client is not None
        async with asyncio.timeout(timeout):
            await self.client.request("POST", "/url", {"url": url})

    async def evaluate(self, fn: str, arg: Any = None) -> Any:
        if self.client is None or self.client.session is None:
            raise EngineError("WebKit is not running")
        script = (
            CONSOLE_HOOK
            + "const done = arguments[arguments.length - 1];"
            + "const drain = () => window.__linemapsConsole.splice(0);"
            + f"({wrap(fn)})(arguments[0]).then("
            + "(text) => done([text, drain()]), (e) => done([String(e), drain()]));"
        )
        text, console = await self.client.request(
            "POST", "/execute/async", {"script": script, "args": [json.dumps(arg)]}
        )
        self.console.extend(console)
        return unwrap(text)

    def root_pid(self) -> int | None:
        return self.process.pid if self.process is not None else None

    def role(self, pid: int, argv: list[str], root: int) -> str:
        # WebKitGTK 2.50 runs WebGL inside the web process (no separate GPU process here).
        name = Path(argv[0]).name if argv else ""
        if name == "MiniBrowser":
            return "browser"
        if name == "WebKitGPUProcess":
            return "gpu"
        if name == "WebKitWebProcess":
            return "content"
        return "other"

    async def close(self) -> None:
        if self.client is not None:
            if self.client.session is not None:
                with contextlib.suppress(Exception):
                    async with asyncio.timeout(10):
                        await self.client.request("DELETE", "")
            with contextlib.suppress(Exception):
                await self.client.close()
            self.client = None
        if self.process is not None:
            # The driver leads its own process group: MiniBrowser and its web processes too.
            await asyncio.to_thread(stop_process, self.process.pid)
            with contextlib.suppress(Exception):
                await self.process.wait()
            self.process = None


def executable_for(engine: str, explicit: str | os.PathLike[str] | None = None) -> Path:
    """The binary that starts ``engine``: browser (Chromium, Firefox) or driver (WebKit)."""
    if engine == "chromium":
        # Debian's /usr/bin/chromium is a wrapper script; Playwright drives the real binary.
        return find_executable(
            engine,
            explicit,
            "LINEMAPS_CHROMIUM",
            [
                "/usr/lib/chromium/chromium",
                "/usr/lib/chromium-browser/chromium-browser",
                "chromium",
                "chromium-browser",
                "google-chrome",
                "chrome",
            ],
        )
    if engine == "firefox":
        return find_executable(engine, explicit, "LINEMAPS_FIREFOX", ["firefox-esr", "firefox"])
    if engine == "webkit":
        return find_executable(engine, explicit, "LINEMAPS_WEBKIT_DRIVER", ["WebKitWebDriver"])
    raise ValueError(f"unknown browser {engine!r} (one of {', '.join(ENGINES)})")


def check_choice(engine: str, renderer: str | None) -> str | None:
    """The renderer to ask ``engine`` for (its default for None); ValueError when it has none."""
    if engine not in ENGINES:
        raise ValueError(f"unknown browser {engine!r} (one of {', '.join(ENGINES)})")
    if renderer is None:
        return DEFAULT_RENDERER[engine]
    if renderer not in RENDERERS[engine]:
        raise ValueError(
            f"{engine} has no renderer {renderer!r} (it offers {', '.join(RENDERERS[engine])})"
        )
    return renderer
