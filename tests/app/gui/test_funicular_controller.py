"""The funicular controller against ``MagicMock(spec=FunicularView)``: steps, weights, states."""

from __future__ import annotations

from unittest.mock import MagicMock

import numpy as np
import pytest

from app.gui.funicular.controller import FunicularController
from app.gui.funicular.view import FunicularView
from app.gui.modes import inputs_digest
from app.gui.session import Session, SessionView
from app.project.mode_states import check_mode_state

TIMEOUT = 60_000


@pytest.fixture
def controller(qtbot):
    window = MagicMock(spec=SessionView)
    window.camera.return_value = None
    session = Session(window, autosave_ms=0)
    c = FunicularController(session, MagicMock(spec=FunicularView), isolation="thread")
    session.add(c)
    yield c
    session.close()


def _small_vault(c) -> None:
    for name, value in (("nx", 5), ("ny", 4), ("lx", 6.0), ("ly", 4.0), ("rise", 2.0)):
        c.set_parameter(name, value)
    c.set_parameter("n_planes", 4)
    c.set_parameter("iterations", 4)
    assert c.make_design()


def test_the_designers_weights_reach_the_job_even_when_they_equal_a_default(controller):
    c = controller
    c.activate()
    _small_vault(c)
    shown = dict(c.weights)
    assert shown["static"] > 0  # the route's defaults are shown
    jobs = []
    c.runner.start = lambda kind, job: jobs.append(job)
    # the designer moves a slider away and back: the value is theirs, though it is a default
    c.set_weights({**shown, "static": 20.0})
    c.set_weights({**shown, "static": shown["static"]})
    assert c.run()
    (job,) = jobs
    assert job.weight_overrides == {"static": shown["static"]}
    assert c.session.undo_stack.count() >= 3  # the design, then each weight change
    # the designer's terms stay theirs across a new design; the others follow its route
    c.set_parameter("design_kind", "corners")
    assert c.make_design()
    assert c.weights["static"] == shown["static"]


def test_ticking_pq_or_shell_on_corners_keeps_the_designers_weights(controller):
    """A route suggests its λ for the terms the designer left alone; the ones they set stay."""
    c = controller
    c.activate()
    _small_vault(c)
    c.set_weights({**c.weights, "fair": 0.7, "prox": 0.05})
    c.set_pq(True)
    assert c.weights["fair"] == 0.7 and c.weights["prox"] == 0.05 and c.weights["pq"] > 0
    c.set_parameter("design_kind", "corners")
    assert c.make_design()
    assert c.weights["fair"] == 0.7 and c.weights["prox"] == 0.05
    c.view.show_weights.assert_called_with(c.weights)  # the sliders show what the run uses


def test_a_state_keeps_the_designers_terms_and_an_old_state_derives_them(controller):
    c = controller
    c.activate()
    _small_vault(c)
    c.set_weights({**c.weights, "fair": 0.5})
    state = c.mode_state()
    check_mode_state("funicular", state)
    assert state["user_weights"] == {"fair": 0.5}
    c.set_mode_state(None)
    assert c.user_weights == {}
    c.set_mode_state(state)
    assert c.user_weights == {"fair": 0.5} and c.weights["fair"] == 0.5
    # a state saved before the designer's terms were kept: the terms off the route's defaults
    old = {k: v for k, v in state.items() if k != "user_weights"}
    c.set_mode_state(old)
    assert c.user_weights == {"fair": 0.5}


def test_a_run_records_one_step_and_shows_the_weights_it_used(qtbot, controller):
    c = controller
    c.activate()
    _small_vault(c)
    steps = c.session.undo_stack.count()
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT) as solved:
        assert c.run()
    report = solved.args[0]
    assert report["equilibrium_max_over_mean_load"] < 1e-3
    assert c.session.undo_stack.count() == steps + 1
    assert c.session.undo_stack.undoText() == "Run P+F"
    assert {k: c.weights[k] for k in report["weights"] if k in c.weights} == {
        k: v for k, v in report["weights"].items() if k in c.weights
    }
    shown = c.view.show_outcome.call_args.args[0]
    assert shown is c.outcome and np.isfinite(shown.forces).all()
    c.session.undo()
    assert c.outcome is None


