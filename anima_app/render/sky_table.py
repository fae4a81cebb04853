"""The sky's CPU side: its colour table (``sky_table``) and where the sun's glow can be
seen (``sun_glow_rect``).

The sky pass (``sky.frag``) looks the sky's colour along a view ray up in a 1-D table of
the ray's height, instead of evaluating ``sky.glsl`` per pixel. The table depends on the eye's
height, so it changes most frames. It is computed here in numpy (1024 texels, about 0.1 ms)
and written into a texture made for it, rather than drawn by a shader pass: on llvmpipe a
draw that samples a texture some earlier draw rendered waits for *everything* queued
(until the scene that drew it is recycled), so a table drawn on the GPU made the sky draw
at the end of the frame wait for the whole lit pass once the frame's passes are issued
while the driver still shades the previous frame (``Renderer.prepare``). A texture filled
from the CPU is never a render target, and a new one each time the table changes is never
referenced by a queued scene, so nothing waits.

``sky_table`` is ``sky_color`` of ``shaders/sky.glsl`` formula for formula, at the texel
positions ``sky.frag`` reads (texel i at s = 2 i / (width - 1) - 1, ray height t = s |s|);
``tests/test_render_pixels.py`` checks the sky drawn from it against ``sky.glsl``
evaluated per pixel (``SKY_DIRECT``) to 1/255.

Most of the sky is far from the sun, where its colour is the table's alone. So the table
is also uploaded already encoded for output (``output_encoding``), as 8-bit colours like
the target's, and the sky is drawn in two programs: the plain one outputs the encoded
table (one fetch a pixel, of 8-bit texels: cheaper than half floats on llvmpipe), and
the one with the sun adds the glow and the disc to the linear (half-float) table and encodes
per pixel, only inside ``sun_glow_rect``. A software rasteriser runs both sides of a
branch on every pixel, so the split has to be by draw (scissor rectangles), not by an
``if`` in one shader: the glow and the encoding were a third of the sky's cost.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .shaders import GLSL_CONSTANTS

# sky.frag adds the glow only where the view ray's cosine to the sun exceeds this
SUN_GLOW_COS = float(GLSL_CONSTANTS["SUN_GLOW_COS"])


def sky_table(width: int, eye_y: float, ground_height: float, horizon_fog: float, zenith_srgb, horizon_srgb,
              sky_ground, sun_dir, sun_radiance, ambient_sky, fog_color, fog_range) -> np.ndarray:
    """(width, 4) float32 linear RGB (alpha 1) of the sky along rays of height t = s |s|.

    Colours are as the sky shader's uniforms: the gradient's ends in sRGB, the rest linear
    and already multiplied by their intensity (``Environment.light_uniforms``)."""
    f = np.float32
    s = np.linspace(-1.0, 1.0, int(width), dtype=np.float64).astype(f)
    t = s * np.abs(s)
    up = t >= 0
    out = np.ones((s.size, 4), f)
    zen, hor, fog = (np.asarray(v, f) for v in (zenith_srgb, horizon_srgb, fog_color))
    # above the horizon: the gradient (mixed in sRGB), the fog gathering in a band
    tu = t[up, None]
    c = np.power(hor + (zen - hor) * np.sqrt(tu), f(2.2))
    x = np.clip(tu / f(0.15), 0, 1)
    band = 1 - x * x * (3 - 2 * x)
    amount = band * (f(horizon_fog) + (1 - f(horizon_fog)) * band * band)
    out[up, :3] = c + (fog - c) * amount
    # below: the endless ground, lit as a flat floor and fogged by its distance
    td = t[~up, None]
    h = f(eye_y) - f(ground_height)
    dist = h / -td if h > 0 else np.full_like(td, 1e9)
    lit = np.asarray(ambient_sky, f) + np.asarray(sun_radiance, f) * max(-float(sun_dir[1]), 0.0)
    base = np.asarray(sky_ground, f) * lit
    lo, hi = float(fog_range[0]), float(fog_range[1])
    u = np.clip((dist - f(lo)) / f(max(hi - lo, 1e-3)), 0, 1)
    u = u * u * (3 - 2 * u)
    out[~up, :3] = base + (fog - base) * u
    return out


def sun_glow_rect(view_proj: np.ndarray, sun_dir, size: tuple[int, int], margin_deg: float = 1.0,
                  segments: int = 64) -> tuple[int, int, int, int] | None:
    """The pixels (x, y, w, h from the bottom-left, a scissor box) that hold every view ray
    whose cosine to the sun exceeds ``SUN_GLOW_COS``, or None if no such ray is in view.

    The cone around the sun, widened by ``margin_deg`` (more than the inscribed polygon
    loses), is a polygon of ``segments`` directions; it is clipped to the half-space in
    front of the eye in clip space (a direction's w), projected and boxed: conservative,
    so outside the box the sky needs no glow. Directions, not points: the sky is at
    infinity, so the eye's position does not matter."""
    W, H = int(size[0]), int(size[1])
    dirs = _glow_cone(tuple(float(x) for x in np.asarray(sun_dir, np.float64).reshape(3)), margin_deg, segments)
    clip = dirs @ np.asarray(view_proj, np.float64)[:, :3].T   # (K, 4): directions have w = 0 in world
    eps = 1e-6
    w = clip[:, 3]
    inside = w >= eps
    if not inside.any():
        return None
    # the clipped polygon's corners (their order does not matter to a box): the directions
    # in front, and where an edge around the loop crosses w = eps
    nxt = np.roll(clip, -1, axis=0)
    cross = inside != np.roll(inside, -1)
    f = (eps - w[cross]) / (nxt[cross, 3] - w[cross])
    pts = np.concatenate((clip[inside], clip[cross] + f[:, None] * (nxt[cross] - clip[cross])))
    ndc = pts[:, :2] / pts[:, 3:4]
    x0 = math.floor((ndc[:, 0].min() * 0.5 + 0.5) * W) - 1
    x1 = math.ceil((ndc[:, 0].max() * 0.5 + 0.5) * W) + 1
    y0 = math.floor((ndc[:, 1].min() * 0.5 + 0.5) * H) - 1
    y1 = math.ceil((ndc[:, 1].max() * 0.5 + 0.5) * H) + 1
    x0, x1, y0, y1 = max(x0, 0), min(x1, W), max(y0, 0), min(y1, H)
    if x1 <= x0 or y1 <= y0:
        return None
    return x0, y0, x1 - x0, y1 - y0


def around(rect: tuple[int, int, int, int] | None, size: tuple[int, int]) -> list[tuple[int, int, int, int] | None]:
    """Scissor boxes that cover the target outside ``rect`` without overlap (up to four
    bands; [None]: the whole target, when there is no rect)."""
    if rect is None:
        return [None]
    W, H = int(size[0]), int(size[1])
    x, y, w, h = rect
    bands = [(0, 0, W, y), (0, y + h, W, H - y - h), (0, y, x, h), (x + w, y, W - x - w, h)]
    return [b for b in bands if b[2] > 0 and b[3] > 0]


@functools.lru_cache(maxsize=8)
def _glow_cone(sun_dir: tuple[float, float, float], margin_deg: float, segments: int) -> np.ndarray:
    """(segments, 3) unit directions around the sun at the glow's angle plus the margin."""
    a = -np.asarray(sun_dir, np.float64)
    a /= np.linalg.norm(a)
    u = np.cross(a, (0.0, 1.0, 0.0) if abs(a[1]) < 0.9 else (1.0, 0.0, 0.0))
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    theta = math.acos(SUN_GLOW_COS) + math.radians(margin_deg)
    phi = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    return math.cos(theta) * a + math.sin(theta) * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v)
