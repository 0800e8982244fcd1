"""Field-aligned remeshing into a grid whose U-lines lie in the planes (paper Section 2.2.1)."""

import dataclasses

import numpy as np
import pytest

from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.metrics import face_planarity
from solver.pq import remesh as remesh_module
from solver.pq.curvature import SurfaceCurvature, height_field_curvature, jet_fit_curvature
from solver.pq.field import conjugate_field, plane_parameter
from solver.pq.plane_choice import interpolate_vertical
from solver.pq.remesh import STRETCHED_MAX, RemeshResult, remesh, solve_psi, stretched_share
from tests.solver.surfaces import grid_surface


# translational surface z = f(x) + g(y) (x- and y-lines conjugate, translation quads planar)
def translational(x, y):
    return 0.3 * np.sin(x) + 0.15 * y**2


def translational_curvature(surface):
    b = surface.barycenters
    x, y = b[:, 0], b[:, 1]
    return height_field_curvature(
        b, 0.3 * np.cos(x), 0.3 * y, -0.3 * np.sin(x), np.zeros_like(x), np.full_like(y, 0.3)
    )


def translational_normals(points):
    x, y = points[:, 0], points[:, 1]
    n = np.stack([-0.3 * np.cos(x), -0.3 * y, np.ones_like(x)], 1)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def saddle(x, y):  # z = (x^2 - y^2) / 3, also translational; negatively curved
    return (x**2 - y**2) / 3.0


def saddle_curvature(surface):
    b = surface.barycenters
    x, y = b[:, 0], b[:, 1]
    one = np.ones_like(x)
    return height_field_curvature(b, 2 * x / 3, -2 * y / 3, 2 / 3 * one, 0 * one, -2 / 3 * one)


def vertical_family(theta_deg, offsets):
    """Vertical planes whose top view runs at theta against the x axis (Section 2.2.1)."""
    th = np.deg2rad(theta_deg)
    normals = np.tile([-np.sin(th), np.cos(th), 0.0], (len(offsets), 1))
    return normals, np.asarray(offsets, dtype=np.float64)


def run(surface, curvature, planes, **kw):
    phi = plane_parameter(surface, *planes)
    field = conjugate_field(surface, curvature, phi)
    return remesh(surface, field, phi, planes=planes, **kw), field


def plane_residuals(result, planes):
    normals, offsets = planes
    mesh = result.mesh
    k = result.plane_index[mesh.grid_ij[:, 1]]
    nrm = normals[k] / np.linalg.norm(normals[k], axis=1, keepdims=True)
    return (mesh.vertices * nrm).sum(1) - offsets[k]


def edges_by_family(mesh):
    d = mesh.grid_ij[mesh.edges[:, 1]] - mesh.grid_ij[mesh.edges[:, 0]]
    lengths = mesh.edge_lengths()
    return lengths[d[:, 1] == 0], lengths[d[:, 0] == 0]  # U-line edges, V-line edges


def quad_normals(mesh):
    v = mesh.vertices
    f = mesh.faces
    return np.cross(v[f[:, 2]] - v[f[:, 0]], v[f[:, 3]] - v[f[:, 1]])


def assert_grid_combinatorics(mesh):
    """Every face is a grid cell (i, j) -> (i+1, j) -> (i+1, j+1) -> (i, j+1)."""
    ij = mesh.grid_ij[mesh.faces]
    base = ij[:, 0]
    np.testing.assert_array_equal(ij[:, 1] - base, np.tile([1, 0], (len(base), 1)))
    np.testing.assert_array_equal(ij[:, 2] - base, np.tile([1, 1], (len(base), 1)))
    np.testing.assert_array_equal(ij[:, 3] - base, np.tile([0, 1], (len(base), 1)))
    assert np.unique(mesh.grid_ij, axis=0).shape[0] == mesh.n_vertices


