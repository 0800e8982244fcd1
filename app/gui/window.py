"""The planarlines main window: the shell that hosts the design modes.

The window is the :class:`~app.gui.session.SessionView` of the project's
:class:`~app.gui.session.Session` and hosts one mode at a time — P+PQ (Section 2), funicular
(Section 3), PP+90° (Section 4), the list :data:`app.project.state.MODE_INFO` — each a
controller and a panel on the pattern of :mod:`app.gui.modes`.  A mode brings its docks
(rearrangeable, remembered per mode), its 3D view (the central widget is a stack of views) and
its actions; the window switches between them with the *Mode* box of the toolbar, and builds its
menus and toolbar from the action table of :mod:`app.gui.actions`.  Run, Stop and File › Export
act on the mode shown.  P+PQ is made at start; the other modes when first chosen (a state the
project holds for them waits in the session until then).
"""

from __future__ import annotations

import logging
import sys
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

from PySide6.QtCore import Qt, QTimer, Signal, Slot
from PySide6.QtGui import QAction, QCloseEvent
from PySide6.QtWidgets import (
    QApplication,
    QComboBox,
    QDockWidget,
    QFileDialog,
    QInputDialog,
    QLabel,
    QMainWindow,
    QMessageBox,
    QStackedWidget,
    QWidget,
)

from app.gui import recovery
from app.gui.actions import (
    ACTIONS,
    TOOL_ACTIONS,
    TOOL_MODES,
    build_actions,
    build_menus,
    build_toolbar,
    fill_layers_menu,
    show_about,
    show_shortcuts,
)
from app.gui.funicular.controller import FunicularController
from app.gui.funicular.panel import FunicularPanel
from app.gui.modes import ModeController
from app.gui.pp90.controller import PP90Controller
from app.gui.pp90.panel import PP90Panel
from app.gui.pq.controller import PQController
from app.gui.pq.panel import PQPanel
from app.gui.session import Session, SessionView
from app.gui.settings import (
    add_recent,
    last_folder,
    recent_files,
    restore_window,
    save_window,
    set_last_folder,
)
from app.gui.structure import build_structure_dock
from app.project.autosave import scan_recovery
from app.project.files import PROJECT_SUFFIX
from app.project.state import MODE_INFO, MODES, Camera
from widgets.native import own_window
from widgets.viewport import Viewport

__all__ = ["MODE_CLASSES", "MainWindow", "ModeHost"]

# the 3D tool as the status bar names it
TOOL_LABELS = {
    "orbit": "Orbit",
    "fix": "Fix vertices",
    "handle": "Handles",
    "draw": "Draw the base curve",
    "supports": "Pick supports",
}

log = logging.getLogger(__name__)

# the controller and the panel of each mode of MODE_INFO
MODE_CLASSES: dict[str, tuple[type[ModeController], type]] = {
    "pq": (PQController, PQPanel),
    "funicular": (FunicularController, FunicularPanel),
    "pp90": (PP90Controller, PP90Panel),
}
assert set(MODE_CLASSES) == set(MODES)
SURFACE_FILTER = "Surfaces (*.obj *.ply *.stl *.off *.vtk *.vtp *.3dm)"
PROJECT_FILTER = f"planarlines projects (*{PROJECT_SUFFIX})"
EXPORT_SCALES = (1, 2, 3, 4)  # File › Export 3D View: the image is this many times the view


@dataclass
class ModeHost:
    """A mode in the window: its controller, its panel (the view), its 3D view and docks."""

    key: str
    controller: ModeController
    view: object
    viewport: Viewport
    docks: dict[str, QDockWidget]


