"""PP+F solved as a grid of straight arches: against the closed form of a paraboloid vault,
on the vaults of the designer-style plans, and where it does not exist."""

from __future__ import annotations

import numpy as np
import pytest

from resources.designs import funicular_designs
from solver.core.equilibrium import equilibrium_residual
from solver.core.mesh import QuadMesh
from solver.core.metrics import polyline_planarity
from solver.core.problem import PlaneConstraint
from solver.core.surface import TriangleSurface
from solver.funicular.arches import ArchGrid, straight_arches
from solver.funicular.pipeline import FunicularOptions, pf_remesh
from solver.funicular.pp import beam_constraints
from solver.pq.extension import signed_plan_areas
from solver.pq.outline import design_outline
from solver.pq.pipeline import PlaneSpec
from tests.solver.funicular.checks import wall_deviation


def _paraboloid_case(n=9, a=0.5, thrust=2.0, load=3.0, wiggle=0.2, seed=1):
    """A square grid whose free vertices are moved along their U lines; the supports (its
    boundary) at the heights of the paraboloid that balances ``thrust`` on every line."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(n) * a, np.arange(n) * a, indexing="ij")
    # Σ_j w (z_i − z_j) = p a²: with w = H / a the second differences of z = −α x² − β y²
    # give 2 α H a + 2 β H a = p a², so α + β = p a / (2 H)
    alpha = beta = load * a / (4.0 * thrust)
    z = -alpha * (x - x.mean()) ** 2 - beta * (y - y.mean()) ** 2
    grid = np.c_[x.ravel(), y.ravel(), z.ravel()]
    idx = np.arange(n * n).reshape(n, n)
    faces = np.array(
        [
            [idx[i, j], idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]]
            for i in range(n - 1)
            for j in range(n - 1)
        ]
    )
    boundary = np.unique(np.r_[idx[0], idx[-1], idx[:, 0], idx[:, -1]])
    start = grid.copy()
    free = np.setdiff1d(np.arange(n * n), boundary)
    mesh0 = QuadMesh(grid, faces)
    lines = [np.asarray(p.vertices, np.int64) for p in mesh0.families[0].polylines]
    # the families' lines are x = const or y = const: move the free vertices along their U line
    u_dir = np.array([[1.0, 0.0], [0.0, 1.0]])[int(np.ptp(grid[lines[0], 0]) < 1e-9)]
    start[free, :2] += rng.uniform(-wiggle, wiggle, (free.size, 1)) * a * u_dir
    start[free, 2] = 0.0  # the heights are solved, not taken from the start
    mesh = QuadMesh(start, faces)
    u_planes, normals, offsets = [], [], []
    for pl in mesh.families[0].polylines:
        vs = np.asarray(pl.vertices, np.int64)
        nrm = np.r_[-u_dir[1], u_dir[0], 0.0]
        u_planes.append(PlaneConstraint(vertices=vs, orientation="vertical", family="U"))
        normals.append(nrm)
        offsets.append(float(nrm @ start[vs[0]]))
    ell = np.linalg.norm(start[mesh.edges[:, 0], :2] - start[mesh.edges[:, 1], :2], axis=1)
    forces = thrust / ell
    # the walls: the square's outline in plan (the design, a flat triangulated square)
    square = TriangleSurface(grid * [1.0, 1.0, 0.0], QuadMesh(grid, faces).triangulated())
    walls = design_outline(square, edge_length=a)
    return (
        mesh,
        forces,
        boundary,
        tuple(u_planes),
        np.array(normals),
        np.array(offsets),
        walls,
        grid,
    )


def _straighten(mesh, forces, supports, u_planes, un, uo, walls, *, area_load):
    """:func:`straight_arches` of a test case under a plan load."""
    beams = beam_constraints(mesh, supports)
    return straight_arches(
        mesh,
        forces,
        supports,
        u_planes,
        un,
        uo,
        beams,
        outline=walls,
        area_load=area_load,
        plan_load=True,
    )


def test_straight_arches_give_the_balanced_paraboloid():
    """Every line carries the same thrust: the heights are the paraboloid exactly, the plan
    the square grid, whatever the P+F plan positions along the U lines were."""
    mesh, forces, supports, u_planes, un, uo, walls, grid = _paraboloid_case()
    out = _straighten(mesh, forces, supports, u_planes, un, uo, walls, area_load=3.0)
    assert isinstance(out, ArchGrid), out
    free = np.setdiff1d(np.arange(mesh.n_vertices), supports)
    scale = np.abs(grid[:, 2]).max()
    assert np.abs(out.mesh.vertices[:, :2] - grid[:, :2]).max() < 1e-12
    assert np.abs(out.mesh.vertices[free, 2] - grid[free, 2]).max() < 1e-10 * scale
    # the lines between supports carry 2 each; the two boundary U lines are supports only
    carried = out.thrusts[out.thrusts != 0]
    assert carried.size == 2 * (9 - 2) and np.allclose(carried, 2.0)
    # the balance measured from the outputs, the loads from the mesh's own plan areas
    loads = 3.0 * out.mesh.vertex_areas(plan=True)
    r = equilibrium_residual(out.mesh.vertices, out.mesh.edges, out.forces, supports, loads)
    assert np.linalg.norm(r[free], axis=1).max() < 1e-10 * loads[free].mean()


def test_a_bent_line_has_no_straight_arches_and_says_where():
    """A free vertex moved off its U line's order (past its neighbour) cannot be straightened
    into a valid net: the answer names the place."""
    mesh, forces, supports, u_planes, un, uo, walls, _ = _paraboloid_case(wiggle=0.0)
    beams = beam_constraints(mesh, supports)
    v = mesh.vertices.copy()
    # one beam's end support moved along the wall by two spacings: its line crosses others
    end = int(beams[0].vertices[-1])
    other = int(beams[1].vertices[-1])
    v[[end, other]] = v[[other, end]]
    bent = mesh.with_vertices(v)
    out = _straighten(bent, forces, supports, u_planes, un, uo, walls, area_load=1.0)
    assert isinstance(out, str)
    assert "at [" in out


def _pp(name, planes):
    surface, w, walls, loads = funicular_designs()[name]
    return surface, pf_remesh(
        surface,
        w,
        walls,
        loads=loads,
        options=FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=planes), pp=True),
    )


@pytest.mark.parametrize("name, planes", [("ellipse", 12), ("l_plan", 36)])
def test_pp_f_vaults_on_walls_are_straight_arches(name, planes):
    """The L-plan at 36 planes (848 vertices) needed free V planes and 27 s of optimisation;
    as straight arches it is exact, in vertical planes, and balanced to rounding."""
    surface, res = _pp(name, planes)
    pp = res.report["pp"]
    assert pp["route"] == "straight arches", pp["straight_arches"]
    assert pp["meets_targets"] and pp["v_planes"] == "vertical"
    v = res.mesh.vertices
    for fam in ("U", "V"):
        pcs = [p.vertices for p in res.planes if p.family == fam]
        assert polyline_planarity(v, pcs).max() < 1e-9
    free = np.setdiff1d(np.arange(res.mesh.n_vertices), res.supports)
    # the load of 1 per unit area (of the plan, as these designs say), from the returned mesh
    loads = res.mesh.vertex_areas(plan=res.report["plan_load"])
    r = equilibrium_residual(v, res.mesh.edges, res.forces, res.supports, loads)
    # to rounding and the P+F supports' distance to their U planes (1e-7 of the load)
    assert np.linalg.norm(r[free], axis=1).max() < 1e-6 * loads[free].mean()
    assert (res.forces > 0).all()
    assert pp["supports_off_walls_max_over_diagonal"] < 1e-9
    assert res.report["distance_mean_over_diagonal"] < 0.01


@pytest.mark.parametrize("name, planes", [("ellipse", 30), ("courtyard", 24)])
def test_pp_f_cuts_a_grid_of_arches_to_the_walls_where_the_pf_net_bends(name, planes):
    """The P+F V polylines of the ellipse at 30 planes bend too much to be straightened, and
    the courtyard's at 24 run within a sliver of a wall (the optimiser stalled at 5e-2 and
    1.3e-3 of the mean load).  A grid of straight arches on the P+F U planes, cut to the walls,
    is exact; the report keeps why the P+F net itself was not used."""
    surface, res = _pp(name, planes)
    pp = res.report["pp"]
    assert pp["route"] == "arches cut to the walls"
    # the U planes became one parallel family: how far they turned is reported
    assert 0.0 <= pp["u_planes_turned_deg_max"] <= 5.0
    assert any("turned by up to" in note for note in res.report["notes"])
    assert "straightened" in pp["straight_arches"] and "at [" in pp["straight_arches"]
    assert pp["meets_targets"]
    mesh, v = res.mesh, res.mesh.vertices
    for fam in ("U", "V"):
        pcs = [p.vertices for p in res.planes if p.family == fam]
        assert len(pcs) >= 10 and polyline_planarity(v, pcs).max() < 1e-9
    # every planar piece runs from a wall to a wall: its ends are supports
    supported = np.zeros(mesh.n_vertices, bool)
    supported[res.supports] = True
    assert all(supported[p.vertices[0]] and supported[p.vertices[-1]] for p in res.planes)
    # the supports are the mesh's rim, on the design's boundary
    rim = np.unique(np.concatenate(mesh.boundary_loops()))
    assert np.array_equal(rim, np.sort(res.supports))
    a = np.concatenate([surface.vertices[lp] for lp in surface.boundary_loops])[:, :2]
    b = np.concatenate([np.roll(surface.vertices[lp], -1, 0) for lp in surface.boundary_loops])
    ab = b[:, :2] - a
    p = v[res.supports, :2]
    t = np.clip(np.einsum("psk,sk->ps", p[:, None] - a, ab) / (ab * ab).sum(1), 0, 1)
    off = np.sqrt(((p[:, None] - (a + t[..., None] * ab)) ** 2).sum(-1)).min(1)
    assert off.max() < 1e-9 * surface.bbox_diagonal
    # the plan is covered: the mesh's top view has the design's area (holes left open)
    design_plan = np.abs(signed_plan_areas(surface.vertices[:, :2], surface.faces)).sum()
    flat = np.c_[v[:, :2], np.zeros(mesh.n_vertices)]
    mesh_plan = mesh.face_areas(flat).sum() + np.sum(mesh.polygon_areas(flat))
    assert mesh_plan == pytest.approx(design_plan, rel=2e-3)
    # and the report says so of this mesh (not of the P+F mesh it started from): its rim
    # within the chords of a curved wall (issue 11's bound, 0.5 % of the diagonal)
    b = res.report["boundary"]
    assert b["trimming"]["quads"] == mesh.n_faces
    assert wall_deviation(b) < 5e-3
    free = np.setdiff1d(np.arange(mesh.n_vertices), res.supports)
    loads = mesh.vertex_areas(plan=res.report["plan_load"])
    r = equilibrium_residual(v, mesh.edges, res.forces, res.supports, loads)
    assert np.linalg.norm(r[free], axis=1).max() < 1e-8 * loads[free].mean()
    between = supported[mesh.edges[:, 0]] & supported[mesh.edges[:, 1]]
    assert (res.forces[~between] > 0).all()
    assert res.report["distance_mean_over_diagonal"] < 0.005


def test_a_family_nearly_along_a_wall_is_turned_to_run_along_it():
    """Lines 2° off a straight wall cut a long wedge of thin faces beside it: they are turned
    to follow the wall; 10° off, they are left as they are."""
    from solver.funicular.pp import _along_a_wall

    surface, *_ = funicular_designs()["l_plan"]  # its walls run along x and y
    for deg, expect in ((2.0, 0.0), (-2.5, 0.0), (10.0, 10.0)):
        a = np.radians(deg)
        out = _along_a_wall(np.array([-np.sin(a), np.cos(a)]), surface)
        assert np.degrees(np.arctan2(-out[0], out[1])) == pytest.approx(expect, abs=1e-6)
