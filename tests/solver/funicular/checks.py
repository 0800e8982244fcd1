"""Checks the funicular tests share: a mesh cut to its walls against the boundary targets."""

from __future__ import annotations

import numpy as np

from solver.core.equilibrium import equilibrium_residual
from solver.core.metrics import face_planarity, polyline_planarity
from solver.funicular.walls import plan_areas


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


def assert_p_pq_f_targets(res) -> None:
    """A P+PQ+F result's targets recomputed from its mesh, not read back from the report:
    equilibrium within 1e-3 of the mean load, δ_f and δ_P within 1e-3, the mean distance within
    2 % of the diagonal (the report's, from the design)."""
    mesh = res.mesh
    v = mesh.vertices
    free = np.setdiff1d(np.arange(mesh.n_vertices), res.supports)
    residual = equilibrium_residual(v, mesh.edges, res.forces, res.supports, res.loads)
    assert np.linalg.norm(residual[free], axis=1).max() <= 1e-3 * np.abs(res.loads[free]).mean()
    assert face_planarity(v, mesh.faces).max() <= 1e-3
    assert polyline_planarity(v, [pc.vertices for pc in res.planes]).max() <= 1e-3
    assert res.report["distance_mean_over_diagonal"] <= 0.02


def flat_in_plan(mesh) -> np.ndarray:
    """Which faces have no area in plan (below 1e-3 of the median), after checking that every
    other face's top view turns the plan's way (none turned over)."""
    plan = plan_areas(mesh)
    flat = np.abs(plan) <= 1e-3 * np.median(np.abs(plan))
    assert (np.sign(np.median(plan)) * plan[~flat] > 0).all()
    return flat
