"""The 3D view's pyvistaqt interactor, showing each frame one turn of the event loop later.

A render of the view (VTK into its own framebuffer) and the showing of that frame (the blit
into the widget and Qt's composition of the whole window through OpenGL) are two pieces of
work on the GUI thread.  pyvistaqt asks for the paint that shows a frame as soon as VTK has
rendered it, and Qt serves that paint before the timers and the input waiting since before
the render, so the window answered nothing for the sum of the two: under Mesa's software
OpenGL at 1600 x 1000, with the 6,000-vertex P+PQ scene, a render took 25-30 ms and the paint
and composition 15-20 ms more.  Here the paint is asked for from a zero-time timer, which Qt
serves after the timers already due, so the input and timers waiting get their turn between
the two and the longest the window is deaf is the longer piece, not their sum.

This depends on pyvistaqt's frame callback (``_cb_frame``, the paint it schedules being marked
fresh: no second render).  Where the installed pyvistaqt has none, the interactor is
pyvistaqt's own (:func:`interactor_class`), which shows frames at once.
"""

from __future__ import annotations

from typing import Any

_CLASS: Any = None


def _has_frame_callback(cls) -> bool:
    return callable(getattr(cls, "_cb_frame", None)) and callable(getattr(cls, "paintGL", None))


def interactor_class():
    """The QtInteractor class the views use (made once; imports pyvistaqt)."""
    global _CLASS
    if _CLASS is not None:
        return _CLASS
    from PySide6.QtCore import QTimer
    from PySide6.QtOpenGLWidgets import QOpenGLWidget
    from pyvistaqt import QtInteractor

    if not _has_frame_callback(QtInteractor):
        _CLASS = QtInteractor
        return _CLASS

    class DeferredFrameInteractor(QtInteractor):
        """A QtInteractor whose rendered frames are shown after the event loop turns once."""

        deferred_frames = True

        def _cb_frame(self, obj, evt):
            rw = getattr(self, "_RenderWindow", None)
            if rw is None or getattr(self, "_in_paint", False):
                return  # a render inside a paint: that paint shows it
            if rw.GetDoubleBuffer() and not rw.GetSwapBuffers():
                return  # rendered to the back buffer only: not meant to be shown yet
            self._frame_fresh = getattr(self, "_ctx", None) is not None
            self._frame_shown = False
            timer = getattr(self, "_show_timer", None)
            if timer is None:
                timer = self._show_timer = QTimer(self)
                timer.setSingleShot(True)
                timer.setInterval(0)
                timer.timeout.connect(self._show_frame)
            timer.start()

        def _show_frame(self) -> None:
            # a paint since the render (an expose, a grab) has shown the frame already
            if not getattr(self, "_frame_shown", True):
                QOpenGLWidget.update(self)  # not self.update(), which marks the frame stale

        def paintGL(self):  # noqa: N802 - Qt override
            self._frame_shown = True
            super().paintGL()

        def frame_pending(self) -> bool:
            """A rendered frame waits for its paint (the next turn of the event loop)."""
            timer = getattr(self, "_show_timer", None)
            return timer is not None and timer.isActive()

    _CLASS = DeferredFrameInteractor
    return _CLASS
