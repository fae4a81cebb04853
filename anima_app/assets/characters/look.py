"""What a character wears and how it moves: the parameters that make the four characters
differ while they come from the same generator code.

Colours are sRGB 0..1 (they are converted to linear vertex colours when the mesh is
assembled, as glTF's COLOR_0 is linear).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .rig import Proportions

RGB = tuple[float, float, float]


def hex_rgb(h: str) -> RGB:
    h = h.lstrip("#")
    return tuple(int(h[i:i + 2], 16) / 255.0 for i in (0, 2, 4))  # type: ignore[return-value]


@dataclass(frozen=True)
class Palette:
    skin: RGB = hex_rgb("#d9a27c")
    hair: RGB = hex_rgb("#4a2f1d")
    shirt: RGB = hex_rgb("#d8cfb2")
    vest: RGB = hex_rgb("#6b4428")
    trousers: RGB = hex_rgb("#3f4f66")
    boots: RGB = hex_rgb("#5a3820")
    sole: RGB = hex_rgb("#241710")
    belt: RGB = hex_rgb("#3b2416")
    buckle: RGB = hex_rgb("#c8b27a")
    star: RGB = hex_rgb("#e3b93a")
    neckerchief: RGB = hex_rgb("#a8322b")
    eyes: RGB = hex_rgb("#1c1a18")
    eye_white: RGB = hex_rgb("#ece6dc")
    lips: RGB = hex_rgb("#9c5a4a")
    metal: RGB = hex_rgb("#5f6266")
    grip: RGB = hex_rgb("#6e4a2a")
    skirt: RGB = hex_rgb("#5a4f86")
    apron: RGB = hex_rgb("#e8e2d0")


@dataclass(frozen=True)
class Hat:
    """A hat. ``kind``: "cowboy" (creased crown, curled brim), "flat" (flat crown and
    brim: a porkpie / preacher's hat), "bowler" (domed crown, short brim), "bonnet" (a
    soft hood framing the face), or "none"."""

    kind: str = "cowboy"
    color: RGB = hex_rgb("#8a6a45")
    band: RGB = hex_rgb("#3a2616")
    crown_height: float = 0.125
    crown_radius: tuple[float, float] = (0.092, 0.110)  # half width (x), half depth (z)
    brim_radius: tuple[float, float] = (0.215, 0.235)
    brim_curl: float = 0.040  # how far the sides turn up
    dent: float = 0.028  # the crease in the top
    pinch: float = 0.30  # front pinch of the crown (0..1)
    tilt_deg: float = 4.0  # worn tipped back (+) or forward (-)
    seat: float = 0.060  # how far below the top of the head the hat's brim sits


@dataclass(frozen=True)
class Outfit:
    palette: Palette = field(default_factory=Palette)
    hat: Hat = field(default_factory=Hat)
    vest: bool = True
    star: bool = False
    skirt: bool = False
    apron: bool = False
    bandana_mask: bool = False
    neckerchief: bool = True
    moustache: bool = False
    beard: bool = False
    revolvers: bool = False
    spurs: bool = False
    hair_bun: bool = False
    long_sleeves: bool = True
    boot_top: float = 0.215  # boot shaft top, as a fraction of height
    vest_long: float = 0.0  # extra length of the vest below the belt (m)
    trouser_flare: float = 1.0


@dataclass(frozen=True)
class Gait:
    """How a character walks: speeds (m/s), cycle lengths and style.

    ``walk_fps`` sets Walk's frame rate so that its 72 frames make one two-step cycle at
    the character's cadence. ``stiffness`` (0 supple .. 1 stiff) scales down joint ranges
    (the old man's shuffle); ``arm_swing`` scales the arms' swing.
    """

    walk_speed: float = 1.4
    walk_fps: float = 60.0
    run_speed: float = 3.5
    run_cycle: float = 0.70
    back_speed: float = 1.1
    back_cycle: float = 1.10
    strafe_speed: float = 1.0
    strafe_cycle: float = 0.80
    stiffness: float = 0.0
    arm_swing: float = 1.0
    lean_deg: float = 3.0  # trunk lean in the walk
    step_width: float = 0.19  # ankle to ankle, the walk's track width
    toe_out_deg: float = 6.0
    bob: float = 0.020  # the walk's vertical hip bob (half amplitude)
    crouch: float = 0.018  # how much lower than rest the hips ride in the walk
    guns: bool = False  # hands close around revolvers


@dataclass(frozen=True)
class CharacterSpec:
    name: str
    title: str
    proportions: Proportions
    outfit: Outfit
    gait: Gait
