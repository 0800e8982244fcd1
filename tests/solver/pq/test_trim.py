"""Meshes that end on the design's boundary: the outline, the extension, the cut, and the P+PQ
pipeline on roofs made the way designers' files come (resources/designs.py)."""

import numpy as np
import pytest

from resources.designs import delaunay_design, designs, ellipse, rectangle
from solver.core.curves import SegmentSet
from solver.core.mesh import QuadMesh
from solver.core.metrics import polygon_planarity
from solver.core.surface import TriangleSurface
from solver.pq.extension import extend_family, extend_surface
from solver.pq.outline import design_outline, points_inside
from solver.pq.pipeline import PlaneSpec, RationalizeOptions, rationalize
from solver.pq.trim import merge_slivers, trim_to_outline
from tests.solver.surfaces import height_field

DESIGNS = designs()
TARGET = 5e-3  # of the diagonal: boundary deviation, polyline ends, mean distance


def _outline_distance(outline, points):
    a, b, _, _ = outline.segments
    d, _, _, _ = SegmentSet(a, b, max_length=outline.diagonal / 500).closest(points)
    return d


# ------------------------------------------------------------------------------ outline
def test_outline_of_a_courtyard_has_its_hole_clockwise_and_its_corners():
    s = DESIGNS["courtyard"]
    o = design_outline(s, edge_length=s.bbox_diagonal / 40)
    assert len(o.loops) == 2
    areas = [
        0.5 * np.sum(lp[:, 0] * np.roll(lp[:, 1], -1) - np.roll(lp[:, 0], -1) * lp[:, 1])
        for lp in o.loops
    ]
    assert areas[o.outer] == pytest.approx(24 * 18, rel=1e-9)
    assert areas[1 - o.outer] == pytest.approx(-8 * 6, rel=1e-9)  # the hole runs clockwise
    corners = o.corner_points()[:, :2]
    want = np.array(
        [[x, y] for x in (-12, 12) for y in (-9, 9)] + [[x, y] for x in (-4, 4) for y in (-3, 3)]
    )
    assert corners.shape == (8, 2)
    assert np.abs(np.sort(corners, axis=0) - np.sort(want, axis=0)).max() < 1e-9
    # a jittered outline of an ellipse has no corners at all
    e = DESIGNS["dome_noise"]
    assert design_outline(e, edge_length=e.bbox_diagonal / 40).corner_points().shape == (0, 3)


def test_a_surface_that_folds_over_in_plan_has_no_outline():
    # an S standing up: its top view x = sin(2t) runs out and back, so the plan covers itself
    t, y = np.meshgrid(np.linspace(0.0, np.pi, 25), np.linspace(0.0, 4.0, 6), indexing="ij")
    v = np.stack([np.sin(2 * t), y, t], -1).reshape(-1, 3)
    idx = np.arange(v.shape[0]).reshape(t.shape)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]
    )
    s = TriangleSurface(v, faces, name="fold")
    from solver.pq.outline import OutlineError

    with pytest.raises(OutlineError, match="not a height field over its plan"):
        design_outline(s, edge_length=0.3)
    # the pipeline then keeps the untrimmed route and says why in the report
    from solver.pq.pipeline import boundary_report

    assert boundary_report(s, s.vertices, None, None, "why")["reason"] == "why"


# ---------------------------------------------------------------------------- extension
def test_the_extension_continues_a_quadratic_exactly_and_reaches_the_margin():
    def height(x, y):
        return 3.0 - 0.02 * x**2 + 0.01 * x * y - 0.03 * y**2

    s = delaunay_design(ellipse(10.0, 7.0, 120), height=height, spacing=0.5, name="quadratic")
    h = s.bbox_diagonal / 40
    o = design_outline(s, edge_length=h)
    ext = extend_surface(s, o, margin=2.5 * h, spacing=h / 4)
    v = ext.vertices
    # the design's own vertices and triangles are kept, the collar added
    assert np.array_equal(v[: s.n_vertices], s.vertices)
    collar = v[s.n_vertices :]
    assert collar.shape[0] > 0
    # moving least squares reproduce a quadratic: the collar lies on it
    assert np.abs(collar[:, 2] - height(collar[:, 0], collar[:, 1])).max() < 1e-7
    # the collar reaches at least two edge lengths past the outline everywhere
    t = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    probe = np.column_stack([(10.0 + 2 * h) * np.cos(t), (7.0 + 2 * h) * np.sin(t)])
    from solver.pq.extension import plan_distance

    assert plan_distance(ext, probe).max() < 1e-9


