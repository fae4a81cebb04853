"""CharacterAnimation in a GameSession: many characters batched by model, the player's feet
on every stair step, run-time method changes, the debug lines, IK off in the air."""

from __future__ import annotations

import numpy as np
import pytest
from footik_support import world

from anima_app.anim.grounding import ground_under, sole_gap
from anima_app.anim.leg_rig import LegRig, SoleModel
from anima_app.bench.footik import RouteDriver
from anima_app.errors import JobError, SettingsError
from anima_app.game.animation import CharacterAnimation
from anima_app.game.session import GameSession
from anima_app.input import InputState


@pytest.mark.parametrize("method", ["full", "none"])
def test_stairs_every_step_stance_sole_on_the_step(scene, method):
    """Up the straight stairs with the full method: on each step a foot stands on, each
    stance frame's sole is within 1.5 cm of that step's top (SPEC: climbing stairs was
    impossible)."""
    anim = CharacterAnimation(world())
    anim.add("characters/cowboy.glb", "animators/player.json", method=method)
    s = GameSession(scene, world=world(), animation=anim, spawn=((-20.0, 0.0, -15.0), 90.0))
    drive = RouteDriver(s, [((-20.0, 0.0, -15.0), 0.0), ((-14.3, 1.53, -15.0), 0.0)])
    model = anim.model_of(0)
    sole = SoleModel.from_mesh(model, LegRig.from_skeleton(model.skeleton))
    g, _ = anim.animator(0)
    by_step: dict[int, list[float]] = {}
    for step in range(400):
        s.step(drive.state(step))
        if drive.done:
            break
        W = s.character_matrices(1.0)[0]
        pts = sole.world_points(anim.joints_ms(0)[None], W[None])[0]
        ground = ground_under(world(), pts)
        gaps = sole_gap(pts, ground)
        for k, name in enumerate(("IKLeftFootWeight", "IKRightFootWeight")):
            ik = anim.foot_ik(0)
            stepping = ik is not None and ik[0].stepping[ik[1], k]  # the IK lifts it to step
            if s.bodies.grounded[0] and g.curve(name)[0] <= 0.05 and step > 10 and not stepping:
                low = np.argmin(pts[k, :, 1] - ground[k])
                h = ground[k, low]
                by_step.setdefault(int(round(h / 0.17)), []).append(float(gaps[k]))
    assert drive.done
    # the stride is longer than a tread: the feet land on most steps, not all
    assert {0, 9} <= set(by_step) and len(set(by_step) & set(range(1, 9))) >= 4, sorted(by_step)
    worst = {k: max(abs(min(v)), abs(max(v))) for k, v in by_step.items()}
    # the share of stance frames within 1.5 cm of the step's top, per step
    within = {k: float(np.mean(np.abs(v) <= 0.015)) for k, v in by_step.items()}
    if method == "none":  # FK: the stance feet go through the steps
        assert max(worst.values()) > 0.1, worst
        assert min(within.values()) < 0.5, within
    else:
        every = np.concatenate([np.asarray(v) for v in by_step.values()])
        assert np.mean(np.abs(every) <= 0.015) >= 0.95, within
        assert sum(w < 0.9 for w in within.values()) <= 1, within
        # every stance frame on every step (a held foot the hips leave behind turns about its
        # toes instead of being dragged over the next riser: FootIK._heel_off)
        assert all(w <= 0.015 for w in worst.values()), worst


def test_rows_batch_by_model_and_methods_change_at_run_time(scene):
    anim = CharacterAnimation(world())
    r0 = anim.add("characters/cowboy.glb", "animators/player.json")
    r1 = anim.add("characters/oldman.glb", "animators/townsfolk.json", method="thesis")
    r2 = anim.add("characters/oldman.glb", "animators/townsfolk.json", method="raycast")
    r3 = anim.add("characters/oldman.glb", "animators/townsfolk.json", method="thesis")
    assert (r0, r1, r2, r3) == (0, 1, 2, 3) and len(anim) == 4
    assert anim.animator(1)[0] is anim.animator(3)[0] is anim.animator(2)[0]  # one animator per model
    assert anim.animator(0)[0] is not anim.animator(1)[0]
    assert anim.foot_ik(1)[0] is anim.foot_ik(3)[0] and anim.foot_ik(1)[0].n == 2  # one solver per method
    assert anim.settings(1) is not anim.settings(3)  # each row its own settings
    W = np.stack([np.eye(4)] * 4)
    W[:, 0, 3] = [0.0, 2.0, 4.0, 6.0]
    W[:, 2, 3] = 2.0
    for _ in range(5):
        for r in range(4):
            anim.apply(r, {"speed": 1.2, "velocity_z": 1.2, "grounded": True})
        anim.update(1 / 60, world=W)
    assert all(np.all(np.isfinite(anim.joints_ms(r))) for r in range(4))
    assert anim.joints_ms(0).shape == (anim.model_of(0).skeleton.num_joints, 4, 4)
    anim.set_method(2, "full")
    anim.update(1 / 60, world=W)
    assert anim.foot_ik(2)[0].method == "full"
    anim.settings(0).method = "none"
    anim.update(1 / 60, world=W)
    assert anim.foot_ik(0) is None
    fk = anim.animator(0)[0].model_matrices[0]
    assert np.array_equal(anim.joints_ms(0), fk)  # method none: the animator's pose exactly
    anim.settings(1).footIKSpeed = 0.9  # a tuning change reaches the solver's parameters
    anim.update(1 / 60, world=W)
    ik, k = anim.foot_ik(1)
    assert ik.params.foot_speed[k] == 0.9
    with pytest.raises(SettingsError, match="footIKSpeed"):
        anim.settings(1).footIKSpeed = 1.5
    with pytest.raises(JobError, match="method"):
        anim.set_method(1, "magic")
    with pytest.raises(JobError, match="row"):
        anim.joints_ms(9)


