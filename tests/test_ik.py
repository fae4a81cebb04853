"""Two-bone IK and aim IK jobs: they reach what they can, bend toward the hint, and refuse
bad input (one test per way an input can be wrong, ozz-style)."""

from __future__ import annotations

import numpy as np
import pytest

from anima_app.anim.ik import aim_ik, two_bone_ik
from anima_app.errors import JobError
from anima_app.mathx import quat, transform

RNG = np.random.default_rng(20240607)
X = np.array([1.0, 0.0, 0.0])


def _mat(q, p):
    return transform.compose_trs(p, q, np.ones(np.shape(p)))


class Chain:
    """Random 3-joint chains: start rotated anywhere, the middle joint bent about its local X
    (so local X is the rig's bend axis), bones along local -Y."""

    def __init__(self, n, bend=None, lengths=None):
        self.n = n
        self.q_start = quat.normalize(RNG.normal(size=(n, 4)))
        self.bend = RNG.uniform(-2.6, 2.6, n) if bend is None else np.broadcast_to(bend, (n,)).astype(float)
        self.q_mid = quat.from_axis_angle(X, self.bend)
        self.q_end = quat.normalize(RNG.normal(size=(n, 4)))
        self.p_start = RNG.normal(size=(n, 3))
        if lengths is None:
            lengths = RNG.uniform(0.2, 1.0, (2, n))
        self.l0, self.l1 = np.broadcast_to(np.asarray(lengths, float).reshape(2, -1), (2, n))
        self.t_mid = np.zeros((n, 3))
        self.t_mid[:, 1] = -self.l0
        self.t_end = np.zeros((n, 3))
        self.t_end[:, 1] = -self.l1

    def fk(self, c_start=None, c_mid=None):
        qs = self.q_start if c_start is None else quat.mul(self.q_start, c_start)
        qm = self.q_mid if c_mid is None else quat.mul(self.q_mid, c_mid)
        S = _mat(qs, self.p_start)
        M = S @ _mat(qm, self.t_mid)
        E = M @ _mat(self.q_end, self.t_end)
        return S, M, E

    def solve(self, target, pole, **kw):
        S, M, E = self.fk()
        cs, cm, reached = two_bone_ik(S, M, E, target, pole, np.broadcast_to(X, (self.n, 3)), **kw)
        return cs, cm, reached, self.fk(cs, cm)


def _random_dirs(n):
    d = RNG.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _perp(v, axis):
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    return v - np.sum(v * axis, axis=-1, keepdims=True) * axis


def test_two_bone_reaches_every_reachable_target():
    ch = Chain(3000)
    lo, hi = np.abs(ch.l0 - ch.l1), ch.l0 + ch.l1
    r = lo + RNG.uniform(0.001, 0.999, ch.n) * (hi - lo)
    target = ch.p_start + _random_dirs(ch.n) * r[:, None]
    cs, cm, reached, (S, M, E) = ch.solve(target, RNG.normal(size=(ch.n, 3)))
    assert reached.all()
    np.testing.assert_allclose(E[:, :3, 3], target, atol=1e-9)
    # bone lengths are kept (rigid corrections)
    np.testing.assert_allclose(np.linalg.norm(M[:, :3, 3] - S[:, :3, 3], axis=1), ch.l0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(E[:, :3, 3] - M[:, :3, 3], axis=1), ch.l1, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(cs, axis=1), 1.0, atol=1e-12)
    assert np.all(cs[:, 3] >= 0.0) and np.all(cm[:, 3] >= 0.0)


def test_two_bone_knee_bends_toward_its_hint():
    ch = Chain(2000)
    lo, hi = np.abs(ch.l0 - ch.l1), ch.l0 + ch.l1
    r = lo + RNG.uniform(0.05, 0.95, ch.n) * (hi - lo)
    target = ch.p_start + _random_dirs(ch.n) * r[:, None]
    pole = RNG.normal(size=(ch.n, 3))
    _, _, _, (S, M, E) = ch.solve(target, pole)
    line = target - ch.p_start
    knee = _perp(M[:, :3, 3] - ch.p_start, line)
    hint = _perp(pole, line)
    cos = np.sum(knee * hint, axis=1) / np.linalg.norm(knee, axis=1) / np.linalg.norm(hint, axis=1)
    assert cos.min() > 1.0 - 1e-9


