"""``anima bench crowd``: N animated copies of a glTF character, headless.

    anima bench crowd --character ../shared/assets/external/CesiumMan.gltf --n 1,10,50,200 --size 1280x720
    anima bench crowd --character scenes/characters/cowboy.glb --n 50 --shadows --json

The copies stand in a grid on a ground plane, each at a different phase of the clip
(``--clip``, default the first), lit by one directional light; shadows are off unless
``--shadows``. Each frame advances the clock by 1/60 s and does what the game does:

* **update**: sample the clip for all N characters at once (the animator's ``ClipBank``
  + ``local_to_model``, batched over characters) and write their joint palettes into the
  palette texture (``CharacterRenderer.frame``: one texture write for all);
* **render**: draw the frame (one instanced skinned draw per model variant and material).

Two ways of timing, each over ``--frames`` frames after ``--warmup``:

* per frame with a ``glFinish`` after it (all of its work counted): the **median and
  p95** frame time and the medians of its **update** and **render** parts (render
  includes the finish), plus the process CPU time (llvmpipe's threads included);
* **pipelined**: frames issued back to back as a game loop does (no finish; llvmpipe
  queues the rasterisation), one readback at the end: total time / frames. A finish
  every frame costs llvmpipe about 40% (its threads idle while the next frame is built).

``--mode cpu`` replaces GPU skinning by batched numpy skinning (one matrix product for
all vertices of all instances) uploaded once per frame into a vertex buffer drawn by the
static shader: the alternative measured against GPU skinning (docs/performance.md).
``--mode rigid`` is the baseline without skinning: the N posed meshes skinned once at
the start and drawn as one static mesh every frame (Panda3D's "skinning turned off").
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from ..errors import AnimaError
from .timing import format_table, summary_ms

DEFAULT_CHARACTER = "CesiumMan.gltf"   # looked up in ../shared, $ANIMA_SHARED, /work/shared (assets/external)


def resolve_character(name: str) -> Path:
    """A character file as given, else in the app's scenes/, else in the shared test data."""
    import os

    from ..resources import scene_path

    p = Path(name)
    if p.is_file():
        return p
    q = Path(scene_path(name))
    if q.is_file():
        return q
    roots = [Path.cwd().parent / "shared", Path("/work/shared")]
    if os.environ.get("ANIMA_SHARED"):
        roots.insert(0, Path(os.environ["ANIMA_SHARED"]))
    for root in roots:
        cand = root / "assets" / "external" / p.name
        if cand.is_file():
            return cand
    return p   # load_character reports it missing


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--character", default=DEFAULT_CHARACTER,
                        help="glTF/GLB file (default: the shared CesiumMan.gltf)")
    parser.add_argument("--clip", default=None, help="clip to play (default: the first)")
    parser.add_argument("--n", default="1,10,50,200", help="comma-separated crowd sizes")
    parser.add_argument("--size", default="1280x720", help="WxH")
    parser.add_argument("--shadows", action="store_true", help="draw sun shadows (off by default)")
    parser.add_argument("--frames", type=int, default=30, help="timed frames per size and way (default 30)")
    parser.add_argument("--warmup", type=int, default=10, help="untimed frames first (default 10)")
    parser.add_argument("--samples", default="0", help="MSAA samples (default 0: none)")
    parser.add_argument("--skinning", default="lbs", choices=("lbs", "dqs"), help="GPU skinning method")
    parser.add_argument("--mode", default="gpu", choices=("gpu", "cpu", "rigid"),
                        help="gpu: skinning in the vertex shader (default); cpu: numpy skinning + upload; "
                             "rigid: no animation, the posed meshes drawn as static ones (the baseline)")
    parser.add_argument("--lod", action="store_true",
                        help="draw far instances at coarser levels of detail, as the game does (off by default: "
                             "full meshes, as in the Panda3D comparison)")
    parser.add_argument("--png", default=None, help="save the last frame of the largest crowd here")


def parse_counts(text: str) -> list[int]:
    try:
        counts = [int(s) for s in str(text).split(",") if s.strip()]
    except ValueError:
        raise AnimaError(f"--n: expected comma-separated integers, got {text!r}") from None
    if not counts or any(c < 1 or c > 10000 for c in counts):
        raise AnimaError(f"--n: each crowd size must be 1..10000, got {text!r}")
    return counts


