"""The P+PQ controller and its jobs, with a ``MagicMock(spec=PQView)`` for its panel.

The jobs run in the real child process of the window's worker (pytest-qt's event loop delivers
their signals); the figures checked are those of Sec. 5.2 (δ_f, δ_P, distance to the reference).
"""

from __future__ import annotations

import math
import zipfile
from unittest.mock import MagicMock

import numpy as np
import pytest

from app.gui.pq.controller import PQController
from app.gui.pq.view import PQView
from app.gui.session import Session, SessionView
from app.jobs.pq import PQJob, Solved
from app.project.autosave import find_recovery
from app.project.files import load_project
from app.project.state import ProjectState
from solver.core.stages import Stage
from solver.pq.pipeline import Analysis, PlaneSpec, RationalizeOptions

TIMEOUT = 60_000


def make_pq(view) -> PQController:
    """A P+PQ controller on a session of its own (its window a ``MagicMock``)."""
    window = MagicMock(spec=SessionView)
    window.camera.return_value = None
    session = Session(window, autosave_ms=0)
    controller = PQController(session, view)
    session.add(controller)
    return controller


@pytest.fixture
def view():
    return MagicMock(spec=PQView)


@pytest.fixture
def controller(qtbot, view):
    c = make_pq(view)
    yield c
    c.session.close()


@pytest.fixture
def wave(qtbot, controller):
    """The wave example, analysed."""
    with qtbot.waitSignal(controller.analysed, timeout=TIMEOUT):
        assert controller.session.open_example("wave")
    return controller


def errors(view) -> list[str]:
    return [" ".join(map(str, c.args)) for c in view.show_error.call_args_list]


# ---------------------------------------------------------------- the pure pipeline


def test_the_job_yields_the_stages_in_order_and_meets_the_tolerances():
    from app.io.surfaces import load_surface
    from resources import example_path

    surface = load_surface(example_path("dome"))
    options = RationalizeOptions(
        planes=PlaneSpec(auto=12), iterations=6, asymptotic=True, best_effort_auto=True
    )
    gen = PQJob(surface=surface, options=options)()
    kinds = []
    try:
        while True:
            item = next(gen)
            kinds.append(item.name if isinstance(item, Stage) else type(item).__name__)
    except StopIteration as stop:
        solved = stop.value
    assert kinds[:3] == ["curvature", "quality", "asymptotic"]
    assert kinds.index("Analysis") < kinds.index("FamilyChosen") < kinds.index("Remeshed")
    assert kinds.index("Remeshed") < kinds.index("optimize") < kinds.index("Progress")
    assert isinstance(solved, Solved)
    report = solved.report
    # a dome takes planar quads easily (Sec. 5.2 targets: δ_f, δ_P < 1e-3)
    assert report["delta_f_max"] < 1e-3 and report["delta_P_constrained_max"] < 1e-3
    assert report["distance_mean_over_diagonal"] < 5e-3
    assert report["flipped_faces"] == 0 and len(report["planes"]) >= 10


def test_a_job_without_planes_or_mesh_is_refused():
    from app.io.surfaces import load_surface
    from resources import example_path
    from solver.core.errors import InputError

    surface = load_surface(example_path("dome"))
    with pytest.raises(InputError, match="no planes"):
        next(PQJob(surface=surface, options=RationalizeOptions())())


# ------------------------------------------------------------------------ controller


def test_open_example_shows_the_analysis(wave, view):
    c = wave
    assert isinstance(c.analysis, Analysis)
    d, theta, values = view.show_quality_map.call_args.args
    assert values.shape == (theta.size, d.size)
    # the wave has negative curvature: the asymptotic net has curves of both families
    first, second = view.show_asymptotic.call_args.args
    assert len(first) > 0 and len(second) > 0
    kwargs = view.show_reference.call_args.kwargs
    assert kwargs["gaussian"] is not None and np.nanmin(kwargs["gaussian"]) < 0
    assert not view.show_error.called
    # the status bar no longer says the last stage ("Tracing the asymptotic curves")
    assert "ready" in view.show_status.call_args.args[0]


