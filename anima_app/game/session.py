"""A game session: the scene, its physics, the characters, the player and the camera.

    session = GameSession(load_scene("scenes/test_scene.json"))
    for step in range(n):
        session.step(inputs.state(step))        # one fixed 60 Hz simulation step
    pose = session.camera_pose(alpha)           # what the camera sees, interpolated
    models = session.character_matrices(alpha)  # (N, 4, 4) where each character is drawn

The window (``anima``) and the headless runs (``anima shot --script``) drive the same
object, so a script replays exactly what a live session did. The session produces data
only; it draws nothing and holds no GL state.

One step, in order:

1. keep the last state for render interpolation;
2. the camera's look: the mouse's yaw and pitch, F1 cycles the view;
3. the player's intent: move keys relative to the look heading, speed zone under the feet,
   sprint, jump, gravity -> a desired translation (``Player.begin_step``);
4. the townsfolk's brains (``townsfolk``, :mod:`anima_app.game.npc`) add their translations,
   and the character controller moves every character in one batch;
5. landing and ceilings stop the vertical speed (``Player.end_step``);
6. the animator's parameters are read from the move (``Player.animator_params``) and, with
   an ``animation`` (a :class:`~anima_app.game.animation.CharacterAnimation`), handed to
   the animator, which advances the poses of every character (the townsfolk too) and fits
   their feet to the ground (given the characters' world matrices and the controller's
   vertical steps);
7. the camera follows the player (first person: the eye between the animated eyes); aim IK
   (:mod:`anima_app.game.aim`) turns the raised arms so the revolvers point at what the
   camera centre looks at (``aim``: the HUD's reticle state);
8. Esc calls ``on_escape`` (the menu, once there is one; by default it asks to quit).

Characters are rows of :class:`~anima_app.physics.character.CharacterBodies` and of the
per-character arrays here (``facing``); the townsfolk are more rows (``add_townsfolk``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import AnimaError
from ..input import InputState
from ..physics.character import CharacterBodies, CharacterController, ControllerSettings
from ..physics.contacts import keep_apart
from ..physics.world import PhysicsWorld
from .aim import AIM_FADE_S, AimState, ArmAim, barrel_errors, camera_target
from .camera import FIRST_PERSON, CameraMode, CameraPose, CameraRig, CameraSettings
from .player import AnimatorParams, MovementSettings, Player, facing_matrices, facing_matrix, wrap_angle

if TYPE_CHECKING:
    from .animation import CharacterAnimation
    from .npc import Townsfolk

SIM_DT = 1.0 / 60.0
ESCAPE_KEY = "ESCAPE"
TOWNSFOLK_ANIMATOR = "animators/townsfolk.json"
AIM_LAYERS = ("LeftArmAim", "RightArmAim")


@dataclass(frozen=True, eq=False)
class CharacterView:
    """What the renderer needs of one character this frame: its model matrix ``world``
    (4, 4), its joints' model-space matrices ``joints_ms`` (J, 4, 4), the skeleton joints
    to leave out (``hidden_joints``: the player's head in first person), and which
    ``model`` (a :class:`~anima_app.assets.model.Model`) it is."""

    world: np.ndarray
    joints_ms: np.ndarray
    hidden_joints: tuple[int, ...]
    model: object


@dataclass(frozen=True)
class GameSettings:
    """The settings a session is made with (each validated by its own dataclass)."""

    controller: ControllerSettings = field(default_factory=ControllerSettings)
    movement: MovementSettings = field(default_factory=MovementSettings)
    camera: CameraSettings = field(default_factory=CameraSettings)


class GameSession:
    """Scene + physics + characters + player + camera, stepped at a fixed ``dt``.

    ``world`` may be given to share one :class:`PhysicsWorld` between sessions (tests);
    ``spawn`` = (feet (3,), yaw in degrees) overrides the scene's spawn (the camera starts
    looking along the same yaw). ``animation`` animates the player (its row 0);
    ``camera_mode`` is the view to start in (F1 cycles on from it).
    ``on_escape`` is called when Esc goes down in a step; the default sets
    ``quit_requested``.
    """

    def __init__(self, scene, settings: GameSettings | None = None, world: PhysicsWorld | None = None,
                 dt: float = SIM_DT, on_escape: Callable[[], None] | None = None,
                 spawn: tuple | None = None, animation: CharacterAnimation | None = None,
                 camera_mode: CameraMode | None = None, npcs: int = 0):
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be > 0, got {dt}")
        self.scene = scene
        self.settings = settings or GameSettings()
        self.world = world if world is not None else PhysicsWorld.from_scene(scene)
        self.dt = float(dt)
        self.controller = CharacterController(self.world, self.settings.controller)
        self.bodies = CharacterBodies()
        if spawn is None:
            feet, yaw = scene.spawn.position, float(scene.spawn.yaw)
        else:
            feet, yaw_deg = spawn
            yaw = math.radians(float(yaw_deg))
        row = self.bodies.add(feet)
        self.facing = np.array([yaw])
        self.player = Player(self.settings.movement, row=row, facing=yaw)
        self.camera = CameraRig(self.world, self.settings.camera, yaw=yaw,
                                mode=CameraMode.THIRD_PERSON if camera_mode is None else camera_mode)
        self.steps = 0
        self.params = AnimatorParams()
        self.head_ws: np.ndarray | None = None   # the player's head joint, once animated
        self.quit_requested = False
        self.on_escape = on_escape or self._request_quit
        self.prev_position = self.bodies.position.copy()
        self.prev_facing = self.facing.copy()
        self._translations = np.zeros((len(self.bodies), 3))
        self.townsfolk: Townsfolk | None = None
        self.characters_collide = True          # keep the capsules out of each other (physics/contacts.py)
        self.contacts = 0                       # character pairs in contact in the last step
        self._sidestep = np.zeros(len(self.bodies), dtype=bool)
        self.aim = AimState()
        self.aim_weights = np.zeros(2)          # left, right: the raise fading in and out
        self._aim_ramp = np.zeros(2)
        self.arm_aim: ArmAim | None = None
        self._aim_layers: list[int] | None = None
        self.player_joints_ms: np.ndarray | None = None   # the player's pose after aim IK
        self.animation = animation
        if npcs:
            from .npc import add_townsfolk

            add_townsfolk(self, int(npcs))      # rows 1..npcs (and their animation rows)
        if animation is not None:
            animation.apply(0, self.params)
            animation.update(self.dt, world=self.character_matrices(1.0), step_dy=self.bodies.step_dy)
            self.head_ws = self._eye_ws()
            try:
                self.arm_aim = ArmAim.for_model(animation.model)
            except AnimaError:
                self.arm_aim = None             # a character without revolvers does not aim
        self.camera.update(self.bodies.position[row], yaw, self.dt)
        self._aim(self.dt)

    def _request_quit(self) -> None:
        self.quit_requested = True

    def attach_townsfolk(self, folk: Townsfolk) -> None:
        """Let ``folk`` (rows already added to ``bodies``) walk with the player: their
        translations join the player's in the one batched move of each step."""
        if self.townsfolk is not None:
            raise ValueError("the session already has its townsfolk")
        n = len(self.bodies)
        if folk.rows.size and (folk.rows.max() >= n or np.any(folk.rows == self.player.row)):
            raise ValueError(f"townsfolk rows {folk.rows.tolist()} must be new rows of the bodies (N = {n})")
        self.townsfolk = folk
        self._sidestep = np.zeros(n, dtype=bool)
        self._sidestep[folk.rows] = True          # townsfolk step around whom they meet
        facing = np.zeros(n)
        facing[: self.facing.shape[0]] = self.facing
        facing[folk.rows] = folk.facing
        self.facing = facing
        self.prev_facing = facing.copy()
        self.prev_position = self.bodies.position.copy()
        self._translations = np.zeros((n, 3))
        anim = getattr(self, "animation", None)
        if anim is not None and len(anim) <= int(folk.rows.min()):
            # their animation rows: the townsfolk controller on each one's character
            for row, spec in zip(folk.rows.tolist(), folk.specs):
                if len(anim) != row:
                    raise ValueError(f"the animation has {len(anim)} rows; townsperson row {row} cannot follow")
                anim.add(f"characters/{spec.model}.glb", TOWNSFOLK_ANIMATOR)
            self._townsfolk_params(folk)
            if self.steps:
                anim.update(self.dt, world=self.character_matrices(1.0), step_dy=self.bodies.step_dy)

    # ---- simulation ------------------------------------------------------------------------
    @property
    def player_position(self) -> np.ndarray:
        return self.bodies.position[self.player.row]

    @property
    def camera_mode(self) -> CameraMode:
        return self.camera.mode

    def step(self, inp: InputState) -> None:
        """One simulation step of ``dt`` with this step's input."""
        dt = self.dt
        bodies, player = self.bodies, self.player
        i = player.row
        # 1. interpolation state
        self.prev_position[...] = bodies.position
        self.prev_facing[...] = self.facing
        # 2. look, view cycling
        self.camera.look(inp)
        # 3. the player's intent
        zone = self.world.speed_zone_at(bodies.position[i]) if bodies.is_grounded(i) else None
        face_camera = self.camera.mode == FIRST_PERSON
        tr = self._translations
        if tr.shape[0] != len(bodies):
            tr = self._translations = np.zeros((len(bodies), 3))
        tr[i] = player.begin_step(inp, self.camera.heading_yaw, bodies, dt,
                                  zone_speed=None if zone is None else zone.speed, face_camera=face_camera)
        self.facing[i] = player.facing
        folk = self.townsfolk
        if folk is not None:
            folk.begin_step(bodies, tr, dt)
            self.facing[folk.rows] = folk.facing
        # 4. move every character: the player and the townsfolk in one batch, kept out of
        #    each other first (the controller moves against the scene only)
        if self.characters_collide and len(bodies) > 1:
            cs = self.controller.settings
            side = self._sidestep if self._sidestep.shape[0] == len(bodies) else None
            self.contacts = keep_apart(bodies.position, tr, cs.radius, cs.height, sidestep=side)
        self.controller.move(bodies, tr, dt)
        # 5. landing, ceilings
        player.end_step(bodies)
        if folk is not None:
            folk.end_step(bodies)
            if self.animation is not None:
                self._townsfolk_params(folk)
        # 6. animator parameters, the animator
        self.params = player.animator_params(bodies, dt)
        if self.animation is not None:
            self.animation.apply(0, self.params)
            self.animation.update(dt, world=self.character_matrices(1.0), step_dy=bodies.step_dy)
            self.head_ws = self._eye_ws()
        # 7. camera; aim IK turns the raised arms onto what the camera centre looks at
        aiming = bool(self.params.aim_left or self.params.aim_right)
        self.camera.update(bodies.position[i], player.facing, dt, head_ws=self.head_ws, aiming=aiming)
        self._aim(dt)
        # 8. Esc
        if inp.went_down(ESCAPE_KEY):
            self.on_escape()
        self.steps += 1

    def _townsfolk_params(self, folk: Townsfolk) -> None:
        """The townsfolk animator's parameters of every townsperson (speed, pause, grounded)."""
        speed, pause = folk.params(self.bodies)
        grounded = self.bodies.grounded[folk.rows]
        apply = self.animation.apply
        for k, row in enumerate(folk.rows.tolist()):
            apply(row, {"speed": float(speed[k]), "pause": bool(pause[k]), "grounded": bool(grounded[k])})

    def _aim_layer_weights(self) -> np.ndarray | None:
        """The player's aim layers' weights (left, right) from its animator, if it has them."""
        get = getattr(self.animation, "animator", None)
        if get is None:
            return None
        group, k = get(self.player.row)
        if self._aim_layers is None:
            names = [la.name for la in group.defn.layers]
            self._aim_layers = [names.index(n) for n in AIM_LAYERS if n in names]
        if len(self._aim_layers) != 2:
            return None
        return group.layer_weights[k, self._aim_layers]

    def _aim(self, dt: float) -> None:
        """The aim state of this step and, with an animated player, aim IK on its pose."""
        player = self.player
        held = np.array([player.aim_left, player.aim_right], dtype=np.float64)
        w = self.aim_weights
        layers = None if self.animation is None else self._aim_layer_weights()
        if layers is not None:
            w[:] = layers                      # the raise as the animator fades it in and out
        else:                                  # no animator: the same 0.15 s smoothstep fade
            r = self._aim_ramp
            r += np.minimum(np.maximum(held - r, -dt / AIM_FADE_S), dt / AIM_FADE_S)
            w[:] = r * r * (3.0 - 2.0 * r)
        cam = self.camera.current
        target, hit, dist = camera_target(self.world, cam.eye, cam.forward)
        muzzles = barrels = err = None
        if self.animation is not None:
            js = self.animation.joints_ms(player.row)
            if not (isinstance(js, np.ndarray) and js.flags.writeable and js.dtype == np.float64):
                js = np.array(js, dtype=np.float64)   # aim IK writes into the pose
            if self.arm_aim is not None:
                i = player.row
                m = facing_matrix(self.bodies.position[i], float(self.facing[i]))
                target_ms = m[:3, :3].T @ (target - m[:3, 3])
                self.arm_aim.apply(js, target_ms, w)
                mz, fw = self.arm_aim.barrels(js)
                muzzles = mz @ m[:3, :3].T + m[:3, 3]
                barrels = fw @ m[:3, :3].T
                err = barrel_errors(muzzles, barrels, target)
            self.player_joints_ms = js
        self.aim = AimState(player.aim_left, player.aim_right, target, hit, dist, (0.0, 0.0),
                            (float(w[0]), float(w[1])), muzzles, barrels, err)

    def reticle_px(self, size: tuple[int, int], alpha: float = 1.0) -> tuple[float, float] | None:
        """Where the HUD draws the reticle in a ``size`` (W, H) frame: the aim target seen
        from the camera, in pixels from the top left (None behind the camera)."""
        t = self.aim.target_ws
        if t is None:
            return None
        w, h = int(size[0]), int(size[1])
        view = self.camera_pose(alpha).view(w / max(h, 1))
        p = view.view_proj @ np.append(np.asarray(t, dtype=np.float64), 1.0)
        if p[3] <= 1e-9:
            return None
        x, y = p[0] / p[3], p[1] / p[3]
        return (0.5 * (x + 1.0) * w, 0.5 * (1.0 - y) * h)

    def run(self, inputs, steps: int, on_step: Callable[[GameSession], None] | None = None) -> None:
        """Run ``steps`` steps taking input from ``inputs.state(step)`` (an InputScript or
        LiveInput), calling ``on_step(self)`` after each."""
        for _ in range(int(steps)):
            self.step(inputs.state(self.steps))
            if on_step is not None:
                on_step(self)

    # ---- what to draw (data only) ----------------------------------------------------------
    def camera_pose(self, alpha: float = 1.0) -> CameraPose:
        """The camera between the last two steps (alpha in [0, 1])."""
        return self.camera.pose(alpha)

    def character_positions(self, alpha: float = 1.0) -> np.ndarray:
        """(N, 3) feet of every character between the last two steps."""
        a = min(max(float(alpha), 0.0), 1.0)
        return self.prev_position + (self.bodies.position - self.prev_position) * a

    def character_facing(self, alpha: float = 1.0) -> np.ndarray:
        """(N,) yaw of every character between the last two steps (the short way round)."""
        a = min(max(float(alpha), 0.0), 1.0)
        d = (self.facing - self.prev_facing + math.pi) % (2.0 * math.pi) - math.pi
        return self.prev_facing + d * a

    def character_matrices(self, alpha: float = 1.0) -> np.ndarray:
        """(N, 4, 4) model matrices (feet at the origin, +Z forward) of every character."""
        pos = self.character_positions(alpha)
        yaw = self.character_facing(alpha)
        return facing_matrices(pos, yaw)

    def _eye_ws(self) -> np.ndarray:
        i = self.player.row
        m = facing_matrix(self.bodies.position[i], float(self.facing[i]))
        return m[:3, :3] @ self.animation.eye_ms(0) + m[:3, 3]

    def character_views(self, alpha: float = 1.0) -> list[CharacterView]:
        """The animated characters to draw: their interpolated model matrices and their
        current poses (poses are not interpolated: a step is 1/60 s). The player's head is
        hidden in first person."""
        if self.animation is None:
            return []
        world = self.character_matrices(alpha)
        anim = self.animation
        views = []
        for row in range(min(len(anim), len(world))):
            hide = anim.head_joints_of(row) if row == self.player.row and self.camera.mode == FIRST_PERSON else ()
            js = anim.joints_ms(row)
            if row == self.player.row and self.player_joints_ms is not None:
                js = self.player_joints_ms          # the player's pose after aim IK
            views.append(CharacterView(world[row], js, hide, anim.model_of(row)))
        return views

    def snapshot(self) -> dict:
        """The simulation state as plain values (for determinism checks and debugging)."""
        b = self.bodies
        return {
            "step": self.steps,
            "position": b.position.copy(),
            "velocity": b.velocity.copy(),
            "vertical_speed": b.vertical_speed.copy(),
            "grounded": b.grounded.copy(),
            "facing": self.facing.copy(),
            "camera": (self.camera.yaw, self.camera.pitch, int(self.camera.mode), self.camera.distance),
            "eye": self.camera.current.eye.copy(),
        }


__all__ = ["CharacterView", "GameSession", "GameSettings", "SIM_DT", "wrap_angle"]
