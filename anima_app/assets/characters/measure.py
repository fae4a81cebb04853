"""Measurements of the authored characters: stance-foot slide, limb cross-sections at a
120 degree bend, skirt stretch, counts. The tests assert on them and
``anima build-assets --report`` prints them (docs/characters.md quotes them).

Skinning is the shared batched CPU linear blend skinning (``anim.skinning``).
"""

from __future__ import annotations

import numpy as np

from ...anim.clip import Clip, sample_clip, sample_curve
from ...anim.pose import Pose, local_to_model
from ...anim.skinning import skin_positions
from ...mathx import quat, transform
from .build import CharacterMesh, rest_model_matrices
from .clips.kit import ArmRig, LegRig

PLANTED = 1e-3  # a foot counts as planted while its IK weight curve is below this


def skin(cm: CharacterMesh, model: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """Skinned positions (..., V, 3) for model matrices (..., J, 4, 4) (the shared CPU
    skinning of ``anim.skinning``), optionally of the vertices in ``mask`` only."""
    skin_mats = np.asarray(model) @ transform.inverse_affine(rest_model_matrices(cm.rig))
    P, Jn, W = cm.positions, cm.joints, cm.weights
    if mask is not None:
        P, Jn, W = P[mask], Jn[mask], W[mask]
    return skin_positions(skin_mats, P, Jn, W)


def clip_model(cm: CharacterMesh, clip: Clip, times) -> np.ndarray:
    sk = cm.rig.skeleton
    pose = sample_clip(clip, sk, np.asarray(times, dtype=np.float64))
    return local_to_model(sk, pose.local_matrices())


# --------------------------------------------------------------------------- foot slide
def foot_slide(cm: CharacterMesh, clip: Clip, samples: int = 1200) -> dict:
    """Played at its nominal speed (the body moving along the clip's direction while the
    clip plays in place), the world-space horizontal travel of each ankle during each
    stretch of frames where its IK weight is ~0. Returns {side: (max slide m, planted fraction)}."""
    sk = cm.rig.skeleton
    d = np.array(clip.extras.get("direction", [0.0, 1.0]), dtype=np.float64)
    d3 = np.array([d[0], 0.0, d[1]])
    t = np.linspace(clip.start, clip.duration, samples)
    M = clip_model(cm, clip, t)
    out = {}
    for side in ("Left", "Right"):
        c = clip.curve(f"IK{side}FootWeight")
        w = sample_curve(c, t)
        j = sk.index(f"{side}Foot")
        world = M[:, j, :3, 3] + clip.nominal_speed * t[:, None] * d3
        planted = w < PLANTED
        idx = np.nonzero(planted)[0]
        worst = 0.0
        if idx.size:
            runs = np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1)
            # a stance that wraps around the cycle's end is two runs: join them
            if len(runs) > 1 and runs[0][0] == 0 and runs[-1][-1] == samples - 1:
                tail = world[runs[-1]] - clip.nominal_speed * clip.duration * d3
                seq = np.concatenate((tail, world[runs[0]]))
                runs = runs[1:-1]
                worst = max(worst, _travel(seq))
            for r in runs:
                worst = max(worst, _travel(world[r]))
        out[side] = (worst, float(planted.mean()))
    return out


def _travel(p: np.ndarray) -> float:
    h = p[:, [0, 2]]
    return float(np.linalg.norm(h - h[0], axis=1).max())


# --------------------------------------------------------------------------- cross sections
def bent_model(cm: CharacterMesh, joint: str, angle_deg: float) -> np.ndarray:
    """Model matrices of the rest pose with a knee or elbow bent by ``angle_deg``."""
    rig = cm.rig
    sk = rig.skeleton
    pose = Pose.rest(sk)
    side = "Left" if joint.startswith("Left") else "Right"
    if joint.endswith("LowerLeg"):
        axis = LegRig(rig, side).k0v
    elif joint.endswith("LowerArm"):
        axis = ArmRig(rig, side).k0
    else:
        raise ValueError(f"{joint}: only knees (LowerLeg) and elbows (LowerArm) bend here")
    pose.rotations[sk.index(joint)] = quat.from_axis_angle(axis, np.radians(angle_deg))
    return local_to_model(sk, pose.local_matrices())


