"""Plane families (Sections 2.1.1, 2.2.1, 6.1): interpolation, checks and automatic choice."""

import numpy as np
import pytest

from solver.core.errors import InputError
from solver.core.planes import (
    PlaneFamily,
    family_from_planes,
    family_parallel_to_directions,
    surface_d_span,
    vertical_normal,
)
from solver.pq.curvature import height_field_curvature
from solver.pq.plane_choice import (
    auto_vertical_family,
    check_family,
    interpolate_vertical,
    spacing_for_edge_length,
)
from solver.pq.quality import face_alpha, quality_map
from tests.solver.surfaces import dome, height_field, saddle

ORIGIN = np.zeros(3)


def _line_angle(theta):
    """Distance of θ (mod π) to 0, as lines: in [0, π/2]."""
    t = np.mod(theta, np.pi)
    return np.minimum(t, np.pi - t)


def _envelope(surface, curv, family):
    return [w for w in check_family(surface, curv, family, min_alpha_deg=0) if w.kind == "envelope"]


def _same_plane(family, normal, offset, tol=1e-9):
    n = family.normals
    o = family.offsets
    plus = (np.linalg.norm(n - normal, axis=1) < tol) & (np.abs(o - offset) < tol)
    minus = (np.linalg.norm(n + normal, axis=1) < tol) & (np.abs(o + offset) < tol)
    return bool((plus | minus).any())


# ------------------------------------------------------------------ the family object
def test_d_theta_round_trip_and_signed_distances(rng):
    d = rng.uniform(-2, 2, 12)
    theta = rng.uniform(0, np.pi, 12)
    c = np.array([0.5, -1.0, 3.0])
    fam = PlaneFamily.from_d_theta(d, theta, centroid=c)
    assert fam.vertical and len(fam) == 12
    d2, t2 = fam.d_theta(c)
    np.testing.assert_allclose(d2, d, atol=1e-12)
    np.testing.assert_allclose(t2, theta, atol=1e-12)
    # the reversed normal (θ + π) maps back to (−d, θ)
    flipped = PlaneFamily(-fam.normals, -fam.offsets)
    d3, t3 = flipped.d_theta(c)
    np.testing.assert_allclose(d3, d, atol=1e-12)
    np.testing.assert_allclose(t3, theta, atol=1e-12)
    pts = rng.normal(size=(5, 3))
    sd = fam.signed_distances(pts)
    assert sd.shape == (5, 12)
    np.testing.assert_allclose(sd, (pts - c) @ vertical_normal(theta).T - d)
    with pytest.raises(InputError, match="vertical"):
        PlaneFamily([[0.0, 0.6, 0.8]], [0.0], vertical=True)
    with pytest.raises(InputError, match="vertical"):
        PlaneFamily([[0.0, 0.6, 0.8]], [0.0]).d_theta(c)


def test_fractional_index_and_normal_at():
    fam = PlaneFamily(np.tile([1.0, 0.0, 0.0], (4, 1)), [0.0, 1.0, 2.0, 3.0])
    pts = np.array([[1.5, 0, 0], [-0.5, 2, 0], [3.5, 0, 1], [2.0, 5, 5]])
    np.testing.assert_allclose(fam.fractional_index(pts), [1.5, -0.5, 3.5, 2.0])
    # a reversed family (offsets decreasing) indexes from its own first plane
    rev = PlaneFamily(np.tile([1.0, 0.0, 0.0], (4, 1)), [3.0, 2.0, 1.0, 0.0])
    np.testing.assert_allclose(rev.fractional_index(pts), [1.5, 3.5, -0.5, 1.0])
    fan = PlaneFamily.from_d_theta([0.0, 0.0], [0.0, 0.2], centroid=ORIGIN)
    np.testing.assert_allclose(fan.normal_at([0.5]), vertical_normal([0.1]))
    np.testing.assert_allclose(fan.normal_at([-3.0, 7.0]), fan.normals)


