"""What to draw in one frame: :class:`FrameView` and the plain values it is made of.

The renderer draws a ``FrameView`` and knows nothing of game state: whoever builds the
view (``anima shot``, the play loop, a test) decides the camera, the environment, the
uploaded static scene, debug lines and the dynamic objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from .camera import CameraView

if TYPE_CHECKING:
    from .renderer import StaticScene


def _vec3(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be 3 finite numbers, got {v!r}")
    return a


@dataclass(frozen=True, eq=False)
class Environment:
    """Light, sky and fog of a frame. Colours are sRGB 0..1 (converted to linear on use).

    ``sun_direction`` is the unit direction the sunlight travels (pointing down, into the
    ground); ``fog_start``/``fog_end`` are distances from the eye in metres.
    """

    sun_direction: np.ndarray = field(default_factory=lambda: np.array([-0.45, -0.8, -0.4]))
    sun_color: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.96, 0.88]))
    sun_intensity: float = 1.0
    sky_zenith: np.ndarray = field(default_factory=lambda: np.array([0.33, 0.55, 0.85]))
    sky_horizon: np.ndarray = field(default_factory=lambda: np.array([0.78, 0.86, 0.93]))
    sky_ground: np.ndarray = field(default_factory=lambda: np.array([0.45, 0.42, 0.38]))
    ambient_sky: np.ndarray = field(default_factory=lambda: np.array([0.6, 0.7, 0.85]))
    ambient_ground: np.ndarray = field(default_factory=lambda: np.array([0.45, 0.4, 0.35]))
    ambient_intensity: float = 0.45
    fog_color: np.ndarray = field(default_factory=lambda: np.array([0.78, 0.85, 0.92]))
    fog_start: float = 40.0
    fog_end: float = 160.0

    def __post_init__(self):
        set_ = object.__setattr__
        for name in ("sun_color", "sky_zenith", "sky_horizon", "sky_ground",
                     "ambient_sky", "ambient_ground", "fog_color"):
            set_(self, name, _vec3(getattr(self, name), name))
        d = _vec3(self.sun_direction, "sun_direction")
        n = float(np.linalg.norm(d))
        if n < 1e-9:
            raise ValueError("sun_direction must not be zero")
        set_(self, "sun_direction", d / n)
        for name in ("sun_intensity", "ambient_intensity", "fog_start", "fog_end"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {v}")
            set_(self, name, v)
        if self.fog_end <= self.fog_start:
            raise ValueError(f"fog_end ({self.fog_end}) must be greater than fog_start ({self.fog_start})")

    def light_uniforms(self) -> tuple:
        """The lighting uniforms in linear RGB as plain tuples: (sun direction, sun radiance,
        ambient sky, ambient ground, fog colour, fog range, sky ground). Converted once and
        kept while the values stay the same (the lit pass sets them on several programs a
        frame; each conversion costs tens of microseconds of numpy)."""
        key = (self.sun_direction.tobytes(), self.sun_color.tobytes(), self.sun_intensity,
               self.ambient_sky.tobytes(), self.ambient_ground.tobytes(), self.ambient_intensity,
               self.fog_color.tobytes(), self.fog_start, self.fog_end, self.sky_ground.tobytes())
        cached = self.__dict__.get("_light_uniforms")
        if cached is not None and cached[0] == key:
            return cached[1]
        from .color import srgb_to_linear as lin

        values = (tuple(self.sun_direction.tolist()),
                  tuple((lin(self.sun_color) * self.sun_intensity).tolist()),
                  tuple((lin(self.ambient_sky) * self.ambient_intensity).tolist()),
                  tuple((lin(self.ambient_ground) * self.ambient_intensity).tolist()),
                  tuple(lin(self.fog_color).tolist()),
                  (self.fog_start, self.fog_end),
                  tuple(lin(self.sky_ground).tolist()))
        object.__setattr__(self, "_light_uniforms", (key, values))
        return values

    @classmethod
    def from_scene(cls, env: Any) -> Environment:
        """From a scene file's environment (``SceneDef.environment``: .sun, .sky, .ambient, .fog)."""
        return cls(
            sun_direction=env.sun.direction,
            sun_color=env.sun.color,
            sun_intensity=env.sun.intensity,
            sky_zenith=env.sky.zenith,
            sky_horizon=env.sky.horizon,
            sky_ground=env.sky.ground,
            ambient_sky=env.ambient.sky,
            ambient_ground=env.ambient.ground,
            ambient_intensity=env.ambient.intensity,
            fog_color=env.fog.color,
            fog_start=env.fog.start,
            fog_end=env.fog.end,
        )


class DynamicDrawable(Protocol):
    """Something drawn anew every frame (a moved mesh, later skinned characters).

    ``draw_shadow(shadows, light_vp)`` is called once per shadow cascade, depth only, with
    that cascade's viewport of the shadow atlas bound; ``shadows`` is the renderer's
    :class:`~anima_app.render.shadow.ShadowMaps` (``shadows.program`` is the depth program
    for rigid meshes). ``draw_color(pass_ctx)`` is called once in the lit pass with the
    target bound; ``pass_ctx`` is a :class:`~anima_app.render.renderer.PassContext`
    (``lit_program`` has every lighting uniform set; ``prepare_lit(program)`` sets them on
    another program built on ``lit.frag``). Only drawables with ``casts_shadow`` are drawn
    into the shadow maps. An optional ``shadow_bounds()`` returns world-space spheres
    ``(centres (K, 3), radii (K,))`` holding everything the drawable casts (or ``None``): the
    shadow maps then refresh only the texels under them each frame instead of the whole
    atlas (see :mod:`anima_app.render.shadow`).
    """

    casts_shadow: bool

    def draw_shadow(self, shadows: Any, light_vp: np.ndarray) -> None: ...

    def draw_color(self, pass_ctx: Any) -> None: ...


@dataclass(eq=False)
class FrameView:
    """Everything the renderer needs for one frame.

    ``lines``: (M, 2, 3) world-space segments for debug drawing, ``line_colors`` (M, 3|4)
    sRGB per segment (or one colour for all). ``dynamic``: objects drawn anew every frame
    (:class:`DynamicDrawable`; their shadows are drawn over a copy of the cached static
    shadow map). ``characters``: skinned characters (the skinning module provides them;
    they are :class:`DynamicDrawable` too, drawn after ``dynamic``). ``shadows``: False
    draws without sun shadows. ``ground_height``: the height of the endless ground the
    sky shows below the horizon.
    """

    camera: CameraView
    environment: Environment
    static: StaticScene | None = None
    lines: np.ndarray | None = None
    line_colors: np.ndarray | None = None
    dynamic: list[DynamicDrawable] = field(default_factory=list)
    characters: list[Any] = field(default_factory=list)
    shadows: bool = True
    ground_height: float | None = None   # the sky's endless ground (default: lowest static vertex)
