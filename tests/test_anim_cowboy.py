"""The animator on the real player character (scenes/characters/cowboy.glb, issue 4)."""

from __future__ import annotations

import numpy as np
import pytest

from anima_app.anim.animator import AnimatorGroup
from anima_app.anim.bank import ClipBank
from anima_app.anim.clip import sample_clip, sample_curve
from anima_app.anim.controller import AnimatorDef
from anima_app.anim.metrics import foot_slide, without_speed_matching
from anima_app.mathx import quat
from anima_app.resources import scene_path


@pytest.fixture(scope="module")
def cowboy():
    path = scene_path("characters/cowboy.glb")
    if not path.exists():
        pytest.skip(f"{path} is not built")
    from anima_app.assets.gltf import load_gltf

    model = load_gltf(path)
    return model, ClipBank.build(model.clips, model.skeleton)


def test_bank_reproduces_the_cowboys_clips(cowboy):
    model, bank = cowboy
    assert bank.exact.all()  # every clip is keyed on its frame grid (float32 key times)
    rng = np.random.default_rng(4)
    for ci, c in enumerate(model.clips):
        t = np.concatenate([rng.uniform(c.start, c.duration, 80), [c.start, c.duration]])
        ex = sample_clip(c, model.skeleton, t)
        got, cv = bank.sample_time(ci, t)
        assert np.abs(got.translations - ex.translations).max() < 1e-12
        assert np.abs(quat.align_to(got.rotations, ex.rotations) - ex.rotations).max() < 1e-12
        for k, name in enumerate(bank.curve_names):
            if c.curve(name) is not None:
                assert np.abs(sample_curve(c.curve(name), t) - cv[:, k]).max() < 1e-12


@pytest.mark.parametrize("name", ["player.json", "townsfolk.json"])
def test_controllers_play_the_cowboy(cowboy, name):
    model, bank = cowboy
    d = AnimatorDef.load(scene_path(f"animators/{name}"))
    g = AnimatorGroup(d, bank, 3)
    g.set_float("speed", [0.0, 1.4, 3.5])
    if "velocity_z" in g.param_names:
        g.set_float("velocity_z", [0.0, 1.4, 3.5])
        g.set_bool("aim_right", [False, True, False])
    for _ in range(60):
        g.update(1 / 60)
    assert np.all(np.isfinite(g.model_matrices))
    walk = g.curve("IKLeftFootWeight")
    assert walk.shape == (3,) and np.all((walk >= 0.0) & (walk <= 1.0))
    assert g.state_name(0) == "Standing" and g.state_name(1) != "Standing"


def test_cowboy_feet_stay_planted_at_clip_speeds(cowboy):
    """Issue 5 item 2: a planted foot's world-space slide with rate matching."""
    model, bank = cowboy
    d = AnimatorDef.load(scene_path("animators/player.json"))
    walk = model.clip("Walk").nominal_speed
    r = foot_slide(d, bank, [walk, 4.0], seconds=2.0, warmup=1.0)
    assert r[0]["slide_ratio"] < 0.02  # walking: under 2 % of the ground speed
    assert r[1]["slide_ratio"] < 0.05  # sprinting past Run: the rate keeps the feet with the ground
    unmatched = foot_slide(without_speed_matching(d), bank, [4.0], seconds=2.0, warmup=1.0)[0]
    assert unmatched["slide_speed"] > 4.0 * r[1]["slide_speed"]
