"""Renders the demo page's default clip, web/assets/clip.webm and .mp4 (ours, MIT, like the code).

A square marker (black border, a 4×4 inner pattern) on a card with stripes, tilting under
perspective, and bars and rectangles sliding over a softly shaded background: straight edges
at every angle, anti-aliased by 4× supersampling, with a little noise. The motion is periodic,
so the clip loops without a jump. Needs numpy, Pillow and ffmpeg (libvpx-vp9, libx264)::

    .venv/bin/python scripts/make-clip.py        # web/assets/clip.webm (VP9) and clip.mp4 (H.264)
    .venv/bin/python scripts/make-clip.py --frames 30 out.webm
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parent.parent
WIDTH, HEIGHT, FPS, SECONDS = 640, 360, 30, 6
SUPER = 4  # supersampling factor: the polygons are anti-aliased by a box filter

# The marker's inner 4×4 pattern (1 = black), like an ArUco code without the meaning.
PATTERN = np.array([[1, 0, 1, 1], [0, 0, 1, 0], [1, 1, 0, 0], [0, 1, 0, 1]])


def homography(t: float) -> np.ndarray:
    """Card plane (units: card is [-1, 1]²) → image pixels at phase t ∈ [0, 1)."""
    a = 2 * math.pi * t
    yaw = 0.55 * math.sin(a)
    pitch = 0.35 * math.sin(2 * a + 0.7)
    roll = 0.25 * math.sin(a + 1.3)
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    r = (
        np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
        @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        @ np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    )
    centre = np.array([0.35 * math.sin(a + 0.4), 0.12 * math.cos(2 * a), 4.2])
    focal = 420.0
    k = np.array([[focal, 0, WIDTH * 0.47], [0, focal, HEIGHT * 0.5], [0, 0, 1]])
    # Points (u, v, 1) of the plane z = 0 map through K [r1 r2 c].
    return k @ np.column_stack([r[:, 0], r[:, 1], centre])


def project(h: np.ndarray, points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    p = np.column_stack([np.asarray(points, float), np.ones(len(points))]) @ h.T
    return [(x * SUPER, y * SUPER) for x, y in p[:, :2] / p[:, 2:3]]


def quad(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def rotated_rect(cx: float, cy: float, w: float, h: float, angle: float) -> list:
    c, s = math.cos(angle), math.sin(angle)
    corners = [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]
    return [((cx + c * x - s * y) * SUPER, (cy + s * x + c * y) * SUPER) for x, y in corners]


def background() -> np.ndarray:
    y, x = np.mgrid[0:HEIGHT, 0:WIDTH].astype(np.float32)
    return 150 + 40 * (x / WIDTH) - 25 * (y / HEIGHT)


def render(t: float, rng: np.random.Generator, base: np.ndarray) -> np.ndarray:
    canvas = Image.new("L", (WIDTH * SUPER, HEIGHT * SUPER), 0)
    draw = ImageDraw.Draw(canvas)
    a = 2 * math.pi * t
    # Bars sliding across the background (2D), at several angles.
    for i, (angle, speed, shade) in enumerate([(0.3, 1, 40), (1.2, -1, 235), (-0.6, 2, 70)]):
        offset = (t * speed + i / 3) % 1.0
        cx = -80 + offset * (WIDTH + 160)
        cy = HEIGHT * (0.2 + 0.3 * i) + 20 * math.sin(a + i)
        draw.polygon(rotated_rect(cx, cy, 18 + 6 * i, 260, angle + 0.2 * math.sin(a)), fill=shade)
    # A rectangle that turns slowly in the lower right.
    draw.polygon(rotated_rect(520, 270, 120, 60, a), fill=25)
    # The card in perspective: white card, black-bordered marker, stripes beside it.
    h = homography(t)
    draw.polygon(project(h, quad(-1.0, -0.7, 1.0, 0.7)), fill=245)
    draw.polygon(project(h, quad(-0.9, -0.6, 0.3, 0.6)), fill=10)
    cell = 1.2 / 6
    for row in range(4):
        for col in range(4):
            x0 = -0.9 + cell * (col + 1)
            y0 = -0.6 + cell * (row + 1)
            fill = 10 if PATTERN[row, col] else 245
            draw.polygon(project(h, quad(x0, y0, x0 + cell, y0 + cell)), fill=fill)
    for k in range(4):
        x0 = 0.42 + k * 0.13
        draw.polygon(project(h, quad(x0, -0.6, x0 + 0.07, 0.6)), fill=30)
    # Box filter over SUPER×SUPER blocks: the coverage of each pixel, i.e. anti-aliasing.
    big = np.asarray(canvas, np.float32)
    mask = np.asarray(canvas, np.uint8) > 0
    cover = mask.reshape(HEIGHT, SUPER, WIDTH, SUPER).mean(axis=(1, 3))
    shade = big.reshape(HEIGHT, SUPER, WIDTH, SUPER).sum(axis=(1, 3))
    shade = shade / np.maximum(mask.reshape(HEIGHT, SUPER, WIDTH, SUPER).sum(axis=(1, 3)), 1)
    gray = base * (1 - cover) + shade * cover + rng.normal(0, 2.0, base.shape)
    gray = np.clip(np.round(gray), 0, 255).astype(np.uint8)
    # A slight tint, so the clip is not plainly gray (luma is what the detector sees).
    return np.dstack([gray, gray, np.clip(gray.astype(np.int16) + 6, 0, 255).astype(np.uint8)])


def encoder_command(ffmpeg: str, output: Path, crf: int) -> list[str]:
    """ffmpeg reading raw RGB frames on stdin; VP9 for .webm, H.264 for .mp4 (older Safari)."""
    source = ["-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{WIDTH}x{HEIGHT}", "-r", str(FPS)]
    if output.suffix == ".mp4":
        codec = ["-c:v", "libx264", "-preset", "slow", "-crf", str(crf - 12), "-profile:v",
                 "main", "-movflags", "+faststart"]  # fmt: skip
    else:
        codec = ["-c:v", "libvpx-vp9", "-b:v", "0", "-crf", str(crf), "-row-mt", "1",
                 "-deadline", "good", "-cpu-used", "2"]  # fmt: skip
    return [
        ffmpeg, "-y", "-loglevel", "error", *source, "-i", "-", *codec, "-g", str(FPS * 2),
        "-pix_fmt", "yuv420p", "-an", "-metadata", "title=Line Segment Maps demo clip (MIT)",
        str(output),
    ]  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    assets = ROOT / "web" / "assets"
    parser.add_argument(
        "outputs", nargs="*", type=Path, default=[assets / "clip.webm", assets / "clip.mp4"]
    )
    parser.add_argument("--frames", type=int, default=FPS * SECONDS)
    parser.add_argument("--crf", type=int, default=36, help="VP9 quality (H.264 uses crf - 12)")
    args = parser.parse_args(argv)
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        print("ffmpeg not found: apt-get install ffmpeg", file=sys.stderr)
        return 2
    rng = np.random.default_rng(4)
    base = background()
    encoders = [
        subprocess.Popen(encoder_command(ffmpeg, out, args.crf), stdin=subprocess.PIPE)
        for out in args.outputs
    ]
    for i in range(args.frames):
        frame = render(i / args.frames, rng, base).tobytes()
        for encoder in encoders:
            assert encoder.stdin is not None
            encoder.stdin.write(frame)
    code = 0
    for encoder, out in zip(encoders, args.outputs, strict=True):
        assert encoder.stdin is not None
        encoder.stdin.close()
        code = code or encoder.wait()
        if code == 0:
            print(f"wrote {out}: {args.frames} frames, {out.stat().st_size / 1e6:.2f} MB")
    return code


if __name__ == "__main__":
    raise SystemExit(main())
