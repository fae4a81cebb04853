"""The authored characters (anima_app.assets.characters): skeleton, mesh, weights, clips,
and the measured figures (stance-foot slide, knee / elbow sections, skirt stretch).

The four characters are built once per session (a few seconds each)."""

from __future__ import annotations

import numpy as np
import pytest

from anima_app.anim.clip import sample_clip, sample_curve
from anima_app.anim.humanoid import BONE_NAMES, HUMANOID_BONES
from anima_app.anim.pose import local_to_model
from anima_app.assets.characters import measure
from anima_app.assets.characters.clips import CLIP_NAMES, LOCOMOTION
from anima_app.assets.characters.clips.kit import LegRig
from anima_app.assets.characters.props import barrel_axis
from anima_app.assets.characters.roster import CHARACTERS
from anima_app.mathx import quat

NAMES = tuple(CHARACTERS)


@pytest.fixture(scope="session")
def built(built_characters):
    return built_characters


def _model_mats(b, clip, t):
    sk = b.mesh.rig.skeleton
    return local_to_model(sk, sample_clip(clip, sk, np.atleast_1d(t)).local_matrices())


# --------------------------------------------------------------------------- skeleton
@pytest.mark.parametrize("name", NAMES)
def test_skeleton_is_the_49_bone_humanoid(built, name):
    sk = built[name].model.skeleton
    assert sk.num_joints == 49 and sk.names == BONE_NAMES
    parents = dict(HUMANOID_BONES)
    for i, n in enumerate(sk.names):
        p = parents[n]
        assert (sk.parents[i] == -1) if p is None else (sk.names[sk.parents[i]] == p)
    assert np.allclose(sk.rest_rotations, [0, 0, 0, 1])
    skin = built[name].model.skins[0]
    assert list(skin.joints) == list(range(49))


@pytest.mark.parametrize("name", NAMES)
def test_rest_pose_conventions(built, name):
    """Feet on y = 0, +Y up, facing +Z, metres, root (Hips) at the centre of gravity."""
    b = built[name]
    cm, rig = b.mesh, b.mesh.rig
    H = CHARACTERS[name].proportions.height
    P = cm.positions
    assert abs(P[:, 1].min()) < 1e-6  # soles on the ground
    head = cm.part_mask("head")
    assert abs(P[head, 1].max() - H) < 0.02  # the skull's top at the stated height
    assert 1.55 < H < 1.9
    nose = cm.part_mask("nose")
    assert P[nose, 2].max() > P[head, 2].max() - 0.005  # the nose is the front of the head
    toes = rig.p("LeftToes")
    assert toes[2] > rig.p("LeftFoot")[2] + 0.08  # toes point +Z
    assert rig.p("LeftUpperLeg")[0] > 0 and rig.p("LeftHand")[0] > 0  # the character's left is +X
    hips = rig.p("Hips")
    body = ~cm.part_mask("hat")
    assert abs(hips[1] - P[body, 1].mean()) < 0.12 * H  # roughly the centre of mass
    assert abs(hips[0]) < 1e-9 and abs(hips[2]) < 0.02


# --------------------------------------------------------------------------- mesh
def test_player_triangle_budget_and_parts(built):
    cm = built["cowboy"].mesh
    assert 2000 <= cm.num_triangles <= 8000
    parts = set(p.split("#")[0] for p in cm.part_vertices)
    for need in ("hat_crown", "hat_brim", "hat_band", "shirt", "vest", "star", "belt", "buckle", "pelvis",
                 "trouser_L", "trouser_R", "bootshaft_L", "bootfoot_L", "heel_L", "heel_R", "head", "nose",
                 "neck", "moustache_L", "eye_L", "eye_R", "barrel_R", "grip_R", "cylinder_L"):
        assert need in parts, need
    for side in "LR":
        for f in ("Thumb", "Index", "Middle", "Little"):
            assert f"finger_{f}_{side}" in parts
    # the hat's brim is wider than the crown, the star sits on the vest's left (+X) chest
    P = cm.positions
    brim, crown = cm.part_mask("hat_brim"), cm.part_mask("hat_crown")
    assert np.ptp(P[brim, 0]) > 1.6 * np.ptp(P[crown, 0])
    star = cm.part_mask("star")
    assert P[star, 0].mean() > 0.04 and P[star, 2].mean() > P[cm.part_mask("vest"), 2].max() - 0.02


