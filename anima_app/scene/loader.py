"""``load_scene(path) -> SceneDef``: read and validate a scene file (docs/scene-format.md).

Every check runs before anything is built, and every failure is a :class:`SceneError`
naming the file, the JSON path (``/elements/3/size/1``) and the problem: bad JSON (line and
column), wrong format or version, missing field, wrong type, unknown key, unknown element or
collider kind, NaN or infinity, out-of-range or non-positive sizes, duplicate names, and
references (routes, speed zones, cameras, holes) to names that do not exist.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import SceneError
from ..resources import scene_path
from .defs import (
    COLLIDER_KINDS,
    ELEMENT_KINDS,
    Ambient,
    BoxElement,
    Bump,
    CameraPreset,
    Environment,
    Flight,
    Fog,
    HeightfieldElement,
    RampElement,
    Route,
    SceneDef,
    Sky,
    Spawn,
    SpeedZone,
    StairsElement,
    Step,
    Sun,
)
from .layout import BoxPart, HeightfieldPart, cosine_bumps, heading, subtract_rects, wedge, yaw_matrix
from .reader import Reader, parse_json, pointer

FORMAT = "anima-scene"
VERSION = 1

MAX_COORD = 1000.0  # |x|, |y|, |z| of any position (m)
MAX_SIZE = 500.0  # largest box edge (m)

# Default walking speed (m/s) and label of the speed zones the issue names.
DEFAULT_SPEED_ZONES = {
    "red": (0.6, "old man's walk"),
    "yellow": (1.4, "normal walk"),
    "green": (2.2, "fast walk"),
}

# element kind -> (its own keys, required among them, default collider, allowed colliders)
KIND_KEYS = {
    "box": (("size", "holes"), ("size",), "box", ("box", "convex", "trimesh", "none")),
    "stairs": (("width", "flights"), ("width", "flights"), "boxes", ("boxes", "trimesh", "none")),
    "ramp": (
        ("width", "rise", "angle_deg"),
        ("width", "rise", "angle_deg"),
        "convex",
        ("convex", "trimesh", "none"),
    ),
    # trimesh by default: rapier 0.36's heightfield lets rays through exactly on grid lines
    "heightfield": (
        ("size", "cells", "bumps"),
        ("size", "cells"),
        "trimesh",
        ("trimesh", "heightfield", "none"),
    ),
}
COMMON_KEYS = (
    "name",
    "kind",
    "position",
    "yaw_deg",
    "color",
    "collider",
    "layers",
    "cast_shadows",
    "description",
)
DEFAULT_COLOR = "#a0a0a0"
DEFAULT_LAYERS = ("ground",)


def load_scene(path: str | Path) -> SceneDef:
    """Read, validate and build the scene at ``path`` (also looked up inside scenes/)."""
    p = scene_path(path)
    try:
        text = Path(p).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SceneError(p, "/", "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(p, "/", f"cannot read the file: {exc}") from None
    return parse_scene(text, p)


def parse_scene(text: str, path: str | Path = "<memory>") -> SceneDef:
    """Validate and build a scene from JSON text (``path`` names it in errors)."""
    return _SceneParser(path).parse(parse_json(text, path))


class _SceneParser:
    def __init__(self, path):
        self.path = Path(path)
        self.r = Reader(path)

    # ------------------------------------------------------------------------------------
    def parse(self, doc) -> SceneDef:
        r = self.r
        if not isinstance(doc, dict):
            r.fail("/", "a scene file must be a JSON object")
        if "format" not in doc:
            r.fail("/format", f"missing required field 'format' (this is not an {FORMAT!r} file?)")
        fmt = r.string(doc["format"], "/format")
        if fmt != FORMAT:
            r.fail("/format", f"wrong format {fmt!r}: expected {FORMAT!r}")
        if "version" not in doc:
            r.fail("/version", "missing required field 'version'")
        version = r.integer(doc["version"], "/version", 0, 1_000_000)
        if version != VERSION:
            r.fail("/version", f"unsupported version {version} (this build reads version {VERSION})")
        r.obj(
            doc,
            "/",
            required=("format", "version", "elements", "spawn", "environment"),
            optional=("name", "description", "layers", "points", "routes", "speed_zones", "cameras"),
        )
        name = r.name(doc["name"], "/name") if "name" in doc else self.path.stem
        description = r.string(doc.get("description", ""), "/description")

        layers = self._layers(doc.get("layers", list(DEFAULT_LAYERS)), "/layers")
        elements = self._elements(doc["elements"], "/elements", layers)
        by_name = {e.name: e for e in elements}
        spawn = self._spawn(doc["spawn"], "/spawn")
        points = self._points(doc.get("points", {}), "/points")
        routes = self._routes(doc.get("routes", {}), "/routes", points)
        zones = self._speed_zones(doc.get("speed_zones", []), "/speed_zones", by_name)
        cameras = self._cameras(doc.get("cameras", {}), "/cameras", by_name)
        env = self._environment(doc["environment"], "/environment")
        return SceneDef(
            path=self.path,
            name=name,
            version=version,
            layers=layers,
            elements=elements,
            spawn=spawn,
            points=MappingProxyType(points),
            routes=MappingProxyType(routes),
            speed_zones=zones,
            cameras=MappingProxyType(cameras),
            environment=env,
            description=description,
            _by_name=MappingProxyType(by_name),
        )

    # ---- small pieces -------------------------------------------------------------------
    def _position(self, v, path) -> np.ndarray:
        return self.r.vec(v, path, 3, -MAX_COORD, MAX_COORD)

    def _yaw(self, d, path) -> float:
        return math.radians(self.r.num(d.get("yaw_deg", 0.0), pointer(path, "yaw_deg"), -360.0, 360.0))

    def _layers(self, v, path) -> tuple[str, ...]:
        r = self.r
        arr = r.array(v, path, 1, 32)
        out: list[str] = []
        for i, x in enumerate(arr):
            n = r.name(x, pointer(path, i))
            if n in out:
                r.fail(pointer(path, i), f"duplicate layer name {n!r}")
            out.append(n)
        return tuple(out)

    # ---- elements -------------------------------------------------------------------------
    def _elements(self, v, path, layers) -> tuple:
        r = self.r
        arr = r.array(v, path, 1, 10_000)
        specs = []
        seen: dict[str, int] = {}
        for i, e in enumerate(arr):
            ep = pointer(path, i)
            if not isinstance(e, dict):
                r.fail(ep, f"an element must be an object, got {type(e).__name__}")
            if "kind" not in e:
                r.fail(pointer(ep, "kind"), "missing required field 'kind'")
            kind = r.string(e["kind"], pointer(ep, "kind"), ELEMENT_KINDS, what="element kind")
            own, own_req, default_collider, allowed = KIND_KEYS[kind]
            r.obj(e, ep, required=("name", "kind", "position") + own_req, optional=COMMON_KEYS + own)
            name = r.name(e["name"], pointer(ep, "name"))
            if name in seen:
                r.fail(
                    pointer(ep, "name"),
                    f"duplicate element name {name!r} (also at {pointer(path, seen[name])})",
                )
            seen[name] = i
            collider = r.string(e.get("collider", default_collider), pointer(ep, "collider"))
            if collider not in COLLIDER_KINDS:
                r.fail(
                    pointer(ep, "collider"),
                    f"unknown collider kind {collider!r} (expected one of: {', '.join(COLLIDER_KINDS)})",
                )
            if collider not in allowed:
                r.fail(
                    pointer(ep, "collider"),
                    f"collider kind {collider!r} does not fit a {kind} element "
                    f"(use one of: {', '.join(allowed)})",
                )
            el_layers = self._element_layers(
                e.get("layers", list(DEFAULT_LAYERS)), pointer(ep, "layers"), layers
            )
            common = dict(
                name=name,
                kind=kind,
                index=i,
                position=self._position(e["position"], pointer(ep, "position")),
                yaw=self._yaw(e, ep),
                color=r.color(e.get("color", DEFAULT_COLOR), pointer(ep, "color")),
                collider=collider,
                layers=el_layers,
                layer_bits=sum(1 << layers.index(n) for n in el_layers),
                description=r.string(e.get("description", ""), pointer(ep, "description")),
                cast_shadows=r.boolean(e.get("cast_shadows", True), pointer(ep, "cast_shadows")),
            )
            specs.append((ep, e, common))
        built = {}
        # boxes with holes need the other elements' footprints: build them last
        for ep, e, common in sorted(specs, key=lambda s: bool(s[1].get("holes"))):
            kind = common["kind"]
            if kind == "box":
                built[common["index"]] = self._box(e, ep, common, built)
            elif kind == "stairs":
                built[common["index"]] = self._stairs(e, ep, common)
            elif kind == "ramp":
                built[common["index"]] = self._ramp(e, ep, common)
            else:
                built[common["index"]] = self._heightfield(e, ep, common)
        return tuple(built[i] for i in range(len(specs)))

    def _element_layers(self, v, path, declared) -> tuple[str, ...]:
        r = self.r
        arr = r.array(v, path, 1, 32)
        out: list[str] = []
        for i, x in enumerate(arr):
            n = r.string(x, pointer(path, i))
            if n not in declared:
                r.fail(pointer(path, i), f"unknown layer {n!r} (declared in /layers: {', '.join(declared)})")
            if n in out:
                r.fail(pointer(path, i), f"layer {n!r} is listed twice")
            out.append(n)
        return tuple(out)

    def _box(self, e, ep, c, built) -> BoxElement:
        r = self.r
        size = r.vec(e["size"], pointer(ep, "size"), 3, 0.0, MAX_SIZE, lo_open=True)
        pos, yaw = c["position"], c["yaw"]
        center = pos + np.array([0.0, 0.5 * size[1], 0.0])
        holes = []
        if "holes" in e:
            hp = pointer(ep, "holes")
            arr = r.array(e["holes"], hp, 0, 64)
            if arr and abs(math.sin(yaw)) > 1e-9:
                r.fail(pointer(ep, "yaw_deg"), "a box with holes must not be turned (yaw 0 or 180)")
            if arr and c["collider"] == "convex":
                r.fail(pointer(ep, "collider"), "a box with holes cannot have a convex collider")
            names = {b.name: b for b in built.values()}
            bmin = pos[[0, 2]] - 0.5 * size[[0, 2]]
            bmax = pos[[0, 2]] + 0.5 * size[[0, 2]]
            for k, hn in enumerate(arr):
                kp = pointer(hp, k)
                hn = r.string(hn, kp)
                if hn == c["name"]:
                    r.fail(kp, "a box cannot cut a hole for itself")
                if hn not in names:
                    r.fail(
                        kp,
                        f"names no element {hn!r} (holes must name elements that are not boxes with holes)",
                    )
                lo, hi = names[hn].bounds
                hmin, hmax = lo[[0, 2]], hi[[0, 2]]
                if np.any(hmin < bmin - 1e-9) or np.any(hmax > bmax + 1e-9):
                    r.fail(kp, f"the footprint of {hn!r} is not inside this box's footprint")
                holes.append((hmin, hmax))
        if holes:
            half_y = 0.5 * size[1]
            parts = [
                BoxPart(
                    [0.5 * (lo[0] + hi[0]), center[1], 0.5 * (lo[1] + hi[1])],
                    [0.5 * (hi[0] - lo[0]), half_y, 0.5 * (hi[1] - lo[1])],
                    0.0,
                )
                for lo, hi in subtract_rects(bmin, bmax, holes)
            ]
        else:
            parts = [BoxPart(center, 0.5 * size, yaw)]
        return BoxElement(**c, parts=tuple(parts), size=size, holes=tuple(e.get("holes", ())))

    def _stairs(self, e, ep, c) -> StairsElement:
        r = self.r
        width = r.num(e["width"], pointer(ep, "width"), 0.0, 20.0, lo_open=True)
        fp = pointer(ep, "flights")
        flights_in = r.array(e["flights"], fp, 1, 16)
        flights: list[Flight] = []
        steps: list[Step] = []
        base = float(c["position"][1])
        p = np.array(c["position"], dtype=np.float64)
        yaw = c["yaw"]
        h = 0.0  # height above the base
        for fi, f in enumerate(flights_in):
            fpi = pointer(fp, fi)
            r.obj(f, fpi, required=("risers", "tread"), optional=("landing", "turn_deg"))
            rp = pointer(fpi, "risers")
            risers = []
            for k, x in enumerate(r.array(f["risers"], rp, 1, 64)):
                v = r.num(x, pointer(rp, k), -1.0, 1.0)
                if abs(v) < 0.01:
                    r.fail(pointer(rp, k), f"a riser must be at least 0.01 m up or down, got {v:g}")
                risers.append(v)
            tp = pointer(fpi, "tread")
            if isinstance(f["tread"], list):
                tr = r.array(f["tread"], tp, len(risers), len(risers))
                treads = [r.num(x, pointer(tp, k), 0.05, 5.0) for k, x in enumerate(tr)]
            else:
                treads = [r.num(f["tread"], tp, 0.05, 5.0)] * len(risers)
            landing = r.num(f.get("landing", 0.0), pointer(fpi, "landing"), 0.0, 50.0)
            turn_deg = r.num(f.get("turn_deg", 0.0), pointer(fpi, "turn_deg"), -90.0, 90.0)
            if turn_deg not in (-90.0, 0.0, 90.0):
                r.fail(pointer(fpi, "turn_deg"), f"a turn must be -90, 0 or 90 degrees, got {turn_deg:g}")
            if turn_deg and landing < width - 1e-9:
                r.fail(
                    pointer(fpi, "landing"),
                    f"a turn needs a landing at least as deep as the stairs are wide "
                    f"({width:g} m), got {landing:g}",
                )
            d = heading(yaw)
            for k, (rise, t) in enumerate(zip(risers, treads)):
                h += rise
                if h < -1e-9:
                    r.fail(pointer(rp, k), f"the stairs go below their base here ({h:+.3f} m)")
                h = max(h, 0.0)
                steps.append(self._step(fi, k, p + d * (0.5 * t), t, width, yaw, base, h, rise))
                p = p + d * t
            if landing > 0:
                centre = p + d * (0.5 * landing)
                steps.append(self._step(fi, -1, centre, landing, width, yaw, base, h, 0.0))
                if turn_deg:
                    yaw = yaw + math.radians(turn_deg)
                    p = centre + heading(yaw) * (0.5 * width)
                else:
                    p = p + d * landing
            elif turn_deg:
                r.fail(pointer(fpi, "turn_deg"), "a turn needs a landing (set 'landing')")
            flights.append(Flight(tuple(risers), tuple(treads), landing, math.radians(turn_deg)))
        steps = _close_cracks(steps, width)
        parts = tuple(s.box for s in steps if s.box is not None)
        if not parts:
            r.fail(fp, "the stairs never rise above their base")
        return StairsElement(**c, parts=parts, width=width, flights=tuple(flights), steps=tuple(steps))

    @staticmethod
    def _step(fi, k, centre_base, depth, width, yaw, base, h, rise) -> Step:
        """The tread of depth ``depth`` centred (at the base) on ``centre_base``, at height h."""
        top_center = np.array([centre_base[0], base + h, centre_base[2]])
        box = None
        if h > 1e-9:
            box = BoxPart(
                [centre_base[0], base + 0.5 * h, centre_base[2]], [0.5 * width, 0.5 * h, 0.5 * depth], yaw
            )
        top_center.flags.writeable = False
        return Step(fi, k, top_center, depth, width, yaw, rise, box)

    def _ramp(self, e, ep, c) -> RampElement:
        r = self.r
        width = r.num(e["width"], pointer(ep, "width"), 0.0, 50.0, lo_open=True)
        rise = r.num(e["rise"], pointer(ep, "rise"), 0.0, 20.0, lo_open=True)
        angle_deg = r.num(e["angle_deg"], pointer(ep, "angle_deg"), 1.0, 80.0)
        angle = math.radians(angle_deg)
        run = rise / math.tan(angle)
        part = wedge(c["position"], c["yaw"], width, run, rise)
        return RampElement(**c, parts=(part,), width=width, rise=rise, angle=angle, run=run)

    def _heightfield(self, e, ep, c) -> HeightfieldElement:
        r = self.r
        size = r.vec(e["size"], pointer(ep, "size"), 2, 0.0, MAX_SIZE, lo_open=True)
        cp = pointer(ep, "cells")
        cl = r.array(e["cells"], cp, 2, 2)
        cells = (r.integer(cl[0], pointer(cp, 0), 1, 1024), r.integer(cl[1], pointer(cp, 1), 1, 1024))
        if (cells[0] + 1) * (cells[1] + 1) > 1_000_000:
            r.fail(cp, f"too many grid vertices ({(cells[0] + 1) * (cells[1] + 1)} > 1000000)")
        bumps: list[Bump] = []
        bp = pointer(ep, "bumps")
        for k, b in enumerate(r.array(e.get("bumps", []), bp, 0, 1000)):
            kp = pointer(bp, k)
            r.obj(b, kp, required=("at", "radius", "height"))
            at = r.vec(b["at"], pointer(kp, "at"), 2, -MAX_SIZE, MAX_SIZE)
            radius = r.num(b["radius"], pointer(kp, "radius"), 0.0, 100.0, lo_open=True)
            height = r.num(b["height"], pointer(kp, "height"), 0.0, 5.0, lo_open=True)
            if abs(at[0]) + radius > 0.5 * size[0] + 1e-9 or abs(at[1]) + radius > 0.5 * size[1] + 1e-9:
                r.fail(kp, "the bump reaches outside the patch (keep |at| + radius within half the size)")
            bumps.append(Bump(float(at[0]), float(at[1]), radius, height))
        nx, nz = cells
        jj, ii = np.meshgrid(np.arange(nx + 1), np.arange(nz + 1))
        lx = (jj / nx - 0.5) * size[0]
        lz = (ii / nz - 0.5) * size[1]
        heights = cosine_bumps(lx, lz, [(b.x, b.z, b.radius, b.height) for b in bumps])
        part = HeightfieldPart(c["position"], c["yaw"], size, heights)
        return HeightfieldElement(**c, parts=(part,), size=size, cells=cells, bumps=tuple(bumps))

    # ---- spawn, points, routes -----------------------------------------------------------
    def _spawn(self, v, path) -> Spawn:
        r = self.r
        r.obj(v, path, required=("position",), optional=("yaw_deg",))
        return Spawn(self._position(v["position"], pointer(path, "position")), self._yaw(v, path))

    def _points(self, v, path) -> dict:
        r = self.r
        out = {}
        for k, p in r.mapping(v, path).items():
            out[k] = self._position(p, pointer(path, k))
            out[k].flags.writeable = False
        return out

    def _routes(self, v, path, points) -> dict:
        r = self.r
        out = {}
        for name, rv in r.mapping(v, path).items():
            rp = pointer(path, name)
            r.obj(rv, rp, required=("waypoints",), optional=("loop", "description"))
            loop = r.boolean(rv.get("loop", False), pointer(rp, "loop"))
            wp = pointer(rp, "waypoints")
            pts, pauses, names = [], [], []
            for i, w in enumerate(r.array(rv["waypoints"], wp, 2, 10_000)):
                ip = pointer(wp, i)
                pause, pname = 0.0, None
                if isinstance(w, str):
                    pname, where = w, ip
                else:
                    r.obj(w, ip, optional=("point", "at", "pause"))
                    if ("point" in w) == ("at" in w):
                        r.fail(
                            ip, "a waypoint needs exactly one of 'point' (a named point) or 'at' ([x, y, z])"
                        )
                    pause = r.num(w.get("pause", 0.0), pointer(ip, "pause"), 0.0, 3600.0)
                    if "point" in w:
                        pname, where = r.string(w["point"], pointer(ip, "point")), pointer(ip, "point")
                    else:
                        pts.append(self._position(w["at"], pointer(ip, "at")))
                if pname is not None:
                    if pname not in points:
                        known = ", ".join(sorted(points)) or "none"
                        r.fail(where, f"names no point {pname!r} (points in /points: {known})")
                    pts.append(points[pname])
                names.append(pname)
                pauses.append(pause)
            P = np.array(pts)
            if loop:
                seg = np.linalg.norm(P - np.roll(P, 1, axis=0), axis=1)
            else:
                seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
            if np.any(seg < 1e-6):
                k = int(np.argmin(seg))
                r.fail(wp, f"two consecutive waypoints are the same point (around waypoint {k})")
            out[name] = Route(
                name,
                P,
                np.array(pauses),
                loop,
                tuple(names),
                r.string(rv.get("description", ""), pointer(rp, "description")),
            )
        return out

    def _speed_zones(self, v, path, by_name) -> tuple:
        r = self.r
        out: list[SpeedZone] = []
        seen: dict[str, str] = {}
        for i, z in enumerate(r.array(v, path, 0, 1000)):
            zp = pointer(path, i)
            r.obj(z, zp, required=("name", "element"), optional=("speed", "label", "description"))
            name = r.name(z["name"], pointer(zp, "name"))
            if any(o.name == name for o in out):
                r.fail(pointer(zp, "name"), f"duplicate speed zone name {name!r}")
            el = r.string(z["element"], pointer(zp, "element"))
            if el not in by_name:
                r.fail(pointer(zp, "element"), f"names no element {el!r}")
            elem = by_name[el]
            if not isinstance(elem, BoxElement) or elem.holes:
                r.fail(
                    pointer(zp, "element"),
                    f"a speed zone must be on a box without holes; {el!r} is a {elem.kind}",
                )
            if el in seen:
                r.fail(pointer(zp, "element"), f"element {el!r} already has speed zone {seen[el]!r}")
            seen[el] = name
            default = DEFAULT_SPEED_ZONES.get(name)
            if "speed" in z:
                speed = r.num(z["speed"], pointer(zp, "speed"), 0.0, 20.0, lo_open=True)
            elif default is not None:
                speed = default[0]
            else:
                r.fail(
                    pointer(zp, "speed"),
                    f"missing required field 'speed' (only {', '.join(DEFAULT_SPEED_ZONES)} have defaults)",
                )
            label = r.string(z.get("label", default[1] if default else name), pointer(zp, "label"))
            corners = elem.parts[0].corners()
            top = elem.top
            lo = np.array([corners[:, 0].min(), top, corners[:, 2].min()])
            hi = np.array([corners[:, 0].max(), top, corners[:, 2].max()])
            desc = r.string(z.get("description", ""), pointer(zp, "description"))
            out.append(SpeedZone(name, el, speed, label, lo, hi, desc))
        return tuple(out)

    def _cameras(self, v, path, by_name) -> dict:
        r = self.r
        out = {}
        for name, cv in r.mapping(v, path).items():
            cp = pointer(path, name)
            r.obj(cv, cp, required=("eye", "look_at"), optional=("fov_deg", "frames", "description"))
            eye = self._position(cv["eye"], pointer(cp, "eye"))
            look = self._position(cv["look_at"], pointer(cp, "look_at"))
            if np.linalg.norm(look - eye) < 1e-3:
                r.fail(pointer(cp, "look_at"), "is the same point as 'eye'")
            fov = r.num(cv.get("fov_deg", 60.0), pointer(cp, "fov_deg"), 1.0, 170.0)
            frames = []
            fp = pointer(cp, "frames")
            for i, f in enumerate(r.array(cv.get("frames", []), fp, 0, 10_000)):
                f = r.string(f, pointer(fp, i))
                if f not in by_name:
                    r.fail(pointer(fp, i), f"names no element {f!r}")
                frames.append(f)
            desc = r.string(cv.get("description", ""), pointer(cp, "description"))
            out[name] = CameraPreset(name, eye, look, fov, tuple(frames), desc)
        return out

    def _environment(self, v, path) -> Environment:
        r = self.r
        r.obj(v, path, required=("sun", "sky", "ambient", "fog"))
        sp = pointer(path, "sun")
        s = r.obj(v["sun"], sp, required=("direction", "color", "intensity"))
        d = r.vec(s["direction"], pointer(sp, "direction"), 3, -1e3, 1e3)
        n = float(np.linalg.norm(d))
        if n < 1e-6:
            r.fail(pointer(sp, "direction"), "must not be the zero vector")
        d = d / n
        if d[1] >= 0.0:
            r.fail(
                pointer(sp, "direction"),
                "the sun must shine downward (direction y < 0: the way the light travels)",
            )
        sun = Sun(
            d,
            r.color(s["color"], pointer(sp, "color")),
            r.num(s["intensity"], pointer(sp, "intensity"), 0.0, 100.0),
        )
        kp = pointer(path, "sky")
        k = r.obj(v["sky"], kp, required=("zenith", "horizon", "ground"))
        sky = Sky(*(r.color(k[c], pointer(kp, c)) for c in ("zenith", "horizon", "ground")))
        ap = pointer(path, "ambient")
        a = r.obj(v["ambient"], ap, required=("sky", "ground", "intensity"))
        amb = Ambient(
            r.color(a["sky"], pointer(ap, "sky")),
            r.color(a["ground"], pointer(ap, "ground")),
            r.num(a["intensity"], pointer(ap, "intensity"), 0.0, 10.0),
        )
        gp = pointer(path, "fog")
        g = r.obj(v["fog"], gp, required=("color", "start", "end"))
        start = r.num(g["start"], pointer(gp, "start"), 0.0, 1e5)
        end = r.num(g["end"], pointer(gp, "end"), 0.0, 1e5)
        if end <= start:
            r.fail(pointer(gp, "end"), f"must be greater than 'start' ({start:g}), got {end:g}")
        fog = Fog(r.color(g["color"], pointer(gp, "color")), start, end)
        return Environment(sun, sky, amb, fog)


CRACK_OVERLAP = 0.05  # m a step's box reaches under its taller neighbour


def _close_cracks(steps: list[Step], width: float) -> list[Step]:
    """Extend each step's box a little under its taller (or as tall) neighbour.

    Boxes that only touch leave an f32 crack along their shared face through which a ray can
    slip. Reaching under the neighbour changes nothing of the solid's shape (the extension is
    inside the neighbour), but closes the crack. A landing is only extended sideways (after
    a turn) when it is exactly as deep as the stairs are wide, so that nothing pokes out.
    """
    out = list(steps)
    for i in range(len(out) - 1):
        a, b = out[i], out[i + 1]
        if a.box is None or b.box is None:
            continue
        u = heading(b.yaw)  # the way from a to b
        if a.top <= b.top:
            low, high, direction = i, b, u
        else:
            low, high, direction = i + 1, a, -u
        s = out[low]
        extent = (
            abs(float(np.dot(direction, heading(high.yaw)))) * high.depth
            + abs(float(np.dot(direction, [heading(high.yaw)[2], 0.0, -heading(high.yaw)[0]]))) * high.width
        )
        delta = min(CRACK_OVERLAP, 0.5 * extent)
        local = np.asarray(direction) @ yaw_matrix(s.yaw)  # world -> the box's own axes
        axis = 0 if abs(local[0]) > abs(local[2]) else 2
        if axis == 0 and s.is_landing and abs(s.depth - width) > 1e-9:
            continue
        he = np.array(s.box.half_extents)
        he[axis] += 0.5 * delta
        box = BoxPart(np.asarray(s.box.center) + direction * (0.5 * delta), he, s.box.yaw)
        out[low] = Step(s.flight, s.index, s.top_center, s.depth, s.width, s.yaw, s.rise, box)
    return out
