"""``anima bench footik``: how well each foot-IK method grounds the player, and what it costs.

The player (the cowboy, ``animators/player.json``) is driven headless through a
:class:`~anima_app.game.session.GameSession` by a deterministic route driver (the camera
turns toward the next waypoint, W is held, pauses stand still), over the scenarios below.
The session's :class:`~anima_app.game.animation.CharacterAnimation` has one row per method
(none, raycast, thesis, full), all on the player's body: the same parameters, the same world
matrix, the same controller pops, so the four methods see exactly the same frames.

Scenarios (the scene's routes and points): up and down both staircases, across the
obstacles, the uneven patch and the ramps, onto the ledge and down its drop, standing still
at the ledge's edge, along and standing across the two boxes, each coloured platform, and
standing in Idle on flat and on uneven ground.

Measured against the true collision geometry (rays straight down at each sole sample point
of the mesh's footprint, :mod:`anima_app.anim.grounding`), per method:

- stance-foot sole-to-ground gap (a foot is in stance while the character is grounded and
  its IK weight curve is <= 0.05, and the IK is not stepping it from where it let go, see
  ``FootIK.stepping``): mean, p95 of |gap|, and the deepest penetration;
- planted-foot slide: per run of planted frames (stance, and the sole within 2 cm of the
  ground: a foot the IK lifts to step is not sliding), the largest horizontal travel of the sole's centre
  (median, p95, max over the runs; and over the runs in which the character did not turn
  more than 20 degrees: the clips have no steps for turning on the spot);
- the hips' jump: the largest change, from one 1/60 s frame to the next, of how far the
  hips' world height moves in a frame (a pop of d shows as d; climbing stairs steadily, at
  whatever speed, as about 0), and the largest move in one frame (``hips_step_max_cm``);
- the distance between the knees in Idle (the smallest over the Idle frames), flat and uneven;
- foot-IK time per character per frame (median of the solve with one character, and with
  1, 2, 3, 4, 9, 32, 100 and ``--batch`` characters in one group replaying the recorded
  stairs frames: ``timing``, wall and thread CPU: the game solves its 9 in one; and the same 9
  as one FootIK per model, 1 + 2 + 3 + 3: ``game_groups``), and casts per foot per frame.

It prints a table, writes ``--plot`` (PNG: the left foot's lowest sole point against the
ground under it on the stairs route, one line per method) and with ``--json`` prints the
figures as one JSON object last.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass

import numpy as np

from ..anim.foot_casts import FootCaster
from ..anim.foot_ik import FootIK
from ..anim.foot_ik_settings import METHODS
from ..anim.grounding import ground_under, sole_gap, stance_slides, summarize
from ..anim.leg_rig import SoleModel
from ..anim.pose import Pose
from ..errors import AnimaError
from ..game.animation import CharacterAnimation
from ..game.camera import CameraSettings
from ..game.player import wrap_angle
from ..game.session import SIM_DT, GameSession
from ..input import InputState
from ..physics.world import PhysicsWorld
from ..scene import load_scene
from .timing import format_table

STANCE_CURVE = 0.05
PLANTED_GAP = 0.02  # m: a stance foot is planted (for the slide) while its sole is this near the ground
SETTLE = 10  # frames at the start of a scenario left out of the figures
TARGETS = {"gap_mean_cm": 0.5, "gap_p95_cm": 1.5, "penetration_cm": 1.0, "slide_cm": 1.0, "hips_jump_cm": 1.5,
           "us_per_char": 40.0}


@dataclass(frozen=True)
class Scenario:
    name: str
    waypoints: tuple  # ((x, y, z), pause s), ... ; one waypoint: stand there
    yaw_deg: float | None = None  # start facing (None: toward the second waypoint)
    stand: float = 0.0  # seconds to stand at a one-point scenario


def scenarios(scene) -> list[Scenario]:
    P = scene.points
    R = scene.routes

    def route(name, idx):
        r = R[name]
        return tuple((tuple(float(v) for v in r.points[i]), float(r.pauses[i])) for i in idx)

    def pt(name):
        return tuple(float(v) for v in P[name])

    return [
        Scenario("stairs_straight", route("stairs_straight", [0, 1, 2])),
        Scenario("stairs_turn", route("stairs_turn", [0, 1, 2])),
        Scenario("obstacles", route("obstacles", [0, 1])),
        Scenario("uneven", route("uneven", [0, 1, 2])),
        Scenario("ramps", route("ramps", [0, 1, 0])),
        Scenario("ledge", route("ledge", [0, 1, 2, 3])),
        Scenario("ledge_edge", ((pt("ledge_edge"), 0.0),), yaw_deg=90.0, stand=3.0),
        Scenario("boxes", route("boxes", [0, 1])),
        Scenario("boxes_across", (((6.0, 0.2, 0.0), 0.0),), yaw_deg=180.0, stand=3.0),
        Scenario("platform_red", route("platform_red", [0, 1, 2, 3])),
        Scenario("platform_yellow", route("platform_yellow", [0, 1, 2, 3])),
        Scenario("platform_green", route("platform_green", [0, 1, 2, 3])),
        Scenario("idle_flat", ((pt("plaza"), 0.0),), yaw_deg=180.0, stand=7.0),
        Scenario("idle_uneven", ((pt("uneven_center"), 0.0),), yaw_deg=45.0, stand=7.0),
    ]


class RouteDriver:
    """Input for a session along waypoints: the look turns toward the next waypoint (at
    most ``max_turn_deg`` per step), W is held until it is within ``reach`` m, then the
    waypoint's pause is stood out. ``done`` once the last waypoint is reached."""

    def __init__(self, session: GameSession, waypoints, reach: float = 0.3, max_turn_deg: float = 6.0,
                 stand: float = 0.0):
        self.session = session
        self.wp = [(np.asarray(p, dtype=np.float64), float(pause)) for p, pause in waypoints]
        self.j = 1 if len(self.wp) > 1 else len(self.wp)
        self.reach = reach
        self.max_turn = math.radians(max_turn_deg)
        self.k = math.radians(CameraSettings().mouse_deg_per_px)
        self.pause_left = self.wp[0][1] if len(self.wp) > 1 else stand
        self.done = False
        self.blocked = False  # gave up: no progress toward the waypoint for 3 s
        self._best = math.inf
        self._since = 0

    def state(self, step: int) -> InputState:
        s = self.session
        if self.pause_left > 0.0:
            self.pause_left -= s.dt
            return InputState(step=step)
        if self.j >= len(self.wp):
            self.done = True
            return InputState(step=step)
        target, pause = self.wp[self.j]
        pos = s.player_position
        d = target[[0, 2]] - pos[[0, 2]]
        dist = float(np.hypot(*d))
        if dist < self.reach:
            self.j += 1
            self.pause_left = pause
            self._best, self._since = math.inf, 0
            return InputState(step=step)
        if dist < self._best - 0.05:
            self._best, self._since = dist, 0
        else:
            self._since += 1
            if self._since * s.dt > 3.0:
                self.done = self.blocked = True
                return InputState(step=step)
        want = math.atan2(d[0], d[1])
        turn = max(-self.max_turn, min(self.max_turn, wrap_angle(want - s.camera.yaw)))
        return InputState(step=step, keys=frozenset({"W"}), mouse_delta=(-turn / self.k, 0.0))


