"""Camera matrices (column-vector convention, as in anima_app.mathx) and projection helpers.

``look_at`` gives a right-handed view matrix (the camera looks down its -Z); ``perspective``
an OpenGL clip matrix (NDC depth -1..1). :class:`CameraView` is the camera of one frame;
``project`` maps world points to pixel coordinates of an image whose top row is row 0
(as ``RenderTarget.read_rgb`` returns it), which is what pixel tests need.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import AnimaError
from ..mathx import transform as _transform

WORLD_UP = np.array([0.0, 1.0, 0.0])


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def look_at(eye, target, up=WORLD_UP) -> np.ndarray:
    """View matrix of a camera at ``eye`` looking at ``target`` (4x4 float64).

    ``up`` is a hint; when the view direction is (nearly) parallel to it, +Z or +X is used
    instead, so looking straight down still gives a valid matrix. (Written on Python floats:
    once a frame, and numpy's cross and norm cost ~100 us of 3-vectors here.)
    """
    ex, ey, ez = (float(v) for v in np.asarray(eye, dtype=np.float64).reshape(3))
    tx, ty, tz = (float(v) for v in np.asarray(target, dtype=np.float64).reshape(3))
    fx, fy, fz = tx - ex, ty - ey, tz - ez
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    if not math.isfinite(n) or n < 1e-9:
        raise AnimaError(f"camera eye {[ex, ey, ez]} and look-at point {[tx, ty, tz]} must differ")
    fx, fy, fz = fx / n, fy / n, fz / n
    ux, uy, uz = (float(v) for v in np.asarray(up, dtype=np.float64).reshape(3))
    for hx, hy, hz in ((ux, uy, uz), (0.0, 0.0, -1.0), (1.0, 0.0, 0.0)):
        sx, sy, sz = fy * hz - fz * hy, fz * hx - fx * hz, fx * hy - fy * hx   # f x hint
        sn = math.sqrt(sx * sx + sy * sy + sz * sz)
        if sn > 1e-6:
            break
    sx, sy, sz = sx / sn, sy / sn, sz / sn
    vx, vy, vz = sy * fz - sz * fy, sz * fx - sx * fz, sx * fy - sy * fx       # s x f
    return np.array([[sx, sy, sz, -(sx * ex + sy * ey + sz * ez)],
                     [vx, vy, vz, -(vx * ex + vy * ey + vz * ez)],
                     [-fx, -fy, -fz, fx * ex + fy * ey + fz * ez],
                     [0.0, 0.0, 0.0, 1.0]])


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective projection (vertical field of view in degrees)."""
    return _transform.perspective(math.radians(fov_y_deg), aspect, near, far)


# OpenGL orthographic projection of the box [l,r]x[b,t] and view depth [near, far]
orthographic = _transform.orthographic


@dataclass(frozen=True, eq=False)
class CameraView:
    """The camera of one frame: matrices plus what the passes need (eye, fov, near/far)."""

    view: np.ndarray         # (4, 4) world -> view
    proj: np.ndarray         # (4, 4) view -> clip
    eye: np.ndarray          # (3,) world position
    fov_y_deg: float
    aspect: float
    near: float
    far: float

    @classmethod
    def look(cls, eye, target, *, fov_y_deg: float = 60.0, aspect: float = 16 / 9,
             near: float = 0.05, far: float = 500.0) -> CameraView:
        eye = np.asarray(eye, dtype=np.float64)
        return cls(look_at(eye, target), perspective(fov_y_deg, aspect, near, far), eye,
                   float(fov_y_deg), float(aspect), float(near), float(far))

    @property
    def view_proj(self) -> np.ndarray:
        return self.proj @ self.view

    @property
    def forward(self) -> np.ndarray:
        """Unit view direction in world space."""
        return -self.view[2, :3]

    def project(self, points_ws, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (x right, y down from the top row) and view depth of world points.

        Returns ``(xy (N, 2) float, depth (N,))``; depth <= 0 means behind the camera.
        """
        p = np.asarray(points_ws, dtype=np.float64).reshape(-1, 3)
        h = np.concatenate((p, np.ones((p.shape[0], 1))), axis=1) @ self.view_proj.T
        w = h[:, 3:4]
        ndc = h[:, :2] / np.where(np.abs(w) < 1e-12, 1e-12, w)
        W, H = size
        xy = np.stack(((ndc[:, 0] * 0.5 + 0.5) * W, (0.5 - ndc[:, 1] * 0.5) * H), axis=1)
        return xy, w[:, 0]

    def frustum_corners(self, near: float, far: float) -> np.ndarray:
        """(8, 3) world corners of the frustum slice between view distances near and far."""
        ty = math.tan(math.radians(self.fov_y_deg) / 2.0)
        tx = ty * self.aspect
        inv = np.linalg.inv(self.view)
        out = []
        for d in (near, far):
            for sx in (-1, 1):
                for sy in (-1, 1):
                    out.append(inv @ np.array([sx * tx * d, sy * ty * d, -d, 1.0]))
        return np.array(out)[:, :3]


def frustum_planes(view_proj: np.ndarray) -> np.ndarray:
    """(6, 4) unit planes (n, d) of a clip matrix's frustum; inside: n . p + d >= 0."""
    m = np.asarray(view_proj, dtype=np.float64)
    planes = np.array([m[3] + m[0], m[3] - m[0], m[3] + m[1], m[3] - m[1], m[3] + m[2], m[3] - m[2]])
    return planes / np.linalg.norm(planes[:, :3], axis=1, keepdims=True)


def spheres_in_frustum(centres: np.ndarray, radii: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """(N,) bool: the sphere is not entirely outside any frustum plane (conservative)."""
    dist = centres @ planes[:, :3].T + planes[:, 3]
    return np.all(dist >= -radii[:, None], axis=1)


def swept_spheres_in_frustum(centres: np.ndarray, radii: np.ndarray, direction, lengths: np.ndarray,
                             planes: np.ndarray) -> np.ndarray:
    """(N,) bool: the sphere swept ``lengths`` (N,) along the unit ``direction`` (a capsule)
    is not entirely outside any frustum plane (conservative: as ``spheres_in_frustum`` for
    the capsule's two end spheres against each plane)."""
    d0 = centres @ planes[:, :3].T + planes[:, 3]                     # (N, 6) at the start
    d1 = d0 + lengths[:, None] * (planes[:, :3] @ np.asarray(direction, np.float64))[None, :]
    return np.all(np.maximum(d0, d1) >= -radii[:, None], axis=1)


def boxes_in_frustum(lo: np.ndarray, hi: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """(N,) bool: the axis-aligned box (lo (N, 3), hi (N, 3)) is not wholly outside any
    frustum plane (conservative): each plane's farthest corner along its normal is not behind it."""
    n = planes[:, :3]
    corner = np.where(n[None, :, :] >= 0.0, hi[:, None, :], lo[:, None, :])
    return ((corner * n[None]).sum(axis=2) + planes[None, :, 3] >= 0.0).all(axis=1)


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) of each run of consecutive True in a bool (N,) mask, end exclusive (the
    instances or parts one draw call covers)."""
    m = np.concatenate(([False], np.asarray(mask, bool), [False]))
    edges = np.flatnonzero(m[1:] != m[:-1])
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))
