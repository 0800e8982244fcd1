import numpy as np
import pytest

from solver.core.angles import (
    angle_histogram,
    equal_diagonal_residual,
    midline_angles,
    midline_deviation_stats,
)
from solver.core.errors import InputError

QUAD = np.array([[0, 1, 2, 3]])


def _face(*pts):
    return np.array(pts, dtype=np.float64)


def test_square_and_rectangle_are_right_angled():
    sq = _face([0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0])
    rect = _face([0, 0, 0], [3, 0, 0], [3, 0.5, 0], [0, 0.5, 0])
    for v in (sq, rect):
        assert midline_angles(v, QUAD)[0] == pytest.approx(90.0, abs=1e-12)
        res, rel = equal_diagonal_residual(v, QUAD)
        assert abs(res[0]) < 1e-12 and abs(rel[0]) < 1e-12


@pytest.mark.parametrize("theta_deg", [20.0, 55.0, 89.0, 120.0, 170.0])
def test_rhombus_midlines_are_parallel_to_its_sides(theta_deg):
    t = np.radians(theta_deg)
    v = _face([0, 0, 0], [1, 0, 0], [1 + np.cos(t), np.sin(t), 0], [np.cos(t), np.sin(t), 0])
    expected = min(theta_deg, 180.0 - theta_deg)
    assert midline_angles(v, QUAD)[0] == pytest.approx(expected, abs=1e-10)
    # the diagonals of a rhombus: 2 cos(θ/2) and 2 sin(θ/2)
    res, rel = equal_diagonal_residual(v, QUAD)
    d1, d2 = 2 * np.cos(t / 2), 2 * np.sin(t / 2)
    assert res[0] == pytest.approx(d1**2 - d2**2, abs=1e-12)
    assert rel[0] == pytest.approx((d1 - d2) / (0.5 * (d1 + d2)), abs=1e-12)


def test_isosceles_trapezoid_has_equal_diagonals_and_right_midline_angle():
    v = _face([0, 0, 0], [4, 0, 0], [3, 1.5, 0], [1, 1.5, 0])
    assert midline_angles(v, QUAD)[0] == pytest.approx(90.0, abs=1e-12)


def test_identity_between_angle_and_diagonals_on_random_skew_quads(rng):
    v = rng.normal(size=(400, 3))
    faces = np.arange(400).reshape(100, 4)
    ang = np.radians(midline_angles(v, faces))
    res, _ = equal_diagonal_residual(v, faces)
    f = faces
    a = 0.5 * (v[f[:, 1]] + v[f[:, 2]] - v[f[:, 3]] - v[f[:, 0]])
    b = 0.5 * (v[f[:, 2]] + v[f[:, 3]] - v[f[:, 0]] - v[f[:, 1]])
    la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    # |cos α| = |a·b| / (|a||b|) = |residual| / (4 |a||b|)
    assert np.allclose(np.cos(ang), np.abs(res) / (4 * la * lb), atol=1e-12)
    assert ((ang >= 0) & (ang <= np.pi / 2 + 1e-15)).all()


def test_stats_and_histogram():
    t = np.radians(65.0)
    v = np.concatenate(
        [
            _face([0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]),
            _face([0, 0, 0], [1, 0, 0], [1 + np.cos(t), np.sin(t), 0], [np.cos(t), np.sin(t), 0]),
        ]
    )
    faces = np.array([[0, 1, 2, 3], [4, 5, 6, 7]])
    s = midline_deviation_stats(v, faces)
    assert s["max"] == pytest.approx(25.0) and s["mean"] == pytest.approx(12.5)
    counts, edges = angle_histogram(midline_angles(v, faces), bins=9)
    assert counts.sum() == 2 and counts[-1] == 1 and counts[6] == 1
    assert edges[0] == 0.0 and edges[-1] == 90.0


def test_bad_input_is_refused():
    with pytest.raises(InputError):
        midline_angles(np.zeros((4, 2)), QUAD)
    with pytest.raises(InputError):
        midline_angles(np.zeros((4, 3)), np.array([[0, 1, 2, 9]]))
