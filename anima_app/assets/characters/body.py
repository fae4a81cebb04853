"""The body: torso, pelvis, legs, boots, arms, hands and head, as lofted tubes on the rig.

Each tube is a list of stations along a chain of joints; a station is one ring (edge loop)
with its own half sizes on four sides. Limbs put a loop at each joint and two supporting
loops on each side of knees and elbows. Sizes are in metres for the default 1.80 m body
and scale with the proportions given.
"""

from __future__ import annotations

import numpy as np

from .chains import blob, chain_at, ring_frames
from .look import Outfit
from .mesh import Block, box, loft
from .rig import SIDE_SIGN, Rig, arm_frame

LEG_N = 12
ARM_N = 10
TORSO_N = 16
HEAD_N = 16
FINGER_N = 6
SUPPORT = (0.7, 1.7)  # supporting loops around knees and elbows, in joint radii from the joint loop
LIMB_POWER = 12.0  # automatic weights' falloff on limbs: the blend spans ~0.6 radius each side


def tube(part: str, points, stations, hint, n: int, color, bones, *, cap_start=0.0, cap_end=0.0,
         exponent: float = 2.0, offsets=None, meta=None) -> Block:
    """A loft along a joint chain. ``stations`` rows are (s, +u, -u, +v, -v) half sizes."""
    S = np.array(stations, dtype=np.float64)
    c, d = chain_at(np.asarray(points, dtype=np.float64), S[:, 0])
    u, v = ring_frames(d, hint)
    if offsets is not None:
        off = np.asarray(offsets, dtype=np.float64)
        c = c + u * off[:, 0:1] + v * off[:, 1:2]
    prof = blob(n, S[:, 1], S[:, 2], S[:, 3], S[:, 4], exponent)
    m = {"stations": S[:, 0].tolist(), "chain": np.asarray(points).tolist()}
    if meta:
        m.update(meta)
    return loft(part, c, u, v, prof, color, bones=bones, cap_start=cap_start, cap_end=cap_end, meta=m)


