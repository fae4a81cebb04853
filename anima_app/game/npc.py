"""Townsfolk: non-player characters walking the scene's named routes (issue 8, part 4).

    folk = add_townsfolk(session, 8)       # rows 1..8 of the session's CharacterBodies
    session.step(inp)                      # moves the player and every townsperson in one batch
    folk.params()                          # (speed (n,), pause (n,)) for the townsfolk animator

Each townsperson is a row of the session's :class:`~anima_app.physics.character.CharacterBodies`
(after the player's), moved by the same :class:`~anima_app.physics.character.CharacterController`
in the same ``move`` call as the player. Their brain, :class:`Townsfolk`, is batched over
all of them (numpy arrays with a leading townsperson axis; the only per-character Python is
the controller's rapier call):

1. **route following**: the next waypoint of the character's route; within ``ARRIVE`` metres
   (planar) it is reached, and the one after becomes the target (routes loop; a route that
   does not loop is walked back and forth);
2. **pauses**: a waypoint with a pause (the scene file's ``"pause": s``) is approached slowing
   down (``v <= sqrt(2 a d)``) so the character stops on it, and waited at for that long with
   the animator's ``pause`` set, which cross-fades the townsfolk animator into Idle; the walk
   then starts again at ``acceleration`` (the animator fades Idle back into Locomotion);
3. **speed**: the walking speed is the speed zone's while standing on one (the red, yellow and
   green platforms: 0.6, 1.4, 2.2 m/s), the character's own ``walk_speed`` elsewhere; the
   planar velocity approaches the wanted one at ``acceleration`` / ``deceleration``;
4. **facing** turns toward the direction of travel at ``turn_rate``;
5. **obstacles**: a grounded character pushing against something it does not climb (the 35 cm
   beam; rapier's autostep also stalls at times on the crates' seam) for ``BLOCKED_STEPS``
   steps without rising hops over it: up to the obstacle's top ahead and 15 cm more (at most
   ``jump_height``); one that makes no headway for
   ``GIVE_UP_S`` seconds goes on to the next waypoint (it never hangs);
6. gravity (:func:`~anima_app.physics.character.fall`) and landing as for the player.

The townsfolk do not collide with each other or with the player (the controller moves
capsules through the static scene only). Their animator parameters are the townsfolk
controller's (``scenes/animators/townsfolk.json``): ``speed`` (the planar speed of the last
move, m/s) and ``pause`` (resting at a waypoint).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..physics.character import ABOVE, GRAVITY, SIDES, CharacterBodies, fall, jump_speed

ARRIVE = 0.2            # a waypoint is reached within this (planar, m)
BLOCKED_STEPS = 6       # pushing against an obstacle this many steps: jump
GIVE_UP_S = 4.0         # no headway for this long: the next waypoint
ZONE_ABOVE, ZONE_BELOW = 0.3, 0.05   # as PhysicsWorld.speed_zone_at
HOP_PROBE = 0.4         # where the top of a blocking obstacle is looked for, ahead of the feet (m)
HOP_CLEARANCE = 0.15    # a hop clears that top by this much (m)


@dataclass(frozen=True)
class TownsfolkSpec:
    """One townsperson: its character (``scenes/characters/<model>.glb``), its route, the
    waypoint it starts on, its own walking speed off the zones (m/s)."""

    model: str
    route: str
    start: int = 0
    walk_speed: float = 1.2


# the authored townsfolk walk speeds (m/s; the old man slowest, the bandit brisk)
WALK_SPEED = {"townswoman": 1.2, "oldman": 0.8, "bandit": 1.5}

# the cast: an old man on red, a townswoman on yellow, a bandit on green, then both
# staircases, the obstacles, the uneven patch, the ramp, the ledge, the crates
CAST = (
    ("oldman", "platform_red"),
    ("townswoman", "platform_yellow"),
    ("bandit", "platform_green"),
    ("townswoman", "stairs_straight"),
    ("oldman", "stairs_turn"),
    ("bandit", "obstacles"),
    ("townswoman", "uneven"),
    ("bandit", "ramps"),
    ("oldman", "ledge"),
    ("townswoman", "boxes"),
)


def default_cast(n: int, scene=None) -> list[TownsfolkSpec]:
    """``n`` townsfolk: the :data:`CAST` in order, then again from other waypoints."""
    out = []
    for k in range(n):
        model, route = CAST[k % len(CAST)]
        lap = k // len(CAST)
        start = 0
        if scene is not None and lap and route in scene.routes:
            start = (lap * 2) % len(scene.routes[route].points)
        out.append(TownsfolkSpec(model, route, start, WALK_SPEED[model]))
    return out


class Townsfolk:
    """The brains of ``len(specs)`` townsfolk on rows ``rows`` of a session's bodies.

    Call :meth:`begin_step` before the controller's move (it writes the desired
    translations of the townsfolk rows into ``translations``) and :meth:`end_step` after.
    """

    def __init__(self, scene, specs, rows, facing=None, acceleration: float = 4.0, deceleration: float = 6.0,
                 turn_rate_deg: float = 360.0, jump_height: float = 0.5, gravity: float = GRAVITY, world=None):
        self.specs = tuple(specs)
        self.rows = np.asarray(rows, dtype=np.intp).reshape(-1)
        n = len(self.specs)
        if self.rows.shape[0] != n:
            raise ValueError(f"{n} townsfolk need {n} rows, got {self.rows.shape[0]}")
        self.n = n
        kmax = 1
        routes = []
        for k, sp in enumerate(self.specs):
            if sp.route not in scene.routes:
                known = ", ".join(sorted(scene.routes)) or "(none)"
                raise SceneError(None, "/routes", f"townsperson {k} ({sp.model}) walks route {sp.route!r}, "
                                                  f"which the scene does not have; its routes: {known}")
            r = scene.routes[sp.route]
            if len(r.points) < 2:
                raise SceneError(None, f"/routes/{sp.route}", "a route needs at least two waypoints")
            routes.append(r)
            kmax = max(kmax, len(r.points))
        self.routes = tuple(routes)
        self.points = np.zeros((n, kmax, 3))
        self.pauses = np.zeros((n, kmax))
        self.count = np.array([len(r.points) for r in routes], dtype=np.intp)
        self.loops = np.array([bool(r.loop) for r in routes])
        for k, r in enumerate(routes):
            self.points[k, :len(r.points)] = r.points
            self.pauses[k, :len(r.points)] = r.pauses
        start = np.array([sp.start % c for sp, c in zip(self.specs, self.count)], dtype=np.intp)
        self.target = (start + 1) % self.count
        self.direction = np.ones(n, dtype=np.intp)          # +1 / -1 (back along a non-looping route)
        self.pause_left = np.zeros(n)
        self.paused = np.zeros(n, dtype=bool)
        self.velocity = np.zeros((n, 2))
        self.walk_speed = np.array([sp.walk_speed for sp in self.specs], dtype=np.float64)
        self.speed_now = self.walk_speed.copy()             # the zone's while on one
        first = self.points[np.arange(n), start]
        to = self.points[np.arange(n), self.target] - first
        self.facing = np.arctan2(to[:, 0], to[:, 2]) if facing is None else np.asarray(facing, float).copy()
        self.accel, self.decel = float(acceleration), float(deceleration)
        self.turn_rate = math.radians(turn_rate_deg)
        self.gravity = float(gravity)
        self.jump_v = jump_speed(jump_height, gravity)
        self.jump_height = float(jump_height)
        self.world = world          # to size a hop to what is ahead (None: always jump_height)
        self.blocked = np.zeros(n, dtype=np.intp)
        self.no_headway = np.zeros(n)
        self.best_dist = np.full(n, np.inf)
        self.reached = np.zeros(n, dtype=np.intp)          # waypoints reached so far
        self.last_reached = np.full(n, -1, dtype=np.intp)  # the index of the last one
        self.jumps = np.zeros(n, dtype=np.intp)
        zones = list(scene.speed_zones)
        self._zone_lo = np.array([z.bounds_min for z in zones]).reshape(-1, 3)
        self._zone_hi = np.array([z.bounds_max for z in zones]).reshape(-1, 3)
        self._zone_speed = np.array([z.speed for z in zones], dtype=np.float64)
        self._ar = np.arange(n)

    @classmethod
    def start_positions(cls, scene, specs) -> np.ndarray:
        """(n, 3) feet where each townsperson starts: its start waypoint."""
        out = []
        for sp in specs:
            if sp.route not in scene.routes:
                raise SceneError(None, "/routes", f"no route {sp.route!r} in the scene")
            pts = scene.routes[sp.route].points
            out.append(pts[sp.start % len(pts)])
        return np.array(out, dtype=np.float64).reshape(-1, 3)

    # ---- per step ------------------------------------------------------------------------
    def zone_speeds(self, feet: np.ndarray) -> np.ndarray:
        """(n,) the speed zone's speed under each of ``feet`` (n, 3), NaN off the zones."""
        if not len(self._zone_speed):
            return np.full(feet.shape[0], np.nan)
        p = feet[:, None, :]
        lo, hi = self._zone_lo[None], self._zone_hi[None]
        inside = ((p[..., 0] >= lo[..., 0]) & (p[..., 0] <= hi[..., 0]) & (p[..., 2] >= lo[..., 2])
                  & (p[..., 2] <= hi[..., 2]) & (p[..., 1] >= lo[..., 1] - ZONE_BELOW)
                  & (p[..., 1] <= hi[..., 1] + ZONE_ABOVE))
        any_in = inside.any(axis=1)
        first = np.argmax(inside, axis=1)
        return np.where(any_in, self._zone_speed[first], np.nan)

    def _advance(self, k: np.ndarray) -> None:
        """Townsfolk ``k`` reached their target: the next one (pausing if it says so)."""
        if not k.size:
            return
        t = self.target[k]
        self.reached[k] += 1
        self.last_reached[k] = t
        pause = self.pauses[k, t]
        self.pause_left[k] = pause
        self.paused[k] = pause > 0.0
        c = self.count[k]
        d = self.direction[k]
        nxt = t + d
        loops = self.loops[k]
        wrap = loops & (nxt >= c)
        nxt = np.where(wrap, 0, nxt)
        # a non-looping route turns round at either end
        flip = ~loops & ((nxt >= c) | (nxt < 0))
        d = np.where(flip, -d, d)
        nxt = np.where(flip, t + d, nxt)
        self.direction[k] = d
        self.target[k] = nxt
        self.no_headway[k] = 0.0
        self.best_dist[k] = np.inf

    def begin_step(self, bodies: CharacterBodies, translations: np.ndarray, dt: float) -> None:
        """Steps 1-6: write the townsfolk's desired translations into ``translations`` (N, 3)
        (rows ``self.rows``); sets their vertical speed (gravity, jumps) in ``bodies``."""
        rows, ar = self.rows, self._ar
        state = bodies.state
        pos = state[rows, 0:3]
        grounded = state[rows, 10] != 0.0
        # 1. arrivals
        goal = self.points[ar, self.target]
        d = goal[:, [0, 2]] - pos[:, [0, 2]]
        dist = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
        self._advance(np.flatnonzero((dist < ARRIVE) & ~self.paused))
        # 2. pauses run down
        self.pause_left = np.where(self.paused, self.pause_left - dt, self.pause_left)
        self.paused &= self.pause_left > 0.0
        goal = self.points[ar, self.target]
        d = goal[:, [0, 2]] - pos[:, [0, 2]]
        dist = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
        # 3. the speed: the zone's, or the character's own; slowing into a pausing waypoint
        zs = self.zone_speeds(pos)
        self.speed_now = np.where(grounded, np.where(np.isnan(zs), self.walk_speed, zs), self.speed_now)
        stops = self.pauses[ar, self.target] > 0.0
        brake = np.sqrt(2.0 * self.decel * np.maximum(dist - 0.5 * ARRIVE, 0.0))
        speed = np.where(stops, np.minimum(self.speed_now, brake), self.speed_now)
        speed = np.where(self.paused, 0.0, speed)
        unit = d / np.maximum(dist, 1e-9)[:, None]
        want = unit * speed[:, None]
        # approach the wanted velocity (air: a quarter of it)
        v = self.velocity
        err = want - v
        en = np.sqrt(err[:, 0] * err[:, 0] + err[:, 1] * err[:, 1])
        faster = (want * want).sum(1) > (v * v).sum(1)
        rate = np.where(faster, self.accel, self.decel) * np.where(grounded, 1.0, 0.25) * dt
        step = np.where(en <= rate, 1.0, rate / np.maximum(en, 1e-12))
        v = v + err * step[:, None]
        self.velocity = v
        # 4. facing, toward the travel
        sp = np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1])
        travel = np.arctan2(v[:, 0], v[:, 1])
        dyaw = (travel - self.facing + math.pi) % (2.0 * math.pi) - math.pi
        turn = np.minimum(np.maximum(dyaw, -self.turn_rate * dt), self.turn_rate * dt)   # (np.clip: slower)
        self.facing = np.where(sp > 0.05, (self.facing + turn + math.pi) % (2.0 * math.pi) - math.pi, self.facing)
        # 5. blocked: jump; no headway: give up on the waypoint
        made = np.sqrt((state[rows, 3] ** 2) + (state[rows, 5] ** 2))
        flags = state[rows, 12].astype(np.intp)
        slow = grounded & (speed > 0.2) & (made < 0.3 * speed)
        pushing = slow & ((flags & SIDES) != 0) & (state[rows, 4] < 0.05)
        # slow but rising (autostep creeping up a riser) neither counts nor resets
        self.blocked = np.where(slow, np.where(pushing, self.blocked + 1, self.blocked), 0)
        vs = state[rows, 9].copy()
        jump = self.blocked >= BLOCKED_STEPS
        if self.jump_v > 0.0 and jump.any():
            vs[jump] = [self._hop_speed(pos[k], unit[k]) for k in np.flatnonzero(jump)]
            self.jumps[jump] += 1
            self.blocked[jump] = 0
        closer = dist < self.best_dist - 0.05
        self.best_dist = np.where(closer, dist, self.best_dist)
        self.no_headway = np.where(closer | self.paused, 0.0, self.no_headway + dt)
        self._advance(np.flatnonzero(self.no_headway > GIVE_UP_S))
        # 6. gravity
        dy, vs = fall(vs, dt, self.gravity)
        state[rows, 9] = vs
        translations[rows, 0] = v[:, 0] * dt
        translations[rows, 1] = dy
        translations[rows, 2] = v[:, 1] * dt

    def _hop_speed(self, feet, unit_xz) -> float:
        """Take-off speed of a hop over what blocks the way: up to its top (a ray down just
        beyond the capsule's front) and HOP_CLEARANCE more, at most ``jump_height``."""
        if self.world is None:
            return self.jump_v
        x, y, z = (float(v) for v in feet)
        ahead = HOP_PROBE
        top = self.world.ground_height(x + unit_xz[0] * ahead, z + unit_xz[1] * ahead, top=y + self.jump_height + 0.5)
        if top is None or top <= y:
            return self.jump_v
        return jump_speed(min(top - y + HOP_CLEARANCE, self.jump_height), self.gravity)

    def end_step(self, bodies: CharacterBodies) -> None:
        """Landing and ceilings stop the townsfolk's vertical speed."""
        rows = self.rows
        st = bodies.state
        vs = st[rows, 9]
        g = st[rows, 10] != 0.0
        above = (st[rows, 12].astype(np.intp) & ABOVE) != 0
        vs = np.where(g & (vs < 0.0), 0.0, vs)
        vs = np.where(above & (vs > 0.0), 0.0, vs)
        st[rows, 9] = vs

    def params(self, bodies: CharacterBodies) -> tuple[np.ndarray, np.ndarray]:
        """The townsfolk animator's parameters: ``speed`` (n,) planar speed of the last move
        (m/s), ``pause`` (n,) bool (resting at a waypoint)."""
        st = bodies.state
        rows = self.rows
        speed = np.sqrt(st[rows, 3] ** 2 + st[rows, 5] ** 2)
        return speed, self.paused.copy()


def add_townsfolk(session, n: int | None = None, specs=None) -> Townsfolk:
    """Add ``n`` townsfolk (:func:`default_cast`), or the given ``specs``, to a session as
    more rows of its bodies, standing on their start waypoints; returns their brain (also
    ``session.townsfolk``)."""
    if specs is None:
        specs = default_cast(int(n or 0), session.scene)
    specs = list(specs)
    starts = Townsfolk.start_positions(session.scene, specs)
    rows = [session.bodies.add(p) for p in starts]
    folk = Townsfolk(session.scene, specs, rows, world=session.world)
    session.attach_townsfolk(folk)
    return folk


__all__ = ["CAST", "Townsfolk", "TownsfolkSpec", "WALK_SPEED", "add_townsfolk", "default_cast"]
