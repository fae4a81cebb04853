"""Foot-IK settings: SPEC table 7.2 plus the beyond-thesis switches, one JSON file per character.

    s = load_foot_ik_settings("scenes/settings/cowboy.footik.json")
    s.footIKSpeed = 0.4            # validated: SettingsError naming file, /footIKSpeed, problem
    s.set("/beyond/kneeHints", False)
    s.save()                       # back to the same file (what the inspector does)

The file (format ``anima-footik``, version 1; docs/foot-ik.md) holds every setting of the
thesis's table 7.2 under its own name, the ``method`` (none, raycast, thesis, full), an
optional ``bones`` name map for rigs whose leg joints are not named like Unity's humanoid,
and the ``beyond`` object: the switches and tuning of what ``full`` adds to the thesis.
A missing key takes its default; an unknown key, a wrong type, a value out of range or a
NaN is an error. Run-time changes go through the same checks (attribute assignment or
``set``), so a value an inspector writes can always be saved and loaded back.

Speeds (``footIKSpeed``, ``hipsIKSpeed``) are lerp factors per 1/60 s step, as in the
thesis's Unity script; other step lengths convert them so that motion does not depend on
the step rate.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import SettingsError

FORMAT = "anima-footik"
VERSION = 1
METHODS = ("none", "raycast", "thesis", "full")
LEG_BONES = tuple(f"{s}{b}" for s in ("Left", "Right") for b in ("UpperLeg", "LowerLeg", "Foot", "Toes"))


@dataclass(frozen=True)
class Field:
    """One setting: its JSON key, kind, default, range (inclusive) and meaning."""

    key: str
    kind: str  # "float" | "bool" | "name" | "names" | "vec3" | "method"
    default: object
    lo: float | None = None
    hi: float | None = None
    doc: str = ""
    lo_open: bool = False  # range excludes lo


# SPEC table 7.2, in the thesis's order, with its ranges
TABLE_7_2: tuple[Field, ...] = (
    Field("groundLayer", "names", ("ground", "stairs", "ramp", "platform", "obstacle"),
          doc="collision layers the casts hit (names of the scene's layers)"),
    Field("maxStepOffset", "float", 1.2, 0.0, 2.0,
          doc="m, span between the foot's highest and lowest reach; half of it is the highest step up"),
    Field("distanceToGround", "float", 0.01, 0.0, 1.0,
          doc="m, from the ankle bone down to the sole; in the thesis's root-relative formula (step 4) "
              "it is what separates the box's centre at the hit from the ground, so about half the box height "
              "(full takes the sole from the rig instead)"),
    Field("footIKSpeed", "float", 0.35, 0.0, 1.0, doc="smoothing of foot position and rotation (lerp per 1/60 s)"),
    Field("hipsIKSpeed", "float", 0.25, 0.0, 1.0, doc="smoothing of the hips (lerp per 1/60 s)"),
    Field("hipsOffset", "float", 0.0, -1.0, 1.0, doc="m, adjusts the hips' base height"),
    Field("rightWeightCurve", "name", "IKRightFootWeight", doc="name of the right foot's IK weight curve"),
    Field("leftWeightCurve", "name", "IKLeftFootWeight", doc="name of the left foot's IK weight curve"),
    Field("ankleDimensions", "vec3", (0.1, 0.02, 0.14), 0.0, 1.0,
          doc="m, box of the casts from the ankle (and mid-foot): side, up, forward edge lengths", lo_open=True),
    Field("toesDimensions", "vec3", (0.1, 0.02, 0.1), 0.0, 1.0,
          doc="m, box of the cast from the toes: side, up, forward edge lengths", lo_open=True),
    Field("maxAnkleRotation", "float", 40.0, 0.0, 180.0, doc="degrees, largest ankle pitch (and roll)"),
    Field("maxFootLengthDifference", "float", 0.06, 0.0, 0.5,
          doc="m, largest allowed gap between the hits' ankle-toes distance and the foot length"),
)

# what `full` adds; each switch can be turned off so the benchmark can compare
BEYOND: tuple[Field, ...] = (
    Field("kneeHints", "bool", True, doc="pole vectors along the character's own knee direction"),
    Field("footRoll", "bool", True, doc="roll the foot about its long axis on side slopes, besides pitch"),
    Field("pelvisDamper", "bool", True, doc="absorb the controller's vertical step pop in the hips"),
    Field("noOverextension", "bool", True, doc="lower the hips first when a target is out of the legs' reach"),
    Field("stanceLocking", "bool", True, doc="a planted foot keeps its world position while its curve says down"),
    Field("raisedCasts", "bool", True,
          doc="casts start maxStepOffset/2 above the joints; a cast that starts inside something is retried"),
    Field("stanceRotation", "bool", True,
          doc="rotation weight 1 - curve (planted feet fit the ground); off: the thesis's weight = curve"),
    Field("castReuse", "bool", True, doc="no casts for a locked foot: its ground was found when it locked"),
    Field("adaptiveSmoothing", "bool", True,
          doc="foot smoothing follows the ground exactly near the ground, footIKSpeed high in the swing"),
    Field("turnSteps", "bool", True,
          doc="a held foot keeps its heading too, and steps (lifted, one foot at a time) to where the animation "
              "wants it once it is stepDistance or stepAngle away from it (turning on the spot)"),
    Field("soften", "float", 0.995, 0.5, 1.0, doc="two-bone IK softening start (fraction of the leg length)"),
    Field("maxReach", "float", 0.995, 0.5, 1.0, doc="fraction of the leg length the hips keep each target within"),
    Field("lockThreshold", "float", 0.05, 0.0, 1.0, doc="curve value below which a foot locks"),
    Field("unlockThreshold", "float", 0.1, 0.0, 1.0, doc="curve value above which a locked foot lets go"),
    Field("unlockBlendTime", "float", 0.12, 0.0, 1.0, doc="s, blend from the locked position back to the live one"),
    Field("maxLockDistance", "float", 0.25, 0.0, 2.0, doc="m, a lock lets go when the animated foot is this far"),
    Field("stepDistance", "float", 0.08, 0.01, 1.0,
          doc="m, a held foot steps (turnSteps) when the animated ankle is this far from it"),
    Field("stepAngle", "float", 25.0, 1.0, 180.0,
          doc="degrees, a held foot steps (turnSteps) when the animated foot has turned this far from it"),
    Field("stepTime", "float", 0.2, 0.02, 1.0, doc="s, how long a turn step takes"),
    Field("stepHeight", "float", 0.05, 0.0, 0.3, doc="m, how high a turn step lifts the foot"),
    Field("hipsLookAhead", "float", 0.25, 0.0, 1.0,
          doc="s, how far ahead on its path (at its speed) the hips look for lower ground (0: off)"),
    Field("hipsMaxAccel", "float", 5.0, 0.5, 100.0,
          doc="m/s^2, largest change of the hips' vertical speed: the hips never pop"))

_TOP = {f.key: f for f in TABLE_7_2}
_BEY = {f.key: f for f in BEYOND}
_TOP_KEYS = ("format", "version", "character", "description", "method", "bones", "beyond") + tuple(_TOP)


def _type_name(v) -> str:
    return {bool: "a boolean", int: "a number", float: "a number", str: "a string", list: "an array",
            dict: "an object", type(None): "null"}.get(type(v), type(v).__name__)


def check_value(f: Field, v, where: str, file, layers: tuple[str, ...] | None = None):
    """The checked (normalised) value of setting ``f`` or a SettingsError at ``where``."""

    def err(problem):
        return SettingsError(file, where, problem)

    if f.kind == "float":
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise err(f"must be a number, got {_type_name(v)}")
        x = float(v)
        if not math.isfinite(x):
            raise err(f"must be a finite number, got {v}")
        if x < f.lo or x > f.hi:
            raise err(f"must be within {f.lo:g}..{f.hi:g}, got {x:g}")
        return x
    if f.kind == "bool":
        if not isinstance(v, bool):
            raise err(f"must be true or false, got {_type_name(v)}")
        return v
    if f.kind == "name":
        if not isinstance(v, str) or not v.strip():
            raise err(f"must be a non-empty name, got {v!r}")
        if len(v) > 128:
            raise err("name longer than 128 characters")
        return v
    if f.kind == "names":
        if not isinstance(v, list | tuple) or not v:
            raise err(f"must be a non-empty array of layer names, got {_type_name(v)}")
        out = []
        for i, n in enumerate(v):
            if not isinstance(n, str) or not n:
                raise SettingsError(file, f"{where}/{i}", f"must be a layer name, got {n!r}")
            if layers is not None and n not in layers:
                raise SettingsError(file, f"{where}/{i}", f"unknown layer {n!r} (the scene has {', '.join(layers)})")
            if n in out:
                raise SettingsError(file, f"{where}/{i}", f"layer {n!r} given twice")
            out.append(n)
        return tuple(out)
    if f.kind == "vec3":
        if not isinstance(v, list | tuple) or len(v) != 3:
            raise err("must be an array of 3 numbers")
        out = []
        for i, c in enumerate(v):
            if isinstance(c, bool) or not isinstance(c, int | float) or not math.isfinite(float(c)):
                raise SettingsError(file, f"{where}/{i}", f"must be a finite number, got {c!r}")
            c = float(c)
            if c <= f.lo or c > f.hi:
                raise SettingsError(file, f"{where}/{i}", f"must be > {f.lo:g} and <= {f.hi:g}, got {c:g}")
            out.append(c)
        return tuple(out)
    if f.kind == "method":
        if v not in METHODS:
            raise err(f"must be one of {', '.join(METHODS)}, got {v!r}")
        return v
    raise AssertionError(f.kind)  # pragma: no cover


class FootIKSettings:
    """One character's foot-IK settings. Every value is checked when set; ``version`` counts
    changes so that a solver can refresh what it derived from them; ``on_change`` callbacks
    get (json_pointer, value)."""

    __slots__ = ("file", "character", "description", "method", "bones", "values", "beyond", "version",
                 "_listeners")

    def __init__(self, file: str | Path | None = None):
        object.__setattr__(self, "file", str(file) if file is not None else None)
        object.__setattr__(self, "character", "")
        object.__setattr__(self, "description", "")
        object.__setattr__(self, "method", "full")
        object.__setattr__(self, "bones", {})
        object.__setattr__(self, "values", {f.key: f.default for f in TABLE_7_2})
        object.__setattr__(self, "beyond", {f.key: f.default for f in BEYOND})
        object.__setattr__(self, "version", 0)
        object.__setattr__(self, "_listeners", [])

    # ---- access ------------------------------------------------------------------------------
    def __getattr__(self, key):
        values = object.__getattribute__(self, "values")
        if key in values:
            return values[key]
        beyond = object.__getattribute__(self, "beyond")
        if key in beyond:
            return beyond[key]
        raise AttributeError(f"foot-IK settings have no {key!r}")

    def __setattr__(self, key, value):
        if key == "method":
            self.set("/method", value)
        elif key in _TOP:
            self.set("/" + key, value)
        elif key in _BEY:
            self.set("/beyond/" + key, value)
        else:
            raise SettingsError(self.file, "/" + key, "unknown setting")

    def set(self, pointer: str, value) -> None:
        """Set one value by JSON pointer (``/footIKSpeed``, ``/beyond/kneeHints``, ``/method``)."""
        parts = pointer.strip("/").split("/")
        if parts == ["method"]:
            v = check_value(Field("method", "method", "full"), value, pointer, self.file)
            object.__setattr__(self, "method", v)
        elif len(parts) == 1 and parts[0] in _TOP:
            f = _TOP[parts[0]]
            v = check_value(f, value, pointer, self.file)
            self.values[f.key] = v
        elif len(parts) == 2 and parts[0] == "beyond" and parts[1] in _BEY:
            f = _BEY[parts[1]]
            v = check_value(f, value, pointer, self.file)
            trial = dict(self.beyond)
            trial[f.key] = v
            _check_beyond_consistency(trial, self.file)
            self.beyond[f.key] = v
        else:
            raise SettingsError(self.file, pointer, "unknown setting")
        object.__setattr__(self, "version", self.version + 1)
        for cb in list(self._listeners):
            cb(pointer, v)

    def on_change(self, callback: Callable[[str, object], None]) -> None:
        self._listeners.append(callback)

    def fields(self):
        """(json pointer, Field, value) of every setting, for an inspector."""
        out = [("/method", Field("method", "method", "full", doc="none | raycast | thesis | full"), self.method)]
        out += [("/" + f.key, f, self.values[f.key]) for f in TABLE_7_2]
        out += [("/beyond/" + f.key, f, self.beyond[f.key]) for f in BEYOND]
        return out

    def check_layers(self, layers: tuple[str, ...]) -> None:
        """SettingsError if groundLayer names a layer the scene does not have."""
        check_value(_TOP["groundLayer"], list(self.values["groundLayer"]), "/groundLayer", self.file, layers)

    # ---- file --------------------------------------------------------------------------------
    def to_json(self) -> dict:
        d: dict = {"format": FORMAT, "version": VERSION}
        if self.character:
            d["character"] = self.character
        if self.description:
            d["description"] = self.description
        d["method"] = self.method
        for f in TABLE_7_2:
            v = self.values[f.key]
            d[f.key] = list(v) if isinstance(v, tuple) else v
        if self.bones:
            d["bones"] = dict(self.bones)
        d["beyond"] = dict(self.beyond)
        return d

    def save(self, path: str | Path | None = None) -> Path:
        p = Path(path or self.file or "")
        if not str(p):
            raise SettingsError(None, "/", "no file to save to")
        p.write_text(dumps(self.to_json()))
        return p

    def copy(self) -> FootIKSettings:
        s = FootIKSettings(self.file)
        object.__setattr__(s, "character", self.character)
        object.__setattr__(s, "description", self.description)
        object.__setattr__(s, "method", self.method)
        object.__setattr__(s, "bones", dict(self.bones))
        s.values.update(self.values)
        s.beyond.update(self.beyond)
        return s


def dumps(doc: dict) -> str:
    """JSON text of a settings document: indented, with short arrays on one line."""
    text = json.dumps(doc, indent=2)
    return re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + re.sub(r"\s*\n\s*", " ", m.group(1)) + "]", text) + "\n"


def _check_beyond_consistency(b: dict, file) -> None:
    if b["unlockThreshold"] < b["lockThreshold"]:
        raise SettingsError(file, "/beyond/unlockThreshold",
                            f"must be >= lockThreshold ({b['lockThreshold']:g}), got {b['unlockThreshold']:g}")


def _reject_duplicates(file):
    def hook(pairs):
        d = {}
        for k, v in pairs:
            if k in d:
                raise SettingsError(file, "/" + k, "key given twice")
            d[k] = v
        return d

    return hook


def _no_constants(file):
    def hook(name):
        raise SettingsError(file, "/", f"{name} is not a JSON number")

    return hook


def parse_foot_ik_settings(doc, file=None, layers: tuple[str, ...] | None = None) -> FootIKSettings:
    """Settings from a parsed JSON document (dict); every problem is a SettingsError."""
    if not isinstance(doc, dict):
        raise SettingsError(file, "/", f"must be a JSON object, got {_type_name(doc)}")
    for k in doc:
        if k not in _TOP_KEYS:
            raise SettingsError(file, "/" + k, "unknown key")
    if doc.get("format") != FORMAT:
        raise SettingsError(file, "/format", f"must be {FORMAT!r}, got {doc.get('format')!r}")
    if doc.get("version") != VERSION or isinstance(doc.get("version"), bool):
        raise SettingsError(file, "/version", f"must be {VERSION}, got {doc.get('version')!r}")
    s = FootIKSettings(file)
    for key in ("character", "description"):
        if key in doc:
            if not isinstance(doc[key], str):
                raise SettingsError(file, "/" + key, f"must be a string, got {_type_name(doc[key])}")
            object.__setattr__(s, key, doc[key])
    if "method" in doc:
        object.__setattr__(s, "method", check_value(Field("method", "method", "full"), doc["method"], "/method", file))
    for f in TABLE_7_2:
        if f.key in doc:
            s.values[f.key] = check_value(f, doc[f.key], "/" + f.key, file, layers if f.kind == "names" else None)
    if "bones" in doc:
        bones = doc["bones"]
        if not isinstance(bones, dict):
            raise SettingsError(file, "/bones", f"must be an object (humanoid name -> rig joint name), got "
                                                f"{_type_name(bones)}")
        for k, v in bones.items():
            if k not in LEG_BONES:
                raise SettingsError(file, f"/bones/{k}", f"not a leg bone (one of {', '.join(LEG_BONES)})")
            if not isinstance(v, str) or not v:
                raise SettingsError(file, f"/bones/{k}", f"must be a joint name, got {v!r}")
        object.__setattr__(s, "bones", dict(bones))
    if "beyond" in doc:
        b = doc["beyond"]
        if not isinstance(b, dict):
            raise SettingsError(file, "/beyond", f"must be an object, got {_type_name(b)}")
        for k, v in b.items():
            if k not in _BEY:
                raise SettingsError(file, f"/beyond/{k}", "unknown key")
            s.beyond[k] = check_value(_BEY[k], v, f"/beyond/{k}", file)
        _check_beyond_consistency(s.beyond, file)
    return s


def load_foot_ik_settings(path: str | Path, layers: tuple[str, ...] | None = None) -> FootIKSettings:
    """Read and check a settings file. ``layers``: the scene's layer names, to check groundLayer."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SettingsError(p, "/", "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SettingsError(p, "/", f"cannot read: {exc}") from None
    try:
        doc = json.loads(text, object_pairs_hook=_reject_duplicates(p), parse_constant=_no_constants(p))
    except json.JSONDecodeError as exc:
        raise SettingsError(p, f"line {exc.lineno}, column {exc.colno}", f"invalid JSON: {exc.msg}") from None
    return parse_foot_ik_settings(doc, p, layers)