def test_picks_interpolate_a_family_through_them(wave, view):
    c = wave
    picks = [(-10.0, math.radians(85.0)), (10.0, math.radians(95.0))]
    assert c.set_picks(picks)
    assert c.state.picks == picks
    family = c.family
    assert len(family) == c.state.options["n_planes"] == 16
    d, theta = family.d_theta(c.surface.centroid)
    # the family runs from one pick to the other (in either order) and contains both
    ends = sorted([(d[0], theta[0]), (d[-1], theta[-1])])
    assert np.allclose(ends, sorted(picks), atol=1e-6)
    assert np.all(np.diff(d) * np.sign(d[-1] - d[0]) > 0)  # in order along the family
    assert len(c.state.plane_family) == 16 and c.stale
    assert view.show_family.call_args.kwargs["d"] is not None
    assert c.session.undo_stack.count() == 1


def test_a_plane_that_misses_the_surface_is_refused_with_a_message(wave, view):
    c = wave
    before = list(c.state.picks)
    assert not c.set_picks([(0.0, 0.0), (500.0, 0.0)])
    assert "misses the surface" in errors(view)[-1] and "plane 2" in errors(view)[-1]
    assert c.state.picks == before and c.session.undo_stack.count() == 0
    view.show_picks.assert_called_with(before)  # the widgets are put back


def test_a_million_picks_are_refused_before_anything_is_computed(wave, view):
    c = wave
    before = list(c.state.picks)
    picks = [(0.1 * (k % 100) - 5.0, math.radians(90.0)) for k in range(1_000_000)]
    assert not c.set_picks(picks)
    assert "1,000,000 picks" in errors(view)[-1] and "1,000" in errors(view)[-1]
    assert c.state.picks == before and c.session.undo_stack.count() == 0
    c.preview_picks(picks)  # a drag with as many draws nothing and computes nothing
    view.show_family.assert_not_called()


def test_an_edge_length_that_would_freeze_the_window_is_refused(wave, view):
    """1 mm on the 30 m wave would be ~10^8 vertices: the options dialog says so, with the
    least edge length that fits, and Run refuses the same options from a project."""
    c = wave
    before = dict(c.state.options)
    assert not c.set_options({"edge_length": 0.001})
    message = errors(view)[-1]
    assert "too large" in message and "vertices" in message and "or more" in message
    assert c.state.options == before
    least = float(message.split("use an edge length of ")[1].split(" m")[0])
    assert c.set_options({"edge_length": least})  # the edge length the message names fits
    c.state.options = {**before, "edge_length": 0.001}  # as a project file could hold it
    assert not c.run()
    assert "too large" in errors(view)[-1]


def test_weights_all_zero_are_refused(wave, view):
    c = wave
    before = dict(c.state.weights)
    assert not c.set_weights({k: 0.0 for k in c.state.weights})
    assert "All weights are zero" in errors(view)[-1]
    assert c.state.weights == before
    view.show_weights.assert_called_with(before)


def test_run_commits_a_mesh_that_meets_the_tolerances_and_undo_takes_it_back(qtbot, wave, view):
    c = wave
    assert c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT) as solved:
        assert c.run()
    report = solved.args[0]
    assert report["delta_f_max"] < 1e-3 and report["delta_P_constrained_max"] < 1e-3
    assert report["distance_mean_over_diagonal"] < 5e-3
    mesh = c.state.mesh
    assert mesh is not None and mesh.faces.shape[1] == 4
    # the wave is a roof: its mesh is cut to its outline and covers it, polygons and all
    assert mesh.trim is not None and report["boundary"]["trimmed"]
    assert abs(report["area_covered"] - 1.0) < 0.02
    assert view.show_mesh.call_args.kwargs["polygons"] == c._quad.polygons
    view.show_outline.assert_called()
    # the committed mesh is the one the report describes
    from solver.core.metrics import face_planarity

    assert face_planarity(mesh.vertices, mesh.faces).max() == pytest.approx(report["delta_f_max"])
    assert c.state.history[-1]["status"] in ("converged", "max_iterations")
    assert not c.stale and view.show_mesh.call_args.kwargs["live"] is False
    assert view.show_progress.called and view.show_history.called
    assert c.session.undo_stack.count() == 2  # the planes, then the run
    c.session.undo()
    assert c.state.mesh is None and c.stale
    c.session.redo()
    assert c.state.mesh == mesh


