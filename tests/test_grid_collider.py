"""The trimesh collider of a height grid (``grid_collider_mesh``): level rectangles of cells
merged into two triangles each, the surface unchanged (checked against the render mesh's
own triangles, and through rapier against a collider of the unmerged triangles)."""

from __future__ import annotations

import math

import numpy as np
import rapier3d as rp

from anima_app.physics.world import grid_collider_mesh
from anima_app.scene.layout import HeightfieldPart, cosine_bumps


def _areas(v, f):
    t = v[f]
    return np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])


def _part(heights, yaw=0.0, center=(2.0, 0.5, -1.0), size=(4.0, 3.0)):
    return HeightfieldPart(np.array(center), yaw, np.array(size), np.asarray(heights, dtype=np.float64))


def _bumpy(nx=24, nz=18):
    lx = (np.arange(nx + 1) / nx - 0.5) * 4.0
    lz = (np.arange(nz + 1) / nz - 0.5) * 3.0
    gx, gz = np.meshgrid(lx, lz)
    h = cosine_bumps(gx, gz, [(-0.8, 0.2, 0.7, 0.12), (1.0, -0.4, 0.5, 0.08)])
    h[:3, :5] = 0.25  # a raised level shelf (a step at its edge: merged only where level)
    return h


def _rays(part, v, f, pts):
    w = rp.PhysicsWorld(gravity=(0.0, -9.81, 0.0))
    w.add_collider(rp.Collider.trimesh(np.ascontiguousarray(v), np.ascontiguousarray(f, dtype=np.uint32)))
    w.update_query_pipeline()
    out = []
    for x, z in pts:
        hit = w.query_pipeline.cast_ray_and_get_normal(rp.Ray((x, 5.0, z), (0.0, -1.0, 0.0)), 10.0, True, None)
        assert hit is not None, (x, z)
        out.append(5.0 - hit[1].toi)
    return np.array(out)


def test_level_cells_are_merged_and_the_surface_is_the_same():
    for yaw in (0.0, 0.6):
        part = _part(_bumpy(), yaw=yaw)
        v0, f0 = part.mesh()
        v, f = grid_collider_mesh(part)
        assert np.array_equal(v, v0)                       # the same vertices
        assert f.shape[0] < f0.shape[0]                    # fewer triangles
        a0, a = _areas(v0, f0), _areas(v, f)
        assert np.all(a[:, 1] > 0.0)                       # all wound upward
        assert math.isclose(0.5 * np.linalg.norm(a, axis=1).sum(), 0.5 * np.linalg.norm(a0, axis=1).sum(),
                            rel_tol=1e-12)                 # the same area, no overlap nor gap
        # every point of the patch: the same height as the render triangles (rapier, f32)
        rng = np.random.default_rng(7)
        lx, lz = rng.uniform(-1.99, 1.99, 600), rng.uniform(-1.49, 1.49, 600)
        c, s = math.cos(yaw), math.sin(yaw)
        pts = np.column_stack((part.center[0] + c * lx + s * lz, part.center[2] - s * lx + c * lz))
        # and grid vertices and lines, where merged triangles meet unmerged ones
        pts = np.vstack((pts, v0[::5][:, [0, 2]] * 0.999999 + 0.000001 * part.center[[0, 2]]))
        h0, h = _rays(part, v0, f0, pts), _rays(part, v, f, pts)
        assert np.max(np.abs(h - h0)) < 1e-5
        assert np.max(np.abs(h - part.surface_height(pts[:, 0], pts[:, 1]))) < 1e-5


def test_a_grid_without_level_cells_is_unchanged():
    h = np.add.outer(np.arange(5.0), np.arange(7.0)) ** 2 * 0.01
    part = _part(h)
    v0, f0 = part.mesh()
    v, f = grid_collider_mesh(part)
    assert np.array_equal(v, v0) and np.array_equal(f, f0)


def test_a_flat_grid_is_two_triangles():
    part = _part(np.zeros((9, 13)))
    v, f = grid_collider_mesh(part)
    assert f.shape == (2, 3)
    corners = v[f].reshape(-1, 3)
    assert np.allclose(corners.min(0), (0.0, 0.5, -2.5)) and np.allclose(corners.max(0), (4.0, 0.5, 0.5))
