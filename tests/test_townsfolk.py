"""Townsfolk walk the scene's routes on the character controller (issue 8, part 4): they reach
their waypoints, stay on walkable ground, walk the platforms at the zones' speeds, pause into
Idle with cross-fades, and a batch of them moves exactly as each would alone."""

from __future__ import annotations

import numpy as np
import pytest

from anima_app.anim.animator import AnimatorGroup
from anima_app.anim.bank import ClipBank
from anima_app.anim.controller import AnimatorDef
from anima_app.assets.gltf import load_gltf
from anima_app.errors import SceneError
from anima_app.game.npc import ARRIVE, CAST, Townsfolk, TownsfolkSpec, add_townsfolk, default_cast
from anima_app.game.session import GameSession
from anima_app.resources import scene_path
from tests.scripting import Script

SECONDS = 55.0
# the capsule's footprint: its axis and 16 points on a circle of its radius and skin (an edge it rests on)
RING = [(0.0, 0.0)] + [(0.33 * np.cos(a), 0.33 * np.sin(a)) for a in np.arange(16) * np.pi / 8]
DT = 1.0 / 60.0


@pytest.fixture(scope="module")
def walk(scene, world):
    """Ten townsfolk (the whole cast) walk for 55 s beside a standing player; per step:
    feet, grounded, sliding, velocity, paused, waypoints reached."""
    s = GameSession(scene, world=world)
    folk = add_townsfolk(s, len(CAST))
    idle = Script().build()
    rec = {"p": [], "g": [], "slide": [], "v": [], "paused": [], "reached": [], "last": []}
    for _ in range(int(SECONDS * 60)):
        s.step(idle.state(s.steps))
        b = s.bodies
        rec["p"].append(b.position[folk.rows].copy())
        rec["g"].append(b.grounded[folk.rows])
        rec["slide"].append(b.sliding[folk.rows])
        rec["v"].append(b.velocity[folk.rows].copy())
        rec["paused"].append(folk.paused.copy())
        rec["reached"].append(folk.reached.copy())
        rec["last"].append(folk.last_reached.copy())
    return s, folk, {k: np.array(v) for k, v in rec.items()}


def test_the_cast(scene):
    cast = default_cast(10, scene)
    assert len(cast) >= 8
    by_route = {c.route: c.model for c in cast}
    assert by_route["platform_red"] == "oldman"
    assert by_route["platform_yellow"] == "townswoman"
    assert by_route["platform_green"] == "bandit"
    for r in ("stairs_straight", "stairs_turn", "obstacles", "uneven"):
        assert r in by_route
    # the 11th and on start elsewhere on the same routes
    more = default_cast(20, scene)
    assert more[10].route == more[0].route and more[10].start != more[0].start


def test_unknown_route_is_a_clear_error(scene):
    with pytest.raises(SceneError, match="no_such_route.*its routes: .*platform_red"):
        Townsfolk(scene, [TownsfolkSpec("oldman", "no_such_route")], [1])


def test_townsfolk_reach_every_waypoint(walk, scene):
    _, folk, rec = walk
    steps = rec["p"].shape[0]
    for k, sp in enumerate(folk.specs):
        route = scene.routes[sp.route]
        seen = set()
        for t in range(1, steps):
            if rec["reached"][t, k] != rec["reached"][t - 1, k]:
                w = int(rec["last"][t, k])
                p = rec["p"][t - 1, k]
                target = route.points[w]
                # reached on the point itself: planar within ARRIVE, at its height
                assert np.hypot(*(p[[0, 2]] - target[[0, 2]])) < ARRIVE + 0.05, (sp, w, p)
                assert p[1] == pytest.approx(target[1], abs=0.05), (sp, w, p, target)
                seen.add(w)
        assert seen == set(range(len(route.points))), f"{sp.model} on {sp.route} reached only {sorted(seen)}"


def _route_distance(p_xz: np.ndarray, pts_xz: np.ndarray, loop: bool) -> np.ndarray:
    """Planar distance of points (T, 2) from a polyline."""
    a = pts_xz
    b = np.roll(pts_xz, -1, axis=0) if loop else pts_xz[1:]
    a = a if loop else pts_xz[:-1]
    ab = b - a
    t = np.clip(((p_xz[:, None] - a[None]) * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12)[None], 0, 1)
    q = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(p_xz[:, None] - q, axis=-1).min(axis=1)


def longest(flags) -> int:
    run = best = 0
    for x in flags:
        run = run + 1 if x else 0
        best = max(best, run)
    return best


