"""Writes web/lib/dictionaries/*.json: the marker dictionaries, from OpenCV's tables.

Run once by hand (needs the bench extra: pip install -e '.[bench]'); tests/test_markers.py
proves the shipped files equal to ``cv2.aruco.getPredefinedDictionary(...).bytesList``.

Each code is the marker's inner cell grid (markerSize² cells, the black border not included)
read row by row from the marker's own top-left cell, the first cell the most significant bit,
1 = white: OpenCV's ``bytesList[id][:, 0]`` (rotation 0) and js-aruco2's ``codeList`` use the
same order, so ARUCO_MIP_36h12's codes read the same in both.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

OUT = Path(__file__).resolve().parent.parent / "web" / "lib" / "dictionaries"

# name → (OpenCV constant, where its table comes from)
DICTIONARIES = {
    "4X4_50": ("DICT_4X4_50", "OpenCV aruco (predefined_dictionaries.hpp)"),
    "5X5_100": ("DICT_5X5_100", "OpenCV aruco (predefined_dictionaries.hpp)"),
    "6X6_250": ("DICT_6X6_250", "OpenCV aruco (predefined_dictionaries.hpp)"),
    "ARUCO_ORIGINAL": ("DICT_ARUCO_ORIGINAL", "ArUco (Garrido-Jurado et al.), via OpenCV"),
    "APRILTAG_36h11": ("DICT_APRILTAG_36h11", "AprilTag (Olson, Wang), via OpenCV"),
    "ARUCO_MIP_36h12": ("DICT_ARUCO_MIP_36h12", "ArUco MIP (Garrido-Jurado et al.), via OpenCV"),
}


def codes_of(name: str) -> tuple[int, int, list[str]]:
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARIES[name][0]))
    n = d.markerSize
    digits = (n * n + 3) // 4
    out = []
    for i in range(d.bytesList.shape[0]):
        bits = cv2.aruco.Dictionary.getBitsFromByteList(d.bytesList[i : i + 1], n)
        value = int("".join(str(int(b)) for b in np.asarray(bits).ravel()), 2)
        out.append(f"{value:0{digits}x}")
    return n, int(d.maxCorrectionBits), out


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name, (_, source) in DICTIONARIES.items():
        n, correction, codes = codes_of(name)
        record = {
            "name": name,
            "markerSize": n,
            "maxCorrectionBits": correction,
            "source": source,
            "codes": codes,
        }
        path = OUT / f"{name}.json"
        path.write_text(json.dumps(record, indent=0) + "\n")
        print(f"{path.name}: {len(codes)} codes of {n}×{n} bits")


if __name__ == "__main__":
    main()
