"""The PP+90° mode's widgets: the :class:`~app.gui.pp90.view.PP90View` the window shows.

The panel (docked on the left) holds the base curve c in z = 0 (a table, or clicks on the
ground plane in *Draw*), the origin of ζ ↦ √ζ and (a0, a1) of Eq. (6) on sliders, the samples,
the edit options, the λ sliders, Run, Stop and the
edit's progress.  The 3D tool (orbit, fix vertices, handles) is the window's toolbar's, as in
the P+PQ mode (:meth:`PP90Panel.set_tool`); *Draw* on the base curve is a tool of its own.  Its side widget (docked on the right) holds the result: δ_P per family, the
midline-angle deviation and its histogram (Fig. 18(f)), and the energies per iteration.  In the
mode's 3D view the plane families are drawn as the supporting structure (Fig. 24(c,d)): every
polyline a planar beam, a strip in its own plane along the surface normal.

Every edit goes to the :class:`~app.gui.pp90.controller.PP90Controller`.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt, Signal, Slot
from PySide6.QtWidgets import (
    QAbstractItemView,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPushButton,
    QSlider,
    QSpinBox,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from app.gui.panels import (
    DockSpec,
    convergence_text,
    hide_solver_options,
    progress_format,
    shown_energies,
)
from app.gui.pp90.controller import GROUND_STEPS
from app.gui.pp90.view import PP90View
from app.project import mode_states
from app.scene.layers import DASHED_ENERGIES, ENERGY_COLORS, ENERGY_LABELS
from solver.fabrication.beams import PolylineSpec, build_beams
from widgets.energy_plot import EnergyPlot
from widgets.plotting import to_polydata
from widgets.progress import StageProgressBar
from widgets.weights import WeightSliders

__all__ = ["DRAW_TOOL", "PP90Panel", "TOOLS", "histogram_text"]

SLIDER_STEPS = 200
U_COLOUR = "#d55e00"
V_COLOUR = "#0072b2"
LAYERS = ("pp_mesh", "pp_u_beams", "pp_v_beams", "pp_fixed")
FIX_TOOL, HANDLE_TOOL, DRAW_TOOL = 1, 2, 3  # the tool ids (0: orbit)
TOOLS = {"orbit": 0, "fix": FIX_TOOL, "handle": HANDLE_TOOL, "draw": DRAW_TOOL}


def _coordinate_text(value: float) -> str:
    """A table cell's text: short (``%g``) when that reads back as the same float, else
    every digit, so the table holds the exact point (a saved curve comes back bit for bit)."""
    text = f"{value:g}"
    return text if float(text) == value else repr(float(value))


def histogram_text(counts, edges, below: int) -> str:
    """The midline-angle histogram of Fig. 18(f) as rows of bars (rich text)."""
    counts = list(counts)
    top = max(max(counts, default=0), 1)
    rows = []
    for c, lo, hi in zip(counts, edges[:-1], edges[1:], strict=True):
        if c == 0:
            continue  # only the occupied bins (a converged edit has one or two)
        bar = "█" * int(round(20 * c / top))
        rows.append(f"{lo:5.1f}–{hi:4.1f}° {bar} {c}")
    if below:
        rows.insert(0, f"&lt; 80°: {below}")
    return "<pre style='margin:0'>" + "\n".join(rows) + "</pre>"


class PP90Panel(QWidget, PP90View):
    """The PP+90° view: its controls, its side widget and the layers of its ``viewport``.

    Signals
    -------
    statusMessage(str, int)
    errorRaised(str, str)
    toolChanged(str)
        The 3D tool changed from the panel (*Draw* ticked or unticked, *New curve*): the
        window's toolbar follows.
    """

    statusMessage = Signal(str, int)
    errorRaised = Signal(str, str)
    toolChanged = Signal(str)

    def __init__(self, viewport, parent: QWidget | None = None):
        super().__init__(parent)
        self._tool = 0  # an id of TOOLS
        self.setObjectName("pp90Panel")
        self.viewport = viewport
        self.controller = None
        self._ground: np.ndarray | None = None  # the pickable ground grid while drawing
        self._shown_vertices: np.ndarray | None = None
        self._points = np.zeros((0, 2))
        self._build()
        self.docks = (
            DockSpec("PP+90° (Wunderlich)", "pp90Dock", self, Qt.DockWidgetArea.LeftDockWidgetArea),
            DockSpec(
                "PP+90° (Wunderlich): result",
                "pp90SideDock",
                self.side_widget,
                Qt.DockWidgetArea.RightDockWidgetArea,
            ),
        )

    def bind(self, controller) -> None:
        """Connect the widgets to the controller."""
        self.controller = controller
        for slider in (self.origin_x, self.origin_y, self.a0_slider, self.a1_slider):
            slider.valueChanged.connect(self._on_parameter_changed)
            slider.sliderReleased.connect(self._on_slider_released)
        for box in (self.m_box, self.n_box):
            box.valueChanged.connect(self._on_parameter_changed)
        self.closed_check.toggled.connect(self._on_parameter_changed)
        self.curve_table.itemChanged.connect(self._on_curve_itemChanged)
        self.draw_check.toggled.connect(self._on_draw_check_toggled)
        self.add_point_button.clicked.connect(self._on_add_point_clicked)
        self.new_curve_button.clicked.connect(self._on_new_curve_clicked)
        self.remove_point_button.clicked.connect(self._on_remove_point_clicked)
        self.fix_bottom_button.clicked.connect(self._on_fix_bottom_clicked)
        self.clear_button.clicked.connect(self._on_clear_clicked)
        self.run_button.clicked.connect(self._on_run_clicked)
        self.stop_button.clicked.connect(self._on_stop_clicked)
        self.horizontal_box.currentIndexChanged.connect(self._on_edit_option_changed)
        self.ground_check.toggled.connect(self._on_edit_option_changed)
        self.soft_check.toggled.connect(self._on_edit_option_changed)
        self.iter_box.valueChanged.connect(self._on_iterations_valueChanged)
        self.sliders.weightsChanged.connect(self._on_sliders_weightsChanged)
        self.viewport.vertexPicked.connect(self._on_viewport_vertexPicked)
        self.viewport.handleMoved.connect(self._on_viewport_handleMoved)
        self.viewport.handleReleased.connect(self._on_viewport_handleReleased)

    # --------------------------------------------------------------------- building

    def _slider(self, name: str, lo: float, hi: float, value: float, unit: str = "") -> QSlider:
        s = QSlider(Qt.Orientation.Horizontal)
        s.setObjectName(name)
        s.setRange(0, SLIDER_STEPS)
        s.setProperty("range", (lo, hi))
        s.setValue(self.slider_position(s, value))
        # a value box beside it: the number (with its unit) to read and to type
        box = QDoubleSpinBox()
        box.setObjectName(f"{name}_value")
        box.setRange(lo, hi)
        box.setDecimals(3)
        box.setSingleStep((hi - lo) / SLIDER_STEPS)
        box.setSuffix(f" {unit}" if unit else "")
        box.setKeyboardTracking(False)
        box.setValue(self.slider_value(s))
        s.valueChanged.connect(lambda _=0, s=s, box=box: self._sync_box(s, box))
        box.valueChanged.connect(
            lambda value, s=s: s.setValue(self.slider_position(s, float(value)))
        )
        self._value_boxes[name] = box
        return s

    def _sync_box(self, slider: QSlider, box) -> None:
        blocked = box.blockSignals(True)
        box.setValue(self.slider_value(slider))
        box.blockSignals(blocked)

    def _slider_row(self, slider: QSlider) -> QWidget:
        row = QWidget()
        layout = QHBoxLayout(row)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(slider, 1)
        layout.addWidget(self._value_boxes[slider.objectName()])
        return row

    @staticmethod
    def slider_position(slider: QSlider, value: float) -> int:
        lo, hi = slider.property("range")
        return int(round((value - lo) / (hi - lo) * SLIDER_STEPS))

    @staticmethod
    def slider_value(slider: QSlider) -> float:
        lo, hi = slider.property("range")
        return float(lo + (hi - lo) * slider.value() / SLIDER_STEPS)

    def _build(self) -> None:  # noqa: PLR0915 - one widget after the other
        self.curve_table = QTableWidget(0, 2)
        self.curve_table.setObjectName("pp_curve")
        self.curve_table.setHorizontalHeaderLabels(["x", "y"])
        self.curve_table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.curve_table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.curve_table.setMinimumHeight(140)
        self.add_point_button = QPushButton("Add point")
        self.remove_point_button = QPushButton("Remove point")
        self.closed_check = QCheckBox("Closed curve")
        curve = QGroupBox("Base curve c in z = 0 (spline through the points)")
        cl = QVBoxLayout(curve)
        cl.addWidget(self.curve_table)
        row = QHBoxLayout()
        row.addWidget(self.add_point_button)
        row.addWidget(self.remove_point_button)
        row.addWidget(self.closed_check)
        cl.addLayout(row)

        self._value_boxes: dict[str, QDoubleSpinBox] = {}
        self.origin_x = self._slider("pp_origin_x", *mode_states.ORIGIN_RANGE, 0.0, "m")
        self.origin_y = self._slider("pp_origin_y", *mode_states.ORIGIN_RANGE, 0.0, "m")
        self.a0_slider = self._slider("pp_a0", *mode_states.A_RANGE, 0.0)
        self.a1_slider = self._slider("pp_a1", *mode_states.A_RANGE, 0.0)
        self.m_box, self.n_box = QSpinBox(), QSpinBox()
        for box, value in ((self.m_box, 10), (self.n_box, 21)):
            box.setRange(*mode_states.PP90_SAMPLES)
            box.setValue(value)
        self.parameter_label = QLabel("")
        self.parameter_label.setObjectName("pp_parameters")
        self.parameter_label.setWordWrap(True)
        surface = QGroupBox("Surface through the base curve")
        surface.setToolTip(
            "A Wunderlich surface (paper Sec. 4.2.1, Eqs. 5-6): its curves of steepest descent "
            "are parabolas z = a0·u² + a1·u, crossing the horizontal lines at right angles"
        )
        sf = QFormLayout(surface)
        tips = (
            (
                self.origin_x,
                "Centre x",
                "Where the map ζ ↦ √ζ is centred: moving it reshapes "
                "the surface over the same base curve (Fig. 15(d, e))",
            ),
            (self.origin_y, "Centre y", "Where the map ζ ↦ √ζ is centred (y)"),
            (
                self.a0_slider,
                "Rise (u²)",
                "a0: how fast the parabolas of steepest descent rise, z = a0·u² + a1·u",
            ),
            (
                self.a1_slider,
                "Slope at the curve (u)",
                "a1: their slope where they leave the base curve, z = a0·u² + a1·u",
            ),
        )
        for slider, label, tip in tips:
            row = self._slider_row(slider)
            slider.setToolTip(tip)
            sf.addRow(label, row)
        samples = QHBoxLayout()
        samples.addWidget(self.m_box)
        samples.addWidget(QLabel("×"))
        samples.addWidget(self.n_box)
        sf.addRow("Samples m × n", samples)
        sf.addRow(self.parameter_label)

        self.draw_check = QCheckBox("Draw: click the ground plane to add points")
        self.draw_check.setObjectName("pp_draw")
        self.draw_check.setToolTip(
            "Each click on the ground plane z = 0 in the 3D view goes into the base curve "
            f"(snapped to a {GROUND_STEPS}-step grid over the curve's surroundings); the "
            "toolbar's Orbit, Fix Vertices and Handles end drawing"
        )
        self.new_curve_button = QPushButton("New curve")
        self.new_curve_button.setToolTip("Remove all points and draw a new base curve")
        draw = QHBoxLayout()
        draw.addWidget(self.draw_check, 1)
        draw.addWidget(self.new_curve_button)
        cl.addLayout(draw)
        self.fix_bottom_button = QPushButton("Fix bottom boundary")
        self.clear_button = QPushButton("Clear")
        self.horizontal_box = QComboBox()
        self.horizontal_box.addItem("none", None)
        self.horizontal_box.addItem("V (floor slabs)", "V")
        self.horizontal_box.addItem("U", "U")
        self.horizontal_box.setCurrentIndex(1)
        self.ground_check = QCheckBox("Ground boundary stays on z = 0")
        self.soft_check = QCheckBox("Right angles as a goal, not a constraint")
        self.soft_check.setToolTip(
            "The equal-diagonals term (orthogonal polylines) is weighted like closeness "
            "instead of met to the tolerance (paper Fig. 18(e))"
        )
        self.iter_box = QSpinBox()
        self.iter_box.setRange(*mode_states.PP90_ITERATIONS)
        self.iter_box.setValue(100)
        self.iter_box.setToolTip(
            "Cap on the weighted iterations: the edit stops when its objective has stopped "
            "falling and the constraint phase has made the polylines planar and the diagonals "
            "equal to the tolerance (1e-6)"
        )
        self.run_button = QPushButton("Run edit")
        self.run_button.setObjectName("pp_run")
        self.stop_button = QPushButton("Stop")
        self.stop_button.setObjectName("pp_stop")
        self.stop_button.setToolTip("Stop the edit after the iteration in progress")
        self.progress = StageProgressBar()
        self.progress.setObjectName("pp_progress")
        self.progress.setFormat("")
        self.edit_label = QLabel("")
        self.edit_label.setWordWrap(True)
        edit = QGroupBox("Edit: both families stay planar and at right angles")
        edit.setToolTip("Fix vertices and drag handles with the toolbar's Fix Vertices and Handles")
        ef = QFormLayout(edit)
        brow = QHBoxLayout()
        brow.addWidget(self.fix_bottom_button)
        brow.addWidget(self.clear_button)
        ef.addRow(brow)
        ef.addRow("Horizontal family", self.horizontal_box)
        ef.addRow(self.ground_check)
        ef.addRow(self.soft_check)
        ef.addRow("Max. iterations", self.iter_box)
        run_row = QHBoxLayout()
        run_row.addWidget(self.run_button, 2)
        run_row.addWidget(self.stop_button, 1)
        ef.addRow(run_row)
        ef.addRow(self.progress)
        ef.addRow(self.edit_label)

        self.sliders = WeightSliders()
        self.sliders.setObjectName("pp_weights")
        for key in ("pq", "static", "prox", "prox_tan"):
            self.sliders.set_term_visible(key, False)
        hide_solver_options(self.sliders)
        self.result_label = QLabel("")
        self.result_label.setObjectName("pp_results")
        self.result_label.setTextFormat(Qt.TextFormat.RichText)
        self.result_label.setWordWrap(True)
        self.energy_plot = EnergyPlot(
            labels=ENERGY_LABELS, colors=ENERGY_COLORS, dashed=DASHED_ENERGIES
        )
        self.energy_plot.setMinimumHeight(140)

        layout = QVBoxLayout(self)
        layout.setContentsMargins(6, 4, 6, 6)
        layout.addWidget(curve)
        layout.addWidget(surface)
        layout.addWidget(edit)
        layout.addWidget(self.sliders)
        layout.addStretch(1)
        # the figures of the result and the energies: a dock of their own
        self.side_widget = QWidget()
        self.side_widget.setObjectName("pp_side")
        side = QVBoxLayout(self.side_widget)
        side.setContentsMargins(6, 4, 6, 6)
        side.addWidget(self.result_label)
        side.addWidget(self.energy_plot, 1)

    def _append_row(self, x: float, y: float) -> None:
        r = self.curve_table.rowCount()
        self.curve_table.insertRow(r)
        for c, value in enumerate((x, y)):
            self.curve_table.setItem(r, c, QTableWidgetItem(_coordinate_text(value)))

    def curve_points(self) -> np.ndarray:
        """The base-curve points of the table, ``(k, 2)``; raises ValueError on a bad cell."""
        rows = []
        for r in range(self.curve_table.rowCount()):
            cells = [self.curve_table.item(r, c) for c in range(2)]
            try:
                rows.append([float(c.text()) for c in cells])
            except (AttributeError, ValueError):
                raise ValueError(f"row {r + 1} of the base curve is not two numbers") from None
        return np.asarray(rows, np.float64).reshape(-1, 2)

    def parameters(self) -> dict:
        """The surface's parameters the widgets show."""
        return {
            "origin": (self.slider_value(self.origin_x), self.slider_value(self.origin_y)),
            "a0": self.slider_value(self.a0_slider),
            "a1": self.slider_value(self.a1_slider),
            "m": self.m_box.value(),
            "n": self.n_box.value(),
            "closed": self.closed_check.isChecked(),
        }

    def edit_options(self) -> dict:
        """The edit options the widgets show."""
        return {
            "horizontal_family": self.horizontal_box.currentData(),
            "ground_boundary": self.ground_check.isChecked(),
            "soft_orthogonality": self.soft_check.isChecked(),
            "iterations": self.iter_box.value(),
        }

    # ------------------------------------------------------------------ the view

    def show_status(self, message: str) -> None:
        self.statusMessage.emit(message, 15_000)

    def show_error(self, title: str, message: str) -> None:
        self.errorRaised.emit(title, message)

    def show_curve(self, points) -> None:
        self._points = np.asarray(points, np.float64).reshape(-1, 2)
        blocked = self.curve_table.blockSignals(True)
        self.curve_table.setRowCount(0)
        for x, y in self._points:
            self._append_row(float(x), float(y))
        self.curve_table.blockSignals(blocked)
        self._show_curve_points()

    def show_parameters(self, parameters, options) -> None:
        sliders = (
            (self.origin_x, parameters["origin"][0]),
            (self.origin_y, parameters["origin"][1]),
            (self.a0_slider, parameters["a0"]),
            (self.a1_slider, parameters["a1"]),
        )
        widgets = [
            *(s for s, _ in sliders),
            self.m_box,
            self.n_box,
            self.closed_check,
            self.horizontal_box,
            self.ground_check,
            self.soft_check,
            self.iter_box,
        ]
        blocked = [w.blockSignals(True) for w in widgets]
        try:
            for slider, value in sliders:
                slider.setValue(self.slider_position(slider, float(value)))
                self._sync_box(slider, self._value_boxes[slider.objectName()])
            self.m_box.setValue(int(parameters["m"]))
            self.n_box.setValue(int(parameters["n"]))
            self.closed_check.setChecked(bool(parameters["closed"]))
            family = options["horizontal_family"]
            index = next(
                k
                for k in range(self.horizontal_box.count())
                if self.horizontal_box.itemData(k) == family
            )
            self.horizontal_box.setCurrentIndex(index)
            self.ground_check.setChecked(bool(options["ground_boundary"]))
            self.soft_check.setChecked(bool(options["soft_orthogonality"]))
            self.iter_box.setValue(int(options["iterations"]))
        finally:
            for w, b in zip(widgets, blocked, strict=True):
                w.blockSignals(b)

    def show_surface_figures(self, text: str) -> None:
        self.parameter_label.setText(text)

    def show_weights(self, weights) -> None:
        terms = set(self.sliders.terms())
        self.sliders.set_weights({k: v for k, v in weights.items() if k in terms})

    def show_mesh(self, vertices, faces, u_polylines, v_polylines) -> None:
        v = np.asarray(vertices, np.float64)
        self.viewport.add_layer(
            "pp_mesh",
            to_polydata((v, np.asarray(faces, np.int64))),
            label="PP+90° mesh",
            color="#f0ede6",
            show_edges=True,
            edge_color="#6a6a6a",
            opacity=0.9,
            pickable=True,
        )
        edge = np.linalg.norm(v[faces[:, 1]] - v[faces[:, 0]], axis=1)
        depth = 0.35 * float(edge.mean()) if edge.size else 0.0
        for family, polylines, name, colour, label in (
            ("U", u_polylines, "pp_u_beams", U_COLOUR, "Beams: U planes"),
            ("V", v_polylines, "pp_v_beams", V_COLOUR, "Beams: V planes"),
        ):
            if depth <= 0:
                continue
            # each polyline in its best-fit plane, the strip offset within it (Fig. 24(c,d))
            specs = [PolylineSpec(family, k, np.asarray(p)) for k, p in enumerate(polylines)]
            beams = build_beams(v, list(faces), specs, height=depth)
            if not beams:
                continue
            sizes = np.cumsum([0] + [len(b.strip_points) for b in beams[:-1]])
            pts = np.vstack([b.strip_points for b in beams])
            quads = np.vstack([b.strip_quads + s for b, s in zip(beams, sizes, strict=True)])
            self.viewport.add_layer(
                name,
                to_polydata((pts, quads)),
                label=label,
                color=colour,
                opacity=0.55,
                pickable=False,
            )
        self._shown_vertices = v
        if self._tool != DRAW_TOOL:
            self.viewport.set_pickable_points(v, layer="pp_mesh")

    def show_edits(self, fixed_points, handles) -> None:
        import pyvista as pv

        fixed_points = np.asarray(fixed_points, np.float64).reshape(-1, 3)
        if fixed_points.shape[0]:
            self.viewport.add_layer(
                "pp_fixed",
                pv.PolyData(fixed_points),
                label="Fixed vertices",
                color="#ff4fa3",
                point_size=14.0,
                render_points_as_spheres=True,
                pickable=False,
            )
        elif "pp_fixed" in self.viewport.layer_names():
            self.viewport.remove_layer("pp_fixed")
        self.viewport.set_handles(dict(handles))
        self.edit_label.setText(f"{fixed_points.shape[0]} fixed, {len(handles)} handles")

    def show_report(self, report) -> None:
        if not report:
            self.result_label.setText("")
            return

        def ok(flag: bool) -> str:
            return "✔" if flag else "✘"

        dp = report.get("delta_P_max", {})
        lines = [
            " ".join(f"{ok(x < 1e-3)} δ_P max {k} {x:.1e}" for k, x in dp.items()),
            f"{ok(report['midline_deviation_mean'] < 1.0)} midline-angle deviation from 90°: "
            f"mean {report['midline_deviation_mean']:.3f}°, max "
            f"{report['midline_deviation_max']:.3f}°",
            f"{ok(report['equal_diagonal_relative_max'] <= report.get('tolerance', 1e-3))} "
            f"diagonals equal to {report['equal_diagonal_relative_max']:.1e} of their length",
        ]
        if "status" in report:
            lines.insert(0, f"Solver: {convergence_text(report)}")
        node = report.get("node_angle_deviation_max")
        if node is not None:
            lines.append(f"{ok(node < 1e-6)} smooth network node angles: max |α − 90°| {node:.1e}°")
        hist = report.get("histogram", {})
        body = "<br>".join(lines)
        if hist:
            body += "<br>Midline angles, deviation from 90° (Fig. 18(f)):" + histogram_text(
                hist["counts"], hist["edges_deg"], hist.get("below", 0)
            )
        for w in report.get("warnings", []):
            body += f"<br>⚠ {w}"
        self.result_label.setText(body)

    def show_history(self, history, *, phase_start: int | None = None) -> None:
        self.energy_plot.clear()
        for energies in history:
            self.energy_plot.add_iteration(shown_energies(energies))
        self.energy_plot.mark_phase(phase_start)

    def show_progress(
        self, iteration: int, iterations: int, energies, *, phase: str = "weighted"
    ) -> None:
        top = max(int(iterations), int(iteration), 1)
        if self.progress.maximum() != top:
            self.progress.setRange(0, top)
        fmt = progress_format(phase)
        if self.progress.format() != fmt:
            self.progress.setFormat(fmt)
        self.progress.setValue(int(iteration))
        if phase == "constraints" and self.energy_plot.phase_start() is None:
            self.energy_plot.mark_phase(iteration - 1)
        self.energy_plot.add_iteration(shown_energies(energies), iteration=iteration)

    def show_stage(self, message: str) -> None:
        self.edit_label.setText(message)

    def set_running(self, running: bool) -> None:
        self.run_button.setEnabled(not running)
        self.stop_button.setEnabled(running)
        if running:
            self.progress.set_busy()  # until the first iteration (widgets/progress.py)
        else:
            self.progress.reset()

    def frame(self) -> None:
        self.viewport.view_isometric()
        self.viewport.reset_camera()
        self._apply_tool()

    # ------------------------------------------------------------------------ slots

    def _on_parameter_changed(self, *args) -> None:
        source = self.sender()
        dragging = isinstance(source, QSlider) and source.isSliderDown()
        self.controller.set_parameters(self.parameters(), final=not dragging)

    @Slot()
    def _on_slider_released(self) -> None:
        self.controller.release_parameters()

    def _on_edit_option_changed(self, *args) -> None:
        self.controller.set_options(self.edit_options())

    @Slot(int)
    def _on_iterations_valueChanged(self, value: int) -> None:  # noqa: N802
        self.controller.set_options(self.edit_options(), debounce=True)

    @Slot(dict)
    def _on_sliders_weightsChanged(self, weights) -> None:  # noqa: N802
        self.controller.set_weights(weights)

    @Slot(int)
    def _on_viewport_vertexPicked(self, index: int) -> None:  # noqa: N802
        tool = self._tool
        if tool == FIX_TOOL:
            self.controller.toggle_fixed(index)
        elif tool == HANDLE_TOOL:
            self.controller.toggle_handle(index)
        elif tool == DRAW_TOOL and self._ground is not None and 0 <= index < len(self._ground):
            self.controller.add_curve_point(*self._ground[index, :2])

    @Slot(int, object)
    def _on_viewport_handleMoved(self, index: int, position) -> None:  # noqa: N802
        self.controller.drag_handle(index, position, live=True)

    @Slot(int, object)
    def _on_viewport_handleReleased(self, index: int, position) -> None:  # noqa: N802
        self.controller.drag_handle(index, position, live=False)

    @Slot(QTableWidgetItem)
    def _on_curve_itemChanged(self, item) -> None:  # noqa: N802
        try:
            points = self.curve_points()
        except ValueError as exc:
            self.parameter_label.setText(f"<span style='color:#c00'>{exc}</span>")
            return
        self.controller.set_curve_points(points, text="Edit the base curve")

    @Slot()
    def _on_add_point_clicked(self) -> None:
        pts = self._points
        x, y = (pts[-1] + (pts[-1] - pts[-2])) if len(pts) >= 2 else (0.0, 0.0)
        self.controller.add_curve_point(float(x), float(y))

    @Slot()
    def _on_new_curve_clicked(self) -> None:
        self.controller.new_curve()
        self.set_tool("draw", announce=True)

    @Slot()
    def _on_remove_point_clicked(self) -> None:
        rows = sorted({i.row() for i in self.curve_table.selectedIndexes()}) or [
            self.curve_table.rowCount() - 1
        ]
        self.controller.remove_curve_points(rows)

    @Slot()
    def _on_fix_bottom_clicked(self) -> None:
        self.controller.fix_bottom()

    @Slot()
    def _on_clear_clicked(self) -> None:
        self.controller.clear_edits()

    @Slot()
    def _on_run_clicked(self) -> None:
        self.controller.run()

    @Slot()
    def _on_stop_clicked(self) -> None:
        self.controller.stop()

    @property
    def tool(self) -> str:
        """The 3D tool: ``"orbit"``, ``"fix"``, ``"handle"`` or ``"draw"``."""
        return next(name for name, ident in TOOLS.items() if ident == self._tool)

    def set_tool(self, tool: str, *, announce: bool = False) -> None:
        """Choose the 3D tool (the toolbar's Orbit, Fix Vertices and Handles, or *Draw*);
        ``announce`` emits :attr:`toolChanged` (a choice made in the panel)."""
        if tool not in TOOLS:
            raise ValueError(f"unknown tool {tool!r} (known: {', '.join(TOOLS)})")
        blocked = self.draw_check.blockSignals(True)
        self.draw_check.setChecked(tool == "draw")
        self.draw_check.blockSignals(blocked)
        if TOOLS[tool] != self._tool:
            self._tool = TOOLS[tool]
            self._apply_tool()
        if announce:
            self.toolChanged.emit(tool)

    def _apply_tool(self) -> None:
        tool = self._tool
        self.viewport.set_picking_enabled(tool in (FIX_TOOL, HANDLE_TOOL, DRAW_TOOL))
        self.viewport.set_drags_handles(tool == HANDLE_TOOL)
        self._update_pickable()

    @Slot(bool)
    def _on_draw_check_toggled(self, on: bool) -> None:
        self.set_tool("draw" if on else "orbit", announce=True)

    def _update_pickable(self) -> None:
        """Mesh vertices for Fix / Handle; the ground grid while drawing the curve."""
        import pyvista as pv

        drawing = self._tool == DRAW_TOOL
        if drawing:
            self._ground = self.controller.ground_grid()
            lo, hi = self._ground.min(axis=0), self._ground.max(axis=0)
            plane = pv.Plane(
                center=(0.5 * (lo + hi)).tolist(),
                direction=(0.0, 0.0, 1.0),
                i_size=float(hi[0] - lo[0]),
                j_size=float(hi[1] - lo[1]),
                i_resolution=16,
                j_resolution=16,
            )
            self.viewport.add_layer(
                "pp_ground",
                plane,
                label="Ground plane z = 0",
                color="#b9c4a8",
                opacity=0.35,
                show_edges=True,
                edge_color="#8d9880",
                pickable=False,
            )
            self.viewport.set_pickable_points(self._ground, layer=None)
        else:
            self._ground = None
            if "pp_ground" in self.viewport.layer_names():
                self.viewport.remove_layer("pp_ground")
            if self._shown_vertices is not None:
                self.viewport.set_pickable_points(self._shown_vertices, layer="pp_mesh")
        self._show_curve_points()

    def _show_curve_points(self) -> None:
        """The base-curve points as green spheres while drawing."""
        import pyvista as pv

        pts = self._points
        if self._tool != DRAW_TOOL or pts.shape[0] == 0:
            if "pp_curve_points" in self.viewport.layer_names():
                self.viewport.remove_layer("pp_curve_points")
            return
        p3 = np.column_stack([pts, np.zeros(pts.shape[0])])
        self.viewport.add_layer(
            "pp_curve_points",
            pv.PolyData(p3),
            label="Base-curve points",
            color="#1a9850",
            point_size=14.0,
            render_points_as_spheres=True,
            pickable=False,
        )
