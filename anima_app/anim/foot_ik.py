"""Foot IK: fit the feet and hips of N characters to the ground (thesis algorithms 2-4).

    ik = FootIK(rig, world, settings, n=N)              # one method for the group
    ...each frame, after the animator:
    ik.solve(model_ms, local_pose, world_from_model, curves, step_dy, dt)

``model_ms`` (N, J, 4, 4) and ``local_pose`` (a Pose of (N, J, ...)) are the animator's
output; ``solve`` writes the result into both, in place: the hips' translation and the
legs' rotations in the local pose, the model matrices of the body (moved with the hips)
and of the legs. ``world_from_model`` (N, 4, 4) places each character: the controller's
position and a turn about +Y. ``curves`` (N, 2) are the left and right IK weight curves
(SPEC: 0 when planted, 1 at the foot's highest), ``step_dy`` (N,) the controller's vertical
step in its last move (for the pelvis damper), ``dt`` the step length.

Methods (one per group; ``FootIKSystem`` routes characters with different methods):

- ``none``: pure FK, nothing is touched.
- ``raycast`` (Linhart 2020, the method the thesis improves on): per foot a ray straight
  down from the ankle and one from the ankle along the hit's normal; the ankle rises by the
  ground's height relative to the character, the foot turns to the normal (weight = curve),
  the hips drop by the lower foot's offset. No smoothing.
- ``thesis``: SPEC algorithms 2-4 exactly (docs/foot-ik.md, each step).
- ``full``: the thesis plus the switches of ``settings.beyond``: knee hints, foot roll,
  pelvis damper, no overextension, stance locking, raised casts with an overlap retry, the
  stance rotation weight (1 - curve: planted feet fit the ground; the SPEC's weight = curve
  does the opposite), cast reuse for locked feet, adaptive smoothing, turn steps (a held
  foot keeps its heading and steps when the animation wants it elsewhere:
  ``anim/foot_step.py``); with noOverextension also heel-off (a held foot out of the legs'
  reach turns about its toes). A held foot rolls about its contact as the animation turns it
  (``FootIK._roll_held``), not about its ankle.

Everything is batched: arrays have a leading character axis (feet: 2 per character, left
first); the casts are the only per-foot calls. Per-character state (smoothed values, locks,
the hips follower) lives in (N, ...) arrays here; ``reset(chars)`` clears it.

The legs are solved directly in model space (the analytic two-bone solution of
``anim.ik.two_bone_ik`` for a hinge knee, written for few numpy calls): the knee goes into
the plane of the hip, the goal and the pole vector, the thigh and shin turn onto it about
the rig's knee axis, the foot takes its goal rotation and the toes follow the foot.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np

from ..errors import JobError, SettingsError
from . import fastmath as fm
from . import foot_kernels as fk
from .foot_casts import FootCaster
from .foot_ik_debug import BLUE, CYAN, GREEN, MAGENTA, ORANGE, PURPLE, RED, WHITE, YELLOW, FootIKDebug
from .foot_ik_settings import METHODS, FootIKSettings
from .foot_step import heading_turn, step_arc, step_starts, step_urge, yaw_rotations
from .leg_rig import LegRig, same_layout
from .pose import Pose

UP = np.array([0.0, 1.0, 0.0])
FWD = np.array([0.0, 0.0, 1.0])
I3 = np.eye(3)
STEP_60 = 1.0 / 60.0
TOE_MOVE = 0.01  # m: a locked foot whose toes move this far about its ankle casts again
HEEL_OFF_MAX = math.radians(75.0)  # the largest turn of a held foot about its toes (heel-off)
TIP_PROBE, TIP_PROBE_UP, TIP_MARGIN = 0.06, 0.01, 0.01  # m: the ray ahead of a held foot's toes
HOLD_YAW_MAX = 2.0  # turnSteps: a held foot's heading stays within this many stepAngle of the animated one
FK_HIPS_FREE = 0.004  # m per frame of the animated hips' own vertical move the damper lets through
_BACK_FRONT = np.array([[-1.0], [1.0]])  # the ankle box's back edge, the toes box's front edge
_SHIFT_BY_AXIS = 16  # from this many characters _apply shifts the body one axis at a time
_SWITCHES = ("kneeHints", "footRoll", "pelvisDamper", "noOverextension", "stanceLocking", "raisedCasts",
             "stanceRotation", "castReuse", "adaptiveSmoothing", "turnSteps")
_TUNING = ("soften", "maxReach", "lockThreshold", "unlockThreshold", "unlockBlendTime", "maxLockDistance",
           "hipsMaxAccel", "hipsLookAhead", "stepDistance", "stepAngle", "stepTime", "stepHeight")


def _c64(a):
    """a as a C-contiguous float64 array (the compiled kernels' one layout; no copy when it is)."""
    return np.ascontiguousarray(a, dtype=np.float64)


def _clip(x, lo, hi):
    """np.clip(x, lo, hi) (lo <= hi) in two ufunc calls: np.clip's own dispatch costs several
    microseconds on the foot IK's small arrays."""
    return np.minimum(np.maximum(x, lo), hi)


def _dot3(a, b):
    """np.add.reduce(a * b, axis=-1) for (..., 3) arrays, written out: the same sum in the same
    order ((x + y) + z, what the reduction does), without a reduction's ~1.5 us of overhead
    on the foot IK's small arrays."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _sq2(d):
    """np.add.reduce(d * d, axis=1) for (K, 2) arrays, written out (the same sum)."""
    x, z = d[:, 0], d[:, 1]
    return x * x + z * z


def _pair_min(x):
    """np.minimum.reduce(x.reshape(-1, 2), axis=1): each character's lower of its two feet."""
    return np.minimum(x[0::2], x[1::2])


def _pair_max(x):
    """np.maximum.reduce(x.reshape(-1, 2), axis=1)."""
    return np.maximum(x[0::2], x[1::2])


def _all(b) -> bool:
    """b.all() for a bool array (count_nonzero: 0.3 against 0.9 us)."""
    return np.count_nonzero(b) == b.size


def _stack(xs, axis=-1):
    """np.stack(xs, axis=-1) for arrays of one shape (the first's; the others may broadcast
    to it), without np.stack's checks."""
    assert axis == -1
    out = np.empty(xs[0].shape + (len(xs),))
    for i, x in enumerate(xs):
        out[..., i] = x
    return out


def _rate(speed, dt: float):
    """A per-1/60-s lerp factor for a step of dt seconds."""
    if abs(dt - STEP_60) < 1e-9:
        return speed
    return 1.0 - np.power(_clip(1.0 - speed, 0.0, 1.0), dt / STEP_60)


def _mv(m, v):
    """m @ v for matrices (..., 3, 3) and vectors (..., 3)."""
    return (m @ v[..., None])[..., 0]


def _mtv(m, v):
    """m^T @ v."""
    return (v[..., None, :] @ m)[..., 0, :]


def _contact_height(oy, ox, oz, toi, wit, nrm, half_up):
    """Ground height under each cast's centre line: the plane of the contact (witness point
    and normal) where it is walkable, never above the box's lowest point at impact."""
    lowest = oy - toi - half_up
    ny = nrm[:, 1]
    ok = ny > 0.5
    plane = wit[:, 1] - (nrm[:, 0] * (ox - wit[:, 0]) + nrm[:, 2] * (oz - wit[:, 2])) / np.where(ok, ny, 1.0)
    g = np.where(ok, np.minimum(plane, lowest), lowest)
    return np.where(toi < math.inf, g, np.nan)


def _tilt(h, c_p, s_p, c_r, s_r):
    """Rotation matrices (F, 3, 3) that pitch by (cos, sin) c_p, s_p about the side axis of
    heading h (F, 3) (unit, horizontal; positive lifts the toes) and then roll by c_r, s_r
    about the pitched forward axis."""
    side = _stack((-h[:, 2], 0.0, h[:, 0]), axis=-1)  # h x up
    f1 = h * c_p[:, None] + UP * s_p[:, None]
    u1 = UP * c_p[:, None] - h * s_p[:, None]
    u2 = u1 * c_r[:, None] + side * s_r[:, None]
    s2 = side * c_r[:, None] - u1 * s_r[:, None]
    new = _stack((f1, u2, s2), axis=-1)
    old_t = np.empty((len(h), 3, 3))  # (h, up, side) as rows: new @ old^T
    old_t[:, 0], old_t[:, 1], old_t[:, 2] = h, UP, side
    return new @ old_t


def _tilt_quat(h, pitch, roll, yaw):
    """Quaternions (F, 4) of tilt(pitch, roll) @ yaw(yaw): a cast box turned to the ground.
    h (F, 3) is horizontal (h[:, 1] == 0)."""
    hp, hr, hy = 0.5 * pitch, 0.5 * roll, 0.5 * yaw
    sp, cp, sr, cr, sy, cy = np.sin(hp), np.cos(hp), np.sin(hr), np.cos(hr), np.sin(hy), np.cos(hy)
    # roll r about the pitched forward f1 = h cos(pitch) + up sin(pitch), times the pitch p
    # about the side (-hz, 0, hx), times the yaw (0, sy, 0, cy): the products written out
    # without their zero terms (exactly what the general quaternion product gives)
    hx, hz = h[:, 0], h[:, 2]
    c2 = np.cos(pitch)
    rx, ry, rz = hx * c2 * sr, np.sin(pitch) * sr, hz * c2 * sr
    px, pz = -hz * sp, hx * sp
    mx = cr * px + rx * cp + ry * pz
    my = -(rx * pz) + ry * cp + rz * px
    mz = cr * pz - ry * px + rz * cp
    mw = cr * cp - rx * px - rz * pz
    q = np.empty((len(hx), 4))
    q[:, 0] = mx * cy - mz * sy
    q[:, 1] = mw * sy + my * cy
    q[:, 2] = mx * sy + mz * cy
    q[:, 3] = mw * cy - my * sy
    return q


class _Params:
    """The settings of N characters as arrays, per character (N,) and per foot (F,);
    rebuilt when any of the settings changes (their ``version``)."""

    def __init__(self, settings: list[FootIKSettings], world, caster: FootCaster):

        def v(k):
            return np.array([s.values[k] for s in settings], dtype=np.float64)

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
        for k in _SWITCHES:
            setattr(self, k, np.array([s.beyond[k] for s in settings], dtype=bool))
        for k in _TUNING:
            setattr(self, k, np.array([s.beyond[k] for s in settings], dtype=np.float64))
        masks = []
        for s in settings:
            try:
                masks.append(world.mask(*s.values["groundLayer"]))
            except (KeyError, ValueError) as exc:
                raise SettingsError(s.file, "/groundLayer", f"not a layer of the scene: {exc}") from None
        filters = [caster.filter(m) for m in masks]
        ankle = [caster.shape(h) for h in self.ankle_half]
        toes = [caster.shape(h) for h in self.toes_half]
        full = [caster.options(d) for d in self.max_step]
        half = [caster.options(0.5 * d) for d in self.max_step]
        # per foot (left, right of each character)
        two = lambda xs: [x for x in xs for _ in range(2)]  # noqa: E731
        self.f_filter = two(filters)
        self.f_ankle_shape = two(ankle)
        self.f_toes_shape = two(toes)
        self.f_opts_full = two(full)
        self.f_opts_half = two(half)
        rep = lambda a: np.repeat(a, 2, axis=0)  # noqa: E731
        self.f_max_step = rep(self.max_step)
        self.f_dtg = rep(self.dtg)
        self.f_ankle_half = rep(self.ankle_half)
        self.f_toes_half = rep(self.toes_half)
        self.f_max_rot = rep(self.max_rot)
        self.f_max_fld = rep(self.max_fld)
        self.f_raise = rep(np.where(self.raisedCasts, 0.5 * self.max_step, 0.0))
        self.f_lock = rep(self.lockThreshold)
        self.f_unlock = rep(self.unlockThreshold)
        self.f_blend_time = rep(np.maximum(self.unlockBlendTime, 1e-6))
        self.f_lock_dist = rep(self.maxLockDistance)
        self.f_stance_locking = rep(self.stanceLocking)
        self.f_reuse = rep(self.castReuse)
        self.f_roll = rep(self.footRoll)
        self.f_stance_rot = rep(self.stanceRotation)
        self.f_adaptive = rep(self.adaptiveSmoothing)
        self.f_steps = rep(self.turnSteps)
        self.any_steps = bool(np.any(self.turnSteps))
        self.f_step_dist = rep(self.stepDistance)
        self.f_step_angle = rep(np.radians(self.stepAngle))
        hold_max = np.minimum(HOLD_YAW_MAX * self.f_step_angle, math.pi)
        self.f_hold_cos, self.f_hold_sin = np.cos(hold_max), np.sin(hold_max)
        self.f_step_time = rep(np.maximum(self.stepTime, 1e-6))
        self.f_step_height = rep(self.stepHeight)
        self.f_hints = rep(self.kneeHints)
        self.f_soften = rep(self.soften)
        self.f_reach = rep(np.minimum(self.maxReach, self.soften))
        self.f_overext = rep(self.noOverextension)
        self.any_raised = bool(np.any(self.raisedCasts))
        self.all_roll, self.all_adaptive = bool(self.footRoll.all()), bool(self.adaptiveSmoothing.all())
        self.any_roll = bool(self.footRoll.any())
        self.all_stance_rot = bool(self.stanceRotation.all())
        self.f2_half_z = np.stack([self.f_ankle_half[:, 2], self.f_toes_half[:, 2]])  # (2, F)
        self.f_back_tip = np.stack([-self.f_ankle_half[:, 2], self.f_toes_half[:, 2]], axis=-1)  # (F, 2)
        self.f_half_x = np.stack([self.f_ankle_half[:, 0], self.f_toes_half[:, 0]], axis=-1)  # (F, 2)
        self._foot_rate = (None, None)
        self._hips_rate = (None, None)
        # two feet's rows in one cast call: the ankles, then the toes
        self.f2_shapes = self.f_ankle_shape + self.f_toes_shape
        self.f2_opts_full = self.f_opts_full * 2
        self.f2_opts_half = self.f_opts_half * 2
        self.f2_filter = self.f_filter * 2
        self.f2_raise = np.concatenate((self.f_raise, self.f_raise))
        self.f_raise_l, self.f2_raise_l = self.f_raise.tolist(), self.f2_raise.tolist()
        self.f2_half_up = np.concatenate((self.f_ankle_half[:, 1], self.f_toes_half[:, 1]))
        # (contiguous columns for the compiled steps)
        self.f_ankle_half_y = np.ascontiguousarray(self.f_ankle_half[:, 1])
        self.f_toes_half_z = np.ascontiguousarray(self.f_toes_half[:, 2])
        self.f_reach_len = None  # FootIK sets it: f_reach times each leg's length


    def hips_rate(self, dt: float) -> np.ndarray:
        """hipsIKSpeed's lerp factor per character (N,) for a step of dt (cached for the last dt)."""
        if self._hips_rate[0] != dt:
            self._hips_rate = (dt, np.asarray(_rate(self.hips_speed, dt), dtype=np.float64))
        return self._hips_rate[1]

    def foot_rate(self, dt: float):
        """footIKSpeed's lerp factor per foot (F,) for a step of dt (cached for the last dt)."""
        if self._foot_rate[0] != dt:
            self._foot_rate = (dt, _rate(np.repeat(self.foot_speed, 2), dt))
        return self._foot_rate[1]



def _ball_in_toes(r) -> np.ndarray:
    """The sole under the toes joint (the ball) from the toes joint, in the toes' local
    space of the rest pose, per foot (2, 3): where the toes' end is, however the toes bend."""
    rs = r.rest_ms
    ball_m = np.stack([rs[r.foot[k], :3, :3] @ r.ball_ls[k] + rs[r.foot[k], :3, 3] for k in range(2)])
    rt = rs[r.toes, :3, :3]
    return np.einsum("kji,kj->ki", rt, ball_m - rs[r.toes, :3, 3])

class FootIK:
    """Foot IK for a group of N characters that share a rig and a method; see the module
    docstring. ``debug`` (a FootIKDebug) collects the geometry of each solve when set.

    After ``solve``: ``goal_ws`` (N, 2, 3) ankle goals, ``goal_rot_ws`` (N, 2, 3, 3) foot goal
    rotations, ``rot_weight`` (N, 2), ``hips_offset`` (N,) (metres up, applied to the body),
    ``reached`` (N, 2), ``locked`` (F,), ``stepping`` (N, 2) (full: a foot the animation
    carried away while planted, stepping back to its live goal, or taking a turn step),
    ``turn_step`` (F,) (the last letting-go of each foot was a turn step), ``casts`` (casts made) and
    ``cast_seconds``.
    """

    def __init__(self, rig: LegRig | list[LegRig], world, settings, n: int | None = None, method: str | None = None):
        if isinstance(settings, FootIKSettings):
            settings = [settings] * (n or (1 if isinstance(rig, LegRig) else len(rig)))
        settings = list(settings)
        if n is None:
            n = len(settings)
        if len(settings) != n or n < 1:
            raise JobError(f"FootIK: {n} characters but {len(settings)} settings")
        # one rig for the group, or one per character: characters of different models (their
        # own bone lengths, knee axes, soles) share one solve where their skeletons' joint
        # layouts are the same (the project's humanoids: one FootIK for the game's cast)
        rigs = [rig] * n if isinstance(rig, LegRig) else list(rig)
        if len(rigs) != n:
            raise JobError(f"FootIK: {n} characters but {len(rigs)} rigs")
        rig = rigs[0]
        for r in {id(r): r for r in rigs}.values():
            if r is not rig and not same_layout(r, rig):
                raise JobError("FootIK: the rigs of one group must have the same joint layout (legs, hips, body)")
        if method is None:
            methods = {s.method for s in settings}
            if len(methods) != 1:
                raise JobError(f"FootIK: one method per group, the settings ask for {sorted(methods)}")
            method = methods.pop()
        if method not in METHODS:
            raise JobError(f"FootIK: unknown method {method!r} (one of {', '.join(METHODS)})")
        for r in {id(r): r for r in rigs}.values():
            scale = np.linalg.norm(r.rest_ms[np.concatenate([r.upper, r.lower, r.foot, r.toes]), :3, :3], axis=-2)
            if np.any(np.abs(scale - 1.0) > 1e-4):
                raise JobError("FootIK: the leg joints must not be scaled")
        self.rig = rig  # (the joint layout; the per-character constants come from ``rigs``)
        self.rigs = rigs
        self.world = world
        self.settings = settings
        self.n = n
        self.method = method
        self.caster = FootCaster(world)
        self._unique = list({id(s): s for s in settings}.values())
        self._params: _Params | None = None
        self.debug: FootIKDebug | None = None
        scene = getattr(world, "scene", None)
        if scene is not None:
            for s in settings:
                s.check_layers(tuple(scene.layers))
        self._setup(n)
        _ = self.params  # the settings are checked now, not at the first frame
        fk.prepare()  # the compiled steps (anim/foot_kernels.py), once per process

    # ---- setup and state ------------------------------------------------------------------
    def _setup(self, n):
        rig = self.rig
        F = 2 * n
        self.F = F
        self.leg8 = np.array([j for k in range(2) for j in (rig.upper[k], rig.lower[k], rig.foot[k], rig.toes[k])])
        skel = rig.skeleton
        self.extra = []  # joints below the toes (none in the humanoid): carried with the foot
        for k in range(2):
            sub = set(rig.leg_subtree[k].tolist()) - {int(rig.upper[k]), int(rig.lower[k]), int(rig.foot[k]),
                                                       int(rig.toes[k])}
            if sub:
                bad = [skel.names[j] for j in sub if not np.isin(j, rig.foot_subtree[k])]
                if bad:
                    raise JobError(f"FootIK: joints {bad} hang from the thigh or shin; only the foot may have "
                                   "children besides the toes")
                self.extra.append((k, np.array(sorted(sub))))
        self.hips_parent = int(skel.parents[rig.hips])
        self.upper_parents = skel.parents[rig.upper].astype(np.intp)
        self.local_cols = np.concatenate([rig.upper, rig.lower, rig.foot])
        # the body's joints (the hips' subtree) but the legs' eight, which _apply overwrites
        # whole: the ones it shifts with the hips
        sb = np.setdiff1d(rig.body, self.leg8)
        contiguous = len(sb) and np.array_equal(sb, np.arange(sb[0], sb[0] + len(sb)))
        self.shift_index = slice(int(sb[0]), int(sb[0]) + len(sb)) if contiguous else sb
        if all(r is rig for r in self.rigs):
            tile = lambda f: np.tile(np.asarray(f(rig), dtype=np.float64), (n,) + (1,) * (np.ndim(f(rig)) - 1))  # noqa: E731
        else:  # each character's own (left, right) rows
            tile = lambda f: np.concatenate([np.asarray(f(r), dtype=np.float64) for r in self.rigs])  # noqa: E731
        self.f_mid_axis = tile(lambda r: r.mid_axis_ls)
        self.f_knee_fwd = tile(lambda r: r.knee_fwd_ls)
        self.f_sole = tile(lambda r: np.stack([r.heel_ls, r.ball_ls], axis=-1))  # (F, 3, 2)
        self.f_sole_mid = tile(lambda r: 0.5 * (r.heel_ls + r.ball_ls))  # the sole's middle, foot local (F, 3)
        self.f_sole_half = tile(lambda r: 0.5 * (r.ball_ls - r.heel_ls))  # ... to the ball
        # the sole under the toes joint (ball) from the toes joint, and the character's forward,
        # in the toes' local space (rest pose): where the toes' end is, however the toes bend
        self.f_ball_t = tile(_ball_in_toes)
        self.f_fwd_t = tile(lambda r: np.einsum("kji,j->ki", r.rest_ms[r.toes, :3, :3], FWD))
        self.f_l0 = tile(lambda r: r.bone_lengths[:, 0])
        self.f_l1 = tile(lambda r: r.bone_lengths[:, 1])
        self.f_l01 = np.stack([self.f_l0, self.f_l1])[..., None]  # (2, F, 1)
        self.f_foot_len = tile(lambda r: r.foot_length)
        self.f_neutral = tile(lambda r: fm.quat_to_matrix(r.foot_neutral_ms))  # (F, 3, 3)
        self.f_fwd_foot = _mtv(self.f_neutral, np.tile(FWD, (F, 1)))  # the character's forward, foot local
        self.f_fwd_side_foot = np.stack([self.f_fwd_foot, _mtv(self.f_neutral, np.tile(UP[[1, 0, 2]], (F, 1)))],
                                        axis=-1)  # ... and its side (+X), foot local (F, 3, 2)
        self.f_sole_fs = np.concatenate([self.f_sole, self.f_fwd_side_foot], axis=-1)  # (F, 3, 4)
        self._ones_f = np.ones(F)  # full's rotation weights (read only)
        self.fresh = np.ones(n, dtype=bool)
        self.y_s = np.zeros(F)  # smoothed ground offset of each foot
        self.ang_s = np.zeros((F, 2))  # smoothed ground pitch and roll (full)
        self.rot_s = np.tile(I3, (F, 1, 1))  # smoothed foot goal rotation (thesis)
        self.hips_y = np.zeros(n)  # thesis: smoothed hips height (world); full: the hips offset
        self.hips_v = np.zeros(n)
        self.prev_root_xz = np.zeros((n, 2))
        self.prev_fk_h = np.zeros(n)  # the animated hips' height above the root, last frame
        self.locked = np.zeros(F, dtype=bool)
        self.lock_pos = np.zeros((F, 3))
        self.lock_rot = np.tile(I3, (F, 1, 1))
        self.lock_xz = np.zeros((F, 2))
        self.hold_xz = np.zeros((F, 2))  # a held foot's ankle (xz), rolled about its contact
        self.hold_rot = np.tile(I3, (F, 1, 1))  # ... and the rotation it was rolled to last
        self.hold_tip = np.zeros(F)  # ... its toes' end's reach from the ankle (xz) at touch-down
        self.hold_h = np.zeros((F, 2))  # ... and its heading (xz) at touch-down
        self.hold_room = np.full(F, np.inf)  # ... and how far its toes' end may come forward (m)
        self.lock_g = np.zeros((F, 5))  # ground under heel, toes, mid, the heel's back edge, the toe tip
        self.lock_h = np.zeros((F, 2))
        self.lock_rel = np.zeros((F, 2))  # a locked foot's toes about its ankle (xz) when it last cast
        self.unlock_t = np.full(F, np.inf)
        self.blend_t = np.zeros(F)  # how long the running letting-go takes (unlockBlendTime or stepTime)
        self.turn_step = np.zeros(F, dtype=bool)  # the running letting-go is a turn step (anim/foot_step.py)
        self.goal_ws = np.zeros((n, 2, 3))
        self.goal_rot_ws = np.tile(I3, (n, 2, 1, 1))
        self.rot_weight = np.zeros((n, 2))
        self.hips_offset = np.zeros(n)
        self.reached = np.ones((n, 2), dtype=bool)
        self.stepping = np.zeros((n, 2), dtype=bool)  # full: a foot stepping from where it let go
        self._toe_keep = None  # full: (feet, turns) of the held feet turned about their toes (heel-off)
        # (the compiled apply's inputs: no heel-off turn (NaN), nobody at weight 0, the body's
        #  joints to shift and the joints below the toes as index arrays)
        self._keep_R = np.full((F, 3, 3), np.nan)
        self._frame_bufs = (np.zeros((F, 4, 4, 4)), np.zeros((F, 4, 3)), np.zeros((F, 3, 3)))
        self._jit = False  # this solve runs the compiled steps (solve decides)
        b = lambda *shape: np.zeros(shape, dtype=bool)  # noqa: E731
        z = np.zeros
        self._work = {"stay": b(F), "new_lock": b(F), "reuse": b(F), "need": b(F), "hxz": z(F), "rel": z((F, 2)),
                      "rf": z((F, 3, 3)), "h": z((F, 3)), "yaw": z(F), "q2": z((2 * F, 4)), "o2": z((2 * F, 3)),
                      "g2": z(2 * F), "hang": b(F), "s": z(F), "om": z((F, 3)), "planar": b(F), "mid": b(F),
                      "box_q": z((F, 4)), "goals": z((F, 3)), "rots": z((F, 3, 3)), "stepping": b(F),
                      "flat": z(F), "offs": z(F), "tip_ws": z((F, 3)), "base": z(n), "drop": z(n), "room_up": z(n),
                      "hip_y": z(F), "org": z((n, 3)), "has_org": b(n), "tois": z(n), "poles": z((F, 3)),
                      "reached": b(F)}
        # (the debug view's last casts of each foot: origins, times of impact, boxes; ever cast)
        self._debug_last = (z((F, 3)), z((F, 3)), np.full(F, np.inf), np.full(F, np.inf), z((F, 4)), z((F, 3)),
                            np.full(F, np.inf), z((F, 4)), b(F))
        self._no_zero = np.zeros(n, dtype=bool)
        self._shift_arr = np.asarray(sb, dtype=np.intp)
        self._extra_k = np.array([k for k, js in self.extra for _ in js], dtype=np.intp)
        self._extra_j = np.array([j for _, js in self.extra for j in js], dtype=np.intp)
        self.casts = 0
        self.cast_seconds = 0.0

    def reset(self, chars=None) -> None:
        """Forget the smoothed values, locks and hips state of these characters (None: all)."""
        idx = np.arange(self.n) if chars is None else np.atleast_1d(np.asarray(chars, dtype=np.intp))
        feet = np.concatenate([2 * idx, 2 * idx + 1])
        self.fresh[idx] = True
        self.locked[feet] = False
        self.unlock_t[feet] = np.inf
        self.hips_v[idx] = 0.0

    @property
    def params(self) -> _Params:
        p = self._params
        if p is None or p.signature != tuple(s.version for s in self._unique):
            p = self._params = _Params(self.settings, self.world, self.caster)
            p.f_reach_len = p.f_reach * (self.f_l0 + self.f_l1)
            p.signature = tuple(s.version for s in self._unique)
        return p

    def curve_names(self) -> list[tuple[str, str]]:
        """(left, right) weight-curve names of each character (settings leftWeightCurve...)."""
        return self.params.curves

    # ---- the frame ------------------------------------------------------------------------
    def solve(self, model_ms, local: Pose, world_from_model, curves, step_dy=None, dt: float = STEP_60,
              weight=None) -> None:
        """Fit feet and hips; writes ``model_ms`` and ``local`` in place (module docstring).
        ``weight`` (N,) scales the whole IK; where it is 0 the pose stays exactly FK."""
        N = self.n
        if model_ms.shape[0] != N:
            raise JobError(f"FootIK.solve: {model_ms.shape[0]} characters, the group has {N}")
        if not (dt > 0.0 and math.isfinite(dt)):
            raise JobError(f"FootIK.solve: dt must be > 0, got {dt}")
        self.casts = 0
        self.cast_seconds = 0.0
        if self.debug is not None:
            self.debug.clear()
        if self.method == "none":
            return
        W = _c64(np.asarray(world_from_model, dtype=np.float64).reshape(N, 4, 4))
        c = np.asarray(curves, dtype=np.float64).reshape(2 * N)
        c = np.where(c > 0.0, np.minimum(c, 1.0), 0.0)  # also NaN -> 0
        dy = np.zeros(N) if step_dy is None else np.asarray(step_dy, dtype=np.float64).reshape(N)
        wgt = None if weight is None else _clip(np.asarray(weight, dtype=np.float64).reshape(N), 0.0, 1.0)
        if wgt is not None:
            if not np.count_nonzero(wgt > 0.0):
                self.fresh[:] = True
                return
            if (wgt >= 1.0).all():  # all at full weight: exactly as without a weight (x 1.0)
                wgt = None
        p = self.params
        self._jit = fk.ready()  # (decided once a solve: the compiled steps or the numpy ones)
        cast0 = self.caster.casts
        fr = _Frame(self, model_ms, W)
        if self.method == "raycast":
            goals, rots, rw, hips, poles = self._raycast(fr, c, p)
        elif self.method == "thesis":
            goals, rots, rw, hips, poles = self._thesis(fr, c, p, dt)
        else:
            goals, rots, rw, hips, poles = self._full(fr, c, dy, p, dt)
        self.casts = self.caster.casts - cast0
        if wgt is not None:
            rw = rw * wgt.repeat(2)
            hips = hips * wgt
        self.goal_ws[:] = goals.reshape(N, 2, 3)
        self.goal_rot_ws[:] = rots.reshape(N, 2, 3, 3)
        self.rot_weight[:] = rw.reshape(N, 2)
        self.hips_offset[:] = hips
        self._apply(fr, model_ms, local, goals, rots, rw, hips, poles, wgt)
        self.fresh[:] = False if wgt is None else ~(wgt > 0.0)

    # ---- applying goals: the body, the legs, the local pose --------------------------------
    def _apply(self, fr, model_ms, local: Pose, goals, rots, rw, hips, poles, wgt):
        if self._jit:
            return self._apply_kernel(fr, model_ms, local, goals, rots, rw, hips, poles, wgt)
        rig = self.rig
        N = self.n
        R, Rf_w, t_f = fr.R, fr.Rf, fr.t_f
        # 1. the body moves with the hips: one model-space translation of the hips' subtree
        shift = R[:, 1, :] * hips[:, None]  # world up in model space, times the offset
        shift_f = shift.repeat(2, axis=0)
        P = fr.P + shift_f[:, None, :]  # leg joint positions after the shift (F, 4, 3)
        Rm = fr.Rm  # leg joint model rotations (F, 4, 3, 3)
        # 2. the leg: analytic two-bone solution for a hinge knee, in model space
        hip, ank, toe = P[:, 0], P[:, 2], P[:, 3]
        goal = _mtv(Rf_w, goals - t_f)
        soften = self._params.f_soften if self.method == "full" else np.ones(self.F)  # (solve made the params)
        R_up, R_lo, knee_n, ank_n, reached = self._legs_numpy(P, Rm, goal, poles, soften)
        # 3. the foot: its goal rotation (world -> model) by the rotation weight, from the
        #    animated (FK) foot, so that a bent knee does not tip the foot
        goal_rot = Rf_w.transpose(0, 2, 1) @ rots
        R_ft = self._weighted_rotation(Rm[:, 2], goal_rot, rw)
        to_toe = R_ft @ Rm[:, 2].transpose(0, 2, 1).copy()  # the delta carries the toes (a copy: faster)
        R_to = to_toe @ Rm[:, 3]
        keep_toes = getattr(self, "_toe_keep", None) if self.method == "full" else None
        if keep_toes is not None:  # heel-off: the toes keep their turn from before the foot's pivot
            ix, R_piv = keep_toes
            Rw = Rf_w[ix]
            R_to = R_to.copy()
            R_to[ix] = (Rw.transpose(0, 2, 1) @ R_piv @ Rw).transpose(0, 2, 1) @ R_to[ix]
        toe_n = ank_n + _mv(to_toe, toe - ank)
        self.reached[:] = reached.reshape(N, 2)
        # 4. write: characters with weight 0 keep FK exactly
        zero = None if wgt is None else wgt <= 0.0
        if zero is not None and not np.count_nonzero(zero):  # no character at weight 0: nothing kept
            zero = None
        keep = None if zero is None else zero.repeat(2)
        G = fr.G.copy()
        G[:, 0, :3, :3], G[:, 1, :3, :3], G[:, 2, :3, :3], G[:, 3, :3, :3] = R_up, R_lo, R_ft, R_to
        G[:, 0, :3, 3], G[:, 1, :3, 3], G[:, 2, :3, 3], G[:, 3, :3, 3] = hip, knee_n, ank_n, toe_n
        if keep is not None:
            G = np.where(keep[:, None, None, None], fr.G, G)
            shift = np.where(zero[:, None], 0.0, shift)
            to_toe = np.where(keep[:, None, None], I3, to_toe)
            ank_n = np.where(keep[:, None], ank, ank_n)
        # (the legs' joints are written whole below: not shifted here)
        if not isinstance(self.shift_index, slice):
            model_ms[:, self.shift_index, :3, 3:4] += shift[:, None, :, None]
        elif N < _SHIFT_BY_AXIS:
            model_ms[:, self.shift_index, :3, 3] += shift[:, None, :]
        else:  # one axis at a time: inner loops along the joints, not of 3 (1.5x faster at 32)
            for k in range(3):
                model_ms[:, self.shift_index, k, 3] += shift[:, k, None]
        for k, joints in self.extra:  # joints below the toes follow the foot
            sub = model_ms[:, joints]
            dk = to_toe.reshape(N, 2, 3, 3)[:, k]
            pk = P.reshape(N, 2, 4, 3)[:, k, 2]
            sub[..., :3, :3] = dk[:, None] @ sub[..., :3, :3]
            rel = sub[..., :3, 3] - pk[:, None]
            sub[..., :3, 3] = (dk[:, None] @ rel[..., None])[..., 0] + ank_n.reshape(N, 2, 3)[:, k, None]
            model_ms[:, joints] = sub
        model_ms[:, self.leg8] = G.reshape(N, 8, 4, 4)
        # local rotations: parent^T @ child, as quaternions
        Rh = model_ms[:, self.upper_parents, :3, :3].reshape(-1, 3, 3)
        parents_t = np.empty((self.F, 3, 3, 3))  # made transposed: a product with a transposed view is slower
        parents_t[:, 0], parents_t[:, 1], parents_t[:, 2] = (Rh.transpose(0, 2, 1), G[:, 0, :3, :3].transpose(0, 2, 1),
                                                             G[:, 1, :3, :3].transpose(0, 2, 1))
        children = G[:, :3, :3, :3]
        q = fm.matrix_to_quat(parents_t @ children)  # (F, 3, 4)
        q = q.reshape(N, 2, 3, 4).transpose(0, 2, 1, 3).reshape(N, 6, 4)  # upper L R, lower L R, foot L R
        cols = self.local_cols
        if keep is not None:
            q = np.where(zero[:, None, None], local.rotations[:, cols], q)
        local.rotations[:, cols] = q
        if self.hips_parent >= 0:
            pm = model_ms[:, self.hips_parent, :3, :3]
            local.translations[:, rig.hips] += _mtv(pm, shift) / np.add.reduce(pm * pm, axis=-2)
        else:
            local.translations[:, rig.hips] += shift

    def _apply_kernel(self, fr, model_ms, local: Pose, goals, rots, rw, hips, poles, wgt):
        """``_apply`` in one compiled pass (anim/foot_kernels.py ``apply_pose``)."""
        keep_R = self._keep_R
        keep_toes = self._toe_keep if self.method == "full" else None
        if keep_toes is not None and keep_toes[1] is not None:  # (the compiled heel-off writes keep_R itself)
            keep_R[keep_toes[0]] = keep_toes[1]
        zero = self._no_zero if wgt is None else wgt <= 0.0
        soften = self._params.f_soften if self.method == "full" else self._ones_f
        reached = self._work["reached"]
        fk.apply_pose(model_ms, local.rotations, local.translations, fr.W, _c64(goals), _c64(rots), _c64(rw),
                      _c64(hips), _c64(poles), zero, self.f_mid_axis, self.f_l0, self.f_l1, soften, self.leg8,
                      self._shift_arr, self._extra_k, self._extra_j, self.upper_parents, int(self.rig.hips),
                      self.hips_parent, keep_R, reached)
        if keep_toes is not None:
            keep_R[keep_toes[0]] = np.nan
        self.reached[:] = reached.reshape(self.n, 2)

    def _legs_numpy(self, P, Rm, goal, poles, soften):
        """The batched leg solve (foot_kernels.apply_pose's ``_leg`` is the same per foot)."""
        hip = P[:, 0]
        d = goal - hip
        L = np.sqrt(_dot3(d, d))
        u = d / np.maximum(L, 1e-12)[:, None]
        l0, l1 = self.f_l0, self.f_l1
        chain = l0 + l1
        da = chain * soften
        ds = chain - da
        soft = (L > da) & (ds > 1e-12)
        alpha = (L - da) / np.where(soft, ds, 1.0)
        Ls = np.where(soft, da + ds - ds * (3.0 / (alpha + 3.0)) ** 4, L)
        Le = _clip(Ls, np.abs(l0 - l1), chain)
        reached = ~soft & (L <= chain * (1.0 + 1e-9)) & (L >= np.abs(l0 - l1) * (1.0 - 1e-9))
        axis_o = _mv(Rm[:, 1], self.f_mid_axis)  # the knee's bend axis now
        v = poles - _dot3(poles, u)[:, None] * u  # the hint, across the hip-goal line
        vn = np.sqrt(_dot3(v, v))
        bad = vn <= 1e-9
        v = v / np.maximum(vn, 1e-12)[:, None]
        if np.count_nonzero(bad):  # a hint along the hip-goal line: bend about the knee's own axis
            v = np.where(bad[:, None], fm.normalize(fm.cross(axis_o, u), FWD), v)
        s = 0.5 * (l0 + l1 + Le)
        a_hip = 2.0 * np.arctan2(np.sqrt(np.maximum((s - l0) * (s - Le), 0.0)),
                                 np.sqrt(np.maximum(s * (s - l1), 0.0)))  # angle at the hip
        # the thigh's (rows 0) and the shin's (rows 1) turns in one pass over (2, F) rows
        bone_n = np.empty((2,) + u.shape)
        thigh = bone_n[0]
        np.add(u * np.cos(a_hip)[:, None], v * np.sin(a_hip)[:, None], out=thigh)
        knee_n = hip + thigh * l0[:, None]
        ank_n = hip + u * Le[:, None]
        np.divide(ank_n - knee_n, l1[:, None], out=bone_n[1])  # the shin
        axis_n = np.empty_like(bone_n)
        axis_n[0] = fm.cross(u, v)  # the chain's plane normal: the new knee axis (both bones')
        axis_n[1] = axis_n[0]
        bone_o = (P[:, 1:3] - P[:, 0:2]).transpose(1, 0, 2) / self.f_l01  # (knee - hip) / l0, (ank - knee) / l1
        ax_o = fm.normalize(axis_o - _dot3(axis_o, bone_o)[..., None] * bone_o)
        d = fm.basis(bone_n, axis_n) @ fm.basis_rows(bone_o, ax_o)  # new @ old^T
        R = d @ Rm[:, 0:2].transpose(1, 0, 2, 3)
        return R[0], R[1], knee_n, ank_n, reached


    @staticmethod
    def _weighted_rotation(r_fk, r_goal, w):
        """r_fk toward r_goal by w (F,): exact at 0 and 1, the matrix nlerp between."""
        if _all(w >= 1.0):
            return r_goal
        mixed = fm.lerp_rotation(r_fk, r_goal, w)
        return np.where((w >= 1.0)[:, None, None], r_goal, np.where((w <= 0.0)[:, None, None], r_fk, mixed))

    # ---- casts ----------------------------------------------------------------------------
    def _box_casts(self, origins, quats, shapes, p, need, retry: bool, two: bool = False):
        """Box casts straight down for the feet where ``need`` (F,): origins (F, 3), quats
        (F, 4), shapes (F prebuilt). Returns toi (F,) (inf: no hit or not cast), witness and
        normal (F, 3), collider (F,) (element index, -1: none). With ``retry`` a cast that
        starts inside something is cast again from its foot's raise lower with half the
        reach (raisedCasts). ``two``: 2F rows, the ankles then the toes (one call for both).
        """
        a = self._box_rows(origins, quats, shapes, p, need, retry, two)
        return a[:, 0], a[:, 1:4], a[:, 4:7], a[:, 7]

    def _box_rows(self, origins, quats, shapes, p, need, retry: bool, two: bool = False):
        """``_box_casts``' hits as FootCaster.box_rows gives them: (K, 8) rows of time of
        impact, witness, normal, collider."""
        o_full, o_half, filt, lift = ((p.f2_opts_full, p.f2_opts_half, p.f2_filter, p.f2_raise_l) if two else
                                      (p.f_opts_full, p.f_opts_half, p.f_filter, p.f_raise_l))
        t0 = time.perf_counter()
        idx = need.nonzero()[0]
        if len(idx) == len(need):
            idx = None
        a = self.caster.box_rows(origins, quats, shapes, o_full, filt, idx, (o_half, lift) if retry else None)
        self.cast_seconds += time.perf_counter() - t0
        return a

    # ---- raycast (Linhart 2020) ----------------------------------------------------------
    def _raycast(self, fr, c, p):
        a = fr.a
        t0 = time.perf_counter()
        dist = p.f_max_step.tolist()
        t1, n1 = self.caster.rays(a, np.broadcast_to(-UP, a.shape), dist, p.f_filter)
        hit = t1 < math.inf
        n1 = np.where(hit[:, None], n1, UP)
        t2, _ = self.caster.rays(a, -n1, dist, p.f_filter)
        self.cast_seconds += time.perf_counter() - t0
        p1 = a - UP * np.where(hit, t1, 0.0)[:, None]
        p2 = np.where((t2 < math.inf)[:, None], a - n1 * np.where(t2 < math.inf, t2, 0.0)[:, None], p1)
        # the ankle sits distanceToGround along the normal above the surface point, relative
        # to where it sits over the character's own floor
        rel = np.where(hit, p2[:, 1] + n1[:, 1] * p.f_dtg - p.f_dtg - fr.root_f, 0.0)
        goals = a + UP * rel[:, None]
        # the foot turned from up onto the normal (Unity's FromToRotation(up, normal) * foot)
        axis = np.cross(UP, n1)
        sn = np.sqrt(np.add.reduce(axis * axis, axis=-1))
        rots = fm.axis_angle_matrix(axis / np.maximum(sn, 1e-12)[:, None], np.arctan2(sn, n1[:, 1])) @ fr.Rf_anim
        hips = np.minimum.reduce(rel.reshape(-1, 2), axis=1) + p.hips_offset
        if self.debug is not None:
            dbg = self.debug
            dbg.segments(a, a - UP * p.f_max_step[:, None], ORANGE)
            dbg.segments(a, a - n1 * p.f_max_step[:, None], ORANGE)
            dbg.crosses(p1[hit], 0.03, GREEN)
            self._debug_goals(fr, goals, rots, hips)
        return goals, rots, c.copy(), hips, self._knee_plane_poles(fr)

    # ---- thesis (SPEC algorithms 2-4) ----------------------------------------------------
    def _thesis(self, fr, c, p, dt):
        F = self.F
        a, toe = fr.a, fr.toe
        fresh = self.fresh.repeat(2)
        s_foot = _rate(p.foot_speed.repeat(2), dt)
        qc = fr.q_char_f  # the character's rotation, as the boxes' (F, 4)
        need = np.ones(F, dtype=bool)
        # 1. box casts down from the ankle and from the toes
        tA, wA, nA, _ = self._box_casts(a, qc, p.f_ankle_shape, p, need, False)
        tT, wT, nT, _ = self._box_casts(toe, qc, p.f_toes_shape, p, need, False)
        gA = _contact_height(a[:, 1], a[:, 0], a[:, 2], tA, wA, nA, p.f_ankle_half[:, 1])
        gT = _contact_height(toe[:, 1], toe[:, 0], toe[:, 2], tT, wT, nT, p.f_toes_half[:, 1])
        # 2. pitch: the rotation taking forward * footLength onto toesHit - ankleHit
        v_anim = fr.fwd_f * self.f_foot_len[:, None]
        v_hit = _stack((toe[:, 0] - a[:, 0], gT - gA, toe[:, 2] - a[:, 2]), axis=-1)
        ok = np.isfinite(gA) & np.isfinite(gT)
        v_hit = np.where(ok[:, None], v_hit, v_anim)
        ok &= np.abs(np.sqrt(np.add.reduce(v_hit * v_hit, axis=-1)) - self.f_foot_len) <= p.f_max_fld
        v_hit = np.where(ok[:, None], v_hit, v_anim)
        axis = np.cross(v_anim, v_hit)
        sn = np.sqrt(np.add.reduce(axis * axis, axis=-1))
        ang = np.minimum(np.arctan2(sn, np.add.reduce(v_anim * v_hit, axis=-1)), p.f_max_rot)  # clamped
        axis = np.where((sn > 1e-12)[:, None], axis / np.maximum(sn, 1e-12)[:, None], UP)
        pitch_m = fm.axis_angle_matrix(axis, ang)
        neutral = fr.Rc_f @ self.f_neutral
        r_target = pitch_m @ neutral
        prev = np.where(fresh[:, None, None], r_target, self.rot_s)
        r_s = fm.lerp_rotation(prev, r_target, s_foot)
        self.rot_s[:] = r_s
        p_s = r_s @ neutral.transpose(0, 2, 1)  # the smoothed pitch
        # 3. cast again from mid-foot with the box turned by that rotation
        mid = 0.5 * (a + toe)
        box_q = fm.matrix_to_quat(p_s @ fr.Rc_f)
        tM, _, _, _ = self._box_casts(mid, box_q, p.f_ankle_shape, p, need, False)
        # 4. the ankle target: mid-foot minus half the turned ankle->toes vector, lowered by
        #    the hit distance plus distanceToGround; kept relative to the character
        v_rot = _mv(p_s, v_anim)
        target = mid - 0.5 * v_rot
        ty = target[:, 1] - tM - p.f_dtg
        rel = np.where(tM < math.inf, ty - fr.root_f, 0.0)
        prev_y = np.where(fresh, rel, self.y_s)
        y = prev_y + (rel - prev_y) * s_foot
        self.y_s[:] = y
        goals = a + UP * y[:, None]
        # hips: offset = min(left.y, right.y) - normal hips height, lerped in world space
        hips_ws_y = fr.hips_ws_y
        h_target = hips_ws_y + np.minimum.reduce(rel.reshape(-1, 2), axis=1) + p.hips_offset
        prev_h = np.where(self.fresh, h_target, self.hips_y)
        h_y = prev_h + (h_target - prev_h) * _rate(p.hips_speed, dt)
        self.hips_y[:] = h_y
        hips = h_y - hips_ws_y
        if self.debug is not None:
            dbg = self.debug
            for o, tt, half in ((a, tA, p.f_ankle_half), (toe, tT, p.f_toes_half)):
                dbg.segments(o, o - UP * p.f_max_step[:, None], YELLOW)
                h = tt < math.inf
                dbg.boxes((o - UP * np.where(h, tt, 0.0)[:, None])[h], half[h], qc[h], GREEN)
            dbg.segments(mid, mid - UP * p.f_max_step[:, None], PURPLE)
            h = tM < math.inf
            dbg.boxes((mid - UP * np.where(h, tM, 0.0)[:, None])[h], p.f_ankle_half[h], box_q[h], BLUE)
            dbg.crosses(_stack((target[:, 0], ty, target[:, 2]), axis=-1)[h], 0.02, WHITE)
            self._debug_goals(fr, goals, r_s, hips)
        return goals, r_s, c.copy(), hips, self._knee_plane_poles(fr)

    # ---- full (ours) ---------------------------------------------------------------------
    def _full(self, fr, c, step_dy, p, dt):
        if self._jit:
            return self._full_kernel(fr, c, step_dy, p, dt)
        F = self.F
        fresh_n = self.fresh
        any_fresh = bool(fresh_n.any())  # (after the first frame, mostly none: the np.where on it skipped)
        fresh = fresh_n.repeat(2) if any_fresh else None
        a, toe = fr.a, fr.toe
        # 1. locks: a planted foot (curve <= lockThreshold) keeps where it stands; it lets go
        #    when its curve rises past unlockThreshold or the animation has carried it too far
        lock_ok = p.f_stance_locking & ~fresh if any_fresh else p.f_stance_locking
        dxz = a[:, 0:3:2] - self.lock_xz  # (x and z: a view, not a fancy-indexed copy)
        far = _sq2(dxz) > p.f_lock_dist ** 2
        stay = self.locked & lock_ok & (c < p.f_unlock) & ~far
        # the foot's heading now (a locked foot that turns more than ~8 degrees looks again)
        hd = toe - a
        hxz = np.sqrt(hd[:, 0] ** 2 + hd[:, 2] ** 2)
        okh = hxz > 1e-4
        m = np.maximum(hxz, 1e-12)
        hx, hz = hd[:, 0] / m, hd[:, 2] / m
        if not _all(okh):  # a foot pointing straight down: the character's forward
            hx = np.where(okh, hx, fr.fwd_f[:, 0])
            hz = np.where(okh, hz, fr.fwd_f[:, 2])
        # turn steps (anim/foot_step.py): a held foot keeps its heading as well; one the
        # animation wants stepDistance or stepAngle away steps there, one foot at a time
        rf = fr.Rf_anim  # the animated foot's rotation, turned to a held heading below
        go = None
        yaw_held = stay & p.f_steps if p.any_steps else None
        if yaw_held is not None and np.count_nonzero(yaw_held):
            cs, sn = heading_turn(hx, hz, self.hold_h, yaw_held)  # the turn to the held heading
            dist = np.hypot(a[:, 0] - self.hold_xz[:, 0], a[:, 2] - self.hold_xz[:, 1])
            urge = step_urge(dist, np.arctan2(sn, cs), p.f_step_dist, p.f_step_angle)
            want = yaw_held & (c <= p.f_lock) & (urge > 1.0)
            if np.count_nonzero(want):
                go = step_starts(yaw_held, np.where(want, urge, 0.0))
                if np.count_nonzero(go):
                    stay = stay & ~go
                    cs, sn = np.where(go, 1.0, cs), np.where(go, 0.0, sn)
            # the held heading (no turn for the other feet), and the toes turned with it; no
            # more than HOLD_YAW_MAX stepAngle from the animated heading: a foot that cannot
            # step (the other being in the air) turns on its middle beyond that
            over = cs < p.f_hold_cos
            if np.count_nonzero(over):
                cs, sn = np.where(over, p.f_hold_cos, cs), np.where(over, np.copysign(p.f_hold_sin, sn), sn)
            R_psi = yaw_rotations(cs, sn)
            hx, hz = hx * cs + hz * sn, hz * cs - hx * sn
            self.hold_h = _stack((hx, hz), axis=-1)  # (only a held foot's is read)
            hd = _mv(R_psi, hd)
            rf = R_psi @ rf
        let_go = self.locked & ~stay
        if np.count_nonzero(let_go):  # a turn step takes stepTime, any other letting-go unlockBlendTime
            self.turn_step = np.where(let_go, False if go is None else go, self.turn_step)
            self.blend_t = np.where(let_go, np.where(self.turn_step, p.f_step_time, p.f_blend_time), self.blend_t)
            self.unlock_t = np.where(let_go, 0.0, self.unlock_t + dt)
        else:
            self.unlock_t = self.unlock_t + dt
        # (a foot that let go locks again once it is back on its live goal: locking during the
        #  blend would hold it where it let go, and it would let go again at once)
        new_lock = lock_ok & ~self.locked & (c <= p.f_lock) & (self.unlock_t >= self.blend_t)
        turned = hx * self.lock_h[:, 0] + hz * self.lock_h[:, 1] < 0.99
        # ... or whose toes have moved about its ankle (a heel coming up carries the sole
        #     forward: its front may come over the next step's riser)
        rel = hd[:, 0:3:2]
        d_rel = rel - self.lock_rel
        moved = _sq2(d_rel) > TOE_MOVE ** 2
        reuse = stay & p.f_reuse & ~turned & ~moved
        need = ~reuse
        # 2. box casts from the ankle and the toes, raised by half the step reach, the boxes
        #    turned with the foot's heading (a locked foot keeps the heading it locked with)
        hx = np.where(reuse, self.lock_h[:, 0], hx)
        hz = np.where(reuse, self.lock_h[:, 1], hz)
        h = np.zeros((F, 3))
        h[:, 0], h[:, 2] = hx, hz
        yaw = np.arctan2(hx, hz)
        q2 = np.zeros((2 * F, 4))  # the ankles' rows, then the toes'
        q2[:F, 1], q2[:F, 3] = np.sin(0.5 * yaw), np.cos(0.5 * yaw)
        q2[F:] = q2[:F]
        q_yaw = q2[:F]
        lift = p.f_raise
        o2 = np.concatenate((a, toe))
        if np.count_nonzero(stay):  # a held foot looks where it is held, not where the animation has it
            held_xz = o2.reshape(2, F, 3)[:, :, 0:3:2]  # (the ankles' x, z and the toes')
            np.copyto(held_xz[0], self.lock_xz, where=stay[:, None])
            np.copyto(held_xz[1], self.lock_xz + rel, where=stay[:, None])
        o2[:, 1] += p.f2_raise
        oa, ot = o2[:F], o2[F:]
        t2, w2, n2, c2 = self._box_casts(o2, q2, p.f2_shapes, p, np.concatenate((need, need)), p.any_raised, True)
        g2 = _contact_height(o2[:, 1], o2[:, 0], o2[:, 2], t2, w2, n2, p.f2_half_up)
        tA, wA, nA, cA, gA = t2[:F], w2[:F], n2[:F], c2[:F], g2[:F]
        tT, nT, cT, gT = t2[F:], n2[F:], c2[F:], g2[F:]
        h2 = np.isfinite(g2)
        hA, hT = h2[:F], h2[F:]
        # 3. the ground's tilt under the foot: pitch from the two hits (rejected past
        #    maxFootLengthDifference), roll from their normals; smoothed like the position
        both = hA & hT
        rise = np.where(both, gT - gA, 0.0)
        ok = both & (np.abs(np.hypot(hxz, rise) - self.f_foot_len) <= p.f_max_fld)
        pitch = _clip(np.where(ok, np.arctan2(rise, np.maximum(hxz, 1e-6)), 0.0), -p.f_max_rot, p.f_max_rot)
        if p.any_roll:
            n2z = np.where(h2[:, None], n2, 0.0)
            nsum = n2z[:F] + n2z[F:]
            side_n = -nsum[:, 0] * hz + nsum[:, 2] * hx  # normal . (h x up)
            up_n = nsum[:, 1] > 0.5 * np.sqrt(_dot3(nsum, nsum))
            roll = np.where(up_n if p.all_roll else p.f_roll & up_n, np.arctan2(side_n, np.maximum(nsum[:, 1], 1e-9)),
                            0.0)
            roll = _clip(roll, -p.f_max_rot, p.f_max_rot)
        else:  # footRoll off for every character: no roll (what the clip of 0 gives)
            roll = np.zeros(F)
        s = p.foot_rate(dt)
        s_near = 1.0 - (1.0 - s) * _clip(c * 4.0, 0.0, 1.0)
        s = s_near if p.all_adaptive else np.where(p.f_adaptive, s_near, s)
        ang = _stack((pitch, roll), axis=-1)
        prev_ang = np.where(fresh[:, None], ang, self.ang_s) if any_fresh else self.ang_s
        ang_s = np.where(reuse[:, None], self.ang_s, prev_ang + (ang - prev_ang) * s[:, None])
        # 4. cast again from mid-foot with the box turned to the ground. Where both hits lie on
        #    one plane of one collider (same normal, the toes' height on the ankle's plane) the
        #    two boxes, which together cover the mid-foot box, have seen that plane: the mid
        #    cast's answer is the plane's height there, and it is not cast
        om = 0.5 * (oa + ot)
        ny = np.where(hA, nA[:, 1], 1.0)
        o2r = o2.reshape(2, F, 3)  # the ankle's contact plane under the ankle box (0) and the toes box (1)
        plane2 = wA[:, 1] - (nA[:, 0] * (o2r[:, :, 0] - wA[:, 0]) + nA[:, 2] * (o2r[:, :, 2] - wA[:, 2])) / ny
        dn = np.abs(nA - nT)
        on_plane = np.abs(plane2 - g2.reshape(2, F)) < 1e-3
        planar = (both & (cA == cT) & (cA >= 0) & (nA[:, 1] > 0.5)
                  & (np.maximum(np.maximum(dn[:, 0], dn[:, 1]), dn[:, 2]) < 1e-4)
                  & on_plane[0] & on_plane[1])
        mid = need & ~planar
        im = mid.nonzero()[0]
        if 2 * len(im) < F:  # the box turned to the ground only where it is cast (row by row the same)
            box_q = np.zeros((F, 4))
            if len(im):
                box_q[im] = _tilt_quat(h[im], ang_s[im, 0], ang_s[im, 1], yaw[im])
        else:
            box_q = _tilt_quat(h, ang_s[:, 0], ang_s[:, 1], yaw)
        tM, wM, nM, _ = self._box_casts(om, box_q, p.f_ankle_shape, p, mid, p.any_raised)
        # the turned box's bottom face is the sole's plane: the sole's middle rests where the
        #    centre of that face is at impact (against an edge as well as on a surface)
        cos_s = np.cos(ang_s)
        gM = np.where(tM < math.inf, om[:, 1] - tM - np.abs(cos_s[:, 0] * cos_s[:, 1])
                      * p.f_ankle_half[:, 1], np.nan)
        gM = np.where(planar & need, 0.5 * (gA + gT), gM)  # a plane's height at the middle
        # a locked foot's ground is what it found when it locked (static world: exact)
        # toes over a drop too deep to be one surface with the heel's (the pitch was
        # rejected) hang: the foot rests on the ankle's ground and the mid cast
        # the ground under the boxes' far edges (behind the heel, past the toes) where the plane
        # of the contact rises toward them (an end of the sole over a slope or a bend would dig
        # in), never above the box's bottom at impact (nothing is inside the box then)
        hang = both & ~ok & (rise < 0.0)
        lowest = o2[:, 1] - t2 - p.f2_half_up
        h2r, n2r = h2.reshape(2, F), n2.reshape(2, F, 3)  # the ankles' rows (0) and the toes' (1)
        slope2 = np.where(h2r & (n2r[..., 1] > 0.5), -(n2r[..., 0] * hx + n2r[..., 2] * hz)
                          / np.where(h2r, n2r[..., 1], 1.0), 0.0)
        # (behind the heel the slope down the heading rises: -slope; past the toes +slope)
        g_ends = np.minimum(g2.reshape(2, F) + np.maximum(slope2 * _BACK_FRONT, 0.0) * p.f2_half_z,
                            lowest.reshape(2, F))
        g_back = g_ends[0]
        g_t = np.where(hang, np.nan, gT)
        g_tip = np.where(hang, np.nan, g_ends[1])
        g3 = _stack((gA, g_t, gM, g_back, g_tip), axis=-1)
        g3 = np.where(reuse[:, None], self.lock_g, g3)
        # 5. the goal rotation: the animated foot tilted with the ground, by the rotation
        #    weight (1 - curve: planted feet fit the ground; the SPEC's curve as an option)
        rw = (1.0 - c) if p.all_stance_rot else np.where(p.f_stance_rot, 1.0 - c, c)
        aw = ang_s * rw[:, None]
        c_aw, s_aw = np.cos(aw), np.sin(aw)
        r_goal = _tilt(h, c_aw[:, 0], s_aw[:, 0], c_aw[:, 1], s_aw[:, 1]) @ rf
        # 6. the ankle height that rests the turned sole on the highest ground under it
        #    (heel over the ankle cast, ball over the toes cast, their middle over the mid
        #    cast), against where the animated foot rests on the character's own floor
        sole_fs = r_goal @ self.f_sole_fs  # (F, 3, 4): the heel, the ball, and fs below
        sole0_y = fr.Rf_anim[:, 1:2] @ self.f_sole  # (F, 1, 2): the animated heel's and ball's heights
        sy = sole_fs[:, 1, :2]
        # the ends of the sole over the boxes' far edges: behind the heel (ankle box) and at
        # the toe tip (toes box), so that a pitched foot does not dig an end in
        # (and its sides: a foot rolled by the animation digs an edge in by half its width)
        # (fs: the character's forward and side, turned with the foot, sole_fs[:, :, 2:])
        fy, wy = sole_fs[:, 1, 2], np.abs(sole_fs[:, 1, 3])
        back_tip = sy + fy[:, None] * p.f_back_tip  # behind the heel, at the toe tip
        w_at = wy[:, None] * p.f_half_x  # the sides: the ankle box's and the toes box's half width
        e = np.fmax(g3[:, 0:2] - sy, g3[:, 3:5] - back_tip) + w_at
        support = np.fmax(np.fmax(e[:, 0], e[:, 1]), g3[:, 2] - 0.5 * (sy[:, 0] + sy[:, 1]) + w_at[:, 0])
        flat = fr.root_f - np.minimum(sole0_y[:, 0, 0], sole0_y[:, 0, 1])
        found = np.isfinite(support)
        target = np.where(found, support - flat, 0.0)  # the ground offset
        # 7. smoothing: footIKSpeed in the swing; near the ground (adaptive) the foot follows
        #    the ground exactly, so that it lands where the ground is
        prev_y = np.where(fresh, target, self.y_s) if any_fresh else self.y_s
        y = prev_y + (target - prev_y) * s
        live = a + UP * y[:, None]
        # (never below the ground: an animated foot that sinks into its own floor, as the
        #  clips' feet do by a centimetre at heel strike, is held on the ground)
        live[:, 1] = np.where(found, np.fmax(live[:, 1], support), live[:, 1])
        # 8. a locked foot stands on its ground where it locked, the animation's last lift
        #    fading out with the curve; a foot that lets go blends back to the live goal over
        #    unlockBlendTime
        lifted = np.maximum(a[:, 1] - flat, 0.0)  # the animation's own lift (not its sinking)
        fade = _clip(c / np.maximum(p.f_lock, 1e-6), 0.0, 1.0)
        # (the animation's pitch and turn of a held foot roll it about its contact, not about
        #  the ankle, which slid the sole ~1 cm a stance: see _roll_held)
        tip_ws = hold = None
        if np.count_nonzero(stay):
            if np.count_nonzero(stay & (self.hold_room < math.inf)):  # something ahead of a held foot's toes
                tip_ws = self._toe_end(fr, r_goal, p)
            hold = self._roll_held(stay, r_goal, sole0_y, tip_ws)
            goals = live.copy()  # a held foot: its rolled ankle, on its ground (where found)
            np.copyto(goals[:, 0:3:2], hold, where=stay[:, None])
            np.copyto(goals[:, 1], support + lifted * fade, where=stay & found)
        else:
            goals = live.copy()
        rots = r_goal
        unlocking = ~stay & (self.unlock_t < self.blend_t) & p.f_stance_locking
        n_unl = np.count_nonzero(unlocking)
        if n_unl:
            tb = _clip(self.unlock_t / self.blend_t, 0.0, 1.0)
            b = tb * tb * (3.0 - 2.0 * tb)
            moved = self.lock_pos + (live - self.lock_pos) * b[:, None]
            # a foot the animation has carried away while planted (a blend into a new clip)
            # steps to its live goal, lifted in an arc, rather than sliding over the ground;
            # a turn step (anim/foot_step.py) is lifted stepHeight
            far_xz = np.hypot(live[:, 0] - self.lock_pos[:, 0], live[:, 2] - self.lock_pos[:, 2])
            lift_s = np.where(self.turn_step, p.f_step_height, _clip(0.3 * far_xz - 0.01, 0.0, 0.06))
            up = step_arc(tb, lift_s)
            moved[:, 1] += up
            goals = np.where(unlocking[:, None], moved, goals)
            self.stepping[:] = (unlocking & ((up > 0.0) | self.turn_step)).reshape(-1, 2)
            if n_unl * 2 <= F:  # (row by row the same arithmetic: only the rows that unlock)
                ix = unlocking.nonzero()[0]
                rots = r_goal.copy()
                rots[ix] = fm.lerp_rotation(self.lock_rot[ix], r_goal[ix], b[ix])
            else:
                rots = np.where(unlocking[:, None, None], fm.lerp_rotation(self.lock_rot, r_goal, b), rots)
        else:
            self.stepping[:] = False
        any_new = new_lock.any()
        if any_new:
            self.lock_xz = np.where(new_lock[:, None], goals[:, 0:3:2], self.lock_xz)
        if hold is not None:
            self.hold_xz = hold  # (only a held foot's is read)
        if any_new:  # the room ahead of the toes' end, 1 cm over the sole (one short ray)
            self.hold_xz = np.where(new_lock[:, None], goals[:, 0:3:2], self.hold_xz)
            self.hold_h = np.where(new_lock[:, None], _stack((hx, hz), axis=-1), self.hold_h)
            if tip_ws is None:
                tip_ws = self._toe_end(fr, r_goal, p)
            self.hold_tip = np.where(new_lock, np.hypot(tip_ws[:, 0], tip_ws[:, 2]), self.hold_tip)
            ix = new_lock.nonzero()[0]
            org = goals[ix] + tip_ws[ix]
            org[:, 1] += TIP_PROBE_UP
            dirs = np.zeros((len(ix), 3))
            dirs[:, 0], dirs[:, 2] = hx[ix], hz[ix]
            t0 = time.perf_counter()
            toi, _ = self.caster.rays(org, dirs, [TIP_PROBE] * len(ix), [p.f_filter[i] for i in ix.tolist()])
            self.cast_seconds += time.perf_counter() - t0
            self.hold_room[ix] = np.where(np.isfinite(toi), np.maximum(toi - TIP_MARGIN, 0.0), np.inf)
        self.hold_rot = r_goal  # (only a held foot's is read, and one that locks now has r_goal)
        fresh_g = new_lock | (stay & ~reuse)  # locked feet that looked again keep what they saw
        if np.count_nonzero(fresh_g):
            self.lock_g = np.where(fresh_g[:, None], g3, self.lock_g)
            self.lock_h = np.where(fresh_g[:, None], _stack((hx, hz), axis=-1), self.lock_h)
            self.lock_rel = np.where(fresh_g[:, None], rel, self.lock_rel)
        held_now = stay | new_lock
        self.lock_pos = np.where(held_now[:, None], goals, self.lock_pos)  # where a letting-go starts
        self.lock_rot = np.where(held_now[:, None, None], rots, self.lock_rot)
        self.locked = held_now
        if any_new:
            self.unlock_t = np.where(new_lock, np.inf, self.unlock_t)
        offs = goals[:, 1] - a[:, 1]  # each foot's applied offset
        self.y_s[:] = np.where(stay, offs, y)
        self.ang_s[:] = ang_s
        # 9. hips: down by the lower foot's offset (thesis), further where a goal, or the
        #    ground a swinging foot is over, is out of the legs' reach (noOverextension);
        #    lerped by hipsIKSpeed with the change of the hips' vertical speed limited to
        #    hipsMaxAccel, so they never pop. The controller's step pop is taken into the
        #    offset (pelvisDamper) and smoothed away the same way.
        reach = p.f_reach_len
        hh = self._hips_batched(fr, offs, goals, flat, reach, fresh_n, step_dy, p, dt)
        # 10. heel-off: a held foot the hips (eased, so they can lag) leave out of the legs'
        #     reach turns about its toes, the heel coming up, rather than being dragged after
        #     the hips by the softened leg (which slides the planted sole, into a riser ahead)
        self._toe_keep = None
        pivot = held_now & p.f_overext
        if np.count_nonzero(pivot):
            turned = self._heel_off(fr, goals, rots, hh.repeat(2), reach, h, pivot, p, dt)
            if turned is not None:  # (none out of reach: goals, rots and the hips as they are)
                goals, rots = turned
                hh = self.hips_y.copy()
                self.lock_pos = np.where(held_now[:, None], goals, self.lock_pos)
                self.lock_rot = np.where(held_now[:, None, None], rots, self.lock_rot)
        if _all(p.f_hints):  # (the other branch only where some character has no hints)
            poles = _mv(fr.Rm[:, 0], self.f_knee_fwd)
        else:
            poles = np.where(p.f_hints[:, None], _mv(fr.Rm[:, 0], self.f_knee_fwd), self._knee_plane_poles(fr))
        if self.debug is not None:
            self._debug_casts(oa, ot, tA, tT, q_yaw, om, tM, box_q, need, lift, p)
            self._debug_goals(fr, goals, rots, hh, _mv(fr.R_f, poles))
        return goals, rots, self._ones_f, hh, poles

    def _full_kernel(self, fr, c, step_dy, p, dt):
        """``_full`` with its arithmetic compiled (anim/foot_kernels.py): the same steps, the
        casts between them made here."""
        F, wk = self.F, self._work
        stay, new_lock, reuse, need = wk["stay"], wk["new_lock"], wk["reuse"], wk["need"]
        h, yaw, q2, o2 = wk["h"], wk["yaw"], wk["q2"], wk["o2"]
        Pw, W, Rf_anim, fresh_n = fr.Pw, fr.W, fr.Rf_anim, self.fresh
        # 1-2. locks, headings, turn steps; the box casts' origins and boxes
        fk.full_pre(Pw, W, Rf_anim, c, fresh_n, dt, TOE_MOVE, p.any_steps,
                    self.locked, self.lock_xz, self.lock_h, self.lock_rel, self.unlock_t, self.blend_t,
                    self.turn_step, self.hold_h, self.hold_xz,
                    p.f_stance_locking, p.f_lock_dist, p.f_unlock, p.f_lock, p.f_steps, p.f_step_dist,
                    p.f_step_angle, p.f_hold_cos, p.f_hold_sin, p.f_step_time, p.f_blend_time, p.f_reuse, p.f2_raise,
                    stay, new_lock, reuse, wk["hxz"], wk["rel"], wk["rf"], h, yaw, q2, o2)
        np.logical_not(reuse, out=need)
        hits2 = self._box_rows(o2, q2, p.f2_shapes, p, np.concatenate((need, need)), p.any_raised, True)
        # 2-4. the ground under the boxes and its tilt; the mid-foot casts
        g2, om, box_q, mid, planar = wk["g2"], wk["om"], wk["box_q"], wk["mid"], wk["planar"]
        fk.full_mid(o2, hits2, p.f2_half_up, wk["hxz"], h, yaw, c, fresh_n, need, reuse,
                    self.f_foot_len, p.f_max_fld, p.f_max_rot, p.f_roll, p.foot_rate(dt), p.f_adaptive, self.ang_s,
                    g2, wk["hang"], wk["s"], om, planar, mid, box_q)
        hitsM = self._box_rows(om, box_q, p.f_ankle_shape, p, mid, p.any_raised)
        # 4-8. the ground under the sole, the goals, the locks
        goals, rots, tip_ws = wk["goals"], wk["rots"], wk["tip_ws"]
        any_new = fk.full_post(o2, hits2, g2, p.f2_half_up, p.f2_half_z, wk["hang"], om, hitsM, self.ang_s,
                               p.f_ankle_half_y, planar, need, reuse, c,
                               p.f_stance_rot, h, wk["rf"], self.f_sole, self.f_fwd_side_foot, p.f_back_tip,
                               p.f_half_x, Rf_anim, W, fresh_n, wk["s"], p.f_lock, Pw, fr.G, self.f_ball_t,
                               self.f_fwd_t, p.f_toes_half_z, self.f_sole_mid, self.f_sole_half, p.f_step_height,
                               p.f_stance_locking, stay, new_lock, wk["rel"],
                               self.y_s, self.lock_g, self.hold_room, self.hold_rot, self.hold_xz, self.lock_xz,
                               self.hold_h, self.hold_tip, self.unlock_t, self.blend_t, self.lock_pos, self.lock_rot,
                               self.turn_step, self.lock_h, self.lock_rel, self.locked,
                               goals, rots, wk["stepping"], wk["flat"], wk["offs"], tip_ws)
        self.stepping[:] = wk["stepping"].reshape(-1, 2)
        if any_new:  # the room ahead of the toes' end, 1 cm over the sole (one short ray)
            ix = new_lock.nonzero()[0]
            org = goals[ix] + tip_ws[ix]
            org[:, 1] += TIP_PROBE_UP
            t0 = time.perf_counter()
            toi, _ = self.caster.rays(org, h[ix], [TIP_PROBE] * len(ix), [p.f_filter[i] for i in ix.tolist()])
            self.cast_seconds += time.perf_counter() - t0
            self.hold_room[ix] = np.where(np.isfinite(toi), np.maximum(toi - TIP_MARGIN, 0.0), np.inf)
        # 9. hips
        flat, offs, reach = wk["flat"], wk["offs"], p.f_reach_len
        base, drop, room_up, hip_y, org, has_org = (wk[k] for k in ("base", "drop", "room_up", "hip_y", "org",
                                                                    "has_org"))
        fk.hips_reach(offs, p.hips_offset, Pw, goals, flat, reach, p.f_overext, W, self.prev_root_xz, fresh_n,
                      p.hipsLookAhead, p.max_step, dt, base, drop, room_up, hip_y, org, has_org)
        tois = wk["tois"]
        tois[:] = np.inf
        self._ahead = None
        if has_org.any():
            m = has_org.nonzero()[0]
            t0 = time.perf_counter()
            ta = self.caster.down_tois(org[m], (1.5 * p.max_step[m]).tolist(), [p.f_filter[2 * i] for i in m.tolist()])
            self.cast_seconds += time.perf_counter() - t0
            tois[m] = ta
            self._ahead = (org[m], ta)
        fk.hips_follow(base, drop, room_up, org, has_org, tois, Pw, hip_y, flat, reach, W, fr._model,
                       int(self.rig.hips), self.prev_fk_h, self.hips_y, self.hips_v, fresh_n, p.pelvisDamper,
                       _c64(step_dy), p.hips_rate(dt), p.hipsMaxAccel, dt, FK_HIPS_FREE)
        # 10. heel-off
        held_now = self.locked
        n_turned = fk.heel_off(goals, rots, Pw, Rf_anim, h, self.hips_y, self.hips_v, reach, held_now & p.f_overext,
                               held_now, dt, HEEL_OFF_MAX, self._keep_R, self.lock_pos, self.lock_rot)
        self._toe_keep = (np.isfinite(self._keep_R[:, 0, 0]).nonzero()[0], None) if n_turned else None
        hh = self.hips_y.copy()
        poles = wk["poles"]
        fk.knee_poles(fr.G, self.f_knee_fwd, poles)
        if not _all(p.f_hints):
            poles = np.where(p.f_hints[:, None], poles, self._knee_plane_poles(fr))
        if self.debug is not None:
            lift = p.f_raise
            self._debug_casts(o2[:F], o2[F:], hits2[:F, 0], hits2[F:, 0], q2[:F], om, hitsM[:, 0], box_q, need, lift, p)
            self._debug_goals(fr, goals, rots, hh, _mv(fr.R_f, poles))
        return goals, rots, self._ones_f, hh, poles  # (the work buffers: solve copies what it keeps)

    def _debug_casts(self, oa, ot, tA, tT, q_yaw, om, tM, box_q, need, lift, p):
        """The casts of this solve; a held foot that reuses what it saw (castReuse) shows its
        last casts, which are still where they were (the foot has not moved)."""
        dbg = self.debug
        last = self._debug_last
        now = (oa, ot, tA, tT, q_yaw, om, tM, box_q, need)
        for kept, new in zip(last, now):
            kept[need] = new[need]
        oa, ot, tA, tT, q_yaw, om, tM, box_q, ever = last
        need = ever.copy()  # every foot that has cast
        reach_len = np.where(lift > 0.0, 2.0 * lift, p.f_max_step)[:, None]
        for o, tt, half in ((oa, tA, p.f_ankle_half), (ot, tT, p.f_toes_half)):
            dbg.segments(o[need], (o - UP * reach_len)[need], YELLOW)
            hit = tt < math.inf
            dbg.boxes((o - UP * np.where(hit, tt, 0.0)[:, None])[hit], half[hit], q_yaw[hit], GREEN)
        dbg.segments(om[need], (om - UP * reach_len)[need], PURPLE)
        hit = tM < math.inf
        dbg.boxes((om - UP * np.where(hit, tM, 0.0)[:, None])[hit], p.f_ankle_half[hit], box_q[hit], BLUE)
        if self._ahead is not None:
            org, ta = self._ahead
            dbg.segments(org, org - UP * np.where(np.isfinite(ta), ta, 0.0)[:, None], ORANGE)

    def _toe_end(self, fr, r_goal, p):
        """The toes' end (F, 3) from the ankle: the toes box's front on the sole, carried by
        the animated toes, turned with the foot's goal ``r_goal``."""
        tip_a = (fr.toe - fr.a) + _mv(fr.R_f @ fr.Rm[:, 3], self.f_ball_t + self.f_fwd_t * p.f_toes_half[:, 2, None])
        return _mv(r_goal @ fr.Rf_anim.transpose(0, 2, 1).copy(), tip_a)  # (a copy: faster)

    def _roll_held(self, stay, r_goal, sole0_y, tip):
        """The ankle (xz, (F, 2)) of each held foot (``stay``; the other rows are not used)
        after its turn from last frame's ``hold_rot`` to ``r_goal``, rolled about its contact:
        the sole's middle (between the sole under the ankle and under the toes joint) where the
        animated foot's heel is down or the foot flat, the ball (under the toes joint) where the
        heel is up (``sole0_y``: the animated heel's and ball's heights (F, 1, 2); blended over 1 cm). That point
        stays where it is and the ankle moves about it: the sole does not slide (the old lock
        held the ankle, and the sole swept about it as the foot's pitch and heading changed).
        ``tip`` (F, 3): the toes' end from the ankle (None: no foot has anything ahead)."""
        u = _clip(-100.0 * (sole0_y[:, 0, 1] - sole0_y[:, 0, 0]), 0.0, 1.0)  # 1: the heel is 1 cm up
        piv = self.f_sole_mid + self.f_sole_half * u[:, None]  # foot local (F, 3)
        move = _mv(r_goal - self.hold_rot, piv)
        out = self.hold_xz - move[:, 0:3:2]
        if tip is None:
            return out
        # ... and its toes' end does not come forward into what was ahead of it when it touched
        #     down (``hold_room``: a foot set down against a riser would roll its toes into it;
        #     along the heading it touched down with, its reach from the ankle taken whatever
        #     the heading, so that a foot turned about its middle is not pushed back)
        h0 = self.hold_h
        ahead = ((out[:, 0] - self.lock_xz[:, 0]) * h0[:, 0] + (out[:, 1] - self.lock_xz[:, 1]) * h0[:, 1]
                 + np.hypot(tip[:, 0], tip[:, 2]) - self.hold_tip)
        out -= h0 * np.maximum(ahead - self.hold_room, 0.0)[:, None]
        return out

    def _hips_batched(self, fr, offs, goals, flat, reach, fresh_n, step_dy, p, dt):
        """Step 9 of ``_full`` batched (foot_kernels.hips_reach / hips_follow per character):
        the hips offset of each character (N,); updates the follower's state."""
        base = _pair_min(offs) + p.hips_offset
        base_f = base.repeat(2)
        hip = fr.hip.copy()
        hip[:, 1] += base_f
        grounded = np.minimum(goals[:, 1], flat + offs)
        dx, dz = goals[:, 0] - hip[:, 0], goals[:, 2] - hip[:, 2]
        horiz2 = dx * dx + dz * dz
        room = np.sqrt(np.maximum(reach * reach - horiz2, 0.0))
        inside = horiz2 < reach * reach
        drop = np.maximum(np.where(inside, hip[:, 1] - goals[:, 1] - room, hip[:, 1] - goals[:, 1]),
                          np.where(inside, hip[:, 1] - grounded - room, hip[:, 1] - grounded))
        # (room: how far the hips could still rise before a foot is out of reach)
        room_up = -_pair_max(np.where(p.f_overext, drop, -np.inf))
        drop = np.where(p.f_overext, np.maximum(drop, 0.0), 0.0)
        drop = _pair_max(drop)
        # the ground ahead on the character's path (hipsLookAhead seconds at its speed): the
        # next foot lands about there, so the hips start down before a step down, not after
        root_xz = fr.root_xz
        any_fresh = fresh_n.any()
        vel = (root_xz - self.prev_root_xz) / dt
        if any_fresh:
            vel = np.where(fresh_n[:, None], 0.0, vel)
        self.prev_root_xz[:] = root_xz
        ahead = root_xz + vel * p.hipsLookAhead[:, None]
        moving = p.f_overext[::2] & (_sq2(ahead - root_xz) > 1e-6)
        if np.count_nonzero(moving):
            m = np.nonzero(moving)[0]
            org = _stack((ahead[m, 0], fr.root[m] + 0.5 * p.max_step[m], ahead[m, 1]), axis=-1)
            t0 = time.perf_counter()
            ta = self.caster.down_tois(org, (1.5 * p.max_step[m]).tolist(), [p.f_filter[2 * i] for i in m.tolist()])
            self.cast_seconds += time.perf_counter() - t0
            ga = org[:, 1] - ta + _pair_max(flat - fr.root_f)[m]  # an ankle standing there
            hm = hip.reshape(-1, 2, 3)[m]
            hz2 = (hm[..., 0] - org[:, None, 0]) ** 2 + (hm[..., 2] - org[:, None, 2]) ** 2
            rm = reach.reshape(-1, 2)[m]
            need_d = hm[..., 1] - ga[:, None] - np.sqrt(np.maximum(rm * rm - hz2, 0.0))
            need_d = np.where(np.isfinite(ta)[:, None] & (hz2 < rm * rm), need_d, 0.0)
            drop[m] = np.maximum(drop[m], np.maximum(need_d[:, 0], need_d[:, 1]))
            self._ahead = (org, ta)
        else:
            self._ahead = None
        h_target = base - drop
        # the pelvis damper takes the controller's pop, and the part of the animation's own
        # hips move beyond FK_HIPS_FREE in the frame (a blend that jumps when the speed drops), into
        # the offset, which then eases back
        fk_h = fr.hips_ws_y - fr.root
        d_fk = np.where(fresh_n, 0.0, fk_h - self.prev_fk_h) if any_fresh else fk_h - self.prev_fk_h
        self.prev_fk_h[:] = fk_h
        excess = np.sign(d_fk) * np.maximum(np.abs(d_fk) - FK_HIPS_FREE, 0.0)
        prev_h = self.hips_y - np.where(p.pelvisDamper, step_dy + excess, 0.0)
        if any_fresh:
            prev_h = np.where(fresh_n, h_target, prev_h)
        want = (h_target - prev_h) * p.hips_rate(dt) / dt
        hv = np.where(fresh_n, want, self.hips_v) if any_fresh else self.hips_v
        acc = p.hipsMaxAccel * dt
        hv = hv + _clip(want - hv, -acc, acc)
        # rising, no faster than stops at hipsMaxAccel where the legs' reach ends (an eased
        # follower coming back from a pop overshoots, and would lift the hips out of reach)
        ceiling = base + room_up
        hv = np.where(hv > 0.0, np.minimum(hv, np.sqrt(2.0 * p.hipsMaxAccel * np.maximum(ceiling - prev_h, 0.0))), hv)
        hh = prev_h + hv * dt
        self.hips_v[:] = hv
        self.hips_y[:] = hh
        return hh

    def _heel_off(self, fr, goals, rots, hips_f, reach, h, pivot, p, dt):
        """Held feet (``pivot``) whose ankle goal is out of ``reach`` of the hip (after the
        hips offset ``hips_f``) turn about their toes joint, about the foot's side axis, by
        the smallest angle that brings the ankle back within reach (at most HEEL_OFF_MAX):
        the ankle and heel rise, the toes stay where they are planted (``_apply`` keeps the
        toes' rotation, ``_toe_keep``). Where even that is out of reach the hips come down.
        Returns the new (goals, rots), None where no foot is out of reach."""
        hip = fr.hip + UP * hips_f[:, None]
        dg = goals - hip
        out = pivot & (_dot3(dg, dg) > reach * reach)
        if not np.count_nonzero(out):
            return None
        ix = out.nonzero()[0]  # (the few feet out of reach: the rest on them alone)
        g, rt, hp, rc = goals[ix], rots[ix], hip[ix], reach[ix]
        new_goal, R, stuck = _heel_off_numpy(g, rt, fr.Rf_anim[ix], fr.toe[ix] - fr.a[ix], h[ix], hp, rc)
        self._toe_keep = (ix, R)
        goals = goals.copy()
        goals[ix] = new_goal
        rots = rots.copy()
        rots[ix] = R @ rt
        if np.count_nonzero(stuck):  # the hips come no higher than the turned foot can be reached from
            gs = goals[ix]
            dx, dz = gs[:, 0] - hp[:, 0], gs[:, 2] - hp[:, 2]
            room = np.sqrt(np.maximum(rc * rc - dx * dx - dz * dz, 0.0))
            top = np.full(self.F, np.inf)
            top[ix] = np.where(stuck, gs[:, 1] + room - hp[:, 1] + hips_f[ix], np.inf)
            top = _pair_min(top)
            lower = top < self.hips_y
            if np.count_nonzero(lower):  # (the follower's speed becomes the move it made: no second jolt)
                was = self.hips_y - self.hips_v * dt
                self.hips_v = np.where(lower, (top - was) / dt, self.hips_v)
                self.hips_y = np.where(lower, top, self.hips_y)
        return goals, rots

    # ---- knee poles (model space) --------------------------------------------------------
    def _knee_plane_poles(self, fr):
        """No hint (what the thesis had): the current knee bend direction, the knee's offset
        from the hip-ankle line; the character's forward where the leg is straight."""
        P = fr.P
        h, k, a = P[:, 0], P[:, 1], P[:, 2]
        d = fm.normalize(a - h)
        off = (k - h) - np.add.reduce((k - h) * d, axis=-1)[:, None] * d
        n = np.sqrt(np.add.reduce(off * off, axis=-1))
        return np.where((n > 1e-4)[:, None], off / np.maximum(n, 1e-12)[:, None], FWD)

    def _debug_goals(self, fr, goals, rots, hips, poles_ws=None):
        dbg = self.debug
        dbg.crosses(goals, 0.03, RED)
        fwd = _mv(rots, _mtv(self.f_neutral, FWD * np.ones((self.F, 1))))
        dbg.segments(goals, goals + 0.12 * fwd, RED)
        knee = fr.Pw[:, 1]
        if poles_ws is None:
            poles_ws = _mv(fr.R_f, _mv(fr.Rm[:, 0], self.f_knee_fwd))
        dbg.segments(knee, knee + 0.25 * poles_ws, MAGENTA)
        hp = fr.hips_ws
        dbg.segments(hp, hp + UP * hips[:, None], CYAN)
        dbg.crosses(hp + UP * hips[:, None], 0.04, CYAN)


def _heel_off_numpy(g, rt, rf, toe_a, h, hp, rc):
    """``FootIK._heel_off``'s turn about the toes for the feet out of reach (K of them): goals
    g (K, 3), goal rotations rt and animated foot rotations rf (K, 3, 3), the animated toes
    from the ankle toe_a, headings h, hips hp (K, 3), reaches rc (K,). Returns the new goals
    (K, 3), the turns (K, 3, 3) and where even the largest turn does not reach (K,)."""
    delta = rt @ rf.transpose(0, 2, 1).copy()  # the goal turn (a copy: faster)
    pt = g + _mv(delta, toe_a)  # the toes joint at the goal: the pivot
    side = np.zeros((len(g), 3))
    side[:, 0], side[:, 2] = -h[:, 2], h[:, 0]  # h x up
    d = g - pt
    ds = np.add.reduce(d * side, axis=1)
    cen = pt + side * ds[:, None]
    dp = d - side * ds[:, None]
    rho = np.sqrt(np.add.reduce(dp * dp, axis=1))
    e1 = dp / np.maximum(rho, 1e-12)[:, None]
    e2 = fm.cross(side, e1)
    hc = hp - cen
    ca, cb = np.add.reduce(hc * e1, axis=1), np.add.reduce(hc * e2, axis=1)
    k = (np.add.reduce(hc * hc, axis=1) + rho * rho - rc * rc) / np.maximum(2.0 * rho, 1e-12)
    r = np.hypot(ca, cb)
    base = np.arctan2(cb, ca)
    off = np.arccos(_clip(k / np.maximum(r, 1e-12), -1.0, 1.0))
    t1 = np.angle(np.exp(1j * (base + off)))  # the two turns that reach, wrapped to (-pi, pi]
    t2 = np.angle(np.exp(1j * (base - off)))
    th = np.where(np.abs(t1) < np.abs(t2), t1, t2)
    turn = rho > 1e-6
    stuck = turn & ((np.abs(th) > HEEL_OFF_MAX) | (np.abs(k) > r))  # not in reach even so
    th = np.where(turn, _clip(th, -HEEL_OFF_MAX, HEEL_OFF_MAX), 0.0)
    new_goal = cen + e1 * (rho * np.cos(th))[:, None] + e2 * (rho * np.sin(th))[:, None]
    return np.where(turn[:, None], new_goal, g), fm.axis_angle_matrix(side, th), stuck


class _Frame:
    """What every method reads from one frame's FK pose, gathered once: the leg joints'
    model matrices ``G`` (F, 4, 4, 4) (upper, lower, foot, toes), their positions ``P`` and
    rotations ``Rm`` (model), world positions ``Pw``, the world rotation per foot ``R_f``,
    the animated foot's world rotation ``Rf_anim``, the root height; the character's
    forward, yaw quaternion and matrix and the hips' world position when asked for. With the
    compiled steps, G, Pw and Rf_anim are gathered by one kernel into the solver's buffers."""

    def __init__(self, ik: FootIK, model_ms, W):
        N = ik.n
        self.n = N
        self._ik = ik
        self._model = model_ms
        self.W = W
        self.R = W[:, :3, :3]
        if ik._jit:
            self.G, self.Pw, self.Rf_anim = ik._frame_bufs
            fk.gather_frame(model_ms, W, ik.leg8, self.G, self.Pw, self.Rf_anim)
        else:
            self.G = model_ms[:, ik.leg8].reshape(2 * N, 4, 4, 4)
            self.Pw = self.P @ self.R_f.transpose(0, 2, 1).copy() + self.t_f[:, None, :]  # (a copy: faster)
            self.Rf_anim = self.R_f @ self.Rm[:, 2]
        self.hip, self.a, self.toe = self.Pw[:, 0], self.Pw[:, 2], self.Pw[:, 3]
        self.root = W[:, 1, 3]

    @functools.cached_property
    def P(self):
        return self.G[:, :, :3, 3]

    @functools.cached_property
    def Rm(self):
        return self.G[:, :, :3, :3]

    @functools.cached_property
    def R_f(self):
        return np.repeat(self.R, 2, axis=0)  # world <- model rotation per foot

    @property
    def Rf(self):
        return self.R_f

    @functools.cached_property
    def t_f(self):
        return np.repeat(self.W[:, :3, 3], 2, axis=0)

    @functools.cached_property
    def root_f(self):
        return np.repeat(self.root, 2)

    @functools.cached_property
    def root_xz(self):
        return self.W[:, 0:3:2, 3]

    @functools.cached_property
    def yaw_f(self):
        return np.repeat(np.arctan2(self.R[:, 0, 2], self.R[:, 2, 2]), 2)

    @functools.cached_property
    def fwd_f(self):
        f = np.zeros((2 * self.n, 3))
        f[:, 0] = self.R_f[:, 0, 2]
        f[:, 2] = self.R_f[:, 2, 2]
        return fm.normalize(f, FWD)

    @functools.cached_property
    def q_char_f(self):
        hy = 0.5 * self.yaw_f
        q = np.zeros((2 * self.n, 4))
        q[:, 1] = np.sin(hy)
        q[:, 3] = np.cos(hy)
        return q

    @functools.cached_property
    def Rc_f(self):
        return fm.yaw_matrix(self.yaw_f)

    @functools.cached_property
    def hips_ws(self):
        hips_ms = self._model[:, self._ik.rig.hips, :3, 3]
        return (self.R @ hips_ms[..., None])[..., 0] + self.W[:, :3, 3]

    @property
    def hips_ws_y(self):
        return self.hips_ws[:, 1]
