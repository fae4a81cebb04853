"""Clothes and accessories over the body: vest (with the sheriff's star), belt and buckle,
neckerchief, bandana mask, skirt and apron, hair.

They are built from the body's own rings (offset outward) so they sit on it without gaps
or intersections in the rest pose, and are skinned to the same bones (the star and the
buckle are rigid).
"""

from __future__ import annotations

import numpy as np

from .body import head_rings
from .chains import blob, blob_point, ring_frames
from .look import Outfit
from .mesh import Block, box, prism, shell, star_polygon, thick_tube
from .rig import Rig

TORSO_BONES = ("Hips", "Spine", "Chest", "UpperChest", "Neck", "LeftShoulder", "RightShoulder",
               "LeftUpperArm", "RightUpperArm")


class TorsoSurface:
    """The shirt's rings as a surface: centre, axes and four half sizes by height."""

    def __init__(self, shirt: Block):
        m = shirt.meta
        self.C = np.asarray(m["centres"])
        self.u = np.asarray(m["u"])
        self.v = np.asarray(m["v"])
        self.E = np.asarray(m["extents"])
        self.e = float(m["exponent"])

    def at(self, y: float):
        ys = self.C[:, 1]
        c = np.array([np.interp(y, ys, self.C[:, k]) for k in range(3)])
        u = np.array([np.interp(y, ys, self.u[:, k]) for k in range(3)])
        u /= np.linalg.norm(u)
        v = np.array([np.interp(y, ys, self.v[:, k]) for k in range(3)])
        v -= np.dot(v, u) * u
        v /= np.linalg.norm(v)
        ext = np.array([np.interp(y, ys, self.E[:, k]) for k in range(4)])
        return c, u, v, ext

    def point(self, y: float, theta: float, offset: float = 0.0) -> np.ndarray:
        c, u, v, ext = self.at(y)
        x, yy = blob_point(theta, *(ext + offset), self.e)
        return c + u * x + v * yy

    def front_z(self, x: float, y: float, offset: float = 0.0) -> float:
        """z of the front surface at lateral x (search over the front half's angles)."""
        th = np.linspace(-1.5, 1.5, 301)
        pts = np.array([self.point(y, t, offset) for t in th])
        k = int(np.argmin(np.abs(pts[:, 0] - x)))
        return float(pts[k, 2])


def vest(rig: Rig, out: Outfit, shirt: Block) -> list[Block]:
    pal = out.palette
    S = TorsoSurface(shirt)
    hips = rig.p("Hips")
    ys = S.C[:, 1]
    y0 = hips[1] + 0.092 - out.vest_long
    # vest rings: from the belt to the tops of the shoulders (the shirt's ring 6)
    heights = [y0, ys[1], ys[2], ys[3], ys[4], ys[5], ys[6]]
    opening = [0.22, 0.24, 0.30, 0.42, 0.64, 0.98, 1.30]
    off = 0.011
    cs, us, vs, es = zip(*(S.at(y) for y in heights))
    C = np.array(cs)
    U = np.array(us)
    V = np.array(vs)
    E = np.array(es)

    def prof(r, th):
        x, y = blob_point(th, *(E[r] + off), S.e)
        drop = -0.038 * max(0.0, np.cos(th)) ** 2 if r == 0 else 0.0
        return (x, y, drop)

    arcs = [(a, 2.0 * np.pi - a) for a in opening]
    blocks = [shell("vest", C, U, V, prof, arcs, 0.006, 23, pal.vest, bones=TORSO_BONES)]
    blocks[0].meta["transfer"] = "shirt"
    if out.star:
        blocks.append(sheriff_star(rig, out, S, off))
    return blocks


