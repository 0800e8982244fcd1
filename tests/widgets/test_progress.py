"""The still busy bar (the window's latency under a software OpenGL: widgets/progress.py)."""

from __future__ import annotations

from PySide6.QtCore import QEvent, QObject
from PySide6.QtWidgets import QProgressBar


class _Paints(QObject):
    def __init__(self, widget):
        super().__init__()
        self.count = 0
        widget.installEventFilter(self)

    def eventFilter(self, obj, event):  # noqa: N802
        if event.type() == QEvent.Type.Paint:
            self.count += 1
        return False


def test_a_busy_stage_bar_stands_still_and_counts_seconds(qtbot):
    from widgets.progress import StageProgressBar

    plain, still = QProgressBar(), StageProgressBar()
    for bar in (plain, still):
        qtbot.addWidget(bar)
        bar.resize(300, 24)
        bar.show()
        qtbot.waitExposed(bar)
    counts = [_Paints(plain), _Paints(still)]
    plain.setRange(0, 0)  # Qt's busy bar
    still.setRange(0, 0)  # the same call: a still bar
    assert still.is_busy() and still.maximum() == 1 and still.value() == 0
    qtbot.wait(1300)
    # Qt's busy bar animates (a composition of the whole window per frame beside an OpenGL
    # view); ours repaints when its seconds change (here 0 s, then 1 s)
    assert counts[0].count >= 10
    assert counts[1].count <= 3
    assert still.format().endswith("1 s")
    still.setRange(0, 40)  # the optimiser's iterations: no longer busy
    assert not still.is_busy() and still.maximum() == 40
    shown = still.format()
    qtbot.wait(1100)
    assert still.format() == shown  # the timer stopped
    still.set_busy("remeshing")
    assert still.format().startswith("remeshing") and still.format().endswith("0 s")
    still.setFormat("%v iterations")
    assert not still.is_busy()
