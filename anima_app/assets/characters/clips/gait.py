"""Foot trajectories of a locomotion cycle, authored as paths (the thesis's IK + FK).

Each foot's cycle, in the character's frame (the clip plays in place, so the ground
slides backward under the body at the clip's speed ``v`` along the travel direction d):

- **Stance** (a fraction ``duty`` of the cycle). The foot's flat reference moves by
  exactly ``-v d`` per second. It lands on a rocker (``land_pitch`` > 0: heel strike, the
  foot pitched toes-up turning about the heel's edge; < 0: toes first, turning about the
  ball), rolls flat, stays flat (planted: its IK weight is 0), then lifts on the other
  rocker (``lift_pitch`` < 0: the heel rises and the foot rolls over the ball of the
  foot, the toes staying flat on the ground, then toe-off). The rocker's pivot point
  moves with the ground too, so no point of the sole in contact ever slides.
- **Swing**. A smooth Hermite path from the lift-off state to the next landing state,
  matching position and velocity at both ends, through waypoints that lift the foot
  (ankle height, pitch, toe angle); the knee bend follows from the leg IK.

``IK*FootWeight`` curves are the ankle's height above its planted height, normalised to
1 at its highest.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ....mathx import quat
from ..rig import Rig
from .kit import LegRig, foot_rotation, qx


@dataclass(frozen=True)
class Waypoint:
    s: float  # swing progress 0..1
    along: float  # 0 at lift-off .. 1 at landing, along the travel direction
    height: float  # ankle above its planted height (m)
    pitch_deg: float  # foot pitch, toes up positive
    toes_deg: float = 0.0  # toes' bend relative to the foot, up positive
    side: float = 0.0  # lateral offset outward (m)


@dataclass(frozen=True)
class GaitParams:
    name: str
    speed: float
    cycle: float
    direction: tuple[float, float] = (0.0, 1.0)  # (x, z) travel direction
    duty: float = 0.60
    right_phase: float = 0.5  # the right foot's landing phase (the left lands at 0)
    land_pitch: float = 16.0
    land_frac: float = 0.18
    lift_frac: float = 0.55
    lift_pitch: float = -45.0
    step_width: float = 0.19
    toe_out: float = 6.0
    swing: tuple[Waypoint, ...] = ()
    stance_shift: float | None = None  # along-travel offset of the stance; None: balance reach
    max_reach: float = 0.997
    knee_out: float = 0.18
    lateral_ratio: float = 0.0  # strafes: lateral spread of the feet grows with the step
    extras: dict = field(default_factory=dict)


@dataclass
class FootTrack:
    ankle: np.ndarray  # (F, 3) target ankle position (model space)
    rot: np.ndarray  # (F, 4) foot model rotation
    toes: np.ndarray  # (F, 4) toes local rotation
    pitch: np.ndarray  # (F,) radians
    stance: np.ndarray  # (F,) bool
    flat: np.ndarray  # (F,) bool: planted flat (no rocker)
    weight: np.ndarray  # (F,) the IK foot weight curve
    pole: np.ndarray  # (F, 3)
    height0: float  # the planted ankle height


def _hermite(s_knots, vals, d0, d1, s):
    """Piecewise cubic Hermite through (s_knots, vals) with end slopes d0, d1 (per unit s);
    interior slopes by finite differences (Catmull-Rom)."""
    sk = np.asarray(s_knots, dtype=np.float64)
    v = np.asarray(vals, dtype=np.float64)
    K = sk.size
    m = np.zeros(K)
    m[0], m[-1] = d0, d1
    for i in range(1, K - 1):
        m[i] = (v[i + 1] - v[i - 1]) / (sk[i + 1] - sk[i - 1])
    i = np.clip(np.searchsorted(sk, s, side="right") - 1, 0, K - 2)
    h = sk[i + 1] - sk[i]
    t = (s - sk[i]) / h
    t2, t3 = t * t, t * t * t
    return ((2 * t3 - 3 * t2 + 1) * v[i] + (t3 - 2 * t2 + t) * h * m[i]
            + (-2 * t3 + 3 * t2) * v[i + 1] + (t3 - t2) * h * m[i + 1])


class FootPath:
    """One foot's trajectory generator (see the module docstring)."""

    def __init__(self, g: GaitParams, leg: LegRig, rig: Rig, shift: float):
        self.g = g
        self.leg = leg
        d = np.array([g.direction[0], 0.0, g.direction[1]], dtype=np.float64)
        self.d = d / np.linalg.norm(d)
        self.T = g.cycle
        self.v = g.speed
        self.beta = g.duty
        self.travel = g.speed * g.duty * g.cycle
        self.yaw = np.radians(g.toe_out) * leg.sign
        side = leg.sign * (0.5 * g.step_width + g.lateral_ratio * self.travel)
        self.neutral = np.array([side, leg.ankle[1], leg.ankle[2]])
        self.shift = shift
        self.h0 = leg.ankle[1]
        qyaw = foot_rotation(self.yaw, 0.0)
        self.heel_flat = quat.rotate(qyaw, leg.heel_local)
        self.ball_flat = quat.rotate(qyaw, leg.ball_local)

    # stance, u in [0, 1]
    def stance(self, u):
        g = self.g
        u = np.asarray(u, dtype=np.float64)
        flat_ref = self.neutral + self.d * (self.shift + 0.5 * self.travel - u[:, None] * self.travel)
        lp, fp = np.radians(g.land_pitch), np.radians(g.lift_pitch)
        land = np.clip(1.0 - u / g.land_frac, 0.0, 1.0) if g.land_frac > 0 else np.zeros_like(u)
        lift = np.clip((u - g.lift_frac) / (1.0 - g.lift_frac), 0.0, 1.0)
        pitch = lp * land ** 2 + fp * lift ** 2
        R = foot_rotation(np.full(u.shape, self.yaw), pitch)
        heel_ground = flat_ref + self.heel_flat
        ball_ground = flat_ref + self.ball_flat
        by_heel = heel_ground - quat.rotate(R, np.broadcast_to(self.leg.heel_local, flat_ref.shape))
        by_ball = ball_ground - quat.rotate(R, np.broadcast_to(self.leg.ball_local, flat_ref.shape))
        ankle = np.where((pitch > 0)[:, None], by_heel, by_ball)
        toes = np.where(pitch < 0, -pitch, 0.0)
        flat = (land <= 0.0) & (lift <= 0.0)
        return ankle, pitch, toes, flat

    def swing(self, s):
        g = self.g
        s = np.asarray(s, dtype=np.float64)
        eps = 1e-5
        a1, p1, t1, _ = self.stance(np.array([1.0 - eps, 1.0]))
        a0, p0, t0, _ = self.stance(np.array([0.0, eps]))
        k = (1.0 - self.beta) / self.beta  # d(stance u)/d(swing s)
        A_lift, A_land = a1[1], a0[0]
        dA_lift = (a1[1] - a1[0]) / eps * k
        dA_land = (a0[1] - a0[0]) / eps * k
        dp_lift = (p1[1] - p1[0]) / eps * k
        dp_land = (p0[1] - p0[0]) / eps * k
        dt_lift = (t1[1] - t1[0]) / eps * k
        dt_land = (t0[1] - t0[0]) / eps * k
        d = self.d
        c = np.array([d[2], 0.0, -d[0]])  # horizontal, perpendicular to d
        side_out = np.sign(np.dot(c, [self.leg.sign, 0.0, 0.0])) or 1.0
        along_lift, along_land = np.dot(A_lift, d), np.dot(A_land, d)
        cross_lift, cross_land = np.dot(A_lift, c), np.dot(A_land, c)
        wps = g.swing
        ks = [0.0] + [w.s for w in wps] + [1.0]
        al = [along_lift] + [along_lift + w.along * (along_land - along_lift) for w in wps] + [along_land]
        cr = ([cross_lift] + [cross_lift + (cross_land - cross_lift) * w.s + side_out * w.side for w in wps]
              + [cross_land])
        hy = [A_lift[1]] + [self.h0 + w.height for w in wps] + [A_land[1]]
        pt = [p1[1]] + [np.radians(w.pitch_deg) for w in wps] + [p0[0]]
        to = [t1[1]] + [np.radians(w.toes_deg) for w in wps] + [t0[0]]
        along = _hermite(ks, al, np.dot(dA_lift, d), np.dot(dA_land, d), s)
        cross = _hermite(ks, cr, np.dot(dA_lift, c), np.dot(dA_land, c), s)
        y = _hermite(ks, hy, dA_lift[1], dA_land[1], s)
        pitch = _hermite(ks, pt, dp_lift, dp_land, s)
        toes = _hermite(ks, to, dt_lift, dt_land, s)
        ankle = along[:, None] * d + cross[:, None] * c
        ankle[:, 1] = y
        return ankle, pitch, toes

    def track(self, phase: np.ndarray, offset: float) -> FootTrack:
        psi = np.mod(phase - offset, 1.0)
        # the cycle's last frame is its first: phase 1 maps to psi 0 exactly
        psi = np.where(np.isclose(psi, 1.0, atol=1e-12), 0.0, psi)
        st = psi < self.beta
        F = psi.size
        ankle = np.zeros((F, 3))
        pitch = np.zeros(F)
        toes = np.zeros(F)
        flat = np.zeros(F, dtype=bool)
        if np.any(st):
            a, p, t, fl = self.stance(psi[st] / self.beta)
            ankle[st], pitch[st], toes[st], flat[st] = a, p, t, fl
        sw = ~st
        if np.any(sw):
            a, p, t = self.swing((psi[sw] - self.beta) / (1.0 - self.beta))
            ankle[sw], pitch[sw], toes[sw] = a, p, t
        rot = foot_rotation(np.full(F, self.yaw), pitch)
        toes_q = qx(-toes)
        hgt = ankle[:, 1] - self.h0
        top = hgt.max()
        weight = np.clip(hgt / top, 0.0, 1.0) if top > 1e-6 else np.zeros(F)
        weight = np.where(flat, 0.0, weight)
        fwd = quat.rotate(foot_rotation(self.yaw, 0.0), np.array([0.0, 0.0, 1.0]))
        pole = np.broadcast_to(fwd + np.array([self.leg.sign * self.g.knee_out, 0.0, 0.0]), (F, 3)).copy()
        return FootTrack(ankle, rot, toes_q, pitch, st, flat, weight, pole, self.h0)


def toe_heights(ft: FootTrack, leg: LegRig) -> tuple[np.ndarray, np.ndarray]:
    """World heights of the toe tip and the heel's bottom edge over the cycle (ground = 0)."""
    toes_ms = ft.ankle + quat.rotate(ft.rot, np.broadcast_to(leg.ball_local, ft.ankle.shape))
    tip = toes_ms + quat.rotate(quat.mul(ft.rot, ft.toes), np.broadcast_to(leg.tip_local, ft.ankle.shape))
    heel = ft.ankle + quat.rotate(ft.rot, np.broadcast_to(leg.heel_local, ft.ankle.shape))
    return tip[:, 1], heel[:, 1]
