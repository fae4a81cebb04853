"""Dynamic shadow casters over the cached static shadow (``ShadowMaps._render_dynamic``).

Each frame only the light-space rectangles under the previous and the current dynamic
casters are restored from the static atlas. These tests check that the result is the same,
texel for texel, as a full copy with the casters drawn on top (no stale caster depth left
behind when a caster moves), that the restored area is small, and in pixels that a
walking character's feet still get their contact shadow on the ground with that path.
"""

from __future__ import annotations

import contextlib
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from render_meshes import box, ground

from anima_app.render.camera import CameraView
from anima_app.render.frame import Environment, FrameView
from anima_app.render.renderer import MeshInstance, RenderSettings
from anima_app.render.shadow import ShadowSettings, _merge_rects

ROOT = Path(__file__).resolve().parent.parent
SUN = np.array([-0.6, -0.75, -0.28])


class Unbounded:
    """A caster that does not say where it is (the shadow maps copy the whole atlas)."""

    def __init__(self, inner):
        self.inner, self.casts_shadow = inner, True

    def draw_shadow(self, shadows, light_vp):
        self.inner.draw_shadow(shadows, light_vp)

    def draw_color(self, pass_ctx):
        self.inner.draw_color(pass_ctx)


def _depth(tex) -> np.ndarray:
    w, h = tex.size
    return np.frombuffer(tex.read(), np.float32).reshape(h, w)


def test_merge_rects_covers_every_box_and_copies_no_more_than_the_boxes():
    boxes = np.array([[0, 0, 10, 10], [2, 2, 8, 8], [5, 5, 20, 12], [30, 30, 40, 40], [100, 0, 101, 1],
                      [39, 0, 41, 31], [60, 60, 80, 80], [79, 79, 100, 100]])
    rects = _merge_rects(boxes)
    cover = np.zeros((128, 128), int)
    for x, y, w, h in rects:
        cover[y:y + h, x:x + w] += 1
    for x0, y0, x1, y1 in boxes:
        assert (cover[y0:y1, x0:x1] >= 1).all()      # every input box is covered
    copied = sum(w * h for _, _, w, h in rects)
    assert copied <= sum((b[2] - b[0]) * (b[3] - b[1]) for b in boxes)
    # nested and much-overlapping boxes merge; corner-touching big ones stay two rects
    assert (0, 0, 10, 10) in rects and (2, 2, 6, 6) not in rects
    assert (60, 60, 20, 20) in rects and (79, 79, 21, 21) in rects


ENV = Environment(sun_direction=SUN)
CAM = CameraView.look((3.0, 3.0, 6.0), (0.0, 0.3, 0.0), aspect=160 / 120)


@contextlib.contextmanager
def _post_and_cube(gl, *settings):
    """Per settings, a 160x120 headless renderer with a static ground and post and a cube
    mesh to move: yields (renderers, scenes, cubes), released afterwards."""
    from anima_app.render.offscreen import HeadlessRenderer

    with contextlib.ExitStack() as stack:
        hrs = [stack.enter_context(HeadlessRenderer((160, 120), 0, settings=st, ctx=gl)) for st in settings]
        scenes, cubes = [], []
        for hr in hrs:
            post = box("post", (-2, 0, -2), (-1.6, 1.5, -1.6), (0.7, 0.6, 0.5))
            scenes.append(hr.renderer.upload_static([ground(16.0), post]))
            cubes.append(hr.renderer.upload_mesh(box("cube", (-0.3, 0, -0.3), (0.3, 1.0, 0.3), (0.2, 0.3, 0.9))))
        try:
            yield hrs, scenes, cubes
        finally:
            for obj in (*scenes, *cubes):
                obj.release()


def _cube_path():
    """The moving cube's six model matrices, 0.7 m apart."""
    for k, x in enumerate(np.linspace(-1.5, 2.0, 6)):
        model = np.eye(4)
        model[:3, 3] = (x, 0.0, 0.4 * k - 1.0)
        yield model