# ------------------------------------------------------------------ interpolation
def test_interpolation_passes_through_picks_in_order_and_is_smooth(rng):
    picks = np.array([[-0.8, 1.40], [0.1, 1.55], [0.9, 1.75], [-0.3, 1.50]])
    picks = picks[rng.permutation(4)]
    fam = interpolate_vertical(picks, 25, centroid=ORIGIN)
    assert len(fam) == 25 and fam.vertical
    for d, theta in picks:
        n = vertical_normal(theta)
        assert _same_plane(fam, n, d)
    d, theta = fam.d_theta(ORIGIN)
    assert np.all(np.diff(d) > 0)  # ordered along the family (increasing d here)
    assert d[0] == pytest.approx(-0.8) and d[-1] == pytest.approx(0.9)
    # smooth: θ changes gradually (no step larger than a few times the mean) and C¹-like
    dtheta = np.diff(theta)
    assert np.abs(dtheta).max() < 3 * np.abs(dtheta).mean() + 1e-12
    assert np.abs(np.diff(dtheta)).max() < 0.02
    # monotone spline: θ stays within the picks' range (no overshoot)
    assert theta.min() >= 1.40 - 1e-12 and theta.max() <= 1.75 + 1e-12


def test_interpolation_handles_theta_wrapping():
    picks = np.array([[0.3, np.radians(175.0)], [-0.2, np.radians(5.0)], [0.6, np.radians(178.0)]])
    fam = interpolate_vertical(picks, 15, centroid=ORIGIN)
    _, theta = fam.d_theta(ORIGIN)
    assert np.degrees(_line_angle(theta)).max() <= 5.0 + 1e-9  # near 0°/180°, never 90°
    for d, t in picks:
        assert _same_plane(fam, vertical_normal(t), d)
    # consistently oriented: neighbouring normals agree
    assert np.all((fam.normals[1:] * fam.normals[:-1]).sum(axis=1) > np.cos(np.radians(5.0)))


def test_one_pick_gives_parallel_planes_over_the_span():
    theta = np.radians(30.0)
    fam = interpolate_vertical([[0.13, theta]], 8, centroid=ORIGIN, d_span=(-1.0, 1.0))
    d, t = fam.d_theta(ORIGIN)
    np.testing.assert_allclose(t, theta)
    np.testing.assert_allclose(np.diff(d), 0.25)
    assert np.any(np.isclose(d, 0.13))
    assert d.min() > -1.0 and d.max() < 1.0
    with pytest.raises(InputError, match="d_span"):
        interpolate_vertical([[0.0, 0.0]], 5, centroid=ORIGIN)
    with pytest.raises(InputError, match="3 distinct"):
        interpolate_vertical([[0, 0], [1, 0], [2, 0]], 2, centroid=ORIGIN)


# ------------------------------------------------------------------ general and sun planes
def test_family_from_planes_sorts_and_orients():
    normals = [[-1.0, 0, 0], [2.0, 0, 0], [1.0, 0.01, 0]]
    offsets = [-2.0, 0.0, 1.0]  # the planes x = 2, x = 0, x ≈ 1
    fam = family_from_planes(normals, offsets)
    assert np.all(fam.normals[:, 0] < 0)  # the first plane keeps its orientation, −x
    one = 1.0 / np.linalg.norm([1, 0.01, 0])
    np.testing.assert_allclose(fam.offsets, [-2.0, -one, 0.0])  # x = 2, x ≈ 1, x = 0
    kept = family_from_planes(normals, offsets, sort=False)
    np.testing.assert_allclose(kept.offsets, [-2.0, 0.0, -one])
    flipped = family_from_planes(normals[::-1], offsets[::-1])
    assert np.all(flipped.normals[:, 0] > 0)
    np.testing.assert_allclose(flipped.offsets, [0.0, one, 2.0])


