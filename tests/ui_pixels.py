"""Pixel checks of the app's screens shared by the headless and the real-window tests."""

from __future__ import annotations

import numpy as np


def panel_fraction(rgb: np.ndarray) -> float:
    """Share of the centre third's pixels that are the menu's dark panel or its orange items."""
    h, w, _ = rgb.shape
    c = rgb[h // 3: 2 * h // 3, w // 3: 2 * w // 3].astype(int)
    dark = c.max(-1) < 60
    orange = (c[..., 0] > 200) & (c[..., 1] > 130) & (c[..., 1] < 180) & (c[..., 2] < 90)
    return float(np.mean(dark | orange))


def white_near_centre(rgb: np.ndarray, radius: int = 14) -> int:
    """Number of near-white pixels around the centre (the reticle)."""
    h, w, _ = rgb.shape
    c = rgb[h // 2 - radius: h // 2 + radius, w // 2 - radius: w // 2 + radius].astype(int)
    return int(np.sum(c.min(-1) > 225))


def mean_abs_diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a.astype(int) - b.astype(int)).mean())
