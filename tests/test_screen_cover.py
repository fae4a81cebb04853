"""The sky is skipped only where one face of the static scene covers the whole view
(``render/screen_cover.py``): the geometry of the test (the pixels of frames drawn with and
without the sky are checked in test_render_pixels.py)."""

from __future__ import annotations

import numpy as np
import pytest
from render_meshes import ground

from anima_app.render.camera import CameraView
from anima_app.render.screen_cover import ScreenCovers, cover_polygons

W, H = 320, 180


def _covers(mesh) -> ScreenCovers:
    return ScreenCovers(cover_polygons(mesh.positions, mesh.indices))


def _cam(eye, target, far=300.0, fov=60.0):
    return CameraView.look(np.asarray(eye, float), np.asarray(target, float), fov_y_deg=fov, aspect=W / H,
                           near=0.1, far=far)


def _covered(covers, cam, two_sided=False) -> bool:
    return covers.covers_view(np.linalg.inv(cam.view_proj), cam.eye, two_sided)


def test_a_flat_shaded_ground_quad_is_one_candidate_facing_up():
    g = ground(40, (0.5, 0.5, 0.5))
    polys = cover_polygons(g.positions, g.indices)
    quad = polys[0]
    assert len({tuple(v) for v in quad}) == 4, "the two triangles make one quad"
    n = np.cross(quad[1] - quad[0], quad[2] - quad[0])
    assert n[1] > 0 and abs(n[0]) < 1e-9 and abs(n[2]) < 1e-9, "counter-clockwise seen from above"
    assert np.ptp(quad[:, 0]) == pytest.approx(40.0) and np.ptp(quad[:, 2]) == pytest.approx(40.0)


def test_which_views_a_ground_covers():
    c = _covers(ground(40, (0.5, 0.5, 0.5)))
    assert _covered(c, _cam([0, 10, 4], [0, 0, 0]))                   # looking down at it
    assert not _covered(c, _cam([0, 1.7, 5], [0, 1.5, 0]))            # the horizon shows
    assert not _covered(c, _cam([0, 10, 38], [0, 0, 50]))             # past its edge
    assert not _covered(c, _cam([0, 10, 4], [0, 0, 0], far=5.0))      # beyond the far plane
    under = _cam([0, -3, 1], [0, 0, 0])                                # from below, looking up
    assert not _covered(c, under), "its back face is culled: it hides nothing"
    assert _covered(c, under, two_sided=True)


def test_a_non_convex_pair_is_not_a_quad_and_one_big_triangle_is_a_candidate():
    from anima_app.geometry import flat_shaded

    # a dart: two coplanar triangles sharing an edge whose union is not convex
    v = np.array([[0, 0, 0], [10, 0, -1], [0, 0, -10], [1, 0, -1]], float)
    dart = flat_shaded("dart", v, np.array([[0, 1, 3], [0, 3, 2]])[:, ::-1], (1, 1, 1))
    polys = cover_polygons(dart.positions, dart.indices)
    assert all(np.allclose(p[2], p[3]) for p in polys), "only triangles: the union is not convex"
    big = flat_shaded("tri", np.array([[-100, 0, 100], [100, 0, 100], [0, 0, -100]], float),
                      np.array([[0, 1, 2]]), (1, 1, 1))
    c = _covers(big)
    assert np.dot(np.cross(c.polys[0][1] - c.polys[0][0], c.polys[0][2] - c.polys[0][0]), [0, 1, 0]) > 0
    assert _covered(c, _cam([0, 10, 4], [0, 0, 0]))
    assert not _covered(c, _cam([0, 10, 4], [60, 0, 90]))             # a corner ray misses it
