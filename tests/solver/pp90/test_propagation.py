import numpy as np
import pytest

from solver.core.angles import equal_diagonal_residual
from solver.core.errors import InputError
from solver.pp90.propagation import PlaneFamily, plane_lines, propagate
from solver.pp90.wunderlich import wunderlich_mesh


def _sphere_net(n_phi=9, n_z=11, radius=5.0):
    """A sphere sampled on meridians (pencil about the z-axis) and parallels: every face is an
    isosceles trapezoid, so it has equal diagonals exactly."""
    phis = np.radians(np.linspace(0.0, 60.0, n_phi))
    zs = np.linspace(-3.0, 3.0, n_z)
    r = np.sqrt(radius**2 - zs**2)
    pts = np.stack(
        [
            r[None, :] * np.cos(phis)[:, None],
            r[None, :] * np.sin(phis)[:, None],
            np.broadcast_to(zs, (n_phi, n_z)),
        ],
        axis=2,
    )
    meridians = PlaneFamily.pencil([0, 0, 0], [0, 0, 1], phis + np.pi / 2, reference=[1, 0, 0])
    parallels = PlaneFamily.parallel([0, 0, 1], zs)
    return meridians, parallels, pts


def _on_lines(res, u_planes, v_planes):
    du = np.einsum("ik,ijk->ij", u_planes.normals, res.points) - u_planes.offsets[:, None]
    dv = np.einsum("jk,ijk->ij", v_planes.normals, res.points) - v_planes.offsets[None, :]
    return float(np.maximum(np.abs(du), np.abs(dv)).max())


def test_plane_families_and_their_lines():
    pen = PlaneFamily.pencil([1, 2, 0], [0, 0, 2], [0.0, 0.5, 1.0])
    assert np.allclose(np.linalg.norm(pen.normals, axis=1), 1)
    assert np.abs(pen.signed_distances([[1, 2, 0], [1, 2, 7]])).max() < 1e-14  # the axis
    par = PlaneFamily.parallel([0, 0, 2], [0.0, 1.0])
    p, d, s = plane_lines(pen, par)
    assert p.shape == (3, 2, 3) and np.allclose(s, 1)
    # every base point lies on both planes; directions are along both planes
    assert np.abs(np.einsum("ik,ijk->ij", pen.normals, p) - pen.offsets[:, None]).max() < 1e-14
    assert np.abs(p[..., 2] - par.offsets[None, :]).max() < 1e-14
    assert (
        np.abs(np.einsum("ik,ijk->ij", pen.normals, d)).max() < 1e-14
        and np.abs(d[..., 2]).max() < 1e-14
    )
    fam = PlaneFamily.from_json(
        {"planes": [{"normal": [0, 0, 1], "point": [0, 0, 3]}, {"normal": [1, 0, 0], "offset": 2}]}
    )
    assert np.allclose(fam.offsets, [3, 2])
    again = PlaneFamily.from_json(pen.to_json())
    assert np.allclose(again.normals, pen.normals) and np.allclose(again.offsets, pen.offsets)
    pj = PlaneFamily.from_json(
        {"pencil": {"point": [1, 2, 0], "direction": [0, 0, 1], "angles_deg": [0, 30]}}
    )
    assert np.degrees(np.arccos(abs(pj.normals[0] @ pj.normals[1]))) == pytest.approx(30)
    with pytest.raises(InputError):
        PlaneFamily.from_json({"planes": [{"normal": [0, 0, 0], "offset": 1}]})


def test_reproduces_an_exact_pp90_net_when_the_other_boundary_is_given():
    meridians, parallels, pts = _sphere_net()
    res = propagate(meridians, parallels, pts[0], first_v=pts[1:, 0], optimize_first=False)
    assert res.ok and res.mesh is not None
    assert np.abs(res.points - pts).max() < 1e-10
    _, rel = equal_diagonal_residual(res.mesh.vertices, res.mesh.faces)
    assert np.abs(rel).max() < 1e-10
    assert _on_lines(res, meridians, parallels) < 1e-12
    # mesh layout: family U are the polylines in the planes U_i
    fu, _ = res.mesh.families
    for pl in fu.polylines:
        x = res.mesh.vertices[pl.vertices]
        assert np.abs(x @ meridians.normals[pl.index] - meridians.offsets[pl.index]).max() < 1e-12


