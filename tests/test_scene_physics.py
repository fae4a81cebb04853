"""The test scene's geometry through rapier: every element is where and as high as the file
says, casts report the right distance / normal / element, speed zones cover the platforms
only, and the scene's dimensions meet issue 2's ranges (measured by casts, not restated)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from anima_app.mathx.transform import look_at, perspective
from anima_app.scene import (
    BoxElement,
    HeightfieldElement,
    RampElement,
    StairsElement,
    build_render_meshes,
    element_mesh,
    scene_bounds,
)
from anima_app.scene.layout import heading

MM = 1e-3
FOOT = (0.05, 0.02, 0.12)  # half extents of a foot-sized cast box


def down_hit(world, x, z, top=10.0, mask=None):
    hit = world.ray_cast((x, top, z), (0.0, -1.0, 0.0), 100.0, mask)
    assert hit is not None, f"nothing under ({x}, {z})"
    return hit


def tread_points(step, inset=0.03):
    """The tread's centre and four points just inside its corners."""
    d = heading(step.yaw)
    side = np.array([d[2], 0.0, -d[0]])
    a, b = 0.5 * step.depth - inset, 0.5 * step.width - inset
    c = np.asarray(step.top_center)
    return [c] + [c + d * sa * a + side * sb * b for sa in (-1, 1) for sb in (-1, 1)]


def stairs_of(scene):
    return [e for e in scene.elements if isinstance(e, StairsElement)]


# ---- heights of every element ------------------------------------------------------------------


def expected_tread_heights(stairs: StairsElement) -> list[float]:
    """Straight from the file's risers: cumulative sums from the base."""
    base, h, out = float(stairs.position[1]), 0.0, []
    for f in stairs.flights:
        for r in f.risers:
            h += r
            out.append(base + h)
    return out


@pytest.mark.parametrize("name", ["stairs_straight", "stairs_turn", "platform_green_stairs", "ledge_step"])
def test_every_step_is_hit_at_its_height(scene, world, name):
    st = scene.element(name)
    treads = st.treads
    expected = expected_tread_heights(st)
    assert len(treads) == len(expected)
    base = float(st.position[1])
    for step, h in zip(treads, expected):
        assert step.top == pytest.approx(h, abs=1e-9)
        for p in tread_points(step):
            hit = down_hit(world, p[0], p[2])
            assert hit.point[1] == pytest.approx(h, abs=MM), (name, step.flight, step.index)
            assert hit.element == (name if h > base + 1e-9 else "ground")
            assert hit.normal[1] == pytest.approx(1.0, abs=1e-4)
    for landing in (s for s in st.steps if s.is_landing):
        for p in tread_points(landing):
            assert down_hit(world, p[0], p[2]).point[1] == pytest.approx(landing.top, abs=MM)


def test_rays_between_two_steps_do_not_slip_through(scene, world):
    """Exactly on the face two step boxes share, a ray hits one of the two treads, never the
    ground below (the boxes overlap under the taller one: no f32 crack)."""
    for st in stairs_of(scene):
        for fi in range(len(st.flights)):
            tr = [s for s in st.treads if s.flight == fi]
            for a, b in zip(tr, tr[1:]):
                p = np.asarray(a.top_center) + heading(a.yaw) * 0.5 * a.depth
                for off in (-0.3, 0.0, 0.3):
                    q = p + np.array([heading(a.yaw)[2], 0, -heading(a.yaw)[0]]) * off * a.width
                    for y in (world.ground_height(q[0], q[2]), down_hit(world, q[0], q[2]).point[1]):
                        assert min(abs(y - a.top), abs(y - b.top)) < MM, (st.name, q, y)


