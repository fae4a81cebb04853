"""Measurements of animation quality: how far a planted foot slides in world space.

``foot_slide(defn, bank, speeds)`` plays a controller for one character per speed, all at
once (an ``AnimatorGroup``), moving each character's root forward (+Z, the way a character
faces) at its speed, as the character controller would. A foot counts as planted in a frame
when its IK weight curve (``IK<Side>FootWeight``: 0 planted, 1 at the top of the swing) is
at most ``planted_curve``, or, for clips without those curves, when its ankle is within
``planted_height`` of the lowest height that ankle reaches during the run. Its slide is
its horizontal world-space travel between two consecutive planted frames. With in-place
clips whose playback rate matches the ground speed, a planted foot should stay put.

It works on any character and clip set: the feet are found by name, the parameters are set
by a callback (default: ``speed`` and ``velocity_z`` if the controller has them).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from .animator import AnimatorGroup
from .bank import ClipBank
from .controller import AnimatorDef


def default_set_speed(group: AnimatorGroup, speeds: np.ndarray) -> None:
    for name in ("speed", "velocity_z"):
        if name in group.param_names:
            group.set_float(name, speeds)


def without_speed_matching(defn: AnimatorDef) -> AnimatorDef:
    """A copy of ``defn`` whose blend trees play at their clips' own rate (for comparison)."""
    layers = []
    for la in defn.layers:
        states = tuple(
            dataclasses.replace(s, motion=dataclasses.replace(s.motion, match_speed=False)) for s in la.states
        )
        layers.append(dataclasses.replace(la, states=states))
    return dataclasses.replace(defn, layers=tuple(layers))


def foot_slide(
    defn: AnimatorDef,
    bank: ClipBank,
    speeds,
    *,
    feet=("LeftFoot", "RightFoot"),
    seconds: float = 4.0,
    warmup: float = 1.5,
    dt: float = 1.0 / 60.0,
    planted_height: float = 0.005,
    planted_curve: float = 0.02,
    planted_by: str = "auto",
    set_params: Callable[[AnimatorGroup, np.ndarray], None] = default_set_speed,
) -> list[dict]:
    """Planted-foot slide per speed. Returns one dict per speed:

    ``speed`` (m/s), ``slide_speed`` (mean horizontal speed of planted feet, m/s),
    ``slide_ratio`` (slide_speed / speed), ``slide_p95`` (95th percentile of the per-frame
    slide speed, m/s), ``planted_fraction`` (share of foot-frames counted as planted).
    """
    speeds = np.asarray(speeds, dtype=np.float64).reshape(-1)
    N = speeds.size
    sk = bank.skeleton
    foot_idx = np.array([sk.index(f) for f in feet], dtype=np.intp)
    curve_names = [f"IK{f[:-4]}FootWeight" if f.endswith("Foot") else None for f in feet]
    have_curves = all(c is not None and bank.curve_index(c) is not None for c in curve_names)
    if planted_by == "auto":
        planted_by = "curve" if have_curves else "height"
    curve_idx = [bank.curve_index(c) for c in curve_names] if planted_by == "curve" else None
    group = AnimatorGroup(defn, bank, N)
    set_params(group, speeds)
    for _ in range(int(round(warmup / dt))):
        group.update(dt)
    steps = int(round(seconds / dt))
    pos = np.zeros((steps, N, foot_idx.size, 3))
    root_z = np.zeros(N)
    cv = np.zeros((steps, N, foot_idx.size))
    for k in range(steps):
        set_params(group, speeds)
        group.update(dt)
        root_z += speeds * dt
        p = group.model_matrices[:, foot_idx][:, :, :3, 3]
        pos[k] = p
        pos[k, :, :, 2] += root_z[:, None]
        if curve_idx is not None:
            cv[k] = group.curves[:, curve_idx]
    if curve_idx is not None:
        planted = cv <= planted_curve
    else:
        height = pos[..., 1]
        planted = height <= height.min(axis=0)[None] + planted_height
    both = planted[1:] & planted[:-1]
    step = np.linalg.norm(np.diff(pos[..., [0, 2]], axis=0), axis=-1) / dt  # (steps-1, N, feet)
    out = []
    for i, v in enumerate(speeds):
        mask = both[:, i, :]
        sl = step[:, i, :][mask]
        mean = float(sl.mean()) if sl.size else float("nan")
        out.append(
            {
                "speed": float(v),
                "slide_speed": mean,
                "slide_ratio": mean / float(v) if v > 0 else float("nan"),
                "slide_p95": float(np.percentile(sl, 95)) if sl.size else float("nan"),
                "planted_fraction": float(planted[:, i, :].mean()),
                "planted_by": planted_by,
            }
        )
    return out
