"""The revolver: a rigid part on a Hand bone, modelled in the rest hand's frame.

The barrel lies along the hand (wrist to knuckles, axis ``a``), above the fist on the
thumb side (``t``); the grip runs down through the closed fingers. In the Aim clips the
hand is turned so that the barrel points along the character's +Z.
"""

from __future__ import annotations

import numpy as np

from .chains import blob
from .look import Palette
from .mesh import Block, box, loft
from .rig import Rig, arm_frame

BARREL_T = 0.047  # barrel axis: toward the thumb side of the wrist
BARREL_N = 0.022  # and toward the palm side, over the closed fingers


def barrel_axis(rig: Rig, side: str) -> tuple[np.ndarray, np.ndarray]:
    """The rest pose's barrel line: a point on it (the muzzle) and its direction."""
    a, t, n = arm_frame(side, rig.props.a_pose_deg)
    w = rig.p(f"{side}Hand")
    muzzle = w + a * 0.262 + t * BARREL_T + n * BARREL_N
    return muzzle, a


def revolver(rig: Rig, side: str, pal: Palette) -> list[Block]:
    a, t, n = arm_frame(side, rig.props.a_pose_deg)
    W = rig.p(f"{side}Hand")
    bone = f"{side}Hand"
    ax = W + t * BARREL_T + n * BARREL_N

    def along(s0, s1, r, segs, part):
        C = np.array([ax + a * s0, ax + a * s1])
        u = np.tile(t, (2, 1))
        v = np.tile(np.cross(a, t), (2, 1))
        return loft(part, C, u, v, blob(segs, r, r, r, r), pal.metal, rigid=bone, cap_start=0.0, cap_end=0.0)

    blocks = [
        along(0.112, 0.262, 0.0070, 6, f"barrel_{side[0]}"),
        along(0.072, 0.112, 0.0160, 8, f"cylinder_{side[0]}"),
    ]
    frame_axes = _right_handed(np.array([t, n, a]))
    blocks.append(box(f"gunframe_{side[0]}", W + a * 0.084 + t * (BARREL_T - 0.012) + n * BARREL_N,
                      frame_axes, [0.012, 0.0075, 0.036], pal.metal, rigid=bone))
    blocks.append(box(f"hammer_{side[0]}", W + a * 0.052 + t * (BARREL_T + 0.010) + n * BARREL_N,
                      frame_axes, [0.006, 0.004, 0.007], pal.metal, rigid=bone))
    g = -t - a * 0.28
    g /= np.linalg.norm(g)
    grip_axes = _right_handed(np.array([np.cross(n, g), n, g]))
    centre = W + a * 0.080 + t * (BARREL_T - 0.058) + n * BARREL_N
    blocks.append(box(f"grip_{side[0]}", centre, grip_axes, [0.0135, 0.0105, 0.044], pal.grip, rigid=bone))
    blocks.append(box(f"guard_{side[0]}", W + a * 0.104 + t * (BARREL_T - 0.027) + n * BARREL_N,
                      frame_axes, [0.0025, 0.0035, 0.013], pal.metal, rigid=bone))
    return blocks


def _right_handed(axes: np.ndarray) -> np.ndarray:
    A = np.asarray(axes, dtype=np.float64)
    A = A / np.linalg.norm(A, axis=1, keepdims=True)
    if np.linalg.det(A) < 0:
        A = A.copy()
        A[0] = -A[0]
    return A
