"""GLB writer: round trips (ours and third-party models) and the Khronos validator's verdict."""

from __future__ import annotations

import numpy as np
import pytest
from gltf_checks import assert_model_safe, model_size, shared_assets

from anima_app.anim.clip import Clip, CurveTrack, Track, sample_clip, sample_curve
from anima_app.anim.pose import Pose, local_to_model
from anima_app.anim.skeleton import Skeleton
from anima_app.anim.skinning import pose_model, posed_positions
from anima_app.assets.gltf import load_gltf, merge_animations, write_glb
from anima_app.assets.model import Material, Model, Primitive, Skin
from anima_app.errors import AssetError, JobError
from anima_app.mathx import quat, transform

F32 = dict(rtol=1e-6, atol=1e-6)


def _skeleton() -> Skeleton:
    return Skeleton(
        names=("Root", "Hips", "Spine", "LeftLeg"),
        parents=np.array([-1, 0, 1, 1]),
        rest_translations=np.array([[0, 0, 0], [0, 1.0, 0.1], [0, 0.3, 0], [0.1, -0.05, 0]]),
        rest_rotations=quat.from_euler_xyz(np.array([0.0, 0.1, 0.0, 0.2]), np.array([0.0, 0.0, 0.3, 0.0]),
                                           np.zeros(4)),
        rest_scales=np.array([[1, 1, 1], [1, 1, 1], [1, 1.2, 1], [1, 1, 1.0]]),
    )


def authored_model() -> Model:
    """A small character with everything the writer stores."""
    skel = _skeleton()
    world = local_to_model(skel, Pose.rest(skel).local_matrices().astype(np.float64))
    joints = np.array([1, 2, 3], dtype=np.int32)
    skin = Skin(name="body", joints=joints, inverse_bind=transform.inverse_affine(world[joints]),
                skeleton_root=1)
    rng = np.random.default_rng(3)
    V = 24
    pos = rng.uniform(-0.5, 0.5, (V, 3)).astype(np.float32) + np.float32([0, 1.2, 0])
    nrm = rng.normal(size=(V, 3))
    nrm = (nrm / np.linalg.norm(nrm, axis=1, keepdims=True)).astype(np.float32)
    jts = np.zeros((V, 4), np.uint16)
    jts[:, 0] = rng.integers(0, 3, V)
    jts[:, 1] = (jts[:, 0] + 1) % 3
    w = np.zeros((V, 4), np.float32)
    w[:, 0] = rng.uniform(0.5, 1.0, V)
    w[:, 1] = 1.0 - w[:, 0]
    w[:4, 1] = 0.0  # single-influence vertices
    w[:4, 0] = 1.0
    jts[:4, 1] = 0
    body = Primitive(name="body", node=0, positions=pos, indices=np.arange(V, dtype=np.uint32),
                     normals=nrm, uvs=rng.uniform(0, 1, (V, 2)).astype(np.float32),
                     colors=rng.uniform(0, 1, (V, 4)).astype(np.float32), joints=jts, weights=w, skin=0,
                     material=0)
    hat = Primitive(name="hat", node=2, positions=pos[:6] * 0.2, indices=np.arange(6, dtype=np.uint32),
                    colors=np.tile(np.float32([0.8, 0.1, 0.1, 1.0]), (6, 1)), material=1)
    image = (rng.uniform(0, 255, (4, 8, 4))).astype(np.uint8)
    mats = (Material("skin", np.float32([1, 0.9, 0.8, 1]), texture=0, double_sided=True),
            Material("hat", np.float32([0.5, 0.2, 0.2, 0.5]), alpha_mode="BLEND"))
    t = np.array([0.0, 0.4, 0.8, 1.2])
    rots = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.5, -0.3, 0.0]))
    walk = Clip(
        name="Walking",
        tracks=(
            Track(joint=2, path="rotation", interpolation="CUBICSPLINE", times=t, values=rots,
                  in_tangents=rng.normal(scale=0.1, size=(4, 4)),
                  out_tangents=rng.normal(scale=0.1, size=(4, 4))),
            Track(joint=1, path="translation", interpolation="LINEAR", times=t,
                  values=np.array([[0, 1.0, 0.1], [0, 0.95, 0.1], [0, 1.0, 0.1], [0, 0.95, 0.1]])),
            Track(joint=3, path="scale", interpolation="STEP", times=t[:3],
                  values=[[1, 1, 1], [1.1, 1, 1], [1, 1, 1]]),
        ),
        curves=(
            CurveTrack("IKLeftFootWeight", "LINEAR", t, np.array([0.0, 1.0, 0.0, 0.5])),
            CurveTrack("IKRightFootWeight", "CUBICSPLINE", t, np.array([1.0, 0.0, 1.0, 0.0]),
                       in_tangents=np.array([0.0, 1.0, -1.0, 0.0]),
                       out_tangents=np.array([0.5, 0.0, 0.0, 0.2])),
        ),
        frame_rate=30.0, cyclic=True, nominal_speed=1.4, extras={"source": "test", "loop": [0, 1.2]},
    )
    idle = Clip(name="Idle", tracks=(
        Track(joint=1, path="rotation", interpolation="LINEAR", times=np.array([0.5, 1.0, 2.0]),
              values=quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.2, 0.0]))),),
        curves=(CurveTrack("IKLeftFootWeight", "STEP", np.array([0.0, 1.0]), np.array([0.0, 1.0])),))
    return Model(name="authored", skeleton=skel, skins=(skin,), primitives=(body, hat), clips=(walk, idle),
                 materials=mats, images=(image,),
                 extras={"humanoid": {"Hips": "Hips", "Spine": "Spine"}, "v": 1})


