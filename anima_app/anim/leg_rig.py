"""The legs of a rig, resolved once at setup: joint indices, bend axes, knee directions, soles.

``LegRig.from_skeleton(skeleton, bones=None)`` finds each leg's UpperLeg, LowerLeg, Foot and
Toes by humanoid name (``bones`` maps a humanoid name to the rig's own joint name for
external rigs) and keeps them as index arrays ``[left, right]``. From the rest pose, in which
the character stands on y = 0 facing +Z (the glTF convention our characters follow), it
takes:

- ``mid_axis_ls`` (2, 3): the knee's bend axis in the LowerLeg's local space, oriented as
  ``anim.ik.two_bone_ik`` wants it (a positive turn opens the knee): the normal of the plane
  of the thigh and the knee's forward direction;
- ``knee_fwd_ls`` (2, 3): the direction the knee points, in the UpperLeg's local space (the
  rest pose's knee bend if it has one, else the character's forward): the knee hint
  follows the animated thigh with it, so it is the character's own knee direction;
- ``foot_neutral_ms`` (2, 4): the Foot's model rotation standing flat (the rest pose), the
  frame a foot-IK rotation goal is expressed from;
- ``foot_length`` (2,): the horizontal ankle-to-toes distance standing flat (the thesis's
  footLength);
- ``bone_lengths`` (2, 2): thigh and shin lengths;
- ``heel_ls`` / ``ball_ls`` (2, 3): the sole under the ankle and under the toes joint in the
  Foot's local space, ``ankle_height`` below the ankle standing flat.

``SoleModel`` is the foot's footprint the benchmark measures grounding with: sample points
on the sole, each fixed to the Foot or the Toes joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import JobError
from ..mathx import quat
from .pose import Pose, local_to_model
from .skeleton import Skeleton

SIDES = ("Left", "Right")
UP = np.array([0.0, 1.0, 0.0])
FORWARD = np.array([0.0, 0.0, 1.0])


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def rest_model(skeleton: Skeleton) -> np.ndarray:
    """Model matrices (J, 4, 4) of the rest pose."""
    pose = Pose.rest(skeleton)
    return local_to_model(skeleton, pose.local_matrices().astype(np.float64))


@dataclass(frozen=True, eq=False)
class LegRig:
    skeleton: Skeleton
    hips: int
    upper: np.ndarray  # (2,) [left, right]
    lower: np.ndarray
    foot: np.ndarray
    toes: np.ndarray
    mid_axis_ls: np.ndarray  # (2, 3)
    knee_fwd_ls: np.ndarray  # (2, 3)
    foot_neutral_ms: np.ndarray  # (2, 4)
    foot_length: np.ndarray  # (2,)
    bone_lengths: np.ndarray  # (2, 2)
    ankle_height: np.ndarray  # (2,) ankle above the floor standing flat
    heel_ls: np.ndarray  # (2, 3) in Foot local space
    ball_ls: np.ndarray  # (2, 3)
    body: np.ndarray  # joints that move with the hips (the hips' subtree)
    leg_subtree: tuple[np.ndarray, np.ndarray]  # per side: UpperLeg and every joint below
    lower_subtree: tuple[np.ndarray, np.ndarray]
    foot_subtree: tuple[np.ndarray, np.ndarray]
    rest_ms: np.ndarray  # (J, 4, 4)

    @property
    def leg_length(self) -> np.ndarray:
        return self.bone_lengths.sum(axis=1)

    @staticmethod
    def resolve(skeleton: Skeleton, bones: dict[str, str] | None = None) -> dict[str, int]:
        """Humanoid leg names (plus Hips) -> joint indices; JobError naming what is missing."""
        bones = bones or {}
        out = {}
        for h in ("Hips",) + tuple(f"{s}{b}" for s in SIDES for b in ("UpperLeg", "LowerLeg", "Foot", "Toes")):
            name = bones.get(h, h)
            i = skeleton.find(name)
            if i is None:
                raise JobError(f"rig has no joint {name!r} for the humanoid {h}"
                               + ("" if h in bones else " (map it in the settings' \"bones\")"))
            out[h] = i
        for s in SIDES:
            chain = [out[f"{s}{b}"] for b in ("UpperLeg", "LowerLeg", "Foot", "Toes")]
            for a, b in zip(chain, chain[1:]):
                if int(skeleton.parents[b]) != a:
                    raise JobError(f"{skeleton.names[b]!r} is not a child of {skeleton.names[a]!r}: "
                                   f"the {s.lower()} leg must be a chain UpperLeg > LowerLeg > Foot > Toes")
            p = int(skeleton.parents[chain[0]])
            while p >= 0 and p != out["Hips"]:
                p = int(skeleton.parents[p])
            if p != out["Hips"]:
                raise JobError(f"{skeleton.names[chain[0]]!r} is not below the hips {skeleton.names[out['Hips']]!r}")
        return out

    @classmethod
    def from_skeleton(cls, skeleton: Skeleton, bones: dict[str, str] | None = None,
                      floor: float = 0.0) -> LegRig:
        idx = cls.resolve(skeleton, bones)
        rest = rest_model(skeleton)
        pos = rest[:, :3, 3]
        rot = rest[:, :3, :3] / np.linalg.norm(rest[:, :3, :3], axis=-2, keepdims=True)
        up_, lo_, ft_, to_ = (np.array([idx[f"{s}{b}"] for s in SIDES])
                              for b in ("UpperLeg", "LowerLeg", "Foot", "Toes"))
        hip_p, knee_p, ank_p, toe_p = pos[up_], pos[lo_], pos[ft_], pos[to_]
        thigh = knee_p - hip_p
        shin = ank_p - knee_p
        l0 = np.linalg.norm(thigh, axis=1)
        l1 = np.linalg.norm(shin, axis=1)
        if np.any(l0 < 1e-4) or np.any(l1 < 1e-4):
            raise JobError("rig: a thigh or shin has zero length in the rest pose")
        u = _unit(thigh)
        # the knee's own bend (if the rest pose has one) or the character's forward
        hip_ank = _unit(ank_p - hip_p)
        off = knee_p - hip_p - np.sum((knee_p - hip_p) * hip_ank, axis=1, keepdims=True) * hip_ank
        bent = np.linalg.norm(off, axis=1) > 0.01
        fwd = np.where(bent[:, None], _unit(off), FORWARD)
        if np.any(bent & (np.sum(fwd * FORWARD, axis=1) < 0.0)):
            fwd = np.where((bent & (np.sum(fwd * FORWARD, axis=1) < 0.0))[:, None], FORWARD, fwd)
        knee_fwd = _unit(fwd - np.sum(fwd * u, axis=1, keepdims=True) * u)
        axis_ms = _unit(np.cross(u, knee_fwd))
        mid_axis_ls = np.einsum("kji,kj->ki", rot[lo_], axis_ms)
        knee_fwd_ls = np.einsum("kji,kj->ki", rot[up_], knee_fwd)
        foot_neutral = quat.from_matrix3(rot[ft_])
        d = toe_p - ank_p
        foot_length = np.linalg.norm(d[:, [0, 2]], axis=1)
        if np.any(foot_length < 1e-3):
            raise JobError("rig: the toes are not in front of the ankle in the rest pose")
        ankle_height = ank_p[:, 1] - floor
        heel = ank_p.copy()
        heel[:, 1] = floor
        ball = toe_p.copy()
        ball[:, 1] = floor
        heel_ls = np.einsum("kji,kj->ki", rot[ft_], heel - ank_p)
        ball_ls = np.einsum("kji,kj->ki", rot[ft_], ball - ank_p)
        body = skeleton.descendants(idx["Hips"])
        legs = tuple(skeleton.descendants(int(i)) for i in up_)
        lowers = tuple(skeleton.descendants(int(i)) for i in lo_)
        feet = tuple(skeleton.descendants(int(i)) for i in ft_)
        return cls(skeleton, idx["Hips"], up_, lo_, ft_, to_, mid_axis_ls, knee_fwd_ls, foot_neutral,
                   foot_length, np.stack([l0, l1], axis=1), ankle_height, heel_ls, ball_ls, body, legs, lowers,
                   feet, rest)


@dataclass(frozen=True, eq=False)
class SoleModel:
    """Sample points on the soles: ``points_ls`` (2, P, 3) in the local space of the joint
    ``joint`` (2, P) (a Foot or Toes joint index) they are fixed to.

    ``from_mesh``: the footprint of the mesh vertices that follow a foot (their strongest
    influence is that side's Foot or Toes) and lie within 1.5 cm of the lowest of them in the
    rest pose: a grid of ``along`` x ``across`` points over their heel-to-toe and side extent
    (inset 5 mm), at the lowest height. ``from_boxes``: the same grid over the ankle box
    (centred under the ankle) and the toes box (under the toes joint), at ``ankle_height``
    below the ankle, for rigs without a mesh. Points in front of the toes joint follow Toes.
    """

    points_ls: np.ndarray
    joint: np.ndarray
    heel_back: np.ndarray  # (2,) m behind the ankle (rest pose)
    toe_tip: np.ndarray  # (2,) m in front of the ankle
    width: np.ndarray  # (2,)
    floor: np.ndarray  # (2,) sole height in the rest pose

    @classmethod
    def _grid(cls, rig: LegRig, back, front, xmin, xmax, floor, along=5, across=3) -> SoleModel:
        rest = rig.rest_ms
        pts, jts = [], []
        for k in range(2):
            ank = rest[rig.foot[k], :3, 3]
            toe_z = rest[rig.toes[k], 2, 3] - ank[2]
            zs = np.linspace(-back[k] + 0.005, front[k] - 0.005, along)
            xs = np.linspace(xmin[k] + 0.005, xmax[k] - 0.005, across)
            P = np.array([(ank[0] + x, floor[k], ank[2] + z) for z in zs for x in xs])
            J = np.array([rig.toes[k] if z > toe_z else rig.foot[k] for z in zs for _ in xs])
            m = rest[J]
            R = m[:, :3, :3] / np.linalg.norm(m[:, :3, :3], axis=-2, keepdims=True)
            pts.append(np.einsum("pji,pj->pi", R, P - m[:, :3, 3]))
            jts.append(J)
        return cls(np.stack(pts), np.stack(jts), np.asarray(back, float), np.asarray(front, float),
                   np.asarray(xmax, float) - np.asarray(xmin, float), np.asarray(floor, float))

    @classmethod
    def from_mesh(cls, model, rig: LegRig) -> SoleModel:
        from .skinning import posed_positions

        skel = rig.skeleton
        rest = rig.rest_ms
        backs, fronts, xmins, xmaxs, floors = [], [], [], [], []
        for k in range(2):
            side_joints = {int(rig.foot[k]), int(rig.toes[k])}
            vs = []
            for prim in model.primitives:
                if prim.skin is None:
                    continue
                skin = model.skins[prim.skin]
                strongest = skin.joints[prim.joints[np.arange(len(prim.joints)), np.argmax(prim.weights, axis=1)]]
                sel = np.isin(strongest, list(side_joints))
                if np.any(sel):
                    v = posed_positions(model, prim, rest[None])[0][sel]
                    vs.append(v)
            if not vs:
                raise JobError(f"mesh has no vertices that follow {skel.names[rig.foot[k]]!r}")
            v = np.concatenate(vs)
            low = v[:, 1].min()
            sole = v[v[:, 1] < low + 0.015]
            ank = rest[rig.foot[k], :3, 3]
            backs.append(ank[2] - sole[:, 2].min())
            fronts.append(sole[:, 2].max() - ank[2])
            xmins.append(sole[:, 0].min() - ank[0])
            xmaxs.append(sole[:, 0].max() - ank[0])
            floors.append(low)
        return cls._grid(rig, backs, fronts, xmins, xmaxs, floors)

    @classmethod
    def from_boxes(cls, rig: LegRig, ankle_dims, toes_dims) -> SoleModel:
        rest = rig.rest_ms
        ad, td = np.asarray(ankle_dims, float), np.asarray(toes_dims, float)
        backs, fronts, xmins, xmaxs, floors = [], [], [], [], []
        for k in range(2):
            ank = rest[rig.foot[k], :3, 3]
            toe = rest[rig.toes[k], :3, 3]
            backs.append(0.5 * ad[2])
            fronts.append(toe[2] - ank[2] + 0.5 * td[2])
            half = 0.5 * max(ad[0], td[0])
            xmins.append(-half)
            xmaxs.append(half)
            floors.append(ank[1] - rig.ankle_height[k])
        return cls._grid(rig, backs, fronts, xmins, xmaxs, floors)

    def world_points(self, model_ms: np.ndarray, world: np.ndarray | None = None) -> np.ndarray:
        """(N, 2, P, 3) sole points for model matrices (N, J, 4, 4) (and world (N, 4, 4))."""
        m = model_ms[:, self.joint]  # (N, 2, P, 4, 4)
        p = np.einsum("nkpij,kpj->nkpi", m[..., :3, :3], self.points_ls) + m[..., :3, 3]
        if world is not None:
            p = np.einsum("nij,nkpj->nkpi", world[:, :3, :3], p) + world[:, None, None, :3, 3]
        return p


def same_layout(a: LegRig, b: LegRig) -> bool:
    """Whether two rigs' skeletons have the same joint layout for the foot IK: the same
    parents, hips, leg chains and body (their joints at the same indices), so that one
    FootIK can solve characters of both (each with its own bone lengths, axes and soles)."""
    if a is b:
        return True
    sa, sb = a.skeleton, b.skeleton
    if sa.num_joints != sb.num_joints or not np.array_equal(sa.parents, sb.parents) or a.hips != b.hips:
        return False
    pairs = [(a.upper, b.upper), (a.lower, b.lower), (a.foot, b.foot), (a.toes, b.toes), (a.body, b.body)]
    pairs += list(zip(a.leg_subtree, b.leg_subtree)) + list(zip(a.foot_subtree, b.foot_subtree))
    return all(np.array_equal(x, y) for x, y in pairs)
