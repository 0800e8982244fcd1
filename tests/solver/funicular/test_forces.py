"""Force densities and equilibrium (paper Section 3, Eqs. 2–3) against closed forms."""

import numpy as np
import pytest

from solver.core.equilibrium import equilibrium_residual
from solver.core.errors import InputError
from solver.funicular.forces import (
    boundary_is_asymptotic,
    force_densities,
    polygon_halfedges,
    require_equilibrium,
    star_planarity,
    vertex_loads,
)
from solver.funicular.formfind import (
    cable_net,
    fdm,
    rectangular_grid,
    shell_on_corners,
    vault_on_rectangle,
)

A_PAR, C_PAR, Q = 10.0, 2.0, 1.5


def paraboloid_grid(nx, ny, lx, ly):
    """z = c − (x² + y²)/a sampled on a regular grid; the boundary is supported."""
    g = rectangular_grid(nx, ny, lx, ly)
    v = g.vertices.copy()
    v[:, 2] = C_PAR - (v[:, 0] ** 2 + v[:, 1] ** 2) / A_PAR
    return g, v


def edge_direction(g):
    """0 for edges along x (U-lines), 1 for edges along y."""
    d = g.vertices[g.edges[:, 1]] - g.vertices[g.edges[:, 0]]
    return (np.abs(d[:, 1]) > np.abs(d[:, 0])).astype(int)


# ---------------------------------------------------------------------------------- loads
def test_vertex_loads_on_a_regular_grid_are_area_shares():
    g = rectangular_grid(4, 3, 8.0, 3.0)  # cells 2 × 1
    p = vertex_loads(g.vertices, g.faces, Q)
    val = g.valence
    corner = val == 2
    edge = g.boundary_vertex_mask & (val == 3)
    inner = ~g.boundary_vertex_mask
    np.testing.assert_allclose(p[inner], Q * 2.0)
    np.testing.assert_allclose(p[edge], Q * 1.0)
    np.testing.assert_allclose(p[corner], Q * 0.5)
    assert p.sum() == pytest.approx(Q * 24.0, rel=1e-14)


def test_vertex_loads_match_quadmesh_areas_and_plan_option():
    g, v = paraboloid_grid(6, 5, 6.0, 4.0)
    curved = g.with_vertices(v)
    np.testing.assert_allclose(vertex_loads(v, g.faces, Q), Q * curved.vertex_areas(), rtol=1e-13)
    plan = vertex_loads(v, g.faces, Q, plan=True)
    np.testing.assert_allclose(plan, Q * curved.vertex_areas(plan=True), rtol=1e-13)
    assert plan.sum() == pytest.approx(Q * 24.0, rel=1e-13)
    assert vertex_loads(v, g.faces, Q).sum() > plan.sum() * 1.01  # the surface is tilted


def test_vertex_loads_on_triangles_are_thirds_of_triangle_areas(rng):
    v = rng.normal(size=(30, 3))
    tri = np.array([rng.choice(30, 3, replace=False) for _ in range(40)])
    # a triangle soup need not be consistently oriented; give each its own vertices
    verts = v[tri].reshape(-1, 3)
    faces = np.arange(verts.shape[0]).reshape(-1, 3)
    p = vertex_loads(verts, faces, 2.0)
    area = 0.5 * np.linalg.norm(
        np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]]),
        axis=1,
    )
    np.testing.assert_allclose(
        p.reshape(-1, 3), np.repeat(2.0 * area[:, None] / 3.0, 3, axis=1), rtol=1e-12
    )


def test_vertex_loads_mixed_polygons():
    # a unit square split into a triangle and a quad-with-five-corners pentagon
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0, 0]], float)
    faces = [np.array([0, 4, 2, 3]), np.array([4, 1, 2])]
    p = vertex_loads(v, faces, 1.0)
    assert p.sum() == pytest.approx(1.0)
    # quad 0-4-2-3 has area 0.75, triangle 4-1-2 area 0.25
    np.testing.assert_allclose(
        p, [0.75 / 4, 0.25 / 3, 0.75 / 4 + 0.25 / 3, 0.75 / 4, 0.75 / 4 + 0.25 / 3]
    )


