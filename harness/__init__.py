"""Line Segment Maps from Python: headless Chromium harness, NumPy reference, CLI, benchmarks."""

from .browser import (
    AsyncHarness,
    BrowserInfo,
    ChromiumNotFoundError,
    Harness,
    HarnessError,
    find_chromium,
)
from .images import ImageError, load_image, luminance
from .result import Detection

__all__ = [
    "AsyncHarness",
    "BrowserInfo",
    "ChromiumNotFoundError",
    "Detection",
    "Harness",
    "HarnessError",
    "ImageError",
    "find_chromium",
    "load_image",
    "luminance",
]
