"""The live inspector (Tab): foot-IK settings, IK method, debug toggles, animator state.

An ImGui window (``anima_app.ui.imgui_layer``) on the right of the screen. Per character
(characters sharing one settings object are listed once):

* the IK method (none / raycast / thesis / full);
* every foot-IK setting of SPEC table 7.2 and of ``beyond`` as a slider in its range
  (``anima_app.anim.foot_ik_settings``: floats, vec3 box sizes), checkboxes for the
  switches and for ``groundLayer``'s layers, combos of the clip curves for the weight
  curve names;
* the animator's parameters and, per layer, its current state, the state faded from and
  the layer weight (read only: the player's movement drives them every step);
* "Save" writes the settings back to their file (``FootIKSettings.save``).

A change goes through ``FootIKSettings.set`` at once (so it is validated exactly as the
file is; a rejected value shows its message and leaves the setting as it was) and the foot
IK picks it up on its next solve (the settings' ``version``).

Debug toggles are the app's own flags (HUD, foot-IK debug lines, ...), given as a dict of
``name -> [bool]`` cells the inspector flips in place.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from imgui_bundle import imgui

from ..anim.foot_ik_settings import METHODS, FootIKSettings
from ..errors import AnimaError

WINDOW_TITLE = "Inspector"


@dataclass
class InspectedCharacter:
    """One entry of the inspector: a name, its foot-IK settings, and where its animator
    playback lives (``animator``: an AnimatorGroup, ``index``: its row)."""

    name: str
    settings: FootIKSettings | None
    animator: object = None
    index: int = 0
    curve_names: tuple[str, ...] = ()


@dataclass
class Inspector:
    characters: list[InspectedCharacter] = field(default_factory=list)
    toggles: dict[str, list[bool]] = field(default_factory=dict)
    layers: tuple[str, ...] = ()
    message: str = ""
    widget_rects: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)
    changes: int = 0

    # ---- changes ----------------------------------------------------------------------------
    def apply(self, settings: FootIKSettings, pointer: str, value) -> bool:
        """Set one value now (what a widget does); False and a message if it is rejected."""
        try:
            settings.set(pointer, value)
        except AnimaError as exc:
            self.message = str(exc)
            return False
        self.changes += 1
        self.message = ""
        return True

    def save(self, settings: FootIKSettings) -> None:
        try:
            path = settings.save()
        except (AnimaError, OSError) as exc:
            self.message = f"cannot save: {exc}"
            return
        self.message = f"saved {path}"

    # ---- drawing ----------------------------------------------------------------------------
    def _rect(self, key: str) -> None:
        """Remember the last widget's frame (without its label) in target pixels."""
        lo, hi = imgui.get_item_rect_min(), imgui.get_item_rect_max()
        x1 = min(hi.x, lo.x + imgui.calc_item_width())
        self.widget_rects[key] = (lo.x, lo.y, x1, hi.y)

    def draw(self, size: tuple[int, int]) -> None:
        """Build this frame's inspector window (between ImguiLayer.new_frame and render)."""
        w, h = size
        s = max(0.6, min(w / 1280.0, h / 720.0))
        pw = min(w * 0.45, 440 * s)
        imgui.set_next_window_pos((w - pw - 8, 8), imgui.Cond_.always)
        imgui.set_next_window_size((pw, h - 16), imgui.Cond_.always)
        imgui.set_next_window_bg_alpha(0.88)
        flags = imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize | imgui.WindowFlags_.no_collapse
        imgui.begin(WINDOW_TITLE, None, flags)
        imgui.push_item_width(pw * 0.5)
        if self.toggles:
            if imgui.collapsing_header("Debug", imgui.TreeNodeFlags_.default_open):
                for name, cell in self.toggles.items():
                    changed, v = imgui.checkbox(name, cell[0])
                    self._rect(f"toggle:{name}")
                    if changed:
                        cell[0] = v
        seen: set[int] = set()
        for ci, ch in enumerate(self.characters):
            imgui.push_id(f"char{ci}")
            st = ch.settings
            if st is not None and id(st) not in seen:
                seen.add(id(st))
                self._settings(ch, st, first=ci == 0)
            if ch.animator is not None:
                self._animator(ch, first=ci == 0)
            imgui.pop_id()
        if self.message:
            imgui.separator()
            imgui.text_wrapped(self.message)
        imgui.pop_item_width()
        imgui.end()

    def _settings(self, ch: InspectedCharacter, st: FootIKSettings, first: bool) -> None:
        flags = imgui.TreeNodeFlags_.default_open if first else 0
        if not imgui.collapsing_header(f"Foot IK: {ch.name}", flags):
            return
        key = ch.name
        cur = METHODS.index(st.method) if st.method in METHODS else 0
        changed, idx = imgui.combo("method", cur, list(METHODS))
        self._rect(f"{key}:/method")
        if changed and idx != cur:
            self.apply(st, "/method", METHODS[idx])
        if st.file:
            if imgui.button("Save to file"):
                self.save(st)
            self._rect(f"{key}:save")
            imgui.same_line()
            imgui.text_disabled(st.file.rsplit("/", 1)[-1])
        for pointer, f, value in st.fields():
            if pointer == "/method":
                continue
            label = f.key
            if pointer == "/beyond/kneeHints":
                imgui.separator_text("beyond the thesis (full)")
            if f.kind == "float":
                changed, v = imgui.slider_float(label, float(value), float(f.lo), float(f.hi), "%.3f")
                self._rect(f"{key}:{pointer}")
                if changed:
                    self.apply(st, pointer, float(v))
            elif f.kind == "vec3":
                lo = max(float(f.lo), 1e-3) if f.lo_open else float(f.lo)
                changed, v = imgui.slider_float3(label, list(value), lo, float(f.hi), "%.3f")
                self._rect(f"{key}:{pointer}")
                if changed:
                    self.apply(st, pointer, [max(lo, float(c)) for c in v])
            elif f.kind == "bool":
                changed, v = imgui.checkbox(label, bool(value))
                self._rect(f"{key}:{pointer}")
                if changed:
                    self.apply(st, pointer, bool(v))
            elif f.kind == "name":
                names = list(ch.curve_names) or [value]
                if value not in names:
                    names = [value, *names]
                cur = names.index(value)
                changed, idx = imgui.combo(label, cur, names)
                self._rect(f"{key}:{pointer}")
                if changed and idx != cur:
                    self.apply(st, pointer, names[idx])
            elif f.kind == "names":
                imgui.text(f"{label}:")
                for li, layer in enumerate(self.layers or tuple(value)):
                    on = layer in value
                    if li % 3:
                        imgui.same_line()
                    changed, v = imgui.checkbox(layer, on)
                    self._rect(f"{key}:{pointer}:{layer}")
                    if changed:
                        new = [n for n in (self.layers or value) if (n in value and n != layer) or (n == layer and v)]
                        if new:
                            self.apply(st, pointer, new)
                        else:
                            self.message = "groundLayer needs at least one layer"
            if f.doc and imgui.is_item_hovered():
                imgui.set_tooltip(f.doc)

    def _animator(self, ch: InspectedCharacter, first: bool) -> None:
        g, i = ch.animator, ch.index
        flags = imgui.TreeNodeFlags_.default_open if first else 0
        if not imgui.collapsing_header(f"Animator: {ch.name}", flags):
            return
        for li, layer in enumerate(g.defn.layers):
            state = g.state_name(i, li)
            src = g.fade_source_name(i, li)
            weight = float(g.layer_weights[i, li])
            fade = f"  (from {src}, {float(g.fade[i, li]):.2f})" if src else ""
            imgui.text(f"{layer.name}: {state}{fade}  w={weight:.2f}")
        imgui.separator_text("parameters")
        for col, (name, kind) in enumerate(zip(g.param_names, g.param_types)):
            v = float(g.params[i, col])
            imgui.text(f"{name} = {v:.3f}" if kind == "float" else f"{name} = {bool(v)}")
