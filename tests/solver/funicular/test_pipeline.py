"""P+F and P+PQ+F meshes (paper Section 3.2.3, Figs. 11–12): equilibrium, planarity, closeness.

Convention: Σ_j w_ij (v_i − v_j) = (0, 0, p_i) at free vertices, p > 0 down, w > 0 compression.
"""

import numpy as np
import pytest

from solver.core.curves import SegmentSet
from solver.core.errors import InputError
from solver.core.metrics import face_planarity, polygon_planarity, polyline_planarity
from solver.core.surface import TriangleSurface
from solver.funicular.airy import airy_from_forces, airy_surface, forces_from_airy, isotropic_angles
from solver.funicular.design import design_forces
from solver.funicular.forces import edge_lookup, vertex_loads
from solver.funicular.formfind import cable_net, fdm, shell_on_corners, vault_on_rectangle
from solver.funicular.paraboloid import paraboloid_grid, pp_pq_f_paraboloid
from solver.funicular.pipeline import pf_remesh
from solver.funicular.projection import map_supports, project_vertically
from solver.funicular.routes import (
    common_conjugate_directions,
    corner_patch_sides,
    corner_vertices,
    plan_axes,
    vertical_plane_choice,
)
from solver.funicular.weights import FUNICULAR_FREE_EDGE_WEIGHTS
from solver.pq.pipeline import PlaneSpec
from tests.solver.funicular.checks import assert_on_the_walls

TARGET = 1e-3


def _residual(v, edges, w, supports, loads):
    """Σ_j w_ij (v_i − v_j) − (0, 0, p_i) at the free vertices, written out independently."""
    f = w[:, None] * (v[edges[:, 0]] - v[edges[:, 1]])
    acc = np.zeros_like(v)
    np.add.at(acc, edges[:, 0], f)
    np.add.at(acc, edges[:, 1], -f)
    acc[:, 2] -= loads
    free = np.setdiff1d(np.arange(v.shape[0]), supports)
    return np.linalg.norm(acc[free], axis=1) / np.abs(loads[free]).mean()


def _triangulated(model):
    m = model.mesh
    return TriangleSurface(m.vertices, m.triangulated(), name="design")


def _forces_on(design, model):
    """The form-finding forces on the triangle mesh's edges (the diagonals carry nothing)."""
    e = design.edges
    idx = edge_lookup(model.mesh.edges, e[:, 0], e[:, 1], design.n_vertices)
    return np.where(idx >= 0, model.w[np.maximum(idx, 0)], 0.0)


def _remesh_model(model, design, **options):
    """``pf_remesh`` of a form-found model's triangulated design with its own forces, supports
    and loads, and an area load of 1."""
    return pf_remesh(
        design,
        _forces_on(design, model),
        model.supports,
        area_load=1.0,
        loads=model.loads,
        **options,
    )


@pytest.fixture(scope="module")
def vault():
    model = vault_on_rectangle(18, 12, 12.0, 8.0, rise=3.0)
    return model, _triangulated(model)


@pytest.fixture(scope="module")
def paraboloid():
    """A triangulated grid on z = c − (x² + y²)/a with its exact forces under a plan load q:
    w = q a k / (4 h) on edges of length h in plan across spacing k (diagonals carry nothing)."""
    nx, ny, lx, ly, a, c, q = 20, 16, 10.0, 8.0, 12.0, 3.0, 1.0
    g = paraboloid_grid(nx, ny, lx, ly, a=a, c=c)
    design = TriangleSurface(g.vertices, g.triangulated(), name="paraboloid")
    v, e = design.vertices, design.edges
    d = np.abs(v[e[:, 1], :2] - v[e[:, 0], :2])
    hx, hy = lx / nx, ly / ny
    w = np.where(
        d[:, 1] < 1e-12,
        q * a * hy / (4 * hx),
        np.where(d[:, 0] < 1e-12, q * a * hx / (4 * hy), 0.0),
    )
    supports = np.flatnonzero(g.boundary_vertex_mask)
    loads = q * g.vertex_areas(plan=True)
    return dict(design=design, w=w, supports=supports, loads=loads, a=a, q=q)


# ---------------------------------------------------------------------------------- stages
def test_design_forces_prefer_compression_and_balance_exactly(vault):
    model, design = vault
    loads = vertex_loads(design.vertices, design.faces, 1.0, plan=True)
    fr, source = design_forces(design, model.supports, loads)
    assert source == "compression"
    assert fr.max_residual < 1e-9 and (fr.w >= 0).all()
    # residual written out independently
    assert _residual(design.vertices, design.edges, fr.w, model.supports, loads).max() < 1e-9
    with pytest.raises(InputError, match="tension-only"):
        design_forces(design, model.supports, loads, sign="tension")


