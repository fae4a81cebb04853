"""The foot IK's compiled steps (anim/foot_kernels.py): compiled once, used by the game.

Their results equal the numpy steps' (tests/test_foot_ik_replay.py). Here: the warm-up
compiles each kernel with exactly the argument types the game passes (a second type would
mean a second compile, ~5 s, at some frame of the game), the switch to the numpy steps, and
the background compile the app starts behind its menu.
"""

from __future__ import annotations

import numpy as np
import pytest
from footik_support import placement, pose_at, solver

import anima_app.anim.foot_kernels as fkern
from anima_app.app.characters import build_session
from anima_app.input import InputState
from anima_app.physics.world import PhysicsWorld
from anima_app.scene import load_scene


def _signatures():
    return {name: len(getattr(fkern, name).signatures) for name in fkern.KERNELS}


def test_the_warm_up_compiles_what_the_game_calls():
    fkern.prepare()
    assert fkern.ready()
    before = _signatures()
    assert all(n >= 1 for n in before.values()), before
    scene = load_scene("scenes/test_scene.json")
    session = build_session(scene, npcs=8, world=PhysicsWorld.from_scene(scene))
    ik = session.animation.foot_ik(0)[0]
    fw = InputState(keys=frozenset({"w"}))
    for _ in range(90):  # the player walks, the townsfolk walk their routes
        session.step(fw)
    assert ik._jit and ik.n >= 9
    assert session.animation.foot_ik(0)[0].casts > 0
    # the other methods apply through the same compiled kernel
    for method in ("raycast", "thesis", "full"):
        s = solver(method, n=2)
        pose, mm, curves = pose_at("Walk", [0.1, 0.6])
        s.solve(mm, pose, np.stack([placement(2.0, 0.0, -5.0), placement(3.0, 0.0, -5.0)]), curves)
        assert s._jit and np.isfinite(mm).all()
    assert _signatures() == before, "a kernel was compiled again for other argument types"


def test_numpy_steps_when_disabled(monkeypatch):
    """``ENABLED`` off (ANIMA_FOOT_IK_JIT=0): FootIK runs its numpy steps."""
    monkeypatch.setattr(fkern, "ENABLED", False)
    assert not fkern.ready()
    ik = solver("full")
    pose, mm, curves = pose_at("Idle", [0.0])
    ik.solve(mm, pose, placement(2.0, 0.0, -5.0)[None], curves)
    assert ik._jit is False
    monkeypatch.setattr(fkern, "ENABLED", True)
    fkern.prepare()
    ik.solve(mm, pose, placement(2.0, 0.0, -5.0)[None], curves)
    assert ik._jit is True


def test_background_compile_makes_the_kernels_ready(monkeypatch):
    fkern.prepare()  # (compiled or cached: the thread then only loads them)
    monkeypatch.setattr(fkern, "_ready", False)
    fkern.prepare_in_background()
    thread = fkern._background
    assert thread is not None and not fkern.prepare()  # (prepare does not wait for it)
    thread.join(timeout=120)
    assert fkern.ready() and fkern._background is None


def test_the_kernels_cache_lives_in_the_user_cache_not_in_the_package():
    """numba's cache of the kernels is under ``cache_dir()`` (NUMBA_CACHE_DIR or the user's
    cache folder): a cache in an installed package's ``__pycache__`` outlives ``pip
    uninstall``, and the emptied folder then shadowed a later editable install."""
    import os

    fk = fkern
    if fk.njit is None:
        pytest.skip("numba is not installed: the numpy steps run, nothing is cached")
    package = os.path.dirname(os.path.abspath(fk.__file__))
    for name in fk.KERNELS:
        index = os.path.abspath(getattr(fk, name)._cache._cache_file._index_path)
        assert index.startswith(os.path.abspath(fk.cache_dir()) + os.sep), index
        assert not index.startswith(package + os.sep), index
