"""Foot IK: fit the feet and hips of N characters to the ground (thesis algorithms 2-4).

    ik = FootIK(rig, world, settings, n=N)              # one method for the group
    ...each frame, after the animator:
    ik.solve(model_ms, local_pose, world_from_model, curves, step_dy, dt)

``model_ms`` (N, J, 4, 4) and ``local_pose`` (a Pose of (N, J, ...)) are the animator's
output; ``solve`` writes the result into both, in place: the hips' translation and the
legs' rotations in the local pose, and the model matrices of the body, refreshed from the
hips down. ``world_from_model`` (N, 4, 4) places each character (the controller: a
translation and a turn about +Y). ``curves`` (N, 2) are the left and right IK weight curves
(SPEC: 0 when planted, 1 at the foot's highest), ``step_dy`` (N,) the controller's vertical
step in its last move (for the pelvis damper), ``dt`` the step length.

Methods (per group; ``FootIKSystem`` routes characters with different methods):

- ``none``: pure FK, nothing is touched.
- ``raycast`` (Linhart 2020, the method the thesis improves on): per foot a ray straight
  down from the ankle, and one from the ankle along the hit's normal; the ankle rises by
  the ground's height relative to the character, the foot turns to the normal (weight =
  curve), the hips drop by the lower foot's offset. No smoothing.
- ``thesis``: SPEC algorithms 2-4 exactly (see docs/foot-ik.md for each step).
- ``full``: the thesis plus the switches of ``settings.beyond``: knee hints, foot roll,
  pelvis damper, no overextension, stance locking, raised casts with overlap retry, a
  stance-based rotation weight (1 - curve: planted feet fit the ground, the SPEC's
  weight = curve does the opposite), cast reuse for locked feet, adaptive smoothing.

Per-character state (smoothed values, locks, the damper) lives here, in (N, ...) arrays;
``reset(chars)`` clears it (a character teleported or respawned).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..errors import JobError, SettingsError
from ..mathx import quat
from .foot_casts import FootCaster
from .foot_ik_debug import BLUE, CYAN, GREEN, MAGENTA, ORANGE, PURPLE, RED, WHITE, YELLOW, FootIKDebug
from .foot_ik_settings import METHODS, FootIKSettings
from .ik import two_bone_ik
from .leg_rig import LegRig
from .pose import Pose

UP = np.array([0.0, 1.0, 0.0])
FWD = np.array([0.0, 0.0, 1.0])
IDQ = np.array([0.0, 0.0, 0.0, 1.0])
STEP_60 = 1.0 / 60.0


def _rate(speed: np.ndarray, dt: float) -> np.ndarray:
    """A per-1/60-s lerp factor for a step of dt seconds."""
    if abs(dt - STEP_60) < 1e-9:
        return speed
    return 1.0 - np.power(np.clip(1.0 - speed, 0.0, 1.0), dt / STEP_60)


def _pos(m, joints):
    """Model positions (N, K, 3) of joints (K,) from matrices (N, J, 4, 4)."""
    return m[:, joints, :3, 3:4][..., 0]


def _yaw_quat(yaw):
    h = 0.5 * yaw
    z = np.zeros_like(h)
    return np.stack([z, np.sin(h), z, np.cos(h)], axis=-1)


def _clamp_angle(q, max_angle):
    """Rotations q (..., 4) with their angle limited to max_angle (...,) radians."""
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    s = np.linalg.norm(q[..., :3], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 3])
    over = angle > max_angle
    if not np.any(over):
        return q
    axis = q[..., :3] / np.where(s > 1e-12, s, 1.0)[..., None]
    half = 0.5 * np.minimum(angle, max_angle)
    clamped = np.concatenate([axis * np.sin(half)[..., None], np.cos(half)[..., None]], axis=-1)
    return np.where(over[..., None], clamped, q)


def _support_half_height(rot, half):
    """Half extent of boxes (..., 3 half extents) turned by rot (..., 4) along world up."""
    m = quat.to_matrix3(rot)
    return np.abs(m[..., 1, 0]) * half[..., 0] + np.abs(m[..., 1, 1]) * half[..., 1] + np.abs(m[..., 1, 2]) * half[..., 2]


def _contact_height(origin, toi, wit, nrm, half_up):
    """Ground height under each cast's centre line: the plane of the contact (witness point
    and normal) where it is walkable, never above the box's lowest point at impact."""
    lowest = origin[..., 1] - toi - half_up
    ny = nrm[..., 1]
    ok = ny > 0.5
    safe = np.where(ok, ny, 1.0)
    plane = wit[..., 1] - (nrm[..., 0] * (origin[..., 0] - wit[..., 0]) + nrm[..., 2] * (origin[..., 2] - wit[..., 2])) / safe
    g = np.where(ok, np.minimum(plane, lowest), lowest)
    return np.where(np.isfinite(toi), g, np.nan)


