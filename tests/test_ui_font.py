"""The overlay's text and layouts: a Pillow atlas per size, sharp glyphs, scaled layouts."""

from __future__ import annotations

import numpy as np
import pytest

from anima_app.render.context import OffscreenTarget
from anima_app.ui import font as font_mod
from anima_app.ui.draw import UiRenderer
from anima_app.ui.font import FontAtlas, FontCache
from anima_app.ui.menu import ControlsScreen, Menu


@pytest.mark.parametrize("fallback", [False, True])
def test_atlas_measures_text_in_proportion_to_its_size(monkeypatch, fallback):
    if fallback:   # no TrueType file anywhere: Pillow's own scalable font
        monkeypatch.setattr(font_mod, "font_file", lambda bold=False: None)
    small, big = FontAtlas.build(16), FontAtlas.build(32)
    for text in ("Start", "Controls", "first-person view / view of the feet"):
        ratio = big.measure(text) / small.measure(text)
        assert 1.8 < ratio < 2.2, (text, ratio)
    assert set("Start Controls Quit F1 F12 Esc Shift Tab °") <= set(small.glyphs)
    assert small.image[:4, :4].min() == 255, "the white texel for solid fills"
    r, uv = small.layout("Quit", 10.3, 20.7)
    assert r.shape == (4, 4) and np.all(r == np.round(r)), "glyphs sit on whole pixels"
    assert np.all((uv >= 0) & (uv <= 1))


def test_cache_keeps_one_atlas_per_size():
    c = FontCache()
    assert c.get(20) is c.get(20.2) and c.get(20) is not c.get(24) and c.get(20, bold=True) is not c.get(20)
    assert len(c) == 3


def test_text_is_drawn_sharp_at_its_pixel_size(gl):
    t = OffscreenTarget(gl, (320, 80), samples=0)
    ui = UiRenderer(gl)
    t.use()
    gl.clear(0.0, 0.0, 0.0)
    b = ui.begin(t.size)
    b.text("Controls", 10, 10, size=40, color=(1, 1, 1, 1))
    ui.draw(b, t)
    img = t.read_rgb()[..., 0].astype(int)
    ink = img > 20
    assert ink.sum() > 400
    # crisp: most inked pixels are fully covered, few are in-between (no scaled, blurred atlas)
    assert np.mean(img[ink] > 235) > 0.55, np.mean(img[ink] > 235)
    cols = np.nonzero(ink.any(0))[0]
    width = cols.max() - cols.min() + 1
    assert abs(width - ui.fonts.get(40).measure("Controls")) < 8
    ui.release()
    t.release()


def test_layouts_scale_with_the_window():
    for screen, key in ((Menu(), "items"), (ControlsScreen(), "back")):
        big = screen.layout((1280, 720))[key]
        small = screen.layout((640, 360))[key]
        big = big if isinstance(big, list) else [big]
        small = small if isinstance(small, list) else [small]
        for a, b in zip(big, small):
            assert b.w == pytest.approx(a.w / 2) and b.h == pytest.approx(a.h / 2)
            assert b.center[0] == pytest.approx(a.center[0] / 2) and b.center[1] == pytest.approx(a.center[1] / 2)
    # a wide window: centred, scaled by the smaller side
    wide = Menu().layout((2560, 720))["items"][0]
    assert wide.center[0] == pytest.approx(1280) and wide.w == pytest.approx(Menu().layout((1280, 720))["items"][0].w)
