"""Tests for server.py: the static file app (in process) and the command line (subprocess)."""

from __future__ import annotations

import asyncio
import contextlib
import os
import queue
import shutil
import signal
import socket
import ssl
import subprocess
import sys
import threading
import urllib.error
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from aiohttp import web as aiohttp_web
from aiohttp.test_utils import TestClient

import server

REPO = Path(__file__).resolve().parent.parent
SERVER_PY = REPO / "server.py"
SECRET = "TOP-SECRET-0xC0FFEE"
TIMEOUT = 10.0

PNG_BYTES = b"\x89PNG\r\n\x1a\n" + bytes(range(64))
INDEX_HTML = "<!doctype html><title>tmp root</title><h1>hello</h1>\n"
Y4M_BYTES = b"YUV4MPEG2 W2 H2 F30:1 Ip A1:1 C420jpeg\nFRAME\n" + bytes(6)

posix_only = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals and symlinks")


# --------------------------------------------------------------------------- fixtures


@pytest.fixture
def site(tmp_path: Path) -> Path:
    """A web root in ``tmp_path/web`` with secrets and symlink traps beside it."""
    root = tmp_path / "web"
    (root / "lib").mkdir(parents=True)
    (root / "shaders").mkdir()
    (root / "sub").mkdir()
    (root / "empty").mkdir()
    (root / "noindex").mkdir()
    (root / ".hidden").mkdir()

    (root / "index.html").write_text(INDEX_HTML, encoding="utf-8")
    (root / "app.js").write_text("export const answer = 42;\n", encoding="utf-8")
    (root / "lib" / "mod.mjs").write_text("export default 1;\n", encoding="utf-8")
    (root / "style.css").write_text("body { margin: 0; }\n", encoding="utf-8")
    (root / "shaders" / "edge.glsl").write_text("#version 300 es\n", encoding="utf-8")
    (root / "shaders" / "a.frag").write_text("void main() {}\n", encoding="utf-8")
    (root / "shaders" / "a.vert").write_text("void main() {}\n", encoding="utf-8")
    (root / "img.png").write_bytes(PNG_BYTES)
    (root / "data.json").write_text('{"ok": true}\n', encoding="utf-8")
    (root / "clip.y4m").write_bytes(Y4M_BYTES)
    (root / "icon.svg").write_text("<svg xmlns='http://www.w3.org/2000/svg'/>", encoding="utf-8")
    (root / "notes.md").write_text("# notes\n", encoding="utf-8")
    (root / "readme.txt").write_text("plain\n", encoding="utf-8")
    (root / "blob.bin").write_bytes(b"\x00\x01\x02")
    (root / "noext").write_bytes(b"raw")
    (root / "module.wasm").write_bytes(b"\x00asm\x01\x00\x00\x00")
    (root / "sub" / "index.html").write_text("<p>sub index</p>\n", encoding="utf-8")
    (root / "sub" / "page.html").write_text("<p>sub page</p>\n", encoding="utf-8")
    (root / "noindex" / "file.txt").write_text("inside noindex\n", encoding="utf-8")
    (root / ".env").write_text(f"{SECRET}\n", encoding="utf-8")
    (root / ".hidden" / "file.txt").write_text(f"{SECRET}\n", encoding="utf-8")

    # Secrets outside the root, named like the repo's own files.
    for name in ("pyproject.toml", "server.py", "secret.txt"):
        (tmp_path / name).write_text(f"{SECRET}\n", encoding="utf-8")
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.txt").write_text(f"{SECRET}\n", encoding="utf-8")
    (outside / "index.html").write_text(f"{SECRET}\n", encoding="utf-8")

    if sys.platform != "win32":
        (root / "link.txt").symlink_to(tmp_path / "secret.txt")
        (root / "linkdir").symlink_to(outside, target_is_directory=True)
        (root / "alias.js").symlink_to(root / "app.js")  # inside the root: allowed
    return root


@pytest.fixture
async def client(aiohttp_client, site: Path) -> TestClient:
    """A test client for ``create_app(site)``."""
    return await aiohttp_client(server.create_app(site, access_log=False))


