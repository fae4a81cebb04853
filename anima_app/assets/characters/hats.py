"""Hats, all rigid on the Head bone: the cowboy's creased crown and curled brim, a flat
preacher's hat, a bowler, and a bonnet."""

from __future__ import annotations

import numpy as np

from .body import head_rings
from .chains import blob, blob_point, ring_frames
from .look import Hat, Outfit
from .mesh import Block, loft, shell, sweep_closed, thick_tube, transformed
from .rig import Rig


def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def hat(rig: Rig, out: Outfit) -> list[Block]:
    h = out.hat
    if h.kind == "none":
        return []
    if h.kind == "bonnet":
        return bonnet(rig, out)
    p = rig.props
    rings = head_rings(rig)
    zc = rings[4][4]
    yb = p.height - h.seat
    blocks = [crown(h, yb, zc), brim(h, yb, zc), band(h, yb, zc)]
    pivot = np.array([0.0, yb, zc])
    R = _rot_x(-np.radians(h.tilt_deg))
    out_blocks = []
    for b in blocks:
        moved = transformed(b, R, pivot - R @ pivot)
        moved.rigid = "Head"
        out_blocks.append(moved)
    return out_blocks


def crown(h: Hat, yb: float, zc: float) -> Block:
    rx, rz = h.crown_radius
    H = h.crown_height
    if h.kind == "bowler":
        fr = np.array([-0.012, 0.0, 0.25, 0.5, 0.72, 0.88, 0.97])
        sc = np.array([1.0, 1.0, 1.01, 0.98, 0.88, 0.70, 0.42])
    else:
        fr = np.array([-0.012, 0.0, 0.30, 0.62, 0.90, 1.0])
        sc = np.array([1.0, 1.0, 0.985, 0.965, 0.94, 0.90])
    ys = yb + fr * H if h.kind != "bowler" else yb + fr * H
    ys[0] = yb - 0.012
    R = len(ys)
    C = np.stack((np.zeros(R), ys, np.full(R, zc)), axis=1)
    u, v = ring_frames(np.tile([0.0, 1.0, 0.0], (R, 1)), [0.0, 0.0, 1.0])
    n = 18
    prof = blob(n, rz * sc, rz * sc, rx * sc, rx * sc, 2.3 if h.kind != "bowler" else 2.0)
    th = 2.0 * np.pi * np.arange(n) / n
    k = np.clip(fr, 0.0, 1.0) ** 2 * h.pinch
    pinch = 1.0 - k[:, None] * np.maximum(0.0, np.cos(th))[None, :] ** 3
    prof = prof.copy()
    prof[..., 1] *= pinch
    cap = -h.dent if h.kind == "cowboy" else (0.010 if h.kind == "bowler" else 0.0)
    return loft("hat_crown", C, u, v, prof, h.color, rigid="Head", cap_start=0.0, cap_end=cap)


def brim(h: Hat, yb: float, zc: float) -> Block:
    rx, rz = h.crown_radius
    bx, bz = h.brim_radius
    M = 28
    phi = 2.0 * np.pi * np.arange(M) / M
    c, s = np.cos(phi), np.sin(phi)
    inner = np.stack((rx * c, rz * s), axis=1) * 0.94
    outer = np.stack((bx * c, bz * s), axis=1)
    mid = 0.5 * (inner + outer)
    half_w = 0.5 * np.linalg.norm(outer - inner, axis=1)
    P = np.stack((mid[:, 0], np.full(M, yb), mid[:, 1] + zc), axis=1)
    nrm = np.stack((c / bx, np.zeros(M), s / bz), axis=1)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    up = np.tile([0.0, 1.0, 0.0], (M, 1))
    # cross section: a thin lens from the inner to the outer edge
    K = 8
    ang = 2.0 * np.pi * np.arange(K) / K
    xr = np.cos(ang)  # -1 inner .. 1 outer
    thick = 0.0045 * np.sin(ang)
    prof = np.zeros((M, K, 2))
    prof[..., 0] = xr[None, :] * half_w[:, None]
    q = ((xr + 1.0) * 0.5)[None, :] ** 2
    curl = h.brim_curl * (c ** 2)[:, None] * q
    if h.kind == "flat":
        curl = -0.008 * q * np.ones((M, 1))
    droop = -0.010 * (s ** 2)[:, None] * q if h.kind == "cowboy" else 0.0
    prof[..., 1] = thick[None, :] + curl + droop
    return sweep_closed("hat_brim", P, nrm, up, prof, h.color, rigid="Head")


def band(h: Hat, yb: float, zc: float) -> Block:
    rx, rz = h.crown_radius
    C = np.array([[0.0, yb + 0.003, zc], [0.0, yb + 0.026, zc]])
    u, v = ring_frames(np.tile([0.0, 1.0, 0.0], (2, 1)), [0.0, 0.0, 1.0])
    o = 0.004
    prof = blob(18, rz + o, rz + o, rx + o, rx + o, 2.3)
    return thick_tube("hat_band", C, u, v, prof, 0.006, h.band, rigid="Head")


def bonnet(rig: Rig, out: Outfit) -> list[Block]:
    h = out.hat
    p = rig.props
    rings = head_rings(rig)
    hh = p.head_size[1]
    chin_y = p.chin * p.height
    fs = [0.30, 0.42, 0.54, 0.66, 0.78, 0.88, 0.96, 1.01]
    opens = [1.55, 1.40, 1.10, 0.75, 0.45, 0.25, 0.10, 0.05]
    Rr = np.array(rings)
    ys = [chin_y + f * 2 * hh for f in fs]
    data = [[float(np.interp(min(y, Rr[-1, 0]), Rr[:, 0], Rr[:, k])) for k in range(1, 5)] for y in ys]
    C = np.array([[0.0, y, d[3] - 0.006] for y, d in zip(ys, data)])
    C[-1, 1] = min(C[-1, 1], Rr[-1, 0] + 0.012)
    U, V = ring_frames(np.tile([0.0, 1.0, 0.0], (len(ys), 1)), [0.0, 0.0, 1.0])
    off = 0.020

    def prof(r, th):
        w, fr, bk, _ = data[r]
        w = max(w, 0.45 * p.head_size[0])
        fr, bk = max(fr, 0.5 * p.head_size[2]), max(bk, 0.5 * p.head_size[2])
        x, y = blob_point(th, fr + off + 0.012, bk + off, w + off, w + off, 2.2)
        return (x, y)

    arcs = [(a, 2.0 * np.pi - a) for a in opens]
    blk = shell("bonnet", C, U, V, prof, arcs, 0.008, 17, h.color, rigid="Head")
    from .mesh import box
    ribbon = box("bonnet_ribbon", [0.0, chin_y - 0.012, rings[0][4] + rings[0][2] * 0.5], np.eye(3),
                 [0.022, 0.008, 0.010], h.band, rigid="Head")
    return [blk, ribbon]
