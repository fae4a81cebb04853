"""Locomotion clips: Walk, Run, WalkBackward, StrafeLeft, StrafeRight.

Each is authored as trajectories and solved to joint rotations, frame by frame:

1. the feet's paths (``gait.FootPath``): planted stance moving backward at exactly the
   clip's speed, heel strike / roll / toe-off, a swing arc;
2. the hips: vertical bob twice per cycle (highest at mid-stance in a walk, lowest in a
   run), lateral sway over the stance foot, yaw turning the swing leg's hip forward, the
   swing side dropping (roll), a forward lean; the hips' height is the highest that keeps
   every frame's leg within reach (so no planted foot is ever pulled off its spot);
3. the legs by analytic two-bone IK with the knees pointing forward (a little outward);
4. the spine counter-rotating against the pelvis and leveling the shoulders, the arms
   swinging against the legs with a follow-through lag and elbows that bend more as the
   arm comes forward, the head holding its gaze.

The left foot lands at t = 0 in every locomotion clip, so clips blend in phase.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ....anim.clip import Clip
from ....mathx import quat
from ..look import CharacterSpec, Gait
from ..rig import Rig
from .gait import FootPath, GaitParams, Waypoint
from .keys import bake
from .kit import (
    GRIP,
    RELAXED,
    ArmRig,
    LegRig,
    PoseBuilder,
    qmul,
    qx,
    qy,
    qz,
    set_arm_swing,
    set_fingers,
    solve_leg,
    stabilise_head,
)

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class BodyMotion:
    bob: float = 0.020
    run: bool = False  # hips lowest at mid-stance (a run) instead of highest (a walk)
    sway: float = 0.022
    fore: float = 0.008
    yaw_deg: float = 5.0
    roll_deg: float = 4.0
    lean_deg: float = 3.0
    tilt_amp_deg: float = 1.2
    spine_counter: float = 1.6  # thorax yaw against the pelvis (x pelvis yaw)
    arm_amp_deg: float = 18.0
    arm_mean_deg: float = 2.0
    arm_abd_deg: float = 8.0
    elbow_deg: float = 14.0
    elbow_amp_deg: float = 16.0
    arm_lag: float = 0.05  # follow-through, fraction of the cycle
    wrist_deg: float = 6.0
    twist_deg: float = 10.0
    head_keep: float = 0.15
    head_pitch_deg: float = 0.0
    lateral_arms: bool = False  # strafes: arms swing across, not fore-aft
    crouch: float = 0.018


@dataclass
class LocomotionResult:
    clip: Clip
    feet: dict  # side -> FootTrack
    params: GaitParams
    hips_drop: float  # hips' mean height below rest (m)
    stance_shift: float


def _stiff(gait: Gait, x: float) -> float:
    return x * (1.0 - 0.6 * gait.stiffness)


def gait_set(spec: CharacterSpec) -> dict[str, tuple[GaitParams, BodyMotion, int, float]]:
    """Per clip: (gait params, body motion, frames, frame rate) for this character."""
    g = spec.gait
    H = spec.proportions.height / 1.80
    st = g.stiffness
    out = {}
    # ---- walk: 72 frames at the character's walk rate
    F = 72
    fps = g.walk_fps
    T = (F - 1) / fps
    lift_pitch = -52.0 * (1.0 - 0.55 * st)
    walk = GaitParams(
        name="Walk", speed=g.walk_speed, cycle=T, duty=0.60 + 0.06 * st,
        land_pitch=16.0 * (1.0 - 0.6 * st), land_frac=0.18, lift_frac=0.52 + 0.08 * st, lift_pitch=lift_pitch,
        step_width=g.step_width * H, toe_out=g.toe_out_deg,
        swing=(
            Waypoint(0.22, 0.10, (0.125 - 0.06 * st) * H, -18.0 * (1 - 0.5 * st), 12.0),
            Waypoint(0.55, 0.62, (0.058 - 0.022 * st) * H, 2.0, 0.0),
            Waypoint(0.86, 0.97, (0.044 - 0.014 * st) * H, 11.0 * (1 - 0.5 * st), 2.0),
        ),
    )
    bm_walk = BodyMotion(
        bob=g.bob, sway=0.022 * H, fore=0.008, yaw_deg=_stiff(g, 5.0), roll_deg=_stiff(g, 4.0),
        lean_deg=g.lean_deg, arm_amp_deg=_stiff(g, 18.0) * g.arm_swing, elbow_deg=14.0 + 16.0 * st,
        elbow_amp_deg=_stiff(g, 16.0), crouch=g.crouch, spine_counter=1.6 * (1 - 0.4 * st),
    )
    out["Walk"] = (walk, bm_walk, F, fps)
    # ---- run
    fpsr = 60.0
    Fr = int(round(g.run_cycle * fpsr)) + 1
    Tr = (Fr - 1) / fpsr
    run = GaitParams(
        name="Run", speed=g.run_speed, cycle=Tr, duty=0.36 + 0.08 * st,
        land_pitch=8.0, land_frac=0.16, lift_frac=0.34, lift_pitch=-58.0 * (1 - 0.4 * st),
        step_width=0.11 * H, toe_out=4.0, max_reach=0.99, knee_out=0.12,
        swing=(
            Waypoint(0.22, -0.06, (0.22 - 0.10 * st) * H, -35.0, 12.0),
            Waypoint(0.45, 0.28, (0.29 - 0.13 * st) * H, -14.0, 0.0),
            Waypoint(0.72, 0.80, (0.19 - 0.08 * st) * H, 6.0, 0.0),
            Waypoint(0.90, 1.03, (0.085 - 0.03 * st) * H, 10.0, 0.0),
        ),
    )
    bm_run = BodyMotion(
        bob=0.032 * H * (1 - 0.4 * st), run=True, sway=0.010, fore=0.010, yaw_deg=_stiff(g, 7.0),
        roll_deg=_stiff(g, 3.5), lean_deg=9.0 + 0.6 * g.lean_deg, tilt_amp_deg=1.5, spine_counter=1.5,
        arm_amp_deg=_stiff(g, 34.0) * g.arm_swing, arm_mean_deg=8.0, arm_abd_deg=10.0, elbow_deg=78.0,
        elbow_amp_deg=_stiff(g, 16.0), arm_lag=0.03, wrist_deg=4.0, twist_deg=25.0, crouch=0.06,
    )
    out["Run"] = (run, bm_run, Fr, fpsr)
    # ---- walk backward: toes land first, the heel lowers; lift-off rolls over the heel
    Fb = int(round(g.back_cycle * 60.0)) + 1
    Tb = (Fb - 1) / 60.0
    back = GaitParams(
        name="WalkBackward", speed=g.back_speed, cycle=Tb, direction=(0.0, -1.0), duty=0.63 + 0.04 * st,
        land_pitch=-14.0 * (1 - 0.5 * st), land_frac=0.24, lift_frac=0.66, lift_pitch=12.0 * (1 - 0.5 * st),
        step_width=(g.step_width + 0.02) * H, toe_out=g.toe_out_deg + 2.0,
        swing=(
            Waypoint(0.28, 0.18, (0.10 - 0.04 * st) * H, 4.0, 0.0),
            Waypoint(0.60, 0.70, (0.085 - 0.03 * st) * H, -8.0, 4.0),
            Waypoint(0.88, 0.98, (0.038 - 0.01 * st) * H, -14.0, 10.0),
        ),
    )
    bm_back = BodyMotion(
        bob=0.6 * g.bob, sway=0.018 * H, fore=0.004, yaw_deg=_stiff(g, 3.5), roll_deg=_stiff(g, 3.0),
        lean_deg=g.lean_deg + 3.0, arm_amp_deg=_stiff(g, 10.0) * g.arm_swing, arm_mean_deg=4.0,
        elbow_deg=18.0 + 14 * st, elbow_amp_deg=8.0, arm_lag=0.06, crouch=g.crouch + 0.01,
    )
    out["WalkBackward"] = (back, bm_back, Fb, 60.0)
    # ---- strafes: the lead foot steps out, the trail foot closes (no crossing)
    Fs = int(round(g.strafe_cycle * 60.0)) + 1
    Ts = (Fs - 1) / 60.0
    duty = 0.62
    delta = 1.0 - duty + 0.02
    stride = g.strafe_speed * Ts
    width = 0.13 * H + stride * delta
    for name, dx in (("StrafeLeft", 1.0), ("StrafeRight", -1.0)):
        sp = GaitParams(
            name=name, speed=g.strafe_speed, cycle=Ts, direction=(dx, 0.0), duty=duty,
            right_phase=delta if dx > 0 else 1.0 - delta,
            land_pitch=4.0, land_frac=0.12, lift_frac=0.60, lift_pitch=-24.0 * (1 - 0.5 * st),
            step_width=width, toe_out=g.toe_out_deg + 3.0, knee_out=0.10, max_reach=0.993,
            swing=(
                Waypoint(0.30, 0.22, (0.085 - 0.03 * st) * H, -6.0, 6.0),
                Waypoint(0.62, 0.72, (0.075 - 0.025 * st) * H, 2.0, 0.0),
                Waypoint(0.88, 0.97, (0.030 - 0.01 * st) * H, 4.0, 0.0),
            ),
        )
        bm = BodyMotion(
            bob=0.5 * g.bob, sway=0.0, fore=0.0, yaw_deg=_stiff(g, 2.0), roll_deg=_stiff(g, 3.0),
            lean_deg=g.lean_deg, arm_amp_deg=_stiff(g, 6.0) * g.arm_swing, arm_mean_deg=3.0, arm_abd_deg=11.0,
            elbow_deg=18.0 + 14 * st, elbow_amp_deg=6.0, lateral_arms=True, crouch=g.crouch + 0.015,
        )
        out[name] = (sp, bm, Fs, 60.0)
    return out


# --------------------------------------------------------------------------- body motion
def _events(gp: GaitParams):
    """Mid-stance phases of the left and right feet."""
    return 0.5 * gp.duty, gp.right_phase + 0.5 * gp.duty


def hips_motion(gp: GaitParams, bm: BodyMotion, phase: np.ndarray, sideways: np.ndarray):
    """(offset (F, 3) without the base height, rotation (F, 4)) of the hips."""
    mL, mR = _events(gp)
    ph2 = 0.5 * (mL + mR - 0.5)  # the double-harmonic's reference (mid-stances)
    bob = bm.bob * np.cos(2.0 * TWO_PI * (phase - mL))
    if bm.run:
        bob = -bob
    d = np.array([gp.direction[0], 0.0, gp.direction[1]])
    sway = bm.sway * np.cos(TWO_PI * (phase - mL))
    fore = -bm.fore * np.sin(2.0 * TWO_PI * (phase - mL))
    off = np.zeros((phase.size, 3))
    off[:, 0] = sway * sideways[0]
    off[:, 1] = bob
    off += fore[:, None] * d
    yaw = -np.radians(bm.yaw_deg) * np.cos(TWO_PI * phase)
    if gp.direction[1] < 0:
        yaw = -yaw  # walking backward: the swing leg's hip leads backward
    roll = np.radians(bm.roll_deg) * np.cos(TWO_PI * (phase - 0.35 * gp.duty))
    tilt = np.radians(0.45 * bm.lean_deg) + np.radians(bm.tilt_amp_deg) * np.cos(2.0 * TWO_PI * (phase - ph2 - 0.05))
    rot = qmul(qy(yaw), qx(tilt), qz(roll))
    return off, rot, yaw, roll, tilt


def body_upper(pb: PoseBuilder, spec: CharacterSpec, gp: GaitParams, bm: BodyMotion, phase, yaw, roll, tilt):
    F = pb.F
    lean = np.radians(bm.lean_deg) - tilt
    k = bm.spine_counter
    # spine: counter-rotation (yaw), levelling (roll), the rest of the lean (pitch)
    shares = {"Spine": (0.25, 0.35, 0.40), "Chest": (0.35, 0.30, 0.30), "UpperChest": (0.40, 0.35, 0.30)}
    breath = 0.0
    for name, (sy, sr, sp) in shares.items():
        pb.set(name, qmul(qy(-k * yaw * sy), qx(lean * sp + breath), qz(-0.9 * roll * sr)))
    g = spec.gait
    arms = {s: ArmRig(pb.rig, s) for s in ("Left", "Right")}
    # the arms: each swings forward when the opposite leg does
    _, mR = _events(gp)
    land = {"Left": gp.right_phase, "Right": 0.0}
    if gp.direction[1] < 0:  # walking backward: an arm swings back with the opposite leg
        land = {"Left": gp.right_phase + 0.5, "Right": 0.5}
    for s, arm in arms.items():
        ph = phase - land[s] - bm.arm_lag
        c = np.cos(TWO_PI * ph)
        amp = np.radians(bm.arm_amp_deg)
        mean = np.radians(bm.arm_mean_deg)
        if g.guns:
            amp *= 0.75
            mean += np.radians(6.0)
        if bm.lateral_arms:
            flex = mean + 0.5 * amp * c
            abd = np.radians(bm.arm_abd_deg) + amp * c * arm.sign * gp.direction[0] * 0.8
        else:
            flex = mean + amp * c
            abd = np.radians(bm.arm_abd_deg) + np.radians(2.0) * np.cos(2 * TWO_PI * ph)
        if g.guns:  # keep the revolvers off the thighs: the forward swing goes a little out
            abd = abd + np.radians(5.0) + 0.35 * np.maximum(flex - mean, 0.0)
        fwd = 0.5 + 0.5 * np.cos(TWO_PI * (ph - 0.04))
        elbow = np.radians(bm.elbow_deg + (10.0 if g.guns else 0.0)) + np.radians(bm.elbow_amp_deg) * fwd
        wrist = np.radians(bm.wrist_deg) * np.cos(TWO_PI * (ph - 0.10))
        twist = np.radians(bm.twist_deg) + (np.radians(-15.0) if g.guns else 0.0)
        dev = 0.0
        if g.guns:  # keep the barrels pointing down and forward, not up, as the forearms rise
            dev = np.radians(10.0) - np.radians(0.4 * bm.elbow_deg) - 0.35 * np.maximum(flex, 0.0)
        set_arm_swing(pb, arm, flex, abd, elbow, twist=twist, wrist_flex=wrist - (np.radians(12.0) if g.guns else 0.0),
                      wrist_dev=dev,
                      clav_up=np.radians(1.0) * np.cos(2 * TWO_PI * ph), clav_fwd=0.12 * (flex - mean))
        set_fingers(pb, s, GRIP if g.guns else RELAXED, np.ones(F))
    stabilise_head(pb, yaw=0.0, pitch=np.radians(bm.head_pitch_deg), keep=bm.head_keep)


def solve_height(paths, legs, off, rot, rest_hips, max_reach: float, phase: np.ndarray, gp: GaitParams):
    """The largest hips offset (m, relative to rest) that keeps every leg within reach."""
    best = np.inf
    for side, fp in paths.items():
        leg = legs[side]
        ft = fp.track(phase, 0.0 if side == "Left" else gp.right_phase)
        hip0 = rest_hips + off + quat.rotate(rot, np.broadcast_to(leg.hip_offset, off.shape))
        D = ft.ankle - hip0
        dh2 = D[:, 0] ** 2 + D[:, 2] ** 2
        Lr = max_reach * (leg.L1 + leg.L2)
        if np.any(dh2 >= Lr * Lr):
            return -np.inf
        b = ft.ankle[:, 1] - hip0[:, 1] + np.sqrt(Lr * Lr - dh2)
        best = min(best, float(b.min()))
    return best


def make_locomotion(rig: Rig, spec: CharacterSpec, name: str) -> LocomotionResult:
    gp, bm, F, fps = gait_set(spec)[name]
    phase = np.arange(F) / (F - 1)
    legs = {s: LegRig(rig, s) for s in ("Left", "Right")}
    sideways = np.array([1.0, 0.0, 0.0])
    off, rot, yaw, roll, tilt = hips_motion(gp, bm, phase, sideways)
    rest_hips = rig.p("Hips")

    def height_for(shift):
        paths = {s: FootPath(gp, legs[s], rig, shift) for s in legs}
        return solve_height(paths, legs, off, rot, rest_hips, gp.max_reach, phase, gp)

    if gp.stance_shift is None:
        grid = np.linspace(-0.25, 0.25, 51)
        hs = np.array([height_for(s) for s in grid])
        k = int(np.argmax(hs))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        for _ in range(18):  # golden-section refinement
            m1, m2 = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
            if height_for(m1) > height_for(m2):
                hi = m2
            else:
                lo = m1
        shift = 0.5 * (lo + hi)
    else:
        shift = gp.stance_shift
    b = height_for(shift)
    if not np.isfinite(b):
        raise ValueError(f"{spec.name} {name}: the feet's paths are out of the legs' reach")
    b = min(b, -bm.crouch)
    gp = replace(gp, stance_shift=float(shift))
    pb = PoseBuilder(rig, F)
    pb.hips_t = rest_hips + off + np.array([0.0, b, 0.0])
    pb.set("Hips", rot)
    paths = {s: FootPath(gp, legs[s], rig, shift) for s in legs}
    feet = {}
    for s, fp in paths.items():
        ft = fp.track(phase, 0.0 if s == "Left" else gp.right_phase)
        solve_leg(pb, legs[s], ft.ankle, ft.rot, ft.toes, ft.pole)
        feet[s] = ft
    body_upper(pb, spec, gp, bm, phase, yaw, roll, tilt)
    curves = {"IKLeftFootWeight": feet["Left"].weight, "IKRightFootWeight": feet["Right"].weight}
    extras = {"technique": "IK + FK", "left_foot_lands_at": 0.0, "right_foot_lands_at": gp.right_phase,
              "stance_fraction": gp.duty, "direction": list(gp.direction)}
    clip = bake(name, pb, fps, cyclic=True, nominal_speed=gp.speed, curves=curves, extras=extras)
    return LocomotionResult(clip, feet, gp, -b, shift)
