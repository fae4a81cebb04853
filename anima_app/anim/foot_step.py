"""Turn steps for the foot IK (method full, ``beyond/turnSteps``): planted feet that step.

The clips have no steps for turning on the spot: while the character turns (or the
animation otherwise carries a planted foot away), the stance lock would hold the foot where
it stands and the leg would twist about it. With turn steps a held foot also keeps its
heading (its yaw about the up axis) in the world, and once the animated foot is
``stepDistance`` (ankle, horizontally) or ``stepAngle`` (heading) away from it, it lets go
and steps to where the animation wants it: lifted ``stepHeight`` in an arc over
``stepTime`` seconds, then planted again. One foot steps at a time: a foot starts a step
only while the character's other foot is held, and of two feet that both want to step the
one farther off goes first (the left on a tie). This is what procedural foot placement in
game engines does for turn-in-place.

Everything is batched over the feet (F = 2N, left then right of each character).

    psi = heading_offset(hx, hz, held_h)            # (F,) yaw from the animated to the held heading
    c, s = heading_turn(hx, hz, held_h, mask)       # ... its cosine and sine (no turn outside mask)
    go = step_starts(stay, urge)                    # (F,) feet that start a step this frame
    R = yaw_rotations(np.cos(psi), np.sin(psi))     # (F, 3, 3) turns about +Y
"""

from __future__ import annotations

import numpy as np


def heading_offset(hx, hz, held_h) -> np.ndarray:
    """The turn about +Y (radians, (F,)) taking the heading (hx, hz) (unit, horizontal; yaw =
    atan2(x, z)) onto ``held_h`` (F, 2)."""
    gx, gz = held_h[:, 0], held_h[:, 1]
    return np.arctan2(gx * hz - gz * hx, gx * hx + gz * hz)


def heading_turn(hx, hz, held_h, mask) -> tuple[np.ndarray, np.ndarray]:
    """The cosine and sine (F,) of the turn about +Y taking the heading (hx, hz) onto
    ``held_h`` (F, 2) (both unit), for the feet of ``mask``; no turn (1, 0) for the others.
    ``heading_offset`` is its angle."""
    gx, gz = held_h[:, 0], held_h[:, 1]
    return np.where(mask, gx * hx + gz * hz, 1.0), np.where(mask, gx * hz - gz * hx, 0.0)


def yaw_rotations(c, s) -> np.ndarray:
    """Rotation matrices (F, 3, 3) about +Y by the angles of cosines c and sines s (F,)
    (fastmath.yaw_matrix's convention: forward (0, 0, 1) goes to (sin, 0, cos))."""
    out = np.zeros((len(c), 3, 3))
    out[:, 0, 0] = c
    out[:, 0, 2] = s
    out[:, 1, 1] = 1.0
    out[:, 2, 0] = -s
    out[:, 2, 2] = c
    return out


def step_urge(dist, psi, step_distance, step_angle) -> np.ndarray:
    """How far past its thresholds each foot is: max(dist / stepDistance, |psi| / stepAngle)
    (F,); a foot wants to step above 1."""
    return np.maximum(dist / step_distance, np.abs(psi) / step_angle)


def step_starts(stay, urge) -> np.ndarray:
    """(F,) the held feet (``stay``) that start a step: their urge is above 1, the other
    foot of their character is held (one foot in the air at a time), and of the two the
    one with the larger urge goes (the left on a tie)."""
    s = stay.reshape(-1, 2)
    u = urge.reshape(-1, 2)
    want = s & (u > 1.0)
    out = np.empty_like(s)
    out[:, 0] = want[:, 0] & s[:, 1] & (u[:, 0] >= u[:, 1])
    out[:, 1] = want[:, 1] & s[:, 0] & (u[:, 1] > u[:, 0])
    return out.reshape(-1)


def step_arc(tb, height) -> np.ndarray:
    """The lift (F,) of a step at its phase tb in [0, 1]: height at the middle, 0 at both ends."""
    return height * 4.0 * tb * (1.0 - tb)