def sheriff_star(rig: Rig, out: Outfit, S: TorsoSurface, off: float) -> Block:
    uc = rig.p("UpperChest")
    x, y = 0.078 * rig.props.chest_size[0] / 0.175, uc[1] - 0.012
    h = 0.004
    z = S.front_z(x, y, off + 0.001)
    dzdx = (S.front_z(x + h, y, off) - S.front_z(x - h, y, off)) / (2 * h)
    dzdy = (S.front_z(x, y + h, off) - S.front_z(x, y - h, off)) / (2 * h)
    n = np.array([-dzdx, -dzdy, 1.0])
    n /= np.linalg.norm(n)
    ux = np.array([1.0, 0.0, 0.0]) - n[0] * n
    ux /= np.linalg.norm(ux)
    vy = np.cross(n, ux)
    poly = star_polygon(5, 0.034, 0.0145)
    origin = np.array([x, y, z]) + n * 0.0045
    return prism("star", poly, origin, ux, vy, 0.0055, out.palette.star, rigid="UpperChest", bevel=0.12)


def belt(rig: Rig, out: Outfit, pelvis_ext) -> list[Block]:
    """Belt and buckle over the top of the trousers (or the skirt's waistband)."""
    pal = out.palette
    hips = rig.p("Hips")
    spine = rig.p("Spine")
    p = rig.props
    wx, wz = p.waist
    y0, y1 = hips[1] + 0.044, hips[1] + 0.090
    ext0 = np.array(pelvis_ext(y0)) + 0.008
    ext1 = np.array(pelvis_ext(y1)) + 0.008
    C = np.array([[0.0, y0, hips[2] + 0.4 * (spine[2] - hips[2])], [0.0, y1, hips[2] + 0.8 * (spine[2] - hips[2])]])
    d = np.tile([0.0, 1.0, 0.0], (2, 1))
    u, v = ring_frames(d, [0.0, 0.0, 1.0])
    E = np.array([ext0, ext1])
    prof = blob(24, E[:, 0], E[:, 1], E[:, 2], E[:, 3], 2.4)
    under = "skirt" if out.skirt else "pelvis"
    blocks = [thick_tube("belt", C, u, v, prof, 0.012, pal.belt, bones=("Hips",), meta={"transfer": under})]
    fz = C[:, 2].mean() + 0.5 * (E[0, 0] + E[1, 0])
    blocks.append(box("buckle", [0.0, 0.5 * (y0 + y1), fz + 0.004], np.eye(3), [0.024, 0.019, 0.005],
                      pal.buckle, bones=("Hips",)))
    blocks[-1].meta["transfer"] = under
    return blocks


def neckerchief(rig: Rig, out: Outfit, shirt: Block) -> list[Block]:
    pal = out.palette
    S = TorsoSurface(shirt)
    nk = rig.p("Neck")
    nr = rig.props.neck_radius
    C = np.array([nk + [0.0, -0.022, 0.004], nk + [0.0, 0.010, 0.006]])
    d = np.tile([0.0, 1.0, 0.0], (2, 1))
    u, v = ring_frames(d, [0.0, 0.0, 1.0])
    r0, r1 = nr * 1.28, nr * 1.10
    prof = blob(12, [r0 * 1.08, r1 * 1.05], [r0, r1], [r0, r1], [r0, r1], 2.0)
    blocks = [thick_tube("neckerchief", C, u, v, prof, 0.010, pal.neckerchief,
                         bones=("UpperChest", "Neck"), meta={"transfer": "neck"})]
    y = nk[1] - 0.030
    tri = np.array([[-0.045, 0.0], [0.045, 0.0], [0.0, -0.075]])
    z_top = S.front_z(0.0, y + 0.010, 0.004)
    z_bot = S.front_z(0.0, y - 0.065, 0.004)
    n = np.array([0.0, (z_bot - z_top) / 0.075, 1.0])
    n /= np.linalg.norm(n)
    ux = np.array([1.0, 0.0, 0.0])
    vy = np.cross(n, ux)
    blocks.append(prism("neckerchief_flap", tri, [0.0, y + 0.010, z_top + 0.004], ux, vy, 0.005, pal.neckerchief,
                        bones=("UpperChest", "Neck")))
    blocks[-1].meta["transfer"] = "shirt"
    return blocks


def _head_ring_at(rings, y):
    Rr = np.array(rings)
    return [float(np.interp(y, Rr[:, 0], Rr[:, k])) for k in range(1, 5)]  # w, front, back, zc