def test_townsfolk_never_leave_walkable_ground(walk, world, scene):
    _, folk, rec = walk
    for k, sp in enumerate(folk.specs):
        p = rec["p"][:, k]
        g = rec["g"][:, k]
        # standing on the ground: never sunk below the surface under its axis, never hovering
        # over the highest surface under its capsule (a stair's edge, as it rolls up onto it)
        ground = np.array([world.ground_height(x, z, top=y + 0.3) for x, y, z in p])
        assert np.all(p[g, 1] > ground[g] - 0.02), f"{sp.model} on {sp.route} sank into the ground"
        # standing, not rising (autostep rolls the capsule up a riser's edge up to its radius
        # ahead; a jump's first steps beside the beam may still count as grounded)
        standing = g & np.roll(g, 1) & np.roll(g, -1) & (rec["v"][:, k, 1] <= 0.05)
        highest = np.array([max(world.ground_height(x + dx, z + dz, top=y + 0.3) for dx, dz in RING)
                            for x, y, z in p[standing]])
        assert np.all(p[standing, 1] < highest + 0.03), f"{sp.model} on {sp.route} hovers over the ground"
        # never on a too-steep slope (a jump's arc may graze the beam's edge for a step or two)
        assert longest(rec["slide"][:, k]) <= 3, f"{sp.model} on {sp.route} slid on a too-steep slope"
        # off the ground only in a jump's arc (the 35 cm beam), never falling off anything
        best = longest(~g)
        assert best <= 40, f"{sp.model} on {sp.route}: {best} steps off the ground"
        assert np.all(p[~g, 1] >= ground[~g] - 0.02)
        # on its route
        route = scene.routes[sp.route]
        off = _route_distance(p[:, [0, 2]], route.points[:, [0, 2]], route.loop)
        assert off.max() < 0.5, f"{sp.model} strayed {off.max():.2f} m from {sp.route}"


def test_the_35cm_beam_is_jumped_and_the_others_walked(walk):
    _, folk, rec = walk
    k = next(i for i, s in enumerate(folk.specs) if s.route == "obstacles")
    p = rec["p"][:, k]
    crossings = np.flatnonzero(np.diff(np.sign(p[:, 0] + 11.1)) != 0)
    assert len(crossings) >= 2, "back and forth over the 35 cm beam"
    assert folk.jumps[k] >= len(crossings)
    for x0, h in ((-18.0, 0.05), (-15.7, 0.10), (-13.4, 0.20)):
        over = p[np.abs(p[:, 0] - x0) < 0.05]
        assert len(over) and over[:, 1].max() == pytest.approx(h, abs=0.015)


@pytest.mark.parametrize("zone", ["red", "yellow", "green"])
def test_platform_speed_is_the_zones(walk, scene, zone):
    _, folk, rec = walk
    z = next(z for z in scene.speed_zones if z.name == zone)
    k = next(i for i, s in enumerate(folk.specs) if s.route == f"platform_{zone}")
    p = rec["p"][:, k]
    top = z.bounds_max[1]
    on = (np.abs(p[:, 0]) < 3.0) & (np.abs(p[:, 1] - top) < 0.01) & rec["g"][:, k]
    assert on.sum() > 60, "walked the middle of the platform"
    speed = np.hypot(rec["v"][on, k, 0], rec["v"][on, k, 2])
    assert np.median(speed) == pytest.approx(z.speed, rel=0.05)
    assert speed.min() > 0.95 * z.speed and speed.max() < 1.05 * z.speed
    # and off the platform it walks at its own speed, not the zone's
    ground = (np.abs(p[:, 1]) < 0.005) & (np.hypot(rec["v"][:, k, 0], rec["v"][:, k, 2]) > 0.1)
    assert np.median(np.hypot(rec["v"][ground, k, 0], rec["v"][ground, k, 2])) == pytest.approx(
        folk.specs[k].walk_speed, rel=0.05)


def test_pauses_at_the_waypoints_that_ask_for_one(walk, scene):
    _, folk, rec = walk
    for k, sp in enumerate(folk.specs):
        route = scene.routes[sp.route]
        paused = rec["paused"][:, k]
        if not np.any(route.pauses > 0):
            assert not paused.any()
            continue
        assert paused.any(), f"{sp.model} on {sp.route} never paused"
        speed = np.hypot(rec["v"][:, k, 0], rec["v"][:, k, 2])
        # stopped within a few steps of the pause starting, and stands still through it
        starts = np.flatnonzero(np.diff(paused.astype(int)) == 1) + 1
        for t0 in starts:
            t1 = t0 + np.argmin(paused[t0:]) if not paused[t0:].all() else len(paused)
            assert (t1 - t0) / 60.0 == pytest.approx(route.pauses[rec["last"][t0, k]], abs=2.5 / 60)
            assert speed[t0 + 20:t1].max(initial=0.0) < 0.01


