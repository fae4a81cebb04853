"""The batched local->model job for a fixed skeleton and number of characters.

``LocalToModelJob(skeleton, n)`` owns preallocated buffers for ``n`` characters and turns
local TRS poses (n, J, ...) into model matrices (n, J, 4, 4) with a fixed number of numpy
calls. Matrices are kept as struct-of-arrays 3x4 affine blocks, shape (3, 4, n*J + 1): the
element axes lead, so each step is a few big elementwise calls rather than many tiny 4x4
matmuls (numpy's stacked 4x4 matmul costs ~140 ns a matrix here; the elementwise form ~30 ns).
The extra last column is an identity sentinel that roots point to.

Two schedules, both exact to rounding (same products, possibly associated differently):

- ``"doubling"`` (pointer jumping): every joint composes with its 2^k-th ancestor's running
  product, k = 0, 1, 2, ...; ceil(log2(depth + 1)) steps (4 for the 49-bone humanoid) of 4
  numpy calls each. Fewest calls: best for few characters.
- ``"levels"``: one step per hierarchy level (parents first), touching each joint once;
  least arithmetic: best for many characters.

- ``"rigid"`` (no scale: every local scale is 1): model rotations by pointer doubling on
  quaternions (each step one gather, one outer product, one (4, 16) matrix product), then
  model translations in one matrix product, because given the model rotations they are
  linear: ``t_model = A @ (R_parent_model t_local)`` with A the constant ancestor matrix.

``"auto"`` picks doubling below ``AUTO_LEVELS_FROM`` characters, levels above (measured
crossover, see docs/performance.md).

Local rotations must be unit quaternions: the rotation block is built as one matrix
product of the quaternion outer product q q^T with a constant (12, 16) map, using
x^2 + y^2 + z^2 + w^2 = 1 for the identity part.
"""

from __future__ import annotations

import numpy as np

from .skeleton import Skeleton

AUTO_LEVELS_FROM = 24


def _quat_outer_to_matrix() -> np.ndarray:
    """(12, 16) map from vec(q q^T) (q = x, y, z, w) to a 3x4 block [R | 0], R of unit q."""
    X, Y, Z, W = range(4)
    M = np.zeros((3, 4, 4, 4))

    def add(i, k, a, b, c):
        M[i, k, a, b] += c

    # R = I*(x2+y2+z2+w2) + 2 * (...) written entry by entry
    for i in range(3):
        for q in range(4):
            add(i, i, q, q, 1.0)
    add(0, 0, Y, Y, -2.0)
    add(0, 0, Z, Z, -2.0)  # noqa: E702
    add(1, 1, X, X, -2.0)
    add(1, 1, Z, Z, -2.0)  # noqa: E702
    add(2, 2, X, X, -2.0)
    add(2, 2, Y, Y, -2.0)  # noqa: E702
    add(0, 1, X, Y, 2.0)
    add(0, 1, W, Z, -2.0)  # noqa: E702
    add(0, 2, X, Z, 2.0)
    add(0, 2, W, Y, 2.0)  # noqa: E702
    add(1, 0, X, Y, 2.0)
    add(1, 0, W, Z, 2.0)  # noqa: E702
    add(1, 2, Y, Z, 2.0)
    add(1, 2, W, X, -2.0)  # noqa: E702
    add(2, 0, X, Z, 2.0)
    add(2, 0, W, Y, -2.0)  # noqa: E702
    add(2, 1, Y, Z, 2.0)
    add(2, 1, W, X, 2.0)  # noqa: E702
    return M.reshape(12, 16)


QQ_TO_34 = _quat_outer_to_matrix()
QQ_TO_R9 = np.ascontiguousarray(QQ_TO_34.reshape(3, 4, 16)[:, :3].reshape(9, 16))