@pytest.mark.parametrize("name", NAMES)
def test_mesh_is_well_formed(built, name):
    cm = built[name].mesh
    assert 2000 <= cm.num_triangles <= 8000
    tri = cm.indices.reshape(-1, 3)
    P = cm.positions.astype(np.float64)
    area = 0.5 * np.linalg.norm(np.cross(P[tri[:, 1]] - P[tri[:, 0]], P[tri[:, 2]] - P[tri[:, 0]]), axis=1)
    assert area.min() > 1e-9  # no degenerate triangles
    assert np.allclose(np.linalg.norm(cm.normals, axis=1), 1.0, atol=1e-5)
    assert np.all((cm.colors >= 0) & (cm.colors <= 1))
    # closed parts enclose positive volume: their faces point outward
    for b in cm.blocks:
        if b.part in ("head", "bootfoot_L", "trouser_L", "sleeve_R", "hat_crown", "star"):
            a0, n0 = cm.part_vertices[b.part]
            t = cm.part_tris(b.part)
            vol = np.einsum("ij,ij->i", P[t[:, 0]], np.cross(P[t[:, 1]], P[t[:, 2]])).sum() / 6.0
            assert vol > 0, b.part


def test_characters_differ(built):
    heights = {n: CHARACTERS[n].proportions.height for n in NAMES}
    assert heights["oldman"] < heights["cowboy"] and heights["townswoman"] < heights["cowboy"]
    hats = {n: CHARACTERS[n].outfit.hat for n in NAMES}
    assert len({(h.kind, h.color) for h in hats.values()}) == 4
    assert "skirt" in built["townswoman"].mesh.part_vertices and "bandana" in built["bandit"].mesh.part_vertices
    assert max(hats["bandit"].color) < 0.15  # a dark hat
    assert CHARACTERS["oldman"].proportions.stoop_deg > 0
    uc_z = {n: built[n].mesh.rig.p("Neck")[2] for n in NAMES}
    assert uc_z["oldman"] > uc_z["cowboy"] + 0.03  # stooped


# --------------------------------------------------------------------------- weights
@pytest.mark.parametrize("name", NAMES)
def test_weights_normalised_and_at_most_four(built, name):
    cm = built[name].mesh
    w = cm.weights
    assert w.shape[1] == 4 and w.dtype == np.float32 and np.all(w >= 0)
    assert np.abs(w.sum(axis=1, dtype=np.float64) - 1.0).max() < 1e-6
    assert np.all(cm.joints[w == 0] == 0)  # unused slots: joint 0, weight 0
    assert cm.joints.max() < 49


@pytest.mark.parametrize("name", NAMES)
def test_rigid_parts_follow_one_bone(built, name):
    cm = built[name].mesh
    sk = cm.rig.skeleton
    rigid = {"hat_crown": "Head", "hat_brim": "Head", "hat_band": "Head", "star": "UpperChest",
             "bonnet": "Head", "eye_L": "LeftEye", "grip_R": "RightHand", "barrel_L": "LeftHand"}
    found = 0
    for part, bone in rigid.items():
        if part not in cm.part_vertices:
            continue
        found += 1
        a, n = cm.part_vertices[part]
        w, j = cm.weights[a:a + n], cm.joints[a:a + n]
        assert np.all(w[:, 0] == 1.0) and np.all(w[:, 1:] == 0.0), part
        assert np.all(j[:, 0] == sk.index(bone)), part
    assert found >= 2


def test_part_aware_weights(built):
    """Fingers only pull their own finger and hand; trouser legs only hips and that leg."""
    cm = built["cowboy"].mesh
    sk = cm.rig.skeleton
    for side, other in (("L", "Right"), ("R", "Left")):
        s = "Left" if side == "L" else "Right"
        a, n = cm.part_vertices[f"trouser_{side}"]
        used = {sk.names[j] for j, w in zip(cm.joints[a:a + n].ravel(), cm.weights[a:a + n].ravel()) if w > 0}
        assert used <= {"Hips", f"{s}UpperLeg", f"{s}LowerLeg"}, used
        a, n = cm.part_vertices[f"finger_Index_{side}"]
        used = {sk.names[j] for j, w in zip(cm.joints[a:a + n].ravel(), cm.weights[a:a + n].ravel()) if w > 0}
        assert used <= {f"{s}Hand", f"{s}IndexProximal", f"{s}IndexIntermediate", f"{s}IndexDistal"}, used
        assert f"{s}IndexDistal" in used
        del other


