"""sRGB <-> linear conversions (the exact piecewise curves), batched over (..., 3|4) arrays.

Scene files and ``MeshData`` hold sRGB colours (what an artist picks); lighting runs in
linear RGB. The renderer converts once, on upload; alpha is left as it is.
"""

from __future__ import annotations

import numpy as np

from .shaders import GLSL_CONSTANTS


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


TONEMAP_KNEE = float(GLSL_CONSTANTS["TONEMAP_KNEE"])   # color.glsl's highlight shoulder starts here


def output_encoding(c) -> np.ndarray:
    """``encode_output`` of ``shaders/color.glsl`` in numpy (float32, (..., 3)): the
    hue-preserving highlight shoulder, then the shader's three-square-root fit of the sRGB
    curve (within 0.25/255 of ``linear_to_srgb``), so a colour encoded here for a table
    equals the one the shader would output."""
    f = np.float32
    c = np.asarray(c, dtype=f)[..., :3]
    m = c.max(axis=-1, keepdims=True)
    w = f(1.0 - TONEMAP_KNEE)
    mapped = f(TONEMAP_KNEE) + w * (f(1.0) - np.exp(-(m - f(TONEMAP_KNEE)) / w))
    c = np.where(m <= f(TONEMAP_KNEE), c, c * (mapped / np.where(m > 0, m, f(1.0))))
    c = np.clip(c, 0.0, 1.0).astype(f)
    s1 = np.sqrt(c)
    s2 = np.sqrt(s1)
    s3 = np.sqrt(s2)
    hi = f(0.662002687) * s1 + f(0.684122060) * s2 - f(0.323583601) * s3 - f(0.0225411470) * c
    return np.where(c <= f(0.0031308), c * f(12.92), hi).astype(f)
