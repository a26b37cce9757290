"""The detector's result in Python: the segment array with its field names, and JSON records."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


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
        ints = {"bin", "polarity", "run", "atoms"}
        for row in self.segments.tolist():
            out.append(
                {
                    name: int(value) if name in ints else round(float(value), 3)
                    for name, value in zip(self.fields, row, strict=True)
                }
            )
        return out

    def to_json(self, image: str) -> dict[str, Any]:
        return {
            "image": image,
            "width": self.width,
            "height": self.height,
            "ms": round(self.ms, 3),
            "timings": {k: round(v, 3) for k, v in self.timings.items()},
            "count": len(self),
            "segments": self.records(),
        }
