"""Dear ImGui (imgui-bundle) on moderngl: input from InputState, draw data to a target.

imgui-bundle's own Python backends need PyOpenGL; this one draws ImGui's draw lists with
moderngl on the app's context (the same ``ui`` shaders as the overlay, RGBA mode), and
implements ImGui 1.92's renderer-managed textures (``RendererHasTextures``: create and
update the font atlas texture when ImGui asks).

    layer = ImguiLayer(ctx)
    layer.feed(inp, pointer)            # once per simulation step: mouse position, buttons, wheel
    layer.new_frame(size, dt)
    ... imgui.begin(...) / widgets / imgui.end() ...
    layer.render(target)

``wants_mouse`` / ``wants_keyboard`` tell the app when ImGui uses the input.
"""

from __future__ import annotations

import ctypes

import moderngl
import numpy as np
from imgui_bundle import imgui

_BUTTONS = {"left": 0, "right": 1, "middle": 2}


class ImguiLayer:
    def __init__(self, ctx: moderngl.Context, shaders=None):
        from ..render.shaders import ShaderLibrary

        self.ctx = ctx
        self._own_shaders = shaders is None
        self.shaders = shaders or ShaderLibrary(ctx)
        self.program = self.shaders.program("ui.vert", "ui.frag")
        self.context = imgui.create_context()
        imgui.set_current_context(self.context)
        io = imgui.get_io()
        io.set_ini_filename("")         # no imgui.ini in the user's folder
        io.set_log_filename("")
        io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
        imgui.style_colors_dark()
        self._textures: dict[int, moderngl.Texture] = {}
        self._vbo = ctx.buffer(reserve=256 * 1024, dynamic=True)
        self._ibo = ctx.buffer(reserve=128 * 1024, dynamic=True)
        self._vao = ctx.vertex_array(self.program, [(self._vbo, "2f 2f 4f1", "in_pos", "in_uv", "in_color")],
                                     index_buffer=self._ibo, index_element_size=imgui.INDEX_SIZE)
        self._pointer = None
        self.frame_started = False

    def _current(self) -> None:
        imgui.set_current_context(self.context)

    # ---- input ----------------------------------------------------------------------------
    def feed(self, inp, pointer=None) -> None:
        """One simulation step's input: cursor position (target pixels), buttons, wheel."""
        self._current()
        io = imgui.get_io()
        if pointer is not None and pointer != self._pointer:
            io.add_mouse_pos_event(float(pointer[0]), float(pointer[1]))
        self._pointer = pointer
        for name, b in _BUTTONS.items():
            if name in inp.buttons_pressed:
                io.add_mouse_button_event(b, True)
            if name in inp.buttons_released:
                io.add_mouse_button_event(b, False)
        if inp.scroll:
            io.add_mouse_wheel_event(0.0, float(inp.scroll))
        if not inp.focused:
            io.add_focus_event(False)

    @property
    def wants_mouse(self) -> bool:
        self._current()
        return bool(imgui.get_io().want_capture_mouse)

    @property
    def wants_keyboard(self) -> bool:
        self._current()
        return bool(imgui.get_io().want_capture_keyboard)

    # ---- frame ----------------------------------------------------------------------------
    def new_frame(self, size: tuple[int, int], dt: float) -> None:
        self._current()
        io = imgui.get_io()
        io.display_size = (float(max(1, size[0])), float(max(1, size[1])))
        io.delta_time = float(min(max(dt, 1e-4), 0.25))
        imgui.new_frame()
        self.frame_started = True

    def _update_textures(self) -> None:
        for tex in imgui.get_platform_io().textures:
            st = tex.status
            if st == imgui.ImTextureStatus.want_create:
                px = np.ascontiguousarray(tex.get_pixels_array(), dtype=np.uint8)
                t = self.ctx.texture((tex.width, tex.height), 4, px.tobytes())
                t.filter = (moderngl.LINEAR, moderngl.LINEAR)
                t.repeat_x = t.repeat_y = False
                self._textures[t.glo] = t
                tex.set_tex_id(t.glo)
                tex.status = imgui.ImTextureStatus.ok
            elif st == imgui.ImTextureStatus.want_updates:
                t = self._textures[int(tex.tex_id)]
                px = tex.get_pixels_array().reshape(tex.height, tex.width, 4)
                for r in tex.updates:
                    block = np.ascontiguousarray(px[r.y:r.y + r.h, r.x:r.x + r.w])
                    t.write(block.tobytes(), viewport=(r.x, r.y, r.w, r.h))
                tex.status = imgui.ImTextureStatus.ok
            elif st == imgui.ImTextureStatus.want_destroy:
                t = self._textures.pop(int(tex.tex_id), None)
                if t is not None:
                    t.release()
                tex.set_tex_id(0)
                tex.status = imgui.ImTextureStatus.destroyed

    def render(self, target) -> None:
        """End the frame and draw it over the target."""
        self._current()
        if not self.frame_started:
            return
        imgui.render()
        self.frame_started = False
        self._update_textures()
        dd = imgui.get_draw_data()
        if target.empty or not target.use():
            return
        ctx = self.ctx
        w, h = target.size
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        prog = self.program
        prog["u_screen"].value = (float(w), float(h))
        prog["u_texture"].value = 0
        prog["u_coverage"].value = 0
        vs, isz = imgui.VERTEX_SIZE, imgui.INDEX_SIZE
        for cl in dd.cmd_lists:
            nv, ni = cl.vtx_buffer.size(), cl.idx_buffer.size()
            if not nv or not ni:
                continue
            vb = ctypes.string_at(cl.vtx_buffer.data_address(), nv * vs)
            ib = ctypes.string_at(cl.idx_buffer.data_address(), ni * isz)
            if len(vb) > self._vbo.size:
                self._vbo.orphan(2 * len(vb))
            if len(ib) > self._ibo.size:
                self._ibo.orphan(2 * len(ib))
            self._vbo.write(vb)
            self._ibo.write(ib)
            for cmd in cl.cmd_buffer:
                if cmd.elem_count == 0:
                    continue
                tex = self._textures.get(int(cmd.tex_ref.get_tex_id()))
                if tex is None:
                    continue
                tex.use(0)
                x0, y0, x1, y1 = cmd.clip_rect
                x0, y0 = max(0, int(x0)), max(0, int(y0))
                x1, y1 = min(w, int(x1)), min(h, int(y1))
                if x1 <= x0 or y1 <= y0:
                    continue
                ctx.scissor = (x0, h - y1, x1 - x0, y1 - y0)
                # 32-bit indices: ImGui never needs a vertex offset (no RendererHasVtxOffset)
                self._vao.render(moderngl.TRIANGLES, vertices=cmd.elem_count, first=cmd.idx_offset)
        ctx.scissor = None
        ctx.disable(moderngl.BLEND)

    def release(self) -> None:
        self._current()
        for t in self._textures.values():
            t.release()
        self._textures.clear()
        self._vao.release()
        self._vbo.release()
        self._ibo.release()
        imgui.destroy_context(self.context)
        if self._own_shaders:
            self.shaders.release()
