"""Crisp text: a glyph atlas baked with Pillow at the exact pixel size it is drawn at.

    atlas = FontAtlas.build(size_px=24)          # DejaVu Sans if present, else Pillow's own font
    quads = atlas.layout("Start", x=10, y=20)    # (n, 4) pixel rects and (n, 4) atlas UVs
    w = atlas.measure("Start")

The atlas holds printable ASCII plus a few symbols (degree, multiplication, dashes, arrows)
as an 8-bit coverage image. Texel (0, 0) .. (1, 1) is fully covered, so solid rectangles
are drawn from the same texture (``white_uv``). Glyphs are placed at whole pixels and
the atlas is made for the size used (:class:`FontCache` keeps one per size), so text is
never scaled and stays sharp at every window size.

Font choice: ``DejaVuSans.ttf`` from the usual system folders or matplotlib's copy; if no
TrueType file is found, ``PIL.ImageFont.load_default(size=...)`` (Pillow >= 10.1 ships a
scalable font) so the app never depends on system fonts being installed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

CHARS = "".join(chr(c) for c in range(32, 127)) + "°×–—·←→↑↓…±"
FALLBACK_CHAR = "?"
_SEARCH = (
    "/usr/share/fonts/truetype/dejavu",
    "/usr/share/fonts/TTF",
    "/usr/share/fonts/dejavu",
    "/usr/local/share/fonts",
    "/Library/Fonts",
    "C:/Windows/Fonts",
)


@cache
def font_file(bold: bool = False) -> str | None:
    """Path of a DejaVu Sans TrueType file, or None (then Pillow's built-in font is used)."""
    name = "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf"
    for d in _SEARCH:
        p = Path(d) / name
        if p.is_file():
            return str(p)
    try:  # matplotlib ships DejaVu
        import matplotlib

        p = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / name
        if p.is_file():
            return str(p)
    except Exception:  # noqa: BLE001 - optional
        pass
    return None


def load_font(size_px: int, bold: bool = False):
    path = font_file(bold)
    if path is not None:
        try:
            return ImageFont.truetype(path, size_px)
        except OSError:
            pass
    return ImageFont.load_default(size=size_px)


@dataclass(frozen=True)
class Glyph:
    advance: float
    offset: tuple[int, int]      # top-left of the bitmap relative to (pen x, line top)
    size: tuple[int, int]        # bitmap width, height in pixels
    uv: tuple[float, float, float, float]   # u0, v0, u1, v1 (v down: row 0 is the atlas top)


class FontAtlas:
    """The glyphs of one font at one pixel size, packed into one coverage image."""

    def __init__(self, image: np.ndarray, glyphs: dict[str, Glyph], size_px: int, line_height: int,
                 ascent: int, bold: bool):
        self.image = image            # (H, W) uint8 coverage, row 0 at the top
        self.glyphs = glyphs
        self.size_px = size_px
        self.line_height = line_height
        self.ascent = ascent
        self.bold = bold
        h, w = image.shape
        self.white_uv = (0.5 / w, 0.5 / h, 1.5 / w, 1.5 / h)
        # per-glyph tables for vectorised layout: index 0 is the fallback glyph
        self._index = {c: i for i, c in enumerate(glyphs)}
        self._fallback = self._index[FALLBACK_CHAR]
        g = list(glyphs.values())
        self._adv = np.array([x.advance for x in g], dtype=np.float64)
        self._off = np.array([x.offset for x in g], dtype=np.float64).reshape(-1, 2)
        self._size = np.array([x.size for x in g], dtype=np.float64).reshape(-1, 2)
        self._uv = np.array([x.uv for x in g], dtype=np.float64).reshape(-1, 4)

    @classmethod
    def build(cls, size_px: int, bold: bool = False, chars: str = CHARS) -> FontAtlas:
        size_px = int(max(6, min(256, round(size_px))))
        font = load_font(size_px, bold)
        ascent, descent = font.getmetrics()
        pad = 1
        entries = []
        for ch in dict.fromkeys(chars):
            try:
                l, t, r, b = font.getbbox(ch)
            except (UnicodeEncodeError, ValueError):
                continue
            entries.append((ch, l, t, r, b, float(font.getlength(ch))))
        # shelf packing into a square-ish power-of-two-wide image
        total = sum((r - l + 2 * pad) * (b - t + 2 * pad) for _, l, t, r, b, _ in entries) + 16
        width = 1 << max(6, math.ceil(math.log2(math.sqrt(total) * 1.2)))
        x, y, shelf = 4, 0, 4   # the first 4x4 block stays white (solid fills)
        places = []
        for ch, l, t, r, b, adv in entries:
            gw, gh = max(0, r - l), max(0, b - t)
            if x + gw + 2 * pad > width:
                x, y, shelf = 0, y + shelf, 0
            places.append((ch, x + pad, y + pad, l, t, gw, gh, adv))
            x += gw + 2 * pad
            shelf = max(shelf, gh + 2 * pad)
        height = 1 << max(4, math.ceil(math.log2(max(1, y + shelf))))
        img = Image.new("L", (width, height), 0)
        draw = ImageDraw.Draw(img)
        draw.rectangle((0, 0, 3, 3), fill=255)
        glyphs = {}
        for ch, gx, gy, l, t, gw, gh, adv in places:
            if gw and gh:
                draw.text((gx - l, gy - t), ch, font=font, fill=255)
            glyphs[ch] = Glyph(adv, (l, t), (gw, gh), (gx / width, gy / height, (gx + gw) / width,
                                                        (gy + gh) / height))
        return cls(np.asarray(img, dtype=np.uint8).copy(), glyphs, size_px, ascent + descent, ascent, bold)

    def _codes(self, text: str) -> np.ndarray:
        idx, fb = self._index, self._fallback
        return np.fromiter((idx.get(c, fb) for c in text), dtype=np.intp, count=len(text))

    def measure(self, text: str) -> float:
        """Width of one line of ``text`` in pixels."""
        return float(self._adv[self._codes(text)].sum()) if text else 0.0

    def layout(self, text: str, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
        """Pixel rects (n, 4: x0, y0, x1, y1, y down) and UVs (n, 4) of ``text``'s glyphs,
        with the line's top-left at (x, y), snapped to whole pixels (blank glyphs left out)."""
        k = self._codes(text)
        if not len(k):
            return np.zeros((0, 4)), np.zeros((0, 4))
        adv = self._adv[k]
        pen = float(round(x)) + np.concatenate(([0.0], np.cumsum(adv)[:-1]))
        size = self._size[k]
        keep = (size[:, 0] > 0) & (size[:, 1] > 0)
        x0 = np.round(pen[keep]) + self._off[k[keep], 0]
        y0 = float(round(y)) + self._off[k[keep], 1]
        rects = np.stack([x0, y0, x0 + size[keep, 0], y0 + size[keep, 1]], axis=1)
        return rects, self._uv[k[keep]]


class FontCache:
    """One atlas per (pixel size, bold), built on first use."""

    def __init__(self):
        self._atlases: dict[tuple[int, bool], FontAtlas] = {}

    def get(self, size_px: float, bold: bool = False) -> FontAtlas:
        key = (int(max(6, min(256, round(size_px)))), bool(bold))
        a = self._atlases.get(key)
        if a is None:
            a = self._atlases[key] = FontAtlas.build(key[0], key[1])
        return a

    def __len__(self) -> int:
        return len(self._atlases)