class MethodRows(CharacterAnimation):
    """One row per method, every row on the player's body (row 0 of the session)."""

    def __init__(self, world, model: str, animator: str, methods=METHODS):
        super().__init__(world)
        self.methods = tuple(methods)
        for m in self.methods:
            self.add(model, animator, method=m)

    def apply(self, row, params) -> None:
        for r in range(len(self)):
            super().apply(r, params)

    def update(self, dt, world=None, step_dy=None) -> None:
        n = len(self)
        if world is not None:
            world = np.repeat(np.asarray(world, dtype=np.float64).reshape(-1, 4, 4)[:1], n, axis=0)
        if step_dy is not None:
            step_dy = np.repeat(np.asarray(step_dy, dtype=np.float64).reshape(-1)[:1], n)
        super().update(dt, world, step_dy)


class _Recorder:
    """Per method and frame: gaps, stance, sole centres, hips height, knee distance, IK time."""

    def __init__(self, anim: MethodRows, sole: SoleModel, rig, world: PhysicsWorld, keep_fk: bool):
        self.anim = anim
        self.sole = sole
        self.rig = rig
        self.world = world
        self.caster = FootCaster(world)
        self.rows: dict[str, list] = {m: [] for m in anim.methods}
        self.fk: list = []
        self.keep_fk = keep_fk

    def frame(self, session: GameSession, scenario: str, t: int) -> None:
        anim = self.anim
        W = session.character_matrices(1.0)[0]
        grounded = bool(session.bodies.grounded[0])
        g, _ = anim.animator(0)
        left = g.curve(anim.settings(0).leftWeightCurve)
        right = g.curve(anim.settings(0).rightWeightCurve)
        state = g.state_name(0)
        if self.keep_fk:
            lp = g.local_pose
            self.fk.append((g.model_matrices[0].copy(), lp.translations[0].copy(), lp.rotations[0].copy(),
                            lp.scales[0].copy(), W.copy(), np.array([left[0], right[0]]),
                            float(session.bodies.step_dy[0]), anim.ik_weight(0)))
        for r, m in enumerate(anim.methods):
            mm = anim.joints_ms(r)
            pts = self.sole.world_points(mm[None], W[None])[0]  # (2, P, 3)
            ground = ground_under(self.world, pts, caster=self.caster)
            gap = sole_gap(pts, ground)
            low = np.argmin(pts[..., 1] - ground, axis=1)
            centre = pts.mean(axis=1)[:, [0, 2]]
            hips = (W[:3, :3] @ mm[self.rig.hips, :3, 3] + W[:3, 3])[1]
            knees = (mm[self.rig.lower, :3, 3] @ W[:3, :3].T) + W[:3, 3]
            ik = anim.foot_ik(r)
            stepping = ik[0].stepping[ik[1]] if ik is not None else np.zeros(2, dtype=bool)
            us = ik[0].last_seconds * 1e6 if ik is not None else 0.0
            casts = ik[0].casts if ik is not None else 0
            self.rows[m].append({
                "scenario": scenario, "t": t, "grounded": grounded,
                "stance": np.array([grounded and left[0] <= STANCE_CURVE and anim.ik_weight(r) >= 1.0,
                                    grounded and right[0] <= STANCE_CURVE and anim.ik_weight(r) >= 1.0])
                & ~stepping,
                "gap": gap, "centre": centre, "hips": hips, "knee_d": float(np.linalg.norm(knees[0] - knees[1])),
                "idle": state == "Idle", "us": us, "casts": casts, "yaw": float(session.facing[0]),
                "sole_y": pts[0, low[0], 1], "ground_y": ground[0, low[0]],
            })


