"""The funicular mode's widgets: the :class:`~app.gui.funicular.view.FunicularView` the window shows.

The panel (docked on the left) holds the design — kind, grid, size, rise, *Make design* —, the
supports (picked in the 3D view, or *Boundary* / *Corners*), the area load on a logarithmic
slider, the vertical planes, iterations and *P+PQ+F*, the λ sliders with the static term
(Eq. 11), Run and Stop.  Its side widget (docked on the right) holds the result's figures, a
small second 3D view with the reciprocal force diagram M̄* or the Airy stress surface Φ
(Section 3.2.1), and the energies of every iteration.  In the mode's own 3D view the result is
drawn as coloured edges — compression (w > 0) blue, tension (w < 0) red, the tube radius growing
with |w| · length — with the *Loads* layer (a downward arrow at every free vertex, ∝ p_i).

Every edit goes to the :class:`~app.gui.funicular.controller.FunicularController`.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt, Signal, Slot
from PySide6.QtWidgets import (
    QButtonGroup,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QRadioButton,
    QSlider,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from app.gui.funicular.view import FunicularView, run_text
from app.gui.panels import (
    OUTDATED_OPACITY,
    DockSpec,
    OutdatedBanner,
    convergence_text,
    hide_solver_options,
    shown_energies,
)
from app.jobs.funicular import REFERENCE_LOAD
from app.project import mode_states
from app.scene.layers import (
    AIRY_TITLE,
    DASHED_ENERGIES,
    ENERGY_COLORS,
    ENERGY_LABELS,
    colour_bar,
)
from app.scene.render import show_colour_bar
from app.scene.structures import (
    MAX_LOAD_ARROWS,
    airy_display,
    arrow_glyphs,
    edge_force_style,
    edge_lines,
    load_arrows,
    tubes,
)
from widgets.energy_plot import EnergyPlot
from widgets.plotting import to_polydata
from widgets.scale_bar import force_text
from widgets.weights import WeightSliders

__all__ = ["DESIGNS", "FunicularPanel", "load_to_slider", "slider_to_load"]

DESIGNS = (
    ("vault", "Vault on a rectangle (form-found)"),
    ("corners", "Shell on corners (form-found)"),
    ("cable", "Cable net (prestressed, tension)"),
    ("surface", "The project's surface"),
)
COMPRESSION_COLOUR = "#2166ac"
TENSION_COLOUR = "#d6604d"
LOAD_COLOUR = "#2e7d32"
UNBALANCED_COLOUR = "#ff8c00"  # free vertices out of balance (not the tension red)
LOAD_STEPS = 100  # the load slider: 0.1 ... 10 kN/m² on a log scale
LOAD_RANGE = mode_states.LOAD_RANGE
OUTCOME_LAYERS = ("fun_compression", "fun_tension", "fun_loads", "fun_unbalanced")
LAYERS = ("fun_design", "fun_supports", *OUTCOME_LAYERS)


def load_to_slider(load: float) -> int:
    """The load slider's position of an area load (logarithmic over :data:`LOAD_RANGE`)."""
    lo, hi = np.log10(LOAD_RANGE)
    return int(round((np.log10(load) - lo) / (hi - lo) * LOAD_STEPS))


def slider_to_load(position: int) -> float:
    lo, hi = np.log10(LOAD_RANGE)
    return float(10.0 ** (lo + position / LOAD_STEPS * (hi - lo)))


