"""The player's cameras: third-person orbit, first person and the foot view (F1 cycles them).

    rig = CameraRig(world, CameraSettings(), yaw=spawn_yaw)
    rig.look(input_state)                            # mouse yaw / pitch; F1 cycles the mode
    rig.update(feet_ws, facing, dt, head_ws=None)    # once per simulation step
    pose = rig.pose(alpha)                           # eye, target, fov, mode (interpolated)

The mouse turns the *look* direction (``yaw``, ``pitch``) in every mode; the player moves
relative to its heading. What the camera does with it:

- :data:`THIRD_PERSON` (the default): an orbit around a pivot above the feet (the neck),
  ``distance`` behind the look direction; pitch clamped to ``pitch_limit_deg``. A ball cast
  (rapier) from the pivot toward the camera pulls it in at once where a wall, the stairs or
  the ground would come between it and the character, and it eases back out with the time
  constant ``ease_out_s`` once the way is clear.
- :data:`FIRST_PERSON`: the eye at the head (the skeleton's head joint when the session
  gives one, else ``eye_height`` above the feet), looking where the mouse points. The
  renderer hides the body's own head and hat (see docs/controls.md).
- :data:`FOOT_VIEW`: a low camera beside the feet, ``foot_angle_deg`` round from the look
  heading toward its right, ``foot_distance`` away and ``foot_height`` up, looking at the
  ground between the feet; it follows the character, pulls in like the orbit, and the mouse
  swings it round (yaw).

The camera follows the feet's height through a low-pass (``follow_s``), so the
controller's step pops do not shake the picture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
import rapier3d as rp

from ..errors import SettingsError
from ..input import InputState
from ..ranged_settings import RangedSettings

CYCLE_KEY = "F1"


class CameraMode(IntEnum):
    THIRD_PERSON = 0
    FIRST_PERSON = 1
    FOOT_VIEW = 2

    def next(self) -> CameraMode:
        """F1: third person -> first person -> foot view -> third person."""
        return CameraMode((self.value + 1) % 3)


THIRD_PERSON = CameraMode.THIRD_PERSON
FIRST_PERSON = CameraMode.FIRST_PERSON
FOOT_VIEW = CameraMode.FOOT_VIEW


@dataclass(frozen=True)
class CameraSettings(RangedSettings):
    """The cameras' settings (distances in metres, angles in degrees, times in seconds).

    | setting | meaning | range |
    |---|---|---|
    | ``distance`` | third-person distance from the pivot | 0.5..20 |
    | ``min_distance`` | closest the orbit pulls in | 0.05..distance |
    | ``pivot_height`` | the orbit's pivot above the feet | 0.2..3 |
    | ``pitch_limit_deg`` | look pitch is clamped to +- this | 10..89 |
    | ``start_pitch_deg`` | initial pitch (negative looks down) | +- pitch limit |
    | ``mouse_deg_per_px`` | look speed | 0.001..5 |
    | ``invert_y`` | mouse forward looks down | bool |
    | ``probe_radius`` | radius of the ball cast that keeps the camera out of walls | 0.01..1 |
    | ``ease_out_s`` | time constant of easing back out after a pull-in | 0..5 |
    | ``follow_s`` | time constant of following the feet's height | 0..2 |
    | ``fov_deg`` | third-person vertical field of view | 20..120 |
    | ``first_person_fov_deg`` | first-person field of view | 20..120 |
    | ``eye_height`` | first-person eye above the feet without a head joint | 0.2..3 |
    | ``eye_forward`` | eye ahead of the body's axis | 0..0.5 |
    | ``foot_distance`` | foot view: distance from the feet | 0.3..5 |
    | ``foot_height`` | foot view: eye height above the feet | 0.05..2 |
    | ``foot_target_height`` | foot view: the point looked at, above the feet | 0..1 |
    | ``foot_angle_deg`` | foot view: round from the look heading toward its right | -180..180 |
    | ``foot_fov_deg`` | foot view's field of view | 20..120 |
    | ``aim_shoulder`` | aiming in third person: the pivot moves this far to the right | -1..1 |
    | ``aim_distance`` | third person while aiming: the orbit's distance | 0.5..20 |
    | ``aim_blend_s`` | time constant of moving into and out of the aiming framing | 0..2 |
    """

    distance: float = 3.2
    min_distance: float = 0.3
    pivot_height: float = 1.55
    pitch_limit_deg: float = 80.0
    start_pitch_deg: float = -12.0
    mouse_deg_per_px: float = 0.15
    invert_y: bool = False
    probe_radius: float = 0.2
    ease_out_s: float = 0.35
    follow_s: float = 0.08
    fov_deg: float = 60.0
    first_person_fov_deg: float = 70.0
    eye_height: float = 1.62
    eye_forward: float = 0.1
    foot_distance: float = 1.5
    foot_height: float = 0.6
    foot_target_height: float = 0.08
    foot_angle_deg: float = 75.0
    foot_fov_deg: float = 50.0
    aim_shoulder: float = 0.5
    aim_distance: float = 2.2
    aim_blend_s: float = 0.1

    KIND = "camera settings"
    RANGES = {
        "distance": (0.5, 20.0),
        "min_distance": (0.05, 20.0),
        "pivot_height": (0.2, 3.0),
        "pitch_limit_deg": (10.0, 89.0),
        "start_pitch_deg": (-89.0, 89.0),
        "mouse_deg_per_px": (0.001, 5.0),
        "probe_radius": (0.01, 1.0),
        "ease_out_s": (0.0, 5.0),
        "follow_s": (0.0, 2.0),
        "fov_deg": (20.0, 120.0),
        "first_person_fov_deg": (20.0, 120.0),
        "eye_height": (0.2, 3.0),
        "eye_forward": (0.0, 0.5),
        "foot_distance": (0.3, 5.0),
        "foot_height": (0.05, 2.0),
        "foot_target_height": (0.0, 1.0),
        "foot_angle_deg": (-180.0, 180.0),
        "foot_fov_deg": (20.0, 120.0),
        "aim_shoulder": (-1.0, 1.0),
        "aim_distance": (0.5, 20.0),
        "aim_blend_s": (0.0, 2.0),
    }

    def __post_init__(self):
        self.check_ranges()
        if not isinstance(self.invert_y, bool):
            raise SettingsError(None, "invert_y", f"must be true or false, got {self.invert_y!r}")
        if self.min_distance > self.distance:
            raise SettingsError(None, "min_distance", f"must be at most distance ({self.distance:g})")
        if abs(self.start_pitch_deg) > self.pitch_limit_deg:
            raise SettingsError(None, "start_pitch_deg", f"must be within +-pitch_limit_deg ({self.pitch_limit_deg:g})")


@dataclass(frozen=True, eq=False)
class CameraPose:
    """One camera: ``eye`` and ``target`` (3,) world, vertical ``fov_deg``, and the ``mode``."""

    eye: np.ndarray
    target: np.ndarray
    fov_deg: float
    mode: CameraMode

    @property
    def forward(self) -> np.ndarray:
        d = self.target - self.eye
        return d / np.linalg.norm(d)

    def lerp(self, other: CameraPose, t: float) -> CameraPose:
        """From this pose (t = 0) to ``other`` (t = 1); a mode change snaps to ``other``."""
        if other.mode != self.mode or t >= 1.0:
            return other
        if t <= 0.0:
            return self
        return CameraPose(self.eye + (other.eye - self.eye) * t, self.target + (other.target - self.target) * t,
                          self.fov_deg + (other.fov_deg - self.fov_deg) * t, other.mode)

    def view(self, aspect: float, near: float = 0.05, far: float = 500.0):
        """The renderer's :class:`~anima_app.render.camera.CameraView` of this pose."""
        from ..render.camera import CameraView

        return CameraView.look(self.eye, self.target, fov_y_deg=self.fov_deg, aspect=aspect, near=near, far=far)


