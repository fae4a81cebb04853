"""Animator controller files: every failure mode gets an AnimatorError naming file, pointer, problem."""

from __future__ import annotations

import copy
import json

import pytest

from anima_app.anim import synthetic
from anima_app.anim.animator import AnimatorGroup
from anima_app.anim.bank import ClipBank
from anima_app.anim.controller import AnimatorDef
from anima_app.errors import AnimatorError
from anima_app.resources import scene_path


def base_doc() -> dict:
    return {
        "version": 1,
        "name": "t",
        "parameters": [
            {"name": "speed", "type": "float", "default": 0.0},
            {"name": "vx", "type": "float"},
            {"name": "grounded", "type": "bool", "default": True},
            {"name": "aim", "type": "bool"},
            {"name": "jump", "type": "trigger"},
        ],
        "layers": [
            {
                "name": "Base",
                "default_state": "Move",
                "states": [
                    {
                        "name": "Move",
                        "motion": {
                            "blend1d": {
                                "parameter": "speed",
                                "children": [
                                    {"clip": "StandingStill", "threshold": 0.0},
                                    {"clip": "Walk", "threshold": 1.4},
                                    {"clip": "Run", "threshold": 3.5},
                                ],
                            }
                        },
                    },
                    {
                        "name": "Dir",
                        "motion": {
                            "blend2d": {
                                "parameters": ["vx", "speed"],
                                "children": [
                                    {"clip": "StandingStill", "position": [0, 0]},
                                    {"clip": "Walk", "position": "nominal", "direction": [0, 1]},
                                ],
                            }
                        },
                    },
                    {"name": "Jump", "motion": {"clip": "Jump"}, "speed": 1.0},
                ],
                "transitions": [
                    {
                        "from": "Move",
                        "to": "Jump",
                        "duration": 0.1,
                        "conditions": [{"parameter": "jump", "op": "set"}],
                    },
                    {"from": "Jump", "to": "Move", "exit_time": 1.0},
                    {
                        "from": "any",
                        "to": "Dir",
                        "conditions": [{"parameter": "speed", "op": "greater", "value": 9}],
                    },
                ],
            },
            {
                "name": "Aim",
                "weight_parameter": "aim",
                "weight_ease": 0.15,
                "mask": {"groups": ["RightArm"]},
                "states": [{"name": "Aim", "motion": {"clip": "AimRight"}}],
            },
        ],
    }


def load(doc) -> AnimatorDef:
    return AnimatorDef.from_json(json.dumps(doc), "test.json")


def mutate(fn):
    d = copy.deepcopy(base_doc())
    fn(d)
    return d


def L0(d):
    return d["layers"][0]


