"""Markers: the dictionaries (proven equal to OpenCV's tables), decoding and pose."""

from __future__ import annotations

import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from harness.markers_dictionaries import DICTIONARY_DIR, DICTIONARY_NAMES, load_dictionary

from .conftest import ROOT

IN_CI = bool(os.environ.get("CI"))


def _cv2():
    """OpenCV (the bench extra). CI installs it (scripts/dev.sh test), so there a missing
    cv2 fails instead of skipping: the proof below must run where it matters."""
    if IN_CI:
        import cv2

        return cv2
    return pytest.importorskip("cv2")


OPENCV_NAMES = {
    "4X4_50": "DICT_4X4_50",
    "5X5_100": "DICT_5X5_100",
    "6X6_250": "DICT_6X6_250",
    "ARUCO_ORIGINAL": "DICT_ARUCO_ORIGINAL",
    "APRILTAG_36h11": "DICT_APRILTAG_36h11",
    "ARUCO_MIP_36h12": "DICT_ARUCO_MIP_36h12",
}


def test_every_dictionary_is_shipped_with_its_licence() -> None:
    assert sorted(OPENCV_NAMES) == sorted(DICTIONARY_NAMES)
    shipped = sorted(p.stem for p in DICTIONARY_DIR.glob("*.json"))
    assert shipped == sorted(DICTIONARY_NAMES)
    notice = (DICTIONARY_DIR / "NOTICE").read_text()
    for name in DICTIONARY_NAMES:
        assert name in notice, f"{name} has no licence note in {DICTIONARY_DIR / 'NOTICE'}"


@pytest.mark.parametrize("name", DICTIONARY_NAMES)
def test_dictionary_equals_opencv_bytes_list(name: str) -> None:
    """Every code, in all four rotations, packed as OpenCV packs it, equals OpenCV's
    ``bytesList`` byte for byte; the correction bound is OpenCV's too."""
    cv2 = _cv2()
    theirs = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, OPENCV_NAMES[name]))
    ours = load_dictionary(name)
    assert ours.size == theirs.markerSize
    assert ours.max_correction == theirs.maxCorrectionBits
    assert len(ours) == theirs.bytesList.shape[0]
    packed = np.concatenate([cv2.aruco.Dictionary.getByteListFromBits(bits) for bits in ours.bits])
    assert packed.shape == theirs.bytesList.shape
    differ = np.flatnonzero((packed != theirs.bytesList).any(axis=(1, 2)))
    assert differ.size == 0, f"{name}: ids {differ[:10].tolist()} differ from OpenCV's"
    # our own rotations (used by the decoder's four-rotation match) agree with OpenCV's
    for r, turned in enumerate(ours.rotations()):
        for m in (0, len(ours) // 2, len(ours) - 1):
            # marker m's bytes in memory are 4 runs, rotation r's the r-th: its cells row-major,
            # 8 a byte, first cell the most significant bit, the last byte's few bits at its
            # low end (numpy's (nbytes, 4) shape is only a view)
            run = theirs.bytesList[m].reshape(4, -1)[r]
            n, tail = ours.size**2, ours.size**2 % 8
            cells = np.unpackbits(run)[: n - tail]
            if tail:
                cells = np.concatenate([cells, np.unpackbits(run[-1:])[8 - tail :]])
            bits = cells.reshape(ours.size, ours.size)
            assert np.array_equal(turned[m], bits), (name, r, m)


def _js_aruco2_tables() -> dict[str, list[int]]:
    node = shutil.which("node")
    module = ROOT / "node_modules" / "js-aruco2" / "src" / "aruco.js"
    if not node or not module.exists():
        if IN_CI:
            pytest.fail("node or the npm dev package js-aruco2 is missing (npm ci installs it)")
        pytest.skip("node or node_modules/js-aruco2 missing (run npm ci)")
    script = (
        f"const {{ AR }} = require({json.dumps(str(module))});"
        "const out = {};"
        "for (const [k, d] of Object.entries(AR.DICTIONARIES)) out[k] = d.codeList;"
        "process.stdout.write(JSON.stringify(out));"
    )
    done = subprocess.run(
        [node, "-e", script], capture_output=True, text=True, timeout=60, check=True, cwd=ROOT
    )
    return json.loads(done.stdout)


@pytest.mark.parametrize(
    ("ours", "theirs"), [("ARUCO_MIP_36h12", "ARUCO_MIP_36h12"), ("ARUCO_ORIGINAL", "ARUCO")]
)
def test_dictionary_reads_as_js_aruco2_reads_it(ours: str, theirs: str) -> None:
    """js-aruco2 (the browser anchor) numbers the same codes the same way: its ``codeList``
    integers are our hex codes (same cell order, 1 = white). Its ARUCO table lacks the last
    of the 1024 ARUCO_ORIGINAL ids."""
    table = _js_aruco2_tables()[theirs]
    codes = [int(c, 16) for c in json.loads((DICTIONARY_DIR / f"{ours}.json").read_text())["codes"]]
    assert len(table) in (len(codes), len(codes) - 1)
    assert table == codes[: len(table)]
