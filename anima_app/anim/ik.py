"""Inverse kinematics jobs (ozz-animation style): analytic two-bone IK and aim IK.

Both are batched over any leading axes (characters, legs) and return **corrections**: unit
quaternions (..., 4), xyzw, in the local space of the joint they belong to. The caller
multiplies each into that joint's local rotation, ``local = local * correction``
(``quat.mul(local, correction)``), and refreshes model space from the first corrected joint
down. Nothing is written in place.

``two_bone_ik`` (ozz's ``IKTwoBoneJob``): a start joint (hip, shoulder), a middle joint
(knee, elbow) and an end joint (ankle, wrist), given by their model-space matrices; a
target position and a pole vector (knee / elbow hint: the direction, from the start joint,
the middle joint should point to); the middle joint's bend axis in its own local space
(taken from the rig: a positive rotation about it opens the joint); ``soften`` (1: off;
below 1 the chain starts to slow its extension at ``soften * (l0 + l1)`` so that it never
snaps straight); a twist about the start-target line; a weight 0..1 (corrections are
nlerped with the identity). It returns (start_correction, mid_correction, reached), where
``reached`` says that the end joint now sits on the target: the target is within
[|l0 - l1|, l0 + l1], softening did not move it and the weight is 1.

``aim_ik`` (ozz's ``IKAimJob``): turns one joint so that its ``forward`` axis (local, unit),
offset by ``offset`` (local), points at a target, with its ``up`` axis (local, unit) turned
toward a model-space pole vector. Returns (correction, reached); ``reached`` is False when
the offset puts the target out of aim (the correction is then the identity).

Inputs are validated (``JobError``) unless ``validate=False`` is passed by a caller that
already guarantees them: array shapes, non-finite values, zero-length bones, degenerate
joint matrices, weights and softening outside 0..1, bend / forward / up axes that are not
unit vectors, zero pole vectors. Joint matrices may carry scale (columns are normalised);
they must not shear.
"""

from __future__ import annotations

import numpy as np

from ..errors import JobError
from ..mathx.quat import mul as qmul

_AXIS_TOL = 1e-3  # |len - 1| allowed for unit axes
_EPS = 1e-9


# --------------------------------------------------------------------------------------------
# small batched vector helpers (on (..., 3))
def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def _cross(a, b):
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx), axis=-1)


def _qrot(q, v):
    u = q[..., :3]
    t = 2.0 * _cross(u, v)
    return v + q[..., 3:4] * t + _cross(u, t)


def _from_axis_angle(axis_unit, angle):
    half = 0.5 * angle
    return np.concatenate((axis_unit * np.sin(half)[..., None], np.cos(half)[..., None]), axis=-1)


def _from_axis_cos(axis_unit, cos):
    """Rotation about a unit axis by the angle whose cosine is ``cos`` (in -1..1)."""
    c = np.clip(cos, -1.0, 1.0)
    half_sin = np.sqrt(np.maximum(0.5 * (1.0 - c), 0.0))
    half_cos = np.sqrt(np.maximum(0.5 * (1.0 + c), 0.0))
    return np.concatenate((axis_unit * half_sin[..., None], half_cos[..., None]), axis=-1)


def _from_vectors(a, b):
    """Shortest rotation taking direction a onto direction b (neither needs to be unit).
    Zero vectors give the identity; opposite vectors turn 180 degrees about a perpendicular."""
    na = np.sqrt(_dot(a, a))
    nb = np.sqrt(_dot(b, b))
    ok = (na > _EPS) & (nb > _EPS)
    au = a / np.where(ok, na, 1.0)[..., None]
    bu = b / np.where(ok, nb, 1.0)[..., None]
    d = _dot(au, bu)
    q = np.concatenate((_cross(au, bu), (1.0 + d)[..., None]), axis=-1)
    opposite = ok & (d < -1.0 + 1e-9)
    if np.any(opposite):
        perp = _cross(au, np.array([1.0, 0.0, 0.0]))
        weak = _dot(perp, perp) < 1e-12
        perp = np.where(weak[..., None], _cross(au, np.array([0.0, 1.0, 0.0])), perp)
        q = np.where(opposite[..., None], np.concatenate((perp, np.zeros_like(d)[..., None]), axis=-1), q)
    q = np.where(ok[..., None], q, np.array([0.0, 0.0, 0.0, 1.0]))
    n = np.sqrt(_dot(q, q))
    return q / n[..., None]


def _weighted(q, weight):
    """Sign-fix q to w >= 0 and nlerp it from the identity by ``weight`` (ozz's WeightOutput)."""
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    w = np.asarray(weight, dtype=np.float64)
    if w.ndim == 0 and float(w) >= 1.0:
        return q
    w = w[..., None]
    ident = np.array([0.0, 0.0, 0.0, 1.0])
    r = ident + (q - ident) * w
    return r / np.sqrt(_dot(r, r))[..., None]


