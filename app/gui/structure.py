"""The Structure layer and the Sun, in every mode: the beams of the result shown and their
shadows on the ground (paper Figs. 22 and 24), and File › Export › Fabrication set.

:class:`StructureLayers` listens to the mode shown (its controller's
:attr:`~app.gui.modes.ModeController.resultChanged`) and to the
:class:`~widgets.structure_panel.StructurePanel`; it builds the beams with
:mod:`solver.fabrication` from the mode's :meth:`~app.gui.modes.ModeController.result_data`
and draws them into that mode's 3D view, so the layer never shows an older result than the
mode's.  The beams are kept until the result or the height changes; a drag of the time slider
only re-casts the shadows.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from PySide6.QtCore import QObject, Slot

from solver.core.errors import InputError, SolverError
from solver.fabrication.beams import build_beams, default_beam_height
from solver.fabrication.shading import (
    elevation_azimuth,
    light_fraction,
    shadow_polygons,
    solar_position,
)
from solver.fabrication.structure import planar_polylines
from widgets.plotting import to_polydata

__all__ = ["FAMILY_COLOURS", "LAYERS", "StructureLayers", "build_structure_dock"]

log = logging.getLogger("planarlines")

LAYERS = ("structure_U", "structure_V", "structure_other", "ground", "shadows")
FAMILY_COLOURS = {"U": "#c8553d", "V": "#2d6a9f", "other": "#6b8f71"}
SHADOW_RESOLUTION = 200  # cells across the footprint for the light fraction shown


class StructureLayers(QObject):
    """Draws the beams and shadows of the mode shown into its viewport.

    ``host_of()`` gives the window's current mode host (its ``controller`` and ``viewport``).
    """

    def __init__(self, panel, host_of, parent: QObject | None = None):
        super().__init__(parent)
        self.panel = panel
        self._host_of = host_of
        self._beams: list | None = None  # of the current result and height
        self._data: Any = None
        self._key: tuple | None = None
        self._drawn_in: set = set()  # viewports holding our layers
        panel.changed.connect(self._on_panel_changed)

    # --------------------------------------------------------------------- inputs

    @Slot()
    def result_changed(self) -> None:
        """A mode's result changed: rebuild if it is the mode shown."""
        host = self._host_of()
        if host is not None and self.sender() not in (None, host.controller):
            return  # another mode's result: it is rebuilt when that mode is shown
        self._beams = None
        self.refresh()

    def mode_shown(self) -> None:
        """The window switched modes."""
        self._beams = None
        self.refresh()

    @Slot()
    def _on_panel_changed(self) -> None:
        self.refresh()

    # -------------------------------------------------------------------- drawing

    def refresh(self) -> None:
        """Draw what the panel asks for, for the result of the mode shown (or clear)."""
        host = self._host_of()
        if host is None:
            return
        settings = self.panel.settings()
        viewport = host.viewport
        for other in list(self._drawn_in):
            if other is not viewport:
                self._clear(other)
        if not (settings["beams"] or settings["sun"]):
            self._clear(viewport)
            self.panel.show_info("")
            return
        try:
            beams = self._current_beams(host, settings["height"])
        except (InputError, SolverError) as exc:
            self._clear(viewport)
            self.panel.show_info(f"No beams: {exc}")
            return
        if beams is None:
            self._clear(viewport)
            self.panel.show_info("No result in this mode yet: run it first.")
            return
        info = [self._beam_info(beams)]
        self._draw_beams(viewport, beams if settings["beams"] else [])
        if settings["sun"]:
            info.append(self._draw_sun(viewport, beams, settings))
        else:
            for name in ("ground", "shadows"):
                self._remove(viewport, name)
        self._drawn_in.add(viewport)
        self.panel.show_info("\n".join(i for i in info if i))
        viewport.render()

    def _current_beams(self, host, height: float):
        key = (id(host.controller), height)
        if self._beams is not None and self._key == key:
            return self._beams
        data = host.controller.result_data()
        if data is None:
            self._beams, self._data = None, None
            return None
        specs, _ = planar_polylines(data.polylines)
        h = height if height > 0 else default_beam_height(data.diagonal)
        self._beams = build_beams(data.vertices, data.faces, specs, height=h)
        self._data, self._key = data, key
        return self._beams

    def _beam_info(self, beams) -> str:
        if not beams:
            return "The result has no planar polylines: no beams."
        families = sorted({b.family for b in beams})
        counts = ", ".join(f"{sum(b.family == f for b in beams)} {f}" for f in families)
        return f"{len(beams)} beams ({counts}), {beams[0].height:.3g} high"

    def _draw_beams(self, viewport, beams) -> None:
        groups: dict[str, list] = {}
        for b in beams:
            groups.setdefault(b.family if b.family in ("U", "V") else "other", []).append(b)
        for family in ("U", "V", "other"):
            name = f"structure_{family}"
            group = groups.get(family)
            if not group:
                self._remove(viewport, name)
                continue
            points, quads = _merged(group)
            viewport.add_layer(
                name,
                to_polydata((points, quads)),
                label=f"Structure: {family} beams",
                color=FAMILY_COLOURS[family],
                opacity=0.9,
                pickable=False,
            )

    def _draw_sun(self, viewport, beams, settings) -> str:
        data = self._data
        sun = solar_position(settings["latitude"], settings["day"], [settings["hour"]])[0]
        elevation, azimuth = (float(a[0]) for a in elevation_azimuth(sun[None]))
        hour = settings["hour"]
        clock = f"{int(hour):02d}:{round(60 * (hour % 1)):02d}"
        if sun[2] <= 1e-3:
            for name in ("ground", "shadows"):
                self._remove(viewport, name)
            return f"At {clock} the sun is below the horizon (elevation {elevation:.1f}°)."
        ground_z = float(data.vertices[:, 2].min())
        lift = 1e-4 * data.diagonal  # the shadows just above the ground, drawn on top of it
        footprint = [data.vertices[f][:, :2] for f in data.faces]
        ground_pts, ground_faces = _ground(data.vertices, data.faces, ground_z)
        viewport.add_layer(
            "ground",
            to_polydata((ground_pts, ground_faces)),
            label="Ground under the roof",
            color="#efe6c8",
            pickable=False,
        )
        if beams:
            points, quads = _merged(beams)
            shadows = shadow_polygons(points, quads, sun, ground_z=ground_z)
            lit = light_fraction(shadows, footprint, resolution=SHADOW_RESOLUTION)
            q = len(shadows)
            pts = np.column_stack([shadows.reshape(-1, 2), np.full(4 * q, ground_z + lift)])
            viewport.add_layer(
                "shadows",
                to_polydata((pts, np.arange(4 * q).reshape(q, 4))),
                label="Shadows of the beams",
                color="#3a3a3a",
                opacity=0.75,
                pickable=False,
            )
        else:
            lit = 1.0
            self._remove(viewport, "shadows")
        return (
            f"Sun at {clock}: elevation {elevation:.1f}°, azimuth {azimuth:.0f}°; "
            f"{100 * lit:.0f} % of the ground under the roof is lit"
        )

    def _remove(self, viewport, name: str) -> None:
        if name in viewport.layer_names():
            viewport.remove_layer(name)

    def _clear(self, viewport) -> None:
        for name in LAYERS:
            self._remove(viewport, name)
        self._drawn_in.discard(viewport)

    # -------------------------------------------------------------------- export

    def fabrication_input(self):
        """The result of the mode shown and the beam height the panel sets (None if none)."""
        host = self._host_of()
        data = None if host is None else host.controller.result_data()
        if data is None:
            return None, 0.0
        height = self.panel.settings()["height"]
        return data, height if height > 0 else default_beam_height(data.diagonal)

    def export(self, folder, *, source: str = "") -> tuple[str, str | None]:
        """Write the fabrication set of the mode shown into ``folder``: ``(message, error)``,
        the status line on success or an error's text (nothing is half-written: every file is
        replaced atomically)."""
        from app.io.fabrication_files import write_fabrication

        data, height = self.fabrication_input()
        if data is None:
            return "", "There is no result in this mode yet: run it first."
        try:
            report = write_fabrication(data, folder, beam_height=height, source=source)
        except (InputError, SolverError) as exc:
            return "", str(exc)
        except OSError as exc:
            return "", f"{folder}: {exc.strerror or exc}"
        c = report["counts"]
        notes = "; ".join(report["notes"])
        message = (
            f"Exported {c['beams']} beams, {c['panels']} panels and {c['nodes']} nodes "
            f"({c['node_types']} types) to {folder}" + (f" — {notes}" if notes else "")
        )
        return message, None


