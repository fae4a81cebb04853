"""The parts of a loaded scene file that the renderer draws, uploaded once.

:class:`SceneRender` adapts a ``SceneDef`` (``anima_app.scene.load_scene``) to the
renderer: the static meshes uploaded as one :class:`StaticScene`, the environment as an
:class:`Environment`, the camera presets, and clip planes fitted to the scene's bounds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import AnimaError
from .camera import CameraView
from .frame import Environment, FrameView
from .renderer import Renderer, StaticScene

NEAR_PLANE = 0.05


@dataclass(frozen=True)
class CameraSpec:
    """Where a camera is: eye, look-at point, vertical field of view in degrees."""

    eye: np.ndarray
    look_at: np.ndarray
    fov_deg: float = 60.0


def clip_planes(eye, bounds) -> tuple[float, float]:
    """Near and far plane distances that keep the whole scene in view from ``eye``."""
    lo, hi = (np.asarray(b, dtype=np.float64) for b in bounds)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    far = float(np.max(np.linalg.norm(corners - np.asarray(eye, dtype=np.float64), axis=1)))
    return NEAR_PLANE, max(50.0, far * 1.1)


def ground_height(scene) -> float:
    """Height of the scene's ground: the top of the element with the largest footprint."""
    best, height = -1.0, 0.0
    for e in scene.elements:
        lo, hi = e.bounds
        area = float((hi[0] - lo[0]) * (hi[2] - lo[2]))
        if area > best:
            best, height = area, float(hi[1])
    return height


@dataclass
class SceneRender:
    static: StaticScene
    environment: Environment
    bounds: tuple[np.ndarray, np.ndarray]
    cameras: dict[str, CameraSpec]
    ground_height: float = 0.0
    scene: Any = None

    @classmethod
    def upload(cls, renderer: Renderer, scene) -> SceneRender:
        """Build the scene's render meshes and upload them (once)."""
        from ..scene import build_render_meshes, scene_bounds

        static = renderer.upload_static(build_render_meshes(scene))
        lo, hi = scene_bounds(scene)
        cams = {name: CameraSpec(np.asarray(c.eye, float), np.asarray(c.look_at, float), float(c.fov_deg))
                for name, c in scene.cameras.items()}
        return cls(static, Environment.from_scene(scene.environment),
                   (np.asarray(lo, float), np.asarray(hi, float)), cams, ground_height(scene), scene)

    def preset(self, name: str) -> CameraSpec:
        try:
            return self.cameras[name]
        except KeyError:
            known = ", ".join(sorted(self.cameras)) or "(the scene has none)"
            raise AnimaError(f"unknown view {name!r}; the scene's camera presets are: {known}") from None

    def camera(self, spec: CameraSpec, aspect: float) -> CameraView:
        near, far = clip_planes(spec.eye, self.bounds)
        return CameraView.look(spec.eye, spec.look_at, fov_y_deg=spec.fov_deg, aspect=aspect,
                               near=near, far=far)

    def frame_view(self, camera: CameraView, **kw) -> FrameView:
        kw.setdefault("ground_height", self.ground_height)
        kw.setdefault("static", self.static)
        kw.setdefault("environment", self.environment)
        return FrameView(camera=camera, **kw)
