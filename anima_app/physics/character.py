"""The character controller: a capsule moved by rapier3d's ``KinematicCharacterController``.

    ctl = CharacterController(world, ControllerSettings(height=1.8, radius=0.3))
    bodies = CharacterBodies()
    i = bodies.add(spawn_feet)                     # index of a new character
    dy, vy = fall(bodies.vertical_speed, dt)       # the game applies gravity itself
    ctl.move(bodies, translations, dt)             # (N, 3) desired translations, metres
    bodies.position[i], bodies.grounded[i], bodies.flags[i], bodies.step_dy[i]

One :class:`CharacterController` (settings, the rapier controller, the capsule shape) is
shared by every character that has the same body: the player and the NPCs. The per-character
state is plain data, :class:`CharacterBodies`: numpy arrays with a leading character axis
(struct of arrays), so the animator and the foot IK read it batched. ``move`` walks the
characters in a plain loop calling rapier once each (the only per-character Python in the
step) and writes the results back in one go.

What one move does (rapier's controller, with our settings mapped onto it):

1. sweep the capsule along the desired translation, stopping ``skin_width`` short of what it
   hits, and slide along it;
2. a wall (a surface steeper than ``slope_limit_deg``) lower than ``step_offset`` with room
   behind it (``min_step_width``) is stepped onto: **autostep lifts the capsule by the whole
   step within the one move** (the known pop; ``step_dy`` reports it);
3. a slope steeper than ``slope_limit_deg`` cannot be climbed; one steeper than
   ``slide_limit_deg`` lets the capsule slide down it under the game's gravity;
4. a character that started the move on the ground and moves down is snapped onto ground
   up to ``snap_distance`` below (walking down stairs, off a kerb); this too is a pop.

After the move (Unity's CharacterController's report):

- ``position``: the feet (the capsule's bottom minus the skin width), world;
- ``velocity``: the translation actually made / dt;
- ``grounded``: standing on walkable ground (rapier's ground contact, and the ground's
  slope within ``slope_limit_deg``); ``sliding``: touching ground too steep to stand on;
- ``ground_normal``: the normal of the last ground contact (+Y until there is one);
- ``flags``: bits :data:`SIDES`, :data:`ABOVE`, :data:`BELOW` of the surfaces hit during the
  move, classified by their normal: a walkable surface (or rapier's ground contact) is
  below, one facing down is above, the rest (walls, step risers, too-steep slopes) sides;
- ``step_dy``: the vertical step of the move, how far autostep or snapping popped the capsule
  up (+) or down (-): the vertical displacement beyond following the ground plane under the
  character, for grounded-to-grounded moves (0 for a move that starts or ends in the air).
  The foot IK offsets the body by it and smooths it away.

Gravity and jumps are the game's: :func:`fall` integrates the vertical speed exactly for a
constant gravity (so a jump's apex is the height asked for), and the game zeroes the
vertical speed of grounded characters (:meth:`CharacterBodies.land`).
"""

from __future__ import annotations

import math
import struct
from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING

import numpy as np
import rapier3d as rp

from ..errors import SettingsError

if TYPE_CHECKING:
    from .world import PhysicsWorld

GRAVITY = 9.81

# collision flags (Unity's CollisionFlags)
SIDES = 1
ABOVE = 2
BELOW = 4

