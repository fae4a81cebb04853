"""local->model when only some joints move: the "rigid-chain" schedule of ``LocalToModelJob``.

An animated character moves far fewer joints than it has (the cowboy: 24 of 50 rotations
and the hips' translation; its fingers hold the revolver in every clip). Given which local
rotations and translations may vary, the schedule splits the skeleton into

- the chain set C: every varying joint and its ancestors. Their model rotations are
  composed by pointer doubling on quaternions over C only (``ceil(log2(depth_C + 1))``
  steps, 3 for the cowboy's arms, whose deepest moving joint is the hand), and
- every other joint: a static subtree hanging below its nearest chain ancestor (its
  "anchor"), whose model transform is the anchor's times one constant relative transform,
  or a constant when no ancestor moves.

Given the chain joints' model rotation matrices, everything else is *linear* in them: the
static joints' rotations are R_anchor R_rel, and every model translation is a sum over the
path of R_model(parent(a)) t_local(a) with constant t_local (only roots' translations may
vary, and enter as plain terms). So after the doubling, the whole (n, J, 3, 4) output is one
matrix product: per character, the row ``[R9_C (3, 3 |C| + 3) | t_roots (3, T)]`` times one
constant (3 |C| + 3 + T, 4 J) map built once. That is about 15 numpy calls in all, against
20 for "rigid" over every joint: the schedule for one or a few characters (the map costs
~50k multiply-adds per character, so from a few dozen characters "rigid-levels" is faster).

The constant parts are read from the job's inputs at the first ``run`` (or at
``refresh_static``): joints outside ``varying_*`` must keep those local values, the same for
every character. Results equal the reference to rounding.
"""

from __future__ import annotations

import numpy as np

from ..mathx import transform
from .skeleton import Skeleton


def chain_eligible(skeleton: Skeleton, varying_translations) -> bool:
    """The schedule needs varying translations on roots only (others would be bilinear)."""
    vt = np.asarray(varying_translations, dtype=np.intp).reshape(-1)
    return bool(np.all(skeleton.parents[vt] < 0)) if vt.size else True


