"""The foot IK (method full) replays recorded stairs frames exactly as before its speed-up.

``tests/golden/footik_replay.npz`` holds 48 consecutive frames of the player walking up
``stairs_straight`` (``anima bench footik``'s recording: local pose, placement, weight
curves, step pop, IK weight) and the solver's outputs on them, captured with the foot IK as
it was before it was made faster: every 4th frame, the model matrices of the legs and the
hips, the local rotations of the legs, the hips' local translation, the goals, the hips
offset and the locks, for one character and for a batch of four (each replaying the frames
from its own offset). The solver must reproduce them to 1e-9.

Regenerate (only when the IK's results are meant to change):
``ANIMA_FOOTIK_REPLAY_REGEN=1 python -m pytest tests/test_foot_ik_replay.py``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from footik_support import cowboy, settings, world

from anima_app.anim.foot_ik import FootIK
from anima_app.anim.pose import Pose, local_to_model

GOLDEN = Path(__file__).resolve().parent / "golden" / "footik_replay.npz"
FRAMES = 48
EVERY = 4
BATCH_OFFSETS = (0, 12, 24, 36)
DT = 1.0 / 60.0


def _record_frames() -> dict:
    """Inputs of FRAMES frames of the bench's stairs route (from its 100th frame)."""
    import anima_app.bench.footik as fb

    got = {}

    def grab(rig, world_, st, fk, n, frames):
        got["fk"] = fk
        return {}

    orig = fb._batch_timing
    fb._batch_timing = grab
    try:
        fb.run_bench("scenes/test_scene.json", "characters/cowboy.glb", "animators/player.json",
                     ["stairs_straight"], 40.0, 1, None, log=lambda *a: None)
    finally:
        fb._batch_timing = orig
    sel = got["fk"][100:100 + FRAMES]
    return {"translations": np.array([f[1] for f in sel]), "rotations": np.array([f[2] for f in sel]),
            "scales": np.array([f[3] for f in sel]), "W": np.array([f[4] for f in sel]),
            "curves": np.array([f[5] for f in sel]), "step_dy": np.array([f[6] for f in sel]),
            "weight": np.array([f[7] for f in sel])}


def _replay(rec: dict, offsets) -> dict:
    model, rig, _ = cowboy()
    n = len(offsets)
    ik = FootIK(rig, world(), [settings("full") for _ in range(n)])
    out = {k: [] for k in ("legs_ms", "hips_ms", "leg_rot", "hips_t", "goals", "hips_off", "locked", "casts")}
    cols = np.concatenate([rig.upper, rig.lower, rig.foot])
    leg8 = np.concatenate([rig.upper, rig.lower, rig.foot, rig.toes])
    for f in range(FRAMES):
        k = [(f + o) % FRAMES for o in offsets]
        pose = Pose(rec["translations"][k].copy(), rec["rotations"][k].copy(), rec["scales"][k].copy())
        mm = local_to_model(model.skeleton, pose.local_matrices().astype(np.float64))
        ik.solve(mm, pose, rec["W"][k], rec["curves"][k], rec["step_dy"][k], DT, weight=rec["weight"][k])
        if f % EVERY == 0:
            out["legs_ms"].append(mm[:, leg8])
            out["hips_ms"].append(mm[:, rig.hips])
            out["leg_rot"].append(pose.rotations[:, cols])
            out["hips_t"].append(pose.translations[:, rig.hips])
            out["goals"].append(ik.goal_ws.copy())
            out["hips_off"].append(ik.hips_offset.copy())
            out["locked"].append(ik.locked.astype(np.float64))
            out["casts"].append(np.float64(ik.casts))
    return {k: np.array(v) for k, v in out.items()}


def _regen():
    rec = _record_frames()
    data = {f"in_{k}": v for k, v in rec.items()}
    for tag, offs in (("one", (0,)), ("four", BATCH_OFFSETS)):
        data.update({f"{tag}_{k}": v for k, v in _replay(rec, offs).items()})
    np.savez_compressed(GOLDEN, **data)


def _load():
    if os.environ.get("ANIMA_FOOTIK_REPLAY_REGEN"):
        _regen()
    with np.load(GOLDEN) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "numpy"])
@pytest.mark.parametrize("tag,offsets", [("one", (0,)), ("four", BATCH_OFFSETS)])
def test_replay_matches_the_recorded_results(monkeypatch, tag, offsets, compiled):
    """Both the compiled steps (the default) and the numpy steps reproduce the recording."""
    import anima_app.anim.foot_kernels as fkern

    monkeypatch.setattr(fkern, "ENABLED", compiled)
    data = _load()
    rec = {k[3:]: v for k, v in data.items() if k.startswith("in_")}
    got = _replay(rec, offsets)
    assert got["casts"].sum() > 0  # the frames do cast (not all reused)
    assert 0.0 < got["locked"].mean() < 1.0  # feet lock and let go in these frames
    for k, v in got.items():
        ref = data[f"{tag}_{k}"]
        assert v.shape == ref.shape, k
        np.testing.assert_allclose(v, ref, rtol=0.0, atol=1e-9, err_msg=f"{tag}: {k}")


