"""The player walks the test scene, driven by input scripts, headless: stairs, the high step,
ramps, obstacles, speed platforms, jumps, facing and aiming, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anima_app.game.player import AnimatorParams, MovementSettings, turn_toward, wrap_angle
from anima_app.game.session import GameSession, GameSettings
from anima_app.input import InputScript, Recorder
from anima_app.scene import StairsElement
from anima_app.scene.layout import heading
from tests.scripting import Script

WALK = MovementSettings().walk_speed


def play(scene, world, script: Script | InputScript, steps: int, start, yaw_deg: float, settings=None):
    """Run a session from ``start`` facing ``yaw_deg`` for ``steps``; per-step records."""
    s = GameSession(scene, settings=settings, world=world, spawn=(start, yaw_deg))
    inputs = script.build() if isinstance(script, Script) else script
    rec = []
    for _ in range(steps):
        s.step(inputs.state(s.steps))
        b = s.bodies
        rec.append({"p": b.position[0].copy(), "grounded": bool(b.grounded[0]), "sliding": bool(b.sliding[0]),
                    "facing": float(s.facing[0]), "params": s.params, "yaw": s.camera.yaw})
    return s, rec


def positions(rec) -> np.ndarray:
    return np.array([r["p"] for r in rec])


def longest_airborne(rec) -> int:
    best = run = 0
    for r in rec:
        run = 0 if r["grounded"] else run + 1
        best = max(best, run)
    return best


def steps_for(distance: float, speed: float = WALK, slack: float = 1.0) -> int:
    return int(round(distance / speed * 60.0 * slack))


# ---- stairs ----------------------------------------------------------------------------------

# the top each staircase's first flight leads to (docs/scene-format.md, "the test scene")
STAIR_TOPS = {
    "stairs_straight": 1.53,
    "stairs_turn": 1.00,
    "platform_red_stairs": 0.45,
    "platform_yellow_stairs": 0.60,
    "platform_green_stairs": 0.75,
    "ledge_step": 0.30,
}


@pytest.mark.parametrize("name", sorted(STAIR_TOPS))
def test_walk_up_each_staircase_and_back_down(scene, world, name):
    st = scene.element(name)
    assert isinstance(st, StairsElement)
    flight = st.flights[0]
    h = np.asarray(heading(st.yaw))
    run = sum(flight.treads)
    into = 0.5 * flight.landing if flight.landing else 1.0      # the landing's middle, or 1 m onto the top
    lead = 1.5
    start = np.asarray(st.position, float) - h * lead
    # stairs are climbed at about 80 % of the walking speed (the capsule rolls up each edge)
    up = steps_for(lead + run + into, slack=1.25)
    turn_at = up + 30
    down = turn_at + 10
    end = down + steps_for(lead + run + into, slack=1.25)
    script = (Script(f"up {name} and back down").hold("W", 0, up).turn(turn_at, 180.0)
              .hold("W", down, end))
    s, rec = play(scene, world, script, end + 40, start, math.degrees(st.yaw))
    p = positions(rec)
    top = STAIR_TOPS[name]
    # at the top: the feet at the landing's (or platform's) height, standing on it
    at_top = p[turn_at]
    along = float(np.dot(at_top - st.position, h))
    assert along > run + 0.3, f"did not reach the top: {along:.2f} m along, the stairs run {run:.2f} m"
    assert at_top[1] == pytest.approx(top, abs=0.02)
    assert world.ground_height(at_top[0], at_top[2]) == pytest.approx(top, abs=1e-3)
    # and back down on the ground before the stairs
    assert p[-1, 1] == pytest.approx(0.0, abs=0.02)
    assert float(np.dot(p[-1] - st.position, h)) < 0.0
    # never more than 3 steps in a row off the ground, up or down
    assert longest_airborne(rec) <= 3
    # the climb is monotone on the way up (no falling back), within the capsule's bob
    assert np.all(np.diff(p[:up, 1]) > -0.01)


def test_turning_stairs_down_the_second_flight(scene, world):
    """Up the irregular stairs, turn right on the landing, down the irregular flight."""
    st = scene.element("stairs_turn")
    h = np.asarray(heading(st.yaw))
    start = np.asarray(st.position, float) - h * 1.5
    up = steps_for(1.5 + 1.8 + 1.0, slack=1.25)
    down_start = up + 30
    script = Script().hold("W", 0, up).turn(up + 20, -90.0).hold("W", down_start, down_start + steps_for(4.5))
    s, rec = play(scene, world, script, down_start + steps_for(4.5) + 30, start, math.degrees(st.yaw))
    p = positions(rec)
    assert p[up + 10, 1] == pytest.approx(1.0, abs=0.02)
    assert p[-1, 1] == pytest.approx(0.0, abs=0.02)
    assert p[-1, 2] > -14.5, "it went down the flight that turns toward +z"
    assert longest_airborne(rec) <= 3


# ---- too high, ramps -------------------------------------------------------------------------


@pytest.mark.parametrize("sprint", [False, True])
def test_high_step_blocks(scene, world, sprint):
    script = Script().hold("W", 0, 240)
    if sprint:
        script.hold("LEFT_SHIFT", 0, 240)
    _, rec = play(scene, world, script, 240, (-8.5, 0.0, 0.0), 90.0)
    p = positions(rec)
    assert p[:, 0].max() < -6.5 - 0.25, "the 55 cm step (x from -6.5) is never climbed"
    assert p[:, 1].max() < 0.03
    assert rec[-1]["params"].speed < 0.05, "pushing against it, the character stands"


def test_walkable_ramp_climbs_to_the_deck(scene, world):
    _, rec = play(scene, world, Script().hold("W", 0, steps_for(6.0)), steps_for(6.0) + 20, (0.5, 0, -15), 90.0)
    p = positions(rec)
    assert p[-1, 1] == pytest.approx(1.2, abs=0.02)
    assert 5.5 < p[-1, 0] < 8.0
    assert longest_airborne(rec) == 0


def test_steep_ramp_cannot_be_climbed_and_slides_back(scene, world):
    # from the foot of the 50-degree ramp, walking up it (west) gets nowhere
    _, rec = play(scene, world, Script().hold("W", 0, 240), 240, (11.0, 0, -15), -90.0)
    p = positions(rec)
    assert p[:, 1].max() < 0.1
    # on the slope (jumped onto it, say), holding W up it: it slides back down
    x = 8.4
    y = (9.00691 - x) * math.tan(math.radians(50)) + 0.01
    _, rec = play(scene, world, Script().hold("W", 0, 120), 120, (x, y, -15), -90.0)
    p = positions(rec)
    assert p[-1, 1] < 0.03 and p[-1, 0] > 9.0
    assert any(r["sliding"] for r in rec)


# ---- obstacles -------------------------------------------------------------------------------


@pytest.mark.parametrize("sprint", [False, True])
def test_obstacles_crossed_until_the_35cm_one(scene, world, sprint):
    n = 600
    script = Script().hold("W", 0, n)
    if sprint:
        script.hold("LEFT_SHIFT", 0, n)
    _, rec = play(scene, world, script, n, (-20.0, 0, 0), 90.0)
    p = positions(rec)
    for x0, hgt in ((-18.0, 0.05), (-15.7, 0.10), (-13.4, 0.20)):
        over = p[np.abs(p[:, 0] - x0) < 0.05]
        assert len(over), f"never crossed the {hgt * 100:.0f} cm obstacle"
        assert over[:, 1].max() == pytest.approx(hgt, abs=0.01)
    assert p[:, 0].max() < -11.1 - 0.15 - 0.25, "the 35 cm obstacle blocks"
    assert p[:, 1][p[:, 0] > -12.0].max() < 0.03
    assert longest_airborne(rec) <= 3


def test_the_35cm_obstacle_is_jumped(scene, world):
    script = Script().hold("W", 0, 200).press(30, "SPACE")
    _, rec = play(scene, world, script, 200, (-12.6, 0, 0), 90.0)
    p = positions(rec)
    assert p[-1, 0] > -10.5, "over the obstacle"
    assert p[-1, 1] == pytest.approx(0.0, abs=0.01)


# ---- speed zones -----------------------------------------------------------------------------


@pytest.mark.parametrize("zone", ["red", "yellow", "green"])
def test_platform_speed_is_the_zones(scene, world, zone):
    z = next(z for z in scene.speed_zones if z.name == zone)
    el = scene.element(z.element)
    top = el.top
    zc = float(el.position[2])
    _, rec = play(scene, world, Script().hold("W", 0, 400), 400, (-4.5, top, zc), 90.0)
    p = positions(rec)
    on = (p[:, 0] > -3.0) & (p[:, 0] < 4.0) & (np.abs(p[:, 1] - top) < 0.01)
    idx = np.flatnonzero(on)
    assert len(idx) > 60
    a, b = idx[0], idx[-1]
    speed = np.linalg.norm(p[b, [0, 2]] - p[a, [0, 2]]) / ((b - a) / 60.0)
    assert speed == pytest.approx(z.speed, rel=0.05)
    assert rec[b]["params"].speed == pytest.approx(z.speed, rel=0.05)


def test_sprint_scales_from_the_zone_speed(scene, world):
    z = next(z for z in scene.speed_zones if z.name == "red")
    el = scene.element(z.element)
    script = Script().hold("W", 0, 200).hold("LEFT_SHIFT", 0, 200)
    _, rec = play(scene, world, script, 200, (-4.5, el.top, float(el.position[2])), 90.0)
    p = positions(rec)
    speed = np.linalg.norm(p[150, [0, 2]] - p[90, [0, 2]]) / 1.0
    m = MovementSettings()
    assert speed == pytest.approx(z.speed * m.sprint_speed / m.walk_speed, rel=0.05)
    # and off the zones, walking and sprinting are the settings' speeds
    _, rec = play(scene, world, Script().hold("W", 0, 120), 120, (0.0, 0, 0.0), 90.0)
    p = positions(rec)
    assert np.linalg.norm(p[110] - p[50]) / 1.0 == pytest.approx(m.walk_speed, rel=0.02)


# ---- jump --------------------------------------------------------------------------------------


@pytest.mark.parametrize("height", [0.5, 1.0])
def test_jump_apex_is_the_setting(scene, world, height):
    settings = GameSettings(movement=MovementSettings(jump_height=height))
    _, rec = play(scene, world, Script().press(10, "SPACE"), 150, (0.0, 0, 3.0), 0.0, settings=settings)
    p = positions(rec)
    assert p[:, 1].max() == pytest.approx(height, rel=0.05)
    air = [r for r in rec if not r["grounded"]]
    assert air and air[0]["params"].vertical_speed > 0
    assert rec[-1]["grounded"] and p[-1, 1] == pytest.approx(0.0, abs=2e-3)


def test_no_jump_in_the_air(scene, world):
    script = Script().press(10, "SPACE").press(25, "SPACE")     # the second press is mid-air
    _, rec = play(scene, world, script, 150, (0.0, 0, 3.0), 0.0)
    assert positions(rec)[:, 1].max() == pytest.approx(0.5, rel=0.05)


# ---- facing, aiming, animator parameters ------------------------------------------------------


def test_turns_smoothly_toward_travel(scene, world):
    m = MovementSettings()
    _, rec = play(scene, world, Script().hold("D", 0, 60), 60, (0.0, 0, 3.0), 0.0)
    facing = np.array([r["facing"] for r in rec])
    per_step = np.abs([wrap_angle(b - a) for a, b in zip(facing[:-1], facing[1:])])
    assert per_step.max() <= math.radians(m.turn_rate_deg) / 60.0 + 1e-9
    assert per_step[0] > 0
    # D moves right of the heading: yaw 0 faces +Z, so right is -X; the body ends facing it
    assert wrap_angle(facing[-1] - (-math.pi / 2)) == pytest.approx(0.0, abs=1e-6)
    p = positions(rec)
    assert p[-1, 0] < -0.5 and abs(p[-1, 2] - 3.0) < 0.05


def test_aiming_faces_the_camera_and_strafes(scene, world):
    script = Script().button("right", 0, 90).hold("A", 0, 90).turn(0, 30.0)
    _, rec = play(scene, world, script, 90, (0.0, 0, 3.0), 0.0)
    last = rec[-1]
    assert last["facing"] == pytest.approx(last["yaw"], abs=1e-9)
    prm: AnimatorParams = last["params"]
    assert prm.aim_right and not prm.aim_left
    assert prm.direction_deg == pytest.approx(90.0, abs=1.0), "A strafes to the left (+90: yaws are CCW)"
    assert prm.velocity_x == pytest.approx(WALK, rel=0.02) and abs(prm.velocity_z) < 0.02, "model +X is the left"
    # backwards while aiming with the left hand
    script = Script().button("left", 0, 90).hold("S", 0, 90)
    _, rec = play(scene, world, script, 90, (0.0, 0, 3.0), 0.0)
    prm = rec[-1]["params"]
    assert prm.aim_left and abs(prm.direction_deg) == pytest.approx(180.0, abs=1.0)
    assert prm.grounded and prm.vertical_speed == 0.0 and not prm.sprint
    assert set(prm.as_dict()) >= {"speed", "direction_deg", "grounded", "vertical_speed", "aim_left", "aim_right",
                                  "sprint", "velocity_x", "velocity_z"}


def test_turn_toward_takes_the_short_way():
    assert turn_toward(math.radians(170), math.radians(-170), math.radians(5)) == pytest.approx(math.radians(175))
    assert turn_toward(0.0, 1.0, 2.0) == pytest.approx(1.0)


# ---- determinism -----------------------------------------------------------------------------


def a_busy_script() -> Script:
    s = Script("a walk with everything in it")
    s.hold("W", 0, 400).hold("LEFT_SHIFT", 60, 160).press(100, "SPACE").turn(180, 35).mouse(190, 13.5, -20)
    s.button("right", 220, 300).hold("A", 240, 330).press(260, "F1").press(320, "F1").turn(350, -70.25)
    s.press(380, "SPACE").hold("D", 390, 480)
    return s


def test_same_script_same_simulation_bit_for_bit(scene, tmp_path):
    """Two runs (each with its own physics world), and a replay of the script saved as a
    file, give identical states at every step."""
    path = a_busy_script().save(tmp_path / "busy.json")
    runs = []
    for source in (a_busy_script().build(), a_busy_script().build(), InputScript.load(path)):
        s = GameSession(scene, spawn=((-20.0, 0.0, -2.0), 90.0))
        snaps = []
        for _ in range(500):
            s.step(source.state(s.steps))
            snaps.append(s.snapshot())
        runs.append(snaps)
    for a, b, c in zip(*runs):
        for key in ("position", "velocity", "vertical_speed", "grounded", "facing", "eye"):
            assert np.array_equal(a[key], b[key]) and np.array_equal(a[key], c[key]), (a["step"], key)
        assert a["camera"] == b["camera"] == c["camera"]
    p = np.array([r["position"][0] for r in runs[0]])
    assert np.ptp(p[:, 0]) > 3.0, "the script does move the character"


def test_recorded_live_input_replays_the_same(scene):
    """What LiveInput saw, recorded and replayed from its script, gives the same run."""
    from anima_app.input import LiveInput

    rec = Recorder()
    live = LiveInput(recorder=rec)
    s1 = GameSession(scene, spawn=((0.0, 0.0, 3.0), 0.0))
    for step in range(200):
        if step == 5:
            live.key("W", True)
        if step == 50:
            live.mouse_move(40.0, -3.0)
        if step == 80:
            live.key("SPACE", True)
        if step == 81:
            live.key("SPACE", False)
        if step == 150:
            live.key("W", False)
        s1.step(live.state(step))
    s2 = GameSession(scene, spawn=((0.0, 0.0, 3.0), 0.0))
    s2.run(rec.script(), 200)
    assert np.array_equal(s1.bodies.position, s2.bodies.position)
    assert s1.camera.yaw == s2.camera.yaw


def test_escape_calls_the_hook(scene, world):
    called = []
    s = GameSession(scene, world=world, on_escape=lambda: called.append(True))
    s.run(Script().press(3, "ESCAPE").build(), 10)
    assert called == [True]
    s = GameSession(scene, world=world)
    s.run(Script().press(3, "ESCAPE").build(), 10)
    assert s.quit_requested


# ---- a hitch ---------------------------------------------------------------------------------


@pytest.mark.parametrize("dt", [1.0 / 60.0, 0.25, 2.0])
def test_a_2s_hitch_never_falls_through(scene, world, dt):
    """A 2 s frame in the loop (capped to 0.25 s of 60 Hz steps), and sessions stepped at 0.25 s
    and at a whole 2 s a step: walking down the stairs, against the 55 cm step and into the
    high platform's side, falling from a jump, the feet never go below the ground under them
    nor through the step."""
    from anima_app.loop import FixedStep

    starts = [((-14.3, 1.53, -15.0), 90.0),      # on the straight stairs' landing, walking down
              ((-8.5, 0.0, 0.0), 90.0),          # toward the 55 cm step
              ((0.0, 0.0, 9.25), 0.0)]           # toward the yellow platform's side, jumping
    script = Script().hold("W", 0, 100000).press(20, "SPACE").build()
    for start, yaw in starts:
        s = GameSession(scene, world=world, spawn=(start, yaw), dt=dt)
        clock = FixedStep(dt=dt, max_frame_time=max(0.25, dt))
        frames = [1 / 60.0] * 30 + [2.0] + [1 / 60.0] * 60 + [2.0] + [1 / 60.0] * 30
        for ft in frames:
            for _ in range(clock.advance(ft)):
                s.step(script.state(s.steps))
                p = s.bodies.position[0]
                ground = world.ground_height(p[0], p[2], top=p[1] + 0.05)
                assert ground is not None and p[1] >= ground - 0.02, (start, dt, s.steps, p)
                assert not (-6.5 + 0.05 < p[0] < -4.5 and abs(p[2]) < 1.5 and p[1] < 0.5), "through the step"
                assert not (abs(p[0]) < 5.0 and 10.5 + 0.05 < p[2] < 12.5 - 0.05 and p[1] < 0.55), "into the platform"
