"""Input as plain values: an ``InputState`` snapshot per simulation step.

The snapshot comes either from live GLFW events (``LiveInput``, fed by the window's
callbacks) or from an **input script** (``InputScript``): a versioned JSON file of timed
key, button and mouse events. Events are bound to simulation steps, never to wall-clock
time, so the same script always gives the same simulation, bit for bit. ``Recorder``
turns live input into a script (``anima --record F``).

Script format (docs/input-script.md)::

    {"format": "anima-input", "version": 1, "step_hz": 60,
     "events": [
       {"frame": 0,  "key": "W", "action": "down"},
       {"t": 2.5,    "key": "W", "action": "up"},
       {"frame": 90, "key": "F1", "action": "press"},
       {"frame": 30, "mouse_move": [120.0, -10.0]},
       {"frame": 40, "button": "right", "action": "down"},
       {"frame": 50, "mouse_pos": [640, 360]}
     ]}

``t`` (seconds) is converted to the step ``round(t * step_hz)``; ``press`` is down at that
step and up at the next. Events within one step apply in file order.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputScriptError

FORMAT = "anima-input"
VERSION = 1

KEYS = frozenset(
    [chr(c) for c in range(ord("A"), ord("Z") + 1)]
    + [str(d) for d in range(10)]
    + [f"F{i}" for i in range(1, 13)]
    + ["UP", "DOWN", "LEFT", "RIGHT", "SPACE", "LEFT_SHIFT", "RIGHT_SHIFT", "LEFT_CONTROL",
       "RIGHT_CONTROL", "LEFT_ALT", "RIGHT_ALT", "ESCAPE", "ENTER", "TAB", "BACKSPACE",
       "HOME", "END", "PAGE_UP", "PAGE_DOWN", "MINUS", "EQUAL"]
)
BUTTONS = frozenset(["left", "right", "middle"])
ACTIONS = frozenset(["down", "up", "press"])


@dataclass(frozen=True)
class InputState:
    """What the player does during one simulation step.

    ``keys``/``buttons`` are held at the end of the step; ``pressed``/``released`` (and
    ``buttons_pressed``) went down/up during it. ``mouse_delta`` is the mouse motion in
    pixels summed over the step (+x right, +y down, as GLFW reports it). ``mouse_pos``
    is the cursor position (for menus), ``focused`` whether the window has focus.
    """

    step: int = 0
    keys: frozenset[str] = frozenset()
    pressed: frozenset[str] = frozenset()
    released: frozenset[str] = frozenset()
    buttons: frozenset[str] = frozenset()
    buttons_pressed: frozenset[str] = frozenset()
    buttons_released: frozenset[str] = frozenset()
    mouse_delta: tuple[float, float] = (0.0, 0.0)
    mouse_pos: tuple[float, float] | None = None
    scroll: float = 0.0
    focused: bool = True

    def held(self, *names: str) -> bool:
        return any(n in self.keys for n in names)

    def went_down(self, *names: str) -> bool:
        return any(n in self.pressed for n in names)


EMPTY = InputState()


@dataclass(frozen=True)
class InputEvent:
    step: int
    kind: str  # "key" | "button" | "mouse_move" | "mouse_pos" | "scroll" | "focus"
    name: str = ""
    action: str = ""
    value: tuple[float, float] = (0.0, 0.0)


class _Accumulator:
    """Builds InputStates from events, one step at a time (shared by live and scripted input)."""

    def __init__(self):
        self.keys: set[str] = set()
        self.buttons: set[str] = set()
        self.mouse_pos: tuple[float, float] | None = None
        self.focused = True
        self._reset_step()

    def _reset_step(self):
        self.pressed: set[str] = set()
        self.released: set[str] = set()
        self.bpressed: set[str] = set()
        self.breleased: set[str] = set()
        self.dx = 0.0
        self.dy = 0.0
        self.scroll = 0.0
        self.release_next: list[tuple[str, str]] = []

    def apply(self, ev: InputEvent) -> None:
        if ev.kind == "key":
            self._press(ev.name, ev.action, self.keys, self.pressed, self.released)
        elif ev.kind == "button":
            self._press(ev.name, ev.action, self.buttons, self.bpressed, self.breleased)
        elif ev.kind == "mouse_move":
            self.dx += ev.value[0]
            self.dy += ev.value[1]
        elif ev.kind == "mouse_pos":
            self.mouse_pos = (float(ev.value[0]), float(ev.value[1]))
        elif ev.kind == "scroll":
            self.scroll += ev.value[1]
        elif ev.kind == "focus":
            self.focused = ev.action == "down"
            if not self.focused:  # focus loss releases everything held
                self.released |= self.keys
                self.breleased |= self.buttons
                self.keys.clear()
                self.buttons.clear()

    def _press(self, name, action, held, pressed, released):
        if action in ("down", "press"):
            if name not in held:
                pressed.add(name)
            held.add(name)
            if action == "press":
                self.release_next.append((name, "key" if held is self.keys else "button"))
        else:
            if name in held:
                released.add(name)
            held.discard(name)

    def snapshot(self, step: int) -> InputState:
        state = InputState(
            step=step,
            keys=frozenset(self.keys),
            pressed=frozenset(self.pressed),
            released=frozenset(self.released),
            buttons=frozenset(self.buttons),
            buttons_pressed=frozenset(self.bpressed),
            buttons_released=frozenset(self.breleased),
            mouse_delta=(self.dx, self.dy),
            mouse_pos=self.mouse_pos,
            scroll=self.scroll,
            focused=self.focused,
        )
        pending = self.release_next
        self._reset_step()
        for name, kind in pending:  # "press": up at the next step
            self.apply(InputEvent(step + 1, kind, name, "up"))
        return state


class InputScript:
    """A validated input script; ``state(step)`` replays it one step at a time."""

    def __init__(self, events: Iterable[InputEvent], step_hz: float = 60.0, path: str | None = None):
        self.events = sorted(events, key=lambda e: e.step)  # stable: file order within a step
        self.step_hz = float(step_hz)
        self.path = path
        self._acc = _Accumulator()
        self._next_event = 0
        self._next_step = 0

    @property
    def last_step(self) -> int:
        return self.events[-1].step if self.events else 0

    @classmethod
    def load(cls, path: str | Path) -> InputScript:
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise InputScriptError(p, "/", f"cannot read the file ({exc.strerror})") from None
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputScriptError(p, f"line {exc.lineno} column {exc.colno}", f"invalid JSON: {exc.msg}") from None
        return cls.from_dict(doc, path=str(p))

    @classmethod
    def from_dict(cls, doc: object, path: str | None = None) -> InputScript:
        def err(where, problem):
            return InputScriptError(path, where, problem)

        if not isinstance(doc, dict):
            raise err("/", "the script must be a JSON object")
        unknown = set(doc) - {"format", "version", "step_hz", "events", "description"}
        if unknown:
            raise err(f"/{sorted(unknown)[0]}", "unknown key")
        if doc.get("format") != FORMAT:
            raise err("/format", f"must be {FORMAT!r}")
        if doc.get("version") != VERSION:
            raise err("/version", f"unsupported version {doc.get('version')!r} (this app reads {VERSION})")
        hz = doc.get("step_hz", 60)
        if not _is_num(hz) or not (1 <= hz <= 1000):
            raise err("/step_hz", "must be a number from 1 to 1000")
        evs = doc.get("events")
        if not isinstance(evs, list):
            raise err("/events", "must be a list")
        out = []
        for i, e in enumerate(evs):
            out.append(_parse_event(e, f"/events/{i}", hz, err))
        return cls(out, step_hz=hz, path=path)

    def to_dict(self) -> dict:
        evs = []
        for e in self.events:
            d: dict = {"frame": e.step}
            if e.kind in ("key", "button"):
                d[e.kind] = e.name
                d["action"] = e.action
            elif e.kind == "focus":
                d["focus"] = e.action == "down"
            elif e.kind == "scroll":
                d["scroll"] = e.value[1]
            else:
                d[e.kind] = [e.value[0], e.value[1]]
            evs.append(d)
        return {"format": FORMAT, "version": VERSION, "step_hz": self.step_hz, "events": evs}

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n", encoding="utf-8")

    def reset(self) -> None:
        self._acc = _Accumulator()
        self._next_event = 0
        self._next_step = 0

    def state(self, step: int) -> InputState:
        """The snapshot of ``step``; steps must be asked for in order 0, 1, 2, ..."""
        if step != self._next_step:
            if step < self._next_step:
                self.reset()
            while self._next_step < step:
                self.state(self._next_step)
        evs = self.events
        while self._next_event < len(evs) and evs[self._next_event].step <= step:
            self._acc.apply(evs[self._next_event])
            self._next_event += 1
        self._next_step = step + 1
        return self._acc.snapshot(step)


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _parse_event(e, where, hz, err) -> InputEvent:
    if not isinstance(e, dict):
        raise err(where, "an event must be a JSON object")
    allowed = {"frame", "t", "key", "button", "action", "mouse_move", "mouse_pos", "scroll", "focus"}
    unknown = set(e) - allowed
    if unknown:
        raise err(f"{where}/{sorted(unknown)[0]}", "unknown key")
    if ("frame" in e) == ("t" in e):
        raise err(where, "give exactly one of 'frame' (step number) or 't' (seconds)")
    if "frame" in e:
        f = e["frame"]
        if not isinstance(f, int) or isinstance(f, bool) or f < 0:
            raise err(f"{where}/frame", "must be a non-negative integer")
        step = f
    else:
        t = e["t"]
        if not _is_num(t) or t < 0:
            raise err(f"{where}/t", "must be a non-negative finite number of seconds")
        step = int(round(t * hz))
    if step > 10_000_000:
        raise err(where, "event is more than 10 million steps in")
    kinds = [k for k in ("key", "button", "mouse_move", "mouse_pos", "scroll", "focus") if k in e]
    if len(kinds) != 1:
        raise err(where, "an event needs exactly one of key, button, mouse_move, mouse_pos, scroll, focus")
    kind = kinds[0]
    if kind in ("key", "button"):
        name = e[kind]
        valid = KEYS if kind == "key" else BUTTONS
        if not isinstance(name, str) or name not in valid:
            raise err(f"{where}/{kind}", f"unknown {kind} {name!r}")
        action = e.get("action")
        if action not in ACTIONS:
            raise err(f"{where}/action", f"must be one of {sorted(ACTIONS)}")
        return InputEvent(step, kind, name, action)
    if "action" in e:
        raise err(f"{where}/action", f"'action' does not apply to {kind}")
    if kind in ("mouse_move", "mouse_pos"):
        v = e[kind]
        if not (isinstance(v, list) and len(v) == 2 and all(_is_num(x) for x in v)):
            raise err(f"{where}/{kind}", "must be a list of two finite numbers")
        if any(abs(x) > 1e6 for x in v):
            raise err(f"{where}/{kind}", "value out of range (|x| > 1e6 pixels)")
        return InputEvent(step, kind, value=(float(v[0]), float(v[1])))
    if kind == "scroll":
        v = e[kind]
        if not _is_num(v):
            raise err(f"{where}/scroll", "must be a finite number")
        return InputEvent(step, kind, value=(0.0, float(v)))
    v = e[kind]
    if not isinstance(v, bool):
        raise err(f"{where}/focus", "must be true or false")
    return InputEvent(step, "focus", action="down" if v else "up")


class LiveInput:
    """Collects window events between steps; ``state(step)`` snapshots them.

    The window's callbacks call ``key``, ``button``, ``mouse_move``, ``mouse_pos``,
    ``scroll`` and ``focus``. Every event is also handed to an optional ``Recorder``,
    stamped with the step it will belong to, so a recording replays bit for bit.
    """

    def __init__(self, recorder: Recorder | None = None):
        self._acc = _Accumulator()
        self._step = 0
        self.recorder = recorder

    def _ev(self, ev: InputEvent):
        self._acc.apply(ev)
        if self.recorder is not None:
            self.recorder.events.append(ev)

    def key(self, name: str, down: bool):
        if name in KEYS:
            self._ev(InputEvent(self._step, "key", name, "down" if down else "up"))

    def button(self, name: str, down: bool):
        if name in BUTTONS:
            self._ev(InputEvent(self._step, "button", name, "down" if down else "up"))

    def mouse_move(self, dx: float, dy: float):
        self._ev(InputEvent(self._step, "mouse_move", value=(float(dx), float(dy))))

    def mouse_pos(self, x: float, y: float):
        self._ev(InputEvent(self._step, "mouse_pos", value=(float(x), float(y))))

    def scroll(self, dy: float):
        self._ev(InputEvent(self._step, "scroll", value=(0.0, float(dy))))

    def focus(self, focused: bool):
        self._ev(InputEvent(self._step, "focus", action="down" if focused else "up"))

    def state(self, step: int) -> InputState:
        s = self._acc.snapshot(step)
        self._step = step + 1
        return s


@dataclass
class Recorder:
    """Events seen by a LiveInput, saved as an input script (``anima --record F``)."""

    step_hz: float = 60.0
    events: list[InputEvent] = field(default_factory=list)

    def script(self) -> InputScript:
        return InputScript(list(self.events), step_hz=self.step_hz)

    def save(self, path: str | Path) -> None:
        self.script().save(path)
