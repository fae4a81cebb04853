"""The foot IK's lean path to rapier: box casts and ray casts with everything prebuilt.

A rapier shape cast from Python costs about 5 us here, and most of it is the binding's fixed
cost (a cast that misses everything in the air costs 3.7 us); the general
``PhysicsWorld.box_cast`` wrapper adds 3-4 us more on top (checks, caches by key, result
objects). ``FootCaster`` calls ``QueryPipeline.cast_shape`` / ``cast_ray_and_get_normal``
directly with prebuilt shapes, options and filters, from plain tuples, and writes plain
lists: ``box_rows`` casts only the rows asked for (the others are misses without a call) and
makes the overlap retry in the same loop, one array out per call. The biggest saving is not
casting at all: see ``castReuse`` in foot_ik.py.
"""

from __future__ import annotations

import math

import numpy as np
import rapier3d as rp

_DOWN = (0.0, -1.0, 0.0)
_NAN3 = (math.nan, math.nan, math.nan)
_MISS = (math.inf, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, -1.0)
_FEW_ROWS = 16  # from this many rows box_rows converts only the rows it casts


class FootCaster:
    """Casts against one physics world. ``shape(half_extents)`` and ``options(max_dist)``
    are cached; ``filter(mask)`` comes from the world's cache."""

    def __init__(self, world):
        self.world = world
        self.qp = world.query_pipeline
        self._shapes: dict[tuple, rp.SharedShape] = {}
        self._opts: dict[float, rp.ShapeCastOptions] = {}
        self.casts = 0  # shape and ray casts made (a counter for the benchmark)
        self._miss_rows: dict[int, np.ndarray] = {}

    def shape(self, half_extents) -> rp.SharedShape:
        key = tuple(float(x) for x in half_extents)
        s = self._shapes.get(key)
        if s is None:
            s = self._shapes[key] = rp.SharedShape.cuboid(*key)
        return s

    def options(self, max_dist: float) -> rp.ShapeCastOptions:
        key = float(max_dist)
        o = self._opts.get(key)
        if o is None:
            o = self._opts[key] = rp.ShapeCastOptions(max_time_of_impact=key)
        return o

    def filter(self, mask: int | None):
        return self.world.query_filter(mask)

    def box_rows(self, centers: np.ndarray, rotations: np.ndarray, shapes: list, options: list, filters: list,
                 idx=None, retry=None):
        """Downward box casts for the rows ``idx`` (a list or an index array; None: all K) of centers (K, 3) and
        rotations (K, 4); the others are misses, not cast. ``retry`` (K options, K lifts) casts
        a row that starts inside something (time of impact <= 0) again from its lift lower
        with the retry options; its time of impact is then counted from the first origin
        (inf where it is still inside). Returns (K, 8): toi (inf = miss), witness, normal,
        collider (the world's element index, -1 for a miss), NaN where missed."""
        K = len(shapes)
        if idx is not None and K > _FEW_ROWS:  # many rows, some asked for
            # (only the rows cast are made Python lists: tolist costs ~20 ns a float)
            if isinstance(idx, np.ndarray):  # (an index array: take, no list -> array conversion)
                ia, rows = idx, idx.tolist()
            else:
                ia, rows = np.asarray(idx, dtype=np.intp), idx
            cl, ql = centers.take(ia, axis=0).tolist(), rotations.take(ia, axis=0).tolist()
            got = np.array(self._cast_rows(rows, cl, ql, shapes, options, filters, retry, None),
                           dtype=np.float64).reshape(-1, 8)
            out = self._misses(K)  # the rows not asked for are misses
            if len(rows):
                out[ia] = got
            return out
        cl, ql = centers.tolist(), rotations.tolist()
        if idx is None:
            rows = range(K)
        else:
            rows = idx.tolist() if isinstance(idx, np.ndarray) else idx
            cl, ql = [cl[i] for i in rows], [ql[i] for i in rows]
        # (few rows: the misses between the rows cast are written in the same flat list)
        flat = self._cast_rows(rows, cl, ql, shapes, options, filters, retry, K)
        return np.array(flat, dtype=np.float64).reshape(K, 8)

    def _cast_rows(self, rows, cl, ql, shapes, options, filters, retry, K) -> list:
        """The downward box casts of ``rows`` (centers ``cl`` and rotations ``ql`` as lists, one
        per row cast), as one flat list of 8 floats a row (np.array of a flat list: half the
        cost of rows). ``K``: also the misses of the rows not cast, up to K rows in all (rows
        ascending); None: only the rows cast."""
        cast = self.qp.cast_shape
        index_of = self.world._index_of
        flat = []
        n = 0
        j = 0  # the next row to write (K given)
        for i, c, q in zip(rows, cl, ql):
            if K is not None:
                if i > j:
                    flat += _MISS * (i - j)
                j = i + 1
            h = cast((c, q), _DOWN, shapes[i], options[i], filters[i])
            n += 1
            if h is None:
                flat += _MISS
                continue
            hit = h[1]
            t = hit.time_of_impact
            if t <= 0.0 and retry is not None:
                lift = retry[1][i]
                x, y, z = c
                h = cast(((x, y - lift, z), q), _DOWN, shapes[i], retry[0][i], filters[i])
                n += 1
                if h is None:
                    flat += _MISS
                    continue
                hit = h[1]
                t = hit.time_of_impact
                t = (math.inf if t <= 0.0 else t) + lift
            flat.append(t)
            flat += hit.witness1.to_tuple()
            flat += hit.normal1.to_tuple()
            flat.append(index_of.get(h[0], -2))
        if K is not None and K > j:
            flat += _MISS * (K - j)
        self.casts += n
        return flat

    def _misses(self, K: int) -> np.ndarray:
        """A fresh (K, 8) array of misses (copied from a cached one)."""
        m = self._miss_rows.get(K)
        if m is None:
            m = self._miss_rows[K] = np.array(_MISS * K, dtype=np.float64).reshape(K, 8)
        return m.copy()

    def down_tois(self, origins: np.ndarray, max_dists, filters: list) -> np.ndarray:
        """Solid rays straight down: time of impact (K,), inf where missed (no normals)."""
        cast = self.qp.cast_ray
        Ray = rp.Ray
        toi = []
        for o, m, f in zip(origins.tolist(), list(max_dists), filters):
            hit = cast(Ray(o, _DOWN), m, True, f)
            toi.append(math.inf if hit is None else hit[1])
        self.casts += len(toi)
        return np.array(toi, dtype=np.float64)

    def rays(self, origins: np.ndarray, directions: np.ndarray, max_dists, filters: list):
        """Ray casts (solid). Returns (toi (K,), normal (K, 3)); inf / NaN where missed."""
        K = len(filters)
        toi = [math.inf] * K
        nrm = [_NAN3] * K
        if K:
            cast = self.qp.cast_ray_and_get_normal
            Ray = rp.Ray
            for i, (o, d, m, f) in enumerate(zip(origins.tolist(), directions.tolist(), list(max_dists), filters)):
                hit = cast(Ray(o, d), m, True, f)
                if hit is not None:
                    inter = hit[1]
                    toi[i] = inter.toi
                    nrm[i] = inter.normal.to_tuple()
            self.casts += K
        return np.array(toi), np.array(nrm, dtype=np.float64).reshape(K, 3)
