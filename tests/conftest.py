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
