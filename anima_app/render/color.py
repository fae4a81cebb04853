"""sRGB <-> linear conversions (the exact piecewise curves), batched over (..., 3|4) arrays.

Scene files and ``MeshData`` hold sRGB colours (what an artist picks); lighting runs in
linear RGB. The renderer converts once, on upload; alpha is left as it is.
"""

from __future__ import annotations

import numpy as np


def srgb_to_linear(c) -> np.ndarray:
    c = np.asarray(c, dtype=np.float32)
    rgb = np.clip(c[..., :3], 0.0, 1.0)
    lin = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4).astype(np.float32)
    if c.shape[-1] == 4:
        return np.concatenate((lin, c[..., 3:4]), axis=-1)
    return lin


def linear_to_srgb(c) -> np.ndarray:
    c = np.asarray(c, dtype=np.float32)
    rgb = np.clip(c[..., :3], 0.0, 1.0)
    enc = np.where(rgb <= 0.0031308, rgb * 12.92, 1.055 * rgb ** (1 / 2.4) - 0.055).astype(np.float32)
    if c.shape[-1] == 4:
        return np.concatenate((enc, c[..., 3:4]), axis=-1)
    return enc
