"""Standing clips: StandingStill (a held neutral stance, FK) and Idle (IK + FK: breathing,
a slow weight shift from foot to foot with the feet planted by IK, and an occasional
look to the side led by the eyes). ``stance`` is also the base pose of the Aim clips."""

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
    qaxis,
    qmul,
    qx,
    qy,
    qz,
    set_arm_swing,
    set_fingers,
    smootherstep,
    solve_leg,
    stabilise_head,
)

TWO_PI = 2.0 * np.pi
STILL_FRAMES = 21
IDLE_FRAMES = 251
STAND_FPS = 30.0


def stance(pb: PoseBuilder, spec: CharacterSpec, *, shift=0.0, roll=0.0, yaw=0.0, drop=0.0, breath=0.0,
           arm_sway=0.0, look_yaw=0.0, look_pitch=0.0) -> dict:
    """A relaxed standing pose on F frames; the arguments (scalars or (F,) arrays) animate
    it: hips ``shift`` sideways (m) with ``roll``/``yaw``, ``breath`` 0..1, a look."""
    rig = pb.rig
    g = spec.gait
    H = spec.proportions.height / 1.80
    F = pb.F
    st = g.stiffness
    legs = {s: LegRig(rig, s) for s in ("Left", "Right")}
    width = (0.23 + 0.03 * st) * H
    lean = np.radians(1.5 + 0.8 * g.lean_deg)
    base_drop = 0.003 + 0.25 * g.crouch
    hips = rig.p("Hips")
    pb.hips_t = np.broadcast_to(hips, (F, 3)).copy()
    pb.hips_t[:, 0] += shift
    pb.hips_t[:, 1] -= base_drop + np.asarray(drop, dtype=np.float64)
    pb.set("Hips", qmul(qy(np.broadcast_to(yaw, (F,))), qx(np.broadcast_to(0.4 * lean, (F,))),
                        qz(np.broadcast_to(roll, (F,)))))
    feet = {}
    for s, leg in legs.items():
        toe_out = np.radians(g.toe_out_deg + 4.0) * leg.sign
        ank = np.array([leg.sign * 0.5 * width, leg.ankle[1], leg.ankle[2] + (0.03 if s == "Right" else -0.01)])
        rot = foot_rotation(np.full(F, toe_out), np.zeros(F))
        toes = np.tile([0.0, 0.0, 0.0, 1.0], (F, 1))
        pole = np.array([np.sin(toe_out) + leg.sign * 0.20, 0.0, np.cos(toe_out)])
        solve_leg(pb, leg, np.broadcast_to(ank, (F, 3)), rot, toes, pole)
        feet[s] = ank
    b = np.asarray(breath, dtype=np.float64)
    for name, share in (("Spine", 0.30), ("Chest", 0.35), ("UpperChest", 0.35)):
        pb.set(name, qmul(qy(-np.broadcast_to(yaw, (F,)) * share * 0.8),
                          qx(np.broadcast_to(0.6 * lean * share * 3 - np.radians(1.4) * b * share * 3, (F,))),
                          qz(-np.broadcast_to(roll, (F,)) * share * 1.1)))
    for s in ("Left", "Right"):
        arm = ArmRig(rig, s)
        guns = g.guns
        flex = np.radians(4.0 + (6.0 if guns else 0.0)) + np.radians(1.2) * np.asarray(arm_sway)
        abd = np.radians(7.0 + (6.0 if guns else 0.0)) + np.radians(0.8) * b
        elbow = np.radians(12.0 + 10.0 * st + (10.0 if guns else 0.0))
        set_arm_swing(pb, arm, flex, abd, elbow, twist=np.radians(12.0 if not guns else -5.0),
                      wrist_flex=np.radians(4.0 if not guns else -8.0),
                      wrist_dev=np.radians(6.0 if guns else 0.0), clav_up=np.radians(1.2) * b)
        set_fingers(pb, s, GRIP if guns else RELAXED)
    stabilise_head(pb, yaw=look_yaw, pitch=look_pitch + np.radians(2.0 * st), keep=0.10)
    return feet


def standing_still(rig: Rig, spec: CharacterSpec):
    pb = PoseBuilder(rig, STILL_FRAMES)
    stance(pb, spec)
    return bake("StandingStill", pb, STAND_FPS, cyclic=True, nominal_speed=0.0,
                extras={"technique": "FK"})


def idle(rig: Rig, spec: CharacterSpec):
    F = IDLE_FRAMES
    ph = np.arange(F) / (F - 1)
    pb = PoseBuilder(rig, F)
    g = spec.gait
    amp = 1.0 - 0.4 * g.stiffness
    # weight shift: once per cycle, from the left foot to the right and back
    shift = 0.024 * amp * np.sin(TWO_PI * ph)
    roll = np.radians(2.2) * amp * np.sin(TWO_PI * ph - 0.2)
    yaw = np.radians(2.0) * amp * np.sin(TWO_PI * ph + 0.6)
    drop = 0.004 * (1 - np.cos(2 * TWO_PI * ph))
    # breathing: two slow breaths per cycle, the in-breath shorter than the out-breath
    bp = np.mod(2.0 * ph, 1.0)
    breath = np.where(bp < 0.42, smootherstep(bp / 0.42), 1.0 - smootherstep((bp - 0.42) / 0.58))
    # a look to the left and back, eyes leading
    up = smootherstep((ph - 0.36) / 0.07)
    down = smootherstep((ph - 0.63) / 0.09)
    look = up * (1.0 - down)
    look_yaw = np.radians(30.0) * look * amp
    look_pitch = np.radians(-3.0) * look
    sway = np.sin(TWO_PI * ph + 1.2)
    stance(pb, spec, shift=shift, roll=roll, yaw=yaw, drop=drop, breath=breath, arm_sway=sway,
           look_yaw=look_yaw, look_pitch=look_pitch)
    eye_up = smootherstep((ph - 0.345) / 0.035) * (1.0 - smootherstep((ph - 0.62) / 0.04))
    eyes = np.radians(12.0) * eye_up - np.radians(8.0) * look * eye_up * 0.5
    for s in ("Left", "Right"):
        pb.set(f"{s}Eye", qaxis([0.0, 1.0, 0.0], eyes))
    return bake("Idle", pb, STAND_FPS, cyclic=True, nominal_speed=0.0, extras={"technique": "IK + FK"})
