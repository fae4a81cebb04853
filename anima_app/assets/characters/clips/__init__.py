"""The characters' clips, generated from each character's proportions and gait.

``make_clips(rig, spec)`` returns, in this order: StandingStill, Idle, Walk, Run,
WalkBackward, StrafeLeft, StrafeRight, AimRight, AimLeft, Jump, Fall.
"""

from __future__ import annotations

from ....anim.clip import Clip
from ..look import CharacterSpec
from ..rig import Rig
from .aim import aim_left, aim_right
from .air import fall, jump
from .locomotion import make_locomotion
from .standing import idle, standing_still

LOCOMOTION = ("Walk", "Run", "WalkBackward", "StrafeLeft", "StrafeRight")
CLIP_NAMES = ("StandingStill", "Idle") + LOCOMOTION + ("AimRight", "AimLeft", "Jump", "Fall")


def make_clips(rig: Rig, spec: CharacterSpec, results: dict | None = None) -> list[Clip]:
    """All clips of a character. ``results``, if given, receives the locomotion solves
    (foot tracks, hips drop) by clip name, for measurements."""
    clips = [standing_still(rig, spec), idle(rig, spec)]
    for name in LOCOMOTION:
        r = make_locomotion(rig, spec, name)
        if results is not None:
            results[name] = r
        clips.append(r.clip)
    clips += [aim_right(rig, spec), aim_left(rig, spec), jump(rig, spec), fall(rig, spec)]
    return clips


__all__ = ["make_clips", "CLIP_NAMES", "LOCOMOTION"]
