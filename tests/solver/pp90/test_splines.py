import json

import numpy as np
import pytest

from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.pp90.propagation import PlaneFamily, plane_lines
from solver.pp90.splines import _orthogonal_tangents, node_angles, smooth_network
from solver.pp90.wunderlich import wunderlich_mesh

ARCH = np.array([[-10.0, 0.0], [-5.0, 4.0], [0.0, 5.0], [5.0, 3.5], [10.0, 0.0]])


@pytest.fixture(scope="module")
def wunderlich():
    return wunderlich_mesh(ARCH, (0.0, -6.0), -0.3, 1.0, 10, 19)


def _skew_pp_mesh():
    """A PP mesh far from orthogonal: vertices on the lines of a pencil of planes about the
    z-axis and a family of tilted parallel planes, at a smooth height along each line."""
    u = PlaneFamily.pencil(
        [0, 0, 0], [0, 0, 1], np.radians(np.linspace(0, 50, 8)), reference=[0, 1, 0]
    )
    v = PlaneFamily.parallel([0.3, 0.0, 1.0], np.linspace(1.0, 4.0, 7))
    p, d, _ = plane_lines(u, v)
    i, j = np.meshgrid(np.arange(8), np.arange(7), indexing="ij")
    t = 6.0 + 0.4 * i + 0.2 * j + 0.05 * i * j + 0.03 * j**2 + 0.02 * i**2
    pts = p + t[..., None] * d
    return QuadMesh.from_grid(pts.transpose(1, 0, 2)), u, v


def _check_network(net, extent):
    ang = node_angles(net)
    assert ang.size == net.stats["n_nodes"] > 0
    assert np.abs(ang - 90.0).max() < 1e-6
    rng = np.random.default_rng(1)
    for c in net.curves:
        # in its plane: the sampled polyline and random evaluations
        tau = rng.uniform(c.knots[0], c.knots[-1], 25)
        for x in (c.samples, c.evaluate(tau)):
            assert np.abs(x @ c.plane_normal - c.plane_offset).max() < 1e-9 * extent
        # through the nodes, with the node tangents as derivatives
        nodes = c.knots if not c.closed else c.knots[:-1]
        assert np.allclose(c.evaluate(nodes), c.points, atol=1e-12 * extent)
        assert np.allclose(c.evaluate(nodes, 1), c.tangents, atol=1e-12)
        # C¹ at the joints: one-sided derivatives agree (and match finite differences)
        inner = c.knots[1:-1] if not c.closed else c.knots[:-1]
        eps = 1e-7 * (c.knots[-1] - c.knots[0])
        left, right = c.evaluate(inner - eps, 1), c.evaluate(inner + eps, 1)
        assert np.abs(left - right).max() < 1e-4
        fd = (c.evaluate(inner + eps) - c.evaluate(inner - eps)) / (2 * eps)
        assert np.abs(fd - c.evaluate(inner, 1)).max() < 1e-5
        assert np.allclose(np.linalg.norm(c.tangents, axis=1), 1.0)


def test_network_on_a_wunderlich_mesh(wunderlich):
    w = wunderlich
    net = smooth_network(w.mesh, w.u_planes, w.v_planes)
    extent = np.ptp(w.mesh.vertices, axis=0).max()
    assert net.stats["n_nodes"] == w.mesh.n_vertices and net.stats["n_other_nodes"] == 0
    assert len(net.curves) == w.grid.shape[0] + w.grid.shape[1]
    _check_network(net, extent)
    # the sampled surface is nearly orthogonal, so the tangents turn only a little
    assert 0 < net.stats["max_tangent_rotation_deg"] < 1.0
    assert net.stats["max_node_shift"] < 1e-12 * extent
    # tangent directions follow the polylines' own direction of travel
    for c in net.curves:
        chords = np.diff(c.points, axis=0)
        assert (np.einsum("ij,ij->i", chords, c.tangents[:-1]) > 0).all()


