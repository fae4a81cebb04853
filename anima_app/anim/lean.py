"""The animator's frame for a few characters: control in Python floats, one fused sampling pass.

For one or a few characters a numpy call costs far more than the arithmetic it does (about
1.5-3 µs each here, however small the array), and the general frame of ``AnimatorGroup``
makes some 200 of them. ``LeanFrame`` runs the same frame with about 35:

1. blend-tree weights and playback rates, layer-weight targets, the advance of normalised
   times and cross-fades, the state machine and the sampling plan are a few dozen float
   operations per character: plain Python on lists (``Blend1D.scalar_weights``,
   ``Blend2DDirectional.scalar_evaluator``), read from the group's arrays once per frame;
2. sampling, per-sample normalisation, masks and the per-character sum are one gather, one
   batched product and a handful of elementwise calls over all samples (the mask is a
   per-column factor gathered per sample: the override blend is linear in the samples);
3. the pose is written and local->model runs as in the general frame (the group's job,
   "rigid-chain" for few characters: see ``anim.l2m_chain``).

It computes the same quantities in the same order as the general frame (the tests compare
both to 1e-9 over random parameter scripts). The group's arrays stay the state of record:
``tau`` and ``fade`` are written back every frame; the Python mirror of the rest is
reloaded whenever the general code changed them (transitions, reset, layer-weight ramps).
A frame the lean path does not cover (an interrupted cross-fade's frozen snapshot is being
faded out) runs the general code.
"""

from __future__ import annotations

from math import floor, hypot

import numpy as np

BLOCK_DIAG_UNTIL = 12  # samples: up to here one (M, 4M) block-diagonal product samples them all


