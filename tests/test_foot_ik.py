"""Foot IK on the cowboy in the test scene (issue 7): grounding at the ledge and across the
boxes, FK at weight 0, a long walk without NaN or overextension, knees apart in Idle, and
the benchmark's gap metric on known cases."""

from __future__ import annotations

import numpy as np
import pytest
from footik_support import cowboy, foot_pitch, placement, pose_at, settings, sole_gaps, solver, world

from anima_app.anim.foot_ik import FootIK
from anima_app.anim.grounding import ground_under, sole_gap, stance_slides
from anima_app.errors import JobError


def _duration(clip):
    return cowboy()[0].clip(clip).duration


def _stand(method, W, clip="StandingStill", frames=30, t0=0.0, **beyond):
    ik = solver(method, **beyond)
    for i in range(frames):
        pose, mm, cv = pose_at(clip, [t0 + i / 60])
        ik.solve(mm, pose, W[None], cv, None, 1 / 60)
    return mm, ik


def test_ledge_edge_no_foot_hangs():
    """Standing along the ledge's edge, one foot over the 30 cm drop (thesis fig. 4.5)."""
    W = placement(-12.0, 0.3, 10.0, 0.0)
    mm, _ = _stand("none", W)
    fk = sole_gaps(mm, W[None])[0]
    assert fk.max() > 0.25  # FK: one foot hangs in the air
    for method in ("thesis", "full"):
        mm, ik = _stand(method, W)
        gaps = sole_gaps(mm, W[None])[0]
        assert np.all(gaps <= 0.02), (method, gaps)
        assert np.all(gaps >= -0.01), (method, gaps)
        assert ik.hips_offset[0] == pytest.approx(-0.3, abs=0.02)  # the body drops with the lower foot


def test_across_two_boxes_the_foot_follows_both_surfaces():
    """Facing across the seam of the 20 cm and 12 cm crates (thesis fig. 7.8): the forward
    foot's heel part rests on the tall crate and its toes on the short one."""
    W = placement(5.95, 0.2, 0.0, np.pi / 2)
    _, rig, sole = cowboy()

    def parts(mm):
        pts = sole.world_points(mm, W[None])[0, 1]  # right foot (the forward one)
        g = ground_under(world(), pts)
        on_tall, on_short = g > 0.15, g < 0.15
        return sole_gap(pts[on_tall], g[on_tall]), sole_gap(pts[on_short], g[on_short])

    mm, _ = _stand("none", W)
    tall, short = parts(mm)
    assert abs(tall) < 0.005 and short > 0.06  # FK: flat on the tall crate, the toes in the air
    assert abs(foot_pitch(mm, W[None])[0, 1]) < np.radians(2)
    mm, _ = _stand("full", W)
    tall, short = parts(mm)
    assert abs(tall) <= 0.015 and abs(short) <= 0.015, (tall, short)
    pitch = foot_pitch(mm, W[None])[0, 1]
    expected = -np.arctan2(0.08, 0.16)  # 8 cm down over the part of the foot past the seam
    assert abs(pitch - expected) < np.radians(8), np.degrees([pitch, expected])


def test_weight_zero_is_fk_exactly():
    W = placement(-14.3, 1.53, -15.0, np.pi / 2)
    for method in ("raycast", "thesis", "full"):
        ik = solver(method, n=2)
        pose, mm, cv = pose_at("Walk", [0.1, 0.4])
        mm0, pose0 = mm.copy(), pose.copy()
        ik.solve(mm, pose, np.stack([W, W]), cv, None, 1 / 60, weight=[0.0, 0.0])
        assert np.array_equal(mm, mm0) and np.array_equal(pose.rotations, pose0.rotations)
        assert np.array_equal(pose.translations, pose0.translations)
        # one of two at weight 0: that one is FK exactly, the other is solved
        ik.solve(mm, pose, np.stack([placement(-16.5, 0.0, -15.0, np.pi / 2), W]), cv, None, 1 / 60,
                 weight=[1.0, 0.0])
        assert np.array_equal(mm[1], mm0[1]) and np.array_equal(pose.rotations[1], pose0.rotations[1])
        assert not np.array_equal(mm[0], mm0[0])