def _figures(rows: list[dict]) -> dict:
    gaps, slides, jumps, steps_, straight = [], [], [], [], []
    by_scn: dict[str, list[dict]] = {}
    for r in rows:
        by_scn.setdefault(r["scenario"], []).append(r)
    knee = {}
    per_scn = {}
    for name, rs in by_scn.items():
        rs = rs[SETTLE:]
        if not rs:
            continue
        st = np.array([r["stance"] for r in rs])
        gp = np.array([r["gap"] for r in rs])
        g = gp[st]
        gaps.append(g)
        per_scn[name] = {"gap_mean_cm": float(np.nanmean(g)) * 100 if len(g) else math.nan,
                         "gap_mean_abs_cm": float(np.nanmean(np.abs(g))) * 100 if len(g) else math.nan,
                         "deepest_cm": float(np.nanmin(g)) * 100 if len(g) else math.nan}
        cen = np.array([r["centre"] for r in rs])
        yaw = np.unwrap(np.array([r["yaw"] for r in rs]))
        planted = st & (np.abs(gp) <= PLANTED_GAP)  # slides count only while the sole is on the ground
        for k in range(2):
            slides.append(stance_slides(cen[:, k], planted[:, k]))
            # the same stances, without those in which the character turned more than 20 degrees
            # (turning on the spot: the clips have no steps for it, so a planted foot must give)
            keep = []
            i = 0
            while i < len(planted):
                if not planted[i, k]:
                    i += 1
                    continue
                j = i
                while j + 1 < len(planted) and planted[j + 1, k]:
                    j += 1
                if j > i:
                    keep.append(np.ptp(yaw[i:j + 1]) <= np.radians(20.0))
                i = j + 1
            straight.append(slides[-1][np.array(keep, dtype=bool)] if keep else np.zeros(0))
        hips = np.array([r["hips"] for r in rs])
        if len(hips) > 2:
            dh = np.diff(hips)
            jumps.append(np.max(np.abs(np.diff(dh))))  # the per-frame motion changing at once
            steps_.append(np.max(np.abs(dh)))
            per_scn[name]["hips_jump_cm"] = float(jumps[-1]) * 100
        idle = np.array([r["idle"] for r in rs])
        if name.startswith("idle") and np.any(idle):
            kd = np.array([r["knee_d"] for r in rs])[idle]
            knee[name] = {"min_cm": float(kd.min() * 100), "mean_cm": float(kd.mean() * 100)}
    g = np.concatenate(gaps) if gaps else np.zeros(0)
    sgap = summarize(g)
    sl = np.concatenate(slides) if slides else np.zeros(0)
    ss = np.concatenate(straight) if straight else np.zeros(0)
    us = np.array([r["us"] for r in rows])
    casts = np.array([r["casts"] for r in rows])
    return {
        "gap_mean_cm": sgap["mean"] * 100, "gap_p95_cm": sgap["p95_abs"] * 100,
        "gap_mean_abs_cm": float(np.nanmean(np.abs(g))) * 100 if len(g) else math.nan,
        "penetration_cm": max(0.0, -sgap["min"]) * 100, "float_max_cm": sgap["max"] * 100,
        "stance_frames": sgap["n"],
        "slide_median_cm": float(np.median(sl) * 100) if len(sl) else math.nan,
        "slide_p95_cm": float(np.percentile(sl, 95) * 100) if len(sl) else math.nan,
        "slide_max_cm": float(np.max(sl) * 100) if len(sl) else math.nan, "stances": int(len(sl)),
        "slide_no_turn_p95_cm": float(np.percentile(ss, 95) * 100) if len(ss) else math.nan,
        "slide_no_turn_max_cm": float(np.max(ss) * 100) if len(ss) else math.nan, "stances_no_turn": int(len(ss)),
        "hips_jump_cm": float(np.max(jumps) * 100) if jumps else math.nan,
        "hips_step_max_cm": float(np.max(steps_) * 100) if steps_ else math.nan,
        "knee_idle": knee,
        "us_per_char": float(np.median(us)), "us_p95": float(np.percentile(us, 95)),
        "casts_per_foot": float(np.mean(casts) / 2.0),
        "by_scenario": per_scn,
    }


