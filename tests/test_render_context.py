"""Render targets and camera maths: readback orientation, MSAA, resizing, 0x0 safety."""

from __future__ import annotations

import math

import numpy as np
import pytest
from render_meshes import box, ground

from anima_app.errors import AnimaError
from anima_app.render.camera import CameraView, look_at, perspective
from anima_app.render.context import OffscreenTarget, check_size
from anima_app.render.frame import Environment, FrameView
from anima_app.render.renderer import Renderer
from anima_app.render.shadow import slice_bounding_sphere


def test_read_rgb_is_top_row_first(gl):
    t = OffscreenTarget(gl, (8, 6), samples=0)
    assert t.use()
    gl.clear(0.0, 0.0, 1.0, 1.0)
    gl.scissor = (0, 3, 8, 3)  # GL's y is up: this is the top half
    gl.clear(1.0, 0.0, 0.0, 1.0)
    gl.scissor = None
    img = t.read_rgb()
    assert img.shape == (6, 8, 3) and img.dtype == np.uint8
    assert (img[:3] == [255, 0, 0]).all() and (img[3:] == [0, 0, 255]).all()
    t.release()


def test_msaa_target_resolves_and_clamps_samples(gl):
    t = OffscreenTarget(gl, (16, 16), samples=64)
    assert t.samples == min(64, gl.max_samples)
    t.use()
    gl.clear(0.0, 1.0, 0.0, 1.0)
    assert (t.read_rgb() == [0, 255, 0]).all()
    t.release()


def test_resize_and_zero_size_are_safe(gl):
    r = Renderer(gl)
    static = r.upload_static([ground(10), box("b", (0, 0, 0), (1, 1, 1), (0.8, 0.2, 0.2))])
    t = OffscreenTarget(gl, (64, 36), samples=4)
    view = FrameView(CameraView.look((4, 3, 4), (0, 0.5, 0), aspect=t.aspect), Environment(), static)
    assert r.draw(view, t).drawn
    t.resize((0, 0))
    assert t.empty and not t.use()
    stats = r.draw(view, t)
    assert not stats.drawn
    assert t.read_rgb().shape == (0, 0, 3)
    t.resize((0, 20))
    assert not r.draw(view, t).drawn
    t.resize((48, 30))
    assert r.draw(view, t).drawn
    img = t.read_rgb()
    assert img.shape == (30, 48, 3) and img.std() > 5  # a real picture again, not black
    t.release()
    static.release()
    r.release()


@pytest.mark.parametrize("bad", [(-1, 10), (10, 100000), ("a", 3), (1, 2, 3)])
def test_check_size_rejects_bad_sizes(bad):
    with pytest.raises(AnimaError):
        check_size(bad)


def test_look_at_and_projection_put_the_target_in_the_centre():
    cam = CameraView.look((3.0, 2.0, 5.0), (0.0, 1.0, 0.0), fov_y_deg=50, aspect=2.0, near=0.1, far=100)
    xy, depth = cam.project([[0.0, 1.0, 0.0], [0.0, 1.5, 0.0]], (200, 100))
    assert np.allclose(xy[0], [100, 50], atol=1e-6)
    assert xy[1][1] < 50  # higher in the world is higher in the image (smaller row)
    assert depth[0] == pytest.approx(math.dist((3, 2, 5), (0, 1, 0)))
    v = look_at((0, 10, 0), (0, 0, 0))  # straight down: still a rotation
    assert np.allclose(v[:3, :3] @ v[:3, :3].T, np.eye(3), atol=1e-12)
    p = perspective(90, 1.0, 1.0, 10.0)
    ndc = p @ np.array([0, 0, -1.0, 1]); assert ndc[2] / ndc[3] == pytest.approx(-1)  # noqa: E702
    ndc = p @ np.array([0, 0, -10.0, 1]); assert ndc[2] / ndc[3] == pytest.approx(1)  # noqa: E702


def test_eye_equal_to_target_is_an_error():
    with pytest.raises(AnimaError):
        look_at((1, 2, 3), (1, 2, 3))


def test_frustum_slice_sphere_contains_the_slice_and_does_not_depend_on_direction():
    radii = []
    for target in [(0, 0, -1), (1, 0.3, 0), (0, -1, 0.01)]:
        cam = CameraView.look((0, 1, 0), np.add((0, 1, 0), target), fov_y_deg=60, aspect=16 / 9, near=0.05, far=50)
        c, r = slice_bounding_sphere(cam, 0.05, 8.0)
        corners = cam.frustum_corners(0.05, 8.0)
        assert np.all(np.linalg.norm(corners - c, axis=1) <= r + 1e-9)
        radii.append(r)
    assert np.ptp(radii) < 1e-9