_ROT = (0.0, 0.0, 0.0, 1.0)
_DOWN = (0.0, -1.0, 0.0)
# what a steep contact is (CharacterController.probe_step)
STEP, HIGH, STEEP = 0, 1, 2
_NY_EPS = 1e-3  # rapier's own threshold: a contact normal with n.y >= 1e-3 can be ground


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class ControllerSettings:
    """The character's collision body and how it meets the scene (Unity's CharacterController).

    | setting | meaning | range |
    |---|---|---|
    | ``height`` | capsule height, feet to the top of the head, m | 0.5..3 |
    | ``radius`` | capsule radius, m | 0.05..1, and 2 radius <= height - skin width |
    | ``step_offset`` | a step lower than this is climbed (autostep); one this high blocks, m | 0..1, <= height / 2 |
    | ``slope_limit_deg`` | steepest slope walked up, degrees | 1..89 |
    | ``slide_limit_deg`` | slopes steeper than this slide the character down; None: the slope limit | slope limit..89 |
    | ``snap_distance`` | ground up to this far below is snapped onto when moving down, m; 0: off | 0..1 |
    | ``skin_width`` | gap kept between the capsule and what it touches, m | 0.001..0.1 |
    | ``min_step_width`` | free room needed on top of a step to climb it, m | 0..1 |
    | ``layers`` | collision layers the capsule collides with; None: all | scene layer names |

    Invalid values raise :class:`~anima_app.errors.SettingsError` naming the setting.
    """

    height: float = 1.8
    radius: float = 0.3
    step_offset: float = 0.35
    slope_limit_deg: float = 45.0
    slide_limit_deg: float | None = None
    snap_distance: float = 0.35
    skin_width: float = 0.02
    min_step_width: float = 0.1
    layers: tuple[str, ...] | None = None

    # setting -> (low, high) inclusive
    RANGES = {
        "height": (0.5, 3.0),
        "radius": (0.05, 1.0),
        "step_offset": (0.0, 1.0),
        "slope_limit_deg": (1.0, 89.0),
        "slide_limit_deg": (1.0, 89.0),
        "snap_distance": (0.0, 1.0),
        "skin_width": (0.001, 0.1),
        "min_step_width": (0.0, 1.0),
    }

    def __post_init__(self):
        self.validate()

    def validate(self, file=None, prefix: str = "") -> None:
        def err(name, problem):
            return SettingsError(file, f"{prefix}/{name}" if prefix or file else name, problem)

        for name, (lo, hi) in self.RANGES.items():
            v = getattr(self, name)
            if v is None and name == "slide_limit_deg":
                continue
            if not _num(v):
                raise err(name, f"must be a finite number, got {v!r}")
            if not lo <= v <= hi:
                raise err(name, f"must be in {lo:g}..{hi:g}, got {v:g}")
        if 2.0 * self.radius > self.height - self.skin_width:
            raise err("radius", f"2 x radius ({2 * self.radius:g}) must fit in height - skin width "
                                f"({self.height - self.skin_width:g})")
        if self.step_offset > 0.5 * self.height:
            raise err("step_offset", f"must be at most half the height ({0.5 * self.height:g}), "
                                     f"got {self.step_offset:g}")
        if self.slide_limit_deg is not None and self.slide_limit_deg < self.slope_limit_deg:
            raise err("slide_limit_deg", f"must be at least slope_limit_deg ({self.slope_limit_deg:g}), "
                                         f"got {self.slide_limit_deg:g}")
        if self.layers is not None:
            if not (isinstance(self.layers, tuple) and all(isinstance(s, str) for s in self.layers)):
                raise err("layers", "must be a tuple of layer names or None")

    @property
    def slide_angle(self) -> float:
        return math.radians(self.slope_limit_deg if self.slide_limit_deg is None else self.slide_limit_deg)

    @property
    def slope_limit(self) -> float:
        return math.radians(self.slope_limit_deg)

    def replace(self, **changes) -> ControllerSettings:
        """A copy with some settings changed (validated)."""
        d = asdict(self)
        unknown = set(changes) - set(d)
        if unknown:
            raise SettingsError(None, sorted(unknown)[0], "unknown setting")
        d.update(changes)
        return ControllerSettings(**d)

    @classmethod
    def from_dict(cls, doc, file=None, where: str = "") -> ControllerSettings:
        """From a JSON object of settings (a settings file); every problem is a SettingsError."""
        if not isinstance(doc, dict):
            raise SettingsError(file, where or "/", "the controller settings must be an object")
        names = {f.name for f in fields(cls)}
        for k in doc:
            if k not in names:
                raise SettingsError(file, f"{where}/{k}", "unknown setting")
        d = dict(doc)
        if "layers" in d:
            v = d["layers"]
            if v is not None and not (isinstance(v, list) and all(isinstance(s, str) for s in v)):
                raise SettingsError(file, f"{where}/layers", "must be a list of layer names or null")
            d["layers"] = None if v is None else tuple(v)
        try:
            return cls(**d)
        except SettingsError as e:
            raise SettingsError(file, f"{where}/{e.where}", e.problem) from None

    @classmethod
    def from_bounds(cls, bounds_min, bounds_max, **changes) -> ControllerSettings:
        """Sized from a character's bind-pose bounds (model space, +Y up): the height is the
        bounds' height, the radius a quarter of its smaller horizontal extent (a T-posed
        character's arm span is not its body's width), kept within the height."""
        lo = np.asarray(bounds_min, dtype=np.float64)
        hi = np.asarray(bounds_max, dtype=np.float64)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo)) or not np.all(hi > lo):
            raise SettingsError(None, "bounds", f"need finite min < max, got {lo.tolist()} .. {hi.tolist()}")
        size = hi - lo
        height = float(size[1])
        skin = changes.get("skin_width", cls.skin_width)
        radius = min(0.25 * float(min(size[0], size[2])), 0.5 * (height - skin) - 1e-3)
        kw = {"height": height, "radius": radius}
        kw.update(changes)
        return cls(**kw)