# ---------------------------------------------------------------------------------- residual
def test_residual_of_a_single_star_has_the_closed_form():
    h, w, p = 0.7, 2.0, 3.0
    v = np.array([[0, 0, h], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], float)
    e = np.array([[0, 1], [2, 0], [0, 3], [4, 0]])
    res = equilibrium_residual(v, e, w, [1, 2, 3, 4], p)
    np.testing.assert_allclose(res[0], [0.0, 0.0, 4 * w * h - p], atol=1e-15)
    assert np.all(res[1:] == 0.0)
    # the least-squares force densities: 4 unknowns, 3 equations; by symmetry all equal
    r = force_densities(v, e, [1, 2, 3, 4], p)
    np.testing.assert_allclose(r.w, p / (4 * h), rtol=1e-9)
    assert r.max_residual < 1e-12


# ---------------------------------------------------------------------------------- force densities
def test_paraboloid_square_grid_recovers_the_known_force_density():
    # constant w on a square grid balances the plan load q h² iff 4 w h²/a = q h², w = q a / 4
    g, v = paraboloid_grid(10, 10, 6.0, 6.0)
    supports = g.boundary_vertex_mask
    loads = vertex_loads(v, g.faces, Q, plan=True)
    r = force_densities(v, g.edges, supports, loads)
    assert r.max_residual < 1e-8
    assert r.mean_residual <= r.max_residual
    assert np.all(r.residual[supports] == 0.0)
    assert r.reference == pytest.approx(Q * 0.36)
    inner = ~supports[g.edges].all(axis=1)
    # the grid has a self-stress (w_x = 1, w_y = −1); the symmetric least-norm choice is q a / 4
    np.testing.assert_allclose(r.w[inner], Q * A_PAR / 4.0, rtol=1e-8)
    np.testing.assert_allclose(r.w[~inner], 0.0, atol=1e-10)


def test_paraboloid_rectangular_grid_lies_in_the_equilibrium_family():
    # cells hx × hy: w_x (along x) and w_y constant with 2(w_x hx² + w_y hy²)/a = q hx hy
    g, v = paraboloid_grid(10, 8, 6.0, 4.0)
    hx, hy = 0.6, 0.5
    supports = g.boundary_vertex_mask
    loads = vertex_loads(v, g.faces, Q, plan=True)
    r = force_densities(v, g.edges, supports, loads)
    assert r.max_residual < 1e-8
    inner = ~supports[g.edges].all(axis=1)
    d = edge_direction(g)
    wx = r.w[inner & (d == 0)]
    wy = r.w[inner & (d == 1)]
    assert np.ptp(wx) < 1e-8 and np.ptp(wy) < 1e-8
    assert 2 * (wx[0] * hx**2 + wy[0] * hy**2) / A_PAR == pytest.approx(Q * hx * hy, rel=1e-10)


def test_vault_force_densities_are_recovered_exactly():
    m = vault_on_rectangle(8, 6, 8.0, 6.0, area_load=Q, rise=2.0)
    mesh = m.mesh
    r = force_densities(mesh.vertices, mesh.edges, m.supports, m.loads)
    assert r.max_residual < 1e-8
    inner = ~np.isin(mesh.edges, m.supports).all(axis=1)
    np.testing.assert_allclose(r.w[inner], m.w[inner], rtol=1e-9)
    rc = force_densities(mesh.vertices, mesh.edges, m.supports, m.loads, sign="compression")
    assert rc.max_residual < 1e-8 and rc.w.min() >= 0.0
    assert rc.n_compression == int(inner.sum()) and rc.n_tension == 0


def test_hanging_net_is_tension_only():
    g = rectangular_grid(7, 7, 7.0, 7.0)
    supports = np.flatnonzero(g.boundary_vertex_mask)
    loads = vertex_loads(g.vertices, g.faces, Q, plan=True)
    v = fdm(g.vertices, g.edges, supports, -2.0, loads)
    assert v[:, 2].max() <= 1e-15 and v[:, 2].min() < -0.5  # it hangs below its supports
    r = force_densities(v, g.edges, supports, loads, sign="tension")
    assert r.max_residual < 1e-8
    assert r.w.max() <= 0.0
    inner = ~np.isin(g.edges, supports).all(axis=1)
    np.testing.assert_allclose(r.w[inner], -2.0, rtol=1e-9)


