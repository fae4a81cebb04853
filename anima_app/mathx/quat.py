"""Batched quaternion maths on (..., 4) arrays, (x, y, z, w) order as in glTF.

All functions broadcast over leading axes and never loop in Python. Rotations act on
column vectors: ``rotate(q, v)`` is ``R(q) @ v``; ``mul(a, b)`` applies ``b`` first.
"""

from __future__ import annotations

import numpy as np

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def identity(shape: tuple[int, ...] = (), dtype=np.float64) -> np.ndarray:
    q = np.zeros(shape + (4,), dtype=dtype)
    q[..., 3] = 1.0
    return q


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b (apply b, then a)."""
    ax, ay, az, aw = np.moveaxis(np.asarray(a), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b), -1, 0)
    return np.stack(
        (
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ),
        axis=-1,
    )


def conjugate(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q)
    return q * np.array([-1.0, -1.0, -1.0, 1.0], dtype=q.dtype if q.dtype.kind == "f" else None)


inverse_unit = conjugate


def normalize(q: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Unit quaternions; a zero quaternion becomes the identity (never NaN)."""
    q = np.asarray(q, dtype=np.float64) if np.asarray(q).dtype.kind != "f" else np.asarray(q)
    n = np.sqrt(np.sum(q * q, axis=-1, keepdims=True))
    bad = n < eps
    out = q / np.where(bad, 1.0, n)
    if np.any(bad):
        out = np.where(bad, identity(dtype=q.dtype), out)
    return out


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4)."""
    q = np.asarray(q)
    v = np.asarray(v)
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def from_axis_angle(axis: np.ndarray, angle: np.ndarray | float) -> np.ndarray:
    axis = np.asarray(axis, dtype=np.float64)
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    axis = axis / np.where(n < 1e-12, 1.0, n)
    half = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    return np.concatenate((axis * np.sin(half), np.cos(half)), axis=-1)


def to_axis_angle(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    q = align_positive_w(normalize(q))
    s = np.linalg.norm(q[..., :3], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 3])
    axis = q[..., :3] / np.where(s < 1e-12, 1.0, s)[..., None]
    axis = np.where((s < 1e-12)[..., None], np.array([1.0, 0.0, 0.0]), axis)
    return axis, angle


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle (radians, 0..pi) that takes unit quaternion a to b."""
    d = np.abs(np.sum(np.asarray(a) * np.asarray(b), axis=-1))
    return 2.0 * np.arccos(np.clip(d, 0.0, 1.0))


def from_euler_xyz(x: np.ndarray | float, y: np.ndarray | float, z: np.ndarray | float) -> np.ndarray:
    """Rotation by x about X, then y about Y, then z about Z (extrinsic), i.e. Rz @ Ry @ Rx."""
    qx = from_axis_angle(np.array([1.0, 0.0, 0.0]), x)
    qy = from_axis_angle(np.array([0.0, 1.0, 0.0]), y)
    qz = from_axis_angle(np.array([0.0, 0.0, 1.0]), z)
    return mul(qz, mul(qy, qx))


def align_positive_w(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q)
    return np.where(q[..., 3:4] < 0.0, -q, q)


def align_to(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Flip q to the hemisphere of ref (so that dot(q, ref) >= 0): same rotation."""
    q = np.asarray(q)
    d = np.sum(q * np.asarray(ref), axis=-1, keepdims=True)
    return np.where(d < 0.0, -q, q)


def nlerp(a: np.ndarray, b: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """Normalised lerp, sign-aligned (shortest path)."""
    b = align_to(b, a)
    t = np.asarray(t)
    if t.ndim and t.shape[-1] != 1:
        t = t[..., None]
    return normalize(a + (b - a) * t)


def slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """Spherical linear interpolation along the shortest arc (glTF LINEAR rotation)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    if t.ndim and t.shape[-1] != 1:
        t = t[..., None]
    d = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(d < 0.0, -b, b)
    d = np.abs(d)
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    s = np.sin(theta)
    small = s < 1e-6
    safe_s = np.where(small, 1.0, s)
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / safe_s)
    wb = np.where(small, t, np.sin(t * theta) / safe_s)
    return normalize(wa * a + wb * b)


def from_two_vectors(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The shortest rotation taking direction a onto direction b (Unity's FromToRotation)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1e-12)
    b = b / np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), 1e-12)
    d = np.sum(a * b, axis=-1, keepdims=True)
    c = np.cross(a, b)
    q = np.concatenate((c, 1.0 + d), axis=-1)
    # opposite vectors: rotate 180 degrees about any axis perpendicular to a
    opposite = (d < -1.0 + 1e-9)[..., 0]
    if np.any(opposite):
        perp = np.cross(a, np.array([1.0, 0.0, 0.0]))
        weak = np.linalg.norm(perp, axis=-1, keepdims=True) < 1e-6
        perp = np.where(weak, np.cross(a, np.array([0.0, 1.0, 0.0])), perp)
        alt = np.concatenate((perp, np.zeros_like(d)), axis=-1)
        q = np.where(opposite[..., None], alt, q)
    return normalize(q)


def to_matrix3(q: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices of unit quaternions."""
    q = np.asarray(q)
    x, y, z, w = np.moveaxis(q, -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = np.empty(q.shape[:-1] + (3, 3), dtype=q.dtype if q.dtype.kind == "f" else np.float64)
    m[..., 0, 0] = 1.0 - 2.0 * (yy + zz)
    m[..., 0, 1] = 2.0 * (xy - wz)
    m[..., 0, 2] = 2.0 * (xz + wy)
    m[..., 1, 0] = 2.0 * (xy + wz)
    m[..., 1, 1] = 1.0 - 2.0 * (xx + zz)
    m[..., 1, 2] = 2.0 * (yz - wx)
    m[..., 2, 0] = 2.0 * (xz - wy)
    m[..., 2, 1] = 2.0 * (yz + wx)
    m[..., 2, 2] = 1.0 - 2.0 * (xx + yy)
    return m


def from_matrix3(m: np.ndarray) -> np.ndarray:
    """Unit quaternions of (..., 3, 3) rotation matrices (Shepperd's method, batched)."""
    m = np.asarray(m, dtype=np.float64)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    tr = m00 + m11 + m22
    cands = np.stack(
        (
            np.stack(
                (
                    m[..., 2, 1] - m[..., 1, 2],
                    m[..., 0, 2] - m[..., 2, 0],
                    m[..., 1, 0] - m[..., 0, 1],
                    1.0 + tr,
                ),
                -1,
            ),
            np.stack(
                (
                    1.0 + m00 - m11 - m22,
                    m[..., 0, 1] + m[..., 1, 0],
                    m[..., 0, 2] + m[..., 2, 0],
                    m[..., 2, 1] - m[..., 1, 2],
                ),
                -1,
            ),
            np.stack(
                (
                    m[..., 0, 1] + m[..., 1, 0],
                    1.0 - m00 + m11 - m22,
                    m[..., 1, 2] + m[..., 2, 1],
                    m[..., 0, 2] - m[..., 2, 0],
                ),
                -1,
            ),
            np.stack(
                (
                    m[..., 0, 2] + m[..., 2, 0],
                    m[..., 1, 2] + m[..., 2, 1],
                    1.0 - m00 - m11 + m22,
                    m[..., 1, 0] - m[..., 0, 1],
                ),
                -1,
            ),
        ),
        axis=-2,
    )
    key = np.stack((tr, m00, m11, m22), axis=-1)
    pick = np.argmax(key, axis=-1)
    q = np.take_along_axis(cands, pick[..., None, None], axis=-2)[..., 0, :]
    return align_positive_w(normalize(q))
