"""local->model for many characters when only some joints move: ``"rigid-chain-levels"``.

The same split as ``anim.l2m_chain`` ("rigid-chain"): the chain set C (the varying joints
and their ancestors) is composed on quaternions, and everything else (static subtrees and
every model translation) is linear in the chain's model rotation matrices, one constant map
built at the first run. What changes is the layout, chosen for tens to thousands of
characters rather than one:

1. the chain's rotations are composed level by level (parents first, chain joints in
   breadth-first order, characters innermost: each level is one contiguous block, three
   numpy calls: a gather of the parents, one outer product, one (4, 16) product). The
   cowboy's chain has 7 levels below the hips; the fingers (static) cost nothing here;
2. its rotation matrices from the 10 distinct products of each quaternion, one (9, 10)
   product, copied once into rows ``(character, i)`` of a ``(3 n, 3 |C1|)`` matrix A
   (|C1|: the chain, one identity column for constant terms, one per varying root
   translation);
3. one BLAS product ``A @ map`` gives every joint's 3x4 block, rows (character, i),
   columns (joint, column): at ~30 GFLOP/s a dense product is cheaper here than the
   sparse elementwise equivalent (an elementwise call costs ~1 ns an element);
4. one gather of 4-wide rows (with a constant ``[0, 0, 0, 1]`` row) writes
   ``model_matrices`` (n, J, 4, 4) in order (as in "rigid-chain").

Results equal the reference to rounding (the same products, associated differently).
"""

from __future__ import annotations

import numpy as np

from .l2m_chain import RigidChain


