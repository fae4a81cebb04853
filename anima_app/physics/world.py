"""The static physics world of a scene (rapier3d): ray casts, box casts, ground height.

    world = PhysicsWorld.from_scene(scene)
    hit = world.ray_cast((x, 5, z), (0, -1, 0), 10.0)              # RayHit | None
    hit = world.box_cast(c, (0.05, 0.02, 0.12), q_xyzw, (0, -1, 0), 1.0, mask=world.mask("ground"))
    y = world.ground_height(x, z)                                   # float | None
    zone = world.speed_zone_at(feet_ws)                             # SpeedZone | None

Every element with a collider becomes one fixed rapier collider built from the element's
layout parts (the same parts its render mesh is made of): ``box``/``boxes`` are cuboids
(a compound for more than one), ``convex`` the convex hull of the part's corners,
``trimesh`` the element's render triangles, ``heightfield`` rapier's heightfield of the same
grid. A collider's membership groups are the element's layer bits; a query's ``mask`` is a
bit mask of layers (:meth:`mask`), None for all of them.

Casts are the foot IK's hot path (about 6 box casts per character per frame), so a call
allocates little: shapes are cached by half extents, query filters by (mask, excluded
collider), cast options by distance; inputs are plain floats. :meth:`box_cast_many` casts a
batch into preallocated arrays (:class:`CastResults`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import rapier3d as rp

from ..scene.defs import Element, SceneDef, SpeedZone
from ..scene.layout import BoxPart, ConvexPart, HeightfieldPart
from ..scene.meshes import element_mesh

_CACHE_LIMIT = 256
_MISSING = object()
_DOWN = (0.0, -1.0, 0.0)


class RayHit(NamedTuple):
    """A ray's first hit: ``distance`` along the unit direction, world ``point`` (3,) and
    surface ``normal`` (3,), and the ``element`` name (None for a collider added by others).

    Vectors are float32 arrays: rapier computes in f32, and converting costs time."""

    distance: float
    point: np.ndarray
    normal: np.ndarray
    element: str | None


class ShapeHit(NamedTuple):
    """A box cast's first hit: ``distance`` travelled along the unit direction (time of
    impact), the witness ``point`` (3,) on the hit surface and its ``normal`` (3,) (world),
    the ``element`` name, and ``penetrating`` when the box started touching or inside
    something (distance 0). Vectors are float32 arrays, as rapier computes them."""

    distance: float
    point: np.ndarray
    normal: np.ndarray
    element: str | None
    penetrating: bool


class CastResults:
    """Preallocated results of :meth:`PhysicsWorld.box_cast_many` for up to ``n`` casts.

    ``hit`` (n,) bool, ``distance`` (n,) (inf where no hit), ``point`` / ``normal`` (n, 3)
    (NaN where no hit), ``element`` (n,) int32 element index (-1: no hit or not a scene
    element), ``penetrating`` (n,) bool.
    """

    def __init__(self, n: int):
        self.n = n
        self.hit = np.zeros(n, bool)
        self.distance = np.full(n, np.inf)
        self.point = np.full((n, 3), np.nan)
        self.normal = np.full((n, 3), np.nan)
        self.element = np.full(n, -1, np.int32)
        self.penetrating = np.zeros(n, bool)


def _as3(v) -> tuple[float, float, float]:
    x, y, z = v
    return float(x), float(y), float(z)


def _unit(x: float, y: float, z: float) -> tuple[float, float, float]:
    n = math.sqrt(x * x + y * y + z * z)
    if not n > 1e-12:  # also catches NaN
        raise ValueError(f"cast direction must be a non-zero finite vector, got ({x}, {y}, {z})")
    return x / n, y / n, z / n


def grid_collider_mesh(part: HeightfieldPart) -> tuple[np.ndarray, np.ndarray]:
    """The ``trimesh`` collider of a height grid: the same surface as its render mesh
    (``part.mesh()``, same vertices), with each rectangle of level cells (a cell's four
    corners at one height, its neighbours in the rectangle at the same height) as two
    triangles instead of two per cell.

    The surface is exactly the same (the merged triangles lie in the cells' plane and their
    edges on grid lines), but rapier's character controller pays per triangle under the
    capsule (each of a move's shape casts and contact tests visits every triangle whose box
    meets the capsule's): fewer triangles on the flat parts make a move over them cheaper
    (docs/performance.md)."""
    v, f = part.mesh()
    H = part.heights
    nz, nx = H.shape[0] - 1, H.shape[1] - 1
    a, b, c, d = H[:-1, :-1], H[1:, :-1], H[:-1, 1:], H[1:, 1:]
    level = (a == b) & (a == c) & (a == d)
    if not level.any():
        return v, f
    free = level.tolist()
    ha = a.tolist()
    idx = np.arange((nz + 1) * (nx + 1)).reshape(nz + 1, nx + 1)
    merged = []
    for i in range(nz):
        row = free[i]
        for j in range(nx):
            if not row[j]:
                continue
            h0 = ha[i][j]
            j1 = j + 1
            while j1 < nx and row[j1] and ha[i][j1] == h0:
                j1 += 1
            i1 = i + 1
            while i1 < nz and all(free[i1][k] and ha[i1][k] == h0 for k in range(j, j1)):
                i1 += 1
            for r in range(i, i1):
                free[r][j:j1] = [False] * (j1 - j)
            p00, p10, p01, p11 = idx[i, j], idx[i1, j], idx[i, j1], idx[i1, j1]
            merged += [(p00, p10, p01), (p10, p11, p01)]
    # faces of part.mesh(): the cells' first triangles (row-major), then their second ones
    keep = ~np.concatenate([level.reshape(-1), level.reshape(-1)])
    return v, np.concatenate([f[keep], np.asarray(merged, dtype=f.dtype).reshape(-1, 3)])


def _collider_builder(e: Element):
    """The rapier collider builder of one element (None for collider 'none')."""
    kind = e.collider
    if kind == "none":
        return None
    if kind in ("box", "boxes"):
        boxes = [p for p in e.parts if isinstance(p, BoxPart)]
        if len(boxes) != len(e.parts):
            raise ValueError(f"element {e.name!r}: collider {kind!r} needs box parts")
        poses = [((_as3(b.center)), tuple(b.rotation.tolist())) for b in boxes]
        if len(boxes) == 1:
            b = boxes[0]
            return rp.Collider.cuboid(*_as3(b.half_extents)).position(poses[0])
        return rp.Collider.compound(
            [(pose, rp.SharedShape.cuboid(*_as3(b.half_extents))) for pose, b in zip(poses, boxes)]
        )
    if kind == "convex":
        pts = np.concatenate(
            [p.corners() if isinstance(p, BoxPart) else np.asarray(p.points) for p in e.parts]
        )
        if not all(isinstance(p, BoxPart | ConvexPart) for p in e.parts):
            raise ValueError(f"element {e.name!r}: collider 'convex' needs box or convex parts")
        return rp.Collider.convex_hull(np.ascontiguousarray(pts, dtype=np.float64))
    if kind == "trimesh":
        if len(e.parts) == 1 and isinstance(e.parts[0], HeightfieldPart):
            v, f = grid_collider_mesh(e.parts[0])
        else:
            v, f = element_mesh(e)
        return rp.Collider.trimesh(np.ascontiguousarray(v), np.ascontiguousarray(f, dtype=np.uint32))
    if kind == "heightfield":
        (hf,) = e.parts
        if not isinstance(hf, HeightfieldPart):
            raise ValueError(f"element {e.name!r}: collider 'heightfield' needs a heightfield part")
        rot = (0.0, math.sin(0.5 * hf.yaw), 0.0, math.cos(0.5 * hf.yaw))
        scale = (float(hf.size[0]), 1.0, float(hf.size[1]))
        return rp.Collider.heightfield(np.ascontiguousarray(hf.heights), scale).position(
            (_as3(hf.center), rot)
        )
    raise ValueError(f"element {e.name!r}: unknown collider kind {kind!r}")


class PhysicsWorld:
    """Static rapier colliders of a scene, and the queries the game makes of them.

    For a kinematic character controller (``rapier3d.KinematicCharacterController.
    move_shape``) it exposes ``bodies``, ``colliders``, ``query_pipeline`` and
    :meth:`query_filter`; call :meth:`update_queries` after adding or moving colliders.
    """

    def __init__(self, scene: SceneDef, gravity=(0.0, -9.81, 0.0)):
        self.scene = scene
        self.world = rp.PhysicsWorld(gravity=gravity)
        self.bodies = self.world.rigid_bodies
        self.colliders = self.world.colliders
        self.handles: dict[str, rp.ColliderHandle] = {}
        self._name_of: dict[rp.ColliderHandle, str] = {}
        self._index_of: dict[rp.ColliderHandle, int] = {}
        for e in scene.elements:
            b = _collider_builder(e)
            if b is None:
                continue
            b = b.collision_groups(rp.InteractionGroups(rp.Group.from_bits(e.layer_bits), rp.Group.ALL))
            h = self.world.add_collider(b.user_data(e.index))
            self.handles[e.name] = h
            self._name_of[h] = e.name
            self._index_of[h] = e.index
        self.update_queries()
        self.query_pipeline = self.world.query_pipeline
        self._all_mask = scene.mask()
        self._shapes: dict[tuple[float, float, float], rp.SharedShape] = {}
        self._filters: dict[tuple[int, object], rp.QueryFilter | None] = {}
        self._options: dict[float, rp.ShapeCastOptions] = {}
        # speed zones, as plain floats: (zone, cx, cz, cos, sin, hx, hz, top)
        self._zones = []
        for z in scene.speed_zones:
            el = scene.element(z.element)
            (part,) = el.parts
            self._zones.append(
                (
                    z,
                    float(part.center[0]),
                    float(part.center[2]),
                    math.cos(part.yaw),
                    math.sin(part.yaw),
                    float(part.half_extents[0]),
                    float(part.half_extents[2]),
                    part.top,
                )
            )

    @classmethod
    def from_scene(cls, scene: SceneDef, gravity=(0.0, -9.81, 0.0)) -> PhysicsWorld:
        return cls(scene, gravity)

    # ---- bookkeeping ---------------------------------------------------------------------
    def update_queries(self) -> None:
        """Bring the query pipeline up to date with the colliders (after adding or moving any)."""
        self.world.update_query_pipeline()

    def mask(self, *layer_names: str) -> int:
        """Bit mask of the named collision layers (no names: all layers)."""
        return self.scene.mask(*layer_names)

    def element_of(self, handle: rp.ColliderHandle) -> str | None:
        """Name of the element a collider belongs to (None for a collider added by others)."""
        return self._name_of.get(handle)

    def query_filter(self, mask: int | None = None, exclude: rp.ColliderHandle | None = None):
        """A (cached) rapier QueryFilter for a layer mask and an optional collider to skip
        (a character's own collider). None when nothing is filtered."""
        key = (mask, exclude)
        try:
            return self._filters[key]
        except KeyError:
            pass
        if mask is None and exclude is None:
            f = None
        else:
            groups = None
            if mask is not None:
                groups = rp.InteractionGroups(rp.Group.ALL, rp.Group.from_bits(int(mask) & 0xFFFFFFFF))
            f = rp.QueryFilter(groups=groups, exclude_collider=exclude)
        if len(self._filters) > _CACHE_LIMIT:
            self._filters.clear()
        self._filters[key] = f
        return f

    def box_shape(self, half_extents) -> rp.SharedShape:
        """The (cached) cuboid SharedShape of these half extents."""
        key = _as3(half_extents)
        s = self._shapes.get(key)
        if s is None:
            if min(key) <= 0.0 or not all(math.isfinite(k) for k in key):
                raise ValueError(f"box half extents must be positive and finite, got {key}")
            if len(self._shapes) > _CACHE_LIMIT:
                self._shapes.clear()
            s = self._shapes[key] = rp.SharedShape.cuboid(*key)
        return s

    def _cast_options(self, max_dist: float) -> rp.ShapeCastOptions:
        o = self._options.get(max_dist)
        if o is None:
            if not (max_dist >= 0.0 and math.isfinite(max_dist)):
                raise ValueError(f"max_dist must be finite and >= 0, got {max_dist}")
            if len(self._options) > _CACHE_LIMIT:
                self._options.clear()
            o = self._options[max_dist] = rp.ShapeCastOptions(max_time_of_impact=max_dist)
        return o

    # ---- queries -------------------------------------------------------------------------
    def ray_cast(
        self, origin, direction, max_dist: float, mask: int | None = None, exclude=None
    ) -> RayHit | None:
        """First hit of a ray within ``max_dist`` (a ray starting inside a solid hits at 0)."""
        ox, oy, oz = origin
        dx, dy, dz = direction
        n2 = dx * dx + dy * dy + dz * dz
        if n2 != 1.0:
            dx, dy, dz = _unit(float(dx), float(dy), float(dz))
        filt = self._filters.get((mask, exclude), _MISSING)
        if filt is _MISSING:
            filt = self.query_filter(mask, exclude)
        hit = self.query_pipeline.cast_ray_and_get_normal(
            rp.Ray((ox, oy, oz), (dx, dy, dz)), max_dist, True, filt
        )
        if hit is None:
            return None
        h, inter = hit
        t = inter.toi
        return RayHit(
            t,
            np.array((ox + dx * t, oy + dy * t, oz + dz * t), np.float32),
            inter.normal.to_ndarray(),
            self._name_of.get(h),
        )

    def box_cast(
        self,
        center,
        half_extents,
        rotation_xyzw,
        direction,
        max_dist: float,
        mask: int | None = None,
        exclude=None,
    ) -> ShapeHit | None:
        """Sweep a box (centre (3,), half extents (3,), xyzw rotation) along ``direction``
        (normalised here) for up to ``max_dist``; the first hit or None. A box that starts
        touching or inside something hits at distance 0 with ``penetrating`` set."""
        dx, dy, dz = direction
        n2 = dx * dx + dy * dy + dz * dz
        if n2 != 1.0:
            dx, dy, dz = _unit(float(dx), float(dy), float(dz))
        cx, cy, cz = center
        qx, qy, qz, qw = rotation_xyzw
        hx, hy, hz = half_extents
        shape = self._shapes.get((hx, hy, hz)) or self.box_shape((hx, hy, hz))
        opts = self._options.get(max_dist) or self._cast_options(float(max_dist))
        filt = self._filters.get((mask, exclude), _MISSING)
        if filt is _MISSING:
            filt = self.query_filter(mask, exclude)
        hit = self.query_pipeline.cast_shape(
            ((cx, cy, cz), (qx, qy, qz, qw)), (dx, dy, dz), shape, opts, filt
        )
        if hit is None:
            return None
        h, sh = hit
        t = sh.time_of_impact
        return ShapeHit(t, sh.witness1.to_ndarray(), sh.normal1.to_ndarray(), self._name_of.get(h), t <= 0.0)

    def box_cast_many(
        self,
        centers: np.ndarray,
        half_extents,
        rotations: np.ndarray,
        directions: np.ndarray,
        max_dist,
        mask: int | None = None,
        exclude=None,
        out: CastResults | None = None,
    ) -> CastResults:
        """Box casts of a batch: centers (N, 3), half_extents (3,) or (N, 3), rotations (N, 4)
        xyzw, directions (N, 3) (normalised here), max_dist scalar or (N,). Writes ``out``
        (or a new CastResults) and returns it."""
        C = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
        N = C.shape[0]
        E = np.broadcast_to(np.asarray(half_extents, dtype=np.float64), (N, 3))
        Q = np.broadcast_to(np.asarray(rotations, dtype=np.float64), (N, 4))
        D = np.broadcast_to(np.asarray(directions, dtype=np.float64), (N, 3))
        M = np.broadcast_to(np.asarray(max_dist, dtype=np.float64), (N,))
        ln = np.linalg.norm(D, axis=1)
        if not np.all(ln > 1e-12):
            raise ValueError("cast directions must be non-zero finite vectors")
        D = D / ln[:, None]
        if out is None:
            out = CastResults(N)
        elif out.n < N:
            raise ValueError(f"CastResults holds {out.n} casts, {N} asked for")
        qp = self.query_pipeline
        filt = self.query_filter(mask, exclude)
        index_of = self._index_of
        dist = [math.inf] * N
        pts = [(math.nan,) * 3] * N
        nrm = [(math.nan,) * 3] * N
        idx = [-1] * N
        pen = [False] * N
        same_shape = E.strides[0] == 0
        shape = self.box_shape(E[0]) if same_shape and N else None
        Cl, Ql, Dl = C.tolist(), Q.tolist(), D.tolist()
        El = None if same_shape else E.tolist()
        same_dist = M.strides[0] == 0
        opts = self._cast_options(float(M[0])) if same_dist and N else None
        Ml = None if same_dist else M.tolist()
        cast = qp.cast_shape
        shapes = [shape] * N if same_shape else [self.box_shape(e) for e in El]
        optss = [opts] * N if same_dist else [self._cast_options(m) for m in Ml]
        for i, (c, q, d, sp, op) in enumerate(zip(Cl, Ql, Dl, shapes, optss)):
            hit = cast((c, q), d, sp, op, filt)
            if hit is not None:
                h, sh = hit
                t = dist[i] = sh.time_of_impact
                pts[i] = sh.witness1.to_tuple()
                nrm[i] = sh.normal1.to_tuple()
                idx[i] = index_of.get(h, -1)
                pen[i] = t <= 0.0
        out.distance[:N] = dist
        out.point[:N] = pts
        out.normal[:N] = nrm
        out.element[:N] = idx
        out.penetrating[:N] = pen
        out.hit[:N] = out.distance[:N] < math.inf
        return out

    def ground_height(self, x: float, z: float, top: float = 50.0, mask: int | None = None) -> float | None:
        """Height of the collision geometry under (x, z): a ray down from y = ``top``
        (None when nothing is below within 1000 m)."""
        filt = self._filters.get((mask, None), _MISSING)
        if filt is _MISSING:
            filt = self.query_filter(mask)
        # cast_ray_and_get_normal, not cast_ray: in rapier3d 0.36 the latter lets rays through
        # a compound exactly where two of its boxes meet (between two stairs steps)
        hit = self.query_pipeline.cast_ray_and_get_normal(
            rp.Ray((x, top, z), _DOWN), top + 1000.0, True, filt
        )
        return None if hit is None else top - hit[1].toi

    def speed_zone_at(self, position, above: float = 0.3, below: float = 0.05) -> SpeedZone | None:
        """The speed zone whose walkable top holds ``position`` (feet, world): inside the top
        face's footprint and from ``below`` under to ``above`` over its height."""
        x, y, z = _as3(position)
        for zone, cx, cz, c, s, hx, hz, top in self._zones:
            if not (top - below <= y <= top + above):
                continue
            dx, dz = x - cx, z - cz
            lx = c * dx - s * dz
            lz = s * dx + c * dz
            if abs(lx) <= hx and abs(lz) <= hz:
                return zone
        return None
