"""Boundary-conforming P+PQ grids on four-sided plans (solver.pq.conforming, the route in
solver.pq.conforming_route): the first and last planar polylines are the walls, every face is a
quad; a plan whose walls the families do not follow is cut instead."""

from __future__ import annotations

import numpy as np
import pytest

from resources.designs import delaunay_design, dome_height, rectangle
from solver.core.stages import drain
from solver.pq.conforming import side_family, side_pairs
from solver.pq.pipeline import (
    FamilyChosen,
    PlaneSpec,
    RationalizeOptions,
    iter_rationalize,
    rationalize,
)

TARGETS = {"area": 0.02, "boundary": 5e-3, "delta": 1e-3, "distance": 5e-3}


def _rotated(poly: np.ndarray, degrees: float) -> np.ndarray:
    a = np.radians(degrees)
    return poly @ np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]).T


@pytest.fixture(scope="module")
def rectangle_roof():
    """An irregular triangulation of a 24 m × 18 m roof (the designer-style rectangle)."""
    return delaunay_design(rectangle(-12, 12, -9, 9), name="rectangle")


def _meets_targets(report: dict) -> None:
    b = report["boundary"]
    dev = b["boundary_deviation_over_diagonal"]
    assert abs(b["area_ratio"] - 1.0) <= TARGETS["area"]
    assert max(dev["design_to_mesh"], dev["mesh_to_design"]) <= TARGETS["boundary"]
    assert report["delta_f_max"] <= TARGETS["delta"]
    assert report["delta_P_constrained_max"] <= TARGETS["delta"]
    assert report["distance_mean_over_diagonal"] <= TARGETS["distance"]


def test_a_rectangular_roof_gets_a_grid_from_wall_to_wall(rectangle_roof):
    """Automatic planes parallel to two walls: the first and last planes are those walls, the
    mesh has no polygon, its four corners are the plan's and its rim is on the walls."""
    res = rationalize(rectangle_roof, RationalizeOptions(planes=PlaneSpec(auto=12)))
    rep = res.report
    b = rep["boundary"]
    assert "conforming" in b and "conforming_tried" not in b
    assert b["polygons"] == 0 and rep["F"] == rep["quads"] == res.trimmed.mesh.n_faces
    _meets_targets(rep)
    assert b["conforming"]["rim_off_walls_max_over_diagonal"] <= 1e-3
    # the first and last planes are the walls x = ±12 (or y = ±9)
    n, o = res.optimized.plane_normals, res.optimized.plane_offsets
    walls = np.abs(o[[0, -1]] / np.abs(n[[0, -1]]).max(axis=1))
    axis = int(np.argmax(np.abs(n[0])))
    assert np.allclose(walls, [12.0, 12.0] if axis == 0 else [9.0, 9.0], atol=2e-2)
    assert np.abs(np.abs(n[:, axis]) - 1.0).max() < 1e-6
    # the mesh's corners are the plan's
    v = res.optimized.vertices
    corners = v[res.trimmed.result.corner_vertices, :2]
    assert np.allclose(np.sort(np.abs(corners), axis=0), [[12, 9]] * 4, atol=1e-6)
    assert len(res.planes) == 12


def test_automatic_planes_turn_to_the_walls_where_planes_along_them_are_as_good():
    """A dome on a rectangle with 3 mm of noise: the quality map's best direction is ~10° off
    the walls, planes along the walls meet no asymptotic direction (K > 0), so they turn."""
    design = delaunay_design(
        rectangle(-10, 10, -7, 7), height=dome_height, noise=0.003, name="rect_dome"
    )
    items = []
    res = drain(
        iter_rationalize(design, RationalizeOptions(planes=PlaneSpec(auto=12))), items.append
    )
    chosen = [i for i in items if isinstance(i, FamilyChosen)]
    assert len(chosen) == 2  # the map's choice, then the turn to the walls
    assert "turned" in chosen[-1].note
    b = res.report["boundary"]
    assert b["conforming"]["turned_from_family_deg"] > 1.0
    assert res.family is chosen[-1].family and not res.warnings
    _meets_targets(res.report)


