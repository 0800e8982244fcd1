"""The PP+90° mode's controller (paper Section 4): orthogonal planar lines from Wunderlich surfaces.

The designer edits the points of the base curve c in z = 0, sets the origin of the map
ζ ↦ √ζ and (a0, a1) of Eq. (6), and sees the sampled Wunderlich surface (Section 4.1, Fig. 15)
update live — the design space is entered through shapes that are PP+90° already (Fig. 26).
Then the mesh is edited by fixing vertices and dragging handles while
:func:`solver.pp90.edit.iter_edit_pp90` keeps both families planar and the midline angles at
90° (Eqs. 8, 10, 12-13; Figs. 18-20) as a :class:`~app.jobs.pp90.PP90Job` on the controller's
worker: a short live solve while a handle is dragged, the full edit on release or Run, with
its energies shown per iteration, and Stop ends it between iterations.

What the designer made here is :meth:`PP90Controller.mode_state` (the layout is in
:mod:`app.project.mode_states`); each completed step is recorded with the session (a handle
drag is one step, when the edit after the release ends).  The view
(:class:`~app.gui.pp90.view.PP90View`) shows what it is told, so the controller is tested with
``MagicMock(spec=PP90View)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from PySide6.QtCore import Signal, Slot

from app.gui.modes import StateModeController, failure_message
from app.gui.worker import Failure
from app.jobs.pp90 import PP90Job, PP90Outcome
from app.project.state import WEIGHT_TERMS, mode_state
from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.problem import Progress
from solver.core.stages import Stage
from solver.pp90.edit import DEFAULT_WEIGHTS, bottom_boundary
from solver.pp90.wunderlich import wunderlich_mesh

__all__ = [
    "DEFAULT_CURVE",
    "DEFAULT_OPTIONS",
    "DEFAULT_PARAMETERS",
    "GROUND_STEPS",
    "LIVE_ITERATIONS",
    "PP90Controller",
]

# An arch in plan (the curve of tests/solver/pp90/test_edit.py) and its origin, after Fig. 18.
DEFAULT_CURVE = ((-10.0, 0.0), (-5.0, 4.0), (0.0, 5.0), (5.0, 3.5), (10.0, 0.0))
DEFAULT_PARAMETERS: dict[str, Any] = {
    "closed": False,
    "origin": (0.0, -6.0),
    "a0": -0.3,
    "a1": 1.0,
    "m": 10,
    "n": 21,
}
DEFAULT_OPTIONS: dict[str, Any] = {
    "horizontal_family": "V",  # the floor slabs of Fig. 19(b)
    "ground_boundary": False,
    "soft_orthogonality": False,
    "iterations": 100,
}
# while a handle is dragged: a few weighted iterations and a looser tolerance, so that the
# view keeps up; the edit after the release meets the full tolerance
LIVE_ITERATIONS = 3
LIVE_TOLERANCE = 1e-3
GROUND_STEPS = 160  # the ground grid a click snaps to, per side
EDIT_TERMS = ("pp", "orth", "fair")


COLLAPSE_RATIO = 0.25  # a point that leaves less of the surface's u range than this is named


def curve_insertion_index(points: np.ndarray, point: np.ndarray) -> int:
    """Where ``point`` goes in the polyline ``points`` ``(k, 2)``: after the start of the
    nearest segment, 0 before the first point or ``k`` after the last when the point lies
    beyond that end (its closest place on the curve is the end point itself)."""
    k = points.shape[0]
    if k < 2:
        return k
    a, b = points[:-1], points[1:]
    ab = b - a
    length2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    t_raw = ((point - a) * ab).sum(axis=1) / length2
    t = np.clip(t_raw, 0.0, 1.0)
    distance = np.linalg.norm(a + t[:, None] * ab - point, axis=1)
    i = int(np.argmin(distance))
    if i == 0 and t_raw[0] <= 0.0:
        return 0
    if i == k - 2 and t_raw[-1] >= 1.0:
        return k
    return i + 1


class PP90Controller(StateModeController):
    """PP+90°: see the module docstring.

    Signals
    -------
    edited(dict)
        The report of a finished (committed) edit.
    failed(str)
        A run or a preview that failed.
    """

    key = "pp90"
    edited = Signal(dict)
    failed = Signal(str)

    def __init__(self, session, view, **kwargs):
        super().__init__(session, view, **kwargs)
        self.points = np.asarray(DEFAULT_CURVE, np.float64)  # the base curve being edited
        self.curve = self.points.copy()  # the base curve the mesh was sampled from
        self.parameters: dict[str, Any] = dict(DEFAULT_PARAMETERS)
        self.options: dict[str, Any] = dict(DEFAULT_OPTIONS)
        d = DEFAULT_WEIGHTS.as_dict()
        self.weights = {k: float(d.get(k, 0.0)) for k in WEIGHT_TERMS}
        self.wunderlich = None  # the WunderlichResult of the preview
        self.mesh: QuadMesh | None = None  # the preview or the edited mesh
        self.fixed = np.zeros(0, np.int64)
        self.handles: dict[int, np.ndarray] = {}
        self.report: dict | None = None
        self.history: tuple[dict, ...] = ()  # the energies of the edit that made the report
        self._run_text = "Run the edit"
        self._framed = False
        self._last_progress: Progress | None = None
        self._iterations = 10
        self.view.show_curve(self.points)
        self.view.show_parameters(self.parameters, self.options)
        self.view.show_weights(self.weights)
        self.preview()
        self._initial_state = self.mode_state()
        self.view.set_running(False)

    # ------------------------------------------------------------------ the window

    def activate(self) -> None:
        """The mode was chosen: show the mesh, its beams and the edits."""
        self.active = True
        self._show_mesh()
        if not self._framed:
            self._framed = True
            self.view.frame()

    def deactivate(self) -> None:
        """Another mode was chosen: drop a running edit (the layers stay)."""
        self.active = False
        self.runner.invalidate()

    def result_data(self):
        """The mesh shown and its polylines with their best-fit planes (see the base)."""
        from app.io.result_folder import result_from_documents
        from app.io.results import fitted_polylines_document

        if self.mesh is None:
            return None
        return result_from_documents(
            self.mesh.vertices,
            self.mesh.faces,
            fitted_polylines_document(self.mesh),
            report={"command": "pp90", **dict(self.report or {})},
        )

    def export(self, what: str, path) -> bool:
        """File › Export: the mesh shown (previewed or edited) as OBJ, or its polylines with
        their best-fit planes and δ_P (JSON)."""
        from app.io.results import fitted_polylines_document, write_json, write_quad_obj
        from solver import __version__

        if self.mesh is None:
            self.view.show_error(
                "Nothing to export", "There is no result in this mode yet: choose a design first."
            )
            return False
        if what not in ("mesh", "polylines"):
            return super().export(what, path)
        try:
            if what == "mesh":
                header = f"planarlines {__version__} {self.session.state.name} (pp90)"
                write_quad_obj(path, self.mesh.vertices, self.mesh.faces, header=header)
            else:
                write_json(path, fitted_polylines_document(self.mesh), compact=True)
        except OSError as exc:
            self.view.show_error(f"Cannot export the {what}", f"{path}: {exc.strerror or exc}")
            return False
        self.view.show_status(f"Exported the {what} to {path}")
        return True

    # -------------------------------------------------------------- the surface

    def preview(self) -> bool:
        """Sample the Wunderlich surface now (milliseconds: in the GUI thread) and show it.

        The edits (fixed vertices, handles) belong to the old mesh and are dropped.
        """
        p = self.parameters
        try:
            w = wunderlich_mesh(
                self.points, p["origin"], p["a0"], p["a1"], p["m"], p["n"], closed=p["closed"]
            )
        except (InputError, ValueError) as exc:
            self.view.show_surface_figures(f"<span style='color:#c00'>{exc}</span>")
            self.failed.emit(str(exc))
            return False
        self.runner.invalidate()
        self.wunderlich, self.mesh = w, w.mesh
        self.curve = self.points.copy()
        self.fixed, self.handles, self.report = np.zeros(0, np.int64), {}, None
        self.history = ()
        self._show_surface_figures()
        self.view.show_report(None)
        self.view.show_history(())
        self._show_mesh()
        return True

    def _show_surface_figures(self) -> None:
        p, r = self.parameters, self.wunderlich.report
        self.view.show_surface_figures(
            f"origin ({p['origin'][0]:.2f}, {p['origin'][1]:.2f}), a0 = {p['a0']:.3f}, "
            f"a1 = {p['a1']:.3f}; u ∈ [0, {r.u_max:.3g}] ({r.limit}); midline deviation "
            f"max {r.midline_deviation_max:.2f}°, mean {r.midline_deviation_mean:.2f}°"
            + ("".join(f"<br>⚠ {x}" for x in r.warnings))
        )

    def set_parameters(self, parameters: Mapping, *, final: bool = True) -> bool:
        """Some of the surface's parameters (closed, origin, a0, a1, m, n): sample it again.

        ``final`` is False while a slider is dragged: the step is recorded at its release.
        """
        self.parameters = {**self.parameters, **parameters}
        if self.parameters["origin"] is not None:
            self.parameters["origin"] = tuple(float(c) for c in self.parameters["origin"])
        ok = self.preview()
        if final:
            self._record("Change the Wunderlich surface", debounce=True)
        return ok

    def release_parameters(self) -> None:
        """A slider drag ended: its surface is one step."""
        self._record("Change the Wunderlich surface")

    def set_curve_points(self, points, *, text: str = "Set the base curve") -> bool:
        """The base curve's points ``(k, 2)``: sample the surface through them."""
        self.points = np.asarray(points, np.float64).reshape(-1, 2)
        self.view.show_curve(self.points)
        if not self.preview():
            return False
        self._record(text)
        return True

    def add_curve_point(self, x: float, y: float) -> None:
        """Add a base-curve point (a click on the ground plane, or the table's button) where
        it lies along the curve: between the two points of the nearest segment, or before the
        first or after the last point when it lies beyond that end."""
        point = np.array([float(x), float(y)])
        at = curve_insertion_index(self.points, point)
        before = None if self.wunderlich is None else float(self.wunderlich.report.u_max)
        self.points = np.insert(self.points, at, point, axis=0)
        self.view.show_curve(self.points)
        if self.points.shape[0] >= 2 and self.preview() and before:
            after = float(self.wunderlich.report.u_max)
            if after < COLLAPSE_RATIO * before:  # say so: the surface shrank to a sliver
                self.view.show_status(
                    f"The new point shortens the surface to u ∈ [0, {after:.3g}] (it reached "
                    f"{before:.3g}): {self.wunderlich.report.limit}; Undo takes the point back"
                )
        self._record("Add a base-curve point")

    def remove_curve_points(self, rows) -> None:
        """Remove these rows of the base curve (at least two points stay)."""
        rows = sorted({int(r) for r in rows if 0 <= int(r) < self.points.shape[0]})
        if not rows or self.points.shape[0] - len(rows) < 2:
            return
        self.points = np.delete(self.points, rows, axis=0)
        self.view.show_curve(self.points)
        self.preview()
        self._record("Remove base-curve points")

    def new_curve(self) -> None:
        """Remove all points: the designer draws a new curve (the mesh stays until then)."""
        self.points = np.zeros((0, 2))
        self.view.show_curve(self.points)

    def ground_grid(self) -> np.ndarray:
        """The points of z = 0 a click can pick while drawing: a grid around the curve, the
        origin and the mesh, half as wide again on every side."""
        parts = [np.asarray(self.parameters["origin"], np.float64).reshape(1, 2), self.points]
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

    # ------------------------------------------------------------------ the edit

    def set_options(self, options: Mapping, *, debounce: bool = False) -> None:
        """Edit options (horizontal family, ground boundary, soft orthogonality, iterations)."""
        new = {**self.options, **options}
        if new == self.options:
            return
        self.options = new
        self._record("Change the edit options", debounce=debounce)

    def set_weights(self, weights: Mapping[str, float]) -> None:
        new = {**self.weights, **{k: float(v) for k, v in weights.items()}}
        if new == self.weights:
            return
        self.weights = new
        self._record("Change weights")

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
        self._record(f"{'Free' if was else 'Fix'} vertex {index}")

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
        self._record(f"{'Remove' if was else 'Add'} handle {index}")

    def fix_bottom(self) -> None:
        if self.mesh is None:
            return
        bottom = bottom_boundary(self.mesh)
        self.fixed = np.union1d(self.fixed, bottom).astype(np.int64)
        for i in bottom.tolist():
            self.handles.pop(int(i), None)
        self._show_edits()
        self._record("Fix the bottom boundary")

    def clear_edits(self) -> None:
        self.fixed, self.handles = np.zeros(0, np.int64), {}
        self._show_edits()
        self._record("Clear fixed vertices and handles")

    def drag_handle(self, index: int, position, *, live: bool = True) -> None:
        """A handle moved: a short solve while dragging (``live``), the full one at the end."""
        if index not in self.handles:
            return
        self.handles[index] = np.asarray(position, np.float64).reshape(3)
        self.run(live=live)
        if not live:
            self._run_text = f"Move handle {index}"  # one step when the edit ends

    def run(self, *, live: bool = False) -> bool:
        """Edit the current mesh on the worker (a live run is not committed)."""
        if self.mesh is None:
            return False
        weights = {k: self.weights[k] for k in EDIT_TERMS if k in self.weights}
        if self.options["soft_orthogonality"]:
            weights.pop("orth", None)  # the soft λ3 of iter_edit_pp90
        iterations = LIVE_ITERATIONS if live else int(self.options["iterations"])
        job = PP90Job(
            mesh=self.mesh,
            fixed=self.fixed.copy(),
            handles={int(k): v.copy() for k, v in self.handles.items()},
            horizontal_family=self.options["horizontal_family"],
            ground_boundary=bool(self.options["ground_boundary"]),
            soft_orthogonality=bool(self.options["soft_orthogonality"]),
            weights=weights,
            iterations=iterations,
            tolerance=LIVE_TOLERANCE if live else 1e-6,
        )
        self._last_progress = None
        self._iterations = iterations
        self.runner.start("live" if live else "edit", job)
        if not live:
            self._run_text = "Run the edit"
            self.view.show_history(())
            self.view.set_running(True)
        return True

    # -------------------------------------------------------------- job callbacks

    @Slot(str, object)
    def _on_runner_item(self, kind: str, item) -> None:
        if isinstance(item, Stage) and kind == "edit":
            self.view.show_stage(item.message)

    @Slot(str, object)
    def _on_runner_progress(self, kind: str, progress) -> None:
        if not isinstance(progress, Progress) or self.mesh is None:
            return
        if progress.vertices.shape != self.mesh.vertices.shape:
            return
        self._last_progress = progress
        if self.active:
            self._show_mesh(progress.vertices)
        if kind == "edit":
            self.view.show_progress(
                progress.iteration, self._iterations, dict(progress.energies), phase=progress.phase
            )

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
        self.view.show_stage("")
        self.view.show_history(self.history, phase_start=self.report.get("constraint_phase_start"))
        self.view.show_report(self.report)
        self._show_mesh()
        self._record(self._run_text)
        self.edited.emit(dict(self.report))

    @Slot(str, object)
    def _on_runner_error(self, kind: str, failure: Failure) -> None:
        _title, message = failure_message(failure)
        self.view.show_stage(f"<span style='color:#c00'>{message}</span>")
        if kind == "edit":  # a moved handle target stays, though its edit failed
            self._record(self._run_text)
        self.failed.emit(message)
        if kind == "edit":
            self.view.show_error("The PP+90° edit failed", message)
            self.runFailed.emit(message)

    @Slot(str)
    def _on_runner_stopped(self, kind: str) -> None:
        progress = self._last_progress
        if kind != "edit":
            return
        if progress is not None and self.mesh is not None:
            # the last accepted iterate: a consistent mesh of the same topology
            self.mesh = self.mesh.with_vertices(progress.vertices)
            for i in list(self.handles):
                self.handles[i] = self.mesh.vertices[i].copy()
            self.report = None
            self._show_mesh()
            self.view.show_report(None)
            message = (
                f"Stopped after iteration {progress.iteration}: the mesh of that iteration is kept"
            )
            self._record(self._run_text)
        else:
            message = "Stopped"
        self.view.show_stage(message)
        self.view.show_status(message)

    @Slot(bool)
    def _on_runner_busyChanged(self, busy: bool) -> None:  # noqa: N802
        self.view.set_running(busy and self.runner.kind == "edit")

    # ------------------------------------------------------------ the saved state

    def mode_state(self) -> dict:
        """What the designer made here, as plain data and float64 / int64 arrays (copies).

        The layout is :mod:`app.project.mode_states`' (pp90); :meth:`set_mode_state` puts it
        back.  The base curve is the one the mesh was sampled from (points still being drawn
        are not part of the design); the 3D tool chosen is not part of it either.
        """
        p = self.parameters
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
                "curve": self.curve,
                "closed": bool(p["closed"]),
                "origin": [float(c) for c in p["origin"]],
                "a0": float(p["a0"]),
                "a1": float(p["a1"]),
                "m": int(p["m"]),
                "n": int(p["n"]),
                "horizontal_family": self.options["horizontal_family"],
                "ground_boundary": bool(self.options["ground_boundary"]),
                "soft_orthogonality": bool(self.options["soft_orthogonality"]),
                "iterations": int(self.options["iterations"]),
                "weights": dict(self.weights),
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
        """Put the mode back as :meth:`mode_state` described it (None: as it started).

        An edit in progress is dropped, nothing is solved and no step is recorded.
        """
        initial = state is None
        self._shown(state)
        state = mode_state(self._initial_state if initial else state, "modes.pp90")
        with self._steps.suspended():
            self.runner.invalidate()
            self.curve = np.asarray(state["curve"], np.float64).reshape(-1, 2)
            self.points = self.curve.copy()
            self.parameters = {
                "closed": bool(state["closed"]),
                "origin": tuple(float(c) for c in state["origin"]),
                "a0": float(state["a0"]),
                "a1": float(state["a1"]),
                "m": int(state["m"]),
                "n": int(state["n"]),
            }
            self.options = {k: state[k] for k in DEFAULT_OPTIONS}
            self.weights = {k: float(v) for k, v in state["weights"].items()}
            p = self.parameters
            try:  # the surface's figures (milliseconds); the mesh is the saved one
                self.wunderlich = wunderlich_mesh(
                    self.curve, p["origin"], p["a0"], p["a1"], p["m"], p["n"], closed=p["closed"]
                )
                self._show_surface_figures()
            except (InputError, ValueError) as exc:
                self.wunderlich = None
                self.view.show_surface_figures(f"<span style='color:#c00'>{exc}</span>")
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
            self.view.show_curve(self.points)
            self.view.show_parameters(self.parameters, self.options)
            self.view.show_weights(self.weights)
            self.view.show_history(
                self.history,
                phase_start=None
                if self.report is None
                else self.report.get("constraint_phase_start"),
            )
            self.view.show_report(self.report)
            self.view.show_stage("")
            self.view.set_running(False)
            self._show_mesh()

    # --------------------------------------------------------------------- showing

    def _show_mesh(self, vertices=None) -> None:
        if self.mesh is None:
            return
        v = self.mesh.vertices if vertices is None else np.asarray(vertices, np.float64)
        self.view.show_mesh(
            v,
            self.mesh.faces,
            [pl.vertices for pl in self.mesh.families[0].polylines],
            [pl.vertices for pl in self.mesh.families[1].polylines],
        )
        if vertices is None:
            self._show_edits()
            self.resultChanged.emit()

    def _show_edits(self) -> None:
        if self.mesh is None:
            return
        self.view.show_edits(self.mesh.vertices[self.fixed], dict(self.handles))
