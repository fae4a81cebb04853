"""GPU skinning (``anima_app.render.skinned``) against CPU skinning, and in pixels.

The GPU-skinned vertices are captured with transform feedback and compared with the CPU
reference (``anim.skinning.posed_positions``) for third-party models and our characters.
The pixel tests render a posed character on a ground plane and check that it shows where
its posed vertices project, in its own colours, with its shadow on the ground beside it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from anima_app.anim.skinning import pose_model, posed_positions, skin_normals, skinning_matrices
from anima_app.assets.gltf import load_gltf
from anima_app.render.renderer import Renderer
from anima_app.render.skinned import CharacterRenderer, hidden_joint_mask, palette_layout

ROOT = Path(__file__).resolve().parent.parent
OURS = ["cowboy", "townswoman", "oldman", "bandit"]
EXTERNAL = [("Fox.glb", "Walk"), ("Soldier.glb", "Walk"), ("CesiumMan.gltf", None),
            ("RobotExpressive.glb", "Walking"), ("RiggedFigure.glb", None), ("greenman.glb", "2_move")]


class View:
    def __init__(self, world, joints_ms, model, hidden=()):
        self.world, self.joints_ms, self.model, self.hidden_joints = world, joints_ms, model, hidden


def world_matrix(yaw_deg=30.0, offset=(1.5, 0.25, -2.0)):
    a = np.radians(yaw_deg)
    m = np.eye(4)
    m[0, 0], m[0, 2], m[2, 0], m[2, 2] = np.cos(a), np.sin(a), -np.sin(a), np.cos(a)
    m[:3, 3] = offset
    return m


@pytest.fixture(scope="module")
def chars(gl_ctx):
    r = Renderer(gl_ctx)
    out = {mode: CharacterRenderer(r, mode) for mode in ("lbs", "dqs")}
    yield out
    for c in out.values():
        c.release()
    r.release()


def _load(shared_dir, name):
    if name in OURS:
        return load_gltf(ROOT / "scenes" / "characters" / f"{name}.glb")
    return load_gltf(shared_dir / "assets" / "external" / name)


def _posed(model, clip_name):
    clip = model.clip(clip_name) if clip_name else (model.clips[0] if model.clips else None)
    t = 0.37 * clip.duration if clip is not None else 0.0
    return pose_model(model, clip, t)


def _cpu(model, gpu, joints, world):
    pts = np.concatenate([posed_positions(model, p, joints) for p in gpu.primitives])
    return pts @ world[:3, :3].T + world[:3, 3]


CASES = [(n, "Walk") for n in OURS] + EXTERNAL


@pytest.fixture(scope="module")
def shared_or_none(request):
    try:
        return request.getfixturevalue("shared_dir")
    except pytest.skip.Exception:
        return None


@pytest.mark.parametrize("name, clip", CASES, ids=[c[0] for c in CASES])
def test_gpu_skinned_positions_match_cpu(name, clip, chars, shared_or_none, record_property):
    if name not in OURS and shared_or_none is None:
        pytest.skip("third-party test data not found")
    model = _load(shared_or_none, name)
    joints = _posed(model, clip)
    world = world_matrix()
    cr = chars["lbs"]
    pos, nrm = cr.capture(View(world, joints, model))
    gpu = cr.upload(model)
    ref = _cpu(model, gpu, joints, world)
    size = float(np.linalg.norm(ref.max(axis=0) - ref.min(axis=0)))
    err = float(np.abs(pos - ref).max()) / size
    record_property("relative_error", err)
    print(f"{name}: {gpu.vertex_count} vertices, max |GPU - CPU| / size = {err:.2e}")
    assert pos.shape == ref.shape
    assert err < 1e-4
    # normals of skinned primitives that have them point the CPU's way
    for prim, (v0, v1) in zip(gpu.primitives, gpu.vertex_ranges):
        if prim.skin is None or prim.normals is None:
            continue
        mats = skinning_matrices(joints, model.skins[prim.skin])
        n_ref = skin_normals(mats, prim.normals, prim.joints, prim.weights) @ world[:3, :3].T
        n_gpu = nrm[v0:v1] / np.maximum(np.linalg.norm(nrm[v0:v1], axis=1, keepdims=True), 1e-12)
        ok = np.linalg.norm(n_ref, axis=1) > 0.5
        assert np.all(np.einsum("ij,ij->i", n_gpu[ok], n_ref[ok]) > 0.999)


def test_dual_quaternion_skinning(chars):
    """DQS equals LBS where one joint moves a vertex, differs where joints blend, and keeps
    a blended vertex farther from the bone axis than LBS (no candy-wrapper collapse)."""
    model = load_gltf(ROOT / "scenes" / "characters" / "cowboy.glb")
    joints = _posed(model, "AimRight")
    world = world_matrix()
    lbs, _ = chars["lbs"].capture(View(world, joints, model))
    dqs, _ = chars["dqs"].capture(View(world, joints, model))
    gpu = chars["lbs"].upload(model)
    w = gpu._vertex_data[:, 15:19]
    size = float(np.linalg.norm(lbs.max(axis=0) - lbs.min(axis=0)))
    single = w.max(axis=1) > 0.9999
    assert single.sum() > 100
    assert np.abs(dqs[single] - lbs[single]).max() / size < 1e-4
    blended = ~single
    assert np.abs(dqs[blended] - lbs[blended]).max() / size > 1e-3


def test_palette_layout_covers_rigid_parts(shared_or_none):
    """RobotExpressive: two skins plus rigid meshes on joints, all in one palette."""
    if shared_or_none is None:
        pytest.skip("third-party test data not found")
    model = _load(shared_or_none, "RobotExpressive.glb")
    joints, binds, per_prim = palette_layout(model)
    rigid_nodes = {p.node for p in model.primitives if p.skin is None}
    assert len(joints) == sum(len(s.joints) for s in model.skins) + len(rigid_nodes)
    for p, e in zip(model.primitives, per_prim):
        if p.skin is None:
            assert np.all(joints[e[:, 0]] == p.node)
            assert np.allclose(binds[e[:, 0]], np.eye(4))


def test_hidden_joints_leave_out_the_head():
    model = load_gltf(ROOT / "scenes" / "characters" / "cowboy.glb")
    names = list(model.skeleton.names)
    head = names.index("Head")
    mask = hidden_joint_mask(model.skeleton, (head,))
    assert mask[head] and mask.sum() >= 1
    for i, p in enumerate(model.skeleton.parents):
        if p >= 0 and mask[p]:
            assert mask[i]   # descendants follow


@pytest.fixture(scope="module")
def cowboy():
    return load_gltf(ROOT / "scenes" / "characters" / "cowboy.glb")


def _render(gl_ctx, model, clip, t, hidden=(), shadows=True, size=(160, 240)):
    from anima_app.commands.shot_character import render_character

    return render_character(model, model.clip(clip) if clip else None, t, size, samples=0,
                            hidden_joints=hidden, ctx=gl_ctx, shadows=shadows,
                            shadow_map=1024)


def _project(shot, points):
    cam = shot.views[0]["camera"]
    xy, depth = cam.project(points, (160, 240))
    return xy, depth


def _ground_only(gl_ctx, shot):
    from anima_app.commands.shot_character import GROUND_HALF, ground_plane
    from anima_app.render.frame import FrameView
    from anima_app.render.offscreen import HeadlessRenderer

    with HeadlessRenderer((160, 240), 0, ctx=gl_ctx) as hr:
        g = hr.renderer.upload_static([ground_plane(GROUND_HALF)])
        rgb = hr.render(FrameView(camera=shot.views[0]["camera"], environment=shot.environment, static=g,
                                  ground_height=0.0))
        g.release()
    return rgb


def test_rendered_character_shows_its_colours_and_shadow(gl_ctx, cowboy):
    shot = _render(gl_ctx, cowboy, "StandingStill", 0.0)
    img = shot.rgb.astype(int)
    bg = _ground_only(gl_ctx, shot).astype(int)
    world = shot.views[0]["world"]
    names = list(cowboy.skeleton.names)
    j = shot.joints @ np.eye(4)
    at = {n: (world @ j[names.index(n)])[:3, 3] for n in ("LeftUpperLeg", "LeftLowerLeg", "Spine", "Head")}
    # the trousers (blue denim) between hip and knee, in front of the leg's axis
    thigh = 0.5 * (at["LeftUpperLeg"] + at["LeftLowerLeg"]) + [0, 0, 0.08]
    (x, y), = _project(shot, thigh[None])[0].astype(int)
    px = img[y - 1:y + 2, x - 1:x + 2].reshape(-1, 3).mean(axis=0)
    assert px[2] > px[0] + 15, f"trousers should be blue, got {px}"
    # the character covers the box its posed vertices project to, and nothing above it
    pts = np.concatenate([posed_positions(cowboy, p, shot.joints) for p in cowboy.primitives])
    pts = pts @ world[:3, :3].T + world[:3, 3]
    xy = _project(shot, pts)[0]
    x0, y0 = np.floor(xy.min(axis=0)).astype(int)
    x1, y1 = np.ceil(xy.max(axis=0)).astype(int)
    changed = np.abs(img - bg).sum(axis=2) > 30
    assert changed[y0:y1, x0:x1].mean() > 0.25
    assert not changed[: max(y0 - 2, 0)].any()
    # the shadow: the ground point the sun ray through the chest reaches is darker than bare ground
    sun = shot.environment.sun_direction
    chest = at["Spine"]
    ground_pt = chest + sun * (-chest[1] / sun[1])
    (sx, sy), = _project(shot, ground_pt[None])[0].astype(int)
    assert 0 <= sx < 160 and 0 <= sy < 240
    assert img[sy, sx].sum() < 0.8 * bg[sy, sx].sum(), "no shadow where the chest's should fall"
    # without shadows the same ground point is bare ground
    plain = _render(gl_ctx, cowboy, "StandingStill", 0.0, shadows=False).rgb.astype(int)
    assert abs(plain[sy, sx].sum() - bg[sy, sx].sum()) < 12


def test_hidden_head_is_not_drawn_but_casts_its_shadow(gl_ctx, cowboy):
    names = list(cowboy.skeleton.names)
    head = names.index("Head")
    full = _render(gl_ctx, cowboy, "StandingStill", 0.0)
    hidden = _render(gl_ctx, cowboy, "StandingStill", 0.0, hidden=(head,))
    world = full.views[0]["world"]
    head_ws = (world @ full.joints[head])[:3, 3] + [0, 0.1, 0]
    (x, y), = _project(full, head_ws[None])[0].astype(int)
    bg = _ground_only(gl_ctx, full).astype(int)
    a, b = full.rgb.astype(int), hidden.rgb.astype(int)
    assert np.abs(a[y, x] - bg[y, x]).sum() > 30           # the head (hat) is there
    assert np.abs(b[y, x] - bg[y, x]).sum() < 12           # and gone when hidden
    chest = (world @ full.joints[names.index("Chest")])[:3, 3]
    (cx, cy), = _project(full, chest[None])[0].astype(int)
    assert np.abs(a[cy, cx] - b[cy, cx]).sum() < 6         # the body stays
    # the head's shadow on the ground is still there
    sun = full.environment.sun_direction
    g = head_ws + sun * (-head_ws[1] / sun[1])
    (gx, gy), = _project(full, g[None])[0].astype(int)
    if 0 <= gx < 160 and 0 <= gy < 240:
        assert abs(a[gy, gx].sum() - b[gy, gx].sum()) < 12


def test_many_instances_in_one_draw_each_where_placed(gl_ctx, cowboy):
    from anima_app.commands.shot_character import GROUND_HALF, ground_plane
    from anima_app.render.camera import CameraView
    from anima_app.render.frame import Environment, FrameView
    from anima_app.render.offscreen import HeadlessRenderer

    joints = _posed(cowboy, "Walk")
    xs = [-2.0, 0.0, 2.0]
    views = [View(world_matrix(0.0, (x, 0.0, 0.0)), joints, cowboy) for x in xs]
    cam = CameraView.look([0, 1.5, 8.0], [0, 0.9, 0], fov_y_deg=40, aspect=2.0, near=0.1, far=300)
    with HeadlessRenderer((320, 160), 0, ctx=gl_ctx) as hr:
        g = hr.renderer.upload_static([ground_plane(GROUND_HALF)])
        cr = CharacterRenderer(hr.renderer)
        frame = cr.frame(views)
        assert len(frame) == 1 and len(frame[0].batches) == 1 and frame[0].batches[0].count == 3
        env = Environment()
        img = hr.render(FrameView(camera=cam, environment=env, static=g, ground_height=0.0, characters=frame,
                                  shadows=False))
        bg = hr.render(FrameView(camera=cam, environment=env, static=g, ground_height=0.0, shadows=False))
        cr.release()
        g.release()
    changed = np.abs(img.astype(int) - bg).sum(axis=2) > 30

    def column(x):   # changed pixels in a strip from the feet to the head at world x
        (xa, ya), (_, yb) = cam.project(np.array([[x, 1.7, 0.0], [x, 0.1, 0.0]]), (320, 160))[0].astype(int)
        return changed[ya:yb, xa - 2:xa + 3].mean()

    for x in xs:
        assert column(x) > 0.3
    assert column(1.0) < 0.02 and column(-1.0) < 0.02


def test_lit_pass_hands_each_run_of_instances_to_the_driver(gl_ctx, cowboy, monkeypatch):
    """The characters' colour draws are flushed after each run of instances (so llvmpipe's
    threads shade the first runs while the rest are issued); the image is the same as
    with one flush at the end (RenderSettings.submit_in_chunks=False)."""
    import anima_app.render.renderer as renderer_mod
    from anima_app.commands.shot_character import GROUND_HALF, ground_plane
    from anima_app.render.camera import CameraView
    from anima_app.render.frame import Environment, FrameView
    from anima_app.render.offscreen import HeadlessRenderer
    from anima_app.render.renderer import RenderSettings

    head = list(cowboy.skeleton.names).index("Head")
    joints = _posed(cowboy, "Walk")
    views = [View(world_matrix(0.0, (x, 0.0, 0.0)), joints, cowboy, hidden=(head,) if x > 0 else ())
             for x in (-2.0, 0.0, 2.0)]
    cam = CameraView.look([0, 1.5, 8.0], [0, 0.9, 0], fov_y_deg=40, aspect=2.0, near=0.1, far=300)
    images, flushes = [], []
    for chunks in (True, False):
        with HeadlessRenderer((320, 160), 0, settings=RenderSettings(submit_in_chunks=chunks), ctx=gl_ctx) as hr:
            g = hr.renderer.upload_static([ground_plane(GROUND_HALF)])
            cr = CharacterRenderer(hr.renderer)
            frame = cr.frame(views, camera=cam)
            runs = len(frame[0].batches[0].runs)
            calls = []
            monkeypatch.setattr(renderer_mod, "gl_flush", lambda calls=calls: calls.append(1))
            images.append(hr.render(FrameView(camera=cam, environment=Environment(), static=g, ground_height=0.0,
                                               characters=frame)))
            monkeypatch.undo()
            flushes.append(len(calls))
            cr.release()
            g.release()
    assert runs == 2                        # the two with a head, then the one without
    assert flushes == [runs, 0]
    assert np.array_equal(images[0], images[1])


def test_a_long_run_of_instances_goes_to_the_driver_in_pieces(gl_ctx, cowboy, monkeypatch):
    """A run of more instances than SUBMIT_TRIANGLES holds is drawn and flushed in pieces of
    that many triangles (the rasteriser shades one while the next is issued): five cowboys
    in pieces of two go in three draws and three flushes, and the image is the one drawn
    with the run whole."""
    import anima_app.render.renderer as renderer_mod
    import anima_app.render.skinned as skinned_mod
    from anima_app.commands.shot_character import GROUND_HALF, ground_plane
    from anima_app.render.camera import CameraView
    from anima_app.render.frame import Environment, FrameView
    from anima_app.render.offscreen import HeadlessRenderer

    joints = _posed(cowboy, "Walk")
    views = [View(world_matrix(0.0, (x, 0.0, 0.0)), joints, cowboy) for x in (-2.0, -1.0, 0.0, 1.0, 2.0)]
    cam = CameraView.look([0, 1.5, 8.0], [0, 0.9, 0], fov_y_deg=40, aspect=2.0, near=0.1, far=300)
    images, flushes, draws = [], [], []
    with HeadlessRenderer((320, 160), 0, ctx=gl_ctx) as hr:
        g = hr.renderer.upload_static([ground_plane(GROUND_HALF)])
        cr = CharacterRenderer(hr.renderer)
        cr.lod = False
        tris = cr.upload(cowboy).triangle_count
        for piece in (2 * tris, 10**9):
            frame = cr.frame(views, camera=cam)
            assert [r.count for r in frame[0].batches[0].runs] == [5]
            calls, rendered = [], []
            monkeypatch.setattr(skinned_mod, "SUBMIT_TRIANGLES", piece)
            monkeypatch.setattr(renderer_mod, "gl_flush", lambda calls=calls: calls.append(1))
            vao = type(cr.upload(cowboy).vao(cr.color_program(True, False, True)))
            real, real_color, inside = vao.render, skinned_mod.CharacterFrame.draw_color, []

            def color(self, pass_ctx, inside=inside, real_color=real_color):
                inside.append(1)
                real_color(self, pass_ctx)
                inside.clear()

            monkeypatch.setattr(skinned_mod.CharacterFrame, "draw_color", color)
            monkeypatch.setattr(vao, "render", lambda self, *a, rendered=rendered, inside=inside, real=real, **k: (
                rendered.append(k.get("instances")) if inside else None, real(self, *a, **k))[1])
            images.append(hr.render(FrameView(camera=cam, environment=Environment(), static=g, ground_height=0.0,
                                               characters=frame)))
            monkeypatch.undo()
            flushes.append(len(calls))
            draws.append([n for n in rendered if n is not None])
        cr.release()
        g.release()
    assert flushes == [3, 1]
    assert draws == [[2, 2, 1], [5]]
    assert np.array_equal(images[0], images[1])


@pytest.mark.parametrize("name", OURS)
def test_bounding_spheres_hold_every_posed_vertex(name, chars):
    model = load_gltf(ROOT / "scenes" / "characters" / f"{name}.glb")
    gpu = chars["lbs"].upload(model)
    clips = [model.clip(c) for c in ("Walk", "Run", "AimRight", "Jump")]
    joints = np.stack([pose_model(model, c, 0.4 * c.duration) for c in clips])
    world = np.stack([world_matrix(30.0 * i, (i, 0.0, -i)) for i in range(len(clips))])
    world[1, :3, :3] *= 1.7   # scaled instances too
    centres, radii = gpu.bounding_spheres(world, joints)
    for i in range(len(clips)):
        pts = _cpu(model, gpu, joints[i], world[i])
        assert np.linalg.norm(pts - centres[i], axis=1).max() <= radii[i]
        assert radii[i] < 1.5 * 1.7 * 1.9   # and not absurdly large (about the body's size)


def test_instances_outside_the_view_are_culled_from_the_lit_pass_only(gl_ctx, cowboy):
    from anima_app.render.camera import CameraView, frustum_planes, spheres_in_frustum

    cam = CameraView.look([0, 1.5, 8.0], [0, 0.9, 0], fov_y_deg=40, aspect=2.0, near=0.1, far=300)
    planes = frustum_planes(cam.view_proj)
    inside = spheres_in_frustum(np.array([[0, 1, 0], [0, 1, 20.0], [40.0, 1, 0], [5.4, 1, 0]]),
                                np.array([1.0, 1.0, 1.0, 1.5]), planes)
    assert inside.tolist() == [True, False, False, True]   # behind the eye, far left, at the edge
    joints = _posed(cowboy, "Walk")
    views = [View(world_matrix(0.0, (x, 0.0, z)), joints, cowboy) for x, z in ((0, 0), (0, 20.0), (-1.5, 0))]
    r = Renderer(gl_ctx)
    cr = CharacterRenderer(r)
    b = cr.frame(views, camera=cam)[0].batches[0]
    assert b.count == 3 and sum(run.count for run in b.runs) == 2   # shadows: all 3; lit: the 2 in view
    assert cr.frame(views)[0].batches[0].runs[0].count == 3          # no camera: no culling
    cr.release()
    r.release()


def point_triangle_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(P, T) distances from points p (P, 3) to the triangles (a, b, c: (T, 3) corners), by
    the closest point's region (face, edge or corner; Ericson, Real-Time Collision Detection
    5.1.5), batched."""
    p = p[:, None, :]
    ab, ac = b - a, c - a
    d1, d2 = (ab * (p - a)).sum(-1), (ac * (p - a)).sum(-1)
    d3, d4 = (ab * (p - b)).sum(-1), (ac * (p - b)).sum(-1)
    d5, d6 = (ab * (p - c)).sum(-1), (ac * (p - c)).sum(-1)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2

    def ratio(x, y):
        return np.clip(x / np.where(y != 0, y, 1.0), 0.0, 1.0)

    denom = np.where(va + vb + vc != 0, va + vb + vc, 1.0)
    q = a + ab * (vb / denom)[..., None] + ac * (vc / denom)[..., None]        # inside the face
    on_bc = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
    q = np.where(on_bc[..., None], b + (c - b) * ratio(d4 - d3, d4 - d3 + d5 - d6)[..., None], q)
    q = np.where(((vb <= 0) & (d2 >= 0) & (d6 <= 0))[..., None], a + ac * ratio(d2, d2 - d6)[..., None], q)
    q = np.where(((vc <= 0) & (d1 >= 0) & (d3 <= 0))[..., None], a + ab * ratio(d1, d1 - d3)[..., None], q)
    q = np.where(((d6 >= 0) & (d5 <= d6))[..., None], c, q)
    q = np.where(((d3 >= 0) & (d4 <= d3))[..., None], b, q)
    q = np.where(((d1 <= 0) & (d2 <= 0))[..., None], a, q)
    return np.linalg.norm(p - q, axis=-1)


