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

import dataclasses
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import Signal, Slot

from app.gui.modes import ModeController, failure_message, inputs_digest
from app.gui.panels import convergence_text
from app.gui.pq.edits import TERMS, PQEdits, planes_record, terms_for
from app.gui.pq.sectors import PQSectors, window_words
from app.gui.worker import Failure
from app.jobs.pq import PQJob, Solved
from app.project.meshes import mesh_arrays, quad_mesh
from app.project.sectors import sector_record, sector_spec
from app.project.state import WEIGHT_TERMS, MeshArrays
from solver.core.angles import midline_angles
from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.metrics import face_planarity, polygon_planarity
from solver.core.planes import PlaneFamily
from solver.core.problem import PlaneConstraint, Progress, Weights
from solver.core.stages import Stage
from solver.core.surface import TriangleSurface
from solver.pq.outline import Outline, design_outline
from solver.pq.pipeline import (
    Analysis,
    FamilyChosen,
    Given,
    PlaneSpec,
    RationalizeOptions,
    Remeshed,
    Trimmed,
    mesh_figures,
    midline_report,
    plane_constraints_of,
)
from solver.pq.plane_choice import FamilyWarning
from solver.pq.sector_route import Sectored
from solver.pq.sectors import piece_constraints
from solver.pq.trim import TrimResult

__all__ = ["TERMS", "PQController", "picks_of_family", "report_line"]

log = logging.getLogger("planarlines")

HISTORY_LENGTH = 50  # solver reports kept in the project
MESH_INPUTS = "mesh_inputs"  # options: the digest of the inputs the mesh was remeshed from
# a preview while a weight slider or a handle is dragged: at most this many weighted
# iterations and this tolerance (the run at the release meets the full one)
LIVE_ITERATIONS = 10
LIVE_TOLERANCE = 1e-3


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
    mid = report.get("midline_deviation_deg")
    shape = (
        f"midlines within {mid['max']:.1e}° of 90°"
        if report.get("faces") == "orthogonal" and mid
        else f"δ_f max {report['delta_f_max']:.1e}"
    )
    return (
        f"Optimised ({convergence_text(report)}): {report['V']:,} "
        f"vertices, {shape}, δ_P max "
        f"{report['delta_P_constrained_max']:.1e}, mean distance "
        f"{100 * report['distance_mean_over_diagonal']:.3f} % of the diagonal"
    )


def measured_report(
    surface: TriangleSurface,
    mesh: QuadMesh,
    planes: tuple[PlaneConstraint, ...],
    *,
    status: str,
    iterations: int,
    faces: str = "planar",
) -> dict:
    """The figures of a mesh the panel shows without a run's own report — a run stopped at
    iteration ``iterations`` (status ``cancelled``), a reopened project's mesh (the status its
    history recorded) — measured on the mesh as a run's report measures them."""
    report = {
        "mode": "pq",
        **mesh_figures(surface, mesh.vertices, mesh, planes),
        "planes": [{} for _ in planes],
        "status": str(status),
        "iterations": int(iterations),
        "seconds": {},
        "faces": faces,
    }
    if faces == "orthogonal":
        report["midline_deviation_deg"] = midline_report(mesh.vertices, faces_of=mesh.faces)
    return report


def _quad_of(mesh: MeshArrays | None) -> QuadMesh | None:
    return quad_mesh(mesh)


def _arrays_like(mesh: QuadMesh, vertices, like: MeshArrays | None) -> MeshArrays:
    """``mesh`` at ``vertices`` as the project's arrays, keeping the boundary vertices of
    ``like`` (the same mesh before) when it was cut to the design's boundary."""
    trim = None if like is None else like.trim
    if trim is None or like.vertices.shape != np.shape(vertices):
        return mesh_arrays(mesh, vertices)
    return mesh_arrays(mesh, vertices, boundary=trim.boundary, corners=trim.corners, cuts=trim.cuts)


