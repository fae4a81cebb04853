"""The game's characters' animation: animators and foot IK for many characters, batched by model.

    anim = CharacterAnimation(world)                       # world: the session's PhysicsWorld
    row = anim.add("characters/cowboy.glb", "animators/player.json")        # row 0: the player
    npc = anim.add("characters/oldman.glb", "animators/townsfolk.json", method="thesis")
    session = GameSession(scene, world=world, animation=anim)
    ...per step (GameSession does this):
    anim.apply(row, params)                 # AnimatorParams (or a dict) -> that row's parameters
    anim.update(dt, world=W, step_dy=dy)    # W (N, 4, 4) world_from_model, dy (N,) controller pops
    anim.joints_ms(row)                     # (J, 4, 4) model-space joint matrices, IK applied
    anim.eye_ms(row)                        # (3,) between the eyes, model space

Rows are characters. Row ``i`` is row ``i`` of the session's ``CharacterBodies`` (the player
is row 0, NPCs are the next rows). Each row has a model (a glTF file, loaded once per file
with :func:`~anima_app.assets.gltf.load_gltf`), an animator controller
(:class:`~anima_app.anim.controller.AnimatorDef`), foot-IK settings
(:class:`~anima_app.anim.foot_ik_settings.FootIKSettings`, by default
``scenes/settings/<model>.footik.json``, one copy per row) and a foot-IK method (none,
raycast, thesis, full; by default the settings' ``method``).

Batching: the rows of one (model, controller) pair form a **group**: one
:class:`~anima_app.anim.animator.AnimatorGroup` for all of them. The foot IK is batched
across the groups: one :class:`~anima_app.anim.foot_ik.FootIK` per method for all the rows
of models with the same joint layout (the project's humanoids: one for the game's whole
cast), each character with its own model's rig (a solve costs about the same for 1 or 9
characters). One ``update``:

1. every group's animator advances (``AnimatorGroup.update``) with the parameters ``apply``
   set, and its pose is copied into the group's output buffers (allocated once);
2. each row's IK weight eases toward 1 while grounded and 0 in the air
   (``ik_fade_time``), so a jump does not pull the feet to the ground;
3. each FootIK solves its rows with their world matrices (``world``, else the last given;
   the session passes its characters' position + facing), the controller's vertical step
   (``step_dy``, else the ``step_dy`` of the last ``apply``) and the weight curves named in
   each row's settings, writing the hips and legs into the buffers.

Run-time changes (the inspector): ``settings(row)`` is the row's own settings object; any
change through it is validated and takes effect at the next update, a change of its
``method`` (or ``set_method(row, m)``) regroups the foot IK (the smoothed IK state of the
solvers whose rows changed restarts). ``set_settings(row, s)`` swaps in another settings object. Rows are
added with ``add`` (before or between updates; adding a row to a group restarts that group's
playback, so add the characters at setup).

For the app: ``player_animation(scene, world)`` / ``CharacterAnimation.for_player``,
``names``, ``group`` (the player's AnimatorGroup), ``foot_ik_settings(row)``, ``set_debug``.

Debug view (F3): ``debug = True`` makes every FootIK record its geometry; ``debug_lines()``
returns ``(lines (M, 2, 3), colors (M, 4))`` float32 world-space segments for the renderer's
``FrameView.lines`` / ``line_colors`` (:mod:`anima_app.anim.foot_ik_debug`).

Timing: ``ik_seconds`` (the last update's foot-IK time, all rows), ``ik_casts`` (casts
made), and per solver ``FootIK.last_seconds`` (``foot_ik(row)``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..anim.animator import AnimatorGroup
from ..anim.bank import ClipBank
from ..anim.controller import AnimatorDef
from ..anim.foot_ik import FootIK
from ..anim.foot_ik_debug import FootIKDebug
from ..anim.foot_ik_settings import METHODS, FootIKSettings, load_foot_ik_settings
from ..anim.leg_rig import LegRig, same_layout
from ..anim.pose import Pose
from ..errors import JobError
from ..resources import scene_path

# AnimatorParams field -> controller parameter name (used where the controller has it)
PARAM_NAMES = ("speed", "velocity_x", "velocity_z", "direction_deg", "grounded", "vertical_speed", "aim_left",
               "aim_right", "sprint", "turn_rate", "pause")


@dataclass(eq=False)
class _ModelAsset:
    """One loaded model file: the model, its clip bank and its leg rig (shared by rows)."""

    path: str
    model: object
    bank: ClipBank
    rig: LegRig | None
    head_joints: tuple[int, ...]
    eyes: tuple[int, ...]


@dataclass(eq=False)
class _Group:
    """The rows of one (model, controller): one animator and one FootIK per method."""

    asset: _ModelAsset
    defn: AnimatorDef
    rows: list[int] = field(default_factory=list)
    anim: AnimatorGroup | None = None
    model_ms: np.ndarray | None = None  # (n, J, 4, 4) the output, IK applied
    local: Pose | None = None
    by_method: dict[str, np.ndarray] = field(default_factory=dict)  # method -> local indices of its rows
    dirty: bool = True  # the animator must be rebuilt (rows added)
    ik_dirty: bool = True  # the foot IK must be regrouped (methods or settings objects changed)
    setters: dict[str, tuple[str, int]] = field(default_factory=dict)  # param -> (kind, column)
    curve_cols: np.ndarray | None = None  # (n, 2) bank curve columns of each row's weight curves


@dataclass(eq=False)
class _Pool:
    """One FootIK and the rows it solves: (group, local indices) parts, in its order. Where
    it solves whole groups only, their output buffers are slices of the pool's (``shared``:
    nothing to copy); where it solves some rows of a group, the rows are gathered into the
    pool's buffers (allocated once) and put back."""

    ik: FootIK
    parts: list[tuple[_Group, np.ndarray]]
    rows: np.ndarray  # (n,) the rows, in the solver's order
    gather: bool = False
    shared: bool = False
    model_ms: np.ndarray | None = None
    local: Pose | None = None
    curves: np.ndarray | None = None


