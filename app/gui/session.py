"""The project the window edits: its state, its file, its undo history and its autosave.

The :class:`Session` holds the :class:`~app.project.state.ProjectState`, the path it was opened
from, a ``QUndoStack`` of steps and an :class:`~app.project.autosave.Autosaver`, and it talks to
the window only through the small :class:`SessionView` (tested with ``MagicMock(spec=...)``).
The design modes (:mod:`app.gui.modes`) are added to it; each edits its part of the state —
P+PQ the project's own fields (picks, planes, mesh, fixed vertices, handles, weights, options),
the funicular and PP+90° modes their entries of ``ProjectState.modes`` — and records each
completed step here, so undo, the dirty flag, autosave and project files cover every mode alike.

A step is a pair of :class:`Snapshot` s: the undoable part of the project before and after it,
with what each mode derived from it (its :meth:`~app.gui.modes.ModeController.capture`), so
undo gives every mode back its caches instead of computing them again.  A run is one step from
the press of Run to its end (:meth:`Session.begin` … :meth:`Session.end`); a step of another
mode while it is open stays a step of its own (:meth:`Session.record_mode_state`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from PySide6.QtCore import QObject, QTimer, Signal, Slot
from PySide6.QtGui import QUndoStack

from app.gui.history import SnapshotCommand
from app.gui.modes import ModeController
from app.project.autosave import Autosaver, Recovery, config_dir
from app.project.files import ProjectError, load_project, save_project
from app.project.state import (
    DEFAULT_WEIGHTS,
    MODE_INFO,
    MODES,
    PANEL_MODES,
    Camera,
    MeshArrays,
    ProjectState,
    mode_state,
    same_mode_states,
)
from solver.core.errors import InputError
from solver.core.simplify import MAX_REFERENCE_TRIANGLES, simplified_reference
from solver.core.surface import TriangleSurface

__all__ = ["MODE_SWITCH_ID", "Session", "SessionView", "Snapshot", "default_config_path"]

MODE_SWITCH_ID = 1  # the QUndoCommand id of a mode switch: switches in a row merge
# the fields of ProjectState that undo covers (the surface, the name and the camera are not
# edited by steps)
UNDOABLE = ("picks", "plane_family", "mesh", "fixed", "handles", "weights", "options", "history")


class SessionView:
    """What the session asks of the window (a plain class so a QMainWindow can mix it in)."""

    def show_project(self, name: str, path: str | None, dirty: bool) -> None:
        raise NotImplementedError

    def show_design_mode(self, key: str) -> None:
        """Show the design mode ``key`` (``options["mode"]``) without recording a step."""
        raise NotImplementedError

    def show_status(self, message: str) -> None:
        raise NotImplementedError

    def show_error(self, title: str, message: str) -> None:
        raise NotImplementedError

    def camera(self) -> Camera | None:
        raise NotImplementedError

    def set_camera(self, camera: Camera | None) -> None:
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class Snapshot:
    """The undoable part of the project, and what each mode derived from it."""

    fields: dict[str, Any]  # UNDOABLE of ProjectState, as they were (records are immutable)
    modes: dict[str, dict] = field(default_factory=dict)  # ProjectState.modes
    captured: dict[str, Any] = field(default_factory=dict)  # mode key -> its capture()

    def _project_part(self) -> ProjectState:
        return ProjectState(**self.fields, modes=self.modes)

    def same_project(self, other: Snapshot) -> bool:
        """The same project as a file would hold it (ProjectState's exact ``==``)."""
        return self._project_part() == other._project_part()

    def with_modes(self, modes: Mapping[str, dict], design_mode: str) -> Snapshot:
        options = {**self.fields["options"], "mode": design_mode}
        return dataclasses.replace(
            self, fields={**self.fields, "options": options}, modes=dict(modes)
        )


class Session(QObject):
    """The window's project; see the module docstring.

    Signals
    -------
    projectChanged(str)
        A project was opened or saved; its path ("" for none).
    projectReplaced()
        A new or opened project replaced the one shown (the modes have shown it).
    dirtyChanged(bool)
    """

    projectChanged = Signal(str)
    projectReplaced = Signal()
    dirtyChanged = Signal(bool)

    def __init__(
        self, view: SessionView, *, autosave_ms: int = 60_000, parent: QObject | None = None
    ):
        super().__init__(parent)
        self.view = view
        self.controllers: dict[str, ModeController] = {}
        self.undo_stack = QUndoStack(self)
        self.autosaver = Autosaver()
        self.state = ProjectState(weights=dict(DEFAULT_WEIGHTS))
        self.path: Path | None = None
        self.surface: TriangleSurface | None = None  # state.surface as the solver's surface
        # the surface is the designer's own file (Open Surface), not a built-in example: the
        # modes take it as their design (the funicular mode starts on it, not on a vault)
        self.surface_is_design = False
        self.surface_note = ""
        self._action: tuple[str, Snapshot] | None = None
        self.undo_stack.cleanChanged.connect(self._on_stack_cleanChanged)
        self._autosave = QTimer(self)
        self._autosave.setInterval(max(int(autosave_ms), 1))
        self._autosave.timeout.connect(self._on_autosave_timeout)
        if autosave_ms > 0:
            self._autosave.start()

    def add(self, controller: ModeController) -> None:
        """A mode of the window; it sees every project from now on."""
        self.controllers[controller.key] = controller

    # ------------------------------------------------------------------- projects

    @property
    def dirty(self) -> bool:
        return not self.undo_stack.isClean()

    @property
    def design_mode(self) -> str:
        """The design mode chosen (``options["mode"]``): ``"pq"``, ``"funicular"`` or ``"pp90"``."""
        return str(self.state.options.get("mode", "pq"))

    def new_project(self) -> None:
        """An empty project (no surface), in the mode chosen now, every mode afresh."""
        self._replace(
            ProjectState(weights=dict(DEFAULT_WEIGHTS), options={"mode": self.design_mode}), None
        )

    def open_surface(self, path) -> bool:
        """A new project on a surface file (OBJ, PLY, STL, OFF, VTK, VTP, 3dm)."""
        from app.io.surfaces import load_surface

        try:
            given = load_surface(path)
        except InputError as exc:
            self.view.show_error("Cannot open the surface", str(exc))
            return False
        simplification = simplified_reference(given, max_triangles=MAX_REFERENCE_TRIANGLES)
        surface = simplification.surface
        self._replace(self._state_for(surface, Path(path).stem), None, surface=surface, design=True)
        self.surface_note = simplification.note(MAX_REFERENCE_TRIANGLES)
        if self.surface_note:  # the modes repeat it when their analysis is ready
            self.view.show_status(self.surface_note)
        return True

    def open_example(self, name: str) -> bool:
        """A new project on a built-in example surface (resources/examples)."""
        from app.io.surfaces import load_surface
        from resources import EXAMPLE_PLANES, example_path

        try:
            surface = load_surface(example_path(name))
        except InputError as exc:
            self.view.show_error("Cannot open the example", str(exc))
            return False
        state = self._state_for(surface, name)
        state.options["n_planes"] = int(EXAMPLE_PLANES.get(name, state.options["n_planes"]))
        self._replace(state, None, surface=surface)
        return True

    def open_project(self, path, *, as_untitled: bool = False) -> bool:
        """Open a project file; a damaged or too new file is refused and nothing changes."""
        try:
            state = load_project(path)
            surface = _surface_of(state)
        except (ProjectError, InputError) as exc:
            self.view.show_error("Cannot open the project", str(exc))
            return False
        self._replace(state, None if as_untitled else Path(path), surface=surface)
        if as_untitled:  # a recovered autosave: unsaved work
            self.undo_stack.resetClean()
            self._on_stack_cleanChanged(False)
        return True

    def recover(self, recovery: Recovery) -> bool:
        """Open an autosave left by a session that crashed.

        The work comes back unsaved, belonging to its original project file when there is
        one; the autosave is rewritten under this session's name, then the old one removed.
        """
        original = recovery.original
        if not self.open_project(recovery.path, as_untitled=True):
            return False
        if original is not None:
            self.path = Path(original)
            self.autosaver.set_project_path(original)
        self.state.name = recovery.name
        written = self.autosave()
        if written is not None and Path(written) != Path(recovery.path):
            Path(recovery.path).unlink(missing_ok=True)
        self._show_title()
        self.view.show_status(f"Recovered unsaved work from {recovery.saved_at:%Y-%m-%d %H:%M}")
        return True

    def save(self, path=None) -> bool:
        """Save the project (to ``path``, or where it was opened); False when it failed."""
        target = Path(path) if path is not None else self.path
        if target is None:
            raise ValueError("save needs a path for a project never saved")
        self.flush_steps()
        camera = self.view.camera()
        if camera is not None:
            self.state.camera = camera
        try:
            written = save_project(target, self.state)
        except ProjectError as exc:
            self.view.show_error("Cannot save the project", str(exc))
            return False
        self.path = written
        self.autosaver.set_project_path(written)
        self.autosaver.discard()
        self.undo_stack.setClean()
        self._show_title()
        self.view.show_status(f"Saved {written.name}")
        self.projectChanged.emit(str(written))
        return True

    def autosave(self) -> Path | None:
        """Write the autosave now when there are unsaved changes; its path (None when clean)."""
        if not self.dirty or (self.surface is None and not self.state.modes):
            return None  # (a project with neither a surface nor a mode's design is empty)
        try:
            return self.autosaver.save(self.state)
        except (ProjectError, OSError) as exc:
            self.view.show_status(f"Autosave failed: {exc}")
            return None

    def close(self, *, discard: bool = False) -> None:
        """Stop every mode's work and remove the autosave of a clean close, or of one whose
        unsaved changes the user chose to ``discard``."""
        self._autosave.stop()
        for controller in self.controllers.values():
            controller.shutdown()
        if discard or not self.dirty:
            self.autosaver.discard()

    def flush_steps(self) -> None:
        """Record the modes' steps still waiting for a burst of edits to end."""
        for controller in self.controllers.values():
            controller.flush_step()

    def _state_for(self, surface: TriangleSurface, name: str) -> ProjectState:
        """A new project on ``surface``: the mode chosen now stays, the modes start afresh."""
        return ProjectState(
            name=name,
            surface=MeshArrays(surface.vertices, surface.faces),
            weights=dict(DEFAULT_WEIGHTS),
            options={"mode": self.design_mode},
        )

    def _replace(
        self, state: ProjectState, path: Path | None, *, surface=None, design: bool = False
    ) -> None:
        self._action = None
        self.surface_is_design = design
        self.surface_note = ""  # what became of the surface file (simplified), for the modes
        self.state = state
        self.path = path
        self.autosaver.discard()
        self.autosaver = Autosaver(path)
        self.surface = surface if surface is not None else _surface_of(state)
        self.undo_stack.clear()
        self._show_title()
        for controller in self.controllers.values():
            controller.project_replaced()
        self.view.show_design_mode(self.design_mode)
        self.view.set_camera(state.camera)
        self.projectChanged.emit("" if path is None else str(path))
        self.projectReplaced.emit()

    # ---------------------------------------------------------------------- steps

    def snapshot(self) -> Snapshot:
        s = self.state
        fields = {name: getattr(s, name) for name in UNDOABLE}
        fields["picks"] = tuple(s.picks)
        fields["fixed"] = s.fixed.copy()
        fields["handles"] = {k: v.copy() for k, v in s.handles.items()}
        fields["weights"] = dict(s.weights)
        fields["options"] = dict(s.options)
        fields["history"] = tuple(s.history)
        captured = {key: c.capture() for key, c in self.controllers.items()}
        return Snapshot(fields=fields, modes=dict(s.modes), captured=captured)

    def restore(self, snap: Snapshot) -> None:
        """Put the project back as it was at ``snap`` (undo, redo)."""
        s = self.state
        f = snap.fields
        s.picks = list(f["picks"])
        s.plane_family = f["plane_family"]
        s.mesh = f["mesh"]
        s.fixed = f["fixed"].copy()
        s.handles = {k: v.copy() for k, v in f["handles"].items()}
        s.weights = dict(f["weights"])
        s.options = dict(f["options"])
        s.history = list(f["history"])
        s.modes = dict(snap.modes)
        for key, controller in self.controllers.items():
            controller.restore(snap.captured.get(key))
        self.view.show_design_mode(self.design_mode)

    def undo(self) -> None:
        self.end()  # a run in progress ends here, so undo takes back the whole of it
        self.undo_stack.undo()

    def redo(self) -> None:
        self.end()
        self.undo_stack.redo()

    def begin(self, text: str) -> None:
        """Start an undoable step (a step still open, e.g. a run, absorbs this one)."""
        if self._action is None:
            self._action = (text, self.snapshot())
        else:
            self._action = (text, self._action[1])

    def end(self) -> None:
        """End the step begun; it is recorded when it changed the project."""
        if self._action is None:
            return
        text, before = self._action
        self._action = None
        after = self.snapshot()
        if not before.same_project(after):
            self.undo_stack.push(SnapshotCommand(self, text, before, after))

    def _push_side_step(self, text: str, *, modes=None, design_mode=None, merge: int = -1):
        """Record an edit of the modes' part of the project as one undoable step.

        While a step is open (a run), this step is taken relative to the project before it,
        and that step's "before" takes the new value: undoing the run does not undo this
        edit, and undoing this edit does not bring back half of the run.
        """
        base = self.snapshot() if self._action is None else self._action[1]
        if modes is not None:
            self.state.modes = modes
        if design_mode is not None:
            self.state.options = {**self.state.options, "mode": design_mode}
        after = base.with_modes(self.state.modes, self.design_mode)
        if self._action is not None:
            self._action = (self._action[0], after)
        if not base.same_project(after):
            self.undo_stack.push(SnapshotCommand(self, text, base, after, merge_id=merge))

    def set_design_mode(self, key: str) -> None:
        """The designer chose another mode (the window's mode box): one undoable step.

        Switches in a row merge into one step, which disappears when they come back to
        where they started, so looking at another mode and back leaves the project clean.
        """
        if key not in MODES:
            raise ValueError(f"unknown mode {key!r} (known: {', '.join(MODES)})")
        if key == self.design_mode:
            return
        short = next(m.short for m in MODE_INFO if m.key == key)
        self._push_side_step(f"Switch to the {short} mode", design_mode=key, merge=MODE_SWITCH_ID)

    def record_mode_state(self, key: str, state: Mapping[str, Any], text: str) -> bool:
        """A mode's design changed (one completed step of the designer's): record it.

        ``state`` is the mode's ``mode_state()``; it is copied.  The step is undoable, makes
        the project dirty and is autosaved.  False when nothing changed.
        """
        if key not in PANEL_MODES:
            raise ValueError(f"mode {key!r} has no panel (known: {', '.join(PANEL_MODES)})")
        state = mode_state(state, f"modes.{key}")
        if key in self.state.modes and same_mode_states(self.state.modes[key], state):
            return False
        self._push_side_step(text, modes={**self.state.modes, key: state})
        return True

    # --------------------------------------------------------------------- slots

    def _show_title(self) -> None:
        self.view.show_project(
            self.state.name, None if self.path is None else str(self.path), self.dirty
        )

    @Slot(bool)
    def _on_stack_cleanChanged(self, clean: bool) -> None:  # noqa: N802
        self._show_title()
        self.dirtyChanged.emit(not clean)

    @Slot()
    def _on_autosave_timeout(self) -> None:
        self.autosave()


def _surface_of(state: ProjectState) -> TriangleSurface | None:
    if state.surface is None:
        return None
    return TriangleSurface(state.surface.vertices, state.surface.faces, name=state.name)


def default_config_path() -> Path:
    """The ini file of the window's settings (recent files, geometry)."""
    return config_dir() / "planarlines.ini"