# columns of CharacterBodies.state
_POS, _VEL, _NRM = slice(0, 3), slice(3, 6), slice(6, 9)
_VSPEED, _GROUNDED, _SLIDING, _FLAGS, _STEP, _SETTLED = 9, 10, 11, 12, 13, 14
STATE_WIDTH = 15
_ROW_BYTES = STATE_WIDTH * 8


class CharacterBodies:
    """Per-character controller state, one row per character (struct of arrays).

    All of it lives in one float64 matrix ``state`` (N, 15), so a batch of moves reads and
    writes it in one go; the named fields are views of its columns:

    - ``position`` (N, 3) feet, world (view, writable);
    - ``velocity`` (N, 3) of the last move, m/s (view);
    - ``ground_normal`` (N, 3) of the last ground contact (view);
    - ``vertical_speed`` (N,) the game's vertical speed, gravity and jumps (view, writable);
    - ``step_dy`` (N,) the last move's vertical step, m (view);
    - ``grounded``, ``sliding`` (N,) bool and ``flags`` (N,) uint8 (SIDES / ABOVE / BELOW):
      computed from their columns on access (copies);
    - column 14: 1 when the last move asked to stay put (no planar translation, at most the
      gravity step) and made none, on walkable ground: the next such move is skipped (the
      same rapier call in the same static world would give the same answer).

    Rows are added with :meth:`add`, which replaces ``state``: hold indices, not views,
    across an ``add``.
    """

    def __init__(self, state: np.ndarray | None = None):
        self.state = np.zeros((0, STATE_WIDTH)) if state is None else np.array(state, dtype=np.float64)
        if self.state.ndim != 2 or self.state.shape[1] != STATE_WIDTH:
            raise ValueError(f"state must be (N, {STATE_WIDTH}), got {self.state.shape}")
        self._raw: memoryview | None = None
        self._raw_of = None

    def __len__(self) -> int:
        return self.state.shape[0]

    def raw(self) -> memoryview:
        """The state's bytes (writable; rows of 15 little-endian float64), for the move loop."""
        st = self.state
        if self._raw is None or self._raw_of is not st:
            if not (st.flags.c_contiguous and st.flags.writeable and st.dtype == np.dtype("<f8")):
                self.state = st = np.ascontiguousarray(st, dtype="<f8")
            self._raw = memoryview(st).cast("B")
            self._raw_of = st
        return self._raw

    position = property(lambda self: self.state[:, _POS])
    velocity = property(lambda self: self.state[:, _VEL])
    ground_normal = property(lambda self: self.state[:, _NRM])
    vertical_speed = property(lambda self: self.state[:, _VSPEED])
    step_dy = property(lambda self: self.state[:, _STEP])
    grounded = property(lambda self: self.state[:, _GROUNDED] != 0.0)
    sliding = property(lambda self: self.state[:, _SLIDING] != 0.0)
    flags = property(lambda self: self.state[:, _FLAGS].astype(np.uint8))

    def is_grounded(self, i: int) -> bool:
        """Character ``i`` stands on walkable ground (a scalar read, no array made)."""
        return self.state[i, _GROUNDED] != 0.0

    def flags_of(self, i: int) -> int:
        """Character ``i``'s collision flags of the last move."""
        return int(self.state[i, _FLAGS])

    def add(self, feet_ws, grounded: bool = True) -> int:
        """A new character standing (or not) at ``feet_ws``; returns its index."""
        p = np.asarray(feet_ws, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(p)):
            raise ValueError(f"character position must be finite, got {p.tolist()}")
        row = np.zeros(STATE_WIDTH)
        row[_POS] = p
        row[_NRM] = (0.0, 1.0, 0.0)
        row[_GROUNDED] = float(bool(grounded))
        row[_FLAGS] = float(BELOW if grounded else 0)
        self.state = np.vstack((self.state, row[None]))
        return len(self) - 1

    def copy(self) -> CharacterBodies:
        return CharacterBodies(self.state.copy())

    def land(self) -> None:
        """Zero the vertical speed of grounded characters that are not rising (after a move),
        and the upward speed of those that hit something above."""
        vs = self.vertical_speed
        vs[self.grounded & (vs < 0.0)] = 0.0
        vs[((self.flags & ABOVE) != 0) & (vs > 0.0)] = 0.0


