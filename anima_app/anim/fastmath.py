"""Lean batched rotation helpers for the per-frame foot IK (few numpy calls per batch).

On small batches a numpy call costs about 1-3 us here whatever its size, so these do the
work of ``mathx.quat`` in fewer calls: rotation matrices (..., 3, 3) are the working form,
quaternions (..., 4) xyzw are made only where a pose needs them.
"""

from __future__ import annotations

import functools

import numpy as np


def cross(a, b):
    """a x b for (..., 3) arrays (one output allocation, no stack)."""
    a = np.asarray(a)
    b = np.asarray(b)
    out = np.empty(a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def stack3(a, b, c):
    """(..., 3, 3) matrices with columns a, b, c (..., 3)."""
    shape = a.shape if a.shape == b.shape == c.shape else np.broadcast_shapes(a.shape, b.shape, c.shape)
    out = np.empty(shape + (3,))
    out[..., 0] = a
    out[..., 1] = b
    out[..., 2] = c
    return out


def dot(a, b):
    if a.shape[-1] == 3 and b.shape[-1] == 3:  # written out: the reduction's sum, in its order
        return _dot3(a, b)
    return np.add.reduce(a * b, axis=-1)


def _dot3(a, b):
    """np.add.reduce(a * b, axis=-1) of (..., 3) arrays written out: the same sum in the same
    order ((x + y) + z), without a short reduction's ~1.5 us of overhead."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def normalize(v, fallback=None):
    """Unit vectors (..., 3); zero vectors become ``fallback`` (default: left as zero)."""
    if v.shape[-1] == 3:
        n = np.sqrt(_dot3(v, v))[..., None]
    else:
        n = np.sqrt(np.add.reduce(v * v, axis=-1, keepdims=True))
    out = v / np.maximum(n, 1e-12)
    if fallback is not None:
        out = np.where(n > 1e-9, out, fallback)
    return out


def basis(a, b):
    """Rotation matrices (..., 3, 3) with columns a, b, a x b (a, b unit and orthogonal)."""
    return stack3(a, b, cross(a, b))


def basis_rows(a, b):
    """basis(a, b) transposed, made as such (rows a, b, a x b): a product with it is faster
    than with a transposed view."""
    out = np.empty(a.shape[:-1] + (3, 3))
    out[..., 0, :] = a
    out[..., 1, :] = b
    out[..., 2, :] = cross(a, b)
    return out


def axis_angle_matrix(axis, angle):
    """Rotation matrices about unit axes (..., 3) by angles (...,) (Rodrigues)."""
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    c = np.cos(angle)
    s = np.sin(angle)
    t = 1.0 - c
    return np.stack(
        (
            np.stack((t * x * x + c, t * x * y - s * z, t * x * z + s * y), axis=-1),
            np.stack((t * x * y + s * z, t * y * y + c, t * y * z - s * x), axis=-1),
            np.stack((t * x * z - s * y, t * y * z + s * x, t * z * z + c), axis=-1),
        ),
        axis=-2,
    )


def yaw_matrix(yaw):
    """Rotations about +Y by yaw (...,)."""
    c = np.cos(yaw)
    s = np.sin(yaw)
    z = np.zeros_like(c)
    o = np.ones_like(c)
    return np.stack((np.stack((c, z, s), -1), np.stack((z, o, z), -1), np.stack((-s, z, c), -1)), axis=-2)


def quat_to_matrix(q):
    """(..., 3, 3) rotation matrices of unit quaternions (..., 4) xyzw."""
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return np.stack(
        (
            np.stack((1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)), axis=-1),
            np.stack((2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)), axis=-1),
            np.stack((2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)), axis=-1),
        ),
        axis=-2,
    )


def _m2q_map() -> np.ndarray:
    """(10, 16): [m00..m22 (row-major), 1] -> the four Shepperd candidates (x, y, z, w each),
    candidate k being 4 q_k q for the k-th largest-component case (x, y, z, w order)."""
    M = np.zeros((10, 4, 4))
    e = {(i, j): 3 * i + j for i in range(3) for j in range(3)}
    one = 9

    def put(case, comp, terms):
        for key, sgn in terms:
            M[one if key == 1 else e[key], case, comp] += sgn

    d21 = [((2, 1), 1), ((1, 2), -1)]
    d02 = [((0, 2), 1), ((2, 0), -1)]
    d10 = [((1, 0), 1), ((0, 1), -1)]
    s01 = [((0, 1), 1), ((1, 0), 1)]
    s02 = [((0, 2), 1), ((2, 0), 1)]
    s12 = [((1, 2), 1), ((2, 1), 1)]
    tw = [(1, 1), ((0, 0), 1), ((1, 1), 1), ((2, 2), 1)]
    tx = [(1, 1), ((0, 0), 1), ((1, 1), -1), ((2, 2), -1)]
    ty = [(1, 1), ((0, 0), -1), ((1, 1), 1), ((2, 2), -1)]
    tz = [(1, 1), ((0, 0), -1), ((1, 1), -1), ((2, 2), 1)]
    for comp, t in enumerate((tx, s01, s02, d21)):
        put(0, comp, t)
    for comp, t in enumerate((s01, ty, s12, d02)):
        put(1, comp, t)
    for comp, t in enumerate((s02, s12, tz, d10)):
        put(2, comp, t)
    for comp, t in enumerate((d21, d02, d10, tw)):
        put(3, comp, t)
    return M.reshape(10, 16)


_M2Q = _m2q_map()
_DIAG = np.array([0, 5, 10, 15])


@functools.lru_cache(maxsize=16)
def _arange4(n: int) -> np.ndarray:
    r = 4 * np.arange(n)
    r.flags.writeable = False
    return r


def matrix_to_quat(m):
    """Unit quaternions (..., 4) xyzw of rotation matrices (..., 3, 3) (Shepperd's method:
    the largest of |x|, |y|, |z|, |w| is found first, so every rotation is exact), w >= 0."""
    shape = m.shape[:-2]
    flat = m.reshape(-1, 9)
    n = flat.shape[0]
    aug = np.empty((n, 10))
    aug[:, :9] = flat
    aug[:, 9] = 1.0
    cand = aug @ _M2Q  # (n, 16): four candidates
    k = cand[:, 0::5].argmax(axis=1)  # the diagonal (_DIAG) as a view, not a fancy copy
    q = cand.reshape(4 * n, 4).take(_arange4(n) + k, axis=0)  # row k of each matrix's four (take: no fancy index)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    q *= (np.where(w < 0.0, -1.0, 1.0) / np.sqrt(x * x + y * y + z * z + w * w))[:, None]  # (the reduction's sum)
    return q.reshape(shape + (4,))


def orthonormalize(m):
    """The nearest-by-Gram-Schmidt rotation of (..., 3, 3) (first column kept, then second)."""
    a = normalize(m[..., :, 0])
    b = m[..., :, 1]
    b = normalize(b - dot(a, b)[..., None] * a)
    return basis(a, b)


def lerp_rotation(a, b, t):
    """Rotations between a and b (..., 3, 3) by t (...,): matrices lerped and made
    orthonormal again (the matrix form of nlerp)."""
    return orthonormalize(a + (b - a) * t[..., None, None])