class LeanFrame:
    """Per-group tables and the Python mirror of its playback state (see module doc)."""

    def __init__(self, g):
        from .animator import SPEED_EPS

        self.g = g
        self.eps = SPEED_EPS
        N, S, S1, W, L = g.n, g.S, g.S1, g.W, g.L
        self.N, self.S, self.S1, self.W, self.L = N, S, S1, W, L
        self.trees = []
        for s in g._trees:
            b = g._tree_bufs[s.index]
            tab = b["tab"].tolist()  # rows: cycle length [, nominal velocity x, z]
            nt = len(tab[0])
            tab3 = [tuple(row) + (0.0,) * (3 - nt) for row in tab]
            ev = s.blend.scalar_weights() if s.kind == "blend1d" else s.blend.scalar_evaluator()
            cols = [int(c) for c in s.param_cols]
            self.trees.append((
                s.index, s.kind == "blend1d", ev, cols[0], cols[-1], s.match, tab3, nt,
                float(s.min_rate), float(s.max_rate), float(s.speed), s.speed_col,
            ))
        self.speed_states = [(s.index, s.speed_col, float(s.const_v)) for s in g._speed_states]
        self.loop = g._loop_state.tolist()
        info = g._leaf_info.reshape(N, S1, W, 2)[0]
        n_leaves = [len(st.clips) for st in g.states_info] + [0]  # the "none" state has none
        self.leaf = [[(float(a), float(b)) for a, b in info[s][: n_leaves[s]]] for s in range(S1)]
        self.lw_col = g._lw_col.tolist()
        self.lw_const = g._lw_const.tolist()
        self.lw_clip = g._lw_clip
        self.mirror = None
        self._R4 = g._R4
        R = g._R
        # (4R, 4R) 0/1 map: squared rotation components -> each joint's squared norm, repeated
        # over its 4 component columns (component-major x(R) y(R) z(R) w(R))
        jj = np.tile(np.arange(R), 4)
        esum = np.zeros((4 * R + 1, 4 * R))
        esum[: 4 * R] = jj[:, None] == jj[None, :]
        esum[4 * R] = 1e-300  # times the constant 1 column of the squares: |q|^2 + 1e-300, never 0
        self._esum = esum
        # block-diagonal power matrices (M, 4M) for up to BLOCK_DIAG_UNTIL samples
        # and, in the same buffer, the M sample weights: one put writes both
        self._P, self._Pflat, self._Pidx, self._Pw = {}, {}, {}, {}
        for M in range(1, BLOCK_DIAG_UNTIL + 1):
            buf = np.zeros(4 * M * M + M)
            self._P[M], self._Pflat[M], self._Pw[M] = buf[: 4 * M * M].reshape(M, 4 * M), buf, buf[4 * M * M :]
            diag = (np.arange(M)[:, None] * (4 * M) + 4 * np.arange(M)[:, None] + np.arange(4)).reshape(-1)
            self._Pidx[M] = np.concatenate((diag, 4 * M * M + np.arange(M)))
        self._sqb = np.ones((N, self._R4 + 1))
        # one character: samples laid out columns-first (bank column, sample), see _solo_blend
        self._solo = N == 1
        if self._solo:
            C = g.bank.n_cols
            self._FT = np.empty((C, L))  # the mask factors per (bank column, layer)
            self._solo_bufs: dict[int, tuple] = {}
            # (4, 5) map: four squared components (and a constant 1 row) -> the joint's squared
            # norm + 1e-300, repeated over the 4 component rows (no broadcasting call)
            self._sum4 = np.ones((4, 5))
            self._sum4[:, 4] = 1e-300
        self._F_seen = None
        self._n4b = np.empty((N, self._R4))
        self._cap = 0
        self._grow(max(8, N * L * 2 * W))
        self._tau_flat = g.tau.reshape(-1)
        self._fade_flat = g.fade.reshape(-1)
        # "rigid-chain" local->model: normalised rotations go straight into its input
        job = g._l2m
        self._direct = None
        if job.method == "rigid-chain" and np.array_equal(job._chain.varying_rotations, g._rot_j):
            J = g.J
            self._direct = job._chain.direct_q.reshape(N, 4 * R)  # (N, 4R) view
            self._chain_run = job._chain.run
            X1 = job._q.shape[1]
            self._q_flat = job._q.reshape(-1)
            self._q_idx = (np.arange(4)[None, :, None] * X1 + np.arange(N)[:, None, None] * J
                           + g._rot_j[None, None, :]).reshape(-1)
            T = g._trans_joints.size
            self._t_flat = job._t.reshape(-1)
            self._t_cols = g._t_cols
            self._t_idx = (np.arange(3)[None, :, None] * (N * J) + np.arange(N)[:, None, None] * J
                           + g._trans_joints[None, None, :]).reshape(-1) if T else None

    def invalidate(self) -> None:
        self.mirror = None

    def _load(self) -> dict:
        """The Python mirror of the group's playback state, flat lists (index (n * L + l) * 2 + slot)."""
        g = self.g
        base = (np.arange(self.N) * self.S1)[:, None, None]
        m = {
            "states": (g.states - base).ravel().tolist(),
            "tau": g.tau.ravel().tolist(),
            "fade": g.fade.ravel().tolist(),
            "fade_rate": g.fade_rate.ravel().tolist(),
            "inter": g.interruptible.ravel().tolist(),
            "snap": g.snap_active.ravel().tolist(),
            "ramp": g.ramp.ravel().tolist(),
            "lw": g.layer_weights.ravel().tolist(),
            "W": g.W_table.tolist(),
            "v": g.v_table.tolist(),
            "n_fading": g._n_fading,
        }
        self.mirror = m
        if self._solo:
            self._refresh_FT()
        return m

    def _refresh_FT(self) -> None:
        """The group's mask factors (N * L, n_cols) transposed for the single-character blend
        (after a change of the layer weights)."""
        self._FT[...] = self.g._F_flat.T

    def _flush_tables(self, m) -> None:
        """Write this frame's tree weights into the group's W_table (the general code reads it)."""
        g = self.g
        for n in range(self.N):
            for t in self.trees:
                w = m["W"][n][t[0]]
                g.W_table[n, t[0], : len(w)] = w

    # ------------------------------------------------------------------ the frame
    def update(self, dt: float) -> bool:
        """Run one frame; False (nothing done) if the general frame must run it."""
        g = self.g
        m = self.mirror if self.mirror is not None else self._load()
        if g._any_snap and any(sn and f < 1.0 for sn, f in zip(m["snap"], m["fade"])):
            return False  # a frozen snapshot still fades out (once faded, it weighs exactly 0)
        N, L = self.N, self.L
        params = g.params.tolist()
        Wt, vt = m["W"], m["v"]
        eps = self.eps
        # 1: blend trees and rates
        for n in range(N):
            p = params[n]
            Wn, vn = Wt[n], vt[n]
            for si, is1d, ev, c0, c1, match, tab, nt, min_rate, max_rate, speed, speed_col in self.trees:
                if is1d:
                    x = p[c0]
                    w = ev(x)
                    r = abs(x)
                else:
                    w, r = ev(p[c0], p[c1])
                res0 = res1 = res2 = 0.0
                for wi, (t0, t1, t2) in zip(w, tab):  # rows padded with zeros to 3 columns
                    if wi:  # most children weigh exactly 0: skipping them is exact
                        res0 += wi * t0
                        res1 += wi * t1
                        res2 += wi * t2
                if match:
                    rate = (hypot(res1, res2) if nt == 3 else abs(res1)) + eps
                    rate = (r + eps) / rate
                    rate = min(rate, max_rate)
                    rate = max(rate, min_rate)
                    v = rate / res0
                else:
                    v = 1.0 / res0
                if speed != 1.0:
                    v *= speed
                if speed_col is not None:
                    v *= p[speed_col]
                Wn[si] = w
                vn[si] = v
            for si, col, cv in self.speed_states:
                vn[si] = p[col] * cv
        # 2: advance times, fades and layer-weight ramps
        states, tau = m["states"], m["tau"]
        L2 = 2 * L
        for n in range(N):
            vn = vt[n]
            for k in range(n * L2, n * L2 + L2):
                tau[k] += vn[states[k]] * dt
        self._tau_flat[:] = tau
        if m["n_fading"]:
            fade, rate = m["fade"], m["fade_rate"]
            c = 0
            for k in range(N * L):
                f = fade[k] + rate[k] * dt
                if f >= 1.0:
                    f = 1.0
                else:
                    c += 1
                fade[k] = f
            self._fade_flat[:] = fade
            m["n_fading"] = g._n_fading = c
        ramp = m["ramp"]
        lw_col, lw_const, clip = self.lw_col, self.lw_const, self.lw_clip
        same = True
        for n in range(N):
            p = params[n]
            for li in range(L):
                t = p[lw_col[li]]
                if clip:
                    t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
                if t * lw_const[li] != ramp[n * L + li]:
                    same = False
        if not same:
            g._layer_targets(g._target)
            g._ramp_layers(dt)
            m["ramp"] = g.ramp.ravel().tolist()
            m["lw"] = g.layer_weights.ravel().tolist()
            if self._solo:
                self._refresh_FT()
        # 3: the state machine
        fired = g._sm_python_lists(states, tau, m["fade"] if m["n_fading"] else None, m["inter"], params)
        if fired:
            self._flush_tables(m)
            g._apply_transitions(fired)
            m = self._load()
            m["v"] = vt
            if any(sn and f < 1.0 for sn, f in zip(m["snap"], m["fade"])):  # an interrupted fade
                g._blend()
                g._l2m.run()
                return True
            states, tau = m["states"], m["tau"]
            Wt = m["W"]
        # 4: the sampling plan: per non-zero sample its row, powers of its fraction, weight
        # and layer slot
        lw, fade = m["lw"], m["fade"]
        loop, leaf = self.loop, self.leaf
        rows, vals, ws, nls = [], [], [], []
        starts = []
        for n in range(N):
            starts.append(len(rows))
            Wn = Wt[n]
            for li in range(L):
                k = n * L + li
                w_l = lw[k]
                if w_l == 0.0:
                    continue
                f0 = fade[k] * w_l
                for slot, fac in ((0, f0), (1, w_l - f0)):
                    if fac == 0.0:
                        continue
                    s = states[2 * k + slot]
                    t = tau[2 * k + slot]
                    ph = t - floor(t) * loop[s]
                    if ph > 1.0:
                        ph = 1.0
                    for (km1, off), wk in zip(leaf[s], Wn[s]):
                        w = wk * fac
                        if w != 0.0:
                            x = ph * km1 + off
                            r = int(x)
                            x -= r
                            x2 = x * x
                            rows.append(r)
                            vals += (1.0, x, x2, x2 * x)
                            ws.append(w)
                            nls.append(k)
        M = len(rows)
        g.last_sample_count = M
        if M == 0 or any(b <= a for a, b in zip(starts, starts[1:] + [M])):
            self.mirror = None  # a character without samples: let the general frame handle it
            g._blend()
            g._l2m.run()
            return True
        if self._solo and self._direct is not None and M <= BLOCK_DIAG_UNTIL:
            self._solo_blend(M, rows, vals, ws, nls)
            return True
        # 5: sample (one gather, one product), normalise each sample's rotations (no
        # broadcasting: the squared norms come out already repeated over the 4 components),
        # then weights and masks (per-column factors), summed per character
        if M > self._cap:
            self._grow(M)
        trivial = g._F_trivial
        if trivial:
            rb = self._rows[:M]
            rb[:] = rows
        else:  # rows and layer slots in one write
            ib = self._rows[: 2 * M]
            ib[:] = rows + nls
            rb, nb = ib[:M], ib[M:]
        G = g.bank.coef.take(rb, axis=0, out=self._G[:M], mode="clip")
        Y = self._Y[:M]
        if M <= BLOCK_DIAG_UNTIL:
            P = self._P[M]  # (M, 4M) block-diagonal powers (its zeros are never written)
            self._Pflat[M].put(self._Pidx[M], vals + ws)
            wv = self._Pw[M]
            np.dot(P, G.reshape(4 * M, -1), out=Y)
        else:
            pw = self._pw[: 4 * M]
            pw[:] = vals
            wv = self._w[:M]
            wv[:] = ws
            np.matmul(pw.reshape(M, 1, 4), G, out=Y[:, None, :])
        R4 = self._R4
        Yq = Y[:, :R4]
        sq = self._sqm[:M]
        np.multiply(Yq, Yq, out=sq[:, :R4])
        n4 = np.dot(sq, self._esum, out=self._n4[:M])
        np.sqrt(n4, out=n4)
        np.divide(Yq, n4, out=Yq)
        B = g._blended
        if trivial:  # no override layer carries weight
            Z = Y
            Z *= wv[:, None]
        else:  # masks: per-column factors of each sample's layer slot (1.0 and 0.0 are exact)
            Z = g._F_flat.take(nb, axis=0, out=self._Fs[:M], mode="clip")
            Z *= wv[:, None]
            Z *= Y
        # per character, rows in order (the general frame's sum: so a masked layer leaves the
        # pose outside its mask bit-identical)
        if N == 1:
            np.add.reduce(Z, axis=0, keepdims=True, out=B)
        else:
            np.add.reduceat(Z, starts, axis=0, out=B)
        # 6: the pose (rotations normalised straight into local->model's input), curves (views of B)
        if self._direct is None:
            g._write_pose(B)
            g._l2m.run()
            return True
        Bq = B[:, :R4]
        sqb = self._sqb
        np.multiply(Bq, Bq, out=sqb[:, :R4])
        n4 = np.dot(sqb, self._esum, out=self._n4b)
        np.sqrt(n4, out=n4)
        dq = self._direct
        np.divide(Bq, n4, out=dq)
        self._q_flat.put(self._q_idx, dq)  # the local pose
        if self._t_idx is not None:
            t = B[:, self._t_cols]
            self._t_flat.put(self._t_idx, t)
            g._l2m.run(direct=True, translations=t)
        else:
            g._l2m.run(direct=True)
        return True

    def _solo_blend(self, M: int, rows: list, vals: list, ws: list, nls: list) -> None:
        """Steps 5 and 6 for one character, samples laid out columns-first: Yt (n_cols, M), so
        that every call runs on a contiguous block (a sample-major (M, n_cols) layout makes the
        rotation-only calls strided 2-D views, 3-4 times slower at this size):

        - Yt = G^T P^T: the gathered rows times the block-diagonal powers, one product;
        - per (joint, sample) squared norms: a reduction over the leading component axis;
        - mask factors per (joint or column, sample): one gather along the layer axis of the
          transposed factors, divided by the norms, times the samples (the rotation part by a
          broadcast over the leading component axis);
        - the weighted sum over samples: one product with the weight vector;
        - the blend normalised the same way, straight into local->model's input."""
        g = self.g
        bufs = self._solo_bufs.get(M)
        if bufs is None:
            bufs = self._solo_alloc(M)
        ib, rb, nb, G, G4, PT, Yt, Yq4, sq5, sq, n4, FW, FWq, wv = bufs
        ib[:] = rows + nls
        g.bank.coef.take(rb, axis=0, out=G, mode="clip")
        self._Pflat[M].put(self._Pidx[M], vals + ws)
        np.dot(G4, PT, out=Yt)
        np.multiply(Yq4, Yq4, out=sq)
        dot = np.dot
        sum4 = self._sum4
        dot(sum4, sq5, out=n4)  # |q|^2 + 1e-300 (a degenerate sample gives 0, never NaN), 4 times
        np.sqrt(n4, out=n4)
        self._FT.take(nb, axis=1, out=FW, mode="clip")
        np.divide(FWq, n4, out=FWq)
        np.multiply(Yt, FW, out=Yt)
        B, Bq, sqb5, sqb, nB, dq = self._solo_out
        dot(Yt, wv, out=B)
        np.multiply(Bq, Bq, out=sqb)
        dot(sum4, sqb5, out=nB)
        np.sqrt(nB, out=nB)
        np.divide(Bq, nB, out=dq)
        self._q_flat.put(self._q_idx, dq)  # the local pose
        if self._t_idx is not None:
            t = B[self._t_cols]
            self._t_flat.put(self._t_idx, t)
            self._chain_run(True, t)
        else:
            self._chain_run(True)

    def _solo_alloc(self, M: int) -> tuple:
        """Buffers and views of the single-character blend for M samples (made once per M)."""
        g = self.g
        R = g._R
        C = g.bank.n_cols
        ib = np.empty(2 * M, dtype=np.intp)  # rows, then layer slots
        G = np.empty((M, 4, C))
        Yt = np.empty((C, M))
        sq5 = np.ones((5, R * M))  # the squares and a constant row
        FW = np.empty((C, M))
        if not hasattr(self, "_solo_out"):
            B = g._blended[0]
            sqb5 = np.ones((5, R))
            self._solo_out = (B, B[: 4 * R].reshape(4, R), sqb5, sqb5[:4], np.empty((4, R)),
                              self._direct.reshape(4, R))
        bufs = self._solo_bufs[M] = (
            ib, ib[:M], ib[M:], G, G.reshape(4 * M, C).T, self._P[M].T, Yt, Yt[: 4 * R].reshape(4, R * M),
            sq5, sq5[:4], np.empty((4, R * M)), FW, FW[: 4 * R].reshape(4, R * M), self._Pw[M],
        )
        return bufs

    def _grow(self, M: int) -> None:
        g = self.g
        cap = max(M, int(1.5 * self._cap))
        C = g.bank.n_cols
        self._cap = cap
        self._G = np.empty((cap, 4, C))
        self._Y = np.empty((cap, C))
        self._n = np.empty((cap, g._R))
        self._Fs = np.empty((cap, C))
        self._pw = np.empty(4 * cap)
        self._rows = np.empty(2 * cap, dtype=np.intp)
        self._w = np.empty(cap)
        self._sqm = np.ones((cap, self._R4 + 1))  # squares, and a constant 1 column
        self._n4 = np.empty((cap, self._R4))