def look_direction(yaw: float, pitch: float) -> np.ndarray:
    """Unit look direction of a yaw (about +Y, 0 = +Z) and a pitch (+ up)."""
    cp = math.cos(pitch)
    return np.array([cp * math.sin(yaw), math.sin(pitch), cp * math.cos(yaw)])


class CameraRig:
    """The player's camera: look angles, the mode, and the smoothed state of each mode.

    ``world`` is the :class:`~anima_app.physics.world.PhysicsWorld` the orbit's ball cast
    queries (None: no collision). ``update`` runs once per simulation step and keeps the
    previous and the current :class:`CameraPose` for :meth:`pose` to interpolate.
    """

    def __init__(self, world=None, settings: CameraSettings | None = None, yaw: float = 0.0,
                 mode: CameraMode = THIRD_PERSON):
        self.world = world
        self.settings = s = settings or CameraSettings()
        self.yaw = float(yaw)
        self.pitch = math.radians(s.start_pitch_deg)
        self.mode = CameraMode(mode)
        self.distance = s.distance          # current orbit distance (pulled in / easing out)
        self.foot_distance = s.foot_distance
        self.follow_y: float | None = None  # smoothed feet height
        self.blocked = False                # the last orbit cast was blocked
        self.aim_blend = 0.0                # 0: the plain orbit, 1: the over-the-shoulder aiming framing
        self._ball = rp.SharedShape.ball(s.probe_radius)
        self._filter = world.query_filter(None) if world is not None else None
        self._options: dict[float, rp.ShapeCastOptions] = {}
        self.previous: CameraPose | None = None
        self.current: CameraPose | None = None

    # ---- input -----------------------------------------------------------------------------
    def look(self, inp: InputState) -> bool:
        """Apply one step's mouse motion to yaw and pitch; F1 cycles the mode. Returns True
        when the mode changed."""
        s = self.settings
        dx, dy = inp.mouse_delta
        k = math.radians(s.mouse_deg_per_px)
        self.yaw = (self.yaw - dx * k + math.pi) % (2.0 * math.pi) - math.pi   # mouse right turns right
        sign = 1.0 if s.invert_y else -1.0                                      # mouse forward (-y) looks up
        lim = math.radians(s.pitch_limit_deg)
        self.pitch = min(max(self.pitch + sign * dy * k, -lim), lim)
        if inp.went_down(CYCLE_KEY):
            self.mode = self.mode.next()
            return True
        return False

    @property
    def heading_yaw(self) -> float:
        """The yaw the player moves relative to (the look yaw, in every mode)."""
        return self.yaw

    # ---- per step --------------------------------------------------------------------------
    def update(self, feet_ws, facing: float, dt: float, head_ws=None, aiming: bool = False) -> CameraPose:
        """One simulation step: follow the character at ``feet_ws`` facing ``facing`` (yaw);
        ``head_ws`` is the head joint's world position when the character is animated;
        ``aiming`` (an arm raised) eases the third-person orbit over the right shoulder."""
        s = self.settings
        goal = 1.0 if aiming else 0.0
        if s.aim_blend_s <= 0.0:
            self.aim_blend = goal
        else:
            self.aim_blend += (goal - self.aim_blend) * (1.0 - math.exp(-dt / s.aim_blend_s))
        fx, fy, fz = (float(v) for v in feet_ws)
        if self.follow_y is None or s.follow_s <= 0.0:
            self.follow_y = fy
        else:
            self.follow_y += (fy - self.follow_y) * (1.0 - math.exp(-dt / s.follow_s))
        feet = np.array([fx, self.follow_y, fz])
        if self.mode == THIRD_PERSON:
            pose = self._orbit(feet, dt)
        elif self.mode == FIRST_PERSON:
            pose = self._first_person(feet, facing, head_ws)
        else:
            pose = self._foot_view(feet, dt)
        self.previous = pose if self.current is None else self.current
        self.current = pose
        return pose

    def pose(self, alpha: float = 1.0) -> CameraPose:
        """The camera between the last two steps (alpha 0: previous, 1: current)."""
        if self.current is None:
            raise RuntimeError("CameraRig.update has not run yet")
        return self.previous.lerp(self.current, alpha)

    # ---- the modes -------------------------------------------------------------------------
    def clear_distance(self, origin, direction, max_dist: float) -> float:
        """How far the ball (``probe_radius``) travels from ``origin`` along the unit
        ``direction`` before it touches the scene, up to ``max_dist`` (0 when it starts inside)."""
        if self.world is None:
            return max_dist
        o = tuple(float(v) for v in origin)
        d = tuple(float(v) for v in direction)
        opts = self._options.get(max_dist)
        if opts is None:
            if len(self._options) > 64:
                self._options.clear()
            opts = self._options[max_dist] = rp.ShapeCastOptions(max_time_of_impact=max_dist)
        hit = self.world.query_pipeline.cast_shape((o, (0.0, 0.0, 0.0, 1.0)), d, self._ball, opts, self._filter)
        return max_dist if hit is None else max(float(hit[1].time_of_impact), 0.0)

    def _ease(self, current: float, allowed: float, dt: float) -> float:
        """Pull in at once, ease back out."""
        tau = self.settings.ease_out_s
        if allowed <= current or tau <= 0.0:
            return allowed
        return current + (allowed - current) * (1.0 - math.exp(-dt / tau))

    def _orbit(self, feet: np.ndarray, dt: float) -> CameraPose:
        s = self.settings
        pivot = feet + (0.0, s.pivot_height, 0.0)
        want = s.distance
        a = self.aim_blend
        if a > 1e-4:
            # over the shoulder: the pivot moves to the character's right (as far as the
            # scene allows) and closer, so the screen centre (the aim) is beside the head
            right = np.array([-math.cos(self.yaw), 0.0, math.sin(self.yaw)])
            side = a * s.aim_shoulder
            if side != 0.0:
                sgn = 1.0 if side > 0.0 else -1.0
                side = sgn * min(abs(side), self.clear_distance(pivot, sgn * right, abs(side)))
                pivot = pivot + right * side
            want = s.distance + (s.aim_distance - s.distance) * a
        back = -look_direction(self.yaw, self.pitch)
        allowed = max(self.clear_distance(pivot, back, want), s.min_distance)
        self.blocked = allowed < want - 1e-6
        self.distance = self._ease(self.distance, allowed, dt)
        return CameraPose(pivot + back * self.distance, pivot, s.fov_deg, THIRD_PERSON)

    def _first_person(self, feet: np.ndarray, facing: float, head_ws) -> CameraPose:
        s = self.settings
        if head_ws is None:
            eye = feet + (s.eye_forward * math.sin(facing), s.eye_height, s.eye_forward * math.cos(facing))
        else:
            eye = np.asarray(head_ws, dtype=np.float64).copy()
        return CameraPose(eye, eye + look_direction(self.yaw, self.pitch), s.first_person_fov_deg, FIRST_PERSON)

    def _foot_view(self, feet: np.ndarray, dt: float) -> CameraPose:
        s = self.settings
        target = feet + (0.0, s.foot_target_height, 0.0)
        a = self.yaw - math.radians(s.foot_angle_deg)     # toward the right of the heading
        origin = feet + (0.0, s.foot_height, 0.0)         # the ball starts above the feet, at the eye's
        #                                                   height: over the next steps of a staircase
        goal = feet + (math.sin(a) * s.foot_distance, s.foot_height, math.cos(a) * s.foot_distance)
        eye_dir = goal - origin
        dist = float(np.linalg.norm(eye_dir))
        eye_dir /= dist
        allowed = max(self.clear_distance(origin, eye_dir, dist), s.min_distance)
        self.foot_distance = self._ease(self.foot_distance, allowed, dt)
        return CameraPose(origin + eye_dir * self.foot_distance, target, s.foot_fov_deg, FOOT_VIEW)