def test_point_triangle_distance_is_the_nearest_of_the_triangle_s_points():
    """(The yardstick of the next test.) Against the nearest of 20 000 points sampled on
    each triangle: never farther, and within the sampling's spacing."""
    rng = np.random.default_rng(1)
    a, b, c = rng.normal(size=(3, 40, 3))
    p = rng.normal(size=(30, 3))
    d = point_triangle_distance(p, a, b, c)
    uv = rng.random((20000, 2))
    uv[uv.sum(axis=1) > 1] = 1 - uv[uv.sum(axis=1) > 1]
    pts = a[:, None] + (b - a)[:, None] * uv[None, :, :1] + (c - a)[:, None] * uv[None, :, 1:]
    sampled = np.linalg.norm(p[:, None, None] - pts[None], axis=-1).min(axis=-1)
    assert (sampled - d).min() > -1e-9 and (sampled - d).max() < 0.05


@pytest.mark.parametrize("name", ["cowboy", "townswoman"])
def test_levels_of_detail_keep_the_mesh_s_surface_within_their_error(name, chars):
    """Each level has about half the triangles of the one before, draws only vertices of
    the mesh (of the same primitive: the vertex buffer is shared), no degenerate triangle,
    and an error that grows with the level. Measured independently of the simplifier's own
    estimate: every vertex of the full mesh (rest pose) lies within the level's error of
    the level's surface, bar under 2 % within twice it (the simplifier's quadric error is a
    distance to planes, not a bound), and level 1 stays within 1.5 % of the height."""
    model = load_gltf(ROOT / "scenes" / "characters" / f"{name}.glb")
    gpu = chars["lbs"].upload(model)
    pts = gpu._rest_points
    prim = np.zeros(pts.shape[0], int)
    for k, (v0, v1) in enumerate(gpu.vertex_ranges):
        prim[v0:v1] = k
    height = float(np.ptp(pts[:, 1]))
    errors = gpu.lod_errors
    assert len(errors) >= 3 and all(a < b for a, b in zip(errors, errors[1:])), errors
    assert errors[0] < 0.015 * height
    counts = [gpu.triangle_count]
    for level, error in enumerate(errors, start=1):
        ibo, groups, count = gpu.lod(level)
        idx = np.frombuffer(ibo.read(), np.uint32)[:count].astype(int).reshape(-1, 3)
        assert (prim[idx] == prim[idx[:, :1]]).all(), "a triangle joins two primitives"
        assert (idx[:, 0] != idx[:, 1]).all() and (idx[:, 1] != idx[:, 2]).all() and (idx[:, 0] != idx[:, 2]).all()
        assert sum(g.count for g in groups) == count
        counts.append(idx.shape[0])
        far = []
        for k in range(len(gpu.vertex_ranges)):
            own = idx[prim[idx[:, 0]] == k]
            if own.size:
                v0, v1 = gpu.vertex_ranges[k]
                d = np.concatenate([point_triangle_distance(pts[i:min(i + 256, v1)], *pts[own.T]).min(axis=1)
                                    for i in range(v0, v1, 256)])
                far.append(d)
        far = np.concatenate(far)
        assert (far > error).mean() < 0.02 and far.max() < 2.0 * error, (level, error, far.max())
    assert all(0.4 * a < b < 0.6 * a for a, b in zip(counts, counts[1:3])), counts