def test_treads_follow_each_other(scene):
    """Within a flight each tread starts where the last ended, along the flight's heading."""
    for st in stairs_of(scene):
        for fi in range(len(st.flights)):
            tr = [s for s in st.treads if s.flight == fi]
            for a, b in zip(tr, tr[1:]):
                gap = np.asarray(b.top_center - a.top_center)[[0, 2]]
                assert np.linalg.norm(gap) == pytest.approx(0.5 * (a.depth + b.depth), abs=1e-9)
                assert np.allclose(gap / np.linalg.norm(gap), heading(a.yaw)[[0, 2]], atol=1e-9)
        first = st.treads[0]
        start = np.asarray(first.top_center) - heading(first.yaw) * 0.5 * first.depth
        assert np.allclose(start[[0, 2]], st.position[[0, 2]], atol=1e-9)


def box_top_points(e: BoxElement, inset=0.02):
    (part,) = e.parts
    c = np.asarray(part.corners())
    top = c[c[:, 1] > part.center[1]]
    centre = top.mean(axis=0)
    return [centre] + [p + (centre - p) * (inset / np.linalg.norm(centre - p)) for p in top]


BOXES = [
    "ramp_deck",
    "obstacle_5cm",
    "obstacle_10cm",
    "obstacle_20cm",
    "obstacle_35cm",
    "high_step",
    "box_tall",
    "box_short",
    "platform_red",
    "platform_yellow",
    "platform_green",
    "ledge",
]


@pytest.mark.parametrize("name", BOXES)
def test_box_tops_are_hit_at_their_height(scene, world, name):
    e = scene.element(name)
    for p in box_top_points(e):
        hit = down_hit(world, p[0], p[2])
        assert hit.point[1] == pytest.approx(e.top, abs=MM)
        assert hit.element == name


def test_ground_is_hit_around_the_elements(scene, world):
    g = scene.element("ground")
    for x, z in [(0.0, 3.0), (-20.0, 20.0), (20.0, -20.0), (0.0, -8.0), (40.0, 40.0)]:
        hit = down_hit(world, x, z)
        assert hit.point[1] == pytest.approx(g.top, abs=MM)
        assert hit.element == "ground"


@pytest.mark.parametrize("name", ["ramp_walkable", "ramp_steep", "platform_red_ramp"])
def test_ramp_slopes_are_hit_at_their_height(scene, world, name):
    e: RampElement = scene.element(name)
    d = heading(e.yaw)
    side = np.array([d[2], 0.0, -d[0]])
    for t in (0.1, 0.3, 0.5, 0.7, 0.9):
        for s in (-0.4, 0.0, 0.4):
            p = e.position + d * (t * e.run) + side * (s * e.width)
            hit = down_hit(world, p[0], p[2])
            assert hit.point[1] == pytest.approx(e.position[1] + t * e.rise, abs=MM)
            assert float(e.height_at(p[0], p[2])) == pytest.approx(e.position[1] + t * e.rise, abs=1e-9)
            assert hit.element == name
            tilt = math.degrees(math.acos(min(1.0, float(hit.normal[1]))))
            assert tilt == pytest.approx(math.degrees(e.angle), abs=0.05)
            assert float(np.dot(hit.normal, d)) < 0  # faces down the slope


def test_uneven_patch_matches_the_height_function(scene, world):
    e: HeightfieldElement = scene.element("uneven")
    grid = e.grid
    verts, _ = grid.mesh()
    # grid vertices: exactly the file's height function
    rng = np.random.default_rng(3)
    idx = rng.choice(verts.shape[0], 200, replace=False)
    for v in verts[idx]:
        hit = down_hit(world, v[0], v[2])
        assert hit.point[1] == pytest.approx(float(e.height_function(v[0], v[2])), abs=MM)
    # anywhere: the triangulated surface, which stays within 5 mm of the smooth function
    lo, hi = e.bounds
    pts = rng.uniform(lo[[0, 2]] + 0.01, hi[[0, 2]] - 0.01, size=(300, 2))
    for x, z in pts:
        hit = down_hit(world, x, z)
        assert hit.point[1] == pytest.approx(float(e.surface_height(x, z)), abs=MM)
        assert abs(float(e.surface_height(x, z)) - float(e.height_function(x, z))) < 5 * MM
        if e.surface_height(x, z) > e.position[1] + MM:
            assert hit.element == "uneven"


