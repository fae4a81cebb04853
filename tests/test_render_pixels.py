"""Semantic pixel checks of the renderer on small synthetic scenes (no golden files).

Each test builds a tiny scene whose right answer is known from geometry: where a shadow
must fall, what colour a lit floor must have, where the sky and the fog must show.
"""

from __future__ import annotations

import numpy as np
import pytest
from render_meshes import box, ground

from anima_app.render.camera import CameraView, look_at, perspective
from anima_app.render.color import linear_to_srgb, srgb_to_linear
from anima_app.render.context import OffscreenTarget
from anima_app.render.frame import Environment, FrameView
from anima_app.render.renderer import MeshInstance, Renderer

W, H = 320, 180
SUN_X = np.array([-0.7, -0.7, 0.0]) / np.sqrt(0.98)   # travels toward -x, 45 degrees down


def env(**kw) -> Environment:
    base = dict(sun_direction=SUN_X, sun_color=(1, 1, 1), sun_intensity=0.9,
                ambient_sky=(0.5, 0.55, 0.6), ambient_ground=(0.3, 0.3, 0.3), ambient_intensity=0.5,
                sky_zenith=(0.2, 0.4, 0.9), sky_horizon=(0.85, 0.88, 0.9), sky_ground=(0.5, 0.5, 0.5),
                fog_color=(0.8, 0.85, 0.9), fog_start=500.0, fog_end=900.0)
    base.update(kw)
    return Environment(**base)


@pytest.fixture(scope="module")
def renderer(gl_ctx):
    r = Renderer(gl_ctx)
    yield r
    r.release()


@pytest.fixture
def target(gl):
    t = OffscreenTarget(gl, (W, H), samples=4)
    yield t
    t.release()


def render(renderer, target, view) -> np.ndarray:
    renderer.draw(view, target)
    return target.read_rgb().astype(np.float64)


def pixel(img, cam, p, size=(W, H)) -> np.ndarray:
    (x, y), = cam.project([p], size)[0]
    xi, yi = int(x), int(y)
    assert 1 <= xi < size[0] - 1 and 1 <= yi < size[1] - 1, f"{p} projects outside the image ({x}, {y})"
    return img[yi - 1:yi + 2, xi - 1:xi + 2].reshape(-1, 3).mean(axis=0)


def luma(c) -> float:
    c = np.asarray(c, dtype=np.float64)
    return float(c @ [0.2126, 0.7152, 0.0722])


def expected_lit(albedo_srgb, e: Environment, normal) -> np.ndarray:
    """What lit.frag must output for a fully lit, unfogged surface (sRGB 0..255)."""
    n = np.asarray(normal, float)
    amb = (srgb_to_linear(e.ambient_ground) + (srgb_to_linear(e.ambient_sky) - srgb_to_linear(e.ambient_ground))
           * (n[1] * 0.5 + 0.5)) * e.ambient_intensity
    ndotl = max(float(n @ -e.sun_direction), 0.0)
    lin = srgb_to_linear(albedo_srgb) * (amb + srgb_to_linear(e.sun_color) * e.sun_intensity * ndotl)
    m = lin.max()
    if m > 0.8:  # the shoulder of color.glsl
        lin = lin * (0.8 + 0.2 * (1 - np.exp(-(m - 0.8) / 0.2))) / m
    return linear_to_srgb(lin) * 255


@pytest.fixture(scope="module")
def box_scene(renderer):
    """A 1 m box on a grey floor; the sun (SUN_X) throws its shadow toward -x."""
    floor = (0.6, 0.6, 0.6)
    s = renderer.upload_static([ground(40, floor), box("box", (0, 0, 0), (1, 1, 1), (0.8, 0.3, 0.2))])
    yield s, floor
    s.release()


def test_lit_floor_has_the_exact_colour_of_the_lighting_model(renderer, target, box_scene):
    static, floor = box_scene
    e = env()
    cam = CameraView.look((4, 6, 6), (4, 0, 3), aspect=W / H)
    img = render(renderer, target, FrameView(cam, e, static))
    want = expected_lit(floor, e, (0, 1, 0))
    got = pixel(img, cam, (4, 0, 3))
    assert np.abs(got - want).max() <= 2.0, (got, want)


