"""Golden line lists: a segment matcher with explicit tolerances, and the golden file format.

A golden file (``tests/golden/<case>.json``) is the line list the WebGL pipeline produced for one
image, with everything needed to judge a later difference: the options, the renderer, the
Chromium and WebGL versions, the field names, and the size and SHA-256 of the RGBA input.

The matcher pairs expected and actual segments one-to-one, greedily in order of the endpoint
distance ``sqrt(|p1 - q1|² + |p2 - q2|²)`` (same endpoint order only: the detector's direction
encodes polarity, so a reversed segment is a different segment), among candidates within
``match_radius``. Unpaired expected segments are *missing*, unpaired actual ones *extra*; a pair
whose endpoints moved more than ``tolerance_px`` (or whose direction turned more than
``angle_tol_deg``) is *moved*; a pair whose integer fields differ (``bin``, ``atoms``,
``polarity``, ``run``) or whose other float fields differ beyond their tolerance is *changed*.

Tolerances (see :data:`SAME_RENDERER` and :data:`OTHER_RENDERER`):

* Same renderer (renderer string and Chromium version equal): the pipeline is deterministic,
  so the only difference is the file's rounding of floats to 1e-4 (float32 itself resolves
  ~6e-5 px at 1000 px); measured on SwiftShader, the largest endpoint shift over all golden
  cases is 7e-5 px. 0.05 px on endpoints is ~500x that rounding, yet well below what a real
  change to the geometry (the end extension, the sub-pixel offset, the fit) does, which moves
  endpoints by tenths of a pixel. The field tolerances are set the same way.
* Another renderer (a GPU, another ANGLE back end, another SwiftShader build): luminance,
  gradient, atoms and bins are integer-exact everywhere, so the same atoms form the same runs;
  only float rounding in the sub-pixel offsets and the least-squares fit (sqrt, atan, FMA
  contraction, division precision) differs, which should stay far below 0.1 px (not yet
  measured on a hardware GPU). 0.5 px allows that with a wide margin while still catching a
  segment that moved to a neighbouring pixel. Missing and extra segments still fail.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from harness.browser import to_rgba
from harness.reference import INT_FIELDS as _INT_FIELDS

if TYPE_CHECKING:
    from .browser import BrowserInfo
    from .result import Detection

__all__ = [
    "INT_FIELDS",
    "OTHER_RENDERER",
    "SAME_RENDERER",
    "UPDATE_HINT",
    "FieldChange",
    "Golden",
    "GoldenComparison",
    "GoldenDiff",
    "GoldenError",
    "Match",
    "Tolerances",
    "compare_golden",
    "format_diff",
    "image_sha256",
    "match_segments",
    "read_golden",
    "write_golden",
]

INT_FIELDS = frozenset(_INT_FIELDS)
"""Fields that hold integers: written as ints, compared for equality."""

DECIMALS = 4
"""Floats in golden files are rounded to 1e-4 (px, degrees, gray levels)."""

UPDATE_HINT = "pytest tests/test_golden.py --update-goldens"

# (absolute, relative) tolerance per float field, beyond the endpoints.
FieldTolerances = Mapping[str, tuple[float, float]]


@dataclass(frozen=True)
class Tolerances:
    """Everything that decides a match: endpoint and angle tolerance, radius, float fields."""

    name: str
    endpoint_px: float
    angle_deg: float
    match_radius: float = 5.0
    fields: FieldTolerances = field(default_factory=dict)

    def match(
        self,
        expected: np.ndarray,
        actual: np.ndarray,
        fields: Sequence[str] | None = None,
    ) -> GoldenDiff:
        return match_segments(
            expected,
            actual,
            self.endpoint_px,
            self.angle_deg,
            match_radius=self.match_radius,
            fields=fields,
            field_tolerances=self.fields,
        )


SAME_RENDERER = Tolerances(
    name="same renderer",
    endpoint_px=0.05,
    angle_deg=0.5,
    fields={
        "length": (0.1, 0.0),  # two endpoints, 0.05 px each
        "angle": (0.5, 0.0),  # degrees
        "score": (0.01, 1e-4),  # the rank: (strength + ½ nfa · contrast / 255) · weight
        "contrast": (0.05, 1e-4),  # gray levels
        "rms": (0.005, 0.0),  # px
        "nfa": (0.01, 1e-4),  # -log10 NFA: integer counts, one log
    },
)
"""Golden made on this renderer and Chromium: only the file's 1e-4 rounding differs."""

