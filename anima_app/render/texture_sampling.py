"""A glTF sampler applied to a GL texture: its filters and wrap modes.

glTF's sampler values are OpenGL's enums, so they map one to one. An undefined filter is
ours to choose: trilinear minification and linear magnification (what three.js does).
Mipmaps are built only for a minification filter that reads them. moderngl sets REPEAT and
CLAMP_TO_EDGE but not MIRRORED_REPEAT; that one is set with ``glTexParameteri`` on the
texture (``context.gl_function``: through ctypes on the current context, with the texture
bound by moderngl first).
"""

from __future__ import annotations

import ctypes
import warnings

import moderngl

from ..assets.model import (
    CLAMP_TO_EDGE,
    LINEAR,
    LINEAR_MIPMAP_LINEAR,
    LINEAR_MIPMAP_NEAREST,
    MIRRORED_REPEAT,
    NEAREST_MIPMAP_LINEAR,
    NEAREST_MIPMAP_NEAREST,
    TextureSampler,
)
from .context import gl_function

_GL_TEXTURE_2D = 0x0DE1
_GL_TEXTURE_WRAP = {"s": 0x2802, "t": 0x2803}
_BIND_UNIT = 0   # where the texture is bound while its wrap mode is set (draws bind it again)
_MIPMAPPED = {NEAREST_MIPMAP_NEAREST, LINEAR_MIPMAP_NEAREST, NEAREST_MIPMAP_LINEAR, LINEAR_MIPMAP_LINEAR}


def gl_filters(sampler: TextureSampler) -> tuple[int, int]:
    """(minification, magnification) filter of a sampler, with our choice for undefined."""
    mn = LINEAR_MIPMAP_LINEAR if sampler.min_filter is None else sampler.min_filter
    mg = LINEAR if sampler.mag_filter is None else sampler.mag_filter
    return mn, mg


def apply_sampler(tex: moderngl.Texture, sampler: TextureSampler) -> None:
    """Give ``tex`` the sampler's filters (building its mipmaps if the minification filter
    uses them) and wrap modes."""
    mn, mg = gl_filters(sampler)
    if mn in _MIPMAPPED:
        tex.build_mipmaps()
    tex.filter = (mn, mg)
    tex.repeat_x = sampler.wrap_s != CLAMP_TO_EDGE
    tex.repeat_y = sampler.wrap_t != CLAMP_TO_EDGE
    mirrored = [axis for axis, mode in (("s", sampler.wrap_s), ("t", sampler.wrap_t)) if mode == MIRRORED_REPEAT]
    if mirrored:
        setter = gl_function("glTexParameteri", None, (ctypes.c_uint, ctypes.c_uint, ctypes.c_int))
        if setter is None:
            warnings.warn("MIRRORED_REPEAT: glTexParameteri was not found in the GL library; "
                          "the texture repeats instead", RuntimeWarning, stacklevel=2)
            return
        tex.use(_BIND_UNIT)
        for axis in mirrored:
            setter(_GL_TEXTURE_2D, _GL_TEXTURE_WRAP[axis], MIRRORED_REPEAT)
