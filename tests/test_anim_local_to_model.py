"""The preallocated local->model job equals the reference level-by-level matmul to 1e-12."""

from __future__ import annotations

import numpy as np
import pytest

from anima_app.anim import synthetic
from anima_app.anim.local_to_model import LocalToModelJob
from anima_app.anim.pose import local_to_model
from anima_app.anim.skeleton import Skeleton
from anima_app.mathx import quat, transform

rng = np.random.default_rng(5)


@pytest.mark.parametrize("method", ["doubling", "levels", "rigid", "rigid-levels"])
@pytest.mark.parametrize("n", [1, 3, 40])
def test_matches_reference(method, n):
    sk = synthetic.humanoid_skeleton()
    J = sk.num_joints
    t = rng.normal(size=(n, J, 3))
    r = quat.normalize(rng.normal(size=(n, J, 4)))
    rigid = method.startswith("rigid")
    s = np.ones((n, J, 3)) if rigid else rng.uniform(0.5, 1.5, size=(n, J, 3))
    ref = local_to_model(sk, transform.compose_trs(t, r, s))
    job = LocalToModelJob(sk, n, method)
    job.set_local_trs(t, r, None if rigid else s)
    out = job.run()
    assert out.shape == (n, J, 4, 4)
    assert np.abs(out - ref).max() < 1e-12
    # running again with new inputs reuses the buffers and stays exact
    r2 = quat.normalize(rng.normal(size=(n, J, 4)))
    job.set_local_trs(t, r2, None if rigid else s)
    ref2 = local_to_model(sk, transform.compose_trs(t, r2, s))
    assert np.abs(job.run() - ref2).max() < 1e-12


def test_forest_and_single_joint():
    # two roots, uneven depths
    sk = Skeleton(
        ("a", "b", "c", "d", "e"),
        np.array([-1, 0, -1, 2, 3]),
        rng.normal(size=(5, 3)),
        quat.normalize(rng.normal(size=(5, 4))),
        np.ones((5, 3)),
    )
    for method in ("doubling", "levels", "rigid", "rigid-levels"):
        job = LocalToModelJob(sk, 2, method)
        t = rng.normal(size=(2, 5, 3))
        r = quat.normalize(rng.normal(size=(2, 5, 4)))
        job.set_local_trs(t, r)
        ref = local_to_model(sk, transform.compose_trs(t, r, np.ones((2, 5, 3))))
        assert np.abs(job.run() - ref).max() < 1e-12
    one = Skeleton(("root",), np.array([-1]), np.zeros((1, 3)), np.array([[0, 0, 0, 1.0]]), np.ones((1, 3)))
    job = LocalToModelJob(one, 1)
    job.set_local_trs(np.array([[[1.0, 2, 3]]]), np.array([[[0, 0, 0, 1.0]]]))
    assert np.array_equal(job.run()[0, 0, :3, 3], [1, 2, 3])


def test_auto_picks_by_count():
    sk = synthetic.humanoid_skeleton()
    assert LocalToModelJob(sk, 1).method == "doubling"
    assert LocalToModelJob(sk, 500).method == "levels"
    assert LocalToModelJob(sk, 1, rigid=True).method == "rigid"
    assert LocalToModelJob(sk, 500, rigid=True).method == "rigid-levels"
