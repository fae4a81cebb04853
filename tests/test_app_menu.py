"""The app's screens driven by scripted input, headless: menu, controls, scene, Esc back."""

from __future__ import annotations

import numpy as np
import pytest

from anima_app.app.game_app import AppOptions, HeadlessGame
from anima_app.input import InputScript
from anima_app.ui.menu import ControlsScreen, Menu
from tests.ui_pixels import panel_fraction

SIZE = (480, 270)


def script(*events) -> InputScript:
    return InputScript.from_dict({"format": "anima-input", "version": 1, "events": list(events)})


def key(frame, name, action="press"):
    return {"frame": frame, "key": name, "action": action}


def click(frame, x, y):
    return [{"frame": frame, "mouse_pos": [x, y]}, {"frame": frame + 1, "button": "left", "action": "press"}]


@pytest.fixture(scope="module")
def scene_def():
    from anima_app.commands.shot import resolve_scene
    from anima_app.scene import load_scene

    return load_scene(resolve_scene("scenes/test_scene.json"))


def game(gl, scene_def, inputs, tmp_path=None, **kw):
    kw.setdefault("npcs", 0)   # the screens do not need the townsfolk; tests/test_window_e2e.py has them
    opts = AppOptions(screenshot_dir=tmp_path or AppOptions().screenshot_dir, **kw)
    return HeadlessGame(SIZE, inputs, opts, samples=0, ctx=gl, scene_def=scene_def)


def test_keyboard_navigation_controls_start_escape_resume_quit(gl, scene_def, tmp_path):
    inp = script(key(2, "DOWN"), key(4, "ENTER"),          # Controls
                 key(8, "ESCAPE"),                          # back to the menu
                 key(10, "UP"), key(11, "DOWN"), key(12, "UP"), key(14, "ENTER"),   # Start
                 {"frame": 16, "key": "W", "action": "down"}, {"frame": 60, "key": "W", "action": "up"},
                 key(62, "ESCAPE"),                         # menu
                 key(66, "ENTER"),                          # Resume
                 key(70, "ESCAPE"), key(72, "DOWN"), key(73, "DOWN"), key(75, "ENTER"))   # Quit
    with game(gl, scene_def, inp, tmp_path) as g:
        app = g.app
        g.run(2)
        assert app.mode == "menu" and app.menu.selected == 0 and not g.platform.mouse_captured
        menu_rgb = g.rgb()
        assert panel_fraction(menu_rgb) > 0.6
        g.run(3)
        assert app.mode == "controls"
        controls_rgb = g.rgb()
        assert np.abs(controls_rgb.astype(int) - menu_rgb.astype(int)).mean() > 5, "controls look like the menu"
        g.run(4)
        assert app.mode == "menu" and app.session is None
        g.run(6)
        assert app.mode == "menu" and app.loading, "Start shows Loading for a frame first"
        g.run(1)
        assert app.mode == "scene" and app.session is not None and g.platform.mouse_captured
        assert panel_fraction(g.rgb()) < 0.3, "the menu is still drawn over the scene"
        session = app.session
        start = session.player_position.copy()
        g.run(46)
        assert app.mode == "scene"
        walked = float(np.linalg.norm(session.player_position - start))
        assert walked > 0.5, f"W walked only {walked:.2f} m"
        g.run(2)   # Esc
        assert app.mode == "menu" and not g.platform.mouse_captured
        assert app.menu.labels()[0] == "Resume"
        steps = session.steps
        g.run(3)
        assert session.steps == steps, "the game runs on behind the menu"
        g.run(2)   # Resume
        assert app.mode == "scene" and app.session is session and g.platform.mouse_captured
        g.run(10)
        assert app.quit and g.platform.close_requested


