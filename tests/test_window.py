"""The real ``anima`` window under a virtual X display, and its no-display failure."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from anima_app.render.offscreen import load_png

ROOT = Path(__file__).resolve().parent.parent
SIZE = (320, 180)
VIEW = "ramps"   # sky above, ground below


def _no_display_env() -> dict:
    return {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}


@pytest.mark.window
def test_window_renders_the_scene_under_xvfb(tmp_path):
    if shutil.which("xvfb-run") is None:
        pytest.skip("xvfb-run is not installed (Debian: apt-get install xvfb xauth)")
    out = tmp_path / "window.png"
    r = subprocess.run(
        ["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", sys.executable, "-m", "anima_app",
         "--frames", "120", "--screenshot", str(out), "--size", f"{SIZE[0]}x{SIZE[1]}", "--view", VIEW],
        cwd=ROOT, env=_no_display_env(), capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, f"anima failed under xvfb-run:\n{r.stdout}\n{r.stderr}"
    win = load_png(out)
    assert win.shape == (SIZE[1], SIZE[0], 3)
    assert win.mean() > 40 and win.std() > 10, "the window's frame is black or blank"

    # the same camera rendered headless
    ref_path = tmp_path / "headless.png"
    r2 = subprocess.run([sys.executable, "-m", "anima_app", "shot", "--view", VIEW, "--size",
                         f"{SIZE[0]}x{SIZE[1]}", "--out", str(ref_path)],
                        cwd=ROOT, env=_no_display_env(), capture_output=True, text=True, timeout=120)
    assert r2.returncode == 0, r2.stderr
    ref = load_png(ref_path)
    top, bottom = win[: SIZE[1] // 8].reshape(-1, 3), win[-SIZE[1] // 8:].reshape(-1, 3)
    assert top[:, 2].mean() > top[:, 0].mean() + 10, "no sky (blue) at the top of the window"
    assert bottom[:, 0].mean() > bottom[:, 2].mean() + 30, "no sandy ground at the bottom of the window"
    assert np.abs(top.mean(0) - ref[: SIZE[1] // 8].reshape(-1, 3).mean(0)).max() < 6
    assert np.abs(bottom.mean(0) - ref[-SIZE[1] // 8:].reshape(-1, 3).mean(0)).max() < 6
    diff = np.abs(win.astype(int) - ref.astype(int))
    assert diff.mean() < 3.0 and np.mean(diff.max(-1) > 40) < 0.02, "window and headless renders differ"


def test_without_a_display_anima_exits_2_and_names_the_alternatives():
    r = subprocess.run([sys.executable, "-m", "anima_app", "--frames", "1"], cwd=ROOT, env=_no_display_env(),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert "anima shot" in r.stderr and "xvfb-run -a anima" in r.stderr
    assert "Traceback" not in r.stderr


RESIZE_SCRIPT = r"""
import sys, numpy as np, glfw
from anima_app.render.window import Window
from anima_app.render.renderer import Renderer
from anima_app.render.camera import CameraView
from anima_app.render.frame import Environment, FrameView
sys.path.insert(0, "tests")
from render_meshes import test_scene_meshes

with Window((320, 180), "resize test", samples=4, vsync=False, capture_mouse=False) as w:
    r = Renderer(w.ctx)
    static = r.upload_static(test_scene_meshes())
    def frame():
        cam = CameraView.look((8, 5, 8), (0, 0.5, -2), aspect=w.target.aspect)
        return r.draw(FrameView(cam, Environment(), static), w.target)
    assert frame().drawn and w.target.read_rgb().shape == (180, 320, 3)
    glfw.set_window_size(w._win, 200, 120)
    for _ in range(200):
        w.poll()
        if w.target.size == (200, 120):
            break
        glfw.wait_events_timeout(0.01)
    assert w.target.size == (200, 120), w.target.size
    assert frame().drawn
    img = w.target.read_rgb()
    assert img.shape == (120, 200, 3) and img.std() > 10
    w._on_resize(None, 0, 0)            # what GLFW reports while minimised
    assert not frame().drawn and w.target.read_rgb().shape == (0, 0, 3)
    w._on_resize(None, *w.framebuffer_size)
    assert frame().drawn
    assert w.ctx.error == "GL_NO_ERROR", w.ctx.error
    r.release()
print("ok")
"""


@pytest.mark.window
def test_window_resize_and_minimise_are_safe():
    if shutil.which("xvfb-run") is None:
        pytest.skip("xvfb-run is not installed (Debian: apt-get install xvfb xauth)")
    r = subprocess.run(["xvfb-run", "-a", sys.executable, "-c", RESIZE_SCRIPT], cwd=ROOT, env=_no_display_env(),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stdout + r.stderr