def test_design_not_in_equilibrium_names_the_worst_vertices():
    # the corner shell balances its own (quad plan) loads, not those of its triangulation
    model = shell_on_corners(8, 8, 8.0, 8.0, rise=2.0)
    design = _triangulated(model)
    loads = vertex_loads(design.vertices, design.faces, 1.0, plan=True)
    with pytest.raises(InputError, match=r"cannot be brought into equilibrium.*worst: vertex \d+"):
        design_forces(design, model.supports, loads)
    fr, source = design_forces(
        design, model.supports, model.loads, forces=_forces_on(design, model)
    )
    assert source == "given" and fr.max_residual < 1e-9


def test_paraboloid_is_self_airy(paraboloid):
    """φ = −(q a² / 8) z + affine, so the fitted scale s (z ≈ s φ + ...) is −8 / (q a²)."""
    p = paraboloid
    airy = airy_surface(p["design"], p["w"])
    assert airy.fit_rms < 1e-10 * p["design"].bbox_diagonal
    assert airy.scale == pytest.approx(-8.0 / (p["q"] * p["a"] ** 2), rel=1e-9)
    # Eq. (4) on the fitted surface: isotropic angles are s times the horizontal forces
    s = airy.surface
    beta = isotropic_angles(s.vertices, s.faces, s.vertices[:, 2], edges=s.edges)
    plan = np.linalg.norm(s.vertices[s.edges[:, 1], :2] - s.vertices[s.edges[:, 0], :2], axis=1)
    inner = np.abs(beta) > 0
    assert np.allclose(beta[inner], airy.scale * p["w"][inner] * plan[inner], rtol=1e-8, atol=1e-12)


def test_project_vertically_interpolates_in_the_top_view(paraboloid, rng):
    design = paraboloid["design"]
    pts = np.column_stack(
        [rng.uniform(-4.9, 4.9, 200), rng.uniform(-3.9, 3.9, 200), rng.normal(size=200)]
    )
    out, inside = project_vertically(pts, design)
    assert inside.all() and np.array_equal(out[:, :2], pts[:, :2])
    exact = 3.0 - (pts[:, 0] ** 2 + pts[:, 1] ** 2) / 12.0
    # linear interpolation of a quadratic on triangles of size h: error below h² max|∇²z| / 8
    h2 = (10 / 20) ** 2 + (8 / 16) ** 2
    assert np.abs(out[:, 2] - exact).max() < h2 * (2 / 12.0) / 4
    assert np.all(out[:, 2] <= exact + 1e-12)  # chords lie below a concave surface
    at_vertices, _ = project_vertically(design.vertices + [0, 0, 5.0], design)
    assert np.allclose(at_vertices, design.vertices, atol=1e-12)
    outside, inside = project_vertically([[20.0, 0.0, 0.0]], design)
    assert not inside[0] and outside[0, 0] == 20.0


def test_corners_and_supports_carry_over():
    model = shell_on_corners(8, 8, 8.0, 8.0, rise=2.0)
    design = _triangulated(model)
    assert np.array_equal(corner_vertices(design), np.sort(model.supports))
    grid = paraboloid_grid(6, 6, 7.0, 7.0, a=10.0)  # any quad mesh inside the plan
    supp, offsets = map_supports(design, model.supports, grid)
    assert supp.size == 4 and offsets.size == 4
    corners = design.vertices[model.supports, :2]
    nearest = np.sqrt(((grid.vertices[None, :, :2] - corners[:, None]) ** 2).sum(-1)).min(axis=1)
    assert np.allclose(np.sort(offsets), np.sort(nearest))
    # a supported boundary supports every boundary vertex of the grid near it
    vault = vault_on_rectangle(8, 8, 8.0, 8.0)
    vdesign = _triangulated(vault)
    supp, offsets = map_supports(vdesign, vault.supports, grid)
    assert np.array_equal(supp, np.flatnonzero(grid.boundary_vertex_mask)) and offsets.size == 0


# ---------------------------------------------------------------------------------- P+F
def test_pf_remesh_of_a_form_found_vault_reaches_the_targets(vault):
    model, design = vault
    res = pf_remesh(
        design,
        None,
        model.supports,
        area_load=1.0,
        planes=PlaneSpec(picks=((0.0, np.radians(30.0)),)),
        edge_length=design.bbox_diagonal / 25,
    )
    mesh, w = res.mesh, res.forces
    rep = res.report
    assert rep["design"]["forces"] == "compression" and rep["force_sign"] == "compression"
    # equilibrium at every free vertex, with the loads of the area load on the final top view
    loads = 1.0 * mesh.vertex_areas(plan=True)
    assert np.allclose(loads, res.loads)
    assert _residual(mesh.vertices, mesh.edges, w, res.supports, loads).max() < TARGET
    assert rep["equilibrium_max_over_mean_load"] < TARGET
    # planar polylines in vertical planes
    dp = polyline_planarity(mesh.vertices, [pc.vertices for pc in res.planes])
    assert dp.max() < TARGET and rep["delta_P_max"] == pytest.approx(dp.max())
    assert np.abs(res.plane_normals[:, 2]).max() < 1e-12
    # vertical planes may turn about the vertical while optimising; they stay near the pick
    # (the mesh is cut to the walls: the short polylines in the corners, 3 vertices, turn by a
    # few degrees more)
    turn = np.abs(
        np.degrees(np.arctan2(-res.plane_normals[:, 0], res.plane_normals[:, 1])) % 180 - 30
    )
    long = np.array([len(pc.vertices) >= 5 for pc in res.planes])
    assert turn[long].max() < 1.0 and turn.max() < 5.0
    assert rep["boundary"]["trimmed"] and abs(rep["boundary"]["area_ratio"] - 1) < 0.02
    # a compression-only shell, close to the design
    assert (w > 0).all() and rep["tension_edges"] == 0
    assert rep["distance_mean_over_diagonal"] < 0.01
    assert len(res.planes) >= 8 and mesh.n_vertices > 100


