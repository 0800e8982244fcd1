"""The window's P+PQ in sectors around a singular vertex (paper Sec. 2.2.2, Fig. 8): Automatic
planes on the lilium roof, the sectors shown, the singular vertex moved, the project saved.

The controller runs with a ``MagicMock(spec=PQView)`` for its panel and its jobs in the
worker's child process (as in test_pq_controller.py); the figures are the run's own."""

from __future__ import annotations

from unittest.mock import MagicMock

import numpy as np
import pytest

from app.gui.pq.view import PQView
from app.project.files import load_project
from tests.app.gui.test_pq_controller import TIMEOUT, make_pq

RUN_TIMEOUT = 240_000  # a lilium run tries up to four layouts (20-30 s each on 2 cores)


@pytest.fixture
def view():
    return MagicMock(spec=PQView)


@pytest.fixture
def lilium(qtbot, view):
    """The lilium example after Automatic planes: a mesh in sectors."""
    c = make_pq(view)
    with qtbot.waitSignal(c.analysed, timeout=TIMEOUT):
        assert c.session.open_example("lilium")
    with qtbot.waitSignal(c.solved, timeout=RUN_TIMEOUT) as blocker:
        c.auto_planes()
    c.first_report = blocker.args[0]
    yield c
    c.session.close()


def _opened_and_run(qtbot, view, tmp_path, surface):
    """A controller on ``surface`` (written as an OBJ and opened) after Automatic planes."""
    from resources.make_examples import write_obj

    path = tmp_path / f"{surface.name.replace(' ', '_')}.obj"
    write_obj(path, surface)
    c = make_pq(view)
    with qtbot.waitSignal(c.analysed, timeout=TIMEOUT):
        assert c.session.open_surface(path)
    with qtbot.waitSignal(c.solved, timeout=RUN_TIMEOUT):
        c.auto_planes()
    return c


def _ran(qtbot, c, point):
    """The report of the run that moving the singular vertex to ``point`` starts, or the
    message it failed with."""
    out: list = []
    c.solved.connect(out.append)
    c.runFailed.connect(out.append)
    try:
        assert c.move_singularity(point)
        qtbot.waitUntil(lambda: bool(out), timeout=RUN_TIMEOUT)
    finally:
        c.solved.disconnect(out.append)
        c.runFailed.disconnect(out.append)
    return out[0]


def _pieces_per_sector(view) -> np.ndarray:
    kwargs = view.show_sectors.call_args.kwargs
    return np.bincount(np.asarray(kwargs["groups"]))


def test_automatic_planes_on_the_lilium_roof_make_a_mesh_in_sectors(lilium, view):
    c, report = lilium, lilium.first_report
    assert not view.show_error.called
    record = c.state.options["sectors"]
    assert record["kind"] in ("sectors", "pencil") and "singularity" not in c.state.options
    assert c.family is None and c.state.picks == [] and c.state.plane_family is None
    # the run is the command's: exact planarity, close to the design, covering it
    assert report["delta_f_max"] <= 1e-3 and report["delta_P_constrained_max"] <= 1e-3
    assert report["distance_mean_over_diagonal"] <= 5e-3
    assert report["quads"] > 100 and report["flipped_faces"] == 0
    assert report["sectors"]["valence"] == len(record["angles"])
    # the sectors shown: the vertex and its rays on the design, each sector's planes on the map
    centres, rays = view.show_sectors.call_args.args
    kwargs = view.show_sectors.call_args.kwargs
    assert centres.shape == (1, 3) and np.allclose(centres[0, :2], record["centre"])
    assert len(rays) == len(record["angles"]) and all(r.shape[1] == 3 for r in rays)
    planes = c._job_planes_for_state()
    assert len(planes) == len(report["planes"]) == len(kwargs["d"])
    if record["kind"] == "sectors":
        theta = np.asarray(kwargs["theta"])
        groups = np.asarray(kwargs["groups"])
        # every sector has planes, all of one direction
        assert (_pieces_per_sector(view) > 0).sum() == len(record["angles"])
        for g in np.unique(groups):
            assert np.ptp(theta[groups == g]) < 1e-9
    # the polylines document: one polyline per planar piece, with its plane
    doc = c._polylines_document()
    with_plane = [e for f in doc["families"] for e in f["polylines"] if "plane" in e]
    assert len(with_plane) == len(planes)
    assert sorted(len(e["vertices"]) for e in with_plane) == sorted(len(p.vertices) for p in planes)


