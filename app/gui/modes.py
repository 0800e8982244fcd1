"""The pattern every design mode of the window follows: a controller and a small view.

A mode (P+PQ, funicular, PP+90°; the list is :data:`app.project.state.MODE_INFO`) is a
:class:`ModeController` — it holds the mode's model, runs its jobs on a
:class:`~app.gui.worker.Runner` of its own, tells its view what to show and records every
completed step of the designer's with the :class:`~app.gui.session.Session` — and a view: an
abstract class of ``show_*`` methods (so the controller is tested against
``MagicMock(spec=View)``) with a Qt panel that implements it and forwards the designer's edits
to the controller.  The window hosts each panel's docks and 3D view and switches between the
modes; it knows nothing else of them.
"""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING, Any

import numpy as np
from PySide6.QtCore import QObject, Signal, Slot

from app.gui.history import StepDebouncer
from app.gui.worker import Failure, Runner
from app.project.state import mode_state, same_mode_states
from solver.core.errors import InputError, SolverError

if TYPE_CHECKING:  # pragma: no cover
    from app.gui.session import Session

__all__ = [
    "ModeController",
    "ModeView",
    "StateModeController",
    "failure_message",
    "inputs_digest",
]


class ModeView:
    """What every mode's view can do (a plain class so a QWidget can mix it in)."""

    def show_status(self, message: str) -> None:
        raise NotImplementedError

    def show_error(self, title: str, message: str) -> None:
        raise NotImplementedError


class ModeController(QObject):
    """One design mode: the session calls these methods; subclasses fill them in.

    Signals
    -------
    runFailed(str)
        A run (not a live preview) failed; the message the view showed.
    stepRecorded(str)
        A step of the designer's was recorded with the session (its undo text).
    resultChanged()
        The result shown changed (a run ended, a result was cleared, undo): what
        :meth:`result_data` gives is new (not emitted for live previews).
    """

    key = ""
    runFailed = Signal(str)
    stepRecorded = Signal(str)
    resultChanged = Signal()

    def __init__(
        self,
        session: Session,
        view: Any,
        *,
        runner: Runner | None = None,
        isolation: str = "process",
        parent: QObject | None = None,
    ):
        super().__init__(parent)
        self.session = session
        self.view = view
        self.runner = runner if runner is not None else Runner(self, isolation=isolation)
        self.active = False
        self.runner.item.connect(self._on_runner_item)
        self.runner.progress.connect(self._on_runner_progress)
        self.runner.done.connect(self._on_runner_done)
        self.runner.error.connect(self._on_runner_error)
        self.runner.stopped.connect(self._on_runner_stopped)
        self.runner.busyChanged.connect(self._on_runner_busyChanged)

    # --------------------------------------------------------- what the session calls

    def project_replaced(self) -> None:
        """A project was made or opened: show ``session.state`` afresh, drop running jobs."""

    def capture(self) -> Any:
        """What this mode derived from the project and wants back with an undo step."""
        return None

    def restore(self, captured: Any) -> None:
        """``session.state`` was put back (undo, redo): show it; ``captured`` is this mode's
        :meth:`capture` of the same moment."""

    def flush_step(self) -> None:
        """Record a step still waiting for its burst of edits to end (before a save)."""

    # ---------------------------------------------------------- what the window calls

    def activate(self) -> None:
        """The mode was chosen in the window."""
        self.active = True

    def deactivate(self) -> None:
        """Another mode was chosen: stop what runs (the layers stay for when it comes back)."""
        self.active = False
        self.stop()

    def run(self) -> bool:
        """Run the mode's solver (Run, F5)."""
        return False

    def stop(self) -> None:
        """Stop the running job after the iteration in progress (Stop, Esc)."""
        if self.runner.cancel():
            self.view.show_status("Stopping…")

    def result_data(self):
        """The result shown, as :class:`~app.io.result_folder.ResultFolder` (mesh, polylines
        with their planes, forces), for the structure layer and the fabrication set; None
        when there is none."""
        return None

    def export(self, what: str, path) -> bool:
        """File › Export: ``what`` is ``"mesh"``, ``"polylines"`` or ``"forces"``."""
        self.view.show_error("Nothing to export", "This mode has nothing of that kind to export.")
        return False

    def shutdown(self) -> None:
        """The window closes: stop the work and wait for it."""
        self.runner.shutdown()

    # ---------------------------------------------- the worker's signals (subclasses)

    def _on_runner_item(self, kind: str, item) -> None:
        """A job yielded an item that is not progress (a stage, an intermediate result)."""

    def _on_runner_progress(self, kind: str, progress) -> None:
        """A job's progress (at most ~30 a second)."""

    def _on_runner_done(self, kind: str, result) -> None:
        """A job returned ``result``."""

    def _on_runner_error(self, kind: str, failure: Failure) -> None:
        """A job raised."""

    def _on_runner_stopped(self, kind: str) -> None:
        """A job was stopped (Stop)."""

    def _on_runner_busyChanged(self, busy: bool) -> None:  # noqa: N802
        """The worker started or finished its jobs."""


