"""Foot-IK settings files: every failure mode is a SettingsError naming the file, the JSON
pointer and the problem; run-time changes are checked the same way and save back."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from anima_app.anim.foot_ik_settings import (
    BEYOND,
    TABLE_7_2,
    FootIKSettings,
    load_foot_ik_settings,
    parse_foot_ik_settings,
)
from anima_app.errors import SettingsError

ROOT = Path(__file__).resolve().parent.parent
FILES = sorted((ROOT / "scenes" / "settings").glob("*.footik.json"))
LAYERS = ("ground", "stairs", "ramp", "platform", "obstacle")


def _doc(**kw):
    d = {"format": "anima-footik", "version": 1}
    d.update(kw)
    return d


def _write(tmp_path, doc, name="x.footik.json"):
    p = tmp_path / name
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return p


def _err(tmp_path, doc, layers=LAYERS) -> SettingsError:
    p = _write(tmp_path, doc)
    with pytest.raises(SettingsError) as ei:
        load_foot_ik_settings(p, layers)
    e = ei.value
    assert e.file == str(p)
    assert str(p) in str(e) and e.where in str(e)
    return e


def test_the_characters_settings_load():
    assert {f.name for f in FILES} >= {f"{c}.footik.json" for c in ("cowboy", "bandit", "oldman", "townswoman")}
    for f in FILES:
        s = load_foot_ik_settings(f, LAYERS)
        assert s.character == f.name.split(".")[0]
        assert s.method in ("none", "raycast", "thesis", "full")
        assert s.leftWeightCurve == "IKLeftFootWeight" and s.rightWeightCurve == "IKRightFootWeight"


def test_every_table_7_2_setting_is_in_the_file():
    doc = json.loads(FILES[0].read_text())
    names = {"groundLayer", "maxStepOffset", "distanceToGround", "footIKSpeed", "hipsIKSpeed", "hipsOffset",
             "rightWeightCurve", "leftWeightCurve", "ankleDimensions", "toesDimensions", "maxAnkleRotation",
             "maxFootLengthDifference"}
    assert names == {f.key for f in TABLE_7_2}
    assert names <= set(doc)
    assert {f.key for f in BEYOND} <= set(doc["beyond"])


def test_defaults_for_missing_keys(tmp_path):
    s = load_foot_ik_settings(_write(tmp_path, _doc()))
    for f in TABLE_7_2:
        assert getattr(s, f.key) == f.default
    assert s.method == "full"


@pytest.mark.parametrize(
    "text, where, problem",
    [
        ("{", "line 1, column 2", "invalid JSON"),
        ('{"format": "anima-footik", "version": 1, "footIKSpeed": NaN}', "/", "NaN is not a JSON number"),
        ('{"format": "anima-footik", "version": 1, "hipsOffset": 0.1, "hipsOffset": 0.2}', "/hipsOffset",
         "key given twice"),
        ("[1, 2]", "/", "must be a JSON object"),
    ],
)
def test_syntax_errors(tmp_path, text, where, problem):
    e = _err(tmp_path, text)
    assert e.where == where and problem in e.problem


def test_missing_file(tmp_path):
    with pytest.raises(SettingsError, match="file not found"):
        load_foot_ik_settings(tmp_path / "nope.footik.json")


@pytest.mark.parametrize(
    "doc, where, problem",
    [
        ({"version": 1}, "/format", "must be 'anima-footik'"),
        (_doc(version=2), "/version", "must be 1"),
        (_doc(version=True), "/version", "must be 1"),
        (_doc(colour=1), "/colour", "unknown key"),
        (_doc(method="fancy"), "/method", "must be one of none, raycast, thesis, full"),
        (_doc(character=3), "/character", "must be a string"),
        (_doc(maxStepOffset=2.5), "/maxStepOffset", "must be within 0..2"),
        (_doc(maxStepOffset=-0.1), "/maxStepOffset", "must be within 0..2"),
        (_doc(distanceToGround=1.5), "/distanceToGround", "must be within 0..1"),
        (_doc(footIKSpeed=1.2), "/footIKSpeed", "must be within 0..1"),
        (_doc(hipsIKSpeed=-0.5), "/hipsIKSpeed", "must be within 0..1"),
        (_doc(hipsOffset=-1.5), "/hipsOffset", "must be within -1..1"),
        (_doc(maxAnkleRotation=200), "/maxAnkleRotation", "must be within 0..180"),
        (_doc(maxFootLengthDifference=0.6), "/maxFootLengthDifference", "must be within 0..0.5"),
        (_doc(footIKSpeed="fast"), "/footIKSpeed", "must be a number, got a string"),
        (_doc(footIKSpeed=True), "/footIKSpeed", "must be a number, got a boolean"),
        ('{"format": "anima-footik", "version": 1, "footIKSpeed": 1e400}', "/footIKSpeed", "must be a finite number"),
        (_doc(leftWeightCurve=""), "/leftWeightCurve", "must be a non-empty name"),
        (_doc(rightWeightCurve=7), "/rightWeightCurve", "must be a non-empty name"),
        (_doc(ankleDimensions=[0.1, 0.02]), "/ankleDimensions", "must be an array of 3 numbers"),
        (_doc(ankleDimensions=[0.1, 0.0, 0.1]), "/ankleDimensions/1", "must be > 0"),
        (_doc(toesDimensions=[0.1, 0.02, 2.0]), "/toesDimensions/2", "<= 1"),
        (_doc(toesDimensions=[0.1, "a", 0.1]), "/toesDimensions/1", "must be a finite number"),
        (_doc(groundLayer=[]), "/groundLayer", "non-empty array"),
        (_doc(groundLayer="ground"), "/groundLayer", "non-empty array"),
        (_doc(groundLayer=["ground", "lava"]), "/groundLayer/1", "unknown layer 'lava'"),
        (_doc(groundLayer=["ground", "ground"]), "/groundLayer/1", "given twice"),
        (_doc(groundLayer=["ground", 3]), "/groundLayer/1", "must be a layer name"),
        (_doc(bones=[]), "/bones", "must be an object"),
        (_doc(bones={"LeftHand": "hand_l"}), "/bones/LeftHand", "not a leg bone"),
        (_doc(bones={"LeftFoot": ""}), "/bones/LeftFoot", "must be a joint name"),
        (_doc(beyond=[]), "/beyond", "must be an object"),
        (_doc(beyond={"warpDrive": True}), "/beyond/warpDrive", "unknown key"),
        (_doc(beyond={"kneeHints": 1}), "/beyond/kneeHints", "must be true or false"),
        (_doc(beyond={"soften": 0.2}), "/beyond/soften", "must be within 0.5..1"),
        (_doc(beyond={"hipsMaxAccel": 0}), "/beyond/hipsMaxAccel", "must be within"),
        (_doc(beyond={"lockThreshold": 0.3, "unlockThreshold": 0.2}), "/beyond/unlockThreshold",
         "must be >= lockThreshold"),
    ],
)
def test_value_errors(tmp_path, doc, where, problem):
    e = _err(tmp_path, doc)
    assert e.where == where
    assert problem in e.problem


def test_layers_are_checked_only_against_a_scene(tmp_path):
    p = _write(tmp_path, _doc(groundLayer=["lava"]))
    assert load_foot_ik_settings(p).groundLayer == ("lava",)  # no scene given: any name
    with pytest.raises(SettingsError, match="unknown layer 'lava'"):
        load_foot_ik_settings(p).check_layers(LAYERS)


def test_run_time_changes_are_checked(tmp_path):
    s = load_foot_ik_settings(FILES[0], LAYERS)
    v0 = s.version
    s.footIKSpeed = 0.5
    assert s.footIKSpeed == 0.5 and s.version == v0 + 1
    with pytest.raises(SettingsError) as ei:
        s.footIKSpeed = 1.5
    assert ei.value.where == "/footIKSpeed" and ei.value.file == str(FILES[0])
    assert s.footIKSpeed == 0.5  # the bad value is not kept
    with pytest.raises(SettingsError, match="must be > 0"):
        s.ankleDimensions = (0.1, -0.01, 0.1)
    with pytest.raises(SettingsError, match="must be true or false"):
        s.kneeHints = "yes"
    with pytest.raises(SettingsError, match="unknown setting"):
        s.warp = 3
    with pytest.raises(SettingsError, match="unknown setting"):
        s.set("/beyond/nothing", 1)
    with pytest.raises(SettingsError, match="must be >= lockThreshold"):
        s.unlockThreshold = 0.01
    s.set("/beyond/kneeHints", False)
    assert s.kneeHints is False
    s.method = "thesis"
    with pytest.raises(SettingsError, match="must be one of"):
        s.method = "best"


def test_change_listeners_and_save_round_trip(tmp_path):
    s = load_foot_ik_settings(FILES[0], LAYERS)
    seen = []
    s.on_change(lambda ptr, v: seen.append((ptr, v)))
    s.hipsOffset = -0.05
    s.set("/beyond/footRoll", False)
    s.toesDimensions = [0.09, 0.03, 0.12]
    assert seen == [("/hipsOffset", -0.05), ("/beyond/footRoll", False), ("/toesDimensions", (0.09, 0.03, 0.12))]
    out = s.save(tmp_path / "saved.footik.json")
    back = load_foot_ik_settings(out, LAYERS)
    assert back.to_json() == s.to_json()
    assert back.hipsOffset == -0.05 and back.footRoll is False and back.toesDimensions == (0.09, 0.03, 0.12)


def test_every_field_has_a_range_and_doc():
    for f in TABLE_7_2 + BEYOND:
        assert f.doc
        if f.kind in ("float", "vec3"):
            assert f.lo is not None and f.hi is not None and f.lo < f.hi


def test_fields_listing_for_an_inspector():
    s = FootIKSettings()
    ptrs = [p for p, _, _ in s.fields()]
    assert ptrs[0] == "/method" and "/footIKSpeed" in ptrs and "/beyond/kneeHints" in ptrs
    doc = s.to_json()
    assert parse_foot_ik_settings(doc).to_json() == doc
