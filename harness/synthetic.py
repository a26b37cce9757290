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
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from PIL import Image

__all__ = [
    "BROAD_KINDS",
    "CAMERAS",
    "DEGRADATIONS",
    "HELD_OUT_SEED",
    "SUPERSAMPLE",
    "TUNING_SEED",
    "BroadScene",
    "CameraModel",
    "Degradation",
    "EdgeScene",
    "benchmark_set",
    "broad_set",
    "circle",
    "degrade",
    "edge_at_angle",
    "gaussian_blur",
    "make_broad_scene",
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


class _Grid:
    """The jittered grid both generators lay scenes out on: ``rows × cols`` cells of about
    ``CELL_SIZE`` px, one shape per cell inside a circle of radius at most ``r_max`` (the
    cell's inscribed circle less ``CELL_MARGIN``), so shapes never overlap or touch."""

    def __init__(self, width: int, height: int) -> None:
        self.cols = max(1, round(width / CELL_SIZE))
        self.rows = max(1, round(height / CELL_SIZE))
        self.cw, self.ch = width / self.cols, height / self.rows
        self.r_max = min(self.cw, self.ch) / 2 - CELL_MARGIN
        if self.r_max < 20:
            raise ValueError(f"image {width}x{height} is too small for the layout")

    def place(self, rng: np.random.Generator, row: int, col: int) -> tuple[FloatArray, float]:
        """(centre, radius) of the shape in cell (row, col): a radius of 60–100 % of
        ``r_max``, the centre moved off the cell's centre by at most the slack left. The two
        draws, in this order, are part of every seed's scenes: keep them."""
        radius = self.r_max * rng.uniform(0.6, 1.0)
        slack = self.r_max - radius
        centre = np.array([-0.5 + (col + 0.5) * self.cw, -0.5 + (row + 0.5) * self.ch])
        return centre + rng.uniform(-slack, slack, 2), radius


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
    grid = _Grid(width, height)
    rows, cols = grid.rows, grid.cols
    # Backgrounds leave room for MIN_CONTRAST against the markers' black, and both ways
    # for the other shapes.
    background = float(rng.integers(70, 201))
    polygons: list[tuple[Polygon, float]] = []
    segments: list[FloatArray] = []
    for row in range(rows):
        for col in range(cols):
            kind = SHAPE_KINDS[int(rng.integers(len(SHAPE_KINDS)))]
            center, radius = grid.place(rng, row, col)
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


def squares_at_layer_boundary(
    side: float, bins: int = 16, contrast: tuple[float, float] = (3.0, 242.0)
) -> tuple[UInt8Array, FloatArray]:
    """48 squares of ``side`` px on a 640×480 frame, turned by a bin centre (j + ½)·360°/bins
    plus −1.5°…+1.4° in 1/16° steps: every side lies at or next to the boundary between two
    layers' central halves, where both layers hold its atoms and exactly one must report it.
    The centres step by fractions of a pixel, so the sides' end atoms fall differently.
    Returns the image and the (192, 4) sides."""
    polys, truth = [], []
    for k in range(48):
        angle = np.deg2rad(180.0 / bins + (k - 24) * 0.0625)
        centre = np.array(
            [40.0 + (k % 8) * 75 + (0.37 * k) % 1, 40.0 + (k // 8) * 75 + (0.21 * k) % 1]
        )
        poly = _rect(centre, side, side, angle)
        polys.append((poly, contrast[1]))
        truth.append(_sides(poly))
    return render_polygons(640, 480, contrast[0], polys), np.vstack(truth)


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


# --------------------------------------------------------------------------- broadened scenes
#
# The sets above are what the detector was tuned on, and it saturates them. The broadened
# generator below adds what a camera sees and those sets lack: acute corners, short sides,
# curved outlines, 1-3 px bars, low contrast, gradient and textured backgrounds, a range
# of optical blur, vignetting, signal-dependent noise on a Bayer mosaic then demosaicked,
# colour JPEG. Its ground truth stays exact: every straight side of a shape is a segment
# (down to BROAD_MIN_GT px), labelled with the scene element it belongs to; a curved
# outline has no straight ground truth and is covered by an *ignore mask* instead (a band
# of IGNORE_BAND px either side of the curve), so a detector that follows an arc with
# chords is neither rewarded nor punished for it (harness.scoring.score_image).

TUNING_SEED = 0
"""The broadened sets' seed that may be looked at while tuning the detector."""

HELD_OUT_SEED = 2027
"""A seed that tuning never sees: report it, never tune on it. Its scenes are drawn from
the same distribution as TUNING_SEED's, so a gap between the two is overfitting."""

BROAD_STREAM = 21
"""Prefix of every broadened scene's generator seed, so that no broadened scene shares a
random stream with the original sets (which seed ``(seed, i)``)."""

BROAD_MIN_GT = 6.0
"""Shortest straight side kept as ground truth in the broadened scenes (px)."""

IGNORE_BAND = 3.0
"""Half-width (px) of the ignore mask along curved outlines."""

BROAD_KINDS = (
    "acute",
    "polygon",
    "rectangle",
    "short sides",
    "many-sided",
    "thin bars",
    "ellipse",
    "circular segment",
)
"""The scene elements; a scene's ground truth labels are these names (``ellipse`` has no
straight ground truth, only an ignore band; ``circular segment`` contributes its chord)."""


@dataclass(frozen=True)
class CameraModel:
    """Per-image ranges of the broadened degradations; each image draws its own values.

    Applied in camera order: vignetting (radial gain ``1 - k r^2``, r = 1 at the corners),
    optical blur (Gaussian, ``blur_sigma``), a global colour cast, an RGGB Bayer mosaic with
    Poisson-Gaussian noise per photosite (variance ``shot * signal + read^2``, in gray
    levels), bilinear demosaicking, and colour JPEG at ``jpeg_quality``.
    """

    blur_sigma: tuple[float, float]
    vignetting: tuple[float, float]
    shot: tuple[float, float]
    read: tuple[float, float]
    jpeg_quality: tuple[int, int]


CAMERAS: dict[str, CameraModel] = {
    "low": CameraModel((0.5, 1.2), (0.1, 0.3), (0.01, 0.03), (0.8, 1.5), (80, 95)),
    "high": CameraModel((1.0, 2.2), (0.2, 0.45), (0.3, 0.6), (3.0, 5.0), (35, 60)),
}
"""``low``: a good camera in good light (noise sigma about 1.3-2 gray levels at mid gray);
``high``: a phone in dim light (about 7-10)."""


class BroadScene(NamedTuple):
    """A broadened scene: RGB image, ground truth, a label per segment, ignore mask."""

    image: UInt8Array  # (H, W, 3)
    gt: FloatArray  # (M, 4)
    labels: NDArray[np.str_]  # (M,)
    ignore: NDArray[np.bool_]  # (H, W)


def _ss_coords(n: int, ss: int) -> FloatArray:
    """Centres of ``n * ss`` supersampled pixels in output pixel coordinates."""
    return (np.arange(n * ss, dtype=np.float64) + 0.5) / ss - 0.5


def _background_field(rng: np.random.Generator, width: int, height: int, ss: int) -> FloatArray:
    """A smooth gradient plus low-frequency texture plus fine grain, at supersampled
    resolution: no step edges anywhere, but a background that is not flat."""
    xs, ys = _ss_coords(width, ss), _ss_coords(height, ss)
    base = float(rng.uniform(60, 190))
    g = rng.uniform(-1, 1, 2) * rng.uniform(0, 60) / max(width, height)  # up to 60 levels
    field = base + g[0] * (xs[None, :] - width / 2) + g[1] * (ys[:, None] - height / 2)
    amplitude = rng.uniform(0, 6)
    for _ in range(5):
        wavelength = rng.uniform(40, 200)
        theta = rng.uniform(0, np.pi)
        phase = rng.uniform(0, 2 * np.pi)
        k = 2 * np.pi / wavelength
        field = field + (amplitude / 5) * np.sin(
            k * (np.cos(theta) * xs[None, :] + np.sin(theta) * ys[:, None]) + phase
        )
    grain = gaussian_blur(rng.normal(0, 1, (height, width)), 1.2)
    grain *= rng.uniform(0, 3) / max(float(grain.std()), 1e-9)
    field = field + np.repeat(np.repeat(grain, ss, axis=0), ss, axis=1)
    return field.astype(np.float32)


def _shape_gray(rng: np.random.Generator, background: float) -> float:
    """A fill level that steps ``12..120`` gray levels (log-uniform) off ``background``."""
    contrast = float(np.exp(rng.uniform(np.log(12), np.log(120))))
    sign = 1.0 if rng.random() < 0.5 else -1.0
    value = background + sign * contrast
    if not 8 <= value <= 247:
        value = background - sign * contrast
    return float(np.clip(value, 8, 247))


class _Region(NamedTuple):
    """A filled shape: ``inside(x, y)`` on supersampled centres in its bounding box."""

    bbox: tuple[float, float, float, float]  # x0, y0, x1, y1 in output pixels
    inside: Callable[[FloatArray, FloatArray], NDArray[np.bool_]]
    gray: float
    slope: tuple[float, float]  # fill gradient (levels per px), centred on the bbox


def _polygon_region(poly: Polygon, gray: float, slope: tuple[float, float]) -> _Region:
    poly = _convex_ccw(poly)

    def inside(x: FloatArray, y: FloatArray) -> NDArray[np.bool_]:
        ok = np.ones((y.shape[0], x.shape[0]), dtype=bool)
        for (px, py), (qx, qy) in zip(poly, np.roll(poly, -1, axis=0), strict=True):
            ok &= ((qx - px) * (y[:, None] - py) - (qy - py) * (x[None, :] - px)) >= 0
        return ok

    lo, hi = poly.min(axis=0), poly.max(axis=0)
    return _Region((lo[0], lo[1], hi[0], hi[1]), inside, gray, slope)


def _fill_regions(canvas: NDArray[np.float32], regions: Sequence[_Region], ss: int) -> None:
    hs, ws = canvas.shape
    for region in regions:
        x0, y0, x1, y1 = region.bbox
        j0 = max(0, int(np.floor((x0 + 0.5) * ss - 0.5)))
        i0 = max(0, int(np.floor((y0 + 0.5) * ss - 0.5)))
        j1 = min(ws, int(np.ceil((x1 + 0.5) * ss - 0.5)) + 1)
        i1 = min(hs, int(np.ceil((y1 + 0.5) * ss - 0.5)) + 1)
        if j0 >= j1 or i0 >= i1:
            continue
        xs = (np.arange(j0, j1, dtype=np.float64) + 0.5) / ss - 0.5
        ys = (np.arange(i0, i1, dtype=np.float64) + 0.5) / ss - 0.5
        ok = region.inside(xs, ys)
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        value = (
            region.gray
            + region.slope[0] * (xs[None, :] - cx)
            + region.slope[1] * (ys[:, None] - cy)
        )
        block = canvas[i0:i1, j0:j1]
        block[ok] = np.broadcast_to(value, ok.shape)[ok]


def _slope(
    rng: np.random.Generator, gray: float, background: float, radius: float
) -> tuple[float, float]:
    """A fill gradient that changes the fill by at most 30 % of its contrast over
    ``radius``, so the step along every side keeps its sign."""
    magnitude = rng.uniform(0, 0.3) * abs(gray - background) / max(radius, 1.0)
    a = rng.uniform(0, 2 * np.pi)
    return (magnitude * np.cos(a), magnitude * np.sin(a))


def _fit_in_circle(poly: Polygon, center: FloatArray, radius: float) -> Polygon:
    """``poly`` moved so its bounding box centre is ``center``, shrunk to lie in the circle."""
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    poly = poly - (lo + hi) / 2
    reach = float(np.linalg.norm(poly, axis=1).max())
    return center + poly * min(1.0, radius / max(reach, 1e-9))


def _acute(rng: np.random.Generator, radius: float) -> Polygon:
    """A triangle with one corner of 8-30 degrees, or a kite with two such tips."""
    tip = np.deg2rad(rng.uniform(8, 30))
    rot = rng.uniform(0, 2 * np.pi)
    if rng.random() < 0.6:
        l1, l2 = rng.uniform(1.3, 2.0, 2) * radius
        pts = np.array([[0.0, 0.0], [l1, 0.0], [l2 * np.cos(tip), l2 * np.sin(tip)]])
    else:  # kite: tips at both ends of its long axis
        length = rng.uniform(1.4, 2.0) * radius
        half = np.tan(tip / 2) * length / 2
        pts = np.array([[0.0, 0.0], [length / 2, -half], [length, 0.0], [length / 2, half]])
    return pts @ _rotation(rot).T


def _many_sided(rng: np.random.Generator, radius: float) -> Polygon:
    """A regular-ish 8-12-gon: obtuse corners of 135-150 degrees between short sides."""
    n = int(rng.integers(8, 13))
    ang = rng.uniform(0, 2 * np.pi) + 2 * np.pi * np.arange(n) / n
    ang += rng.uniform(-0.25, 0.25, n) * (2 * np.pi / n)
    r = radius * rng.uniform(0.92, 1.0, n)
    return np.column_stack([r * np.cos(ang), r * np.sin(ang)])


def _place_small(
    rng: np.random.Generator, center: FloatArray, radius: float, count: int
) -> list[tuple[FloatArray, float]]:
    """Up to ``count`` disjoint small circles (radius 5-16 px) inside the cell's circle."""
    placed: list[tuple[FloatArray, float]] = []
    for _ in range(count * 20):
        if len(placed) == count:
            break
        r = float(rng.uniform(5, 16))
        off = rng.uniform(-1, 1, 2) * (radius - r)
        if np.linalg.norm(off) > radius - r:
            continue
        c = center + off
        if all(np.linalg.norm(c - pc) > r + pr + 4 for pc, pr in placed):
            placed.append((c, r))
    return placed


def _ellipse(
    c: FloatArray, a: float, b: float, angle: float
) -> tuple[
    Callable[[FloatArray, FloatArray], NDArray[np.bool_]],
    Callable[[FloatArray, FloatArray], FloatArray],
]:
    """Inside test and approximate distance to the outline of an ellipse (semi-axes a, b,
    major axis at ``angle``), both on the grid ``x`` (columns) by ``y`` (rows)."""
    cos, sin = np.cos(angle), np.sin(angle)

    def implicit(x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        dx, dy = x[None, :] - c[0], y[:, None] - c[1]
        u, v = cos * dx + sin * dy, -sin * dx + cos * dy
        return (u / a) ** 2 + (v / b) ** 2 - 1.0, 2 * np.hypot(u / a**2, v / b**2)

    def inside(x: FloatArray, y: FloatArray) -> NDArray[np.bool_]:
        return implicit(x, y)[0] <= 0

    def distance(x: FloatArray, y: FloatArray) -> FloatArray:
        """First-order distance to the outline, |f| / |grad f|: exact enough within the
        few pixels of the ignore band."""
        f, grad = implicit(x, y)
        return np.abs(f) / np.maximum(grad, 1e-9)

    return inside, distance


def _broad_shape(
    kind: str,
    rng: np.random.Generator,
    center: FloatArray,
    radius: float,
    background: float,
    xs: FloatArray,
    ys: FloatArray,
    ignore: NDArray[np.bool_],
) -> tuple[list[_Region], list[FloatArray], list[str]]:
    """Regions, straight ground truth and its labels for one cell; marks ``ignore``."""
    regions: list[_Region] = []
    gts: list[FloatArray] = []
    labels: list[str] = []

    def polygon(poly: Polygon, label: str, r: float) -> None:
        gray = _shape_gray(rng, background)
        regions.append(_polygon_region(poly, gray, _slope(rng, gray, background, r)))
        sides = _sides(_convex_ccw(poly))
        gts.append(sides)
        labels.extend([label] * len(sides))

    if kind == "acute":
        polygon(_fit_in_circle(_acute(rng, radius), center, radius), kind, radius)
    elif kind == "polygon":
        n = int(rng.integers(4, 8))
        polygon(center + _points_on_circle(rng, n, radius, 360.0 / n / 2.5), kind, radius)
    elif kind == "rectangle":
        diag = rng.uniform(np.deg2rad(25), np.deg2rad(65))
        length, width = 2 * radius * np.cos(diag), 2 * radius * np.sin(diag)
        polygon(_rect(center, length, width, rng.uniform(0, np.pi)), kind, radius)
    elif kind == "short sides":
        for c, r in _place_small(rng, center, radius, int(rng.integers(3, 7))):
            n = int(rng.integers(3, 6))
            polygon(c + _points_on_circle(rng, n, r, 360.0 / n / 2.5), kind, r)
    elif kind == "many-sided":
        polygon(center + _many_sided(rng, radius), kind, radius)
    elif kind == "thin bars":
        count = int(rng.integers(1, 4))
        widths = rng.uniform(1.0, 3.0, count)
        gaps = rng.uniform(4.0, 12.0, max(count - 1, 0))
        total = widths.sum() + gaps.sum()
        length = rng.uniform(0.5, 1.0) * 2 * np.sqrt(radius**2 - (total / 2) ** 2)
        angle = rng.uniform(0, np.pi)
        starts = np.concatenate(([0.0], np.cumsum(widths[:-1] + gaps)))
        normal = np.array([-np.sin(angle), np.cos(angle)])
        gray = _shape_gray(rng, background)
        for o, w in zip(starts + widths / 2 - total / 2, widths, strict=True):
            poly = _rect(center + o * normal, length, w, angle)
            regions.append(_polygon_region(poly, gray, (0.0, 0.0)))
            sides = _sides(_convex_ccw(poly))
            # The two long edges; a bar's ends (1-3 px) are no line.
            long_sides = sides[np.hypot(sides[:, 2] - sides[:, 0], sides[:, 3] - sides[:, 1]) > 4]
            gts.append(long_sides)
            labels.extend([kind] * len(long_sides))
    elif kind in ("ellipse", "circular segment"):
        gray = _shape_gray(rng, background)
        slope = _slope(rng, gray, background, radius)
        if kind == "ellipse":
            a = radius * rng.uniform(0.5, 1.0)
            b = a * rng.uniform(0.3, 1.0)
            inside, distance = _ellipse(center, a, b, rng.uniform(0, np.pi))
            half = max(a, b)
            band = distance(xs, ys) <= IGNORE_BAND
        else:
            # A disc cut by a chord at signed distance h from its centre: one straight side
            # (ground truth) meeting an arc (ignored) at two corners.
            r = radius
            h = rng.uniform(-0.5, 0.6) * r
            phi = rng.uniform(0, 2 * np.pi)
            n = np.array([np.cos(phi), np.sin(phi)])

            def inside(x: FloatArray, y: FloatArray) -> NDArray[np.bool_]:
                dx, dy = x[None, :] - center[0], y[:, None] - center[1]
                return (dx**2 + dy**2 <= r**2) & (dx * n[0] + dy * n[1] <= h)

            half = r
            dx, dy = xs[None, :] - center[0], ys[:, None] - center[1]
            on_arc = np.abs(np.hypot(dx, dy) - r) <= IGNORE_BAND
            band = on_arc & (dx * n[0] + dy * n[1] <= h + IGNORE_BAND)
            t = np.array([-n[1], n[0]])
            half_chord = np.sqrt(r**2 - h**2)
            p1, p2 = center + h * n - half_chord * t, center + h * n + half_chord * t
            gts.append(np.array([[*p1, *p2]]))
            labels.append(kind)
        regions.append(
            _Region(
                (center[0] - half, center[1] - half, center[0] + half, center[1] + half),
                inside,
                gray,
                slope,
            )
        )
        ignore |= band
    else:
        raise ValueError(f"unknown broadened shape kind {kind!r}")
    return regions, gts, labels


def _camera(scene: FloatArray, spec: CameraModel, rng: np.random.Generator) -> UInt8Array:
    """The degradations of :class:`CameraModel` on a float gray scene; RGB uint8 out."""
    h, w = scene.shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    r2 = ((xx - (w - 1) / 2) ** 2 + (yy - (h - 1) / 2) ** 2) / (
        ((w - 1) / 2) ** 2 + ((h - 1) / 2) ** 2
    )
    img = scene.astype(np.float64) * (1.0 - rng.uniform(*spec.vignetting) * r2)
    img = gaussian_blur(img, float(rng.uniform(*spec.blur_sigma)))
    # A colour cast: per-channel gains normalised to keep BT.601 luma unchanged.
    gains = np.array([rng.uniform(0.85, 1.15), 1.0, rng.uniform(0.8, 1.2)])
    gains /= 0.299 * gains[0] + 0.587 * gains[1] + 0.114 * gains[2]
    rgb = img[:, :, None] * gains[None, None, :]
    # RGGB mosaic: each photosite keeps one channel, with its own shot and read noise.
    channel = np.empty((h, w), dtype=np.int64)
    channel[0::2, 0::2], channel[0::2, 1::2] = 0, 1
    channel[1::2, 0::2], channel[1::2, 1::2] = 1, 2
    raw = np.take_along_axis(rgb, channel[:, :, None], axis=2)[:, :, 0]
    shot, read = float(rng.uniform(*spec.shot)), float(rng.uniform(*spec.read))
    raw = raw + rng.normal(0.0, 1.0, raw.shape) * np.sqrt(shot * np.maximum(raw, 0) + read**2)
    raw = np.clip(raw, 0, 255)
    out = _demosaic_bilinear(raw, channel)
    out = np.clip(np.rint(out), 0, 255).astype(np.uint8)
    return _jpeg_roundtrip(out, int(rng.integers(spec.jpeg_quality[0], spec.jpeg_quality[1] + 1)))


def _demosaic_bilinear(raw: FloatArray, channel: NDArray[np.int64]) -> FloatArray:
    """Bilinear demosaicking: each channel is the normalised 3x3 weighted mean of the
    photosites of that channel around each pixel (weights 1, 2, 4 by distance)."""
    h, w = raw.shape
    kernel = np.array([[1.0, 2.0, 1.0], [2.0, 4.0, 2.0], [1.0, 2.0, 1.0]])
    out = np.empty((h, w, 3))
    for c in range(3):
        sel = (channel == c).astype(np.float64)
        num = np.pad(raw * sel, 1, mode="reflect")
        den = np.pad(sel, 1, mode="reflect")
        acc_n = np.zeros((h, w))
        acc_d = np.zeros((h, w))
        for dy in range(3):
            for dx in range(3):
                acc_n += kernel[dy, dx] * num[dy : dy + h, dx : dx + w]
                acc_d += kernel[dy, dx] * den[dy : dy + h, dx : dx + w]
        out[:, :, c] = np.where(sel > 0, raw, acc_n / np.maximum(acc_d, 1e-9))
    return out


def make_broad_scene(
    rng: np.random.Generator,
    level: str = "low",
    width: int = 640,
    height: int = 480,
    camera_rng: np.random.Generator | None = None,
    ss: int = SUPERSAMPLE,
) -> BroadScene:
    """One broadened scene at camera ``level`` (a key of :data:`CAMERAS`, or ``clean``
    for the noiseless gray render as RGB). The layout, shapes and ground truth come from
    ``rng``, the camera's draws from ``camera_rng`` (default: ``rng`` after the layout), so
    with a separate camera generator every level shows the same scene."""
    if level != "clean" and level not in CAMERAS:
        raise ValueError(f"unknown level {level!r}; choose from clean, {', '.join(CAMERAS)}")
    grid = _Grid(width, height)
    rows, cols = grid.rows, grid.cols
    canvas = _background_field(rng, width, height, ss)
    xs = np.arange(width, dtype=np.float64)
    ys = np.arange(height, dtype=np.float64)
    ignore = np.zeros((height, width), dtype=bool)
    regions: list[_Region] = []
    gts: list[FloatArray] = []
    labels: list[str] = []
    # Every kind once per scene where the cells allow, the rest drawn at random, shuffled.
    n_cells = rows * cols
    kinds = list(BROAD_KINDS) * (n_cells // len(BROAD_KINDS))
    kinds += [BROAD_KINDS[int(k)] for k in rng.integers(len(BROAD_KINDS), size=n_cells)]
    kinds = [kinds[int(i)] for i in rng.permutation(n_cells)]
    for cell, kind in enumerate(kinds):
        row, col = divmod(cell, cols)
        centre, radius = grid.place(rng, row, col)
        ic = int(np.clip(np.rint(centre[1]), 0, height - 1)) * ss
        jc = int(np.clip(np.rint(centre[0]), 0, width - 1)) * ss
        background = float(canvas[ic, jc])
        r, g, lab = _broad_shape(kind, rng, centre, radius, background, xs, ys, ignore)
        regions += r
        gts += g
        labels += lab
    _fill_regions(canvas, regions, ss)
    hs, ws = canvas.shape
    scene = canvas.reshape(hs // ss, ss, ws // ss, ss).mean(axis=(1, 3))
    gt = np.vstack(gts) if gts else np.zeros((0, 4))
    label_arr = np.asarray(labels, dtype=str)
    keep = np.hypot(gt[:, 2] - gt[:, 0], gt[:, 3] - gt[:, 1]) >= BROAD_MIN_GT
    if level == "clean":
        gray = np.clip(np.rint(scene), 0, 255).astype(np.uint8)
        image = np.repeat(gray[:, :, None], 3, axis=2)
    else:
        image = _camera(scene, CAMERAS[level], rng if camera_rng is None else camera_rng)
    return BroadScene(image, gt[keep], label_arr[keep], ignore)


def broad_set(
    level: str = "low",
    count: int = 20,
    seed: int = TUNING_SEED,
    width: int = 640,
    height: int = 480,
) -> list[tuple[str, BroadScene]]:
    """``count`` broadened scenes ``(name, scene)`` at camera ``level``.

    Scene ``i`` draws its layout from ``(BROAD_STREAM, seed, i)``, so the scenes are the
    same at every level and a set of 5 is a prefix of a set of 20; the camera draws from
    ``(BROAD_STREAM, seed, i, 1000 + level index)``. Use :data:`TUNING_SEED` while tuning
    and report :data:`HELD_OUT_SEED` apart from it.
    """
    levels = ["clean", *CAMERAS]
    if level not in levels:
        raise ValueError(f"unknown level {level!r}; choose from {', '.join(levels)}")
    out = []
    for i in range(count):
        layout = np.random.default_rng([BROAD_STREAM, seed, i])
        camera = np.random.default_rng([BROAD_STREAM, seed, i, 1000 + levels.index(level)])
        scene = make_broad_scene(layout, level, width, height, camera_rng=camera)
        out.append((f"broad-s{seed}-{i:03d}-{level}", scene))
    return out
