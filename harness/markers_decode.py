"""Markers from quadrilaterals, in NumPy: the reference twin of ``web/lib/markers.js`` and
``web/shaders/markers_*.frag``.

Each quad (corners clockwise on screen, as :func:`harness.primitives.find_quads` gives them)
is read as a square marker: through the homography that takes the unit square onto the quad,
every cell of the (n + 2)² grid (one-cell black border, n × n code) is sampled at 3 × 3 points
over its middle half, bilinearly on the integer luma (pixel centres at integers). Black is the
mean of the border cells; white the brighter of a ring half a cell outside the quad and the
brightest code cell; the threshold their midpoint. A quad is a marker when its mean opposite
sides differ by at most ``maxAspect``, white − black and ring − black are ≥ ``minContrast``, at
most ⌊4 (n + 1) · ``borderErrorRate``⌋ border cells read white, at most ⌊n² ·
``uncertainRate``⌋ code cells lie in the middle half between black and white, and its code is
within ``maxHamming`` bits of a dictionary code in one of the four rotations (nearest
first; ties: the lower id, then the lower rotation). The corners are then turned so the first
is the marker's own top-left (OpenCV's order), the same marker found twice is kept once, and
with a camera each pose is solved (:mod:`harness.markers_pose`).

Float32 throughout, in the shaders' operation order; the GPU may fuse multiply-adds, so a cell
right at the threshold can read differently — the parity test compares decoded ids.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import options as schema
from .markers_dictionaries import DICTIONARY_NAMES, load_dictionary
from .markers_pose import marker_pose
from .reference import sample_bilinear

F32 = np.float32

# The numeric options: web/lib/options.schema.json's "markers" group (with markers.js).
MARKER_DEFAULTS: dict[str, Any] = schema.defaults_of("markers")

CAMERA_KEYS = ("fx", "fy", "cx", "cy")


def validate_marker_options(options: dict[str, Any] | None = None) -> dict[str, Any]:
    """``{dictionary, size, camera, **MARKER_DEFAULTS}`` with ``options`` merged in; a bad
    value raises ValueError naming it (the same rules as markers.js)."""
    rest = dict(options or {})
    dictionary = rest.pop("dictionary", "4X4_50")
    size = rest.pop("size", 1.0)
    camera = rest.pop("camera", None)
    if dictionary not in DICTIONARY_NAMES:
        raise ValueError(
            f'marker option "dictionary": unknown dictionary {dictionary!r} '
            f"(known: {', '.join(DICTIONARY_NAMES)})"
        )
    if isinstance(size, bool) or not isinstance(size, int | float) or not size > 0:
        raise ValueError(f'marker option "size" must be a positive number, got {size!r}')
    cam = None
    if camera is not None:
        if not isinstance(camera, dict):
            raise ValueError(f'marker option "camera" must be {{fx, fy, cx, cy}}, got {camera!r}')
        for key in camera:
            if key not in CAMERA_KEYS:
                raise ValueError(
                    f'marker option "camera": unknown key "{key}" (known: fx, fy, cx, cy)'
                )
        for key in CAMERA_KEYS:
            v = camera.get(key)
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
                raise ValueError(f'marker option "camera.{key}" must be a number, got {v!r}')
            if key.startswith("f") and v <= 0:
                raise ValueError(
                    f'marker option "camera.{key}" must be a positive number, got {v!r}'
                )
        cam = {k: float(camera[k]) for k in CAMERA_KEYS}
    merged = schema.validate_group("markers", rest)
    return {"dictionary": dictionary, "size": float(size), "camera": cam, **merged}


def quad_options(marker_options: dict[str, Any], primitive_options: dict[str, Any] | None = None):
    """The primitive options the marker search runs the quads with: its turn range and sides."""
    m = validate_marker_options(marker_options)
    return {
        **(primitive_options or {}),
        "minAngle": m["minAngle"],
        "maxAngle": m["maxAngle"],
        "minSide": m["minSide"],
        "window": m["window"],
    }


@dataclass
class Markers:
    """Decoded markers: ``ids`` (K,), ``corners`` (K, 4, 2) from the marker's own top-left,
    clockwise on screen, ``hamming`` (K,) corrected bits, ``quads`` (K,) the quad each came
    from; with a camera ``rotation`` (K, 3, 3), ``translation`` (K, 3) (OpenCV's convention,
    see :mod:`harness.markers_pose`) and ``reprojection`` (K,) RMS px."""

    dictionary: str
    ids: np.ndarray
    corners: np.ndarray
    hamming: np.ndarray
    quads: np.ndarray
    rotation: np.ndarray | None = None
    translation: np.ndarray | None = None
    reprojection: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.ids)

    def records(self) -> list[dict[str, Any]]:
        out = []
        for k in range(len(self)):
            rec: dict[str, Any] = {
                "id": int(self.ids[k]),
                "dictionary": self.dictionary,
                "corners": [[round(float(x), 3), round(float(y), 3)] for x, y in self.corners[k]],
                "hamming": int(self.hamming[k]),
            }
            if self.rotation is not None and self.translation is not None:
                rec["rotation"] = [[round(float(v), 6) for v in row] for row in self.rotation[k]]
                rec["translation"] = [round(float(v), 6) for v in self.translation[k]]
                rec["reprojection"] = round(float(self.reprojection[k]), 4)
            out.append(rec)
        return out


def square_to_quad(c: np.ndarray) -> np.ndarray:
    """(Q, 3, 3) homographies taking (0,0), (1,0), (1,1), (0,1) to corners c (Q, 4, 2)."""
    c = np.asarray(c, F32)
    d1 = c[:, 1] - c[:, 2]
    d2 = c[:, 3] - c[:, 2]
    d3 = c[:, 0] - c[:, 1] + c[:, 2] - c[:, 3]
    den = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    g = (d3[:, 0] * d2[:, 1] - d2[:, 0] * d3[:, 1]) / den
    h = (d1[:, 0] * d3[:, 1] - d3[:, 0] * d1[:, 1]) / den
    H = np.zeros((len(c), 3, 3), F32)
    H[:, 0, 0] = c[:, 1, 0] - c[:, 0, 0] + g * c[:, 1, 0]
    H[:, 1, 0] = c[:, 1, 1] - c[:, 0, 1] + g * c[:, 1, 1]
    H[:, 2, 0] = g
    H[:, 0, 1] = c[:, 3, 0] - c[:, 0, 0] + h * c[:, 3, 0]
    H[:, 1, 1] = c[:, 3, 1] - c[:, 0, 1] + h * c[:, 3, 1]
    H[:, 2, 1] = h
    H[:, 0, 2] = c[:, 0, 0]
    H[:, 1, 2] = c[:, 0, 1]
    H[:, 2, 2] = 1.0
    return H


def _warp(H: np.ndarray, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points (u, v) (Q, S) through H (Q, 3, 3): GLSL's H * vec3(u, v, 1), then the divide."""
    x = H[:, 0, 0, None] * u + H[:, 0, 1, None] * v + H[:, 0, 2, None]
    y = H[:, 1, 0, None] * u + H[:, 1, 1, None] * v + H[:, 1, 2, None]
    z = H[:, 2, 0, None] * u + H[:, 2, 1, None] * v + H[:, 2, 2, None]
    return x / z, y / z


