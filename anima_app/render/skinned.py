"""Skinned characters on the GPU: instanced draws with the joint palettes in a float texture.

    chars = CharacterRenderer(renderer)              # once, after the Renderer (same context)
    view.characters = chars.frame(character_views, camera=view.camera)   # every frame
    renderer.draw(view, target)

``character_views`` are :class:`~anima_app.game.session.CharacterView`-like objects:
``world`` (4, 4) model matrix, ``joints_ms`` (J, 4, 4) model-space matrices of every
skeleton joint (``pose_model`` / the animator), ``hidden_joints`` (skeleton joint indices;
they and their descendants are left out of the colour pass, e.g. the head and hat in
first person; the shadow still has them) and ``model`` (an ``assets.model.Model``).

How it works:

- **Upload once per model** (:class:`SkinnedModel`, cached by model object): all
  primitives merged into one vertex buffer (position, normal, linear colour = vertex
  colour x material base colour, uv, 4 palette entries, 4 weights) and one index buffer
  sorted into draw groups by material texture / double-sidedness, its triangles in an order
  that reuses llvmpipe's cache of shaded vertices (``cache_order`` or meshoptimizer's, as
  ``vertex_shades`` counts them); a group of one colour
  takes it as a uniform (``UNIFORM_COLOR``). The *palette* of a model
  is every skin's joints plus one entry per rigid (unskinned) primitive's node, so rigid
  parts parented to joints (RobotExpressive) are drawn by the same shader.
- **Per frame** (:meth:`CharacterRenderer.frame`): for each model variant the palettes of
  all its instances, ``world @ joints_ms[entry_joint] @ entry_bind`` (N, P, 3, 4), are
  computed in one batched numpy product and written into ONE RGBA32F texture (a row per
  instance, three texels per entry) with one ``write`` for all instances of all variants.
  Nothing else is uploaded per frame.
- **Draws**: per variant, one instanced draw per material group in the lit pass (the
  instance's row is ``u_row_base + gl_InstanceID``), and one instanced depth draw per
  shadow cascade (``skinned_shadow.vert``); instances with hidden joints get their own
  draw with a cached index buffer that leaves out the triangles touching a vertex weighted
  more than half to hidden joints. Given the frame's camera, instances whose bounding
  sphere (palette joints + the mesh's reach beyond them) is outside the view frustum are
  left out of the lit pass; they still cast shadows.
- ``skinning="dqs"`` switches to dual-quaternion skinning (the palette holds a rotation
  quaternion, its dual part and a uniform scale per entry); the default is linear blend
  skinning, which matches glTF and the CPU reference (``anim.skinning``).

Lighting is the scene's (``skinned.frag`` includes the same ``lighting.glsl``): flat
colours, sRGB base-colour textures sampled as linear, per-face normals from derivatives
for models without normals. :meth:`CharacterRenderer.capture` returns the GPU-skinned
vertices of one character through transform feedback (the GPU-vs-CPU test uses it).

Why GPU skinning is the default on llvmpipe (figures in docs/performance.md, "Skinned
characters"): for 50 CesiumMen it costs about the same CPU as batched numpy skinning with
a per-frame upload of the skinned vertices, but keeps that work off the main thread and
uploads only the palettes (kilobytes instead of megabytes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import moderngl
import numpy as np

from ..assets.model import TextureSampler
from ..geometry import weld_ids
from ..mathx import quat
from .camera import frustum_planes, spheres_in_frustum, true_runs
from .shadow import _mat
from .texture_sampling import apply_sampler

SKINNING_MODES = ("lbs", "dqs")
VERTEX_FORMAT = "3f 3f 3f 2f 4f 4f"
VERTEX_ATTRS = ("in_position", "in_normal", "in_color", "in_uv", "in_joints", "in_weights")
PALETTE_UNIT = 3
TEXTURE_UNIT = 4
HIDDEN_WEIGHT = 0.5   # a vertex whose weight on hidden joints exceeds this is left out
# levels of detail: level k is the rest-posed mesh simplified by meshoptimizer (edge
# collapses ordered by quadric error, as Godot's importer makes its LODs) to about
# LOD_RATIOS[k - 1] of its triangles, with the mesh's own vertices; an instance is drawn at
# the coarsest level whose error is no larger than a texel of the shadow cascade, or a
# pixel of the lit pass, there
LOD_RATIOS = (1 / 2, 1 / 4, 1 / 8, 1 / 16)
LOD_MAX_ERROR = 0.05   # relative to the mesh's extent: the simplifier stops there
LOD_NORMAL_WEIGHT = 0.5   # of the vertex normals in the simplifier's error, against positions
_GL_SRGB8_ALPHA8 = 0x8C43


@dataclass(frozen=True)
class DrawGroup:
    """A run of the index buffer drawn with one program and texture."""

    first: int
    count: int
    texture: int | None      # a texture slot: SkinnedModel.texture_keys[texture] = (image, sampler)
    double_sided: bool
    flat: bool               # no normals in the file: per-face normals in the shader
    color: tuple[float, float, float] | None = None   # the linear colour of all its vertices, if one


def palette_layout(model) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Palette entries of a model: (entry skeleton joint (P,), entry bind (P, 4, 4)) and,
    per primitive, its vertices' (V, 4) palette entries.

    Skin s's joint k is entry ``skin_base[s] + k`` (bind = inverse bind matrix); each rigid
    primitive's node gets one entry (bind = identity), shared by primitives of one node.
    """
    joints, binds, skin_base = [], [], []
    n = 0
    for skin in model.skins:
        skin_base.append(n)
        joints.append(np.asarray(skin.joints, dtype=np.int64))
        binds.append(np.asarray(skin.inverse_bind, dtype=np.float64))
        n += len(skin.joints)
    rigid: dict[int, int] = {}
    per_prim = []
    for prim in model.primitives:
        v = prim.positions.shape[0]
        if prim.skin is not None:
            per_prim.append(np.asarray(prim.joints, dtype=np.int64) + skin_base[prim.skin])
            continue
        if prim.node not in rigid:
            rigid[prim.node] = n
            joints.append(np.array([prim.node], dtype=np.int64))
            binds.append(np.eye(4)[None])
            n += 1
        e = np.zeros((v, 4), dtype=np.int64)
        e[:, 0] = rigid[prim.node]
        per_prim.append(e)
    if not joints:
        return np.zeros(0, np.int64), np.zeros((0, 4, 4)), per_prim
    return np.concatenate(joints), np.concatenate(binds), per_prim