def force_legend(outcome, unbalanced=None, tol: float = 1e-3) -> str:
    """What the funicular result's tubes and arrows mean, in kN (force densities in kN/m
    times lengths in m; loads in kN), and the vertices marked out of balance
    (``unbalanced``: indices and residuals over the mean load, the worst first)."""
    v = np.asarray(outcome.vertices, np.float64)
    e = np.asarray(outcome.edges, np.int64).reshape(-1, 2)
    w = np.asarray(outcome.forces, np.float64).reshape(-1)
    force = w * np.linalg.norm(v[e[:, 1]] - v[e[:, 0]], axis=1)
    lines = ["Edge forces (the thicker the tube, the larger the axial force):"]
    for label, mask in (("compression (blue)", force > 0), ("tension (red)", force < 0)):
        if mask.any():
            a = np.abs(force[mask])
            lines.append(f"  {label}: {int(mask.sum())} edges, {a.min():.3g} to {a.max():.3g} kN")
    loads = np.asarray(outcome.loads, np.float64).reshape(-1)
    if loads.size and np.abs(loads).max() > 0:
        sample = "; an even sample of the vertices" if loads.size > MAX_LOAD_ARROWS else ""
        lines.append(
            f"Loads (green arrows, as long as the load{sample}): up to "
            f"{np.abs(loads).max():.3g} kN a vertex"
        )
    if unbalanced is not None and len(unbalanced[0]):
        bad, rel = unbalanced
        lines.append(
            f"Out of balance (orange dots): {len(bad)} vertices over {tol:g} of the mean load, "
            f"worst {rel[0]:.2g} at vertex {int(bad[0])}"
        )
    return "\n".join(lines)


