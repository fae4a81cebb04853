"""The game application: menu -> controls / the scene, with HUD, inspector and screenshots.

``GameApp`` is the whole app above the window: it takes one input snapshot per simulation
step (``step(dt)``) and draws a frame (``render(alpha)``) into a render target, so the
same object runs in the GLFW window (``anima``), headless under tests, and in
``anima bench frame``. The platform (the window, or :class:`HeadlessPlatform`) does what
only a window can: capture the cursor, toggle fullscreen, close.

Screens (``mode``):

* ``menu``: Start (Resume once a game runs), Controls, Quit (``anima_app.ui.menu``); the
  scene is drawn dimmed behind it (the overview preset until a game starts);
* ``controls``: SPEC's controls table; Esc, Enter, Backspace or Back return to the menu;
* ``scene``: the game session (``anima_app.game.session``), paused while in the menu.
  F1 cycles the views (the session's), F2 the HUD, F3 the foot-IK debug lines, Tab the
  inspector, Esc back to the menu.

Everywhere: F11 toggles fullscreen, F12 saves a screenshot of the next frame as
``<screenshot_dir>/anima-YYYYmmdd-HHMMSS.png`` (``-2``, ``-3``... if that name exists) and
prints its path.

Cursor: captured (hidden, mouse look) in the scene; released in the menu, on the controls
screen, while the inspector is open and while the window has no focus. Focus loss pauses
input: the held keys and buttons are released (``anima_app.input``) and mouse motion is
ignored until focus returns.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from ..errors import AnimaError
from ..input import InputState
from ..render.context import gl_flush
from ..render.offscreen import save_png
from ..render.scene_render import clip_planes
from ..ui.draw import UiRenderer
from ..ui.hud import FrameStats, draw_hud, draw_reticle, hud_lines, player_info
from ..ui.menu import ControlsScreen, Menu

HUD_KEY, DEBUG_KEY, INSPECTOR_KEY = "F2", "F3", "TAB"
FULLSCREEN_KEY, SCREENSHOT_KEY = "F11", "F12"
DEFAULT_SCREENSHOT_DIR = "screenshots"
CONTACTS_TOGGLE = "characters keep apart"   # the inspector's switch of GameSession.characters_collide


class HeadlessPlatform:
    """The platform of a headless run: records what a window would have done."""

    def __init__(self):
        self.mouse_captured = False
        self.fullscreen = False
        self.close_requested = False
        self.captures: list[bool] = []

    def capture_mouse(self, on: bool) -> None:
        self.mouse_captured = bool(on)
        self.captures.append(bool(on))

    def toggle_fullscreen(self) -> None:
        self.fullscreen = not self.fullscreen

    def request_close(self) -> None:
        self.close_requested = True

    def pointer_scale(self) -> tuple[float, float]:
        return 1.0, 1.0


@dataclass
class AppOptions:
    screenshot_dir: Path = Path(DEFAULT_SCREENSHOT_DIR)
    start: bool = False         # start in the scene (tests), not on the menu
    hud: bool = False
    debug: bool = False
    npcs: int = 8                # townsfolk (anima_app.game.npc's cast, in order)
    menu_view: str = "overview"


class GameApp:
    def __init__(self, ctx, target, renderer, scene_render, inputs, platform=None,
                 options: AppOptions | None = None, session_factory=None):
        from ..anim import foot_kernels
        from .characters import CharacterDrawer, build_session

        foot_kernels.prepare_in_background()  # (compiled behind the menu: ~20 s on a machine's first run)
        self.ctx = ctx
        self.target = target
        self.renderer = renderer
        self.scene = scene_render
        self.inputs = inputs
        self.platform = platform or HeadlessPlatform()
        self.options = options or AppOptions()
        self._factory = session_factory or (
            lambda on_escape: build_session(scene_render.scene, on_escape=on_escape, npcs=self.options.npcs))
        self.ui = UiRenderer(ctx, renderer.shaders)
        self.drawer = CharacterDrawer(renderer)
        self.menu = Menu()
        self.controls = ControlsScreen()
        self.mode = "menu"
        self.session = None
        self.stats = FrameStats()
        self.toggles = {"HUD (F2)": [bool(self.options.hud)], "foot-IK debug lines (F3)": [bool(self.options.debug)],
                        CONTACTS_TOGGLE: [True]}
        self.inspector_open = False
        self.imgui = None
        self.inspector = None
        self.steps = 0
        self.quit = False
        self.screenshot_requested = False
        self.screenshots: list[Path] = []
        self.last_update_s = 0.0
        self.last_render_s = 0.0
        self._update_acc = 0.0
        self._prepared = None   # the view prepare() made for render()
        self._prepare_s = 0.0
        self._pointer = None
        self.focused = True
        self.loading = False
        if self.options.start:
            self.start()
        self._sync_cursor()

    # ---- state --------------------------------------------------------------------------
    @property
    def hud_on(self) -> bool:
        return self.toggles["HUD (F2)"][0]

    @property
    def debug_on(self) -> bool:
        return self.toggles["foot-IK debug lines (F3)"][0]

    def start(self) -> None:
        """Start (or resume) the game."""
        self.loading = False
        if self.session is None:
            self.session = self._factory(self.open_menu)
        self.mode = "scene"
        self.menu.resume = True

    def open_menu(self) -> None:
        self.mode = "menu"
        self.inspector_open = False

    def _sync_cursor(self) -> None:
        want = self.mode == "scene" and not self.inspector_open and self.focused
        if want != bool(self.platform.mouse_captured):
            self.platform.capture_mouse(want)

    def _pointer_px(self, inp: InputState):
        if inp.mouse_pos is None or self.platform.mouse_captured:
            return None
        sx, sy = self.platform.pointer_scale()
        return inp.mouse_pos[0] * sx, inp.mouse_pos[1] * sy

    # ---- simulation step ----------------------------------------------------------------
    def step(self, dt: float) -> None:
        t0 = time.perf_counter()
        inp = self.inputs.state(self.steps)
        self.steps += 1
        self.stats.step()
        self.focused = inp.focused
        pointer = self._pointer = self._pointer_px(inp)
        if inp.went_down(FULLSCREEN_KEY):
            self.platform.toggle_fullscreen()
        if inp.went_down(SCREENSHOT_KEY):
            self.screenshot_requested = True
        size = self.target.size
        if self.loading:   # Start was picked: the menu showed "Loading" for a frame, build now
            self.start()
        elif self.mode == "menu":
            action = self.menu.update(inp, size, pointer)
            if action == "start":
                if self.session is None:
                    self.loading = True   # building the session takes seconds: say so first
                else:
                    self.start()
            elif action == "controls":
                self.mode = "controls"
            elif action == "quit":
                self.quit = True
                self.platform.request_close()
        elif self.mode == "controls":
            if self.controls.update(inp, size, pointer) == "back":
                self.mode = "menu"
        else:
            self._scene_step(inp, pointer)
        self._sync_cursor()
        self._update_acc += time.perf_counter() - t0

    def _scene_step(self, inp: InputState, pointer) -> None:
        if inp.went_down(HUD_KEY):
            self.toggles["HUD (F2)"][0] = not self.hud_on
        if inp.went_down(DEBUG_KEY):
            self.toggles["foot-IK debug lines (F3)"][0] = not self.debug_on
            self._set_debug(self.debug_on)
        if inp.went_down(INSPECTOR_KEY):
            self.inspector_open = not self.inspector_open
        game_inp = inp
        if self.inspector_open:
            self._ensure_inspector()
            self.imgui.feed(inp, pointer)
            # the inspector has the mouse; the keyboard still walks unless ImGui wants it
            game_inp = dataclasses.replace(inp, mouse_delta=(0.0, 0.0), buttons=frozenset(),
                                           buttons_pressed=frozenset(), buttons_released=frozenset())
            if self.imgui.wants_keyboard:
                game_inp = dataclasses.replace(game_inp, keys=frozenset(), pressed=frozenset(
                    k for k in inp.pressed if k == "ESCAPE"))
        if not inp.focused or not self.platform.mouse_captured and not self.inspector_open:
            game_inp = dataclasses.replace(game_inp, mouse_delta=(0.0, 0.0))
        self.session.characters_collide = self.toggles[CONTACTS_TOGGLE][0]
        self.session.step(game_inp)

    def _set_debug(self, on: bool) -> None:
        anim = getattr(self.session, "animation", None)
        if anim is not None:
            anim.debug = bool(on)

    def _ensure_inspector(self) -> None:
        if self.imgui is not None:
            return
        from ..ui.imgui_layer import ImguiLayer
        from ..ui.inspector import InspectedCharacter, Inspector

        self.imgui = ImguiLayer(self.ctx, self.renderer.shaders)
        chars = []
        anim = getattr(self.session, "animation", None)
        for row in range(len(anim) if anim is not None else 0):
            g, k = anim.animator(row)
            model = anim.model_of(row)
            name = "player" if row == self.session.player.row else f"townsfolk {row}"
            chars.append(InspectedCharacter(f"{name} ({getattr(model, 'name', '')})", anim.settings(row), g, k,
                                            tuple(g.bank.curve_names)))
        layers = tuple(getattr(self.scene.scene, "layers", ()) or ())
        self.inspector = Inspector(chars, self.toggles, layers)

    # ---- frame ----------------------------------------------------------------------------
    def frame_view(self, alpha: float):
        target = self.target
        if self.session is not None:
            pose = self.session.camera_pose(alpha)
            near, far = clip_planes(pose.eye, self.scene.bounds)
            cam = pose.view(target.aspect, near, far)
            kw = {"characters": self.drawer.drawables(self.session, alpha, cam, target.size[1])}
            if self.debug_on:
                lines = self._debug_lines()
                if lines is not None:
                    kw["lines"], kw["line_colors"] = lines
            return self.scene.frame_view(cam, **kw)
        spec = self.scene.cameras.get(self.options.menu_view) or next(iter(self.scene.cameras.values()), None)
        if spec is None:
            from ..render.camera import CameraView

            cam = CameraView.look((10, 8, 10), (0, 0, 0), aspect=target.aspect)
        else:
            cam = self.scene.camera(spec, target.aspect)
        return self.scene.frame_view(cam)

    def _debug_lines(self):
        anim = getattr(self.session, "animation", None)
        if anim is None:
            return None
        if not anim.debug:   # F3 turned on before the game started
            anim.debug = True
            return None
        segs, cols = anim.debug_lines()
        return (segs, cols) if len(segs) else None

    def prepare(self, alpha: float) -> None:
        """This frame's view and the passes before its lit one (``Renderer.prepare``: the
        shadow maps), before the loop's present; ``render`` draws the rest."""
        t0 = time.perf_counter()
        self._prepared = None
        if self.target.empty:
            return
        view = self.frame_view(alpha)
        self.renderer.prepare(view)
        self._prepared = view
        self._prepare_s = time.perf_counter() - t0

    def render(self, alpha: float) -> None:
        t0 = time.perf_counter()
        target = self.target
        view, self._prepared = self._prepared, None
        prepare_s, self._prepare_s = self._prepare_s, 0.0
        if target.empty:   # minimised
            return
        self.renderer.draw(view if view is not None else self.frame_view(alpha), target)
        batch = self.ui.begin(target.size)
        if self.mode == "scene":
            if self.hud_on:
                draw_hud(batch, hud_lines(self.stats, player_info(self.session)))
            if self._aiming() and self.session.camera_mode != 2:   # no reticle in the foot view
                draw_reticle(batch, self._reticle_px())
        elif self.mode == "menu":
            self.menu.draw(batch, loading=self.loading)
        else:
            self.controls.draw(batch)
        self.ui.draw(batch, target)
        if self.mode == "scene" and self.inspector_open:
            self._ensure_inspector()
            self.imgui.new_frame(target.size, 1.0 / 60.0)
            self.inspector.draw(target.size)
            self.imgui.render(target)
        self.last_update_s, self._update_acc = self._update_acc, 0.0
        self.last_render_s = prepare_s + time.perf_counter() - t0
        self.stats.frame(self.last_update_s, self.last_render_s)

    def _aiming(self) -> bool:
        aim = getattr(self.session, "aim", None)
        return bool(aim.active) if aim is not None else bool(self.session.player.aiming)

    def _reticle_px(self):
        """Where the session's aim state puts the reticle (NDC -> pixels), else the centre."""
        aim = getattr(self.session, "aim", None)
        ndc = getattr(aim, "reticle_ndc", None)
        if ndc is None:
            return None
        w, h = self.target.size
        return (float(ndc[0]) + 1.0) * 0.5 * w, (1.0 - float(ndc[1])) * 0.5 * h

    def after_frame(self) -> Path | None:
        """Save the screenshot asked for (call after render, before swapping buffers)."""
        if not self.screenshot_requested or self.target.empty:
            return None
        self.screenshot_requested = False
        try:
            path = self.save_screenshot()
        except AnimaError as exc:   # a bad --screenshot-dir must not end the game
            print(f"anima: screenshot not saved: {exc}", file=sys.stderr, flush=True)
            return None
        print(f"screenshot: {path} [{self.describe()}]", flush=True)
        return path

    def describe(self) -> str:
        """One line of what the app shows (printed with each F12 screenshot)."""
        parts = [self.mode]
        s = self.session
        if self.mode == "scene" and s is not None:
            p = s.player_position
            parts.append(s.camera_mode.name.lower().replace("_", "-"))
            parts.append("player {:.3f},{:.3f},{:.3f}".format(*(float(v) for v in p)))
            if s.player.aiming:
                parts.append("aim " + ("L" if s.player.aim_left else "") + ("R" if s.player.aim_right else ""))
            if self.inspector_open:
                parts.append("inspector")
            if self.hud_on:
                parts.append("hud")
        return ", ".join(parts)

    def save_screenshot(self, path: str | Path | None = None) -> Path:
        if path is None:
            d = Path(self.options.screenshot_dir)
            stem = "anima-" + datetime.now().strftime("%Y%m%d-%H%M%S")
            path = d / f"{stem}.png"
            k = 2
            while path.exists():
                path = d / f"{stem}-{k}.png"
                k += 1
        out = save_png(self.target.read_rgb(), path)
        self.screenshots.append(out)
        return out

    def release(self) -> None:
        if self.imgui is not None:
            self.imgui.release()
        self.drawer.release()
        self.ui.release()


