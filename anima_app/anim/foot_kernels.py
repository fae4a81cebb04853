"""The foot IK's per-foot arithmetic compiled with numba: the same results as its numpy form.

``FootIK`` (anim/foot_ik.py) is written batched in numpy over the F = 2N feet. On this
machine a numpy call costs about 1 us whatever its size, and one solve of method full is
some thousand of them: ~0.9 ms a frame however few characters there are, when the work
itself is a few microseconds a foot. These kernels are that arithmetic as plain loops over
the characters and their feet, compiled by numba (``cache=True``: compiled once per
machine, then loaded from numba's cache, which ``cache_dir()`` puts in the user's cache
folder rather than beside the installed package: a cache left in an installed package's
``__pycache__`` outlives ``pip uninstall`` and made the emptied folder shadow a later
editable install). Each kernel is one step of the solve with the
numpy step beside it in foot_ik.py, formula for formula the same operations in the same
order, so the two agree to rounding (tests/test_foot_ik_replay.py runs both on the recorded
frames and on the golden results, to 1e-9).

``ENABLED`` chooses the kernels (the default) or the numpy steps; ``ANIMA_FOOT_IK_JIT=0`` in
the environment starts with the numpy steps (for a machine where numba will not compile),
as does a Python without numba.
"""

from __future__ import annotations

import math
import os

import numpy as np


def cache_dir() -> str:
    """Where numba keeps the compiled kernels: ``NUMBA_CACHE_DIR`` if set, else
    ``$XDG_CACHE_HOME/anima/numba`` (``~/.cache/anima/numba``)."""
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return env
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "anima", "numba")


try:
    import numba
    from numba import njit

    if not numba.config.CACHE_DIR:   # (read when a cached function is decorated, below)
        numba.config.CACHE_DIR = cache_dir()
except ImportError:  # (numba is a dependency; without it the numpy steps run)
    njit = None

ENABLED = os.environ.get("ANIMA_FOOT_IK_JIT", "1") != "0" and njit is not None

_jit = njit(cache=True, nogil=True, error_model="numpy") if njit is not None else (lambda f: f)


# ---- small 3x3 helpers (matrices as (3, 3) arrays, written in place) ------------------------
@_jit
def _mm(a, b, out):
    """out = a @ b (out must not alias a or b)."""
    for r in range(3):
        a0, a1, a2 = a[r, 0], a[r, 1], a[r, 2]
        for c in range(3):
            out[r, c] = a0 * b[0, c] + a1 * b[1, c] + a2 * b[2, c]


@_jit
def _mtm(a, b, out):
    """out = a^T @ b."""
    for r in range(3):
        a0, a1, a2 = a[0, r], a[1, r], a[2, r]
        for c in range(3):
            out[r, c] = a0 * b[0, c] + a1 * b[1, c] + a2 * b[2, c]


@_jit
def _mmt(a, b, out):
    """out = a @ b^T."""
    for r in range(3):
        a0, a1, a2 = a[r, 0], a[r, 1], a[r, 2]
        for c in range(3):
            out[r, c] = a0 * b[c, 0] + a1 * b[c, 1] + a2 * b[c, 2]


@_jit
def _lerp_rot(a, b, t, out):
    """fastmath.lerp_rotation for one pair: a + (b - a) t, Gram-Schmidt on its first two
    columns, the third their cross product."""
    x0 = a[0, 0] + (b[0, 0] - a[0, 0]) * t
    y0 = a[1, 0] + (b[1, 0] - a[1, 0]) * t
    z0 = a[2, 0] + (b[2, 0] - a[2, 0]) * t
    x1 = a[0, 1] + (b[0, 1] - a[0, 1]) * t
    y1 = a[1, 1] + (b[1, 1] - a[1, 1]) * t
    z1 = a[2, 1] + (b[2, 1] - a[2, 1]) * t
    n = max(math.sqrt(x0 * x0 + y0 * y0 + z0 * z0), 1e-12)
    ax, ay, az = x0 / n, y0 / n, z0 / n
    d = ax * x1 + ay * y1 + az * z1
    bx, by, bz = x1 - d * ax, y1 - d * ay, z1 - d * az
    n = max(math.sqrt(bx * bx + by * by + bz * bz), 1e-12)
    bx, by, bz = bx / n, by / n, bz / n
    out[0, 0], out[0, 1], out[0, 2] = ax, bx, ay * bz - az * by
    out[1, 0], out[1, 1], out[1, 2] = ay, by, az * bx - ax * bz
    out[2, 0], out[2, 1], out[2, 2] = az, bz, ax * by - ay * bx


@_jit
def _quat(m, out):
    """fastmath.matrix_to_quat for one matrix (Shepperd: the largest of 4x^2, 4y^2, 4z^2,
    4w^2 picks the candidate, the first on a tie), w >= 0, unit."""
    m00, m01, m02 = m[0, 0], m[0, 1], m[0, 2]
    m10, m11, m12 = m[1, 0], m[1, 1], m[1, 2]
    m20, m21, m22 = m[2, 0], m[2, 1], m[2, 2]
    tx = 1.0 + m00 - m11 - m22
    ty = 1.0 - m00 + m11 - m22
    tz = 1.0 - m00 - m11 + m22
    tw = 1.0 + m00 + m11 + m22
    k = 0
    best = tx
    if ty > best:
        k, best = 1, ty
    if tz > best:
        k, best = 2, tz
    if tw > best:
        k = 3
    if k == 0:
        x, y, z, w = tx, m01 + m10, m02 + m20, m21 - m12
    elif k == 1:
        x, y, z, w = m01 + m10, ty, m12 + m21, m02 - m20
    elif k == 2:
        x, y, z, w = m02 + m20, m12 + m21, tz, m10 - m01
    else:
        x, y, z, w = m21 - m12, m02 - m20, m10 - m01, tw
    s = (-1.0 if w < 0.0 else 1.0) / math.sqrt(x * x + y * y + z * z + w * w)
    out[0], out[1], out[2], out[3] = x * s, y * s, z * s, w * s


@_jit
def _unit(x, y, z):
    m = max(math.sqrt(x * x + y * y + z * z), 1e-12)
    return x / m, y / m, z / m


@_jit
def _delta_times(a0, a1, a2, b0, b1, b2, c0, c1, c2, e0, e1, e2, R, out):
    """basis(a, b) @ basis(c, e)^T @ R into out (basis(a, b): the columns a, b, a x b), the
    products written out (FootIK._legs_numpy's ``basis(bone_n, axis_n) @ basis_rows(...)``)."""
    n0, n1, n2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    q0, q1, q2 = c1 * e2 - c2 * e1, c2 * e0 - c0 * e2, c0 * e1 - c1 * e0
    for r in range(3):
        if r == 0:
            ai, bi, ni = a0, b0, n0
        elif r == 1:
            ai, bi, ni = a1, b1, n1
        else:
            ai, bi, ni = a2, b2, n2
        d0 = ai * c0 + bi * e0 + ni * q0
        d1 = ai * c1 + bi * e1 + ni * q1
        d2 = ai * c2 + bi * e2 + ni * q2
        out[r, 0] = d0 * R[0, 0] + d1 * R[1, 0] + d2 * R[2, 0]
        out[r, 1] = d0 * R[0, 1] + d1 * R[1, 1] + d2 * R[2, 1]
        out[r, 2] = d0 * R[0, 2] + d1 * R[1, 2] + d2 * R[2, 2]


