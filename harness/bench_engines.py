"""The per-engine speed table of ``python -m harness bench``: the same frames in every engine.

Every engine of the matrix (:data:`harness.engines.MATRIX`) gets its own browser; all of them
are open at once and the timed frames are taken in rounds, engine after engine, so that a
machine that slows down or speeds up during the run affects every engine alike. Each row names
the renderer string that engine reported, and how far its line list is from the NumPy twin's.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from . import reference
from .browser import Harness, HarnessError
from .engines import MATRIX

ENGINES_BEGIN = (
    "<!-- bench:engines:begin (python -m harness bench --engines-only rewrites this) -->"
)
ENGINES_END = "<!-- bench:engines:end -->"
ROUNDS = 3


@dataclass
class EngineSpeed:
    """Median ms per frame of one engine at one size (``detect``; ``detectAsync`` total)."""

    engine: str
    product: str
    renderer: str
    width: int
    height: int
    pipeline_ms: float
    total_ms: float
    async_ms: float
    frames: int
    segments: int
    same_counts: bool  # the line list has NumPy's length and integer fields
    worst: dict[str, float]  # largest |difference| from NumPy per float field that differs


def _median(values: Sequence[float]) -> float:
    return float(np.median(np.asarray(values, dtype=np.float64))) if values else float("nan")


def compare(gpu: np.ndarray, cpu: np.ndarray) -> tuple[bool, dict[str, float]]:
    """(same length and integer fields, max |Δ| per float field that is not exact)."""
    if gpu.shape != cpu.shape:
        return False, {}
    ints = ("bin", "polarity", "atoms")
    same = all(
        np.array_equal(gpu[:, i], cpu[:, i]) for i, f in enumerate(reference.FIELDS) if f in ints
    )
    worst = {}
    for i, name in enumerate(reference.FIELDS):
        if name in ints:
            continue
        diff = np.abs(gpu[:, i].astype(np.float64) - cpu[:, i])
        if name == "angle":
            diff = np.minimum(diff, 360.0 - diff)
        value = float(diff.max(initial=0.0))
        if value:
            worst[name] = value
    return same, worst


def run_engines(
    names: Sequence[str],
    frames_rgba: dict[tuple[int, int], np.ndarray],
    frames: int,
    warmup: int,
    log: Callable[[str], None],
    reuse: dict[str, Harness] | None = None,
) -> tuple[list[EngineSpeed], list[str]]:
    """Times ``frames`` frames per engine and size; (rows, notes on engines that failed)."""
    options = dict(reference.DEFAULT_OPTIONS)
    notes: list[str] = []
    rows: list[EngineSpeed] = []
    with contextlib.ExitStack() as stack:
        harnesses: dict[str, Harness] = {}
        for name in names:
            if reuse and name in reuse:
                harnesses[name] = reuse[name]
                continue
            browser, renderer = MATRIX[name]
            log(f"  starting {name}")
            try:
                harnesses[name] = stack.enter_context(
                    Harness(browser=browser, renderer=renderer, ready_timeout=120.0)
                )
            except HarnessError as error:
                notes.append(f"{name}: not measured ({error})")
                log(f"note: {name}: {error}")
        per_round = max(1, frames // ROUNDS)
        for (width, height), rgba in frames_rgba.items():
            cpu = reference.detect(rgba[..., :3], options)
            timed: dict[str, dict[str, list[float]]] = {}
            agreement = {}
            for name, h in harnesses.items():
                gpu = h.detect(rgba, options).segments
                agreement[name] = (len(gpu), *compare(gpu, cpu))
                h.benchmark(rgba, options, warmup)
                timed[name] = {"pipeline": [], "total": [], "async": []}
            for round_ in range(ROUNDS):
                for name, h in harnesses.items():
                    log(f"  {name} {width}×{height}: round {round_ + 1} of {ROUNDS}")
                    runs = h.benchmark(rgba, options, per_round)
                    timed[name]["pipeline"] += [float(r["pipeline"]) for r in runs]
                    timed[name]["total"] += [float(r["total"]) for r in runs]
                    runs = h.benchmark(rgba, options, per_round, method="detectAsync")
                    timed[name]["async"] += [float(r["total"]) for r in runs]
            for name, h in harnesses.items():
                count, same, worst = agreement[name]
                rows.append(
                    EngineSpeed(
                        name,
                        h.info.product,
                        h.info.renderer_string,
                        width,
                        height,
                        _median(timed[name]["pipeline"]),
                        _median(timed[name]["total"]),
                        _median(timed[name]["async"]),
                        len(timed[name]["total"]),
                        count,
                        same,
                        worst,
                    )
                )
    return rows, notes


def _ms(value: float) -> str:
    return "–" if np.isnan(value) else f"{value:.1f}"


def engine_table(rows: Sequence[EngineSpeed]) -> str:
    headers = (
        "Engine",
        "Size",
        "Pipeline ms",
        "Total ms",
        "detectAsync ms",
        "vs fastest (total)",
        "Frames",
        "Segments",
        "vs NumPy",
    )
    best = {}
    for r in rows:
        key = (r.width, r.height)
        best[key] = min(best.get(key, float("inf")), r.total_ms)
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for r in rows:
        if not r.same_counts:
            agree = "**differs**"
        elif not r.worst:
            agree = "identical"
        else:
            agree = "ints equal; " + ", ".join(f"{k} ≤ {v:.1e}" for k, v in r.worst.items())
        cells = [
            r.engine,
            f"{r.width}×{r.height}",
            _ms(r.pipeline_ms),
            _ms(r.total_ms),
            _ms(r.async_ms),
            f"{r.total_ms / best[(r.width, r.height)]:.2f}×",
            str(r.frames),
            str(r.segments),
            agree,
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def renderer_list(rows: Sequence[EngineSpeed]) -> list[str]:
    seen: dict[str, str] = {}
    for r in rows:
        seen.setdefault(r.engine, f"- **{r.engine}:** {r.product}, renderer `{r.renderer}`")
    return list(seen.values())


BUSY = (
    " The machine was busy (load above its CPU count): compare the rows of this run with "
    "each other, not with figures measured on a quiet machine."
)


def engines_section(
    rows: Sequence[EngineSpeed], notes: Sequence[str], meta: str, busy: bool = False
) -> list[str]:
    """The report's per-engine block, between its markers (``busy``: say the load was high)."""
    out = [
        ENGINES_BEGIN,
        "### Per engine",
        "",
        meta + (BUSY if busy else "") + " The same frames (as above) in every engine of the "
        "test matrix, all browsers "
        f"open at once and timed in {ROUNDS} rounds, engine after engine, so that the load of "
        "the machine falls on all alike. *Pipeline* and *Total* as for ours above "
        "(`detect`); *detectAsync*: the total of the non-blocking call a video page makes. "
        "WebKit runs the GL work synchronously inside each call, so its pipeline figure is "
        "its work, not queueing. *vs NumPy*: the line list against the NumPy twin on the same "
        "frame — integer fields (bin, polarity, atoms) and the count must be equal; the float "
        "fields that are not exactly equal are listed with their largest difference.",
        "",
        *renderer_list(rows),
        "",
        engine_table(rows),
        "",
    ]
    out += [f"- {note}" for note in notes]
    if notes:
        out.append("")
    out.append(ENGINES_END)
    return out


def splice_engines(old: str, block: str) -> str:
    """``old`` with its per-engine block replaced by ``block`` (added at the end if none)."""
    ob, oe = old.find(ENGINES_BEGIN), old.find(ENGINES_END)
    if ob >= 0 and oe > ob:
        return old[:ob] + block + old[oe + len(ENGINES_END) :]
    reproduce = old.find("\n## Reproduce\n")
    if reproduce >= 0:
        return old[: reproduce + 1] + block + "\n" + old[reproduce:]
    return old.rstrip("\n") + "\n\n" + block + "\n"