def test_moving_the_singular_vertex_remeshes_around_it_and_undo_takes_it_back(qtbot, lilium, view):
    c = lilium
    before = dict(c.state.options["sectors"])
    mesh_before = c.state.mesh.vertices.copy()
    target = np.array([before["centre"][0] + 1.0, before["centre"][1] - 0.5, 0.0])
    with qtbot.waitSignal(c.solved, timeout=RUN_TIMEOUT) as blocker:
        assert c.move_singularity(target)
    report = blocker.args[0]
    assert c.state.options["singularity"] == [target[0], target[1]]
    assert np.allclose(c.state.options["sectors"]["centre"], target[:2])
    assert np.allclose(report["sectors"]["centre"], target[:2])
    # the grid's singular vertex sits near where it was put (the optimiser moves it a little)
    singular = [s for s in report["sectors"]["singularities"] if s["centre"]]
    assert singular and np.linalg.norm(np.asarray(singular[0]["position"][:2]) - target[:2]) < 1.0
    assert report["delta_f_max"] <= 1e-3 and report["quads"] > 100
    c.session.undo()
    assert c.state.options["sectors"] == before and "singularity" not in c.state.options
    assert np.array_equal(c.state.mesh.vertices, mesh_before)


def _saved_and_reopened(qtbot, c, path):
    """Save the project at ``path`` and open it again: it comes back as it was saved, with
    the same planar pieces; returns those pieces."""
    planes = c._job_planes_for_state()
    assert c.session.save(path)
    saved = c.state.copy()
    with qtbot.waitSignal(c.analysed, timeout=TIMEOUT):
        assert c.session.open_project(path)
    assert c.state == saved and load_project(path) == saved and not c.stale
    again = c._job_planes_for_state()
    assert [p.index for p in again] == [p.index for p in planes]
    assert all(np.array_equal(a.vertices, b.vertices) for a, b in zip(again, planes, strict=True))
    return planes


def test_a_project_in_sectors_saves_and_reopens_with_its_pieces(qtbot, lilium, view, tmp_path):
    c = lilium
    planes = _saved_and_reopened(qtbot, c, tmp_path / "lilium.plproj")
    assert view.show_sectors.called
    # a re-optimisation of the reopened mesh keeps its pieces (not whole polylines)
    with qtbot.waitSignal(c.solved, timeout=RUN_TIMEOUT) as blocker:
        assert c.run()
    report = blocker.args[0]
    assert len(report["planes"]) == len(planes) and report["delta_f_max"] <= 1e-3


def test_a_single_family_grid_drops_the_sector_layout(qtbot, lilium, view):
    c = lilium
    d, theta = -5.0, np.radians(60.0)
    assert c.set_picks([(d, theta), (5.0, theta)])
    with qtbot.waitSignal(c.solved, timeout=RUN_TIMEOUT):
        assert c.run()
    assert "sectors" not in c.state.options and c.family is not None
    assert view.clear_sectors.called


def test_the_sector_options_say_what_automatic_planes_ask_for():
    from app.project.sectors import sector_spec

    assert sector_spec({}, auto=True) is None  # the defaults: one family where it fits
    assert sector_spec({"sector_layout": "6"}, auto=False) is None  # picked planes
    spec = sector_spec({"sector_layout": "6", "pieces": 2}, auto=True)
    assert (spec.sectors, spec.kind, spec.pieces, spec.only_if_needed) == (6, "sectors", 2, False)
    spec = sector_spec({"pieces": 3}, auto=True)
    assert spec.only_if_needed and spec.pieces == 3 and spec.sectors is None
    assert sector_spec({"sector_layout": "pencil"}, auto=True).kind == "pencil"
    spec = sector_spec({"sector_layout": "sectors"}, auto=True)
    assert spec.kind == "auto" and spec.sectors is None and not spec.only_if_needed
    spec = sector_spec({"singularity": [1.0, 2.0]}, auto=True)
    assert spec.centre == (1.0, 2.0) and not spec.only_if_needed
    # the mesh's own layout asks for nothing: a remesh chooses again
    assert sector_spec({"sectors": {"centre": [1.0, 2.0]}}, auto=True) is None
    assert sector_spec({"sector_layout": "6", "faces": "orthogonal"}, auto=True) is None


