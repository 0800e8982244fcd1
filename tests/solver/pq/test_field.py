"""The plane parameter and the conjugate field of a plane family (paper Section 2.2.1, Eq. 1)."""

import numpy as np
import pytest

from solver.core.errors import InputError
from solver.core.planes import PlaneFamily
from solver.pq.curvature import height_field_curvature
from solver.pq.field import (
    ConjugateField,
    conjugate_field,
    face_gradients,
    plane_parameter,
    signed_plane_distances,
)
from tests.solver.surfaces import grid_surface


# translational surface z = f(x) + g(y): its x- and y-lines are conjugate
def f(x):
    return 0.3 * np.sin(x)


def g(y):
    return 0.15 * y**2


def translational(x, y):
    return f(x) + g(y)


def translational_curvature(surface):
    b = surface.barycenters
    x, y = b[:, 0], b[:, 1]
    return height_field_curvature(
        b, 0.3 * np.cos(x), 0.3 * y, -0.3 * np.sin(x), np.zeros_like(x), np.full_like(y, 0.3)
    )


def test_plane_parameter_parallel_planes_is_piecewise_linear_in_distance():
    surface = grid_surface(translational, 21)
    xs = np.array([-1.7, -1.0, -0.2, 0.1, 0.9, 1.6])  # unequal spacing
    normals = np.tile([2.0, 0.0, 0.0], (xs.size, 1))  # planes 2 x = 2 xs_k: x = xs_k
    phi = plane_parameter(surface, normals, 2.0 * xs)
    x = surface.vertices[:, 0]
    inside = (x >= xs[0]) & (x <= xs[-1])
    np.testing.assert_allclose(
        phi[inside], np.interp(x[inside], xs, np.arange(xs.size)), atol=1e-12
    )
    # linear extrapolation with the first and last pair
    lo = x < xs[0]
    hi = x > xs[-1]
    np.testing.assert_allclose(phi[lo], (x[lo] - xs[0]) / (xs[1] - xs[0]), atol=1e-12)
    np.testing.assert_allclose(
        phi[hi], xs.size - 1 + (x[hi] - xs[-1]) / (xs[-1] - xs[-2]), atol=1e-12
    )


def test_plane_parameter_reversed_orientation_and_pencil():
    surface = grid_surface(translational, 21)
    # normals pointing against the order of the family give the same parameter
    xs = np.linspace(-1.5, 1.5, 7)
    a = plane_parameter(surface, np.tile([1.0, 0, 0], (7, 1)), xs)
    b = plane_parameter(surface, np.tile([-1.0, 0, 0], (7, 1)), -xs)
    np.testing.assert_allclose(a, b, atol=1e-12)
    # a pencil of vertical planes through the axis x = -6, y = 0: phi is integer on each plane and
    # equals k + sin(beta - theta_k) / (sin(beta - theta_k) + sin(theta_{k+1} - beta)) between
    theta = np.deg2rad(np.linspace(-20, 20, 9))
    normals = np.stack([-np.sin(theta), np.cos(theta), 0 * theta], 1)
    centre = np.array([-6.0, 0.0, 0.0])
    offsets = normals @ centre
    phi = plane_parameter(surface, normals, offsets)
    rel = surface.vertices - centre
    beta = np.arctan2(rel[:, 1], rel[:, 0])
    k = np.clip(np.searchsorted(theta, beta) - 1, 0, theta.size - 2)
    inside = (beta >= theta[0]) & (beta <= theta[-1])
    sa = np.sin(beta - theta[k])
    sb = np.sin(theta[k + 1] - beta)
    np.testing.assert_allclose(phi[inside], (k + sa / (sa + sb))[inside], atol=1e-12)
    assert np.all(np.diff(phi[np.argsort(beta)]) >= -1e-12)  # monotone across the fan


def test_plane_parameter_rejects_bad_planes():
    surface = grid_surface(translational, 5)
    with pytest.raises(InputError, match="offsets"):
        plane_parameter(surface, np.eye(3), [0.0, 1.0])
    with pytest.raises(InputError, match="at least 2"):
        plane_parameter(surface, [[1.0, 0, 0]], [0.0])
    with pytest.raises(InputError, match="plane 1 has a zero normal"):
        plane_parameter(surface, [[1.0, 0, 0], [0, 0, 0]], [0.0, 1.0])
    with pytest.raises(InputError, match="non-finite"):
        plane_parameter(surface, [[1.0, 0, 0], [1.0, 0, 0]], [0.0, np.nan])
    with pytest.raises(InputError, match="coincide"):
        plane_parameter(surface, [[1.0, 0, 0], [1.0, 0, 0]], [5.0, 5.0])


