"""P+PQ+F on vaults that are not self-Airy: the run that stalls with the route's
closeness is made again with a tenth of it, and the better run is kept."""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pytest

from resources.designs import funicular_designs
from solver.core.stages import drain
from solver.funicular.pipeline import FunicularOptions, pf_remesh
from solver.funicular.pq_retries import (
    PQ_MIN_COVER,
    PQ_RELAX_FLOOR,
    PQ_VERTICAL_FLOOR,
    iter_pq_retries,
)
from solver.funicular.walls import plan_areas
from solver.pq.pipeline import PlaneSpec
from tests.solver.funicular.checks import assert_on_the_walls, assert_p_pq_f_targets, flat_in_plan


def _pq_run(name: str, planes: int = 12):
    """P+PQ+F of a vault of :func:`funicular_designs` at ``planes`` automatic planes."""
    surface, w, walls, loads = funicular_designs()[name]
    options = FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=planes), pq=True)
    return surface, pf_remesh(surface, w, walls, loads=loads, options=options)


@pytest.mark.parametrize("planes", [12, 20, 24])
def test_p_pq_f_on_an_l_shaped_vault_meets_the_targets(planes):
    """The Poisson vault of an L-shaped plan (one force density on every edge of an irregular
    triangulation) is no quadric, so no net is exactly conjugate on it and on its Airy
    surface.  The curved common net's whole quads cover 56–57 % of it (measured); parallel
    vertical planes cut to the walls, at a hundredth of the route's closeness, cover it and
    meet every target (not the 1e-6 tolerance: the walls' heights over-determine a cut P+PQ+F
    mesh), and are kept.  At 24 planes two pairs of wall points slide past each other and
    fold their wall triangles; each pair is merged into one wall point, and the mesh then has
    no face turned over in plan.  At 20 pairs of V polylines run together on U polylines (an
    edge 0.3 % of the median one): the two ends of each such edge are merged, and the mesh
    meets the targets (before: δ_f 1.14e-3, in a quad with a side that short)."""
    surface, res = _pq_run("l_plan", planes)
    rep = res.report
    assert rep["closeness_scale"] < 1.0  # the relaxed run was kept
    assert rep["common_conjugate"]["route"] == "vertical planes"
    b = rep["boundary"]
    assert_on_the_walls(b)
    # the note gives the curved net's coverage, the reason the vertical planes were tried
    covered = [re.search(r"net covered (\d+) %", note) for note in rep["notes"]]
    assert [int(m.group(1)) < 100 * PQ_MIN_COVER for m in covered if m] == [True]
    mesh = res.mesh
    assert_p_pq_f_targets(res)  # measured here, not read back
    assert all(len(p) == 3 for p in mesh.polygons)
    assert (res.forces > 0).all()
    assert mesh.n_faces + mesh.n_polygons > 100  # 46 quads and the triangles at the walls
    signed = plan_areas(mesh)  # every face's top view turns the plan's way (none folds)
    assert (signed > 0).all() or (signed < 0).all()
    assert b["flipped_faces"] == 0
    if planes == 20:
        assert b["trimming"]["merged_short_edges"] >= 1
        # after that merge two vertices inside ran onto the wall x = -12 beside wall points,
        # their wall triangles standing vertically (3); each is made one with its wall point
        assert flat_in_plan(mesh).sum() <= 1
    if planes == 24:  # before the merge a 0.25 m² wall triangle was folded
        assert b["trimming"]["merged_wall_points"] >= 1
        # a U line along a wall of the L steps past its inner corner (0, 0) and takes it; the
        # kept pass's ratio is the final mesh's worst target (here δ_f)
        assert b["trimming"]["moved_onto_corners"] >= 1
        kept = rep["target_ratio_per_pass"][rep["kept_pass"] - 1]
        worst = max(rep["delta_f_max"], rep["equilibrium_max_over_mean_load"], rep["delta_P_max"])
        assert kept == pytest.approx(worst / 1e-3, rel=1e-6)