# --------------------------------------------------------------------------- torso
def torso(rig: Rig, out: Outfit) -> list[Block]:
    p = rig.props
    pal = out.palette
    hips = rig.p("Hips")
    spine = rig.p("Spine")
    chest = rig.p("Chest")
    uc = rig.p("UpperChest")
    neck = rig.p("Neck")
    sh_y = rig.p("LeftUpperArm")[1]
    wx, wz = p.waist
    cx, cz = p.chest_size
    sx, sz = p.shoulders
    px, pz = p.pelvis
    bel = p.belly
    # shirt: from inside the trousers up to the base of the neck, following the spine's curve
    rows = [  # (point on the spine chain, front, back, half width)
        (hips + [0, 0.062, 0], wz + 0.004 + 0.6 * bel, wz + 0.001, wx + 0.001),  # hidden by the belt
        (spine, wz + 0.007 + bel, wz - 0.004, wx),
        (spine * 0.45 + chest * 0.55, wz + 0.012 + 0.8 * bel, wz + 0.0, 0.5 * (wx + cx)),
        (chest * 0.5 + uc * 0.5, cz + 0.004 + 0.4 * bel, cz - 0.008, cx - 0.004),
        (uc, cz + 0.006, cz - 0.006, cx + 0.004),
        (None, sz + 0.012, sz + 0.004, sx),  # armpit top / shoulders
        (None, sz - 0.004, sz - 0.004, sx - 0.008),  # top of the shoulders
        (None, 0.62 * sz, 0.66 * sz, 0.62 * sx),
        (None, 0.060, 0.062, 0.075),
    ]
    up_y = [sh_y - 0.035, sh_y + 0.018, sh_y + 0.045, neck[1] + 0.005]
    cen = []
    k = 0
    for r in rows:
        if r[0] is not None:
            cen.append(np.asarray(r[0], dtype=np.float64))
        else:
            y = up_y[k]
            k += 1
            # between UpperChest and Neck, by height
            f = np.clip((y - uc[1]) / (neck[1] - uc[1]), 0.0, 1.2)
            cen.append(uc + (neck - uc) * f * np.array([1.0, 0.0, 1.0]) + np.array([0.0, y - uc[1], 0.0]))
    C = np.array(cen)
    d = np.gradient(C, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    u, v = ring_frames(d, [0.0, 0.0, 1.0])
    R = np.array([(r[1], r[2], r[3], r[3]) for r in rows])
    prof = blob(TORSO_N, R[:, 0], R[:, 1], R[:, 2], R[:, 3], 2.4)
    shirt = loft("shirt", C, u, v, prof, pal.shirt,
                 bones=("Hips", "Spine", "Chest", "UpperChest", "Neck", "LeftShoulder", "RightShoulder",
                        "LeftUpperArm", "RightUpperArm"),
                 cap_start=None, cap_end=0.0)
    shirt.meta.update({"centres": C, "u": u, "v": v, "extents": R, "exponent": 2.4})
    # only the shoulder caps follow the upper arms, not the flanks under the armpits
    shirt.meta["bone_min_y"] = {"LeftUpperArm": sh_y - 0.02, "RightUpperArm": sh_y - 0.02}
    blocks = [shirt]
    if not out.skirt:
        hj = rig.p("LeftUpperLeg")[1]
        crotch = np.array([0.0, hj - 0.062, 0.0])
        prow = [
            (crotch, 0.080, 0.095, 0.110),
            (np.array([0.0, hj - 0.030, 0.0]), 0.103, 0.118, 0.150),
            (np.array([0.0, hj, 0.0]), pz - 0.008, pz + 0.004, px - 0.004),
            (hips, pz - 0.004 + 0.3 * bel, pz + 0.006, px),
            (hips + [0, 0.045, 0], wz + 0.010 + 0.7 * bel, wz + 0.012, wx + 0.012),
            (hips + [0, 0.088, 0], wz + 0.013 + bel, wz + 0.009, wx + 0.010),
        ]
        C2 = np.array([r[0] for r in prow], dtype=np.float64)
        C2[:, 2] += np.linspace(0.0, 1.0, len(prow)) * (spine[2] - hips[2])
        d2 = np.gradient(C2, axis=0)
        d2 /= np.linalg.norm(d2, axis=1, keepdims=True)
        u2, v2 = ring_frames(d2, [0.0, 0.0, 1.0])
        R2 = np.array([(r[1], r[2], r[3], r[3]) for r in prow])
        prof2 = blob(TORSO_N, R2[:, 0], R2[:, 1], R2[:, 2], R2[:, 3], 2.4)
        pel = loft("pelvis", C2, u2, v2, prof2, pal.trousers,
                   bones=("Hips", "Spine", "LeftUpperLeg", "RightUpperLeg"), cap_start=0.01, cap_end=0.0)
        # the thighs pull the crotch and the seat, not the waistband
        pel.meta["bone_max_y"] = {"LeftUpperLeg": hj + 0.01, "RightUpperLeg": hj + 0.01}
        blocks.append(pel)
    return blocks


# --------------------------------------------------------------------------- legs and boots
def legs(rig: Rig, out: Outfit) -> list[Block]:
    p = rig.props
    pal = out.palette
    blocks = []
    H = p.height
    boot_top_y = out.boot_top * H
    for side in ("Left", "Right"):
        sg = SIDE_SIGN[side]
        hip = rig.p(f"{side}UpperLeg")
        knee = rig.p(f"{side}LowerLeg")
        ank = rig.p(f"{side}Foot")
        pts = np.array([hip, knee, ank])
        L1 = np.linalg.norm(knee - hip)
        kr = p.knee_r
        th = p.thigh
        ca = p.calf
        # hint +Z: u = front, v = -X; the lateral side is -v for the left leg, +v for the right
        def row(s, r, front=1.0, back=1.0, lat=1.0, med=1.0, sg=sg):
            lat_r, med_r = r * lat, r * med
            vp, vn = (med_r, lat_r) if sg > 0 else (lat_r, med_r)
            return (s, r * front, r * back, vp, vn)

        fl = out.trouser_flare
        s_boot = L1 + (knee[1] - boot_top_y) + 0.03
        if out.skirt:
            # stockings from below the knee: the skirt covers the rest
            # stockings from mid-shin: the skirt covers the rest, and a knee lifted in a run
            # stays under it
            st = [row(L1 + 0.15, ca * 0.92, back=1.06), row(L1 + 0.20, ca * 0.88, back=1.04),
                  row(s_boot, p.ankle_r * 1.2)]
            blocks.append(tube(f"leg_{side[0]}", pts, st, [0, 0, 1], LEG_N, pal.skin,
                               (f"{side}UpperLeg", f"{side}LowerLeg"), cap_start=0.0, cap_end=None))
        else:
            st = [
                row(-0.070, th * 0.96, back=1.05, lat=1.02),
                row(0.000, th, back=1.08, lat=1.04),
                row(0.080, th * 0.97, back=1.06),
                row(0.170, th * 0.92),
                row(L1 - 2.8 * kr, kr * 1.16),
                row(L1 - SUPPORT[1] * kr, kr * 1.08),  # supporting loops above the knee
                row(L1 - SUPPORT[0] * kr, kr * 1.04),
                row(L1, kr, front=1.06),  # the knee's loop
                row(L1 + SUPPORT[0] * kr, kr * 1.0 * fl),  # supporting loops below it
                row(L1 + SUPPORT[1] * kr, kr * 1.01 * fl, back=1.04),
                row(L1 + 2.8 * kr, ca * 1.03 * fl, back=1.10),
                row(s_boot, ca * 0.94 * fl),
            ]
            blocks.append(tube(f"trouser_{side[0]}", pts, st, [0, 0, 1], LEG_N, pal.trousers,
                               ("Hips", f"{side}UpperLeg", f"{side}LowerLeg"), cap_start=0.0, cap_end=0.0,
                               meta={"joint_station": 7, "limb": "knee", "side": side, "power": LIMB_POWER}))
        blocks += boot(rig, out, side)
    return blocks


def boot(rig: Rig, out: Outfit, side: str) -> list[Block]:
    p = rig.props
    pal = out.palette
    sg = SIDE_SIGN[side]
    knee = rig.p(f"{side}LowerLeg")
    ank = rig.p(f"{side}Foot")
    H = p.height
    top_y = out.boot_top * H
    ar = p.ankle_r
    blocks = []
    # shaft: from the top of the boot down into the foot
    pts = np.array([knee, ank])
    s0 = knee[1] - top_y
    L = np.linalg.norm(ank - knee)
    shaft_r = p.calf * 1.12
    sts = [(s0, shaft_r, shaft_r * 1.02, shaft_r, shaft_r),
           (s0 + 0.35 * (L - s0), shaft_r * 0.95, shaft_r * 1.0, shaft_r * 0.93, shaft_r * 0.93),
           (s0 + 0.70 * (L - s0), ar * 1.28, ar * 1.32, ar * 1.18, ar * 1.18),
           (L - 0.01, ar * 1.22, ar * 1.40, ar * 1.18, ar * 1.18)]
    blocks.append(tube(f"bootshaft_{side[0]}", pts, sts, [0, 0, 1], LEG_N, pal.boots,
                       (f"{side}LowerLeg", f"{side}Foot"), cap_start=0.0, cap_end=0.0))
    # the foot: rings along +Z; u = up, v = -X; D-shaped (flat sole)
    fb, fball, ftip, fw = p.foot_back, p.foot_ball, p.foot_tip, p.foot_half_width
    heel_h = 0.034 if not out.skirt else 0.022
    rows = [  # z, half width, bottom y, top y
        (-fb - 0.010, 0.62 * fw, heel_h, 0.095),
        (-fb + 0.010, 0.82 * fw, heel_h - 0.002, 0.125),
        (-0.020, 0.93 * fw, heel_h - 0.002, 0.140),
        (0.025, 0.96 * fw, 0.024, 0.132),
        (0.065, 0.99 * fw, 0.012, 0.108),
        (fball - 0.030, 1.03 * fw, 0.002, 0.083),
        (fball, 1.04 * fw, 0.0, 0.070),
        (fball + 0.030, 0.95 * fw, 0.0, 0.060),
        (ftip - 0.030, 0.72 * fw, 0.001, 0.048),
        (ftip - 0.004, 0.38 * fw, 0.004, 0.034),
    ]
    Rr = np.array(rows)
    xc = ank[0] + sg * np.linspace(0.0, 0.010, len(rows))
    C = np.stack((xc, 0.5 * (Rr[:, 2] + Rr[:, 3]), Rr[:, 0] + ank[2]), axis=1)
    half_h = 0.5 * (Rr[:, 3] - Rr[:, 2])
    d = np.tile([0.0, 0.0, 1.0], (len(rows), 1))
    u, v = ring_frames(d, [0.0, 1.0, 0.0])
    prof_top = blob(LEG_N, half_h, half_h, Rr[:, 1], Rr[:, 1], 2.0)
    prof_bot = blob(LEG_N, half_h, half_h, Rr[:, 1], Rr[:, 1], 5.0)
    prof = np.where(prof_top[..., 0:1] >= 0, prof_top, prof_bot)
    blocks.append(loft(f"bootfoot_{side[0]}", C, u, v, prof, pal.boots,
                       bones=(f"{side}LowerLeg", f"{side}Foot", f"{side}Toes"), cap_start=0.006, cap_end=0.010))
    # heel block and sole
    hz0, hz1 = -fb - 0.006, -0.018
    axes = np.eye(3)
    blocks.append(box(f"heel_{side[0]}", [ank[0], heel_h * 0.5 + 0.0005, ank[2] + 0.5 * (hz0 + hz1)], axes,
                      [0.80 * fw, heel_h * 0.5, 0.5 * (hz1 - hz0)], pal.sole, bones=(f"{side}Foot",), taper=1.06))
    if out.spurs:
        from .mesh import prism, star_polygon
        sp = star_polygon(6, 0.018, 0.007, 0.0)
        o = np.array([ank[0] + sg * 0.012, heel_h + 0.018, ank[2] - fb - 0.030])
        blocks.append(prism(f"spur_{side[0]}", sp, o + [sg * 0.003, 0, 0], [0, 0, 1.0] if sg > 0 else [0, 0, -1.0],
                            [0, 1.0, 0], 0.006, pal.metal, rigid=f"{side}Foot"))
        blocks.append(box(f"spurstrap_{side[0]}", [ank[0], heel_h + 0.02, ank[2] - fb - 0.01], axes,
                          [fw * 0.95, 0.006, 0.02], pal.metal, rigid=f"{side}Foot"))
    return blocks


# --------------------------------------------------------------------------- arms and hands
def arms(rig: Rig, out: Outfit) -> list[Block]:
    p = rig.props
    pal = out.palette
    blocks = []
    for side in ("Left", "Right"):
        ua = rig.p(f"{side}UpperArm")
        la = rig.p(f"{side}LowerArm")
        hd = rig.p(f"{side}Hand")
        a, t, n = arm_frame(side, p.a_pose_deg)
        pts = np.array([ua, la, hd])
        L1 = np.linalg.norm(la - ua)
        L2 = np.linalg.norm(hd - la)
        r1, er, fr, wr = p.upper_arm_r, p.elbow_r, p.forearm_r, p.wrist_r
        sl = 1.08 if out.long_sleeves else 1.0

        def row(s, r, up=1.0, down=1.0, side=side):
            # v = a x t points down (palm side) on the left arm and up on the right one
            vp, vn = (r * down, r * up) if side == "Left" else (r * up, r * down)
            return (s, r, r, vp, vn)

        st = [
            row(-0.045, r1 * 1.00, up=0.30),  # tucked under the shoulder's top
            row(-0.012, r1 * 1.08, up=0.70),
            row(0.020, r1 * 1.12, up=0.95),
            row(0.060, r1 * 1.06),
            row(0.140, r1 * 0.98),
            row(L1 - 2.6 * er, er * 1.12 * sl),
            row(L1 - SUPPORT[1] * er, er * 1.06 * sl),  # supporting loops above the elbow
            row(L1 - SUPPORT[0] * er, er * 1.03 * sl),
            row(L1, er * sl),  # the elbow's loop
            row(L1 + SUPPORT[0] * er, er * 1.0 * sl),  # supporting loops below it
            row(L1 + SUPPORT[1] * er, fr * 1.02 * sl),
            row(L1 + 2.6 * er, fr * 1.02 * sl),
            row(L1 + 0.150, fr * 0.92 * sl),
            row(L1 + L2 - 0.025, wr * 1.12 * sl),
            row(L1 + L2 + 0.004, wr * 1.22 * sl),
        ]
        blk = tube(f"sleeve_{side[0]}", pts, st, t, ARM_N, pal.shirt,
                   ("UpperChest", f"{side}Shoulder", f"{side}UpperArm", f"{side}LowerArm", f"{side}Hand"),
                   cap_start=0.0, cap_end=0.0,
                   meta={"joint_station": 8, "limb": "elbow", "side": side, "power": LIMB_POWER})
        # the part of the sleeve inside the shoulder follows the clavicle, not the arm
        blk.meta["blend_in"] = {"bone": f"{side}UpperArm", "into": f"{side}Shoulder", "origin": ua,
                                "axis": a, "s0": -0.045, "s1": 0.055}
        blocks.append(blk)
        blocks += hand(rig, out, side)
    return blocks


def hand(rig: Rig, out: Outfit, side: str) -> list[Block]:
    p = rig.props
    pal = out.palette
    a, t, n = arm_frame(side, p.a_pose_deg)
    wrist = rig.p(f"{side}Hand")
    hl = p.hand
    pts = np.array([wrist - a * 0.05, wrist + a * (hl + 0.02)])
    o = 0.05
    # u = thumb side (t), v = a x t; width across the knuckles, thickness through the palm
    st = [
        (o - 0.022, 0.026, 0.024, 0.017, 0.017),
        (o + 0.008, 0.036, 0.033, 0.019, 0.019),
        (o + 0.040, 0.040, 0.038, 0.018, 0.018),
        (o + hl - 0.012, 0.038, 0.037, 0.016, 0.016),
        (o + hl + 0.004, 0.033, 0.034, 0.013, 0.013),
    ]
    blocks = [tube(f"palm_{side[0]}", pts, st, t, 8, pal.skin, (f"{side}LowerArm", f"{side}Hand"),
                   cap_start=0.0, cap_end=0.004, exponent=2.6)]
    from ...anim.humanoid import FINGERS
    radius = {"Thumb": 0.0115, "Index": 0.0093, "Middle": 0.0098, "Little": 0.0083}
    for f in FINGERS:
        j0 = rig.p(f"{side}{f}Proximal")
        j1 = rig.p(f"{side}{f}Intermediate")
        j2 = rig.p(f"{side}{f}Distal")
        tip = rig.landmarks[f"{side}{f}Tip"]
        fpts = np.array([j0, j1, j2, tip])
        L = np.cumsum([0.0] + [np.linalg.norm(fpts[k + 1] - fpts[k]) for k in range(3)])
        r = radius[f]
        back = -0.012 if f == "Thumb" else -0.008
        st = [
            (back, r * 1.05),
            (L[1] - 0.004, r),
            (L[1] + 0.004, r * 0.97),
            (L[2] - 0.003, r * 0.93),
            (L[2] + 0.003, r * 0.9),
            (L[3] - 0.006, r * 0.85),
        ]
        rows = [(s, rr, rr, rr * 0.85, rr * 0.85) for s, rr in st]
        bones = (f"{side}Hand", f"{side}{f}Proximal", f"{side}{f}Intermediate", f"{side}{f}Distal")
        blocks.append(tube(f"finger_{f}_{side[0]}", fpts, rows, n, FINGER_N, pal.skin, bones,
                           cap_start=0.0, cap_end=0.006))
    return blocks


# --------------------------------------------------------------------------- neck and head
def head_rings(rig: Rig):
    """The head's rings: (y, half width, front, back, centre z) from chin to crown."""
    p = rig.props
    hw, hh, hd = p.head_size
    head = rig.p("Head")
    chin_y = p.chin * p.height
    zc = head[2] + 0.012
    # rows: height fraction of 2*hh above the chin, width, front, back (fractions), z offset
    rows = [
        (0.000, 0.55, 0.86, 0.45, 0.010),
        (0.080, 0.74, 1.00, 0.62, 0.006),
        (0.185, 0.86, 1.04, 0.78, 0.004),
        (0.290, 0.93, 1.05, 0.90, 0.002),
        (0.420, 1.00, 1.02, 0.97, 0.0),
        (0.540, 1.01, 0.98, 1.02, 0.0),
        (0.660, 1.00, 0.99, 1.02, -0.002),
        (0.780, 0.93, 0.90, 0.96, -0.004),
        (0.895, 0.74, 0.70, 0.77, -0.006),
        (0.975, 0.40, 0.37, 0.43, -0.006),
    ]
    out = []
    for f, w, fr, bk, dz in rows:
        out.append((chin_y + f * 2 * hh, w * hw, fr * hd, bk * hd, zc + dz))
    return out


def head(rig: Rig, out: Outfit) -> list[Block]:
    p = rig.props
    pal = out.palette
    blocks = []
    uc, nk, hdj = rig.p("UpperChest"), rig.p("Neck"), rig.p("Head")
    nr = p.neck_radius
    npts = np.array([uc, nk, hdj, hdj + np.array([0.0, 0.1, 0.02])])
    Ln = np.linalg.norm(nk - uc)
    Lh = np.linalg.norm(hdj - nk)
    st = [(Ln - 0.06, nr * 1.1, nr * 1.15, nr * 1.1, nr * 1.1),
          (Ln, nr * 0.98, nr * 1.05, nr, nr),
          (Ln + 0.5 * Lh, nr * 0.92, nr, nr * 0.95, nr * 0.95),
          (Ln + Lh, nr * 0.92, nr * 1.02, nr * 0.95, nr * 0.95),
          (Ln + Lh + 0.045, nr * 0.9, nr * 1.0, nr * 0.9, nr * 0.9)]
    blocks.append(tube("neck", npts, st, [0, 0, 1], 10, pal.skin, ("UpperChest", "Neck", "Head"),
                       cap_start=0.0, cap_end=0.0))
    rings = head_rings(rig)
    Rr = np.array(rings)
    C = np.stack((np.zeros(len(rings)), Rr[:, 0], Rr[:, 4]), axis=1)
    d = np.tile([0.0, 1.0, 0.0], (len(rings), 1))
    u, v = ring_frames(d, [0.0, 0.0, 1.0])
    prof = blob(HEAD_N, Rr[:, 2], Rr[:, 3], Rr[:, 1], Rr[:, 1], 2.2)
    blocks.append(loft("head", C, u, v, prof, pal.skin, bones=("Neck", "Head", "Jaw"),
                       cap_start=0.0, cap_end=0.010))
    blocks += face(rig, out, rings)
    return blocks


def face_surface(rings, x: float, y: float) -> float:
    """The z of the front of the head at lateral x, height y."""
    Rr = np.array(rings)
    w = np.interp(y, Rr[:, 0], Rr[:, 1])
    f = np.interp(y, Rr[:, 0], Rr[:, 2])
    zc = np.interp(y, Rr[:, 0], Rr[:, 4])
    e = 2.2
    q = min(abs(x) / w, 0.999) ** e
    return float(zc + f * (1.0 - q) ** (1.0 / e))


def face(rig: Rig, out: Outfit, rings) -> list[Block]:
    from .mesh import Block as _B
    p = rig.props
    pal = out.palette
    hw, hh, hd = p.head_size
    chin_y = p.chin * p.height
    Y = lambda f: chin_y + f * 2 * hh  # noqa: E731
    blocks = []
    # nose: a pyramid from the brow down to the upper lip
    nb, nt = Y(0.31), Y(0.50)
    zf = face_surface(rings, 0.0, Y(0.36))
    tip = np.array([0.0, Y(0.335), zf + 0.026 * hd / 0.098])
    base = [np.array([x, y, face_surface(rings, x, y) - 0.004]) for x, y in
            ((-0.014, nb), (0.014, nb), (0.007, nt), (-0.007, nt))]
    pos = np.array(base + [tip])
    tris = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    blocks.append(_B("nose", pos, tris, tuple(min(1.0, c * 0.96) for c in pal.skin), ("Head",), "Head", False))
    # eyes: a dark iris on a light eye, each rigid on its eye bone
    for side in ("Left", "Right"):
        e = rig.p(f"{side}Eye")
        zs = face_surface(rings, e[0], e[1])
        ax = np.eye(3)
        blocks.append(box(f"eyewhite_{side[0]}", [e[0], e[1], zs - 0.001], ax, [0.0125, 0.0065, 0.004],
                          pal.eye_white, rigid=f"{side}Eye"))
        blocks.append(box(f"eye_{side[0]}", [e[0] + 0.0 * SIDE_SIGN[side], e[1] - 0.0005, zs + 0.0025], ax,
                          [0.0055, 0.0058, 0.0025], pal.eyes, rigid=f"{side}Eye"))
        # brow
        by = e[1] + 0.020
        bz = face_surface(rings, e[0], by)
        ang = np.radians(8.0) * SIDE_SIGN[side]
        bax = np.array([[np.cos(ang), np.sin(ang), 0.0], [-np.sin(ang), np.cos(ang), 0.0], [0.0, 0.0, 1.0]])
        blocks.append(box(f"brow_{side[0]}", [e[0], by, bz + 0.001], bax, [0.016, 0.0035, 0.004], pal.hair,
                          rigid="Head"))
        # ear
        ey = Y(0.50)
        ex = np.interp(ey, [r[0] for r in rings], [r[1] for r in rings])
        blocks.append(box(f"ear_{side[0]}", [SIDE_SIGN[side] * (ex + 0.002), ey, rings[0][4] - 0.012], ax,
                          [0.006, 0.022, 0.014], tuple(c * 0.95 for c in pal.skin), rigid="Head"))
    if out.moustache:
        my = Y(0.27)
        for sg in (1.0, -1.0):
            x0 = 0.016 * sg
            zc = face_surface(rings, x0, my)
            ang = np.radians(-18.0) * sg
            bax = np.array([[np.cos(ang), np.sin(ang), 0.0], [-np.sin(ang), np.cos(ang), 0.0], [0.0, 0.0, 1.0]])
            blocks.append(box(f"moustache_{'L' if sg > 0 else 'R'}", [x0, my, zc + 0.002], bax,
                              [0.018, 0.0055, 0.006], pal.hair, rigid="Head", taper=0.7))
    else:
        my = Y(0.215)
        zc = face_surface(rings, 0.0, my)
        blocks.append(box("mouth", [0.0, my, zc - 0.001], np.eye(3), [0.014, 0.0028, 0.003], pal.lips,
                          rigid="Jaw"))
    if out.beard:
        blocks += beard(rig, out, rings)
    return blocks


def beard(rig: Rig, out: Outfit, rings) -> list[Block]:
    """A full beard over the jaw and chin, tapering to a point below the chin, leaving the
    cheeks above the mouth bare (the moustache covers the upper lip)."""
    from .chains import blob_point
    from .mesh import shell
    p = rig.props
    hh = p.head_size[1]
    chin_y = p.chin * p.height
    Rr = np.array(rings)

    def at(y):
        return [float(np.interp(y, Rr[:, 0], Rr[:, k])) for k in range(1, 5)]

    fs = [0.0, 0.08, 0.17, 0.26, 0.34]
    rows = [(chin_y - 0.040, (0.016, 0.020, 0.012, Rr[0, 4] + 0.6 * Rr[0, 2]))]
    for f in fs:
        y = chin_y + f * 2 * hh
        w, fr, bk, zc = at(y)
        grow = 0.013 - 0.011 * f / 0.34
        rows.append((y, (w + grow, fr + grow, bk, zc)))
    C = np.array([[0.0, y, e[3]] for y, e in rows])
    d = np.tile([0.0, 1.0, 0.0], (len(rows), 1))
    u, v = ring_frames(d, [0.0, 0.0, 1.0])
    ext = [e for _, e in rows]
    # the beard's outline: the upper rings dip at the front, below the lower lip, and rise
    # along the jaw to the sideburns
    dip = [0.0, 0.0, 0.0, 0.35, 0.75, 0.95]

    def prof(r, th):
        w, fr, bk, _ = ext[r]
        x, y = blob_point(th, fr, bk, w, w, 2.2)
        drop = -dip[r] * (rows[r][0] - (chin_y + 0.15 * 2 * hh)) * max(0.0, np.cos(th)) ** 2
        return (x, y, min(drop, 0.0))

    arcs = [(-2.6, 2.6), (-1.95, 1.95), (-1.8, 1.8), (-1.72, 1.72), (-1.66, 1.66), (-1.62, 1.62)]
    blk = shell("beard", C, u, v, prof, arcs, 0.008, 13, out.palette.hair, bones=("Head", "Jaw"))
    blk.meta["transfer"] = "head"
    my = chin_y + 0.215 * 2 * hh
    w, fr, bk, zc = at(my)
    mouth = box("mouth", [0.0, my, zc + fr + 0.006], np.eye(3), [0.015, 0.0028, 0.003], out.palette.lips,
                rigid="Jaw")
    return [blk, mouth]