def test_two_bone_straight_chain_still_bends_toward_hint():
    """A straight leg (the idle stance) has no bend plane of its own: the hint decides."""
    ch = Chain(500, bend=0.0)
    target = ch.p_start + _random_dirs(ch.n) * (0.8 * (ch.l0 + ch.l1))[:, None]
    pole = RNG.normal(size=(ch.n, 3))
    _, _, reached, (S, M, E) = ch.solve(target, pole)
    assert reached.all()
    np.testing.assert_allclose(E[:, :3, 3], target, atol=1e-9)
    knee = _perp(M[:, :3, 3] - ch.p_start, target - ch.p_start)
    hint = _perp(pole, target - ch.p_start)
    cos = np.sum(knee * hint, axis=1) / np.linalg.norm(knee, axis=1) / np.linalg.norm(hint, axis=1)
    assert cos.min() > 1.0 - 1e-9


def test_two_bone_out_of_reach_points_straight_at_target():
    ch = Chain(400)
    d = _random_dirs(ch.n)
    target = ch.p_start + d * (1.5 * (ch.l0 + ch.l1))[:, None]
    _, _, reached, (S, M, E) = ch.solve(target, RNG.normal(size=(ch.n, 3)))
    assert not reached.any()
    end = E[:, :3, 3] - ch.p_start
    np.testing.assert_allclose(np.linalg.norm(end, axis=1), ch.l0 + ch.l1, rtol=1e-9)
    np.testing.assert_allclose(end / np.linalg.norm(end, axis=1, keepdims=True), d, atol=1e-6)


def test_two_bone_too_close_is_not_reached():
    ch = Chain(200, lengths=(0.6, 0.3))
    target = ch.p_start + _random_dirs(ch.n) * 0.1  # closer than |l0 - l1| = 0.3
    _, _, reached, (S, M, E) = ch.solve(target, RNG.normal(size=(ch.n, 3)))
    assert not reached.any()
    # folded as far as it goes: the end is |l0 - l1| from the start
    np.testing.assert_allclose(np.linalg.norm(E[:, :3, 3] - ch.p_start, axis=1), 0.3, atol=1e-9)


def test_two_bone_softening():
    ch = Chain(300, lengths=(0.45, 0.45))
    d = _random_dirs(ch.n)
    pole = RNG.normal(size=(ch.n, 3))
    dists = np.array([0.80, 0.85, 0.88, 0.895])
    ends = []
    for dist in dists:
        target = ch.p_start + d * dist
        _, _, reached, (_, _, E) = ch.solve(target, pole, soften=0.9)
        got = np.linalg.norm(E[:, :3, 3] - ch.p_start, axis=1)
        if dist <= 0.9 * 0.9:
            assert reached.all()
            np.testing.assert_allclose(got, dist, atol=1e-9)
        else:
            assert not reached.any()
            assert np.all(got < dist) and np.all(got > 0.81)
        ends.append(got)
    # the reach grows with the target distance and stays short of full extension
    assert np.all(np.diff(np.array(ends), axis=0) > 0.0)
    _, _, reached, (_, _, E) = ch.solve(ch.p_start + d * 0.895, pole, soften=1.0)
    assert reached.all()


def test_two_bone_weight():
    ch = Chain(100)
    target = ch.p_start + _random_dirs(ch.n) * (0.7 * (ch.l0 + ch.l1))[:, None]
    pole = RNG.normal(size=(ch.n, 3))
    cs0, cm0, reached0, _ = ch.solve(target, pole, weight=0.0)
    assert np.array_equal(cs0, np.tile([0.0, 0.0, 0.0, 1.0], (ch.n, 1)))
    assert np.array_equal(cm0, np.tile([0.0, 0.0, 0.0, 1.0], (ch.n, 1)))
    assert not reached0.any()
    cs1, cm1, _, _ = ch.solve(target, pole)
    csh, cmh, reached_h, _ = ch.solve(target, pole, weight=0.5)
    assert not reached_h.any()
    a_full = quat.angle_between(cs1, quat.identity((ch.n,)))
    a_half = quat.angle_between(csh, quat.identity((ch.n,)))
    ok = a_full > 1e-3
    assert np.all(a_half[ok] < a_full[ok]) and np.all(a_half[ok] > 0.0)
    # per-item weights
    w = np.linspace(0.0, 1.0, ch.n)
    csw, _, reached_w, _ = ch.solve(target, pole, weight=w)
    np.testing.assert_allclose(csw[-1], cs1[-1], atol=1e-12)
    assert reached_w[-1] and not reached_w[:-1].any()


