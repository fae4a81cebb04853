"""2D overlay drawing: rectangles and text in pixel coordinates, batched per frame.

    ui = UiRenderer(ctx)
    batch = ui.begin(target.size)
    batch.rect(10, 10, 200, 40, (0, 0, 0, 0.6))
    batch.text("Start", 20, 16, size=24, color=(1, 1, 1, 1))
    ui.draw(batch, target)          # one draw call per atlas used, in submission order

Coordinates are pixels of the target with (0, 0) at the top-left, y down. Colours are sRGB
with alpha (the window and offscreen targets hold sRGB values; blending is "over").
Vertices of a batch are built with numpy (a few array ops per text run, not per glyph in
Python beyond the atlas lookup).
"""

from __future__ import annotations

import moderngl
import numpy as np

from ..render.context import RenderTarget
from .font import FontAtlas, FontCache

FLOATS_PER_VERTEX = 8   # x, y, u, v, r, g, b, a


def _quads(rects: np.ndarray, uvs: np.ndarray, color) -> np.ndarray:
    """(n, 4) rects and UVs -> (6n, 8) vertices of two triangles each."""
    n = rects.shape[0]
    x0, y0, x1, y1 = rects.T
    u0, v0, u1, v1 = uvs.T
    corners = [(x0, y0, u0, v0), (x1, y0, u1, v0), (x1, y1, u1, v1),
               (x0, y0, u0, v0), (x1, y1, u1, v1), (x0, y1, u0, v1)]
    out = np.empty((n, 6, FLOATS_PER_VERTEX), dtype=np.float32)
    for k, (x, y, u, v) in enumerate(corners):
        out[:, k, 0] = x
        out[:, k, 1] = y
        out[:, k, 2] = u
        out[:, k, 3] = v
    out[:, :, 4:8] = np.asarray(color, dtype=np.float32).reshape(-1, 1, 4) if np.ndim(color) == 2 else \
        np.asarray(_rgba(color), dtype=np.float32)
    return out.reshape(-1, FLOATS_PER_VERTEX)


def _rgba(c) -> tuple[float, float, float, float]:
    c = tuple(float(v) for v in c)
    return c if len(c) == 4 else (*c[:3], 1.0)


class UiBatch:
    """The overlay of one frame: runs of quads, each with the atlas it samples."""

    def __init__(self, fonts: FontCache, size: tuple[int, int]):
        self.fonts = fonts
        self.size = (int(size[0]), int(size[1]))
        self.runs: list[tuple[FontAtlas, np.ndarray]] = []
        self._solid = fonts.get(16)   # any atlas has the white texel

    @property
    def width(self) -> int:
        return self.size[0]

    @property
    def height(self) -> int:
        return self.size[1]

    def _add(self, atlas: FontAtlas, verts: np.ndarray) -> None:
        if self.runs and self.runs[-1][0] is atlas:
            self.runs[-1] = (atlas, np.concatenate((self.runs[-1][1], verts)))
        else:
            self.runs.append((atlas, verts))

    def rect(self, x: float, y: float, w: float, h: float, color) -> None:
        """A filled rectangle (top-left x, y; width, height)."""
        atlas = self.runs[-1][0] if self.runs else self._solid
        r = np.array([[x, y, x + w, y + h]], dtype=np.float64)
        self._add(atlas, _quads(r, np.array([atlas.white_uv]), color))

    def frame(self, x: float, y: float, w: float, h: float, color, width: float = 2.0) -> None:
        """A rectangle's outline."""
        self.rect(x, y, w, width, color)
        self.rect(x, y + h - width, w, width, color)
        self.rect(x, y + width, width, h - 2 * width, color)
        self.rect(x + w - width, y + width, width, h - 2 * width, color)

    def text(self, text: str, x: float, y: float, size: float = 18, color=(1, 1, 1, 1), bold: bool = False,
             align: str = "left", shadow: bool = False) -> float:
        """One line of text with its top at ``y``; ``align`` left / center / right of ``x``.
        Returns the text's width in pixels."""
        atlas = self.fonts.get(size, bold)
        w = atlas.measure(text)
        if align == "center":
            x -= w / 2
        elif align == "right":
            x -= w
        if shadow:
            r, uv = atlas.layout(text, x + 1, y + 1)
            if len(r):
                self._add(atlas, _quads(r, uv, (0, 0, 0, 0.75 * _rgba(color)[3])))
        r, uv = atlas.layout(text, x, y)
        if len(r):
            self._add(atlas, _quads(r, uv, color))
        return w

    def line_height(self, size: float, bold: bool = False) -> int:
        return self.fonts.get(size, bold).line_height

    def measure(self, text: str, size: float, bold: bool = False) -> float:
        return self.fonts.get(size, bold).measure(text)

    @property
    def quads(self) -> int:
        return sum(v.shape[0] for _, v in self.runs) // 6


class UiRenderer:
    """GPU side of the overlay: the program, one texture per atlas, a growing vertex buffer."""

    def __init__(self, ctx: moderngl.Context, shaders=None):
        from ..render.shaders import ShaderLibrary

        self.ctx = ctx
        self._own_shaders = shaders is None
        self.shaders = shaders or ShaderLibrary(ctx)
        self.program = self.shaders.program("ui.vert", "ui.frag")
        self.fonts = FontCache()
        self._textures: dict[int, moderngl.Texture] = {}
        self._vbo = ctx.buffer(reserve=64 * 1024, dynamic=True)
        self._vao = ctx.vertex_array(self.program, [(self._vbo, "2f 2f 4f", "in_pos", "in_uv", "in_color")])

    def begin(self, size: tuple[int, int]) -> UiBatch:
        return UiBatch(self.fonts, size)

    def _texture(self, atlas: FontAtlas) -> moderngl.Texture:
        t = self._textures.get(id(atlas))
        if t is None:
            h, w = atlas.image.shape
            t = self.ctx.texture((w, h), 1, atlas.image.tobytes())
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)   # glyphs sit on whole pixels
            t.repeat_x = t.repeat_y = False
            self._textures[id(atlas)] = t
        return t

    def draw(self, batch: UiBatch, target: RenderTarget) -> None:
        """Draw the batch over what the target holds (no depth test, alpha blending)."""
        if not batch.runs or not target.use():
            return
        ctx = self.ctx
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        w, h = target.size
        self.program["u_screen"].value = (float(w), float(h))
        self.program["u_texture"].value = 0
        self.program["u_coverage"].value = 1
        data = np.concatenate([v for _, v in batch.runs]).astype(np.float32)
        if data.nbytes > self._vbo.size:
            self._vbo.orphan(max(data.nbytes, 2 * self._vbo.size))
        self._vbo.write(data.tobytes())
        first = 0
        for atlas, verts in batch.runs:
            self._texture(atlas).use(0)
            n = verts.shape[0]
            self._vao.render(moderngl.TRIANGLES, vertices=n, first=first)
            first += n
        ctx.disable(moderngl.BLEND)

    def release(self) -> None:
        for t in self._textures.values():
            t.release()
        self._textures.clear()
        self._vao.release()
        self._vbo.release()
        if self._own_shaders:
            self.shaders.release()
