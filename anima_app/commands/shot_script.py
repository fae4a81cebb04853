"""``anima shot --script F --frames N``: a scripted game session rendered headless.

    anima shot --script walk.json --frames 120 --out walk.png
    anima shot --script walk.json --frames 30,60,90 --out walk.png         # walk_0030.png ...
    anima shot --script walk.json --frames 30,60,90 --strip --out strip.png
    anima shot --script walk.json --frames 0:240:60 --camera foot --out foot.png
    anima shot --script stairs.json --spawn -20,0,-15,90 --npcs 8 --frames 60 --out stairs.png
    anima shot --script stand.json --spawn 6,0.2,0,0 --camera foot --ik none --out fk.png
    anima shot --script stand.json --spawn 6,0.2,0,0 --camera foot --debug --out debug.png

The session (:class:`~anima_app.game.session.GameSession`) runs from the input script
(docs/input-script.md) one fixed 60 Hz step at a time, exactly as the window would; after
step N (frame N; frame 0 is the session's start) the frame is rendered through EGL from the
session's own camera: third person, first person or the foot view, as the script's F1
presses leave it, or starting in ``--camera`` (F1 presses then cycle on from it). Frames are
``N``, ``A,B,C`` or ``START:STOP:STEP`` (STOP included). Several frames write one PNG each
(``OUT_0030.png``), or with ``--strip`` one image with the frames side by side.

The characters (the player and ``--npcs`` townsfolk) are drawn from the session's
``character_views()`` by the skinned-character renderer (``render/skinned.py``).
``--ik METHOD`` sets the player's foot-IK method (none, raycast, thesis or full; default: its
settings file's), ``--debug`` draws the foot-IK debug lines, as F3 does in the window
(docs/foot-ik.md, "Debug view").
"""

from __future__ import annotations

import argparse
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import AnimaError
from ..render.scene_render import clip_planes

CAMERAS = {"third": 0, "first": 1, "foot": 2}
MAX_FRAMES = 100_000
MAX_STRIP = 64


