"""``anima check-asset FILE``: inspect and validate a glTF / GLB file.

Prints the skins and their joints, the clips (duration, channels, interpolation, curves),
the meshes (primitives, vertices, triangles, attributes) and every problem the loader
repaired; exits with status 2 and the AssetError message when the file is refused.

``--pose CLIP --times 0,0.5 --json`` prints, for each time, every skin's joints with their
glTF node index, world matrix and skinning matrix (16 numbers, column-major, like the
three.js reference poses), every node's world matrix and the skinned world positions of
vertices 0, 10 and 100 of each skinned primitive, so that our poses can be compared with
another implementation's. CLIP is a clip name or index.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from ..anim.clip import sample_clip
from ..anim.pose import Pose
from ..anim.skinning import pose_model, posed_positions, skinning_matrices
from ..assets.gltf import load_gltf
from ..errors import AnimaError

CONVENTIONS = {
    "matrices": "column-major, 16 numbers (m[12..14] = translation)",
    "world": "joint node world matrix in scene space (the glTF scene root is the identity)",
    "skinning": "world matrix of the joint @ its inverse bind matrix",
    "local_rotation": "quaternion [x, y, z, w]",
    "skinned_world": "sum_k w_k * skinning_k * v (weights renormalised, 4 largest influences)",
    "sampling": "exact glTF sampling at t, no looping; the end values hold before the first and after "
                "the last key",
}
SAMPLE_VERTICES = (0, 10, 100)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="a .gltf or .glb file")
    parser.add_argument("--pose", metavar="CLIP", default=None,
                        help="pose the model with this clip (name or index) at --times")
    parser.add_argument("--times", type=_times, default=[0.0],
                        help="comma-separated times in seconds (default 0)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.add_argument("--skip-meshes", action="store_true",
                        help="read skeleton, skins and clips only (e.g. for Draco-compressed meshes)")
    parser.add_argument("--merge-animations", action="store_true", help="play all animations as one clip")


def _times(text: str) -> list[float]:
    try:
        out = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"times must be comma-separated numbers, got {text!r}") from None
    if not out or not all(np.isfinite(out)):
        raise argparse.ArgumentTypeError(f"times must be finite numbers, got {text!r}")
    return out


def run(args: argparse.Namespace) -> int:
    model = load_gltf(args.file, merge_animations=args.merge_animations, skip_meshes=args.skip_meshes)
    if args.pose is not None:
        ci = find_clip(model, args.pose)
        report = pose_report(model, ci, args.times)
        if args.json:
            print(json.dumps(report))
        else:
            _print_pose(report)
        return 0
    info = summary(model)
    if args.json:
        print(json.dumps(info))
    else:
        _print_summary(info)
    return 0


def find_clip(model, key: str) -> int:
    """Index of the clip named ``key``, or ``key`` read as an index."""
    for i, c in enumerate(model.clips):
        if c.name == key:
            return i
    if key.lstrip("-").isdigit() and 0 <= int(key) < len(model.clips):
        return int(key)
    names = ", ".join(f"{i}: {c.name!r}" for i, c in enumerate(model.clips)) or "none"
    raise AnimaError(f"{model.source}: no clip {key!r} (clips: {names})")


def _cm(m: np.ndarray) -> list[float]:
    return [float(x) for x in np.asarray(m, np.float64).T.reshape(16)]


def summary(model) -> dict:
    """What check-asset prints, as a JSON-ready dict."""
    skel = model.skeleton
    node = skel.node_index
    skins = []
    for si, sk in enumerate(model.skins):
        skins.append({
            "index": si, "name": sk.name, "joint_count": int(len(sk.joints)),
            "skeleton_node": int(node[sk.skeleton_root]) if sk.skeleton_root >= 0 else None,
            "joints": [{"joint": k, "node": int(node[j]), "name": skel.names[j],
                        "parent": skel.names[skel.parents[j]] if skel.parents[j] >= 0 else None}
                       for k, j in enumerate(sk.joints.tolist())],
        })
    clips = []
    for ci, c in enumerate(model.clips):
        clips.append({
            "index": ci, "name": c.name, "duration": c.duration, "start": c.start,
            "channels": len(c.tracks), "interpolations": sorted({t.interpolation for t in c.tracks}),
            "paths": {p: sum(t.path == p for t in c.tracks) for p in ("translation", "rotation", "scale")},
            "curves": [cu.name for cu in c.curves], "cyclic": c.cyclic, "nominal_speed": c.nominal_speed,
            "frame_rate": c.frame_rate,
        })
    meshes = []
    for p in model.primitives:
        present = (("NORMAL", p.normals), ("TEXCOORD_0", p.uvs), ("COLOR_0", p.colors),
                   ("JOINTS_0", p.joints), ("WEIGHTS_0", p.weights))
        attrs = ["POSITION"] + [a for a, v in present if v is not None]
        meshes.append({"name": p.name, "mesh": p.mesh_index, "primitive": p.primitive_index,
                       "node": int(node[p.node]), "node_name": skel.names[p.node], "skin": p.skin,
                       "vertices": int(p.positions.shape[0]), "triangles": int(p.indices.size // 3),
                       "attributes": attrs, "material": p.material})
    return {
        "file": str(model.source), "nodes": skel.num_joints,
        "roots": [skel.names[i] for i in np.nonzero(skel.parents < 0)[0]],
        "skins": skins, "clips": clips, "meshes": meshes,
        "materials": [{"name": m.name, "base_color": [float(x) for x in m.base_color], "texture": m.texture,
                       "sampler": dataclasses.asdict(m.sampler) if m.texture is not None else None}
                      for m in model.materials],
        "images": [list(im.shape) for im in model.images],
        "extras": model.extras, "problems": list(model.warnings),
    }


def pose_report(model, clip_index: int | None, times) -> dict:
    """World / skinning matrices of every skin joint, node world matrices and sample skinned
    vertices, at each of ``times`` of clip ``clip_index`` (None: rest pose)."""
    skel = model.skeleton
    node = skel.node_index
    clip = None if clip_index is None else model.clips[clip_index]
    times = [float(t) for t in times]
    world = pose_model(model, clip, np.asarray(times))  # (T, J, 4, 4)
    local = sample_clip(clip, skel, times) if clip is not None else Pose.rest(skel, (len(times),))
    poses = []
    for ti, t in enumerate(times):
        W = world[ti]
        skins = []
        for si, sk in enumerate(model.skins):
            S = skinning_matrices(W, sk)
            skins.append({"skin": si, "joints": [
                {"joint": k, "node": int(node[j]), "name": skel.names[j], "world": _cm(W[j]),
                 "skinning": _cm(S[k]),
                 "local": {"translation": local.translations[ti, j].tolist(),
                           "rotation": local.rotations[ti, j].tolist(),
                           "scale": local.scales[ti, j].tolist()}}
                for k, j in enumerate(sk.joints.tolist())]})
        verts = []
        for p in model.primitives:
            if p.skin is None:
                continue
            pos = posed_positions(model, p, W)
            for v in SAMPLE_VERTICES:
                if v < pos.shape[0]:
                    verts.append({"node": int(node[p.node]), "mesh": p.mesh_index,
                                  "primitive": p.primitive_index, "skin": p.skin, "vertex": v,
                                  "skinned_world": pos[v].tolist()})
        poses.append({"time": t, "skins": skins,
                      "nodes": [{"node": int(node[j]), "name": skel.names[j], "world": _cm(W[j])}
                                for j in range(skel.num_joints)],
                      "vertices": verts})
    return {
        "model": Path(str(model.source)).name,
        "clip": None if clip is None else {"index": clip_index, "name": clip.name, "duration": clip.duration,
                                           "start": clip.start},
        "conventions": CONVENTIONS,
        "skins": [{"index": si, "name": sk.name, "joint_count": int(len(sk.joints)),
                   "joints": [{"joint": k, "node": int(node[j]), "name": skel.names[j]}
                              for k, j in enumerate(sk.joints.tolist())]}
                  for si, sk in enumerate(model.skins)],
        "warnings": list(model.warnings),
        "poses": poses,
    }


def _print_summary(info: dict) -> None:
    print(f"{info['file']}")
    print(f"  nodes: {info['nodes']} (roots: {', '.join(info['roots']) or 'none'})")
    print(f"  skins: {len(info['skins'])}")
    for s in info["skins"]:
        root = f", skeleton node {s['skeleton_node']}" if s["skeleton_node"] is not None else ""
        print(f"    #{s['index']} {s['name']}: {s['joint_count']} joints{root}")
        for j in s["joints"]:
            print(f"      {j['joint']:3d}  node {j['node']:4d}  {j['name']}  (parent: {j['parent'] or '-'})")
    print(f"  clips: {len(info['clips'])}")
    for c in info["clips"]:
        curves = f", curves {', '.join(c['curves'])}" if c["curves"] else ""
        meta = (["cyclic"] if c["cyclic"] else []) \
            + ([f"{c['nominal_speed']:g} m/s"] if c["nominal_speed"] else []) \
            + ([f"{c['frame_rate']:g} fps"] if c["frame_rate"] else [])
        curves += f" [{', '.join(meta)}]" if meta else ""
        start = f" (keys from {c['start']:.4g} s)" if c["start"] > 0 else ""
        print(f"    #{c['index']} {c['name']}: {c['duration']:.4g} s{start}, {c['channels']} channels "
              f"({', '.join(f'{k} {v}' for k, v in c['paths'].items() if v)}), "
              f"{'/'.join(c['interpolations']) or '-'}{curves}")
    nv = sum(m["vertices"] for m in info["meshes"])
    nt = sum(m["triangles"] for m in info["meshes"])
    print(f"  meshes: {len(info['meshes'])} primitives, {nv} vertices, {nt} triangles")
    for m in info["meshes"]:
        skin = f"skin #{m['skin']}" if m["skin"] is not None else f"rigid on {m['node_name']}"
        print(f"    {m['name']} (mesh {m['mesh']}, primitive {m['primitive']}): {m['vertices']} vertices, "
              f"{m['triangles']} triangles, {skin}; {', '.join(m['attributes'])}")
    print(f"  materials: {len(info['materials'])}, images: {len(info['images'])}")
    print(f"  problems: {len(info['problems'])}" + ("" if info["problems"] else " (none)"))
    for p in info["problems"]:
        print(f"    - {p}")


def _print_pose(report: dict) -> None:
    clip = report["clip"]
    print(f"{report['model']}: {'rest pose' if clip is None else clip['name']}")
    for p in report["poses"]:
        print(f"  t = {p['time']:g} s")
        for n in p["nodes"]:
            w = n["world"]
            print(f"    node {n['node']:4d} {n['name']:<32s} at ({w[12]: .5f}, {w[13]: .5f}, {w[14]: .5f})")
