"""The 3D view: a pyvistaqt ``QtInteractor`` with toggleable layers and vertex picking.

Scene content is added through :func:`widgets.plotting.add_layer`, a plain function that works
the same on a ``QtInteractor`` and on a ``pyvista.Plotter(off_screen=True)``, so batch
screenshots and tests draw exactly what the window draws.  pyvistaqt (and with it an OpenGL context) is imported
only when a :class:`Viewport` is built, so code that merely imports this module runs without a
display.

Vertex picking (the editing mode of Figs. 19-20: click vertices to fix or free them) projects
the pickable points to the screen with the camera's matrix, keeps those within a few pixels of
the click that are not hidden behind the picked surface, and reports the nearest.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np
from PySide6.QtCore import QEvent, QObject, QPointF, QSize, Qt, QTimer, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QFrame,
    QHBoxLayout,
    QLabel,
    QScrollArea,
    QSizePolicy,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from widgets.plotting import add_layer, layer_visible, remove_layer, set_layer_visible
from widgets.scale_bar import ScaleBar

__all__ = [
    "Viewport",
    "layer_styles",
    "project_points",
]


# A software OpenGL (Mesa llvmpipe on 2 cores) renders on the CPU, on the GUI thread; there the
# view renders in an economy profile, measured on the 6,000-vertex P+PQ scene at 663 x 924
# pixels: 4x multisampling doubled the cost of a render (FXAA smooths the edges instead), the
# five lights of pyvista's light kit cost about 8 ms over a headlight and a fill light, and
# polylines drawn as tubes about 12 ms over flat wide lines; together 65 ms against 38 ms.  Measured
# again on 24 December 2026 (a slower day), each render of that scene: FXAA 96 ms over none
# (202 against 110 ms), the gradient background 9 ms over a plain one.  The profile renders
# neither; pictures (:meth:`Viewport.smooth`) have both.
SOFTWARE_GL = ("llvmpipe", "softpipe", "swiftshader", "software rasterizer")


BACKGROUND = ("#f4f4f2", "#d9dee4")  # bottom and top of the 3D views' gradient
HOVER_LAYER = "_hover"  # the vertex under the pointer while picking (no check box)
HOVER_COLOUR = "#ff8c00"


ECONOMY_LINE_WIDTH = 3.0  # wider cost more: a 6,962-vertex mesh's polylines 32 ms at 5 px, 25 at 3


def _economy_style(style: dict) -> dict:
    """Lines at most :data:`ECONOMY_LINE_WIDTH` wide; a translucent surface with edges (the
    planes) as its opaque edges: blending it cost 50 of the 96 ms of a render of the
    6,000-vertex P+PQ scene under llvmpipe."""
    if float(style.get("line_width", 1.0)) > ECONOMY_LINE_WIDTH:
        style = {**style, "line_width": ECONOMY_LINE_WIDTH}
    if float(style.get("opacity", 1.0)) >= 1.0 or not style.get("show_edges"):
        return style
    out = dict(style)
    out.update(
        style="wireframe",
        opacity=1.0,
        color=style.get("edge_color", style.get("color")),
        show_edges=False,
        line_width=1.0,
    )
    out.pop("edge_color", None)
    return out


def renderer_string(ren_win) -> str:
    """The OpenGL renderer of a render window that has rendered ('' when unknown)."""
    caps = ren_win.ReportCapabilities() or ""
    line = next((x for x in caps.splitlines() if "renderer string" in x.lower()), "")
    return line.split(":", 1)[-1].strip()


def is_software_gl(renderer: str) -> bool:
    return any(name in renderer.lower() for name in SOFTWARE_GL)


def project_points(renderer, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Display coordinates of world points, vectorised.

    Returns
    -------
    xy : (n, 2) float64
        VTK display coordinates (pixels, origin at the bottom left of the render window).
    depth : (n,) float64
        Distance in front of the camera along its view direction.
    in_view : (n,) bool
        Inside the view frustum.
    """
    width, height = renderer.GetSize()
    origin_x, origin_y = renderer.GetOrigin()
    camera = renderer.GetActiveCamera()
    matrix = camera.GetCompositeProjectionTransformMatrix(width / max(height, 1), -1.0, 1.0)
    m = np.array([[matrix.GetElement(i, j) for j in range(4)] for i in range(4)])
    homogeneous = np.c_[points, np.ones(len(points))] @ m.T
    w = homogeneous[:, 3]
    safe_w = np.where(np.abs(w) > 1e-300, w, 1e-300)
    ndc = homogeneous[:, :3] / safe_w[:, None]
    xy = np.c_[
        (ndc[:, 0] + 1.0) * 0.5 * width + origin_x, (ndc[:, 1] + 1.0) * 0.5 * height + origin_y
    ]
    direction = np.asarray(camera.GetDirectionOfProjection())
    depth = (points - np.asarray(camera.GetPosition())) @ direction
    in_view = (w > 0) & (np.abs(ndc) <= 1.0).all(axis=1)
    return xy, depth, in_view