def test_levels_of_detail_are_made_with_the_upload(gl_ctx, cowboy):
    """Every level of detail is made when the model is uploaded (each takes milliseconds:
    made on first use, it was a hitch in play the first time a character walked away);
    with levels of detail off, none is made."""
    r = Renderer(gl_ctx)
    on, off = CharacterRenderer(r), CharacterRenderer(r)
    off.lod = False
    gpu = on.upload(cowboy)
    assert sorted(gpu._lods) == list(range(1, len(gpu.lod_errors) + 1)) and len(gpu.lod_errors) >= 3
    assert all(gpu._lods[k][2] > 0 for k in gpu._lods)
    assert off.upload(cowboy)._lods == {}
    on.release()
    off.release()
    r.release()


def test_far_instances_and_the_whole_scene_cascade_use_coarser_levels(gl_ctx, cowboy):
    """Lit pass: an instance 40 m away is drawn at a coarser level than one 3 m away; the
    image with levels of detail differs from the full meshes' only in a few edge pixels."""
    from anima_app.commands.shot_character import GROUND_HALF, ground_plane
    from anima_app.render.camera import CameraView
    from anima_app.render.frame import Environment, FrameView
    from anima_app.render.offscreen import HeadlessRenderer

    joints = _posed(cowboy, "Walk")
    places = ((0.0, 0.0), (-3.0, -35.0), (4.0, -40.0))
    views = [View(world_matrix(20.0, (x, 0.0, z)), joints, cowboy) for x, z in places]
    cam = CameraView.look([0, 1.6, 3.0], [0, 1.0, -10.0], fov_y_deg=50, aspect=2.0, near=0.1, far=300)
    size = (320, 160)
    with HeadlessRenderer(size, 0, ctx=gl_ctx) as hr:
        g = hr.renderer.upload_static([ground_plane(GROUND_HALF)])
        cr = CharacterRenderer(hr.renderer)
        frame = cr.frame(views, camera=cam, pixel_height=size[1])
        levels = {run.row: run.lod for run in frame[0].batches[0].runs for _ in range(run.count)}
        runs = frame[0].batches[0].runs
        assert runs[0].lod <= 1 and runs[0].count == 1          # the near one: (nearly) full mesh
        assert runs[-1].lod >= runs[0].lod + 2, levels           # the far ones: coarser
        env = Environment()
        img = hr.render(FrameView(camera=cam, environment=env, static=g, ground_height=0.0, characters=frame))
        gpu = frame[0].batches[0].gpu
        c1, c2 = gpu.lod_errors[:2]   # the coarsest level whose error fits the texel / pixel size
        assert gpu.lod_level(np.array([1.0, 1.0, 1.0, 2.0]),
                             np.array([0.99 * c1, 1.01 * c1, 1.01 * c2, 1.01 * c2])).tolist() \
            == [0, 1, 2, 1]   # (a twice larger instance has twice larger errors)
        cr.lod = False
        full = hr.render(FrameView(camera=cam, environment=env, static=g, ground_height=0.0,
                                   characters=cr.frame(views, camera=cam, pixel_height=size[1])))
        cr.release()
        g.release()
    diff = np.abs(img.astype(int) - full.astype(int)).max(axis=2)
    assert (diff > 0).any(), "the far instances should be drawn with fewer triangles"
    assert (diff > 40).mean() < 0.002, "levels of detail should change only a few edge pixels"