class _Params:
    """The settings of N characters as arrays (rebuilt when any of them changes)."""

    def __init__(self, settings: list[FootIKSettings], world, caster: FootCaster):
        self.signature = tuple((id(s), s.version) for s in settings)
        v = lambda k: np.array([s.values[k] for s in settings], dtype=np.float64)  # noqa: E731
        b = lambda k: np.array([s.beyond[k] for s in settings])  # noqa: E731
        self.max_step = v("maxStepOffset")
        self.dtg = v("distanceToGround")
        self.foot_speed = v("footIKSpeed")
        self.hips_speed = v("hipsIKSpeed")
        self.hips_offset = v("hipsOffset")
        self.ankle_half = 0.5 * np.array([s.values["ankleDimensions"] for s in settings], dtype=np.float64)
        self.toes_half = 0.5 * np.array([s.values["toesDimensions"] for s in settings], dtype=np.float64)
        self.max_rot = np.radians(v("maxAnkleRotation"))
        self.max_fld = v("maxFootLengthDifference")
        self.curves = [(s.values["leftWeightCurve"], s.values["rightWeightCurve"]) for s in settings]
        for k in ("kneeHints", "footRoll", "pelvisDamper", "noOverextension", "stanceLocking", "raisedCasts",
                  "stanceRotation", "castReuse", "adaptiveSmoothing"):
            setattr(self, k, b(k).astype(bool))
        for k in ("soften", "maxReach", "lockThreshold", "unlockThreshold", "unlockBlendTime", "maxLockDistance",
                  "hipsMaxAccel"):
            setattr(self, k, b(k).astype(np.float64))
        masks = []
        for s in settings:
            try:
                masks.append(world.mask(*s.values["groundLayer"]))
            except (KeyError, ValueError) as exc:
                raise SettingsError(s.file, "/groundLayer", f"not a layer of the scene: {exc}") from None
        self.filters = [caster.filter(m) for m in masks]
        self.ankle_shape = [caster.shape(h) for h in self.ankle_half]
        self.toes_shape = [caster.shape(h) for h in self.toes_half]
        self.opts_full = [caster.options(d) for d in self.max_step]
        self.opts_half = [caster.options(0.5 * d) for d in self.max_step]