def test_pf_remesh_starts_the_forces_from_the_airy_mesh(vault):
    """Φ₁ has planar faces, so its isotropic angles (Eq. 4) divided by the scale s balance the
    top view of its vertical projection M₁ at every interior vertex (Section 3.2.3)."""
    model, design = vault
    res = pf_remesh(
        design,
        None,
        model.supports,
        area_load=1.0,
        planes=PlaneSpec(auto=8),
        edge_length=design.bbox_diagonal / 20,
        iterations=4,
    )
    phi1 = res.airy_mesh  # cut to the walls: quads and polygons along them
    assert phi1.n_polygons > 0
    assert face_planarity(phi1.vertices, phi1.faces).max() < 1e-3
    assert polygon_planarity(phi1.vertices, phi1.polygons).max() < 1e-3
    m1, inside = project_vertically(phi1.vertices, design)
    assert inside[~phi1.boundary_vertex_mask].all()  # the rim lies on the walls
    w0 = (
        forces_from_airy(phi1.vertices, phi1.face_lists(), phi1.vertices[:, 2], edges=phi1.edges)
        / res.airy.scale
    )
    # a compression vault has a convex Φ (away from the walls, where the cut faces are small)
    away = ~phi1.boundary_vertex_mask[phi1.edges].any(axis=1)
    assert (w0[away] > 0).all()
    e = phi1.edges
    f = w0[:, None] * (m1[e[:, 0], :2] - m1[e[:, 1], :2])
    acc = np.zeros((m1.shape[0], 2))
    np.add.at(acc, e[:, 0], f)
    np.add.at(acc, e[:, 1], -f)
    interior = ~phi1.boundary_vertex_mask
    typical = np.abs(f).max()
    assert np.abs(acc[interior]).max() < 1e-2 * typical
    # and Φ of the final mesh reproduces w × plan length across every interior edge (Eq. 4)
    mesh = res.mesh
    airy = airy_from_forces(mesh.vertices, mesh.face_lists(), mesh.edges, res.forces)
    v = airy.surface(mesh.vertices)
    beta = isotropic_angles(v, mesh.face_lists(), v[:, 2], edges=mesh.edges)
    inner = ~mesh.boundary_edge_mask
    plan = np.linalg.norm(v[mesh.edges[:, 1], :2] - v[mesh.edges[:, 0], :2], axis=1)
    assert np.allclose(
        beta[inner], (res.forces * plan)[inner], rtol=0, atol=1e-2 * np.abs(res.forces * plan).max()
    )


def test_pf_remesh_with_tilted_planes(vault):
    """Fig. 11(d): non-vertical planes, conjugate field of the projected sections on Φ."""
    model, design = vault
    tilt = np.radians(10.0)
    n = np.array([np.cos(tilt), 0.0, np.sin(tilt)])
    spec = PlaneSpec(normals=np.tile(n, (13, 1)), offsets=np.linspace(-5.5, 5.5, 13))
    res = pf_remesh(
        design,
        None,
        model.supports,
        area_load=1.0,
        planes=spec,
        iterations=20,
        edge_length=design.bbox_diagonal / 25,
    )
    rep = res.report
    assert not rep["vertical_planes"]
    assert rep["equilibrium_max_over_mean_load"] < TARGET
    assert rep["delta_P_max"] < TARGET
    # the planes of polylines that reach free vertices stay near the given tilt (a boundary
    # polyline made only of supports may turn further)
    reaches_free = np.array([not np.isin(pc.vertices, res.supports).all() for pc in res.planes])
    assert reaches_free.sum() >= len(res.planes) - 2
    assert np.abs(np.abs(res.plane_normals[reaches_free] @ n) - 1).max() < 1e-2
    assert rep["distance_mean_over_diagonal"] < 0.01 and (res.forces > 0).all()


def test_pf_remesh_refuses_unbalanced_designs():
    model = shell_on_corners(8, 8, 8.0, 8.0, rise=2.0)
    design = _triangulated(model)
    with pytest.raises(InputError, match="equilibrium"):
        pf_remesh(design, None, model.supports, area_load=1.0, planes=PlaneSpec(auto=6))


