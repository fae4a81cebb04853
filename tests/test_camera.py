"""The cameras' maths, driven by input scripts: look angles and the pitch clamp, the orbit's
pull-in where the stairs come between it and the character and its easing back out, F1's
cycle, what each view's camera looks at, interpolation between steps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anima_app.errors import SettingsError
from anima_app.game.camera import (
    FIRST_PERSON,
    FOOT_VIEW,
    THIRD_PERSON,
    CameraMode,
    CameraPose,
    CameraSettings,
    look_direction,
)
from anima_app.game.session import GameSession
from tests.scripting import Script

CAM = CameraSettings()


def segment_clear(world, a, b, radius: float) -> bool:
    """Nothing within ``radius`` of the segment a -> b (a ball cast along it)."""
    import rapier3d as rp

    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    L = float(np.linalg.norm(d))
    hit = world.query_pipeline.cast_shape(
        (tuple(a), (0.0, 0.0, 0.0, 1.0)), tuple(d / L), rp.SharedShape.ball(radius),
        rp.ShapeCastOptions(max_time_of_impact=L), None)
    return hit is None


def test_settings_ranges():
    with pytest.raises(SettingsError) as e:
        CameraSettings(distance=0.1)
    assert e.value.where == "distance"
    with pytest.raises(SettingsError, match="min_distance"):
        CameraSettings(distance=2.0, min_distance=3.0)
    with pytest.raises(SettingsError, match="start_pitch_deg"):
        CameraSettings(pitch_limit_deg=30, start_pitch_deg=-40)
    with pytest.raises(SettingsError, match="invert_y"):
        CameraSettings(invert_y=1)
    assert CameraSettings.from_dict({"distance": 4}).distance == 4
    with pytest.raises(SettingsError, match="cam.json: at /camera/fov_deg"):
        CameraSettings.from_dict({"fov_deg": 500}, file="cam.json", where="/camera")


def test_mouse_turns_the_look_and_pitch_is_clamped(scene, world):
    s = GameSession(scene, world=world, spawn=((0.0, 0.0, 3.0), 0.0))
    s.run(Script().turn(1, 30.0).pitch(2, 20.0).build(), 5)
    assert s.camera.yaw == pytest.approx(math.radians(30.0))
    assert s.camera.pitch == pytest.approx(math.radians(CAM.start_pitch_deg + 20.0))
    s.run(Script().pitch(5, 500.0).build(), 5)
    assert s.camera.pitch == pytest.approx(math.radians(80.0))
    s.run(Script().pitch(10, -1000.0).build(), 5)
    assert s.camera.pitch == pytest.approx(math.radians(-80.0))
    # the orbit camera sits behind the look direction, looking at the pivot
    pose = s.camera_pose()
    assert pose.mode == THIRD_PERSON
    pivot = s.player_position + (0, CAM.pivot_height, 0)
    assert np.allclose(pose.target, pivot, atol=0.05)
    assert np.allclose(pose.forward, look_direction(s.camera.yaw, s.camera.pitch), atol=1e-6)


def test_orbit_pulls_in_at_the_stairs_and_eases_back_out(scene, world):
    """Standing north of the straight staircase, looking north and a little up: the camera
    behind would be inside the stairs. It pulls in at once, never has the stairs between
    it and the pivot, and once the character walks away it eases back to its distance."""
    script = Script().pitch(1, 22.0).hold("W", 40, 160)
    s = GameSession(scene, world=world, spawn=((-14.3, 0.0, -13.2), 0.0))
    dist, blocked = [], []
    inputs = script.build()
    for _ in range(280):
        s.step(inputs.state(s.steps))
        pose = s.camera_pose()
        pivot = s.player_position + (0, CAM.pivot_height, 0)
        dist.append(s.camera.distance)
        blocked.append(s.camera.blocked)
        # the camera never has geometry between it and the pivot (the ball's radius spared)
        assert segment_clear(world, pivot, pose.eye, CAM.probe_radius * 0.9), s.steps
    dist = np.array(dist)
    assert blocked[5] and dist[5] < 1.5, "pulled in at once behind the stairs"
    full = np.flatnonzero(~np.array(blocked))
    first_clear = int(full[0])
    assert first_clear > 40
    grow = dist[first_clear:]
    assert np.all(np.diff(grow) >= -1e-9), "eases out monotonically"
    assert grow[1] - grow[0] < 0.5 * (CAM.distance - grow[0]), "not at once"
    assert grow[-1] == pytest.approx(CAM.distance, abs=0.02)


def test_f1_cycles_the_three_views_in_order(scene, world):
    s = GameSession(scene, world=world, spawn=((2.0, 0.0, -5.0), 0.0))
    inputs = Script().press(10, "F1").press(20, "F1").press(30, "F1").press(40, "F1").build()
    modes = []
    poses = {}
    for _ in range(50):
        s.step(inputs.state(s.steps))
        modes.append(s.camera_mode)
        poses[s.camera_mode] = s.camera_pose()
    changes = [modes[0]] + [m for a, m in zip(modes, modes[1:]) if m != a]
    assert changes == [THIRD_PERSON, FIRST_PERSON, FOOT_VIEW, THIRD_PERSON, FIRST_PERSON]
    feet = s.player_position
    # first person: the eye at the head's height, on the body
    fp = poses[FIRST_PERSON]
    assert fp.eye[1] - feet[1] == pytest.approx(CAM.eye_height, abs=0.02)
    assert np.linalg.norm((fp.eye - feet)[[0, 2]]) <= CAM.eye_forward + 1e-6
    # the foot view: low, beside the feet, looking down at the ground between them
    fv = poses[FOOT_VIEW]
    assert fv.eye[1] - feet[1] == pytest.approx(CAM.foot_height, abs=0.05)
    assert np.linalg.norm((fv.eye - feet)[[0, 2]]) == pytest.approx(CAM.foot_distance, abs=0.1)
    assert fv.target[1] - feet[1] == pytest.approx(CAM.foot_target_height, abs=0.01)
    assert fv.forward[1] < -0.2
    assert CameraMode.FOOT_VIEW.next() == THIRD_PERSON


def test_foot_view_follows_the_character(scene, world):
    s = GameSession(scene, world=world, spawn=((2.0, 0.0, -8.0), 0.0))
    inputs = Script().press(1, "F1").press(2, "F1").hold("W", 10, 130).build()
    for _ in range(140):
        s.step(inputs.state(s.steps))
        if s.steps > 20:
            fv = s.camera_pose()
            assert fv.mode == FOOT_VIEW
            offset = fv.eye - s.player_position
            assert np.linalg.norm(offset[[0, 2]]) == pytest.approx(CAM.foot_distance, abs=0.15)
    assert s.player_position[2] > -8.0 + 2.0


def test_pose_interpolates_between_steps(scene, world):
    s = GameSession(scene, world=world, spawn=((2.0, 0.0, -5.0), 0.0))
    inputs = Script().hold("W", 0, 60).build()
    s.run(inputs, 30)
    a, b = s.camera_pose(0.0), s.camera_pose(1.0)
    mid = s.camera_pose(0.5)
    assert np.allclose(mid.eye, 0.5 * (a.eye + b.eye))
    pa, pb = s.character_positions(0.0), s.character_positions(1.0)
    assert np.allclose(s.character_positions(0.25), pa + 0.25 * (pb - pa))
    assert not np.allclose(pa, pb)
    m = s.character_matrices(1.0)
    assert m.shape == (1, 4, 4) and np.allclose(m[0, :3, 3], pb[0])
    # +Z of the model goes along the facing
    assert np.allclose(m[0, :3, 2], [math.sin(s.facing[0]), 0.0, math.cos(s.facing[0])])
    # a mode change snaps, never blends two views
    p1 = CameraPose(np.zeros(3), np.ones(3), 60.0, THIRD_PERSON)
    p2 = CameraPose(np.ones(3), np.zeros(3), 70.0, FOOT_VIEW)
    assert p1.lerp(p2, 0.3) is p2


def test_aiming_moves_the_orbit_over_the_right_shoulder(scene, world):
    """While an arm is raised the third-person orbit eases over the right shoulder and in,
    so the screen centre (where the revolver points) is beside the head, not on it; let
    go, it eases back to the plain orbit."""
    s2 = GameSession(scene, world=world, spawn=((0.0, 0.0, -14.0), 0.0))
    inputs = Script().button("right", 10, 70).build()
    seen = {}
    for step in range(200):
        s2.step(inputs.state(step))
        seen[step] = (s2.camera.current, s2.bodies.position[0].copy(), s2.camera.aim_blend)
    plain, feet0, blend0 = seen[5]
    aimed, feet1, blend1 = seen[65]
    back, feet2, blend2 = seen[199]
    assert blend0 == 0.0 and blend1 > 0.99 and blend2 < 0.01
    head = feet1 + (0.0, CAM.pivot_height, 0.0)

    def miss(pose):                       # distance of the head pivot from the centre ray
        d = pose.forward
        v = head - pose.eye
        return float(np.linalg.norm(v - d * (v @ d)))

    right = np.array([-math.cos(s2.camera.yaw), 0.0, math.sin(s2.camera.yaw)])
    assert miss(plain) < 0.01                          # the plain orbit looks at the head
    assert miss(aimed) > 0.4                           # aiming: the centre is beside it
    assert (aimed.eye - plain.eye) @ right > 0.4       # ... because the camera moved right
    assert np.linalg.norm(aimed.eye - head) < np.linalg.norm(plain.eye - head)   # and closer
    assert np.allclose(back.eye, plain.eye, atol=0.02)  # released: back to the plain orbit (eased out)


def test_aim_shoulder_setting_range():
    with pytest.raises(SettingsError, match="aim_shoulder"):
        CameraSettings(aim_shoulder=2.0)
