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

_PAIR_A = np.array([0, 1, 2, 3, 0, 0, 0, 1, 1, 2], dtype=np.intp)  # the 10 products q_a q_b, a <= b
_PAIR_B = np.array([0, 1, 2, 3, 1, 2, 3, 2, 3, 3], dtype=np.intp)


def chain_eligible(skeleton: Skeleton, varying_translations) -> bool:
    """The schedule needs varying translations on roots only (others would be bilinear)."""
    vt = np.asarray(varying_translations, dtype=np.intp).reshape(-1)
    return bool(np.all(skeleton.parents[vt] < 0)) if vt.size else True


class RigidChain:
    """The "rigid-chain" schedule for ``n`` characters; see the module docstring."""

    _DOUBLING = True  # build the doubling schedule's buffers (a subclass composing otherwise: False)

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
        # chain order: the varying rotations first (so a caller can write them in place:
        # ``direct_q``), then the other chain joints (constant local rotations)
        rest = np.nonzero(chain)[0].astype(np.intp)
        C = np.concatenate((vr, rest[~np.isin(rest, vr)])).astype(np.intp)
        Cn = C.size
        T = vt.size
        # + per character one identity sentinel (the parent of roots) and one zero column per
        # varying root translation (its R9 column is 0; the root's translation is put there)
        C1 = Cn + 1 + T
        cpos = np.full(J, -1, dtype=np.intp)
        cpos[C] = np.arange(Cn)
        self.skeleton, self.n, self.J = skeleton, n, J
        self.chain, self.cpos, self.Cn, self.C1 = C, cpos, Cn, C1
        self.varying_rotations = vr
        self.roots_t = vt
        self.in_q, self.in_t, self.model_matrices = in_q, in_t, model_matrices
        # pointers over the flat (character, chain position) axis, roots -> own sentinel
        base = (np.arange(n, dtype=np.intp) * C1)[:, None]
        par_c = np.where(parents[C] >= 0, cpos[np.maximum(parents[C], 0)], Cn)
        par_c = np.concatenate((par_c, Cn + np.arange(1 + T)))  # sentinel and zero columns: themselves
        p = (base + par_c[None, :]).reshape(-1)
        depth = int(skeleton.depth[C].max(initial=0)) if Cn else 0
        X = n * C1
        self.X = X
        R = vr.size
        # the input buffer: the varying rotations first, per character component-major
        # (n, 4, R), so that a caller writes them with one contiguous call (``direct_q``);
        # then the constant chain rotations, sentinels and zero columns (4, n, C1 - R).
        pos_in = np.empty((4, n, C1), dtype=np.intp)
        pos_in[:, :, :R] = (np.arange(n)[None, :, None] * 4 * R + np.arange(4)[:, None, None] * R
                            + np.arange(R)[None, None, :])
        pos_in[:, :, R:] = 4 * n * R + np.arange(4 * n * (C1 - R)).reshape(4, n, C1 - R)
        pos_in = pos_in.reshape(4, X)
        pos_cm = np.arange(4 * X, dtype=np.intp).reshape(4, X)
        self._qin = np.zeros(4 * X)
        self._qin[pos_in[3].reshape(n, C1)[:, Cn]] = 1.0  # sentinels: identity
        self.direct_q = self._qin[: 4 * n * R].reshape(n, 4, R)  # (n, 4, R) in varying_rotations' order
        self._qin_const = pos_in.reshape(4, n, C1)[:, :, R:Cn]  # where the constant chain rotations go
        # Each doubling step as flat gathers and one product (no broadcasting: numpy's fast
        # paths): vec(q[:, p] q^T)[(a, b), x] = q[a, p(x)] * q[b, x] times a (16, 16) map that
        # writes the Hamilton product four times over, so that the output already is the
        # "q[b, x] for every a" operand of the next step.
        self._h16 = np.ascontiguousarray(np.tile(hamilton, (4, 1)))
        self._direct_t = self.direct_q.transpose(1, 0, 2)  # (4, n, R) view, for gathering from in_q
        self._r16 = qq_to_r9
        if self._DOUBLING:
            steps = doubling_steps(p, depth)
            self._ib_in = np.ascontiguousarray(np.broadcast_to(pos_in[None, :, :], (4, 4, X)).reshape(-1))
            self._steps = []
            for k, ps in enumerate(steps):
                pos = pos_in if k == 0 else pos_cm
                self._steps.append(np.ascontiguousarray(np.broadcast_to(pos[:, None, ps], (4, 4, X)).reshape(-1)))
            pos = pos_in if not steps else pos_cm
            self._fin = np.ascontiguousarray(np.broadcast_to(pos[:, None, :], (4, 4, X)).reshape(-1))
            self._q16a = np.zeros(32 * X)
            self._q16b = np.zeros(32 * X)
            self._ga = np.empty(16 * X)
            self._gb = np.empty(16 * X)
            # fewer calls: the first step gathers both of its operands in one take, and the
            # last step's product also writes the final outer product's other operand
            # (q[a, x] for every b: each Hamilton row repeated four times), so the final
            # gather goes; the same products and sums
            if steps:
                self._first = np.concatenate((self._steps[0], self._ib_in))
                self._gab = np.empty(32 * X)
                h_last = np.ascontiguousarray(np.vstack((self._h16, np.repeat(hamilton, 4, axis=0))))
                hs = [self._h16] * (len(steps) - 1) + [h_last]
                ga16 = self._ga.reshape(16, X)
                bufs = (self._q16a, self._q16b)
                plan = []
                for k, h in enumerate(hs):  # (source, gather, operand, product map, output), views made once
                    prev = bufs[(k + 1) % 2]
                    out = bufs[k % 2][: h.shape[0] * X].reshape(-1, X)
                    plan.append((prev, self._steps[k], prev[: 16 * X], h, out))
                last = bufs[(len(hs) - 1) % 2]
                self._plan = (self._gab[: 16 * X], self._gab[16 * X :], ga16, plan, last[16 * X :], last[: 16 * X])
            self._R9 = np.empty((9, X))
        K = 3 * C1
        self.K, self.T = K, T
        # root translations go to R9[(i, 0), zero column]: flat indices (n, 3, T) and sources
        zc = (np.arange(n)[:, None, None] * C1 + Cn + 1 + np.arange(T)[None, None, :])
        self._t_dst = (np.arange(3)[None, :, None] * 3 * X + zc).reshape(-1)
        self._t_src = in_t.transpose(1, 0, 2)[:, :, vt] if T else None
        self._t_src_idx = (np.arange(3)[None, :, None] * (n * J) + np.arange(n)[:, None, None] * J
                           + vt[None, None, :]).reshape(-1)
        self._t_all = in_t.reshape(-1)
        if self._DOUBLING:
            self._A = np.zeros((n, 3, K))
            self._A_R = self._A.reshape(n, 3, 3, C1)
            self._R9_nc = self._R9.reshape(3, 3, n, C1).transpose(2, 0, 1, 3)  # (n, 3, 3, C1) view
            self._R9_flat3 = self._R9.reshape(3, K) if n == 1 else None
        # the product's rows of 4 (plus one constant [0, 0, 0, 1] row), gathered into
        # ``model_matrices`` in its order: a take of 32-byte rows, several times faster
        # than a strided transposing assignment
        self._rows = np.zeros((n * 3 * J + 1, 4))
        self._rows[-1, 3] = 1.0
        self._out = self._rows[:-1].reshape(n, 3, 4 * J)
        self._out0 = self._out[0]
        if self._DOUBLING:
            self._R9_flat = self._R9.reshape(-1)
        src = np.empty((n, J, 4), dtype=np.intp)
        src[:, :, :3] = (np.arange(n)[:, None, None] * 3 * J + np.arange(3)[None, None, :] * J
                         + np.arange(J)[None, :, None])
        src[:, :, 3] = n * 3 * J
        self._src = src.reshape(-1)
        self._mm_rows = model_matrices.reshape(n * J * 4, 4)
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
        R = self.varying_rotations.size
        self._qin[self._qin_const] = self.in_q[:, :, self.chain[R:]]  # constant chain rotations
        local = transform.compose_trs(t0, q0, np.ones((J, 3)))  # (J, 4, 4), once
        C1, K, Cn = self.C1, self.K, self.Cn
        big = np.zeros((K, 4 * J))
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
                    elif j in rt_index:  # R9[(i, 0), zero column] holds the root's translation
                        big[row(0, Cn + 1 + rt_index[j]), col_t] = 1.0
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
    def run(self, direct: bool = False, translations: np.ndarray | None = None) -> np.ndarray:
        """Model matrices from ``in_q`` / ``in_t``; ``direct``: the caller wrote this frame's
        varying rotations into ``direct_q`` itself; ``translations`` (n, 3, T), if given, are
        this frame's varying root translations (otherwise read from ``in_t``)."""
        if self._big is None:
            self.refresh_static()
            direct = False
        if not direct:
            np.take(self.in_q, self.varying_rotations, axis=2, out=self._direct_t, mode="clip")
        src = self._qin
        ga, X = self._ga, self.X
        mul, dot = np.multiply, np.dot
        if self._steps:
            g0, g1, ga16, plan, fa, fb = self._plan
            src.take(self._first, out=self._gab, mode="clip")
            mul(g0, g1, out=ga)
            first = True
            for prev, idx, operand, h, out in plan:
                if first:
                    first = False
                else:
                    prev.take(idx, out=ga, mode="clip")
                    mul(ga, operand, out=ga)
                dot(h, ga16, out=out)
            mul(fa, fb, out=ga)
            dot(self._r16, ga16, out=self._R9)
            return self._finish(translations)
        tiled = self._gb
        src.take(self._ib_in, out=tiled, mode="clip")
        dst, other = self._q16a, self._q16b
        for ia in self._steps:
            src.take(ia, out=ga, mode="clip")
            mul(ga, tiled, out=ga)
            dot(self._h16, ga.reshape(16, X), out=dst.reshape(16, X))
            src = tiled = dst
            dst, other = other, dst
        src.take(self._fin, out=ga, mode="clip")
        mul(ga, tiled, out=ga)
        dot(self._r16, ga.reshape(16, X), out=self._R9)
        return self._finish(translations)

    def _finish(self, translations) -> np.ndarray:
        """The chain's rotation matrices (``_R9``) -> every joint's model matrix."""
        dot = np.dot
        if self.T:
            self._R9_flat.put(self._t_dst, self._t_all.take(self._t_src_idx) if translations is None else translations)
        if self.n == 1:  # one row of the chain's R9 times the constant map: a single product
            dot(self._R9_flat3, self._big, out=self._out0)
        else:
            self._A_R[...] = self._R9_nc
            dot(self._A.reshape(3 * self.n, self.K), self._big, out=self._out.reshape(3 * self.n, 4 * self.J))
        self._rows.take(self._src, axis=0, out=self._mm_rows, mode="clip")
        return self.model_matrices
