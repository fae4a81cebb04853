"""The clip-authoring kit: a per-frame pose under construction, forward kinematics, and the
solvers the clips are authored with (analytic two-bone IK for legs and arms, a head that
holds its gaze, finger curls).

All of it works on F frames at once: angles are (F,) arrays, rotations (F, 4) quaternions,
positions (F, 3). The rig's rest rotations are identities, so a joint's local rotation is
expressed in the model axes of its rest pose (X left, Y up, Z forward).
"""

from __future__ import annotations

import numpy as np

from ....anim.humanoid import FINGERS, PHALANGES
from ....mathx import quat
from ..rig import SIDE_SIGN, Rig, arm_frame

X = np.array([1.0, 0.0, 0.0])
Y = np.array([0.0, 1.0, 0.0])
Z = np.array([0.0, 0.0, 1.0])


def qaxis(axis, angle) -> np.ndarray:
    return quat.from_axis_angle(np.asarray(axis, dtype=np.float64), np.asarray(angle, dtype=np.float64))


def qx(a):
    return qaxis(X, a)


def qy(a):
    return qaxis(Y, a)


def qz(a):
    return qaxis(Z, a)


def qmul(*qs) -> np.ndarray:
    out = qs[0]
    for q in qs[1:]:
        out = quat.mul(out, q)
    return out


def qinv(q) -> np.ndarray:
    return quat.conjugate(q)


def frame_rotation(k, u, k0, u0) -> np.ndarray:
    """The rotation taking the orthonormal pair (k0, u0) onto (k, u): (F, 4)."""
    k = np.asarray(k, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    k0 = np.broadcast_to(np.asarray(k0, dtype=np.float64), k.shape)
    u0 = np.broadcast_to(np.asarray(u0, dtype=np.float64), u.shape)
    A = np.stack((k, u, np.cross(k, u)), axis=-1)
    B = np.stack((k0, u0, np.cross(k0, u0)), axis=-1)
    return quat.from_matrix3(A @ np.swapaxes(B, -1, -2))


def smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def smootherstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0)


class PoseBuilder:
    """Local rotations (F, J, 4) and the Hips translation (F, 3) of F frames."""

    def __init__(self, rig: Rig, frames: int):
        self.rig = rig
        self.sk = rig.skeleton
        self.F = frames
        J = self.sk.num_joints
        self.q = np.tile([0.0, 0.0, 0.0, 1.0], (frames, J, 1)).astype(np.float64)
        self.hips_t = np.tile(rig.skeleton.rest_translations[0], (frames, 1)).astype(np.float64)

    def i(self, name: str) -> int:
        return self.sk.index(name)

    def set(self, name: str, q) -> None:
        self.q[:, self.i(name), :] = np.broadcast_to(np.asarray(q, dtype=np.float64), (self.F, 4))

    def get(self, name: str) -> np.ndarray:
        return self.q[:, self.i(name), :]

    def fk(self) -> tuple[np.ndarray, np.ndarray]:
        """Model rotations (F, J, 4) and positions (F, J, 3)."""
        sk = self.sk
        R = np.empty_like(self.q)
        P = np.empty(self.q.shape[:2] + (3,))
        lt = sk.rest_translations
        root = sk.levels[0]
        R[:, root] = self.q[:, root]
        P[:, root] = self.hips_t[:, None, :]
        for lv in sk.levels[1:]:
            par = sk.parents[lv]
            R[:, lv] = quat.mul(R[:, par], self.q[:, lv])
            P[:, lv] = P[:, par] + quat.rotate(R[:, par], np.broadcast_to(lt[lv], (self.F, len(lv), 3)))
        return R, P

    def model_rot(self, name: str) -> np.ndarray:
        """Model rotation of one joint from the chain above it (cheaper than fk())."""
        chain = self.sk.chain(0, self.i(name))
        R = self.q[:, chain[0]]
        for j in chain[1:]:
            R = quat.mul(R, self.q[:, j])
        return R

    def joint_pos(self, name: str) -> np.ndarray:
        chain = self.sk.chain(0, self.i(name))
        lt = self.sk.rest_translations
        R = self.q[:, chain[0]]
        P = self.hips_t.copy()
        for j in chain[1:]:
            P = P + quat.rotate(R, np.broadcast_to(lt[j], (self.F, 3)))
            R = quat.mul(R, self.q[:, j])
        return P

    def set_model_rot(self, name: str, R_ms) -> None:
        """Set a joint's local rotation so that its model rotation is ``R_ms``."""
        par = int(self.sk.parents[self.i(name)])
        Rp = self.model_rot(self.sk.names[par])
        self.set(name, qmul(qinv(Rp), R_ms))


