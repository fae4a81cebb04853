"""``anima shot``: render a screenshot of the scene headless (EGL; no display needed).

    anima shot --view platforms --size 1280x720 --out platforms.png
    anima shot --scene scenes/test_scene.json --eye 12,6,14 --look-at 0,0.5,0 --fov 50 --out shot.png

The camera is a preset of the scene file (``--view NAME``) or given by ``--eye`` and
``--look-at``; either may be combined (``--view stairs --fov 40``). Without both, the
``overview`` preset (or the scene's first one) is used.

The command is built from reusable pieces, so later options (characters, clips, input
scripts, debug drawing) only add to it: :func:`add_camera_options` /
:func:`add_output_options` declare the options, :func:`shot_request` validates them into a
:class:`ShotRequest`, and :func:`render_view_to_png` renders one ``FrameView`` to a PNG.
"""

from __future__ import annotations

import argparse
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import AnimaError
from ..render.context import MAX_TARGET_SIZE
from ..render.frame import FrameView
from ..render.offscreen import HeadlessRenderer, save_png
from ..render.renderer import RenderSettings
from ..render.scene_render import CameraSpec, SceneRender
from ..resources import scene_path

DEFAULT_SCENE = "scenes/test_scene.json"
DEFAULT_VIEW = "overview"
MAX_SAMPLES = 16