def _same_quat(a, b):
    d = np.abs(np.sum(np.asarray(a) * np.asarray(b), axis=-1))
    np.testing.assert_allclose(d, 1.0, atol=1e-6)


def test_round_trip_authored(tmp_path):
    m = authored_model()
    path = write_glb(m, tmp_path / "authored.glb")
    back = load_gltf(path)
    assert back.warnings == ()
    assert_model_safe(back)
    J = m.skeleton.num_joints
    sb = back.skeleton
    assert sb.names[:J] == m.skeleton.names
    np.testing.assert_array_equal(sb.parents[:J], m.skeleton.parents)
    np.testing.assert_allclose(sb.rest_translations[:J], m.skeleton.rest_translations, **F32)
    _same_quat(sb.rest_rotations[:J], m.skeleton.rest_rotations)
    np.testing.assert_allclose(sb.rest_scales[:J], m.skeleton.rest_scales, **F32)
    assert sb.find("IKLeftFootWeight") is None, "curve helper nodes are not joints"
    # skin
    (sk,) = back.skins
    np.testing.assert_array_equal(sk.joints, m.skins[0].joints)
    assert sk.skeleton_root == 1 and sk.name == "body"
    np.testing.assert_allclose(sk.inverse_bind, m.skins[0].inverse_bind, **F32)
    # primitives
    by_name = {p.name: p for p in back.primitives}
    for p in m.primitives:
        q = by_name[p.name]
        assert q.skin == p.skin and q.material == p.material
        np.testing.assert_array_equal(q.indices, p.indices)
        for a in ("positions", "normals", "uvs", "colors", "weights"):
            if getattr(p, a) is not None:
                np.testing.assert_allclose(getattr(q, a), getattr(p, a), **F32)
        if p.joints is not None:
            np.testing.assert_array_equal(q.joints, p.joints)
    assert by_name["hat"].node == 2, "a rigid primitive stays on its joint"
    # materials and images
    for a, b in zip(m.materials, back.materials):
        np.testing.assert_allclose(b.base_color, a.base_color, **F32)
        for key in ("name", "double_sided", "alpha_mode", "texture", "sampler"):
            assert getattr(b, key) == getattr(a, key)
    np.testing.assert_array_equal(back.images[0], m.images[0])
    # clips, curves, metadata, extras
    assert [c.name for c in back.clips] == ["Walking", "Idle"]
    for a, b in zip(m.clips, back.clips):
        for key in ("frame_rate", "cyclic", "nominal_speed", "extras"):
            assert getattr(b, key) == getattr(a, key)
        assert b.start == pytest.approx(a.start) and b.duration == pytest.approx(a.duration)
        assert [(t.joint, t.path, t.interpolation) for t in b.tracks] == \
            [(t.joint, t.path, t.interpolation) for t in a.tracks]
        for ta, tb in zip(a.tracks, b.tracks):
            np.testing.assert_allclose(tb.times, ta.times, **F32)
            if ta.path == "rotation":
                _same_quat(tb.values, ta.values)
            else:
                np.testing.assert_allclose(tb.values, ta.values, **F32)
            if ta.interpolation == "CUBICSPLINE":
                np.testing.assert_allclose(tb.in_tangents, ta.in_tangents, **F32)
                np.testing.assert_allclose(tb.out_tangents, ta.out_tangents, **F32)
        assert [c.name for c in b.curves] == [c.name for c in a.curves]
        for ca, cb in zip(a.curves, b.curves):
            assert cb.interpolation == ca.interpolation
            ts = np.linspace(-0.2, 1.5, 35)
            np.testing.assert_allclose(sample_curve(cb, ts), sample_curve(ca, ts), **F32)
        ts = np.linspace(0, a.duration, 9)
        np.testing.assert_allclose(pose_model(back, b, ts)[:, :J], pose_model(m, a, ts), atol=2e-6)
    assert back.extras == m.extras
    # skinned vertices agree too
    ts = np.array([0.3, 0.9])
    np.testing.assert_allclose(posed_positions(back, by_name["body"], pose_model(back, back.clips[0], ts)),
                               posed_positions(m, m.primitives[0], pose_model(m, m.clips[0], ts)), atol=2e-6)


