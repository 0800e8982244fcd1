"""The window's actions as a table: what each menu entry, shortcut and toolbar button does.

Each :class:`ActionSpec` names the window's slot it triggers and, for the actions of one design
mode only, the modes it is shown in.  :data:`MENUS` and :data:`TOOLBAR` lay the actions out by
name (``"-"`` is a separator, a ``(title, [...])`` pair a submenu).  :func:`build_actions`,
:func:`build_menus` and :func:`build_toolbar` make the window's ``QAction`` s (its attributes
``<name>_action``), menus and toolbar from them.
"""

from __future__ import annotations

from dataclasses import dataclass

from PySide6.QtCore import QSize, Qt
from PySide6.QtGui import QAction, QActionGroup, QKeySequence
from PySide6.QtWidgets import (
    QLabel,
    QMenu,
    QMessageBox,
    QStyle,
    QToolBar,
    QToolButton,
    QWidget,
)

__all__ = [
    "ACTIONS",
    "MENUS",
    "TOOLBAR",
    "TOOL_ACTIONS",
    "TOOL_MODES",
    "ActionSpec",
    "build_actions",
    "build_menus",
    "build_toolbar",
    "fill_layers_menu",
    "show_about",
    "show_shortcuts",
]

Key = QKeySequence.StandardKey


@dataclass(frozen=True)
class ActionSpec:
    """One action: the window's attribute ``<name>_action`` triggering ``slot``."""

    name: str
    text: str
    slot: str
    shortcut: str | QKeySequence.StandardKey | None = None
    tip: str = ""
    icon: str | None = None
    checkable: bool = False
    modes: tuple[str, ...] = ()  # shown in these modes only (every mode when empty)


# the modes whose 3D view has the toolbar's tools: Orbit, and Fix Vertices and Handles (P+PQ,
# PP+90°) or Pick Supports (funicular)
TOOL_MODES = ("pq", "pp90", "funicular")

ACTIONS: tuple[ActionSpec, ...] = (
    ActionSpec("new", "&New", "_on_new_triggered", Key.New, "A new, empty project", "SP_FileIcon"),
    ActionSpec(
        "open",
        "&Open…",
        "_on_open_triggered",
        Key.Open,
        "Open a project or a surface (OBJ, PLY, STL, OFF, VTK, VTP, 3dm)",
        "SP_DialogOpenButton",
    ),
    ActionSpec(
        "open_surface",
        "Open &Surface…",
        "_on_open_surface_triggered",
        "Ctrl+Shift+O",
        "Start a project on a reference surface",
    ),
    ActionSpec(
        "recover",
        "&Recover Unsaved Work…",
        "_on_recover_triggered",
        None,
        "Offer the autosaves that earlier sessions left behind, newest first",
    ),
    ActionSpec(
        "save", "&Save", "_on_save_triggered", Key.Save, "Save the project", "SP_DialogSaveButton"
    ),
    ActionSpec(
        "save_as",
        "Save &As…",
        "_on_save_as_triggered",
        Key.SaveAs,
        "Save the project under a new name",
    ),
    ActionSpec(
        "export_png",
        "Screenshot (PNG)…",
        "_on_export_png_triggered",
        "Ctrl+Shift+P",
        "Save a picture of the window",
    ),
    ActionSpec(
        "export_view",
        "3D View (PNG)…",
        "_on_export_view_triggered",
        None,
        "Save a picture of the 3D view only",
    ),
    ActionSpec(
        "export_obj",
        "Mesh (OBJ)…",
        "_on_export_obj_triggered",
        "Ctrl+Shift+E",
        "Export the quad mesh as OBJ",
    ),
    ActionSpec(
        "export_json",
        "Polylines (JSON)…",
        "_on_export_json_triggered",
        None,
        "Export the planar polylines with their planes",
    ),
    ActionSpec(
        "export_forces",
        "Forces (JSON)…",
        "_on_export_forces_triggered",
        None,
        "Export the funicular result's force densities, supports and loads",
        modes=("funicular",),
    ),
    ActionSpec(
        "export_fabrication",
        "Fabrication set (DXF, 3dm, CSV)…",
        "_on_export_fabrication_triggered",
        None,
        "Beams (OBJ, DXF to cut), panels and nodes (JSON, CSV) and a Rhino model of the result",
    ),
    ActionSpec("quit", "&Quit", "close", Key.Quit),
    ActionSpec(
        "undo", "&Undo", "_on_undo_triggered", Key.Undo, "Undo the last step", "SP_ArrowBack"
    ),
    ActionSpec("redo", "&Redo", "_on_redo_triggered", Key.Redo, "Redo", "SP_ArrowForward"),
    ActionSpec(
        "clear_constraints",
        "Clear Fixed Vertices and Handles",
        "_on_clear_constraints_triggered",
        modes=("pq",),
    ),
    ActionSpec(
        "run",
        "&Run",
        "_on_run_triggered",
        "F5",
        "Run the mode's solver (P+PQ: remesh if the planes changed, then optimise)",
        "SP_MediaPlay",
    ),
    ActionSpec(
        "remesh",
        "Re&mesh and Run",
        "_on_remesh_triggered",
        "Shift+F5",
        "Remesh from the planes (drops fixed vertices and handles) and optimise",
        "SP_BrowserReload",
        modes=("pq",),
    ),
    ActionSpec(
        "stop",
        "&Stop",
        "_on_stop_triggered",
        "Esc",
        "Stop after the iteration in progress",
        "SP_MediaStop",
    ),
    ActionSpec(
        "auto",
        "&Automatic Planes",
        "_on_auto_triggered",
        "Ctrl+Shift+A",
        "Choose the planes automatically and run",
        modes=("pq",),
    ),
    ActionSpec(
        "orbit",
        "Orbit",
        "_on_tool_triggered",
        "O",
        "Rotate, pan and zoom the 3D view",
        checkable=True,
        modes=TOOL_MODES,
    ),
    ActionSpec(
        "fix",
        "Fix Vertices",
        "_on_tool_triggered",
        "F",
        "Click a vertex to fix it (pink) or free it",
        checkable=True,
        modes=("pq", "pp90"),
    ),
    ActionSpec(
        "handle",
        "Handles",
        "_on_tool_triggered",
        "H",
        "Click a vertex to add or remove a handle (yellow); drag a handle and the mesh follows",
        checkable=True,
        modes=("pq", "pp90"),
    ),
    ActionSpec(
        "supports",
        "Pick Supports",
        "_on_tool_triggered",
        "S",
        "Click a vertex of the design to make it a support or free it",
        checkable=True,
        modes=("funicular",),
    ),
    ActionSpec("view_top", "Top", "_on_view_top_triggered", "Ctrl+1"),
    ActionSpec("view_front", "Front", "_on_view_front_triggered", "Ctrl+2"),
    ActionSpec("view_iso", "Isometric", "_on_view_iso_triggered", "Ctrl+3"),
    ActionSpec("view_fit", "Fit All", "_on_view_fit_triggered", "Ctrl+0"),
    ActionSpec("shortcuts", "Keyboard Shortcuts", "_on_shortcuts_triggered", Key.HelpContents),
    ActionSpec("about", "About planarlines", "_on_about_triggered"),
)