def slice_area(P: np.ndarray, tris: np.ndarray, origin: np.ndarray, normal: np.ndarray, radius: float,
               res: int = 160) -> float:
    """Area of the region of the plane (origin, normal) inside the closed surface (P, tris),
    taking the connected part that contains ``origin`` (non-zero winding, rasterised on a
    res x res grid spanning +-radius)."""
    n = normal / np.linalg.norm(normal)
    e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    dist = (P - origin) @ n
    T = tris
    dt = dist[T]  # (T, 3)
    segs = []
    for k in range(3):
        a, b = k, (k + 1) % 3
        da, db = dt[:, a], dt[:, b]
        cross = (da > 0) != (db > 0)
        s = da / np.where(cross, da - db, 1.0)
        X = P[T[:, a]] + (P[T[:, b]] - P[T[:, a]]) * s[:, None]
        segs.append((cross, X))
    # each crossing triangle has exactly two crossing edges: join them into a segment
    crossing = np.stack([c for c, _ in segs], axis=1)
    two = crossing.sum(axis=1) == 2
    pts = np.stack([X for _, X in segs], axis=1)[two]
    cr = crossing[two]
    first = np.argmax(cr, axis=1)
    second = 2 - np.argmax(cr[:, ::-1], axis=1)
    A3 = pts[np.arange(pts.shape[0]), first]
    B3 = pts[np.arange(pts.shape[0]), second]
    # orient each segment so the inside (against the face normal) is on its left
    tri = T[two]
    fn = np.cross(P[tri[:, 1]] - P[tri[:, 0]], P[tri[:, 2]] - P[tri[:, 0]])
    want = np.cross(n, fn)  # in-plane direction of travel with the outside to the right
    flip = np.sum((B3 - A3) * want, axis=1) < 0
    A3, B3 = np.where(flip[:, None], B3, A3), np.where(flip[:, None], A3, B3)
    a = np.stack(((A3 - origin) @ e1, (A3 - origin) @ e2), axis=1)
    b = np.stack(((B3 - origin) @ e1, (B3 - origin) @ e2), axis=1)
    g = (np.arange(res) + 0.5) / res * 2 * radius - radius
    gx, gy = np.meshgrid(g, g)
    wind = np.zeros((res, res), dtype=np.int64)
    ay, by = a[:, 1], b[:, 1]
    for r in range(res):
        y = g[r]
        up = (ay <= y) & (by > y)
        dn = (by <= y) & (ay > y)
        m = up | dn
        if not np.any(m):
            continue
        t = (y - ay[m]) / (by[m] - ay[m])
        xc = a[m, 0] + t * (b[m, 0] - a[m, 0])
        sgn = np.where(up[m], 1, -1)
        # winding of each grid point: crossings to its right
        wind[r] = np.sum(np.where(xc[None, :] > g[:, None], sgn[None, :], 0), axis=1)
    inside = wind != 0
    c = res // 2
    if not inside[c, c]:
        return 0.0
    comp = np.zeros_like(inside)
    comp[c, c] = True
    while True:
        grown = comp.copy()
        grown[1:] |= comp[:-1]
        grown[:-1] |= comp[1:]
        grown[:, 1:] |= comp[:, :-1]
        grown[:, :-1] |= comp[:, 1:]
        grown &= inside
        if grown.sum() == comp.sum():
            break
        comp = grown
    cell = (2 * radius / res) ** 2
    del gx, gy
    return float(comp.sum() * cell)