@pytest.mark.parametrize("elevation_deg", [60.0, 20.0])
def test_no_shadow_acne_on_lit_surfaces(renderer, target, box_scene, elevation_deg):
    """Lit areas away from any caster are flat: acne would show as a noisy pattern."""
    static, floor = box_scene
    el = np.radians(elevation_deg)
    e = env(sun_direction=(-np.cos(el), -np.sin(el), 0.0))
    for eye, at in [((3, 1.6, 3.0), (2, 0, 0.5)), ((8, 8, 8), (3, 0, 3))]:
        cam = CameraView.look(eye, at, aspect=W / H)
        img = render(renderer, target, FrameView(cam, e, static))
        (x, y), = cam.project([at], (W, H))[0]
        patch = img[int(y) - 8:int(y) + 8, int(x) - 8:int(x) + 8]
        assert patch.std(axis=(0, 1)).max() < 1.0, f"lit floor not uniform at {at}: acne?"
        assert np.abs(patch.mean(axis=(0, 1)) - expected_lit(floor, e, (0, 1, 0))).max() <= 2.0
    # the sunlit +x face and the top of the box are uniform too
    cam = CameraView.look((3, 2.2, 0.5), (0.5, 0.5, 0.5), aspect=W / H)
    img = render(renderer, target, FrameView(cam, e, static))
    for p in [(1.0, 0.5, 0.5), (0.5, 1.0, 0.5)]:
        (x, y), = cam.project([p], (W, H))[0]
        patch = img[int(y) - 4:int(y) + 4, int(x) - 4:int(x) + 4]
        assert patch.std(axis=(0, 1)).max() < 1.0, f"box face at {p} is not uniform: acne?"


def test_shadow_darkens_the_floor_beside_the_box_and_touches_its_base(renderer, target, box_scene):
    static, _ = box_scene
    e = env()
    cam = CameraView.look((-1.5, 2.0, 3.5), (-0.5, 0.1, 0.5), aspect=W / H)
    img = render(renderer, target, FrameView(cam, e, static))
    lit = luma(pixel(img, cam, (-0.5, 0, 1.6)))        # beside the shadow (z outside the box)
    shadow_mid = luma(pixel(img, cam, (-0.5, 0, 0.5)))  # in the middle of the shadow
    contact = luma(pixel(img, cam, (-0.03, 0, 0.5)))   # 3 cm from the shadowed face's base
    tip_out = luma(pixel(img, cam, (-1.15, 0, 0.5)))   # just past the shadow's far end
    assert shadow_mid < 0.7 * lit
    assert contact < 0.7 * lit, "light leaks under the box: the shadow does not reach its base"
    assert abs(contact - shadow_mid) < 0.08 * lit
    assert tip_out > 0.9 * lit, "the shadow is longer than the geometry allows"


