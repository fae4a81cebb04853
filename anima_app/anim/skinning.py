"""Batched CPU linear blend skinning, and posing a ``Model`` at a clip time.

This is the reference the GPU skinning shader is compared with. Everything is batched
over leading axes (characters or times) and over vertices: no Python loop per vertex or
per joint.

- ``skinning_matrices(model_mats, skin)``: (..., J, 4, 4) joint model/world matrices to
  (..., K, 4, 4) skinning matrices ``model[skin.joints] @ inverse_bind``.
- ``skin_positions(skin_mats, positions, joints, weights)``: (..., V, 3), the glTF
  skinned position ``sum_i w_i * skin_mats[joints_i] @ p``.
- ``skin_normals(...)``: (..., V, 3) unit normals, transformed by the inverse transpose of
  the blended matrix (right under non-uniform scale too).
- ``pose_model(model, clip, t)``: world matrices (J, 4, 4) (or (T, J, 4, 4) for an array
  of times) of every skeleton joint, from the exact sampler and local->model.
- ``posed_positions(model, prim, world)``: a primitive's world-space vertices, skinned or
  (rigid) following its node.
"""

from __future__ import annotations

import numpy as np

from ..mathx import transform
from .clip import Clip, sample_clip
from .pose import Pose, local_to_model


def skinning_matrices(model_mats: np.ndarray, skin) -> np.ndarray:
    """(..., K, 4, 4) = model_mats[..., skin.joints, :, :] @ skin.inverse_bind."""
    return np.asarray(model_mats)[..., skin.joints, :, :] @ skin.inverse_bind


def skin_positions(skin_mats: np.ndarray, positions: np.ndarray, joints: np.ndarray,
                   weights: np.ndarray) -> np.ndarray:
    """Linear blend skinning of points: (..., K, 4, 4), (V, 3), (V, 4) int, (V, 4) -> (..., V, 3)."""
    skin_mats = np.asarray(skin_mats)
    p = np.asarray(positions, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    j = np.asarray(joints, dtype=np.intp)
    out = np.zeros(skin_mats.shape[:-3] + p.shape[:1] + (3,))
    for i in range(j.shape[1]):  # 4 influences, each batched over all vertices
        m = skin_mats[..., j[:, i], :, :]  # (..., V, 4, 4)
        out += w[:, i, None] * (np.einsum("...vij,vj->...vi", m[..., :3, :3], p) + m[..., :3, 3])
    return out


def blend_matrices(skin_mats: np.ndarray, joints: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(..., V, 4, 4) per-vertex blended skinning matrices."""
    skin_mats = np.asarray(skin_mats)
    w = np.asarray(weights, dtype=np.float64)
    j = np.asarray(joints, dtype=np.intp)
    out = np.zeros(skin_mats.shape[:-3] + (j.shape[0], 4, 4))
    for i in range(j.shape[1]):
        out += w[:, i, None, None] * skin_mats[..., j[:, i], :, :]
    return out


def skin_normals(skin_mats: np.ndarray, normals: np.ndarray, joints: np.ndarray,
                 weights: np.ndarray) -> np.ndarray:
    """Skinned unit normals (..., V, 3): inverse transpose (cofactor) of the blended 3x3."""
    m = blend_matrices(skin_mats, joints, weights)[..., :3, :3]
    # cofactor matrix = det * inv(M)^T; its sign follows det so a mirrored bone keeps outward normals
    c0 = np.cross(m[..., :, 1], m[..., :, 2])
    c1 = np.cross(m[..., :, 2], m[..., :, 0])
    c2 = np.cross(m[..., :, 0], m[..., :, 1])
    cof = np.stack((c0, c1, c2), axis=-1)
    det = np.einsum("...i,...i->...", m[..., :, 0], c0)
    cof = cof * np.where(det < 0, -1.0, 1.0)[..., None, None]
    n = np.einsum("...ij,...j->...i", cof, np.asarray(normals, dtype=np.float64))
    ln = np.linalg.norm(n, axis=-1, keepdims=True)
    return np.where(ln > 1e-20, n / np.where(ln > 1e-20, ln, 1.0), 0.0)


def pose_model(model, clip: Clip | None, t) -> np.ndarray:
    """World matrices of every skeleton joint at time(s) t of ``clip`` (None: rest pose).

    Scalar t gives (J, 4, 4); an array of T times gives (T, J, 4, 4). The scene root is
    the identity, as in the glTF file.
    """
    skel = model.skeleton
    scalar = np.ndim(t) == 0
    times = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if clip is None:
        pose = Pose.rest(skel, (times.shape[0],))
    else:
        pose = sample_clip(clip, skel, times)
    world = local_to_model(skel, pose.local_matrices().astype(np.float64))
    return world[0] if scalar else world


def posed_positions(model, prim, world: np.ndarray) -> np.ndarray:
    """World-space vertices (..., V, 3) of ``prim`` for world matrices (..., J, 4, 4)."""
    if prim.skin is not None:
        mats = skinning_matrices(world, model.skins[prim.skin])
        return skin_positions(mats, prim.positions, prim.joints, prim.weights)
    return transform.transform_points(np.asarray(world)[..., prim.node, None, :, :],
                                      prim.positions.astype(np.float64))
