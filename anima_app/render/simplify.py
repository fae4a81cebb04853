"""Mesh simplification for the skinned characters' levels of detail: meshoptimizer's
simplifier with an attribute metric (``meshopt_simplifyWithAttributes``), called through
ctypes on the library the ``meshoptimizer`` package builds.

The package (0.2.30a0, pinned in pyproject.toml) wraps this function without declaring its
argument types, so Python floats and sizes cannot be passed to it; the declaration is made
here, once, from ``meshoptimizer.h`` of the same version.
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np

_P = ctypes.POINTER


@functools.lru_cache(maxsize=1)
def _lib():
    from meshoptimizer._loader import lib

    f = lib.meshopt_simplifyWithAttributes
    f.argtypes = [_P(ctypes.c_uint), _P(ctypes.c_uint), ctypes.c_size_t,        # destination, indices, count
                  _P(ctypes.c_float), ctypes.c_size_t, ctypes.c_size_t,         # positions, count, stride
                  _P(ctypes.c_float), ctypes.c_size_t,                          # attributes, stride
                  _P(ctypes.c_float), ctypes.c_size_t,                          # weights, count
                  _P(ctypes.c_ubyte),                                           # vertex lock
                  ctypes.c_size_t, ctypes.c_float, ctypes.c_uint,               # target count, error, options
                  _P(ctypes.c_float)]                                           # result error
    f.restype = ctypes.c_size_t
    return lib


def simplify_scale(positions: np.ndarray) -> float:
    """The factor from the simplifier's relative errors to ``positions``' units (its extent:
    the package's own ``simplify_scale``, which declares its types)."""
    import meshoptimizer

    return float(meshoptimizer.simplify_scale(np.ascontiguousarray(positions, np.float32)))


def simplify(indices: np.ndarray, positions: np.ndarray, attributes: np.ndarray, weights,
             target_index_count: int, max_error: float) -> tuple[np.ndarray, float]:
    """Simplify the triangle list ``indices`` (into ``positions`` (V, 3)) toward
    ``target_index_count`` indices, stopping at ``max_error`` (relative to the mesh's
    extent): (the new indices, into the same vertices; the error reached, relative).
    ``attributes`` (V, A <= 32) join the error metric with ``weights`` (A,)."""
    idx = np.ascontiguousarray(indices, np.uint32).reshape(-1)
    pos = np.ascontiguousarray(positions, np.float32)
    att = np.ascontiguousarray(attributes, np.float32)
    w = np.ascontiguousarray(weights, np.float32).reshape(-1)
    if att.ndim != 2 or att.shape[0] != pos.shape[0] or att.shape[1] != w.size or not 0 < w.size <= 32:
        raise ValueError(f"attributes {att.shape} and weights {w.shape} do not match {pos.shape[0]} vertices")
    out = np.empty_like(idx)
    err = ctypes.c_float(0.0)
    n = _lib().meshopt_simplifyWithAttributes(
        out.ctypes.data_as(_P(ctypes.c_uint)), idx.ctypes.data_as(_P(ctypes.c_uint)), idx.size,
        pos.ctypes.data_as(_P(ctypes.c_float)), pos.shape[0], 12,
        att.ctypes.data_as(_P(ctypes.c_float)), att.shape[1] * 4,
        w.ctypes.data_as(_P(ctypes.c_float)), w.size, None,
        int(target_index_count), float(max_error), 0, ctypes.byref(err))
    return out[:n].copy(), float(err.value)
