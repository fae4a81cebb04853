"""``anima shot --character``: posed characters headless, turntables, clear errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from anima_app.assets.gltf import load_gltf
from anima_app.cli import main
from anima_app.commands.shot_character import facing_yaw, render_character
from anima_app.render.offscreen import load_png

ROOT = Path(__file__).resolve().parent.parent
CHARACTERS = sorted((ROOT / "scenes" / "characters").glob("*.glb"))
COWBOY = ROOT / "scenes" / "characters" / "cowboy.glb"


def _ground_share(panel: np.ndarray) -> float:
    """Fraction of a panel's pixels that differ from the plain ground-and-sky rows' median colour."""
    ref = np.median(panel[-3:].reshape(-1, 3), axis=0)
    lower = panel[panel.shape[0] // 3:]
    return float((np.abs(lower.astype(int) - ref).sum(axis=2) > 40).mean())


def test_turntable_png_has_four_views_each_showing_the_character(tmp_path, capsys):
    out = tmp_path / "t.png"
    assert main(["shot", "--character", str(COWBOY), "--clip", "Walk", "--time", "0.4", "--turntable",
                 "--size", "320x160", "--samples", "0", "--out", str(out)]) == 0
    assert "4 views of 80x160" in capsys.readouterr().out
    img = load_png(out)
    assert img.shape == (160, 320, 3)
    panels = [img[:, i * 80:(i + 1) * 80] for i in range(4)]
    for p in panels:
        assert _ground_share(p) > 0.03
    # front and back differ (the star, the face) while front and right differ in silhouette
    assert np.abs(panels[0].astype(int) - panels[2]).mean() > 2
    assert np.abs(panels[0].astype(int) - panels[1]).mean() > 2


@pytest.mark.parametrize("path", CHARACTERS, ids=[p.stem for p in CHARACTERS])
def test_every_clip_of_our_characters_renders(path, gl_ctx):
    model = load_gltf(path)
    assert len(model.clips) >= 10
    for clip in model.clips:
        shot = render_character(model, clip, 0.5 * clip.duration, (48, 64), samples=0, turntable=True, ctx=gl_ctx,
                                shadow_map=256)
        assert shot.rgb.shape == (64, 192, 3)
        for i in range(4):
            assert _ground_share(shot.rgb[:, i * 48:(i + 1) * 48]) > 0.03, (path.stem, clip.name, i)


@pytest.mark.parametrize("name, clip, scaled", [("Fox.glb", "Run", True), ("Soldier.glb", "Walk", False),
                                                ("RobotExpressive.glb", "Walking", True),
                                                ("CesiumMan.gltf", None, False)])
def test_external_models_are_framed_by_their_posed_bounds(name, clip, scaled, shared_dir, gl_ctx):
    model = load_gltf(shared_dir / "assets" / "external" / name)
    c = model.clip(clip) if clip else model.clips[0]
    shot = render_character(model, c, 0.5 * c.duration, (96, 96), samples=0, ctx=gl_ctx, shadow_map=256)
    assert (shot.scale != 1.0) == scaled
    share = _ground_share(shot.rgb)
    assert 0.05 < share < 0.9   # in view, not a speck and not filling the frame


def test_facing_is_detected():
    assert facing_yaw(load_gltf(COWBOY)) == 0.0


def test_facing_of_models_that_face_away(shared_dir):
    ext = shared_dir / "assets" / "external"
    assert facing_yaw(load_gltf(ext / "Soldier.glb")) == 180.0      # Mixamo: faces -Z
    assert facing_yaw(load_gltf(ext / "CesiumMan.gltf")) == 90.0    # COLLADA: faces -X
    assert facing_yaw(load_gltf(ext / "Fox.glb")) == 0.0


@pytest.mark.parametrize("argv, message", [
    (["--character", "no/such.glb"], "character file not found: no/such.glb"),
    (["--character", str(COWBOY), "--clip", "Dance"], "no clip named 'Dance'; the clips are: 'StandingStill'"),
    (["--character", str(COWBOY), "--time", "-1"], "--time: must be a finite number of seconds >= 0"),
    (["--character", str(COWBOY), "--time", "abc"], "--time: expected a number of seconds"),
    (["--character", str(COWBOY), "--turntable", "--size", "3x100"], "too narrow for 4 views"),
])
def test_bad_character_options_are_clear_errors(argv, message, capsys, tmp_path):
    assert main(["shot", *argv, "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("anima: error: ") and message in err and "Traceback" not in err


def test_not_a_gltf_file_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"not a glb at all")
    assert main(["shot", "--character", str(bad), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "bad.glb" in err and "Traceback" not in err
