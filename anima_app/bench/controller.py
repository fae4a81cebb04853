"""``anima bench controller``: cost of a character controller move on the test scene.

1, 10 and 50 characters (``--counts``) walk at 1.4 m/s under gravity for ``--steps`` fixed
60 Hz steps, in two scenarios:

- ``open``: circles on the open sand between the obstacles (the controller's own cost);
- ``routes``: the scene's NPC routes, spread over the routes and along them: up and down
  the stairs, over the obstacles and ramps, along the platforms, across the uneven patch.

Each step moves all of them with one ``CharacterController.move`` call; the figure is the
median (and p95) over the steps of that call's time divided by the number of characters:
microseconds per character move, everything included (rapier's ``move_shape``, the ground
ray, the step probes and redone moves, reading and writing the state arrays). For comparison
the same start poses and translations go through a bare rapier ``move_shape``
(``rapier_move_shape_us``); the difference is what the wrapper adds. The target is at most
25 us per move. Rapier's own cost depends much on what is under the capsule (a box: ~7-9 us,
a staircase's compound of boxes: ~12-15 us, the uneven patch's triangle mesh: ~150-200 us:
about 1 us per triangle under the capsule for each of the move's casts and contact tests).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from ..errors import AnimaError
from ..physics.character import CharacterBodies, CharacterController, ControllerSettings, fall
from ..physics.world import PhysicsWorld
from ..scene import load_scene
from .timing import format_table

DT = 1.0 / 60.0
SPEED = 1.4
TARGET_US = 25.0


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", default="scenes/test_scene.json", help="scene file")
    parser.add_argument("--counts", default="1,10,50", help="numbers of characters (comma-separated)")
    parser.add_argument("--steps", type=int, default=600, help="timed steps per count")


class RouteWalkers:
    """N characters walking the scene's routes (a plain waypoint follower for the bench)."""

    def __init__(self, scene, n: int):
        routes = [r for r in scene.routes.values()] or None
        if routes is None:
            raise AnimaError("anima bench controller: the scene has no routes to walk")
        self.paths = []
        self.target = np.zeros(n, int)
        self.stuck = np.zeros(n, int)
        starts = []
        for k in range(n):
            route = routes[k % len(routes)]
            pts = np.asarray(route.points, float)
            j = (k // len(routes)) % len(pts)
            self.paths.append(pts)
            starts.append(pts[j])
            self.target[k] = (j + 1) % len(pts)
        self.starts = np.array(starts)

    def translations(self, bodies: CharacterBodies) -> np.ndarray:
        n = len(bodies)
        goal = np.array([self.paths[k][self.target[k]] for k in range(n)])
        d = goal[:, [0, 2]] - bodies.position[:, [0, 2]]
        dist = np.linalg.norm(d, axis=1)
        moving = np.linalg.norm(bodies.velocity[:, [0, 2]], axis=1) > 0.3 * SPEED
        self.stuck = np.where(moving, 0, self.stuck + 1)
        advance = (dist < 0.3) | (self.stuck > 120)        # arrived, or blocked for 2 s
        for k in np.flatnonzero(advance):
            self.target[k] = (self.target[k] + 1) % len(self.paths[k])
            self.stuck[k] = 0
        step = np.minimum(dist, SPEED * DT)
        unit = d / np.maximum(dist, 1e-9)[:, None]
        dy, vy = fall(bodies.vertical_speed, DT)
        bodies.vertical_speed[:] = vy
        return np.column_stack((unit[:, 0] * step, dy, unit[:, 1] * step))


class CircleWalkers:
    """N characters walking circles (radius 1.5 m) on the open sand south of the spawn."""

    def __init__(self, n: int):
        k = int(math.ceil(math.sqrt(n)))
        gx, gz = np.meshgrid(np.linspace(-2.0, 2.0, k), np.linspace(-8.0, -3.0, k))
        self.centres = np.column_stack((gx.ravel(), gz.ravel()))[:n]
        self.phase = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        self.starts = np.column_stack((self.centres[:, 0] + 1.5 * np.cos(self.phase), np.zeros(n),
                                       self.centres[:, 1] + 1.5 * np.sin(self.phase)))

    def translations(self, bodies: CharacterBodies) -> np.ndarray:
        self.phase = self.phase + SPEED / 1.5 * DT
        dy, vy = fall(bodies.vertical_speed, DT)
        bodies.vertical_speed[:] = vy
        s = SPEED * DT
        return np.column_stack((-np.sin(self.phase) * s, dy, np.cos(self.phase) * s))


def _measure(world, walkers, n: int, steps: int) -> dict:
    ctl = CharacterController(world, ControllerSettings())
    bodies = CharacterBodies()
    for p in walkers.starts:
        bodies.add(p)
    # settle onto the ground, then time
    for _ in range(30):
        ctl.move(bodies, walkers.translations(bodies), DT)
        bodies.land()
    per_move = np.empty(steps)
    bare = np.empty(steps)
    probes0, redone0, rays0 = ctl.probes, ctl.redone, ctl.rays
    travelled = 0.0
    # the bare rapier call on the same inputs (no events, no probes, no state arrays), timed
    # in the same step just after the controller's move: the move itself is timed first, on
    # the caches the rest of the step left (a bare call just before it warmed them and made
    # the move look 1.3 to 2 times cheaper than it is); the bare call gets the warm ones
    move_shape, qp, shape, cy, filt = ctl.rapier.move_shape, world.query_pipeline, ctl.shape, ctl.center_y, ctl.filter
    rot = (0.0, 0.0, 0.0, 1.0)
    for i in range(steps):
        tr = walkers.translations(bodies)
        start = bodies.position.copy()
        trl = tr.tolist()
        grounded = bodies.grounded.tolist()
        poses = [((x, y + cy, z), rot) for x, y, z in start.tolist()]
        # the same gravity-step rule as the controller's, so rapier gets the same input
        trl = [(dx, 0.0 if g and -0.01 < dy < 0.0 else dy, dz) for (dx, dy, dz), g in zip(trl, grounded)]
        t0 = time.perf_counter()
        ctl.move(bodies, tr, DT)
        per_move[i] = (time.perf_counter() - t0) / n
        t0 = time.perf_counter()
        for pose, d in zip(poses, trl):
            move_shape(DT, None, None, qp, shape, pose, d, filt)
        bare[i] = (time.perf_counter() - t0) / n
        bodies.land()
        travelled += float(np.linalg.norm(bodies.position - start, axis=1).sum())
    moves = steps * n
    return {
        "median_us": float(np.median(per_move) * 1e6),
        "p95_us": float(np.percentile(per_move, 95) * 1e6),
        "rapier_move_shape_us": float(np.median(bare) * 1e6),
        "wrapper_us": float((np.median(per_move) - np.median(bare)) * 1e6),
        "rays_per_move": (ctl.rays - rays0) / moves,
        "probes_per_move": (ctl.probes - probes0) / moves,
        "redone_per_move": (ctl.redone - redone0) / moves,
        "metres_per_move": travelled / moves,
    }


def run(args: argparse.Namespace) -> dict:
    try:
        counts = [int(c) for c in str(args.counts).split(",") if c.strip()]
    except ValueError:
        raise AnimaError(f"anima bench controller: --counts must be integers, got {args.counts!r}") from None
    if not counts or min(counts) < 1 or max(counts) > 10000 or args.steps < 10:
        raise AnimaError("anima bench controller: --counts 1..10000 each, --steps >= 10")
    scene = load_scene(args.scene)
    world = PhysicsWorld.from_scene(scene)
    figures: dict = {"target_us": TARGET_US}
    rows = []
    for scenario in ("open", "routes"):
        for n in counts:
            walkers = CircleWalkers(n) if scenario == "open" else RouteWalkers(scene, n)
            f = _measure(world, walkers, n, args.steps)
            figures[f"{scenario}_{n}"] = f
            rows.append([scenario, n, f["median_us"], f["p95_us"], f["rapier_move_shape_us"], f["wrapper_us"],
                         f["rays_per_move"], f["probes_per_move"], f["redone_per_move"]])
    open_worst = max(figures[f"open_{n}"]["median_us"] for n in counts)
    figures["median_us"] = open_worst
    figures["meets_target"] = bool(open_worst <= TARGET_US)
    figures["wrapper_us"] = max(figures[f"{sc}_{n}"]["wrapper_us"] for sc in ("open", "routes") for n in counts)
    print(format_table(["scenario", "characters", "us/move", "p95", "bare rapier", "wrapper", "rays/move",
                        "probes/move", "redone/move"], rows))
    verdict = "meets" if open_worst <= TARGET_US else "misses"
    print(f"open ground: worst median {open_worst:.1f} us per character move ({verdict} the {TARGET_US:.0f} us "
          f"target); the wrapper adds at most {figures['wrapper_us']:.1f} us to rapier's move_shape")
    return figures


__all__ = ["run", "configure", "RouteWalkers", "CircleWalkers"]
