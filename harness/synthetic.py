"""Deterministic synthetic scenes with exact line segment ground truth.

Why synthetic: real benchmarks (wireframe, YorkUrban) have hand-drawn ground truth that
is incomplete and off by a pixel or two, which blurs the comparison of sub-pixel
detectors. Here every ground truth segment is a polygon side whose exact position is
known, and nothing else in the image is a step edge (apart from polygon sides dropped
for being shorter than ``min_gt_length``).

Coordinates: pixels, origin top-left, x right, y down, pixel centres at integers, so
output pixel ``(0, 0)`` covers ``[-0.5, 0.5]^2`` and the image spans
``[-0.5, W - 0.5] x [-0.5, H - 0.5]``.

Rendering: each scene is rendered at ``SUPERSAMPLE`` (4x) resolution by testing the
centre of every supersampled pixel against the polygon's half-planes, then box
downsampled by 4. Supersampled pixel ``i`` has its centre at ``(i + 0.5) / 4 - 0.5`` in
output pixels; those centres never fall on a half-integer, so a polygon whose sides lie
on pixel boundaries renders to exact, unblended pixel values.

Scenes are laid out on a jittered grid of cells with one shape per cell, each shape
inside a circle that fits its cell with a margin, so shapes never overlap or touch and
every polygon side is a step edge between the shape and the background.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from PIL import Image

__all__ = [
    "DEGRADATIONS",
    "SUPERSAMPLE",
    "Degradation",
    "EdgeScene",
    "benchmark_set",
    "circle",
    "degrade",
    "edge_at_angle",
    "gaussian_blur",
    "make_scene",
    "render_polygons",
]

FloatArray = NDArray[np.float64]
UInt8Array = NDArray[np.uint8]

SUPERSAMPLE = 4
"""Supersampling factor per axis used for anti-aliasing."""

MIN_CONTRAST = 40
"""Minimum gray-level difference between any shape and the region around it."""

CELL_SIZE = 160
"""Nominal side of a layout cell in output pixels."""

CELL_MARGIN = 6.0
"""Clearance between a shape's bounding circle and its cell's border, in pixels."""

SHAPE_KINDS = ("triangle", "pentagon", "rectangle", "bar", "stripes", "marker")


@dataclass(frozen=True)
class Degradation:
    """Camera-like degradations, applied in this order: blur, noise, JPEG."""

    blur_sigma: float
    noise_sigma: float
    jpeg_quality: int | None


DEGRADATIONS: dict[str, Degradation | None] = {
    "clean": None,
    "low": Degradation(blur_sigma=0.6, noise_sigma=2.0, jpeg_quality=90),
    "high": Degradation(blur_sigma=1.5, noise_sigma=12.0, jpeg_quality=40),
}
"""Named levels; ``clean`` is the undegraded render."""


# --------------------------------------------------------------------------- rendering


Polygon = NDArray[np.float64]  # (K, 2) vertices, x and y in output pixels


def _signed_area(poly: Polygon) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _convex_ccw(poly: Polygon) -> Polygon:
    """Return ``poly`` with positive shoelace area; reject non-convex polygons.

    The half-plane rasteriser is only correct for convex polygons, and every shape here
    is convex by construction, so a failure means a generator bug.
    """
    poly = np.asarray(poly, dtype=np.float64)
    if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
        raise ValueError(f"polygon must have shape (K>=3, 2), got {poly.shape}")
    if _signed_area(poly) < 0:
        poly = poly[::-1]
    e = np.roll(poly, -1, axis=0) - poly
    turn = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    if np.any(turn <= 0):
        raise ValueError("polygon is not strictly convex")
    return poly


def _fill_convex(canvas: NDArray[np.float32], poly: Polygon, value: float, ss: int) -> None:
    """Set supersampled pixels of ``canvas`` whose centre is inside ``poly`` to ``value``.

    ``poly`` is in output pixels; only its bounding box is tested, one half-plane
    (``cross(edge, centre - start) >= 0`` for a positively oriented polygon) per side.
    """
    poly = _convex_ccw(poly)
    hs, ws = canvas.shape
    # Supersampled index i has centre c = (i + 0.5) / ss - 0.5  <=>  i = (c + 0.5) * ss - 0.5
    lo = (poly.min(axis=0) + 0.5) * ss - 0.5
    hi = (poly.max(axis=0) + 0.5) * ss - 0.5
    j0, i0 = max(0, int(np.floor(lo[0]))), max(0, int(np.floor(lo[1])))
    j1, i1 = min(ws, int(np.ceil(hi[0])) + 1), min(hs, int(np.ceil(hi[1])) + 1)
    if j0 >= j1 or i0 >= i1:
        return
    xs = (np.arange(j0, j1, dtype=np.float64) + 0.5) / ss - 0.5
    ys = (np.arange(i0, i1, dtype=np.float64) + 0.5) / ss - 0.5
    inside = np.ones((i1 - i0, j1 - j0), dtype=bool)
    for (px, py), (qx, qy) in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        ex, ey = qx - px, qy - py
        inside &= (ex * (ys[:, None] - py) - ey * (xs[None, :] - px)) >= 0
    canvas[i0:i1, j0:j1][inside] = value


def _downsample(canvas: NDArray[np.float32], ss: int) -> UInt8Array:
    hs, ws = canvas.shape
    box = canvas.reshape(hs // ss, ss, ws // ss, ss).mean(axis=(1, 3))
    return np.clip(np.rint(box), 0, 255).astype(np.uint8)


def render_polygons(
    width: int,
    height: int,
    background: float,
    polygons: Sequence[tuple[Polygon, float]],
    ss: int = SUPERSAMPLE,
) -> UInt8Array:
    """Render convex ``(polygon, gray)`` pairs, later ones on top, anti-aliased by
    ``ss`` x ``ss`` supersampling and box downsampling."""
    canvas = np.full((height * ss, width * ss), background, dtype=np.float32)
    for poly, value in polygons:
        _fill_convex(canvas, poly, value, ss)
    return _downsample(canvas, ss)


def _sides(poly: Polygon) -> FloatArray:
    """The sides of a closed polygon as (K, 4) segments."""
    poly = np.asarray(poly, dtype=np.float64)
    return np.hstack([poly, np.roll(poly, -1, axis=0)])


# --------------------------------------------------------------------------- shapes


def _rotation(angle: float) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def _rect(center: FloatArray, length: float, width: float, angle: float) -> Polygon:
    """Rectangle centred at ``center``, ``length`` along direction ``angle`` (radians)."""
    half = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    half *= np.array([length / 2, width / 2])
    return center + half @ _rotation(angle).T


def homography(src: FloatArray, dst: FloatArray) -> FloatArray:
    """3x3 homography mapping four ``src`` points to four ``dst`` points (DLT, h33 = 1)."""
    a = np.zeros((8, 8))
    b = np.zeros(8)
    for k, ((x, y), (u, v)) in enumerate(zip(src, dst, strict=True)):
        a[2 * k] = [x, y, 1, 0, 0, 0, -u * x, -u * y]
        a[2 * k + 1] = [0, 0, 0, x, y, 1, -v * x, -v * y]
        b[2 * k], b[2 * k + 1] = u, v
    return np.append(np.linalg.solve(a, b), 1.0).reshape(3, 3)


def apply_homography(h: FloatArray, pts: FloatArray) -> FloatArray:
    """Points (K, 2) through the homography ``h``."""
    p = np.hstack([pts, np.ones((pts.shape[0], 1))]) @ h.T
    return p[:, :2] / p[:, 2:3]


def _gray_against(rng: np.random.Generator, background: float) -> float:
    """A gray level at least ``MIN_CONTRAST`` darker or brighter than ``background``."""
    options = []
    if background - MIN_CONTRAST >= 0:
        options.append((max(0.0, background - 140), background - MIN_CONTRAST))
    if background + MIN_CONTRAST <= 255:
        options.append((background + MIN_CONTRAST, min(255.0, background + 140)))
    lo, hi = options[int(rng.integers(len(options)))]
    return float(np.round(rng.uniform(lo, hi)))


def _points_on_circle(
    rng: np.random.Generator, n: int, radius: float, min_gap_deg: float
) -> FloatArray:
    """``n`` points on a circle with angular gaps of at least ``min_gap_deg``: always a
    strictly convex polygon, with no sliver corners."""
    while True:
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        gaps = np.diff(np.append(ang, ang[0] + 2 * np.pi))
        if gaps.min() >= np.deg2rad(min_gap_deg):
            return radius * np.column_stack([np.cos(ang), np.sin(ang)])


@dataclass
class _Shape:
    polygons: list[tuple[Polygon, float]]
    gt: list[FloatArray]


def _make_shape(
    kind: str, rng: np.random.Generator, center: FloatArray, radius: float, background: float
) -> _Shape:
    """One shape inside the circle (``center``, ``radius``) and its step edges."""
    gray = _gray_against(rng, background)
    angle = rng.uniform(0, np.pi)
    if kind in ("triangle", "pentagon"):
        n, gap = (3, 50.0) if kind == "triangle" else (5, 35.0)
        poly = center + _points_on_circle(rng, n, radius, gap)
        return _Shape([(poly, gray)], [_sides(poly)])
    if kind == "rectangle":
        # Corners on the bounding circle; the diagonal's angle sets the aspect ratio.
        diag = rng.uniform(np.deg2rad(25), np.deg2rad(65))
        length, width = 2 * radius * np.cos(diag), 2 * radius * np.sin(diag)
        poly = _rect(center, length, width, angle)
        return _Shape([(poly, gray)], [_sides(poly)])
    if kind == "bar":
        width = rng.uniform(3.0, 8.0)
        length = rng.uniform(0.6, 1.0) * 2 * np.sqrt(radius**2 - (width / 2) ** 2)
        poly = _rect(center, length, width, angle)
        return _Shape([(poly, gray)], [_sides(poly)])
    if kind == "stripes":
        count = int(rng.integers(3, 7))
        widths = rng.uniform(3.0, 8.0, count)
        gaps = rng.uniform(4.0, 10.0, count - 1)
        # Keep the group at most 1.2 radii across so the stripes stay long.
        while count > 3 and widths[:count].sum() + gaps[: count - 1].sum() > 1.2 * radius:
            count -= 1
        widths, gaps = widths[:count], gaps[: count - 1]
        total = widths.sum() + gaps.sum()
        length = rng.uniform(0.6, 1.0) * 2 * np.sqrt(radius**2 - (total / 2) ** 2)
        starts = np.concatenate(([0.0], np.cumsum(widths[:-1] + gaps)))
        offsets = starts + widths / 2 - total / 2  # across the stripes, centred
        normal = np.array([-np.sin(angle), np.cos(angle)])
        polys = [
            _rect(center + o * normal, length, w, angle)
            for o, w in zip(offsets, widths, strict=True)
        ]
        return _Shape([(p, gray) for p in polys], [_sides(p) for p in polys])
    if kind == "marker":
        # A unit square (black, with a white inner square) warped by a homography that
        # moves each corner of a rotated square by up to 15% of its side: a perspective
        # view that stays convex. Lines map to lines, so the inner sides stay straight.
        # Corners reach at most (1/sqrt(2) + 0.15 sqrt(2)) ~ 0.92 sides from the centre.
        side = radius / 0.92
        corners = _rect(np.zeros(2), side, side, angle)
        corners += rng.uniform(-0.15, 0.15, (4, 2)) * side
        corners = center + corners * min(1.0, radius / np.linalg.norm(corners, axis=1).max())
        unit = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64)
        inner_frac = rng.uniform(0.22, 0.3)
        inner_unit = inner_frac + unit * (1 - 2 * inner_frac)
        h = homography(unit, corners)
        inner = apply_homography(h, inner_unit)
        black = float(rng.integers(0, 26))
        white = float(rng.integers(230, 256))
        return _Shape([(corners, black), (inner, white)], [_sides(corners), _sides(inner)])
    raise ValueError(f"unknown shape kind {kind!r}")


def make_scene(
    rng: np.random.Generator,
    width: int = 640,
    height: int = 480,
    min_gt_length: float = 15.0,
) -> tuple[UInt8Array, FloatArray]:
    """Render one clean scene; return ``(image uint8 (H, W), gt float64 (M, 4))``.

    The ground truth is every polygon side at least ``min_gt_length`` pixels long:
    polygon and rectangle sides, the two long edges of each bar (its ends are shorter
    than the minimum for the default), and the outer and inner sides of each marker.
    """
    cols = max(1, round(width / CELL_SIZE))
    rows = max(1, round(height / CELL_SIZE))
    cw, ch = width / cols, height / rows
    r_max = min(cw, ch) / 2 - CELL_MARGIN
    if r_max < 20:
        raise ValueError(f"image {width}x{height} is too small for the layout")
    # Backgrounds leave room for MIN_CONTRAST against the markers' black, and both ways
    # for the other shapes.
    background = float(rng.integers(70, 201))
    polygons: list[tuple[Polygon, float]] = []
    segments: list[FloatArray] = []
    for row in range(rows):
        for col in range(cols):
            kind = SHAPE_KINDS[int(rng.integers(len(SHAPE_KINDS)))]
            radius = r_max * rng.uniform(0.6, 1.0)
            slack = r_max - radius
            cell_centre = np.array([-0.5 + (col + 0.5) * cw, -0.5 + (row + 0.5) * ch])
            center = cell_centre + rng.uniform(-slack, slack, 2)
            shape = _make_shape(kind, rng, center, radius, background)
            polygons.extend(shape.polygons)
            segments.extend(shape.gt)
    image = render_polygons(width, height, background, polygons)
    gt = np.vstack(segments) if segments else np.zeros((0, 4))
    lengths = np.hypot(gt[:, 2] - gt[:, 0], gt[:, 3] - gt[:, 1])
    return image, gt[lengths >= min_gt_length]


# --------------------------------------------------------------------------- degradations


def gaussian_blur(image: NDArray[np.generic], sigma: float) -> FloatArray:
    """Separable Gaussian blur over the first two axes (reflecting borders), float64.

    The kernel is truncated at ``ceil(3 sigma)`` and normalised to sum 1, so flat areas
    keep their level exactly.
    """
    img = np.asarray(image, dtype=np.float64)
    if sigma <= 0:
        return img.copy()
    radius = max(1, int(np.ceil(3.0 * sigma)))
    taps = np.arange(-radius, radius + 1, dtype=np.float64)
    kernel = np.exp(-0.5 * (taps / sigma) ** 2)
    kernel /= kernel.sum()
    for axis in (0, 1):
        pad = [(0, 0)] * img.ndim
        pad[axis] = (radius, radius)
        padded = np.pad(img, pad, mode="reflect")
        n = img.shape[axis]
        out = np.zeros_like(img)
        for k, w in enumerate(kernel):
            out += w * np.take(padded, np.arange(k, k + n), axis=axis)
        img = out
    return img


def _jpeg_roundtrip(image: UInt8Array, quality: int) -> UInt8Array:
    buf = io.BytesIO()
    Image.fromarray(image).save(buf, format="JPEG", quality=int(quality))
    buf.seek(0)
    with Image.open(buf) as decoded:
        return np.asarray(decoded, dtype=np.uint8).copy()


def degrade(
    image: UInt8Array, level: str | Degradation | None, rng: np.random.Generator
) -> UInt8Array:
    """Blur, add Gaussian noise and JPEG-compress ``image`` (a new array, same shape and
    dtype). ``level`` is a key of :data:`DEGRADATIONS` or a :class:`Degradation`. An
    alpha channel (HxWx4) is kept as is, since JPEG has none."""
    spec = DEGRADATIONS[level] if isinstance(level, str) else level
    img = np.asarray(image)
    if img.dtype != np.uint8:
        raise TypeError(f"image must be uint8, got {img.dtype}")
    if spec is None:
        return img.copy()
    alpha = None
    if img.ndim == 3 and img.shape[2] == 4:
        img, alpha = img[:, :, :3], img[:, :, 3:]
    work = gaussian_blur(img, spec.blur_sigma)
    if spec.noise_sigma > 0:
        work = work + rng.normal(0.0, spec.noise_sigma, work.shape)
    out = np.clip(np.rint(work), 0, 255).astype(np.uint8)
    if spec.jpeg_quality is not None:
        out = _jpeg_roundtrip(out, spec.jpeg_quality)
    if alpha is not None:
        out = np.concatenate([out, alpha], axis=2)
    return out


# --------------------------------------------------------------------------- sets and probes


def benchmark_set(
    level: str = "low",
    count: int = 20,
    width: int = 640,
    height: int = 480,
    seed: int = 0,
) -> list[tuple[str, UInt8Array, FloatArray]]:
    """``count`` scenes as ``(name, image, gt)``, degraded at ``level``.

    Scene ``i`` is drawn from its own generator seeded with ``(seed, i)``, so the scenes
    and their ground truth are the same for every level (and a set of 5 is a prefix of a
    set of 20); the degradation noise has a separate generator per scene and level.
    """
    if level not in DEGRADATIONS:
        raise ValueError(f"unknown level {level!r}; choose from {sorted(DEGRADATIONS)}")
    level_index = list(DEGRADATIONS).index(level)
    out = []
    for i in range(count):
        image, gt = make_scene(np.random.default_rng([seed, i]), width, height)
        image = degrade(image, level, np.random.default_rng([seed, i, 1000 + level_index]))
        out.append((f"synth-s{seed}-{i:03d}-{level}", image, gt))
    return out


class EdgeScene(NamedTuple):
    """A single-rectangle probe image: ``edge`` is the main long side, ``gt`` all four."""

    image: UInt8Array
    edge: FloatArray
    gt: FloatArray


def edge_at_angle(
    angle_deg: float,
    length: float = 300.0,
    size: int = 512,
    contrast: tuple[float, float] = (60.0, 190.0),
    width: float = 120.0,
) -> EdgeScene:
    """A rotated filled rectangle whose long side is a step edge through the image centre.

    The edge has direction ``(cos a, sin a)`` in x-right / y-down coordinates (so a
    growing angle turns clockwise on screen), length ``length``, and its midpoint at the
    image centre ``((size - 1) / 2, (size - 1) / 2)``. The rectangle (``width`` deep)
    lies on the side of normal ``(-sin a, cos a)``. ``contrast`` is (background, fill).
    Returns ``EdgeScene(image, edge (4,), gt (4, 4))``; ``gt[0]`` is ``edge``.
    """
    a = np.deg2rad(angle_deg)
    d = np.array([np.cos(a), np.sin(a)])
    n = np.array([-np.sin(a), np.cos(a)])
    c = np.full(2, (size - 1) / 2.0)
    p1, p2 = c - d * length / 2, c + d * length / 2
    poly = np.array([p1, p2, p2 + n * width, p1 + n * width])
    if poly.min() < -0.5 or poly.max() > size - 0.5:
        raise ValueError("rectangle does not fit in the image")
    bg, fg = contrast
    image = render_polygons(size, size, bg, [(poly, fg)])
    gt = _sides(poly)
    return EdgeScene(image, gt[0].copy(), gt)


def circle(
    radius: float = 80.0,
    size: int = 256,
    contrast: tuple[float, float] = (60.0, 190.0),
    ss: int = SUPERSAMPLE,
) -> UInt8Array:
    """An anti-aliased filled disc centred on the image centre: a shape with no straight
    edges, for checking that a detector does not hallucinate long segments on curves."""
    bg, fg = contrast
    coords = (np.arange(size * ss, dtype=np.float64) + 0.5) / ss - 0.5 - (size - 1) / 2.0
    inside = coords[:, None] ** 2 + coords[None, :] ** 2 <= radius**2
    canvas = np.where(inside, np.float32(fg), np.float32(bg)).astype(np.float32)
    return _downsample(canvas, ss)
