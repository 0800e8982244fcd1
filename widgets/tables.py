"""An editable table of the picked planes, (d [m], θ [°]) per row (paper Sec. 2.2.1).

The same picks as on the heatmap, for designers who prefer typing numbers.  Typed values are
validated before they are committed: text that is not a number, or a θ outside [0°, 180°), is
refused (the cell keeps its old value and :attr:`PlaneTable.inputRejected` says why).
Values kept in the table are exact: the cells show rounded numbers, but an untouched cell
returns the value that was set, bit for bit.
"""

from __future__ import annotations

import math

from PySide6.QtCore import QModelIndex, Qt, Signal
from PySide6.QtGui import QAction, QKeySequence, QValidator
from PySide6.QtWidgets import (
    QAbstractItemView,
    QHeaderView,
    QLineEdit,
    QMenu,
    QStyledItemDelegate,
    QTableWidget,
    QTableWidgetItem,
    QWidget,
)

__all__ = ["PlaneTable", "parse_number"]

_SHOWN = Qt.ItemDataRole.UserRole  # the exact number the cell shows rounded (d, or θ in degrees)
COLUMNS = ("d [m]", "θ [°]")


def parse_number(text: str) -> float | None:
    """A finite float from what a person typed (accepts a true minus sign and a decimal comma)."""
    cleaned = text.strip().replace("\u2212", "-").replace(",", ".").rstrip("°").rstrip("m").strip()
    try:
        value = float(cleaned)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _check(column: int, text: str) -> tuple[float | None, str]:
    value = parse_number(text)
    if value is None:
        what = "d (metres)" if column == 0 else "θ (degrees)"
        return None, f"{what} must be a number, not {text.strip()!r}"
    if column == 1 and not 0.0 <= value < 180.0:
        return (
            None,
            f"θ must lie in [0°, 180°), got {value:g}° (θ and θ + 180° are the same plane with −d)",
        )
    return value, ""


class _NumberValidator(QValidator):
    """Refuses keystrokes that cannot become a number; range is checked on commit."""

    def validate(self, text: str, pos: int):
        stripped = (
            text.strip().replace("\u2212", "-").replace(",", ".").rstrip("°").rstrip("m").strip()
        )
        if stripped in ("", "-", "+", ".", "-.", "+.") or stripped.lower().endswith(
            ("e", "e-", "e+")
        ):
            return QValidator.State.Intermediate, text, pos
        try:
            float(stripped)
        except ValueError:
            return QValidator.State.Invalid, text, pos
        return QValidator.State.Acceptable, text, pos


class _NumberDelegate(QStyledItemDelegate):
    def __init__(self, table: PlaneTable):
        super().__init__(table)
        self._table = table

    def createEditor(self, parent, option, index):  # noqa: N802 - Qt override
        editor = QLineEdit(parent)
        editor.setValidator(_NumberValidator(editor))
        editor.setAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
        return editor

    def setEditorData(self, editor, index):  # noqa: N802 - Qt override
        value = index.data(_SHOWN)
        editor.setText(repr_short(value) if value is not None else "")
        editor.selectAll()

    def setModelData(self, editor, model, index: QModelIndex):  # noqa: N802 - Qt override
        self._table._commit_text(index.row(), index.column(), editor.text())


def repr_short(value: float) -> str:
    """The text an editor starts with: 12 significant digits (30, not 29.999999999999996).

    Committing it unchanged keeps the exact value (see ``PlaneTable._commit_text``).
    """
    return f"{float(value):.12g}"


VISIBLE_ROWS = 4  # picked planes the table shows without scrolling


