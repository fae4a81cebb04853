"""The fixed-step loop clock and the free-fly camera (deterministic: fixed dt, scripted input)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anima_app.game.freefly import FlyState, FreeFly, camera_view, lerp
from anima_app.input import InputState
from anima_app.loop import SIM_DT, FixedStep, FixedStepLoop, Interpolated


def test_fixed_step_runs_whole_steps_and_carries_the_rest():
    c = FixedStep()
    assert c.advance(SIM_DT * 0.5) == 0 and c.alpha == pytest.approx(0.5)
    assert c.advance(SIM_DT * 0.75) == 1 and c.alpha == pytest.approx(0.25)
    assert c.advance(SIM_DT * 2) == 2 and c.alpha == pytest.approx(0.25)
    # over a second of uneven frames, exactly 60 steps
    c = FixedStep()
    rng = np.random.default_rng(1)
    frames = rng.uniform(0.2, 1.8, 200)
    frames *= 1.0 / frames.sum()
    assert sum(c.advance(f) for f in frames) in (59, 60)
    assert c.steps_total * SIM_DT + c.accumulator == pytest.approx(1.0)


def test_a_long_hitch_is_capped():
    c = FixedStep()
    assert c.max_steps == 15
    assert c.advance(3.0) == 15
    assert c.dropped_time == pytest.approx(3.0 - 0.25, abs=SIM_DT)
    assert 0.0 <= c.alpha < 1.0
    assert c.advance(float("nan")) == 0 and c.advance(-1.0) == 0


def test_loop_calls_step_then_render_with_alpha():
    calls = []
    loop = FixedStepLoop(lambda dt: calls.append(("step", dt)), lambda a: calls.append(("render", a)))
    loop.tick(SIM_DT * 2.5)
    assert [c[0] for c in calls] == ["step", "step", "render"]
    assert calls[0][1] == SIM_DT and calls[-1][1] == pytest.approx(0.5)
    assert loop.frames == 1


def test_pipelined_loop_presents_the_last_frame_between_the_steps_and_the_render():
    calls = []
    loop = FixedStepLoop(lambda dt: calls.append("step"), lambda a: calls.append("render"))
    present = lambda: calls.append("present")  # noqa: E731
    loop.tick(SIM_DT, present)                 # nothing drawn yet: nothing to present
    loop.tick(SIM_DT * 2, present)
    loop.tick(0.0, present)                    # no step due: still one present per frame
    assert calls == ["step", "render", "step", "step", "present", "render", "present", "render"]
    assert loop.frames == 3


def test_prepare_issues_the_frame_s_first_passes_before_the_present():
    """``prepare(alpha)`` (the shadow maps) runs after the steps and before the present, so
    its draws are issued while the driver still shades the previous frame; the render
    draws the rest with the same alpha."""
    calls = []
    loop = FixedStepLoop(lambda dt: calls.append("step"), lambda a: calls.append(("render", a)),
                         prepare=lambda a: calls.append(("prepare", a)))
    present = lambda: calls.append("present")  # noqa: E731
    loop.tick(SIM_DT * 1.25, present)
    loop.tick(SIM_DT, present)
    assert [c if isinstance(c, str) else c[0] for c in calls] == [
        "step", "prepare", "render", "step", "prepare", "present", "render"]
    assert calls[1][1] == calls[2][1] == pytest.approx(0.25)


def test_window_loop_swaps_each_frame_after_its_steps(gl, monkeypatch):
    """play._run_loop: poll, the steps, the swap of the frame drawn before, the render,
    a flush; a scripted run stops after its frames with the last frame unswapped (the
    screenshot reads it)."""
    from types import SimpleNamespace

    from anima_app.commands import play

    calls = []
    flushes = []
    monkeypatch.setattr(play, "gl_flush", lambda: flushes.append(len(calls)))
    window = SimpleNamespace(should_close=False, target=SimpleNamespace(empty=False, size=(4, 4)),
                             poll=lambda: calls.append("poll"), swap=lambda: calls.append("swap"),
                             time=lambda: 0.0, wait=lambda s: None)
    app = SimpleNamespace(quit=False)
    loop = FixedStepLoop(lambda dt: calls.append("step"), lambda a: calls.append("render"))
    play._run_loop(window, loop, app, 3, None, None)
    assert calls == ["poll", "step", "render", "poll", "step", "swap", "render", "poll", "step", "swap", "render"]
    assert flushes == [3, 7, 11]               # after each render


def test_interpolation_between_last_two_states():
    box = Interpolated(0.0)
    box.push(1.0)
    box.push(3.0)
    assert box.get(0.25, lambda a, b, t: a + (b - a) * t) == pytest.approx(1.5)


def keys(*names, dx=0.0, dy=0.0):
    return InputState(keys=frozenset(names), mouse_delta=(dx, dy))


def test_free_fly_moves_where_it_looks_and_shift_is_faster():
    fly = FreeFly(speed=4.0, fast_factor=4.0)
    s = FlyState.looking_at((0, 2, 0), (0, 2, -10))
    assert np.allclose(s.forward, [0, 0, -1]) and np.allclose(s.right, [1, 0, 0])
    w = s
    for _ in range(60):
        w = fly.step(w, keys("W"), SIM_DT)
    assert np.allclose(w.position, [0, 2, -4.0])
    fast = fly.step(s, keys("W", "LEFT_SHIFT"), 1.0)
    assert np.allclose(fast.position, [0, 2, -16.0])
    up = fly.step(s, keys("E"), 1.0)
    assert np.allclose(up.position, [0, 6, 0])
    diag = fly.step(s, keys("W", "D"), 1.0)   # diagonal is not faster
    assert np.linalg.norm(diag.position - s.position) == pytest.approx(4.0)


def test_mouse_turns_and_pitch_is_clamped():
    fly = FreeFly(sensitivity=0.01)
    s = FlyState.looking_at((0, 0, 0), (0, 0, -1))
    right = fly.step(s, keys(dx=100.0), SIM_DT)   # mouse right: turn right (toward +x)
    assert right.forward[0] > 0.8
    up = fly.step(s, keys(dy=-10000.0), SIM_DT)   # far up: stops short of vertical
    assert up.pitch == pytest.approx(math.radians(89.0))
    cam = camera_view(up, fov_y_deg=60, aspect=1.5, near=0.1, far=100)
    assert np.all(np.isfinite(cam.view))


def test_looking_at_round_trips_and_lerp_blends():
    s = FlyState.looking_at((1, 2, 3), (4, 1, -2))
    d = np.subtract((4, 1, -2), (1, 2, 3))
    assert np.allclose(s.forward, d / np.linalg.norm(d))
    a, b = FlyState(np.zeros(3), 0.0, 0.0), FlyState(np.ones(3), 1.0, 0.5)
    m = lerp(a, b, 0.5)
    assert np.allclose(m.position, 0.5) and m.yaw == 0.5 and m.pitch == 0.25


def test_free_fly_app_runs_scripted_input_through_the_loop(gl):
    """The window's app, driven by an input script and a fixed frame time, headless; each
    frame's shadow passes are issued once, by its prepare before the present (draw then
    uses that view and does not prepare again)."""
    from types import SimpleNamespace

    from anima_app.commands.play import FreeFlyApp
    from anima_app.input import InputScript
    from anima_app.render.context import OffscreenTarget
    from anima_app.render.renderer import Renderer
    from anima_app.render.scene_render import SceneRender
    from anima_app.resources import scene_path
    from anima_app.scene import load_scene

    script = InputScript.from_dict({"format": "anima-input", "version": 1, "events": [
        {"frame": 0, "key": "W", "action": "down"},
        {"frame": 30, "key": "W", "action": "up"},
        {"frame": 40, "key": "ESCAPE", "action": "press"},
    ]})
    renderer = Renderer(gl)
    scene = SceneRender.upload(renderer, load_scene(scene_path("scenes/test_scene.json")))
    window = SimpleNamespace(target=OffscreenTarget(gl, (64, 36), samples=0))
    start = FlyState.looking_at((0.0, 2.0, 10.0), (0.0, 2.0, 0.0))
    app = FreeFlyApp(window, scene, renderer, script, start, 60.0)
    prepared = []
    real_prepare = renderer.prepare
    renderer.prepare = lambda view: (prepared.append(view), real_prepare(view))[1]
    loop = FixedStepLoop(app.step, app.render, prepare=app.prepare)
    frames = 0
    while not app.quit and frames < 100:
        loop.tick(SIM_DT)
        frames += 1
    assert frames == 41 and app.steps == 41          # Esc pressed in step 40 ends the run
    assert len(prepared) == frames                   # once a frame: draw used the prepared view
    assert np.allclose(app.state.current.position, [0.0, 2.0, 10.0 - 4.0 * 30 / 60])
    assert window.target.read_rgb().std() > 5        # it rendered the scene
    window.target.release()
    scene.static.release()
    renderer.release()