def build_structure_dock(window, host_of) -> StructureLayers:
    """The Structure and sun dock on the right of ``window`` (listed in View › Panels)."""
    from PySide6.QtCore import Qt
    from PySide6.QtWidgets import QDockWidget

    from widgets.structure_panel import StructurePanel

    panel = StructurePanel()
    dock = QDockWidget("Structure and sun", window)
    dock.setObjectName("structureDock")
    dock.setWidget(panel)
    window.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, dock)
    dock.hide()  # opened from View › Panels (the window's saved layout may open it)
    window.docks_menu.addAction(dock.toggleViewAction())
    window.structure_dock = dock
    return StructureLayers(panel, host_of, parent=window)


def _merged(beams) -> tuple[np.ndarray, np.ndarray]:
    """All beam strips as one (points, quads)."""
    points, quads, base = [], [], 0
    for b in beams:
        pts = b.strip_points
        points.append(pts)
        quads.append(b.strip_quads + base)
        base += len(pts)
    return np.vstack(points), np.vstack(quads)


def _ground(vertices, faces, ground_z) -> tuple[np.ndarray, np.ndarray]:
    """The mesh's top view on the ground plane, as quads (other polygons padded)."""
    v = np.column_stack([vertices[:, :2], np.full(len(vertices), ground_z)])
    quads = [f for f in faces if len(f) == 4]
    tris = [np.append(f, f[-1]) for f in faces if len(f) == 3]
    return v, np.asarray(quads + tris, np.int64).reshape(-1, 4)