def fall(vertical_speed: np.ndarray, dt: float, gravity: float = GRAVITY,
         max_fall_speed: float = 50.0) -> tuple[np.ndarray, np.ndarray]:
    """One step of gravity on vertical speeds (N,): returns (dy (N,), new speed (N,)).

    Exact for a constant acceleration (``dy = v dt - g dt^2 / 2``), so a jump of
    ``v0 = sqrt(2 g h)`` peaks at ``h`` whatever the step; the speed is capped at
    ``-max_fall_speed`` (and dy then is ``v dt`` at the cap).
    """
    v0 = np.asarray(vertical_speed, dtype=np.float64)
    v1 = v0 - gravity * dt
    dy = 0.5 * (v0 + v1) * dt
    capped = v1 < -max_fall_speed
    if np.any(capped):
        v1 = np.maximum(v1, -max_fall_speed)
        dy = np.where(capped, 0.5 * (np.maximum(v0, -max_fall_speed) + v1) * dt, dy)
    return dy, v1


def fall_one(v0: float, dt: float, gravity: float = GRAVITY, max_fall_speed: float = 50.0) -> tuple[float, float]:
    """:func:`fall` for one character, in plain floats: (dy, new speed)."""
    v1 = v0 - gravity * dt
    if v1 < -max_fall_speed:
        v1 = -max_fall_speed
        return 0.5 * (max(v0, -max_fall_speed) + v1) * dt, v1
    return 0.5 * (v0 + v1) * dt, v1


def jump_speed(height: float, gravity: float = GRAVITY) -> float:
    """The take-off speed that peaks at ``height`` metres: sqrt(2 g h)."""
    return math.sqrt(2.0 * gravity * max(height, 0.0))


