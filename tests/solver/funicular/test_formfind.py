"""The force density method and its example inputs (paper Section 3, Eq. 3)."""

import numpy as np
import pytest

from solver.core.equilibrium import equilibrium_residual
from solver.core.errors import InputError
from solver.funicular.forces import vertex_loads
from solver.funicular.formfind import (
    cable_net,
    fdm,
    rectangular_grid,
    shell_on_corners,
    vault_on_rectangle,
)


def relative_residual(mesh, supports, w, loads):
    res = equilibrium_residual(mesh.vertices, mesh.edges, w, supports, loads)
    free = np.ones(mesh.n_vertices, bool)
    free[supports] = False
    ref = np.abs(loads[free]).mean() if np.any(loads[free]) else np.abs(w).mean()
    return np.linalg.norm(res, axis=1).max() / ref


def test_rectangular_grid_layout():
    g = rectangular_grid(4, 2, 8.0, 2.0)
    assert g.n_vertices == 15 and g.n_faces == 8
    assert g.vertices[:, 0].min() == -4.0 and g.vertices[:, 1].max() == 1.0
    np.testing.assert_allclose(g.face_areas(), 2.0 * 1.0)
    # faces run counter-clockwise seen from above
    v = g.vertices[g.faces]
    signed = 0.5 * np.sum(
        v[:, :, 0] * np.roll(v[:, :, 1], -1, 1) - np.roll(v[:, :, 0], -1, 1) * v[:, :, 1], 1
    )
    assert np.all(signed > 0)
    with pytest.raises(InputError):
        rectangular_grid(0, 3, 1.0, 1.0)


def test_fdm_reproduces_the_paraboloid_exactly():
    # the 5-point Laplacian of a quadratic is exact: with supports on z = c − (x²+y²)/a and
    # w = q a hx hy / (2 (hx² + hy²)) the interior lands on the paraboloid
    a, c, q = 8.0, 1.0, 2.0
    g = rectangular_grid(10, 8, 5.0, 3.2)
    hx, hy = 0.5, 0.4
    target = g.vertices.copy()
    target[:, 2] = c - (target[:, 0] ** 2 + target[:, 1] ** 2) / a
    start = target.copy()
    start[~g.boundary_vertex_mask] = [0.3, -0.2, 0.0]  # free positions are ignored
    loads = vertex_loads(target, g.faces, q, plan=True)
    w = q * a * hx * hy / (2 * (hx**2 + hy**2))
    v = fdm(start, g.edges, g.boundary_vertex_mask, w, loads)
    np.testing.assert_allclose(v, target, atol=1e-12)


def test_fdm_balances_arbitrary_positive_force_densities(rng):
    g = rectangular_grid(7, 5, 7.0, 5.0)
    supports = np.flatnonzero(g.boundary_vertex_mask)
    w = rng.uniform(0.5, 2.0, g.edges.shape[0])
    loads = rng.uniform(0.5, 1.5, g.n_vertices)
    v = fdm(g.vertices[:, :2], g.edges, supports, w, loads)
    assert relative_residual(g.with_vertices(v), supports, w, loads) < 1e-12
    np.testing.assert_array_equal(v[supports], g.vertices[supports])
    assert v[~g.boundary_vertex_mask, 2].min() > 0  # compression under gravity rises


def test_vault_on_rectangle_keeps_a_regular_plan_and_planar_rows():
    m = vault_on_rectangle(8, 6, 8.0, 6.0, area_load=1.5, rise=2.5)
    mesh = m.mesh
    plan = rectangular_grid(8, 6, 8.0, 6.0).vertices
    np.testing.assert_allclose(mesh.vertices[:, :2], plan[:, :2], atol=1e-13)
    assert mesh.vertices[:, 2].max() == pytest.approx(2.5)
    assert np.all(m.w > 0) and np.ptp(m.w) < 1e-12
    assert relative_residual(mesh, m.supports, m.w, m.loads) < 1e-12
    np.testing.assert_array_equal(np.sort(m.supports), np.flatnonzero(mesh.boundary_vertex_mask))
    # every U- and V-line lies in a vertical plane (y = const, x = const): a P+F mesh already
    for line in mesh.families[0].polylines:
        assert np.ptp(mesh.vertices[line.vertices, 1]) < 1e-13
    for line in mesh.families[1].polylines:
        assert np.ptp(mesh.vertices[line.vertices, 0]) < 1e-13
    # symmetric about both axes
    z = {tuple(np.round(p[:2], 9)): p[2] for p in mesh.vertices}
    for (x, y), h in z.items():
        assert z[(round(-x, 9) + 0.0, y)] == pytest.approx(h, abs=1e-12)


