"""Render meshes of a scene: one flat-shaded, vertex-coloured MeshData per element.

The meshes are made from the same parts (``anima_app.scene.layout``) as the colliders, so
what is drawn is what collides. trimesh merges each element's pieces and checks them.
"""

from __future__ import annotations

import numpy as np
import trimesh

from ..geometry import MeshData, flat_shaded
from .defs import Element, HeightfieldElement, SceneDef


def element_mesh(element: Element) -> tuple[np.ndarray, np.ndarray]:
    """Indexed triangle mesh (vertices (V, 3), faces (F, 3)) of an element's solid, world space.

    It is also the shape of a ``trimesh`` collider. Faces wind counter-clockwise seen from
    outside.
    """
    pieces = [trimesh.Trimesh(*p.mesh(), process=False) for p in element.parts]
    m = pieces[0] if len(pieces) == 1 else trimesh.util.concatenate(pieces)
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


def _face_colors(element: Element, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per-face sRGB: the element colour; on uneven ground a little lighter with height, so
    the bumps read at a glance."""
    F = faces.shape[0]
    base = np.broadcast_to(element.color, (F, 3)).astype(np.float64)
    if isinstance(element, HeightfieldElement) and element.bumps:
        h = vertices[faces][:, :, 1].mean(axis=1) - element.position[1]
        peak = max(b.height for b in element.bumps)
        t = np.clip(h / peak, 0.0, 1.0)[:, None]
        base = base * (0.88 + 0.24 * t)
    return np.clip(base, 0.0, 1.0)


def build_render_meshes(scene: SceneDef) -> list[MeshData]:
    """One MeshData per element (file order), flat-shaded with per-face normals.

    ``extras`` carries ``element`` (name), ``kind`` and ``layers``. Elements whose collider
    is ``none`` are still drawn.
    """
    out = []
    for e in scene.elements:
        v, f = element_mesh(e)
        out.append(
            flat_shaded(
                e.name,
                v,
                f,
                _face_colors(e, v, f).astype(np.float32),
                cast_shadows=e.cast_shadows,
                extras={"element": e.name, "kind": e.kind, "layers": e.layers},
            )
        )
    return out


def scene_bounds(scene: SceneDef, casters_only: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """World AABB (min (3,), max (3,)) of every element, or of the shadow casters only
    (``casters_only``: what a shadow map must cover; the big ground does not cast)."""
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for e in scene.elements:
        if casters_only and not e.cast_shadows:
            continue
        a, b = e.bounds
        lo, hi = np.minimum(lo, a), np.maximum(hi, b)
    return lo, hi
