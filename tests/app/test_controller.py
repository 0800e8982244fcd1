"""The controller and its worker, with a ``MagicMock(spec=View)`` for the window (STYLE.md).

The jobs run on a real ``QThread`` (pytest-qt's event loop delivers their signals); the
figures checked are those of Sec. 5.2 (δ_f, δ_P, distance to the reference).
"""

from __future__ import annotations

import math
import threading
import time
import zipfile
from unittest.mock import MagicMock

import numpy as np
import pytest

from app.gui.pq.controller import (
    MODES,
    Analysis,
    Controller,
    RunRequest,
    Solved,
    Stage,
    View,
    run_pipeline,
)
from app.gui.worker import Runner
from app.project.autosave import find_recovery
from app.project.files import load_project
from app.project.state import ProjectState
from solver.core.problem import Weights
from tests.app.mode_samples import pp90_state

TIMEOUT = 60_000


@pytest.fixture
def view():
    v = MagicMock(spec=View)
    v.camera.return_value = None
    v.ask.return_value = False
    return v


@pytest.fixture
def controller(qtbot, view):
    c = Controller(view, autosave_ms=0)
    yield c
    c.close()


@pytest.fixture
def wave(qtbot, controller):
    """The wave example, analysed."""
    with qtbot.waitSignal(controller.analysed, timeout=TIMEOUT):
        assert controller.open_example("wave")
    return controller


def errors(view) -> list[str]:
    return [" ".join(map(str, c.args)) for c in view.show_error.call_args_list]


# ------------------------------------------------------------------------------ runner


def slow_job(n, *, delay=0.01, started=None, closed=None, result="done"):
    def job():
        if started is not None:
            started.set()
        try:
            for k in range(n):
                time.sleep(delay)
                yield k
        except GeneratorExit:
            if closed is not None:
                closed.set()
            raise
        return result

    return job


def test_runner_limits_progress_rate_and_sends_the_last_item(qtbot):
    runner = Runner(max_rate=30.0, throttled=(int,))
    got = []
    runner.progress.connect(lambda kind, item: got.append(item))
    t0 = time.monotonic()
    with qtbot.waitSignal(runner.done, timeout=TIMEOUT) as done:
        runner.start("count", slow_job(300, delay=0.001))
    elapsed = time.monotonic() - t0
    assert done.args == ["count", "done"]
    assert got[-1] == 299  # the held-back last item is sent before the result
    assert got == sorted(got)
    assert len(got) <= 30.0 * elapsed + 2 < 300
    assert runner.wait(5)


def test_runner_restart_cancels_the_old_job_and_drops_its_signals(qtbot):
    runner = Runner(throttled=())
    items, done = [], []
    runner.item.connect(lambda kind, item: items.append((kind, item)))
    runner.done.connect(lambda kind, result: done.append((kind, result)))
    started, closed = threading.Event(), threading.Event()
    first = runner.start("a", slow_job(10_000, started=started, closed=closed, result="old"))
    assert started.wait(10)
    second = runner.start("b", slow_job(3, result="new"))
    assert second == first + 1 and runner.generation == second
    qtbot.waitUntil(lambda: bool(done), timeout=TIMEOUT)
    assert closed.is_set(), "the old generator was not closed"
    assert done == [("b", "new")]
    assert ("b", 2) in items
    late = [item for kind, item in items if kind == "a" and item > 50]
    assert not late  # nothing of the old job after the restart
    qtbot.waitUntil(lambda: not runner.is_busy(), timeout=TIMEOUT)


def test_runner_stop_closes_the_generator_between_items(qtbot):
    runner = Runner(throttled=())
    started, closed = threading.Event(), threading.Event()
    runner.start("slow", slow_job(100_000, delay=0.005, started=started, closed=closed))
    assert started.wait(10)
    t0 = time.monotonic()
    with qtbot.waitSignal(runner.stopped, timeout=TIMEOUT) as stopped:
        assert runner.cancel()
    assert stopped.args == ["slow"]
    assert closed.is_set() and time.monotonic() - t0 < 2.0
    qtbot.waitUntil(lambda: not runner.is_busy(), timeout=TIMEOUT)


def test_runner_reports_a_failure_with_its_traceback(qtbot):
    def job():
        yield 1
        raise ValueError("broken on purpose")

    runner = Runner(throttled=())
    with qtbot.waitSignal(runner.error, timeout=TIMEOUT) as error:
        runner.start("bad", job)
    kind, failure = error.args
    assert kind == "bad" and isinstance(failure.error, ValueError)
    assert "broken on purpose" in failure.traceback
    qtbot.waitUntil(lambda: not runner.is_busy(), timeout=TIMEOUT)