# --------------------------------------------------------------------------- two-bone IK
def two_bone(root, target, pole, L1: float, L2: float, max_reach: float = 0.9995):
    """Analytic two-bone IK: unit directions (F, 3) of the upper and lower bones and the
    hinge axis, with the middle joint bending toward ``pole``.

    The target is clamped to ``max_reach`` of the chain's length (callers check reach
    beforehand where a clamp would show, e.g. a planted foot)."""
    S = np.asarray(root, dtype=np.float64)
    T = np.asarray(target, dtype=np.float64)
    D = T - S
    d = np.linalg.norm(D, axis=-1, keepdims=True)
    e = D / np.maximum(d, 1e-9)
    d = np.clip(d, abs(L1 - L2) + 1e-4, (L1 + L2) * max_reach)
    P = np.broadcast_to(np.asarray(pole, dtype=np.float64), S.shape)
    p = P - np.sum(P * e, axis=-1, keepdims=True) * e
    p /= np.maximum(np.linalg.norm(p, axis=-1, keepdims=True), 1e-9)
    a = (L1 * L1 - L2 * L2 + d * d) / (2.0 * d)
    h = np.sqrt(np.maximum(L1 * L1 - a * a, 0.0))
    K = S + e * a + p * h
    u = (K - S) / L1
    v = (S + e * d - K) / L2
    k = np.cross(p, e)
    k /= np.maximum(np.linalg.norm(k, axis=-1, keepdims=True), 1e-9)
    return u, v, k, K


def reach_ratio(root, target, L1: float, L2: float) -> np.ndarray:
    return np.linalg.norm(np.asarray(target) - np.asarray(root), axis=-1) / (L1 + L2)


class LegRig:
    """Rest geometry of one leg (lengths, rest bone directions, hinge) for the IK."""

    def __init__(self, rig: Rig, side: str):
        self.side = side
        self.hip = rig.p(f"{side}UpperLeg")
        self.knee = rig.p(f"{side}LowerLeg")
        self.ankle = rig.p(f"{side}Foot")
        self.toes = rig.p(f"{side}Toes")
        self.L1 = float(np.linalg.norm(self.knee - self.hip))
        self.L2 = float(np.linalg.norm(self.ankle - self.knee))
        self.u0 = (self.knee - self.hip) / self.L1
        self.v0 = (self.ankle - self.knee) / self.L2
        k0 = X - np.dot(X, self.u0) * self.u0
        self.k0u = k0 / np.linalg.norm(k0)
        k1 = X - np.dot(X, self.v0) * self.v0
        self.k0v = k1 / np.linalg.norm(k1)
        self.hip_offset = self.hip - rig.p("Hips")
        # foot landmarks relative to the ankle (foot frame at rest = model axes)
        self.heel_local = rig.landmarks[f"{side}Heel"] - self.ankle
        self.ball_local = self.toes - self.ankle
        self.tip_local = rig.landmarks[f"{side}ToeTip"] - self.toes
        self.sign = SIDE_SIGN[side]


def solve_leg(pb: PoseBuilder, leg: LegRig, ankle_ms, foot_ms, toes_local, pole) -> None:
    """Legs by IK: hip, knee and ankle rotations that put the ankle at ``ankle_ms`` with the
    foot's model rotation ``foot_ms`` and the toes' local rotation ``toes_local``."""
    s = leg.side
    R_h = pb.get("Hips")
    hip_ms = pb.hips_t + quat.rotate(R_h, np.broadcast_to(leg.hip_offset, (pb.F, 3)))
    u, v, k, _ = two_bone(hip_ms, ankle_ms, pole, leg.L1, leg.L2)
    R_ul = frame_rotation(k, u, leg.k0u, leg.u0)
    R_ll = frame_rotation(k, v, leg.k0v, leg.v0)
    pb.set(f"{s}UpperLeg", qmul(qinv(R_h), R_ul))
    pb.set(f"{s}LowerLeg", qmul(qinv(R_ul), R_ll))
    pb.set(f"{s}Foot", qmul(qinv(R_ll), foot_ms))
    pb.set(f"{s}Toes", toes_local)


