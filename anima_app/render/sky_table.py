"""The sky's colour table, tabulated on the CPU (``sky_table``).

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
"""

from __future__ import annotations

import numpy as np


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