def _set(path, value):
    def f(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value

    return f


def _del(path):
    def f(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        del node[path[-1]]

    return f


def _append(path, value):
    def f(d):
        node = d
        for k in path:
            node = node[k]
        node.append(value)

    return f


CASES = [
    # (id, mutation, pointer, message fragment)
    ("missing-key", _del(["layers"]), "/", "missing key 'layers'"),
    ("unknown-key", _set(["layerz"], []), "/layerz", "unknown key 'layerz'"),
    ("bad-version", _set(["version"], 2), "/version", "unsupported version 2"),
    ("version-type", _set(["version"], "1"), "/version", "expected an integer"),
    ("top-not-object", lambda d: d.clear(), "/", "missing key"),
    ("params-not-array", _set(["parameters"], {}), "/parameters", "expected an array"),
    (
        "param-unknown-type",
        _set(["parameters", 0, "type"], "int"),
        "/parameters/0/type",
        "unknown parameter type",
    ),
    ("param-missing-name", _del(["parameters", 0, "name"]), "/parameters/0", "missing key 'name'"),
    (
        "param-dup",
        _set(["parameters", 1, "name"], "speed"),
        "/parameters/1/name",
        "duplicate parameter name 'speed'",
    ),
    (
        "param-default-type",
        _set(["parameters", 2, "default"], 1),
        "/parameters/2/default",
        "expected true or false",
    ),
    (
        "trigger-default",
        _set(["parameters", 4, "default"], True),
        "/parameters/4/default",
        "a trigger has no default",
    ),
    (
        "param-name-type",
        _set(["parameters", 0, "name"], 7),
        "/parameters/0/name",
        "expected a non-empty string",
    ),
    ("no-layers", _set(["layers"], []), "/layers", "at least 1 item"),
    ("layer-dup", _set(["layers", 1, "name"], "Base"), "/layers/1/name", "duplicate layer name 'Base'"),
    ("layer-weight-range", _set(["layers", 1, "weight"], 1.5), "/layers/1/weight", "out of range"),
    ("layer-weight-type", _set(["layers", 1, "weight"], "high"), "/layers/1/weight", "expected a number"),
    (
        "layer-ease-negative",
        _set(["layers", 1, "weight_ease"], -0.1),
        "/layers/1/weight_ease",
        "out of range",
    ),
    (
        "layer-weight-param-unknown",
        _set(["layers", 1, "weight_parameter"], "aimz"),
        "/layers/1/weight_parameter",
        "unknown parameter 'aimz'",
    ),
    (
        "layer-weight-param-trigger",
        _set(["layers", 1, "weight_parameter"], "jump"),
        "/layers/1/weight_parameter",
        "is a trigger",
    ),
    (
        "blending-unknown",
        _set(["layers", 1, "blending"], "multiply"),
        "/layers/1/blending",
        "unknown blending",
    ),
    ("base-additive", _set(["layers", 0, "blending"], "additive"), "/layers/0/blending", "base layer"),
    ("base-weight", _set(["layers", 0, "weight"], 0.5), "/layers/0/weight", "base layer"),
    ("base-mask", _set(["layers", 0, "mask"], {"groups": ["LeftArm"]}), "/layers/0/mask", "base layer"),
    (
        "additive-before-override",
        lambda d: d["layers"].insert(
            1, {"name": "Add", "blending": "additive", "states": [{"name": "A", "motion": {"clip": "Idle"}}]}
        ),
        "/layers/2/blending",
        "additive layers must be listed after",
    ),
    (
        "mask-unknown-bone",
        _set(["layers", 1, "mask"], {"bones": ["LeftWing"]}),
        "/layers/1/mask/bones/0",
        "unknown humanoid bone 'LeftWing'",
    ),
    (
        "mask-unknown-group",
        _set(["layers", 1, "mask"], {"groups": ["Tail"]}),
        "/layers/1/mask/groups/0",
        "unknown bone group 'Tail'",
    ),
    ("mask-empty", _set(["layers", 1, "mask"], {}), "/layers/1/mask", "selects nothing"),
    (
        "mask-unknown-key",
        _set(["layers", 1, "mask"], {"joints": ["Head"]}),
        "/layers/1/mask/joints",
        "unknown key",
    ),
    ("no-states", _set(["layers", 0, "states"], []), "/layers/0/states", "at least 1 item"),
    (
        "state-dup",
        _set(["layers", 0, "states", 1, "name"], "Move"),
        "/layers/0/states/1/name",
        "duplicate state name 'Move'",
    ),
    (
        "state-any-reserved",
        _set(["layers", 0, "states", 2, "name"], "any"),
        "/layers/0/states/2/name",
        "reserved",
    ),
    (
        "default-state-missing",
        _set(["layers", 0, "default_state"], "Fly"),
        "/layers/0/default_state",
        "no state named 'Fly'",
    ),
    (
        "state-speed-negative",
        _set(["layers", 0, "states", 2, "speed"], -1.0),
        "/layers/0/states/2/speed",
        "out of range",
    ),
    (
        "state-speed-param-bool",
        _set(["layers", 0, "states", 2, "speed_parameter"], "aim"),
        "/layers/0/states/2/speed_parameter",
        "is a bool",
    ),
    (
        "motion-none",
        _set(["layers", 0, "states", 2, "motion"], {}),
        "/layers/0/states/2/motion",
        "exactly one of",
    ),
    (
        "motion-two",
        _set(["layers", 0, "states", 2, "motion"], {"clip": "Jump", "blend1d": {}}),
        "/layers/0/states/2/motion",
        "exactly one of",
    ),
    (
        "clip-type",
        _set(["layers", 0, "states", 2, "motion", "clip"], 3),
        "/layers/0/states/2/motion/clip",
        "expected a non-empty string",
    ),
    (
        "threshold-order",
        _set(["layers", 0, "states", 0, "motion", "blend1d", "children", 2, "threshold"], 1.0),
        "/layers/0/states/0/motion/blend1d/children/2/threshold",
        "thresholds must increase",
    ),
    (
        "threshold-type",
        _set(["layers", 0, "states", 0, "motion", "blend1d", "children", 1, "threshold"], "fast"),
        "/layers/0/states/0/motion/blend1d/children/1/threshold",
        "expected a number",
    ),
    (
        "blend-param-unknown",
        _set(["layers", 0, "states", 0, "motion", "blend1d", "parameter"], "velocity"),
        "/layers/0/states/0/motion/blend1d/parameter",
        "unknown parameter 'velocity'",
    ),
    (
        "blend-param-bool",
        _set(["layers", 0, "states", 0, "motion", "blend1d", "parameter"], "grounded"),
        "/layers/0/states/0/motion/blend1d/parameter",
        "is a bool",
    ),
    (
        "blend-no-children",
        _set(["layers", 0, "states", 0, "motion", "blend1d", "children"], []),
        "/layers/0/states/0/motion/blend1d/children",
        "at least 1 item",
    ),
    (
        "blend-rates",
        _set(["layers", 0, "states", 0, "motion", "blend1d", "min_rate"], 5.0),
        "/layers/0/states/0/motion/blend1d/min_rate",
        "above max_rate",
    ),
    (
        "blend-rate-zero",
        _set(["layers", 0, "states", 0, "motion", "blend1d", "max_rate"], 0.0),
        "/layers/0/states/0/motion/blend1d/max_rate",
        "out of range",
    ),
    (
        "blend2d-one-param",
        _set(["layers", 0, "states", 1, "motion", "blend2d", "parameters"], ["vx"]),
        "/layers/0/states/1/motion/blend2d/parameters",
        "at least 2 items",
    ),
    (
        "blend2d-same-param",
        _set(["layers", 0, "states", 1, "motion", "blend2d", "parameters"], ["vx", "vx"]),
        "/layers/0/states/1/motion/blend2d/parameters/1",
        "the same",
    ),
    (
        "blend2d-dup-position",
        _set(
            ["layers", 0, "states", 1, "motion", "blend2d", "children", 1],
            {"clip": "Walk", "position": [0, 0]},
        ),
        "/layers/0/states/1/motion/blend2d/children/1/position",
        "repeats child 0",
    ),
    (
        "blend2d-nominal-no-dir",
        _del(["layers", 0, "states", 1, "motion", "blend2d", "children", 1, "direction"]),
        "/layers/0/states/1/motion/blend2d/children/1",
        "needs a direction",
    ),
    (
        "blend2d-zero-dir",
        _set(["layers", 0, "states", 1, "motion", "blend2d", "children", 1, "direction"], [0, 0]),
        "/layers/0/states/1/motion/blend2d/children/1/direction",
        "zero",
    ),
    (
        "blend2d-position-len",
        _set(["layers", 0, "states", 1, "motion", "blend2d", "children", 0, "position"], [0]),
        "/layers/0/states/1/motion/blend2d/children/0/position",
        "at least 2 items",
    ),
    (
        "transition-missing-state",
        _set(["layers", 0, "transitions", 0, "to"], "Swim"),
        "/layers/0/transitions/0/to",
        "transition to a missing state 'Swim'",
    ),
    (
        "transition-unknown-from",
        _set(["layers", 0, "transitions", 0, "from"], "Swim"),
        "/layers/0/transitions/0/from",
        "no state named 'Swim'",
    ),
    (
        "transition-negative-duration",
        _set(["layers", 0, "transitions", 0, "duration"], -0.2),
        "/layers/0/transitions/0/duration",
        "out of range",
    ),
    (
        "transition-negative-exit",
        _set(["layers", 0, "transitions", 1, "exit_time"], -1),
        "/layers/0/transitions/1/exit_time",
        "out of range",
    ),
    (
        "transition-offset",
        _set(["layers", 0, "transitions", 0, "offset"], 1.0),
        "/layers/0/transitions/0/offset",
        "out of range",
    ),
    (
        "transition-nothing",
        _del(["layers", 0, "transitions", 1, "exit_time"]),
        "/layers/0/transitions/1",
        "needs conditions or an exit_time",
    ),
    (
        "transition-priority-type",
        _set(["layers", 0, "transitions", 0, "priority"], 1.5),
        "/layers/0/transitions/0/priority",
        "expected an integer",
    ),
    (
        "transition-interruptible-type",
        _set(["layers", 0, "transitions", 0, "interruptible"], "yes"),
        "/layers/0/transitions/0/interruptible",
        "expected true or false",
    ),
    (
        "allow-self-not-any",
        _set(["layers", 0, "transitions", 0, "allow_self"], True),
        "/layers/0/transitions/0/allow_self",
        "any-state",
    ),
    (
        "condition-unknown-param",
        _set(["layers", 0, "transitions", 0, "conditions", 0, "parameter"], "fire"),
        "/layers/0/transitions/0/conditions/0/parameter",
        "unknown parameter 'fire'",
    ),
    (
        "condition-op-type",
        _set(["layers", 0, "transitions", 0, "conditions", 0, "op"], "greater"),
        "/layers/0/transitions/0/conditions/0/op",
        "does not apply to the trigger",
    ),
    (
        "condition-no-value",
        _del(["layers", 0, "transitions", 2, "conditions", 0, "value"]),
        "/layers/0/transitions/2/conditions/0",
        "missing key 'value'",
    ),
    (
        "condition-value-bool-op",
        _set(["layers", 0, "transitions", 0, "conditions", 0, "value"], 1),
        "/layers/0/transitions/0/conditions/0/value",
        "takes no value",
    ),
]


@pytest.mark.parametrize("mut, where, fragment", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_failure_mode(mut, where, fragment):
    with pytest.raises(AnimatorError) as ei:
        load(mutate(mut))
    e = ei.value
    assert e.file == "test.json"
    assert e.where == where, str(e)
    assert fragment in e.problem, str(e)


def test_base_document_is_valid():
    d = load(base_doc())
    assert [la.name for la in d.layers] == ["Base", "Aim"]
    assert d.layers[1].mask.bones[0] == "RightShoulder"


@pytest.mark.parametrize(
    "text, fragment",
    [
        ('{"version": 1, "parameters": [], "layers": [', "not valid JSON"),
        (
            '{"version": 1, "parameters": [{"name": "a", "type": "float", "default": NaN}], "layers": []}',
            "NaN",
        ),
        (
            '{"version": 1, "parameters": [{"name": "a", "type": "float", "default": Infinity}], '
            '"layers": []}',
            "Infinity",
        ),
        ("[1, 2]", "expected an object"),
    ],
)
def test_bad_json_text(text, fragment):
    with pytest.raises(AnimatorError) as ei:
        AnimatorDef.from_json(text, "x.json")
    assert fragment in str(ei.value)
    assert ei.value.file == "x.json"


def test_missing_file(tmp_path):
    with pytest.raises(AnimatorError) as ei:
        AnimatorDef.load(tmp_path / "nope.json")
    assert "file not found" in str(ei.value)


def test_huge_number_is_not_finite():
    d = base_doc()
    d["layers"][0]["transitions"][2]["conditions"][0]["value"] = 1e400  # json.dumps writes Infinity
    text = json.dumps(d).replace("Infinity", "1e400")
    with pytest.raises(AnimatorError) as ei:
        AnimatorDef.from_json(text, "t.json")
    assert ei.value.where == "/layers/0/transitions/2/conditions/0/value"


# -- bind-time failures (against a character's clips and skeleton) ------------------------


@pytest.fixture(scope="module")
def bank():
    sk = synthetic.humanoid_skeleton()
    return ClipBank.build(synthetic.player_clips(sk), sk)


def bind_error(doc, bank) -> AnimatorError:
    with pytest.raises(AnimatorError) as ei:
        AnimatorGroup(load(doc), bank, 1)
    return ei.value


def test_bind_unknown_clip(bank):
    e = bind_error(mutate(_set(["layers", 0, "states", 2, "motion", "clip"], "Backflip")), bank)
    assert e.file == "test.json" and e.where == "/layers/0/states/2/motion/clip"
    assert "unknown clip 'Backflip'" in e.problem and "Walk" in e.problem


def test_bind_unknown_clip_in_tree(bank):
    e = bind_error(
        mutate(_set(["layers", 0, "states", 0, "motion", "blend1d", "children", 1, "clip"], "Jog")), bank
    )
    assert e.where == "/layers/0/states/0/motion/blend1d/children/1/clip"


def test_bind_nominal_threshold_order(bank):
    # Run's nominal speed (3.5) is not above the next threshold
    def f(d):
        ch = L0(d)["states"][0]["motion"]["blend1d"]["children"]
        ch[1]["threshold"] = "nominal"
        ch[1]["clip"] = "Run"
        ch[2]["clip"] = "Walk"
        ch[2]["threshold"] = 2.0

    e = bind_error(mutate(f), bank)
    assert e.where == "/layers/0/states/0/motion/blend1d/children/2/threshold"
    assert "thresholds must increase" in e.problem


def test_bind_2d_needs_origin(bank):
    e = bind_error(
        mutate(_set(["layers", 0, "states", 1, "motion", "blend2d", "children", 0, "position"], [0.5, 0])),
        bank,
    )
    assert e.where == "/layers/0/states/1/motion/blend2d/children"
    assert "origin" in e.problem


def test_bind_mixed_cyclic(bank):
    e = bind_error(
        mutate(_set(["layers", 0, "states", 0, "motion", "blend1d", "children", 2, "clip"], "Jump")), bank
    )
    assert e.where == "/layers/0/states/0/motion" and "cyclic" in e.problem


def test_bind_unknown_curve_in_mask(bank):
    e = bind_error(mutate(_set(["layers", 1, "mask"], {"groups": ["RightArm"], "curves": ["Nope"]})), bank)
    assert e.where == "/layers/1/mask/curves/0" and "unknown curve 'Nope'" in e.problem


def test_bind_skeleton_lacks_mask_bone(bank):
    import numpy as np

    from anima_app.anim.skeleton import Skeleton

    sk = bank.skeleton
    keep = [
        i
        for i, n in enumerate(sk.names)
        if n != "RightHand" and not n.startswith("Right") or n == "RightUpperLeg"
    ]
    # a skeleton without the right arm: rebuild parents for the kept joints
    names = [sk.names[i] for i in keep]
    remap = {o: k for k, o in enumerate(keep)}
    parents = [remap.get(int(sk.parents[i]), -1) if sk.parents[i] >= 0 else -1 for i in keep]
    small = Skeleton(
        tuple(names),
        np.array(parents),
        sk.rest_translations[keep],
        sk.rest_rotations[keep],
        sk.rest_scales[keep],
    )
    clips = [c for c in synthetic.player_clips(sk)]
    # drop tracks of removed joints, renumber the others
    from anima_app.anim.clip import Clip, Track

    cl2 = []
    for c in clips:
        tr = [
            Track(remap[t.joint], t.path, t.interpolation, t.times, t.values, t.in_tangents, t.out_tangents)
            for t in c.tracks
            if t.joint in remap
        ]
        cl2.append(Clip(c.name, tuple(tr), c.curves, c.frame_rate, c.cyclic, c.nominal_speed))
    b2 = ClipBank.build(cl2, small)
    e = bind_error(base_doc(), b2)
    assert e.where == "/layers/1/mask" and "no bone 'RightShoulder'" in e.problem


@pytest.mark.parametrize("name", ["player.json", "townsfolk.json"])
def test_shipped_controllers_load_and_bind(name, bank):
    d = AnimatorDef.load(scene_path(f"animators/{name}"))
    g = AnimatorGroup(d, bank, 2)
    g.update(1 / 60)
    assert g.model_matrices.shape == (2, 49, 4, 4)