def test_partial_restore_matches_a_full_copy_as_a_caster_moves(gl):
    settings = RenderSettings(shadows=ShadowSettings(size=512))
    env, cam = ENV, CAM
    with _post_and_cube(gl, settings, settings) as ((a, b), scenes, cubes):
        sa, sb = a.renderer.shadows, b.renderer.shadows
        for k, model in enumerate(_cube_path()):
            img_a = a.render(FrameView(cam, env, scenes[0], dynamic=[MeshInstance(cubes[0], model)]))
            img_b = b.render(FrameView(cam, env, scenes[1], dynamic=[Unbounded(MeshInstance(cubes[1], model))]))
            assert np.array_equal(_depth(sa.texture), _depth(sb.texture)), f"frame {k}: shadow atlases differ"
            assert np.array_equal(img_a, img_b)
            if k:
                # after the first frame only the texels under the cube (last and now) are restored
                assert sa.restored_texels < 0.05 * 2 * 512 * 512
        assert sa.full_redraws == 1 and sb.full_redraws == 6
        # a new static scene: its first frame copies the whole atlas again
        sa.invalidate()
        a.render(FrameView(cam, env, scenes[0], dynamic=[MeshInstance(cubes[0], np.eye(4))]))
        assert sa.full_redraws == 2


def test_the_whole_scene_cascade_redraws_moving_casters_every_other_frame(gl):
    """With ``far_dynamic_every=2`` (quality medium and low) the near cascade is exact every frame; the
    whole-scene cascade is exact on every other frame and in between keeps the depth it
    drew the frame before, texel for texel (a caster there is at most one frame late)."""
    from anima_app.render.quality import QUALITIES

    assert ShadowSettings().far_dynamic_every == 1 and QUALITIES["high"].settings.shadows.far_dynamic_every == 1
    assert QUALITIES["low"].settings.shadows.far_dynamic_every == 2
    for bad in (0, 9, 1.5):
        with pytest.raises(ValueError, match="far_dynamic_every"):
            ShadowSettings(far_dynamic_every=bad)
    half = RenderSettings(shadows=ShadowSettings(size=512, far_dynamic_every=2))
    exact = RenderSettings(shadows=ShadowSettings(size=512))
    env, cam = ENV, CAM
    with _post_and_cube(gl, half, exact) as ((a, b), scenes, cubes):
        sa, sb = a.renderer.shadows, b.renderer.shadows
        n = 512
        prev_far = None
        for k, model in enumerate(_cube_path()):
            a.render(FrameView(cam, env, scenes[0], dynamic=[MeshInstance(cubes[0], model)]))
            b.render(FrameView(cam, env, scenes[1], dynamic=[MeshInstance(cubes[1], model)]))
            da, db = _depth(sa.texture), _depth(sb.texture)
            assert np.array_equal(da[:, :n], db[:, :n]), f"frame {k}: the near cascade is not exact"
            if k % 2 == 0:
                assert np.array_equal(da[:, n:], db[:, n:]), f"frame {k}: the far cascade was not redrawn"
            else:
                assert np.array_equal(da[:, n:], prev_far), f"frame {k}: the far cascade did not keep its depth"
                assert not np.array_equal(da[:, n:], db[:, n:]), "the cube moved: one frame late differs"
            prev_far = db[:, n:].copy()
        assert sa.far_skips == 3 and sb.far_skips == 0


class _View:
    def __init__(self, world, joints_ms, model):
        self.world, self.joints_ms, self.model, self.hidden_joints = world, joints_ms, model, ()