def bandana_mask(rig: Rig, out: Outfit) -> list[Block]:
    pal = out.palette
    p = rig.props
    rings = head_rings(rig)
    hh = p.head_size[1]
    chin_y = p.chin * p.height
    fs = [-0.02, 0.05, 0.13, 0.21, 0.29, 0.37, 0.44]
    ys = [chin_y + f * 2 * hh for f in fs]
    data = [_head_ring_at(rings, max(y, rings[0][0])) for y in ys]
    C = np.array([[0.0, y, d[3]] for y, d in zip(ys, data)])
    C[0, 2] += 0.012
    dd = np.tile([0.0, 1.0, 0.0], (len(ys), 1))
    U, V = ring_frames(dd, [0.0, 0.0, 1.0])
    off = 0.007

    def prof(r, th):
        w, fr, bk, _ = data[r]
        nose = 0.022 * max(0.0, np.cos(th)) ** 10 if fs[r] >= 0.27 else 0.0
        grow = 0.010 if r == 0 else 0.0
        x, y = blob_point(th, fr + off + nose + grow, bk + off, w + off + grow, w + off + grow, 2.2)
        return (x, y)

    arcs = [(-2.85, 2.85)] * len(ys)
    blocks = [shell("bandana", C, U, V, prof, arcs, 0.006, 19, pal.neckerchief, bones=("Head", "Jaw"))]
    blocks[0].meta["transfer"] = "head"
    # the flap hanging below the chin, and the knot at the back
    fz = C[0, 2] + data[0][1] + off - 0.004
    tri = np.array([[-0.055, 0.0], [0.055, 0.0], [0.0, -0.080]])
    n = np.array([0.0, 0.10, 1.0])
    n /= np.linalg.norm(n)
    ux = np.array([1.0, 0.0, 0.0])
    vy = np.cross(n, ux)
    blocks.append(prism("bandana_flap", tri, [0.0, ys[0] + 0.012, fz], ux, vy, 0.005, pal.neckerchief,
                        bones=("Head", "Neck")))
    ky = ys[3]
    kz = data[3][3] - data[3][2] - off - 0.004  # centre z minus the back half depth
    blocks.append(box("bandana_knot", [0.0, ky, kz], np.eye(3), [0.013, 0.012, 0.009],
                      pal.neckerchief, rigid="Head"))
    for sg in (1.0, -1.0):  # the knot's two loose ends
        ax = np.array([[np.cos(0.35 * sg), -np.sin(0.35 * sg), 0.0], [np.sin(0.35 * sg), np.cos(0.35 * sg), 0.0],
                       [0.0, 0.0, 1.0]])
        blocks.append(box(f"bandana_end_{'L' if sg > 0 else 'R'}", [0.012 * sg, ky - 0.026, kz - 0.002], ax,
                          [0.008, 0.022, 0.003], pal.neckerchief, rigid="Head"))
    return blocks


def skirt_rings(rig: Rig):
    """The skirt's rings: (y, front, back, half width) from the waist to the hem."""
    p = rig.props
    hips = rig.p("Hips")
    hj = rig.p("LeftUpperLeg")[1]
    wx, wz = p.waist
    px, pz = p.pelvis
    hem = 0.165 * p.height / 1.66
    rows = [
        (hips[1] + 0.080, wz + 0.012, wz + 0.012, wx + 0.012),
        (hips[1] + 0.030, pz + 0.016, pz + 0.022, px + 0.014),
        (hj - 0.020, pz + 0.040, pz + 0.048, px + 0.032),
    ]
    top = rows[-1]
    n_lower = 7
    for k in range(1, n_lower + 1):
        f = k / n_lower
        y = top[0] + (hem - top[0]) * f
        g = f ** 0.9
        # fuller at the back (0.20 m of flare): a trailing leg in the walk and the run stays
        # under the cloth instead of showing its shin through the back of the skirt
        rows.append((y, top[1] + 0.160 * g, top[2] + 0.200 * g, top[3] + 0.120 * g))
    return rows