class PlaneTable(QTableWidget):
    """The picked planes as rows of (d [m], θ [°]), editable.

    Signals
    -------
    picksEdited(list)
        ``[(d, theta), ...]`` (theta in radians) after the user edits a cell or removes rows.
        Not emitted by :meth:`set_picks`.
    inputRejected(str)
        A message naming what was wrong with a refused value (for the status bar).
    rowSelected(int)
        The selected row, -1 for none (to highlight the pick on the heatmap).
    """

    picksEdited = Signal(list)
    inputRejected = Signal(str)
    rowSelected = Signal(int)

    def __init__(self, parent: QWidget | None = None):
        super().__init__(0, 2, parent)
        self.setHorizontalHeaderLabels(list(COLUMNS))
        header = self.horizontalHeader()
        header.setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        header.setDefaultAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
        self.verticalHeader().setDefaultAlignment(Qt.AlignmentFlag.AlignCenter)
        self.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.setSelectionMode(QAbstractItemView.SelectionMode.ExtendedSelection)
        self.setEditTriggers(
            QAbstractItemView.EditTrigger.DoubleClicked
            | QAbstractItemView.EditTrigger.EditKeyPressed
            | QAbstractItemView.EditTrigger.AnyKeyPressed
        )
        self.setAlternatingRowColors(True)
        self.setItemDelegate(_NumberDelegate(self))
        self.setContextMenuPolicy(Qt.ContextMenuPolicy.DefaultContextMenu)
        self.setToolTip("Picked planes: signed distance d from the barycentre and direction θ")
        # room for a few picks and the header (it showed two rows, squeezed by the docks)
        row = self.verticalHeader().defaultSectionSize()
        self.setMinimumHeight(self.horizontalHeader().sizeHint().height() + VISIBLE_ROWS * row + 4)
        self._remove_action = QAction("Remove plane", self)
        self._remove_action.setShortcut(
            QKeySequence(QKeySequence.StandardKey.Delete)
        )  # shown in the menu
        self._remove_action.setShortcutContext(Qt.ShortcutContext.WidgetShortcut)
        self._remove_action.triggered.connect(self._on_remove_triggered)
        self.itemSelectionChanged.connect(self._on_table_selectionChanged)
        self._picks: list[tuple[float, float]] = []

    # ----------------------------------------------------------------------- API

    def set_picks(self, picks) -> None:
        """Show ``[(d, theta), ...]`` (theta in radians); emits nothing."""
        new = [(float(d), float(t)) for d, t in picks]
        blocked = self.blockSignals(True)
        try:
            self._picks = new
            self.setRowCount(len(new))
            for row, (d, theta) in enumerate(new):
                self._set_cell(row, 0, d)
                self._set_cell(row, 1, math.degrees(theta))
        finally:
            self.blockSignals(blocked)

    def picks(self) -> list[tuple[float, float]]:
        """``[(d, theta), ...]``, theta in radians."""
        return list(self._picks)

    def select_row(self, row: int) -> None:
        """Select a row (-1 clears the selection); emits nothing."""
        blocked = self.blockSignals(True)
        try:
            if 0 <= row < self.rowCount():
                self.selectRow(row)
            else:
                self.clearSelection()
        finally:
            self.blockSignals(blocked)

    def edit_cell(self, row: int, column: int, text: str) -> bool:
        """Commit ``text`` into a cell as if typed; True when accepted (used by tests and scripts)."""
        return self._commit_text(row, column, text)

    # ---------------------------------------------------------------- internals

    def _set_cell(self, row: int, column: int, shown: float) -> None:
        item = self.item(row, column)
        if item is None:
            item = QTableWidgetItem()
            item.setTextAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
            self.setItem(row, column, item)
        item.setData(_SHOWN, shown)
        item.setText(f"{shown:.3f}" if column == 0 else f"{shown:.2f}")
        item.setToolTip(repr(float(shown)) + (" m" if column == 0 else "°"))

    def _commit_text(self, row: int, column: int, text: str) -> bool:
        if not (0 <= row < len(self._picks)) or column not in (0, 1):
            return False
        value, problem = _check(column, text)
        if value is None:
            self.inputRejected.emit(f"Plane {row + 1}: {problem}")
            return False
        shown = self.item(row, column).data(_SHOWN)
        if value == shown or text.strip() == repr_short(shown):
            return True  # unchanged: keep the exact value (theta stays the radians it was)
        d, theta = self._picks[row]
        if column == 0:
            d = value
        else:
            theta = math.radians(value)
        picks = list(self._picks)
        picks[row] = (d, theta)
        self.set_picks(picks)
        self.picksEdited.emit(self.picks())
        return True

    def _on_remove_triggered(self) -> None:
        rows = sorted({index.row() for index in self.selectedIndexes()}, reverse=True)
        if not rows:
            return
        picks = list(self._picks)
        for row in rows:
            del picks[row]
        self.set_picks(picks)
        self.picksEdited.emit(self.picks())

    def _on_table_selectionChanged(self) -> None:  # noqa: N802
        rows = sorted({index.row() for index in self.selectedIndexes()})
        self.rowSelected.emit(rows[0] if len(rows) == 1 else -1)

    def keyPressEvent(self, event):  # noqa: N802 - Qt override
        editing = self.state() == QAbstractItemView.State.EditingState
        if not editing and event.key() in (Qt.Key.Key_Delete, Qt.Key.Key_Backspace):
            self._on_remove_triggered()
            event.accept()
            return
        super().keyPressEvent(event)

    def contextMenuEvent(self, event):  # noqa: N802 - Qt override
        menu = QMenu(self)
        self._remove_action.setEnabled(bool(self.selectedIndexes()))
        menu.addAction(self._remove_action)
        menu.exec(event.globalPos())

    def sizeHint(self):  # noqa: N802 - Qt override
        hint = super().sizeHint()
        hint.setWidth(max(hint.width(), 240))
        return hint
