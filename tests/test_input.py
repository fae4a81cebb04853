import json

import pytest

from anima_app.errors import InputScriptError
from anima_app.input import InputScript, LiveInput, Recorder


def script(events, **kw):
    return InputScript.from_dict({"format": "anima-input", "version": 1, "events": events, **kw})


def test_key_down_up_and_press_edges():
    s = script([
        {"frame": 2, "key": "W", "action": "down"},
        {"t": 5 / 60, "key": "W", "action": "up"},
        {"frame": 3, "key": "F1", "action": "press"},
    ])
    states = [s.state(i) for i in range(7)]
    assert [("W" in st.keys) for st in states] == [False, False, True, True, True, False, False]
    assert states[2].pressed == {"W"} and states[5].released == {"W"}
    assert "F1" in states[3].pressed and "F1" in states[3].keys
    assert "F1" not in states[4].keys and "F1" in states[4].released


def test_mouse_motion_sums_within_a_step_and_resets():
    s = script([
        {"frame": 1, "mouse_move": [3, 1]},
        {"frame": 1, "mouse_move": [2, -4]},
        {"frame": 1, "button": "right", "action": "down"},
    ])
    assert s.state(0).mouse_delta == (0.0, 0.0)
    st = s.state(1)
    assert st.mouse_delta == (5.0, -3.0) and st.buttons == {"right"} and st.buttons_pressed == {"right"}
    st2 = s.state(2)
    assert st2.mouse_delta == (0.0, 0.0) and st2.buttons == {"right"} and not st2.buttons_pressed


def test_replay_is_deterministic_and_rewinds():
    s = script([{"frame": i, "mouse_move": [i * 0.1, 0]} for i in range(0, 50, 3)])
    a = [s.state(i) for i in range(60)]
    b = [s.state(i) for i in range(60)]  # asking for step 0 again rewinds
    assert a == b


def test_recording_replays_bit_for_bit(tmp_path):
    rec = Recorder()
    li = LiveInput(recorder=rec)
    live_states = []
    for step in range(40):
        if step == 3:
            li.key("W", True)
            li.mouse_move(1.25, -0.5)
        if step == 10:
            li.button("left", True)
            li.key("W", False)
        if step == 12:
            li.focus(False)
        live_states.append(li.state(step))
    path = tmp_path / "rec.json"
    rec.save(path)
    replay = InputScript.load(path)
    assert [replay.state(i) for i in range(40)] == live_states


def test_focus_loss_releases_held_keys():
    s = script([{"frame": 0, "key": "W", "action": "down"}, {"frame": 2, "focus": False}])
    s.state(0)
    s.state(1)
    st = s.state(2)
    assert not st.keys and "W" in st.released and not st.focused


BAD = [
    ({"format": "x", "version": 1, "events": []}, "/format"),
    ({"format": "anima-input", "version": 9, "events": []}, "/version"),
    ({"format": "anima-input", "version": 1}, "/events"),
    ({"format": "anima-input", "version": 1, "events": [], "extra": 1}, "/extra"),
    ({"format": "anima-input", "version": 1, "step_hz": 0, "events": []}, "/step_hz"),
    ({"format": "anima-input", "version": 1, "events": [{"key": "W", "action": "down"}]}, "/events/0"),
    ({"format": "anima-input", "version": 1, "events": [{"frame": -1, "key": "W", "action": "down"}]},
     "/events/0/frame"),
    ({"format": "anima-input", "version": 1, "events": [{"t": float("nan"), "key": "W", "action": "down"}]},
     "/events/0/t"),
    ({"format": "anima-input", "version": 1, "events": [{"frame": 1, "key": "WW", "action": "down"}]},
     "/events/0/key"),
    ({"format": "anima-input", "version": 1, "events": [{"frame": 1, "key": "W", "action": "hold"}]},
     "/events/0/action"),
    ({"format": "anima-input", "version": 1, "events": [{"frame": 1, "mouse_move": [1]}]},
     "/events/0/mouse_move"),
    ({"format": "anima-input", "version": 1, "events": [{"frame": 1, "button": "left"}]}, "/events/0/action"),
    ({"format": "anima-input", "version": 1, "events": [{"frame": 1, "key": "W", "button": "left",
                                                           "action": "down"}]}, "/events/0"),
    ({"format": "anima-input", "version": 1, "events": ["W"]}, "/events/0"),
    ([1, 2], "/"),
]


@pytest.mark.parametrize("doc,where", BAD)
def test_bad_scripts_name_file_place_and_problem(tmp_path, doc, where):
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(InputScriptError) as ei:
        InputScript.load(p)
    e = ei.value
    assert e.file == str(p) and e.where == where and e.problem
    assert str(p) in str(e) and where in str(e)


def test_garbage_file_reports_line_and_column(tmp_path):
    p = tmp_path / "garbage.json"
    p.write_text('{"format": "anima-input",\n  "version": 1, events: []}')
    with pytest.raises(InputScriptError, match=r"line 2 column"):
        InputScript.load(p)


def test_missing_file(tmp_path):
    with pytest.raises(InputScriptError, match="cannot read"):
        InputScript.load(tmp_path / "nope.json")
