"""The committed character files (scenes/characters/*.glb): up to date and deterministic,
they round-trip through our loader, the Khronos validator finds nothing, and three.js's
GLTFLoader (an independent importer) sees the bones, clips and durations we wrote."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from anima_app.anim.clip import sample_curve
from anima_app.anim.skinning import pose_model
from anima_app.assets.characters.roster import CHARACTERS
from anima_app.assets.gltf import glb_bytes, load_gltf, write_glb

ROOT = Path(__file__).resolve().parent.parent
FILES = {n: ROOT / "scenes" / "characters" / f"{n}.glb" for n in CHARACTERS}


def test_committed_files_exist():
    for path in FILES.values():
        assert path.is_file(), f"{path} is missing: run `anima build-assets`"


@pytest.mark.parametrize("name", tuple(CHARACTERS))
def test_committed_glb_is_what_the_generator_writes(built_characters, name, tmp_path):
    """Rebuilt into a temp dir, each file is byte-identical to the committed one: the
    committed files are up to date and the build is deterministic."""
    out = tmp_path / f"{name}.glb"
    write_glb(built_characters[name].model, out)
    assert out.read_bytes() == FILES[name].read_bytes(), (
        f"{FILES[name].name} differs from a fresh build: run `anima build-assets` and commit")
    assert glb_bytes(built_characters[name].model) == out.read_bytes()


def test_build_assets_command_rebuilds_identical_files(tmp_path):
    res = subprocess.run([sys.executable, "-m", "anima_app", "build-assets", "--out", str(tmp_path),
                          "--only", "oldman"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "oldman.glb").read_bytes() == FILES["oldman"].read_bytes()
    assert "oldman.glb" in res.stdout and "49 bones" in res.stdout


def test_build_assets_refuses_unknown_names(tmp_path):
    res = subprocess.run([sys.executable, "-m", "anima_app", "build-assets", "--out", str(tmp_path),
                          "--only", "sheriffs_horse"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert "sheriffs_horse" in res.stderr and "cowboy" in res.stderr and "Traceback" not in res.stderr
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("name", tuple(CHARACTERS))
def test_round_trip_through_our_loader(built_characters, name):
    ours = built_characters[name].model
    m = load_gltf(FILES[name])
    assert m.warnings == ()
    assert len(m.skins) == 1 and len(m.skins[0].joints) == 49
    assert [m.skeleton.names[j] for j in m.skins[0].joints] == list(ours.skeleton.names)
    assert m.extras["character"] == name and "parts" in m.extras
    assert [c.name for c in m.clips] == [c.name for c in ours.clips]
    for a, b in zip(ours.clips, m.clips):
        assert b.cyclic == a.cyclic and b.nominal_speed == pytest.approx(a.nominal_speed)
        assert b.frame_rate == pytest.approx(a.frame_rate) and b.duration == pytest.approx(a.duration, abs=1e-6)
        assert b.extras["frames"] == a.extras["frames"]
        assert b.curve_names == a.curve_names
        t = np.linspace(0, a.duration, 97)
        for ca in a.curves:
            cb = b.curve(ca.name)
            assert cb.interpolation == "CUBICSPLINE"
            assert np.abs(sample_curve(ca, t) - sample_curve(cb, t)).max() < 1e-5
    # a pose through the file equals the pose from the generator (float32 storage)
    c = m.clip("Walk")
    W = pose_model(m, c, c.duration * 0.3)
    sk = ours.skeleton
    from anima_app.anim.clip import sample_clip
    from anima_app.anim.pose import local_to_model
    ref = local_to_model(sk, sample_clip(ours.clip("Walk"), sk, [c.duration * 0.3]).local_matrices())[0]
    idx = [m.skeleton.index(n) for n in sk.names]
    assert np.abs(W[idx, :3, 3] - ref[:, :3, 3]).max() < 1e-5


def test_khronos_validator_finds_nothing(gltf_validator):
    reports = gltf_validator(*FILES.values())
    assert len(reports) == len(FILES)
    for r in reports:
        issues = r["issues"]
        assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, (r["uri"], issues["messages"][:5])


def test_threejs_gltfloader_opens_them(built_characters, node_modules):
    node, mods = node_modules
    if not (mods / "three" / "examples" / "jsm" / "loaders" / "GLTFLoader.js").is_file():
        pytest.skip(f"npm package three not found in {mods}")
    res = subprocess.run([node, str(ROOT / "tests" / "threejs_gltf_summary.mjs"), str(mods),
                          *map(str, FILES.values())], capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr
    summaries = [json.loads(line) for line in res.stdout.splitlines() if line.strip()]
    assert [s["file"] for s in summaries] == [p.name for p in FILES.values()]
    for name, s in zip(FILES, summaries):
        ours = built_characters[name].model
        assert len(s["skinned"]) == 1
        assert s["skinned"][0]["bones"] == list(ours.skeleton.names)
        assert s["triangles"] == built_characters[name].mesh.num_triangles
        assert [a["name"] for a in s["animations"]] == [c.name for c in ours.clips]
        m = load_gltf(FILES[name])
        for a, c in zip(s["animations"], ours.clips):
            assert a["duration"] == pytest.approx(c.duration, abs=1e-6)
            assert a["cubic"], a["name"]
            curves = sorted(t.split(".")[0] for t in a["morphTracks"])
            assert curves == sorted(c.curve_names)
            # three.js poses the bones where we do
            W = pose_model(m, m.clip(c.name), a["probeTime"])
            for bone, p in a["probe"].items():
                assert np.abs(W[m.skeleton.index(bone), :3, 3] - np.array(p)).max() < 1e-5, (a["name"], bone)


def test_build_assets_reports_an_unwritable_folder(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    res = subprocess.run([sys.executable, "-m", "anima_app", "build-assets", "--out", str(blocker / "sub"),
                          "--only", "oldman"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert str(blocker / "sub") in res.stderr and "Traceback" not in res.stderr
