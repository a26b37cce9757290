"""Classical line segment detectors, as comparators for the benchmark.

OpenCV's LSD, FLD and EDLines, and pytlsd (the reference LSD C code of von Gioi et al.
with thin Python bindings). Both come with the optional bench extra
(``pip install -e '.[bench]'``, which brings ``opencv-contrib-python-headless`` and
``pytlsd``), so ``cv2`` and ``pytlsd`` are imported only when a detector runs.

Why pytlsd beside OpenCV's LSD: it runs the original C implementation with its own
defaults (no region-density refinement, ``density_th`` 0), which finds many more short,
faint segments than OpenCV's ``LSD_REFINE_STD``; on YorkUrban it is the strongest classical
peer. ELSED has no Python binding on PyPI (``pyelsed`` does not resolve), so it is not here.

Every detector takes a uint8 gray image (H, W) and returns ``(segments, scores)``:
float64 (N, 4) ``x1, y1, x2, y2`` and float64 (N,), higher score = more confident.

Coordinate convention, verified with opencv-contrib-python-headless 5.1.0 on
anti-aliased step edges rendered by ``harness.synthetic`` (pixel (0, 0) covers
[-0.5, 0.5]^2): all three already put pixel centres at integer coordinates, so no shift
is applied. Over 160 edges at random angles, sub-pixel positions and both polarities, a
least-squares fit of the signed normal offset to a constant (dx, dy) shift gives
(-0.13, -0.13) px for LSD, (-0.02, -0.01) for FLD and (0.00, 0.02) for EDLines; a
corner-origin convention would show as (+-0.5, +-0.5). LSD's small negative bias comes
from its 0.8 Gaussian resampling and varies with the edge's sub-pixel phase (-0.0 to
-0.14 px on vertical edges); FLD and EDLines fit lines to edge pixel centres, so their
offsets are unbiased but quantised (rms 0.17 and 0.06 px, up to about 0.5 px; a step
at x = 49.5 is reported at x = 49.0). All of this is far below the benchmark's
matching thresholds.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "DETECTORS",
    "available",
    "opencv_edlines",
    "opencv_fld",
    "opencv_lsd",
    "pytlsd",
]

FloatArray = NDArray[np.float64]
Detector = Callable[[NDArray[np.uint8]], tuple[FloatArray, FloatArray]]

_INSTALL_HINT = "OpenCV is not installed; install the benchmark extra: pip install -e '.[bench]'"


def _cv2() -> ModuleType:
    try:
        return importlib.import_module("cv2")
    except ImportError as exc:
        raise RuntimeError(_INSTALL_HINT) from exc


def _ximgproc() -> Any:
    cv2 = _cv2()
    ximgproc = getattr(cv2, "ximgproc", None)
    if ximgproc is None:
        raise RuntimeError(
            "cv2.ximgproc is missing (the plain opencv package lacks the contrib modules); "
            "install the benchmark extra: pip install -e '.[bench]'"
        )
    return ximgproc


def _gray_u8(gray: NDArray[Any]) -> NDArray[np.uint8]:
    img = np.asarray(gray)
    if img.ndim != 2:
        raise ValueError(f"expected a gray image (H, W), got shape {img.shape}")
    if img.dtype != np.uint8:
        raise TypeError(f"expected uint8, got {img.dtype}")
    return np.ascontiguousarray(img)


def _segments(lines: Any) -> FloatArray:
    """OpenCV's (N, 1, 4) float32 result (or None) as float64 (N, 4)."""
    if lines is None:
        return np.zeros((0, 4), dtype=np.float64)
    return np.asarray(lines, dtype=np.float64).reshape(-1, 4)


def _lengths(seg: FloatArray) -> FloatArray:
    return np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])


def opencv_lsd(gray: NDArray[np.uint8]) -> tuple[FloatArray, FloatArray]:
    """LSD (von Gioi et al.) via ``cv2.createLineSegmentDetector(cv2.LSD_REFINE_STD)``.

    The score is the NFA (``-log10`` of the number of false alarms; larger is more
    significant) when OpenCV reports it, which it does only for ``LSD_REFINE_ADV``;
    with ``LSD_REFINE_STD`` it is ``None``, so the score is the segment length.
    """
    cv2 = _cv2()
    lsd = cv2.createLineSegmentDetector(cv2.LSD_REFINE_STD)
    lines, _width, _prec, nfa = lsd.detect(_gray_u8(gray))
    seg = _segments(lines)
    if nfa is not None and np.asarray(nfa).size == seg.shape[0]:
        return seg, np.asarray(nfa, dtype=np.float64).reshape(-1)
    return seg, _lengths(seg)


