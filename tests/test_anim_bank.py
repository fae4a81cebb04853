"""The clip bank: reproduces the exact sampler; each interpolation mode against analytic values."""

from __future__ import annotations

import numpy as np
import pytest

from anima_app.anim import synthetic
from anima_app.anim.bank import ClipBank, nlerp_slerp_error
from anima_app.anim.clip import Clip, CurveTrack, Track, sample_clip, sample_curve
from anima_app.anim.skeleton import Skeleton
from anima_app.mathx import quat

rng = np.random.default_rng(3)


@pytest.fixture(scope="module")
def humanoid():
    sk = synthetic.humanoid_skeleton()
    clips = synthetic.player_clips(sk)
    return sk, clips, ClipBank.build(clips, sk)


def tiny_skeleton() -> Skeleton:
    return Skeleton(
        ("root", "a"),
        np.array([-1, 0]),
        np.array([[0, 0, 0], [0, 1, 0.0]]),
        np.array([[0, 0, 0, 1.0]] * 2),
        np.ones((2, 3)),
    )


def one_track_bank(track: Track, frame_rate=1.0, curves=()):
    sk = tiny_skeleton()
    clip = Clip("c", (track,), tuple(curves), frame_rate=frame_rate)
    return sk, clip, ClipBank.build([clip], sk)


def test_bank_reproduces_exact_sampler(humanoid):
    sk, clips, bank = humanoid
    assert bank.exact.all()
    for ci, c in enumerate(clips):
        t = np.concatenate(
            [
                rng.uniform(c.start, c.duration, 200),
                [c.start, c.duration],
                c.start + np.arange(6) / synthetic.FPS,
                [c.duration - 1e-9],
            ]
        )
        ex = sample_clip(c, sk, t)
        pose, cv = bank.sample_time(ci, t)
        assert np.abs(pose.translations - ex.translations).max() < 1e-12
        assert np.abs(pose.scales - ex.scales).max() < 1e-12
        assert np.abs(quat.align_to(pose.rotations, ex.rotations) - ex.rotations).max() < 1e-12
        for k, name in enumerate(bank.curve_names):
            ct = c.curve(name)
            if ct is not None:
                assert np.abs(sample_curve(ct, t) - cv[:, k]).max() < 1e-12
            else:
                assert np.all(cv[:, k] == 0.0)  # clips without the curve contribute 0


def test_bank_samples_only_varying_channels(humanoid):
    sk, clips, bank = humanoid
    # the synthetic clips key every translation but only the hips' varies; no scale varies
    assert list(bank.trans_joints) == [0]
    assert bank.scale_joints.size == 0
    assert bank.n_cols == 4 * bank.rot_joints.size + 3 + len(bank.curve_names)
    assert np.array_equal(bank.fixed[1:, 0:3], sk.rest_translations[1:])
    assert np.all(bank.fixed[:, 7:10] == 1.0)


def test_step_analytic():
    tr = Track(
        1, "translation", "STEP", np.array([0.0, 1.0, 2.0]), np.array([[0, 0, 0], [1, 2, 3], [4, 5, 6.0]])
    )
    _, _, bank = one_track_bank(tr)
    pose, _ = bank.sample_time(0, [0.0, 0.5, 0.999, 1.0, 1.5, 1.999, 2.0])
    want = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0], [1, 2, 3], [1, 2, 3], [1, 2, 3], [4, 5, 6.0]])
    assert np.array_equal(pose.translations[:, 1], want)


def test_linear_translation_analytic():
    tr = Track(
        1, "translation", "LINEAR", np.array([0.0, 1.0, 2.0]), np.array([[0, 0, 0], [2, -2, 1], [1, 0, 1.0]])
    )
    _, _, bank = one_track_bank(tr)
    t = np.array([0.25, 0.5, 1.0, 1.5, 1.75])
    pose, _ = bank.sample_time(0, t)
    want = np.array([[0.5, -0.5, 0.25], [1, -1, 0.5], [2, -2, 1], [1.5, -1, 1], [1.25, -0.5, 1.0]])
    assert np.allclose(pose.translations[:, 1], want, atol=1e-14, rtol=0)


@pytest.mark.parametrize("deg", [10.0, 40.0, 90.0])
def test_linear_rotation_is_nlerp_between_keys(deg):
    th = np.radians(deg)
    keys = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.array([0.0, th, 2 * th]))
    tr = Track(1, "rotation", "LINEAR", np.array([0.0, 1.0, 2.0]), keys)
    _, _, bank = one_track_bank(tr)
    s = np.linspace(0.0, 1.0, 41)
    pose, _ = bank.sample_time(0, s)
    got = 2.0 * np.arctan2(pose.rotations[:, 1, 1], pose.rotations[:, 1, 3])
    nlerp = 2.0 * np.arctan2(s * np.sin(th / 2), (1 - s) + s * np.cos(th / 2))  # analytic nlerp angle
    assert np.allclose(got, nlerp, atol=1e-13)
    # exact at the keys, and within the documented bound of slerp in between
    assert np.allclose(got[[0, -1]], [0.0, th], atol=1e-14)
    assert np.abs(got - s * th).max() <= float(nlerp_slerp_error(th)) + 1e-12
    assert bank.linear_rotation_error == pytest.approx(float(nlerp_slerp_error(th)), rel=1e-6)