def test_written_glb_passes_the_khronos_validator(tmp_path, gltf_validator):
    path = write_glb(authored_model(), tmp_path / "authored.glb")
    (report,) = gltf_validator(path)
    issues = report["issues"]
    msgs = [(m["code"], m.get("pointer")) for m in issues["messages"] if m["severity"] <= 1]
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, msgs
    assert report["info"]["animationCount"] == 2 and report["info"]["hasSkins"] is True


@pytest.mark.parametrize("name", ["Fox.glb", "CesiumMan.gltf", "RobotExpressive.glb"])
def test_round_trip_external(name, tmp_path, gltf_validator):
    assets = shared_assets()
    if assets is None:
        pytest.skip("third-party assets not found")
    src = load_gltf(assets / "external" / name)
    path = write_glb(src, tmp_path / "out.glb")
    back = load_gltf(path)
    assert_model_safe(back)
    J = src.skeleton.num_joints
    size = model_size(src)
    assert back.skeleton.names[:J] == src.skeleton.names and len(back.clips) == len(src.clips)
    assert len(back.primitives) == len(src.primitives)
    for a, b in zip(src.clips, back.clips):
        assert b.name == a.name and b.duration == pytest.approx(a.duration, rel=1e-6)
        ts = np.linspace(0, a.duration, 6)
        wa, wb = pose_model(src, a, ts), pose_model(back, b, ts)
        assert np.abs(wa[..., :3, 3] - wb[:, :J, :3, 3]).max() <= 1e-6 * size
        for pb in back.primitives:
            orig = [p for p in src.primitives
                    if p.name == pb.name and p.positions.shape == pb.positions.shape]
            assert orig
            err = np.abs(posed_positions(src, orig[0], wa) - posed_positions(back, pb, wb)).max()
            assert err <= 1e-6 * size, (pb.name, err)
    assert [m.sampler for m in back.materials] == [m.sampler for m in src.materials]
    (report,) = gltf_validator(path)
    bad = [(m["code"], m.get("pointer")) for m in report["issues"]["messages"] if m["severity"] <= 1]
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0, bad[:10]


