"""Drawing segments over an image (the CLI's ``--overlay``)."""

from __future__ import annotations

import colorsys
from typing import Any

import numpy as np
from PIL import Image, ImageDraw


def angle_colour(x1: float, y1: float, x2: float, y2: float) -> tuple[int, int, int]:
    """A hue per direction over 360°, so the two polarities of an edge differ in colour."""
    angle = (np.degrees(np.arctan2(y2 - y1, x2 - x1)) + 360.0) % 360.0
    r, g, b = colorsys.hsv_to_rgb(angle / 360.0, 0.9, 1.0)
    return int(r * 255), int(g * 255), int(b * 255)


def draw_overlay(
    rgba: np.ndarray,
    lines: np.ndarray,
    width: int = 2,
    *,
    quads: Any = None,
    parallel: Any = None,
    segments: np.ndarray | None = None,
    markers: Any = None,
) -> Image.Image:
    """The image (dimmed to gray) with each segment drawn in its direction's colour.

    ``lines`` is (N, 4) x1, y1, x2, y2 with pixel centres at integers; PIL's pixel centres are at
    +0.5, hence the shift. ``quads`` (``primitives.Quads``) are drawn in green with a dot on
    corner 0; ``parallel`` (``primitives.Parallels``) pairs in yellow over their two segments
    (rows of ``segments``, default ``lines``) with a thin line between their midpoints;
    ``markers`` (``markers_decode.Markers``) in pink, their top side thicker, with their ids.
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
    if parallel is not None:
        rows = np.asarray(lines if segments is None else segments, dtype=float)[:, :4]
        for i, j in np.asarray(parallel.segments).reshape(-1, 2):
            a, b = rows[i] + 0.5, rows[j] + 0.5
            for s in (a, b):
                draw.line([(s[0], s[1]), (s[2], s[3])], fill=(255, 220, 0), width=width + 1)
            ma, mb = (a[:2] + a[2:]) / 2, (b[:2] + b[2:]) / 2
            draw.line([tuple(ma), tuple(mb)], fill=(255, 220, 0), width=1)
    if quads is not None:
        for corners in np.asarray(quads.corners, dtype=float).reshape(-1, 4, 2):
            pts = [(x + 0.5, y + 0.5) for x, y in corners]
            draw.line([*pts, pts[0]], fill=(0, 255, 60), width=width + 1)
            x, y = pts[0]
            draw.ellipse([x - 3, y - 3, x + 3, y + 3], fill=(0, 255, 60))
    if markers is not None:
        for marker_id, corners in zip(markers.ids, markers.corners, strict=True):
            pts = [(float(x) + 0.5, float(y) + 0.5) for x, y in corners]
            draw.line([*pts, pts[0]], fill=(255, 40, 200), width=width + 1)
            draw.line(pts[:2], fill=(255, 40, 200), width=2 * width + 2)  # the marker's top
            cx, cy = np.mean(pts, axis=0)
            draw.text((cx, cy), str(int(marker_id)), fill=(255, 255, 255), anchor="mm")
    return image