def parse_vec3(text: str, option: str) -> np.ndarray:
    """``"X,Y,Z"`` -> (3,) float64; a clear error naming the option otherwise."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        v = np.array([float(p) for p in parts], dtype=np.float64)
    except ValueError:
        v = None
    if v is None or v.shape != (3,) or not np.all(np.isfinite(v)):
        raise AnimaError(f"{option}: expected three finite numbers X,Y,Z (e.g. 4,2.5,-3), got {text!r}")
    return v


def parse_size(text: str, option: str = "--size") -> tuple[int, int]:
    """``"WxH"`` -> (W, H), each 1..MAX_TARGET_SIZE."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(text))
    if not m:
        raise AnimaError(f"{option}: expected WIDTHxHEIGHT in pixels (e.g. 1280x720), got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (1 <= w <= MAX_TARGET_SIZE and 1 <= h <= MAX_TARGET_SIZE):
        raise AnimaError(f"{option}: {w}x{h} is out of range; each side must be 1..{MAX_TARGET_SIZE} pixels")
    return w, h


def parse_fov(value: float | str | None, option: str = "--fov") -> float | None:
    if value is None:
        return None
    try:
        fov = float(value)
    except ValueError:
        raise AnimaError(f"{option}: expected a number of degrees, got {value!r}") from None
    if not (math.isfinite(fov) and 1.0 <= fov <= 170.0):
        raise AnimaError(f"{option}: the vertical field of view must be 1..170 degrees, got {value}")
    return fov


def parse_samples(value: int | str) -> int:
    try:
        n = int(value)
    except ValueError:
        raise AnimaError(f"--samples: expected an integer, got {value!r}") from None
    if not 0 <= n <= MAX_SAMPLES:
        raise AnimaError(f"--samples: MSAA samples must be 0..{MAX_SAMPLES} (0 or 1: none), got {n}")
    return n


# argparse takes "-6,1.2,-11" for an option (it only knows plain negative numbers); let
# the parsers of commands with vector options accept such values after --eye / --look-at.
_NEGATIVE_VALUE = re.compile(r"^-\d+$|^-\d*\.\d+$|^-[\d.]+(?:[eE][-+]?\d+)?(?:,[-+\d.eE]*)+$")


def accept_negative_vectors(parser: argparse.ArgumentParser) -> None:
    """Let ``--eye -6,1.2,-11`` parse (not only ``--eye=-6,1.2,-11``)."""
    parser._negative_number_matcher = _NEGATIVE_VALUE  # argparse's own hook for this


def add_camera_options(parser: argparse.ArgumentParser) -> None:
    accept_negative_vectors(parser)
    g = parser.add_argument_group("camera")
    g.add_argument("--view", metavar="NAME", help="a camera preset of the scene file (default: overview)")
    g.add_argument("--eye", metavar="X,Y,Z", help="camera position (world, metres)")
    g.add_argument("--look-at", dest="look_at", metavar="X,Y,Z", help="point the camera looks at")
    g.add_argument("--fov", metavar="DEG", help="vertical field of view, degrees (default: preset's or 60)")


def add_output_options(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("output")
    g.add_argument("--size", default="1280x720", metavar="WxH", help="image size (default 1280x720)")
    from ..render.quality import SHOT_DEFAULT, add_quality_argument

    add_quality_argument(g, SHOT_DEFAULT)
    g.add_argument("--out", default="shot.png", metavar="PNG", help="output file (default shot.png)")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", default=DEFAULT_SCENE, help=f"scene file (default {DEFAULT_SCENE})")
    add_camera_options(parser)
    add_output_options(parser)
    from .shot_character import add_character_options
    from .shot_script import add_script_options

    add_character_options(parser)
    add_script_options(parser)


@dataclass(frozen=True)
class ShotRequest:
    """A validated ``anima shot`` invocation (before the scene is loaded)."""

    scene: Path
    view: str | None
    eye: np.ndarray | None
    look_at: np.ndarray | None
    fov: float | None
    size: tuple[int, int]
    samples: int
    out: Path
    settings: RenderSettings | None = None   # the quality preset's

    def camera_spec(self, scene: SceneRender) -> CameraSpec:
        """The camera: the preset (if any) overridden by --eye / --look-at / --fov."""
        base: CameraSpec | None = None
        if self.view is not None:
            base = scene.preset(self.view)
        elif self.eye is None or self.look_at is None:
            if not scene.cameras:
                raise AnimaError("the scene has no camera presets: give --eye and --look-at")
            base = scene.cameras.get(DEFAULT_VIEW) or next(iter(scene.cameras.values()))
        eye = self.eye if self.eye is not None else base.eye
        look_at = self.look_at if self.look_at is not None else base.look_at
        fov = self.fov if self.fov is not None else (base.fov_deg if base is not None else 60.0)
        if np.linalg.norm(look_at - eye) < 1e-6:
            raise AnimaError(f"--eye and --look-at must differ (both are {eye.tolist()})")
        return CameraSpec(eye, look_at, fov)


def resolve_scene(name: str) -> Path:
    """A scene file given on the command line: as given, or inside the app's scenes/."""
    try:
        path = Path(scene_path(name))
    except FileNotFoundError:
        path = Path(name)
    if not path.is_file():
        raise AnimaError(f"scene file not found: {name}")
    return path


def shot_request(args: argparse.Namespace) -> ShotRequest:
    """Validate the options; every problem is an AnimaError naming the option."""
    eye = parse_vec3(args.eye, "--eye") if args.eye is not None else None
    look = parse_vec3(args.look_at, "--look-at") if args.look_at is not None else None
    fov = parse_fov(args.fov)
    size = parse_size(args.size)
    from ..render.quality import resolve_quality

    q, samples = resolve_quality(args)
    return ShotRequest(scene=resolve_scene(args.scene), view=args.view, eye=eye, look_at=look, fov=fov,
                       size=size, samples=samples, out=Path(args.out), settings=q.settings)


def load_scene_render(hr: HeadlessRenderer, path: Path) -> SceneRender:
    from ..scene import load_scene

    return SceneRender.upload(hr.renderer, load_scene(path))


def render_view_to_png(hr: HeadlessRenderer, view: FrameView, out: str | Path) -> Path:
    """Render one FrameView with ``hr`` and write it as a PNG: the reusable core of a shot."""
    return save_png(hr.render(view), out)


# options that belong to one way of shooting: given to another they would be ignored
_SCRIPT_ONLY = (("frames", "--frames"), ("camera", "--camera"), ("strip", "--strip"), ("npcs", "--npcs"),
                ("spawn", "--spawn"), ("ik", "--ik"), ("debug", "--debug"))
_CHARACTER_ONLY = (("clip", "--clip"), ("time", "--time"), ("turntable", "--turntable"))


def _check_mode_options(args: argparse.Namespace) -> None:
    """An option of ``--script`` or ``--character`` given without it is an error (it would do
    nothing), not silently ignored."""
    def given(names):
        return [flag for name, flag in names if getattr(args, name, None) not in (None, False)]

    script, character = bool(getattr(args, "script", None)), bool(getattr(args, "character", None))
    if script and character:
        raise AnimaError("anima shot: --character and --script cannot be used together")
    for needed, on, names in (("--script (a scripted game session)", script, _SCRIPT_ONLY),
                              ("--character", character, _CHARACTER_ONLY)):
        flags = given(names)
        if flags and not on:
            verb = "applies" if len(flags) == 1 else "apply"
            raise AnimaError(f"anima shot: {', '.join(flags)} {verb} only with {needed}")
    if not (script or character) and getattr(args, "skinning", None) is not None:
        raise AnimaError("anima shot: --skinning applies with --character or --script (the scene alone "
                         "has no skinned characters)")


def run(args: argparse.Namespace) -> int:
    _check_mode_options(args)
    if getattr(args, "character", None):
        from .shot_character import run_character

        return run_character(args)
    if getattr(args, "script", None):
        from .shot_script import run_script

        return run_script(args)
    req = shot_request(args)
    with HeadlessRenderer(req.size, req.samples, req.settings) as hr:
        scene = load_scene_render(hr, req.scene)
        camera = scene.camera(req.camera_spec(scene), hr.target.aspect)
        out = render_view_to_png(hr, scene.frame_view(camera), req.out)
    w, h = req.size
    print(f"wrote {out} ({w}x{h}, {hr.target.samples or 1}x MSAA)")
    return 0