def hidden_joint_mask(skeleton, hidden) -> np.ndarray:
    """(J,) bool: the hidden joints and all their descendants (parents come first)."""
    parents = np.asarray(skeleton.parents)
    mask = np.zeros(parents.shape[0], dtype=bool)
    hidden = [int(h) for h in hidden if 0 <= int(h) < mask.shape[0]]
    mask[hidden] = True
    for i in range(mask.shape[0]):  # once per hidden set (cached), not per frame
        if parents[i] >= 0 and mask[parents[i]]:
            mask[i] = True
    return mask


def palettes_lbs(world: np.ndarray, joints_ms: np.ndarray, entry_joint: np.ndarray,
                 entry_bind: np.ndarray) -> np.ndarray:
    """(N, P, 3, 4) world-space skinning matrices (the top 3 rows), float32."""
    m = np.matmul(joints_ms[:, entry_joint], entry_bind)          # (N, P, 4, 4)
    return np.matmul(world[:, None, :3, :], m).astype(np.float32)  # (N, P, 3, 4)


def palettes_dqs(lbs: np.ndarray) -> np.ndarray:
    """(N, P, 3, 4) dual-quaternion palette from (N, P, 3, 4) matrices: rotation quaternion,
    dual part, (uniform scale, 0, 0, 0). Non-uniform scale is approximated by its mean."""
    m = lbs.astype(np.float64)
    r = m[..., :3, :3]
    det = np.linalg.det(r)
    s = np.cbrt(np.abs(det))
    safe = np.where(s > 1e-12, s, 1.0)
    q = quat.from_matrix3(r / safe[..., None, None])                 # (N, P, 4) x, y, z, w
    t = np.concatenate((m[..., :3, 3], np.zeros(m.shape[:-2] + (1,))), axis=-1)
    d = 0.5 * quat.mul(t, q)                                         # dual = 0.5 * (t, 0) q
    out = np.zeros(m.shape[:-2] + (3, 4))
    out[..., 0, :] = q
    out[..., 1, :] = d
    out[..., 2, 0] = s
    return out.astype(np.float32)


