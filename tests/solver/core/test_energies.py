"""Every term's Jacobian against central finite differences, on random meshes."""

import numpy as np
import pytest
import scipy.sparse as sp

from solver.core.energies import (
    Equilibrium,
    FacePlanarity,
    Fairness,
    Handles,
    Layout,
    Orthogonality,
    PolylinePlanarity,
    Proximity,
    ReferenceSurface,
    TangentProximity,
)
from solver.core.problem import plane_constraints
from tests.solver.meshes import grid, star


def _jac(term, x):
    r, vals = term.evaluate(x)
    assert r.shape == (term.n_residuals,)
    assert vals.shape == term.rows.shape == term.cols.shape
    return sp.coo_matrix((vals, (term.rows, term.cols)), shape=(term.n_residuals, x.size)).toarray()


def _fd(term, x, h=1e-6):
    cols = []
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = h
        cols.append((term.evaluate(x + e)[0] - term.evaluate(x - e)[0]) / (2 * h))
    return np.stack(cols, axis=1)


def _random_x(layout, mesh, rng):
    x = rng.normal(size=layout.size)
    x[: 3 * mesh.n_vertices] = (
        mesh.vertices + rng.normal(scale=0.1, size=mesh.vertices.shape)
    ).ravel()
    return x


def _check(term, x):
    term.update(x)
    ja = _jac(term, x)
    jf = _fd(term, x)
    scale = max(1.0, np.abs(jf).max())
    assert np.abs(ja - jf).max() < 1e-6 * scale
    assert np.abs(ja).max() > 0  # the term does depend on the variables


@pytest.fixture(params=["grid", "star"])
def mesh(request):
    return grid(4, 3, noise=0.1, seed=1) if request.param == "grid" else star(5, seed=2)


def test_polyline_planarity_jacobian(mesh, rng):
    planes = [pc.vertices for pc in plane_constraints(mesh, "U")] + [
        pc.vertices for pc in plane_constraints(mesh, "V", pieces=2)
    ]
    planes = [p for p in planes if len(p) >= 3]
    lay = Layout(n_vertices=mesh.n_vertices, n_planes=len(planes))
    _check(PolylinePlanarity(lay, planes), _random_x(lay, mesh, rng))


def test_face_planarity_jacobian(mesh, rng):
    lay = Layout(n_vertices=mesh.n_vertices, n_face_normals=mesh.n_faces)
    _check(FacePlanarity(lay, mesh.faces), _random_x(lay, mesh, rng))


def test_orthogonality_jacobian(mesh, rng):
    lay = Layout(n_vertices=mesh.n_vertices)
    _check(Orthogonality(lay, mesh.faces), _random_x(lay, mesh, rng))


@pytest.mark.parametrize("sign", [0, 1, -1])
def test_equilibrium_jacobian(mesh, rng, sign):
    lay = Layout(n_vertices=mesh.n_vertices, n_force=mesh.edges.shape[0])
    free = np.flatnonzero(~mesh.boundary_vertex_mask)
    loads = rng.uniform(0.5, 1.5, mesh.n_vertices)
    _check(Equilibrium(lay, mesh, free, sign=sign, loads=loads), _random_x(lay, mesh, rng))


@pytest.mark.parametrize("plan", [False, True])
def test_equilibrium_with_area_loads_differentiates_the_areas(mesh, rng, plan):
    lay = Layout(n_vertices=mesh.n_vertices, n_force=mesh.edges.shape[0])
    free = np.flatnonzero(~mesh.boundary_vertex_mask)
    term = Equilibrium(lay, mesh, free, area_load=2.0, plan_area=plan)
    x = _random_x(lay, mesh, rng)
    term.update(x)
    assert np.allclose(term.loads, 2.0 * mesh.vertex_areas(lay.vertices(x), plan=plan))
    _check(term, x)


def test_fairness_jacobian(mesh, rng):
    lay = Layout(n_vertices=mesh.n_vertices)
    term = Fairness(lay, mesh)
    if mesh.grid_ij is None:
        # interior vertices of valence != 4 (the centre among them) use the Laplacian (Eq. 13)
        singular = (~mesh.boundary_vertex_mask) & (mesh.valence != 4)
        assert singular[0] and term.n_singular == singular.sum()
    _check(term, _random_x(lay, mesh, rng))


def test_fairness_vanishes_on_a_plane_grid():
    m = grid(5, 4)
    lay = Layout(n_vertices=m.n_vertices)
    r, _ = Fairness(lay, m).evaluate(m.vertices.ravel())
    assert np.abs(r).max() < 1e-14


def _reference():
    k = 12
    x, y = np.meshgrid(np.linspace(-1, 5, k), np.linspace(-1, 4, k), indexing="ij")
    v = np.stack([x, y, 0.05 * x * y], -1).reshape(-1, 3)
    a = (np.arange(k - 1)[:, None] * k + np.arange(k - 1)).ravel()
    f = np.r_[np.c_[a, a + k, a + 1], np.c_[a + 1, a + k, a + k + 1]]
    return ReferenceSurface(v, f)


