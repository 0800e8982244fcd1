"""Widgets in native windows of their own, beside the 3D view's OpenGL."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QWidget

__all__ = ["own_window"]


def own_window(widget: QWidget) -> QWidget:
    """``widget`` in a native window of its own, opaque; returns it.

    Beside the 3D view (a QOpenGLWidget), Qt composes the whole window through OpenGL for a
    repaint of any widget that shares its window.  A widget in a window of its own is drawn
    into that window alone: under Mesa's software OpenGL at 1600 x 1000 a repaint of the
    energy plot took 30-39 ms, composition included, and takes 2-3 ms so (the plot's own
    painting 1-4 ms).  Opaque, so that Qt paints no ancestor beneath it, which would make the
    shared window's composition due again.  (The 3D view itself stays in the shared window:
    in a native window of its own every dialog was drawn black; see widgets/viewport.py.)
    """
    widget.setAttribute(Qt.WidgetAttribute.WA_NativeWindow)
    widget.setAutoFillBackground(True)
    return widget