def _hamilton() -> np.ndarray:
    """(4, 16) map from vec(p q^T) to the Hamilton product p * q (x, y, z, w order)."""
    X, Y, Z, W = range(4)
    H = np.zeros((4, 4, 4))
    for c, terms in {
        X: [(W, X, 1), (X, W, 1), (Y, Z, 1), (Z, Y, -1)],
        Y: [(W, Y, 1), (X, Z, -1), (Y, W, 1), (Z, X, 1)],
        Z: [(W, Z, 1), (X, Y, 1), (Y, X, -1), (Z, W, 1)],
        W: [(W, W, 1), (X, X, -1), (Y, Y, -1), (Z, Z, -1)],
    }.items():
        for a, b, sgn in terms:
            H[c, a, b] = sgn
    return H.reshape(4, 16)


HAMILTON = _hamilton()


class LocalToModelJob:
    """Preallocated local->model for ``n`` characters of one skeleton (see module doc)."""

    def __init__(self, skeleton: Skeleton, n: int, method: str = "auto"):
        if method == "auto":
            method = "doubling" if n < AUTO_LEVELS_FROM else "levels"
        if method not in ("doubling", "levels", "rigid"):
            raise ValueError(f"unknown local->model method {method!r}")
        self.method = method
        self.skeleton = skeleton
        self.n = n
        J = skeleton.num_joints
        self.J = J
        X = n * J
        self.X = X
        sent = X  # the identity column
        parents = skeleton.parents.astype(np.intp)
        base = (np.arange(n, dtype=np.intp) * J)[:, None]
        pflat = np.where(parents[None, :] >= 0, base + parents[None, :], sent).reshape(-1)
        pflat = np.concatenate((pflat, [sent])).astype(np.intp)
        # buffers: local (3,4,X+1), model ping-pong, product scratch
        self.local = np.zeros((3, 4, X + 1))
        self._a = np.zeros((3, 4, X + 1))
        self._b = np.zeros((3, 4, X + 1))
        for buf in (self.local, self._a, self._b):
            buf[0, 0, sent] = buf[1, 1, sent] = buf[2, 2, sent] = 1.0
        self._q = np.zeros((4, X + 1))
        self._q[3, sent] = 1.0
        self._qq = np.empty((4, 4, X + 1))
        self._local12 = self.local.reshape(12, X + 1)
        self._local_t = self.local[:, 3, :X]
        self._local_r = self.local[:, :3, :X]
        self._q_body = self._q[:, :X]
        self._qq16 = self._qq.reshape(16, X + 1)
        self._qq_a = self._q[:, None, :]
        self._qq_b = self._q[None, :, :]
        if method in ("doubling", "rigid"):
            steps = []
            p = pflat
            depth = int(skeleton.depth.max(initial=0))
            reach = 1
            while reach <= depth:
                steps.append(p)
                p = p[p]
                reach *= 2
            self._steps = steps
            self._gather = np.empty((3, 4, X + 1))
            self._prod = np.empty((3, 3, 4, X + 1))
        if method == "rigid":
            self._pflat = pflat
            self._qa = np.zeros((4, X + 1))
            self._qb = np.zeros((4, X + 1))
            self._qa[3, sent] = self._qb[3, sent] = 1.0
            self._qg = np.empty((4, X + 1))
            self._qg_a = self._qg[:, None, :]
            self._R = np.empty((9, X + 1))
            self._Rg = np.empty((9, X + 1))
            self._Rg3 = self._Rg[:, :X].reshape(3, 3, X)
            self._tl = np.empty((3, X))
            self._tl_b = self._tl[None]
            self._rt = np.empty((3, 3, X))
            self._u = np.empty((3, n, J))
            self._u2 = self._u.reshape(3 * n, J)
            anc = np.zeros((J, J))
            for j in range(J):  # once, at construction
                k = j
                while k >= 0:
                    anc[j, k] = 1.0
                    k = int(parents[k])
            self._ancT = np.ascontiguousarray(anc.T)
            self._tm = np.empty((3, n, J))
            self._tm2 = self._tm.reshape(3 * n, J)
        elif method == "levels":
            lv = []
            for level in skeleton.levels[1:]:
                idx = (base + level[None, :]).reshape(-1).astype(np.intp)
                lv.append((idx, pflat[idx]))
            self._levels = lv
            self._levels_root = (base + skeleton.levels[0][None, :]).reshape(-1) if skeleton.levels else None
        self.model_matrices = np.zeros((n, J, 4, 4))
        self.model_matrices[..., 3, 3] = 1.0
        self._out34 = self.model_matrices[..., :3, :].transpose(2, 3, 0, 1)  # (3, 4, n, J) view
        self._result = self._a

    # -- inputs ------------------------------------------------------------------------
    def set_local_trs(self, t: np.ndarray, r: np.ndarray, s: np.ndarray | None = None) -> None:
        """Local translations (n, J, 3), unit rotations (n, J, 4) and optional scales (n, J, 3)."""
        X = self.X
        if self.method == "rigid":
            if s is not None and not np.all(s == 1.0):
                raise ValueError("the rigid local->model job takes no scales")
            self._qa[:, :X] = r.reshape(X, 4).T
            self._tl[...] = t.reshape(X, 3).T
            return
        self._q_body[...] = r.reshape(X, 4).T
        np.multiply(self._qq_a, self._qq_b, out=self._qq)
        np.matmul(QQ_TO_34, self._qq16, out=self._local12)
        if s is not None:
            self._local_r *= s.reshape(X, 3).T[None, :, :]
        self._local_t[...] = t.reshape(X, 3).T

    def set_local_matrices(self, m: np.ndarray) -> None:
        """Local matrices (n, J, 4, 4) (affine)."""
        self.local[:, :, : self.X] = m[..., :3, :].reshape(self.X, 3, 4).transpose(1, 2, 0)

    # -- the job -----------------------------------------------------------------------
    def run(self) -> np.ndarray:
        """Compute model matrices; returns ``model_matrices`` (n, J, 4, 4), filled in place."""
        if self.method == "rigid":
            return self._run_rigid()
        if self.method == "doubling":
            src = self.local
            dst = self._a
            other = self._b
            g = self._gather
            prod = self._prod
            if not self._steps:
                dst[...] = src
            for p in self._steps:
                src.take(p, axis=2, out=g)
                np.multiply(g[:, :3, None, :], src[None, :, :, :], out=prod)
                np.add.reduce(prod, axis=1, out=dst)
                dst[:, 3] += g[:, 3]
                src = dst
                dst, other = other, dst
            res = src
        else:
            res = self._a
            res[...] = self.local
            for idx, pidx in self._levels:
                ap = res.take(pidx, axis=2)
                al = res.take(idx, axis=2)
                c = np.add.reduce(ap[:, :3, None, :] * al[None, :, :, :], axis=1)
                c[:, 3] += ap[:, 3]
                res[:, :, idx] = c
        self._result = res
        self._out34[...] = res[:, :, : self.X].reshape(3, 4, self.n, self.J)
        return self.model_matrices

    def _run_rigid(self) -> np.ndarray:
        X = self.X
        src, dst = self._qa, self._qb
        g = self._qg
        qq = self._qq
        for p in self._steps:
            src.take(p, axis=1, out=g)
            np.multiply(self._qg_a, src[None, :, :], out=qq)
            np.matmul(HAMILTON, self._qq16, out=dst)
            src, dst = dst, src
        if src is not self._qa:  # keep the local rotations' buffer for the next frame's input
            self._qa, self._qb = self._qb, self._qa
        # model rotation matrices, and each joint's parent's
        np.multiply(src[:, None, :], src[None, :, :], out=qq)
        np.matmul(QQ_TO_R9, self._qq16, out=self._R)
        self._R.take(self._pflat, axis=1, out=self._Rg)
        # u = R_parent t_local; t_model = ancestors @ u (one product for all characters)
        np.multiply(self._Rg3, self._tl_b, out=self._rt)
        np.add.reduce(self._rt, axis=1, out=self._u.reshape(3, X))
        np.matmul(self._u2, self._ancT, out=self._tm2)
        self._out34[:, :3] = self._R[:, :X].reshape(3, 3, self.n, self.J)
        self._out34[:, 3] = self._tm
        return self.model_matrices