def _single_joint_clips(m: Model) -> Model:
    walk = m.clips[0]
    parts = tuple(Clip(name=f"walk_{tr.path}_{tr.joint}", tracks=(tr,)) for tr in walk.tracks)
    return Model(name=m.name, skeleton=m.skeleton, skins=m.skins, primitives=m.primitives, clips=parts,
                 materials=m.materials, images=m.images)


def test_merge_single_joint_animations(tmp_path):
    m = _single_joint_clips(authored_model())
    path = write_glb(m, tmp_path / "parts.glb")
    assert len(load_gltf(path).clips) == 3
    merged = load_gltf(path, merge_animations=True)
    (clip,) = merged.clips
    assert clip.name == "parts" and len(clip.tracks) == 3
    ref = authored_model().clips[0]
    ts = np.linspace(0, ref.duration, 11)
    J = m.skeleton.num_joints
    want = sample_clip(Clip("tracks only", ref.tracks), m.skeleton, ts)
    got = sample_clip(clip, merged.skeleton, ts)
    np.testing.assert_allclose(got.translations[:, :J], want.translations, **F32)
    _same_quat(got.rotations[:, :J], want.rotations)
    # the same by name, on a loaded model
    by_name = merge_animations(load_gltf(path), ["walk_rotation_2", "walk_scale_3"], "upper")
    assert [c.name for c in by_name.clips] == ["upper", "walk_translation_1"]
    with pytest.raises(JobError, match="no clip named"):
        merge_animations(load_gltf(path), ["nope"])


def test_merge_conflict_is_refused(tmp_path):
    m = authored_model()
    tr = m.clips[0].tracks[1]
    clash = Model(name="clash", skeleton=m.skeleton, clips=(Clip("a", (tr,)), Clip("b", (tr,))))
    path = write_glb(clash, tmp_path / "clash.glb")
    with pytest.raises(AssetError) as info:
        load_gltf(path, merge_animations=True)
    assert info.value.where == "/animations"
    assert "both animate the translation of joint 1" in info.value.problem


def test_writer_refuses_what_glTF_cannot_hold(tmp_path):
    m = authored_model()
    bad_extras = Model(name="x", skeleton=m.skeleton, extras={"f": object()})
    with pytest.raises(AssetError) as info:
        write_glb(bad_extras, tmp_path / "x.glb")
    assert info.value.where == "/extras/f"
    nan_extras = Model(name="x", skeleton=m.skeleton, extras={"a": [1.0, float("nan")]})
    with pytest.raises(AssetError, match="not finite"):
        write_glb(nan_extras, tmp_path / "x.glb")
    empty = Model(name="x", skeleton=m.skeleton, clips=(Clip("nothing", ()),))
    with pytest.raises(AssetError) as info:
        write_glb(empty, tmp_path / "x.glb")
    assert info.value.where == "/animations/0"
    reserved = Model(name="x", skeleton=m.skeleton,
                     clips=(Clip("c", m.clips[1].tracks, extras={"anima": 1}),))
    with pytest.raises(AssetError, match="reserved"):
        write_glb(reserved, tmp_path / "x.glb")
    two_roots = Skeleton(names=("a", "b"), parents=np.array([-1, -1]), rest_translations=np.zeros((2, 3)),
                         rest_rotations=quat.identity((2,)), rest_scales=np.ones((2, 3)))
    split = Model(name="x", skeleton=two_roots,
                  skins=(Skin("s", joints=np.array([0, 1], np.int32),
                              inverse_bind=np.tile(np.eye(4), (2, 1, 1))),))
    with pytest.raises(AssetError, match="common root") as info:
        write_glb(split, tmp_path / "x.glb")
    assert info.value.where == "/skins/0/joints"
    assert not (tmp_path / "x.glb").exists(), "nothing is written when the model cannot be stored"
