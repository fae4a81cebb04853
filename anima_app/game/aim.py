"""Aiming: the revolver arms turned onto what the camera centre looks at (issue 8, part 3).

    arms = ArmAim.for_model(cowboy)                       # resolves joints and barrels, once
    target = camera_target(world, pose)                   # a rapier ray from the camera
    arms.apply(joints_ms, target_ms, weights=(wl, wr))    # after the animator (and foot IK)
    arms.barrels(joints_ms)                               # muzzles (2, 3), directions (2, 3)

Holding a mouse button raises that arm through the animator's aim layer (the AimLeft /
AimRight clips point the revolver straight ahead); aim IK then turns the arm at the
shoulder so that the barrel's line passes through the target: ``anim.ik.aim_ik`` on the
upper arm, with the barrel's direction as the aimed axis and the muzzle as the offset (both
taken from the animated pose, in the upper arm's space), the gun's top kept toward +Y. Both
arms are solved in one batched call; each arm's correction is weighted by its aim weight (the
aim layer's weight: the fade in and out), and the arm's joints below the shoulder follow
rigidly (one batched matrix product over both arms' joints).

The revolvers are found in the character's mesh at load: the ``barrel_L`` / ``barrel_R``
parts (``Model.extras["parts"]``), rigid on a hand bone; the barrel's axis is their
principal axis, the muzzle its far end.

:class:`AimState` is what the HUD needs: which arms aim, the world target, whether the ray
hit something (and how far), and the reticle's place on screen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..anim.ik import aim_ik
from ..errors import AssetError

SIDES = ("Left", "Right")
MAX_AIM_DISTANCE = 200.0     # m: a ray that hits nothing aims this far along the view
MIN_AIM_DISTANCE = 1.0       # m: a target nearer to the camera than this is pushed out to it
ON_TARGET_DEG = 3.0          # a barrel within this of its target is on target (the HUD's reticle)
AIM_FADE_S = 0.15            # the aim weight's fade in and out (the player animator's aim layers)


@dataclass(frozen=True)
class Revolver:
    """One revolver: the bone it is rigid on, the muzzle and the barrel's direction in that
    bone's space (the direction from the cylinder to the muzzle, unit)."""

    side: str
    bone: int
    muzzle_local: np.ndarray
    forward_local: np.ndarray


def revolvers_of(model) -> dict[str, Revolver]:
    """The revolvers of a character (none for the townswoman and the old man)."""
    parts = (getattr(model, "extras", None) or {}).get("parts", {})
    prim = next((p for p in model.primitives if p.skin is not None), None)
    out: dict[str, Revolver] = {}
    if prim is None:
        return out
    skin = model.skins[prim.skin]
    for side in SIDES:
        part = parts.get(f"barrel_{side[0]}")
        if part is None:
            continue
        first, count = int(part[0]), int(part[1])
        if count < 2 or first < 0 or first + count > prim.positions.shape[0]:
            raise AssetError(model.source, f"extras/parts/barrel_{side[0]}",
                             f"vertex range {first}..{first + count} is outside the mesh's "
                             f"{prim.positions.shape[0]} vertices")
        pts = prim.positions[first:first + count].astype(np.float64)
        # the bone the barrel is rigid on: the heaviest joint of its vertices
        j = prim.joints[first:first + count].astype(np.intp)
        w = prim.weights[first:first + count].astype(np.float64)
        votes = np.bincount(j.ravel(), weights=w.ravel())
        k = int(np.argmax(votes))
        bone = int(skin.joints[k])
        bind = np.linalg.inv(skin.inverse_bind[k])            # the bone's bind-pose model matrix
        # the axis: principal direction of the barrel's vertices, pointing away from the hand
        c = pts.mean(axis=0)
        _, _, vt = np.linalg.svd(pts - c, full_matrices=False)
        axis = vt[0]
        if np.dot(c - bind[:3, 3], axis) < 0.0:
            axis = -axis
        muzzle = c + axis * float(np.max((pts - c) @ axis))
        inv = skin.inverse_bind[k]
        out[side] = Revolver(side, bone, inv[:3, :3] @ muzzle + inv[:3, 3],
                             _unit(inv[:3, :3] @ axis))
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