# ---------------------------------------------------------------------------------- P+PQ+F
def test_p_pq_f_remeshing_of_the_self_airy_paraboloid(paraboloid):
    """Fig. 12 pipeline: Φ ∝ the design, P+PQ remeshing, projection, E_static + P + PQ."""
    p = paraboloid
    res = pf_remesh(
        p["design"],
        p["w"],
        p["supports"],
        area_load=p["q"],
        loads=p["loads"],
        planes=PlaneSpec(picks=((0.0, np.pi / 2),), n_planes=13),
        pq=True,
        edge_length=0.7,
    )
    rep = res.report
    mesh = res.mesh
    assert _residual(mesh.vertices, mesh.edges, res.forces, res.supports, res.loads).max() < TARGET
    assert rep["delta_P_max"] < TARGET
    assert face_planarity(mesh.vertices, mesh.faces).max() < TARGET
    assert rep["distance_mean_over_diagonal"] < 0.01 and (res.forces > 0).all()
    # the unconstrained family comes out nearly planar as well (both are on a self-Airy surface)
    assert rep["delta_P_family_max"]["V"] < 1e-2


def test_pp_pq_f_paraboloid_both_families_planar():
    q, a = 1.0, 12.0
    res = pp_pq_f_paraboloid(
        10, 8, 10.0, 8.0, a=a, c=3.0, area_load=q, angle=np.radians(20.0), perturb=0.25
    )
    mesh = res.mesh
    v = mesh.vertices
    rep = res.report
    for fam in mesh.families:
        assert polyline_planarity(v, [pl.vertices for pl in fam.polylines]).max() < TARGET
    assert face_planarity(v, mesh.faces).max() < TARGET
    assert _residual(v, mesh.edges, res.forces, res.supports, res.loads).max() < TARGET
    assert (res.forces > 0).all() and rep["distance_mean_over_diagonal"] < 1e-3
    # planes vertical, the families in plan directions 20° and 110° (conjugate on the paraboloid)
    assert np.abs(res.plane_normals[:, 2]).max() < 1e-12
    # the start was really perturbed: neither faces nor lines were planar
    start = paraboloid_grid(10, 8, 10.0, 8.0, a=a, c=3.0, angle=np.radians(20.0), perturb=0.25)
    assert face_planarity(start.vertices, start.faces).max() > 1e-2
    # self-Airy: the optimised mesh's Airy surface is −(q a² / 8) z + affine
    airy = airy_from_forces(v, mesh.faces, mesh.edges, res.forces)
    A = np.column_stack([v[:, 2], v[:, 0], v[:, 1], np.ones(len(v))])
    coef, *_ = np.linalg.lstsq(A, airy.heights, rcond=None)
    assert coef[0] == pytest.approx(-q * a * a / 8.0, rel=2e-2)
    assert np.sqrt(np.mean((A @ coef - airy.heights) ** 2)) < 1e-2 * np.ptp(airy.heights)


# ---------------------------------------------------------------------------------- Fig. 13
@pytest.fixture(scope="module")
def elliptic():
    """z = c − u²/a − w²/b over axes (u, w) turned by 25°, on a (u, w) grid with the isotropic
    thrust T in both directions: wu·2hu²/a + ww·2hw²/b = q hu hw with wu hu / hw = ww hw / hu = T.
    Its Airy surface is T (u² + w²)/2 + affine, not proportional to z since a ≠ b."""
    ang, a, b, c, q = np.radians(25.0), 12.0, 24.0, 3.0, 1.0
    nu, nw, lu, lw = 20, 16, 10.0, 8.0
    U, W = np.meshgrid(
        np.linspace(-lu / 2, lu / 2, nu + 1), np.linspace(-lw / 2, lw / 2, nw + 1), indexing="ij"
    )
    X, Y = np.cos(ang) * U - np.sin(ang) * W, np.sin(ang) * U + np.cos(ang) * W
    from solver.core.mesh import QuadMesh

    g = QuadMesh.from_grid(np.stack([X, Y, c - U**2 / a - W**2 / b], axis=2))
    hu, hw = lu / nu, lw / nw
    thrust = q * hu * hw / (2 * hu * hw / a + 2 * hu * hw / b)
    design = TriangleSurface(g.vertices, g.triangulated(), name="elliptic")
    v, e = design.vertices, design.edges
    d = v[e[:, 1]] - v[e[:, 0]]
    du = np.abs(d[:, 0] * np.cos(ang) + d[:, 1] * np.sin(ang))
    dw = np.abs(-d[:, 0] * np.sin(ang) + d[:, 1] * np.cos(ang))
    w = np.where(dw < 1e-9, thrust * hw / hu, np.where(du < 1e-9, thrust * hu / hw, 0.0))
    return dict(
        design=design,
        w=w,
        supports=np.flatnonzero(g.boundary_vertex_mask),
        loads=q * g.vertex_areas(plan=True),
        q=q,
        angle=25.0,
    )


