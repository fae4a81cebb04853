"""Clips: keyframed tracks (STEP / LINEAR / CUBICSPLINE) and float curves, and their
exact sampler.

A ``Track`` is data (three.js's track): key times, values and, for CUBICSPLINE, in and out
tangents, for one joint's translation, rotation or scale. ``sample_track`` is the exact
glTF evaluation of a track at many times at once (the interpolant): LINEAR rotations slerp,
CUBICSPLINE is the Hermite spline of the glTF spec, normalised for rotations. Before the
first key and after the last one the end value holds.

This exact path serves the loader, ``anima check-asset --pose`` and the comparisons with
three.js. The animator's per-frame sampling runs on a batched clip bank built from it
(``anim.bank``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import JobError
from ..mathx import quat
from .pose import Pose
from .skeleton import Skeleton

PATHS = ("translation", "rotation", "scale")
INTERPOLATIONS = ("STEP", "LINEAR", "CUBICSPLINE")
_WIDTH = {"translation": 3, "rotation": 4, "scale": 3}


@dataclass(frozen=True, eq=False)
class Track:
    """One animated property of one joint."""

    joint: int  # skeleton joint index
    path: str  # "translation" | "rotation" | "scale"
    interpolation: str  # "STEP" | "LINEAR" | "CUBICSPLINE"
    times: np.ndarray  # (K,) float64, increasing
    values: np.ndarray  # (K, C)
    in_tangents: np.ndarray | None = None  # (K, C), CUBICSPLINE only
    out_tangents: np.ndarray | None = None  # (K, C), CUBICSPLINE only

    def __post_init__(self):
        _check_keys(self.path, self.interpolation, self.times, self.values,
                    self.in_tangents, self.out_tangents, _WIDTH.get(self.path))
        for name in ("times", "values", "in_tangents", "out_tangents"):
            a = getattr(self, name)
            if a is not None:
                a = np.asarray(a, dtype=np.float64)
                if name != "times" and a.ndim == 1:
                    a = a[:, None]
                object.__setattr__(self, name, a)
        if self.path == "rotation" and self.interpolation != "CUBICSPLINE":
            object.__setattr__(self, "values", quat.normalize(self.values))


@dataclass(frozen=True, eq=False)
class CurveTrack:
    """A named float curve (for example IKLeftFootWeight), keyed like a track."""

    name: str
    interpolation: str
    times: np.ndarray  # (K,)
    values: np.ndarray  # (K,)
    in_tangents: np.ndarray | None = None
    out_tangents: np.ndarray | None = None

    def __post_init__(self):
        _check_keys("curve", self.interpolation, self.times, self.values,
                    self.in_tangents, self.out_tangents, 1)
        for name in ("times", "values", "in_tangents", "out_tangents"):
            a = getattr(self, name)
            if a is not None:
                object.__setattr__(self, name, np.asarray(a, dtype=np.float64).reshape(-1))


@dataclass(frozen=True, eq=False)
class Clip:
    """An animation clip: tracks on skeleton joints plus named float curves.

    ``duration`` is the last key time over all tracks and curves (glTF's definition);
    ``start`` the first. ``nominal_speed`` is the ground speed (m/s) an in-place
    locomotion clip was authored for (0 for standing clips). ``cyclic`` clips loop.
    """

    name: str
    tracks: tuple[Track, ...]
    curves: tuple[CurveTrack, ...] = ()
    frame_rate: float | None = None
    cyclic: bool = False
    nominal_speed: float = 0.0
    extras: dict = field(default_factory=dict)
    duration: float = field(init=False)
    start: float = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "tracks", tuple(self.tracks))
        object.__setattr__(self, "curves", tuple(self.curves))
        ends = [float(t.times[-1]) for t in self.tracks] + [float(c.times[-1]) for c in self.curves]
        starts = [float(t.times[0]) for t in self.tracks] + [float(c.times[0]) for c in self.curves]
        object.__setattr__(self, "duration", max(ends, default=0.0))
        object.__setattr__(self, "start", min(starts, default=0.0))

    @property
    def curve_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.curves)

    def curve(self, name: str) -> CurveTrack | None:
        for c in self.curves:
            if c.name == name:
                return c
        return None


def _check_keys(path, interpolation, times, values, tin, tout, width):
    if path not in PATHS and path != "curve":
        raise JobError(f"track path {path!r} is not one of {PATHS}")
    if interpolation not in INTERPOLATIONS:
        raise JobError(f"interpolation {interpolation!r} is not one of {INTERPOLATIONS}")
    times = np.asarray(times, dtype=np.float64)
    if times.ndim != 1 or times.size == 0:
        raise JobError(f"{path} track: key times must be a non-empty 1-D array")
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0.0):
        raise JobError(f"{path} track: key times must be finite and strictly increasing")
    values = np.asarray(values, dtype=np.float64)
    if values.shape[0] != times.shape[0]:
        raise JobError(f"{path} track: {times.shape[0]} key times but {values.shape[0]} values")
    if width is not None and (values.reshape(values.shape[0], -1).shape[1] != width):
        raise JobError(f"{path} track: values must have {width} components")
    if not np.all(np.isfinite(values)):
        raise JobError(f"{path} track: values are not finite")
    if interpolation == "CUBICSPLINE":
        for nm, a in (("in", tin), ("out", tout)):
            if a is None or np.asarray(a).shape[0] != times.shape[0]:
                raise JobError(f"{path} track: CUBICSPLINE needs {times.shape[0]} {nm}-tangents")
            if not np.all(np.isfinite(a)):
                raise JobError(f"{path} track: {nm}-tangents are not finite")


def _segments(times: np.ndarray, t: np.ndarray):
    """Key interval index k (times[k] <= t < times[k+1]) and fraction s in [0, 1]."""
    K = times.shape[0]
    tc = np.clip(t, times[0], times[-1])
    if K == 1:
        z = np.zeros(tc.shape, dtype=np.intp)
        return z, z, np.zeros(tc.shape), np.ones(tc.shape)
    k = np.clip(np.searchsorted(times, tc, side="right") - 1, 0, K - 2)
    dt = times[k + 1] - times[k]
    s = np.clip((tc - times[k]) / dt, 0.0, 1.0)
    return k, k + 1, s, dt


def sample_keys(interpolation: str, times: np.ndarray, values: np.ndarray,
                in_tangents: np.ndarray | None, out_tangents: np.ndarray | None,
                t: np.ndarray, rotation: bool = False) -> np.ndarray:
    """Evaluate keys at times ``t`` (T,): returns (T, C). Exact glTF semantics."""
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    v = values if values.ndim == 2 else values[:, None]
    k0, k1, s, dt = _segments(times, t)
    if interpolation == "STEP" or times.shape[0] == 1:
        # at exactly the last key, its value
        out = v[np.where(t >= times[-1], times.shape[0] - 1, k0)]
    elif interpolation == "LINEAR":
        if rotation:
            out = quat.slerp(v[k0], v[k1], s)
        else:
            out = v[k0] + (v[k1] - v[k0]) * s[:, None]
    else:  # CUBICSPLINE
        b = out_tangents if out_tangents.ndim == 2 else out_tangents[:, None]
        a = in_tangents if in_tangents.ndim == 2 else in_tangents[:, None]
        s2 = s * s
        s3 = s2 * s
        h00 = 2 * s3 - 3 * s2 + 1
        h10 = s3 - 2 * s2 + s
        h01 = -2 * s3 + 3 * s2
        h11 = s3 - s2
        d = dt[:, None]
        out = (h00[:, None] * v[k0] + h10[:, None] * d * b[k0]
               + h01[:, None] * v[k1] + h11[:, None] * d * a[k1])
        if rotation:
            out = quat.normalize(out)
    return out


def sample_track(track: Track, t: np.ndarray) -> np.ndarray:
    return sample_keys(track.interpolation, track.times, track.values, track.in_tangents,
                       track.out_tangents, t, rotation=track.path == "rotation")


def sample_curve(curve: CurveTrack, t: np.ndarray) -> np.ndarray:
    return sample_keys(curve.interpolation, curve.times, curve.values, curve.in_tangents,
                       curve.out_tangents, t)[:, 0]


def sample_clip(clip: Clip, skeleton: Skeleton, times, base: Pose | None = None) -> Pose:
    """The exact local pose of ``clip`` at each of ``times`` (T,): a Pose of shape (T, J, ...).

    Joints without a track keep ``base`` (default: the skeleton's rest pose), as three.js
    does for properties without a track.
    """
    times = np.atleast_1d(np.asarray(times, dtype=np.float64))
    T = times.shape[0]
    if base is None:
        pose = Pose.rest(skeleton, (T,))
    else:
        pose = Pose(*(np.broadcast_to(a, (T,) + a.shape[-2:]).copy()
                      for a in (base.translations, base.rotations, base.scales)))
    dest = {"translation": pose.translations, "rotation": pose.rotations, "scale": pose.scales}
    for tr in clip.tracks:
        dest[tr.path][:, tr.joint, :] = sample_track(tr, times)
    return pose


def merge_clips(clips, name: str, **kw) -> Clip:
    """One clip holding the tracks and curves of ``clips`` (e.g. an exporter's one-joint
    animations that together make one walk). Key times are kept as they are.

    Two tracks on the same joint and path, or two curves of the same name, are ambiguous:
    JobError naming them. ``kw`` (frame_rate, cyclic, nominal_speed, extras) default to the
    first clip's.
    """
    clips = list(clips)
    if not clips:
        raise JobError("merge_clips: no clips to merge")
    seen: dict[tuple[int, str], str] = {}
    curves: dict[str, str] = {}
    tracks, curve_list = [], []
    for c in clips:
        for tr in c.tracks:
            key = (tr.joint, tr.path)
            if key in seen:
                raise JobError(f"merge_clips: clips {seen[key]!r} and {c.name!r} both animate the "
                               f"{tr.path} of joint {tr.joint}")
            seen[key] = c.name
            tracks.append(tr)
        for cu in c.curves:
            if cu.name in curves:
                raise JobError(f"merge_clips: clips {curves[cu.name]!r} and {c.name!r} both have "
                               f"curve {cu.name!r}")
            curves[cu.name] = c.name
            curve_list.append(cu)
    first = clips[0]
    args = {"frame_rate": first.frame_rate, "cyclic": first.cyclic, "nominal_speed": first.nominal_speed,
            "extras": dict(first.extras)}
    args.update(kw)
    return Clip(name=name, tracks=tuple(tracks), curves=tuple(curve_list), **args)