@_jit
def _leg(P, R0, R1, gx, gy, gz, px, py, pz, mx, my, mz, l0, l1, soften, R_up, R_lo, kn, an):
    """FootIK._legs_numpy for one foot: P (4, 3) hip, knee, ankle, toe (model, shifted),
    R0, R1 the thigh's and shin's model rotations, the goal, the pole, the knee's axis in its
    own frame, the bone lengths and soften. Writes R_up, R_lo, kn, an; returns reached."""
    hx, hy, hz = P[0, 0], P[0, 1], P[0, 2]
    kx, ky, kz = P[1, 0], P[1, 1], P[1, 2]
    ax, ay, az = P[2, 0], P[2, 1], P[2, 2]
    dx, dy, dz = gx - hx, gy - hy, gz - hz
    L = math.sqrt(dx * dx + dy * dy + dz * dz)
    m = max(L, 1e-12)
    u0, u1, u2 = dx / m, dy / m, dz / m
    chain = l0 + l1
    da = chain * soften
    ds = chain - da
    soft = (L > da) and (ds > 1e-12)
    if soft:
        alpha = (L - da) / ds
        Ls = da + ds - ds * (3.0 / (alpha + 3.0)) ** 4
    else:
        Ls = L
    lmin = abs(l0 - l1)
    Le = min(max(Ls, lmin), chain)
    reached = (not soft) and (L <= chain * (1.0 + 1e-9)) and (L >= lmin * (1.0 - 1e-9))
    ox = R1[0, 0] * mx + R1[0, 1] * my + R1[0, 2] * mz
    oy = R1[1, 0] * mx + R1[1, 1] * my + R1[1, 2] * mz
    oz = R1[2, 0] * mx + R1[2, 1] * my + R1[2, 2] * mz
    pu = px * u0 + py * u1 + pz * u2
    vx, vy, vz = px - pu * u0, py - pu * u1, pz - pu * u2
    vn = math.sqrt(vx * vx + vy * vy + vz * vz)
    if vn <= 1e-9:  # a hint along the hip-goal line: bend about the knee's own axis
        cx, cy, cz = oy * u2 - oz * u1, oz * u0 - ox * u2, ox * u1 - oy * u0
        cn = math.sqrt(cx * cx + cy * cy + cz * cz)
        if cn > 1e-9:
            v0, v1, v2 = _unit(cx, cy, cz)
        else:
            v0, v1, v2 = 0.0, 0.0, 1.0
    else:
        mv = max(vn, 1e-12)
        v0, v1, v2 = vx / mv, vy / mv, vz / mv
    s = 0.5 * (l0 + l1 + Le)
    a_hip = 2.0 * math.atan2(math.sqrt(max((s - l0) * (s - Le), 0.0)), math.sqrt(max(s * (s - l1), 0.0)))
    ca, sa = math.cos(a_hip), math.sin(a_hip)
    t0, t1, t2 = u0 * ca + v0 * sa, u1 * ca + v1 * sa, u2 * ca + v2 * sa
    kn[0], kn[1], kn[2] = hx + t0 * l0, hy + t1 * l0, hz + t2 * l0
    an[0], an[1], an[2] = hx + u0 * Le, hy + u1 * Le, hz + u2 * Le
    s0, s1, s2 = (an[0] - kn[0]) / l1, (an[1] - kn[1]) / l1, (an[2] - kn[2]) / l1
    n0, n1, n2 = u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0
    to0, to1, to2 = (kx - hx) / l0, (ky - hy) / l0, (kz - hz) / l0
    so0, so1, so2 = (ax - kx) / l1, (ay - ky) / l1, (az - kz) / l1
    t = ox * to0 + oy * to1 + oz * to2
    at0, at1, at2 = _unit(ox - t * to0, oy - t * to1, oz - t * to2)
    t = ox * so0 + oy * so1 + oz * so2
    as0, as1, as2 = _unit(ox - t * so0, oy - t * so1, oz - t * so2)
    _delta_times(t0, t1, t2, n0, n1, n2, to0, to1, to2, at0, at1, at2, R0, R_up)
    _delta_times(s0, s1, s2, n0, n1, n2, so0, so1, so2, as0, as1, as2, R1, R_lo)
    return reached


@_jit
def apply_pose(model, lrot, ltr, W, goals, rots, rw, hips, poles, zero, mid_axis, l0s, l1s, soften, leg8,
               shift_idx, extra_k, extra_j, upper_par, hips_j, hips_par, keep_R, reached):
    """FootIK._apply for every character: the body shifted by the hips offset, the legs
    solved to the goals (world), the feet turned to their goal rotations by the rotation
    weights, the toes carried (or kept: ``keep_R`` (F, 3, 3), a heel-off's pivot turn where
    its [0, 0] is finite), joints below the toes with the foot; ``model`` (N, J, 4, 4) and
    the local rotations / translations written in place, ``reached`` (F,) out. ``zero``
    (N,): characters at weight 0, left exactly as they are (their legs still solved for
    ``reached``). ``extra_k``, ``extra_j``: the (foot side, joint) pairs below the toes."""
    N = model.shape[0]
    P = np.empty((4, 3))
    gm = np.empty(3)
    R_up = np.empty((2, 3, 3))
    R_lo = np.empty((2, 3, 3))
    R_ft = np.empty((2, 3, 3))
    R_to = np.empty((2, 3, 3))
    to_toe = np.empty((2, 3, 3))
    kn = np.empty((2, 3))
    an = np.empty((2, 3))
    tn = np.empty((2, 3))
    hip = np.empty((2, 3))
    ank0 = np.empty((2, 3))
    A = np.empty((3, 3))
    B = np.empty((3, 3))
    C = np.empty((3, 3))
    q = np.empty(4)
    for i in range(N):
        h = hips[i]
        s0, s1, s2 = W[i, 1, 0] * h, W[i, 1, 1] * h, W[i, 1, 2] * h  # world up in model space, times the offset
        t0, t1, t2 = W[i, 0, 3], W[i, 1, 3], W[i, 2, 3]
        for k in range(2):
            f = 2 * i + k
            for j in range(4):
                jj = leg8[4 * k + j]
                P[j, 0] = model[i, jj, 0, 3] + s0
                P[j, 1] = model[i, jj, 1, 3] + s1
                P[j, 2] = model[i, jj, 2, 3] + s2
            ex, ey, ez = goals[f, 0] - t0, goals[f, 1] - t1, goals[f, 2] - t2
            for c in range(3):  # the goal in model space: R^T (goal - t)
                gm[c] = ex * W[i, 0, c] + ey * W[i, 1, c] + ez * W[i, 2, c]
            j0, j1, j2, j3 = leg8[4 * k], leg8[4 * k + 1], leg8[4 * k + 2], leg8[4 * k + 3]
            Rm0 = model[i, j0, :3, :3]
            Rm1 = model[i, j1, :3, :3]
            Rm2 = model[i, j2, :3, :3]
            Rm3 = model[i, j3, :3, :3]
            reached[f] = _leg(P, Rm0, Rm1, gm[0], gm[1], gm[2], poles[f, 0], poles[f, 1], poles[f, 2],
                              mid_axis[f, 0], mid_axis[f, 1], mid_axis[f, 2], l0s[f], l1s[f], soften[f],
                              R_up[k], R_lo[k], kn[k], an[k])
            # the foot: its goal rotation (world -> model) by the rotation weight, from the FK foot
            _mtm(W[i, :3, :3], rots[f], A)
            w = rw[f]
            if w >= 1.0:
                R_ft[k] = A
            elif w <= 0.0:
                R_ft[k] = Rm2
            else:
                _lerp_rot(Rm2, A, w, R_ft[k])
            _mmt(R_ft[k], Rm2, to_toe[k])
            _mm(to_toe[k], Rm3, R_to[k])
            if math.isfinite(keep_R[f, 0, 0]):  # heel-off: the toes keep their turn from before the pivot
                _mtm(W[i, :3, :3], keep_R[f], B)  # Rw^T R_piv
                _mm(B, W[i, :3, :3], C)  # ... @ Rw
                _mtm(C, R_to[k], B)
                R_to[k] = B
            for c in range(3):
                tn[k, c] = an[k, c] + (to_toe[k, c, 0] * (P[3, 0] - P[2, 0]) + to_toe[k, c, 1] * (P[3, 1] - P[2, 1])
                                       + to_toe[k, c, 2] * (P[3, 2] - P[2, 2]))
                hip[k, c] = P[0, c]
                ank0[k, c] = P[2, c]
        if zero[i]:  # weight 0: FK exactly
            continue
        for j in shift_idx:  # the body moves with the hips
            model[i, j, 0, 3] += s0
            model[i, j, 1, 3] += s1
            model[i, j, 2, 3] += s2
        for e in range(len(extra_j)):  # joints below the toes follow the foot
            k, jj = extra_k[e], extra_j[e]
            _mm(to_toe[k], model[i, jj, :3, :3], A)
            model[i, jj, :3, :3] = A
            r0 = model[i, jj, 0, 3] - ank0[k, 0]
            r1 = model[i, jj, 1, 3] - ank0[k, 1]
            r2 = model[i, jj, 2, 3] - ank0[k, 2]
            for c in range(3):
                model[i, jj, c, 3] = (to_toe[k, c, 0] * r0 + to_toe[k, c, 1] * r1 + to_toe[k, c, 2] * r2) + an[k, c]
        for k in range(2):
            j0, j1, j2, j3 = leg8[4 * k], leg8[4 * k + 1], leg8[4 * k + 2], leg8[4 * k + 3]
            model[i, j0, :3, :3] = R_up[k]
            model[i, j1, :3, :3] = R_lo[k]
            model[i, j2, :3, :3] = R_ft[k]
            model[i, j3, :3, :3] = R_to[k]
            for c in range(3):
                model[i, j0, c, 3] = hip[k, c]
                model[i, j1, c, 3] = kn[k, c]
                model[i, j2, c, 3] = an[k, c]
                model[i, j3, c, 3] = tn[k, c]
        # local rotations: parent^T @ child, as quaternions
        for k in range(2):
            j0, j1, j2 = leg8[4 * k], leg8[4 * k + 1], leg8[4 * k + 2]
            _mtm(model[i, upper_par[k], :3, :3], R_up[k], A)
            _quat(A, q)
            lrot[i, j0] = q
            _mtm(R_up[k], R_lo[k], A)
            _quat(A, q)
            lrot[i, j1] = q
            _mtm(R_lo[k], R_ft[k], A)
            _quat(A, q)
            lrot[i, j2] = q
        if hips_par >= 0:
            pm = model[i, hips_par, :3, :3]
            for c in range(3):
                num = s0 * pm[0, c] + s1 * pm[1, c] + s2 * pm[2, c]
                den = pm[0, c] * pm[0, c] + pm[1, c] * pm[1, c] + pm[2, c] * pm[2, c]
                ltr[i, hips_j, c] += num / den
        else:
            ltr[i, hips_j, 0] += s0
            ltr[i, hips_j, 1] += s1
            ltr[i, hips_j, 2] += s2