def test_elliptic_paraboloid_is_balanced_and_not_self_airy(elliptic):
    p = elliptic
    d = p["design"]
    assert _residual(d.vertices, d.edges, p["w"], p["supports"], p["loads"]).max() < 1e-10
    airy = airy_surface(d, p["w"])
    # the best affine image of Φ misses the design by 7 % of its rise: Φ is not ∝ z
    assert airy.fit_rms > 0.05 * np.ptp(d.vertices[:, 2])
    angles, weight, gap = common_conjugate_directions(d, airy.surface)
    inner = weight > 0
    assert inner.mean() > 0.9 and np.median(gap[inner]) > 0.2
    # the common conjugate directions are the ellipse's axes, 25° and 115°
    for k, target in ((0, 25.0), (1, 115.0)):
        dev = np.abs((np.degrees(angles[inner, k]) - target + 90.0) % 180.0 - 90.0)
        assert np.median(dev) < 1.0


def test_p_pq_f_on_a_surface_that_is_not_self_airy(elliptic):
    """Fig. 13: with --auto and pq the vertical planes follow the common conjugate net of M and Φ;
    planes that are conjugate on Φ only (60°) leave non-planar faces.  The grid of whole quads
    (``trim=False``) is exact; the grid cut to the walls is in the next test."""
    p = elliptic
    kw = dict(area_load=p["q"], loads=p["loads"], pq=True, edge_length=0.7, trim=False)
    res = pf_remesh(p["design"], p["w"], p["supports"], planes=PlaneSpec(auto=13), **kw)
    rep = res.report
    mesh = res.mesh
    assert rep["common_conjugate"]["used"]
    assert min(abs(rep["common_conjugate"]["angle_deg"] - t) for t in (25.0, 115.0)) < 1.0
    # the constraint phase meets the tolerance (1e-6): equilibrium over the mean load, δ_P, δ_f
    assert rep["status"] == "converged", rep["message"]
    residual = _residual(mesh.vertices, mesh.edges, res.forces, res.supports, res.loads)
    assert residual.max() < 1e-6  # of the mean load
    assert polyline_planarity(mesh.vertices, [pc.vertices for pc in res.planes]).max() < 1e-6
    assert face_planarity(mesh.vertices, mesh.faces).max() < 1e-6
    assert rep["distance_mean_over_diagonal"] < 0.002 and (res.forces > 0).all()
    other = pf_remesh(
        p["design"],
        p["w"],
        p["supports"],
        planes=PlaneSpec(picks=((0.0, np.radians(60.0)),), n_planes=13),
        **kw,
    )
    # planes conjugate on Φ only make the faces planar only by moving away from the design:
    # forty times farther than the common net's (measured 2.0e-3 against 4.8e-5 of the
    # diagonal); the report calls it converged only if it is still within 0.2 %
    ro = other.report
    assert ro["distance_mean_over_diagonal"] > 10 * rep["distance_mean_over_diagonal"]
    holds = max(ro["delta_f_max"], ro["delta_P_max"], ro["equilibrium_max_over_mean_load"]) <= 1e-6
    assert ro["converged"] == (holds and ro["distance_mean_over_diagonal"] <= 2e-3)


def test_p_pq_f_cut_to_the_walls_of_a_surface_that_is_not_self_airy(elliptic):
    """The same vault cut to its walls: the rim slides along them (its corners held), every
    polyline ends on them, the faces along them are planar polygons, and the mesh covers the
    plan.  The cut's wall points must lie on the walls, in their faces' planes and on their
    polyline's vertical plane at once, which a grid on a curved surface meets only to O(h²):
    the constraint phase stops there, within the project's targets (measured: equilibrium
    8.6e-5 of the mean load, δ_f 1e-4)."""
    p = elliptic
    res = pf_remesh(
        p["design"],
        p["w"],
        p["supports"],
        planes=PlaneSpec(auto=13),
        area_load=p["q"],
        loads=p["loads"],
        pq=True,
        edge_length=0.7,
    )
    rep, mesh = res.report, res.mesh
    b = rep["boundary"]
    assert b["trimmed"] and mesh.n_polygons > 0
    assert abs(b["area_ratio"] - 1.0) <= 0.02
    deviation = b["boundary_deviation_over_diagonal"]
    assert max(deviation["design_to_mesh"], deviation["mesh_to_design"]) <= 5e-3
    assert b["polyline_end_distance_max_over_diagonal"] <= 5e-3
    # measured here: balance at the free vertices, planar quads and polygons, planar polylines
    free = np.setdiff1d(np.arange(mesh.n_vertices), res.supports)
    residual = _residual(mesh.vertices, mesh.edges, res.forces, res.supports, res.loads)
    assert residual[free].max() <= TARGET
    assert face_planarity(mesh.vertices, mesh.faces).max() <= TARGET
    assert polygon_planarity(mesh.vertices, mesh.polygons).max() <= TARGET
    assert polyline_planarity(mesh.vertices, [pc.vertices for pc in res.planes]).max() <= TARGET
    # the faces at the walls are triangles; the rim lies on the walls (the design's boundary,
    # a turned rectangle) to 1e-6 of the diagonal in space, one rim vertex on each corner
    assert all(len(f) == 3 for f in mesh.polygons) and b["wall_struts"] > 0
    design = p["design"]
    rim = mesh.vertices[mesh.boundary_vertex_mask]
    loop = design.vertices[design.boundary_loops[0]]
    segments = SegmentSet(loop, np.roll(loop, -1, axis=0), max_length=design.bbox_diagonal / 500)
    d, _, _, _ = segments.closest(rim)
    assert d.max() <= 1e-6 * design.bbox_diagonal
    ahead, back = np.roll(loop, -1, axis=0) - loop, np.roll(loop, 1, axis=0) - loop
    cos = (ahead * back).sum(1) / np.linalg.norm(ahead, axis=1) / np.linalg.norm(back, axis=1)
    corners = loop[cos > -0.5]  # where the outline turns by more than 60°
    assert len(corners) == 4
    assert all(np.linalg.norm(rim - c, axis=1).min() <= 1e-9 for c in corners)
    assert np.isin(np.flatnonzero(mesh.boundary_vertex_mask), res.supports).all()
    assert (res.forces > 0).all()
    assert rep["distance_mean_over_diagonal"] < 0.002


