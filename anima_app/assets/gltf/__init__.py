"""glTF 2.0 / GLB in and out.

``load_gltf(path, *, merge_animations=False, skip_meshes=False) -> Model`` reads a .gltf
(with its relative resources) or .glb into runtime arrays; ``write_glb(model, path)``
writes a Model as a GLB that the Khronos validator accepts with no error or warning.
Every problem is an ``anima_app.errors.AssetError(file, json_pointer, problem)``.
See docs/gltf.md.
"""

from .reader import SUPPORTED_REQUIRED, load_gltf, merge_animations
from .writer import glb_bytes, write_glb

__all__ = ["SUPPORTED_REQUIRED", "glb_bytes", "load_gltf", "merge_animations", "write_glb"]
