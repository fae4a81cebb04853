"""Placing rings along a chain of joints: arc-length stations with per-station sizes.

A limb is a polyline of joint positions (hip, knee, ankle). A station ``s`` is an arc
length along it (negative before the first point, beyond the end past the last one, both
extrapolated straight). A ring at a joint lies in the plane that halves the bend there,
so the joint loop of a bent rest limb is not skewed.
"""

from __future__ import annotations

import numpy as np


def chain_lengths(points: np.ndarray) -> np.ndarray:
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return np.concatenate(([0.0], np.cumsum(seg)))


def chain_at(points: np.ndarray, s) -> tuple[np.ndarray, np.ndarray]:
    """Positions (S, 3) and unit directions (S, 3) at arc lengths ``s`` (S,)."""
    P = np.asarray(points, dtype=np.float64)
    s = np.atleast_1d(np.asarray(s, dtype=np.float64))
    L = chain_lengths(P)
    dirs = np.diff(P, axis=0)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    k = np.clip(np.searchsorted(L, s, side="right") - 1, 0, len(dirs) - 1)
    pos = P[k] + dirs[k] * (s - L[k])[:, None]
    d = dirs[k].copy()
    # at (or very near) an interior joint, the bisecting direction
    for j in range(1, len(P) - 1):
        near = np.abs(s - L[j]) < 1e-9
        if np.any(near):
            b = dirs[j - 1] + dirs[j]
            d[near] = b / np.linalg.norm(b)
    return pos, d


def ring_frames(dirs: np.ndarray, hint) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) per ring with ``u`` = hint made perpendicular to the direction, v = d x u."""
    d = np.asarray(dirs, dtype=np.float64)
    h = np.broadcast_to(np.asarray(hint, dtype=np.float64), d.shape)
    u = h - np.sum(h * d, axis=1, keepdims=True) * d
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(d, u)
    return u, v


def blob(n: int, xp, xn, yp, yn, exponent: float = 2.0, phase: float = 0.0) -> np.ndarray:
    """(R, n, 2) rings with different extents on each side: +x, -x, +y, -y half sizes.

    Point 0 lies on +x and the points run counter-clockwise toward +y.
    """
    arrs = [np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (xp, xn, yp, yn)]
    R = max(a.size for a in arrs)
    xp, xn, yp, yn = (np.broadcast_to(a, (R,)) for a in arrs)
    th = phase + 2.0 * np.pi * np.arange(n) / n
    c, s = np.cos(th), np.sin(th)
    e = 2.0 / exponent
    cx = np.sign(c) * np.abs(c) ** e
    sy = np.sign(s) * np.abs(s) ** e
    x = np.where(c[None, :] >= 0, xp[:, None], xn[:, None]) * cx[None, :]
    y = np.where(s[None, :] >= 0, yp[:, None], yn[:, None]) * sy[None, :]
    return np.stack((x, y), axis=-1)


def blob_point(theta: float, xp, xn, yp, yn, exponent: float = 2.0) -> tuple[float, float]:
    c, s = np.cos(theta), np.sin(theta)
    e = 2.0 / exponent
    x = (xp if c >= 0 else xn) * np.sign(c) * abs(c) ** e
    y = (yp if s >= 0 else yn) * np.sign(s) * abs(s) ** e
    return float(x), float(y)


def interp_stations(stations: list[tuple], at: np.ndarray) -> np.ndarray:
    """Linear interpolation of station rows (s, a, b, ...) at arc lengths ``at``."""
    S = np.array(stations, dtype=np.float64)
    return np.stack([np.interp(at, S[:, 0], S[:, k]) for k in range(1, S.shape[1])], axis=1)
