"""Small test scenes for the renderer tests (independent of scenes/test_scene.json)."""

from __future__ import annotations

import numpy as np

from anima_app.geometry import MeshData, flat_shaded

_BOX_FACES = np.array(
    [
        [0, 2, 1], [0, 3, 2],  # -z? (fixed by flat_shaded normals from winding)
        [4, 5, 6], [4, 6, 7],
        [0, 1, 5], [0, 5, 4],
        [2, 3, 7], [2, 7, 6],
        [1, 2, 6], [1, 6, 5],
        [0, 4, 7], [0, 7, 3],
    ]
)


def box(name: str, lo, hi, color, cast_shadows: bool = True) -> MeshData:
    """An axis-aligned box with outward faces."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    v = np.array(
        [
            [lo[0], lo[1], lo[2]], [hi[0], lo[1], lo[2]], [hi[0], hi[1], lo[2]], [lo[0], hi[1], lo[2]],
            [lo[0], lo[1], hi[2]], [hi[0], lo[1], hi[2]], [hi[0], hi[1], hi[2]], [lo[0], hi[1], hi[2]],
        ]
    )
    m = flat_shaded(name, v, _BOX_FACES, color, cast_shadows=cast_shadows)
    centre = (lo + hi) / 2
    # make every face normal point outward whatever the winding above
    tri_c = m.positions.reshape(-1, 3, 3).mean(axis=1)
    n = m.normals.reshape(-1, 3, 3)[:, 0]
    flip = np.einsum("ij,ij->i", n, tri_c - centre) < 0
    idx = m.indices.reshape(-1, 3).copy()
    idx[flip] = idx[flip][:, ::-1]
    normals = m.normals.reshape(-1, 3, 3).copy()
    normals[flip] *= -1
    return MeshData(name, m.positions, normals.reshape(-1, 3), m.colors, idx.reshape(-1),
                    cast_shadows=cast_shadows)


def ground(size: float = 60.0, color=(0.55, 0.6, 0.45)) -> MeshData:
    s = size / 2
    v = np.array([[-s, 0, -s], [s, 0, -s], [s, 0, s], [-s, 0, s]], float)
    return flat_shaded("ground", v, np.array([[0, 2, 1], [0, 3, 2]]), color, cast_shadows=False)


def staircase(x0=0.0, z0=0.0, steps=8, rise=0.18, tread=0.3, width=1.5, color=(0.7, 0.7, 0.72)):
    out = []
    for i in range(steps):
        lo, hi = (x0, 0, z0 + i * tread), (x0 + width, (i + 1) * rise, z0 + steps * tread)
        out.append(box(f"step{i}", lo, hi, color))
    return out


PLATFORM_COLORS = {"red": (0.85, 0.15, 0.12), "yellow": (0.95, 0.8, 0.1), "green": (0.15, 0.7, 0.2)}


def platforms():
    out = []
    for i, (name, col) in enumerate(PLATFORM_COLORS.items()):
        x = -6 + i * 4
        out.append(box(f"platform_{name}", (x, 0, -10), (x + 3, 0.5, -7), col))
    return out


def test_scene_meshes():
    """Ground, a staircase, a tall box and three coloured platforms."""
    tall = box("tall", (-3, 0, 0), (-2, 2.0, 1), (0.6, 0.45, 0.3))
    return [ground(), *staircase(2.0, -2.0), tall, *platforms()]
