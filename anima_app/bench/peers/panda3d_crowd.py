"""Panda3D's figures for ``anima bench crowd`` and the animation update, measured here.

    /tmp/p3dvenv/bin/python -m anima_app.bench.peers.panda3d_crowd --n 1,10,50,200 --size 1280x720
    /tmp/p3dvenv/bin/python -m anima_app.bench.peers.panda3d_crowd --n 200 --size 320x240 --anim-n ""

NOT part of the app, its test suite or its dependencies: it needs ``panda3d`` (and
``panda3d-gltf`` to read the glTF file) installed in a throwaway environment, e.g.

    python -m venv --system-site-packages /tmp/p3dvenv
    /tmp/p3dvenv/bin/pip install panda3d panda3d-gltf

and exits with a message if they are missing. It exists so that the Panda3D comparison
in issues 5 and 8 (figures taken on an older machine) can be re-measured on the machine
of the day, next to our own ``python -m anima_app bench crowd`` / ``bench animator``.

The scene copies our ``bench crowd`` (anima_app/bench/crowd.py): N copies of the
character in a square grid (spacing 1.3 x the largest horizontal extent, or 0.3 x the
height) on a 500 m ground quad, each at its own phase of the first clip (i x 0.618 of
the clip, mod 1), one directional light (the same direction as ours) plus an ambient
light, no shadows, no MSAA, the same camera (40 degree vertical field of view, looking
down at 45 degrees, framing the whole grid so the ground fills the frame). The clock
advances 1/60 s a frame (``ClockObject`` in non-real-time mode); frames are interpolated
between keys (``interpolate-frames``), as our sampler does.

Rendering is offscreen through EGL (``load-display p3headlessgl``, Mesa llvmpipe here),
Panda3D's shader generator (per-pixel lighting, the base-colour texture). Modes, each
in its own process (the skinning setting is read when the vertex formats are munged):

* ``hw``: GPU skinning (``hardware-animated-vertices true``: the shader generator skins in
  the vertex shader from ``p3d_TransformTable``);
* ``sw``: Panda3D's CPU skinning (``hardware-animated-vertices false``), for reference;
* ``rigid``: no skinning, the N posed meshes copied once into static geometry and
  flattened (``flattenStrong``): our ``--mode rigid``, the issue's "skinning turned off".

Two timings per N, as ours: per frame with a finish (``renderFrame()`` then a one-pixel
``DisplayRegion.getScreenshot()``, a glReadPixels that waits for the frame; median, p95,
process CPU), and pipelined (frames back to back, one readback at the end: total/frames).
A frame includes Panda3D's animation update (its cull traversal updates the characters).

The animation update alone (``--anim-n``): N Actors of the character, not rendered, each
looping the clip at its own phase; per step the clock advances 1/60 s and every
character's ``Character.update()`` recomputes its joints (C++; the Python loop's own
cost, measured with a trivial C++ call in its place, is reported and subtracted).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

DEFAULT_CHARACTER = "CesiumMan.gltf"


def _require_panda3d() -> None:
    try:
        import panda3d.core  # noqa: F401
    except ImportError:
        sys.exit("panda3d is not importable from this Python (" + sys.executable + "). This peer benchmark is "
                 "not a dependency of 7S-Anima: install panda3d and panda3d-gltf into a throwaway venv, e.g.\n"
                 "  python -m venv --system-site-packages /tmp/p3dvenv && "
                 "/tmp/p3dvenv/bin/pip install panda3d panda3d-gltf\n"
                 "and run it as /tmp/p3dvenv/bin/python -m anima_app.bench.peers.panda3d_crowd ...")
    try:
        import gltf  # noqa: F401
    except ImportError:
        sys.exit("panda3d-gltf is not importable (needed to load .gltf): pip install panda3d-gltf into the same venv")


def resolve_character(name: str) -> Path:
    """The character file, found where ``anima bench crowd`` finds it (bench/crowd.py)."""
    from ..crowd import resolve_character as find

    p = find(name)
    if not p.is_file():
        sys.exit(f"character not found: {name}")
    return p.resolve()


def parse_counts(text: str) -> list[int]:
    return [int(s) for s in str(text).split(",") if s.strip()]


def summary(values_s) -> dict:
    import numpy as np

    a = 1e3 * np.asarray(values_s, float)
    return {"median_ms": float(np.median(a)), "p95_ms": float(np.percentile(a, 95))}


# --------------------------------------------------------------------------- child: one mode, one process

def _start(size, mode: str):
    from panda3d.core import loadPrcFileData

    w, h = size
    loadPrcFileData("peer", "\n".join([
        "load-display p3headlessgl",
        "window-type offscreen",
        f"win-size {w} {h}",
        "framebuffer-multisample 0",
        "multisamples 0",
        "sync-video false",
        "audio-library-name null",
        "notify-level-device fatal",
        "notify-level-egldisplay error",
        "interpolate-frames true",
        f"hardware-animated-vertices {'true' if mode == 'hw' else 'false'}",
        "model-cache-dir",
    ]))
    import gltf  # noqa: F401  (registers the .gltf loader)
    from direct.showbase.ShowBase import ShowBase

    base = ShowBase(windowType="offscreen")
    base.disableMouse()
    return base


VERTEX_SHADER = """#version 330
uniform mat4 p3d_ModelViewProjectionMatrix;
uniform mat4 p3d_ModelMatrix;
in vec4 p3d_Vertex;
in vec3 p3d_Normal;
in vec2 p3d_MultiTexCoord0;
in vec4 p3d_Color;
#ifdef SKIN
uniform mat4 p3d_TransformTable[100];
in vec4 transform_weight;
in uvec4 transform_index;
#endif
out vec3 v_normal;
out vec2 v_uv;
out vec4 v_color;
void main() {
    vec4 p = p3d_Vertex;
    vec3 n = p3d_Normal;
#ifdef SKIN
    mat4 m = p3d_TransformTable[transform_index.x] * transform_weight.x
           + p3d_TransformTable[transform_index.y] * transform_weight.y
           + p3d_TransformTable[transform_index.z] * transform_weight.z
           + p3d_TransformTable[transform_index.w] * transform_weight.w;
    p = m * p;
    n = mat3(m) * n;
#endif
    gl_Position = p3d_ModelViewProjectionMatrix * p;
    v_normal = mat3(p3d_ModelMatrix) * n;
    v_uv = p3d_MultiTexCoord0;
    v_color = p3d_Color;
}
"""

FRAGMENT_SHADER = """#version 330
uniform sampler2D p3d_Texture0;
uniform vec4 p3d_ColorScale;
uniform vec3 u_sun_dir;        // world, the direction the light travels
uniform vec3 u_sun_color;
uniform vec3 u_ambient_sky;
uniform vec3 u_ambient_ground;
in vec3 v_normal;
in vec2 v_uv;
in vec4 v_color;
out vec4 o_color;
void main() {
    vec3 n = normalize(v_normal);
    vec4 base = texture(p3d_Texture0, v_uv) * v_color * p3d_ColorScale;
    vec3 albedo = pow(base.rgb, vec3(2.2));
    float d = max(dot(n, -u_sun_dir), 0.0);
    vec3 amb = mix(u_ambient_ground, u_ambient_sky, 0.5 + 0.5 * n.z);
    vec3 c = albedo * (u_sun_color * d + amb);
    o_color = vec4(pow(c, vec3(1.0 / 2.2)), 1.0);
}
"""


def _shader(skin: bool):
    from panda3d.core import Shader

    vs = VERTEX_SHADER.replace("#version 330", "#version 330\n#define SKIN") if skin else VERTEX_SHADER
    return Shader.make(Shader.SL_GLSL, vs, FRAGMENT_SHADER)


def _scene(base):
    """Ground, the sun and ambient light as our bench's Environment (no sky in view), and
    one small lit GLSL shader as ours (texture x vertex colour, Lambert sun, hemisphere
    ambient, sRGB in and out). Panda3D's shader generator cannot be used here: it emits
    Cg, and Cg fails on Mesa llvmpipe ("The profile is not supported"), which leaves the
    fixed-function pipeline, whose vertex blending Mesa lacks (the meshes come out broken)."""
    from panda3d.core import CardMaker, LVector3

    render = base.render
    cm = CardMaker("ground")
    cm.setFrame(-250, 250, -250, 250)
    ground = render.attachNewNode(cm.generate())
    ground.setP(-90)                      # the card's normal -Y -> +Z (up)
    ground.setColor(0.62, 0.56, 0.46, 1)
    sun = LVector3(-0.45, 0.4, -0.8)      # ours (-0.45, -0.8, -0.4) in Y-up, in Panda's Z-up
    sun.normalize()
    render.setShader(_shader(False))
    render.setShaderInput("u_sun_dir", sun)
    srgb = [c ** 2.2 for c in (1.0, 0.96, 0.88)]
    render.setShaderInput("u_sun_color", LVector3(*srgb))
    render.setShaderInput("u_ambient_sky", LVector3(*[0.45 * c ** 2.2 for c in (0.6, 0.7, 0.85)]))
    render.setShaderInput("u_ambient_ground", LVector3(*[0.45 * c ** 2.2 for c in (0.45, 0.4, 0.35)]))
    base.setBackgroundColor(0.78, 0.86, 0.93, 1)


def _skinning_attrib():
    """The skinning shader with Panda3D's hardware-skinning flag: the munger then keeps the
    vertices unanimated and fills p3d_TransformTable with the joint matrices."""
    from panda3d.core import ShaderAttrib

    return ShaderAttrib.make(_shader(True)).setFlag(ShaderAttrib.F_hardware_skinning, True)


def _template(base, path: Path, yaw: float):
    """The character's first clip name, frame rate, frame count, and the posed bounds."""
    from direct.actor.Actor import Actor

    a = Actor(str(path))
    names = a.getAnimNames()
    if not names:
        sys.exit(f"{path}: no animation")
    name = names[0]
    ctrl = a.getAnimControl(name)
    fps, frames = ctrl.getFrameRate(), ctrl.getNumFrames()
    a.setH(yaw)
    a.pose(name, 0)
    a.update(force=True)
    lo, hi = a.getTightBounds()
    a.cleanup()
    a.removeNode()
    return name, fps, frames, lo, hi


