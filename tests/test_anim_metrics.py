"""Foot-slide measurement: a planted foot stays put when the playback rate follows the speed."""

from __future__ import annotations

import numpy as np
import pytest

from anima_app.anim import synthetic
from anima_app.anim.bank import ClipBank
from anima_app.anim.controller import AnimatorDef
from anima_app.anim.metrics import foot_slide, without_speed_matching
from anima_app.resources import scene_path


@pytest.fixture(scope="module")
def bank():
    sk = synthetic.humanoid_skeleton()
    return ClipBank.build(synthetic.player_clips(sk), sk)


def test_planted_foot_barely_slides_at_a_clip_speed(bank):
    d = AnimatorDef.load(scene_path("animators/townsfolk.json"))
    r = foot_slide(d, bank, [synthetic.WALK_SPEED, synthetic.RUN_SPEED], seconds=2.0, warmup=1.0)
    for x in r:
        assert x["planted_by"] == "curve"
        assert 0.2 < x["planted_fraction"] < 0.7
        assert x["slide_ratio"] < 0.05  # under 5 % of the ground speed


def test_rate_matching_removes_the_slide_past_the_fastest_clip(bank):
    d = AnimatorDef.load(scene_path("animators/player.json"))
    speed = [4.5]  # faster than Run (3.5): the clip must play faster
    matched = foot_slide(d, bank, speed, seconds=2.0, warmup=1.0)[0]
    unmatched = foot_slide(without_speed_matching(d), bank, speed, seconds=2.0, warmup=1.0)[0]
    assert unmatched["slide_speed"] == pytest.approx(4.5 - synthetic.RUN_SPEED, rel=0.25)
    assert matched["slide_speed"] < 0.25 * unmatched["slide_speed"]


def test_height_based_planting_without_curves(bank):
    d = AnimatorDef.load(scene_path("animators/townsfolk.json"))
    r = foot_slide(d, bank, [synthetic.WALK_SPEED], seconds=2.0, warmup=1.0, planted_by="height")[0]
    assert r["planted_by"] == "height" and np.isfinite(r["slide_speed"])
    assert r["slide_ratio"] < 0.1
