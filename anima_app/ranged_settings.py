"""Shared behaviour of the frozen settings dataclasses (controller, movement, camera).

A settings class lists ``RANGES`` (name -> (low, high)) and a ``KIND`` for messages, calls
``self.check_ranges()`` in ``__post_init__``, and gets ``replace(**changes)`` and
``from_dict(doc, file, where)``; every error is a :class:`~anima_app.errors.SettingsError`
naming the file, the JSON path and the problem.
"""

from __future__ import annotations

import math
from dataclasses import asdict, fields
from typing import ClassVar

from .errors import SettingsError


def is_number(v) -> bool:
    """A finite int or float (not a bool)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


class RangedSettings:
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {}
    KIND: ClassVar[str] = "settings"

    def check_ranges(self) -> None:
        for name, (lo, hi) in self.RANGES.items():
            v = getattr(self, name)
            if not is_number(v):
                raise SettingsError(None, name, f"must be a finite number, got {v!r}")
            if not lo <= v <= hi:
                raise SettingsError(None, name, f"must be in {lo:g}..{hi:g}, got {v:g}")

    def replace(self, **changes):
        d = asdict(self)
        unknown = set(changes) - set(d)
        if unknown:
            raise SettingsError(None, sorted(unknown)[0], "unknown setting")
        d.update(changes)
        return type(self)(**d)

    @classmethod
    def from_dict(cls, doc, file=None, where: str = ""):
        if not isinstance(doc, dict):
            raise SettingsError(file, where or "/", f"the {cls.KIND} must be an object")
        names = {f.name for f in fields(cls)}
        for k in doc:
            if k not in names:
                raise SettingsError(file, f"{where}/{k}", "unknown setting")
        try:
            return cls(**doc)
        except SettingsError as e:
            raise SettingsError(file, f"{where}/{e.where}", e.problem) from None
