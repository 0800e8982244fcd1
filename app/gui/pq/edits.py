"""What the designer edits in the P+PQ mode: planes, weights, options, fixed vertices, handles.

:class:`PQEdits` is the part of :class:`~app.gui.pq.controller.PQController` that turns each
edit into one undoable step of the session (and, where the edit changes what a run computes,
drops the run or starts a new one); it works on the controller's state and view, and the
controller's module holds its runs and what they show.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from app.cli.limits import MAX_PICKS, window_grid_problem
from app.project.sectors import check_sector_options
from app.project.state import Planes
from solver.core.errors import InputError
from solver.core.planes import PlaneFamily, surface_d_span
from solver.pq.field import guide_field, plane_parameter
from solver.pq.pipeline import (
    DEFAULT_DIVISIONS,
    FACE_KINDS,
    ORTHOGONAL_WEIGHTS,
    family_from_picks,
)
from solver.pq.plane_choice import check_family, spacing_for_edge_length

__all__ = ["ORTHOGONAL_TERMS", "TERMS", "PQEdits", "planes_record", "terms_for", "warning_dicts"]

# the λ terms of a P+PQ run (Eqs. 8, 9, 12-15), and of a P+90° run (Eq. 10 for Eq. 9)
TERMS = ("pp", "pq", "fair", "prox", "prox_tan")
ORTHOGONAL_TERMS = ("pp", "orth", "fair", "prox", "prox_tan")


def terms_for(faces: str) -> tuple[str, ...]:
    """The λ terms the sliders offer for planar (P+PQ) or orthogonal (P+90°) faces."""
    return ORTHOGONAL_TERMS if faces == "orthogonal" else TERMS


def planes_record(family: PlaneFamily | None) -> Planes | None:
    return None if family is None else Planes(family.normals, family.offsets)


def warning_dicts(warnings) -> list[dict]:
    return [
        {
            "kind": w.kind,
            "message": w.message,
            "location": np.asarray(w.location, float),
            "plane": int(w.plane),
        }
        for w in warnings
    ]


# a mesh whose boundary is farther than this from the design's (over the diagonal) gets a
# warning at the place (the target of a boundary-true mesh)
BOUNDARY_WARNING = 5e-3


def boundary_warning_dicts(report) -> list[dict]:
    """Warnings with places where a result's mesh leaves its design's boundary (or could not
    be cut to it), from its report."""
    boundary = (report or {}).get("boundary")
    if not boundary:
        return []
    if not boundary.get("trimmed"):
        return [
            {
                "kind": "boundary",
                "message": "The mesh is not cut to the design's boundary: "
                + str(boundary.get("reason", "")),
                "location": np.full(3, np.nan),
                "plane": -1,
            }
        ]
    out = [
        {
            "kind": "boundary",
            "message": w["message"],
            "location": np.asarray(w["location"], float),
            "plane": -1,
        }
        for w in boundary.get("warnings", [])
    ]
    dev = boundary.get("boundary_deviation_over_diagonal", {})
    worst = max(dev.get("design_to_mesh", 0.0), dev.get("mesh_to_design", 0.0))
    if worst > BOUNDARY_WARNING:
        out.append(
            {
                "kind": "boundary",
                "message": f"The mesh leaves the design's boundary by {100 * worst:.2f} % of "
                f"the diagonal here (at most {100 * BOUNDARY_WARNING:.1f} % is the target)",
                "location": np.asarray(dev.get("worst_place", [np.nan] * 3), float),
                "plane": -1,
            }
        )
    return out


class PQEdits:
    """The P+PQ edits (a mixin of :class:`~app.gui.pq.controller.PQController`)."""

    # --------------------------------------------------------------------- planes

    def _interpolate(self, picks) -> PlaneFamily | None:
        """The family of vertical planes through the picks (Sec. 2.2.1)."""
        if not picks:
            return None
        n = int(self.state.options.get("n_planes", 12))
        return family_from_picks(self.surface, picks, n_planes=n, edge_length=self._edge_length())

    def _edge_length(self, options: Mapping[str, Any] | None = None) -> float:
        h = (self.state.options if options is None else options).get("edge_length")
        return float(h) if h else float(self.surface.bbox_diagonal) / DEFAULT_DIVISIONS

    def grid_problem(self, options: Mapping[str, Any] | None = None) -> str | None:
        """Why a remesh with ``options`` (the project's by default) would be too large for
        the machine: the command's limits (:mod:`app.cli.limits`), said for a dialog."""
        if self.surface is None:
            return None
        options = self.state.options if options is None else options
        h = self._edge_length(options)
        n = len(self.family) if self.family is not None and self.state.picks else None
        n = int(options.get("n_planes", 12)) if n is None else n
        return window_grid_problem(self.surface, n_planes=n, edge_length=h)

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
        if self.surface is None or len(picks) > MAX_PICKS:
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
        if len(picks) > MAX_PICKS:
            self.view.show_error(
                "Too many planes picked",
                f"The planes were not changed: {len(picks):,} picks are more than the "
                f"{MAX_PICKS:,} a family may have.",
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
        self.state.plane_family = planes_record(family)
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
        if "singularity" in self.state.options:
            # automatic: the singular vertex, if one is needed, is chosen again
            self.state.options = {k: v for k, v in self.state.options.items() if k != "singularity"}
        self._planes_changed()
        if not self.run(auto=True, step="Automatic planes"):
            self.session.end()  # the edit stays, as one step

    def _planes_changed(self) -> None:
        """The family changed: new warnings and field; the mesh is stale."""
        self.stale = True
        self._update_warnings()
        self._update_field()
        self.view.show_picks(list(self.state.picks))
        self._show_family()
        self._show_reference()
        self._show_report()

    def _update_warnings(self) -> None:
        if self.family is None or self.analysis is None:
            self.warnings = ()
        else:
            self.warnings = tuple(check_family(self.surface, self.analysis.curvature, self.family))
        self.view.show_warnings(self._warning_list())

    def _warning_list(self) -> list[dict]:
        """The plane family's warnings, then where the mesh does not reach the design's
        boundary (from the last run's report)."""
        return warning_dicts(self.warnings) + boundary_warning_dicts(self.report)

    def _update_field(self) -> None:
        """The conjugate field of the family (Eq. 1), cheap enough to follow every edit."""
        self.field = None
        if self.family is None or self.analysis is None:
            return
        try:
            phi = plane_parameter(self.surface, self.family.normals, self.family.offsets)
            self.field = guide_field(
                self.surface, self.analysis.curvature, phi, faces=self._faces()
            )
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

    def _faces(self) -> str:
        """``"planar"`` (P+PQ) or ``"orthogonal"`` (P+90°): what the project's mesh is made for."""
        return str(self.state.options.get("faces", "planar"))

    def _weights_problem(self, weights: Mapping[str, float]) -> str | None:
        used = [k for k in terms_for(self._faces()) if k in weights]
        bad = [k for k, v in weights.items() if not (math.isfinite(v) and v >= 0)]
        if bad:
            return f"The weight {bad[0]!r} must be a finite number ≥ 0."
        if self._faces() == "orthogonal":
            if not weights.get("orth", 0.0) > 0:
                return (
                    "A P+90° mesh needs the orthogonality weight λ3 (E_orth) above 0: its "
                    "polylines cross at right angles through equal diagonals."
                )
        elif all(weights.get(k, 0.0) == 0.0 for k in used):
            return (
                "All weights are zero: there is nothing to optimise. Switch on at least one "
                "term (polyline planarity λ1 and face planarity λ2 are the constraints of P+PQ)."
            )
        return None

    def set_options(self, options: Mapping[str, Any]) -> bool:
        """Commit solver options (iterations, damping, plane_mode, n_planes, edge_length,
        faces); a change of the faces (planar P+PQ or orthogonal P+90°) makes the mesh stale
        and, when orthogonal faces meet a zero λ3, suggests P+90°'s λ3 (said in the status
        bar, undone with the change)."""
        options = dict(options)
        new = {**self.state.options, **options}
        try:
            if new.get("faces", "planar") not in FACE_KINDS:
                raise InputError(f"the faces must be one of {', '.join(FACE_KINDS)}")
            if int(new["iterations"]) < 1:
                raise InputError("at least 1 iteration is needed")
            if not (float(new["damping"]) > 0):
                raise InputError("the damping must be a positive number")
            if int(new["n_planes"]) < 2:
                raise InputError("a plane family needs at least 2 planes")
            if new.get("edge_length") is not None and not float(new["edge_length"]) > 0:
                raise InputError("the edge length must be positive")
            check_sector_options(new)
            too_large = self.grid_problem(new)
            if too_large:
                raise InputError(f"The mesh would be too large: {too_large}")
        except (InputError, TypeError, ValueError) as exc:
            self.view.show_error("Solver options", str(exc))
            self.view.show_options(dict(self.state.options))
            return False
        if new == self.state.options:
            return True
        self.session.begin("Change options")
        planes_changed = new["n_planes"] != self.state.options["n_planes"]
        faces_changed = new.get("faces", "planar") != self.state.options.get("faces", "planar")
        # the sector layout and pieces change what automatic planes make (no picks)
        sectors_changed = self.family is None and any(
            new.get(k, d) != self.state.options.get(k, d)
            for k, d in (("sector_layout", "auto"), ("pieces", 1))
        )
        remesh_changed = (
            planes_changed
            or faces_changed
            or sectors_changed
            or new.get("edge_length") != self.state.options.get("edge_length")
        )
        layout_changed = new.get("sector_layout") != self.state.options.get("sector_layout")
        self.state.options = new
        if faces_changed:
            self._faces_changed()
        if layout_changed or faces_changed:
            self._show_family()  # the singular vertex to place, or not
        if planes_changed and self.state.picks:
            self._stop_for_edit()
            try:
                self.family = self._interpolate(self.state.picks)
            except InputError as exc:
                self.view.show_error("Planes", str(exc))
            self.state.plane_family = planes_record(self.family)
            self._planes_changed()
        elif remesh_changed:
            self._stop_for_edit()
            self.stale = True
            self._show_report()
        self.session.end()
        return True

    def _faces_changed(self) -> None:
        """Planar or orthogonal faces were chosen: other sliders, another field."""
        faces = self._faces()
        if faces == "orthogonal" and not self.state.weights.get("orth", 0.0) > 0:
            self.state.weights = {**self.state.weights, "orth": ORTHOGONAL_WEIGHTS.orth}
            self.view.show_status(
                f"P+90°: orthogonality λ3 set to {ORTHOGONAL_WEIGHTS.orth:g} (it was 0); "
                "Undo restores it"
            )
        self.view.show_terms(terms_for(faces))
        self.view.show_weights(dict(self.state.weights))
        self._update_field()
        self._show_reference()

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