def add_script_options(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("scripted session (--script)")
    g.add_argument("--script", metavar="JSON", help="run a game session from this input script and render it")
    g.add_argument("--frames", metavar="N|A,B,..|START:STOP:STEP",
                   help="the simulation steps after which to render (with --script; default: the script's end)")
    g.add_argument("--camera", choices=sorted(CAMERAS), default=None,
                   help="the view the session starts in (default third; the script's F1 presses cycle on)")
    g.add_argument("--strip", action="store_true", help="several frames: one image, side by side")
    g.add_argument("--npcs", metavar="N", default=None,
                   help="townsfolk walking the scene's routes (default 0)")
    g.add_argument("--spawn", metavar="X,Y,Z,YAW", default=None,
                   help="where the player starts: feet and yaw in degrees (default: the scene's spawn)")
    g.add_argument("--ik", metavar="METHOD", default=None,
                   help="the player's foot-IK method: none, raycast, thesis or full (default: its settings file's)")
    g.add_argument("--debug", action="store_true",
                   help="draw the foot-IK debug lines (casts, boxes, ankle goals, knee hints, hips offset), as F3 does")


def parse_frames(text: str | None, default: int) -> list[int]:
    """``N`` / ``A,B,C`` / ``START:STOP:STEP`` -> sorted distinct frame numbers."""
    if text is None:
        return [default]
    s = str(text).strip()
    frames: list[int] = []
    try:
        if re.fullmatch(r"\d+\s*:\s*\d+\s*:\s*\d+", s):
            a, b, c = (int(p) for p in s.split(":"))
            if c <= 0:
                raise AnimaError(f"--frames: the step of {s!r} must be at least 1")
            frames = list(range(a, b + 1, c))
        else:
            frames = [int(p) for p in s.split(",")]
    except ValueError:
        frames = []
    if not frames or any(f < 0 for f in frames):
        raise AnimaError(f"--frames: expected N, A,B,C or START:STOP:STEP of steps >= 0, got {text!r}")
    if max(frames) > MAX_FRAMES:
        raise AnimaError(f"--frames: at most {MAX_FRAMES} steps, got {max(frames)}")
    return sorted(set(frames))


def parse_spawn(text) -> tuple | None:
    if text is None:
        return None
    try:
        v = [float(p) for p in str(text).split(",")]
    except ValueError:
        v = []
    if len(v) != 4 or not all(np.isfinite(v)):
        raise AnimaError(f"--spawn: expected X,Y,Z,YAW (feet in metres, yaw in degrees), got {text!r}")
    return (np.array(v[:3]), v[3])


def parse_npcs(text) -> int:
    try:
        n = int(text)
    except (TypeError, ValueError):
        raise AnimaError(f"--npcs: expected a number of townsfolk, got {text!r}") from None
    if not 0 <= n <= 256:
        raise AnimaError(f"--npcs: 0..256 townsfolk, got {n}")
    return n


@dataclass(frozen=True)
class ScriptShot:
    script: Path
    frames: list[int]
    camera: int | None
    strip: bool
    npcs: int


def frame_paths(out: Path, frames: list[int]) -> list[Path]:
    """One PNG per frame: ``out`` itself for one frame, else ``OUT_0030.png``..."""
    if len(frames) == 1:
        return [out]
    return [out.with_name(f"{out.stem}_{f:04d}{out.suffix or '.png'}") for f in frames]


def strip_image(images: list[np.ndarray], gap: int = 4) -> np.ndarray:
    """Frames side by side (same size), separated by ``gap`` dark pixels."""
    h, w, _ = images[0].shape
    out = np.full((h, len(images) * w + (len(images) - 1) * gap, 3), 24, np.uint8)
    for k, img in enumerate(images):
        out[:, k * (w + gap):k * (w + gap) + w] = img
    return out


def render_session_frame(hr, scene_render, session, chars=None, alpha: float = 1.0, debug: bool = False) -> np.ndarray:
    """One frame of ``session`` from its camera, (H, W, 3) uint8; ``chars`` (a
    :class:`~anima_app.render.skinned.CharacterRenderer`) draws its characters; ``debug``:
    the foot IK's debug lines of the last step too (the animation's ``debug`` on)."""
    pose = session.camera_pose(alpha)
    near, far = clip_planes(pose.eye, scene_render.bounds)
    cam = pose.view(hr.target.aspect, near=near, far=far)
    views = session.character_views(alpha)
    drawn = chars.frame(views) if chars is not None and views else []
    kw = {}
    anim = getattr(session, "animation", None)
    if debug and anim is not None:
        segs, cols = anim.debug_lines()
        if len(segs):
            kw["lines"], kw["line_colors"] = segs, cols
    return hr.render(scene_render.frame_view(cam, characters=drawn, **kw))


def parse_ik(text) -> str | None:
    from ..anim.foot_ik_settings import METHODS

    if text is None:
        return None
    if text not in METHODS:
        raise AnimaError(f"--ik: the foot-IK method is one of {', '.join(METHODS)}, got {text!r}")
    return text


def make_session(scene, camera: int | None, npcs: int = 0, animate: bool = True, spawn=None):
    """The game session a scripted shot runs: the animated player and ``npcs`` townsfolk."""
    from ..game.animation import player_animation
    from ..game.camera import CameraMode
    from ..game.session import GameSession
    from ..physics.world import PhysicsWorld

    mode = None if camera is None else CameraMode(camera)
    world = PhysicsWorld.from_scene(scene)
    anim = player_animation(scene, world) if animate else None
    return GameSession(scene, world=world, camera_mode=mode, animation=anim, npcs=npcs, spawn=spawn)


def run_script(args: argparse.Namespace) -> int:
    """``anima shot --script``: run the session, render the frames, write the PNG(s)."""
    from ..input import InputScript
    from ..render.offscreen import HeadlessRenderer, save_png
    from ..scene import load_scene
    from .shot import parse_size, resolve_scene

    path = Path(args.script)
    if not path.is_file():
        raise AnimaError(f"--script: input script not found: {args.script}")
    inputs = InputScript.load(path)   # a FileFormatError names the file and the event
    frames = parse_frames(args.frames, inputs.last_step + 1)
    if args.strip and len(frames) > MAX_STRIP:
        raise AnimaError(f"--strip: at most {MAX_STRIP} frames side by side, got {len(frames)}")
    size = parse_size(args.size)
    from ..render.quality import resolve_quality

    q, samples = resolve_quality(args)
    npcs = parse_npcs(getattr(args, "npcs", None) or 0)
    scene_file = resolve_scene(args.scene)
    camera = None if args.camera is None else CAMERAS[args.camera]
    out = Path(args.out)
    scene = load_scene(scene_file)
    ik = parse_ik(getattr(args, "ik", None))
    debug = bool(getattr(args, "debug", False))
    session = make_session(scene, camera, npcs, spawn=parse_spawn(getattr(args, "spawn", None)))
    if ik is not None:
        session.animation.set_method(session.player.row, ik)
    if debug:
        session.animation.debug = True
    images: list[np.ndarray] = []
    with HeadlessRenderer(size, samples, q.settings) as hr:
        from ..render.scene_render import SceneRender
        from ..render.skinned import CharacterRenderer

        scene_render = SceneRender.upload(hr.renderer, scene)
        chars = CharacterRenderer(hr.renderer, skinning=getattr(args, "skinning", None) or "lbs")
        for f in frames:
            while session.steps < f:
                session.step(inputs.state(session.steps))
            images.append(render_session_frame(hr, scene_render, session, chars, debug=debug))
    w, h = size
    if args.strip and len(images) > 1:
        written = [save_png(strip_image(images), out)]
    else:
        written = [save_png(img, p) for img, p in zip(images, frame_paths(out, frames))]
    views = ", ".join(f"{f}" for f in frames)
    print(f"ran {session.steps} steps of {path.name}; rendered frame(s) {views} at {w}x{h}; wrote "
          + ", ".join(str(p) for p in written))
    return 0
