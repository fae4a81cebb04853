"""End to end in a real window: ``anima`` under xvfb-run, driven by xdotool, checked on
its F12 screenshots (tests/window_e2e_driver.py sends the events)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from anima_app.render.offscreen import load_png
from tests.ui_pixels import mean_abs_diff, panel_fraction, white_near_centre

ROOT = Path(__file__).resolve().parent.parent


def _player(state: str) -> np.ndarray:
    part = next(p for p in state.split(", ") if p.startswith("player "))
    return np.array([float(v) for v in part[len("player "):].split(",")])


@pytest.mark.window
def test_real_window_menu_walk_views_aim_inspector_escape(tmp_path):
    missing = [t for t in ("xvfb-run", "xdotool") if shutil.which(t) is None]
    if missing:
        pytest.skip(f"{' and '.join(missing)} not installed (Debian: apt-get install xvfb xauth xdotool)")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", sys.executable,
                        str(ROOT / "tests" / "window_e2e_driver.py"), str(tmp_path)],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    res = json.loads(r.stdout.strip().splitlines()[-1])
    assert res["error"] is None, f"{res['error']}\n{res['stderr']}"
    steps = {s["name"]: s for s in res["steps"] if not s["name"].startswith(("fullscreen", "windowed", "turning"))}
    # (repeated names, e.g. "walk" while W is held: the last one counts)
    keep = os.environ.get("ANIMA_E2E_KEEP")
    if keep:   # a strip of the screenshots for a person to look at
        Path(keep).mkdir(parents=True, exist_ok=True)
        for k, s in enumerate(res["steps"]):   # every step in order (a repeated name too)
            shutil.copy(s["path"], Path(keep) / f"{k:02d}-{s['name'].replace(' ', '_')}.png")
    img = {name: load_png(s["path"]) for name, s in steps.items()}
    state = {name: s["state"] for name, s in steps.items()}

    # the menu, the controls screen and back
    assert state["menu"] == "menu" and panel_fraction(img["menu"]) > 0.6
    assert state["controls"] == "controls" and panel_fraction(img["controls"]) > 0.5
    assert mean_abs_diff(img["controls"], img["menu"]) > 5
    assert state["back_to_menu"] == "menu"
    # Enter starts the scene
    assert state["start"].startswith("scene, third-person"), state["start"]
    assert panel_fraction(img["start"]) < 0.35
    # W walks forward: the player moved, and the picture with it
    moved = np.linalg.norm((_player(state["walk"]) - _player(state["start"]))[[0, 2]])
    assert moved > 0.5, f"W moved the player only {moved:.2f} m ({state['start']} -> {state['walk']})"
    assert mean_abs_diff(img["walk"], img["start"]) > 1.0
    # F1 cycles the views, each a different picture
    assert "first-person" in state["first_person"] and "foot-view" in state["foot_view"]
    assert "third-person" in state["third_person"]
    assert mean_abs_diff(img["first_person"], img["stopped"]) > 4
    assert mean_abs_diff(img["foot_view"], img["first_person"]) > 4
    # mouse motion turns the camera (toward the platforms and their townsfolk)
    assert mean_abs_diff(img["townsfolk"], img["third_person"]) > 4
    # the right mouse button aims: the state says so and the reticle is drawn at the centre
    assert "aim R" in state["aim"] and "aim" not in state["aim_released"]
    assert white_near_centre(img["aim"]) > 20 > white_near_centre(img["aim_released"]) - 20
    assert white_near_centre(img["aim"]) > 2 * white_near_centre(img["aim_released"]) + 10
    # Tab opens the inspector on the right
    assert "inspector" in state["inspector"] and "inspector" not in state["inspector_closed"]
    h, w, _ = img["inspector"].shape
    right = (slice(None), slice(int(w * 0.7), None))
    assert mean_abs_diff(img["inspector"][right], img["inspector_closed"][right]) > 15
    # F11: fullscreen takes the virtual screen's size (1024x768), F11 again the window's
    assert tuple(res["fullscreen_sizes"][-1]) == (1024, 768), res["fullscreen_sizes"]
    assert tuple(res["windowed_sizes"][-1]) == (640, 360), res["windowed_sizes"]
    # Esc returns to the menu; Quit ends the app
    assert state["escape_menu"] == "menu" and panel_fraction(img["escape_menu"]) > 0.6
    assert res["returncode"] == 0, res["stderr"]
    # (no wall-clock assertion: speed is measured by `anima bench`, and the subprocess
    # timeout above guards against a hang)
