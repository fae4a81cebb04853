"""The measured figures of a built character (what docs/characters.md quotes)."""

from __future__ import annotations

from .build import Built
from .clips import LOCOMOTION
from .measure import foot_slide, limb_sections, skirt_stretch


def character_report(b: Built) -> dict:
    m = b.model
    cm = b.mesh
    slide = {}
    for name in LOCOMOTION:
        s = foot_slide(cm, m.clip(name))
        slide[name] = {side: round(v[0] * 1000.0, 3) for side, v in s.items()}
    sections = {limb: [{"where": w, "distance_cm": round(d * 100, 2), "rest_cm2": round(a0 * 1e4, 2),
                        "bent_cm2": round(a1 * 1e4, 2), "ratio": round(q, 3)} for w, d, a0, a1, q in rows]
                for limb, rows in limb_sections(cm).items()}
    out = {
        "triangles": cm.num_triangles,
        "vertices": int(cm.positions.shape[0]),
        "bones": int(len(m.skins[0].joints)),
        "foot_slide_mm": slide,
        "hips_drop_cm": {k: round(r.hips_drop * 100, 2) for k, r in b.locomotion.items()},
        "sections": sections,
        "clips": {c.name: {"frames": int(c.extras.get("frames", 0)), "frame_rate": c.frame_rate,
                           "duration": round(c.duration, 4), "nominal_speed": c.nominal_speed,
                           "cyclic": c.cyclic, "curves": list(c.curve_names)} for c in m.clips},
    }
    sk = skirt_stretch(cm, m.clip("Walk"))
    if sk:
        out["skirt"] = sk
    return out
