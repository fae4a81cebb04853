"""Animator controllers as data: the definition, loaded and validated from JSON.

A controller (``scenes/animators/*.json``, format in docs/animator-format.md) is shared and
immutable, like Godot's AnimationTree resource: parameters, layers, and per layer a state
machine of states (a clip, a 1D blend tree or a 2D freeform-directional blend space) and
transitions (conditions, cross-fade, exit time, interruption, priority). Per-character
playback lives elsewhere (``anim.animator.AnimatorGroup``).

``AnimatorDef.load(path)`` validates everything it can without a character: every failure
raises ``AnimatorError(file, json_pointer, problem)``. Clip names, curve names and the
skeleton's bones are checked when the controller is bound to a character's clips
(``AnimatorGroup``), with errors naming the controller file and the same pointers.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import AnimatorError
from .humanoid import BONE_NAMES, GROUPS

FORMAT_VERSION = 1
PARAM_TYPES = ("float", "bool", "trigger")
OPS_BY_TYPE = {"float": ("greater", "less"), "bool": ("true", "false"), "trigger": ("set",)}
ANY_STATE = "any"
NOMINAL = "nominal"


@dataclass(frozen=True)
class Parameter:
    name: str
    type: str  # float | bool | trigger
    default: float  # bools and triggers as 0.0 / 1.0


@dataclass(frozen=True)
class Child:
    """One clip of a blend tree: a 1D threshold or a 2D position (None = the clip's nominal)."""

    clip: str
    threshold: float | None = None  # 1D; None means the clip's nominal speed
    position: tuple[float, float] | None = None  # 2D; None means direction * nominal speed
    direction: tuple[float, float] | None = None  # 2D with position "nominal"
    where: str = ""  # JSON pointer of this child (for bind-time errors)


@dataclass(frozen=True)
class Motion:
    """What a state plays: ``kind`` is "clip", "blend1d" or "blend2d"."""

    kind: str
    clip: str | None = None
    parameters: tuple[str, ...] = ()  # 1 for blend1d, 2 for blend2d
    children: tuple[Child, ...] = ()
    match_speed: bool = False
    min_rate: float = 0.25
    max_rate: float = 4.0
    where: str = ""

    @property
    def clips(self) -> tuple[str, ...]:
        return (self.clip,) if self.kind == "clip" else tuple(c.clip for c in self.children)


@dataclass(frozen=True)
class State:
    name: str
    motion: Motion
    speed: float = 1.0
    speed_parameter: str | None = None
    where: str = ""


@dataclass(frozen=True)
class Condition:
    parameter: str
    op: str  # greater | less | true | false | set
    value: float = 0.0


@dataclass(frozen=True)
class Transition:
    source: str  # a state name, or "any"
    target: str
    conditions: tuple[Condition, ...] = ()
    duration: float = 0.25
    exit_time: float | None = None
    interruptible: bool = False
    priority: int = 0
    offset: float = 0.0
    allow_self: bool = False
    where: str = ""


@dataclass(frozen=True)
class Mask:
    bones: tuple[str, ...]  # resolved humanoid bone names (groups expanded), sorted by BONE_NAMES order
    curves: tuple[str, ...] = ()
    where: str = ""


@dataclass(frozen=True)
class Layer:
    name: str
    states: tuple[State, ...]
    transitions: tuple[Transition, ...]
    default_state: str
    blending: str = "override"  # override | additive
    weight: float = 1.0
    weight_parameter: str | None = None
    weight_ease: float = 0.0
    mask: Mask | None = None  # None: every bone and every curve
    where: str = ""

    def state_index(self, name: str) -> int:
        for i, s in enumerate(self.states):
            if s.name == name:
                return i
        raise KeyError(name)


@dataclass(frozen=True)
class AnimatorDef:
    """A validated controller. ``file`` is where it came from (for bind-time errors)."""

    name: str
    parameters: tuple[Parameter, ...]
    layers: tuple[Layer, ...]
    file: str = "<memory>"
    _param_index: dict[str, int] = field(default_factory=dict, repr=False, compare=False)

    def parameter(self, name: str) -> Parameter:
        return self.parameters[self._param_index[name]]

    def parameter_index(self, name: str) -> int:
        return self._param_index[name]

    def error(self, where: str, problem: str) -> AnimatorError:
        return AnimatorError(self.file, where, problem)

    # -- loading -----------------------------------------------------------------------
    @staticmethod
    def load(path: str | Path) -> AnimatorDef:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise AnimatorError(path, "/", "file not found") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise AnimatorError(path, "/", f"cannot read the file: {exc}") from None
        return AnimatorDef.from_json(text, path)

    @staticmethod
    def from_json(text: str, file: str | Path | None = None) -> AnimatorDef:
        try:
            data = json.loads(text, parse_constant=_reject_constant)
        except json.JSONDecodeError as exc:
            raise AnimatorError(
                file, "/", f"not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})"
            ) from None
        except ValueError as exc:
            raise AnimatorError(file, "/", str(exc)) from None
        return AnimatorDef.from_dict(data, file)

    @staticmethod
    def from_dict(data, file: str | Path | None = None) -> AnimatorDef:
        return _Parser(str(file) if file is not None else "<memory>").document(data)


def _reject_constant(name: str):
    raise ValueError(f"{name} is not a number (NaN and Infinity are not allowed)")


class _Parser:
    """Walks the JSON document, checking keys and types, with a JSON pointer for every error."""

    def __init__(self, file: str):
        self.file = file

    def fail(self, where: str, problem: str):
        raise AnimatorError(self.file, where or "/", problem)

    # -- primitive checks --------------------------------------------------------------
    def obj(self, v, where, required: tuple[str, ...], optional: tuple[str, ...]) -> dict:
        if not isinstance(v, dict):
            self.fail(where, f"expected an object, got {_kind(v)}")
        for k in required:
            if k not in v:
                self.fail(where, f"missing key {k!r}")
        allowed = set(required) | set(optional)
        for k in v:
            if k not in allowed:
                self.fail(f"{where}/{k}", f"unknown key {k!r} (allowed: {', '.join(sorted(allowed))})")
        return v

    def string(self, v, where) -> str:
        if not isinstance(v, str) or not v:
            self.fail(where, f"expected a non-empty string, got {_kind(v)}")
        return v

    def boolean(self, v, where) -> bool:
        if not isinstance(v, bool):
            self.fail(where, f"expected true or false, got {_kind(v)}")
        return v

    def number(
        self,
        v,
        where,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
        hi_open: bool = False,
    ) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(where, f"expected a number, got {_kind(v)}")
        x = float(v)
        if not math.isfinite(x):
            self.fail(where, "the number is not finite")
        if lo is not None and (x < lo or (lo_open and x == lo)):
            self.fail(where, f"{x:g} is out of range: must be {'>' if lo_open else '>='} {lo:g}")
        if hi is not None and (x > hi or (hi_open and x == hi)):
            self.fail(where, f"{x:g} is out of range: must be {'<' if hi_open else '<='} {hi:g}")
        return x

    def integer(self, v, where) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(where, f"expected an integer, got {_kind(v)}")
        return int(v)

    def array(self, v, where, min_len: int = 0) -> list:
        if not isinstance(v, list):
            self.fail(where, f"expected an array, got {_kind(v)}")
        if len(v) < min_len:
            self.fail(where, f"expected at least {min_len} item{'s' if min_len != 1 else ''}, got {len(v)}")
        return v

    def unique(self, names: list[str], wheres: list[str], what: str):
        seen: dict[str, str] = {}
        for n, w in zip(names, wheres):
            if n in seen:
                self.fail(w, f"duplicate {what} name {n!r} (first at {seen[n]})")
            seen[n] = w

    # -- the document ------------------------------------------------------------------
    def document(self, d) -> AnimatorDef:
        d = self.obj(d, "", ("version", "parameters", "layers"), ("name", "description"))
        v = self.integer(d["version"], "/version")
        if v != FORMAT_VERSION:
            self.fail("/version", f"unsupported version {v} (this build reads version {FORMAT_VERSION})")
        name = self.string(d["name"], "/name") if "name" in d else Path(self.file).stem
        if "description" in d and not isinstance(d["description"], str):
            self.fail("/description", f"expected a string, got {_kind(d['description'])}")
        params = self.parameters(self.array(d["parameters"], "/parameters"))
        ptypes = {p.name: p.type for p in params}
        layers_raw = self.array(d["layers"], "/layers", 1)
        layers = tuple(self.layer(lr, f"/layers/{i}", ptypes, i) for i, lr in enumerate(layers_raw))
        self.unique([la.name for la in layers], [la.where + "/name" for la in layers], "layer")
        seen_additive = None
        for la in layers:
            if la.blending == "additive":
                seen_additive = seen_additive or la.where
            elif seen_additive is not None:
                self.fail(
                    la.where + "/blending",
                    f"override layer {la.name!r} comes after the additive layer at {seen_additive}: "
                    "additive layers must be listed after every override layer",
                )
        return AnimatorDef(name, params, layers, self.file, {p.name: i for i, p in enumerate(params)})

    def parameters(self, arr) -> tuple[Parameter, ...]:
        out = []
        for i, p in enumerate(arr):
            w = f"/parameters/{i}"
            p = self.obj(p, w, ("name", "type"), ("default",))
            name = self.string(p["name"], w + "/name")
            t = p["type"]
            if t not in PARAM_TYPES:
                self.fail(w + "/type", f"unknown parameter type {t!r} (one of {', '.join(PARAM_TYPES)})")
            default = 0.0
            if "default" in p:
                if t == "float":
                    default = self.number(p["default"], w + "/default")
                elif t == "bool":
                    default = 1.0 if self.boolean(p["default"], w + "/default") else 0.0
                else:
                    self.fail(w + "/default", "a trigger has no default (it starts unset)")
            out.append(Parameter(name, t, default))
        self.unique([p.name for p in out], [f"/parameters/{i}/name" for i in range(len(out))], "parameter")
        return tuple(out)

    def param_ref(self, v, where, ptypes, allowed: tuple[str, ...]) -> str:
        name = self.string(v, where)
        if name not in ptypes:
            self.fail(
                where,
                f"unknown parameter {name!r}" + (f" (parameters: {', '.join(ptypes)})" if ptypes else ""),
            )
        if ptypes[name] not in allowed:
            self.fail(where, f"parameter {name!r} is a {ptypes[name]}; expected a {' or '.join(allowed)}")
        return name

    def layer(self, d, w, ptypes, index: int) -> Layer:
        d = self.obj(
            d,
            w,
            ("name", "states"),
            ("blending", "weight", "weight_parameter", "weight_ease", "mask", "default_state", "transitions"),
        )
        name = self.string(d["name"], w + "/name")
        blending = d.get("blending", "override")
        if blending not in ("override", "additive"):
            self.fail(w + "/blending", f"unknown blending {blending!r} (override or additive)")
        weight = self.number(d["weight"], w + "/weight", 0.0, 1.0) if "weight" in d else 1.0
        wparam = (
            self.param_ref(d["weight_parameter"], w + "/weight_parameter", ptypes, ("float", "bool"))
            if "weight_parameter" in d
            else None
        )
        ease = self.number(d["weight_ease"], w + "/weight_ease", 0.0) if "weight_ease" in d else 0.0
        mask = self.mask(d["mask"], w + "/mask") if d.get("mask") is not None else None
        if index == 0:
            if blending != "override":
                self.fail(w + "/blending", "the base layer (the first) must be an override layer")
            if weight != 1.0 or wparam is not None:
                self.fail(
                    w + ("/weight_parameter" if wparam is not None else "/weight"),
                    "the base layer (the first) always has weight 1",
                )
            if mask is not None:
                self.fail(w + "/mask", "the base layer (the first) animates every bone: it takes no mask")
        states_raw = self.array(d["states"], w + "/states", 1)
        states = tuple(self.state(s, f"{w}/states/{i}", ptypes) for i, s in enumerate(states_raw))
        self.unique([s.name for s in states], [s.where + "/name" for s in states], "state")
        if any(s.name == ANY_STATE for s in states):
            i = [s.name for s in states].index(ANY_STATE)
            self.fail(f"{w}/states/{i}/name", f"{ANY_STATE!r} is reserved for any-state transitions")
        names = {s.name for s in states}
        default = states[0].name
        if "default_state" in d:
            default = self.string(d["default_state"], w + "/default_state")
            if default not in names:
                self.fail(w + "/default_state", f"no state named {default!r} in layer {name!r}")
        trans_raw = self.array(d.get("transitions", []), w + "/transitions")
        trans = tuple(
            self.transition(t, f"{w}/transitions/{i}", ptypes, names) for i, t in enumerate(trans_raw)
        )
        return Layer(name, states, trans, default, blending, weight, wparam, ease, mask, w)

    def mask(self, d, w) -> Mask:
        d = self.obj(d, w, (), ("groups", "bones", "curves"))
        bones: set[str] = set()
        for i, g in enumerate(self.array(d.get("groups", []), w + "/groups")):
            g = self.string(g, f"{w}/groups/{i}")
            if g not in GROUPS:
                self.fail(f"{w}/groups/{i}", f"unknown bone group {g!r} (groups: {', '.join(GROUPS)})")
            bones.update(GROUPS[g])
        for i, b in enumerate(self.array(d.get("bones", []), w + "/bones")):
            b = self.string(b, f"{w}/bones/{i}")
            if b not in BONE_NAMES:
                self.fail(f"{w}/bones/{i}", f"unknown humanoid bone {b!r}")
            bones.add(b)
        curves = []
        for i, c in enumerate(self.array(d.get("curves", []), w + "/curves")):
            curves.append(self.string(c, f"{w}/curves/{i}"))
        if not bones and not curves:
            self.fail(w, "the mask selects nothing (give groups, bones or curves)")
        order = {b: i for i, b in enumerate(BONE_NAMES)}
        return Mask(tuple(sorted(bones, key=order.__getitem__)), tuple(curves), w)

    def state(self, d, w, ptypes) -> State:
        d = self.obj(d, w, ("name", "motion"), ("speed", "speed_parameter"))
        name = self.string(d["name"], w + "/name")
        motion = self.motion(d["motion"], w + "/motion", ptypes)
        speed = self.number(d["speed"], w + "/speed", 0.0) if "speed" in d else 1.0
        sp = (
            self.param_ref(d["speed_parameter"], w + "/speed_parameter", ptypes, ("float",))
            if "speed_parameter" in d
            else None
        )
        return State(name, motion, speed, sp, w)

    def motion(self, d, w, ptypes) -> Motion:
        kinds = ("clip", "blend1d", "blend2d")
        if not isinstance(d, dict):
            self.fail(w, f"expected an object, got {_kind(d)}")
        present = [k for k in kinds if k in d]
        if len(present) != 1:
            self.fail(
                w,
                f"a motion has exactly one of {', '.join(kinds)}"
                + (f" (found {', '.join(present)})" if present else ""),
            )
        kind = present[0]
        self.obj(d, w, (kind,), ())
        if kind == "clip":
            return Motion("clip", clip=self.string(d["clip"], w + "/clip"), where=w)
        w2 = f"{w}/{kind}"
        b = self.obj(
            d[kind],
            w2,
            ("children",) + (("parameter",) if kind == "blend1d" else ("parameters",)),
            ("match_speed", "min_rate", "max_rate"),
        )
        if kind == "blend1d":
            params = (self.param_ref(b["parameter"], w2 + "/parameter", ptypes, ("float",)),)
        else:
            arr = self.array(b["parameters"], w2 + "/parameters", 2)
            if len(arr) != 2:
                self.fail(w2 + "/parameters", f"a 2D blend space takes exactly 2 parameters, got {len(arr)}")
            params = tuple(
                self.param_ref(p, f"{w2}/parameters/{i}", ptypes, ("float",)) for i, p in enumerate(arr)
            )
            if params[0] == params[1]:
                self.fail(w2 + "/parameters/1", f"the two parameters are the same ({params[0]!r})")
        match = self.boolean(b["match_speed"], w2 + "/match_speed") if "match_speed" in b else False
        lo = self.number(b["min_rate"], w2 + "/min_rate", 0.0, lo_open=True) if "min_rate" in b else 0.25
        hi = self.number(b["max_rate"], w2 + "/max_rate", 0.0, lo_open=True) if "max_rate" in b else 4.0
        if lo > hi:
            self.fail(w2 + "/min_rate", f"min_rate {lo:g} is above max_rate {hi:g}")
        kids_raw = self.array(b["children"], w2 + "/children", 1)
        kids = tuple(self.child(c, f"{w2}/children/{i}", kind) for i, c in enumerate(kids_raw))
        m = Motion(kind, None, params, kids, match, lo, hi, w)
        check_thresholds(m, [k.threshold for k in kids], [k.position for k in kids], self.fail)
        return m

    def child(self, d, w, kind) -> Child:
        if kind == "blend1d":
            d = self.obj(d, w, ("clip", "threshold"), ())
            clip = self.string(d["clip"], w + "/clip")
            t = d["threshold"]
            thr = None if t == NOMINAL else self.number(t, w + "/threshold")
            return Child(clip, threshold=thr, where=w)
        d = self.obj(d, w, ("clip", "position"), ("direction",))
        clip = self.string(d["clip"], w + "/clip")
        p = d["position"]
        direction = None
        if p == NOMINAL:
            if "direction" not in d:
                self.fail(w, 'position "nominal" needs a direction: [x, y]')
            direction = self.vec2(d["direction"], w + "/direction")
            if direction == (0.0, 0.0):
                self.fail(w + "/direction", "the direction is zero")
            pos = None
        else:
            pos = self.vec2(p, w + "/position")
            if "direction" in d:
                self.fail(w + "/direction", 'a direction is only used with position "nominal"')
        return Child(clip, position=pos, direction=direction, where=w)

    def vec2(self, v, w) -> tuple[float, float]:
        arr = self.array(v, w, 2)
        if len(arr) != 2:
            self.fail(w, f"expected [x, y], got {len(arr)} numbers")
        return (self.number(arr[0], w + "/0"), self.number(arr[1], w + "/1"))

    def transition(self, d, w, ptypes, names) -> Transition:
        d = self.obj(
            d,
            w,
            ("from", "to"),
            ("conditions", "duration", "exit_time", "interruptible", "priority", "offset", "allow_self"),
        )
        src = self.string(d["from"], w + "/from")
        if src != ANY_STATE and src not in names:
            self.fail(w + "/from", f"no state named {src!r} (use {ANY_STATE!r} for an any-state transition)")
        dst = self.string(d["to"], w + "/to")
        if dst not in names:
            self.fail(w + "/to", f"transition to a missing state {dst!r}")
        conds = []
        for i, c in enumerate(self.array(d.get("conditions", []), w + "/conditions")):
            conds.append(self.condition(c, f"{w}/conditions/{i}", ptypes))
        duration = self.number(d["duration"], w + "/duration", 0.0) if "duration" in d else 0.25
        exit_time = None
        if d.get("exit_time") is not None:
            exit_time = self.number(d["exit_time"], w + "/exit_time", 0.0)
        if not conds and exit_time is None:
            self.fail(w, "a transition needs conditions or an exit_time (it would fire every frame)")
        inter = self.boolean(d["interruptible"], w + "/interruptible") if "interruptible" in d else False
        prio = self.integer(d["priority"], w + "/priority") if "priority" in d else 0
        offset = self.number(d["offset"], w + "/offset", 0.0, 1.0, hi_open=True) if "offset" in d else 0.0
        allow_self = self.boolean(d["allow_self"], w + "/allow_self") if "allow_self" in d else False
        if allow_self and src != ANY_STATE:
            self.fail(w + "/allow_self", 'allow_self is for any-state transitions (from "any")')
        return Transition(src, dst, tuple(conds), duration, exit_time, inter, prio, offset, allow_self, w)

    def condition(self, d, w, ptypes) -> Condition:
        d = self.obj(d, w, ("parameter", "op"), ("value",))
        name = self.string(d["parameter"], w + "/parameter")
        if name not in ptypes:
            self.fail(w + "/parameter", f"unknown parameter {name!r}")
        t = ptypes[name]
        op = d["op"]
        if op not in OPS_BY_TYPE[t]:
            self.fail(
                w + "/op",
                f"op {op!r} does not apply to the {t} parameter {name!r} (use {' or '.join(OPS_BY_TYPE[t])})",
            )
        if t == "float":
            if "value" not in d:
                self.fail(w, f"missing key 'value' (the threshold of {op!r})")
            value = self.number(d["value"], w + "/value")
        else:
            if "value" in d:
                self.fail(w + "/value", f"op {op!r} takes no value")
            value = 0.5
        return Condition(name, op, value)


def check_thresholds(motion: Motion, thresholds, positions, fail) -> None:
    """Thresholds strictly increasing (1D), positions distinct (2D); None entries are skipped
    (resolved at bind). ``fail(where, problem)`` raises."""
    if motion.kind == "blend1d":
        prev = None
        for i, t in enumerate(thresholds):
            if t is None:
                continue
            if prev is not None and not t > prev[1]:
                fail(
                    f"{motion.where}/blend1d/children/{i}/threshold",
                    f"thresholds must increase: {t:g} follows {prev[1]:g} (child {prev[0]})",
                )
            prev = (i, t)
    elif motion.kind == "blend2d":
        seen: dict[tuple[float, float], int] = {}
        for i, p in enumerate(positions):
            if p is None:
                continue
            key = (float(p[0]), float(p[1]))
            if key in seen:
                fail(
                    f"{motion.where}/blend2d/children/{i}/position",
                    f"position {list(key)} repeats child {seen[key]}'s",
                )
            seen[key] = i


def _kind(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "an array"
    if isinstance(v, dict):
        return "an object"
    return type(v).__name__
