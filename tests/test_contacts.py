"""Characters keep out of each other (physics/contacts.py): walkers stop touching, slide along
each other, ease apart when spawned inside each other, ignore each other on different
levels, and townsfolk step round whom they meet; in the session a townsman walks round the
standing player and on to his waypoint."""

from __future__ import annotations

import numpy as np

from anima_app.game.npc import TownsfolkSpec, add_townsfolk
from anima_app.game.session import GameSession
from anima_app.physics.contacts import CONTACT_GAP, PUSH_PER_STEP, keep_apart
from tests.scripting import Script

R, H = 0.3, 1.8
REACH = 2 * R + CONTACT_GAP


def _planar(p, i, j):
    return float(np.hypot(p[i, 0] - p[j, 0], p[i, 2] - p[j, 2]))


def test_head_on_walkers_stop_touching_and_share_the_approach():
    p = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    closest = np.inf
    for _ in range(60):
        t = np.array([[0.05, 0.0, 0.0], [-0.03, 0.0, 0.0]])   # both toward each other, one faster
        keep_apart(p, t, R, H)
        p += t
        closest = min(closest, _planar(p, 0, 1))
    assert closest >= REACH - 1e-12
    assert abs(_planar(p, 0, 1) - REACH) < 1e-12          # they end touching
    # each gave up motion in proportion to its approach: the meeting point is 5/8 of the way
    assert abs(p[0, 0] - (2.0 - REACH) * 5 / 8) < 1e-9


def test_a_walker_slides_along_a_standing_one():
    p = np.array([[REACH, 0.0, 0.0], [0.0, 0.0, 0.0]])      # touching, side by side along x
    t = np.array([[-0.05, 0.01, 0.04], [0.0, 0.0, 0.0]])      # into the other and along it
    keep_apart(p, t, R, H)
    assert np.allclose(t[0], [0.0, 0.01, 0.04])             # the part toward the other is gone
    assert np.all(t[1] == 0.0)                              # the standing one is not pushed
    t = np.array([[0.05, 0.0, 0.0], [0.0, 0.0, 0.0]])         # walking away is left alone
    keep_apart(p, t, R, H)
    assert np.allclose(t[0], [0.05, 0.0, 0.0])


def test_characters_inside_each_other_are_eased_apart():
    p = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.3, 0.0, 0.0]])   # two on the same spot
    steps = 0
    while steps < 200:
        t = np.zeros((3, 3))
        keep_apart(p, t, R, H)
        assert np.all(np.hypot(t[:, 0], t[:, 2]) <= 2 * PUSH_PER_STEP + 1e-12)   # gently
        p += t
        steps += 1
        if min(_planar(p, 0, 1), _planar(p, 1, 2), _planar(p, 0, 2)) >= REACH - 1e-9:
            break
    assert steps < 200 and np.all(np.isfinite(p))
    assert np.all(p[:, 1] == 0.0)


def test_characters_on_different_levels_do_not_meet():
    p = np.array([[0.0, 0.0, 0.0], [0.1, H + 0.01, 0.0]])    # one on a platform over the other
    t = np.array([[0.05, 0.0, 0.0], [-0.05, 0.0, 0.0]])
    assert keep_apart(p, t, R, H) == 0
    assert np.array_equal(t, [[0.05, 0.0, 0.0], [-0.05, 0.0, 0.0]])


def test_townsfolk_meeting_head_on_step_round_each_other():
    """Two townsfolk walking at each other along one line: with sidestep they pass (each to
    its right) and go on, never closer than touching; without, they stop nose to nose."""
    for side, passes in ((np.array([True, True]), True), (None, False)):
        p = np.array([[0.0, 0.0, 0.0], [6.0, 0.0, 0.0]])
        goals = np.array([[6.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
        closest = np.inf
        for _ in range(600):
            d = goals - p
            n = np.maximum(np.hypot(d[:, 0], d[:, 2]), 1e-9)
            t = d / n[:, None] * np.minimum(1.2 / 60, n)[:, None]   # 1.2 m/s toward the goal
            keep_apart(p, t, R, H, sidestep=side)
            p += t
            closest = min(closest, _planar(p, 0, 1))
        assert closest >= REACH - 1e-9
        reached = np.hypot(*(goals - p)[:, [0, 2]].T) < 0.05
        assert bool(reached.all()) is passes, (side, p)


def test_a_townsman_walks_round_the_standing_player_to_his_waypoint(scene, world):
    """The player stands on a townsman's route, in his way: he goes round (never inside the
    player's capsule), the player is not pushed, and he reaches the waypoint beyond. Without
    contacts he walks through the player."""
    spec = TownsfolkSpec("oldman", "platform_red", start=4, walk_speed=0.8)   # (8.5, 9.25) -> (-7.5, 9.25)
    idle = Script().build()
    for collide in (True, False):
        s = GameSession(scene, world=world, spawn=((2.0, 0.0, 9.25), 90.0))
        s.characters_collide = collide
        folk = add_townsfolk(s, specs=[spec])
        start = s.bodies.position[0].copy()
        closest = np.inf
        for _ in range(60 * 30):
            s.step(idle.state(s.steps))
            closest = min(closest, _planar(s.bodies.position, 0, 1))
            if folk.reached[0] >= 1:
                break
        if collide:
            assert closest >= 2 * R - 0.01, closest
            assert folk.reached[0] >= 1 and int(folk.last_reached[0]) == 5, "he did not get past the player"
            assert np.linalg.norm(s.bodies.position[0] - start) < 0.01, "the player was pushed"
        else:
            assert closest < 0.2, closest
