"""The session: project files, undo of every mode's steps, mode switches, autosave.

The window is a ``MagicMock(spec=SessionView)``; the funicular and PP+90° modes are stand-ins
that record the state the session gives them back (undo, redo, open), so the session is
tested without any widget.
"""

from __future__ import annotations

from unittest.mock import MagicMock

import numpy as np
import pytest

from app.gui.modes import ModeController
from app.gui.session import Session, SessionView
from app.project.files import load_project
from tests.app.gui.mode_samples import pp90_state


class StandInMode(ModeController):
    """A mode that shows what the session holds for it (``shown``; None: its initial state)."""

    def __init__(self, session, key):
        self.key = key
        super().__init__(session, MagicMock(), isolation="thread")
        self.shown = None

    def project_replaced(self) -> None:
        self.shown = self.session.state.modes.get(self.key)

    def restore(self, captured) -> None:
        self.shown = self.session.state.modes.get(self.key)


@pytest.fixture
def window():
    w = MagicMock(spec=SessionView)
    w.camera.return_value = None
    return w


@pytest.fixture
def session(qtbot, window):
    s = Session(window, autosave_ms=0)
    for key in ("funicular", "pp90"):
        s.add(StandInMode(s, key))
    yield s
    s.close()


def _pp90_like_state(k: int) -> dict:
    """A PP+90° state (app/project/mode_states.py's layout) with ``k`` fixed vertices."""
    state = pp90_state(np.random.default_rng(k), fixed=range(k))
    state["note"] = f"{k} fixed"  # an entry the check does not know is kept
    return state


def _shown_modes(session) -> dict:
    """What the modes show now: the states they were last given (their initial one: absent)."""
    return {key: mode.shown for key, mode in session.controllers.items() if mode.shown is not None}


def test_a_mode_step_is_undoable_and_makes_the_project_dirty(session, window):
    from app.project.state import same_mode_states

    c = session
    assert not c.dirty
    assert c.record_mode_state("pp90", _pp90_like_state(2), "Fix vertex 1")
    assert c.dirty and c.undo_stack.undoText() == "Fix vertex 1"
    # the same state again is no step
    assert not c.record_mode_state("pp90", _pp90_like_state(2), "Fix vertex 1")
    assert c.record_mode_state("pp90", _pp90_like_state(3), "Fix vertex 2")
    assert c.undo_stack.count() == 2
    c.undo()
    assert same_mode_states(c.state.modes["pp90"], _pp90_like_state(2))
    assert same_mode_states(_shown_modes(c)["pp90"], _pp90_like_state(2))
    c.undo()
    assert c.state.modes == {} and _shown_modes(c) == {} and not c.dirty
    c.redo()
    c.redo()
    assert same_mode_states(c.state.modes["pp90"], _pp90_like_state(3))
    with pytest.raises(ValueError, match="has no panel"):
        c.record_mode_state("pq", {}, "x")
    assert c.state.modes["pp90"]["note"] == "3 fixed"


def test_the_state_recorded_is_a_copy(session):
    state = _pp90_like_state(2)
    session.record_mode_state("pp90", state, "Fix")
    state["fixed"][0] = 99  # the panel changing its arrays later changes nothing recorded
    assert session.state.modes["pp90"]["fixed"].tolist() == [0, 1]


def test_a_mode_step_during_an_open_step_stays_separate(session):
    """A panel step while a P+PQ step is open (a run) is not swallowed by it."""
    c = session
    c.begin("Run")  # what run() does before the job starts
    c.state.weights = {**c.state.weights, "pp": 3.0}
    c.record_mode_state("funicular", {"supports": np.array([1, 2])}, "Toggle support")
    c.end()  # the run ends
    assert [c.undo_stack.text(k) for k in range(c.undo_stack.count())] == [
        "Toggle support",
        "Run",
    ]
    before = dict(c.undo_stack.command(0).before.fields["weights"])
    c.undo()  # the run: its weights go, the support stays
    assert c.state.weights == before and "funicular" in c.state.modes
    c.undo()  # the support: the weights stay as they were before the run
    assert c.state.modes == {} and c.state.weights == before
    c.redo()
    c.redo()
    assert c.state.weights["pp"] == 3.0 and "funicular" in c.state.modes


def test_mode_switches_merge_and_undo_shows_the_mode_again(session, window):
    c = session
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
    window.show_design_mode.assert_called_with("pq")
    with pytest.raises(ValueError, match="unknown mode"):
        c.set_design_mode("dome")


def test_modes_are_saved_and_opening_restores_them_and_the_mode(session, window, tmp_path):
    c = session
    c.set_design_mode("pp90")
    c.record_mode_state("pp90", _pp90_like_state(4), "Fix")
    path = tmp_path / "modes.plproj"
    assert c.save(path)
    saved = c.state.copy()
    c.new_project()  # the panels start afresh, in the mode chosen
    assert c.state.modes == {} and c.state.options["mode"] == "pp90"
    assert _shown_modes(c) == {}
    window.show_design_mode.reset_mock()
    c.set_design_mode("pq")
    assert c.open_project(path)
    assert c.state == saved and not c.dirty
    mesh, saved_mesh = c.state.modes["pp90"]["mesh"], saved.modes["pp90"]["mesh"]
    assert mesh["vertices"].tobytes() == saved_mesh["vertices"].tobytes()
    window.show_design_mode.assert_called_with("pp90")
    assert _shown_modes(c)["pp90"]["note"] == "4 fixed"


def test_autosave_covers_the_panel_modes(session):
    """A funicular or PP+90° design needs no reference surface: it is autosaved anyway."""
    c = session
    assert c.surface is None and c.autosave() is None
    c.record_mode_state("pp90", _pp90_like_state(2), "Fix vertex 1")
    path = c.autosave()
    assert path is not None
    assert load_project(path) == c.state


def test_a_fine_surface_opens_simplified_and_says_so(session, window, tmp_path, monkeypatch):
    """Above the reference limit (lowered here) the window works on the surface the command
    would use, and the status bar says how far it moved; below, the file's own triangles."""
    import app.gui.session as session_module
    from app.io.surfaces import save_surface
    from tests.solver.surfaces import height_field

    surface = height_field(lambda x, y: 3.0 - 0.01 * x**2 - 0.02 * y**2, n=81, half=10.0)
    path = tmp_path / "fine.obj"
    save_surface(path, surface)
    monkeypatch.setattr(session_module, "MAX_REFERENCE_TRIANGLES", 6000)
    assert session.open_surface(path)
    assert session.surface.n_faces <= 6000
    assert "12,800 triangles simplified to" in window.show_status.call_args.args[0]
    assert session.surface_note.startswith("12,800 triangles simplified to")
    monkeypatch.setattr(session_module, "MAX_REFERENCE_TRIANGLES", 20_000)
    assert session.open_surface(path)
    assert session.surface.n_faces == 12_800