class PQController(PQSectors, PQEdits, ModeController):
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
        self.outline: Outline | None = None  # the design's boundary in plan, when it has one
        self.report: dict | None = None
        self.stale = True  # the mesh does not follow the current planes / edge length
        self._quad: QuadMesh | None = None  # state.mesh as a QuadMesh (families traced)
        self._job_mesh: QuadMesh | None = None
        self._last_progress: Progress | None = None
        self._iterations = 10
        self._analysis_failed = False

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
        # a saved mesh follows the saved planes unless the project says it was made from
        # others (picks changed after the run, then saved or autosaved)
        made = state.options.get(MESH_INPUTS)
        self.stale = state.mesh is None or (made is not None and made != self._mesh_inputs())
        self.family = self._family_of_state()
        self.warnings = ()
        self.outline = self._outline_of_surface()
        self.report = self._report_of_state()
        self.view.clear_analysis()
        self.view.clear_progress()
        self._show_all()
        if self.surface is not None:
            self._start_analysis()

    def _mesh_inputs(self) -> str:
        """A digest of what a remesh is made from: the picks, the family, the plane count,
        the edge length and the plane mode (saved with a mesh as ``options["mesh_inputs"]``)."""
        state, o = self.state, self.state.options
        family = state.plane_family
        faces = self._faces()
        sectors = (str(o.get("sector_layout", "auto")), int(o.get("pieces", 1)))
        return inputs_digest(
            [(float(d), float(t)) for d, t in state.picks],
            (o.get("n_planes"), o.get("edge_length"), o.get("plane_mode")),
            # (planar faces add nothing, so the digests saved before P+90° still match; nor
            # do the default sector layout and pieces)
            *(() if faces == "planar" else (faces,)),
            *(() if sectors == ("auto", 1) else sectors),
            *(() if family is None else (np.asarray(family.normals), np.asarray(family.offsets))),
        )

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
        if self.report is None:
            self.report = self._report_of_state()
        self._update_field()
        self._show_all()
        self._after_job()

    def _show_report(self) -> None:
        """The result panel: the mesh's figures, marked out of date while the mesh does not
        follow the planes and the edge length (a Run remeshes then)."""
        self.view.show_report(self.report)
        outdated = self.stale and self._quad is not None
        self.view.show_outdated(
            "the planes, the singular vertex, the edge length or the faces changed since this "
            "mesh was made"
            if outdated
            else None
        )

    def _report_of_state(self) -> dict | None:
        """The figures of the project's mesh when no run of this session made it (a reopened
        project, an undo to it): measured again, with the status its history recorded."""
        if self._quad is None:
            return None
        last = next((h for h in reversed(self.state.history) if h.get("mode") == self.key), {})
        status = str(last.get("status", "kept from the project"))
        return self._measured_report(status, int(last.get("iterations", 0)))

    def _measured_report(self, status: str, iterations: int) -> dict | None:
        if self._quad is None or self.surface is None:
            return None
        planes = self._job_planes_for_state() or plane_constraints_of(
            self._quad, str(self.state.options.get("plane_mode", "vertical"))
        )
        return measured_report(
            self.surface,
            self._quad,
            planes,
            status=status,
            iterations=iterations,
            faces=self._faces(),
        )

    def export(self, what: str, path) -> bool:
        """File › Export: the quad mesh as OBJ, or its polylines with their (best-fit) planes."""
        from app.io.results import write_json, write_quad_obj
        from solver import __version__

        if self._quad is None:
            self.view.show_error("Nothing to export", "There is no quad mesh yet: press Run.")
            return False
        try:
            if what == "mesh":
                write_quad_obj(
                    path,
                    self.state.mesh.vertices,
                    self.state.mesh.faces,
                    polygons=self._quad.polygons,
                    header=f"planarlines {__version__} {self.state.name}",
                )
            elif what == "polylines":
                write_json(path, self._polylines_document(), compact=True)
            else:
                return super().export(what, path)
        except OSError as exc:
            self.view.show_error(f"Cannot export the {what}", f"{path}: {exc.strerror or exc}")
            return False
        self.view.show_status(f"Exported the {what} to {path}")
        return True

    def _polylines_document(self) -> dict:
        """polylines.json of the quad mesh: each constrained polyline with its best-fit plane."""
        from app.io.results import polylines_document
        from solver.core.metrics import best_fit_plane

        mesh = self._quad
        planes = self._job_planes_for_state() or plane_constraints_of(
            mesh, str(self.state.options.get("plane_mode", "vertical"))
        )
        fits = [best_fit_plane(mesh.vertices[pc.vertices]) for pc in planes]
        return polylines_document(
            mesh,
            planes=planes,
            plane_normals=np.array([f[0] for f in fits]).reshape(-1, 3),
            plane_offsets=np.array([f[1] for f in fits]),
        )

    def result_data(self):
        """The quad mesh, its planar polylines and the reference surface (see the base)."""
        from app.io.result_folder import result_from_documents

        if self._quad is None:
            return None
        surface = None if self.surface is None else (self.surface.vertices, self.surface.faces)
        return result_from_documents(
            self._quad.vertices,
            self._quad.face_lists(),
            self._polylines_document(),
            report={"command": "rationalize", **dict(self.report or {})},
            surface=surface,
        )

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

    # ------------------------------------------------------------------------ runs

    def _can_run(self) -> bool:
        if self.surface is None:
            self.view.show_error("Nothing to run", "Open a surface, an example or a project first.")
            return False
        return True

    def run(self, *, auto: bool = False, remesh: bool = False, step: str | None = None) -> bool:
        """Run what the project needs: planes (auto when none), remesh when stale, optimise;
        ``step`` names the undoable step (an edit that runs)."""
        if not self._can_run():
            return False
        problem = self._weights_problem(self.state.weights)
        if problem:
            self.view.show_error("Weights", problem)
            return False
        remesh = remesh or self.stale or self._quad is None
        too_large = self.grid_problem() if remesh else None
        if too_large:
            self.view.show_error("The mesh would be too large", too_large)
            return False
        if self.family is None and remesh:
            auto = True  # no planes picked: choose them automatically (the --auto of the CLI)
        self.session.begin(step or ("Remesh and optimise" if remesh else "Optimise"))
        return self._start_run("run", remesh=remesh, auto=auto)

    def remesh(self) -> bool:
        """Remesh from the planes and optimise, dropping the current mesh's edits."""
        return self.run(remesh=True)

    def _options(self, weights: Mapping[str, float], *, auto: bool) -> RationalizeOptions:
        """The run's options, from the project (the same record the command builds)."""
        s = self.state.options
        terms = terms_for(self._faces())
        w = {k: (float(weights.get(k, 0.0)) if k in terms else 0.0) for k in WEIGHT_TERMS}
        sectors = sector_spec(s, auto=auto)
        return RationalizeOptions(
            sectors=sectors,
            planes=PlaneSpec(auto=int(s.get("n_planes", 12))) if auto else None,
            edge_length=s.get("edge_length"),
            weights=Weights.from_dict(w),
            plane_mode=str(s.get("plane_mode", "vertical")),
            iterations=int(s.get("iterations", 10)),
            damping=float(s.get("damping", 1e-6)),
            asymptotic=True,
            best_effort_auto=True,
            faces=self._faces(),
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
            trimmed=None if remesh else self._trimmed_of_state(),
        )

    def _outline_of_surface(self) -> Outline | None:
        """The design's boundary in plan (None when it is no height field over its plan)."""
        if self.surface is None:
            return None
        try:
            return design_outline(self.surface, edge_length=self._edge_length())
        except InputError:
            return None

    def _trimmed_of_state(self) -> Trimmed | None:
        """The trimming of the project's mesh, for a run that optimises it again."""
        mesh = self.state.mesh
        if mesh is None or mesh.trim is None or self._quad is None or self.outline is None:
            return None
        cut = TrimResult(
            mesh=self._quad,
            boundary_vertices=mesh.trim.boundary,
            corner_vertices=mesh.trim.corners,
            cut_vertices=mesh.trim.cuts,
        )
        return Trimmed(outline=self.outline, result=cut, planes=())

    def _job_planes_for_state(self) -> tuple[PlaneConstraint, ...]:
        if self._quad is None:
            return ()
        sectors = self._sectors_of_state()
        if sectors is not None:
            # a mesh made in sectors: its planar pieces, one plane each (Fig. 8(b))
            layout, stride, pieces = sectors
            return piece_constraints(
                self._quad,
                layout,
                stride,
                pieces=pieces,
                orientation=str(self.state.options.get("plane_mode", "vertical")),
            )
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
        if kind == "live":
            # a slider or a handle is being dragged: a short run with a looser tolerance keeps
            # the view up with the hand; the run at the release meets the full tolerance
            options = dataclasses.replace(
                options,
                iterations=min(options.iterations, LIVE_ITERATIONS),
                tolerance=LIVE_TOLERANCE,
            )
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
            self._drop_sectors()
            self.family = item.family
            self.state.picks = list(picks_of_family(item.family, self.surface.centroid))
            self.state.plane_family = planes_record(item.family)
            self.view.centre_map_on([t for _, t in self.state.picks])
            self._planes_changed()
            if item.note:
                self.view.show_status("Automatic planes: " + window_words(item.note))
        elif isinstance(item, Remeshed):
            self._drop_sectors()
            self.remeshed = item
            if item.surface is None or item.surface.n_faces == self.surface.n_faces:
                self.field = item.field  # (a field on the extended design stays with the job)
            self._new_grid(item.mesh)
        elif isinstance(item, Sectored):
            # no single family fits: a grid in sectors around a singular vertex (Fig. 8)
            placed = self.state.options.get("singularity") is not None
            pieces = int(self.state.options.get("pieces", 1))
            record = sector_record(item.layout, item.stride, pieces=pieces)
            self.family = None
            self.warnings = ()
            self.remeshed = None
            self.state.picks = []
            self.state.plane_family = None
            self.state.options = {**self.state.options, "sectors": record}
            self._new_grid(item.mesh)
            self._show_family()
            self.view.show_picks([])
            self.view.show_warnings(self._warning_list())
            self.view.show_status(
                ("No single family of planes fits: " if item.reason else "")
                + f"{item.layout.describe()}"
                + (" (placed by you)" if placed else "")
            )
        elif isinstance(item, Trimmed):
            cut = item.result
            if cut.stats.get("conforming"):  # a grid from wall to wall: no remesh came first
                self._drop_sectors()
                self.remeshed = None
                self._new_grid(cut.mesh)
            self.state.mesh = mesh_arrays(
                cut.mesh,
                boundary=cut.boundary_vertices,
                corners=cut.corner_vertices,
                cuts=cut.cut_vertices,
            )
            self._quad = cut.mesh
            self._job_mesh = cut.mesh
            self._show_mesh()

    def _new_grid(self, mesh: QuadMesh) -> None:
        """A run made a new grid: it is the project's mesh (its run goes on)."""
        self.stale = False
        self.state.options = {**self.state.options, MESH_INPUTS: self._mesh_inputs()}
        self.state.mesh = MeshArrays(mesh.vertices, mesh.faces, grid_ij=mesh.grid_ij)
        self._quad = mesh
        self._job_mesh = mesh
        had_edits = len(self.state.fixed) > 0 or bool(self.state.handles)
        self.state.fixed = np.zeros(0, np.int64)  # their indices belonged to the old grid
        self.state.handles = {}
        self.report = None
        self._show_mesh()
        self.view.show_outdated(None)  # the new grid follows the inputs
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
        # the last analysis stage ("Tracing the asymptotic curves") must not stay in the bar
        note = self.session.surface_note
        self.view.show_status(
            "Quality map and asymptotic net ready"
            + ("" if self.state.picks else ": click the map to pick planes, or press Run (F5)")
            + (f"; {note}" if note else "")
        )
        self.analysed.emit()

    @Slot(str, object)
    def _on_runner_progress(self, kind: str, progress) -> None:
        if not isinstance(progress, Progress):
            return
        self._last_progress = progress
        mesh = self._job_mesh
        if mesh is not None and progress.vertices.shape == mesh.vertices.shape:
            self._show_mesh(vertices=progress.vertices, mesh=mesh, live=True)
        self.view.show_progress(
            progress.iteration, self._iterations, dict(progress.energies), phase=progress.phase
        )

    @Slot(str, object)
    def _on_runner_done(self, kind: str, result) -> None:
        if kind == "analysis":
            if isinstance(result, Analysis) and self.analysis is None:
                self._apply_analysis(result)
        elif isinstance(result, Solved):
            if kind == "run":
                self._commit_result(result)
                self.view.show_history(
                    list(result.result.history), phase_start=result.result.phase_start
                )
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
        self.state.mesh = _arrays_like(res.mesh, res.vertices, self.state.mesh)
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
        self._show_report()
        self.view.show_warnings(self._warning_list())
        if self.family is None:
            self._show_sectors()  # the pieces of the mesh as cut and solved

    @Slot(str, object)
    def _on_runner_error(self, kind: str, failure: Failure) -> None:
        if kind == "analysis":
            self._analysis_failed = True  # do not retry it after every job
        title, message = failure_message(failure)
        message = window_words(message)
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
            self.state.mesh = _arrays_like(mesh, progress.vertices, self.state.mesh)
            self._quad = mesh.with_vertices(progress.vertices)
            # the panel shows what the stopped run reached, not the run before
            self.report = self._measured_report("cancelled", progress.iteration)
            self.state.history = [
                *self.state.history,
                {"mode": self.key, "status": "cancelled", "iterations": progress.iteration},
            ][-HISTORY_LENGTH:]
            message = (
                f"Stopped after iteration {progress.iteration}: the mesh of that iteration is kept"
            )
        else:
            message = "Stopped"
            if self.report is None:  # stopped before the first iteration: the remeshed grid
                self.report = self._measured_report("cancelled", 0)
        self._show_mesh()
        self._show_report()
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
        self.view.show_terms(terms_for(self._faces()))
        self.view.show_weights(dict(self.state.weights))
        self.view.show_options(dict(self.state.options))
        self._show_reference()
        if self.analysis is not None:
            q = self.analysis.quality
            self.view.show_quality_map(q.d, q.theta, q.values)
            self.view.centre_map_on([t for _, t in self.state.picks])
        self.view.show_picks(list(self.state.picks))
        self._show_family()
        self.view.show_warnings(self._warning_list())
        self._show_mesh()
        self._show_fixed()
        self.view.show_handles(dict(self.state.handles))
        self._show_report()

    def _show_reference(self) -> None:
        if self.surface is None:
            self.view.clear_reference()
            return
        gaussian = None if self.analysis is None else self.analysis.curvature.gaussian
        alpha = None if self.field is None else self.field.alpha
        self.view.show_reference(
            self.surface.vertices, self.surface.faces, gaussian=gaussian, alpha=alpha
        )
        self.view.show_outline([] if self.outline is None else list(self.outline.loops))
        if self.field is not None:
            length = 0.8 * math.sqrt(max(float(np.mean(self.surface.face_areas)), 1e-12)) * 2.0
            self.view.show_field(
                self.surface.barycenters, self.field.t1, self.field.t2, length=length
            )

    def _show_family(self) -> None:
        family = self.family
        self._show_sectors()  # (also the vertex to place, where sectors are asked for)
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
            self.resultChanged.emit()
            return
        v = mesh.vertices if vertices is None else vertices
        u_lines = mesh.families[0].polylines
        midline = None
        if self._faces() == "orthogonal":
            midline = np.concatenate(
                [90.0 - midline_angles(v, mesh.faces), np.full(mesh.n_polygons, np.nan)]
            )
        self.view.show_mesh(
            v,
            mesh.faces,
            np.concatenate([face_planarity(v, mesh.faces), polygon_planarity(v, mesh.polygons)]),
            [pl.vertices for pl in u_lines],
            [int(pl.index) for pl in u_lines],
            polygons=mesh.polygons,
            live=live,
            midline_deg=midline,
        )
        if not live:
            self.view.set_pickable(v)
            self.resultChanged.emit()

    def _show_fixed(self) -> None:
        if self.state.mesh is None or not len(self.state.fixed):
            self.view.show_fixed(np.zeros((0, 3)))
            return
        self.view.show_fixed(self.state.mesh.vertices[self.state.fixed])
