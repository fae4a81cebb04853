"""Synthetic humanoid clips: a test fixture for the animator, its tests and its benchmark.

``humanoid_skeleton()`` builds the 49-bone layout of ``anim.humanoid`` in a T-pose (1.8 m,
facing +Z, left = +X). ``player_clips(skeleton)`` authors the player's clip set on it
(StandingStill, Idle, Walk, Run, WalkBackward, StrafeLeft, StrafeRight, AimRight, AimLeft,
Jump, Fall) as CUBICSPLINE keys on a uniform 30 fps grid, every joint keyed, with the float
curves IKLeftFootWeight / IKRightFootWeight on the locomotion clips, ``nominal_speed`` and
``cyclic`` set.

The locomotion clips are kinematically honest: each foot's path is authored in model space
(a stance phase sliding backward at exactly the clip's nominal speed, a swing arc) and
solved into hip/knee/ankle rotations with an analytic two-bone IK, so that a planted foot
of a clip played at its nominal speed stays still in the world (up to the spline between
keys). That makes the foot-slide measurement meaningful before the real character exists.
These are not the product's clips (issue 4 authors those); they exercise the same code.
"""

from __future__ import annotations

import numpy as np

from ..mathx import quat
from .clip import Clip, CurveTrack, Track
from .humanoid import FINGERS, HUMANOID_BONES, PHALANGES, SIDES
from .skeleton import Skeleton

FPS = 30.0
HIP_JOINT_Y = 0.98  # hip joint height in the rest pose (Hips 1.04, UpperLeg -0.06)
THIGH = 0.46
SHIN = 0.44
ANKLE_Y = HIP_JOINT_Y - THIGH - SHIN  # 0.08: ankle above the sole at rest


def _rest_offsets() -> dict[str, tuple[float, float, float]]:
    off: dict[str, tuple[float, float, float]] = {
        "Hips": (0.0, 1.04, 0.0),
        "Spine": (0.0, 0.10, 0.0),
        "Chest": (0.0, 0.12, 0.0),
        "UpperChest": (0.0, 0.12, 0.0),
        "Neck": (0.0, 0.14, 0.0),
        "Head": (0.0, 0.10, 0.0),
        "Jaw": (0.0, 0.02, 0.05),
    }
    for s, sx in (("Left", 1.0), ("Right", -1.0)):
        off[f"{s}Eye"] = (0.03 * sx, 0.08, 0.08)
        off[f"{s}UpperLeg"] = (0.09 * sx, -0.06, 0.0)
        off[f"{s}LowerLeg"] = (0.0, -THIGH, 0.0)
        off[f"{s}Foot"] = (0.0, -SHIN, 0.0)
        off[f"{s}Toes"] = (0.0, -0.06, 0.13)
        off[f"{s}Shoulder"] = (0.04 * sx, 0.10, 0.0)
        off[f"{s}UpperArm"] = (0.12 * sx, 0.0, 0.0)
        off[f"{s}LowerArm"] = (0.28 * sx, 0.0, 0.0)
        off[f"{s}Hand"] = (0.25 * sx, 0.0, 0.0)
        for fi, f in enumerate(FINGERS):
            z = 0.035 if f == "Thumb" else 0.02 - 0.02 * (fi - 1)
            for pi, p in enumerate(PHALANGES):
                off[f"{s}{f}{p}"] = (
                    (0.03 if pi else (0.03 if f == "Thumb" else 0.08)) * sx,
                    0.0,
                    z if pi == 0 else 0.0,
                )
    return off


def humanoid_skeleton() -> Skeleton:
    """The 49-bone humanoid in a T-pose, parents before children (``humanoid.BONE_NAMES``)."""
    names = [n for n, _ in HUMANOID_BONES]
    index = {n: i for i, n in enumerate(names)}
    parents = [-1 if p is None else index[p] for _, p in HUMANOID_BONES]
    off = _rest_offsets()
    J = len(names)
    return Skeleton(
        tuple(names),
        np.array(parents),
        np.array([off[n] for n in names]),
        np.tile([0.0, 0.0, 0.0, 1.0], (J, 1)),
        np.ones((J, 3)),
    )


# -- helpers ---------------------------------------------------------------------------


def _qx(a):
    return quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), a)


def _qy(a):
    return quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), a)


def _qz(a):
    return quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), a)


def _align_chain(q: np.ndarray) -> np.ndarray:
    """Flip keys so consecutive quaternions share a hemisphere (a smooth spline)."""
    q = q.copy()
    for k in range(1, q.shape[0]):  # authoring time only
        if np.dot(q[k], q[k - 1]) < 0.0:
            q[k] = -q[k]
    return q


