"""The renderer: draws a :class:`~anima_app.render.frame.FrameView` into a render target.

Passes of one frame (``Renderer.prepare``, then ``Renderer.draw``):

0. ``prepare``: the sky's colour table (computed on the CPU, ``sky_table.py``, when the
   eye's height or the environment changed) and the shadows: fit the two sun cascades,
   redraw a cascade's static depth only where it changed, draw dynamic casters
   (``anima_app.render.shadow``). A game loop calls it before its present, so these draws
   are issued while the driver still shades the previous frame; ``draw`` calls it itself
   otherwise. Nothing in it samples a texture an earlier draw rendered: on llvmpipe such a
   draw waits until the rasteriser has finished everything queued;
1. lit pass: dynamic objects and characters (flushed after each run of instances, so the
   driver's threads shade them while the rest is issued), then the static scene (one draw
   of the merged meshes; after the characters, which cover some of it, so fewer of its
   fragments are shaded); flat per-face normals, vertex colours, sun * shadow +
   hemispheric ambient, distance fog, sRGB output (``static.vert`` + ``lit.frag``);
2. debug lines;
3. sky: a full-screen triangle at the far plane fills the pixels no geometry covered; with
   the sun's glow only in the box where it can be seen, the table's encoded colour around
   it (scissored draws, ``sky_table.sun_glow_rect``).

The renderer knows nothing of game state. It owns GPU resources only: programs (through a
per-context :class:`ShaderLibrary`), the shadow maps, uploaded meshes.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import moderngl
import numpy as np

from ..geometry import MeshData, merge
from .camera import boxes_in_frustum, frustum_planes, true_runs
from .color import output_encoding, srgb_to_linear
from .context import RenderTarget, gl_flush
from .frame import Environment, FrameView
from .screen_cover import ScreenCovers, cover_polygons
from .shaders import ShaderLibrary
from .shadow import _EYE4, ShadowMaps, ShadowSettings, _mat
from .sky_table import around, sky_table, sun_glow_rect

_VERSION = itertools.count(1)
VERTEX_FORMAT = "3f 3f 3f"
VERTEX_ATTRS = ("in_position", "in_normal", "in_color")
_EYE3 = np.eye(3, dtype=np.float32).tobytes()   # identity u_normal_matrix
SKY_LUT_WIDTH = 1024   # texels of the sky's colour table (sky_table.py), densest at the horizon
SKY_LUT_UNIT = 5       # the texture unit the sky pass reads it from (skinned.py uses 3 and 4)
PCF_TAPS = (9, 4, 1)   # shadow filter kernels shadows.glsl compiles (SHADOW_PCF_TAPS)
LINES_SEE_THROUGH = 0.35   # debug lines behind geometry are drawn too, at this opacity (0: hidden)


@dataclass(frozen=True)
class RenderSettings:
    """Renderer quality settings."""

    shadows: ShadowSettings = field(default_factory=ShadowSettings)
    horizon_fog: float = 0.6   # how much fog colour gathers at the sky's horizon (0..1)
    pcf_taps: int = 9          # shadow filter taps per fragment: 9 (smooth), 4 or 1 (cheapest)
    cull_back_faces: bool = True   # lit pass: skip faces turned away (MeshData winds CCW outside)
    submit_in_chunks: bool = True  # lit pass: flush after each run of character instances (PassContext.submit)

    def __post_init__(self):
        if self.pcf_taps not in PCF_TAPS:
            raise ValueError(f"pcf_taps must be one of {PCF_TAPS}, got {self.pcf_taps}")
        if not 0.0 <= self.horizon_fog <= 1.0:
            raise ValueError(f"horizon_fog must be in 0..1, got {self.horizon_fog}")


class GpuMesh:
    """Triangles uploaded once: interleaved position / normal / linear colour + indices.

    Shadow casters come first in the index buffer, so the depth pass draws the first
    ``shadow_index_count`` indices and the lit pass all ``index_count``. ``bounds`` and
    ``caster_bounds`` are the (min (3,), max (3,)) of all vertices and of the casters'.

    The index buffer is made of parts, each with its box (``part_lo``, ``part_hi``, its
    ``part_first`` index and ``part_count``): one per mesh, and a mesh of more than
    ``CHUNK_TRIANGLES`` triangles (the uneven patch: 4608 of the test scene's 5320) split
    into square chunks of about that many. ``draw_lit(program, planes)`` draws only the parts
    whose box is not wholly outside a frustum plane, in runs of consecutive parts (the
    triangles outside the view make no fragments: the image is the same; llvmpipe shades
    every vertex drawn on the drawing thread, so a patch behind the camera costs its
    vertices). ``last_drawn_triangles`` counts what the last lit draw drew.
    """

    def __init__(self, ctx: moderngl.Context, lit_prog, shadow_prog, meshes: list[MeshData], name: str):
        meshes = [m for m in meshes if m.indices.size]
        casters = [m for m in meshes if m.cast_shadows]
        others = [m for m in meshes if not m.cast_shadows]
        merged = merge(name, casters + others)
        parts = _parts(merged, casters + others)
        self.part_lo, self.part_hi, self.part_first, self.part_count = parts
        self.last_drawn_triangles = 0
        self.name = name
        self.version = next(_VERSION)
        self.index_count = int(merged.indices.size)
        self.shadow_index_count = int(sum(m.indices.size for m in casters))
        self._caster_parts = int(np.count_nonzero(self.part_first < self.shadow_index_count))   # (a prefix)
        self.triangle_count = self.index_count // 3
        self.mesh_count = len(meshes)
        self.bounds = _bounds([m.positions for m in meshes])
        self.caster_bounds = _bounds([m.positions for m in casters])
        data = np.concatenate(
            (merged.positions, merged.normals, srgb_to_linear(merged.colors[:, :3])), axis=1
        ).astype(np.float32)
        self._objects = []
        if self.index_count:
            self.vbo = ctx.buffer(data.tobytes())
            self.ibo = ctx.buffer(merged.indices.astype(np.uint32).tobytes())
            self.vao_lit = ctx.vertex_array(lit_prog, [(self.vbo, VERTEX_FORMAT, *VERTEX_ATTRS)],
                                            index_buffer=self.ibo, index_element_size=4)
            self.vao_shadow = ctx.vertex_array(shadow_prog, [(self.vbo, "3f 24x", "in_position")],
                                               index_buffer=self.ibo, index_element_size=4)
            self._objects = [self.vao_lit, self.vao_shadow, self.vbo, self.ibo]
        self._ctx = ctx
        self._lit_prog = lit_prog
        self._vaos: dict[int, moderngl.VertexArray] = {}

    def draw_lit(self, program: moderngl.Program | None = None, planes: np.ndarray | None = None) -> None:
        """Draw the triangles with the lit program (or another one with the same inputs):
        all, or with ``planes`` ((6, 4) frustum planes, ``camera.frustum_planes``) the parts
        whose box is in the view."""
        if not self.index_count:
            return
        vao = self.vao_lit
        if program is not None and program is not self._lit_prog:
            vao = self._vaos.get(program.glo)
            if vao is None:
                vao = self._ctx.vertex_array(program, [(self.vbo, VERTEX_FORMAT, *VERTEX_ATTRS)],
                                             index_buffer=self.ibo, index_element_size=4)
                self._vaos[program.glo] = vao
                self._objects.insert(0, vao)
        if planes is None:
            vao.render(moderngl.TRIANGLES, vertices=self.index_count)
            self.last_drawn_triangles = self.triangle_count
            return
        drawn = 0
        for first, count in _visible_runs(self.part_lo, self.part_hi, self.part_first, self.part_count, planes):
            vao.render(moderngl.TRIANGLES, vertices=count, first=first)
            drawn += count
        self.last_drawn_triangles = drawn // 3

    def draw_depth(self, planes: np.ndarray | None = None) -> None:
        """Draw the shadow casters' depth: all, or with ``planes`` ((6, 4), the frustum of a
        light-space rectangle) the caster parts whose box reaches into it."""
        if not self.shadow_index_count:
            return
        if planes is None:
            self.vao_shadow.render(moderngl.TRIANGLES, vertices=self.shadow_index_count)
            return
        k = self._caster_parts
        for first, count in _visible_runs(self.part_lo[:k], self.part_hi[:k], self.part_first[:k],
                                          self.part_count[:k], planes):
            self.vao_shadow.render(moderngl.TRIANGLES, vertices=count, first=first)

    def release(self) -> None:
        for obj in self._objects:
            obj.release()
        self._objects = []
        self.index_count = self.shadow_index_count = 0


class StaticScene(GpuMesh):
    """The static scene, uploaded once (``Renderer.upload_static``); a handle for FrameView.

    ``version`` is unique per upload: the shadow cache keys on it. ``covers`` holds its
    largest convex faces (``screen_cover``): a view that one of them covers has no sky to
    draw.
    """

    def __init__(self, ctx: moderngl.Context, lit_prog, shadow_prog, meshes: list[MeshData], name: str):
        super().__init__(ctx, lit_prog, shadow_prog, meshes, name)
        meshes = [m for m in meshes if m.indices.size]
        if meshes:
            offsets = np.cumsum([0] + [m.positions.shape[0] for m in meshes[:-1]])
            pts = np.concatenate([m.positions for m in meshes])
            tris = np.concatenate([m.indices.astype(np.int64) + o for m, o in zip(meshes, offsets)])
            self.covers = ScreenCovers(cover_polygons(pts, tris))
        else:
            self.covers = ScreenCovers(np.zeros((0, 4, 3)))


class MeshInstance:
    """A rigid mesh drawn anew each frame with a model matrix (a :class:`DynamicDrawable`)."""

    def __init__(self, mesh: GpuMesh, model: np.ndarray | None = None, casts_shadow: bool = True):
        self.mesh = mesh
        self.model = np.eye(4) if model is None else np.asarray(model, dtype=np.float64)
        self.casts_shadow = casts_shadow

    def shadow_bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The world-space sphere around the moved mesh's box (centres (1, 3), radii (1,))."""
        lo, hi = (np.asarray(b, np.float64) for b in self.mesh.bounds)
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()) or (hi < lo).any():
            return None
        c = 0.5 * (lo + hi)
        r = 0.5 * float(np.linalg.norm(hi - lo)) * float(np.linalg.norm(self.model[:3, :3], axis=0).max())
        return (self.model[:3, :3] @ c + self.model[:3, 3])[None, :], np.array([r])

    def draw_shadow(self, shadows: ShadowMaps, light_vp: np.ndarray) -> None:
        prog = shadows.program
        prog["u_light_vp"].write(_mat(light_vp))
        prog["u_model"].write(_mat(self.model))
        self.mesh.draw_depth()

    def draw_color(self, pass_ctx: PassContext) -> None:
        prog = pass_ctx.lit_program
        prog["u_model"].write(_mat(self.model))
        nm = np.linalg.inv(self.model[:3, :3]).T
        prog["u_normal_matrix"].write(np.ascontiguousarray(nm.T.astype(np.float32)).tobytes())
        self.mesh.draw_lit(prog)
        prog["u_model"].write(_EYE4)
        prog["u_normal_matrix"].write(_EYE3)


