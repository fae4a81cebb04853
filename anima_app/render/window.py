"""The GLFW window: an OpenGL 3.3 core context, its framebuffer as a render target, input.

``Window(size, title)`` opens the window (MSAA through the window hint), makes its
context current and wraps it in moderngl (``window.ctx``) with a
:class:`~anima_app.render.context.WindowTarget` (``window.target``) whose size follows the
framebuffer (0x0 while minimised). ``poll()`` processes events and returns the
:class:`~anima_app.input.InputState` gathered since the previous poll.

Without a display (no ``DISPLAY`` / ``WAYLAND_DISPLAY``, or GLFW cannot initialise or make
a window) it raises :class:`NoDisplayError`, whose message points to ``anima shot`` and
``xvfb-run``.
"""

from __future__ import annotations

import os

import glfw
import moderngl

from ..errors import AnimaError
from ..input import InputState
from .context import GL_REQUIRE, WindowTarget

NO_DISPLAY_HINT = (
    "for a headless screenshot use `anima shot` (e.g. `anima shot --view overview --out shot.png`), "
    "or run the window on a virtual display: `xvfb-run -a anima`"
)


class NoDisplayError(AnimaError):
    """There is no display to open a window on."""


def _key_names() -> dict[int, str]:
    names = {getattr(glfw, f"KEY_{c}"): c.lower() for c in "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"}
    names.update({
        glfw.KEY_SPACE: "space", glfw.KEY_ESCAPE: "escape", glfw.KEY_TAB: "tab",
        glfw.KEY_ENTER: "enter", glfw.KEY_LEFT_SHIFT: "shift", glfw.KEY_RIGHT_SHIFT: "shift",
        glfw.KEY_LEFT_CONTROL: "ctrl", glfw.KEY_RIGHT_CONTROL: "ctrl",
        glfw.KEY_LEFT_ALT: "alt", glfw.KEY_RIGHT_ALT: "alt",
        glfw.KEY_UP: "up", glfw.KEY_DOWN: "down", glfw.KEY_LEFT: "left", glfw.KEY_RIGHT: "right",
    })
    names.update({getattr(glfw, f"KEY_F{i}"): f"f{i}" for i in range(1, 13)})
    return names


_BUTTONS = {
    glfw.MOUSE_BUTTON_LEFT: "left", glfw.MOUSE_BUTTON_RIGHT: "right", glfw.MOUSE_BUTTON_MIDDLE: "middle",
}


def display_available() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class Window:
    """A GLFW window with an OpenGL 3.3 core context and a moderngl wrapper around it."""

    def __init__(self, size: tuple[int, int] = (1280, 720), title: str = "7S-Anima", *,
                 samples: int = 4, vsync: bool = True, capture_mouse: bool = True):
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
        self._names = _key_names()
        self._held: set[str] = set()
        self._pressed: set[str] = set()
        self._buttons: set[str] = set()
        self._dx = self._dy = 0.0
        self._last_cursor: tuple[float, float] | None = None
        self.resized = False
        glfw.set_key_callback(self._win, self._on_key)
        glfw.set_mouse_button_callback(self._win, self._on_button)
        glfw.set_cursor_pos_callback(self._win, self._on_cursor)
        glfw.set_framebuffer_size_callback(self._win, self._on_resize)
        glfw.set_window_focus_callback(self._win, self._on_focus)
        self.mouse_captured = False
        if capture_mouse:
            self.capture_mouse(True)

    # -- events ---------------------------------------------------------------------------

    def _on_key(self, _win, key, _scancode, action, _mods):
        name = self._names.get(key)
        if name is None:
            return
        if action == glfw.PRESS:
            self._held.add(name)
            self._pressed.add(name)
        elif action == glfw.RELEASE:
            self._held.discard(name)

    def _on_button(self, _win, button, action, _mods):
        name = _BUTTONS.get(button)
        if name is None:
            return
        if action == glfw.PRESS:
            self._buttons.add(name)
            if not self.mouse_captured:
                self.capture_mouse(True)
        elif action == glfw.RELEASE:
            self._buttons.discard(name)

    def _on_cursor(self, _win, x, y):
        if self._last_cursor is not None and self.mouse_captured:
            self._dx += x - self._last_cursor[0]
            self._dy += y - self._last_cursor[1]
        self._last_cursor = (x, y)

    def _on_resize(self, _win, w, h):
        self.target.resize((max(0, w), max(0, h)))
        self.resized = True

    def _on_focus(self, _win, focused):
        if not focused:
            self._held.clear()  # keys released while unfocused never report a release

    def capture_mouse(self, on: bool) -> None:
        """Hide and lock the cursor for mouse look (raw motion where the platform has it)."""
        glfw.set_input_mode(self._win, glfw.CURSOR, glfw.CURSOR_DISABLED if on else glfw.CURSOR_NORMAL)
        if on and glfw.raw_mouse_motion_supported():
            glfw.set_input_mode(self._win, glfw.RAW_MOUSE_MOTION, True)
        self.mouse_captured = on
        self._last_cursor = None  # the jump to the locked position is not a motion

    # -- frame ----------------------------------------------------------------------------

    def poll(self) -> InputState:
        """Process pending events; the input gathered since the previous poll."""
        glfw.poll_events()
        state = InputState(frozenset(self._held), frozenset(self._pressed), self._dx, self._dy,
                           frozenset(self._buttons))
        self._pressed.clear()
        self._dx = self._dy = 0.0
        return state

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
