"""``anima bench casts``: cost of the physics queries the foot IK and the controller make.

Ray casts and box casts straight down onto the test scene, from a fixed grid of points
over its walkable area (a foot-sized box, yawed by a fixed pseudo-random angle per point):
median microseconds per call of ``ray_cast``, ``box_cast``, ``box_cast_many`` (per cast),
``ground_height`` and ``speed_zone_at``, and of the bare rapier ``cast_shape`` call for
comparison (what the wrapper adds). Each figure is the median over ``--repeats`` batches.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from ..errors import AnimaError
from ..physics.world import CastResults, PhysicsWorld
from ..scene import load_scene
from .timing import format_table, repeat_timed

FOOT_HALF_EXTENTS = (0.05, 0.02, 0.12)  # a box about the size of a foot's toe or heel cast


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", default="scenes/test_scene.json", help="scene file")
    parser.add_argument("--points", type=int, default=400, help="casts per batch (a grid over the scene)")
    parser.add_argument("--repeats", type=int, default=30, help="timed batches per figure")


def _grid(scene, n: int) -> np.ndarray:
    """About n (x, z) points on a regular grid over the non-ground elements' footprint."""
    lo = np.full(2, np.inf)
    hi = np.full(2, -np.inf)
    for e in scene.elements:
        if e.name == "ground" or not e.has_collider:
            continue
        a, b = e.bounds
        lo, hi = np.minimum(lo, a[[0, 2]]), np.maximum(hi, b[[0, 2]])
    k = max(2, int(math.sqrt(n)))
    xs, zs = np.meshgrid(np.linspace(lo[0], hi[0], k), np.linspace(lo[1], hi[1], k))
    return np.stack([xs.ravel(), zs.ravel()], axis=1)


def run(args: argparse.Namespace) -> dict:
    if args.points < 4 or args.repeats < 1:
        raise AnimaError("anima bench casts: --points must be >= 4 and --repeats >= 1")
    scene = load_scene(args.scene)
    world = PhysicsWorld.from_scene(scene)
    xz = _grid(scene, args.points)
    N = xz.shape[0]
    rng = np.random.default_rng(7)
    yaw = rng.uniform(-math.pi, math.pi, N)
    centers = np.stack([xz[:, 0], np.full(N, 2.5), xz[:, 1]], axis=1)
    rotations = np.stack([np.zeros(N), np.sin(0.5 * yaw), np.zeros(N), np.cos(0.5 * yaw)], axis=1)
    down = (0.0, -1.0, 0.0)
    mask = world.mask()
    C, Q = centers.tolist(), rotations.tolist()
    out = CastResults(N)
    feet = [(x, 0.45, z) for x, z in xz.tolist()]

    def rays():
        for c in C:
            world.ray_cast(c, down, 5.0, mask)

    def boxes():
        for c, q in zip(C, Q):
            world.box_cast(c, FOOT_HALF_EXTENTS, q, down, 5.0, mask)

    def boxes_many():
        world.box_cast_many(centers, FOOT_HALF_EXTENTS, rotations, down, 5.0, mask, out=out)

    qp, shape = world.query_pipeline, world.box_shape(FOOT_HALF_EXTENTS)
    opts, filt = world._cast_options(5.0), world.query_filter(mask)

    def raw_boxes():
        for c, q in zip(C, Q):
            qp.cast_shape((c, q), down, shape, opts, filt)

    def heights():
        for x, z in xz.tolist():
            world.ground_height(x, z)

    def zones():
        for p in feet:
            world.speed_zone_at(p)

    timed = {
        "ray_cast_us": rays,
        "box_cast_us": boxes,
        "box_cast_many_us": boxes_many,
        "rapier_cast_shape_us": raw_boxes,
        "ground_height_us": heights,
        "speed_zone_at_us": zones,
    }
    figures: dict[str, float | int] = {"casts_per_batch": N, "colliders": len(world.handles)}
    rows = []
    for key, fn in timed.items():
        per_call = np.median(repeat_timed(fn, repeats=args.repeats)) / N * 1e6
        figures[key] = float(per_call)
        rows.append([key.removesuffix("_us"), float(per_call)])
    boxes_many()
    figures["box_hit_fraction"] = float(out.hit.mean())
    figures["foot_ik_6_box_casts_us"] = 6 * figures["box_cast_many_us"]
    figures["wrapper_overhead_us"] = figures["box_cast_many_us"] - figures["rapier_cast_shape_us"]
    print(f"scene {scene.name}: {N} casts per batch, median of {args.repeats} batches")
    print(format_table(["query", "median us per call"], rows))
    print(
        f"6 box casts (one character's foot IK, batched): {figures['foot_ik_6_box_casts_us']:.1f} us; "
        f"the bare rapier call is {figures['rapier_cast_shape_us']:.1f} us of each cast"
    )
    return figures
