"""The test-scene file: loading, validation, building render meshes and colliders.

    scene = load_scene("scenes/test_scene.json")   # SceneDef, or SceneError
    meshes = build_render_meshes(scene)             # list[MeshData], one per element
    lo, hi = scene_bounds(scene)

The colliders are built by ``anima_app.physics.world.PhysicsWorld.from_scene(scene)`` from
the same parts as the meshes. The file format is described in docs/scene-format.md.
"""

from .defs import (
    Ambient,
    BoxElement,
    Bump,
    CameraPreset,
    Element,
    Environment,
    Flight,
    Fog,
    HeightfieldElement,
    RampElement,
    Route,
    SceneDef,
    Sky,
    Spawn,
    SpeedZone,
    StairsElement,
    Step,
    Sun,
)
from .loader import DEFAULT_SPEED_ZONES, FORMAT, VERSION, load_scene, parse_scene
from .meshes import build_render_meshes, element_mesh, scene_bounds

__all__ = [
    "load_scene",
    "parse_scene",
    "build_render_meshes",
    "element_mesh",
    "scene_bounds",
    "FORMAT",
    "VERSION",
    "DEFAULT_SPEED_ZONES",
    "SceneDef",
    "Element",
    "BoxElement",
    "StairsElement",
    "Flight",
    "Step",
    "RampElement",
    "HeightfieldElement",
    "Bump",
    "Spawn",
    "Route",
    "SpeedZone",
    "CameraPreset",
    "Environment",
    "Sun",
    "Sky",
    "Ambient",
    "Fog",
]
