"""``load_gltf``: a .gltf / .glb file to a runtime ``Model`` (arrays, not parser objects).

Order of work: container and JSON (``document``), required extensions, node hierarchy to
``Skeleton`` (``scene``), skins, meshes (``meshes``), materials and images
(``materials``), animations (``animations``). Every problem is an ``AssetError`` naming
the file, the JSON pointer and what is wrong; problems the loader can repair safely are
repaired and listed in ``Model.warnings``. An unexpected internal exception is wrapped
into an AssetError naming the file (its problem starts with "internal error"), so nothing
else escapes.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from ...anim.clip import merge_clips
from ...anim.pose import Pose, local_to_model
from ...errors import AssetError, JobError
from ..model import Model, Skin
from .accessors import COMPONENT_TYPES, TYPE_SIZES, AccessorReader
from .animations import read_clips
from .document import Document, pointer, read_document
from .materials import MaterialReader
from .meshes import MeshReader, fold_influences, make_primitive
from .scene import NodeTable, build_node_table

# required extensions we implement; the ones in MESH_ONLY are irrelevant with skip_meshes
SUPPORTED_REQUIRED = frozenset({"KHR_mesh_quantization", "EXT_texture_webp"})
MESH_ONLY = frozenset({"KHR_draco_mesh_compression", "KHR_mesh_quantization", "EXT_texture_webp",
                       "KHR_texture_basisu", "KHR_materials_unlit", "KHR_texture_transform"})


def load_gltf(path: str | Path, *, merge_animations: bool = False, skip_meshes: bool = False) -> Model:
    """Load a glTF 2.0 file (.gltf with its resources, or .glb) as a ``Model``.

    merge_animations: play all of the file's animations as one clip (an old exporter habit
    writes one animation per joint); its name is the file's stem. Two animations driving
    the same joint property are refused.
    skip_meshes: read skeleton, skins and clips only (no meshes, materials, images): a
    file whose meshes need an extension we lack (Draco) can still be posed.
    """
    path = Path(path)
    try:
        return _load(path, merge_animations, skip_meshes)
    except AssetError:
        raise
    except Exception as exc:  # noqa: BLE001 - the contract: nothing but AssetError escapes
        raise AssetError(path, "/", f"internal error while reading ({type(exc).__name__}: {exc})") from exc


def _load(path: Path, merge: bool, skip_meshes: bool) -> Model:
    doc = read_document(path)
    _check_extensions(doc, skip_meshes)
    acc = AccessorReader(doc)
    skins_json = doc.items("skins")
    table = build_node_table(doc, skins_json)
    skins = _read_skins(doc, acc, table, skins_json)
    primitives, materials, images = [], [], []
    meshes = MeshReader(doc, acc)
    meshes.helper_meshes = {doc.items("nodes")[n]["mesh"] for n in table.curve_nodes}
    mats = MaterialReader(doc, acc)
    if not skip_meshes:
        primitives = _read_primitives(doc, table, skins, meshes)
        materials = mats.read_all()
        images = mats.images
    clips = read_clips(doc, acc, table)
    _check_unused(doc, acc, meshes, mats, skip_meshes)
    if merge and len(clips) > 1:
        try:
            clips = [merge_clips(clips, path.stem)]
        except JobError as exc:
            raise doc.error("/animations", str(exc)) from None
    extras = doc.root.get("extras", {})
    if not isinstance(extras, dict):
        doc.warn("/extras", "root extras is not an object; ignored")
        extras = {}
    _check_finite(doc, table)
    return Model(
        name=path.stem, skeleton=table.skeleton, skins=tuple(skins), primitives=tuple(primitives),
        clips=tuple(clips), materials=tuple(materials), images=tuple(images), source=path,
        extras=dict(extras), warnings=tuple(doc.warnings),
    )


def merge_animations(model: Model, names: list[str] | None = None, name: str | None = None) -> Model:
    """The model with clips ``names`` (default: all) replaced by one merged clip ``name``.

    JobError when two of them animate the same joint property or a name is missing.
    """
    names = [c.name for c in model.clips] if names is None else list(names)
    chosen = []
    for n in names:
        hit = [c for c in model.clips if c.name == n]
        if not hit:
            raise JobError(f"{model.name}: no clip named {n!r}")
        chosen.append(hit[0])
    merged = merge_clips(chosen, name or model.name)
    keep = [c for c in model.clips if c.name not in set(names)]
    return replace(model, clips=tuple([merged] + keep))


def _check_extensions(doc: Document, skip_meshes: bool) -> None:
    used = doc.field(doc.root, "", "extensionsUsed", "array", default=[])
    req = doc.field(doc.root, "", "extensionsRequired", "array", default=[])
    for key, arr in (("extensionsUsed", used), ("extensionsRequired", req)):
        for i, e in enumerate(arr):
            if not isinstance(e, str):
                raise doc.error(pointer(key, i), "extension names must be strings")
    for i, e in enumerate(req):
        if e not in used:
            doc.warn(pointer("extensionsRequired", i), f"{e} is required but not listed in extensionsUsed")
        if e in SUPPORTED_REQUIRED or (skip_meshes and e in MESH_ONLY):
            continue
        raise doc.error(pointer("extensionsRequired", i),
                        f"the file requires extension {e}, which is not supported "
                        f"(supported: {sorted(SUPPORTED_REQUIRED)})")


def _read_skins(doc: Document, acc: AccessorReader, table: NodeTable, skins_json: list[dict]) -> list[Skin]:
    skel = table.skeleton
    out = []
    for si, s in enumerate(skins_json):
        w = pointer("skins", si)
        joints = doc.field(s, w, "joints", "ints", required=True, length=(1, 1 << 16), minimum=0)
        if len(set(joints)) != len(joints):
            dup = next(j for k, j in enumerate(joints) if j in joints[:k])
            raise doc.error(f"{w}/joints", f"node {dup} is listed twice among the joints")
        idx = []
        for k, j in enumerate(joints):
            if j not in table.skel_of:
                raise doc.error(f"{w}/joints/{k}", f"joint node {j} is a curve-helper node, not a joint")
            idx.append(table.skel_of[j])
        idx = np.asarray(idx, dtype=np.int32)
        K = len(joints)
        ibm_i = doc.ref(s, w, "inverseBindMatrices", "accessors")
        if ibm_i is not None:
            inf = acc.info(ibm_i)
            if inf.type != "MAT4" or inf.component_type != 5126:
                raise doc.error(f"{w}/inverseBindMatrices",
                                f"inverse bind matrices must be MAT4 FLOAT; accessor {ibm_i} is "
                                f"{inf.describe()}")
            if inf.count < K:
                raise doc.error(f"{w}/inverseBindMatrices",
                                f"{K} joints need {K} inverse bind matrices, accessor {ibm_i} has "
                                f"{inf.count}")
            if inf.count > K:
                doc.warn(f"{w}/inverseBindMatrices", f"{inf.count} inverse bind matrices for {K} joints; the "
                                                     "extra ones are ignored")
            if not acc.has_data(ibm_i):
                doc.warn(f"{w}/inverseBindMatrices", f"accessor {ibm_i} has no data (all zeros); identity "
                                                     "inverse bind matrices used")
                ibm_i = None
        if ibm_i is None:
            ibm = np.broadcast_to(np.eye(4), (K, 4, 4)).copy()
        else:
            ibm = acc.read(ibm_i, usage="ibm")[:K].astype(np.float64)
            last = np.abs(ibm[:, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=1)
            if np.any(last > 1e-6):
                k = int(np.argmax(last > 1e-6))
                raise doc.error(pointer("accessors", ibm_i),
                                f"inverse bind matrix {k} is not affine (its last row is not 0, 0, 0, 1)")
            ibm[:, 3, :] = (0.0, 0.0, 0.0, 1.0)
        root = -1
        sk = doc.ref(s, w, "skeleton", "nodes")
        if sk is not None:
            root = table.skel_of.get(sk, -1)
            if root < 0:
                doc.warn(f"{w}/skeleton", f"skeleton node {sk} is not in the scene's hierarchy; ignored")
            else:
                desc = skel.descendants(root)
                if not np.all(np.isin(idx, desc)):
                    doc.warn(f"{w}/skeleton", f"skeleton node {sk} is not a common root of the joints")
        tops = _top_roots(skel.parents, idx)
        if len(set(tops.tolist())) > 1:
            doc.warn(f"{w}/joints",
                     "the joints have no common root (accepted: each joint is posed in its own hierarchy)")
        out.append(Skin(name=doc.field(s, w, "name", "string") or f"skin_{si}", joints=idx,
                        inverse_bind=ibm, skeleton_root=root))
    return out


def _top_roots(parents: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The root (a joint with parent -1) above each of idx; parents come before children."""
    top = np.arange(parents.shape[0])
    for i in range(parents.shape[0]):  # once per load, J steps
        if parents[i] >= 0:
            top[i] = top[parents[i]]
    return top[idx]


