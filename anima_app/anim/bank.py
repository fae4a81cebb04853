"""The clip bank: every clip of a skeleton group resampled into one dense polynomial table.

Built once per skeleton group from exact ``Clip``s (``anim.clip`` is the reference
sampler). Each clip gets a uniform key grid over [start, end] (its own frame interval) and
one table row per grid interval, holding the power-basis coefficients of the value on that
interval: ``v(s) = c0 + c1 s + c2 s^2 + c3 s^3`` for s in [0, 1). The last row of a clip is
its end value (constant). Sampling any list of (clip, phase) pairs is then a fixed handful of
numpy calls, whatever the number of clips or characters: one gather of rows, one Horner
evaluation.

How each interpolation maps onto the grid:

- CUBICSPLINE keyed on the grid: the glTF Hermite segment is re-expressed exactly in the
  power basis (rotations are normalised after sampling, as glTF does), so the bank
  reproduces the exact sampler to rounding.
- LINEAR translations / scales / curves: exact (a line restricted to a grid interval).
- LINEAR rotations: the grid points hold the exact slerp values; in between the bank
  interpolates the chord and normalises (nlerp). On a grid equal to the keys that differs
  from slerp by at most ``nlerp_slerp_error(angle)``: 0.0012 degrees for keys 10 degrees
  apart, 0.0098 at 20, 0.11 at 45, 0.92 at 90 (it grows with the cube of the key spacing);
  ``ClipBank.build`` measures the worst case of the clips it was given in
  ``linear_rotation_error``.
- STEP: each grid interval holds the value at its midpoint (no slope), so steps land on grid
  points: exact when keys are on the grid.
- Keys off the grid (non-uniform key times): the grid runs at the clip's frame rate (or the
  finest key spacing, at least 1/240 s); intervals that cross a key are approximated by a
  Hermite segment with the exact end values and one-sided derivatives. ``exact[c]`` says
  which clips are reproduced exactly.

Rotation rows are sign-aligned at build: each row's polynomial is negated (the same
rotations) if it would leave the rest rotation's hemisphere at its midpoint, so samples of
different clips can be summed without a per-sample sign test. (Only a joint turned about
180 degrees from its rest orientation is ambiguous, as it is for any hemisphere test.)

Columns, component-major (struct of arrays, so that every elementwise call runs along
joints, never along a 4-wide quaternion axis), only for channels that vary somewhere (over
time in a clip, or between clips): the rotations of the R joints ``rot_joints`` as x(R),
y(R), z(R), w(R); then translations x(T), y(T), z(T) of ``trans_joints``; then scales
x(S), y(S), z(S) of ``scale_joints``; then the float curves. (The cowboy: 24 of its 50
rotations and 1 translation vary; its fingers hold the revolver in every clip.) Channels
that never vary are one fixed pose (``fixed``, (J, 10) with t(3) r(4) s(3) per joint, and
``fixed_soa``, (10, J)). ``col_dest`` maps each pose column to
its place in a component-major pose row (10, J) flattened: ``component * J + joint``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import JobError
from ..mathx import quat
from .clip import Clip, sample_keys
from .pose import Pose
from .skeleton import Skeleton

POSE_WIDTH = 10  # translation 3, rotation 4, scale 3 per joint
T_SLICE = slice(0, 3)
R_SLICE = slice(3, 7)
S_SLICE = slice(7, 10)
_PATH_OFFSET = {"translation": 0, "rotation": 3, "scale": 7}
_PATH_WIDTH = {"translation": 3, "rotation": 4, "scale": 3}

# Hermite basis in power form: rows are powers 0..3, columns (v0, dt*m0, v1, dt*m1)
_HERMITE = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-3.0, -2.0, 3.0, -1.0], [2.0, 1.0, -2.0, 1.0]]
)
_BINOM = np.array([[1, 0, 0, 0], [1, 1, 0, 0], [1, 2, 1, 0], [1, 3, 3, 1]], dtype=np.float64)
MIN_DT = 1.0 / 240.0
GRID_TOL = 1e-4  # in frames: key times are float32 in glTF (k / fps to ~1e-5 frames)
DEFAULT_RATE = 60.0


def nlerp_slerp_error(angle: float | np.ndarray) -> np.ndarray:
    """Largest angle (radians) between nlerp and slerp of two unit quaternions ``angle`` apart."""
    angle = np.asarray(angle, dtype=np.float64)
    t = np.linspace(0.0, 1.0, 2001)
    a = quat.IDENTITY
    out = []
    for ang in np.atleast_1d(angle):
        b = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), ang)
        s = quat.slerp(a, b, t[:, None])
        n = quat.normalize(a + (b - a) * t[:, None])
        out.append(np.max(quat.angle_between(s, n)))
    return np.array(out).reshape(angle.shape)


@dataclass(frozen=True)
class _Grid:
    start: float
    dt: float
    n: int  # grid points (rows of the clip)
    aligned: bool

    @property
    def times(self) -> np.ndarray:
        return self.start + self.dt * np.arange(self.n)


def _choose_grid(clip: Clip) -> _Grid:
    t0, t1 = clip.start, clip.duration
    length = t1 - t0
    if length <= 0.0:
        return _Grid(t0, 1.0, 1, True)
    key_times = [t.times for t in clip.tracks] + [c.times for c in clip.curves]
    spacing = [np.diff(k) for k in key_times if k.shape[0] > 1]
    min_spacing = min((float(s.min()) for s in spacing), default=length)
    candidates = []
    if clip.frame_rate:
        candidates.append(1.0 / float(clip.frame_rate))
    candidates.append(min_spacing)
    for dt in candidates:
        if dt < MIN_DT * 0.999:
            continue
        n = int(round(length / dt))
        if n < 1 or abs(length / dt - n) > GRID_TOL:
            continue
        dt_exact = length / n
        ok = all(
            np.all(np.abs((k - t0) / dt_exact - np.round((k - t0) / dt_exact)) < GRID_TOL) for k in key_times
        )
        if ok:
            return _Grid(t0, dt_exact, n + 1, True)
    rate = float(clip.frame_rate) if clip.frame_rate else DEFAULT_RATE
    dt = max(min(1.0 / rate, min_spacing), MIN_DT)
    n = max(1, int(np.ceil(length / dt - 1e-9)))
    return _Grid(t0, length / n, n + 1, False)


def _key_interval(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    K = times.shape[0]
    return np.clip(np.searchsorted(times, t, side="right") - 1, 0, max(K - 2, 0))


def _power_coeffs(interp: str, times, values, tin, tout, m: np.ndarray) -> np.ndarray:
    """Power-basis coefficients (len(m), 4, C) of key intervals ``m`` in their own u in [0,1]."""
    v = values
    C = v.shape[1]
    if interp == "LINEAR":
        out = np.zeros((m.shape[0], 4, C))
        out[:, 0] = v[m]
        out[:, 1] = v[m + 1] - v[m]
        return out
    d = (times[m + 1] - times[m])[:, None]
    basis = np.stack((v[m], d * tout[m], v[m + 1], d * tin[m + 1]), axis=1)  # (n, 4, C)
    return np.einsum("pk,nkc->npc", _HERMITE, basis)


def _reparam(coeffs: np.ndarray, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """Coefficients of p(alpha + beta s) given those of p(u): (n, 4, C)."""
    n = coeffs.shape[0]
    out = np.zeros_like(coeffs)
    for p in range(4):  # 4x4 binomial expansion, vectorised over intervals and channels
        for r in range(p + 1):
            f = _BINOM[p, r] * alpha ** (p - r) * beta**r
            out[:, r] += f.reshape(n, 1) * coeffs[:, p]
    return out


def _eval_poly(coeffs: np.ndarray, s: np.ndarray) -> np.ndarray:
    s = s.reshape(-1, 1)
    return ((coeffs[:, 3] * s + coeffs[:, 2]) * s + coeffs[:, 1]) * s + coeffs[:, 0]


def _eval_deriv(coeffs: np.ndarray, s: np.ndarray) -> np.ndarray:
    s = s.reshape(-1, 1)
    return (3.0 * coeffs[:, 3] * s + 2.0 * coeffs[:, 2]) * s + coeffs[:, 1]


def _keys_table(interp, times, values, tin, tout, grid: _Grid, rotation: bool) -> np.ndarray:
    """(grid.n, 4, C) rows for one keyed channel (a track or a curve) on ``grid``."""
    values = values if values.ndim == 2 else values[:, None]
    if tin is not None:
        tin = tin if tin.ndim == 2 else tin[:, None]
        tout = tout if tout.ndim == 2 else tout[:, None]
    C = values.shape[1]
    n = grid.n
    out = np.zeros((n, 4, C))
    g = grid.times
    g[-1] = grid.start + grid.dt * (n - 1)
    # the end value, raw (rotations are normalised after sampling, like every row)
    out[-1, 0] = sample_keys(interp, times, values, tin, tout, np.array([g[-1]]))[0]
    if n == 1:
        return out
    a, b = g[:-1], g[1:]
    mid = 0.5 * (a + b)
    K = times.shape[0]
    if interp == "STEP" or K == 1:
        out[:-1, 0] = sample_keys("STEP", times, values, None, None, mid)
        return out
    if interp == "LINEAR" and rotation:
        q = sample_keys("LINEAR", times, values, None, None, g, rotation=True)
        q = q.copy()
        for k in range(1, n):  # build time: keep the chain in one hemisphere
            if np.dot(q[k], q[k - 1]) < 0.0:
                q[k] = -q[k]
        out[:-1, 0] = q[:-1]
        out[:-1, 1] = q[1:] - q[:-1]
        out[-1, 0] = q[-1]
        return out
    # CUBICSPLINE (any path) and LINEAR translation/scale/curve
    m = _key_interval(times, mid)
    inside = (a >= times[m] - GRID_TOL * grid.dt) & (b <= times[m + 1] + GRID_TOL * grid.dt)
    before = b <= times[0] + 1e-12
    after = a >= times[-1] - 1e-12
    coeffs = _power_coeffs(interp, times, values, tin, tout, m)
    span = times[m + 1] - times[m]
    alpha = (a - times[m]) / span
    beta = (b - a) / span
    exact = _reparam(coeffs, alpha, beta)
    rows = np.where(inside[:, None, None], exact, 0.0)
    cross = ~inside & ~before & ~after
    if np.any(cross):  # Hermite from exact end values and one-sided derivatives
        idx = np.nonzero(cross)[0]
        ma = _key_interval(times, a[idx] + 1e-9 * grid.dt)
        mb = np.clip(_key_interval(times, b[idx] - 1e-9 * grid.dt), 0, K - 2)
        ca = _power_coeffs(interp, times, values, tin, tout, ma)
        cb = _power_coeffs(interp, times, values, tin, tout, mb)
        sa = np.clip((a[idx] - times[ma]) / (times[ma + 1] - times[ma]), 0.0, 1.0)
        sb = np.clip((b[idx] - times[mb]) / (times[mb + 1] - times[mb]), 0.0, 1.0)
        va, vb = _eval_poly(ca, sa), _eval_poly(cb, sb)
        da = _eval_deriv(ca, sa) * ((b[idx] - a[idx]) / (times[ma + 1] - times[ma]))[:, None]
        db = _eval_deriv(cb, sb) * ((b[idx] - a[idx]) / (times[mb + 1] - times[mb]))[:, None]
        basis = np.stack((va, da, vb, db), axis=1)
        rows[idx] = np.einsum("pk,nkc->npc", _HERMITE, basis)
    hold = before | after
    if np.any(hold):
        rows[hold, 0] = np.where(before[hold, None], values[0], values[-1])
        rows[hold, 1:] = 0.0
    out[:-1] = rows
    return out


@dataclass(frozen=True, eq=False)
class ClipBank:
    """Immutable, shared by every character of a skeleton group. See the module docstring."""

    skeleton: Skeleton
    clips: tuple[Clip, ...]
    names: tuple[str, ...]
    row_offset: np.ndarray  # (n_clips,) first table row of each clip
    n_rows: np.ndarray  # (n_clips,) grid points of each clip (its rows)
    start: np.ndarray  # (n_clips,) seconds
    length: np.ndarray  # (n_clips,) seconds (end - start)
    key_dt: np.ndarray  # (n_clips,) grid spacing, seconds
    cyclic: np.ndarray  # (n_clips,) bool
    nominal_speed: np.ndarray  # (n_clips,) m/s
    exact: np.ndarray  # (n_clips,) bool: keys on the grid, reproduced exactly
    rot_joints: np.ndarray  # (R,) joints whose rotation varies
    trans_joints: np.ndarray  # (T,)
    scale_joints: np.ndarray  # (S,)
    curve_names: tuple[str, ...]
    has_curve: np.ndarray  # (n_clips, C) bool
    col_joint: np.ndarray  # (n_cols,) joint of each column; J + c for curve c
    col_dest: np.ndarray  # (n_pose_cols,) flat index into a (J, 10) pose row
    coef: np.ndarray  # (rows, 4, n_cols) power-basis coefficients
    fixed: np.ndarray  # (J, 10) values of the channels that never vary
    fixed_soa: np.ndarray  # (10, J) the same, component-major
    linear_rotation_error: float = 0.0  # worst nlerp-vs-slerp angle (rad) over LINEAR rotation tracks
    _index: dict[str, int] = field(default_factory=dict, repr=False)

    # -- construction ------------------------------------------------------------------
    @staticmethod
    def build(clips, skeleton: Skeleton) -> ClipBank:
        clips = tuple(clips)
        names = tuple(c.name for c in clips)
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise JobError(f"clip bank: duplicate clip names {dup}")
        J = skeleton.num_joints
        grids = [_choose_grid(c) for c in clips]
        rows = np.array([g.n for g in grids], dtype=np.intp)
        offsets = np.concatenate(([0], np.cumsum(rows)[:-1])).astype(np.intp)
        total = int(rows.sum())
        rest = np.concatenate(
            (skeleton.rest_translations, skeleton.rest_rotations, skeleton.rest_scales), axis=1
        )
        pose_tab = np.zeros((total, 4, J, POSE_WIDTH))
        pose_tab[:, 0] = rest  # untracked channels hold the rest pose (three.js / sample_clip)
        curve_names = tuple(sorted({cv.name for c in clips for cv in c.curves}))
        cindex = {n: i for i, n in enumerate(curve_names)}
        curve_tab = np.zeros((total, 4, len(curve_names)))
        has_curve = np.zeros((len(clips), len(curve_names)), dtype=bool)
        lin_err = 0.0
        for ci, (clip, grid) in enumerate(zip(clips, grids)):
            r0, r1 = offsets[ci], offsets[ci] + grid.n
            for tr in clip.tracks:
                if not 0 <= tr.joint < J:
                    raise JobError(f"clip {clip.name!r}: track on joint {tr.joint}, skeleton has {J}")
                o = _PATH_OFFSET[tr.path]
                w = _PATH_WIDTH[tr.path]
                rot = tr.path == "rotation"
                pose_tab[r0:r1, :, tr.joint, o : o + w] = _keys_table(
                    tr.interpolation, tr.times, tr.values, tr.in_tangents, tr.out_tangents, grid, rot
                )
                if rot and tr.interpolation == "LINEAR" and tr.times.shape[0] > 1:
                    d = np.abs(np.sum(tr.values[1:] * tr.values[:-1], axis=1))
                    lin_err = max(lin_err, float(nlerp_slerp_error(2.0 * np.arccos(np.clip(d.min(), 0, 1)))))
            for cv in clip.curves:
                k = cindex[cv.name]
                has_curve[ci, k] = True
                curve_tab[r0:r1, :, k] = _keys_table(
                    cv.interpolation,
                    cv.times,
                    cv.values[:, None],
                    None if cv.in_tangents is None else cv.in_tangents[:, None],
                    None if cv.out_tangents is None else cv.out_tangents[:, None],
                    grid,
                    False,
                )[:, :, 0]
        # sign alignment, precomputed: flip each row's rotation polynomial (all 4 coefficients,
        # the same rotations) so that mid-row it lies in the rest rotation's hemisphere; then
        # quaternions of different clips of a joint can be summed as they are.
        rq = pose_tab[:, :, :, 3:7]  # (rows, 4 coefs, J, 4)
        mid = rq[:, 0] + 0.5 * rq[:, 1] + 0.25 * rq[:, 2] + 0.125 * rq[:, 3]
        flip = np.sum(mid * skeleton.rest_rotations[None], axis=-1) < 0.0  # (rows, J)
        rq *= np.where(flip, -1.0, 1.0)[:, None, :, None]
        # which channels vary: any slope, or a constant that differs from the first row's
        fixed = pose_tab[0, 0].copy() if total else rest.copy()
        varies = np.any(pose_tab[:, 1:] != 0.0, axis=(0, 1)) | np.any(pose_tab[:, 0] != fixed, axis=0)
        rot_j = np.nonzero(np.any(varies[:, 3:7], axis=1))[0]
        tr_j = np.nonzero(np.any(varies[:, 0:3], axis=1))[0]
        sc_j = np.nonzero(np.any(varies[:, 7:10], axis=1))[0]
        # component-major: (component, joint) pairs, component outer
        src = np.concatenate(
            [
                (rot_j[None, :] * POSE_WIDTH + np.arange(3, 7)[:, None]).ravel(),
                (tr_j[None, :] * POSE_WIDTH + np.arange(0, 3)[:, None]).ravel(),
                (sc_j[None, :] * POSE_WIDTH + np.arange(7, 10)[:, None]).ravel(),
            ]
        ).astype(np.intp)  # index into a (J, 10) row
        dest = ((src % POSE_WIDTH) * J + src // POSE_WIDTH).astype(np.intp)  # into a (10, J) row
        cjoint = np.concatenate(
            [np.tile(rot_j, 4), np.tile(tr_j, 3), np.tile(sc_j, 3), J + np.arange(len(curve_names))]
        ).astype(np.intp)
        coef = np.concatenate((pose_tab.reshape(total, 4, J * POSE_WIDTH)[:, :, src], curve_tab), axis=2)
        fixed_rot = fixed[:, 3:7]
        fixed[:, 3:7] = quat.normalize(fixed_rot)
        bank = ClipBank(
            skeleton=skeleton,
            clips=clips,
            names=names,
            row_offset=offsets,
            n_rows=rows,
            start=np.array([g.start for g in grids]),
            length=np.array([(g.n - 1) * g.dt for g in grids]),
            key_dt=np.array([g.dt for g in grids]),
            cyclic=np.array([c.cyclic for c in clips], dtype=bool),
            nominal_speed=np.array([c.nominal_speed for c in clips], dtype=np.float64),
            exact=np.array([g.aligned for g in grids], dtype=bool),
            rot_joints=rot_j.astype(np.intp),
            trans_joints=tr_j.astype(np.intp),
            scale_joints=sc_j.astype(np.intp),
            curve_names=curve_names,
            has_curve=has_curve,
            col_joint=cjoint,
            col_dest=dest,
            coef=np.ascontiguousarray(coef),
            fixed=fixed,
            fixed_soa=np.ascontiguousarray(fixed.T),
            linear_rotation_error=lin_err,
            _index={n: i for i, n in enumerate(names)},
        )
        for a in (
            bank.row_offset,
            bank.n_rows,
            bank.start,
            bank.length,
            bank.key_dt,
            bank.cyclic,
            bank.nominal_speed,
            bank.exact,
            bank.rot_joints,
            bank.trans_joints,
            bank.scale_joints,
            bank.has_curve,
            bank.col_joint,
            bank.col_dest,
            bank.coef,
            bank.fixed,
        ):
            a.setflags(write=False)
        return bank

    # -- look-ups ----------------------------------------------------------------------
    @property
    def num_clips(self) -> int:
        return len(self.names)

    @property
    def n_pose_cols(self) -> int:
        return self.col_dest.shape[0]

    @property
    def n_cols(self) -> int:
        return self.coef.shape[2]

    def index(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"no clip named {name!r} (clips: {', '.join(self.names)})") from None

    def find(self, name: str) -> int | None:
        return self._index.get(name)

    def curve_index(self, name: str) -> int | None:
        try:
            return self.curve_names.index(name)
        except ValueError:
            return None

    def phase_of(self, clip: int, t) -> np.ndarray:
        """Clip-local time (seconds, as in the clip's keys) -> phase in [0, 1]."""
        t = np.asarray(t, dtype=np.float64)
        L = self.length[clip]
        if L <= 0.0:
            return np.zeros_like(t)
        return np.clip((t - self.start[clip]) / L, 0.0, 1.0)

    # -- sampling ----------------------------------------------------------------------
    def rows(self, clip_ids: np.ndarray, phases: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Table row and fraction s of each (clip, phase in [0, 1]) pair."""
        x = np.asarray(phases, dtype=np.float64) * (self.n_rows[clip_ids] - 1)
        k = np.minimum(x.astype(np.intp), self.n_rows[clip_ids] - 1)
        return self.row_offset[clip_ids] + k, x - k

    def sample_columns(self, clip_ids, phases, out: np.ndarray | None = None) -> np.ndarray:
        """Raw column values (M, n_cols) at (clip, phase) pairs; rotations not yet normalised."""
        clip_ids = np.asarray(clip_ids, dtype=np.intp).reshape(-1)
        phases = np.asarray(phases, dtype=np.float64).reshape(-1)
        row, s = self.rows(clip_ids, phases)
        return horner(self.coef.take(row, axis=0), s[:, None], out)

    def sample_pose(self, clip_ids, phases) -> tuple[Pose, np.ndarray]:
        """The local pose (M, J) and curve values (M, C) of each (clip, phase): reference use."""
        cols = self.sample_columns(clip_ids, phases)
        M = cols.shape[0]
        J = self.skeleton.num_joints
        flat = np.broadcast_to(self.fixed_soa.reshape(-1), (M, J * POSE_WIDTH)).copy()
        flat[:, self.col_dest] = cols[:, : self.n_pose_cols]
        full = flat.reshape(M, POSE_WIDTH, J).transpose(0, 2, 1)
        full[..., 3:7] = quat.normalize(full[..., 3:7])
        pose = Pose(full[..., 0:3].copy(), full[..., 3:7].copy(), full[..., 7:10].copy())
        return pose, cols[:, self.n_pose_cols :].copy()

    def sample_time(self, clip: int | str, times) -> tuple[Pose, np.ndarray]:
        """Pose and curves of one clip at clip-local times (seconds)."""
        c = self.index(clip) if isinstance(clip, str) else int(clip)
        t = np.atleast_1d(np.asarray(times, dtype=np.float64))
        return self.sample_pose(np.full(t.shape, c), self.phase_of(c, t))


def horner(g: np.ndarray, s: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Evaluate gathered rows g (M, 4, C) at fractions s (M, 1): ((c3 s + c2) s + c1) s + c0."""
    out = np.multiply(g[:, 3], s, out=out)
    out += g[:, 2]
    out *= s
    out += g[:, 1]
    out *= s
    out += g[:, 0]
    return out
