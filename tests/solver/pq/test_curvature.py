"""Jet-fitting curvature against closed forms (sphere, cylinder, hyperbolic paraboloid,
monkey saddle) and the exact height-field curvature."""

import numpy as np
import pytest

from solver.core.errors import InputError
from solver.core.surface import TriangleSurface, fan_triangulate
from solver.pq.curvature import SurfaceCurvature, height_field_curvature, jet_fit_curvature


def jittered_grid(n, *, half=1.0, jitter=0.25, seed=7):
    """Parameter points of an n x n grid over [-half, half]^2, interior points jittered by
    up to ``jitter`` spacings (so no lucky symmetric cancellations), and its triangles."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.linspace(-half, half, n), np.linspace(-half, half, n), indexing="ij")
    h = 2 * half / (n - 1)
    inside = (np.abs(x) < half - 1e-9) & (np.abs(y) < half - 1e-9)
    x = x + inside * rng.uniform(-jitter, jitter, x.shape) * h
    y = y + inside * rng.uniform(-jitter, jitter, y.shape) * h
    idx = np.arange(n * n).reshape(n, n)
    quads = np.stack(
        [idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()],
        axis=1,
    )
    return x.ravel(), y.ravel(), fan_triangulate(quads)


HYPAR_C = 1.0


def hypar(x, y):
    """z = (x^2 - y^2) / c and its derivatives."""
    c = HYPAR_C
    zeros = np.zeros_like(x)
    return (x * x - y * y) / c, 2 * x / c, -2 * y / c, zeros + 2 / c, zeros, zeros - 2 / c


def monkey(x, y):
    """z = x^3 - 3 x y^2 and its derivatives."""
    return x**3 - 3 * x * y * y, 3 * x * x - 3 * y * y, -6 * x * y, 6 * x, -6 * y, -6 * x


def height_surface(f, n, **kw):
    x, y, faces = jittered_grid(n, **kw)
    z = f(x, y)[0]
    return TriangleSurface(np.column_stack([x, y, z]), faces)


def exact_at(f, points):
    _, fx, fy, fxx, fxy, fyy = f(points[:, 0], points[:, 1])
    return height_field_curvature(points, fx, fy, fxx, fxy, fyy)


def relative_error(fit: SurfaceCurvature, exact: SurfaceCurvature) -> np.ndarray:
    scale = np.abs(exact.second_form).max()
    return np.abs(fit.second_form - exact.second_form).max(axis=(1, 2)) / scale


def check_invariants(c: SurfaceCurvature):
    m = len(c)
    for a in (c.points, c.normals, c.d1, c.d2):
        assert a.shape == (m, 3) and a.dtype == np.float64
    assert c.second_form.shape == (m, 3, 3)
    np.testing.assert_allclose(c.second_form, np.swapaxes(c.second_form, 1, 2), atol=1e-12)
    scale = max(1.0, np.abs(c.second_form).max())
    np.testing.assert_allclose(
        np.einsum("mij,mj->mi", c.second_form, c.normals), 0.0, atol=1e-12 * scale
    )
    np.testing.assert_allclose(np.linalg.norm(c.normals, axis=1), 1.0)
    np.testing.assert_allclose(np.cross(c.d1, c.d2), c.normals, atol=1e-12)
    assert (c.k1 >= c.k2).all()
    np.testing.assert_allclose(c.normal_curvature(c.d1), c.k1, atol=1e-12 * scale)
    np.testing.assert_allclose(c.normal_curvature(c.d2), c.k2, atol=1e-12 * scale)
    np.testing.assert_allclose(c.gaussian, c.k1 * c.k2)
    np.testing.assert_allclose(c.mean, 0.5 * (c.k1 + c.k2))


# ------------------------------------------------------------------ exact height fields
def test_height_field_curvature_matches_classical_formulas(rng):
    # K = (fxx fyy - fxy^2) / W^4 and H = ((1 + fy^2) fxx - 2 fx fy fxy + (1 + fx^2) fyy) / (2 W^3)
    m = 200
    fx, fy, fxx, fxy, fyy = rng.normal(size=(5, m))
    pts = rng.normal(size=(m, 2))
    c = height_field_curvature(pts, fx, fy, fxx, fxy, fyy)
    w2 = 1 + fx * fx + fy * fy
    np.testing.assert_allclose(c.gaussian, (fxx * fyy - fxy**2) / w2**2, rtol=1e-10, atol=1e-12)
    h = ((1 + fy * fy) * fxx - 2 * fx * fy * fxy + (1 + fx * fx) * fyy) / (2 * w2**1.5)
    np.testing.assert_allclose(c.mean, h, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(
        c.normals, np.column_stack([-fx, -fy, np.ones(m)]) / np.sqrt(w2)[:, None]
    )
    check_invariants(c)
    assert np.isnan(c.points[:, 2]).all()
    np.testing.assert_array_equal(c.points[:, :2], pts)


def test_height_field_curvature_of_a_sphere(rng):
    radius = 3.0
    xy = rng.uniform(-1.5, 1.5, (100, 2))
    x, y = xy.T
    z = np.sqrt(radius**2 - x * x - y * y)
    fx, fy = -x / z, -y / z
    fxx = -(radius**2 - y * y) / z**3
    fyy = -(radius**2 - x * x) / z**3
    fxy = -x * y / z**3
    c = height_field_curvature(np.column_stack([x, y, z]), fx, fy, fxx, fxy, fyy)
    # the normal points up, away from the centre: the sphere bends away from it
    np.testing.assert_allclose(c.k1, -1 / radius, rtol=1e-10)
    np.testing.assert_allclose(c.k2, -1 / radius, rtol=1e-10)
    np.testing.assert_allclose(c.normals, c.points / radius, atol=1e-12)


def test_euler_formula_and_asymptotic_directions_of_exact_hypar():
    pts = np.array([[0.0, 0.0], [0.3, -0.2], [0.7, 0.5]])
    c = exact_at(hypar, pts)
    # Euler: kappa_n(cos phi d1 + sin phi d2) = k1 cos^2 phi + k2 sin^2 phi
    for phi in np.linspace(0, np.pi, 7):
        t = np.cos(phi) * c.d1 + np.sin(phi) * c.d2
        np.testing.assert_allclose(
            c.normal_curvature(t), c.k1 * np.cos(phi) ** 2 + c.k2 * np.sin(phi) ** 2, atol=1e-12
        )
    a = c.asymptotic_directions()
    assert a.shape == (3, 2, 3)
    for k in range(2):
        np.testing.assert_allclose(c.normal_curvature(a[:, k]), 0.0, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(a[:, k], axis=1), 1.0)
        np.testing.assert_allclose((a[:, k] * c.normals).sum(1), 0.0, atol=1e-12)
    # at the origin the asymptotic lines of z = (x^2 - y^2)/c are the diagonals
    diag = np.abs(a[0, :, :2]) * np.sqrt(2)
    np.testing.assert_allclose(diag, 1.0, atol=1e-12)
    assert np.cross(a[0, 0], a[0, 1])[2] != pytest.approx(0.0)


def test_asymptotic_directions_are_nan_where_not_hyperbolic():
    pts = np.zeros((2, 2))
    c = height_field_curvature(pts, [0, 0], [0, 0], [1.0, 1.0], [0, 0], [1.0, 0.0])
    assert np.isnan(c.asymptotic_directions()).all()  # K > 0 and K = 0


# ------------------------------------------------------------------ jet fitting
@pytest.mark.parametrize("degree", [2, 3])
def test_sphere_cap(degree):
    radius = 2.0
    x, y, faces = jittered_grid(31)
    surface = TriangleSurface(np.column_stack([x, y, np.sqrt(radius**2 - x * x - y * y)]), faces)
    c = jet_fit_curvature(surface, degree=degree)
    check_invariants(c)
    np.testing.assert_allclose(c.points, surface.barycenters)
    # outward (upward) normals: the sphere bends away from n, so both curvatures are -1/R
    assert np.abs(c.k1 + 1 / radius).max() < 0.01 / radius
    assert np.abs(c.k2 + 1 / radius).max() < 0.01 / radius
    normal_exact = c.points / np.linalg.norm(c.points, axis=1, keepdims=True)
    assert np.abs(c.normals - normal_exact).max() < 1e-3
    flipped = jet_fit_curvature(surface.flipped(), degree=degree)
    np.testing.assert_allclose(flipped.k1, -c.k2, atol=1e-12)
    np.testing.assert_allclose(flipped.normals, -c.normals, atol=1e-12)


def test_sphere_cap_with_a_radius_neighbourhood():
    radius = 2.0
    x, y, faces = jittered_grid(31)
    surface = TriangleSurface(np.column_stack([x, y, np.sqrt(radius**2 - x * x - y * y)]), faces)
    c = jet_fit_curvature(surface, radius=2.5 * surface.mean_edge_length, weighting="uniform")
    assert np.abs(c.k1 + 1 / radius).max() < 0.01 / radius
    assert np.abs(c.k2 + 1 / radius).max() < 0.01 / radius


@pytest.mark.parametrize("degree", [2, 3])
def test_cylinder(degree):
    radius = 2.0
    u, y, faces = jittered_grid(31)
    theta = 0.8 * u
    surface = TriangleSurface(
        np.column_stack([radius * np.sin(theta), y, radius * np.cos(theta)]), faces
    )
    c = jet_fit_curvature(surface, degree=degree)
    check_invariants(c)
    assert np.abs(c.k1).max() < 0.02 / radius
    assert np.abs(c.k2 + 1 / radius).max() < 0.01 / radius
    # d1 (zero curvature) along the rulings, d2 around the circle
    assert np.abs(c.d1[:, 1]).min() > 1 - 1e-4
    assert np.abs(c.gaussian).max() < 0.02 / radius**2


@pytest.mark.parametrize("degree, tol_max, tol_mean", [(2, 0.08, 0.02), (3, 0.025, 0.006)])
@pytest.mark.parametrize("weighting", ["gaussian", "uniform"])
def test_hyperbolic_paraboloid(degree, tol_max, tol_mean, weighting):
    surface = height_surface(hypar, 31)
    c = jet_fit_curvature(surface, degree=degree, weighting=weighting)
    check_invariants(c)
    exact = exact_at(hypar, c.points)
    err = relative_error(c, exact)
    assert err.max() < tol_max
    assert err.mean() < tol_mean
    assert (c.gaussian < 0).all()
    scale = np.abs(exact.k1).max()
    assert np.abs(c.k1 - exact.k1).max() < tol_max * scale
    assert np.abs(c.k2 - exact.k2).max() < tol_max * scale
    # principal directions agree up to sign
    assert (np.abs((c.d1 * exact.d1).sum(1)) > 0.99).all()
    # asymptotic directions of the fit have (nearly) zero exact normal curvature
    a = c.asymptotic_directions()
    for k in range(2):
        assert np.abs(exact.normal_curvature(a[:, k])).max() < 1.5 * tol_max * scale


def test_monkey_saddle_and_the_order_of_the_jet():
    errors = {}
    for n in (21, 41):
        surface = height_surface(monkey, n)
        for degree in (2, 3):
            c = jet_fit_curvature(surface, degree=degree)
            exact = exact_at(monkey, c.points)
            errors[n, degree] = relative_error(c, exact)
            assert (c.gaussian < 1e-9).all() or degree == 2
    assert errors[41, 3].max() < 0.1
    assert errors[41, 3].mean() < 0.01
    assert errors[41, 2].mean() < 0.03
    # degree 3 converges faster: error O(h^2) against O(h) for degree 2 (Cazals-Pouget)
    assert errors[41, 3].mean() < 0.5 * errors[41, 2].mean()
    assert errors[21, 3].mean() / errors[41, 3].mean() > 3.0
    assert errors[21, 2].mean() / errors[41, 2].mean() > 1.7


def test_monkey_saddle_is_hyperbolic_away_from_the_flat_point():
    surface = height_surface(monkey, 31)
    c = jet_fit_curvature(surface, degree=3)
    r = np.linalg.norm(c.points[:, :2], axis=1)
    assert (c.gaussian[r > 0.3] < 0).all()
    # K = -36 (x^2 + y^2) / W^4 vanishes at the flat point in the middle
    exact = exact_at(monkey, c.points)
    centre = np.argmin(r)
    assert abs(c.gaussian[centre]) < 0.1 * np.abs(exact.gaussian).max()


def test_small_surface_still_gives_finite_curvature():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.1]])
    s = TriangleSurface(v, [[0, 1, 2], [1, 3, 2]])
    c = jet_fit_curvature(s, degree=3)
    assert np.isfinite(c.second_form).all() and np.isfinite(c.normals).all()


def test_bad_options_are_refused():
    surface = height_surface(hypar, 5)
    with pytest.raises(InputError, match="degree"):
        jet_fit_curvature(surface, degree=4)
    with pytest.raises(InputError, match="radius"):
        jet_fit_curvature(surface, radius=-1.0)
    with pytest.raises(InputError, match="ring"):
        jet_fit_curvature(surface, rings=0)
    with pytest.raises(InputError, match="weighting"):
        jet_fit_curvature(surface, weighting="cubic")
