"""Mesh primitives: vertex attributes, triangle indices and skin influences.

A primitive is decoded once per (mesh, primitive) and placed once per node that uses the
mesh. What is read: POSITION, NORMAL, TEXCOORD_0, COLOR_0, and every JOINTS_n / WEIGHTS_n
pair (folded to the 4 largest influences). Formats are the glTF core ones, widened by
KHR_mesh_quantization when the file uses it.

Refused (AssetError at the pointer): broken references, attribute formats outside the
spec, attributes of unequal count, vertex data not 4-byte aligned, index values out of
range or equal to the primitive-restart value, a JOINTS set without its WEIGHTS set, a
joint index outside the skin with a non-zero weight.

Sanitised, with a warning: normals normalised (a zero normal stays zero), colours clamped
to 0..1, negative weights set to 0, duplicate joints of one vertex merged, joints with
zero weight set to joint 0, weight rows renormalised to sum 1; a row whose weights sum to
0 gets weight 1 on the primitive's *fallback joint*: the skin joint nearest above the
mesh node, else the skin's ``skeleton`` node when it is a joint, else the skin's
top-most joint (so an unweighted vertex follows the character instead of collapsing to
the origin). Skipped, with a warning: primitives without POSITION, and points / lines
(``mode`` 0..3). Triangle strips and fans become triangle lists.
"""

from __future__ import annotations

import numpy as np

from ..model import Primitive
from .accessors import AccessorReader
from .document import Document, pointer

ATTR_FORMATS = {  # semantic -> (types, [(componentType, normalized)])
    "POSITION": (("VEC3",), [(5126, False)]),
    "NORMAL": (("VEC3",), [(5126, False)]),
    "TEXCOORD": (("VEC2",), [(5126, False), (5121, True), (5123, True)]),
    "COLOR": (("VEC3", "VEC4"), [(5126, False), (5121, True), (5123, True)]),
    "JOINTS": (("VEC4",), [(5121, False), (5123, False)]),
    "WEIGHTS": (("VEC4",), [(5126, False), (5121, True), (5123, True)]),
    "TANGENT": (("VEC4",), [(5126, False)]),
}
QUANTIZED = {  # KHR_mesh_quantization additions
    "POSITION": [(5120, False), (5120, True), (5121, False), (5121, True),
                 (5122, False), (5122, True), (5123, False), (5123, True)],
    "NORMAL": [(5120, True), (5122, True)],
    "TANGENT": [(5120, True), (5122, True)],
    "TEXCOORD": [(5120, False), (5120, True), (5121, False), (5122, False), (5122, True), (5123, False)],
}
MODES = {0: "POINTS", 1: "LINES", 2: "LINE_LOOP", 3: "LINE_STRIP", 4: "TRIANGLES",
         5: "TRIANGLE_STRIP", 6: "TRIANGLE_FAN"}


class Decoded:
    """The node-independent data of one primitive."""

    __slots__ = ("where", "name", "positions", "normals", "uvs", "colors", "joints", "weights",
                 "indices", "material", "joints_where", "mesh", "prim")


def _semantic(name: str) -> tuple[str, int] | None:
    if name in ("POSITION", "NORMAL", "TANGENT"):
        return name, 0
    base, _, idx = name.rpartition("_")
    if base in ("TEXCOORD", "COLOR", "JOINTS", "WEIGHTS") and idx.isdigit() and (idx == "0" or idx[0] != "0"):
        return base, int(idx)
    return None


