"""glTF animations to runtime ``Clip``s (tracks on skeleton joints, float curves).

Per channel: the sampler's input must be SCALAR FLOAT key times, finite and strictly
increasing; the output must have the path's format (translation / scale: VEC3 FLOAT;
rotation: VEC4 FLOAT or normalized 8/16-bit; weights: SCALAR FLOAT or normalized) and
``count`` (x3 for CUBICSPLINE: in-tangent, value, out-tangent per key). Refused: broken
references, wrong formats or counts, non-increasing times, two channels of one animation
on the same node and path.

Sanitised with a warning: negative key times (kept: the clip starts before 0), a
CUBICSPLINE sampler with a single key (constant), missing input bounds. Skipped with a
warning: channels on nodes outside the skeleton, ``weights`` channels (morph targets are
not supported) except those of curve-helper nodes, which become ``Clip.curves``, and
KHR_animation_pointer channels. A channel without ``target.node`` is skipped (glTF allows
it for extensions).

Clips keep their key times: a clip whose first key is after 0 holds its first value
before it (three.js does the same). Rotation values are normalised (``Track``).
"""

from __future__ import annotations

import numpy as np

from ...anim.clip import Clip, CurveTrack, Track
from ...errors import JobError
from .accessors import AccessorReader
from .curves import clip_metadata
from .document import MAX_ITEMS, Document, pointer
from .scene import NodeTable

PATHS = ("translation", "rotation", "scale", "weights")
INTERPOLATIONS = ("LINEAR", "STEP", "CUBICSPLINE")
_NORM_INT = (5120, 5121, 5122, 5123)
_OUTPUT = {
    "translation": ("VEC3", (5126,)),
    "scale": ("VEC3", (5126,)),
    "rotation": ("VEC4", (5126,) + _NORM_INT),
    "weights": ("SCALAR", (5126,) + _NORM_INT),
}


def read_clips(doc: Document, acc: AccessorReader, table: NodeTable) -> list[Clip]:
    cache: dict = {}
    anims = doc.items("animations")
    total = sum(len(a["channels"]) for a in anims if isinstance(a.get("channels"), list))
    if total > MAX_ITEMS:
        raise doc.error("/animations", f"{total} animation channels are more than the {MAX_ITEMS} supported")
    return [_read_animation(doc, acc, table, ai, anim, cache) for ai, anim in enumerate(anims)]


def _read_sampler(doc: Document, acc: AccessorReader, aw: str, samplers: list, si: int, path: str,
                  cache: dict):
    sw = f"{aw}/samplers/{si}"
    s = samplers[si]
    if not isinstance(s, dict):
        raise doc.error(sw, "sampler must be an object")
    interp = doc.field(s, sw, "interpolation", "string", default="LINEAR", enum=INTERPOLATIONS)
    ii = doc.ref(s, sw, "input", "accessors", required=True)
    oi = doc.ref(s, sw, "output", "accessors", required=True)
    key = (ii, oi, interp, path)  # samplers sharing accessors (across animations too) are read once
    if key in cache:
        return cache[key]
    inp = acc.info(ii)
    if inp.type != "SCALAR" or inp.component_type != 5126 or inp.normalized:
        raise doc.error(f"{sw}/input", f"key times must be a SCALAR FLOAT accessor; accessor {ii} is "
                                       f"{inp.describe()}")
    if inp.min is None or inp.max is None:
        doc.warn(pointer("accessors", ii), "animation input accessor has no min / max (the data is used)")
    want_type, want_ct = _OUTPUT[path]
    out = acc.info(oi)
    if out.type != want_type or out.component_type not in want_ct or \
            (out.component_type != 5126 and not out.normalized):
        raise doc.error(f"{sw}/output", f"{path} values must be {want_type} FLOAT"
                                        f"{' or normalized 8/16-bit integers' if len(want_ct) > 1 else ''}; "
                                        f"accessor {oi} is {out.describe()}")
    K = inp.count
    per = 3 if interp == "CUBICSPLINE" else 1
    if path == "weights":
        if out.count % (K * per):
            raise doc.error(f"{sw}/output", f"{out.count} weight values are not a multiple of "
                                            f"{K * per} ({K} keys{' x 3' if per == 3 else ''})")
    elif out.count != K * per:
        raise doc.error(f"{sw}/output", f"{K} key times need {K * per} output values"
                                        f"{' (in-tangent, value, out-tangent per key)' if per == 3 else ''}, "
                                        f"accessor {oi} has {out.count}")
    if interp == "CUBICSPLINE" and K < 2:
        doc.warn(f"{sw}/input", "CUBICSPLINE with a single key: a constant value")
    if not acc.has_data(ii):
        doc.warn(f"{sw}/input", f"key-time accessor {ii} has no data (all zeros); its channels are skipped")
        cache[key] = None
        return None
    times = acc.read(ii, usage="animation")[:, 0].astype(np.float64)
    if K > 1 and np.any(np.diff(times) <= 0):
        k = int(np.nonzero(np.diff(times) <= 0)[0][0]) + 1
        raise doc.error(pointer("accessors", ii), f"key time {k} ({times[k]:.9g}) is not greater than the "
                                                  f"one before it ({times[k - 1]:.9g})")
    if times[0] < 0:
        doc.warn(pointer("accessors", ii), f"key times start at {times[0]:.6g} < 0 (kept)")
    values = acc.read(oi, usage="animation").astype(np.float64)
    if path == "rotation":
        q = values if per == 1 else values[1::3]
        off = np.abs(np.linalg.norm(q, axis=1) - 1.0) > 5e-3  # 8-bit keys are only good to ~1/127
        if np.any(off):
            doc.warn(pointer("accessors", oi), f"{int(off.sum())} rotation keys are not unit quaternions "
                                               "(normalised)")
    cache[key] = (interp, times, values, ii, oi)
    return cache[key]