def _fallback_joint(skel, node: int, skin: Skin) -> int:
    """Skin-joint slot an unweighted vertex of ``node`` follows (see meshes.py)."""
    slot = {int(j): k for k, j in enumerate(skin.joints)}
    x = int(skel.parents[node])
    while x >= 0:
        if x in slot:
            return slot[x]
        x = int(skel.parents[x])
    if skin.skeleton_root in slot:
        return slot[skin.skeleton_root]
    return int(np.argmin(skel.depth[skin.joints]))


def _read_primitives(doc: Document, table: NodeTable, skins: list[Skin], meshes: MeshReader):
    skel = table.skeleton
    nodes = doc.items("nodes")
    out = []
    for i, n in enumerate(skel.node_index.tolist()):
        node = nodes[n]
        m = node.get("mesh")
        if m is None:
            if node.get("skin") is not None:
                doc.warn(pointer("nodes", n, "skin"), "node has a skin but no mesh; skin unused")
            continue
        skin_i = node.get("skin")
        for d in meshes.primitives_of(m):
            if skin_i is not None and d.joints is not None:
                skin = skins[skin_i]
                J, W = fold_influences(doc, d.joints_where, d.joints, d.weights, skin.joints.shape[0],
                                       _fallback_joint(skel, i, skin))
                out.append(make_primitive(d, i, skin_i, J, W))
                continue
            if skin_i is not None:
                doc.warn(pointer("nodes", n), f"node has a skin, but {d.where} has no JOINTS_0 / WEIGHTS_0; "
                                              "drawn rigidly")
            elif d.joints is not None:
                doc.warn(pointer("nodes", n), f"{d.where} has skin attributes but the node has no skin; "
                                              "drawn rigidly")
            out.append(make_primitive(d, i, None, None, None))
    return out