def test_smooth_weights_blend_across_joints(built):
    """At the knee's joint loop the thigh and the shin share the weight; at the second
    supporting loops each side the leg follows one bone."""
    cm = built["cowboy"].mesh
    sk = cm.rig.skeleton
    a, n = cm.part_vertices["trouser_L"]
    blk = next(b for b in cm.blocks if b.part == "trouser_L")
    N, js = blk.meta["ring_size"], blk.meta["joint_station"]
    W = np.zeros((n, 49))
    for k in range(4):
        np.add.at(W, (np.arange(n), cm.joints[a:a + n, k].astype(int)), cm.weights[a:a + n, k])
    ring = lambda r: W[r * N:(r + 1) * N]  # noqa: E731
    ul, ll = sk.index("LeftUpperLeg"), sk.index("LeftLowerLeg")
    assert np.all(np.abs(ring(js)[:, ul] - 0.5) < 0.2) and np.all(np.abs(ring(js)[:, ll] - 0.5) < 0.2)
    assert np.all(ring(js - 1)[:, ul] > 0.7) and np.all(ring(js + 1)[:, ll] > 0.7)  # a smooth ramp
    assert np.all(ring(js - 1)[:, ll] > 0.02) and np.all(ring(js + 1)[:, ul] > 0.02)
    assert np.all(ring(js - 2)[:, ul] > 0.98) and np.all(ring(js + 2)[:, ll] > 0.98)


# --------------------------------------------------------------------------- sections
@pytest.mark.parametrize("name", NAMES)
def test_knee_and_elbow_keep_their_section_at_120_degrees(built, name):
    secs = measure.limb_sections(built[name].mesh)
    assert "elbow" in secs
    if name != "townswoman":  # her knees are under the skirt: no knee geometry
        assert "knee" in secs
    for limb, rows in secs.items():
        slices = [r for r in rows if r[0] != "joint"]
        assert len(slices) == 4
        for where, d, a0, _, ratio in slices:
            assert a0 > 0.002 if limb == "knee" else a0 > 0.001
            assert 0.75 <= ratio <= 1.25, (name, limb, where, d, ratio)


def test_sections_would_catch_a_collapse(built):
    """The measurement is sensitive: with the knee bent the other way (hyper-extension
    through the thigh, an impossible pose) or rigid weights, the figures move."""
    cm = built["cowboy"].mesh
    P = cm.positions.astype(np.float64)
    a, n = cm.part_vertices["trouser_L"]
    blk = next(b for b in cm.blocks if b.part == "trouser_L")
    N, R = blk.meta["ring_size"], blk.meta["rings"]
    knee = cm.rig.p("LeftLowerLeg")
    # squash the rest tube to half its width around the knee: the slice must see it
    Q = P[a:a + n].copy()
    m = np.abs(Q[:, 1] - knee[1]) < 0.06
    Q[m, 2] = knee[2] + (Q[m, 2] - knee[2]) * 0.5
    full = measure.tube_section(P[a:a + n], N, R, knee, np.array([0.0, -1.0, 0.0]), 7, 1)
    squashed = measure.tube_section(Q, N, R, knee, np.array([0.0, -1.0, 0.0]), 7, 1)
    assert 0.45 < squashed / full < 0.55


