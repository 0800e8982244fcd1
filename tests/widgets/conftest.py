"""Shared helpers for the widget tests (pytest-qt, under Xvfb)."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QEvent, QPointF, Qt
from PySide6.QtGui import QImage, QMouseEvent
from PySide6.QtWidgets import QApplication, QWidget


@pytest.fixture(autouse=True)
def _no_leaked_windows(qapp):
    """Fail a test that leaves a visible top-level window behind.

    pytest-qt closes the widgets registered with ``qtbot.addWidget`` before fixtures are torn
    down, so anything still visible here was not registered or not closed.
    """
    before = {id(w) for w in QApplication.topLevelWidgets() if w.isVisible()}
    yield
    QApplication.processEvents()
    QApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
    leaked = [
        w
        for w in QApplication.topLevelWidgets()
        if w.isVisible() and id(w) not in before and w.windowType() != Qt.WindowType.ToolTip
    ]
    for w in leaked:
        w.close()
    assert not leaked, f"windows left open: {[type(w).__name__ for w in leaked]}"


def image_array(image: QImage) -> np.ndarray:
    """A QImage (or a widget grab's QPixmap.toImage()) as an (h, w, 3) uint8 RGB array."""
    image = image.convertToFormat(QImage.Format.Format_RGB888)
    width, height, stride = image.width(), image.height(), image.bytesPerLine()
    data = np.frombuffer(image.constBits(), dtype=np.uint8, count=stride * height)
    return data.reshape(height, stride)[:, : 3 * width].reshape(height, width, 3).copy()


def grab_array(widget: QWidget) -> np.ndarray:
    """What the widget paints, as an (h, w, 3) RGB array in widget pixels.

    Rendered into a 32-bit image rather than grabbed, because a grab has the screen's colour
    depth and pytest-xvfb's Xvfb runs at 16 bits by default (colours off by up to 8 levels).
    OpenGL widgets (the 3D view) are grabbed from their framebuffer instead.
    """
    from PySide6.QtOpenGLWidgets import QOpenGLWidget

    if isinstance(widget, QOpenGLWidget):
        return image_array(widget.grabFramebuffer().scaled(widget.width(), widget.height()))
    image = QImage(widget.size(), QImage.Format.Format_RGB32)
    image.fill(0)
    widget.render(image)
    return image_array(image)


def pixel(array: np.ndarray, point) -> np.ndarray:
    x, y = (point.x(), point.y()) if hasattr(point, "x") else point
    return array[int(round(y)), int(round(x))].astype(int)


def send_mouse_move(
    widget: QWidget,
    pos,
    *,
    buttons=Qt.MouseButton.NoButton,
    modifiers=Qt.KeyboardModifier.NoModifier,
) -> None:
    """A mouse move with buttons held (QTest's mouseMove carries no buttons in Qt 6)."""
    local = QPointF(pos)
    event = QMouseEvent(
        QEvent.Type.MouseMove,
        local,
        QPointF(widget.mapToGlobal(local)),
        Qt.MouseButton.NoButton,
        buttons,
        modifiers,
    )
    QApplication.sendEvent(widget, event)