# ---------------------------------------------------------------------------------- free edges
def test_shell_on_corners_is_remeshed_boundary_conforming():
    """Sec. 3.1: the free edges become the boundary rows; every free vertex is balanced."""
    model = shell_on_corners(10, 10, 8.0, 8.0, rise=2.0)
    design = _triangulated(model)
    sides = corner_patch_sides(design, model.supports)
    assert sides is not None and all(
        s[0] in model.supports and s[-1] in model.supports for s in sides
    )
    res = _remesh_model(
        model,
        design,
        planes=PlaneSpec(auto=11),
    )
    mesh = res.mesh
    assert res.report["boundary_conforming"] is not None
    assert np.array_equal(np.sort(res.supports), np.sort(np.flatnonzero(mesh.valence == 2)))
    assert _residual(mesh.vertices, mesh.edges, res.forces, res.supports, res.loads).max() < TARGET
    assert polyline_planarity(mesh.vertices, [pc.vertices for pc in res.planes]).max() < TARGET
    assert (res.forces > 0).all() and res.report["distance_mean_over_diagonal"] < 0.01
    # the boundary of the remeshed Airy grid follows the design's free edges (plan distance to
    # the boundary polygon, written out here); the optimisation then moves the free edges, as
    # the area load on the result's own top view differs from the loads the design balances
    phi1 = res.airy_mesh
    bnd = phi1.vertices[phi1.boundary_vertex_mask, :2]
    loop = design.boundary_loops[0]
    a = design.vertices[loop, :2]
    b = np.roll(a, -1, axis=0)
    t = np.clip(
        np.einsum("psj,sj->ps", bnd[:, None] - a[None], b - a) / ((b - a) ** 2).sum(1), 0, 1
    )
    gap = np.linalg.norm(bnd[:, None] - a[None] - t[..., None] * (b - a)[None], axis=2).min(axis=1)
    assert gap.max() < 0.3 * design.bbox_diagonal / 30
    # given vertical planes on the same design keep the staircase and say why
    given = _remesh_model(
        model,
        design,
        planes=PlaneSpec(picks=((0.0, np.pi / 2),), n_planes=11),
        iterations=3,
    )
    assert given.report["boundary_conforming"] is None and "staircase" in given.report["notes"][0]


def test_p_pq_f_on_the_form_found_vault_is_cut_to_its_walls_by_default(vault):
    """The same vault with the default net: the curved net's whole quads cover about 63 % of
    the plan (measured), so parallel vertical planes cut to the walls are tried, with passes
    relaxing the fairness and closeness, and kept: the mesh covers the plan to its walls and
    meets every target (recomputed here)."""
    model, design = vault
    res = _remesh_model(model, design, planes=PlaneSpec(auto=12), pq=True)
    rep = res.report
    assert rep["common_conjugate"]["route"] == "vertical planes"
    assert any(
        "parallel vertical planes cut to the walls met the targets" in n for n in rep["notes"]
    )
    b = rep["boundary"]
    assert_on_the_walls(b)
    mesh = res.mesh
    v = mesh.vertices
    assert _residual(v, mesh.edges, res.forces, res.supports, res.loads).max() < TARGET
    assert polyline_planarity(v, [pc.vertices for pc in res.planes]).max() < TARGET
    assert face_planarity(v, mesh.faces).max() < TARGET
    assert rep["distance_mean_over_diagonal"] < 0.02 and (res.forces > 0).all()
    # every vertex on the rim is a support on the walls (the rectangle's sides)
    rim = np.flatnonzero(mesh.boundary_vertex_mask)
    assert np.isin(rim, res.supports).all()
    lo, hi = design.vertices[:, :2].min(0), design.vertices[:, :2].max(0)
    side = np.minimum(np.abs(v[rim, :2] - lo), np.abs(v[rim, :2] - hi)).min(axis=1)
    assert side.max() <= 1e-6 * np.linalg.norm(hi - lo)