@dataclass
class RawResponse:
    status: int
    headers: dict[str, str]
    body: bytes


async def raw_get(client: TestClient, target: str, method: str = "GET") -> RawResponse:
    """Send ``target`` byte for byte (no client-side normalisation) and read the reply."""
    assert client.host is not None
    assert client.port is not None

    async def exchange() -> bytes:
        reader, writer = await asyncio.open_connection(client.host, client.port)
        try:
            request = f"{method} {target} HTTP/1.1\r\nHost: test\r\nConnection: close\r\n\r\n"
            writer.write(request.encode("latin-1"))
            await writer.drain()
            return await reader.read()
        finally:
            writer.close()
            with contextlib.suppress(OSError):
                await writer.wait_closed()

    data = await asyncio.wait_for(exchange(), TIMEOUT)
    head, _, body = data.partition(b"\r\n\r\n")
    status_line, *header_lines = head.decode("latin-1").split("\r\n")
    headers = {}
    for line in header_lines:
        name, _, value = line.partition(":")
        headers[name.strip().lower()] = value.strip()
    return RawResponse(int(status_line.split()[1]), headers, body)


# --------------------------------------------------------------------------- factory


def test_create_app_defaults_to_web_folder() -> None:
    app = server.create_app()
    assert app[server.ROOT_KEY] == (REPO / "web").resolve()
    assert app[server.ACCESS_LOG_KEY] is True
    assert server.create_app(access_log=False)[server.ACCESS_LOG_KEY] is False


def test_create_app_resolves_root(site: Path) -> None:
    app = server.create_app(site / "sub" / "..")
    assert app[server.ROOT_KEY] == site.resolve()


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("a.HTML", "text/html; charset=utf-8"),
        ("a.js", "text/javascript; charset=utf-8"),
        ("a.mjs", "text/javascript; charset=utf-8"),
        ("a.glsl", "text/plain; charset=utf-8"),
        ("a.y4m", "video/x-yuv4mpeg"),
        ("a.webm", "video/webm"),
        ("a.mp4", "video/mp4"),
        ("a.jpg", "image/jpeg"),
        ("a.jpeg", "image/jpeg"),
        ("a.gif", "image/gif"),
        ("a.webp", "image/webp"),
        ("a.ico", "image/x-icon"),
        ("a.unknown", "application/octet-stream"),
        ("Makefile", "application/octet-stream"),
    ],
)
def test_content_type_table(name: str, expected: str) -> None:
    assert server.content_type_for(Path(name)) == expected


# --------------------------------------------------------------------------- static files


@pytest.mark.parametrize(
    ("path", "content_type", "file"),
    [
        ("/index.html", "text/html; charset=utf-8", "index.html"),
        ("/app.js", "text/javascript; charset=utf-8", "app.js"),
        ("/lib/mod.mjs", "text/javascript; charset=utf-8", "lib/mod.mjs"),
        ("/style.css", "text/css; charset=utf-8", "style.css"),
        ("/shaders/edge.glsl", "text/plain; charset=utf-8", "shaders/edge.glsl"),
        ("/shaders/a.frag", "text/plain; charset=utf-8", "shaders/a.frag"),
        ("/shaders/a.vert", "text/plain; charset=utf-8", "shaders/a.vert"),
        ("/img.png", "image/png", "img.png"),
        ("/data.json", "application/json", "data.json"),
        ("/clip.y4m", "video/x-yuv4mpeg", "clip.y4m"),
        ("/icon.svg", "image/svg+xml", "icon.svg"),
        ("/notes.md", "text/markdown; charset=utf-8", "notes.md"),
        ("/readme.txt", "text/plain; charset=utf-8", "readme.txt"),
        ("/module.wasm", "application/wasm", "module.wasm"),
        ("/blob.bin", "application/octet-stream", "blob.bin"),
        ("/noext", "application/octet-stream", "noext"),
        ("/noindex/file.txt", "text/plain; charset=utf-8", "noindex/file.txt"),
        ("/sub/page.html", "text/html; charset=utf-8", "sub/page.html"),
    ],
)
async def test_static_file_and_content_type(
    client: TestClient, site: Path, path: str, content_type: str, file: str
) -> None:
    resp = await client.get(path)
    assert resp.status == 200
    assert resp.headers["Content-Type"] == content_type
    assert resp.headers["Cache-Control"] == "no-cache"
    assert resp.headers["X-Content-Type-Options"] == "nosniff"
    assert "ETag" in resp.headers
    assert "Last-Modified" in resp.headers
    assert await resp.read() == (site / file).read_bytes()


