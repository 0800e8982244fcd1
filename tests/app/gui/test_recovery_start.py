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
