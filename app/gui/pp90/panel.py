"""The PP+90° mode of the main window (issue 6, paper Section 4): orthogonal planar lines.

The designer edits the points of the base curve c in z = 0 in a table, sets the origin of
the map ζ ↦ √ζ and (a0, a1) of Eq. (6) with sliders, and sees the sampled Wunderlich surface
(Section 4.1, Fig. 15) update live — the design space is entered through shapes that are
PP+90° already (Fig. 26).  Then the mesh is edited by fixing vertices (pink) and dragging
handles (yellow) while :func:`solver.pp90.edit_pp90` keeps both families planar and the
midline angles at 90° (Eqs. 8, 10, 12-13; Figs. 18-20) on a background
:class:`~app.worker.Runner` (a short live solve while dragging, the full one on release).

The plane families are rendered as the supporting structure (Fig. 24(c,d)): every polyline
becomes a planar beam, a strip in its own plane along the surface normal; the result panel
shows δ_P per family, the midline-angle deviation and its histogram (Fig. 18(f)).

What the designer made here — the base curve, the surface's parameters, the edit options,
the fixed vertices, the handles and their targets, the edited mesh and its report — is
:meth:`PP90Panel.mode_state` (the layout is in :mod:`app.project.mode_states`); the project saves
it and :meth:`PP90Panel.set_mode_state` puts it back.  Each completed step emits
``stateChanged(undo text)``; a handle drag is one step, when the edit after the release ends.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from PySide6.QtCore import Qt, Signal, Slot
from PySide6.QtWidgets import (
    QAbstractItemView,
    QButtonGroup,
    QCheckBox,
    QComboBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPushButton,
    QRadioButton,
    QSlider,
    QSpinBox,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from app.gui.history import StepDebouncer
from app.gui.worker import Failure, Runner
from app.project import mode_states
from app.project.state import mode_state
from app.scene.layers import ENERGY_COLORS, ENERGY_LABELS
from widgets.energy_plot import EnergyPlot
from widgets.weights import WeightSliders

__all__ = [
    "DEFAULT_CURVE",
    "PP90Job",
    "PP90Outcome",
    "PP90Panel",
    "beam_strips",
    "hide_solver_options",
    "pp90_job",
]

# An arch in plan (the curve of tests/solver/test_pp90.py) and its origin, after Fig. 18.
DEFAULT_CURVE = ((-10.0, 0.0), (-5.0, 4.0), (0.0, 5.0), (5.0, 3.5), (10.0, 0.0))
DEFAULT_ORIGIN = (0.0, -6.0)
DEFAULT_A = (-0.3, 1.0)
SLIDER_STEPS = 200
A_RANGE = mode_states.A_RANGE  # a0 and a1 slider range
U_COLOUR = "#d55e00"
V_COLOUR = "#0072b2"
LAYERS = ("pp_mesh", "pp_u_beams", "pp_v_beams", "pp_fixed")
LIVE_ITERATIONS = 3
DRAW_TOOL = 3  # the tool id of "draw the base curve"
GROUND_STEPS = 160  # the ground grid a click snaps to, per side


# ------------------------------------------------------------------------------- the job


@dataclass(frozen=True, kw_only=True, eq=False)
class PP90Job:
    """An edit of a PP+90° mesh (the arguments of :func:`solver.pp90.edit_pp90`)."""

    mesh: Any  # QuadMesh
    fixed: np.ndarray
    handles: dict = field(default_factory=dict)
    horizontal_family: str | None = None
    ground_boundary: bool = False
    soft_orthogonality: bool = False
    weights: dict = field(default_factory=dict)
    iterations: int = 10


@dataclass(frozen=True, eq=False)
class PP90Outcome:
    """An edited mesh: its vertices, the report (``PP90Report.as_dict()``), energies."""

    vertices: np.ndarray
    report: dict
    history: tuple[dict, ...]
    warnings: tuple[str, ...]


def pp90_job(job: PP90Job) -> Generator[Any, None, PP90Outcome]:
    """Edit under PP + E_orth + fairness (Section 4.2) as a generator job for the Runner."""
    from solver.core.stages import Stage
    from solver.pp90.edit import edit_pp90

    yield Stage("edit", f"PP+90° edit: {job.mesh.n_vertices} vertices, {len(job.handles)} handles")
    res = edit_pp90(
        job.mesh,
        fixed=np.asarray(job.fixed, np.int64),
        handles=job.handles or None,
        horizontal_family=job.horizontal_family,
        ground_boundary=job.ground_boundary,
        soft_orthogonality=job.soft_orthogonality,
        weights=job.weights or None,
        iterations=int(job.iterations),
    )
    return PP90Outcome(
        vertices=np.asarray(res.vertices, np.float64).copy(),
        report=res.report.as_dict(),
        history=tuple(dict(h) for h in res.solve.history),
        warnings=tuple(res.warnings),
    )


def hide_solver_options(sliders: WeightSliders) -> None:
    """Hide the sliders' solver options (iterations, damping, plane orientation): a mode
    panel has its own, and its planes are not chosen this way."""
    for box in sliders.findChildren(QGroupBox):
        if not box.title().startswith("Weights"):
            box.hide()


class _Job:
    def __init__(self, job: PP90Job):
        self.job = job

    def __call__(self):
        return pp90_job(self.job)


# ------------------------------------------------------------------------- geometry


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit vertex normals: the sum of the adjacent quads' diagonal cross products."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    n_f = np.cross(v[f[:, 2]] - v[f[:, 0]], v[f[:, 3]] - v[f[:, 1]])
    out = np.zeros_like(v)
    for k in range(4):
        np.add.at(out, f[:, k], n_f)
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    return out / np.maximum(norm, 1e-300)


def beam_strips(vertices, polylines, normals, *, depth: float):
    """Planar beams of a family (Fig. 24(c,d)): each polyline swept in its own plane.

    At every vertex the strip runs a distance ``depth`` along the vertex normal projected
    into the polyline's best-fit plane, so each beam is exactly planar when the polyline is.
    Returns ``(points (2k, 3), quads (q, 4))``.
    """
    v = np.asarray(vertices, np.float64)
    pts, quads, base = [], [], 0
    for pl in polylines:
        idx = np.asarray(pl, np.int64)
        if idx.size < 2:
            continue
        p = v[idx]
        centred = p - p.mean(axis=0)
        if idx.size >= 3:
            plane_n = np.linalg.svd(centred, full_matrices=False)[2][-1]
        else:
            plane_n = np.zeros(3)
        d = normals[idx] - np.outer(normals[idx] @ plane_n, plane_n)
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
        pts.append(np.vstack([p, p - depth * d]))
        k = idx.size
        a = np.arange(k - 1) + base
        quads.append(np.column_stack([a, a + 1, a + 1 + k, a + k]))
        base += 2 * k
    if not pts:
        return np.zeros((0, 3)), np.zeros((0, 4), np.int64)
    return np.vstack(pts), np.vstack(quads)


def _quad_poly(points, quads):
    import pyvista as pv

    q = np.asarray(quads, np.int64)
    cells = np.column_stack([np.full(q.shape[0], 4), q]).ravel()
    return pv.PolyData(np.asarray(points, np.float64), faces=cells)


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


# ----------------------------------------------------------------------------- the panel


class PP90Panel(QWidget):
    """The PP+90° mode's controls, drawing into the window's 3D ``viewport``.

    Signals
    -------
    edited(dict)
        The report of a finished (committed) edit.
    failed(str)
        A run or a preview that failed.
    stateChanged(str)
        A step of the designer's is complete (its undo text): :meth:`mode_state` changed.
    """

    edited = Signal(dict)
    failed = Signal(str)
    runFailed = Signal(str)  # an edit run failed, not a live step (the window shows a dialog)
    stateChanged = Signal(str)
    mode_key = "pp90"

    def __init__(
        self,
        viewport,
        *,
        runner: Runner | None = None,
        isolation: str = "process",
        parent: QWidget | None = None,
    ):
        super().__init__(parent)
        self.setObjectName("pp90Panel")
        self.viewport = viewport
        self.runner = runner if runner is not None else Runner(self, isolation=isolation)
        self.wunderlich = None  # the WunderlichResult of the preview
        self.mesh = None  # the current QuadMesh (the preview or the edited mesh)
        self.fixed = np.zeros(0, np.int64)
        self.handles: dict[int, np.ndarray] = {}
        self.report: dict | None = None
        self.history: tuple[dict, ...] = ()  # the energies of the edit that made the report
        self.active = False
        self._curve = np.zeros((0, 2))  # the base curve the mesh was sampled from
        self._run_text = "Run the edit"
        self._steps = StepDebouncer(self)
        self._steps.step.connect(self.stateChanged)
        self._ground: np.ndarray | None = None  # the pickable ground grid while drawing
        self._shown_vertices: np.ndarray | None = None
        self._building = True
        self._build()
        self._building = False
        self.runner.item.connect(self._on_runner_item)
        self.runner.done.connect(self._on_runner_done)
        self.runner.error.connect(self._on_runner_error)
        self.runner.busyChanged.connect(self._on_runner_busyChanged)
        self.viewport.vertexPicked.connect(self._on_viewport_vertexPicked)
        self.viewport.handleMoved.connect(self._on_viewport_handleMoved)
        self.viewport.handleReleased.connect(self._on_viewport_handleReleased)
        self.preview()
        self._initial_state = self.mode_state()

    # --------------------------------------------------------------------- building

    def _slider(self, name: str, lo: float, hi: float, value: float) -> QSlider:
        s = QSlider(Qt.Orientation.Horizontal)
        s.setObjectName(name)
        s.setRange(0, SLIDER_STEPS)
        s.setProperty("range", (lo, hi))
        s.setValue(self.slider_position(s, value))
        s.valueChanged.connect(self._on_parameter_changed)
        s.sliderReleased.connect(self._on_slider_released)
        return s

    @staticmethod
    def slider_position(slider: QSlider, value: float) -> int:
        lo, hi = slider.property("range")
        return int(round((value - lo) / (hi - lo) * SLIDER_STEPS))

    @staticmethod
    def slider_value(slider: QSlider) -> float:
        lo, hi = slider.property("range")
        return float(lo + (hi - lo) * slider.value() / SLIDER_STEPS)

    def _build(self) -> None:
        self.curve_table = QTableWidget(0, 2)
        self.curve_table.setObjectName("pp_curve")
        self.curve_table.setHorizontalHeaderLabels(["x", "y"])
        self.curve_table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.curve_table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.curve_table.setMinimumHeight(140)
        for x, y in DEFAULT_CURVE:
            self._append_row(x, y)
        self.curve_table.itemChanged.connect(self._on_curve_itemChanged)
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

        self.origin_x = self._slider("pp_origin_x", *mode_states.ORIGIN_RANGE, DEFAULT_ORIGIN[0])
        self.origin_y = self._slider("pp_origin_y", *mode_states.ORIGIN_RANGE, DEFAULT_ORIGIN[1])
        self.a0_slider = self._slider("pp_a0", *A_RANGE, DEFAULT_A[0])
        self.a1_slider = self._slider("pp_a1", *A_RANGE, DEFAULT_A[1])
        self.m_box, self.n_box = QSpinBox(), QSpinBox()
        for box, value in ((self.m_box, 10), (self.n_box, 21)):
            box.setRange(*mode_states.PP90_SAMPLES)
            box.setValue(value)
            box.valueChanged.connect(self._on_parameter_changed)
        self.parameter_label = QLabel("")
        self.parameter_label.setObjectName("pp_parameters")
        self.parameter_label.setWordWrap(True)
        surface = QGroupBox("Wunderlich surface (Eqs. 5-6)")
        sf = QFormLayout(surface)
        sf.addRow("Origin x", self.origin_x)
        sf.addRow("Origin y", self.origin_y)
        sf.addRow("a0", self.a0_slider)
        sf.addRow("a1", self.a1_slider)
        samples = QHBoxLayout()
        samples.addWidget(self.m_box)
        samples.addWidget(QLabel("×"))
        samples.addWidget(self.n_box)
        sf.addRow("Samples m × n", samples)
        sf.addRow(self.parameter_label)

        self.tool_group = QButtonGroup(self)
        self.orbit_radio = QRadioButton("Orbit")
        self.fix_radio = QRadioButton("Fix")
        self.handle_radio = QRadioButton("Handle")
        self.orbit_radio.setChecked(True)
        tools = QHBoxLayout()
        for k, r in enumerate((self.orbit_radio, self.fix_radio, self.handle_radio)):
            self.tool_group.addButton(r, k)
            tools.addWidget(r)
        self.draw_radio = QRadioButton("Draw: click the ground plane to add points")
        self.draw_radio.setObjectName("pp_draw")
        self.draw_radio.setToolTip(
            "Each click on the ground plane z = 0 in the 3D view appends a base-curve point "
            f"(snapped to a {GROUND_STEPS}-step grid over the curve's surroundings)"
        )
        self.tool_group.addButton(self.draw_radio, DRAW_TOOL)
        self.new_curve_button = QPushButton("New curve")
        self.new_curve_button.setToolTip("Remove all points and draw a new base curve")
        draw = QHBoxLayout()
        draw.addWidget(self.draw_radio, 1)
        draw.addWidget(self.new_curve_button)
        cl.addLayout(draw)
        self.tool_group.idToggled.connect(self._on_tool_toggled)
        self.fix_bottom_button = QPushButton("Fix bottom boundary")
        self.clear_button = QPushButton("Clear")
        self.horizontal_box = QComboBox()
        self.horizontal_box.addItem("none", None)
        self.horizontal_box.addItem("V (floor slabs)", "V")
        self.horizontal_box.addItem("U", "U")
        self.horizontal_box.setCurrentIndex(1)
        self.ground_check = QCheckBox("Ground boundary stays on z = 0")
        self.soft_check = QCheckBox("Soft orthogonality (Fig. 18(e))")
        self.iter_box = QSpinBox()
        self.iter_box.setRange(*mode_states.PP90_ITERATIONS)
        self.iter_box.setValue(10)
        self.run_button = QPushButton("Run edit")
        self.run_button.setObjectName("pp_run")
        self.edit_label = QLabel("")
        self.edit_label.setWordWrap(True)
        edit = QGroupBox("Edit (PP + orthogonality kept)")
        ef = QFormLayout(edit)
        ef.addRow("3D tool", tools)
        brow = QHBoxLayout()
        brow.addWidget(self.fix_bottom_button)
        brow.addWidget(self.clear_button)
        ef.addRow(brow)
        ef.addRow("Horizontal family", self.horizontal_box)
        ef.addRow(self.ground_check)
        ef.addRow(self.soft_check)
        ef.addRow("Iterations", self.iter_box)
        ef.addRow(self.run_button)
        ef.addRow(self.edit_label)

        self.sliders = WeightSliders()
        self.sliders.setObjectName("pp_weights")
        for key in ("pq", "static", "prox", "prox_tan"):
            self.sliders.set_term_visible(key, False)
        from solver.pp90.edit import DEFAULT_WEIGHTS

        d = DEFAULT_WEIGHTS.as_dict()
        self.sliders.set_weights({k: d.get(k, 0.0) for k in self.sliders.terms()})
        hide_solver_options(self.sliders)
        self.result_label = QLabel("")
        self.result_label.setObjectName("pp_results")
        self.result_label.setTextFormat(Qt.TextFormat.RichText)
        self.result_label.setWordWrap(True)
        self.energy_plot = EnergyPlot(labels=ENERGY_LABELS, colors=ENERGY_COLORS)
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

        self.add_point_button.clicked.connect(self._on_add_point_clicked)
        self.new_curve_button.clicked.connect(self._on_new_curve_clicked)
        self.remove_point_button.clicked.connect(self._on_remove_point_clicked)
        self.closed_check.toggled.connect(self._on_parameter_changed)
        self.fix_bottom_button.clicked.connect(self._on_fix_bottom_clicked)
        self.clear_button.clicked.connect(self._on_clear_clicked)
        self.run_button.clicked.connect(self._on_run_clicked)
        self.horizontal_box.currentIndexChanged.connect(self._on_edit_option_changed)
        self.ground_check.toggled.connect(self._on_edit_option_changed)
        self.soft_check.toggled.connect(self._on_edit_option_changed)
        self.iter_box.valueChanged.connect(self._on_iterations_valueChanged)
        self.sliders.weightsChanged.connect(self._on_sliders_weightsChanged)

    def _append_row(self, x: float, y: float) -> None:
        r = self.curve_table.rowCount()
        self.curve_table.insertRow(r)
        for c, value in enumerate((x, y)):
            self.curve_table.setItem(r, c, QTableWidgetItem(_coordinate_text(value)))

    # ------------------------------------------------------------------------- API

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

    def set_curve_points(self, points) -> None:
        self._fill_curve_table(points)
        self.preview()
        self._steps.changed("Set the base curve")

    def _fill_curve_table(self, points) -> None:
        blocked = self.curve_table.blockSignals(True)
        self.curve_table.setRowCount(0)
        for x, y in np.asarray(points, np.float64).reshape(-1, 2):
            self._append_row(float(x), float(y))
        self.curve_table.blockSignals(blocked)

    def parameters(self) -> dict:
        return {
            "origin": (self.slider_value(self.origin_x), self.slider_value(self.origin_y)),
            "a0": self.slider_value(self.a0_slider),
            "a1": self.slider_value(self.a1_slider),
            "m": self.m_box.value(),
            "n": self.n_box.value(),
            "closed": self.closed_check.isChecked(),
        }

    def preview(self) -> bool:
        """Sample the Wunderlich surface now (milliseconds: in the GUI thread) and show it.

        The edits (fixed vertices, handles) belong to the old mesh and are dropped.
        """
        from solver.core.errors import InputError
        from solver.pp90.wunderlich import wunderlich_mesh

        if self._building:
            return False
        p = self.parameters()
        try:
            pts = self.curve_points()
            w = wunderlich_mesh(
                pts, p["origin"], p["a0"], p["a1"], p["m"], p["n"], closed=p["closed"]
            )
        except (InputError, ValueError) as exc:
            self.parameter_label.setText(f"<span style='color:#c00'>{exc}</span>")
            self.failed.emit(str(exc))
            return False
        self.runner.invalidate()
        self.wunderlich, self.mesh = w, w.mesh
        self._curve = pts.copy()
        self.fixed, self.handles, self.report = np.zeros(0, np.int64), {}, None
        self.history = ()
        self._show_parameters(p, w)
        self.result_label.setText("")
        self.energy_plot.clear()
        if self.active:
            self._show_mesh(self.mesh.vertices)
            self._show_edits()
        return True

    def _show_parameters(self, p: dict, w) -> None:
        r = w.report
        self.parameter_label.setText(
            f"origin ({p['origin'][0]:.2f}, {p['origin'][1]:.2f}), a0 = {p['a0']:.3f}, "
            f"a1 = {p['a1']:.3f}; u ∈ [0, {r.u_max:.3g}] ({r.limit}); midline deviation "
            f"max {r.midline_deviation_max:.2f}°, mean {r.midline_deviation_mean:.2f}°"
            + ("".join(f"<br>⚠ {x}" for x in r.warnings))
        )

    def activate(self) -> None:
        """The mode was chosen: show the mesh, its beams and the edits."""
        first = "pp_mesh" not in self.viewport.layer_names()
        self.active = True
        if self.mesh is not None:
            self._show_mesh(self.mesh.vertices)
            self._show_edits()
        self._on_tool_toggled(self.tool_group.checkedId(), True)
        if first:
            self.viewport.view_isometric()
            self.viewport.reset_camera()

    def deactivate(self) -> None:
        """Another mode was chosen: drop a running edit (the layers stay)."""
        self.active = False
        self.runner.invalidate()

    def toggle_fixed(self, index: int) -> None:
        if self.mesh is None or not 0 <= index < self.mesh.n_vertices:
            return
        self.handles.pop(index, None)
        was = index in self.fixed
        if was:
            self.fixed = self.fixed[self.fixed != index]
        else:
            self.fixed = np.union1d(self.fixed, [index]).astype(np.int64)
        self._show_edits()
        self._steps.changed(f"{'Free' if was else 'Fix'} vertex {index}")

    def toggle_handle(self, index: int) -> None:
        if self.mesh is None or not 0 <= index < self.mesh.n_vertices:
            return
        self.fixed = self.fixed[self.fixed != index]
        was = index in self.handles
        if was:
            del self.handles[index]
        else:
            self.handles[index] = self.mesh.vertices[index].copy()
        self._show_edits()
        self._steps.changed(f"{'Remove' if was else 'Add'} handle {index}")

    def fix_bottom(self) -> None:
        from solver.pp90.edit import bottom_boundary

        if self.mesh is None:
            return
        bottom = bottom_boundary(self.mesh)
        self.fixed = np.union1d(self.fixed, bottom).astype(np.int64)
        for i in bottom.tolist():
            self.handles.pop(int(i), None)
        self._show_edits()
        self._steps.changed("Fix the bottom boundary")

    def clear_edits(self) -> None:
        self.fixed, self.handles = np.zeros(0, np.int64), {}
        self._show_edits()
        self._steps.changed("Clear fixed vertices and handles")

    def on_vertex_picked(self, index: int) -> None:
        tool = self.tool_group.checkedId()
        if tool == 1:
            self.toggle_fixed(index)
        elif tool == 2:
            self.toggle_handle(index)
        elif tool == DRAW_TOOL and self._ground is not None and 0 <= index < len(self._ground):
            self.add_curve_point(*self._ground[index, :2])

    def add_curve_point(self, x: float, y: float) -> None:
        """Append a base-curve point (a click on the ground plane, or the table's button)."""
        blocked = self.curve_table.blockSignals(True)
        self._append_row(float(x), float(y))
        self.curve_table.blockSignals(blocked)
        if self.curve_table.rowCount() >= 2:
            self.preview()
        self._show_curve_points()
        self._steps.changed("Add a base-curve point")

    def ground_grid(self) -> np.ndarray:
        """The points of z = 0 a click can pick while drawing: a grid around the curve, the
        origin and the mesh, half as wide again on every side."""
        parts = [np.asarray(self.parameters()["origin"], np.float64).reshape(1, 2)]
        try:
            parts.append(self.curve_points())
        except ValueError:
            pass
        if self.mesh is not None:
            parts.append(self.mesh.vertices[:, :2])
        xy = np.vstack(parts)
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        pad = 0.5 * max(float(np.max(hi - lo)), 1.0)
        lo, hi = lo - pad, hi + pad
        gx, gy = np.meshgrid(
            np.linspace(lo[0], hi[0], GROUND_STEPS + 1),
            np.linspace(lo[1], hi[1], GROUND_STEPS + 1),
            indexing="ij",
        )
        return np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])

    def drag_handle(self, index: int, position, *, live: bool = True) -> None:
        """A handle moved: a short solve while dragging (``live``), the full one at the end."""
        if index not in self.handles:
            return
        self.handles[index] = np.asarray(position, np.float64).reshape(3)
        self.run(live=live)
        if not live:
            self._run_text = f"Move handle {index}"  # one step when the edit ends

    def run(self, *, live: bool = False) -> bool:
        """Edit the current mesh on the worker (edit_pp90); a live run is not committed."""
        if self.mesh is None:
            return False
        w = self.sliders.weights()
        weights = {k: w[k] for k in ("pp", "orth", "fair") if k in w}
        if self.soft_check.isChecked():
            weights.pop("orth", None)  # the soft λ3 of edit_pp90
        job = PP90Job(
            mesh=self.mesh,
            fixed=self.fixed.copy(),
            handles={int(k): v.copy() for k, v in self.handles.items()},
            horizontal_family=self.horizontal_box.currentData(),
            ground_boundary=self.ground_check.isChecked(),
            soft_orthogonality=self.soft_check.isChecked(),
            weights=weights,
            iterations=LIVE_ITERATIONS if live else self.iter_box.value(),
        )
        self.runner.start("live" if live else "edit", _Job(job))
        if not live:
            self._run_text = "Run the edit"
        return True

    def shutdown(self) -> None:
        self.runner.shutdown()

    # ------------------------------------------------------------ the saved state

    def export_result(self):
        """``(QuadMesh, None)`` of the mesh shown (previewed or edited) for File › Export."""
        return None if self.mesh is None else (self.mesh, None)

    def mode_state(self) -> dict:
        """What the designer made here, as plain data and float64 / int64 arrays (copies).

        The layout is :mod:`app.project.mode_states`' (pp90); :meth:`set_mode_state` puts it back.
        The base curve is the one the mesh was sampled from (a half-typed table row is not
        part of the design); the 3D tool chosen is not part of it either.
        """
        p = self.parameters()
        mesh = None
        if self.mesh is not None:
            mesh = {
                "vertices": self.mesh.vertices,
                "faces": self.mesh.faces,
                "grid_ij": self.mesh.grid_ij,
            }
        keys = np.fromiter(self.handles.keys(), dtype=np.int64, count=len(self.handles))
        targets = np.array([self.handles[int(k)] for k in keys], np.float64).reshape(-1, 3)
        return mode_state(
            {
                "curve": self._curve,
                "closed": p["closed"],
                "origin": [float(c) for c in p["origin"]],
                "a0": p["a0"],
                "a1": p["a1"],
                "m": p["m"],
                "n": p["n"],
                "horizontal_family": self.horizontal_box.currentData(),
                "ground_boundary": self.ground_check.isChecked(),
                "soft_orthogonality": self.soft_check.isChecked(),
                "iterations": self.iter_box.value(),
                "weights": self.sliders.weights(),
                "mesh": mesh,
                "fixed": np.asarray(self.fixed, np.int64),
                "handle_indices": keys,
                "handle_targets": targets,
                "report": None if self.report is None else dict(self.report),
                "history": [dict(h) for h in self.history],
            },
            "modes.pp90",
        )

    def set_mode_state(self, state: dict | None) -> None:
        """Put the panel back as :meth:`mode_state` described it (None: as it started).

        The widgets are set with their signals blocked, an edit in progress is dropped, the
        3D view is redrawn when the mode is shown, nothing is solved and no step is sent.
        """
        from solver.core.errors import InputError
        from solver.core.mesh import QuadMesh
        from solver.pp90.wunderlich import wunderlich_mesh

        state = mode_state(self._initial_state if state is None else state, "modes.pp90")
        with self._steps.suspended():
            self.runner.invalidate()
            self._fill_curve_table(state["curve"])
            sliders = (
                (self.origin_x, state["origin"][0]),
                (self.origin_y, state["origin"][1]),
                (self.a0_slider, state["a0"]),
                (self.a1_slider, state["a1"]),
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
                self.m_box.setValue(int(state["m"]))
                self.n_box.setValue(int(state["n"]))
                self.closed_check.setChecked(bool(state["closed"]))
                family = state["horizontal_family"]
                index = next(
                    k
                    for k in range(self.horizontal_box.count())
                    if self.horizontal_box.itemData(k) == family
                )
                self.horizontal_box.setCurrentIndex(index)
                self.ground_check.setChecked(bool(state["ground_boundary"]))
                self.soft_check.setChecked(bool(state["soft_orthogonality"]))
                self.iter_box.setValue(int(state["iterations"]))
            finally:
                for w, b in zip(widgets, blocked, strict=True):
                    w.blockSignals(b)
            terms = set(self.sliders.terms())
            self.sliders.set_weights({k: v for k, v in state["weights"].items() if k in terms})
            self._curve = state["curve"]
            p = self.parameters()
            try:  # the surface's figures for the label (milliseconds); the mesh is the saved one
                self.wunderlich = wunderlich_mesh(
                    self._curve, p["origin"], p["a0"], p["a1"], p["m"], p["n"], closed=p["closed"]
                )
                self._show_parameters(p, self.wunderlich)
            except (InputError, ValueError) as exc:
                self.wunderlich = None
                self.parameter_label.setText(f"<span style='color:#c00'>{exc}</span>")
            mesh = state["mesh"]
            self.mesh = (
                None
                if mesh is None
                else QuadMesh(mesh["vertices"], mesh["faces"], grid_ij=mesh["grid_ij"])
            )
            self.fixed = state["fixed"]
            self.handles = {
                int(i): t
                for i, t in zip(state["handle_indices"], state["handle_targets"], strict=True)
            }
            self.report = None if state["report"] is None else dict(state["report"])
            self.history = tuple(dict(h) for h in state["history"])
            self.energy_plot.clear()
            for h in self.history:
                self.energy_plot.add_iteration(h)
            if self.report is not None:
                self._show_report(self.report)
            else:
                self.result_label.setText("")
            self.edit_label.setText(f"{self.fixed.size} fixed, {len(self.handles)} handles")
            if self.active and self.mesh is not None:
                self._show_mesh(self.mesh.vertices)
                self._show_edits()
                self._update_pickable()

    def flush_step(self) -> None:
        """Send a step still waiting for its burst of edits to end (before a save)."""
        self._steps.flush()

    # --------------------------------------------------------------------- showing

    def _show_mesh(self, vertices) -> None:
        mesh = self.mesh
        v = np.asarray(vertices, np.float64)
        self.viewport.add_layer(
            "pp_mesh",
            _quad_poly(v, mesh.faces),
            label="PP+90° mesh",
            color="#f0ede6",
            show_edges=True,
            edge_color="#6a6a6a",
            opacity=0.9,
            pickable=True,
        )
        normals = vertex_normals(v, mesh.faces)
        depth = 0.35 * mesh.mean_edge_length(v)
        for fam, name, colour, label in (
            (mesh.families[0], "pp_u_beams", U_COLOUR, "Beams: U planes"),
            (mesh.families[1], "pp_v_beams", V_COLOUR, "Beams: V planes"),
        ):
            pts, quads = beam_strips(v, [pl.vertices for pl in fam.polylines], normals, depth=depth)
            if quads.shape[0] == 0:
                continue
            self.viewport.add_layer(
                name,
                _quad_poly(pts, quads),
                label=label,
                color=colour,
                opacity=0.55,
                pickable=False,
            )
        self._shown_vertices = v
        if self.tool_group.checkedId() != DRAW_TOOL:
            self.viewport.set_pickable_points(v, layer="pp_mesh")

    def _show_edits(self) -> None:
        import pyvista as pv

        if not self.active or self.mesh is None:
            return
        v = self.mesh.vertices
        if self.fixed.size:
            self.viewport.add_layer(
                "pp_fixed",
                pv.PolyData(v[self.fixed]),
                label="Fixed vertices",
                color="#ff4fa3",
                point_size=14.0,
                render_points_as_spheres=True,
                pickable=False,
            )
        elif "pp_fixed" in self.viewport.layer_names():
            self.viewport.remove_layer("pp_fixed")
        self.viewport.set_handles(dict(self.handles))
        self.edit_label.setText(f"{self.fixed.size} fixed, {len(self.handles)} handles")

    def _show_report(self, report: dict) -> None:
        def ok(flag: bool) -> str:
            return "✔" if flag else "✘"

        dp = report.get("delta_P_max", {})
        lines = [
            " ".join(f"{ok(x < 1e-3)} δ_P max {k} {x:.1e}" for k, x in dp.items()),
            f"{ok(report['midline_deviation_mean'] < 1.0)} midline-angle deviation from 90°: "
            f"mean {report['midline_deviation_mean']:.3f}°, max "
            f"{report['midline_deviation_max']:.3f}°",
        ]
        node = report.get("node_angle_deviation_max")
        if node is not None:
            lines.append(f"{ok(node < 1e-6)} smooth network node angles: max |α − 90°| {node:.1e}°")
        hist = report.get("histogram", {})
        body = "<br>".join(lines)
        if hist:
            body += "<br>Midline angles (Fig. 18(f)):" + histogram_text(
                hist["counts"], hist["edges_deg"], hist.get("below", 0)
            )
        for w in report.get("warnings", []):
            body += f"<br>⚠ {w}"
        self.result_label.setText(body)

    # ------------------------------------------------------------------------ slots

    def _on_parameter_changed(self, *args) -> None:
        self.preview()
        source = self.sender()
        if isinstance(source, QSlider) and source.isSliderDown():
            return  # a drag: one step at its release
        self._steps.changed("Change the Wunderlich surface", debounce=True)

    @Slot()
    def _on_slider_released(self) -> None:
        self._steps.changed("Change the Wunderlich surface")

    def _on_edit_option_changed(self, *args) -> None:
        self._steps.changed("Change the edit options")

    @Slot(int)
    def _on_iterations_valueChanged(self, value: int) -> None:  # noqa: N802
        self._steps.changed("Change the edit options", debounce=True)

    @Slot(dict)
    def _on_sliders_weightsChanged(self, weights) -> None:  # noqa: N802
        self._steps.changed("Change weights")

    @Slot(int)
    def _on_viewport_vertexPicked(self, index: int) -> None:  # noqa: N802
        self.on_vertex_picked(index)

    @Slot(int, object)
    def _on_viewport_handleMoved(self, index: int, position) -> None:  # noqa: N802
        self.drag_handle(index, position, live=True)

    @Slot(int, object)
    def _on_viewport_handleReleased(self, index: int, position) -> None:  # noqa: N802
        self.drag_handle(index, position, live=False)

    @Slot(QTableWidgetItem)
    def _on_curve_itemChanged(self, item) -> None:  # noqa: N802
        if self.preview():
            self._steps.changed("Edit the base curve")

    @Slot()
    def _on_add_point_clicked(self) -> None:
        pts = self.curve_points()
        x, y = (pts[-1] + (pts[-1] - pts[-2])) if len(pts) >= 2 else (0.0, 0.0)
        blocked = self.curve_table.blockSignals(True)
        self._append_row(float(x), float(y))
        self.curve_table.blockSignals(blocked)
        self.preview()
        self._steps.changed("Add a base-curve point")

    @Slot()
    def _on_new_curve_clicked(self) -> None:
        blocked = self.curve_table.blockSignals(True)
        self.curve_table.setRowCount(0)
        self.curve_table.blockSignals(blocked)
        self.draw_radio.setChecked(True)
        self._show_curve_points()

    @Slot()
    def _on_remove_point_clicked(self) -> None:
        rows = sorted({i.row() for i in self.curve_table.selectedIndexes()}) or [
            self.curve_table.rowCount() - 1
        ]
        if self.curve_table.rowCount() - len(rows) < 2:
            return
        for r in reversed(rows):
            self.curve_table.removeRow(r)
        self.preview()
        self._steps.changed("Remove base-curve points")

    @Slot()
    def _on_fix_bottom_clicked(self) -> None:
        self.fix_bottom()

    @Slot()
    def _on_clear_clicked(self) -> None:
        self.clear_edits()

    @Slot()
    def _on_run_clicked(self) -> None:
        self.run()

    @Slot(int, bool)
    def _on_tool_toggled(self, tool: int, on: bool) -> None:
        if on and self.active:
            self.viewport.set_picking_enabled(tool in (1, 2, DRAW_TOOL))
            self._update_pickable()

    def _update_pickable(self) -> None:
        """Mesh vertices for Fix / Handle; the ground grid while drawing the curve."""
        import pyvista as pv

        drawing = self.tool_group.checkedId() == DRAW_TOOL
        if drawing:
            self._ground = self.ground_grid()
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
            if self.mesh is not None:
                self.viewport.set_pickable_points(self._shown_vertices, layer="pp_mesh")
        self._show_curve_points()

    def _show_curve_points(self) -> None:
        """The base-curve points as green spheres while drawing."""
        import pyvista as pv

        if not self.active:
            return
        try:
            pts = self.curve_points()
        except ValueError:
            pts = np.zeros((0, 2))
        if self.tool_group.checkedId() != DRAW_TOOL or pts.shape[0] == 0:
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

    @Slot(str, object)
    def _on_runner_item(self, kind: str, item) -> None:
        message = getattr(item, "message", None)
        if message:
            self.edit_label.setText(str(message))

    @Slot(str, object)
    def _on_runner_done(self, kind: str, result) -> None:
        if not isinstance(result, PP90Outcome):
            return
        if kind == "live":
            if self.active:
                self._show_mesh(result.vertices)
            return
        self.mesh = self.mesh.with_vertices(result.vertices)
        for i in list(self.handles):
            self.handles[i] = self.mesh.vertices[i].copy()
        self.report = dict(result.report)
        self.history = tuple(dict(h) for h in result.history)
        self.energy_plot.clear()
        for h in result.history:
            self.energy_plot.add_iteration(h)
        self._show_report(self.report)
        if self.active:
            self._show_mesh(self.mesh.vertices)
            self._show_edits()
        self._steps.changed(self._run_text)
        self.edited.emit(dict(self.report))

    @Slot(str, object)
    def _on_runner_error(self, kind: str, failure: Failure) -> None:
        from solver.core.errors import InputError, SolverError

        exc = failure.error
        message = (
            str(exc)
            if isinstance(exc, (InputError, SolverError))
            else (f"{type(exc).__name__}: {exc}")
        )
        self.edit_label.setText(f"<span style='color:#c00'>{message}</span>")
        if kind == "edit":  # a moved handle target stays, though its edit failed
            self._steps.changed(self._run_text)
        self.failed.emit(message)
        if kind == "edit":
            self.runFailed.emit(message)

    @Slot(bool)
    def _on_runner_busyChanged(self, busy: bool) -> None:  # noqa: N802
        self.run_button.setEnabled(not busy)
