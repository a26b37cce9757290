"""The images of the golden tests: real photos and deterministic synthetic scenes.

Every synthetic image is made with NumPy only (no JPEG, no fonts), from fixed parameters and
fixed seeds, so it is the same bytes on every machine; each golden file records the SHA-256 of
its image, and a changed generator shows up as "input image changed", not as a mystery diff.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from harness import load_image
from harness.synthetic import (
    Degradation,
    apply_homography,
    circle,
    degrade,
    edge_at_angle,
    homography,
    make_scene,
    render_polygons,
)

PHOTOS = Path(__file__).resolve().parent / "data" / "photos"
GOLDEN_DIR = Path(__file__).resolve().parent / "golden"


def _rect(cx: float, cy: float, length: float, width: float, angle_deg: float) -> np.ndarray:
    """The corners of a rectangle centred on (cx, cy), its long side at ``angle_deg``."""
    a = math.radians(angle_deg)
    d = np.array([math.cos(a), math.sin(a)]) * (length / 2)
    n = np.array([-math.sin(a), math.cos(a)]) * (width / 2)
    c = np.array([cx, cy])
    return np.array([c - d - n, c + d - n, c + d + n, c - d + n])


# --------------------------------------------------------------------------- synthetic cases


def rectangle() -> np.ndarray:
    """An axis-aligned bright rectangle with sub-pixel sides on a dark background."""
    poly = np.array([[48.3, 40.6], [201.7, 40.6], [201.7, 150.2], [48.3, 150.2]])
    return render_polygons(256, 192, 60.0, [(poly, 190.0)])


def rotated_square() -> np.ndarray:
    """A dark square turned by 17° on a bright background (the other polarity)."""
    return render_polygons(256, 256, 200.0, [(_rect(127.8, 127.3, 120.0, 120.0, 17.0), 50.0)])


def thin_bars() -> np.ndarray:
    """Six bars 3 to 6 px wide at six angles, one per 128 px cell."""
    widths = (3.0, 4.0, 5.0, 6.0, 3.5, 4.5)
    angles = (0.0, 17.0, 45.0, 72.0, 90.0, 135.0)
    bars = []
    for k, (width, angle) in enumerate(zip(widths, angles, strict=True)):
        cx, cy = 63.5 + 128 * (k % 3), 63.5 + 128 * (k // 3)
        bars.append((_rect(cx + 0.25, cy - 0.3, 96.0, width, angle), 220.0))
    return render_polygons(384, 256, 70.0, bars)


def checkerboard() -> np.ndarray:
    """A 7x5 checkerboard of 28 px squares, turned by 6° about the image centre."""
    size, cols, rows = 28.0, 7, 5
    centre = np.array([159.5, 127.5])
    a = math.radians(6.0)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    squares = []
    for r in range(rows):
        for c in range(cols):
            if (r + c) % 2:
                continue
            x0, y0 = (c - cols / 2) * size, (r - rows / 2) * size
            corners = np.array([[x0, y0], [x0 + size, y0], [x0 + size, y0 + size], [x0, y0 + size]])
            squares.append((corners @ rot.T + centre, 30.0))
    return render_polygons(320, 256, 220.0, squares)


def filled_circle() -> np.ndarray:
    """A filled disc: no straight edges, so only short segments along the curve."""
    return circle(radius=80.0, size=256)


def marker() -> np.ndarray:
    """A black square with a white inner square, seen in perspective (a fiducial marker)."""
    unit = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    outer = np.array([[70.2, 60.4], [255.6, 85.1], [240.3, 262.7], [62.8, 240.2]])
    inner = apply_homography(homography(unit, outer), 0.25 + 0.5 * unit)
    return render_polygons(320, 320, 128.0, [(outer, 15.0), (inner, 240.0)])


def edge_33() -> np.ndarray:
    """One long step edge at 33° through the image centre (``harness.synthetic.edge_at_angle``)."""
    return edge_at_angle(33.0, length=200.0, size=320, width=80.0).image


def scene() -> np.ndarray:
    """A clean 640x480 scene of random shapes (``harness.synthetic.make_scene``, seed 2016)."""
    return make_scene(np.random.default_rng(2016), 640, 480)[0]


def scene_noisy() -> np.ndarray:
    """The same scene blurred (σ 0.8 px) with Gaussian noise (σ 4 gray levels), no JPEG."""
    spec = Degradation(blur_sigma=0.8, noise_sigma=4.0, jpeg_quality=None)
    return degrade(scene(), spec, np.random.default_rng(2017))


def scene_very_noisy() -> np.ndarray:
    """The same scene blurred (σ 0.8 px) with Gaussian noise of σ 10 gray levels: above the
    quiet bound, so that ``blur`` 3 takes the 9x9 kernel."""
    spec = Degradation(blur_sigma=0.8, noise_sigma=10.0, jpeg_quality=None)
    return degrade(scene(), spec, np.random.default_rng(2018))


SYNTHETIC: dict[str, Callable[[], np.ndarray]] = {
    "synth-rectangle": rectangle,
    "synth-rotated-square-17": rotated_square,
    "synth-thin-bars": thin_bars,
    "synth-checkerboard": checkerboard,
    "synth-circle": filled_circle,
    "synth-marker": marker,
    "synth-edge-33": edge_33,
    "synth-scene": scene,
    "synth-scene-noisy": scene_noisy,
    "synth-scene-very-noisy": scene_very_noisy,
}

PHOTO_FILES: dict[str, str] = {
    "photo-building": "building.jpg",
    "photo-sudoku": "sudoku.png",
    "photo-left01": "left01.jpg",
    "photo-box": "box.png",
    "photo-camera": "camera.png",
    "photo-home": "home.jpg",
}

CASES: list[str] = [*PHOTO_FILES, *SYNTHETIC]


def case_image(name: str) -> np.ndarray:
    """The image of one golden case: HxW gray or HxWx4 RGBA uint8."""
    if name in PHOTO_FILES:
        return load_image(PHOTOS / PHOTO_FILES[name])
    return SYNTHETIC[name]()


def golden_path(name: str) -> Path:
    return GOLDEN_DIR / f"{name}.json"