def test_long_walk_no_nan_no_overextension():
    """10 000 character-frames: 40 characters walking 250 frames each over stairs, crates,
    obstacles, ramps and the uneven patch, the body following the ground under the root
    (with the pops a controller has); no NaN, no leg longer than its bones."""
    _, rig, _ = cowboy()
    n, T = 40, 250
    ik = solver("full", n=n)
    rng = np.random.default_rng(7)
    starts = np.array([(-21.0, -15.0), (-8.0, -17.5), (-21.0, 0.0), (10.0, 7.0), (0.0, -15.0), (3.5, -1.5),
                       (-18.0, 10.0), (-7.5, 7.0), (-7.5, 11.5), (-7.5, 16.0)] * 4)
    heading = np.array([np.pi / 2, np.pi / 2, np.pi / 2, np.pi / 4, np.pi / 2, np.pi / 2, np.pi / 2, np.pi / 2,
                        np.pi / 2, np.pi / 2] * 4) + rng.uniform(-0.3, 0.3, n)
    w = world()
    leg = rig.bone_lengths.sum(axis=1)
    cycle = 120
    pose_c, mm_c, cv_c = pose_at("Walk", np.arange(cycle) / cycle * _duration("Walk"))
    phase = rng.integers(0, cycle, n)
    for f in range(T):
        k = (phase + 2 * f) % cycle
        pose = pose_c.__class__(pose_c.translations[k], pose_c.rotations[k], pose_c.scales[k])
        mm, cv = mm_c[k], cv_c[k]
        d = 1.3 * f / 60.0
        x = starts[:, 0] + np.sin(heading) * d
        z = starts[:, 1] + np.cos(heading) * d
        y = np.array([w.ground_height(float(a), float(b)) or 0.0 for a, b in zip(x, z)])
        W = np.stack([placement(a, b, c, h) for a, b, c, h in zip(x, y, z, heading)])
        ik.solve(mm, pose, W, cv, rng.normal(0, 0.01, n), 1 / 60)
        assert np.all(np.isfinite(mm)) and np.all(np.isfinite(pose.rotations)), f
        hip = mm[:, rig.upper][..., :3, 3]
        ank = mm[:, rig.foot][..., :3, 3]
        assert np.all(np.linalg.norm(ank - hip, axis=-1) <= leg * (1 + 1e-6)), f
        q = pose.rotations
        assert np.allclose(np.sum(q * q, axis=-1), 1.0, atol=1e-6)


@pytest.mark.parametrize("where", ["flat", "uneven"])
def test_knees_stay_apart_in_idle(where):
    """Thesis: with IK on in idle the knees bent toward each other. Ours keep the FK's
    distance between the knees (knee hints), on flat and on uneven ground."""
    _, rig, _ = cowboy()
    W = placement(0.0, 0.0, 2.0) if where == "flat" else placement(13.6, 0.0, 10.4, 0.7)
    if where == "uneven":
        W[1, 3] = world().ground_height(13.6, 10.4)
    times = np.linspace(0.0, 4.0, 120)
    pose, mm_fk, cv = pose_at("Idle", times)
    fk = np.linalg.norm(mm_fk[:, rig.lower[0], :3, 3] - mm_fk[:, rig.lower[1], :3, 3], axis=-1)
    ik = solver("full")
    dist = []
    for i in range(len(times)):
        p = pose.__class__(pose.translations[i:i + 1].copy(), pose.rotations[i:i + 1].copy(),
                           pose.scales[i:i + 1].copy())
        mm = mm_fk[i:i + 1].copy()
        ik.solve(mm, p, W[None], cv[i:i + 1], None, 1 / 30)
        dist.append(np.linalg.norm(mm[0, rig.lower[0], :3, 3] - mm[0, rig.lower[1], :3, 3]))
    dist = np.array(dist)
    assert dist.min() >= 0.95 * fk.min(), (dist.min(), fk.min())
    assert dist.min() > 0.15  # about the hips' width: no knock knees


def test_gap_metric_on_known_cases():
    w = world()
    # flat sand at y = 0; the 20 cm crate's top at y = 0.2 spans x 4.8..6.0, z -0.6..0.6
    sole = np.array([[[0.0, 0.03, 2.0], [0.1, 0.05, 2.0], [0.2, 0.08, 2.0]],  # floats 3 cm
                     [[0.0, -0.02, 2.0], [0.1, 0.01, 2.0], [0.2, 0.0, 2.0]],  # 2 cm in
                     [[5.9, 0.205, 0.0], [6.05, 0.205, 0.0], [6.1, 0.15, 0.0]]])  # over the seam
    g = ground_under(w, sole)
    assert np.allclose(g[:2], 0.0, atol=1e-5)
    assert g[2] == pytest.approx([0.2, 0.12, 0.12], abs=1e-5)
    gaps = sole_gap(sole, g)
    assert gaps == pytest.approx([0.03, -0.02, 0.005], abs=1e-5)
    assert np.isnan(sole_gap(np.array([[0.0, 0.0, 0.0]]), np.array([np.nan])))
    with pytest.raises(JobError):
        sole_gap(sole, g[:, :2])
    # slides: a stance of 5 frames drifting 1 cm along x then back, a swing, a still stance
    xz = np.array([[0, 0], [0.005, 0], [0.01, 0], [0.005, 0], [0, 0], [0.3, 0], [0.6, 0], [0.6, 0], [0.6, 0]])
    st = np.array([1, 1, 1, 1, 1, 0, 1, 1, 1], dtype=bool)
    assert stance_slides(xz, st) == pytest.approx([0.01, 0.0])


def test_bad_inputs_are_rejected():
    _, rig, _ = cowboy()
    with pytest.raises(JobError, match="method"):
        FootIK(rig, world(), settings("full"), method="bogus")
    ik = solver("full")
    pose, mm, cv = pose_at("Walk", [0.0, 0.1])
    with pytest.raises(JobError, match="characters"):
        ik.solve(mm, pose, np.stack([np.eye(4)] * 2), cv)
    pose, mm, cv = pose_at("Walk", [0.0])
    with pytest.raises(JobError, match="dt"):
        ik.solve(mm, pose, np.eye(4)[None], cv, None, 0.0)
    # NaN curves are taken as 0 (planted), never a NaN pose
    ik.solve(mm, pose, placement(0, 0, 2)[None], np.full((1, 2), np.nan), None, 1 / 60)
    assert np.all(np.isfinite(mm))