@pytest.mark.parametrize("swap", [False, True])
def test_fairness_reoptimisation_keeps_equal_diagonals_and_lines(swap):
    meridians, parallels, pts = _sphere_net()
    if swap:  # boundary on a parallel circle, rows on the parallels
        u, v, boundary = parallels, meridians, pts[:, 0]
    else:
        u, v, boundary = meridians, parallels, pts[0]
    res = propagate(u, v, boundary)
    assert res.ok
    _, rel = equal_diagonal_residual(res.mesh.vertices, res.mesh.faces)
    assert np.abs(rel).max() < 1e-10
    assert res.stats["max_relative_diagonal_residual"] < 1e-10
    assert _on_lines(res, u, v) < 1e-12
    assert np.allclose(res.points[0], boundary, atol=1e-12)
    if swap:
        # planes of a surface of revolution: the fair solution keeps the rotational symmetry
        radii = np.linalg.norm(res.points[..., :2], axis=2)
        assert np.ptp(radii, axis=1).max() < 1e-9


def test_propagation_on_the_planes_of_a_wunderlich_surface():
    """The planes of a sampled Wunderlich surface (horizontal rows, parabola planes across)
    with its base curve and its first steepest-descent line: the propagated net is exactly
    equal-diagonal, lies on the lines, and stays close to the (nearly orthogonal) sample."""
    pts = np.array([[-10.0, 0.0], [-5.0, 4.0], [0.0, 5.0], [5.0, 3.5], [10.0, 0.0]])
    w = wunderlich_mesh(pts, (0.0, -6.0), -0.3, 1.0, 12, 25, u_max=1.5)
    res = propagate(w.v_planes, w.u_planes, w.grid[0], first_v=w.grid[1:, 0], optimize_first=False)
    assert res.ok
    _, rel = equal_diagonal_residual(res.mesh.vertices, res.mesh.faces)
    assert np.abs(rel).max() < 1e-10
    assert _on_lines(res, w.v_planes, w.u_planes) < 1e-12
    extent = np.ptp(w.grid.reshape(-1, 3), axis=0).max()
    assert np.abs(res.points - w.grid).max() < 0.01 * extent
    # the free version differs (it re-optimises the first column) but keeps the constraints
    free = propagate(w.v_planes, w.u_planes, w.grid[0])
    assert free.ok and free.stats["max_relative_diagonal_residual"] < 1e-10


def _tilted_config(tilt):
    """Rows z = 0, 1, 2 and a fourth row in the plane z = 3 + tilt·x; columns x = 0 … 5.  With
    the straight boundary y = 0 all rows are y = 0 until the tilted one, where the line
    x = 1, z = 3 + tilt lies sqrt(1 + (1 + tilt)²) from v[2,0] but the diagonal is sqrt(2)."""
    u = PlaneFamily(
        np.array([[0, 0, 1], [0, 0, 1], [0, 0, 1], [-tilt, 0, 1]], float),
        np.array([0.0, 1.0, 2.0, 3.0]),
    )
    v = PlaneFamily.parallel([1, 0, 0], np.arange(6.0))
    boundary = np.stack([np.arange(6.0), np.zeros(6), np.zeros(6)], 1)
    first = np.array([[0, 0, 1.0], [0, 0, 2.0], [0, 0, 3.0]])
    return u, v, boundary, first


def test_reports_where_the_sphere_misses_the_line():
    u, v, boundary, first = _tilted_config(0.5)
    res = propagate(u, v, boundary, first_v=first, optimize_first=False)
    assert not res.ok and res.mesh is None
    f = res.failures[0]
    assert (f.u_index, f.v_index) == (3, 1)
    assert "misses the line" in f.reason
    assert f.value == pytest.approx(np.sqrt(1 + 1.5**2) - np.sqrt(2), rel=1e-9)
    assert res.stats["rows_completed"] == 3
    assert np.isfinite(res.points[:3]).all() and np.isnan(res.points[3]).all()
    assert (3, 1) in res.stats["projected"]
    # without a tilt the same configuration propagates (a flat PP+90° grid)
    flat = propagate(*_tilted_config(0.0)[:3], first_v=first, optimize_first=False)
    assert flat.ok and np.abs(flat.points[..., 1]).max() < 1e-12