def test_a_mesh_that_no_longer_follows_the_inputs_is_marked_out_of_date(qtbot, wave, view):
    """After a run, 10 -> 40 planes or another edge length marks the result out of date
    (the panel says what changed); undo or a new run makes it current again."""
    c = wave
    assert c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT):
        assert c.run()
    assert view.show_outdated.call_args.args == (None,)
    assert c.set_options({"n_planes": 40})
    reason = view.show_outdated.call_args.args[0]
    assert reason and "planes" in reason and c.stale
    c.session.undo()
    assert view.show_outdated.call_args.args == (None,) and not c.stale
    assert c.set_options({"edge_length": c.surface.bbox_diagonal / 30})
    assert view.show_outdated.call_args.args[0]
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT):
        assert c.run()
    assert view.show_outdated.call_args.args == (None,)


def test_stop_mid_run_keeps_a_consistent_state(qtbot, wave, view):
    c = wave
    c.set_options({"iterations": 500, "edge_length": c.surface.bbox_diagonal / 60})
    c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    progress = []
    c.runner.progress.connect(lambda kind, item: progress.append(item))
    c.run()
    qtbot.waitUntil(lambda: len(progress) >= 2, timeout=TIMEOUT)
    with qtbot.waitSignal(c.runStopped, timeout=TIMEOUT):
        c.stop()
    qtbot.waitUntil(lambda: not c.runner.is_busy(), timeout=TIMEOUT)
    mesh = c.state.mesh
    assert mesh is not None
    # the stopped run left the last accepted iterate, on the trimmed mesh's topology
    assert mesh.trim is not None and mesh.trim.largest_vertex() < mesh.vertices.shape[0]
    assert np.isfinite(mesh.vertices).all()
    assert c.state.history[-1]["status"] == "cancelled"
    assert 1 <= c.state.history[-1]["iterations"] < 500
    assert not c.stale and c._quad.n_vertices == mesh.vertices.shape[0]
    assert not view.show_error.called
    # and the stopped state is one undoable step, like a finished run
    assert c.session.undo_stack.text(c.session.undo_stack.count() - 1) == "Remesh and optimise"


def test_fixed_vertices_stay_and_a_handle_pulls_its_vertex(qtbot, wave, view):
    c = wave
    c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT):
        c.run()
    v0 = c.state.mesh.vertices.copy()
    centre = int(np.argmin(np.linalg.norm(v0 - v0.mean(axis=0), axis=1)))
    corner = int(np.argmin(v0[:, 0] + v0[:, 1]))
    c.toggle_fixed(corner)
    assert c.state.fixed.tolist() == [corner]
    c.toggle_handle(centre)
    assert list(c.state.handles) == [centre]
    target = v0[centre] + np.array([0.0, 0.0, 1.0])
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT):
        c.release_handle(centre, target)
    v1 = c.state.mesh.vertices
    assert np.array_equal(v1[corner], v0[corner])  # fixed means fixed
    # the handle vertex moved most of the way to its target, the mesh followed it
    assert np.linalg.norm(v1[centre] - target) < 0.5 * np.linalg.norm(v0[centre] - target)
    assert np.linalg.norm(v1 - v0, axis=1).max() > 0.5
    c.session.undo()
    assert np.array_equal(c.state.mesh.vertices, v0)


def test_save_and_reopen_gives_the_identical_project(qtbot, wave, view, tmp_path):
    c = wave
    c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT):
        c.run()
    c.toggle_fixed(3)
    path = tmp_path / "roof.plproj"
    assert c.session.save(path) and not c.session.dirty
    saved = c.state.copy()
    with qtbot.waitSignal(c.analysed, timeout=TIMEOUT):
        assert c.session.open_project(path)
    assert c.state == saved and c.session.path == path and not c.stale
    assert load_project(path) == saved


