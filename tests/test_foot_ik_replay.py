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


@pytest.mark.parametrize("tag,offsets", [("one", (0,)), ("four", BATCH_OFFSETS)])
def test_replay_matches_the_recorded_results(tag, offsets):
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
def test_scalar_and_batched_paths_agree(monkeypatch, offsets):
    """The Python-float paths for small groups (legs, hips, tilts) and the batched numpy
    paths give the same results on the recorded frames, whatever the group size."""
    import anima_app.anim.foot_ik as fik

    data = _load()
    rec = {k[3:]: v for k, v in data.items() if k.startswith("in_")}
    got = {}
    for tag, limit in (("scalar", 10_000), ("batched", 0)):
        for name in fik.SMALL_GROUP_LIMITS:
            monkeypatch.setattr(fik, name, limit)
        got[tag] = _replay(rec, offsets)
    assert got["scalar"]["casts"].sum() > 0
    for k, v in got["scalar"].items():
        np.testing.assert_allclose(v, got["batched"][k], rtol=0.0, atol=1e-9, err_msg=k)
