"""``anima build-assets``: write the authored characters as GLB files.

    anima build-assets                      # scenes/characters/{cowboy,townswoman,oldman,bandit}.glb
    anima build-assets --out DIR --only cowboy
    anima build-assets --report [--json]    # also measure them (foot slide, sections, ...)

The output is deterministic: building twice gives byte-identical files.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..errors import AnimaError


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default=None, help="output folder (default: scenes/characters)")
    parser.add_argument("--only", nargs="+", default=None, metavar="NAME", help="build only these characters")
    parser.add_argument("--report", action="store_true", help="measure each character and print the figures")
    parser.add_argument("--json", action="store_true", help="with --report: print the figures as one JSON object")


def run(args: argparse.Namespace) -> int:
    from ..assets.characters.build import build_character
    from ..assets.characters.roster import CHARACTERS
    from ..resources import scenes_dir

    try:
        from ..assets.gltf import write_glb
    except ImportError as exc:  # the glTF writer is part of the package once merged
        raise AnimaError(f"build-assets: the glTF writer (anima_app.assets.gltf) is not available: {exc}") from None
    names = args.only or list(CHARACTERS)
    unknown = [n for n in names if n not in CHARACTERS]
    if unknown:
        raise AnimaError(f"build-assets: unknown character(s) {unknown}; known: {sorted(CHARACTERS)}")
    out = Path(args.out) if args.out else scenes_dir() / "characters"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise AnimaError(f"build-assets: cannot create the output folder {out}: {exc.strerror or exc}") from None
    figures = {}
    for name in names:
        built = build_character(CHARACTERS[name])
        path = out / f"{name}.glb"
        try:
            write_glb(built.model, path)
        except OSError as exc:
            raise AnimaError(f"build-assets: cannot write {path}: {exc.strerror or exc}") from None
        print(f"wrote {path} ({path.stat().st_size} bytes, {built.mesh.num_triangles} triangles, "
              f"{len(built.model.skins[0].joints)} bones, {len(built.model.clips)} clips)")
        if args.report:
            from ..assets.characters.report import character_report

            figures[name] = character_report(built)
            if not args.json:
                print(_format(figures[name]))
    if args.report and args.json:
        print(json.dumps(figures, sort_keys=True))
    return 0


def _format(fig: dict) -> str:
    lines = [f"  triangles {fig['triangles']}, bones {fig['bones']}, vertices {fig['vertices']}"]
    for clip, sl in fig["foot_slide_mm"].items():
        lines.append(f"  {clip:13s} slide L {sl['Left']:.2f} mm  R {sl['Right']:.2f} mm  "
                     f"(hips {fig['hips_drop_cm'][clip]:.1f} cm below rest)")
    for limb, rows in fig["sections"].items():
        cells = ", ".join(f"{r['where']} {r['distance_cm']:.1f} cm: {r['ratio']:.2f}" for r in rows)
        lines.append(f"  {limb} at 120 deg: {cells}")
    if fig.get("skirt"):
        s = fig["skirt"]
        lines.append(f"  skirt over Walk: max edge ratio {s['max_edge_ratio']:.3f}, "
                     f"min {s['min_edge_ratio']:.3f}, inverted {s['inverted_triangles']}")
    return "\n".join(lines)
