"""The cameras in rendered frames (issue 6): the third-person camera pulled in behind the stairs
still shows the character; F1's three views each show what they should. A character's pixels
are those that change when the characters are drawn (same frame without them, no shadows)."""

from __future__ import annotations

import numpy as np
import pytest

from anima_app.game.animation import player_animation
from anima_app.game.camera import FIRST_PERSON, FOOT_VIEW, THIRD_PERSON, CameraPose, look_direction
from anima_app.game.session import CharacterView, GameSession
from tests.scripting import Script

SIZE = (320, 180)


@pytest.fixture(scope="module")
def gfx(gl_ctx, scene):
    from anima_app.render.offscreen import HeadlessRenderer
    from anima_app.render.scene_render import SceneRender
    from anima_app.render.skinned import CharacterRenderer

    hr = HeadlessRenderer(SIZE, samples=0, ctx=gl_ctx)
    yield hr, SceneRender.upload(hr.renderer, scene), CharacterRenderer(hr.renderer)
    hr.release()


def render(gfx, pose: CameraPose, views) -> tuple[np.ndarray, np.ndarray]:
    """(frame with the characters, mask of the characters' pixels), no shadows."""
    from anima_app.render.scene_render import clip_planes

    hr, sr, chars = gfx
    near, far = clip_planes(pose.eye, sr.bounds)
    cam = pose.view(hr.target.aspect, near=near, far=far)
    bare = hr.render(sr.frame_view(cam, shadows=False))
    img = hr.render(sr.frame_view(cam, shadows=False, characters=chars.frame(views)))
    mask = np.abs(img.astype(int) - bare.astype(int)).sum(axis=2) > 24
    return img, mask


def project(pose: CameraPose, points_ws) -> np.ndarray:
    """(n, 2) pixel positions (x right, y down) of world points in a SIZE frame."""
    w, h = SIZE
    view = pose.view(w / h)
    p = np.c_[np.asarray(points_ws, float), np.ones(len(points_ws))] @ view.view_proj.T
    ndc = p[:, :2] / p[:, 3:4]
    return np.c_[(ndc[:, 0] + 1) * 0.5 * w, (1 - ndc[:, 1]) * 0.5 * h]


def joints_ws(session, names) -> np.ndarray:
    v = session.character_views()[0]
    sk = session.animation.model.skeleton
    idx = [sk.index(n) for n in names]
    return (v.world @ v.joints_ms[idx])[:, :3, 3]


def near_mask(mask, xy, r: int = 6) -> int:
    """How many character pixels within ``r`` of pixel ``xy``."""
    x, y = int(round(xy[0])), int(round(xy[1]))
    return int(mask[max(y - r, 0):y + r + 1, max(x - r, 0):x + r + 1].sum())


def test_third_person_behind_the_stairs_sees_the_character(scene, world, gfx):
    """North of the straight stairs looking north and up: the orbit at its full distance is
    inside the stairs and shows none of the character; pulled in, the character fills the
    middle of the frame."""
    s = GameSession(scene, world=world, spawn=((-14.3, 0.0, -13.2), 0.0), animation=player_animation(scene, world))
    s.run(Script().pitch(1, 22.0).build(), 30)
    assert s.camera.blocked
    pose = s.camera_pose()
    _, mask = render(gfx, pose, s.character_views())
    frac = mask.mean()
    assert frac > 0.03, f"only {frac:.3%} of the frame is the character"
    ys, xs = np.nonzero(mask)
    assert abs(xs.mean() - SIZE[0] / 2) < 0.15 * SIZE[0], "the character is in the middle"
    neck = project(pose, joints_ws(s, ["Neck"]))[0]      # close up: the head and shoulders
    assert near_mask(mask, neck) > 20
    # the same orbit not pulled in: behind the stairs' risers, the character is hidden
    cam = s.camera
    pivot = s.player_position + np.array([0.0, cam.settings.pivot_height, 0.0])
    far_eye = pivot - look_direction(cam.yaw, cam.pitch) * cam.settings.distance
    _, hidden = render(gfx, CameraPose(far_eye, pivot, pose.fov_deg, THIRD_PERSON), s.character_views())
    assert hidden.mean() < 0.1 * frac, "the unpulled camera would not see the character"


def test_f1_views_each_show_what_they_should(scene, world, gfx):
    s = GameSession(scene, world=world, spawn=((2.0, 0.0, -5.0), 0.0), animation=player_animation(scene, world))
    inputs = Script().hold("W", 0, 20).press(30, "F1").press(60, "F1").press(90, "F1").build()
    shots = {}
    for t in (25, 55, 85, 115):
        s.run(inputs, t - s.steps)
        pose = s.camera_pose()
        img, mask = render(gfx, pose, s.character_views())
        shots.setdefault(pose.mode, []).append((img, mask, pose, s.character_views()))
    assert [m for m in shots] == [THIRD_PERSON, FIRST_PERSON, FOOT_VIEW]
    assert len(shots[THIRD_PERSON]) == 2, "F1 a third time returns to third person"
    # third person: the whole character, head to boots, in the middle
    for _img, mask, _pose, _ in shots[THIRD_PERSON]:
        ys, xs = np.nonzero(mask)
        assert mask.mean() > 0.01 and abs(xs.mean() - SIZE[0] / 2) < 0.1 * SIZE[0]
        assert ys.max() - ys.min() > 0.3 * SIZE[1], "tall in the frame: head to boots"
    # first person: the head and hat hidden (else the camera would be inside them)
    img, mask, pose, views = shots[FIRST_PERSON][0]
    assert views[0].hidden_joints, "the head is hidden"
    assert mask.mean() < 0.02, f"{mask.mean():.2%} of the view is the body"
    shown = [CharacterView(v.world, v.joints_ms, (), v.model) for v in views]
    _, with_head = render(gfx, pose, shown)
    assert with_head.mean() > 5 * max(mask.mean(), 1e-3), "without hiding, the head fills the view"
    # the foot view: mostly ground, with both boots in it
    img, mask, pose, views = shots[FOOT_VIEW][0]
    sand = np.array([217, 191, 140])   # the ground's colour (lit, give or take)
    ground = (np.abs(img.astype(int) - sand).sum(axis=2) < 90) & ~mask
    assert ground.mean() > 0.5, f"{ground.mean():.0%} of the foot view is ground"
    feet = project(pose, joints_ws(s, ["LeftFoot", "RightFoot"]))
    for xy in feet:
        assert 0 <= xy[0] < SIZE[0] and 0 <= xy[1] < SIZE[1], "both boots in the frame"
        assert near_mask(mask, xy) > 20, "a boot is drawn there"
    # and the view is low: the horizon is above the frame's middle or out of it
    assert pose.eye[1] - s.player_position[1] < 0.8