def test_rise_scales_force_densities_inversely():
    low = vault_on_rectangle(5, 5, 5.0, 5.0, w=1.0)
    high = vault_on_rectangle(5, 5, 5.0, 5.0, w=1.0, rise=2 * low.mesh.vertices[:, 2].max())
    np.testing.assert_allclose(high.w, low.w / 2)
    np.testing.assert_allclose(high.mesh.vertices[:, 2], 2 * low.mesh.vertices[:, 2], atol=1e-13)


def test_shell_on_corners():
    m = shell_on_corners(8, 8, 8.0, 8.0, rise=2.0)
    mesh = m.mesh
    assert m.supports.size == 4
    assert np.all(np.isin(np.abs(mesh.vertices[m.supports, :2]), [4.0]))
    assert np.all(mesh.vertices[m.supports, 2] == 0.0)
    assert relative_residual(mesh, m.supports, m.w, m.loads) < 1e-12
    assert np.all(m.w > 0)
    free_edge = mesh.boundary_vertex_mask.copy()
    free_edge[m.supports] = False
    # the free edges pull inwards (away from the rectangle's sides) and rise
    side = np.abs(mesh.vertices[free_edge, :2]).max(axis=1)
    assert np.all(side < 4.0 - 1e-3)
    assert np.all(mesh.vertices[free_edge, 2] > 0)
    assert mesh.vertices[:, 2].max() == pytest.approx(2.0)


def test_cable_net_on_corners_is_a_tension_net_without_loads():
    net = cable_net(6, 6, 6.0, 6.0, supports="corners", height=1.0)
    mesh = net.mesh
    assert np.all(net.w < 0) and np.all(net.loads == 0)
    assert sorted(np.round(mesh.vertices[net.supports, 2], 12)) == [-1.0, -1.0, 1.0, 1.0]
    res = equilibrium_residual(mesh.vertices, mesh.edges, net.w, net.supports, 0.0)
    assert np.abs(res).max() < 1e-12
    bnd = mesh.edge_face_count == 1
    np.testing.assert_allclose(net.w[bnd], 4 * net.w[~bnd][0])


def test_cable_net_on_a_hyperbolic_paraboloid_boundary_is_the_pq_hypar():
    # (x² − y²)/c is discrete-harmonic on a square grid: constant w reproduces it, and the grid's
    # quads are planar (z0 + z2 = z1 + z3 on a translational surface)
    c = 5.0
    net = cable_net(
        8, 8, 6.0, 6.0, supports="boundary", support_height=lambda x, y: (x**2 - y**2) / c
    )
    v = net.mesh.vertices
    np.testing.assert_allclose(v[:, 2], (v[:, 0] ** 2 - v[:, 1] ** 2) / c, atol=1e-12)
    f = net.mesh.faces
    np.testing.assert_allclose(
        v[f[:, 0], 2] + v[f[:, 2], 2] - v[f[:, 1], 2] - v[f[:, 3], 2], 0, atol=1e-12
    )
    saddle = cable_net(6, 6, 6.0, 6.0, supports="boundary", height=2.0)
    vs = saddle.mesh.vertices
    np.testing.assert_allclose(vs[:, 2], 2.0 * (vs[:, 0] / 3.0) * (vs[:, 1] / 3.0), atol=1e-12)


def test_fdm_refuses_loose_vertices_and_missing_supports():
    g = rectangular_grid(3, 3, 3.0, 3.0)
    w = np.ones(g.edges.shape[0])
    centre = np.flatnonzero(~g.boundary_vertex_mask)
    cut = np.isin(g.edges, centre).any(axis=1) & ~np.isin(g.edges, centre).all(axis=1)
    w[cut] = 0.0  # the four interior vertices float free
    with pytest.raises(InputError, match="not connected to any support"):
        fdm(g.vertices, g.edges, g.boundary_vertex_mask, w, 1.0)
    with pytest.raises(InputError, match="at least one support"):
        fdm(g.vertices, g.edges, [], 1.0, 1.0)
    with pytest.raises(InputError, match="force densities"):
        fdm(g.vertices, g.edges, [0], np.ones(3), 1.0)
    with pytest.raises(InputError, match="supports must be"):
        cable_net(3, 3, 1.0, 1.0, supports="edges")
