"""The BLAS thread count of numpy's OpenBLAS, set at run time.

The animator's hot paths are many mid-size matrix products (a (9, 16) map times a
(16, 5000) block, and the like). OpenBLAS splits those over threads; on a busy machine
(the game loop, rendering and physics share the cores) waking those threads costs far more
than the product: measured here, the level-ordered local->model of 100 characters took
8.2 ms with OpenBLAS's default threads and 0.9 ms with one. The game runs its own frame loop,
so one BLAS thread is the right setting for it.

``limit_threads(n)`` finds the OpenBLAS library numpy loaded (via /proc/self/maps on Linux)
and calls its ``*set_num_threads*`` entry point through ctypes (what threadpoolctl does; the
OPENBLAS_NUM_THREADS variable only works before numpy is imported). It returns the previous
count, or None when no OpenBLAS is found (then nothing changes).
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np  # noqa: F401  (loads the BLAS library we look for)

_SET = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads_64_", "scipy_openblas_set_num_threads",
        "openblas_set_num_threads64_", "openblas_set_num_threads")
_GET = ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads_64_", "scipy_openblas_get_num_threads",
        "openblas_get_num_threads64_", "openblas_get_num_threads")


def _openblas_all() -> tuple:
    """(set, get) of every OpenBLAS library loaded now, numpy's first (numpy.libs sorts
    before scipy.libs; scipy, which trimesh loads, brings its own, whose idle threads spin
    on the same two cores)."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as f:
            paths = sorted({ln.split()[-1] for ln in f if "openblas" in ln.lower() and ln.split()[-1].startswith("/")})
    except OSError:
        return ()
    return _libs(tuple(paths))


@functools.cache
def _libs(paths: tuple) -> tuple:
    found = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        setter = next((getattr(lib, n) for n in _SET if hasattr(lib, n)), None)
        getter = next((getattr(lib, n) for n in _GET if hasattr(lib, n)), None)
        if setter is not None and getter is not None:
            setter.argtypes = [ctypes.c_int]
            getter.restype = ctypes.c_int
            found.append((setter, getter))
    return tuple(found)


def threads() -> int | None:
    """numpy's OpenBLAS's current thread count (None if not found)."""
    libs = _openblas_all()
    return int(libs[0][1]()) if libs else None


def limit_threads(n: int = 1) -> int | None:
    """Set every OpenBLAS in the process (numpy's, and scipy's where it is loaded) to at most
    ``n`` threads; returns numpy's previous count (None: not found)."""
    libs = _openblas_all()
    if not libs:
        return None
    prev = int(libs[0][1]())
    for setter, getter in libs:
        if int(getter()) != n:
            setter(int(n))
    return prev
