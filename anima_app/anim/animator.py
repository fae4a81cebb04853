"""The runtime animator: one controller bound to one clip bank, playing N characters at once.

``AnimatorGroup(defn, bank, n)`` binds a validated ``AnimatorDef`` to a ``ClipBank``
(resolving every clip, curve and bone name to an index, with ``AnimatorError``s naming the
controller file and JSON pointer) and allocates the playback state of ``n`` characters as a
struct of arrays with a leading character axis. The definition, the bank and the skeleton
are shared and never written.

Per-character playback state (all (N, ...) arrays):
    params        (N, P+1)   parameter values (bools/triggers 0/1); last column is 1.0
    states        (N, L, 2)  current state and fade source per layer (flat table indices)
    tau           (N, L, 2)  their normalised times (1 = one cycle; not wrapped)
    fade          (N, L)     cross-fade progress 0..1 (1: no fade)
    snap_active   (N, L)     the fade source is a frozen snapshot (after an interruption)
    ramp, layer_weights (N, L)  layer weight easing state and effective weights

``update(dt)`` runs the frame, top to bottom:
    1. blend-tree weights and playback rates from the parameters (vectorised over N);
    2. advance normalised times, cross-fades and layer-weight ramps;
    3. transitions: the per-character state machine (Python, light: it reads a few
       scalars per layer and usually fires nothing);
    4. the sampling plan: every (clip, phase, weight) with non-zero weight, all characters;
    5. sample the bank (one gather + Horner), normalise and weight per column (masks are
       per-column weights), sum per character, normalise rotations;
    6. write the local pose, the curves, and run local->model for all characters.
Results: ``local_pose`` (Pose of (N, J, ...) views), ``model_matrices`` (N, J, 4, 4),
``curves`` (N, C) / ``curve(name)``.
"""

from __future__ import annotations

from math import floor

import numpy as np

from .. import blas
from ..errors import AnimatorError, JobError
from .bank import ClipBank
from .blendspace import Blend1D, Blend2DDirectional
from .controller import ANY_STATE, AnimatorDef, check_thresholds
from .lean import LeanFrame
from .local_to_model import LocalToModelJob
from .pose import Pose

VECTOR_SM_FROM = 32  # characters: from here the state machine runs vectorised (see docs/performance.md)
SAMPLE_CHUNK = 64  # samples gathered and evaluated per block (see _sample)
LEAN_UNTIL = 8  # characters: below this the frame runs in anim.lean (Python control, fused sampling)
SPEED_EPS = 1e-4  # m/s added to both speeds of a speed-matched rate (rate 1 when standing)
_OP_CODE = {"greater": 0, "less": 1, "true": 2, "set": 2, "false": 3}


class _StateInfo:
    """Bound form of one state."""

    __slots__ = (
        "name",
        "layer",
        "index",
        "clips",
        "kind",
        "blend",
        "param_cols",
        "loop",
        "speed",
        "speed_col",
        "match",
        "min_rate",
        "max_rate",
        "lengths",
        "nominal_vel",
        "const_v",
    )

    def __init__(self, name, layer, index):
        self.name = name
        self.layer = layer
        self.index = index


class _TransitionInfo:
    __slots__ = (
        "target",
        "conds",
        "duration",
        "exit_time",
        "interruptible",
        "offset",
        "any",
        "allow_self",
        "triggers",
        "where",
        "self_loop",
    )