@dataclass
class PassContext:
    """What a dynamic drawable sees in the lit pass: the renderer, the frame, the program
    with all lighting uniforms set. ``prepare_lit(program)`` sets the same uniforms (and
    shadow textures) on another program that uses ``lit.frag`` (e.g. a skinned one)."""

    renderer: Renderer
    view: FrameView
    lit_program: moderngl.Program

    def prepare_lit(self, program: moderngl.Program) -> None:
        self.renderer._set_lit_uniforms(program, self.view)

    def submit(self) -> None:
        """Hand the draws issued so far to the driver (``glFlush``), between the groups of a
        drawable's draws. On llvmpipe the lit pass is shaded only once it is flushed, and its
        threads sat idle while the main thread issued the characters (their vertex shading
        runs on it); flushed after each run of instances, the threads shade the first
        characters while the rest are issued. On a GPU a flush is a cheap submit."""
        if self.renderer.settings.submit_in_chunks:
            gl_flush()


@dataclass
class FrameStats:
    drawn: bool = False
    shadow_static_renders: int = 0
    triangles: int = 0
    sky_drawn: bool = False   # False where a face of the static scene covers the view


class Renderer:
    """Draws FrameViews. One per GL context; create it after the context is current."""

    def __init__(self, ctx: moderngl.Context, settings: RenderSettings | None = None,
                 shaders: ShaderLibrary | None = None):
        self.ctx = ctx
        self.settings = settings or RenderSettings()
        self.cull_static = True   # draw only the static parts in the view (GpuMesh.draw_lit)
        self.shaders = shaders or ShaderLibrary(ctx)
        self.lit_defines = {"SHADOW_PCF_TAPS": self.settings.pcf_taps}
        self.lit_program = self.shaders.program("static.vert", "lit.frag", defines=self.lit_defines)
        # frames without shadows use a variant compiled without the lookups (see shadows.glsl)
        self.unshadowed_defines = {**self.lit_defines, "SHADOWS_OFF": 1}
        self.lit_program_unshadowed = self.shaders.program("static.vert", "lit.frag",
                                                           defines=self.unshadowed_defines)
        self.frame_lit_defines = self.lit_defines   # the defines of this frame's lit programs
        # the sky: the plain program outside the sun's glow box, the one with the sun inside
        self.sky_program = self.shaders.program("sky.vert", "sky.frag")
        self.sky_plain_program = self.shaders.program("sky.vert", "sky.frag", defines={"SKY_PLAIN": 1})
        self.line_program = self.shaders.program("lines.vert", "lines.frag")
        self.shadows = ShadowMaps(ctx, self.shaders, self.settings.shadows)
        self._sky_vao = ctx.vertex_array(self.sky_program, [])
        self._sky_plain_vao = ctx.vertex_array(self.sky_plain_program, [])
        self.last_sky_glow_rect: tuple[int, int, int, int] | None = None   # of the last frame
        # the sky's colour against the view ray's height, tabulated when it changes (sky_table)
        self.sky_lut: moderngl.Texture | None = None
        self.sky_plain_lut: moderngl.Texture | None = None
        self.sky_lut_tables = 0   # how many tables were made (a new texture each)
        self._sky_lut_key = None
        self._line_vbo: moderngl.Buffer | None = None
        self._line_vao = None
        self._line_capacity = 0
        self._shadows_on = False
        self._prepared: tuple | None = None   # (view, stats) of prepare()
        self.last_stats = FrameStats()

    # -- resources ------------------------------------------------------------------------

    def upload_static(self, meshes: list[MeshData]) -> StaticScene:
        """Upload the static scene once: all meshes merged into one vertex and index buffer."""
        return StaticScene(self.ctx, self.lit_program, self.shadows.program, list(meshes), "static")

    def upload_mesh(self, meshes: list[MeshData] | MeshData, name: str = "mesh") -> GpuMesh:
        """Upload a mesh to draw with a model matrix (``MeshInstance``)."""
        ms = [meshes] if isinstance(meshes, MeshData) else list(meshes)
        return GpuMesh(self.ctx, self.lit_program, self.shadows.program, ms, name)

    # -- drawing --------------------------------------------------------------------------

    def prepare(self, view: FrameView) -> None:
        """The passes before the lit one (the sky's table, the shadow maps), for ``view``.

        ``draw`` does this itself unless it was called for the same view. A game loop calls
        it before the present (the swap, which waits for the previous frame), so the main
        thread issues the shadow draws while the rasteriser still shades the last frame:
        on llvmpipe the lit pass's first draw waits for the shadow atlas it samples, and
        otherwise that wait and the present's would come one after the other."""
        stats = FrameStats()
        dynamic = [*view.dynamic, *view.characters]
        static = view.static
        shadows_on = bool(view.shadows and static is not None and (static.shadow_index_count or dynamic))
        self._update_sky_lut(view)
        if shadows_on:
            before = sum(self.shadows.static_renders)
            self.shadows.update(view.camera, view.environment.sun_direction, static,
                                [d for d in dynamic if d.casts_shadow])
            stats.shadow_static_renders = sum(self.shadows.static_renders) - before
        self._shadows_on = shadows_on
        self.frame_lit_defines = self.lit_defines if shadows_on else self.unshadowed_defines
        self._prepared = (view, stats)

    def draw(self, view: FrameView, target: RenderTarget) -> FrameStats:
        """Draw one frame (``prepare`` first, unless it was called with this view). A 0x0
        target (minimised window) draws nothing."""
        prepared, self._prepared = self._prepared, None
        if target.empty:
            self.last_stats = FrameStats()
            return self.last_stats
        if prepared is None or prepared[0] is not view:
            self.prepare(view)
            prepared, self._prepared = self._prepared, None
        stats = prepared[1]
        self.last_stats = stats
        ctx = self.ctx
        dynamic = [*view.dynamic, *view.characters]
        static = view.static
        shadows_on = self._shadows_on
        if not target.use():
            return stats
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
        ctx.depth_func = "<"
        ctx.clear(*view.environment.fog_color.tolist(), 1.0, depth=1.0)   # the target holds sRGB

        prog = self.lit_program if shadows_on else self.lit_program_unshadowed
        self._set_lit_uniforms(prog, view)
        prog["u_model"].write(_EYE4)
        prog["u_normal_matrix"].write(_EYE3)
        if self.settings.cull_back_faces:
            # closed meshes: the faces turned away are hidden anyway; not shading them
            # halves the work on the big ground box (its bottom and far sides)
            ctx.enable(moderngl.CULL_FACE)
            ctx.front_face = "ccw"
            ctx.cull_face = "back"
        # front to back, roughly: the characters (near the camera, in front of the ground)
        # first, so the ground's fragments they cover fail the early depth test unshaded
        if dynamic:
            pc = PassContext(self, view, prog)
            for d in dynamic:
                d.draw_color(pc)
                self._set_lit_uniforms(prog, view)  # a drawable may have used other programs
        if static is not None:
            static.draw_lit(prog, frustum_planes(view.camera.view_proj) if self.cull_static else None)
            stats.triangles += static.last_drawn_triangles
        ctx.disable(moderngl.CULL_FACE)

        if view.lines is not None and len(view.lines):
            self._draw_lines(view)
        # the sky only where it can show: a view covered by one static face has no pixel
        # left for it (screen_cover.py; on llvmpipe its depth tests cost 2-3 ms even then)
        cam = view.camera
        inv_view_proj = np.linalg.inv(cam.view_proj)   # (the cover test's and the sky's)
        covers = getattr(static, "covers", None)   # (a StaticScene's; a plain GpuMesh has none)
        if covers is not None and covers.covers_view(inv_view_proj, cam.eye,
                                                     two_sided=not self.settings.cull_back_faces):
            self.last_sky_glow_rect = None
        else:
            self._draw_sky(view, target.size, inv_view_proj)
            stats.sky_drawn = True
        stats.drawn = True
        return stats

    def _set_lit_uniforms(self, prog: moderngl.Program, view: FrameView) -> None:
        env: Environment = view.environment
        cam = view.camera
        _set(prog, "u_view_proj", _mat(cam.view_proj))
        _set_env(prog, env, cam.eye)
        on = self._shadows_on
        _set(prog, "u_shadows_enabled", int(on))
        if on:
            st = self.settings.shadows
            c0, c1 = self.shadows.cascades
            self.shadows.texture.use(1)
            _set(prog, "u_shadow_atlas", 1)
            _set(prog, "u_light_vp0", _mat(c0.light_vp))
            _set(prog, "u_light_vp1", _mat(c1.light_vp))
            _set(prog, "u_shadow_texel_ws", (c0.texel_ws, c1.texel_ws))
            _set(prog, "u_shadow_depth_bias", (st.depth_bias * c0.texel_ws / c0.depth_range,
                                               st.depth_bias * c1.texel_ws / c1.depth_range))
            _set(prog, "u_shadow_normal_offset", st.normal_offset)
            _set(prog, "u_shadow_map_size", float(st.size))
        else:  # the sampler must still name a unit holding a depth texture
            self.shadows.static_atlas.use(1)
            _set(prog, "u_shadow_atlas", 1)

    def _sky_ground_height(self, view: FrameView) -> float:
        if view.ground_height is not None:
            return float(view.ground_height)
        return float(view.static.bounds[0][1]) if view.static is not None else 0.0

    def _update_sky_lut(self, view: FrameView) -> None:
        """Tabulate the sky's colour (``sky_table``, sky.glsl's formulas) for this frame's
        eye height and environment into a new ``sky_lut`` texture, when they changed since
        the last frame (a new texture filled from the CPU: see ``render/sky_table.py``)."""
        env = view.environment
        ground = self._sky_ground_height(view)
        eye_y = float(view.camera.eye[1])
        key = (eye_y, ground, float(self.settings.horizon_fog), env.sky_zenith.tobytes(), env.sky_horizon.tobytes(),
               env.sky_ground.tobytes(), env.sun_direction.tobytes(), env.sun_color.tobytes(), env.sun_intensity,
               env.ambient_sky.tobytes(), env.ambient_ground.tobytes(), env.ambient_intensity,
               env.fog_color.tobytes(), env.fog_start, env.fog_end)
        if key == self._sky_lut_key:
            return
        self._sky_lut_key = key
        sun, radiance, amb_sky, _, fog, fog_range, sky_ground = env.light_uniforms()
        table = sky_table(SKY_LUT_WIDTH, eye_y, ground, float(self.settings.horizon_fog), env.sky_zenith,
                          env.sky_horizon, sky_ground, sun, radiance, amb_sky, fog, fog_range)
        lut = self.ctx.texture((SKY_LUT_WIDTH, 1), 4, data=table.astype(np.float16).tobytes(), dtype="f2")
        # the plain sky's row, already encoded for output: 8 bits a channel, as the target
        encoded = np.ones((SKY_LUT_WIDTH, 4), np.float32)
        encoded[:, :3] = output_encoding(table[:, :3])
        plain = self.ctx.texture((SKY_LUT_WIDTH, 1), 4, data=np.round(encoded * 255.0).astype(np.uint8).tobytes())
        for tex in (lut, plain):
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = False
        for old in (self.sky_lut, self.sky_plain_lut):
            if old is not None:
                old.release()
        self.sky_lut, self.sky_plain_lut = lut, plain
        self.sky_lut_tables += 1

    def _set_sky_uniforms(self, prog: moderngl.Program, view: FrameView, ground: float) -> None:
        env = view.environment
        _set_env(prog, env, view.camera.eye)
        _set(prog, "u_sky_zenith_srgb", tuple(env.sky_zenith.tolist()))
        _set(prog, "u_sky_horizon_srgb", tuple(env.sky_horizon.tolist()))
        _set(prog, "u_sky_ground", env.light_uniforms()[6])
        _set(prog, "u_horizon_fog", float(self.settings.horizon_fog))
        _set(prog, "u_ground_height", ground)
        _set(prog, "u_lut_width", float(SKY_LUT_WIDTH))

    def _draw_sky(self, view: FrameView, size: tuple[int, int], inv_view_proj: np.ndarray) -> None:
        """The sky where no geometry is: the program with the sun's glow inside the box where
        it can be seen (``sun_glow_rect``), the plain one around it (see sky_table.py)."""
        ctx = self.ctx
        cam = view.camera
        rect = sun_glow_rect(cam.view_proj, view.environment.sun_direction, size)
        self.last_sky_glow_rect = rect
        inv = _mat(inv_view_proj)
        ground = self._sky_ground_height(view)
        ctx.depth_func = "<="
        for prog, vao, boxes in ((self.sky_plain_program, self._sky_plain_vao, around(rect, size)),
                                 (self.sky_program, self._sky_vao, [rect] if rect is not None else [])):
            if not boxes:
                continue
            _set(prog, "u_inv_view_proj", inv)
            # (the table's uniforms too: the SKY_DIRECT reference variant reads them)
            self._set_sky_uniforms(prog, view, ground)
            (self.sky_plain_lut if prog is self.sky_plain_program else self.sky_lut).use(SKY_LUT_UNIT)
            _set(prog, "u_sky_lut", SKY_LUT_UNIT)
            for box in boxes:
                ctx.scissor = box
                vao.render(moderngl.TRIANGLES, vertices=3)
        ctx.scissor = None
        ctx.depth_func = "<"

    def _draw_lines(self, view: FrameView) -> None:
        seg = np.asarray(view.lines, dtype=np.float32).reshape(-1, 2, 3)
        m = seg.shape[0]
        col = view.line_colors
        if col is None:
            col = np.array([1.0, 0.0, 1.0, 1.0], np.float32)
        col = np.asarray(col, dtype=np.float32)
        if col.shape[-1] == 3:
            col = np.concatenate((col, np.ones(col.shape[:-1] + (1,), np.float32)), axis=-1)
        col = srgb_to_linear(np.broadcast_to(col.reshape(-1, 4) if col.ndim > 1 else col, (m, 4)))
        data = np.concatenate((seg.reshape(-1, 3), np.repeat(col, 2, axis=0)), axis=1).astype(np.float32)
        nbytes = data.nbytes
        if self._line_capacity < nbytes:
            if self._line_vbo is not None:
                self._line_vao.release()
                self._line_vbo.release()
            self._line_capacity = max(nbytes, 2 * self._line_capacity, 4096)
            self._line_vbo = self.ctx.buffer(reserve=self._line_capacity, dynamic=True)
            self._line_vao = self.ctx.vertex_array(
                self.line_program, [(self._line_vbo, "3f 4f", "in_position", "in_color")])
        self._line_vbo.write(data.tobytes())
        _set(self.line_program, "u_view_proj", _mat(view.camera.view_proj))
        _set(self.line_program, "u_alpha", 1.0)
        blend = bool(np.any(col[:, 3] < 1.0))
        if blend:
            self.ctx.enable(moderngl.BLEND)
            self.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        self._line_vao.render(moderngl.LINES, vertices=2 * m)
        if LINES_SEE_THROUGH > 0.0:  # the parts behind geometry (a boot over its casts), fainter
            self.ctx.enable(moderngl.BLEND)
            self.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
            _set(self.line_program, "u_alpha", LINES_SEE_THROUGH)
            self.ctx.depth_func = ">"
            self._line_vao.render(moderngl.LINES, vertices=2 * m)
            self.ctx.depth_func = "<"
            blend = True
        if blend:
            self.ctx.disable(moderngl.BLEND)

    def release(self) -> None:
        self.shadows.release()
        self._sky_vao.release()
        self._sky_plain_vao.release()
        for tex in (self.sky_lut, self.sky_plain_lut):
            if tex is not None:
                tex.release()
        self.sky_lut = self.sky_plain_lut = None
        if self._line_vbo is not None:
            self._line_vao.release()
            self._line_vbo.release()
        self.shaders.release()


