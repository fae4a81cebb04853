"""CPU linear blend skinning: the batched functions against a per-vertex loop written from
the glTF formula, normals under non-uniform scale, and posing a model."""

from __future__ import annotations

import numpy as np

from anima_app.anim.clip import Clip, Track
from anima_app.anim.pose import Pose, local_to_model
from anima_app.anim.skeleton import Skeleton
from anima_app.anim.skinning import (
    blend_matrices,
    pose_model,
    posed_positions,
    skin_normals,
    skin_positions,
    skinning_matrices,
)
from anima_app.assets.model import Model, Primitive, Skin
from anima_app.mathx import quat, transform

rng = np.random.default_rng(11)


def _random_affine(n, *, scale=(0.5, 2.0)):
    q = quat.normalize(rng.normal(size=(n, 4)))
    s = rng.uniform(*scale, size=(n, 3))
    return transform.compose_trs(rng.normal(size=(n, 3)), q, s).astype(np.float64)


def _influences(V, K):
    j = rng.integers(0, K, size=(V, 4))
    w = rng.uniform(0, 1, size=(V, 4))
    w[:, 3] = 0.0
    return j, w / w.sum(axis=1, keepdims=True)


def test_skin_positions_match_the_per_vertex_formula():
    K, V = 7, 50
    mats = _random_affine(K)
    p = rng.normal(size=(V, 3))
    j, w = _influences(V, K)
    got = skin_positions(mats, p, j, w)
    for v in range(V):  # the reference: sum_i w_i * M_{j_i} @ [p, 1]
        want = sum(w[v, i] * (mats[j[v, i]] @ np.append(p[v], 1.0))[:3] for i in range(4))
        np.testing.assert_allclose(got[v], want, atol=1e-12)


def test_batched_over_characters():
    K, V, C = 5, 30, 3
    mats = np.stack([_random_affine(K) for _ in range(C)])  # (C, K, 4, 4)
    p = rng.normal(size=(V, 3))
    j, w = _influences(V, K)
    got = skin_positions(mats, p, j, w)
    assert got.shape == (C, V, 3)
    for c in range(C):
        np.testing.assert_allclose(got[c], skin_positions(mats[c], p, j, w), atol=1e-12)
    assert blend_matrices(mats, j, w).shape == (C, V, 4, 4)


def test_skinning_matrices_are_model_times_inverse_bind():
    J = 6
    model_mats = _random_affine(J)
    skin = Skin("s", joints=np.array([4, 1, 2], np.int32), inverse_bind=_random_affine(3))
    got = skinning_matrices(model_mats, skin)
    for k, j in enumerate(skin.joints):
        np.testing.assert_allclose(got[k], model_mats[j] @ skin.inverse_bind[k], atol=1e-12)
    # at the bind pose (model = inverse(IBM)) the skinning matrices are the identity
    bind = transform.inverse_affine(skin.inverse_bind)
    model_mats[skin.joints] = bind
    np.testing.assert_allclose(skinning_matrices(model_mats, skin), np.broadcast_to(np.eye(4), (3, 4, 4)),
                               atol=1e-9)


def test_normals_follow_the_inverse_transpose():
    K, V = 4, 40
    mats = _random_affine(K, scale=(0.3, 3.0))  # strongly non-uniform
    j, w = _influences(V, K)
    n = quat.rotate(quat.normalize(rng.normal(size=(V, 4))), np.array([0.0, 0.0, 1.0]))
    got = skin_normals(mats, n, j, w)
    blended = blend_matrices(mats, j, w)[:, :3, :3]
    want = np.einsum("vji,vj->vi", np.linalg.inv(blended), n)  # inv(M)^T @ n
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    np.testing.assert_allclose(got, want, atol=1e-9)
    # a skinned normal stays perpendicular to a skinned tangent
    t = np.cross(n, rng.normal(size=(V, 3)))
    t_skinned = np.einsum("vij,vj->vi", blended, t)
    np.testing.assert_allclose(np.sum(got * t_skinned, axis=1), 0.0, atol=1e-9)
    # a mirroring bone keeps the normal outward-consistent (no sign flip from the cofactor)
    mirror = np.broadcast_to(np.diag([-1.0, 1.0, 1.0, 1.0]), (K, 4, 4))
    np.testing.assert_allclose(skin_normals(mirror, n, j, w), n * [-1.0, 1.0, 1.0], atol=1e-12)


def _arm_model():
    skel = Skeleton(names=("root", "upper", "lower"), parents=np.array([-1, 0, 1]),
                    rest_translations=np.array([[0, 0, 0], [0, 1.0, 0], [0, 1.0, 0]]),
                    rest_rotations=quat.identity((3,)), rest_scales=np.ones((3, 3)))
    world = local_to_model(skel, Pose.rest(skel).local_matrices().astype(np.float64))
    skin = Skin("arm", joints=np.array([1, 2], np.int32),
                inverse_bind=transform.inverse_affine(world[[1, 2]]))
    pos = np.array([[0, 1.5, 0], [0, 2.5, 0], [0.2, 2.0, 0]], np.float32)
    prim = Primitive("arm", node=0, positions=pos, indices=np.arange(3, dtype=np.uint32),
                     joints=np.array([[0, 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0]], np.uint16),
                     weights=np.array([[1, 0, 0, 0], [1, 0, 0, 0], [0.5, 0.5, 0, 0]], np.float32), skin=0)
    hand = Primitive("hand", node=2, positions=np.zeros((1, 3), np.float32) + [0, 0.5, 0],
                     indices=np.zeros(0, np.uint32))
    elbow = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.array([0.0, np.pi / 2]))
    bend = Clip("bend", (Track(joint=2, path="rotation", interpolation="LINEAR", times=np.array([0.0, 1.0]),
                               values=elbow),))
    return Model("arm", skel, skins=(skin,), primitives=(prim, hand), clips=(bend,))


def test_pose_model_and_posed_positions():
    m = _arm_model()
    rest = pose_model(m, None, 0.0)
    np.testing.assert_allclose(posed_positions(m, m.primitives[0], rest), m.primitives[0].positions,
                               atol=1e-12)
    w = pose_model(m, m.clips[0], 1.0)  # elbow bent 90 degrees about +Z
    np.testing.assert_allclose(w[2, :3, 3], [0, 2, 0])
    skinned = posed_positions(m, m.primitives[0], w)
    np.testing.assert_allclose(skinned[0], [0, 1.5, 0], atol=1e-12)  # on the upper arm: unmoved
    np.testing.assert_allclose(skinned[1], [-0.5, 2.0, 0], atol=1e-12)  # on the forearm: rotated
    np.testing.assert_allclose(skinned[2], 0.5 * (np.array([0.2, 2.0, 0]) + [0, 2.2, 0]), atol=1e-12)
    # a rigid primitive follows its node
    np.testing.assert_allclose(posed_positions(m, m.primitives[1], w)[0], [-0.5, 2.0, 0], atol=1e-12)
    # times as an array: one world per time, equal to the scalar calls
    ws = pose_model(m, m.clips[0], np.array([0.0, 0.5, 1.0]))
    assert ws.shape == (3, 3, 4, 4)
    np.testing.assert_allclose(ws[2], w)
    np.testing.assert_allclose(ws[1], pose_model(m, m.clips[0], 0.5))
