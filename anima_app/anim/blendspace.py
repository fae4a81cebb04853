"""Blend-tree weights, vectorised over characters: 1D thresholds and 2D freeform directional.

Both are built once from their thresholds / positions and then map parameter values of N
characters to weights (N, P) with a fixed number of numpy calls (``weights(..., out=)``).
Weights are non-negative and sum to 1; at a threshold (a child's position) exactly one
child carries the weight (the others are exactly 0).

``Blend1D``: piecewise-linear "hat" functions over strictly increasing thresholds, clamped
beyond the ends (Unity's 1D blend tree).

``Blend2DDirectional``: Unity's "2D freeform directional" blend space, i.e. Johansen's
gradient band interpolation in polar space (*Automated Semi-Procedural Animation for
Character Locomotion*, 2009, sec. 6.3). For children i, j the influence of i against j is
``1 - (v_ij . v_ip) / |v_ij|^2`` with vectors in (angle, magnitude) space:
``v_ij = (a * angle(p_i, p_j), (|p_j| - |p_i|) / m)`` and
``v_ip = (a * signed angle(p_i, p), (|p| - |p_i|) / m)``, ``m = (|p_i| + |p_j|) / 2``,
a = 2 (a = 1 for pairs with the child at the origin, where the angle is measured at the
query point instead). A child's weight is the minimum over j (at most 1, at least 0), then
all are normalised. A child at the origin is required (the blend space of a standing-to-
moving locomotion set). Every pair term is either linear in the features
(angles, |angles|, |p|, 1) or, for pairs involving the origin, a closed form in them, so the
whole evaluation is one small matrix product plus elementwise calls.
"""

from __future__ import annotations

import numpy as np

from ..errors import JobError

EPS = 1e-9  # influences below this are zero (exactness at thresholds despite rounding)


