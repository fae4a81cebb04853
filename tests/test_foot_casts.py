"""FootCaster.box_rows: the path for many rows of which some are cast (only those rows
converted) gives what the all-rows path gives, misses included, retries included."""

from __future__ import annotations

import numpy as np
from footik_support import world

import anima_app.anim.foot_casts as fc
from anima_app.anim.foot_casts import FootCaster


def test_box_rows_subset_path_equals_the_all_rows_path(monkeypatch):
    w = world()
    caster = FootCaster(w)
    rng = np.random.default_rng(3)
    K = 40
    b = np.array([(-10.0, 0.0, -16.0), (10.0, 0.0, 10.0)])  # around the test scene's stairs and boxes
    centers = rng.uniform(b[0], b[1], size=(K, 3))
    centers[:, 1] = rng.uniform(-0.2, 1.5, size=K)  # some start inside things: the retry
    yaw = rng.uniform(-np.pi, np.pi, size=K)
    quats = np.zeros((K, 4))
    quats[:, 1], quats[:, 3] = np.sin(0.5 * yaw), np.cos(0.5 * yaw)
    shapes = [caster.shape((0.05, 0.01, 0.07))] * K
    full, half = [caster.options(1.2)] * K, [caster.options(0.6)] * K
    filters = [caster.filter(None)] * K
    retry = (half, [0.6] * K)
    idx = sorted(rng.choice(K, size=25, replace=False).tolist())
    got = {}
    for tag, limit in (("some", 0), ("all", 10_000)):
        monkeypatch.setattr(fc, "_FEW_ROWS", limit)
        c0 = caster.casts
        got[tag] = (caster.box_rows(centers, quats, shapes, full, filters, idx, retry), caster.casts - c0)
    a, b_ = got["some"][0], got["all"][0]
    assert got["some"][1] == got["all"][1] >= len(idx)
    np.testing.assert_array_equal(a, b_)
    hit = np.isfinite(a[:, 0])
    assert hit.any() and (~hit[idx]).sum() < len(idx)  # some rows hit
    miss = np.setdiff1d(np.arange(K), idx)
    assert np.all(np.isinf(a[miss, 0])) and np.all(a[miss, 7] == -1.0)  # not asked for: misses