def _rotation_part(m):
    """Rotation matrices (..., 3, 3) of affine (..., 4, 4) matrices: columns normalised."""
    r = m[..., :3, :3]
    n = np.sqrt(np.sum(r * r, axis=-2, keepdims=True))
    return r / np.where(n > 0.0, n, 1.0)


def _to_local(rot, v):
    """Rot^T v: a model-space vector (..., 3) into a joint's frame."""
    return np.einsum("...ji,...j->...i", rot, v)


def _to_model(rot, v):
    return np.einsum("...ij,...j->...i", rot, v)


# --------------------------------------------------------------------------------------------
# validation
def _arr(name, x, tail):
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise JobError(f"{name}: not a numeric array ({exc})") from None
    if a.shape[a.ndim - len(tail):] != tail or a.ndim < len(tail):
        raise JobError(f"{name}: expected shape (..., {', '.join(map(str, tail))}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise JobError(f"{name}: has non-finite values (NaN or infinity)")
    return a


def _scalar_field(name, x, lo, hi):
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise JobError(f"{name}: not numeric ({exc})") from None
    if not np.all(np.isfinite(a)):
        raise JobError(f"{name}: has non-finite values")
    if lo is not None and (np.any(a < lo) or np.any(a > hi)):
        bad = a[(a < lo) | (a > hi)].ravel()[0]
        raise JobError(f"{name}: must be within {lo}..{hi}, got {bad}")
    return a


def _unit_axis(name, x):
    a = _arr(name, x, (3,))
    n = np.sqrt(_dot(a, a))
    if np.any(np.abs(n - 1.0) > _AXIS_TOL):
        bad = n[np.abs(n - 1.0) > _AXIS_TOL].ravel()[0]
        raise JobError(f"{name}: must be a unit vector, got length {bad:.6g}")
    return a


def _matrix(name, x):
    m = _arr(name, x, (4, 4))
    cols = np.sqrt(np.sum(m[..., :3, :3] ** 2, axis=-2))
    if np.any(cols < 1e-9):
        raise JobError(f"{name}: degenerate joint matrix (a zero-length axis)")
    return m


def _batch(names_shapes):
    try:
        return np.broadcast_shapes(*[s for _, s in names_shapes])
    except ValueError:
        desc = ", ".join(f"{n} {s}" for n, s in names_shapes)
        raise JobError(f"inputs do not broadcast to one batch shape: {desc}") from None


# --------------------------------------------------------------------------------------------
def two_bone_ik(
    start_ms,
    mid_ms,
    end_ms,
    target_ms,
    pole_ms,
    mid_axis,
    soften=1.0,
    weight=1.0,
    twist_angle=0.0,
    *,
    validate: bool = True,
):
    """Analytic two-bone IK; see the module docstring.

    start_ms, mid_ms, end_ms: (..., 4, 4) model-space joint matrices. target_ms (..., 3),
    pole_ms (..., 3) model space. mid_axis (..., 3) unit, in the middle joint's local space.
    soften, weight in 0..1 and twist_angle (radians) are scalars or (...,) arrays.
    Returns (start_correction (..., 4), mid_correction (..., 4), reached (...) bool).
    """
    if validate:
        start_ms = _matrix("start_ms", start_ms)
        mid_ms = _matrix("mid_ms", mid_ms)
        end_ms = _matrix("end_ms", end_ms)
        target_ms = _arr("target_ms", target_ms, (3,))
        pole_ms = _arr("pole_ms", pole_ms, (3,))
        mid_axis = _unit_axis("mid_axis", mid_axis)
        soften = _scalar_field("soften", soften, 0.0, 1.0)
        weight = _scalar_field("weight", weight, 0.0, 1.0)
        twist_angle = _scalar_field("twist_angle", twist_angle, None, None)
        _batch(
            [
                ("start_ms", start_ms.shape[:-2]),
                ("mid_ms", mid_ms.shape[:-2]),
                ("end_ms", end_ms.shape[:-2]),
                ("target_ms", target_ms.shape[:-1]),
                ("pole_ms", pole_ms.shape[:-1]),
                ("mid_axis", mid_axis.shape[:-1]),
                ("soften", soften.shape),
                ("weight", weight.shape),
                ("twist_angle", twist_angle.shape),
            ]
        )
        l0 = np.linalg.norm(mid_ms[..., :3, 3] - start_ms[..., :3, 3], axis=-1)
        l1 = np.linalg.norm(end_ms[..., :3, 3] - mid_ms[..., :3, 3], axis=-1)
        if np.any(l0 < 1e-6) or np.any(l1 < 1e-6):
            raise JobError("two_bone_ik: zero-length bone (start-mid or mid-end joints coincide)")
        if np.any(np.linalg.norm(pole_ms, axis=-1) < 1e-9):
            raise JobError("pole_ms: zero-length pole vector")
    else:
        start_ms, mid_ms, end_ms = (np.asarray(a, dtype=np.float64) for a in (start_ms, mid_ms, end_ms))
        target_ms, pole_ms, mid_axis = (np.asarray(a, dtype=np.float64) for a in (target_ms, pole_ms, mid_axis))
        soften = np.asarray(soften, dtype=np.float64)
        weight = np.asarray(weight, dtype=np.float64)
        twist_angle = np.asarray(twist_angle, dtype=np.float64)

    rs = _rotation_part(start_ms)  # start joint frame (ss) in model space
    rm = _rotation_part(mid_ms)
    ps = start_ms[..., :3, 3]
    pm = mid_ms[..., :3, 3]
    pe = end_ms[..., :3, 3]
    # 1. everything in start-joint space (ss), so the start correction comes out local
    start_mid = _to_local(rs, pm - ps)
    mid_end = _to_local(rs, pe - pm)
    start_target0 = _to_local(rs, target_ms - ps)
    pole = _to_local(rs, pole_ms)
    mid_axis_ss = _to_local(rs, _to_model(rm, mid_axis))
    l0s = _dot(start_mid, start_mid)
    l1s = _dot(mid_end, mid_end)
    l0 = np.sqrt(l0s)
    l1 = np.sqrt(l1s)
    st0s = _dot(start_target0, start_target0)
    st0 = np.sqrt(st0s)
    chain = l0 + l1
    diff_abs = np.abs(l0 - l1)

    # 2. soften the target (ozz): beyond da = soften * chain the reach approaches the chain
    #    length asymptotically, 1 - (3 / (alpha + 3))^4 of the remaining ds
    da = chain * np.clip(soften, 0.0, 1.0)
    ds = chain - da
    soft = (st0 > da) & (st0 > diff_abs) & (ds > 1e-12)
    alpha = (st0 - da) / np.where(soft, ds, 1.0)
    ratio = (3.0 / (alpha + 3.0)) ** 4
    st_len = np.where(soft, da + ds - ds * ratio, st0)
    start_target = start_target0 * np.where(soft, st_len / np.where(st0 > 0.0, st0, 1.0), 1.0)[..., None]
    sts = st_len * st_len
    reached = (~soft) & (st0 <= chain * (1.0 + 1e-9) + 1e-9) & (st0 >= diff_abs * (1.0 - 1e-9) - 1e-9)
    reached = reached & (np.asarray(weight) >= 1.0)

    # 3. middle joint: the interior angle the target asks for (law of cosines, in its
    #    half-angle form, exact near full extension) against the current one
    st_c = np.clip(st_len, diff_abs, chain)
    half_per = 0.5 * (l0 + l1 + st_c)
    corr = 2.0 * np.arctan2(np.sqrt(np.maximum((half_per - l0) * (half_per - l1), 0.0)),
                            np.sqrt(np.maximum(half_per * (half_per - st_c), 0.0)))
    init = np.arctan2(np.sqrt(np.maximum(_dot(c := _cross(start_mid, mid_end), c), 0.0)), -_dot(start_mid, mid_end))
    bent_side_ref = _cross(start_mid, mid_axis_ss)
    init = np.where(_dot(bent_side_ref, mid_end) < 0.0, -init, init)
    mid_angle = corr - init
    mid_axis_unit = mid_axis / np.sqrt(_dot(mid_axis, mid_axis))[..., None]
    mid_rot = _from_axis_angle(mid_axis_unit, mid_angle)  # local to the middle joint

    # 4. start joint: swing the corrected end onto the target, then turn the chain's plane
    #    about the start-target line so that the middle joint points toward the pole
    mid_axis_ss_unit = mid_axis_ss / np.sqrt(_dot(mid_axis_ss, mid_axis_ss))[..., None]
    mid_end_final = _qrot(_from_axis_angle(mid_axis_ss_unit, mid_angle), mid_end)
    start_end_final = start_mid + mid_end_final
    end_to_target = _from_vectors(start_end_final, start_target)
    ref_n = _cross(start_target, pole)
    joint_n = _qrot(end_to_target, mid_axis_ss)
    ref_l = np.sqrt(_dot(ref_n, ref_n))
    joint_l = np.sqrt(_dot(joint_n, joint_n))
    ok = (sts > 1e-18) & (ref_l > 1e-12) & (joint_l > 1e-12)
    cos_plane = _dot(ref_n, joint_n) / np.where(ok, ref_l * joint_l, 1.0)
    axis = start_target / np.where(sts > 1e-18, np.sqrt(sts), 1.0)[..., None]
    axis_flipped = np.where((_dot(joint_n, pole) < 0.0)[..., None], -axis, axis)
    plane = _from_axis_cos(axis_flipped, cos_plane)
    plane = np.where(ok[..., None], plane, np.array([0.0, 0.0, 0.0, 1.0]))
    start_rot = qmul(plane, end_to_target)
    if np.any(twist_angle != 0.0):
        start_rot = qmul(_from_axis_angle(axis, np.broadcast_to(twist_angle, axis.shape[:-1])), start_rot)

    # 5. weight
    return _weighted(start_rot, weight), _weighted(mid_rot, weight), reached


def aim_ik(
    joint_ms,
    target_ms,
    forward,
    up,
    pole_ms,
    offset=(0.0, 0.0, 0.0),
    twist_angle=0.0,
    weight=1.0,
    *,
    validate: bool = True,
):
    """Aim one joint; see the module docstring.

    joint_ms (..., 4, 4) model-space matrix; target_ms (..., 3), pole_ms (..., 3) model space;
    forward, up (..., 3) unit, joint-local; offset (..., 3) joint-local (where the aim starts,
    e.g. a gun barrel's muzzle relative to the hand). Returns (correction (..., 4) local to
    the joint, reached (...) bool).
    """
    if validate:
        joint_ms = _matrix("joint_ms", joint_ms)
        target_ms = _arr("target_ms", target_ms, (3,))
        forward = _unit_axis("forward", forward)
        up = _unit_axis("up", up)
        pole_ms = _arr("pole_ms", pole_ms, (3,))
        offset = _arr("offset", offset, (3,))
        twist_angle = _scalar_field("twist_angle", twist_angle, None, None)
        weight = _scalar_field("weight", weight, 0.0, 1.0)
        _batch(
            [
                ("joint_ms", joint_ms.shape[:-2]),
                ("target_ms", target_ms.shape[:-1]),
                ("forward", forward.shape[:-1]),
                ("up", up.shape[:-1]),
                ("pole_ms", pole_ms.shape[:-1]),
                ("offset", offset.shape[:-1]),
                ("twist_angle", twist_angle.shape),
                ("weight", weight.shape),
            ]
        )
        if np.any(np.linalg.norm(pole_ms, axis=-1) < 1e-9):
            raise JobError("pole_ms: zero-length pole vector")
    else:
        joint_ms, target_ms, forward, up, pole_ms, offset = (
            np.asarray(a, dtype=np.float64) for a in (joint_ms, target_ms, forward, up, pole_ms, offset)
        )
        twist_angle = np.asarray(twist_angle, dtype=np.float64)
        weight = np.asarray(weight, dtype=np.float64)

    rj = _rotation_part(joint_ms)
    pj = joint_ms[..., :3, 3]
    # 1. target and pole in joint space (js)
    to_target = _to_local(rj, target_ms - pj)
    to_target = np.broadcast_to(to_target, np.broadcast_shapes(to_target.shape, forward.shape, offset.shape))
    r2 = _dot(to_target, to_target)
    pole = _to_local(rj, pole_ms)
    # 2. forward vector moved to the offset: the point where the ray from the offset along
    #    forward meets the sphere of radius |target| about the joint
    ao = _dot(forward, offset)
    ac2 = _dot(offset, offset) - ao * ao
    reached = ac2 <= r2
    ai = np.sqrt(np.maximum(r2 - ac2, 0.0))
    fwd = offset + forward * (ai - ao)[..., None]
    aimable = reached & (r2 > 0.0)
    # 3. swing forward onto the target
    to_rot = _from_vectors(fwd, to_target)
    # 4. turn about the target line so that up leans toward the pole
    up_c = _qrot(to_rot, up)
    ref_n = _cross(pole, to_target)
    joint_n = _cross(up_c, to_target)
    ref_l = np.sqrt(_dot(ref_n, ref_n))
    joint_l = np.sqrt(_dot(joint_n, joint_n))
    ok = (r2 > 0.0) & (ref_l > 1e-12) & (joint_l > 1e-12)
    axis = to_target / np.where(r2 > 0.0, np.sqrt(r2), 1.0)[..., None]
    cos_plane = _dot(joint_n, ref_n) / np.where(ok, ref_l * joint_l, 1.0)
    axis_flipped = np.where((_dot(ref_n, up_c) < 0.0)[..., None], -axis, axis)
    plane = _from_axis_cos(axis_flipped, cos_plane)
    plane = np.where(ok[..., None], plane, np.array([0.0, 0.0, 0.0, 1.0]))
    rot = qmul(plane, to_rot)
    if np.any(twist_angle != 0.0):
        rot = qmul(_from_axis_angle(axis, np.broadcast_to(twist_angle, axis.shape[:-1])), rot)
    rot = np.where(aimable[..., None], rot, np.array([0.0, 0.0, 0.0, 1.0]))
    return _weighted(rot, weight), reached
