"""Checks the funicular tests share: a mesh cut to its walls against the boundary targets."""

from __future__ import annotations


def wall_deviation(boundary: dict) -> float:
    """The report's boundary deviation, the larger way (design to mesh, mesh to design), over
    the diagonal."""
    dev = boundary["boundary_deviation_over_diagonal"]
    return max(dev["design_to_mesh"], dev["mesh_to_design"])


def assert_on_the_walls(boundary: dict) -> None:
    """Cut to the walls and covering the design: area within 2 %, boundary within 0.5 % of
    the diagonal both ways (the targets of the boundary-true issue)."""
    assert boundary["trimmed"]
    assert abs(boundary["area_ratio"] - 1.0) <= 0.02
    assert wall_deviation(boundary) <= 5e-3
