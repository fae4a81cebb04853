"""The solid pieces an element is made of, in world space.

Both the render meshes (``anima_app.scene.meshes``) and the rapier colliders
(``anima_app.physics.world``) are made from these pieces, so what you see is what you
collide with:

- :class:`BoxPart`: an oriented box (a yaw about +Y only). Boxes, stairs steps, landings.
- :class:`ConvexPart`: a convex solid given by its corner points (ramps).
- :class:`HeightfieldPart`: a regular grid of heights, triangulated the way rapier does it.

Yaw is a rotation about +Y, counter-clockwise seen from above (right-hand rule); at yaw 0
an element's local +Z is its forward direction (as a character faces +Z), so
``heading(yaw) = (sin yaw, 0, cos yaw)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def heading(yaw: float) -> np.ndarray:
    """Unit forward vector (x, 0, z) of a yaw about +Y; yaw 0 faces +Z."""
    return np.array([math.sin(yaw), 0.0, math.cos(yaw)])


def yaw_quat(yaw: float) -> np.ndarray:
    """xyzw quaternion of a rotation by ``yaw`` about +Y."""
    return np.array([0.0, math.sin(0.5 * yaw), 0.0, math.cos(0.5 * yaw)])


def yaw_matrix(yaw: float) -> np.ndarray:
    """3x3 rotation about +Y (column vectors): local (x, y, z) -> world."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.flags.writeable = False
    return a


# Outward-wound unit cube (corners at +-1): 8 corners, 12 triangles (counter-clockwise
# seen from outside).
_CUBE_CORNERS = np.array(
    [[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)]
)  # index = 4*ix + 2*iy + iz
_CUBE_FACES = np.array(
    [
        [0, 1, 3], [0, 3, 2],  # -x
        [4, 6, 7], [4, 7, 5],  # +x
        [0, 4, 5], [0, 5, 1],  # -y
        [2, 3, 7], [2, 7, 6],  # +y
        [0, 2, 6], [0, 6, 4],  # -z
        [1, 5, 7], [1, 7, 3],  # +z
    ],
    dtype=np.int64,
)  # fmt: skip


@dataclass(frozen=True, eq=False)
class BoxPart:
    """An oriented box: centre (3,), half extents (3,) in its local axes, yaw about +Y."""

    center: np.ndarray
    half_extents: np.ndarray
    yaw: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "center", _frozen(self.center))
        object.__setattr__(self, "half_extents", _frozen(self.half_extents))

    @property
    def rotation(self) -> np.ndarray:
        """xyzw quaternion."""
        return yaw_quat(self.yaw)

    @property
    def top(self) -> float:
        return float(self.center[1] + self.half_extents[1])

    @property
    def bottom(self) -> float:
        return float(self.center[1] - self.half_extents[1])

    def corners(self) -> np.ndarray:
        """(8, 3) world corners."""
        return self.center + (_CUBE_CORNERS * self.half_extents) @ yaw_matrix(self.yaw).T

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """(vertices (8, 3), faces (12, 3)), outward winding."""
        return self.corners(), _CUBE_FACES.copy()

    def contains_xz(self, x: float, z: float, inset: float = 0.0) -> bool:
        """Is the world point (x, z) inside the box's footprint (shrunk by ``inset``)?"""
        d = np.array([x - self.center[0], 0.0, z - self.center[2]]) @ yaw_matrix(self.yaw)
        return bool(abs(d[0]) <= self.half_extents[0] - inset and abs(d[2]) <= self.half_extents[2] - inset)


@dataclass(frozen=True, eq=False)
class ConvexPart:
    """A convex solid: its corner points (N, 3) in world space, and outward faces (F, 3)."""

    points: np.ndarray
    faces: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "points", _frozen(self.points))
        f = np.array(self.faces, dtype=np.int64).reshape(-1, 3)
        f.flags.writeable = False
        object.__setattr__(self, "faces", f)

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.points), np.array(self.faces)


def wedge(foot: np.ndarray, yaw: float, width: float, run: float, rise: float) -> ConvexPart:
    """A ramp: a right-angled wedge rising ``rise`` over ``run`` along ``heading(yaw)``.

    ``foot`` is the centre of the low edge, at the base. The high end is a vertical face.
    """
    w = 0.5 * width
    local = np.array(
        [
            [-w, 0.0, 0.0], [w, 0.0, 0.0],  # 0, 1: low edge
            [-w, 0.0, run], [w, 0.0, run],  # 2, 3: bottom of the high end
            [-w, rise, run], [w, rise, run],  # 4, 5: top of the high end
        ]
    )  # fmt: skip
    faces = np.array(
        [
            [0, 1, 3], [0, 3, 2],  # bottom (-y)
            [0, 4, 5], [0, 5, 1],  # slope
            [2, 3, 5], [2, 5, 4],  # high end (+z)
            [0, 2, 4],  # left side (-x)
            [1, 5, 3],  # right side (+x)
        ]
    )  # fmt: skip
    pts = np.asarray(foot, dtype=np.float64) + local @ yaw_matrix(yaw).T
    return ConvexPart(pts, faces)