def tube_section(P: np.ndarray, N: int, rings: int, origin, normal, start: int, step: int) -> float:
    """Area of a lofted tube's cross-section by the plane (origin, normal).

    The tube's vertices are ``rings`` rings of ``N`` (vertex r * N + j). Along each of the
    N lines running ring to ring, from ring ``start`` in direction ``step``, the first
    crossing of the plane is one corner of the section's polygon (so the section is of
    this stretch of the limb only, not of the other bone's tissue folded against it)."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    R = P[: rings * N].reshape(rings, N, 3)
    d = (R - origin) @ n
    pts = np.zeros((N, 3))
    target = start + 0.5 * step  # crossings nearest this ring position win
    for j in range(N):
        best, where = np.inf, None
        for r in range(rings - 1):
            a, b = d[r, j], d[r + 1, j]
            if (a <= 0.0) != (b <= 0.0):
                s = a / (a - b)
                pos = r + s
                if abs(pos - target) < best:
                    best, where = abs(pos - target), R[r, j] + (R[r + 1, j] - R[r, j]) * s
        if where is None:
            return 0.0
        pts[j] = where
    e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    x = (pts - origin) @ e1
    y = (pts - origin) @ e2
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def limb_sections(cm: CharacterMesh, side: str = "Left", angle_deg: float = 120.0) -> dict:
    """Cross-section areas near the knee and the elbow, rest vs bent by ``angle_deg``.

    The slices are perpendicular to the bone (the thigh or upper arm above the joint, the
    shin or forearm below it) at the supporting edge loops on each side of the joint loop.
    Returns {limb: [(side of the joint, distance from it, rest area, bent area, ratio)]};
    the last row ("joint") is the joint loop cut along the bend's bisecting plane."""
    out = {}
    sk = cm.rig.skeleton
    for limb, part, joint, upper in (("knee", f"trouser_{side[0]}", f"{side}LowerLeg", f"{side}UpperLeg"),
                                     ("elbow", f"sleeve_{side[0]}", f"{side}LowerArm", f"{side}UpperArm")):
        if part not in cm.part_vertices:
            continue
        blk = next(b for b in cm.blocks if b.part == part)
        stations = np.array(blk.meta["stations"])
        js = blk.meta["joint_station"]
        N, rings = blk.meta["ring_size"], blk.meta["rings"]
        L1 = stations[js]
        a0, n0 = cm.part_vertices[part]
        mask = np.zeros(cm.positions.shape[0], dtype=bool)
        mask[a0:a0 + n0] = True
        rest_M = rest_model_matrices(cm.rig)
        bent_M = bent_model(cm, joint, angle_deg)
        P0 = skin(cm, rest_M, mask)
        P1 = skin(cm, bent_M, mask)
        ji, ui = sk.index(joint), sk.index(upper)
        child = sk.index(f"{side}Foot" if limb == "knee" else f"{side}Hand")
        rows = []
        for k in (js - 2, js - 1, js + 1, js + 2):
            dd = float(abs(stations[k] - L1))
            if k < js:
                where = "above"
                frames = [(M, M[ji, :3, 3] - M[ui, :3, 3]) for M in (rest_M, bent_M)]
                step = -1
            else:
                where = "below"
                frames = [(M, M[child, :3, 3] - M[ji, :3, 3]) for M in (rest_M, bent_M)]
                step = 1
            areas = []
            for (M, dirv), P in zip(frames, (P0, P1)):
                dirv = dirv / np.linalg.norm(dirv)
                o = M[ji, :3, 3] + dirv * (dd if step > 0 else -dd)
                areas.append(tube_section(P, N, rings, o, dirv, k - step, step))
            rows.append((where, dd, areas[0], areas[1], areas[1] / areas[0] if areas[0] > 0 else 0.0))
        # for the record: the joint loop itself, cut along the plane halving the bend (where
        # linear blend skinning always loses volume)
        areas = []
        for M, P in ((rest_M, P0), (bent_M, P1)):
            up = M[ji, :3, 3] - M[ui, :3, 3]
            lo = M[child, :3, 3] - M[ji, :3, 3]
            bis = up / np.linalg.norm(up) + lo / np.linalg.norm(lo)
            areas.append(tube_section(P, N, rings, M[ji, :3, 3], bis, js, 1))
        rows.append(("joint", 0.0, areas[0], areas[1], areas[1] / areas[0] if areas[0] > 0 else 0.0))
        out[limb] = rows
    return out


# --------------------------------------------------------------------------- skirt
def skirt_stretch(cm: CharacterMesh, clip: Clip, samples: int = 72) -> dict:
    """Over the clip, the largest edge-length ratio (posed / rest) of the skirt's triangles,
    the smallest, and how many triangles turn inside out (their normal flips against the
    direction away from the hips' axis)."""
    if "skirt" not in cm.part_vertices:
        return {}
    a0, n0 = cm.part_vertices["skirt"]
    tris = cm.part_tris("skirt") - a0
    mask = np.zeros(cm.positions.shape[0], dtype=bool)
    mask[a0:a0 + n0] = True
    P0 = skin(cm, rest_model_matrices(cm.rig), mask)
    t = np.linspace(clip.start, clip.duration, samples)
    M = clip_model(cm, clip, t)
    P = skin(cm, M, mask)  # (S, V, 3)
    edges = np.concatenate((tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]))
    L0 = np.linalg.norm(P0[edges[:, 0]] - P0[edges[:, 1]], axis=1)
    L = np.linalg.norm(P[:, edges[:, 0]] - P[:, edges[:, 1]], axis=2)
    ratio = L / L0[None]
    n0v = _face_normals(P0, tris)
    hips = cm.rig.skeleton.index("Hips")
    inverted = 0
    for s in range(P.shape[0]):
        n = _face_normals(P[s], tris)
        # compare with the rest normal carried by the hips' rotation (the skirt's frame)
        R = M[s, hips, :3, :3]
        inverted = max(inverted, int(np.sum(np.sum(n * (n0v @ R.T), axis=1) <= 0.0)))
    return {"max_edge_ratio": float(ratio.max()), "min_edge_ratio": float(ratio.min()),
            "inverted_triangles": inverted, "triangles": int(tris.shape[0])}


def _face_normals(P, tris):
    n = np.cross(P[tris[:, 1]] - P[tris[:, 0]], P[tris[:, 2]] - P[tris[:, 0]])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-15)
