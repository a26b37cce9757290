"""Drawing segments over an image (the CLI's ``--overlay``)."""

from __future__ import annotations

import colorsys

import numpy as np
from PIL import Image, ImageDraw


def angle_colour(x1: float, y1: float, x2: float, y2: float) -> tuple[int, int, int]:
    """A hue per direction over 360°, so the two polarities of an edge differ in colour."""
    angle = (np.degrees(np.arctan2(y2 - y1, x2 - x1)) + 360.0) % 360.0
    r, g, b = colorsys.hsv_to_rgb(angle / 360.0, 0.9, 1.0)
    return int(r * 255), int(g * 255), int(b * 255)


def draw_overlay(rgba: np.ndarray, lines: np.ndarray, width: int = 2) -> Image.Image:
    """The image (dimmed to gray) with each segment drawn in its direction's colour.

    ``lines`` is (N, 4) x1, y1, x2, y2 with pixel centres at integers; PIL's pixel centres are at
    +0.5, hence the shift.
    """
    gray = np.asarray(rgba)[..., :3].mean(axis=2) if np.ndim(rgba) == 3 else np.asarray(rgba)
    base = (gray * 0.6).astype(np.uint8)
    image = Image.fromarray(np.stack([base] * 3, axis=2), "RGB")
    draw = ImageDraw.Draw(image)
    for x1, y1, x2, y2 in np.asarray(lines, dtype=float).reshape(-1, 4):
        draw.line(
            [(x1 + 0.5, y1 + 0.5), (x2 + 0.5, y2 + 0.5)],
            fill=angle_colour(x1, y1, x2, y2),
            width=width,
        )
    return image