def _layout(n, lo, hi):
    """Grid positions (Panda's x, y), spacing and height as ours (grid_placements, crowd)."""
    ext = hi - lo
    spacing = 1.3 * float(max(ext[0], ext[1], 0.3 * ext[2]))
    height = float(ext[2])
    cols = max(1, math.ceil(math.sqrt(n)))
    rows = math.ceil(n / cols)
    pos = [((i % cols - (cols - 1) / 2.0) * spacing, -(i // cols - (rows - 1) / 2.0) * spacing) for i in range(n)]
    return pos, spacing, height, cols, rows


def _camera(base, n, spacing, height, cols, rows, aspect):
    """Our crowd_camera, in Panda's axes (ours +Z towards the viewer is Panda's -Y)."""
    half_w, half_d = 0.5 * cols * spacing, 0.5 * rows * spacing
    fov = 40.0
    ty = math.tan(math.radians(fov) / 2.0)
    dist = max(1.1 * half_w / (ty * aspect), 1.1 * max(half_d, height) / ty) + half_d
    elev = math.radians(20.0 + fov / 2.0 + 5.0)
    tz = 0.4 * height
    lens = base.camLens
    lens.setFov(math.degrees(2 * math.atan(ty * aspect)), fov)
    lens.setNearFar(0.1, dist * 4 + 50.0)
    base.cam.setPos(0, -dist * math.cos(elev), tz + dist * math.sin(elev))
    base.cam.lookAt(0, 0, tz)


def _make_actors(base, path, name, fps, frames, n, lo, hi, parent, yaw, skin_attrib=None):
    from direct.actor.Actor import Actor

    pos, spacing, height, cols, rows = _layout(n, lo, hi)
    cx, cy = 0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])
    duration = frames / fps
    actors = []
    for i in range(n):
        a = Actor(str(path))
        a.reparentTo(parent)
        if skin_attrib is not None:
            a.setAttrib(skin_attrib)
        a.setPos(pos[i][0] - cx, pos[i][1] - cy, -lo[2])
        a.setH(yaw)
        phase = (i * 0.618034) % 1.0 * duration
        ctrl = a.getAnimControl(name)
        ctrl.pose(phase * fps)
        ctrl.loop(False)                  # loop on from the posed frame
        actors.append(a)
    return actors, (spacing, height, cols, rows)


def _rigid_copy(actors, name, parent):
    """The posed meshes as static geometry (CPU-skinned once), flattened into few Geoms."""
    from panda3d.core import Geom, GeomNode, GeomVertexData, GeomVertexFormat, NodePath, Thread

    root = NodePath("rigid")
    thread = Thread.getCurrentThread()
    for a in actors:
        a.update(force=True)
        holder = root.attachNewNode("c")
        holder.setTransform(a.getTransform())
        for gnp in a.findAllMatches("**/+GeomNode"):
            gn = gnp.node()
            out = GeomNode("posed")
            for k in range(gn.getNumGeoms()):
                g = gn.getGeom(k).makeCopy()
                vd = GeomVertexData(gn.getGeom(k).getAnimatedVertexData(True, thread)
                                    .convertTo(GeomVertexFormat.getV3n3t2()))
                vd.setUsageHint(Geom.UHStatic)      # static: flattenStrong collects it (it skips dynamic data)
                g.setVertexData(vd)
                out.addGeom(g, gnp.getState(a).compose(gn.getGeomState(k)))
            holder.attachNewNode(out).setTransform(gnp.getTransform(a))
        a.cleanup()
        a.removeNode()
    root.flattenStrong()
    root.reparentTo(parent)
    return root


def child_render(args) -> dict:
    import numpy as np
    from panda3d.core import ClockObject, Filename

    mode = args.child
    w, h = [int(s) for s in args.size.lower().split("x")]
    base = _start((w, h), mode)
    gsg = base.win.getGsg()
    _scene(base)
    path = resolve_character(args.character)
    name, fps, frames, lo, hi = _template(base, path, args.yaw)
    clock = ClockObject.getGlobalClock()
    clock.setMode(ClockObject.MNonRealTime)
    clock.setFrameRate(60.0)
    # a one-pixel region to read back: glReadPixels waits for the frame (our glFinish)
    sync_dr = base.win.makeDisplayRegion(0, 1.0 / w, 0, 1.0 / h)
    sync_dr.setSort(100)
    engine = base.graphicsEngine

    def frame():
        clock.tick()
        engine.renderFrame()

    def sync():
        sync_dr.getScreenshot()

    figures = {"mode": mode, "size": f"{w}x{h}", "renderer": gsg.getDriverRenderer(),
               "pipe": base.pipe.getType().getName(), "window": base.win.getType().getName(),
               "clip": name, "clip_fps": fps, "clip_frames": frames}
    counts = parse_counts(args.n)
    for n in counts:
        skin = _skinning_attrib() if mode == "hw" else None
        actors, (spacing, height, cols, rows) = _make_actors(base, path, name, fps, frames, n, lo, hi, base.render,
                                                             args.yaw, skin)
        _camera(base, n, spacing, height, cols, rows, w / h)
        rigid = None
        if mode == "rigid":
            rigid = _rigid_copy(actors, name, base.render)
            actors = []
            figures.setdefault("rigid_geoms", {})[str(n)] = sum(
                g.node().getNumGeoms() for g in rigid.findAllMatches("**/+GeomNode"))
        for _ in range(args.warmup):
            frame()
        sync()
        ft, ct = np.empty(args.frames), np.empty(args.frames)
        for i in range(args.frames):
            c0 = time.process_time()
            t0 = time.perf_counter()
            frame()
            sync()
            ft[i], ct[i] = time.perf_counter() - t0, time.process_time() - c0
        t0 = time.perf_counter()
        for _ in range(args.frames):
            frame()
        sync()
        pipelined = (time.perf_counter() - t0) / args.frames
        # what the one-pixel sync costs by itself (nothing pending)
        s0 = time.perf_counter()
        for _ in range(5):
            sync()
        sync_cost = (time.perf_counter() - s0) / 5
        fs = summary(ft)
        figures[str(n)] = {"frame_median_ms": fs["median_ms"], "frame_p95_ms": fs["p95_ms"],
                           "pipelined_mean_ms": 1e3 * pipelined, "cpu_median_ms": summary(ct)["median_ms"],
                           "sync_ms": 1e3 * sync_cost}
        if args.png and n == max(counts):
            base.win.saveScreenshot(Filename.fromOsSpecific(str(args.png)))
        for a in actors:
            a.cleanup()
            a.removeNode()
        if rigid is not None:
            rigid.removeNode()
    return figures


def child_anim(args) -> dict:
    import numpy as np
    from panda3d.core import ClockObject

    base = _start((16, 16), "hw")
    path = resolve_character(args.character)
    name, fps, frames, lo, hi = _template(base, path, args.yaw)
    clock = ClockObject.getGlobalClock()
    clock.setMode(ClockObject.MNonRealTime)
    clock.setFrameRate(60.0)
    figures = {"clip": name, "clip_fps": fps, "clip_frames": frames}
    holder = base.render.attachNewNode("not-rendered")
    holder.stash()
    steps = args.anim_steps
    for n in parse_counts(args.anim_n):
        actors, _ = _make_actors(base, path, name, fps, frames, n, lo, hi, holder, args.yaw)
        chars = [a.find("**/+Character").node() for a in actors]
        joints = len(actors[0].getJoints())     # per character (CesiumMan: 19)
        for _ in range(20):
            clock.tick()
            for c in chars:
                c.update()
        per, idle, over = [], [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            for _ in range(steps):
                clock.tick()
                for c in chars:
                    c.update()
            per.append((time.perf_counter() - t0) / (steps * n))
            t0 = time.perf_counter()
            for _ in range(steps):       # the same loop, the clock not moving: the update finds nothing to do
                for c in chars:
                    c.update()
            idle.append((time.perf_counter() - t0) / (steps * n))
            t0 = time.perf_counter()
            for _ in range(steps):       # the loop's own cost: a trivial C++ call per character
                clock.tick()
                for c in chars:
                    c.getNumBundles()
            over.append((time.perf_counter() - t0) / (steps * n))
        med = float(np.median(per)) * 1e6
        ov = float(np.median(over)) * 1e6
        figures[str(n)] = {"us_per_char": med, "loop_overhead_us": ov, "net_us_per_char": med - ov,
                           "no_change_us_per_char": float(np.median(idle)) * 1e6, "joints": joints}
        for a in actors:
            a.cleanup()
            a.removeNode()
    return figures


# --------------------------------------------------------------------------- parent

def _run_child(argv_extra: list[str]) -> dict:
    cmd = [sys.executable, "-m", "anima_app.bench.peers.panda3d_crowd", *argv_extra]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        sys.exit(f"child {' '.join(argv_extra)} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return json.loads(lines[-1])


def _table(headers, rows) -> str:
    cells = [[str(h) for h in headers]] + [[f"{c:.1f}" if isinstance(c, float) else str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    out = ["  ".join(c.rjust(wd) for c, wd in zip(r, widths)) for r in cells]
    out.insert(1, "  ".join("-" * wd for wd in widths))
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="panda3d_crowd", description=__doc__.split("\n\n")[0])
    p.add_argument("--character", default=DEFAULT_CHARACTER)
    p.add_argument("--n", default="1,10,50,200", help="crowd sizes (comma-separated)")
    p.add_argument("--size", default="1280x720")
    p.add_argument("--modes", default="hw,rigid", help="comma-separated of hw, sw, rigid (default hw,rigid)")
    p.add_argument("--yaw", type=float, default=90.0,
                   help="heading (degrees) that turns the character to face the camera, as our facing_yaw does "
                        "(CesiumMan as Panda3D-glTF loads it faces -X: 90)")
    p.add_argument("--frames", type=int, default=30)
    p.add_argument("--warmup", type=int, default=10)
    p.add_argument("--png", default=None, help="save the last hw frame of the largest crowd here")
    p.add_argument("--anim-n", default="1,10,50,100", help="animation-update sizes; empty to skip")
    p.add_argument("--anim-steps", type=int, default=200)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--json", action="store_true", help="print all figures as JSON at the end")
    p.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    _require_panda3d()
    if args.child:
        figs = child_anim(args) if args.child == "anim" else child_render(args)
        print(json.dumps(figs))
        return 0
    common = ["--character", args.character, "--frames", str(args.frames), "--warmup", str(args.warmup),
              "--yaw", str(args.yaw)]
    result = {}
    modes = [m for m in args.modes.split(",") if m]
    for m in modes:
        if m not in ("hw", "sw", "rigid"):
            sys.exit(f"--modes: unknown mode {m!r}")
    counts = parse_counts(args.n)
    for m in modes:
        extra = ["--child", m, "--n", args.n, "--size", args.size, *common]
        if args.png and m == modes[0]:
            extra += ["--png", args.png]
        f = result[m] = _run_child(extra)
        print(f"Panda3D {m}: {path_name(args.character)} x N, clip {f['clip']!r} ({f['clip_frames']} frames at "
              f"{f['clip_fps']:g} fps), {f['size']}, no shadows, no MSAA, {f['pipe']}/{f['window']}, {f['renderer']}")
        print(_table(["N", "frame med ms", "frame p95", "pipelined mean", "process CPU med", "1-px sync"],
                     [[n, f[str(n)]["frame_median_ms"], f[str(n)]["frame_p95_ms"], f[str(n)]["pipelined_mean_ms"],
                       f[str(n)]["cpu_median_ms"], f[str(n)]["sync_ms"]] for n in counts]))
    if args.anim_n.strip():
        f = result["anim"] = _run_child(["--child", "anim", "--anim-n", args.anim_n, "--anim-steps",
                                          str(args.anim_steps), "--repeats", str(args.repeats),
                                          "--character", args.character, "--yaw", str(args.yaw)])
        ns = parse_counts(args.anim_n)
        print(f"Panda3D animation update ({f[str(ns[0])]['joints']} joints, Character.update, clock +1/60 s a step, "
              f"interpolate-frames on), "
              f"median of {args.repeats} x {args.anim_steps} steps, us per character")
        print(_table(["N", "us/char", "loop overhead", "net us/char", "clock still"],
                     [[n, f[str(n)]["us_per_char"], f[str(n)]["loop_overhead_us"], f[str(n)]["net_us_per_char"],
                       f[str(n)]["no_change_us_per_char"]] for n in ns]))
    if args.json:
        print(json.dumps(result))
    return 0


def path_name(name: str) -> str:
    return Path(name).name


if __name__ == "__main__":
    sys.exit(main())
