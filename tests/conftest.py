"""Shared test fixtures.

``shared_dir`` is ../shared (third-party test data); tests that need it skip with a clear
reason where it is absent.
"""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    if not (SHARED / "assets").is_dir():
        pytest.skip(f"third-party test data not found at {SHARED} (../shared is absent)")
    return SHARED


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
