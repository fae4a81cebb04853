"""Seeded mutation fuzzing of the glTF loader: JSON values replaced or deleted in small
valid files, and random bytes changed in GLB files. Whatever comes out must be a safe
model or an AssetError (never another exception, never an "internal error", never a load
of 2 s or more). Deterministic: fixed seeds, fixed counts."""

from __future__ import annotations

import copy
import json
import random
import shutil
import signal

import pytest
from gltf_checks import assert_model_safe, shared_assets
from test_gltf_write import authored_model

from anima_app.assets.gltf import load_gltf, write_glb
from anima_app.errors import AssetError

VALUES = [None, -1, 0, 1, 2, 3, 7, 2**31, 2**53 + 5, -2**40, 0.5, -0.0, 1e308, 1e-310, "", "x", "LINEAR",
          "CUBICSPLINE", "STEP", "MAT4", "VEC3", 5126, 5121, 5123, 5125, 5120, True, False, [], {}, [0],
          [1, 2, 3], {"a": 1}, [None], "data:application/octet-stream;base64,AAAA", "../x", "http://x",
          [0, 0, 0, 0], [1e30, 1e30, 1e30]]
SOURCES = ["asset-generator/Animation_Skin/Animation_Skin_01.gltf",
           "asset-generator/Animation_Node/Animation_Node_05.gltf",
           "asset-generator/Animation_SkinType/Animation_SkinType_01.gltf",
           "external/SimpleSkin.gltf", "external/SimpleSkinning.gltf"]


class LoadTimeout(BaseException):
    pass


def _alarm(signum, frame):
    raise LoadTimeout()


def _paths(v, p=()):
    yield p
    if isinstance(v, dict):
        for k, x in v.items():
            yield from _paths(x, p + (k,))
    elif isinstance(v, list):
        for i, x in enumerate(v):
            yield from _paths(x, p + (i,))


def _check(path, problems: list) -> str:
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, 2.0)
    try:
        model = load_gltf(path)
    except AssetError as exc:
        if exc.problem.startswith("internal error") or exc.file != str(path):
            problems.append(f"{path.name}: {exc}")
        return "refused"
    except LoadTimeout:
        problems.append(f"{path.name}: load took 2 s or more")
        return "timeout"
    except Exception as exc:  # noqa: BLE001
        problems.append(f"{path.name}: {type(exc).__name__}: {exc}")
        return "other"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    try:
        assert_model_safe(model)
    except AssertionError as exc:
        problems.append(f"{path.name}: unsafe model: {exc!r}")
    return "loaded"


def test_json_mutations(tmp_path):
    assets = shared_assets()
    if assets is None:
        pytest.skip("third-party assets not found")
    for src in SOURCES:  # resources (.bin, textures) beside the mutated copies
        for f in (assets / src).parent.glob("*.bin"):
            shutil.copy(f, tmp_path / f.name)
    rng = random.Random(20241)
    problems, outcomes = [], []
    for it in range(250):
        doc = json.loads((assets / rng.choice(SOURCES)).read_text())
        for _ in range(rng.randint(1, 3)):
            paths = [p for p in _paths(doc) if p]
            if not paths:
                break
            *parent, key = rng.choice(paths)
            holder = doc
            for k in parent:
                holder = holder[k]
            if rng.random() < 0.15:
                del holder[key]
            else:
                holder[key] = copy.deepcopy(rng.choice(VALUES))
        path = tmp_path / f"m{it}.gltf"
        path.write_text(json.dumps(doc))
        outcomes.append(_check(path, problems))
    assert not problems, "\n".join(problems)
    assert outcomes.count("loaded") > 10 and outcomes.count("refused") > 100


def test_byte_mutations(tmp_path):
    sources = [write_glb(authored_model(), tmp_path / "authored.glb").read_bytes()]
    assets = shared_assets()
    if assets is not None:
        sources.append((assets / "external" / "RiggedFigure.glb").read_bytes())
    rng = random.Random(777)
    problems, outcomes = [], []
    for it in range(150):
        data = bytearray(rng.choice(sources))
        for _ in range(rng.randint(1, 8)):
            i = rng.randrange(len(data)) if rng.random() < 0.5 else rng.randrange(min(len(data), 3000))
            data[i] = rng.randrange(256)
        if rng.random() < 0.1:
            data = data[: rng.randrange(len(data))]
        path = tmp_path / f"b{it}.glb"
        path.write_bytes(bytes(data))
        outcomes.append(_check(path, problems))
    assert not problems, "\n".join(problems)
    assert outcomes.count("refused") > 50
