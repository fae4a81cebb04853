"""The skeleton: joint names, parents, rest pose, as arrays (ozz-style, struct of arrays).

Joints are ordered parent-before-child (``parents[i] < i``; roots have -1). The hierarchy
levels (joints grouped by depth) are computed once, so that local->model runs one batched
step per level and never loops over joints.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import JobError


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Immutable joint hierarchy shared by every character that uses it.

    ``node_index`` keeps each joint's glTF node index (-1 for joints authored in code) so
    poses can be compared with other implementations node by node.
    """

    names: tuple[str, ...]
    parents: np.ndarray  # (J,) int32, -1 for roots, parents[i] < i
    rest_translations: np.ndarray  # (J, 3) float64
    rest_rotations: np.ndarray  # (J, 4) float64, xyzw, unit
    rest_scales: np.ndarray  # (J, 3) float64
    node_index: np.ndarray | None = None  # (J,) int32
    levels: tuple[np.ndarray, ...] = field(init=False, repr=False)
    depth: np.ndarray = field(init=False, repr=False)
    _by_name: dict[str, int] = field(init=False, repr=False)

    def __post_init__(self):
        J = len(self.names)
        parents = np.asarray(self.parents, dtype=np.int32).reshape(-1)
        if parents.shape != (J,):
            raise JobError(f"skeleton: {J} names but {parents.shape[0]} parents")
        if J and np.any(parents >= np.arange(J)):
            bad = int(np.nonzero(parents >= np.arange(J))[0][0])
            raise JobError(f"skeleton: joint {bad} ({self.names[bad]!r}) has parent {parents[bad]} >= itself")
        if np.any(parents < -1):
            raise JobError("skeleton: parent index below -1")
        t = np.asarray(self.rest_translations, dtype=np.float64).reshape(J, 3)
        r = np.asarray(self.rest_rotations, dtype=np.float64).reshape(J, 4)
        s = np.asarray(self.rest_scales, dtype=np.float64).reshape(J, 3)
        for nm, a in (("rest_translations", t), ("rest_rotations", r), ("rest_scales", s)):
            if not np.all(np.isfinite(a)):
                raise JobError(f"skeleton: {nm} has non-finite values")
        n = np.linalg.norm(r, axis=1, keepdims=True)
        r = np.where(n < 1e-12, np.array([0.0, 0.0, 0.0, 1.0]), r / np.where(n < 1e-12, 1.0, n))
        node_index = (
            np.full(J, -1, dtype=np.int32)
            if self.node_index is None
            else np.asarray(self.node_index, dtype=np.int32).reshape(J)
        )
        depth = np.zeros(J, dtype=np.int32)
        for i in range(J):  # once, at construction
            if parents[i] >= 0:
                depth[i] = depth[parents[i]] + 1
        n_levels = int(depth.max(initial=-1)) + 1
        levels = tuple(np.nonzero(depth == d)[0].astype(np.intp) for d in range(n_levels))
        for a in (parents, t, r, s, node_index, depth):
            a.setflags(write=False)
        set_ = object.__setattr__
        set_(self, "names", tuple(self.names))
        set_(self, "parents", parents)
        set_(self, "rest_translations", t)
        set_(self, "rest_rotations", r)
        set_(self, "rest_scales", s)
        set_(self, "node_index", node_index)
        set_(self, "depth", depth)
        set_(self, "levels", levels)
        by_name: dict[str, int] = {}
        for i, nm in enumerate(self.names):
            by_name.setdefault(nm, i)
        set_(self, "_by_name", by_name)

    @property
    def num_joints(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of the joint called ``name`` (KeyError naming it if absent)."""
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"skeleton has no joint named {name!r}") from None

    def find(self, name: str) -> int | None:
        return self._by_name.get(name)

    def children(self, i: int) -> np.ndarray:
        return np.nonzero(self.parents == i)[0]

    def descendants(self, i: int) -> np.ndarray:
        """Joint i and every joint below it, as a sorted index array."""
        mask = np.zeros(self.num_joints, dtype=bool)
        mask[i] = True
        for lv in self.levels:  # per level, parent-before-child
            p = self.parents[lv]
            mask[lv] |= (p >= 0) & mask[np.maximum(p, 0)]
        return np.nonzero(mask)[0]

    def chain(self, start: int, end: int) -> list[int]:
        """Joints from ``start`` down to ``end`` (inclusive); ValueError if end is not below start."""
        out = [end]
        while out[-1] != start:
            p = int(self.parents[out[-1]])
            if p < 0:
                raise ValueError(f"{self.names[end]!r} is not below {self.names[start]!r}")
            out.append(p)
        return out[::-1]