# --------------------------------------------------------------------------- clips
@pytest.mark.parametrize("name", NAMES)
def test_clip_set(built, name):
    m = built[name].model
    assert tuple(c.name for c in m.clips) == CLIP_NAMES
    frames = {"StandingStill": 21, "Idle": 251, "Walk": 72, "AimRight": 41, "AimLeft": 41}
    for c in m.clips:
        F = max(len(t.times) for t in c.tracks)
        assert c.extras["frames"] == F
        if c.name in frames:
            assert F == frames[c.name], c.name
        assert c.frame_rate and abs(c.duration - (F - 1) / c.frame_rate) < 1e-9
        assert all(t.interpolation == "CUBICSPLINE" for t in c.tracks)
        assert all(k.interpolation == "CUBICSPLINE" for k in c.curves)
        assert c.cyclic == (c.name != "Jump")
        assert (c.nominal_speed > 0) == (c.name in LOCOMOTION)
        if c.name in LOCOMOTION:
            assert set(c.curve_names) == {"IKLeftFootWeight", "IKRightFootWeight"}
        else:
            assert c.curves == ()


@pytest.mark.parametrize("name", NAMES)
def test_cyclic_clips_close_smoothly(built, name):
    """A cyclic clip's last frame equals its first, and its motion is smooth through the
    seam (tangents wrap around)."""
    for c in built[name].model.clips:
        if not c.cyclic:
            continue
        for t in c.tracks:
            v = t.values
            same = np.allclose(v[0], v[-1]) or (t.path == "rotation" and np.allclose(v[0], -v[-1]))
            assert same, (c.name, t.joint, t.path)
            tin, tout = t.in_tangents[0], t.out_tangents[-1]
            assert np.allclose(tin, tout) or np.allclose(tin, -tout)
        dt = 1e-4
        a = sample_clip(c, built[name].model.skeleton, [c.duration - dt, c.duration])
        b = sample_clip(c, built[name].model.skeleton, [0.0, dt])
        va = quat.align_to(a.rotations[1], a.rotations[0]) - a.rotations[0]
        vb = quat.align_to(b.rotations[1], b.rotations[0]) - b.rotations[0]
        vb = vb * np.sign(np.sum(a.rotations[1] * b.rotations[0], axis=-1, keepdims=True))
        assert np.abs(va - vb).max() < 2e-3 * max(1.0, np.abs(va).max() / dt * dt), c.name


def test_tangents_are_smooth_across_keys(built):
    """Bezier tangents: the sampled curve's slope is continuous at the keys (no kinks),
    unlike LINEAR keys."""
    c = built["cowboy"].model.clip("Walk")
    tr = next(t for t in c.tracks if t.path == "translation")
    from anima_app.anim.clip import sample_track
    k = 20
    t0 = tr.times[k]
    e = 1e-5
    left = (sample_track(tr, [t0])[0] - sample_track(tr, [t0 - e])[0]) / e
    right = (sample_track(tr, [t0 + e])[0] - sample_track(tr, [t0])[0]) / e
    assert np.allclose(left, right, atol=1e-3)
    assert np.allclose(right, tr.out_tangents[k], atol=1e-3)


@pytest.mark.parametrize("name", NAMES)
def test_clips_play_in_place(built, name):
    for c in built[name].model.clips:
        tr = next(t for t in c.tracks if t.path == "translation" and t.joint == 0)
        xz = tr.values[:, [0, 2]]
        assert np.abs(xz).max() < 0.06, c.name


def test_nominal_speeds_match_the_speed_zones(built):
    walk = {n: built[n].model.clip("Walk").nominal_speed for n in NAMES}
    assert abs(walk["oldman"] - 0.6) < 0.1
    assert abs(walk["townswoman"] - 1.4) < 0.1 and abs(walk["cowboy"] - 1.4) < 0.1
    assert abs(walk["bandit"] - 2.2) < 0.15
    for n in NAMES:
        m = built[n].model
        assert m.clip("Run").nominal_speed > 1.5 * walk[n]
        for c in ("StandingStill", "Idle", "AimRight", "AimLeft", "Jump", "Fall"):
            assert m.clip(c).nominal_speed == 0.0