def grid_placements(n: int, spacing: float) -> np.ndarray:
    """(n, 4, 4) model matrices of a square-ish grid centred on the origin, facing +Z."""
    cols = max(1, math.ceil(math.sqrt(n)))
    rows = math.ceil(n / cols)
    i = np.arange(n)
    m = np.tile(np.eye(4), (n, 1, 1))
    m[:, 0, 3] = (i % cols - (cols - 1) / 2.0) * spacing
    m[:, 2, 3] = (i // cols - (rows - 1) / 2.0) * spacing
    return m


def crowd_camera(n: int, spacing: float, height: float, aspect: float):
    """A camera in front of and above the grid, framing all of it, looking down steeply
    enough that the ground fills the frame behind the crowd (the sky is not measured)."""
    from ..render.camera import CameraView

    cols = max(1, math.ceil(math.sqrt(n)))
    rows = math.ceil(n / cols)
    half_w = 0.5 * cols * spacing
    half_d = 0.5 * rows * spacing
    fov = 40.0
    ty = math.tan(math.radians(fov) / 2.0)
    dist = max(1.1 * half_w / (ty * aspect), 1.1 * max(half_d, height) / ty) + half_d
    elev = math.radians(20.0 + fov / 2.0 + 5.0)
    target = np.array([0.0, 0.4 * height, 0.0])
    eye = target + dist * np.array([0.0, math.sin(elev), math.cos(elev)])
    return CameraView.look(eye, target, fov_y_deg=fov, aspect=aspect, near=0.1, far=dist * 4 + 50.0)


class _View:
    __slots__ = ("world", "joints_ms", "hidden_joints", "model")

    def __init__(self, world, joints_ms, model):
        self.world, self.joints_ms, self.hidden_joints, self.model = world, joints_ms, (), model


class CpuSkinnedCrowd:
    """The alternative to GPU skinning: all instances skinned with one numpy matrix product
    per frame, uploaded into one vertex buffer and drawn with the static shader (rigid
    pipeline, flat vertex colours: only the cost is of interest here).

    ``X`` (V, 4P) holds each vertex's weighted homogeneous position in the columns of its
    palette entries, so the skinned positions of all N instances are ``X @ palettes``
    (4P, 3N): one BLAS product; normals likewise with (V, 3P) @ (3P, 3N).
    """

    def __init__(self, renderer, gpu_model, n: int):
        import moderngl

        from ..render.renderer import _EYE3, VERTEX_ATTRS, VERTEX_FORMAT
        from ..render.shadow import _EYE4

        self.gpu = gpu_model
        ctx = renderer.ctx
        d = gpu_model._vertex_data
        V, P = d.shape[0], gpu_model.palette_size
        ent = d[:, 11:15].astype(np.int64)
        w = d[:, 15:19].astype(np.float64)
        X = np.zeros((V, P, 4))
        Y = np.zeros((V, P, 3))
        ph = np.concatenate((d[:, :3], np.ones((V, 1))), axis=1)
        for i in range(4):  # once at setup: scatter each influence's weight into its entry's columns
            np.add.at(X, (np.arange(V), ent[:, i]), w[:, i, None] * ph)
            np.add.at(Y, (np.arange(V), ent[:, i]), w[:, i, None] * d[:, 3:6])
        self.X = X.reshape(V, 4 * P).astype(np.float32)
        self.Y = Y.reshape(V, 3 * P).astype(np.float32)
        self.n, self.V = n, V
        self.colors = np.tile(d[:, 6:9], (n, 1)).astype(np.float32)
        self.out = np.zeros((n, V, 9), np.float32)
        self.out[:, :, 6:9] = d[None, :, 6:9]
        tris = np.concatenate([g for g in [np.frombuffer(gpu_model.ibo.read(), np.uint32)]]).astype(np.int64)
        idx = (tris[None, :] + (np.arange(n) * V)[:, None]).reshape(-1).astype(np.uint32)
        self.index_count = int(idx.size)
        self.vbo = ctx.buffer(reserve=self.out.nbytes, dynamic=True)
        self.ibo = ctx.buffer(idx.tobytes())
        self._ctx = ctx
        self._vaos = {}
        self._format = (VERTEX_FORMAT, VERTEX_ATTRS)
        self.shadow_vao = ctx.vertex_array(renderer.shadows.program, [(self.vbo, "3f 24x", "in_position")],
                                           index_buffer=self.ibo, index_element_size=4)
        self._mgl = moderngl
        self._eye4, self._eye3 = _EYE4, _EYE3   # identity u_model, u_normal_matrix (made once)
        self.casts_shadow = True

    def update(self, world: np.ndarray, joints: np.ndarray) -> None:
        from ..render.skinned import palettes_lbs

        g = self.gpu
        pal = palettes_lbs(world, joints, g.entry_joint, g.entry_bind)       # (N, P, 3, 4)
        n, P = pal.shape[:2]
        A = pal.transpose(1, 3, 0, 2).reshape(4 * P, 3 * n)                   # rows (p, c), cols (n, r)
        B = pal[:, :, :, :3].transpose(1, 3, 0, 2).reshape(3 * P, 3 * n)
        pos = self.X @ A                                                       # (V, 3N)
        nrm = self.Y @ B
        self.out[:, :, 0:3] = pos.reshape(self.V, n, 3).transpose(1, 0, 2)
        self.out[:, :, 3:6] = nrm.reshape(self.V, n, 3).transpose(1, 0, 2)
        self.vbo.write(self.out)

    def release(self) -> None:
        for v in (*self._vaos.values(), self.shadow_vao, self.vbo, self.ibo):
            v.release()
        self._vaos.clear()

    def shadow_bounds(self):
        """Per instance, the sphere around its skinned vertices' box (for the shadow maps)."""
        pos = self.out[:, :, 0:3]
        lo, hi = pos.min(axis=1).astype(np.float64), pos.max(axis=1).astype(np.float64)
        return 0.5 * (lo + hi), 0.5 * np.linalg.norm(hi - lo, axis=1)

    def draw_shadow(self, shadows, light_vp) -> None:
        from ..render.shadow import _mat

        prog = shadows.program
        prog["u_light_vp"].write(_mat(light_vp))
        prog["u_model"].write(_mat(np.eye(4)))
        self.shadow_vao.render(self._mgl.TRIANGLES, vertices=self.index_count)

    def draw_color(self, pass_ctx) -> None:
        # the scene's lit shaders, with the light interpolated across faces: these meshes'
        # normals are smooth (the scene's program takes one light a face)
        r = pass_ctx.renderer
        prog = r.shaders.program("static.vert", "lit.frag", defines={**r.frame_lit_defines, "SMOOTH_LIGHT": 1})
        pass_ctx.prepare_lit(prog)
        prog["u_model"].write(self._eye4)
        prog["u_normal_matrix"].write(self._eye3)
        vao = self._vaos.get(prog.glo)
        if vao is None:
            fmt, attrs = self._format
            vao = self._vaos[prog.glo] = self._ctx.vertex_array(prog, [(self.vbo, fmt, *attrs)],
                                                                 index_buffer=self.ibo, index_element_size=4)
        vao.render(self._mgl.TRIANGLES, vertices=self.index_count)


def run(args: argparse.Namespace) -> dict:
    from ..anim.bank import ClipBank
    from ..anim.clip import sample_clip
    from ..anim.pose import local_to_model
    from ..commands.shot import parse_samples, parse_size
    from ..commands.shot_character import (
        facing_yaw,
        find_clip,
        ground_plane,
        load_character,
        placement,
        posed_bounds,
        yaw_matrix,
    )
    from ..render.frame import Environment, FrameView
    from ..render.offscreen import HeadlessRenderer
    from ..render.skinned import CharacterRenderer

    counts = parse_counts(args.n)
    size = parse_size(args.size)
    samples = parse_samples(args.samples)
    if args.frames < 1:
        raise AnimaError(f"--frames must be >= 1, got {args.frames}")
    path = resolve_character(args.character)
    model = load_character(path)
    clip = find_clip(model, args.clip, path)
    skel = model.skeleton
    from ..anim.skinning import pose_model

    rest = pose_model(model, clip, 0.0)
    bank = ClipBank.build([clip], skel) if clip is not None else None
    face = yaw_matrix(facing_yaw(model))
    lo, hi = posed_bounds(model, rest, face)
    place, scale = placement(lo, hi)
    place = place @ face
    ext = scale * (hi - lo)
    spacing = 1.3 * float(max(ext[0], ext[2], 0.3 * ext[1]))
    height = float(ext[1])
    duration = clip.duration if clip is not None and clip.duration > 0 else 1.0
    env = Environment()
    figures: dict = {"character": str(path), "clip": clip.name if clip else None, "size": f"{size[0]}x{size[1]}",
                     "shadows": bool(args.shadows), "lod": bool(args.lod), "mode": args.mode, "skinning": args.skinning,
                     "frames": args.frames}
    rows = []
    with HeadlessRenderer(size, samples) as hr:
        figures["renderer"] = hr.ctx.info.get("GL_RENDERER", "?")
        figures["samples"] = hr.target.samples or 1
        ground = hr.renderer.upload_static([ground_plane(250.0)])
        chars = CharacterRenderer(hr.renderer, args.skinning)
        chars.lod = bool(args.lod)
        gpu_model = chars.upload(model)
        figures["vertices"] = gpu_model.vertex_count
        figures["triangles"] = gpu_model.triangle_count
        for n in counts:
            worlds = grid_placements(n, spacing) @ place
            phases = (np.arange(n) * 0.618034) % 1.0 * duration
            camera = crowd_camera(n, spacing, height, hr.target.aspect)
            cpu = CpuSkinnedCrowd(hr.renderer, gpu_model, n) if args.mode != "gpu" else None
            if args.mode == "rigid":   # skinned once, never again: only the draw is measured
                times0 = phases % duration
                j0 = local_to_model(skel, sample_clip(clip, skel, times0).local_matrices()) if clip is not None \
                    else np.broadcast_to(rest, (n,) + rest.shape)
                cpu.update(worlds, j0)
            clock = [0.0]
            clip_ids = np.zeros(n, dtype=np.intp)

            def update(worlds=worlds, phases=phases, n=n, cpu=cpu, clock=clock, clip_ids=clip_ids, camera=camera):
                if args.mode == "rigid":
                    return [cpu]
                clock[0] += 1.0 / 60.0
                if clip is not None:
                    pose, _ = bank.sample_pose(clip_ids, bank.phase_of(0, (clock[0] + phases) % duration))
                    joints = local_to_model(skel, pose.local_matrices())
                else:
                    joints = np.broadcast_to(rest, (n,) + rest.shape)
                if cpu is not None:
                    cpu.update(worlds, joints)
                    return [cpu]
                return chars.frame([_View(worlds[i], joints[i], model) for i in range(n)], camera=camera,
                                   pixel_height=size[1])

            def render(drawables, camera=camera):
                fv = FrameView(camera=camera, environment=env, static=ground, ground_height=0.0,
                               shadows=bool(args.shadows), characters=drawables)
                hr.draw(fv)
                hr.target.resolve()

            for _ in range(args.warmup):
                render(update())
            hr.ctx.finish()
            # (a) per frame, finished: median / p95 and the update / render split
            up = np.empty(args.frames)
            rd = np.empty(args.frames)
            cpu_t = np.empty(args.frames)
            for i in range(args.frames):
                c0 = time.process_time()
                t0 = time.perf_counter()
                d = update()
                t1 = time.perf_counter()
                render(d)
                hr.ctx.finish()
                t2 = time.perf_counter()
                up[i], rd[i], cpu_t[i] = t1 - t0, t2 - t1, time.process_time() - c0
            # (b) throughput as a game loop sees it: no finish per frame, one readback at the end
            t_start = time.perf_counter()
            for _ in range(args.frames):
                render(update())
            last = hr.target.read_rgb()
            total = time.perf_counter() - t_start
            frame = summary_ms(up + rd)
            fig = {"frame_median_ms": frame["median_ms"], "frame_p95_ms": frame["p95_ms"],
                   "update_median_ms": summary_ms(up)["median_ms"], "render_median_ms": summary_ms(rd)["median_ms"],
                   "pipelined_mean_ms": 1e3 * total / args.frames,
                   "cpu_median_ms": summary_ms(cpu_t)["median_ms"]}
            if cpu is not None:
                cpu.release()
            figures[str(n)] = fig
            rows.append([n, fig["frame_median_ms"], fig["frame_p95_ms"], fig["update_median_ms"],
                         fig["render_median_ms"], fig["pipelined_mean_ms"], fig["cpu_median_ms"]])
        chars.release()
    if args.png:
        from ..render.offscreen import save_png

        save_png(last, args.png)
    print(f"crowd of {path.name} ({figures['vertices']} vertices, {figures['triangles']} triangles each), "
          f"clip {figures['clip']!r}, {figures['size']}, shadows {'on' if args.shadows else 'off'}, "
          f"{args.mode} skinning ({args.skinning}), {figures['samples']}x MSAA, {figures['renderer']}")
    print(format_table(["N", "frame med ms", "frame p95", "update med", "render med", "pipelined mean",
                        "process CPU med"], rows))
    return figures
