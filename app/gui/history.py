"""Undo and redo of project edits: one ``QUndoCommand`` per step, as before/after snapshots.

Every step the designer takes in any mode — editing planes, fixing a vertex, adding or moving
a handle, changing weights or options, a solver run, a support picked — is recorded by the
:class:`~app.gui.session.Session` as a :class:`SnapshotCommand` holding the undoable part of
the project before and after the step (:class:`app.gui.session.Snapshot`: records are
immutable, so a snapshot shares their arrays instead of copying them).  A run is one step from
the press of Run to its end, so undo takes back the whole run.
"""

from __future__ import annotations

import contextlib
from typing import TYPE_CHECKING

from PySide6.QtCore import QObject, QTimer, Signal, Slot
from PySide6.QtGui import QUndoCommand

if TYPE_CHECKING:  # pragma: no cover
    from app.gui.session import Session, Snapshot

__all__ = ["STEP_DEBOUNCE_MS", "SnapshotCommand", "StepDebouncer"]

STEP_DEBOUNCE_MS = 400  # edits of a spin box or key presses on a slider closer than this: one step


class SnapshotCommand(QUndoCommand):
    """Swap the project between two snapshots.

    The step has already happened when the command is pushed, so the first :meth:`redo`
    (which ``QUndoStack.push`` calls) does nothing.  Commands with the same ``merge_id``
    (not -1) merge when pushed one after the other (switches of the design mode): the merged
    step goes from the first one's "before" to the last one's "after", and it is dropped when
    those are the same project.
    """

    def __init__(
        self,
        session: Session,
        text: str,
        before: Snapshot,
        after: Snapshot,
        *,
        merge_id: int = -1,
    ):
        super().__init__(text)
        self._session = session
        self.before = before
        self.after = after
        self._pushed = False
        self._merge_id = int(merge_id)

    def id(self) -> int:  # noqa: A003 - Qt's name
        return self._merge_id

    def mergeWith(self, other: QUndoCommand) -> bool:  # noqa: N802 - Qt override
        if not isinstance(other, SnapshotCommand) or other.id() != self.id() or self.id() == -1:
            return False
        self.after = other.after
        self.setText(other.text())
        if self.before.same_project(self.after):
            self.setObsolete(True)  # QUndoStack.push deletes it
        return True

    def redo(self) -> None:
        if not self._pushed:
            self._pushed = True
            return
        self._session.restore(self.after)

    def undo(self) -> None:
        self._session.restore(self.before)


class StepDebouncer(QObject):
    """Turns a mode panel's edits into completed steps: ``step(text)`` once per step.

    A click (a support toggled, a vertex fixed, a run ended) is a step at once; edits that
    come in bursts (spin boxes, slider key presses) are one step when they pause for
    :data:`STEP_DEBOUNCE_MS`, or by :meth:`flush` (before a save).  The panel's state has
    changed already when a step is reported, so a step that comes while one is pending takes
    it in (a grid size typed, then *Make design* pressed: one step, "Make the design").
    While :meth:`suspended` (a panel being put back by undo or a file) nothing is sent and a
    pending step is dropped.
    """

    step = Signal(str)

    def __init__(self, parent: QObject | None = None, *, interval_ms: int = STEP_DEBOUNCE_MS):
        super().__init__(parent)
        self._text = ""
        self._suspended = 0
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.setInterval(int(interval_ms))
        self._timer.timeout.connect(self._on_timer_timeout)

    def changed(self, text: str, *, debounce: bool = False) -> None:
        """A step (``debounce``: perhaps one of a burst) with this undo text."""
        if self._suspended:
            return
        if debounce:
            self._text = text
            self._timer.start()
            return
        self._timer.stop()
        self.step.emit(text)

    def flush(self) -> None:
        """Send the pending step now, if there is one."""
        if self._timer.isActive():
            self._timer.stop()
            self.step.emit(self._text)

    def pending(self) -> bool:
        return self._timer.isActive()

    @contextlib.contextmanager
    def suspended(self):
        """No steps inside (the panel is being restored); a pending one is dropped."""
        self._timer.stop()
        self._suspended += 1
        try:
            yield
        finally:
            self._suspended -= 1

    @Slot()
    def _on_timer_timeout(self) -> None:
        self.step.emit(self._text)