def test_shadows_use_the_coarser_of_the_texel_and_the_pixel_where_they_fall(gl_ctx, cowboy):
    """Shadow pass: an instance's level of detail is picked by the larger of the cascade's
    texel and the screen pixel at the nearest point of its shadow (its sphere swept along
    the light), so a far character's shadow is drawn coarser than a fine cascade alone
    would ask, and a near one stays at the full mesh or the first level."""
    from anima_app.render.camera import CameraView

    joints = _posed(cowboy, "Walk")
    places = ((0.0, 0.0), (4.0, -40.0))
    views = [View(world_matrix(20.0, (x, 0.0, z)), joints, cowboy) for x, z in places]
    cam = CameraView.look([0, 1.6, 3.0], [0, 1.0, -10.0], fov_y_deg=50, aspect=2.0, near=0.1, far=300)
    sun = np.array([-0.4, -0.8, 0.45]) / np.linalg.norm([-0.4, -0.8, 0.45])
    r = Renderer(gl_ctx)
    cr = CharacterRenderer(r)
    frame = cr.frame(views, camera=cam, pixel_height=160)[0]
    px = frame.shadow_pixel_ws(sun)
    c, rad = frame.bounds
    per_metre = 2.0 * np.tan(np.radians(25.0)) / 160.0
    sphere = (np.linalg.norm(c - cam.eye, axis=1) - rad) * per_metre
    assert np.all(px <= sphere + 1e-9)                       # the shadow may lie nearer than the body
    assert np.all(px >= sphere - 10.0 * rad * per_metre)     # but within the sweep's reach
    assert frame.shadow_pixel_ws(None) is None

    class Cascade:   # what draw_shadow asks of the shadow maps: a fine texel, this sun
        sun_direction = sun

        def __init__(self, sun_direction):
            self.sun_direction = sun_direction

        def cascade_texel_ws(self):
            return 0.002

        def instances_in_cascade(self, caster):
            return None

    batch = frame.batches[0]
    drawn = []

    class Recorder:
        def __init__(self, ibo):
            self.ibo = ibo

        def render(self, mode, vertices, instances=1):
            drawn.append((cr.shadow_program["u_row_base"].value, instances, vertices))

    gpu = batch.gpu
    real_vao = gpu.vao
    gpu.vao = lambda prog, ibo=None: Recorder(ibo)
    try:
        frame.draw_shadow(Cascade(sun), np.eye(4))
        with_pixels = dict((row, n) for row, _, n in drawn)
        drawn.clear()
        frame.draw_shadow(Cascade(None), np.eye(4))   # no sun: the texel alone
        texel_only = dict((row, n) for row, _, n in drawn)
    finally:
        gpu.vao = real_vao
    full = gpu.shadow_count
    near_row, far_row = sorted(with_pixels)
    assert with_pixels[near_row] >= gpu.lod(1)[2]            # 3 m away: the full mesh or level 1
    assert texel_only == {0: full} or set(texel_only.values()) == {full}   # a 2 mm texel: full
    assert with_pixels[far_row] <= gpu.lod(2)[2] < full      # 40 m away: level 2 or coarser
    assert with_pixels[far_row] < with_pixels[near_row]
    cr.release()
    r.release()


