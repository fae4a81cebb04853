"""Triangle-mesh data shared by the scene builder, the asset loader and the renderer."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class MeshData:
    """A static, flat-coloured triangle mesh ready for upload.

    positions and normals are (V, 3) float32, colors (V, 4) float32 in sRGB 0..1 (the
    renderer linearises them), indices (T*3,) uint32. The low-poly style uses per-face
    normals: vertices are not shared between faces of different normal.
    """

    name: str
    positions: np.ndarray
    normals: np.ndarray
    colors: np.ndarray
    indices: np.ndarray
    cast_shadows: bool = True
    extras: dict = field(default_factory=dict)

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "positions", np.ascontiguousarray(self.positions, dtype=np.float32).reshape(-1, 3))
        set_(self, "normals", np.ascontiguousarray(self.normals, dtype=np.float32).reshape(-1, 3))
        c = np.asarray(self.colors, dtype=np.float32)
        if c.ndim == 1:
            c = np.broadcast_to(c, (self.positions.shape[0], c.shape[0]))
        if c.shape[-1] == 3:
            c = np.concatenate((c, np.ones(c.shape[:-1] + (1,), np.float32)), axis=-1)
        set_(self, "colors", np.ascontiguousarray(c, dtype=np.float32))
        set_(self, "indices", np.ascontiguousarray(self.indices, dtype=np.uint32).reshape(-1))
        V = self.positions.shape[0]
        if self.normals.shape[0] != V or self.colors.shape[0] != V:
            raise ValueError(f"mesh {self.name!r}: attribute lengths differ")
        if self.indices.size % 3 or (self.indices.size and int(self.indices.max()) >= V):
            raise ValueError(f"mesh {self.name!r}: bad index buffer")

    @property
    def num_triangles(self) -> int:
        return self.indices.size // 3

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.positions.min(axis=0), self.positions.max(axis=0)


def weld_ids(positions: np.ndarray, decimals: int | None = None) -> np.ndarray:
    """(V,) one id per distinct position (rounded to ``decimals`` first, if given): the
    vertices a flat-shaded mesh repeats per face share their id."""
    p = np.asarray(positions, np.float64).reshape(-1, 3)
    if decimals is not None:
        p = np.round(p, decimals)
    _, ids = np.unique(p, axis=0, return_inverse=True)
    return ids.reshape(-1)


def flat_shaded(name: str, vertices: np.ndarray, faces: np.ndarray, colors, **kw) -> MeshData:
    """Unshare vertices so each triangle has its own face normal (the game's flat look).

    ``colors`` is one RGB(A) for the whole mesh, or one per face (F, 3|4).
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    tri = vertices[faces]  # (F, 3, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    n = n / np.where(ln < 1e-20, 1.0, ln)
    F = faces.shape[0]
    col = np.asarray(colors, dtype=np.float32)
    if col.ndim == 1:
        col = np.broadcast_to(col, (F, col.shape[0]))
    return MeshData(
        name=name,
        positions=tri.reshape(-1, 3),
        normals=np.repeat(n, 3, axis=0),
        colors=np.repeat(col, 3, axis=0),
        indices=np.arange(F * 3, dtype=np.uint32),
        **kw,
    )


def merge(name: str, meshes: list[MeshData], **kw) -> MeshData:
    """One mesh from many (one draw call)."""
    offs = np.cumsum([0] + [m.positions.shape[0] for m in meshes])
    return MeshData(
        name=name,
        positions=np.concatenate([m.positions for m in meshes]) if meshes else np.zeros((0, 3)),
        normals=np.concatenate([m.normals for m in meshes]) if meshes else np.zeros((0, 3)),
        colors=np.concatenate([m.colors for m in meshes]) if meshes else np.zeros((0, 4)),
        indices=np.concatenate([m.indices + o for m, o in zip(meshes, offs)]) if meshes else np.zeros(0),
        **kw,
    )
