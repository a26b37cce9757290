"""A private X display (Xvfb) for the engines that need one, and process bookkeeping.

Firefox and WebKitGTK only get a WebGL2 context when an X display is set, and Chromium only
renders through ANGLE on Mesa (llvmpipe) with one; without it Chromium silently falls back to
SwiftShader. When no ``$DISPLAY`` is set the harness starts its own Xvfb on a display number
that Xvfb picks itself (``-displayfd``: no race with other X servers on the machine) and stops
it by its pid when the harness closes — also on errors and Ctrl-C.

Every process the harness starts gets ``PR_SET_PDEATHSIG``: should the Python process itself be
killed (``kill -9``, where no ``finally`` runs), the kernel sends SIGTERM to Xvfb and to the
browser or driver, so nothing is left behind.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import select
import shutil
import signal
import subprocess
import time
from pathlib import Path

XVFB_HINT = "install it with `apt-get install xvfb`"
_PR_SET_PDEATHSIG = 1


class DisplayError(RuntimeError):
    """Xvfb is missing or did not start."""


def die_with_parent() -> None:
    """``preexec_fn``: the child gets SIGTERM when the thread that started it dies."""
    with contextlib.suppress(Exception):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def find_xvfb() -> Path:
    found = shutil.which("Xvfb")
    if found is None:
        raise DisplayError(f"no Xvfb found (an X display is needed): {XVFB_HINT}")
    return Path(found)


class Xvfb:
    """``with Xvfb() as display:`` a running virtual X server; ``display.name`` is ``":N"``."""

    def __init__(self, *, size: str = "1280x1024x24", timeout: float = 15.0) -> None:
        self.executable = find_xvfb()
        self.size = size
        self.timeout = timeout
        self.name: str | None = None
        self.process: subprocess.Popen[bytes] | None = None

    def start(self) -> str:
        read_end, write_end = os.pipe()
        try:
            self.process = subprocess.Popen(
                [
                    str(self.executable),
                    "-displayfd",
                    str(write_end),
                    "-screen",
                    "0",
                    self.size,
                    "-nolisten",
                    "tcp",
                ],
                pass_fds=(write_end,),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,  # Ctrl-C reaches Python, which stops Xvfb in order
                preexec_fn=die_with_parent,  # SIGTERM should Python die
            )
        finally:
            os.close(write_end)
        try:
            # Xvfb writes the display number it bound, then a newline, once it accepts clients.
            number = b""
            deadline = time.monotonic() + self.timeout
            while not number.endswith(b"\n"):
                left = deadline - time.monotonic()
                ready, _, _ = select.select([read_end], [], [], max(0.0, left))
                chunk = os.read(read_end, 16) if ready else b""
                if not chunk:
                    code = self.process.poll()
                    self.stop()
                    why = f"exited with {code}" if code is not None else "timed out"
                    raise DisplayError(f"Xvfb did not start ({why})")
                number += chunk
        finally:
            os.close(read_end)
        self.name = f":{int(number)}"
        return self.name

    def stop(self) -> None:
        """Stops Xvfb by its pid; never raises."""
        process, self.process = self.process, None
        if process is None:
            return
        stop_process(process.pid, process)
        self.name = None

    def __enter__(self) -> Xvfb:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def stop_process(
    pid: int, process: subprocess.Popen[bytes] | None = None, grace: float = 5.0
) -> None:
    """SIGTERM to ``pid``'s process group (it leads one), SIGKILL after ``grace``; reaped."""
    for sig, wait in ((signal.SIGTERM, grace), (signal.SIGKILL, 2.0)):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(pid, sig)
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            if process is not None:
                if process.poll() is not None:
                    return
            elif not _alive(pid):
                return
            time.sleep(0.02)


def reap(pids: list[int], grace: float = 5.0) -> None:
    """Waits until ``pids`` have exited; SIGKILL to those still there after ``grace``."""
    deadline = time.monotonic() + grace
    while time.monotonic() < deadline:
        pids = [pid for pid in pids if _running(pid)]
        if not pids:
            return
        time.sleep(0.02)
    for pid in pids:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.kill(pid, signal.SIGKILL)


def _running(pid: int) -> bool:
    """True while ``pid`` exists and is no zombie (a zombie has exited; its parent reaps it)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _alive(pid: int) -> bool:
    try:
        with contextlib.suppress(ChildProcessError):
            if os.waitpid(pid, os.WNOHANG)[0] == pid:
                return False
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def process_tree(root: int) -> list[tuple[int, list[str]]]:
    """``root`` and all its live descendants, each as (pid, command line), read from /proc.

    Zombies are left out (and so are their children, re-parented elsewhere anyway)."""
    children: dict[int, list[int]] = {}
    zombies: set[int] = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        # The command name in parentheses may hold spaces: state and ppid follow the last ')'.
        state, ppid = stat.rsplit(")", 1)[1].split()[:2]
        if state == "Z":
            # A zombie has exited and holds nothing but its exit status, until its parent
            # (e.g. WebKitWebDriver for MiniBrowser) reaps it: not a process left running.
            zombies.add(int(entry.name))
        children.setdefault(int(ppid), []).append(int(entry.name))
    found: list[tuple[int, list[str]]] = []
    todo = [root]
    while todo:
        pid = todo.pop()
        if pid in zombies:
            continue
        try:
            raw = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        found.append((pid, [part.decode(errors="replace") for part in raw.split(b"\0") if part]))
        todo.extend(children.get(pid, []))
    return found