def test_network_on_a_closed_wunderlich_mesh_matches_planes_without_grid_indices():
    th = np.linspace(0, 2 * np.pi, 9)[:-1]
    pts = np.stack([8 * np.cos(th), 5 * np.sin(th)], 1)
    w = wunderlich_mesh(pts, (15.0, 0.0), 1.0, 0.0, 6, 30, closed=True, side=-1)
    assert w.mesh.grid_ij is None
    net = smooth_network(w.mesh, w.u_planes, w.v_planes)
    extent = np.ptp(w.mesh.vertices, axis=0).max()
    assert net.stats["max_plane_distance"] < 1e-12 * extent
    assert sum(c.closed for c in net.curves) == 6
    _check_network(net, extent)


def test_far_from_orthogonal_pp_mesh_gets_exact_right_angles_with_minimal_turning():
    mesh, u, v = _skew_pp_mesh()
    net = smooth_network(mesh, u, v)
    extent = np.ptp(mesh.vertices, axis=0).max()
    _check_network(net, extent)
    assert net.stats["max_tangent_rotation_deg"] > 5.0  # really had to turn
    # fitted planes give the same network (the mesh is exactly PP)
    fitted = smooth_network(mesh)
    assert fitted.stats["fitted_planes"]
    assert np.abs(node_angles(fitted) - 90).max() < 1e-6
    assert np.allclose(fitted.node_u_tangents, net.node_u_tangents, atol=1e-8)


def test_node_problem_is_the_smallest_rotation(rng):
    """Brute force over α (β from its closed form) for min α² + β² subject to t_U · t_V = 0."""
    q = 6
    n_u = rng.normal(size=(q, 3))
    n_u /= np.linalg.norm(n_u, axis=1, keepdims=True)
    n_v = rng.normal(size=(q, 3))
    n_v /= np.linalg.norm(n_v, axis=1, keepdims=True)
    line = np.cross(n_u, n_v)
    line /= np.linalg.norm(line, axis=1, keepdims=True)
    a_u = np.cross(n_u, line)  # in U, orthogonal to the line: then rotate a bit toward it
    a_u = np.cos(0.2) * a_u + np.sin(0.2) * line
    a_v = np.cross(n_v, line)
    a_v = np.cos(-0.1) * a_v + np.sin(-0.1) * line
    tu, tv = _orthogonal_tangents(a_u, n_u, a_v, n_v)
    assert np.abs(np.einsum("ij,ij->i", tu, tv)).max() < 1e-14
    assert np.abs(np.einsum("ij,ij->i", tu, n_u)).max() < 1e-14
    assert np.abs(np.einsum("ij,ij->i", tv, n_v)).max() < 1e-14
    cost = (
        np.arccos(np.clip(np.einsum("ij,ij->i", tu, a_u), -1, 1)) ** 2
        + np.arccos(np.clip(np.einsum("ij,ij->i", tv, a_v), -1, 1)) ** 2
    )
    e_u, e_v = np.cross(n_u, a_u), np.cross(n_v, a_v)
    alphas = np.linspace(-np.pi / 2, np.pi / 2, 20001)
    for k in range(q):
        t = np.cos(alphas)[:, None] * a_u[k] + np.sin(alphas)[:, None] * e_u[k]
        beta = np.arctan2(-(t @ a_v[k]), t @ e_v[k])
        beta = beta - np.pi * np.round(beta / np.pi)
        best = float(np.min(alphas**2 + beta**2))
        assert cost[k] <= best + 1e-6


def test_json_export(wunderlich):
    w = wunderlich
    data = smooth_network(w.mesh, w.u_planes, w.v_planes, samples_per_segment=4).to_json()
    text = json.dumps(data)
    back = json.loads(text)
    assert back["format"] == "planarlines-splines"
    c = back["curves"][0]
    assert {"family", "index", "closed", "plane", "knots", "points", "tangents", "samples"} <= set(
        c
    )
    assert len(c["samples"]) == 4 * (len(c["points"]) - 1) + 1
    assert np.abs(np.asarray(back["nodes"]["angles_deg"]) - 90).max() < 1e-6


def test_bad_input():
    with pytest.raises(InputError):
        smooth_network("not a mesh")
    mesh, u, v = _skew_pp_mesh()
    with pytest.raises(InputError):
        smooth_network(mesh, u, v, samples_per_segment=0)
