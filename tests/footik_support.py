"""Shared pieces of the foot-IK tests: the cowboy, its rig and soles, the test scene's
physics world, poses sampled exactly from the authored clips, and character placement."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from anima_app.anim.clip import sample_clip, sample_curve
from anima_app.anim.foot_ik import FootIK
from anima_app.anim.foot_ik_settings import load_foot_ik_settings
from anima_app.anim.leg_rig import LegRig, SoleModel
from anima_app.anim.pose import Pose, local_to_model
from anima_app.assets.gltf import load_gltf
from anima_app.physics.world import PhysicsWorld
from anima_app.scene import load_scene

ROOT = Path(__file__).resolve().parent.parent
SETTINGS = ROOT / "scenes" / "settings" / "cowboy.footik.json"


@functools.cache
def cowboy():
    model = load_gltf(ROOT / "scenes" / "characters" / "cowboy.glb")
    rig = LegRig.from_skeleton(model.skeleton)
    return model, rig, SoleModel.from_mesh(model, rig)


@functools.cache
def world() -> PhysicsWorld:
    return PhysicsWorld.from_scene(load_scene(ROOT / "scenes" / "test_scene.json"))


def settings(method="full", **beyond):
    s = load_foot_ik_settings(SETTINGS)
    s.method = method
    for k, v in beyond.items():
        s.set(f"/beyond/{k}" if k in s.beyond else f"/{k}", v)
    return s


def solver(method="full", n=1, **beyond) -> FootIK:
    _, rig, _ = cowboy()
    return FootIK(rig, world(), [settings(method, **beyond) for _ in range(n)])


def pose_at(clip_name: str, times) -> tuple[Pose, np.ndarray, np.ndarray]:
    """Local pose (T, J), model matrices (T, J, 4, 4) and weight curves (T, 2) of a clip."""
    model, _, _ = cowboy()
    clip = model.clip(clip_name)
    times = np.atleast_1d(np.asarray(times, dtype=np.float64))
    pose = sample_clip(clip, model.skeleton, times)
    mm = local_to_model(model.skeleton, pose.local_matrices().astype(np.float64))
    curves = np.zeros((len(times), 2))
    for k, name in enumerate(("IKLeftFootWeight", "IKRightFootWeight")):
        c = clip.curve(name)
        if c is not None:
            curves[:, k] = sample_curve(c, times)
    return pose, mm, curves


def placement(x, y, z, yaw=0.0) -> np.ndarray:
    """world_from_model (4, 4): feet at (x, y, z), facing yaw (0: +Z)."""
    W = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    W[:3, :3] = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    W[:3, 3] = (x, y, z)
    return W


def ground_heights(points: np.ndarray) -> np.ndarray:
    """True collision height under each (..., 3) point (ray from high above)."""
    w = world()
    flat = points.reshape(-1, 3)
    out = np.array([w.ground_height(float(px), float(pz)) for px, _, pz in flat], dtype=np.float64)
    return out.reshape(points.shape[:-1])


def sole_gaps(mm: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Per character and foot (N, 2): lowest sole point's height above the ground under it."""
    _, _, sole = cowboy()
    pts = sole.world_points(mm, W)
    return np.min(pts[..., 1] - ground_heights(pts), axis=-1)


def foot_pitch(mm: np.ndarray, W: np.ndarray) -> np.ndarray:
    """(N, 2) angle of each sole's heel-to-toe line above horizontal, radians."""
    _, rig, sole = cowboy()
    pts = sole.world_points(mm, W)  # (N, 2, P, 3): grid along the foot
    heel = pts[:, :, :3].mean(axis=2)
    tip = pts[:, :, -3:].mean(axis=2)
    d = tip - heel
    return np.arctan2(d[..., 1], np.hypot(d[..., 0], d[..., 2]))
