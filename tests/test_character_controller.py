"""The character controller on small worlds: settings, the capsule, step offset, slopes,
collision flags, the vertical step, ground normals, batches, gravity."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from anima_app.errors import SettingsError
from anima_app.physics.character import (
    ABOVE,
    BELOW,
    SIDES,
    CharacterBodies,
    CharacterController,
    ControllerSettings,
    fall,
    jump_speed,
)
from anima_app.physics.world import PhysicsWorld
from anima_app.scene.loader import parse_scene

DT = 1.0 / 60.0
ENV = {
    "sun": {"direction": [0.4, -0.8, -0.4], "color": "#ffffff", "intensity": 1},
    "sky": {"zenith": "#4f86c6", "horizon": "#f0d9b0", "ground": "#b89a70"},
    "ambient": {"sky": "#a9c2df", "ground": "#b08a5a", "intensity": 0.5},
    "fog": {"color": "#e6cfa6", "start": 45, "end": 130},
}


def mini_world(*elements) -> PhysicsWorld:
    """A 100 m ground (top at y = 0) and the given scene elements."""
    doc = {
        "format": "anima-scene", "version": 1,
        "elements": [{"name": "ground", "kind": "box", "position": [0, -0.5, 0], "size": [100, 0.5, 100]},
                     *elements],
        "spawn": {"position": [0, 0, 0]}, "environment": ENV,
    }
    return PhysicsWorld.from_scene(parse_scene(json.dumps(doc)))


def beam(height: float, z: float = 1.0, depth: float = 0.3, name: str = "beam") -> dict:
    return {"name": name, "kind": "box", "position": [0, 0, z], "size": [4, height, depth]}


def walk(world, velocity, steps, start=(0.0, 0.0, 0.0), settings=None, jump_at=None, jump_height=0.5):
    """Walk one character with a constant planar velocity and gravity; (positions (steps, 3),
    bodies snapshots per step as dicts)."""
    ctl = CharacterController(world, settings or ControllerSettings())
    b = CharacterBodies()
    b.add(start)
    out = []
    for i in range(steps):
        if jump_at is not None and i == jump_at and b.grounded[0]:
            b.vertical_speed[0] = jump_speed(jump_height)
        dy, vy = fall(b.vertical_speed, DT)
        b.vertical_speed[:] = vy
        ctl.move(b, [[velocity[0] * DT, dy[0], velocity[2] * DT]], DT)
        b.land()
        out.append({"p": b.position[0].copy(), "grounded": bool(b.grounded[0]), "sliding": bool(b.sliding[0]),
                    "flags": int(b.flags[0]), "step_dy": float(b.step_dy[0]), "normal": b.ground_normal[0].copy(),
                    "vy": float(b.vertical_speed[0])})
    return np.array([o["p"] for o in out]), out


# ---- settings --------------------------------------------------------------------------------


@pytest.mark.parametrize("name, value", [
    ("height", 0.2), ("height", 4.0), ("radius", 0.0), ("radius", 1.5), ("step_offset", -0.1),
    ("step_offset", 1.2), ("slope_limit_deg", 0.0), ("slope_limit_deg", 90.0), ("snap_distance", -1.0),
    ("skin_width", 0.0), ("skin_width", 0.5), ("min_step_width", 2.0), ("height", float("nan")),
    ("radius", True), ("slide_limit_deg", 95.0),
])
def test_settings_out_of_range_name_the_setting(name, value):
    with pytest.raises(SettingsError) as e:
        ControllerSettings(**{name: value})
    assert e.value.where == name


def test_settings_cross_checks():
    with pytest.raises(SettingsError, match="radius"):
        ControllerSettings(height=1.0, radius=0.5)
    with pytest.raises(SettingsError, match="step_offset"):
        ControllerSettings(height=0.6, radius=0.2, step_offset=0.35)
    with pytest.raises(SettingsError, match="slide_limit_deg"):
        ControllerSettings(slope_limit_deg=45, slide_limit_deg=30)
    with pytest.raises(SettingsError, match="layers"):
        ControllerSettings(layers=["ground"])


def test_settings_from_dict_names_file_and_pointer():
    s = ControllerSettings.from_dict({"height": 1.7, "layers": ["ground", "stairs"]}, file="x.json")
    assert s.height == 1.7 and s.layers == ("ground", "stairs")
    with pytest.raises(SettingsError) as e:
        ControllerSettings.from_dict({"step_offset": 3}, file="x.json", where="/controller")
    assert str(e.value) == "x.json: at /controller/step_offset: must be in 0..1, got 3"
    with pytest.raises(SettingsError, match="unknown setting"):
        ControllerSettings.from_dict({"stepoffset": 0.3}, file="x.json")
    with pytest.raises(SettingsError, match="must be an object"):
        ControllerSettings.from_dict([1, 2], file="x.json")
    with pytest.raises(SettingsError, match="unknown setting"):
        ControllerSettings().replace(hieght=2)


def test_capsule_sized_from_bounds():
    s = ControllerSettings.from_bounds((-0.9, 0.0, -0.15), (0.9, 1.84, 0.2))   # a T-pose: arms out in x
    assert s.height == pytest.approx(1.84)
    assert s.radius == pytest.approx(0.25 * 0.35)
    with pytest.raises(SettingsError):
        ControllerSettings.from_bounds((0, 0, 0), (0, 1.8, 0.3))


def test_capsule_spans_skin_to_height():
    world = mini_world()
    s = ControllerSettings(height=1.7, radius=0.28, skin_width=0.03)
    ctl = CharacterController(world, s)
    cap = ctl.shape.as_capsule() if hasattr(ctl.shape, "as_capsule") else None
    # capsule centre above the feet, and its extent: bottom at the skin, top at the height
    half = 0.5 * (s.height - s.skin_width)
    assert ctl.center_y == pytest.approx(s.skin_width + half)
    assert cap is None or cap.radius == pytest.approx(0.28)
    # standing on the ground, the feet sit at the ground's height
    pos, _ = walk(world, (0, 0, 0), 30, start=(0.0, 0.2, 0.0), settings=s)
    assert pos[-1, 1] == pytest.approx(0.0, abs=2e-3)


# ---- steps -----------------------------------------------------------------------------------


@pytest.mark.parametrize("speed", [1.4, 3.5])
@pytest.mark.parametrize("height, climbs", [
    (0.05, True), (0.10, True), (0.20, True), (0.25, True), (0.30, True), (0.33, True),
    (0.35, False), (0.40, False), (0.55, False),
])
def test_step_offset_is_the_highest_step(height, climbs, speed):
    """Lower than step_offset (0.35) climbs, at any speed; as high or higher blocks. (Rapier's
    own autostep on a capsule creeps higher the faster it goes: 0.41 m at 3.5 m/s.)"""
    world = mini_world(beam(height))
    pos, rec = walk(world, (0, 0, speed), int(4.0 / speed * 60))
    crossed = pos[-1, 2] > 1.5
    assert crossed == climbs, f"{height} m at {speed} m/s: ended at z = {pos[-1, 2]:.3f}"
    if not climbs:
        assert pos[:, 1].max() < 0.03, "it must not creep up the edge"
        assert pos[:, 2].max() < 1.0 - 0.15 - 0.3 + 0.01, "the capsule stops at the beam's face"
    assert not np.any(np.isnan(pos))


def test_step_offset_setting_moves_the_limit():
    s = ControllerSettings(step_offset=0.2)
    for h, climbs in ((0.15, True), (0.18, True), (0.20, False), (0.25, False)):
        pos, _ = walk(mini_world(beam(h)), (0, 0, 1.4), 200, settings=s)
        assert (pos[-1, 2] > 1.5) == climbs, h
    # no autostep at all: only what the round bottom slides over
    pos, _ = walk(mini_world(beam(0.15)), (0, 0, 1.4), 200, settings=ControllerSettings(step_offset=0.0))
    assert pos[-1, 2] < 1.0


def test_step_up_reports_the_vertical_step():
    """The climb onto a 20 cm step is reported as step_dy (the pops the foot IK smooths):
    the steps of the move sum to the height gained, and flat ground reports none."""
    world = mini_world(beam(0.2, z=2.0, depth=2.0))
    pos, rec = walk(world, (0, 0, 1.4), 120)
    dy = np.array([r["step_dy"] for r in rec])
    assert pos[-1, 1] == pytest.approx(0.2, abs=3e-3)
    rise = np.diff(np.concatenate(([0.0], pos[:, 1])))
    climbing = rise > 1e-3
    assert climbing.any()
    assert dy[climbing].sum() == pytest.approx(rise[climbing].sum(), abs=0.01)
    assert dy.max() > 0.01
    assert np.all(np.abs(dy[:10]) < 2e-3)        # on the flat before the step
    assert np.all(np.abs(dy[-30:]) < 2e-3)       # on top, flat again
    assert all(r["grounded"] for r in rec)      # a step never leaves the ground


def test_step_down_snaps_and_reports_it():
    world = mini_world({"name": "deck", "kind": "box", "position": [0, 0, -1.0], "size": [4, 0.25, 2.0]})
    pos, rec = walk(world, (0, 0, 1.4), 90, start=(0.0, 0.25, -1.5))
    assert pos[-1, 1] == pytest.approx(0.0, abs=3e-3)
    assert all(r["grounded"] for r in rec), "snapping keeps it on the ground"
    dy = np.array([r["step_dy"] for r in rec])
    assert dy.min() < -0.01
    assert dy[dy < -1e-3].sum() == pytest.approx(-0.25, abs=0.02)


# ---- slopes, normals, flags ------------------------------------------------------------------


def ramp(angle, rise=1.0):
    return {"name": "ramp", "kind": "ramp", "position": [0, 0, 1.0], "width": 3, "rise": rise, "angle_deg": angle}


def test_walkable_ramp_and_its_normal():
    pos, rec = walk(mini_world(ramp(20)), (0, 0, 1.4), 200)
    assert pos[:, 1].max() > 0.98
    top = int(np.argmax(pos[:, 1]))      # then it walks off the wedge's high end
    on = [r for r in rec[:top] if 0.1 < r["p"][1] < 0.8]
    assert on and all(r["grounded"] and not r["sliding"] for r in on)
    n = np.mean([r["normal"] for r in on], axis=0)
    assert math.degrees(math.acos(n[1] / np.linalg.norm(n))) == pytest.approx(20.0, abs=1.0)
    # following a slope is not a step
    assert max(abs(r["step_dy"]) for r in on) < 5e-3


def test_steep_ramp_blocks_and_slides_back():
    world = mini_world(ramp(50, rise=1.5))
    pos, rec = walk(world, (0, 0, 1.4), 200)
    assert pos[:, 1].max() < 0.05
    # placed on the slope and pushing up it, it slides back down
    z0 = 1.0 + 0.6 / math.tan(math.radians(50))
    pos, rec = walk(world, (0, 0, 1.4), 120, start=(0.0, 0.62, z0))
    assert pos[-1, 1] < 0.02 and pos[-1, 2] < 1.0
    assert any(r["sliding"] and not r["grounded"] for r in rec)
    assert np.all(np.diff(pos[5:, 1]) < 1e-3), "it goes down, never up the slope"


def test_flags_sides_below_above():
    wall = {"name": "wall", "kind": "box", "position": [0, 0, 1.0], "size": [4, 3.0, 0.3]}
    _, rec = walk(mini_world(wall), (0, 0, 1.4), 60)
    assert rec[-1]["flags"] & SIDES and rec[-1]["flags"] & BELOW
    assert not rec[0]["flags"] & SIDES
    # a low ceiling: the jump hits it, ABOVE is set and the rise stops
    ceiling = {"name": "ceiling", "kind": "box", "position": [0, 2.2, 0], "size": [4, 0.3, 4]}
    pos, rec = walk(mini_world(ceiling), (0, 0, 0), 60, jump_at=5)
    hit = [i for i, r in enumerate(rec) if r["flags"] & ABOVE]
    assert hit
    assert rec[hit[0]]["vy"] <= 0.0
    assert pos[:, 1].max() < 2.2 - 1.8 + 0.01
    assert not any(r["flags"] & BELOW for r in rec[hit[0] - 3:hit[0]])


# ---- batches, API ------------------------------------------------------------------------------


def test_many_characters_move_like_one():
    world = mini_world(beam(0.2), {"name": "ramp", "kind": "ramp", "position": [3, 0, 1], "width": 2,
                                   "rise": 1, "angle_deg": 20})
    ctl = CharacterController(world)
    starts = [(0.0, 0.0, 0.0), (3.0, 0.0, 0.0), (-1.0, 0.5, 0.0)]
    together = CharacterBodies()
    for s in starts:
        together.add(s)
    alone = [CharacterBodies() for _ in starts]
    for b, s in zip(alone, starts):
        b.add(s)
    for _ in range(90):
        dy, vy = fall(together.vertical_speed, DT)
        together.vertical_speed[:] = vy
        tr = np.column_stack((np.zeros(3), dy, np.full(3, 1.4 * DT)))
        ctl.move(together, tr, DT)
        together.land()
        for k, b in enumerate(alone):
            dy1, vy1 = fall(b.vertical_speed, DT)
            b.vertical_speed[:] = vy1
            ctl.move(b, tr[k:k + 1], DT)
            b.land()
    for k, b in enumerate(alone):
        assert np.array_equal(together.position[k], b.position[0])
        assert together.grounded[k] == b.grounded[0]
    # rows: only the rows given move
    before = together.position.copy()
    ctl.move(together, [[0.1, 0.0, 0.0]], DT, rows=[1])
    assert np.array_equal(together.position[[0, 2]], before[[0, 2]])
    assert together.position[1, 0] > before[1, 0]


def test_move_rejects_bad_input():
    world = mini_world()
    ctl = CharacterController(world)
    b = CharacterBodies()
    b.add((0, 0, 0))
    with pytest.raises(ValueError, match="translations for"):
        ctl.move(b, np.zeros((2, 3)), DT)
    with pytest.raises(ValueError, match="finite"):
        ctl.move(b, [[math.nan, 0, 0]], DT)
    with pytest.raises(ValueError, match="dt"):
        ctl.move(b, [[0, 0, 0]], 0.0)
    with pytest.raises(ValueError, match="finite"):
        b.add((0, math.inf, 0))


def test_fall_is_exact_and_capped():
    h = 0.5
    v = np.array([jump_speed(h)])
    y, top = 0.0, 0.0
    for _ in range(120):
        dy, v = fall(v, DT)
        y += dy[0]
        top = max(top, y)
    assert top == pytest.approx(h, rel=2e-3)
    v = np.array([-49.9])
    dy, v1 = fall(v, DT, max_fall_speed=50.0)
    assert v1[0] == -50.0 and -50.0 * DT <= dy[0] < -49.9 * DT


# ---- long moves (a hitch) --------------------------------------------------------------------


@pytest.mark.parametrize("seconds", [0.25, 1.0, 2.0])
def test_one_long_move_never_passes_through(seconds):
    """Even one move of a whole hitch's worth (no step cap) is a swept cast: a fall stops on
    the floor, a run stops at a wall and at a too-high step."""
    wall = {"name": "wall", "kind": "box", "position": [0, 0, 3.0], "size": [4, 2.0, 0.1]}
    step = {"name": "step", "kind": "box", "position": [6, 0, 3.0], "size": [4, 0.55, 0.3]}
    world = mini_world(wall, step)
    ctl = CharacterController(world)
    b = CharacterBodies()
    b.add((0.0, 6.0, 0.0), grounded=False)
    b.add((0.0, 0.0, 0.0))
    b.add((6.0, 0.0, 0.0))
    fall_dy = -(6.0 + 3.0 * seconds)       # aims well below the floor
    ctl.move(b, [[0.0, fall_dy, 0.0], [0.0, 0.0, 3.5 * seconds], [0.0, 0.0, 3.5 * seconds]], seconds)
    assert b.position[0, 1] == pytest.approx(0.0, abs=0.01) and b.grounded[0]
    assert b.position[1, 2] < 3.0 - 0.05 - 0.3 + 0.01, "stopped at the wall's face"
    assert b.position[2, 2] < 3.0 - 0.15 - 0.3 + 0.01 and b.position[2, 1] < 0.05, "the 55 cm step holds"