def opencv_fld(gray: NDArray[np.uint8]) -> tuple[FloatArray, FloatArray]:
    """Fast Line Detector (Lee et al.) via ``cv2.ximgproc.createFastLineDetector()``
    with default parameters; scored by length, since FLD reports no confidence."""
    fld = _ximgproc().createFastLineDetector()
    seg = _segments(fld.detect(_gray_u8(gray)))
    return seg, _lengths(seg)


def opencv_edlines(gray: NDArray[np.uint8]) -> tuple[FloatArray, FloatArray]:
    """EDLines (Akinlar and Topal) via ``cv2.ximgproc.createEdgeDrawing()`` with the
    default ``EdgeDrawing_Params``: ``detectEdges`` then ``detectLines``. Scored by
    length, since EdgeDrawing reports no confidence."""
    cv2 = _cv2()
    ximgproc = _ximgproc()
    ed = ximgproc.createEdgeDrawing()
    params_cls = getattr(cv2, "ximgproc_EdgeDrawing_Params", None) or ximgproc.EdgeDrawing.Params
    ed.setParams(params_cls())
    ed.detectEdges(_gray_u8(gray))
    seg = _segments(ed.detectLines())
    return seg, _lengths(seg)


def pytlsd(gray: NDArray[np.uint8]) -> tuple[FloatArray, FloatArray]:
    """LSD via ``pytlsd.lsd`` with the binding's defaults (scale 0.8, sigma_scale 0.6,
    density_th 0), scored by length.

    The C code reports ``x1, y1, x2, y2, width, p, -log10(NFA)`` with the origin at the
    top-left *corner* of pixel (0, 0); the binding returns five columns of which the fifth
    is ``p`` (the angle tolerance, 0.125 for every segment), not the NFA, so there is no
    confidence to rank by. The 0.5 px shift puts pixel centres at integers: on
    ``synthetic.edge_at_angle`` steps at x = 52.5 / 202.5 the raw output is 53.11 / 203.14,
    i.e. +0.5 plus the same -0.13...+0.1 px sub-pixel bias as OpenCV's LSD.
    """
    module = _pytlsd()
    out = np.asarray(module.lsd(_gray_u8(gray).astype(np.float64)), dtype=np.float64)
    seg = out.reshape(-1, out.shape[-1] if out.size else 5)[:, :4] - 0.5
    return seg, _lengths(seg)


def _pytlsd() -> ModuleType:
    try:
        return importlib.import_module("pytlsd")
    except ImportError as exc:
        raise RuntimeError(
            "pytlsd is not installed; install the benchmark extra: pip install -e '.[bench]'"
        ) from exc


DETECTORS: dict[str, Detector] = {
    "opencv_lsd": opencv_lsd,
    "opencv_fld": opencv_fld,
    "opencv_edlines": opencv_edlines,
    "pytlsd": pytlsd,
}
"""The comparators by name."""


def available() -> dict[str, bool]:
    """Which comparators can run here (cv2 importable, with the contrib modules; pytlsd)."""
    try:
        importlib.import_module("pytlsd")
        have_pytlsd = True
    except ImportError:
        have_pytlsd = False
    try:
        cv2 = importlib.import_module("cv2")
    except ImportError:
        return {**dict.fromkeys(DETECTORS, False), "pytlsd": have_pytlsd}
    ximgproc = getattr(cv2, "ximgproc", None)
    return {
        "opencv_lsd": hasattr(cv2, "createLineSegmentDetector"),
        "opencv_fld": ximgproc is not None and hasattr(ximgproc, "createFastLineDetector"),
        "opencv_edlines": ximgproc is not None and hasattr(ximgproc, "createEdgeDrawing"),
        "pytlsd": have_pytlsd,
    }