@pytest.mark.parametrize("name", ["cowboy", "CesiumMan.gltf"])
def test_index_buffer_is_the_meshs_triangles_in_a_cache_friendly_order(name, chars, shared_dir):
    """The uploaded index buffer holds exactly the file's triangles (each once, in its own
    winding) and runs the vertex shader less often than the triangles in the order of their
    lowest vertex (the previous order) through llvmpipe's vertex cache."""
    from anima_app.render.skinned import cache_order, vertex_shades

    model = _load(shared_dir, name)
    gpu = chars["lbs"].upload(model)
    tris = np.concatenate(gpu._tris)
    idx = np.frombuffer(gpu.ibo.read(), np.uint32).astype(np.int64)
    got = idx.reshape(-1, 3)

    def canon(t):   # a triangle up to rotation of its corners (the winding kept)
        r = np.argmin(t, axis=1)
        t = np.stack([np.roll(row, -k) for row, k in zip(t, r)])
        return t[np.lexsort(t.T[::-1])]

    assert got.shape == tris.shape and np.array_equal(canon(got), canon(tris))
    by_min = tris[np.argsort(tris.min(axis=1), kind="stable")]
    order = cache_order(by_min)
    assert np.array_equal(np.sort(order), np.arange(by_min.shape[0]))   # a permutation
    before, after = vertex_shades(by_min.reshape(-1)), vertex_shades(idx)
    assert after <= before, (before, after)
    assert after < 1.25 * gpu.vertex_count, (after, gpu.vertex_count)
    assert after <= vertex_shades(by_min[order].reshape(-1))   # no worse than our greedy order alone