def test_walking_character_keeps_its_feet_contact_shadow(gl_ctx):
    """A character steps 1.6 m sideways between two frames (the second frame restores only the
    rects under it): the ground just beyond each boot, away from the sun, is in the boot's
    contact shadow, and no shadow is left where the character stood before."""
    from anima_app.anim.skinning import pose_model, posed_positions
    from anima_app.assets.gltf import load_gltf
    from anima_app.commands.shot_character import ground_plane
    from anima_app.render.offscreen import HeadlessRenderer
    from anima_app.render.skinned import CharacterRenderer

    model = load_gltf(ROOT / "scenes" / "characters" / "cowboy.glb")
    joints = pose_model(model, model.clip("StandingStill"), 0.0)
    sun = np.array([0.6, -0.75, 0.2]) / np.linalg.norm([0.6, -0.75, 0.2])   # shadows to the side
    env = Environment(sun_direction=sun)
    size = (320, 240)
    cam = CameraView.look((0.7, 1.3, 2.8), (0.0, 0.3, 0.2), aspect=size[0] / size[1], fov_y_deg=40.0)

    def world_at(x):
        m = np.eye(4)
        m[:3, 3] = (x, 0.0, 0.0)
        return m

    def shot(hr, chars, ground_mesh, x, shadows=True):
        fv = FrameView(camera=cam, environment=env, static=ground_mesh, ground_height=0.0, shadows=shadows,
                       characters=chars.frame([_View(world_at(x), joints, model)]) if x is not None else [])
        return hr.render(fv).astype(int)

    def px(img, p):
        (x, y), = cam.project(np.asarray(p, float)[None], size)[0].astype(int)
        assert 1 <= x < size[0] - 1 and 1 <= y < size[1] - 1, f"{p} is outside the image"
        return img[y - 1:y + 2, x - 1:x + 2].reshape(-1, 3).mean(axis=0).sum()

    away = np.array([sun[0], 0.0, sun[2]]) / np.linalg.norm(sun[[0, 2]])
    rest = np.concatenate([posed_positions(model, pr, joints) for pr in model.primitives])

    def contact_points(x):
        """Per boot: its vertices 8-16 cm above the ground, split left / right; the sun rays
        through the 8 farthest from the sun reach the ground just beyond the boot, in its
        contact shadow (2 cm back toward the boot: inside the shadow's soft edge)."""
        pts = rest + [x, 0.0, 0.0]
        low = pts[(pts[:, 1] > 0.08) & (pts[:, 1] < 0.16)]
        mid = 0.5 * (low[:, 0].min() + low[:, 0].max())
        out = []
        for boot in (low[low[:, 0] < mid], low[low[:, 0] >= mid]):
            tips = boot[np.argsort(boot @ away)[-8:]]
            out.append(tips + sun[None] * (-tips[:, 1:2] / sun[1]) - 0.02 * away)
        return out

    settings = RenderSettings(shadows=ShadowSettings(size=1024))
    with HeadlessRenderer(size, 0, settings=settings, ctx=gl_ctx) as hr:
        g = hr.renderer.upload_static([ground_plane(20.0)])
        chars = CharacterRenderer(hr.renderer)
        bare = shot(hr, chars, g, None)
        plain = shot(hr, chars, g, 0.6, shadows=False)
        before = shot(hr, chars, g, -1.0)
        stale_checked = False
        sh = hr.renderer.shadows
        full = sh.full_redraws
        img = shot(hr, chars, g, 0.6)
        assert sh.full_redraws == full, "the second frame should restore rects, not the whole atlas"
        assert 0 < sh.restored_texels < 0.25 * 2 * 1024 * 1024
        for boot in contact_points(0.6):
            seen = [p for p in boot if abs(px(plain, p) - px(bare, p)) < 6]   # not behind the boot
            assert seen, "no test point is bare ground in view"
            for p in seen:
                assert px(img, p) < 0.75 * px(bare, p), f"no contact shadow beside the boot at {p}"
        # where the character stood in the first frame there is bare ground again (no stale depth)
        for boot in contact_points(-1.0):
            for p in boot:
                if px(before, p) < 0.75 * px(bare, p):     # the old contact shadow (where in view)...
                    assert abs(px(img, p) - px(bare, p)) < 6, f"a stale shadow is left at {p}"   # ...is gone
                    stale_checked = True
        assert stale_checked
        chars.release()
        g.release()