def test_five_sectors_asked_for_on_a_dome_that_one_family_fits(qtbot, view):
    c = make_pq(view)
    try:
        with qtbot.waitSignal(c.analysed, timeout=TIMEOUT):
            assert c.session.open_example("dome")
        assert c.set_options({"sector_layout": "5"})
        with qtbot.waitSignal(c.solved, timeout=RUN_TIMEOUT) as blocker:
            c.auto_planes()
        report = blocker.args[0]
        record = c.state.options["sectors"]
        assert len(record["angles"]) == 5 and report["sectors"]["valence"] == 5
        assert report["sectors"]["reason"] == "asked for"
        assert report["delta_f_max"] <= 1e-3 and report["quads"] > 100
        assert not view.show_error.called
    finally:
        c.session.close()


def test_pieces_cut_each_sectors_polylines(qtbot, view, tmp_path):
    """Two pieces per polyline on the monkey saddle (on the lilium roof the runs with two
    pieces ended at δ_f 8e-3: that roof is at the edge of what the sectors do)."""
    from resources.designs import singular_designs

    c = _opened_and_run(qtbot, view, tmp_path, singular_designs()["monkey"])
    try:
        whole = len(c._job_planes_for_state())
        assert c.set_options({"pieces": 2}) and c.stale  # automatic planes make another mesh
        with qtbot.waitSignal(c.solved, timeout=RUN_TIMEOUT) as blocker:
            assert c.run()
        report = blocker.args[0]
        assert c.state.options["sectors"]["pieces"] == 2
        assert report["delta_f_max"] <= 1e-3 and report["delta_P_constrained_max"] <= 1e-3
        planes = c._job_planes_for_state()
        assert len(planes) == len(report["planes"]) > whole
        # a run long enough for two pieces of 3 vertices has two, sharing the joint vertex
        runs = [pl for pl in c._quad.families[0].polylines if len(pl.vertices) >= 3]
        expected = sum(max(1, min(2, (len(pl.vertices) - 1) // 2)) for pl in runs)
        assert len(planes) == expected
    finally:
        c.session.close()


def test_where_no_centre_is_found_the_designer_places_the_vertex(qtbot, view, tmp_path):
    """A monkey saddle around a courtyard: no single family fits and the program finds no
    place for the singular vertex (its centre is in the courtyard), so Automatic planes take
    the best single family and say how to place the vertex; asking for sectors shows the
    vertex to drag, and dropped on the roof it makes the mesh in sectors around it."""
    from resources.designs import (
        SINGULAR_RADIUS,
        delaunay_design,
        ellipse,
        monkey_height,
        rectangle,
    )

    surface = delaunay_design(
        ellipse(SINGULAR_RADIUS, SINGULAR_RADIUS),
        [rectangle(-4, 4, -3, 3)[::-1]],
        height=monkey_height,
        spacing=0.6,
        name="holed monkey",
    )
    c = _opened_and_run(qtbot, view, tmp_path, surface)
    try:
        assert c.family is not None and "sectors" not in c.state.options
        said = " ".join(str(call.args[0]) for call in view.show_status.call_args_list)
        assert "no sectors either" in said and "drag the orange sphere" in said
        assert "--singularity" not in said
        assert c.set_options({"sector_layout": "sectors"})
        centre, rays = view.show_sectors.call_args.args
        assert rays == [] and centre.shape == (1, 3)  # the vertex to place, no layout yet
        # too near the courtyard (1.5 edge lengths, 3.6 m, are asked): refused, and said so
        near = np.array([7.0, 0.5, 0.0])
        assert "not inside the design's outline by 1.5 edge lengths" in _ran(qtbot, c, near)
        assert view.show_error.called
        view.show_error.reset_mock()
        # on the roof, clear of the courtyard and the rim: a place to look for, as a designer
        # (measured with the rim kept to its side of the walls: at (0, -8), (4, -8) and
        # (5, -7) no face turns over and δ_f ends below 1e-7; at (5, -8), (5, -9), (6, -8),
        # (±5, 8) and (-5, -8) one to four polygons by the courtyard or the rim turn over)
        target = np.array([0.0, -8.0, 0.0])
        report = _ran(qtbot, c, target)
        assert np.allclose(report["sectors"]["centre"], target[:2])
        assert report["delta_f_max"] <= 1e-3 and report["quads"] > 100
        assert report["flipped_faces"] == 0
        assert c.family is None and "sectors" in c.state.options
        assert not view.show_error.called
    finally:
        c.session.close()


def test_two_singular_vertices_placed_by_dragging_each_and_saved(qtbot, view, tmp_path):
    """'Sectors around two singular vertices': two spheres to drag before any run; dragging
    each onto a hill top remeshes around both (a chain, solver.pq.chain); undo takes the last
    move back; the project keeps the chain."""
    from resources.designs import TWIN_CENTRES, twin_designs
    from resources.make_examples import write_obj

    path = tmp_path / "twin_hills.obj"
    write_obj(path, twin_designs()["twin hills"])
    c = make_pq(view)
    try:
        with qtbot.waitSignal(c.analysed, timeout=TIMEOUT):
            assert c.session.open_surface(path)
        assert c.set_options({"sector_layout": "chain", "edge_length": 2.4})
        centres = view.show_sectors.call_args.args[0]
        assert np.asarray(centres).shape == (2, 3)  # two spheres, on the design
        first = (TWIN_CENTRES[0][0], TWIN_CENTRES[0][1], 0.0)
        report = _ran(qtbot, c, first)  # the left sphere (index 0) onto the left hill
        assert isinstance(report, dict), report
        placed = c.state.options["singularity"]
        assert placed[0] == list(TWIN_CENTRES[0]) and len(placed) == 2
        first_record = dict(c.state.options["sectors"])
        out: list = []
        c.solved.connect(out.append)
        c.runFailed.connect(out.append)
        assert c.move_singularity((TWIN_CENTRES[1][0], TWIN_CENTRES[1][1], 0.0), index=1)
        qtbot.waitUntil(lambda: bool(out), timeout=RUN_TIMEOUT)
        report = out[0]
        assert isinstance(report, dict), report
        assert c.state.options["singularity"] == [list(p) for p in TWIN_CENTRES]
        record = c.state.options["sectors"]
        assert record["kind"] == "chain" and np.allclose(record["centres"][0], TWIN_CENTRES[0])
        sectors = report["sectors"]
        assert (
            sectors["kind"] == "chain"
            and len([s for s in sectors["singularities"] if s["centre"]]) == 2
        )
        assert report["delta_f_max"] <= 1e-3 and report["delta_P_constrained_max"] <= 1e-3
        assert report["quads"] > 100 and report["flipped_faces"] == 0
        centres, rays = view.show_sectors.call_args.args
        assert np.asarray(centres).shape == (2, 3) and len(rays) > 4
        groups = np.asarray(view.show_sectors.call_args.kwargs["groups"])
        assert len(np.unique(groups)) == len(sectors["regions"])
        # undo takes the second move back, to the first one's chain
        c.session.undo()
        assert c.state.options["singularity"] == placed
        assert c.state.options["sectors"] == first_record
        # saved and reopened with its chain and its pieces
        _saved_and_reopened(qtbot, c, tmp_path / "twin.plproj")
        assert c.state.options["sectors"]["kind"] == "chain"
        assert np.asarray(view.show_sectors.call_args.args[0]).shape == (2, 3)
    finally:
        c.session.close()