# ---------------------------------------------------------------------------------------------
# The widget
# ---------------------------------------------------------------------------------------------


class _ClickFilter(QObject):
    """Turns a press and release without a drag on the 3D view into a click; with handle
    dragging on, a press on a vertex that has no handle yet and a drag make one and move it
    at once (the camera does not orbit)."""

    def __init__(self, viewport: Viewport):
        super().__init__(viewport)
        self._viewport = viewport
        self._press: QPointF | None = None
        self._drag: int | None = None  # the vertex pressed on, to drag as a new handle
        self._dragging = False

    def eventFilter(self, watched, event):  # noqa: N802 - Qt override
        kind = event.type()
        vp = self._viewport
        if kind == QEvent.Type.Wheel or (
            kind == QEvent.Type.MouseMove
            and event.buttons() != Qt.MouseButton.NoButton
            and self._drag is None
        ):
            vp.camera_moved_by_user()  # a zoom, or a drag that orbits or pans
        if kind == QEvent.Type.MouseButtonPress and event.button() == Qt.MouseButton.LeftButton:
            self._press = event.position()
            self._drag, self._dragging = None, False
            if vp.drags_handles() and vp.picking_enabled():
                index = vp.pick_vertex(event.position().x(), event.position().y())
                if index >= 0 and not vp.has_handle(index):
                    self._drag = index
                    return True  # no orbit: this press may become a handle's drag
        elif kind == QEvent.Type.MouseMove and self._drag is not None and self._press is not None:
            moved = math.hypot(
                event.position().x() - self._press.x(), event.position().y() - self._press.y()
            )
            if not self._dragging and moved > vp.CLICK_SLOP:
                self._dragging = True
                vp.vertexPicked.emit(self._drag)  # Handles: the vertex becomes a handle
            if self._dragging:
                vp.handleMoved.emit(self._drag, vp.drag_position(self._drag, event.position()))
            return True
        elif kind == QEvent.Type.MouseMove and self._press is None:
            vp._hover(event.position())  # no button: which vertex a click would pick
        elif kind == QEvent.Type.Leave:
            vp._hover(None)
        elif kind == QEvent.Type.MouseButtonRelease and event.button() == Qt.MouseButton.LeftButton:
            press, self._press = self._press, None
            drag, self._drag = self._drag, None
            if drag is not None and self._dragging:
                self._dragging = False
                vp.handleReleased.emit(drag, vp.drag_position(drag, event.position()))
                return True
            if press is not None:
                moved = math.hypot(
                    event.position().x() - press.x(), event.position().y() - press.y()
                )
                if moved <= vp.CLICK_SLOP:
                    vp._on_interactor_clicked(event.position())
            return drag is not None
        return False  # VTK still sees every other event (rotate, zoom, pan)


