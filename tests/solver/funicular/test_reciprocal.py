"""The reciprocal force diagram (paper Sections 3.1 and 3.2.1, Figs. 9–11)."""

import numpy as np
import pytest

from solver.core.equilibrium import equilibrium_residual
from solver.core.errors import InputError
from solver.funicular.forces import force_densities, polygon_halfedges
from solver.funicular.formfind import (
    cable_net,
    rectangular_grid,
    shell_on_corners,
    vault_on_rectangle,
)
from solver.funicular.reciprocal import (
    accumulate,
    anet_deviation,
    reciprocal_diagram,
    spanning_tree,
)


def rotate_minus_90(xy):
    return np.stack([xy[:, 1], -xy[:, 0]], axis=1)


def test_accumulate_sums_along_tree_paths(rng):
    n = 200
    parent = np.array([-1] + [int(rng.integers(0, k)) for k in range(1, n)])
    parent[57] = -1  # a second root
    delta = rng.normal(size=(n, 2))
    expected = np.zeros((n, 2))
    for v in range(n):  # parents precede children here
        if parent[v] >= 0:
            expected[v] = expected[parent[v]] + delta[v]
    np.testing.assert_allclose(accumulate(parent, delta), expected, atol=1e-12)


def test_spanning_tree_covers_every_component():
    edges = np.array([[0, 1], [1, 2], [2, 0], [3, 4], [4, 3]])
    parent, tree_edge = spanning_tree(6, edges, root=2)
    assert parent[2] == -1 and parent[3] == -1 and parent[5] == -1
    assert (parent >= 0).sum() == 3
    for v in np.flatnonzero(parent >= 0):
        assert set(edges[tree_edge[v]]) == {v, parent[v]}


def test_plan_diagram_of_a_balanced_vault_closes():
    m = vault_on_rectangle(6, 5, 6.0, 5.0, rise=2.0)
    mesh = m.mesh
    rec = reciprocal_diagram(mesh.vertices, mesh.faces, m.w, edges=mesh.edges)
    assert rec.vertices.shape == (mesh.n_faces, 3) and np.all(rec.vertices[:, 2] == 0)
    assert rec.orientation == 1 and rec.mode == "plan"
    assert rec.max_closing_error < 1e-12
    assert np.abs(rec.mismatch).max() < 1e-12
    interior = mesh.edge_face_count == 2
    assert rec.edges.shape[0] == int(interior.sum())
    # every dual edge is the rotated horizontal force: perpendicular to its edge, |w| ‖ē‖ long
    e = mesh.edges[rec.primal_edge]
    d = mesh.vertices[e[:, 1], :2] - mesh.vertices[e[:, 0], :2]
    dual = rec.vertices[rec.edges[:, 0], :2] - rec.vertices[rec.edges[:, 1], :2]
    np.testing.assert_allclose(np.einsum("ij,ij->i", dual, d), 0.0, atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.norm(dual, axis=1),
        np.abs(m.w[rec.primal_edge]) * np.linalg.norm(d, axis=1),
        rtol=1e-12,
    )
    # a regular vault's diagram is a regular grid: forces w h on every edge
    assert rec.closed.sum() == int((~mesh.boundary_vertex_mask).sum())


@pytest.mark.parametrize("flip", [False, True])
def test_closing_error_is_the_rotated_horizontal_residual(rng, flip):
    m = shell_on_corners(6, 6, 6.0, 6.0, rise=2.0)
    mesh = m.mesh
    w = m.w * (1 + 0.2 * rng.standard_normal(m.w.size))
    faces = mesh.faces[:, ::-1] if flip else mesh.faces
    rec = reciprocal_diagram(mesh.vertices, faces, w, edges=mesh.edges)
    assert rec.orientation == (-1 if flip else 1)
    res = equilibrium_residual(mesh.vertices, mesh.edges, w, m.supports, m.loads)
    expected = rotate_minus_90(res[:, :2])
    closed = rec.closed
    np.testing.assert_array_equal(closed, ~mesh.boundary_vertex_mask)
    np.testing.assert_allclose(rec.closing_error[closed, :2], expected[closed], atol=1e-12)
    assert rec.max_closing_error > 1e-2
    assert np.all(rec.closing_error[~closed] == 0)


