"""Aiming (issue 8, part 3): a held mouse button raises that arm, and aim IK turns it so the
revolver's barrel points at what the camera centre looks at (a rapier ray), within 3 degrees;
both arms at once; the reticle state for the HUD."""

from __future__ import annotations

import numpy as np
import pytest

from anima_app.anim.animator import AnimatorGroup
from anima_app.anim.bank import ClipBank
from anima_app.anim.controller import AnimatorDef
from anima_app.assets.gltf import load_gltf
from anima_app.errors import AssetError
from anima_app.game.aim import ArmAim, barrel_errors, camera_target, revolvers_of
from anima_app.game.animation import CharacterAnimation
from anima_app.game.camera import CameraMode
from anima_app.game.session import GameSession
from anima_app.resources import scene_path
from tests.scripting import Script

DT = 1.0 / 60.0


@pytest.fixture(scope="module")
def cowboy():
    m = load_gltf(scene_path("characters/cowboy.glb"))
    return m, ClipBank.build(m.clips, m.skeleton), AnimatorDef.load(scene_path("animators/player.json"))


def animated(world):
    """The player's animation: the cowboy played by player.json, with its foot IK."""
    anim = CharacterAnimation(world)
    anim.add("characters/cowboy.glb", "animators/player.json")
    return anim


def ray_target(world, session):
    """The camera centre's target, independently: a ray from the eye along the view."""
    cam = session.camera.current
    f = (cam.target - cam.eye) / np.linalg.norm(cam.target - cam.eye)
    hit = world.ray_cast(cam.eye, f, 200.0)
    return cam.eye + f * (200.0 if hit is None else max(hit.distance, 1.0))


def test_revolvers_found_in_the_mesh(cowboy):
    model = cowboy[0]
    rv = revolvers_of(model)
    assert set(rv) == {"Left", "Right"}
    sk = model.skeleton
    assert sk.names[rv["Left"].bone] == "LeftHand" and sk.names[rv["Right"].bone] == "RightHand"
    # mirror images of each other, the muzzle some 20-30 cm from the wrist
    ml, mr = rv["Left"].muzzle_local, rv["Right"].muzzle_local
    assert ml == pytest.approx(mr * np.array([-1, 1, 1]), abs=1e-3)
    assert 0.2 < np.linalg.norm(ml) < 0.35
    assert np.linalg.norm(rv["Left"].forward_local) == pytest.approx(1.0)


def test_townsfolk_without_revolvers_cannot_aim():
    m = load_gltf(scene_path("characters/townswoman.glb"))
    assert revolvers_of(m) == {}
    with pytest.raises(AssetError, match="no revolver in the left and right hand"):
        ArmAim.for_model(m)


def test_aim_ik_points_both_barrels_at_any_target(cowboy):
    model, bank, defn = cowboy
    arms = ArmAim.for_model(model)
    g = AnimatorGroup(defn, bank, 1)
    g.set_bool("aim_left", True)
    g.set_bool("aim_right", True)
    for _ in range(30):
        g.update(DT)
    rng = np.random.default_rng(7)
    for _ in range(50):
        js = np.array(g.model_matrices[0])
        # anywhere in front, 2-60 m away, from the ground to high up, and off to the sides
        yaw = rng.uniform(-0.7, 0.7)
        d = rng.uniform(2.0, 60.0)
        target = np.array([np.sin(yaw) * d, rng.uniform(0.0, 8.0), np.cos(yaw) * d])
        before = barrel_errors(*arms.barrels(js), target)
        reached = arms.apply(js, target)
        after = barrel_errors(*arms.barrels(js), target)
        assert reached.all()
        assert after.max() < 0.05, (target, before, after)
        # only the arms moved, rigidly: the hand's rotation stays orthonormal
        h = js[arms.hand][:, :3, :3]
        assert np.allclose(h @ np.swapaxes(h, 1, 2), np.eye(3), atol=1e-9)
    ref = np.array(g.model_matrices[0])
    arms.apply(ref, np.array([0.0, 1.5, 10.0]))
    untouched = np.setdiff1d(np.arange(len(model.skeleton.names)), arms.joints)
    assert np.array_equal(ref[untouched], np.array(g.model_matrices[0])[untouched])