def test_p_pq_f_on_the_courtyard_vault_is_cut_to_its_walls_and_its_courtyard():
    """The courtyard vault at 12 planes: the vertical planes cut to the outer walls and to the
    courtyard's meet the targets and are kept (the curved net's whole quads cover 49 %).  Two
    corners of the courtyard were made twice by the cut (a vertex snapped onto the corner, and
    the corner put into the face that held it before the snap), the rim slid past them and a
    face turned over; each corner is now one vertex, and a wall point that slides onto a
    corner is merged with it."""
    surface, res = _pq_run("courtyard")
    rep = res.report
    assert rep["common_conjugate"]["route"] == "vertical planes"
    b = rep["boundary"]
    assert_on_the_walls(b)
    mesh = res.mesh
    v = mesh.vertices
    # the eight corners of the plan (outer walls and courtyard), each exactly one vertex
    want = [(x, y) for x in (-12, 12) for y in (-9, 9)] + [(x, y) for x in (-4, 4) for y in (-3, 3)]
    for c in want:
        assert np.sum(np.linalg.norm(v[:, :2] - c, axis=1) < 1e-6) == 1, c
    assert_p_pq_f_targets(res)
    # no face turns over in plan and none stands vertically: the U line along the courtyard's
    # wall x = -4 (its vertices within 4 cm of it, snapped onto it) stepped past the corner
    # (-4, -3) to a vertex 0.37 m from it, its edge 4 cm beside the corner, and the wall
    # triangle between them stood vertically once optimised, until that vertex was moved onto
    # the corner
    assert flat_in_plan(mesh).sum() == 0
    covered = [re.search(r"net covered (\d+) %", note) for note in rep["notes"]]
    assert [int(m.group(1)) < 100 * PQ_MIN_COVER for m in covered if m] == [True]


@pytest.mark.parametrize("planes", [12, 20])
def test_p_pq_f_on_the_courtyard_vault_handed_over_without_its_forces_is_cut_to_its_walls(
    planes,
):
    """The courtyard vault as a user hands it over (the plan load and the command's own
    forces).  At 12 planes the conjugate field of the vertical planes turns so that no family
    of lines follows it, and the grid of the extension had its V-lines up to 10 times the step
    apart: its cut missed 10 % of the plan and the curved net's whole quads (59 %) were kept.
    With the psi weight lowered the grid keeps its step.  At 20 planes a grid edge snapped onto
    the courtyard's two walls cut across its corner (-4, 3), and the cut face left in the
    courtyard turned over in plan, so the whole quads (44 %, two of them turned over) were
    kept.  Now the cut covers the plan, lies on the walls and the courtyard, and meets the
    targets (recomputed here)."""
    surface, _, walls, _ = funicular_designs()["courtyard"]
    options = FunicularOptions(
        area_load=1.0, planes=PlaneSpec(auto=planes), pq=True, plan_load=True
    )
    res = pf_remesh(surface, None, walls, options=options)
    rep = res.report
    assert rep["common_conjugate"]["route"] == "vertical planes"
    assert any("cut to the walls met the targets" in n for n in rep["notes"])
    assert_on_the_walls(rep["boundary"])
    mesh = res.mesh
    assert_p_pq_f_targets(res)
    # no face turns over in plan and none stands vertically.  A U line that touched a wall of
    # the courtyard at two vertices (at 12 planes its corner (-4, -3) and 7 cm from the wall
    # x = -4 one step on) had both snapped onto the wall, its plane was held in the wall's and
    # the wall triangles beside it stood vertically (3 at 12 planes, 1 at 20); it now keeps
    # one vertex there.  (At 20 planes two wall points on the wall x = -12 ran together again,
    # 0.25 mm apart, after a first round of merging such points; a further round merges them.)
    assert flat_in_plan(mesh).sum() == 0
    if planes == 20:  # wall points that ran onto their neighbours were merged
        assert rep["boundary"]["trimming"]["collapsed_wall_points"] >= 1
    # the plan's own area
    assert abs(np.abs(plan_areas(mesh)).sum() / (24 * 18 - 8 * 6) - 1) < 0.02


def test_p_pq_f_on_the_courtyard_vault_with_scan_noise_is_cut_to_its_walls():
    """The courtyard vault handed over with 2 mm of noise on its vertices: on the Airy surface
    a vertex of the cut ran onto a wall point (8e-10 m apart), their wall triangle had no top
    view, and the vertical planes' run failed with "degenerate top view" — which took the
    whole command with it.  The two are now one vertex, and the cut meets the targets on the
    walls (recomputed here).  One of its wall triangles stood vertically; since vertices inside
    that run onto the wall beside a wall point are made one with it, none does."""
    surface, _, walls, _ = funicular_designs()["courtyard"]
    # 2 mm drawn in millimetres (with the same draw scaled to 2e-3 at once the cut also
    # joins a vertex onto a wall point, but turns two faces over and is not kept)
    noise = np.random.default_rng(3).normal(scale=2.0, size=surface.vertices.shape) / 1000.0
    noisy = type(surface)(surface.vertices + noise, surface.faces)
    options = FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=12), pq=True, plan_load=True)
    res = pf_remesh(noisy, None, walls, options=options)
    rep = res.report
    assert any("cut to the walls met the targets" in n for n in rep["notes"]), rep["notes"]
    assert rep["boundary"]["trimming"]["joined"] >= 1
    assert_on_the_walls(rep["boundary"])
    assert_p_pq_f_targets(res)
    assert flat_in_plan(res.mesh).sum() == 0


