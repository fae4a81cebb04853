"""``anima_app.blas``: one thread for every OpenBLAS in the process (numpy's and scipy's)."""

from __future__ import annotations

import pytest

from anima_app import blas


def test_limit_threads_reaches_every_openblas():
    libs = blas._openblas_all()
    if not libs:
        pytest.skip("no OpenBLAS library found in this process")
    try:
        import scipy.linalg  # noqa: F401  (scipy brings its own OpenBLAS where it is installed)
    except ImportError:
        pass
    libs = blas._openblas_all()
    before = [int(get()) for _, get in libs]
    try:
        assert blas.limit_threads(1) == before[0]
        assert [int(get()) for _, get in libs] == [1] * len(libs)
        assert blas.threads() == 1
    finally:
        for (set_, _), n in zip(libs, before):
            set_(n)