class MeshReader:
    def __init__(self, doc: Document, acc: AccessorReader):
        self.doc = doc
        self.acc = acc
        used = doc.root.get("extensionsUsed")
        self.quantized = isinstance(used, list) and "KHR_mesh_quantization" in used
        self._cache: dict[tuple[int, int], Decoded | None] = {}
        self._warned_morph: set[int] = set()
        self.helper_meshes: set[int] = set()  # meshes of curve-helper nodes: checked, not reported

    def primitives_of(self, mesh: int) -> list[Decoded]:
        doc = self.doc
        mw = pointer("meshes", mesh)
        m = doc.items("meshes")[mesh]
        prims = doc.field(m, mw, "primitives", "array", required=True, length=(1, 1 << 16))
        self.targets_count(mesh)
        out = []
        for p in range(len(prims)):
            key = (mesh, p)
            if key not in self._cache:
                self._cache[key] = self._decode(mesh, p, prims[p], m)
            if self._cache[key] is not None:
                out.append(self._cache[key])
        return out

    def _format(self, where: str, sem: str, index: int) -> np.ndarray:
        doc, acc = self.doc, self.acc
        inf = acc.info(index)
        types, fmts = ATTR_FORMATS[sem]
        fmts = list(fmts) + (QUANTIZED.get(sem, []) if self.quantized else [])
        if inf.type not in types or (inf.component_type, inf.normalized) not in fmts:
            allowed = ", ".join(_fmt(c, n) for c, n in fmts)
            raise doc.error(where, f"{sem} must be {'/'.join(types)} of {allowed}; accessor {index} is "
                                   f"{inf.describe()}")
        return inf

    def _decode(self, mesh: int, p: int, prim, m: dict) -> Decoded | None:
        doc, acc = self.doc, self.acc
        pw = pointer("meshes", mesh, "primitives", p)
        if not isinstance(prim, dict):
            raise doc.error(pw, "primitive must be an object")
        attrs = doc.field(prim, pw, "attributes", "object", required=True)
        aw = f"{pw}/attributes"
        mode = doc.field(prim, pw, "mode", "int", default=4, enum=tuple(MODES))
        material = doc.ref(prim, pw, "material", "materials")
        index_acc = doc.ref(prim, pw, "indices", "accessors")
        refs: dict[str, int] = {}
        count = None
        for name in attrs:
            ai = doc.ref(attrs, aw, name, "accessors", required=True)
            inf = acc.info(ai)
            if count is None:
                count = inf.count
            elif inf.count != count:
                raise doc.error(f"{aw}/{_esc(name)}",
                                f"accessor {ai} has {inf.count} elements, other attributes {count}")
            if inf.component_type == 5125:
                raise doc.error(f"{aw}/{_esc(name)}", "vertex attributes cannot be UNSIGNED_INT")
            self._check_vertex_alignment(f"{aw}/{_esc(name)}", inf)
            if _semantic(name) is None:
                if not name.startswith("_"):
                    doc.warn(f"{aw}/{_esc(name)}", f"attribute {name!r} is not a glTF semantic; ignored")
                continue
            refs[name] = ai
        self._check_targets(pw, prim, attrs, count, mesh)
        if mode not in (4, 5, 6):
            for name in refs:  # still check the formats: the data is there, even if we skip it
                self._format(f"{aw}/{name}", _semantic(name)[0], refs[name])
            if mesh not in self.helper_meshes:
                doc.warn(pw, f"{MODES[mode]} primitive skipped (only triangles are drawn)")
            return None
        if "POSITION" not in refs:
            doc.warn(aw, "primitive without POSITION skipped")
            return None
        d = Decoded()
        d.where, d.mesh, d.prim = pw, mesh, p
        mname = doc.field(m, pointer("meshes", mesh), "name", "string")
        d.name = mname or f"mesh_{mesh}"
        d.material = material
        V = count

        def read(name: str, sem: str) -> np.ndarray | None:
            if name not in refs:
                return None
            self._format(f"{aw}/{name}", sem, refs[name])
            return acc.read(refs[name], usage="vertex")

        pos = read("POSITION", "POSITION").astype(np.float32)
        pinf = acc.info(refs["POSITION"])
        if pinf.min is None or pinf.max is None:
            doc.warn(pointer("accessors", refs["POSITION"]), "POSITION accessor has no min / max")
        d.positions = pos
        n = read("NORMAL", "NORMAL")
        if n is not None:
            n = n.astype(np.float64)
            ln = np.linalg.norm(n, axis=1, keepdims=True)
            off = np.abs(ln[:, 0] - 1.0) > 1e-3
            if np.any(off):
                doc.warn(pointer("accessors", refs["NORMAL"]),
                         f"{int(off.sum())} normals are not unit length (normalised; zero normals kept zero)")
            n = np.where(ln > 1e-12, n / np.where(ln > 1e-12, ln, 1.0), 0.0)
            d.normals = n.astype(np.float32)
        else:
            d.normals = None
        uv = read("TEXCOORD_0", "TEXCOORD")
        d.uvs = None if uv is None else uv.astype(np.float32)
        col = read("COLOR_0", "COLOR")
        if col is not None:
            col = col.astype(np.float32)
            if col.shape[1] == 3:
                col = np.concatenate((col, np.ones((V, 1), np.float32)), axis=1)
            if np.any((col < 0) | (col > 1)):
                doc.warn(pointer("accessors", refs["COLOR_0"]), "vertex colours outside 0..1 clamped")
                col = np.clip(col, 0.0, 1.0)
        d.colors = col
        # skin influences: every JOINTS_n with its WEIGHTS_n
        sets = sorted({int(k.split("_")[1]) for k in refs if k.startswith(("JOINTS_", "WEIGHTS_"))})
        js, ws = [], []
        for k in sets:
            jn, wn = f"JOINTS_{k}", f"WEIGHTS_{k}"
            if jn not in refs or wn not in refs:
                raise doc.error(aw, f"{jn if jn in refs else wn} has no matching {wn if jn in refs else jn}")
            js.append(read(jn, "JOINTS").astype(np.int64))
            ws.append(read(wn, "WEIGHTS").astype(np.float64))
        if js:
            d.joints, d.weights = np.concatenate(js, axis=1), np.concatenate(ws, axis=1)
            d.joints_where = f"{aw}/JOINTS_0"
        else:
            d.joints = d.weights = d.joints_where = None
        d.indices = self._indices(pw, index_acc, mode, V)
        return d

    def targets_count(self, mesh: int) -> int:
        """Number of morph targets of mesh (equal for all its primitives, checked)."""
        doc = self.doc
        mw = pointer("meshes", mesh)
        m = doc.items("meshes")[mesh]
        prims = doc.field(m, mw, "primitives", "array", required=True, length=(1, 1 << 16))
        counts = []
        for p, prim in enumerate(prims):
            t = doc.field(prim, f"{mw}/primitives/{p}", "targets", "array", default=[]) \
                if isinstance(prim, dict) else []
            counts.append(len(t))
        if len(set(counts)) > 1:
            raise doc.error(f"{mw}/primitives",
                            f"primitives have different numbers of morph targets {counts}")
        weights = doc.field(m, mw, "weights", "numbers")
        if weights is not None and len(weights) != counts[0]:
            raise doc.error(f"{mw}/weights", f"{len(weights)} weights for {counts[0]} morph targets")
        return counts[0]

    def _check_targets(self, pw: str, prim: dict, attrs: dict, count: int | None, mesh: int) -> None:
        doc, acc = self.doc, self.acc
        targets = doc.field(prim, pw, "targets", "array")
        if not targets:
            return
        if mesh not in self._warned_morph and mesh not in self.helper_meshes:
            self._warned_morph.add(mesh)
            doc.warn(pointer("meshes", mesh), "morph targets are ignored")
        for t, tgt in enumerate(targets):
            tw = f"{pw}/targets/{t}"
            if not isinstance(tgt, dict):
                raise doc.error(tw, "morph target must be an object")
            for name in tgt:
                ai = doc.ref(tgt, tw, name, "accessors", required=True)
                n = acc.info(ai).count
                if count is not None and n != count:
                    raise doc.error(f"{tw}/{_esc(name)}", f"morph target accessor {ai} has {n} elements, "
                                                          f"the primitive {count}")
                if name not in attrs:
                    doc.warn(f"{tw}/{_esc(name)}", f"morph target attribute {name!r} is not in the primitive")

    def _check_vertex_alignment(self, where: str, inf) -> None:
        if inf.view is None:
            return
        _, voff, _, stride = self.acc.view_info(inf.view)
        if (voff + inf.byte_offset) % 4 or (stride is not None and stride % 4):
            raise self.doc.error(where, f"vertex data of accessor {inf.index} starts at buffer byte "
                                        f"{voff + inf.byte_offset}; glTF requires 4-byte alignment")

    def _indices(self, pw: str, index_acc: int | None, mode: int, V: int) -> np.ndarray:
        doc, acc = self.doc, self.acc
        if index_acc is None:
            idx = np.arange(V, dtype=np.int64)
        else:
            inf = acc.info(index_acc)
            if inf.type != "SCALAR" or inf.component_type not in (5121, 5123, 5125) or inf.normalized:
                raise doc.error(f"{pw}/indices", f"indices must be SCALAR UNSIGNED_BYTE/SHORT/INT; accessor "
                                                 f"{index_acc} is {inf.describe()}")
            raw = acc.read(index_acc, usage="index")[:, 0]
            restart = np.iinfo(raw.dtype).max
            idx = raw.astype(np.int64)
            if idx.size and int(idx.max()) >= V:
                bad = int(np.argmax(idx >= V))
                if raw[bad] == restart:
                    raise doc.error(pointer("accessors", index_acc),
                                    f"index {bad} is the primitive-restart value {restart} (forbidden)")
                raise doc.error(pointer("accessors", index_acc),
                                f"index {bad} is {idx[bad]}, but the primitive has {V} vertices")
            if idx.size and np.any(raw == restart):
                raise doc.error(pointer("accessors", index_acc),
                                f"contains the primitive-restart value {restart}")
        if mode == 5:  # strip: (i, i+1, i+2), every other one flipped
            n = max(idx.size - 2, 0)
            k = np.arange(n)
            a, b, c = idx[k], idx[k + 1], idx[k + 2]
            odd = (k % 2) == 1
            tri = np.stack((np.where(odd, b, a), np.where(odd, a, b), c), axis=1)
        elif mode == 6:  # fan: (0, i+1, i+2)
            n = max(idx.size - 2, 0)
            k = np.arange(n)
            tri = np.stack((np.full(n, idx[0] if idx.size else 0), idx[k + 1], idx[k + 2]), axis=1)
        else:
            if idx.size % 3:
                doc.warn(f"{pw}/indices", f"{idx.size} indices are not a multiple of 3; the last "
                                          f"{idx.size % 3} ignored")
            tri = idx[: idx.size - idx.size % 3].reshape(-1, 3)
        return np.ascontiguousarray(tri.reshape(-1), dtype=np.uint32)