async def test_root_serves_index(client: TestClient) -> None:
    resp = await client.get("/")
    assert resp.status == 200
    assert resp.headers["Content-Type"] == "text/html; charset=utf-8"
    assert await resp.text() == INDEX_HTML


async def test_query_string_is_ignored(client: TestClient) -> None:
    resp = await client.get("/app.js?v=123")
    assert resp.status == 200
    assert resp.headers["Content-Type"] == "text/javascript; charset=utf-8"


async def test_subdirectory_index(client: TestClient) -> None:
    resp = await client.get("/sub/")
    assert resp.status == 200
    assert await resp.text() == "<p>sub index</p>\n"


async def test_directory_without_slash_redirects(client: TestClient) -> None:
    resp = await client.get("/sub", allow_redirects=False)
    assert resp.status == 301
    assert resp.headers["Location"] == "/sub/"
    resp = await client.get("/sub?x=1&y=%20", allow_redirects=False)
    assert resp.status == 301
    assert resp.headers["Location"] == "/sub/?x=1&y=%20"


async def test_redirect_is_never_protocol_relative(client: TestClient) -> None:
    resp = await raw_get(client, "//sub")
    assert resp.status == 301
    assert resp.headers["location"] == "/sub/"


@pytest.mark.parametrize("path", ["/empty/", "/empty", "/noindex/", "/noindex", "/lib/"])
async def test_no_directory_listing(client: TestClient, path: str) -> None:
    resp = await client.get(path, allow_redirects=False)
    assert resp.status == 404
    body = await resp.text()
    assert "file.txt" not in body
    assert "mod.mjs" not in body


@pytest.mark.parametrize("path", ["/missing.js", "/sub/missing.html", "/app.js/", "/app.js/x"])
async def test_missing_is_404(client: TestClient, path: str) -> None:
    resp = await client.get(path)
    assert resp.status == 404


async def test_post_not_allowed(client: TestClient) -> None:
    resp = await client.post("/index.html", data=b"x")
    assert resp.status == 405


async def test_head_has_same_headers_and_no_body(client: TestClient) -> None:
    get = await client.get("/app.js")
    get_body = await get.read()
    head = await client.head("/app.js")
    assert head.status == 200
    assert await head.read() == b""
    for name in (
        "Content-Type",
        "Content-Length",
        "ETag",
        "Last-Modified",
        "Cache-Control",
        "X-Content-Type-Options",
        "Accept-Ranges",
    ):
        assert head.headers[name] == get.headers[name], name
    assert int(head.headers["Content-Length"]) == len(get_body)


async def test_head_raw_has_no_body(client: TestClient) -> None:
    resp = await raw_get(client, "/img.png", method="HEAD")
    assert resp.status == 200
    assert resp.headers["content-type"] == "image/png"
    assert resp.headers["content-length"] == str(len(PNG_BYTES))
    assert resp.body == b""


async def test_if_none_match_gives_304(client: TestClient) -> None:
    first = await client.get("/data.json")
    etag = first.headers["ETag"]
    resp = await client.get("/data.json", headers={"If-None-Match": etag})
    assert resp.status == 304
    assert await resp.read() == b""
    assert resp.headers["ETag"] == etag
    head = await client.head("/data.json", headers={"If-None-Match": etag})
    assert head.status == 304
    other = await client.get("/data.json", headers={"If-None-Match": '"nope"'})
    assert other.status == 200
    assert await other.read() == b'{"ok": true}\n'


