"""The foot IK's hips follower (method full, step 9) for a few characters, in Python floats.

``FootIK._full`` computes the hips offset batched in numpy; for the small groups the game
makes that is some fifty numpy calls on (N,) and (2N,) arrays, each costing a few
microseconds whatever N. ``hips_reach`` and ``hips_follow`` are the same arithmetic per
character on floats (the same operations in the same order, so the results are equal to
the batched ones), split around the look-ahead ray, which the caller casts. Used for up to
``HIPS_SCALAR_MAX`` characters.
"""

from __future__ import annotations

import math

HIPS_SCALAR_MAX = 12  # measured: 3 % faster than the batched follower at 9 characters, even at 12-16


def hips_reach(offs, hips_offset, hip, goals, flat, reach, overext, root_xz, prev_root_xz, fresh, look_ahead,
               root, max_step, dt):
    """Per character: the base offset (lower foot + hipsOffset), how far the hips must come
    down for the legs' reach (``drop``), the room they have left to rise (``room_up``) and
    the look-ahead ray's origin (None: not moving). All arguments are lists (feet: 2 per
    character, left first; hip, goals: (x, y, z); root_xz, prev_root_xz: (x, z)); ``root_xz``
    becomes the next ``prev_root_xz``. Returns base, drop, room_up, hip_y (the hips' feet
    height after the base, per foot), origins (per character (x, y, z) or None)."""
    n = len(hips_offset)
    base, drop, room_up, hip_y, origins = [], [], [], [], []
    for i in range(n):
        f0 = 2 * i
        b = min(offs[f0], offs[f0 + 1]) + hips_offset[i]
        base.append(b)
        d_out, up = 0.0, -math.inf
        for f in (f0, f0 + 1):
            hx, hy, hz = hip[f]
            hy = hy + b
            hip_y.append(hy)
            gx, gy, gz = goals[f]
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
        room_up.append(-up)
        drop.append(d_out)
        rx, rz = root_xz[i]
        if fresh[i]:
            vx = vz = 0.0
        else:
            px, pz = prev_root_xz[i]
            vx, vz = (rx - px) / dt, (rz - pz) / dt
        ax, az = rx + vx * look_ahead[i], rz + vz * look_ahead[i]
        ex, ez = ax - rx, az - rz
        if overext[f0] and ex * ex + ez * ez > 1e-6:
            origins.append((ax, root[i] + 0.5 * max_step[i], az))
        else:
            origins.append(None)
    return base, drop, room_up, hip_y, origins


def hips_ahead(drop, origins, tois, hip, hip_y, flat, root, reach):
    """The look-ahead ray's ground into ``drop`` (in place): the hips come down so that an
    ankle standing there is in reach. ``tois``: per character with an origin, its ray's time
    of impact (inf: missed), in the order of the origins."""
    k = 0
    for i, o in enumerate(origins):
        if o is None:
            continue
        ta = tois[k]
        k += 1
        f0 = 2 * i
        ga = o[1] - ta + max(flat[f0] - root[i], flat[f0 + 1] - root[i])
        need = []
        for f in (f0, f0 + 1):
            hz2 = (hip[f][0] - o[0]) ** 2 + (hip[f][2] - o[2]) ** 2
            r = reach[f]
            nd = hip_y[f] - ga - math.sqrt(max(r * r - hz2, 0.0))
            need.append(nd if (math.isfinite(ta) and hz2 < r * r) else 0.0)
        drop[i] = max(drop[i], max(need[0], need[1]))


def hips_follow(base, drop, room_up, fk_h, prev_fk_h, hips_y, hips_v, fresh, damper, step_dy, rate, max_accel, dt,
                free):
    """The follower: the pelvis damper's pop into the offset, eased toward ``base - drop``
    by ``rate`` with the change of its speed limited to ``max_accel``, rising no faster than
    stops where the legs' reach ends. Returns the new hips offsets and speeds (lists)."""
    out_h, out_v = [], []
    for i in range(len(base)):
        h_target = base[i] - drop[i]
        d_fk = 0.0 if fresh[i] else fk_h[i] - prev_fk_h[i]
        a = abs(d_fk) - free
        excess = (1.0 if d_fk > 0.0 else -1.0 if d_fk < 0.0 else 0.0) * (a if a > 0.0 else 0.0)
        prev_h = h_target if fresh[i] else hips_y[i] - ((step_dy[i] + excess) if damper[i] else 0.0)
        want = (h_target - prev_h) * rate[i] / dt
        hv = want if fresh[i] else hips_v[i]
        acc = max_accel[i] * dt
        hv = hv + min(max(want - hv, -acc), acc)
        if hv > 0.0:
            ceiling = base[i] + room_up[i]
            hv = min(hv, math.sqrt(2.0 * max_accel[i] * max(ceiling - prev_h, 0.0)))
        out_h.append(prev_h + hv * dt)
        out_v.append(hv)
    return out_h, out_v