def test_heightfield_triangulation_is_rapiers(scene):
    """Our triangulation of the uneven patch (its render mesh and trimesh collider) is the
    one rapier's heightfield collider option uses."""
    import rapier3d

    e = scene.element("uneven")
    g = e.grid
    shape = rapier3d.SharedShape.heightfield(np.ascontiguousarray(g.heights), (g.size[0], 1.0, g.size[1]))
    rv, ri = shape.as_heightfield().to_trimesh()
    ours_v, ours_f = g.mesh()
    local = ours_v - np.asarray(g.center)

    def tri_set(v, f):
        t = np.round(np.asarray(v, dtype=np.float64)[np.asarray(f)], 4)
        return {tuple(sorted(map(tuple, tri))) for tri in t}

    assert tri_set(rv, ri) == tri_set(local, ours_f)


def test_uneven_patch_has_no_holes_on_grid_lines(scene, world):
    """Rays exactly through grid vertices and along grid lines hit (rapier 0.36's heightfield
    collider lets many of those through, hence the trimesh collider)."""
    e = scene.element("uneven")
    assert e.collider == "trimesh"
    v, _ = e.grid.mesh()
    for p in v[::7]:
        assert world.ray_cast((p[0], 5.0, p[2]), (0, -1, 0), 10.0) is not None, p


# ---- box casts --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["platform_red", "platform_yellow", "platform_green", "high_step"])
def test_box_cast_down_onto_a_top(scene, world, name):
    e = scene.element(name)
    c = np.asarray(e.parts[0].center)
    start = (c[0], e.top + 0.5, c[2])
    for yaw in (0.0, 0.7):
        q = (0.0, math.sin(yaw / 2), 0.0, math.cos(yaw / 2))
        hit = world.box_cast(start, FOOT, q, (0.0, -1.0, 0.0), 2.0)
        assert hit is not None and hit.element == name and not hit.penetrating
        assert hit.distance == pytest.approx(0.5 - FOOT[1], abs=MM)
        assert hit.point[1] == pytest.approx(e.top, abs=MM)
        assert np.allclose(hit.normal, (0, 1, 0), atol=1e-4)


def test_box_cast_over_the_seam_rests_on_the_taller_box(scene, world):
    tall, short = scene.element("box_tall"), scene.element("box_short")
    seam_x = tall.bounds[1][0]
    assert seam_x == pytest.approx(short.bounds[0][0], abs=1e-9)  # they touch
    hit = world.box_cast((seam_x, 0.6, 0.0), (0.13, 0.03, 0.05), (0, 0, 0, 1), (0, -1, 0), 1.0)
    assert hit.element == "box_tall"
    assert hit.distance == pytest.approx(0.6 - 0.03 - tall.top, abs=MM)
    assert hit.point[0] <= seam_x + MM
    # a box entirely over the short one goes 8 cm further
    h2 = world.box_cast((seam_x + 0.3, 0.6, 0.0), (0.13, 0.03, 0.05), (0, 0, 0, 1), (0, -1, 0), 1.0)
    assert h2.element == "box_short"
    assert h2.distance - hit.distance == pytest.approx(tall.top - short.top, abs=MM)


def test_box_cast_onto_a_slope_touches_with_its_uphill_edge(scene, world):
    e = scene.element("ramp_walkable")
    d = heading(e.yaw)
    along, hx, hy, hz = 0.5 * e.run, 0.05, 0.02, 0.12
    c = e.position + d * along + np.array([0.0, 2.0, 0.0])
    q = (0.0, math.sin(e.yaw / 2), 0.0, math.cos(e.yaw / 2))  # box length along the slope
    hit = world.box_cast(c, (hx, hy, hz), q, (0, -1, 0), 3.0)
    uphill = e.position[1] + (along + hz) * math.tan(e.angle)
    assert hit.element == "ramp_walkable"
    assert hit.distance == pytest.approx(c[1] - hy - uphill, abs=MM)
    n = np.array([-math.sin(e.angle) * d[0], math.cos(e.angle), -math.sin(e.angle) * d[2]])
    assert np.allclose(hit.normal, n, atol=1e-3)


