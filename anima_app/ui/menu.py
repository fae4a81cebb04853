"""The start menu (Start, Controls, Quit) and the controls screen (SPEC's controls table).

Both are plain state machines over :class:`~anima_app.input.InputState`: ``update(inp, size,
pointer)`` returns what the player chose (``"start"``, ``"controls"``, ``"quit"``; the
controls screen ``"back"``) or None; ``draw(batch)`` adds the screen to a
:class:`~anima_app.ui.draw.UiBatch`. Keyboard: Up/Down (or W/S) move the selection,
Enter (or Space) picks it; the controls screen goes back on Esc, Enter or Backspace.
Mouse: hovering selects, a left click picks. ``pointer`` is the cursor in target pixels
(None while the cursor is captured). Layouts are computed from the target size each frame,
with every length proportional to ``scale(size)``, so the screens scale with the window.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..input import InputState
from .draw import UiBatch

TITLE = "7S-Anima"
SUBTITLE = "character animation test scene"
ITEMS = (("Start", "start"), ("Controls", "controls"), ("Quit", "quit"))
RESUME_LABEL = "Resume"

# SPEC "What a user does", plus the app's own keys
CONTROLS: tuple[tuple[str, str], ...] = (
    ("walk", "arrows / W A S D"),
    ("sprint", "Shift (held)"),
    ("jump", "Space"),
    ("look up / down", "mouse forward / back"),
    ("look left / right", "mouse left / right"),
    ("aim with the right hand", "right mouse button (held)"),
    ("aim with the left hand", "left mouse button (held)"),
    ("first-person view / view of the feet", "F1 (cycles)"),
    ("HUD", "F2"),
    ("foot-IK debug view", "F3"),
    ("inspector", "Tab"),
    ("fullscreen", "F11"),
    ("screenshot", "F12"),
    ("back to menu", "Esc"),
)

# sRGB colours
PANEL = (0.08, 0.07, 0.06, 0.82)
DIM = (0.0, 0.0, 0.0, 0.45)
ACCENT = (0.93, 0.62, 0.22, 1.0)        # the selected item: sand/orange
ITEM_BG = (0.20, 0.17, 0.14, 0.9)
TEXT = (0.96, 0.94, 0.90, 1.0)
MUTED = (0.70, 0.66, 0.60, 1.0)

UP_KEYS = ("UP", "W")
DOWN_KEYS = ("DOWN", "S")
PICK_KEYS = ("ENTER", "SPACE")


def scale(size: tuple[int, int]) -> float:
    """Layout scale: 1 at 1280x720, proportional to the smaller fitting side."""
    w, h = size
    return max(0.35, min(w / 1280.0, h / 720.0))


@dataclass(frozen=True)
class Rect:
    x: float
    y: float
    w: float
    h: float

    def contains(self, p) -> bool:
        return p is not None and self.x <= p[0] < self.x + self.w and self.y <= p[1] < self.y + self.h

    @property
    def center(self) -> tuple[float, float]:
        return self.x + self.w / 2, self.y + self.h / 2


def _picked(inp: InputState) -> bool:
    return inp.went_down(*PICK_KEYS)


def _clicked(inp: InputState) -> bool:
    return "left" in inp.buttons_pressed


class Menu:
    """The start menu. ``resume`` (set once a game is running) labels Start as Resume."""

    def __init__(self):
        self.selected = 0
        self.resume = False

    def labels(self) -> list[str]:
        return [RESUME_LABEL if (a == "start" and self.resume) else t for t, a in ITEMS]

    def layout(self, size: tuple[int, int]) -> dict:
        w, h = size
        s = scale(size)
        bw, bh, gap = 360 * s, 64 * s, 18 * s
        panel_h = 200 * s + len(ITEMS) * (bh + gap) + 40 * s
        panel = Rect(w / 2 - 260 * s, h / 2 - panel_h / 2, 520 * s, panel_h)
        top = panel.y + 200 * s
        items = [Rect(w / 2 - bw / 2, top + i * (bh + gap), bw, bh) for i in range(len(ITEMS))]
        return {"scale": s, "panel": panel, "items": items, "title_y": panel.y + 50 * s,
                "subtitle_y": panel.y + 128 * s}

    def update(self, inp: InputState, size: tuple[int, int], pointer=None) -> str | None:
        n = len(ITEMS)
        if inp.went_down(*UP_KEYS):
            self.selected = (self.selected - 1) % n
        if inp.went_down(*DOWN_KEYS):
            self.selected = (self.selected + 1) % n
        items = self.layout(size)["items"]
        hovered = next((i for i, r in enumerate(items) if r.contains(pointer)), None)
        if hovered is not None and (inp.mouse_delta != (0.0, 0.0) or _clicked(inp) or pointer != getattr(
                self, "_last_pointer", None)):
            self.selected = hovered
        self._last_pointer = pointer
        if _clicked(inp) and hovered is not None:
            return ITEMS[hovered][1]
        if _picked(inp):
            return ITEMS[self.selected][1]
        return None

    def draw(self, batch: UiBatch, loading: bool = False) -> None:
        """The menu; ``loading``: Start was picked and the scene is being built."""
        L = self.layout(batch.size)
        s = L["scale"]
        batch.rect(0, 0, batch.width, batch.height, DIM)
        p = L["panel"]
        batch.rect(p.x, p.y, p.w, p.h, PANEL)
        batch.rect(p.x, p.y, p.w, 6 * s, ACCENT)
        cx = batch.width / 2
        batch.text(TITLE, cx, L["title_y"], size=64 * s, bold=True, color=TEXT, align="center")
        batch.text(SUBTITLE, cx, L["subtitle_y"], size=22 * s, color=MUTED, align="center")
        labels = self.labels()
        if loading:
            labels[0] = "Loading..."
        for i, (label, r) in enumerate(zip(labels, L["items"])):
            sel = i == self.selected
            batch.rect(r.x, r.y, r.w, r.h, ACCENT if sel else ITEM_BG)
            th = batch.line_height(30 * s, bold=True)
            batch.text(label, r.x + r.w / 2, r.y + (r.h - th) / 2, size=30 * s, bold=True,
                       color=(0.1, 0.08, 0.05, 1) if sel else TEXT, align="center")
        hint = "Up/Down or mouse to choose, Enter or click to pick"
        batch.text(hint, cx, p.y + p.h - 34 * s, size=16 * s, color=MUTED, align="center")


class ControlsScreen:
    """SPEC's controls table and a Back button."""

    BACK_KEYS = ("ESCAPE", "ENTER", "BACKSPACE")

    def layout(self, size: tuple[int, int]) -> dict:
        w, h = size
        s = scale(size)
        row = 36 * s
        panel_h = 150 * s + len(CONTROLS) * row + 110 * s
        if panel_h > h * 0.96:   # very flat windows: tighter rows
            row = (h * 0.96 - 260 * s) / len(CONTROLS)
            panel_h = h * 0.96
        panel = Rect(w / 2 - 430 * s, h / 2 - panel_h / 2, 860 * s, panel_h)
        back = Rect(w / 2 - 120 * s, panel.y + panel_h - 84 * s, 240 * s, 56 * s)
        return {"scale": s, "panel": panel, "row": row, "table_y": panel.y + 110 * s, "back": back}

    def update(self, inp: InputState, size: tuple[int, int], pointer=None) -> str | None:
        if inp.went_down(*self.BACK_KEYS):
            return "back"
        if _clicked(inp) and self.layout(size)["back"].contains(pointer):
            return "back"
        return None

    def draw(self, batch: UiBatch) -> None:
        L = self.layout(batch.size)
        s, p = L["scale"], L["panel"]
        batch.rect(0, 0, batch.width, batch.height, DIM)
        batch.rect(p.x, p.y, p.w, p.h, PANEL)
        batch.rect(p.x, p.y, p.w, 6 * s, ACCENT)
        batch.text("Controls", p.x + p.w / 2, p.y + 30 * s, size=44 * s, bold=True, color=TEXT, align="center")
        row = L["row"]
        size = min(22 * s, row * 0.62)
        split = p.x + p.w * 0.56
        y = L["table_y"]
        batch.text("action", p.x + 40 * s, y - row * 0.95, size=size, bold=True, color=ACCENT)
        batch.text("input", split + 20 * s, y - row * 0.95, size=size, bold=True, color=ACCENT)
        for i, (action, keys) in enumerate(CONTROLS):
            if i % 2 == 0:
                batch.rect(p.x + 24 * s, y + i * row - row * 0.18, p.w - 48 * s, row, (1, 1, 1, 0.05))
            batch.text(action, p.x + 40 * s, y + i * row, size=size, color=TEXT)
            batch.text(keys, split + 20 * s, y + i * row, size=size, bold=True, color=TEXT)
        b = L["back"]
        batch.rect(b.x, b.y, b.w, b.h, ACCENT)
        th = batch.line_height(26 * s, bold=True)
        batch.text("Back", b.x + b.w / 2, b.y + (b.h - th) / 2, size=26 * s, bold=True,
                   color=(0.1, 0.08, 0.05, 1), align="center")
