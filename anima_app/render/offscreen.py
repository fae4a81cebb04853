"""Headless rendering: an EGL context, a renderer and an offscreen target in one object.

    with HeadlessRenderer((640, 360), samples=4) as hr:
        static = hr.renderer.upload_static(meshes)
        rgb = hr.render(FrameView(camera, environment, static))   # uint8 (H, W, 3)
        save_png(rgb, "shot.png")

``anima shot``, the screenshot tests and ``anima bench render`` all go through this.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from ..errors import AnimaError
from .context import OffscreenTarget, create_headless_context
from .frame import FrameView
from .renderer import Renderer, RenderSettings


class HeadlessRenderer:
    """A standalone EGL context with a :class:`Renderer` and an :class:`OffscreenTarget`.

    ``ctx`` may be given to share an existing context (tests share one per session).
    """

    def __init__(self, size: tuple[int, int], samples: int = 4, settings: RenderSettings | None = None,
                 ctx=None):
        self._own_ctx = ctx is None
        self.ctx = create_headless_context() if ctx is None else ctx
        self.renderer = Renderer(self.ctx, settings)
        self.target = OffscreenTarget(self.ctx, size, samples)

    @property
    def size(self) -> tuple[int, int]:
        return self.target.size

    def resize(self, size: tuple[int, int]) -> None:
        self.target.resize(size)

    def draw(self, view: FrameView) -> None:
        """Draw a frame without reading it back."""
        self.renderer.draw(view, self.target)

    def render(self, view: FrameView) -> np.ndarray:
        """Draw a frame and return it as uint8 (H, W, 3), top row first."""
        self.renderer.draw(view, self.target)
        return self.target.read_rgb()

    def release(self) -> None:
        self.target.release()
        self.renderer.release()
        if self._own_ctx:
            self.ctx.release()

    def __enter__(self) -> HeadlessRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def save_png(rgb: np.ndarray, path: str | Path) -> Path:
    """Write an (H, W, 3) uint8 image as PNG, creating the folder; errors as AnimaError."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8), "RGB").save(path, format="PNG")
    except OSError as exc:
        raise AnimaError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def load_png(path: str | Path) -> np.ndarray:
    """Read a PNG as uint8 (H, W, 3)."""
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.uint8).copy()