def test_box_cast_sideways_into_a_wall(scene, world):
    e = scene.element("high_step")
    xmin = e.bounds[0][0]
    hit = world.box_cast((xmin - 1.0, 0.3, 0.0), FOOT, (0, 0, 0, 1), (1, 0, 0), 2.0)
    assert hit.element == "high_step"
    assert hit.distance == pytest.approx(1.0 - FOOT[0], abs=MM)
    assert np.allclose(hit.normal, (-1, 0, 0), atol=1e-4)
    assert hit.point[0] == pytest.approx(xmin, abs=MM)


def test_box_cast_penetration_miss_and_mask(scene, world):
    inside = world.box_cast((-5.5, 0.3, 0.0), FOOT, (0, 0, 0, 1), (0, -1, 0), 1.0)
    assert inside.penetrating and inside.distance == 0.0 and inside.element == "high_step"
    assert world.box_cast((0.0, 1.0, 3.0), FOOT, (0, 0, 0, 1), (0, 1, 0), 5.0) is None
    assert world.box_cast((0.0, 1.0, 3.0), FOOT, (0, 0, 0, 1), (0, -1, 0), 0.5) is None  # too short
    plat = scene.element("platform_red")
    start = (0.0, plat.top + 0.5, 7.0)
    through = world.box_cast(start, FOOT, (0, 0, 0, 1), (0, -1, 0), 2.0, mask=world.mask("ground"))
    assert through.element == "ground"
    assert through.distance == pytest.approx(plat.top + 0.5 - FOOT[1], abs=MM)
    assert world.ray_cast(start, (0, -1, 0), 2.0, world.mask("obstacle")) is None
    # excluding the platform's collider also lets the cast through
    ex = world.box_cast(start, FOOT, (0, 0, 0, 1), (0, -1, 0), 2.0, exclude=world.handles["platform_red"])
    assert ex.element == "ground"


def test_box_cast_many_matches_single_casts(scene, world):
    rng = np.random.default_rng(11)
    lo, hi = scene_bounds(scene, casters_only=True)
    n = 64
    c = np.column_stack([rng.uniform(lo[0], hi[0], n), np.full(n, 2.0), rng.uniform(lo[2], hi[2], n)])
    yaw = rng.uniform(-3, 3, n)
    q = np.column_stack([np.zeros(n), np.sin(yaw / 2), np.zeros(n), np.cos(yaw / 2)])
    res = world.box_cast_many(c, FOOT, q, (0.0, -2.0, 0.0), 3.0)  # direction is normalised
    names = [e.name for e in scene.elements]
    for i in range(n):
        one = world.box_cast(c[i], FOOT, q[i], (0, -1, 0), 3.0)
        assert res.hit[i] == (one is not None)
        assert res.distance[i] == pytest.approx(one.distance, abs=1e-6)
        assert np.allclose(res.point[i], one.point, atol=1e-5)
        assert names[res.element[i]] == one.element


def test_ground_height_and_bad_casts(scene, world):
    assert world.ground_height(0.0, 7.0) == pytest.approx(scene.element("platform_red").top, abs=MM)
    assert world.ground_height(0.0, 7.0, mask=world.mask("ground")) == pytest.approx(0.0, abs=MM)
    assert world.ground_height(500.0, 500.0) is None  # beyond the ground
    with pytest.raises(ValueError):
        world.box_cast((0, 1, 0), FOOT, (0, 0, 0, 1), (0, 0, 0), 1.0)
    with pytest.raises(ValueError):
        world.box_cast((0, 1, 0), (0.1, 0.0, 0.1), (0, 0, 0, 1), (0, -1, 0), 1.0)
    with pytest.raises(ValueError):
        world.mask("no_such_layer")


# ---- speed zones ------------------------------------------------------------------------------