OTHER_RENDERER = Tolerances(
    name="other renderer",
    endpoint_px=0.5,
    angle_deg=5.0,
    fields={
        "length": (1.0, 0.0),
        "angle": (5.0, 0.0),
        "score": (0.1, 0.05),
        "contrast": (2.0, 0.05),
        "rms": (0.05, 0.1),
        "nfa": (2.0, 0.05),  # a sample moved across a texel edge changes a count
    },
)
"""Golden made on another renderer or Chromium: float rounding of the fit may differ."""


# --------------------------------------------------------------------------- matching


@dataclass(frozen=True)
class Match:
    """One expected segment paired with one actual segment."""

    expected: int
    actual: int
    distance: float  # sqrt(|p1 - q1|² + |p2 - q2|²), the matching cost
    shift: float  # max(|p1 - q1|, |p2 - q2|): how far the farther endpoint moved
    angle_delta: float  # change of direction in degrees, in (-180, 180]


@dataclass(frozen=True)
class FieldChange:
    """A field of a matched pair that differs (integers) or differs beyond its tolerance."""

    match: Match
    field: str
    expected: float
    actual: float
    tolerance: float  # 0 for integer fields


@dataclass
class GoldenDiff:
    """The outcome of :func:`match_segments`; indices refer to rows of the two arrays."""

    expected: np.ndarray
    actual: np.ndarray
    fields: tuple[str, ...] | None
    tolerance_px: float
    angle_tol_deg: float
    match_radius: float
    matched: list[Match]
    missing: list[int]
    extra: list[int]
    moved: list[Match]
    changed: list[FieldChange]

    @property
    def ok(self) -> bool:
        return not (self.missing or self.extra or self.moved or self.changed)

    @property
    def max_shift(self) -> float:
        return max((m.shift for m in self.matched), default=0.0)

    def summary(self) -> str:
        return (
            f"{len(self.expected)} expected, {len(self.actual)} actual: "
            f"{len(self.matched)} matched ({len(self.moved)} moved, "
            f"{len({c.match for c in self.changed})} changed), "
            f"{len(self.missing)} missing, {len(self.extra)} extra; "
            f"max shift {self.max_shift:.3g} px (tolerance {self.tolerance_px:g} px, "
            f"{self.angle_tol_deg:g}°, match radius {self.match_radius:g} px)"
        )


def _as_segments(array: np.ndarray | Sequence[Sequence[float]], name: str) -> np.ndarray:
    out = np.asarray(array, dtype=np.float64)
    if out.size == 0:
        return out.reshape(0, out.shape[-1] if out.ndim == 2 else 4)
    if out.ndim != 2 or out.shape[1] < 4:
        raise ValueError(f"{name} must be (N, 4+) segments, got shape {out.shape}")
    return out


def _direction_deg(segments: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(segments[:, 3] - segments[:, 1], segments[:, 2] - segments[:, 0]))


def _wrap_deg(delta: float) -> float:
    """An angle difference in (-180, 180]."""
    wrapped = math.fmod(delta, 360.0)
    if wrapped > 180.0:
        wrapped -= 360.0
    elif wrapped <= -180.0:
        wrapped += 360.0
    return wrapped


