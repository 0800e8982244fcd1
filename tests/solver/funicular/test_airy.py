"""The Airy stress surface (paper Section 3.2.1, Eq. 4) against closed forms."""

import numpy as np
import pytest

from solver.core.errors import InputError
from solver.funicular.airy import airy_from_forces, face_planes, forces_from_airy, isotropic_angles
from solver.funicular.forces import force_densities, polygon_halfedges, vertex_loads
from solver.funicular.formfind import (
    cable_net,
    fdm,
    rectangular_grid,
    shell_on_corners,
    vault_on_rectangle,
)

A_PAR, C_PAR, Q = 10.0, 2.0, 1.0


def affine_misfit(values, vertices):
    """Largest deviation of ``values`` from the best affine function of (x, y)."""
    basis = np.column_stack([vertices[:, 0], vertices[:, 1], np.ones(len(vertices))])
    coef = np.linalg.lstsq(basis, values, rcond=None)[0]
    return np.abs(values - basis @ coef).max()


def paraboloid(g):
    v = g.vertices.copy()
    v[:, 2] = C_PAR - (v[:, 0] ** 2 + v[:, 1] ** 2) / A_PAR
    return v


def test_paraboloid_is_self_airy():
    # constant w = q a / 4 balances the paraboloid on a square grid; the Airy surface is then
    # (w/2)(x² + y²) + affine = −(w a / 2) z + affine
    g = rectangular_grid(10, 10, 6.0, 6.0)
    v = paraboloid(g)
    loads = vertex_loads(v, g.faces, Q, plan=True)
    r = force_densities(v, g.edges, g.boundary_vertex_mask, loads)
    assert r.max_residual < 1e-8
    w = Q * A_PAR / 4
    airy = airy_from_forces(v, g.faces, g.edges, r.w)
    assert airy.max_spread < 1e-10
    scale = np.abs(airy.heights).max()
    assert affine_misfit(airy.heights + w * A_PAR / 2 * v[:, 2], v) < 1e-10 * scale
    assert airy.planes.shape == (g.n_faces, 3)
    # the face gradients are the diagram vertices, and the root face's plane is φ = 0
    np.testing.assert_allclose(airy.planes[:, :2], airy.reciprocal.vertices[:, :2])
    np.testing.assert_allclose(airy.planes[0], 0.0, atol=1e-14)
    surf = airy.surface(v)
    np.testing.assert_array_equal(surf[:, :2], v[:, :2])


def test_triangulated_paraboloid_has_the_closed_form_airy_surface():
    # with constant w on a grid triangulated along (1, 1), FDM reproduces the paraboloid when
    # 8 w h²/a = q h²; the Airy surface is the interpolant of w (x² − xy + y²) (convex)
    g = rectangular_grid(8, 8, 6.0, 6.0)
    v = paraboloid(g)
    tri = g.triangulated()
    edges = polygon_halfedges(tri, g.n_vertices).edges
    w = Q * A_PAR / 8
    loads = vertex_loads(v, tri, Q, plan=True)
    np.testing.assert_allclose(fdm(v, edges, g.boundary_vertex_mask, w, loads), v, atol=1e-12)
    airy = airy_from_forces(v, tri, edges, w)
    assert airy.max_spread < 1e-10
    phi = w * (v[:, 0] ** 2 - v[:, 0] * v[:, 1] + v[:, 1] ** 2)
    assert affine_misfit(airy.heights - phi, v) < 1e-10 * np.abs(phi).max()


@pytest.mark.parametrize("make", ["vault", "corners", "hanging"])
def test_isotropic_angles_reproduce_the_horizontal_forces(make):
    if make == "vault":
        m = vault_on_rectangle(7, 5, 7.0, 5.0, rise=2.0)
    elif make == "corners":
        m = shell_on_corners(7, 7, 7.0, 7.0, rise=2.0)  # irregular plan
    else:
        m = cable_net(6, 6, 6.0, 6.0, supports="corners")
    mesh = m.mesh
    v = mesh.vertices
    airy = airy_from_forces(v, mesh.faces, mesh.edges, m.w)
    assert airy.max_spread < 1e-10 * max(1.0, np.abs(airy.heights).max())
    beta = isotropic_angles(v, mesh.faces, airy.heights, edges=mesh.edges)
    interior = mesh.edge_face_count == 2
    plan_length = np.linalg.norm(v[mesh.edges[:, 1], :2] - v[mesh.edges[:, 0], :2], axis=1)
    np.testing.assert_allclose(beta[interior], (m.w * plan_length)[interior], rtol=1e-9)
    assert np.all(beta[~interior] == 0)
    w_back = forces_from_airy(v, mesh.faces, airy.heights, edges=mesh.edges)
    np.testing.assert_allclose(w_back[interior], m.w[interior], rtol=1e-9)
    # compression bends Φ convex across every edge, tension concave
    sign = -1 if make == "hanging" else 1
    assert np.all(sign * beta[interior] > 0)


