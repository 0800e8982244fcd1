"""The asymptotic net (Fig. 7(b)) against surfaces whose asymptotic curves are known."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from solver.core.errors import InputError
from solver.pq.asymptotic import asymptotic_net
from solver.pq.curvature import height_field_curvature
from tests.solver.surfaces import dome, height_field, saddle


def _on_surface(points, f, tol):
    return np.abs(points[:, 2] - f(points[:, 0], points[:, 1])).max() < tol


def test_saddle_asymptotic_curves_are_the_straight_rulings():
    c = 2.0
    surface, curv = saddle(n=41, c=c)
    spacing = 0.2
    net = asymptotic_net(surface, curv, spacing=spacing)
    assert len(net.first) >= 8 and len(net.second) >= 8
    assert not net.is_empty and len(net) == len(net.first) + len(net.second)
    h = 2.0 / 40
    f = lambda x, y: (x * x - y * y) / c  # noqa: E731
    for family, sign in ((net.first, 1.0), (net.second, -1.0)):
        for curve in family:
            assert curve.ndim == 2 and curve.shape[1] == 3 and curve.shape[0] >= 3
            # on z = (x² − y²)/c the asymptotic curves are the lines x ∓ y = const
            seg = np.diff(curve[:, :2], axis=0)
            seg /= np.linalg.norm(seg, axis=1, keepdims=True)
            along = np.abs(seg @ np.array([1.0, sign]) / np.sqrt(2.0))
            assert along.min() > np.cos(np.radians(3.0))
            across = curve[:, 0] - sign * curve[:, 1]
            assert np.ptp(across) < 0.05 * spacing  # straight
            # on the mesh: within the interpolation error of the piecewise linear surface
            assert _on_surface(curve, f, 2 * h * h / c)


def test_saddle_net_is_evenly_spaced_and_covers_the_surface():
    surface, curv = saddle(n=41)
    spacing = 0.2
    net = asymptotic_net(surface, curv, spacing=spacing)
    centres = surface.barycenters
    for family in net.families:
        # curves of one family keep at least about half the spacing apart (the stopping rule)
        for i, a in enumerate(family):
            tree = cKDTree(a)
            for b in family[i + 1 :]:
                d, _ = tree.query(b)
                assert d.min() > 0.45 * spacing
        # and every hyperbolic point is near a curve of the family (evenly spaced seeding)
        d, _ = cKDTree(np.concatenate(family)).query(centres)
        assert d.max() < 1.5 * spacing


def test_dome_has_no_asymptotic_net():
    surface, curv = dome(n=15)
    net = asymptotic_net(surface, curv)
    assert net.is_empty and net.first == () and net.second == ()


def test_curves_stay_in_the_negatively_curved_region_and_follow_zero_normal_curvature():
    # z = x² + x y²: K ∝ 4x − 4y² < 0 where x < y², a mixed surface
    f = lambda x, y: x * x + x * y * y  # noqa: E731
    surface = height_field(f, n=41)
    b = surface.barycenters
    x, y = b[:, 0], b[:, 1]
    curv = height_field_curvature(
        b[:, :2], 2 * x + y * y, 2 * x * y, 2 + 0 * x, 2 * y, 2 * x, z=b[:, 2]
    )
    assert (curv.gaussian < 0).any() and (curv.gaussian > 0).any()
    net = asymptotic_net(surface, curv, spacing=0.15)
    assert len(net.first) > 3 and len(net.second) > 3
    all_points = np.concatenate(net.first + net.second)
    _, faces, _ = surface.closest_points(all_points)
    assert np.all(curv.gaussian[faces] < 0)
    # each segment follows an asymptotic direction of the face under it (of its own family)
    directions = curv.asymptotic_directions()
    for family_index, family in enumerate(net.families):
        angles = []
        for curve in family:
            t = np.diff(curve, axis=0)
            t /= np.linalg.norm(t, axis=1, keepdims=True)
            _, fm, _ = surface.closest_points(0.5 * (curve[1:] + curve[:-1]))
            cos = np.abs((directions[fm, family_index] * t).sum(axis=1))
            angles.append(np.degrees(np.arccos(np.clip(cos, 0.0, 1.0))))
        angles = np.concatenate(angles)
        assert np.median(angles) < 1.5 and np.percentile(angles, 95) < 5.0


def test_bad_options():
    surface, curv = saddle(n=7)
    with pytest.raises(InputError, match="spacing"):
        asymptotic_net(surface, curv, spacing=-1.0)
    with pytest.raises(InputError, match="step"):
        asymptotic_net(surface, curv, spacing=0.1, step=0.5)