def test_triangle_mesh_diagram():
    g = rectangular_grid(5, 5, 5.0, 5.0)
    tri = g.triangulated()
    he = polygon_halfedges(tri, g.n_vertices)
    # w symmetric under the half-turn about every vertex balances the flat regular plan
    w = np.where(np.abs(np.diff(g.vertices[he.edges][:, :, 0], axis=1)[:, 0]) > 0, 2.0, 1.0)
    rec = reciprocal_diagram(g.vertices, tri, w)
    assert rec.vertices.shape[0] == tri.shape[0]
    assert rec.max_closing_error < 1e-12


def test_reciprocal_of_a_pq_mesh_in_equilibrium_without_loads_is_an_anet():
    # the hyperbolic paraboloid z = (x² − y²)/c on a square grid has planar quads and is in
    # equilibrium without loads with constant w (Section 3.1); its reciprocal M* has planar stars
    c = 4.0
    g = rectangular_grid(8, 8, 6.0, 6.0)
    v = g.vertices.copy()
    v[:, 2] = (v[:, 0] ** 2 - v[:, 1] ** 2) / c
    supports = g.boundary_vertex_mask
    r = force_densities(v, g.edges, supports, 0.0, sign="tension")
    assert r.max_residual < 1e-8
    rec = reciprocal_diagram(v, g.faces, r.w, edges=g.edges, mode="space")
    assert rec.max_closing_error < 1e-12
    anet = anet_deviation(rec)
    assert anet.max_deviation < 1e-10 and anet.planar
    # its dual edges are parallel to the mesh edges (reciprocal-parallel meshes)
    e = g.edges[rec.primal_edge]
    dual = rec.vertices[rec.edges[:, 0]] - rec.vertices[rec.edges[:, 1]]
    cross = np.cross(dual, v[e[:, 1]] - v[e[:, 0]])
    assert np.abs(cross).max() < 1e-12
    # a net on z = xy/c is in equilibrium too, but its quads are twisted: no A-net
    v2 = g.vertices.copy()
    v2[:, 2] = v2[:, 0] * v2[:, 1] / c
    r2 = force_densities(v2, g.edges, supports, 0.0, sign="tension")
    assert r2.max_residual < 1e-8
    rec2 = reciprocal_diagram(v2, g.faces, r2.w, edges=g.edges, mode="space")
    assert rec2.max_closing_error < 1e-12
    assert anet_deviation(rec2).max_deviation > 1e-3


def test_corner_supported_net_closes_around_its_free_boundary():
    # Fig. 9: supports only at the corners; the exterior splits into four regions
    net = cable_net(6, 5, 6.0, 5.0, supports="corners", height=1.0)
    mesh = net.mesh
    rec = reciprocal_diagram(
        mesh.vertices, mesh.faces, net.w, edges=mesh.edges, supports=net.supports, mode="space"
    )
    assert rec.vertices.shape[0] == mesh.n_faces + 4
    assert rec.edges.shape[0] == mesh.edges.shape[0]
    free = np.ones(mesh.n_vertices, bool)
    free[net.supports] = False
    np.testing.assert_array_equal(rec.closed, free)
    assert rec.max_closing_error < 1e-12
    # without the supports only interior vertices close, and the free boundary is not checked
    inner = reciprocal_diagram(mesh.vertices, mesh.faces, net.w, edges=mesh.edges, mode="space")
    assert inner.closed.sum() == int((~mesh.boundary_vertex_mask).sum())
    # disturbing one boundary cable shows at its two ends
    w = net.w.copy()
    k = int(np.flatnonzero(mesh.edge_face_count == 1)[5])
    w[k] *= 1.1
    bad = reciprocal_diagram(
        mesh.vertices, mesh.faces, w, edges=mesh.edges, supports=net.supports, mode="space"
    )
    res = equilibrium_residual(mesh.vertices, mesh.edges, w, net.supports, 0.0)
    np.testing.assert_allclose(bad.closing_error, res, atol=1e-12)
    ends = set(mesh.edges[k].tolist()) - set(net.supports.tolist())
    assert set(np.flatnonzero(np.linalg.norm(bad.closing_error, axis=1) > 1e-9)) == ends


def test_edges_missing_from_the_faces_are_refused():
    g = rectangular_grid(2, 2, 2.0, 2.0)
    edges = np.vstack([g.edges, [[0, 8]]])
    with pytest.raises(InputError, match="not edges of any face"):
        reciprocal_diagram(g.vertices, g.faces, 1.0, edges=edges)
    with pytest.raises(InputError, match="mode"):
        reciprocal_diagram(g.vertices, g.faces, 1.0, mode="3d")
