"""How clip float curves and clip metadata live in a glTF file (our convention).

Float curves (``Clip.curves``, e.g. IKLeftFootWeight) are stored as **morph-target
weights of small helper nodes**, one node per curve name:

- node ``{"name": CURVE_NAME, "mesh": m, "extras": {"anima_curve": CURVE_NAME}}``, a scene
  root without children or skin;
- its mesh has one primitive: one POINTS vertex at the origin with one morph target whose
  displacement is zero (so it never draws anything visible), and ``weights: [0]``;
- a clip's curve is an ordinary glTF ``weights`` channel on that node (1 value per key,
  3 per key for CUBICSPLINE: in-tangent, value, out-tangent), so its own key times and
  interpolation survive.

This is standard animation data: the Khronos validator reports nothing for it (0 errors,
0 warnings, 0 infos), three.js animates it as a morph influence, and DCC tools keep it
through import / export. The alternative (extra samplers listed only in
``animation.extras``) is also valid, but each such sampler gets an ``UNUSED_OBJECT`` info
and tools drop it on re-export.

Clip metadata goes in ``animation.extras.anima``: ``{"nominal_speed": m/s, "cyclic": bool,
"frame_rate": fps or null}``; the rest of ``animation.extras`` is ``Clip.extras``.
``Model.extras`` is the root ``extras`` object.
"""

from __future__ import annotations

from .document import Document, pointer

CURVE_KEY = "anima_curve"
CLIP_KEY = "anima"


def find_curve_nodes(doc: Document) -> dict[int, str]:
    """glTF node index -> curve name, for nodes that follow the helper convention."""
    out: dict[int, str] = {}
    nodes = doc.items("nodes")
    meshes = doc.items("meshes")
    for n, node in enumerate(nodes):
        ex = node.get("extras")
        if not isinstance(ex, dict) or not isinstance(ex.get(CURVE_KEY), str):
            continue
        where = pointer("nodes", n)
        m = node.get("mesh")
        ok = (isinstance(m, int) and not isinstance(m, bool) and 0 <= m < len(meshes)
              and not node.get("children") and "skin" not in node)
        if ok:
            prims = meshes[m].get("primitives")
            ok = (isinstance(prims, list) and len(prims) >= 1 and isinstance(prims[0], dict)
                  and isinstance(prims[0].get("targets"), list) and len(prims[0]["targets"]) == 1)
        if not ok:
            doc.warn(where, f"extras.{CURVE_KEY} is set but the node is not a curve helper "
                            "(needs a mesh with one morph target, no children, no skin); kept as a node")
            continue
        out[n] = ex[CURVE_KEY]
    return out


def clip_metadata(doc: Document, anim: dict, where: str) -> tuple[dict, dict]:
    """(our metadata, the remaining extras) of an animation."""
    ex = anim.get("extras")
    if ex is None:
        return {}, {}
    if not isinstance(ex, dict):
        doc.warn(f"{where}/extras", "extras is not an object; ignored")
        return {}, {}
    rest = {k: v for k, v in ex.items() if k != CLIP_KEY}
    meta = ex.get(CLIP_KEY, {})
    if not isinstance(meta, dict):
        doc.warn(f"{where}/extras/{CLIP_KEY}", "clip metadata is not an object; ignored")
        return {}, rest
    mw = f"{where}/extras/{CLIP_KEY}"
    out = {}
    v = doc.field(meta, mw, "nominal_speed", "number", minimum=0.0)
    if v is not None:
        out["nominal_speed"] = v
    v = doc.field(meta, mw, "cyclic", "bool")
    if v is not None:
        out["cyclic"] = v
    v = doc.field(meta, mw, "frame_rate", "number", minimum=0.0)
    if v is not None and v > 0:
        out["frame_rate"] = v
    return out, rest
