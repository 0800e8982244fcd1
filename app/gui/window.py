"""The planarlines main window (issue 4): plane picker, 3D view, solver panel, warnings.

The window is the :class:`~app.gui.pq.controller.View` of a :class:`~app.gui.pq.controller.Controller`:
it shows what the controller hands it and forwards the designer's edits; all state lives in
the controller's :class:`~app.project.state.ProjectState`.  Dock widgets (rearrangeable):

* **Planes** — the (d, θ) quality heatmap with the plane picker and the table of picks
  (Sec. 2.2.1, Fig. 7(c)), the number of planes in the interpolated family;
* **Solver** — the mode, the λ weights of Eq. (16) on logarithmic sliders, iterations,
  damping, plane orientation, edge length, Run and Stop, progress and the result's figures;
* **Energies** — the energy of every term per iteration, live (Sec. 5.2);
* **Warnings** — envelope, near-asymptotic and missing planes, with where they are.

The 3D view in the middle shows the layers of :mod:`app.scene_gui`; in *Fix* mode a click
fixes or frees a vertex (pink), in *Handle* mode it adds or removes a handle (yellow) that can
be dragged while the solver follows (Figs. 19-20).

The *Mode* box also offers the funicular mode (:mod:`app.gui.funicular.panel`, Section 3) and the
PP+90° mode (:mod:`app.gui.pp90.panel`, Section 4).  Each brings its own 3D view (the central
widget is a stack of views), a panel docked on the left and a dock of its result and
energies on the right, and runs on a worker of its own; the P+PQ docks and tools are hidden
while it is chosen and come back with P+PQ.  What the designer makes in a panel is part of
the project: each step the panel reports (``stateChanged``) goes to the controller as an
undoable step (:meth:`~app.gui.pq.controller.Controller.record_mode_state`), and the controller
hands the states back on undo, redo and open (:meth:`MainWindow.show_mode_states`); a panel
not made yet gets its state when it is.  The mode chosen is a step too, and is saved.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from pathlib import Path

import numpy as np
from PySide6.QtCore import QSettings, QSize, Qt, QTimer, Signal, Slot
from PySide6.QtGui import QAction, QActionGroup, QCloseEvent, QKeySequence
from PySide6.QtWidgets import (
    QApplication,
    QComboBox,
    QDockWidget,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QFrame,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QMainWindow,
    QMenu,
    QMessageBox,
    QProgressBar,
    QPushButton,
    QRadioButton,
    QScrollArea,
    QSpinBox,
    QSplitter,
    QStackedWidget,
    QStyle,
    QToolBar,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from app.gui.pq.controller import MODES, Controller, View, default_config_path
from app.project.autosave import find_recovery
from app.project.files import PROJECT_SUFFIX
from app.project.state import Camera, same_mode_states
from app.scene import layers as scene_gui
from app.scene import render as scene_render
from app.scene.layers import ENERGY_COLORS, ENERGY_LABELS
from widgets.energy_plot import EnergyPlot
from widgets.heatmap import QualityHeatmap
from widgets.tables import PlaneTable
from widgets.viewport import Viewport
from widgets.weights import WeightSliders

__all__ = ["MainWindow", "settings"]

log = logging.getLogger(__name__)

OTHER_KEYS = ("funicular", "pp90")
OTHER_MODES = (
    ("funicular", "P+F: funicular shells (forces, Airy surface)"),
    ("pp90", "PP+90°: orthogonal planar lines (Wunderlich)"),
)
SURFACE_FILTER = "Surfaces (*.obj *.ply *.stl *.off *.vtk *.vtp)"
PROJECT_FILTER = f"planarlines projects (*{PROJECT_SUFFIX})"
MAX_RECENT = 8
LIVE_RENDER_MS = 250  # live solver updates redraw the 3D view at most this often
# (on a software OpenGL the 3D views render in an economy profile: widgets.viewport)
COLOUR_MODES = (
    ("gaussian", "Gaussian curvature K"),
    ("alpha", "Conjugate angle α"),
    ("plain", "Plain"),
)


def settings() -> QSettings:
    """planarlines' settings: an ini file under ``$PLANARLINES_CONFIG_DIR`` (never the registry)."""
    path = default_config_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    return QSettings(str(path), QSettings.Format.IniFormat)


def _icon(widget: QWidget, name: str):
    return widget.style().standardIcon(getattr(QStyle.StandardPixmap, name))


ENERGY_FLOOR = 1e-10  # energies below are drawn here: "zero" to plotting precision


def _shown(energies) -> dict[str, float]:
    return {k: max(float(v), ENERGY_FLOOR) for k, v in energies.items() if np.isfinite(v)}


def _fmt(value: float) -> str:
    return f"{value:.1e}".replace("e-0", "e−").replace("e+0", "e").replace("-", "−")


