"""The funicular mode of the main window (issue 5, paper Section 3): P+F and P+PQ+F.

The designer chooses a funicular design — a vault on a rectangle, a shell on its corners or a
prestressed cable net on its corners (Sec. 3.1, Fig. 9), form-found by the force density method
(:mod:`solver.funicular.formfind`), or the surface loaded in the window — picks the supports on it
(clicks, or the *Boundary* / *Corners* buttons), sets the area load with a slider, and runs
P+F remeshing (Section 3.2.3, Fig. 11; with *P+PQ+F* also planar faces, Figs. 12-13) on a
background :class:`~app.worker.Runner`.  A shell keeps its form under the load slider (its
forces scale with the load); a cable net keeps its prestress and is form-found again under
the new load, sagging in proportion to it (:data:`REFERENCE_LOAD`).

The result is shown as coloured edges — compression (w > 0) blue, tension (w < 0) red, the
tube radius growing with |w| · length (the axial force) — with the *Loads* layer (a downward
arrow at every free vertex, its length ∝ p_i) and, in a small second view, the
reciprocal force diagram M̄* (Section 3.2.1) or the Airy stress surface Φ (Eq. 4).  The λ
sliders show the static term (Eq. 11); the energies of every iteration are plotted.

The job (:func:`funicular_job`) is a module-level generator over plain arrays, so it pickles
into the solver's child process; it returns a :class:`FunicularOutcome`.

What the designer made here — the design and its parameters, supports, load, options, the
result with its forces and report — is :meth:`FunicularPanel.mode_state` (the layout is in
:mod:`app.project.mode_states`); the project saves it, and :meth:`FunicularPanel.set_mode_state`
puts it back.  Each completed step emits ``stateChanged(undo text)``.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Any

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

from app.gui.history import StepDebouncer
from app.gui.worker import Failure, Runner
from app.project import mode_states
from app.project.state import mode_state
from app.scene.layers import ENERGY_COLORS, ENERGY_LABELS
from widgets.energy_plot import EnergyPlot
from widgets.weights import WeightSliders

__all__ = [
    "DESIGNS",
    "FunicularJob",
    "FunicularOutcome",
    "FunicularPanel",
    "edge_force_style",
    "design_default_weights",
    "form_find_design",
    "funicular_job",
    "load_arrows",
]

DESIGNS = (
    ("vault", "Vault on a rectangle (form-found)"),
    ("corners", "Shell on corners (form-found)"),
    ("cable", "Cable net (prestressed, tension)"),
    ("surface", "The loaded surface"),
)
# the cable net (Sec. 3.1, Fig. 9): its prestress (the force density of its cables, the boundary
# cables 4 times it) is fixed by the design — the one that sags it by the *rise* under
# REFERENCE_LOAD — and the load slider loads that prestressed net, which is form-found again:
# the sag grows in proportion to the load (z ∝ q / w).  A load of zero is not offered: P+F
# balances vertical loads (E_static, Eq. 11), and with none the forces w = 0 balance trivially.
REFERENCE_LOAD = 1.0
COMPRESSION_COLOUR = "#2166ac"
TENSION_COLOUR = "#d6604d"
LOAD_STEPS = 100  # the load slider: 0.1 ... 10 kN/m² on a log scale
LOAD_RANGE = mode_states.LOAD_RANGE
LAYERS = ("fun_design", "fun_supports", "fun_compression", "fun_tension", "fun_loads")
LOAD_COLOUR = "#2e7d32"


# ------------------------------------------------------------------------------- the job


@dataclass(frozen=True, kw_only=True, eq=False)
class FunicularJob:
    """What a funicular run needs, as plain arrays (it pickles into the child process)."""

    vertices: np.ndarray
    faces: np.ndarray  # triangles of the design surface
    supports: np.ndarray
    area_load: float
    forces: np.ndarray | None = None  # per edge of the design, when known (form-found)
    loads: np.ndarray | None = None  # per vertex, with the forces
    pq: bool = False
    n_planes: int = 8
    iterations: int = 10
    airy_iterations: int = 6
    weights: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class FunicularOutcome:
    """A P+F result for the window: the mesh, its forces, the force diagram and Φ.

    ``forces`` (E,) per ``edges`` (w > 0 compression, Section 3.1); ``airy`` (n, 3) is the
    Airy surface (x, y, Φ) on the mesh's faces; ``reciprocal_vertices`` / ``reciprocal_edges``
    the force diagram M̄* (vertex k = face k); ``history`` the optimiser's energies.
    """

    vertices: np.ndarray
    faces: np.ndarray
    edges: np.ndarray
    forces: np.ndarray
    supports: np.ndarray
    loads: np.ndarray
    airy: np.ndarray
    reciprocal_vertices: np.ndarray
    reciprocal_edges: np.ndarray
    report: dict
    history: tuple[dict, ...]


def funicular_job(job: FunicularJob) -> Generator[Any, None, FunicularOutcome]:
    """Run P+F (or P+PQ+F) remeshing and derive the force diagram and the Airy surface.

    Yields the :class:`~solver.rationalize.Stage` and :class:`~solver.optimize.Progress`
    items of :func:`solver.funicular.iter_pf_remesh` (Section 3.2.3).
    """
    from solver.core.stages import Stage
    from solver.core.surface import TriangleSurface
    from solver.funicular.airy import airy_from_forces
    from solver.funicular.pipeline import iter_pf_remesh
    from solver.funicular.reciprocal import reciprocal_diagram
    from solver.pq.pipeline import PlaneSpec

    design = TriangleSurface(
        np.asarray(job.vertices, np.float64), np.asarray(job.faces, np.int64), name="design"
    )
    supports = np.asarray(job.supports, np.int64)
    # the sliders showed design_default_weights: the terms the designer changed replace the
    # defaults of the route the pipeline takes (it knows the route only once Φ is built)
    shown = design_default_weights(design, supports, pq=bool(job.pq)).as_dict()
    changed = {k: float(v) for k, v in job.weights.items() if k in shown and v != shown[k]}
    res = yield from iter_pf_remesh(
        design,
        job.forces,
        supports,
        area_load=float(job.area_load),
        loads=job.loads,
        planes=PlaneSpec(auto=int(job.n_planes)),
        pq=bool(job.pq),
        iterations=int(job.iterations),
        airy_iterations=int(job.airy_iterations),
        weight_overrides=changed,
    )
    yield Stage("diagrams", "Reciprocal force diagram and Airy stress surface")
    mesh = res.mesh
    airy = airy_from_forces(mesh.vertices, mesh.faces, mesh.edges, res.forces)
    rec = reciprocal_diagram(mesh.vertices, mesh.faces, res.forces, edges=mesh.edges, mode="plan")
    return FunicularOutcome(
        vertices=mesh.vertices.copy(),
        faces=mesh.faces.copy(),
        edges=mesh.edges.copy(),
        forces=np.asarray(res.forces, np.float64).copy(),
        supports=np.asarray(res.supports, np.int64).copy(),
        loads=np.asarray(res.loads, np.float64).copy(),
        airy=np.asarray(airy.surface(mesh.vertices), np.float64),
        reciprocal_vertices=np.asarray(rec.vertices, np.float64),
        reciprocal_edges=np.asarray(rec.edges, np.int64),
        report=dict(res.report),
        history=tuple(dict(h) for h in res.optimized.history),
    )


def design_default_weights(design, supports, *, pq: bool):
    """The λ the P+F pipeline takes by default for this design and supports
    (:func:`solver.funicular.default_weights`): free edges (four corner supports) and a
    supported four-sided boundary get the weights of their boundary-conforming grids."""
    from solver.funicular.pipeline import default_weights
    from solver.funicular.routes import corner_patch_sides, supported_patch_sides

    supports = np.asarray(supports, np.int64)
    free_edges = supports.size == 4 and corner_patch_sides(design, supports) is not None
    supported = not free_edges and supported_patch_sides(design, supports, 0.0) is not None
    return default_weights(pq=pq, conforming=free_edges, supported=supported)


def form_find_design(
    kind: str, *, nx: int, ny: int, lx: float, ly: float, rise: float, area_load: float = 1.0
):
    """A funicular design by the force density method (Section 3, :mod:`solver.funicular.formfind`).

    Returns ``(vertices (n, 3), triangles (t, 3), supports (k,), forces, loads)``: the force
    densities per edge of the triangulated design (``TriangleSurface(vertices,
    triangles).edges``; the diagonals carry none) and the vertex loads it balances (Eq. 3).
    Both scale linearly with the load.
    """
    from solver.core.surface import TriangleSurface
    from solver.funicular.forces import edge_lookup
    from solver.funicular.formfind import cable_net, shell_on_corners, vault_on_rectangle

    if kind == "vault":
        model = vault_on_rectangle(nx, ny, lx, ly, area_load=area_load, rise=rise)
    elif kind == "corners":
        model = shell_on_corners(nx, ny, lx, ly, area_load=area_load, rise=rise)
    elif kind == "cable":
        # the prestress that sags the net by ``rise`` under REFERENCE_LOAD (z ∝ q / w, Eq. 3)
        probe = cable_net(nx, ny, lx, ly, supports="corners", w=-1.0, area_load=REFERENCE_LOAD,
                          support_height=_level_corners)
        prestress = -float(np.abs(probe.mesh.vertices[:, 2]).max()) / rise
        # four corners at one height: the prestress is fixed and the load sags the net (and
        # its free boundary cables, in planes tilted outwards); a saddle's twisted boundary
        # cables have planes that cut through the net, which the boundary-conforming remesh
        # cannot follow
        model = cable_net(nx, ny, lx, ly, supports="corners", w=prestress,
                          area_load=area_load, support_height=_level_corners)
    else:
        raise ValueError(f"unknown design kind {kind!r}")
    mesh = model.mesh
    tri = mesh.triangulated()
    edges = TriangleSurface(mesh.vertices, tri, name=kind).edges
    w = np.zeros(edges.shape[0])
    idx = edge_lookup(edges, mesh.edges[:, 0], mesh.edges[:, 1], mesh.n_vertices)
    w[idx] = model.w
    loads = np.asarray(model.loads, np.float64).copy()
    return mesh.vertices.copy(), tri, np.asarray(model.supports, np.int64), w, loads


def _level_corners(x, y):
    return np.zeros_like(np.asarray(x, np.float64))


def edge_force_style(vertices, edges, forces, *, diagonal: float):
    """Tube data of the force-carrying edges: compression and tension separately.

    Returns ``{"compression": (segments (k, 2, 3), radii (k,)), "tension": ...}`` with the
    radius proportional to |w| · length (the axial force), from 0.15 % to 0.8 % of the
    bounding-box diagonal; edges with w = 0 carry no force and are left out.
    """
    v = np.asarray(vertices, np.float64)
    e = np.asarray(edges, np.int64).reshape(-1, 2)
    w = np.asarray(forces, np.float64).reshape(-1)
    length = np.linalg.norm(v[e[:, 1]] - v[e[:, 0]], axis=1)
    force = np.abs(w) * length
    top = float(force.max()) if force.size and force.max() > 0 else 1.0
    radius = diagonal * (0.0015 + 0.0065 * force / top)
    out = {}
    for name, mask in (("compression", w > 0), ("tension", w < 0)):
        out[name] = (v[e[mask]], radius[mask])
    return out


def load_arrows(vertices, supports, loads, *, diagonal: float) -> np.ndarray:
    """Segments (k, 2, 3) of the loads: one per free vertex, from the vertex upwards (where the
    load is applied from, downward for p > 0), its length ∝ p_i, the largest 8 % of the
    bounding-box diagonal; vertices with p_i = 0 get none."""
    v = np.asarray(vertices, np.float64)
    p = np.asarray(loads, np.float64).reshape(-1)
    free = np.setdiff1d(np.arange(v.shape[0]), np.asarray(supports, np.int64))
    free = free[p[free] != 0]
    top = float(np.abs(p[free]).max()) if free.size else 1.0
    tail = v[free].copy()
    tail[:, 2] += 0.08 * diagonal * p[free] / top
    return np.stack([tail, v[free]], axis=1)


def airy_display(airy) -> np.ndarray:
    """The Airy surface (x, y, Φ) with Φ scaled for the view: its range becomes 40 % of the
    plan's size (Φ is in force units, often thousands of times the plan's metres).  The
    scaling is uniform, so the surface keeps its shape up to one vertical factor."""
    p = np.asarray(airy, np.float64).copy()
    plan = float(np.max(np.ptp(p[:, :2], axis=0))) if p.shape[0] else 0.0
    span = float(np.ptp(p[:, 2])) if p.shape[0] else 0.0
    if plan > 0 and span > 0:
        p[:, 2] = (p[:, 2] - p[:, 2].min()) * (0.4 * plan / span)
    return p


def _tubes(segments: np.ndarray, radii: np.ndarray):
    """One pyvista mesh of tubes, one per segment with its radius (None when empty)."""
    import pyvista as pv

    if segments.shape[0] == 0:
        return None
    pts = segments.reshape(-1, 3)
    n = segments.shape[0]
    cells = np.column_stack([np.full(n, 2), 2 * np.arange(n), 2 * np.arange(n) + 1]).ravel()
    lines = pv.PolyData(pts, lines=cells)
    lines.point_data["radius"] = np.repeat(radii, 2)
    return lines.tube(scalars="radius", absolute=True, n_sides=8, capping=False)


def _arrow_glyphs(segments: np.ndarray):
    """One arrow per segment (tail, head), scaled to its length (pyvista glyphs)."""
    import pyvista as pv

    tails = pv.PolyData(np.ascontiguousarray(segments[:, 0]))
    tails["load"] = segments[:, 1] - segments[:, 0]
    arrow = pv.Arrow(tip_length=0.3, tip_radius=0.09, shaft_radius=0.03)
    return tails.glyph(orient="load", scale="load", factor=1.0, geom=arrow)


def _lines(points: np.ndarray, edges: np.ndarray):
    import pyvista as pv

    e = np.asarray(edges, np.int64).reshape(-1, 2)
    cells = np.column_stack([np.full(e.shape[0], 2), e]).ravel()
    return pv.PolyData(np.asarray(points, np.float64), lines=cells)


def _tri_poly(vertices, faces):
    import pyvista as pv

    f = np.asarray(faces, np.int64)
    cells = np.column_stack([np.full(f.shape[0], f.shape[1]), f]).ravel()
    return pv.PolyData(np.asarray(vertices, np.float64), faces=cells)


# ----------------------------------------------------------------------------- the panel


class FunicularPanel(QWidget):
    """The funicular mode's controls, drawing into the window's 3D ``viewport``.

    Parameters
    ----------
    viewport : widgets.viewport.Viewport
        The main 3D view (layers ``fun_*``; support picking).
    runner : Runner, optional
        The background worker (a process-isolated :class:`Runner` by default).

    Signals
    -------
    solved(dict)
        The report of a finished run.
    failed(str)
        The message of a run that failed.
    stateChanged(str)
        A step of the designer's is complete (its undo text): :meth:`mode_state` changed.
    """

    solved = Signal(dict)
    failed = Signal(str)
    runFailed = Signal(str)  # a run failed (the window shows a dialog; ``failed`` too)
    stateChanged = Signal(str)
    mode_key = "funicular"

    def __init__(
        self,
        viewport,
        *,
        runner: Runner | None = None,
        isolation: str = "process",
        parent: QWidget | None = None,
    ):
        super().__init__(parent)
        self.setObjectName("funicularPanel")
        self.viewport = viewport
        self.runner = runner if runner is not None else Runner(self, isolation=isolation)
        self.surface_vertices: np.ndarray | None = None  # the window's loaded surface
        self.surface_faces: np.ndarray | None = None
        self.design: tuple[np.ndarray, np.ndarray] | None = None
        self.supports = np.zeros(0, np.int64)
        self._found = None  # (forces, loads, load, supports) of a form-found design
        self.outcome: FunicularOutcome | None = None
        self.active = False
        self._run_text = "Run P+F"
        self._steps = StepDebouncer(self)
        self._steps.step.connect(self.stateChanged)
        self._build()
        self.runner.item.connect(self._on_runner_item)
        self.runner.progress.connect(self._on_runner_progress)
        self.runner.done.connect(self._on_runner_done)
        self.runner.error.connect(self._on_runner_error)
        self.runner.stopped.connect(self._on_runner_stopped)
        self.runner.busyChanged.connect(self._on_runner_busyChanged)
        self.viewport.vertexPicked.connect(self._on_viewport_vertexPicked)
        self._set_running(False)
        self._initial_state = self.mode_state()

    # --------------------------------------------------------------------- building

    def _build(self) -> None:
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
        self.load_slider.setValue(self._load_to_slider(1.0))
        self.load_label = QLabel("")
        self.load_slider.setToolTip(
            "The area load p (on the top view), a downward gravity load.  A shell keeps its form "
            "(its forces scale with p); a cable net keeps its prestress and sags in proportion to p"
        )
        self.pq_check = QCheckBox("P+PQ+F: planar faces too")
        self.pq_check.setObjectName("fun_pq")
        self.planes_box = QSpinBox()
        self.planes_box.setRange(*mode_states.FUNICULAR_PLANES)
        self.planes_box.setValue(8)
        self.iter_box = QSpinBox()
        self.iter_box.setRange(*mode_states.FUNICULAR_ITERATIONS)
        self.iter_box.setValue(10)
        self.iter_box.setToolTip(
            "Optimiser iterations per pass; more passes run while the targets are not met and "
            "the passes still gain, up to ten times this in all"
        )
        run = QGroupBox("Run")
        rf = QFormLayout(run)
        lrow = QHBoxLayout()
        lrow.addWidget(self.load_slider, 1)
        lrow.addWidget(self.load_label)
        rf.addRow("Area load", lrow)
        rf.addRow("Vertical planes", self.planes_box)
        rf.addRow("Iterations", self.iter_box)
        rf.addRow(self.pq_check)

        self.sliders = WeightSliders()
        self.sliders.setObjectName("fun_weights")
        for key in ("orth",):
            self.sliders.set_term_visible(key, False)
        self._show_default_weights()
        from app.gui.pp90.panel import hide_solver_options

        hide_solver_options(self.sliders)

        self.run_button = QPushButton("Run P+F")
        self.run_button.setObjectName("fun_run")
        self.stop_button = QPushButton("Stop")
        self.stop_button.setObjectName("fun_stop")
        self.stage_label = QLabel("")
        self.stage_label.setWordWrap(True)
        self.result_label = QLabel("")
        self.result_label.setObjectName("fun_results")
        self.result_label.setWordWrap(True)
        self.result_label.setTextFormat(Qt.TextFormat.RichText)
        self.energy_plot = EnergyPlot(labels=ENERGY_LABELS, colors=ENERGY_COLORS)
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
        side.addWidget(self.result_label)
        side.addLayout(diagram_row)
        self._diagram_box = QVBoxLayout()
        side.addLayout(self._diagram_box, 3)
        side.addWidget(self.energy_plot, 2)

        self.make_button.clicked.connect(self._on_make_clicked)
        self.boundary_button.clicked.connect(self._on_boundary_clicked)
        self.corners_button.clicked.connect(self._on_corners_clicked)
        self.clear_supports_button.clicked.connect(self._on_clear_supports_clicked)
        self.pick_check.toggled.connect(self._on_pick_toggled)
        self.load_slider.valueChanged.connect(self._on_load_valueChanged)
        self.load_slider.sliderReleased.connect(self._on_load_sliderReleased)
        self.pq_check.toggled.connect(self._on_pq_toggled)
        self.design_box.currentIndexChanged.connect(self._on_design_parameter_changed)
        for box in (self.nx_box, self.ny_box, self.lx_box, self.ly_box, self.rise_box):
            box.valueChanged.connect(self._on_design_parameter_changed)
        for box in (self.planes_box, self.iter_box):
            box.valueChanged.connect(self._on_run_option_changed)
        self.sliders.weightsChanged.connect(self._on_sliders_weightsChanged)
        self.run_button.clicked.connect(self._on_run_clicked)
        self.stop_button.clicked.connect(self._on_stop_clicked)
        self.reciprocal_radio.toggled.connect(self._on_diagram_toggled)
        self._show_load()

    def _show_default_weights(self) -> None:
        """The sliders show the λ the pipeline takes for this design and its supports."""
        from solver.core.surface import TriangleSurface
        from solver.funicular.pipeline import default_weights

        pq = self.pq_check.isChecked()
        if self.design is None:
            wts = default_weights(pq=pq)
        else:
            wts = design_default_weights(TriangleSurface(*self.design), self.supports, pq=pq)
        base = wts.as_dict()
        self.sliders.set_weights({k: base.get(k, 0.0) for k in self.sliders.terms()})

    # ------------------------------------------------------------------------- load

    @staticmethod
    def _load_to_slider(load: float) -> int:
        lo, hi = np.log10(LOAD_RANGE)
        return int(round((np.log10(load) - lo) / (hi - lo) * LOAD_STEPS))

    @property
    def area_load(self) -> float:
        lo, hi = np.log10(LOAD_RANGE)
        t = self.load_slider.value() / LOAD_STEPS
        return float(10.0 ** (lo + t * (hi - lo)))

    # ------------------------------------------------------------------------- API

    def set_surface(self, vertices, faces) -> None:
        """The surface loaded in the window (a candidate design)."""
        self.surface_vertices = None if vertices is None else np.asarray(vertices, np.float64)
        self.surface_faces = None if faces is None else np.asarray(faces, np.int64)

    def activate(self) -> None:
        """The mode was chosen: show its layers (a vault by default when there is no design)."""
        first = not self.active and "fun_design" not in self.viewport.layer_names()
        self.active = True
        if self.design is None:
            self._make_design()  # a default design is no step of the designer's
        self._show_design()
        if self.outcome is not None:
            self._show_outcome()
        self.viewport.set_pickable_points(None if self.design is None else self.design[0])
        self.viewport.set_picking_enabled(self.pick_check.isChecked())
        if first:
            self.viewport.view_isometric()
            self.viewport.reset_camera()

    def deactivate(self) -> None:
        """Another mode was chosen: stop a run (the layers stay for when it comes back)."""
        self.active = False
        self.stop()

    def make_design(self) -> bool:
        """Form-find the chosen design (or take the loaded surface); supports by default."""
        if not self._make_design():
            return False
        self._steps.changed("Make the design")
        return True

    def _make_design(self) -> bool:
        from solver.core.surface import TriangleSurface

        kind = self.design_box.currentData()
        if kind == "surface":
            if self.surface_vertices is None:
                self._message("No surface is loaded: open one, or form-find a design")
                return False
            v, f = self.surface_vertices, self.surface_faces
            s = TriangleSurface(v, f, name="loaded")
            self.design = (v, f)
            self._found = None
            self.supports = np.flatnonzero(s.boundary_vertex_mask)
        else:
            v, f, supports, w, loads = form_find_design(
                kind,
                nx=self.nx_box.value(),
                ny=self.ny_box.value(),
                lx=self.lx_box.value(),
                ly=self.ly_box.value(),
                rise=self.rise_box.value(),
                area_load=self.area_load,
            )
            self.design, self.supports = (v, f), supports
            self._found = (w, loads, self.area_load, supports.copy())
        self.outcome = None
        self._show_default_weights()  # free edges have their own (set_weights emits nothing)
        self._clear_result()
        if self.active:
            self._show_design()
            self.viewport.set_pickable_points(self.design[0])
            self.viewport.reset_camera()
        return True

    def set_supports(self, which: str) -> None:
        """``"boundary"``, ``"corners"`` or ``"none"``."""
        from solver.core.surface import TriangleSurface
        from solver.funicular.routes import corner_vertices

        if self.design is None:
            return
        s = TriangleSurface(*self.design, name="design")
        if which == "boundary":
            self.supports = np.flatnonzero(s.boundary_vertex_mask)
        elif which == "corners":
            self.supports = np.asarray(corner_vertices(s), np.int64)
        else:
            self.supports = np.zeros(0, np.int64)
        self._show_default_weights()  # corners (free edges) and boundaries have their own λ
        self._supports_changed()
        self._steps.changed(
            {"boundary": "Supports on the boundary", "corners": "Supports on the corners"}.get(
                which, "Clear the supports"
            )
        )

    def toggle_support(self, index: int) -> None:
        if self.design is None or not 0 <= index < self.design[0].shape[0]:
            return
        was = index in self.supports
        if was:
            self.supports = self.supports[self.supports != index]
        else:
            self.supports = np.union1d(self.supports, [index]).astype(np.int64)
        self._supports_changed()
        self._steps.changed(f"{'Free' if was else 'Support'} vertex {index}")

    def run(self) -> bool:
        """Start P+F (P+PQ+F with the check box) on the worker."""
        if self.design is None:
            self._message("Make a design first")
            return False
        if self.supports.size < 2:
            self._message("Pick at least two supports (or press Boundary / Corners)")
            return False
        weights = {k: v for k, v in self.sliders.weights().items()}
        forces = loads = None
        if self._found is not None and np.array_equal(self._found[3], self.supports):
            # the form-found forces balance the load they were found with: scale them (Eq. 3)
            w, p, load, _ = self._found
            forces, loads = w * (self.area_load / load), p * (self.area_load / load)
        job = FunicularJob(
            vertices=self.design[0],
            faces=self.design[1],
            supports=self.supports,
            area_load=self.area_load,
            forces=forces,
            loads=loads,
            pq=self.pq_check.isChecked(),
            n_planes=self.planes_box.value(),
            iterations=self.iter_box.value(),
            weights=weights,
        )
        self.energy_plot.clear()
        self.result_label.setText("")
        self._run_text = "Run P+PQ+F" if job.pq else "Run P+F"
        self.runner.start("funicular", _Job(job))
        self._set_running(True)
        return True

    def stop(self) -> None:
        if self.runner.is_busy():
            self.runner.cancel()

    def on_vertex_picked(self, index: int) -> None:
        if self.pick_check.isChecked():
            self.toggle_support(index)

    def shutdown(self) -> None:
        self.runner.shutdown()
        if self.diagram_view is not None:
            self.diagram_view.shutdown()

    # ------------------------------------------------------------ the saved state

    def export_result(self):
        """``(QuadMesh, forces document)`` of the last P+F result for File › Export, or None."""
        from app.io.results import forces_document
        from solver.core.mesh import QuadMesh

        out = self.outcome
        if out is None:
            return None
        mesh = QuadMesh(out.vertices, out.faces)
        return mesh, forces_document(out.edges, out.forces, out.supports, out.loads)

    def mode_state(self) -> dict:
        """What the designer made here, as plain data and float64 / int64 arrays (copies).

        The layout is :mod:`app.project.mode_states`' (funicular); :meth:`set_mode_state` puts it
        back.  The 3D tools (support picking, which diagram is shown) are not part of it.
        """
        design = None
        if self.design is not None:
            design = {"vertices": self.design[0], "faces": self.design[1]}
        found = None
        if self._found is not None:
            w, loads, load, supports = self._found
            found = {"forces": w, "loads": loads, "area_load": float(load), "supports": supports}
        out = self.outcome
        outcome = None
        if out is not None:
            outcome = {
                "vertices": out.vertices,
                "faces": out.faces,
                "edges": out.edges,
                "forces": out.forces,
                "supports": out.supports,
                "loads": out.loads,
                "airy": out.airy,
                "reciprocal_vertices": out.reciprocal_vertices,
                "reciprocal_edges": out.reciprocal_edges,
                "report": dict(out.report),
                "history": [dict(h) for h in out.history],
            }
        return mode_state(
            {
                "design_kind": str(self.design_box.currentData()),
                "nx": self.nx_box.value(),
                "ny": self.ny_box.value(),
                "lx": self.lx_box.value(),
                "ly": self.ly_box.value(),
                "rise": self.rise_box.value(),
                "area_load": self.area_load,
                "n_planes": self.planes_box.value(),
                "iterations": self.iter_box.value(),
                "pq": self.pq_check.isChecked(),
                "weights": self.sliders.weights(),
                "design": design,
                "supports": np.asarray(self.supports, np.int64),
                "found": found,
                "outcome": outcome,
            },
            "modes.funicular",
        )

    def set_mode_state(self, state: dict | None) -> None:
        """Put the panel back as :meth:`mode_state` described it (None: as it started).

        The widgets are set with their signals blocked, a run in progress is dropped, the
        3D view is redrawn when the mode is shown, nothing is solved and no step is sent.
        """
        initial = state is None
        state = mode_state(self._initial_state if initial else state, "modes.funicular")
        with self._steps.suspended():
            self.runner.invalidate()
            widgets = (
                self.design_box,
                self.nx_box,
                self.ny_box,
                self.lx_box,
                self.ly_box,
                self.rise_box,
                self.load_slider,
                self.planes_box,
                self.iter_box,
                self.pq_check,
            )
            blocked = [w.blockSignals(True) for w in widgets]
            try:
                self.design_box.setCurrentIndex(
                    max(self.design_box.findData(state["design_kind"]), 0)
                )
                for box, key in (
                    (self.nx_box, "nx"),
                    (self.ny_box, "ny"),
                    (self.lx_box, "lx"),
                    (self.ly_box, "ly"),
                    (self.rise_box, "rise"),
                    (self.planes_box, "n_planes"),
                    (self.iter_box, "iterations"),
                ):
                    box.setValue(state[key])
                self.load_slider.setValue(self._load_to_slider(float(state["area_load"])))
                self.pq_check.setChecked(bool(state["pq"]))
            finally:
                for w, b in zip(widgets, blocked, strict=True):
                    w.blockSignals(b)
            self.run_button.setText("Run P+PQ+F" if self.pq_check.isChecked() else "Run P+F")
            self._show_load()
            terms = set(self.sliders.terms())
            self.sliders.set_weights({k: v for k, v in state["weights"].items() if k in terms})
            design = state["design"]
            self.design = None if design is None else (design["vertices"], design["faces"])
            self.supports = state["supports"]
            found = state["found"]
            self._found = (
                None
                if found is None
                else (found["forces"], found["loads"], found["area_load"], found["supports"])
            )
            out = state["outcome"]
            self.outcome = (
                None
                if out is None
                else FunicularOutcome(
                    **{k: out[k] for k in _OUTCOME_ARRAYS},
                    report=dict(out["report"]),
                    history=tuple(dict(h) for h in out["history"]),
                )
            )
            self.stage_label.setText("")
            self.supports_label.setText(f"{self.supports.size} supports")
            self.energy_plot.clear()
            self._clear_result()
            if self.outcome is not None:
                for h in self.outcome.history:
                    self.energy_plot.add_iteration(h)
                self._show_report(self.outcome.report)
            elif self.diagram_view is not None:
                for name in ("reciprocal", "airy"):
                    if name in self.diagram_view.layer_names():
                        self.diagram_view.remove_layer(name)
            if self.active:
                if self.design is None and initial:
                    self._make_design()
                if self.design is not None:
                    self._show_design()
                    self.viewport.set_pickable_points(self.design[0])
                else:
                    for name in LAYERS:
                        if name in self.viewport.layer_names():
                            self.viewport.remove_layer(name)
                    self.viewport.set_pickable_points(None)
                if self.outcome is not None:
                    self._show_outcome()

    def flush_step(self) -> None:
        """Send a step still waiting for its burst of edits to end (before a save)."""
        self._steps.flush()

    # --------------------------------------------------------------------- showing

    def _message(self, text: str) -> None:
        self.stage_label.setText(text)

    def _supports_changed(self) -> None:
        self.supports_label.setText(f"{self.supports.size} supports")
        if self.active:
            self._show_supports()

    def _show_design(self) -> None:
        if self.design is None:
            return
        v, f = self.design
        self.viewport.add_layer(
            "fun_design",
            _tri_poly(v, f),
            label="Funicular design",
            color="#e8e2d4",
            opacity=0.35 if self.outcome is not None else 1.0,
            show_edges=True,
            edge_color="#8a8a8a",
            pickable=True,
        )
        self._show_supports()

    def _show_supports(self) -> None:
        import pyvista as pv

        if self.design is None:
            return
        self.supports_label.setText(f"{self.supports.size} supports")
        if self.supports.size == 0:
            if "fun_supports" in self.viewport.layer_names():
                self.viewport.remove_layer("fun_supports")
            return
        self.viewport.add_layer(
            "fun_supports",
            pv.PolyData(self.design[0][self.supports]),
            label="Supports",
            color="#1b1b1b",
            point_size=13.0,
            render_points_as_spheres=True,
            pickable=False,
        )

    def _clear_result(self) -> None:
        for name in ("fun_compression", "fun_tension", "fun_loads"):
            if name in self.viewport.layer_names():
                self.viewport.remove_layer(name)
        self.result_label.setText("")

    def _show_outcome(self) -> None:
        out = self.outcome
        if out is None:
            return
        diag = float(np.linalg.norm(np.ptp(out.vertices, axis=0)))
        tubes = edge_force_style(out.vertices, out.edges, out.forces, diagonal=diag)
        for name, colour, label in (
            ("compression", COMPRESSION_COLOUR, "Compression edges"),
            ("tension", TENSION_COLOUR, "Tension edges"),
        ):
            data = _tubes(*tubes[name])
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
                _arrow_glyphs(arrows),
                label="Loads",
                tooltip="The vertical load p_i at every free vertex (length ∝ p_i)",
                color=LOAD_COLOUR,
                pickable=False,
            )
        elif "fun_loads" in self.viewport.layer_names():
            self.viewport.remove_layer("fun_loads")
        self._show_design()
        self._show_diagram()

    def _ensure_diagram_view(self):
        if self.diagram_view is None:
            from widgets.viewport import Viewport

            self.diagram_view = Viewport(show_layer_panel=False)
            self.diagram_view.setObjectName("fun_diagram_view")
            self.diagram_view.setMinimumHeight(200)
            self._diagram_box.addWidget(self.diagram_view)
        return self.diagram_view

    def _show_diagram(self) -> None:
        out = self.outcome
        if out is None:
            return
        view = self._ensure_diagram_view()
        rec = _lines(out.reciprocal_vertices, out.reciprocal_edges)
        view.add_layer(
            "reciprocal",
            rec,
            label="Force diagram",
            color="#2b2b2b",
            line_width=2.0,
            visible=self.reciprocal_radio.isChecked(),
        )
        airy = _tri_poly(airy_display(out.airy), out.faces)
        airy.point_data["Φ"] = out.airy[:, 2]
        view.add_layer(
            "airy",
            airy,
            label="Airy surface",
            scalars="Φ",
            cmap="viridis",
            show_edges=True,
            edge_color="#404040",
            show_scalar_bar=False,
            visible=self.airy_radio.isChecked(),
        )
        if self.reciprocal_radio.isChecked():
            view.view_top()
        else:
            view.view_isometric()
        view.reset_camera()

    def _show_report(self, report: dict) -> None:
        def ok(flag: bool) -> str:
            return "✔" if flag else "✘"

        eq = report.get("equilibrium_max_over_mean_load", float("nan"))
        dp = report.get("delta_P_max", float("nan"))
        lines = [
            f"<b>{report.get('V', 0)}</b> vertices, <b>{report.get('F', 0)}</b> faces, "
            f"{report.get('supports', 0)} supports, {report.get('iterations', 0)} iterations",
            f"{ok(eq < 1e-3)} equilibrium max {eq:.1e} of the mean load",
            f"{ok(dp < 1e-3)} δ_P max {dp:.1e}",
        ]
        if report.get("pq"):
            df = report.get("delta_f_max", float("nan"))
            lines.append(f"{ok(df < 1e-3)} δ_f max {df:.1e}")
        dist = report.get("distance_mean_over_diagonal", float("nan"))
        lines.append(f"{ok(dist < 0.01)} mean distance {100 * dist:.2f} % of the diagonal")
        lines.append(
            f"<span style='color:{COMPRESSION_COLOUR}'>{report.get('compression_edges', 0)} "
            f"compression</span> / <span style='color:{TENSION_COLOUR}'>"
            f"{report.get('tension_edges', 0)} tension</span> edges"
        )
        self.result_label.setText("<br>".join(lines))

    def _set_running(self, running: bool) -> None:
        self.run_button.setEnabled(not running)
        self.stop_button.setEnabled(running)
        self.make_button.setEnabled(not running)

    # ------------------------------------------------------------------------ slots

    @Slot()
    def _on_make_clicked(self) -> None:
        self.make_design()

    @Slot()
    def _on_boundary_clicked(self) -> None:
        self.set_supports("boundary")

    @Slot()
    def _on_corners_clicked(self) -> None:
        self.set_supports("corners")

    @Slot()
    def _on_clear_supports_clicked(self) -> None:
        self.set_supports("none")

    @Slot(bool)
    def _on_pick_toggled(self, on: bool) -> None:
        if self.active:
            self.viewport.set_picking_enabled(on)

    def _show_load(self) -> None:
        self.load_label.setText(f"{self.area_load:.2f} kN/m²")

    def _reload_prestressed_net(self) -> None:
        """A cable net keeps its prestress: under a new load it is form-found again (it sags
        in proportion to the load), where a shell's forces scale with the load instead."""
        if (
            self.design_box.currentData() == "cable"
            and self._found is not None
            and bool((self._found[0] <= 0).all())  # the design is a tension net
            and not np.isclose(self._found[2], self.area_load)
        ):
            self._make_design()

    @Slot(int)
    def _on_load_valueChanged(self, value: int) -> None:  # noqa: N802
        self._show_load()
        if not self.load_slider.isSliderDown():  # keys, clicks, wheel: a burst of steps
            self._reload_prestressed_net()
            self._steps.changed("Set the area load", debounce=True)

    @Slot()
    def _on_load_sliderReleased(self) -> None:  # noqa: N802
        self._reload_prestressed_net()
        self._steps.changed("Set the area load")

    @Slot(bool)
    def _on_pq_toggled(self, on: bool) -> None:
        self.run_button.setText("Run P+PQ+F" if on else "Run P+F")
        self._show_default_weights()
        self._steps.changed("P+PQ+F on" if on else "P+PQ+F off")

    def _on_design_parameter_changed(self, *args) -> None:
        self._steps.changed("Change the design parameters", debounce=True)

    def _on_run_option_changed(self, *args) -> None:
        self._steps.changed("Change the run options", debounce=True)

    @Slot(dict)
    def _on_sliders_weightsChanged(self, weights) -> None:  # noqa: N802
        self._steps.changed("Change weights")

    @Slot()
    def _on_run_clicked(self) -> None:
        self.run()

    @Slot()
    def _on_stop_clicked(self) -> None:
        self.stop()

    @Slot(bool)
    def _on_diagram_toggled(self, on: bool) -> None:
        if self.outcome is not None:
            self._show_diagram()

    @Slot(int)
    def _on_viewport_vertexPicked(self, index: int) -> None:  # noqa: N802
        self.on_vertex_picked(index)

    @Slot(str, object)
    def _on_runner_item(self, kind: str, item) -> None:
        message = getattr(item, "message", None)
        if message:
            self.stage_label.setText(str(message))

    @Slot(str, object)
    def _on_runner_progress(self, kind: str, progress) -> None:
        energies = getattr(progress, "energies", None)
        if energies:
            self.energy_plot.add_iteration(dict(energies))

    @Slot(str, object)
    def _on_runner_done(self, kind: str, result) -> None:
        if not isinstance(result, FunicularOutcome):
            return
        self.outcome = result
        self.stage_label.setText("")
        self.energy_plot.clear()
        for h in result.history:
            self.energy_plot.add_iteration(h)
        self._show_report(result.report)
        if self.active:
            self._show_outcome()
        self._steps.changed(self._run_text)
        self.solved.emit(dict(result.report))

    @Slot(str, object)
    def _on_runner_error(self, kind: str, failure: Failure) -> None:
        message = f"{type(failure.error).__name__}: {failure.error}"
        from solver.core.errors import InputError, SolverError

        if isinstance(failure.error, (InputError, SolverError)):
            message = str(failure.error)
        self.stage_label.setText("Failed: " + message)
        self.failed.emit(message)
        self.runFailed.emit(message)

    @Slot(str)
    def _on_runner_stopped(self, kind: str) -> None:
        self.stage_label.setText("Stopped")

    @Slot(bool)
    def _on_runner_busyChanged(self, busy: bool) -> None:  # noqa: N802
        self._set_running(busy)


_OUTCOME_ARRAYS = (
    "vertices",
    "faces",
    "edges",
    "forces",
    "supports",
    "loads",
    "airy",
    "reciprocal_vertices",
    "reciprocal_edges",
)


class _Job:
    """A picklable zero-argument job (functools.partial of a module function)."""

    def __init__(self, job: FunicularJob):
        self.job = job

    def __call__(self):
        return funicular_job(self.job)