def test_a_damaged_project_gives_a_message_and_changes_nothing(wave, view, tmp_path):
    c = wave
    c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    before = c.state.copy()
    bad = tmp_path / "damaged.plproj"
    bad.write_bytes(b"PK\x03\x04 this is not a zip file")
    assert not c.session.open_project(bad)
    assert (
        "Cannot open the project" in errors(c.session.view)[-1]
        and "damaged.plproj" in errors(c.session.view)[-1]
    )
    newer = tmp_path / "newer.plproj"
    with zipfile.ZipFile(newer, "w") as z:
        z.writestr("project.json", '{"format": "planarlines-project", "schema_version": 999}')
        z.writestr("arrays.npz", b"")
    assert not c.session.open_project(newer)
    assert "newer.plproj" in errors(c.session.view)[-1]
    assert c.state == before and c.session.path is None


def test_a_broken_surface_file_gives_a_message(controller, view, tmp_path):
    c = controller
    bad = tmp_path / "roof.obj"
    bad.write_text("v 0 0 0\nv 1 0\nf 1 2 3\n")
    assert not controller.session.open_surface(bad)
    assert "roof.obj" in errors(c.session.view)[-1]
    assert controller.surface is None and controller.state == ProjectState()


def test_autosave_writes_unsaved_work_and_recovery_finds_it(qtbot, wave, view):
    c = wave
    c.set_picks([(-12.0, 1.5), (12.0, 1.6)])
    assert c.session.dirty
    path = c.session.autosave()
    assert path is not None and path.exists()
    found = find_recovery()
    assert [r.path for r in found] == [path]
    recovered = make_pq(MagicMock(spec=PQView))
    try:
        with qtbot.waitSignal(recovered.analysed, timeout=TIMEOUT):
            assert recovered.session.recover(found[0])
        assert recovered.state.picks == c.state.picks and recovered.session.dirty
    finally:
        recovered.session.close()
    c.session.close()  # still dirty: the autosave stays for the next start
    assert find_recovery()


def test_items_of_a_run_reach_the_view_in_order(qtbot, wave, view):
    c = wave
    c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    seen = []
    c.runner.item.connect(lambda kind, item: seen.append(type(item).__name__))
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT):
        c.run()
    assert "Remeshed" in seen and "FamilyChosen" not in seen  # the picks were used
    stages = [c.args[0] for c in view.show_stage.call_args_list]
    assert any(s.startswith("Conjugate field") for s in stages)
    assert any(s.startswith("Optimising") for s in stages)


def test_a_handle_drag_previews_live_and_commits_nothing(qtbot, wave, view):
    c = wave
    c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT):
        c.run()
    v0 = c.state.mesh.vertices.copy()
    centre = int(np.argmin(np.linalg.norm(v0 - v0.mean(axis=0), axis=1)))
    c.toggle_handle(centre)
    steps = c.session.undo_stack.count()
    view.show_report.reset_mock()
    for dz in (0.3, 0.6, 0.9):  # each drag event restarts the preview; the last one wins
        c.drag_handle(centre, v0[centre] + [0.0, 0.0, dz])
    with qtbot.waitSignal(c.runner.done, timeout=TIMEOUT) as done:
        pass
    kind, solved = done.args
    assert kind == "live"
    moved = solved.result.vertices[centre]
    assert moved[2] - v0[centre, 2] > 0.45  # pulled toward the newest target (0.9 up)
    assert np.array_equal(c.state.mesh.vertices, v0) and c.session.undo_stack.count() == steps
    assert view.show_report.called  # the preview's figures are shown


def test_free_planes_may_tilt(qtbot, wave, view):
    c = wave
    c.set_options({"plane_mode": "free"})
    c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT) as solved:
        c.run()
    assert solved.args[0]["delta_P_constrained_max"] < 1e-3
    c.set_options({"plane_mode": "horizontal"})
    assert not c.run()
    assert "vertical" in errors(view)[-1] and "horizontal" in errors(view)[-1]


