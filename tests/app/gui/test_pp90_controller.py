"""The PP+90° controller against ``MagicMock(spec=PP90View)``: the edit's progress and Stop."""

from __future__ import annotations

from unittest.mock import MagicMock

import numpy as np
import pytest

from app.gui.pp90.controller import PP90Controller
from app.gui.pp90.view import PP90View
from app.gui.session import Session, SessionView

TIMEOUT = 60_000


@pytest.fixture
def controller(qtbot):
    window = MagicMock(spec=SessionView)
    window.camera.return_value = None
    session = Session(window, autosave_ms=0)
    c = PP90Controller(session, MagicMock(spec=PP90View))
    session.add(c)
    c.activate()
    yield c
    session.close()


def _pull_the_top(c):
    c.fix_bottom()
    v = c.mesh.vertices.copy()
    top = int(np.argmax(v[:, 2]))
    c.toggle_handle(top)
    c.handles[top] = v[top] + np.array([0.0, 0.0, 1.0])
    return v, top


def test_the_edit_shows_its_progress_per_iteration(qtbot, controller):
    c = controller
    _pull_the_top(c)
    c.set_options({"iterations": 6})
    with qtbot.waitSignal(c.edited, timeout=TIMEOUT) as edited:
        assert c.run()
    calls = c.view.show_progress.call_args_list
    iterations = [call.args[0] for call in calls]
    # rate-limited (at most 30 a second), in order, and the last iteration always arrives
    assert iterations == sorted(set(iterations)) and iterations[-1] == len(c.history) - 1
    assert all(call.args[1] == 6 for call in calls)
    assert set(calls[-1].args[2]) >= {"pp", "orth", "fair"}
    assert edited.args[0]["midline_deviation_mean"] < 1.0
    assert c.session.undo_stack.undoText() == "Run the edit"


def test_stop_ends_the_edit_between_iterations_and_keeps_the_last_iterate(qtbot, controller):
    c = controller
    v, top = _pull_the_top(c)
    c.set_options({"iterations": 100})  # far more than it takes to press Stop
    seen = []
    c.runner.progress.connect(lambda kind, item: seen.append(item.iteration))
    steps = c.session.undo_stack.count()
    assert c.run()
    qtbot.waitUntil(lambda: len(seen) >= 1, timeout=TIMEOUT)
    with qtbot.waitSignal(c.runner.stopped, timeout=TIMEOUT):
        c.stop()
    qtbot.waitUntil(lambda: not c.runner.is_busy(), timeout=TIMEOUT)
    assert 1 <= max(seen) < 100
    # the mesh of the last iteration shown is kept (a consistent PP+90° mesh), not a half step
    assert c.mesh.vertices.shape == v.shape and np.isfinite(c.mesh.vertices).all()
    assert not np.array_equal(c.mesh.vertices, v)
    assert np.array_equal(c.mesh.vertices[c.fixed], v[c.fixed])
    assert c.report is None  # no figures for an edit that did not finish
    assert c.session.undo_stack.count() == steps + 1
    message = c.view.show_status.call_args.args[0]
    assert message.startswith("Stopped after iteration")
    c.session.undo()
    assert np.array_equal(c.mesh.vertices, v)


def test_a_drawn_point_goes_into_the_nearest_segment_or_extends_the_nearest_end():
    from app.gui.pp90.controller import curve_insertion_index

    curve = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 1.0]])
    assert curve_insertion_index(curve, np.array([1.4, 0.2])) == 2  # between points 1 and 2
    assert curve_insertion_index(curve, np.array([0.3, -0.1])) == 1
    assert curve_insertion_index(curve, np.array([-0.5, 0.1])) == 0  # before the first point
    assert curve_insertion_index(curve, np.array([3.5, 1.6])) == 4  # after the last
    assert curve_insertion_index(curve[:1], np.array([5.0, 5.0])) == 1


def test_a_click_near_the_curve_inserts_there_and_a_collapse_is_named(controller):
    c = controller
    before = c.points.copy()
    i = before.shape[0] // 2
    middle = 0.5 * (before[i - 1] + before[i])  # on the segment from point i-1 to point i
    c.add_curve_point(*middle)
    assert c.points.shape[0] == before.shape[0] + 1
    assert np.allclose(c.points[i], middle) and np.allclose(c.points[i + 1 :], before[i:])
    # a point that bends the curve back (here (8, 14) above the default curve) leaves a
    # sliver of the surface: the status says so, and Undo takes the point back
    c.session.undo()
    assert np.allclose(c.points, before)
    u_before = c.wunderlich.report.u_max
    c.add_curve_point(8.0, 14.0)
    assert c.wunderlich.report.u_max < 0.25 * u_before
    assert "shortens the surface" in c.view.show_status.call_args.args[0]
    c.session.undo()
    assert np.allclose(c.points, before)