def test_the_family_is_continued_past_both_ends_at_its_spacing():
    from solver.core.planes import PlaneFamily

    fam = PlaneFamily.parallel([1.0, 0.0, 0.0], np.arange(-4.0, 5.0, 2.0))  # x = -4 .. 4
    points = np.column_stack([np.linspace(-7.5, 8.5, 50), np.zeros(50), np.zeros(50)])
    ext, first = extend_family(fam, points, margin=1.0)
    # before: -6 (in the points' reach), then one past the first point (-7.5) by a quarter of
    # the margin, closer than the spacing; after: 6, 8 in reach, then one past the last (8.5)
    assert first == 2
    assert np.allclose(ext.offsets, [-7.75, -6, -4, -2, 0, 2, 4, 6, 8, 8.75])


# ---------------------------------------------------------------------------------- cut
def _flat_grid(n=13, half=3.0):
    x, y = np.meshgrid(np.linspace(-half, half, n), np.linspace(-half, half, n), indexing="ij")
    pts = np.stack([x, y, 0.1 * x + 0.05 * y], -1)
    return QuadMesh.from_grid(pts)


def test_a_plane_grid_cut_by_a_circle_gives_planar_polygons_on_the_circle():
    mesh = _flat_grid()
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    r = 2.2
    circle = np.column_stack(
        [r * np.cos(t), r * np.sin(t), 0.1 * r * np.cos(t) + 0.05 * r * np.sin(t)]
    )
    disc = delaunay_design(circle[:, :2], height=lambda x, y: 0.1 * x + 0.05 * y, spacing=0.3)
    h = 0.5
    o = design_outline(disc, edge_length=h)
    cut = trim_to_outline(mesh, o, edge_length=h)
    m = cut.mesh
    assert m.n_polygons > 0 and not cut.warnings
    # every face lies in the plane z = 0.1 x + 0.05 y, so every polygon is exactly planar
    assert polygon_planarity(m.vertices, m.polygons).max() < 1e-12
    # the rim is on the circle (in plan), within the chord of a face and no farther
    rim = m.vertices[cut.boundary_vertices]
    assert np.abs(np.hypot(rim[:, 0], rim[:, 1]) - r).max() < 1e-3
    loops = m.boundary_loops()
    assert len(loops) == 1 and set(loops[0].tolist()) <= set(cut.boundary_vertices.tolist())
    # the cut mesh's area is the disc's up to the chords across the faces (about 1 %)
    disc_area = np.pi * r * r * np.sqrt(1 + 0.1**2 + 0.05**2)
    assert 0.98 * disc_area < m.area() < disc_area
    # each U-line piece runs from the circle to the circle
    for pl in m.families[0].polylines:
        ends = m.vertices[pl.vertices[[0, -1]]]
        assert np.abs(np.hypot(ends[:, 0], ends[:, 1]) - r).max() < 1e-3