def skirt(rig: Rig, out: Outfit) -> list[Block]:
    pal = out.palette
    rows = np.array(skirt_rings(rig))
    C = np.stack((np.zeros(len(rows)), rows[:, 0], np.zeros(len(rows))), axis=1)
    C[:, 2] = 0.5 * (rows[:, 1] - rows[:, 2])
    d = np.tile([0.0, -1.0, 0.0], (len(rows), 1))
    u, v = ring_frames(d, [0.0, 0.0, 1.0])  # u = front, v = -X
    half_d = 0.5 * (rows[:, 1] + rows[:, 2])
    prof = blob(24, half_d, half_d, rows[:, 3], rows[:, 3], 2.0)
    blocks = [thick_tube("skirt", C, u, v, prof, 0.007, pal.skirt, meta={"skirt": True})]
    if out.apron:
        sel = rows[: len(rows) - 3]
        Ca = C[: len(sel)].copy()
        ua, va = u[: len(sel)], v[: len(sel)]
        hd = half_d[: len(sel)]

        def prof_a(r, th):
            x, y = blob_point(th, hd[r] + 0.008, hd[r] + 0.008, sel[r, 3] + 0.008, sel[r, 3] + 0.008, 2.0)
            return (x, y)

        blk = shell("apron", Ca, ua, va, prof_a, [(-0.85, 0.85)] * len(sel), 0.004, 11, pal.apron)
        blk.meta["skirt"] = True
        blocks.append(blk)
    return blocks


def hair(rig: Rig, out: Outfit, style: str) -> list[Block]:
    pal = out.palette
    p = rig.props
    rings = head_rings(rig)
    hh = p.head_size[1]
    chin_y = p.chin * p.height
    if style == "short":
        fs, opens = [0.40, 0.52, 0.64, 0.76, 0.86], [1.35, 1.20, 1.05, 0.80, 0.60]
    elif style == "fringe":
        fs, opens = [0.36, 0.46, 0.56, 0.64], [1.95, 1.85, 1.80, 1.85]
    elif style == "bun":
        fs, opens = [0.38, 0.50, 0.62, 0.74, 0.84, 0.92], [1.45, 1.30, 1.05, 0.70, 0.40, 0.30]
    else:
        raise ValueError(f"unknown hair style {style!r}")
    ys = [chin_y + f * 2 * hh for f in fs]
    data = [_head_ring_at(rings, y) for y in ys]
    C = np.array([[0.0, y, d[3]] for y, d in zip(ys, data)])
    dd = np.tile([0.0, 1.0, 0.0], (len(ys), 1))
    U, V = ring_frames(dd, [0.0, 0.0, 1.0])
    off = 0.0065

    def prof(r, th):
        w, fr, bk, _ = data[r]
        x, y = blob_point(th, fr + off, bk + off + 0.003, w + off, w + off, 2.2)
        return (x, y)

    arcs = [(a, 2.0 * np.pi - a) for a in opens]
    blocks = [shell("hair", C, U, V, prof, arcs, 0.006, 15, pal.hair, bones=("Head",))]
    blocks[0].rigid = "Head"
    if style == "bun":
        top = rings[-2]
        c = np.array([0.0, top[0] - 0.005, top[4] - top[3] - 0.01])
        r = 0.042 * p.head_size[0] / 0.075
        sts = np.linspace(-1.0, 1.0, 6)
        yy = c[1] + sts * r * 0.9
        rad = r * np.sqrt(np.clip(1.0 - sts ** 2, 0.04, 1.0))
        Cb = np.stack((np.zeros(6), yy, np.full(6, c[2])), axis=1)
        Ub, Vb = ring_frames(np.tile([0.0, 1.0, 0.0], (6, 1)), [0.0, 0.0, 1.0])
        from .mesh import loft
        blocks.append(loft("hair_bun", Cb, Ub, Vb, blob(10, rad, rad, rad, rad), pal.hair, rigid="Head",
                           cap_start=0.004, cap_end=0.004))
    if style == "short":
        for sg in (1.0, -1.0):
            y = chin_y + 0.44 * 2 * hh
            w, fr, bk, zc = _head_ring_at(rings, y)
            blocks.append(box("sideburn_" + ("L" if sg > 0 else "R"), [sg * (w + 0.001), y, zc + 0.02], np.eye(3),
                              [0.004, 0.018, 0.009], pal.hair, rigid="Head"))
    return blocks