def test_sky_gradient_and_horizon(renderer, target):
    e = env(fog_start=50.0, fog_end=200.0)
    cam = CameraView.look((0, 1.7, 0), (0, 1.7, -10), fov_y_deg=90, aspect=W / H)   # horizon at mid-height
    img = render(renderer, target, FrameView(cam, e, None))
    top, horizon = img[2].mean(axis=0), img[H // 2 - 3].mean(axis=0)
    zen, hor = np.asarray(e.sky_zenith) * 255, np.asarray(e.sky_horizon) * 255
    assert np.abs(top - zen).sum() < np.abs(top - hor).sum()
    assert np.abs(horizon - hor).sum() < np.abs(horizon - zen).sum()
    assert top[2] > top[0] + 40 and horizon[0] > top[0] + 40   # bluer above, paler near the horizon
    assert np.all(np.abs(np.diff(img[: H // 2, W // 2].mean(axis=-1))) < 6)   # a smooth gradient


@pytest.mark.parametrize("eye_y, pitch, yaw", [(1.7, 0.0, 0.0), (1.7, -25.0, 0.0), (12.0, -10.0, 0.0),
                                                 (0.3, 20.0, 0.0), (1.7, 20.0, 70.0), (1.7, 40.0, 90.0)])
def test_sky_table_gives_the_sky_evaluated_per_pixel(gl_ctx, target, eye_y, pitch, yaw):
    """The sky pass looks its colour up in the frame's table (render/sky_table.py): encoded
    for output away from the sun, linear plus the sun's glow inside the glow's box;
    compiled with SKY_DIRECT it evaluates sky.glsl and the glow per pixel everywhere
    instead: the two agree to 1/255 at any eye height and pitch, the horizon's fog band, the
    fogged endless ground and the sun's glow (yaw 70 and 90: looking toward the sun, whose
    box then covers part of the image) included, and the table
    follows the eye's height from frame to frame."""
    r = Renderer(gl_ctx)
    direct = r.shaders.program("sky.vert", "sky.frag", defines={"SKY_DIRECT": 1})
    direct = (direct, gl_ctx.vertex_array(direct, []))
    e = env(fog_start=20.0, fog_end=150.0)
    a = np.radians(yaw)   # yaw from -z toward +x (the sun's side)
    ahead = np.array([10 * np.sin(a), 10 * np.tan(np.radians(pitch)), -10 * np.cos(a)])
    images, boxes = [], []
    for eye in ((0.0, eye_y + 3.0, 0.0), (0.0, eye_y, 0.0)):   # the second frame re-tabulates
        cam = CameraView.look(eye, np.asarray(eye) + ahead, fov_y_deg=70, aspect=W / H)
        view = FrameView(cam, e, None, ground_height=0.0)
        lut = render(r, target, view)
        boxes.append(r.last_sky_glow_rect)
        programs = r.sky_program, r._sky_vao, r.sky_plain_program, r._sky_plain_vao
        r.sky_program, r._sky_vao = r.sky_plain_program, r._sky_plain_vao = direct
        ref = render(r, target, view)
        r.sky_program, r._sky_vao, r.sky_plain_program, r._sky_plain_vao = programs
        images.append((lut, ref))
    lut, ref = images[-1]
    assert ref.std() > 5, "the sky has a gradient"
    assert np.abs(lut - ref).max() <= 1.0
    if yaw == 0.0 and pitch <= 0.0:
        assert boxes[-1] is None   # the sun 90 degrees to the side, above: no glow drawn
    elif yaw:
        x, y, w, h = boxes[-1]
        assert 0 < w * h < W * H
        if yaw == 90.0:   # the sun near the middle of the image
            assert x < W / 2 < x + w and y < H / 2 < y + h
    direct[1].release()
    r.release()


def test_sun_glow_box_holds_every_ray_that_glows():
    """sun_glow_rect is conservative: every pixel whose view ray is within the glow's cone
    (cosine to the sun above SUN_GLOW_COS) lies in the box, for random views and suns,
    including views where the cone reaches behind the eye; and it is None when no such ray
    is in view."""
    from anima_app.render.sky_table import SUN_GLOW_COS, sun_glow_rect

    rng = np.random.default_rng(7)
    size = (160, 90)
    ys, xs = np.mgrid[0:size[1], 0:size[0]]
    ndc = np.stack(((xs + 0.5) / size[0] * 2 - 1, (ys + 0.5) / size[1] * 2 - 1), axis=-1).reshape(-1, 2)
    seen = {"none": 0, "in front": 0, "reaching behind the eye": 0}
    behind = np.cos(np.pi / 2 - np.arccos(SUN_GLOW_COS))   # the cone crosses the eye's plane
    for _ in range(60):
        sun = rng.normal(size=3)
        sun /= np.linalg.norm(sun)
        fwd = rng.normal(size=3)
        cam = CameraView.look((0.0, 1.5, 0.0), np.array((0.0, 1.5, 0.0)) + fwd, fov_y_deg=rng.uniform(40, 90),
                              aspect=size[0] / size[1])
        inv = np.linalg.inv(cam.view_proj)
        far = np.concatenate((ndc, np.ones((ndc.shape[0], 2))), axis=1) @ inv.T
        rays = far[:, :3] / far[:, 3:] - cam.eye
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        glow = (rays @ -sun) > SUN_GLOW_COS
        rect = sun_glow_rect(cam.view_proj, sun, size)
        if rect is None:
            assert not glow.any()
            seen["none"] += 1
            continue
        x, y, w, h = rect
        inside = (xs.reshape(-1) >= x) & (xs.reshape(-1) < x + w) & (ys.reshape(-1) >= y) & (ys.reshape(-1) < y + h)
        assert not (glow & ~inside).any()
        assert w * h > 0
        reach = (fwd / np.linalg.norm(fwd)) @ -sun < behind
        seen["reaching behind the eye" if reach else "in front"] += 1
    assert min(seen.values()) > 0, seen   # each case came up


def test_sky_table_is_made_on_the_cpu_when_the_eye_height_changes(gl_ctx, target):
    """The sky's table is computed in numpy (render/sky_table.py) into a new texture when
    the eye's height or the environment changed, and kept otherwise. No pass draws it: on
    llvmpipe a draw sampling a texture that an earlier draw rendered waits for everything
    queued, and the sky, the lit pass's last draw, waited for the whole lit pass."""
    r = Renderer(gl_ctx)
    assert not hasattr(r, "_sky_lut_fbo")
    static = r.upload_static([ground(40, (0.5, 0.5, 0.5))])
    tables = []
    for eye_y in (3.0, 3.0, 5.0):
        cam = CameraView.look((0.0, eye_y, 8.0), (0, eye_y - 1.0, -10.0), aspect=W / H)   # the horizon
        img = render(r, target, FrameView(cam, env(), static, ground_height=0.0))
        tables.append((r.sky_lut_tables, r.sky_lut.glo))
    assert tables[0][0] == 1 and tables[1] == tables[0]            # the same eye: the same table
    assert tables[2][0] == 2 and tables[2][1] != tables[0][1]       # the eye rose: a new one
    top, low = img[2, W // 2].astype(int), img[H - 3, W // 2].astype(int)
    assert top[2] > top[0] + 40 and np.abs(top - low).sum() > 60   # blue sky above, ground below
    static.release()
    r.release()


def test_fog_pulls_far_ground_toward_the_fog_colour(renderer, target):
    floor = (0.35, 0.45, 0.25)
    static = renderer.upload_static([ground(600, floor)])
    e = env(fog_color=(0.85, 0.85, 0.9), fog_start=10.0, fog_end=120.0)
    cam = CameraView.look((0, 2, 0), (0, 0, -30), aspect=W / H, far=500)
    img = render(renderer, target, FrameView(cam, e, static))
    fog = np.asarray(e.fog_color) * 255
    near, far = pixel(img, cam, (0, 0, -5)), pixel(img, cam, (0, 0, -100))
    assert np.abs(near - expected_lit(floor, e, (0, 1, 0))).max() <= 2.0   # before fog_start: untouched
    assert np.abs(far - fog).sum() < 0.3 * np.abs(near - fog).sum()
    static.release()


def _mixed_pixel_count(img, a, b, tol=10.0) -> int:
    da = np.abs(img - a).max(axis=-1)
    db = np.abs(img - b).max(axis=-1)
    return int(np.count_nonzero(np.minimum(da, db) > tol))


def test_msaa_smooths_edges(gl, renderer):
    """Straight down on a box on the floor, camera rolled 30 degrees: two flat colours and
    slanted edges. Without MSAA every pixel is one colour or the other; with it the edge
    pixels are mixtures."""
    static = renderer.upload_static([ground(40, (0.5, 0.5, 0.5)), box("b", (-1, 0, -1), (1, 0.5, 1), (0.9, 0.1, 0.1))])
    e = env(sun_direction=(0.0, -1.0, 0.0))   # straight down: the box hides its own shadow
    roll = np.radians(30.0)
    view = look_at((0, 6, 0), (0, 0, 0), up=(np.sin(roll), 0, np.cos(roll)))
    cam = CameraView(view, perspective(60, W / H, 0.05, 50), np.array([0.0, 6, 0]), 60.0, W / H, 0.05, 50.0)
    counts = {}
    for samples in (0, 4):
        t = OffscreenTarget(gl, (W, H), samples=samples)
        img = render(renderer, t, FrameView(cam, e, static))
        floor_c, box_c = img[3, 3], img[H // 2, W // 2]
        counts[samples] = _mixed_pixel_count(img, floor_c, box_c)
        t.release()
    static.release()
    assert counts[0] < 10
    assert counts[4] > 150 and counts[4] > 10 * counts[0]


def test_static_shadow_map_is_cached_until_light_geometry_or_view_box_change(renderer, target, box_scene):
    static, _ = box_scene
    e = env()
    cam = CameraView.look((4, 3, 4), (0, 0, 0), aspect=W / H)
    renderer.shadows.invalidate()
    assert renderer.draw(FrameView(cam, e, static), target).shadow_static_renders == 2
    assert renderer.draw(FrameView(cam, e, static), target).shadow_static_renders == 0
    nudged = CameraView.look((4.01, 3, 4), (0.01, 0, 0), aspect=W / H)   # 1 cm: inside the snap grid
    assert renderer.draw(FrameView(nudged, e, static), target).shadow_static_renders == 0
    moved = CameraView.look((24, 3, 4), (20, 0, 0), aspect=W / H)       # 20 m: the near cascade moves
    assert renderer.draw(FrameView(moved, e, static), target).shadow_static_renders == 1
    turned = env(sun_direction=(-0.5, -0.8, 0.3))
    assert renderer.draw(FrameView(moved, turned, static), target).shadow_static_renders == 2


def test_cached_shadow_matches_a_fresh_one(renderer, target, box_scene):
    static, _ = box_scene
    cam = CameraView.look((-1.5, 2.0, 3.5), (-0.5, 0.1, 0.5), aspect=W / H)
    view = FrameView(cam, env(), static)
    renderer.shadows.invalidate()
    fresh = render(renderer, target, view)
    cached = render(renderer, target, view)
    assert renderer.last_stats.shadow_static_renders == 0
    assert np.array_equal(fresh, cached)


def test_dynamic_caster_is_drawn_over_the_cached_static_shadow(renderer, target, box_scene):
    static, _ = box_scene
    e = env()
    cube = renderer.upload_mesh(box("cube", (-0.25, 0, -0.25), (0.25, 0.5, 0.25), (0.2, 0.3, 0.9)))
    model = np.eye(4)
    model[:3, 3] = (3.0, 0.0, 3.0)
    inst = MeshInstance(cube, model)
    cam = CameraView.look((4.5, 2.5, 5.5), (2.6, 0.2, 3.0), aspect=W / H)
    before = render(renderer, target, FrameView(cam, e, static))
    sh = renderer.shadows
    full = sh.full_redraws
    after = render(renderer, target, FrameView(cam, e, static, dynamic=[inst]))
    assert sh.full_redraws == full + 1        # the first frame with a caster: static depth drawn whole
    static_renders = list(sh.static_renders)
    model2 = model.copy()
    model2[0, 3] += 0.05
    again = render(renderer, target, FrameView(cam, e, static, dynamic=[MeshInstance(cube, model2)]))
    assert sh.static_renders == static_renders and sh.full_redraws == full + 1   # then only rectangles
    assert 0 < sh.restored_texels < 0.05 * 2 * sh.settings.size ** 2
    assert np.abs(again.astype(int) - after.astype(int)).max() > 0   # (the cube and its shadow moved)
    in_shadow = (3.0 - 0.25 - 0.25, 0.0, 3.0)                      # 25 cm beyond the cube's -x face
    assert luma(pixel(after, cam, in_shadow)) < 0.7 * luma(pixel(before, cam, in_shadow))
    top = pixel(after, cam, (3.0, 0.5, 3.0))
    assert top[2] > top[0] + 40                                     # the blue cube itself is drawn
    # the static box's own shadow is still there in the frame atlas
    cam2 = CameraView.look((-1.5, 2.0, 3.5), (-0.5, 0.1, 0.5), aspect=W / H)
    img = render(renderer, target, FrameView(cam2, e, static, dynamic=[inst]))
    assert luma(pixel(img, cam2, (-0.5, 0, 0.5))) < 0.7 * luma(pixel(img, cam2, (-0.5, 0, 1.6)))
    cube.release()


def test_debug_lines_are_drawn_in_their_colour(renderer, target, box_scene):
    static, _ = box_scene
    cam = CameraView.look((4, 3, 4), (2, 0, 2), aspect=W / H)
    seg = np.array([[[1.0, 0.3, 3.0], [3.0, 0.3, 1.0]]])
    img = render(renderer, target, FrameView(cam, env(), static, lines=seg, line_colors=[[0.0, 1.0, 0.0]]))
    mid = seg[0].mean(axis=0)
    (x, y), = cam.project([mid], (W, H))[0]
    window = img[int(y) - 2:int(y) + 3, int(x) - 2:int(x) + 3].reshape(-1, 3)
    g = window[np.argmax(window[:, 1] - window[:, 0])]
    assert g[1] > 200 and g[0] < 90 and g[2] < 90


def test_debug_lines_behind_geometry_show_fainter(renderer, target, box_scene):
    """A debug line behind a box (a cast under a boot) is still seen, fainter than in the
    open; with the see-through pass off it is hidden."""
    import anima_app.render.renderer as rmod

    static, _ = box_scene
    cam = CameraView.look((3.0, 2.5, 3.0), (0.0, 0.5, 0.0), aspect=W / H)
    # a vertical segment up through the 1 m box at the origin: inside it, then above it
    seg = np.array([[[0.0, 0.2, 0.0], [0.0, 2.0, 0.0]]])
    green = [[0.0, 1.0, 0.0]]
    plain = render(renderer, target, FrameView(cam, env(), static))
    img = render(renderer, target, FrameView(cam, env(), static, lines=seg, line_colors=green))
    old = rmod.LINES_SEE_THROUGH
    try:
        rmod.LINES_SEE_THROUGH = 0.0
        hidden = render(renderer, target, FrameView(cam, env(), static, lines=seg, line_colors=green))
    finally:
        rmod.LINES_SEE_THROUGH = old

    def greenest(im, p):
        (x, y), = cam.project([p], (W, H))[0]
        w = im[int(y) - 2:int(y) + 3, int(x) - 2:int(x) + 3].reshape(-1, 3).astype(int)
        return w[np.argmax(w[:, 1] - w[:, 0] - w[:, 2])]

    inside, above = (0.0, 0.25, 0.0), (0.0, 1.7, 0.0)
    g_in, g_above, g_hidden, g_plain = (greenest(img, inside), greenest(img, above), greenest(hidden, inside),
                                        greenest(plain, inside))
    assert g_above[1] > 150 and g_above[0] < 90                     # in the open: full colour
    assert abs(g_hidden - g_plain).max() <= 2                       # see-through off: the box hides it
    excess = (g_in[1] - g_in[0]) - (g_plain[1] - g_plain[0])
    assert 20 < excess < g_above[1] - g_above[0]                    # behind the box: seen, fainter


class _Always:
    def __init__(self, answer):
        self.answer = answer

    def covers_view(self, *_, **__):
        return self.answer


@pytest.mark.parametrize("eye,look,covered", [([0, 9, 6], [0, 0, 0], True), ([0, 2, 9], [0, 1.5, 0], False)])
def test_the_sky_is_skipped_only_where_it_would_change_nothing(renderer, target, monkeypatch, eye, look, covered):
    static = renderer.upload_static([ground(40, (0.55, 0.5, 0.45)), box("box", (0, 0, 0), (1, 1, 1), (0.8, 0.3, 0.2))])
    try:
        cam = CameraView.look(np.asarray(eye, float), np.asarray(look, float), fov_y_deg=60.0, aspect=W / H,
                              near=0.1, far=300.0)
        view = FrameView(cam, env(fog_start=5.0, fog_end=30.0), static, ground_height=0.0)
        stats = renderer.draw(view, target)
        assert stats.sky_drawn is (not covered)
        img = target.read_rgb().astype(int)
        # the other choice: the sky drawn anyway, or skipped anyway
        monkeypatch.setattr(static, "covers", _Always(not covered))
        other = renderer.draw(view, target)
        assert other.sky_drawn is covered
        alt = target.read_rgb().astype(int)
        differ = np.count_nonzero(np.abs(img - alt).max(-1))
        if covered:
            assert differ == 0, f"{differ} pixels differ when the sky is drawn over a covered view"
        else:
            assert differ > W * H // 10, "skipping the sky of this view leaves the clear colour"
    finally:
        static.release()
