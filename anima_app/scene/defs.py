"""Immutable definitions of a loaded scene (what ``load_scene`` returns).

Everything here is frozen: dataclasses with ``frozen=True``, numpy arrays marked read-only,
tables as read-only mappings. A scene definition is shared by the renderer, the physics
world and the game; per-character state lives elsewhere.

Units: metres, seconds, radians (the file gives angles in degrees; they are converted at
load). Colours are sRGB in 0..1, as (3,) arrays.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .layout import BoxPart, ConvexPart, HeightfieldPart, cosine_bumps, parts_bounds

ELEMENT_KINDS = ("box", "stairs", "ramp", "heightfield")
COLLIDER_KINDS = ("box", "boxes", "convex", "trimesh", "heightfield", "none")


def _ro(a, dtype=np.float64) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.flags.writeable = False
    return a


# ---- elements ------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Element:
    """What every element has.

    ``position`` is the element's anchor (see each kind), ``yaw`` radians about +Y,
    ``parts`` the solid pieces (world space) that both its render mesh and its collider are
    made of, ``layer_bits`` the collision-layer bit mask of ``layers``.
    """

    name: str
    kind: str
    index: int
    position: np.ndarray
    yaw: float
    color: np.ndarray
    collider: str
    layers: tuple[str, ...]
    layer_bits: int
    parts: tuple
    description: str = ""
    cast_shadows: bool = True

    def __post_init__(self):
        object.__setattr__(self, "position", _ro(self.position))
        object.__setattr__(self, "color", _ro(self.color))
        object.__setattr__(self, "parts", tuple(self.parts))

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World AABB (min (3,), max (3,)) of the element's solid."""
        return parts_bounds(self.parts)

    @property
    def has_collider(self) -> bool:
        return self.collider != "none"


@dataclass(frozen=True, eq=False)
class BoxElement(Element):
    """A box. ``position`` is the centre of its bottom face; ``size`` (x, y, z) in its local
    axes, so its top is at ``position.y + size[1]``. ``holes`` names elements whose footprint
    is cut out of the box (the ground around the uneven patch)."""

    size: np.ndarray = field(default_factory=lambda: _ro([1, 1, 1]))
    holes: tuple[str, ...] = ()

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "size", _ro(self.size))

    @property
    def top(self) -> float:
        return float(self.position[1] + self.size[1])


@dataclass(frozen=True, eq=False)
class Flight:
    """One straight run of steps: a riser then a tread per step, then an optional landing.

    ``risers`` are signed heights (m; negative goes down), ``treads`` the depth of each step
    (m), ``landing`` the landing's depth (m, 0 for none) after the last step, ``turn`` the
    change of heading (radians, +-pi/2 or 0) at that landing.
    """

    risers: tuple[float, ...]
    treads: tuple[float, ...]
    landing: float = 0.0
    turn: float = 0.0


@dataclass(frozen=True, eq=False)
class Step:
    """One tread of a staircase (or a landing), with the box beneath it.

    ``top_center`` is the middle of the tread's top face (world), ``depth`` its size along
    ``heading(yaw)``, ``width`` across. A step whose tread is at the staircase's base (the
    last tread of a flight down) has no box (``box is None``): its tread is the ground.
    """

    flight: int
    index: int  # within the flight; -1 for a landing
    top_center: np.ndarray
    depth: float
    width: float
    yaw: float
    rise: float  # signed height of the riser before this tread (0 for a landing)
    box: BoxPart | None

    @property
    def is_landing(self) -> bool:
        return self.index < 0

    @property
    def top(self) -> float:
        return float(self.top_center[1])


@dataclass(frozen=True, eq=False)
class StairsElement(Element):
    """A staircase. ``position`` is the foot of the first riser, on the centre line, at the
    base; ``yaw`` the heading of the first flight. Each step is a solid box from the base up
    to its tread (collider ``boxes``: a compound of those boxes)."""

    width: float = 1.0
    flights: tuple[Flight, ...] = ()
    steps: tuple[Step, ...] = ()

    @property
    def treads(self) -> tuple[Step, ...]:
        """The steps that are not landings."""
        return tuple(s for s in self.steps if not s.is_landing)