class ArmAim:
    """Aim IK for a character's two revolver arms (resolved at load; nothing per frame but
    arrays)."""

    def __init__(self, skeleton, revolvers: dict[str, Revolver]):
        missing = [s for s in SIDES if s not in revolvers]
        if missing:
            raise AssetError(None, "extras/parts", f"no revolver in the {' and '.join(missing).lower()} hand "
                                                    f"(barrel_{missing[0][0]}): this character cannot aim")
        self.skeleton = skeleton
        self.revolvers = tuple(revolvers[s] for s in SIDES)
        self.upper = np.array([skeleton.index(f"{s}UpperArm") for s in SIDES], dtype=np.intp)
        self.hand = np.array([r.bone for r in self.revolvers], dtype=np.intp)
        self.muzzle_local = np.array([r.muzzle_local for r in self.revolvers])
        self.forward_local = np.array([r.forward_local for r in self.revolvers])
        # each arm's joints below the shoulder joint, which follow it rigidly
        parents = np.asarray(skeleton.parents)
        below = [[], []]
        for arm, u in enumerate(self.upper):
            inside = np.zeros(len(parents), dtype=bool)
            inside[u] = True
            for i in range(u + 1, len(parents)):          # parents come before children
                if parents[i] >= 0 and inside[parents[i]]:
                    inside[i] = True
            below[arm] = np.flatnonzero(inside)
        self.joints = np.concatenate(below)
        self.arm_of = np.concatenate([np.full(len(b), a, dtype=np.intp) for a, b in enumerate(below)])
        for arm in range(2):
            if self.hand[arm] not in below[arm]:
                raise AssetError(None, "extras/parts", f"the {SIDES[arm].lower()} revolver is not on the "
                                                       f"{SIDES[arm]}UpperArm's chain")

    @classmethod
    def for_model(cls, model) -> ArmAim:
        return cls(model.skeleton, revolvers_of(model))

    def barrels(self, joints_ms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Muzzles (2, 3) and barrel directions (2, 3), model space, of a pose (J, 4, 4);
        left then right."""
        h = joints_ms[self.hand]
        muzzle = np.einsum("aij,aj->ai", h[:, :3, :3], self.muzzle_local) + h[:, :3, 3]
        fwd = _unit(np.einsum("aij,aj->ai", h[:, :3, :3], self.forward_local))
        return muzzle, fwd

    def apply(self, joints_ms: np.ndarray, target_ms, weights=(1.0, 1.0)) -> np.ndarray:
        """Turn both arms (weights (2,): left, right; 0 leaves an arm as animated) so their
        barrels point at ``target_ms`` (3,), writing ``joints_ms`` (J, 4, 4) in place.
        Returns whether each arm could reach the aim (2,) bool."""
        w = np.minimum(np.maximum(np.asarray(weights, dtype=np.float64).reshape(2), 0.0), 1.0)
        if not np.any(w > 0.0):
            return np.zeros(2, dtype=bool)
        up_m = joints_ms[self.upper]                                  # (2, 4, 4)
        ru = up_m[:, :3, :3]
        muzzle, fwd = self.barrels(joints_ms)
        # the barrel line in the upper arm's space
        offset = np.einsum("aji,aj->ai", ru, muzzle - up_m[:, :3, 3])
        forward = _unit(np.einsum("aji,aj->ai", ru, fwd))
        # the gun's top: world up made perpendicular to the barrel (kept toward +Y)
        y = np.array([0.0, 1.0, 0.0])
        top = y - fwd * (fwd @ y)[:, None]
        top_n = np.linalg.norm(top, axis=1)
        top = np.where(top_n[:, None] > 1e-6, top / np.maximum(top_n, 1e-12)[:, None], np.array([0.0, 0.0, 1.0]))
        up = _unit(np.einsum("aji,aj->ai", ru, top))
        target = np.broadcast_to(np.asarray(target_ms, dtype=np.float64).reshape(3), (2, 3))
        corr, reached = aim_ik(up_m, target, forward, up, np.broadcast_to(y, (2, 3)), offset, 0.0, w,
                               validate=False)
        # the corrected shoulder, and the rigid change it makes to the arm below it
        x, yq, z, s = corr[:, 0], corr[:, 1], corr[:, 2], corr[:, 3]
        r = np.empty((2, 3, 3))
        r[:, 0, 0] = 1 - 2 * (yq * yq + z * z)
        r[:, 0, 1] = 2 * (x * yq - z * s)
        r[:, 0, 2] = 2 * (x * z + yq * s)
        r[:, 1, 0] = 2 * (x * yq + z * s)
        r[:, 1, 1] = 1 - 2 * (x * x + z * z)
        r[:, 1, 2] = 2 * (yq * z - x * s)
        r[:, 2, 0] = 2 * (x * z - yq * s)
        r[:, 2, 1] = 2 * (yq * z + x * s)
        r[:, 2, 2] = 1 - 2 * (x * x + yq * yq)
        # delta = M_up' inv(M_up) = [Ru r Ru^-1, p - (Ru r Ru^-1) p]; Ru may carry scale
        ru_inv = np.linalg.inv(ru)
        dr = ru @ r @ ru_inv
        p = up_m[:, :3, 3]
        delta = np.zeros((2, 4, 4))
        delta[:, :3, :3] = dr
        delta[:, :3, 3] = p - np.einsum("aij,aj->ai", dr, p)
        delta[:, 3, 3] = 1.0
        joints_ms[self.joints] = delta[self.arm_of] @ joints_ms[self.joints]
        return reached & (w > 0.0)


@dataclass(frozen=True)
class AimState:
    """What the HUD shows while aiming: ``left``/``right`` (the arms raised), ``target_ws`` (3,)
    the point the camera centre looks at, ``hit`` (the ray met the scene) and ``distance``
    (from the camera, m), ``reticle_ndc`` (2,) the reticle on screen in -1..1 (the target seen
    from the camera: the screen's centre), the arms' aim weights (``weights`` (2,): the raise
    fading in and out), and once the character is animated its barrels (``muzzles_ws``,
    ``barrels_ws``: (2, 3), left then right) and how far each is off the target
    (``error_deg`` (2,)); ``on_target``: every raised arm within ``ON_TARGET_DEG``."""

    left: bool = False
    right: bool = False
    target_ws: np.ndarray | None = None
    hit: bool = False
    distance: float = MAX_AIM_DISTANCE
    reticle_ndc: tuple[float, float] = (0.0, 0.0)
    weights: tuple[float, float] = (0.0, 0.0)
    muzzles_ws: np.ndarray | None = None
    barrels_ws: np.ndarray | None = None
    error_deg: np.ndarray | None = None

    @property
    def active(self) -> bool:
        return self.left or self.right

    @property
    def on_target(self) -> bool:
        if not self.active or self.error_deg is None:
            return False
        raised = np.array([self.left, self.right])
        return bool(np.all(self.error_deg[raised] <= ON_TARGET_DEG))


def barrel_errors(muzzles, barrels, target) -> np.ndarray:
    """(n,) degrees between each barrel's direction and the line from its muzzle to ``target``."""
    d = np.asarray(target, dtype=np.float64) - muzzles
    d = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    return np.degrees(np.arccos(np.minimum(np.maximum((d * barrels).sum(-1), -1.0), 1.0)))


def camera_target(world, eye, forward) -> tuple[np.ndarray, bool, float]:
    """What the camera centre looks at: the first hit of a rapier ray from ``eye`` along
    ``forward`` (at least ``MIN_AIM_DISTANCE`` out), else the point ``MAX_AIM_DISTANCE``
    along it. Returns (point (3,), hit, distance)."""
    eye = np.asarray(eye, dtype=np.float64)
    f = _unit(np.asarray(forward, dtype=np.float64))
    hit = None if world is None else world.ray_cast(eye, f, MAX_AIM_DISTANCE)
    if hit is None:
        return eye + f * MAX_AIM_DISTANCE, False, MAX_AIM_DISTANCE
    d = max(float(hit.distance), MIN_AIM_DISTANCE)
    return eye + f * d, True, d


__all__ = ["AimState", "ArmAim", "Revolver", "barrel_errors", "camera_target", "revolvers_of"]
