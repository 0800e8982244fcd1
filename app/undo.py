"""Undo and redo of project edits: one ``QUndoCommand`` per step, as before/after snapshots.

Every step the designer takes — editing planes, fixing a vertex, adding or moving a handle,
changing weights or options, a solver run — is recorded by the controller as a
:class:`SnapshotCommand` holding the undoable part of the project before and after the step
(:class:`app.controller.Snapshot`: records are immutable, so a snapshot shares their arrays
instead of copying them).  A run is one step from the press of Run to its end, so undo takes
back the whole run.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from PySide6.QtGui import QUndoCommand

if TYPE_CHECKING:  # pragma: no cover
    from .controller import Controller, Snapshot

__all__ = ["SnapshotCommand"]


class SnapshotCommand(QUndoCommand):
    """Swap the project between two snapshots.

    The step has already happened when the command is pushed, so the first :meth:`redo`
    (which ``QUndoStack.push`` calls) does nothing.
    """

    def __init__(self, controller: Controller, text: str, before: Snapshot, after: Snapshot):
        super().__init__(text)
        self._controller = controller
        self.before = before
        self.after = after
        self._pushed = False

    def redo(self) -> None:
        if not self._pushed:
            self._pushed = True
            return
        self._controller.restore(self.after)

    def undo(self) -> None:
        self._controller.restore(self.before)