def test_runner_shutdown_interrupts_and_waits(qtbot):
    runner = Runner(throttled=())
    started, closed = threading.Event(), threading.Event()
    runner.start("slow", slow_job(100_000, started=started, closed=closed))
    assert started.wait(10)
    assert runner.shutdown(timeout=10)
    assert closed.is_set() and not runner.is_busy()
    with pytest.raises(RuntimeError):
        runner.start("late", slow_job(1))


# ---------------------------------------------------------------- the pure pipeline


def test_run_pipeline_yields_the_stages_in_order_and_meets_the_tolerances():
    from app.io.surfaces import load_surface
    from resources import example_path

    surface = load_surface(example_path("dome"))
    request = RunRequest(
        surface=surface,
        auto_planes=12,
        remesh=True,
        weights=Weights(**{k: v for k, v in MODES["pq"].default_weights.items()}),
        iterations=6,
    )
    gen = run_pipeline(request, MODES["pq"])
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
    assert report["delta_f_max"] < 1e-3 and report["delta_P_max"] < 1e-3
    assert report["distance_mean_over_diagonal"] < 5e-3
    assert report["flipped_faces"] == 0 and report["planes"] >= 10


def test_run_pipeline_without_planes_or_mesh_is_refused():
    from app.io.surfaces import load_surface
    from resources import example_path
    from solver.core.errors import InputError

    surface = load_surface(example_path("dome"))
    with pytest.raises(InputError, match="no planes"):
        next(run_pipeline(RunRequest(surface=surface, remesh=True), MODES["pq"]))
    with pytest.raises(InputError, match="no quad mesh"):
        next(run_pipeline(RunRequest(surface=surface), MODES["pq"]))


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
    assert c.undo_stack.count() == 1


def test_a_plane_that_misses_the_surface_is_refused_with_a_message(wave, view):
    c = wave
    before = list(c.state.picks)
    assert not c.set_picks([(0.0, 0.0), (500.0, 0.0)])
    assert "misses the surface" in errors(view)[-1] and "plane 2" in errors(view)[-1]
    assert c.state.picks == before and c.undo_stack.count() == 0
    view.show_picks.assert_called_with(before)  # the widgets are put back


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
    assert report["delta_f_max"] < 1e-3 and report["delta_P_max"] < 1e-3
    assert report["distance_mean_over_diagonal"] < 5e-3
    mesh = c.state.mesh
    assert mesh is not None and mesh.faces.shape[1] == 4 and mesh.grid_ij is not None
    # the committed mesh is the one the report describes
    from solver.core.metrics import face_planarity

    assert face_planarity(mesh.vertices, mesh.faces).max() == pytest.approx(report["delta_f_max"])
    assert c.state.history[-1]["status"] in ("converged", "max_iterations")
    assert not c.stale and view.show_mesh.call_args.kwargs["live"] is False
    assert view.show_progress.called and view.show_history.called
    assert c.undo_stack.count() == 2  # the planes, then the run
    c.undo()
    assert c.state.mesh is None and c.stale
    c.redo()
    assert c.state.mesh == mesh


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
    # the stopped run left the last accepted iterate, on the remeshed grid's topology
    assert mesh.vertices.shape == (mesh.grid_ij.shape[0], 3)
    assert np.isfinite(mesh.vertices).all()
    assert c.state.history[-1]["status"] == "cancelled"
    assert 1 <= c.state.history[-1]["iterations"] < 500
    assert not c.stale and c._quad.n_vertices == mesh.vertices.shape[0]
    assert not view.show_error.called
    # and the stopped state is one undoable step, like a finished run
    assert c.undo_stack.text(c.undo_stack.count() - 1) == "Remesh and optimise"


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
    c.undo()
    assert np.array_equal(c.state.mesh.vertices, v0)


def test_save_and_reopen_gives_the_identical_project(qtbot, wave, view, tmp_path):
    c = wave
    c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT):
        c.run()
    c.toggle_fixed(3)
    path = tmp_path / "roof.plproj"
    assert c.save(path) and not c.dirty
    saved = c.state.copy()
    with qtbot.waitSignal(c.analysed, timeout=TIMEOUT):
        assert c.open_project(path)
    assert c.state == saved and c.path == path and not c.stale
    assert load_project(path) == saved


