"""Golden-image comparison for the screenshot tests.

``compare_golden(name, rgb, regen)`` compares an (H, W, 3) uint8 render with
``tests/golden/<name>.png``. It passes when the mean absolute difference is at most
``MEAN_TOL`` (of 255) and at most ``FRACTION_TOL`` of the pixels differ by more than
``PIXEL_TOL`` in some channel. On failure it writes ``tests/_artifacts/<name>.actual.png``
and ``<name>.diff.png`` (the difference, amplified) and says where they are. With
``regen`` (pytest ``--regen-golden``) it rewrites the golden file instead.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parent
GOLDEN = ROOT / "golden"
ARTIFACTS = ROOT / "_artifacts"

MEAN_TOL = 1.5
PIXEL_TOL = 24
FRACTION_TOL = 0.005


def compare_golden(name: str, rgb: np.ndarray, regen: bool) -> None:
    path = GOLDEN / f"{name}.png"
    if regen:
        GOLDEN.mkdir(exist_ok=True)
        Image.fromarray(rgb).save(path)
        return
    if not path.exists():
        pytest.fail(f"golden image {path} is missing: run pytest --regen-golden to create it")
    with Image.open(path) as im:
        want = np.asarray(im.convert("RGB"))
    if want.shape != rgb.shape:
        _write_artifacts(name, rgb, None)
        pytest.fail(f"{name}: size {rgb.shape[1]}x{rgb.shape[0]} differs from the golden "
                    f"{want.shape[1]}x{want.shape[0]} (actual image in {ARTIFACTS})")
    diff = np.abs(rgb.astype(np.int16) - want.astype(np.int16))
    mean = float(diff.mean())
    frac = float(np.mean(diff.max(axis=-1) > PIXEL_TOL))
    if mean > MEAN_TOL or frac > FRACTION_TOL:
        _write_artifacts(name, rgb, diff)
        pytest.fail(f"{name}: differs from {path}: mean abs diff {mean:.2f} (max {MEAN_TOL}), "
                    f"{frac:.2%} of pixels off by > {PIXEL_TOL} (max {FRACTION_TOL:.1%}); "
                    f"actual and diff images written to {ARTIFACTS}")


def _write_artifacts(name: str, rgb: np.ndarray, diff: np.ndarray | None) -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    Image.fromarray(rgb).save(ARTIFACTS / f"{name}.actual.png")
    if diff is not None:
        amp = np.clip(diff.max(axis=-1).astype(np.float32) * 4, 0, 255).astype(np.uint8)
        Image.fromarray(amp).save(ARTIFACTS / f"{name}.diff.png")