async def test_if_modified_since_gives_304(client: TestClient, site: Path) -> None:
    first = await client.get("/clip.y4m")
    last_modified = first.headers["Last-Modified"]
    resp = await client.get("/clip.y4m", headers={"If-Modified-Since": last_modified})
    assert resp.status == 304
    assert await resp.read() == b""
    # Once the file changes, the old date no longer matches.
    later = (site / "clip.y4m").stat().st_mtime + 10
    os.utime(site / "clip.y4m", (later, later))
    again = await client.get("/clip.y4m", headers={"If-Modified-Since": last_modified})
    assert again.status == 200
    assert await again.read() == Y4M_BYTES


async def test_range_request(client: TestClient) -> None:
    resp = await client.get("/img.png", headers={"Range": "bytes=0-7"})
    assert resp.status == 206
    assert await resp.read() == PNG_BYTES[:8]
    assert resp.headers["Content-Type"] == "image/png"


# --------------------------------------------------------------------------- path safety

TRAVERSALS = [
    "/../pyproject.toml",
    "/../secret.txt",
    "/%2e%2e/server.py",
    "/%2E%2E/server.py",
    "/%2e%2e%2fserver.py",
    "/%2e%2e%2Fsecret.txt",
    "/sub/../../secret.txt",
    "/sub/%2e%2e/%2e%2e/secret.txt",
    "/./../secret.txt",
    "/..",
    "/../",
    "//etc/passwd",
    "/%2fetc/passwd",
    "/..%5cserver.py",
    "/..\\secret.txt",
    "/%5c..%5csecret.txt",
    "/sub%5c..%5c..%5csecret.txt",
    "/%00",
    "/index.html%00.js",
    "/app.js%00",
]


@pytest.mark.parametrize("target", TRAVERSALS)
async def test_traversal_is_404(client: TestClient, target: str) -> None:
    resp = await raw_get(client, target)
    assert resp.status == 404, resp
    assert SECRET.encode() not in resp.body
    assert b"root:" not in resp.body


@pytest.mark.parametrize("target", ["/../secret.txt", "/%2e%2e/server.py", "/sub/../../secret.txt"])
async def test_traversal_via_client_is_404(client: TestClient, target: str) -> None:
    resp = await client.get(target)
    assert resp.status == 404
    assert SECRET not in await resp.text()


