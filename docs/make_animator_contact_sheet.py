"""Render docs/images/animator_contact_sheet.png: the player (cowboy.glb) posed by the
animator (scenes/animators/player.json) in the situations issue 5 asks to look at.

    python docs/make_animator_contact_sheet.py [out.png]

Each panel plays the controller for 1.5 s at fixed parameters and renders the last frame
through the program's own renderer (the GPU-skinned characters of ``anima shot
--character``: EGL, sun shadow, sky), from the character's front-left, labelled with the
situation and the base layer's state.
"""

from __future__ import annotations

import sys
from pathlib import Path

from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from anima_app.anim.animator import AnimatorGroup  # noqa: E402
from anima_app.anim.bank import ClipBank  # noqa: E402
from anima_app.anim.controller import AnimatorDef  # noqa: E402
from anima_app.assets.gltf import load_gltf  # noqa: E402
from anima_app.commands.shot_character import (  # noqa: E402
    _View,
    character_camera,
    ground_plane,
    yaw_matrix,
)
from anima_app.render.frame import Environment, FrameView  # noqa: E402
from anima_app.render.offscreen import HeadlessRenderer  # noqa: E402
from anima_app.render.skinned import CharacterRenderer  # noqa: E402

PANELS = [  # (label, speed, velocity_x, velocity_z, aim_left, aim_right)
    ("standing 0 m/s", 0.0, 0.0, 0.0, False, False),
    ("walk 0.6 m/s", 0.6, 0.0, 0.6, False, False),
    ("walk 1.4 m/s", 1.4, 0.0, 1.4, False, False),
    ("walk-run 2.2 m/s", 2.2, 0.0, 2.2, False, False),
    ("sprint 4 m/s", 4.0, 0.0, 4.0, False, False),
    ("backward 1 m/s", 1.0, 0.0, -1.0, False, False),
    ("strafe left 0.85 m/s", 0.85, 0.85, 0.0, False, False),
    ("aim left", 0.0, 0.0, 0.0, True, False),
    ("aim right", 0.0, 0.0, 0.0, False, True),
]
W, H = 300, 420


def main(out: Path) -> None:
    model = load_gltf(ROOT / "scenes/characters/cowboy.glb")
    bank = ClipBank.build(model.clips, model.skeleton)
    defn = AnimatorDef.load(ROOT / "scenes/animators/player.json")
    g = AnimatorGroup(defn, bank, len(PANELS))
    g.set_float("speed", [p[1] for p in PANELS])
    g.set_float("velocity_x", [p[2] for p in PANELS])
    g.set_float("velocity_z", [p[3] for p in PANELS])
    g.set_bool("aim_left", [p[4] for p in PANELS])
    g.set_bool("aim_right", [p[5] for p in PANELS])
    for _ in range(90):
        g.update(1.0 / 60.0)
    sheet = Image.new("RGB", (W * 3, H * 3), (255, 255, 255))
    env = Environment()
    with HeadlessRenderer((W, H), 4) as hr:
        ground = hr.renderer.upload_static([ground_plane(250.0)])
        chars = CharacterRenderer(hr.renderer)
        camera = character_camera(0.55, 1.85, hr.target.aspect)
        world = yaw_matrix(-35.0)
        for i, p in enumerate(PANELS):
            fv = FrameView(camera=camera, environment=env, static=ground, ground_height=0.0, shadows=True,
                           characters=chars.frame([_View(world, g.model_matrices[i], (), model)]))
            img = Image.fromarray(hr.render(fv))
            d = ImageDraw.Draw(img)
            state = g.state_name(i, 0)
            aims = [la for la, k in (("L", 1), ("R", 2)) if g.layer_weights[i, k] > 0.5]
            d.text((8, 8), f"{p[0]}", fill=(20, 20, 20))
            d.text((8, 22), f"state {state}" + (f", aim {'+'.join(aims)}" if aims else ""), fill=(60, 60, 60))
            sheet.paste(img, ((i % 3) * W, (i // 3) * H))
        chars.release()
        ground.release()
    out.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(out)
    print(out)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs/images/animator_contact_sheet.png")