def test_orientation_of_the_faces_does_not_matter():
    m = shell_on_corners(5, 5, 5.0, 5.0, rise=1.5)
    mesh = m.mesh
    a = airy_from_forces(mesh.vertices, mesh.faces, mesh.edges, m.w)
    b = airy_from_forces(mesh.vertices, mesh.faces[:, ::-1], mesh.edges, m.w)
    assert affine_misfit(a.heights - b.heights, mesh.vertices) < 1e-10
    beta_a = isotropic_angles(mesh.vertices, mesh.faces, a.heights)
    beta_b = isotropic_angles(mesh.vertices, mesh.faces[:, ::-1], a.heights)
    np.testing.assert_allclose(beta_a, beta_b, atol=1e-12)


def test_unbalanced_forces_leave_a_spread():
    m = vault_on_rectangle(6, 6, 6.0, 6.0, rise=2.0)
    mesh = m.mesh
    balanced = airy_from_forces(mesh.vertices, mesh.faces, mesh.edges, m.w)
    assert balanced.max_spread < 1e-12
    w = m.w.copy()
    k = int(np.flatnonzero(mesh.edge_face_count == 2)[10])
    w[k] *= 1.5
    airy = airy_from_forces(mesh.vertices, mesh.faces, mesh.edges, w)
    assert airy.max_spread > 1e-3
    # the diagram's closing error says where: at the two ends of the disturbed edge
    err = np.linalg.norm(airy.reciprocal.closing_error, axis=1)
    assert set(np.flatnonzero(err > 1e-9)) == set(mesh.edges[k].tolist())


def test_face_planes_recover_affine_heights(rng):
    g = rectangular_grid(4, 3, 4.0, 3.0)
    v = g.vertices + np.column_stack(
        [rng.normal(scale=0.1, size=(g.n_vertices, 2)), np.zeros(g.n_vertices)]
    )
    phi = 0.3 * v[:, 0] - 1.7 * v[:, 1] + 0.25
    planes = face_planes(v, g.faces, phi)
    np.testing.assert_allclose(planes, np.tile([0.3, -1.7, 0.25], (g.n_faces, 1)), atol=1e-12)
    np.testing.assert_allclose(isotropic_angles(v, g.faces, phi), 0.0, atol=1e-12)


def test_face_planes_do_not_depend_on_the_units(rng):
    """The same faces in millimetres give the same slopes (heights in mm too) and the same
    offsets in mm; a slender but sound triangle (1 m long, 0.2 mm high) is not taken for a
    degenerate one in either unit, a collinear one is in both."""
    g = rectangular_grid(4, 3, 4.0, 3.0)
    v = g.vertices + np.column_stack(
        [rng.normal(scale=0.1, size=(g.n_vertices, 2)), np.zeros(g.n_vertices)]
    )
    phi = 0.3 * v[:, 0] - 1.7 * v[:, 1] + 0.25 + rng.normal(scale=0.01, size=g.n_vertices)
    metres = face_planes(v, g.faces, phi)
    millimetres = face_planes(1000.0 * v, g.faces, 1000.0 * phi)
    np.testing.assert_allclose(millimetres[:, :2], metres[:, :2], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(millimetres[:, 2], 1000.0 * metres[:, 2], rtol=1e-9)
    thin = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 2e-4, 0.0]])
    for scale in (1.0, 1000.0):
        planes = face_planes(scale * thin, [[0, 1, 2]], scale * np.array([0.0, 0.5, 0.3]))
        np.testing.assert_allclose(planes[0, 0], 0.5, rtol=1e-9)
        line = scale * np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.0, 0.0]])
        with pytest.raises(InputError, match="degenerate top view"):
            face_planes(line, [[0, 1, 2]], np.zeros(3))


def test_airy_needs_a_face_for_every_vertex():
    g = rectangular_grid(2, 2, 2.0, 2.0)
    v = np.vstack([g.vertices, [[5.0, 5.0, 0.0]]])
    with pytest.raises(InputError, match="belong to no face"):
        airy_from_forces(v, g.faces, g.edges, 1.0)