def test_a_plan_whose_walls_the_families_do_not_follow_is_cut():
    """A trapezoid: the planes run along its parallel walls, but its slanted walls are not
    conjugate to them, so planar faces would lift the rim off them: the mesh is cut instead,
    and the report says why."""
    design = delaunay_design(
        np.array([[-12, -9], [12, -9], [8, 9], [-8, 9]], float), name="trapezoid"
    )
    res = rationalize(design, RationalizeOptions(planes=PlaneSpec(auto=12)))
    b = res.report["boundary"]
    assert "conforming" not in b and "lift" in b["conforming_tried"]
    assert b["polygons"] > 0
    _meets_targets(res.report)


def test_without_conforming_or_with_planes_off_the_walls_the_mesh_is_cut(rectangle_roof):
    cut = rationalize(
        rectangle_roof, RationalizeOptions(planes=PlaneSpec(auto=12), conforming=False)
    )
    assert "conforming" not in cut.report["boundary"]
    assert cut.report["boundary"]["trimming"].get("conforming") is None  # cut to the outline
    # the designer's planes parallel to the walls but ending 1 m inside them stay theirs
    half_turn = np.pi / 2  # planes x = const
    picks = PlaneSpec(picks=((-11.0, half_turn), (11.0, half_turn)), n_planes=12)
    mine = rationalize(rectangle_roof, RationalizeOptions(planes=picks))
    assert "conforming" not in mine.report["boundary"]
    # ... and ending on them, they make a grid from wall to wall
    walls = PlaneSpec(picks=((-12.0, half_turn), (12.0, half_turn)), n_planes=12)
    on = rationalize(rectangle_roof, RationalizeOptions(planes=walls))
    assert "conforming" in on.report["boundary"]
    assert on.report["boundary"]["conforming"]["turned_from_family_deg"] < 1e-6


def test_side_pairs_and_the_pencil_of_the_walls():
    """Sides 0 and 2 straight, the closest to the planes first; the family runs from the plane
    of side 0 to that of side 2: parallel for a rectangle, a pencil through the line where the
    two walls' planes meet for a trapezoid."""
    rect = delaunay_design(_rotated(rectangle(-12, 12, -9, 9), 20.0), name="r20")
    fam = side_family(rect, side_pairs(rect, _family_at(20.0))[0][0], 5)
    pairs = side_pairs(rect, _family_at(20.0))
    assert [round(a, 6) for _, a in pairs] == [0.0, 90.0]
    # planes along 20°: the long walls (y = ±9 before the turn) are sides 0 and 2
    assert np.allclose(np.abs(fam.normals @ _normal(110.0)), 1.0)
    assert np.allclose(np.abs(fam.offsets), [9, 4.5, 0, 4.5, 9], atol=1e-6)
    trap = delaunay_design(np.array([[-12, -9], [12, -9], [8, 9], [-8, 9]], float), name="t")
    slanted = side_family(trap, side_pairs(trap, _family_at(90.0))[0][0], 4)
    # the slanted walls' planes meet at (0, 45): every plane of the pencil goes through it
    apex = np.array([0.0, 45.0, 0.0])
    assert np.allclose(slanted.normals @ apex, slanted.offsets, atol=1e-6)
    # a plan with six corners (an L) has no pairs
    from resources.designs import L_PLAN

    assert side_pairs(delaunay_design(L_PLAN, name="l"), _family_at(0.0)) == []


def _normal(theta_deg: float) -> np.ndarray:
    t = np.radians(theta_deg)
    return np.array([np.cos(t), np.sin(t), 0.0])


def _family_at(theta_deg: float):
    """Two vertical planes whose normal is at θ + 90°: planes along the direction θ."""
    from solver.core.planes import PlaneFamily

    n = _normal(theta_deg + 90.0)
    return PlaneFamily(np.array([n, n]), np.array([-1.0, 1.0]), vertical=True)