def test_p_pq_f_keeps_the_curved_net_where_the_cut_folds_and_says_how_much_it_covers():
    """The L vault as a user hands it over, without its force densities (the plan load and the
    command's own): at 24 planes the vertical planes cut to the walls fold faces in plan
    (measured: 7), so the curved net's whole quads are kept, and the report says how little of
    the plan they cover (measured 57 %), recomputed here."""
    surface, _, walls, _ = funicular_designs()["l_plan"]
    options = FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=24), pq=True, plan_load=True)
    res = pf_remesh(surface, None, walls, options=options)
    rep = res.report
    assert rep["common_conjugate"]["route"] == "curved"
    b = rep["boundary"]
    assert not b["trimmed"] and "curved" in b["reason"]
    v, f = res.mesh.vertices, res.mesh.faces
    quad_area = (
        0.5
        * np.linalg.norm(np.cross(v[f[:, 2]] - v[f[:, 0]], v[f[:, 3]] - v[f[:, 1]]), axis=1).sum()
    )
    assert abs(b["area_ratio"] - quad_area / surface.face_areas.sum()) < 1e-6
    assert b["area_ratio"] < 0.98
    assert any("covers" in note for note in rep["notes"])
    tried = [n for n in rep["notes"] if "were tried too and" in n]
    assert tried and re.search(r"[1-9]\d* face\(s\) turned over", tried[0])


def test_p_pq_f_on_a_self_airy_like_vault_is_not_relaxed():
    """The elliptical vault converges with the route's own closeness: nothing is relaxed."""
    surface, res = _pq_run("ellipse")
    assert res.report["converged"] and res.report["closeness_scale"] == 1.0
    assert np.isfinite(res.report["distance_mean_over_diagonal"])


def _fake(ratio: float, boundary: dict):
    report = {"converged": False, "target_ratio_per_pass": [ratio], "kept_pass": 1}
    return SimpleNamespace(report={**report, "boundary": boundary, "notes": []})


@pytest.mark.parametrize(
    "cut_ratio, area, flipped, net_ratio, net_flipped, kept",
    [
        (0.5, 1.004, 0, 2.9, 0, True),
        (1.3, 1.006, 0, 2.9, 0, True),
        (3.5, 1.006, 0, 2.9, 0, True),  # the whole quads' 60 % is 20 of the area target
        (25.0, 1.006, 0, 2.9, 0, False),
        (25.0, 1.006, 0, 30.0, 0, True),
        (0.5, 1.08, 0, 2.9, 0, False),
        (0.5, 1.004, 2, 2.9, 0, False),
        (25.0, 1.007, 0, 0.8, 1, True),
        (1.4, 1.007, 1, 0.8, 1, False),
    ],
)
def test_the_vertical_cut_is_kept_on_the_walls_when_it_comes_closer(
    cut_ratio, area, flipped, net_ratio, net_flipped, kept
):
    """The choice after the curved net's whole quads (60 % covered, 20 of the area target):
    the vertical planes cut to the walls are kept when they meet the targets, or come closer
    to them than the whole quads do (the whole quads' area counted), or when the whole quads
    fold in plan, and only when they lie on the walls (area within 2 %) with no face turned
    over in plan."""
    net = _fake(net_ratio, {"trimmed": False, "area_ratio": 0.6, "flipped_faces": net_flipped})
    walls = {"design_to_mesh": 1e-5, "mesh_to_design": 1e-5}
    cut = _fake(
        cut_ratio,
        {
            "trimmed": True,
            "area_ratio": area,
            "boundary_deviation_over_diagonal": walls,
            "flipped_faces": flipped,
        },
    )
    asked = []

    def run(options):
        asked.append(options)
        return cut
        yield  # a generator, as the pipeline's run is

    o = FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=12), pq=True)
    stalled = SimpleNamespace(converged=False, message="stalled")
    out = drain(
        iter_pq_retries(net, run, o, result=stalled, weights_given=True, curved=True, walls=True)
    )
    # a cut on the walls that misses the targets is made once more, at a tenth of the closeness
    again = cut_ratio > 1 and abs(area - 1) <= 0.02 and flipped == 0
    assert [a.pq_net for a in asked] == ["vertical"] * (1 + again)
    assert [a.closeness_scale for a in asked] == [PQ_RELAX_FLOOR, PQ_VERTICAL_FLOOR][: 1 + again]
    assert (out is cut) == kept
    notes = " ".join(out.report["notes"])
    if kept:
        said = "met the targets" if cut_ratio <= 1 else "came closer"
        if cut_ratio > 1 and cut_ratio >= max(net_ratio, 20.0):
            said = f"where {net_flipped} of the whole quads do"
        assert said in notes
    else:
        # what refused it: the targets missed, or met off the walls (area, folds)
        said = "tried too and missed" if cut_ratio > 1 else "but do not lie on the walls"
        assert said in notes and f"area {100 * area:.1f} %" in notes
        assert f"{flipped} face(s) turned over" in notes
    # a result that misses its targets says so
    missed = cut_ratio > 1 if kept else net_ratio > 1
    assert ("the targets (1e-3) were not met" in notes) == missed