def test_translational_surface_gives_the_translation_net():
    surface = grid_surface(translational, 61)
    planes = vertical_family(90.0, -np.linspace(-1.9, 1.9, 20))  # normals (-1, 0, 0): x = const
    h = 0.2
    result, field = run(surface, translational_curvature(surface), planes, edge_length=h)
    assert isinstance(result, RemeshResult)
    mesh = result.mesh
    assert isinstance(mesh, QuadMesh)
    assert_grid_combinatorics(mesh)
    # U-lines lie exactly in their planes
    assert np.abs(plane_residuals(result, planes)).max() < 1e-12
    assert result.plane_index.tolist() == list(range(20))
    # the whole patch is covered with a complete grid: every face's corners exist
    ni = mesh.grid_ij[:, 0].max() + 1
    nj = mesh.grid_ij[:, 1].max() + 1
    assert mesh.n_faces == (ni - 1) * (nj - 1)
    # V-lines follow the conjugate direction t2 = (1, 0, f'): they are the lines y = const
    i = mesh.grid_ij[:, 0]
    y = mesh.vertices[:, 1]
    spread = np.array([np.ptp(y[i == k]) for k in np.unique(i)])
    assert spread.max() < 0.01 * h, spread.max()
    # faces of a translation net are planar
    delta = face_planarity(mesh.vertices, mesh.faces)
    assert delta.max() < 0.005, delta.max()
    # edge lengths: U-line edges at the target; V-line edges follow the plane spacing 0.2 along t2
    u_len, v_len = edges_by_family(mesh)
    np.testing.assert_allclose(u_len, h, rtol=0.03)
    assert np.all(v_len >= 0.2 - 1e-9)
    assert np.all(v_len <= 0.2 * np.sqrt(1 + 0.09) + 1e-3)
    # orientation agrees with the surface
    centres = mesh.vertices[mesh.faces].mean(1)
    assert np.all((quad_normals(mesh) * translational_normals(centres)).sum(1) > 0)
    # vertices are on the surface (on triangle edges): z matches the height field closely
    z = translational(mesh.vertices[:, 0], mesh.vertices[:, 1])
    assert np.abs(mesh.vertices[:, 2] - z).max() < 0.01


def test_psi_is_arc_length_across_the_sections():
    """On z = f(x) + g(y) with planes x = const, psi = -arc length of g in y (+ constant)."""
    surface = grid_surface(translational, 41)
    planes = vertical_family(90.0, -np.linspace(-1.9, 1.9, 12))
    phi = plane_parameter(surface, *planes)
    field = conjugate_field(surface, translational_curvature(surface), phi)
    psi, rms = solve_psi(surface, field)
    y = surface.vertices[:, 1]
    u = 0.3 * y
    arc = (0.5 * u * np.sqrt(1 + u * u) + 0.5 * np.arcsinh(u)) / 0.3  # int sqrt(1 + g'^2) dy
    resid = psi + arc
    assert np.ptp(resid) < 5e-3, np.ptp(resid)
    assert rms < 0.01
    # the area-weighted mean is the free constant's choice
    area = np.bincount(surface.faces.ravel(), np.repeat(surface.face_areas / 3, 3))
    assert abs((area * psi).sum()) < 1e-8 * area.sum()


def test_saddle_with_planes_at_theta_zero():
    """Planes y = const on z = (x^2 - y^2)/3: conjugate to the x-lines are the y-lines."""
    surface = grid_surface(saddle, 61, seed=3)
    planes = vertical_family(0.0, np.linspace(-1.85, 1.85, 19))
    h = 0.25
    result, field = run(surface, saddle_curvature(surface), planes, edge_length=h)
    mesh = result.mesh
    assert_grid_combinatorics(mesh)
    assert np.abs(plane_residuals(result, planes)).max() < 1e-12
    assert (
        np.abs(mesh.vertices[:, 1] - planes[1][result.plane_index[mesh.grid_ij[:, 1]]]).max()
        < 1e-12
    )
    i = mesh.grid_ij[:, 0]
    x = mesh.vertices[:, 0]
    spread = np.array([np.ptp(x[i == k]) for k in np.unique(i)])
    assert spread.max() < 0.02 * h, spread.max()
    delta = face_planarity(mesh.vertices, mesh.faces)
    assert delta.max() < 0.01, delta.max()
    u_len, _ = edges_by_family(mesh)
    np.testing.assert_allclose(u_len, h, rtol=0.05)
    b = mesh.vertices[mesh.faces].mean(1)
    n = np.stack([-2 * b[:, 0] / 3, 2 * b[:, 1] / 3, np.ones(len(b))], 1)
    assert np.all((quad_normals(mesh) * n).sum(1) > 0)
    ni = mesh.grid_ij[:, 0].max() + 1
    assert mesh.n_faces == (ni - 1) * 18