def test_a_saved_outcome_cut_to_its_walls_is_checked_like_the_pq_trim():
    """The polygons and polylines of a funicular outcome cut to its walls are the project's
    TrimArrays: a state with them passes, one naming a vertex past the mesh or a polygon of
    two vertices is refused with the entry named."""
    from app.project.state import TRIM_ARRAYS
    from tests.app.gui.mode_samples import funicular_state

    state = funicular_state(np.random.default_rng(3))
    i64 = lambda *xs: np.array(xs, np.int64)  # noqa: E731
    trim = {
        "polygon_vertices": i64(2, 5, 8),
        "polygon_offsets": i64(0, 3),
        "line_vertices": i64(0, 1, 2, 0, 3, 6),
        "line_offsets": i64(0, 3, 6),
        "line_family": i64(0, 1),
        "line_index": i64(0, 0),
        "boundary": i64(2, 5, 8),
        "corners": i64(),
        "cuts": i64(),
    }
    assert set(trim) == set(TRIM_ARRAYS)
    state["outcome"].update(trim)
    check_mode_state("funicular", state)
    state["outcome"]["polygon_vertices"] = i64(2, 5, 9)
    with pytest.raises(ValueError, match=r"modes\.funicular\.outcome: the trim names vertex 9"):
        check_mode_state("funicular", state)
    state["outcome"]["polygon_vertices"] = i64(2, 5, 8)
    state["outcome"]["polygon_offsets"] = i64(0, 2, 3)
    with pytest.raises(ValueError, match=r"outcome: trim polygons need at least 3 vertices"):
        check_mode_state("funicular", state)


def test_a_result_is_marked_out_of_date_when_its_inputs_change_and_after_reopening(
    qtbot, controller
):
    c = controller
    c.activate()
    _small_vault(c)
    with qtbot.waitSignal(c.solved, timeout=TIMEOUT):
        assert c.run()
    assert c.outdated_reason() is None
    assert c.view.show_outdated.call_args.args == (None,)
    c.set_area_load(4.17)
    assert c.outdated_reason() == "the load changed since this result was made"
    assert c.view.show_outdated.call_args.args[0] == c.outdated_reason()
    c.set_parameter("n_planes", 5)
    c.toggle_support(int(np.setdiff1d(np.arange(c.design[0].shape[0]), c.supports)[0]))
    assert c.outdated_reason() == (
        "the supports, the load and the number of planes changed since this result was made"
    )
    # saved and reopened: the result still knows what it was made from
    state = c.mode_state()
    check_mode_state("funicular", state)
    c.set_mode_state(None)
    assert c.outdated_reason() is None  # no result
    c.set_mode_state(state)
    assert c.outcome is not None
    assert "the supports" in c.outdated_reason()
    # undo back to the inputs of the run: up to date again
    c.set_area_load(1.0)
    c.set_parameter("n_planes", 4)
    c.toggle_support(_last_toggled(c, state))
    assert c.outdated_reason() is None
    assert c.view.show_outdated.call_args.args == (None,)
    # a new design drops the result and its marker
    c.set_parameter("nx", 6)
    assert c.make_design()
    assert c.outcome is None and c.outdated_reason() is None


def _last_toggled(c, state) -> int:
    """The vertex that was made a support after the run (in the state, not in the result)."""
    made = c.made_from
    assert made is not None
    for v in state["supports"]:
        trial = np.setdiff1d(state["supports"], [v])
        if inputs_digest(np.asarray(trial, np.int64)) == made["supports"]:
            return int(v)
    raise AssertionError("no single support added since the run")