def match_segments(
    expected: np.ndarray | Sequence[Sequence[float]],
    actual: np.ndarray | Sequence[Sequence[float]],
    tolerance_px: float = SAME_RENDERER.endpoint_px,
    angle_tol_deg: float = SAME_RENDERER.angle_deg,
    *,
    match_radius: float = 5.0,
    fields: Sequence[str] | None = None,
    field_tolerances: FieldTolerances | None = None,
) -> GoldenDiff:
    """Pairs ``expected`` (N, 4+) with ``actual`` (M, 4+) segments one-to-one.

    Columns 0..3 are x1, y1, x2, y2. Candidates are the pairs with endpoint distance
    ``sqrt(|p1 - q1|² + |p2 - q2|²) <= match_radius`` (same endpoint order); they are taken
    greedily, nearest first (ties by expected then actual index, so the result is
    deterministic). With ``fields`` (the column names of both arrays), matched pairs also
    compare their integer fields for equality and their other float fields with
    ``field_tolerances[name] = (abs, rel)``: ``|a - e| <= abs + rel · |e|`` (angles wrapped).
    """
    exp = _as_segments(expected, "expected")
    act = _as_segments(actual, "actual")
    if fields is not None:
        fields = tuple(fields)
        for name, arr in (("expected", exp), ("actual", act)):
            if len(arr) and arr.shape[1] != len(fields):
                raise ValueError(f"{name} has {arr.shape[1]} columns but {len(fields)} fields")

    # Candidate pairs, in blocks of expected rows so that memory stays O(block · M).
    cand_i: list[np.ndarray] = []
    cand_j: list[np.ndarray] = []
    cand_d: list[np.ndarray] = []
    if len(exp) and len(act):
        q = act[:, :4]
        for start in range(0, len(exp), 256):
            p = exp[start : start + 256, :4]
            d2 = ((p[:, None, :] - q[None, :, :]) ** 2).sum(axis=2)
            i, j = np.nonzero(d2 <= match_radius * match_radius)
            cand_i.append(i + start)
            cand_j.append(j)
            cand_d.append(np.sqrt(d2[i, j]))
    if cand_i:
        ci, cj, cd = np.concatenate(cand_i), np.concatenate(cand_j), np.concatenate(cand_d)
    else:
        ci = cj = np.zeros(0, np.int64)
        cd = np.zeros(0)
    order = np.lexsort((cj, ci, cd))

    used_e = np.zeros(len(exp), bool)
    used_a = np.zeros(len(act), bool)
    exp_dir, act_dir = _direction_deg(exp), _direction_deg(act)
    matched: list[Match] = []
    for k in order:
        i, j = int(ci[k]), int(cj[k])
        if used_e[i] or used_a[j]:
            continue
        used_e[i] = used_a[j] = True
        s1 = math.hypot(act[j, 0] - exp[i, 0], act[j, 1] - exp[i, 1])
        s2 = math.hypot(act[j, 2] - exp[i, 2], act[j, 3] - exp[i, 3])
        matched.append(
            Match(
                expected=i,
                actual=j,
                distance=float(cd[k]),
                shift=max(s1, s2),
                angle_delta=_wrap_deg(float(act_dir[j] - exp_dir[i])),
            )
        )
    matched.sort(key=lambda m: m.expected)

    moved = [m for m in matched if m.shift > tolerance_px or abs(m.angle_delta) > angle_tol_deg]
    changed: list[FieldChange] = []
    if fields is not None:
        tolerances = dict(field_tolerances or {})
        for m in matched:
            for column, name in enumerate(fields[4:], start=4):
                e, a = float(exp[m.expected, column]), float(act[m.actual, column])
                if name in INT_FIELDS:
                    if round(e) != round(a):
                        changed.append(FieldChange(m, name, e, a, 0.0))
                    continue
                if name not in tolerances:
                    continue
                abs_tol, rel_tol = tolerances[name]
                limit = abs_tol + rel_tol * abs(e)
                delta = _wrap_deg(a - e) if name == "angle" else a - e
                if not abs(delta) <= limit:  # NaN counts as changed
                    changed.append(FieldChange(m, name, e, a, limit))

    return GoldenDiff(
        expected=exp,
        actual=act,
        fields=fields,
        tolerance_px=float(tolerance_px),
        angle_tol_deg=float(angle_tol_deg),
        match_radius=float(match_radius),
        matched=matched,
        missing=[int(i) for i in np.flatnonzero(~used_e)],
        extra=[int(j) for j in np.flatnonzero(~used_a)],
        moved=moved,
        changed=changed,
    )


# --------------------------------------------------------------------------- reporting


def _endpoints(row: np.ndarray, decimals: int) -> str:
    x1, y1, x2, y2 = (float(v) for v in row[:4])
    return f"({x1:.{decimals}f},{y1:.{decimals}f})-({x2:.{decimals}f},{y2:.{decimals}f})"


def _describe(row: np.ndarray, fields: tuple[str, ...] | None) -> str:
    length = math.hypot(float(row[2] - row[0]), float(row[3] - row[1]))
    text = f"{_endpoints(row, 1)} len {length:.1f}"
    if fields is not None:
        for name in _INT_FIELDS:
            if name in fields:
                text += f" {name} {round(float(row[fields.index(name)]))}"
    return text


def _length(rows: np.ndarray) -> np.ndarray:
    if len(rows) == 0:
        return np.zeros(0)
    return np.hypot(rows[:, 2] - rows[:, 0], rows[:, 3] - rows[:, 1])


