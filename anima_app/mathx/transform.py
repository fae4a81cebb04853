"""Batched 4x4 affine transforms acting on column vectors (``p' = M @ p``).

TRS composition follows glTF: ``M = T @ R @ S``. Matrices are (..., 4, 4) float arrays,
row-major in numpy and transposed only at upload to OpenGL.
"""

from __future__ import annotations

import numpy as np

from . import quat


def compose_trs(t: np.ndarray, r: np.ndarray, s: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """(..., 4, 4) matrices from translations (..., 3), unit quaternions (..., 4), scales (..., 3)."""
    t = np.asarray(t)
    r = np.asarray(r)
    s = np.asarray(s)
    shape = np.broadcast_shapes(t.shape[:-1], r.shape[:-1], s.shape[:-1])
    if out is None:
        out = np.zeros(shape + (4, 4), dtype=np.result_type(t, r, s, np.float32))
    else:
        out[..., 3, :3] = 0.0
    out[..., :3, :3] = quat.to_matrix3(r) * s[..., None, :]
    out[..., :3, 3] = t
    out[..., 3, 3] = 1.0
    return out


def decompose_trs(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Translation, rotation, scale of (..., 4, 4) affine matrices without shear.

    A negative determinant is folded into a negative X scale.
    """
    m = np.asarray(m, dtype=np.float64)
    t = m[..., :3, 3].copy()
    basis = m[..., :3, :3]
    s = np.linalg.norm(basis, axis=-2)
    det = np.linalg.det(basis)
    s[..., 0] = np.where(det < 0.0, -s[..., 0], s[..., 0])
    safe = np.where(np.abs(s) < 1e-12, 1.0, s)
    rot = basis / safe[..., None, :]
    r = quat.from_matrix3(rot)
    return t, r, s


def inverse_affine(m: np.ndarray) -> np.ndarray:
    """Inverse of (..., 4, 4) affine matrices (general 3x3 part)."""
    m = np.asarray(m, dtype=np.float64)
    inv = np.zeros_like(m)
    a = np.linalg.inv(m[..., :3, :3])
    inv[..., :3, :3] = a
    inv[..., :3, 3] = -np.einsum("...ij,...j->...i", a, m[..., :3, 3])
    inv[..., 3, 3] = 1.0
    return inv


def transform_points(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Apply (..., 4, 4) to points (..., 3)."""
    m = np.asarray(m)
    return np.einsum("...ij,...j->...i", m[..., :3, :3], p) + m[..., :3, 3]


def transform_vectors(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Apply the linear part of (..., 4, 4) to directions (..., 3)."""
    return np.einsum("...ij,...j->...i", np.asarray(m)[..., :3, :3], v)


def translation(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    m = np.zeros(v.shape[:-1] + (4, 4))
    m[..., 0, 0] = m[..., 1, 1] = m[..., 2, 2] = m[..., 3, 3] = 1.0
    m[..., :3, 3] = v
    return m


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """Right-handed view matrix (camera looks down -Z), like gluLookAt."""
    eye = np.asarray(eye, dtype=np.float64)
    f = np.asarray(target, dtype=np.float64) - eye
    f /= max(np.linalg.norm(f), 1e-12)
    up = np.asarray(up, dtype=np.float64)
    s = np.cross(f, up)
    if np.linalg.norm(s) < 1e-9:  # looking straight up or down
        s = np.cross(f, np.array([0.0, 0.0, 1.0]))
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_rad: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective projection (clip z in -w..w)."""
    f = 1.0 / np.tan(0.5 * fov_y_rad)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def orthographic(left, right, bottom, top, near, far) -> np.ndarray:
    m = np.eye(4)
    m[0, 0] = 2.0 / (right - left)
    m[1, 1] = 2.0 / (top - bottom)
    m[2, 2] = -2.0 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -(far + near) / (far - near)
    return m