def test_p_pq_f_on_the_form_found_vault_follows_the_curved_common_net(vault):
    """Fig. 13 on a surface that is not self-Airy and whose common conjugate net turns by 45°
    into the corners (coherence well below 1), so no parallel vertical planes follow it: the grid
    follows the curved net, its U-lines get free planes, and the optimisation (with its
    continuation) reaches every target.  The raw grid is close to PQ on Φ (the net is conjugate
    there); its lines are not planar (δ_P ≈ 5 % raw), which the optimisation fixes."""
    model, design = vault
    w = _forces_on(design, model)
    airy = airy_surface(design, w)
    assert airy.fit_rms > 0.1 * np.ptp(design.vertices[:, 2])  # not self-Airy
    res = _remesh_model(
        model,
        design,
        planes=PlaneSpec(auto=12),
        pq=True,
        pq_net="curved",  # on walls the default tries vertical planes cut to them too (below)
    )
    rep = res.report
    # the default 20 iterations per pass stopped at equilibrium 1.0e-3 and δ_f 3.2e-3 after the
    # continuation; further passes run until the targets are met, within 10 × 20 iterations
    assert 40 < rep["iterations"] <= 200 and rep["optimizer_passes"] > 2
    assert (
        rep["common_conjugate"]["route"] == "curved"
        and max(rep["common_conjugate"]["coherence"]) < 0.9
    )
    mesh = res.mesh
    assert _residual(mesh.vertices, mesh.edges, res.forces, res.supports, res.loads).max() < TARGET
    assert polyline_planarity(mesh.vertices, [pc.vertices for pc in res.planes]).max() < TARGET
    assert face_planarity(mesh.vertices, mesh.faces).max() < TARGET
    assert rep["distance_mean_over_diagonal"] < 0.01 and (res.forces > 0).all()
    phi1 = res.airy_mesh
    assert face_planarity(phi1.vertices, phi1.faces).mean() < 5e-3
    m1, _ = project_vertically(phi1.vertices, design)
    assert polyline_planarity(m1, [pc.vertices for pc in res.planes]).max() > 1e-2


def test_pf_remesh_stops_at_max_iterations(vault):
    model, design = vault
    res = _remesh_model(
        model,
        design,
        planes=PlaneSpec(auto=12),
        pq=True,
        iterations=20,
        max_iterations=20,
    )
    rep = res.report
    # the cap holds for the weighted iterations; the constraint phase alone follows
    assert rep["iterations"] - rep["constraint_phase_iterations"] <= 20
    assert rep["optimizer_passes"] == 1 and rep["constraint_phase_iterations"] >= 1
    holds = max(rep["delta_f_max"], rep["delta_P_max"], rep["equilibrium_max_over_mean_load"])
    assert rep["converged"] == (holds <= 1e-6 and rep["distance_mean_over_diagonal"] <= 2e-3)


# ---------------------------------------------------------------------------------- auto planes
@pytest.mark.parametrize("angle", [0.0, 20.0, 135.0])
def test_plan_axes_of_a_rectangle(angle):
    model = vault_on_rectangle(6, 4, 12.0, 8.0, rise=2.0)
    c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
    v = model.mesh.vertices @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    axes, coherence = plan_axes(TriangleSurface(v, model.mesh.triangulated()))
    assert coherence == pytest.approx(1.0)
    # the first axis is the direction of the shorter (8 m) extent: angle + 90°
    assert np.degrees(axes[0]) == pytest.approx((angle + 90.0) % 180.0, abs=1e-9)
    assert np.degrees(axes[1]) == pytest.approx(angle % 180.0, abs=1e-9)


def _clean_grid(res):
    """A boundary-conforming grid: U × V vertices, (U−1)(V−1) quads, no vertex with fewer than
    two neighbours."""
    mesh, info = res.mesh, res.report["boundary_conforming"]
    assert mesh.n_vertices == info["U_lines"] * info["V_lines"]
    assert mesh.n_faces == (info["U_lines"] - 1) * (info["V_lines"] - 1)
    assert np.bincount(mesh.edges.ravel(), minlength=mesh.n_vertices).min() >= 2