class Viewport(QWidget):
    """A 3D view with a layer panel, camera buttons and vertex picking.

    Parameters
    ----------
    show_layer_panel : bool
        Show the check boxes that toggle the layers.
    guides : bool
        An axes triad (lower right) and a scale bar in model units (bottom), both following
        the camera.

    Signals
    -------
    layerToggled(str, bool)
        A layer's check box was toggled by the user.
    vertexPicked(int)
        The index (into the points given to :meth:`set_pickable_points`) of the vertex
        clicked while picking is enabled.
    vertexHovered(int)
        While picking, the vertex under the pointer changed (the one a click would pick,
        marked in the view; -1: none).
    pickMissed(str)
        Such a click found no vertex: why, for the status bar (no vertex near enough, or
        the ones near hidden behind the surface).
    handleMoved(int, object)
        ``(vertex index, (3,) float64 position)`` live while a handle sphere is dragged.
    handleReleased(int, object)
        The same once the drag ends.
    singularityMoved(int, object), singularityReleased(int, object)
        ``(sphere index, (3,) float64 position)`` of a singular vertex's sphere while it is
        dragged, and once the drag ends.
    """

    layerToggled = Signal(str, bool)
    vertexPicked = Signal(int)
    vertexHovered = Signal(int)
    pickMissed = Signal(str)
    handleMoved = Signal(int, object)
    handleReleased = Signal(int, object)
    singularityMoved = Signal(int, object)
    singularityReleased = Signal(int, object)

    CLICK_SLOP = 4.0
    PICK_TOLERANCE = 12.0

    def __init__(
        self, parent: QWidget | None = None, *, show_layer_panel: bool = True, guides: bool = True
    ):
        super().__init__(parent)
        from widgets.interactor import interactor_class  # pyvistaqt needs a display

        self._frame_when_shown = False  # reset_camera was asked while hidden
        self._legend = ""
        self._last_miss = ""  # why the last pick found no vertex
        self._drags_handles = False
        # frames shown a turn of the event loop after their render (widgets/interactor.py)
        self._plotter = interactor_class()(self, auto_update=False)
        # Not a native window of its own, though that would be cheaper: a QOpenGLWidget makes
        # Qt compose the whole top-level window through OpenGL on every repaint of any widget
        # that shares its window (under Xvfb and llvmpipe at 1600 x 1000, about 18 ms), but
        # with a native GL child every dialog the window opens (Qt 6.12, Xvfb) was drawn
        # black.  The window gives the widgets that repaint often native windows instead
        # (widgets/native.py).
        self._plotter.set_background(BACKGROUND[0], top=BACKGROUND[1])
        self._checks: dict[str, QCheckBox] = {}
        self._pick_points: np.ndarray | None = None
        self._pick_layer: str | None = None
        self._picking = False
        self._fitted = False  # framed by reset_camera and not moved since (resizes reframe)
        self._hovered = -1
        self._closed = False
        self._handle_widgets: dict[int, Any] = {}
        self._singularity_widgets: list[Any] = []
        self._economy = False  # the software-OpenGL profile (decided after the first render)
        self._gl_checked = False
        self.renderer_name = ""  # the OpenGL renderer string, after the first render
        self._gl_observer = self._plotter.ren_win.AddObserver("EndEvent", self._on_first_render)
        self.guides = guides
        self.scale_bar: ScaleBar | None = None
        if guides:
            # the triad in the lower right (the legend text holds the lower left); the scale
            # bar is measured at the focal point's depth, as a drawing's scale
            self._plotter.add_axes(
                interactive=False, line_width=2, viewport=(0.86, 0.0, 1.0, 0.16), color="#333333"
            )
            self.scale_bar = ScaleBar(self._plotter.renderer)

        self._panel = QFrame()
        self._panel.setObjectName("layerPanel")
        self._panel.setFrameShape(QFrame.Shape.StyledPanel)
        self._panel.setSizePolicy(QSizePolicy.Policy.Fixed, QSizePolicy.Policy.Expanding)
        panel_layout = QVBoxLayout(self._panel)
        panel_layout.setContentsMargins(8, 8, 8, 8)
        panel_layout.setSpacing(4)
        title = QLabel("Layers")
        bold = title.font()
        bold.setBold(True)
        title.setFont(bold)
        panel_layout.addWidget(title)
        self._checks_box = QWidget()
        self._checks_layout = QVBoxLayout(self._checks_box)
        self._checks_layout.setContentsMargins(0, 0, 0, 0)
        self._checks_layout.setSpacing(2)
        self._checks_layout.addStretch(1)
        scroll = QScrollArea()
        scroll.setWidget(self._checks_box)
        scroll.setWidgetResizable(True)
        scroll.setFrameShape(QFrame.Shape.NoFrame)
        scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        panel_layout.addWidget(scroll, 1)
        views = QHBoxLayout()
        views.setSpacing(2)
        for text, tip, slot in (
            ("Top", "View from above (plan)", self.view_top),
            ("Front", "View along +y (elevation)", self.view_front),
            ("Iso", "Isometric view", self.view_isometric),
            ("Fit", "Fit everything into the view", self.reset_camera),
        ):
            button = QToolButton()
            button.setText(text)
            button.setToolTip(tip)
            button.clicked.connect(slot)
            views.addWidget(button)
        panel_layout.addLayout(views)
        self._panel.setMinimumWidth(170)
        self._panel.setVisible(show_layer_panel)

        layout = QHBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.setSpacing(0)
        layout.addWidget(self._plotter.interactor, 1)
        layout.addWidget(self._panel)

        self._click_filter = _ClickFilter(self)
        self._plotter.interactor.installEventFilter(self._click_filter)

    # ----------------------------------------------------------------------- API

    @property
    def plotter(self):
        """The pyvistaqt ``QtInteractor`` (a pyvista plotter and a QWidget)."""
        return self._plotter

    def add_layer(
        self, name: str, data, *, label: str | None = None, tooltip: str = "", **style: Any
    ):
        """Add or replace the layer ``name`` (see :func:`add_layer`) with a check box ``label``.

        Replacing a layer keeps the visibility the user chose.  Returns the actor.  (``label``
        names the check box; pass pyvista's legend label, if ever needed, through
        :func:`add_layer` directly.)
        """
        if name in self._checks:
            style.setdefault("visible", self._checks[name].isChecked())
        actor = self.draw_actor(name, data, **style)
        check = self._checks.get(name)
        if check is None:
            check = QCheckBox(label or name)
            check.setObjectName(f"layer_{name}")
            check.toggled.connect(lambda on, layer=name: self._on_check_toggled(layer, on))
            self._checks_layout.insertWidget(self._checks_layout.count() - 1, check)
            self._checks[name] = check
        elif label:
            check.setText(label)
        if tooltip:
            check.setToolTip(tooltip)
        blocked = check.blockSignals(True)
        check.setChecked(bool(actor.GetVisibility()))
        check.blockSignals(blocked)
        self._plotter.render()
        return actor

    def draw_actor(self, name: str, data, **style: Any):
        """Add or replace the actor ``name`` in this view's render profile (the economy
        profile's lines), with no check box and no render; returns it.  Every actor of a
        layer goes through here, so a replaced layer keeps the profile as a new one does."""
        if self._economy:
            style = _economy_style({**style, "render_lines_as_tubes": False})
        return add_layer(self._plotter, name, data, **style)

    def remove_layer(self, name: str) -> None:
        remove_layer(self._plotter, name)
        check = self._checks.pop(name, None)
        if check is not None:
            check.setParent(None)
            check.deleteLater()
        self._plotter.render()

    def layer_names(self) -> list[str]:
        return list(self._checks)

    def set_layers_opacity(self, names, opacity: float) -> None:
        """Draw the layers ``names`` that exist at this opacity (1: opaque), not rendering."""
        actors = self._plotter.actors
        for name in names:
            if name in actors:
                actors[name].GetProperty().SetOpacity(float(opacity))

    def show_scale_bar(self, text=None, *, shown: bool = True) -> None:
        """Show the scale bar (made on first use, also in a view without guides), its lengths
        written by ``text`` (metres by default; :func:`widgets.scale_bar.force_text` for a
        force diagram), or hide it with ``shown=False``.  Not rendering."""
        if self.scale_bar is None:
            if not shown:
                return
            self.scale_bar = ScaleBar(self._plotter.renderer)
        if text is not None:
            self.scale_bar.write_length = text
        self.scale_bar.shown = bool(shown)

    def set_legend(self, text: str | None) -> None:
        """A legend in the view's lower left corner (units, what sizes and colours mean);
        None removes it."""
        self._legend = text or ""
        if text:
            self._plotter.add_text(
                text, position="lower_left", font_size=9, color="#333333", name="legend"
            )
        else:
            self._plotter.remove_actor("legend", render=False)
        self._plotter.render()

    def legend(self) -> str:
        """The legend's text ('' when there is none)."""
        return self._legend

    def is_layer_visible(self, name: str) -> bool:
        return layer_visible(self._plotter, name)

    def set_layer_visible(self, name: str, visible: bool) -> None:
        """Show or hide a layer and its check box; emits nothing."""
        set_layer_visible(self._plotter, name, visible)
        check = self._checks.get(name)
        if check is not None:
            blocked = check.blockSignals(True)
            check.setChecked(bool(visible))
            check.blockSignals(blocked)
        self._plotter.render()

    def layer_check(self, name: str) -> QCheckBox:
        """The check box of a layer (for tests and for wiring shortcuts)."""
        return self._checks[name]

    def set_pickable_points(self, points, *, layer: str | None = None) -> None:
        """The vertices a click can pick, ``(n, 3)``; ``layer`` is the surface that hides them."""
        self._pick_points = (
            None if points is None else np.array(points, dtype=np.float64).reshape(-1, 3)
        )
        self._pick_layer = layer
        self._hover(None)

    def set_picking_enabled(self, enabled: bool) -> None:
        """Turn vertex picking on (editing mode) or off."""
        self._picking = bool(enabled)
        if not self._picking:
            self._hover(None)
        self._plotter.interactor.setCursor(
            Qt.CursorShape.PointingHandCursor if self._picking else Qt.CursorShape.ArrowCursor
        )

    def picking_enabled(self) -> bool:
        return self._picking

    def hovered_vertex(self) -> int:
        """The vertex a click would pick now (marked in the view), or -1."""
        return self._hovered

    def _hover(self, position: QPointF | None) -> None:
        """Mark the vertex under the pointer while picking (an orange sphere)."""
        index = -1
        if position is not None and self._picking and not self._closed:
            index = self.pick_vertex(position.x(), position.y())
        if index == self._hovered:
            return
        self._hovered = index
        plotter = self._plotter
        if index < 0 or self._pick_points is None:
            if HOVER_LAYER in plotter.actors:
                plotter.remove_actor(HOVER_LAYER, render=False)
        else:
            import pyvista as pv

            plotter.add_mesh(
                pv.PolyData(self._pick_points[index : index + 1]),
                name=HOVER_LAYER,
                color=HOVER_COLOUR,
                point_size=18,
                render_points_as_spheres=True,
                pickable=False,
                reset_camera=False,
            )
        self.vertexHovered.emit(index)
        plotter.render()

    def has_handle(self, index: int) -> bool:
        """Whether the vertex ``index`` has a handle sphere now."""
        return int(index) in self._handle_widgets

    def set_drags_handles(self, on: bool) -> None:
        """Handles mode: a press on a vertex and a drag make it a handle and move it."""
        self._drags_handles = bool(on)

    def drags_handles(self) -> bool:
        return self._drags_handles

    def drag_position(self, index: int, position: QPointF) -> np.ndarray:
        """Where the vertex ``index`` goes when dragged to widget ``position``: under the
        mouse, at the vertex's depth in the view (so it moves parallel to the screen)."""
        renderer = self._plotter.renderer
        point = np.asarray(self._pick_points[index], dtype=np.float64)
        renderer.SetWorldPoint(*point, 1.0)
        renderer.WorldToDisplay()
        depth = renderer.GetDisplayPoint()[2]
        ratio = self._ratio()
        x = position.x() * ratio
        y = (self._plotter.interactor.height() - position.y()) * ratio
        renderer.SetDisplayPoint(x, y, depth)
        renderer.DisplayToWorld()
        world = np.asarray(renderer.GetWorldPoint(), dtype=np.float64)
        return world[:3] / world[3] if world[3] else world[:3]

    def point_to_widget(self, point) -> QPointF:
        """Widget coordinates (of the 3D view) where a world point appears."""
        xy, _, _ = project_points(
            self._plotter.renderer, np.asarray(point, dtype=np.float64).reshape(1, 3)
        )
        return self._display_to_widget(xy[0])

    def pick_vertex(self, x: float, y: float) -> int:
        """Index of the visible pickable vertex nearest to widget position ``(x, y)``, or -1."""
        if self._pick_points is None or len(self._pick_points) == 0:
            return -1
        renderer = self._plotter.renderer
        xy, depth, in_view = project_points(renderer, self._pick_points)
        ratio = self._ratio()
        click = np.array([x * ratio, (self._plotter.interactor.height() - y) * ratio])
        distance = np.hypot(*(xy - click).T) / ratio
        candidates = np.flatnonzero(in_view & (distance <= self.PICK_TOLERANCE))
        if candidates.size == 0:
            shown = distance[in_view]
            self._last_miss = (
                f"No vertex within {self.PICK_TOLERANCE:.0f} px of the click"
                + (f" (the nearest is {shown.min():.0f} px away)" if shown.size else "")
                + ": click on a vertex"
            )
            return -1
        hit = self._surface_depth(click)
        if hit is not None:
            span = float(np.ptp(self._pick_points, axis=0).max()) or 1.0
            visible = depth[candidates] <= hit + 0.02 * span
            if not visible.any():
                self._last_miss = "The vertices near the click are hidden behind the surface"
                return -1
            candidates = candidates[visible]
        return int(candidates[np.argmin(distance[candidates])])

    def set_handles(
        self, handles: Mapping[int, Sequence[float]] | None, *, radius: float | None = None
    ) -> None:
        """Show draggable yellow spheres at the handle vertices ``{index: (x, y, z)}``.

        Dragging one (left button on the sphere) emits :attr:`handleMoved` live and
        :attr:`handleReleased` at the end (Figs. 19-20: the solver follows the handle).
        ``radius`` defaults to 1.5 % of the scene's diagonal.  ``None`` or ``{}`` removes them.
        """
        for widget in self._handle_widgets.values():
            widget.Off()
            widget.RemoveAllObservers()
        self._handle_widgets = {}
        if handles:
            radius = self._sphere_radius(radius)
            for index, position in handles.items():
                widget = self._sphere_widget(
                    position,
                    radius,
                    (1.0, 0.83, 0.0),
                    lambda obj, _e, i=int(index): self._on_handle_moved(i, obj),
                    lambda obj, _e, i=int(index): self._on_handle_released(i, obj),
                )
                self._handle_widgets[int(index)] = widget
        self._plotter.render()

    def _sphere_radius(self, radius: float | None) -> float:
        """``radius``, or 1.5 % of the scene's diagonal."""
        if radius is not None:
            return float(radius)
        bounds = np.asarray(self._plotter.renderer.ComputeVisiblePropBounds(), dtype=np.float64)
        diagonal = (
            float(np.linalg.norm(bounds[1::2] - bounds[::2])) if np.isfinite(bounds).all() else 0.0
        )
        return 0.015 * diagonal if diagonal > 0 else 0.05

    def _sphere_widget(self, position, radius: float, colour, on_move, on_release):
        """A draggable sphere at ``position`` (left button), calling back while and after."""
        import vtk

        widget = vtk.vtkSphereWidget()
        widget.SetInteractor(self._plotter.iren.interactor)
        widget.SetCurrentRenderer(self._plotter.renderer)
        widget.SetRepresentationToSurface()
        widget.GetSphereProperty().SetColor(*colour)
        widget.GetSelectedSphereProperty().SetColor(1.0, 0.55, 0.0)
        widget.SetThetaResolution(20)
        widget.SetPhiResolution(14)
        widget.SetRadius(float(radius))
        widget.SetCenter(*np.asarray(position, dtype=np.float64).reshape(3))
        widget.ScaleOff()  # the right button zooms the view, not the sphere
        widget.AddObserver("InteractionEvent", on_move)
        widget.AddObserver("EndInteractionEvent", on_release)
        widget.On()
        return widget

    def set_singularity(self, position, *, radius: float | None = None) -> None:
        """Show the singular vertex of a mesh in sectors as a draggable orange sphere at
        ``position`` (``(3,)``); ``None`` removes it (see :meth:`set_singularities`)."""
        self.set_singularities(
            None if position is None else np.asarray(position, np.float64).reshape(1, 3),
            radius=radius,
        )

    def set_singularities(self, positions, *, radius: float | None = None) -> None:
        """Show the singular vertices of a mesh in sectors as draggable orange spheres at
        ``positions`` (``(k, 3)``); dragging sphere ``i`` emits :attr:`singularityMoved`
        live and :attr:`singularityReleased` at the end, with ``i``.  ``None`` removes them."""
        p = np.zeros((0, 3)) if positions is None else np.asarray(positions, np.float64)
        p = p.reshape(-1, 3)
        widgets = self._singularity_widgets
        # spheres kept move (they are not made again: this may run from a drag's own end)
        for w in widgets[p.shape[0] :]:
            w.Off()
            w.RemoveAllObservers()
        del widgets[p.shape[0] :]
        for i, w in enumerate(widgets):
            w.SetCenter(*p[i])
            if radius is not None:
                w.SetRadius(1.4 * float(radius))
        for i in range(len(widgets), p.shape[0]):

            def released(obj, _e, i=i) -> None:
                # after VTK's handler returns: a slot may remove the sphere
                q = np.array(obj.GetCenter(), dtype=np.float64)
                QTimer.singleShot(0, lambda: self.singularityReleased.emit(i, q))

            widgets.append(
                self._sphere_widget(
                    p[i],
                    1.4 * self._sphere_radius(radius),
                    (1.0, 0.5, 0.05),
                    lambda obj, _e, i=i: self.singularityMoved.emit(
                        i, np.array(obj.GetCenter(), dtype=np.float64)
                    ),
                    released,
                )
            )
        self._plotter.render()

    def singularity_position(self) -> np.ndarray | None:
        """Where the (first) singular vertex's sphere is now (None when none is shown)."""
        w = self._singularity_widgets
        return None if not w else np.array(w[0].GetCenter(), dtype=np.float64)

    def singularity_positions(self) -> np.ndarray:
        """Where the singular vertices' spheres are now, ``(k, 3)``."""
        return np.array(
            [w.GetCenter() for w in self._singularity_widgets], dtype=np.float64
        ).reshape(-1, 3)

    def handle_positions(self) -> dict[int, np.ndarray]:
        """Where the handle spheres are now."""
        return {
            i: np.array(w.GetCenter(), dtype=np.float64) for i, w in self._handle_widgets.items()
        }

    def camera(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """``(position, focal_point, view_up)``."""
        position, focal, up = self._plotter.camera_position
        return tuple(map(float, position)), tuple(map(float, focal)), tuple(map(float, up))

    def set_camera(self, position, focal_point, view_up) -> None:
        self._plotter.camera_position = [tuple(position), tuple(focal_point), tuple(view_up)]
        self._fitted = False
        self._plotter.render()

    def reset_camera(self) -> None:
        """Frame everything shown; a hidden view (another mode's) frames itself when shown,
        at its real size (a camera reset at no size left the view empty).

        The view stays framed while it is resized (docks, the window) until the user moves
        the camera (a drag or the wheel in the view) or it is set in code.
        """
        if not self.isVisible():
            self._frame_when_shown = True
            return
        self._frame_when_shown = False
        self._plotter.reset_camera()
        self._fitted = True
        self._plotter.render()

    def camera_moved_by_user(self) -> None:
        """The user took the camera: resizes no longer reframe the view."""
        self._fitted = False

    def showEvent(self, event) -> None:  # noqa: N802 - Qt override
        super().showEvent(event)
        if self._frame_when_shown:
            QTimer.singleShot(0, self.reset_camera)  # after the layout gave the view its size

    def resizeEvent(self, event) -> None:  # noqa: N802 - Qt override
        super().resizeEvent(event)
        if self._fitted and self.isVisible():
            QTimer.singleShot(0, self._refit)  # after the render window took its new size

    def _refit(self) -> None:
        if self._fitted and not self._closed and self.isVisible():
            self._plotter.reset_camera()
            self._plotter.render()

    def view_top(self) -> None:
        self._plotter.view_xy()
        self._fitted = True
        self._plotter.render()

    def view_front(self) -> None:
        self._plotter.view_xz()
        self._fitted = True
        self._plotter.render()

    def view_isometric(self) -> None:
        self._plotter.view_isometric()
        self._fitted = True
        self._plotter.render()

    def render(self) -> None:
        """Render now (normally the view renders itself when it changes)."""
        self._plotter._render()

    # ------------------------------------------------------------ render quality

    def software_gl(self) -> bool:
        """True when the view renders with a software OpenGL (known after its first render)."""
        return is_software_gl(self.renderer_name)

    def economy(self) -> bool:
        """True when the economy profile is on (see :meth:`set_economy`)."""
        return self._economy

    def set_economy(self, on: bool) -> None:
        """Render cheaply: no multisampling and no FXAA, a plain background, two lights, flat
        wide lines, and translucent layers blended without order-independent transparency.

        Switched on by itself after the first render when the OpenGL is a software
        rasteriser (:data:`SOFTWARE_GL`): every render runs on the GUI thread, and these
        cut its cost there by more than half.  Layers added later follow the profile.
        Pictures of the view are smoothed all the same (:meth:`smooth`).
        """
        import pyvista as pv

        self._economy = bool(on)
        plotter = self._plotter
        renderer = plotter.renderer
        if on:
            plotter.ren_win.SetMultiSamples(0)
            plotter.remove_all_lights()
            plotter.add_light(pv.Light(light_type="headlight"))
            # a fill light from above left keeps small spheres (fixed vertices) bright
            plotter.add_light(
                pv.Light(position=(-1.0, 1.0, 2.0), light_type="camera light", intensity=0.5)
            )
            for actor in plotter.actors.values():
                prop = actor.GetProperty() if hasattr(actor, "GetProperty") else None
                if prop is not None and hasattr(prop, "SetRenderLinesAsTubes"):
                    prop.SetRenderLinesAsTubes(False)
                    prop.SetLineWidth(min(prop.GetLineWidth(), ECONOMY_LINE_WIDTH))
            plotter.set_background(BACKGROUND[0])
        else:
            plotter.remove_all_lights()
            plotter.enable_lightkit()
            plotter.set_background(BACKGROUND[0], top=BACKGROUND[1])
        renderer.SetUseFXAA(False)
        # translucent layers (the planes) blend unsorted: the sorting pass cost 10 ms a render
        renderer.SetUseOIT(not on)

    @contextmanager
    def smooth(self):
        """For a picture of the view: in the economy profile, FXAA and the gradient
        background while the block runs (a grab of the window renders the view again)."""
        if not self._economy or self._closed:
            yield
            return
        plotter = self._plotter
        plotter.renderer.SetUseFXAA(True)
        plotter.set_background(BACKGROUND[0], top=BACKGROUND[1])
        try:
            yield
        finally:
            if not self._closed:
                plotter.renderer.SetUseFXAA(False)
                plotter.set_background(BACKGROUND[0])

    def shutdown(self) -> None:
        """Release the render window (idempotent; also done on close)."""
        if not self._closed:
            self._closed = True
            for widget in [*self._handle_widgets.values(), *self._singularity_widgets]:
                if widget is not None:
                    widget.Off()
                    widget.RemoveAllObservers()
            self._handle_widgets = {}
            self._singularity_widgets = []
            self._plotter.interactor.removeEventFilter(self._click_filter)
            self._plotter.close()

    def sizeHint(self) -> QSize:  # noqa: N802 - Qt override
        return QSize(720, 540)

    def closeEvent(self, event):  # noqa: N802 - Qt override
        self.shutdown()
        super().closeEvent(event)

    # ---------------------------------------------------------------- internals

    def _ratio(self) -> float:
        return float(self._plotter.interactor.devicePixelRatioF() or 1.0)

    def _display_to_widget(self, xy) -> QPointF:
        ratio = self._ratio()
        return QPointF(xy[0] / ratio, self._plotter.interactor.height() - xy[1] / ratio)

    def _surface_depth(self, click_display: np.ndarray) -> float | None:
        """Depth of the first surface under the click (the pick layer, else any pickable)."""
        import vtk

        picker = vtk.vtkCellPicker()
        picker.SetTolerance(1e-4)
        if self._pick_layer is not None and self._pick_layer in self._plotter.actors:
            actor = self._plotter.actors[self._pick_layer]
            if not actor.GetVisibility():
                return None  # a hidden surface hides nothing
            picker.PickFromListOn()
            picker.AddPickList(actor)
        if not picker.Pick(
            float(click_display[0]), float(click_display[1]), 0.0, self._plotter.renderer
        ):
            return None
        camera = self._plotter.renderer.GetActiveCamera()
        point = np.asarray(picker.GetPickPosition())
        return float(
            (point - np.asarray(camera.GetPosition()))
            @ np.asarray(camera.GetDirectionOfProjection())
        )

    def _on_first_render(self, *_args) -> None:
        """After the first render (the OpenGL context exists): choose the render profile."""
        if self._gl_checked:
            return
        self._gl_checked = True
        self._plotter.ren_win.RemoveObserver(self._gl_observer)
        self.renderer_name = renderer_string(self._plotter.ren_win)
        if is_software_gl(self.renderer_name):
            # not inside the render that is ending: on the next turn of the event loop
            QTimer.singleShot(0, self._on_software_gl_found)

    def _on_software_gl_found(self) -> None:
        if self._closed:
            return
        self.set_economy(True)
        self._plotter.render()

    def _on_interactor_clicked(self, position: QPointF) -> None:
        if not self._picking:
            return
        self._last_miss = ""
        index = self.pick_vertex(position.x(), position.y())
        if index >= 0:
            self.vertexPicked.emit(index)
        elif self._last_miss:
            self.pickMissed.emit(self._last_miss)

    def _on_handle_moved(self, index: int, widget) -> None:
        self.handleMoved.emit(index, np.array(widget.GetCenter(), dtype=np.float64))

    def _on_handle_released(self, index: int, widget) -> None:
        self.handleReleased.emit(index, np.array(widget.GetCenter(), dtype=np.float64))

    def _on_check_toggled(self, name: str, on: bool) -> None:
        if name in self._plotter.actors:
            set_layer_visible(self._plotter, name, on)
            self._plotter.render()
        self.layerToggled.emit(name, on)


def layer_styles() -> Mapping[str, dict]:
    """Suggested styles for the layers of the window (the app may override them)."""
    return {
        "surface": {"color": "#d8d2c4", "smooth_shading": True, "specular": 0.2},
        "asymptotic": {"color": "#1f4e79", "line_width": 2.0},
        "planes": {"color": "#4aa3df", "opacity": 0.25, "pickable": False},
        "sections": {"color": "#c0392b", "line_width": 3.0},
        "quad_mesh": {"show_edges": True, "edge_color": "#333333", "line_width": 1.0},
        "fixed": {"color": "#ff69b4", "point_size": 14.0, "render_points_as_spheres": True},
        "handles": {"color": "#ffd400", "point_size": 16.0, "render_points_as_spheres": True},
    }