def _tangents(values: np.ndarray, dt: float, cyclic: bool) -> np.ndarray:
    """Catmull-Rom style tangents (units per second) of keys on a uniform grid."""
    v = values
    d = np.empty_like(v)
    if v.shape[0] == 1:
        return np.zeros_like(v)
    if cyclic:  # last key equals the first: the neighbours wrap around it
        prev = np.concatenate((v[-2:-1], v[:-1]))
        nxt = np.concatenate((v[1:], v[1:2]))
        d = (nxt - prev) / (2.0 * dt)
    else:
        d[1:-1] = (v[2:] - v[:-2]) / (2.0 * dt)
        d[0] = (v[1] - v[0]) / dt
        d[-1] = (v[-1] - v[-2]) / dt
    return d


def _cubic_track(joint: int, path: str, times: np.ndarray, values: np.ndarray, cyclic: bool) -> Track:
    if path == "rotation":
        values = _align_chain(quat.normalize(values))
        if cyclic and np.dot(values[0], values[-1]) < 0.0:
            values[-1] = -values[-1]
    dt = float(times[1] - times[0]) if times.shape[0] > 1 else 1.0
    tan = _tangents(values, dt, cyclic)
    return Track(joint, path, "CUBICSPLINE", times, values, tan, tan)


def _cubic_curve(name: str, times: np.ndarray, values: np.ndarray, cyclic: bool) -> CurveTrack:
    dt = float(times[1] - times[0])
    tan = _tangents(values[:, None], dt, cyclic)[:, 0]
    return CurveTrack(name, "CUBICSPLINE", times, values, tan, tan)


def _two_bone_leg(hip: np.ndarray, foot: np.ndarray, pole: np.ndarray):
    """Model-space thigh and shin rotations putting the ankle on ``foot`` (K,3).

    The bones point down -Y at rest; the knee bends toward ``pole`` (forward). Returns
    (thigh_q, shin_q) model-space, (K,4) each.
    """
    t = foot - hip
    d = np.linalg.norm(t, axis=1, keepdims=True)
    d = np.minimum(d, (THIGH + SHIN) * 0.9999)
    tn = t / np.linalg.norm(t, axis=1, keepdims=True)
    cos_h = (THIGH**2 + d**2 - SHIN**2) / (2.0 * THIGH * d)
    ang = np.arccos(np.clip(cos_h, -1.0, 1.0))
    n = pole - np.sum(pole * tn, axis=1, keepdims=True) * tn
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    knee = hip + THIGH * (np.cos(ang) * tn + np.sin(ang) * n)
    ankle = hip + d * tn

    def frame(top, bottom):
        y = top - bottom
        y /= np.linalg.norm(y, axis=1, keepdims=True)  # bone's +Y points up toward its parent
        x = np.cross(y, n)
        x /= np.linalg.norm(x, axis=1, keepdims=True)
        z = np.cross(x, y)
        return quat.from_matrix3(np.stack((x, y, z), axis=-1))

    return frame(hip, knee), frame(knee, ankle)


class _Rig:
    """Joint indices and a pose buffer (K keys) authored in local rotations."""

    def __init__(self, skeleton: Skeleton, K: int):
        self.sk = skeleton
        self.K = K
        self.rot = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (K, skeleton.num_joints, 1))
        self.hips_t = np.tile(skeleton.rest_translations[0], (K, 1))

    def j(self, name: str) -> int:
        return self.sk.index(name)

    def set(self, name: str, q: np.ndarray) -> None:
        self.rot[:, self.j(name)] = np.broadcast_to(q, (self.K, 4))

    def mul(self, name: str, q: np.ndarray) -> None:
        i = self.j(name)
        self.rot[:, i] = quat.mul(self.rot[:, i], np.broadcast_to(q, (self.K, 4)))


def _arms_down(rig: _Rig, swing: np.ndarray, curl: np.ndarray) -> None:
    """Arms hanging with a forward/back swing (radians, per key) and a finger curl."""
    for s, sx in (("Left", 1.0), ("Right", -1.0)):
        sw = swing if s == "Left" else -swing
        rig.set(f"{s}UpperArm", quat.mul(_qx(-sw), _qz(-sx * np.radians(75.0))))
        rig.set(f"{s}LowerArm", _qy(sx * (np.radians(10.0) + 0.5 * np.abs(sw))))
        for f in FINGERS:
            for p in PHALANGES:
                rig.set(f"{s}{f}{p}", _qz(-sx * (curl + (0.1 if f == "Thumb" else 0.0))))


