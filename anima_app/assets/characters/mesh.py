"""Mesh building blocks for the authored characters.

Every part of a character is a ``Block``: positions, triangles (counter-clockwise seen
from outside, as glTF wants), one flat colour, and how it is to be skinned (the bones its
automatic weights may use, or the single bone a rigid part follows).

The blocks:

- ``loft``: a generalised cylinder. Rings (edge loops) of ``N`` points, each ring in the
  plane of its own frame (``u``, ``v``) around its centre, joined ring to ring by quads.
  Optional caps (a fan to a centre point, flat or domed), or a closed path (a torus-like
  sweep, for hat brims). Limbs place rings at the joints with supporting loops on both
  sides, so bends keep their volume.
- ``shell``: a loft over an arc of each ring instead of the full circle (a vest open at
  the front), given a thickness: an outer and an inner skin joined at the edges.
- ``box`` and ``prism`` (an extruded star-shaped polygon: a sheriff's star, a buckle):
  hard-edged, each face with its own vertices.

Profiles are (R, N, 2) arrays of ring coordinates along (u, v), counter-clockwise when
seen from the ring's forward axis ``u x v`` (the direction the rings advance in), so the
quads face outward.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(eq=False)
class Block:
    part: str
    positions: np.ndarray  # (V, 3)
    triangles: np.ndarray  # (T, 3) int
    color: tuple[float, float, float]  # sRGB 0..1
    bones: tuple[str, ...] = ()  # bones the automatic weights may use
    rigid: str | None = None  # the one bone a rigid part follows
    smooth: bool = True  # shared vertices with averaged normals (else one normal per face)
    weights: tuple[np.ndarray, np.ndarray] | None = None  # precomputed (joint names idx, w)
    meta: dict = field(default_factory=dict)

    def normals(self) -> np.ndarray:
        return vertex_normals(self.positions, self.triangles)


def vertex_normals(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (unit; a vertex of no area gets +Y)."""
    p = positions
    t = triangles
    fn = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    vn = np.zeros_like(p)
    for k in range(3):
        np.add.at(vn, t[:, k], fn)
    ln = np.linalg.norm(vn, axis=1, keepdims=True)
    out = np.where(ln > 1e-12, vn / np.where(ln > 1e-12, ln, 1.0), np.array([0.0, 1.0, 0.0]))
    return out


def ring_profile(n: int, rx, ry, *, exponent: float = 2.0, phase: float = 0.0) -> np.ndarray:
    """(R, n, 2) superellipse rings of half-axes rx, ry (scalars or (R,) arrays).

    ``exponent`` 2 is an ellipse; larger values square it off. Point 0 lies on +u
    (rotated by ``phase``), and the points run counter-clockwise toward +v.
    """
    rx = np.atleast_1d(np.asarray(rx, dtype=np.float64))
    ry = np.atleast_1d(np.asarray(ry, dtype=np.float64))
    R = max(rx.size, ry.size)
    rx = np.broadcast_to(rx, (R,))
    ry = np.broadcast_to(ry, (R,))
    th = phase + 2.0 * np.pi * np.arange(n) / n
    c, s = np.cos(th), np.sin(th)
    e = 2.0 / exponent
    cx = np.sign(c) * np.abs(c) ** e
    sy = np.sign(s) * np.abs(s) ** e
    return np.stack((rx[:, None] * cx[None, :], ry[:, None] * sy[None, :]), axis=-1)


def angles(n: int, phase: float = 0.0) -> np.ndarray:
    return phase + 2.0 * np.pi * np.arange(n) / n


