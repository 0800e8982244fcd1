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
