"""The P+PQ mode's controller (paper Section 2): picks, planes, runs, fixed vertices, handles.

The controller owns what the P+PQ part of the project determines — the surface, its curvature,
quality map and asymptotic net, the plane family and its warnings, the conjugate field, the
remeshed grid — and talks to the window only through :class:`~app.gui.pq.view.PQView`, so it
is tested with ``MagicMock(spec=PQView)``.  The project's own fields (picks, plane family,
mesh, fixed vertices, handles, weights, options, history) live in the session's state; each
edit is an undoable step of the :class:`~app.gui.session.Session`.

Heavy work runs as :class:`~app.jobs.pq.PQJob` s on the controller's
:class:`~app.gui.worker.Runner` (a child process), all through the one P+PQ pipeline
(:func:`solver.pq.pipeline.iter_rationalize`), the one ``planarlines rationalize`` runs:

``analysis``  jet-fitted curvature, the (d, θ) quality map and the asymptotic net
              (Sec. 2.2.1, Fig. 7(a-c)), started whenever a surface is opened;
``run``       what a Run needs — the analysis if missing, the planes (automatic when none
              are picked), the conjugate field and field-aligned remesh (when the planes or
              the edge length changed), then the optimisation of Sec. 5 — committed to the
              project as one undoable step;
``live``      a preview optimisation while a weight slider or a handle is dragged (never
              committed; each drag event restarts it, stale results are dropped).

Optimisations start from the project's current mesh (so fixed vertices stay where the
designer saw them); a Run remeshes only when the mesh is stale.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from PySide6.QtCore import Signal, Slot

from app.gui.modes import ModeController, failure_message
from app.gui.worker import Failure
from app.jobs.pq import PQJob, Solved
from app.project.state import WEIGHT_TERMS, MeshArrays, Planes
from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.metrics import face_planarity
from solver.core.planes import PlaneFamily, surface_d_span
from solver.core.problem import PlaneConstraint, Progress, Weights
from solver.core.stages import Stage
from solver.core.surface import TriangleSurface
from solver.pq.field import conjugate_field, plane_parameter
from solver.pq.pipeline import (
    DEFAULT_DIVISIONS,
    Analysis,
    FamilyChosen,
    Given,
    PlaneSpec,
    RationalizeOptions,
    Remeshed,
    family_from_picks,
    plane_constraints_of,
)
from solver.pq.plane_choice import FamilyWarning, check_family, spacing_for_edge_length

__all__ = ["TERMS", "PQController", "picks_of_family", "report_line"]

log = logging.getLogger("planarlines")

# the λ terms of a P+PQ run (Eqs. 8, 9, 12-15)
TERMS = ("pp", "pq", "fair", "prox", "prox_tan")
HISTORY_LENGTH = 50  # solver reports kept in the project


@dataclass(frozen=True, eq=False)
class _Derived:
    """What the controller derived from the project, kept with an undo step."""

    family: PlaneFamily | None
    warnings: tuple[FamilyWarning, ...]
    remeshed: Remeshed | None
    stale: bool
    report: dict | None


def picks_of_family(family: PlaneFamily, centroid) -> tuple[tuple[float, float], ...]:
    """Picks that stand for a vertical family: its two ends when parallel, else every plane."""
    d, theta = family.d_theta(centroid)
    if np.ptp(theta) < 1e-9 and len(d) >= 2:
        index = [0, len(d) - 1]
    else:
        index = list(range(len(d)))
    return tuple((float(d[i]), float(theta[i])) for i in index)


def report_line(report: Mapping) -> str:
    """One line of a run's figures for the status bar."""
    status = {"converged": "converged", "max_iterations": "done", "cancelled": "stopped"}.get(
        report.get("status", ""), report.get("status", "")
    )
    return (
        f"Optimised ({status}, {report.get('iterations', 0)} iterations): {report['V']:,} "
        f"vertices, δ_f max {report['delta_f_max']:.1e}, δ_P max "
        f"{report['delta_P_constrained_max']:.1e}, mean distance "
        f"{100 * report['distance_mean_over_diagonal']:.2f} % of the diagonal"
    )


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


