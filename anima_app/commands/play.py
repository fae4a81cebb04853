"""``anima``: the game in a window: menu, controls screen, the test scene.

``anima`` opens a window on the start menu (Start, Controls, Quit: mouse or arrows +
Enter). Start plays the test scene as the sheriff (``anima_app.app.game_app``; the controls
table is on the Controls screen and in docs/app.md); Esc returns to the menu and Start
(Resume) goes on. F12 saves a screenshot as ``./screenshots/anima-YYYYmmdd-HHMMSS.png``
(``--screenshot-dir`` to choose the folder).

``--start`` skips the menu (tests). ``--view NAME`` instead flies a free camera from the
scene's camera preset NAME (mouse to look, W A S D / arrows, E / Space up, Q / C down,
Shift faster, Esc quits): a way to look at the scene without the game.

The loop (``anima_app.loop``) steps the simulation at a fixed 60 Hz and renders each frame
interpolated between the last two simulation states. ``--frames N --screenshot out.png``
runs exactly N frames, each counted as one 60 Hz step (a deterministic run for tests),
saves the last frame and quits. Without a display it exits with status 2 and points to
``anima shot`` and ``xvfb-run -a anima``.
"""

from __future__ import annotations

import argparse

from ..errors import AnimaError
from ..game.freefly import FlyState, FreeFly, camera_view, lerp
from ..input import InputState
from ..loop import SIM_DT, FixedStepLoop, Interpolated
from ..render.context import gl_flush
from ..render.offscreen import save_png
from ..render.quality import APP_DEFAULT, add_quality_argument, resolve_quality
from ..render.scene_render import SceneRender, clip_planes

DEFAULT_SCENE = "scenes/test_scene.json"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", default=DEFAULT_SCENE, help="scene file")
    parser.add_argument("--view", default=None, metavar="NAME",
                        help="no game: fly a free camera from this camera preset of the scene")
    parser.add_argument("--start", action="store_true", help="start in the scene, not on the menu")
    parser.add_argument("--screenshot-dir", default="screenshots", metavar="DIR",
                        help="where F12 saves screenshots (default ./screenshots)")
    parser.add_argument("--hud", action="store_true", help="show the HUD from the start (F2 toggles it)")
    parser.add_argument("--npcs", type=int, default=8, metavar="N", help="townsfolk walking the scene (default 8)")
    parser.add_argument("--size", default="1280x720", metavar="WxH", help="window size (default 1280x720)")
    add_quality_argument(parser, APP_DEFAULT)
    parser.add_argument("--frames", type=int, default=0,
                        help="quit after N frames, each one 60 Hz step (0: run until closed)")
    parser.add_argument("--screenshot", default=None, metavar="PNG", help="save the last frame to this PNG")


class FreeFlyApp:
    """The scene with a free-fly camera: simulation step and render, kept apart.

    ``step(dt)`` takes the next per-step input snapshot from ``inputs`` (anything with
    ``state(step) -> InputState``: the window's live input or an input script) and
    advances the camera; ``prepare(alpha)`` issues the frame's shadow passes before the
    loop's present (``Renderer.prepare``, as the game does) and ``render(alpha)`` draws the
    rest, the camera interpolated between the last two steps. Esc (pressed in a step) sets
    ``quit``.
    """

    def __init__(self, window, scene: SceneRender, renderer, inputs, start: FlyState, fov: float):
        self.window = window
        self.scene = scene
        self.renderer = renderer
        self.inputs = inputs
        self.fly = FreeFly()
        self.state = Interpolated(start)
        self.fov = fov
        self.steps = 0
        self.quit = False
        self._prepared = None   # the view prepare() made for render()

    def step(self, dt: float) -> None:
        inp: InputState = self.inputs.state(self.steps)
        self.steps += 1
        if inp.went_down("ESCAPE"):
            self.quit = True
        self.state.push(self.fly.step(self.state.current, inp, dt))

    def _view(self, alpha: float, target):
        s = self.state.get(alpha, lerp)
        near, far = clip_planes(s.position, self.scene.bounds)
        cam = camera_view(s, fov_y_deg=self.fov, aspect=target.aspect, near=near, far=far)
        return self.scene.frame_view(cam)

    def prepare(self, alpha: float) -> None:
        """The frame's view and its shadow passes, before the present (the lit pass then
        samples the shadow atlas without waiting for the rasteriser)."""
        target = self.window.target
        self._prepared = None
        if target.empty:
            return
        view = self._view(alpha, target)
        self.renderer.prepare(view)
        self._prepared = view

    def render(self, alpha: float) -> None:
        target = self.window.target
        prepared, self._prepared = self._prepared, None
        if target.empty:  # minimised: nothing to draw
            return
        self.renderer.draw(prepared if prepared is not None else self._view(alpha, target), target)