def test_jet_fitted_dome_with_oblique_planes():
    """A non-translational elliptic surface, curvature by jet fitting, planes at 30 degrees."""

    def dome(x, y):
        return -(x**2 + 2 * y**2) / 5 + 0.1 * x * y

    surface = grid_surface(dome, 61, seed=5)
    planes = vertical_family(30.0, np.linspace(-2.4, 2.4, 25))
    result, field = run(surface, jet_fit_curvature(surface), planes, edge_length=0.2)
    mesh = result.mesh
    assert_grid_combinatorics(mesh)
    assert np.abs(plane_residuals(result, planes)).max() < 1e-12
    delta = face_planarity(mesh.vertices, mesh.faces)
    assert delta.mean() < 0.005 and delta.max() < 0.05, (delta.mean(), delta.max())
    u_len, _ = edges_by_family(mesh)
    assert abs(np.median(u_len) / 0.2 - 1) < 0.05
    b = mesh.vertices[mesh.faces].mean(1)
    n = np.stack(
        [2 * b[:, 0] / 5 - 0.1 * b[:, 1], 4 * b[:, 1] / 5 - 0.1 * b[:, 0], np.ones(len(b))], 1
    )
    assert np.all((quad_normals(mesh) * n).sum(1) > 0)
    # each V-line edge runs along t2 of the triangle its midpoint lies over: the angle between
    # them is small where the grid is fine compared with the variation of the field
    s = result.stats
    assert s.alignment_rms < 0.02
    assert s.n_faces == mesh.n_faces and s.planarity_max == pytest.approx(delta.max())