def test_speed_zones_are_the_platform_tops(scene, world):
    assert [z.name for z in scene.speed_zones] == ["red", "yellow", "green"]
    for z in scene.speed_zones:
        e = scene.element(z.element)
        lo, hi = e.bounds
        assert np.allclose(z.bounds_min, [lo[0], e.top, lo[2]]) and np.allclose(
            z.bounds_max, [hi[0], e.top, hi[2]]
        )
        assert max(hi[0] - lo[0], hi[2] - lo[2]) >= 8.0  # long enough to measure a walking speed
        length_axis = 0 if hi[0] - lo[0] > hi[2] - lo[2] else 2
        for t in np.linspace(0.02, 0.98, 9):
            p = (lo + hi) / 2
            p[length_axis] = lo[length_axis] + t * (hi[length_axis] - lo[length_axis])
            p[1] = world.ground_height(p[0], p[2])
            assert world.speed_zone_at(p) is z
        c = (lo + hi) / 2
        assert world.speed_zone_at((c[0], 0.0, c[2])) is None  # under it, on the ground
        assert world.speed_zone_at((c[0], e.top + 2.0, c[2])) is None  # high above
    speeds = {z.name: z.speed for z in scene.speed_zones}
    assert speeds == {"red": 0.6, "yellow": 1.4, "green": 2.2}
    colors = {z.name: scene.element(z.element).color for z in scene.speed_zones}
    r, y, g = colors["red"], colors["yellow"], colors["green"]
    assert r[0] > 2 * max(r[1], r[2])
    assert min(y[0], y[1]) > 2 * y[2]
    assert g[1] > 1.5 * max(g[0], g[2])


def test_no_speed_zone_anywhere_else(scene, world):
    tops = [scene.element(z.element) for z in scene.speed_zones]
    xs = np.arange(-22.0, 22.0, 0.5)
    for x in xs:
        for z in xs:
            y = world.ground_height(x, z)
            on_top = any(e.parts[0].contains_xz(x, z) and abs(y - e.top) < 1e-3 for e in tops)
            assert (world.speed_zone_at((x, y, z)) is not None) == on_top, (x, z)


# ---- issue 2's ranges, measured -----------------------------------------------------------------


def measured_risers(world, stairs):
    """Height differences between successive treads' hits (the first from the base)."""
    hs = [float(stairs.position[1])]
    for s in stairs.treads:
        c = s.top_center
        hs.append(float(down_hit(world, c[0], c[2]).point[1]))
    return np.diff(hs)


def test_straight_staircase_dimensions(scene, world):
    st = scene.element("stairs_straight")
    risers = measured_risers(world, st)
    up = risers[risers > 0]
    first = st.flights[0]
    assert len(first.risers) >= 8 and np.all(np.asarray(first.risers) > 0)
    assert np.all((up >= 0.15 - MM) & (up <= 0.20 + MM))
    assert all(0.28 <= t <= 0.32 for f in st.flights for t in f.treads)
    assert first.landing > 0
    landing = next(s for s in st.steps if s.is_landing)
    assert landing.top == pytest.approx(st.position[1] + sum(first.risers))
    # a way down: a descending flight that returns to the base
    down = risers[risers < 0]
    assert len(down) >= 1 and risers.sum() == pytest.approx(0.0, abs=MM)


def test_irregular_staircase_dimensions(scene, world):
    st = scene.element("stairs_turn")
    risers = np.abs(measured_risers(world, st))
    assert np.all((risers >= 0.10 - MM) & (risers <= 0.25 + MM))
    assert len(np.unique(np.round(risers, 3))) >= 4  # irregular
    yaws = sorted({round(math.degrees(s.yaw) % 360, 6) for s in st.treads})
    assert (
        len(yaws) == 2 and abs(((yaws[1] - yaws[0]) % 360) - 90) < 1e-6 or abs(yaws[1] - yaws[0] - 270) < 1e-6
    )
    assert any(f.turn != 0 and f.landing > 0 for f in st.flights)


