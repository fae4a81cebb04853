"""The game loop's clock: a fixed simulation step with render interpolation.

The simulation advances in fixed steps of ``dt`` (60 Hz); rendering happens once per
frame, as fast as the display allows, and shows the state interpolated between the last
two simulation states by ``alpha`` (0 = the previous state, 1 = the current one), so the
motion is smooth whatever the frame rate and the simulation stays deterministic.

A long hitch (a breakpoint, a window drag, a slow frame) is capped: a frame never counts
for more than ``max_frame_time`` (0.25 s), so the loop runs at most
``ceil(max_frame_time / dt)`` catch-up steps and never spirals; the simulation just runs
slower than the wall clock for that frame.

    loop = FixedStepLoop(step=simulate, render=draw)
    while running:
        loop.tick(clock.elapsed())   # calls simulate(dt) 0..N times, then draw(alpha)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

SIM_DT = 1.0 / 60.0
MAX_FRAME_TIME = 0.25


@dataclass
class FixedStep:
    """The accumulator of a fixed-step loop (pure arithmetic; no clock, no callbacks)."""

    dt: float = SIM_DT
    max_frame_time: float = MAX_FRAME_TIME
    accumulator: float = 0.0
    steps_total: int = 0
    dropped_time: float = 0.0   # wall time not simulated because of the cap

    def __post_init__(self):
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ValueError(f"dt must be > 0, got {self.dt}")
        if not self.max_frame_time >= self.dt:
            raise ValueError("max_frame_time must be at least one step")

    @property
    def max_steps(self) -> int:
        return math.ceil(self.max_frame_time / self.dt - 1e-9)

    def advance(self, frame_time: float) -> int:
        """Add one frame's elapsed time; return how many simulation steps to run now."""
        if not math.isfinite(frame_time) or frame_time < 0:
            frame_time = 0.0
        if frame_time > self.max_frame_time:
            self.dropped_time += frame_time - self.max_frame_time
            frame_time = self.max_frame_time
        self.accumulator += frame_time
        steps = int(self.accumulator / self.dt + 1e-9)
        if steps > self.max_steps:
            steps = self.max_steps
        self.accumulator -= steps * self.dt
        if self.accumulator < 0:
            self.accumulator = 0.0
        if self.accumulator >= self.dt:  # only after the cap: never carry a whole step over
            self.dropped_time += self.accumulator - self.dt * 0.999
            self.accumulator = self.dt * 0.999
        self.steps_total += steps
        return steps

    @property
    def alpha(self) -> float:
        """Interpolation factor between the previous and the current state, in [0, 1)."""
        return min(max(self.accumulator / self.dt, 0.0), 1.0)


class FixedStepLoop:
    """Runs ``step(dt)`` at a fixed rate and ``render(alpha)`` once per frame."""

    def __init__(self, step: Callable[[float], None], render: Callable[[float], None],
                 dt: float = SIM_DT, max_frame_time: float = MAX_FRAME_TIME,
                 prepare: Callable[[float], None] | None = None):
        self.clock = FixedStep(dt=dt, max_frame_time=max_frame_time)
        self._step = step
        self._render = render
        self._prepare = prepare
        self.frames = 0

    def tick(self, frame_time: float, present: Callable[[], None] | None = None) -> int:
        """One frame: the due simulation steps, then one render. Returns the step count.

        ``present`` (a window's buffer swap, or a ``finish`` headless) pipelines the loop:
        it is called after the steps and before the render, and shows the frame the
        previous tick drew. The renderer flushes at the end of a frame, so on a software
        rasteriser (llvmpipe) that frame is shaded by the driver's threads while these
        steps run on the main thread, and the swap waits only for what is left. The frame
        a tick draws is still the state after its own steps; it reaches the screen one
        simulation step later (as with an engine's render thread). Not called before the
        first render.

        ``prepare(alpha)``, if given, runs after the steps and before ``present``: the part
        of this frame's drawing that does not touch the presented buffer (the shadow maps),
        issued while the driver still shades the previous frame.
        """
        n = self.clock.advance(frame_time)
        for _ in range(n):
            self._step(self.clock.dt)
        if self._prepare is not None:
            self._prepare(self.clock.alpha)
        if present is not None and self.frames:
            present()
        self._render(self.clock.alpha)
        self.frames += 1
        return n


class Interpolated:
    """The previous and current simulation state of something, for render interpolation.

    ``push(new)`` after each step; ``get(alpha, lerp)`` blends previous -> current.
    """

    def __init__(self, state):
        self.previous = state
        self.current = state

    def push(self, state) -> None:
        self.previous, self.current = self.current, state

    def get(self, alpha: float, lerp: Callable):
        return lerp(self.previous, self.current, alpha)