def cell_means(luma: np.ndarray, H: np.ndarray, cells: int) -> np.ndarray:
    """(Q, cells, cells) mean luma of each grid cell [row, col]: 3 × 3 samples at ±1/4 cell."""
    q = len(H)
    s = np.array([-1, 0, 1], F32) * F32(0.25)
    row, col, sy, sx = np.meshgrid(
        np.arange(cells, dtype=F32), np.arange(cells, dtype=F32), s, s, indexing="ij"
    )
    fc = F32(cells)
    u = ((col + F32(0.5) + sx) / fc).ravel()[None, :].repeat(q, 0)
    v = ((row + F32(0.5) + sy) / fc).ravel()[None, :].repeat(q, 0)
    x, y = _warp(H, u, v)
    values = sample_bilinear(luma, x, y).reshape(q, cells, cells, 9)
    total = values[..., 0]
    for k in range(1, 9):  # the shader's sum order
        total = total + values[..., k]
    return total / F32(9.0)


def _border_order(cells: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of the border cells in the shader's order: per k, top, right, bottom, left."""
    last = cells - 1
    rows, cols = [], []
    for k in range(cells - 1):
        rows += [0, k, last, last - k]
        cols += [k, last, last - k, 0]
    return np.array(rows), np.array(cols)


def _ring(luma: np.ndarray, H: np.ndarray, cells: int) -> np.ndarray:
    """(Q,) mean luma of the ring half a cell outside the quad, in the shader's order."""
    fc = F32(cells)
    total = np.zeros(len(H), F32)
    for k in range(cells - 1):
        fk = F32(k)
        a = (fk + F32(0.5)) / fc
        o = F32(0.5) / fc
        pts = [(a, -o), (F32(1.0) + o, a), (F32(1.0) - a, F32(1.0) + o), (-o, F32(1.0) - a)]
        vals = []
        for u, v in pts:
            x, y = _warp(H, np.full((len(H), 1), u, F32), np.full((len(H), 1), v, F32))
            vals.append(sample_bilinear(luma, x, y)[:, 0])
        total = total + (((vals[0] + vals[1]) + vals[2]) + vals[3])
    return total


def decode_quads(
    luma: np.ndarray, corners: np.ndarray, options: dict[str, Any] | None = None
) -> np.ndarray:
    """(Q, 3) int: per quad (id, rotation, hamming), id -1 where it is no marker."""
    opts = validate_marker_options(options)
    d = load_dictionary(opts["dictionary"])
    n = d.size
    cells = n + 2
    corners = np.asarray(corners, F32).reshape(-1, 4, 2)
    out = np.full((len(corners), 3), -1, np.int64)
    if len(corners) == 0:
        return out
    luma = np.asarray(luma)
    side = np.linalg.norm(np.roll(corners, -1, axis=1) - corners, axis=2)
    a = F32(0.5) * (side[:, 0] + side[:, 2])
    b = F32(0.5) * (side[:, 1] + side[:, 3])
    aspect_ok = np.maximum(a, b) <= F32(opts["maxAspect"]) * np.minimum(a, b)
    H = square_to_quad(corners)
    means = cell_means(luma, H, cells)
    br, bc = _border_order(cells)
    border = means[:, br, bc]
    black = border[:, 0]
    for k in range(1, border.shape[1]):
        black = black + border[:, k]
    black = black / F32(border.shape[1])
    ring = _ring(luma, H, cells) / F32(border.shape[1])
    code = means[:, 1:-1, 1:-1].reshape(len(corners), n * n)
    brightest = np.maximum(code.max(axis=1), F32(0.0))
    white = np.maximum(ring, brightest)
    threshold = F32(0.5) * (black + white)
    max_hamming = opts["maxHamming"] if opts["maxHamming"] >= 0 else int(d.max_correction * 0.6)
    border_errors = int(np.floor(4 * (n + 1) * opts["borderErrorRate"]))
    errors = (border > threshold[:, None]).sum(axis=1)
    quarter = F32(0.25) * (white - black)
    uncertain = ((code > (black + quarter)[:, None]) & (code < (white - quarter)[:, None])).sum(1)
    contrast = F32(opts["minContrast"])
    ok = aspect_ok & (white - black >= contrast) & (ring - black >= contrast)
    ok &= (errors <= border_errors) & (uncertain <= int(n * n * opts["uncertainRate"]))
    bits = (code > threshold[:, None]).astype(np.uint8)  # (Q, n²), row-major from corner 0
    table = d.rotations().reshape(4, len(d), n * n)  # (4, M, n²)
    dist = (bits[:, None, None, :] != table[None]).sum(axis=3)  # (Q, 4, M)
    best_per_id = dist.min(axis=1)  # (Q, M)
    best_id = best_per_id.argmin(axis=1)  # lowest distance, then the lower id
    best = best_per_id[np.arange(len(corners)), best_id]
    rotation = dist[np.arange(len(corners)), :, best_id].argmin(axis=1)  # then lower rotation
    ok &= best <= max_hamming
    out[ok, 0] = best_id[ok]
    out[ok, 1] = rotation[ok]
    out[ok, 2] = best[ok]
    return out


def dedupe(corners: np.ndarray, ids: np.ndarray, hamming: np.ndarray) -> np.ndarray:
    """Kept indices (in list order) of markers found once: see markers.js's dedupeMarkers."""
    n = len(ids)
    c = np.asarray(corners, np.float64).reshape(n, 4, 2)
    centre = c.mean(axis=1)
    x, y = c[..., 0], c[..., 1]
    area = 0.5 * np.abs((x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y).sum(axis=1))
    side = np.sqrt(area)
    order = sorted(range(n), key=lambda k: (int(hamming[k]), -side[k], k))
    kept: list[int] = []
    for k in order:
        twin = False
        for j in kept:
            d = np.hypot(*(centre[k] - centre[j]))
            limit = (0.5 if ids[k] == ids[j] else 0.25) * min(side[k], side[j])
            if d < limit:
                twin = True
                break
        if not twin:
            kept.append(k)
    return np.array(sorted(kept), np.int64)


def find_markers(
    luma: np.ndarray, quad_corners: np.ndarray, options: dict[str, Any] | None = None
) -> Markers:
    """The markers among quads ``quad_corners`` (Q, 4, 2) of the image with luma ``luma``."""
    opts = validate_marker_options(options)
    quad_corners = np.asarray(quad_corners, F32).reshape(-1, 4, 2)
    code = decode_quads(luma, quad_corners, opts)
    found = np.flatnonzero(code[:, 0] >= 0)
    first = (4 - code[found, 1]) % 4
    turn = (first[:, None] + np.arange(4)[None, :]) % 4
    corners = np.take_along_axis(quad_corners[found], turn[..., None], axis=1)
    ids = code[found, 0]
    hamming = code[found, 2]
    keep = dedupe(corners, ids, hamming) if len(found) else np.zeros(0, np.int64)
    markers = Markers(opts["dictionary"], ids[keep], corners[keep], hamming[keep], found[keep])
    if opts["camera"] is not None:
        poses = [marker_pose(c, opts["size"], opts["camera"]) for c in markers.corners]
        markers.rotation = np.array([p[0] for p in poses]).reshape(-1, 3, 3)
        markers.translation = np.array([p[1] for p in poses]).reshape(-1, 3)
        markers.reprojection = np.array([p[2] for p in poses])
    return markers
