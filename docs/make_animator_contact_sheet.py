"""Render docs/images/animator_contact_sheet.png: the player (cowboy.glb) posed by the
animator (scenes/animators/player.json) in the situations issue 5 asks to look at.

    python docs/make_animator_contact_sheet.py [out.png]

Until ``anima shot`` exists this uses a small CPU rasteriser (pillow): the skinned mesh
(anima_app.anim.skinning, the GPU shader's reference), flat Lambert shading of the vertex
colours, triangles drawn far to near. Each panel plays the controller for 1.5 s at fixed
parameters and shows the last frame, from the character's front-left, with the clip
weights' state name and the speed underneath.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from anima_app.anim.animator import AnimatorGroup  # noqa: E402
from anima_app.anim.bank import ClipBank  # noqa: E402
from anima_app.anim.controller import AnimatorDef  # noqa: E402
from anima_app.anim.skinning import skin_positions, skinning_matrices  # noqa: E402
from anima_app.assets.gltf import load_gltf  # noqa: E402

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


def render(world_pos: np.ndarray, tris: np.ndarray, colors: np.ndarray) -> Image.Image:
    """Orthographic view from the front-left (+Z, +X), +Y up."""
    yaw = np.radians(35.0)
    right = np.array([np.cos(yaw), 0.0, -np.sin(yaw)])
    fwd = np.array([np.sin(yaw), 0.0, np.cos(yaw)])  # toward the viewer
    up = np.array([0.0, 1.0, 0.0])
    scale = H / 2.1
    x = world_pos @ right * scale + W / 2
    y = H - 20 - world_pos @ up * scale
    z = world_pos @ fwd
    img = Image.new("RGB", (W, H), (236, 232, 222))
    draw = ImageDraw.Draw(img)
    v = world_pos[tris]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    light = np.array([0.3, 0.8, 0.55])
    light /= np.linalg.norm(light)
    facing = n @ fwd > 0.0
    shade = 0.35 + 0.65 * np.clip(n @ light, 0.0, 1.0)
    col = colors[tris].mean(axis=1)[:, :3] ** (1 / 2.2)  # linear -> sRGB, roughly
    rgb = np.clip(col * shade[:, None] * 255.0, 0, 255).astype(int)
    order = np.argsort(z[tris].mean(axis=1))
    for t in order:
        if not facing[t]:
            continue
        a, b, c = tris[t]
        draw.polygon([(x[a], y[a]), (x[b], y[b]), (x[c], y[c])], fill=tuple(rgb[t]))
    draw.line([(0, H - 20), (W, H - 20)], fill=(150, 140, 120))
    return img


def main(out: Path) -> None:
    model = load_gltf(ROOT / "scenes/characters/cowboy.glb")
    prim = model.primitives[0]
    skin = model.skins[prim.skin]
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
    tris = prim.indices.reshape(-1, 3).astype(np.intp)
    sheet = Image.new("RGB", (W * 3, (H + 30) * 3), (255, 255, 255))
    for i, p in enumerate(PANELS):
        sk = skinning_matrices(g.model_matrices[i], skin)
        pos = skin_positions(sk, prim.positions.astype(np.float64), prim.joints, prim.weights)
        img = render(pos, tris, prim.colors)
        d = ImageDraw.Draw(img)
        state = g.state_name(i, 0)
        aims = [la for la, k in (("L", 1), ("R", 2)) if g.layer_weights[i, k] > 0.5]
        d.text((8, 8), f"{p[0]}", fill=(20, 20, 20))
        d.text((8, 22), f"state {state}" + (f", aim {'+'.join(aims)}" if aims else ""), fill=(60, 60, 60))
        sheet.paste(img, ((i % 3) * W, (i // 3) * (H + 30)))
    out.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(out)
    print(out)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs/images/animator_contact_sheet.png")