def test_non_parallel_family_is_exactly_planar():
    """A pencil of planes tilted out of the vertical, through a line outside the surface."""
    surface = grid_surface(saddle, 41, seed=7)
    theta = np.deg2rad(np.linspace(-15, 15, 14))
    normals = np.stack([-np.sin(theta), np.cos(theta), 0.3 * np.ones_like(theta)], 1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = normals @ np.array([-6.0, 0.0, 0.0])
    planes = (normals, offsets)
    result, _ = run(surface, saddle_curvature(surface), planes, edge_length=0.2)
    assert_grid_combinatorics(result.mesh)
    assert np.abs(plane_residuals(result, planes)).max() < 1e-12
    delta = face_planarity(result.mesh.vertices, result.mesh.faces)
    assert delta.max() < 0.02


def test_planes_through_vertices_and_counts():
    """Planes through mesh vertices (ties in the sign test) and spacing given by counts."""
    surface = grid_surface(translational, 41, jitter=0.0)
    xs = np.linspace(-2, 2, 41)[2:-2:3]  # grid x values: planes through whole vertex columns
    planes = (np.tile([1.0, 0.0, 0.0], (xs.size, 1)), xs)
    result, _ = run(surface, translational_curvature(surface), planes, counts=15)
    mesh = result.mesh
    assert_grid_combinatorics(mesh)
    assert np.abs(plane_residuals(result, planes)).max() < 1e-12
    assert result.stats.dropped_ambiguous_vertices == 0
    assert mesh.grid_ij[:, 0].max() + 1 == 15
    u_len, _ = edges_by_family(mesh)
    np.testing.assert_allclose(u_len, result.stats.edge_length, rtol=0.03)


def test_interpolated_vertical_family_with_varying_theta():
    """A PlaneFamily from picked (d, theta) points whose direction turns across the surface."""
    surface = grid_surface(translational, 61, seed=9)
    centroid = surface.centroid
    family = interpolate_vertical(
        [(-1.7, np.deg2rad(80.0)), (0.0, np.deg2rad(90.0)), (1.7, np.deg2rad(100.0))],
        18,
        centroid=centroid,
    )
    phi = plane_parameter(surface, family.normals, family.offsets)
    field = conjugate_field(surface, translational_curvature(surface), phi)
    result = remesh(surface, field, phi, planes=family, edge_length=0.2)
    mesh = result.mesh
    assert_grid_combinatorics(mesh)
    k = result.plane_index[mesh.grid_ij[:, 1]]
    np.testing.assert_allclose(
        family.signed_distances(mesh.vertices)[np.arange(mesh.n_vertices), k], 0.0, atol=1e-12
    )
    delta = face_planarity(mesh.vertices, mesh.faces)
    assert delta.max() < 0.02, delta.max()
    centres = mesh.vertices[mesh.faces].mean(1)
    assert np.all((quad_normals(mesh) * translational_normals(centres)).sum(1) > 0)


def test_orientation_follows_the_surface():
    """With the surface's orientation reversed the quads turn over with it."""
    surface = grid_surface(translational, 41).flipped()
    up = translational_curvature(surface)
    down = SurfaceCurvature.from_second_form(up.points, -up.normals, -up.second_form)
    planes = vertical_family(90.0, -np.linspace(-1.9, 1.9, 12))
    result, field = run(surface, down, planes, edge_length=0.25)
    mesh = result.mesh
    assert_grid_combinatorics(mesh)
    centres = mesh.vertices[mesh.faces].mean(1)
    assert np.all((quad_normals(mesh) * translational_normals(centres)).sum(1) < 0)
    assert np.all((np.cross(field.t1, field.t2) * surface.face_normals).sum(1) > 0)


def _crosses_box(p, q, box):
    """Does the segment pq (top view) meet the open box (x0, x1, y0, y1)?  Sampled densely."""
    t = np.linspace(0, 1, 201)[None, :, None]
    pts = p[:, None, :2] + t * (q - p)[:, None, :2]
    x0, x1, y0, y1 = box
    inside = (pts[..., 0] > x0) & (pts[..., 0] < x1) & (pts[..., 1] > y0) & (pts[..., 1] < y1)
    return inside.any(1)


def assert_no_face_over(mesh, box):
    v = mesh.vertices
    f = mesh.faces
    for a, b in ((0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3)):  # edges and diagonals
        assert not _crosses_box(v[f[:, a]], v[f[:, b]], box).any()


def test_sections_in_two_pieces_are_not_bridged():
    """A slit narrower than h cuts the sections y = const in two: no U-edge may jump it."""
    planes = vertical_family(0.0, np.linspace(-1.9, 1.9, 20))
    full = grid_surface(translational, 81, jitter=0.0)  # grid step 0.05
    h = 0.2
    first, _ = run(full, translational_curvature(full), planes, edge_length=h)
    # put a two-cell slit (width 0.1) between two consecutive grid vertices of an upper U-line,
    # where no level of psi falls into it, so that a careless grid would bridge it
    m = first.mesh
    on_line = m.grid_ij[:, 1] == 15
    xv = np.sort(m.vertices[on_line, 0])
    k = np.searchsorted(xv, 0.0)
    xa, xb = xv[k - 1], xv[k]
    xc = 0.05 * np.round(0.5 * (xa + xb) / 0.05)
    assert xa < xc - 0.05 and xc + 0.05 < xb  # the slit sits between the two vertices
    slit = (xc - 0.05, xc + 0.05, -0.5, 2.5)  # open at the top boundary
    surface = grid_surface(
        translational, 81, jitter=0.0, hole=(slit[0] + 1e-6, slit[1] - 1e-6, -0.5, 2.5)
    )
    result, _ = run(surface, translational_curvature(surface), planes, edge_length=h)
    mesh = result.mesh
    assert_grid_combinatorics(mesh)
    assert np.abs(plane_residuals(result, planes)).max() < 1e-12
    assert_no_face_over(mesh, slit)
    assert result.stats.dropped_disconnected_faces > 0
    # both sides of the slit are still meshed along it, and joined below it
    top = mesh.vertices[:, 1] > 0.5
    assert (mesh.vertices[top, 0] < xa + 1e-9).any() and (mesh.vertices[top, 0] > xb - 1e-9).any()
    centres = mesh.vertices[mesh.faces].mean(1)
    assert np.any((np.abs(centres[:, 0] - xc) < 0.1) & (centres[:, 1] < -0.6))


def test_slit_between_two_planes_is_not_bridged():
    """A slit parallel to the planes, between two of them: no V-edge may jump it."""
    xs = np.linspace(-1.9, 1.9, 20)
    slit = (-0.05, 0.05, -0.5, 2.5)  # between the planes x = -0.1 and x = 0.1, two cells wide
    surface = grid_surface(
        translational, 81, jitter=0.0, hole=(slit[0] + 1e-6, slit[1] - 1e-6, -0.5, 2.5)
    )
    planes = (np.tile([1.0, 0.0, 0.0], (20, 1)), xs)
    result, _ = run(surface, translational_curvature(surface), planes, edge_length=0.2)
    mesh = result.mesh
    assert_grid_combinatorics(mesh)
    assert_no_face_over(mesh, slit)
    assert result.stats.dropped_disconnected_faces > 0
    # below the slit the two sides are joined by faces between planes 9 and 10
    j = mesh.grid_ij[mesh.faces[:, 0], 1]
    assert np.any(result.plane_index[j] == 9)


def test_remesh_rejects_bad_options():
    surface = grid_surface(translational, 21)
    planes = vertical_family(90.0, -np.linspace(-1.5, 1.5, 8))
    phi = plane_parameter(surface, *planes)
    field = conjugate_field(surface, translational_curvature(surface), phi)
    with pytest.raises(InputError, match="not both"):
        remesh(surface, field, phi, planes=planes, edge_length=0.2, counts=4)
    with pytest.raises(InputError, match="positive"):
        remesh(surface, field, phi, planes=planes, edge_length=-1.0)
    with pytest.raises(InputError, match="phi has"):
        remesh(surface, field, phi[:-1], planes=planes)
    far = vertical_family(90.0, -np.linspace(10, 12, 5))
    phi_far = plane_parameter(surface, *far)
    field_far = conjugate_field(surface, translational_curvature(surface), phi_far)
    with pytest.raises(InputError, match="no plane"):
        remesh(surface, field_far, phi_far, planes=far)


def test_default_edge_length_is_the_plane_spacing_on_the_surface():
    """Without edge_length or counts, h is the distance between planes measured on the surface."""
    surface = grid_surface(lambda x, y: 0.5 * x, 21)  # an inclined plane, flat: S = 0
    zero = np.zeros((surface.n_faces, 3, 3))
    flat = SurfaceCurvature.from_second_form(surface.barycenters, surface.face_normals, zero)
    xs = np.linspace(-1.8, 1.8, 10)
    planes = (np.tile([1.0, 0.0, 0.0], (10, 1)), xs)
    result, field = run(surface, flat, planes)
    spacing = (xs[1] - xs[0]) * np.sqrt(1 + 0.25)
    assert result.stats.edge_length == pytest.approx(spacing, rel=1e-9)
    # flat: t2 is orthogonal to t1 and the grid is made of squares of side h
    np.testing.assert_allclose(field.alpha, np.pi / 2, atol=1e-9)
    u_len, v_len = edges_by_family(result.mesh)
    np.testing.assert_allclose(u_len, spacing, rtol=1e-6)
    np.testing.assert_allclose(v_len, spacing, rtol=1e-6)
    assert face_planarity(result.mesh.vertices, result.mesh.faces).max() < 1e-9


def test_without_planes_the_iso_lines_of_phi_are_used():
    """For equally spaced parallel planes the iso-lines phi = j are the plane sections."""
    surface = grid_surface(translational, 31)
    planes = vertical_family(90.0, -np.linspace(-1.8, 1.8, 10))
    phi = plane_parameter(surface, *planes)
    field = conjugate_field(surface, translational_curvature(surface), phi)
    exact = remesh(surface, field, phi, planes=planes, edge_length=0.3)
    approx = remesh(surface, field, phi, edge_length=0.3)
    assert exact.stats.exact_sections and not approx.stats.exact_sections
    np.testing.assert_array_equal(exact.mesh.faces, approx.mesh.faces)
    np.testing.assert_allclose(exact.mesh.vertices, approx.mesh.vertices, atol=1e-12)


def _turned_field(surface, field, beta):
    """``field`` with t2 turned to the angle ``beta`` (per face) from the x axis in plan,
    projected to the faces' planes: a direction no family of unit-spaced lines follows."""
    n = np.cross(field.t1, field.t2)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t2 = np.stack([np.cos(beta), np.sin(beta), np.zeros_like(beta)], 1)
    t2 -= (t2 * n).sum(1, keepdims=True) * n
    t2 /= np.linalg.norm(t2, axis=1, keepdims=True)
    t2 *= np.sign((np.cross(field.t1, t2) * n).sum(1))[:, None]
    alpha = np.arccos(np.clip(np.abs((field.t1 * t2).sum(1)), 0.0, 1.0))
    return dataclasses.replace(field, t2=t2, alpha=alpha)


def test_a_turning_field_lowers_the_alignment_weight_so_the_v_lines_keep_their_step(
    monkeypatch,
):
    """t2 turning with y (0.5 y rad from the x axis) cannot be followed by lines one step apart
    along the planes: with w = 100 the levels of psi spread apart on a third of the dome (the
    grid's U-edges up to 3.5 steps long).  The weight is lowered until at most a tenth of the
    area is stretched over twice the step, and the grid then has edges within about twice the
    step and more faces."""
    surface = grid_surface(lambda x, y: 0.15 * (x**2 + y**2), 41)
    b = surface.barycenters
    one = np.ones(len(b))
    curvature = height_field_curvature(
        b, 0.3 * b[:, 0], 0.3 * b[:, 1], 0.3 * one, 0 * one, 0.3 * one
    )
    planes = vertical_family(90.0, -np.linspace(-1.9, 1.9, 12))
    phi = plane_parameter(surface, *planes)
    field = _turned_field(surface, conjugate_field(surface, curvature, phi), 0.5 * b[:, 1])
    psi, _ = solve_psi(surface, field, alignment_weight=100.0)
    assert stretched_share(surface, field, psi) > 0.3

    result = remesh(surface, field, phi, planes=planes)
    h = result.stats.edge_length
    assert result.stats.alignment_weight < 100.0
    assert result.stats.stretched <= STRETCHED_MAX
    u_edges, _ = edges_by_family(result.mesh)
    assert u_edges.max() < 2.2 * h, (u_edges.max(), h)
    planar = face_planarity(result.mesh.vertices, result.mesh.faces)
    assert planar.max() < 0.05  # the optimiser's start: a few per cent

    monkeypatch.setattr(remesh_module, "STRETCHED_MAX", 1.0)  # the weight held at 100
    held = remesh(surface, field, phi, planes=planes)
    assert held.stats.alignment_weight == 100.0
    held_u, _ = edges_by_family(held.mesh)
    assert held_u.max() > 3.0 * h
    assert result.mesh.n_faces > 1.15 * held.mesh.n_faces


def test_a_field_that_lines_follow_keeps_the_alignment_weight():
    """On the translational surface the conjugate field is a net of lines: w stays at 100."""
    surface = grid_surface(translational, 41)
    planes = vertical_family(90.0, -np.linspace(-1.9, 1.9, 12))
    result, _ = run(surface, translational_curvature(surface), planes)
    assert result.stats.alignment_weight == 100.0
    assert result.stats.stretched == 0.0