def test_characters_outside_the_near_cascade_are_left_out_of_it_with_the_same_result(gl_ctx):
    """Four townsfolk: two near, one 20 m away in view (outside the near cascade) and one out
    of view whose shadow falls out of view too. The near cascade draws only the two that
    reach it and equals a full copy with all drawn; the whole-scene cascade draws only the far
    one in view (the near two's shadows fall wholly where cascade 0 is sampled, the last's
    nowhere in view), and the lit image is the same as with every character drawn into both
    cascades."""
    from anima_app.anim.skinning import pose_model
    from anima_app.assets.gltf import load_gltf
    from anima_app.commands.shot_character import ground_plane
    from anima_app.render.offscreen import HeadlessRenderer
    from anima_app.render.skinned import CharacterRenderer

    model = load_gltf(ROOT / "scenes" / "characters" / "townswoman.glb")
    clip = model.clips[0] if model.clips else None
    env = Environment(sun_direction=SUN)
    cam = CameraView.look((0.0, 1.6, 4.0), (0.0, 0.8, 0.0), aspect=160 / 120)
    settings = RenderSettings(shadows=ShadowSettings(size=512))
    with HeadlessRenderer((160, 120), 0, settings=settings, ctx=gl_ctx) as a, \
            HeadlessRenderer((160, 120), 0, settings=settings, ctx=gl_ctx) as b:
        posts = [box("post", (-3, 0, -3), (-2.6, 2, -2.6), (0.7, 0.6, 0.5)),
                 box("far post", (24, 0, -14), (24.4, 2, -13.6), (0.7, 0.6, 0.5))]
        grounds = [hr.renderer.upload_static([ground_plane(40.0), *posts]) for hr in (a, b)]
        chars = [CharacterRenderer(hr.renderer) for hr in (a, b)]
        for k in range(3):
            joints = pose_model(model, clip, 0.3 * k)
            views = []
            # the one out of view first: the palette rows put the instances in view first
            for x, z in ((20.0 + k, -12.0), (-0.8 + 0.3 * k, 0.0), (0.9, -0.5 * k), (2.0 + 0.5 * k, -16.0)):
                w = np.eye(4)
                w[:3, 3] = (x, 0.0, z)
                views.append(_View(w, joints, model))
            fa = chars[0].frame(views, camera=cam)
            fb = [Unbounded(f) for f in chars[1].frame(views, camera=cam)]
            img_a = a.render(FrameView(camera=cam, environment=env, static=grounds[0], characters=fa))
            img_b = b.render(FrameView(camera=cam, environment=env, static=grounds[1], characters=fb))
            sa = a.renderer.shadows
            sa._cascade = 0
            assert sa.instances_in_cascade(fa[0]).tolist() == [True, True, False, False]   # near cascade: 2
            sa._cascade = 1
            assert sa.instances_in_cascade(fa[0]).tolist() == [False, False, True, False]  # the far one in view
            da, db = _depth(sa.texture), _depth(b.renderer.shadows.texture)
            n = da.shape[0]
            assert np.array_equal(da[:, :n], db[:, :n]), f"frame {k}: near cascade"
            assert not np.array_equal(da[:, n:], db[:, n:]), "the near two are not in cascade 1"
            assert np.array_equal(img_a, img_b), f"frame {k}: the lit image changed"
        assert sa.full_redraws == 1
        for c in chars:
            c.release()
        for g in grounds:
            g.release()


