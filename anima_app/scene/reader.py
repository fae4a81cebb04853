"""Reading a JSON file with errors that name the file, the JSON path and the problem.

``parse_json`` turns bad JSON into a :class:`SceneError` at "line L, column C", and keeps a
record of duplicate keys (plain ``json`` silently keeps the last one). :class:`Reader`
checks values one at a time and fails with the JSON path of the value (``/elements/3/size/1``,
RFC 6901 pointer syntax) and what is wrong with it. Nothing is built until every check of a
file has passed, so a failed load never leaves anything half-made.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from ..errors import SceneError

_HEX = re.compile(r"^#([0-9a-fA-F]{6})$")
NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]{0,63}$")


class JsonObject(dict):
    """A JSON object that remembers keys given more than once."""

    duplicates: tuple[str, ...] = ()


def _pairs_hook(pairs: list[tuple[str, Any]]) -> JsonObject:
    obj = JsonObject()
    dups: list[str] = []
    for k, v in pairs:
        if k in obj:
            dups.append(k)
        obj[k] = v
    if dups:
        obj.duplicates = tuple(dups)
    return obj


def parse_json(text: str, file: str | Path) -> Any:
    """Parse JSON text; syntax errors become a SceneError naming line and column."""
    try:
        return json.loads(text, object_pairs_hook=_pairs_hook)
    except json.JSONDecodeError as exc:
        raise SceneError(file, f"line {exc.lineno}, column {exc.colno}", f"invalid JSON: {exc.msg}") from None
    except RecursionError:
        raise SceneError(file, "/", "invalid JSON: nested too deeply") from None


def pointer(path: str, key: str | int) -> str:
    """Append one step to a JSON pointer (escaping '~' and '/' as RFC 6901 says)."""
    k = str(key).replace("~", "~0").replace("/", "~1")
    return f"{path.rstrip('/')}/{k}" if path != "/" else f"/{k}"


def _describe(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int | float):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "an array"
    if isinstance(v, dict):
        return "an object"
    return type(v).__name__


def _fmt(x: float) -> str:
    return f"{x:g}"


class Reader:
    """Typed, range-checked access to parsed JSON values, failing with file and JSON path."""

    def __init__(self, file: str | Path):
        self.file = str(file)

    def fail(self, path: str, problem: str) -> NoReturn:
        raise SceneError(self.file, path, problem)

    # -- structure -------------------------------------------------------------------------
    def obj(self, v: Any, path: str, required: Iterable[str] = (), optional: Iterable[str] = ()) -> dict:
        """An object with exactly these keys: every required one, any optional one."""
        if not isinstance(v, dict):
            self.fail(path, f"must be an object, got {_describe(v)}")
        req, opt = tuple(required), tuple(optional)
        dups = getattr(v, "duplicates", ())
        if dups:
            self.fail(pointer(path, dups[0]), f"duplicate key {dups[0]!r}")
        allowed = set(req) | set(opt)
        for k in v:
            if k not in allowed:
                self.fail(pointer(path, k), f"unknown key {k!r} (allowed: {', '.join(sorted(allowed))})")
        for k in req:
            if k not in v:
                self.fail(pointer(path, k), f"missing required field {k!r}")
        return v

    def mapping(self, v: Any, path: str) -> dict:
        """An object used as a name -> value table (keys are names)."""
        if not isinstance(v, dict):
            self.fail(path, f"must be an object, got {_describe(v)}")
        dups = getattr(v, "duplicates", ())
        if dups:
            self.fail(pointer(path, dups[0]), f"duplicate name {dups[0]!r}")
        for k in v:
            self.name(k, pointer(path, k))
        return v

    def array(self, v: Any, path: str, min_len: int = 0, max_len: int = 100_000) -> list:
        if not isinstance(v, list):
            self.fail(path, f"must be an array, got {_describe(v)}")
        if len(v) < min_len:
            self.fail(path, f"must have at least {min_len} item(s), got {len(v)}")
        if len(v) > max_len:
            self.fail(path, f"must have at most {max_len} items, got {len(v)}")
        return v

    # -- scalars ---------------------------------------------------------------------------
    def num(
        self,
        v: Any,
        path: str,
        lo: float | None = None,
        hi: float | None = None,
        *,
        lo_open: bool = False,
        hi_open: bool = False,
    ) -> float:
        """A finite number in [lo, hi] (open ends when lo_open / hi_open)."""
        if isinstance(v, bool) or not isinstance(v, int | float):
            self.fail(path, f"must be a number, got {_describe(v)}")
        x = float(v)
        if not math.isfinite(x):
            self.fail(path, f"must be a finite number, got {v!r}")
        if lo is not None and (x <= lo if lo_open else x < lo):
            self.fail(path, f"must be {'>' if lo_open else '>='} {_fmt(lo)}, got {_fmt(x)}")
        if hi is not None and (x >= hi if hi_open else x > hi):
            self.fail(path, f"must be {'<' if hi_open else '<='} {_fmt(hi)}, got {_fmt(x)}")
        return x

    def integer(self, v: Any, path: str, lo: int, hi: int) -> int:
        if isinstance(v, bool) or not isinstance(v, int | float):
            self.fail(path, f"must be an integer, got {_describe(v)}")
        if isinstance(v, float) and not (math.isfinite(v) and v.is_integer()):
            self.fail(path, f"must be an integer, got {v!r}")
        i = int(v)
        if not lo <= i <= hi:
            self.fail(path, f"must be an integer in [{lo}, {hi}], got {i}")
        return i

    def string(self, v: Any, path: str, choices: Sequence[str] | None = None, what: str = "value") -> str:
        if not isinstance(v, str):
            self.fail(path, f"must be a string, got {_describe(v)}")
        if choices is not None and v not in choices:
            self.fail(path, f"unknown {what} {v!r} (expected one of: {', '.join(choices)})")
        return v

    def name(self, v: Any, path: str) -> str:
        s = self.string(v, path)
        if not NAME_RE.match(s):
            self.fail(
                path, f"bad name {s!r}: use 1-64 letters, digits, '_' or '-', not starting with a digit"
            )
        return s

    def boolean(self, v: Any, path: str) -> bool:
        if not isinstance(v, bool):
            self.fail(path, f"must be true or false, got {_describe(v)}")
        return v

    # -- vectors ---------------------------------------------------------------------------
    def vec(
        self, v: Any, path: str, n: int, lo: float | None = None, hi: float | None = None, **kw
    ) -> np.ndarray:
        """An array of n finite numbers, each in range; errors name the component."""
        if not isinstance(v, list):
            self.fail(path, f"must be an array of {n} numbers, got {_describe(v)}")
        if len(v) != n:
            self.fail(path, f"must be an array of {n} numbers, got {len(v)} item(s)")
        return np.array(
            [self.num(x, pointer(path, i), lo, hi, **kw) for i, x in enumerate(v)], dtype=np.float64
        )

    def color(self, v: Any, path: str) -> np.ndarray:
        """An sRGB colour: "#rrggbb" or [r, g, b] with components in 0..1."""
        if isinstance(v, str):
            m = _HEX.match(v)
            if not m:
                self.fail(path, f'bad colour {v!r}: use "#rrggbb" or [r, g, b] in 0..1')
            h = m.group(1)
            return np.array([int(h[i : i + 2], 16) / 255.0 for i in (0, 2, 4)])
        if isinstance(v, list):
            return self.vec(v, path, 3, 0.0, 1.0)
        self.fail(path, f'must be a colour ("#rrggbb" or [r, g, b] in 0..1), got {_describe(v)}')