def _check_unused(doc: Document, acc: AccessorReader, meshes: MeshReader, mats: MaterialReader,
                  skip_meshes: bool) -> None:
    """Check what the model does not use too, so that a broken file is refused even when the
    broken part is unused: every buffer, buffer view and accessor (and, unless skip_meshes,
    every accessor's data, mesh, texture and image). Unknown enum values in unused objects
    only warn, as in the Khronos validator (a later glTF version may define them)."""
    for name in ("buffers", "bufferViews", "accessors", "meshes", "materials", "textures", "images",
                 "nodes", "skins", "animations", "scenes", "samplers", "cameras"):
        if name in doc.root and isinstance(doc.root[name], list) and not doc.root[name]:
            doc.warn(pointer(name), "empty array (glTF wants at least one element, or the property left out)")
    doc.check_structure()
    for b in range(len(doc.items("buffers"))):
        doc.check_buffer(b)
    for v in range(len(doc.items("bufferViews"))):
        acc.view_info(v)
    for i, a in enumerate(doc.items("accessors")):
        if a.get("type", "SCALAR") not in TYPE_SIZES or a.get("componentType", 5126) not in COMPONENT_TYPES:
            doc.warn(pointer("accessors", i), "accessor type or componentType unknown; accessor not checked")
            continue
        inf = acc.info(i)
        acc.check_layout(i)
        if skip_meshes:
            continue
        views = [inf.view] if inf.view is not None else []
        if inf.sparse is not None:
            for key in ("indices", "values"):
                part = inf.sparse.get(key)
                if isinstance(part, dict) and isinstance(part.get("bufferView"), int):
                    views.append(part["bufferView"])
        nviews = len(doc.items("bufferViews"))
        bufs = [acc.view_info(v)[0] for v in views if isinstance(v, int) and 0 <= v < nviews]
        if all(doc.buffer_available(b) for b in bufs):
            acc.read(i)
            acc.check_bounds(i)
    if skip_meshes:
        return
    for m in range(len(doc.items("meshes"))):
        meshes.primitives_of(m)
    for n, node in enumerate(doc.items("nodes")):
        w = doc.field(node, pointer("nodes", n), "weights", "numbers")
        if w is None:
            continue
        if node.get("mesh") is None:
            doc.warn(pointer("nodes", n, "weights"), "morph weights on a node without a mesh; ignored")
        elif len(w) != (nt := meshes.targets_count(node["mesh"])):
            raise doc.error(pointer("nodes", n, "weights"), f"{len(w)} weights for {nt} morph targets")
    mats.check_all()


def _check_finite(doc: Document, table: NodeTable) -> None:
    skel = table.skeleton
    if not skel.num_joints:
        return
    with np.errstate(all="ignore"):
        world = local_to_model(skel, Pose.rest(skel).local_matrices())
    if not np.all(np.isfinite(world)):
        bad = int(np.nonzero(~np.isfinite(world).reshape(skel.num_joints, -1).all(axis=1))[0][0])
        raise doc.error(pointer("nodes", int(skel.node_index[bad])),
                        "the node's world transform overflows (not finite)")
