"""The batched local->model job for a fixed skeleton and number of characters.

``LocalToModelJob(skeleton, n)`` owns preallocated buffers for ``n`` characters and turns
local TRS poses into model matrices (n, J, 4, 4) with a fixed number of numpy calls. Its
input buffers are component-major views a caller can write straight into (``in_t``
(3, n, J), ``in_q`` (4, n, J), ``in_s`` (3, n, J)); ``set_local_trs`` copies (n, J, ...)
arrays in for callers that have them. Matrices are struct-of-arrays 3x4 affine blocks,
shape (3, 4, n*J + 1): the element axes lead, so each step is a few long elementwise
calls rather than many tiny 4x4 matmuls (numpy's stacked 4x4 matmul costs ~140 ns a matrix
here; the elementwise form ~30 ns). The extra last column is an identity that roots point to.

Schedules, all exact to rounding (the same products, possibly associated differently):

- ``"doubling"`` (pointer jumping): every joint composes with its 2^k-th ancestor's running
  product, k = 0, 1, 2, ...; ceil(log2(depth + 1)) steps (4 for the 49-bone humanoid) of 4
  numpy calls each. Fewest calls: best for few characters.
- ``"levels"``: one step per hierarchy level (parents first), touching each joint once;
  least arithmetic: best for many characters.
- ``"rigid"`` (every local scale is 1): model rotations by pointer doubling on quaternions
  (per step one gather, one outer product, one (4, 16) matrix product), then the model
  translations in a single matrix product, since given the model rotations they are
  linear: ``t_model = A @ (R_parent_model t_local)``, A the constant ancestor matrix.

- ``"rigid-levels"``: the same rigid scheme with the rotations composed level by level
  (joints kept in breadth-first order, characters innermost, so a level is a contiguous
  block): least arithmetic, for many characters.

- ``"rigid-chain"`` (rigid, and the caller says which local rotations and translations vary:
  ``varying_rotations``, ``varying_translations``, the latter on roots only): doubling over
  the moving joints and their ancestors only, then every static subtree and every model
  translation in one constant matrix product (``anim.l2m_chain``). Fewest calls of all.

- ``"rigid-chain-levels"`` (the same inputs): the same split laid out for many characters:
  the chain composed level by level, one BLAS product of all characters' chain rotation
  rows with the constant map, one gather of 4-wide rows into ``model_matrices``
  (``anim.l2m_chain_levels``).

``"auto"``: for rigid skeletons (the caller says every scale is 1, ``rigid=True``) when the
varying joints are given (translations on roots only), "rigid-chain" below
``AUTO_CHAIN_UNTIL`` characters and "rigid-chain-levels" from there; else "rigid" below
``AUTO_LEVELS_FROM`` characters and "rigid-levels" from there; otherwise "doubling" and
"levels" likewise (measured crossovers, see docs/performance.md).

Local rotations must be unit quaternions: rotation blocks are built as one matrix product of
the quaternion outer product q q^T with a constant map, using x^2 + y^2 + z^2 + w^2 = 1.
"""

from __future__ import annotations

import numpy as np

from .l2m_chain import RigidChain, chain_eligible
from .l2m_chain_levels import RigidChainLevels
from .skeleton import Skeleton

AUTO_LEVELS_FROM = 24
AUTO_CHAIN_UNTIL = 8  # rigid-chain below this many characters, rigid-chain-levels from there


def _quat_outer_to_matrix() -> np.ndarray:
    """(12, 16) map from vec(q q^T) (q = x, y, z, w) to a 3x4 block [R | 0], R of unit q."""
    X, Y, Z, W = range(4)
    M = np.zeros((3, 4, 4, 4))
    for i in range(3):  # I * (x2 + y2 + z2 + w2)
        for q in range(4):
            M[i, i, q, q] += 1.0
    for i, k, a, b, c in (
        (0, 0, Y, Y, -2), (0, 0, Z, Z, -2), (1, 1, X, X, -2), (1, 1, Z, Z, -2),
        (2, 2, X, X, -2), (2, 2, Y, Y, -2), (0, 1, X, Y, 2), (0, 1, W, Z, -2),
        (0, 2, X, Z, 2), (0, 2, W, Y, 2), (1, 0, X, Y, 2), (1, 0, W, Z, 2),
        (1, 2, Y, Z, 2), (1, 2, W, X, -2), (2, 0, X, Z, 2), (2, 0, W, Y, -2),
        (2, 1, Y, Z, 2), (2, 1, W, X, 2),
    ):  # fmt: skip
        M[i, k, a, b] += c
    return M.reshape(12, 16)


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


