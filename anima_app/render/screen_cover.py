"""Whether one face of the static scene covers the whole view, so that the sky (drawn
last, where no geometry is) has no pixel to draw.

On llvmpipe the sky's full-screen triangle costs its depth tests even where every pixel
fails them: about 2-3 ms of rasteriser time at 1280x720 (the crowd bench's downward view,
the foot view). A view is covered by a convex planar polygon when the rays through the
four corners of the screen all meet it between the near and the far plane: the polygon
clipped to the view volume is convex, so its image is a convex region of the screen that
holds the four corners, hence the whole screen. The test is exact, not a guess (there is
no margin to tune): a view it calls covered draws the same pixels with or without the sky.

The candidates are found once per static upload (``cover_polygons``): the largest
triangles and the convex quads made of two coplanar triangles sharing an edge (a ground
plane, a platform's top), at most ``MAX_COVERS`` of them.
"""

from __future__ import annotations

import numpy as np

from ..geometry import weld_ids

MAX_COVERS = 8
_COPLANAR = 1e-6   # 1 - cos of the angle between two faces' normals, and the plane offset (relative)
_FAR_MARGIN = 0.99   # a hit no deeper than this fraction of the near-to-far segment (depth < 1)


def cover_polygons(positions: np.ndarray, indices: np.ndarray, max_count: int = MAX_COVERS) -> np.ndarray:
    """(K, 4, 3) float64 convex planar polygons of a triangle mesh, counter-clockwise seen
    from their front (the mesh's winding), largest first: quads of two coplanar triangles
    sharing an edge, and the triangles in no such quad (their last vertex repeated).
    K <= ``max_count``."""
    p = np.asarray(positions, np.float64).reshape(-1, 3)
    tri = np.asarray(indices, np.int64).reshape(-1, 3)
    if not tri.size:
        return np.zeros((0, 4, 3))
    # flat-shaded meshes repeat a vertex per face: edges are matched by position
    wtri = weld_ids(p)[tri]
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    cr = np.cross(b - a, c - a)
    area2 = np.linalg.norm(cr, axis=1)
    ok = area2 > 0.0
    n = np.zeros_like(cr)
    n[ok] = cr[ok] / area2[ok, None]
    single = ok.copy()   # the triangles not in a quad below
    polys, areas = [], []
    # quads: each directed edge (u, v) of triangle t meets the edge (v, u) of its neighbour
    T = tri.shape[0]
    u = tri.reshape(-1)
    v = np.roll(tri, -1, axis=1).reshape(-1)
    opp = np.roll(tri, -2, axis=1).reshape(-1)   # the vertex opposite each edge
    wu, wv = wtri.reshape(-1), np.roll(wtri, -1, axis=1).reshape(-1)
    owner = np.repeat(np.arange(T), 3)
    vmax = int(wtri.max()) + 1
    key = wu * vmax + wv
    rkey = wv * vmax + wu
    order = np.argsort(key, kind="stable")
    pos = np.searchsorted(key[order], rkey)
    pos = np.minimum(pos, key.size - 1)
    match = key[order][pos] == rkey
    e1 = np.nonzero(match)[0]
    e2 = order[pos[match]]
    keep = owner[e1] < owner[e2]   # each pair once
    e1, e2 = e1[keep], e2[keep]
    t1, t2 = owner[e1], owner[e2]
    good = ok[t1] & ok[t2] & (np.einsum("ij,ij->i", n[t1], n[t2]) >= 1.0 - _COPLANAR)
    e1, e2, t1, t2 = e1[good], e2[good], t1[good], t2[good]
    if e1.size:
        # triangle t1 = (u, v, w) with its edge (u, v); t2 adds the vertex s across it: the
        # quad w, u, s, v goes around in t1's winding
        w, uu, s, vv = p[opp[e1]], p[u[e1]], p[opp[e2]], p[v[e1]]
        quad = np.stack((w, uu, s, vv), axis=1)
        plane = np.einsum("ij,ij->i", n[t1], uu)
        scale = np.maximum(np.abs(quad).max(axis=(1, 2)), 1.0)
        flat = np.abs(np.einsum("ij,ij->i", n[t1], s) - plane) <= _COPLANAR * scale
        edges = np.roll(quad, -1, axis=1) - quad
        turn = np.einsum("kij,kj->ki", np.cross(edges, np.roll(edges, -1, axis=1)), n[t1])
        convex = flat & (turn > 0.0).all(axis=1)
        polys.append(quad[convex])
        areas.append(0.5 * (area2[t1] + area2[t2])[convex])
        single[t1[convex]] = False
        single[t2[convex]] = False
    polys.append(np.stack((a, b, c, c), axis=1)[single])
    areas.append(0.5 * area2[single])
    polys_all = np.concatenate(polys)
    areas_all = np.concatenate(areas)
    top = np.argsort(-areas_all, kind="stable")[:max_count]
    return polys_all[top]


_CORNERS_NDC = np.array([[x, y, z, 1.0] for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1)) for z in (-1.0, 1.0)])


class ScreenCovers:
    """The candidate polygons of a static scene with what the per-frame test needs of them
    made once: normals, plane offsets, edges."""

    def __init__(self, polys: np.ndarray):
        self.polys = np.asarray(polys, np.float64).reshape(-1, 4, 3)
        p = self.polys
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        self.normals = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        self.offsets = np.einsum("kj,kj->k", self.normals, p[:, 0])
        self.edges = np.roll(p, -1, axis=1) - p                              # (K, 4, 3)
        self.real_edge = np.linalg.norm(self.edges, axis=2) > 0.0            # (a triangle's repeated vertex)
        # side of x from edge i: dot(cross(edge_i, x - p_i), n) = dot(x, cross(n, edge_i)) - c_i
        self.edge_normals = np.cross(self.normals[:, None, :], self.edges)   # (K, 4, 3)
        self.edge_offsets = np.einsum("kvj,kvj->kv", self.edge_normals, p)

    def __len__(self) -> int:
        return self.polys.shape[0]

    def covers_view(self, inv_view_proj: np.ndarray, eye, two_sided: bool) -> bool:
        """True when one polygon covers the whole view of the camera with ``inv_view_proj``
        at ``eye``: the rays through the screen's four corners meet it between the near and
        the far plane. A polygon seen from behind counts only when ``two_sided`` (back faces
        drawn)."""
        if not len(self):
            return False
        h = _CORNERS_NDC @ np.asarray(inv_view_proj, np.float64).T
        if (np.abs(h[:, 3]) < 1e-12).any():
            return False
        pts = (h[:, :3] / h[:, 3:]).reshape(4, 2, 3)
        near = pts[:, 0]
        seg = pts[:, 1] - near                        # (4, 3): each corner ray, near to far
        n = self.normals
        usable = two_sided | (n @ np.asarray(eye, np.float64) > self.offsets)
        if not usable.any():
            return False
        denom = seg @ n.T                             # (4, K)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (self.offsets[None] - near @ n.T) / denom
        hit = np.isfinite(t) & (t > 0.0) & (t <= _FAR_MARGIN)
        x = near[:, None] + np.where(hit, t, 0.0)[..., None] * seg[:, None]        # (4, K, 3)
        side = np.einsum("ckj,kvj->ckv", x, self.edge_normals) - self.edge_offsets[None]
        inside = ((side > 0.0) | ~self.real_edge[None]).all(axis=2)                 # (4, K)
        return bool((usable & (hit & inside).all(axis=0)).any())
