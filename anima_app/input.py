"""Input as plain values: what the player pressed and moved since the last step.

:class:`InputState` is a snapshot; the window (``anima_app.render.window``) produces
them from GLFW events, and a test or a recorded script can build them directly. Keys are
named by lower-case strings: letters ("w"), "space", "shift", "ctrl", "escape", "tab",
"up"/"down"/"left"/"right", "f1".."f12".
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class InputState:
    """One step's input: keys held, keys pressed since the last step, mouse motion."""

    held: frozenset[str] = field(default_factory=frozenset)
    pressed: frozenset[str] = field(default_factory=frozenset)
    mouse_dx: float = 0.0        # pixels, right positive
    mouse_dy: float = 0.0        # pixels, down positive
    buttons: frozenset[str] = field(default_factory=frozenset)   # "left", "right", "middle"

    def down(self, *keys: str) -> bool:
        """True if any of ``keys`` is held."""
        return any(k in self.held for k in keys)

    def axis(self, negative: tuple[str, ...], positive: tuple[str, ...]) -> float:
        """-1, 0 or +1 from two groups of keys."""
        return float(self.down(*positive)) - float(self.down(*negative))