def test_aim_weight_zero_leaves_the_pose(cowboy):
    model, bank, defn = cowboy
    arms = ArmAim.for_model(model)
    g = AnimatorGroup(defn, bank, 1)
    g.update(DT)
    js = np.array(g.model_matrices[0])
    arms.apply(js, np.array([3.0, 1.0, 5.0]), weights=(0.0, 0.0))
    assert np.array_equal(js, g.model_matrices[0])


@pytest.mark.parametrize("mode", [CameraMode.THIRD_PERSON, CameraMode.FIRST_PERSON])
def test_barrel_points_within_3_degrees_of_the_camera_target(scene, world, cowboy, mode):
    """Right button held, then both: the camera looks around (yaw, pitch, at the stairs, the
    sand, the sky) and the character strafes; once the arm is up (the raise has faded in),
    each raised barrel lies within 3 degrees of the line to what the camera centre looks at."""
    s = GameSession(scene, world=world, spawn=((-12.0, 0.0, -9.0), 180.0), animation=animated(world),
                    camera_mode=mode)
    script = (Script().button("right", 10, 400).button("left", 200, 400)
              .turn(60, 25).pitch(90, 12).turn(120, -60).pitch(150, -25).hold("D", 160, 230)
              .turn(250, 90).pitch(280, 20).hold("W", 300, 360).turn(330, -40))
    inputs = script.build()
    checked = {"Left": 0, "Right": 0}
    for _ in range(400):
        s.step(inputs.state(s.steps))
        a = s.aim
        assert np.allclose(a.target_ws, ray_target(world, s), atol=1e-4)
        for k, side in enumerate(("Left", "Right")):
            raised = a.left if k == 0 else a.right
            if raised and a.weights[k] >= 1.0:
                err = barrel_errors(a.muzzles_ws[k], a.barrels_ws[k], ray_target(world, s))
                assert err < 3.0, (s.steps, side, err)
                checked[side] += 1
        if a.active and min(w for w, r in zip(a.weights, (a.left, a.right)) if r) >= 1.0:
            assert a.on_target
    assert checked["Right"] > 300 and checked["Left"] > 150
    # the reticle's state: the target is the scene (the ray hit) or far along the view
    assert s.aim.hit in (True, False) and 1.0 <= s.aim.distance <= 200.0


def test_without_aim_the_arm_is_as_animated(scene, world, cowboy):
    s = GameSession(scene, world=world, spawn=((0.0, 0.0, 3.0), 0.0), animation=animated(world))
    s.run(Script().hold("W", 0, 30).build(), 40)
    assert not s.aim.active and s.aim.weights == (0.0, 0.0)
    assert s.aim.error_deg.min() > 10.0, "the arms hang as animated, not aimed"
    # the raise fades in with the aim layer (0.15 s), not at once; the aim follows the weight
    s.run(Script().button("right", 40, 100).build(), 4)
    assert 0.0 < s.aim.weights[1] < 1.0 and s.aim.weights[0] == 0.0
    s.run(Script().button("right", 40, 100).build(), 20)
    assert s.aim.weights[1] == 1.0 and s.aim.error_deg[1] < 0.1 and s.aim.on_target


def test_reticle_is_the_camera_target_on_screen(scene, world, cowboy):
    s = GameSession(scene, world=world, spawn=((0.0, 0.0, 3.0), 0.0), animation=animated(world))
    s.run(Script().button("right", 0, 60).pitch(5, -10).build(), 30)
    x, y = s.reticle_px((1280, 720))
    assert x == pytest.approx(640.0, abs=0.5) and y == pytest.approx(360.0, abs=0.5)
    # looking down ahead: the ray meets the red platform's side, 6.4 m out
    assert s.aim.hit and s.aim.target_ws[2] == pytest.approx(6.0, abs=1e-3) and 0.0 < s.aim.target_ws[1] < 0.45


def test_camera_target_hits_the_scene_or_the_far_distance(world):
    p, hit, d = camera_target(world, (0.0, 1.6, 0.0), (0.0, -1.0, 0.2))
    assert hit and p[1] == pytest.approx(0.0, abs=1e-4) and d == pytest.approx(np.hypot(1.6, 0.32), rel=1e-4)
    p, hit, d = camera_target(world, (0.0, 1.6, 0.0), (0.0, 1.0, 0.0))
    assert not hit and d == 200.0 and p[1] == pytest.approx(201.6)