@dataclass(frozen=True, eq=False)
class HeightfieldPart:
    """A height grid over a rectangle: ``heights[i, j]`` at row i (local z), column j (local x).

    ``center`` is the middle of the rectangle at the base (height 0); ``size`` = (sx, sz).
    Grid vertex (i, j) is at local ``((j / nx - 0.5) sx, heights[i, j], (i / nz - 0.5) sz)``
    with nx, nz = cells. Each cell is split into two triangles along the diagonal from
    (x0, z1) to (x1, z0), exactly as rapier's heightfield is.
    """

    center: np.ndarray
    yaw: float
    size: np.ndarray
    heights: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "center", _frozen(self.center))
        object.__setattr__(self, "size", _frozen(self.size))
        object.__setattr__(self, "heights", _frozen(self.heights))

    @property
    def cells(self) -> tuple[int, int]:
        """(nx, nz)."""
        return self.heights.shape[1] - 1, self.heights.shape[0] - 1

    def local_xz(self, x, z) -> tuple[np.ndarray, np.ndarray]:
        """World (x, z) -> local (x, z) relative to the centre."""
        dx = np.asarray(x, dtype=np.float64) - self.center[0]
        dz = np.asarray(z, dtype=np.float64) - self.center[2]
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return c * dx - s * dz, s * dx + c * dz

    def surface_height(self, x, z) -> np.ndarray:
        """World height of the triangulated surface at world (x, z); NaN outside the patch."""
        lx, lz = self.local_xz(x, z)
        nx, nz = self.cells
        u = (lx / self.size[0] + 0.5) * nx
        v = (lz / self.size[1] + 0.5) * nz
        inside = (u >= 0) & (u <= nx) & (v >= 0) & (v <= nz)
        j = np.clip(np.floor(u).astype(np.int64), 0, nx - 1)
        i = np.clip(np.floor(v).astype(np.int64), 0, nz - 1)
        fx, fz = u - j, v - i
        H = self.heights
        a, b, c, d = H[i, j], H[i + 1, j], H[i, j + 1], H[i + 1, j + 1]
        lower = fx + fz <= 1.0  # the triangle holding (x0, z0)
        h = np.where(lower, a + fz * (b - a) + fx * (c - a), d + (1 - fx) * (b - d) + (1 - fz) * (c - d))
        return np.where(inside, h + self.center[1], np.nan)

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """(vertices ((nz+1)(nx+1), 3) world, faces (2 nx nz, 3)) with upward winding."""
        nx, nz = self.cells
        jj, ii = np.meshgrid(np.arange(nx + 1), np.arange(nz + 1))
        lx = (jj / nx - 0.5) * self.size[0]
        lz = (ii / nz - 0.5) * self.size[1]
        local = np.stack([lx, self.heights, lz], axis=-1).reshape(-1, 3)
        verts = self.center + local @ yaw_matrix(self.yaw).T
        idx = np.arange((nz + 1) * (nx + 1)).reshape(nz + 1, nx + 1)
        p00, p01 = idx[:-1, :-1], idx[:-1, 1:]  # (z0, x0), (z0, x1)
        p10, p11 = idx[1:, :-1], idx[1:, 1:]  # (z1, x0), (z1, x1)
        t1 = np.stack([p00, p10, p01], axis=-1).reshape(-1, 3)
        t2 = np.stack([p10, p11, p01], axis=-1).reshape(-1, 3)
        return verts, np.concatenate([t1, t2])


def cosine_bumps(lx: np.ndarray, lz: np.ndarray, bumps) -> np.ndarray:
    """Sum of raised-cosine bumps: ``h (1 + cos(pi d / r)) / 2`` for d < r, else 0.

    ``bumps`` is an iterable of (x, z, radius, height) in local coordinates. The bumps are
    smooth (C1) and flat at their rim, so a patch whose bumps stay inside it meets the
    ground without a step.
    """
    h = np.zeros(np.broadcast(lx, lz).shape)
    for bx, bz, r, a in bumps:
        d = np.hypot(lx - bx, lz - bz)
        h = h + np.where(d < r, 0.5 * a * (1.0 + np.cos(np.pi * np.minimum(d / r, 1.0))), 0.0)
    return h


def subtract_rects(outer_min, outer_max, holes) -> list[tuple[np.ndarray, np.ndarray]]:
    """Cover the rectangle [outer_min, outer_max] (x, z) minus axis-aligned holes with rectangles.

    The plane is cut along every hole edge; the cells outside all holes are merged into
    maximal runs along x, row by row. Returns a list of (min (2,), max (2,)).
    """
    xs = sorted(
        {float(outer_min[0]), float(outer_max[0])} | {float(v) for h in holes for v in (h[0][0], h[1][0])}
    )
    zs = sorted(
        {float(outer_min[1]), float(outer_max[1])} | {float(v) for h in holes for v in (h[0][1], h[1][1])}
    )
    xs = [x for x in xs if outer_min[0] <= x <= outer_max[0]]
    zs = [z for z in zs if outer_min[1] <= z <= outer_max[1]]
    out = []
    for zi in range(len(zs) - 1):
        z0, z1 = zs[zi], zs[zi + 1]
        zc = 0.5 * (z0 + z1)
        run_start = None
        for xi in range(len(xs) - 1):
            xc = 0.5 * (xs[xi] + xs[xi + 1])
            covered = any(h[0][0] <= xc <= h[1][0] and h[0][1] <= zc <= h[1][1] for h in holes)
            if not covered and run_start is None:
                run_start = xs[xi]
            if covered and run_start is not None:
                out.append((np.array([run_start, z0]), np.array([xs[xi], z1])))
                run_start = None
        if run_start is not None:
            out.append((np.array([run_start, z0]), np.array([xs[-1], z1])))
    return out


def parts_bounds(parts) -> tuple[np.ndarray, np.ndarray]:
    """World AABB (min (3,), max (3,)) of a list of parts."""
    pts = []
    for p in parts:
        if isinstance(p, BoxPart):
            pts.append(p.corners())
        elif isinstance(p, ConvexPart):
            pts.append(np.asarray(p.points))
        else:
            pts.append(p.mesh()[0])
    allp = np.concatenate(pts)
    return allp.min(axis=0), allp.max(axis=0)