@dataclass(frozen=True, eq=False)
class RampElement(Element):
    """A wedge ramp. ``position`` is the centre of its low edge at the base; it climbs along
    ``heading(yaw)`` by ``rise`` over the horizontal ``run`` = rise / tan(angle)."""

    width: float = 1.0
    rise: float = 1.0
    angle: float = 0.0  # radians from horizontal
    run: float = 1.0

    def height_at(self, x, z) -> np.ndarray:
        """World height of the slope at world (x, z) (NaN off the ramp's footprint)."""
        d = np.stack([np.asarray(x, float) - self.position[0], np.asarray(z, float) - self.position[2]], -1)
        s, c = np.sin(self.yaw), np.cos(self.yaw)
        along = d[..., 0] * s + d[..., 1] * c
        across = d[..., 0] * c - d[..., 1] * s
        ok = (along >= 0) & (along <= self.run) & (np.abs(across) <= 0.5 * self.width)
        return np.where(ok, self.position[1] + along * np.tan(self.angle), np.nan)


@dataclass(frozen=True, eq=False)
class Bump:
    """A raised-cosine bump at local (x, z) from the patch centre, radius and height (m)."""

    x: float
    z: float
    radius: float
    height: float


@dataclass(frozen=True, eq=False)
class HeightfieldElement(Element):
    """Uneven ground: a grid of ``cells`` (nx, nz) over ``size`` (sx, sz) metres, centred on
    ``position`` (at the base). The heights at the grid's vertices are the sum of ``bumps``
    (:func:`height_function`); between vertices the surface is the triangulated grid
    (:meth:`surface_height`), for collision and rendering alike."""

    size: np.ndarray = field(default_factory=lambda: _ro([1, 1]))
    cells: tuple[int, int] = (1, 1)
    bumps: tuple[Bump, ...] = ()

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "size", _ro(self.size))

    @property
    def grid(self) -> HeightfieldPart:
        return self.parts[0]

    def height_function(self, x, z) -> np.ndarray:
        """The file's smooth height function at world (x, z) (world y)."""
        lx, lz = self.grid.local_xz(x, z)
        return self.position[1] + cosine_bumps(lx, lz, [(b.x, b.z, b.radius, b.height) for b in self.bumps])

    def surface_height(self, x, z) -> np.ndarray:
        """World height of the triangulated surface (what collides and renders); NaN outside."""
        return self.grid.surface_height(x, z)


# ---- the rest of the file ---------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Spawn:
    """Where the player starts: feet position (3,) and yaw (radians; 0 faces +Z)."""

    position: np.ndarray
    yaw: float

    def __post_init__(self):
        object.__setattr__(self, "position", _ro(self.position))


@dataclass(frozen=True, eq=False)
class Route:
    """A named path for non-player characters: waypoints (N, 3) on the walkable surface,
    the pause (s) at each, and whether it loops (last point back to the first)."""

    name: str
    points: np.ndarray
    pauses: np.ndarray
    loop: bool
    point_names: tuple[str | None, ...] = ()  # the named point each waypoint came from, if any
    description: str = ""

    def __post_init__(self):
        object.__setattr__(self, "points", _ro(self.points).reshape(-1, 3))
        object.__setattr__(self, "pauses", _ro(self.pauses).reshape(-1))


@dataclass(frozen=True, eq=False)
class SpeedZone:
    """A walking-speed zone on top of a box element (the coloured platforms).

    ``element`` is the element's name; ``bounds_min``/``bounds_max`` the world AABB of its
    walkable top face (min y = max y = the top). ``speed`` in m/s.
    """

    name: str
    element: str
    speed: float
    label: str
    bounds_min: np.ndarray
    bounds_max: np.ndarray
    description: str = ""

    def __post_init__(self):
        object.__setattr__(self, "bounds_min", _ro(self.bounds_min))
        object.__setattr__(self, "bounds_max", _ro(self.bounds_max))


