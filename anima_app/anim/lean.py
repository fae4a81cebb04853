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
            P_s = len(s.clips)
            tab = b["tab"].tolist()  # rows: cycle length [, nominal velocity x, z]
            ev = s.blend.scalar_weights() if s.kind == "blend1d" else s.blend.scalar_evaluator()
            self.trees.append((
                s.index, s.kind == "blend1d", ev, [int(c) for c in s.param_cols], s.match, tab, len(tab[0]),
                float(s.min_rate), float(s.max_rate), float(s.speed), s.speed_col, P_s, [0.0] * (W - P_s),
            ))
        self.speed_states = [(s.index, s.speed_col, float(s.const_v)) for s in g._speed_states]
        self.loop = g._loop_state.tolist()
        info = g._leaf_info.reshape(N, S1, W, 2)[0]
        self.leaf = [[(float(a), float(b)) for a, b in info[s]] for s in range(S1)]
        self.lw_col = g._lw_col.tolist()
        self.lw_const = g._lw_const.tolist()
        self.lw_clip = g._lw_clip
        self.mirror = None
        C = g.bank.n_cols
        cap = max(8, N * L * 2 * W)
        self._G = np.empty((cap, 4, C))
        self._Y = np.empty((cap, C))
        self._n = np.empty((cap, g._R))
        self._Fs = np.empty((cap, C))
        self._R4 = g._R4

    def invalidate(self) -> None:
        self.mirror = None

    def _load(self) -> dict:
        g = self.g
        base = (np.arange(self.N) * self.S1)[:, None, None]
        m = {
            "states": (g.states - base).tolist(),
            "tau": g.tau.tolist(),
            "fade": g.fade.tolist(),
            "fade_rate": g.fade_rate.tolist(),
            "inter": g.interruptible.tolist(),
            "ramp": g.ramp.tolist(),
            "lw": g.layer_weights.tolist(),
            "W": g.W_table.tolist(),
            "v": g.v_table.tolist(),
            "n_fading": g._n_fading,
        }
        self.mirror = m
        return m

    def _flush_tables(self, m) -> None:
        """Write this frame's tree weights into the group's W_table (the general code reads it)."""
        g = self.g
        for n in range(self.N):
            for t in self.trees:
                si, P_s = t[0], t[11]
                g.W_table[n, si, :P_s] = m["W"][n][si][:P_s]

    # ------------------------------------------------------------------ the frame
    def update(self, dt: float) -> bool:
        """Run one frame; False (nothing done) if the general frame must run it."""
        g = self.g
        if g._any_snap:
            return False
        m = self.mirror if self.mirror is not None else self._load()
        N, L = self.N, self.L
        params = g.params.tolist()
        Wt, vt = m["W"], m["v"]
        eps = self.eps
        # 1: blend trees and rates
        for n in range(N):
            p = params[n]
            Wn, vn = Wt[n], vt[n]
            for si, is1d, ev, cols, match, tab, nt, min_rate, max_rate, speed, speed_col, _P, pad in self.trees:
                if is1d:
                    x = p[cols[0]]
                    w = ev(x)
                    r = abs(x)
                else:
                    w, r = ev(p[cols[0]], p[cols[1]])
                res0 = res1 = res2 = 0.0
                for wi, row in zip(w, tab):
                    res0 += wi * row[0]
                    if nt > 1:
                        res1 += wi * row[1]
                        if nt > 2:
                            res2 += wi * row[2]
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
                Wn[si] = w + pad if pad else w
                vn[si] = v
            for si, col, cv in self.speed_states:
                vn[si] = p[col] * cv
        # 2: advance times, fades and layer-weight ramps
        states, tau = m["states"], m["tau"]
        for n in range(N):
            vn, sn, tn = vt[n], states[n], tau[n]
            for li in range(L):
                s0, s1 = sn[li]
                tl = tn[li]
                tl[0] += vn[s0] * dt
                tl[1] += vn[s1] * dt
        g.tau[...] = tau
        if m["n_fading"]:
            fade, rate = m["fade"], m["fade_rate"]
            k = 0
            for n in range(N):
                fn, rn = fade[n], rate[n]
                for li in range(L):
                    f = fn[li] + rn[li] * dt
                    if f >= 1.0:
                        f = 1.0
                    else:
                        k += 1
                    fn[li] = f
            g.fade[...] = fade
            m["n_fading"] = g._n_fading = k
        ramp = m["ramp"]
        lw_col, lw_const, clip = self.lw_col, self.lw_const, self.lw_clip
        same = True
        for n in range(N):
            p, rn = params[n], ramp[n]
            for li in range(L):
                t = p[lw_col[li]]
                if clip:
                    t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
                if t * lw_const[li] != rn[li]:
                    same = False
        if not same:
            g._layer_targets(g._target)
            g._ramp_layers(dt)
            m["ramp"] = g.ramp.tolist()
            m["lw"] = g.layer_weights.tolist()
        # 3: the state machine
        fired = g._sm_python_lists(states, tau, m["fade"] if m["n_fading"] else None, m["inter"], params)
        if fired:
            self._flush_tables(m)
            g._apply_transitions(fired)
            m = self._load()
            m["v"] = vt
            if g._any_snap:  # an interrupted fade: this frame's blend has a frozen snapshot
                g._blend()
                g._l2m.run()
                return True
            states, tau = m["states"], m["tau"]
            Wt = m["W"]
        # 4: the sampling plan: (row, powers * weight, layer slot) of every non-zero sample
        lw, fade = m["lw"], m["fade"]
        loop, leaf = self.loop, self.leaf
        rows, pws, nls = [], [], []
        starts = []
        for n in range(N):
            starts.append(len(rows))
            sn, tn, fn, ln, Wn = states[n], tau[n], fade[n], lw[n], Wt[n]
            for li in range(L):
                w_l = ln[li]
                f0 = fn[li] * w_l
                for slot, fac in ((0, f0), (1, w_l - f0)):
                    s = sn[li][slot]
                    t = tn[li][slot]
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
                            pws.append((w, x * w, x2 * w, x2 * x * w))
                            nls.append(n * L + li)
        M = len(rows)
        g.last_sample_count = M
        if M == 0 or any(b <= a for a, b in zip(starts, starts[1:] + [M])):
            self.mirror = None  # a character without samples: let the general frame handle it
            g._blend()
            g._l2m.run()
            return True
        # 5: sample, normalise and weight each sample, mask, sum per character
        pw = np.array(pws)
        G = g.bank.coef.take(np.array(rows, dtype=np.intp), axis=0, out=self._G[:M], mode="clip")
        Y = self._Y[:M]
        np.matmul(pw[:, None, :], G, out=Y[:, None, :])
        R4, R = self._R4, g._R
        Yr = Y[:, :R4].reshape(M, 4, R)
        nrm = np.einsum("mcj,mcj->mj", Yr, Yr, out=self._n[:M])
        np.sqrt(nrm, out=nrm)
        np.maximum(nrm, 1e-300, out=nrm)
        np.divide(pw[:, :1], nrm, out=nrm)
        B = g._blended
        if g._F_trivial:
            Yr *= nrm[:, None, :]
            Wm = Y
        else:
            Fs = g._F_flat.take(np.array(nls, dtype=np.intp), axis=0, out=self._Fs[:M], mode="clip")
            Fr = Fs[:, :R4].reshape(M, 4, R)
            Fr *= nrm[:, None, :]
            Fs *= Y
            Wm = Fs
        if N == 1:
            np.add.reduce(Wm, axis=0, keepdims=True, out=B)
        else:
            np.add.reduceat(Wm, starts, axis=0, out=B)
        # 6: the pose, curves (views of B) and local->model
        g._write_pose(B)
        g._l2m.run()
        return True