class AnimatorGroup:
    """N characters playing one controller on one clip bank. See the module docstring."""

    def __init__(self, defn: AnimatorDef, bank: ClipBank, n: int, l2m_method: str = "auto",
                 blas_threads: int | None = 1, lean: bool = True):
        """``blas_threads``: the animator sets numpy's OpenBLAS to this many threads (see
        ``anima_app.blas``: threaded mid-size matrix products are many times slower on a busy
        machine); None leaves BLAS alone. ``lean``: below ``LEAN_UNTIL`` characters, run the
        frame of ``anim.lean`` (the same results with far fewer numpy calls); False always
        runs the general, vectorised frame."""
        if blas_threads is not None:
            blas.limit_threads(blas_threads)
        if n < 1:
            raise JobError(f"an animator group needs at least one character, got {n}")
        self.defn = defn
        self.bank = bank
        self.skeleton = bank.skeleton
        self.n = n
        N = n
        self._bind_parameters()
        self._bind_states()
        self._bind_transitions()
        self._bind_masks()
        self._lean = None
        self._alloc(N, l2m_method, lean)
        self.reset()

    # ------------------------------------------------------------------ binding
    def _err(self, where: str, problem: str) -> AnimatorError:
        return AnimatorError(self.defn.file, where, problem)

    def _bind_parameters(self):
        d = self.defn
        self.param_names = tuple(p.name for p in d.parameters)
        self.param_types = tuple(p.type for p in d.parameters)
        self._param_col = {p.name: i for i, p in enumerate(d.parameters)}
        self.P = len(d.parameters)
        self._ones_col = self.P  # the constant 1.0 column

    def _clip(self, name: str, where: str) -> int:
        c = self.bank.find(name)
        if c is None:
            raise self._err(
                where, f"unknown clip {name!r}: the character's clips are {', '.join(self.bank.names)}"
            )
        return c

    def _bind_states(self):
        d = self.defn
        bank = self.bank
        self.L = len(d.layers)
        infos: list[_StateInfo] = []
        self.layer_state_offset = []
        for li, layer in enumerate(d.layers):
            self.layer_state_offset.append(len(infos))
            for st in layer.states:
                info = _StateInfo(st.name, li, len(infos))
                m = st.motion
                if m.kind == "clip":
                    clips = [self._clip(m.clip, m.where + "/clip")]
                else:
                    clips = [self._clip(c.clip, c.where + "/clip") for c in m.children]
                info.clips = np.array(clips, dtype=np.intp)
                info.kind = m.kind
                cyc = bank.cyclic[info.clips]
                if np.any(cyc) and not np.all(cyc):
                    names = [bank.names[c] for c in clips]
                    raise self._err(
                        m.where, f"state {st.name!r} mixes cyclic and non-cyclic clips ({', '.join(names)})"
                    )
                info.loop = bool(np.all(cyc))
                info.speed = st.speed
                info.speed_col = self._param_col[st.speed_parameter] if st.speed_parameter else None
                info.lengths = bank.length[info.clips].copy()
                info.match = m.match_speed
                info.min_rate, info.max_rate = m.min_rate, m.max_rate
                info.param_cols = np.array([self._param_col[p] for p in m.parameters], dtype=np.intp)
                info.blend = None
                nominal = bank.nominal_speed[info.clips]
                if m.kind == "blend1d":
                    thr = [
                        c.threshold if c.threshold is not None else float(nominal[k])
                        for k, c in enumerate(m.children)
                    ]
                    check_thresholds(m, thr, [None] * len(thr), self._fail)
                    info.blend = Blend1D(thr)
                    info.nominal_vel = (np.sign(thr) * nominal)[:, None]
                elif m.kind == "blend2d":
                    pos = []
                    for k, c in enumerate(m.children):
                        if c.position is not None:
                            pos.append(c.position)
                        else:
                            dvec = np.asarray(c.direction, dtype=np.float64)
                            pos.append(tuple(dvec / np.linalg.norm(dvec) * nominal[k]))
                    check_thresholds(m, [None] * len(pos), pos, self._fail)
                    try:
                        blend = Blend2DDirectional(pos)
                    except JobError as exc:
                        raise self._err(m.where + "/blend2d/children", str(exc).split(": ", 1)[-1]) from None
                    # the origin child first: the weights then land in place (no scatter)
                    perm = np.concatenate(([blend.center], blend.others))
                    pos = [pos[k] for k in perm]
                    info.clips = info.clips[perm]
                    info.lengths = info.lengths[perm]
                    nominal = nominal[perm]
                    info.blend = Blend2DDirectional(pos)
                    pa = np.asarray(pos)
                    pm = np.hypot(pa[:, 0], pa[:, 1])
                    dirs = np.where(pm[:, None] > 0, pa / np.where(pm > 0, pm, 1.0)[:, None], 0.0)
                    info.nominal_vel = dirs * nominal[:, None]
                else:
                    info.nominal_vel = None
                length = float(info.lengths[0])
                info.const_v = (info.speed / length if length > 0 else 0.0) if m.kind == "clip" else None
                infos.append(info)
        self.states_info = infos
        self.S = len(infos)
        self.S1 = self.S + 1  # + the "none" state (no weight, no time)
        self.W = max(len(s.clips) for s in infos)
        self._trees = [s for s in infos if s.blend is not None]

    def _fail(self, where, problem):
        raise self._err(where, problem)

    def _bind_transitions(self):
        d = self.defn
        self._cands: list[list[_TransitionInfo]] = [[] for _ in range(self.S)]
        self.default_states = []
        for li, layer in enumerate(d.layers):
            off = self.layer_state_offset[li]
            self.default_states.append(off + layer.state_index(layer.default_state))
            per_state: dict[int, list] = {off + i: [] for i in range(len(layer.states))}
            any_list = []
            for order, t in enumerate(layer.transitions):
                ti = _TransitionInfo()
                ti.target = off + layer.state_index(t.target)
                ti.conds = tuple(
                    (self._param_col[c.parameter], _OP_CODE[c.op], c.value) for c in t.conditions
                )
                ti.triggers = tuple(
                    self._param_col[c.parameter]
                    for c in t.conditions
                    if self.param_types[self._param_col[c.parameter]] == "trigger"
                )
                ti.duration = t.duration
                ti.exit_time = t.exit_time
                ti.interruptible = t.interruptible
                ti.offset = t.offset
                ti.any = t.source == ANY_STATE
                ti.allow_self = t.allow_self
                ti.where = t.where
                key = (-t.priority, 0 if ti.any else 1, order)
                if ti.any:
                    ti.self_loop = False
                    any_list.append((key, ti))
                else:
                    src = off + layer.state_index(t.source)
                    ti.self_loop = src == ti.target
                    per_state[src].append((key, ti))
            for s, lst in per_state.items():
                merged = sorted(lst + any_list, key=lambda kt: kt[0])
                self._cands[s] = [t for _, t in merged]
        self._build_transition_tables()

    def _build_transition_tables(self) -> None:
        """Dense tables of the candidate transitions of every state, for the vectorised state
        machine: condition k of candidate c of state s holds when ``sign * x > thr``."""
        tlist: list[_TransitionInfo] = []
        index: dict[int, int] = {}
        for lst in self._cands:
            for t in lst:
                if id(t) not in index:
                    index[id(t)] = len(tlist)
                    tlist.append(t)
        self._tlist = tlist
        Kc = max((len(lst) for lst in self._cands), default=0)
        Cm = max((len(t.conds) for t in tlist), default=0)
        self._Kc, self._Cm = Kc, Cm
        S1 = self.S + 1
        T1 = len(tlist) + 1  # + a dummy that never fires
        dummy = len(tlist)
        cand = np.full((S1, max(Kc, 1)), dummy, dtype=np.intp)
        for s, lst in enumerate(self._cands):
            cand[s, : len(lst)] = [index[id(t)] for t in lst]
        col = np.full((T1, max(Cm, 1)), self._ones_col, dtype=np.intp)
        sign = np.zeros((T1, max(Cm, 1)))
        thr = np.full((T1, max(Cm, 1)), -1.0)  # padding: 0 > -1 holds
        ext = np.full(T1, np.nan)
        target = np.full(T1, -1, dtype=np.intp)
        self_ok = np.zeros(T1, dtype=bool)
        for i, t in enumerate(tlist):
            for k, (c, op, v) in enumerate(t.conds):
                col[i, k] = c
                sign[i, k], thr[i, k] = {0: (1.0, v), 1: (-1.0, -v), 2: (1.0, 0.5), 3: (-1.0, -0.5)}[op]
            ext[i] = np.nan if t.exit_time is None else t.exit_time
            target[i] = t.target
            self_ok[i] = t.self_loop or t.allow_self
        thr[dummy, 0] = 1.0  # 0 > 1 never holds
        self._t_cand, self._t_col, self._t_sign, self._t_thr = cand, col, sign, thr
        self._t_exit, self._t_target, self._t_self_ok = ext, target, self_ok
        self._t_has_exit = ~np.isnan(ext)
        self._t_exit0 = np.where(np.isnan(ext), 0.0, ext)
        # the same per state: (S1, Kc, F) with fields sign (Cm), thr (Cm), param column (Cm),
        # exit time (0 without), frac-mode flag, target (-1: any target allowed), for one gather
        Cm1 = max(Cm, 1)
        F = 3 * Cm1 + 3
        table = np.zeros((S1, max(Kc, 1), F))
        table[..., :Cm1] = sign[cand]
        table[..., Cm1 : 2 * Cm1] = thr[cand]
        table[..., 2 * Cm1 : 3 * Cm1] = col[cand]
        table[..., 3 * Cm1] = self._t_exit0[cand]
        loop = np.array([1.0 if s.loop else 0.0 for s in self.states_info] + [0.0])
        table[..., 3 * Cm1 + 1] = (loop[:, None] > 0.0) & self._t_has_exit[cand] & (self._t_exit0[cand] < 1.0)
        table[..., 3 * Cm1 + 2] = np.where(self_ok[cand], -1, target[cand])  # a self-loop never equals
        table[:, :, 3 * Cm1 + 2][cand == dummy] = -1
        self._sm_table = np.ascontiguousarray(np.moveaxis(table, -1, 0))  # (F, S1, Kc)
        self._sm_Cm = Cm1
        self._sm_tid = cand

    def _bind_masks(self):
        bank, sk = self.bank, self.skeleton
        J = sk.num_joints
        C = len(bank.curve_names)
        L = self.L
        m = np.ones((L, J + C))
        for li, layer in enumerate(self.defn.layers):
            if layer.mask is None:
                continue
            row = np.zeros(J + C)
            for b in layer.mask.bones:
                j = sk.find(b)
                if j is None:
                    raise self._err(layer.mask.where, f"the character's skeleton has no bone {b!r}")
                row[j] = 1.0
            for i, cname in enumerate(layer.mask.curves):
                k = bank.curve_index(cname)
                if k is None:
                    raise self._err(
                        f"{layer.mask.where}/curves/{i}",
                        f"unknown curve {cname!r} "
                        f"(the clips' curves: {', '.join(bank.curve_names) or 'none'})",
                    )
                row[J + k] = 1.0
            m[li] = row
        self.mask_joints = m  # (L, J + C): 1 where the layer may write
        self._mask_cols = np.ascontiguousarray(m[:, bank.col_joint])  # (L, n_cols)
        self._override = np.array([la.blending == "override" for la in self.defn.layers])
        self._additive_layers = [li for li, la in enumerate(self.defn.layers) if la.blending == "additive"]
        self._lw_const = np.array([la.weight for la in self.defn.layers])
        self._lw_col = np.array(
            [
                self._param_col[la.weight_parameter] if la.weight_parameter else self._ones_col
                for la in self.defn.layers
            ],
            dtype=np.intp,
        )
        ease = np.array([la.weight_ease for la in self.defn.layers])
        self._lw_ease = ease
        self._masked_layers = [li for li in range(1, L) if self.defn.layers[li].blending == "override"]
        self._lw_clip = any(la.weight_parameter and self.param_types[self._param_col[la.weight_parameter]] == "float"
                            for la in self.defn.layers)
        self._sm_layers = [li for li, la in enumerate(self.defn.layers) if la.transitions]
        self._sm_layers_arr = np.array(self._sm_layers, dtype=np.intp)

    # ------------------------------------------------------------------ allocation
    def _alloc(self, N: int, l2m_method: str, lean: bool = True):
        bank = self.bank
        L, S1, W = self.L, self.S1, self.W
        J = self.skeleton.num_joints
        self.J = J
        C = len(bank.curve_names)
        self.C = C
        n_cols = bank.n_cols
        self.params = np.zeros((N, self.P + 1))
        # per-state tables (leaf = state * W + k)
        leaf_clip = np.zeros((S1, W), dtype=np.intp)
        w_const = np.zeros((S1, W))
        loop = np.zeros(S1)
        v_const = np.zeros(S1)
        for s in self.states_info:
            leaf_clip[s.index, : len(s.clips)] = s.clips
            if s.kind == "clip":
                w_const[s.index, 0] = 1.0
                v_const[s.index] = s.const_v
            loop[s.index] = 1.0 if s.loop else 0.0
        self._leaf_clip = leaf_clip
        self._loop_state = loop
        self._loop_list = loop.tolist()
        km1 = (bank.n_rows[leaf_clip] - 1).astype(np.float64)
        off = bank.row_offset[leaf_clip].astype(np.float64)
        info = np.stack((km1, off), axis=-1)  # (S1, W, 2)
        self._leaf_info = np.broadcast_to(info, (N, S1, W, 2)).copy().reshape(N * S1 * W, 2)
        self._loop_flat = np.broadcast_to(loop, (N, S1)).copy().reshape(-1)
        self.W_table = np.broadcast_to(w_const, (N, S1, W)).copy()
        self._W_flat = self.W_table.reshape(N * S1, W)
        self.v_table = np.broadcast_to(v_const, (N, S1)).copy()
        self._v_flat = self.v_table.reshape(-1)
        # playback state
        self.states = np.zeros((N, L, 2), dtype=np.intp)  # flat: n * S1 + state
        self.tau = np.zeros((N, L, 2))
        self.fade = np.ones((N, L))
        self.fade_rate = np.zeros((N, L))
        self.interruptible = np.zeros((N, L), dtype=bool)
        self.snap_active = np.zeros((N, L))
        self.snapshot = np.zeros((N, L, n_cols))
        self.ramp = np.zeros((N, L))
        self.layer_weights = np.zeros((N, L))
        self._slot_leaf = np.zeros((N, L, 2, W), dtype=np.intp)
        self._slot_info = np.zeros((N, L, 2, W, 2))  # per slot: (rows - 1, first row) of its clip
        self._slot_info_flat = self._slot_info.reshape(-1, 2)
        self._loop_slot = np.zeros((N, L, 2))
        self._n_fading = 0
        self._any_snap = False
        # work buffers
        self._fac = np.zeros((N, L, 2))
        self._fac0 = self._fac[..., 0]
        self._fac1 = self._fac[..., 1]
        self._fac_b = self._fac[..., None]
        self._slot_w = np.zeros((N, L, 2, W))
        self._slot_w_flat = self._slot_w.reshape(-1)
        self._phase = np.zeros((N, L, 2))
        self._phase_flat = self._phase.reshape(-1)
        self._v = np.zeros((N, L, 2))
        self._target = np.zeros((N, L))
        self._F = np.broadcast_to(self._mask_cols, (N, L, n_cols)).copy()
        self._F_flat = self._F.reshape(N * L, n_cols)
        R = len(bank.rot_joints)
        self._R = R
        self._rot_j = bank.rot_joints
        self._all_rot = bool(R == J)
        self._F_joint = self._F_flat[:, :R]  # rotation columns share their joint's factor
        self._F_rest = self._F_flat[:, 4 * R :]
        self._F_trivial = True  # no override layer carries weight: every sample weight is per row
        self._b = np.zeros((N, L, n_cols))
        self._blended = np.zeros((N, n_cols))
        self._tree_bufs = {}
        for s in self._trees:
            P_s = len(s.clips)
            tab = [s.lengths]
            if s.match:
                tab += list(s.nominal_vel.T)
            wv = self.W_table[:, s.index, :P_s]
            rbuf = np.zeros(N)
            ev = s.blend.evaluator(N, wv, rbuf if s.match else None) if s.kind == "blend2d" else None
            self._tree_bufs[s.index] = {
                "ev": ev,
                "w": wv,
                "tab": np.ascontiguousarray(np.stack(tab, axis=1)),
                "res": np.zeros((N, len(tab))),
                "r": rbuf,
                "rate": np.zeros(N),
                "x": np.zeros((N, len(s.param_cols))),
                "v": self.v_table[:, s.index],
            }
        self._speed_states = [s for s in self.states_info if s.blend is None and s.speed_col is not None]
        # outputs: the local->model job's input buffers are the local pose (component-major)
        self._rigid = bool(len(bank.scale_joints) == 0 and np.all(bank.fixed[:, 7:10] == 1.0))
        job = LocalToModelJob(self.skeleton, N, l2m_method, rigid=self._rigid,
                              varying_rotations=bank.rot_joints, varying_translations=bank.trans_joints)
        self._l2m = job
        self.model_matrices = job.model_matrices
        fx = bank.fixed_soa
        job.in_t[...] = fx[0:3, None, :]
        job.in_q[...] = fx[3:7, None, :]
        job.in_s[...] = fx[7:10, None, :]
        self._in_q = job.in_q.transpose(1, 0, 2)  # (N, 4, J) view, the blend writes it
        self.local_pose = Pose(job.in_t.transpose(1, 2, 0), job.in_q.transpose(1, 2, 0), job.in_s.transpose(1, 2, 0))
        self.curves = self._blended[:, bank.n_pose_cols :]
        self._curve_index = {n: i for i, n in enumerate(bank.curve_names)}  # names resolved once
        self._R4 = 4 * R
        # translations / scales that vary: where they go in the job's inputs
        T, S = len(bank.trans_joints), len(bank.scale_joints)
        self._t_cols = slice(4 * R, 4 * R + 3 * T)
        self._s_cols = slice(4 * R + 3 * T, 4 * R + 3 * T + 3 * S)
        self._trans_joints = bank.trans_joints
        self._scale_joints = bank.scale_joints
        self._rows_all = np.arange(N)
        self._n_all = np.arange(N, dtype=np.intp)
        self.last_sample_count = 0
        self._state_base2 = (np.arange(N, dtype=np.intp) * S1)[:, None]
        self._param_base4 = (np.arange(N, dtype=np.intp) * (self.P + 1))[None, :, None, None]
        self._params_flat = self.params.reshape(-1)
        self._pw = np.empty((N * L * 2 * W, 4))
        self._buffers: dict[str, np.ndarray] = {}
        self._n2 = np.empty((N, R))
        self._arange_m = np.arange(N * L * 2 * W, dtype=np.intp)
        self._pw_exp = np.arange(4.0)
        self._lean = LeanFrame(self) if lean and N < LEAN_UNTIL and not self._additive_layers else None

    # ------------------------------------------------------------------ parameters
    def parameter_column(self, name: str) -> int:
        try:
            return self._param_col[name]
        except KeyError:
            raise JobError(
                f"animator {self.defn.name!r} has no parameter {name!r} "
                f"(parameters: {', '.join(self.param_names)})"
            ) from None

    def _set(self, name, kind, value, chars):
        col = self.parameter_column(name) if isinstance(name, str) else int(name)
        t = self.param_types[col]
        if (
            kind == "float"
            and t != "float"
            or kind == "bool"
            and t != "bool"
            or kind == "trigger"
            and t != "trigger"
        ):
            raise JobError(f"parameter {self.param_names[col]!r} is a {t}, not a {kind}")
        v = np.asarray(value, dtype=np.float64)
        if kind == "float" and not np.all(np.isfinite(v)):
            raise JobError(f"parameter {self.param_names[col]!r}: value is not finite")
        if chars is None:
            self.params[:, col] = v
        else:
            self.params[chars, col] = v

    def set_float(self, name: str | int, value, chars=None) -> None:
        """Set a float parameter for all characters (``chars`` None) or the given ones."""
        self._set(name, "float", value, chars)

    def set_bool(self, name: str | int, value, chars=None) -> None:
        self._set(name, "bool", np.asarray(value, dtype=bool).astype(np.float64), chars)

    def set_trigger(self, name: str | int, chars=None) -> None:
        """Set a trigger; it stays set until a transition consumes it (or ``reset_trigger``)."""
        self._set(name, "trigger", 1.0, chars)

    def reset_trigger(self, name: str | int, chars=None) -> None:
        self._set(name, "trigger", 0.0, chars)

    def get(self, name: str) -> np.ndarray:
        """A copy of a parameter's values (N,)."""
        return self.params[:, self.parameter_column(name)].copy()

    # ------------------------------------------------------------------ queries
    def state_index(self, i: int, layer: int | str = 0) -> int:
        li = self._layer_index(layer)
        return int(self.states[i, li, 0] - i * self.S1) - self.layer_state_offset[li]

    def state_name(self, i: int, layer: int | str = 0) -> str:
        li = self._layer_index(layer)
        return self.states_info[int(self.states[i, li, 0] - i * self.S1)].name

    def fade_source_name(self, i: int, layer: int | str = 0) -> str | None:
        """The state being faded out of (None if no fade, or "<snapshot>" after an interruption)."""
        li = self._layer_index(layer)
        if self.fade[i, li] >= 1.0:
            return None
        if self.snap_active[i, li]:
            return "<snapshot>"
        s = int(self.states[i, li, 1] - i * self.S1)
        return None if s >= self.S else self.states_info[s].name

    def normalized_time(self, i: int, layer: int | str = 0) -> float:
        return float(self.tau[i, self._layer_index(layer), 0])

    def _layer_index(self, layer) -> int:
        if isinstance(layer, str):
            for li, la in enumerate(self.defn.layers):
                if la.name == layer:
                    return li
            raise JobError(f"animator {self.defn.name!r} has no layer {layer!r}")
        return int(layer)

    def curve(self, name: str) -> np.ndarray:
        """The blended value of a float curve for every character (N,), after ``update``
        (a view, overwritten by the next update)."""
        k = self._curve_index.get(name)
        if k is None:
            raise JobError(f"no curve named {name!r} (curves: {', '.join(self.bank.curve_names) or 'none'})")
        return self.curves[:, k]

    def curve_index(self, name: str) -> int:
        k = self.bank.curve_index(name)
        if k is None:
            raise JobError(f"no curve named {name!r}")
        return k

    # ------------------------------------------------------------------ reset
    def reset(self, chars=None) -> None:
        """Parameters to their defaults, every layer in its default state at time 0."""
        idx = self._n_all if chars is None else np.atleast_1d(np.asarray(chars, dtype=np.intp))
        for i, p in enumerate(self.defn.parameters):
            self.params[idx, i] = p.default
        self.params[idx, self._ones_col] = 1.0
        for li in range(self.L):
            self.states[idx, li, 0] = idx * self.S1 + self.default_states[li]
            self.states[idx, li, 1] = idx * self.S1 + self.S  # none
        self.tau[idx] = 0.0
        self.fade[idx] = 1.0
        self.fade_rate[idx] = 0.0
        self.interruptible[idx] = False
        self.snap_active[idx] = 0.0
        self._any_snap = bool(np.any(self.snap_active))
        self._n_fading = int(np.count_nonzero(self.fade < 1.0))
        self._layer_targets(self._target)
        self.ramp[idx] = self._target[idx]
        self._states_changed(idx)
        self._compute_layer_weights()
        if self._lean is not None:
            self._lean.invalidate()

    def _states_changed(self, idx) -> None:
        """Refresh the per-slot tables of characters ``idx`` after their states changed."""
        st = self.states[idx]
        leaf = st[..., None] * self.W + np.arange(self.W)
        self._slot_leaf[idx] = leaf
        self._slot_info[idx] = self._leaf_info[leaf]
        self._loop_slot[idx] = self._loop_flat[st]

    # ------------------------------------------------------------------ the frame
    def update(self, dt: float) -> None:
        """Advance every character by ``dt`` seconds and compute poses, curves, model matrices."""
        dt = float(dt)
        if not dt >= 0.0 or dt == float("inf"):
            raise JobError(f"update: dt must be finite and >= 0, got {dt}")
        lean = self._lean
        if lean is not None:
            if lean.update(dt):
                return
            lean.invalidate()
        self._evaluate_trees()  # 1
        self._advance(dt)  # 2
        fired = self._state_machine()  # 3
        if fired:
            self._apply_transitions(fired)
        self._blend()  # 4, 5
        self._l2m.run()  # 6

    # 1 ----------------------------------------------------------------------------
    def _evaluate_trees(self) -> None:
        params = self.params
        for s in self._trees:
            b = self._tree_bufs[s.index]
            w = b["w"]
            x = b["x"]
            params.take(s.param_cols, axis=1, out=x, mode="clip")
            r = b["r"]
            if s.kind == "blend1d":
                s.blend.weights(x[:, 0], out=w)
                if s.match:
                    np.absolute(x[:, 0], out=r)
            else:
                b["ev"](x)
            res = b["res"]
            np.matmul(w, b["tab"], out=res)  # blended cycle length [, nominal velocity]
            v = b["v"]
            if s.match:
                rate = b["rate"]
                if res.shape[1] == 3:
                    np.hypot(res[:, 1], res[:, 2], out=rate)
                else:
                    np.absolute(res[:, 1], out=rate)
                rate += SPEED_EPS
                r += SPEED_EPS
                np.divide(r, rate, out=rate)
                np.minimum(rate, s.max_rate, out=rate)
                np.maximum(rate, s.min_rate, out=rate)
                np.divide(rate, res[:, 0], out=v)
            else:
                np.divide(1.0, res[:, 0], out=v)
            if s.speed != 1.0:
                v *= s.speed
            if s.speed_col is not None:
                v *= params[:, s.speed_col]
        for s in self._speed_states:
            np.multiply(params[:, s.speed_col], s.const_v, out=self.v_table[:, s.index])

    # 2 ----------------------------------------------------------------------------
    def _layer_targets(self, out: np.ndarray) -> np.ndarray:
        self.params.take(self._lw_col, axis=1, out=out, mode="clip")
        if self._lw_clip:
            np.clip(out, 0.0, 1.0, out=out)
        out *= self._lw_const
        return out

    def _advance(self, dt: float) -> None:
        v = self._v_flat.take(self.states, out=self._v, mode="clip")
        v *= dt
        self.tau += v
        if self._n_fading:
            self.fade += self.fade_rate * dt
            np.minimum(self.fade, 1.0, out=self.fade)
            self._n_fading = int(np.count_nonzero(self.fade < 1.0))
        target = self._layer_targets(self._target)
        if not np.array_equal(target, self.ramp):
            self._ramp_layers(dt)

    def _ramp_layers(self, dt: float) -> None:
        """Move the layer-weight ramps toward ``_target`` (eased layers at 1/ease per second)."""
        d = self._target - self.ramp
        step = np.where(self._lw_ease > 0.0, dt / np.where(self._lw_ease > 0.0, self._lw_ease, 1.0), np.inf)
        np.clip(d, -step, step, out=d)
        self.ramp += d
        self._compute_layer_weights()

    def _compute_layer_weights(self) -> None:
        """Eased layers: smoothstep of the ramp's progress toward the layer's full weight."""
        r = self.ramp
        full = np.maximum(self._lw_const, 1e-12)
        u = np.clip(r / full, 0.0, 1.0)
        lw = np.where(self._lw_ease > 0.0, full * u * u * (3.0 - 2.0 * u), r)
        lw[:, 0] = 1.0
        self.layer_weights[...] = lw
        self._update_F()

    def _update_F(self) -> None:
        """Per-column weights of each layer: its mask times prod over higher override layers (1 - w m)."""
        masked = self._masked_layers
        lw = self.layer_weights
        if not masked or not np.any(lw[:, masked] > 0.0):
            if not self._F_trivial:
                self._F[...] = self._mask_cols
                self._F_trivial = True
            return
        b = self._b
        np.multiply(lw[:, :, None], self._mask_cols[None], out=b)
        np.subtract(1.0, b, out=b)
        b[:, ~self._override] = 1.0
        acc = np.ones_like(b[:, 0])
        for li in range(self.L - 1, -1, -1):  # over the layers (3), suffix products
            np.multiply(self._mask_cols[li], acc, out=self._F[:, li])
            acc = acc * b[:, li]
        self._F_trivial = False

    # 3 ----------------------------------------------------------------------------
    def _state_machine(self) -> list:
        if self.n >= VECTOR_SM_FROM and self._sm_layers:
            return self._state_machine_vectorised()
        return self._state_machine_python()

    def _state_machine_vectorised(self) -> list:
        """The same rules as ``_state_machine_python``, evaluated for all characters at once.

        One gather of the per-state candidate table (fields first, so that every field is a
        contiguous (N, L', Kc) block) gives every candidate's conditions (``sign * x > thr``),
        exit time, target and self-transition flag."""
        li = self._sm_layers_arr
        st = self.states[:, li, 0] - self._state_base2  # (N, L') state ids
        tab = self._sm_table.take(st, axis=1)  # (F, N, L', Kc)
        Cm = self._sm_Cm
        flat = tab[2 * Cm : 3 * Cm].astype(np.intp)
        flat += self._param_base4
        x = self._params_flat.take(flat)
        x *= tab[:Cm]
        np.greater(x, tab[Cm : 2 * Cm], out=x)
        ok = np.logical_and.reduce(x, axis=0, dtype=bool)
        tau = self.tau[:, li, 0][..., None]
        val = np.floor(tau) * tab[3 * Cm + 1]  # frac(tau) on loops when e < 1, else tau
        np.subtract(tau, val, out=val)
        ok &= val >= tab[3 * Cm]
        ok &= tab[3 * Cm + 2] != st[..., None]
        if self._n_fading:
            ok &= ((self.fade[:, li] >= 1.0) | self.interruptible[:, li])[..., None]
        hit = ok.any(axis=2)
        if not hit.any():
            return []
        first = ok.argmax(axis=2)
        fired = []
        for n, k in zip(*np.nonzero(hit)):
            tid = int(self._sm_tid[st[n, k], first[n, k]])
            fired.append((int(n), int(li[k]), self._tlist[tid]))
        return fired

    def _state_machine_python(self) -> list:
        if not self._sm_layers:
            return []
        base = (np.arange(self.n) * self.S1)[:, None, None]
        return self._sm_python_lists(
            (self.states - base).ravel().tolist(),
            self.tau.ravel().tolist(),
            self.fade.ravel().tolist() if self._n_fading else None,
            self.interruptible.ravel().tolist(),
            self.params.tolist(),
        )

    def _sm_python_lists(self, states, taus, fades, inter, params) -> list:
        """The state machine on flat plain lists: ``states`` (N * L * 2) state indices (not
        flat over characters), ``taus`` (N * L * 2), ``fades`` (N * L) or None when nothing
        fades, ``inter`` (N * L), ``params`` (N rows of P + 1). Returns the fired
        (character, layer, transition)s."""
        fired = []
        cands = self._cands
        active = self._sm_layers
        if not active:
            return fired
        loop = self._loop_list
        L = self.L
        for n in range(self.n):
            prow = params[n]
            for li in active:
                k = n * L + li
                s = states[2 * k]
                lst = cands[s]
                if not lst:
                    continue
                if fades is not None and fades[k] < 1.0 and not inter[k]:
                    continue
                tau = taus[2 * k]
                for t in lst:
                    if t.target == s and not (t.self_loop or t.allow_self):
                        continue
                    e = t.exit_time
                    if e is not None:
                        if loop[s] > 0.0 and e < 1.0:
                            if tau - floor(tau) < e:
                                continue
                        elif tau < e:
                            continue
                    for col, op, val in t.conds:
                        x = prow[col]
                        if op == 0:
                            if not x > val:
                                break
                        elif op == 1:
                            if not x < val:
                                break
                        elif op == 2:
                            if not x > 0.5:
                                break
                        elif not x < 0.5:
                            break
                    else:
                        fired.append((n, li, t))
                        break
        return fired

    def _apply_transitions(self, fired) -> None:
        S1 = self.S1
        touched = []
        for n, li, t in fired:
            if self.fade[n, li] < 1.0:  # interrupting a cross-fade: freeze where the layer is
                self.snapshot[n, li] = self._layer_columns(n, li)
                self.snap_active[n, li] = 1.0
                self.states[n, li, 1] = n * S1 + self.S
                self.tau[n, li, 1] = 0.0
            else:
                self.states[n, li, 1] = self.states[n, li, 0]
                self.tau[n, li, 1] = self.tau[n, li, 0]
                self.snap_active[n, li] = 0.0
            self.states[n, li, 0] = n * S1 + t.target
            self.tau[n, li, 0] = t.offset
            if t.duration > 0.0:
                self.fade[n, li] = 0.0
                self.fade_rate[n, li] = 1.0 / t.duration
            else:
                self.fade[n, li] = 1.0
                self.fade_rate[n, li] = 0.0
                self.snap_active[n, li] = 0.0
            self.interruptible[n, li] = t.interruptible
            for col in t.triggers:
                self.params[n, col] = 0.0
            touched.append(n)
        self._states_changed(np.unique(np.array(touched, dtype=np.intp)))
        self._n_fading = int(np.count_nonzero(self.fade < 1.0))
        self._any_snap = bool(np.any(self.snap_active))

    # 4, 5 --------------------------------------------------------------------------
    def _phases(self) -> np.ndarray:
        """Phase in [0, 1] of every (character, layer, slot): frac for looping states, else clamped."""
        ph = np.floor(self.tau, out=self._phase)
        ph *= self._loop_slot
        np.subtract(self.tau, ph, out=ph)
        np.minimum(ph, 1.0, out=ph)
        return ph

    def _plan(self):
        """Every non-zero (leaf, phase, weight) sample of the slot factors in ``_fac``."""
        slot_w = self._W_flat.take(self.states, axis=0, out=self._slot_w, mode="clip")
        slot_w *= self._fac_b
        nz = np.flatnonzero(self._slot_w_flat)
        w = self._slot_w_flat.take(nz)
        q = nz // self.W  # flat (n, l, slot)
        info = self._slot_info_flat.take(nz, axis=0)
        self._phases()
        ph = self._phase_flat.take(q)
        return q, info, ph, w

    def _sample(self, info, ph, w):
        """Weighted samples: row m is w_m times its clip's columns at its phase (M, n_cols).

        ``info`` (M, 2) holds each sample's clip (rows - 1, first row)."""
        x = ph * info[:, 0]
        x += info[:, 1]
        row = x.astype(np.intp)
        x -= row  # the fraction s in the row
        M = x.shape[0]
        pw = self._pw[:M]
        np.power(x[:, None], self._pw_exp, out=pw)  # 1, s, s^2, s^3
        pw *= w[:, None]
        C = self.bank.n_cols
        Y = self._work("Y", M, (C,))
        coef = self.bank.coef
        ch = SAMPLE_CHUNK
        g = self._work("g", min(M, ch), (4, C))
        for a in range(0, M, ch):  # in blocks, so that the gathered rows are still in cache when used
            b = min(a + ch, M)
            coef.take(row[a:b], axis=0, out=g[: b - a], mode="clip")
            np.matmul(pw[a:b, None, :], g[: b - a], out=Y[a:b, None, :])
        return Y

    def _weigh(self, Y: np.ndarray, q: np.ndarray, w: np.ndarray) -> None:
        """Rotations of each weighted sample to w * q / |q|; masks as per-column weights."""
        M = Y.shape[0]
        Yr = Y[:, : self._R4].reshape(M, 4, self._R)
        n = np.einsum("mcj,mcj->mj", Yr, Yr, out=self._work("n", M, (self._R,)))
        np.sqrt(n, out=n)
        np.maximum(n, 1e-300, out=n)  # a degenerate row gives 0, never NaN
        np.divide(w[:, None], n, out=n)
        if not self._F_trivial:
            nl = q // 2
            n *= self._F_joint.take(nl, axis=0, out=self._work("fj", M, (self._R,)), mode="clip")
            fr = self._work("fr", M, (self._F_rest.shape[1],))
            Y[:, self._R4 :] *= self._F_rest.take(nl, axis=0, out=fr, mode="clip")
        Yr *= n[:, None, :]

    def _blend(self) -> None:
        N = self.n
        lw = self.layer_weights
        fac = self._fac
        np.multiply(self.fade, lw, out=self._fac0)
        np.subtract(lw, self._fac0, out=self._fac1)
        if self._any_snap:
            self._fac1 *= 1.0 - self.snap_active
        if self._additive_layers:
            fac[:, self._additive_layers, :] = 0.0
        q, info, ph, w = self._plan()
        self.last_sample_count = w.size
        Y = self._sample(info, ph, w)
        self._weigh(Y, q, w)
        B = self._blended
        if N == 1:
            np.add.reduce(Y, axis=0, keepdims=True, out=B)
        else:
            self._sum_per_character(Y, q, B)
        if self._any_snap:
            self._add_snapshots(B)
        if self._additive_layers:
            self._apply_additive(B)
        self._write_pose(B)

    def _sum_per_character(self, Y: np.ndarray, q: np.ndarray, B: np.ndarray) -> None:
        """B[n] = sum of the rows of Y that belong to character n (rows sorted by character).

        Rows are scattered into a zeroed (N, K, n_cols) block, K the most samples any
        character has, and summed over K: a fixed-axis reduction (np.add.reduceat over
        many short groups is four times slower here)."""
        N = self.n
        n_of = q // (self.L * 2)
        starts = np.searchsorted(n_of, self._rows_all)
        rank = self._arange_m[: n_of.size] - starts.take(n_of)
        K = int(rank.max()) + 1
        buf = self._work("pad", N * K, (Y.shape[1],))
        buf[...] = 0.0
        n_of *= K
        n_of += rank
        buf[n_of] = Y
        np.add.reduce(buf.reshape(N, K, -1), axis=1, out=B)

    def _work(self, name: str, rows: int, tail: tuple[int, ...]) -> np.ndarray:
        """A (rows, *tail) view of a buffer kept between frames, grown (x1.5) when too small:
        the per-frame arrays are allocated once, not every frame (and so never page-fault)."""
        buf = self._buffers.get(name)
        if buf is None or buf.shape[0] < rows:
            cap = max(rows, int(1.5 * (buf.shape[0] if buf is not None else rows)), 8)
            buf = self._buffers[name] = np.empty((cap,) + tail)
        return buf[:rows]

    def _write_pose(self, B: np.ndarray) -> None:
        N = self.n
        Br = B[:, : self._R4].reshape(N, 4, self._R)
        n2 = np.einsum("ncj,ncj->nj", Br, Br, out=self._n2)
        np.sqrt(n2, out=n2)
        np.maximum(n2, 1e-300, out=n2)
        Br /= n2[:, None, :]
        if self._all_rot:
            self._in_q[...] = Br
        else:
            self._l2m.in_q[:, :, self._rot_j] = Br.transpose(1, 0, 2)
        if self._trans_joints.size:
            self._l2m.in_t[:, :, self._trans_joints] = B[:, self._t_cols].reshape(N, 3, -1).transpose(1, 0, 2)
        if self._scale_joints.size:
            self._l2m.in_s[:, :, self._scale_joints] = B[:, self._s_cols].reshape(N, 3, -1).transpose(1, 0, 2)

    def _layer_columns(self, n: int, li: int) -> np.ndarray:
        """The layer's own current blended columns for character n (rotations unit, aligned)."""
        f = float(self.fade[n, li])
        out = np.zeros(self.bank.n_cols)
        ph_all = self._phases()
        for slot, fw in ((0, f), (1, (1.0 - f) * (1.0 - self.snap_active[n, li]))):
            if fw <= 0.0:
                continue
            s = int(self.states[n, li, slot] - n * self.S1)
            if s >= self.S:
                continue
            wrow = self.W_table[n, s]
            k = np.nonzero(wrow > 0.0)[0]
            if k.size == 0:
                continue
            w = wrow[k] * fw
            Y = self._sample(self._slot_info[n, li, slot, k], np.full(k.size, ph_all[n, li, slot]), w)
            Yr = Y[:, : self._R4].reshape(-1, 4, self._R)
            Yr *= (w[:, None] / np.sqrt(np.sum(Yr * Yr, axis=1)))[:, None, :]
            out += Y.sum(axis=0)
        if self.snap_active[n, li] and f < 1.0:
            out += (1.0 - f) * self.snapshot[n, li]
        r = out[: self._R4].reshape(4, self._R)
        r /= np.sqrt(np.sum(r * r, axis=0, keepdims=True))
        return out

    def _add_snapshots(self, B: np.ndarray) -> None:
        n_idx, l_idx = np.nonzero(self.snap_active * (self.fade < 1.0))
        if n_idx.size == 0:
            return
        wgt = (1.0 - self.fade[n_idx, l_idx]) * self.layer_weights[n_idx, l_idx]
        wgt = np.where(self._override[l_idx], wgt, 0.0)
        contrib = self._F[n_idx, l_idx] * wgt[:, None] * self.snapshot[n_idx, l_idx]
        np.add.at(B, n_idx, contrib)

    def _apply_additive(self, B: np.ndarray) -> None:
        """Additive layers on top of the override stack: q = q_base * (q_rest^-1 q_layer)^w."""
        from ..mathx import quat

        N, J = self.n, self._R
        R4 = self._R4
        n_pose = self.bank.n_pose_cols
        base = B.copy()
        br = base[:, :R4].reshape(N, 4, J)
        br /= np.sqrt(np.sum(br * br, axis=1, keepdims=True))
        rest_cols = self.bank.fixed_soa.reshape(-1)[self.bank.col_dest]
        saved = self._fac.copy()
        for li in self._additive_layers:
            fac = self._fac
            fac[...] = 0.0
            fac[:, li, 0] = self.fade[:, li] * self.layer_weights[:, li]
            fac[:, li, 1] = (1.0 - self.fade[:, li]) * self.layer_weights[:, li] * (1.0 - self.snap_active[:, li])
            if not np.any(fac > 0.0):
                continue
            q, info, ph, w = self._plan()
            Y = self._sample(info, ph, w)
            Yr = Y[:, :R4].reshape(-1, 4, J)
            Yr *= (w[:, None] / np.sqrt(np.sum(Yr * Yr, axis=1)))[:, None, :]
            n_of = q // (self.L * 2)
            lay = np.zeros_like(B)
            np.add.at(lay, n_of, Y)
            tot = np.zeros(N)
            np.add.at(tot, n_of, w)
            lwt = np.clip(tot, 0.0, 1.0)  # the layer's effective weight per character
            lay /= np.where(tot > 0.0, tot, 1.0)[:, None]
            wcol = lwt[:, None] * self._mask_cols[li][None, :]
            lr = lay[:, :R4].reshape(N, 4, J)
            lr /= np.maximum(np.sqrt(np.sum(lr * lr, axis=1, keepdims=True)), 1e-300)
            lr_j = lr.transpose(0, 2, 1)  # (N, J, 4)
            rest = self.skeleton.rest_rotations[self._rot_j]
            delta = quat.mul(quat.conjugate(rest)[None], lr_j)  # layer = rest * delta
            wr = wcol[:, :J]
            delta = quat.nlerp(np.broadcast_to(quat.IDENTITY, delta.shape), delta, wr[..., None])
            br[...] = quat.mul(br.transpose(0, 2, 1), delta).transpose(0, 2, 1)
            other = slice(R4, n_pose)
            base[:, other] += wcol[:, other] * (lay[:, other] - rest_cols[None, R4:n_pose])
            curves = slice(n_pose, None)
            base[:, curves] += wcol[:, curves] * lay[:, curves]
        self._fac[...] = saved
        B[...] = base
