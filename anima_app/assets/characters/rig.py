"""Proportions -> the 49-bone humanoid skeleton in its rest (A-) pose.

Conventions: +Y up, the character faces +Z, its left is +X, metres. The feet stand on
y = 0 in the rest pose and the root (Hips) sits at the centre of gravity. Every joint's
rest rotation is the identity, so a joint's local axes are the model axes at rest and a
clip's rotations read as rotations about the model's X (lateral), Y (up) and Z (forward)
axes. The arms hang in an A-pose, ``a_pose_deg`` below horizontal.

``build_rig(p)`` returns a ``Rig``: the ``Skeleton`` plus what the mesh, the weights and the
clips need to know about the body (joint positions, bone segment ends, foot landmarks,
hand frames).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...anim.humanoid import FINGERS, HUMANOID_BONES, PHALANGES, SIDES
from ...anim.skeleton import Skeleton

SIDE_SIGN = {"Left": 1.0, "Right": -1.0}


@dataclass(frozen=True)
class Proportions:
    """A body's measurements (metres, degrees). Defaults: a 1.80 m man.

    Heights are fractions of ``height`` (the top of the skull, without a hat), so a
    shorter character keeps a human build; widths and girths are absolute.
    """

    height: float = 1.80
    # heights (fractions of height)
    ankle: float = 0.047
    knee: float = 0.280
    hip_joint: float = 0.510
    hips: float = 0.545  # root, the centre of gravity
    spine: float = 0.600
    chest: float = 0.665
    upper_chest: float = 0.735
    shoulder: float = 0.800  # the shoulder (upper-arm) joints
    neck: float = 0.832
    head: float = 0.880
    chin: float = 0.868
    eyes: float = 0.936
    # widths / lengths (metres)
    hip_half_width: float = 0.092  # hip joints from the midline
    shoulder_half_width: float = 0.180  # upper-arm joints from the midline
    clavicle_start: float = 0.028
    upper_arm: float = 0.290
    lower_arm: float = 0.255
    hand: float = 0.088  # wrist to the middle knuckle
    finger: float = 0.085  # middle finger, knuckle to tip
    foot_back: float = 0.062  # heel behind the ankle
    foot_ball: float = 0.135  # ball (toes joint) ahead of the ankle
    foot_tip: float = 0.215  # toe tip ahead of the ankle
    foot_half_width: float = 0.048
    toes_height: float = 0.030  # toes joint above the sole
    a_pose_deg: float = 42.0
    # girths (half widths / depths in metres)
    waist: tuple[float, float] = (0.150, 0.105)
    pelvis: tuple[float, float] = (0.170, 0.115)
    chest_size: tuple[float, float] = (0.175, 0.118)
    shoulders: tuple[float, float] = (0.190, 0.100)
    neck_radius: float = 0.055
    head_size: tuple[float, float, float] = (0.078, 0.118, 0.098)  # half width, half height, half depth
    thigh: float = 0.080
    knee_r: float = 0.056
    calf: float = 0.056
    ankle_r: float = 0.040
    upper_arm_r: float = 0.048
    elbow_r: float = 0.040
    forearm_r: float = 0.040
    wrist_r: float = 0.030
    belly: float = 0.0  # extra forward bulge of the waist (m)
    stoop_deg: float = 0.0  # forward curve of the upper spine (old age)
    head_forward: float = 0.0  # the head carried ahead of the neck (m)


@dataclass(frozen=True, eq=False)
class Rig:
    """A built skeleton and the body landmarks derived from the proportions."""

    props: Proportions
    skeleton: Skeleton
    positions: np.ndarray  # (J, 3) model-space joint positions at rest
    seg_end: np.ndarray  # (J, 3) end of each bone's segment (for weights): child or tip
    landmarks: dict = field(default_factory=dict)

    def p(self, name: str) -> np.ndarray:
        return self.positions[self.skeleton.index(name)]

    def i(self, name: str) -> int:
        return self.skeleton.index(name)


def arm_frame(side: str, a_pose_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rest arm's axes: ``a`` along the arm (out and down), ``t`` toward the thumb
    (forward, +Z), ``n`` the palm normal (down and in)."""
    s = SIDE_SIGN[side]
    ang = np.radians(a_pose_deg)
    a = np.array([s * np.cos(ang), -np.sin(ang), 0.0])
    t = np.array([0.0, 0.0, 1.0])
    n = np.array([-s * np.sin(ang), -np.cos(ang), 0.0])
    return a, t, n


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def build_rig(p: Proportions) -> Rig:
    H = p.height
    pos: dict[str, np.ndarray] = {}
    pos["Hips"] = np.array([0.0, p.hips * H, 0.0])
    pos["Spine"] = np.array([0.0, p.spine * H, -0.005])
    pos["Chest"] = np.array([0.0, p.chest * H, -0.010])
    pos["UpperChest"] = np.array([0.0, p.upper_chest * H, -0.012])
    pos["Neck"] = np.array([0.0, p.neck * H, -0.010])
    pos["Head"] = np.array([0.0, p.head * H, 0.0])
    hs = p.head_size
    for s in SIDES:
        x = SIDE_SIGN[s]
        pos[f"{s}Eye"] = np.array([x * 0.36 * hs[0], p.eyes * H, 0.012 + 0.78 * hs[2]])
    pos["Jaw"] = np.array([0.0, p.head * H + 0.2 * hs[1], 0.15 * hs[2]])
    # the upper spine curves forward (stoop), around the Chest joint; the head stays upright
    if p.stoop_deg:
        pivot = pos["Spine"].copy()
        step = np.radians(p.stoop_deg) / 3.0
        chain = ["Chest", "UpperChest", "Neck", "Head", "Jaw", "LeftEye", "RightEye"]
        # progressive bend: each joint above turns a little more
        for k, nm in enumerate(chain):
            lvl = min(k + 1, 3)
            R = _rot_x(step * lvl)  # +X rotation tips +Y toward +Z (forward)
            pos[nm] = pivot + R @ (pos[nm] - pivot)
        fwd = p.head_forward
        for nm in ("Head", "Jaw", "LeftEye", "RightEye"):
            pos[nm] = pos[nm] + np.array([0.0, 0.0, fwd])
    uc = pos["UpperChest"]
    for s in SIDES:
        x = SIDE_SIGN[s]
        pos[f"{s}UpperLeg"] = np.array([x * p.hip_half_width, p.hip_joint * H, 0.0])
        pos[f"{s}LowerLeg"] = np.array([x * (p.hip_half_width + 0.002), p.knee * H, 0.006])
        pos[f"{s}Foot"] = np.array([x * (p.hip_half_width + 0.004), p.ankle * H, 0.0])
        pos[f"{s}Toes"] = np.array([x * (p.hip_half_width + 0.010), p.toes_height, p.foot_ball])
        sh_y = p.shoulder * H + (uc[1] - p.upper_chest * H)
        sh_z = uc[2] + 0.005
        pos[f"{s}Shoulder"] = np.array([x * p.clavicle_start, sh_y + 0.012, sh_z + 0.02])
        pos[f"{s}UpperArm"] = np.array([x * p.shoulder_half_width, sh_y, sh_z])
        a, t, n = arm_frame(s, p.a_pose_deg)
        pos[f"{s}LowerArm"] = pos[f"{s}UpperArm"] + a * p.upper_arm
        pos[f"{s}Hand"] = pos[f"{s}LowerArm"] + a * p.lower_arm
        wrist = pos[f"{s}Hand"]
        knuckle = wrist + a * p.hand
        f = p.finger
        spec = {
            # base offset from the wrist (along a, t, n) and phalanx lengths
            "Thumb": ((0.020, 0.022, 0.014), (0.040, 0.032, 0.027)),
            "Index": ((p.hand - 0.004, 0.024, 0.0), (0.43 * f, 0.27 * f, 0.22 * f)),
            "Middle": ((p.hand, 0.0, 0.0), (0.46 * f, 0.29 * f, 0.25 * f)),
            "Little": ((p.hand - 0.010, -0.024, 0.0), (0.36 * f, 0.23 * f, 0.20 * f)),
        }
        del knuckle
        for fname in FINGERS:
            (oa, ot, on), lens = spec[fname]
            base = wrist + a * oa + t * ot + n * on
            if fname == "Thumb":
                d = a * 0.78 + t * 0.52 + n * 0.34
            elif fname == "Little":
                d = a - t * 0.10
            elif fname == "Index":
                d = a + t * 0.04
            else:
                d = a.copy()
            d = d / np.linalg.norm(d)
            q = base
            for ph, ln in zip(PHALANGES, lens):
                pos[f"{s}{fname}{ph}"] = q
                q = q + d * ln
            pos[f"{s}{fname}Tip"] = q
    names = [n for n, _ in HUMANOID_BONES]
    parents_by = dict(HUMANOID_BONES)
    idx = {n: i for i, n in enumerate(names)}
    parents = np.array([-1 if parents_by[n] is None else idx[parents_by[n]] for n in names], dtype=np.int32)
    P = np.array([pos[n] for n in names])
    local_t = P.copy()
    local_t[parents >= 0] = P[parents >= 0] - P[parents[parents >= 0]]
    J = len(names)
    sk = Skeleton(
        names=tuple(names),
        parents=parents,
        rest_translations=local_t,
        rest_rotations=np.tile([0.0, 0.0, 0.0, 1.0], (J, 1)),
        rest_scales=np.ones((J, 3)),
    )
    # segment ends: the child the bone points at, or a tip for leaves
    main_child = {
        "Hips": "Spine", "Spine": "Chest", "Chest": "UpperChest", "UpperChest": "Neck",
        "Neck": "Head",
    }
    for s in SIDES:
        main_child.update({
            f"{s}UpperLeg": f"{s}LowerLeg", f"{s}LowerLeg": f"{s}Foot", f"{s}Foot": f"{s}Toes",
            f"{s}Shoulder": f"{s}UpperArm", f"{s}UpperArm": f"{s}LowerArm", f"{s}LowerArm": f"{s}Hand",
        })
        for fname in FINGERS:
            main_child[f"{s}{fname}Proximal"] = f"{s}{fname}Intermediate"
            main_child[f"{s}{fname}Intermediate"] = f"{s}{fname}Distal"
    seg_end = P.copy()
    for n, i in idx.items():
        if n in main_child:
            seg_end[i] = pos[main_child[n]]
    seg_end[idx["Head"]] = pos["Head"] + np.array([0.0, 1.6 * hs[1], 0.0])
    seg_end[idx["Jaw"]] = np.array([0.0, p.chin * H - 0.02, pos["Jaw"][2] + 0.75 * hs[2]])
    for s in SIDES:
        x = SIDE_SIGN[s]
        a, t, n = arm_frame(s, p.a_pose_deg)
        seg_end[idx[f"{s}Hand"]] = pos[f"{s}Hand"] + a * p.hand
        seg_end[idx[f"{s}Eye"]] = pos[f"{s}Eye"] + np.array([0.0, 0.0, 0.02])
        seg_end[idx[f"{s}Toes"]] = np.array([pos[f"{s}Toes"][0], p.toes_height, p.foot_tip])
        for fname in FINGERS:
            seg_end[idx[f"{s}{fname}Distal"]] = pos[f"{s}{fname}Tip"]
        del x
    landmarks: dict = {}
    for s in SIDES:
        ank = pos[f"{s}Foot"]
        landmarks[f"{s}Heel"] = np.array([ank[0], 0.0, -p.foot_back])
        landmarks[f"{s}Ball"] = pos[f"{s}Toes"].copy()
        landmarks[f"{s}ToeTip"] = np.array([pos[f"{s}Toes"][0], 0.0, p.foot_tip])
        for fname in FINGERS:
            landmarks[f"{s}{fname}Tip"] = pos[f"{s}{fname}Tip"]
    landmarks["HeadTop"] = np.array([0.0, H, pos["Head"][2]])
    return Rig(props=p, skeleton=sk, positions=P, seg_end=seg_end, landmarks=landmarks)
