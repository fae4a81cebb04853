"""Building input scripts in tests (validated through ``InputScript.from_dict``, as a file).

    s = Script().hold("W", 0, 240).turn(250, 180).hold("W", 260, 500).press("SPACE", 100)
    script = s.build()               # an InputScript
    s.save(path)                     # the same as a JSON file

``turn(frame, degrees)`` moves the mouse so the look yaw turns by ``degrees`` (positive:
to the left, counter-clockwise seen from above) at the camera's default sensitivity.
"""

from __future__ import annotations

import json
from pathlib import Path

from anima_app.game.camera import CameraSettings
from anima_app.input import InputScript

DEG_PER_PX = CameraSettings().mouse_deg_per_px


class Script:
    def __init__(self, description: str = ""):
        self.events: list[dict] = []
        self.description = description

    def down(self, frame: int, key: str) -> Script:
        self.events.append({"frame": int(frame), "key": key, "action": "down"})
        return self

    def up(self, frame: int, key: str) -> Script:
        self.events.append({"frame": int(frame), "key": key, "action": "up"})
        return self

    def press(self, frame: int, key: str) -> Script:
        self.events.append({"frame": int(frame), "key": key, "action": "press"})
        return self

    def hold(self, key: str, start: int, end: int) -> Script:
        """``key`` down from step ``start`` up to (not including) step ``end``."""
        return self.down(start, key).up(end, key)

    def button(self, button: str, start: int, end: int) -> Script:
        self.events.append({"frame": int(start), "button": button, "action": "down"})
        self.events.append({"frame": int(end), "button": button, "action": "up"})
        return self

    def mouse(self, frame: int, dx: float, dy: float = 0.0) -> Script:
        self.events.append({"frame": int(frame), "mouse_move": [float(dx), float(dy)]})
        return self

    def turn(self, frame: int, degrees: float) -> Script:
        """Turn the look yaw by ``degrees`` (+: left) in one step."""
        return self.mouse(frame, -degrees / DEG_PER_PX)

    def pitch(self, frame: int, degrees: float) -> Script:
        """Turn the look pitch by ``degrees`` (+: up) in one step."""
        return self.mouse(frame, 0.0, -degrees / DEG_PER_PX)

    def to_dict(self) -> dict:
        return {"format": "anima-input", "version": 1, "step_hz": 60, "description": self.description,
                "events": list(self.events)}

    def build(self) -> InputScript:
        return InputScript.from_dict(json.loads(json.dumps(self.to_dict())))

    def save(self, path: str | Path) -> Path:
        p = Path(path)
        p.write_text(json.dumps(self.to_dict(), indent=1) + "\n", encoding="utf-8")
        return p
