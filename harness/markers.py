"""Synthetic quadrilateral scenes with exact corner ground truth, for the primitive stage.

Square markers (black border, an inner pattern of black and white cells) and plain rectangles,
each warped by a random homography (a perspective view that stays convex), 30–300 px sides,
on a background with clutter lines; then the camera-like degradations of
:mod:`harness.synthetic` (blur, noise, JPEG). Coordinates as everywhere in the project: pixel
centres at integers, y down. Rendering is :func:`harness.synthetic.render_polygons` (4×4
supersampled convex polygons, later ones on top).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .synthetic import DEGRADATIONS, apply_homography, degrade, homography, render_polygons

__all__ = ["QuadScene", "marker_polygons", "quad_scene", "quad_set"]


@dataclass
class QuadScene:
    """One image and its quadrilaterals: ``corners`` (Q, 4, 2), ``kind`` per quad
    ("marker" for a marker's outer border, "rectangle"), ``side`` the shortest side in px."""

    name: str
    image: np.ndarray
    corners: np.ndarray
    kind: list[str]
    side: np.ndarray


UNIT = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def _is_convex(poly: np.ndarray) -> bool:
    e = np.roll(poly, -1, axis=0) - poly
    turn = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    return bool(np.all(turn > 0) or np.all(turn < 0))


def _random_quad(
    rng: np.random.Generator, centre: np.ndarray, side: float, aspect: float, skew: float
) -> np.ndarray:
    """A rectangle of ``side`` × ``side·aspect`` rotated at random, each corner moved by up to
    ``skew`` of the side: a perspective-like convex quadrilateral, clockwise on screen."""
    while True:
        angle = rng.uniform(0, 2 * np.pi)
        c, s = np.cos(angle), np.sin(angle)
        half = (UNIT - 0.5) * np.array([side, side * aspect])
        quad = centre + half @ np.array([[c, -s], [s, c]]).T
        quad = quad + rng.uniform(-skew, skew, (4, 2)) * side
        if _is_convex(quad):
            return quad


def marker_polygons(
    corners: np.ndarray, rng: np.random.Generator, cells: int = 5
) -> list[tuple[np.ndarray, float]]:
    """A square marker through the homography onto ``corners``: a black border one cell wide
    and an inner (cells-2)² pattern of random black and white cells."""
    h = homography(UNIT, corners)
    black = float(rng.integers(0, 30))
    white = float(rng.integers(225, 256))
    polys = [(corners, black)]
    inner = cells - 2
    bits = rng.integers(0, 2, (inner, inner))
    for r in range(inner):
        for c in range(inner):
            if bits[r, c]:
                cell = (UNIT + np.array([c + 1, r + 1])) / cells
                polys.append((apply_homography(h, cell), white))
    return polys


def quad_scene(
    rng: np.random.Generator,
    width: int = 640,
    height: int = 480,
    count: int = 4,
    min_side: float = 30.0,
    max_side: float = 300.0,
    clutter: int = 6,
) -> tuple[np.ndarray, np.ndarray, list[str], np.ndarray]:
    """One clean scene: (gray image, corners (Q, 4, 2), kinds, shortest sides).

    Quads are placed one after another where their bounding boxes (with an 8 px margin) do
    not overlap the earlier ones; clutter lines (thin bars) avoid them too.
    """
    background = float(rng.integers(110, 200))
    polys: list[tuple[np.ndarray, float]] = []
    boxes: list[np.ndarray] = []
    corners, kinds, sides = [], [], []
    margin = 8.0
    for _ in range(count * 20):
        if len(corners) == count:
            break
        side = float(np.exp(rng.uniform(np.log(min_side), np.log(max_side))))
        kind = "marker" if rng.random() < 0.6 else "rectangle"
        aspect = 1.0 if kind == "marker" else rng.uniform(0.6, 1.0)
        centre = rng.uniform([side * 0.8, side * 0.8], [width - side * 0.8, height - side * 0.8])
        if np.any(centre < 0) or centre[0] > width or centre[1] > height:
            continue
        quad = _random_quad(rng, centre, side, aspect, 0.12)
        lo, hi = quad.min(axis=0) - margin, quad.max(axis=0) + margin
        if lo.min() < 2 or hi[0] > width - 3 or hi[1] > height - 3:
            continue
        if any(np.all(lo < b[1]) and np.all(b[0] < hi) for b in boxes):
            continue
        boxes.append(np.array([lo, hi]))
        edges = np.roll(quad, -1, axis=0) - quad
        short = float(np.hypot(edges[:, 0], edges[:, 1]).min())
        if kind == "marker":
            polys.extend(marker_polygons(quad, rng))
        else:
            gray = background + rng.choice([-1, 1]) * rng.uniform(50, 100)
            polys.append((quad, float(np.clip(gray, 0, 255))))
        corners.append(quad)
        kinds.append(kind)
        sides.append(short)
    for _ in range(clutter):  # thin bars that stay clear of every quad
        for _try in range(20):
            p = rng.uniform([0, 0], [width, height])
            a = rng.uniform(0, np.pi)
            length = rng.uniform(40, 200)
            d = np.array([np.cos(a), np.sin(a)])
            n = np.array([-d[1], d[0]]) * rng.uniform(1.5, 3.0)
            bar = np.array([p, p + d * length, p + d * length + n, p + n])
            lo, hi = bar.min(axis=0) - margin, bar.max(axis=0) + margin
            if lo.min() < 0 or hi[0] > width or hi[1] > height:
                continue
            if any(np.all(lo < b[1]) and np.all(b[0] < hi) for b in boxes):
                continue
            gray = float(np.clip(background + rng.choice([-1, 1]) * 70, 0, 255))
            polys.append((bar, gray))
            break
    image = render_polygons(width, height, background, polys)
    return image, np.array(corners).reshape(-1, 4, 2), kinds, np.array(sides)


def quad_set(
    level: str = "low", count: int = 20, width: int = 640, height: int = 480, seed: int = 0
) -> list[QuadScene]:
    """``count`` scenes degraded at ``level`` (a key of ``synthetic.DEGRADATIONS``); scene i
    comes from its own generator, so a set of 5 is a prefix of a set of 20."""
    if level not in DEGRADATIONS:
        raise ValueError(f"unknown level {level!r}; choose from {sorted(DEGRADATIONS)}")
    out = []
    for i in range(count):
        image, corners, kinds, sides = quad_scene(
            np.random.default_rng([seed, i, 77]), width, height
        )
        image = degrade(image, level, np.random.default_rng([seed, i, 78]))
        out.append(QuadScene(f"quads-s{seed}-{i:03d}-{level}", image, corners, kinds, sides))
    return out
