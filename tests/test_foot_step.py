"""Turn steps of the foot IK (beyond/turnSteps, anim/foot_step.py) and the stance lock's roll:
turning on the spot, each planted foot stays within 1 cm while it is planted and the feet
step, one at a time; with the switch off the old behaviour (the held foot gives way only at
maxLockDistance) comes back; the helpers on their own."""

from __future__ import annotations

import math

import numpy as np
import pytest
from footik_support import cowboy, placement, pose_at, solver

from anima_app.anim.foot_step import heading_offset, heading_turn, step_arc, step_starts, step_urge, yaw_rotations
from anima_app.anim.grounding import ground_under, sole_gap, stance_slides
from anima_app.errors import SettingsError

PLAZA = (0.0, 0.0, 2.0)  # flat ground of the test scene


def _turn(n_chars=1, rate_deg=(90.0,), seconds=3.0, settle=0.5, **beyond):
    """Characters standing on the plaza (StandingStill) turning on the spot at rate_deg per
    second each, for seconds, then standing still for settle seconds. Per frame: sole
    centres (T, N, 2, 2), planted flags (T, N, 2), stepping (T, N, 2), locked (T, N, 2),
    in a turn step (T, N, 2), the ankle goal's distance from the animated ankle (T, N, 2),
    and the last frame's goals and animated ankles."""
    _, rig, sole = cowboy()
    ik = solver("full", n=n_chars, **beyond)
    rates = np.radians(np.broadcast_to(np.asarray(rate_deg, dtype=np.float64), (n_chars,)))
    T = int((seconds + settle) * 60)
    out = {k: [] for k in ("centre", "planted", "stepping", "locked", "turn", "gap", "off")}
    for i in range(T):
        t = min(i, int(seconds * 60)) / 60.0
        W = np.stack([placement(PLAZA[0] + 2.0 * k, PLAZA[1], PLAZA[2], rates[k] * t) for k in range(n_chars)])
        pose, mm, cv = pose_at("StandingStill", [i / 60.0])
        pose = type(pose)(*(np.repeat(x, n_chars, axis=0) for x in (pose.translations, pose.rotations, pose.scales)))
        mm = np.repeat(mm, n_chars, axis=0)
        cv = np.repeat(cv, n_chars, axis=0)
        fk = np.einsum("nij,nkj->nki", W[:, :3, :3], mm[:, rig.foot][..., :3, 3]) + W[:, None, :3, 3]  # animated ankles
        ik.solve(mm, pose, W, cv, None, 1 / 60)
        pts = sole.world_points(mm, W)  # (N, 2, P, 3)
        gap = sole_gap(pts, ground_under(ik.world, pts))
        locked = ik.locked.reshape(n_chars, 2)
        out["centre"].append(pts.mean(axis=2)[..., [0, 2]])
        out["gap"].append(gap)
        out["planted"].append(locked & ~ik.stepping & (np.abs(gap) <= 0.02))
        out["stepping"].append(ik.stepping.copy())
        out["locked"].append(locked.copy())
        out["turn"].append((ik.turn_step.reshape(n_chars, 2) & ik.stepping).copy())
        out["off"].append(np.hypot(*(ik.goal_ws - fk)[..., [0, 2]].transpose(2, 0, 1)))  # goal from FK (N, 2)
    res = {k: np.array(v) for k, v in out.items()}
    res["goal"] = ik.goal_ws.copy()
    res["ankle_fk"] = fk
    return res, ik


def _step_count(flags):
    """Rising edges of a (T,) bool series."""
    f = np.asarray(flags, dtype=bool)
    return int(np.count_nonzero(f[1:] & ~f[:-1]) + (1 if len(f) and f[0] else 0))


def test_turning_on_the_spot_planted_feet_stay_and_the_feet_step():
    r, ik = _turn(rate_deg=(90.0,))  # half a turn in 2 s, then 1 s more to 270 degrees, then stand
    for k in range(2):
        slides = stance_slides(r["centre"][:, 0, k], r["planted"][:, 0, k])
        assert len(slides) >= 3, (k, slides)  # the foot was planted again and again
        assert slides.max() <= 0.01, (k, slides)  # each time it stayed within 1 cm
        assert _step_count(r["turn"][:, 0, k]) >= 3, k  # and it stepped
    # one foot in the air at a time: never both stepping, always one foot locked
    assert not np.any(r["stepping"][:, 0].all(axis=1))
    assert np.all(r["locked"][1:, 0].any(axis=1))  # (from the second frame: nothing locks at the first)
    # the steps lift the foot (a few cm), the planted foot is on the ground
    lifted = r["gap"][:, 0][r["stepping"][:, 0]]
    assert lifted.max() > 0.02
    assert np.all(np.abs(r["gap"][:, 0][r["planted"][:, 0]]) <= 0.02)
    # standing again, the feet are back where the animation has them (within a step)
    d = np.hypot(*(r["goal"][0, :, [0, 2]] - r["ankle_fk"][0, :, [0, 2]]))
    assert np.all(d < ik.settings[0].beyond["stepDistance"]), d