def test_a_damaged_project_gives_a_message_and_changes_nothing(wave, view, tmp_path):
    c = wave
    c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    before = c.state.copy()
    bad = tmp_path / "damaged.plproj"
    bad.write_bytes(b"PK\x03\x04 this is not a zip file")
    assert not c.open_project(bad)
    assert "Cannot open the project" in errors(view)[-1] and "damaged.plproj" in errors(view)[-1]
    newer = tmp_path / "newer.plproj"
    with zipfile.ZipFile(newer, "w") as z:
        z.writestr("project.json", '{"format": "planarlines-project", "schema_version": 999}')
        z.writestr("arrays.npz", b"")
    assert not c.open_project(newer)
    assert "newer.plproj" in errors(view)[-1]
    assert c.state == before and c.path is None


def test_a_broken_surface_file_gives_a_message(controller, view, tmp_path):
    bad = tmp_path / "roof.obj"
    bad.write_text("v 0 0 0\nv 1 0\nf 1 2 3\n")
    assert not controller.open_surface(bad)
    assert "roof.obj" in errors(view)[-1]
    assert controller.surface is None and controller.state == ProjectState()


def test_autosave_writes_unsaved_work_and_recovery_finds_it(qtbot, wave, view):
    c = wave
    c.set_picks([(-12.0, 1.5), (12.0, 1.6)])
    assert c.dirty
    path = c.autosave()
    assert path is not None and path.exists()
    found = find_recovery()
    assert [r.path for r in found] == [path]
    recovered = Controller(MagicMock(spec=View), autosave_ms=0)
    try:
        with qtbot.waitSignal(recovered.analysed, timeout=TIMEOUT):
            assert recovered.recover(found[0])
        assert recovered.state.picks == c.state.picks and recovered.dirty
    finally:
        recovered.close()
    c.close()  # still dirty: the autosave stays for the next start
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
    steps = c.undo_stack.count()
    view.show_report.reset_mock()
    for dz in (0.3, 0.6, 0.9):  # each drag event restarts the preview; the last one wins
        c.drag_handle(centre, v0[centre] + [0.0, 0.0, dz])
    with qtbot.waitSignal(c.runner.done, timeout=TIMEOUT) as done:
        pass
    kind, solved = done.args
    assert kind == "live"
    moved = solved.result.vertices[centre]
    assert moved[2] - v0[centre, 2] > 0.45  # pulled toward the newest target (0.9 up)
    assert np.array_equal(c.state.mesh.vertices, v0) and c.undo_stack.count() == steps
    assert view.show_report.called  # the preview's figures are shown


def test_free_planes_may_tilt(qtbot, wave, view):
    c = wave
    c.set_options({"plane_mode": "free"})
    c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT) as solved:
        c.run()
    assert solved.args[0]["delta_P_max"] < 1e-3
    c.set_options({"plane_mode": "horizontal"})
    assert not c.run()
    assert "vertical" in errors(view)[-1] and "horizontal" in errors(view)[-1]


def test_exports_write_the_mesh_and_the_planar_polylines(qtbot, wave, view, tmp_path):
    import json

    from app.io.results import read_quad_mesh
    from solver.core.metrics import polyline_planarity

    c = wave
    assert not c.export_mesh(tmp_path / "none.obj")  # nothing to export yet
    assert "no quad mesh" in errors(view)[-1]
    c.set_picks([(-15.0, math.pi / 2), (15.0, math.pi / 2)])
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT):
        c.run()
    assert c.export_mesh(tmp_path / "roof.obj")
    mesh = read_quad_mesh(tmp_path / "roof.obj")
    assert np.allclose(mesh.vertices, c.state.mesh.vertices, atol=1e-9)
    assert np.array_equal(mesh.faces, c.state.mesh.faces)
    assert c.export_polylines(tmp_path / "lines.json")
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


# ---------------------------------------------------------------- the panel modes' states


def _pp90_like_state(k: int) -> dict:
    """A PP+90° state (app/mode_states.py's layout) with ``k`` fixed vertices."""
    state = pp90_state(np.random.default_rng(k), fixed=range(k))
    state["note"] = f"{k} fixed"  # an entry the check does not know is kept
    return state


def _shown_modes(view) -> dict:
    return view.show_mode_states.call_args.args[0]


