"""``anima bench animator``: microseconds per character per animator update.

Runs ``scenes/animators/player.json`` (3 layers) for N characters on one clip bank and
times ``AnimatorGroup.update`` (state machine, blend trees, sampling, blending, curves and
local->model of every joint). Characters get different parameters (speeds from standing
to sprinting, forward, backward, sideways and diagonal; some aim with one hand) so that
2 to 4 clips are active each; with ``--params moving`` (the default) every character's
velocity also drifts a little every frame, so nothing can be cached between frames.

The character is ``scenes/characters/cowboy.glb`` when it and its loader exist, otherwise
the synthetic humanoid of ``anim.synthetic`` (49 bones, the player's 11 clips).
Figures: median over repeats of (time of ``--frames`` updates) / frames / N, with p95, in
wall-clock time and in CPU time of this process (``time.process_time``: the same work minus
the time the process waited for a core, which on a shared, oversubscribed machine is most
of the difference; both are printed).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ..errors import AnimaError
from .timing import format_table


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n", default="1,10,100,1000", help="comma-separated character counts")
    parser.add_argument("--frames", type=int, default=60, help="updates per timed repeat")
    parser.add_argument("--repeats", type=int, default=15, help="timed repeats per N (median reported)")
    parser.add_argument(
        "--params",
        choices=("moving", "steady"),
        default="moving",
        help="moving: velocities drift every frame; steady: set once",
    )
    parser.add_argument(
        "--character",
        default="auto",
        help="auto (cowboy if present, else synthetic), synthetic, or a .glb path",
    )
    parser.add_argument("--controller", default="animators/player.json", help="controller file")


def load_character(spec: str = "auto"):
    """(skeleton, clips, label) of the benchmark character."""
    from ..anim import synthetic
    from ..resources import scene_path

    if spec != "synthetic":
        path = scene_path("characters/cowboy.glb") if spec == "auto" else scene_path(spec)
        try:
            from ..assets.gltf import load_gltf  # issue 4's loader
        except ImportError:
            load_gltf = None
        if load_gltf is not None and path.exists():
            model = load_gltf(path)
            return model.skeleton, list(model.clips), str(path.name)
        if spec != "auto":
            from ..errors import AnimaError

            raise AnimaError(f"cannot load character {spec!r} (missing file or glTF loader)")
    sk = synthetic.humanoid_skeleton()
    return sk, synthetic.player_clips(sk), "synthetic humanoid"


def player_parameters(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """Varied, deterministic player parameters for n characters."""
    rng = np.random.default_rng(seed)
    speed = rng.choice([0.0, 0.6, 1.0, 1.4, 2.2, 3.0, 4.0], size=n)
    if n >= 1:
        speed[0] = 1.2  # N = 1: a moving, blended character
    ang = rng.choice([0.0, 0.0, 0.0, np.pi / 4, -np.pi / 4, np.pi / 2, -np.pi / 2, np.pi], size=n)
    ang[0] = np.pi / 5
    aim_left = rng.random(n) < 0.25
    aim_right = rng.random(n) < 0.35
    aim_right[0] = True
    return {
        "speed": speed,
        "velocity_x": speed * np.sin(ang),
        "velocity_z": speed * np.cos(ang),
        "aim_left": aim_left,
        "aim_right": aim_right,
    }


def _apply(group, p: dict[str, np.ndarray]) -> None:
    group.set_float("speed", p["speed"])
    group.set_float("velocity_x", p["velocity_x"])
    group.set_float("velocity_z", p["velocity_z"])
    group.set_bool("aim_left", p["aim_left"])
    group.set_bool("aim_right", p["aim_right"])


def _loadavg() -> float | None:
    try:
        import os

        return float(os.getloadavg()[0])
    except (OSError, AttributeError):
        return None


def active_clips(group) -> float:
    """Mean number of (clip, time) samples per character in the last update."""
    return float(group.last_sample_count) / group.n


def run(args: argparse.Namespace) -> dict:
    from ..anim.animator import AnimatorGroup
    from ..anim.bank import ClipBank
    from ..anim.controller import AnimatorDef
    from ..resources import scene_path

    try:
        counts = [int(x) for x in str(args.n).split(",") if x.strip()]
    except ValueError:
        raise AnimaError(f"--n: expected comma-separated whole numbers of characters, got {args.n!r}") from None
    if not counts or not all(1 <= c <= 100_000 for c in counts):
        raise AnimaError(f"--n: 1..100000 characters each, got {args.n!r}")
    if args.frames < 1 or args.repeats < 1:
        raise AnimaError(f"--frames and --repeats must be >= 1, got {args.frames} and {args.repeats}")
    skeleton, clips, label = load_character(args.character)
    bank = ClipBank.build(clips, skeleton)
    defn = AnimatorDef.load(scene_path(args.controller))
    dt = 1.0 / 60.0
    rows = []
    figures: dict = {
        "character": label,
        "joints": skeleton.num_joints,
        "layers": len(defn.layers),
        "params": args.params,
        "frames": args.frames,
        "repeats": args.repeats,
        "results": {},
    }
    for n in counts:
        group = AnimatorGroup(defn, bank, n)
        p = player_parameters(n)
        _apply(group, p)
        for _ in range(90):  # settle: leave the default state, finish fades, ease layers in
            group.update(dt)
        drift = np.random.default_rng(1).normal(size=(args.frames, n, 2)) * 0.02
        vx, vz = p["velocity_x"].copy(), p["velocity_z"].copy()
        col_x = group.parameter_column("velocity_x")
        col_z = group.parameter_column("velocity_z")
        col_s = group.parameter_column("speed")
        moving = args.params == "moving"
        samples = []
        cpu = []
        counts_active = []
        for rep in range(args.repeats + 2):
            c0 = time.process_time()
            t0 = time.perf_counter()
            for f in range(args.frames):
                if moving:
                    d = drift[f]
                    s = 1.0 if f % 2 == 0 else -1.0  # drift back and forth: parameters stay in range
                    px = group.params[:, col_x]
                    pz = group.params[:, col_z]
                    px += s * d[:, 0]
                    pz += s * d[:, 1]
                    np.hypot(px, pz, out=group.params[:, col_s])
                group.update(dt)
            el = time.perf_counter() - t0
            ce = time.process_time() - c0
            if rep >= 2:  # two warm-up repeats
                samples.append(el / args.frames / n * 1e6)
                cpu.append(ce / args.frames / n * 1e6)
                counts_active.append(active_clips(group))
        group.params[:, col_x] = vx
        group.params[:, col_z] = vz
        s = np.asarray(samples)
        med, p95 = float(np.median(s)), float(np.percentile(s, 95))
        act = float(np.mean(counts_active))
        cmed = float(np.median(cpu))
        rows.append([n, med, p95, cmed, med * n / 1000.0, act])
        figures["results"][str(n)] = {
            "us_per_char_median": med,
            "us_per_char_p95": p95,
            "cpu_us_per_char_median": cmed,
            "ms_per_update": med * n / 1000.0,
            "samples_per_char": act,
        }
    print(
        f"animator update, {label}: {skeleton.num_joints} joints, {len(defn.layers)} layers "
        f"({args.controller}), params {args.params}, {args.frames} frames x {args.repeats} repeats"
    )
    print(format_table(["N", "us/char (median)", "us/char (p95)", "cpu us/char (median)", "ms/update",
                        "clips/char"], rows))
    figures["load_average"] = _loadavg()
    return figures
