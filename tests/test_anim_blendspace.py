"""Blend-tree weights: sum to 1, one clip at a threshold, continuity, and Johansen's reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anima_app.anim.blendspace import Blend1D, Blend2DDirectional
from anima_app.errors import JobError

rng = np.random.default_rng(11)
PLAYER_POINTS = np.array([[0, 0], [0, 1.4], [0, 3.5], [0, -1.1], [1.2, 0], [-1.2, 0.0]])


def test_1d_sums_to_one_and_clamps():
    b = Blend1D([0.0, 1.4, 3.5])
    v = np.concatenate([rng.uniform(-2, 6, 500), [-1e9, 1e9]])
    w = b.weights(v)
    assert np.all(w >= 0.0)
    assert np.abs(w.sum(axis=1) - 1.0).max() < 1e-12
    assert np.array_equal(w[v < 0], np.tile([1.0, 0, 0], (np.sum(v < 0), 1)))
    assert np.array_equal(w[v > 3.5], np.tile([0, 0, 1.0], (np.sum(v > 3.5), 1)))
    # linear between thresholds
    w = b.weights(np.array([0.35, 2.45]))
    assert np.allclose(w, [[0.75, 0.25, 0], [0, 0.5, 0.5]], atol=1e-15)


def test_1d_threshold_is_exactly_one_clip():
    t = np.array([-1.1, 0.0, 1.4, 2.2, 3.5])
    w = Blend1D(t).weights(t)
    assert np.array_equal(w, np.eye(5))


def test_1d_rejects_bad_thresholds():
    with pytest.raises(JobError):
        Blend1D([0.0, 0.0])
    with pytest.raises(JobError):
        Blend1D([1.0, np.nan])


def test_2d_sums_to_one_nonnegative():
    b = Blend2DDirectional(PLAYER_POINTS)
    p = rng.uniform(-5, 5, size=(2000, 2))
    w = b.weights(p)
    assert np.all(w >= 0.0)
    assert np.abs(w.sum(axis=1) - 1.0).max() < 1e-12


def test_2d_threshold_is_exactly_one_clip():
    b = Blend2DDirectional(PLAYER_POINTS)
    w = b.weights(PLAYER_POINTS)
    assert np.array_equal(w, np.eye(len(PLAYER_POINTS)))


def test_2d_forward_ray_is_a_speed_blend():
    """Along +Z: StandingStill -> Walk -> Run, saturating past Run; the strafes leak in
    symmetrically (< 2 %, as gradient band interpolation does) only below walking speed."""
    b = Blend2DDirectional(PLAYER_POINTS)
    z = np.linspace(0, 6, 121)
    w = b.weights(np.stack([np.zeros_like(z), z], axis=1))
    assert np.all(w[:, 3] == 0.0)
    assert np.array_equal(w[:, 4], w[:, 5]) and w[:, 4].max() < 0.02
    assert np.all(w[z >= 1.4, 4:] == 0.0)
    assert np.all(np.diff(w[z <= 1.4, 0]) <= 1e-12)  # standing fades out monotonically
    assert np.all(w[z >= 3.5, 2] == 1.0)


def test_2d_is_continuous():
    b = Blend2DDirectional(PLAYER_POINTS)
    g = np.linspace(-4, 4, 161)
    X, Y = np.meshgrid(g, g)
    w = b.weights(np.stack([X.ravel(), Y.ravel()], axis=1)).reshape(161, 161, -1)
    h = g[1] - g[0]
    assert np.abs(np.diff(w, axis=0)).max() / h < 4.0
    assert np.abs(np.diff(w, axis=1)).max() / h < 4.0


def johansen_reference(points, p):
    """Scalar gradient band interpolation in polar space, straight from the 2009 description."""

    def angle(a, b):
        na, nb = math.hypot(*a), math.hypot(*b)
        if na == 0 or nb == 0:
            return 0.0
        c = (a[0] * b[0] + a[1] * b[1]) / (na * nb)
        return math.acos(max(-1.0, min(1.0, c)))

    def cross(a, b):
        return a[0] * b[1] - a[1] * b[0]

    w = []
    for i, pi in enumerate(points):
        value = 1.0
        outside = False
        for j, pj in enumerate(points):
            if i == j:
                continue
            mi, mj, mo = math.hypot(*pi), math.hypot(*pj), math.hypot(*p)
            if mi == 0:
                ia, oa, mult = angle(p, pj), 0.0, 1.0
            elif mj == 0:
                ia = angle(p, pi)
                oa, mult = ia, 1.0
            else:
                ia, mult = angle(pi, pj), 2.0
                if ia > 0:
                    oa = angle(pi, p)
                    if ia < math.pi * 0.99 and cross(pi, p) * cross(pi, pj) < 0:
                        oa = -oa
                else:
                    oa = 0.0
            avg = (mi + mj) / 2
            vij = (ia * mult, (mj - mi) / avg)
            vio = (oa * mult, (mo - mi) / avg)
            h = 1 - (vij[0] * vio[0] + vij[1] * vio[1]) / (vij[0] ** 2 + vij[1] ** 2)
            if h < 0:
                outside = True
                break
            value = min(value, h)
        w.append(0.0 if outside else value)
    w = np.array(w)
    return w / w.sum()


def test_2d_matches_reference():
    pts = PLAYER_POINTS
    b = Blend2DDirectional(pts)
    p = np.concatenate([rng.uniform(-4, 4, size=(300, 2)), rng.normal(size=(50, 2)) * 0.2])
    got = b.weights(p)
    want = np.array([johansen_reference(pts, q) for q in p])
    assert np.abs(got - want).max() < 1e-7


def test_2d_irregular_layout_matches_reference():
    pts = np.array([[0, 0], [0.3, 1.1], [-0.9, 0.8], [0.1, -1.3], [2.0, 2.5], [1.1, -0.2]])
    b = Blend2DDirectional(pts)
    p = rng.uniform(-3, 3, size=(300, 2))
    want = np.array([johansen_reference(pts, q) for q in p])
    assert np.abs(b.weights(p) - want).max() < 1e-7
    assert np.array_equal(b.weights(pts), np.eye(len(pts)))


def test_2d_needs_one_origin_child():
    with pytest.raises(JobError, match="origin"):
        Blend2DDirectional([[0, 1.0], [1.0, 0]])
    with pytest.raises(JobError, match="share a position"):
        Blend2DDirectional([[0, 0], [0, 1.0], [0, 1.0]])