class HeadlessGame:
    """A GameApp on an offscreen EGL target (tests, ``anima bench frame``).

        with HeadlessGame((640, 360), InputScript.from_dict(doc)) as g:
            g.run(120)                 # 120 frames of one 60 Hz step each
            rgb = g.app.target.read_rgb()
    """

    def __init__(self, size, inputs, options: AppOptions | None = None, scene: str = "scenes/test_scene.json",
                 samples: int = 4, ctx=None, session_factory=None, scene_def=None, settings=None):
        from ..commands.shot import resolve_scene
        from ..loop import SIM_DT, FixedStepLoop
        from ..render.offscreen import HeadlessRenderer
        from ..render.scene_render import SceneRender
        from ..scene import load_scene

        self.dt = SIM_DT
        self.hr = HeadlessRenderer(size, samples, settings, ctx=ctx)
        scene_def = scene_def if scene_def is not None else load_scene(resolve_scene(scene))
        self.scene = SceneRender.upload(self.hr.renderer, scene_def)
        self.platform = HeadlessPlatform()
        self.app = GameApp(self.hr.ctx, self.hr.target, self.hr.renderer, self.scene, inputs, self.platform,
                           options, session_factory)
        self.loop = FixedStepLoop(self.app.step, self.app.render, prepare=self.app.prepare)

    def frame(self, present=None) -> None:
        """One frame: one simulation step, then the render. With ``present`` (for example
        ``ctx.finish``) the loop is pipelined as the window's is: ``present`` runs between
        the step and the render and waits for the previous frame, and the render ends
        with a flush so the driver shades it while the next step runs."""
        self.loop.tick(self.dt, present)
        if present is not None:
            gl_flush()
        self.app.after_frame()

    def run(self, frames: int) -> None:
        for _ in range(int(frames)):
            self.frame()
            if self.app.quit:
                break

    def rgb(self):
        return self.hr.target.read_rgb()

    def release(self) -> None:
        self.app.release()
        self.hr.release()

    def __enter__(self) -> HeadlessGame:
        return self

    def __exit__(self, *exc) -> None:
        self.release()