def test_where_the_mesh_stops_short_of_the_outline_the_gap_is_filled_to_it():
    # a grid over a square, but without the faces near one corner (the remeshed extension
    # did not reach it) and without a notch running in from the bottom side
    grid = _flat_grid()  # 0.5 apart over [-3, 3]^2
    c = grid.vertices[grid.faces].mean(axis=1)
    gone = ((c[:, 0] > 1.2) & (c[:, 1] > 1.2)) | ((np.abs(c[:, 0]) < 0.5) & (c[:, 1] < -1.0))
    faces = grid.faces[~gone]
    used = np.unique(faces)
    renum = -np.ones(grid.n_vertices, np.int64)
    renum[used] = np.arange(used.size)
    mesh = QuadMesh(grid.vertices[used], renum[faces])
    square = rectangle(-2.2, 2.2, -2.2, 2.2)
    design = delaunay_design(square, height=lambda x, y: 0.1 * x + 0.05 * y, spacing=0.2)
    o = design_outline(design, edge_length=0.5)
    cut = trim_to_outline(mesh, o, edge_length=0.5)
    m = cut.mesh
    assert cut.stats["filled_gaps"] == 2 and cut.stats["fill_triangles"] >= 4
    # every corner of the square is a vertex, held as a corner
    corners = m.vertices[cut.corner_vertices, :2]
    assert corners.shape == (4, 2)
    assert np.abs(np.abs(corners) - 2.2).max() < 1e-12
    # the mesh's rim is on the square and nowhere else
    loops = m.boundary_loops()
    assert len(loops) == 1 and set(loops[0].tolist()) == set(cut.boundary_vertices.tolist())
    rim = m.vertices[loops[0], :2]
    assert np.abs(np.abs(rim).max(axis=1) - 2.2).max() < 1e-9
    # no gap, no overlap: the plane's area over the square, every face turning the same way
    assert m.area() == pytest.approx(4.4**2 * np.sqrt(1 + 0.1**2 + 0.05**2), rel=1e-9)
    for f in [*m.faces, *m.polygons]:
        p = m.vertices[f, :2]
        assert np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]) > 0
    assert polygon_planarity(m.vertices, m.polygons).max() < 1e-12


@pytest.mark.parametrize("merge", [True, False])
def test_an_edge_snapped_across_a_holes_corner_keeps_the_corner(merge):
    """A sheared grid over a square with a square hole: beside the hole's corner (-1, 1) one
    vertex lies 4 cm outside its wall x = -1 and the next one along its grid line 5 cm inside
    the hole below its wall y = 1.  Both snap onto the walls, and the edge between them cuts
    across the corner: the corner is put into that face, what was left of the hole's face
    there (turned over in plan) goes, and the mesh covers the plan exactly; with the slivers
    merged (the default) and without (before, the merge had mended it only by chance, when
    the turned-over remnant was a sliver and was merged across that edge)."""
    i, k = np.meshgrid(np.arange(13), np.arange(-9, 5), indexing="ij")
    x = -3.04 + 0.5 * i
    y = 1.058 + 0.5 * k + 0.2 * x  # through (-1.04, 0.85) and (-0.54, 0.95)
    mesh = QuadMesh.from_grid(np.stack([x, y, 0.1 * x + 0.05 * y], -1))
    hole = rectangle(-1, 1, -1, 1)[::-1]
    design = delaunay_design(
        rectangle(-2.2, 2.2, -2.2, 2.2), [hole], height=lambda x, y: 0.1 * x + 0.05 * y
    )
    o = design_outline(design, edge_length=0.5)
    cut = trim_to_outline(
        mesh, o, edge_length=0.5, **({} if merge else {"sliver": 0.0, "thin": 0.0})
    )
    m = cut.mesh
    want = [(a, b) for a in (-2.2, 2.2) for b in (-2.2, 2.2)] + [
        (a, b) for a in (-1, 1) for b in (-1, 1)
    ]
    for c in want:
        assert np.sum(np.linalg.norm(m.vertices[:, :2] - c, axis=1) < 1e-9) == 1, c
    for f in [*m.faces, *m.polygons]:
        p = m.vertices[f, :2]
        assert np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]) > 0
    plane = np.sqrt(1 + 0.1**2 + 0.05**2)
    assert m.area() == pytest.approx((4.4**2 - 2**2) * plane, rel=1e-9)
    assert not cut.warnings


def _holed_square_cut(x_of, y0: float):
    """A grid with spacing 0.5 over the square [-2.2, 2.2]² with the hole [-1, 1]², its U lines
    (constant k) at x = x_of(k, y), its V lines at y = y0 + 0.5 i, cut to the outline; the
    roof is the plane z = 0.1 x + 0.05 y."""
    i, k = np.meshgrid(np.arange(14), np.arange(13), indexing="ij")
    y = y0 + 0.5 * i
    x = x_of(k, y)
    mesh = QuadMesh.from_grid(np.stack([x, y, 0.1 * x + 0.05 * y], -1))
    hole = rectangle(-1, 1, -1, 1)[::-1]
    design = delaunay_design(
        rectangle(-2.2, 2.2, -2.2, 2.2), [hole], height=lambda x, y: 0.1 * x + 0.05 * y
    )
    o = design_outline(design, edge_length=0.5)
    return trim_to_outline(mesh, o, edge_length=0.5)