CHUNK_TRIANGLES = 512   # a static mesh with more triangles is split into square chunks of about this many


def _parts(merged: MeshData, meshes: list[MeshData]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The parts of a merged mesh (see ``GpuMesh``): boxes (P, 3) low and high, first index
    and index count of each. A big mesh's triangles are reordered in ``merged.indices``
    (in place, inside the mesh's own range) so that each chunk is one range."""
    los, his, firsts, counts = [], [], [], []
    start = 0
    pos = merged.positions
    for m in meshes:
        n = int(m.indices.size)
        tris = merged.indices[start:start + n].reshape(-1, 3)
        if tris.shape[0] > CHUNK_TRIANGLES:
            c = pos[tris].mean(axis=1)                                # centroids (T, 3)
            lo, hi = c[:, [0, 2]].min(axis=0), c[:, [0, 2]].max(axis=0)
            k = max(1, int(round(math.sqrt(tris.shape[0] / CHUNK_TRIANGLES))))
            cell = np.minimum(((c[:, [0, 2]] - lo) / np.maximum(hi - lo, 1e-9) * k).astype(np.intp), k - 1)
            key = cell[:, 0] * k + cell[:, 1]
            order = np.argsort(key, kind="stable")
            tris = tris[order]
            merged.indices[start:start + n] = tris.reshape(-1)
            key = key[order]
            cuts = np.flatnonzero(np.diff(key)) + 1
            groups = np.split(np.arange(tris.shape[0]), cuts)
        else:
            groups = [np.arange(tris.shape[0])]
        for g in groups:
            p = pos[tris[g].reshape(-1)]
            los.append(p.min(axis=0))
            his.append(p.max(axis=0))
            firsts.append(start + 3 * int(g[0]))
            counts.append(3 * len(g))
        start += n
    if not firsts:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0, np.int64)
    return (np.array(los, np.float64), np.array(his, np.float64), np.array(firsts, np.int64),
            np.array(counts, np.int64))


def _visible_runs(lo: np.ndarray, hi: np.ndarray, first: np.ndarray, count: np.ndarray,
                  planes: np.ndarray) -> list[tuple[int, int]]:
    """(first index, index count) runs of the consecutive parts whose box is not wholly
    outside one of the frustum planes (conservative)."""
    if not len(first):
        return []
    return [(int(first[a]), int(first[b - 1] + count[b - 1] - first[a]))
            for a, b in true_runs(boxes_in_frustum(lo, hi, planes))]


def _bounds(arrays: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    arrays = [a for a in arrays if a.shape[0]]
    if not arrays:
        return np.zeros(3), np.zeros(3)
    lo = np.min([a.min(axis=0) for a in arrays], axis=0).astype(float)
    hi = np.max([a.max(axis=0) for a in arrays], axis=0).astype(float)
    return lo, hi


def _set(prog: moderngl.Program, name: str, value) -> None:
    """Set a uniform if the program has it (unused uniforms are optimised away)."""
    u = prog.get(name, None)
    if u is None:
        return
    if isinstance(value, bytes):
        u.write(value)
    else:
        u.value = value


def _set_env(prog: moderngl.Program, env: Environment, eye) -> None:
    sun, radiance, amb_sky, amb_ground, fog, fog_range, _ = env.light_uniforms()
    _set(prog, "u_eye", tuple(np.asarray(eye, float).tolist()))
    _set(prog, "u_sun_dir", sun)
    _set(prog, "u_sun_radiance", radiance)
    _set(prog, "u_ambient_sky", amb_sky)
    _set(prog, "u_ambient_ground", amb_ground)
    _set(prog, "u_fog_color", fog)
    _set(prog, "u_fog_range", fog_range)