def test_signed_distances_convention():
    # plane 2 z = 1 is z = 0.5; plane x = -1
    d = signed_plane_distances([[1.0, 2.0, 3.0]], [[0, 0, 2.0], [1.0, 0, 0]], [1.0, -1.0])
    np.testing.assert_allclose(d, [[2.5, 2.0]])
    # the same convention as PlaneFamily, whose arrays can be passed directly
    rng = np.random.default_rng(1)
    normals = rng.normal(size=(5, 3))
    offsets = rng.normal(size=5)
    points = rng.normal(size=(7, 3))
    family = PlaneFamily(normals, offsets)
    np.testing.assert_allclose(
        signed_plane_distances(points, normals, offsets),
        family.signed_distances(points),
        atol=1e-14,
    )
    np.testing.assert_allclose(
        signed_plane_distances(points, family.normals, family.offsets),
        family.signed_distances(points),
        atol=1e-14,
    )


def test_face_gradients_reproduce_linear_functions():
    surface = grid_surface(translational, 11)
    grads = face_gradients(surface)
    w = np.array([0.3, -1.2, 0.7])
    u = surface.vertices @ w
    g = np.einsum("fc,fcd->fd", u[surface.faces], grads)
    n = surface.face_normals
    # the tangential part of the constant gradient w on every face
    np.testing.assert_allclose(g, w - (n @ w)[:, None] * n, atol=1e-12)


def test_conjugate_field_on_translational_surface():
    surface = grid_surface(translational, 41)
    curvature = translational_curvature(surface)
    xs = np.linspace(-1.8, 1.8, 12)
    phi = plane_parameter(surface, np.tile([1.0, 0, 0], (12, 1)), xs)
    field = conjugate_field(surface, curvature, phi)
    assert isinstance(field, ConjugateField)
    n = surface.face_normals
    np.testing.assert_allclose(np.linalg.norm(field.t1, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(field.t2, axis=1), 1.0, atol=1e-12)
    # t1 is the section x = const inside the face: no x component, tangent to the face
    assert np.abs(field.t1[:, 0]).max() < 1e-12
    assert np.abs((field.t1 * n).sum(1)).max() < 1e-12
    assert np.abs((field.t2 * n).sum(1)).max() < 1e-12
    # (t1, grad phi, n) right-handed; t2 towards increasing phi
    assert np.all((np.cross(field.t1, field.phi_gradient) * n).sum(1) > 0)
    assert np.all((field.t2 * field.phi_gradient).sum(1) > 0)
    # the conjugate of the y-lines are the x-lines: t2 ~ (1, 0, f'(x)) (face-plane projected)
    x = surface.barycenters[:, 0]
    exact = np.stack([np.ones_like(x), 0 * x, 0.3 * np.cos(x)], 1)
    exact -= (exact * n).sum(1, keepdims=True) * n
    exact /= np.linalg.norm(exact, axis=1, keepdims=True)
    angle = np.degrees(np.arccos(np.clip((exact * field.t2).sum(1), -1, 1)))
    assert angle.max() < 1.0, angle.max()
    # Eq. (1): t1^T S t2 = 0 in the curvature's tangent plane
    s = curvature.second_form
    nj = curvature.normals
    t1j = field.t1 - (field.t1 * nj).sum(1, keepdims=True) * nj
    conj = np.einsum("mi,mij,mj->m", t1j, s, field.t2) / np.linalg.norm(s, axis=(1, 2))
    assert np.abs(conj).max() < 0.02
    # alpha: the angle between the lines of t1 and t2
    cos = np.abs((field.t1 * field.t2).sum(1))
    np.testing.assert_allclose(field.alpha, np.arccos(np.clip(cos, 0, 1)), atol=1e-7)


def test_conjugate_field_checks_sizes():
    surface = grid_surface(translational, 7)
    curvature = translational_curvature(surface)
    with pytest.raises(InputError, match="phi has"):
        conjugate_field(surface, curvature, np.zeros(3))
    with pytest.raises(InputError, match="not finite"):
        conjugate_field(surface, curvature, np.full(surface.n_vertices, np.nan))