class RigidChain:
    """The "rigid-chain" schedule for ``n`` characters; see the module docstring."""

    def __init__(self, skeleton: Skeleton, n: int, varying_rotations, varying_translations, in_q, in_t,
                 model_matrices, hamilton, qq_to_r9, doubling_steps):
        J = skeleton.num_joints
        parents = skeleton.parents.astype(np.intp)
        vr = np.unique(np.asarray(varying_rotations, dtype=np.intp).reshape(-1))
        vt = np.unique(np.asarray(varying_translations, dtype=np.intp).reshape(-1))
        if vr.size and (vr.min() < 0 or vr.max() >= J) or vt.size and (vt.min() < 0 or vt.max() >= J):
            raise ValueError(f"varying joints out of range 0..{J - 1}")
        if not chain_eligible(skeleton, vt):
            raise ValueError("the rigid-chain schedule takes varying translations on root joints only")
        chain = np.zeros(J, dtype=bool)
        for j in np.concatenate((vr, vt)):  # once, at construction: the varying joints and their ancestors
            k = int(j)
            while k >= 0 and not chain[k]:
                chain[k] = True
                k = int(parents[k])
        C = np.nonzero(chain)[0].astype(np.intp)
        Cn = C.size
        C1 = Cn + 1  # + one identity sentinel per character (the parent of roots)
        cpos = np.full(J, -1, dtype=np.intp)
        cpos[C] = np.arange(Cn)
        self.skeleton, self.n, self.J = skeleton, n, J
        self.chain, self.cpos, self.Cn, self.C1 = C, cpos, Cn, C1
        self.roots_t = vt
        self._hamilton, self._qq_to_r9 = hamilton, qq_to_r9
        self.in_q, self.in_t, self.model_matrices = in_q, in_t, model_matrices
        # pointers over the flat (character, chain position) axis, roots -> own sentinel
        base = (np.arange(n, dtype=np.intp) * C1)[:, None]
        par_c = np.where(parents[C] >= 0, cpos[np.maximum(parents[C], 0)], Cn)
        p = np.concatenate((base + par_c[None, :], base + Cn), axis=1).reshape(-1)
        depth = int(skeleton.depth[C].max(initial=0)) if Cn else 0
        self._steps = doubling_steps(p, depth)
        X = n * C1
        self._qc = np.zeros((4, n, C1))
        self._qc[3, :, Cn] = 1.0
        self._qc_in = self._qc[:, :, :Cn]  # the chain joints' local rotations, gathered each run
        self._qflat = self._qc.reshape(4, X)
        self._qa = np.zeros((4, X))
        self._qb = np.zeros((4, X))
        self._g = np.empty((4, X))
        self._g_a = self._g[:, None, :]
        self._qq = np.empty((4, 4, X))
        self._qq16 = self._qq.reshape(16, X)
        self._qqT = self._qq.reshape(16, n, C1).transpose(1, 0, 2)[:, None]  # (n, 1, 16, C1)
        T = vt.size
        K = 3 * C1
        self.K, self.T = K, T
        self._A = np.zeros((n, 3, K + T))
        self._A_R = self._A[:, :, :K].reshape(n, 3, 3, C1)  # a view: per character R9 of the chain
        assert np.shares_memory(self._A_R, self._A)
        self._A_t = self._A[:, :, K:].transpose(1, 0, 2)  # (3, n, T) view: root translations
        self._r33 = qq_to_r9.reshape(3, 3, 16)
        self._out = np.empty((n, 3, 4 * J))
        self._out_view = self._out.reshape(n, 3, J, 4).transpose(0, 2, 1, 3)
        self._dst34 = model_matrices[:, :, :3, :]
        self._big: np.ndarray | None = None

    # -- the constant map ----------------------------------------------------------------
    def refresh_static(self) -> None:
        """Rebuild the constant map from the inputs' current non-varying local values."""
        sk, J, n = self.skeleton, self.J, self.n
        parents = sk.parents
        t_all = self.in_t.transpose(1, 2, 0)  # (n, J, 3)
        q_all = self.in_q.transpose(1, 2, 0)
        static = np.ones(J, dtype=bool)
        static[self.chain] = False
        fixed_t = np.ones(J, dtype=bool)
        fixed_t[self.roots_t] = False
        if n > 1 and not (
            np.array_equal(np.broadcast_to(t_all[:1, fixed_t], t_all[:, fixed_t].shape), t_all[:, fixed_t])
            and np.array_equal(np.broadcast_to(q_all[:1, static], q_all[:, static].shape), q_all[:, static])
        ):
            raise ValueError("rigid-chain: the non-varying local values differ between characters")
        t0, q0 = t_all[0], q_all[0]
        local = transform.compose_trs(t0, q0, np.ones((J, 3)))  # (J, 4, 4), once
        C1, K, Cn = self.C1, self.K, self.Cn
        big = np.zeros((K + self.T, 4 * J))
        sent = Cn
        rt_index = {int(j): r for r, j in enumerate(self.roots_t)}
        cpos = self.cpos

        def row(k, c):  # the row of R9[i, k, chain position c] (c == Cn: the identity sentinel)
            return k * C1 + c

        for lv in sk.levels:  # once, at construction; parents first
            for j in lv:
                j = int(j)
                p = int(parents[j])
                col_t = 4 * j + 3
                if cpos[j] >= 0:
                    c = int(cpos[j])
                    for k in range(3):
                        big[row(k, c), 4 * j + k] = 1.0
                    if p >= 0:  # t_model(j) = t_model(p) + R_model(p) t_local(j)
                        big[:, col_t] = big[:, 4 * p + 3]
                        for k in range(3):
                            big[row(k, int(cpos[p])), col_t] += t0[j, k]
                    elif j in rt_index:
                        big[K + rt_index[j], col_t] = 1.0
                    else:
                        for k in range(3):
                            big[row(k, sent), col_t] = t0[j, k]
                else:
                    # static: anchor = nearest chain ancestor; rel = constant locals below it
                    rel = local[j].copy()
                    a = p
                    while a >= 0 and cpos[a] < 0:
                        rel = local[a] @ rel
                        a = int(parents[a])
                    if a < 0:  # nothing above moves: a constant model matrix
                        for i in range(3):
                            big[row(i, sent), 4 * j : 4 * j + 4] = rel[i]
                    else:
                        c = int(cpos[a])
                        for m in range(3):
                            big[row(m, c), 4 * j : 4 * j + 3] = rel[m, :3]
                        big[:, col_t] = big[:, 4 * a + 3]
                        for m in range(3):
                            big[row(m, c), col_t] += rel[m, 3]
        self._big = big

    # -- the run -------------------------------------------------------------------------
    def run(self) -> np.ndarray:
        if self._big is None:
            self.refresh_static()
        np.take(self.in_q, self.chain, axis=2, out=self._qc_in, mode="clip")
        src, dst, other = self._qflat, self._qa, self._qb
        g, qq, H = self._g, self._qq, self._hamilton
        mul, dot = np.multiply, np.dot
        for p in self._steps:
            src.take(p, axis=1, out=g, mode="clip")
            mul(self._g_a, src[None], out=qq)
            dot(H, self._qq16, out=dst)
            src = dst
            dst, other = other, dst
        mul(src[:, None], src[None], out=qq)
        np.matmul(self._r33, self._qqT, out=self._A_R)
        if self.T:
            np.take(self.in_t, self.roots_t, axis=2, out=self._A_t, mode="clip")
        if self.n == 1:
            dot(self._A[0], self._big, out=self._out[0])
        else:
            np.matmul(self._A, self._big, out=self._out)
        self._dst34[...] = self._out_view
        return self.model_matrices