def test_compression_only_fit_of_a_mixed_structure_is_optimal():
    m = vault_on_rectangle(6, 6, 6.0, 6.0)
    mesh = m.mesh
    along_x = edge_direction(mesh) == 0
    wd = np.where(along_x, 2.0, -0.5)  # arches along x, hanging cables along y
    v = fdm(mesh.vertices * [1, 1, 0], mesh.edges, m.supports, wd, m.loads)
    free = np.ones(mesh.n_vertices, bool)
    free[m.supports] = False
    mixed = force_densities(v, mesh.edges, m.supports, m.loads)
    assert mixed.max_residual < 1e-8 and mixed.n_tension > 0
    rc = force_densities(v, mesh.edges, m.supports, m.loads, sign="compression")
    assert rc.w.min() >= 0.0
    assert rc.max_residual > 1e-2  # it cannot balance without tension
    # KKT: the gradient of ½‖r‖² is zero on free force densities and ≥ 0 on those at the bound
    d = v[mesh.edges[:, 0]] - v[mesh.edges[:, 1]]
    res = rc.residual
    grad = np.einsum("ij,ij->i", res[mesh.edges[:, 0]] - res[mesh.edges[:, 1]], d)
    scale = np.abs(grad).max()
    active = rc.w <= 1e-12
    assert np.all(np.abs(grad[~active]) < 1e-7 * scale)
    assert np.all(grad[active] > -1e-7 * scale)
    with pytest.raises(InputError, match=r"vertex \d+"):
        require_equilibrium(rc, 1e-3)


def test_unloaded_cable_net_has_force_densities_up_to_scale():
    net = cable_net(6, 6, 6.0, 6.0, supports="corners", height=1.0)
    mesh = net.mesh
    r = force_densities(mesh.vertices, mesh.edges, net.supports, 0.0, sign="tension")
    assert r.max_residual < 1e-8
    ratio = r.w / net.w
    assert np.ptp(ratio) < 1e-9 and ratio[0] > 0
    assert r.w.mean() == pytest.approx(-1.0, rel=1e-10)
    flipped = force_densities(mesh.vertices, mesh.edges, net.supports, 0.0, mean_w=2.0)
    np.testing.assert_allclose(flipped.w, -2.0 * r.w, rtol=1e-8)


def test_require_equilibrium_names_the_overloaded_vertex():
    m = vault_on_rectangle(8, 8, 8.0, 8.0, rise=2.0)
    mesh = m.mesh
    k = int(np.flatnonzero(~mesh.boundary_vertex_mask)[20])
    loads = m.loads.copy()
    loads[k] *= 5.0
    r = force_densities(mesh.vertices, mesh.edges, m.supports, loads)
    assert r.worst_vertices(1)[0] == k
    with pytest.raises(InputError, match=rf"worst: vertex {k} "):
        require_equilibrium(r, 1e-3)
    ok = force_densities(mesh.vertices, mesh.edges, m.supports, m.loads)
    require_equilibrium(ok, 1e-8)


def test_a_flat_plate_cannot_carry_vertical_loads():
    g = rectangular_grid(4, 4, 4.0, 4.0)
    r = force_densities(g.vertices, g.edges, g.boundary_vertex_mask, 1.0)
    # every z-equation has zero coefficients: the whole load is residual
    assert r.max_residual == pytest.approx(1.0)
    with pytest.raises(InputError, match="cannot be brought into equilibrium"):
        require_equilibrium(r, 1e-3)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(sign="both"), "sign must be"),
        (dict(bound=-1.0), "bound must be"),
        (dict(mean_w=0.0), "mean_w must be"),
    ],
)
def test_bad_options_are_refused(kwargs, message):
    g = rectangular_grid(2, 2, 2.0, 2.0)
    v = g.vertices + [0, 0, 0]
    v[4, 2] = 1.0
    with pytest.raises(InputError, match=message):
        force_densities(v, g.edges, g.boundary_vertex_mask, 1.0, **kwargs)


def test_bad_inputs_are_refused():
    g = rectangular_grid(2, 2, 2.0, 2.0)
    v = g.vertices
    with pytest.raises(InputError, match="edge indices"):
        force_densities(v, g.edges + 100, [0], 1.0)
    with pytest.raises(InputError, match="support indices"):
        force_densities(v, g.edges, [99], 1.0)
    with pytest.raises(InputError, match="every vertex is supported"):
        force_densities(v, g.edges, np.ones(9, bool), 1.0)
    with pytest.raises(InputError, match="loads"):
        force_densities(v, g.edges, [0], np.ones(4))
    with pytest.raises(InputError, match="non-finite"):
        force_densities(v * np.nan, g.edges, [0], 1.0)
    with pytest.raises(InputError, match="non-manifold"):
        polygon_halfedges(np.array([[0, 1, 2], [0, 1, 3], [1, 0, 4]]), 5)
    with pytest.raises(InputError, match="consistently oriented"):
        polygon_halfedges(np.array([[0, 1, 2], [0, 1, 3]]), 4)