def test_ramps_obstacles_ledge_boxes_bumps(scene, world):
    def slope_deg(e):
        d = heading(e.yaw)
        a = e.position + d * (0.25 * e.run)
        b = e.position + d * (0.75 * e.run)
        ha, hb = down_hit(world, a[0], a[2]).point[1], down_hit(world, b[0], b[2]).point[1]
        return math.degrees(math.atan2(hb - ha, 0.5 * e.run))

    assert 18.0 <= slope_deg(scene.element("ramp_walkable")) <= 22.0
    assert 48.0 <= slope_deg(scene.element("ramp_steep")) <= 52.0
    hs = []
    for n in ["obstacle_5cm", "obstacle_10cm", "obstacle_20cm", "obstacle_35cm"]:
        e = scene.element(n)
        c = e.parts[0].center
        hs.append(down_hit(world, c[0], c[2]).point[1] - e.position[1])
        assert max(e.size[0], e.size[2]) >= 1.5
    assert np.allclose(hs, [0.05, 0.10, 0.20, 0.35], atol=2 * MM)
    step = scene.element("high_step")
    c = step.parts[0].center
    assert down_hit(world, c[0], c[2]).point[1] - step.position[1] >= 0.5
    ledge = scene.element("ledge")
    lo, hi = ledge.bounds
    top = down_hit(world, hi[0] - 0.05, 0.5 * (lo[2] + hi[2])).point[1]
    foot = down_hit(world, hi[0] + 0.05, 0.5 * (lo[2] + hi[2])).point[1]
    assert 0.20 <= top - foot <= 0.40
    tall, short = scene.element("box_tall"), scene.element("box_short")
    ht = down_hit(world, *tall.parts[0].center[[0, 2]]).point[1]
    hs_ = down_hit(world, *short.parts[0].center[[0, 2]]).point[1]
    assert 0.06 <= ht - hs_ <= 0.10
    un = scene.element("uneven")
    assert all(0.05 <= b.height <= 0.15 for b in un.bumps)
    v, _ = un.grid.mesh()
    peaks = [down_hit(world, *(un.position[[0, 2]] + [b.x, b.z])).point[1] for b in un.bumps]
    assert all(0.05 - MM <= p - un.position[1] <= 0.15 + MM for p in peaks)
    assert 0.05 <= v[:, 1].max() - v[:, 1].min() <= 0.15
    assert np.allclose(un.size, [6.0, 6.0], atol=0.5)
    # smooth enough to walk on: no triangle steeper than 20 degrees
    m = trimesh.Trimesh(*un.grid.mesh(), process=False)
    assert np.degrees(np.arccos(m.face_normals[:, 1])).max() < 20.0


# ---- layout, routes, cameras --------------------------------------------------------------------


def test_layout_leaves_corridors(scene):
    """Elements that touch form groups (a platform with its stairs and ramp ...); different
    groups are at least 2 m apart, and all of them fit in about 40 x 40 m."""
    els = [e for e in scene.elements if e.name != "ground"]
    boxes = [(e.bounds[0][[0, 2]], e.bounds[1][[0, 2]]) for e in els]

    def gap(a, b):
        d = np.maximum(0.0, np.maximum(a[0] - b[1], b[0] - a[1]))
        return float(np.hypot(*d))

    group = list(range(len(els)))

    def find(i):
        while group[i] != i:
            i = group[i]
        return i

    for i in range(len(els)):
        for j in range(i):
            if gap(boxes[i], boxes[j]) < 1e-6:
                group[find(i)] = find(j)
    for i in range(len(els)):
        for j in range(i):
            if find(i) != find(j):
                assert gap(boxes[i], boxes[j]) >= 2.0 - 1e-9, (els[i].name, els[j].name)
    lo, hi = scene_bounds(scene, casters_only=True)
    assert np.all((hi - lo)[[0, 2]] >= 30.0) and np.all((hi - lo)[[0, 2]] <= 45.0)
    g = scene.element("ground").bounds
    assert np.all(g[0][[0, 2]] < lo[[0, 2]] - 3) and np.all(g[1][[0, 2]] > hi[[0, 2]] + 3)