def _read_animation(doc: Document, acc: AccessorReader, table: NodeTable, ai: int, anim: dict,
                    cache: dict) -> Clip:
    aw = pointer("animations", ai)
    name = doc.field(anim, aw, "name", "string") or f"animation_{ai}"
    channels = doc.field(anim, aw, "channels", "array", required=True)
    samplers = doc.field(anim, aw, "samplers", "array", required=True)
    tracks: list[Track] = []
    curves: list[CurveTrack] = []
    targets: dict[tuple[int, str], int] = {}
    skipped_weights = 0
    for ci, ch in enumerate(channels):
        cw = f"{aw}/channels/{ci}"
        if not isinstance(ch, dict):
            raise doc.error(cw, "channel must be an object")
        si = doc.field(ch, cw, "sampler", "int", required=True, minimum=0)
        if si >= len(samplers):
            raise doc.error(f"{cw}/sampler", f"refers to sampler {si}, the animation has {len(samplers)}")
        tgt = doc.field(ch, cw, "target", "object", required=True)
        tw = f"{cw}/target"
        node = doc.ref(tgt, tw, "node", "nodes")
        path = doc.field(tgt, tw, "path", "string", required=True)
        if path not in PATHS:
            if path == "pointer":
                doc.warn(tw, "KHR_animation_pointer channel skipped (not supported)")
                continue
            raise doc.error(f"{tw}/path", f"path {path!r} is not one of {list(PATHS)}")
        if node is None:
            continue  # allowed when an extension defines the target; nothing for us to animate
        if (node, path) in targets:
            raise doc.error(tw, f"channels {targets[(node, path)]} and {ci} both animate the {path} "
                                f"of node {node}")
        targets[(node, path)] = ci
        if node in table.matrix_nodes and path != "weights":
            doc.warn(tw, f"node {node} is given by a matrix; its decomposed TRS is animated")
        sampled = _read_sampler(doc, acc, aw, samplers, si, path, cache)
        if sampled is None:
            continue
        interp, times, values, ii, oi = sampled
        if path == "weights":
            cname = table.curve_nodes.get(node)
            if cname is None:
                skipped_weights += 1
                continue
            if values.shape[0] != times.shape[0] * (3 if interp == "CUBICSPLINE" else 1):
                raise doc.error(f"{aw}/samplers/{si}/output", f"curve {cname!r} needs one weight per key")
            curves.append(_make(doc, cw, CurveTrack, name=cname, interp=interp, times=times,
                                values=values[:, 0]))
            continue
        joint = table.skel_of.get(node)
        if joint is None:
            doc.warn(cw, f"node {node} is not in the scene's hierarchy; channel skipped")
            continue
        tracks.append(_make(doc, cw, Track, joint=joint, path=path, interp=interp, times=times,
                            values=values))
    if skipped_weights:
        doc.warn(aw, f"{skipped_weights} morph-target 'weights' channel(s) dropped "
                     "(morph targets are not supported)")
    meta, extras = clip_metadata(doc, anim, aw)
    return Clip(name=name, tracks=tuple(tracks), curves=tuple(curves), extras=extras, **meta)


def _make(doc: Document, where: str, cls, *, interp: str, times: np.ndarray, values: np.ndarray, **kw):
    if interp == "CUBICSPLINE":
        v = values.reshape((times.shape[0], 3) + values.shape[1:])
        kw.update(values=v[:, 1], in_tangents=v[:, 0], out_tangents=v[:, 2])
    else:
        kw.update(values=values)
    try:
        return cls(interpolation=interp, times=times, **kw)
    except JobError as exc:  # our checks above should have caught it; name the place anyway
        raise doc.error(where, str(exc)) from None
