"""``anima check-asset``: its report, its pose output (checked against three.js's poses)
and its exit codes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from gltf_checks import shared_assets

from anima_app.cli import main

ASSETS = shared_assets()
needs_assets = pytest.mark.skipif(ASSETS is None, reason="third-party assets not found")


@needs_assets
def test_summary_text(capsys):
    assert main(["check-asset", str(ASSETS / "external" / "CesiumMan.gltf")]) == 0
    out = capsys.readouterr().out
    for text in ("skins: 1", "19 joints", "clips: 1", "#0 animation_0: 2 s, 57 channels", "LINEAR",
                 "1 primitives, 3273 vertices", "POSITION, NORMAL, TEXCOORD_0, JOINTS_0, WEIGHTS_0",
                 "problems: 1", "not summing to 1 (renormalised)"):
        assert text in out, text


@needs_assets
def test_summary_json(capsys):
    assert main(["check-asset", str(ASSETS / "external" / "SimpleSkinning.gltf"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    (clip,) = info["clips"]
    assert clip["name"] == "Take 01"
    assert clip["start"] == pytest.approx(0.04167, rel=1e-6)  # the first key is after 0
    assert info["skins"][0]["joint_count"] == 3 and info["meshes"][0]["skin"] == 0
    assert any("byteStride" in p for p in info["problems"])


@needs_assets
def test_pose_json_matches_the_reference_poses(capsys):
    ref = json.loads((ASSETS / "reference-poses" / "external" / "CesiumMan_gltf.pose.nq.json").read_text())
    times = [p["time"] for p in ref["poses"][:2]]
    assert main(["check-asset", str(ASSETS / "external" / "CesiumMan.gltf"), "--pose", "0",
                 "--times", ",".join(map(str, times)), "--json"]) == 0
    ours = json.loads(capsys.readouterr().out)
    assert [p["time"] for p in ours["poses"]] == times
    for mine, theirs in zip(ours["poses"], ref["poses"]):
        for sm, st in zip(mine["skins"], theirs["skins"]):
            for jm, jt in zip(sm["joints"], st["joints"]):
                assert jm["node"] == jt["node"]
                np.testing.assert_allclose(jm["world"], jt["world"], atol=1e-6)
                np.testing.assert_allclose(jm["skinning"], jt["skinning"], atol=1e-6)
        got = {(v["node"], v["vertex"]): v["skinned_world"] for v in mine["vertices"]}
        for v in theirs["vertices"]:
            np.testing.assert_allclose(got[(v["node"], v["vertex"])], v["skinned_world"], atol=1e-6)


@needs_assets
def test_pose_text_by_clip_name(capsys):
    fox = str(ASSETS / "external" / "Fox.glb")
    assert main(["check-asset", fox, "--pose", "Walk", "--times", "0.25"]) == 0
    out = capsys.readouterr().out
    assert "Fox.glb: Walk" in out and "t = 0.25 s" in out and "b_Hip_01" in out


@needs_assets
def test_unknown_clip_exits_2(capsys):
    assert main(["check-asset", str(ASSETS / "external" / "Fox.glb"), "--pose", "Dance"]) == 2
    err = capsys.readouterr().err
    assert "no clip 'Dance'" in err and "'Survey'" in err


@needs_assets
def test_draco_file_exits_2_unless_meshes_are_skipped(capsys):
    path = str(ASSETS / "external" / "BrainStem-draco.glb")
    assert main(["check-asset", path]) == 2
    err = capsys.readouterr().err
    assert path in err and "/extensionsRequired/0" in err and "KHR_draco_mesh_compression" in err
    assert main(["check-asset", path, "--skip-meshes"]) == 0
    assert "18 joints" in capsys.readouterr().out


def test_invalid_file_exits_2(tmp_path, capsys):
    p = tmp_path / "bad.gltf"
    p.write_text(json.dumps({"asset": {"version": "2.0"}, "nodes": [{"children": [0]}]}))
    assert main(["check-asset", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("anima: error:") and str(p) in err and "/nodes/0/children/0" in err
    assert "Traceback" not in err


def test_bad_times_are_a_usage_error(tmp_path, capsys):
    p = tmp_path / "ok.gltf"
    p.write_text(json.dumps({"asset": {"version": "2.0"}}))
    with pytest.raises(SystemExit) as info:
        main(["check-asset", str(p), "--pose", "0", "--times", "0,x"])
    assert info.value.code == 2 and "comma-separated numbers" in capsys.readouterr().err


def test_authored_clips_show_curves_and_metadata(tmp_path, capsys):
    from test_gltf_write import authored_model

    from anima_app.assets.gltf import write_glb

    path = write_glb(authored_model(), tmp_path / "authored.glb")
    assert main(["check-asset", str(path)]) == 0
    out = capsys.readouterr().out
    assert "curves IKLeftFootWeight, IKRightFootWeight [cyclic, 1.4 m/s, 30 fps]" in out
    assert "#1 Idle: 2 s, 1 channels (rotation 1), LINEAR, curves IKLeftFootWeight\n" in out
    assert "rigid on Spine" in out and "problems: 0 (none)" in out