def test_casters_out_of_view_are_drawn_only_where_their_shadow_falls_in_view(gl_ctx):
    """A low sun, two townsfolk out of view on either side: the one whose long shadow reaches
    into the view is drawn into the shadow maps (its sphere alone is out of the frustum: it is
    not in the lit pass), the one whose shadow falls away from the view is drawn into
    neither cascade. The lit image equals the one with every caster drawn, and differs from
    the one without characters (the kept shadow is seen)."""
    from anima_app.anim.skinning import pose_model
    from anima_app.assets.gltf import load_gltf
    from anima_app.commands.shot_character import ground_plane
    from anima_app.render.camera import frustum_planes, spheres_in_frustum
    from anima_app.render.offscreen import HeadlessRenderer
    from anima_app.render.skinned import CharacterRenderer

    model = load_gltf(ROOT / "scenes" / "characters" / "townswoman.glb")
    clip = model.clips[0] if model.clips else None
    low_sun = np.array([-0.9, -0.3, -0.3])   # travelling to -x: shadows 3 body heights long
    env = Environment(sun_direction=low_sun)
    cam = CameraView.look((0.0, 1.6, 4.0), (0.0, 0.8, 0.0), aspect=160 / 120)
    settings = RenderSettings(shadows=ShadowSettings(size=512))
    joints = pose_model(model, clip, 0.2)
    views = []
    for x in (6.0, -10.0):   # right of the view (shadow toward it), left (shadow away)
        w = np.eye(4)
        w[:3, 3] = (x, 0.0, 0.0)
        views.append(_View(w, joints, model))
    with HeadlessRenderer((160, 120), 0, settings=settings, ctx=gl_ctx) as a, \
            HeadlessRenderer((160, 120), 0, settings=settings, ctx=gl_ctx) as b:
        posts = [box("post", (-18, 0, -18), (-17.6, 1, -17.6), (0.7, 0.6, 0.5)),   # (the shadowed volume)
                 box("far post", (18, 0, 6), (18.4, 1, 6.4), (0.7, 0.6, 0.5))]
        grounds = [hr.renderer.upload_static([ground_plane(40.0), *posts]) for hr in (a, b)]
        chars = [CharacterRenderer(hr.renderer) for hr in (a, b)]
        fa = chars[0].frame(views, camera=cam)
        assert sum(r.count for r in fa[0].batches[0].runs) == 0, "both are out of the lit pass"
        fb = [Unbounded(f) for f in chars[1].frame(views, camera=cam)]
        img_a = a.render(FrameView(camera=cam, environment=env, static=grounds[0], characters=fa))
        img_b = b.render(FrameView(camera=cam, environment=env, static=grounds[1], characters=fb))
        bare = b.render(FrameView(camera=cam, environment=env, static=grounds[1]))
        sa = a.renderer.shadows
        centres, radii = fa[0].shadow_bounds()
        assert not spheres_in_frustum(centres, radii, frustum_planes(cam.view_proj)).any()
        reach = [None, None]
        for i in (0, 1):
            sa._cascade = i
            reach[i] = sa.instances_in_cascade(fa[0]).tolist()
        assert reach[0][0] or reach[1][0], reach        # the long shadow reaches the view...
        assert not (reach[0][1] or reach[1][1]), reach  # ...the other's does not
        assert np.array_equal(img_a, img_b), "the lit image changed"
        assert (np.abs(img_a.astype(int) - bare.astype(int)).max(axis=2) > 8).sum() > 40, \
            "the shadow reaching into the view is not seen"
        for c in chars:
            c.release()
        for g in grounds:
            g.release()


def test_the_cascade_hand_over_band_is_one_value_for_python_and_the_shader(gl):
    """ShadowMaps leaves casters out of cascade 1 by shadows.glsl's hand-over band: the shader
    has no value of its own (it stops with an #error without the define), and every stage
    the library builds gets the one from shaders.GLSL_CONSTANTS."""
    import re

    from anima_app.render import shadow
    from anima_app.render.shaders import GLSL_CONSTANTS, ShaderError, ShaderLibrary, _with_defines, load_source

    src = (ROOT / "shaders" / "shadows.glsl").read_text()
    assert not re.search(r"CASCADE_BLEND\s*=", src), "shadows.glsl must not define its own band"
    assert shadow.CASCADE_BLEND == GLSL_CONSTANTS["CASCADE_BLEND"]
    stage = _with_defines(load_source("lit.frag"), {"SHADOW_PCF_TAPS": 1})
    assert f"#define CASCADE_BLEND {GLSL_CONSTANTS['CASCADE_BLEND']}" in stage.text
    ShaderLibrary(gl).program("static.vert", "lit.frag")   # compiles with it
    saved = dict(GLSL_CONSTANTS)
    try:
        GLSL_CONSTANTS.pop("CASCADE_BLEND")
        with pytest.raises(ShaderError, match="CASCADE_BLEND"):
            ShaderLibrary(gl).program("static.vert", "lit.frag")
    finally:
        GLSL_CONSTANTS.clear()
        GLSL_CONSTANTS.update(saved)


def test_the_shadow_passes_sample_no_shadow_atlas(gl, monkeypatch):
    """Bringing the frame atlas up to date binds neither atlas as a texture: its static
    depth is redrawn in place, not copied from the static atlas. (On llvmpipe a draw that
    samples a texture an earlier draw rendered waits for everything queued; the copies made
    the shadow pass wait for the previous frame whenever cascade 0's static depth changed.)"""
    import moderngl

    settings = RenderSettings(shadows=ShadowSettings(size=512))
    with _post_and_cube(gl, settings) as ((hr,), (scene,), (cube,)):
        sh = hr.renderer.shadows
        bound = []
        use = moderngl.Texture.use
        monkeypatch.setattr(moderngl.Texture, "use", lambda self, *a, **k: (bound.append(self), use(self, *a, **k))[1])
        for k, model in enumerate(_cube_path()):
            # the camera moves too: cascade 0's box (and its static depth) changes
            cam = CameraView.look((3.0 + 2.0 * k, 3.0, 6.0), (2.0 * k, 0.3, 0.0), aspect=160 / 120)
            sh.update(cam, ENV.sun_direction, scene, [MeshInstance(cube, model)])
        monkeypatch.undo()
        assert sh.static_renders[0] >= 3, "the test should move cascade 0"
        assert not [t for t in bound if t.glo in (sh.static_atlas.glo, sh.frame_atlas.glo)]


