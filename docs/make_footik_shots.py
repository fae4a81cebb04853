"""Foot-view shots of the player with and without foot IK (thesis figs. 7.8-7.10).

    python docs/make_footik_shots.py [--size 640x480] [--out docs/images]

For each place (across the two crates, at the ledge's edge, across a stair riser) a game
session (``GameSession`` + ``CharacterAnimation``) puts the player there, standing, lets it
settle for 1 s and renders a low view of the feet from the front headless (EGL, the
skinned-character renderer) three times: method none (FK), method full, and the debug lines of full alone
(the casts, the boxes at their hits, the turned mid-foot box, ankle targets, knee hints,
hips offset; the character left out, since its boots hide most of them). Writes one strip per place:
``footik_shot_<place>.png``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

PLACES = {  # feet (x, y, z), yaw degrees (facing +Z puts the left foot at +X), camera offset
    "boxes": ((6.0, 0.2, 0.0), 0.0, (0.35, 0.3, 1.25)),  # left foot on the 12 cm crate, right on the 20 cm one
    "ledge": ((-12.0, 0.3, 10.0), 0.0, (0.6, 0.2, 1.3)),  # left foot over the 30 cm drop
    "stairs": ((-17.4, 0.51, -15.0), 0.0, (-0.7, 0.2, 1.2)),  # left foot a riser (17 cm) above the right
}


def shot(hr, scene_render, scene, world, place, method, debug, frames=60):
    from anima_app.game.animation import CharacterAnimation
    from anima_app.game.camera import CameraMode
    from anima_app.game.session import GameSession
    from anima_app.input import InputState
    from anima_app.render.scene_render import clip_planes
    from anima_app.render.skinned import CharacterRenderer

    feet, yaw, offset = PLACES[place]
    anim = CharacterAnimation(world)
    anim.add("characters/cowboy.glb", "animators/player.json", method=method)
    anim.debug = debug
    if debug:  # a locked foot reuses its ground and casts nothing: cast every frame to show the casts
        anim.settings(0).set("/beyond/castReuse", False)
    s = GameSession(scene, world=world, animation=anim, spawn=(np.array(feet), yaw),
                    camera_mode=CameraMode.FOOT_VIEW)
    for _ in range(frames):
        s.step(InputState())
    from anima_app.render.camera import CameraView

    f = np.asarray(feet, dtype=np.float64)
    f[1] = s.player_position[1]
    eye = f + np.array(offset)  # in front of the feet, low
    near, far = clip_planes(eye, scene_render.bounds)
    cam = CameraView.look(eye, f + np.array([0.0, 0.12, 0.0]), fov_y_deg=40.0, aspect=hr.target.aspect,
                          near=0.05, far=far)
    chars = CharacterRenderer(hr.renderer).frame(s.character_views(1.0))
    kw = {"characters": [] if debug else chars}  # the debug panel: the lines alone (the boots hide them)
    if debug:
        lines, colors = anim.debug_lines()
        kw["lines"], kw["line_colors"] = lines, colors
    return hr.render(scene_render.frame_view(cam, **kw))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--out", default=str(ROOT / "docs" / "images"))
    ap.add_argument("--places", default=",".join(PLACES))
    a = ap.parse_args(argv)
    from anima_app.physics.world import PhysicsWorld
    from anima_app.render.offscreen import HeadlessRenderer, save_png
    from anima_app.render.scene_render import SceneRender
    from anima_app.scene import load_scene

    w, h = (int(v) for v in a.size.split("x"))
    scene = load_scene(ROOT / "scenes" / "test_scene.json")
    world = PhysicsWorld.from_scene(scene)
    with HeadlessRenderer((w, h), 4) as hr:
        scene_render = SceneRender.upload(hr.renderer, scene)
        for place in a.places.split(","):
            imgs = [shot(hr, scene_render, scene, world, place, m, d)
                    for m, d in (("none", False), ("full", False), ("full", True))]
            strip = np.full((h, 3 * w + 8, 3), 24, np.uint8)
            for k, img in enumerate(imgs):
                strip[:, k * (w + 4):k * (w + 4) + w] = img[..., :3]
            p = save_png(strip, Path(a.out) / f"footik_shot_{place}.png")
            print("wrote", p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