def test_planes_parallel_to_sun_directions():
    # a day: the sun from the east, over the south, to the west
    hours = np.linspace(-1.2, 1.2, 7)
    sun = np.column_stack([np.sin(hours), -np.cos(hours), 0.3 + 0.8 * np.cos(hours)])
    points = np.column_stack([np.zeros(7), np.linspace(-1, 1, 7), np.zeros(7)])
    fam = family_parallel_to_directions(sun, points)
    s = sun / np.linalg.norm(sun, axis=1, keepdims=True)
    np.testing.assert_allclose((fam.normals * s).sum(axis=1), 0.0, atol=1e-12)  # light passes
    np.testing.assert_allclose(
        fam.signed_distances(points)[np.arange(7), np.arange(7)], 0.0, atol=1e-12
    )
    # the common axis is horizontal and most nearly orthogonal to the sun directions: north–south
    axis = np.cross(fam.normals[0], fam.normals[-1])
    axis /= np.linalg.norm(axis)
    assert abs(axis[1]) > 0.999
    np.testing.assert_allclose(fam.normals @ axis, 0.0, atol=1e-12)
    assert np.all((fam.normals[1:] * fam.normals[:-1]).sum(axis=1) > 0)  # consistent
    given = family_parallel_to_directions(sun, [0, 0, 0], axis=[1.0, 0, 0])
    np.testing.assert_allclose(given.normals[:, 0], 0.0, atol=1e-12)
    with pytest.raises(InputError, match="parallel to the axis"):
        family_parallel_to_directions([[1.0, 0, 0]], [0, 0, 0], axis=[1.0, 0, 0])


def test_spacing_for_edge_length():
    surface, _ = saddle(n=11)  # [-1, 1]²
    assert spacing_for_edge_length(surface, [[0.0, 0.0]], 0.1) == 20
    fam = PlaneFamily(np.tile([0.0, 1.0, 0.0], (5, 1)), np.linspace(-0.5, 0.5, 5))
    assert spacing_for_edge_length(surface, fam, 0.1) == 11
    picks = [[-0.5, 0.0], [0.5, 0.0]]
    assert spacing_for_edge_length(surface, picks, 0.25) == 5
    assert surface_d_span(surface, 0.0) == pytest.approx((-1.0, 1.0))


# ------------------------------------------------------------------ checks
def test_envelope_warning_for_crossing_planes_only():
    surface, curv = saddle(n=15)
    crossing = PlaneFamily.from_d_theta([0.0, 0.0], [0.0, np.radians(20.0)], centroid=ORIGIN)
    warnings = _envelope(surface, curv, crossing)
    assert len(warnings) == 1 and warnings[0].plane == 0
    # the planes meet in the vertical line x = y = 0, which hits the saddle at its origin
    np.testing.assert_allclose(warnings[0].location, [0.0, 0.0, 0.0], atol=1e-9)
    far = [5.0, 5.0, 0.0]
    outside = PlaneFamily.from_d_theta([0.0, 0.0], [0.0, np.radians(20.0)], centroid=far)
    assert not _envelope(surface, curv, outside)
    parallel = PlaneFamily.from_d_theta([-0.5, 0.0, 0.5], [0.3, 0.3, 0.3], centroid=ORIGIN)
    assert not _envelope(surface, curv, parallel)
    # general planes: both contain the horizontal line (0, t, −0.1), which pierces the saddle
    # z = (x² − y²)/2 where y² = 0.2
    beta = np.radians(30.0)
    n = np.array([[np.cos(beta), 0, np.sin(beta)], [np.cos(beta), 0, -np.sin(beta)]])
    tilted = PlaneFamily(n, n @ np.array([0.0, 0.0, -0.1]))
    env = _envelope(surface, curv, tilted)
    assert len(env) == 1
    loc = env[0].location
    assert abs(loc[0]) < 1e-9 and loc[2] == pytest.approx(-0.1)
    assert abs(loc[1]) == pytest.approx(np.sqrt(0.2), abs=0.02)  # on the mesh, near the saddle
    assert "crosses the surface" in env[0].message


def test_asymptotic_and_miss_warnings():
    surface, curv = saddle(n=15)
    fam = PlaneFamily.from_d_theta([0.0, 0.2, 9.0], [np.radians(45.0), 0.0, 0.0], centroid=ORIGIN)
    warnings = check_family(surface, curv, fam, min_alpha_deg=10)
    kinds = {(w.kind, w.plane) for w in warnings}
    assert ("asymptotic", 0) in kinds and ("asymptotic", 1) not in kinds and ("miss", 2) in kinds
    w = next(w for w in warnings if w.kind == "asymptotic")
    assert abs(fam.signed_distances(w.location[None])[0, 0]) < 0.2  # near the plane it names
    assert "asymptotic" in w.message