class MainWindow(QMainWindow, View):
    """The main window.

    Parameters
    ----------
    screenshot_mode : bool
        No dialogs (errors are reported through :attr:`errorShown` only), no saved geometry,
        no autosave: for ``planarlines gui --screenshot``.
    autosave_ms : int
        Autosave interval; 0 switches autosave off.

    Signals
    -------
    errorShown(str, str)
        ``(title, message)`` of every error the window reports.
    """

    errorShown = Signal(str, str)

    def __init__(
        self,
        *,
        screenshot_mode: bool = False,
        autosave_ms: int = 60_000,
        parent: QWidget | None = None,
    ):
        super().__init__(parent)
        self.screenshot_mode = bool(screenshot_mode)
        self.last_message: tuple[str, str] | None = None
        self._message_box: QMessageBox | None = None
        self._reference: tuple | None = None
        self._warning_points = np.zeros((0, 3))
        self._busy_stage = ""
        self._closing = False
        self._polyline_index = np.zeros(0, np.int64)
        self._mesh_faces: np.ndarray | None = None
        self._handles_shown: dict = {}
        self._warmed = False
        self._restored = False
        self._last_render = 0.0
        self._running = False
        self._render_timer = QTimer(self)
        self._render_timer.setSingleShot(True)
        self._render_timer.timeout.connect(self._on_render_timer_timeout)
        self.setObjectName("planarlinesMainWindow")
        self.setWindowTitle("planarlines")
        self.setDockOptions(
            QMainWindow.DockOption.AllowTabbedDocks | QMainWindow.DockOption.AnimatedDocks
        )
        self.setCorner(Qt.Corner.BottomLeftCorner, Qt.DockWidgetArea.LeftDockWidgetArea)
        self.setCorner(Qt.Corner.BottomRightCorner, Qt.DockWidgetArea.RightDockWidgetArea)

        # the layer check boxes live in a toolbar menu: the 3D view keeps the whole width
        self.viewport = Viewport(show_layer_panel=False)
        self.viewport.setObjectName("viewport")
        # the funicular and PP+90° modes draw into views of their own, made when first chosen
        self.views = QStackedWidget()
        self.views.setObjectName("views")
        self.views.addWidget(self.viewport)
        self.setCentralWidget(self.views)
        self.mode_panels: dict = {}  # key -> (panel, dock, viewport) of the other modes
        self._side_docks: dict = {}  # key -> the dock of a mode's result and energies
        self._pq_docks_shown: list[bool] | None = None  # while another mode is chosen
        self._solver_height: tuple[int, int] | None = None  # P+PQ's dock heights, meanwhile
        # the state each panel shows (None: as it started), as given to it or reported by it
        self._mode_states: dict[str, dict | None] = {}
        self._pending_modes: dict[str, dict | None] = {}  # for panels not made yet
        self._build_planes_dock()
        self._build_solver_dock()
        self._build_energy_dock()
        self._build_warnings_dock()
        self._build_status_bar()

        self.controller = Controller(
            self, autosave_ms=0 if screenshot_mode else autosave_ms, parent=self
        )
        self._build_actions()
        self._build_menus()
        self._build_toolbar()
        self._connect()
        self.resize(1600, 1000)
        if not self.screenshot_mode:
            self._restore_settings()
        self.set_running(False)

    # ------------------------------------------------------------------- building

    def _dock(self, title: str, name: str, widget: QWidget, area) -> QDockWidget:
        dock = QDockWidget(title, self)
        dock.setObjectName(name)
        dock.setWidget(widget)
        dock.setFeatures(
            QDockWidget.DockWidgetFeature.DockWidgetMovable
            | QDockWidget.DockWidgetFeature.DockWidgetFloatable
            | QDockWidget.DockWidgetFeature.DockWidgetClosable
        )
        self.addDockWidget(area, dock)
        return dock

    def _build_planes_dock(self) -> None:
        self.heatmap = QualityHeatmap()
        self.heatmap.setObjectName("heatmap")
        self.heatmap.setToolTip(
            "Quality f(U) of vertical planes (d, θ): bright where planes give well-shaped planar "
            "quads, dark near asymptotic directions, hatched where a plane misses the surface.\n"
            "Click to add a plane, drag to move it, right-click or Delete to remove it."
        )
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
        box.setMinimumWidth(340)
        self.planes_dock = self._dock(
            "Planes — quality map f(U)", "planesDock", box, Qt.DockWidgetArea.LeftDockWidgetArea
        )

    def _build_solver_dock(self) -> None:
        self.mode_box = QComboBox()
        self.mode_box.setObjectName("mode")
        for key, mode in MODES.items():
            self.mode_box.addItem(mode.label, key)
        for key, label in OTHER_MODES:
            if key not in MODES:
                self.mode_box.addItem(label, key)
        self.mode_box.setToolTip("The design mode: which constraints the mesh must meet")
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
        self.run_button = QPushButton("Run")
        self.run_button.setObjectName("run")
        self.stop_button = QPushButton("Stop")
        self.stop_button.setObjectName("stop")
        self.progress = QProgressBar()
        self.progress.setObjectName("progress")
        self.progress.setTextVisible(True)
        self.progress.setFormat("")
        self.stage_label = QLabel("")
        self.stage_label.setObjectName("stage")
        self.stage_label.setWordWrap(True)
        self.result_label = QLabel("")
        self.result_label.setObjectName("results")
        self.result_label.setTextFormat(Qt.TextFormat.RichText)
        self.result_label.setWordWrap(True)
        self.result_label.setAlignment(Qt.AlignmentFlag.AlignTop | Qt.AlignmentFlag.AlignLeft)
        self.result_label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)

        mode_form = QFormLayout()
        self._mode_form = mode_form
        mode_form.addRow("Mode", self.mode_box)
        mode_form.addRow("Edge length", self.edge_box)
        buttons = QHBoxLayout()
        buttons.addWidget(self.run_button, 2)
        buttons.addWidget(self.stop_button, 1)
        box = QWidget()
        layout = QVBoxLayout(box)
        layout.setContentsMargins(6, 4, 6, 6)
        layout.addLayout(mode_form)
        layout.addLayout(buttons)  # Run and Stop first: they must never scroll out of sight
        layout.addWidget(self.progress)
        layout.addWidget(self.stage_label)
        layout.addWidget(self.sliders)
        layout.addStretch(1)
        scroll = QScrollArea()
        scroll.setWidget(box)
        scroll.setWidgetResizable(True)
        scroll.setFrameShape(QFrame.Shape.NoFrame)
        # narrow windows scroll the panel sideways rather than squeezing the 3D view
        scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAsNeeded)
        scroll.setMinimumWidth(300)
        self._solver_natural_width = (
            box.minimumSizeHint().width() + scroll.verticalScrollBar().sizeHint().width() + 8
        )
        self.solver_dock = self._dock(
            "Solver", "solverDock", scroll, Qt.DockWidgetArea.RightDockWidgetArea
        )

    def _build_energy_dock(self) -> None:
        self.energy_plot = EnergyPlot(labels=ENERGY_LABELS, colors=ENERGY_COLORS)
        self.energy_plot.setObjectName("energyPlot")
        self.energy_plot.setMinimumHeight(200)
        box = QWidget()
        layout = QVBoxLayout(box)
        layout.setContentsMargins(8, 4, 6, 6)
        layout.addWidget(self.result_label)
        layout.addWidget(self.energy_plot, 1)
        self.energy_dock = self._dock(
            "Result and energies", "energyDock", box, Qt.DockWidgetArea.RightDockWidgetArea
        )
        self.splitDockWidget(self.solver_dock, self.energy_dock, Qt.Orientation.Vertical)

    def _build_warnings_dock(self) -> None:
        self.warnings_list = QListWidget()
        self.warnings_list.setObjectName("warnings")
        self.warnings_list.setWordWrap(True)
        self.warnings_list.setAlternatingRowColors(True)
        self.warnings_list.setToolTip("Problems of the plane family; select one to mark its place")
        self.warnings_list.setMinimumHeight(90)
        self.warnings_dock = self._dock(
            "Warnings", "warningsDock", self.warnings_list, Qt.DockWidgetArea.LeftDockWidgetArea
        )
        self.splitDockWidget(self.planes_dock, self.warnings_dock, Qt.Orientation.Vertical)
        self.resizeDocks(
            [self.planes_dock, self.warnings_dock], [760, 150], Qt.Orientation.Vertical
        )

    def _build_status_bar(self) -> None:
        self.mode_label = QLabel("Orbit")
        self.mode_label.setToolTip("The 3D tool: Orbit, Fix vertices or Handles")
        self.statusBar().addPermanentWidget(self.mode_label)
        self.statusBar().showMessage("Open a surface, a project or an example to begin")

    def _action(
        self,
        text: str,
        slot,
        *,
        shortcut=None,
        tip: str = "",
        icon: str | None = None,
        checkable: bool = False,
    ) -> QAction:
        action = QAction(text, self)
        if shortcut is not None:
            action.setShortcut(QKeySequence(shortcut))
        if icon:
            action.setIcon(_icon(self, icon))
        action.setCheckable(checkable)
        tip_text = tip or text.replace("&", "").rstrip("…")
        if shortcut is not None:
            tip_text += f"  ({action.shortcut().toString(QKeySequence.SequenceFormat.NativeText)})"
        action.setToolTip(tip_text)
        action.setStatusTip(tip or text.replace("&", ""))
        action.triggered.connect(slot)
        return action

    def _build_actions(self) -> None:
        a = self._action
        self.new_action = a(
            "&New",
            self._on_new_triggered,
            shortcut=QKeySequence.StandardKey.New,
            icon="SP_FileIcon",
            tip="A new, empty project",
        )
        self.open_action = a(
            "&Open…",
            self._on_open_triggered,
            shortcut=QKeySequence.StandardKey.Open,
            icon="SP_DialogOpenButton",
            tip="Open a project or a surface (OBJ, PLY, STL, OFF, VTK)",
        )
        self.open_surface_action = a(
            "Open &Surface…",
            self._on_open_surface_triggered,
            shortcut="Ctrl+Shift+O",
            tip="Start a project on a reference surface",
        )
        self.save_action = a(
            "&Save",
            self._on_save_triggered,
            shortcut=QKeySequence.StandardKey.Save,
            icon="SP_DialogSaveButton",
            tip="Save the project",
        )
        self.save_as_action = a(
            "Save &As…",
            self._on_save_as_triggered,
            shortcut=QKeySequence.StandardKey.SaveAs,
            tip="Save the project under a new name",
        )
        self.export_png_action = a(
            "Screenshot (PNG)…",
            self._on_export_png_triggered,
            shortcut="Ctrl+Shift+P",
            tip="Save a picture of the window",
        )
        self.export_view_action = a(
            "3D View (PNG)…",
            self._on_export_view_triggered,
            tip="Save a picture of the 3D view only",
        )
        self.export_obj_action = a(
            "Mesh (OBJ)…",
            self._on_export_obj_triggered,
            shortcut="Ctrl+Shift+E",
            tip="Export the quad mesh as OBJ",
        )
        self.export_json_action = a(
            "Polylines (JSON)…",
            self._on_export_json_triggered,
            tip="Export the planar polylines with their planes",
        )
        self.export_forces_action = a(
            "Forces (JSON)…",
            self._on_export_forces_triggered,
            tip="Export the funicular result's force densities, supports and loads",
        )
        self.export_forces_action.setVisible(False)  # the funicular mode's
        self.quit_action = a("&Quit", self.close, shortcut=QKeySequence.StandardKey.Quit)

        self.undo_action = a(
            "&Undo",
            self._on_undo_triggered,
            shortcut=QKeySequence.StandardKey.Undo,
            icon="SP_ArrowBack",
            tip="Undo the last step",
        )
        self.redo_action = a(
            "&Redo",
            self._on_redo_triggered,
            shortcut=QKeySequence.StandardKey.Redo,
            icon="SP_ArrowForward",
            tip="Redo",
        )
        self.clear_constraints_action = a(
            "Clear Fixed Vertices and Handles", self.controller.clear_constraints
        )

        self.run_action = a(
            "&Run",
            self._on_run_triggered,
            shortcut="F5",
            icon="SP_MediaPlay",
            tip="Remesh if the planes changed, then optimise",
        )
        self.remesh_action = a(
            "Re&mesh and Run",
            self._on_remesh_triggered,
            shortcut="Shift+F5",
            icon="SP_BrowserReload",
            tip="Remesh from the planes (drops fixed vertices and handles) and optimise",
        )
        self.stop_action = a(
            "&Stop",
            self._on_stop_triggered,
            shortcut="Esc",
            icon="SP_MediaStop",
            tip="Stop after the iteration in progress",
        )
        self.auto_action = a(
            "&Automatic Planes",
            self._on_auto_triggered,
            shortcut="Ctrl+Shift+A",
            tip="Choose the planes automatically and run",
        )

        self.tool_group = QActionGroup(self)
        self.orbit_action = a(
            "Orbit",
            self._on_tool_triggered,
            shortcut="O",
            checkable=True,
            tip="Rotate, pan and zoom the 3D view",
        )
        self.fix_action = a(
            "Fix Vertices",
            self._on_tool_triggered,
            shortcut="F",
            checkable=True,
            tip="Click a vertex to fix it (pink) or free it",
        )
        self.handle_action = a(
            "Handles",
            self._on_tool_triggered,
            shortcut="H",
            checkable=True,
            tip="Click a vertex to add or remove a handle (yellow); drag a "
            "handle and the mesh follows",
        )
        for action in (self.orbit_action, self.fix_action, self.handle_action):
            self.tool_group.addAction(action)
        self.orbit_action.setChecked(True)

        self.view_top_action = a("Top", self._on_view_top_triggered, shortcut="Ctrl+1")
        self.view_front_action = a("Front", self._on_view_front_triggered, shortcut="Ctrl+2")
        self.view_iso_action = a("Isometric", self._on_view_iso_triggered, shortcut="Ctrl+3")
        self.view_fit_action = a("Fit All", self._on_view_fit_triggered, shortcut="Ctrl+0")
        self.shortcuts_action = a(
            "Keyboard Shortcuts",
            self._on_shortcuts_triggered,
            shortcut=QKeySequence.StandardKey.HelpContents,
        )
        self.about_action = a("About planarlines", self._on_about_triggered)
        self.controller.undo_stack.canUndoChanged.connect(self.undo_action.setEnabled)
        self.controller.undo_stack.canRedoChanged.connect(self.redo_action.setEnabled)
        self.controller.undo_stack.undoTextChanged.connect(self._on_stack_undoTextChanged)
        self.controller.undo_stack.redoTextChanged.connect(self._on_stack_redoTextChanged)
        self.undo_action.setEnabled(False)
        self.redo_action.setEnabled(False)

    def _build_menus(self) -> None:
        from resources import EXAMPLES

        bar = self.menuBar()
        file_menu = bar.addMenu("&File")
        file_menu.addActions([self.new_action, self.open_action, self.open_surface_action])
        self.examples_menu = file_menu.addMenu("Open &Example")
        self.examples_menu.setToolTipsVisible(True)
        for name, description in EXAMPLES.items():
            action = QAction(name, self)
            action.setToolTip(description)
            action.setStatusTip(description)
            action.setData(name)
            action.triggered.connect(self._on_example_triggered)
            self.examples_menu.addAction(action)
        self.recent_menu = file_menu.addMenu("Open &Recent")
        file_menu.addSeparator()
        file_menu.addActions([self.save_action, self.save_as_action])
        export_menu = file_menu.addMenu("&Export")
        export_menu.addActions(
            [
                self.export_png_action,
                self.export_view_action,
                self.export_obj_action,
                self.export_json_action,
                self.export_forces_action,
            ]
        )
        file_menu.addSeparator()
        file_menu.addAction(self.quit_action)

        edit_menu = bar.addMenu("&Edit")
        edit_menu.addActions([self.undo_action, self.redo_action])
        edit_menu.addSeparator()
        edit_menu.addActions([self.orbit_action, self.fix_action, self.handle_action])
        edit_menu.addAction(self.clear_constraints_action)

        solver_menu = bar.addMenu("&Solver")
        solver_menu.addActions(
            [self.run_action, self.remesh_action, self.stop_action, self.auto_action]
        )

        view_menu = bar.addMenu("&View")
        view_menu.addActions(
            [
                self.view_top_action,
                self.view_front_action,
                self.view_iso_action,
                self.view_fit_action,
            ]
        )
        view_menu.addSeparator()
        for dock in (self.planes_dock, self.solver_dock, self.energy_dock, self.warnings_dock):
            view_menu.addAction(dock.toggleViewAction())

        help_menu = bar.addMenu("&Help")
        help_menu.addActions([self.shortcuts_action, self.about_action])
        self._rebuild_recent_menu()

    def _build_toolbar(self) -> None:
        bar = QToolBar("Main")
        bar.setObjectName("mainToolbar")
        bar.setMovable(False)
        bar.setIconSize(QSize(20, 20))
        bar.setToolButtonStyle(Qt.ToolButtonStyle.ToolButtonTextBesideIcon)
        bar.addActions([self.open_action, self.save_action])
        bar.addSeparator()
        bar.addActions([self.undo_action, self.redo_action])
        bar.addSeparator()
        bar.addActions([self.run_action, self.stop_action])
        bar.addSeparator()
        self._tool_label_action = bar.addWidget(QLabel(" Tool: "))
        bar.addActions([self.orbit_action, self.fix_action, self.handle_action])
        bar.addSeparator()
        self.layers_button = QToolButton()
        self.layers_button.setObjectName("layersButton")
        self.layers_button.setText("Layers")
        self.layers_button.setToolTip("Show or hide the layers of the 3D view")
        self.layers_button.setPopupMode(QToolButton.ToolButtonPopupMode.InstantPopup)
        self.layers_button.setToolButtonStyle(Qt.ToolButtonStyle.ToolButtonTextBesideIcon)
        self.layers_menu = QMenu(self.layers_button)
        self.layers_menu.setToolTipsVisible(True)
        self.layers_menu.aboutToShow.connect(self._on_layers_menu_aboutToShow)
        self.layers_button.setMenu(self.layers_menu)
        bar.addWidget(self.layers_button)
        bar.addActions(
            [
                self.view_top_action,
                self.view_front_action,
                self.view_iso_action,
                self.view_fit_action,
            ]
        )
        bar.addSeparator()
        bar.addWidget(QLabel(" Colour surface by: "))
        self.colour_box = QComboBox()
        self.colour_box.setObjectName("colourBy")
        for key, label in COLOUR_MODES:
            self.colour_box.addItem(label, key)
        self.colour_box.setToolTip("What the reference surface's colours show")
        bar.addWidget(self.colour_box)
        self.addToolBar(bar)
        self.toolbar = bar

    def _connect(self) -> None:
        c = self.controller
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
        self.fit_button.clicked.connect(self._on_fit_clicked)
        self.auto_button.clicked.connect(self._on_auto_triggered)
        self.clear_planes_button.clicked.connect(self._on_clear_planes_clicked)
        self.run_button.clicked.connect(self._on_run_triggered)
        self.stop_button.clicked.connect(self._on_stop_triggered)
        self.run_button.setToolTip(self.run_action.toolTip())
        self.stop_button.setToolTip(self.stop_action.toolTip())
        self.run_button.setIcon(self.run_action.icon())
        self.stop_button.setIcon(self.stop_action.icon())
        self.colour_box.currentIndexChanged.connect(self._on_colour_currentIndexChanged)
        self.warnings_list.currentRowChanged.connect(self._on_warnings_currentRowChanged)
        self.viewport.vertexPicked.connect(self._on_viewport_vertexPicked)
        self.viewport.handleMoved.connect(self._on_viewport_handleMoved)
        self.viewport.handleReleased.connect(self._on_viewport_handleReleased)
        self.viewport.layerToggled.connect(self._on_viewport_layerToggled)
        c.projectChanged.connect(self._on_controller_projectChanged)
        self.mode_box.currentIndexChanged.connect(self._on_mode_currentIndexChanged)

    # ------------------------------------------------------------------ settings

    def _restore_settings(self) -> None:
        s = settings()
        geometry = s.value("window/geometry")
        if geometry is not None:
            self.restoreGeometry(geometry)
        state = s.value("window/state")
        if state is not None:
            self._restored = bool(self.restoreState(state))

    def _save_settings(self) -> None:
        s = settings()
        s.setValue("window/geometry", self.saveGeometry())
        s.setValue("window/state", self.saveState())
        s.sync()

    def recent_files(self) -> list[str]:
        value = settings().value("recent/files", [])
        if isinstance(value, str):
            value = [value]
        return [str(v) for v in (value or []) if v]

    def add_recent(self, path: str) -> None:
        path = os.path.abspath(path)
        files = [path] + [p for p in self.recent_files() if p != path]
        s = settings()
        s.setValue("recent/files", files[:MAX_RECENT])
        s.sync()
        self._rebuild_recent_menu()

    def _rebuild_recent_menu(self) -> None:
        self.recent_menu.clear()
        files = self.recent_files()
        for path in files:
            action = QAction(Path(path).name, self)
            action.setToolTip(path)
            action.setStatusTip(path)
            action.setData(path)
            action.triggered.connect(self._on_recent_triggered)
            self.recent_menu.addAction(action)
        self.recent_menu.setEnabled(bool(files))

    # ------------------------------------------------------------ opening things

    def open_path(self, path) -> bool:
        """Open a project (``.plproj``) or a surface file; remember it in the recent files."""
        path = str(path)
        if path.lower().endswith(PROJECT_SUFFIX):
            ok = self.controller.open_project(path)
        else:
            ok = self.controller.open_surface(path)
        if ok:
            self.add_recent(path)
        return ok

    def offer_recovery(self) -> bool:
        """After a crash: offer the newest autosave; True when one was recovered."""
        found = find_recovery()
        if not found:
            return False
        rec = found[0]
        where = f" (of {rec.original})" if rec.original else ""
        if not self.ask(
            "Recover unsaved work?",
            f"planarlines did not close cleanly. An autosave of “{rec.name}”{where} from "
            f"{rec.saved_at.astimezone():%Y-%m-%d %H:%M} was found. Recover it?",
        ):
            return False
        return self.controller.recover(rec)

    def _maybe_save(self) -> bool:
        """Before the project is replaced: ask to save unsaved changes; False to cancel."""
        self.flush_mode_steps()
        if not self.controller.dirty or self.screenshot_mode:
            return True
        box = QMessageBox(
            QMessageBox.Icon.Question,
            "Unsaved changes",
            f"Save the changes to “{self.controller.state.name}”?",
            QMessageBox.StandardButton.Save
            | QMessageBox.StandardButton.Discard
            | QMessageBox.StandardButton.Cancel,
            self,
        )
        answer = box.exec()
        if answer == QMessageBox.StandardButton.Cancel:
            return False
        if answer == QMessageBox.StandardButton.Save:
            return self._on_save_triggered()
        return True

    # --------------------------------------------------------------------- View

    def show_project(self, name: str, path: str | None, dirty: bool) -> None:
        self.setWindowTitle(f"{name}[*] — planarlines")
        self.setWindowModified(bool(dirty))
        self.setWindowFilePath(path or "")

    def show_reference(self, vertices, faces, *, gaussian=None, alpha=None) -> None:
        self._reference = (vertices, faces, gaussian, alpha)
        self._draw_reference()
        if "funicular" in self.mode_panels:
            self.mode_panels["funicular"][0].set_surface(vertices, faces)

    def _draw_reference(self) -> None:
        if self._reference is None:
            return
        vertices, faces, gaussian, alpha = self._reference
        colour_by = self.colour_box.currentData()
        layer = scene_gui.reference_layer(
            vertices, faces, colour_by=colour_by, gaussian=gaussian, alpha=alpha
        )
        first = "reference" not in self.viewport.layer_names()
        self._show_layers([layer])
        if first:
            self.viewport.view_isometric()
            self.viewport.reset_camera()

    def clear_reference(self) -> None:
        self._reference = None
        self._show_layers([], remove=("reference", "field", "asymptotic"))

    def show_quality_map(self, d, theta, values) -> None:
        self.heatmap.set_map(d, theta, values)

    def show_asymptotic(self, first, second) -> None:
        layer = scene_gui.asymptotic_layer(first, second)
        self._show_layers([layer], remove=() if layer is not None else ("asymptotic",))

    def clear_analysis(self) -> None:
        self.heatmap.clear_map()
        self._show_layers([], remove=("asymptotic",))

    def show_picks(self, picks) -> None:
        self.heatmap.set_picks(picks)
        self.table.set_picks(picks)

    def show_family(self, normals, offsets, *, d=None, theta=None, live: bool = False) -> None:
        self.heatmap.set_family(d, theta)
        if self._reference is None:
            return
        vertices, faces = self._reference[:2]
        layers = [
            scene_gui.planes_layer(normals, offsets, vertices),
            scene_gui.sections_layer(vertices, faces, normals, offsets),
        ]
        remove = ("sections",) if layers[1] is None else ()
        if live:
            scene_render.apply_layers(self.viewport, layers, remove=remove, render=False)
            self._request_render()
        else:
            self._show_layers(layers, remove=remove)

    def clear_family(self) -> None:
        self.heatmap.set_family(None)
        self._show_layers([], remove=("planes", "sections", "field"))

    def show_field(self, centres, t1, t2, *, length: float) -> None:
        layer = scene_gui.field_layer(centres, t1, t2, length=length)
        if layer is not None and "field" not in self.viewport.layer_names():
            layer.style["visible"] = False  # glyphs on request: they crowd the view
        self._show_layers([layer])

    def show_warnings(self, warnings: list[dict]) -> None:
        self.warnings_list.clear()
        icons = {
            "envelope": "SP_MessageBoxCritical",
            "asymptotic": "SP_MessageBoxWarning",
            "miss": "SP_MessageBoxInformation",
        }
        for w in warnings:
            item = QListWidgetItem(
                _icon(self, icons.get(w["kind"], "SP_MessageBoxWarning")), w["message"]
            )
            item.setToolTip(w["message"])
            self.warnings_list.addItem(item)
        self._warning_points = np.array([w["location"] for w in warnings], dtype=np.float64)
        self._warning_points = self._warning_points.reshape(-1, 3)
        count = len(warnings)
        self.warnings_dock.setWindowTitle(f"Warnings ({count})" if count else "Warnings")
        if count == 0:
            item = QListWidgetItem(
                "No warnings: the planes meet the surface, keep away from "
                "asymptotic directions and their envelope does not touch it."
            )
            item.setFlags(Qt.ItemFlag.NoItemFlags)
            self.warnings_list.addItem(item)
        layer = scene_gui.warnings_layer(self._warning_points)
        remove = ("warning_focus",) + (() if layer else ("warnings",))
        self._show_layers([layer], remove=remove)

    def show_mesh(self, vertices, faces, delta_f, polylines, plane_of, *, live: bool = False):
        same = self._mesh_faces is not None and np.array_equal(self._mesh_faces, faces)
        if same and self._update_mesh_in_place(vertices, faces, delta_f, render_now=not live):
            return
        self._mesh_faces = np.array(faces, dtype=np.int64, copy=True)
        layers = [
            scene_gui.quad_mesh_layer(vertices, faces, delta_f),
            scene_gui.polylines_layer(vertices, polylines, plane_of=plane_of),
        ]
        kept = [np.asarray(p, dtype=np.int64) for p in polylines if len(p) >= 2]
        self._polyline_index = np.concatenate(kept) if kept else np.zeros(0, np.int64)
        first = "quad_mesh" not in self.viewport.layer_names()
        with scene_render.deferred_render(self.viewport.plotter):
            scene_render.apply_layers(
                self.viewport, layers, remove=("polylines",) if layers[1] is None else ()
            )
            if first:
                # the quad mesh answers the question now: the planes' sheets step back
                for name in ("planes", "field"):
                    if name in self.viewport.layer_names():
                        self.viewport.set_layer_visible(name, False)
        self._render_soon()  # after this turn of the event loop (see above)

    def _update_mesh_in_place(self, vertices, faces, delta_f, *, render_now: bool) -> bool:
        """Move the points of the shown mesh and polylines (a live solver iteration).

        Rebuilding the layers costs several renders; moving points costs one, and at most
        :data:`LIVE_RENDER_MS` apart, so the window stays responsive while the solver runs.
        """
        import pyvista as pv

        actors = self.viewport.plotter.actors
        if "quad_mesh" not in actors:
            return False
        mesh = pv.wrap(actors["quad_mesh"].GetMapper().GetInput())
        if mesh.n_points != len(vertices) or mesh.n_cells != len(faces):
            return False
        mesh.points = np.asarray(vertices, dtype=np.float64)
        values = mesh.cell_data["log10 delta_f"]
        values[:] = np.log10(np.maximum(np.asarray(delta_f, dtype=np.float64), 1e-300))
        mesh.cell_data.active_scalars_name = "log10 delta_f"
        mesh.Modified()
        if "polylines" in actors and self._polyline_index.size:
            lines = pv.wrap(actors["polylines"].GetMapper().GetInput())
            if lines.n_points == self._polyline_index.size:
                lines.points = np.asarray(vertices, dtype=np.float64)[self._polyline_index]
                lines.Modified()
        if render_now:
            # the next turn of the event loop: a live render may just have run, and two
            # renders back to back would hold the window twice as long
            self._render_timer.start(0)
        else:
            self._request_render()
        return True

    def _show_layers(self, layers, *, remove=()) -> None:
        """Add, replace or remove layers of the 3D view; it renders once, after this turn of
        the event loop (an edit updates several layers: each render of a large scene costs
        tens of milliseconds on a software OpenGL, so they merge into one)."""
        scene_render.apply_layers(self.viewport, layers, remove=remove, render=False)
        self._render_soon()

    def _render_soon(self) -> None:
        """Render after this turn of the event loop (requests in the same turn merge)."""
        if not self._render_timer.isActive() or self._render_timer.remainingTime() > 0:
            self._render_timer.start(0)

    def _request_render(self) -> None:
        """Render soon, at most every LIVE_RENDER_MS (renders of the live updates merge)."""
        if not self._render_timer.isActive():
            wait = LIVE_RENDER_MS - (time.monotonic() - self._last_render) * 1000.0
            self._render_timer.start(max(0, int(wait)))

    @Slot()
    def _on_render_timer_timeout(self) -> None:  # noqa: N802
        if self._closing:
            return
        self._last_render = time.monotonic()
        self.viewport.render()

    def clear_mesh(self) -> None:
        self._mesh_faces = None
        self._show_layers([], remove=("quad_mesh", "polylines", "fixed"))
        self.show_handles({})

    def show_fixed(self, points) -> None:
        layer = scene_gui.fixed_layer(points)
        self._show_layers([layer], remove=() if layer else ("fixed",))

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

    def show_mode(self, key: str, terms) -> None:
        for term in self.sliders.terms():
            self.sliders.set_term_visible(term, term in terms)
        index = self.mode_box.findData(key)
        if index >= 0 and self.current_mode() not in OTHER_KEYS:
            # (a funicular / PP+90° panel stays chosen: the controller's mode is P+PQ's)
            blocked = self.mode_box.blockSignals(True)
            self.mode_box.setCurrentIndex(index)
            self.mode_box.blockSignals(blocked)

    def show_mode_states(self, modes) -> None:
        for key in OTHER_KEYS:
            state = modes.get(key)
            if key not in self.mode_panels:
                self._pending_modes[key] = state
                continue
            if same_mode_states(state, self._mode_states.get(key)):
                continue  # the panel shows it already (undo of a step of another mode)
            self.mode_panels[key][0].set_mode_state(state)
            self._mode_states[key] = state

    def show_design_mode(self, key: str) -> None:
        index = self.mode_box.findData(key)
        if index < 0 or index == self.mode_box.currentIndex():
            return
        blocked = self.mode_box.blockSignals(True)
        self.mode_box.setCurrentIndex(index)
        self.mode_box.blockSignals(blocked)
        self.statusBar().clearMessage()
        self._apply_mode(key)

    def flush_mode_steps(self) -> None:
        """Record the panels' steps still waiting for a burst of edits to end."""
        for panel, _dock, _view in self.mode_panels.values():
            panel.flush_step()

    def show_stage(self, message: str) -> None:
        self._busy_stage = message
        self.stage_label.setText(message)
        if self.current_mode() not in OTHER_KEYS:  # the other modes speak for themselves
            self.statusBar().showMessage(message)
        if not message.startswith("Optimising"):
            self.progress.setRange(0, 0)  # busy
        else:
            self.progress.setRange(0, max(self.sliders.options()["iterations"], 1))
            self.progress.setValue(0)
            self.progress.setFormat("iteration %v of %m")

    def show_progress(self, iteration: int, iterations: int, energies) -> None:
        # (a range or format set again re-lays the solver dock out: 10 ms per iteration)
        top = max(int(iterations), 1)
        if self.progress.minimum() != 0 or self.progress.maximum() != top:
            self.progress.setRange(0, top)
        if self.progress.format() != "iteration %v of %m":
            self.progress.setFormat("iteration %v of %m")
        self.progress.setValue(min(int(iteration), int(iterations)))
        self.energy_plot.add_iteration(_shown(energies), iteration=iteration)

    def clear_progress(self) -> None:
        self.energy_plot.clear()
        self.progress.setRange(0, 1)
        self.progress.setValue(0)
        self.progress.setFormat("")

    def show_history(self, history) -> None:
        self.energy_plot.clear()
        for k, energies in enumerate(history):
            self.energy_plot.add_iteration(_shown(energies), iteration=k)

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

        df, dp = report["delta_f_max"], report["delta_P_max"]
        dist = 100 * report["distance_mean_over_diagonal"]
        dist_max = 100 * report["distance_max_over_diagonal"]
        status = {
            "converged": "converged",
            "max_iterations": "all iterations done",
            "cancelled": "stopped",
        }.get(report.get("status", ""), report.get("status", ""))
        rows = [
            (
                "Mesh",
                f"{report['V']:,} vertices, {report['F']:,} quads, {report['planes']} planar lines",
            ),
            (
                "Face planarity δ_f",
                f"max {_fmt(df)}, mean {_fmt(report['delta_f_mean'])} {mark(df < 1e-3)}",
            ),
            ("Line planarity δ_P", f"max {_fmt(dp)} {mark(dp < 1e-3)}"),
            (
                "Distance to reference",
                f"mean {dist:.3f} %, max {dist_max:.2f} % of the diagonal {mark(dist < 0.5)}",
            ),
            ("Solver", f"{status}, {report['iterations']} iterations, {report['seconds']:.1f} s"),
        ]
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

    def set_running(self, running: bool) -> None:
        if running != self._running:
            self._running = running
            self._set_live_quality(running)
        self.run_action.setEnabled(not running)
        self.remesh_action.setEnabled(not running)
        self.run_button.setEnabled(not running)
        self.stop_action.setEnabled(running)
        self.stop_button.setEnabled(running)
        if not running:
            if self.progress.maximum() == 0:
                self.progress.setRange(0, 1)
                self.progress.setValue(0)
                self.progress.setFormat("")
            self.stage_label.setText("")

    def _set_live_quality(self, live: bool) -> None:
        """While the solver runs, the 3D view renders without FXAA (on a software OpenGL).

        Every live update renders on the GUI thread; when the run ends the smoothed view
        comes back with one more render.
        """
        if self.viewport.plotter is None:
            return
        self.viewport.set_live(live)
        if not live and self.viewport.economy():
            self._request_render()

    def show_status(self, message: str) -> None:
        self.statusBar().showMessage(message, 15_000)

    def show_error(self, title: str, message: str) -> None:
        self.last_message = (title, message)
        self.errorShown.emit(title, message)
        self.statusBar().showMessage(f"{title}: {message}", 20_000)
        if self.screenshot_mode:
            return
        if self._message_box is not None:
            self._message_box.close()
        # window-modal but not blocking: no nested event loop inside the controller's slots
        box = QMessageBox(
            QMessageBox.Icon.Warning, title, message, QMessageBox.StandardButton.Ok, self
        )
        box.setObjectName("errorBox")
        box.setWindowModality(Qt.WindowModality.WindowModal)
        box.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
        box.finished.connect(self._on_message_finished)
        self._message_box = box
        box.open()

    def ask(self, title: str, message: str) -> bool:
        if self.screenshot_mode:
            return False
        answer = QMessageBox.question(self, title, message)
        return answer == QMessageBox.StandardButton.Yes

    def camera(self) -> Camera | None:
        try:
            position, focal, up = self.viewport.camera()
            return Camera(position, focal, up)
        except (ValueError, RuntimeError):
            return None

    def set_camera(self, camera: Camera | None) -> None:
        if camera is None:
            return
        self.viewport.set_camera(camera.position, camera.focal_point, camera.view_up)

    # -------------------------------------------------------------------- slots

    @Slot(int)
    def _on_message_finished(self, result: int) -> None:
        self._message_box = None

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
        self.statusBar().showMessage(message, 10_000)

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

    @Slot()
    def _on_fit_clicked(self) -> None:
        self.controller.fit_planes_to_edge_length()

    @Slot()
    def _on_clear_planes_clicked(self) -> None:
        self.controller.set_picks([])

    @Slot()
    def _on_run_triggered(self) -> None:
        self.controller.run()

    @Slot()
    def _on_remesh_triggered(self) -> None:
        self.controller.remesh()

    @Slot()
    def _on_stop_triggered(self) -> None:
        self.controller.stop()

    @Slot()
    def _on_auto_triggered(self) -> None:
        self.controller.auto_planes()

    @Slot()
    def _on_undo_triggered(self) -> None:
        self.controller.undo()

    @Slot()
    def _on_redo_triggered(self) -> None:
        self.controller.redo()

    @Slot(str)
    def _on_stack_undoTextChanged(self, text: str) -> None:  # noqa: N802
        self.undo_action.setText(f"&Undo {text}" if text else "&Undo")
        self.undo_action.setIconText("Undo")
        self.undo_action.setToolTip(f"Undo {text}" if text else "Undo")

    @Slot(str)
    def _on_stack_redoTextChanged(self, text: str) -> None:  # noqa: N802
        self.redo_action.setText(f"&Redo {text}" if text else "&Redo")
        self.redo_action.setIconText("Redo")
        self.redo_action.setToolTip(f"Redo {text}" if text else "Redo")

    @Slot()
    def _on_tool_triggered(self) -> None:
        tool = self.current_tool()
        self.viewport.set_picking_enabled(tool != "orbit")
        self.mode_label.setText(
            {"orbit": "Orbit", "fix": "Fix vertices", "handle": "Handles"}[tool]
        )
        hints = {
            "orbit": "Orbit: drag to rotate, right-drag or wheel to zoom, middle-drag to pan",
            "fix": "Fix vertices: click a vertex of the quad mesh to fix it (pink) or free it",
            "handle": "Handles: click a vertex to add or remove a handle; drag the yellow sphere "
            "and the mesh follows",
        }
        self.statusBar().showMessage(hints[tool], 15_000)

    def current_tool(self) -> str:
        if self.fix_action.isChecked():
            return "fix"
        if self.handle_action.isChecked():
            return "handle"
        return "orbit"

    @Slot(int)
    def _on_viewport_vertexPicked(self, index: int) -> None:  # noqa: N802
        tool = self.current_tool()
        if tool == "fix":
            self.controller.toggle_fixed(index)
        elif tool == "handle":
            self.controller.toggle_handle(index)

    @Slot(int, object)
    def _on_viewport_handleMoved(self, index: int, position) -> None:  # noqa: N802
        self.controller.drag_handle(index, position)

    @Slot(int, object)
    def _on_viewport_handleReleased(self, index: int, position) -> None:  # noqa: N802
        self.controller.release_handle(index, position)

    @Slot(str, bool)
    def _on_viewport_layerToggled(self, name: str, on: bool) -> None:  # noqa: N802
        titles = {
            "quad_mesh": scene_gui.DELTA_F_TITLE,
            "reference": (scene_gui.CURVATURE_TITLE, scene_gui.ALPHA_TITLE),
        }.get(name, ())
        titles = (titles,) if isinstance(titles, str) else titles
        bars = self.viewport.plotter.scalar_bars
        for title in titles:
            if title in bars.keys():
                bars[title].SetVisibility(bool(on))
        self.viewport.render()

    @Slot()
    def _on_layers_menu_aboutToShow(self) -> None:  # noqa: N802
        """List the layers there are now, checked as they are shown."""
        self.layers_menu.clear()
        order = list(scene_gui.LAYER_ORDER)
        names = sorted(
            self.viewport.layer_names(), key=lambda n: order.index(n) if n in order else 99
        )
        for name in names:
            check = self.viewport.layer_check(name)
            action = QAction(check.text(), self.layers_menu)
            action.setCheckable(True)
            action.setChecked(check.isChecked())
            action.setToolTip(check.toolTip())
            action.setData(name)
            action.toggled.connect(self._on_layer_action_toggled)
            self.layers_menu.addAction(action)
        if not names:
            empty = self.layers_menu.addAction("Nothing to show yet")
            empty.setEnabled(False)

    @Slot(bool)
    def _on_layer_action_toggled(self, on: bool) -> None:  # noqa: N802
        name = self.sender().data()
        if name in self.viewport.layer_names():
            self.viewport.layer_check(name).setChecked(on)  # the viewport toggles and tells us

    def set_layer_shown(self, name: str, on: bool) -> None:
        """Show or hide a layer as its menu entry would (for tests and scripts)."""
        self.viewport.layer_check(name).setChecked(on)

    @Slot(int)
    def _on_colour_currentIndexChanged(self, index: int) -> None:  # noqa: N802
        self._draw_reference()

    @Slot(int)
    def _on_warnings_currentRowChanged(self, row: int) -> None:  # noqa: N802
        if not 0 <= row < len(self._warning_points):
            return
        point = self._warning_points[row]
        self.statusBar().showMessage(
            f"Warning {row + 1} at ({point[0]:.2f}, {point[1]:.2f}, {point[2]:.2f}) — "
            "marked in red in the 3D view",
            10_000,
        )
        focus = scene_gui.warnings_layer(point[None])
        if focus is not None:
            focus.name = "warning_focus"
            focus.style.update(point_size=24.0, color="#ffb000")
            scene_render.apply_layers(self.viewport, [focus])
            self.viewport.set_layer_visible("warning_focus", True)

    @Slot(str)
    def _on_controller_projectChanged(self, path: str) -> None:  # noqa: N802
        if path:
            self.add_recent(path)

    @Slot()
    def _on_example_triggered(self) -> None:
        name = self.sender().data()
        if self._maybe_save():
            self.controller.open_example(name)

    @Slot()
    def _on_recent_triggered(self) -> None:
        path = self.sender().data()
        if self._maybe_save():
            self.open_path(path)

    @Slot()
    def _on_new_triggered(self) -> None:
        if self._maybe_save():
            self.controller.new_project()

    @Slot()
    def _on_open_triggered(self) -> None:
        if not self._maybe_save():
            return
        path, _ = QFileDialog.getOpenFileName(
            self,
            "Open a project or a surface",
            "",
            f"{PROJECT_FILTER};;{SURFACE_FILTER};;All files (*)",
        )
        if path:
            self.open_path(path)

    @Slot()
    def _on_open_surface_triggered(self) -> None:
        if not self._maybe_save():
            return
        path, _ = QFileDialog.getOpenFileName(
            self, "Open a reference surface", "", f"{SURFACE_FILTER};;All files (*)"
        )
        if path:
            self.open_path(path)

    @Slot()
    def _on_save_triggered(self) -> bool:
        self.flush_mode_steps()
        if self.controller.path is None:
            return self._on_save_as_triggered()
        return self.controller.save()

    @Slot()
    def _on_save_as_triggered(self) -> bool:
        self.flush_mode_steps()
        start = str(
            self.controller.path or Path.home() / f"{self.controller.state.name}{PROJECT_SUFFIX}"
        )
        path, _ = QFileDialog.getSaveFileName(self, "Save the project", start, PROJECT_FILTER)
        if not path:
            return False
        if not path.endswith(PROJECT_SUFFIX):
            path += PROJECT_SUFFIX
        return self.controller.save(path)

    def _ask_save_path(self, title: str, suffix: str, filt: str) -> str | None:
        start = str(Path.home() / f"{self.controller.state.name}{suffix}")
        path, _ = QFileDialog.getSaveFileName(self, title, start, filt)
        if not path:
            return None
        return path if path.lower().endswith(suffix) else path + suffix

    @Slot()
    def _on_export_png_triggered(self) -> None:
        path = self._ask_save_path("Save a screenshot", ".png", "PNG images (*.png)")
        if path:
            self.save_screenshot(path)

    @Slot()
    def _on_export_view_triggered(self) -> None:
        path = self._ask_save_path("Save the 3D view", ".png", "PNG images (*.png)")
        if path:
            view = self.current_view()
            view.render()
            view.plotter.screenshot(path)
            self.show_status(f"Saved {path}")

    @Slot()
    def _on_export_obj_triggered(self) -> None:
        path = self._ask_save_path("Export the quad mesh", ".obj", "Wavefront OBJ (*.obj)")
        if path:
            if self.current_mode() in OTHER_KEYS:
                self.export_mode_result(path, "mesh")
            else:
                self.controller.export_mesh(path)

    @Slot()
    def _on_export_json_triggered(self) -> None:
        path = self._ask_save_path("Export the planar polylines", ".json", "JSON (*.json)")
        if path:
            if self.current_mode() in OTHER_KEYS:
                self.export_mode_result(path, "polylines")
            else:
                self.controller.export_polylines(path)

    @Slot()
    def _on_export_forces_triggered(self) -> None:
        path = self._ask_save_path("Export the forces", ".json", "JSON (*.json)")
        if path:
            self.export_mode_result(path, "forces")

    def export_mode_result(self, path, what: str) -> bool:
        """File › Export in the funicular / PP+90° mode: its mesh (OBJ), its polylines with
        their best-fit planes and δ_P (JSON) or, funicular, its forces (forces.json format)."""
        from app.io.results import fitted_polylines_document, write_json, write_quad_obj
        from solver import __version__

        key = self.current_mode()
        result = self.mode_panel(key).export_result() if key in OTHER_KEYS else None
        if result is None or (what == "forces" and result[1] is None):
            hint = "press Run P+F" if key == "funicular" else "choose a design first"
            self.show_error("Nothing to export", f"There is no result in this mode yet: {hint}.")
            return False
        mesh, forces = result
        try:
            if what == "mesh":
                header = f"planarlines {__version__} {self.controller.state.name} ({key})"
                write_quad_obj(path, mesh.vertices, mesh.faces, header=header)
            elif what == "polylines":
                write_json(path, fitted_polylines_document(mesh), compact=True)
            else:
                write_json(path, forces, compact=True)
        except OSError as exc:
            self.show_error(f"Cannot export the {what}", f"{path}: {exc.strerror or exc}")
            return False
        self.show_status(f"Exported the {what} to {path}")
        return True

    @Slot()
    def _on_shortcuts_triggered(self) -> None:
        actions = [
            self.open_action,
            self.save_action,
            self.save_as_action,
            self.undo_action,
            self.redo_action,
            self.run_action,
            self.remesh_action,
            self.stop_action,
            self.auto_action,
            self.orbit_action,
            self.fix_action,
            self.handle_action,
            self.view_top_action,
            self.view_front_action,
            self.view_iso_action,
            self.view_fit_action,
            self.export_png_action,
            self.export_obj_action,
        ]
        rows = "".join(
            f"<tr><td><b>{a.shortcut().toString(QKeySequence.SequenceFormat.NativeText)}</b>"
            f"</td><td>{a.text().replace('&', '')}</td></tr>"
            for a in actions
            if not a.shortcut().isEmpty()
        )
        rows += (
            "<tr><td><b>Delete</b></td><td>Remove the selected plane (map or table)</td></tr>"
            "<tr><td><b>Arrows</b></td><td>Nudge the selected plane (Shift: ×10)</td></tr>"
        )
        QMessageBox.information(self, "Keyboard shortcuts", f"<table>{rows}</table>")

    @Slot()
    def _on_about_triggered(self) -> None:
        from solver import __version__

        QMessageBox.about(
            self,
            "About planarlines",
            f"<b>planarlines {__version__}</b><p>Quad meshes with planar parameter "
            "lines for gridshells, roofs and facades, after “Architectural "
            "structures from quad meshes with planar parameter lines”.</p>",
        )

    # ----------------------------------------------------------------- helpers

    # ------------------------------------------------------------------ the modes

    def current_mode(self) -> str:
        return str(self.mode_box.currentData())

    def set_mode(self, key: str) -> None:
        """Switch the design mode: P+PQ (the controller), funicular or PP+90° (their panels)."""
        index = self.mode_box.findData(key)
        if index < 0:
            raise ValueError(f"unknown mode {key!r}")
        if index != self.mode_box.currentIndex():
            self.mode_box.setCurrentIndex(index)  # -> _on_mode_currentIndexChanged
        else:
            self._apply_mode(key)

    def mode_panel(self, key: str):
        """The panel of a funicular / PP+90° mode (made on first use)."""
        if key not in self.mode_panels:
            if key == "funicular":
                from app.gui.funicular.panel import FunicularPanel as cls

                title = "Funicular (P+F)"
            elif key == "pp90":
                from app.gui.pp90.panel import PP90Panel as cls

                title = "PP+90° (Wunderlich)"
            else:
                raise ValueError(f"mode {key!r} has no panel")
            view = Viewport(show_layer_panel=True)
            view.setObjectName(f"{key}_viewport")
            self.views.addWidget(view)
            panel = cls(view, parent=None)
            if key == "funicular" and self._reference is not None:
                panel.set_surface(self._reference[0], self._reference[1])
            state = self._pending_modes.pop(key, None)
            if state is not None:
                panel.set_mode_state(state)
            self._mode_states[key] = state
            panel.stateChanged.connect(self._on_panel_stateChanged)
            panel.runFailed.connect(self._on_panel_runFailed)
            scroll = QScrollArea()
            scroll.setWidget(panel)
            scroll.setWidgetResizable(True)
            scroll.setFrameShape(QFrame.Shape.NoFrame)
            scroll.setMinimumWidth(340)
            dock = self._dock(title, f"{key}Dock", scroll, Qt.DockWidgetArea.LeftDockWidgetArea)
            self.tabifyDockWidget(self.planes_dock, dock)
            side = self._dock(
                f"{title}: result",
                f"{key}SideDock",
                panel.side_widget,
                Qt.DockWidgetArea.RightDockWidgetArea,
            )
            self.tabifyDockWidget(self.energy_dock, side)
            self._side_docks[key] = side
            self.mode_panels[key] = (panel, dock, view)
        return self.mode_panels[key][0]

    def _apply_mode(self, key: str) -> None:
        for other, (panel, dock, _view) in self.mode_panels.items():
            if other != key:
                panel.deactivate()
                dock.hide()
                self._side_docks[other].hide()
        pq = key not in OTHER_KEYS
        pq_docks = (self.planes_dock, self.energy_dock, self.warnings_dock)
        if not pq and self._pq_docks_shown is None:
            self._pq_docks_shown = [d.isVisible() for d in pq_docks]
        if pq:
            shown = self._pq_docks_shown or [True] * len(pq_docks)
            self._pq_docks_shown = None
            for dock, on in zip(pq_docks, shown, strict=True):
                dock.setVisible(on)
        else:
            for dock in pq_docks:
                dock.hide()
        for widget in (self.sliders, self.run_button, self.stop_button, self.progress):
            widget.setVisible(pq)
        self._mode_form.setRowVisible(self.edge_box, pq)
        self.export_forces_action.setVisible(key == "funicular")
        for action in (
            self.run_action,
            self.remesh_action,
            self.auto_action,
            self.stop_action,
            self.orbit_action,
            self.fix_action,
            self.handle_action,
            self.clear_constraints_action,
            self._tool_label_action,
        ):
            action.setVisible(pq)
        if pq:
            self.views.setCurrentWidget(self.viewport)
            if self._solver_height is not None:  # the P+PQ controls are back: their room too
                self.resizeDocks(
                    [self.solver_dock, self.energy_dock],
                    list(self._solver_height),
                    Qt.Orientation.Vertical,
                )
                self._solver_height = None
            return
        panel = self.mode_panel(key)
        _panel, dock, view = self.mode_panels[key]
        self.views.setCurrentWidget(view)
        for d in (dock, self._side_docks[key]):
            d.show()
            d.raise_()
        panel.activate()
        # the solver dock holds only the mode box here: the mode's results get the height
        side = self._side_docks[key]
        if self._solver_height is None:
            self._solver_height = (self.solver_dock.height(), self.energy_dock.height())
        small = self.mode_box.sizeHint().height() + 40
        self.resizeDocks(
            [self.solver_dock, side],
            [small, max(self.height() - small, 200)],
            Qt.Orientation.Vertical,
        )

    def current_view(self) -> Viewport:
        """The 3D view shown: P+PQ's, or the funicular / PP+90° mode's own."""
        return self.views.currentWidget()

    @Slot()
    def _on_view_top_triggered(self) -> None:
        self.current_view().view_top()

    @Slot()
    def _on_view_front_triggered(self) -> None:
        self.current_view().view_front()

    @Slot()
    def _on_view_iso_triggered(self) -> None:
        self.current_view().view_isometric()

    @Slot()
    def _on_view_fit_triggered(self) -> None:
        self.current_view().reset_camera()

    @Slot(int)
    def _on_mode_currentIndexChanged(self, index: int) -> None:  # noqa: N802
        self.statusBar().clearMessage()  # it spoke of the mode left behind
        key = str(self.mode_box.itemData(index))
        self._apply_mode(key)
        self.controller.set_design_mode(key)

    @Slot(str)
    def _on_panel_stateChanged(self, text: str) -> None:  # noqa: N802
        panel = self.sender()
        key = panel.mode_key
        state = panel.mode_state()
        self._mode_states[key] = state
        self.controller.record_mode_state(key, state, text)

    @Slot(str)
    def _on_panel_runFailed(self, message: str) -> None:  # noqa: N802
        title = {"funicular": "The P+F run failed", "pp90": "The PP+90° edit failed"}
        self.show_error(title.get(self.sender().mode_key, "The run failed"), message)

    def save_screenshot(self, path) -> bool:
        """Save a grab of the whole window (3D view included) as PNG."""
        self.viewport.render()
        for _panel, _dock, view in self.mode_panels.values():
            view.render()
        QApplication.processEvents()
        ok = self.grab().save(str(path), "PNG")
        if ok:
            self.show_status(f"Saved {path}")
        else:
            self.show_error("Cannot save the screenshot", f"{path}: the image could not be written")
        return ok

    def showEvent(self, event) -> None:  # noqa: N802 - Qt override
        super().showEvent(event)
        if not self._warmed:
            self._warmed = True
            if not self._restored:
                self._share_width()
            QTimer.singleShot(0, self._warm_up_shaders)

    def _share_width(self) -> None:
        """Give the docks their share of the width: the 3D view keeps at least 40 %."""
        width = self.width()
        self.resizeDocks(
            [self.planes_dock, self.solver_dock],
            [
                max(340, int(0.30 * width)),
                max(300, min(self._solver_natural_width, int(0.30 * width))),
            ],
            Qt.Orientation.Horizontal,
        )

    def _warm_up_shaders(self) -> None:
        """Draw each kind of layer once, tiny and out of sight, before the first result.

        VTK compiles a shader program the first time it draws an actor of a new kind; on a
        software OpenGL that took a few hundred milliseconds at the moment the first quad
        mesh arrived.  The compiled programs are cached by the render window.
        """
        if self._closing or self.viewport.plotter is None:
            return
        from widgets.viewport import add_layer, remove_layer

        square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
        samples = [
            scene_gui.quad_mesh_layer(square, np.array([[0, 1, 2, 3]]), np.array([1e-4])),
            scene_gui.polylines_layer(square, [np.arange(4)], plane_of=[0]),
            scene_gui.fixed_layer(square[:1]),
        ]
        plotter = self.viewport.plotter
        names = []
        for k, layer in enumerate(samples):
            style = {k: v for k, v in layer.style.items() if k != "scalar_bar_args"}
            style["show_scalar_bar"] = False
            name = f"_warm_up_{k}"
            add_layer(plotter, name, layer.data, **style)
            names.append(name)
        try:
            self.viewport.render()  # (after it, the view picks its render profile)
        finally:
            for name in names:
                remove_layer(plotter, name)
            self.viewport.render()

    def closeEvent(self, event: QCloseEvent) -> None:  # noqa: N802 - Qt override
        if not self._closing and not self.screenshot_mode and not self._maybe_save():
            event.ignore()
            return
        self._closing = True
        if not self.screenshot_mode:
            self._save_settings()
        if self._message_box is not None:
            self._message_box.close()
        self._render_timer.stop()
        self.controller.close()
        for panel, _dock, view in self.mode_panels.values():
            panel.shutdown()
            view.shutdown()
        self.viewport.shutdown()
        super().closeEvent(event)

    def force_close(self) -> None:
        """Close without asking to save (tests, --screenshot)."""
        self._closing = True
        self.close()


def _main_for_debugging() -> int:  # pragma: no cover - `python -m app.gui.window`
    app = QApplication.instance() or QApplication(sys.argv)
    window = MainWindow()
    window.controller.open_example("wave")
    window.show()
    return app.exec()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(_main_for_debugging())
