"""Player movement: keyboard and mouse -> the character's motion and the animator's parameters.

Per simulation step (SPEC: the animation system's part 2):

1. read the keys: W A S D / the arrows give a move direction relative to the camera's
   heading (``look_yaw``), Shift sprints, Space jumps, a held mouse button aims (left: the
   left hand, right: the right hand);
2. the walking speed is the speed zone's under the feet while standing on one (the red,
   yellow and green platforms), else ``walk_speed``; sprinting scales it by
   ``sprint_speed / walk_speed``;
3. the planar velocity approaches the wanted one at ``acceleration`` (``deceleration`` when
   slowing; a fraction ``air_control`` of both in the air);
4. the character turns toward its direction of travel at ``turn_rate_deg`` (degrees per
   second); while aiming (or when asked to, as in first person) it turns to the camera's
   heading instead and strafes;
5. gravity (:func:`~anima_app.physics.character.fall`) and the jump give the vertical
   motion; the translation goes to the character controller;
6. after the move, :meth:`Player.animator_params` reads the result: speed, direction
   (local velocity and its angle), grounded, vertical speed, aim left/right, sprint.

Yaw is an angle about +Y, counter-clockwise seen from above; yaw 0 faces +Z, and a heading
is ``(sin yaw, 0, cos yaw)`` (as the scene file's ``yaw_deg``). Right of a heading is
``(-cos yaw, 0, sin yaw)``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import SettingsError
from ..input import InputState
from ..physics.character import ABOVE, GRAVITY, CharacterBodies, fall_one, jump_speed
from ..ranged_settings import RangedSettings

FORWARD_KEYS = ("W", "UP")
BACK_KEYS = ("S", "DOWN")
LEFT_KEYS = ("A", "LEFT")
RIGHT_KEYS = ("D", "RIGHT")
SPRINT_KEYS = ("LEFT_SHIFT", "RIGHT_SHIFT")
JUMP_KEYS = ("SPACE",)


@dataclass(frozen=True)
class MovementSettings(RangedSettings):
    """How the player's character moves.

    | setting | meaning | range |
    |---|---|---|
    | ``walk_speed`` | walking speed off the speed zones, m/s | 0.1..10 |
    | ``sprint_speed`` | sprint (Shift) at ``walk_speed``; on a zone it scales with the zone, m/s | walk_speed..20 |
    | ``acceleration`` | speeding up toward the wanted velocity, m/s^2 | 0.5..200 |
    | ``deceleration`` | slowing down (keys released, turning), m/s^2 | 0.5..200 |
    | ``air_control`` | fraction of both in the air | 0..1 |
    | ``turn_rate_deg`` | how fast the character turns to face its travel (or the camera), degrees/s | 10..3600 |
    | ``jump_height`` | apex of a jump above the take-off, m | 0..3 |
    | ``gravity`` | m/s^2 | 0.1..100 |
    | ``max_fall_speed`` | m/s | 1..200 |

    Invalid values raise :class:`~anima_app.errors.SettingsError` naming the setting.
    """

    walk_speed: float = 1.4
    sprint_speed: float = 3.5
    acceleration: float = 10.0
    deceleration: float = 14.0
    air_control: float = 0.25
    turn_rate_deg: float = 540.0
    jump_height: float = 0.5
    gravity: float = GRAVITY
    max_fall_speed: float = 50.0

    KIND = "movement settings"
    RANGES = {
        "walk_speed": (0.1, 10.0),
        "sprint_speed": (0.1, 20.0),
        "acceleration": (0.5, 200.0),
        "deceleration": (0.5, 200.0),
        "air_control": (0.0, 1.0),
        "turn_rate_deg": (10.0, 3600.0),
        "jump_height": (0.0, 3.0),
        "gravity": (0.1, 100.0),
        "max_fall_speed": (1.0, 200.0),
    }

    def __post_init__(self):
        self.check_ranges()
        if self.sprint_speed < self.walk_speed:
            raise SettingsError(None, "sprint_speed", f"must be at least walk_speed ({self.walk_speed:g}), "
                                                      f"got {self.sprint_speed:g}")

    @property
    def sprint_factor(self) -> float:
        return self.sprint_speed / self.walk_speed


@dataclass(frozen=True)
class AnimatorParams:
    """What the animator reads each step (a plain value; :meth:`as_dict` for a parameter table).

    ``speed``: planar speed of the last move (m/s); ``velocity_x``/``velocity_z``: that
    velocity in the character's model space (+Z forward, +X the character's left, as glTF
    has it); ``direction_deg``: its yaw from the facing, counter-clockwise seen from above
    like every yaw here (0 forward, +90 left, -90 right, +-180 back; 0 when standing);
    ``grounded``;
    ``vertical_speed`` (m/s, + up); ``aim_left``/``aim_right``: a mouse button held;
    ``sprint``: Shift held while moving; ``turn_rate``: how fast the facing turned (deg/s,
    + to the left); ``step_dy``: the controller's vertical pop of the move (m), for the foot
    IK.
    """

    speed: float = 0.0
    velocity_x: float = 0.0
    velocity_z: float = 0.0
    direction_deg: float = 0.0
    grounded: bool = True
    vertical_speed: float = 0.0
    aim_left: bool = False
    aim_right: bool = False
    sprint: bool = False
    turn_rate: float = 0.0
    step_dy: float = 0.0

    def as_dict(self) -> dict[str, float | bool]:
        return asdict(self)


def heading(yaw: float) -> tuple[float, float]:
    """(x, z) of the unit heading of ``yaw``."""
    return math.sin(yaw), math.cos(yaw)


def wrap_angle(a: float) -> float:
    """``a`` wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def turn_toward(current: float, target: float, max_step: float) -> float:
    """``current`` turned toward ``target`` by at most ``max_step`` radians, the short way."""
    d = wrap_angle(target - current)
    if abs(d) <= max_step:
        return wrap_angle(target)
    return wrap_angle(current + math.copysign(max_step, d))


