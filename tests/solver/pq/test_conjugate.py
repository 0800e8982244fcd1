"""Conjugate directions (Eq. 1) on translational surfaces, asymptotic and flat cases."""

import numpy as np
import pytest

from solver.core.errors import InputError
from solver.core.surface import TriangleSurface, fan_triangulate
from solver.pq.conjugate import conjugate_angle, conjugate_directions
from solver.pq.curvature import height_field_curvature, jet_fit_curvature


def translational(x, y):
    """z = f(x) + g(y) with f = 0.4 sin(x) + 0.15 x^2, g = -0.25 y^2 + 0.05 y^3 (+ derivatives)."""
    f = 0.4 * np.sin(x) + 0.15 * x * x
    fx = 0.4 * np.cos(x) + 0.3 * x
    fxx = -0.4 * np.sin(x) + 0.3
    g = -0.25 * y * y + 0.05 * y**3
    gy = -0.5 * y + 0.15 * y * y
    gyy = -0.5 + 0.3 * y
    return f + g, fx, gy, fxx, np.zeros_like(x), gyy


def unit(a):
    return a / np.linalg.norm(a, axis=1, keepdims=True)


def bilinear(s, a, b):
    return np.einsum("mi,mij,mj->m", a, s, b)


def test_translational_parameter_lines_are_conjugate_exact(rng):
    xy = rng.uniform(-2, 2, (500, 2))
    z, fx, gy, fxx, fxy, gyy = translational(*xy.T)
    c = height_field_curvature(np.column_stack([xy, z]), fx, gy, fxx, fxy, gyy)
    # x(u, v) = (u, v, f(u) + g(v)): x_uv = 0, so x_u and x_v are conjugate (Section 2.1.2)
    xu = np.column_stack([np.ones(500), np.zeros(500), fx])
    xv = np.column_stack([np.zeros(500), np.ones(500), gy])
    t2 = conjugate_directions(c.second_form, c.normals, xu)
    np.testing.assert_allclose(np.linalg.norm(t2, axis=1), 1.0)
    np.testing.assert_allclose((t2 * c.normals).sum(1), 0.0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(np.cross(t2, unit(xv)), axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(bilinear(c.second_form, xu, t2), 0.0, atol=1e-12)
    alpha = conjugate_angle(xu, t2)
    cos_uv = np.abs((unit(xu) * unit(xv)).sum(1))
    np.testing.assert_allclose(alpha, np.arccos(cos_uv), atol=1e-12)
    # right-handed with the normal
    assert ((np.cross(xu, t2) * c.normals).sum(1) > 0).all()
    # conjugacy is symmetric: the conjugate of x_v is x_u
    t1_back = conjugate_directions(c.second_form, c.normals, xv)
    np.testing.assert_allclose(np.linalg.norm(np.cross(t1_back, unit(xu)), axis=1), 0.0, atol=1e-12)


def test_translational_surface_with_jet_fitted_curvature():
    n = 41
    x, y = np.meshgrid(np.linspace(-2, 2, n), np.linspace(-2, 2, n), indexing="ij")
    z = translational(x, y)[0]
    idx = np.arange(n * n).reshape(n, n)
    quads = np.stack(
        [idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()],
        axis=1,
    )
    surface = TriangleSurface(
        np.column_stack([x.ravel(), y.ravel(), z.ravel()]), fan_triangulate(quads)
    )
    c = jet_fit_curvature(surface, degree=3)
    p = c.points
    _, fx, gy, _, _, _ = translational(p[:, 0], p[:, 1])
    m = len(c)
    xu = np.column_stack([np.ones(m), np.zeros(m), fx])
    xv = np.column_stack([np.zeros(m), np.ones(m), gy])
    t2 = conjugate_directions(c.second_form, c.normals, xu)
    alpha = conjugate_angle(xu, t2)
    alpha_exact = np.arccos(np.abs((unit(xu) * unit(xv)).sum(1)))
    # where x_u has (nearly) zero normal curvature with zero twist, S x_u ~ 0 and every
    # direction is nearly conjugate to it: the fitted conjugate is ill-conditioned there
    curved = np.abs(c.normal_curvature(xu)) > 0.1
    assert curved.mean() > 0.5
    error = np.degrees(np.abs(alpha - alpha_exact))
    assert np.median(error) < 0.2
    assert error[curved].max() < 1.0
    deviation = np.degrees(conjugate_angle(t2[curved], xv[curved]))
    assert np.median(deviation) < 0.2 and deviation.max() < 1.5


def test_asymptotic_directions_are_self_conjugate():
    pts = np.random.default_rng(3).uniform(-1, 1, (100, 2))
    x, y = pts.T
    c = height_field_curvature(
        pts, 2 * x, -2 * y, np.full(100, 2.0), np.zeros(100), np.full(100, -2.0)
    )
    a = c.asymptotic_directions()
    for k in range(2):
        t2 = conjugate_directions(c.second_form, c.normals, a[:, k])
        np.testing.assert_allclose(conjugate_angle(a[:, k], t2), 0.0, atol=1e-7)
    # near an asymptotic direction the conjugate angle is small (Fig. 6(c))
    near = unit(a[:, 0] + 0.05 * c.d1)
    t2 = conjugate_directions(c.second_form, c.normals, near)
    alpha = conjugate_angle(near, t2)
    assert (alpha < np.radians(10)).all() and (alpha > 0).all()


def test_principal_directions_are_conjugate_and_orthogonal():
    c = height_field_curvature(
        np.zeros((3, 2)),
        [0.1, 0.5, -1.0],
        [0.3, 0.0, 0.2],
        [1.0, -2.0, 0.5],
        [0.4, 0.1, 0.0],
        [2.0, 0.3, -0.7],
    )
    t2 = conjugate_directions(c.second_form, c.normals, c.d1)
    np.testing.assert_allclose(np.linalg.norm(np.cross(t2, c.d2), axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(conjugate_angle(c.d1, t2), np.pi / 2)


def test_flat_faces_and_rulings_get_the_orthogonal_direction():
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.6, 0.8]])
    s = np.zeros((3, 3, 3))
    # face 2: a cylinder around the x axis, radius 2; t1 along its ruling
    b = np.array([0.0, 0.8, -0.6])
    s[2] = -0.5 * np.outer(b, b)
    s[1] = np.diag([1.0, 1.0, 0.0])  # curved face for the reference scale
    t1 = np.array([[1.0, 1.0, 0.3], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    t2 = conjugate_directions(s, normals, t1)
    tangent_t1 = t1[0] - t1[0] @ normals[0] * normals[0]
    np.testing.assert_allclose(t2[0], unit(np.cross(normals[:1], tangent_t1[None]))[0], atol=1e-12)
    np.testing.assert_allclose(t2[2], [0.0, 0.8, -0.6], atol=1e-12)
    np.testing.assert_allclose(conjugate_angle(t1, t2), np.pi / 2)
    # a surface that is flat everywhere
    t2 = conjugate_directions(np.zeros((1, 3, 3)), normals[:1], t1[:1])
    np.testing.assert_allclose((t2 * t1[:1]).sum(), 0.0, atol=1e-12)


def test_conjugate_angle_is_the_angle_between_lines(rng):
    a = rng.normal(size=(50, 3))
    b = rng.normal(size=(50, 3))
    alpha = conjugate_angle(a, b)
    assert ((alpha >= 0) & (alpha <= np.pi / 2)).all()
    np.testing.assert_allclose(conjugate_angle(-3 * a, 0.2 * b), alpha)
    theta = np.linspace(0, np.pi, 13)
    lines = np.column_stack([np.cos(theta), np.sin(theta), np.zeros(13)])
    expected = np.minimum(theta, np.pi - theta)
    np.testing.assert_allclose(
        conjugate_angle(np.tile([1.0, 0, 0], (13, 1)), lines), expected, atol=1e-15
    )


def test_bad_inputs_are_refused():
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    s = np.zeros((2, 3, 3))
    with pytest.raises(InputError, match="face 1"):
        conjugate_directions(s, n, [[1.0, 0, 0], [0, 0, 2.0]])
    with pytest.raises(InputError, match="disagree"):
        conjugate_directions(s, n, [[1.0, 0, 0]])
    with pytest.raises(InputError, match="shape"):
        conjugate_directions(s, n, np.ones((2, 2)))
