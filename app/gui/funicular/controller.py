"""The funicular mode's controller (paper Section 3): P+F and P+PQ+F.

The designer chooses a funicular design — a vault on a rectangle, a shell on its corners or a
prestressed cable net on its corners (Sec. 3.1, Fig. 9), form-found by the force density method
(:func:`app.jobs.funicular.form_find_design`), or the project's surface — picks the supports on
it, sets the area load and runs P+F remeshing (Section 3.2.3, Fig. 11; with *P+PQ+F* also planar
faces, Figs. 12-13) as a :class:`~app.jobs.funicular.FunicularJob` on the controller's worker.
A shell keeps its form under a new load (its forces scale with the load); a cable net keeps its
prestress and is form-found again under the new load, sagging in proportion to it.

The λ sliders show the defaults of the route the pipeline takes for the design and its
supports, with the values the designer set on top; the designer's values (a default's value
included) go to the pipeline as overrides, the other terms keep the route's defaults.

A result remembers the inputs it was made from (``made_from``: digests of the design and the
supports, the load, P+PQ+F, the planes and the designer's λ, saved with the project); while
the current inputs differ, the view marks it out of date and says which changed.

What the designer made here is :meth:`FunicularController.mode_state` (the layout is in
:mod:`app.project.mode_states`); each completed step is recorded with the session.  The view
(:class:`~app.gui.funicular.view.FunicularView`) shows what it is told, so the controller is
tested with ``MagicMock(spec=FunicularView)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from PySide6.QtCore import Signal, Slot

from app.gui.funicular.view import run_text
from app.gui.modes import StateModeController, failure_message, inputs_digest
from app.gui.worker import Failure
from app.jobs.funicular import (
    FunicularJob,
    FunicularOutcome,
    design_default_weights,
    form_find_design,
)
from app.project.state import WEIGHT_TERMS, mode_state
from solver.core.stages import Stage
from solver.core.surface import TriangleSurface

__all__ = ["DEFAULT_PARAMETERS", "FunicularController"]

DEFAULT_PARAMETERS: dict[str, Any] = {
    "design_kind": "vault",
    "nx": 12,
    "ny": 8,
    "lx": 12.0,
    "ly": 8.0,
    "rise": 3.0,
    "area_load": 1.0,
    "n_planes": 8,
    "iterations": 100,
    "pq": False,
    "pp": False,
}
DESIGN_PARAMETERS = ("design_kind", "nx", "ny", "lx", "ly", "rise")
# what a result is made from, as the out-of-date banner names it
INPUT_NAMES = {
    "design": "the design",
    "supports": "the supports",
    "area_load": "the load",
    "pq": "P+PQ+F",
    "pp": "PP+F",
    "n_planes": "the number of planes",
    "weights": "the weights",
}


RUN_PARAMETERS = ("n_planes", "iterations")


class FunicularController(StateModeController):
    """P+F: see the module docstring.

    Signals
    -------
    solved(dict)
        The report of a finished run.
    failed(str)
        The message of a run that failed.
    """

    key = "funicular"
    solved = Signal(dict)
    failed = Signal(str)

    def __init__(self, session, view, **kwargs):
        super().__init__(session, view, **kwargs)
        self.parameters: dict[str, Any] = dict(DEFAULT_PARAMETERS)
        self.weights: dict[str, float] = {}  # what the sliders show
        self.user_weights: dict[str, float] = {}  # the terms the designer set
        self.design: tuple[np.ndarray, np.ndarray] | None = None
        self.supports = np.zeros(0, np.int64)
        self.found = None  # (forces, loads, load, supports) of a form-found design
        self.outcome: FunicularOutcome | None = None
        self.made_from: dict | None = None  # the inputs of the outcome (see _inputs)
        self._run_inputs: dict | None = None
        self._run_text = "Run P+F"
        self._optimizing = False  # the run in progress has reached M1's optimisation
        self._framed = False  # the view was framed on the design once
        self._refresh_weights()
        self._initial_state = self.mode_state()
        self._show_all()
        self.view.set_running(False)

    # ------------------------------------------------------------------ the window

    def activate(self) -> None:
        """The mode was chosen: show its layers (a vault by default when there is no design)."""
        first = not self._framed
        self._framed = True
        self.active = True
        if self.design is None:
            self._make_design()  # a default design is no step of the designer's
        self._show_design()
        if self.outcome is not None:
            self.view.show_outcome(self.outcome)
        self.view.set_pickable(None if self.design is None else self.design[0])
        if first:
            self.view.frame()

    def result_data(self):
        """The result's mesh, its polylines with their best-fit planes and the forces."""
        from app.io.result_folder import result_from_documents
        from app.io.results import fitted_polylines_document, forces_document

        out = self.outcome
        if out is None:
            return None
        mesh = out.quad_mesh()
        return result_from_documents(
            mesh.vertices,
            mesh.face_lists(),
            fitted_polylines_document(mesh),
            forces=forces_document(out.edges, out.forces, out.supports, out.loads),
            report={"command": "funicular", **dict(out.report)},
        )

    def export(self, what: str, path) -> bool:
        """File › Export: the result's mesh (OBJ), polylines (JSON) or forces (forces.json)."""
        from app.io.results import (
            fitted_polylines_document,
            forces_document,
            write_json,
            write_quad_obj,
        )
        from solver import __version__

        out = self.outcome
        if out is None:
            self.view.show_error(
                "Nothing to export", "There is no result in this mode yet: press Run P+F."
            )
            return False
        mesh = out.quad_mesh()
        try:
            if what == "mesh":
                header = f"planarlines {__version__} {self.session.state.name} (funicular)"
                write_quad_obj(
                    path, mesh.vertices, mesh.faces, header=header, polygons=mesh.polygons
                )
            elif what == "polylines":
                write_json(path, fitted_polylines_document(mesh), compact=True)
            else:
                document = forces_document(out.edges, out.forces, out.supports, out.loads)
                write_json(path, document, compact=True)
        except OSError as exc:
            self.view.show_error(f"Cannot export the {what}", f"{path}: {exc.strerror or exc}")
            return False
        self.view.show_status(f"Exported the {what} to {path}")
        return True

    # ---------------------------------------------------------------------- edits

    def set_parameter(self, name: str, value) -> None:
        """A design parameter (``design_kind``, ``nx``, ``ny``, ``lx``, ``ly``, ``rise``) or a
        run option (``n_planes``, ``iterations``); edits in a burst are one step."""
        if name not in DESIGN_PARAMETERS + RUN_PARAMETERS:
            raise ValueError(f"unknown funicular parameter {name!r}")
        if self.parameters[name] == value:
            return
        self.parameters[name] = value
        if name in DESIGN_PARAMETERS:
            self._record("Change the design parameters", debounce=True)
        else:
            self._record("Change the run options", debounce=True)

    def set_area_load(self, load: float, *, final: bool = True) -> None:
        """The area load p [kN/m²]: a shell's forces scale with it, a cable net sags anew.

        ``final`` is False for a step of a burst (keys, wheel), which ends in one step.
        """
        self.parameters["area_load"] = float(load)
        self._reload_prestressed_net()
        self._record("Set the area load", debounce=not final)

    def set_pq(self, on: bool) -> None:
        """P+PQ+F (planar faces too) or P+F."""
        on = bool(on)
        if self.parameters["pq"] == on:
            return
        self.parameters["pq"] = on
        if on:
            self.parameters["pp"] = False  # one or the other (both would leave principal nets)
        self._refresh_weights()
        self.view.show_parameters(self.parameters)
        self._record("P+PQ+F on" if on else "P+PQ+F off")

    def set_pp(self, on: bool) -> None:
        """PP+F (both families planar, the shape may move: Table 3) or P+F."""
        on = bool(on)
        if bool(self.parameters.get("pp", False)) == on:
            return
        self.parameters["pp"] = on
        if on and self.parameters["pq"]:
            self.parameters["pq"] = False
            self._refresh_weights()
        self.view.show_parameters(self.parameters)
        self._record("PP+F on" if on else "PP+F off")

    def set_weights(self, weights: Mapping[str, float]) -> None:
        """The designer set λ: the terms whose value changed become the designer's."""
        changed = {k: float(v) for k, v in weights.items() if float(v) != self.weights.get(k, 0.0)}
        if not changed:
            return
        self.user_weights = {**self.user_weights, **changed}
        self.weights = {**self.weights, **changed}
        self._record("Change weights")

    def make_design(self) -> bool:
        """Form-find the chosen design (or take the project's surface); supports by default."""
        if not self._make_design():
            return False
        self._record("Make the design")
        return True

    def _make_design(self) -> bool:
        p = self.parameters
        if p["design_kind"] == "surface":
            surface = self.session.surface
            if surface is None:
                self.view.show_stage("No surface is loaded: open one, or form-find a design")
                return False
            v = np.asarray(surface.vertices, np.float64)
            f = np.asarray(surface.faces, np.int64)
            self.design = (v, f)
            self.found = None
            self.supports = np.flatnonzero(TriangleSurface(v, f).boundary_vertex_mask)
        else:
            v, f, supports, w, loads = form_find_design(
                p["design_kind"],
                nx=p["nx"],
                ny=p["ny"],
                lx=p["lx"],
                ly=p["ly"],
                rise=p["rise"],
                area_load=p["area_load"],
            )
            self.design, self.supports = (v, f), supports
            self.found = (w, loads, p["area_load"], supports.copy())
        self.outcome = None
        self.made_from = None
        self._refresh_weights()  # free edges have their own
        self.view.clear_outcome()
        self._show_outdated()
        self.view.show_report(None)
        self.resultChanged.emit()
        if self.active:
            self._show_design()
            self.view.set_pickable(self.design[0])
            self.view.frame()
        return True

    def set_supports(self, which: str) -> None:
        """``"boundary"``, ``"corners"`` or ``"none"``."""
        from solver.funicular.routes import corner_vertices

        if self.design is None:
            return
        s = TriangleSurface(*self.design, name="design")
        if which == "boundary":
            self.supports = np.flatnonzero(s.boundary_vertex_mask)
        elif which == "corners":
            self.supports = np.asarray(corner_vertices(s), np.int64)
        elif which == "none":
            self.supports = np.zeros(0, np.int64)
        else:
            raise ValueError(f"unknown supports {which!r}")
        self._refresh_weights()  # corners (free edges) and boundaries have their own λ
        self._show_supports()
        self._record(
            {"boundary": "Supports on the boundary", "corners": "Supports on the corners"}.get(
                which, "Clear the supports"
            )
        )

    def toggle_support(self, index: int) -> None:
        """Make a vertex of the design a support, or free it (a click in the 3D view)."""
        if self.design is None or not 0 <= index < self.design[0].shape[0]:
            return
        was = index in self.supports
        if was:
            self.supports = self.supports[self.supports != index]
        else:
            self.supports = np.union1d(self.supports, [index]).astype(np.int64)
        self._show_supports()
        self._record(f"{'Free' if was else 'Support'} vertex {index}")

    def _reload_prestressed_net(self) -> None:
        """A cable net keeps its prestress: under a new load it is form-found again (it sags
        in proportion to the load), where a shell's forces scale with the load instead."""
        if (
            self.parameters["design_kind"] == "cable"
            and self.found is not None
            and bool((self.found[0] <= 0).all())  # the design is a tension net
            and not np.isclose(self.found[2], self.parameters["area_load"])
        ):
            self._make_design()

    def _refresh_weights(self) -> None:
        """The λ of the route for this design and its supports, the designer's on top."""
        from solver.funicular.weights import default_weights

        pq = bool(self.parameters["pq"])
        if self.design is None:
            defaults = default_weights(pq=pq)
        else:
            defaults = design_default_weights(TriangleSurface(*self.design), self.supports, pq=pq)
        base = defaults.as_dict()
        self.weights = {k: float(base.get(k, 0.0)) for k in WEIGHT_TERMS}
        self.weights.update(self.user_weights)
        self.view.show_weights(self.weights)

    def _record(self, text: str, *, debounce: bool = False) -> None:
        super()._record(text, debounce=debounce)
        self._show_outdated()

    def _inputs(self) -> dict:
        """What a run is made from, comparable and saveable (digests for the arrays)."""
        p = self.parameters
        return {
            "design": None if self.design is None else inputs_digest(*self.design),
            "supports": inputs_digest(np.asarray(self.supports, np.int64)),
            "area_load": float(p["area_load"]),
            "pq": bool(p["pq"]),
            "pp": bool(p.get("pp", False)),
            "n_planes": int(p["n_planes"]),
            "weights": {k: float(v) for k, v in sorted(self.user_weights.items())},
        }

    def outdated_reason(self) -> str | None:
        """Which inputs changed since the result was made ("the load and the supports"), or
        None (no result, it follows the inputs, or a result saved without its inputs)."""
        if self.outcome is None or not self.made_from:
            return None
        now = self._inputs()
        # (a result made before PP+F was offered was made without it)
        made = {"pp": False, **self.made_from}
        changed = [name for key, name in INPUT_NAMES.items() if now[key] != made.get(key)]
        if not changed:
            return None
        text = changed[0] if len(changed) == 1 else ", ".join(changed[:-1]) + " and " + changed[-1]
        return f"{text} changed since this result was made"

    def _show_outdated(self) -> None:
        self.view.show_outdated(self.outdated_reason())

    # ------------------------------------------------------------------------ runs

    def run(self) -> bool:
        """Start P+F (P+PQ+F) on the worker."""
        if self.design is None:
            self.view.show_stage("Make a design first")
            return False
        if self.supports.size < 2:
            self.view.show_stage("Pick at least two supports (or press Boundary / Corners)")
            return False
        p = self.parameters
        forces = loads = None
        if self.found is not None and np.array_equal(self.found[3], self.supports):
            # the form-found forces balance the load they were found with: scale them (Eq. 3)
            w, q, load, _ = self.found
            forces, loads = w * (p["area_load"] / load), q * (p["area_load"] / load)
        job = FunicularJob(
            vertices=self.design[0],
            faces=self.design[1],
            supports=self.supports,
            area_load=p["area_load"],
            forces=forces,
            loads=loads,
            pq=bool(p["pq"]),
            pp=bool(p.get("pp", False)),
            n_planes=int(p["n_planes"]),
            iterations=int(p["iterations"]),
            weight_overrides=dict(self.user_weights),
        )
        self.view.show_history(())
        self.view.show_report(None)
        self._optimizing = False
        self._run_inputs = self._inputs()
        self._run_text = run_text(self.parameters)
        self.runner.start("funicular", job)
        self.view.set_running(True)
        return True

    @Slot(str, object)
    def _on_runner_item(self, kind: str, item) -> None:
        message = getattr(item, "message", None)
        if message:
            self.view.show_stage(str(message))
        if isinstance(item, Stage) and item.name == "project":
            # the quad mesh M1 is made from the Airy surface's remeshing: from here on the
            # plot shows M1's energies, those of the result (the Airy remeshing's went before)
            self._optimizing = True
            self.view.show_history(())

    @Slot(str, object)
    def _on_runner_progress(self, kind: str, progress) -> None:
        energies = getattr(progress, "energies", None)
        if energies:
            phase = getattr(progress, "phase", "weighted") if self._optimizing else "weighted"
            self.view.show_progress(dict(energies), phase=phase)

    @Slot(str, object)
    def _on_runner_done(self, kind: str, result) -> None:
        if not isinstance(result, FunicularOutcome):
            return
        self.outcome = result
        self.made_from = self._run_inputs
        # the sliders show the λ the pipeline took (its route is known only once Φ is built)
        used = result.report.get("weights", {})
        self.weights = {
            **self.weights,
            **{k: float(v) for k, v in used.items() if k in self.weights},
            **self.user_weights,
        }
        self.view.show_weights(self.weights)
        self.view.show_stage("")
        self.view.show_history(
            result.history,
            phase_start=result.report.get("constraint_phase_start"),
            direct=_direct_route(result.report),
        )
        self.view.show_report(result.report)
        if self.active:
            self.view.show_outcome(result)
            self._show_design()
        self.resultChanged.emit()
        self._record(self._run_text)
        self.solved.emit(dict(result.report))

    @Slot(str, object)
    def _on_runner_error(self, kind: str, failure: Failure) -> None:
        _title, message = failure_message(failure)
        self.view.show_stage("Failed: " + message)
        self.failed.emit(message)
        self.view.show_error("The P+F run failed", message)
        self.runFailed.emit(message)

    @Slot(str)
    def _on_runner_stopped(self, kind: str) -> None:
        self.view.show_stage("Stopped")

    @Slot(bool)
    def _on_runner_busyChanged(self, busy: bool) -> None:  # noqa: N802
        self.view.set_running(busy)

    # ------------------------------------------------------------ the saved state

    def mode_state(self) -> dict:
        """What the designer made here, as plain data and float64 / int64 arrays (copies).

        The layout is :mod:`app.project.mode_states`' (funicular); :meth:`set_mode_state`
        puts it back.  The 3D tools (support picking, which diagram is shown) are not part of
        it.
        """
        design = None
        if self.design is not None:
            design = {"vertices": self.design[0], "faces": self.design[1]}
        found = None
        if self.found is not None:
            w, loads, load, supports = self.found
            found = {"forces": w, "loads": loads, "area_load": float(load), "supports": supports}
        out = self.outcome
        outcome = None
        if out is not None:
            outcome = out.arrays()
            outcome["report"] = dict(out.report)
            outcome["history"] = [dict(h) for h in out.history]
        return mode_state(
            {
                **self.parameters,
                "weights": dict(self.weights),
                "user_weights": dict(self.user_weights),
                "design": design,
                "supports": np.asarray(self.supports, np.int64),
                "found": found,
                "outcome": outcome,
                "made_from": dict(self.made_from) if outcome and self.made_from else None,
            },
            "modes.funicular",
        )

    def set_mode_state(self, state: dict | None) -> None:
        """Put the mode back as :meth:`mode_state` described it (None: as it started).

        A run in progress is dropped, the view is redrawn when the mode is shown, nothing is
        solved and no step is recorded.
        """
        initial = state is None
        self._shown(state)
        state = mode_state(self._initial_state if initial else state, "modes.funicular")
        with self._steps.suspended():
            self.runner.invalidate()
            self.parameters = {k: state.get(k, DEFAULT_PARAMETERS[k]) for k in DEFAULT_PARAMETERS}
            if initial and self.session.surface is not None and self.session.surface_is_design:
                self.parameters["design_kind"] = "surface"  # the designer's file, not a vault
            self.parameters["area_load"] = float(state["area_load"])
            self.weights = {k: float(v) for k, v in state["weights"].items()}
            design = state["design"]
            self.design = None if design is None else (design["vertices"], design["faces"])
            self.supports = state["supports"]
            found = state["found"]
            self.found = (
                None
                if found is None
                else (found["forces"], found["loads"], found["area_load"], found["supports"])
            )
            if "user_weights" in state:
                self.user_weights = {k: float(v) for k, v in state["user_weights"].items()}
            else:  # a state saved before the designer's terms were kept: those off the defaults
                shown = dict(self.weights)
                self.user_weights = {}
                self._refresh_weights()
                self.user_weights = {
                    k: v for k, v in shown.items() if v != self.weights.get(k, 0.0)
                }
                self.weights = shown
            out = state["outcome"]
            self.outcome = (
                None
                if out is None
                else FunicularOutcome.from_arrays(
                    out,
                    report=dict(out["report"]),
                    history=(dict(h) for h in out["history"]),
                )
            )
            made = state.get("made_from")
            self.made_from = dict(made) if self.outcome is not None and made else None
            self._show_all()
            self.view.set_running(False)
            if self.active:
                if self.design is None and initial:
                    self._make_design()
                if self.design is None:
                    self.view.clear_design()
                    self.view.set_pickable(None)
                else:
                    self._show_design()
                    self.view.set_pickable(self.design[0])
                if self.outcome is not None:
                    self.view.show_outcome(self.outcome)
            self.resultChanged.emit()

    # --------------------------------------------------------------------- showing

    def _show_all(self) -> None:
        self.view.show_parameters(self.parameters)
        self.view.show_weights(self.weights)
        self.view.show_stage("")
        self.view.clear_outcome()
        if self.outcome is not None:
            self.view.show_history(
                self.outcome.history,
                phase_start=self.outcome.report.get("constraint_phase_start"),
                direct=_direct_route(self.outcome.report),
            )
            self.view.show_report(self.outcome.report)
        else:
            self.view.show_history(())
            self.view.show_report(None)
        self._show_outdated()
        self._show_supports()

    def _show_design(self) -> None:
        if self.design is None:
            return
        self.view.show_design(*self.design, faded=self.outcome is not None)
        self._show_supports()

    def _show_supports(self) -> None:
        points = np.zeros((0, 3)) if self.design is None else self.design[0][self.supports]
        self.view.show_supports(points)


def _direct_route(report) -> str | None:
    """The route of a PP+F result solved directly (no iterations), or None."""
    route = (report.get("pp") or {}).get("route") if report else None
    return route if route and route != "optimised" else None
