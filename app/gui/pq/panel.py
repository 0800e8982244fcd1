"""The P+PQ mode's widgets: the :class:`~app.gui.pq.view.PQView` the window shows.

Four docks (rearrangeable) and the main 3D view:

* **Planes** — the (d, θ) quality heatmap with the plane picker and the table of picks
  (Sec. 2.2.1, Fig. 7(c)), the number of planes in the interpolated family;
* **Solver** — the λ weights of Eq. (16) on logarithmic sliders, iterations, damping, plane
  orientation, edge length, Run and Stop, progress;
* **Result and energies** — the figures of the result and the energy of every term per
  iteration, live (Sec. 5.2);
* **Warnings** — envelope, near-asymptotic and missing planes, with where they are.

The 3D view shows the layers of :mod:`app.scene.layers`; with the *Fix* tool a click fixes or
frees a vertex (pink), with *Handles* it adds or removes a handle (yellow) that can be dragged
while the solver follows (Figs. 19-20).  Every edit goes to the
:class:`~app.gui.pq.controller.PQController`; the panel shows what it is told.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject, Qt, Signal, Slot
from PySide6.QtWidgets import (
    QComboBox,
    QDockWidget,
    QDoubleSpinBox,
    QFormLayout,
    QFrame,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QPushButton,
    QRadioButton,
    QScrollArea,
    QSpinBox,
    QSplitter,
    QStyle,
    QVBoxLayout,
    QWidget,
)

from app.gui.panels import (
    DockSpec,
    OutdatedBanner,
    convergence_text,
    format_exponent,
    progress_format,
    shown_energies,
)
from app.gui.pq.scene import PQScene
from app.gui.pq.view import PQView
from app.project.sectors import MAX_PIECES, SECTOR_LAYOUTS
from app.scene.layers import DASHED_ENERGIES, ENERGY_COLORS, ENERGY_LABELS
from widgets.energy_plot import EnergyPlot
from widgets.heatmap import QualityHeatmap
from widgets.progress import StageProgressBar
from widgets.tables import PlaneTable
from widgets.weights import WeightSliders

__all__ = ["COLOUR_MODES", "PQPanel"]

COLOUR_MODES = (
    ("gaussian", "Gaussian curvature K"),
    ("alpha", "Conjugate angle α"),
    ("plain", "Plain"),
)
TOOLS = ("orbit", "fix", "handle")


def _scrolled(widget: QWidget, min_width: int) -> QScrollArea:
    scroll = QScrollArea()
    scroll.setWidget(widget)
    scroll.setWidgetResizable(True)
    scroll.setFrameShape(QFrame.Shape.NoFrame)
    # narrow windows scroll the panel sideways rather than squeezing the 3D view
    scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAsNeeded)
    scroll.setMinimumWidth(min_width)
    return scroll


SECTOR_LABELS = {
    "auto": "Sectors where no family fits",
    "sectors": "Sectors around a singular vertex",
    "pencil": "Pencil of meridian planes",
    "chain": "Sectors around two singular vertices",
}
HEATMAP_TIP = (
    "Quality f(U) of vertical planes (d, θ): bright where planes give well-shaped planar "
    "quads, dark near asymptotic directions, hatched where a plane misses the surface.\n"
    "Click to add a plane, drag to move it, right-click or Delete to remove it."
)


class PQPanel(QObject, PQView):
    """The P+PQ view: its docks' widgets and the layers of its 3D ``viewport``.

    Signals
    -------
    statusMessage(str, int)
        A message for the window's status bar and how long it shows (ms).
    errorRaised(str, str)
        An error for the window's dialog: title, message.
    """

    statusMessage = Signal(str, int)
    errorRaised = Signal(str, str)

    def __init__(self, viewport, parent: QObject | None = None):
        super().__init__(parent)
        self.viewport = viewport
        self.controller = None  # set by bind()
        self.tool = "orbit"
        self.scene = PQScene(viewport, self)
        self._warning_points = np.zeros((0, 3))
        self._running = False
        self._build_planes()
        self._build_solver()
        self._build_result()
        self._build_warnings()
        self.colour_box = QComboBox()
        self.colour_box.setObjectName("colourBy")
        for key, label in COLOUR_MODES:
            self.colour_box.addItem(label, key)
        self.colour_box.setToolTip("What the reference surface's colours show")
        self.docks = (
            DockSpec(
                "Planes — quality map f(U)",
                "planesDock",
                self.planes_widget,
                Qt.DockWidgetArea.LeftDockWidgetArea,
            ),
            DockSpec(
                "Warnings",
                "warningsDock",
                self.warnings_list,
                Qt.DockWidgetArea.LeftDockWidgetArea,
                below="planesDock",
            ),
            DockSpec(
                "Solver", "solverDock", self.solver_widget, Qt.DockWidgetArea.RightDockWidgetArea
            ),
            DockSpec(
                "Result and energies",
                "energyDock",
                self.result_widget,
                Qt.DockWidgetArea.RightDockWidgetArea,
                below="solverDock",
            ),
        )
        self.set_running(False)

    def bind(self, controller) -> None:
        """Connect the widgets to the controller (after both exist)."""
        self.controller = controller
        c = controller
        self.heatmap.picksEditing.connect(self._on_heatmap_picksEditing)
        self.heatmap.picksChanged.connect(self._on_heatmap_picksChanged)
        self.heatmap.selectionChanged.connect(self._on_heatmap_selectionChanged)
        self.table.picksEdited.connect(self._on_table_picksEdited)
        self.table.inputRejected.connect(self._on_table_inputRejected)
        self.table.rowSelected.connect(self._on_table_rowSelected)
        self.sliders.weightsChanged.connect(self._on_sliders_weightsChanged)
        self.sliders.weightsEditing.connect(self._on_sliders_weightsEditing)
        self.sliders.optionsChanged.connect(self._on_sliders_optionsChanged)
        self.n_planes_box.valueChanged.connect(self._on_n_planes_valueChanged)
        self.edge_box.valueChanged.connect(self._on_edge_valueChanged)
        self.faces_box.currentIndexChanged.connect(self._on_faces_currentIndexChanged)
        self.sector_box.currentIndexChanged.connect(self._on_sector_box_currentIndexChanged)
        self.pieces_box.valueChanged.connect(self._on_pieces_valueChanged)
        self.fit_button.clicked.connect(self._on_fit_clicked)
        self.auto_button.clicked.connect(self._on_auto_clicked)
        self.clear_planes_button.clicked.connect(self._on_clear_planes_clicked)
        self.run_button.clicked.connect(self._on_run_clicked)
        self.stop_button.clicked.connect(self._on_stop_clicked)
        self.colour_box.currentIndexChanged.connect(self._on_colour_currentIndexChanged)
        self.warnings_list.currentRowChanged.connect(self._on_warnings_currentRowChanged)
        self.viewport.vertexPicked.connect(self._on_viewport_vertexPicked)
        self.viewport.handleMoved.connect(self._on_viewport_handleMoved)
        self.viewport.handleReleased.connect(self._on_viewport_handleReleased)
        self.viewport.singularityMoved.connect(self._on_viewport_singularityMoved)
        self.viewport.singularityReleased.connect(self._on_viewport_singularityReleased)
        assert c is self.controller

    # ------------------------------------------------------------------- building

    def _build_planes(self) -> None:
        self.heatmap = QualityHeatmap()
        self.heatmap.setObjectName("heatmap")
        self.heatmap.setToolTip(HEATMAP_TIP)
        self.table = PlaneTable()
        self.table.setObjectName("planeTable")
        self.n_planes_box = QSpinBox()
        self.n_planes_box.setObjectName("n_planes")
        self.n_planes_box.setRange(2, 400)
        self.n_planes_box.setKeyboardTracking(False)
        self.n_planes_box.setToolTip(
            "How many planes the family interpolated through the picks has"
        )
        self.fit_button = QPushButton("Fit to edge length")
        self.fit_button.setToolTip(
            "Choose the number of planes so that they are about one edge "
            "length apart on the surface"
        )
        self.auto_button = QPushButton("Automatic planes")
        self.auto_button.setToolTip(
            "Choose the planes automatically (the best direction of "
            "parallel planes, varied where that helps) and run"
        )
        self.sector_box = QComboBox()
        self.sector_box.setObjectName("sector_layout")
        for key in SECTOR_LAYOUTS:
            self.sector_box.addItem(SECTOR_LABELS.get(key, f"{key} sectors"), key)
        self.sector_box.setToolTip(
            "What Automatic planes make where one family of parallel planes meets asymptotic "
            "directions (Sec. 2.2.2, Fig. 8): a mesh in sectors around a singular vertex, "
            "each sector with its own parallel planes, or a pencil of meridian planes through "
            "it, or sectors around two singular vertices joined by strips of parallel planes. "
            "Drag the orange spheres in the 3D view to place the vertices."
        )
        self.pieces_box = QSpinBox()
        self.pieces_box.setObjectName("pieces")
        self.pieces_box.setRange(1, MAX_PIECES)
        self.pieces_box.setKeyboardTracking(False)
        self.pieces_box.setToolTip(
            "Cut each sector's planar polylines into this many planar pieces (each its own "
            "plane): more freedom to follow the surface, more joints to build"
        )
        self.clear_planes_button = QPushButton("Clear")
        self.clear_planes_button.setToolTip("Remove all picked planes")
        row = QHBoxLayout()
        row.addWidget(QLabel("Planes in the family"))
        row.addWidget(self.n_planes_box)
        row.addWidget(self.fit_button)
        row.addStretch(1)
        row2 = QHBoxLayout()
        row2.addWidget(self.auto_button)
        row2.addStretch(1)
        row2.addWidget(self.clear_planes_button)
        row3 = QHBoxLayout()
        row3.addWidget(self.sector_box, 1)
        row3.addWidget(QLabel("Pieces"))
        row3.addWidget(self.pieces_box)
        splitter = QSplitter(Qt.Orientation.Vertical)
        splitter.addWidget(self.heatmap)
        splitter.addWidget(self.table)
        splitter.setStretchFactor(0, 4)
        splitter.setStretchFactor(1, 1)
        splitter.setChildrenCollapsible(False)
        box = QWidget()
        layout = QVBoxLayout(box)
        layout.setContentsMargins(6, 4, 6, 6)
        layout.addWidget(splitter, 1)
        layout.addLayout(row)
        layout.addLayout(row2)
        layout.addLayout(row3)
        box.setMinimumWidth(340)
        self.planes_widget = box

    def _build_solver(self) -> None:
        self.sliders = WeightSliders()
        self.sliders.setObjectName("weights")
        horizontal = self.sliders.findChild(QRadioButton, "plane_mode_horizontal")
        if horizontal is not None:
            horizontal.setEnabled(False)
            horizontal.setToolTip("Horizontal planes belong to the PP+90° and funicular modes")
        self.edge_box = QDoubleSpinBox()
        self.edge_box.setObjectName("edge_length")
        self.edge_box.setRange(0.0, 1000.0)
        self.edge_box.setDecimals(3)
        self.edge_box.setSingleStep(0.1)
        self.edge_box.setSuffix(" m")
        self.edge_box.setSpecialValueText("auto (diagonal / 40)")
        self.edge_box.setKeyboardTracking(False)
        self.edge_box.setToolTip("Target edge length of the quad mesh along the planar lines")
        self.faces_box = QComboBox()
        self.faces_box.setObjectName("faces")
        self.faces_box.addItem("planar (P+PQ)", "planar")
        self.faces_box.addItem("orthogonal (P+90°)", "orthogonal")
        self.faces_box.setToolTip(
            "Planar faces: the second polylines follow the conjugate direction and every face "
            "is flat glass (P+PQ).\nOrthogonal: the second polylines cross the planar ones at "
            "right angles and the faces twist (P+90°, for gridshells of straight-jointed "
            "beams, Table 3)."
        )
        self.run_button = QPushButton("Run")
        self.run_button.setObjectName("run")
        self.stop_button = QPushButton("Stop")
        self.stop_button.setObjectName("stop")
        self.progress = StageProgressBar()
        self.progress.setObjectName("progress")
        self.progress.setTextVisible(True)
        self.progress.setFormat("")
        self.stage_label = QLabel("")
        self.stage_label.setObjectName("stage")
        self.stage_label.setWordWrap(True)
        form = QFormLayout()
        form.addRow("Edge length", self.edge_box)
        form.addRow("Faces", self.faces_box)
        buttons = QHBoxLayout()
        buttons.addWidget(self.run_button, 2)
        buttons.addWidget(self.stop_button, 1)
        box = QWidget()
        layout = QVBoxLayout(box)
        layout.setContentsMargins(6, 4, 6, 6)
        layout.addLayout(form)
        layout.addLayout(buttons)  # Run and Stop first: they must never scroll out of sight
        layout.addWidget(self.progress)
        layout.addWidget(self.stage_label)
        layout.addWidget(self.sliders)
        layout.addStretch(1)
        scroll = _scrolled(box, 300)
        self.natural_width = (
            box.minimumSizeHint().width() + scroll.verticalScrollBar().sizeHint().width() + 8
        )
        self.solver_widget = scroll

    def _build_result(self) -> None:
        self.result_label = QLabel("")
        self.result_label.setObjectName("results")
        self.result_label.setTextFormat(Qt.TextFormat.RichText)
        self.result_label.setWordWrap(True)
        self.result_label.setAlignment(Qt.AlignmentFlag.AlignTop | Qt.AlignmentFlag.AlignLeft)
        self.result_label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.energy_plot = EnergyPlot(
            labels=ENERGY_LABELS, colors=ENERGY_COLORS, dashed=DASHED_ENERGIES
        )
        self.energy_plot.setObjectName("energyPlot")
        self.energy_plot.setMinimumHeight(200)
        self.outdated_label = OutdatedBanner()
        box = QWidget()
        layout = QVBoxLayout(box)
        layout.setContentsMargins(8, 4, 6, 6)
        layout.addWidget(self.outdated_label)
        layout.addWidget(self.result_label)
        layout.addWidget(self.energy_plot, 1)
        self.result_widget = box

    def _build_warnings(self) -> None:
        self.warnings_list = QListWidget()
        self.warnings_list.setObjectName("warnings")
        self.warnings_list.setWordWrap(True)
        self.warnings_list.setAlternatingRowColors(True)
        self.warnings_list.setToolTip("Problems of the plane family; select one to mark its place")
        self.warnings_list.setMinimumHeight(90)

    def set_warnings_title(self, count: int) -> None:
        """The warnings dock's title (the window keeps the dock)."""
        dock = self.warnings_list.parentWidget()
        while dock is not None and not isinstance(dock, QDockWidget):
            dock = dock.parentWidget()
        if dock is not None:
            dock.setWindowTitle(f"Warnings ({count})" if count else "Warnings")

    # --------------------------------------------------------------------- PQView

    def show_status(self, message: str) -> None:
        self.statusMessage.emit(message, 15_000)

    def show_error(self, title: str, message: str) -> None:
        self.errorRaised.emit(title, message)

    def show_reference(self, vertices, faces, *, gaussian=None, alpha=None) -> None:
        self.scene.show_reference(vertices, faces, gaussian=gaussian, alpha=alpha)

    def clear_reference(self) -> None:
        self.scene.clear_reference()

    def show_quality_map(self, d, theta, values) -> None:
        self.heatmap.set_map(d, theta, values)

    def show_asymptotic(self, first, second) -> None:
        self.scene.show_asymptotic(first, second)

    def clear_analysis(self) -> None:
        self.heatmap.clear_map()
        self.scene.clear_asymptotic()

    def show_picks(self, picks) -> None:
        self.heatmap.set_picks(picks)
        self.table.set_picks(picks)

    def centre_map_on(self, theta) -> None:
        self.heatmap.centre_on(theta)

    def show_family(self, normals, offsets, *, d=None, theta=None, live: bool = False) -> None:
        self.heatmap.set_family(d, theta)
        self.scene.show_family(normals, offsets, live=live)

    def clear_family(self) -> None:
        self.heatmap.set_family(None)
        self.scene.clear_family()

    def show_sectors(self, centre, rays, *, d, theta, groups, describe: str) -> None:
        self.heatmap.set_sectors(d, theta, groups)
        self.heatmap.setToolTip(
            f"{HEATMAP_TIP}\n\nThe mesh is made in {describe}: each sector's planes are a "
            "column of points at its direction, numbered by sector"
        )
        self.scene.show_sectors(centre, rays)

    def clear_sectors(self) -> None:
        self.heatmap.set_sectors(None)
        self.heatmap.setToolTip(HEATMAP_TIP)
        self.scene.clear_sectors()

    def show_field(self, centres, t1, t2, *, length: float) -> None:
        self.scene.show_field(centres, t1, t2, length=length)

    def show_warnings(self, warnings: list[dict]) -> None:
        self.warnings_list.clear()
        icons = {
            "envelope": "SP_MessageBoxCritical",
            "asymptotic": "SP_MessageBoxWarning",
            "miss": "SP_MessageBoxInformation",
        }
        style = self.warnings_list.style()
        for w in warnings:
            icon = style.standardIcon(
                getattr(QStyle.StandardPixmap, icons.get(w["kind"], "SP_MessageBoxWarning"))
            )
            item = QListWidgetItem(icon, w["message"])
            item.setToolTip(w["message"])
            self.warnings_list.addItem(item)
        self._warning_points = np.array([w["location"] for w in warnings], dtype=np.float64)
        self._warning_points = self._warning_points.reshape(-1, 3)
        count = len(warnings)
        self.set_warnings_title(count)
        if count == 0:
            item = QListWidgetItem(
                "No warnings: the planes meet the surface, keep away from "
                "asymptotic directions and their envelope does not touch it."
            )
            item.setFlags(Qt.ItemFlag.NoItemFlags)
            self.warnings_list.addItem(item)
        self.scene.show_warning_points(self._warning_points)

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
        self.scene.show_mesh(
            vertices,
            faces,
            delta_f,
            polylines,
            plane_of,
            polygons=polygons,
            live=live,
            midline_deg=midline_deg,
        )

    def show_outline(self, loops) -> None:
        self.scene.show_outline(loops)

    def clear_mesh(self) -> None:
        self.scene.clear_mesh()

    def show_fixed(self, points) -> None:
        self.scene.show_fixed(points)

    def show_handles(self, handles) -> None:
        self.scene.show_handles(handles)

    def set_pickable(self, points) -> None:
        self.scene.set_pickable(points)

    def show_weights(self, weights) -> None:
        known = set(self.sliders.terms())
        self.sliders.set_weights({k: v for k, v in weights.items() if k in known})

    def show_options(self, options) -> None:
        self.sliders.set_options(
            {k: options[k] for k in ("iterations", "damping", "plane_mode") if k in options}
        )
        for box, value in (
            (self.n_planes_box, int(options.get("n_planes", 12))),
            (self.edge_box, float(options.get("edge_length") or 0.0)),
        ):
            blocked = box.blockSignals(True)
            box.setValue(value)
            box.blockSignals(blocked)
        for combo, value in (
            (self.faces_box, str(options.get("faces", "planar"))),
            (self.sector_box, str(options.get("sector_layout", "auto"))),
        ):
            blocked = combo.blockSignals(True)
            combo.setCurrentIndex(max(combo.findData(value), 0))
            combo.blockSignals(blocked)
        blocked = self.pieces_box.blockSignals(True)
        self.pieces_box.setValue(int(options.get("pieces", 1)))
        self.pieces_box.blockSignals(blocked)

    def show_terms(self, terms) -> None:
        for term in self.sliders.terms():
            self.sliders.set_term_visible(term, term in terms)

    def show_stage(self, message: str) -> None:
        self.stage_label.setText(message)
        self.statusMessage.emit(message, 0)
        if not message.startswith("Optimising"):
            self.progress.set_busy()  # still, not animated: widgets/progress.py
        else:
            self.progress.setRange(0, max(self.sliders.options()["iterations"], 1))
            self.progress.setValue(0)
            self.progress.setFormat(progress_format("weighted"))

    def show_progress(
        self, iteration: int, iterations: int, energies, *, phase: str = "weighted"
    ) -> None:
        # (a range or format set again re-lays the solver dock out: 10 ms per iteration)
        top = max(int(iterations), int(iteration), 1)
        if self.progress.minimum() != 0 or self.progress.maximum() != top:
            self.progress.setRange(0, top)
        fmt = progress_format(phase)
        if self.progress.format() != fmt:
            self.progress.setFormat(fmt)
        self.progress.setValue(int(iteration))
        if phase == "constraints" and self.energy_plot.phase_start() is None:
            self.energy_plot.mark_phase(iteration - 1)
        self.energy_plot.add_iteration(shown_energies(energies), iteration=iteration)

    def clear_progress(self) -> None:
        self.energy_plot.clear()
        self.progress.reset()

    def show_history(self, history, *, phase_start: int | None = None) -> None:
        self.energy_plot.clear()
        for k, energies in enumerate(history):
            self.energy_plot.add_iteration(shown_energies(energies), iteration=k)
        self.energy_plot.mark_phase(phase_start)

    def show_report(self, report: dict | None) -> None:
        if not report:
            self.result_label.setText(
                "<span style='color:#777'>No result yet: pick planes on the "
                "quality map (or let them be chosen) and press Run.</span>"
            )
            return

        def mark(ok: bool) -> str:
            return (
                "<span style='color:#1a7f37'>✔</span>"
                if ok
                else "<span style='color:#c2410c'>✘</span>"
            )

        df = max(report["delta_f_max"], report.get("delta_f_polygons_max", 0.0))
        mid = report.get("midline_deviation_deg") if report.get("faces") == "orthogonal" else None
        dp = report["delta_P_constrained_max"]
        dist = 100 * report["distance_mean_over_diagonal"]
        dist_max = 100 * report["distance_max_over_diagonal"]
        tol = float(report.get("tolerance", 1e-3))
        seconds = float(report.get("seconds", {}).get("optimize", 0.0))
        rows = [
            (
                "Mesh",
                f"{report['V']:,} vertices, {report.get('quads', report['F']):,} quads, "
                + (
                    f"{report['polygons']:,} polygons on the boundary, "
                    if report.get("polygons")
                    else ""
                )
                + f"{len(report['planes'])} planar lines",
            ),
            (
                (
                    "Midline angles",
                    f"max {mid['max']:.2g}° off 90°, mean {mid['mean']:.2g}° "
                    f"{mark(mid['max'] <= 2.0 and mid['mean'] <= 0.5)} (target max 2°, "
                    "mean 0.5°)",
                )
                if mid is not None
                else (
                    "Face planarity δ_f",
                    f"max {format_exponent(df)}, mean {format_exponent(report['delta_f_mean'])} "
                    f"{mark(df <= tol)}",
                )
            ),
            ("Line planarity δ_P", f"max {format_exponent(dp)} {mark(dp <= tol)}"),
            (
                "Distance to reference",
                f"mean {dist:.3f} % of the diagonal {mark(dist <= 0.2)} (target 0.2 %), "
                f"max {dist_max:.2f} %",
            ),
            ("Solver", f"{convergence_text(report)}, {seconds:.1f} s"),
        ]
        cut = report.get("boundary", {})
        if cut.get("trimmed"):
            dev = cut["boundary_deviation_over_diagonal"]
            worst = 100 * max(dev["design_to_mesh"], dev["mesh_to_design"])
            area = 100 * cut["area_ratio"]
            rows.insert(
                4,
                (
                    "Design boundary",
                    f"covers {area:.1f} % of the design, boundaries {worst:.2f} % of the "
                    f"diagonal apart {mark(abs(area - 100) <= 2 and worst <= 0.5)}",
                ),
            )
        faults = report.get("flipped_faces", 0) + report.get("degenerate_faces", 0)
        if faults:
            rows.append(
                (
                    "Faults",
                    f"<span style='color:#c2410c'>{report['flipped_faces']} "
                    f"flipped, {report['degenerate_faces']} degenerate faces — "
                    "choose other planes</span>",
                )
            )
        html = (
            "<table cellspacing='2'>"
            + "".join(
                f"<tr><td style='color:#555;padding-right:10px'>{k}</td><td>{v}</td></tr>"
                for k, v in rows
            )
            + "</table>"
        )
        self.result_label.setText(html)

    def show_outdated(self, reason: str | None) -> None:
        outdated = self.outdated_label.show_reason(
            reason, figures=(self.result_label, self.energy_plot), run_button=self.run_button
        )
        self.scene.set_outdated(outdated)

    def set_running(self, running: bool) -> None:
        if running != self._running:
            self._running = running
        self.run_button.setEnabled(not running)
        self.stop_button.setEnabled(running)
        if not running:
            if self.progress.is_busy():
                self.progress.reset()
            elif self.progress.value() > 0:
                self.progress.setFormat("%v iterations")  # the run is over: how many it took
            self.stage_label.setText("")

    def running(self) -> bool:
        return self._running

    def set_tool(self, tool: str) -> None:
        """The 3D tool: ``"orbit"``, ``"fix"`` (fix or free vertices) or ``"handle"``."""
        if tool not in TOOLS:
            raise ValueError(f"unknown tool {tool!r}")
        self.tool = tool
        self.viewport.set_picking_enabled(tool != "orbit")
        self.viewport.set_drags_handles(tool == "handle")

    def warm_up(self) -> None:
        """Compile the 3D view's shaders before the first result (:meth:`PQScene.warm_up`)."""
        self.scene.warm_up()

    def close_view(self) -> None:
        """The window closes: no more renders."""
        self.scene.close()

    # -------------------------------------------------------------------- slots

    @Slot(list)
    def _on_heatmap_picksEditing(self, picks) -> None:  # noqa: N802
        self.controller.preview_picks(picks)

    @Slot(list)
    def _on_heatmap_picksChanged(self, picks) -> None:  # noqa: N802
        self.controller.set_picks(picks)

    @Slot(int)
    def _on_heatmap_selectionChanged(self, index: int) -> None:  # noqa: N802
        self.table.select_row(index)

    @Slot(list)
    def _on_table_picksEdited(self, picks) -> None:  # noqa: N802
        self.controller.set_picks(picks)

    @Slot(str)
    def _on_table_inputRejected(self, message: str) -> None:  # noqa: N802
        self.statusMessage.emit(message, 10_000)

    @Slot(int)
    def _on_table_rowSelected(self, row: int) -> None:  # noqa: N802
        self.heatmap.set_selected(row)

    @Slot(dict)
    def _on_sliders_weightsChanged(self, weights) -> None:  # noqa: N802
        self.controller.set_weights(weights)

    @Slot(dict)
    def _on_sliders_weightsEditing(self, weights) -> None:  # noqa: N802
        self.controller.preview_weights(weights)

    @Slot(dict)
    def _on_sliders_optionsChanged(self, options) -> None:  # noqa: N802
        self.controller.set_options(options)

    @Slot(int)
    def _on_n_planes_valueChanged(self, value: int) -> None:  # noqa: N802
        self.controller.set_options({"n_planes": int(value)})

    @Slot(float)
    def _on_edge_valueChanged(self, value: float) -> None:  # noqa: N802
        self.controller.set_options({"edge_length": float(value) if value > 0 else None})

    @Slot(int)
    def _on_faces_currentIndexChanged(self, index: int) -> None:  # noqa: N802
        self.controller.set_options({"faces": str(self.faces_box.itemData(index))})

    @Slot(int)
    def _on_sector_box_currentIndexChanged(self, index: int) -> None:  # noqa: N802
        self.controller.set_options({"sector_layout": str(self.sector_box.itemData(index))})

    @Slot(int)
    def _on_pieces_valueChanged(self, value: int) -> None:  # noqa: N802
        self.controller.set_options({"pieces": int(value)})

    @Slot()
    def _on_fit_clicked(self) -> None:
        self.controller.fit_planes_to_edge_length()

    @Slot()
    def _on_auto_clicked(self) -> None:
        self.controller.auto_planes()

    @Slot()
    def _on_clear_planes_clicked(self) -> None:
        self.controller.set_picks([])

    @Slot()
    def _on_run_clicked(self) -> None:
        self.controller.run()

    @Slot()
    def _on_stop_clicked(self) -> None:
        self.controller.stop()

    @Slot(int)
    def _on_viewport_vertexPicked(self, index: int) -> None:  # noqa: N802
        if self.tool == "fix":
            self.controller.toggle_fixed(index)
        elif self.tool == "handle":
            self.controller.toggle_handle(index)

    @Slot(int, object)
    def _on_viewport_handleMoved(self, index: int, position) -> None:  # noqa: N802
        self.controller.drag_handle(index, position)

    @Slot(int, object)
    def _on_viewport_handleReleased(self, index: int, position) -> None:  # noqa: N802
        self.controller.release_handle(index, position)

    @Slot(int, object)
    def _on_viewport_singularityMoved(self, index: int, position) -> None:  # noqa: N802
        self.statusMessage.emit(
            f"Singular vertex at ({position[0]:.4g}, {position[1]:.4g}): release to remesh "
            "around it",
            5_000,
        )

    @Slot(int, object)
    def _on_viewport_singularityReleased(self, index: int, position) -> None:  # noqa: N802
        self.controller.move_singularity(position, index=index)

    @Slot(int)
    def _on_colour_currentIndexChanged(self, index: int) -> None:  # noqa: N802
        self.scene.colour_by = str(self.colour_box.itemData(index))
        self.scene.draw_reference()

    @Slot(int)
    def _on_warnings_currentRowChanged(self, row: int) -> None:  # noqa: N802
        if not 0 <= row < len(self._warning_points):
            return
        point = self._warning_points[row]
        self.statusMessage.emit(
            f"Warning {row + 1} at ({point[0]:.2f}, {point[1]:.2f}, {point[2]:.2f}) — "
            "marked in red in the 3D view",
            10_000,
        )
        self.scene.show_warning_focus(point)
