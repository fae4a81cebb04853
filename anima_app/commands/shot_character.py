"""``anima shot --character FILE``: a posed glTF character on a ground plane, headless.

    anima shot --character scenes/characters/cowboy.glb --clip Walk --time 0.5 --out walk.png
    anima shot --character Fox.glb --clip Run --time 0.4 --turntable --size 400x500 --out fox.png

The character is posed at ``--time`` seconds of ``--clip`` (default: its first clip; no
clip: the rest pose) and drawn with the GPU skinning renderer (``render.skinned``) on a
ground plane, lit by the sun with its shadow. Models come in any scale and orientation,
so the character is framed by its *posed* bounds: its feet are put on the ground at the
origin and, if its largest extent is outside 0.5..2.5 (centimetres, giant units), it is
scaled to 1.8 m. ``--turntable`` renders four views side by side: front, right, back,
left (the character turns; the camera and the sun stay). ``--size`` is the size of the
whole PNG (a turntable's views are a quarter of its width each).

The pieces are reused by ``anima bench crowd``: :func:`load_character`,
:func:`find_clip`, :func:`placement`, :func:`ground_plane`.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import AnimaError
from ..geometry import MeshData, flat_shaded

TURNTABLE_YAWS = (("front", 0.0), ("right", 90.0), ("back", 180.0), ("left", 270.0))
GROUND_COLOR = (0.62, 0.56, 0.46)
FIT_RANGE = (0.5, 2.5)     # largest posed extent (model units) drawn as is
FIT_SIZE = 1.8             # otherwise scaled to this (metres)
GROUND_HALF = 250.0        # the ground reaches into the fog


def add_character_options(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("character (instead of a scene)")
    g.add_argument("--character", metavar="FILE", help="a glTF/GLB character to pose and render")
    g.add_argument("--clip", metavar="NAME", help="clip to pose (default: the first clip)")
    g.add_argument("--time", default=None, metavar="T", help="seconds into the clip (default 0)")
    g.add_argument("--turntable", action="store_true", help="four views (front, right, back, left) in one PNG")
    g.add_argument("--skinning", default=None, choices=("lbs", "dqs"),
                   help="GPU skinning method (default lbs), with --character or --script")


def load_character(path: str | Path):
    """Load a glTF/GLB character; a missing file or a bad asset is an AnimaError."""
    from ..assets.gltf import load_gltf

    p = Path(path)
    if not p.is_file():
        raise AnimaError(f"character file not found: {path}")
    model = load_gltf(p)
    if not any(prim.indices.size for prim in model.primitives):
        raise AnimaError(f"{path}: the file has no triangle meshes to draw")
    return model


def find_clip(model, name: str | None, path="the model"):
    """The named clip (None: the first clip, or None for a model without clips)."""
    if name is None:
        return model.clips[0] if model.clips else None
    for c in model.clips:
        if c.name == name:
            return c
    names = ", ".join(repr(c.name) for c in model.clips) or "(none: the file has no animations)"
    raise AnimaError(f"{path}: no clip named {name!r}; the clips are: {names}")


def parse_time(text) -> float:
    try:
        t = float(text)
    except (TypeError, ValueError):
        raise AnimaError(f"--time: expected a number of seconds, got {text!r}") from None
    if not math.isfinite(t) or t < 0:
        raise AnimaError(f"--time: must be a finite number of seconds >= 0, got {text}")
    return t


def posed_bounds(model, joints_ms: np.ndarray, pre: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of the posed vertices, in model space (after the 4x4 ``pre``, if given)."""
    from ..anim.skinning import posed_positions

    pts = [posed_positions(model, p, joints_ms) for p in model.primitives if p.positions.shape[0]]
    allp = np.concatenate(pts)
    if pre is not None:
        allp = allp @ pre[:3, :3].T + pre[:3, 3]
    return allp.min(axis=0), allp.max(axis=0)