class RigidChainLevels(RigidChain):
    """The "rigid-chain-levels" schedule for ``n`` characters; see the module docstring."""

    _DOUBLING = False

    def __init__(self, skeleton, n, varying_rotations, varying_translations, in_q, in_t, model_matrices,
                 hamilton, qq10_to_r9, qq_to_r9, doubling_steps):
        super().__init__(skeleton, n, varying_rotations, varying_translations, in_q, in_t, model_matrices,
                         hamilton, qq_to_r9, doubling_steps)
        J, Cn, C1, T = self.J, self.Cn, self.C1, self.T
        C = self.chain
        parents = skeleton.parents.astype(np.intp)
        depth = skeleton.depth[C]
        bfs = np.argsort(depth, kind="stable").astype(np.intp)  # BFS position -> chain position
        joints = C[bfs]  # BFS position -> joint
        pos = np.full(J, -1, dtype=np.intp)
        pos[joints] = np.arange(Cn)
        par = np.where(parents[joints] >= 0, pos[np.maximum(parents[joints], 0)], -1)
        d = depth[bfs]
        self._bfs_c = bfs  # chain position of each BFS position
        self._joints = joints
        self._r0 = int(np.searchsorted(d, d[0], "right")) if Cn else 0  # the chain's roots lead
        if Cn and np.any(par[self._r0:] < 0):
            raise ValueError("rigid-chain-levels: a chain root below the first level")
        self._ql = np.zeros((4, Cn, n))
        self._qm = np.zeros((4, Cn, n))
        self._lv = []
        dmax = int(d.max(initial=0)) if Cn else 0
        bounds = [(int(np.searchsorted(d, lvl)), int(np.searchsorted(d, lvl, "right")))
                  for lvl in range(int(d[0]) + 1 if Cn else 1, dmax + 1)]
        bounds = [(a, b) for a, b in bounds if b > a]
        widest = max((b - a for a, b in bounds), default=0)
        g_buf, o_buf = np.empty(4 * widest * n), np.empty(16 * widest * n)  # shared: stay in cache
        for a, b in bounds:
            nl = b - a
            self._lv.append((par[a:b].copy(), g_buf[: 4 * nl * n].reshape(4, nl, n),
                             o_buf[: 16 * nl * n].reshape(4, 4, nl, n),
                             self._ql[None, :, a:b], self._qm[:, a:b].reshape(4, nl * n)))
        self._qmf = self._qm.reshape(4, Cn * n)
        self._qa = np.empty((10, Cn * n))
        self._r10 = qq10_to_r9
        # the blocks' operands are gathered from one flat source: the chain's rotation
        # matrices R9b (9, Cn n), this frame's root translations (n, 3, T), a 1 and a 0
        n9 = 9 * Cn * n
        self._src_flat = np.zeros(n9 + 3 * n * T + 2)
        self._src_flat[-2] = 1.0
        self._R9b = self._src_flat[:n9].reshape(9, Cn * n)
        self._src_t = self._src_flat[n9 : n9 + 3 * n * T].reshape(n, 3, T)
        self._R9b_v = self._R9b.reshape(3, 3, Cn, n).transpose(3, 0, 1, 2)  # (n, 3, 3, Cn) view
        # A: rows (character, i), columns (k, c) for c in BFS order, then the sentinel (the
        # identity: constant terms) and one column per varying root translation
        self._A4 = np.zeros((n, 3, 3, C1))
        self._A4[:, [0, 1, 2], [0, 1, 2], Cn] = 1.0
        self._A_chain = self._A4[..., :Cn]
        self._A2 = self._A4.reshape(3 * n, 3 * C1)
        self._A_t = self._A4[:, :, 0, Cn + 1:]  # (n, 3, T) view
        self._in_t_roots = self.roots_t
        self._prod = self._out.reshape(3 * n, 4 * J)  # the product's rows of 4 (see RigidChain)
        self._big_b: np.ndarray | None = None
        del T

    def refresh_static(self) -> None:
        super().refresh_static()
        C1, Cn = self.C1, self.Cn
        order = np.arange(C1, dtype=np.intp)
        order[:Cn] = self._bfs_c  # column (k, BFS position b) <- the map's row (k, chain position)
        rows = (np.arange(3)[:, None] * C1 + order[None, :]).reshape(-1)
        self._big_b = np.ascontiguousarray(self._big[rows])
        self._split_map()

    def _split_map(self) -> None:
        """Split the constant map into blocks: the map is about 6 % non-zero (a hand's joints
        depend on the rows of the hand's ancestors only), so the dense product wastes most of
        its multiply-adds. Joints are grouped by limb (bottom-up along the chain: a joint's
        group is merged into its chain parent's when the merged block costs less than the two
        blocks and one more pair of calls), and each group is one product of the columns of A
        it needs (one gather) with its own dense block. Joints whose map has only constant
        terms (no moving ancestor) are constant rows. Results are the same sums of the same
        non-zero terms (the dropped terms are exact zeros)."""
        big = self._big_b
        n, J, C1, Cn = self.n, self.J, self.C1, self.Cn
        sent = {k * C1 + Cn for k in range(3)}
        nz = [np.nonzero(np.any(big[:, 4 * j : 4 * j + 4] != 0.0, axis=1))[0] for j in range(J)]
        const = [j for j in range(J) if set(nz[j].tolist()) <= sent]
        parents = self.skeleton.parents
        cpos = self.cpos
        # each moving joint's group starts at its nearest chain joint (itself or its anchor)
        key = {}
        for j in range(J):
            a = j
            while a >= 0 and cpos[a] < 0:
                a = int(parents[a])
            if a < 0 and j not in const:  # no moving ancestor: constant terms only
                const.append(j)
            if j in const:
                continue
            key[j] = a
        groups: dict[int, list[int]] = {}
        for j, a in key.items():
            groups.setdefault(a, []).append(j)
        call = 72000.0 / (3 * n)  # two calls (~3 us) in multiply-adds per output row

        def cost(js):
            k = np.unique(np.concatenate([nz[j] for j in js]))
            return k.size * 4 * len(js)

        depth = self.skeleton.depth
        for a in sorted(groups, key=lambda c: -int(depth[c])):  # deepest chain joints first
            p = int(parents[a])
            while p >= 0 and p not in groups:
                p = int(parents[p])
            if p < 0 or a not in groups:
                continue
            ga, gp = groups[a], groups[p]
            if cost(ga + gp) <= cost(ga) + cost(gp) + call:
                groups[p] = gp + ga
                del groups[a]
        blocks = [sorted(js) for js in groups.values()]
        n_rows = sum(3 * n * len(js) for js in blocks) + 3 * len(const) + 1
        rows_buf = np.zeros((n_rows, 4))
        rows_buf[-1, 3] = 1.0
        src = np.empty((n, J, 4), dtype=np.intp)
        src[:, :, 3] = n_rows - 1
        self._blocks = []
        off = 0
        for js in blocks:
            Jg = len(js)
            kk = np.unique(np.concatenate([nz[j] for j in js])).astype(np.intp)
            cols = (4 * np.asarray(js)[:, None] + np.arange(4)[None, :]).reshape(-1)
            bg = np.ascontiguousarray(big[np.ix_(kk, cols)])
            out = rows_buf[off : off + 3 * n * Jg].reshape(3 * n, 4 * Jg)
            Ag = np.empty((3 * n, kk.size))
            self._blocks.append((self._operand_index(kk), Ag.reshape(-1), Ag, bg, out))
            u = np.arange(Jg)
            src[:, js, :3] = (off + (np.arange(n)[:, None, None] * 3 + np.arange(3)[None, None, :]) * Jg
                              + u[None, :, None])
            off += 3 * n * Jg
        for ci, j in enumerate(const):
            for i in range(3):
                rows_buf[off + 3 * ci + i] = big[i * C1 + Cn, 4 * j : 4 * j + 4]
            src[:, j, :3] = off + 3 * ci + np.arange(3)
        self._rows_b = rows_buf
        self._src_b = src.reshape(-1)

    def _operand_index(self, kk: np.ndarray) -> np.ndarray:
        """Flat indices into ``_src_flat`` of a block's operand (3 n, |kk|): row (character,
        i), column kk[u] = (k, c) of the map's rows (c: BFS chain position, the sentinel, or
        a root translation's zero column)."""
        n, C1, Cn, T = self.n, self.C1, self.Cn, self.T
        n9 = 9 * Cn * n
        one, zero = self._src_flat.size - 2, self._src_flat.size - 1
        idx = np.empty((n, 3, kk.size), dtype=np.intp)
        ch = np.arange(n)
        for u, col in enumerate(kk):
            k, c = divmod(int(col), C1)
            for i in range(3):
                if c < Cn:
                    idx[:, i, u] = ((i * 3 + k) * Cn + c) * n + ch
                elif c == Cn:
                    idx[:, i, u] = one if i == k else zero
                elif k == 0:
                    idx[:, i, u] = n9 + (ch * 3 + i) * T + (c - Cn - 1)
                else:
                    idx[:, i, u] = zero
        return idx.reshape(-1)

    def run(self, direct: bool = False, translations: np.ndarray | None = None) -> np.ndarray:
        """Model matrices from ``in_q`` / ``in_t``; ``direct`` is ignored (inputs are read
        from ``in_q``); ``translations`` (n, 3, T), if given, are this frame's varying root
        translations."""
        if self._big_b is None:
            self.refresh_static()
        ql, qm = self._ql, self._qm
        np.take(self.in_q.transpose(0, 2, 1), self._joints, axis=1, out=ql, mode="clip")
        r0 = self._r0
        qm[:, :r0] = ql[:, :r0]
        mul, mm = np.multiply, np.matmul
        H = self._h16[:4]
        for par, g, outer, ql_lv, qm_out in self._lv:
            qm.take(par, axis=1, out=g, mode="clip")
            mul(g[:, None], ql_lv, out=outer)
            mm(H, outer.reshape(16, -1), out=qm_out)
        # the 10 products q_a q_b (a <= b, the order of local_to_model's _PAIR_A/_PAIR_B and
        # of QQ10_TO_R9), four multiplies straight into one buffer
        q, qa = self._qmf, self._qa
        mul(q, q, out=qa[0:4])
        mul(q[0], q[1:4], out=qa[4:7])
        mul(q[1], q[2:4], out=qa[7:9])
        mul(q[2], q[3], out=qa[9])
        mm(self._r10, qa, out=self._R9b)
        if self.T:
            if translations is None:
                translations = self.in_t[:, :, self._in_t_roots].transpose(1, 0, 2)
            self._src_t[...] = translations
        src, dot = self._src_flat, np.dot
        for idx, Ag_flat, Ag, bg, out in self._blocks:
            src.take(idx, out=Ag_flat, mode="clip")
            dot(Ag, bg, out=out)
        self._rows_b.take(self._src_b, axis=0, out=self._mm_rows, mode="clip")  # into model_matrices, in order
        return self.model_matrices
