"""The P+PQ layers of the 3D view, and their render batching.

:class:`PQScene` draws the reference surface, the asymptotic net, the planes and their sections,
the conjugate field, the warnings, the quad mesh and its planar polylines, fixed vertices and
handles into the P+PQ viewport (the layers of :mod:`app.scene.layers`).  Every render of a large
scene costs tens of milliseconds on a software OpenGL, all on the GUI thread, so the updates of
one turn of the event loop merge into one render, and the live updates of a running solver move
the points of the shown mesh in place and render at most every :data:`LIVE_RENDER_MS`.
"""

from __future__ import annotations

import time

import numpy as np
from PySide6.QtCore import QObject, QTimer, Slot

from app.gui.panels import OUTDATED_OPACITY
from app.scene import layers as scene_layers
from app.scene import render as scene_render

__all__ = ["LIVE_RENDER_MS", "PQScene"]

LIVE_RENDER_MS = 250  # live solver updates redraw the 3D view at most this often
YIELD_LATE_MS = 8.0  # a render due this much earlier waits one more turn of the event loop
# (on a software OpenGL the 3D views render in an economy profile: widgets.viewport)


class PQScene(QObject):
    """The P+PQ layers of ``viewport``; ``colour_by`` is what the reference surface shows."""

    def __init__(self, viewport, parent: QObject | None = None):
        super().__init__(parent)
        self.viewport = viewport
        self.colour_by = "gaussian"
        self._reference: tuple | None = None
        self._reference_bounds: tuple | None = None  # the extent last framed
        self._polyline_index = np.zeros(0, np.int64)
        self._mesh_faces: np.ndarray | None = None
        self._mesh_polygons = 0
        self._handles_shown: dict = {}
        self._last_render = 0.0
        self._render_due = 0.0
        self._render_yielded = False
        self._closing = False
        self._outdated = False  # the mesh shown was made from other inputs: drawn faded
        self._render_timer = QTimer(self)
        self._render_timer.setSingleShot(True)
        self._render_timer.timeout.connect(self._on_render_timer_timeout)
        viewport.layerToggled.connect(self._on_viewport_layerToggled)

    def reference(self) -> tuple | None:
        """``(vertices, faces, gaussian, alpha)`` of the reference surface shown, or None."""
        return self._reference

    def show_asymptotic(self, first, second) -> None:
        layer = scene_layers.asymptotic_layer(first, second)
        self.show_layers([layer], remove=() if layer is not None else ("asymptotic",))

    def clear_asymptotic(self) -> None:
        self.show_layers([], remove=("asymptotic",))

    def show_family(self, normals, offsets, *, live: bool = False) -> None:
        """The planes of the family and their sections with the reference surface."""
        if self._reference is None:
            return
        vertices, faces = self._reference[:2]
        layers = [
            scene_layers.planes_layer(normals, offsets, vertices),
            scene_layers.sections_layer(vertices, faces, normals, offsets),
        ]
        remove = ("sections",) if layers[1] is None else ()
        if live:
            scene_render.apply_layers(self.viewport, layers, remove=remove, render=False)
            self.request_render()
        else:
            self.show_layers(layers, remove=remove)

    def clear_family(self) -> None:
        self.show_layers([], remove=("planes", "sections", "field"))

    def show_field(self, centres, t1, t2, *, length: float) -> None:
        layer = scene_layers.field_layer(centres, t1, t2, length=length)
        if layer is not None and "field" not in self.viewport.layer_names():
            layer.style["visible"] = False  # glyphs on request: they crowd the view
        self.show_layers([layer])

    def show_sectors(self, centre, rays) -> None:
        """The rays of a sector layout and its singular vertices (draggable spheres at
        ``centre``, one point ``(3,)`` or several ``(k, 3)``)."""
        layer = scene_layers.sectors_layer(rays)
        self.show_layers([layer], remove=() if layer else ("sectors",))
        self.viewport.set_singularities(np.asarray(centre, np.float64).reshape(-1, 3))

    def clear_sectors(self) -> None:
        self.show_layers([], remove=("sectors",))
        if self.viewport.singularity_position() is not None:
            self.viewport.set_singularities(None)

    def show_warning_points(self, points) -> None:
        layer = scene_layers.warnings_layer(points)
        remove = ("warning_focus",) + (() if layer else ("warnings",))
        self.show_layers([layer], remove=remove)

    def show_warning_focus(self, point) -> None:
        """The warning selected in the list, marked larger."""
        focus = scene_layers.warnings_layer(np.asarray(point, np.float64)[None])
        if focus is not None:
            focus.name = "warning_focus"
            focus.style.update(point_size=24.0, color="#ffb000")
            scene_render.apply_layers(self.viewport, [focus])
            self.viewport.set_layer_visible("warning_focus", True)

    def show_reference(self, vertices, faces, *, gaussian=None, alpha=None) -> None:
        self._reference = (vertices, faces, gaussian, alpha)
        self.draw_reference()

    def draw_reference(self) -> None:
        if self._reference is None:
            return
        vertices, faces, gaussian, alpha = self._reference
        colour_by = self.colour_by
        layer = scene_layers.reference_layer(
            vertices, faces, colour_by=colour_by, gaussian=gaussian, alpha=alpha
        )
        first = "reference" not in self.viewport.layer_names()
        bounds = (np.min(vertices, axis=0).tolist(), np.max(vertices, axis=0).tolist())
        moved = bounds != self._reference_bounds  # another surface: frame it
        self._reference_bounds = bounds
        self.show_layers([layer])
        if first:
            self.viewport.view_isometric()
        if first or moved:
            self.viewport.reset_camera()

    def clear_reference(self) -> None:
        self._reference = None
        self.show_layers([], remove=("reference", "field", "asymptotic"))

    def show_mesh(
        self,
        vertices,
        faces,
        delta_f,
        polylines,
        plane_of,
        *,
        polygons=(),
        live: bool = False,
        midline_deg=None,
    ):
        same = (
            self._mesh_faces is not None
            and np.array_equal(self._mesh_faces, faces)
            and self._mesh_polygons == len(polygons)
        )
        if same and self._update_mesh_in_place(
            vertices, faces, delta_f, render_now=not live, midline_deg=midline_deg
        ):
            return
        self._mesh_faces = np.array(faces, dtype=np.int64, copy=True)
        self._mesh_polygons = len(polygons)
        layers = [
            scene_layers.quad_mesh_layer(
                vertices, faces, delta_f, polygons, midline_deg=midline_deg
            ),
            scene_layers.polylines_layer(vertices, polylines, plane_of=plane_of),
        ]
        kept = [np.asarray(p, dtype=np.int64) for p in polylines if len(p) >= 2]
        self._polyline_index = np.concatenate(kept) if kept else np.zeros(0, np.int64)
        first = "quad_mesh" not in self.viewport.layer_names()
        with scene_render.deferred_render(self.viewport.plotter):
            scene_render.apply_layers(
                self.viewport, layers, remove=("polylines",) if layers[1] is None else ()
            )
            if first:
                # the quad mesh answers the question now: the planes' sheets, the field, the
                # sections (the polylines lie in the planes) and the design under the mesh
                # step back (their check boxes bring them again).  Each costs a share of every
                # render: on a software OpenGL the design 17 ms and the sections 10 ms of the
                # 110 ms of a 6,000-vertex scene.
                for name in ("planes", "field", "sections", "reference"):
                    if name in self.viewport.layer_names():
                        self.viewport.set_layer_visible(name, False)
                        self._show_bars(name, False)
            self._fade_mesh()
        self._render_soon()  # after this turn of the event loop (see above)

    def set_outdated(self, outdated: bool) -> None:
        """Draw the mesh and its polylines faded while they do not follow the inputs."""
        if outdated != self._outdated:
            self._outdated = outdated
            self._fade_mesh()
            self._render_soon()

    def _fade_mesh(self) -> None:
        if self.viewport.plotter is None:
            return
        self.viewport.set_layers_opacity(
            ("quad_mesh", "polylines"), OUTDATED_OPACITY if self._outdated else 1.0
        )

    def _update_mesh_in_place(
        self, vertices, faces, delta_f, *, render_now: bool, midline_deg=None
    ) -> bool:
        """Move the points of the shown mesh and polylines (a live solver iteration).

        Rebuilding the layers costs several renders; moving points costs one, and at most
        :data:`LIVE_RENDER_MS` apart, so the window stays responsive while the solver runs.
        """
        import pyvista as pv

        actors = self.viewport.plotter.actors
        if "quad_mesh" not in actors:
            return False
        mesh = pv.wrap(actors["quad_mesh"].GetMapper().GetInput())
        if mesh.n_points != len(vertices) or mesh.n_cells != len(delta_f):
            return False
        name = "log10 delta_f" if midline_deg is None else scene_layers.MIDLINE_NAME
        if name not in mesh.cell_data:  # coloured by the other quantity: build it again
            return False
        mesh.points = np.asarray(vertices, dtype=np.float64)
        values = mesh.cell_data[name]
        if midline_deg is None:
            values[:] = np.log10(np.maximum(np.asarray(delta_f, dtype=np.float64), 1e-300))
        else:
            values[:] = np.asarray(midline_deg, dtype=np.float64)
        mesh.cell_data.active_scalars_name = name
        mesh.Modified()
        if "polylines" in actors and self._polyline_index.size:
            lines = pv.wrap(actors["polylines"].GetMapper().GetInput())
            if lines.n_points == self._polyline_index.size:
                lines.points = np.asarray(vertices, dtype=np.float64)[self._polyline_index]
                lines.Modified()
        if render_now:
            # the next turn of the event loop: a live render may just have run, and two
            # renders back to back would hold the window twice as long
            self._arm_render(0)
        else:
            self.request_render()
        return True

    def show_layers(self, layers, *, remove=()) -> None:
        """Add, replace or remove layers of the 3D view; it renders once, after this turn of
        the event loop (an edit updates several layers: each render of a large scene costs
        tens of milliseconds on a software OpenGL, so they merge into one)."""
        scene_render.apply_layers(self.viewport, layers, remove=remove, render=False)
        self._render_soon()

    def _render_soon(self) -> None:
        """Render after this turn of the event loop (requests in the same turn merge)."""
        if not self._render_timer.isActive() or self._render_timer.remainingTime() > 0:
            self._arm_render(0)

    def request_render(self) -> None:
        """Render soon, at most every LIVE_RENDER_MS (renders of the live updates merge)."""
        if not self._render_timer.isActive():
            wait = LIVE_RENDER_MS - (time.monotonic() - self._last_render) * 1000.0
            self._arm_render(max(0, int(wait)))

    def _arm_render(self, ms: int) -> None:
        self._render_due = time.monotonic() + ms / 1000.0
        self._render_yielded = False
        self._render_timer.start(ms)

    @Slot()
    def _on_render_timer_timeout(self) -> None:  # noqa: N802
        if self._closing:
            return
        late_ms = (time.monotonic() - self._render_due) * 1000.0
        if late_ms > YIELD_LATE_MS and not self._render_yielded:
            # the event loop was busy past the render's time (a composition of the window,
            # the previous render): let the input and timers that waited through it go
            # first, one turn of the loop, so the window is not deaf for both pieces at once
            self._render_yielded = True
            self._render_timer.start(0)
            return
        self._render_yielded = False
        self._last_render = time.monotonic()
        self.viewport.render()

    def show_outline(self, loops) -> None:
        """The design's boundary, which a mesh cut to it ends on."""
        layer = scene_layers.outline_layer(loops)
        self.show_layers([layer] if layer else [], remove=() if layer else ("outline",))

    def clear_mesh(self) -> None:
        self._mesh_faces = None
        self.show_layers([], remove=("quad_mesh", "polylines", "fixed"))
        self.show_handles({})

    def show_fixed(self, points) -> None:
        layer = scene_layers.fixed_layer(points)
        self.show_layers([layer], remove=() if layer else ("fixed",))

    def show_handles(self, handles) -> None:
        handles = {int(k): np.asarray(v, float) for k, v in handles.items()}
        same = handles.keys() == self._handles_shown.keys() and all(
            np.array_equal(handles[k], self._handles_shown[k]) for k in handles
        )
        if same:
            return  # the spheres are where they should be (and one may be in the hand)
        self._handles_shown = handles
        self.viewport.set_handles(handles or None)

    def set_pickable(self, points) -> None:
        self.viewport.set_pickable_points(points, layer="quad_mesh")

    def warm_up(self) -> None:
        """Draw each kind of layer once, tiny and out of sight, before the first result.

        VTK compiles a shader program the first time it draws an actor of a new kind; on a
        software OpenGL that took a few hundred milliseconds at the moment the first quad
        mesh arrived.  The compiled programs are cached by the render window.
        """
        if self._closing or self.viewport.plotter is None:
            return
        from widgets.plotting import remove_layer

        square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
        samples = [
            scene_layers.quad_mesh_layer(square, np.array([[0, 1, 2, 3]]), np.array([1e-4])),
            scene_layers.polylines_layer(square, [np.arange(4)], plane_of=[0]),
            scene_layers.fixed_layer(square[:1]),
        ]
        plotter = self.viewport.plotter
        names = []
        for k, layer in enumerate(samples):
            style = {k: v for k, v in layer.style.items() if k != "scalar_bar_args"}
            style["show_scalar_bar"] = False
            name = f"_warm_up_{k}"
            self.viewport.draw_actor(name, layer.data, **style)
            names.append(name)
        try:
            self.viewport.render()  # (after it, the view picks its render profile)
        finally:
            for name in names:
                remove_layer(plotter, name)
            self.viewport.render()

    def close(self) -> None:
        """The window closes: no more renders."""
        self._closing = True
        self._render_timer.stop()

    @Slot(str, bool)
    def _on_viewport_layerToggled(self, name: str, on: bool) -> None:  # noqa: N802
        """A layer's check box: its colour bar goes with it."""
        self._show_bars(name, on)
        self.viewport.render()

    def _show_bars(self, name: str, on: bool) -> None:
        """Show or hide the colour bars of layer ``name``."""
        titles = {
            "quad_mesh": scene_layers.DELTA_F_TITLE,
            "reference": (scene_layers.CURVATURE_TITLE, scene_layers.ALPHA_TITLE),
        }.get(name, ())
        titles = (titles,) if isinstance(titles, str) else titles
        bars = self.viewport.plotter.scalar_bars
        for title in titles:
            if title in bars.keys():
                bars[title].SetVisibility(bool(on))
