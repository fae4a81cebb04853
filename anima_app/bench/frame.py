"""``anima bench frame``: the whole game loop headless, per frame: update and render.

    anima bench frame --npcs 0,8,32 --sizes 1280x720,640x360 --frames 120 --json

For each number of townsfolk and each size it runs the game app (``anima_app.app``:
the session with the animated player and the townsfolk, the skinned characters, the
overlay) on an offscreen EGL target, started in the scene, from a scripted walk (W held
while the mouse turns the camera slowly, so the player walks a wide circle over the test
scene with the camera following). The loop is the window's (``FixedStepLoop.tick`` with a
present): each tick runs its 60 Hz step, then presents the frame drawn by the tick before
(``ctx.finish()``, as a window's buffer swap waits for it), then draws its own frame and
flushes, so llvmpipe's threads shade a frame while the next step runs on the main thread.
A frame is the time from one present to the next. ``--no-pipeline`` finishes each frame
before the next step instead (the loop one after the other). It reports per case the
median and p95 of:

* ``frame``: present to present, wall clock (what a window's frame rate would be);
* ``update``: the simulation step run inside that frame (player, controller, animator,
  foot IK, townsfolk);
* ``render``: the rest of the frame: drawing (shadows, scene, skinned characters,
  overlay), and the wait for the driver that the step did not hide; also ``draw`` (the
  draw calls alone) and ``present_wait`` (the wait in the present), in ``--json``;

and the median process CPU time of a frame. The targets (issue 8) are checked on the
medians: 640x360 with 8 townsfolk <= 16.7 ms, 1280x720 <= 33 ms. Cases that cannot run
(no townsfolk module yet) are reported with the reason instead of figures.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ..commands.shot import DEFAULT_SCENE, parse_size, resolve_scene
from ..errors import AnimaError
from ..render.quality import APP_DEFAULT, add_quality_argument, resolve_quality
from .timing import format_table, summary_ms

TARGETS_MS = {(640, 360, 8): 16.7, (1280, 720, None): 33.0}


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--npcs", default="0,8,32", help="comma-separated numbers of townsfolk (default 0,8,32)")
    parser.add_argument("--sizes", "--size", dest="sizes", default="1280x720,640x360",
                        help="comma-separated WxH list (default 1280x720,640x360)")
    parser.add_argument("--frames", type=int, default=120, help="timed frames per case (default 120)")
    parser.add_argument("--warmup", type=int, default=20, help="untimed frames first (default 20)")
    add_quality_argument(parser, APP_DEFAULT)
    parser.add_argument("--hud", action="store_true", help="draw the HUD too")
    parser.add_argument("--no-pipeline", action="store_true",
                        help="finish each frame before the next step (the loop without pipelining)")
    parser.add_argument("--scene", default=DEFAULT_SCENE, help="scene file")


def walk_script(frames: int):
    """W held from the first step, the camera turning 2 px of mouse a step (a wide circle)."""
    from ..input import InputScript

    events = [{"frame": 0, "key": "W", "action": "down"}]
    events += [{"frame": f, "mouse_move": [2.0, 0.0]} for f in range(1, frames)]
    return InputScript.from_dict({"format": "anima-input", "version": 1, "events": events})


def _parse_list(text: str, what: str, parse) -> list:
    out = [parse(p.strip()) for p in str(text).split(",") if p.strip()]
    if not out:
        raise AnimaError(f"{what}: give at least one value")
    return out


def _npcs(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise AnimaError(f"--npcs: expected whole numbers, got {text!r}") from None
    if not 0 <= n <= 256:
        raise AnimaError(f"--npcs: 0..256 townsfolk, got {n}")
    return n


def run_case(ctx, scene_def, size, npcs: int, frames: int, warmup: int, samples: int, hud: bool,
             settings=None, pipelined: bool = True) -> dict:
    from ..app.characters import build_session
    from ..app.game_app import AppOptions, HeadlessGame

    warmup = max(int(warmup), 1)
    ticks = warmup + frames + 1
    script = walk_script(ticks + 1)
    opts = AppOptions(start=True, hud=hud)
    factory = lambda on_escape: build_session(scene_def, npcs=npcs, on_escape=on_escape)  # noqa: E731
    with HeadlessGame(size, script, opts, samples=samples, ctx=ctx, scene_def=scene_def,
                      session_factory=factory, settings=settings) as g:
        app = g.app
        shown, cpus, waits = [], [], []   # per frame: when it was on screen (finished), CPU clock, wait
        upd, draw = np.empty(ticks), np.empty(ticks)
        shadows = g.hr.renderer.shadows
        restored = np.zeros(ticks)

        def present():   # the window's swap: wait for the frame drawn last; then it is shown
            t = time.perf_counter()
            ctx.finish()
            shown.append(time.perf_counter())
            cpus.append(time.process_time())
            waits.append(shown[-1] - t)

        for k in range(ticks):
            if k == warmup:
                full0, static0 = shadows.full_redraws, sum(shadows.static_renders)
            if pipelined:
                g.frame(present)   # step k, present frame k - 1, draw frame k, flush
            else:
                g.frame()          # step k, draw frame k
                present()          # and wait for it
            upd[k], draw[k] = app.last_update_s, app.last_render_s
            restored[k] = shadows.restored_texels / (2 * shadows.settings.size ** 2)
        if pipelined:
            present()
        session = app.session
        walked = float(np.linalg.norm(session.player_position - session.scene.spawn.position))
        characters = len(session.bodies)
    # frame i lasts from frame i-1 on screen to frame i on screen (a window's swap to swap);
    # the step run inside that interval is step i (one after the other) or step i + 1
    # (pipelined: it ran while the driver shaded frame i)
    shown, cpus, waits = np.array(shown), np.array(cpus), np.array(waits)
    sel = slice(warmup, warmup + frames)
    wall = (shown[1:] - shown[:-1])[warmup - 1:warmup - 1 + frames]
    cpu = (cpus[1:] - cpus[:-1])[warmup - 1:warmup - 1 + frames]
    upd_in = upd[warmup + 1:warmup + 1 + frames] if pipelined else upd[sel]
    return {
        "size": f"{size[0]}x{size[1]}", "npcs": npcs, "characters": characters, "pipelined": pipelined,
        "frame": summary_ms(wall), "update": summary_ms(upd_in), "render": summary_ms(wall - upd_in),
        "draw": summary_ms(draw[sel]), "present_wait": summary_ms(waits[sel]),
        "cpu_median_ms": float(np.median(cpu) * 1e3), "player_moved_m": walked,
        # the shadow caches: frames that re-rendered static depth / redrew the whole atlas,
        # and the median fraction of the atlas whose static depth was redrawn under the casters
        "shadow_static_renders": sum(shadows.static_renders) - static0,
        "shadow_full_redraws": shadows.full_redraws - full0,
        "shadow_restored_fraction": float(np.median(restored[sel])),
    }


def run(args: argparse.Namespace) -> dict:
    sizes = _parse_list(args.sizes, "--sizes", lambda s: parse_size(s, "--sizes"))
    npcs_list = _parse_list(args.npcs, "--npcs", _npcs)
    if args.frames < 1 or args.warmup < 0:
        raise AnimaError("--frames must be >= 1 and --warmup >= 0")
    q, samples = resolve_quality(args)
    from ..render.context import create_headless_context
    from ..scene import load_scene

    scene_def = load_scene(resolve_scene(args.scene))
    ctx = create_headless_context()
    cases, rows = [], []
    try:
        for npcs in npcs_list:
            for size in sizes:
                try:
                    c = run_case(ctx, scene_def, size, npcs, args.frames, args.warmup, samples, args.hud,
                                 q.settings, pipelined=not args.no_pipeline)
                except AnimaError as exc:
                    cases.append({"size": f"{size[0]}x{size[1]}", "npcs": npcs, "error": str(exc)})
                    rows.append([f"{size[0]}x{size[1]}", npcs, "-", "-", "-", "-", "-", str(exc)[:60]])
                    continue
                target = TARGETS_MS.get((size[0], size[1], npcs)) or TARGETS_MS.get((size[0], size[1], None))
                c["target_ms"] = target
                c["meets_target"] = None if target is None else bool(c["frame"]["median_ms"] <= target)
                cases.append(c)
                print(f"  {c['size']}, {npcs} townsfolk: frame median {c['frame']['median_ms']:.1f} ms "
                      f"(update {c['update']['median_ms']:.1f}, render {c['render']['median_ms']:.1f})", flush=True)
                rows.append([c["size"], npcs, c["frame"]["median_ms"], c["frame"]["p95_ms"],
                             c["update"]["median_ms"], c["render"]["median_ms"], c["cpu_median_ms"],
                             "" if target is None else f"<= {target:g}: {'yes' if c['meets_target'] else 'NO'}"])
    finally:
        ctx.release()
    print(f"game frame, headless EGL, {args.frames} frames after {args.warmup} warm-up, quality {q.name}: "
          f"MSAA {samples}, {q.settings.pcf_taps}-tap PCF"
          f"{', HUD' if args.hud else ''}{', not pipelined' if args.no_pipeline else ', pipelined'} "
          f"(ms, present to present; update = simulation step, render = the rest: drawing, waiting)")
    print(format_table(["size", "npcs", "median", "p95", "update", "render", "cpu", "target"], rows))
    return {"frames": args.frames, "warmup": args.warmup, "quality": q.name, "samples": samples,
            "pcf_taps": q.settings.pcf_taps, "cases": cases}
