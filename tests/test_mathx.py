import numpy as np
import pytest

from anima_app.mathx import quat, transform

rng = np.random.default_rng(7)


def rand_q(n):
    return quat.normalize(rng.normal(size=(n, 4)))


def test_matrix_roundtrip():
    q = rand_q(200)
    back = quat.from_matrix3(quat.to_matrix3(q))
    assert np.allclose(np.abs(np.sum(q * back, axis=1)), 1.0, atol=1e-12)


def test_rotate_matches_matrix():
    q = rand_q(50)
    v = rng.normal(size=(50, 3))
    assert np.allclose(quat.rotate(q, v), np.einsum("nij,nj->ni", quat.to_matrix3(q), v))


def test_mul_composes_rotations():
    a, b = rand_q(30), rand_q(30)
    v = rng.normal(size=(30, 3))
    assert np.allclose(quat.rotate(quat.mul(a, b), v), quat.rotate(a, quat.rotate(b, v)))


def test_from_two_vectors_including_opposite():
    a = rng.normal(size=(40, 3))
    b = rng.normal(size=(40, 3))
    b[0] = -a[0]
    q = quat.from_two_vectors(a, b)
    r = quat.rotate(q, a)
    assert np.allclose(r / np.linalg.norm(r, axis=1, keepdims=True),
                       b / np.linalg.norm(b, axis=1, keepdims=True), atol=1e-9)


@pytest.mark.parametrize("t", [0.0, 0.25, 1.0])
def test_slerp_constant_speed(t):
    a = quat.from_axis_angle([0, 1, 0], 0.0)
    b = quat.from_axis_angle([0, 1, 0], 2.0)
    assert np.isclose(quat.angle_between(a, quat.slerp(a, b, t)), 2.0 * t, atol=1e-7)


def test_normalize_zero_is_identity_not_nan():
    assert np.array_equal(quat.normalize(np.zeros(4)), quat.IDENTITY)


def test_trs_roundtrip_and_inverse():
    t = rng.normal(size=(20, 3))
    r = rand_q(20)
    s = rng.uniform(0.2, 3.0, size=(20, 3))
    m = transform.compose_trs(t, r, s)
    t2, r2, s2 = transform.decompose_trs(m)
    assert np.allclose(t, t2) and np.allclose(s, s2)
    assert np.allclose(np.abs(np.sum(r * r2, axis=1)), 1.0)
    assert np.allclose(transform.inverse_affine(m) @ m, np.eye(4), atol=1e-12)