@dataclass(frozen=True, eq=False)
class CameraPreset:
    """A named view: eye and look_at points (3,), vertical field of view in degrees, and the
    elements it is meant to show (``frames``)."""

    name: str
    eye: np.ndarray
    look_at: np.ndarray
    fov_deg: float
    frames: tuple[str, ...] = ()
    description: str = ""

    def __post_init__(self):
        object.__setattr__(self, "eye", _ro(self.eye))
        object.__setattr__(self, "look_at", _ro(self.look_at))


@dataclass(frozen=True, eq=False)
class Sun:
    """Directional light: ``direction`` the light travels (unit (3,)), sRGB colour, intensity."""

    direction: np.ndarray
    color: np.ndarray
    intensity: float

    def __post_init__(self):
        object.__setattr__(self, "direction", _ro(self.direction))
        object.__setattr__(self, "color", _ro(self.color))


@dataclass(frozen=True, eq=False)
class Sky:
    """Sky gradient colours: straight up, at the horizon, and below it."""

    zenith: np.ndarray
    horizon: np.ndarray
    ground: np.ndarray

    def __post_init__(self):
        for k in ("zenith", "horizon", "ground"):
            object.__setattr__(self, k, _ro(getattr(self, k)))


@dataclass(frozen=True, eq=False)
class Ambient:
    """Hemispheric ambient light: colour from above (sky) and below (ground), intensity."""

    sky: np.ndarray
    ground: np.ndarray
    intensity: float

    def __post_init__(self):
        object.__setattr__(self, "sky", _ro(self.sky))
        object.__setattr__(self, "ground", _ro(self.ground))


@dataclass(frozen=True, eq=False)
class Fog:
    """Linear distance fog: colour, start and end distances (m) from the eye."""

    color: np.ndarray
    start: float
    end: float

    def __post_init__(self):
        object.__setattr__(self, "color", _ro(self.color))


@dataclass(frozen=True, eq=False)
class Environment:
    sun: Sun
    sky: Sky
    ambient: Ambient
    fog: Fog


@dataclass(frozen=True, eq=False)
class SceneDef:
    """A validated, immutable scene.

    ``elements`` keeps the file's order (``Element.index`` is the position in it);
    ``layers`` the declared collision layers (bit i is ``layers[i]``); ``points`` the named
    points (name -> (3,)); ``routes`` and ``cameras`` are name -> definition tables.
    """

    path: Path
    name: str
    version: int
    layers: tuple[str, ...]
    elements: tuple[Element, ...]
    spawn: Spawn
    points: Mapping[str, np.ndarray]
    routes: Mapping[str, Route]
    speed_zones: tuple[SpeedZone, ...]
    cameras: Mapping[str, CameraPreset]
    environment: Environment
    description: str = ""
    _by_name: Mapping[str, Element] = field(default=None, repr=False)

    def element(self, name: str) -> Element:
        """The element of this name (KeyError naming the known ones otherwise)."""
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"scene {self.name!r} has no element {name!r}") from None

    def layer_bit(self, name: str) -> int:
        """The bit of one collision layer (ValueError for an undeclared name)."""
        if name not in self.layers:
            raise ValueError(f"scene {self.name!r} has no layer {name!r} (layers: {', '.join(self.layers)})")
        return 1 << self.layers.index(name)

    def mask(self, *names: str) -> int:
        """Bit mask of the named layers; no names: every layer."""
        if not names:
            return (1 << len(self.layers)) - 1
        m = 0
        for n in names:
            m |= self.layer_bit(n)
        return m


__all__ = [
    "ELEMENT_KINDS",
    "COLLIDER_KINDS",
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
    "Sun",
    "Sky",
    "Ambient",
    "Fog",
    "Environment",
    "SceneDef",
    "BoxPart",
    "ConvexPart",
    "HeightfieldPart",
]
