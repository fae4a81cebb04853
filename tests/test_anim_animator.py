"""The runtime animator: masks, cross-fades, exit time, interruption, priorities, batching."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from anima_app.anim import synthetic
from anima_app.anim.animator import AnimatorGroup
from anima_app.anim.bank import ClipBank
from anima_app.anim.controller import AnimatorDef
from anima_app.anim.humanoid import GROUPS
from anima_app.errors import JobError
from anima_app.mathx import quat
from anima_app.resources import scene_path

DT = 1.0 / 60.0


@pytest.fixture(scope="module")
def bank():
    sk = synthetic.humanoid_skeleton()
    return ClipBank.build(synthetic.player_clips(sk), sk)


@pytest.fixture(scope="module")
def player():
    return AnimatorDef.load(scene_path("animators/player.json"))


@pytest.fixture(scope="module")
def townsfolk():
    return AnimatorDef.load(scene_path("animators/townsfolk.json"))


def two_state(transitions, params=None, states=None):
    """A one-layer controller: A (Walk), B (Run), C (Idle) unless ``states`` is given."""
    return AnimatorDef.from_dict(
        {
            "version": 1,
            "parameters": params
            or [
                {"name": "x", "type": "float"},
                {"name": "y", "type": "float"},
                {"name": "go", "type": "trigger"},
                {"name": "flag", "type": "bool"},
            ],
            "layers": [
                {
                    "name": "Base",
                    "states": states
                    or [
                        {"name": "A", "motion": {"clip": "Walk"}},
                        {"name": "B", "motion": {"clip": "Run"}},
                        {"name": "C", "motion": {"clip": "Idle"}},
                    ],
                    "transitions": transitions,
                }
            ],
        },
        "test.json",
    )


def max_rotation_step(prev: np.ndarray, cur: np.ndarray) -> float:
    return float(np.max(quat.angle_between(prev, cur)))


# -- masks -------------------------------------------------------------------------------


def test_mask_restricts_override_and_outside_is_bit_identical(bank, player):
    a = AnimatorGroup(player, bank, 1)
    b = AnimatorGroup(player, bank, 1)
    for g in (a, b):
        g.set_float("speed", 1.0)
        g.set_float("velocity_z", 1.0)
    a.set_bool("aim_right", True)
    for _ in range(40):  # the 0.15 s ease completes
        a.update(DT)
        b.update(DT)
    assert a.layer_weights[0, 2] == 1.0 and b.layer_weights[0, 2] == 0.0
    sk = bank.skeleton
    inside = np.array([sk.index(n) for n in GROUPS["RightArm"]])
    outside = np.setdiff1d(np.arange(sk.num_joints), inside)
    la, lb = a.local_pose, b.local_pose
    assert np.array_equal(la.rotations[:, outside], lb.rotations[:, outside])
    assert np.array_equal(la.translations[:, outside], lb.translations[:, outside])
    assert np.array_equal(a.curves, b.curves)
    # joints not below the mask keep bit-identical model matrices too
    below = np.zeros(sk.num_joints, dtype=bool)
    for j in inside:
        below[sk.descendants(int(j))] = True
    assert np.array_equal(a.model_matrices[:, ~below], b.model_matrices[:, ~below])
    # inside the mask, at full weight, the arm is exactly the AimRight clip at the layer's phase
    aim = bank.index("AimRight")
    phase = a.tau[0, 2, 0] % 1.0
    ref, _ = bank.sample_pose(np.array([aim]), np.array([phase]))
    got = la.rotations[0, inside]
    assert np.abs(quat.align_to(got, ref.rotations[0, inside]) - ref.rotations[0, inside]).max() < 1e-12
    assert max_rotation_step(got, lb.rotations[0, inside]) > 0.5  # and it really differs from the base


def test_layer_weight_eases_in_and_out(bank, player):
    g = AnimatorGroup(player, bank, 1)
    g.update(DT)
    g.set_bool("aim_left", True)
    w = []
    for _ in range(20):
        g.update(DT)
        w.append(g.layer_weights[0, 1])
    w = np.array(w)
    assert np.all(np.diff(w) >= 0.0) and w[-1] == 1.0
    frames_to_full = int(np.argmax(w >= 1.0)) + 1
    assert frames_to_full == int(np.ceil(0.15 / DT - 1e-9))  # 0.15 s ease
    assert np.max(np.diff(w)) < 1.6 * DT / 0.15  # smoothstep: at most 1.5x the linear slope
    n_on = g.last_sample_count
    g.set_bool("aim_left", False)
    for _ in range(20):
        g.update(DT)
    assert g.layer_weights[0, 1] == 0.0
    assert g.last_sample_count == n_on - 1  # the faded-out layer is no longer sampled


# -- cross-fades -------------------------------------------------------------------------


def drive_player(g: AnimatorGroup, script, ramp_frames: int = 10):
    """Run (frames, params) segments; yield (state, rotations) every frame.

    Float parameters move to each segment's values over ``ramp_frames`` frames, as the
    character controller's velocity does (about 7 m/s^2 here); bools switch at once.
    """
    cur = {name: float(g.get(name)[0]) for name in g.param_names}
    for frames, params in script:
        start = dict(cur)
        cur.update(params)
        for k in range(frames):
            u = min(1.0, (k + 1) / ramp_frames)
            for name, v in params.items():
                if g.param_types[g.parameter_column(name)] == "bool":
                    g.set_bool(name, v)
                else:
                    g.set_float(name, start[name] + (v - start[name]) * u)
            g.update(DT)
            yield g.state_name(0, 0), g.local_pose.rotations[0].copy()


PLAYER_SCRIPT = [
    (30, {"speed": 1.2, "velocity_z": 1.2}),  # Movement
    (20, {"speed": 0.0, "velocity_z": 0.0}),  # Movement -> Standing
    (4, {"speed": 0.8, "velocity_z": 0.8}),  # Standing -> Movement
    (4, {"speed": 0.0, "velocity_z": 0.0}),  # Movement -> Standing
    (6, {"speed": 0.8, "velocity_z": -0.8}),  # Standing -> Movement (backward)
    (40, {"speed": 0.0, "velocity_z": 0.0}),
    (200, {}),  # Standing -> Idle by exit time
    (30, {"speed": 3.8, "velocity_z": 3.8}),  # Idle -> Movement, sprint
    (20, {"grounded": False, "vertical_speed": 4.0}),  # any -> Jump
    (20, {"vertical_speed": -0.5}),  # Jump -> Fall
    (30, {"grounded": True, "vertical_speed": 0.0}),  # Fall -> Movement
    (10, {"grounded": False, "vertical_speed": 3.0}),  # any -> Jump
    (25, {"grounded": True, "vertical_speed": 0.0, "velocity_x": 1.2, "velocity_z": 0.0, "speed": 1.2}),
    (30, {"grounded": False, "vertical_speed": -3.0}),  # any -> Fall (off a ledge)
    (30, {"grounded": True, "vertical_speed": 0.0, "speed": 0.0, "velocity_x": 0.0}),
    (20, {"aim_left": True, "aim_right": True}),
    (20, {"aim_left": False}),
]
PLAYER_EDGES = {
    ("Movement", "Standing"),
    ("Standing", "Movement"),
    ("Standing", "Idle"),
    ("Idle", "Movement"),
    ("Movement", "Jump"),
    ("Jump", "Fall"),
    ("Fall", "Movement"),
    ("Jump", "Movement"),
    ("Movement", "Fall"),
}
# radians per 1/60 s frame, for any joint: the clips' own fastest motion (the sprint's knees,
# 0.3) and the 0.15 s aim ease (0.35) stay below it; instant switches pop by 0.9 to 1.6
STEP_BOUND = 0.4


def run_script(g, script):
    edges = set()
    worst = 0.0
    prev_state, prev_rot = None, None
    for state, rot in drive_player(g, script):
        if prev_state is not None:
            if state != prev_state:
                edges.add((prev_state, state))
            worst = max(worst, max_rotation_step(prev_rot, rot))
        prev_state, prev_rot = state, rot
    return edges, worst


def test_crossfades_are_continuous_through_every_player_transition(bank, player):
    g = AnimatorGroup(player, bank, 1)
    edges, worst = run_script(g, PLAYER_SCRIPT)
    assert edges == PLAYER_EDGES
    assert worst < STEP_BOUND


def test_continuity_bound_catches_a_pop(bank, player):
    """The same script with instant (0 s) transitions exceeds the bound: the test can fail."""
    d = copy.deepcopy(player)
    layers = list(d.layers)
    import dataclasses

    layers[0] = dataclasses.replace(
        layers[0], transitions=tuple(dataclasses.replace(t, duration=0.0) for t in layers[0].transitions)
    )
    d = dataclasses.replace(d, layers=tuple(layers))
    g = AnimatorGroup(d, bank, 1)
    _, worst = run_script(g, PLAYER_SCRIPT)
    assert worst > 2.0 * STEP_BOUND


# -- exit time, interruption, priority, triggers -------------------------------------------


def test_exit_time_standing_to_idle(bank, player):
    g = AnimatorGroup(player, bank, 1)
    g.set_float("speed", 1.0)
    g.set_float("velocity_z", 1.0)
    for _ in range(30):
        g.update(DT)
    g.set_float("speed", 0.0)
    g.set_float("velocity_z", 0.0)
    frames = 0
    entered = None
    while g.state_name(0) != "Idle":
        g.update(DT)
        frames += 1
        if entered is None and g.state_name(0) == "Standing":
            entered = frames
        assert frames < 1000
    length = bank.length[bank.index("StandingStill")]
    expect = 4.0 * length / DT  # exit_time 4 loops of StandingStill
    assert abs((frames - entered) - expect) <= 1.0


def test_exit_time_window_in_a_loop(bank):
    d = two_state(
        [
            {
                "from": "A",
                "to": "B",
                "exit_time": 0.5,
                "duration": 0.0,
                "conditions": [{"parameter": "flag", "op": "true"}],
            }
        ]
    )
    walk_len = bank.length[bank.index("Walk")]
    # the condition holds from phase 0.2: the transition waits for the exit time, 0.5
    g = AnimatorGroup(d, bank, 1)
    while g.tau[0, 0, 0] < 0.2:
        g.update(DT)
    g.set_bool("flag", True)
    while g.state_name(0) == "A":
        tau_before = g.tau[0, 0, 0]
        g.update(DT)
    assert tau_before < 0.5 <= tau_before + DT / walk_len + 1e-12
    # the condition starts to hold at phase 0.7 (after the exit time, same loop): fires at once
    g = AnimatorGroup(d, bank, 1)
    while g.tau[0, 0, 0] < 0.7:
        g.update(DT)
    g.set_bool("flag", True)
    g.update(DT)
    assert g.state_name(0) == "B"


def test_exit_time_beyond_one_loop_and_non_cyclic(bank):
    d = two_state([{"from": "A", "to": "B", "exit_time": 1.5, "duration": 0.0}])
    g = AnimatorGroup(d, bank, 1)
    n = 0
    while g.state_name(0) == "A":
        g.update(DT)
        n += 1
    assert abs(n - 1.5 * bank.length[bank.index("Walk")] / DT) <= 1.0
    # a non-cyclic clip (Jump, 0.8 s) with exit time 1: at its end
    d = two_state(
        [{"from": "J", "to": "A", "exit_time": 1.0, "duration": 0.1}],
        states=[{"name": "J", "motion": {"clip": "Jump"}}, {"name": "A", "motion": {"clip": "Walk"}}],
    )
    g = AnimatorGroup(d, bank, 1)
    n = 0
    while g.state_name(0) == "J":
        g.update(DT)
        n += 1
    assert abs(n - 0.8 / DT) <= 1.0


@pytest.mark.parametrize("interruptible", [False, True])
def test_interruption(bank, interruptible):
    d = two_state(
        [
            {
                "from": "A",
                "to": "B",
                "duration": 0.5,
                "interruptible": interruptible,
                "conditions": [{"parameter": "x", "op": "greater", "value": 0.5}],
            },
            {
                "from": "B",
                "to": "C",
                "duration": 0.3,
                "conditions": [{"parameter": "y", "op": "greater", "value": 0.5}],
            },
        ]
    )
    g = AnimatorGroup(d, bank, 1)
    g.update(DT)
    g.set_float("x", 1.0)
    g.update(DT)
    assert g.state_name(0) == "B" and g.fade_source_name(0) == "A"
    for _ in range(10):
        g.update(DT)
    prev = g.local_pose.rotations[0].copy()
    g.set_float("y", 1.0)
    g.update(DT)
    step = max_rotation_step(prev, g.local_pose.rotations[0])
    if interruptible:
        assert g.state_name(0) == "C" and g.fade_source_name(0) == "<snapshot>"
        assert step < STEP_BOUND  # frozen where it was: no pop
        for _ in range(30):
            prev = g.local_pose.rotations[0].copy()
            g.update(DT)
            assert max_rotation_step(prev, g.local_pose.rotations[0]) < STEP_BOUND
        assert g.fade_source_name(0) is None
    else:
        assert g.state_name(0) == "B"  # waits until the A -> B fade completes (0.5 s)
        n = 1
        while g.state_name(0) == "B":
            g.update(DT)
            n += 1
        assert g.state_name(0) == "C"
        assert abs((11 + n) * DT - 0.5) <= 2 * DT


def test_priority_and_order(bank):
    both = [{"parameter": "x", "op": "greater", "value": 0.5}]
    d = two_state(
        [
            {"from": "A", "to": "B", "conditions": both, "duration": 0.0},
            {"from": "A", "to": "C", "conditions": both, "duration": 0.0, "priority": 1},
        ]
    )
    g = AnimatorGroup(d, bank, 1)
    g.set_float("x", 1.0)
    g.update(DT)
    assert g.state_name(0) == "C"  # higher priority wins
    d = two_state(
        [
            {"from": "A", "to": "B", "conditions": both, "duration": 0.0},
            {"from": "any", "to": "C", "conditions": both, "duration": 0.0},
        ]
    )
    g = AnimatorGroup(d, bank, 1)
    g.set_float("x", 1.0)
    g.update(DT)
    assert g.state_name(0) == "C"  # at equal priority, any-state transitions first
    g.update(DT)
    assert g.state_name(0) == "C"  # ... but not to the state it is in (no allow_self)


def test_trigger_is_consumed(bank):
    d = two_state(
        [
            {"from": "A", "to": "B", "duration": 0.1, "conditions": [{"parameter": "go", "op": "set"}]},
            {"from": "B", "to": "A", "duration": 0.1, "conditions": [{"parameter": "go", "op": "set"}]},
        ]
    )
    g = AnimatorGroup(d, bank, 1)
    g.set_trigger("go")
    g.update(DT)
    assert g.state_name(0) == "B" and g.get("go")[0] == 0.0
    for _ in range(10):
        g.update(DT)
    assert g.state_name(0) == "B"  # consumed: it did not fire B -> A


# -- speed matching, curves ----------------------------------------------------------------


def test_speed_matched_rate(bank, townsfolk):
    speeds = np.array([1.4, 3.5, 5.0, 0.7])
    g = AnimatorGroup(townsfolk, bank, 4)
    g.set_float("speed", speeds)
    for _ in range(60):
        g.update(DT)
    assert all(g.state_name(i) == "Locomotion" for i in range(4))
    t0 = g.tau[:, 0, 0].copy()
    g.update(DT)
    rate = (g.tau[:, 0, 0] - t0) / DT  # cycles per second
    walk, run = bank.length[bank.index("Walk")], bank.length[bank.index("Run")]
    assert rate[0] == pytest.approx(1.0 / walk, rel=1e-9)  # at a threshold: the clip's own rate
    assert rate[1] == pytest.approx(1.0 / run, rel=1e-9)
    assert rate[2] == pytest.approx((5.0 + 1e-4) / (3.5 + 1e-4) / run, rel=1e-9)  # past Run: sped up
    # between StandingStill and Walk the blended nominal speed is 0.7: rate 1 on the blended cycle
    blended = 0.5 * bank.length[bank.index("StandingStill")] + 0.5 * walk
    assert rate[3] == pytest.approx(1.0 / blended, rel=1e-9)


def test_curves_blend_like_poses(bank, townsfolk):
    g = AnimatorGroup(townsfolk, bank, 2)
    g.set_float("speed", [0.7, 1.4])
    for _ in range(80):
        g.update(DT)
    walk = bank.index("Walk")
    for i, ww in ((0, 0.5), (1, 1.0)):
        phase = g.tau[i, 0, 0] % 1.0
        _, cv = bank.sample_pose(np.array([walk]), np.array([phase]))
        for name in ("IKLeftFootWeight", "IKRightFootWeight"):
            k = bank.curve_index(name)
            assert g.curve(name)[i] == pytest.approx(ww * cv[0, k], abs=1e-12)  # StandingStill has none: 0
    assert g.curve("IKLeftFootWeight").shape == (2,)
    with pytest.raises(JobError):
        g.curve("Nope")


# -- batching and determinism -----------------------------------------------------------


def param_script(n_chars: int, frames: int, seed: int):
    rng = np.random.default_rng(seed)
    t = np.arange(frames) * DT
    base_speed = rng.uniform(0, 4, n_chars)
    ang = rng.uniform(-np.pi, np.pi, n_chars)
    script = []
    for k in range(frames):
        s = base_speed * (0.5 + 0.5 * np.sin(0.8 * t[k] + np.arange(n_chars)))
        s = np.where(s < 0.3, 0.0, s)
        a = ang + 0.3 * np.sin(0.5 * t[k])
        airborne = ((k // 50) % 4 == 3) & (np.arange(n_chars) % 2 == 1)
        p = {
            "speed": s,
            "velocity_x": s * np.sin(a),
            "velocity_z": s * np.cos(a),
            "grounded": ~airborne,
            "vertical_speed": np.where(airborne, 3.0 - 0.12 * (k % 50), 0.0),
            "aim_left": ((k // 30 + np.arange(n_chars)) % 3) == 0,
            "aim_right": ((k // 40 + np.arange(n_chars)) % 2) == 0,
        }
        script.append(p)
    return script


def play(g: AnimatorGroup, script, chars=slice(None)):
    out = []
    for p in script:
        g.set_float("speed", p["speed"][chars])
        g.set_float("velocity_x", p["velocity_x"][chars])
        g.set_float("velocity_z", p["velocity_z"][chars])
        g.set_float("vertical_speed", p["vertical_speed"][chars])
        g.set_bool("grounded", p["grounded"][chars])
        g.set_bool("aim_left", p["aim_left"][chars])
        g.set_bool("aim_right", p["aim_right"][chars])
        g.update(DT)
        out.append(
            (
                g.local_pose.rotations.copy(),
                g.local_pose.translations.copy(),
                g.model_matrices.copy(),
                g.curves.copy(),
                [g.state_name(i) for i in range(g.n)],
            )
        )
    return out


@pytest.mark.parametrize("n", [5, 30])
def test_batched_equals_one_at_a_time(bank, player, n):
    script = param_script(n, 220, seed=n)
    batched = play(AnimatorGroup(player, bank, n), script)
    for i in range(n) if n <= 5 else (0, 7, 29):
        single = play(AnimatorGroup(player, bank, 1), script, chars=slice(i, i + 1))
        for (rb, tb, mb, cb, sb), (rs, ts, ms, cs, ss) in zip(batched, single):
            assert sb[i] == ss[0]
            assert np.abs(quat.align_to(rb[i], rs[0]) - rs[0]).max() < 1e-12
            assert np.abs(tb[i] - ts[0]).max() < 1e-12
            assert np.abs(mb[i] - ms[0]).max() < 1e-12
            assert np.abs(cb[i] - cs[0]).max() < 1e-12
    states_seen = {s for frame in batched for s in frame[4]}
    assert {"Movement", "Standing", "Jump"} <= states_seen


def test_deterministic(bank, player):
    script = param_script(4, 150, seed=2)
    a = play(AnimatorGroup(player, bank, 4), script)
    b = play(AnimatorGroup(player, bank, 4), script)
    for fa, fb in zip(a, b):
        for xa, xb in zip(fa[:4], fb[:4]):
            assert np.array_equal(xa, xb)
        assert fa[4] == fb[4]


# -- additive layers, API errors ------------------------------------------------------------


def test_additive_layer_adds_its_delta_from_rest(bank):
    from anima_app.anim.clip import Clip, Track

    sk = bank.skeleton
    head = sk.index("Head")
    delta = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), 0.6)
    t = np.array([0.0, 1.0])
    nod = Clip(
        "Nod",
        (Track(head, "rotation", "LINEAR", t, np.tile(quat.mul(sk.rest_rotations[head], delta), (2, 1))),),
        frame_rate=1.0,
        cyclic=True,
    )
    b2 = ClipBank.build(list(bank.clips) + [nod], sk)
    doc = {
        "version": 1,
        "parameters": [{"name": "w", "type": "float"}],
        "layers": [
            {"name": "Base", "states": [{"name": "S", "motion": {"clip": "StandingStill"}}]},
            {
                "name": "Add",
                "blending": "additive",
                "weight_parameter": "w",
                "mask": {"bones": ["Head"]},
                "states": [{"name": "N", "motion": {"clip": "Nod"}}],
            },
        ],
    }
    d = AnimatorDef.from_dict(doc, "add.json")
    g = AnimatorGroup(d, b2, 2)
    g.set_float("w", [0.0, 1.0])
    g.update(DT)
    base = g.local_pose.rotations[0, head]
    got = g.local_pose.rotations[1, head]
    want = quat.mul(base, delta)
    assert np.abs(quat.align_to(got, want) - want).max() < 1e-12
    others = np.setdiff1d(np.arange(sk.num_joints), [head])
    assert np.array_equal(g.local_pose.rotations[0, others], g.local_pose.rotations[1, others])


def test_parameter_api_errors(bank, player):
    g = AnimatorGroup(player, bank, 3)
    with pytest.raises(JobError, match="no parameter 'sped'"):
        g.set_float("sped", 1.0)
    with pytest.raises(JobError, match="is a bool"):
        g.set_float("grounded", 1.0)
    with pytest.raises(JobError, match="not finite"):
        g.set_float("speed", np.nan)
    with pytest.raises(JobError, match="dt"):
        g.update(-1.0)
    g.set_float("speed", 2.0, chars=1)
    assert list(g.get("speed")) == [0.0, 2.0, 0.0]
    assert g.state_name(2, "Movement") == "Movement" and g.state_name(0, 1) == "Aim"
    with pytest.raises(JobError):
        AnimatorGroup(player, bank, 0)


def test_vectorised_state_machine_matches_python(bank, player, monkeypatch):
    """The state machine's two implementations (per character in Python, and all characters
    at once in numpy, used from VECTOR_SM_FROM characters) fire the same transitions."""
    import anima_app.anim.animator as animator_mod

    n = 12
    script = param_script(n, 260, seed=9)
    monkeypatch.setattr(animator_mod, "VECTOR_SM_FROM", 10**9)
    py = play(AnimatorGroup(player, bank, n), script)
    monkeypatch.setattr(animator_mod, "VECTOR_SM_FROM", 1)
    vec = play(AnimatorGroup(player, bank, n), script)
    for a, b in zip(py, vec):
        assert a[4] == b[4]
        assert np.array_equal(a[0], b[0])


def test_vectorised_state_machine_exit_time_and_interruption(bank, monkeypatch):
    import anima_app.anim.animator as animator_mod

    monkeypatch.setattr(animator_mod, "VECTOR_SM_FROM", 1)
    test_exit_time_window_in_a_loop(bank)
    test_exit_time_beyond_one_loop_and_non_cyclic(bank)
    test_interruption(bank, True)
    test_interruption(bank, False)
    test_priority_and_order(bank)
    test_trigger_is_consumed(bank)