def run(args: argparse.Namespace) -> int:
    from ..commands.shot import parse_size, resolve_scene
    from ..render.renderer import Renderer
    from ..render.window import NO_DISPLAY_HINT, NoDisplayError, Window, display_available

    if not display_available():  # say so before loading anything
        raise NoDisplayError(f"no display (DISPLAY and WAYLAND_DISPLAY are unset): {NO_DISPLAY_HINT}")
    from ..scene import load_scene
    size = parse_size(args.size)
    q, samples = resolve_quality(args)
    if args.frames < 0:
        raise AnimaError(f"--frames must be >= 0, got {args.frames}")
    if args.screenshot and not args.frames:
        raise AnimaError("--screenshot needs --frames N (the frame to save)")
    scene_def = load_scene(resolve_scene(args.scene))   # validate the file before opening a window

    if args.view is None:
        return _run_game(args, scene_def, size, samples, q.settings)
    scripted = args.frames > 0
    with Window(size, "7S-Anima", samples=samples, vsync=not scripted) as window:
        renderer = Renderer(window.ctx, q.settings)
        scene = SceneRender.upload(renderer, scene_def)
        spec = scene.preset(args.view)
        start = FlyState.looking_at(spec.eye, spec.look_at)
        app = FreeFlyApp(window, scene, renderer, window.input, start, spec.fov_deg)
        _run_loop(window, FixedStepLoop(app.step, app.render, prepare=app.prepare), app, args.frames, args.screenshot,
                  lambda path: save_png(window.target.read_rgb(), path))
        renderer.release()
    return 0


def _run_game(args: argparse.Namespace, scene_def, size, samples, settings=None) -> int:
    """The game: GameApp in the window, one fixed-step loop."""
    from pathlib import Path

    from ..app.game_app import AppOptions, GameApp
    from ..render.renderer import Renderer
    from ..render.window import Window

    if not 0 <= args.npcs <= 256:
        raise AnimaError(f"--npcs: 0..256 townsfolk, got {args.npcs}")
    scripted = args.frames > 0
    opts = AppOptions(screenshot_dir=Path(args.screenshot_dir), start=args.start, hud=args.hud, npcs=args.npcs)
    with Window(size, "7S-Anima", samples=samples, vsync=not scripted, capture_mouse=False) as window:
        renderer = Renderer(window.ctx, settings)
        scene = SceneRender.upload(renderer, scene_def)
        app = GameApp(window.ctx, window.target, renderer, scene, window.input, window, opts)
        try:
            _run_loop(window, FixedStepLoop(app.step, app.render, prepare=app.prepare), app, args.frames,
                      args.screenshot, app.save_screenshot, after_frame=app.after_frame)
        finally:
            app.release()
            renderer.release()
    return 0


def _run_loop(window, loop: FixedStepLoop, app, frames: int, screenshot, save, after_frame=None) -> None:
    """The window's frame loop, shared by the game and the free-fly camera: poll, skip while
    minimised (no spinning, no simulated backlog), tick the fixed-step loop (``frames`` > 0:
    exactly one 60 Hz step per frame, then save ``screenshot`` with ``save(path)`` and
    stop); the tick swaps the previous frame between its steps and its render."""
    scripted = frames > 0
    last = window.time()
    while not (window.should_close or app.quit):
        window.poll()
        if window.target.empty:
            window.wait(0.1)
            last = window.time()
            continue
        now = window.time()
        # pipelined: the steps run while the driver still shades the last frame, then the
        # swap shows it, then this frame is drawn and flushed (FixedStepLoop.tick)
        loop.tick(SIM_DT if scripted else now - last, present=window.swap)
        gl_flush()
        last = now
        if after_frame is not None:
            after_frame()
        if scripted and loop.frames >= frames:
            if screenshot:
                out = save(screenshot)
                w, h = window.target.size
                print(f"wrote {out} ({w}x{h}, frame {loop.frames})")
            break
