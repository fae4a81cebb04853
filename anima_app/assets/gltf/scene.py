"""The node hierarchy: from glTF nodes and the default scene to the runtime ``Skeleton``.

The skeleton holds every node reachable from the default scene (``scene``, else scene 0),
depth-first, parents before children (``parents[i] < i``), each with its glTF node index.
Rules checked (AssetError at the pointer otherwise):

- children are valid, distinct references; a node has at most one parent; no loops;
- a scene lists root nodes only, each once;
- a node has either ``matrix`` or TRS, and a matrix must be a TRS matrix (no shear or
  projection); it is decomposed into TRS, since the runtime poses are TRS;
- rotations are normalised (a warning when they were far from unit, the identity when zero).

Joints that belong to no scene (SimpleSkin's hierarchy, BrainStem's) are attached as extra
roots with their whole subtree, with a warning: that is what three.js's reference poses do
and what the glTF spec intends (the joints still animate the mesh).

When the file has no scene at all, every root node is used (with a warning).

Curve-helper nodes written by our writer (``extras.anima_curve``, see ``curves.py``) are
left out of the skeleton: they carry clip curves, not a joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...anim.skeleton import Skeleton
from ...mathx import quat, transform
from . import curves
from .document import Document, pointer

MAX_DEPTH = 1000  # hierarchy levels (characters have tens); each level is one batched step per pose


@dataclass
class NodeTable:
    skeleton: Skeleton
    skel_of: dict[int, int]  # glTF node index -> skeleton index
    curve_nodes: dict[int, str]  # glTF node index -> curve name (helper nodes)
    matrix_nodes: set[int]  # glTF nodes given by a matrix


def _decompose(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """TRS of an affine matrix without shear, or None when it is not one."""
    if np.max(np.abs(m[3] - np.array([0.0, 0.0, 0.0, 1.0]))) > 1e-9:
        return None
    basis = m[:3, :3]
    s = np.linalg.norm(basis, axis=0)
    scale_ref = max(float(s.max()), 1e-30)
    zero = s < 1e-12 * max(scale_ref, 1.0)
    cols = basis / np.where(zero, 1.0, s)
    if zero.sum() >= 2:
        cols = np.eye(3)
        keep = int(np.argmax(~zero)) if (~zero).any() else -1
        if keep >= 0:
            cols[:, keep] = basis[:, keep] / s[keep]
            a = cols[:, keep]
            other = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
            b = np.cross(a, other)
            b /= np.linalg.norm(b)
            c = np.cross(a, b)
            rest = [i for i in range(3) if i != keep]
            cols[:, rest[0]], cols[:, rest[1]] = b, c
            if np.linalg.det(cols) < 0:
                cols[:, rest[1]] *= -1
    elif zero.sum() == 1:
        z = int(np.argmax(zero))  # complete the rotation: column z = next x next-but-one
        c = np.cross(cols[:, (z + 1) % 3], cols[:, (z + 2) % 3])
        cols[:, z] = c / max(np.linalg.norm(c), 1e-30)
    if np.linalg.det(cols) < 0:
        cols[:, 0] *= -1
        s = s.copy()
        s[0] = -s[0]
    r = quat.from_matrix3(cols)
    t = m[:3, 3].copy()
    back = transform.compose_trs(t, r, s).astype(np.float64)
    tol = 1e-5 * max(1.0, float(np.max(np.abs(m))))
    if np.max(np.abs(back - m)) > tol:
        return None
    return t, r, s


def build_node_table(doc: Document, skins: list[dict], *, skip_curves: bool = True) -> NodeTable:
    nodes = doc.items("nodes")
    N = len(nodes)
    parent = np.full(N, -1, dtype=np.int64)
    children: list[list[int]] = []
    T = np.zeros((N, 3))
    R = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (N, 1))
    S = np.ones((N, 3))
    names: list[str] = []
    matrix_nodes: set[int] = set()
    for n, node in enumerate(nodes):
        w = pointer("nodes", n)
        ch = doc.field(node, w, "children", "ints", default=[], minimum=0)
        seen = set()
        for k, c in enumerate(ch):
            if not 0 <= c < N:
                doc.check_ref(c, f"{w}/children/{k}", "nodes")
            if c in seen:
                raise doc.error(f"{w}/children/{k}", f"node {c} is listed twice among the children")
            seen.add(c)
            if c == n:
                raise doc.error(f"{w}/children/{k}", "a node cannot be its own child")
            if parent[c] >= 0:
                raise doc.error(f"{w}/children/{k}", f"node {c} already has parent {parent[c]}; "
                                                     "a node can have only one parent")
            parent[c] = n
        children.append(ch)
        name = doc.field(node, w, "name", "string")
        names.append(name if name else f"node_{n}")
        for key in ("mesh", "skin", "camera"):
            doc.ref(node, w, key, {"mesh": "meshes", "skin": "skins", "camera": "cameras"}[key])
        m = doc.field(node, w, "matrix", "numbers", length=16)
        has_trs = [k for k in ("translation", "rotation", "scale") if k in node]
        if m is not None:
            if has_trs:
                raise doc.error(w, f"node has both 'matrix' and {has_trs}; glTF allows only one")
            M = np.asarray(m, dtype=np.float64).reshape(4, 4).T  # column-major in the file
            trs = _decompose(M)
            if trs is None:
                raise doc.error(f"{w}/matrix", "matrix is not a translation-rotation-scale matrix "
                                               "(it has shear or a projective row); not supported")
            T[n], R[n], S[n] = trs
            matrix_nodes.add(n)
        else:
            t = doc.field(node, w, "translation", "numbers", length=3)
            r = doc.field(node, w, "rotation", "numbers", length=4, minimum=-1.0, maximum=1.0)
            s = doc.field(node, w, "scale", "numbers", length=3)
            if t is not None:
                T[n] = t
            if s is not None:
                S[n] = s
            if r is not None:
                q = np.asarray(r)
                ln = float(np.linalg.norm(q))
                if ln < 1e-12:
                    doc.warn(f"{w}/rotation", "zero quaternion replaced by the identity")
                    q = np.array([0.0, 0.0, 0.0, 1.0])
                elif abs(ln - 1.0) > 1e-3:
                    doc.warn(f"{w}/rotation", f"quaternion of length {ln:.6g} normalised")
                R[n] = q / max(ln, 1e-12)
    _check_loops(doc, parent)

    curve_nodes = curves.find_curve_nodes(doc) if skip_curves else {}

    # default scene roots
    scenes = doc.items("scenes")
    scene_idx = doc.ref(doc.root, "", "scene", "scenes")
    if scene_idx is None and scenes:
        scene_idx = 0
    scene_roots = [_scene_roots(doc, s, scene, parent) for s, scene in enumerate(scenes)]
    if scene_idx is not None:
        roots = scene_roots[scene_idx]
    else:
        roots = [n for n in range(N) if parent[n] < 0]
        if roots:
            doc.warn("/", "the file has no scene; every root node is used")

    order: list[int] = []
    placed = np.zeros(N, dtype=bool)

    def add_tree(root: int) -> None:
        stack = [root]
        while stack:
            n = stack.pop()
            if n in curve_nodes:
                continue
            placed[n] = True
            order.append(n)
            stack.extend(reversed(children[n]))

    for r in roots:
        add_tree(r)
    # joints outside the scene: attach their whole hierarchy as extra roots
    for si, skin in enumerate(skins):
        joints = doc.field(skin, pointer("skins", si), "joints", "ints", default=[], minimum=0)
        for k, j in enumerate(joints):
            doc.check_ref(j, pointer("skins", si, "joints", k), "nodes")
            if placed[j]:
                continue
            top = j
            while parent[top] >= 0:
                top = int(parent[top])
            if placed[top]:  # pragma: no cover - a placed root places its whole subtree
                continue
            add_tree(top)
            doc.warn(pointer("skins", si, "joints", k),
                     f"joint node {j} belongs to no scene; its hierarchy (root node {top}) is attached "
                     "as a root")

    skel_of = {n: i for i, n in enumerate(order)}
    parents = np.array([skel_of.get(int(parent[n]), -1) for n in order], dtype=np.int32)
    depth = np.zeros(len(order), dtype=np.int64)
    for i, p in enumerate(parents.tolist()):  # parents come first
        if p >= 0:
            depth[i] = depth[p] + 1
            if depth[i] > MAX_DEPTH:
                raise doc.error(pointer("nodes", order[i]), f"the node hierarchy is more than {MAX_DEPTH} "
                                                            "levels deep; not supported")
    idx = np.asarray(order, dtype=np.intp)
    skeleton = Skeleton(
        names=tuple(names[n] for n in order),
        parents=parents,
        rest_translations=T[idx],
        rest_rotations=R[idx],
        rest_scales=S[idx],
        node_index=np.asarray(order, dtype=np.int32),
    )
    return NodeTable(skeleton=skeleton, skel_of=skel_of, curve_nodes=curve_nodes, matrix_nodes=matrix_nodes)


def _scene_roots(doc: Document, s: int, scene: dict, parent: np.ndarray) -> list[int]:
    sw = pointer("scenes", s)
    roots = doc.field(scene, sw, "nodes", "ints", default=[], minimum=0)
    seen = set()
    for k, r in enumerate(roots):
        doc.check_ref(r, f"{sw}/nodes/{k}", "nodes")
        if parent[r] >= 0:
            raise doc.error(f"{sw}/nodes/{k}", f"node {r} is not a root node (its parent is {parent[r]})")
        if r in seen:
            raise doc.error(f"{sw}/nodes/{k}", f"node {r} is listed twice in the scene")
        seen.add(r)
    return roots


def _check_loops(doc: Document, parent: np.ndarray) -> None:
    """Refuse node loops (a chain of parents that returns to itself)."""
    N = parent.shape[0]
    state = np.zeros(N, dtype=np.int8)  # 0 unseen, 1 on the current walk, 2 known good
    for n in range(N):
        if state[n]:
            continue
        walk = []
        x = n
        while x >= 0 and state[x] == 0:
            state[x] = 1
            walk.append(x)
            x = int(parent[x])
        if x >= 0 and state[x] == 1:
            raise doc.error(pointer("nodes", int(parent[x])), f"node loop: node {x} is its own ancestor")
        state[walk] = 2
