"""Characters keep out of each other: the capsules' contacts, before the controller's move.

    keep_apart(positions, translations, radius, height, sidestep=mask)   # in place

rapier's character controller moves each capsule against the static scene only; the
characters are not colliders of the world (a cast per character against N moving capsules
would cost more than the whole step). So before the one batched move the step limits the
desired translations (N, 3) so that no two capsules end closer than their contact distance,
``2 * radius`` plus a small gap, across the floor plane (the capsules are upright):

- a pair whose vertical extents overlap (feet less than ``height`` apart) and whose
  translations would close the gap beyond touching shares the excess in proportion to how
  fast each approaches: each loses that much of its motion toward the other and keeps the
  rest (it slides along the other, as along a wall);
- a pair already closer than touching (spawned so, or pushed by the scene) is eased apart,
  at most ``push`` metres a step each;
- characters in ``sidestep`` (the townsfolk, who follow routes) turn the motion they lose
  into motion around the other, to their right of the contact, so that two walking into
  each other head-on pass instead of standing nose to nose. The player is only stopped and
  slides, as against a wall.

All pairs at once, batched over (N, N) (N is tens); contacts with several neighbours add up.
The controller then sweeps the limited translations against the scene as before.
"""

from __future__ import annotations

import numpy as np

CONTACT_GAP = 0.02   # m kept between two capsules beyond their radii
PUSH_PER_STEP = 0.02  # m: how far an overlapping pair is eased apart in one step, each


def keep_apart(positions: np.ndarray, translations: np.ndarray, radius: float, height: float,
               sidestep: np.ndarray | None = None, push: float = PUSH_PER_STEP) -> int:
    """Limit ``translations`` (N, 3), in place, so that the upright capsules at ``positions``
    (N, 3) (their feet) do not end inside each other (see the module docstring). Returns the
    number of pairs in contact (touching or limited) this step."""
    p = np.asarray(positions, dtype=np.float64)
    t = translations
    n = p.shape[0]
    if n < 2:
        return 0
    reach = 2.0 * float(radius) + CONTACT_GAP
    dx = p[:, None, 0] - p[None, :, 0]          # (N, N): from j to i
    dz = p[:, None, 2] - p[None, :, 2]
    d2 = dx * dx + dz * dz
    near = (d2 < (reach + np.abs(t[:, None, 0]) + np.abs(t[:, None, 2]) + np.abs(t[None, :, 0])
                  + np.abs(t[None, :, 2])) ** 2) & (np.abs(p[:, None, 1] - p[None, :, 1]) < height)
    np.fill_diagonal(near, False)
    if not near.any():
        return 0
    i, j = np.nonzero(np.triu(near))             # each pair once, i < j
    d = np.sqrt(d2[i, j])
    same = d < 1e-9                              # (one on top of the other: any direction apart)
    nx = np.where(same, 1.0, dx[i, j] / np.where(same, 1.0, d))   # unit, from j to i
    nz = np.where(same, 0.0, dz[i, j] / np.where(same, 1.0, d))
    close_i = np.maximum(-(t[i, 0] * nx + t[i, 2] * nz), 0.0)   # how far i moves toward j
    close_j = np.maximum(t[j, 0] * nx + t[j, 2] * nz, 0.0)      # ...and j toward i
    gap = d - reach
    closing = close_i + close_j
    excess = np.where(gap >= 0.0, np.maximum(closing - gap, 0.0), closing)
    share = closing > 1e-12
    cut_i = np.where(share, excess * close_i / np.where(share, closing, 1.0), 0.0)
    cut_j = np.where(share, excess * close_j / np.where(share, closing, 1.0), 0.0)
    apart = np.where(gap < 0.0, np.minimum(-gap, 2.0 * push) * 0.5, 0.0)   # overlapping: ease apart
    corr = np.zeros((n, 2))
    np.add.at(corr, i, np.stack((nx, nz), axis=1) * (cut_i + apart)[:, None])
    np.add.at(corr, j, -np.stack((nx, nz), axis=1) * (cut_j + apart)[:, None])
    walkers = None if sidestep is None else np.asarray(sidestep, bool)
    if walkers is not None and walkers.any():
        side = np.zeros((n, 2))
        for a, sgn, cut in ((i, 1.0, cut_i), (j, -1.0, cut_j)):
            ok = walkers[a] & (cut > 0.0)
            if not ok.any():
                continue
            ux, uz = -sgn * nx[ok], -sgn * nz[ok]        # toward the other
            rx, rz = -uz, ux                             # the walker's right of that direction
            np.add.at(side, a[ok], np.stack((rx, rz), axis=1) * cut[ok, None])
        corr += side
    t[:, 0] += corr[:, 0]
    t[:, 2] += corr[:, 1]
    return int(np.count_nonzero((excess > 0.0) | (gap < 0.0)))
