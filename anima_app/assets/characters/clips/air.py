"""Jump and Fall: airborne poses, keyed as a few poses eased into each other.

Jump (one-shot, 0.5 s): the launch (legs extended, toes pointed, arms swung up), the tuck
at the top (knees drawn up), and reaching down for the landing. Fall (cyclic): legs
apart and a little bent, arms out, circling slowly for balance. Neither carries foot IK
curves: the feet are off the ground.
"""

from __future__ import annotations

import numpy as np

from ..look import CharacterSpec
from ..rig import Rig
from .keys import bake
from .kit import (
    GRIP,
    RELAXED,
    ArmRig,
    LegRig,
    PoseBuilder,
    foot_rotation,
    qx,
    set_arm_swing,
    set_fingers,
    smootherstep,
    solve_leg,
    stabilise_head,
)

JUMP_FRAMES = 31
JUMP_FPS = 60.0
FALL_FRAMES = 41
FALL_FPS = 30.0
TWO_PI = 2.0 * np.pi


def _keys(ph, poses):
    """Ease between pose rows at key phases: poses = [(phase, values...)]."""
    P = np.array(poses, dtype=np.float64)
    out = np.zeros((ph.size, P.shape[1] - 1))
    for k in range(P.shape[0] - 1):
        a, b = P[k, 0], P[k + 1, 0]
        m = (ph >= a) & (ph <= b)
        s = smootherstep((ph[m] - a) / (b - a))
        out[m] = P[k, 1:] * (1 - s[:, None]) + P[k + 1, 1:] * s[:, None]
    return out


def _airborne(pb: PoseBuilder, spec: CharacterSpec, V: np.ndarray):
    """V columns: ankle drop (fraction of leg), ankle fwd L, ankle fwd R, foot pitch (deg),
    hip pitch (deg), arm flex, arm abduction, elbow (deg), spine pitch (deg), knee out."""
    rig = pb.rig
    F = pb.F
    legs = {s: LegRig(rig, s) for s in ("Left", "Right")}
    pb.hips_t = np.broadcast_to(rig.p("Hips"), (F, 3)).copy()
    pb.set("Hips", qx(np.radians(V[:, 4])))
    for s, leg in legs.items():
        Hh = pb.hips_t + np.array([leg.hip_offset[0], leg.hip_offset[1], 0.0])
        fwd = V[:, 1] if s == "Left" else V[:, 2]
        drop = V[:, 0] * (leg.L1 + leg.L2)
        ank = Hh + np.stack((np.full(F, leg.sign * 0.025), -drop, fwd), axis=1)
        rot = foot_rotation(np.full(F, np.radians(5.0) * leg.sign), np.radians(V[:, 3]))
        toes = qx(np.radians(-0.3 * V[:, 3]))
        pole = np.stack((np.full(F, leg.sign * V[:, 9]), np.zeros(F), np.ones(F)), axis=1)
        solve_leg(pb, leg, ank, rot, toes, pole)
    for name, share in (("Spine", 0.4), ("Chest", 0.3), ("UpperChest", 0.3)):
        pb.set(name, qx(np.radians(V[:, 8]) * share))
    for s in ("Left", "Right"):
        arm = ArmRig(rig, s)
        set_arm_swing(pb, arm, np.radians(V[:, 5]), np.radians(V[:, 6]), np.radians(V[:, 7]),
                      twist=np.radians(10.0), clav_up=np.radians(0.15 * V[:, 6]))
        set_fingers(pb, s, GRIP if spec.gait.guns else RELAXED)
    stabilise_head(pb, pitch=np.radians(4.0), keep=0.2)


def jump(rig: Rig, spec: CharacterSpec):
    F = JUMP_FRAMES
    ph = np.arange(F) / (F - 1)
    pb = PoseBuilder(rig, F)
    V = _keys(ph, [
        #  ph  drop  fwdL   fwdR  pitch hipP flex  abd  elbow spine kneeOut
        (0.0, 0.975, 0.02, -0.06, -38.0, 4.0, 55.0, 14.0, 35.0, -4.0, 0.1),
        (0.5, 0.66, 0.16, 0.10, -18.0, 10.0, 38.0, 30.0, 55.0, 6.0, 0.25),
        (1.0, 0.86, 0.12, 0.04, 2.0, 6.0, 22.0, 40.0, 30.0, 4.0, 0.2),
    ])
    _airborne(pb, spec, V)
    return bake("Jump", pb, JUMP_FPS, cyclic=False, nominal_speed=0.0, hold_ends=True,
                extras={"technique": "IK + FK", "pose_keys": [0.0, 0.25, 0.5]})


def fall(rig: Rig, spec: CharacterSpec):
    F = FALL_FRAMES
    ph = np.arange(F) / (F - 1)
    pb = PoseBuilder(rig, F)
    c, s = np.cos(TWO_PI * ph), np.sin(TWO_PI * ph)
    V = np.stack((
        0.88 + 0.02 * s,  # ankle drop
        0.12 + 0.04 * c,  # left foot ahead
        -0.04 - 0.04 * c,  # right foot behind
        np.full(F, -6.0),
        np.full(F, 6.0),
        20.0 + 10.0 * s,  # arms forward
        52.0 + 8.0 * c,  # arms out
        32.0 + 6.0 * s,
        np.full(F, 5.0),
        np.full(F, 0.22),
    ), axis=1)
    _airborne(pb, spec, V)
    return bake("Fall", pb, FALL_FPS, cyclic=True, nominal_speed=0.0, extras={"technique": "IK + FK"})

