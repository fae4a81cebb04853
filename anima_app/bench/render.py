"""``anima bench render``: frame time of the static test scene, headless.

For each size it draws the scene from a camera preset (default ``overview``) through the
same renderer the window uses, into an offscreen MSAA target, with ``ctx.finish()`` after
each frame so the GPU (or llvmpipe's CPU) work is counted, and reports the median and p95:

* ``full``: the static shadow maps are re-rendered every frame (the shadow pass included,
  as when the light or the near shadow cascade moves every frame);
* ``cached``: the cached static shadow map is reused (the common case: the near cascade
  only moves when the camera has travelled about 1/8 of its width);
* ``shadow_pass``: the shadow pass alone (both cascades);
* ``no_shadows``: the frame without sun shadows (no pass; the lit program variant compiled
  without the lookups): what shadows cost.

``--quality`` picks the render preset (``anima_app.render.quality``; default ``high``, as
``anima shot``), ``--samples`` overrides its MSAA.

Each is reported as wall-clock time (median, p95) and as process CPU time (median), which
with llvmpipe is the rendering work itself and stays stable on a busy machine.

    anima bench render --sizes 1280x720,640x360 --frames 60 --quality low --json
"""

from __future__ import annotations

import argparse

from ..commands.shot import DEFAULT_SCENE, DEFAULT_VIEW, parse_size, resolve_scene
from ..errors import AnimaError
from ..render.offscreen import HeadlessRenderer
from ..render.quality import SHOT_DEFAULT, add_quality_argument, resolve_quality
from ..render.scene_render import SceneRender
from .timing import format_table, summary_ms


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sizes", default="1280x720,640x360", help="comma-separated WxH list")
    parser.add_argument("--frames", type=int, default=60, help="timed frames per case (default 60)")
    parser.add_argument("--warmup", type=int, default=5, help="untimed frames first (default 5)")
    add_quality_argument(parser, SHOT_DEFAULT)
    parser.add_argument("--scene", default=DEFAULT_SCENE, help="scene file")
    parser.add_argument("--view", default=DEFAULT_VIEW, help="camera preset (default overview)")


def _time_frames(hr: HeadlessRenderer, fn, frames: int, warmup: int):
    """Wall-clock and process-CPU seconds per frame (``fn`` then ``ctx.finish()``).

    With a software rasteriser (llvmpipe) the process CPU time is the rendering work
    itself, summed over its threads; unlike wall time it hardly changes when other
    processes compete for the cores, so both are reported.
    """
    import time

    import numpy as np

    ctx = hr.ctx
    for _ in range(warmup):
        fn()
        ctx.finish()
    wall = np.empty(frames)
    cpu = np.empty(frames)
    for i in range(frames):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        ctx.finish()
        wall[i] = time.perf_counter() - t0
        cpu[i] = time.process_time() - c0
    return wall, cpu


def run(args: argparse.Namespace) -> dict:
    sizes = [parse_size(s.strip(), "--sizes") for s in str(args.sizes).split(",") if s.strip()]
    if not sizes:
        raise AnimaError("--sizes: give at least one WxH")
    if args.frames < 1:
        raise AnimaError(f"--frames must be >= 1, got {args.frames}")
    q, samples = resolve_quality(args)
    path = resolve_scene(args.scene)
    from ..scene import load_scene

    scene_def = load_scene(path)
    figures: dict = {"scene": str(path), "view": args.view, "frames": args.frames}
    rows, cpu_rows = [], []
    with HeadlessRenderer(sizes[0], samples, q.settings) as hr:
        scene = SceneRender.upload(hr.renderer, scene_def)
        spec = scene.preset(args.view)
        shadows = hr.renderer.shadows
        figures.update(quality=q.name, renderer=hr.ctx.info.get("GL_RENDERER", "?"), samples=hr.target.samples or 1,
                       shadow_map=shadows.settings.size, pcf_taps=hr.renderer.settings.pcf_taps,
                       triangles=scene.static.triangle_count)
        for size in sizes:
            hr.resize(size)
            view = scene.frame_view(scene.camera(spec, hr.target.aspect))

            def frame_full(view=view):
                shadows.invalidate()
                hr.draw(view)
                hr.target.resolve()

            def frame_cached(view=view):
                hr.draw(view)
                hr.target.resolve()

            def frame_no_shadows(view=view):
                view.shadows = False
                hr.draw(view)
                hr.target.resolve()
                view.shadows = True

            def shadow_pass(view=view):
                shadows.invalidate()
                shadows.update(view.camera, view.environment.sun_direction, view.static)

            key = f"{size[0]}x{size[1]}"
            fig = {}
            cases = (("full", frame_full), ("cached", frame_cached), ("shadow_pass", shadow_pass),
                     ("no_shadows", frame_no_shadows))
            for name, fn in cases:
                wall, cpu = _time_frames(hr, fn, args.frames, args.warmup)
                s = summary_ms(wall)
                fig[f"{name}_median_ms"] = s["median_ms"]
                fig[f"{name}_p95_ms"] = s["p95_ms"]
                fig[f"{name}_cpu_median_ms"] = summary_ms(cpu)["median_ms"]
            figures[key] = fig
            rows.append([key, fig["full_median_ms"], fig["full_p95_ms"], fig["cached_median_ms"],
                         fig["cached_p95_ms"], fig["shadow_pass_median_ms"], fig["no_shadows_median_ms"]])
            cpu_rows.append([key, fig["full_cpu_median_ms"], fig["cached_cpu_median_ms"],
                             fig["shadow_pass_cpu_median_ms"], fig["no_shadows_cpu_median_ms"]])
    print(f"static scene {path} ({figures['triangles']} triangles), view {args.view!r}, "
          f"quality {q.name}: {figures['samples']}x MSAA, {figures['pcf_taps']}-tap PCF, "
          f"shadow map 2 x {figures['shadow_map']}^2, {figures['renderer']}")
    headers = ["size", "full med ms", "full p95", "cached med ms", "cached p95", "shadow pass ms",
               "no shadows ms"]
    print("wall-clock time per frame (ms):")
    print(format_table(headers, rows))
    print("process CPU time per frame (ms; with llvmpipe this is the rendering work, summed over its threads):")
    print(format_table(["size", "full", "cached", "shadow pass", "no shadows"], cpu_rows))
    return figures
