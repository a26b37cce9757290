"""Static development server for the Line Segment Maps web app.

Serves the repository's ``web/`` folder (or any ``--root``) read-only over HTTP or,
with ``--cert``/``--key``, HTTPS. Phones need HTTPS for the camera: ``getUserMedia`` only
works in a secure context, and while ``http://localhost`` counts as one, a LAN address
over plain HTTP does not.

Usage::

    python server.py                       # http://127.0.0.1:8000/
    python server.py --port 0              # any free port
    python server.py --host 0.0.0.0 --cert cert.pem --key key.pem

The :func:`create_app` factory is importable without side effects; the Python harness runs
it with :class:`aiohttp.web.AppRunner` and :class:`aiohttp.web.TCPSite` on a free loopback
port (see :func:`make_runner`).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import errno
import ipaddress
import logging
import os
import signal
import socket
import ssl
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

from aiohttp import web
from aiohttp.log import access_logger
from yarl import URL

__all__ = [
    "ACCESS_LOG_KEY",
    "CONTENT_TYPES",
    "DEFAULT_ROOT",
    "ROOT_KEY",
    "content_type_for",
    "create_app",
    "main",
    "make_runner",
]

PROG: Final = "server.py"
DEFAULT_ROOT: Final = Path(__file__).resolve().parent.parent / "web"
DEFAULT_CONTENT_TYPE: Final = "application/octet-stream"

#: Content types by lower-case file suffix. Set explicitly so that serving never depends on
#: the host's mimetypes database (ES modules refuse to load unless served as JavaScript).
CONTENT_TYPES: Final[dict[str, str]] = {
    ".html": "text/html; charset=utf-8",
    ".htm": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".mjs": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".json": "application/json",
    ".map": "application/json",
    ".glsl": "text/plain; charset=utf-8",
    ".frag": "text/plain; charset=utf-8",
    ".vert": "text/plain; charset=utf-8",
    ".png": "image/png",
    ".jpg": "image/jpeg",
    ".jpeg": "image/jpeg",
    ".gif": "image/gif",
    ".webp": "image/webp",
    ".svg": "image/svg+xml",
    ".ico": "image/x-icon",
    ".y4m": "video/x-yuv4mpeg",
    ".webm": "video/webm",
    ".mp4": "video/mp4",
    ".wasm": "application/wasm",
    ".txt": "text/plain; charset=utf-8",
    ".md": "text/markdown; charset=utf-8",
}

#: Headers added to every file response.
FILE_HEADERS: Final[dict[str, str]] = {
    "Cache-Control": "no-cache",
    "X-Content-Type-Options": "nosniff",
}

#: Seconds a connection may stay without a complete request: an idle connection, or one whose
#: request line and headers trickle in (a slow client), is closed after this. aiohttp's
#: keep-alive timer does it, armed from the moment the connection opens (aiohttp >= 3.14.5).
IDLE_TIMEOUT: Final = 15.0

#: Seconds one response may take to reach a client that reads it too slowly.
SEND_TIMEOUT: Final = 60.0

#: One short line per request: client, request line, status, bytes, seconds.
ACCESS_LOG_FORMAT: Final = '%a "%r" %s %b %Tfs'

ROOT_KEY: Final = web.AppKey("root", Path)
"""The resolved folder the app serves."""

ACCESS_LOG_KEY: Final = web.AppKey("access_log", bool)
"""Whether :func:`make_runner` should log each request to the ``aiohttp.access`` logger."""

SEND_TIMEOUT_KEY: Final = web.AppKey("send_timeout", float)
"""Seconds a file response may take to be sent (:data:`SEND_TIMEOUT`)."""


def content_type_for(path: Path) -> str:
    """Return the Content-Type header value for ``path``, judged by its suffix."""
    return CONTENT_TYPES.get(path.suffix.lower(), DEFAULT_CONTENT_TYPE)


def _not_found() -> web.HTTPNotFound:
    return web.HTTPNotFound(headers={"X-Content-Type-Options": "nosniff"})


def _safe_segments(rel: str) -> list[str] | None:
    """Split a decoded URL path into segments, or return ``None`` if it must be refused.

    Refused: backslashes, NUL bytes, ``.``/``..`` and any other segment that starts with a
    dot (hidden files). Empty segments (``//``) are dropped, so the result never forms an
    absolute path when joined onto the root.
    """
    if "\\" in rel or "\x00" in rel:
        return None
    segments = [segment for segment in rel.split("/") if segment]
    if any(segment.startswith(".") for segment in segments):
        return None
    return segments


class _TimedFileResponse(web.FileResponse):
    """A file response that gives up on a client that reads it too slowly."""

    def __init__(self, *args: Any, send_timeout: float, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._send_timeout = send_timeout

    async def prepare(self, request: web.BaseRequest) -> Any:
        try:
            async with asyncio.timeout(self._send_timeout):
                return await super().prepare(request)
        except TimeoutError:
            if request.transport is not None:
                request.transport.abort()
            # aiohttp drops a connection that reset without logging a traceback.
            raise ConnectionResetError("client read too slowly") from None


def _inside(path: Path, root: Path) -> Path | None:
    """Resolve ``path`` (following symlinks) and return it if it still lies under ``root``."""
    try:
        resolved = path.resolve()
    except (OSError, RuntimeError, ValueError):
        return None
    return resolved if resolved.is_relative_to(root) else None


async def _handle_static(request: web.Request) -> web.StreamResponse:
    """Serve one file below the app's root (GET and HEAD).

    A directory serves its ``index.html`` (a directory URL without its trailing slash is
    redirected to the slash form first, so relative links work); there are no listings.
    Anything outside the root, hidden, or missing is a plain 404.
    """
    root = request.app[ROOT_KEY]
    segments = _safe_segments(request.match_info["path"])
    if segments is None:
        raise _not_found()
    try:
        return await _serve_file(request, root, segments)
    except OSError:
        # The filesystem refused the name (ENAMETOOLONG for a segment over 255 bytes or a path
        # over 4,095, EILSEQ, …): there is no such file to serve.
        raise _not_found() from None


async def _serve_file(request: web.Request, root: Path, segments: list[str]) -> web.StreamResponse:
    target = _inside(root.joinpath(*segments), root)
    if target is None:
        raise _not_found()
    if target.is_dir():
        index = _inside(target / "index.html", root)
        if index is None or not index.is_file():
            raise _not_found()
        if not request.path.endswith("/"):
            # Built from the checked segments, so "//host" can never become the target.
            location = URL.build(path="/" + "".join(f"{segment}/" for segment in segments)).raw_path
            if query := request.rel_url.raw_query_string:
                location += f"?{query}"
            raise web.HTTPMovedPermanently(location, headers={"X-Content-Type-Options": "nosniff"})
        target = index
    elif not target.is_file() or request.path.endswith("/"):
        raise _not_found()
    headers = {"Content-Type": content_type_for(target), **FILE_HEADERS}
    return _TimedFileResponse(target, headers=headers, send_timeout=request.app[SEND_TIMEOUT_KEY])


def create_app(
    root: Path | None = None,
    *,
    access_log: bool = True,
    routes: Sequence[web.RouteDef] = (),
    send_timeout: float = SEND_TIMEOUT,
) -> web.Application:
    """Build the static-file application.

    Args:
        root: folder to serve; defaults to the ``web/`` folder next to this file. It is
            resolved once here, and every served path must resolve to a location below it.
        access_log: stored under :data:`ACCESS_LOG_KEY`; :func:`make_runner` honours it.
        routes: extra routes registered before the static catch-all (the Python harness
            serves its image bytes this way).
        send_timeout: seconds a file response may take to reach the client.
            (A plain ``web.AppRunner(app)`` always uses aiohttp's access logger, which only
            prints when the ``aiohttp.access`` logger is enabled for INFO; pass
            ``access_log=None`` to the runner to silence it for good.)

    Returns:
        An application with a single GET/HEAD route for every path.
    """
    app = web.Application()
    app[ROOT_KEY] = (root if root is not None else DEFAULT_ROOT).resolve()
    app[ACCESS_LOG_KEY] = access_log
    app[SEND_TIMEOUT_KEY] = send_timeout
    app.router.add_routes(routes)
    app.router.add_get("/{path:.*}", _handle_static, allow_head=True)
    return app


def make_runner(app: web.Application, **kwargs: Any) -> web.AppRunner:
    """Return an :class:`~aiohttp.web.AppRunner` for ``app`` that honours its log setting.

    Extra keyword arguments are passed to ``AppRunner`` and override the defaults.
    """
    options: dict[str, Any] = {
        "access_log": access_logger if app.get(ACCESS_LOG_KEY, True) else None,
        "access_log_format": ACCESS_LOG_FORMAT,
        "keepalive_timeout": IDLE_TIMEOUT,
    }
    options.update(kwargs)
    return web.AppRunner(app, **options)


def _url_host(host: str) -> str:
    """Format a host for use in a URL (brackets around IPv6 literals)."""
    return f"[{host}]" if ":" in host else host


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _is_wildcard(host: str) -> bool:
    return host in {"0.0.0.0", "::", ""}


def _lan_address() -> str | None:
    """Best guess at this machine's LAN IPv4 address (no packets are sent)."""
    with contextlib.suppress(OSError), socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.connect(("10.255.255.255", 1))
        address = sock.getsockname()[0]
        if not ipaddress.ip_address(address).is_loopback:
            return str(address)
    return None


def _root_label(root: Path) -> str:
    """A short name for the root folder: relative to the working directory when possible."""
    try:
        label = root.relative_to(Path.cwd()).as_posix()
    except ValueError:
        label = root.as_posix()
    return label.rstrip("/") + "/"


def _print_urls(runner: web.AppRunner, host: str, root: Path, tls: bool) -> None:
    """Print where the server listens (with the real bound ports) and any hints."""
    scheme = "https" if tls else "http"
    label = _root_label(root)
    seen: set[str] = set()
    ports: list[int] = []
    for address in runner.addresses:
        bound_host, port = str(address[0]), int(address[1])
        url = f"{scheme}://{_url_host(bound_host)}:{port}/"
        if url in seen:
            continue
        seen.add(url)
        ports.append(port)
        if _is_wildcard(bound_host):
            print(f"Serving {label} at {url} (all interfaces)")
        else:
            print(f"Serving {label} at {url}")
    if _is_wildcard(host) and ports:
        port = ports[0]
        print(f"  on this machine: {scheme}://127.0.0.1:{port}/")
        if (lan := _lan_address()) is not None:
            print(f"  on your network: {scheme}://{lan}:{port}/")
    if not tls and not _is_loopback(host):
        print(
            "  note: phones need HTTPS for the camera (getUserMedia only works in a secure "
            "context; localhost counts, a LAN address over plain HTTP does not). "
            "Use --cert FILE --key FILE."
        )
    sys.stdout.flush()


def _error(message: str) -> None:
    print(f"{PROG}: {message}", file=sys.stderr, flush=True)


def _bind_error(host: str, port: int, exc: OSError) -> str:
    where = f"{_url_host(host)}:{port}"
    if exc.errno == errno.EADDRINUSE:
        return f"cannot listen on {where}: address already in use (try --port 0 for any free port)"
    if exc.errno == errno.EACCES:
        return f"cannot listen on {where}: permission denied (ports below 1024 need root)"
    if isinstance(exc, socket.gaierror):
        return f"cannot listen on {where}: unknown host ({exc.strerror or exc})"
    # asyncio wraps bind errors in a long message; the errno text alone is clearer.
    reason = os.strerror(exc.errno) if exc.errno else str(exc) or type(exc).__name__
    return f"cannot listen on {where}: {reason[:1].lower() + reason[1:]}"


def _load_tls(cert: Path, key: Path) -> ssl.SSLContext | str:
    """Return a server TLS context, or a one-line error message naming the bad file."""
    for kind, path in (("certificate", cert), ("key", key)):
        if not path.is_file():
            return f"{kind} file not found: {path}"
    context = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
    try:
        context.load_cert_chain(certfile=cert, keyfile=key)
    except (ssl.SSLError, OSError) as exc:
        reason = getattr(exc, "reason", None) or exc.strerror or str(exc)
        return f"cannot load certificate {cert} with key {key}: {reason}"
    return context


async def _serve(
    app: web.Application, host: str, port: int, ssl_context: ssl.SSLContext | None
) -> int:
    """Run the app until SIGINT/SIGTERM; return the process exit code."""
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    installed: list[signal.Signals] = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        try:
            loop.add_signal_handler(signum, stop.set)
        except (NotImplementedError, RuntimeError, ValueError):  # e.g. Windows
            continue
        installed.append(signum)

    runner = make_runner(app)
    await runner.setup()
    try:
        site = web.TCPSite(runner, host, port, ssl_context=ssl_context)
        try:
            await site.start()
        except OSError as exc:
            _error(_bind_error(host, port, exc))
            return 3
        _print_urls(runner, host, app[ROOT_KEY], ssl_context is not None)
        await stop.wait()
        return 0
    finally:
        for signum in installed:
            loop.remove_signal_handler(signum)
        await runner.cleanup()


def _parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Serve the Line Segment Maps web app (static files, read-only).",
        epilog=(
            "Phones need HTTPS for the camera: getUserMedia only works in a secure context "
            "(localhost counts; a LAN address over plain HTTP does not)."
        ),
    )
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (127.0.0.1)")
    parser.add_argument(
        "--port", type=int, default=8000, help="port to bind (8000; 0 = any free port)"
    )
    parser.add_argument(
        "--root", type=Path, default=DEFAULT_ROOT, help="folder to serve (the repository's web/)"
    )
    parser.add_argument("--cert", type=Path, metavar="FILE", help="TLS certificate (PEM)")
    parser.add_argument("--key", type=Path, metavar="FILE", help="TLS private key (PEM)")
    args = parser.parse_args(argv)
    if (args.cert is None) != (args.key is None):
        parser.error("--cert and --key must be given together")
    if not 0 <= args.port <= 65535:
        parser.error(f"--port must be between 0 and 65535, not {args.port}")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the exit code.

    Exit codes: 0 after a clean shutdown (Ctrl-C or SIGTERM), 2 for bad arguments, a
    missing root or unusable certificate/key, 3 when the address cannot be bound.
    """
    args = _parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S")

    root: Path = args.root
    if not root.is_dir():
        _error(f"root folder not found: {root}")
        return 2

    ssl_context: ssl.SSLContext | None = None
    if args.cert is not None and args.key is not None:
        loaded = _load_tls(args.cert, args.key)
        if isinstance(loaded, str):
            _error(loaded)
            return 2
        ssl_context = loaded

    app = create_app(root)
    try:
        return asyncio.run(_serve(app, args.host, args.port, ssl_context))
    except KeyboardInterrupt:  # only where signal handlers are unavailable
        return 0


if __name__ == "__main__":
    sys.exit(main())
