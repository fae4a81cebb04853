"""The runtime form of a loaded (or authored) character asset: plain arrays, not the
parser's objects.

A ``Model`` is a ``Skeleton`` (every node of the glTF scene, parent-before-child), its
``Skin``s (joint lists into the skeleton plus inverse bind matrices), its mesh
``Primitive``s and its ``Clip``s. Skinning matrix of skin joint k = model/world matrix of
skeleton joint ``skin.joints[k]`` @ ``skin.inverse_bind[k]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..anim.clip import Clip
from ..anim.skeleton import Skeleton


@dataclass(frozen=True, eq=False)
class Skin:
    name: str
    joints: np.ndarray  # (K,) int32: skeleton joint indices
    inverse_bind: np.ndarray  # (K, 4, 4) float64
    skeleton_root: int = -1  # skeleton index of glTF skin.skeleton, -1 if unset


# glTF sampler values (the OpenGL enums)
NEAREST, LINEAR = 9728, 9729
NEAREST_MIPMAP_NEAREST, LINEAR_MIPMAP_NEAREST = 9984, 9985
NEAREST_MIPMAP_LINEAR, LINEAR_MIPMAP_LINEAR = 9986, 9987
CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT = 33071, 33648, 10497
MAG_FILTERS = (NEAREST, LINEAR)
MIN_FILTERS = (NEAREST, LINEAR, NEAREST_MIPMAP_NEAREST, LINEAR_MIPMAP_NEAREST, NEAREST_MIPMAP_LINEAR,
               LINEAR_MIPMAP_LINEAR)
WRAP_MODES = (CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT)


@dataclass(frozen=True)
class TextureSampler:
    """How a material's texture is filtered and wrapped (glTF ``samplers``). A filter of
    None is the file's "undefined" (the renderer's choice: trilinear minification, linear
    magnification); the wrap modes default to REPEAT, as glTF says."""

    mag_filter: int | None = None
    min_filter: int | None = None
    wrap_s: int = REPEAT
    wrap_t: int = REPEAT


@dataclass(frozen=True, eq=False)
class Material:
    name: str
    base_color: np.ndarray  # (4,) linear RGBA factor, as glTF stores it
    texture: int | None = None  # index into Model.images, or None
    double_sided: bool = False
    alpha_mode: str = "OPAQUE"
    sampler: TextureSampler = TextureSampler()   # the base-colour texture's


@dataclass(frozen=True, eq=False)
class Primitive:
    """One drawable triangle list.

    ``skin`` indexes Model.skins (None: rigid). A rigid primitive follows skeleton joint
    ``node`` (its glTF mesh node); a skinned one ignores its node's transform (glTF rule).
    joints index the skin's joint list (not the skeleton). Attributes absent in the file
    are None.
    """

    name: str
    node: int  # skeleton index of the mesh node
    positions: np.ndarray  # (V, 3) float32
    indices: np.ndarray  # (T*3,) uint32
    normals: np.ndarray | None = None  # (V, 3) float32
    uvs: np.ndarray | None = None  # (V, 2) float32
    colors: np.ndarray | None = None  # (V, 4) float32 linear
    joints: np.ndarray | None = None  # (V, 4) uint16
    weights: np.ndarray | None = None  # (V, 4) float32, rows sum to 1
    skin: int | None = None
    material: int | None = None
    mesh_index: int = -1  # glTF mesh and primitive this came from (-1: authored in code)
    primitive_index: int = -1


@dataclass(frozen=True, eq=False)
class Model:
    name: str
    skeleton: Skeleton
    skins: tuple[Skin, ...] = ()
    primitives: tuple[Primitive, ...] = ()
    clips: tuple[Clip, ...] = ()
    materials: tuple[Material, ...] = ()
    images: tuple[np.ndarray, ...] = ()  # decoded RGBA8 (H, W, 4)
    source: Path | None = None
    extras: dict = field(default_factory=dict)  # e.g. humanoid map, nominal speeds
    warnings: tuple[str, ...] = ()

    def clip(self, name: str) -> Clip:
        for c in self.clips:
            if c.name == name:
                return c
        raise KeyError(f"{self.name}: no clip named {name!r} (has {[c.name for c in self.clips]})")
