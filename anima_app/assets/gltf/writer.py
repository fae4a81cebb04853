"""``write_glb``: a runtime ``Model`` to a GLB file that the Khronos glTF-Validator accepts
with 0 errors and 0 warnings.

Layout of what is written:

- nodes 0..J-1 are the skeleton's joints in skeleton order (TRS, default values left out),
  children from ``parents``, the roots in scene 0 (the default scene);
- every skin is written with its joints and inverse bind matrices (``skeleton`` when set);
- rigid primitives become one mesh on their own node (they follow it); skinned primitives
  become one mesh per (skin, node) on a new root node without transform that carries the
  skin (glTF ignores a skinned mesh node's transform; putting it elsewhere draws warnings);
- each clip is an animation; its float curves are ``weights`` channels of curve-helper
  nodes and its metadata is in ``animation.extras.anima`` (see ``curves.py``);
- ``Model.extras`` is the root ``extras``; materials keep base colour factor, texture
  (the image as PNG, with its sampler), alpha mode and double-sidedness.

Data is cleaned to what the validator demands: unit quaternions (CUBICSPLINE rotation
values too; tangents are kept), unit normals, skin weights summing to 1 in float32 with
joint 0 wherever the weight is 0 and duplicate joints of a vertex merged, exact min / max
on positions and key times. Key-time arrays shared by several tracks are written once.
What cannot be written (non-JSON extras, an empty clip, two tracks on one joint property,
a skin whose joints have no common root)
is an ``AssetError`` naming the output file and the JSON pointer it would have had.
"""

from __future__ import annotations

import io
import json
import math
import struct
from pathlib import Path

import numpy as np

from ...errors import AssetError
from ...mathx import quat
from ..model import MAG_FILTERS, MIN_FILTERS, REPEAT, WRAP_MODES, Model, TextureSampler
from .curves import CLIP_KEY, CURVE_KEY
from .document import CHUNK_BIN, CHUNK_JSON, GLB_MAGIC

GENERATOR = "7S-Anima glTF writer"
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
FLOAT, UBYTE, USHORT, UINT = 5126, 5121, 5123, 5125
_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}


class _Builder:
    """Accumulates the BIN chunk, buffer views and accessors."""

    def __init__(self):
        self.chunks: list[bytes] = []
        self.size = 0
        self.views: list[dict] = []
        self.accessors: list[dict] = []
        self._dedupe: dict[bytes, int] = {}

    def view(self, data: bytes, target: int | None = None) -> int:
        pad = (-self.size) % 4
        if pad:
            self.chunks.append(b"\0" * pad)
            self.size += pad
        v = {"buffer": 0, "byteOffset": self.size, "byteLength": len(data)}
        if target is not None:
            v["target"] = target
        self.chunks.append(data)
        self.size += len(data)
        self.views.append(v)
        return len(self.views) - 1

    def accessor(self, a: np.ndarray, component: int, *, target: int | None = None, bounds: bool = False,
                 dedupe: bool = False) -> int:
        """Accessor of (N, C) data (C in 1, 2, 3, 4, 16); matrices are passed column-major flat."""
        dtype = {FLOAT: "<f4", UBYTE: "<u1", USHORT: "<u2", UINT: "<u4"}[component]
        a = np.ascontiguousarray(a, dtype=dtype)
        if component == FLOAT:
            # Round-off noise (|x| < 1e-12, e.g. 7e-19 where an exact build gives 0) differs
            # between numpy builds and CPUs; written as +0 it cannot make builds differ.
            a = np.where(np.abs(a) < 1e-12, np.float32(0.0), a).astype(dtype)
        if a.ndim == 1:
            a = a[:, None]
        raw = a.tobytes()
        key = raw + bytes([a.shape[1], component & 0xFF]) if dedupe else None
        if key is not None and key in self._dedupe:
            return self._dedupe[key]
        acc = {"bufferView": self.view(raw, target), "componentType": component, "count": int(a.shape[0]),
               "type": _TYPES[a.shape[1]]}
        if bounds:
            acc["min"] = [_num(x) for x in a.min(axis=0)]
            acc["max"] = [_num(x) for x in a.max(axis=0)]
        self.accessors.append(acc)
        idx = len(self.accessors) - 1
        if key is not None:
            self._dedupe[key] = idx
        return idx

    def blob(self) -> bytes:
        return b"".join(self.chunks)


