"""Robustness against the Khronos glTF-Validator's own test suite (372 files).

Every file either loads into a model that is safe to use (finite, in range, normalised,
ordered: ``gltf_checks.assert_model_safe``) or is refused with our ``AssetError`` naming
the file, the place (a JSON pointer, or ``byte N`` for container / JSON syntax problems)
and the problem. No other exception escapes, no load takes 2 s, nothing returns NaN.
Valid files (0 errors in the validator's report) load, except the few listed in
``VALID_BUT_REFUSED`` with their reason. Run with ``-s`` to see the counts.
"""

from __future__ import annotations

import collections
import json
import re
import signal
import time

import numpy as np
import pytest
from gltf_checks import assert_model_safe, shared_assets

from anima_app.assets.gltf import load_gltf
from anima_app.errors import AssetError

TIMEOUT_S = 2.0

# valid glTF that we cannot load, and why (keep this short)
VALID_BUT_REFUSED = {
    "base/data/asset/min_version_valid.gltf": "asset.minVersion is 2.1: it requires a glTF 2.1 loader",
    "base/data/root/named_objects.gltf": "its mesh reads a buffer without uri: there is no data to load",
    "base/data/root/unused_objects.gltf": "its mesh reads a buffer without uri: there is no data to load",
}


class LoadTimeout(BaseException):
    """Raised by the alarm; a BaseException so that no ``except Exception`` can swallow it."""


def _alarm(signum, frame):
    raise LoadTimeout()


def _kind(where: str) -> str:
    if where.startswith("byte"):
        return "container/JSON bytes"
    parts = where.strip("/").split("/")
    return parts[0] or "root"


def test_validator_suite():
    assets = shared_assets()
    if assets is None:
        pytest.skip("third-party assets not found (../shared, $ANIMA_SHARED or /work/shared)")
    base = assets / "gltf-validator-tests"
    index = json.loads((base / "index.json").read_text())
    assert len(index) == 372
    counts = collections.Counter()
    refusal_kinds = collections.Counter()
    code_outcome: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    failures = []
    slowest = (0.0, "")
    old = signal.signal(signal.SIGALRM, _alarm)
    try:
        for entry in index:
            rel = entry["file"]
            path = base / rel
            invalid = entry["errors"] > 0
            t0 = time.perf_counter()
            signal.setitimer(signal.ITIMER_REAL, TIMEOUT_S)
            try:
                model = load_gltf(path)
                outcome, err = "loaded", None
            except AssetError as exc:
                outcome, err, model = "refused", exc, None
            except LoadTimeout:
                failures.append(f"{rel}: load took more than {TIMEOUT_S} s")
                continue
            except Exception as exc:  # noqa: BLE001 - this is what the test is about
                failures.append(f"{rel}: {type(exc).__name__} escaped: {exc}")
                continue
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            dt = time.perf_counter() - t0
            slowest = max(slowest, (dt, rel))
            counts[outcome] += 1
            counts[f"{'invalid' if invalid else 'valid'}-{outcome}"] += 1
            for code in entry["error_codes"]:
                code_outcome[code][outcome] += 1
            if err is not None:
                refusal_kinds[_kind(err.where)] += 1
                if err.file != str(path):
                    failures.append(f"{rel}: the error names file {err.file!r}")
                if not re.match(r"^(/|byte \d+)", err.where) or not err.problem.strip():
                    failures.append(f"{rel}: unclear error {err.where!r}: {err.problem!r}")
                if err.problem.startswith("internal error"):
                    failures.append(f"{rel}: an unexpected exception was wrapped: {err.problem}")
                if not invalid and rel not in VALID_BUT_REFUSED:
                    failures.append(f"{rel}: valid file refused: {err}")
            else:
                try:
                    assert_model_safe(model)
                except AssertionError as exc:
                    failures.append(f"{rel}: loaded but not safe to use: {exc!r}")
                if rel in VALID_BUT_REFUSED:
                    failures.append(f"{rel}: listed as refused but loads; update VALID_BUT_REFUSED")
    finally:
        signal.signal(signal.SIGALRM, old)
    print(f"\nvalidator suite: {len(index)} files, {counts['refused']} refused, {counts['loaded']} loaded; "
          f"valid {counts['valid-loaded']} loaded / {counts['valid-refused']} refused; "
          f"invalid {counts['invalid-refused']} refused / {counts['invalid-loaded']} loaded safely; "
          f"slowest load {slowest[0] * 1e3:.1f} ms ({slowest[1]})")
    print("refusals by where the problem is: "
          + ", ".join(f"{k} {v}" for k, v in refusal_kinds.most_common()))
    loaded_codes = sorted((c for c, o in code_outcome.items() if o["loaded"]),
                          key=lambda c: -code_outcome[c]["loaded"])
    print("validator error codes always refused: "
          f"{sum(1 for o in code_outcome.values() if not o['loaded'])} of {len(code_outcome)}")
    print("error codes of invalid files that loaded safely (files loaded/refused): "
          + ", ".join(f"{c} {code_outcome[c]['loaded']}/{code_outcome[c]['refused']}" for c in loaded_codes))
    assert not failures, "\n".join(failures)
    assert counts["valid-refused"] == len(VALID_BUT_REFUSED)
    assert np.isfinite(slowest[0]) and slowest[0] < TIMEOUT_S