TOOL_ACTIONS = ("orbit", "fix", "handle", "supports")

MENUS: tuple[tuple[str, tuple], ...] = (
    (
        "&File",
        (
            "new",
            "open",
            "open_surface",
            "examples",
            "recent",
            "recover",
            "-",
            "save",
            "save_as",
            (
                "&Export",
                (
                    "export_png",
                    "export_view",
                    "export_obj",
                    "export_json",
                    "export_forces",
                    "-",
                    "export_fabrication",
                ),
            ),
            "-",
            "quit",
        ),
    ),
    ("&Edit", ("undo", "redo", "-", "orbit", "fix", "handle", "clear_constraints")),
    ("&Solver", ("run", "remesh", "stop", "auto")),
    ("&View", ("view_top", "view_front", "view_iso", "view_fit", "-", "docks")),
    ("&Help", ("shortcuts", "about")),
)

TOOLBAR: tuple[str, ...] = (
    "open",
    "save",
    "-",
    "undo",
    "redo",
    "-",
    "run",
    "stop",
    "-",
    "tools",
    "orbit",
    "fix",
    "handle",
    "-",
    "layers",
    "view_top",
    "view_front",
    "view_iso",
    "view_fit",
    "-",
    "mode",
    "mode_extras",
)


def _icon(widget: QWidget, name: str):
    return widget.style().standardIcon(getattr(QStyle.StandardPixmap, name))


def build_actions(window) -> None:
    for spec in ACTIONS:
        action = QAction(spec.text, window)
        if spec.shortcut is not None:
            action.setShortcut(QKeySequence(spec.shortcut))
        if spec.icon:
            action.setIcon(_icon(window, spec.icon))
        action.setCheckable(spec.checkable)
        tip = spec.tip or spec.text.replace("&", "").rstrip("…")
        if spec.shortcut is not None:
            tip += f"  ({action.shortcut().toString(QKeySequence.SequenceFormat.NativeText)})"
        action.setToolTip(tip)
        action.setStatusTip(spec.tip or spec.text.replace("&", ""))
        action.triggered.connect(getattr(window, spec.slot))
        setattr(window, f"{spec.name}_action", action)
    window.tool_group = QActionGroup(window)
    # none is checked while the PP+90° mode draws its base curve
    window.tool_group.setExclusionPolicy(QActionGroup.ExclusionPolicy.ExclusiveOptional)
    for name in TOOL_ACTIONS:
        window.tool_group.addAction(getattr(window, f"{name}_action"))
    window.orbit_action.setChecked(True)
    stack = window.session.undo_stack
    stack.canUndoChanged.connect(window.undo_action.setEnabled)
    stack.canRedoChanged.connect(window.redo_action.setEnabled)
    stack.undoTextChanged.connect(window._on_stack_undoTextChanged)
    stack.redoTextChanged.connect(window._on_stack_redoTextChanged)
    window.undo_action.setEnabled(False)
    window.redo_action.setEnabled(False)