class CharacterAnimation:
    """Animators and foot IK of many characters; see the module docstring."""

    def __init__(self, world, ik_fade_time: float = 0.15):
        self.world = world
        self.ik_fade_time = float(ik_fade_time)
        self._assets: dict[str, _ModelAsset] = {}
        self._defs: dict[str, AnimatorDef] = {}
        self._groups: dict[tuple[str, str], _Group] = {}
        self._row_group: list[_Group] = []
        self._row_local: list[int] = []
        self._settings: list[FootIKSettings] = []
        self._world = np.zeros((0, 4, 4))
        self._step_dy = np.zeros(0)
        self._grounded = np.zeros(0, dtype=bool)
        self._weight = np.zeros(0)
        self._debug = False
        # the foot-IK solvers: (FootIK, [(group, local indices)...]) per method and joint layout
        self._pools: list[_Pool] = []
        self._pools_dirty = True
        self.ik_seconds = 0.0
        self.ik_casts = 0
        self.updates = 0

    # ---- building ----------------------------------------------------------------------------
    def _asset(self, model) -> _ModelAsset:
        if isinstance(model, (str, Path)):
            path = scene_path(model)
            key = str(Path(path).resolve())
            a = self._assets.get(key)
            if a is not None:
                return a
            from ..assets.gltf import load_gltf

            m = load_gltf(path)
        else:
            m = model
            key = f"model:{id(m)}"
            a = self._assets.get(key)
            if a is not None:
                return a
        skel = m.skeleton
        bank = ClipBank.build(m.clips, skel)
        try:
            rig = LegRig.from_skeleton(skel)
        except JobError:
            rig = None  # no humanoid legs: foot IK is off for this model (method none)
        h = skel.find("Head")
        head = tuple(int(i) for i in skel.descendants(h)) if h is not None else ()
        eyes = tuple(i for i in (skel.find("LeftEye"), skel.find("RightEye")) if i is not None)
        if not eyes and h is not None:
            eyes = (h,)
        a = self._assets[key] = _ModelAsset(key, m, bank, rig, head, eyes)
        return a

    def _defn(self, animator) -> AnimatorDef:
        if isinstance(animator, AnimatorDef):
            return animator
        path = scene_path(animator)
        key = str(Path(path).resolve())
        d = self._defs.get(key)
        if d is None:
            d = self._defs[key] = AnimatorDef.load(path)
        return d

    def add(self, model, animator="animators/player.json", settings=None, method: str | None = None) -> int:
        """Add a character; returns its row. ``model``: a glTF path (scene-relative) or a
        Model; ``animator``: a controller path or AnimatorDef; ``settings``: a foot-IK
        settings path or FootIKSettings (None: ``settings/<model>.footik.json``, or the
        built-in defaults if there is none); ``method``: overrides the settings' method."""
        asset = self._asset(model)
        defn = self._defn(animator)
        if settings is None:
            stem = Path(getattr(asset.model, "source", None) or asset.model.name).name.split(".")[0]
            default = scene_path(f"settings/{stem}.footik.json")
            s = load_foot_ik_settings(default) if default.exists() else FootIKSettings()
        elif isinstance(settings, FootIKSettings):
            s = settings
        else:
            s = load_foot_ik_settings(scene_path(settings))
        scene = getattr(self.world, "scene", None)
        if scene is not None:
            s.check_layers(tuple(scene.layers))
        if method is not None:
            s.method = method
        if asset.rig is None and s.method != "none":
            raise JobError(f"{asset.model.name}: the model has no humanoid legs, foot IK method must be 'none'")
        key = (asset.path, str(defn.file))
        g = self._groups.get(key)
        if g is None:
            g = self._groups[key] = _Group(asset, defn)
        row = len(self._row_group)
        g.rows.append(row)
        g.dirty = g.ik_dirty = True
        self._row_group.append(g)
        self._row_local.append(len(g.rows) - 1)
        self._settings.append(s)
        s.on_change(lambda pointer, _v, g=g: self._settings_changed(g, pointer))
        W = np.eye(4)[None]
        self._world = np.concatenate([self._world, W])
        self._step_dy = np.append(self._step_dy, 0.0)
        self._grounded = np.append(self._grounded, True)
        self._weight = np.append(self._weight, 1.0)
        return row

    def _settings_changed(self, g: _Group, pointer: str) -> None:
        if pointer.strip("/") in ("method", "leftWeightCurve", "rightWeightCurve", "groundLayer"):
            g.ik_dirty = True

    def _build(self, g: _Group) -> None:
        n = len(g.rows)
        if g.dirty:
            g.anim = AnimatorGroup(g.defn, g.asset.bank, n)
            g.model_ms = np.zeros((n, g.asset.model.skeleton.num_joints, 4, 4))
            g.model_ms[:] = g.anim.model_matrices
            lp = g.anim.local_pose
            g.local = Pose(lp.translations.copy(), lp.rotations.copy(), lp.scales.copy())
            g.setters = {}
            for name in PARAM_NAMES:
                if name in g.anim.param_names:
                    col = g.anim.param_names.index(name)
                    g.setters[name] = (g.anim.param_types[col], col)
            g.dirty = False
            g.ik_dirty = True
        if g.ik_dirty:
            cols = np.zeros((n, 2), dtype=np.intp)
            bank = g.asset.bank
            by_method: dict[str, list[int]] = {}
            for k, row in enumerate(g.rows):
                s = self._settings[row]
                for side, name in enumerate((s.leftWeightCurve, s.rightWeightCurve)):
                    c = bank.curve_index(name)
                    if c is None and s.method != "none":
                        from ..errors import SettingsError

                        raise SettingsError(s.file, "/leftWeightCurve" if side == 0 else "/rightWeightCurve",
                                            f"{g.asset.model.name} has no curve {name!r} "
                                            f"(curves: {', '.join(bank.curve_names) or 'none'})")
                    cols[k, side] = -1 if c is None else c
                by_method.setdefault(s.method, []).append(k)
            g.by_method = {m: np.array(ks, dtype=np.intp) for m, ks in by_method.items() if m != "none"}
            g.curve_cols = cols
            g.ik_dirty = False
            self._pools_dirty = True

    def _build_pools(self) -> None:
        """One FootIK per method for the rows of all groups whose rigs share a joint layout.
        A solver whose rows and settings objects are unchanged is kept (with its state)."""
        for g in self._groups.values():
            if g.dirty or g.ik_dirty:
                self._build(g)
        specs: list[tuple[str, LegRig, list[tuple[_Group, np.ndarray]]]] = []
        for g in self._groups.values():
            for m, idx in g.by_method.items():
                for spec in specs:
                    if spec[0] == m and same_layout(spec[1], g.asset.rig):
                        spec[2].append((g, idx))
                        break
                else:
                    specs.append((m, g.asset.rig, [(g, idx)]))
        old = {self._pool_key(pl.ik.method, pl.parts): pl.ik for pl in self._pools}
        pools = []
        for m, _, parts in specs:
            settings = [self._settings[g.rows[k]] for g, idx in parts for k in idx]
            ik = old.get(self._pool_key(m, parts))
            if ik is None or len(ik.settings) != len(settings) or any(
                    a is not b for a, b in zip(ik.settings, settings)):
                rigs = [g.asset.rig for g, idx in parts for _ in idx]
                ik = FootIK(rigs, self.world, settings, method=m)
                if self._debug:
                    ik.debug = FootIKDebug()
            rows = np.concatenate([np.asarray(g.rows, dtype=np.intp)[idx] for g, idx in parts])
            pool = _Pool(ik, parts, rows)
            if not (len(parts) == 1 and len(parts[0][1]) == len(parts[0][0].rows)):  # not one whole group
                n, J = len(rows), parts[0][0].model_ms.shape[1]
                pool.model_ms = np.zeros((n, J, 4, 4))
                pool.local = Pose(np.zeros((n, J, 3)), np.zeros((n, J, 4)), np.ones((n, J, 3)))
                pool.curves = np.zeros((n, 2))
                pool.shared = all(len(idx) == len(g.rows) and len(g.by_method) == 1 for g, idx in parts)
                pool.gather = not pool.shared
            pools.append(pool)
        for pool in pools:  # whole groups: their buffers become slices of the pool's
            if pool.shared:
                k = 0
                for g, idx in pool.parts:
                    sl = slice(k, k + len(idx))
                    pool.model_ms[sl] = g.model_ms
                    g.model_ms = pool.model_ms[sl]
                    for a in ("translations", "rotations", "scales"):
                        getattr(pool.local, a)[sl] = getattr(g.local, a)
                    g.local = Pose(pool.local.translations[sl], pool.local.rotations[sl], pool.local.scales[sl])
                    k += len(idx)
        self._pools = pools
        self._pools_dirty = False

    @staticmethod
    def _pool_key(method: str, parts) -> tuple:
        return (method,) + tuple((id(g), tuple(idx.tolist())) for g, idx in parts)

    # ---- per step -----------------------------------------------------------------------------
    def apply(self, row: int, params) -> None:
        """Set one row's animator parameters from an AnimatorParams (or a dict of them):
        each field the row's controller has a parameter of that name for. ``grounded``
        and ``step_dy`` are also kept for the foot IK."""
        g = self._group(row)
        if g.dirty:
            self._build(g)
        d = params if isinstance(params, dict) else params.as_dict()
        k = self._row_local[row]
        cols = g.anim.params
        for name, (kind, col) in g.setters.items():
            if name in d:
                v = d[name]
                if kind == "float":
                    v = float(v)
                    if not math.isfinite(v):
                        raise JobError(f"row {row}: parameter {name!r} is not finite ({v})")
                    cols[k, col] = v
                elif kind == "bool":
                    cols[k, col] = 1.0 if v else 0.0
                elif v:  # trigger
                    cols[k, col] = 1.0
        if "grounded" in d:
            self._grounded[row] = bool(d["grounded"])
        if "step_dy" in d:
            self._step_dy[row] = float(d["step_dy"])

    def update(self, dt: float, world=None, step_dy=None) -> None:
        """Advance every character by ``dt``: animators, then foot IK (module docstring).
        ``world`` (N', 4, 4) and ``step_dy`` (N',) are for rows 0..N'-1 (N' may differ from
        the number of rows: extra rows keep their last values)."""
        dt = float(dt)
        if not (dt > 0.0 and math.isfinite(dt)):
            raise JobError(f"CharacterAnimation.update: dt must be > 0, got {dt}")
        n = len(self._row_group)
        if world is not None:
            W = np.asarray(world, dtype=np.float64).reshape(-1, 4, 4)
            k = min(n, len(W))
            self._world[:k] = W[:k]
        if step_dy is not None:
            dy = np.asarray(step_dy, dtype=np.float64).reshape(-1)
            k = min(n, len(dy))
            self._step_dy[:k] = dy[:k]
        rate = dt / self.ik_fade_time if self.ik_fade_time > 0.0 else math.inf
        self._weight += np.minimum(np.maximum(np.where(self._grounded, 1.0, 0.0) - self._weight, -rate), rate)
        self.ik_seconds = 0.0
        self.ik_casts = 0
        for g in self._groups.values():
            if g.dirty or g.ik_dirty:
                self._build(g)
            g.anim.update(dt)
            g.model_ms[:] = g.anim.model_matrices
            lp = g.anim.local_pose
            g.local.translations[:] = lp.translations
            g.local.rotations[:] = lp.rotations
            g.local.scales[:] = lp.scales
        if self._pools_dirty:
            self._build_pools()
        for pool in self._pools:
            ik, r = pool.ik, pool.rows
            t0 = time.perf_counter()
            if pool.shared:  # whole groups whose buffers are the pool's: in place
                k = 0
                for g, idx in pool.parts:
                    pool.curves[k:k + len(idx)] = np.take_along_axis(g.anim.curves, np.maximum(g.curve_cols, 0), axis=1)
                    k += len(idx)
                ik.solve(pool.model_ms, pool.local, self._world[r], pool.curves, self._step_dy[r], dt,
                         weight=self._weight[r])
            elif not pool.gather:  # one whole group: in place
                g = pool.parts[0][0]
                curves = np.take_along_axis(g.anim.curves, np.maximum(g.curve_cols, 0), axis=1)
                ik.solve(g.model_ms, g.local, self._world[r], curves, self._step_dy[r], dt, weight=self._weight[r])
            else:  # the rows of several groups (or some of one): gathered, solved, put back
                mm, lp = pool.model_ms, pool.local
                k = 0
                for g, idx in pool.parts:
                    sl = slice(k, k + len(idx))
                    whole = len(idx) == len(g.rows)  # (a whole group: plain copies, no fancy indexing)
                    mm[sl] = g.model_ms if whole else g.model_ms[idx]
                    lp.translations[sl] = g.local.translations if whole else g.local.translations[idx]
                    lp.rotations[sl] = g.local.rotations if whole else g.local.rotations[idx]
                    pool.curves[sl] = np.take_along_axis(g.anim.curves[idx], np.maximum(g.curve_cols[idx], 0), axis=1)
                    k += len(idx)
                ik.solve(mm, lp, self._world[r], pool.curves, self._step_dy[r], dt, weight=self._weight[r])
                k = 0
                for g, idx in pool.parts:
                    sl = slice(k, k + len(idx))
                    if len(idx) == len(g.rows):
                        g.model_ms[:] = mm[sl]
                        g.local.translations[:] = lp.translations[sl]
                        g.local.rotations[:] = lp.rotations[sl]
                    else:
                        g.model_ms[idx] = mm[sl]
                        g.local.translations[idx] = lp.translations[sl]
                        g.local.rotations[idx] = lp.rotations[sl]
                    k += len(idx)
            ik.last_seconds = time.perf_counter() - t0
            self.ik_seconds += ik.last_seconds
            self.ik_casts += ik.casts
        self._step_dy[:] = 0.0  # a pop is reported once
        self.updates += 1

    # ---- results ------------------------------------------------------------------------------
    def _group(self, row: int) -> _Group:
        if not 0 <= row < len(self._row_group):
            raise JobError(f"no character row {row} (there are {len(self._row_group)})")
        return self._row_group[row]

    def __len__(self) -> int:
        return len(self._row_group)

    def joints_ms(self, row: int) -> np.ndarray:
        """(J, 4, 4) model-space joint matrices of a row after the last update (a view)."""
        g = self._group(row)
        if g.dirty:
            self._build(g)
        return g.model_ms[self._row_local[row]]

    def local_pose(self, row: int) -> Pose:
        g = self._group(row)
        k = self._row_local[row]
        return Pose(g.local.translations[k], g.local.rotations[k], g.local.scales[k])

    def eye_ms(self, row: int) -> np.ndarray:
        """(3,) model-space point between the eyes (the head joint without eyes)."""
        g = self._group(row)
        eyes = g.asset.eyes
        if not eyes:
            return np.array([0.0, 1.62, 0.0])
        return self.joints_ms(row)[list(eyes), :3, 3].mean(axis=0)

    def model_of(self, row: int):
        return self._group(row).asset.model

    def head_joints_of(self, row: int) -> tuple[int, ...]:
        return self._group(row).asset.head_joints

    @property
    def model(self):
        """The player's (row 0's) model."""
        return self.model_of(0)

    @property
    def head_joints(self) -> tuple[int, ...]:
        """The player's head joints (the head and below: hidden in first person)."""
        return self.head_joints_of(0)

    def animator(self, row: int) -> tuple[AnimatorGroup, int]:
        """The row's AnimatorGroup and its index in it (for state names, curves...)."""
        g = self._group(row)
        if g.dirty:
            self._build(g)
        return g.anim, self._row_local[row]

    def foot_ik(self, row: int) -> tuple[FootIK, int] | None:
        """The FootIK solving the row and its index in it (None for method none)."""
        g = self._group(row)
        if g.dirty or g.ik_dirty:
            self._build(g)
        if self._pools_dirty:
            self._build_pools()
        k = self._row_local[row]
        for pool in self._pools:
            ik, off = pool.ik, 0
            for g2, idx in pool.parts:
                if g2 is g:
                    hit = np.nonzero(idx == k)[0]
                    if len(hit):
                        return ik, off + int(hit[0])
                off += len(idx)
        return None

    def ik_weight(self, row: int) -> float:
        return float(self._weight[row])

    # ---- run-time changes ---------------------------------------------------------------------
    def settings(self, row: int) -> FootIKSettings:
        """The row's foot-IK settings (changes are validated and take effect next update)."""
        self._group(row)
        return self._settings[row]

    def method(self, row: int) -> str:
        return self.settings(row).method

    def set_method(self, row: int, method: str) -> None:
        if method not in METHODS:
            raise JobError(f"unknown foot-IK method {method!r} (one of {', '.join(METHODS)})")
        g = self._group(row)
        if method != "none" and g.asset.rig is None:
            raise JobError(f"{g.asset.model.name}: the model has no humanoid legs, foot IK method must be 'none'")
        self._settings[row].method = method  # the change listener regroups

    def set_settings(self, row: int, settings: FootIKSettings) -> None:
        g = self._group(row)
        scene = getattr(self.world, "scene", None)
        if scene is not None:
            settings.check_layers(tuple(scene.layers))
        self._settings[row] = settings
        settings.on_change(lambda pointer, _v, g=g: self._settings_changed(g, pointer))
        g.ik_dirty = True

    def set_world(self, rows, matrices) -> None:
        """World matrices (K, 4, 4) of rows (K,) for the next update."""
        self._world[np.atleast_1d(rows)] = np.asarray(matrices, dtype=np.float64).reshape(-1, 4, 4)

    # ---- what the app's HUD and inspector read ------------------------------------------------
    player_row = 0

    @property
    def names(self) -> list[str]:
        """A display name per row: its model's name (the player's is "player")."""
        return ["player" if r == 0 else f"{self.model_of(r).name} {r}" for r in range(len(self))]

    @property
    def group(self) -> AnimatorGroup:
        """The player's (row 0's) AnimatorGroup."""
        return self.animator(0)[0]

    def foot_ik_settings(self, row: int) -> FootIKSettings:
        return self.settings(row)

    def set_debug(self, on: bool) -> None:
        self.debug = on

    @classmethod
    def for_player(cls, scene_def, world, model: str = "characters/cowboy.glb",
                   animator: str = "animators/player.json", settings=None) -> CharacterAnimation:
        """The player's animation (row 0): the cowboy, player.json, its foot-IK settings."""
        anim = cls(world)
        anim.add(model, animator, settings)
        return anim

    # ---- debug view ---------------------------------------------------------------------------
    @property
    def debug(self) -> bool:
        return self._debug

    @debug.setter
    def debug(self, on: bool) -> None:
        self._debug = bool(on)
        for pool in self._pools:
            pool.ik.debug = FootIKDebug() if on else None

    def debug_lines(self) -> tuple[np.ndarray, np.ndarray]:
        """The last update's foot-IK debug geometry of every character: world-space
        segments (M, 2, 3) and their RGBA colours (M, 4), float32 (empty with debug off)."""
        segs, cols = [], []
        for pool in self._pools:
            if pool.ik.debug is not None:
                segs.append(pool.ik.debug.lines)
                cols.append(pool.ik.debug.colors)
        if not segs:
            return np.zeros((0, 2, 3), np.float32), np.zeros((0, 4), np.float32)
        return np.concatenate(segs), np.concatenate(cols)


def player_animation(scene_def, world) -> CharacterAnimation:
    """The player's animation (row 0: the cowboy played by ``animators/player.json``, with
    the foot IK of its settings file); a session made with ``npcs=`` adds the townsfolk rows."""
    return CharacterAnimation.for_player(scene_def, world)