class CharacterController:
    """One controller definition (settings, rapier controller, capsule) for many characters.

    ``move(bodies, translations, dt)`` moves every character (or the ``rows`` given) by its
    desired translation through the world's static colliders and writes the results into
    ``bodies``. The world's query pipeline must be up to date (``world.update_queries()``).

    Rapier's autostep on a capsule climbs in partial lifts, a few centimetres a move, as the
    round bottom rolls up a step's edge; since each lift is checked on its own, repeated lifts
    creep up obstacles higher than the step offset (how high depends on the speed). So each
    move that rose while touching a steep surface is checked: the obstacle's top at the
    contact (a ray just inside it) against the feet at the start of the move. A top
    ``step_offset`` or more above the feet, or too steep to stand on,
    makes the move be redone without autostep. The same probe tells a step's edge (the
    character stands on it: grounded) from a too-steep slope (it slides: not grounded).
    """

    PROBE_INSET = 0.02  # how far into the obstacle the top probe is cast (m)

    def __init__(self, world: PhysicsWorld, settings: ControllerSettings | None = None):
        s = settings or ControllerSettings()
        self.world = world
        self.settings = s
        skin = s.skin_width
        half_seg = max(0.5 * (s.height - skin) - s.radius, 0.0)
        self.shape = rp.SharedShape.capsule_y(half_seg, s.radius)
        # feet -> capsule centre: the capsule spans [feet + skin, feet + height]
        self.center_y = skin + s.radius + half_seg
        self.rapier = self._rapier(s, self._autostep(s))
        self.rapier_no_step = self._rapier(s, None)
        self.rapier_no_snap = self._rapier(s, self._autostep(s), snap=False)
        mask = None if s.layers is None else world.mask(*s.layers)
        self.filter = world.query_filter(mask)
        self._cos_slope = math.cos(s.slope_limit) - 1e-6
        self._tan_slope = math.tan(s.slope_limit)
        self._events: list = []
        qp = world.query_pipeline
        row = struct.Struct(f"<{STATE_WIDTH}d")
        # what the move loop reads, bound once
        self._hot = (qp, qp.cast_ray_and_get_normal, rp.Ray, self.shape, self.filter, self.rapier.move_shape,
                     self._events, self._events.append, self.center_y, self.center_y + GROUND_REACH,
                     self._cos_slope, self._tan_slope, row.unpack_from, row.pack_into)
        self.probes = 0    # step probes made (for tests and the bench)
        self.redone = 0    # moves redone without autostep
        self.rays = 0      # ground rays cast
        self.unsunk = 0    # moves redone because the snap sank the capsule into the ground
        self.resting = 0   # moves skipped: standing still on the ground (no rapier call)

    @staticmethod
    def _rapier(s: ControllerSettings, autostep, snap: bool = True):
        return rp.KinematicCharacterController(
            up=(0.0, 1.0, 0.0),
            offset=rp.CharacterLength.absolute(s.skin_width),
            slide=True,
            autostep=autostep,
            max_slope_climb_angle=s.slope_limit,
            min_slope_slide_angle=s.slide_angle,
            snap_to_ground=rp.CharacterLength.absolute(s.snap_distance) if snap and s.snap_distance > 0 else None,
        )

    @staticmethod
    def _autostep(s: ControllerSettings):
        if s.step_offset <= 0.0:
            return None
        return rp.CharacterAutostep(
            max_height=rp.CharacterLength.absolute(autostep_height(s)),
            min_width=rp.CharacterLength.absolute(s.min_step_width),
            include_dynamic_bodies=False,
        )

    def capsule_center(self, feet_ws) -> np.ndarray:
        """World centre of the capsule of a character whose feet are at ``feet_ws`` (..., 3)."""
        c = np.array(feet_ws, dtype=np.float64)
        c[..., 1] += self.center_y
        return c

    def probe_step(self, contact, normal, feet) -> tuple[int, tuple | None]:
        """What a steep contact is: :data:`STEP` (an edge the character can stand on and climb,
        with the step top's normal), :data:`HIGH` (an obstacle whose top is ``step_offset`` or
        more above the feet) or :data:`STEEP` (a surface too steep to stand on).

        ``contact`` is the witness point on the obstacle, ``normal`` its normal there,
        ``feet`` the character's feet (world, 3 floats each)."""
        self.probes += 1
        s = self.settings
        qp, filt = self.world.query_pipeline, self.filter
        wx, wy, wz = contact
        nx, _, nz = normal
        fx, fy, fz = feet
        hl = math.sqrt(nx * nx + nz * nz)
        if hl < 1e-6:
            return STEP, (0.0, 1.0, 0.0)
        k = self.PROBE_INSET / hl
        top0 = max(fy, wy) + s.step_offset + 0.05
        hit = qp.cast_ray_and_get_normal(
            rp.Ray((wx - nx * k, top0, wz - nz * k), _DOWN), top0 - wy + 0.05, True, filt)
        if hit is None:
            return HIGH, None
        inter = hit[1]
        if inter.toi <= 0.0:
            return HIGH, None
        top_n = inter.normal.to_tuple()
        if top_n[1] < self._cos_slope:
            return STEEP, None
        top = top0 - inter.toi
        return (STEP, top_n) if top - fy < s.step_offset - STEP_TOLERANCE else (HIGH, None)

    def move(self, bodies: CharacterBodies, translations, dt: float, rows=None) -> None:
        """Move characters by their desired translations (N, 3) (or (len(rows), 3) for the
        given row indices) and write position, velocity, grounded, sliding, ground normal,
        flags and step_dy of those rows. ``dt`` (s) is the step the translation is made in.

        Per character: one rapier ``move_shape`` and, on the ground, one ray down the
        capsule's axis (the ground's face normal: rapier's contact normals are noisy, a few
        degrees and at times more). A move that touched a steep surface and rose, or found no
        ground underfoot, also probes the contact (:meth:`probe_step`), and one that climbed
        too high is redone without autostep."""
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be > 0 and finite, got {dt}")
        state = bodies.state
        if rows is None:
            idx = None
            n = state.shape[0]
        else:
            idx = np.asarray(rows, dtype=np.intp).reshape(-1)
            n = idx.shape[0]
        if isinstance(translations, np.ndarray) and translations.shape == (n, 3):
            trl = translations.tolist()
        else:
            trl = np.asarray(translations, dtype=np.float64).tolist()
            if len(trl) != n or any(len(t) != 3 for t in trl):
                raise ValueError(f"need ({n}, 3) translations for {n} characters, got {np.shape(translations)}")
        if not math.isfinite(sum(map(sum, trl))):
            raise ValueError("translations must be finite")
        if n == 0:
            return
        # the state rows are read and written in place through the array's bytes
        buf = bodies.raw()
        offsets = range(0, n * _ROW_BYTES, _ROW_BYTES) if idx is None else (idx * _ROW_BYTES).tolist()
        inv_dt = 1.0 / dt
        (qp, cast_ray, Ray, shape, filt, move_shape, evs, cb, cy, reach, cos_slope, tan_slope,
         unpack_from, pack_into) = self._hot
        for k, off in enumerate(offsets):
            x, y, z, _, _, _, n0x, n0y, n0z, vspeed, was, _, flags0, _, settled = unpack_from(buf, off)
            dx, dy, dz = trl[k]
            if settled and dx == 0.0 and dz == 0.0 and -STICK_DROP < dy <= 0.0:
                # the last move asked to stay put and did not move, on walkable ground: rapier,
                # given the same pose and translation in a static world, would repeat it
                self.resting += 1
                pack_into(buf, off, x, y, z, 0.0, 0.0, 0.0, n0x, n0y, n0z, vspeed, 1.0, 0.0, flags0, 0.0, 1.0)
                continue
            if was and -STICK_DROP < dy < 0.0:
                # a grounded character's gravity step: dropped (snapping keeps it on the
                # ground); with it rapier's move stalls now and then (docs/physics.md)
                dy = 0.0
            pose = ((x, y + cy, z), _ROT)
            evs.clear()
            mv = move_shape(dt, None, None, qp, shape, pose, (dx, dy, dz), filt, cb)
            ax, ay, az = mv.translation.to_tuple()
            # 1. the rise of following the ground plane the character stood on
            if was and n0x == 0.0 and n0z == 0.0:
                follow = 0.0                      # flat
            elif was and n0y > 1e-6:
                follow = -(n0x * ax + n0z * az) / n0y
                lim = tan_slope * math.sqrt(ax * ax + az * az)
                follow = lim if follow > lim else (-lim if follow < -lim else follow)
            else:
                follow = 0.0 if was else dy
            # 2. the hits: flags, a walkable contact, the steepest upward-facing contact
            flags = 0
            walk = False
            steep = wn = None
            steep_ny = 2.0
            for e in evs:
                hit = e.toi
                nrm = hit.normal1
                ny = nrm.y
                if ny >= cos_slope:
                    flags |= BELOW
                    walk = True
                    wn = nrm
                elif ny <= -_NY_EPS:
                    flags |= ABOVE
                else:
                    flags |= SIDES
                    if ny < steep_ny:
                        steep_ny = ny
                        steep = hit
            # 3. rose while touching a steep surface: a step it may climb, or not (redo)
            support = None
            probed = False
            if steep is not None and ay - follow > 1e-3:
                probed = True
                kind, support = self.probe_step(steep.witness1.to_tuple(), steep.normal1.to_tuple(), (x, y, z))
                if kind != STEP:
                    self.redone += 1
                    evs.clear()
                    mv = self.rapier_no_step.move_shape(dt, None, None, qp, shape, pose, (dx, dy, dz), filt, cb)
                    ax, ay, az = mv.translation.to_tuple()
                    flags, walk = _flags(evs, cos_slope)
            on_ground = mv.grounded
            px, py, pz = x + ax, y + ay, z + az
            # 4. the ground under the capsule's axis: its face normal, and ground underfoot (a
            # ray; skipped while the contact agrees with the face it stood on)
            gn = None
            under = False
            if on_ground and was and steep is None and (
                    (wn is not None and abs(wn.x - n0x) + abs(wn.y - n0y) + abs(wn.z - n0z) < SAME_FACE)
                    or (not evs and abs(ay - follow) < SAME_FACE_DY)):
                gn = (n0x, n0y, n0z)
                under = True
            elif on_ground:
                self.rays += 1
                hit = cast_ray(Ray((px, py + cy, pz), _DOWN), reach, True, filt)
                if hit is not None and cy - hit[1].toi > SINK and ay < 0.0:
                    # rapier's snap to ground now and then pulls the capsule into the floor
                    # (10-15 cm on flat ground, docs/physics.md): redo the move without it
                    self.unsunk += 1
                    evs.clear()
                    mv = self.rapier_no_snap.move_shape(dt, None, None, qp, shape, pose, (dx, dy, dz), filt, cb)
                    ax, ay, az = mv.translation.to_tuple()
                    flags, walk = _flags(evs, cos_slope)
                    on_ground = mv.grounded or walk
                    px, py, pz = x + ax, y + ay, z + az
                    hit = cast_ray(Ray((px, py + cy, pz), _DOWN), reach, True, filt)
                    if hit is not None and cy - hit[1].toi > SINK:
                        lift = cy - hit[1].toi
                        py += lift
                        ay += lift
                if hit is not None:
                    gn = hit[1].normal.to_tuple()
                    under = gn[1] >= cos_slope
            # 5. no ground under the axis nor a walkable contact: standing on a step's edge?
            if on_ground and not (walk or under or support) and steep is not None and not probed:
                kind, support = self.probe_step(steep.witness1.to_tuple(), steep.normal1.to_tuple(), (x, y, z))
            # (rapier's ground contact with no hit at all: snapped onto an edge it rolls over)
            walkable = on_ground and (walk or under or support is not None or (was and steep is None))
            if gn is None:
                gn = support if support is not None else ((n0x, n0y, n0z) if on_ground else (0.0, 1.0, 0.0))
            # 6. the vertical step: the rise beyond following the plane underfoot
            step = 0.0
            if walkable:
                flags |= BELOW
                if was:
                    g0, g1, g2 = gn
                    step = ay - follow if (g0 == n0x and g1 == n0y and g2 == n0z) else ay - _follow(
                        g0, g1, g2, ax, az, tan_slope)
            pack_into(buf, off, px, py, pz, ax * inv_dt, ay * inv_dt, az * inv_dt, *gn, vspeed,
                      1.0 if walkable else 0.0, 1.0 if on_ground and not walkable else 0.0, float(flags), step,
                      1.0 if (walkable and ax == 0.0 and ay == 0.0 and az == 0.0 and dx == 0.0 and dz == 0.0
                              and dy <= 0.0) else 0.0)


