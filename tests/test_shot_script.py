"""``anima shot --script``: a scripted game session rendered headless, from its own camera."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from anima_app.cli import main
from anima_app.commands.shot_script import frame_paths, parse_frames
from anima_app.errors import AnimaError
from anima_app.render.offscreen import load_png
from tests.scripting import Script

ROOT = Path(__file__).resolve().parent.parent


def test_frame_lists():
    assert parse_frames("30", 0) == [30]
    assert parse_frames("90,30,60,30", 0) == [30, 60, 90]
    assert parse_frames("0:240:60", 0) == [0, 60, 120, 180, 240]
    assert parse_frames(None, 121) == [121]
    for bad in ("", "a", "-3", "1,,2", "0:10:0", "1:2"):
        with pytest.raises(AnimaError, match="--frames"):
            parse_frames(bad, 0)
    assert [p.name for p in frame_paths(Path("o/walk.png"), [5, 30])] == ["walk_0005.png", "walk_0030.png"]
    assert frame_paths(Path("o/walk.png"), [5]) == [Path("o/walk.png")]


@pytest.mark.parametrize("argv, message", [
    (["--script", "no/such.json"], "--script: input script not found"),
    (["--frames", "x"], "--frames: expected"),
    (["--npcs", "-1"], "--npcs: 0..256"),
    (["--spawn", "1,2,3"], "--spawn: expected X,Y,Z,YAW"),
    (["--ik", "magic"], "--ik: the foot-IK method is one of none, raycast, thesis, full"),
])
def test_bad_options_are_clear_errors(argv, message, tmp_path, capsys):
    script = Script().hold("W", 0, 10).save(tmp_path / "s.json")
    if argv[0] != "--script":
        argv = ["--script", str(script), *argv]
    assert main(["shot", *argv, "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_a_bad_script_names_the_file_and_the_event(tmp_path, capsys):
    p = tmp_path / "bad.json"
    p.write_text(json.dumps({"format": "anima-input", "version": 1,
                             "events": [{"frame": 0, "key": "W", "action": "down"}, {"frame": -2, "key": "W"}]}))
    assert main(["shot", "--script", str(p), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "bad.json" in err and "/events/1" in err


def test_frames_of_a_scripted_walk_one_png_each_and_a_strip(tmp_path, capsys):
    """Walk forward, F1 at 20 and 40: frames 10, 30 and 50 are third person, first person and
    the foot view, each a different picture; the strip holds the three side by side."""
    script = Script().hold("W", 0, 60).press(20, "F1").press(40, "F1").save(tmp_path / "walk.json")
    out = tmp_path / "walk.png"
    args = ["shot", "--script", str(script), "--frames", "10,30,50", "--size", "64x36", "--samples", "0"]
    assert main([*args, "--out", str(out)]) == 0
    imgs = [load_png(tmp_path / f"walk_{f:04d}.png") for f in (10, 30, 50)]
    assert all(i.shape == (36, 64, 3) for i in imgs)
    diffs = [np.abs(a.astype(int) - b.astype(int)).mean() for a, b in ((imgs[0], imgs[1]), (imgs[1], imgs[2]))]
    assert min(diffs) > 5.0, "each view is a different picture"
    assert "ran 50 steps" in capsys.readouterr().out
    strip = tmp_path / "strip.png"
    assert main([*args, "--strip", "--out", str(strip)]) == 0
    s = load_png(strip)
    assert s.shape == (36, 3 * 64 + 2 * 4, 3)
    assert np.array_equal(s[:, :64], imgs[0]) and np.array_equal(s[:, -64:], imgs[2])


def test_camera_flag_starts_in_that_view(tmp_path):
    script = Script().hold("W", 0, 30).save(tmp_path / "w.json")
    a, b = tmp_path / "third.png", tmp_path / "foot.png"
    base = ["shot", "--script", str(script), "--frames", "20", "--size", "64x36", "--samples", "0"]
    assert main([*base, "--out", str(a)]) == 0
    assert main([*base, "--camera", "foot", "--out", str(b)]) == 0
    assert np.abs(load_png(a).astype(int) - load_png(b).astype(int)).mean() > 5.0


def test_ik_and_debug_flags_in_the_foot_view(tmp_path):
    """Standing across the two crates (thesis fig. 7.8) in the foot view: ``--ik none`` (FK)
    and ``--ik full`` are different pictures (the foot on the higher crate is lifted onto
    it); ``--debug`` adds the debug lines' colours (the casts' yellow and the boxes' green),
    which neither has."""
    script = Script().hold("F2", 58, 59).save(tmp_path / "stand.json")  # (an event the session ignores: it stands)
    base = ["shot", "--script", str(script), "--frames", "60", "--size", "320x240", "--samples", "0",
            "--spawn", "6,0.2,0,0", "--camera", "foot"]
    out = {}
    for tag, extra in (("none", ["--ik", "none"]), ("full", ["--ik", "full"]), ("debug", ["--debug"])):
        assert main([*base, *extra, "--out", str(tmp_path / f"{tag}.png")]) == 0
        out[tag] = load_png(tmp_path / f"{tag}.png").astype(int)
    assert np.abs(out["none"] - out["full"]).mean() > 0.5

    def debug_pixels(img):
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        green = (g > 150) & (r < 110) & (b < 110)   # FootIKDebug's GREEN boxes
        yellow = (r > 170) & (g > 170) & (b < 90)    # YELLOW cast paths
        return int(green.sum()), int(yellow.sum())

    assert debug_pixels(out["full"]) == (0, 0) and debug_pixels(out["none"]) == (0, 0)
    green, yellow = debug_pixels(out["debug"])
    assert green > 20 and yellow > 20, (green, yellow)


def test_ik_and_debug_need_a_script(tmp_path, capsys):
    for flag in (["--ik", "full"], ["--debug"]):
        assert main(["shot", *flag, "--out", str(tmp_path / "x.png")]) == 2
        err = capsys.readouterr().err
        assert flag[0] in err and "--script" in err and "Traceback" not in err