def _num(x) -> float | int:
    x = x.item() if hasattr(x, "item") else x
    return int(x) if isinstance(x, int | np.integer) else float(x)


def _trs(node: dict, t, r, s) -> None:
    if np.any(np.asarray(t) != 0.0):
        node["translation"] = [float(v) for v in np.asarray(t, np.float32)]
    q = quat.normalize(np.asarray(r, np.float64))
    if np.any(q != np.array([0.0, 0.0, 0.0, 1.0])):
        node["rotation"] = [float(v) for v in _unit32(q[None])[0]]
    if np.any(np.asarray(s) != 1.0):
        node["scale"] = [float(v) for v in np.asarray(s, np.float32)]


def _unit32(v: np.ndarray) -> np.ndarray:
    """Rows of v normalised, as float32 (zero rows stay zero)."""
    v = np.asarray(v, np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return (v / np.where(n < 1e-20, 1.0, n)).astype(np.float32)


def clean_influences(joints: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Skin influences as the validator wants them: duplicate joints merged, joint 0 where the
    weight is 0, float32 weights whose float32 sum is 1 (the largest absorbs the rounding)."""
    J = np.asarray(joints, np.int64).copy()
    W = np.clip(np.asarray(weights, np.float64), 0.0, None)
    pos = W > 0
    eq = (J[:, :, None] == J[:, None, :]) & pos[:, :, None] & pos[:, None, :]
    earlier = np.tril(eq, k=-1).any(axis=2)
    W = np.where(earlier, 0.0, np.einsum("vij,vj->vi", eq.astype(np.float64), W))
    total = W.sum(axis=1, keepdims=True)
    W = np.where(total > 0, W / np.where(total > 0, total, 1.0), np.array([1.0, 0.0, 0.0, 0.0]))
    J[W <= 0] = 0
    W32 = W.astype(np.float32)
    big = np.argmax(W32, axis=1)
    rows = np.arange(W32.shape[0])
    others = W32.sum(axis=1, dtype=np.float32) - W32[rows, big]
    W32[rows, big] = np.float32(1.0) - others
    return J, W32


def glb_bytes(model: Model, path: str | Path = "<memory>") -> bytes:
    """The GLB file of ``model`` as bytes (see the module docstring for the layout)."""
    path = Path(path)

    def fail(where: str, problem: str) -> AssetError:
        return AssetError(path, where, problem)

    b = _Builder()
    skel = model.skeleton
    J = skel.num_joints
    nodes: list[dict] = []
    for i in range(J):
        n: dict = {"name": skel.names[i]}
        _trs(n, skel.rest_translations[i], skel.rest_rotations[i], skel.rest_scales[i])
        nodes.append(n)
    for i in range(J):
        p = int(skel.parents[i])
        if p >= 0:
            nodes[p].setdefault("children", []).append(i)
    roots = [i for i in range(J) if skel.parents[i] < 0]

    # skins
    top = np.arange(J)
    for i in range(J):  # each joint's root (parents come first)
        if skel.parents[i] >= 0:
            top[i] = top[skel.parents[i]]
    skins = []
    for si, sk in enumerate(model.skins):
        if len(set(top[sk.joints].tolist())) > 1:
            raise fail(f"/skins/{si}/joints", f"skin {sk.name!r} has joints under different roots; glTF "
                                              "requires a common root (give the skeleton one root first)")
        ibm = np.asarray(sk.inverse_bind, np.float64).copy()
        ibm[:, 3, :] = (0.0, 0.0, 0.0, 1.0)
        cm = np.swapaxes(ibm, 1, 2).reshape(-1, 16)  # column-major
        s = {"joints": [int(j) for j in sk.joints], "inverseBindMatrices": b.accessor(cm, FLOAT)}
        if sk.name:
            s["name"] = sk.name
        if sk.skeleton_root >= 0:
            s["skeleton"] = int(sk.skeleton_root)
        skins.append(s)

    # materials and images
    images, textures, materials, samplers = [], [], [], []
    tex_of: dict[tuple, int] = {}      # (image, sampler) -> texture
    image_of: dict[int, int] = {}      # model image -> glTF image
    sampler_of: dict[TextureSampler, int] = {}
    for mi, mat in enumerate(model.materials):
        factor = np.clip(np.asarray(mat.base_color, np.float32).reshape(4), 0.0, 1.0)
        pbr = {"baseColorFactor": [float(c) for c in factor], "metallicFactor": 0.0}  # dielectric
        if mat.texture is not None:
            if not 0 <= mat.texture < len(model.images):
                raise fail(f"/materials/{mi}", f"texture {mat.texture} is not one of the model's "
                                               f"{len(model.images)} images")
            key = (mat.texture, mat.sampler)
            if key not in tex_of:
                if mat.texture not in image_of:
                    png = _png(model.images[mat.texture])
                    images.append({"bufferView": b.view(png), "mimeType": "image/png"})
                    image_of[mat.texture] = len(images) - 1
                tex = {"source": image_of[mat.texture]}
                if mat.sampler != TextureSampler():
                    if mat.sampler not in sampler_of:
                        samplers.append(_sampler_json(mat.sampler, f"/materials/{mi}", fail))
                        sampler_of[mat.sampler] = len(samplers) - 1
                    tex["sampler"] = sampler_of[mat.sampler]
                textures.append(tex)
                tex_of[key] = len(textures) - 1
            pbr["baseColorTexture"] = {"index": tex_of[key]}
        m = {"name": mat.name, "pbrMetallicRoughness": pbr}
        if mat.double_sided:
            m["doubleSided"] = True
        if mat.alpha_mode != "OPAQUE":
            m["alphaMode"] = mat.alpha_mode
        materials.append(m)

    # meshes
    meshes: list[dict] = []
    groups: dict[tuple, list] = {}
    for pi, prim in enumerate(model.primitives):
        groups.setdefault((prim.skin, prim.node), []).append((pi, prim))
    for (skin_i, node_i), prims in groups.items():
        gltf_prims = [_primitive(b, model, pi, prim, fail) for pi, prim in prims]
        meshes.append({"name": prims[0][1].name, "primitives": gltf_prims})
        if skin_i is None:
            if "mesh" in nodes[node_i]:  # pragma: no cover - one group per node
                raise fail(f"/nodes/{node_i}", "node has two meshes")
            nodes[node_i]["mesh"] = len(meshes) - 1
        else:
            if not 0 <= skin_i < len(skins):
                raise fail(f"/meshes/{len(meshes) - 1}",
                           f"primitive uses skin {skin_i}, the model has {len(skins)}")
            nodes.append({"name": prims[0][1].name, "mesh": len(meshes) - 1, "skin": int(skin_i)})
            roots.append(len(nodes) - 1)

    # clips: animations, with curves on helper nodes
    curve_node: dict[str, int] = {}
    for clip in model.clips:
        for c in clip.curves:
            if c.name not in curve_node:
                pos = b.accessor(np.zeros((1, 3)), FLOAT, target=ARRAY_BUFFER, bounds=True)
                disp = b.accessor(np.zeros((1, 3)), FLOAT, target=ARRAY_BUFFER, bounds=True)
                meshes.append({"name": f"curve {c.name}", "weights": [0.0],
                               "primitives": [{"attributes": {"POSITION": pos}, "mode": 0,
                                               "targets": [{"POSITION": disp}]}]})
                nodes.append({"name": c.name, "mesh": len(meshes) - 1, "extras": {CURVE_KEY: c.name}})
                roots.append(len(nodes) - 1)
                curve_node[c.name] = len(nodes) - 1
    animations = [_animation(b, clip, ci, curve_node, J, fail) for ci, clip in enumerate(model.clips)]

    doc: dict = {"asset": {"version": "2.0", "generator": GENERATOR}, "scene": 0,
                 "scenes": [{"nodes": roots} if roots else {"name": model.name}]}
    if model.extras:
        doc["extras"] = _json_safe(model.extras, "/extras", fail)
    for key, val in (("nodes", nodes), ("skins", skins), ("meshes", meshes), ("materials", materials),
                     ("textures", textures), ("samplers", samplers), ("images", images), ("animations", animations)):
        if val:
            doc[key] = val
    blob = b.blob()
    if blob:
        doc["buffers"] = [{"byteLength": len(blob)}]
        doc["bufferViews"] = b.views
        doc["accessors"] = b.accessors
    text = json.dumps(doc, separators=(",", ":"), allow_nan=False).encode("utf-8")
    text += b" " * ((-len(text)) % 4)
    out = [struct.pack("<II", len(text), CHUNK_JSON), text]
    if blob:
        blob += b"\0" * ((-len(blob)) % 4)
        out += [struct.pack("<II", len(blob), CHUNK_BIN), blob]
    body = b"".join(out)
    return GLB_MAGIC + struct.pack("<II", 2, 12 + len(body)) + body


def write_glb(model: Model, path: str | Path) -> Path:
    """Write ``model`` as a GLB file at ``path`` (created or replaced); returns the path."""
    path = Path(path)
    data = glb_bytes(model, path)
    try:
        path.write_bytes(data)
    except OSError as exc:
        raise AssetError(path, "/", f"cannot write the file ({exc.strerror or exc})") from None
    return path


def _sampler_json(s: TextureSampler, where: str, fail) -> dict:
    out = {}
    for key, value, allowed in (("magFilter", s.mag_filter, MAG_FILTERS), ("minFilter", s.min_filter, MIN_FILTERS),
                                ("wrapS", s.wrap_s, WRAP_MODES), ("wrapT", s.wrap_t, WRAP_MODES)):
        if value is None or (value == REPEAT and key.startswith("wrap")):
            continue
        if value not in allowed:
            raise fail(where, f"sampler {key} {value!r} is not one of {list(allowed)}")
        out[key] = int(value)
    return out


def _png(rgba: np.ndarray) -> bytes:
    from PIL import Image

    a = np.ascontiguousarray(rgba, dtype=np.uint8)
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise ValueError(f"image must be (H, W, 3|4) uint8, got {a.shape}")
    buf = io.BytesIO()
    Image.fromarray(a, "RGBA" if a.shape[2] == 4 else "RGB").save(buf, format="PNG")
    return buf.getvalue()


def _primitive(b: _Builder, model: Model, pi: int, prim, fail) -> dict:
    where = f"/primitives/{pi}"
    pos = np.asarray(prim.positions, np.float32).reshape(-1, 3)
    V = pos.shape[0]
    if V == 0:
        raise fail(where, f"primitive {prim.name!r} has no vertices")
    if not np.all(np.isfinite(pos)):
        raise fail(where, f"primitive {prim.name!r} has non-finite positions")
    attrs = {"POSITION": b.accessor(pos, FLOAT, target=ARRAY_BUFFER, bounds=True)}
    if prim.normals is not None:
        attrs["NORMAL"] = b.accessor(_unit32(prim.normals).reshape(V, 3), FLOAT, target=ARRAY_BUFFER)
    if prim.uvs is not None:
        attrs["TEXCOORD_0"] = b.accessor(np.asarray(prim.uvs, np.float32).reshape(V, 2), FLOAT,
                                         target=ARRAY_BUFFER)
    if prim.colors is not None:
        col = np.clip(np.asarray(prim.colors, np.float32).reshape(V, -1), 0.0, 1.0)
        attrs["COLOR_0"] = b.accessor(col, FLOAT, target=ARRAY_BUFFER)
    if prim.skin is not None:
        joints, weights = clean_influences(prim.joints, prim.weights)
        K = len(model.skins[prim.skin].joints)
        if joints.size and int(joints.max()) >= K:
            raise fail(where, f"primitive {prim.name!r} uses joint {int(joints.max())} of a {K}-joint skin")
        attrs["JOINTS_0"] = b.accessor(joints, UBYTE if K <= 256 else USHORT, target=ARRAY_BUFFER)
        attrs["WEIGHTS_0"] = b.accessor(weights, FLOAT, target=ARRAY_BUFFER)
    idx = np.asarray(prim.indices, np.int64).reshape(-1)
    if idx.size % 3 or (idx.size and (idx.min() < 0 or idx.max() >= V)):
        raise fail(where, f"primitive {prim.name!r} has a bad index buffer")
    out = {"attributes": attrs, "mode": 4}
    if idx.size:
        out["indices"] = b.accessor(idx, USHORT if V < 65535 else UINT, target=ELEMENT_ARRAY_BUFFER)
    if prim.material is not None:
        if not 0 <= prim.material < len(model.materials):
            raise fail(where, f"primitive {prim.name!r} uses material {prim.material}, the model has "
                              f"{len(model.materials)}")
        mat = model.materials[prim.material]
        if mat.texture is not None and prim.uvs is None:
            raise fail(where, f"primitive {prim.name!r} has a textured material but no texture coordinates")
        out["material"] = int(prim.material)
    return out


def _keys_output(interp: str, values, tin, tout, rotation: bool) -> np.ndarray:
    v = np.asarray(values, np.float64)
    if v.ndim == 1:
        v = v[:, None]
    if rotation:
        v = _unit32(v).astype(np.float64)
    if interp != "CUBICSPLINE":
        return v
    a = np.asarray(tin, np.float64).reshape(v.shape)
    c = np.asarray(tout, np.float64).reshape(v.shape)
    return np.stack((a, v, c), axis=1).reshape(-1, v.shape[1])  # in, value, out per key


def _animation(b: _Builder, clip, ci: int, curve_node: dict[str, int], J: int, fail) -> dict:
    where = f"/animations/{ci}"
    if not clip.tracks and not clip.curves:
        raise fail(where, f"clip {clip.name!r} has no tracks and no curves; glTF cannot store an empty "
                          "animation")
    samplers, channels = [], []
    seen: set[tuple[int, str]] = set()

    def add(times, output, interp, node, path):
        t = np.asarray(times, np.float32)
        if t.size > 1 and np.any(np.diff(t) <= 0):
            raise fail(where, f"clip {clip.name!r}: key times of the {path} of node {node} are not strictly "
                              "increasing in float32")
        inp = b.accessor(t, FLOAT, bounds=True, dedupe=True)
        out = b.accessor(np.asarray(output, np.float32), FLOAT)
        samplers.append({"input": inp, "output": out, "interpolation": interp})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": int(node), "path": path}})

    for tr in clip.tracks:
        if not 0 <= tr.joint < J:
            raise fail(where, f"clip {clip.name!r} animates joint {tr.joint}; the skeleton has {J}")
        if (tr.joint, tr.path) in seen:
            raise fail(where, f"clip {clip.name!r} has two tracks on the {tr.path} of joint {tr.joint}")
        seen.add((tr.joint, tr.path))
        add(tr.times, _keys_output(tr.interpolation, tr.values, tr.in_tangents, tr.out_tangents,
                                   tr.path == "rotation"), tr.interpolation, tr.joint, tr.path)
    names = set()
    for c in clip.curves:
        if c.name in names:
            raise fail(where, f"clip {clip.name!r} has two curves named {c.name!r}")
        names.add(c.name)
        add(c.times, _keys_output(c.interpolation, c.values, c.in_tangents, c.out_tangents, False),
            c.interpolation, curve_node[c.name], "weights")
    extras = dict(clip.extras)
    if CLIP_KEY in extras:
        raise fail(f"{where}/extras/{CLIP_KEY}",
                   f"clip extras key {CLIP_KEY!r} is reserved for the clip metadata")
    meta = {"nominal_speed": float(clip.nominal_speed), "cyclic": bool(clip.cyclic),
            "frame_rate": None if clip.frame_rate is None else float(clip.frame_rate)}
    extras[CLIP_KEY] = meta
    return {"name": clip.name, "channels": channels, "samplers": samplers,
            "extras": _json_safe(extras, f"{where}/extras", fail)}


def _json_safe(value, where: str, fail):
    """A JSON copy of value (numpy scalars and arrays become numbers and lists)."""
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise fail(where, f"extras keys must be strings, got {k!r}")
            out[k] = _json_safe(v, f"{where}/{k}", fail)
        return out
    if isinstance(value, list | tuple):
        return [_json_safe(v, f"{where}/{i}", fail) for i, v in enumerate(value)]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist(), where, fail)
    if isinstance(value, np.generic):
        value = value.item()
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise fail(where, f"extras value {value} is not finite (JSON has no NaN / infinity)")
        return value
    raise fail(where, f"extras value of type {type(value).__name__} cannot be stored in JSON")
