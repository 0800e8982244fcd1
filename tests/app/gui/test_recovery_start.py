"""The window starts over a recovery folder holding damaged autosaves (under Xvfb).

The damaged ones are set aside and named in the status bar; a good one is still offered.
"""

from __future__ import annotations

import os
from datetime import datetime, timedelta, timezone

import pytest
from PySide6.QtWidgets import QMessageBox

from app.project.autosave import DAMAGED_FOLDER, recovery_dir
from app.project.files import save_project
from app.project.state import ProjectState


@pytest.fixture
def questions(monkeypatch):
    """The questions the window asks, each answered No (a test must not block on a dialog)."""
    asked: list[str] = []

    def question(parent, title, text, *args, **kwargs):
        asked.append(text)
        return QMessageBox.StandardButton.No

    monkeypatch.setattr(QMessageBox, "question", question)
    return asked


def test_damaged_autosaves_do_not_stop_the_window_and_are_named(qtbot, questions):
    from app.gui.window import MainWindow

    folder = recovery_dir()
    folder.mkdir(parents=True)
    aware = datetime.now(timezone.utc) - timedelta(minutes=5)
    naive = datetime.now() - timedelta(minutes=10)
    for name, saved_at in (("aware", aware), ("naive", naive)):
        extra = {"autosave": {"original": None, "saved_at": saved_at.isoformat()}}
        save_project(folder / f"{name}.autosave", ProjectState(name=name), extra=extra)
    (folder / "garbage.autosave").write_bytes(b"\x00\xff" * 100)
    os.mkfifo(folder / "pipe.autosave")

    window = MainWindow(autosave_ms=0)
    qtbot.addWidget(window, before_close_func=lambda w: w.force_close())
    window.show()
    qtbot.waitExposed(window)
    try:
        assert window.offer_recovery() is False  # answered No
        assert len(questions) == 1 and "“aware”" in questions[0]
        status = window.statusBar().currentMessage()
        assert "2 damaged autosaves were set aside" in status, status
        assert sorted(p.name for p in (folder / DAMAGED_FOLDER).iterdir()) == [
            "garbage.autosave",
            "pipe.autosave",
        ]
    finally:
        window.force_close()


# ---------------------------------------------------------------- no false recovery
def _window(qtbot):
    from app.gui.window import MainWindow

    window = MainWindow(autosave_ms=0)
    qtbot.addWidget(window, before_close_func=lambda w: w.force_close())
    window.show()
    qtbot.waitExposed(window)
    return window


def _untitled_autosave(minutes_ago: int, name="untitled work"):
    folder = recovery_dir()
    folder.mkdir(parents=True, exist_ok=True)
    saved_at = datetime.now(timezone.utc) - timedelta(minutes=minutes_ago)
    extra = {"autosave": {"original": None, "saved_at": saved_at.isoformat()}}
    path = folder / f"{name.replace(' ', '-')}.autosave"
    save_project(path, ProjectState(name=name), extra=extra)
    return path


def test_quit_and_discard_leaves_no_autosave_to_offer(qtbot, questions, monkeypatch):
    """File > Quit > Discard is a clean exit: its autosave goes, and the next start asks
    nothing."""
    window = _window(qtbot)
    assert window.session.open_example("saddle")
    window.session.state.name = "edited"
    window.session.undo_stack.resetClean()  # unsaved changes
    window.session._on_stack_cleanChanged(False)
    written = window.session.autosave()
    assert written is not None and written.exists()
    monkeypatch.setattr(QMessageBox, "exec", lambda box: QMessageBox.StandardButton.Discard)
    window.close()  # asks to save: Discard
    assert not written.exists()
    again = _window(qtbot)
    try:
        assert again.offer_recovery() is False and questions == []
    finally:
        again.force_close()


def test_a_named_project_opens_as_named_and_other_work_is_kept(qtbot, questions, tmp_path):
    other = _untitled_autosave(5)
    project = tmp_path / "roof.plproj"
    save_project(project, ProjectState(name="roof"))
    window = _window(qtbot)
    try:
        assert window.offer_recovery(str(project)) is False
        assert questions == []  # the untitled autosave is not offered in place of roof
        assert "Unsaved work of 1 earlier session is kept" in window.statusBar().currentMessage()
        assert other.exists()
        assert window.open_path(project) and window.session.state.name == "roof"
    finally:
        window.force_close()


def test_a_named_projects_own_newer_autosave_is_offered_with_open_the_file_as_default(
    qtbot, monkeypatch, tmp_path
):
    project = tmp_path / "roof.plproj"
    save_project(project, ProjectState(name="roof"))
    old = datetime.now(timezone.utc) - timedelta(days=1)
    os.utime(project, (old.timestamp(), old.timestamp()))
    folder = recovery_dir()
    folder.mkdir(parents=True)
    extra = {
        "autosave": {"original": str(project), "saved_at": datetime.now(timezone.utc).isoformat()}
    }
    own = folder / "roof.autosave"
    save_project(own, ProjectState(name="roof (unsaved)"), extra=extra)
    defaults = []

    def question(parent, title, text, buttons, default):
        defaults.append(default)
        return QMessageBox.StandardButton.Discard

    monkeypatch.setattr(QMessageBox, "question", question)
    window = _window(qtbot)
    try:
        assert window.offer_recovery(str(project)) is False
        assert defaults == [QMessageBox.StandardButton.No]  # Enter opens the file as named
        assert not own.exists()  # Discard: it is never offered again
        assert "discarded" in window.statusBar().currentMessage()
    finally:
        window.force_close()
