"""A free-fly camera: mouse look, WASD to move, Q/E or Space/C down/up, Shift faster.

The state (:class:`FlyState`) is a plain value stepped at the simulation rate
(``step(state, input, dt)``) and interpolated for rendering (``lerp``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..input import InputState
from ..render.camera import CameraView

PITCH_LIMIT = math.radians(89.0)


@dataclass(frozen=True)
class FlyState:
    position: np.ndarray   # (3,) world
    yaw: float             # radians about +Y; 0 looks toward -Z
    pitch: float           # radians; positive looks up

    @classmethod
    def looking_at(cls, eye, target) -> FlyState:
        eye = np.asarray(eye, dtype=np.float64)
        d = np.asarray(target, dtype=np.float64) - eye
        n = float(np.linalg.norm(d))
        if n < 1e-9:
            return cls(eye, 0.0, 0.0)
        d /= n
        yaw = math.atan2(-d[0], -d[2])
        pitch = math.asin(max(-1.0, min(1.0, d[1])))
        return cls(eye, yaw, max(-PITCH_LIMIT, min(PITCH_LIMIT, pitch)))

    @property
    def forward(self) -> np.ndarray:
        cp = math.cos(self.pitch)
        return np.array([-math.sin(self.yaw) * cp, math.sin(self.pitch), -math.cos(self.yaw) * cp])

    @property
    def right(self) -> np.ndarray:
        return np.array([math.cos(self.yaw), 0.0, -math.sin(self.yaw)])


@dataclass(frozen=True)
class FreeFly:
    """Free-fly camera settings and its step function."""

    speed: float = 4.0              # m/s
    fast_factor: float = 4.0        # with Shift
    sensitivity: float = 0.0025     # radians per pixel of mouse motion

    def step(self, s: FlyState, inp: InputState, dt: float) -> FlyState:
        dx, dy = inp.mouse_delta
        yaw = s.yaw - dx * self.sensitivity
        pitch = max(-PITCH_LIMIT, min(PITCH_LIMIT, s.pitch - dy * self.sensitivity))
        turned = FlyState(s.position, yaw, pitch)
        fwd = _axis(inp, ("S", "DOWN"), ("W", "UP"))
        side = _axis(inp, ("A", "LEFT"), ("D", "RIGHT"))
        vert = _axis(inp, ("Q", "C"), ("E", "SPACE"))
        move = turned.forward * fwd + turned.right * side + np.array([0.0, vert, 0.0])
        n = float(np.linalg.norm(move))
        if n > 1e-9:
            speed = self.speed * (self.fast_factor if inp.held("LEFT_SHIFT", "RIGHT_SHIFT") else 1.0)
            move = move / max(n, 1.0) * speed * dt
        return FlyState(s.position + move, yaw, pitch)


def _axis(inp: InputState, negative: tuple[str, ...], positive: tuple[str, ...]) -> float:
    return float(inp.held(*positive)) - float(inp.held(*negative))


def lerp(a: FlyState, b: FlyState, t: float) -> FlyState:
    return FlyState(a.position + (b.position - a.position) * t, a.yaw + (b.yaw - a.yaw) * t,
                    a.pitch + (b.pitch - a.pitch) * t)


def camera_view(s: FlyState, *, fov_y_deg: float, aspect: float, near: float, far: float) -> CameraView:
    return CameraView.look(s.position, s.position + s.forward, fov_y_deg=fov_y_deg, aspect=aspect,
                           near=near, far=far)
