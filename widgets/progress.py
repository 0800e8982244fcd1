"""A progress bar whose busy state stands still: the seconds a stage has taken, once a second.

Qt animates a busy progress bar (range 0 to 0) at some 50 frames a second, and with the 3D
view's QOpenGLWidget in the window every frame makes Qt compose the whole window through
OpenGL.  Under Mesa's software OpenGL at 1600 x 1000 a composition takes about 18 ms, so a
busy bar kept the GUI thread composing almost all the time a remesh ran, and the window
answered a click 50-100 ms late (measured with ``planarlines bench --case gui6k``).  Here a
busy bar is a still bar that says how long the stage has run, redrawn once a second.
"""

from __future__ import annotations

import time

from PySide6.QtCore import QTimer
from PySide6.QtWidgets import QProgressBar, QWidget

__all__ = ["StageProgressBar"]


class StageProgressBar(QProgressBar):
    """A QProgressBar with :meth:`set_busy` instead of Qt's animated busy state."""

    TICK_MS = 1000

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self._busy_text: str | None = None
        self._started = 0.0
        self._timer = QTimer(self)
        self._timer.setInterval(self.TICK_MS)
        self._timer.timeout.connect(self._on_timer_timeout)

    def set_busy(self, text: str = "working") -> None:
        """Busy for a stage without steps: an empty bar reading ``text`` and the seconds."""
        restart = self._busy_text is None
        self._busy_text = text
        if restart:
            self._started = time.monotonic()
        super().setRange(0, 1)
        super().setValue(0)
        self._show_elapsed()
        if restart:
            self._timer.start()

    def reset(self) -> None:
        """Empty and idle: no range, no text (no run, or a run that ended before a step)."""
        self.setRange(0, 1)
        super().setValue(0)
        self.setFormat("")

    def is_busy(self) -> bool:
        return self._busy_text is not None

    def setRange(self, minimum: int, maximum: int) -> None:  # noqa: N802 - Qt's name
        """A range ends the busy state (a range of 0 to 0 starts it: see the module)."""
        if minimum == 0 and maximum == 0:
            self.set_busy()
            return
        self._stop_busy()
        super().setRange(minimum, maximum)

    def setFormat(self, text: str) -> None:  # noqa: N802 - Qt's name
        self._stop_busy()
        super().setFormat(text)

    def _stop_busy(self) -> None:
        if self._busy_text is not None:
            self._busy_text = None
            self._timer.stop()

    def _show_elapsed(self) -> None:
        seconds = round(time.monotonic() - self._started)  # the ticks come a second apart
        text = f"{self._busy_text} … {seconds} s" if self._busy_text else f"{seconds} s"
        super().setFormat(text)

    def _on_timer_timeout(self) -> None:
        if self._busy_text is not None:
            self._show_elapsed()