def _follow(nx: float, ny: float, nz: float, ax: float, az: float, tan_slope: float) -> float:
    """The rise of a horizontal move (ax, az) along the plane of normal (nx, ny, nz), clamped
    to the slope limit."""
    if ny <= 1e-6:
        return 0.0
    f = -(nx * ax + nz * az) / ny
    lim = tan_slope * math.sqrt(ax * ax + az * az)
    return lim if f > lim else (-lim if f < -lim else f)


def _flags(evs, cos_slope) -> tuple[int, bool]:
    """Collision flags of a move's hits, and whether one of them is walkable."""
    flags = 0
    walk = False
    for e in evs:
        ny = e.toi.normal1.y
        if ny >= cos_slope:
            flags |= BELOW
            walk = True
        elif ny <= -_NY_EPS:
            flags |= ABOVE
        else:
            flags |= SIDES
    return flags, walk


def autostep_height(s: ControllerSettings) -> float:
    """The autostep height handed to rapier for ``step_offset``: its lift is ``max_height``
    plus the skin width, so it gets ``step_offset - skin_width``. (Rapier lifts a capsule in
    partial steps, and repeated partial lifts could climb higher: the controller's probe, not
    this height, enforces ``step_offset``.)"""
    return max(s.step_offset - s.skin_width, 0.0)


# a step within this of step_offset counts as too high (f32 geometry, the skin's play)
STEP_TOLERANCE = 0.01
# ground this far under the feet (m) still counts as underfoot (rapier's own grounded test
# reaches the skin width plus 5 cm)
GROUND_REACH = 0.06
# a grounded character's downward translation smaller than this (m) is its gravity step and
# is not passed to rapier
STICK_DROP = 0.01
# feet this far (m) below the ground under the capsule's axis: sunk into it
SINK = 0.01
# a walkable contact normal this close (sum of |differences|) to the face the character
# stood on is that face (rapier's contact normals wobble by ~0.003)
SAME_FACE = 0.02
# a move that hit nothing and rose or sank less than this (m) beyond following the face it
# stood on stayed on that face (the snap's own play is about 1.4 mm)
SAME_FACE_DY = 2e-3
