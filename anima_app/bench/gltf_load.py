"""``anima bench gltf-load``: how long loading a glTF file takes, and CPU-skinning one pose.

For each file (default: the third-party characters in ``../shared/assets/external``,
``$ANIMA_SHARED`` or ``/work/shared``): the median and p95 of ``load_gltf`` over
``--repeats`` runs, and the median time of posing the first clip at mid-clip and
CPU-skinning every skinned primitive (the reference path the GPU skinning is checked
against). Draco files are loaded with ``skip_meshes``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from ..anim.skinning import pose_model, posed_positions
from ..assets.gltf import load_gltf
from ..errors import AnimaError
from .timing import format_table, repeat_timed, summary_ms


def _default_files() -> list[Path]:
    here = Path(__file__).resolve().parents[2]
    roots = [here.parent / "shared"]
    if os.environ.get("ANIMA_SHARED"):
        roots.append(Path(os.environ["ANIMA_SHARED"]))
    roots.append(Path("/work/shared"))
    for r in roots:
        ext = r / "assets" / "external"
        if ext.is_dir():
            return sorted(p for p in ext.iterdir() if p.suffix in (".gltf", ".glb"))
    raise AnimaError(f"no glTF files given and none found under {[str(r) for r in roots]}")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="*", type=Path,
                        help="glTF / GLB files (default: the shared characters)")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per file (default 5)")


def run(args: argparse.Namespace) -> dict:
    files = args.files or _default_files()
    if args.repeats < 1:
        raise AnimaError("--repeats must be at least 1")
    rows, figures = [], {}
    for f in files:
        skip = "draco" in f.name.lower()
        model = load_gltf(f, skip_meshes=skip)
        load = summary_ms(repeat_timed(lambda f=f, skip=skip: load_gltf(f, skip_meshes=skip),
                                       repeats=args.repeats, warmup=1))
        clip = model.clips[0] if model.clips else None
        t = 0.5 * clip.duration if clip is not None else 0.0
        skinned = [p for p in model.primitives if p.skin is not None]

        def pose_and_skin(model=model, clip=clip, t=t, skinned=skinned):
            world = pose_model(model, clip, t)
            return [posed_positions(model, p, world) for p in skinned]

        skin = summary_ms(repeat_timed(pose_and_skin, repeats=max(args.repeats, 10), warmup=2))
        verts = int(sum(p.positions.shape[0] for p in skinned))
        size_kib = f.stat().st_size / 1024
        rows.append([f.name, round(size_kib), model.skeleton.num_joints, len(model.clips), verts,
                     load["median_ms"], load["p95_ms"], skin["median_ms"]])
        figures[f.name] = {"load_median_ms": load["median_ms"], "load_p95_ms": load["p95_ms"],
                           "pose_and_skin_median_ms": skin["median_ms"], "skinned_vertices": verts,
                           "file_kib": float(np.round(size_kib, 1))}
    print(format_table(["file", "KiB", "nodes", "clips", "skinned verts", "load median ms", "load p95 ms",
                        "pose+skin median ms"], rows))
    return figures