def _clip_from_rig(
    name: str,
    rig: _Rig,
    times: np.ndarray,
    cyclic: bool,
    nominal_speed: float,
    curves: dict[str, np.ndarray] | None = None,
) -> Clip:
    tracks = [_cubic_track(0, "translation", times, rig.hips_t, cyclic)]
    for j in range(rig.sk.num_joints):
        tracks.append(_cubic_track(j, "rotation", times, rig.rot[:, j], cyclic))
    for j in range(1, rig.sk.num_joints):  # constant translation keys, as exporters write them
        tracks.append(
            _cubic_track(j, "translation", times, np.tile(rig.sk.rest_translations[j], (rig.K, 1)), cyclic)
        )
    cv = [_cubic_curve(n, times, v, cyclic) for n, v in (curves or {}).items()]
    return Clip(name, tuple(tracks), tuple(cv), frame_rate=FPS, cyclic=cyclic, nominal_speed=nominal_speed)


def _grid(frames: int) -> np.ndarray:
    return np.arange(frames) / FPS


def locomotion_clip(
    skeleton: Skeleton,
    name: str,
    direction,
    speed: float,
    frames: int,
    duty: float,
    lift: float,
    hips_y: float,
    bob: float = 0.01,
) -> Clip:
    """A cyclic in-place gait: feet slide back at ``speed`` along ``direction`` in stance."""
    times = _grid(frames)
    T = times[-1]
    K = frames
    rig = _Rig(skeleton, K)
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    stride = speed * duty * T  # foot travel relative to the hips during one stance
    phase = times / T
    rig.hips_t[:, 1] = hips_y + bob * np.cos(4.0 * np.pi * phase)
    hips_pos = rig.hips_t
    curves = {}
    for s, sx, off in (("Left", 1.0, 0.0), ("Right", -1.0, 0.5)):
        p = (phase + off) % 1.0
        stance = p < duty
        u_st = p / duty
        u_sw = (p - duty) / (1.0 - duty)
        along = np.where(stance, 0.5 - u_st, -0.5 + (0.5 - 0.5 * np.cos(np.pi * u_sw)))  # in stride units
        height = np.where(stance, 0.0, lift * np.sin(np.pi * np.clip(u_sw, 0.0, 1.0)))
        hip = hips_pos + np.array([0.09 * sx, -0.06, 0.0])
        foot = np.zeros((K, 3))
        foot[:, 0] = 0.09 * sx + along * stride * d[0]
        foot[:, 2] = along * stride * d[1]
        foot[:, 1] = ANKLE_Y + height
        thigh, shin = _two_bone_leg(hip, foot, np.tile([0.0, 0.0, 1.0], (K, 1)))
        rig.set(f"{s}UpperLeg", thigh)
        rig.set(f"{s}LowerLeg", quat.mul(quat.conjugate(thigh), shin))
        toe_pitch = -0.35 * np.sin(np.pi * np.clip(u_sw, 0.0, 1.0)) * (~stance)
        rig.set(f"{s}Foot", quat.mul(quat.conjugate(shin), _qx(toe_pitch)))
        rig.set(f"{s}Toes", _qx(0.3 * np.sin(np.pi * np.clip(u_sw, 0.0, 1.0)) * (~stance)))
        curves[f"IK{s}FootWeight"] = np.where(stance, 0.0, np.sin(np.pi * np.clip(u_sw, 0.0, 1.0)))
    w = 2.0 * np.pi * phase
    swing = 0.35 * np.sin(w) * min(1.0, speed / 1.4) * (d[1] if abs(d[1]) > 0.5 else 0.3)
    _arms_down(rig, swing, 0.25 + 0.05 * np.sin(w))
    rig.set("Spine", _qx(0.04 * np.sin(2 * w)))
    rig.set("Chest", _qy(0.08 * np.sin(w) * d[1]))
    rig.set("Head", _qx(-0.03 * np.sin(2 * w)))
    return _clip_from_rig(name, rig, times, True, speed, curves)


def standing_clip(skeleton: Skeleton, name: str, frames: int, breathe: float) -> Clip:
    times = _grid(frames)
    rig = _Rig(skeleton, frames)
    w = 2.0 * np.pi * times / times[-1]
    rig.hips_t[:, 1] = HIP_JOINT_Y + 0.06 - 0.02
    for s, sx in (("Left", 1.0), ("Right", -1.0)):
        hip = rig.hips_t + np.array([0.09 * sx, -0.06, 0.0])
        foot = np.tile([0.11 * sx, ANKLE_Y, 0.0], (frames, 1))
        thigh, shin = _two_bone_leg(hip, foot, np.tile([0.0, 0.0, 1.0], (frames, 1)))
        rig.set(f"{s}UpperLeg", thigh)
        rig.set(f"{s}LowerLeg", quat.mul(quat.conjugate(thigh), shin))
        rig.set(f"{s}Foot", quat.conjugate(shin))
    _arms_down(rig, 0.03 * np.sin(w), 0.3 + 0.05 * np.sin(w))
    rig.set("Spine", _qx(breathe * np.sin(w)))
    rig.set("Chest", _qx(breathe * np.sin(w + 0.5)))
    rig.set("Head", quat.mul(_qy(2.0 * breathe * np.sin(0.5 * w)), _qx(0.02)))
    return _clip_from_rig(name, rig, times, True, 0.0)