@pytest.mark.parametrize("offsets", [(0,), (0, 7, 19), tuple(range(0, 45, 5))])
def test_compiled_and_numpy_steps_agree(monkeypatch, offsets):
    """The compiled steps (anim/foot_kernels.py) and the numpy steps of foot_ik.py give the
    same results on the recorded frames, at each group size."""
    import anima_app.anim.foot_kernels as fkern

    fkern.prepare()
    data = _load()
    rec = {k[3:]: v for k, v in data.items() if k.startswith("in_")}
    got = {}
    for tag, on in (("compiled", True), ("numpy", False)):
        monkeypatch.setattr(fkern, "ENABLED", on)
        got[tag] = _replay(rec, offsets)
    assert got["compiled"]["casts"].sum() > 0
    assert 0.0 < got["compiled"]["locked"].mean() < 1.0
    for k, v in got["compiled"].items():
        np.testing.assert_allclose(v, got["numpy"][k], rtol=0.0, atol=1e-9, err_msg=k)


def _replay_models(rec, parts, every=EVERY):
    """Replay the recorded frames for characters of several models: ``parts`` is a list of
    (model, rig, offsets); one FootIK per part, or one for all (``pooled``). The recorded
    local rotations drive each model's skeleton with its own rest translations (the hips'
    recorded translation kept). Returns {"separate": ..., "pooled": ...} of per-frame
    outputs, characters in the parts' order."""

    def pose_of(model, rig, k):
        skel = model.skeleton
        tr = np.broadcast_to(skel.rest_translations, rec["translations"][k].shape).copy()
        tr[:, rig.hips] = rec["translations"][k][:, rig.hips]
        pose = Pose(tr, rec["rotations"][k].copy(), rec["scales"][k].copy())
        return pose, local_to_model(skel, pose.local_matrices().astype(np.float64))

    out = {}
    for mode in ("separate", "pooled"):
        if mode == "separate":
            iks = [FootIK(rig, world(), [settings("full") for _ in offs]) for _, rig, offs in parts]
        else:
            rigs = [rig for _, rig, offs in parts for _ in offs]
            iks = [FootIK(rigs, world(), [settings("full") for _ in rigs])]
        frames = []
        for f in range(FRAMES):
            got_mm, got_rot, got_goal, got_hips = [], [], [], []
            inputs = []
            for model, rig, offs in parts:
                k = [(f + o) % FRAMES for o in offs]
                pose, mm = pose_of(model, rig, k)
                inputs.append((pose, mm, k))
            if mode == "separate":
                for ik, (pose, mm, k) in zip(iks, inputs):
                    ik.solve(mm, pose, rec["W"][k], rec["curves"][k], rec["step_dy"][k], DT, weight=rec["weight"][k])
                    got_goal.append(ik.goal_ws.copy())
                    got_hips.append(ik.hips_offset.copy())
            else:
                k = [i for _, _, kk in inputs for i in kk]
                mm = np.concatenate([m for _, m, _ in inputs])
                pose = Pose(*(np.concatenate([getattr(p, a) for p, _, _ in inputs])
                              for a in ("translations", "rotations", "scales")))
                iks[0].solve(mm, pose, rec["W"][k], rec["curves"][k], rec["step_dy"][k], DT, weight=rec["weight"][k])
                got_goal.append(iks[0].goal_ws.copy())
                got_hips.append(iks[0].hips_offset.copy())
                inputs = [(pose, mm, k)]
            for pose, mm, _ in inputs:
                got_mm.append(mm)
                got_rot.append(pose.rotations)
            if f % every == 0:
                frames.append({"mm": np.concatenate(got_mm), "rot": np.concatenate(got_rot),
                               "goal": np.concatenate(got_goal), "hips": np.concatenate(got_hips)})
        out[mode] = frames
    return out


def test_one_foot_ik_for_two_models_equals_one_per_model(monkeypatch):
    """A FootIK over characters of different models (the same joint layout, each with its
    own bone lengths, axes and soles) gives each character what a FootIK of its model alone
    gives."""
    from anima_app.anim.leg_rig import LegRig
    from anima_app.assets.gltf import load_gltf

    data = _load()
    rec = {k[3:]: v for k, v in data.items() if k.startswith("in_")}
    cow, cow_rig, _ = cowboy()
    old = load_gltf(Path(__file__).resolve().parent.parent / "scenes" / "characters" / "oldman.glb")
    old_rig = LegRig.from_skeleton(old.skeleton)
    assert not np.allclose(old_rig.bone_lengths, cow_rig.bone_lengths)  # really two rigs
    got = _replay_models(rec, [(old, old_rig, (0, 17)), (cow, cow_rig, (5,)), (old, old_rig, (30,))])
    assert not np.allclose(got["pooled"][5]["goal"][0], got["pooled"][5]["goal"][2])  # not all alike
    for a, b in zip(got["separate"], got["pooled"]):
        for k in a:
            np.testing.assert_allclose(b[k], a[k], rtol=0.0, atol=1e-9, err_msg=k)


def test_one_foot_ik_needs_one_joint_layout():
    from anima_app.anim.leg_rig import LegRig
    from anima_app.anim.skeleton import Skeleton
    from anima_app.errors import JobError

    _, rig, _ = cowboy()
    sk = rig.skeleton
    # the same joints with one more at the end: another layout
    more = Skeleton(sk.names + ("Extra",), np.append(sk.parents, 0).astype(sk.parents.dtype),
                    np.vstack([sk.rest_translations, [[0.0, 0.1, 0.0]]]),
                    np.vstack([sk.rest_rotations, [[0.0, 0.0, 0.0, 1.0]]]), np.vstack([sk.rest_scales, [[1.0] * 3]]))
    other = LegRig.from_skeleton(more)
    with pytest.raises(JobError, match="joint layout"):
        FootIK([rig, other], world(), [settings("full"), settings("full")])