@pytest.mark.parametrize("name", NAMES)
def test_foot_weight_curves(built, name):
    """0 while a foot is planted, 1 at its highest, and they are the ankle's height."""
    b = built[name]
    for cname in LOCOMOTION:
        c = b.model.clip(cname)
        t = np.linspace(0, c.duration, 500)
        M = _model_mats(b, c, t)
        for side in ("Left", "Right"):
            w = sample_curve(c.curve(f"IK{side}FootWeight"), t)
            assert w.min() >= -1e-9 and abs(w.max() - 1.0) < 0.02, (cname, side)
            assert (w < 1e-3).mean() > 0.05  # a planted stretch
            y = M[:, b.mesh.rig.skeleton.index(f"{side}Foot"), 1, 3]
            assert t[np.argmax(w)] == pytest.approx(t[np.argmax(y)], abs=c.duration * 0.03)
            assert np.corrcoef(w, y)[0, 1] > 0.97


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("clip", LOCOMOTION)
def test_planted_foot_does_not_slide(built, name, clip):
    """Played at its nominal speed, a planted foot moves less than 1 cm in the world."""
    slide = measure.foot_slide(built[name].mesh, built[name].model.clip(clip))
    for side, (worst, frac) in slide.items():
        assert frac > 0.05
        assert worst < 0.01, (name, clip, side, worst)


def test_slide_measure_sees_a_wrong_speed(built):
    """Played too fast, the same clip's feet slide: the measurement is not trivially 0."""
    import dataclasses
    b = built["cowboy"]
    c = b.model.clip("Walk")
    fast = dataclasses.replace(c, nominal_speed=c.nominal_speed * 1.2)
    worst = max(v[0] for v in measure.foot_slide(b.mesh, fast).values())
    assert worst > 0.03


@pytest.mark.parametrize("name", NAMES)
def test_feet_meet_the_ground(built, name):
    """In every locomotion clip the boots never sink below the ground, and touch it (within
    5 mm) whenever a foot is planted."""
    b = built[name]
    cm = b.mesh
    for cname in LOCOMOTION:
        c = b.model.clip(cname)
        t = np.linspace(0, c.duration, 60)
        M = _model_mats(b, c, t)
        for side in "LR":
            mask = cm.part_mask(f"bootfoot_{side}") | cm.part_mask(f"heel_{side}")
            P = measure.skin(cm, M, mask)
            low = P[..., 1].min(axis=1)
            assert low.min() > -0.005, (cname, side, low.min())
            w = sample_curve(c.curve(f"IK{'Left' if side == 'L' else 'Right'}FootWeight"), t)
            assert np.all(np.abs(low[w < 1e-3]) < 0.005), cname


def test_walk_is_a_walk(built):
    """Heel strike, roll, toe-off, a bending swing knee, arms against legs, hips that bob
    and turn, a head that holds still: measured on the cowboy's Walk."""
    b = built["cowboy"]
    c = b.model.clip("Walk")
    sk = b.mesh.rig.skeleton
    t = np.linspace(0, c.duration, 300)
    pose = sample_clip(c, sk, t)
    M = local_to_model(sk, pose.local_matrices())
    hips_y = M[:, 0, 1, 3]
    assert 0.02 < np.ptp(hips_y) < 0.07  # vertical bob
    # two bobs per cycle: the hips' height has two maxima
    hy = np.concatenate((hips_y, hips_y[:1]))
    peaks = np.sum((hy[1:-1] > hy[:-2]) & (hy[1:-1] >= hy[2:]))
    assert peaks == 2
    yaw = np.degrees(np.arctan2(M[:, 0, 0, 2], M[:, 0, 2, 2]))
    assert np.ptp(yaw) > 6.0  # the pelvis turns
    chest = sk.index("UpperChest")
    cyaw = np.degrees(np.arctan2(M[:, chest, 0, 2], M[:, chest, 2, 2]))
    assert np.corrcoef(yaw, cyaw)[0, 1] < -0.5  # the shoulders counter-rotate
    head = sk.index("Head")
    hyaw = np.degrees(np.arctan2(M[:, head, 0, 2], M[:, head, 2, 2]))
    assert np.ptp(hyaw) < 0.5 * np.ptp(yaw)  # the gaze holds
    # the swing knee bends (> 45 degrees), the stance knee stays fairly straight
    ul, ll = sk.index("LeftUpperLeg"), sk.index("LeftLowerLeg")
    knee = np.degrees(quat.angle_between(pose.rotations[:, ll], quat.identity((t.size,))))
    assert knee.max() > 45.0 and knee.min() < 20.0
    # heel strike (toes up) and toe-off (heel up): the foot's pitch range
    foot = sk.index("LeftFoot")
    fwd = M[:, foot, :3, 2]
    pitch = np.degrees(np.arcsin(np.clip(fwd[:, 1], -1, 1)))
    assert pitch.max() > 10.0 and pitch.min() < -35.0
    # arms swing against the legs: the left hand forward when the left foot is back
    hand = sk.index("LeftHand")
    hand_z = M[:, hand, 2, 3]
    foot_z = M[:, foot, 2, 3]
    assert np.corrcoef(hand_z, foot_z)[0, 1] < -0.7
    assert np.ptp(hand_z) > 0.15
    del ul


