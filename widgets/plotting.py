"""Layers on any pyvista plotter, on screen or off: plain functions, no Qt.

:func:`add_layer` and :func:`remove_layer` work the same on a pyvistaqt ``QtInteractor`` and on
a ``pyvista.Plotter(off_screen=True)``, so batch screenshots and tests draw exactly what the
window's :class:`~widgets.viewport.Viewport` draws; :func:`to_polydata` and
:func:`polylines_polydata` turn arrays into pyvista datasets.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "add_layer",
    "layer_visible",
    "polylines_polydata",
    "remove_layer",
    "set_layer_visible",
    "to_polydata",
]


def to_polydata(data):
    """A ``pyvista`` dataset from a dataset, or from ``(vertices (n, 3), faces (m, k))`` arrays.

    ``faces`` may also be a list of index lists of mixed sizes; ``faces=None`` gives a point
    cloud.
    """
    import pyvista as pv

    if isinstance(data, pv.DataSet):
        return data
    if isinstance(data, tuple) and len(data) == 2:
        vertices, faces = data
        vertices = np.asarray(vertices, dtype=np.float64)
        if vertices.ndim != 2 or vertices.shape[1] != 3:
            raise ValueError(f"vertices must have shape (n, 3), got {vertices.shape}")
        if faces is None:
            return pv.PolyData(vertices)
        if isinstance(faces, np.ndarray) and faces.ndim == 2:
            cells = (
                np.hstack([np.full((len(faces), 1), faces.shape[1]), faces])
                .astype(np.int64)
                .ravel()
            )
        else:
            cells = np.array([x for face in faces for x in (len(face), *face)], dtype=np.int64)
        if cells.size and (cells.max() >= len(vertices)):
            raise ValueError("faces refer to vertices that do not exist")
        return pv.PolyData(vertices, faces=cells)
    if isinstance(data, np.ndarray) and data.ndim == 2 and data.shape[1] == 3:
        return pv.PolyData(np.asarray(data, dtype=np.float64))
    raise TypeError(
        f"cannot show {type(data).__name__}: give a pyvista dataset or (vertices, faces)"
    )


def polylines_polydata(polylines: Sequence[np.ndarray], *, values: Sequence[float] | None = None):
    """One ``PolyData`` of line cells from a list of ``(n_i, 3)`` point arrays.

    ``values`` (one per polyline) are stored as the cell array ``"value"`` for colouring each
    polyline differently.
    """
    import pyvista as pv

    points = [np.asarray(p, dtype=np.float64).reshape(-1, 3) for p in polylines]
    points = [p for p in points if len(p) >= 2]
    if not points:
        return pv.PolyData()
    offsets = np.cumsum([0] + [len(p) for p in points[:-1]])
    lines = np.concatenate(
        [
            np.concatenate([[len(p)], np.arange(len(p)) + o])
            for p, o in zip(points, offsets, strict=True)
        ]
    ).astype(np.int64)
    poly = pv.PolyData(np.vstack(points), lines=lines)
    if values is not None:
        kept = [
            v
            for p, v in zip(polylines, values, strict=True)
            if len(np.asarray(p).reshape(-1, 3)) >= 2
        ]
        poly.cell_data["value"] = np.asarray(kept, dtype=np.float64)
    return poly


def add_layer(plotter, name: str, data, **style: Any):
    """Show ``data`` (a pyvista dataset or ``(vertices, faces)``) as the layer ``name``.

    Replaces an earlier layer of the same name; ``style`` goes to ``plotter.add_mesh``
    (``color``, ``scalars``, ``cmap``, ``opacity``, ``show_edges``, ``line_width``,
    ``pickable`` ...).  ``visible=False`` adds it hidden.  Returns the actor.
    """
    visible = style.pop("visible", True)
    # the camera stays where the user put it (pyvista would refit it to every mesh added
    # while no camera was set in code, so an undo or a new result moved the view); framing
    # new geometry is the views' decision (Viewport.reset_camera)
    style.setdefault("reset_camera", False)
    actor = plotter.add_mesh(to_polydata(data), name=name, **style)
    actor.SetVisibility(bool(visible))
    return actor


def remove_layer(plotter, name: str) -> bool:
    """Remove the layer ``name``; False when there was none."""
    if name not in plotter.actors:
        return False
    plotter.remove_actor(name, render=False)
    return True


def set_layer_visible(plotter, name: str, visible: bool) -> None:
    """Show or hide the layer ``name`` (KeyError when there is none)."""
    plotter.actors[name].SetVisibility(bool(visible))


def layer_visible(plotter, name: str) -> bool:
    return bool(plotter.actors[name].GetVisibility())