def test_exports_write_the_mesh_and_the_planar_polylines(qtbot, wave, view, tmp_path):
    import json

    from app.io.results import read_quad_mesh
    from solver.core.metrics import polyline_planarity

    c = wave
    assert not c.export("mesh", tmp_path / "none.obj")  # nothing to export yet
    assert "no quad mesh" in errors(view)[-1]
    c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT):
        c.run()
    assert c.export("mesh", tmp_path / "roof.obj")
    mesh = read_quad_mesh(tmp_path / "roof.obj", polygons=True)
    assert np.allclose(mesh.vertices, c.state.mesh.vertices, atol=1e-9)
    assert np.array_equal(mesh.faces, c.state.mesh.faces)
    assert c.export("polylines", tmp_path / "lines.json")
    doc = json.loads((tmp_path / "lines.json").read_text())
    u = next(f for f in doc["families"] if f["name"] == "U")
    with_planes = [p for p in u["polylines"] if "plane" in p]
    assert len(with_planes) >= 10
    v = c.state.mesh.vertices
    # every exported polyline lies in the plane it is exported with
    for p in with_planes:
        n, o = np.array(p["plane"]["normal"]), p["plane"]["offset"]
        assert np.abs(v[p["vertices"]] @ n - o).max() < 1e-3 * c.surface.bbox_diagonal
    assert polyline_planarity(v, [p["vertices"] for p in with_planes]).max() < 1e-3


def test_the_window_and_the_command_run_one_pipeline_to_the_same_mesh(qtbot, controller, tmp_path):
    """The same project through the window's job and through ``planarlines rationalize``."""
    import json

    from app.io.result_folder import load_result
    from app.main import main
    from app.project.meshes import quad_mesh
    from resources import example_path

    c = controller
    with qtbot.waitSignal(c.analysed, timeout=TIMEOUT):
        assert c.session.open_example("dome")
    picks = [(-10.0, math.radians(30.0)), (10.0, math.radians(30.0))]
    assert c.set_options({"iterations": 6, "n_planes": 14})
    assert c.set_picks(picks)
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT) as solved:
        assert c.run()
    window_mesh = c.state.mesh
    planes = tmp_path / "planes.json"
    planes.write_text(
        json.dumps(
            {"planes": [{"d": d, "theta": math.degrees(t)} for d, t in picks], "n_planes": 14}
        )
    )
    out = tmp_path / "out"
    argv = ["rationalize", str(example_path("dome")), "--planes", str(planes)]
    assert main([*argv, "--iterations", "6", "--out", str(out)]) == 0
    command_mesh = load_result(out)  # quads and the boundary polygons
    window_faces = quad_mesh(window_mesh).face_lists()
    assert [f.tolist() for f in command_mesh.faces] == window_faces
    assert np.abs(command_mesh.vertices - window_mesh.vertices).max() < 1e-12
    report = json.loads((out / "report.json").read_text())
    # six weighted iterations (the cap) and the same constraint phase in both
    assert report["V"] == solved.args[0]["V"]
    assert report["iterations"] == solved.args[0]["iterations"]
    assert report["iterations"] - report["constraint_phase_iterations"] == 6
    assert report["delta_f_max"] == pytest.approx(solved.args[0]["delta_f_max"], rel=1e-9)


def test_automatic_planes_on_a_four_sided_roof_make_a_grid_from_wall_to_wall(qtbot, wave, view):
    """The wave example's plan is a rectangle and its best planes run along two walls: the
    window's Automatic planes build the grid from wall to wall (no polygon, the first and last
    planes on the walls x = ±16), the project holds it as the mesh, current, and Undo takes it
    back."""
    c = wave
    assert c.set_options({"n_planes": 16, "iterations": 6})
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT) as solved:
        c.auto_planes()
    report = solved.args[0]
    assert "conforming" in report["boundary"] and report["boundary"]["polygons"] == 0
    mesh = c.state.mesh
    assert mesh.trim is not None and len(mesh.trim.polygons()) == 0
    assert mesh.faces.shape[0] == report["quads"] == report["F"]
    x = mesh.vertices[:, 0]
    assert x.min() == pytest.approx(-16.0, abs=1e-2) and x.max() == pytest.approx(16.0, abs=1e-2)
    assert not c.stale
    # the family the map shows is the grid's: its end planes are the walls
    fam = c.family
    assert fam is not None and len(fam) == 16
    ends = np.abs(fam.offsets[[0, -1]])
    assert ends == pytest.approx([16.0, 16.0], abs=1e-2)
    c.session.undo_stack.undo()
    assert c.state.mesh is None or c.state.mesh.vertices.shape != mesh.vertices.shape
