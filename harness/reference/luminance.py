"""Stage 1, luminance: the frame's luma (GPU pass ``luminance``, luma.glsl).

Integer BT.601 weights summing to 256, so the GPU's integer arithmetic and this one agree on
every pixel and every later integer decision starts from the same bytes.
"""

from __future__ import annotations

import numpy as np


def luminance(rgba: np.ndarray) -> np.ndarray:
    """Integer BT.601 luma, bit-exact with the GPU pass ``luminance.frag``.

    Y = (77 R + 150 G + 29 B + 128) >> 8; a gray image is returned unchanged.
    """
    rgba = np.asarray(rgba)
    if rgba.ndim == 2:
        return rgba.astype(np.uint8, copy=True)
    c = rgba[..., :3].astype(np.uint32)
    return ((77 * c[..., 0] + 150 * c[..., 1] + 29 * c[..., 2] + 128) >> 8).astype(np.uint8)