def facing_yaw(model) -> float:
    """Yaw (degrees, a multiple of 90) that turns a legged character to face +Z (glTF's front).

    Exporters differ (Mixamo files often face -Z, COLLADA ones +X or -X). The front is
    taken from the rest pose: the feet-to-toes direction where joints are named so;
    otherwise the sum of the bone vectors (parent to child) of the skinned joints nearest
    the ground, when those point down and somewhat forward (legs ending in feet). Else 0.
    """
    from ..anim.skinning import pose_model

    rest = pose_model(model, None, 0.0)[:, :3, 3]
    names = [n.lower() for n in model.skeleton.names]
    toes = [i for i, n in enumerate(names) if "toe" in n and "end" not in n]
    feet = [i for i, n in enumerate(names) if "foot" in n and "end" not in n]
    if toes and feet:
        d = rest[toes].mean(axis=0) - rest[feet].mean(axis=0)
    else:
        parents = np.asarray(model.skeleton.parents)
        used = np.unique(np.concatenate([s.joints for s in model.skins])) if model.skins else np.arange(len(names))
        y = rest[used, 1]
        low = [j for j in used if parents[j] >= 0 and rest[j, 1] <= y.min() + 0.1 * (y.max() - y.min())]
        d = np.sum([rest[j] - rest[parents[j]] for j in low], axis=0) if low else np.zeros(3)
        if not (d[1] < 0 and np.hypot(d[0], d[2]) > 0.05 * np.linalg.norm(d)):
            return 0.0
    if np.hypot(d[0], d[2]) < 1e-9:
        return 0.0
    return -90.0 * round(math.degrees(math.atan2(d[0], d[2])) / 90.0) % 360.0


