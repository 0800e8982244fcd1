"""The window's controller: holds the :class:`~app.project.state.ProjectState`, runs the stages.

The controller owns the model (the project state and what is derived from it: the surface,
its curvature, quality map and asymptotic net, the plane family and its warnings, the
conjugate field, the remeshed grid) and talks to the window only through the small
:class:`View` interface, so it is tested with ``MagicMock(spec=View)`` (STYLE.md).

Heavy work runs as generator jobs on a :class:`~app.worker.Runner` thread:

``analysis``  jet-fitted curvature, the (d, θ) quality map and the asymptotic net
              (Sec. 2.2.1, Fig. 7(a-c)), started whenever a surface is opened;
``run``       what a Run needs — the analysis if missing, the planes (automatic when none
              are picked), the conjugate field and field-aligned remesh (when the planes or
              the edge length changed), then the optimisation of Sec. 5 — committed to the
              project as one undoable step;
``live``      a preview optimisation while a weight slider or a handle is dragged (never
              committed; each drag event restarts it, stale results are dropped).

Optimisations start from the project's current mesh (so fixed vertices stay where the
designer saw them); a Run remeshes only when the mesh is stale.  Modes (P+PQ now, funicular
and PP+90° later) are :class:`Mode` objects in :data:`MODES`: a mode says which weights it
uses and builds the optimisation problem from the mesh.

The funicular and PP+90° modes run in panels of their own (app/funicular_mode.py,
app/pp90_mode.py); the controller keeps what they made in ``ProjectState.modes`` — each
completed step of the designer's there arrives through :meth:`Controller.record_mode_state`
as one undoable step — and which mode is chosen in ``options["mode"]``
(:meth:`Controller.set_design_mode`), so undo, the dirty flag, autosave and project files
cover them as they cover P+PQ.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
from collections.abc import Generator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from PySide6.QtCore import QObject, QTimer, Signal, Slot
from PySide6.QtGui import QUndoStack

from app.gui.history import SnapshotCommand
from app.gui.worker import Failure, Runner
from app.project.autosave import Autosaver
from app.project.files import ProjectError, load_project, save_project
from app.project.state import MODES as DESIGN_MODES
from app.project.state import (
    PANEL_MODES,
    WEIGHT_TERMS,
    Camera,
    MeshArrays,
    Planes,
    ProjectState,
    mode_state,
    same_mode_states,
)
from solver.core.errors import InputError, SolverError
from solver.core.mesh import QuadMesh
from solver.core.metrics import distance_to_reference, face_planarity, polyline_planarity
from solver.core.optimize import iter_solve
from solver.core.planes import PlaneFamily, surface_d_span
from solver.core.problem import PlaneConstraint, Problem, Progress, Result, Weights
from solver.core.surface import TriangleSurface
from solver.pq.plane_choice import (
    FamilyWarning,
    auto_vertical_family,
    check_family,
    interpolate_vertical,
    spacing_for_edge_length,
)

__all__ = [
    "MODES",
    "Analysis",
    "Controller",
    "FamilyChosen",
    "Mode",
    "PQMode",
    "Remeshed",
    "RunRequest",
    "Snapshot",
    "Solved",
    "Stage",
    "View",
    "run_pipeline",
]

log = logging.getLogger("planarlines")

# After Table 2 and solver.rationalize.DEFAULT_WEIGHTS (measured on the examples): a P+PQ run.
PQ_WEIGHTS: dict[str, float] = {
    "pp": 1.0,
    "pq": 5.0,
    "orth": 0.0,
    "static": 0.0,
    "fair": 0.1,
    "prox": 0.02,
    "prox_tan": 0.3,
}
DEFAULT_DIVISIONS = 40  # edge length = bounding-box diagonal / 40 unless set
MODE_SWITCH_ID = 1  # the QUndoCommand id of a mode switch: switches in a row merge


# ----------------------------------------------------------------------------- the view


class View:
    """What the controller asks of the window (a plain class so a QMainWindow can mix it in).

    Arrays are float64 ``(n, 3)`` points and int64 index arrays; angles in radians.
    """

    def show_project(self, name: str, path: str | None, dirty: bool) -> None:
        raise NotImplementedError

    def show_reference(self, vertices, faces, *, gaussian=None, alpha=None) -> None:
        raise NotImplementedError

    def clear_reference(self) -> None:
        raise NotImplementedError

    def show_quality_map(self, d, theta, values) -> None:
        raise NotImplementedError

    def show_asymptotic(self, first: Sequence[np.ndarray], second: Sequence[np.ndarray]) -> None:
        raise NotImplementedError

    def clear_analysis(self) -> None:
        raise NotImplementedError

    def show_picks(self, picks: list[tuple[float, float]]) -> None:
        raise NotImplementedError

    def show_family(self, normals, offsets, *, d=None, theta=None, live: bool = False) -> None:
        raise NotImplementedError

    def clear_family(self) -> None:
        raise NotImplementedError

    def show_field(self, centres, t1, t2, *, length: float) -> None:
        raise NotImplementedError

    def show_warnings(self, warnings: list[dict]) -> None:
        raise NotImplementedError

    def show_mesh(self, vertices, faces, delta_f, polylines, plane_of, *, live: bool = False):
        raise NotImplementedError

    def clear_mesh(self) -> None:
        raise NotImplementedError

    def show_fixed(self, points) -> None:
        raise NotImplementedError

    def show_handles(self, handles: dict[int, np.ndarray]) -> None:
        raise NotImplementedError

    def set_pickable(self, points) -> None:
        raise NotImplementedError

    def show_weights(self, weights: dict[str, float]) -> None:
        raise NotImplementedError

    def show_options(self, options: dict) -> None:
        raise NotImplementedError

    def show_mode(self, key: str, terms: Sequence[str]) -> None:
        raise NotImplementedError

    def show_stage(self, message: str) -> None:
        raise NotImplementedError

    def show_progress(self, iteration: int, iterations: int, energies: dict[str, float]):
        raise NotImplementedError

    def clear_progress(self) -> None:
        raise NotImplementedError

    def show_history(self, history: Sequence[dict[str, float]]) -> None:
        raise NotImplementedError

    def show_report(self, report: dict | None) -> None:
        raise NotImplementedError

    def set_running(self, running: bool) -> None:
        raise NotImplementedError

    def show_status(self, message: str) -> None:
        raise NotImplementedError

    def show_error(self, title: str, message: str) -> None:
        raise NotImplementedError

    def ask(self, title: str, message: str) -> bool:
        raise NotImplementedError

    def camera(self) -> Camera | None:
        raise NotImplementedError

    def set_camera(self, camera: Camera | None) -> None:
        raise NotImplementedError

    def show_mode_states(self, modes: Mapping[str, dict]) -> None:
        """Put the funicular / PP+90° panels in these states (a panel without an entry in
        its initial state); a panel not made yet keeps its state until it is."""
        raise NotImplementedError

    def show_design_mode(self, key: str) -> None:
        """Show the design mode ``key`` (``options["mode"]``) without recording a step."""
        raise NotImplementedError


# ------------------------------------------------------------------- items of the jobs


@dataclass(frozen=True)
class Stage:
    """A stage of a job starts (``name``: curvature, quality, planes, remesh, optimize)."""

    name: str
    message: str


@dataclass(frozen=True, eq=False)
class Analysis:
    """What the surface alone determines (Sec. 2.2.1): curvature, quality map, asymptotic net."""

    curvature: Any
    quality: Any
    asymptotic: Any


@dataclass(frozen=True, eq=False)
class FamilyChosen:
    """A job chose the planes automatically: the family and the picks that stand for it."""

    family: PlaneFamily
    picks: tuple[tuple[float, float], ...]
    note: str = ""


@dataclass(frozen=True, eq=False)
class Remeshed:
    """The conjugate field and the field-aligned grid (Sec. 2.2.1) with its plane constraints."""

    field: Any
    remesh: Any
    mesh: QuadMesh
    planes: tuple[PlaneConstraint, ...]


@dataclass(frozen=True, eq=False)
class Solved:
    """An optimisation ended: its result and the quality figures (Sec. 5.2)."""

    result: Result
    planes: tuple[PlaneConstraint, ...]
    report: dict


@dataclass(frozen=True, kw_only=True, eq=False)
class RunRequest:
    """Everything a job needs, copied out of the project (the job never sees the live state)."""

    surface: TriangleSurface
    analysis: Analysis | None = None
    family: PlaneFamily | None = None
    auto_planes: int | None = None  # choose this many planes when family is None
    edge_length: float | None = None
    remesh: bool = False
    mesh: QuadMesh | None = None  # the mesh to optimise when not remeshing
    planes: tuple[PlaneConstraint, ...] = ()
    weights: Weights = field(default_factory=Weights)
    plane_mode: str = "vertical"
    iterations: int = 10
    damping: float = 1e-6
    fixed: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    handles: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    handle_targets: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    optimize: bool = True
    warnings: tuple[FamilyWarning, ...] = ()


# --------------------------------------------------------------------------------- modes


class Mode:
    """A design mode: which λ terms it shows and how it builds the optimisation problem."""

    key = ""
    label = ""
    terms: tuple[str, ...] = WEIGHT_TERMS
    plane_modes: tuple[str, ...] = ("vertical", "free", "horizontal")
    default_weights: Mapping[str, float] = {}

    def check(self, request: RunRequest) -> None:
        """Raise :class:`InputError` for a request this mode cannot run."""

    def plane_constraints(self, mesh: QuadMesh, remeshed, family, plane_mode: str):
        raise NotImplementedError

    def problem(self, request: RunRequest, mesh: QuadMesh, planes) -> Problem:
        raise NotImplementedError

    def report(self, request: RunRequest, result: Result, planes) -> dict:
        raise NotImplementedError


class PQMode(Mode):
    """P+PQ (Sec. 2): planar U-lines in the chosen planes and planar faces (Eqs. 8, 9, 12-15)."""

    key = "pq"
    label = "P+PQ: planar lines and planar quads"
    terms = ("pp", "pq", "fair", "prox", "prox_tan")
    plane_modes = ("vertical", "free")
    default_weights = PQ_WEIGHTS

    def check(self, request: RunRequest) -> None:
        if request.plane_mode not in self.plane_modes:
            raise InputError(
                f"the planes of a P+PQ family come from the quality map of vertical planes; "
                f"choose 'vertical' or 'free', not {request.plane_mode!r} (horizontal planes "
                "belong to the PP+90° and funicular modes, Fig. 19(b))"
            )

    def plane_constraints(self, mesh: QuadMesh, remeshed, family, plane_mode: str):
        """One constraint per plane: the U-line pieces of a section share their plane.

        With a fresh remesh the initial planes are the family's (as solver.rationalize does);
        otherwise the best-fit plane of each U-line group.
        """
        out = []
        u_lines = mesh.families[0]
        groups: dict[int, list[np.ndarray]] = {}
        for pl in u_lines.polylines:
            groups.setdefault(int(pl.index), []).append(pl.vertices)
        plane_index = getattr(getattr(remeshed, "remesh", None), "plane_index", None)
        for j, parts in sorted(groups.items()):
            vertices = np.unique(np.concatenate(parts))
            if vertices.size < 3:
                continue
            normal = offset = None
            if plane_index is not None and family is not None and j < len(plane_index):
                k = int(plane_index[j])
                normal, offset = family.normals[k].copy(), float(family.offsets[k])
            out.append(
                PlaneConstraint(
                    vertices=vertices,
                    orientation=plane_mode,
                    normal=normal,
                    offset=offset,
                    family="U",
                    index=j,
                )
            )
        return tuple(out)

    def problem(self, request: RunRequest, mesh: QuadMesh, planes) -> Problem:
        planes = tuple(dataclasses.replace(p, orientation=request.plane_mode) for p in planes)
        handles = request.handles if request.handles.size else None
        return Problem(
            mesh=mesh,
            weights=request.weights,
            planes=planes,
            reference=(request.surface.vertices, request.surface.faces),
            fixed=request.fixed if request.fixed.size else None,
            handles=handles,
            handle_targets=request.handle_targets if handles is not None else None,
        )

    def report(self, request: RunRequest, result: Result, planes) -> dict:
        return pq_report(request.surface, result, planes, request.warnings)


MODES: dict[str, Mode] = {"pq": PQMode()}


def pq_report(surface: TriangleSurface, result: Result, planes, warnings=()) -> dict:
    """The figures of a P+PQ result (Sec. 5.2): δ_f, δ_P, distance to the reference, faults."""
    v = result.vertices
    faces = result.mesh.faces
    diag = float(surface.bbox_diagonal)
    df = face_planarity(v, faces)
    dp = polyline_planarity(v, [pc.vertices for pc in result.planes])
    dist = distance_to_reference(v, surface.vertices, surface.faces)
    centres = v[faces].mean(axis=1)
    _, _, ref_normals = surface.closest_points(centres)
    cross = np.cross(v[faces[:, 2]] - v[faces[:, 0]], v[faces[:, 3]] - v[faces[:, 1]])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    h = result.mesh.mean_edge_length(v)
    report = {
        "mode": "pq",
        "V": int(result.mesh.n_vertices),
        "F": int(result.mesh.n_faces),
        "planes": len(result.planes),
        "delta_f_max": float(df.max()) if df.size else 0.0,
        "delta_f_mean": float(df.mean()) if df.size else 0.0,
        "delta_P_max": float(dp.max()) if dp.size else 0.0,
        "distance_mean_over_diagonal": float(dist.mean() / diag),
        "distance_max_over_diagonal": float(dist.max() / diag),
        "flipped_faces": int(np.sum(np.einsum("ij,ij->i", cross, ref_normals) <= 0)),
        "degenerate_faces": int(np.sum(area < 1e-6 * h * h)),
        "iterations": int(result.iterations),
        "status": result.status,
        "message": result.message,
        "energies": {k: float(x) for k, x in result.energies.items()},
        "seconds": float(result.seconds),
        "warnings": len(warnings),
    }
    report["meets_tolerances"] = bool(
        report["delta_f_max"] < 1e-3
        and report["delta_P_max"] < 1e-3
        and report["distance_mean_over_diagonal"] < 5e-3
    )
    return report


# ------------------------------------------------------------------------------ the job


def analyse(surface: TriangleSurface) -> Generator[Stage, None, Analysis]:
    """Curvature by jet fitting, the quality map and the asymptotic net (Sec. 2.2.1)."""
    from solver.pq.asymptotic import asymptotic_net
    from solver.pq.curvature import jet_fit_curvature
    from solver.pq.quality import quality_map

    yield Stage("curvature", f"Curvature: jet fitting on {surface.n_faces:,} triangles")
    curvature = jet_fit_curvature(surface)
    yield Stage("quality", "Quality map of vertical planes (200 × 180)")
    quality = quality_map(surface, curvature)
    yield Stage("asymptotic", "Tracing the asymptotic curves")
    asymptotic = asymptotic_net(surface, curvature)
    return Analysis(curvature=curvature, quality=quality, asymptotic=asymptotic)


def auto_family(surface, analysis: Analysis, k: int) -> tuple[PlaneFamily, str]:
    """K vertical planes chosen automatically; when every direction comes close to an
    asymptotic direction, the best family anyway, with a note (the warnings say where)."""
    try:
        family, _ = auto_vertical_family(surface, analysis.curvature, analysis.quality, k)
        return family, ""
    except InputError as exc:
        family, _ = auto_vertical_family(
            surface, analysis.curvature, analysis.quality, k, min_alpha_deg=0.0
        )
        return family, str(exc)


def picks_of_family(family: PlaneFamily, centroid) -> tuple[tuple[float, float], ...]:
    """Picks that stand for a vertical family: its two ends when parallel, else every plane."""
    d, theta = family.d_theta(centroid)
    if np.ptp(theta) < 1e-9 and len(d) >= 2:
        index = [0, len(d) - 1]
    else:
        index = list(range(len(d)))
    return tuple((float(d[i]), float(theta[i])) for i in index)


def run_pipeline(request: RunRequest, mode: Mode) -> Generator[Any, None, Solved | None]:
    """The stages a request asks for; yields Stage, Analysis, FamilyChosen, Remeshed, Progress.

    Returns the :class:`Solved` optimisation, or None when the request does not optimise.
    """
    from solver.pq.field import conjugate_field, plane_parameter
    from solver.pq.remesh import remesh

    surface = request.surface
    analysis = request.analysis
    family = request.family
    choose = family is None and bool(request.auto_planes)
    if request.remesh and family is None and not choose:
        raise InputError("no planes are picked: click on the quality map to add planes")
    if analysis is None and (request.remesh or choose):
        analysis = yield from analyse(surface)
        yield analysis
    if choose:
        yield Stage("planes", f"Choosing {request.auto_planes} vertical planes automatically")
        family, note = auto_family(surface, analysis, request.auto_planes)
        yield FamilyChosen(family, picks_of_family(family, surface.centroid), note)
    mesh, planes = request.mesh, request.planes
    if request.remesh:
        h = request.edge_length or float(surface.bbox_diagonal) / DEFAULT_DIVISIONS
        yield Stage(
            "remesh", f"Conjugate field and field-aligned remeshing (edge length {h:.3g} m)"
        )
        phi = plane_parameter(surface, family.normals, family.offsets)
        cfield = conjugate_field(surface, analysis.curvature, phi)
        rem = remesh(surface, cfield, phi, planes=family, edge_length=h)
        mesh = rem.mesh
        remeshed = Remeshed(field=cfield, remesh=rem, mesh=mesh, planes=())
        planes = mode.plane_constraints(mesh, remeshed, family, request.plane_mode)
        yield dataclasses.replace(remeshed, planes=planes)
    if not request.optimize:
        return None
    if mesh is None:
        raise InputError("there is no quad mesh yet: press Run to remesh the surface")
    request = dataclasses.replace(request, analysis=analysis)
    if not planes:
        planes = mode.plane_constraints(mesh, None, None, request.plane_mode)
    problem = mode.problem(request, mesh, planes)
    yield Stage(
        "optimize",
        f"Optimising {mesh.n_vertices:,} vertices, {len(planes)} planar polylines",
    )
    result = yield from iter_solve(problem, iterations=request.iterations, damping=request.damping)
    if result.status == "diverged":
        raise SolverError(result.message)
    return Solved(result=result, planes=planes, report=mode.report(request, result, planes))


# ------------------------------------------------------------------------------ snapshots


@dataclass(frozen=True, eq=False)
class Snapshot:
    """The undoable part of the project and what was derived from it (for undo/redo)."""

    picks: tuple
    plane_family: Planes | None
    mesh: MeshArrays | None
    fixed: np.ndarray
    handles: dict
    weights: dict
    options: dict
    history: tuple
    family: PlaneFamily | None
    warnings: tuple
    remeshed: Remeshed | None
    stale: bool
    report: dict | None
    modes: dict = field(default_factory=dict)  # ProjectState.modes (its states are not mutated)

    def _project_part(self) -> ProjectState:
        """The part of the snapshot that a project file holds (compared with ProjectState's ==)."""
        return ProjectState(
            picks=list(self.picks),
            plane_family=self.plane_family,
            mesh=self.mesh,
            fixed=self.fixed,
            handles=self.handles,
            weights=self.weights,
            options=self.options,
            history=list(self.history),
            modes=self.modes,
        )

    def same_project(self, other: Snapshot) -> bool:
        return self._project_part() == other._project_part()


def _planes_record(family: PlaneFamily | None) -> Planes | None:
    return None if family is None else Planes(family.normals, family.offsets)


def _warning_dicts(warnings) -> list[dict]:
    return [
        {
            "kind": w.kind,
            "message": w.message,
            "location": np.asarray(w.location, float),
            "plane": int(w.plane),
        }
        for w in warnings
    ]


# ----------------------------------------------------------------------------- controller


class Controller(QObject):
    """Holds the project and orchestrates the stages; see the module docstring.

    Parameters
    ----------
    view : View
    runner : Runner, optional
        The job runner (a new one by default).
    isolation : {"process", "thread"}
        Where a new runner runs the jobs (see :class:`~app.worker.Runner`): a child process
        by default, so the solver never holds the GUI thread's GIL.
    autosave_ms : int
        Autosave interval while there are unsaved changes; 0 switches autosave off.

    Signals
    -------
    analysed()
        The analysis of the surface (quality map, curvature, asymptotic net) arrived.
    solved(dict)
        A committed run ended; its report.
    runFailed(str)
        A run raised; the message shown.
    runStopped()
        A run was stopped (Stop).
    projectChanged(str)
        A project was opened or saved; its path ("" for none).
    busyChanged(bool)
    dirtyChanged(bool)
    """

    analysed = Signal()
    solved = Signal(dict)
    runFailed = Signal(str)
    runStopped = Signal()
    projectChanged = Signal(str)
    busyChanged = Signal(bool)
    dirtyChanged = Signal(bool)

    def __init__(
        self,
        view: View,
        *,
        runner: Runner | None = None,
        isolation: str = "process",
        autosave_ms: int = 60_000,
        parent: QObject | None = None,
    ):
        super().__init__(parent)
        self.view = view
        self.runner = runner if runner is not None else Runner(self, isolation=isolation)
        self.undo_stack = QUndoStack(self)
        self.autosaver = Autosaver()
        self.mode: Mode = MODES["pq"]
        self.state = ProjectState()
        self.path: Path | None = None
        self.surface: TriangleSurface | None = None
        self._job_surface: TriangleSurface | None = None  # a lean copy (no caches) for jobs
        self.analysis: Analysis | None = None
        self.family: PlaneFamily | None = None
        self.warnings: tuple[FamilyWarning, ...] = ()
        self.field = None
        self.remeshed: Remeshed | None = None
        self.report: dict | None = None
        self.stale = True  # the mesh does not follow the current planes / edge length
        self._quad: QuadMesh | None = None  # state.mesh as a QuadMesh (families traced)
        self._action: tuple[str, Snapshot] | None = None
        self._job_mesh: QuadMesh | None = None
        self._job_planes: tuple = ()
        self._last_progress: Progress | None = None
        self._iterations = 10
        self._analysis_failed = False
        self.runner.item.connect(self._on_runner_item)
        self.runner.progress.connect(self._on_runner_progress)
        self.runner.done.connect(self._on_runner_done)
        self.runner.error.connect(self._on_runner_error)
        self.runner.stopped.connect(self._on_runner_stopped)
        self.runner.busyChanged.connect(self._on_runner_busyChanged)
        self.undo_stack.cleanChanged.connect(self._on_stack_cleanChanged)
        self._autosave = QTimer(self)
        self._autosave.setInterval(max(int(autosave_ms), 1))
        self._autosave.timeout.connect(self._on_autosave_timeout)
        if autosave_ms > 0:
            self._autosave.start()

    # ------------------------------------------------------------------ projects

    @property
    def dirty(self) -> bool:
        return not self.undo_stack.isClean()

    def new_project(self) -> None:
        """An empty project (no surface), in the mode chosen now, the panels in their
        initial states."""
        self._replace(
            ProjectState(
                weights=dict(self.mode.default_weights), options={"mode": self.design_mode}
            ),
            None,
        )

    def open_surface(self, path) -> bool:
        """A new project on a surface file (OBJ, PLY, STL, OFF, VTK, VTP)."""
        from app.io.surfaces import load_surface

        try:
            surface = load_surface(path)
        except InputError as exc:
            self.view.show_error("Cannot open the surface", str(exc))
            return False
        self._replace(self._state_for(surface, Path(path).stem), None, surface=surface)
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
            surface = self._surface_of(state)
        except (ProjectError, InputError) as exc:
            self.view.show_error("Cannot open the project", str(exc))
            return False
        self._replace(state, None if as_untitled else Path(path), surface=surface)
        if as_untitled:  # a recovered autosave: unsaved work
            self.undo_stack.resetClean()
            self._on_stack_cleanChanged(False)
        return True

    def recover(self, recovery) -> bool:
        """Open an autosave left by a session that crashed (a :class:`~app.project.Recovery`).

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

    def export_mesh(self, path) -> bool:
        """Write the quad mesh as OBJ (File › Export › Mesh)."""
        from app.io.results import write_quad_obj
        from solver import __version__

        if self.state.mesh is None:
            self.view.show_error("Nothing to export", "There is no quad mesh yet: press Run.")
            return False
        try:
            write_quad_obj(
                path,
                self.state.mesh.vertices,
                self.state.mesh.faces,
                header=f"planarlines {__version__} {self.state.name}",
            )
        except OSError as exc:
            self.view.show_error("Cannot export the mesh", f"{path}: {exc.strerror or exc}")
            return False
        self.view.show_status(f"Exported the mesh to {path}")
        return True

    def export_polylines(self, path) -> bool:
        """Write the polylines with their (best-fit) planes as JSON (File › Export)."""
        from app.io.results import polylines_document, write_json

        if self._quad is None:
            self.view.show_error("Nothing to export", "There is no quad mesh yet: press Run.")
            return False
        mesh = self._quad
        planes = self._job_planes_for_state() or self.mode.plane_constraints(
            mesh, None, None, str(self.state.options.get("plane_mode", "vertical"))
        )
        from solver.core.metrics import best_fit_plane

        normals, offsets = [], []
        for pc in planes:
            normal, offset, _ = best_fit_plane(mesh.vertices[pc.vertices])
            normals.append(normal)
            offsets.append(offset)
        document = polylines_document(
            mesh, planes=planes, plane_normals=np.array(normals), plane_offsets=np.array(offsets)
        )
        try:
            write_json(path, document, compact=True)
        except OSError as exc:
            self.view.show_error("Cannot export the polylines", f"{path}: {exc.strerror or exc}")
            return False
        self.view.show_status(f"Exported the polylines to {path}")
        return True

    def close(self) -> None:
        """Stop the work (wait for the thread) and remove the autosave of a clean close."""
        self._autosave.stop()
        self.runner.shutdown()
        if not self.dirty:
            self.autosaver.discard()

    def _state_for(self, surface: TriangleSurface, name: str) -> ProjectState:
        """A new project on ``surface``: the mode chosen now stays, the panels start afresh."""
        return ProjectState(
            name=name,
            surface=MeshArrays(surface.vertices, surface.faces),
            weights=dict(self.mode.default_weights),
            options={"mode": self.design_mode},
        )

    @staticmethod
    def _surface_of(state: ProjectState) -> TriangleSurface | None:
        if state.surface is None:
            return None
        return TriangleSurface(state.surface.vertices, state.surface.faces, name=state.name)

    def _replace(self, state: ProjectState, path: Path | None, *, surface=None) -> None:
        self.runner.invalidate()
        self._action = None
        self.state = state
        self.path = path
        self.autosaver.discard()
        self.autosaver = Autosaver(path)
        self.surface = surface if surface is not None else self._surface_of(state)
        self._job_surface = (
            None
            if self.surface is None
            else TriangleSurface(self.surface.vertices, self.surface.faces, name=self.surface.name)
        )
        self.analysis = None
        self._analysis_failed = False
        self.field = None
        self.remeshed = None
        self.report = None
        self.mode = MODES.get(state.options.get("mode", "pq"), MODES["pq"])
        self._quad = self._quad_of(state.mesh)
        self.stale = state.mesh is None
        self.family = self._family_of_state()
        self.warnings = ()
        self.undo_stack.clear()
        self.view.clear_analysis()
        self.view.clear_progress()
        self._show_all()
        self.view.set_camera(state.camera)
        self.projectChanged.emit("" if path is None else str(path))
        if self.surface is not None:
            self._start_analysis()

    @staticmethod
    def _quad_of(mesh: MeshArrays | None) -> QuadMesh | None:
        if mesh is None:
            return None
        return QuadMesh(mesh.vertices, mesh.faces, grid_ij=mesh.grid_ij)

    def _family_of_state(self) -> PlaneFamily | None:
        if self.state.plane_family is not None and len(self.state.plane_family):
            try:
                return PlaneFamily(self.state.plane_family.normals, self.state.plane_family.offsets)
            except InputError:
                return None
        if self.state.picks and self.surface is not None:
            try:
                return self._interpolate(self.state.picks)
            except InputError:
                return None
        return None

    # --------------------------------------------------------------------- planes

    def _interpolate(self, picks) -> PlaneFamily | None:
        """The family of vertical planes through the picks (Sec. 2.2.1)."""
        if not picks:
            return None
        surface = self.surface
        centroid = surface.centroid
        p = np.asarray(picks, dtype=np.float64).reshape(-1, 2)
        n = max(int(self.state.options.get("n_planes", 12)), len(np.unique(p, axis=0)), 2)
        d_span = surface_d_span(surface, float(p[0, 1]), centroid=centroid) if len(p) == 1 else None
        return interpolate_vertical(p, n, centroid=centroid, d_span=d_span)

    def missing_picks(self, picks) -> list[str]:
        """Why picks are refused: each pick whose plane misses the surface, by number."""
        problems = []
        if self.surface is None:
            return problems
        for k, (d, theta) in enumerate(picks):
            if not (math.isfinite(d) and math.isfinite(theta)):
                problems.append(f"plane {k + 1} has a non-finite d or θ")
                continue
            lo, hi = surface_d_span(self.surface, float(theta), centroid=self.surface.centroid)
            if not lo < d < hi:
                problems.append(
                    f"plane {k + 1} (d = {d:.3f} m, θ = {math.degrees(theta):.1f}°) misses the "
                    f"surface: at this θ the surface spans d from {lo:.3f} to {hi:.3f} m"
                )
        return problems

    def preview_picks(self, picks) -> None:
        """Show the family through picks being dragged (nothing is committed)."""
        if self.surface is None:
            return
        try:
            family = self._interpolate(list(picks))
        except InputError:
            return
        if family is None:
            self.view.clear_family()
            return
        d, theta = family.d_theta(self.surface.centroid)
        self.view.show_family(family.normals, family.offsets, d=d, theta=theta, live=True)

    def set_picks(self, picks) -> bool:
        """Commit picked planes ``[(d, θ), ...]`` (undoable); refused when a plane misses."""
        picks = [(float(d), float(t)) for d, t in picks]
        if self.surface is None:
            self.view.show_error(
                "No surface", "Open a surface or an example before picking planes."
            )
            self.view.show_picks(list(self.state.picks))
            return False
        problems = self.missing_picks(picks)
        family = None
        if not problems:
            try:
                family = self._interpolate(picks)
            except InputError as exc:
                problems = [str(exc)]
        if problems:
            self.view.show_error(
                "A plane misses the surface",
                "The planes were not changed: " + "; ".join(problems) + ".",
            )
            self.view.show_picks(list(self.state.picks))
            self._show_family()
            return False
        self._begin("Edit planes")
        self._stop_for_edit()
        self.state.picks = picks
        self.family = family
        self.state.plane_family = _planes_record(family)
        self._planes_changed()
        self._end()
        n = len(family) if family is not None else 0
        self.view.show_status(
            f"{len(picks)} picked, {n} planes in the family — press Run (F5) to remesh"
            if picks
            else "No planes picked"
        )
        return True

    def auto_planes(self) -> None:
        """Choose the planes automatically (on the worker) and remesh and solve."""
        if not self._can_run():
            return
        self._begin("Automatic planes")
        self._stop_for_edit()
        self.state.picks = []
        self.state.plane_family = None
        self.family = None
        self._planes_changed()
        self.run(auto=True)

    def _planes_changed(self) -> None:
        """The family changed: new warnings and field; the mesh is stale."""
        self.stale = True
        self._update_warnings()
        self._update_field()
        self.view.show_picks(list(self.state.picks))
        self._show_family()
        self._show_reference()

    def _update_warnings(self) -> None:
        if self.family is None or self.analysis is None:
            self.warnings = ()
        else:
            self.warnings = tuple(check_family(self.surface, self.analysis.curvature, self.family))
        self.view.show_warnings(_warning_dicts(self.warnings))

    def _update_field(self) -> None:
        """The conjugate field of the family (Eq. 1), cheap enough to follow every edit."""
        self.field = None
        if self.family is None or self.analysis is None:
            return
        from solver.pq.field import conjugate_field, plane_parameter

        try:
            phi = plane_parameter(self.surface, self.family.normals, self.family.offsets)
            self.field = conjugate_field(self.surface, self.analysis.curvature, phi)
        except (InputError, ValueError, FloatingPointError):
            self.field = None

    # -------------------------------------------------------------------- options

    def set_weights(self, weights: Mapping[str, float]) -> bool:
        """Commit λ weights (undoable) and re-optimise the current mesh; all zero is refused."""
        weights = {str(k): float(v) for k, v in weights.items()}
        merged = {**self.state.weights, **weights}
        problem = self._weights_problem(merged)
        if problem:
            self.view.show_error("Weights", problem)
            self.view.show_weights(dict(self.state.weights))
            return False
        self._begin("Change weights")
        self.state.weights = merged
        if self._quad is not None and not self.stale:
            self._start_run("run", optimize_only=True)
        else:
            self._end()
        return True

    def preview_weights(self, weights: Mapping[str, float]) -> None:
        """Re-optimise live with weights being dragged (not committed)."""
        merged = {**self.state.weights, **{str(k): float(v) for k, v in weights.items()}}
        if self._quad is None or self.stale or self._weights_problem(merged):
            return
        self._start_run("live", optimize_only=True, weights=merged)

    def _weights_problem(self, weights: Mapping[str, float]) -> str | None:
        used = [k for k in self.mode.terms if k in weights]
        bad = [k for k, v in weights.items() if not (math.isfinite(v) and v >= 0)]
        if bad:
            return f"The weight {bad[0]!r} must be a finite number ≥ 0."
        if all(weights.get(k, 0.0) == 0.0 for k in used):
            return (
                "All weights are zero: there is nothing to optimise. Switch on at least one "
                "term (polyline planarity λ1 and face planarity λ2 are the constraints of P+PQ)."
            )
        return None

    def set_options(self, options: Mapping[str, Any]) -> bool:
        """Commit solver options (iterations, damping, plane_mode, n_planes, edge_length)."""
        options = dict(options)
        new = {**self.state.options, **options}
        try:
            if int(new["iterations"]) < 1:
                raise InputError("at least 1 iteration is needed")
            if not (float(new["damping"]) > 0):
                raise InputError("the damping must be a positive number")
            if int(new["n_planes"]) < 2:
                raise InputError("a plane family needs at least 2 planes")
            if new.get("edge_length") is not None and not float(new["edge_length"]) > 0:
                raise InputError("the edge length must be positive")
        except (InputError, TypeError, ValueError) as exc:
            self.view.show_error("Solver options", str(exc))
            self.view.show_options(dict(self.state.options))
            return False
        if new == self.state.options:
            return True
        self._begin("Change options")
        planes_changed = new["n_planes"] != self.state.options["n_planes"]
        remesh_changed = planes_changed or new.get("edge_length") != self.state.options.get(
            "edge_length"
        )
        self.state.options = new
        if planes_changed and self.state.picks:
            self._stop_for_edit()
            try:
                self.family = self._interpolate(self.state.picks)
            except InputError as exc:
                self.view.show_error("Planes", str(exc))
            self.state.plane_family = _planes_record(self.family)
            self._planes_changed()
        elif remesh_changed:
            self._stop_for_edit()
            self.stale = True
        self._end()
        return True

    def fit_planes_to_edge_length(self) -> None:
        """Set the number of planes so their spacing is about the target edge length."""
        if self.surface is None or not self.state.picks:
            return
        h = self.state.options.get("edge_length") or self.surface.bbox_diagonal / DEFAULT_DIVISIONS
        p = np.asarray(self.state.picks, float).reshape(-1, 2)
        n = spacing_for_edge_length(self.surface, p, float(h), centroid=self.surface.centroid)
        self.set_options({"n_planes": max(int(n), 2)})
        self.view.show_options(dict(self.state.options))

    # ------------------------------------------------------------- the panel modes

    @property
    def design_mode(self) -> str:
        """The design mode chosen (``options["mode"]``): ``"pq"``, ``"funicular"`` or ``"pp90"``."""
        return str(self.state.options.get("mode", "pq"))

    def set_design_mode(self, key: str) -> None:
        """The designer chose another mode (the window's mode box): one undoable step.

        Switches in a row merge into one step, which disappears when they come back to
        where they started, so looking at another mode and back leaves the project clean.
        """
        if key not in DESIGN_MODES:
            raise ValueError(f"unknown mode {key!r} (known: {', '.join(DESIGN_MODES)})")
        if key == self.design_mode:
            return
        labels = {"pq": "P+PQ", "funicular": "funicular", "pp90": "PP+90°"}
        self._push_side_step(
            f"Switch to the {labels[key]} mode", design_mode=key, merge=MODE_SWITCH_ID
        )

    def record_mode_state(self, key: str, state: Mapping[str, Any], text: str) -> bool:
        """A panel mode's design changed (one completed step of the designer's): record it.

        ``state`` is the panel's ``mode_state()``; it is copied.  The step is undoable
        (undo gives the panel its previous state through :meth:`View.show_mode_states`),
        makes the project dirty and is autosaved.  False when nothing changed.
        """
        if key not in PANEL_MODES:
            raise ValueError(f"mode {key!r} has no panel (known: {', '.join(PANEL_MODES)})")
        state = mode_state(state, f"modes.{key}")
        if key in self.state.modes and same_mode_states(self.state.modes[key], state):
            return False
        self._push_side_step(text, modes={**self.state.modes, key: state})
        return True

    # --------------------------------------------------------- fixed vertices, handles

    def toggle_fixed(self, index: int) -> None:
        """Fix a vertex of the quad mesh, or free it (Figs. 19-20; pink in the view)."""
        if self._quad is None or not 0 <= index < self._quad.n_vertices:
            return
        fixed = set(self.state.fixed.tolist())
        was = index in fixed
        self._begin(f"{'Free' if was else 'Fix'} vertex {index}")
        fixed.symmetric_difference_update({int(index)})
        self.state.fixed = np.array(sorted(fixed), dtype=np.int64)
        self._show_fixed()
        self._end()
        self.view.show_status(f"Vertex {index} {'freed' if was else 'fixed'} ({len(fixed)} fixed)")

    def toggle_handle(self, index: int) -> None:
        """Make a vertex a handle (yellow: drag it and the mesh follows) or drop the handle."""
        if self._quad is None or not 0 <= index < self._quad.n_vertices:
            return
        handles = dict(self.state.handles)
        was = index in handles
        self._begin(f"{'Remove' if was else 'Add'} handle {index}")
        if was:
            del handles[index]
        else:
            handles[int(index)] = self.state.mesh.vertices[index].copy()
        self.state.handles = handles
        self.view.show_handles(dict(self.state.handles))
        self._end()
        self.view.show_status(
            f"Handle {'removed from' if was else 'added at'} vertex {index}: drag the yellow "
            "sphere and the mesh follows"
            if not was
            else f"Handle removed from vertex {index}"
        )

    def clear_constraints(self) -> None:
        """Free every fixed vertex and drop every handle."""
        if not len(self.state.fixed) and not self.state.handles:
            return
        self._begin("Clear fixed vertices and handles")
        self.state.fixed = np.zeros(0, np.int64)
        self.state.handles = {}
        self._show_fixed()
        self.view.show_handles({})
        self._end()

    def drag_handle(self, index: int, position) -> None:
        """A handle is being dragged: re-optimise live toward it (Figs. 19-20)."""
        if index not in self.state.handles or self._quad is None:
            return
        handles = dict(self.state.handles)
        handles[int(index)] = np.asarray(position, dtype=np.float64).reshape(3)
        self._start_run("live", optimize_only=True, handles=handles)

    def release_handle(self, index: int, position) -> None:
        """A handle drag ended: commit its target and optimise (one undoable step)."""
        if index not in self.state.handles or self._quad is None:
            return
        self._begin(f"Move handle {index}")
        handles = dict(self.state.handles)
        handles[int(index)] = np.asarray(position, dtype=np.float64).reshape(3)
        self.state.handles = handles
        if not self.stale:
            self._start_run("run", optimize_only=True)
        else:
            self._end()

    # ------------------------------------------------------------------------ runs

    def _can_run(self) -> bool:
        if self.surface is None:
            self.view.show_error("Nothing to run", "Open a surface, an example or a project first.")
            return False
        return True

    def run(self, *, auto: bool = False, remesh: bool = False) -> bool:
        """Run what the project needs: planes (auto when none), remesh when stale, optimise."""
        if not self._can_run():
            return False
        problem = self._weights_problem(self.state.weights)
        if problem:
            self.view.show_error("Weights", problem)
            return False
        remesh = remesh or self.stale or self._quad is None
        if self.family is None and remesh:
            auto = True  # no planes picked: choose them automatically (the --auto of the CLI)
        self._begin("Remesh and optimise" if remesh else "Optimise")
        return self._start_run("run", remesh=remesh, auto=auto)

    def remesh(self) -> bool:
        """Remesh from the planes and optimise, dropping the current mesh's edits."""
        return self.run(remesh=True)

    def stop(self) -> None:
        """Stop the running job after the iteration in progress."""
        if self.runner.cancel():
            self.view.show_status("Stopping…")

    def _request(self, **overrides) -> RunRequest:
        s = self.state
        handles = overrides.pop("handles", s.handles)
        keys = np.array(sorted(handles), dtype=np.int64)
        targets = (
            np.array([handles[k] for k in keys], dtype=np.float64).reshape(-1, 3)
            if keys.size
            else np.zeros((0, 3))
        )
        weights = overrides.pop("weights", s.weights)
        w = {k: float(weights.get(k, 0.0)) for k in WEIGHT_TERMS}
        for k in WEIGHT_TERMS:
            if k not in self.mode.terms:
                w[k] = 0.0
        return RunRequest(
            surface=self._job_surface,
            analysis=self.analysis,
            family=self.family,
            edge_length=s.options.get("edge_length"),
            mesh=self._quad,
            planes=self._job_planes_for_state(),
            weights=Weights.from_dict(w),
            plane_mode=str(s.options.get("plane_mode", "vertical")),
            iterations=int(s.options.get("iterations", 10)),
            damping=float(s.options.get("damping", 1e-6)),
            fixed=np.asarray(s.fixed, dtype=np.int64),
            handles=keys,
            handle_targets=targets,
            warnings=self.warnings,
            **overrides,
        )

    def _job_planes_for_state(self) -> tuple:
        if self._quad is None:
            return ()
        if (
            self.remeshed is not None
            and self.remeshed.mesh.n_faces == self._quad.n_faces
            and (np.array_equal(self.remeshed.mesh.faces, self._quad.faces))
        ):
            return self.remeshed.planes
        return ()

    def _start_run(
        self,
        kind: str,
        *,
        optimize_only: bool = False,
        remesh: bool = False,
        auto: bool = False,
        **overrides,
    ) -> bool:
        if optimize_only:
            request = self._request(**overrides)
        else:
            request = self._request(
                remesh=remesh,
                auto_planes=int(self.state.options.get("n_planes", 12)) if auto else None,
                **overrides,
            )
            if auto:
                request = dataclasses.replace(request, family=None)
        try:
            self.mode.check(request)
        except InputError as exc:
            self.view.show_error("Cannot run", str(exc))
            self._end()
            return False
        self._job_mesh = None if request.remesh else request.mesh
        self._job_planes = request.planes
        self._last_progress = None
        self._iterations = request.iterations
        self.runner.start(kind, functools.partial(run_pipeline, request, self.mode))
        if kind == "run":
            self.view.clear_progress()
        self.view.set_running(True)
        return True

    def _start_analysis(self) -> None:
        if self.runner.is_shut_down():  # a job's last signal arrived after the window closed
            return
        self.runner.start("analysis", functools.partial(analyse, self._job_surface))

    def _stop_for_edit(self) -> None:
        """An edit changes what a running job computes: drop that job."""
        if self.runner.is_busy() and self.runner.kind != "analysis":
            self.runner.invalidate()
            self.view.set_running(False)
            self._after_job()

    # -------------------------------------------------------------- job callbacks

    @Slot(str, object)
    def _on_runner_item(self, kind: str, item) -> None:
        if isinstance(item, Stage):
            self.view.show_stage(item.message)
        elif isinstance(item, Analysis):
            self._apply_analysis(item)
        elif isinstance(item, FamilyChosen):
            self.family = item.family
            self.state.picks = list(item.picks)
            self.state.plane_family = _planes_record(item.family)
            self._planes_changed()
            if item.note:
                self.view.show_status("Automatic planes: " + item.note)
        elif isinstance(item, Remeshed):
            self.remeshed = item
            self.field = item.field
            self.stale = False
            self.state.mesh = MeshArrays(
                item.mesh.vertices, item.mesh.faces, grid_ij=item.mesh.grid_ij
            )
            self._quad = item.mesh
            self._job_mesh = item.mesh
            self._job_planes = item.planes
            had_edits = len(self.state.fixed) > 0 or bool(self.state.handles)
            self.state.fixed = np.zeros(0, np.int64)  # their indices belonged to the old grid
            self.state.handles = {}
            self.report = None
            self._show_mesh()
            if had_edits:
                self._show_fixed()
                self.view.show_handles({})

    def _apply_analysis(self, analysis: Analysis) -> None:
        self.analysis = analysis
        q = analysis.quality
        self.view.show_quality_map(q.d, q.theta, q.values)
        net = analysis.asymptotic
        self.view.show_asymptotic(list(net.first), list(net.second))
        if self.family is None and self.state.picks:
            self.family = self._family_of_state()
        self._update_warnings()
        self._update_field()
        self._show_reference()
        self._show_family()
        self.analysed.emit()

    @Slot(str, object)
    def _on_runner_progress(self, kind: str, progress) -> None:
        if not isinstance(progress, Progress):
            return
        self._last_progress = progress
        mesh = self._job_mesh
        if mesh is not None and progress.vertices.shape == mesh.vertices.shape:
            self._show_mesh(vertices=progress.vertices, mesh=mesh, live=True)
        self.view.show_progress(progress.iteration, self._iterations, dict(progress.energies))

    @Slot(str, object)
    def _on_runner_done(self, kind: str, result) -> None:
        if kind == "analysis":
            if isinstance(result, Analysis) and self.analysis is None:
                self._apply_analysis(result)
        elif isinstance(result, Solved):
            if kind == "run":
                self._commit_result(result)
                self.view.show_history(list(result.result.history))
                self._end()
                self.view.show_status(_report_line(result.report))
                self.solved.emit(dict(result.report))
            else:
                self.view.show_report(result.report)
        else:
            self._end()
        self._after_job()

    def _commit_result(self, solved: Solved) -> None:
        res = solved.result
        self.state.mesh = MeshArrays(res.vertices, res.mesh.faces, grid_ij=res.mesh.grid_ij)
        self._quad = res.mesh
        self.stale = False
        self.report = dict(solved.report)
        entry = {k: v for k, v in solved.report.items() if k != "energies"}
        entry["energies"] = dict(solved.report.get("energies", {}))
        entry["weights"] = dict(self.state.weights)
        self.state.history = [*self.state.history, entry][-50:]
        self._show_mesh()
        self._show_fixed()
        self.view.show_handles(dict(self.state.handles))
        self.view.show_report(self.report)

    @Slot(str, object)
    def _on_runner_error(self, kind: str, failure: Failure) -> None:
        exc = failure.error
        if kind == "analysis":
            self._analysis_failed = True  # do not retry it after every job
        if isinstance(exc, InputError):
            title, message = "Cannot run", str(exc)
        elif isinstance(exc, SolverError):
            title, message = "The solver failed", str(exc)
        else:
            log.error("internal error in the %s job:\n%s", kind, failure.traceback)
            title = "Internal error"
            message = f"{type(exc).__name__}: {exc} (the details are in the log)"
        self._show_mesh()
        self.view.show_error(title, message)
        self._end()
        self.runFailed.emit(message)
        self._after_job()

    @Slot(str)
    def _on_runner_stopped(self, kind: str) -> None:
        progress, mesh = self._last_progress, self._job_mesh
        if (
            kind == "run"
            and progress is not None
            and mesh is not None
            and (progress.vertices.shape == mesh.vertices.shape)
        ):
            # keep the last accepted iterate: a consistent mesh of the same topology
            self.state.mesh = MeshArrays(progress.vertices, mesh.faces, grid_ij=mesh.grid_ij)
            self._quad = mesh.with_vertices(progress.vertices)
            self.state.history = [
                *self.state.history,
                {"mode": self.mode.key, "status": "cancelled", "iterations": progress.iteration},
            ][-50:]
            message = (
                f"Stopped after iteration {progress.iteration}: the mesh of that iteration is kept"
            )
        else:
            message = "Stopped"
        self._show_mesh()
        self._end()
        self.view.show_status(message)
        self.runStopped.emit()
        self._after_job()

    @Slot(bool)
    def _on_runner_busyChanged(self, busy: bool) -> None:  # noqa: N802
        if not busy:
            self.view.set_running(False)
            self._after_job()
        self.busyChanged.emit(busy)

    def _after_job(self) -> None:
        """A job ended; if it pre-empted the analysis, start the analysis again."""
        self._last_progress = None
        if not self.runner.has_pending():
            self.view.set_running(False)
            if self.analysis is None and self.surface is not None and not self._analysis_failed:
                self._start_analysis()

    # ----------------------------------------------------------------------- undo

    def snapshot(self) -> Snapshot:
        s = self.state
        return Snapshot(
            picks=tuple(s.picks),
            plane_family=s.plane_family,
            mesh=s.mesh,
            fixed=s.fixed.copy(),
            handles={k: v.copy() for k, v in s.handles.items()},
            weights=dict(s.weights),
            options=dict(s.options),
            history=tuple(s.history),
            family=self.family,
            warnings=self.warnings,
            remeshed=self.remeshed,
            stale=self.stale,
            report=self.report,
            modes=dict(s.modes),
        )

    def restore(self, snap: Snapshot) -> None:
        """Put the project back as it was at ``snap`` (undo/redo)."""
        self.runner.invalidate()
        self.view.set_running(False)
        s = self.state
        s.picks = list(snap.picks)
        s.plane_family = snap.plane_family
        s.mesh = snap.mesh
        s.fixed = snap.fixed.copy()
        s.handles = {k: v.copy() for k, v in snap.handles.items()}
        s.weights = dict(snap.weights)
        s.options = dict(snap.options)
        s.history = list(snap.history)
        s.modes = dict(snap.modes)
        self.family = snap.family
        self.warnings = snap.warnings
        self.remeshed = snap.remeshed
        self.stale = snap.stale
        self.report = snap.report
        self._quad = self._quad_of(snap.mesh)
        self._update_field()
        self._show_all()
        self._after_job()

    def undo(self) -> None:
        self._end()  # a run in progress ends here, so undo takes back the whole of it
        self.undo_stack.undo()

    def redo(self) -> None:
        self._end()
        self.undo_stack.redo()

    def _begin(self, text: str) -> None:
        """Start an undoable step (a step still open, e.g. a run, absorbs this one)."""
        if self._action is None:
            self._action = (text, self.snapshot())
        else:
            self._action = (text, self._action[1])

    def _push_side_step(self, text: str, *, modes=None, design_mode=None, merge: int = -1):
        """Record an edit of the panel modes' part of the project as one undoable step.

        While a P+PQ step is open (a run), this step is taken relative to the project before
        it, and that step's "before" takes the new value: undoing the run does not undo this
        edit, and undoing this edit does not bring back half of the run.
        """
        base = self.snapshot() if self._action is None else self._action[1]
        if modes is not None:
            self.state.modes = modes
        if design_mode is not None:
            self.state.options = {**self.state.options, "mode": design_mode}
        after = dataclasses.replace(
            base,
            modes=dict(self.state.modes),
            options={**base.options, "mode": self.design_mode},
        )
        if self._action is not None:
            self._action = (self._action[0], after)
        if not base.same_project(after):
            self.undo_stack.push(SnapshotCommand(self, text, base, after, merge_id=merge))

    def _end(self) -> None:
        if self._action is None:
            return
        text, before = self._action
        self._action = None
        after = self.snapshot()
        if not before.same_project(after):
            self.undo_stack.push(SnapshotCommand(self, text, before, after))

    # --------------------------------------------------------------------- showing

    def _show_title(self) -> None:
        self.view.show_project(
            self.state.name, None if self.path is None else str(self.path), self.dirty
        )

    def _show_all(self) -> None:
        self._show_title()
        self.view.show_mode(self.mode.key, self.mode.terms)
        self.view.show_mode_states(dict(self.state.modes))
        self.view.show_design_mode(self.design_mode)
        self.view.show_weights(dict(self.state.weights))
        self.view.show_options(dict(self.state.options))
        self._show_reference()
        if self.analysis is not None:
            q = self.analysis.quality
            self.view.show_quality_map(q.d, q.theta, q.values)
        self.view.show_picks(list(self.state.picks))
        self._show_family()
        self.view.show_warnings(_warning_dicts(self.warnings))
        self._show_mesh()
        self._show_fixed()
        self.view.show_handles(dict(self.state.handles))
        self.view.show_report(self.report)

    def _show_reference(self) -> None:
        if self.surface is None:
            self.view.clear_reference()
            return
        gaussian = None if self.analysis is None else self.analysis.curvature.gaussian
        alpha = None if self.field is None else self.field.alpha
        self.view.show_reference(
            self.surface.vertices, self.surface.faces, gaussian=gaussian, alpha=alpha
        )
        if self.field is not None:
            length = 0.8 * math.sqrt(max(float(np.mean(self.surface.face_areas)), 1e-12)) * 2.0
            self.view.show_field(
                self.surface.barycenters, self.field.t1, self.field.t2, length=length
            )

    def _show_family(self) -> None:
        family = self.family
        if family is None or self.surface is None:
            self.view.clear_family()
            return
        d = theta = None
        if family.vertical:
            d, theta = family.d_theta(self.surface.centroid)
        self.view.show_family(family.normals, family.offsets, d=d, theta=theta)

    def _show_mesh(self, *, vertices=None, mesh: QuadMesh | None = None, live: bool = False):
        mesh = mesh if mesh is not None else self._quad
        if mesh is None:
            self.view.clear_mesh()
            self.view.set_pickable(None)
            return
        v = mesh.vertices if vertices is None else vertices
        u_lines = mesh.families[0].polylines
        self.view.show_mesh(
            v,
            mesh.faces,
            face_planarity(v, mesh.faces),
            [pl.vertices for pl in u_lines],
            [int(pl.index) for pl in u_lines],
            live=live,
        )
        if not live:
            self.view.set_pickable(v)

    def _show_fixed(self) -> None:
        if self.state.mesh is None or not len(self.state.fixed):
            self.view.show_fixed(np.zeros((0, 3)))
            return
        self.view.show_fixed(self.state.mesh.vertices[self.state.fixed])

    # --------------------------------------------------------------------- slots

    @Slot(bool)
    def _on_stack_cleanChanged(self, clean: bool) -> None:  # noqa: N802
        self._show_title()
        self.dirtyChanged.emit(not clean)

    @Slot()
    def _on_autosave_timeout(self) -> None:
        self.autosave()

    def autosave(self) -> Path | None:
        """Write the autosave now when there are unsaved changes; its path (None when clean)."""
        if not self.dirty or (self.surface is None and not self.state.modes):
            return None  # (a project with neither a surface nor a panel's design is empty)
        try:
            return self.autosaver.save(self.state)
        except (ProjectError, OSError) as exc:
            self.view.show_status(f"Autosave failed: {exc}")
            return None


def _report_line(report: Mapping) -> str:
    status = {"converged": "converged", "max_iterations": "done", "cancelled": "stopped"}.get(
        report.get("status", ""), report.get("status", "")
    )
    return (
        f"Optimised ({status}, {report.get('iterations', 0)} iterations): {report['V']:,} "
        f"vertices, δ_f max {report['delta_f_max']:.1e}, δ_P max {report['delta_P_max']:.1e}, "
        f"mean distance {100 * report['distance_mean_over_diagonal']:.2f} % of the diagonal"
    )


def default_config_path() -> Path:
    """The ini file of the window's settings (recent files, geometry)."""
    from app.project.autosave import config_dir

    return config_dir() / "planarlines.ini"
