"""Reading images for the harness: paths, folders and globs in; RGBA arrays or a clear error out."""

from __future__ import annotations

import glob
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from .reference.luminance import luminance as luminance  # stage 1 of the twin, re-exported

IMAGE_SUFFIXES = frozenset(
    {".png", ".jpg", ".jpeg", ".bmp", ".gif", ".tif", ".tiff", ".webp", ".ppm", ".pgm", ".pnm"}
)


class ImageError(ValueError):
    """One input could not be read as an image; the message names the file."""


def expand_inputs(items: Iterable[str]) -> list[str]:
    """Paths as given, folders expanded to their images (sorted), globs expanded (sorted).

    Anything that matches nothing is kept as given, so it fails later with its own name.
    """
    out: list[str] = []
    for item in items:
        path = Path(item)
        if path.is_dir():
            out.extend(
                str(p)
                for p in sorted(path.iterdir())
                if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES
            )
        elif any(ch in item for ch in "*?[") and not path.exists():
            matches = sorted(glob.glob(item, recursive=True))  # noqa: PTH207 (absolute globs)
            if matches:
                out.extend(m for m in matches if Path(m).is_file())
            else:
                out.append(item)
        else:
            out.append(item)
    return out


def load_image(path: str | Path) -> np.ndarray:
    """An image file as an HxWx4 uint8 RGBA array (EXIF orientation applied)."""
    path = Path(path)
    if not path.exists():
        raise ImageError(f"{path}: no such file")
    if path.is_dir():
        raise ImageError(f"{path}: is a directory")
    try:
        with Image.open(path) as image:
            from PIL import ImageOps

            image = ImageOps.exif_transpose(image)
            image.load()
            rgba = image.convert("RGBA")
    except UnidentifiedImageError:
        raise ImageError(f"{path}: not an image (or a format Pillow cannot read)") from None
    except PermissionError:
        raise ImageError(f"{path}: permission denied") from None
    except (OSError, SyntaxError, ValueError) as error:
        raise ImageError(f"{path}: cannot read image: {error}") from None
    return np.asarray(rgba, dtype=np.uint8).copy()
