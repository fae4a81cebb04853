"""Shared test fixtures.

``shared_dir`` is ../shared (third-party test data), or $ANIMA_SHARED, or /work/shared;
tests that need it skip with a clear reason where none of them exists.
``gltf_validator`` runs the Khronos glTF-Validator (npm, under .ci/node_modules or
/work/main/.ci/node_modules) through node; it skips with the reason when either is absent.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"


def _shared_candidates() -> list[Path]:
    out = [SHARED]
    if os.environ.get("ANIMA_SHARED"):
        out.append(Path(os.environ["ANIMA_SHARED"]))
    out.append(Path("/work/shared"))
    return out


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    for cand in _shared_candidates():
        if (cand / "assets").is_dir():
            return cand
    pytest.skip(f"third-party test data not found (looked in {[str(c) for c in _shared_candidates()]})")


@pytest.fixture(scope="session")
def gltf_validator():
    """A function FILE(s) -> list of validator reports (dicts), one per file."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed: the Khronos glTF-Validator cannot run")
    dirs = [ROOT / ".ci" / "node_modules", Path("/work/main/.ci/node_modules")]
    mods = next((d for d in dirs if (d / "gltf-validator" / "package.json").is_file()), None)
    if mods is None:
        pytest.skip(f"npm package gltf-validator not found in {[str(d) for d in dirs]} (.ci/run installs it)")
    runner = ROOT / "tests" / "validate_gltf.mjs"

    def validate(*files) -> list[dict]:
        res = subprocess.run([node, str(runner), str(mods), *map(str, files)], capture_output=True, text=True,
                             timeout=120, check=False)
        if res.returncode != 0:
            raise RuntimeError(f"validator failed: {res.stderr.strip()}")
        return [json.loads(line) for line in res.stdout.splitlines() if line.strip()]

    return validate


@pytest.fixture(scope="session")
def built_characters():
    """The four authored characters, built once per session: name -> Built (model, mesh,
    locomotion solves). See anima_app.assets.characters."""
    from anima_app.assets.characters.build import build_character
    from anima_app.assets.characters.roster import CHARACTERS

    return {name: build_character(spec) for name, spec in CHARACTERS.items()}


@pytest.fixture(scope="session")
def node_modules():
    """(node executable, node_modules folder) for tests that run npm packages; skips with
    the reason when node or the folder (.ci/node_modules, /work/main/.ci/node_modules) is absent."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed")
    dirs = [ROOT / ".ci" / "node_modules", Path("/work/main/.ci/node_modules")]
    mods = next((d for d in dirs if d.is_dir()), None)
    if mods is None:
        pytest.skip(f"no node_modules folder in {[str(d) for d in dirs]} (.ci/run installs it)")
    return node, mods


# --- rendering -----------------------------------------------------------------------------


def pytest_addoption(parser):
    parser.addoption("--regen-golden", action="store_true", default=False,
                     help="rewrite the golden screenshots in tests/golden/ instead of comparing")


@pytest.fixture(scope="session")
def regen_golden(request) -> bool:
    return bool(request.config.getoption("--regen-golden"))


@pytest.fixture(scope="session")
def gl_ctx():
    """One standalone EGL context (OpenGL 3.3 core) for the whole session."""
    moderngl = pytest.importorskip("moderngl")
    try:
        ctx = moderngl.create_standalone_context(backend="egl", require=330)
    except Exception as exc:  # no EGL / Mesa on this machine
        pytest.skip(f"no headless OpenGL 3.3 context through EGL: {exc}")
    yield ctx
    ctx.release()


@pytest.fixture
def gl(gl_ctx):
    """The session's EGL context, with GL errors cleared and default state before each test."""
    gl_ctx.clear_errors()
    gl_ctx.screen  # noqa: B018 - keep the default framebuffer object alive
    yield gl_ctx
    gl_ctx.scissor = None
    gl_ctx.disable(gl_ctx.BLEND | gl_ctx.CULL_FACE)
    gl_ctx.gc()


@pytest.fixture(scope="module")
def scene():
    """The test scene's definition (loaded once per test module)."""
    from anima_app.scene import load_scene

    return load_scene("scenes/test_scene.json")


@pytest.fixture(scope="module")
def world(scene):
    """A physics world of the test scene, one per test module (a module may add colliders)."""
    from anima_app.physics.world import PhysicsWorld

    return PhysicsWorld.from_scene(scene)


def pytest_sessionstart(session):
    """The foot IK's compiled kernels, compiled (first run on a machine: ~25 s) or loaded from
    numba's cache before any test, so that the tests that start ``anima`` in a subprocess
    load them from the cache rather than each compiling them."""
    from anima_app.anim import foot_kernels

    foot_kernels.prepare()