def test_two_bone_twist_turns_the_knee_about_the_target_line():
    ch = Chain(200)
    target = ch.p_start + _random_dirs(ch.n) * (0.7 * (ch.l0 + ch.l1))[:, None]
    pole = RNG.normal(size=(ch.n, 3))
    _, _, _, (_, M0, E0) = ch.solve(target, pole)
    _, _, _, (_, M1, E1) = ch.solve(target, pole, twist_angle=0.5)
    np.testing.assert_allclose(E1[:, :3, 3], target, atol=1e-9)
    line = target - ch.p_start
    k0 = _perp(M0[:, :3, 3] - ch.p_start, line)
    k1 = _perp(M1[:, :3, 3] - ch.p_start, line)
    cos = np.sum(k0 * k1, axis=1) / np.linalg.norm(k0, axis=1) / np.linalg.norm(k1, axis=1)
    np.testing.assert_allclose(cos, np.cos(0.5), atol=1e-9)


def test_two_bone_batched_over_characters_and_legs():
    ch = Chain(24)
    target = ch.p_start + _random_dirs(ch.n) * (0.6 * (ch.l0 + ch.l1))[:, None]
    pole = RNG.normal(size=(ch.n, 3))
    S, M, E = ch.fk()
    flat = two_bone_ik(S, M, E, target, pole, X)
    shaped = two_bone_ik(S.reshape(12, 2, 4, 4), M.reshape(12, 2, 4, 4), E.reshape(12, 2, 4, 4),
                         target.reshape(12, 2, 3), pole.reshape(12, 2, 3), X, soften=np.ones((12, 1)))
    for a, b in zip(flat, shaped):
        np.testing.assert_array_equal(a, b.reshape(a.shape))
    one = two_bone_ik(S[5], M[5], E[5], target[5], pole[5], X)
    for a, b in zip(flat, one):
        np.testing.assert_allclose(a[5], b, atol=1e-14)


def test_two_bone_scaled_joint_matrices():
    """Joint matrices carrying a (uniform) scale give the same corrections."""
    ch = Chain(50)
    target = ch.p_start + _random_dirs(ch.n) * (0.6 * (ch.l0 + ch.l1))[:, None]
    pole = RNG.normal(size=(ch.n, 3))
    S, M, E = ch.fk()
    sc = np.diag([2.0, 2.0, 2.0, 1.0])
    a = two_bone_ik(S, M, E, target, pole, X)
    b = two_bone_ik(S @ sc, M @ sc, E @ sc, target, pole, X)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, atol=1e-12)


# ---- job validity: one test per bad input ------------------------------------------------
def _good():
    ch = Chain(3)
    S, M, E = ch.fk()
    return dict(start_ms=S, mid_ms=M, end_ms=E, target_ms=ch.p_start + 0.3, pole_ms=np.tile([0.0, 0, 1], (3, 1)),
                mid_axis=np.tile(X, (3, 1)))


def _bad(**change):
    kw = _good()
    kw.update(change)
    return kw


def _nan_matrix():
    m = _good()["mid_ms"].copy()
    m[1, 0, 3] = np.nan
    return m


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(start_ms=np.zeros((3, 4))), "start_ms: expected shape"),
        (dict(mid_ms=np.zeros((3, 3, 3))), "mid_ms: expected shape"),
        (dict(end_ms="abc"), "end_ms: not a numeric array"),
        (dict(target_ms=np.zeros((3, 2))), "target_ms: expected shape"),
        (dict(pole_ms=np.zeros((3, 4))), "pole_ms: expected shape"),
        (dict(mid_axis=np.zeros(2)), "mid_axis: expected shape"),
        (dict(mid_ms=_nan_matrix()), "mid_ms: has non-finite"),
        (dict(target_ms=np.array([[0.0, np.inf, 0.0]] * 3)), "target_ms: has non-finite"),
        (dict(pole_ms=np.array([[np.nan, 0.0, 1.0]] * 3)), "pole_ms: has non-finite"),
        (dict(mid_axis=np.array([np.nan, 0.0, 0.0])), "mid_axis: has non-finite"),
        (dict(mid_axis=np.array([2.0, 0.0, 0.0])), "mid_axis: must be a unit vector"),
        (dict(mid_axis=np.zeros(3)), "mid_axis: must be a unit vector"),
        (dict(pole_ms=np.zeros((3, 3))), "zero-length pole"),
        (dict(target_ms=np.zeros((4, 3))), "do not broadcast"),
        (dict(weight=-0.1), "weight: must be within 0.0..1.0"),
        (dict(weight=1.5), "weight: must be within 0.0..1.0"),
        (dict(weight=np.nan), "weight: has non-finite"),
        (dict(soften=1.01), "soften: must be within 0.0..1.0"),
        (dict(soften=-1.0), "soften: must be within 0.0..1.0"),
        (dict(twist_angle=np.inf), "twist_angle: has non-finite"),
    ],
)
def test_two_bone_rejects(change, message):
    with pytest.raises(JobError, match=message):
        two_bone_ik(**_bad(**change))