def test_old_man_walks_slower_and_stiffer(built):
    def ranges(n):
        b = built[n]
        c = b.model.clip("Walk")
        sk = b.mesh.rig.skeleton
        t = np.linspace(0, c.duration, 200)
        pose = sample_clip(c, sk, t)
        M = local_to_model(sk, pose.local_matrices())
        knee = np.degrees(quat.angle_between(pose.rotations[:, sk.index("LeftLowerLeg")],
                                             quat.identity((t.size,))))
        hand_z = M[:, sk.index("LeftHand"), 2, 3]
        return np.ptp(knee), np.ptp(hand_z), c.duration
    ko, ho, to = ranges("oldman")
    kc, hc, tc = ranges("cowboy")
    assert ko < kc and ho < 0.7 * hc and to > tc


@pytest.mark.parametrize("clip", ("WalkBackward", "StrafeLeft", "StrafeRight"))
def test_directional_clips_are_real_gaits(built, clip):
    """Backward and sideways walks move the planted feet the right way, land differently
    (toes first backward), and are not the forward walk reversed."""
    b = built["cowboy"]
    c = b.model.clip(clip)
    d = np.array(c.extras["direction"], dtype=np.float64)
    t = np.linspace(0, c.duration, 400)
    M = _model_mats(b, c, t)
    sk = b.mesh.rig.skeleton
    foot = sk.index("LeftFoot")
    w = sample_curve(c.curve("IKLeftFootWeight"), t)
    planted = w < 1e-3
    p = M[:, foot, :3, 3][:, [0, 2]]
    v = np.gradient(p, t, axis=0)[planted]
    # a planted foot slides backward against the direction of travel at the clip's speed
    assert np.allclose(v @ d, -c.nominal_speed, atol=0.02)
    expect = {"WalkBackward": (0, -1), "StrafeLeft": (1, 0), "StrafeRight": (-1, 0)}[clip]
    assert tuple(np.round(d).astype(int)) == expect
    if clip == "WalkBackward":
        fwd = M[:, foot, :3, 2]
        pitch = np.degrees(np.arcsin(np.clip(fwd[:, 1], -1, 1)))
        # just after the landing at t = 0 the toes are down (heel up): toe strike
        assert pitch[t < 0.03 * c.duration].mean() < -5.0
    # the feet never cross in a sidestep
    if clip.startswith("Strafe"):
        gap = M[:, sk.index("LeftFoot"), 0, 3] - M[:, sk.index("RightFoot"), 0, 3]
        assert gap.min() > 0.09


def test_aim_points_the_revolver_forward(built):
    for name in ("cowboy", "bandit"):
        b = built[name]
        sk = b.mesh.rig.skeleton
        for side in ("Right", "Left"):
            c = b.model.clip(f"Aim{side}")
            M = _model_mats(b, c, np.linspace(0, c.duration, 9))
            hand = sk.index(f"{side}Hand")
            muzzle0, axis0 = barrel_axis(b.mesh.rig, side)
            R = M[:, hand, :3, :3]
            axis = R @ axis0
            assert np.all(axis[:, 2] > np.cos(np.radians(3.0))), (name, side)
            shoulder = M[:, sk.index(f"{side}UpperArm"), :3, 3]
            wrist = M[:, hand, :3, 3]
            assert np.all(wrist[:, 2] - shoulder[:, 2] > 0.4)  # the arm reaches forward
            assert np.all(np.abs(wrist[:, 1] - shoulder[:, 1]) < 0.12)  # raised to shoulder height
            # breathing sway: small but not frozen
            assert 1e-4 < np.ptp(wrist, axis=0).max() < 0.02