def test_a_mode_step_is_undoable_and_makes_the_project_dirty(controller, view):
    from app.project.state import same_mode_states

    c = controller
    assert not c.dirty
    assert c.record_mode_state("pp90", _pp90_like_state(2), "Fix vertex 1")
    assert c.dirty and c.undo_stack.undoText() == "Fix vertex 1"
    # the same state again is no step
    assert not c.record_mode_state("pp90", _pp90_like_state(2), "Fix vertex 1")
    assert c.record_mode_state("pp90", _pp90_like_state(3), "Fix vertex 2")
    assert c.undo_stack.count() == 2
    c.undo()
    assert same_mode_states(c.state.modes["pp90"], _pp90_like_state(2))
    assert same_mode_states(_shown_modes(view)["pp90"], _pp90_like_state(2))
    c.undo()
    assert c.state.modes == {} and _shown_modes(view) == {} and not c.dirty
    c.redo()
    c.redo()
    assert same_mode_states(c.state.modes["pp90"], _pp90_like_state(3))
    with pytest.raises(ValueError, match="has no panel"):
        c.record_mode_state("pq", {}, "x")
    assert c.state.modes["pp90"]["note"] == "3 fixed"


def test_the_state_recorded_is_a_copy(controller):
    state = _pp90_like_state(2)
    controller.record_mode_state("pp90", state, "Fix")
    state["fixed"][0] = 99  # the panel changing its arrays later changes nothing recorded
    assert controller.state.modes["pp90"]["fixed"].tolist() == [0, 1]


def test_a_mode_step_during_an_open_step_stays_separate(controller):
    """A panel step while a P+PQ step is open (a run) is not swallowed by it."""
    c = controller
    c._begin("Run")  # what run() does before the job starts
    c.state.weights = {**c.state.weights, "pp": 3.0}
    c.record_mode_state("funicular", {"supports": np.array([1, 2])}, "Toggle support")
    c._end()  # the run ends
    assert [c.undo_stack.text(k) for k in range(c.undo_stack.count())] == [
        "Toggle support",
        "Run",
    ]
    before = dict(c.undo_stack.command(0).before.weights)
    c.undo()  # the run: its weights go, the support stays
    assert c.state.weights == before and "funicular" in c.state.modes
    c.undo()  # the support: the weights stay as they were before the run
    assert c.state.modes == {} and c.state.weights == before
    c.redo()
    c.redo()
    assert c.state.weights["pp"] == 3.0 and "funicular" in c.state.modes


def test_mode_switches_merge_and_undo_shows_the_mode_again(controller, view):
    c = controller
    c.set_design_mode("funicular")
    assert c.state.options["mode"] == "funicular" and c.dirty
    c.set_design_mode("pp90")
    assert c.undo_stack.count() == 1
    assert c.undo_stack.undoText() == "Switch to the PP+90° mode"
    c.set_design_mode("pq")
    assert c.undo_stack.count() == 0 and not c.dirty
    c.set_design_mode("pp90")
    c.undo()
    assert c.state.options["mode"] == "pq"
    view.show_design_mode.assert_called_with("pq")
    with pytest.raises(ValueError, match="unknown mode"):
        c.set_design_mode("dome")


def test_modes_are_saved_and_opening_restores_them_and_the_mode(controller, view, tmp_path):
    c = controller
    c.set_design_mode("pp90")
    c.record_mode_state("pp90", _pp90_like_state(4), "Fix")
    path = tmp_path / "modes.plproj"
    assert c.save(path)
    saved = c.state.copy()
    c.new_project()  # the panels start afresh, in the mode chosen
    assert c.state.modes == {} and c.state.options["mode"] == "pp90"
    assert _shown_modes(view) == {}
    view.show_design_mode.reset_mock()
    c.set_design_mode("pq")
    assert c.open_project(path)
    assert c.state == saved and not c.dirty
    mesh, saved_mesh = c.state.modes["pp90"]["mesh"], saved.modes["pp90"]["mesh"]
    assert mesh["vertices"].tobytes() == saved_mesh["vertices"].tobytes()
    view.show_design_mode.assert_called_with("pp90")
    assert _shown_modes(view)["pp90"]["note"] == "4 fixed"


def test_autosave_covers_the_panel_modes(controller):
    """A funicular or PP+90° design needs no reference surface: it is autosaved anyway."""
    c = controller
    assert c.surface is None and c.autosave() is None
    c.record_mode_state("pp90", _pp90_like_state(2), "Fix vertex 1")
    path = c.autosave()
    assert path is not None
    assert load_project(path) == c.state
