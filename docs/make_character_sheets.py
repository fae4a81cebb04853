"""Render docs/images/characters_turntable_<name>.png: each authored character at rest, mid-walk,
mid-run and aiming right, four views each, through the program's own renderer (the same
path as ``anima shot --character FILE --clip NAME --time T --turntable``).

    python docs/make_character_sheets.py [out_dir]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from anima_app.commands.shot_character import find_clip, load_character, render_character  # noqa: E402

CHARACTERS = ("cowboy", "townswoman", "oldman", "bandit")
POSES = (("rest", None, 0.0), ("Walk", "Walk", 0.5), ("Run", "Run", 0.5), ("AimRight", "AimRight", 0.5))
VIEW = (240, 360)
LABEL = 16


def sheet(name: str) -> Image.Image:
    path = ROOT / "scenes" / "characters" / f"{name}.glb"
    model = load_character(str(path))
    rows = []
    for label, clip_name, frac in POSES:
        clip = find_clip(model, clip_name, str(path)) if clip_name else None
        t = frac * clip.duration if clip is not None else 0.0
        shot = render_character(model, clip, t, VIEW, turntable=True)
        img = Image.new("RGB", (shot.rgb.shape[1], shot.rgb.shape[0] + LABEL), (255, 255, 255))
        img.paste(Image.fromarray(np.ascontiguousarray(shot.rgb)), (0, LABEL))
        ImageDraw.Draw(img).text((4, 2), f"{name} {label}" + (f" at {t:.2f} s" if clip else ""), fill=(0, 0, 0))
        rows.append(img)
    out = Image.new("RGB", (rows[0].width, sum(r.height for r in rows)), (255, 255, 255))
    y = 0
    for r in rows:
        out.paste(r, (0, y))
        y += r.height
    return out


def main(out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    for name in CHARACTERS:
        p = out_dir / f"characters_turntable_{name}.png"
        sheet(name).save(p)
        print(p)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "images")