QQ_TO_34 = _quat_outer_to_matrix()
QQ_TO_R9 = np.ascontiguousarray(QQ_TO_34.reshape(3, 4, 16)[:, :3].reshape(9, 16))
HAMILTON = _hamilton()
# the 10 distinct products q_a q_b (a <= b) and the (9, 10) map from them to R
_PAIR_A = np.array([0, 1, 2, 3, 0, 0, 0, 1, 1, 2], dtype=np.intp)
_PAIR_B = np.array([0, 1, 2, 3, 1, 2, 3, 2, 3, 3], dtype=np.intp)
_Q = QQ_TO_R9.reshape(9, 4, 4)
QQ10_TO_R9 = np.stack([_Q[:, a, b] + (_Q[:, b, a] if a != b else 0.0) for a, b in zip(_PAIR_A, _PAIR_B)], axis=1)
del _Q


def _doubling_steps(pflat: np.ndarray, depth: int) -> list[np.ndarray]:
    steps = []
    p = pflat
    reach = 1
    while reach <= depth:
        steps.append(p)
        p = p[p]
        reach *= 2
    return steps


class LocalToModelJob:
    """Preallocated local->model for ``n`` characters of one skeleton (see module doc)."""

    def __init__(self, skeleton: Skeleton, n: int, method: str = "auto", rigid: bool = False,
                 varying_rotations=None, varying_translations=None):
        """``varying_rotations`` / ``varying_translations`` (joint indices, both or neither):
        the only joints whose local values change between runs ("rigid-chain" needs them)."""
        known = varying_rotations is not None and varying_translations is not None
        if method == "auto":
            few = n < AUTO_LEVELS_FROM
            if rigid and known and chain_eligible(skeleton, varying_translations):
                method = "rigid-chain" if n < AUTO_CHAIN_UNTIL else "rigid-chain-levels"
            else:
                method = ("rigid" if few else "rigid-levels") if rigid else ("doubling" if few else "levels")
        if method not in ("doubling", "levels", "rigid", "rigid-levels", "rigid-chain", "rigid-chain-levels"):
            raise ValueError(f"unknown local->model method {method!r}")
        if method.startswith("rigid-chain") and not known:
            raise ValueError(f"the {method} method needs varying_rotations and varying_translations")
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
        depth = int(skeleton.depth.max(initial=0))
        # inputs, component-major: quaternions (4, X+1) with an identity sentinel, t, s
        self._q = np.zeros((4, X + 1))
        self._q[3] = 1.0
        self._t = np.zeros((3, X))
        self._s = np.ones((3, X))
        self.in_q = self._q[:, :X].reshape(4, n, J)
        self.in_t = self._t.reshape(3, n, J)
        self.in_s = self._s.reshape(3, n, J)
        self._qq = np.empty((4, 4, X + 1))
        self._qq16 = self._qq.reshape(16, X + 1)
        self.model_matrices = np.zeros((n, J, 4, 4))
        self.model_matrices[..., 3, 3] = 1.0
        self._out34 = self.model_matrices[..., :3, :].transpose(2, 3, 0, 1)  # (3, 4, n, J) view
        if method == "rigid-chain":
            self._chain = RigidChain(skeleton, n, varying_rotations, varying_translations, self.in_q, self.in_t,
                                     self.model_matrices, HAMILTON, QQ_TO_R9, _doubling_steps)
            return
        if method == "rigid-chain-levels":
            self._chain = RigidChainLevels(skeleton, n, varying_rotations, varying_translations, self.in_q,
                                           self.in_t, self.model_matrices, HAMILTON, QQ10_TO_R9, QQ_TO_R9,
                                           _doubling_steps)
            return
        if method == "rigid-levels":
            self._init_rigid_levels(skeleton, n)
            return
        if method == "rigid":
            self._steps = _doubling_steps(pflat, depth)
            self._pflat = pflat
            self._qa = np.zeros((4, X + 1))
            self._qb = np.zeros((4, X + 1))
            self._qa[3, sent] = self._qb[3, sent] = 1.0
            self._qg = np.empty((4, X + 1))
            self._qg_a = self._qg[:, None, :]
            self._R = np.empty((9, X + 1))
            self._R_out = self._R[:, :X].reshape(3, 3, n, J)
            self._Rg = np.empty((9, X + 1))
            self._Rg3 = self._Rg[:, :X].reshape(3, 3, X)
            self._tl_b = self._t[None]
            self._rt = np.empty((3, 3, X))
            self._u = np.empty((3, n, J))
            self._u3 = self._u.reshape(3, X)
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
            return
        self.local = np.zeros((3, 4, X + 1))
        self._a = np.zeros((3, 4, X + 1))
        self._b = np.zeros((3, 4, X + 1))
        for buf in (self.local, self._a, self._b):
            buf[0, 0, sent] = buf[1, 1, sent] = buf[2, 2, sent] = 1.0
        self._local12 = self.local.reshape(12, X + 1)
        self._local_t3 = self.local[:, 3, :X].reshape(3, n, J)
        self._local_r3 = self.local[:, :3, :X].reshape(3, 3, n, J)
        self._qq_a = self._q[:, None, :]
        self._qq_b = self._q[None, :, :]
        self.scaled = True
        if method == "doubling":
            self._steps = _doubling_steps(pflat, depth)
            self._gather = np.empty((3, 4, X + 1))
            self._prod = np.empty((3, 3, 4, X + 1))
            self._g3 = self._gather[:, :3, None, :]
        else:
            lv = []
            for level in skeleton.levels[1:]:
                idx = (base + level[None, :]).reshape(-1).astype(np.intp)
                k = idx.size
                lv.append((idx, pflat[idx], np.empty((3, 4, k)), np.empty((3, 4, k)), np.empty((3, 3, 4, k)),
                           np.empty((3, 4, k))))
            self._levels = lv

    def _init_rigid_levels(self, skeleton: Skeleton, n: int) -> None:
        J = self.J
        order = np.argsort(skeleton.depth, kind="stable").astype(np.intp)  # BFS position -> joint
        pos = np.empty(J, dtype=np.intp)
        pos[order] = np.arange(J)
        parents = skeleton.parents.astype(np.intp)
        par_bfs = np.where(parents[order] >= 0, pos[np.maximum(parents[order], 0)], -1)
        depth_bfs = skeleton.depth[order]
        bounds = [(int(np.searchsorted(depth_bfs, d)), int(np.searchsorted(depth_bfs, d, "right")))
                  for d in range(int(depth_bfs.max(initial=0)) + 1)]
        self._order, self._pos = order, pos
        self._ql = np.zeros((4, J, n))
        self._qm = np.zeros((4, J, n))
        self._tlb = np.zeros((3, J, n))
        r0 = bounds[0][1]  # roots are the first r0 positions
        self._r0 = r0
        widest = max((b - a for a, b in bounds[1:]), default=1)
        self._lv = []
        for a, b in bounds[1:]:
            nl = b - a
            self._lv.append((
                par_bfs[a:b].copy(),
                np.empty((4, nl, n)),
                np.empty((4, 4, nl, n)),
                self._ql[None, :, a:b],
                self._qm[:, a:b].reshape(4, nl * n),
            ))
        del widest
        self._qmf = self._qm.reshape(4, J * n)
        self._RJ = np.empty((9, J, n))
        self._RJf = self._RJ.reshape(9, J * n)
        self._RgJ = np.zeros((9, J, n))
        self._RgJ[[0, 4, 8], :r0] = 1.0  # roots: identity parent
        self._par_nonroot = par_bfs[r0:].copy()
        self._rtJ = np.empty((3, 3, J, n))
        self._uJ = np.empty((3, J, n))
        anc = np.zeros((J, J))
        for b in range(J):  # once, at construction (BFS positions)
            k = b
            while k >= 0:
                anc[b, k] = 1.0
                k = int(par_bfs[k])
        self._ancJ = anc
        self._tmJ = np.empty((3, J, n))
        self._q10a = np.empty((10, J * n))
        self._q10b = np.empty((10, J * n))

    def _run_rigid_levels(self) -> np.ndarray:
        ql, qm = self._ql, self._qm
        np.take(self.in_q.transpose(0, 2, 1), self._order, axis=1, out=ql, mode="clip")
        r0 = self._r0
        qm[:, :r0] = ql[:, :r0]
        mul, mm, H = np.multiply, np.matmul, HAMILTON
        for par, g, outer, ql_lv, qm_out in self._lv:
            qm.take(par, axis=1, out=g, mode="clip")
            mul(g[:, None], ql_lv, out=outer)
            mm(H, outer.reshape(16, -1), out=qm_out)
        # model rotation matrices from the 10 distinct products of each quaternion
        qmf, qa, qb = self._qmf, self._q10a, self._q10b
        qmf.take(_PAIR_A, axis=0, out=qa, mode="clip")
        qmf.take(_PAIR_B, axis=0, out=qb, mode="clip")
        qa *= qb
        mm(QQ10_TO_R9, qa, out=self._RJf)
        self._RJ.take(self._par_nonroot, axis=1, out=self._RgJ[:, r0:], mode="clip")
        np.take(self.in_t.transpose(0, 2, 1), self._order, axis=1, out=self._tlb, mode="clip")
        mul(self._RgJ.reshape(3, 3, self.J, self.n), self._tlb[None], out=self._rtJ)
        np.add.reduce(self._rtJ, axis=1, out=self._uJ)
        mm(self._ancJ, self._uJ, out=self._tmJ)
        out = self._out34  # back to skeleton order while writing
        out[:, :3][..., self._order] = self._RJ.reshape(3, 3, self.J, self.n).transpose(0, 1, 3, 2)
        out[:, 3][..., self._order] = self._tmJ.transpose(0, 2, 1)
        return self.model_matrices

    # -- inputs ------------------------------------------------------------------------
    def set_local_trs(self, t: np.ndarray, r: np.ndarray, s: np.ndarray | None = None) -> None:
        """Copy in local translations (n, J, 3), unit rotations (n, J, 4), scales (n, J, 3)."""
        self.in_t[...] = t.transpose(2, 0, 1)
        self.in_q[...] = r.transpose(2, 0, 1)
        if s is not None:
            if self.method.startswith("rigid") and not np.all(s == 1.0):
                raise ValueError("the rigid local->model job takes no scales")
            self.in_s[...] = s.transpose(2, 0, 1)

    def refresh_static(self) -> None:
        """For "rigid-chain": re-read the non-varying joints' local values (taken at the first run)."""
        if self.method.startswith("rigid-chain"):
            self._chain.refresh_static()

    # -- the job -----------------------------------------------------------------------
    def run(self, direct: bool = False, translations: np.ndarray | None = None) -> np.ndarray:
        """Model matrices of the current inputs; returns ``model_matrices`` (n, J, 4, 4).
        ``direct`` ("rigid-chain" only): the caller wrote the varying rotations into
        ``direct_q`` instead of ``in_q`` (see ``anim.l2m_chain``)."""
        if self.method == "rigid":
            return self._run_rigid()
        if self.method == "rigid-levels":
            return self._run_rigid_levels()
        if self.method.startswith("rigid-chain"):
            return self._chain.run(direct, translations)
        np.multiply(self._qq_a, self._qq_b, out=self._qq)
        np.matmul(QQ_TO_34, self._qq16, out=self._local12)
        self._local_r3 *= self.in_s[None]
        self._local_t3[...] = self.in_t
        if self.method == "doubling":
            src = self.local
            dst, other = self._a, self._b
            g, prod, g3 = self._gather, self._prod, self._g3
            if not self._steps:
                dst[...] = src
                src = dst
            for p in self._steps:
                src.take(p, axis=2, out=g, mode="clip")
                np.multiply(g3, src[None, :, :, :], out=prod)
                np.add.reduce(prod, axis=1, out=dst)
                dst[:, 3] += g[:, 3]
                src = dst
                dst, other = other, dst
            res = src
        else:
            res = self._a
            res[...] = self.local
            for idx, pidx, ap, al, prod, c in self._levels:
                res.take(pidx, axis=2, out=ap, mode="clip")
                res.take(idx, axis=2, out=al, mode="clip")
                np.multiply(ap[:, :3, None, :], al[None, :, :, :], out=prod)
                np.add.reduce(prod, axis=1, out=c)
                c[:, 3] += ap[:, 3]
                res[:, :, idx] = c
        self._out34[...] = res[:, :, : self.X].reshape(3, 4, self.n, self.J)
        return self.model_matrices

    def _run_rigid(self) -> np.ndarray:
        qq = self._qq
        g = self._qg
        src, dst, other = self._q, self._qa, self._qb  # the input stays intact
        for p in self._steps:
            src.take(p, axis=1, out=g, mode="clip")
            np.multiply(self._qg_a, src[None, :, :], out=qq)
            np.matmul(HAMILTON, self._qq16, out=dst)
            src = dst
            dst, other = other, dst
        # model rotation matrices, and each joint's parent's
        np.multiply(src[:, None, :], src[None, :, :], out=qq)
        np.matmul(QQ_TO_R9, self._qq16, out=self._R)
        self._R.take(self._pflat, axis=1, out=self._Rg, mode="clip")
        # u = R_parent t_local; t_model = ancestors @ u (one product for all characters)
        np.multiply(self._Rg3, self._tl_b, out=self._rt)
        np.add.reduce(self._rt, axis=1, out=self._u3)
        np.matmul(self._u2, self._ancT, out=self._tm2)
        out = self._out34
        out[:, :3] = self._R_out
        out[:, 3] = self._tm
        return self.model_matrices