class FootIK:
    """Foot IK for a group of N characters that share a rig and a method; see the module
    docstring. ``debug`` (a FootIKDebug) collects the geometry of the last solve when set.

    After ``solve``: ``goal_ws`` (N, 2, 3) ankle goals, ``goal_rot_ws`` (N, 2, 4) foot goal
    rotations, ``rot_weight`` (N, 2), ``hips_offset`` (N,) (model units, added to the hips'
    height, the pelvis damper's part included), ``reached`` (N, 2), ``locked`` (N, 2),
    ``casts`` (casts made in that solve) and ``cast_seconds``.
    """

    def __init__(self, rig: LegRig, world, settings, n: int | None = None, method: str | None = None):
        if isinstance(settings, FootIKSettings):
            settings = [settings] * (n or 1)
        settings = list(settings)
        if n is None:
            n = len(settings)
        if len(settings) != n or n < 1:
            raise JobError(f"FootIK: {n} characters but {len(settings)} settings")
        if method is None:
            methods = {s.method for s in settings}
            if len(methods) != 1:
                raise JobError(f"FootIK: one method per group, the settings ask for {sorted(methods)}")
            method = methods.pop()
        if method not in METHODS:
            raise JobError(f"FootIK: unknown method {method!r} (one of {', '.join(METHODS)})")
        self.rig = rig
        self.world = world
        self.settings = settings
        self.n = n
        self.method = method
        self.caster = FootCaster(world)
        self._params: _Params | None = None
        self.debug: FootIKDebug | None = None
        layers = tuple(world.scene.layers) if hasattr(world, "scene") else None
        if layers is not None:
            for s in settings:
                s.check_layers(layers)
        self._alloc(n)
        self.params  # check the settings now

    # ---- state ----------------------------------------------------------------------------
    def _alloc(self, n):
        self.fresh = np.ones(n, dtype=bool)
        self.y_s = np.zeros((n, 2))
        self.rot_s = np.tile(IDQ, (n, 2, 1))
        self.hips_y = np.zeros(n)  # thesis: smoothed hips world height; full: smoothed offset
        self.hips_v = np.zeros(n)
        self.locked = np.zeros((n, 2), dtype=bool)
        self.lock_pos = np.zeros((n, 2, 3))
        self.lock_rot = np.tile(IDQ, (n, 2, 1))
        self.unlock_t = np.full((n, 2), np.inf)
        self.goal_ws = np.zeros((n, 2, 3))
        self.goal_rot_ws = np.tile(IDQ, (n, 2, 1))
        self.rot_weight = np.zeros((n, 2))
        self.hips_offset = np.zeros(n)
        self.reached = np.ones((n, 2), dtype=bool)
        self.casts = 0
        self.cast_seconds = 0.0

    def reset(self, chars=None) -> None:
        """Forget the smoothed values, locks and damper of these characters (None: all)."""
        idx = slice(None) if chars is None else np.atleast_1d(np.asarray(chars, dtype=np.intp))
        self.fresh[idx] = True
        self.locked[idx] = False
        self.unlock_t[idx] = np.inf
        self.hips_offset[idx] = 0.0

    @property
    def params(self) -> _Params:
        p = self._params
        if p is None or p.signature != tuple((id(s), s.version) for s in self.settings):
            p = self._params = _Params(self.settings, self.world, self.caster)
        return p

    def curve_names(self) -> list[tuple[str, str]]:
        """(left, right) weight-curve names of each character (settings leftWeightCurve...)."""
        return self.params.curves

    # ---- the frame ------------------------------------------------------------------------
    def solve(self, model_ms, local: Pose, world_from_model, curves, step_dy=None, dt: float = STEP_60,
              weight=None) -> None:
        """Fit feet and hips; writes ``model_ms`` and ``local`` in place (see the module
        docstring). ``weight`` (N,) scales the whole IK; where it is 0 the pose stays FK
        exactly."""
        N = self.n
        if model_ms.shape[0] != N:
            raise JobError(f"FootIK.solve: {model_ms.shape[0]} characters, the group has {N}")
        if not (dt > 0.0 and math.isfinite(dt)):
            raise JobError(f"FootIK.solve: dt must be > 0, got {dt}")
        W = np.asarray(world_from_model, dtype=np.float64).reshape(N, 4, 4)
        c = np.clip(np.asarray(curves, dtype=np.float64).reshape(N, 2), 0.0, 1.0)
        c = np.where(np.isfinite(c), c, 0.0)
        dy = np.zeros(N) if step_dy is None else np.asarray(step_dy, dtype=np.float64).reshape(N)
        wgt = np.ones(N) if weight is None else np.clip(np.asarray(weight, dtype=np.float64).reshape(N), 0.0, 1.0)
        self.casts = 0
        self.cast_seconds = 0.0
        if self.debug is not None:
            self.debug.clear()
        if self.method == "none":
            self.hips_offset[:] = 0.0
            self.rot_weight[:] = 0.0
            return
        active = wgt > 0.0
        if not np.any(active):
            self.fresh[:] = True
            return
        p = self.params
        t0 = self.caster.casts
        if self.method == "raycast":
            goals, rots, rw, hips = self._raycast(model_ms, W, c, p)
            soften = np.ones(N)
            poles = self._knee_plane_poles(model_ms)
        elif self.method == "thesis":
            goals, rots, rw, hips = self._thesis(model_ms, W, c, p, dt)
            soften = np.ones(N)
            poles = self._knee_plane_poles(model_ms)
        else:
            goals, rots, rw, hips = self._full(model_ms, W, c, dy, p, dt)
            soften = p.soften
            hint = self._knee_hint_poles(model_ms)
            poles = np.where(p.kneeHints[:, None, None], hint, self._knee_plane_poles(model_ms))
        self.casts = self.caster.casts - t0
        rw = rw * wgt[:, None]
        hips = hips * wgt
        self.goal_ws[:] = goals
        self.goal_rot_ws[:] = rots
        self.rot_weight[:] = rw
        self.hips_offset[:] = hips
        self._apply(model_ms, local, W, goals, rots, rw, hips, poles, soften, wgt, active)
        self.fresh[:] = ~active

    # ---- shared pieces --------------------------------------------------------------------
    def _frames(self, model_ms, W):
        """World positions of ankles and toes (N, 2, 3), the character's yaw quaternion (N, 4),
        the animated foot world rotations (N, 2, 4)."""
        rig = self.rig
        R = W[:, :3, :3]
        t = W[:, :3, 3]
        a = np.einsum("nij,nkj->nki", R, _pos(model_ms, rig.foot)) + t[:, None]
        toe = np.einsum("nij,nkj->nki", R, _pos(model_ms, rig.toes)) + t[:, None]
        yaw = np.arctan2(R[:, 0, 2], R[:, 2, 2])
        qc = _yaw_quat(yaw)
        fm = model_ms[:, rig.foot, :3, :3]
        fm = fm / np.linalg.norm(fm, axis=-2, keepdims=True)
        q_foot_ms = quat.from_matrix3(fm)
        return a, toe, qc, quat.mul(qc[:, None], q_foot_ms)

    def _knee_plane_poles(self, model_ms):
        """The current knee bend direction (model): the knee's offset from the hip-ankle line;
        the character's forward where the leg is straight. (No hint: what the thesis had.)"""
        rig = self.rig
        h = _pos(model_ms, rig.upper)
        k = _pos(model_ms, rig.lower)
        a = _pos(model_ms, rig.foot)
        d = a - h
        d = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
        off = (k - h) - np.sum((k - h) * d, axis=-1, keepdims=True) * d
        n = np.linalg.norm(off, axis=-1, keepdims=True)
        return np.where(n > 1e-4, off / np.maximum(n, 1e-12), FWD)

    def _knee_hint_poles(self, model_ms):
        """Knee hints: the rig's knee forward direction carried by the animated thigh."""
        rig = self.rig
        m = model_ms[:, rig.upper, :3, :3]
        return np.einsum("nkij,kj->nki", m, rig.knee_fwd_ls)

    def _box_casts(self, origins, rots, which, p, need, raised_h=None):
        """Box casts for the feet where ``need`` (N, 2); ``which`` 'ankle' | 'toes' | 'mid'.
        origins (N, 2, 3) (already raised), rots (N, 2, 4). Returns toi, wit, nrm (N, 2, ...),
        inf / NaN where not cast or missed; with ``raised_h`` (N,) a cast that starts
        penetrating is retried from raised_h lower with half the reach (raisedCasts)."""
        N = self.n
        toi = np.full((N, 2), np.inf)
        wit = np.full((N, 2, 3), np.nan)
        nrm = np.full((N, 2, 3), np.nan)
        ni, ki = np.nonzero(need)
        if not len(ni):
            return toi, wit, nrm
        shapes_of = p.toes_shape if which == "toes" else p.ankle_shape
        t0 = time.perf_counter()
        nl = ni.tolist()
        shapes = [shapes_of[i] for i in nl]
        opts = [p.opts_full[i] for i in nl]
        filt = [p.filters[i] for i in nl]
        o = origins[ni, ki]
        T, Wt, Nr = self.caster.boxes(o, rots[ni, ki], shapes, opts, filt)
        if raised_h is not None:
            pen = T <= 0.0
            if np.any(pen):
                j = np.nonzero(pen)[0]
                jl = j.tolist()
                o2 = o[j].copy()
                o2[:, 1] -= raised_h[ni[j]]
                T2, W2, N2 = self.caster.boxes(o2, rots[ni[j], ki[j]], [shapes[x] for x in jl],
                                               [p.opts_half[nl[x]] for x in jl], [filt[x] for x in jl])
                T2 = np.where(T2 <= 0.0, np.inf, T2)  # still inside: no usable ground
                T[j] = T2 + raised_h[ni[j]]
                Wt[j] = W2
                Nr[j] = N2
        self.cast_seconds += time.perf_counter() - t0
        toi[ni, ki] = T
        wit[ni, ki] = Wt
        nrm[ni, ki] = Nr
        return toi, wit, nrm

    # ---- raycast (Linhart 2020) ----------------------------------------------------------
    def _raycast(self, model_ms, W, c, p):
        N = self.n
        a, _toe, qc, q_foot = self._frames(model_ms, W)
        root_y = W[:, 1, 3]
        flat_a = a.reshape(-1, 3)
        filt = [p.filters[i] for i in range(N) for _ in range(2)]
        dist = np.repeat(p.max_step, 2)
        t0 = time.perf_counter()
        down = np.broadcast_to(-UP, flat_a.shape)
        t1, n1 = self.caster.rays(flat_a, down, dist.tolist(), filt)
        hit = np.isfinite(t1)
        n1 = np.where(hit[:, None], n1, UP)
        t2, _ = self.caster.rays(flat_a, -n1, dist.tolist(), filt)
        self.cast_seconds += time.perf_counter() - t0
        p1 = flat_a - UP * np.where(hit, t1, 0.0)[:, None]
        p2 = np.where(np.isfinite(t2)[:, None], flat_a - n1 * np.where(np.isfinite(t2), t2, 0.0)[:, None], p1)
        dtg = np.repeat(p.dtg, 2)
        rel = (p2[:, 1] + n1[:, 1] * dtg) - dtg - np.repeat(root_y, 2)
        rel = np.where(hit, rel, 0.0).reshape(N, 2)
        n1 = n1.reshape(N, 2, 3)
        goals = a + UP * rel[..., None]
        rots = quat.mul(quat.from_two_vectors(np.broadcast_to(UP, n1.shape), n1), q_foot)
        hips = np.min(rel, axis=1) + p.hips_offset
        if self.debug is not None:
            dbg = self.debug
            dbg.segments(a, a - UP * p.max_step[:, None, None], ORANGE)
            dbg.segments(a, a - n1 * p.max_step[:, None, None], ORANGE)
            dbg.crosses(p1.reshape(N, 2, 3)[hit.reshape(N, 2)], 0.03, GREEN)
            self._debug_goals(model_ms, W, goals, rots, hips)
        return goals, rots, c.copy(), hips

    # ---- thesis (SPEC algorithms 2-4) ----------------------------------------------------
    def _thesis(self, model_ms, W, c, p, dt):
        N = self.n
        rig = self.rig
        a, toe, qc, _q_foot = self._frames(model_ms, W)
        root_y = W[:, 1, 3]
        s_foot = _rate(p.foot_speed, dt)[:, None]
        s_hips = _rate(p.hips_speed, dt)
        need = np.ones((N, 2), dtype=bool)
        qc2 = np.broadcast_to(qc[:, None], (N, 2, 4))
        # 1. box casts down from the ankle and from the toes
        tA, wA, nA = self._box_casts(a, qc2, "ankle", p, need)
        tT, wT, nT = self._box_casts(toe, qc2, "toes", p, need)
        gA = _contact_height(a, tA, wA, nA, p.ankle_half[:, None, 1])
        gT = _contact_height(toe, tT, wT, nT, p.toes_half[:, None, 1])
        # 2. pitch: the rotation taking forward * footLength onto toesHit - ankleHit
        v_anim = quat.rotate(qc2, FWD * rig.foot_length[None, :, None])
        hitA = np.concatenate([a[..., [0]], gA[..., None], a[..., [2]]], axis=-1)
        hitT = np.concatenate([toe[..., [0]], gT[..., None], toe[..., [2]]], axis=-1)
        v_hit = hitT - hitA
        ok = np.isfinite(gA) & np.isfinite(gT)
        ok &= np.abs(np.linalg.norm(np.where(ok[..., None], v_hit, 0.0), axis=-1) - rig.foot_length) <= p.max_fld[:, None]
        q_pitch = quat.from_two_vectors(v_anim, np.where(ok[..., None], v_hit, v_anim))
        q_pitch = _clamp_angle(q_pitch, p.max_rot[:, None])
        neutral = quat.mul(qc2, rig.foot_neutral_ms[None])
        r_target = quat.mul(q_pitch, neutral)
        prev = np.where(self.fresh[:, None, None], r_target, self.rot_s)
        r_s = quat.nlerp(prev, r_target, s_foot[..., None])
        self.rot_s[:] = r_s
        q_ps = quat.mul(r_s, quat.conjugate(neutral))  # the smoothed pitch
        # 3. cast again from mid-foot with the box turned by that rotation
        mid = 0.5 * (a + toe)
        box_rot = quat.mul(q_ps, qc2)
        tM, _wM, _nM = self._box_casts(mid, box_rot, "mid", p, need)
        # 4. the ankle target: mid-foot minus half the turned ankle->toes vector, lowered by
        #    the hit distance plus distanceToGround; kept relative to the character
        v_rot = quat.rotate(q_ps, v_anim)
        target = mid - 0.5 * v_rot
        ty = mid[..., 1] - 0.5 * v_rot[..., 1] - tM - p.dtg[:, None]
        rel = np.where(np.isfinite(tM), ty - root_y[:, None], 0.0)
        prev_y = np.where(self.fresh[:, None], rel, self.y_s)
        y = prev_y + (rel - prev_y) * s_foot
        self.y_s[:] = y
        goals = a + UP * y[..., None]
        # hips: offset = min(left.y, right.y) - normal hips height, lerped in world space
        hips_ms = model_ms[:, rig.hips, :3, 3]
        hips_ws_y = np.einsum("nj,nj->n", W[:, 1, :3], hips_ms) + root_y
        h_target = hips_ws_y + np.min(rel, axis=1) + p.hips_offset
        prev_h = np.where(self.fresh, h_target, self.hips_y)
        h_y = prev_h + (h_target - prev_h) * s_hips
        self.hips_y[:] = h_y
        hips = h_y - hips_ws_y
        if self.debug is not None:
            dbg = self.debug
            for o, tt, half, col in ((a, tA, p.ankle_half, GREEN), (toe, tT, p.toes_half, GREEN)):
                dbg.segments(o, o - UP * p.max_step[:, None, None], YELLOW)
                h = np.isfinite(tt)
                centers = o - UP * np.where(h, tt, 0.0)[..., None]
                dbg.boxes(centers[h], np.broadcast_to(half[:, None], (N, 2, 3))[h], qc2[h], col)
            dbg.segments(mid, mid - UP * p.max_step[:, None, None], PURPLE)
            h = np.isfinite(tM)
            centers = mid - UP * np.where(h, tM, 0.0)[..., None]
            dbg.boxes(centers[h], np.broadcast_to(p.ankle_half[:, None], (N, 2, 3))[h], box_rot[h], BLUE)
            dbg.crosses(np.concatenate([target[..., [0]], ty[..., None], target[..., [2]]], axis=-1), 0.02, WHITE)
            self._debug_goals(model_ms, W, goals, r_s, hips)
        return goals, r_s, c.copy(), hips

    # ---- full (ours) ---------------------------------------------------------------------
    def _full(self, model_ms, W, c, step_dy, p, dt):
        N = self.n
        rig = self.rig
        fresh = self.fresh
        a, toe, qc, q_foot = self._frames(model_ms, W)
        root_y = W[:, 1, 3]
        # 1. locks: a planted foot keeps its goal; it lets go when its curve rises or the
        #    animation has carried it too far
        lock_ok = p.stanceLocking[:, None] & ~fresh[:, None]
        far = np.linalg.norm((a - self.lock_pos)[..., [0, 2]], axis=-1) > p.maxLockDistance[:, None]
        stay = self.locked & lock_ok & (c < p.unlockThreshold[:, None]) & ~far
        letting_go = self.locked & ~stay
        self.unlock_t = np.where(letting_go, 0.0, self.unlock_t + dt)
        new_lock = lock_ok & ~self.locked & (c <= p.lockThreshold[:, None])
        reuse = stay & p.castReuse[:, None]
        need = ~reuse
        # 2. box casts from the ankle and the toes, raised by half the step reach, the boxes
        #    turned with the foot's heading
        heading = toe - a
        heading[..., 1] = 0.0
        hl = np.linalg.norm(heading, axis=-1)
        fwd_ws = quat.rotate(qc, FWD)[:, None]
        heading = np.where((hl > 1e-4)[..., None], heading / np.maximum(hl, 1e-12)[..., None], fwd_ws)
        q_yaw = _yaw_quat(np.arctan2(heading[..., 0], heading[..., 2]))
        raise_h = np.where(p.raisedCasts, 0.5 * p.max_step, 0.0)
        lift = UP * raise_h[:, None, None]
        retry = raise_h if np.any(p.raisedCasts) else None
        tA, wA, nA = self._box_casts(a + lift, q_yaw, "ankle", p, need, retry)
        tT, wT, nT = self._box_casts(toe + lift, q_yaw, "toes", p, need, retry)
        gA = _contact_height(a + lift, tA, wA, nA, p.ankle_half[:, None, 1])
        gT = _contact_height(toe + lift, tT, wT, nT, p.toes_half[:, None, 1])
        hA, hT = np.isfinite(gA), np.isfinite(gT)
        # 3. the ground's tilt under the foot: pitch from the two hits, roll from their normals
        both = hA & hT
        dz = np.linalg.norm((toe - a)[..., [0, 2]], axis=-1)
        rise = np.where(both, gT - gA, 0.0)
        ok = both & (np.abs(np.hypot(dz, rise) - rig.foot_length) <= p.max_fld[:, None])
        pitch = np.where(ok, np.arctan2(rise, np.maximum(dz, 1e-6)), 0.0)
        pitch = np.clip(pitch, -p.max_rot[:, None], p.max_rot[:, None])
        side = np.cross(heading, UP)  # the foot's right side
        q_p = quat.from_axis_angle(side, pitch)  # about heading x up: positive pitch lifts the toes
        nsum = np.where(hA[..., None], nA, 0.0) + np.where(hT[..., None], nT, 0.0)
        nn = np.linalg.norm(nsum, axis=-1, keepdims=True)
        nbar = np.where(nn > 1e-9, nsum / np.maximum(nn, 1e-12), UP)
        walkable = nbar[..., 1] > 0.5
        roll = np.where(p.footRoll[:, None] & walkable & (hA | hT),
                        np.arctan2(np.sum(nbar * side, axis=-1), nbar[..., 1]), 0.0)
        roll = np.clip(roll, -p.max_rot[:, None], p.max_rot[:, None])
        fwd_p = quat.rotate(q_p, heading)
        q_ground = quat.mul(quat.from_axis_angle(fwd_p, roll), q_p)
        # 4. cast again from mid-foot with the box turned to the ground
        mid = 0.5 * (a + toe)
        box_rot = quat.mul(q_ground, q_yaw)
        tM, wM, nM = self._box_casts(mid + lift, box_rot, "mid", p, need, retry)
        half_up = _support_half_height(box_rot, np.broadcast_to(p.ankle_half[:, None], (N, 2, 3)))
        gM = _contact_height(mid + lift, tM, wM, nM, half_up)
        hM = np.isfinite(gM)
        # 5. the goal rotation: the animated foot tilted with the ground, by the rotation
        #    weight (1 - curve: planted feet fit the ground; the SPEC's curve as an option)
        rw = np.where(p.stanceRotation[:, None], 1.0 - c, c)
        q_tilt = quat.nlerp(np.broadcast_to(IDQ, q_ground.shape), q_ground, rw[..., None])
        r_goal = quat.mul(q_tilt, q_foot)
        # 6. the ankle height that rests the turned sole on the highest ground under it, plus
        #    the animation's own lift of the foot above the character's floor
        heel = quat.rotate(r_goal, rig.heel_ls[None])
        ball = quat.rotate(r_goal, rig.ball_ls[None])
        midp = 0.5 * (heel + ball)
        cand = np.stack([np.where(hA, gA - heel[..., 1], -np.inf),
                         np.where(hT, gT - ball[..., 1], -np.inf),
                         np.where(hM, gM - midp[..., 1], -np.inf)], axis=-1)
        support = np.max(cand, axis=-1)
        heel0 = quat.rotate(q_foot, rig.heel_ls[None])
        ball0 = quat.rotate(q_foot, rig.ball_ls[None])
        flat = root_y[:, None] + np.maximum(-heel0[..., 1], -ball0[..., 1])
        found = np.isfinite(support)
        target = np.where(found, support - flat, 0.0)  # ground offset, relative to the root
        # 7. smoothing: footIKSpeed in the swing; near the ground (adaptive) the foot
        #    follows the ground exactly, so it lands where the ground is
        s = _rate(p.foot_speed, dt)[:, None]
        s = np.where(p.adaptiveSmoothing[:, None], 1.0 - (1.0 - s) * np.clip(c / 0.25, 0.0, 1.0), s)
        prev_y = np.where(fresh[:, None], target, self.y_s)
        y = prev_y + (target - prev_y) * s
        prev_r = np.where(fresh[:, None, None], r_goal, self.rot_s)
        r_s = quat.nlerp(prev_r, r_goal, s[..., None])
        live = a + UP * y[..., None]
        # 8. locked feet keep their goal; newly planted feet lock where they are now; a foot
        #    that lets go blends back to the live goal over unlockBlendTime
        goals = np.where(stay[..., None], self.lock_pos, live)
        rots = np.where(stay[..., None], self.lock_rot, r_s)
        blend = np.clip(self.unlock_t / np.maximum(p.unlockBlendTime[:, None], 1e-6), 0.0, 1.0)
        blend = blend * blend * (3.0 - 2.0 * blend)
        unlocking = ~stay & (blend < 1.0) & p.stanceLocking[:, None]
        goals = np.where(unlocking[..., None], self.lock_pos + (live - self.lock_pos) * blend[..., None], goals)
        rots = np.where(unlocking[..., None], quat.nlerp(self.lock_rot, r_s, blend[..., None]), rots)
        self.lock_pos = np.where(new_lock[..., None], goals, self.lock_pos)
        self.lock_rot = np.where(new_lock[..., None], rots, self.lock_rot)
        self.locked = stay | new_lock
        self.unlock_t = np.where(new_lock, np.inf, self.unlock_t)
        offs = goals[..., 1] - a[..., 1]  # each foot's applied offset
        self.y_s[:] = np.where(stay, offs, y)
        self.rot_s[:] = np.where(stay[..., None], rots, r_s)
        # 9. hips: down by the lower foot's offset (thesis), further where a goal is out of
        #    the legs' reach (noOverextension); lerped by hipsIKSpeed with the change of the
        #    hips' speed limited to hipsMaxAccel, so they never pop. The controller's step pop
        #    is taken into the offset (pelvisDamper) and smoothed away the same way.
        base = np.min(offs, axis=1) + p.hips_offset
        hip_ws = np.einsum("nij,nkj->nki", W[:, :3, :3], _pos(model_ms, rig.upper)) + W[:, None, :3, 3]
        hip_ws[..., 1] += base[:, None]
        # the goals, and where each foot would stand if it were put down here now (its ground
        # under it, without the animation's lift): the hips start down before a foot that
        # swings over lower ground lands there
        grounded = goals.copy()
        grounded[..., 1] = np.minimum(goals[..., 1], flat + offs)
        v_leg = np.concatenate([goals, grounded], axis=1) - np.concatenate([hip_ws, hip_ws], axis=1)
        horiz = np.linalg.norm(v_leg[..., [0, 2]], axis=-1)
        reach = np.minimum(p.maxReach, p.soften)[:, None] * np.concatenate([rig.leg_length, rig.leg_length])[None]
        below = -v_leg[..., 1]
        drop = np.where(horiz < reach, below - np.sqrt(np.maximum(reach * reach - horiz * horiz, 0.0)), below)
        drop = np.where(p.noOverextension[:, None], np.maximum(drop, 0.0), 0.0)
        h_target = base - np.max(drop, axis=1)
        prev_h = np.where(fresh, h_target, self.hips_y - np.where(p.pelvisDamper, step_dy, 0.0))
        s_h = _rate(p.hips_speed, dt)
        want = (h_target - prev_h) * s_h / dt
        hv = np.where(fresh, want, self.hips_v)
        acc = p.hipsMaxAccel * dt
        hv = hv + np.clip(want - hv, -acc, acc)
        h = prev_h + hv * dt
        self.hips_v[:] = hv
        self.hips_y[:] = h
        if self.debug is not None:
            dbg = self.debug
            reach_len = np.where(raise_h > 0.0, 2.0 * raise_h, p.max_step)[:, None, None]
            for o, tt, half in ((a, tA, p.ankle_half), (toe, tT, p.toes_half)):
                src = o + lift
                dbg.segments(src[need], (src - UP * reach_len)[need], YELLOW)
                hh = np.isfinite(tt)
                centers = src - UP * np.where(hh, tt, 0.0)[..., None]
                dbg.boxes(centers[hh], np.broadcast_to(half[:, None], (N, 2, 3))[hh], q_yaw[hh], GREEN)
            src = mid + lift
            dbg.segments(src[need], (src - UP * reach_len)[need], PURPLE)
            centers = src - UP * np.where(hM, tM, 0.0)[..., None]
            dbg.boxes(centers[hM], np.broadcast_to(p.ankle_half[:, None], (N, 2, 3))[hM], box_rot[hM], BLUE)
            self._debug_goals(model_ms, W, goals, rots, h)
        return goals, rots, np.ones((N, 2)), h

    def _debug_goals(self, model_ms, W, goals, rots, hips):
        dbg = self.debug
        rig = self.rig
        dbg.crosses(goals, 0.03, RED)
        dbg.segments(goals, goals + quat.rotate(rots, np.broadcast_to(quat.rotate(
            quat.conjugate(rig.foot_neutral_ms), FWD)[None], goals.shape)) * 0.12, RED)
        R, t = W[:, :3, :3], W[:, :3, 3]
        knee = np.einsum("nij,nkj->nki", R, _pos(model_ms, rig.lower)) + t[:, None]
        pole = np.einsum("nij,nkj->nki", R, self._knee_hint_poles(model_ms))
        dbg.segments(knee, knee + 0.25 * pole, MAGENTA)
        hp = np.einsum("nij,nj->ni", R, model_ms[:, rig.hips, :3, 3]) + t
        dbg.segments(hp, hp + UP * hips[:, None], CYAN)
        dbg.crosses(hp + UP * hips[:, None], 0.04, CYAN)

    # ---- applying the goals ---------------------------------------------------------------
    def _apply(self, model_ms, local: Pose, W, goals_ws, rots_ws, rot_w, hips, poles, soften, wgt, active):
        rig = self.rig
        idx = np.nonzero(active)[0] if not np.all(active) else slice(None)
        Wa = W[idx]
        R = Wa[:, :3, :3]
        t = Wa[:, :3, 3]
        m = model_ms[idx]  # a copy when some are inactive
        n = m.shape[0]
        # 1. the body moves with the hips: one model-space translation of the hips' subtree
        shift = np.einsum("nji,j->ni", R, UP) * hips[idx][:, None]  # world up in model space
        body = rig.body
        m[:, body, :3, 3:4] += shift[:, None, :, None]
        fk = m[:, rig.foot, :3, :3]
        q_fk = quat.from_matrix3(fk / np.linalg.norm(fk, axis=-2, keepdims=True))
        # 2. two-bone IK toward the ankle goals (model space), knee toward the pole
        goal_ms = np.einsum("nji,nkj->nki", R, goals_ws[idx] - t[:, None])
        S = m[:, rig.upper]
        M = m[:, rig.lower]
        E = m[:, rig.foot]
        cs, cm, reached = two_bone_ik(S, M, E, goal_ms, poles[idx], np.broadcast_to(rig.mid_axis_ls, (n, 2, 3)),
                                      soften[idx][:, None], wgt[idx][:, None], validate=False)
        self.reached[idx] = reached
        # corrections rotate each subtree about its joint: D = M C M^-1 applied on the left
        for k in range(2):
            self._rotate_subtree(m, rig.leg_subtree[k], rig.upper[k], cs[:, k])
            self._rotate_subtree(m, rig.lower_subtree[k], rig.lower[k], cm[:, k])
        # 3. the foot's rotation goal (world -> model), by the rotation weight
        #    from the animated (FK) foot rotation: a bent knee does not tip the foot
        q_goal_ms = quat.mul(quat.conjugate(_yaw_quat(np.arctan2(R[:, 0, 2], R[:, 2, 2])))[:, None], rots_ws[idx])
        fm = m[:, rig.foot, :3, :3]
        fm = fm / np.linalg.norm(fm, axis=-2, keepdims=True)
        q_cur = quat.from_matrix3(fm)
        q_new = quat.slerp(q_fk, q_goal_ms, (rot_w[idx] * wgt[idx][:, None]))
        cf = quat.mul(quat.conjugate(q_cur), q_new)  # local-space correction of the Foot
        for k in range(2):
            self._rotate_subtree(m, rig.foot_subtree[k], rig.foot[k], cf[:, k])
        # 4. the local pose
        lr = local.rotations
        lt = local.translations
        hp = int(rig.skeleton.parents[rig.hips])
        if hp >= 0:
            pm = m[:, hp, :3, :3]
            d_local = np.einsum("nji,nj->ni", pm / np.sum(pm * pm, axis=-2, keepdims=True), shift)
        else:
            d_local = shift
        if isinstance(idx, slice):
            lt[:, rig.hips] += d_local
            lr[:, rig.upper] = quat.mul(lr[:, rig.upper], cs)
            lr[:, rig.lower] = quat.mul(lr[:, rig.lower], cm)
            lr[:, rig.foot] = quat.mul(lr[:, rig.foot], cf)
            model_ms[...] = m
        else:
            lt[idx, rig.hips] += d_local
            for j, corr in ((rig.upper, cs), (rig.lower, cm), (rig.foot, cf)):
                lr[idx[:, None], j[None]] = quat.mul(lr[idx[:, None], j[None]], corr)
            model_ms[idx] = m

    @staticmethod
    def _rotate_subtree(m, joints, pivot, corr):
        """Post-multiply joint ``pivot``'s model matrix by the local rotation ``corr`` (n, 4) and
        carry every joint of ``joints`` (its subtree, pivot included) along."""
        P = m[:, pivot]
        rp = P[:, :3, :3]
        C = quat.to_matrix3(corr)
        inv = np.linalg.inv(rp)
        D = rp @ C @ inv  # (n, 3, 3) model-space rotation about the pivot
        piv = P[:, :3, 3]
        sub = m[:, joints]
        sub[..., :3, :3] = D[:, None] @ sub[..., :3, :3]
        sub[..., :3, 3] = np.einsum("nij,nkj->nki", D, sub[..., :3, 3] - piv[:, None]) + piv[:, None]
        m[:, joints] = sub
