"""The (d, θ) quality map of vertical planes (paper Section 2.2.1), against closed forms."""

import numpy as np
import pytest

from solver.core.errors import InputError
from solver.core.planes import vertical_normal
from solver.pq.conjugate import conjugate_angle, conjugate_directions
from solver.pq.curvature import SurfaceCurvature
from solver.pq.quality import alpha_for_planes, conjugate_angle_closed_form, face_alpha, quality_map
from tests.solver.surfaces import dome, height_field, saddle


def test_closed_form_angle_agrees_with_conjugate_module(rng):
    m = 200
    normals = rng.normal(size=(m, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    s = rng.normal(size=(m, 3, 3))
    s = s + np.swapaxes(s, 1, 2)
    curv = SurfaceCurvature.from_second_form(np.zeros((m, 3)), normals, s)
    t1 = np.cross(rng.normal(size=(m, 3)), curv.normals)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    expected = conjugate_angle(t1, conjugate_directions(curv.second_form, curv.normals, t1))
    got = conjugate_angle_closed_form(t1, curv.normals, curv.second_form)
    np.testing.assert_allclose(got, expected, atol=1e-10)
    # the plane-normal form: t1 = n × N for a plane normal n
    plane_normals = rng.normal(size=(m, 3))
    t1p = np.cross(plane_normals, curv.normals)
    t1p /= np.linalg.norm(t1p, axis=1, keepdims=True)
    expected = conjugate_angle(t1p, conjugate_directions(curv.second_form, curv.normals, t1p))
    np.testing.assert_allclose(face_alpha(curv, plane_normals, pairwise=True), expected, atol=1e-10)
    table = face_alpha(curv, plane_normals[:5])
    np.testing.assert_allclose(
        table[np.arange(5), np.arange(5)], face_alpha(curv, plane_normals, pairwise=True)[:5]
    )


def test_flat_faces_put_no_constraint():
    surface = height_field(lambda x, y: 0.0 * x, n=5)
    m = surface.n_faces
    curv = SurfaceCurvature.from_second_form(
        surface.barycenters, np.tile([0.0, 0.0, 1.0], (m, 1)), np.zeros((m, 3, 3))
    )
    qmap = quality_map(surface, curv, n_d=20, n_theta=12)
    assert np.allclose(qmap.values[~qmap.miss], 0.5 * np.pi)
    # the same convention as solver.pq.conjugate: t2 orthogonal to t1 where S t1 = 0
    t1 = np.tile([1.0, 0.0, 0.0], (m, 1))
    t2 = conjugate_directions(curv.second_form, curv.normals, t1)
    np.testing.assert_allclose(conjugate_angle(t1, t2), 0.5 * np.pi)
    np.testing.assert_allclose(
        conjugate_angle_closed_form(t1, curv.normals, curv.second_form, reference=1.0), 0.5 * np.pi
    )


def test_saddle_map_vanishes_on_asymptotic_directions_and_matches_closed_form():
    c = 2.0
    surface, curv = saddle(c=c)
    qmap = quality_map(surface, curv, n_d=80, n_theta=36)
    assert qmap.values.shape == (36, 80) and qmap.miss.shape == (36, 80)
    np.testing.assert_allclose(qmap.centroid, surface.centroid)
    assert np.all((qmap.theta >= 0) & (qmap.theta < np.pi))
    for deg in (45, 135):  # t1 ∝ (1, ±1): the asymptotic directions x ± y = const
        row = qmap.values[deg // 5]
        hit = ~qmap.miss[deg // 5]
        assert hit.sum() > 40
        assert np.all(row[hit] < 1e-9)
    # θ = 0: t1 is the x-line, its conjugate the y-line (Eq. 1 with M = 0), so on each face
    # cos α = |x_u · x_v| / (|x_u| |x_v|) with x_u = (1, 0, 2x/c), x_v = (0, 1, −2y/c)
    b = surface.barycenters
    x, y = b[:, 0], b[:, 1]
    cos_alpha = np.abs(4 * x * y / c**2) / np.sqrt((1 + 4 * x * x / c**2) * (1 + 4 * y * y / c**2))
    alpha_face = np.arccos(cos_alpha)
    ys = surface.vertices[surface.faces, 1]
    for j in range(0, 80, 7):
        level = qmap.centroid[1] + qmap.d[j]  # the plane y = level
        met = (ys.min(axis=1) <= level) & (ys.max(axis=1) >= level)
        if met.any():
            assert qmap.values[0, j] == pytest.approx(alpha_face[met].min(), abs=1e-9)
        else:
            assert qmap.miss[0, j] and np.isnan(qmap.values[0, j])
    for row in (0, 18):  # θ = 0° and 90° are large everywhere: at least the corner value
        worst = np.nanmin(qmap.values[row])
        assert worst >= alpha_face.min() - 1e-9 and worst > np.radians(55)


def test_map_equals_direct_min_over_faces_met(rng):
    surface, curv = saddle(n=13)
    qmap = quality_map(surface, curv, n_d=40, n_theta=24)
    rows = rng.integers(0, 24, size=60)
    cols = rng.integers(0, 40, size=60)
    normals = vertical_normal(qmap.theta[rows])
    offsets = qmap.d[cols] + normals @ qmap.centroid
    alpha, face = alpha_for_planes(surface, curv, normals, offsets)
    expected = qmap.values[rows, cols]
    np.testing.assert_array_equal(np.isnan(alpha), np.isnan(expected))
    ok = ~np.isnan(alpha)
    np.testing.assert_allclose(alpha[ok], expected[ok], atol=1e-12)
    # the reported face is one the plane meets and carries the minimum
    table = face_alpha(curv, normals)
    sd = surface.vertices @ normals.T - offsets  # (n, k)
    for k in np.flatnonzero(ok):
        corners = sd[surface.faces[face[k]], k]
        assert corners.min() <= 0 <= corners.max()
        assert table[k, face[k]] == pytest.approx(alpha[k])
    assert np.all(face[~ok] == -1)


def test_planes_in_any_direction_take_the_smallest_alpha_of_the_faces_they_meet(rng):
    """α only on the faces each plane meets equals the whole (plane, face) table masked to
    them: the same minimum, at the first face that carries it; NaN and -1 for a miss."""
    surface, curv = dome(n=15)
    normals = rng.normal(size=(40, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    centre = surface.vertices.mean(axis=0)
    offsets = normals @ centre + rng.uniform(-3.0, 3.0, size=40)
    offsets[:3] = normals[:3] @ centre + 1e3  # far away: misses
    alpha, face = alpha_for_planes(surface, curv, normals, offsets)
    sd = surface.vertices @ normals.T - offsets
    corners = sd[surface.faces]  # (m, 3, k)
    meets = (corners.min(axis=1) <= 0) & (corners.max(axis=1) >= 0)  # (m, k)
    table = np.where(meets.T, face_alpha(curv, normals), np.inf)
    best = np.argmin(table, axis=1)
    value = table[np.arange(40), best]
    hit = meets.any(axis=0)
    assert not hit[:3].any() and np.isnan(alpha[:3]).all() and (face[:3] == -1).all()
    finite = hit & np.isfinite(value)
    np.testing.assert_allclose(alpha[finite], value[finite], rtol=0, atol=1e-12)
    assert np.array_equal(face[finite], best[finite])
    assert np.isnan(alpha[~finite]).all()


def test_elliptic_paraboloid_stays_well_above_zero():
    a = 3.0
    surface, curv = dome(a=a)
    qmap = quality_map(surface, curv, n_d=60, n_theta=36)
    # the smallest angle between conjugate diameters of the Dupin ellipse is 2 atan(√(k_min/k_max));
    # on this paraboloid k_min/k_max = 1/W², W² = 1 + 4 r²/a², largest at the corners
    r2 = (surface.barycenters[:, :2] ** 2).sum(axis=1).max()
    bound = 2 * np.arctan(1 / np.sqrt(1 + 4 * r2 / a**2))
    hit = ~qmap.miss
    assert hit.sum() > 0.6 * hit.size
    assert np.nanmin(qmap.values) >= bound - 1e-9
    assert bound > np.radians(70)


def test_far_planes_miss():
    surface, curv = saddle(n=9)
    qmap = quality_map(surface, curv, n_d=30, n_theta=8, d_range=(-5.0, 5.0))
    far = np.abs(qmap.d) > 1.5  # farther than the half diagonal √2
    assert qmap.miss[:, far].all() and np.isnan(qmap.values[:, far]).all()
    assert not qmap.miss[:, np.abs(qmap.d) < 0.9].any()
    assert np.isnan(qmap.value_at(4.0, 0.3))
    assert np.isnan(qmap.value_at(50.0, 0.3))  # outside the d range
    alpha, face = alpha_for_planes(surface, curv, [[0.0, 0.0, 1.0]], [10.0])
    assert np.isnan(alpha[0]) and face[0] == -1


def test_value_at_interpolates_and_is_periodic():
    surface, curv = dome(n=11)
    qmap = quality_map(surface, curv, n_d=41, n_theta=18, d_range=(-1.0, 1.0))
    # exact on grid nodes
    assert qmap.value_at(qmap.d[20], qmap.theta[3]) == pytest.approx(qmap.values[3, 20])
    # bilinear inside a cell
    dd = 0.5 * (qmap.d[20] + qmap.d[21])
    tt = 0.5 * (qmap.theta[3] + qmap.theta[4])
    expected = qmap.values[3:5, 20:22].mean()
    assert qmap.value_at(dd, tt) == pytest.approx(expected)
    # (d, θ + π) is the plane (−d, θ)
    d = np.linspace(-0.8, 0.8, 9)
    theta = np.linspace(0.05, 3.0, 9)
    np.testing.assert_allclose(qmap.value_at(d, theta + np.pi), qmap.value_at(-d, theta))
    np.testing.assert_allclose(qmap.value_at(d, theta - 3 * np.pi), qmap.value_at(-d, theta))
    # across θ = π the last row blends into the first row read at −d
    last = np.pi - 0.5 * np.pi / 18
    expected = 0.5 * (qmap.values[-1, 20 + 4] + qmap.values[0, 20 - 4])
    assert qmap.value_at(qmap.d[24], last) == pytest.approx(expected)


def test_plane_of_map_point():
    surface, curv = dome(n=7)
    qmap = quality_map(surface, curv, n_d=10, n_theta=6)
    normal, offset = qmap.plane(0.3, np.radians(30))
    np.testing.assert_allclose(normal, [-np.sin(np.radians(30)), np.cos(np.radians(30)), 0.0])
    point = qmap.centroid + 0.3 * normal
    assert normal @ point == pytest.approx(offset)


def test_bad_input():
    surface, curv = saddle(n=5)
    other, _ = saddle(n=7)
    with pytest.raises(InputError, match="faces"):
        quality_map(other, curv)
    with pytest.raises(InputError, match="d_range"):
        quality_map(surface, curv, d_range=(1.0, -1.0))
    with pytest.raises(InputError, match="plane 1"):
        alpha_for_planes(surface, curv, [[1.0, 0, 0], [0, 0, 0]], [0.0, 0.0])