# ---- what every method reads from the frame's FK pose ------------------------------------------
@_jit
def gather_frame(model, W, leg8, G, Pw, Rf_anim):
    """foot_ik._Frame's gathering: the leg joints' model matrices G (F, 4, 4, 4) (upper,
    lower, foot, toes), their world positions Pw (F, 4, 3), the animated foot's world
    rotation Rf_anim (F, 3, 3)."""
    N = model.shape[0]
    for i in range(N):
        for k in range(2):
            f = 2 * i + k
            for j in range(4):
                jj = leg8[4 * k + j]
                G[f, j] = model[i, jj]
                x, y, z = model[i, jj, 0, 3], model[i, jj, 1, 3], model[i, jj, 2, 3]
                for c in range(3):
                    Pw[f, j, c] = (x * W[i, c, 0] + y * W[i, c, 1] + z * W[i, c, 2]) + W[i, c, 3]
            jf = leg8[4 * k + 2]
            for r in range(3):
                for c in range(3):
                    Rf_anim[f, r, c] = (W[i, r, 0] * model[i, jf, 0, c] + W[i, r, 1] * model[i, jf, 1, c]
                                        + W[i, r, 2] * model[i, jf, 2, c])


@_jit
def knee_poles(G, knee_fwd, poles):
    """The knee hints (model space): each thigh's rotation times its knee's forward (F, 3)."""
    for f in range(G.shape[0]):
        for r in range(3):
            poles[f, r] = (G[f, 0, r, 0] * knee_fwd[f, 0] + G[f, 0, r, 1] * knee_fwd[f, 1]
                           + G[f, 0, r, 2] * knee_fwd[f, 2])