async def test_resolve_check_alone_stops_traversal(
    aiohttp_client, site: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The resolve()/is_relative_to() check holds even without the segment filter."""
    monkeypatch.setattr(server, "_safe_segments", lambda rel: [s for s in rel.split("/") if s])
    client = await aiohttp_client(server.create_app(site, access_log=False))
    for target in [*TRAVERSALS, "/link.txt", "/linkdir/secret.txt"]:
        resp = await raw_get(client, target)
        assert resp.status == 404, target
        assert SECRET.encode() not in resp.body, target


async def test_absolute_path_of_secret_is_404(client: TestClient, site: Path) -> None:
    secret = (site.parent / "secret.txt").resolve().as_posix()
    for target in (f"/{secret}", f"/%2f{secret.lstrip('/')}", f"/..{secret}"):
        resp = await raw_get(client, target)
        assert resp.status == 404, target
        assert SECRET.encode() not in resp.body


@posix_only
@pytest.mark.parametrize(
    "target",
    ["/link.txt", "/linkdir/secret.txt", "/linkdir/", "/linkdir", "/linkdir/index.html"],
)
async def test_symlink_out_of_root_is_404(client: TestClient, target: str) -> None:
    resp = await raw_get(client, target)
    assert resp.status == 404
    assert SECRET.encode() not in resp.body
    head = await raw_get(client, target, method="HEAD")
    assert head.status == 404


@posix_only
async def test_symlink_inside_root_is_served(client: TestClient) -> None:
    resp = await client.get("/alias.js")
    assert resp.status == 200
    assert resp.headers["Content-Type"] == "text/javascript; charset=utf-8"
    assert await resp.text() == "export const answer = 42;\n"


@pytest.mark.parametrize(
    "target", ["/.env", "/.hidden/file.txt", "/.hidden/", "/sub/.env", "/%2eenv", "/.%65nv"]
)
async def test_dotfiles_are_404(client: TestClient, target: str) -> None:
    resp = await raw_get(client, target)
    assert resp.status == 404
    assert SECRET.encode() not in resp.body


async def test_error_responses_have_nosniff(client: TestClient) -> None:
    resp = await client.get("/missing.js")
    assert resp.status == 404
    assert resp.headers["X-Content-Type-Options"] == "nosniff"


# --------------------------------------------------------------------------- real web root


async def test_real_web_root_serves_index(aiohttp_client) -> None:
    if not (server.DEFAULT_ROOT / "index.html").is_file():
        pytest.skip("web/index.html does not exist yet")
    client = await aiohttp_client(server.create_app(access_log=False))
    resp = await client.get("/")
    assert resp.status == 200
    assert resp.headers["Content-Type"] == "text/html; charset=utf-8"
    assert (await resp.text()).strip()


# --------------------------------------------------------------------------- command line


class ServerProcess:
    """``python server.py`` in a subprocess; stdout lines are read on a thread."""

    def __init__(self, args: list[str], stderr_path: Path) -> None:
        self._stderr_file = open(stderr_path, "w+b")  # noqa: SIM115 - closed in close()
        self.stderr_path = stderr_path
        self.proc = subprocess.Popen(
            [sys.executable, str(SERVER_PY), *args],
            cwd=REPO,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=self._stderr_file,
            text=True,
        )
        self.lines: queue.Queue[str | None] = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line)
        self.lines.put(None)

    def wait_for_line(self, prefix: str, timeout: float = TIMEOUT) -> str:
        """Return the first stdout line that starts with ``prefix``."""
        while True:
            try:
                line = self.lines.get(timeout=timeout)
            except queue.Empty:
                pytest.fail(f"no {prefix!r} line within {timeout}s; stderr: {self.stderr()}")
            if line is None:
                pytest.fail(f"server exited ({self.proc.poll()}) early; stderr: {self.stderr()}")
            if line.startswith(prefix):
                return line.strip()

    def stderr(self) -> str:
        self._stderr_file.flush()
        return self.stderr_path.read_text(encoding="utf-8", errors="replace")

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(timeout=TIMEOUT)
        self._reader.join(timeout=TIMEOUT)
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self._stderr_file.close()


@pytest.fixture
def spawn(tmp_path: Path) -> Iterator[type[ServerProcess]]:
    """Start server processes; every one is killed at the end of the test."""
    started: list[ServerProcess] = []

    class Spawn(ServerProcess):
        def __init__(self, args: list[str]) -> None:
            super().__init__(args, tmp_path / f"stderr-{len(started)}.txt")
            started.append(self)

    try:
        yield Spawn  # type: ignore[misc]
    finally:
        for process in started:
            process.close()


def run_server(*args: str, timeout: float = 30) -> subprocess.CompletedProcess[str]:
    """Run ``python server.py ARGS`` to completion (for the failing cases)."""
    return subprocess.run(
        [sys.executable, str(SERVER_PY), *args],
        cwd=REPO,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def url_from(line: str) -> str:
    """Pull the URL out of a ``Serving ROOT at URL`` line."""
    url = line.split(" at ", 1)[1].split()[0]
    assert url.endswith("/")
    return url


def fetch(url: str, context: ssl.SSLContext | None = None) -> tuple[int, str, bytes]:
    with urllib.request.urlopen(url, timeout=TIMEOUT, context=context) as resp:
        return resp.status, resp.headers["Content-Type"], resp.read()


@posix_only
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_main_serves_and_stops_cleanly(
    spawn: type[ServerProcess], site: Path, signum: signal.Signals
) -> None:
    process = spawn(["--port", "0", "--root", str(site)])
    line = process.wait_for_line("Serving ")
    url = url_from(line)
    assert url.startswith("http://127.0.0.1:")
    port = int(url.rsplit(":", 1)[1].rstrip("/"))
    assert port > 0

    status, content_type, body = fetch(url)
    assert status == 200
    assert content_type == "text/html; charset=utf-8"
    assert body.decode() == INDEX_HTML
    status, content_type, _ = fetch(url + "app.js")
    assert content_type == "text/javascript; charset=utf-8"

    process.proc.send_signal(signum)
    assert process.proc.wait(timeout=TIMEOUT) == 0
    stderr = process.stderr()
    assert "Traceback" not in stderr
    # One access-log line per request.
    assert stderr.count('"GET / HTTP/1.1" 200') == 1, stderr
    assert stderr.count('"GET /app.js HTTP/1.1" 200') == 1, stderr


def test_main_busy_port_exits_3() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        result = run_server("--port", str(port))
    assert result.returncode == 3, result
    assert "already in use" in result.stderr
    assert f"127.0.0.1:{port}" in result.stderr
    assert "--port 0" in result.stderr
    assert "Traceback" not in result.stderr
    assert "Serving" not in result.stdout


def test_main_bad_host_exits_3() -> None:
    result = run_server("--host", "no-such-host.invalid", "--port", "0")
    assert result.returncode == 3, result
    assert "cannot listen on no-such-host.invalid:0" in result.stderr
    assert "Traceback" not in result.stderr


def make_certificate(directory: Path) -> tuple[Path, Path]:
    """Make a throw-away self-signed certificate for localhost / 127.0.0.1."""
    openssl = shutil.which("openssl")
    if openssl is None:
        pytest.skip("openssl command not found")
    cert, key = directory / "c.pem", directory / "k.pem"
    # fmt: off
    command = [
        openssl, "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-subj", "/CN=localhost",
        "-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1", "-days", "1",
        "-keyout", str(key), "-out", str(cert),
    ]
    # fmt: on
    result = subprocess.run(
        command, cwd=directory, capture_output=True, text=True, timeout=60, check=False
    )
    if result.returncode != 0:
        pytest.skip(f"openssl could not make a certificate: {result.stderr.strip()}")
    return cert, key


@posix_only
def test_main_https(spawn: type[ServerProcess], site: Path, tmp_path: Path) -> None:
    cert, key = make_certificate(tmp_path)
    process = spawn(["--port", "0", "--root", str(site), "--cert", str(cert), "--key", str(key)])
    url = url_from(process.wait_for_line("Serving "))
    assert url.startswith("https://127.0.0.1:")

    context = ssl.create_default_context(cafile=str(cert))
    status, content_type, body = fetch(url, context)
    assert status == 200
    assert content_type == "text/html; charset=utf-8"
    assert body.decode() == INDEX_HTML

    # A client that does not trust the certificate is refused.
    with pytest.raises(urllib.error.URLError):
        fetch(url, ssl.create_default_context())

    process.proc.send_signal(signal.SIGINT)
    assert process.proc.wait(timeout=TIMEOUT) == 0
    assert "Traceback" not in process.stderr()


@pytest.mark.parametrize(
    ("cert", "key", "named"),
    [
        ("missing-cert.pem", "key.pem", "missing-cert.pem"),  # no certificate file
        ("cert.pem", "nokey.pem", "nokey.pem"),  # no key file
        ("garbage-cert.pem", "garbage-key.pem", "garbage-cert.pem"),  # both exist, neither parses
    ],
)
def test_main_bad_cert_or_key_exits_2_naming_it(
    tmp_path: Path, cert: str, key: str, named: str
) -> None:
    """A certificate or key that is missing or does not parse: exit 2 and one line naming it."""
    for name, text in ((cert, "not a cert\n"), (key, "not a key\n")):
        if not name.startswith(("missing", "no")):
            (tmp_path / name).write_text(text, encoding="utf-8")
    result = run_server("--port", "0", "--cert", str(tmp_path / cert), "--key", str(tmp_path / key))
    assert result.returncode == 2, result
    assert named in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_main_cert_without_key_exits_2(tmp_path: Path) -> None:
    result = run_server("--cert", str(tmp_path / "c.pem"))
    assert result.returncode == 2
    assert "--key" in result.stderr
    assert "Traceback" not in result.stderr


def test_main_missing_root_exits_2(tmp_path: Path) -> None:
    result = run_server("--port", "0", "--root", str(tmp_path / "nowhere"))
    assert result.returncode == 2
    assert "nowhere" in result.stderr
    assert "Traceback" not in result.stderr


# --------------------------------------------------------------------------- hostile clients
# (issue 20, finding 6: ENAMETOOLONG was a 500 with a traceback; idle and slow connections were
# never closed)


@pytest.mark.parametrize(
    "path",
    ["/" + "a" * 300, "/" + "/".join(["b" * 200] * 25), "/" + "c" * 256 + "/index.html"],
    ids=["segment-300", "path-5000", "dir-256"],
)
async def test_names_the_filesystem_refuses_are_404(
    client: TestClient, path: str, caplog: pytest.LogCaptureFixture
) -> None:
    response = await client.get(path)
    assert response.status == 404
    assert "Traceback" not in caplog.text
    assert "Error handling request" not in caplog.text


async def _open_raw(port: int) -> tuple[asyncio.StreamReader, asyncio.StreamWriter]:
    return await asyncio.open_connection("127.0.0.1", port)


async def _closed_within(reader: asyncio.StreamReader, seconds: float) -> bool:
    """True when the server closes the connection (EOF or reset) within ``seconds``."""
    try:
        async with asyncio.timeout(seconds):
            while await reader.read(4096):
                pass
    except TimeoutError:
        return False
    except ConnectionError:
        return True
    return True


async def test_idle_and_slow_clients_are_disconnected(
    site: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(server, "IDLE_TIMEOUT", 1.0)  # 15 s in use; the same code path
    runner = server.make_runner(server.create_app(site, access_log=False))
    await runner.setup()
    tcp = aiohttp_web.TCPSite(runner, "127.0.0.1", 0)
    await tcp.start()
    port = runner.addresses[0][1]
    try:
        # A connection that never sends a byte.
        idle_reader, idle_writer = await _open_raw(port)
        # A client that trickles its request line and headers a byte at a time (slowloris).
        slow_reader, slow_writer = await _open_raw(port)

        async def trickle() -> None:
            with contextlib.suppress(ConnectionError):
                for byte in b"GET /index.html HTTP/1.1\r\nHost: x\r\nX-Slow: " + b"a" * 100:
                    slow_writer.write(bytes([byte]))
                    await slow_writer.drain()
                    await asyncio.sleep(0.05)

        feeder = asyncio.create_task(trickle())
        assert await _closed_within(idle_reader, 5.0), "an idle connection stayed open"
        assert await _closed_within(slow_reader, 5.0), "a slow client's connection stayed open"
        feeder.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await feeder
        # A normal client is served as before.
        reader, writer = await _open_raw(port)
        writer.write(b"GET /index.html HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        await writer.drain()
        reply = await asyncio.wait_for(reader.read(), 5.0)
        assert reply.startswith(b"HTTP/1.1 200")
        assert INDEX_HTML.encode() in reply
        for w in (idle_writer, slow_writer, writer):
            w.close()
    finally:
        await runner.cleanup()


async def test_a_client_that_never_reads_is_dropped(site: Path) -> None:
    (site / "big.bin").write_bytes(os.urandom(1 << 20) * 32)  # more than the socket buffers
    runner = server.make_runner(server.create_app(site, access_log=False, send_timeout=1.0))
    await runner.setup()
    tcp = aiohttp_web.TCPSite(runner, "127.0.0.1", 0)
    await tcp.start()
    port = runner.addresses[0][1]
    try:
        reader, writer = await _open_raw(port)
        writer.write(b"GET /big.bin HTTP/1.1\r\nHost: x\r\n\r\n")
        await writer.drain()
        writer.transport.pause_reading()
        await asyncio.sleep(2.5)  # not reading: the server's send blocks, then times out
        writer.transport.resume_reading()
        received = 0
        with contextlib.suppress(ConnectionError):
            async with asyncio.timeout(10.0):
                while chunk := await reader.read(1 << 20):
                    received += len(chunk)
        assert received < 32 << 20, "the whole file went out: the client was never dropped"
        writer.close()
    finally:
        await runner.cleanup()