def placement(lo, hi) -> tuple[np.ndarray, float]:
    """Model matrix (4, 4) that stands posed bounds (lo, hi) on the origin, and its scale."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    ext = float(np.max(hi - lo))
    s = 1.0 if FIT_RANGE[0] <= ext <= FIT_RANGE[1] or ext <= 0 else FIT_SIZE / ext
    m = np.eye(4) * s
    m[3, 3] = 1.0
    centre = (lo + hi) / 2.0
    m[:3, 3] = -s * np.array([centre[0], lo[1], centre[2]])
    return m, s


def yaw_matrix(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    m = np.eye(4)
    m[0, 0], m[0, 2], m[2, 0], m[2, 2] = c, s, -s, c
    return m


def ground_plane(half: float = 20.0, height: float = 0.0, color=GROUND_COLOR) -> MeshData:
    """A square ground quad (sRGB colour), receiving shadows but not casting them."""
    v = np.array([[-half, height, -half], [half, height, -half], [half, height, half], [-half, height, half]])
    return flat_shaded("ground", v, np.array([[0, 2, 1], [0, 3, 2]]), color, cast_shadows=False)


def character_camera(radius_xz: float, height: float, aspect: float, fov: float = 30.0):
    """A camera in front of (+Z) and a little above a character standing on the origin,
    framing a cylinder of ``radius_xz`` and ``height`` (any turn of it) with a margin."""
    from ..render.camera import CameraView

    ty = math.tan(math.radians(fov) / 2.0)
    tx = ty * aspect
    r = max(radius_xz, 1e-3)
    h = max(height, 1e-3)
    dist = max(1.12 * r / tx, 1.12 * 0.5 * h / ty) + r
    centre = np.array([0.0, 0.5 * h, 0.0])
    elev = math.radians(10.0)
    eye = centre + dist * np.array([0.0, math.sin(elev), math.cos(elev)])
    return CameraView.look(eye, centre, fov_y_deg=fov, aspect=aspect, near=max(0.01, 0.5 * (dist - r)),
                           far=dist + 300.0)


@dataclass
class CharacterShot:
    """A rendered character: the image, and what was drawn (for tests and the CLI's message)."""

    rgb: np.ndarray                 # (H, W * views, 3) uint8
    views: list[dict]               # per view: name, world (4, 4), camera (CameraView)
    scale: float
    joints: np.ndarray              # (J, 4, 4) model-space pose
    environment: object


def render_character(model, clip, t: float, size: tuple[int, int], *, samples: int = 4, turntable: bool = False,
                     skinning: str = "lbs", hidden_joints: tuple[int, ...] = (), ctx=None,
                     shadows: bool = True, shadow_map: int | None = None) -> CharacterShot:
    """Render ``model`` posed at ``t`` s of ``clip`` (None: rest pose) on a ground plane.

    ``size`` is one view's size; a turntable is four views side by side. ``shadow_map``
    overrides the shadow map's texels per side (tests use small ones: faster).
    """
    from ..anim.skinning import pose_model
    from ..render.frame import Environment, FrameView
    from ..render.offscreen import HeadlessRenderer
    from ..render.skinned import CharacterRenderer

    joints = pose_model(model, clip, t)
    face = yaw_matrix(facing_yaw(model))
    lo, hi = posed_bounds(model, joints, face)
    place, scale = placement(lo, hi)
    place = place @ face
    plo = scale * lo + place[:3, 3]
    phi = scale * hi + place[:3, 3]
    # framing: the upright cylinder that holds the posed character in any turn
    r_xz = 0.5 * float(np.linalg.norm((phi - plo)[[0, 2]]))
    yaws = TURNTABLE_YAWS if turntable else (("front", 0.0),)
    env = Environment()
    panels, views = [], []
    settings = None
    if shadow_map is not None:
        from ..render.renderer import RenderSettings
        from ..render.shadow import ShadowSettings

        settings = RenderSettings(shadows=ShadowSettings(size=shadow_map))
    with HeadlessRenderer(size, samples, settings=settings, ctx=ctx) as hr:
        ground = hr.renderer.upload_static([ground_plane(GROUND_HALF)])
        chars = CharacterRenderer(hr.renderer, skinning)
        camera = character_camera(r_xz, float(phi[1] - plo[1]), hr.target.aspect)
        for name, yaw in yaws:
            world = yaw_matrix(yaw) @ place
            fv = FrameView(camera=camera, environment=env, static=ground, ground_height=0.0, shadows=shadows,
                           characters=chars.frame([_View(world, joints, tuple(hidden_joints), model)]))
            panels.append(hr.render(fv))
            views.append({"name": name, "world": world, "camera": camera})
        chars.release()
        ground.release()
    return CharacterShot(np.concatenate(panels, axis=1), views, scale, joints, env)


def run_character(args: argparse.Namespace) -> int:
    """``anima shot --character ...``."""
    from ..render.offscreen import save_png
    from ..render.quality import resolve_quality
    from .shot import parse_size

    full = parse_size(args.size)
    n_views = 4 if args.turntable else 1
    if full[0] < n_views:
        raise AnimaError(f"--size: {full[0]} pixels are too narrow for {n_views} views")
    size = (full[0] // n_views, full[1])
    samples = resolve_quality(args)[1]
    t = parse_time("0" if args.time is None else args.time)
    model = load_character(args.character)
    clip = find_clip(model, args.clip, args.character)
    shot = render_character(model, clip, t, size, samples=samples, turntable=args.turntable,
                            skinning=args.skinning or "lbs")
    out = save_png(shot.rgb, args.out)
    what = f"clip {clip.name!r} at {t:g} s" if clip is not None else "rest pose"
    note = f", scaled x{shot.scale:.4g}" if shot.scale != 1.0 else ""
    print(f"wrote {out} ({n_views} view{'s' if n_views > 1 else ''} of {size[0]}x{size[1]}; "
          f"{Path(args.character).name}, {what}{note})")
    return 0


class _View:
    """A CharacterView (world, joints_ms, hidden_joints, model)."""

    __slots__ = ("world", "joints_ms", "hidden_joints", "model")

    def __init__(self, world, joints_ms, hidden_joints, model):
        self.world, self.joints_ms, self.hidden_joints, self.model = world, joints_ms, hidden_joints, model