def build_menus(window) -> None:
    from resources import EXAMPLES

    window.examples_menu = QMenu("Open &Example", window)
    window.examples_menu.setToolTipsVisible(True)
    for name, description in EXAMPLES.items():
        action = QAction(name, window)
        action.setToolTip(description)
        action.setStatusTip(description)
        action.setData(name)
        action.triggered.connect(window._on_example_triggered)
        window.examples_menu.addAction(action)
    window.recent_menu = QMenu("Open &Recent", window)
    window.docks_menu = QMenu("&Panels", window)
    extra = {
        "examples": window.examples_menu,
        "recent": window.recent_menu,
        "docks": window.docks_menu,
    }

    def fill(menu: QMenu, entries) -> None:
        for entry in entries:
            if entry == "-":
                menu.addSeparator()
            elif isinstance(entry, tuple):
                fill(menu.addMenu(entry[0]), entry[1])
            elif entry in extra:
                menu.addMenu(extra[entry])
            else:
                menu.addAction(getattr(window, f"{entry}_action"))

    bar = window.menuBar()
    for title, entries in MENUS:
        fill(bar.addMenu(title), entries)
    window.rebuild_recent_menu()


def build_toolbar(window) -> None:
    bar = QToolBar("Main")
    bar.setObjectName("mainToolbar")
    bar.setMovable(False)
    bar.setIconSize(QSize(20, 20))
    bar.setToolButtonStyle(Qt.ToolButtonStyle.ToolButtonTextBesideIcon)
    window.layers_button = QToolButton()
    window.layers_button.setObjectName("layersButton")
    window.layers_button.setText("Layers")
    window.layers_button.setToolTip("Show or hide the layers of the 3D view")
    window.layers_button.setPopupMode(QToolButton.ToolButtonPopupMode.InstantPopup)
    window.layers_button.setToolButtonStyle(Qt.ToolButtonStyle.ToolButtonTextBesideIcon)
    window.layers_menu = QMenu(window.layers_button)
    window.layers_menu.setToolTipsVisible(True)
    window.layers_menu.aboutToShow.connect(window._on_layers_menu_aboutToShow)
    window.layers_button.setMenu(window.layers_menu)
    for entry in TOOLBAR:
        if entry == "-":
            bar.addSeparator()
        elif entry == "tools":
            window.tools_label_action = bar.addWidget(QLabel(" Tool: "))
        elif entry == "layers":
            bar.addWidget(window.layers_button)
        elif entry == "mode":
            bar.addWidget(QLabel(" Mode: "))
            bar.addWidget(window.mode_box)
        elif entry == "mode_extras":
            window.colour_box_holder = QWidget()
            window.colour_action = bar.addWidget(window.colour_box_holder)
        else:
            bar.addAction(getattr(window, f"{entry}_action"))
    window.addToolBar(bar)
    window.toolbar = bar


def fill_layers_menu(menu: QMenu, view, on_toggled) -> None:
    """List the layers ``view`` has now in ``menu``, checked as they are shown."""
    from app.scene.layers import LAYER_ORDER

    menu.clear()
    order = list(LAYER_ORDER)
    names = sorted(view.layer_names(), key=lambda n: order.index(n) if n in order else 99)
    for name in names:
        check = view.layer_check(name)
        action = QAction(check.text(), menu)
        action.setCheckable(True)
        action.setChecked(check.isChecked())
        action.setToolTip(check.toolTip())
        action.setData(name)
        action.toggled.connect(on_toggled)
        menu.addAction(action)
    if not names:
        empty = menu.addAction("Nothing to show yet")
        empty.setEnabled(False)


def show_shortcuts(window) -> None:
    """Help › Keyboard Shortcuts: every action's key, and the plane picker's."""
    names = [spec.name for spec in ACTIONS if spec.shortcut is not None]
    rows = "".join(
        f"<tr><td><b>{a.shortcut().toString(QKeySequence.SequenceFormat.NativeText)}</b>"
        f"</td><td>{a.text().replace('&', '')}</td></tr>"
        for a in (getattr(window, f"{n}_action") for n in names)
    )
    rows += (
        "<tr><td><b>Delete</b></td><td>Remove the selected plane (map or table)</td></tr>"
        "<tr><td><b>Arrows</b></td><td>Nudge the selected plane (Shift: ×10)</td></tr>"
    )
    QMessageBox.information(window, "Keyboard shortcuts", f"<table>{rows}</table>")


def show_about(window) -> None:
    """Help › About planarlines."""
    from solver import __version__

    QMessageBox.about(
        window,
        "About planarlines",
        f"<b>planarlines {__version__}</b><p>Quad meshes with planar parameter "
        "lines for gridshells, roofs and facades, after “Architectural "
        "structures from quad meshes with planar parameter lines”.</p>",
    )