def test_reoptimising_the_first_vertex_can_repair_a_miss():
    """Moving v[3,0] sideways along its line makes room for the equal diagonals (the rows of
    this configuration admit |y_{j+1}|² = |y_j|² − ((h_{j+1} − 2)² − (h_j − 2)²))."""
    u, v, boundary, first = _tilted_config(0.5)
    first[2, 1] = 0.5  # off the symmetric start y = 0, where every constraint gradient vanishes
    res = propagate(u, v, boundary, first_v=first)
    assert res.ok, res.failures
    assert (3, 1) in res.stats["projected"]
    _, rel = equal_diagonal_residual(res.mesh.vertices, res.mesh.faces)
    assert np.abs(rel).max() < 1e-10
    # the fair solution: y_j = sqrt(y_0² − Σ_{k<j} D_k) with D_k = (h_{k+1} − 2)² − (h_k − 2)²
    y = res.points[3, :, 1]
    h = 3 + 0.5 * np.arange(6)
    drop = np.concatenate([[0.0], np.cumsum(np.diff((h - 2) ** 2))])
    assert np.allclose(y**2, y[0] ** 2 - drop, atol=1e-9)
    assert (y > 0).all() and y[0] ** 2 >= drop[-1]


def test_parallel_planes_are_reported():
    u = PlaneFamily(np.array([[0, 0, 1], [0, 0, 1], [1, 0, 0]], float), np.array([0.0, 1.0, 0.5]))
    v = PlaneFamily.parallel([1, 0, 0], np.arange(4.0))
    boundary = np.stack([np.arange(4.0), np.zeros(4), np.zeros(4)], 1)
    res = propagate(u, v, boundary)
    assert not res.ok and (res.failures[0].u_index, res.failures[0].v_index) == (2, 0)
    assert "parallel" in res.failures[0].reason
    assert res.stats["rows_completed"] == 2


def test_bad_boundary_is_refused():
    meridians, parallels, pts = _sphere_net()
    with pytest.raises(InputError, match="away from the line"):
        propagate(meridians, parallels, pts[0] + [0.0, 0.0, 0.1])
    with pytest.raises(InputError, match="one vertex per V plane"):
        propagate(meridians, parallels, pts[0][:-1])
    with pytest.raises(InputError, match="first_v"):
        propagate(meridians, parallels, pts[0], first_v=np.zeros((2, 2)))


def test_row_problem_objective_and_constraint_jacobian(rng):
    """The row's least-squares fairness equals the weighted second differences computed
    directly, and the equal-diagonal Jacobian matches central finite differences."""
    from solver.pp90.propagation import _RowProblem

    n = 6
    prev2 = rng.normal(size=(n, 3))
    prev = prev2 + [0, 0, 1] + 0.1 * rng.normal(size=(n, 3))
    p = prev + [0, 0, 1] + 0.1 * rng.normal(size=(n, 3))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    w_row, w_off, w_col = 0.3, 1.7, 0.9
    prob = _RowProblem(
        p, d, prev, prev2, row_weight=w_row, offset_weight=w_off, column_weight=w_col
    )
    t = rng.normal(size=n)
    v = p + t[:, None] * d

    def d2(x):
        return x[:-2] - 2 * x[1:-1] + x[2:]

    direct = (
        w_row * np.sum(d2(v) ** 2)
        + w_off * np.sum(d2(v - prev) ** 2)
        + w_col * np.sum((v - 2 * prev + prev2) ** 2)
    )
    assert prob.fairness(t) == pytest.approx(direct, rel=1e-12)
    c, jac, _ = prob.constraints(t)
    d1 = v[1:] - prev[:-1]
    d2_ = v[:-1] - prev[1:]
    assert np.allclose(c, np.sum(d1**2, 1) - np.sum(d2_**2, 1))
    h = 1e-6
    fd = np.stack(
        [
            (prob.constraints(t + h * e)[0] - prob.constraints(t - h * e)[0]) / (2 * h)
            for e in np.eye(n)
        ],
        axis=1,
    )
    assert np.allclose(jac.toarray(), fd, atol=1e-8)
