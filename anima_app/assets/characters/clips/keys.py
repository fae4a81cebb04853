"""Baking authored frames into keyframed tracks with smooth Bezier (CUBICSPLINE) tangents.

One key per frame, at ``k / frame_rate``. Tangents are Catmull-Rom (the slope between the
two neighbouring keys); a cyclic clip's tangents wrap around (its last key equals its
first, and both get the same tangent), a one-shot clip's ends use one-sided slopes. Float
curves (the IK foot weights) use monotone (Fritsch-Carlson) tangents instead, so a curve
that is 0 while the foot is planted never dips below 0 between keys.

A joint whose rotation never changes gets a two-key track (first and last time) rather
than one key per frame; the Hips also get a translation track.
"""

from __future__ import annotations

import numpy as np

from ....anim.clip import Clip, CurveTrack, Track
from ....mathx import quat
from .kit import PoseBuilder


def times_for(frames: int, fps: float) -> np.ndarray:
    return np.arange(frames, dtype=np.float64) / fps


def catmull_rom(values: np.ndarray, times: np.ndarray, cyclic: bool) -> np.ndarray:
    """(K, C) tangents (value per second) of keys (K, C) at ``times``."""
    v = np.asarray(values, dtype=np.float64)
    K = v.shape[0]
    m = np.zeros_like(v)
    if K < 2:
        return m
    if cyclic:
        # keys 0 and K-1 are the same pose; neighbours wrap over it
        period = times[-1] - times[0]
        prev_v = np.concatenate((v[-2:-1], v[:-1]))
        next_v = np.concatenate((v[1:], v[1:2]))
        prev_t = np.concatenate(([times[-2] - period], times[:-1]))
        next_t = np.concatenate((times[1:], [times[1] + period]))
        m = (next_v - prev_v) / (next_t - prev_t)[:, None]
    else:
        m[1:-1] = (v[2:] - v[:-2]) / (times[2:] - times[:-2])[:, None]
        m[0] = (v[1] - v[0]) / (times[1] - times[0])
        m[-1] = (v[-1] - v[-2]) / (times[-1] - times[-2])
    return m


def monotone(values: np.ndarray, times: np.ndarray, cyclic: bool) -> np.ndarray:
    """Fritsch-Carlson tangents for a scalar curve (K,): no overshoot between keys."""
    v = np.asarray(values, dtype=np.float64)
    K = v.size
    if K < 2:
        return np.zeros(K)
    h = np.diff(times)
    delta = np.diff(v) / h
    if cyclic:
        dl = np.concatenate(([delta[-1]], delta))  # slope before each key
        dr = np.concatenate((delta, [delta[0]]))  # slope after each key
    else:
        dl = np.concatenate(([delta[0]], delta))
        dr = np.concatenate((delta, [delta[-1]]))
    m = np.where(dl * dr <= 0.0, 0.0, 2.0 / (1.0 / np.where(dl == 0, 1e-30, dl) + 1.0 / np.where(dr == 0, 1e-30, dr)))
    if not cyclic:
        m[0] = 0.0 if dr[0] * dl[0] <= 0 else m[0]
    return m


def hold_tangents(K: int, C: int) -> np.ndarray:
    return np.zeros((K, C))


def bake(name: str, pb: PoseBuilder, fps: float, *, cyclic: bool, nominal_speed: float = 0.0,
         curves: dict | None = None, extras: dict | None = None, hold_ends: bool = False) -> Clip:
    """Tracks for every joint of the pose builder (F frames at ``fps``) and the float curves.

    A cyclic clip's last frame must equal its first (checked). ``hold_ends`` gives a
    one-shot clip zero tangents at its ends (it eases into and out of its first and last
    pose)."""
    F = pb.F
    t = times_for(F, fps)
    q = pb.q.copy()
    # one hemisphere per joint, frame to frame, so component-wise splines take short paths
    for k in range(1, F):
        q[k] = quat.align_to(q[k], q[k - 1])
    if cyclic:
        err = np.abs(np.abs(np.sum(q[0] * q[-1], axis=-1)) - 1.0).max()
        if err > 1e-9 or np.abs(pb.hips_t[0] - pb.hips_t[-1]).max() > 1e-9:
            raise ValueError(f"clip {name}: a cyclic clip's last frame must equal its first")
        q[-1] = quat.align_to(q[0], q[-2])
        if np.sum(q[-1] * q[0]) < 0:  # keep the exact first value on the last key
            q[-1] = -q[0]
        else:
            q[-1] = q[0]
    tracks = []
    J = q.shape[1]
    for j in range(J):
        vals = q[:, j, :]
        if np.abs(vals - vals[0]).max() < 1e-12:
            tt = np.array([t[0], t[-1]])
            v2 = np.stack((vals[0], vals[-1]))
            z = hold_tangents(2, 4)
            tracks.append(Track(j, "rotation", "CUBICSPLINE", tt, v2, z, z))
            continue
        m = catmull_rom(vals, t, cyclic)
        if hold_ends and not cyclic:
            m[0] = 0.0
            m[-1] = 0.0
        tracks.append(Track(j, "rotation", "CUBICSPLINE", t, vals, m, m))
    ht = pb.hips_t.copy()
    if cyclic:
        ht[-1] = ht[0]
    m = catmull_rom(ht, t, cyclic)
    if hold_ends and not cyclic:
        m[0] = 0.0
        m[-1] = 0.0
    tracks.insert(1, Track(0, "translation", "CUBICSPLINE", t, ht, m, m))
    cts = []
    for cname, cv in (curves or {}).items():
        cv = np.asarray(cv, dtype=np.float64)
        if cyclic:
            cv = cv.copy()
            cv[-1] = cv[0]
        mm = monotone(cv, t, cyclic)
        cts.append(CurveTrack(cname, "CUBICSPLINE", t, cv, mm, mm))
    ex = {"frames": F, "frame_rate": fps}
    if extras:
        ex.update(extras)
    return Clip(name=name, tracks=tuple(tracks), curves=tuple(cts), frame_rate=fps, cyclic=cyclic,
                nominal_speed=float(nominal_speed), extras=ex)
