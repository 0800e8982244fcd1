"""P+PQ+F on vaults that are not self-Airy: the run that stalls with the route's
closeness is made again with a tenth of it, and the better run is kept."""

from __future__ import annotations

import numpy as np

from resources.designs import funicular_designs
from solver.core.metrics import face_planarity
from solver.funicular.pipeline import FunicularOptions, pf_remesh
from solver.pq.pipeline import PlaneSpec


def test_p_pq_f_on_an_l_shaped_vault_meets_the_targets():
    """The Poisson vault of an L-shaped plan (one force density on every edge of an irregular
    triangulation) is no quadric, so no net is exactly conjugate on it and on its Airy
    surface: with the route's closeness the run stalls at δ_f 3.8e-3 (measured); relaxed, it
    meets every constraint and moves the shape a tenth of a percent of the diagonal."""
    surface, w, walls, loads = funicular_designs()["l_plan"]
    res = pf_remesh(
        surface,
        w,
        walls,
        loads=loads,
        options=FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=12), pq=True),
    )
    rep = res.report
    assert rep["converged"], rep["message"]
    assert rep["closeness_scale"] < 1.0  # the relaxed run was kept
    assert rep["equilibrium_max_over_mean_load"] <= 1e-3
    assert rep["delta_P_max"] <= 1e-3
    v = res.mesh.vertices
    assert face_planarity(v, res.mesh.faces).max() <= 1e-3  # measured here, not read back
    assert rep["distance_mean_over_diagonal"] <= 0.02
    assert (res.forces > 0).all()
    assert res.mesh.n_faces > 50
    # the curved net keeps whole quads inside the walls, and the report says how little of
    # the L they cover (measured 57 %), recomputed here from the faces' areas
    b = rep["boundary"]
    assert not b["trimmed"] and "curved" in b["reason"]
    v, f = res.mesh.vertices, res.mesh.faces
    quad_area = (
        0.5
        * np.linalg.norm(np.cross(v[f[:, 2]] - v[f[:, 0]], v[f[:, 3]] - v[f[:, 1]]), axis=1).sum()
    )
    assert abs(b["area_ratio"] - quad_area / surface.face_areas.sum()) < 1e-6
    assert b["area_ratio"] < 0.98 and any("covers" in note for note in rep["notes"])


def test_p_pq_f_on_a_self_airy_like_vault_is_not_relaxed():
    """The elliptical vault converges with the route's own closeness: nothing is relaxed."""
    surface, w, walls, loads = funicular_designs()["ellipse"]
    res = pf_remesh(
        surface,
        w,
        walls,
        loads=loads,
        options=FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=12), pq=True),
    )
    assert res.report["converged"] and res.report["closeness_scale"] == 1.0
    assert np.isfinite(res.report["distance_mean_over_diagonal"])