# ------------------------------------------------------------------ automatic choice
def test_auto_on_a_saddle_picks_the_principal_directions():
    surface, curv = saddle(n=31)
    qmap = quality_map(surface, curv, n_d=80, n_theta=90)
    fam, report = auto_vertical_family(surface, curv, qmap, 9)
    assert len(fam) == 9 and fam.vertical
    deg = np.degrees(_line_angle(report.theta))
    assert min(deg, 90.0 - deg) < 3.0  # near 0° or 90°, never near 45°
    assert check_family(surface, curv, fam, min_alpha_deg=10) == []
    # the reported worst angle is the minimum of α over every face for that direction
    exact = face_alpha(curv, vertical_normal([report.theta]))[0]
    assert report.worst_alpha == pytest.approx(exact.min(), abs=1e-9)
    assert report.worst_alpha > np.radians(55)
    np.testing.assert_allclose(report.worst_location, surface.barycenters[report.worst_face])
    # the planes span the surface with equal spacing
    d, _ = fam.d_theta(qmap.centroid)
    assert np.allclose(np.diff(np.sort(d)), np.diff(np.sort(d))[0])


def test_auto_on_a_dome_is_parallel_and_fine():
    surface, curv = dome(n=21)
    qmap = quality_map(surface, curv, n_d=60, n_theta=60)
    fam, report = auto_vertical_family(surface, curv, qmap, 6)
    assert report.worst_alpha > np.radians(70) and not check_family(surface, curv, fam)


def test_auto_raises_when_no_family_is_good():
    # the monkey saddle z = x³ − 3xy²: its asymptotic directions take every direction
    # around the flat point, so every θ is tangent to them somewhere
    surface = height_field(lambda x, y: x**3 - 3 * x * y * y, n=31)
    b = surface.barycenters
    x, y = b[:, 0], b[:, 1]
    curv = height_field_curvature(
        b[:, :2], 3 * x * x - 3 * y * y, -6 * x * y, 6 * x, -6 * y, -6 * x, z=b[:, 2]
    )
    qmap = quality_map(surface, curv, n_d=60, n_theta=60)
    with pytest.raises(InputError, match="asymptotic direction"):
        auto_vertical_family(surface, curv, qmap, 10)


def test_auto_lets_theta_vary_when_the_good_direction_turns():
    # a saddle whose principal frame turns by 40° from left to right: no single direction
    # is good on both sides, a family whose θ turns with it is
    turn = np.radians(40.0)

    def f(x, y):
        beta = turn * 0.5 * (1 + np.tanh(2 * x))
        u = np.cos(beta) * x + np.sin(beta) * y
        v = -np.sin(beta) * x + np.cos(beta) * y
        return (u * u - v * v) / 2.0

    surface = height_field(f, n=41)
    b = surface.barycenters
    x, y = b[:, 0], b[:, 1]
    h = 1e-4  # central differences of the closed form, accurate to ~1e-8
    fx = (f(x + h, y) - f(x - h, y)) / (2 * h)
    fy = (f(x, y + h) - f(x, y - h)) / (2 * h)
    fxx = (f(x + h, y) - 2 * f(x, y) + f(x - h, y)) / h**2
    fyy = (f(x, y + h) - 2 * f(x, y) + f(x, y - h)) / h**2
    fxy = (f(x + h, y + h) - f(x + h, y - h) - f(x - h, y + h) + f(x - h, y - h)) / (4 * h * h)
    curv = height_field_curvature(b[:, :2], fx, fy, fxx, fxy, fyy, z=f(x, y))
    qmap = quality_map(surface, curv, n_d=100, n_theta=90)
    fam, report = auto_vertical_family(surface, curv, qmap, 12)
    assert report.varied
    assert report.worst_alpha > report.parallel_worst_alpha + np.radians(5.0)
    assert not [w for w in check_family(surface, curv, fam) if w.kind in ("envelope", "miss")]
    _, theta = fam.d_theta(qmap.centroid)
    assert np.degrees(np.ptp(np.unwrap(2 * theta) / 2)) > 10.0
    parallel, _ = auto_vertical_family(surface, curv, qmap, 12, vary=False)
    assert np.ptp(parallel.d_theta(qmap.centroid)[1]) == 0.0