def _quad_of(mesh: MeshArrays | None) -> QuadMesh | None:
    if mesh is None:
        return None
    return QuadMesh(mesh.vertices, mesh.faces, grid_ij=mesh.grid_ij)


class PQController(ModeController):
    """P+PQ: see the module docstring.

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
    busyChanged(bool)
    """

    key = "pq"
    analysed = Signal()
    solved = Signal(dict)
    runStopped = Signal()
    busyChanged = Signal(bool)

    def __init__(self, session, view, **kwargs):
        super().__init__(session, view, **kwargs)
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
        self._job_mesh: QuadMesh | None = None
        self._last_progress: Progress | None = None
        self._iterations = 10
        self._analysis_failed = False
        self.runner.item.connect(self._on_runner_item)
        self.runner.progress.connect(self._on_runner_progress)
        self.runner.done.connect(self._on_runner_done)
        self.runner.error.connect(self._on_runner_error)
        self.runner.stopped.connect(self._on_runner_stopped)
        self.runner.busyChanged.connect(self._on_runner_busyChanged)

    @property
    def state(self):
        """The project's state (the session's)."""
        return self.session.state

    # ------------------------------------------------------------------- the session

    def project_replaced(self) -> None:
        self.runner.invalidate()
        state = self.state
        self.surface = self.session.surface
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
        self._quad = _quad_of(state.mesh)
        self.stale = state.mesh is None
        self.family = self._family_of_state()
        self.warnings = ()
        self.view.clear_analysis()
        self.view.clear_progress()
        self._show_all()
        if self.surface is not None:
            self._start_analysis()

    def capture(self) -> _Derived:
        return _Derived(self.family, self.warnings, self.remeshed, self.stale, self.report)

    def restore(self, captured: _Derived | None) -> None:
        self.runner.invalidate()
        self.view.set_running(False)
        if captured is None:
            captured = _Derived(self._family_of_state(), (), None, True, None)
        self.family = captured.family
        self.warnings = captured.warnings
        self.remeshed = captured.remeshed
        self.stale = captured.stale
        self.report = captured.report
        self._quad = _quad_of(self.state.mesh)
        self._update_field()
        self._show_all()
        self._after_job()

    def export(self, what: str, path) -> bool:
        """File › Export: the quad mesh as OBJ, or its polylines with their (best-fit) planes."""
        from app.io.results import polylines_document, write_json, write_quad_obj
        from solver import __version__
        from solver.core.metrics import best_fit_plane

        if self._quad is None:
            self.view.show_error("Nothing to export", "There is no quad mesh yet: press Run.")
            return False
        try:
            if what == "mesh":
                write_quad_obj(
                    path,
                    self.state.mesh.vertices,
                    self.state.mesh.faces,
                    header=f"planarlines {__version__} {self.state.name}",
                )
            elif what == "polylines":
                mesh = self._quad
                planes = self._job_planes_for_state() or plane_constraints_of(
                    mesh, str(self.state.options.get("plane_mode", "vertical"))
                )
                fits = [best_fit_plane(mesh.vertices[pc.vertices]) for pc in planes]
                document = polylines_document(
                    mesh,
                    planes=planes,
                    plane_normals=np.array([f[0] for f in fits]),
                    plane_offsets=np.array([f[1] for f in fits]),
                )
                write_json(path, document, compact=True)
            else:
                return super().export(what, path)
        except OSError as exc:
            self.view.show_error(f"Cannot export the {what}", f"{path}: {exc.strerror or exc}")
            return False
        self.view.show_status(f"Exported the {what} to {path}")
        return True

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
        n = int(self.state.options.get("n_planes", 12))
        return family_from_picks(self.surface, picks, n_planes=n, edge_length=self._edge_length())

    def _edge_length(self) -> float:
        h = self.state.options.get("edge_length")
        return float(h) if h else float(self.surface.bbox_diagonal) / DEFAULT_DIVISIONS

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
        self.session.begin("Edit planes")
        self._stop_for_edit()
        self.state.picks = picks
        self.family = family
        self.state.plane_family = _planes_record(family)
        self._planes_changed()
        self.session.end()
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
        self.session.begin("Automatic planes")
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
        self.session.begin("Change weights")
        self.state.weights = merged
        if self._quad is not None and not self.stale:
            self._start_run("run", optimize_only=True)
        else:
            self.session.end()
        return True

    def preview_weights(self, weights: Mapping[str, float]) -> None:
        """Re-optimise live with weights being dragged (not committed)."""
        merged = {**self.state.weights, **{str(k): float(v) for k, v in weights.items()}}
        if self._quad is None or self.stale or self._weights_problem(merged):
            return
        self._start_run("live", optimize_only=True, weights=merged)

    @staticmethod
    def _weights_problem(weights: Mapping[str, float]) -> str | None:
        used = [k for k in TERMS if k in weights]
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
        self.session.begin("Change options")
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
        self.session.end()
        return True

    def fit_planes_to_edge_length(self) -> None:
        """Set the number of planes so their spacing is about the target edge length."""
        if self.surface is None or not self.state.picks:
            return
        p = np.asarray(self.state.picks, float).reshape(-1, 2)
        n = spacing_for_edge_length(
            self.surface, p, self._edge_length(), centroid=self.surface.centroid
        )
        self.set_options({"n_planes": max(int(n), 2)})
        self.view.show_options(dict(self.state.options))

    # --------------------------------------------------------- fixed vertices, handles

    def toggle_fixed(self, index: int) -> None:
        """Fix a vertex of the quad mesh, or free it (Figs. 19-20; pink in the view)."""
        if self._quad is None or not 0 <= index < self._quad.n_vertices:
            return
        fixed = set(self.state.fixed.tolist())
        was = index in fixed
        self.session.begin(f"{'Free' if was else 'Fix'} vertex {index}")
        fixed.symmetric_difference_update({int(index)})
        self.state.fixed = np.array(sorted(fixed), dtype=np.int64)
        self._show_fixed()
        self.session.end()
        self.view.show_status(f"Vertex {index} {'freed' if was else 'fixed'} ({len(fixed)} fixed)")

    def toggle_handle(self, index: int) -> None:
        """Make a vertex a handle (yellow: drag it and the mesh follows) or drop the handle."""
        if self._quad is None or not 0 <= index < self._quad.n_vertices:
            return
        handles = dict(self.state.handles)
        was = index in handles
        self.session.begin(f"{'Remove' if was else 'Add'} handle {index}")
        if was:
            del handles[index]
        else:
            handles[int(index)] = self.state.mesh.vertices[index].copy()
        self.state.handles = handles
        self.view.show_handles(dict(self.state.handles))
        self.session.end()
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
        self.session.begin("Clear fixed vertices and handles")
        self.state.fixed = np.zeros(0, np.int64)
        self.state.handles = {}
        self._show_fixed()
        self.view.show_handles({})
        self.session.end()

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
        self.session.begin(f"Move handle {index}")
        handles = dict(self.state.handles)
        handles[int(index)] = np.asarray(position, dtype=np.float64).reshape(3)
        self.state.handles = handles
        if not self.stale:
            self._start_run("run", optimize_only=True)
        else:
            self.session.end()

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
        self.session.begin("Remesh and optimise" if remesh else "Optimise")
        return self._start_run("run", remesh=remesh, auto=auto)

    def remesh(self) -> bool:
        """Remesh from the planes and optimise, dropping the current mesh's edits."""
        return self.run(remesh=True)

    def _options(self, weights: Mapping[str, float], *, auto: bool) -> RationalizeOptions:
        """The run's options, from the project (the same record the command builds)."""
        s = self.state.options
        w = {k: (float(weights.get(k, 0.0)) if k in TERMS else 0.0) for k in WEIGHT_TERMS}
        return RationalizeOptions(
            planes=PlaneSpec(auto=int(s.get("n_planes", 12))) if auto else None,
            edge_length=s.get("edge_length"),
            weights=Weights.from_dict(w),
            plane_mode=str(s.get("plane_mode", "vertical")),
            iterations=int(s.get("iterations", 10)),
            damping=float(s.get("damping", 1e-6)),
            asymptotic=True,
            best_effort_auto=True,
        )

    def _given(self, handles: Mapping[int, np.ndarray], *, remesh: bool, auto: bool) -> Given:
        keys = np.array(sorted(handles), dtype=np.int64)
        targets = (
            np.array([handles[k] for k in keys], dtype=np.float64).reshape(-1, 3)
            if keys.size
            else np.zeros((0, 3))
        )
        return Given(
            analysis=self.analysis,
            family=None if auto else self.family,
            mesh=None if remesh else self._quad,
            planes=() if remesh else self._job_planes_for_state(),
            fixed=np.asarray(self.state.fixed, dtype=np.int64),
            handles=keys,
            handle_targets=targets,
        )

    def _job_planes_for_state(self) -> tuple[PlaneConstraint, ...]:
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
        weights: Mapping[str, float] | None = None,
        handles: Mapping[int, np.ndarray] | None = None,
    ) -> bool:
        if optimize_only:
            remesh = auto = False
        try:
            options = self._options(self.state.weights if weights is None else weights, auto=auto)
        except InputError as exc:
            self.view.show_error("Cannot run", str(exc))
            self.session.end()
            return False
        given = self._given(
            self.state.handles if handles is None else handles, remesh=remesh, auto=auto
        )
        self._job_mesh = given.mesh
        self._last_progress = None
        self._iterations = options.iterations
        self.runner.start(kind, PQJob(surface=self._job_surface, options=options, given=given))
        if kind == "run":
            self.view.clear_progress()
        self.view.set_running(True)
        return True

    def _start_analysis(self) -> None:
        if self.runner.is_shut_down():  # a job's last signal arrived after the window closed
            return
        options = RationalizeOptions(asymptotic=True)
        self.runner.start(
            "analysis", PQJob(surface=self._job_surface, options=options, analyse_only=True)
        )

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
            self.state.picks = list(picks_of_family(item.family, self.surface.centroid))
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
        if net is not None:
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
                self.session.end()
                self.view.show_status(report_line(result.report))
                self.solved.emit(dict(result.report))
            else:
                self.view.show_report(result.report)
        else:
            self.session.end()
        self._after_job()

    def _commit_result(self, solved: Solved) -> None:
        res = solved.result
        self.state.mesh = MeshArrays(res.vertices, res.mesh.faces, grid_ij=res.mesh.grid_ij)
        self._quad = res.mesh
        self.stale = False
        self.report = dict(solved.report)
        entry = {
            k: v for k, v in solved.report.items() if k not in ("energies", "planes", "warnings")
        }
        entry["energies"] = dict(solved.report.get("energies", {}))
        entry["n_planes"] = len(solved.report.get("planes", []))
        entry["n_warnings"] = len(solved.report.get("warnings", []))
        entry["weights"] = dict(self.state.weights)
        self.state.history = [*self.state.history, entry][-HISTORY_LENGTH:]
        self._show_mesh()
        self._show_fixed()
        self.view.show_handles(dict(self.state.handles))
        self.view.show_report(self.report)

    @Slot(str, object)
    def _on_runner_error(self, kind: str, failure: Failure) -> None:
        if kind == "analysis":
            self._analysis_failed = True  # do not retry it after every job
        title, message = failure_message(failure)
        if title == "Internal error":
            log.error("internal error in the %s job:\n%s", kind, failure.traceback)
        self._show_mesh()
        self.view.show_error(title, message)
        self.session.end()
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
                {"mode": self.key, "status": "cancelled", "iterations": progress.iteration},
            ][-HISTORY_LENGTH:]
            message = (
                f"Stopped after iteration {progress.iteration}: the mesh of that iteration is kept"
            )
        else:
            message = "Stopped"
        self._show_mesh()
        self.session.end()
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

    # --------------------------------------------------------------------- showing

    def _show_all(self) -> None:
        self.view.show_terms(TERMS)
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
