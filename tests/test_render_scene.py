"""Screenshots of scenes/test_scene.json: golden images of every camera preset, and pixel
checks that do not depend on the golden files (each preset shows its elements, the
platform colours sit where the camera puts them, the stairs' shadow darkens the ground).

Regenerate the golden images with ``pytest tests/test_render_scene.py --regen-golden``
(after checking the new ones by eye); a failure writes the actual and diff images to
tests/_artifacts/.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from screenshot_compare import compare_golden

from anima_app.physics.world import PhysicsWorld
from anima_app.render.offscreen import HeadlessRenderer
from anima_app.render.quality import QUALITIES
from anima_app.render.scene_render import CameraSpec, SceneRender
from anima_app.scene import build_render_meshes, load_scene

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "scenes" / "test_scene.json"
SIZE = (320, 180)
PRESETS = sorted(load_scene(SCENE).cameras)


@pytest.fixture(scope="module")
def scene_def():
    return load_scene(SCENE)


@pytest.fixture(scope="module")
def headless(gl_ctx):
    hr = HeadlessRenderer(SIZE, samples=4, ctx=gl_ctx)
    yield hr
    hr.release()


@pytest.fixture(scope="module")
def scene(headless, scene_def):
    sr = SceneRender.upload(headless.renderer, scene_def)
    yield sr
    sr.static.release()


def shoot(headless, scene, name):
    cam = scene.camera(scene.preset(name), headless.target.aspect)
    return cam, headless.render(scene.frame_view(cam))


@pytest.mark.parametrize("view", PRESETS)
def test_preset_matches_golden(headless, scene, view, regen_golden):
    _, img = shoot(headless, scene, view)
    compare_golden(f"scene_{view}", img, regen_golden)


@pytest.mark.parametrize("view", PRESETS)
def test_preset_shows_each_element_it_frames(headless, scene, scene_def, view):
    """Render the preset with and without each element it names: the element must change
    a visible patch of the image (it is in view and not hidden behind something else)."""
    preset = scene_def.cameras[view]
    names, least = preset.frames, 0.002
    if not names:   # a preset naming nothing (the overview) must show every element a little
        names, least = tuple(e.name for e in scene_def.elements if e.name != "ground"), 4 / (SIZE[0] * SIZE[1])
    cam, full = shoot(headless, scene, view)
    meshes = build_render_meshes(scene_def)
    r = headless.renderer
    for name in names:
        without = r.upload_static([m for m in meshes if m.name != name])
        img = headless.render(scene.frame_view(cam, static=without))
        without.release()
        changed = np.abs(full.astype(int) - img.astype(int)).max(axis=-1) > 12
        assert changed.mean() >= least, f"{name} is not visible in the {view!r} preset ({changed.mean():.3%})"


def _hue(rgb) -> float:
    r, g, b = np.asarray(rgb, float) / 255
    mx, mn = max(r, g, b), min(r, g, b)
    if mx - mn < 1e-6:
        return -1.0
    if mx == r:
        h = ((g - b) / (mx - mn)) % 6
    elif mx == g:
        h = (b - r) / (mx - mn) + 2
    else:
        h = (r - g) / (mx - mn) + 4
    return 60.0 * h


def test_platform_colours_appear_where_the_camera_puts_them(headless, scene, scene_def):
    cam, img = shoot(headless, scene, "platforms")
    want = {"platform_red": (345, 15), "platform_yellow": (40, 60), "platform_green": (100, 150)}
    for name, (h0, h1) in want.items():
        lo, hi = scene_def.element(name).bounds
        top = np.array([(lo[0] + hi[0]) / 2, hi[1], (lo[2] + hi[2]) / 2])
        (x, y), = cam.project([top], SIZE)[0]
        assert 0 <= x < SIZE[0] and 0 <= y < SIZE[1], f"{name} is outside the platforms view"
        px = img[int(y) - 1:int(y) + 2, int(x) - 1:int(x) + 2].reshape(-1, 3).mean(axis=0)
        h = _hue(px)
        ok = (h >= h0 or h <= h1) if h0 > h1 else (h0 <= h <= h1)
        sat = (px.max() - px.min()) / max(px.max(), 1)
        assert ok and sat > 0.35, f"{name}: pixel {px.round()} (hue {h:.0f}) is not the platform's colour"


def test_shadow_darkens_the_ground_beside_the_stairs(headless, scene, scene_def):
    """Ground points around the straight staircase: those whose ray to the sun hits the
    stairs must be clearly darker than those it does not. The camera looks at the side the
    shadow falls on (wherever the scene file puts the sun)."""
    _check_stairs_shadow(headless, scene, scene_def)


@pytest.mark.parametrize("name", sorted(QUALITIES))
def test_every_quality_preset_draws_the_stairs_shadow(gl_ctx, scene_def, name):
    """The cheaper presets (fewer MSAA samples, fewer PCF taps, smaller maps) still shadow."""
    q = QUALITIES[name]
    with HeadlessRenderer(SIZE, q.samples, q.settings, ctx=gl_ctx) as hr:
        assert hr.renderer.settings.pcf_taps == q.settings.pcf_taps
        sr = SceneRender.upload(hr.renderer, scene_def)
        try:
            _check_stairs_shadow(hr, sr, scene_def)
        finally:
            sr.static.release()


def _check_stairs_shadow(headless, scene, scene_def):
    world = PhysicsWorld.from_scene(scene_def)
    to_sun = -np.asarray(scene_def.environment.sun.direction, float)
    lo, hi = scene_def.element("stairs_straight").bounds
    centre = (lo + hi) / 2
    away = -to_sun[[0, 2]] / np.linalg.norm(to_sun[[0, 2]])          # where shadows fall
    eye = centre + np.array([away[0], 0.0, away[1]]) * 7.0 + [0.0, 4.0, 0.0]
    look = centre + np.array([away[0], 0.0, away[1]]) * 1.0
    look[1] = 0.0
    cam = scene.camera(CameraSpec(eye, look, 60.0), headless.target.aspect)
    img = headless.render(scene.frame_view(cam))
    shadow, lit = [], []
    for x in np.linspace(lo[0] - 1.5, hi[0] + 1.5, 40):
        for z in np.linspace(lo[2] - 1.5, hi[2] + 1.5, 40):
            if lo[0] - 0.05 < x < hi[0] + 0.05 and lo[2] - 0.05 < z < hi[2] + 0.05:
                continue   # on the stairs, not beside them
            p = np.array([x, 0.0, z])
            xy, depth = cam.project([p], SIZE)
            px = xy[0]
            if not (2 <= px[0] < SIZE[0] - 2 and 2 <= px[1] < SIZE[1] - 2) or depth[0] <= 0:
                continue
            to_eye = cam.eye - p
            dist = float(np.linalg.norm(to_eye))
            if world.ray_cast(p + [0, 1e-3, 0], to_eye / dist, dist - 0.05) is not None:
                continue   # hidden from the camera
            hit = world.ray_cast(p + [0, 1e-3, 0], to_sun, 20.0)
            # keep away from the shadow's edge, where the filter blends (a few cm)
            near_edge = any(
                (world.ray_cast(p + [dx, 1e-3, dz], to_sun, 20.0) is None) != (hit is None)
                for dx, dz in ((0.15, 0), (-0.15, 0), (0, 0.15), (0, -0.15))
            )
            if near_edge:
                continue
            luma = float(img[int(px[1]), int(px[0])] @ [0.2126, 0.7152, 0.0722])
            if hit is not None and hit.element == "stairs_straight":
                shadow.append(luma)
            elif hit is None:
                lit.append(luma)
    assert len(shadow) >= 10 and len(lit) >= 10, (len(shadow), len(lit))
    assert np.percentile(shadow, 95) < 0.75 * np.percentile(lit, 5), (
        f"shadowed ground {np.median(shadow):.0f} vs lit {np.median(lit):.0f}")


def test_sky_is_blue_above_and_pale_at_the_horizon(headless, scene, scene_def):
    _, img = shoot(headless, scene, "ramps")
    top = img[:8].reshape(-1, 3).mean(axis=0)
    assert top[2] > top[0] + 10, f"the sky at the top of the ramps view is not blue: {top}"
    horizon = np.asarray(scene_def.environment.fog.color) * 255
    rows = img[:, :, :].mean(axis=1)
    assert np.abs(rows - horizon).sum(axis=1).min() < 25, "no row near the horizon has the fog colour"


def test_fog_pulls_the_far_ground_to_the_fog_colour(headless, scene, scene_def):
    """In the overview the bottom rows show ground nearer than fog.start, the top rows ground
    well beyond it: the top must be much closer to the fog colour."""
    cam, img = shoot(headless, scene, "overview")
    fog = scene_def.environment.fog
    inv = np.linalg.inv(cam.view_proj)

    def ground_distance(row):
        ndc_y = 1.0 - 2.0 * (row + 0.5) / SIZE[1]
        far = inv @ [0.0, ndc_y, 1.0, 1.0]
        d = far[:3] / far[3] - cam.eye
        d /= np.linalg.norm(d)
        return -cam.eye[1] / d[1]   # the ground is at y = 0

    near_row, far_row = SIZE[1] - 3, 2
    assert ground_distance(near_row) < fog.start < fog.start + 20 < ground_distance(far_row)
    colour = np.asarray(fog.color) * 255
    near = img[near_row, SIZE[0] // 3].astype(float)
    far = img[far_row, SIZE[0] // 3].astype(float)
    assert np.abs(far - colour).sum() < 0.5 * np.abs(near - colour).sum()


@pytest.mark.parametrize("view", ["stairs", "uneven", "overview"])
def test_static_parts_out_of_view_are_not_drawn_and_the_image_is_the_same(headless, scene, view):
    """The lit pass draws only the static parts whose box is in the view (the uneven patch
    in chunks): looking at the stairs it leaves the patch out; looking at the patch it draws
    only some chunks of it; from the overview, everything. The image equals drawing all."""
    r = headless.renderer
    st = scene.static
    assert len(st.part_first) > 25, "the uneven patch should be split into chunks"
    assert np.array_equal(np.sort(st.part_first), st.part_first)
    assert np.array_equal(st.part_first[1:], st.part_first[:-1] + st.part_count[:-1])   # contiguous parts
    assert int(st.part_count.sum()) == st.index_count
    cam, culled = shoot(headless, scene, view)
    drawn = st.last_drawn_triangles
    r.cull_static = False
    try:
        _, full = shoot(headless, scene, view)
    finally:
        r.cull_static = True
    assert st.last_drawn_triangles == st.triangle_count
    assert np.array_equal(culled, full), f"{view}: culling changed the image"
    if view == "stairs":
        assert drawn < 0.2 * st.triangle_count, drawn        # the 4608-triangle patch is out of view
    elif view == "uneven":
        assert 0.05 * st.triangle_count < drawn < st.triangle_count, drawn
    else:
        assert drawn > 0.5 * st.triangle_count, drawn