def aim_clip(skeleton: Skeleton, name: str, side: str, frames: int = 41) -> Clip:
    times = _grid(frames)
    rig = _Rig(skeleton, frames)
    w = 2.0 * np.pi * times / times[-1]
    sx = 1.0 if side == "Left" else -1.0
    _arms_down(rig, np.zeros(frames), 0.3)
    rig.set(f"{side}Shoulder", _qz(sx * 0.1))
    rig.set(
        f"{side}UpperArm", quat.mul(_qy(-sx * np.radians(88.0) + 0.02 * np.sin(w)), _qx(0.01 * np.sin(w)))
    )
    rig.set(f"{side}LowerArm", _qy(-sx * 0.05))
    rig.set(f"{side}Hand", _qz(0.02 * np.sin(2 * w)))
    for f in FINGERS:
        for p in PHALANGES:
            rig.set(f"{side}{f}{p}", _qz(-sx * (0.05 if f == "Index" else 1.2 + 0.05 * np.sin(w))))
    rig.set("Spine", _qy(sx * 0.05))
    return _clip_from_rig(name, rig, times, True, 0.0)


def jump_clip(skeleton: Skeleton, name: str, frames: int, cyclic: bool, tuck: float) -> Clip:
    times = _grid(frames)
    rig = _Rig(skeleton, frames)
    u = times / times[-1]
    crouch = tuck * (np.sin(np.pi * u) if not cyclic else 0.8 + 0.1 * np.sin(2 * np.pi * u))
    for s in SIDES:
        rig.set(f"{s}UpperLeg", _qx(-crouch))
        rig.set(f"{s}LowerLeg", _qx(2.0 * crouch))
        rig.set(f"{s}Foot", _qx(-crouch))
    _arms_down(rig, 0.2 * np.sin(np.pi * u), 0.3)
    for s, sx in (("Left", 1.0), ("Right", -1.0)):
        rig.mul(f"{s}UpperArm", _qz(sx * (0.6 * crouch)))
    rig.set("Spine", _qx(0.2 * crouch))
    return _clip_from_rig(name, rig, times, cyclic, 0.0)


# nominal speeds (m/s) of the synthetic locomotion clips
WALK_SPEED = 1.4
RUN_SPEED = 3.5
BACK_SPEED = 1.1
STRAFE_SPEED = 1.2


def player_clips(skeleton: Skeleton | None = None) -> list[Clip]:
    """The player's clip set, synthetic (names and roles as issue 4's clips)."""
    sk = skeleton or humanoid_skeleton()
    return [
        standing_clip(sk, "StandingStill", 21, 0.01),
        standing_clip(sk, "Idle", 251, 0.04),
        locomotion_clip(sk, "Walk", (0.0, 1.0), WALK_SPEED, 31, 0.55, 0.10, 0.955),
        locomotion_clip(sk, "Run", (0.0, 1.0), RUN_SPEED, 22, 0.32, 0.18, 0.935, bob=0.02),
        locomotion_clip(sk, "WalkBackward", (0.0, -1.0), BACK_SPEED, 33, 0.55, 0.08, 0.955),
        locomotion_clip(sk, "StrafeLeft", (1.0, 0.0), STRAFE_SPEED, 31, 0.55, 0.08, 0.955),
        locomotion_clip(sk, "StrafeRight", (-1.0, 0.0), STRAFE_SPEED, 31, 0.55, 0.08, 0.955),
        aim_clip(sk, "AimRight", "Right"),
        aim_clip(sk, "AimLeft", "Left"),
        jump_clip(sk, "Jump", 25, False, 0.5),
        jump_clip(sk, "Fall", 21, True, 0.4),
    ]


def foot_joints(skeleton: Skeleton) -> tuple[int, int]:
    return skeleton.index("LeftFoot"), skeleton.index("RightFoot")


__all__ = ["humanoid_skeleton", "player_clips", "locomotion_clip", "foot_joints", "SIDES"]