def test_routes_lie_on_the_walkable_surface(scene, world):
    assert {"stairs_straight", "stairs_turn", "obstacles", "uneven"} <= set(scene.routes)
    for z in scene.speed_zones:
        r = scene.routes[f"platform_{z.name}"]
        assert sum(world.speed_zone_at(p) is z for p in r.points) >= 2
    for name, r in scene.routes.items():
        assert r.points.shape == (len(r.pauses), 3)
        for p in r.points:
            assert world.ground_height(p[0], p[2]) == pytest.approx(p[1], abs=0.01), (name, p)
        if name == "obstacles":
            continue  # crossing them is the point; the 35 cm one is a climb
        # walkable: along every leg no rise between 5 cm samples exceeds a 25 cm step (probed
        # with a 1 cm box, as a foot would: a ray could slip between two touching elements)
        pts = np.vstack([r.points, r.points[:1]]) if r.loop else r.points
        for a, b in zip(pts, pts[1:]):
            n = max(2, int(np.linalg.norm(b - a) / 0.05))
            ys = []
            for t in np.linspace(0, 1, n):
                p = a + (b - a) * t
                hit = world.box_cast((p[0], 5.0, p[2]), (0.005, 0.005, 0.005), (0, 0, 0, 1), (0, -1, 0), 10.0)
                ys.append(5.0 - 0.005 - hit.distance)
            assert np.max(np.diff(ys)) <= 0.25 + MM, (name, a, b)
    y = world.ground_height(scene.spawn.position[0], scene.spawn.position[2])
    assert y == pytest.approx(scene.spawn.position[1], abs=MM)


def test_camera_presets_frame_their_elements(scene):
    assert {
        "overview",
        "stairs",
        "stairs2",
        "platforms",
        "ramps",
        "obstacles",
        "uneven",
        "ledge",
        "boxes",
    } <= set(scene.cameras)
    shown = set()
    for name, cam in scene.cameras.items():
        P = perspective(math.radians(cam.fov_deg), 16 / 9, 0.1, 500.0) @ look_at(cam.eye, cam.look_at)
        names = cam.frames or [e.name for e in scene.elements if e.name != "ground"]
        for en in names:
            lo, hi = scene.element(en).bounds
            corners = np.array(
                [[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
            )
            clip = corners @ P.T
            assert np.all(clip[:, 3] > 0), (name, en)
            ndc = clip[:, :3] / clip[:, 3:]
            assert np.all(np.abs(ndc[:, :2]) <= 1.0), (name, en, ndc[:, :2].min(0), ndc[:, :2].max(0))
            shown.add(en)
    assert shown == {e.name for e in scene.elements if e.name != "ground"}


# ---- render meshes are the colliders ------------------------------------------------------------


def test_render_meshes_match_the_colliders(scene, world):
    meshes = build_render_meshes(scene)
    assert [m.name for m in meshes] == [e.name for e in scene.elements]
    for m, e in zip(meshes, scene.elements):
        col = world.colliders[world.handles[e.name]]
        aabb = col.shape.compute_aabb(col.position)
        lo, hi = m.bounds()
        assert np.allclose(lo, aabb.mins.to_tuple(), atol=MM), e.name
        assert np.allclose(hi, aabb.maxs.to_tuple(), atol=MM), e.name
        assert np.allclose(m.colors[:, :3].min(0), m.colors[:, :3].max(0)) or e.kind == "heightfield"
        assert np.allclose(np.linalg.norm(m.normals, axis=1), 1.0, atol=1e-5)
        assert m.cast_shadows == e.cast_shadows
        # every solid part is closed and wound outward (positive volume)
        if e.kind != "heightfield":
            for part in e.parts:
                t = trimesh.Trimesh(*part.mesh(), process=True)
                assert t.is_watertight and t.volume > 0, e.name
    v, f = element_mesh(scene.element("stairs_straight"))
    assert f.shape[0] == 12 * len(scene.element("stairs_straight").parts)
    assert scene.element("ground").cast_shadows is False