class SkinnedModel:
    """The GPU resources of one model variant, uploaded once (see the module docstring)."""

    def __init__(self, owner: CharacterRenderer, model):
        ctx = owner.ctx
        self.model = model
        self.entry_joint, self.entry_bind, entries = palette_layout(model)
        self.palette_size = int(self.entry_joint.shape[0])
        prims = [p for p in model.primitives if p.indices.size and p.positions.shape[0]]
        idx_prims = {id(p) for p in prims}
        entries = [e for p, e in zip(model.primitives, entries) if id(p) in idx_prims]
        verts, tri_keys, tris, ranges = [], [], [], []
        slots: dict[tuple, int] = {}   # (Model.images index, TextureSampler) -> texture slot
        base = 0
        for prim, ent in zip(prims, entries):
            v = prim.positions.shape[0]
            mat = model.materials[prim.material] if prim.material is not None and \
                prim.material < len(model.materials) else None
            color = np.ones((v, 3), np.float32) if prim.colors is None else prim.colors[:, :3]
            tex = None
            if mat is not None:
                color = color * mat.base_color[:3]
                if mat.texture is not None and prim.uvs is not None and mat.texture < len(model.images):
                    tex = slots.setdefault((int(mat.texture), mat.sampler), len(slots))
            normals = prim.normals if prim.normals is not None else np.zeros((v, 3), np.float32)
            uvs = prim.uvs if prim.uvs is not None else np.zeros((v, 2), np.float32)
            if prim.skin is not None:
                weights = prim.weights
            else:
                weights = np.zeros((v, 4), np.float32)
                weights[:, 0] = 1.0
            verts.append(np.concatenate((prim.positions, normals, color, uvs, ent.astype(np.float32),
                                         weights), axis=1).astype(np.float32))
            t = prim.indices.reshape(-1, 3).astype(np.int64) + base
            key = (tex if tex is not None else -1, bool(mat.double_sided) if mat else False,
                   prim.normals is None)
            tris.append(t)
            tri_keys.append(key)
            ranges.append((base, base + v))
            base += v
        self.vertex_ranges = ranges          # per drawn primitive: [v0, v1) in the vertex buffer
        self.primitives = prims
        self.vertex_count = base
        self.triangle_count = int(sum(t.shape[0] for t in tris))
        data = np.concatenate(verts) if verts else np.zeros((0, 19), np.float32)
        self._vertex_data = data
        self._tris = tris
        self._tri_keys = tri_keys
        self.vbo = ctx.buffer(data.tobytes()) if base else None
        self.groups, order = self._grouped([np.ones(t.shape[0], bool) for t in tris], cache=True)
        self.ibo = ctx.buffer(order.astype(np.uint32).tobytes()) if order.size else None
        self.shadow_count = int(order.size)
        # the shadow pass draws only the faces turned to the sun (culling the others costs
        # llvmpipe almost nothing; setting them up is most of a small triangle's cost) when
        # that leaves the same depth: every material one-sided and the surface closed
        self.closed = bool(tris) and not any(g.double_sided for g in self.groups) and \
            open_edge_fraction(data[:, :3], np.concatenate(tris)) <= CLOSED_OPEN_EDGES
        self.texture_keys = {slot: key for key, slot in slots.items()}
        self.textures = {}
        for g in self.groups:
            if g.texture is not None and g.texture not in self.textures:
                image, sampler = self.texture_keys[g.texture]
                self.textures[g.texture] = owner.upload_texture(model.images[image], sampler)
        self._owner = owner
        self._vaos: dict[tuple, moderngl.VertexArray] = {}
        self._hidden: dict[tuple, tuple[moderngl.Buffer | None, list[DrawGroup]]] = {}
        sk = model.skeleton
        self.joint_count = len(sk.names)
        self._rest_points: np.ndarray | None = None
        self.reach = self._reach()
        self._lods: dict[int, tuple[moderngl.Buffer | None, list[DrawGroup], int]] = {}
        self._levels: list[tuple[list[np.ndarray], float]] | None = None   # simplify_levels
        self._lod_errors = np.zeros(0)   # the levels' errors (lod_errors), made with them

    def bounding_spheres(self, world: np.ndarray, joints_ms: np.ndarray,
                         scale: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """World-space spheres (centres (N, 3), radii (N,)) holding each posed instance: the
        palette joints' box plus how far the mesh reaches beyond its joints (at rest).
        ``scale``: the instances' ``instance_scale(world)``, if the caller has it."""
        jt = joints_ms[:, self.entry_joint][..., :3, 3]                           # (N, P, 3)
        pj = jt @ world[:, :3, :3].transpose(0, 2, 1) + world[:, None, :3, 3]     # world space
        centre = 0.5 * (pj.min(axis=1) + pj.max(axis=1))
        d = pj - centre[:, None]
        r = np.sqrt((d * d).sum(axis=2).max(axis=1))
        if scale is None:
            scale = instance_scale(world)
        return centre, r + self.reach * scale

    def _reach(self) -> float:
        """How far (model units) any rest-posed vertex lies from its nearest palette joint."""
        from ..anim.skinning import pose_model, posed_positions

        if not self.palette_size or not self.primitives:
            return 0.0
        rest = pose_model(self.model, None, 0.0)
        pts = np.concatenate([posed_positions(self.model, p, rest) for p in self.primitives])
        self._rest_points = pts   # (V, 3) in vertex-buffer order (the levels of detail use them)
        jp = rest[self.entry_joint, :3, 3]
        best = np.full(pts.shape[0], np.inf)
        for k in range(0, jp.shape[0], 16):   # at upload: bounded memory, not per frame
            d = np.linalg.norm(pts[:, None, :] - jp[None, k:k + 16], axis=2).min(axis=1)
            best = np.minimum(best, d)
        return float(best.max()) * 1.05

    @property
    def lod_errors(self) -> np.ndarray:
        """(L,) each level of detail's error (model units, growing with the level; rest
        pose): none without a rest pose (nothing to simplify). Simplified on first use."""
        if self._levels is None:
            self._levels = simplify_levels(self._rest_points, self._vertex_data[:, 3:6], self.vertex_ranges,
                                           self._tris) \
                if self._rest_points is not None else []
            self._lod_errors = np.array([e for _, e in self._levels], np.float64)
        return self._lod_errors

    def lod(self, level: int) -> tuple[moderngl.Buffer | None, list[DrawGroup], int]:
        """Index buffer, draw groups and index count of level of detail ``level`` (>= 1, up
        to ``len(lod_errors)``), made on first use: ``simplify_levels``' triangles, which
        use only the mesh's vertices, so the vertex buffer is the same."""
        hit = self._lods.get(level)
        if hit is not None:
            return hit
        if level > len(self.lod_errors):   # (simplified on first use)
            raise IndexError(f"level of detail {level}: the model has {len(self.lod_errors)}")
        tris = self._levels[level - 1][0]
        groups, order = self._grouped([np.ones(t.shape[0], bool) for t in tris], tris)
        ibo = self._owner.ctx.buffer(order.astype(np.uint32).tobytes()) if order.size else None
        hit = self._lods[level] = (ibo, groups, int(order.size))
        return hit

    def lod_level(self, scale: np.ndarray, size_ws: np.ndarray) -> np.ndarray:
        """Per instance, the coarsest level whose error (times the instance's ``scale``) is no
        larger than ``size_ws`` (a texel or a pixel there, world units); 0: the full mesh."""
        return levels_that_fit(self.lod_errors, scale, size_ws)

    def _grouped(self, keep, tris=None, cache: bool = False) -> tuple[list[DrawGroup], np.ndarray]:
        """Sort the kept triangles by draw key: (groups, index array). In each group the
        triangles go in an order that reuses shaded vertices: by their lowest vertex, then
        with ``cache`` (the full mesh, at upload) ``cache_order``'s greedy one (a Python
        loop: the levels of detail and hidden-joint draws, made during play, skip it), or
        meshoptimizer's where ``vertex_shades`` counts at least ``MESHOPT_MIN_GAIN`` fewer
        shadings for it (both in C or batched: about a millisecond for a character)."""
        by_key: dict[tuple, list[np.ndarray]] = {}
        for t, key, k in zip(self._tris if tris is None else tris, self._tri_keys, keep):
            if k.any():
                by_key.setdefault(key, []).append(t[k])
        groups, parts, first = [], [], 0
        for key in sorted(by_key, key=lambda k: (k[0], k[1], k[2])):
            tri = np.concatenate(by_key[key])
            # triangles in the order of their lowest vertex: llvmpipe's vertex cache is
            # small, so index locality saves vertex-shader runs (random order: +40%)
            tri = tri[np.argsort(tri.min(axis=1), kind="stable")]
            if cache:
                tri = tri[cache_order(tri)]
            # meshoptimizer's order where it shades clearly fewer vertices through llvmpipe's
            # vertex splitter (vertex_shades): CesiumMan's mesh and levels of detail (4 %
            # and 23-30 % fewer); for the townsfolk it saves 0.4-2.5 %, and their lit pass
            # was no faster with it (three interleaved runs, if anything slower)
            other = meshopt_cache_order(tri)
            if vertex_shades(other.reshape(-1)) < (1.0 - MESHOPT_MIN_GAIN) * vertex_shades(tri.reshape(-1)):
                tri = other
            idx = tri.reshape(-1)
            cols = self._vertex_data[idx, 6:9]
            # one colour for the whole group (no vertex colours, one material): a uniform,
            # not a vertex attribute interpolated per triangle and fragment
            color = tuple(float(c) for c in cols[0]) if cols.size and (cols == cols[0]).all() else None
            groups.append(DrawGroup(first, int(idx.size), None if key[0] < 0 else key[0], key[1], key[2], color))
            parts.append(idx)
            first += int(idx.size)
        return groups, (np.concatenate(parts) if parts else np.zeros(0, np.int64))

    def hidden_draw(self, hidden: tuple[int, ...]) -> tuple[moderngl.Buffer | None, list[DrawGroup]]:
        """Index buffer and groups without the triangles weighted to ``hidden`` (cached)."""
        hit = self._hidden.get(hidden)
        if hit is not None:
            return hit
        mask_j = hidden_joint_mask(self.model.skeleton, hidden)
        entry_hidden = mask_j[self.entry_joint].astype(np.float32) if self.palette_size else np.zeros(0)
        d = self._vertex_data
        ent = d[:, 11:15].astype(np.int64)
        w = d[:, 15:19]
        hw = (w * entry_hidden[ent]).sum(axis=1) if self.palette_size else np.zeros(d.shape[0])
        gone = hw > HIDDEN_WEIGHT
        keep = [~gone[t].any(axis=1) for t in self._tris]
        groups, order = self._grouped(keep)
        ibo = self._owner.ctx.buffer(order.astype(np.uint32).tobytes()) if order.size else None
        self._hidden[hidden] = (ibo, groups)
        return ibo, groups

    def vao(self, program: moderngl.Program, ibo: moderngl.Buffer | None = None) -> moderngl.VertexArray:
        ibo = ibo or self.ibo
        key = (program.glo, ibo.glo)
        v = self._vaos.get(key)
        if v is None:
            attrs = [a for a in VERTEX_ATTRS if a in program]
            fmt = " ".join(f if a in attrs else f"{_size(f)}x" for f, a in zip(VERTEX_FORMAT.split(), VERTEX_ATTRS))
            v = self._owner.ctx.vertex_array(program, [(self.vbo, fmt, *attrs)], index_buffer=ibo,
                                             index_element_size=4)
            self._vaos[key] = v
        return v

    def release(self) -> None:
        for v in self._vaos.values():
            v.release()
        self._vaos.clear()
        for ibo, _ in self._hidden.values():
            if ibo is not None:
                ibo.release()
        self._hidden.clear()
        for ibo, _, _ in self._lods.values():
            if ibo is not None:
                ibo.release()
        self._lods.clear()
        for t in self.textures.values():
            t.release()
        for b in (self.vbo, self.ibo):
            if b is not None:
                b.release()
        self.vbo = self.ibo = None


def levels_that_fit(errors: np.ndarray, scale, size_ws) -> np.ndarray:
    """Per instance, how many levels of detail have an error (``errors`` (L,) or (N, L),
    growing with the level; inf pads a model with fewer) times the ``scale`` no larger than
    ``size_ws``: the coarsest level that fits (the levels that fit are a prefix)."""
    scale = np.asarray(scale, np.float64)
    if errors.shape[-1] == 0:
        return np.zeros(np.shape(scale), np.intp)
    fits = errors * scale[..., None] <= np.asarray(size_ws, np.float64)[..., None]
    return fits.sum(axis=-1, dtype=np.intp)


def instance_scale(world: np.ndarray) -> np.ndarray:
    """(N,) each model matrix's largest axis scale (the largest column norm of its 3x3)."""
    m = world[:, :3, :3]
    return np.sqrt((m * m).sum(axis=1).max(axis=1))


def simplify_levels(points: np.ndarray, normals: np.ndarray, ranges, tris, ratios=LOD_RATIOS,
                    max_error: float = LOD_MAX_ERROR) -> list[tuple[list[np.ndarray], float]]:
    """The levels of detail of a mesh: per level, each primitive's triangles (indices into
    ``points``, (T, 3)) and the level's error (``points``' units). Each primitive
    (``ranges``: its [v0, v1) in ``points``; ``tris``: its triangles) is simplified from the
    full mesh to about ``ratios[k]`` of its triangles by meshoptimizer (``render.simplify``):
    edge collapses in the order of their quadric error, onto the mesh's own vertices, with
    the vertex normals (weight ``LOD_NORMAL_WEIGHT``) in the metric, so the shading keeps
    its shape too; vertices that share a position but not their attributes (a seam of
    colour or normal) are kept apart, and open borders keep their shape. The error is the
    simplifier's (the surface's and the normals' deviation) times the primitive's extent,
    the largest over the primitives, and at least the previous level's. A level that would
    keep more than 90 % of the one before, or whose error exceeds ``max_error`` of the
    mesh's extent, ends the list."""
    from .simplify import simplify, simplify_scale

    levels: list[tuple[list[np.ndarray], float]] = []
    last_count, last_error = sum(int(t.shape[0]) for t in tris), 0.0
    extent = float((points.max(axis=0) - points.min(axis=0)).max()) if points.size else 0.0
    weights = np.full(3, LOD_NORMAL_WEIGHT, np.float32)
    scales = [simplify_scale(points[v0:v1]) if t.size else 0.0 for t, (v0, v1) in zip(tris, ranges)]
    for ratio in ratios:
        level, error = [], last_error
        for t, (v0, v1), scale in zip(tris, ranges, scales):
            if t.size == 0:
                level.append(t)
                continue
            out, err = simplify(t - v0, points[v0:v1], normals[v0:v1], weights,
                                max(3, int(t.size * ratio) // 3 * 3), max_error)
            level.append(out.reshape(-1, 3).astype(np.int64) + v0)
            error = max(error, err * scale)
        count = sum(int(t.shape[0]) for t in level)
        if count > 0.9 * last_count or error > max_error * extent:
            break
        levels.append((level, error))
        last_count, last_error = count, error
    return levels


CLOSED_OPEN_EDGES = 0.01   # a surface counts as closed with at most this share of open edges


def open_edge_fraction(positions: np.ndarray, tris: np.ndarray) -> float:
    """The share of the (T, 3) triangles' edges that only one triangle uses, with vertices
    at the same position (to 1e-5) welded: 0 for a closed surface, whatever its seams."""
    if tris.size == 0:
        return 1.0
    t = weld_ids(positions, decimals=5)[tris]
    edges = np.sort(np.concatenate((t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]])), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return float((counts == 1).sum()) / float(counts.size)


# the lit pass hands a long run of instances to the driver in pieces of about this many
# triangles (CharacterFrame.draw_color): 50 CesiumMen in pieces of 6 instances gave a
# finished frame of 52 ms and a pipelined one of 39 (four interleaved rounds; whole: 57 and
# 45; pieces of 3: 56 and 63, when llvmpipe's main thread waits for a free scene)
SUBMIT_TRIANGLES = 30000
VERTEX_CACHE_SLOTS = 256   # llvmpipe's draw module: a direct-mapped cache of shaded vertices
VERTEX_SEGMENT = 1023      # ... emptied every 1024 indices, whole triangles: every 1023
MESHOPT_MIN_GAIN = 0.03    # meshoptimizer's triangle order where it saves this share of shadings


def vertex_shades(indices, slots: int = VERTEX_CACHE_SLOTS, segment: int = VERTEX_SEGMENT) -> int:
    """How many times llvmpipe's vertex splitter (Mesa's draw_pt_vsplit) runs the vertex
    shader for a triangle list with these indices: it splits the list into segments of
    ``segment`` indices and, in each, shades a vertex unless it is in a direct-mapped cache
    of ``slots`` vertices (slot: index mod slots) emptied at the segment's start. This
    model gives GL_ARB_pipeline_statistics_query's count exactly (tested).

    Batched: an index is a hit exactly when the last earlier index of its segment in its
    slot is the same vertex, so a stable sort by (segment, slot) puts each next to that one."""
    idx = np.asarray(indices, np.int64).reshape(-1)
    if idx.size == 0:
        return 0
    key = (np.arange(idx.size) // segment) * slots + idx % slots
    order = np.argsort(key, kind="stable")
    k, v = key[order], idx[order]
    hits = (k[1:] == k[:-1]) & (v[1:] == v[:-1])
    return int(idx.size - hits.sum())


def meshopt_cache_order(tris: np.ndarray) -> np.ndarray:
    """The (T, 3) triangles in meshoptimizer's vertex cache order (its Forsyth-style
    optimizer for a small LRU cache), each kept in its own winding."""
    import meshoptimizer

    idx = np.ascontiguousarray(np.asarray(tris, np.int64).reshape(-1), dtype=np.uint32)
    out = np.empty_like(idx)
    meshoptimizer.optimize_vertex_cache(out, idx, idx.size, int(idx.max()) + 1 if idx.size else 0)
    return out.astype(np.int64).reshape(-1, 3)


def cache_order(tris: np.ndarray, slots: int = VERTEX_CACHE_SLOTS, recent: int = 4) -> np.ndarray:
    """An order of the (T, 3) triangles that reuses shaded vertices: greedily, the next
    triangle is the one (among those sharing a vertex with the last ``recent`` ones) with
    the most corners still in a direct-mapped cache of ``slots`` vertices (slot: index mod
    slots), as llvmpipe's vertex splitter keeps them; when none is left there, the first
    unused one in the given order. Once per upload (a loop over triangles, not per frame)."""
    trl = np.asarray(tris, np.int64).tolist()
    n = len(trl)
    adj: dict[int, list[int]] = {}
    for k, t in enumerate(trl):
        for v in t:
            adj.setdefault(v, []).append(k)
    used = [False] * n
    cache: dict[int, int] = {}
    out: list[int] = []
    nxt = 0
    while len(out) < n:
        best, best_hits = -1, -1
        for k in out[-recent:]:
            for v in trl[k]:
                for q in adj[v]:
                    if not used[q]:
                        a, b, c = trl[q]
                        hits = (cache.get(a % slots) == a) + (cache.get(b % slots) == b) + (cache.get(c % slots) == c)
                        if hits > best_hits:
                            best, best_hits = q, hits
        if best < 0:
            while used[nxt]:
                nxt += 1
            best = nxt
        used[best] = True
        out.append(best)
        for v in trl[best]:
            cache[v % slots] = v
    return np.asarray(out, np.intp)


def _size(fmt: str) -> int:
    n, t = int(fmt[:-1]), fmt[-1]
    return n * {"f": 4}[t]


@dataclass
class _Run:
    """Consecutive palette rows of one variant drawn together (hidden: its joint set)."""

    row: int
    count: int
    hidden: tuple[int, ...]
    lod: int = 0   # level of detail (0: the full mesh)


@dataclass
class _Batch:
    gpu: SkinnedModel
    row: int
    count: int
    runs: list[_Run]
    scale: np.ndarray | None = None   # (count,) each instance's largest axis scale


class CharacterFrame:
    """The skinned characters of one frame, a :class:`DynamicDrawable` for ``FrameView.characters``."""

    casts_shadow = True
    culls_by_cascade = True   # draw_shadow draws only shadows.instances_in_cascade(self)

    def __init__(self, owner: CharacterRenderer, batches: list[_Batch], casts_shadow: bool = True,
                 bounds: tuple[np.ndarray, np.ndarray] | None = None, screen: tuple | None = None):
        self.owner = owner
        self.batches = batches
        self.casts_shadow = casts_shadow
        self.bounds = bounds
        self.screen = screen   # (eye, near plane, pixel size per metre of distance), or None
        self._shadow_pixels: tuple | None = None
        self.instances = sum(b.count for b in batches)
        self.triangles = sum(b.count * b.gpu.triangle_count for b in batches)

    def shadow_pixel_ws(self, sun_direction) -> np.ndarray | None:
        """Per palette row, the world size of a screen pixel at the nearest point of the
        instance's shadow: its bounding sphere swept along the light until the sphere's top
        has dropped to its bottom (where the ground is, roughly), capped at 10 radii for a
        low sun. None without the frame's camera and pixel size, or without bounds.

        An instance's shadow is drawn at the coarsest level of detail whose error is no
        larger than this nor than a texel of the cascade: a finer shadow could not show on
        screen there. Computed once a frame (both cascades ask)."""
        if self.screen is None or self.bounds is None or sun_direction is None:
            return None
        key = tuple(np.asarray(sun_direction, float).tolist())
        if self._shadow_pixels is not None and self._shadow_pixels[0] == key:
            return self._shadow_pixels[1]
        eye, near_plane, per_metre = self.screen
        c, r = self.bounds
        light = np.asarray(sun_direction, float)
        light = light / max(float(np.linalg.norm(light)), 1e-12)
        reach = np.minimum(2.0 * r / max(-light[1], 1e-6), 10.0 * r)   # the sweep's length
        t = np.minimum(np.maximum((np.asarray(eye, float) - c) @ light, 0.0), reach)   # the nearest point on it
        d = np.linalg.norm(c + t[:, None] * light - eye, axis=1)
        px = np.maximum(d - r, near_plane) * per_metre
        self._shadow_pixels = (key, px)
        return px

    def shadow_bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """World-space spheres (centres (N, 3), radii (N,)) around every instance, shown or
        culled (the shadow maps restore only the texels under them), or None if unknown."""
        return self.bounds

    def draw_shadow(self, shadows, light_vp: np.ndarray) -> None:
        """Depth of the instances that reach this cascade (``shadows.instances_in_cascade``;
        all when it cannot tell), in runs of consecutive palette rows."""
        o = self.owner
        prog = o.shadow_program
        prog["u_light_vp"].write(_mat(light_vp))
        o.bind_palette(prog)
        pick = getattr(shadows, "instances_in_cascade", None)
        mask = pick(self) if pick is not None else None
        texel = getattr(shadows, "cascade_texel_ws", None)
        texel = texel() if texel is not None and o.lod else None
        pixels = self.shadow_pixel_ws(getattr(shadows, "sun_direction", None)) if texel is not None else None
        ctx = o.ctx
        ctx.front_face = "ccw"
        ctx.cull_face = "back"
        for b in self.batches:
            if b.gpu.ibo is None:
                continue
            if b.gpu.closed and o.cull_shadow_faces:
                ctx.enable(moderngl.CULL_FACE)
            else:
                ctx.disable(moderngl.CULL_FACE)
            reach = np.ones(b.count, bool) if mask is None else mask[b.row:b.row + b.count]
            if texel is not None and b.scale is not None:
                size = texel if pixels is None else np.maximum(texel, pixels[b.row:b.row + b.count])
                level = b.gpu.lod_level(b.scale, size)
            else:
                level = np.zeros(b.count, np.intp)
            for lv in np.unique(level[reach]).tolist():
                ibo, count = (b.gpu.ibo, b.gpu.shadow_count) if lv == 0 else b.gpu.lod(lv)[::2]
                if ibo is None:
                    continue
                for start, end in true_runs(reach & (level == lv)):
                    prog["u_row_base"].value = b.row + start
                    b.gpu.vao(prog, ibo).render(moderngl.TRIANGLES, vertices=count, instances=end - start)
        ctx.disable(moderngl.CULL_FACE)   # (the rest of the shadow pass draws without culling)

    def draw_color(self, pass_ctx) -> None:
        o = self.owner
        ctx = o.ctx
        prepared = set()
        cull = o.renderer.settings.cull_back_faces if o.renderer is not None else True
        submit = getattr(pass_ctx, "submit", None)
        for b in self.batches:
            for run in b.runs:
                if run.hidden:
                    ibo, groups = b.gpu.hidden_draw(run.hidden)
                elif run.lod:
                    ibo, groups, _ = b.gpu.lod(run.lod)
                else:
                    ibo, groups = b.gpu.ibo, b.gpu.groups
                if ibo is None:
                    continue
                # each group's program once for the run, not again for every piece
                progs = [o.color_program(g.texture is not None, g.flat, g.color is not None) for g in groups]
                # a long run goes in pieces of about SUBMIT_TRIANGLES, each handed to the
                # driver before the next is issued: the rasteriser shades one piece while
                # the vertices of the next are shaded here (llvmpipe: on this thread)
                tris = max(1, sum(g.count for g in groups) // 3)
                step = run.count if submit is None else max(1, SUBMIT_TRIANGLES // tris)
                for start in range(0, run.count, step):
                    count = min(step, run.count - start)
                    for g, prog in zip(groups, progs):
                        if prog.glo not in prepared:
                            pass_ctx.prepare_lit(prog)
                            o.bind_palette(prog)
                            prepared.add(prog.glo)
                        if g.color is not None:
                            prog["u_color"].value = g.color
                        if g.texture is not None:
                            b.gpu.textures[g.texture].use(TEXTURE_UNIT)
                            prog["u_base_texture"].value = TEXTURE_UNIT
                        if cull and not g.double_sided:
                            ctx.enable(moderngl.CULL_FACE)
                        else:
                            ctx.disable(moderngl.CULL_FACE)
                        prog["u_row_base"].value = run.row + start
                        b.gpu.vao(prog, ibo).render(moderngl.TRIANGLES, vertices=g.count, first=g.first,
                                                    instances=count)
                    if submit is not None:
                        submit()   # (the driver shades this piece while the next is issued)
        if cull:
            ctx.enable(moderngl.CULL_FACE)


class CharacterRenderer:
    """Owns the skinned-character programs, the per-model uploads and the palette texture.

    ``renderer`` is the scene's :class:`~anima_app.render.renderer.Renderer` (its context
    and shader library are used). ``skinning`` is ``"lbs"`` (default) or ``"dqs"``.
    """

    def __init__(self, renderer, skinning: str = "lbs"):
        if skinning not in SKINNING_MODES:
            raise ValueError(f"skinning must be one of {SKINNING_MODES}, got {skinning!r}")
        self.renderer = renderer
        self.ctx: moderngl.Context = renderer.ctx
        self.shaders = renderer.shaders
        self.skinning = skinning
        self.lod = True   # draw far instances and shadows at coarser levels of detail (SkinnedModel.lod)
        self.cull_shadow_faces = True   # closed one-sided models: only their faces turned to the sun in the shadow maps
        self._defines = {"SKIN_DQS": 1} if skinning == "dqs" else {}
        self.shadow_program = self.shaders.program("skinned_shadow.vert", "shadow.frag", defines=self._defines)
        self._models: dict[int, SkinnedModel] = {}
        self._palette: moderngl.Texture | None = None
        self._palette_data = np.zeros((0, 0, 4), np.float32)
        self.last_update_s = 0.0

    # -- resources -------------------------------------------------------------------------

    def color_program(self, textured: bool, flat: bool, uniform_color: bool = False) -> moderngl.Program:
        defines = dict(self._defines)
        defines.update(getattr(self.renderer, "frame_lit_defines", {}))
        if textured:
            defines["BASE_TEXTURE"] = 1
        if flat:
            defines["FLAT_NORMALS"] = 1
        if uniform_color:
            defines["UNIFORM_COLOR"] = 1
        return self.shaders.program("skinned.vert", "skinned.frag", defines=defines)

    def upload(self, model) -> SkinnedModel:
        """The model's GPU resources (uploaded on first use, then cached)."""
        gpu = self._models.get(id(model))
        if gpu is None or gpu.model is not model:
            if gpu is not None:   # (a cached model keeps its Model alive, so ids are not reused)
                gpu.release()
            gpu = SkinnedModel(self, model)
            if self.lod:   # every level now, with the upload: made on first use in play, each
                for level in range(1, len(gpu.lod_errors) + 1):   # was a 7-10 ms hitch
                    gpu.lod(level)
            self._models[id(model)] = gpu
        return gpu

    def upload_texture(self, image: np.ndarray, sampler: TextureSampler | None = None) -> moderngl.Texture:
        """A base-colour texture (sRGB, so it samples linear), filtered and wrapped as the
        material's glTF sampler says (``texture_sampling.apply_sampler``)."""
        img = np.ascontiguousarray(image, dtype=np.uint8)
        h, w = img.shape[:2]
        tex = self.ctx.texture((w, h), 4, img.tobytes(), internal_format=_GL_SRGB8_ALPHA8)
        apply_sampler(tex, sampler or TextureSampler())
        return tex

    def bind_palette(self, prog: moderngl.Program) -> None:
        self._palette.use(PALETTE_UNIT)
        prog["u_palette"].value = PALETTE_UNIT

    def _ensure_palette(self, rows: int, width: int) -> np.ndarray:
        h, w = self._palette_data.shape[:2]
        if rows > h or width > w:
            h2 = max(rows, 2 * h, 16)
            w2 = max(width, w)
            if self._palette is not None:
                self._palette.release()
            self._palette = self.ctx.texture((w2, h2), 4, dtype="f4")
            self._palette.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self._palette_data = np.zeros((h2, w2, 4), np.float32)
        return self._palette_data

    # -- per frame -------------------------------------------------------------------------

    def frame(self, views, casts_shadow: bool = True, camera=None, pixel_height: int | None = None
              ) -> list[CharacterFrame]:
        """Write all palettes of this frame (one texture write) and return the drawable.

        With ``camera`` (a ``CameraView``), instances whose bounding sphere lies outside its
        view frustum are left out of the lit pass (they still cast shadows). With the
        target's ``pixel_height`` too, each is drawn at the coarsest level of detail whose
        error is no larger than a pixel at its nearest point (``SkinnedModel.lod``), unless
        it has hidden joints. The shadow passes pick levels by their cascade's texel, or by
        the pixel where the instance's shadow lies when that is larger
        (``CharacterFrame.shadow_pixel_ws``).
        """
        import time

        t0 = time.perf_counter()
        by_model: dict[int, list] = {}
        for v in views:
            by_model.setdefault(id(v.model), []).append(v)
        if not by_model:
            self.last_update_s = time.perf_counter() - t0
            return []
        planes = frustum_planes(camera.view_proj) if camera is not None else None
        # world size of a pixel per metre of distance (the lit pass's and the shadows' detail)
        per_metre = None
        if self.lod and camera is not None and pixel_height:
            per_metre = 2.0 * math.tan(math.radians(camera.fov_y_deg) / 2.0) / float(pixel_height)
        # every instance at once where the models do not matter (in group order): the scales,
        # the frustum test, the distance and the level of detail; per model only its joints'
        # bounds and palettes (the models' joint counts differ)
        groups = list(by_model.values())
        gpus = [self.upload(g[0].model) for g in groups]
        starts = np.cumsum([0] + [len(g) for g in groups]).tolist()
        world_all = np.stack([np.asarray(v.world, np.float64) for g in groups for v in g])
        scale_all = instance_scale(world_all)
        joints_of, bounded = [], []
        for k, (group, gpu) in enumerate(zip(groups, gpus)):
            joints_of.append(np.stack([np.asarray(v.joints_ms) for v in group]))
            if gpu.palette_size:
                a, b = starts[k], starts[k + 1]
                bounded.append((k, gpu.bounding_spheres(world_all[a:b], joints_of[k], scale_all[a:b])))
        n_all = world_all.shape[0]
        visible_all = np.ones(n_all, dtype=bool)
        level_all = np.zeros(n_all, np.intp)
        spheres: list[tuple[np.ndarray, np.ndarray]] | None = [] if len(bounded) == len(groups) else None
        if bounded:   # (no joints: no bounds; the shadows copy all)
            at = np.concatenate([np.arange(starts[k], starts[k + 1]) for k, _ in bounded])
            centres = np.concatenate([c for _, (c, _) in bounded])
            radii = np.concatenate([r for _, (_, r) in bounded])
            if planes is not None:
                visible_all[at] = spheres_in_frustum(centres, radii, planes)
            if per_metre is not None:
                d = centres - camera.eye
                near = np.maximum(np.sqrt((d * d).sum(axis=1)) - radii, camera.near)
                n_levels = max(len(gpus[k].lod_errors) for k, _ in bounded)
                errors = np.full((len(at), n_levels), np.inf)   # each instance's model's levels
                i = 0
                for k, _ in bounded:
                    e = gpus[k].lod_errors
                    errors[i:i + starts[k + 1] - starts[k], :len(e)] = e
                    i += starts[k + 1] - starts[k]
                level_all[at] = levels_that_fit(errors, scale_all[at], near * per_metre)
        sph_of = dict(bounded)
        plans = []
        rows = 0
        width = 0
        for k, (group, gpu) in enumerate(zip(groups, gpus)):
            a, b = starts[k], starts[k + 1]
            world, joints, scale = world_all[a:b], joints_of[k], scale_all[a:b]
            visible = visible_all[a:b]
            # visible instances first: without hidden joints (one run), then one run per
            # hidden set; then the culled ones (drawn into the shadow maps only)
            hidden = [tuple(sorted(int(h) for h in (v.hidden_joints or ()))) for v in group]
            level = level_all[a:b]
            if any(hidden):
                level = level.copy()
                level[[bool(h) for h in hidden]] = 0
            order = sorted(range(len(group)), key=lambda i: (not visible[i], hidden[i], level[i]))
            if spheres is not None:
                c, r = sph_of[k]
                spheres.append((c[order], r[order]))   # sphere k: palette row k
            plans.append((gpu, world[order], joints[order], [hidden[i] for i in order],
                          int(visible.sum()), rows, scale[order], level[order]))
            rows += len(group)
            width = max(width, 3 * gpu.palette_size)
        data = self._ensure_palette(rows, max(width, 3))
        batches = []
        for gpu, world, joints, hidden, n_visible, row0, scale, level in plans:
            n = world.shape[0]
            if gpu.palette_size:
                pal = palettes_lbs(world, joints, gpu.entry_joint, gpu.entry_bind)
                if self.skinning == "dqs":
                    pal = palettes_dqs(pal)
                data[row0:row0 + n, :3 * gpu.palette_size] = pal.reshape(n, 3 * gpu.palette_size, 4)
            runs: list[_Run] = []
            for i in range(n_visible):
                if runs and runs[-1].hidden == hidden[i] and runs[-1].lod == level[i]:
                    runs[-1].count += 1
                else:
                    runs.append(_Run(row0 + i, 1, hidden[i], int(level[i])))
            batches.append(_Batch(gpu, row0, n, runs, scale))
        self._palette.write(data[:rows].tobytes(), viewport=(0, 0, data.shape[1], rows))
        self.last_update_s = time.perf_counter() - t0
        bounds = None
        if spheres:
            bounds = (np.concatenate([c for c, _ in spheres]), np.concatenate([r for _, r in spheres]))
        screen = None if per_metre is None else (np.asarray(camera.eye, float), float(camera.near), per_metre)
        return [CharacterFrame(self, batches, casts_shadow, bounds, screen)]

    def capture(self, view) -> tuple[np.ndarray, np.ndarray]:
        """GPU-skinned world positions and normals (V, 3) of one character, through transform
        feedback (vertex order: ``upload(model).vertex_ranges``, the model's primitives)."""
        frame = self.frame([view])
        gpu = frame[0].batches[0].gpu
        prog = self.shaders.program("skinned.vert", None, defines=self._defines,
                                    varyings=("v_pos_ws", "v_normal_ws"))
        self.bind_palette(prog)
        prog["u_row_base"].value = 0
        out = self.ctx.buffer(reserve=max(gpu.vertex_count, 1) * 24)
        attrs = [a for a in VERTEX_ATTRS if a in prog]
        fmt = " ".join(f if a in attrs else f"{_size(f)}x" for f, a in zip(VERTEX_FORMAT.split(), VERTEX_ATTRS))
        vao = self.ctx.vertex_array(prog, [(gpu.vbo, fmt, *attrs)])
        fbo = self.ctx.simple_framebuffer((1, 1))   # a draw needs a complete framebuffer (EGL has none)
        try:
            fbo.use()
            vao.transform(out, mode=moderngl.POINTS, vertices=gpu.vertex_count)
            data = np.frombuffer(out.read(), np.float32).reshape(-1, 6)[: gpu.vertex_count]
        finally:
            vao.release()
            out.release()
            fbo.release()
        return data[:, :3].astype(np.float64), data[:, 3:].astype(np.float64)

    def release(self) -> None:
        for m in self._models.values():
            m.release()
        self._models.clear()
        if self._palette is not None:
            self._palette.release()
            self._palette = None
