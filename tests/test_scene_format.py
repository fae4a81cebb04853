"""The scene file format: the real scene loads, and every way a file can be wrong gives a
SceneError naming the file, the JSON path and the problem (and returns nothing)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from anima_app.errors import SceneError
from anima_app.resources import scenes_dir
from anima_app.scene import FORMAT, VERSION, SceneDef, load_scene, parse_scene

SCENE = scenes_dir() / "test_scene.json"


@pytest.fixture(scope="module")
def doc() -> dict:
    return json.loads(SCENE.read_text())


def idx(doc, name) -> int:
    return next(i for i, e in enumerate(doc["elements"]) if e["name"] == name)


def el(doc, name) -> dict:
    return doc["elements"][idx(doc, name)]


def test_the_real_scene_loads():
    s = load_scene("scenes/test_scene.json")
    assert isinstance(s, SceneDef)
    assert s.path == SCENE or s.path.resolve() == SCENE.resolve()
    assert s.name == "test_scene" and s.version == VERSION
    assert len(s.elements) == len({e.name for e in s.elements}) >= 20
    assert s.spawn.position.shape == (3,) and math.isfinite(s.spawn.yaw)
    for r in s.routes.values():
        assert r.points.shape == (len(r.pauses), 3) and r.points.shape[0] >= 2
    for c in s.cameras.values():
        assert c.eye.shape == c.look_at.shape == (3,) and 1 < c.fov_deg < 170
    env = s.environment
    assert np.linalg.norm(env.sun.direction) == pytest.approx(1.0) and env.sun.direction[1] < 0
    cols = (env.sun.color, env.sky.zenith, env.sky.horizon, env.sky.ground, env.ambient.sky, env.fog.color)
    for col in cols:
        assert col.shape == (3,) and np.all((0 <= col) & (col <= 1))
    assert env.fog.end > env.fog.start >= 0
    # immutable: arrays are read-only, tables are read-only
    with pytest.raises(ValueError):
        s.spawn.position[0] = 1.0
    with pytest.raises(TypeError):
        s.routes["x"] = None
    with pytest.raises(AttributeError):
        s.name = "other"  # frozen dataclass


def test_defaults_are_applied(doc):
    d = json.loads(json.dumps(doc))
    for z in d["speed_zones"]:
        z.pop("speed")
        z.pop("label")
    e = el(d, "obstacle_5cm")
    for k in ("yaw_deg", "color", "collider", "layers", "description"):
        e.pop(k, None)
    s = parse_scene(json.dumps(d), "defaults.json")
    assert {z.name: z.speed for z in s.speed_zones} == {"red": 0.6, "yellow": 1.4, "green": 2.2}
    assert s.speed_zones[0].label == "old man's walk"
    o = s.element("obstacle_5cm")
    assert o.collider == "box" and o.layers == ("ground",) and o.yaw == 0.0
    assert s.element("stairs_straight").collider == "boxes"
    assert s.element("ramp_walkable").collider == "convex"


# ---- failure modes --------------------------------------------------------------------------
# each case: (id, mutate(doc) -> (json_path, problem_fragment)); mutate edits the doc in place


def _set(path_keys, value):
    def f(d):
        o = d
        for k in path_keys[:-1]:
            o = o[k]
        o[path_keys[-1]] = value

    return f


def c_missing_field(d):
    del el(d, "stairs_turn")["width"]
    return f"/elements/{idx(d, 'stairs_turn')}/width", "missing required field 'width'"


def c_missing_top(d):
    del d["environment"]
    return "/environment", "missing required field 'environment'"


def c_wrong_type(d):
    el(d, "high_step")["size"] = "big"
    return f"/elements/{idx(d, 'high_step')}/size", "must be an array of 3 numbers, got a string"


def c_wrong_type_component(d):
    el(d, "high_step")["size"][1] = "tall"
    return f"/elements/{idx(d, 'high_step')}/size/1", "must be a number, got a string"


def c_bool_is_not_a_number(d):
    el(d, "ramp_steep")["rise"] = True
    return f"/elements/{idx(d, 'ramp_steep')}/rise", "must be a number, got a boolean"


def c_negative_size(d):
    el(d, "box_tall")["size"][1] = -0.2
    return f"/elements/{idx(d, 'box_tall')}/size/1", "must be > 0, got -0.2"


def c_zero_size(d):
    el(d, "platform_red")["size"][0] = 0
    return f"/elements/{idx(d, 'platform_red')}/size/0", "must be > 0, got 0"


def c_zero_width(d):
    el(d, "stairs_straight")["width"] = 0.0
    return f"/elements/{idx(d, 'stairs_straight')}/width", "must be > 0"


def c_unknown_key(d):
    el(d, "ramp_deck")["colour"] = "#ffffff"
    return f"/elements/{idx(d, 'ramp_deck')}/colour", "unknown key 'colour'"


def c_unknown_top_key(d):
    d["extras"] = {}
    return "/extras", "unknown key 'extras'"


def c_unknown_nested_key(d):
    d["environment"]["fog"]["density"] = 0.1
    return "/environment/fog/density", "unknown key 'density'"


def c_duplicate_key(d):
    return "special:duplicate_key", None


def c_unknown_element_kind(d):
    el(d, "box_short")["kind"] = "sphere"
    return f"/elements/{idx(d, 'box_short')}/kind", "unknown element kind 'sphere'"


def c_unknown_collider_kind(d):
    el(d, "box_short")["collider"] = "capsule"
    return f"/elements/{idx(d, 'box_short')}/collider", "unknown collider kind 'capsule'"


def c_collider_does_not_fit(d):
    el(d, "stairs_straight")["collider"] = "heightfield"
    return f"/elements/{idx(d, 'stairs_straight')}/collider", "does not fit a stairs element"


def c_nan(d):
    el(d, "obstacle_20cm")["position"][0] = float("nan")
    return f"/elements/{idx(d, 'obstacle_20cm')}/position/0", "must be a finite number, got nan"


def c_infinity(d):
    d["environment"]["fog"]["end"] = float("inf")
    return "/environment/fog/end", "must be a finite number, got inf"


def c_out_of_range_angle(d):
    el(d, "ramp_steep")["angle_deg"] = 85
    return f"/elements/{idx(d, 'ramp_steep')}/angle_deg", "must be <= 80, got 85"


def c_out_of_range_riser(d):
    el(d, "stairs_turn")["flights"][0]["risers"][2] = 1.5
    return f"/elements/{idx(d, 'stairs_turn')}/flights/0/risers/2", "must be <= 1, got 1.5"


def c_tiny_riser(d):
    el(d, "stairs_turn")["flights"][0]["risers"][1] = 0.001
    return f"/elements/{idx(d, 'stairs_turn')}/flights/0/risers/1", "at least 0.01 m"


def c_tread_list_length(d):
    el(d, "stairs_turn")["flights"][0]["tread"] = [0.3, 0.3]
    return f"/elements/{idx(d, 'stairs_turn')}/flights/0/tread", "at least 6 item(s), got 2"


def c_stairs_below_base(d):
    el(d, "stairs_straight")["flights"][1]["risers"].append(-0.17)
    i = len(el(d, "stairs_straight")["flights"][1]["risers"]) - 1
    return f"/elements/{idx(d, 'stairs_straight')}/flights/1/risers/{i}", "go below their base"


def c_bad_turn(d):
    el(d, "stairs_turn")["flights"][0]["turn_deg"] = 45
    return f"/elements/{idx(d, 'stairs_turn')}/flights/0/turn_deg", "must be -90, 0 or 90"


def c_turn_needs_landing(d):
    el(d, "stairs_turn")["flights"][0]["landing"] = 0.5
    return f"/elements/{idx(d, 'stairs_turn')}/flights/0/landing", "a turn needs a landing at least as deep"


def c_yaw_out_of_range(d):
    el(d, "ledge")["yaw_deg"] = 720
    return f"/elements/{idx(d, 'ledge')}/yaw_deg", "must be <= 360, got 720"


def c_cells_not_integer(d):
    el(d, "uneven")["cells"][0] = 2.5
    return f"/elements/{idx(d, 'uneven')}/cells/0", "must be an integer, got 2.5"


def c_bump_outside(d):
    el(d, "uneven")["bumps"][0]["at"] = [2.8, 0.0]
    return f"/elements/{idx(d, 'uneven')}/bumps/0", "reaches outside the patch"


def c_bump_height(d):
    el(d, "uneven")["bumps"][3]["height"] = 0
    return f"/elements/{idx(d, 'uneven')}/bumps/3/height", "must be > 0, got 0"


def c_duplicate_element_name(d):
    el(d, "box_short")["name"] = "box_tall"
    return f"/elements/{idx(d, 'box_tall') + 1}/name", "duplicate element name 'box_tall'"


def c_bad_name(d):
    i = idx(d, "box_short")
    d["elements"][i]["name"] = "box short!"
    return f"/elements/{i}/name", "bad name 'box short!'"


def c_unknown_layer(d):
    el(d, "ledge")["layers"] = ["ground", "lava"]
    return f"/elements/{idx(d, 'ledge')}/layers/1", "unknown layer 'lava'"


def c_duplicate_layer(d):
    d["layers"].append("ground")
    return f"/layers/{len(d['layers']) - 1}", "duplicate layer name 'ground'"


def c_bad_color(d):
    el(d, "ledge")["color"] = "#12345"
    return f"/elements/{idx(d, 'ledge')}/color", "bad colour '#12345'"


def c_color_out_of_range(d):
    d["environment"]["sky"]["zenith"] = [0.2, 1.5, 0.3]
    return "/environment/sky/zenith/1", "must be <= 1, got 1.5"


def c_hole_names_missing_element(d):
    el(d, "ground")["holes"] = ["pond"]
    return f"/elements/{idx(d, 'ground')}/holes/0", "names no element 'pond'"


def c_route_missing_point(d):
    d["routes"]["stairs_turn"]["waypoints"][1] = {"point": "nowhere", "pause": 1.0}
    return "/routes/stairs_turn/waypoints/1/point", "names no point 'nowhere'"


def c_route_missing_point_string(d):
    d["routes"]["obstacles"]["waypoints"][0] = "obstacles_far_west"
    return "/routes/obstacles/waypoints/0", "names no point 'obstacles_far_west'"


def c_waypoint_both(d):
    d["routes"]["boxes"]["waypoints"][0] = {"point": "boxes_north", "at": [0, 0, 0]}
    return "/routes/boxes/waypoints/0", "exactly one of 'point'"


def c_waypoint_negative_pause(d):
    d["routes"]["boxes"]["waypoints"][1] = {"point": "boxes_south", "pause": -1}
    return "/routes/boxes/waypoints/1/pause", "must be >= 0, got -1"


def c_route_too_short(d):
    d["routes"]["boxes"]["waypoints"] = ["boxes_north"]
    return "/routes/boxes/waypoints", "at least 2 item(s), got 1"


def c_route_loop_not_bool(d):
    d["routes"]["boxes"]["loop"] = "yes"
    return "/routes/boxes/loop", "must be true or false, got a string"


def c_zone_missing_element(d):
    d["speed_zones"][1]["element"] = "platform_blue"
    return "/speed_zones/1/element", "names no element 'platform_blue'"


def c_zone_not_on_a_box(d):
    d["speed_zones"][0]["element"] = "stairs_straight"
    return "/speed_zones/0/element", "must be on a box"


def c_zone_speed_negative(d):
    d["speed_zones"][2]["speed"] = -2.2
    return "/speed_zones/2/speed", "must be > 0, got -2.2"


def c_zone_without_default_speed(d):
    d["speed_zones"][0]["name"] = "purple"
    del d["speed_zones"][0]["speed"]
    return "/speed_zones/0/speed", "missing required field 'speed'"


def c_zone_duplicate(d):
    d["speed_zones"][1]["name"] = "red"
    return "/speed_zones/1/name", "duplicate speed zone name 'red'"


def c_camera_frames_missing_element(d):
    d["cameras"]["stairs"]["frames"] = ["stairs_spiral"]
    return "/cameras/stairs/frames/0", "names no element 'stairs_spiral'"


def c_camera_eye_is_target(d):
    d["cameras"]["boxes"]["look_at"] = list(d["cameras"]["boxes"]["eye"])
    return "/cameras/boxes/look_at", "is the same point as 'eye'"


def c_camera_fov(d):
    d["cameras"]["ramps"]["fov_deg"] = 180
    return "/cameras/ramps/fov_deg", "must be <= 170, got 180"


def c_sun_upward(d):
    d["environment"]["sun"]["direction"] = [0.0, 1.0, 0.0]
    return "/environment/sun/direction", "must shine downward"


def c_sun_zero(d):
    d["environment"]["sun"]["direction"] = [0.0, 0.0, 0.0]
    return "/environment/sun/direction", "must not be the zero vector"


def c_fog_end_before_start(d):
    d["environment"]["fog"]["end"] = 10.0
    return "/environment/fog/end", "must be greater than 'start'"


def c_wrong_format(d):
    d["format"] = "gltf"
    return "/format", f"wrong format 'gltf': expected '{FORMAT}'"


def c_missing_format(d):
    del d["format"]
    return "/format", "missing required field 'format'"


def c_wrong_version(d):
    d["version"] = 2
    return "/version", "unsupported version 2"


def c_no_elements(d):
    d["elements"] = []
    return "/elements", "at least 1 item(s), got 0"


def c_spawn_wrong_type(d):
    d["spawn"] = [0, 0, 0]
    return "/spawn", "must be an object, got an array"


CASES = [v for k, v in sorted(globals().items()) if k.startswith("c_")]


@pytest.mark.parametrize("case", CASES, ids=[c.__name__[2:] for c in CASES])
def test_failure_mode(doc, tmp_path, case):
    d = json.loads(json.dumps(doc))
    where, problem = case(d)
    text = json.dumps(d, indent=2)
    if where == "special:duplicate_key":
        # a key given twice in one object: plain json would silently keep the last one
        i = text.index('"name": "ledge"')
        text = text[:i] + '"name": "ledge2", ' + text[i:]
        where, problem = f"/elements/{idx(d, 'ledge')}/name", "duplicate key 'name'"
    bad = tmp_path / "bad_scene.json"
    bad.write_text(text)
    result = None
    with pytest.raises(SceneError) as ei:
        result = load_scene(bad)
    assert result is None  # nothing half-built comes back
    err = ei.value
    assert err.file == str(bad)
    assert err.where == where
    assert problem in err.problem
    msg = str(err)
    assert str(bad) in msg and where in msg and problem in msg


@pytest.mark.parametrize(
    "text, where, problem",
    [
        ('{"format": "anima-scene", "version": 1,\n  "elements": [,]}', "line 2, column 16", "invalid JSON"),
        ('{"format": "anima-scene"', "line 1, column 25", "invalid JSON"),
        ("", "line 1, column 1", "invalid JSON"),
        ("[1, 2, 3]", "/", "must be a JSON object"),
    ],
    ids=["bad_syntax", "truncated", "empty", "not_an_object"],
)
def test_invalid_json(tmp_path, text, where, problem):
    bad = tmp_path / "broken.json"
    bad.write_text(text)
    with pytest.raises(SceneError) as ei:
        load_scene(bad)
    assert ei.value.file == str(bad) and ei.value.where == where and problem in ei.value.problem
    assert str(bad) in str(ei.value)


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(SceneError) as ei:
        load_scene(tmp_path / "nope.json")
    assert "nope.json" in str(ei.value) and "file not found" in ei.value.problem
    binary = tmp_path / "binary.json"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(SceneError) as ei:
        load_scene(binary)
    assert "binary.json" in str(ei.value)


def test_a_failed_load_leaves_nothing_behind(doc, tmp_path):
    """Loading a bad file then the good one gives the same scene as loading the good one alone."""
    d = json.loads(json.dumps(doc))
    d["routes"]["boxes"]["waypoints"][0] = "missing_point"
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    before = load_scene(SCENE)
    with pytest.raises(SceneError):
        load_scene(p)
    after = load_scene(SCENE)
    assert [e.name for e in after.elements] == [e.name for e in before.elements]
    for a, b in zip(after.elements, before.elements):
        assert np.array_equal(a.bounds[0], b.bounds[0]) and np.array_equal(a.bounds[1], b.bounds[1])


def test_the_format_doc_example_loads():
    import re

    text = (Path(__file__).resolve().parent.parent / "docs" / "scene-format.md").read_text()
    example = re.search(r"```json\n(.*?)```", text, re.S).group(1)
    s = parse_scene(example, "example.json")
    assert [e.kind for e in s.elements] == ["box", "stairs", "ramp", "box", "heightfield"]
    assert s.speed_zones[0].speed == 0.6


def test_the_format_doc_names_every_key():
    """docs/scene-format.md documents every key the loader accepts."""
    from anima_app.scene import loader

    doc = (Path(__file__).resolve().parent.parent / "docs" / "scene-format.md").read_text()
    keys = set(loader.COMMON_KEYS) | {k for own, *_ in loader.KIND_KEYS.values() for k in own}
    keys |= set(
        "format version layers elements spawn points routes speed_zones cameras environment sun sky ambient "
        "fog risers tread landing turn_deg waypoints loop pause point at radius height eye look_at fov_deg "
        "frames speed label element direction intensity zenith horizon start end".split()
    )
    missing = sorted(k for k in keys if f"`{k}`" not in doc)
    assert not missing, f"undocumented keys: {missing}"
    for kind in loader.ELEMENT_KINDS + loader.COLLIDER_KINDS:
        assert f"`{kind}`" in doc
