"""Reading images for the harness: paths, folders and globs in; RGBA arrays or a clear error out."""

from __future__ import annotations

import glob
import stat
import warnings
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from PIL import Image, ImageOps, UnidentifiedImageError

from .reference.luminance import luminance as luminance  # stage 1 of the twin, re-exported

IMAGE_SUFFIXES = frozenset(
    {".png", ".jpg", ".jpeg", ".bmp", ".gif", ".tif", ".tiff", ".webp", ".ppm", ".pgm", ".pnm"}
)


class ImageError(ValueError):
    """One input could not be read as an image; the message names the file."""


def expand_inputs(items: Iterable[str]) -> list[str]:
    """Paths as given, folders expanded to their images (sorted), globs expanded (sorted).

    Anything that matches nothing (a glob, a folder without images) is kept as given, so it
    fails later with its own name.
    """
    out: list[str] = []
    for item in items:
        path = Path(item)
        if path.is_dir():
            found = [
                str(p)
                for p in sorted(path.iterdir())
                if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES
            ]
            # A folder without images is kept, so that it gets its own record ("is a folder").
            out.extend(found or [item])
        elif any(ch in item for ch in "*?[") and not path.exists():
            matches = sorted(glob.glob(item, recursive=True))  # noqa: PTH207 (absolute globs)
            if matches:
                out.extend(m for m in matches if Path(m).is_file())
            else:
                out.append(item)
        else:
            out.append(item)
    return out


#: The most pixels the detector takes (web/lib/linemaps.js refuses more than 2^24: its node
#: codes hold a pixel index in 24 bits). Checked against the size a file *declares*, before
#: anything is decoded, so a 370-byte PNG that declares 30000×30000 costs nothing.
MAX_PIXELS = 1 << 24


def load_image(
    path: str | Path, *, max_side: int | None = None, max_pixels: int = MAX_PIXELS
) -> np.ndarray:
    """An image file as an HxWx4 uint8 RGBA array (EXIF orientation applied), shown as an image
    viewer shows it (16-bit and float samples scaled to 8 bits, not clipped).

    The declared size is read from the header first and refused, with the limit named, when a
    side exceeds ``max_side`` (the renderer's ``MAX_TEXTURE_SIZE``; the CLI passes it) or the
    area exceeds ``max_pixels``. Anything but a regular file (a FIFO, a device) is refused
    without opening it, so it can never block.
    """
    path = Path(path)
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise ImageError(f"{path}: no such file") from None
    except PermissionError:
        raise ImageError(f"{path}: permission denied") from None
    except OSError as error:
        raise ImageError(f"{path}: cannot read: {error.strerror or error}") from None
    if stat.S_ISDIR(mode):
        raise ImageError(f"{path}: is a folder with no images in it")
    if not stat.S_ISREG(mode):
        kind = "a FIFO" if stat.S_ISFIFO(mode) else "a device or socket"
        raise ImageError(f"{path}: not a regular file ({kind}); save the image to a file first")
    try:
        with warnings.catch_warnings():
            # Pillow warns above 89 M pixels and refuses above 179 M; our own limit is lower.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            image_file = Image.open(path)
        with image_file as image:
            _check_size(path, image.size, max_side, max_pixels)
            image = ImageOps.exif_transpose(image)
            image.load()
            rgba = _viewer_rgba(image)
    except ImageError:
        raise
    except Image.DecompressionBombError:
        raise ImageError(
            f"{path}: declares more than {2 * Image.MAX_IMAGE_PIXELS} pixels (a decompression "
            f"bomb?); the limit is {max_pixels} pixels"
        ) from None
    except UnidentifiedImageError:
        raise ImageError(f"{path}: not an image (or a format Pillow cannot read)") from None
    except PermissionError:
        raise ImageError(f"{path}: permission denied") from None
    except (OSError, SyntaxError, ValueError) as error:
        raise ImageError(f"{path}: cannot read image: {error}") from None
    return rgba


def _check_size(path: Path, size: tuple[int, int], max_side: int | None, max_pixels: int) -> None:
    width, height = size
    if max_side is not None and max(width, height) > max_side:
        raise ImageError(
            f"{path}: declares {width}×{height} pixels, more than the renderer's "
            f"MAX_TEXTURE_SIZE ({max_side}) on a side; downscale it first"
        )
    if width * height > max_pixels:
        raise ImageError(
            f"{path}: declares {width}×{height} pixels, more than the detector's limit of "
            f"{max_pixels} (2^{max_pixels.bit_length() - 1}) pixels; downscale it first"
        )


def _viewer_rgba(image: Image.Image) -> np.ndarray:
    """RGBA bytes as a browser draws the image.

    Pillow's ``convert`` clips 16-bit and 32-bit samples to 255 (a 16-bit grey PNG becomes all
    white); a viewer keeps the top 8 bits instead (Chromium's PNG decoder drops the low byte), and
    shows float samples as 0…1. Every other mode (palette, grey + alpha, CMYK, …) converts as is.
    """
    if image.mode.startswith("I;16") or image.mode == "I":
        wide = np.asarray(image).astype(np.int64)
        gray = (np.clip(wide, 0, 65535) >> 8).astype(np.uint8)
    elif image.mode == "F":
        floats = np.nan_to_num(np.asarray(image, dtype=np.float64), nan=0.0)
        gray = np.round(np.clip(floats, 0.0, 1.0) * 255.0).astype(np.uint8)
    else:
        return np.asarray(image.convert("RGBA"), dtype=np.uint8).copy()
    alpha = np.full(gray.shape, 255, np.uint8)
    return np.ascontiguousarray(np.stack([gray, gray, gray, alpha], axis=2))