# ---------------------------------------------------------------------------------- stars
def test_star_planarity_of_a_symmetric_star_is_its_tilt():
    s = 0.3  # edges (±1, 0, −s), (0, ±1, s): the best plane is z = 0, each edge tilts atan(s)
    v = np.array([[0, 0, 0], [1, 0, -s], [-1, 0, -s], [0, 1, s], [0, -1, s]], float)
    e = np.array([[0, 1], [0, 2], [3, 0], [0, 4]])
    st = star_planarity(v, e, [0, 1])
    assert st.deviation[0] == pytest.approx(np.arctan(s), rel=1e-12)
    assert st.deviation[1] == 0.0  # a single edge is trivially planar
    assert not st.planar


def test_free_boundary_of_an_unloaded_net_is_asymptotic():
    net = cable_net(8, 6, 8.0, 6.0, supports="corners", height=1.5)
    mesh = net.mesh
    (loop,) = mesh.boundary_loops()
    chk = boundary_is_asymptotic(mesh.vertices, mesh.edges, loop)
    assert chk.deviation.shape == loop.shape
    assert chk.max_deviation < 1e-10 and chk.planar
    # interior stars of the same net are not planar; a loaded shell's free edge is not asymptotic
    inner = np.flatnonzero(~mesh.boundary_vertex_mask)
    assert star_planarity(mesh.vertices, mesh.edges, inner).max_deviation > 1e-5
    shell = shell_on_corners(8, 8, 8.0, 8.0, rise=2.0)
    (sloop,) = shell.mesh.boundary_loops()
    assert boundary_is_asymptotic(shell.mesh.vertices, shell.mesh.edges, sloop).max_deviation > 1e-3
    # moving one boundary vertex off its osculating plane is detected there
    v = mesh.vertices.copy()
    k = int(loop[3])
    v[k, 2] += 0.05
    bad = boundary_is_asymptotic(v, mesh.edges, loop)
    assert bad.deviation[3] > 1e-3 and not bad.planar


def test_sign_constrained_fit_matches_bounded_least_squares_by_bvls():
    """Block principal pivoting reaches the optimum of scipy's dense BVLS (the old method)."""
    import scipy.optimize

    m = vault_on_rectangle(5, 4, 5.0, 4.0)
    mesh = m.mesh
    wd = np.where(edge_direction(mesh) == 0, 2.0, -0.5)
    v = fdm(mesh.vertices * [1, 1, 0], mesh.edges, m.supports, wd, m.loads)
    free = np.setdiff1d(np.arange(mesh.n_vertices), m.supports)
    e = mesh.edges
    # A written out independently: column k holds ±(v_i − v_j) at the free ends of edge k
    A = np.zeros((3 * free.size, e.shape[0]))
    row = {int(i): r for r, i in enumerate(free)}
    for k, (i, j) in enumerate(e):
        for a, b in ((i, j), (j, i)):
            if int(a) in row:
                A[3 * row[int(a)] : 3 * row[int(a)] + 3, k] = v[a] - v[b]
    b = np.zeros(A.shape[0])
    b[2::3] = m.loads[free]
    for sign, bounds in (("compression", (0.25, np.inf)), ("tension", (-np.inf, -0.25))):
        bound = abs(bounds[0] if np.isfinite(bounds[0]) else bounds[1])
        old = scipy.optimize.lsq_linear(A, b, bounds=bounds, method="bvls", tol=1e-14)
        new = force_densities(v, e, m.supports, m.loads, sign=sign, bound=bound)
        assert np.all(new.w >= bounds[0]) and np.all(new.w <= bounds[1])
        r_old = np.linalg.norm(A @ old.x - b)
        r_new = np.linalg.norm(A @ new.w - b)
        assert r_old > 1e-2  # neither sign balances this structure alone
        assert r_new == pytest.approx(r_old, rel=1e-9)
        # the residual report is that of the returned force densities
        res = equilibrium_residual(v, e, new.w, m.supports, m.loads)
        np.testing.assert_allclose(new.residual, res, atol=1e-12)
        assert new.max_residual == pytest.approx(
            np.linalg.norm(res[free], axis=1).max() / m.loads[free].mean()
        )