# ---- method full, steps 1-2: locks, headings, turn steps, cast origins ------------------------
@_jit
def full_pre(Pw, W, Rf_anim, c, fresh_n, dt, toe_move, hold_yaw_steps,
             locked, lock_xz, lock_h, lock_rel, unlock_t, blend_t, turn_step, hold_h, hold_xz,
             stance_locking, lock_dist, unlock, lock, steps, step_dist, step_angle, hold_cos, hold_sin,
             step_time, blend_time, reuse_p, raise2,
             stay, new_lock, reuse, hxz, rel, rf, h, yaw, q2, o2):
    """FootIK._full steps 1 and 2 (up to the first casts) for every foot; the state arrays
    (locked ... hold_xz) are read, and turn_step, blend_t, unlock_t and hold_h updated, as
    there. Writes stay, new_lock, reuse, hxz, rel (the toes about the ankle, xz), rf (the
    animated foot turned to a held heading), h (heading, (F, 3)), yaw, the casts' box
    quaternions q2 and origins o2 (2F rows: the ankles, then the toes).
    ``hold_yaw_steps``: turnSteps on for some character of the group."""
    F = c.shape[0]
    hx = np.empty(F)
    hz = np.empty(F)
    hd = np.empty((F, 3))
    lock_ok = np.empty(F, dtype=np.bool_)
    any_yh = False
    for f in range(F):
        lock_ok[f] = stance_locking[f] and not fresh_n[f // 2]
        dx, dz = Pw[f, 2, 0] - lock_xz[f, 0], Pw[f, 2, 2] - lock_xz[f, 1]
        far = dx * dx + dz * dz > lock_dist[f] ** 2
        stay[f] = locked[f] and lock_ok[f] and (c[f] < unlock[f]) and not far
        for k in range(3):
            hd[f, k] = Pw[f, 3, k] - Pw[f, 2, k]
        m_ = math.sqrt(hd[f, 0] ** 2 + hd[f, 2] ** 2)
        hxz[f] = m_
        if m_ > 1e-4:
            m = max(m_, 1e-12)
            hx[f], hz[f] = hd[f, 0] / m, hd[f, 2] / m
        else:  # a foot pointing straight down: the character's forward
            i = f // 2
            fx, fz = W[i, 0, 2], W[i, 2, 2]
            n = math.sqrt(fx * fx + 0.0 * 0.0 + fz * fz)
            if n > 1e-9:
                m = max(n, 1e-12)
                hx[f], hz[f] = fx / m, fz / m
            else:
                hx[f], hz[f] = 0.0, 1.0
        if hold_yaw_steps and stay[f] and steps[f]:
            any_yh = True
    rf[:] = Rf_anim
    go = np.zeros(F, dtype=np.bool_)
    if any_yh:
        cs = np.empty(F)
        sn = np.empty(F)
        urge = np.empty(F)
        want = np.empty(F, dtype=np.bool_)
        yh = np.empty(F, dtype=np.bool_)
        for f in range(F):
            yh[f] = stay[f] and steps[f]
            gx, gz = hold_h[f, 0], hold_h[f, 1]
            if yh[f]:
                cs[f], sn[f] = gx * hx[f] + gz * hz[f], gx * hz[f] - gz * hx[f]
            else:
                cs[f], sn[f] = 1.0, 0.0
            dist = math.hypot(Pw[f, 2, 0] - hold_xz[f, 0], Pw[f, 2, 2] - hold_xz[f, 1])
            urge[f] = max(dist / step_dist[f], abs(math.atan2(sn[f], cs[f])) / step_angle[f])
            want[f] = yh[f] and (c[f] <= lock[f]) and (urge[f] > 1.0)
        for i in range(F // 2):  # one foot steps at a time (foot_step.step_starts)
            f0, f1 = 2 * i, 2 * i + 1
            u0 = urge[f0] if want[f0] else 0.0
            u1 = urge[f1] if want[f1] else 0.0
            go[f0] = (yh[f0] and u0 > 1.0) and yh[f1] and (u0 >= u1)
            go[f1] = (yh[f1] and u1 > 1.0) and yh[f0] and (u1 > u0)
        for f in range(F):
            if go[f]:
                stay[f] = False
                cs[f], sn[f] = 1.0, 0.0
            if cs[f] < hold_cos[f]:
                cs[f], sn[f] = hold_cos[f], math.copysign(hold_sin[f], sn[f])
            cc, ss = cs[f], sn[f]
            x, z = hx[f], hz[f]
            hx[f], hz[f] = x * cc + z * ss, z * cc - x * ss
            hold_h[f, 0], hold_h[f, 1] = hx[f], hz[f]
            d0, d1, d2 = hd[f, 0], hd[f, 1], hd[f, 2]
            hd[f, 0] = cc * d0 + 0.0 * d1 + ss * d2
            hd[f, 2] = -ss * d0 + 0.0 * d1 + cc * d2
            for k in range(3):
                a0, a1, a2 = Rf_anim[f, 0, k], Rf_anim[f, 1, k], Rf_anim[f, 2, k]
                rf[f, 0, k] = cc * a0 + 0.0 * a1 + ss * a2
                rf[f, 2, k] = -ss * a0 + 0.0 * a1 + cc * a2
    for f in range(F):
        let_go = locked[f] and not stay[f]
        if let_go:  # a turn step takes stepTime, any other letting-go unlockBlendTime
            turn_step[f] = go[f]
            blend_t[f] = step_time[f] if turn_step[f] else blend_time[f]
            unlock_t[f] = 0.0
        else:
            unlock_t[f] = unlock_t[f] + dt
        new_lock[f] = lock_ok[f] and not locked[f] and (c[f] <= lock[f]) and (unlock_t[f] >= blend_t[f])
        turned = hx[f] * lock_h[f, 0] + hz[f] * lock_h[f, 1] < 0.99
        rel[f, 0], rel[f, 1] = hd[f, 0], hd[f, 2]
        dx, dz = rel[f, 0] - lock_rel[f, 0], rel[f, 1] - lock_rel[f, 1]
        moved = dx * dx + dz * dz > toe_move ** 2
        reuse[f] = stay[f] and reuse_p[f] and not turned and not moved
        x = lock_h[f, 0] if reuse[f] else hx[f]
        z = lock_h[f, 1] if reuse[f] else hz[f]
        h[f, 0], h[f, 1], h[f, 2] = x, 0.0, z
        yw = math.atan2(x, z)
        yaw[f] = yw
        sy, cy = math.sin(0.5 * yw), math.cos(0.5 * yw)
        for r in (f, F + f):
            q2[r, 0], q2[r, 1], q2[r, 2], q2[r, 3] = 0.0, sy, 0.0, cy
        for k in range(3):
            o2[f, k] = Pw[f, 2, k]
            o2[F + f, k] = Pw[f, 3, k]
        if stay[f]:  # a held foot looks where it is held, not where the animation has it
            o2[f, 0], o2[f, 2] = lock_xz[f, 0], lock_xz[f, 1]
            o2[F + f, 0], o2[F + f, 2] = lock_xz[f, 0] + rel[f, 0], lock_xz[f, 1] + rel[f, 1]
    for r in range(2 * F):
        o2[r, 1] += raise2[r]


@_jit
def _tilt_quat(hx, hz, pitch, roll, yaw, out):
    """foot_ik._tilt_quat for one foot."""
    hp, hr, hy = 0.5 * pitch, 0.5 * roll, 0.5 * yaw
    sp, cp, sr, cr, sy, cy = math.sin(hp), math.cos(hp), math.sin(hr), math.cos(hr), math.sin(hy), math.cos(hy)
    c2, s2 = math.cos(pitch), math.sin(pitch)
    rx, ry, rz = hx * c2 * sr, s2 * sr, hz * c2 * sr
    px, pz = -hz * sp, hx * sp
    mx = cr * px + rx * cp + ry * pz
    my = -(rx * pz) + ry * cp + rz * px
    mz = cr * pz - ry * px + rz * cp
    mw = cr * cp - rx * px - rz * pz
    out[0], out[1], out[2], out[3] = mx * cy - mz * sy, mw * sy + my * cy, mx * sy + mz * cy, mw * cy - my * sy


@_jit
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@_jit
def _nmin(a, b):
    """np.minimum of two floats (NaN if either is)."""
    if a != a or b != b:
        return math.nan
    return min(a, b)


@_jit
def _fmax(a, b):
    """np.fmax of two floats (the other where one is NaN)."""
    if a != a:
        return b
    if b != b:
        return a
    return max(a, b)


# ---- method full, steps 2-4: the ground under the boxes, its tilt, the mid-foot casts --------
@_jit
def full_mid(o2, hits, half_up2, hxz, h, yaw, c, fresh_n, need, reuse,
             foot_len, max_fld, max_rot, roll_p, rate, adaptive, ang_s,
             g2, hang, s_out, om, planar, mid, box_q):
    """FootIK._full from the ankle and toes casts (``hits``: 2F rows of FootCaster.box_rows:
    time of impact, witness, normal, collider) to the mid-foot casts: the contact heights
    g2, the smoothed ground pitch and roll (``ang_s`` (F, 2), updated in place), the
    smoothing rate s_out, hang (toes over a drop), the mid casts' origins om, boxes box_q
    (zero where not cast) and rows mid; planar: both hits on one plane of one collider (the
    mid cast's answer known)."""
    F = c.shape[0]
    for r in range(2 * F):  # _contact_height
        toi = hits[r, 0]
        lowest = o2[r, 1] - toi - half_up2[r]
        ny = hits[r, 5]
        ok = ny > 0.5
        plane = hits[r, 2] - ((hits[r, 4] * (o2[r, 0] - hits[r, 1]) + hits[r, 6] * (o2[r, 2] - hits[r, 3]))
                              / (ny if ok else 1.0))
        g = min(plane, lowest) if ok else lowest
        g2[r] = g if toi < math.inf else math.nan
    for f in range(F):
        fT = F + f
        hA, hT = math.isfinite(g2[f]), math.isfinite(g2[fT])
        hx, hz = h[f, 0], h[f, 2]
        both = hA and hT
        rise = g2[fT] - g2[f] if both else 0.0
        ok = both and (abs(math.hypot(hxz[f], rise) - foot_len[f]) <= max_fld[f])
        pitch = _clip(math.atan2(rise, max(hxz[f], 1e-6)) if ok else 0.0, -max_rot[f], max_rot[f])
        hang[f] = both and not ok and (rise < 0.0)
        s0 = hits[f, 4] if hA else 0.0
        s1 = hits[f, 5] if hA else 0.0
        s2 = hits[f, 6] if hA else 0.0
        if hT:
            s0, s1, s2 = s0 + hits[fT, 4], s1 + hits[fT, 5], s2 + hits[fT, 6]
        else:
            s0, s1, s2 = s0 + 0.0, s1 + 0.0, s2 + 0.0
        side_n = -s0 * hz + s2 * hx  # normal . (h x up)
        up_n = s1 > 0.5 * math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        roll = _clip(math.atan2(side_n, max(s1, 1e-9)) if (roll_p[f] and up_n) else 0.0, -max_rot[f], max_rot[f])
        s = rate[f]
        if adaptive[f]:
            s = 1.0 - (1.0 - s) * _clip(c[f] * 4.0, 0.0, 1.0)
        s_out[f] = s
        if not reuse[f]:
            if fresh_n[f // 2]:
                pa, pr = pitch, roll
            else:
                pa, pr = ang_s[f, 0], ang_s[f, 1]
            ang_s[f, 0] = pa + (pitch - pa) * s
            ang_s[f, 1] = pr + (roll - pr) * s
        for k in range(3):
            om[f, k] = 0.5 * (o2[f, k] + o2[fT, k])
        # both hits on one plane of one collider: the mid cast's answer is that plane's height
        ny = hits[f, 5] if hA else 1.0
        on0 = abs(hits[f, 2] - (hits[f, 4] * (o2[f, 0] - hits[f, 1]) + hits[f, 6] * (o2[f, 2] - hits[f, 3])) / ny
                  - g2[f]) < 1e-3
        on1 = abs(hits[f, 2] - (hits[f, 4] * (o2[fT, 0] - hits[f, 1]) + hits[f, 6] * (o2[fT, 2] - hits[f, 3])) / ny
                  - g2[fT]) < 1e-3
        dn = max(max(abs(hits[f, 4] - hits[fT, 4]), abs(hits[f, 5] - hits[fT, 5])), abs(hits[f, 6] - hits[fT, 6]))
        planar[f] = (both and hits[f, 7] == hits[fT, 7] and hits[f, 7] >= 0 and hits[f, 5] > 0.5 and dn < 1e-4
                     and on0 and on1)
        mid[f] = need[f] and not planar[f]
        if mid[f]:
            _tilt_quat(hx, hz, ang_s[f, 0], ang_s[f, 1], yaw[f], box_q[f])
        else:
            box_q[f, 0], box_q[f, 1], box_q[f, 2], box_q[f, 3] = 0.0, 0.0, 0.0, 0.0


@_jit
def _toe_end(f, Pw, W, G, ball_t, fwd_t, toes_half_z, r_goal, Rf_anim, out):
    """FootIK._toe_end for foot f: the toes' end from the ankle, turned with the foot's goal."""
    i = f // 2
    # tip_a = (toe - a) + (R_f @ Rm3) @ (ball_t + fwd_t * half_z)
    v0 = ball_t[f, 0] + fwd_t[f, 0] * toes_half_z
    v1 = ball_t[f, 1] + fwd_t[f, 1] * toes_half_z
    v2 = ball_t[f, 2] + fwd_t[f, 2] * toes_half_z
    tip = np.empty(3)
    for r in range(3):
        m0 = W[i, r, 0] * G[f, 3, 0, 0] + W[i, r, 1] * G[f, 3, 1, 0] + W[i, r, 2] * G[f, 3, 2, 0]
        m1 = W[i, r, 0] * G[f, 3, 0, 1] + W[i, r, 1] * G[f, 3, 1, 1] + W[i, r, 2] * G[f, 3, 2, 1]
        m2 = W[i, r, 0] * G[f, 3, 0, 2] + W[i, r, 1] * G[f, 3, 1, 2] + W[i, r, 2] * G[f, 3, 2, 2]
        tip[r] = (Pw[f, 3, r] - Pw[f, 2, r]) + (m0 * v0 + m1 * v1 + m2 * v2)
    rg, ra = r_goal[f], Rf_anim[f]
    for r in range(3):  # (r_goal @ Rf_anim^T) @ tip
        d0 = rg[r, 0] * ra[0, 0] + rg[r, 1] * ra[0, 1] + rg[r, 2] * ra[0, 2]
        d1 = rg[r, 0] * ra[1, 0] + rg[r, 1] * ra[1, 1] + rg[r, 2] * ra[1, 2]
        d2 = rg[r, 0] * ra[2, 0] + rg[r, 1] * ra[2, 1] + rg[r, 2] * ra[2, 2]
        out[f, r] = d0 * tip[0] + d1 * tip[1] + d2 * tip[2]


# ---- method full, steps 4-8: the ground under the sole, the goals, the locks ------------------
@_jit
def full_post(o2, hits, g2, half_up2, half_z2, hang, om, hits_mid, ang_s, ankle_half_y, planar, need, reuse, c,
              stance_rot, h, rf, sole, fwd_side, back_tip_p, half_x, Rf_anim, W, fresh_n, s_rate, a_lift_lock,
              Pw, G, ball_t, fwd_t, toes_half_z, sole_mid, sole_half, step_height, stance_locking,
              stay, new_lock, rel,
              y_s, lock_g, hold_room, hold_rot, hold_xz, lock_xz, hold_h, hold_tip, unlock_t, blend_t,
              lock_pos, lock_rot, turn_step, lock_h, lock_rel, locked,
              goals, rots, stepping, flat, offs, tip_ws):
    """FootIK._full steps 4 (from the mid casts) to 8 for every foot: the goals (F, 3) and
    goal rotations (F, 3, 3), stepping, flat (the animated sole's floor), offs (each goal's
    offset from the animated ankle) and, for the feet that lock now, the toes' end from the
    ankle ``tip_ws`` (their probe rays are cast by the caller); the state arrays updated as
    there. Returns whether any foot locks now."""
    F = c.shape[0]
    any_stay = False
    any_room = False
    any_new = False
    for f in range(F):
        any_stay = any_stay or stay[f]
        any_room = any_room or (stay[f] and hold_room[f] < math.inf)
        any_new = any_new or new_lock[f]
    r_goal = np.empty((F, 3, 3))
    T = np.empty((3, 3))
    live = np.empty((F, 3))
    support = np.empty(F)
    found = np.empty(F, dtype=np.bool_)
    sole0 = np.empty((F, 2))
    y = np.empty(F)
    g3 = np.empty(5)
    for f in range(F):
        fT = F + f
        i = f // 2
        hx, hz = h[f, 0], h[f, 2]
        # the mid cast's ground: the turned box's bottom face at impact
        cp, cr = math.cos(ang_s[f, 0]), math.cos(ang_s[f, 1])
        gM = om[f, 1] - hits_mid[f, 0] - abs(cp * cr) * ankle_half_y[f] if hits_mid[f, 0] < math.inf else math.nan
        if planar[f] and need[f]:
            gM = 0.5 * (g2[f] + g2[fT])
        # the ground under the boxes' far edges (behind the heel, past the toes)
        for r, sign in ((f, -1.0), (fT, 1.0)):
            hit = math.isfinite(g2[r])
            if hit and hits[r, 5] > 0.5:
                slope = -(hits[r, 4] * hx + hits[r, 6] * hz) / (hits[r, 5] if hit else 1.0)
            else:
                slope = 0.0
            lowest = o2[r, 1] - hits[r, 0] - half_up2[r]
            ge = _nmin(g2[r] + max(slope * sign, 0.0) * half_z2[0 if r == f else 1, f], lowest)
            if r == f:
                g_back = ge
            else:
                g_tip = ge
        if reuse[f]:
            for k in range(5):
                g3[k] = lock_g[f, k]
        else:
            g3[0] = g2[f]
            g3[1] = math.nan if hang[f] else g2[fT]
            g3[2] = gM
            g3[3] = g_back
            g3[4] = math.nan if hang[f] else g_tip
        # 5. the goal rotation: the animated foot tilted with the ground, by the rotation weight
        rw = (1.0 - c[f]) if stance_rot[f] else c[f]
        aw0, aw1 = ang_s[f, 0] * rw, ang_s[f, 1] * rw
        c_p, s_p, c_r, s_r = math.cos(aw0), math.sin(aw0), math.cos(aw1), math.sin(aw1)
        # foot_ik._tilt: pitch about the heading's side, roll about the pitched forward (its
        # products with h's zero y dropped)
        f1x, f1y, f1z = hx * c_p, s_p, hz * c_p
        u1x, u1z = -(hx * s_p), -(hz * s_p)
        u2x, u2y, u2z = u1x * c_r + -hz * s_r, c_p * c_r, u1z * c_r + hx * s_r
        s2x, s2y, s2z = -hz * c_r - u1x * s_r, -(c_p * s_r), hx * c_r - u1z * s_r
        T[0, 0], T[0, 1], T[0, 2] = f1x * hx + s2x * -hz, u2x, f1x * hz + s2x * hx
        T[1, 0], T[1, 1], T[1, 2] = f1y * hx + s2y * -hz, u2y, f1y * hz + s2y * hx
        T[2, 0], T[2, 1], T[2, 2] = f1z * hx + s2z * -hz, u2z, f1z * hz + s2z * hx
        _mm(T, rf[f], r_goal[f])
        # 6. the ankle height that rests the turned sole on the highest ground under it
        g0, g1, g2_ = r_goal[f, 1, 0], r_goal[f, 1, 1], r_goal[f, 1, 2]  # the goal's row of world up
        sy0 = g0 * sole[f, 0, 0] + g1 * sole[f, 1, 0] + g2_ * sole[f, 2, 0]
        sy1 = g0 * sole[f, 0, 1] + g1 * sole[f, 1, 1] + g2_ * sole[f, 2, 1]
        fy = g0 * fwd_side[f, 0, 0] + g1 * fwd_side[f, 1, 0] + g2_ * fwd_side[f, 2, 0]
        wy = abs(g0 * fwd_side[f, 0, 1] + g1 * fwd_side[f, 1, 1] + g2_ * fwd_side[f, 2, 1])
        for k in range(2):
            sole0[f, k] = (Rf_anim[f, 1, 0] * sole[f, 0, k] + Rf_anim[f, 1, 1] * sole[f, 1, k]
                           + Rf_anim[f, 1, 2] * sole[f, 2, k])
        bt0, bt1 = sy0 + fy * back_tip_p[f, 0], sy1 + fy * back_tip_p[f, 1]
        w0, w1 = wy * half_x[f, 0], wy * half_x[f, 1]
        e0 = _fmax(g3[0] - sy0, g3[3] - bt0) + w0
        e1 = _fmax(g3[1] - sy1, g3[4] - bt1) + w1
        sup = _fmax(_fmax(e0, e1), g3[2] - 0.5 * (sy0 + sy1) + w0)
        support[f] = sup
        fl = W[i, 1, 3] - min(sole0[f, 0], sole0[f, 1])
        flat[f] = fl
        fd = math.isfinite(sup)
        found[f] = fd
        target = sup - fl if fd else 0.0
        # 7. smoothing
        prev = target if fresh_n[i] else y_s[f]
        y[f] = prev + (target - prev) * s_rate[f]
        for k in range(3):
            live[f, k] = Pw[f, 2, k] + (1.0 if k == 1 else 0.0) * y[f]
        if fd:
            live[f, 1] = _fmax(live[f, 1], sup)
        if (new_lock[f] or (stay[f] and not reuse[f])):  # locked feet that looked again keep what they saw
            for k in range(5):
                lock_g[f, k] = g3[k]
    # 8. a held foot stands on its ground where it locked, rolled about its contact
    if any_room or any_new:
        for f in range(F):
            _toe_end(f, Pw, W, G, ball_t, fwd_t, toes_half_z[f], r_goal, Rf_anim, tip_ws)
    for f in range(F):
        for k in range(3):
            goals[f, k] = live[f, k]
        for r in range(3):
            for k in range(3):
                rots[f, r, k] = r_goal[f, r, k]
    if any_stay:
        for f in range(F):
            u = _clip(-100.0 * (sole0[f, 1] - sole0[f, 0]), 0.0, 1.0)  # 1: the heel is 1 cm up
            p0 = sole_mid[f, 0] + sole_half[f, 0] * u
            p1 = sole_mid[f, 1] + sole_half[f, 1] * u
            p2 = sole_mid[f, 2] + sole_half[f, 2] * u
            mv0 = ((r_goal[f, 0, 0] - hold_rot[f, 0, 0]) * p0 + (r_goal[f, 0, 1] - hold_rot[f, 0, 1]) * p1
                   + (r_goal[f, 0, 2] - hold_rot[f, 0, 2]) * p2)
            mv2 = ((r_goal[f, 2, 0] - hold_rot[f, 2, 0]) * p0 + (r_goal[f, 2, 1] - hold_rot[f, 2, 1]) * p1
                   + (r_goal[f, 2, 2] - hold_rot[f, 2, 2]) * p2)
            ox, oz = hold_xz[f, 0] - mv0, hold_xz[f, 1] - mv2
            if any_room:
                h0x, h0z = hold_h[f, 0], hold_h[f, 1]
                ahead = ((ox - lock_xz[f, 0]) * h0x + (oz - lock_xz[f, 1]) * h0z
                         + math.hypot(tip_ws[f, 0], tip_ws[f, 2]) - hold_tip[f])
                back = max(ahead - hold_room[f], 0.0)
                ox, oz = ox - h0x * back, oz - h0z * back
            hold_xz[f, 0], hold_xz[f, 1] = ox, oz  # (only a held foot's is read)
            if stay[f]:
                goals[f, 0], goals[f, 2] = ox, oz
                if found[f]:
                    lifted = max(Pw[f, 2, 1] - flat[f], 0.0)  # the animation's own lift (not its sinking)
                    fade = _clip(c[f] / max(a_lift_lock[f], 1e-6), 0.0, 1.0)
                    goals[f, 1] = support[f] + lifted * fade
    for f in range(F):
        unl = (not stay[f]) and (unlock_t[f] < blend_t[f]) and stance_locking[f]
        stepping[f] = False
        if unl:  # a foot that lets go blends back to the live goal over unlockBlendTime
            tb = _clip(unlock_t[f] / blend_t[f], 0.0, 1.0)
            b = tb * tb * (3.0 - 2.0 * tb)
            far_xz = math.hypot(live[f, 0] - lock_pos[f, 0], live[f, 2] - lock_pos[f, 2])
            lift_s = step_height[f] if turn_step[f] else _clip(0.3 * far_xz - 0.01, 0.0, 0.06)
            up = lift_s * 4.0 * tb * (1.0 - tb)
            for k in range(3):
                goals[f, k] = lock_pos[f, k] + (live[f, k] - lock_pos[f, k]) * b
            goals[f, 1] += up
            stepping[f] = (up > 0.0) or turn_step[f]
            _lerp_rot(lock_rot[f], r_goal[f], b, rots[f])
        if new_lock[f]:
            lock_xz[f, 0], lock_xz[f, 1] = goals[f, 0], goals[f, 2]
            hold_xz[f, 0], hold_xz[f, 1] = goals[f, 0], goals[f, 2]
            hold_h[f, 0], hold_h[f, 1] = h[f, 0], h[f, 2]
            hold_tip[f] = math.hypot(tip_ws[f, 0], tip_ws[f, 2])
        if new_lock[f] or (stay[f] and not reuse[f]):
            lock_h[f, 0], lock_h[f, 1] = h[f, 0], h[f, 2]
            lock_rel[f, 0], lock_rel[f, 1] = rel[f, 0], rel[f, 1]
        for r in range(3):
            for k in range(3):
                hold_rot[f, r, k] = r_goal[f, r, k]
        held = stay[f] or new_lock[f]
        if held:
            for k in range(3):
                lock_pos[f, k] = goals[f, k]
            for r in range(3):
                for k in range(3):
                    lock_rot[f, r, k] = rots[f, r, k]
        locked[f] = held
        if new_lock[f]:
            unlock_t[f] = math.inf
        offs[f] = goals[f, 1] - Pw[f, 2, 1]
        y_s[f] = offs[f] if stay[f] else y[f]
    return any_new


# ---- method full, step 9: the hips (FootIK._hips_batched, per character) ----------------------
@_jit
def hips_reach(offs, hips_offset, Pw, goals, flat, reach, overext, W, prev_root_xz, fresh_n, look_ahead,
               max_step, dt, base, drop, room_up, hip_y, org, has_org):
    """FootIK._hips_batched's reach: base, drop, room_up (N,), hip_y (F,), the
    look-ahead rays' origins org (N, 3) where has_org; prev_root_xz becomes this frame's."""
    N = hips_offset.shape[0]
    for i in range(N):
        f0 = 2 * i
        b = min(offs[f0], offs[f0 + 1]) + hips_offset[i]
        base[i] = b
        d_out, up = 0.0, -math.inf
        for f in (f0, f0 + 1):
            hx, hy, hz = Pw[f, 0, 0], Pw[f, 0, 1] + b, Pw[f, 0, 2]
            hip_y[f] = hy
            gx, gy, gz = goals[f, 0], goals[f, 1], goals[f, 2]
            grounded = min(gy, flat[f] + offs[f])
            r = reach[f]
            dx, dz = gx - hx, gz - hz
            horiz2 = dx * dx + dz * dz
            room = math.sqrt(max(r * r - horiz2, 0.0))
            if horiz2 < r * r:
                d = max(hy - gy - room, hy - grounded - room)
            else:
                d = max(hy - gy, hy - grounded)
            if overext[f]:
                up = max(up, d)
                d_out = max(d_out, max(d, 0.0))
        room_up[i] = -up
        drop[i] = d_out
        rx, rz = W[i, 0, 3], W[i, 2, 3]
        if fresh_n[i]:
            vx = vz = 0.0
        else:
            vx, vz = (rx - prev_root_xz[i, 0]) / dt, (rz - prev_root_xz[i, 1]) / dt
        prev_root_xz[i, 0], prev_root_xz[i, 1] = rx, rz
        ax, az = rx + vx * look_ahead[i], rz + vz * look_ahead[i]
        ex, ez = ax - rx, az - rz
        has_org[i] = overext[f0] and ex * ex + ez * ez > 1e-6
        org[i, 0], org[i, 1], org[i, 2] = ax, W[i, 1, 3] + 0.5 * max_step[i], az


@_jit
def hips_follow(base, drop, room_up, org, has_org, tois, Pw, hip_y, flat, reach, W, model, hips_j, prev_fk_h,
                hips_y, hips_v, fresh_n, damper, step_dy, rate, max_accel, dt, free):
    """FootIK._hips_batched's look-ahead (the rays' ground into drop; tois (N,): inf where
    missed or not cast) and follower: the new hips offsets and speeds into hips_y and
    hips_v, the animated hips' height above the root into prev_fk_h."""
    N = base.shape[0]
    for i in range(N):
        f0 = 2 * i
        root = W[i, 1, 3]
        if has_org[i]:
            ta = tois[i]
            ga = org[i, 1] - ta + max(flat[f0] - root, flat[f0 + 1] - root)
            nd0 = nd1 = 0.0
            for f in (f0, f0 + 1):
                hz2 = (Pw[f, 0, 0] - org[i, 0]) ** 2 + (Pw[f, 0, 2] - org[i, 2]) ** 2
                r = reach[f]
                nd = hip_y[f] - ga - math.sqrt(max(r * r - hz2, 0.0))
                nd = nd if (math.isfinite(ta) and hz2 < r * r) else 0.0
                if f == f0:
                    nd0 = nd
                else:
                    nd1 = nd
            drop[i] = max(drop[i], max(nd0, nd1))
        # the animated hips' height above the root (world)
        x, y, z = model[i, hips_j, 0, 3], model[i, hips_j, 1, 3], model[i, hips_j, 2, 3]
        fk_h = ((W[i, 1, 0] * x + W[i, 1, 1] * y + W[i, 1, 2] * z) + W[i, 1, 3]) - root
        h_target = base[i] - drop[i]
        d_fk = 0.0 if fresh_n[i] else fk_h - prev_fk_h[i]
        prev_fk_h[i] = fk_h
        a = abs(d_fk) - free
        excess = (1.0 if d_fk > 0.0 else -1.0 if d_fk < 0.0 else 0.0) * (a if a > 0.0 else 0.0)
        prev_h = h_target if fresh_n[i] else hips_y[i] - ((step_dy[i] + excess) if damper[i] else 0.0)
        want = (h_target - prev_h) * rate[i] / dt
        hv = want if fresh_n[i] else hips_v[i]
        acc = max_accel[i] * dt
        hv = hv + min(max(want - hv, -acc), acc)
        if hv > 0.0:
            ceiling = base[i] + room_up[i]
            hv = min(hv, math.sqrt(2.0 * max_accel[i] * max(ceiling - prev_h, 0.0)))
        hips_y[i] = prev_h + hv * dt
        hips_v[i] = hv


# ---- method full, step 10: heel-off ----------------------------------------------------------
@_jit
def heel_off(goals, rots, Pw, Rf_anim, h, hips_y, hips_v, reach, pivot, held_now, dt, max_turn, keep_R,
             lock_pos, lock_rot):
    """FootIK._heel_off (with _heel_off_numpy's arithmetic) for every foot: a held foot
    (``pivot``) out of reach of the hip after the hips offset ``hips_y`` turns about its toes
    (goals, rots changed in place, its turn into keep_R for the apply); where even that
    does not reach, the hips come down (hips_y, hips_v). Where a foot turned, lock_pos and
    lock_rot of the held feet take the new goals. Returns how many feet turned."""
    F = goals.shape[0]
    N = F // 2
    dl = np.empty((3, 3))
    Rs = np.empty((3, 3))
    B = np.empty((3, 3))
    top = np.full(N, np.inf)
    n_out = 0
    any_stuck = False
    for f in range(F):
        if not pivot[f]:
            continue
        i = f // 2
        hf = hips_y[i]
        hp0, hp1, hp2 = Pw[f, 0, 0] + 0.0 * hf, Pw[f, 0, 1] + 1.0 * hf, Pw[f, 0, 2] + 0.0 * hf
        d0, d1, d2 = goals[f, 0] - hp0, goals[f, 1] - hp1, goals[f, 2] - hp2
        rc = reach[f]
        if not (d0 * d0 + d1 * d1 + d2 * d2 > rc * rc):
            continue
        n_out += 1
        _mmt(rots[f], Rf_anim[f], dl)  # the goal turn
        vx, vy, vz = Pw[f, 3, 0] - Pw[f, 2, 0], Pw[f, 3, 1] - Pw[f, 2, 1], Pw[f, 3, 2] - Pw[f, 2, 2]
        g0, g1, g2 = goals[f, 0], goals[f, 1], goals[f, 2]
        pt0 = g0 + (dl[0, 0] * vx + dl[0, 1] * vy + dl[0, 2] * vz)
        pt1 = g1 + (dl[1, 0] * vx + dl[1, 1] * vy + dl[1, 2] * vz)
        pt2 = g2 + (dl[2, 0] * vx + dl[2, 1] * vy + dl[2, 2] * vz)
        sx, sz = -h[f, 2], h[f, 0]  # side = h x up (its y is 0)
        e0, e1_, e2_ = g0 - pt0, g1 - pt1, g2 - pt2
        ds = e0 * sx + e1_ * 0.0 + e2_ * sz
        c0, c1, c2 = pt0 + sx * ds, pt1 + 0.0 * ds, pt2 + sz * ds
        q0, q1, q2 = e0 - sx * ds, e1_ - 0.0 * ds, e2_ - sz * ds
        rho = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
        m = max(rho, 1e-12)
        a0, a1, a2 = q0 / m, q1 / m, q2 / m
        b0, b1, b2 = 0.0 * a2 - sz * a1, sz * a0 - sx * a2, sx * a1 - 0.0 * a0  # side x e1
        k0, k1, k2 = hp0 - c0, hp1 - c1, hp2 - c2
        ca = k0 * a0 + k1 * a1 + k2 * a2
        cb = k0 * b0 + k1 * b1 + k2 * b2
        kk = (k0 * k0 + k1 * k1 + k2 * k2 + rho * rho - rc * rc) / max(2.0 * rho, 1e-12)
        r = math.hypot(ca, cb)
        base = math.atan2(cb, ca)
        off = math.acos(min(max(kk / max(r, 1e-12), -1.0), 1.0))
        t1 = base + off
        t1 = math.atan2(math.sin(t1), math.cos(t1))  # wrapped to (-pi, pi]
        t2 = base - off
        t2 = math.atan2(math.sin(t2), math.cos(t2))
        th = t1 if abs(t1) < abs(t2) else t2
        turn = rho > 1e-6
        stuck = turn and (abs(th) > max_turn or abs(kk) > r)
        th = min(max(th, -max_turn), max_turn) if turn else 0.0
        c, s = math.cos(th), math.sin(th)
        if turn:
            rc_, rs_ = rho * c, rho * s
            goals[f, 0] = c0 + a0 * rc_ + b0 * rs_
            goals[f, 1] = c1 + a1 * rc_ + b1 * rs_
            goals[f, 2] = c2 + a2 * rc_ + b2 * rs_
        x, y, z = sx, 0.0, sz  # fastmath.axis_angle_matrix(side, th)
        t = 1.0 - c
        Rs[0, 0], Rs[0, 1], Rs[0, 2] = t * x * x + c, t * x * y - s * z, t * x * z + s * y
        Rs[1, 0], Rs[1, 1], Rs[1, 2] = t * x * y + s * z, t * y * y + c, t * y * z - s * x
        Rs[2, 0], Rs[2, 1], Rs[2, 2] = t * x * z - s * y, t * y * z + s * x, t * z * z + c
        keep_R[f] = Rs
        _mm(Rs, rots[f], B)
        rots[f] = B
        if stuck:  # the hips come no higher than the turned foot can be reached from
            any_stuck = True
            dx, dz = goals[f, 0] - hp0, goals[f, 2] - hp2
            room = math.sqrt(max(rc * rc - dx * dx - dz * dz, 0.0))
            top[i] = min(top[i], goals[f, 1] + room - hp1 + hf)
    if n_out == 0:
        return 0
    if any_stuck:
        for i in range(N):
            if top[i] < hips_y[i]:  # (the follower's speed becomes the move it made: no second jolt)
                was = hips_y[i] - hips_v[i] * dt
                hips_v[i] = (top[i] - was) / dt
                hips_y[i] = top[i]
    for f in range(F):
        if held_now[f]:
            for k in range(3):
                lock_pos[f, k] = goals[f, k]
            lock_rot[f] = rots[f]
    return n_out


# ---- compiling ahead of the first frame --------------------------------------------------------
KERNELS = ("gather_frame", "knee_poles", "full_pre", "full_mid", "full_post", "hips_reach", "hips_follow", "heel_off",
           "apply_pose")
_F_FLOAT = ("c hxz yaw unlock_t blend_t lock_dist unlock lock step_dist step_angle hold_cos hold_sin step_time "
            "blend_time foot_len max_fld max_rot rate s_out ankle_half_y s_rate a_lift_lock toes_half_z step_height "
            "y_s hold_room hold_tip flat offs reach hip_y rw l0s l1s soften").split()
_F_BOOL = ("stay new_lock reuse need turn_step locked stance_locking steps reuse_p hang planar mid roll_p adaptive "
           "stance_rot stepping overext pivot held_now reached").split()
_N_BOOL = "fresh_n has_org zero damper".split()
_N_FLOAT = ("hips_offset look_ahead max_step base drop room_up prev_fk_h hips_y hips_v step_dy max_accel hips "
            "tois").split()
_SHAPES = {  # the other arguments, by name: (shape in F, N, J; dtype)
    **{k: (("2F",), np.float64) for k in ("raise2", "g2", "half_up2")},
    **{k: (("F", 2), np.float64) for k in ("lock_xz", "lock_h", "lock_rel", "hold_h", "hold_xz", "rel", "back_tip_p",
                                            "half_x", "ang_s")},
    **{k: (("F", 3), np.float64) for k in ("h", "om", "goals", "lock_pos", "poles", "mid_axis", "ball_t", "fwd_t",
                                            "sole_mid", "sole_half", "tip_ws", "knee_fwd")},
    **{k: (("F", 3, 3), np.float64) for k in ("Rf_anim", "rf", "rots", "hold_rot", "lock_rot", "keep_R")},
    **{k: (("F", 3, 2), np.float64) for k in ("sole", "fwd_side")},
    "q2": (("2F", 4), np.float64), "o2": (("2F", 3), np.float64), "box_q": (("F", 4), np.float64),
    "hits": (("2F", 8), np.float64), "hits_mid": (("F", 8), np.float64), "half_z2": ((2, "F"), np.float64),
    "lock_g": (("F", 5), np.float64), "Pw": (("F", 4, 3), np.float64), "G": (("F", 4, 4, 4), np.float64),
    "W": (("N", 4, 4), np.float64), "model": (("N", "J", 4, 4), np.float64), "lrot": (("N", "J", 4), np.float64),
    "ltr": (("N", "J", 3), np.float64), "org": (("N", 3), np.float64), "prev_root_xz": (("N", 2), np.float64),
}
_SCALARS = {"dt": 1.0 / 60.0, "toe_move": 0.01, "hold_yaw_steps": True, "free": 0.004, "max_turn": 1.0,
            "hips_j": 8, "hips_par": -1}
_J = 9


def _example(name: str):
    """An argument for ``name`` of a kernel, of the type FootIK passes (one character: F = 2)."""
    F, N = 2, 1
    if name in _SCALARS:
        return _SCALARS[name]
    if name in ("leg8", "shift_idx", "upper_par", "extra_k", "extra_j"):
        return {"leg8": np.arange(8), "shift_idx": np.array([8]), "upper_par": np.array([8, 8])}.get(
            name, np.zeros(0, dtype=np.intp)).astype(np.intp)
    for names, shape, dtype in ((_F_FLOAT, (F,), np.float64), (_F_BOOL, (F,), np.bool_),
                                (_N_BOOL, (N,), np.bool_), (_N_FLOAT, (N,), np.float64)):
        if name in names:
            return np.zeros(shape, dtype=dtype)
    shape, dtype = _SHAPES[name]
    dims = {"F": F, "2F": 2 * F, "N": N, "J": _J}
    return np.zeros(tuple(dims.get(d, d) for d in shape), dtype=dtype)


def cached() -> bool:
    """Whether numba's cache holds every kernel (an index file each; False if unknown)."""
    try:
        return all(os.path.exists(globals()[name]._cache._cache_file._index_path) for name in KERNELS)
    except AttributeError:  # (numba's cache internals moved)
        return False


def compile_kernels() -> float:
    """Compile every kernel (or load it from numba's cache) by calling it once on a group of
    one character with FootIK's argument types. Returns the seconds it took. Says so on
    stderr when it is going to compile (the first run on a machine)."""
    import inspect
    import sys
    import time

    if not cached():
        print("foot IK: compiling its kernels with numba (the first run on this machine, about 25 s on 2 cores; "
              "cached for later runs)", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    for name in KERNELS:
        kernel = globals()[name]
        kernel(*(_example(a) for a in inspect.signature(kernel.py_func).parameters))
    return time.perf_counter() - t0


_ready = False
_background = None  # the thread compiling in the background, while it runs


def ready() -> bool:
    """The kernels are compiled and ENABLED: FootIK uses them (else its numpy steps)."""
    return ENABLED and _ready


def prepare() -> None:
    """Compile the kernels now (the first time on a machine some 20 s, then ~0.5 s from the
    cache), unless they are ready, disabled, or compiling in the background (FootIK then
    runs its numpy steps until they are ready)."""
    global _ready
    if not ENABLED or _ready or _background is not None:
        return
    compile_kernels()
    _ready = True


def prepare_in_background() -> None:
    """Compile the kernels on a daemon thread (the app does this behind its menu)."""
    global _background
    if not ENABLED or _ready or _background is not None:
        return
    import threading

    def run():
        global _ready, _background
        try:
            compile_kernels()
            _ready = True
        finally:
            _background = None

    _background = threading.Thread(target=run, name="foot-ik-kernels", daemon=True)
    _background.start()
