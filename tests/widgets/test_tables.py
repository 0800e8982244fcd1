"""The plane table: display, exact values, validated editing, removal."""

from __future__ import annotations

import math

import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QLineEdit

from tests.widgets.conftest import grab_array
from widgets.tables import PlaneTable, parse_number

PICKS = [(-1.25, math.radians(30.0)), (0.1 + 0.2, 1.0), (2.0, math.radians(179.5))]


@pytest.fixture
def table(qtbot):
    widget = PlaneTable()
    qtbot.addWidget(widget)
    widget.set_picks(PICKS)
    widget.resize(300, 220)
    widget.show()
    qtbot.waitExposed(widget)
    return widget


def test_rows_show_metres_and_degrees_and_keep_exact_values(table):
    assert table.rowCount() == 3
    assert [table.item(r, 0).text() for r in range(3)] == ["-1.250", "0.300", "2.000"]
    assert [table.item(r, 1).text() for r in range(3)] == ["30.00", "57.30", "179.50"]
    assert table.picks() == PICKS  # bit for bit, not the rounded text


def test_editing_a_cell_emits_the_new_picks(table, qtbot):
    with qtbot.waitSignal(table.picksEdited, timeout=1000) as blocker:
        assert table.edit_cell(1, 1, "45")
    assert blocker.args[0] == [PICKS[0], (PICKS[1][0], math.radians(45.0)), PICKS[2]]
    with qtbot.waitSignal(table.picksEdited, timeout=1000) as blocker:
        assert table.edit_cell(0, 0, "\u22120,5 m")  # true minus and a decimal comma
    assert blocker.args[0][0] == (-0.5, PICKS[0][1])


@pytest.mark.parametrize(
    ("column", "text", "message"),
    [
        (0, "abc", "d (metres) must be a number"),
        (1, "", "θ (degrees) must be a number"),
        (1, "200", "θ must lie in [0°, 180°)"),
        (1, "-1", "θ must lie"),
        (0, "nan", "must be a number"),
        (0, "1e999", "must be a number"),
    ],
)
def test_bad_values_are_refused_with_a_message(table, qtbot, column, text, message):
    with (
        qtbot.assertNotEmitted(table.picksEdited),
        qtbot.waitSignal(table.inputRejected, timeout=1000) as blocker,
    ):
        assert not table.edit_cell(2, column, text)
    assert message in blocker.args[0] and blocker.args[0].startswith("Plane 3:")
    assert table.picks() == PICKS


def test_typing_through_the_editor_validates_keystrokes(table, qtbot):
    table.setCurrentCell(0, 1)
    table.editItem(table.item(0, 1))
    editor = table.viewport().findChild(QLineEdit)
    assert editor is not None
    assert editor.text() == "30"  # 12 significant digits, not 29.999999999999996
    editor.selectAll()
    qtbot.keyClicks(editor, "6x0.5")  # the x is refused by the validator
    assert editor.text() == "60.5"
    with qtbot.waitSignal(table.picksEdited, timeout=1000) as blocker:
        qtbot.keyClick(editor, Qt.Key.Key_Return)
    assert blocker.args[0][0] == (-1.25, math.radians(60.5))


def test_reopening_an_editor_without_changes_keeps_the_exact_value(table, qtbot):
    with qtbot.assertNotEmitted(table.picksEdited):
        assert table.edit_cell(1, 1, f"{math.degrees(1.0):.12g}")  # what the editor offers
        assert table.edit_cell(1, 1, repr(math.degrees(1.0)))
    assert table.picks()[1] == (0.1 + 0.2, 1.0)


def test_delete_removes_the_selected_rows(table, qtbot):
    table.setFocus()
    table.select_row(1)
    with qtbot.waitSignal(table.picksEdited, timeout=1000) as blocker:
        qtbot.keyClick(table, Qt.Key.Key_Delete)
    assert blocker.args[0] == [PICKS[0], PICKS[2]]
    assert table.rowCount() == 2


def test_set_picks_does_not_emit_and_selection_is_reported(table, qtbot):
    with qtbot.assertNotEmitted(table.picksEdited), qtbot.assertNotEmitted(table.rowSelected):
        table.set_picks(PICKS[:1])
        table.select_row(0)
    with qtbot.waitSignal(table.rowSelected, timeout=1000) as blocker:
        table.clearSelection()
    assert blocker.args == [-1]


def test_table_is_drawn(table):
    image = grab_array(table)
    assert image.std() > 10


def test_parse_number():
    assert parse_number(" 12.5° ") == 12.5 and parse_number("\u22122") == -2.0
    assert parse_number("inf") is None and parse_number("1.2.3") is None