class MainWindow(QMainWindow, SessionView):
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
        self._closing = False
        self._discarded = False  # the user chose to discard the unsaved changes (Quit)
        self._warmed = False
        self._restored = False
        self._current = "pq"
        self._dock_shown: dict[str, dict[str, bool]] = {}  # per mode: which docks are open
        self.setObjectName("planarlinesMainWindow")
        self.setWindowTitle("planarlines")
        self.setDockOptions(
            QMainWindow.DockOption.AllowTabbedDocks | QMainWindow.DockOption.AnimatedDocks
        )
        self.setCorner(Qt.Corner.BottomLeftCorner, Qt.DockWidgetArea.LeftDockWidgetArea)
        self.setCorner(Qt.Corner.BottomRightCorner, Qt.DockWidgetArea.RightDockWidgetArea)
        self.views = QStackedWidget()
        self.views.setObjectName("views")
        self.setCentralWidget(self.views)
        self.session = Session(self, autosave_ms=0 if screenshot_mode else autosave_ms, parent=self)
        self.hosts: dict[str, ModeHost] = {}
        self._build_status_bar()
        build_actions(self)
        self._build_mode_box()
        build_menus(self)
        build_toolbar(self)
        own_window(self.toolbar)  # (widgets/native.py: as the docks and the status bar)
        self.structure = build_structure_dock(self, lambda: self.hosts.get(self._current))
        self.structure.panel.exportRequested.connect(self._on_export_fabrication_triggered)
        self.mode("pq")  # P+PQ is there from the start
        self.session.projectChanged.connect(self._on_session_projectChanged)
        self.resize(1600, 1000)
        if not self.screenshot_mode:
            self._restored = restore_window(self, self._dock_shown)
            self._fit_to_screen()
        self._apply_mode("pq")

    def _fit_to_screen(self) -> None:
        """Keep the window, its title bar and its status bar on the screen's available area
        (a 1600 x 1000 window on a 1600 x 1000 screen hid its status bar below the edge)."""
        screen = self.screen() or QApplication.primaryScreen()
        if screen is None:
            return
        area = screen.availableGeometry()
        frame_w, frame_h = 16, 48  # window-manager borders and title bar, before they exist
        width = max(min(self.width(), area.width() - frame_w), 640)
        height = max(min(self.height(), area.height() - frame_h), 480)
        if (width, height) != (self.width(), self.height()):
            self.resize(width, height)
        x = min(max(self.x(), area.left()), max(area.right() - width - frame_w, area.left()))
        y = min(max(self.y(), area.top()), max(area.bottom() - height - frame_h, area.top()))
        self.move(x, y)

    # ---------------------------------------------------------------- the modes

    @property
    def pq(self) -> PQController:
        """The P+PQ mode's controller."""
        return self.mode("pq").controller  # type: ignore[return-value]

    @property
    def viewport(self) -> Viewport:
        """The P+PQ mode's 3D view (the main one)."""
        return self.mode("pq").viewport

    def mode(self, key: str) -> ModeHost:
        """The mode ``key`` in the window (made on first use)."""
        if key not in MODE_CLASSES:
            raise ValueError(f"unknown mode {key!r} (known: {', '.join(MODES)})")
        if key not in self.hosts:
            self.hosts[key] = self._make_mode(key)
        return self.hosts[key]

    def _make_mode(self, key: str) -> ModeHost:
        controller_class, panel_class = MODE_CLASSES[key]
        viewport = Viewport(show_layer_panel=False)  # one layer list: the Layers menu
        viewport.setObjectName("viewport" if key == "pq" else f"{key}_viewport")
        self.views.addWidget(viewport)
        panel = panel_class(viewport)
        panel.statusMessage.connect(self._on_panel_statusMessage)
        panel.errorRaised.connect(self._on_panel_errorRaised)
        viewport.pickMissed.connect(self.show_status)  # a click in Fix or Handles that missed
        viewport.vertexHovered.connect(self._on_viewport_vertexHovered)
        if hasattr(panel, "toolChanged"):  # a tool chosen in the panel (PP+90°'s Draw)
            panel.toolChanged.connect(self._on_panel_toolChanged)
        controller = controller_class(self.session, panel, parent=self)
        panel.bind(controller)
        controller.runner.busyChanged.connect(self._on_runner_busyChanged)
        controller.resultChanged.connect(self.structure.result_changed)
        self.session.add(controller)
        docks: dict[str, QDockWidget] = {}
        for spec in panel.docks:
            dock = QDockWidget(spec.title, self)
            dock.setObjectName(spec.name)
            dock.setWidget(own_window(spec.widget))
            dock.setFeatures(
                QDockWidget.DockWidgetFeature.DockWidgetMovable
                | QDockWidget.DockWidgetFeature.DockWidgetFloatable
                | QDockWidget.DockWidgetFeature.DockWidgetClosable
            )
            self.addDockWidget(spec.area, dock)
            if spec.below is not None and spec.below in docks:
                self.splitDockWidget(docks[spec.below], dock, Qt.Orientation.Vertical)
            docks[spec.name] = dock
            self.docks_menu.addAction(dock.toggleViewAction())
            if self._restored:
                self.restoreDockWidget(dock)
            dock.hide()
        if key == "pq":
            self._place_colour_box(panel)
            self.resizeDocks(
                [docks["planesDock"], docks["warningsDock"]], [760, 150], Qt.Orientation.Vertical
            )
        host = ModeHost(key, controller, panel, viewport, docks)
        if key != "pq":
            controller.project_replaced()  # the state the project holds for it, if any
        return host

    def current_mode(self) -> str:
        return self._current

    def current_controller(self) -> ModeController:
        return self.mode(self._current).controller

    def current_view(self) -> Viewport:
        """The 3D view shown: the viewport of the mode shown."""
        return self.views.currentWidget()

    def set_mode(self, key: str) -> None:
        """Switch the design mode (the mode box's choice; one undoable step)."""
        index = self.mode_box.findData(key)
        if index < 0:
            raise ValueError(f"unknown mode {key!r}")
        if index != self.mode_box.currentIndex():
            self.mode_box.setCurrentIndex(index)  # -> _on_mode_currentIndexChanged
        else:
            self._apply_mode(key)

    def _apply_mode(self, key: str) -> None:
        host = self.mode(key)
        if key != self._current and self._current in self.hosts:
            old = self.hosts[self._current]
            self._dock_shown[old.key] = {n: not d.isHidden() for n, d in old.docks.items()}
            old.controller.deactivate()
        for other in self.hosts.values():
            for dock in other.docks.values():
                dock.toggleViewAction().setVisible(other.key == key)
                if other.key != key:
                    dock.hide()
        self._current = key
        shown = self._dock_shown.get(key, {})
        for name, dock in host.docks.items():
            dock.setVisible(shown.get(name, True))
        self.views.setCurrentWidget(host.viewport)
        for spec in ACTIONS:
            if spec.modes:
                getattr(self, f"{spec.name}_action").setVisible(key in spec.modes)
        self.tools_label_action.setVisible(key in TOOL_MODES)
        self._show_tool(host.view.tool)
        self.colour_action.setVisible(key == "pq")
        self._show_busy(host.controller.runner.is_busy())
        host.controller.activate()
        self.structure.mode_shown()

    # ------------------------------------------------------------------- building

    def _build_status_bar(self) -> None:
        self.mode_label = QLabel("Orbit")
        self.mode_label.setToolTip("The 3D tool: Orbit, Fix vertices or Handles")
        self.statusBar().addPermanentWidget(self.mode_label)
        own_window(self.statusBar())
        self.statusBar().showMessage("Open a surface, a project or an example to begin")

    def _build_mode_box(self) -> None:
        self.mode_box = QComboBox()
        self.mode_box.setObjectName("mode")
        for info in MODE_INFO:
            self.mode_box.addItem(info.label, info.key)
        self.mode_box.setToolTip("The design mode: which constraints the mesh must meet")
        self.mode_box.currentIndexChanged.connect(self._on_mode_currentIndexChanged)

    def _place_colour_box(self, panel: PQPanel) -> None:
        """P+PQ's "Colour surface by" box sits in the toolbar."""
        from PySide6.QtWidgets import QHBoxLayout

        layout = QHBoxLayout(self.colour_box_holder)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(QLabel(" Colour surface by: "))
        layout.addWidget(panel.colour_box)

    # ------------------------------------------------------------------ settings

    def recent_files(self) -> list[str]:
        return recent_files()

    def add_recent(self, path: str) -> None:
        add_recent(path)
        self.rebuild_recent_menu()

    def rebuild_recent_menu(self) -> None:
        self.recent_menu.clear()
        files = recent_files()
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
            ok = self.session.open_project(path)
        else:
            ok = self.session.open_surface(path)
        if ok:
            self.add_recent(path)
        return ok

    def offer_recovery(self, project=None) -> bool:
        """Offer unsaved work that earlier sessions left (:func:`app.gui.recovery.offer`);
        True when one was recovered."""
        return recovery.offer(self, project)

    def note_kept_autosaves(self) -> None:
        """Name in the status bar the unsaved work that earlier sessions left."""
        recovery.note_kept(self)

    def _maybe_save(self) -> bool:
        """Before the project is replaced: ask to save unsaved changes; False to cancel."""
        self.session.flush_steps()
        self._discarded = False
        if not self.session.dirty or self.screenshot_mode:
            return True
        box = QMessageBox(
            QMessageBox.Icon.Question,
            "Unsaved changes",
            f"Save the changes to “{self.session.state.name}”?",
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
        self._discarded = True  # the changes are given up: no autosave of them stays behind
        return True

    # -------------------------------------------------------------- SessionView

    def show_project(self, name: str, path: str | None, dirty: bool) -> None:
        # the project file when there is one (its name is what the user saved), else the
        # project's name marked as never saved; [*] is the modified marker
        shown = Path(path).name if path else f"{name} (not saved)"
        self.setWindowTitle(f"{shown}[*] — planarlines")
        self.setWindowModified(bool(dirty))
        self.setWindowFilePath(path or "")

    def show_design_mode(self, key: str) -> None:
        index = self.mode_box.findData(key)
        if index < 0:
            return
        if index != self.mode_box.currentIndex():
            blocked = self.mode_box.blockSignals(True)
            self.mode_box.setCurrentIndex(index)
            self.mode_box.blockSignals(blocked)
            self.statusBar().clearMessage()
        if key != self._current:
            self._apply_mode(key)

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
        # window-modal but not blocking: no nested event loop inside the controllers' slots
        box = QMessageBox(
            QMessageBox.Icon.Warning, title, message, QMessageBox.StandardButton.Ok, self
        )
        box.setObjectName("errorBox")
        box.setWindowModality(Qt.WindowModality.WindowModal)
        box.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
        box.finished.connect(self._on_message_finished)
        self._message_box = box
        box.open()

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

    @Slot(str, int)
    def _on_panel_statusMessage(self, message: str, timeout: int) -> None:  # noqa: N802
        shown = self.hosts.get(self._current)
        if shown is not None and self.sender() is not shown.view:
            return  # a mode in the background (P+PQ's analysis) does not speak over this one
        self.statusBar().showMessage(message, timeout)

    @Slot(str, str)
    def _on_panel_errorRaised(self, title: str, message: str) -> None:  # noqa: N802
        self.show_error(title, message)

    @Slot(bool)
    def _on_runner_busyChanged(self, busy: bool) -> None:  # noqa: N802
        sender = self.sender()
        if sender is not None and sender is not self.current_controller().runner:
            return  # another mode's worker: the actions belong to the mode shown
        self._show_busy(busy)

    def _show_busy(self, busy: bool) -> None:
        self.run_action.setEnabled(not busy)
        self.remesh_action.setEnabled(not busy)
        self.stop_action.setEnabled(busy)

    @Slot(int)
    def _on_mode_currentIndexChanged(self, index: int) -> None:  # noqa: N802
        self.statusBar().clearMessage()  # it spoke of the mode left behind
        key = str(self.mode_box.itemData(index))
        self._apply_mode(key)
        self.session.set_design_mode(key)

    @Slot()
    def _on_run_triggered(self) -> None:
        self.current_controller().run()

    @Slot()
    def _on_remesh_triggered(self) -> None:
        self.pq.remesh()

    @Slot()
    def _on_stop_triggered(self) -> None:
        self.current_controller().stop()

    @Slot()
    def _on_auto_triggered(self) -> None:
        self.pq.auto_planes()

    @Slot()
    def _on_clear_constraints_triggered(self) -> None:
        self.pq.clear_constraints()

    @Slot()
    def _on_undo_triggered(self) -> None:
        self.session.undo()

    @Slot()
    def _on_redo_triggered(self) -> None:
        self.session.redo()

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

    def _show_tool(self, tool: str) -> None:
        """Check the toolbar's action of the 3D tool (none while drawing a PP+90° curve) and
        name the tool in the status bar."""
        for name in TOOL_ACTIONS:
            getattr(self, f"{name}_action").setChecked(name == tool)
        self.mode_label.setText(TOOL_LABELS.get(tool, "Orbit"))

    @Slot(str)
    def _on_panel_toolChanged(self, tool: str) -> None:  # noqa: N802
        if self.sender() is self.mode(self._current).view:
            self._show_tool(tool)

    @Slot()
    def _on_tool_triggered(self) -> None:
        tool = next(
            (name for name in TOOL_ACTIONS if getattr(self, f"{name}_action").isChecked()),
            "orbit",  # the checked tool clicked again: it stays
        )
        self.mode(self._current).view.set_tool(tool)  # every mode's view has its tools
        self._show_tool(tool)
        hints = {
            "orbit": "Orbit: drag to rotate, right-drag or wheel to zoom, middle-drag to pan",
            "fix": "Fix vertices: click a vertex of the quad mesh to fix it (pink) or free it",
            "handle": "Handles: click a vertex to add or remove a handle; drag the yellow sphere "
            "and the mesh follows",
            "supports": "Pick supports: click a vertex of the design to make it a support or "
            "free it",
        }
        self.statusBar().showMessage(hints[tool], 15_000)

    @Slot()
    def _on_view_top_triggered(self) -> None:
        self.current_view().view_top()

    @Slot()
    def _on_view_front_triggered(self) -> None:
        self.current_view().view_front()

    @Slot()
    def _on_view_iso_triggered(self) -> None:
        view = self.current_view()
        view.view_isometric()
        view.reset_camera()

    @Slot()
    def _on_view_fit_triggered(self) -> None:
        self.current_view().reset_camera()

    @Slot()
    def _on_layers_menu_aboutToShow(self) -> None:  # noqa: N802
        fill_layers_menu(self.layers_menu, self.current_view(), self._on_layer_action_toggled)

    @Slot(bool)
    def _on_layer_action_toggled(self, on: bool) -> None:  # noqa: N802
        name = self.sender().data()
        view = self.current_view()
        if name in view.layer_names():
            view.layer_check(name).setChecked(on)  # the viewport toggles and tells its panel

    @Slot(str)
    def _on_session_projectChanged(self, path: str) -> None:  # noqa: N802
        if path:
            self.add_recent(path)

    @Slot()
    def _on_example_triggered(self) -> None:
        name = self.sender().data()
        if self._maybe_save():
            self.session.open_example(name)

    @Slot()
    def _on_recent_triggered(self) -> None:
        path = self.sender().data()
        if self._maybe_save():
            self.open_path(path)

    @Slot()
    def _on_new_triggered(self) -> None:
        if self._maybe_save():
            self.session.new_project()

    @Slot()
    def _on_open_triggered(self) -> None:
        if not self._maybe_save():
            return
        path, _ = QFileDialog.getOpenFileName(
            self,
            "Open a project or a surface",
            str(last_folder()),
            f"{PROJECT_FILTER};;{SURFACE_FILTER};;All files (*)",
        )
        if path:
            set_last_folder(path)
            self.open_path(path)

    @Slot()
    def _on_open_surface_triggered(self) -> None:
        if not self._maybe_save():
            return
        path, _ = QFileDialog.getOpenFileName(
            self, "Open a reference surface", str(last_folder()), f"{SURFACE_FILTER};;All files (*)"
        )
        if path:
            set_last_folder(path)
            self.open_path(path)

    @Slot()
    def _on_recover_triggered(self) -> None:
        if not scan_recovery().offers:
            self.show_status("No unsaved work of an earlier session was found")
            return
        if self._maybe_save():
            self.offer_recovery()

    def _on_save_triggered(self) -> bool:
        self.session.flush_steps()
        if self.session.path is None:
            return self._on_save_as_triggered()
        return self.session.save()

    @Slot()
    def _on_save_as_triggered(self) -> bool:
        self.session.flush_steps()
        start = str(
            self.session.path or last_folder() / f"{self.session.state.name}{PROJECT_SUFFIX}"
        )
        path, _ = QFileDialog.getSaveFileName(self, "Save the project", start, PROJECT_FILTER)
        if not path:
            return False
        set_last_folder(path)
        if not path.endswith(PROJECT_SUFFIX):
            path += PROJECT_SUFFIX
        return self.session.save(path)

    def _ask_save_path(self, title: str, suffix: str, filt: str) -> str | None:
        start = str(last_folder() / f"{self.session.state.name}{suffix}")
        path, _ = QFileDialog.getSaveFileName(self, title, start, filt)
        if not path:
            return None
        set_last_folder(path)
        return path if path.lower().endswith(suffix) else path + suffix

    @Slot(int)
    def _on_viewport_vertexHovered(self, index: int) -> None:  # noqa: N802
        if index >= 0:
            self.show_status(f"Vertex {index} under the pointer: a click picks it")

    @Slot()
    def _on_export_png_triggered(self) -> None:
        path = self._ask_save_path("Save a screenshot", ".png", "PNG images (*.png)")
        if path:
            self.save_screenshot(path)

    @Slot()
    def _on_export_view_triggered(self) -> None:
        view = self.current_view()
        size = view.plotter.interactor.size()
        ratio = view.plotter.interactor.devicePixelRatioF() or 1.0
        w, h = round(size.width() * ratio), round(size.height() * ratio)
        choices = [f"{k}× the view: {k * w} × {k * h} px" for k in EXPORT_SCALES]
        choice, ok = QInputDialog.getItem(
            self, "Export the 3D view", "Image size", choices, 1, False
        )
        if not ok:
            return
        scale = EXPORT_SCALES[choices.index(choice)]
        path = self._ask_save_path("Save the 3D view", ".png", "PNG images (*.png)")
        if path:
            self.export_view(path, scale=scale)

    def export_view(self, path, *, scale: int = 1) -> bool:
        """The 3D view shown as a PNG of ``scale`` times its size in pixels."""
        view = self.current_view()
        try:
            with view.smooth():
                view.render()
                view.plotter.screenshot(str(path), scale=int(scale))
        except (OSError, RuntimeError, ValueError) as exc:
            self.show_error("Cannot save the 3D view", f"{path}: {exc}")
            return False
        if not Path(path).is_file():
            self.show_error("Cannot save the 3D view", f"{path}: the image could not be written")
            return False
        self.show_status(f"Saved {path} ({scale}× the view)")
        return True

    @Slot()
    def _on_export_obj_triggered(self) -> None:
        path = self._ask_save_path("Export the quad mesh", ".obj", "Wavefront OBJ (*.obj)")
        if path:
            self.current_controller().export("mesh", path)

    @Slot()
    def _on_export_json_triggered(self) -> None:
        path = self._ask_save_path("Export the planar polylines", ".json", "JSON (*.json)")
        if path:
            self.current_controller().export("polylines", path)

    @Slot()
    def _on_export_fabrication_triggered(self) -> None:
        start = str(last_folder())
        title = "Export the fabrication set into a folder"
        folder = QFileDialog.getExistingDirectory(self, title, start)
        if folder:
            set_last_folder(folder)
            message, error = self.structure.export(folder, source=self.session.state.name)
            if error:
                self.show_error("Cannot export the fabrication set", error)
            else:
                self.show_status(message)

    @Slot()
    def _on_export_forces_triggered(self) -> None:
        path = self._ask_save_path("Export the forces", ".json", "JSON (*.json)")
        if path:
            self.current_controller().export("forces", path)

    @Slot()
    def _on_shortcuts_triggered(self) -> None:
        show_shortcuts(self)

    @Slot()
    def _on_about_triggered(self) -> None:
        show_about(self)

    # ---------------------------------------------------------------- the window

    def save_picture(self, path) -> bool:
        """A grab of the whole window (3D views included, smoothed) saved as PNG."""
        with ExitStack() as stack:
            for host in self.hosts.values():
                stack.enter_context(host.viewport.smooth())
                host.viewport.render()
            QApplication.processEvents()
            return bool(self.grab().save(str(path), "PNG"))

    def save_screenshot(self, path) -> bool:
        """Save a grab of the whole window (3D views included) as PNG."""
        ok = self.save_picture(path)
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
            QTimer.singleShot(0, self._on_shown_warm_up)

    @Slot()
    def _on_shown_warm_up(self) -> None:
        if not self._closing:
            self.mode("pq").view.warm_up()

    def _share_width(self) -> None:
        """Give P+PQ's docks their share of the width: the 3D view keeps at least 40 %."""
        host = self.mode("pq")
        width = self.width()
        self.resizeDocks(
            [host.docks["planesDock"], host.docks["solverDock"]],
            [
                max(340, int(0.30 * width)),
                max(300, min(host.view.natural_width, int(0.30 * width))),
            ],
            Qt.Orientation.Horizontal,
        )

    def closeEvent(self, event: QCloseEvent) -> None:  # noqa: N802 - Qt override
        if not self._closing and not self.screenshot_mode and not self._maybe_save():
            event.ignore()
            return
        self._closing = True
        if not self.screenshot_mode:
            host = self.hosts.get(self._current)
            if host is not None:
                self._dock_shown[host.key] = {n: not d.isHidden() for n, d in host.docks.items()}
            save_window(self, self._dock_shown)
        if self._message_box is not None:
            self._message_box.close()
        self.session.close(discard=self._discarded)
        for host in self.hosts.values():
            close = getattr(host.view, "close_view", None)
            if close is not None:
                close()
            host.viewport.shutdown()
        super().closeEvent(event)

    def force_close(self) -> None:
        """Close without asking to save (tests, --screenshot)."""
        self._closing = True
        self.close()


def _main_for_debugging() -> int:  # pragma: no cover - `python -m app.gui.window`
    app = QApplication.instance() or QApplication(sys.argv)
    window = MainWindow()
    window.session.open_example("wave")
    window.show()
    return app.exec()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(_main_for_debugging())
