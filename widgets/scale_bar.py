"""The 3D view's scale bar: a bar of a round length at the bottom of a view.

The bar measures model units: metres in the 3D views, kilonewtons in a force diagram (whose
edges are as long as the horizontal forces they stand for, Section 3.2.1).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ScaleBar", "force_text", "length_text", "nice_length"]


def nice_length(limit: float) -> float:
    """The largest 1, 2 or 5 × 10^k not above ``limit`` (> 0)."""
    decade = 10.0 ** np.floor(np.log10(limit))  # <= limit: the 1 always fits
    return float(next(m * decade for m in (5.0, 2.0, 1.0) if m * decade <= limit * (1 + 1e-12)))


def length_text(length: float) -> str:
    """``5 m``, ``0.2 m``, ``20 mm``: model units are metres."""
    if length < 0.1:
        return f"{length * 1000:g} mm"
    return f"{length:g} m"


def force_text(force: float) -> str:
    """``5 kN``, ``0.2 kN``, ``20 N``: a force diagram's lengths are kilonewtons."""
    if force < 0.1:
        return f"{force * 1000:g} N"
    return f"{force:g} kN"


class ScaleBar:
    """A bar of a round length (1, 2 or 5 × 10^k m) at the bottom of a view, measured at the
    depth of the camera's focal point and redrawn before every render.  ``text`` writes a
    length in model units (:func:`length_text`: metres; :func:`force_text` for a force
    diagram)."""

    FRACTION = 0.16  # at most this share of the view's width
    MARGIN = 16  # pixels above the bottom edge
    RIGHT = 0.84  # its right end, as a share of the view's width (the triad is right of it)

    def __init__(self, renderer, text=length_text):
        import vtk

        self.write_length = text
        self.shown = True
        self._renderer = renderer
        self._points = vtk.vtkPoints()
        self._points.SetNumberOfPoints(6)
        lines = vtk.vtkCellArray()
        for a, b in ((0, 1), (2, 3), (4, 5)):  # the bar and its end ticks
            lines.InsertNextCell(2)
            lines.InsertCellPoint(a)
            lines.InsertCellPoint(b)
        poly = vtk.vtkPolyData()
        poly.SetPoints(self._points)
        poly.SetLines(lines)
        mapper = vtk.vtkPolyDataMapper2D()
        mapper.SetInputData(poly)
        self.actor = vtk.vtkActor2D()
        self.actor.SetMapper(mapper)
        self.actor.GetProperty().SetColor(0.2, 0.2, 0.2)
        self.actor.GetProperty().SetLineWidth(2)
        self.text = vtk.vtkTextActor()
        prop = self.text.GetTextProperty()
        prop.SetFontSize(13)
        prop.SetColor(0.2, 0.2, 0.2)
        prop.SetJustificationToCentered()
        renderer.AddViewProp(self.actor)
        renderer.AddViewProp(self.text)
        self.length = 0.0
        renderer.AddObserver("StartEvent", self._on_start)

    def world_per_pixel(self) -> float | None:
        w, h = self._renderer.GetSize()
        if h <= 0 or w <= 0:
            return None
        cam = self._renderer.GetActiveCamera()
        if cam.GetParallelProjection():
            height = 2.0 * cam.GetParallelScale()
        else:
            height = 2.0 * cam.GetDistance() * np.tan(np.radians(cam.GetViewAngle()) / 2.0)
        return float(height / h) if height > 0 else None

    def _on_start(self, *_args) -> None:
        per_px = self.world_per_pixel()
        visible = self.shown and per_px is not None and bool(np.isfinite(per_px))
        self.actor.SetVisibility(visible)
        self.text.SetVisibility(visible)
        if not visible:
            return
        w, _h = self._renderer.GetSize()
        self.length = nice_length(self.FRACTION * w * per_px)
        px = self.length / per_px
        # in the lower right, left of the axes triad (the colour bars hold the bottom middle)
        x1 = self.RIGHT * w
        x0, y = x1 - px, float(self.MARGIN)
        for i, (x, yy) in enumerate(((x0, y), (x1, y), (x0, y - 4), (x0, y + 4), (x1, y - 4))):
            self._points.SetPoint(i, x, yy, 0.0)
        self._points.SetPoint(5, x1, y + 4, 0.0)
        self._points.Modified()
        self.text.SetInput(self.write_length(self.length))
        self.text.SetPosition(0.5 * (x0 + x1), y + 6)