def test_batched_townsfolk_equal_separate_ones(scene, world):
    """Eight townsfolk in one session (one batched brain and move) and each alone in its own
    session give bit-identical states every step."""
    cast = default_cast(8, scene)
    steps = 900
    idle = Script().build()
    together = GameSession(scene, world=world)
    add_townsfolk(together, specs=cast)
    alone = []
    for sp in cast:
        s = GameSession(scene, world=world)
        add_townsfolk(s, specs=[sp])
        alone.append(s)
    for _ in range(steps):
        together.step(idle.state(together.steps))
        for s in alone:
            s.step(idle.state(s.steps))
        for k, s in enumerate(alone):
            assert np.array_equal(together.bodies.state[1 + k], s.bodies.state[1]), (together.steps, cast[k])
            assert together.facing[1 + k] == s.facing[1]
    moved = np.linalg.norm(together.bodies.position[1:] - Townsfolk.start_positions(scene, cast), axis=1)
    assert np.all(moved > 0.5)


# ---- the animator: pauses into Idle and out again with cross-fades -------------------------


def test_pause_cross_fades_into_idle_and_back(scene, world):
    """The ramps route's townsperson, through the townsfolk animator: at a pausing waypoint
    the state fades Locomotion -> Idle, then Idle -> Locomotion; no step of the pose jumps."""
    model = load_gltf(scene_path("characters/bandit.glb"))
    bank = ClipBank.build(model.clips, model.skeleton)
    defn = AnimatorDef.load(scene_path("animators/townsfolk.json"))
    g = AnimatorGroup(defn, bank, 1)
    s = GameSession(scene, world=world)
    folk = add_townsfolk(s, specs=[TownsfolkSpec("bandit", "ramps", 0, 1.5)])
    idle = Script().build()
    states, fades, rots = [], [], []
    for _ in range(60 * 12):
        s.step(idle.state(s.steps))
        speed, pause = folk.params(s.bodies)
        g.set_float("speed", speed)
        g.set_bool("pause", pause)
        g.update(DT)
        states.append(g.state_name(0))
        fades.append(g.fade_source_name(0))
        rots.append(np.array(g.local_pose.rotations[0]))
    seq = [states[0]] + [b for a, b in zip(states, states[1:]) if a != b]
    # walking up to the deck, idling there, walking down again, idling below
    assert seq[:4] == ["Locomotion", "Idle", "Locomotion", "Idle"] or seq[1:5] == [
        "Locomotion", "Idle", "Locomotion", "Idle"], seq
    changes = [t for t in range(1, len(states)) if states[t] != states[t - 1]]
    for t in changes:
        assert fades[t] == states[t - 1], "a cross-fade from the state before, not a cut"
    # the pose never jumps: around each change of state no joint turns in one step more than
    # it does in the walk itself (the swinging feet, ~13 degrees a step at 1.5 m/s)
    q = np.array(rots)
    dots = np.abs((q[1:] * q[:-1]).sum(-1)).clip(0, 1)
    step_deg = np.degrees(2 * np.arccos(dots)).max(axis=1)      # step t -> t + 1
    near = np.zeros(len(step_deg), dtype=bool)
    for t in changes:
        near[max(t - 40, 0):t + 40] = True
    walking = np.array([a == b == "Locomotion" for a, b in zip(states, states[1:])]) & ~near
    assert walking.sum() > 100
    assert step_deg[near].max() <= step_deg[walking].max() + 0.5, (step_deg[near].max(), step_deg[walking].max())


def test_in_the_session_each_townsperson_is_animated_in_the_one_update(scene, world):
    """A session with the player's animation and eight townsfolk: the townsfolk get animation
    rows of their own characters on the townsfolk controller, all updated by the session's one
    CharacterAnimation.update; the ramps townsperson idles at its waypoint and walks on."""
    from anima_app.game.animation import player_animation

    anim = player_animation(scene, world)
    s = GameSession(scene, world=world, animation=anim, npcs=8)
    assert len(anim) == 9 and len(s.bodies) == 9
    folk = s.townsfolk
    for row, sp in zip(folk.rows.tolist(), folk.specs):
        assert anim.model_of(row).name == sp.model
    k = next(i for i, sp in enumerate(folk.specs) if sp.route == "ramps")
    row = int(folk.rows[k])
    updates0 = anim.updates
    idle = Script().build()
    states = []
    for _ in range(60 * 9):
        s.step(idle.state(s.steps))
        g, j = anim.animator(row)
        states.append(g.state_name(j))
    assert anim.updates - updates0 == 60 * 9, "one animation update a step, for everyone"
    seq = [states[0]] + [b for a, b in zip(states, states[1:]) if a != b]
    assert "Idle" in seq and seq.index("Idle") < len(seq) - 1 and seq[seq.index("Idle") + 1] == "Locomotion"
    # the views: one per character, each its own model and pose
    views = s.character_views()
    assert len(views) == 9 and all(np.all(np.isfinite(v.joints_ms)) for v in views)