def test_two_bone_rejects_zero_length_bones():
    kw = _good()
    kw["mid_ms"] = kw["mid_ms"].copy()
    kw["mid_ms"][:, :3, 3] = kw["start_ms"][:, :3, 3]
    with pytest.raises(JobError, match="zero-length bone"):
        two_bone_ik(**kw)
    kw = _good()
    kw["end_ms"] = kw["end_ms"].copy()
    kw["end_ms"][:, :3, 3] = kw["mid_ms"][:, :3, 3]
    with pytest.raises(JobError, match="zero-length bone"):
        two_bone_ik(**kw)


def test_two_bone_rejects_degenerate_joint_matrix():
    kw = _good()
    kw["start_ms"] = kw["start_ms"].copy()
    kw["start_ms"][0, :3, 1] = 0.0
    with pytest.raises(JobError, match="start_ms: degenerate"):
        two_bone_ik(**kw)


# ---- aim IK -----------------------------------------------------------------------------
FWD = np.array([0.0, 0.0, 1.0])
UP = np.array([0.0, 1.0, 0.0])


def test_aim_points_forward_at_target_and_up_toward_pole():
    n = 2000
    q = quat.normalize(RNG.normal(size=(n, 4)))
    p = RNG.normal(size=(n, 3))
    J = _mat(q, p)
    target = p + RNG.normal(size=(n, 3)) * 2.0
    pole = RNG.normal(size=(n, 3))
    c, reached = aim_ik(J, target, FWD, UP, pole)
    assert reached.all()
    q2 = quat.mul(q, c)
    d = (target - p) / np.linalg.norm(target - p, axis=1, keepdims=True)
    np.testing.assert_allclose(np.sum(quat.rotate(q2, FWD) * d, axis=1), 1.0, atol=1e-9)
    up = quat.rotate(q2, UP)
    hint = _perp(pole, d)
    cos = np.sum(_perp(up, d) * hint, axis=1) / np.linalg.norm(_perp(up, d), axis=1) / np.linalg.norm(hint, axis=1)
    assert cos.min() > 1.0 - 1e-9


def test_aim_with_offset_aims_from_the_offset():
    n = 500
    q = quat.normalize(RNG.normal(size=(n, 4)))
    p = RNG.normal(size=(n, 3))
    J = _mat(q, p)
    target = p + _random_dirs(n) * RNG.uniform(0.5, 3.0, (n, 1))
    offset = np.array([0.1, 0.05, 0.2])
    c, reached = aim_ik(J, target, FWD, UP, UP, offset=offset)
    assert reached.all()
    q2 = quat.mul(q, c)
    origin = p + quat.rotate(q2, offset)
    d = (target - origin) / np.linalg.norm(target - origin, axis=1, keepdims=True)
    np.testing.assert_allclose(np.sum(quat.rotate(q2, FWD) * d, axis=1), 1.0, atol=1e-9)


def test_aim_target_inside_the_offset_is_not_reached():
    J = np.eye(4)
    c, reached = aim_ik(J, [0.0, 0.0, 0.05], FWD, UP, UP, offset=[0.2, 0.0, 0.0])
    assert not reached
    np.testing.assert_array_equal(c, [0.0, 0.0, 0.0, 1.0])


def test_aim_weight_zero_is_identity():
    c, _ = aim_ik(np.eye(4), [1.0, 2.0, 3.0], FWD, UP, UP, weight=0.0)
    np.testing.assert_array_equal(c, [0.0, 0.0, 0.0, 1.0])


@pytest.mark.parametrize(
    "kw, message",
    [
        (dict(joint_ms=np.eye(3)), "joint_ms: expected shape"),
        (dict(target_ms=[np.nan, 0.0, 0.0]), "target_ms: has non-finite"),
        (dict(forward=[0.0, 0.0, 2.0]), "forward: must be a unit vector"),
        (dict(up=[0.0, 0.5, 0.0]), "up: must be a unit vector"),
        (dict(pole_ms=[0.0, 0.0, 0.0]), "zero-length pole"),
        (dict(offset=[0.0, 0.0]), "offset: expected shape"),
        (dict(weight=2.0), "weight: must be within"),
        (dict(twist_angle=np.nan), "twist_angle: has non-finite"),
        (dict(target_ms=np.zeros((2, 3)), pole_ms=np.ones((3, 3))), "do not broadcast"),
    ],
)
def test_aim_rejects(kw, message):
    args = dict(joint_ms=np.eye(4), target_ms=[0.0, 0.0, 1.0], forward=FWD, up=UP, pole_ms=UP)
    args.update(kw)
    with pytest.raises(JobError, match=message):
        aim_ik(**args)