class Blend1D:
    """Weights of P children at strictly increasing ``thresholds``."""

    def __init__(self, thresholds):
        t = np.asarray(thresholds, dtype=np.float64).reshape(-1)
        if t.size == 0 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
            raise JobError("1D blend: thresholds must be finite and strictly increasing")
        self.thresholds = t
        P = t.size
        self.P = P
        self._lo = np.concatenate(([-np.inf], t[:-1]))  # previous threshold
        self._dlo = np.concatenate(([1.0], np.diff(t)))
        self._hi = np.concatenate((t[1:], [np.inf]))
        self._dhi = np.concatenate((np.diff(t), [1.0]))
        self._tmp: dict[int, np.ndarray] = {}

    def scalar_weights(self):
        """A plain-Python ``f(v) -> list of P weights`` for one character (the same arithmetic
        as ``weights``; a few characters' worth is faster in floats than in numpy calls)."""
        P = self.P
        if P == 1:
            return lambda v: [1.0]
        rows = list(zip(self._lo.tolist(), self._dlo.tolist(), self._hi.tolist(), self._dhi.tolist()))

        def f(v: float) -> list[float]:
            out = []
            for lo, dlo, hi, dhi in rows:
                w = min((v - lo) / dlo, (hi - v) / dhi)
                out.append(0.0 if w < 0.0 else 1.0 if w > 1.0 else w)
            return out

        return f

    def weights(self, v: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """v (N,) -> weights (N, P)."""
        v = np.asarray(v, dtype=np.float64).reshape(-1, 1)
        N = v.shape[0]
        if out is None:
            out = np.empty((N, self.P))
        if self.P == 1:
            out[...] = 1.0
            return out
        tmp = self._tmp.get(N)
        if tmp is None:
            tmp = self._tmp[N] = np.empty((N, self.P))
        np.subtract(v, self._lo, out=out)
        np.divide(out, self._dlo, out=out)  # rising edge: (v - t_prev) / (t - t_prev)
        np.subtract(self._hi, v, out=tmp)
        np.divide(tmp, self._dhi, out=tmp)  # falling edge: (t_next - v) / (t_next - t)
        np.minimum(out, tmp, out=out)
        np.maximum(out, 0.0, out=out)
        np.minimum(out, 1.0, out=out)
        return out


class Blend2DDirectional:
    """Freeform directional weights of P children at ``positions`` (P, 2); see module doc."""

    def __init__(self, positions):
        pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        P = pos.shape[0]
        if not np.all(np.isfinite(pos)):
            raise JobError("2D blend: positions must be finite")
        mags = np.hypot(pos[:, 0], pos[:, 1])
        origin = np.nonzero(mags == 0.0)[0]
        if origin.size != 1:
            raise JobError(
                "2D freeform directional blend: exactly one child must sit at the origin [0, 0]"
                f" (found {origin.size})"
            )
        if len({(float(a), float(b)) for a, b in pos}) != P:
            raise JobError("2D blend: two children share a position")
        self.positions = pos
        self.P = P
        c = int(origin[0])
        self.center = c
        others = np.array([i for i in range(P) if i != c], dtype=np.intp)
        self.others = others
        Q = others.size  # non-origin children
        u = pos[others] / mags[others, None]
        m = mags[others]
        self._m = m
        # dot and cross of the query with each direction: DC = p @ D, D (2, 2Q)
        self._D = np.concatenate(
            (u.T, np.stack((-u[:, 1], u[:, 0]))), axis=1
        )  # cross(u, p) = u_x p_y - u_y p_x
        # linear pair terms for ordered pairs (i, j) of non-origin children, i != j
        # pair (a, b) for the k-th other child b of a sits in column k * Q + a, so that the
        # minimum over b is a reduction over a middle axis (contiguous rows), not a short one
        others_of = [[b for b in range(Q) if b != a] for a in range(Q)]
        pairs = [(a, others_of[a][k]) for k in range(Q - 1) for a in range(Q)]
        self._pairs = pairs
        F = 2 * Q + 2  # features: theta (Q), |theta| (Q), r, 1
        K = np.zeros((F, max(len(pairs), 1)))
        for k, (a, b) in enumerate(pairs):
            ua, ub = u[a], u[b]
            cr = ua[0] * ub[1] - ua[1] * ub[0]
            ang = float(np.arctan2(abs(cr), float(np.dot(ua, ub))))  # unsigned, [0, pi]
            avg = 0.5 * (m[a] + m[b])
            X = 2.0 * ang
            Y = (m[b] - m[a]) / avg
            # Xo = 2 * oangle: signed angle of the query from u_a, sign relative to a->b
            xo = np.zeros(F)
            if ang > 0.0:
                if ang < 0.99 * np.pi:
                    xo[a] = 2.0 * np.sign(cr)
                else:
                    xo[Q + a] = 2.0
            yo = np.zeros(F)
            yo[2 * Q] = 1.0 / avg
            yo[2 * Q + 1] = -m[a] / avg
            den = X * X + Y * Y
            # h = (X (X - Xo) + Y (Y - Yo)) / den, linear in the features
            col = (-X * xo - Y * yo) / den
            col[2 * Q + 1] += (X * X + Y * Y) / den
            K[:, k] = col
        self._K = K
        self._Q = Q
        self._cache: dict[int, dict[str, np.ndarray]] = {}

    def evaluator(self, N: int, out: np.ndarray, r_out: np.ndarray | None = None):
        """A function ``ev(p)`` writing the weights of ``p`` (N, 2) into ``out`` (N, P), any
        strides (for example a slice of a bigger table), and |p| into ``r_out`` (N,).

        All buffers and views are made here, once; a call is about twenty numpy calls. The
        work is laid out characters-last (features, N): every elementwise call and every
        minimum / maximum / sum over children then runs along long contiguous rows (a
        reduction over a short trailing axis costs several times more).
        """
        Q = self._Q
        c = self.center
        others = self.others
        F = 2 * Q + 2
        f = np.zeros((F, N))
        f[2 * Q + 1] = 1.0
        theta, abs_theta, r = f[:Q], f[Q : 2 * Q], f[2 * Q]
        DT = np.ascontiguousarray(self._D.T)  # (2Q, 2)
        dc = np.empty((2 * Q, N))
        dc_dot, dc_cross = dc[:Q], dc[Q:]
        pT = np.empty((2, N))
        n_pairs = max(len(self._pairs), 1)
        K = self._K.copy()
        K[2 * Q + 1] -= EPS  # influences below EPS are zero: folded into the constant term
        KT = np.ascontiguousarray(K.T)  # (pairs, F)
        lin = np.empty((n_pairs, N))
        lin3 = lin.reshape(max(Q - 1, 1), Q, N)
        g = np.empty((Q, N))
        m4 = (self._m / 4.0)[:, None]
        m = self._m[:, None]
        wT = np.empty((self.P, N))
        center = wT[c]
        tail = bool(np.all(others == np.arange(c + 1, c + 1 + Q))) if c == 0 else False
        h = wT[1:] if tail else np.empty((Q, N))
        ssum = np.empty(N)
        has_pairs = bool(self._pairs)
        mul, add, div, mn, mx = np.multiply, np.add, np.divide, np.minimum, np.maximum
        mx_red, add_red = np.maximum.reduce, np.add.reduce
        one_eps = 1.0 - EPS
        outT = out.T

        def ev(p: np.ndarray) -> np.ndarray:
            pT[...] = p.T
            np.matmul(DT, pT, out=dc)
            np.arctan2(dc_cross, dc_dot, out=theta)
            np.absolute(theta, out=abs_theta)
            np.hypot(pT[0], pT[1], out=r)
            # influence of child i against the origin child: 4 r / (|p_i| (theta_i^2 + 4))
            mul(theta, theta, out=g)
            mul(g, m4, out=g)
            add(g, m, out=g)
            div(r, g, out=g)
            mx_red(g, axis=0, out=center)
            np.subtract(one_eps, center, out=center)  # the origin child's: 1 - max_i g_i
            mx(center, 0.0, out=center)
            if has_pairs:
                np.matmul(KT, f, out=lin)
                mn(lin3[0], g, out=h)
                for k in range(1, Q - 1):
                    mn(h, lin3[k], out=h)
            else:
                h[...] = g
            mn(h, one_eps, out=h)
            mx(h, 0.0, out=h)
            if not tail:
                wT[others] = h
            add_red(wT, axis=0, out=ssum)
            div(wT, ssum, out=outT)
            if r_out is not None:
                r_out[...] = r
            return out

        return ev

    def scalar_evaluator(self):
        """A plain-Python ``f(x, y) -> (list of P weights, |p|)`` for one character: the same
        terms as ``evaluator``. Every pair term is ``a * theta_i + b * r + c`` (or with
        ``|theta_i|``), so each is three multiply-adds on floats."""
        from math import atan2, hypot

        Q = self._Q
        c = self.center
        others = self.others.tolist()
        P = self.P
        D = self._D
        m = self._m.tolist()
        m4 = (self._m / 4.0).tolist()
        K = self._K.copy()
        K[2 * Q + 1] -= EPS
        one_eps = 1.0 - EPS
        children = []
        for i in range(Q):
            pairs = []
            for kk in range(Q - 1 if self._pairs else 0):
                col = K[:, kk * Q + i]
                nz = [int(f) for f in np.nonzero(col[: 2 * Q])[0]]
                assert len(nz) <= 1  # one angle feature per pair: theta_i or |theta_i|
                use_abs = bool(nz and nz[0] >= Q)
                pairs.append((use_abs, float(col[nz[0]]) if nz else 0.0, float(col[2 * Q]), float(col[2 * Q + 1])))
            # the pair terms on theta and on |theta| apart (no per-term choice); min is order-free
            plain = tuple((a, b, k0) for ua, a, b, k0 in pairs if not ua)
            absd = tuple((a, b, k0) for ua, a, b, k0 in pairs if ua)
            children.append((float(D[0, i]), float(D[1, i]), float(D[0, Q + i]), float(D[1, Q + i]),
                              m4[i], m[i], plain, absd, others[i]))
        children = tuple(children)

        def f(x: float, y: float):
            r = hypot(x, y)
            out = [0.0] * P
            gmax = -1.0
            for d0, d1, c0, c1, mq, mi, plain, absd, slot in children:
                th = atan2(x * c0 + y * c1, x * d0 + y * d1)
                h = r / (th * th * mq + mi)
                if h > gmax:
                    gmax = h
                for a, b, k0 in plain:
                    v = th * a + r * b + k0
                    if v < h:
                        h = v
                if h > 0.0 and absd:
                    ath = -th if th < 0.0 else th
                    for a, b, k0 in absd:
                        v = ath * a + r * b + k0
                        if v < h:
                            h = v
                if h > one_eps:
                    h = one_eps
                out[slot] = h if h > 0.0 else 0.0
            center = one_eps - gmax if children else one_eps
            out[c] = center if center > 0.0 else 0.0
            tot = 0.0
            for w in out:
                tot += w
            return [w / tot for w in out], r

        return f

    def weights(self, p: np.ndarray, out: np.ndarray | None = None, r_out: np.ndarray | None = None) -> np.ndarray:
        """p (N, 2) -> weights (N, P). ``r_out`` (N,), if given, receives |p|."""
        p = np.asarray(p, dtype=np.float64).reshape(-1, 2)
        N = p.shape[0]
        if out is None:
            out = np.empty((N, self.P))
        return self.evaluator(N, out, r_out)(p)