def test_proximity_jacobians(rng):
    m = grid(4, 3, noise=0.1)
    lay = Layout(n_vertices=m.n_vertices)
    ref = _reference()
    verts = np.arange(m.n_vertices)
    x = _random_x(lay, m, rng)
    for term in (Proximity(lay, ref, verts), TangentProximity(lay, ref, verts)):
        _check(term, x)


def test_proximity_closest_points_are_on_the_reference(rng):
    m = grid(4, 3, noise=0.1)
    lay = Layout(n_vertices=m.n_vertices)
    ref = _reference()
    term = TangentProximity(lay, ref, np.arange(m.n_vertices))
    x = m.vertices.ravel().copy()
    term.update(x)
    # the reference is z = 0.05 x y: closest points satisfy it (on a fine mesh, to discretisation)
    c = term.closest
    assert np.abs(c[:, 2] - 0.05 * c[:, 0] * c[:, 1]).max() < 0.05


def test_handles_jacobian(rng):
    m = grid(4, 3)
    lay = Layout(n_vertices=m.n_vertices)
    _check(Handles(lay, np.array([0, 5]), rng.normal(size=(2, 3))), _random_x(lay, m, rng))


def _trimmed_mesh():
    """A 3 x 2 grid of quads whose last column is cut into a pentagon and a triangle (the way a
    boundary trims a grid), with its families given."""
    from solver.core.mesh import Polyline, PolylineFamily, QuadMesh

    v = np.array(
        [
            [0, 0, 0],
            [1, 0, 0],
            [2, 0, 0],
            [0, 1, 0],
            [1, 1, 0.1],
            [2, 1, 0],
            [2.6, 0, 0],
            [2.5, 1, 0],
            [0, 2, 0],
            [1, 2, 0],
            [2.2, 2, 0.1],
            [3.0, 0.6, 0.2],
        ],
        float,
    )
    faces = [[0, 1, 4, 3], [1, 2, 5, 4], [3, 4, 9, 8], [4, 5, 10, 9]]
    polygons = [np.array([2, 6, 11, 7, 5]), np.array([5, 7, 10])]
    u = PolylineFamily("U", (Polyline(np.array([0, 1, 2, 6])), Polyline(np.array([3, 4, 5, 7]))))
    w = PolylineFamily("V", (Polyline(np.array([0, 3, 8])), Polyline(np.array([1, 4, 9]))))
    return QuadMesh(v, faces, polygons=polygons, families=(u, w))


def test_face_planarity_jacobian_with_polygons(rng):
    m = _trimmed_mesh()
    lay = Layout(n_vertices=m.n_vertices, n_face_normals=m.n_faces + m.n_polygons)
    term = FacePlanarity(lay, m.faces, m.polygons)
    assert term.n_residuals == 4 * 4 + 5 + 3 + 6
    _check(term, _random_x(lay, m, rng))
    values, ids = term.violation(m.vertices.ravel())
    assert values.size == 6 and values[4] > 0 and values[5] == 0.0  # a triangle is planar


@pytest.mark.parametrize("plan", [False, True])
def test_equilibrium_area_loads_differentiate_the_polygons_too(rng, plan):
    m = _trimmed_mesh()
    lay = Layout(n_vertices=m.n_vertices, n_force=m.edges.shape[0])
    term = Equilibrium(lay, m, np.arange(1, m.n_vertices), area_load=1.5, plan_area=plan)
    x = _random_x(lay, m, rng)
    term.update(x)
    v = lay.vertices(x).copy()
    if plan:
        v[:, 2] = 0.0
    # a polygon's area shared equally by its corners, a quad's by its four (recomputed here)
    expect = np.zeros(m.n_vertices)
    for face in [*m.faces, *m.polygons]:
        p = v[face]
        area = 0.5 * np.linalg.norm(np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0))
        expect[face] += area / len(face)
    assert np.allclose(term.loads, 1.5 * expect)
    assert np.isclose(m.vertex_areas(v).sum(), m.area(v))
    _check(term, x)


