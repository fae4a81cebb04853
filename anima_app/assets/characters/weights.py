"""Skin weights: smooth automatic weights from distances to bone segments, restricted per
part, plus the skirt's own scheme and rigid parts.

Automatic weights (``segment_weights``): a vertex's raw weight for bone b is
``(d_min / d_b) ** power``, where ``d_b`` is its distance to b's segment (the bone's joint
to its child joint, or to a tip for leaf bones) and only the bones the vertex's part
allows take part (a finger's vertices may use that finger's three bones and the hand, a
trouser leg the hips and that leg's two bones). Around a joint of a tube of radius r,
a ring at distance s from the joint gets the other bone's share ``(r / sqrt(r^2 + s^2)) ** p``
relative to its own, so the blend spans roughly one radius either side of the joint loop:
smooth, and narrow enough that a 120 degree bend keeps the limb's cross-section.

The skirt (``skirt_weights``) follows the hips at the waist and, toward the hem, more and
more the two thighs, shared by the side of the skirt each vertex is on, so that the cloth
between the legs stretches evenly instead of tearing.

Everything is then cut to the 4 largest influences, tiny ones dropped, and normalised in
float32 so each row sums to 1.
"""

from __future__ import annotations

import numpy as np

MAX_INFLUENCES = 4
MIN_WEIGHT = 0.01