def test_open_edge_fraction_tells_closed_surfaces_from_open_ones():
    """A box (flat-shaded: no vertex shared between faces, so closed only once welded) has no
    open edge; without its top face (and so the top's diagonal), the 4 edges round the hole of
    its 17 are open."""
    from anima_app.render.skinned import open_edge_fraction

    cube = box("cube", (0, 0, 0), (1, 1, 1), (1, 1, 1))
    tris = cube.indices.reshape(-1, 3)
    assert open_edge_fraction(cube.positions, tris) == 0.0
    top = cube.positions[tris].mean(axis=1)[:, 1] > 0.999
    assert open_edge_fraction(cube.positions, tris[~top]) == pytest.approx(4 / 17)


def test_closed_characters_draw_only_their_faces_turned_to_the_sun_with_the_same_shadow(gl_ctx):
    """A closed, one-sided character (the townswoman) goes into the shadow maps with the faces
    turned from the sun culled: the atlas's depth (bar a few texels where the posed surface
    crosses itself) and the lit image are what drawing every face gives. The culling is
    really on: the same model with its winding reversed (still closed, so still culled)
    leaves the far side's depth instead of the near one's."""
    from anima_app.anim.skinning import pose_model
    from anima_app.assets.gltf import load_gltf
    from anima_app.commands.shot_character import ground_plane
    from anima_app.render.offscreen import HeadlessRenderer
    from anima_app.render.skinned import CharacterRenderer

    model = load_gltf(ROOT / "scenes" / "characters" / "townswoman.glb")
    flipped = dataclasses.replace(model, primitives=tuple(
        dataclasses.replace(p, indices=p.indices.reshape(-1, 3)[:, ::-1].reshape(-1).copy()) for p in model.primitives))
    clip = model.clips[0] if model.clips else None
    env = Environment(sun_direction=SUN)
    cam = CameraView.look((0.0, 1.6, 4.0), (0.0, 0.8, 0.0), aspect=160 / 120)
    settings = RenderSettings(shadows=ShadowSettings(size=512))
    results = {}
    for name, mdl, cull in (("culled", model, True), ("every face", model, False), ("reversed", flipped, True),
                            ("reversed, every face", flipped, False)):
        with HeadlessRenderer((160, 120), 0, settings=settings, ctx=gl_ctx) as hr:
            ground = hr.renderer.upload_static([ground_plane(40.0)])
            chars = CharacterRenderer(hr.renderer)
            chars.cull_shadow_faces = cull
            assert chars.upload(mdl).closed
            views = [_View(np.eye(4), pose_model(mdl, clip, 0.4), mdl)]
            frame = chars.frame(views, camera=cam)
            img = hr.render(FrameView(camera=cam, environment=env, static=ground, characters=frame))
            results[name] = (_depth(hr.renderer.shadows.texture), img)
            chars.release()
            ground.release()
    (d_cull, img_cull), (d_all, img_all) = results["culled"], results["every face"]
    d_rev, d_rev_all = results["reversed"][0], results["reversed, every face"][0]
    caster = d_all < 0.999
    assert caster.sum() > 200, "the character is in the shadow maps"
    # a posed character's surface crosses itself at the joints, where a face turned from
    # the sun can lie nearest it: a few texels there move a little (no visible change)
    diff = np.abs(d_cull - d_all)
    assert (diff[caster] > 1e-6).mean() < 0.1 and diff.max() < 0.01
    assert np.abs(img_cull.astype(int) - img_all.astype(int)).max() <= 1
    rev = d_rev_all < 0.999
    assert (d_rev[rev] - d_rev_all[rev]).mean() > 1e-3, "reversed winding: the far side's depth"