class StateModeController(ModeController):
    """A mode whose design the project holds as a mode state (``ProjectState.modes[key]``,
    the layouts of :mod:`app.project.mode_states`): the funicular and PP+90° modes.

    A subclass gives its state (:meth:`mode_state`) and takes one back
    (:meth:`set_mode_state`, None for its initial state); each completed step of the
    designer's (:meth:`_record`, edits in a burst debounced into one) is recorded with the
    session, and undo, redo and opening a project give the mode its state back.
    """

    def __init__(self, session: Session, view: Any, **kwargs):
        super().__init__(session, view, **kwargs)
        self._shown_state: dict | None = None  # the state the project holds for this mode
        self._steps = StepDebouncer(self)
        self._steps.step.connect(self._on_steps_step)

    def mode_state(self) -> dict:
        """What the designer made here, as plain data and float64 / int64 arrays (copies)."""
        raise NotImplementedError

    def set_mode_state(self, state: dict | None) -> None:
        """Put the mode back as :meth:`mode_state` described it (None: as it started)."""
        raise NotImplementedError

    def project_replaced(self) -> None:
        self.set_mode_state(self.session.state.modes.get(self.key))

    def restore(self, captured: Any) -> None:
        state = self.session.state.modes.get(self.key)
        if not same_mode_states(state, self._shown_state):
            self.set_mode_state(state)

    def flush_step(self) -> None:
        self._steps.flush()

    def step_pending(self) -> bool:
        """A step waits for its burst of edits to end."""
        return self._steps.pending()

    def _record(self, text: str, *, debounce: bool = False) -> None:
        """A step of the designer's with this undo text (``debounce``: perhaps one of a burst)."""
        self._steps.changed(text, debounce=debounce)

    def _shown(self, state: dict | None) -> None:
        """The state the mode shows now is the project's (None: the initial one)."""
        self._shown_state = None if state is None else mode_state(state, f"modes.{self.key}")

    @Slot(str)
    def _on_steps_step(self, text: str) -> None:
        state = self.mode_state()
        self._shown_state = state
        self.session.record_mode_state(self.key, state, text)
        self.stepRecorded.emit(text)


def inputs_digest(*parts) -> str:
    """A short digest of what a result was made from, to save beside it and compare: arrays
    by dtype, shape and bytes, anything else by its ``repr``."""
    h = hashlib.sha1()
    for part in parts:
        if isinstance(part, np.ndarray):
            a = np.ascontiguousarray(part)
            h.update(str((a.dtype.str, a.shape)).encode())
            h.update(a.tobytes())
        else:
            h.update(repr(part).encode())
    return h.hexdigest()[:20]


def failure_message(failure: Failure) -> tuple[str, str]:
    """A dialog's title and text for a job's failure: the user's mistake, a solver that could
    not go on, or an internal error (whose traceback is in the log)."""
    exc = failure.error
    if isinstance(exc, InputError):
        return "Cannot run", str(exc)
    if isinstance(exc, SolverError):
        return "The solver failed", str(exc)
    return "Internal error", f"{type(exc).__name__}: {exc} (the details are in the log)"
