"""Marker dictionaries: the bit tables shipped in ``web/lib/dictionaries/*.json``.

A code is a marker's inner cell grid, ``markerSize``² cells (the one-cell black border not
included), read row by row from the marker's own top-left cell, first cell = most significant
bit, 1 = white — the order of OpenCV's ``bytesList[id][:, 0]`` and of js-aruco2's
``codeList``. ``tests/test_markers.py`` proves the tables equal to OpenCV's.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

# The repository's tables; an installed package carries a copy beside this module (the link
# harness/dictionaries, copied by pyproject.toml's package-data).
DICTIONARY_DIR = Path(__file__).resolve().parent.parent / "web" / "lib" / "dictionaries"
if not DICTIONARY_DIR.is_dir():
    DICTIONARY_DIR = Path(__file__).resolve().parent / "dictionaries"

# The shipped dictionaries, in the order the demo's picker lists them.
DICTIONARY_NAMES = (
    "4X4_50",
    "5X5_100",
    "6X6_250",
    "ARUCO_ORIGINAL",
    "APRILTAG_36h11",
    "ARUCO_MIP_36h12",
)


@dataclass(frozen=True)
class Dictionary:
    """``bits`` (M, n, n) uint8, marker m's cells at rotation 0; ``max_correction`` the Hamming
    distance up to which OpenCV corrects a code (half the dictionary's minimum distance)."""

    name: str
    size: int
    max_correction: int
    bits: np.ndarray

    def __len__(self) -> int:
        return int(self.bits.shape[0])

    def rotations(self) -> np.ndarray:
        """(4, M, n, n): rotation r is the grid turned r quarter turns counter-clockwise (as
        an image, y down), as OpenCV's ``bytesList`` holds it; a marker read with rotation r
        has its own top-left corner at the read grid's corner r steps clockwise from the
        top-left (OpenCV's ``identify`` rotates the corners by 4 - r)."""
        return np.stack([np.rot90(self.bits, r, axes=(1, 2)) for r in range(4)])


def code_bits(code: str, size: int) -> np.ndarray:
    """A hex code → its (size, size) cell grid, 1 = white."""
    value = int(code, 16)
    n = size * size
    return np.array([(value >> (n - 1 - i)) & 1 for i in range(n)], np.uint8).reshape(size, size)


@cache
def load_dictionary(name: str) -> Dictionary:
    """The shipped dictionary ``name`` (one of :data:`DICTIONARY_NAMES`)."""
    if name not in DICTIONARY_NAMES:
        known = ", ".join(DICTIONARY_NAMES)
        raise ValueError(f"unknown marker dictionary {name!r}; choose from {known}")
    record = json.loads((DICTIONARY_DIR / f"{name}.json").read_text())
    size = int(record["markerSize"])
    bits = np.stack([code_bits(c, size) for c in record["codes"]])
    return Dictionary(name, size, int(record["maxCorrectionBits"]), bits)