@pytest.mark.parametrize("angle", [0.0, 30.0])
def test_auto_planes_on_a_vault_follow_its_sides(vault, angle):
    """The vault's Airy surface is nearly a paraboloid of revolution, where every direction of
    vertical planes is as good: the planes follow the plan's sides (across the long one), the
    grid is boundary-conforming on the supported boundary with square-ish quads."""
    model, design = vault
    c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
    rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    design = TriangleSurface(design.vertices @ rot, design.faces, name="design")
    res = _remesh_model(
        model,
        design,
        planes=PlaneSpec(auto=10),
    )
    rep = res.report
    assert (
        rep["plane_choice"]["along_plan_axis"] and rep["boundary_conforming"]["supported_boundary"]
    )
    _clean_grid(res)
    assert rep["boundary_conforming"]["U_lines"] == 10
    # vertical planes whose normals point along the long (12 m) side
    long_side = np.array([c, s])
    assert np.abs(res.plane_normals[:, 2]).max() < 1e-12
    assert np.abs(res.plane_normals[:, :2] @ long_side).min() > 1 - 1e-6
    # the grid covers the plan: its extent along the sides is the rectangle's
    plan = res.mesh.vertices[:, :2] @ np.column_stack([long_side, [-s, c]])
    assert np.allclose(np.ptp(plan, axis=0), [12.0, 8.0])
    lengths = np.linalg.norm(
        np.diff(res.mesh.vertices[res.mesh.edges][:, :, :2], axis=1)[:, 0], axis=1
    )
    assert lengths.max() / lengths.min() < 2.0
    mesh = res.mesh
    assert _residual(mesh.vertices, mesh.edges, res.forces, res.supports, res.loads).max() < TARGET
    assert rep["delta_P_max"] < TARGET and rep["distance_mean_over_diagonal"] < 0.01
    assert (res.forces >= 0).all() and rep["tension_edges"] == 0
    # both families carry load (the force diagram does not collapse onto a line)
    d = mesh.vertices[mesh.edges[:, 1], :2] - mesh.vertices[mesh.edges[:, 0], :2]
    across = np.abs(d @ long_side) > np.abs(d @ np.array([-s, c]))
    active = res.forces > 1e-9 * res.forces.max()
    assert np.median(res.forces[across & active]) > 0.3 * np.median(res.forces[~across & active])


def test_vertical_plane_choice_keeps_a_direction_that_is_clearly_better():
    """On an elongated elliptic paraboloid the section directions are not all equal; a plan
    axis is taken only when its worst conjugate angle is nearly the best one."""
    model = vault_on_rectangle(12, 8, 12.0, 8.0, rise=2.0)
    design = _triangulated(model)
    w = _forces_on(design, model)
    airy = airy_surface(design, w)
    spec, info = vertical_plane_choice(design, airy.surface, 8)
    assert spec is not None and info["along_plan_axis"]
    assert np.sin(np.radians(info["worst_alpha_deg"])) >= 0.95 * np.sin(
        np.radians(info["best_alpha_deg"])
    )
    assert info["spacing"] == pytest.approx(12.0 / 8, rel=1e-6)


def test_cable_net_under_a_small_load_is_in_tension_and_balanced():
    net = cable_net(
        8,
        6,
        8.0,
        6.0,
        supports="corners",
        w=-10.0,
        area_load=0.5,
        support_height=lambda x, y: 0.0 * x,
    )
    v = net.mesh.vertices
    assert (net.w < 0).all() and net.loads.sum() == pytest.approx(0.5 * 48.0)
    assert _residual(v, net.mesh.edges, net.w, net.supports, net.loads).max() < 1e-10
    assert v[:, 2].max() == pytest.approx(0.0) and v[:, 2].min() < 0  # it sags below the corners
    # z ∝ q / w (Eq. 3 is linear in the free coordinates)
    twice = fdm(v, net.mesh.edges, net.supports, net.w, 2.0 * net.loads)
    assert np.allclose(twice[:, 2], 2.0 * v[:, 2])


def test_pf_remesh_of_a_cable_net_on_corners_is_all_tension():
    net = cable_net(
        10,
        8,
        10.0,
        8.0,
        supports="corners",
        w=-3.0,
        area_load=1.0,
        support_height=lambda x, y: 0.0 * x,
    )
    design = _triangulated(net)
    w = _forces_on(design, net)
    res = pf_remesh(
        design, w, net.supports, area_load=1.0, loads=net.loads, planes=PlaneSpec(auto=8)
    )
    rep = res.report
    _clean_grid(res)
    assert rep["force_sign"] == "tension" and rep["supports"] == 4
    mesh = res.mesh
    assert (res.forces < 0).all() and rep["tension_edges"] == mesh.edges.shape[0]
    assert _residual(mesh.vertices, mesh.edges, res.forces, res.supports, res.loads).max() < TARGET
    assert rep["delta_P_max"] < TARGET and rep["distance_mean_over_diagonal"] < 0.01


def test_weight_overrides_replace_only_their_terms_of_the_routes_defaults(monkeypatch):
    import solver.funicular.pipeline as fun

    seen = []
    real = fun.Problem

    def recording_problem(*args, **kwargs):
        seen.append(kwargs["weights"])
        return real(*args, **kwargs)

    monkeypatch.setattr(fun, "Problem", recording_problem)
    model = shell_on_corners(8, 8, 8.0, 8.0, rise=2.0)
    design = _triangulated(model)
    _remesh_model(
        model,
        design,
        planes=PlaneSpec(auto=7),
        iterations=1,
        max_iterations=1,
        weight_overrides={"fair": 0.25},
    )
    route = FUNICULAR_FREE_EDGE_WEIGHTS.as_dict()  # four corners: the free-edge route
    used = seen[0].as_dict()
    assert used["fair"] == 0.25
    assert {k: v for k, v in used.items() if k != "fair"} == {
        k: v for k, v in route.items() if k != "fair"
    }