@pytest.mark.parametrize("name", NAMES)
def test_idle_breathes_shifts_and_looks(built, name):
    b = built[name]
    c = b.model.clip("Idle")
    sk = b.mesh.rig.skeleton
    t = np.linspace(0, c.duration, 250)
    M = _model_mats(b, c, t)
    assert np.ptp(M[:, 0, 0, 3]) > 0.02  # weight shift from foot to foot
    head = sk.index("Head")
    yaw = np.degrees(np.arctan2(M[:, head, 0, 2], M[:, head, 2, 2]))
    assert yaw.max() > 15.0  # a look to the side
    for side in ("Left", "Right"):  # with the feet planted
        f = M[:, sk.index(f"{side}Foot"), :3, 3]
        assert np.ptp(f, axis=0).max() < 1e-4
    still = b.model.clip("StandingStill")
    S = _model_mats(b, still, np.linspace(0, still.duration, 5))
    assert np.ptp(S[:, :, :3, 3], axis=0).max() < 1e-9


def test_jump_and_fall_are_airborne_poses(built):
    b = built["cowboy"]
    sk = b.mesh.rig.skeleton
    for cname in ("Jump", "Fall"):
        c = b.model.clip(cname)
        M = _model_mats(b, c, np.linspace(0, c.duration, 5))
        knee = M[:, sk.index("LeftLowerLeg"), :3, 3]
        hip = M[:, sk.index("LeftUpperLeg"), :3, 3]
        assert np.all(knee[:, 2] - hip[:, 2] > -0.02)  # knees come forward
    j = b.model.clip("Jump")
    M = _model_mats(b, j, [0.0, j.duration * 0.5])
    lifts = M[:, sk.index("LeftFoot"), 1, 3] - M[:, 0, 1, 3]
    assert lifts[1] > lifts[0] + 0.15  # the tuck draws the feet up


# --------------------------------------------------------------------------- skirt
def test_skirt_does_not_tear_when_she_walks(built):
    cm = built["townswoman"].mesh
    for cname in ("Walk", "WalkBackward", "StrafeLeft", "StrafeRight"):
        s = measure.skirt_stretch(cm, built["townswoman"].model.clip(cname))
        assert s["triangles"] > 200
        assert s["max_edge_ratio"] <= 1.5, (cname, s)
        assert s["min_edge_ratio"] > 0.3, (cname, s)
        assert s["inverted_triangles"] == 0, (cname, s)


def test_leg_rig_geometry(built):
    rig = built["cowboy"].mesh.rig
    leg = LegRig(rig, "Left")
    assert 0.38 < leg.L1 < 0.46 and 0.38 < leg.L2 < 0.46
    assert leg.heel_local[2] < 0 < leg.ball_local[2]


@pytest.mark.parametrize("name", ("cowboy", "bandit"))
def test_revolvers_stay_clear_of_the_legs(built, name):
    """In every clip the guns in the hands keep out of the thighs and shins (capsules
    around the leg bones, a little fatter than the trousers)."""
    b = built[name]
    cm, sk = b.mesh, b.mesh.rig.skeleton
    gun = np.zeros(cm.positions.shape[0], dtype=bool)
    for part in cm.part_vertices:
        if part.split("_")[0] in ("barrel", "cylinder", "gunframe", "grip", "hammer", "guard"):
            gun |= cm.part_mask(part)
    assert gun.sum() > 50
    for c in b.model.clips:
        t = np.linspace(0, c.duration, 24)
        M = _model_mats(b, c, t)
        P = measure.skin(cm, M, gun)
        for side in ("Left", "Right"):
            capsules = ((f"{side}UpperLeg", f"{side}LowerLeg", 0.095), (f"{side}LowerLeg", f"{side}Foot", 0.075))
            for top, bottom, r in capsules:
                a = M[:, sk.index(top), :3, 3][:, None]
                ab = M[:, sk.index(bottom), :3, 3][:, None] - a
                s = np.clip(np.sum((P - a) * ab, -1) / np.sum(ab * ab, -1), 0.0, 1.0)
                d = np.linalg.norm(P - a - s[..., None] * ab, axis=-1)
                assert d.min() > r, (name, c.name, side, top, float(d.min()))