def _batch_timing(rig, world, settings, fk: list, n: int, frames: int) -> dict:
    """Foot IK of ``n`` characters at once (method full), each replaying the recorded frames
    from its own offset: microseconds per character per frame, median over the frames."""
    if not fk or n < 1:
        return {}
    T = len(fk)
    ik = FootIK(rig, world, [settings.copy() for _ in range(n)], method="full")
    J = fk[0][0].shape[0]
    mm = np.zeros((n, J, 4, 4))
    tr, ro, sc = np.zeros((n, J, 3)), np.zeros((n, J, 4)), np.zeros((n, J, 3))
    W = np.zeros((n, 4, 4))
    cv, dy, wt = np.zeros((n, 2)), np.zeros(n), np.zeros(n)
    offs = (np.arange(n) * 37) % T
    times, cpu = [], []
    casts = []
    for f in range(min(frames, T)):
        for k in range(n):
            m0, t0_, r0, s0, w0, c0, d0, wt0 = fk[(f + offs[k]) % T]
            mm[k], tr[k], ro[k], sc[k], W[k], cv[k], dy[k], wt[k] = m0, t0_, r0, s0, w0, c0, d0, wt0
        pose = Pose(tr, ro, sc)
        c0 = time.thread_time()
        t0 = time.perf_counter()
        ik.solve(mm, pose, W, cv, dy, SIM_DT, weight=wt)
        times.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
        casts.append(ik.casts)
    skip = 5 if len(times) > 10 else 0
    times, cpu = np.array(times[skip:]), np.array(cpu[skip:])
    return {"n": n, "us_per_char": float(np.median(times) / n * 1e6),
            "us_per_char_p95": float(np.percentile(times, 95) / n * 1e6),
            "cpu_us_per_char": float(np.median(cpu) / n * 1e6),
            "casts_per_foot": float(np.mean(casts) / (2 * n))}