def test_boundary_curve_jacobian_and_sliding(rng):
    from solver.core.curves import SegmentSet
    from solver.core.energies import BoundaryCurve

    m = grid(4, 3, noise=0.1)
    lay = Layout(n_vertices=m.n_vertices)
    t = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    circle = np.column_stack([3 * np.cos(t), 3 * np.sin(t), 0.2 * np.sin(2 * t)])
    curves = SegmentSet(circle, np.roll(circle, -1, axis=0), max_length=0.5)
    term = BoundaryCurve(lay, curves, np.array([0, 3, 7]), m.vertices[[0, 3, 7]])
    _check(term, _random_x(lay, m, rng))
    # a point on the curve has no residual, and moving it along the tangent costs nothing
    x = np.zeros(3 * m.n_vertices)
    x[:3] = 0.5 * (circle[10] + circle[11])  # mid-segment: the tangent is the segment's
    start = np.zeros((3, 3))
    start[0] = x[:3]
    term = BoundaryCurve(lay, curves, np.array([0, 3, 7]), start)
    term.update(x)
    assert np.abs(term.evaluate(x)[0][:3]).max() < 1e-12
    tangent = circle[11] - circle[10]
    x2 = x.copy()
    x2[:3] += 0.3 * tangent  # still on the segment: only the weak anchor pulls it back
    from solver.core.energies.boundary import SLIDE_ANCHOR

    r = term.evaluate(x2)[0][:3]
    assert np.allclose(r, SLIDE_ANCHOR * 0.3 * tangent, atol=1e-12)
    x2[2] += 0.1  # across the curve the full pull
    assert np.abs(term.evaluate(x2)[0][:3]).max() > 0.05


def test_curve_sides_run_from_corner_to_corner():
    from solver.core.energies import curve_sides

    # a square (corners at its 4 points) and a hexagon without corners
    sides = curve_sides([4, 6], [np.array([0, 1, 2, 3]), np.array([], np.int64)])
    np.testing.assert_array_equal(sides, [0, 1, 2, 3, 4, 4, 4, 4, 4, 4])
    # corners at points 2 and 5 of a 7-point loop: segments 0, 1 and 5, 6 are one side
    np.testing.assert_array_equal(curve_sides([7], [np.array([5, 2])]), [1, 1, 0, 0, 0, 1, 1])
    assert curve_sides([4], [np.array([], np.int64)]) is None


def test_a_boundary_vertex_does_not_slide_round_a_corner_onto_the_next_side(rng):
    """A courtyard's wall x = 4 (from (4, 3) down to (4, -3)) and its wall y = 3: a vertex
    that started on the first and slid round the corner to (3.7, 3.0), onto the wall y = 3, is
    pulled back to the first wall (its closest point there is the corner); without the sides
    it would be on the boundary there."""
    from solver.core.curves import SegmentSet
    from solver.core.energies import BoundaryCurve, curve_sides

    hole = np.array([[-4, -3, 0], [-4, 3, 0], [4, 3, 0], [4, -3, 0]], float)  # clockwise
    curves = SegmentSet(hole, np.roll(hole, -1, axis=0), max_length=0.5)
    m = grid(3, 3)
    lay = Layout(n_vertices=m.n_vertices)
    start = np.array([[4.0, 1.0, 0.0]])
    x = np.zeros(3 * m.n_vertices)
    x[:3] = [3.7, 3.0, 0.0]
    free = BoundaryCurve(lay, curves, np.array([0]), start, hard=True)
    sided = BoundaryCurve(
        lay, curves, np.array([0]), start, hard=True, sides=curve_sides([4], [np.arange(4)])
    )
    d_free, _ = free.violation(x)
    d_sided, _ = sided.violation(x)
    assert d_free[0] < 1e-12  # on the wall y = 3
    assert d_sided[0] == pytest.approx(0.3)  # off its own wall, whose closest point is the corner
    sided.update(x)
    np.testing.assert_allclose(sided.closest[0], [4.0, 3.0, 0.0], atol=1e-12)
    # on the wall's line past its end, at (4, 3.2): the whole offset from the corner is
    # pulled back (the part across the line, all the term saw before, is 0 there)
    x[:3] = [4.0, 3.2, 0.0]
    sided.update(x)
    r = sided.evaluate(x)[0][:3]
    np.testing.assert_allclose(r, [0.0, 0.2, 0.0], atol=1e-12)
    _check(sided, _random_x(lay, m, rng))


def test_uneven_fairness_vanishes_on_a_straight_run_however_spaced():
    from solver.core.mesh import Polyline, PolylineFamily, QuadMesh

    m = _trimmed_mesh()
    # put the U-line 0 on a straight line with a short last step (a cut point)
    v = m.vertices.copy()
    v[[0, 1, 2, 6], 1:] = 0.0
    m = QuadMesh(v, m.faces, polygons=m.polygons, families=m.families)
    one = QuadMesh(
        v,
        m.faces,
        polygons=m.polygons,
        families=(PolylineFamily("U", (m.families[0].polylines[0],)), PolylineFamily("V", ())),
    )
    lay = Layout(n_vertices=m.n_vertices)
    r_even = Fairness(lay, one).evaluate(v.ravel())[0]
    r_uneven = Fairness(lay, one, uneven=[6]).evaluate(v.ravel())[0]
    assert np.abs(r_even).max() > 0.1  # steps 1, 1, 0.6: the plain second difference is not 0
    assert np.abs(r_uneven).max() < 1e-12
    assert Polyline  # the families above are built from these classes