def _u_line_through(cut, point) -> np.ndarray:
    m = cut.mesh
    at = int(np.argmin(np.linalg.norm(m.vertices[:, :2] - point, axis=1)))
    assert np.linalg.norm(m.vertices[at, :2] - point) < 1e-9
    (line,) = [p for p in m.families[0].polylines if at in p.vertices]
    return m.vertices[line.vertices, :2]


def _covers_the_plan(cut) -> None:
    """Every face turns the same way in plan (none turned over, none without area) and the
    faces' area is the design's."""
    m = cut.mesh
    signed = []
    for f in [*m.faces, *m.polygons]:
        p = m.vertices[f, :2]
        signed.append(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    signed = np.array(signed) * np.sign(np.median(signed))
    assert signed.min() > 1e-6
    plane = np.sqrt(1 + 0.1**2 + 0.05**2)
    assert m.area() == pytest.approx((4.4**2 - 2**2) * plane, rel=1e-9)


def test_a_u_line_that_touches_a_straight_wall_and_leaves_it_keeps_one_point_on_it():
    """A U line passes 4 mm from the hole's corner (-1, -1) at 7° to its wall x = -1: 6.4 cm
    from the wall one step on (within the snapping distance) and 12.4 cm the next.  Both first
    vertices used to snap onto the wall, which held the line's plane in the wall's: every
    other vertex of the line was pulled onto the wall's line and the faces between stood
    vertically.  Now the line keeps the corner and leaves the second vertex where it was; the
    cut still covers the plan."""
    cut = _holed_square_cut(lambda k, y: -3.004 + 0.5 * k - 0.12 * (y + 1), -3.0)
    assert cut.stats["left_beside_walls"] >= 1
    line = _u_line_through(cut, (-1.0, -1.0))
    on_wall = (np.abs(line[:, 0] + 1) < 1e-9) & (np.abs(line[:, 1]) <= 1)
    assert on_wall.sum() == 1  # the corner only
    assert np.min(np.linalg.norm(line - (-1.064, -0.5), axis=1)) < 1e-9  # left where it was
    _covers_the_plan(cut)


def test_a_u_line_crossing_a_straight_wall_at_a_small_angle_meets_it_once():
    """A U line crosses the outer wall x = 2.2 at 7°: one vertex 3 cm outside the wall, the
    next 3 cm inside, both within the snapping distance.  Both used to snap onto the wall
    (the line's plane held in the wall's); now its first vertex inside is its one point on
    the wall and the one outside is cut off with the rest of the line there."""
    cut = _holed_square_cut(lambda k, y: -3.71 + 0.5 * k - 0.12 * y, -3.0)
    assert cut.stats["left_beside_walls"] >= 1
    line = _u_line_through(cut, (2.2, 1.0))
    on_wall = (np.abs(line[:, 0] - 2.2) < 1e-9) & (np.abs(line[:, 1]) < 2.2)
    assert on_wall.sum() == 1
    assert (line[:, 0] <= 2.2 + 1e-9).all()  # nothing of it outside
    _covers_the_plan(cut)


def test_the_walls_own_u_line_takes_the_courtyards_corner_it_steps_past():
    """A U line 3 mm beside the hole's wall x = -1 along its whole length is the wall's own
    line (its vertices snap onto it).  Its next vertex below, 15 cm past the hole's corner
    (-1, -1) and beyond the snapping distance, moves onto that corner: else the line's edge
    passes 3 mm from the corner and the triangle between them stands vertically."""
    cut = _holed_square_cut(lambda k, y: -3.003 + 0.5 * k + 0.0 * y, -3.15)
    assert cut.stats["moved_onto_corners"] >= 1
    line = _u_line_through(cut, (-1.0, -1.0))
    assert (np.abs(line[:, 0] + 1) < 1e-9).sum() >= 4  # corner and the wall's own points
    _covers_the_plan(cut)


def test_a_slit_narrower_than_an_edge_is_named():
    mesh = _flat_grid(n=9)
    # a square outline with a slit 0.1 wide running in from the middle of its right side
    outer = np.array(
        [
            [-2.2, -2.2],
            [2.2, -2.2],
            [2.2, -0.05],
            [0.2, -0.05],
            [0.2, 0.05],
            [2.2, 0.05],
            [2.2, 2.2],
            [-2.2, 2.2],
        ]
    )
    design = delaunay_design(outer, height=lambda x, y: 0.1 * x + 0.05 * y, spacing=0.04)
    o = design_outline(design, edge_length=0.75)
    cut = trim_to_outline(mesh, o, edge_length=0.75)
    narrow = [w for w in cut.warnings if w.kind == "narrow"]
    assert narrow and "narrower than an edge" in narrow[0].message
    assert 0.1 < narrow[0].location[0] < 3.0 and abs(narrow[0].location[1]) < 0.8


def test_a_hole_narrower_than_an_edge_is_named_and_a_courtyards_corner_is_not():
    """An edge across a hole smaller than it (0.2 m square under a 0.75 m edge) is named; an
    edge that cuts across a corner of a courtyard, both its ends on the roof, is not (it was:
    every edge crossing a hole twice counted, and on the courtyard vault with 2 mm of noise a
    P+90° run warned of a slit at its courtyard's corner)."""
    mesh = _flat_grid(n=9)  # 0.75 m edges, a vertex at (0, 0) and (0.75, 0)
    outer = rectangle(-2.2, 2.2, -2.2, 2.2)
    pit = rectangle(0.275, 0.475, -0.1, 0.1)[::-1]
    design = delaunay_design(outer, [pit], height=lambda x, y: 0.1 * x + 0.05 * y, spacing=0.04)
    o = design_outline(design, edge_length=0.75)
    narrow = [w for w in trim_to_outline(mesh, o, edge_length=0.75).warnings if w.kind == "narrow"]
    assert narrow and np.linalg.norm(narrow[0].location[:2] - [0.375, 0.0]) < 0.5
    # a grid at 45 degrees over a courtyard: edges with both ends on the roof cut across the
    # courtyard's corners
    # (placed so that one such edge has both ends clear of the walls: it was named, measured)
    x, y = np.meshgrid(np.linspace(-4, 4, 15) + 0.33, np.linspace(-4, 4, 15) + 0.1, indexing="ij")
    c, s_ = np.cos(np.pi / 4), np.sin(np.pi / 4)
    xy = np.column_stack([x.ravel(), y.ravel()]) @ np.array([[c, s_], [-s_, c]])
    grid = QuadMesh.from_grid(
        np.column_stack([xy, 0.1 * xy[:, 0] + 0.05 * xy[:, 1]]).reshape(15, 15, 3)
    )
    court = rectangle(-1.2, 1.2, -1.2, 1.2)[::-1]
    design = delaunay_design(
        rectangle(-3.0, 3.0, -3.0, 3.0), [court], height=lambda x, y: 0.1 * x + 0.05 * y,
        spacing=0.2,
    )  # fmt: skip
    roof = points_inside(grid.vertices[:, :2], [rectangle(-3.0, 3.0, -3.0, 3.0), court])
    e = grid.edges[roof[grid.edges[:, 0]] & roof[grid.edges[:, 1]]]
    p0, p1 = grid.vertices[e[:, 0], :2], grid.vertices[e[:, 1], :2]
    in_court = [
        points_inside(p0 + t * (p1 - p0), [court[::-1]]) for t in np.linspace(0.02, 0.98, 49)
    ]
    assert np.any(in_court)  # some edge with both ends on the roof crosses a corner
    o = design_outline(design, edge_length=0.6)
    cut = trim_to_outline(grid, o, edge_length=0.6)
    assert [w.message for w in cut.warnings if w.kind == "narrow"] == []


def test_an_edge_across_a_convex_corner_is_no_slit():
    # a grid at 45 degrees over a square: some edges have both ends outside and cut across a
    # corner of the square (its arc between the crossings is about as long as the chord);
    # that is no slit, spike or hole and gets no warning
    x, y = np.meshgrid(np.linspace(-3, 3, 11) + 0.2, np.linspace(-3, 3, 11) + 0.1, indexing="ij")
    c, s_ = np.cos(np.pi / 4), np.sin(np.pi / 4)
    xy = np.column_stack([x.ravel(), y.ravel()]) @ np.array([[c, s_], [-s_, c]])
    mesh = QuadMesh.from_grid(
        np.column_stack([xy, 0.1 * xy[:, 0] + 0.05 * xy[:, 1]]).reshape(11, 11, 3)
    )
    square = rectangle(-2.0, 2.0, -2.0, 2.0)
    design = delaunay_design(square, height=lambda x, y: 0.1 * x + 0.05 * y, spacing=0.2)
    inside = points_inside(mesh.vertices[:, :2], [square])
    e = mesh.edges
    out_out = e[~inside[e[:, 0]] & ~inside[e[:, 1]]]
    p0, p1 = mesh.vertices[out_out[:, 0], :2], mesh.vertices[out_out[:, 1], :2]
    mids = [points_inside(p0 + t * (p1 - p0), [square]) for t in np.linspace(0.02, 0.98, 49)]
    assert np.any(mids)  # some edge with both ends outside does cross a corner
    o = design_outline(design, edge_length=0.6)
    cut = trim_to_outline(mesh, o, edge_length=0.6)
    assert [w.message for w in cut.warnings if w.kind == "narrow"] == []
    assert cut.mesh.area() == pytest.approx(16.0 * np.sqrt(1 + 0.1**2 + 0.05**2), rel=1e-6)


def test_a_sliver_merges_into_its_neighbour_across_their_longest_edge():
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1.0, 0.5, 0], [1.02, 0.5, 0]])
    big = np.array([0, 1, 4, 2, 3])
    sliver = np.array([4, 1, 5])  # a thin triangle outside the edge 1 -> 4 of the big face
    faces, merged, dropped = merge_slivers([big, sliver], pos, 0.01)
    assert merged == 1 and dropped == 0 and len(faces) == 1
    assert faces[0].tolist() == [1, 5, 4, 2, 3, 0] or sorted(faces[0].tolist()) == [
        0,
        1,
        2,
        3,
        4,
        5,
    ]
    assert points_inside(np.array([[0.5, 0.5]]), [pos[faces[0]]])[0]