def test_a_vertical_cut_that_fails_leaves_the_whole_quads_and_says_why():
    """The vertical planes' run raising (seen: the trim of a noisy courtyard's Airy surface
    made overlapping faces) does not take the curved net's result with it: that is returned,
    with a note naming the failure."""
    from solver.core.errors import SolverError

    net = _fake(0.5, {"trimmed": False, "area_ratio": 0.66, "flipped_faces": 0})
    asked = []

    def run(options):
        asked.append(options.pq_net)
        raise SolverError("cutting the mesh to the design's boundary made overlapping faces")
        yield  # a generator, as the pipeline's run is

    o = FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=12), pq=True)
    stalled = SimpleNamespace(converged=False, message="stalled")
    out = drain(
        iter_pq_retries(net, run, o, result=stalled, weights_given=True, curved=True, walls=True)
    )
    assert asked == ["vertical"] and out is net
    assert any(
        "tried too and failed (cutting the mesh" in n and "whole quads were kept" in n
        for n in out.report["notes"]
    )


@pytest.mark.parametrize(
    "second_ratio, second_area, kept_second",
    [
        (0.4, 1.011, True),  # meets the targets on the walls
        (1.1, 1.010, True),  # closer, on the walls
        (0.5, 1.033, False),  # the vault rose: 3.3 % more area, off the area target
        (1.6, 1.004, False),  # no closer
    ],
)
def test_a_cut_that_misses_is_made_again_at_a_tenth_of_the_closeness(
    second_ratio, second_area, kept_second
):
    """The vertical planes cut to the walls at PQ_RELAX_FLOOR of the closeness miss the
    targets (1.4 of one): they are made once more at PQ_VERTICAL_FLOOR, and that run is kept
    when it comes closer and still lies on the walls."""
    net = _fake(2.9, {"trimmed": False, "area_ratio": 0.6, "flipped_faces": 0})
    walls = {"design_to_mesh": 1e-5, "mesh_to_design": 1e-5}

    def cut_with(ratio, area):
        return _fake(
            ratio,
            {
                "trimmed": True,
                "area_ratio": area,
                "boundary_deviation_over_diagonal": walls,
                "flipped_faces": 0,
            },
        )

    first, second = cut_with(1.4, 1.006), cut_with(second_ratio, second_area)
    asked = []

    def run(options):
        asked.append(options.closeness_scale)
        return first if len(asked) == 1 else second
        yield  # a generator, as the pipeline's run is

    o = FunicularOptions(area_load=1.0, planes=PlaneSpec(auto=12), pq=True)
    stalled = SimpleNamespace(converged=False, message="stalled")
    out = drain(
        iter_pq_retries(net, run, o, result=stalled, weights_given=True, curved=True, walls=True)
    )
    assert asked == [PQ_RELAX_FLOOR, PQ_VERTICAL_FLOOR]
    assert out is (second if kept_second else first)
    notes = " ".join(out.report["notes"])
    assert ("met the targets and were kept" in notes) == (kept_second and second_ratio <= 1)