def test_mouse_picks_menu_items_and_back(gl, scene_def):
    m = Menu().layout(SIZE)
    c = ControlsScreen().layout(SIZE)
    cx, cy = m["items"][1].center
    bx, by = c["back"].center
    sx, sy = m["items"][0].center
    inp = script(*click(2, cx, cy), *click(6, bx, by), *click(10, sx, sy))
    with game(gl, scene_def, inp) as g:
        g.run(4)
        assert g.app.mode == "controls"
        g.run(4)
        assert g.app.mode == "menu"
        g.run(5)
        assert g.app.mode == "scene"


def test_hover_selects_and_enter_picks_it(gl, scene_def):
    m = Menu().layout(SIZE)
    qx, qy = m["items"][2].center
    inp = script({"frame": 1, "mouse_pos": [qx, qy]}, key(3, "ENTER"))
    with game(gl, scene_def, inp) as g:
        g.run(2)
        assert g.app.menu.selected == 2
        g.run(3)
        assert g.app.quit


def test_f12_saves_numbered_screenshots(gl, scene_def, tmp_path):
    inp = script(key(1, "F12"), key(3, "F12"))
    with game(gl, scene_def, inp, tmp_path) as g:
        g.run(5)
        shots = sorted(tmp_path.glob("anima-*.png"))
        assert len(shots) == 2 and set(shots) == set(g.app.screenshots)
        import re

        assert all(re.fullmatch(r"anima-\d{8}-\d{6}(-\d+)?\.png", p.name) for p in shots), shots
        from anima_app.render.offscreen import load_png

        img = load_png(shots[0])
        assert img.shape == (SIZE[1], SIZE[0], 3) and panel_fraction(img) > 0.6


def test_hud_toggle_and_inspector_release_the_cursor(gl, scene_def):
    inp = script(key(2, "F2"), key(4, "TAB"), key(8, "TAB"), key(10, "F2"),
                 {"frame": 12, "focus": False}, {"frame": 14, "focus": True})
    with game(gl, scene_def, inp, start=True) as g:
        g.run(1)
        assert g.platform.mouse_captured and not g.app.hud_on
        plain = g.rgb()
        g.run(2)
        assert g.app.hud_on
        hud = g.rgb().astype(int)
        tl = (slice(0, SIZE[1] // 3), slice(0, SIZE[0] // 3))
        assert np.abs(hud[tl] - plain[tl].astype(int)).mean() > 10, "no HUD panel at the top left"
        g.run(2)
        assert g.app.inspector_open and not g.platform.mouse_captured
        g.run(4)
        assert not g.app.inspector_open and g.platform.mouse_captured
        g.run(4)
        assert not g.app.hud_on
        assert not g.app.focused and not g.platform.mouse_captured, "focus loss keeps the cursor captured"
        g.run(2)
        assert g.app.focused and g.platform.mouse_captured


def test_minimised_window_draws_nothing_and_takes_no_screenshot(gl, scene_def, tmp_path):
    inp = script(key(1, "F12"), key(4, "F12"))
    with game(gl, scene_def, inp, tmp_path, start=True) as g:
        g.run(1)
        g.hr.target.resize((0, 0))   # what a minimised window's framebuffer is
        g.run(2)
        assert not list(tmp_path.glob("*.png")) and g.app.screenshot_requested
        g.hr.target.resize(SIZE)
        g.run(1)
        assert len(list(tmp_path.glob("*.png"))) == 1
        g.hr.target.resize((200, 500))   # resized: the next frame and screenshot follow
        g.run(2)
        from anima_app.render.offscreen import load_png

        shots = sorted(tmp_path.glob("*.png"), key=lambda p: p.stat().st_mtime)
        assert load_png(shots[-1]).shape == (500, 200, 3)


def test_a_screenshot_that_cannot_be_written_is_reported_and_the_game_goes_on(gl, scene_def, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    inp = script(key(1, "F12"), key(3, "ENTER"))
    with game(gl, scene_def, inp, blocker / "shots") as g:
        g.run(5)
        assert g.app.mode == "scene"
    err = capsys.readouterr().err
    assert "screenshot not saved" in err and str(blocker) in err