# ------------------------------------------------------------------------------- P+PQ
@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_designer_roofs_are_covered_to_their_boundary(name):
    s = DESIGNS[name]
    res = rationalize(s, RationalizeOptions(planes=PlaneSpec(auto=12)))
    rep = res.report
    b = rep["boundary"]
    assert b["trimmed"]
    assert abs(b["area_ratio"] - 1.0) <= 0.02
    dev = b["boundary_deviation_over_diagonal"]
    assert dev["design_to_mesh"] <= TARGET and dev["mesh_to_design"] <= TARGET
    assert b["polyline_end_distance_max_over_diagonal"] <= TARGET
    assert rep["delta_f_max"] <= 1e-3 and rep["delta_f_polygons_max"] <= 1e-3
    assert rep["delta_P_constrained_max"] <= 1e-3
    assert rep["distance_mean_over_diagonal"] <= TARGET
    assert rep["flipped_faces"] == 0 and rep["meets_tolerances"]
    # independently of the report: the polylines end on the outline, the polygons are planar
    v = res.optimized.vertices
    mesh = res.optimized.mesh
    outline = res.trimmed.outline
    ends = np.concatenate([pl.vertices[[0, -1]] for pl in mesh.families[0].polylines])
    assert _outline_distance(outline, v[ends]).max() <= TARGET * outline.diagonal
    assert polygon_planarity(v, mesh.polygons).max() <= 1e-3 if mesh.polygons else True
    # the plan's corners are vertices of the mesh
    corners = outline.corner_points()
    if corners.size:
        gap = np.linalg.norm(v[:, None, :] - corners[None], axis=2).min(axis=0)
        assert gap.max() < 1e-9 * outline.diagonal


