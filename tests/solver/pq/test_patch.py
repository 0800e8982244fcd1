"""Four-sided patch grids (solver.pq.patch) against closed forms on a flat square."""

import numpy as np
import pytest

from solver.core.errors import InputError
from solver.core.surface import TriangleSurface
from solver.funicular.formfind import rectangular_grid
from solver.pq.patch import boundary_sides, dirichlet_field, grid_in_coordinates


@pytest.fixture
def square():
    g = rectangular_grid(8, 6, 4.0, 3.0)
    return TriangleSurface(g.vertices, g.triangulated(), name="square")


def _corners(surface):
    v = surface.vertices
    return [
        int(np.argmin(np.abs(v[:, 0] - x) + np.abs(v[:, 1] - y)))
        for x, y in ((-2, -1.5), (2, -1.5), (2, 1.5), (-2, 1.5))
    ]


def test_sides_run_between_the_corners(square):
    sides = boundary_sides(square, _corners(square))
    assert sorted(len(s) for s in sides) == [7, 7, 9, 9]
    for k, s in enumerate(sides):
        assert s[-1] == sides[(k + 1) % 4][0]
    with pytest.raises(InputError, match="four corners"):
        boundary_sides(square, _corners(square)[:3])


def test_linear_data_give_linear_fields_and_the_exact_grid(square):
    v = square.vertices
    bnd = np.unique(np.concatenate(square.boundary_loops))
    # a harmonic field with linear boundary data is that linear function
    u = dirichlet_field(square, bnd, 0.3 * v[bnd, 0] - 0.7 * v[bnd, 1])
    np.testing.assert_allclose(u, 0.3 * v[:, 0] - 0.7 * v[:, 1], atol=1e-12)
    # with the level sets told to follow y, only the boundary data on x = ±2 matter
    s = dirichlet_field(
        square,
        np.flatnonzero(np.abs(np.abs(v[:, 0]) - 2) < 1e-12),
        (v[np.abs(np.abs(v[:, 0]) - 2) < 1e-12, 0] + 2) / 4,
        directions=np.tile([0.0, 1.0, 0.0], (square.n_faces, 1)),
        weights=1e6,
    )
    np.testing.assert_allclose(s, (v[:, 0] + 2) / 4, atol=1e-9)
    t = (v[:, 1] + 1.5) / 3
    grid = grid_in_coordinates(square, s, t, np.linspace(0, 1, 5), np.linspace(0, 1, 4))
    pts = grid.points(v, square.faces)
    X, Y = np.meshgrid(np.linspace(-2, 2, 5), np.linspace(-1.5, 1.5, 4), indexing="ij")
    np.testing.assert_allclose(pts[..., 0], X, atol=1e-9)
    np.testing.assert_allclose(pts[..., 1], Y, atol=1e-9)
    assert grid.miss < 1e-9
