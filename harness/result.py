"""The detector's result in Python: the segment array with its field names, and JSON records."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .reference import INT_FIELDS

if TYPE_CHECKING:
    from .markers_decode import Markers
    from .primitives import Parallels, Quads


@dataclass
class Detection:
    """Segments of one image: ``segments[i]`` is a record whose columns are ``fields``.

    Coordinates are pixels, origin top-left, x right, y down, pixel centres at integers.
    """

    width: int
    height: int
    segments: np.ndarray
    fields: list[str]
    ms: float = 0.0
    timings: dict[str, float] = field(default_factory=dict)
    # What the frame took: the gradient kernel's width (3, 5 or 7; with ``blur`` 3 the frame's
    # choice) and the atom threshold (``cleanThreshold`` on a clean frame, ``faintThreshold``
    # on a quiet one, else ``threshold``).
    kernel: int | None = None
    threshold: float | None = None
    quads: Quads | None = None  # when the primitive stage ran (see harness/primitives.py)
    parallel: Parallels | None = None
    markers: Markers | None = None  # when markers were asked for (harness/markers_decode.py)

    def __len__(self) -> int:
        return int(self.segments.shape[0])

    def column(self, name: str) -> np.ndarray:
        return self.segments[:, self.fields.index(name)]

    @property
    def lines(self) -> np.ndarray:
        """(N, 4) float array of x1, y1, x2, y2."""
        return self.segments[:, :4]

    def records(self) -> list[dict[str, Any]]:
        """One dict per segment; integer fields as ints, floats rounded to 1/1000 px."""
        out = []
        for row in self.segments.tolist():
            out.append(
                {
                    name: int(value) if name in INT_FIELDS else round(float(value), 3)
                    for name, value in zip(self.fields, row, strict=True)
                }
            )
        return out

    def to_json(self, image: str) -> dict[str, Any]:
        out = {
            "image": image,
            "width": self.width,
            "height": self.height,
            "ms": round(self.ms, 3),
            "timings": {k: round(v, 3) for k, v in self.timings.items()},
            "kernel": self.kernel,
            "threshold": self.threshold,
            "count": len(self),
            "segments": self.records(),
        }
        if self.quads is not None:
            q = self.quads
            out["quads"] = [
                {
                    "corners": [[round(float(x), 3), round(float(y), 3)] for x, y in q.corners[k]],
                    "score": round(float(q.score[k]), 3),
                    "segments": [int(s) for s in q.segments[k]],
                    "sense": "cw" if q.sense[k] == 0 else "ccw",
                }
                for k in range(len(q))
            ]
        if self.parallel is not None:
            p = self.parallel
            out["parallel"] = [
                {
                    "segments": [int(s) for s in p.segments[k]],
                    "lines": [
                        [round(float(v), 3) for v in self.segments[int(s), :4]]
                        for s in p.segments[k]
                    ],
                    "distance": round(float(p.distance[k]), 3),
                    "overlap": round(float(p.overlap[k]), 3),
                    "opposite": bool(p.opposite[k]),
                }
                for k in range(len(p))
            ]
        if self.markers is not None:
            out["markers"] = self.markers.records()
        return out