def foot_rotation(yaw, pitch, roll=0.0) -> np.ndarray:
    """Model rotation of a foot: toe-out ``yaw`` about +Y, ``pitch`` toes-up positive,
    ``roll`` about the foot's long axis."""
    yaw = np.asarray(yaw, dtype=np.float64)
    pitch = np.asarray(pitch, dtype=np.float64)
    roll = np.broadcast_to(np.asarray(roll, dtype=np.float64), np.broadcast(yaw, pitch).shape)
    return qmul(qy(yaw), qx(-pitch), qz(roll))


# --------------------------------------------------------------------------- arms
class ArmRig:
    def __init__(self, rig: Rig, side: str):
        self.side = side
        self.sign = SIDE_SIGN[side]
        self.a, self.t, self.n = arm_frame(side, rig.props.a_pose_deg)
        self.shoulder = rig.p(f"{side}UpperArm")
        self.elbow = rig.p(f"{side}LowerArm")
        self.wrist = rig.p(f"{side}Hand")
        self.L1 = float(np.linalg.norm(self.elbow - self.shoulder))
        self.L2 = float(np.linalg.norm(self.wrist - self.elbow))
        k0 = np.cross(self.a, Z)
        self.k0 = k0 / np.linalg.norm(k0)  # elbow hinge: +angle bends the forearm forward
        # rotation from the A-pose to arms hanging down (slightly away from the body)
        self.a_pose = np.radians(rig.props.a_pose_deg)

    def hang(self, abduction) -> np.ndarray:
        """Rotation about Z taking the rest arm to hang ``abduction`` away from vertical."""
        ab = np.asarray(abduction, dtype=np.float64)
        ang = -(0.5 * np.pi - self.a_pose - ab) * self.sign
        return qz(ang)


def set_arm_swing(pb: PoseBuilder, arm: ArmRig, flex, abduction, elbow, *, twist=0.0, wrist_flex=0.0,
                  wrist_dev=0.0, clav_up=0.0, clav_fwd=0.0) -> None:
    """FK arm: the upper arm hangs, swings forward by ``flex`` (about the chest's X) and out
    by ``abduction``; the elbow bends by ``elbow``; ``twist`` turns the forearm about its
    axis (pronation +); the wrist flexes toward the palm and deviates toward the thumb."""
    s = arm.side
    sg = arm.sign
    F = pb.F
    flex = np.broadcast_to(np.asarray(flex, dtype=np.float64), (F,))
    clav = qmul(qz(np.broadcast_to(clav_up, (F,)) * sg), qy(-np.broadcast_to(clav_fwd, (F,)) * sg))
    pb.set(f"{s}Shoulder", clav)
    R = qmul(qx(-flex), arm.hang(abduction))
    pb.set(f"{s}UpperArm", qmul(qinv(clav), R))
    el = qaxis(arm.k0, np.broadcast_to(elbow, (F,)))
    tw = qaxis(arm.a, np.broadcast_to(twist, (F,)) * -sg)
    pb.set(f"{s}LowerArm", qmul(el, tw))
    wf = qaxis(np.cross(arm.a, arm.n), np.broadcast_to(wrist_flex, (F,)))
    wd = qaxis(np.cross(arm.a, arm.t), np.broadcast_to(wrist_dev, (F,)))
    pb.set(f"{s}Hand", qmul(wf, wd))