def test_session_player_views_debug_lines_and_air(scene):
    anim = CharacterAnimation(world())
    anim.add("characters/cowboy.glb", "animators/player.json")
    s = GameSession(scene, world=world(), animation=anim, spawn=((-20.0, 0.0, -15.0), 90.0))
    for _ in range(30):
        s.step(InputState(keys=frozenset({"W"})))
    views = s.character_views()
    assert len(views) == 1 and views[0].model is anim.model
    assert views[0].joints_ms is anim.joints_ms(0) or np.array_equal(views[0].joints_ms, anim.joints_ms(0))
    eye = anim.eye_ms(0)
    assert 1.4 < eye[1] < 1.9
    anim.debug = True
    s.step(InputState(keys=frozenset({"W"})))
    lines, colors = anim.debug_lines()
    assert lines.shape[1:] == (2, 3) and colors.shape == (len(lines), 4) and len(lines) > 24
    assert np.all(np.isfinite(lines))
    # the lines are at the player's feet
    feet = s.player_position
    assert np.min(np.linalg.norm(lines[:, 0, [0, 2]] - feet[[0, 2]], axis=1)) < 0.5
    anim.debug = False
    s.step(InputState())
    assert len(anim.debug_lines()[0]) == 0
    # a jump: the IK weight fades out in the air, and back in after landing
    s.step(InputState(keys=frozenset({"SPACE"}), pressed=frozenset({"SPACE"})))
    weights = []
    for _ in range(90):
        s.step(InputState())
        weights.append(anim.ik_weight(0))
    assert min(weights) < 0.3
    assert s.bodies.grounded[0] and weights[-1] == 1.0


MIXED = (None, None, "thesis", "thesis", None)


def _cast_anim(pooled: bool, monkeypatch, methods=MIXED):
    """Three models, five rows (the methods: None for the settings' full); with ``pooled``
    False every model gets its own solvers (the rigs treated as of different layouts)."""
    import anima_app.game.animation as ga

    if not pooled:
        monkeypatch.setattr(ga, "same_layout", lambda a, b: a is b)
    anim = CharacterAnimation(world())
    anim.add("characters/cowboy.glb", "animators/player.json", method=methods[0])
    anim.add("characters/oldman.glb", "animators/townsfolk.json", method=methods[1])
    anim.add("characters/bandit.glb", "animators/townsfolk.json", method=methods[2])
    anim.add("characters/oldman.glb", "animators/townsfolk.json", method=methods[3])
    anim.add("characters/oldman.glb", "animators/townsfolk.json", method=methods[4])
    W = np.stack([np.eye(4)] * 5)
    W[:, 0, 3] = [0.0, 2.0, 4.0, 6.0, 8.0]
    W[:, 2, 3] = [2.0, 2.0, 2.0, 5.0, 12.0]  # (the last on the uneven patch's edge)
    out = []
    for step in range(40):
        for r in range(5):
            anim.apply(r, {"speed": 1.2, "velocity_z": 1.2, "grounded": step != 20 or r != 1})
        W[:, 2, 3] += 1.2 / 60
        anim.update(1 / 60, world=W)
        out.append(np.stack([anim.joints_ms(r) for r in range(5)]))
    return anim, np.array(out)


def test_foot_ik_is_one_solver_per_method_across_models_and_equals_one_per_model(monkeypatch):
    anim, pooled = _cast_anim(True, monkeypatch)
    ik, k = anim.foot_ik(1)
    assert ik is anim.foot_ik(0)[0] is anim.foot_ik(4)[0] and ik.n == 3 and ik.method == "full"
    assert anim.foot_ik(2)[0] is anim.foot_ik(3)[0] and anim.foot_ik(2)[0].n == 2
    assert ik.settings[k] is anim.settings(1)  # the row's own settings, at its index
    assert [anim.foot_ik(r)[1] for r in (0, 1, 4)] == [0, 1, 2]
    # a method change regroups; the other method's solver keeps its state
    keep = anim.foot_ik(2)[0]
    anim.set_method(4, "raycast")
    anim.update(1 / 60)
    assert anim.foot_ik(2)[0] is keep and anim.foot_ik(0)[0].n == 2 and anim.foot_ik(4)[0].method == "raycast"
    _, separate = _cast_anim(False, monkeypatch)
    np.testing.assert_allclose(pooled, separate, rtol=0.0, atol=1e-9)


def test_one_solver_for_whole_groups_shares_their_buffers(monkeypatch):
    """Every row full (the game): one solver for the three models, solving in the groups'
    own buffers (slices of the solver's), equal to one solver per model."""
    anim, pooled = _cast_anim(True, monkeypatch, methods=(None,) * 5)
    ik = anim.foot_ik(0)[0]
    assert ik.n == 5 and all(anim.foot_ik(r)[0] is ik for r in range(5))
    pool = anim._pools[0]
    assert pool.shared and all(np.shares_memory(g.model_ms, pool.model_ms) for g, _ in pool.parts)
    _, separate = _cast_anim(False, monkeypatch, methods=(None,) * 5)
    np.testing.assert_allclose(pooled, separate, rtol=0.0, atol=1e-9)