def _noisy_courtyard(seed: int):
    surface, _, walls, _ = funicular_designs()["courtyard"]
    noise = np.random.default_rng(seed).normal(scale=2e-3, size=surface.vertices.shape)
    return type(surface)(surface.vertices + noise, surface.faces), walls


def test_p_pq_f_cut_of_a_noisy_courtyard_keeps_the_plan_corners():
    """The courtyard vault with 2 mm of noise (draw 5), vertical planes: a plane through the
    courtyard's corner (4, -3) nearly along its wall x = 4 crossed that wall 0.87 m from the
    corner, and putting the rim onto the walls moved the corner there (the solver then held
    it): the roof cut the corner off, 2.6 % of the diagonal off the walls.  The plan's corners
    now keep their places; each is a vertex of the result, and the cut meets the targets."""
    noisy, walls = _noisy_courtyard(5)
    options = FunicularOptions(
        area_load=1.0, planes=PlaneSpec(auto=12), pq=True, plan_load=True, pq_net="vertical"
    )
    res = pf_remesh(noisy, None, walls, options=options)
    corners = np.array(
        [[s * 12, t * 9] for s in (-1, 1) for t in (-1, 1)]
        + [[s * 4, t * 3] for s in (-1, 1) for t in (-1, 1)],
        float,
    )
    xy = res.mesh.vertices[:, :2]
    gap = np.linalg.norm(xy[None, :, :] - corners[:, None, :], axis=2).min(axis=1)
    assert gap.max() < 0.02, gap  # the noise moves the corners by millimetres
    assert_on_the_walls(res.report["boundary"])
    assert flat_in_plan(res.mesh).sum() == 0
    assert_p_pq_f_targets(res)


def test_p_pq_f_cut_of_a_noisy_courtyard_has_no_face_round_a_corner_both_ways():
    """The courtyard vault with 2 mm of noise (draw 1), vertical planes: a grid point in the
    courtyard snapped onto its wall y = -3, the quad above it reaching the wall x = -4 past the
    courtyard's corner; that quad's cut ran from the point round the corner and back (the
    boundary vertex only touches it there), overlapping the quad beside it, and the run failed
    ("overlapping faces").  The point now leaves that face; the cut covers the design."""
    noisy, walls = _noisy_courtyard(1)
    options = FunicularOptions(
        area_load=1.0, planes=PlaneSpec(auto=12), pq=True, plan_load=True, pq_net="vertical"
    )
    res = pf_remesh(noisy, None, walls, options=options)
    assert_on_the_walls(res.report["boundary"])
    plan = np.abs(plan_areas(res.mesh)).sum()
    assert abs(plan / (24 * 18 - 8 * 6) - 1) < 0.02
    assert flat_in_plan(res.mesh).sum() == 0
    assert_p_pq_f_targets(res)


@pytest.mark.parametrize(
    "name, planes, seed", [("l_plan", 20, None), ("courtyard", 12, 7), ("courtyard", 12, 10)]
)
def test_p_pq_f_merges_two_polylines_that_crossed_before_the_wall(name, planes, seed):
    """A wall triangle with one wall point and two vertices inside turned over in plan: the two
    polylines through those vertices crossed before they reached the wall (the L vault handed
    over at 20 planes, 0.95 m apart; the courtyard with 2 mm of noise, draws 7 and 10).  The cut
    was refused for the fold and the curved net's whole quads (53 %, 66 %, 51 %) were kept.
    The two vertices are now merged (the polylines meet at one node before the wall), and the
    cut is kept: on the walls, covering the plan, no face turned over, the targets met."""
    if seed is None:
        surface, _, walls, _ = funicular_designs()[name]
    else:
        surface, walls = _noisy_courtyard(seed)
    options = FunicularOptions(
        area_load=1.0, planes=PlaneSpec(auto=planes), pq=True, plan_load=True
    )
    res = pf_remesh(surface, None, walls, options=options)
    b = res.report["boundary"]
    assert_on_the_walls(b)
    assert b["trimming"]["merged_wall_points"] >= 1
    assert flat_in_plan(res.mesh).sum() == 0
    plan = np.abs(plan_areas(res.mesh)).sum()
    full = 24 * 18 - (12 * 9 if name == "l_plan" else 8 * 6)
    assert abs(plan / full - 1) < 0.02
    assert_p_pq_f_targets(res)