def test_turn_steps_off_is_the_old_behaviour():
    """Without turn steps a held foot follows the animation's heading (it turns on the spot
    with the body) and gives way only at maxLockDistance: the feet stay where they are while
    the body turns away over them, and then blend back without a step."""
    on, _ = _turn(rate_deg=(90.0,))
    r, ik = _turn(rate_deg=(90.0,), turnSteps=False)
    assert not r["turn"].any()
    assert r["off"][:, 0].max() > 0.15  # the held foot left far behind by the animated one
    assert r["off"][:, 0].max() <= ik.settings[0].beyond["maxLockDistance"] + 0.1  # ... until it let go there
    assert on["off"][:, 0].max() < 0.15  # with turn steps: never farther than about a step
    n_off = sum(len(stance_slides(r["centre"][:, 0, k], r["planted"][:, 0, k])) for k in range(2))
    n_on = sum(len(stance_slides(on["centre"][:, 0, k], on["planted"][:, 0, k])) for k in range(2))
    assert n_on > n_off  # more, shorter stances: the steps


def _apart(r, rate_deg, seconds):
    """Per frame, how far the left sole's centre is to the left of the right one's, across the
    character (negative: the legs are crossed)."""
    t = np.minimum(np.arange(len(r["centre"])), int(seconds * 60)) / 60.0
    yaw = np.radians(rate_deg) * t
    left = np.stack([np.cos(yaw), -np.sin(yaw)], axis=1)  # the character's +X (its left), world x, z
    c = r["centre"][:, 0]
    return np.einsum("ti,ti->t", c[:, 0] - c[:, 1], left)


def test_turning_fast_the_legs_do_not_cross():
    """Half a turn a second: with turn steps the feet stay apart across the body (about 0.27 m
    standing); without, the held feet end up crossed (the left one on the right)."""
    on, _ = _turn(rate_deg=(180.0,), seconds=2.0)
    off, _ = _turn(rate_deg=(180.0,), seconds=2.0, turnSteps=False)
    assert _apart(on, 180.0, 2.0).min() > 0.15
    assert _apart(off, 180.0, 2.0).min() < 0.0


def test_turn_steps_per_character():
    """Batched: of two characters, the one that turns steps; the one standing still does not
    (and its planted feet do not move)."""
    r, _ = _turn(n_chars=2, rate_deg=(90.0, 0.0), seconds=2.0, settle=0.2)
    assert r["turn"][:, 0].any()
    assert not r["turn"][:, 1].any()
    assert r["locked"][10:, 1].all()
    c = r["centre"][10:, 1]
    assert np.max(np.hypot(*(c - c[0]).transpose(2, 0, 1))) < 1e-3


def test_stepping_settings_are_checked():
    ik = solver("full")
    s = ik.settings[0]
    for key, bad in (("stepDistance", 0.0), ("stepAngle", 0.5), ("stepTime", 2.0), ("stepHeight", -0.1)):
        with pytest.raises(SettingsError, match=key):
            s.set(f"/beyond/{key}", bad)
    with pytest.raises(SettingsError, match="turnSteps"):
        s.set("/beyond/turnSteps", 1)


def test_heading_offset_and_yaw_rotations_agree():
    rng = np.random.default_rng(3)
    y, y0 = rng.uniform(-math.pi, math.pi, 50), rng.uniform(-math.pi, math.pi, 50)
    h = np.stack([np.sin(y), np.cos(y)], axis=1)
    g = np.stack([np.sin(y0), np.cos(y0)], axis=1)
    psi = heading_offset(h[:, 0], h[:, 1], g)
    assert np.all(np.abs(psi) <= math.pi + 1e-12)
    h3 = np.stack([h[:, 0], np.zeros(50), h[:, 1]], axis=1)
    turned = np.einsum("fij,fj->fi", yaw_rotations(np.cos(psi), np.sin(psi)), h3)
    np.testing.assert_allclose(turned[:, [0, 2]], g, atol=1e-12)
    np.testing.assert_allclose(turned[:, 1], 0.0, atol=1e-12)
    mask = np.arange(50) % 3 != 0
    c, s = heading_turn(h[:, 0], h[:, 1], g, mask)
    np.testing.assert_allclose(np.arctan2(s, c)[mask], psi[mask], atol=1e-12)
    assert np.all(c[~mask] == 1.0) and np.all(s[~mask] == 0.0)


def test_step_starts_one_foot_at_a_time():
    stay = np.array([True, True, True, True, True, False, True, True, False, False])
    urge = np.array([1.5, 1.2, 1.1, 1.1, 2.0, 0.0, 0.5, 3.0, 2.0, 2.0])
    go = step_starts(stay, urge)
    # the larger urge goes; a tie: the left; the other foot in the air: none; below 1: none
    np.testing.assert_array_equal(go, [True, False, True, False, False, False, False, True, False, False])
    assert step_urge(np.array([0.04]), np.array([-0.5]), 0.08, 0.25)[0] == pytest.approx(2.0)
    np.testing.assert_allclose(step_arc(np.array([0.0, 0.5, 1.0]), 0.05), [0.0, 0.05, 0.0])