def _vertex_shades_loop(idx, slots=256, segment=1023) -> int:
    """The vertex splitter's cache as a loop, index by index (vertex_shades is batched)."""
    shades = 0
    idx = list(idx)
    for s in range(0, len(idx), segment):
        cache = {}
        for i in idx[s:s + segment]:
            if cache.get(i % slots) != i:
                cache[i % slots] = i
                shades += 1
    return shades


def test_vertex_shades_counts_as_the_cache_does_index_by_index():
    """The batched count equals running the direct-mapped cache index by index, on random
    streams with many and with few vertices per slot and across segment ends."""
    from anima_app.render.skinned import vertex_shades

    rng = np.random.default_rng(5)
    for n, v in ((0, 1), (10, 5), (1023, 40), (1024, 40), (3000, 300), (14016, 3273), (9000, 600)):
        idx = rng.integers(0, v, n)
        assert vertex_shades(idx) == _vertex_shades_loop(idx), (n, v)
        assert vertex_shades(idx, slots=16, segment=64) == _vertex_shades_loop(idx, 16, 64)


def _vertex_shader_invocations(ctx, draw) -> int | None:
    """GL_VERTEX_SHADER_INVOCATIONS (GL_ARB_pipeline_statistics_query) of ``draw()``, read
    through the GL library itself (moderngl has no such query); None where unsupported."""
    import ctypes

    if "GL_ARB_pipeline_statistics_query" not in ctx.extensions:
        return None
    gl = ctypes.CDLL("libOpenGL.so.0")
    q = ctypes.c_uint()
    gl.glGenQueries(1, ctypes.byref(q))
    gl.glBeginQuery(0x82F0, q.value)
    draw()
    gl.glEndQuery(0x82F0)
    value = ctypes.c_uint64()
    gl.glGetQueryObjectui64v(q.value, 0x8866, ctypes.byref(value))   # GL_QUERY_RESULT
    gl.glDeleteQueries(1, ctypes.byref(q))
    return int(value.value)


