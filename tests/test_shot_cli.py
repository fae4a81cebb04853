"""``anima shot``: option errors, real screenshots, no display needed."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from anima_app.cli import main
from anima_app.render.offscreen import load_png

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "scenes" / "test_scene.json"


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--eye", "1,2"], "--eye: expected three finite numbers"),
        (["--eye", "1,2,x", "--look-at", "0,0,0"], "--eye: expected three finite numbers"),
        (["--eye", "1,2,3", "--look-at", "nan,0,0"], "--look-at: expected three finite numbers"),
        (["--size", "640"], "--size: expected WIDTHxHEIGHT"),
        (["--size", "0x360"], "--size: 0x360 is out of range"),
        (["--size", "100000x100000"], "out of range"),
        (["--samples", "99"], "--samples: MSAA samples must be"),
        (["--fov", "0"], "--fov: the vertical field of view must be"),
        (["--scene", "no/such/scene.json"], "scene file not found"),
        # an option of another way of shooting would do nothing: an error, not ignored
        (["--npcs", "3"], "--npcs applies only with --script"),
        (["--spawn", "1,0,2,90"], "--spawn applies only with --script"),
        (["--frames", "10", "--strip"], "--frames, --strip apply only with --script"),
        (["--camera", "foot"], "--camera applies only with --script"),
        (["--clip", "Walk"], "--clip applies only with --character"),
        (["--time", "1", "--script", "x.json"], "--time applies only with --character"),
        (["--skinning", "dqs"], "--skinning applies with --character or --script"),
        (["--script", "x.json", "--character", "y.glb"], "cannot be used together"),
    ],
)
def test_bad_options_are_clear_errors(argv, message, capsys):
    assert main(["shot", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("anima: error: ") and message in err and "Traceback" not in err


def test_unknown_view_lists_the_presets(capsys):
    assert main(["shot", "--scene", str(SCENE), "--view", "no_such_view"]) == 2
    err = capsys.readouterr().err
    assert "unknown view 'no_such_view'" in err and "overview" in err


def test_eye_equal_to_look_at_is_an_error(capsys):
    assert main(["shot", "--scene", str(SCENE), "--eye", "1,2,3", "--look-at", "1,2,3"]) == 2
    assert "must differ" in capsys.readouterr().err


def test_shot_with_eye_and_look_at_writes_the_png(tmp_path, capsys):
    out = tmp_path / "sub" / "shot.png"
    assert main(["shot", "--scene", str(SCENE), "--eye", "0,25,30", "--look-at", "0,0,0",
                 "--size", "96x64", "--samples", "0", "--out", str(out)]) == 0
    img = load_png(out)
    assert img.shape == (64, 96, 3) and img.std() > 10
    assert "wrote" in capsys.readouterr().out


def test_negative_vectors_parse_without_equals_sign(tmp_path):
    out = tmp_path / "neg.png"
    assert main(["shot", "--scene", str(SCENE), "--eye", "-6,1.2,-11", "--look-at", "-14,0.6,-15",
                 "--size", "32x18", "--samples", "0", "--out", str(out)]) == 0
    assert load_png(out).shape == (18, 32, 3)


def test_shot_runs_without_any_display(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    out = tmp_path / "nodisplay.png"
    r = subprocess.run([sys.executable, "-m", "anima_app", "shot", "--view", "overview", "--size", "80x45",
                        "--out", str(out)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    img = load_png(out)
    assert img.shape == (45, 80, 3) and len(np.unique(img.reshape(-1, 3), axis=0)) > 20
