"""Sun shadow maps: two orthographic cascades, with the static scene's depth cached.

Cascade 0 covers the near part of the view (camera distance ``near .. near_split``) with
small texels, which is what a contact shadow under a foot needs. It is fitted to the
bounding sphere of that frustum slice (so its size does not change as the camera turns)
and its centre is snapped to a grid of 1/``snap_steps`` of its width in light space: the
box does not move (and its cached depth stays valid) until the camera has moved about
that far, and when it moves it moves by whole texels, so shadow edges do not shimmer.

Cascade 1 covers the box of all static shadow casters (plus margins for characters; the
big ground plane does not cast, so it does not count). It only changes with the light or
the static geometry.

Each cascade's static depth changes only with its key (light direction, static scene
version, light-space box). Without dynamic casters the lit pass samples a static atlas
drawn when a key changed. With them (characters, moved meshes) the lit pass samples a
frame atlas that holds the static depth and theirs, and that is not redrawn every frame:
a cascade whose key changed is cleared and its static casters drawn whole; otherwise only
the light-space rectangles under this frame's and the previous frame's dynamic casters
are cleared (scissored) and redrawn with the static parts that reach them (a full redraw
also for a caster that cannot say where it is). Then the casters are drawn on top. The
result equals, texel for texel, the static depth drawn whole with the casters on top.

Nothing in these passes samples a texture. On llvmpipe (Mesa 22) a draw that samples a
texture an earlier draw rendered waits until the rasteriser has finished everything queued,
not only that texture, as long as the scene that drew it is still in the driver's list;
restoring the rectangles by copying from the static atlas made the shadow pass wait for the
whole previous frame whenever cascade 0's static depth had just been redrawn (a third of
the frames of a walk), and ``Renderer.prepare`` issues these passes while the driver is
still shading that frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import moderngl
import numpy as np

from .camera import CameraView, frustum_planes, orthographic, swept_spheres_in_frustum
from .shaders import GLSL_CONSTANTS, ShaderLibrary


@dataclass(frozen=True)
class ShadowSettings:
    """Shadow-map quality settings (see docs/rendering.md)."""

    size: int = 2048                 # texels per side of each cascade
    near_split: float = 5.0          # cascade 0 covers view distances up to this (metres)
    snap_steps: int = 8              # cascade 0 moves in steps of 1/snap_steps of its width
    normal_offset: float = 2.0       # lookup offset along the normal at grazing light, in texels
    depth_bias: float = 0.5          # constant depth bias, in texels of world size
    caster_margin_up: float = 3.0    # room above the static casters for dynamic ones (m)
    caster_margin_side: float = 3.0  # room beside them (m)
    caster_pad: float = 0.1          # dynamic casters' bounds are widened by this fraction (+2 texels)
    far_dynamic_every: int = 1       # the whole-scene cascade redraws moving casters every this many frames

    def __post_init__(self):
        if self.size < 64 or self.size & (self.size - 1):
            raise ValueError(f"shadow map size must be a power of two >= 64, got {self.size}")
        if self.snap_steps < 2 or self.size % self.snap_steps:
            raise ValueError("snap_steps must be >= 2 and divide the shadow map size")
        if not self.near_split > 0:
            raise ValueError("near_split must be > 0")
        if not (isinstance(self.far_dynamic_every, int) and 1 <= self.far_dynamic_every <= 8):
            raise ValueError(f"far_dynamic_every must be a whole number of frames 1..8, got {self.far_dynamic_every!r}")


CASCADE_BLEND = float(GLSL_CONSTANTS["CASCADE_BLEND"])   # shadows.glsl's hand-over band (one value, shaders.py)


def light_basis(direction) -> np.ndarray:
    """Rotation (4x4) from world to light space: the light looks down its -Z along ``direction``."""
    f = np.asarray(direction, dtype=np.float64)
    f = f / np.linalg.norm(f)
    hint = np.array([0.0, 1.0, 0.0]) if abs(f[1]) < 0.99 else np.array([0.0, 0.0, 1.0])
    s = np.cross(f, hint)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    return m


def box_corners(lo, hi) -> np.ndarray:
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    idx = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=bool)
    return np.where(idx, hi, lo)


def slice_bounding_sphere(camera: CameraView, near: float, far: float) -> tuple[np.ndarray, float]:
    """Smallest sphere around the frustum slice [near, far] of ``camera`` (centre, radius).

    It depends on the fov, aspect and distances only, not on where the camera looks.
    """
    ty = math.tan(math.radians(camera.fov_y_deg) / 2.0)
    k2 = ty * ty * (1.0 + camera.aspect * camera.aspect)  # squared corner slope
    a2, b2 = near * near * k2, far * far * k2
    z = (far * far + b2 - near * near - a2) / (2.0 * (far - near))
    z = min(max(z, near), far)
    r = math.sqrt((far - z) ** 2 + b2)
    return camera.eye + camera.forward * z, r


@dataclass
class Cascade:
    """One shadow cascade: its light matrix and the cache key of its static depth."""

    index: int
    light_vp: np.ndarray | None = None
    texel_ws: float = 0.0
    depth_range: float = 1.0
    key: tuple | None = None


class ShadowMaps:
    """The two cascades of the sun's shadow and the passes that fill them.

    Both cascades live side by side in one depth texture (2N x N; cascade i is the viewport
    (i*N, 0, N, N)). ``update(camera, sun_direction, static, dynamic)`` fits the cascades;
    without dynamic casters it redraws ``static_atlas`` when a key changed, with them it
    brings ``frame_atlas`` up to date (module docstring). ``texture`` is the atlas the lit
    pass samples this frame.

    A dynamic caster may have ``shadow_bounds()``: world-space spheres ``(centres (K, 3),
    radii (K,))`` that hold all of it (or ``None``). Without them the frame atlas is redrawn
    whole that frame and the next.

    ``static_renders`` counts the whole redraws of a cascade's static depth (in either
    atlas), ``dynamic_renders`` the frames with dynamic casters, ``full_redraws`` the frames
    that redrew the whole frame atlas and ``restored_texels`` the texels of static depth the
    last frame redrew, so tests and the benchmark can see what the caches saved.
    """

    def __init__(self, ctx: moderngl.Context, shaders: ShaderLibrary, settings: ShadowSettings | None = None):
        self.ctx = ctx
        self.settings = settings or ShadowSettings()
        self._prog = shaders.program("shadow.vert", "shadow.frag")
        n = self.settings.size
        self.static_atlas = self._depth_texture((2 * n, n))
        self._static_fbo = ctx.framebuffer(depth_attachment=self.static_atlas)
        self.frame_atlas: moderngl.Texture | None = None
        self._frame_fbo: moderngl.Framebuffer | None = None
        self.cascades = [Cascade(0), Cascade(1)]
        self.has_dynamic = False
        self.static_renders = [0, 0]
        self.dynamic_renders = 0
        self.full_redraws = 0
        self.restored_texels = 0
        self._static_keys: tuple | None = None  # cascade keys of the depth in static_atlas
        self._frame_keys: tuple | None = None   # cascade keys of the static depth in frame_atlas
        self._dirty: list[list[tuple]] = [[], []]  # per cascade: texel rects holding caster depth
        self._reach: list[np.ndarray] | None = None  # per cascade: which caster spheres reach it
        self._slices: dict[int, slice] = {}          # id(caster) -> its spheres in _reach
        self._cascade = 0                            # the cascade being drawn
        self.sun_direction: np.ndarray | None = None   # the last update's (the light's travel)
        self.skip_covered = True   # leave casters whose shadow lies wholly in cascade 0 out of cascade 1
        self.cull_by_view = True   # leave casters whose shadow cannot fall in the camera's view out of both
        self._view: tuple | None = None   # this frame's (frustum planes, lowest receiver height)
        self._fit_cache: tuple | None = None   # (sun, static scene) -> what fit() needs of them
        self._light: tuple | None = None       # the unit light direction of the last update
        self._far_phase = 0                    # frames since the whole-scene cascade last drew its casters
        self.far_skips = 0                     # frames that kept the whole-scene cascade's casters

    def _depth_texture(self, size) -> moderngl.Texture:
        tex = self.ctx.depth_texture(size)
        tex.compare_func = "<="
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        tex.repeat_x = tex.repeat_y = False
        return tex

    @property
    def texture(self) -> moderngl.Texture:
        """The atlas the lit pass samples this frame (static, or static + dynamic casters)."""
        return self.frame_atlas if self.has_dynamic and self.frame_atlas is not None else self.static_atlas

    def invalidate(self) -> None:
        """Force the next update to re-render the static depth (both cascades)."""
        for c in self.cascades:
            c.key = None
        self._static_keys = self._frame_keys = None

    # -- fitting -------------------------------------------------------------------------

    def fit(self, camera: CameraView, sun_direction, static) -> list[tuple]:
        """Light matrices of both cascades: [(light_vp, texel_ws, depth_range, box key), ...].

        The shadowed volume is the static casters' box, widened by ``caster_margin_side`` and
        raised by ``caster_margin_up`` (room for dynamic casters), reaching down to the lowest
        static vertex (the receivers under the casters). Outside it nothing static casts.
        """
        st = self.settings
        # the light's basis, the shadowed volume and the whole-scene cascade depend on the sun
        # and the static scene only: made once for them (a light basis costs ~0.3 ms a frame
        # of numpy in the game), kept while they stay the same
        key = (np.asarray(sun_direction, np.float64).tobytes(), id(static), static.version)
        if self._fit_cache is None or self._fit_cache[0] != key:
            self._fit_cache = (key, self._fit_scene(sun_direction, static))
        rot, d_near, d_far, whole = self._fit_cache[1]
        out = []
        # cascade 0: snapped sphere of the near view slice
        split = min(st.near_split, camera.far)
        centre, r = slice_bounding_sphere(camera, camera.near, split)
        R = r / (1.0 - math.sqrt(2.0) / st.snap_steps)
        step = 2.0 * R / st.snap_steps
        c_ls = rot[:3, :3] @ centre
        ix, iy = (round(v) for v in (c_ls[:2] / step).tolist())   # (half to even, as np.round)
        cx, cy = ix * step, iy * step
        proj0 = orthographic(cx - R, cx + R, cy - R, cy + R, d_near, d_far)
        out.append((proj0 @ rot, 2.0 * R / st.size, d_far - d_near, (ix, iy, round(R, 6))))
        out.append(whole)   # cascade 1: the whole scene
        return out

    def _fit_scene(self, sun_direction, static) -> tuple:
        """(light basis, depth range near and far, cascade 1's fit) for a sun and a static scene."""
        st = self.settings
        rot = light_basis(sun_direction)
        lo = np.asarray(static.caster_bounds[0], float) - [st.caster_margin_side, 0.0, st.caster_margin_side]
        hi = np.asarray(static.caster_bounds[1], float) + [st.caster_margin_side, st.caster_margin_up,
                                                            st.caster_margin_side]
        lo[1] = min(lo[1], float(static.bounds[0][1]))
        corners = box_corners(lo, hi) @ rot[:3, :3].T       # light-space corners
        depth = -corners[:, 2]
        d_near, d_far = float(depth.min()) - 1.0, float(depth.max()) + 1.0
        x0, y0 = corners[:, :2].min(axis=0)
        x1, y1 = corners[:, :2].max(axis=0)
        side = max(x1 - x0, y1 - y0) * 1.02
        mx, my = (x0 + x1) / 2, (y0 + y1) / 2
        proj1 = orthographic(mx - side / 2, mx + side / 2, my - side / 2, my + side / 2, d_near, d_far)
        return rot, d_near, d_far, (proj1 @ rot, side / st.size, d_far - d_near, (round(side, 6),))

    # -- rendering -----------------------------------------------------------------------

    def update(self, camera: CameraView, sun_direction, static, dynamic=()) -> None:
        """Bring both cascades up to date for this frame (see the class docstring)."""
        fits = self.fit(camera, sun_direction, static)
        self.sun_direction = np.asarray(sun_direction, float)   # (casters pick their detail by it)
        x, y, z = self.sun_direction.tolist()
        norm = max(math.sqrt(x * x + y * y + z * z), 1e-12)
        self._light = (x / norm, y / norm, z / norm)             # unit, the light's travel
        self._view = (frustum_planes(camera.view_proj), float(static.bounds[0][1]))
        light_key = tuple(np.round(self.sun_direction, 9).tolist())
        ctx = self.ctx
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
        ctx.depth_func = "<"
        n = self.settings.size
        keys = []
        for cascade, (light_vp, texel, depth_range, box_key) in zip(self.cascades, fits):
            keys.append((light_key, static.version, n, box_key))
            cascade.light_vp, cascade.texel_ws, cascade.depth_range = light_vp, texel, depth_range
            cascade.key = keys[-1]
        casters = [d for d in dynamic if getattr(d, "casts_shadow", True)]
        self.has_dynamic = bool(casters)
        if casters:
            self._render_dynamic(casters, static)
            self.dynamic_renders += 1
        elif self._static_keys != tuple(keys):
            # no casters: the lit pass samples the static depth itself. One full clear of the
            # atlas is much cheaper than a scissored clear per cascade on a software
            # rasteriser, so a change of either redraws both
            self._static_fbo.use()
            ctx.viewport = (0, 0, 2 * n, n)
            ctx.clear(depth=1.0)
            for cascade, key in zip(self.cascades, keys):
                ctx.viewport = (cascade.index * n, 0, n, n)
                self._draw_static(cascade, static)
                if self._static_keys is None or self._static_keys[cascade.index] != key:
                    self.static_renders[cascade.index] += 1
            self._static_keys = tuple(keys)

    def _draw_static(self, cascade: Cascade, static, rect: tuple | None = None) -> None:
        """The static casters' depth in a cascade: all of it, or (``rect``, texels of the
        cascade's viewport) the caster parts that reach that rectangle."""
        if static.shadow_index_count:
            self._prog["u_light_vp"].write(_mat(cascade.light_vp))
            self._prog["u_model"].write(_EYE4)
            static.draw_depth(None if rect is None else rect_planes(cascade.light_vp, rect, self.settings.size))

    def caster_rects(self, casters) -> list[list[tuple]] | None:
        """Per cascade, the texel rectangles ``(x, y, w, h)`` (inside the cascade's own N x N
        viewport) that hold the casters' depth: the light-space squares around their bounding
        spheres, widened by ``caster_pad`` and 2 texels, overlapping ones merged. ``None`` when
        a caster has no bounds."""
        spheres, culls = [], []
        self._reach, self._slices = None, {}
        k = 0
        for d in casters:
            fn = getattr(d, "shadow_bounds", None)
            b = fn() if fn is not None else None
            if b is None:
                return None
            c, r = np.asarray(b[0], np.float64).reshape(-1, 3), np.asarray(b[1], np.float64).reshape(-1)
            if not (np.isfinite(c).all() and np.isfinite(r).all()) or c.shape[0] != r.shape[0]:
                return None
            spheres.append((c, r))
            culls.append(np.full(c.shape[0], bool(getattr(d, "culls_by_cascade", False))))
            self._slices[id(d)] = slice(k, k + c.shape[0])
            k += c.shape[0]
        if not spheres:
            return [[], []]
        centres = np.concatenate([c for c, _ in spheres])
        radii = np.concatenate([r for _, r in spheres]) * (1.0 + self.settings.caster_pad)
        n = self.settings.size
        cull = np.concatenate(culls)
        seen = self.shadow_in_view(centres, radii) if self.cull_by_view else None
        if seen is not None:
            seen |= ~cull   # (casters that cannot leave instances out are drawn whole)
        out, reach = [], []
        inner0 = np.zeros(centres.shape[0], bool)   # wholly inside cascade 0 (set by cascade 0)
        for cascade in self.cascades:
            vp = cascade.light_vp
            uv = (centres @ vp[:2, :3].T + vp[:2, 3]) * 0.5 + 0.5            # ortho: w == 1
            half = radii[:, None] * np.linalg.norm(vp[:2, :3], axis=1)[None, :] * 0.5
            lo = np.floor((uv - half) * n).astype(np.int64) - 2
            hi = np.ceil((uv + half) * n).astype(np.int64) + 2
            lo, hi = np.minimum(np.maximum(lo, 0), n), np.minimum(np.maximum(hi, 0), n)
            keep = (hi > lo).all(axis=1)
            if seen is not None:
                keep &= seen
            if cascade.index == 1:
                # A caster's shadow falls along the light: at its own light-space x, y. Where
                # that square lies wholly inside cascade 0, clear of the hand-over band (and
                # of the lookups' normal offset), every fragment it can shadow samples
                # cascade 0 (shadows.glsl), so cascade 1 need not draw it: the lit image is
                # the same, texel for texel.
                if self.skip_covered:
                    keep &= ~(cull & inner0)
            else:
                margin = CASCADE_BLEND + (2.0 + 2.0 * self.settings.normal_offset) / n
                inner0 = ((uv - half) >= margin).all(axis=1) & ((uv + half) <= 1.0 - margin).all(axis=1)
            reach.append(keep)
            out.append(_merge_rects(np.concatenate([lo[keep], hi[keep]], axis=1)))
        self._reach = reach
        return out

    def shadow_in_view(self, centres: np.ndarray, radii: np.ndarray) -> np.ndarray | None:
        """(K,) bool: the shadow of the sphere can fall inside this frame's view frustum.

        A sphere darkens only the points it passes over when swept along the light, down to
        the lowest receiver (the static scene's lowest vertex): a capsule. Where that capsule
        lies wholly outside one of the camera's frustum planes, no fragment of the lit pass
        can sample the caster's depth, so neither cascade draws it (a townsman behind the
        camera with his shadow behind it too). The radius is widened by the lookups' reach
        (normal offset, filter taps, the depth's linear filter): 8 texels of the coarser
        cascade. None: no view this frame (everything is drawn)."""
        if self._view is None or self.sun_direction is None:
            return None
        planes, floor = self._view
        light = self._light
        down = -light[1]
        pad = radii + 8.0 * max(c.texel_ws for c in self.cascades)
        drop = centres[:, 1] - floor + pad   # how far the sphere falls to pass the lowest receiver
        lengths = np.minimum(np.maximum(drop / down, 0.0), 1.0e4) if down > 1e-3 else np.full(len(radii), 1.0e4)
        return swept_spheres_in_frustum(centres, pad, light, lengths, planes)

    def instances_in_cascade(self, caster) -> np.ndarray | None:
        """For a caster drawing several instances: which of its ``shadow_bounds`` spheres
        reach the cascade being drawn (bool (K,)); None: draw them all. Instances outside a
        cascade's box (far townsfolk, for the near cascade) need not be drawn into it."""
        sl = self._slices.get(id(caster))
        if self._reach is None or sl is None:
            return None
        return self._reach[self._cascade][sl]

    def cascade_texel_ws(self) -> float:
        """World size of one texel of the cascade being drawn (casters pick their level of
        detail by it)."""
        return float(self.cascades[self._cascade].texel_ws)

    def _render_dynamic(self, casters, static) -> None:
        """The frame atlas: the static depth, then the casters (see "Dynamic casters" in
        docs/rendering.md). Its static depth is drawn in place: whole where a cascade's key
        changed, else only in the rectangles the last and this frame's casters cover, each
        cleared and redrawn with the static parts that reach it. Nothing here samples a
        texture, so no draw waits for the rasteriser (the static atlas is not read)."""
        ctx = self.ctx
        n = self.settings.size
        if self.frame_atlas is None:
            self.frame_atlas = self._depth_texture((2 * n, n))
            self._frame_fbo = ctx.framebuffer(depth_attachment=self.frame_atlas)
        self._frame_fbo.use()
        keys = tuple(c.key for c in self.cascades)
        rects = self.caster_rects(casters)
        old = self._frame_keys
        stale = [rects is None or old is None or old[i] != keys[i] for i in (0, 1)]
        # the whole-scene cascade holds far casters, at texels of several cm: it keeps the
        # last drawn frame's casters for far_dynamic_every - 1 frames (a caster walking at
        # 1.4 m/s moves 2.3 cm a frame); cascade 0, the near and sharp one, is drawn every frame
        every = self.settings.far_dynamic_every
        keep_far = not stale[1] and every > 1 and self._far_phase % every != 0
        self._far_phase = 1 if not keep_far else self._far_phase + 1
        if keep_far:
            self.far_skips += 1
        ctx.scissor = None
        ctx.depth_func = "<"
        self.restored_texels = 0
        if all(stale):
            ctx.viewport = (0, 0, 2 * n, n)
            ctx.clear(depth=1.0)
            self.full_redraws += 1
        for cascade in self.cascades:
            i = cascade.index
            ctx.viewport = (i * n, 0, n, n)
            if stale[i]:
                if not all(stale):
                    ctx.clear(depth=1.0, viewport=(i * n, 0, n, n))
                self._draw_static(cascade, static)
                self.static_renders[i] += 1
                self.restored_texels += n * n
            elif not (i == 1 and keep_far):   # (else its casters' depth stays as drawn)
                both = np.array([(x, y, x + w, y + h) for x, y, w, h in self._dirty[i] + rects[i]], np.int64)
                for x, y, w, h in _merge_rects(both.reshape(-1, 4)):
                    ctx.clear(depth=1.0, viewport=(i * n + x, y, w, h))
                    ctx.scissor = (i * n + x, y, w, h)
                    self._draw_static(cascade, static, (x, y, w, h))
                    self.restored_texels += w * h
                ctx.scissor = None
        for cascade in self.cascades:
            if cascade.index == 1 and keep_far:
                continue
            ctx.viewport = (cascade.index * n, 0, n, n)
            self._cascade = cascade.index
            for d in casters:
                d.draw_shadow(self, cascade.light_vp)
        self._frame_keys = keys
        # without bounds the casters' depth may be anywhere: the next frame redraws it all
        if rects is None:
            self._dirty = [[(0, 0, n, n)], [(0, 0, n, n)]]
        else:
            self._dirty = [rects[0], self._dirty[1] if keep_far else rects[1]]

    @property
    def program(self) -> moderngl.Program:
        """The depth-only program for rigid meshes (u_light_vp, u_model)."""
        return self._prog

    def release(self) -> None:
        for obj in (self._static_fbo, self.static_atlas, self._frame_fbo, self.frame_atlas):
            if obj is not None:
                obj.release()


def _merge_rects(boxes: np.ndarray) -> list[tuple]:
    """Boxes ``(x0, y0, x1, y1)`` (K, 4) as rects ``(x, y, w, h)`` to copy, every input texel
    in at least one of them.

    Two overlapping (or touching) boxes become their common bounding box when that is no
    larger than the two together (nested or much-overlapping ones: fewer, not larger,
    copies); otherwise both stay and their overlap is copied twice (harmless: the same
    texels). A dense crowd therefore does not grow into one box around all of it.
    """
    def area(b):
        return (b[2] - b[0]) * (b[3] - b[1])

    merged = [list(map(int, b)) for b in boxes if b[2] > b[0] and b[3] > b[1]]
    changed = True
    while changed and len(merged) > 1:
        changed = False
        out: list[list[int]] = []
        for b in merged:
            for m in out:
                if b[0] <= m[2] and m[0] <= b[2] and b[1] <= m[3] and m[1] <= b[3]:
                    u = [min(m[0], b[0]), min(m[1], b[1]), max(m[2], b[2]), max(m[3], b[3])]
                    if area(u) <= area(m) + area(b):
                        m[:] = u
                        changed = True
                        break
            else:
                out.append(b)
        merged = out
    return [(x0, y0, x1 - x0, y1 - y0) for x0, y0, x1, y1 in merged]


def rect_planes(light_vp: np.ndarray, rect: tuple, size: int) -> np.ndarray:
    """(6, 4) frustum planes of a texel rectangle ``(x, y, w, h)`` of a cascade's ``size``
    x ``size`` viewport, widened by half a texel (``frustum_planes`` of the cascade's clip
    matrix narrowed to the rectangle)."""
    x, y, w, h = rect
    x0, x1 = (2.0 * (x - 0.5) / size - 1.0, 2.0 * (x + w + 0.5) / size - 1.0)
    y0, y1 = (2.0 * (y - 0.5) / size - 1.0, 2.0 * (y + h + 0.5) / size - 1.0)
    narrow = np.array([[2.0 / (x1 - x0), 0.0, 0.0, -(x1 + x0) / (x1 - x0)],
                       [0.0, 2.0 / (y1 - y0), 0.0, -(y1 + y0) / (y1 - y0)],
                       [0.0, 0.0, 1.0, 0.0],
                       [0.0, 0.0, 0.0, 1.0]])
    return frustum_planes(narrow @ np.asarray(light_vp, np.float64))


_EYE4 = np.eye(4, dtype=np.float32).tobytes()   # identity u_model (symmetric: no transpose)


def _mat(m: np.ndarray) -> bytes:
    """A column-vector 4x4 matrix as GLSL (column-major) float32 bytes."""
    return np.ascontiguousarray(np.asarray(m, dtype=np.float32).T).tobytes()
