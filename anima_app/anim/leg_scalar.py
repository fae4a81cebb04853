"""The foot IK's two-bone leg solve for a few feet, in Python floats.

``FootIK._apply`` solves the legs batched in numpy (``legs_numpy`` there); for the small
groups the game makes (1-6 characters, 2-12 feet) a numpy call on a (F, 3) array costs 1-4 us
whatever F, and the leg solve is some seventy of them, while the same arithmetic on Python
floats costs about a sixth of that per foot. ``solve_legs`` is that arithmetic, formula for
formula the batched one (the same operations in the same order; the 3x3 products are
written out, so results agree to rounding, ~1e-15), for ``F <= SCALAR_MAX_FEET`` feet
(past that the batched solve is cheaper).
"""

from __future__ import annotations

import math

import numpy as np

SCALAR_MAX_FEET = 12  # up to 6 characters (measured: ~40 us a foot here against ~450-600 us for the batched solve)


def _norm(x, y, z, fallback=None):
    n = math.sqrt(x * x + y * y + z * z)
    if fallback is not None and not n > 1e-9:
        return fallback
    m = max(n, 1e-12)
    return x / m, y / m, z / m


def _cross(a, b):
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


def _delta_times(a, b, c, e, R):
    """basis(a, b) @ basis(c, e)^T @ R, basis(a, b) = the columns a, b, a x b (3x3 lists)."""
    n0, n1, n2 = a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]
    q0, q1, q2 = c[1] * e[2] - c[2] * e[1], c[2] * e[0] - c[0] * e[2], c[0] * e[1] - c[1] * e[0]
    a0, a1, a2 = a
    b0, b1, b2 = b
    c0, c1, c2 = c
    e0, e1, e2 = e
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    out = []
    for ai, bi, ni in ((a0, b0, n0), (a1, b1, n1), (a2, b2, n2)):
        d0 = ai * c0 + bi * e0 + ni * q0
        d1 = ai * c1 + bi * e1 + ni * q1
        d2 = ai * c2 + bi * e2 + ni * q2
        out.append((d0 * r00 + d1 * r10 + d2 * r20, d0 * r01 + d1 * r11 + d2 * r21, d0 * r02 + d1 * r12 + d2 * r22))
    return out


def solve_legs(P, Rm, goal, poles, mid_axis, l0s, l1s, soften):
    """Per foot f: P (F, 4, 3) hip, knee, ankle, toe positions (model, after the hips'
    shift), Rm (F, 4, 3, 3) their model rotations, goal (F, 3) the ankle goal (model),
    poles (F, 3), mid_axis (F, 3) the knee's bend axis in its own frame, l0s, l1s (F,) bone
    lengths, soften (F,). Returns R_up, R_lo (F, 3, 3), knee_n, ank_n (F, 3), reached (F,)."""
    F = len(goal)
    Pl = P.tolist()
    Rl = Rm[:, :2].tolist()
    gl = goal.tolist()
    pl = poles.tolist()
    ml = mid_axis.tolist()
    l0l, l1l, sl = l0s.tolist(), l1s.tolist(), soften.tolist()
    R_up = np.empty((F, 3, 3))
    R_lo = np.empty((F, 3, 3))
    knee_n = np.empty((F, 3))
    ank_n = np.empty((F, 3))
    reached = np.empty(F, dtype=bool)
    for f in range(F):
        (hx, hy, hz), (kx, ky, kz), (ax, ay, az), _ = Pl[f]
        R0, R1 = Rl[f]
        l0, l1 = l0l[f], l1l[f]
        gx, gy, gz = gl[f]
        dx, dy, dz = gx - hx, gy - hy, gz - hz
        L = math.sqrt(dx * dx + dy * dy + dz * dz)
        m = max(L, 1e-12)
        u = (dx / m, dy / m, dz / m)
        chain = l0 + l1
        da = chain * sl[f]
        ds = chain - da
        soft = (L > da) and (ds > 1e-12)
        if soft:
            alpha = (L - da) / ds
            Ls = da + ds - ds * (3.0 / (alpha + 3.0)) ** 4
        else:
            Ls = L
        lmin = abs(l0 - l1)
        Le = min(max(Ls, lmin), chain)
        reached[f] = (not soft) and (L <= chain * (1.0 + 1e-9)) and (L >= lmin * (1.0 - 1e-9))
        mx, my, mz = ml[f]
        axis_o = (R1[0][0] * mx + R1[0][1] * my + R1[0][2] * mz, R1[1][0] * mx + R1[1][1] * my + R1[1][2] * mz,
                  R1[2][0] * mx + R1[2][1] * my + R1[2][2] * mz)
        px, py, pz = pl[f]
        pu = px * u[0] + py * u[1] + pz * u[2]
        vx, vy, vz = px - pu * u[0], py - pu * u[1], pz - pu * u[2]
        vn = math.sqrt(vx * vx + vy * vy + vz * vz)
        if vn <= 1e-9:  # a hint along the hip-goal line: bend about the knee's own axis
            v = _norm(*_cross(axis_o, u), fallback=(0.0, 0.0, 1.0))
        else:
            m = max(vn, 1e-12)
            v = (vx / m, vy / m, vz / m)
        s = 0.5 * (l0 + l1 + Le)
        a_hip = 2.0 * math.atan2(math.sqrt(max((s - l0) * (s - Le), 0.0)), math.sqrt(max(s * (s - l1), 0.0)))
        ca, sa = math.cos(a_hip), math.sin(a_hip)
        thigh = (u[0] * ca + v[0] * sa, u[1] * ca + v[1] * sa, u[2] * ca + v[2] * sa)
        kn = (hx + thigh[0] * l0, hy + thigh[1] * l0, hz + thigh[2] * l0)
        an = (hx + u[0] * Le, hy + u[1] * Le, hz + u[2] * Le)
        shin = ((an[0] - kn[0]) / l1, (an[1] - kn[1]) / l1, (an[2] - kn[2]) / l1)
        axis_n = _cross(u, v)
        thigh_o = ((kx - hx) / l0, (ky - hy) / l0, (kz - hz) / l0)
        shin_o = ((ax - kx) / l1, (ay - ky) / l1, (az - kz) / l1)
        t = axis_o[0] * thigh_o[0] + axis_o[1] * thigh_o[1] + axis_o[2] * thigh_o[2]
        ax_t = _norm(axis_o[0] - t * thigh_o[0], axis_o[1] - t * thigh_o[1], axis_o[2] - t * thigh_o[2])
        t = axis_o[0] * shin_o[0] + axis_o[1] * shin_o[1] + axis_o[2] * shin_o[2]
        ax_s = _norm(axis_o[0] - t * shin_o[0], axis_o[1] - t * shin_o[1], axis_o[2] - t * shin_o[2])
        R_up[f] = _delta_times(thigh, axis_n, thigh_o, ax_t, R0)
        R_lo[f] = _delta_times(shin, axis_n, shin_o, ax_s, R1)
        knee_n[f] = kn
        ank_n[f] = an
    return R_up, R_lo, knee_n, ank_n, reached
