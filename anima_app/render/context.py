"""GL contexts and render targets: one drawing path for a window and for headless runs.

* :func:`create_headless_context` makes a standalone EGL context (OpenGL 3.3 core or
  newer; Mesa's llvmpipe needs no GPU and no display).
* :class:`OffscreenTarget` is an offscreen framebuffer: MSAA colour + depth renderbuffers
  (as many samples as asked for and ``ctx.max_samples`` allows), resolved into a
  single-sample framebuffer for readback.
* :class:`WindowTarget` is a GLFW window's default framebuffer (its MSAA comes from the
  window hint); its size follows the window's framebuffer size.

Both are :class:`RenderTarget`: ``size``, ``use()``, ``read_rgb()`` (uint8 (H, W, 3), top
row first), ``resize(size)``. A 0x0 target (a minimised window) is valid: ``empty`` is
true, the renderer skips drawing, and ``read_rgb`` returns a (0, 0, 3) array.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod

import moderngl
import numpy as np

from ..errors import AnimaError

GL_REQUIRE = 330
MAX_TARGET_SIZE = 8192


class GLContextError(AnimaError):
    """No usable OpenGL 3.3 context could be made."""


def create_headless_context(require: int = GL_REQUIRE) -> moderngl.Context:
    """A standalone EGL context (no display needed)."""
    try:
        return moderngl.create_standalone_context(backend="egl", require=require)
    except Exception as exc:  # the EGL library or a driver is missing
        raise GLContextError(
            f"cannot create a headless OpenGL {require // 100}.{require % 100 // 10} context through EGL "
            f"({exc}); install Mesa's EGL/GL drivers (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri)"
        ) from None


_GL_LIBRARIES = ("libOpenGL.so.0", "libGL.so.1")


@functools.cache
def gl_function(name: str, restype=None, argtypes: tuple = ()):
    """A GL entry point that moderngl does not wrap, called through ctypes on the current
    context, or None where it cannot be found.

    Resolved once from GLVND's ``libOpenGL.so.0`` (or ``libGL.so.1``), which dispatches to
    the current EGL or GLX context.
    """
    import ctypes

    for lib in _GL_LIBRARIES:
        try:
            fn = getattr(ctypes.CDLL(lib), name)
        except (OSError, AttributeError):
            continue
        fn.restype, fn.argtypes = restype, list(argtypes)
        return fn
    return None


def gl_flush() -> None:
    """``glFlush`` on the current context: hand the commands issued so far to the driver.

    moderngl has ``finish`` but no flush. On Mesa's llvmpipe a flush starts the
    rasteriser's threads on the frame just drawn, so the next simulation step runs while
    they shade it (the game loop's pipelining, :class:`~anima_app.loop.FixedStepLoop`).
    Where the GL library does not load it does nothing (the frame is still right, only not
    overlapped).
    """
    fn = gl_function("glFlush")
    if fn is not None:
        fn()


def check_size(size, what: str = "size") -> tuple[int, int]:
    """Validate a (width, height) of a target: integers in 0..MAX_TARGET_SIZE."""
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise AnimaError(f"{what} must be two integers, got {size!r}") from None
    if not (0 <= w <= MAX_TARGET_SIZE and 0 <= h <= MAX_TARGET_SIZE):
        raise AnimaError(f"{what} {w}x{h} is out of range (0..{MAX_TARGET_SIZE} per side)")
    return w, h


class RenderTarget(ABC):
    """Where a frame is drawn."""

    ctx: moderngl.Context

    @property
    @abstractmethod
    def size(self) -> tuple[int, int]: ...

    @property
    def empty(self) -> bool:
        w, h = self.size
        return w == 0 or h == 0

    @property
    def aspect(self) -> float:
        w, h = self.size
        return w / h if h else 1.0

    @property
    @abstractmethod
    def samples(self) -> int:
        """MSAA samples per pixel of the framebuffer drawn into (0 or 1: none)."""

    @property
    @abstractmethod
    def framebuffer(self) -> moderngl.Framebuffer | None:
        """The framebuffer the renderer draws into (None while the target is 0x0)."""

    def use(self) -> bool:
        """Bind the framebuffer, set the viewport to the whole target; False if it is 0x0."""
        fbo = self.framebuffer
        if fbo is None or self.empty:
            return False
        fbo.use()
        self.ctx.viewport = (0, 0, *self.size)
        return True

    @abstractmethod
    def read_rgb(self) -> np.ndarray:
        """The last drawn frame as uint8 (H, W, 3), top row first."""

    @abstractmethod
    def resize(self, size: tuple[int, int]) -> None: ...

    def release(self) -> None:  # noqa: B027 - optional
        pass


def _read(fbo: moderngl.Framebuffer, size: tuple[int, int]) -> np.ndarray:
    w, h = size
    if w == 0 or h == 0:
        return np.zeros((h, w, 3), np.uint8)
    data = fbo.read(viewport=(0, 0, w, h), components=3, alignment=1)
    return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1].copy()


class OffscreenTarget(RenderTarget):
    """An offscreen framebuffer with optional MSAA, resolved on read."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int], samples: int = 4):
        self.ctx = ctx
        self.requested_samples = max(0, int(samples))
        self._size = (0, 0)
        self._msaa: moderngl.Framebuffer | None = None
        self._resolve: moderngl.Framebuffer | None = None
        self._objects: list = []
        self.resize(size)

    @property
    def size(self) -> tuple[int, int]:
        return self._size

    @property
    def samples(self) -> int:
        return self._samples

    @property
    def framebuffer(self) -> moderngl.Framebuffer | None:
        return self._msaa if self._msaa is not None else self._resolve

    def resize(self, size: tuple[int, int]) -> None:
        size = check_size(size)
        if size == self._size and (self._resolve is not None or self.empty):
            return
        self.release()
        self._size = size
        samples = min(self.requested_samples, self.ctx.max_samples)
        self._samples = samples if samples > 1 else 0
        if self.empty:
            return
        ctx = self.ctx
        color = ctx.renderbuffer(size, 4)
        depth = ctx.depth_renderbuffer(size)
        self._resolve = ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
        self._objects = [self._resolve, color, depth]
        if self._samples:
            mcolor = ctx.renderbuffer(size, 4, samples=self._samples)
            mdepth = ctx.depth_renderbuffer(size, samples=self._samples)
            self._msaa = ctx.framebuffer(color_attachments=[mcolor], depth_attachment=mdepth)
            self._objects += [self._msaa, mcolor, mdepth]

    def resolve(self) -> None:
        """Resolve the MSAA framebuffer into the single-sample one (no-op without MSAA)."""
        if self._msaa is not None and self._resolve is not None:
            self.ctx.copy_framebuffer(self._resolve, self._msaa)

    def read_rgb(self) -> np.ndarray:
        if self.empty:
            return np.zeros((self._size[1], self._size[0], 3), np.uint8)
        self.resolve()
        return _read(self._resolve, self._size)

    def release(self) -> None:
        for obj in self._objects:
            obj.release()
        self._objects = []
        self._msaa = self._resolve = None


class WindowTarget(RenderTarget):
    """The default framebuffer of the window whose context is current.

    The owner calls ``resize(window framebuffer size)`` when the window reports a new size
    (it may be 0x0 while minimised). ``read_rgb`` reads the back buffer, so call it after
    drawing and before swapping buffers.
    """

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int], samples: int = 0):
        self.ctx = ctx
        self._fbo = ctx.detect_framebuffer()
        self._size = check_size(size)
        self._samples = int(samples)

    @property
    def size(self) -> tuple[int, int]:
        return self._size

    @property
    def samples(self) -> int:
        return self._samples

    @property
    def framebuffer(self) -> moderngl.Framebuffer:
        return self._fbo

    def resize(self, size: tuple[int, int]) -> None:
        self._size = check_size(size)

    def read_rgb(self) -> np.ndarray:
        if self.empty:
            return np.zeros((self._size[1], self._size[0], 3), np.uint8)
        self.ctx.error  # noqa: B018 - reading the flag clears errors raised before this call
        rgb = _read(self._fbo, self._size)
        # moderngl selects GL_COLOR_ATTACHMENT0 as the read buffer even for the default
        # framebuffer, which GL rejects (GL_INVALID_OPERATION) while the read itself goes on
        # from the back buffer as it should; clear that one expected error flag.
        err = self.ctx.error
        if err not in ("GL_NO_ERROR", "GL_INVALID_OPERATION"):
            raise GLContextError(f"reading the window's framebuffer failed: {err}")
        return rgb