class FunicularPanel(QWidget, FunicularView):
    """The funicular view: its controls, its side widget and the layers of its ``viewport``.

    Signals
    -------
    statusMessage(str, int)
    errorRaised(str, str)
    """

    statusMessage = Signal(str, int)
    errorRaised = Signal(str, str)
    toolChanged = Signal(str)  # "supports" or "orbit", chosen with the panel's check box

    def __init__(self, viewport, parent: QWidget | None = None):
        super().__init__(parent)
        self.setObjectName("funicularPanel")
        self.viewport = viewport
        self.controller = None
        self._outcome = None
        self._build()
        self.docks = (
            DockSpec(
                "Funicular (P+F)", "funicularDock", self, Qt.DockWidgetArea.LeftDockWidgetArea
            ),
            DockSpec(
                "Funicular (P+F): result",
                "funicularSideDock",
                self.side_widget,
                Qt.DockWidgetArea.RightDockWidgetArea,
            ),
        )

    def bind(self, controller) -> None:
        """Connect the widgets to the controller."""
        self.controller = controller
        self.make_button.clicked.connect(self._on_make_clicked)
        self.boundary_button.clicked.connect(self._on_boundary_clicked)
        self.corners_button.clicked.connect(self._on_corners_clicked)
        self.clear_supports_button.clicked.connect(self._on_clear_supports_clicked)
        self.pick_check.toggled.connect(self._on_pick_toggled)
        self.load_slider.valueChanged.connect(self._on_load_valueChanged)
        self.load_slider.sliderReleased.connect(self._on_load_sliderReleased)
        self.pq_check.toggled.connect(self._on_pq_toggled)
        self.pp_check.toggled.connect(self._on_pp_toggled)
        self.design_box.currentIndexChanged.connect(self._on_design_box_currentIndexChanged)
        for name, box in self._boxes.items():
            box.valueChanged.connect(self._on_box_valueChanged)
            box.setProperty("parameter", name)
        self.sliders.weightsChanged.connect(self._on_sliders_weightsChanged)
        self.run_button.clicked.connect(self._on_run_clicked)
        self.stop_button.clicked.connect(self._on_stop_clicked)
        self.reciprocal_radio.toggled.connect(self._on_diagram_toggled)
        self.viewport.vertexPicked.connect(self._on_viewport_vertexPicked)

    # --------------------------------------------------------------------- building

    def _build(self) -> None:  # noqa: PLR0915 - one widget after the other
        self.design_box = QComboBox()
        self.design_box.setObjectName("fun_design_kind")
        for key, label in DESIGNS:
            self.design_box.addItem(label, key)
        self.nx_box, self.ny_box = QSpinBox(), QSpinBox()
        for box, value in ((self.nx_box, 12), (self.ny_box, 8)):
            box.setRange(*mode_states.GRID_RANGE)
            box.setValue(value)
        self.lx_box, self.ly_box, self.rise_box = (
            QDoubleSpinBox(),
            QDoubleSpinBox(),
            QDoubleSpinBox(),
        )
        for box, value in ((self.lx_box, 12.0), (self.ly_box, 8.0), (self.rise_box, 3.0)):
            box.setRange(*mode_states.FUNICULAR_LENGTH_RANGE)
            box.setSuffix(" m")
            box.setValue(value)
        self.rise_box.setToolTip(
            "The height of a shell's crown above its supports; for the cable net, its sag under "
            f"{REFERENCE_LOAD:g} kN/m² (which sets its prestress)"
        )
        self.make_button = QPushButton("Make design")
        self.make_button.setObjectName("fun_make")
        self.make_button.setToolTip(
            "Form-find the design by the force density method, or take the loaded surface"
        )
        design = QGroupBox("Design (funicular surface)")
        form = QFormLayout(design)
        form.addRow(self.design_box)
        grid = QHBoxLayout()
        grid.addWidget(QLabel("Grid"))
        grid.addWidget(self.nx_box)
        grid.addWidget(QLabel("×"))
        grid.addWidget(self.ny_box)
        form.addRow(grid)
        size = QHBoxLayout()
        size.addWidget(self.lx_box)
        size.addWidget(QLabel("×"))
        size.addWidget(self.ly_box)
        form.addRow("Size", size)
        form.addRow("Rise", self.rise_box)
        form.addRow(self.make_button)

        self.pick_check = QCheckBox("Pick supports in the 3D view")
        self.pick_check.setObjectName("fun_pick")
        self.pick_check.setToolTip("Click a vertex of the design to make it a support or free it")
        self.boundary_button = QPushButton("Boundary")
        self.corners_button = QPushButton("Corners")
        self.clear_supports_button = QPushButton("Clear")
        self.supports_label = QLabel("")
        supports = QGroupBox("Supports")
        sl = QVBoxLayout(supports)
        sl.addWidget(self.pick_check)
        row = QHBoxLayout()
        row.addWidget(self.boundary_button)
        row.addWidget(self.corners_button)
        row.addWidget(self.clear_supports_button)
        sl.addLayout(row)
        sl.addWidget(self.supports_label)

        self.load_slider = QSlider(Qt.Orientation.Horizontal)
        self.load_slider.setObjectName("fun_load")
        self.load_slider.setRange(0, LOAD_STEPS)
        self.load_slider.setValue(load_to_slider(1.0))
        self.load_label = QLabel("")
        self.load_slider.setToolTip(
            "The area load p (on the top view), a downward gravity load.  A shell keeps its form "
            "(its forces scale with p); a cable net keeps its prestress and sags in proportion to p"
        )
        self.pq_check = QCheckBox("P+PQ+F: planar faces too")
        self.pq_check.setObjectName("fun_pq")
        self.pp_check = QCheckBox("PP+F: both families planar")
        self.pp_check.setObjectName("fun_pp")
        self.pp_check.setToolTip(
            "Form-finding: after P+F, the V polylines are made planar too (vertical planes, a "
            "grid of arches in plan), still in equilibrium; the supports slide along the walls "
            "and the shape may move from the design (the report says how far)"
        )
        self.planes_box = QSpinBox()
        self.planes_box.setRange(*mode_states.FUNICULAR_PLANES)
        self.planes_box.setValue(8)
        self.iter_box = QSpinBox()
        self.iter_box.setRange(*mode_states.FUNICULAR_ITERATIONS)
        self.iter_box.setValue(100)
        self.iter_box.setToolTip(
            "Cap on the weighted optimiser iterations per pass: a pass stops when its objective "
            "has stopped falling, and its constraint phase then meets the tolerance (1e-6); more "
            "passes run while the run has not converged and they still gain"
        )
        run = QGroupBox("Run")
        rf = QFormLayout(run)
        lrow = QHBoxLayout()
        lrow.addWidget(self.load_slider, 1)
        lrow.addWidget(self.load_label)
        rf.addRow("Area load", lrow)
        rf.addRow("Vertical planes", self.planes_box)
        rf.addRow("Max. iterations", self.iter_box)
        rf.addRow(self.pq_check)
        rf.addRow(self.pp_check)

        self.sliders = WeightSliders()
        self.sliders.setObjectName("fun_weights")
        for key in ("orth",):
            self.sliders.set_term_visible(key, False)
        hide_solver_options(self.sliders)

        self.run_button = QPushButton("Run P+F")
        self.run_button.setObjectName("fun_run")
        self.stop_button = QPushButton("Stop")
        self.stop_button.setObjectName("fun_stop")
        self.stage_label = QLabel("")
        self.stage_label.setWordWrap(True)
        self.outdated_label = OutdatedBanner()
        self.outdated_label.setObjectName("fun_outdated")
        self._outdated = False
        self.result_label = QLabel("")
        self.result_label.setObjectName("fun_results")
        self.result_label.setWordWrap(True)
        self.result_label.setTextFormat(Qt.TextFormat.RichText)
        self.energy_plot = EnergyPlot(
            labels=ENERGY_LABELS, colors=ENERGY_COLORS, dashed=DASHED_ENERGIES
        )
        self.energy_plot.setMinimumHeight(140)

        self.diagram_group = QButtonGroup(self)
        self.reciprocal_radio = QRadioButton("Force diagram M̄*")
        self.airy_radio = QRadioButton("Airy surface Φ (height scaled)")
        self.reciprocal_radio.setChecked(True)
        self.diagram_group.addButton(self.reciprocal_radio)
        self.diagram_group.addButton(self.airy_radio)
        self.diagram_view = None  # a second small 3D view, made on the first result

        buttons = QHBoxLayout()
        buttons.addWidget(self.run_button, 2)
        buttons.addWidget(self.stop_button, 1)
        diagram_row = QHBoxLayout()
        diagram_row.addWidget(self.reciprocal_radio)
        diagram_row.addWidget(self.airy_radio)
        diagram_row.addStretch(1)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(6, 4, 6, 6)
        layout.addWidget(design)
        layout.addWidget(supports)
        layout.addWidget(run)
        layout.addLayout(buttons)
        layout.addWidget(self.stage_label)
        layout.addWidget(self.sliders)
        layout.addStretch(1)
        # the result, the force diagram / Airy surface and the energies: a dock of their own
        self.side_widget = QWidget()
        self.side_widget.setObjectName("fun_side")
        side = QVBoxLayout(self.side_widget)
        side.setContentsMargins(6, 4, 6, 6)
        side.addWidget(self.outdated_label)
        side.addWidget(self.result_label)
        side.addLayout(diagram_row)
        self._diagram_box = QVBoxLayout()
        side.addLayout(self._diagram_box, 3)
        side.addWidget(self.energy_plot, 2)

        self._boxes = {
            "nx": self.nx_box,
            "ny": self.ny_box,
            "lx": self.lx_box,
            "ly": self.ly_box,
            "rise": self.rise_box,
            "n_planes": self.planes_box,
            "iterations": self.iter_box,
        }
        self._show_load_label()

    # ------------------------------------------------------------------ the view

    @property
    def area_load(self) -> float:
        """The area load the slider shows [kN/m²]."""
        return slider_to_load(self.load_slider.value())

    def _show_load_label(self) -> None:
        self.load_label.setText(f"{self.area_load:.2f} kN/m²")

    def show_status(self, message: str) -> None:
        self.statusMessage.emit(message, 15_000)

    def show_error(self, title: str, message: str) -> None:
        self.errorRaised.emit(title, message)

    def show_parameters(self, parameters) -> None:
        widgets = (
            self.design_box,
            self.load_slider,
            self.pq_check,
            self.pp_check,
            *self._boxes.values(),
        )
        blocked = [w.blockSignals(True) for w in widgets]
        try:
            self.design_box.setCurrentIndex(
                max(self.design_box.findData(parameters["design_kind"]), 0)
            )
            for name, box in self._boxes.items():
                box.setValue(parameters[name])
            self.load_slider.setValue(load_to_slider(float(parameters["area_load"])))
            self.pq_check.setChecked(bool(parameters["pq"]))
            self.pp_check.setChecked(bool(parameters.get("pp", False)))
        finally:
            for w, b in zip(widgets, blocked, strict=True):
                w.blockSignals(b)
        self.run_button.setText(run_text(parameters))
        self._show_load_label()

    def show_weights(self, weights) -> None:
        terms = set(self.sliders.terms())
        self.sliders.set_weights({k: v for k, v in weights.items() if k in terms})

    def show_design(self, vertices, faces, *, faded: bool) -> None:
        self.viewport.add_layer(
            "fun_design",
            to_polydata((vertices, faces)),
            label="Funicular design",
            color="#e8e2d4",
            opacity=0.35 if faded else 1.0,
            show_edges=True,
            edge_color="#8a8a8a",
            pickable=True,
        )

    def clear_design(self) -> None:
        for name in LAYERS:
            if name in self.viewport.layer_names():
                self.viewport.remove_layer(name)

    def show_supports(self, points) -> None:
        points = np.asarray(points, np.float64).reshape(-1, 3)
        self.supports_label.setText(f"{points.shape[0]} supports")
        self._show_points("fun_supports", points, label="Supports", color="#1b1b1b", size=13.0)

    def show_outcome(self, outcome) -> None:
        self._outcome = outcome
        out = outcome
        diag = float(np.linalg.norm(np.ptp(out.vertices, axis=0)))
        styles = edge_force_style(out.vertices, out.edges, out.forces, diagonal=diag)
        for name, colour, label in (
            ("compression", COMPRESSION_COLOUR, "Compression edges"),
            ("tension", TENSION_COLOUR, "Tension edges"),
        ):
            data = tubes(*styles[name])
            layer = f"fun_{name}"
            if data is None:
                if layer in self.viewport.layer_names():
                    self.viewport.remove_layer(layer)
                continue
            self.viewport.add_layer(
                layer, data, label=label, color=colour, pickable=False, smooth_shading=True
            )
        arrows = load_arrows(out.vertices, out.supports, out.loads, diagonal=diag)
        if arrows.shape[0]:
            self.viewport.add_layer(
                "fun_loads",
                arrow_glyphs(arrows),
                label="Loads",
                tooltip="The vertical load p_i at every free vertex (length ∝ p_i)",
                color=LOAD_COLOUR,
                pickable=False,
            )
        elif "fun_loads" in self.viewport.layer_names():
            self.viewport.remove_layer("fun_loads")
        tol = float(out.report.get("tolerance", 1e-3))
        unbalanced = out.unbalanced(tol)
        # the free vertices whose residual (Eq. 3) is over the tolerance
        self._show_points(
            "fun_unbalanced",
            out.vertices[unbalanced[0]],
            label="Out of balance",
            tooltip=f"Free vertices whose forces and load do not balance within {tol:g} of "
            "the mean load (Eq. 3)",
            color=UNBALANCED_COLOUR,
            size=16.0,
        )
        self.viewport.set_legend(force_legend(out, unbalanced, tol))
        self._show_diagram()
        self._fade_outcome()

    def _show_points(self, name: str, points: np.ndarray, *, size: float, **style) -> None:
        """Points drawn as spheres in layer ``name``; no points remove the layer."""
        import pyvista as pv

        points = np.asarray(points, np.float64).reshape(-1, 3)
        if points.shape[0] == 0:
            if name in self.viewport.layer_names():
                self.viewport.remove_layer(name)
            return
        self.viewport.add_layer(
            name,
            pv.PolyData(points),
            point_size=size,
            render_points_as_spheres=True,
            pickable=False,
            **style,
        )

    def show_outdated(self, reason: str | None) -> None:
        outdated = self.outdated_label.show_reason(
            reason, figures=(self.result_label, self.energy_plot), run_button=self.run_button
        )
        if outdated != self._outdated:
            self._outdated = outdated
            self._fade_outcome()

    def _fade_outcome(self) -> None:
        """The force tubes and loads faded while the result does not follow the inputs."""
        self.viewport.set_layers_opacity(
            OUTCOME_LAYERS,
            OUTDATED_OPACITY if self._outdated else 1.0,
        )
        self.viewport.render()

    def clear_outcome(self) -> None:
        self._outcome = None
        self.viewport.set_legend(None)
        for name in OUTCOME_LAYERS:
            if name in self.viewport.layer_names():
                self.viewport.remove_layer(name)
        if self.diagram_view is not None:
            for name in ("reciprocal", "airy"):
                if name in self.diagram_view.layer_names():
                    self.diagram_view.remove_layer(name)

    def _ensure_diagram_view(self):
        if self.diagram_view is None:
            from widgets.viewport import Viewport

            self.diagram_view = Viewport(show_layer_panel=False, guides=False)
            self.diagram_view.setObjectName("fun_diagram_view")
            self.diagram_view.setMinimumHeight(200)
            self._diagram_box.addWidget(self.diagram_view)
            # a widget put into a shown layout stays hidden until shown: the first result's
            # diagram was not drawn until the dock was hidden and shown again
            self.diagram_view.show()
        return self.diagram_view

    def _show_diagram(self) -> None:
        out = self._outcome
        if out is None:
            return
        view = self._ensure_diagram_view()
        view.add_layer(
            "reciprocal",
            edge_lines(out.reciprocal_vertices, out.reciprocal_edges),
            label="Force diagram",
            color="#2b2b2b",
            line_width=2.0,
            visible=self.reciprocal_radio.isChecked(),
        )
        airy = to_polydata((airy_display(out.airy), out.face_lists()))
        airy.point_data["Φ"] = out.airy[:, 2]
        view.add_layer(
            "airy",
            airy,
            label="Airy surface",
            scalars="Φ",
            cmap="viridis",
            show_edges=True,
            edge_color="#404040",
            scalar_bar_args=colour_bar(AIRY_TITLE),
            visible=self.airy_radio.isChecked(),
        )
        # the force diagram's edges are as long as the horizontal forces (Sec. 3.2.1): its
        # scale bar is in kN; the Airy surface's height is scaled, so it has its colour bar
        show_colour_bar(view.plotter, AIRY_TITLE, self.airy_radio.isChecked())
        view.show_scale_bar(force_text, shown=self.reciprocal_radio.isChecked())
        if self.reciprocal_radio.isChecked():
            view.view_top()
        else:
            view.view_isometric()
        view.reset_camera()

    def show_report(self, report) -> None:
        if not report:
            self.result_label.setText("")
            return

        def ok(flag: bool) -> str:
            return "✔" if flag else "✘"

        eq = report.get("equilibrium_max_over_mean_load", float("nan"))
        dp = report.get("delta_P_max", float("nan"))
        tol = float(report.get("tolerance", 1e-3))
        lines = [
            f"<b>{report.get('V', 0)}</b> vertices, <b>{report.get('F', 0)}</b> faces, "
            f"{report.get('supports', 0)} of them supported (the result mesh's own vertices)",
            f"Solver: {convergence_text(report)}",
            f"{ok(eq <= tol)} equilibrium max {eq:.1e} of the mean load",
            f"{ok(dp <= tol)} δ_P max {dp:.1e}",
        ]
        if report.get("pq"):
            df = report.get("delta_f_max", float("nan"))
            lines.append(f"{ok(df <= tol)} δ_f max {df:.1e}")
        pp = report.get("pp")
        if pp:
            dv = pp["delta_P_max"]["V"]
            moved = pp["shape_moved"]
            lines.append(f"{ok(dv <= tol)} PP+F: V beams δ_P max {dv:.1e} ({pp['v_beams']} beams)")
            route = pp.get("route")
            if route in ("straight arches", "arches cut to the walls"):
                lines.append(
                    f"solved directly as {route}: both families in vertical planes, the "
                    "heights from the equilibrium (no optimisation)"
                )
            lines.append(
                f"the shape moved {100 * moved['from_pf_mean_over_diagonal']:.2f} % of the "
                f"diagonal on average (max {100 * moved['from_pf_max_over_diagonal']:.2f} %); "
                f"supports {pp['supports']}"
            )
        dist = report.get("distance_mean_over_diagonal", float("nan"))
        near = 0.05 if report.get("pp") else 2e-3  # PP+F is form-finding: the shape may move
        lines.append(
            f"{ok(dist <= near)} mean distance {100 * dist:.2f} % of the diagonal"
            f" (target {100 * near:g} %)"
        )
        lines.append(
            f"<span style='color:{COMPRESSION_COLOUR}'>{report.get('compression_edges', 0)} "
            f"compression</span> / <span style='color:{TENSION_COLOUR}'>"
            f"{report.get('tension_edges', 0)} tension</span> edges"
        )
        self.result_label.setText("<br>".join(lines))

    def show_history(
        self, history, *, phase_start: int | None = None, direct: str | None = None
    ) -> None:
        """The run's energies; ``direct``: the route of a result solved without iterations."""
        self.energy_plot.clear()
        for energies in history:
            self.energy_plot.add_iteration(shown_energies(energies))
        self.energy_plot.mark_phase(phase_start)
        if direct and not len(history):
            self.energy_plot.set_empty_text(f"Solved directly as {direct}: no iterations")

    def show_progress(self, energies, *, phase: str = "weighted") -> None:
        if phase == "constraints" and self.energy_plot.phase_start() is None:
            self.energy_plot.mark_phase(self.energy_plot.iteration_count() - 1)
        self.energy_plot.add_iteration(shown_energies(energies))

    def show_stage(self, message: str) -> None:
        self.stage_label.setText(message)

    def set_running(self, running: bool) -> None:
        self.run_button.setEnabled(not running)
        self.stop_button.setEnabled(running)
        self.make_button.setEnabled(not running)

    def set_pickable(self, points) -> None:
        self.viewport.set_pickable_points(points)
        self.viewport.set_picking_enabled(self.pick_check.isChecked())

    def frame(self) -> None:
        self.viewport.view_isometric()
        self.viewport.reset_camera()

    def close_view(self) -> None:
        """The window closes: the second 3D view goes too."""
        if self.diagram_view is not None:
            self.diagram_view.shutdown()

    # ------------------------------------------------------------------------ slots

    @Slot()
    def _on_make_clicked(self) -> None:
        self.controller.make_design()

    @Slot()
    def _on_boundary_clicked(self) -> None:
        self.controller.set_supports("boundary")

    @Slot()
    def _on_corners_clicked(self) -> None:
        self.controller.set_supports("corners")

    @Slot()
    def _on_clear_supports_clicked(self) -> None:
        self.controller.set_supports("none")

    @Slot(bool)
    def _on_pick_toggled(self, on: bool) -> None:
        self.viewport.set_picking_enabled(on)
        self.toolChanged.emit(self.tool)

    @property
    def tool(self) -> str:
        """The 3D tool: ``"supports"`` (a click makes a vertex a support) or ``"orbit"``."""
        return "supports" if self.pick_check.isChecked() else "orbit"

    def set_tool(self, tool: str) -> None:
        """The toolbar's tool: Pick Supports (the panel's check box) or Orbit."""
        if tool not in ("orbit", "supports"):
            raise ValueError(f"unknown tool {tool!r} (known: orbit, supports)")
        blocked = self.pick_check.blockSignals(True)
        self.pick_check.setChecked(tool == "supports")
        self.pick_check.blockSignals(blocked)
        self.viewport.set_picking_enabled(tool == "supports")

    @Slot(int)
    def _on_load_valueChanged(self, value: int) -> None:  # noqa: N802
        self._show_load_label()
        if not self.load_slider.isSliderDown():  # keys, clicks, wheel: a burst of steps
            self.controller.set_area_load(self.area_load, final=False)

    @Slot()
    def _on_load_sliderReleased(self) -> None:  # noqa: N802
        self.controller.set_area_load(self.area_load)

    @Slot(bool)
    def _on_pq_toggled(self, on: bool) -> None:
        self.controller.set_pq(on)

    @Slot(bool)
    def _on_pp_toggled(self, on: bool) -> None:
        self.controller.set_pp(on)

    @Slot(int)
    def _on_design_box_currentIndexChanged(self, index: int) -> None:  # noqa: N802
        self.controller.set_parameter("design_kind", str(self.design_box.itemData(index)))

    def _on_box_valueChanged(self, value) -> None:  # noqa: N802
        self.controller.set_parameter(str(self.sender().property("parameter")), value)

    @Slot(dict)
    def _on_sliders_weightsChanged(self, weights) -> None:  # noqa: N802
        self.controller.set_weights(weights)

    @Slot()
    def _on_run_clicked(self) -> None:
        self.controller.run()

    @Slot()
    def _on_stop_clicked(self) -> None:
        self.controller.stop()

    @Slot(bool)
    def _on_diagram_toggled(self, on: bool) -> None:
        self._show_diagram()

    @Slot(int)
    def _on_viewport_vertexPicked(self, index: int) -> None:  # noqa: N802
        if self.pick_check.isChecked():
            self.controller.toggle_support(index)
