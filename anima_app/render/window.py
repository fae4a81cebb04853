"""The GLFW window: an OpenGL 3.3 core context, its framebuffer as a render target, input.

``Window(size, title)`` opens the window (MSAA through the window hint), makes its
context current and wraps it in moderngl (``window.ctx``) with a
:class:`~anima_app.render.context.WindowTarget` (``window.target``) whose size follows the
framebuffer (0x0 while minimised). ``poll()`` processes events; they go into
``window.input``, a :class:`~anima_app.input.LiveInput`, from which the game loop takes one
:class:`~anima_app.input.InputState` per simulation step (``window.input.state(step)``).

Without a display (no ``DISPLAY`` / ``WAYLAND_DISPLAY``, or GLFW cannot initialise or make
a window) it raises :class:`NoDisplayError`, whose message points to ``anima shot`` and
``xvfb-run``.
"""

from __future__ import annotations

import os

import glfw
import moderngl

from ..errors import AnimaError
from ..input import KEYS, LiveInput
from .context import GL_REQUIRE, WindowTarget

NO_DISPLAY_HINT = (
    "for a headless screenshot use `anima shot` (e.g. `anima shot --view overview --out shot.png`), "
    "or run the window on a virtual display: `xvfb-run -a anima`"
)


class NoDisplayError(AnimaError):
    """There is no display to open a window on."""


def _key_codes() -> dict[int, str]:
    """GLFW key code -> the input module's key name ("W", "LEFT_SHIFT", "F1", ...)."""
    return {getattr(glfw, f"KEY_{name}"): name for name in KEYS if hasattr(glfw, f"KEY_{name}")}


_BUTTONS = {
    glfw.MOUSE_BUTTON_LEFT: "left", glfw.MOUSE_BUTTON_RIGHT: "right", glfw.MOUSE_BUTTON_MIDDLE: "middle",
}