def format_diff(diff: GoldenDiff, limit: int = 20) -> str:
    """A readable report: the counts, then up to ``limit`` lines per kind of difference.

    Missing and extra segments are listed longest first, moved ones largest shift first;
    ``#k`` is the row in the expected (golden) list, ``-> #j`` the row in the actual list.
    """
    lines = [diff.summary()]

    def section(items: list[Any], render: Any) -> None:
        for item in items[:limit]:
            lines.append(render(item))
        if len(items) > limit:
            lines.append(f"  ... and {len(items) - limit} more")

    exp_len, act_len = _length(diff.expected), _length(diff.actual)
    section(
        sorted(diff.missing, key=lambda i: (-exp_len[i], i)),
        lambda i: f"missing  #{i} {_describe(diff.expected[i], diff.fields)}",
    )
    section(
        sorted(diff.extra, key=lambda j: (-act_len[j], j)),
        lambda j: f"extra    #{j} {_describe(diff.actual[j], diff.fields)}",
    )
    section(
        sorted(diff.moved, key=lambda m: (-m.shift, m.expected)),
        lambda m: (
            f"moved    #{m.expected} by {m.shift:.3g} px (tolerance {diff.tolerance_px:g}), "
            f"turned {m.angle_delta:+.3g}° (tolerance {diff.angle_tol_deg:g}): "
            f"{_endpoints(diff.expected[m.expected], 2)} -> #{m.actual} "
            f"{_endpoints(diff.actual[m.actual], 2)}"
        ),
    )

    def render_change(c: FieldChange) -> str:
        if c.field in INT_FIELDS:
            return (
                f"changed  #{c.match.expected} -> #{c.match.actual} {c.field} "
                f"{round(c.expected)} != {round(c.actual)}"
            )
        return (
            f"changed  #{c.match.expected} -> #{c.match.actual} {c.field} "
            f"{c.expected:.4g} -> {c.actual:.4g} (tolerance {c.tolerance:.3g})"
        )

    section(diff.changed, render_change)
    return "\n".join(lines)


# --------------------------------------------------------------------------- golden files


class GoldenError(ValueError):
    """A golden file that cannot be read: the message names the file and the problem."""


@dataclass
class Golden:
    """A golden file, read back: ``segments`` is float64 (count, len(fields))."""

    path: Path
    case: str
    options: dict[str, Any]
    renderer: str
    chromium: str
    webgl: str
    fields: list[str]
    segments: np.ndarray
    image: dict[str, Any]

    @property
    def count(self) -> int:
        return int(self.segments.shape[0])


def image_sha256(image: np.ndarray) -> str:
    """SHA-256 of the image as the harness sends it: contiguous HxWx4 RGBA bytes."""
    return hashlib.sha256(to_rgba(image).tobytes()).hexdigest()


def _json(value: Any) -> str:
    return json.dumps(value, ensure_ascii=False, allow_nan=False, sort_keys=True)


def _row(values: Sequence[float], fields: Sequence[str]) -> list[float | int]:
    out: list[float | int] = []
    for name, value in zip(fields, values, strict=True):
        if name in INT_FIELDS:
            out.append(round(float(value)))
        else:
            out.append(round(float(value), DECIMALS) + 0.0)  # + 0.0: no "-0.0"
    return out


def write_golden(
    path: str | os.PathLike[str],
    case_name: str,
    options: Mapping[str, Any],
    info: BrowserInfo,
    detection: Detection,
    image: np.ndarray,
) -> Path:
    """Writes the golden file of one case (atomically) and returns its path.

    The layout is fixed, one segment per line, so that a regenerated golden diffs readably.
    """
    path = Path(path)
    rgba = to_rgba(image)
    if rgba.shape[:2] != (detection.height, detection.width):
        raise ValueError(
            f"image is {rgba.shape[1]}x{rgba.shape[0]} but the detection is "
            f"{detection.width}x{detection.height}"
        )
    fields = list(detection.fields)
    rows = [_row(row, fields) for row in detection.segments.tolist()]
    header: list[tuple[str, Any]] = [
        ("case", case_name),
        ("options", dict(options)),
        ("renderer", info.renderer_string),
        ("chromium", info.chromium),
        ("webgl", info.version),
        ("image", None),
        ("fields", fields),
        ("count", len(rows)),
    ]
    lines = ["{"]
    for key, value in header:
        if key == "image":
            text = (
                f'{{"width": {detection.width}, "height": {detection.height}, '
                f'"sha256": "{hashlib.sha256(rgba.tobytes()).hexdigest()}"}}'
            )
        else:
            text = _json(value)
        lines.append(f"  {_json(key)}: {text},")
    if rows:
        lines.append('  "segments": [')
        lines.append(",\n".join(f"    {_json(row)}" for row in rows))
        lines.append("  ]")
    else:
        lines.append('  "segments": []')
    lines.append("}")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    tmp.replace(path)
    return path


