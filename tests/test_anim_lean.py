"""The animator's lean frame (few characters: Python control, fused sampling, rigid-chain
local->model) equals the general vectorised frame to 1e-9 on random parameter scripts."""

from __future__ import annotations

import numpy as np
import pytest

from anima_app.anim import synthetic
from anima_app.anim.animator import LEAN_UNTIL, AnimatorGroup
from anima_app.anim.bank import ClipBank
from anima_app.anim.controller import AnimatorDef
from anima_app.anim.local_to_model import LocalToModelJob
from anima_app.anim.pose import local_to_model
from anima_app.mathx import quat, transform
from anima_app.resources import scene_path

DT = 1.0 / 60.0


@pytest.fixture(scope="module")
def bank():
    sk = synthetic.humanoid_skeleton()
    return ClipBank.build(synthetic.player_clips(sk), sk)


def random_script(n: int, frames: int, seed: int):
    """Speeds that wander (and stop, so that Standing/Idle and interrupted fades happen),
    any direction, jumps and falls, aim toggles; plus odd dt values."""
    rng = np.random.default_rng(seed)
    speed = rng.uniform(0.0, 4.0, n)
    ang = rng.uniform(-np.pi, np.pi, n)
    script = []
    for k in range(frames):
        speed = np.clip(speed + rng.normal(0.0, 0.4, n), 0.0, 4.5)
        speed = np.where(rng.random(n) < 0.04, 0.0, speed)
        ang = ang + rng.normal(0.0, 0.3, n)
        air = rng.random(n) < (0.3 if (k // 40) % 3 == 2 else 0.0)
        script.append({
            "speed": speed.copy(),
            "velocity_x": speed * np.sin(ang),
            "velocity_z": speed * np.cos(ang),
            "vertical_speed": np.where(air, rng.uniform(-4.0, 4.0, n), 0.0),
            "grounded": ~air,
            "aim_left": rng.random(n) < (0.7 if (k // 25) % 2 else 0.1),
            "aim_right": rng.random(n) < (0.6 if (k // 35) % 2 else 0.2),
            "dt": DT if k % 7 else float(rng.uniform(0.0, 0.1)),
        })
    return script


def run(g: AnimatorGroup, script):
    out = []
    for p in script:
        for name in ("speed", "velocity_x", "velocity_z", "vertical_speed", "grounded", "aim_left", "aim_right"):
            if name in g.param_names:  # townsfolk.json: speed only
                setter = g.set_float if g.param_types[g.parameter_column(name)] == "float" else g.set_bool
                setter(name, p[name])
        g.update(p["dt"])
        out.append((
            g.local_pose.rotations.copy(), g.local_pose.translations.copy(), g.model_matrices.copy(),
            g.curves.copy(), g.tau.copy(), g.layer_weights.copy(), g.fade.copy(),
            [(g.state_name(i), g.fade_source_name(i)) for i in range(g.n)],
        ))
    return out


def assert_same(a, b, tol=1e-9):
    for fa, fb in zip(a, b, strict=True):
        ra, rb = fa[0], fb[0]
        assert np.abs(quat.align_to(ra, rb) - rb).max() < tol
        for xa, xb in zip(fa[1:7], fb[1:7]):
            assert np.abs(xa - xb).max() < tol
        assert fa[7] == fb[7]


@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize("controller", ["animators/player.json", "animators/townsfolk.json"])
def test_lean_frame_equals_general_frame(bank, controller, n):
    defn = AnimatorDef.load(scene_path(controller))
    lean = AnimatorGroup(defn, bank, n)
    general = AnimatorGroup(defn, bank, n, l2m_method="rigid", lean=False)
    assert lean._lean is not None and general._lean is None
    assert lean._l2m.method == "rigid-chain" and general._l2m.method != "rigid-chain"
    for seed in range(3):
        script = random_script(n, 300, seed + 10 * n)
        a, b = run(lean, script), run(general, script)
        assert_same(a, b)
        states = {s for frame in a for pair in frame[7] for s in pair}
        if controller.endswith("player.json"):
            assert {"Movement", "Standing", "Jump", "Fall", "<snapshot>"} <= states
        lean.reset()
        general.reset()


def test_lean_frame_on_the_cowboy():
    """The real character: 24 of 50 rotations move, fingers and the mesh node are static
    subtrees attached by the rigid-chain map."""
    from anima_app.bench.animator import load_character

    sk, clips, label = load_character("auto")
    if label == "synthetic humanoid":
        pytest.skip("cowboy.glb or its loader is not available")
    bank = ClipBank.build(clips, sk)
    defn = AnimatorDef.load(scene_path("animators/player.json"))
    script = random_script(1, 240, 4)
    general = AnimatorGroup(defn, bank, 1, l2m_method="rigid", lean=False)
    assert_same(run(AnimatorGroup(defn, bank, 1), script), run(general, script))


def test_lean_only_for_few_characters(bank):
    defn = AnimatorDef.load(scene_path("animators/player.json"))
    assert AnimatorGroup(defn, bank, LEAN_UNTIL - 1)._lean is not None
    assert AnimatorGroup(defn, bank, LEAN_UNTIL)._lean is None


@pytest.mark.parametrize("n, method", [(1, "rigid-chain"), (2, "rigid-chain"), (5, "rigid-chain"),
                                       (1, "rigid-chain-levels"), (3, "rigid-chain-levels"),
                                       (40, "rigid-chain-levels")])
def test_rigid_chain_matches_reference(n, method):
    """Random varying subsets (rotations anywhere, translations on roots) and random static
    values: both chain schedules equal the level-by-level reference to 1e-12, run after run."""
    rng = np.random.default_rng(n)
    sk = synthetic.humanoid_skeleton()
    J = sk.num_joints
    roots = np.nonzero(sk.parents < 0)[0]
    for trial in range(6):
        vr = np.nonzero(rng.random(J) < [0.05, 0.3, 0.7][trial % 3])[0]
        vt = roots[rng.random(roots.size) < 0.5]
        t0 = np.broadcast_to(rng.normal(size=(1, J, 3)), (n, J, 3)).copy()
        r0 = np.broadcast_to(quat.normalize(rng.normal(size=(1, J, 4))), (n, J, 4)).copy()
        job = LocalToModelJob(sk, n, method, rigid=True, varying_rotations=vr, varying_translations=vt)
        auto = LocalToModelJob(sk, n, rigid=True, varying_rotations=vr, varying_translations=vt)
        assert auto.method == ("rigid-chain" if n < 8 else "rigid-chain-levels")
        job.set_local_trs(t0, r0)
        for _ in range(3):
            t, r = t0.copy(), r0.copy()
            t[:, vt] = rng.normal(size=(n, vt.size, 3))
            r[:, vr] = quat.normalize(rng.normal(size=(n, vr.size, 4)))
            job.set_local_trs(t, r)
            ref = local_to_model(sk, transform.compose_trs(t, r, np.ones((n, J, 3))))
            assert np.abs(job.run() - ref).max() < 1e-12


@pytest.mark.parametrize("n", [100, 300])
def test_rigid_chain_levels_blocks_match_reference(n):
    """Many characters: the constant map is split into per-limb blocks (a hand's joints read
    only its ancestors' rows); the blocks' products equal the reference to 1e-12."""
    rng = np.random.default_rng(n)
    sk = synthetic.humanoid_skeleton()
    J = sk.num_joints
    roots = np.nonzero(sk.parents < 0)[0]
    vr = np.nonzero(rng.random(J) < 0.5)[0]
    job = LocalToModelJob(sk, n, "rigid-chain-levels", rigid=True, varying_rotations=vr, varying_translations=roots)
    t = np.broadcast_to(rng.normal(size=(1, J, 3)), (n, J, 3)).copy()
    r = np.broadcast_to(quat.normalize(rng.normal(size=(1, J, 4))), (n, J, 4)).copy()
    job.set_local_trs(t, r)
    job.run()
    assert len(job._chain._blocks) > 1  # the split happened
    for _ in range(2):
        t[:, roots] = rng.normal(size=(n, roots.size, 3))
        r[:, vr] = quat.normalize(rng.normal(size=(n, vr.size, 4)))
        job.set_local_trs(t, r)
        ref = local_to_model(sk, transform.compose_trs(t, r, np.ones((n, J, 3))))
        assert np.abs(job.run() - ref).max() < 1e-12


def test_single_character_blend_runs(bank):
    """One character takes the columns-first blend (``_solo_blend``), which the equality
    tests above then compare with the general frame."""
    defn = AnimatorDef.load(scene_path("animators/player.json"))
    g = AnimatorGroup(defn, bank, 1)
    assert g._lean._solo and g._lean._direct is not None
    g.set_float("speed", 1.2)
    g.set_float("velocity_z", 1.2)
    g.set_bool("aim_right", True)
    for _ in range(30):
        g.update(DT)
    assert g._lean._solo_bufs and g.last_sample_count >= 2


def test_rigid_chain_rejects_what_it_cannot_do():
    sk = synthetic.humanoid_skeleton()
    child = int(np.nonzero(sk.parents >= 0)[0][0])
    with pytest.raises(ValueError, match="root"):
        LocalToModelJob(sk, 1, "rigid-chain", rigid=True, varying_rotations=[], varying_translations=[child])
    # auto falls back to "rigid" for a varying non-root translation, or without the varying sets
    assert LocalToModelJob(sk, 1, rigid=True, varying_rotations=[], varying_translations=[child]).method == "rigid"
    assert LocalToModelJob(sk, 1, rigid=True).method == "rigid"
    with pytest.raises(ValueError, match="needs"):
        LocalToModelJob(sk, 1, "rigid-chain", rigid=True)
    job = LocalToModelJob(sk, 2, rigid=True, varying_rotations=[1], varying_translations=[])
    t = np.zeros((2, sk.num_joints, 3))
    t[1, 5] = 1.0  # a static joint that differs between characters
    job.set_local_trs(t, np.broadcast_to(quat.IDENTITY, (2, sk.num_joints, 4)))
    with pytest.raises(ValueError, match="differ"):
        job.run()
