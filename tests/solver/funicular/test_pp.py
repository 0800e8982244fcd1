"""PP+F (Sec. 6.3, Table 3): a P+F mesh and its forces optimised until both families are
planar, in equilibrium, on vaults form-found on irregular, L-shaped and holed plans."""

from __future__ import annotations

import numpy as np
import pytest

from resources.designs import funicular_designs
from solver.core.equilibrium import equilibrium_residual
from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.metrics import polyline_planarity
from solver.funicular.pipeline import FunicularOptions, pf_remesh
from solver.funicular.pp import beam_constraints
from solver.pq.pipeline import PlaneSpec


def test_beams_are_the_runs_between_supports():
    """A V polyline that ends along a wall (supports 3, 4, 5 in a row) gives one beam, from
    its first support to the first support of the wall run, and none along the wall."""
    n = 6
    v = np.c_[np.arange(n, dtype=float), np.zeros(n), np.zeros(n)]
    v = np.vstack([v, v + [0, 1, 0]])
    faces = np.array([[k, n + k, n + k + 1, k + 1] for k in range(n - 1)])  # V along x
    mesh = QuadMesh(v, faces)
    supports = np.array([0, 3, 4, 5, 6, 9, 10, 11])
    beams = beam_constraints(mesh, supports)
    runs = sorted(tuple(sorted(b.vertices.tolist())) for b in beams)
    assert runs == [(0, 1, 2, 3), (6, 7, 8, 9)], runs
    assert {b.family for b in beams} == {"V"} and {b.orientation for b in beams} == {"vertical"}
    with pytest.raises(InputError, match="V planes"):
        beam_constraints(mesh, supports, "sideways")


@pytest.mark.parametrize("name", ["l_plan", "courtyard"])
def test_pp_f_on_vaults_with_walls(name):
    surface, w, walls, loads = funicular_designs()[name]
    res = pf_remesh(
        surface,
        w,
        walls,
        loads=loads,
        options=FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=12), pp=True),
    )
    rep = res.report
    pp = rep["pp"]
    assert rep["converged"], rep["message"]
    assert pp["meets_targets"]
    assert rep["equilibrium_max_over_mean_load"] <= 1e-3
    # measured again here: every constrained polyline, both families, in a vertical plane
    v = res.mesh.vertices
    for fam in ("U", "V"):
        pcs = [p for p in res.planes if p.family == fam]
        assert len(pcs) >= 5
        assert polyline_planarity(v, [p.vertices for p in pcs]).max() <= 1e-3
    assert np.abs(res.plane_normals[:, 2]).max() < 1e-9
    # equilibrium of the free vertices, recomputed from the returned forces and loads
    free = np.setdiff1d(np.arange(res.mesh.n_vertices), res.supports)
    r = equilibrium_residual(v, res.mesh.edges, res.forces, res.supports, res.loads)
    assert np.linalg.norm(r[free], axis=1).max() <= 1e-3 * np.abs(res.loads[free]).mean()
    assert (res.forces > 0).all()  # a vault: compression only
    assert pp["supports_off_walls_max_over_diagonal"] < 1e-6
    assert pp["shape_moved"]["distance_to_design_mean_over_diagonal"] <= 0.05
    assert rep["pf"]["delta_P_V_beams_max"] > 1e-3  # P+F's V lines were not planar


def test_pp_f_and_pq_are_exclusive():
    with pytest.raises(InputError, match="--pp or --pq"):
        FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=8), pp=True, pq=True)
