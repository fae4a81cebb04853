"""Where the app's own files are: shaders/ and scenes/.

In a source checkout they sit beside ``anima_app/`` (the design card's layout). In an
installed wheel they are the data packages ``anima_app.shaders`` and ``anima_app.scenes``
(see setup.py). Callers ask for a folder and get a ``pathlib.Path`` either way.
"""

from __future__ import annotations

import importlib.util
from functools import cache
from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


@cache
def resource_dir(kind: str) -> Path:
    """The folder of ``kind`` ("shaders" or "scenes")."""
    if kind not in ("shaders", "scenes"):
        raise ValueError(f"unknown resource kind {kind!r}")
    checkout = _PACKAGE_DIR.parent / kind
    if checkout.is_dir():
        return checkout
    spec = importlib.util.find_spec(f"anima_app.{kind}")
    if spec is not None and spec.submodule_search_locations:
        return Path(next(iter(spec.submodule_search_locations)))
    raise FileNotFoundError(f"the app's {kind}/ folder is missing (looked in {checkout})")


def shaders_dir() -> Path:
    return resource_dir("shaders")


def scenes_dir() -> Path:
    return resource_dir("scenes")


def scene_path(name: str | Path) -> Path:
    """Resolve a scene-relative path: as given if it exists, else inside scenes/."""
    p = Path(name)
    if p.exists():
        return p
    q = scenes_dir() / p
    if q.exists():
        return q
    # also accept "scenes/xyz" given from elsewhere than the checkout root
    if p.parts and p.parts[0] == "scenes":
        r = scenes_dir().joinpath(*p.parts[1:])
        if r.exists():
            return r
    return p
