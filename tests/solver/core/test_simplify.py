"""Simplifying a reference surface of many triangles: the result is valid, smaller, keeps the
plan's corners and stays within its measured deviation of the analytic surface; a surface the
simplification would move too far is used as given."""

from __future__ import annotations

import numpy as np

from solver.core.metrics import distance_to_reference
from solver.core.simplify import MAX_DEVIATION, simplified_reference
from tests.solver.surfaces import height_field, height_field_surface


def roof(x, y):
    return 3.0 - 0.01 * x**2 - 0.02 * y**2 + 0.3 * np.sin(0.3 * x)


def test_a_fine_smooth_roof_is_simplified_within_its_measured_deviation():
    surface = height_field(roof, n=121, half=10.0)  # 28,800 triangles on a 20 m square
    result = simplified_reference(surface, max_triangles=6000)
    out = result.surface
    assert result.simplified and out.n_faces <= 6000 and result.given_triangles == 28_800
    # the deviation reported is the distance of every given vertex to the simplified surface
    measured = distance_to_reference(surface.vertices, out.vertices, out.faces).max()
    assert np.isclose(result.deviation_max, measured)
    assert result.deviation_max <= MAX_DEVIATION * surface.bbox_diagonal
    # and the simplified vertices lie on the analytic roof to about that deviation
    x, y, z = out.vertices.T
    assert np.abs(z - roof(x, y)).max() < 10 * MAX_DEVIATION * surface.bbox_diagonal
    # the plan keeps its corners and its extent
    assert np.allclose(out.vertices[:, :2].min(0), [-10, -10], atol=1e-9)
    assert np.allclose(out.vertices[:, :2].max(0), [10, 10], atol=1e-9)
    assert np.isclose(out.area, surface.area, rtol=1e-4)
    report = result.as_dict()
    assert report["simplified"] and report["triangles"] == out.n_faces


def _distance_to_polygon(points, polygon):
    """Distance in plan from each point to the closed polygon's edges."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    ab = b - a
    t = np.clip(((points[:, None] - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    return np.linalg.norm(points[:, None] - (a + t[..., None] * ab), axis=-1).min(axis=1)


def test_a_curved_plan_keeps_its_outline():
    """The simplified rim follows the given rim in plan (not a coarser polygon inside it) and
    the area stays."""
    surface = height_field_surface(roof, half=(12.0, 8.0), n=140)  # an ellipse in plan
    result = simplified_reference(surface, max_triangles=surface.n_faces // 4)
    assert result.simplified
    (given_rim,) = surface.boundary_loops
    (rim,) = result.surface.boundary_loops
    outline = surface.vertices[given_rim, :2]
    off = _distance_to_polygon(result.surface.vertices[rim, :2], outline)
    assert off.max() <= MAX_DEVIATION * surface.bbox_diagonal
    assert np.isclose(result.surface.area, surface.area, rtol=1e-3)


def test_a_noisy_scan_that_would_move_too_far_is_used_as_given():
    rng = np.random.default_rng(3)
    surface = height_field(roof, n=121, half=10.0)
    noisy = surface.vertices.copy()
    noisy[:, 2] += rng.normal(scale=0.02, size=len(noisy))  # 2 cm of noise on a 20 m roof
    from solver.core.surface import TriangleSurface

    scan = TriangleSurface(noisy, surface.faces, name="scan")
    result = simplified_reference(scan, max_triangles=3000)
    assert not result.simplified and result.surface is scan
    assert "left the given one by" in result.reason


def test_few_triangles_or_zero_keep_the_surface():
    surface = height_field(roof, n=21, half=10.0)
    assert simplified_reference(surface).surface is surface
    assert simplified_reference(surface, max_triangles=0).surface is surface
