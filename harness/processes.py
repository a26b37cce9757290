"""The processes behind a harness, read from ``/proc`` (Linux): for the soak benchmark's memory
figures and for the fault-injection tests, which kill one of them on purpose.

Playwright's driver (a Node process) is a child of the Python process; the browser is the
driver's child, and its helpers (``--type=gpu-process``, ``--type=renderer``, …) are the
browser's descendants.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

PROC = Path("/proc")


@dataclass(frozen=True)
class Process:
    pid: int
    ppid: int
    argv: tuple[str, ...]

    @property
    def kind(self) -> str:
        """``driver``, ``browser``, ``gpu-process``, ``renderer``, ``utility``, … or ``other``."""
        for arg in self.argv[1:]:
            if arg.startswith("--type="):
                return arg.removeprefix("--type=")
        text = " ".join(self.argv)
        if "run-driver" in text:
            return "driver"
        if self.argv and Path(self.argv[0]).name in {"chromium", "chrome", "headless_shell"}:
            return "browser"
        return "other"


def _read(pid: int) -> Process | None:
    try:
        raw = (PROC / str(pid) / "cmdline").read_bytes()
        status = (PROC / str(pid) / "stat").read_text()
    except OSError:
        return None
    # stat: "pid (comm) state ppid ..."; comm may hold spaces and parentheses.
    ppid = int(status.rsplit(")", 1)[1].split()[1])
    argv = tuple(part.decode(errors="replace") for part in raw.split(b"\0") if part)
    if len(argv) == 1:
        # Chromium's helpers rewrite their command line as one space-joined string.
        argv = tuple(argv[0].split(" "))
    return Process(pid, ppid, argv)


def descendants(root: int | None = None) -> list[Process]:
    """Every live process below ``root`` (default: this process), parents before children."""
    root = os.getpid() if root is None else root
    table = [p for p in (_read(int(d.name)) for d in PROC.iterdir() if d.name.isdigit()) if p]
    children: dict[int, list[Process]] = {}
    for p in table:
        children.setdefault(p.ppid, []).append(p)
    out: list[Process] = []
    stack = list(children.get(root, []))
    while stack:
        p = stack.pop(0)
        out.append(p)
        stack.extend(children.get(p.pid, []))
    return out


def find(kind: str, root: int | None = None) -> list[Process]:
    """The processes of one kind below ``root`` (``driver``, ``browser``, ``gpu-process`` …)."""
    return [p for p in descendants(root) if p.kind == kind]


def rss_bytes(pid: int) -> int | None:
    """Resident set size of a process (``VmRSS``), or None when it is gone."""
    try:
        for line in (PROC / str(pid) / "status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None