def display_available() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class Window:
    """A GLFW window with an OpenGL 3.3 core context and a moderngl wrapper around it."""

    def __init__(self, size: tuple[int, int] = (1280, 720), title: str = "7S-Anima", *,
                 samples: int = 4, vsync: bool = True, capture_mouse: bool = True,
                 live_input: LiveInput | None = None):
        if not display_available():
            raise NoDisplayError(f"no display (DISPLAY and WAYLAND_DISPLAY are unset): {NO_DISPLAY_HINT}")
        errors: list[str] = []
        # collect GLFW's errors while setting up, to put them in one clear message
        glfw.set_error_callback(
            lambda code, msg: errors.append(msg.decode() if isinstance(msg, bytes) else str(msg)))
        try:
            if not glfw.init():
                raise NoDisplayError(f"cannot initialise GLFW ({'; '.join(errors) or 'no reason given'}): "
                                     f"{NO_DISPLAY_HINT}")
            glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, GL_REQUIRE // 100)
            glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, GL_REQUIRE % 100 // 10)
            glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
            glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
            glfw.window_hint(glfw.SAMPLES, max(0, int(samples)))
            glfw.window_hint(glfw.DEPTH_BITS, 24)
            self._win = glfw.create_window(int(size[0]), int(size[1]), title, None, None)
            if not self._win:
                glfw.terminate()
                raise NoDisplayError(f"cannot open an OpenGL {GL_REQUIRE / 100:.1f} core window "
                                     f"({'; '.join(errors) or 'no reason given'}): {NO_DISPLAY_HINT}")
        finally:
            glfw.set_error_callback(None)
        glfw.make_context_current(self._win)
        glfw.swap_interval(1 if vsync else 0)
        self.ctx = moderngl.create_context(require=GL_REQUIRE)
        fb_w, fb_h = glfw.get_framebuffer_size(self._win)
        multisampled = int(self.ctx.info.get("GL_SAMPLE_BUFFERS", 0) or 0) > 0
        self.target = WindowTarget(self.ctx, (fb_w, fb_h), samples=int(samples) if multisampled else 0)
        self.input = live_input if live_input is not None else LiveInput()
        self._codes = _key_codes()
        self._last_cursor: tuple[float, float] | None = None
        self.resized = False
        glfw.set_key_callback(self._win, self._on_key)
        glfw.set_mouse_button_callback(self._win, self._on_button)
        glfw.set_cursor_pos_callback(self._win, self._on_cursor)
        glfw.set_framebuffer_size_callback(self._win, self._on_resize)
        glfw.set_scroll_callback(self._win, self._on_scroll)
        glfw.set_window_focus_callback(self._win, self._on_focus)
        self.mouse_captured = False
        self._windowed: tuple[int, int, int, int] | None = None   # position and size before fullscreen
        if capture_mouse:
            self.capture_mouse(True)

    # -- events ---------------------------------------------------------------------------

    def _on_key(self, _win, key, _scancode, action, _mods):
        name = self._codes.get(key)
        if name is not None and action in (glfw.PRESS, glfw.RELEASE):
            self.input.key(name, action == glfw.PRESS)

    def _on_button(self, _win, button, action, _mods):
        name = _BUTTONS.get(button)
        if name is None:
            return
        self.input.button(name, action == glfw.PRESS)

    def _on_cursor(self, _win, x, y):
        if self._last_cursor is not None and self.mouse_captured:
            self.input.mouse_move(x - self._last_cursor[0], y - self._last_cursor[1])
        self._last_cursor = (x, y)
        if not self.mouse_captured:
            self.input.mouse_pos(x, y)

    def _on_scroll(self, _win, _dx, dy):
        self.input.scroll(dy)

    def _on_resize(self, _win, w, h):
        self.target.resize((max(0, w), max(0, h)))
        self.resized = True

    def _on_focus(self, _win, focused):
        self.input.focus(bool(focused))   # focus loss releases whatever was held

    def capture_mouse(self, on: bool) -> None:
        """Hide and lock the cursor for mouse look (raw motion where the platform has it)."""
        glfw.set_input_mode(self._win, glfw.CURSOR, glfw.CURSOR_DISABLED if on else glfw.CURSOR_NORMAL)
        if on and glfw.raw_mouse_motion_supported():
            glfw.set_input_mode(self._win, glfw.RAW_MOUSE_MOTION, True)
        self.mouse_captured = on
        self._last_cursor = None  # the jump to the locked position is not a motion

    def pointer_scale(self) -> tuple[float, float]:
        """Framebuffer pixels per window coordinate (cursor positions are in the latter)."""
        ww, wh = glfw.get_window_size(self._win)
        fw, fh = glfw.get_framebuffer_size(self._win)
        return (fw / ww if ww else 1.0, fh / wh if wh else 1.0)

    @property
    def fullscreen(self) -> bool:
        return self._windowed is not None

    def toggle_fullscreen(self) -> None:
        """F11: the primary monitor's current video mode, and back to the window as it was."""
        if self._windowed is not None:
            x, y, w, h = self._windowed
            self._windowed = None
            glfw.set_window_monitor(self._win, None, x, y, w, h, 0)
            return
        monitor = glfw.get_primary_monitor()
        if not monitor:
            return
        mode = glfw.get_video_mode(monitor)
        self._windowed = (*glfw.get_window_pos(self._win), *glfw.get_window_size(self._win))
        glfw.set_window_monitor(self._win, monitor, 0, 0, mode.size.width, mode.size.height, mode.refresh_rate)

    # -- frame ----------------------------------------------------------------------------

    def poll(self) -> None:
        """Process pending window events (input goes to ``self.input``, resizes to ``target``)."""
        glfw.poll_events()

    def wait(self, timeout: float) -> None:
        """Sleep until an event arrives or ``timeout`` seconds pass (e.g. while minimised)."""
        glfw.wait_events_timeout(timeout)

    @property
    def framebuffer_size(self) -> tuple[int, int]:
        return tuple(glfw.get_framebuffer_size(self._win))

    @property
    def should_close(self) -> bool:
        return bool(glfw.window_should_close(self._win))

    def request_close(self) -> None:
        glfw.set_window_should_close(self._win, True)

    def swap(self) -> None:
        glfw.swap_buffers(self._win)

    @staticmethod
    def time() -> float:
        return glfw.get_time()

    def close(self) -> None:
        if self._win is not None:
            self.ctx.release()
            glfw.destroy_window(self._win)
            self._win = None
            glfw.terminate()

    def __enter__(self) -> Window:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
