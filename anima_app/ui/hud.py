"""The heads-up display (F2) and the aiming reticle.

:class:`FrameStats` measures what the HUD shows about the loop: the frame time (wall time
between frames, smoothed), the simulation rate (steps counted over the last second), and
the split of a frame into update and render. :func:`hud_lines` reads the player's state
from a game session: the animator's state per layer with the layer weights, the speed zone
under the feet, the foot-IK method and the grounded flag. :func:`draw_hud` puts the lines
in a panel at the top-left, :func:`draw_reticle` a cross at the aim point (the screen
centre: the aim IK points the revolver at what the camera centre looks at).
"""

from __future__ import annotations

import collections
import time

from .draw import UiBatch
from .menu import scale

PANEL = (0.0, 0.0, 0.0, 0.55)
TEXT = (0.95, 0.95, 0.92, 1.0)
LABEL = (0.93, 0.62, 0.22, 1.0)
RETICLE = (1.0, 1.0, 1.0, 0.95)
RETICLE_SHADOW = (0.0, 0.0, 0.0, 0.7)


class FrameStats:
    """Frame time and simulation rate, measured over a sliding window of wall time."""

    def __init__(self, window_s: float = 1.0, clock=time.perf_counter):
        self.clock = clock
        self.window_s = window_s
        self._frames: collections.deque[float] = collections.deque()
        self._steps: collections.deque[float] = collections.deque()
        self.last_frame_ms = 0.0
        self.frame_ms = 0.0         # smoothed
        self.update_ms = 0.0        # smoothed time of the simulation steps of a frame
        self.render_ms = 0.0        # smoothed time of drawing a frame
        self._last = None

    def _trim(self, q, now):
        while q and now - q[0] > self.window_s:
            q.popleft()

    def frame(self, update_s: float = 0.0, render_s: float = 0.0) -> None:
        now = self.clock()
        if self._last is not None:
            self.last_frame_ms = (now - self._last) * 1000.0
            a = 0.1 if self.frame_ms else 1.0
            self.frame_ms += (self.last_frame_ms - self.frame_ms) * a
        self._last = now
        self.update_ms += (update_s * 1000.0 - self.update_ms) * 0.1
        self.render_ms += (render_s * 1000.0 - self.render_ms) * 0.1
        self._frames.append(now)
        self._trim(self._frames, now)

    def step(self) -> None:
        now = self.clock()
        self._steps.append(now)
        self._trim(self._steps, now)

    @property
    def fps(self) -> float:
        return 1000.0 / self.frame_ms if self.frame_ms > 0 else 0.0

    @property
    def sim_hz(self) -> float:
        """Simulation steps per second of wall time over the window."""
        q = self._steps
        if len(q) < 2:
            return 0.0
        span = max(self.clock() - q[0], q[-1] - q[0])
        return (len(q) - 1) / span if span > 0 else 0.0


def player_info(session) -> dict:
    """The player's state as plain values (what the HUD shows; also used by tests)."""
    i = session.player.row
    pos = session.bodies.position[i]
    zone = session.world.speed_zone_at(pos) if session.bodies.is_grounded(i) else None
    info: dict = {
        "grounded": bool(session.bodies.is_grounded(i)),
        "speed": float(session.params.speed),
        "zone": None if zone is None else (zone.label or zone.name, float(zone.speed)),
        "camera": session.camera_mode.name.lower().replace("_", " "),
        "aim": ("L" if session.player.aim_left else "") + ("R" if session.player.aim_right else ""),
        "sprint": bool(session.player.sprinting),
        "layers": [],
        "ik_method": None,
    }
    anim = getattr(session, "animation", None)
    if anim is not None and len(anim):
        g, row = anim.animator(i)
        for li, layer in enumerate(g.defn.layers):
            src = g.fade_source_name(row, li)
            info["layers"].append((layer.name, g.state_name(row, li), float(g.layer_weights[row, li]), src))
        info["ik_method"] = anim.method(i)
    return info


def hud_lines(stats: FrameStats, info: dict) -> list[tuple[str, str]]:
    lines = [
        ("frame", f"{stats.frame_ms:5.1f} ms  ({stats.fps:4.0f} fps)  update {stats.update_ms:4.1f}  "
                  f"render {stats.render_ms:4.1f} ms"),
        ("simulation", f"{stats.sim_hz:4.0f} Hz"),
    ]
    for name, state, weight, src in info["layers"]:
        fade = f" <- {src}" if src else ""
        lines.append((name, f"{state}{fade}  w {weight:.2f}"))
    if not info["layers"]:
        lines.append(("animator", "(none)"))
    z = info["zone"]
    lines.append(("speed zone", "none" if z is None else f"{z[0]} ({z[1]:.2f} m/s)"))
    lines.append(("speed", f"{info['speed']:.2f} m/s" + ("  sprint" if info["sprint"] else "")))
    lines.append(("IK method", info["ik_method"] or "(no foot IK)"))
    lines.append(("grounded", "yes" if info["grounded"] else "no"))
    lines.append(("camera", info["camera"] + (f"  aim {info['aim']}" if info["aim"] else "")))
    return lines


def draw_hud(batch: UiBatch, lines: list[tuple[str, str]]) -> None:
    s = scale(batch.size)
    size = max(11.0, 17 * s)
    lh = batch.line_height(size) + 2 * s
    pad = 10 * s
    label_w = max(batch.measure(k, size, bold=True) for k, _ in lines) + 14 * s
    value_w = max(batch.measure(v, size) for _, v in lines)
    batch.rect(8 * s, 8 * s, label_w + value_w + 2 * pad, lh * len(lines) + 2 * pad - 2 * s, PANEL)
    y = 8 * s + pad
    for k, v in lines:
        batch.text(k, 8 * s + pad, y, size=size, bold=True, color=LABEL)
        batch.text(v, 8 * s + pad + label_w, y, size=size, color=TEXT)
        y += lh


def draw_reticle(batch: UiBatch, at: tuple[float, float] | None = None) -> None:
    """A cross with a gap at ``at`` (default: the centre), with a dark outline."""
    s = scale(batch.size)
    cx, cy = at if at is not None else (batch.width / 2, batch.height / 2)
    cx, cy = round(cx), round(cy)
    gap, arm, t = round(5 * s) + 1, round(10 * s) + 2, max(2, round(2 * s))
    for color, grow in ((RETICLE_SHADOW, 1), (RETICLE, 0)):
        g = grow
        batch.rect(cx - gap - arm - g, cy - t / 2 - g, arm + 2 * g, t + 2 * g, color)
        batch.rect(cx + gap - g, cy - t / 2 - g, arm + 2 * g, t + 2 * g, color)
        batch.rect(cx - t / 2 - g, cy - gap - arm - g, t + 2 * g, arm + 2 * g, color)
        batch.rect(cx - t / 2 - g, cy + gap - g, t + 2 * g, arm + 2 * g, color)
        batch.rect(cx - 1 - g, cy - 1 - g, 2 + 2 * g, 2 + 2 * g, color)