def test_nlerp_slerp_error_figures():
    # the numbers quoted in bank.py's docstring and docs/animator-format.md
    got = np.degrees(nlerp_slerp_error(np.radians([10.0, 20.0, 45.0, 90.0])))
    assert np.allclose(got, [0.0012, 0.0098, 0.112, 0.919], rtol=0.02)


def test_cubic_translation_analytic():
    # v0 = 0, v1 = 1 with zero tangents: the Hermite segment is smoothstep 3s^2 - 2s^3
    z = np.zeros((2, 3))
    tr = Track(
        1, "translation", "CUBICSPLINE", np.array([0.0, 2.0]), np.array([[0, 0, 0], [1, 2, 4.0]]), z, z
    )
    _, _, bank = one_track_bank(tr, frame_rate=0.5)
    s = np.linspace(0, 1, 11)
    pose, _ = bank.sample_time(0, 2.0 * s)
    h = 3 * s**2 - 2 * s**3
    assert np.allclose(pose.translations[:, 1], h[:, None] * [1, 2, 4.0], atol=1e-14, rtol=0)


def test_cubic_with_tangents_analytic():
    # p(t) = t^3 on [0, 1]: values 0, 1; tangents (per second) 0 and 3
    tr = Track(
        1,
        "translation",
        "CUBICSPLINE",
        np.array([0.0, 1.0]),
        np.array([[0, 0, 0], [1, 1, 1.0]]),
        np.array([[0, 0, 0], [3, 3, 3.0]]),
        np.array([[0, 0, 0], [3, 3, 3.0]]),
    )
    cv = CurveTrack(
        "w",
        "CUBICSPLINE",
        np.array([0.0, 1.0]),
        np.array([0.0, 1.0]),
        np.array([0.0, 3.0]),
        np.array([0.0, 3.0]),
    )
    _, _, bank = one_track_bank(tr, curves=[cv])
    t = np.linspace(0, 1, 9)
    pose, curves = bank.sample_time(0, t)
    assert np.allclose(pose.translations[:, 1, 0], t**3, atol=1e-14)
    assert np.allclose(curves[:, 0], t**3, atol=1e-14)


def test_cubic_rotation_matches_exact():
    K = 7
    t = np.arange(K) / 10.0
    v = quat.normalize(rng.normal(size=(K, 4)))
    tan = rng.normal(size=(K, 4)) * 0.5
    tr = Track(1, "rotation", "CUBICSPLINE", t, v, tan, -tan)
    sk, clip, bank = one_track_bank(tr, frame_rate=10.0)
    ts = np.linspace(0, t[-1], 97)
    ex = sample_clip(clip, sk, ts)
    got, _ = bank.sample_time(0, ts)
    assert np.abs(quat.align_to(got.rotations, ex.rotations) - ex.rotations).max() < 1e-12


def test_nonuniform_keys_are_approximated_closely():
    t = np.array([0.0, 0.3, 0.35, 1.0])
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 1.0]])
    tr = Track(1, "translation", "LINEAR", t, v)
    sk, clip, bank = one_track_bank(tr, frame_rate=None)
    # 0.05 spacing divides 1.0: the bank finds that grid and is exact
    assert bank.exact[0]
    tr2 = Track(1, "translation", "LINEAR", np.array([0.0, 0.31, 1.0]), v[[0, 1, 3]])
    sk, clip2, bank2 = one_track_bank(tr2, frame_rate=None)
    assert not bank2.exact[0]
    ts = np.linspace(0, 1, 501)
    err = np.abs(bank2.sample_time(0, ts)[0].translations - sample_clip(clip2, sk, ts).translations).max()
    # a kink off the grid is rounded within the grid interval that crosses it
    m0 = (v[1] - v[0]) / 0.31
    m1 = (v[3] - v[1]) / 0.69
    bound = 0.25 * np.abs(m1 - m0).max() * bank2.key_dt[0]
    assert bank2.key_dt[0] == pytest.approx(1.0 / 60.0)
    assert 0.0 < err < bound


def test_clip_order_and_rows(humanoid):
    sk, clips, bank = humanoid
    assert bank.names == tuple(c.name for c in clips)
    assert bank.row_offset[0] == 0
    assert np.array_equal(bank.row_offset[1:], np.cumsum(bank.n_rows)[:-1])
    assert bank.coef.shape[0] == int(bank.n_rows.sum())
    walk = bank.index("Walk")
    assert bank.n_rows[walk] == 31 and bank.cyclic[walk] and bank.nominal_speed[walk] == synthetic.WALK_SPEED
    with pytest.raises(KeyError, match="no clip named"):
        bank.index("Moonwalk")