def set_arm_ik(pb: PoseBuilder, arm: ArmRig, wrist_ms, pole, hand_ms) -> None:
    """IK arm: the wrist at ``wrist_ms``, the elbow toward ``pole``, the hand's model
    rotation ``hand_ms``. The clavicle keeps its current rotation."""
    s = arm.side
    sh = pb.joint_pos(f"{s}UpperArm")
    Rc = pb.model_rot(f"{s}Shoulder")
    u, v, k, _ = two_bone(sh, wrist_ms, pole, arm.L1, arm.L2, max_reach=0.999)
    R_ua = frame_rotation(k, u, arm.k0, arm.a)
    R_la = frame_rotation(k, v, arm.k0, arm.a)
    pb.set(f"{s}UpperArm", qmul(qinv(Rc), R_ua))
    pb.set(f"{s}LowerArm", qmul(qinv(R_ua), R_la))
    pb.set(f"{s}Hand", qmul(qinv(R_la), hand_ms))


# --------------------------------------------------------------------------- hands
GRIP = {  # degrees: (proximal, intermediate, distal) curls around a revolver's grip
    "Thumb": (0.0, 14.0, 16.0),
    "Index": (40.0, 55.0, 24.0),
    "Middle": (80.0, 90.0, 42.0),
    "Little": (84.0, 88.0, 40.0),
    "ThumbDir": (0.95, 0.15, 0.29),  # the thumb along the gun's frame, in (a, t, n)
}
POINT = {  # the index finger pointing, the others curled, the thumb over them
    "Thumb": (0.0, 24.0, 20.0),
    "Index": (3.0, 5.0, 3.0),
    "Middle": (82.0, 92.0, 45.0),
    "Little": (86.0, 92.0, 45.0),
    "ThumbDir": (0.72, -0.05, 0.69),
}
RELAXED = {
    "Thumb": (0.0, 12.0, 10.0),
    "Index": (14.0, 20.0, 10.0),
    "Middle": (18.0, 26.0, 12.0),
    "Little": (24.0, 30.0, 14.0),
    "ThumbDir": (0.80, 0.40, 0.45),
}


def set_fingers(pb: PoseBuilder, side: str, curls: dict, scale=1.0) -> None:
    """Finger curls (degrees per phalanx, toward the palm); the thumb's first bone turns to
    point along ``ThumbDir`` (in the hand's (a, t, n) frame), its others curl."""
    rig = pb.rig
    a, t, n = arm_frame(side, rig.props.a_pose_deg)
    scale = np.broadcast_to(np.asarray(scale, dtype=np.float64), (pb.F,))
    for f in FINGERS:
        p0 = rig.p(f"{side}{f}Proximal")
        p1 = rig.p(f"{side}{f}Intermediate")
        d = (p1 - p0) / np.linalg.norm(p1 - p0)
        ax = np.cross(d, n)
        ax = ax / np.linalg.norm(ax)
        for ph, ang in zip(PHALANGES, curls[f]):
            q = qaxis(ax, np.radians(ang) * scale)
            if f == "Thumb" and ph == "Proximal":
                ca, ct, cn = curls["ThumbDir"]
                want = a * ca + t * ct + n * cn
                want /= np.linalg.norm(want)
                full = quat.from_two_vectors(d, want)
                q = quat.slerp(quat.identity((pb.F,)), np.broadcast_to(full, (pb.F, 4)), scale)
            pb.set(f"{side}{f}{ph}", q)


# --------------------------------------------------------------------------- head
def stabilise_head(pb: PoseBuilder, yaw=0.0, pitch=0.0, roll=0.0, keep=0.15, neck_share=0.45) -> None:
    """Neck and Head turn so that the head's model rotation is yaw/pitch/roll (gaze held),
    keeping ``keep`` of the chest's motion for life. ``neck_share`` of the correction is
    taken by the neck."""
    F = pb.F
    R_uc = pb.model_rot("UpperChest")
    want = qmul(qy(np.broadcast_to(yaw, (F,))), qx(np.broadcast_to(pitch, (F,))), qz(np.broadcast_to(roll, (F,))))
    want = quat.slerp(want, quat.align_to(R_uc, want), keep)
    corr = qmul(qinv(R_uc), want)
    corr = quat.align_positive_w(corr)
    n = quat.slerp(quat.identity((F,)), corr, neck_share)
    pb.set("Neck", n)
    pb.set("Head", qmul(qinv(n), corr))