@pytest.mark.parametrize("name", ["cowboy", "CesiumMan.gltf"])
def test_the_vertex_splitter_model_counts_what_llvmpipe_shades(name, gl_ctx, shared_dir):
    """vertex_shades (which picks the index order at upload) predicts exactly how many
    vertex-shader runs llvmpipe makes for the uploaded index buffer and for a shuffled one,
    per instance of an instanced draw (the count the driver reports)."""
    from anima_app.commands.shot_character import GROUND_HALF, ground_plane
    from anima_app.render.camera import CameraView
    from anima_app.render.frame import Environment, FrameView
    from anima_app.render.offscreen import HeadlessRenderer
    from anima_app.render.skinned import vertex_shades

    if "llvmpipe" not in gl_ctx.info.get("GL_RENDERER", ""):
        pytest.skip("the model is of llvmpipe's vertex splitter")
    model = _load(shared_dir, name)
    with HeadlessRenderer((64, 64), 0, ctx=gl_ctx) as hr:
        cr = CharacterRenderer(hr.renderer)
        gpu = cr.upload(model)
        idx = np.frombuffer(gpu.ibo.read(), np.uint32).astype(np.int64)
        shuffled = idx.reshape(-1, 3)[np.random.default_rng(3).permutation(idx.size // 3)].reshape(-1)
        prog = cr.color_program(bool(gpu.textures), False, True)
        cam = CameraView.look([0, 1.5, 8.0], [0, 0.9, 0], fov_y_deg=40, aspect=1.0)
        hr.render(FrameView(camera=cam, environment=Environment(), static=hr.renderer.upload_static(
            [ground_plane(GROUND_HALF)]), ground_height=0.0))   # (the lit uniforms set once)
        hr.target.framebuffer.use()
        for order in (idx, shuffled):
            ibo = gl_ctx.buffer(order.astype(np.uint32).tobytes())
            vao = gpu.vao(prog, ibo)
            got = _vertex_shader_invocations(gl_ctx, lambda vao=vao, n=order.size: vao.render(vertices=n, instances=3))
            if got is None:
                pytest.skip("no GL_ARB_pipeline_statistics_query")
            assert got == 3 * vertex_shades(order), (got, vertex_shades(order))
        assert vertex_shades(idx) < 0.8 * vertex_shades(shuffled)
        cr.release()