def frames_along(points: np.ndarray, up_hint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ring axes (u, v) for rings centred on ``points`` (R, 3) advancing along the path.

    ``u`` is ``up_hint`` made perpendicular to the local path direction; ``v = t x u``, so
    ``u x v = t`` (profiles counter-clockwise seen from +t face outward).
    """
    P = np.asarray(points, dtype=np.float64)
    d = np.gradient(P, axis=0)
    t = d / np.linalg.norm(d, axis=1, keepdims=True)
    h = np.broadcast_to(np.asarray(up_hint, dtype=np.float64), P.shape)
    u = h - np.sum(h * t, axis=1, keepdims=True) * t
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(t, u)
    return u, v


def loft(part: str, centres, u, v, profile, color, *, bones=(), rigid=None,
         cap_start: float | None = 0.0, cap_end: float | None = 0.0,
         closed_path: bool = False, meta: dict | None = None) -> Block:
    """A lofted tube: ring r's point k at ``centres[r] + u[r]*x + v[r]*y``.

    ``cap_start`` / ``cap_end``: None leaves the end open; a number closes it with a fan to
    a centre point pushed that far outward along the path (0: flat). ``closed_path`` joins
    the last ring back to the first (then no caps).
    """
    C = np.asarray(centres, dtype=np.float64)
    R = C.shape[0]
    U = np.broadcast_to(np.asarray(u, dtype=np.float64), (R, 3))
    Vv = np.broadcast_to(np.asarray(v, dtype=np.float64), (R, 3))
    prof = np.asarray(profile, dtype=np.float64)
    if prof.ndim == 2:
        prof = np.broadcast_to(prof, (R,) + prof.shape)
    N = prof.shape[1]
    pos = C[:, None, :] + U[:, None, :] * prof[..., 0:1] + Vv[:, None, :] * prof[..., 1:2]
    pos = pos.reshape(R * N, 3)
    tris = []
    j = np.arange(N)
    jn = (j + 1) % N
    rings = R if closed_path else R - 1
    for r in range(rings):
        r1 = (r + 1) % R
        a = r * N + j
        b = r * N + jn
        c = r1 * N + j
        d = r1 * N + jn
        tris.append(np.stack((a, b, c), axis=1))
        tris.append(np.stack((c, b, d), axis=1))
    extra = []
    if not closed_path:
        t0 = C[1] - C[0]
        t0 /= np.linalg.norm(t0)
        t1 = C[-1] - C[-2]
        t1 /= np.linalg.norm(t1)
        if cap_start is not None:
            ci = R * N + len(extra)
            extra.append(pos[:N].mean(axis=0) - t0 * cap_start)
            tris.append(np.stack((np.full(N, ci), jn, j), axis=1))
        if cap_end is not None:
            ci = R * N + len(extra)
            extra.append(pos[(R - 1) * N:].mean(axis=0) + t1 * cap_end)
            tris.append(np.stack((np.full(N, ci), (R - 1) * N + j, (R - 1) * N + jn), axis=1))
    if extra:
        pos = np.concatenate((pos, np.array(extra)))
    m = {"rings": R, "ring_size": N}
    if meta:
        m.update(meta)
    return Block(part, pos, np.concatenate(tris).astype(np.int64), color, tuple(bones), rigid, True, meta=m)


def shell(part: str, centres, u, v, profile_fn, arcs, thickness: float, n: int, color, *,
          bones=(), rigid=None) -> Block:
    """A thick partial loft: ring r covers angles arcs[r] = (a0, a1) (radians, a0 < a1).

    ``profile_fn(r, theta) -> (x, y[, along])`` gives the outer surface (``along``: an
    offset along the ring's forward axis ``u x v``); the inner surface lies
    ``thickness`` inside it (toward the ring centre). The edges (both arc ends and the
    first and last rings) are closed, so the part is a watertight solid.
    """
    C = np.asarray(centres, dtype=np.float64)
    R = C.shape[0]
    U = np.broadcast_to(np.asarray(u, dtype=np.float64), (R, 3))
    Vv = np.broadcast_to(np.asarray(v, dtype=np.float64), (R, 3))
    W = np.cross(U, Vv)
    outer = np.zeros((R, n, 3))
    inner = np.zeros((R, n, 3))
    for r in range(R):
        a0, a1 = arcs[r]
        th = np.linspace(a0, a1, n)
        pts = np.array([tuple(profile_fn(r, t)) + (0.0,) for t in th])[:, :3]
        xy = pts[:, :2]
        dz = pts[:, 2:3]
        rad = np.linalg.norm(xy, axis=1, keepdims=True)
        xin = xy * np.maximum(rad - thickness, 0.2 * rad) / np.maximum(rad, 1e-9)
        outer[r] = C[r] + U[r] * xy[:, 0:1] + Vv[r] * xy[:, 1:2] + W[r] * dz
        inner[r] = C[r] + U[r] * xin[:, 0:1] + Vv[r] * xin[:, 1:2] + W[r] * dz
    pos = np.concatenate((outer.reshape(-1, 3), inner.reshape(-1, 3)))
    off = R * n

    def oi(r, k):
        return r * n + k

    def ii(r, k):
        return off + r * n + k

    tris = []
    for r in range(R - 1):
        for k in range(n - 1):
            a, b, c, d = oi(r, k), oi(r, k + 1), oi(r + 1, k), oi(r + 1, k + 1)
            tris += [(a, b, c), (c, b, d)]
            a, b, c, d = ii(r, k), ii(r, k + 1), ii(r + 1, k), ii(r + 1, k + 1)
            tris += [(a, c, b), (c, d, b)]
        # arc start edge (k = 0) and arc end edge (k = n-1)
        tris += [(oi(r, 0), oi(r + 1, 0), ii(r, 0)), (ii(r, 0), oi(r + 1, 0), ii(r + 1, 0))]
        k = n - 1
        tris += [(oi(r, k), ii(r, k), oi(r + 1, k)), (ii(r, k), ii(r + 1, k), oi(r + 1, k))]
    for k in range(n - 1):  # bottom (r = 0) and top (r = R-1) rims
        tris += [(oi(0, k), ii(0, k), oi(0, k + 1)), (ii(0, k), ii(0, k + 1), oi(0, k + 1))]
        r = R - 1
        tris += [(oi(r, k), oi(r, k + 1), ii(r, k)), (ii(r, k), oi(r, k + 1), ii(r, k + 1))]
    return Block(part, pos, np.array(tris, dtype=np.int64), color, tuple(bones), rigid, True,
                 meta={"rings": R, "ring_size": n, "shell": True})


_BOX_FACES = (  # (axis, sign) -> the face's 4 corners as (i, j, k) signs, CCW from outside
    ((1, 1, 1), (1, -1, 1), (1, -1, -1), (1, 1, -1)),  # +x
    ((-1, 1, -1), (-1, -1, -1), (-1, -1, 1), (-1, 1, 1)),  # -x
    ((-1, 1, -1), (-1, 1, 1), (1, 1, 1), (1, 1, -1)),  # +y
    ((-1, -1, 1), (-1, -1, -1), (1, -1, -1), (1, -1, 1)),  # -y
    ((-1, 1, 1), (-1, -1, 1), (1, -1, 1), (1, 1, 1)),  # +z
    ((1, 1, -1), (1, -1, -1), (-1, -1, -1), (-1, 1, -1)),  # -z
)


def box(part: str, centre, axes, half, color, *, bones=(), rigid=None, taper: float = 1.0) -> Block:
    """A hard-edged box: ``axes`` (3, 3) rows are its x, y, z directions, ``half`` its half
    extents. ``taper`` scales the +y face (a wedge toward 0)."""
    c = np.asarray(centre, dtype=np.float64)
    A = np.asarray(axes, dtype=np.float64)
    h = np.asarray(half, dtype=np.float64)
    pos = []
    tris = []
    for face in _BOX_FACES:
        base = len(pos)
        for sx, sy, sz in face:
            k = taper if sy > 0 else 1.0
            pos.append(c + A[0] * sx * h[0] * k + A[1] * sy * h[1] + A[2] * sz * h[2] * k)
        tris += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return Block(part, np.array(pos), np.array(tris, dtype=np.int64), color, tuple(bones), rigid, False)


def prism(part: str, polygon, origin, u, v, thickness: float, color, *, bones=(), rigid=None,
          bevel: float = 0.0) -> Block:
    """An extruded polygon (star-shaped about its centroid, counter-clockwise in (u, v)).

    The front face lies at ``origin`` + the polygon, facing ``u x v``; the back face
    ``thickness`` behind it. ``bevel`` shrinks the front face (a chamfered badge).
    """
    P = np.asarray(polygon, dtype=np.float64)
    o = np.asarray(origin, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    n = np.cross(u, v)
    n /= np.linalg.norm(n)
    ctr = P.mean(axis=0)
    front2 = ctr + (P - ctr) * (1.0 - bevel)
    front = o + front2[:, 0:1] * u + front2[:, 1:2] * v
    back = o + P[:, 0:1] * u + P[:, 1:2] * v - n * thickness
    M = P.shape[0]
    pos = []
    tris = []
    # front fan (own vertices)
    fc = o + ctr[0] * u + ctr[1] * v + n * 0.0
    base = len(pos)
    pos.append(fc)
    pos += list(front)
    for k in range(M):
        tris.append((base, base + 1 + k, base + 1 + (k + 1) % M))
    base = len(pos)
    pos.append(fc - n * thickness)
    pos += list(back)
    for k in range(M):
        tris.append((base, base + 1 + (k + 1) % M, base + 1 + k))
    for k in range(M):  # sides, each quad its own vertices
        k1 = (k + 1) % M
        base = len(pos)
        pos += [front[k], back[k], back[k1], front[k1]]
        tris += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return Block(part, np.array(pos), np.array(tris, dtype=np.int64), color, tuple(bones), rigid, False)


def star_polygon(points: int, r_outer: float, r_inner: float, phase: float = np.pi / 2) -> np.ndarray:
    """A star's outline, counter-clockwise, first tip at ``phase`` (up)."""
    k = np.arange(2 * points)
    r = np.where(k % 2 == 0, r_outer, r_inner)
    th = phase + np.pi * k / points
    return np.stack((r * np.cos(th), r * np.sin(th)), axis=1)


def transformed(block: Block, R: np.ndarray, t: np.ndarray) -> Block:
    """The block moved by rotation matrix R (3, 3) then translation t."""
    return Block(block.part, block.positions @ np.asarray(R).T + t, block.triangles, block.color,
                 block.bones, block.rigid, block.smooth, block.weights, dict(block.meta))


def thick_tube(part: str, centres, u, v, profile, thickness: float, color, *, bones=(), rigid=None,
               meta: dict | None = None) -> Block:
    """A tube with a wall: the outer loft, an inner skin ``thickness`` inside it (facing
    in), and rims joining them at both ends (a skirt you can look up into)."""
    outer = loft(part, centres, u, v, profile, color, bones=bones, rigid=rigid, cap_start=None, cap_end=None)
    prof = np.asarray(profile, dtype=np.float64)
    R = outer.meta["rings"]
    if prof.ndim == 2:
        prof = np.broadcast_to(prof, (R,) + prof.shape)
    N = prof.shape[1]
    rad = np.linalg.norm(prof, axis=-1, keepdims=True)
    pin = prof * np.maximum(rad - thickness, 0.3 * rad) / np.maximum(rad, 1e-9)
    C = np.asarray(centres, dtype=np.float64)
    U = np.broadcast_to(np.asarray(u, dtype=np.float64), (R, 3))
    Vv = np.broadcast_to(np.asarray(v, dtype=np.float64), (R, 3))
    inner = (C[:, None, :] + U[:, None, :] * pin[..., 0:1] + Vv[:, None, :] * pin[..., 1:2]).reshape(-1, 3)
    off = R * N
    tri_in = outer.triangles[:, [0, 2, 1]] + off
    j = np.arange(N)
    jn = (j + 1) % N
    rims = []
    for r, flip in ((0, False), (R - 1, True)):
        a, b = r * N + j, r * N + jn
        ia, ib = off + a, off + b
        t1 = np.stack((a, ia, b), axis=1)
        t2 = np.stack((ia, ib, b), axis=1)
        if flip:
            t1, t2 = t1[:, [0, 2, 1]], t2[:, [0, 2, 1]]
        rims += [t1, t2]
    pos = np.concatenate((outer.positions, inner))
    tris = np.concatenate([outer.triangles, tri_in] + rims)
    m = {"rings": R, "ring_size": N, "thick": True}
    if meta:
        m.update(meta)
    return Block(part, pos, tris, color, tuple(bones), rigid, True, meta=m)


def sweep_closed(part: str, path, outward, up, profile, color, *, bones=(), rigid=None) -> Block:
    """A closed ring swept along a closed path (a belt, a hat band, a brim).

    ``path`` (M, 3) must advance along ``outward x up`` (for a horizontal loop with up = +Y:
    from +X toward +Z); ``outward`` and ``up`` (M, 3) give each cross-section's axes;
    ``profile`` (K, 2) or (M, K, 2) is the cross section in (outward, up), counter-clockwise.
    """
    P = np.asarray(path, dtype=np.float64)
    Uo = np.asarray(outward, dtype=np.float64)
    Vu = np.asarray(up, dtype=np.float64)
    Uo = Uo / np.linalg.norm(Uo, axis=1, keepdims=True)
    Vu = Vu - np.sum(Vu * Uo, axis=1, keepdims=True) * Uo
    Vu = Vu / np.linalg.norm(Vu, axis=1, keepdims=True)
    return loft(part, P, Uo, Vu, profile, color, bones=bones, rigid=rigid, cap_start=None, cap_end=None,
                closed_path=True)


def ellipse_path(m: int, centre, rx: float, rz: float, y_fn=None) -> tuple[np.ndarray, np.ndarray]:
    """Points (m, 3) on a horizontal ellipse, running from +X toward +Z (the direction
    ``sweep_closed`` wants with up = +Y), and their outward normals."""
    phi = 2.0 * np.pi * np.arange(m) / m
    c, s = np.cos(phi), np.sin(phi)
    x = rx * c
    z = rz * s
    y = np.zeros(m) if y_fn is None else np.asarray(y_fn(phi), dtype=np.float64)
    P = np.stack((x, y, z), axis=1) + np.asarray(centre, dtype=np.float64)
    nrm = np.stack((c / rx, np.zeros(m), s / rz), axis=1)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    return P, nrm
