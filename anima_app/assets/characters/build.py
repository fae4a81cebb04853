"""Assemble a character: rig, parts, weights and clips -> a runtime ``Model``.

``build_character(spec)`` is deterministic: the same spec gives the same arrays, so the
GLB files written from them are byte-identical from one build to the next.

The mesh is one skinned primitive (one draw call) with POSITION, NORMAL, COLOR_0 (linear
RGBA, flat per part), JOINTS_0 and WEIGHTS_0. Its skin lists the 49 bones in skeleton
order; inverse bind matrices are the inverses of the rest model matrices. Parts' vertex
ranges are kept in ``Model.extras["parts"]`` (name -> [first vertex, count, bone or -1]).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...anim.pose import Pose, local_to_model
from ...mathx import transform
from ..model import Material, Model, Primitive, Skin
from . import body, clothes, hats, props
from .look import CharacterSpec
from .mesh import Block, vertex_normals
from .rig import Rig, build_rig
from .weights import dense, rigid, segment_weights, skirt_weights, to_influences, transfer


@dataclass(frozen=True, eq=False)
class CharacterMesh:
    """The assembled mesh and where each part lies in it."""

    rig: Rig
    blocks: tuple[Block, ...]
    positions: np.ndarray  # (V, 3) float32
    normals: np.ndarray  # (V, 3) float32
    colors: np.ndarray  # (V, 4) float32 linear
    joints: np.ndarray  # (V, 4) uint16 (skeleton indices == skin indices)
    weights: np.ndarray  # (V, 4) float32
    indices: np.ndarray  # (3T,) uint32
    part_vertices: dict  # part -> (first, count)
    part_triangles: dict  # part -> (first, count)

    @property
    def num_triangles(self) -> int:
        return self.indices.size // 3

    def part_mask(self, prefix: str) -> np.ndarray:
        m = np.zeros(self.positions.shape[0], dtype=bool)
        for name, (a, n) in self.part_vertices.items():
            if name == prefix or name.startswith(prefix + "_") or name.startswith(prefix):
                m[a:a + n] = True
        return m

    def part_tris(self, name: str) -> np.ndarray:
        a, n = self.part_triangles[name]
        return self.indices.reshape(-1, 3)[a:a + n]


def srgb_to_linear(c) -> np.ndarray:
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def make_blocks(spec: CharacterSpec, rig: Rig) -> list[Block]:
    out = spec.outfit
    blocks: list[Block] = []
    tor = body.torso(rig, out)
    shirt = tor[0]
    blocks += tor
    blocks += body.legs(rig, out)
    blocks += body.arms(rig, out)
    blocks += body.head(rig, out)
    if out.vest:
        blocks += clothes.vest(rig, out, shirt)
    if out.skirt:
        blocks += clothes.skirt(rig, out)
        S = clothes.skirt_rings(rig)

        def ext(y):
            rows = np.array(S)
            return (np.interp(-y, -rows[:, 0], rows[:, 1]), np.interp(-y, -rows[:, 0], rows[:, 2]),
                    np.interp(-y, -rows[:, 0], rows[:, 3]), np.interp(-y, -rows[:, 0], rows[:, 3]))
    else:
        pel = next(b for b in tor if b.part == "pelvis")
        del pel
        p = rig.props

        def ext(y):
            wx, wz = p.waist
            return (wz + 0.012 + p.belly, wz + 0.011, wx + 0.011, wx + 0.011)
    blocks += clothes.belt(rig, out, ext)
    if out.neckerchief:
        blocks += clothes.neckerchief(rig, out, shirt)
    if out.bandana_mask:
        blocks += clothes.bandana_mask(rig, out)
    style = {"cowboy": "short", "flat": "fringe", "bowler": "short", "bonnet": "bun", "none": "short"}[out.hat.kind]
    if out.hair_bun:
        style = "bun"
    blocks += clothes.hair(rig, out, style)
    blocks += hats.hat(rig, out)
    if out.revolvers:
        for side in ("Left", "Right"):
            blocks += props.revolver(rig, side, out.palette)
    return blocks


def block_weights(rig: Rig, b: Block) -> tuple[np.ndarray, np.ndarray]:
    sk = rig.skeleton
    V = b.positions.shape[0]
    if b.rigid is not None:
        return rigid(V, sk.index(b.rigid))
    if b.meta.get("skirt"):
        rows = np.array(clothes.skirt_rings(rig))
        hips = rig.p("Hips")
        knee_y = rig.p("LeftLowerLeg")[1]

        def centre_z(y):
            return np.interp(-y, -rows[:, 0], 0.5 * (rows[:, 1] - rows[:, 2]))

        cols, W = skirt_weights(b.positions, sk.index("Hips"), sk.index("LeftUpperLeg"),
                                sk.index("RightUpperLeg"), hips[1] + 0.06, knee_y, centre_z)
        return to_influences(cols, W)
    cols = np.array([sk.index(n) for n in b.bones], dtype=np.int64)
    if cols.size == 1:
        return rigid(V, int(cols[0]))
    W = segment_weights(b.positions, cols, rig.positions, rig.seg_end, power=b.meta.get("power", 7.0))
    for bone, y_min in b.meta.get("bone_min_y", {}).items():
        k = list(b.bones).index(bone)
        W[:, k] *= smoothstep_np((b.positions[:, 1] - y_min) / 0.03)
    for bone, y_max in b.meta.get("bone_max_y", {}).items():
        k = list(b.bones).index(bone)
        W[:, k] *= smoothstep_np((y_max - b.positions[:, 1]) / 0.05)
    bl = b.meta.get("blend_in")
    if bl is not None:
        # normalise, then hand the root of a limb over from its bone to the parent
        W = W / W.sum(axis=1, keepdims=True)
        k = list(b.bones).index(bl["bone"])
        kp = list(b.bones).index(bl["into"])
        s_ax = (b.positions - np.asarray(bl["origin"])) @ np.asarray(bl["axis"])
        f = smoothstep_np((s_ax - bl["s0"]) / (bl["s1"] - bl["s0"]))
        moved = W[:, k] * (1.0 - f)
        W[:, k] -= moved
        W[:, kp] += moved
    return to_influences(cols, W)


def smoothstep_np(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def assemble(spec: CharacterSpec, rig: Rig | None = None) -> CharacterMesh:
    rig = rig or build_rig(spec.proportions)
    blocks = make_blocks(spec, rig)
    P, N, Cc, Js, Wt, I = [], [], [], [], [], []
    parts_v: dict = {}
    parts_t: dict = {}
    base = 0
    tbase = 0
    J = rig.skeleton.num_joints
    computed: dict[str, tuple] = {}
    order = [k for k, b in enumerate(blocks) if "transfer" not in b.meta or b.rigid is not None]
    order += [k for k, b in enumerate(blocks) if "transfer" in b.meta and b.rigid is None]
    skin_of: dict[int, tuple] = {}
    for k in order:
        b = blocks[k]
        pos = np.asarray(b.positions, dtype=np.float64)
        tri = np.asarray(b.triangles, dtype=np.int64)
        if not b.smooth:
            # hard edges: every triangle keeps its own vertices
            pos = pos[tri.reshape(-1)]
            tri = np.arange(pos.shape[0]).reshape(-1, 3)
        bb = Block(b.part, pos, tri, b.color, b.bones, b.rigid, b.smooth, b.weights, b.meta)
        src = b.meta.get("transfer")
        if src is not None and b.rigid is None:
            sp, st, sd = computed[src]
            j, w = to_influences(np.arange(J), transfer(pos, sp, st, sd))
        else:
            j, w = block_weights(rig, bb)
        computed.setdefault(b.part, (pos, tri, dense(j, w, J)))
        skin_of[k] = (pos, tri, j, w)
    for k, b in enumerate(blocks):
        pos, tri, j, w = skin_of[k]
        nrm = vertex_normals(pos, tri)
        col = np.concatenate((srgb_to_linear(b.color), [1.0]))
        name = b.part
        dup = 2
        while name in parts_v:
            name = f"{b.part}#{dup}"
            dup += 1
        parts_v[name] = (base, pos.shape[0])
        parts_t[name] = (tbase, tri.shape[0])
        P.append(pos)
        N.append(nrm)
        Cc.append(np.tile(col, (pos.shape[0], 1)))
        Js.append(j)
        Wt.append(w)
        I.append(tri + base)
        base += pos.shape[0]
        tbase += tri.shape[0]
    return CharacterMesh(
        rig=rig,
        blocks=tuple(blocks),
        positions=np.concatenate(P).astype(np.float32),
        normals=np.concatenate(N).astype(np.float32),
        colors=np.concatenate(Cc).astype(np.float32),
        joints=np.concatenate(Js).astype(np.uint16),
        weights=np.concatenate(Wt).astype(np.float32),
        indices=np.concatenate(I).reshape(-1).astype(np.uint32),
        part_vertices=parts_v,
        part_triangles=parts_t,
    )


def rest_model_matrices(rig: Rig) -> np.ndarray:
    sk = rig.skeleton
    pose = Pose.rest(sk)
    return local_to_model(sk, pose.local_matrices())


def to_model(spec: CharacterSpec, cm: CharacterMesh, clips=()) -> Model:
    sk = cm.rig.skeleton
    inv_bind = transform.inverse_affine(rest_model_matrices(cm.rig))
    J = sk.num_joints
    skin = Skin(name=f"{spec.name}_skin", joints=np.arange(J, dtype=np.int32), inverse_bind=inv_bind,
                skeleton_root=0)
    # the glTF writer hangs a skinned mesh on its own root node without a transform
    prim = Primitive(
        name=f"{spec.name}_body",
        node=0,
        positions=cm.positions,
        indices=cm.indices,
        normals=cm.normals,
        colors=cm.colors,
        joints=cm.joints,
        weights=cm.weights,
        skin=0,
        material=0,
    )
    mat = Material(name=f"{spec.name}_flat", base_color=np.array([1.0, 1.0, 1.0, 1.0]))
    parts = {}
    for name, (a, n) in cm.part_vertices.items():
        blk_rigid = -1
        b = next((b for b in cm.blocks if b.part == name.split("#")[0]), None)
        if b is not None and b.rigid is not None:
            blk_rigid = sk.index(b.rigid)
        parts[name] = [int(a), int(n), int(blk_rigid)]
    extras = {
        "character": spec.name,
        "title": spec.title,
        "height": float(spec.proportions.height),
        "parts": parts,
    }
    return Model(name=spec.name, skeleton=sk, skins=(skin,), primitives=(prim,), clips=tuple(clips),
                 materials=(mat,), extras=extras)


@dataclass(frozen=True, eq=False)
class Built:
    """A built character: the runtime model, its mesh with part ranges, and the
    locomotion solves (foot tracks, hips drop) by clip name."""

    spec: CharacterSpec
    model: Model
    mesh: CharacterMesh
    locomotion: dict


def build_character(spec: CharacterSpec) -> Built:
    """Mesh, skeleton, weights and every clip of one character (deterministic)."""
    from .clips import make_clips

    cm = assemble(spec)
    results: dict = {}
    clips = make_clips(cm.rig, spec, results)
    return Built(spec, to_model(spec, cm, clips), cm, results)