GAME_GROUPS = (1, 2, 3, 3)  # the game's cast by model: cowboy, bandits, old men, townswomen


def _game_timing(timing: dict) -> dict:
    """The game's 9 characters solved by one FootIK per model (``GAME_GROUPS``, how the
    game solved them before CharacterAnimation pooled its models into one FootIK: the "9"
    row), from the per-group-size figures in ``timing``: microseconds per character per frame."""
    per = [timing.get(str(n)) for n in GAME_GROUPS]
    if not all(per):
        return {}
    total = sum(GAME_GROUPS)
    return {"groups": list(GAME_GROUPS), "n": total,
            "us_per_char": sum(t["us_per_char"] * t["n"] for t in per) / total,
            "cpu_us_per_char": sum(t["cpu_us_per_char"] * t["n"] for t in per) / total}


def plot_stairs(rows: dict[str, list[dict]], path: str, scenario: str = "stairs_straight") -> None:
    """PNG: the left foot's lowest sole point against the ground under it, per method."""
    from PIL import Image, ImageDraw

    colors = {"none": (120, 120, 120), "raycast": (230, 140, 20), "thesis": (40, 110, 230), "full": (200, 30, 60)}
    series = {m: [(r["t"], r["sole_y"], r["ground_y"]) for r in rs if r["scenario"] == scenario]
              for m, rs in rows.items()}
    series = {m: np.array(v, dtype=np.float64) for m, v in series.items() if v}
    if not series:
        return
    Wd, Ht, ml, mr, mt, mb = 1400, 560, 70, 20, 40, 50
    img = Image.new("RGB", (Wd, Ht), (255, 255, 255))
    d = ImageDraw.Draw(img)
    allv = np.concatenate([np.concatenate([s[:, 1], s[:, 2]]) for s in series.values()])
    allv = allv[np.isfinite(allv)]
    y0, y1 = float(allv.min()) - 0.03, float(allv.max()) + 0.03
    any_s = next(iter(series.values()))
    t0, t1 = float(any_s[0, 0]), float(any_s[-1, 0])

    def X(t):
        return ml + (t - t0) / max(t1 - t0, 1e-9) * (Wd - ml - mr)

    def Y(y):
        return Ht - mb - (y - y0) / (y1 - y0) * (Ht - mt - mb)

    for gy in np.arange(math.floor(y0 * 10) / 10, y1, 0.1):
        d.line([(ml, Y(gy)), (Wd - mr, Y(gy))], fill=(225, 225, 225))
        d.text((8, Y(gy) - 6), f"{gy:.1f} m", fill=(60, 60, 60))
    for ts in range(int(t0 // 60), int(t1 // 60) + 1):
        x = X(ts * 60)
        if ml <= x <= Wd - mr:
            d.line([(x, Ht - mb), (x, Ht - mb + 5)], fill=(60, 60, 60))
            d.text((x - 6, Ht - mb + 8), f"{ts}s", fill=(60, 60, 60))

    def poly(s, col, idx, width):
        pts = [(X(t), Y(v)) for t, v in zip(s[:, 0], s[:, idx]) if np.isfinite(v)]
        if len(pts) > 1:
            d.line(pts, fill=col, width=width)

    poly(series.get("full", any_s), (0, 0, 0), 2, 4)  # the ground under the sole
    for m, s in series.items():
        poly(s, colors.get(m, (0, 0, 0)), 1, 2)
    lx = ml + 10
    d.text((ml, 12), f"{scenario}: left foot's lowest sole point (coloured) and the ground under it (black), "
                     f"over time", fill=(0, 0, 0))
    for m in ["ground"] + list(series):
        col = (0, 0, 0) if m == "ground" else colors.get(m, (0, 0, 0))
        d.rectangle([lx, 30, lx + 18, 36], fill=col)
        d.text((lx + 22, 27), m, fill=(0, 0, 0))
        lx += 110
    img.save(path)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", default="scenes/test_scene.json", help="scene file")
    parser.add_argument("--model", default="characters/cowboy.glb", help="player model")
    parser.add_argument("--animator", default="animators/player.json", help="player animator controller")
    parser.add_argument("--scenarios", default="all", help="comma-separated scenario names, or all")
    parser.add_argument("--max-seconds", type=float, default=40.0, help="cap per scenario (simulated seconds)")
    parser.add_argument("--batch", type=int, default=32, help="characters in the batched timing (0: skip)")
    parser.add_argument("--plot", default="footik_stairs.png", help="PNG of the stairs route ('' for none)")


def run_bench(scene_path: str, model: str, animator: str, names=None, max_seconds: float = 40.0, batch: int = 32,
              plot: str | None = None, log=print) -> dict:
    scene = load_scene(scene_path)
    world = PhysicsWorld.from_scene(scene)
    all_sc = scenarios(scene)
    chosen = [s for s in all_sc if names is None or s.name in names]
    if names is not None:
        unknown = set(names) - {s.name for s in all_sc}
        if unknown:
            raise AnimaError(f"anima bench footik: unknown scenario(s) {sorted(unknown)} "
                             f"(have {', '.join(s.name for s in all_sc)})")
    anim = MethodRows(world, model, animator)
    a0 = anim.model_of(0)
    rig = anim.foot_ik(len(METHODS) - 1)[0].rig
    sole = SoleModel.from_mesh(a0, rig)
    rec = _Recorder(anim, sole, rig, world, keep_fk=False)
    t_start = time.perf_counter()
    for sc in chosen:
        first = np.asarray(sc.waypoints[0][0], dtype=np.float64)
        if sc.yaw_deg is not None:
            yaw = sc.yaw_deg
        else:
            d = np.asarray(sc.waypoints[1][0]) - first
            yaw = math.degrees(math.atan2(d[0], d[2]))
        for r in range(len(anim)):
            f = anim.foot_ik(r)
            if f is not None:
                f[0].reset()
        session = GameSession(scene, world=world, animation=anim, spawn=(first, yaw))
        driver = RouteDriver(session, sc.waypoints, stand=sc.stand)
        rec.keep_fk = sc.name == "stairs_straight" and batch > 0
        steps = int(max_seconds / SIM_DT)
        for step in range(steps):
            session.step(driver.state(step))
            rec.frame(session, sc.name, step)
            if driver.done:
                break
        log(f"  {sc.name}: {step + 1} steps, ends at {np.round(session.player_position, 2).tolist()}"
            + (" (blocked: no progress for 3 s)" if driver.blocked else "")
            + ("" if driver.done else " (time cap: the route was not finished)"))
    wall = time.perf_counter() - t_start
    figures = {"methods": {m: _figures(rec.rows[m]) for m in anim.methods}, "scenarios": [s.name for s in chosen],
               "frames": len(rec.rows[anim.methods[0]]), "wall_s": wall, "targets": TARGETS}
    if batch > 0 and rec.fk:
        st = anim.settings(len(METHODS) - 1)
        figures["batch"] = _batch_timing(rig, world, st, rec.fk, batch, 300)
        # the small groups the game makes (grouped by model: 1-3 characters), the game's 9
        # characters in one group, and the batch
        figures["timing"] = {str(n): _batch_timing(rig, world, st, rec.fk, n, 300)
                             for n in sorted({1, 2, 3, 4, 9, 32, 100, batch})}
        figures["game_groups"] = _game_timing(figures["timing"])
    if plot:
        plot_stairs(rec.rows, plot)
        figures["plot"] = plot
    return figures


def _check(fig: dict) -> dict:
    full = fig["methods"].get("full")
    out = {}
    if full:
        out["gap_mean"] = abs(full["gap_mean_cm"]) <= TARGETS["gap_mean_cm"]
        out["gap_p95"] = full["gap_p95_cm"] <= TARGETS["gap_p95_cm"]
        out["penetration"] = full["penetration_cm"] <= TARGETS["penetration_cm"]
        out["slide"] = full["slide_max_cm"] <= TARGETS["slide_cm"]
        out["hips_jump"] = full["hips_jump_cm"] <= TARGETS["hips_jump_cm"]
        b = fig.get("batch", {})
        out["time_batch"] = bool(b) and b["us_per_char"] <= TARGETS["us_per_char"]
    M = fig["methods"]
    if all(m in M for m in ("none", "raycast", "thesis")):
        def better(a, b):  # mean |gap| and p95 |gap| (a signed mean lets floating and sinking cancel)
            return M[a]["gap_mean_abs_cm"] < M[b]["gap_mean_abs_cm"] and M[a]["gap_p95_cm"] < M[b]["gap_p95_cm"]
        out["thesis_beats_raycast"] = better("thesis", "raycast")
        out["raycast_beats_none"] = better("raycast", "none")
    return out


def run(args: argparse.Namespace) -> dict:
    if not (math.isfinite(args.max_seconds) and args.max_seconds > 0.0):
        raise AnimaError(f"--max-seconds must be a number of seconds > 0, got {args.max_seconds}")
    if args.batch < 0:
        raise AnimaError(f"--batch: characters in the batched timing, >= 0 (0: skip), got {args.batch}")
    names = None if args.scenarios == "all" else [s.strip() for s in args.scenarios.split(",") if s.strip()]
    print("anima bench footik: driving the player (one row per method) ...")
    fig = run_bench(args.scene, args.model, args.animator, names, args.max_seconds, args.batch, args.plot or None)
    M = fig["methods"]
    headers = ["method", "gap mean cm", "mean |gap| cm", "p95 |gap| cm", "deepest cm", "slide med/p95/max cm",
               "no-turn slide p95/max cm", "hips jump cm", "knee idle flat/uneven cm", "us/char (1)", "casts/foot"]
    rows = []
    for m, f in M.items():
        k = f["knee_idle"]
        rows.append([m, f"{f['gap_mean_cm']:.2f}", f"{f['gap_mean_abs_cm']:.2f}", f"{f['gap_p95_cm']:.2f}",
                     f"{-f['penetration_cm']:.2f}",
                     f"{f['slide_median_cm']:.2f}/{f['slide_p95_cm']:.2f}/{f['slide_max_cm']:.2f}",
                     f"{f['slide_no_turn_p95_cm']:.2f}/{f['slide_no_turn_max_cm']:.2f}",
                     f"{f['hips_jump_cm']:.2f}",
                     f"{k.get('idle_flat', {}).get('min_cm', math.nan):.1f}/"
                     f"{k.get('idle_uneven', {}).get('min_cm', math.nan):.1f}",
                     f"{f['us_per_char']:.0f}", f"{f['casts_per_foot']:.2f}"])
    print(format_table(headers, rows))
    print(f"{fig['frames']} frames per method over {len(fig['scenarios'])} scenarios, {fig['wall_s']:.0f} s wall")
    if "batch" in fig:
        b = fig["batch"]
        print(f"batched foot IK (full), {b['n']} characters: {b['us_per_char']:.1f} us per character per frame, "
              f"{b['casts_per_foot']:.2f} casts per foot")
    if "timing" in fig:
        print("foot IK (full) time, median over the recorded stairs frames (wall: noisy under load; "
              "thread CPU):")
        rows_t = [[t["n"], f"{t['us_per_char']:.1f}", f"{t['cpu_us_per_char']:.1f}", f"{t['us_per_char'] * t['n']:.0f}",
                   f"{t['casts_per_foot']:.2f}"] for t in fig["timing"].values() if t]
        gg = fig.get("game_groups")
        if gg:
            rows_t.append([f"{gg['n']} as one FootIK per model ({'+'.join(map(str, gg['groups']))})",
                           f"{gg['us_per_char']:.1f}", f"{gg['cpu_us_per_char']:.1f}",
                           f"{gg['us_per_char'] * gg['n']:.0f}", ""])
        print(format_table(["characters", "us/char/frame", "cpu us/char/frame", "us/frame", "casts/foot"], rows_t))
    sc_names = list(next(iter(M.values()))["by_scenario"])

    def cell(m, s):
        d = M[m]["by_scenario"].get(s, {})
        return (f"{d.get('gap_mean_abs_cm', math.nan):.2f} / {d.get('deepest_cm', math.nan):.1f} / "
                f"{d.get('hips_jump_cm', math.nan):.1f}")
    print("per scenario: mean |gap| / deepest / hips jump, cm")
    print(format_table(["scenario"] + list(M), [[s] + [cell(m, s) for m in M] for s in sc_names]))
    fig["checks"] = _check(fig)
    checks = ", ".join(f"{k} {'ok' if v else 'MISSED'}" for k, v in fig["checks"].items())
    print("targets (full) and orderings:", checks)
    if fig.get("plot"):
        print(f"plot: {fig['plot']}")
    return fig