def _esc(key: str) -> str:
    return str(key).replace("~", "~0").replace("/", "~1")


def _fmt(ct: int, normalized: bool) -> str:
    from .accessors import COMPONENT_NAMES
    return COMPONENT_NAMES[ct] + (" normalized" if normalized else "")


def fold_influences(doc: Document, where: str, joints: np.ndarray, weights: np.ndarray, n_joints: int,
                    fallback: int) -> tuple[np.ndarray, np.ndarray]:
    """(V, 4) uint16 joints and float32 weights summing to 1 from (V, 4*S) influences."""
    W = weights.astype(np.float64).copy()
    J = joints.astype(np.int64).copy()
    neg = W < 0
    if np.any(neg):
        doc.warn(where, f"{int(neg.any(axis=1).sum())} vertices have negative weights (set to 0)")
        W[neg] = 0.0
    oob = (J >= n_joints) & (W > 0)
    if np.any(oob):
        v = int(np.nonzero(oob.any(axis=1))[0][0])
        raise doc.error(where, f"vertex {v} uses joint {int(J[v][oob[v]][0])} with a non-zero weight, "
                               f"but the skin has {n_joints} joints")
    J[W <= 0] = 0
    W[W <= 0] = 0.0
    S = J.shape[1]
    if S > 1:
        # merge duplicate joints of a vertex (pairwise, vectorised)
        pos = W > 0
        eq = (J[:, :, None] == J[:, None, :]) & pos[:, :, None] & pos[:, None, :]  # (V, S, S)
        earlier = np.tril(eq, k=-1).any(axis=2)  # an earlier slot has the same joint
        if np.any(earlier):
            summed = np.einsum("vij,vj->vi", eq.astype(np.float64), W)
            W = np.where(earlier, 0.0, summed)
            J = np.where(earlier, 0, J)
            doc.warn(where, f"{int(earlier.any(axis=1).sum())} vertices list a joint twice (weights merged)")
    if S > 4:
        order = np.argsort(-W, axis=1, kind="stable")[:, :4]
        dropped = np.take_along_axis(W, np.argsort(-W, axis=1, kind="stable")[:, 4:], axis=1)
        if np.any(dropped > 0):
            doc.warn(where, f"{int((dropped > 0).any(axis=1).sum())} vertices have more than 4 influences "
                            "(the 4 largest kept)")
        W = np.take_along_axis(W, order, axis=1)
        J = np.take_along_axis(J, order, axis=1)
    elif S < 4:  # pragma: no cover - JOINTS are VEC4
        W = np.pad(W, ((0, 0), (0, 4 - S)))
        J = np.pad(J, ((0, 0), (0, 4 - S)))
    total = W.sum(axis=1)
    zero = total <= 1e-12
    if np.any(zero):
        doc.warn(where, f"{int(zero.sum())} vertices have no weight; they follow fallback joint {fallback}")
        W[zero] = (1.0, 0.0, 0.0, 0.0)
        J[zero] = (fallback, 0, 0, 0)
        total = np.where(zero, 1.0, total)
    off = np.abs(total - 1.0) > 1e-3
    if np.any(off):
        doc.warn(where, f"{int(off.sum())} vertices have weights not summing to 1 (renormalised)")
    W = W / total[:, None]
    J[W <= 0] = 0
    return J.astype(np.uint16), W.astype(np.float32)


def make_primitive(d: Decoded, node: int, skin: int | None, joints, weights) -> Primitive:
    return Primitive(
        name=d.name, node=node, positions=d.positions, indices=d.indices, normals=d.normals,
        uvs=d.uvs, colors=d.colors, joints=joints, weights=weights, skin=skin, material=d.material,
        mesh_index=d.mesh, primitive_index=d.prim,
    )
