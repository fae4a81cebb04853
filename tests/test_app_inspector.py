"""The inspector (Tab) changes the running foot IK: clicks on its widgets, headless."""

from __future__ import annotations

import json

import pytest

from anima_app.app.game_app import AppOptions, HeadlessGame
from anima_app.input import LiveInput

SIZE = (1280, 720)


@pytest.fixture(scope="module")
def scene_def():
    from anima_app.commands.shot import resolve_scene
    from anima_app.scene import load_scene

    return load_scene(resolve_scene("scenes/test_scene.json"))


def click(g: HeadlessGame, live: LiveInput, x: float, y: float) -> None:
    live.mouse_pos(x, y)
    g.frame()
    live.button("left", True)
    g.frame()
    live.button("left", False)
    g.frame()


def rect(insp, pointer: str):
    hits = [r for k, r in insp.widget_rects.items() if k.startswith("player") and k.endswith(":" + pointer)]
    assert len(hits) == 1, sorted(insp.widget_rects)
    return hits[0]


def test_inspector_widgets_change_the_player_foot_ik_and_save(gl, scene_def, tmp_path):
    live = LiveInput()
    with HeadlessGame(SIZE, live, AppOptions(start=True, npcs=2), samples=0, ctx=gl, scene_def=scene_def) as g:
        anim = g.app.session.animation
        settings = anim.settings(0).copy()
        object.__setattr__(settings, "file", str(tmp_path / "cowboy.footik.json"))
        anim.set_settings(0, settings)
        g.run(2)
        ik, k = anim.foot_ik(0)
        assert ik.params.foot_speed[k] == pytest.approx(0.35)
        live.key("TAB", True)
        g.frame()
        live.key("TAB", False)
        g.frame()
        g.frame()
        app = g.app
        assert app.inspector_open and not g.platform.mouse_captured
        insp = app.inspector
        assert [c.name.split(" (")[0] for c in insp.characters] == ["player", "townsfolk 1", "townsfolk 2"]
        assert len({id(c.settings) for c in insp.characters}) == 3   # each row has its own settings
        # a click at 80 % of the footIKSpeed slider sets it near 0.8, and the solver uses it
        x0, y0, x1, y1 = rect(insp, "/footIKSpeed")
        click(g, live, x0 + 0.8 * (x1 - x0), (y0 + y1) / 2)
        assert 0.7 < settings.footIKSpeed < 0.9, settings.footIKSpeed
        ik, k = anim.foot_ik(0)
        assert ik.params.foot_speed[k] == pytest.approx(settings.footIKSpeed)
        # a click on the kneeHints checkbox turns the knee hints off in the solver
        x0, y0, x1, y1 = rect(insp, "/beyond/kneeHints")
        click(g, live, x0 + 6, (y0 + y1) / 2)
        assert settings.beyond["kneeHints"] is False
        ik, k = anim.foot_ik(0)
        assert not bool(ik.params.kneeHints[k])
        # the method, as the combo sets it: the row is solved by a thesis FootIK now
        assert insp.apply(settings, "/method", "thesis")
        g.run(2)
        ik, k = anim.foot_ik(0)
        assert ik.method == "thesis" and anim.method(0) == "thesis"
        # a value out of range is refused with the file, the setting and the problem
        assert not insp.apply(settings, "/maxAnkleRotation", 500.0)
        assert "maxAnkleRotation" in insp.message and "180" in insp.message
        assert settings.maxAnkleRotation == pytest.approx(40.0)
        # Save to file
        x0, y0, x1, y1 = rect(insp, "save")
        click(g, live, (x0 + x1) / 2, (y0 + y1) / 2)
        doc = json.loads((tmp_path / "cowboy.footik.json").read_text())
        assert doc["method"] == "thesis" and doc["beyond"]["kneeHints"] is False
        assert doc["footIKSpeed"] == pytest.approx(settings.footIKSpeed)
        # the player keeps walking with the inspector open (keyboard), but does not look around
        yaw = app.session.camera.yaw
        live.mouse_move(300.0, 0.0)
        live.key("W", True)
        start = app.session.player_position.copy()
        g.run(30)
        live.key("W", False)
        assert app.session.camera.yaw == yaw
        assert float(((app.session.player_position - start)[[0, 2]] ** 2).sum()) ** 0.5 > 0.3


def test_the_inspector_switches_the_characters_contacts(gl, scene_def):
    """The Debug section's "characters keep apart" checkbox reaches the session: off, the
    step moves the characters without their contacts; on again, with them."""
    from anima_app.app.game_app import CONTACTS_TOGGLE

    live = LiveInput()
    with HeadlessGame(SIZE, live, AppOptions(start=True, npcs=1), samples=0, ctx=gl, scene_def=scene_def) as g:
        g.run(2)
        app = g.app
        assert app.session.characters_collide
        live.key("TAB", True)
        g.frame()
        live.key("TAB", False)
        g.frame()
        g.frame()
        x0, y0, x1, y1 = app.inspector.widget_rects[f"toggle:{CONTACTS_TOGGLE}"]
        click(g, live, x0 + 6, (y0 + y1) / 2)
        g.frame()   # (the next step takes it)
        assert app.toggles[CONTACTS_TOGGLE] == [False] and not app.session.characters_collide
        click(g, live, x0 + 6, (y0 + y1) / 2)
        g.frame()
        assert app.toggles[CONTACTS_TOGGLE] == [True] and app.session.characters_collide
