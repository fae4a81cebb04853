"""Grounding measurements of posed feet against the true collision geometry (the foot-IK benchmark).

    ground = ground_under(world, points_ws)           # (..., P) surface height under each point
    gap = sole_gap(points_ws, ground)                  # (...) lowest sole point above the ground
    slides = stance_slides(centres_xz, stance)         # (S,) horizontal travel of each stance

- **gap**: over a foot's sole sample points (:class:`~anima_app.anim.leg_rig.SoleModel`),
  the smallest height above the surface under that same point. Positive: the foot floats
  (nothing of it touches); negative: its lowest point is that deep inside the ground. A
  foot half over a step edge measures on the part that is over the step.
- **ground under a point**: a solid ray straight down from ``probe_above`` over the point (so
  a point inside a collider still finds the surface above it), ``NaN`` where nothing is
  within ``probe_above + probe_below``.
- **slide**: for each run of consecutive stance frames of one foot, the largest horizontal
  distance of its sole centre from where the run began.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import JobError


def ground_under(world, points, probe_above: float = 0.6, probe_below: float = 2.0, mask: int | None = None,
                 caster=None) -> np.ndarray:
    """Surface height under each point (..., 3) -> (...); NaN where there is none."""
    from .foot_casts import FootCaster

    p = np.asarray(points, dtype=np.float64)
    flat = p.reshape(-1, 3)
    if not len(flat):
        return np.zeros(p.shape[:-1])
    caster = caster or FootCaster(world)
    org = flat.copy()
    org[:, 1] += probe_above
    f = caster.filter(mask)
    toi, _ = caster.rays(org, np.broadcast_to((0.0, -1.0, 0.0), org.shape), [probe_above + probe_below] * len(org),
                         [f] * len(org))
    g = np.where(np.isfinite(toi), org[:, 1] - toi, np.nan)
    return g.reshape(p.shape[:-1])


def sole_gap(points, ground) -> np.ndarray:
    """Lowest (sole point height - ground under it) over the last point axis: (..., P, 3),
    (..., P) -> (...). Points with no ground under them are left out (all: NaN)."""
    p = np.asarray(points, dtype=np.float64)
    g = np.asarray(ground, dtype=np.float64)
    if p.shape[:-1] != g.shape:
        raise JobError(f"sole_gap: points {p.shape} and ground {g.shape} do not match")
    d = p[..., 1] - g
    d = np.where(np.isfinite(d), d, np.inf)
    out = np.min(d, axis=-1)
    return np.where(np.isfinite(out), out, np.nan)


def stance_slides(centres_xz, stance) -> np.ndarray:
    """(T, 2) horizontal sole centres of one foot and (T,) stance flags -> (S,) the largest
    distance from the start of each stance run (runs of 2 frames or more)."""
    c = np.asarray(centres_xz, dtype=np.float64).reshape(-1, 2)
    s = np.asarray(stance, dtype=bool).reshape(-1)
    if len(c) != len(s):
        raise JobError(f"stance_slides: {len(c)} positions but {len(s)} stance flags")
    out = []
    i, T = 0, len(s)
    while i < T:
        if not s[i]:
            i += 1
            continue
        j = i
        while j + 1 < T and s[j + 1]:
            j += 1
        if j > i:
            d = c[i:j + 1] - c[i]
            out.append(float(np.sqrt(np.max(np.sum(d * d, axis=1)))))
        i = j + 1
    return np.array(out)


def summarize(values, signed: bool = True) -> dict[str, float]:
    """mean, p95 of |v| (or of v), min, max of finite values; NaN when there are none."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    v = v[np.isfinite(v)]
    if not len(v):
        return {"mean": math.nan, "p95_abs": math.nan, "min": math.nan, "max": math.nan, "n": 0}
    return {"mean": float(np.mean(v)), "p95_abs": float(np.percentile(np.abs(v), 95)), "min": float(np.min(v)),
            "max": float(np.max(v)), "n": int(len(v))}
