"""Render quality presets (anima_app.render.quality) and the --quality option."""

from __future__ import annotations

import argparse

import pytest

from anima_app.errors import AnimaError
from anima_app.render.quality import (
    APP_DEFAULT,
    QUALITIES,
    SHOT_DEFAULT,
    add_quality_argument,
    quality,
    resolve_quality,
)
from anima_app.render.renderer import RenderSettings


def _args(argv, default="high"):
    p = argparse.ArgumentParser()
    add_quality_argument(p, default)
    return p.parse_args(argv)


def test_presets_get_cheaper_from_high_to_low():
    hi, med, lo = QUALITIES["high"], QUALITIES["medium"], QUALITIES["low"]
    assert hi.samples > med.samples >= lo.samples == 0
    assert hi.settings.pcf_taps > med.settings.pcf_taps > lo.settings.pcf_taps == 1
    assert lo.settings.shadows.size <= med.settings.shadows.size <= hi.settings.shadows.size


def test_high_is_the_default_renderer_so_shots_and_goldens_are_unchanged():
    assert SHOT_DEFAULT == "high" and APP_DEFAULT in QUALITIES
    hi = QUALITIES["high"]
    assert hi.settings == RenderSettings() and hi.samples == 4


def test_samples_override_the_preset():
    q, samples = resolve_quality(_args(["--quality", "low"]))
    assert (q.name, samples) == ("low", 0)
    q, samples = resolve_quality(_args(["--quality", "low", "--samples", "4"]))
    assert (q.name, samples, q.settings.pcf_taps) == ("low", 4, 1)
    assert resolve_quality(_args([]))[1] == 4


def test_bad_names_and_taps_are_clear_errors():
    with pytest.raises(AnimaError, match="--quality: expected one of high, medium, low"):
        quality("ultra")
    with pytest.raises(SystemExit):
        _args(["--quality", "ultra"])
    with pytest.raises(AnimaError, match="--samples"):
        resolve_quality(_args(["--samples", "x"]))
    with pytest.raises(ValueError, match="pcf_taps"):
        RenderSettings(pcf_taps=2)