def read_golden(path: str | os.PathLike[str]) -> Golden:
    """Reads a golden file written by :func:`write_golden`; GoldenError if it is malformed."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise GoldenError(f"{path}: cannot read golden file: {error}") from error
    required = ("case", "options", "renderer", "chromium", "webgl", "fields", "segments")
    missing = [key for key in (*required, "count", "image") if key not in data]
    if missing:
        raise GoldenError(f"{path}: missing keys {missing}")
    fields = [str(name) for name in data["fields"]]
    rows = data["segments"]
    if int(data["count"]) != len(rows):
        raise GoldenError(f"{path}: count {data['count']} but {len(rows)} segments")
    for k, row in enumerate(rows):
        if len(row) != len(fields):
            raise GoldenError(f"{path}: segment {k} has {len(row)} values, not {len(fields)}")
    segments = np.asarray(rows, dtype=np.float64).reshape(len(rows), len(fields))
    return Golden(
        path=path,
        case=str(data["case"]),
        options=dict(data["options"]),
        renderer=str(data["renderer"]),
        chromium=str(data["chromium"]),
        webgl=str(data["webgl"]),
        fields=fields,
        segments=segments,
        image=dict(data["image"]),
    )


# --------------------------------------------------------------------------- comparison


@dataclass
class GoldenComparison:
    """A detection checked against its golden: the segment diff plus notes on the set-up."""

    golden: Golden
    diff: GoldenDiff
    tolerances: Tolerances
    notes: list[str]  # set-up differences that are reported but do not fail on their own
    problems: list[str]  # set-up differences that fail (input image, options, fields)

    @property
    def ok(self) -> bool:
        return self.diff.ok and not self.problems

    def report(self, limit: int = 20) -> str:
        lines = [f"golden {self.golden.path.name} (case {self.golden.case!r}):"]
        lines += [f"  ! {p}" for p in self.problems]
        lines += [f"  note: {n}" for n in self.notes]
        lines.append(format_diff(self.diff, limit))
        if not self.ok:
            lines.append(f"if the change is intended, rewrite the goldens: {UPDATE_HINT}")
        return "\n".join(lines)


def compare_golden(
    golden: Golden,
    detection: Detection,
    *,
    options: Mapping[str, Any],
    info: BrowserInfo,
    image: np.ndarray,
) -> GoldenComparison:
    """Checks a detection against a golden, choosing the tolerances by the renderer.

    The strict :data:`SAME_RENDERER` tolerances apply when the golden's renderer string and
    Chromium version are this run's; otherwise :data:`OTHER_RENDERER` (and a note says so).
    A different input image, different options or different fields always fail.
    """
    notes: list[str] = []
    problems: list[str] = []
    same = golden.renderer == info.renderer_string and golden.chromium == info.chromium
    tolerances = SAME_RENDERER if same else OTHER_RENDERER
    if not same:
        notes.append(
            f"golden made on {golden.renderer!r} ({golden.chromium}), this run on "
            f"{info.renderer_string!r} ({info.chromium}): comparing with the looser "
            f"{tolerances.name} tolerance {tolerances.endpoint_px:g} px, since float rounding "
            "of the sub-pixel fit differs between renderers (integer stages are exact)"
        )

    sha = image_sha256(image)
    want = golden.image
    if (want.get("width"), want.get("height")) != (detection.width, detection.height):
        problems.append(
            f"input image is {detection.width}x{detection.height}, the golden's "
            f"{want.get('width')}x{want.get('height')}: the case's image changed"
        )
    elif want.get("sha256") != sha:
        problems.append(
            f"input image changed (sha256 {sha[:12]}…, golden {str(want.get('sha256'))[:12]}…)"
        )
    current = dict(options)
    if golden.options != current:
        keys = sorted(set(golden.options) | set(current))
        changes = ", ".join(
            f"{k}: {golden.options.get(k, '—')} -> {current.get(k, '—')}"
            for k in keys
            if golden.options.get(k) != current.get(k)
        )
        problems.append(f"options differ from the golden's ({changes})")

    actual = detection.segments
    fields: list[str] | None = list(detection.fields)
    expected = golden.segments
    if golden.fields != detection.fields:
        problems.append(f"fields changed: golden {golden.fields}, now {list(detection.fields)}")
        ends = ["x1", "y1", "x2", "y2"]
        if all(n in golden.fields for n in ends) and all(n in detection.fields for n in ends):
            expected = expected[:, [golden.fields.index(n) for n in ends]]
            actual = actual[:, [detection.fields.index(n) for n in ends]]
        fields = None
    diff = tolerances.match(expected, actual, fields)
    return GoldenComparison(golden, diff, tolerances, notes, problems)
