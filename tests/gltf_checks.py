"""Helpers shared by the glTF tests: where the shared assets are, a model's size, and the
"safe to use" check of a loaded Model."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from anima_app.anim.clip import sample_clip, sample_curve
from anima_app.anim.skinning import pose_model, posed_positions

ROOT = Path(__file__).resolve().parent.parent


def shared_assets() -> Path | None:
    """../shared/assets, $ANIMA_SHARED/assets or /work/shared/assets (None when absent);
    for building parameter lists at collection time, where fixtures do not exist yet."""
    cands = [ROOT.parent / "shared"]
    if os.environ.get("ANIMA_SHARED"):
        cands.append(Path(os.environ["ANIMA_SHARED"]))
    cands.append(Path("/work/shared"))
    for c in cands:
        if (c / "assets").is_dir():
            return c / "assets"
    return None


def model_size(model) -> float:
    """Diagonal of the bounding box of the rest-pose vertices (rigid and skinned) and joints."""
    world = pose_model(model, None, 0.0)
    pts = [world[:, :3, 3]] + [posed_positions(model, p, world) for p in model.primitives]
    pts = np.concatenate([p.reshape(-1, 3) for p in pts if p.size])
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))


def assert_model_safe(model) -> None:
    """Everything in the model is usable as it is: finite, in range, normalised, ordered."""
    skel = model.skeleton
    J = skel.num_joints
    par = skel.parents
    assert par.shape == (J,) and np.all(par < np.arange(J)) and np.all(par >= -1)
    for a in (skel.rest_translations, skel.rest_rotations, skel.rest_scales):
        assert np.all(np.isfinite(a))
    assert np.allclose(np.linalg.norm(skel.rest_rotations, axis=1), 1.0, atol=1e-9) if J else True
    if J:
        assert np.all(np.isfinite(pose_model(model, None, 0.0)))
    for sk in model.skins:
        K = sk.joints.shape[0]
        assert K >= 1 and np.all((sk.joints >= 0) & (sk.joints < J))
        assert sk.inverse_bind.shape == (K, 4, 4) and np.all(np.isfinite(sk.inverse_bind))
    for p in model.primitives:
        V = p.positions.shape[0]
        assert p.positions.shape == (V, 3) and np.all(np.isfinite(p.positions))
        assert p.indices.dtype == np.uint32 and p.indices.size % 3 == 0
        assert p.indices.size == 0 or int(p.indices.max()) < V
        assert 0 <= p.node < J
        for a, w in ((p.normals, 3), (p.uvs, 2), (p.colors, 4)):
            if a is not None:
                assert a.shape == (V, w) and np.all(np.isfinite(a))
        if p.colors is not None:
            assert np.all((p.colors >= 0) & (p.colors <= 1))
        if p.material is not None:
            assert 0 <= p.material < len(model.materials)
        if p.skin is None:
            assert p.joints is None and p.weights is None
        else:
            assert 0 <= p.skin < len(model.skins)
            K = model.skins[p.skin].joints.shape[0]
            assert p.joints.shape == (V, 4) and p.weights.shape == (V, 4)
            assert int(p.joints.max(initial=0)) < K
            assert np.all(np.isfinite(p.weights)) and np.all(p.weights >= 0)
            assert np.allclose(p.weights.sum(axis=1), 1.0, atol=1e-5)
    for m in model.materials:
        assert np.all(np.isfinite(m.base_color)) and np.all((m.base_color >= 0) & (m.base_color <= 1))
        assert m.texture is None or 0 <= m.texture < len(model.images)
    for im in model.images:
        assert im.dtype == np.uint8 and im.ndim == 3 and im.shape[2] == 4
    for clip in model.clips:
        for tr in clip.tracks:
            assert 0 <= tr.joint < J
            assert np.all(np.isfinite(tr.times)) and np.all(np.diff(tr.times) > 0)
            assert np.all(np.isfinite(tr.values))
        for cu in clip.curves:
            assert np.all(np.isfinite(sample_curve(cu, np.linspace(cu.times[0], cu.times[-1], 5))))
        ts = np.linspace(min(clip.start, 0.0), clip.duration, 5)
        pose = sample_clip(clip, skel, ts)
        for a in (pose.translations, pose.rotations, pose.scales):
            assert np.all(np.isfinite(a))
        if J:
            assert np.all(np.isfinite(pose_model(model, clip, ts)))