def segment_distances(P: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(V, K) distances from points P (V, 3) to segments A[k]-B[k] (K, 3)."""
    AB = B - A
    L2 = np.maximum(np.sum(AB * AB, axis=1), 1e-12)
    AP = P[:, None, :] - A[None, :, :]
    t = np.clip(np.sum(AP * AB[None], axis=2) / L2[None], 0.0, 1.0)
    Q = A[None] + t[..., None] * AB[None]
    return np.linalg.norm(P[:, None, :] - Q, axis=2)


def segment_weights(P: np.ndarray, bones: np.ndarray, seg_a: np.ndarray, seg_b: np.ndarray,
                    power: float = 7.0) -> np.ndarray:
    """(V, K) raw weights of P for the K allowed bones (columns follow ``bones``)."""
    d = segment_distances(P, seg_a[bones], seg_b[bones])
    d = np.maximum(d, 1e-4)
    dmin = d.min(axis=1, keepdims=True)
    return (dmin / d) ** power


def skirt_weights(P: np.ndarray, hips: int, left: int, right: int, y_waist: float, y_knee: float,
                  centre_z, g_max: float = 0.45) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) weights over (hips, left upper leg, right upper leg) for skirt vertices.

    The legs' share ``g`` grows smoothly from 0 at the waist to ``g_max`` at the knee and
    below; it is split between the legs by the vertex's angle around the skirt's axis,
    uniformly in angle (all the left leg's at the left side, half and half at the front
    and back), so the shear between two legs swinging apart spreads evenly over the cloth.
    The angle (not the position) decides, so the skirt's inner and outer skins, and its
    rim, move together."""
    f = np.clip((y_waist - P[:, 1]) / max(y_waist - y_knee, 1e-6), 0.0, 1.0)
    g = g_max * f * f * (3.0 - 2.0 * f)
    ang = np.arctan2(P[:, 0], P[:, 2] - centre_z(P[:, 1]))
    side = 0.5 + np.arcsin(np.clip(np.sin(ang), -1.0, 1.0)) / np.pi  # 1 on the left (+X) side
    w = np.stack((1.0 - g, g * side, g * (1.0 - side)), axis=1)
    return np.array([hips, left, right]), w


def to_influences(bone_cols: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Top-4 (joints uint16, weights float32) rows summing to 1 from (V, K) raw weights."""
    V, K = W.shape
    W = np.where(np.isfinite(W), W, 0.0)
    order = np.argsort(-W, axis=1, kind="stable")[:, :MAX_INFLUENCES]
    w = np.take_along_axis(W, order, axis=1)
    j = np.asarray(bone_cols)[order]
    if K < MAX_INFLUENCES:
        pad = MAX_INFLUENCES - K
        w = np.concatenate((w, np.zeros((V, pad))), axis=1)
        j = np.concatenate((j, np.zeros((V, pad), dtype=j.dtype)), axis=1)
    s = w.sum(axis=1, keepdims=True)
    w = w / np.where(s > 0, s, 1.0)
    w = np.where(w < MIN_WEIGHT, 0.0, w)
    return normalise(j, w)


def normalise(j: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """float32 weights that sum to 1 exactly enough for glTF validators; unused slots get
    joint 0 and weight 0."""
    w = np.asarray(w, dtype=np.float64)
    s = w.sum(axis=1, keepdims=True)
    w = w / np.where(s > 0, s, 1.0)
    w32 = w.astype(np.float32)
    # push the float32 rounding residue into the largest weight
    resid = (np.float32(1.0) - w32.sum(axis=1, dtype=np.float32)).astype(np.float32)
    top = np.argmax(w32, axis=1)
    w32[np.arange(w32.shape[0]), top] += resid
    j = np.where(w32 > 0, j, 0).astype(np.uint16)
    return j, w32


def rigid(V: int, bone: int) -> tuple[np.ndarray, np.ndarray]:
    j = np.zeros((V, MAX_INFLUENCES), dtype=np.uint16)
    j[:, 0] = bone
    w = np.zeros((V, MAX_INFLUENCES), dtype=np.float32)
    w[:, 0] = 1.0
    return j, w


def closest_on_triangles(Q: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray):
    """For each point Q (N, 3), the closest point on triangles (A, B, C) (T, 3): returns
    (triangle index (N,), barycentric (N, 3)). Ericson's region tests, batched."""
    N = Q.shape[0]
    best_d = np.full(N, np.inf)
    best_t = np.zeros(N, dtype=np.int64)
    best_b = np.zeros((N, 3))
    rows = np.arange(N)
    for s in range(0, A.shape[0], 256):
        a, b, c = A[s:s + 256][None], B[s:s + 256][None], C[s:s + 256][None]
        p = Q[:, None, :]
        ab, ac = b - a, c - a
        d1 = np.sum(ab * (p - a), -1)
        d2 = np.sum(ac * (p - a), -1)
        d3 = np.sum(ab * (p - b), -1)
        d4 = np.sum(ac * (p - b), -1)
        d5 = np.sum(ab * (p - c), -1)
        d6 = np.sum(ac * (p - c), -1)
        va = d3 * d6 - d5 * d4
        vb = d5 * d2 - d1 * d6
        vc = d1 * d4 - d3 * d2

        def safe(x):
            return np.where(np.abs(x) < 1e-30, 1e-30, x)

        den = safe(va + vb + vc)
        v_in, w_in = vb / den, vc / den
        bary = np.stack((1.0 - v_in - w_in, v_in, w_in), -1)
        one, zero = np.ones_like(d1), np.zeros_like(d1)
        w_bc = np.clip((d4 - d3) / safe((d4 - d3) + (d5 - d6)), 0.0, 1.0)
        w_ac = np.clip(d2 / safe(d2 - d6), 0.0, 1.0)
        v_ab = np.clip(d1 / safe(d1 - d3), 0.0, 1.0)
        cases = [  # lowest priority first; the first test of Ericson's order is applied last
            ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), np.stack((zero, 1.0 - w_bc, w_bc), -1)),
            ((vb <= 0) & (d2 >= 0) & (d6 <= 0), np.stack((1.0 - w_ac, zero, w_ac), -1)),
            ((d6 >= 0) & (d5 <= d6), np.stack((zero, zero, one), -1)),
            ((vc <= 0) & (d1 >= 0) & (d3 <= 0), np.stack((1.0 - v_ab, v_ab, zero), -1)),
            ((d3 >= 0) & (d4 <= d3), np.stack((zero, one, zero), -1)),
            ((d1 <= 0) & (d2 <= 0), np.stack((one, zero, zero), -1)),
        ]
        for m, val in cases:
            bary = np.where(m[..., None], val, bary)
        X = bary[..., 0:1] * a + bary[..., 1:2] * b + bary[..., 2:3] * c
        dist = np.linalg.norm(X - p, axis=-1)
        k = np.argmin(dist, axis=1)
        dk = dist[rows, k]
        better = dk < best_d
        best_d = np.where(better, dk, best_d)
        best_t = np.where(better, k + s, best_t)
        best_b = np.where(better[:, None], bary[rows, k], best_b)
    return best_t, best_b


def dense(joints: np.ndarray, weights: np.ndarray, J: int) -> np.ndarray:
    D = np.zeros((joints.shape[0], J))
    for k in range(joints.shape[1]):
        np.add.at(D, (np.arange(joints.shape[0]), joints[:, k].astype(np.int64)), weights[:, k])
    return D


def transfer(Q: np.ndarray, src_pos: np.ndarray, src_tris: np.ndarray, src_dense: np.ndarray) -> np.ndarray:
    """Dense (N, J) weights at points Q, interpolated from the closest point on a source
    surface (an outer garment takes the weights of the body under it)."""
    A, B, C = (src_pos[src_tris[:, k]] for k in range(3))
    t, b = closest_on_triangles(Q, A, B, C)
    tri = src_tris[t]
    return (b[:, 0:1] * src_dense[tri[:, 0]] + b[:, 1:2] * src_dense[tri[:, 1]] + b[:, 2:3] * src_dense[tri[:, 2]])
