"""P+F meshes cut to the walls: a design supported along its whole boundary, on curved,
L-shaped and holed plans (resources/designs.py), gets a mesh that reaches its walls, every
vertex on them a support, its planar polylines from wall to wall."""

import numpy as np
import pytest

from resources.designs import funicular_designs
from solver.core.curves import SegmentSet
from solver.core.equilibrium import equilibrium_residual
from solver.core.metrics import face_planarity, polyline_planarity
from solver.funicular.pipeline import FunicularOptions, pf_remesh
from solver.pq.outline import design_outline
from solver.pq.pipeline import PlaneSpec
from tests.solver.funicular.checks import assert_on_the_walls

DESIGNS = funicular_designs()


def _run(name, **kw):
    design, w, walls, loads = DESIGNS[name]
    opts = FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=12), **kw)
    return design, pf_remesh(design, w, walls, loads=loads, options=opts)


def _balanced(res, tol):
    """The residual at the free vertices, recomputed, within ``tol`` of the mean load."""
    mesh = res.mesh
    res_v = equilibrium_residual(mesh.vertices, mesh.edges, res.forces, res.supports, res.loads)
    free = np.setdiff1d(np.arange(mesh.n_vertices), res.supports)
    assert np.linalg.norm(res_v[free], axis=1).max() <= tol * np.abs(res.loads[free]).mean()


def _rim_on_the_walls(design, res):
    """Every rim vertex a support on the design's outline in plan (to 1e-6 of the diagonal);
    returns the rim."""
    mesh = res.mesh
    rim = np.flatnonzero(mesh.boundary_vertex_mask)
    assert np.isin(rim, res.supports).all()
    outline = design_outline(design, edge_length=design.bbox_diagonal / 30)
    a, bb, _, _ = outline.segments
    d, _, _, _ = SegmentSet(a, bb, max_length=outline.diagonal / 500).closest(mesh.vertices[rim])
    assert d.max() <= 1e-6 * design.bbox_diagonal
    return rim


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_a_vault_on_its_walls_is_cut_to_them_and_balanced(name):
    design, res = _run(name)
    rep, mesh = res.report, res.mesh
    b = rep["boundary"]
    assert b["trimmed"] and mesh.n_polygons > 0
    # the targets of the boundary-true issue: area within 2 %, boundaries within 0.5 % of the
    # diagonal both ways, polyline ends on the walls, equilibrium within 1e-3 of the mean load
    assert_on_the_walls(b)
    assert b["polyline_end_distance_max_over_diagonal"] <= 5e-3
    assert rep["equilibrium_max_over_mean_load"] <= 1e-3
    assert rep["delta_P_max"] <= 1e-3
    # recomputed here: the residual at the free vertices, and every rim vertex a support on
    # the design's outline in plan
    _balanced(res, 1e-3)
    rim = _rim_on_the_walls(design, res)
    # (the walls stand at z = 0: that is a distance in space too)
    assert np.abs(mesh.vertices[rim, 2]).max() <= 1e-6 * design.bbox_diagonal
    # compression only, as the design
    assert (res.forces > 0).all()


def test_p_f_of_the_courtyard_vault_handed_over_takes_one_family_of_planes():
    """P+F of the courtyard vault as a user hands it over (no forces, the plan load): no
    single family of vertical planes keeps away from the Airy surface's asymptotic directions,
    and its P+PQ remeshing went to sectors around a singular vertex — which found no centre,
    so the command failed, and with a centre in the courtyard a KeyError.  The route takes the
    best single family instead, says where it nears an asymptotic direction, and the mesh is
    cut to the walls and balanced (δ_P 3.5e-3 there, measured: the target is missed, and the
    report says so)."""
    design, _, walls, _ = DESIGNS["courtyard"]
    opts = FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=12), plan_load=True)
    res = pf_remesh(design, None, walls, options=opts)
    rep = res.report
    airy = rep["airy_remesh"]
    assert airy["family"] is not None
    assert any(w["kind"] == "asymptotic" for w in airy["warnings"])
    assert rep["boundary"]["trimmed"] and abs(rep["boundary"]["area_ratio"] - 1.0) <= 0.02
    _balanced(res, 1e-6)
    _rim_on_the_walls(design, res)


def test_no_trim_keeps_whole_quads_inside_the_walls():
    _, res = _run("ellipse", trim=False)
    assert res.mesh.n_polygons == 0 and not res.report["boundary"]["trimmed"]


def test_p_pq_f_on_the_ellipse_vault_is_cut_to_its_walls():
    """P+PQ+F on the irregular triangulation of an elliptical vault: cut to the walls, its rim
    on them, its wall panels triangles, every target met and (measured) converged to 1e-6."""
    design, res = _run("ellipse", pq=True)
    rep, mesh = res.report, res.mesh
    b = rep["boundary"]
    assert b["trimmed"] and b["wall_struts"] > 0 and b["wall_polylines"] >= 0
    assert mesh.n_polygons > 0 and all(len(p) == 3 for p in mesh.polygons)
    assert_on_the_walls(b)
    assert b["polyline_end_distance_max_over_diagonal"] <= 5e-3
    assert rep["converged"], rep["message"]
    _balanced(res, 1e-6)
    assert face_planarity(mesh.vertices, mesh.faces).max() <= 1e-6
    assert polyline_planarity(mesh.vertices, [pc.vertices for pc in res.planes]).max() <= 1e-6
    _rim_on_the_walls(design, res)
    assert (res.forces > 0).all() and rep["distance_mean_over_diagonal"] <= 0.005