def move_axes(inp: InputState) -> tuple[float, float]:
    """(right, forward) in -1..1 from the keys held (opposite keys cancel)."""
    fwd = float(inp.held(*FORWARD_KEYS)) - float(inp.held(*BACK_KEYS))
    right = float(inp.held(*RIGHT_KEYS)) - float(inp.held(*LEFT_KEYS))
    return right, fwd


class Player:
    """The player's movement state (one character of a :class:`CharacterBodies`, ``row``).

    ``facing`` (yaw, radians) and ``velocity`` (planar x, z, m/s, the wanted velocity being
    approached) are the player's own; position, vertical speed and contact state live in
    the bodies. Call :meth:`begin_step` before the controller's move (it returns the
    translation to make) and :meth:`end_step` after it.
    """

    def __init__(self, settings: MovementSettings | None = None, row: int = 0, facing: float = 0.0):
        self.settings = settings or MovementSettings()
        self.row = int(row)
        self.facing = wrap_angle(float(facing))
        self.velocity = [0.0, 0.0]
        self.walk_speed = self.settings.walk_speed   # the speed zone's while on one
        self.aim_left = False
        self.aim_right = False
        self.sprinting = False
        self.jumped = False          # a jump started this step
        self.turned = 0.0            # facing change of the last step (rad)
        self._jump_speed = jump_speed(self.settings.jump_height, self.settings.gravity)

    @property
    def aiming(self) -> bool:
        return self.aim_left or self.aim_right

    def begin_step(self, inp: InputState, look_yaw: float, bodies: CharacterBodies, dt: float,
                   zone_speed: float | None = None, face_camera: bool = False) -> tuple[float, float, float]:
        """Steps 1-5: the desired translation (dx, dy, dz) of this step, in metres.

        ``zone_speed`` is the walking speed of the speed zone the character stands on (None:
        none); ``face_camera`` turns the character to ``look_yaw`` as aiming does (first
        person). Sets the vertical speed in ``bodies`` (gravity, jump)."""
        s = self.settings
        i = self.row
        grounded = bodies.is_grounded(i)
        # 1. keys
        right, fwd = move_axes(inp)
        self.aim_left = "left" in inp.buttons
        self.aim_right = "right" in inp.buttons
        # 2. speed
        if grounded:
            self.walk_speed = s.walk_speed if zone_speed is None else float(zone_speed)
        moving = right != 0.0 or fwd != 0.0
        self.sprinting = moving and inp.held(*SPRINT_KEYS)
        speed = self.walk_speed * (s.sprint_factor if self.sprinting else 1.0)
        hx, hz = heading(look_yaw)
        if moving:
            wx = fwd * hx - right * hz       # right of the heading is (-hz, 0, hx)
            wz = fwd * hz + right * hx
            n = math.hypot(wx, wz)
            wx, wz = wx / n * speed, wz / n * speed
        else:
            wx = wz = 0.0
        # 3. approach the wanted velocity
        vx, vz = self.velocity
        ex, ez = wx - vx, wz - vz
        err = math.hypot(ex, ez)
        faster = wx * wx + wz * wz > vx * vx + vz * vz
        rate = s.acceleration if faster else s.deceleration
        if not grounded:
            rate *= s.air_control
        step = rate * dt
        if err <= step:
            vx, vz = wx, wz
        elif err > 0.0:
            vx += ex / err * step
            vz += ez / err * step
        self.velocity = [vx, vz]
        # 4. facing
        before = self.facing
        if self.aiming or face_camera:
            self.facing = turn_toward(self.facing, look_yaw, math.radians(s.turn_rate_deg) * dt)
        elif moving:
            self.facing = turn_toward(self.facing, math.atan2(wx, wz), math.radians(s.turn_rate_deg) * dt)
        self.turned = wrap_angle(self.facing - before)
        # 5. vertical: jump, gravity
        self.jumped = False
        if grounded and inp.went_down(*JUMP_KEYS) and self._jump_speed > 0.0:
            bodies.vertical_speed[i] = self._jump_speed
            self.jumped = True
        dy, vy = fall_one(float(bodies.vertical_speed[i]), dt, s.gravity, s.max_fall_speed)
        bodies.vertical_speed[i] = vy
        return vx * dt, dy, vz * dt

    def end_step(self, bodies: CharacterBodies) -> None:
        """After the controller's move: landing and ceilings stop the vertical speed."""
        i = self.row
        vs = bodies.vertical_speed
        if bodies.is_grounded(i) and vs[i] < 0.0:
            vs[i] = 0.0
        if (bodies.flags_of(i) & ABOVE) and vs[i] > 0.0:
            vs[i] = 0.0

    def animator_params(self, bodies: CharacterBodies, dt: float) -> AnimatorParams:
        """Step 6: the animator's parameters from the last move."""
        i = self.row
        vx, _, vz = bodies.velocity[i].tolist()
        hx, hz = heading(self.facing)
        local_z = vx * hx + vz * hz           # along the facing (model +Z)
        local_x = vx * hz - vz * hx           # along model +X: the character's left
        speed = math.hypot(vx, vz)
        direction = math.degrees(math.atan2(local_x, local_z)) if speed > 1e-3 else 0.0
        return AnimatorParams(
            speed=speed,
            velocity_x=local_x,
            velocity_z=local_z,
            direction_deg=direction,
            grounded=bodies.is_grounded(i),
            vertical_speed=float(bodies.vertical_speed[i]),
            aim_left=self.aim_left,
            aim_right=self.aim_right,
            sprint=self.sprinting,
            turn_rate=math.degrees(self.turned) / dt,
            step_dy=float(bodies.step_dy[i]),
        )


def facing_matrices(positions, yaws) -> np.ndarray:
    """``facing_matrix`` of N characters at once: (N, 4, 4) from positions (N, 3) and yaws
    (N,), the same values (the sines and cosines from ``math``, as there)."""
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    n = pos.shape[0]
    cs = np.array([(math.cos(y), math.sin(y)) for y in np.asarray(yaws, dtype=np.float64).reshape(n).tolist()])
    m = np.zeros((n, 4, 4))
    if n:
        c, s = cs[:, 0], cs[:, 1]
        m[:, 0, 0], m[:, 0, 2], m[:, 2, 0], m[:, 2, 2] = c, s, -s, c
        m[:, 1, 1] = m[:, 3, 3] = 1.0
        m[:, :3, 3] = pos
    return m


def facing_matrix(position, yaw: float) -> np.ndarray:
    """The character's model matrix: at ``position`` (feet), turned by ``yaw`` about +Y
    (its +Z forward axis onto the heading of ``yaw``)."""
    return facing_matrices(np.asarray(position, dtype=np.float64).reshape(1, 3), [float(yaw)])[0]