def test_a_courtyard_mesh_is_one_piece_with_no_face_over_the_hole_and_shared_planes():
    s = DESIGNS["courtyard"]
    res = rationalize(s, RationalizeOptions(planes=PlaneSpec(auto=12)))
    mesh = res.optimized.mesh
    v = res.optimized.vertices
    # no face covers a point of the courtyard (faces may wrap its corners: L-shaped hexagons)
    gx, gy = np.meshgrid(np.linspace(-3.9, 3.9, 17), np.linspace(-2.9, 2.9, 13))
    probes = np.column_stack([gx.ravel(), gy.ravel()])
    for f in mesh.face_lists():
        assert not points_inside(probes, [v[f][:, :2]]).any()
    from scipy.sparse import coo_array
    from scipy.sparse.csgraph import connected_components

    e = mesh.edges
    graph = coo_array((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(mesh.n_vertices,) * 2)
    assert connected_components(graph, directed=False)[0] == 1
    # the planes through the hole cut their U-line in two pieces that keep one plane
    pieces: dict[int, int] = {}
    for pl in mesh.families[0].polylines:
        pieces[pl.index] = pieces.get(pl.index, 0) + 1
    split = [j for j, k in pieces.items() if k == 2]
    assert split
    for pc in res.planes:
        if pc.index in split:
            both = [pl for pl in mesh.families[0].polylines if pl.index == pc.index]
            assert set(np.concatenate([pl.vertices for pl in both]).tolist()) == set(
                pc.vertices.tolist()
            )
    for n, d, pc in zip(
        res.optimized.plane_normals, res.optimized.plane_offsets, res.planes, strict=True
    ):
        assert np.abs(v[pc.vertices] @ n - d).max() < 1e-6 * s.bbox_diagonal


def test_no_trim_keeps_the_grid_of_whole_quads():
    s = DESIGNS["ellipse"]
    res = rationalize(s, RationalizeOptions(planes=PlaneSpec(auto=12), trim=False))
    assert res.optimized.mesh.n_polygons == 0 and not res.report["boundary"]["trimmed"]
    assert res.report["area_covered"] < 0.98  # the staircase of whole quads falls short
    assert rectangle(0, 1, 0, 1).shape == (4, 2)


@pytest.mark.parametrize("k", [5, 8])
def test_planes_oblique_to_the_boundary_still_reach_it(k):
    # a 10 m paraboloid dome on a 10 x 10 grid: the automatic planes run at 45 degrees to its
    # sides, so the grid's strips (1.8 m to 2.4 m wide with the default 0.35 m edges) end in a
    # staircase across them; the extension reaches far enough for that (94 % covered with
    # 8 planes when it reached 2.5 edge lengths only)
    dome = height_field(lambda x, y: 0.02 * (x**2 + y**2), n=10, half=5.0)
    # (cut: on this square plan a grid from wall to wall would turn the planes to the walls)
    rep = rationalize(dome, RationalizeOptions(planes=PlaneSpec(auto=k), conforming=False)).report
    b = rep["boundary"]
    assert rep["status"] == "converged" and rep["flipped_faces"] == 0
    assert abs(b["area_ratio"] - 1.0) <= 0.02
    dev = b["boundary_deviation_over_diagonal"]
    assert max(dev["design_to_mesh"], dev["mesh_to_design"]) <= TARGET
    assert not [w for w in b["warnings"] if w["kind"] == "narrow"]  # a plain square


def test_a_last_strip_at_an_angle_to_its_wall_stays_on_the_extension():
    """A trapezoid whose planes run at 2° to its long walls: the plane continued past the
    design lies a quarter of the margin past its farthest point, so along the whole wall the
    last strip stays on the extension (half the margin left a third of the wall uncovered, a
    wedge 2 % of the diagonal deep)."""
    trapezoid = delaunay_design(
        np.array([[-12, -9], [12, -9], [8, 9], [-8, 9]], float), name="trapezoid"
    )
    rep = rationalize(
        trapezoid, RationalizeOptions(planes=PlaneSpec(auto=8), conforming=False)
    ).report
    b = rep["boundary"]
    assert abs(b["area_ratio"] - 1.0) <= 0.02
    dev = b["boundary_deviation_over_diagonal"]
    assert max(dev["design_to_mesh"], dev["mesh_to_design"]) <= TARGET
