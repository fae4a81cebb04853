"""AimRight and AimLeft: one arm raised, pointing the revolver straight ahead (+Z), with
a little breathing sway; cyclic holds of 41 frames.

The arm is solved by two-bone IK: the wrist in front of the shoulder with the elbow
slightly bent and pointing down, the hand turned so that the barrel (rigid on the hand
bone) lies along +Z with the gun upright. The rest of the body keeps the standing pose
(the animator's avatar masks decide which joints an aim layer overrides).
"""

from __future__ import annotations

import numpy as np

from ..look import CharacterSpec
from ..props import barrel_axis
from ..rig import Rig
from .keys import bake
from .kit import POINT, ArmRig, PoseBuilder, frame_rotation, qmul, qy, set_arm_ik, set_fingers
from .standing import STAND_FPS, stance

AIM_FRAMES = 41
TWO_PI = 2.0 * np.pi


def aim(rig: Rig, spec: CharacterSpec, side: str):
    F = AIM_FRAMES
    ph = np.arange(F) / (F - 1)
    pb = PoseBuilder(rig, F)
    breath = 0.5 - 0.5 * np.cos(TWO_PI * ph)
    stance(pb, spec, breath=breath, look_yaw=np.radians(4.0) * (1 if side == "Right" else -1),
           look_pitch=np.radians(-2.0))
    sg = 1.0 if side == "Left" else -1.0
    # turn the aiming shoulder a little forward
    for name, share in (("Chest", 0.4), ("UpperChest", 0.6)):
        pb.set(name, qmul(pb.get(name), qy(np.radians(-7.0) * sg * share)))
    arm = ArmRig(rig, side)
    sh = pb.joint_pos(f"{side}UpperArm")
    reach = 0.955 * (arm.L1 + arm.L2)
    # the wrist ahead of the shoulder, a little toward the midline and down
    wrist = sh + np.array([-sg * 0.05, -0.05, 0.0])
    wrist[:, 2] += np.sqrt(np.maximum(reach ** 2 - 0.05 ** 2 - 0.05 ** 2, 0.0))
    sway = 0.0035 * np.stack((np.sin(TWO_PI * ph + 0.4), np.sin(2 * TWO_PI * ph) * 0.6 + breath - 0.5,
                              np.zeros(F)), axis=1)
    wrist = wrist + sway
    # gun upright: the rest barrel direction a -> +Z, the thumb side t -> +Y (a slight cant)
    cant = np.radians(4.0) * sg
    up = np.array([np.sin(cant) * -sg, np.cos(cant), 0.0])
    wobble = np.radians(0.35) * np.sin(TWO_PI * ph + 1.1)
    fwd = np.stack((np.sin(wobble), np.full(F, 0.0), np.cos(wobble)), axis=1)
    hand_ms = frame_rotation(np.broadcast_to(fwd, (F, 3)), np.broadcast_to(up, (F, 3)),
                             arm.a, arm.t)
    pole = np.array([sg * 0.25, -1.0, -0.1])
    set_arm_ik(pb, arm, wrist, pole, hand_ms)
    if not spec.gait.guns:  # no revolver: point the finger
        set_fingers(pb, side, POINT)
    muzzle, _ = barrel_axis(rig, side)
    return bake(f"Aim{side}", pb, STAND_FPS, cyclic=True, nominal_speed=0.0,
                extras={"technique": "IK + FK", "muzzle_rest": [float(x) for x in muzzle]})


def aim_right(rig: Rig, spec: CharacterSpec):
    return aim(rig, spec, "Right")


def aim_left(rig: Rig, spec: CharacterSpec):
    return aim(rig, spec, "Left")

