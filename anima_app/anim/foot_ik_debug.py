"""Debug geometry of the foot IK (thesis fig. 7.5) as plain coloured line segments.

``FootIKDebug`` collects world-space segments while the foot IK runs with debugging on:
the cast paths (yellow; rays orange), the boxes at their hits (green for the ankle and
toes casts, blue for the turned mid-foot box), the ankle targets (red crosses, with the
foot's goal forward and up), the knee hints (magenta, from the knee along the pole) and
the hips offset (cyan, from the animated hips to the solved hips). ``lines`` (M, 2, 3) and
``colors`` (M, 4) are what a renderer's ``FrameView.lines`` / ``line_colors`` take.
"""

from __future__ import annotations

import numpy as np

from ..mathx import quat

YELLOW = (1.0, 0.9, 0.1, 1.0)
ORANGE = (1.0, 0.55, 0.1, 1.0)
PURPLE = (0.7, 0.25, 0.9, 1.0)
GREEN = (0.15, 0.9, 0.25, 1.0)
BLUE = (0.2, 0.45, 1.0, 1.0)
RED = (1.0, 0.15, 0.15, 1.0)
MAGENTA = (1.0, 0.2, 0.85, 1.0)
CYAN = (0.1, 0.9, 0.95, 1.0)
WHITE = (1.0, 1.0, 1.0, 1.0)

_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64)
_EDGES = np.array([(a, b) for a in range(8) for b in range(a + 1, 8)
                   if np.sum(np.abs(_CORNERS[a] - _CORNERS[b])) == 2])  # 12 edges


class FootIKDebug:
    """Segments of one frame; ``clear()`` starts the next."""

    def __init__(self):
        self._segs: list[np.ndarray] = []
        self._cols: list[np.ndarray] = []

    def clear(self) -> None:
        self._segs.clear()
        self._cols.clear()

    def segments(self, a, b, color) -> None:
        """Segments from points a (..., 3) to b (..., 3)."""
        a = np.asarray(a, dtype=np.float64).reshape(-1, 3)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 3)
        if not len(a):
            return
        self._segs.append(np.stack([a, b], axis=1))
        self._cols.append(np.broadcast_to(np.asarray(color, dtype=np.float64), (len(a), 4)))

    def boxes(self, centers, half_extents, rotations, color) -> None:
        """Wire boxes: centres (K, 3), half extents (K, 3), xyzw rotations (K, 4)."""
        c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
        if not len(c):
            return
        h = np.broadcast_to(np.asarray(half_extents, dtype=np.float64), c.shape)
        q = np.broadcast_to(np.asarray(rotations, dtype=np.float64), (len(c), 4))
        corners = c[:, None, :] + quat.rotate(q[:, None, :], _CORNERS[None] * h[:, None, :])  # (K, 8, 3)
        self.segments(corners[:, _EDGES[:, 0]], corners[:, _EDGES[:, 1]], color)

    def crosses(self, points, size, color) -> None:
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        for axis in np.eye(3):
            self.segments(p - axis * size, p + axis * size, color)

    @property
    def lines(self) -> np.ndarray:
        if not self._segs:
            return np.zeros((0, 2, 3), dtype=np.float32)
        return np.concatenate(self._segs).astype(np.float32)

    @property
    def colors(self) -> np.ndarray:
        if not self._cols:
            return np.zeros((0, 4), dtype=np.float32)
        return np.concatenate(self._cols).astype(np.float32)
