"""The optimisation problem of paper Section 5: weights, plane constraints, results.

A :class:`Problem` holds the quad mesh, the λ weights of Eq. (16) (:class:`Weights`), the
planar polylines (:class:`PlaneConstraint`, built by :func:`plane_constraints`), fixed
vertices, handles, supports and loads, and a reference surface; :mod:`solver.core.optimize`
minimises its energy and returns a :class:`Result`, yielding a :class:`Progress` per iteration.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from solver.core.errors import InputError
from solver.core.mesh import QuadMesh

__all__ = [
    "PHASES",
    "PlaneConstraint",
    "Problem",
    "Progress",
    "Result",
    "SolveOptions",
    "Weights",
    "plane_constraints",
]

TERM_NAMES = ("pp", "pq", "orth", "static", "fair", "prox", "prox_tan", "handle", "boundary")
ORIENTATIONS = ("free", "vertical", "horizontal", "fixed")


@dataclass(frozen=True, kw_only=True)
class Weights:
    """The λ of Eq. (16), one per term.

    ``pp`` λ1 planar polylines (Eq. 8), ``pq`` λ2 planar faces (Eq. 9), ``orth`` λ3 equal
    diagonals (Eq. 10), ``static`` λ4 equilibrium (Eq. 11), ``fair`` λ5 fairness (Eqs. 12–13,
    an order of magnitude lower than the constraints), ``prox`` λ6 closest point (Eq. 14),
    ``prox_tan`` λ7 tangent plane (Eq. 15), ``handle`` the pull of handle vertices,
    ``boundary`` the pull of a trimmed mesh's boundary vertices onto the design's boundary
    curves (sliding along them).
    """

    pp: float = 1.0
    pq: float = 0.0
    orth: float = 0.0
    static: float = 0.0
    fair: float = 0.1
    prox: float = 0.0
    prox_tan: float = 0.0
    handle: float = 1.0
    boundary: float = 0.0

    @classmethod
    def from_dict(cls, d: dict) -> "Weights":
        unknown = set(d) - set(TERM_NAMES)
        if unknown:
            raise InputError(
                f"unknown weight {sorted(unknown)[0]!r}; known weights: {', '.join(TERM_NAMES)}"
            )
        vals = {}
        for k, v in d.items():
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise InputError(f"weight {k!r} must be a number, got {v!r}") from None
            if not np.isfinite(f) or f < 0:
                raise InputError(f"weight {k!r} must be a finite number >= 0, got {v!r}")
            vals[k] = f
        return cls(**vals)

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)

    def relaxed(self, factor: float) -> "Weights":
        """These weights with fairness and closeness (``fair``, ``prox``, ``prox_tan``) times
        ``factor``: the continuations that let the constraints pull the mesh further."""
        return dataclasses.replace(
            self, fair=self.fair * factor, prox=self.prox * factor, prox_tan=self.prox_tan * factor
        )


@dataclass(frozen=True, kw_only=True)
class PlaneConstraint:
    """A set of vertices that must lie in one plane (a polyline, a piece, or several).

    ``orientation``: ``"free"``; ``"vertical"`` (n_z = 0); ``"horizontal"`` (n = ±e_z);
    ``"fixed"`` (the given ``normal`` is kept, only the offset moves).  ``normal``/``offset``
    are the initial plane (default: the best-fit plane of the vertices).
    """

    vertices: np.ndarray
    orientation: str = "free"
    normal: np.ndarray | None = None
    offset: float | None = None
    family: str = ""
    index: int = 0


def plane_constraints(
    mesh: QuadMesh,
    family: str = "U",
    *,
    every: int = 1,
    start: int = 0,
    orientation: str = "free",
    normals: Sequence | np.ndarray | None = None,
    pieces: int = 1,
    split_at: dict[int, Sequence[int]] | None = None,
    group_by_index: bool = True,
) -> tuple[PlaneConstraint, ...]:
    """Plane constraints for the polylines of one family.

    Parameters
    ----------
    every, start : only polylines whose position ``k`` (their grid index when the mesh has one)
        satisfies ``(k - start) % every == 0`` are planar (paper Fig. 23).
    orientation : see :class:`PlaneConstraint`.
    normals : optional ``(N, 3)`` given normals, one per selected polyline (orientation
        ``"fixed"``); or one normal for all.
    pieces : split every selected polyline into this many planar pieces of about equal vertex
        count, sharing their joint vertices (piecewise-planar polylines, Figs. 8, 20(e)).
    split_at : per polyline position, explicit positions along it where a new piece starts.
    group_by_index : on grid meshes, polylines with the same grid index (pieces of one plane
        section cut apart by the boundary) share one plane.
    """
    fam = {f.name: f for f in mesh.families}.get(family)
    if fam is None:
        raise InputError(
            f"unknown polyline family {family!r}; this mesh has {[f.name for f in mesh.families]}"
        )
    if orientation not in ORIENTATIONS:
        raise InputError(
            f"unknown plane orientation {orientation!r}; choose from {', '.join(ORIENTATIONS)}"
        )
    if every < 1 or pieces < 1:
        raise InputError("'every' and 'pieces' must be at least 1")
    groups: dict[int, list] = {}
    for pos, pl in enumerate(fam.polylines):
        key = pl.index if (group_by_index and mesh.grid_ij is not None) else pos
        groups.setdefault(key, []).append(pl)
    keys = sorted(groups)
    selected = [k for k in keys if (k - start) % every == 0]
    if normals is not None:
        nrm = np.asarray(normals, np.float64).reshape(-1, 3)
        if nrm.shape[0] == 1:
            nrm = np.repeat(nrm, len(selected), axis=0)
        if nrm.shape[0] != len(selected):
            raise InputError(f"{nrm.shape[0]} normals given for {len(selected)} planar polylines")
        orientation = "fixed"
    out = []
    for s, key in enumerate(selected):
        n0 = None if normals is None else nrm[s]
        pls = groups[key]
        cuts = (split_at or {}).get(key)
        if pieces == 1 and not cuts:
            verts = np.unique(np.concatenate([p.vertices for p in pls]))
            out.append(
                PlaneConstraint(
                    vertices=verts,
                    orientation=orientation,
                    normal=n0,
                    family=family,
                    index=int(key),
                )
            )
            continue
        for pl in pls:
            v = pl.vertices
            if cuts:
                b = sorted({0, *[int(c) for c in cuts if 0 < int(c) < len(v) - 1], len(v) - 1})
            else:
                b = np.unique(np.round(np.linspace(0, len(v) - 1, pieces + 1)).astype(int)).tolist()
            for p0, p1 in zip(b[:-1], b[1:], strict=True):
                out.append(
                    PlaneConstraint(
                        vertices=v[p0 : p1 + 1].copy(),
                        orientation=orientation,
                        normal=n0,
                        family=family,
                        index=int(key),
                    )
                )
    return tuple(out)


def checked_indices(a, name: str, n: int) -> np.ndarray:
    arr = np.unique(np.asarray(a if a is not None else [], dtype=np.int64).ravel())
    if arr.size and (arr.min() < 0 or arr.max() >= n):
        raise InputError(f"{name}: vertex indices must lie in [0, {n - 1}]")
    return arr


@dataclass(frozen=True, kw_only=True)
class Problem:
    """Everything that defines one optimisation run (paper Section 5).

    Parameters
    ----------
    mesh : the quad mesh whose vertices are optimised.
    weights : the λ of Eq. (16).
    planes : plane constraints for E_PP (see :func:`plane_constraints`).
    reference : ``(vertices, faces)`` of a triangle mesh for E_prox / E_prox_tan.
    fixed : vertices that do not move.
    ground : vertices kept on the ground plane z = 0 (their z is set to 0 and held).
    handles, handle_targets : vertices pulled toward target positions.
    supports : vertices without an equilibrium condition (E_static).
    loads : per-vertex downward loads p_i, or ``area_load`` (per unit area, times the
        barycentric vertex area; ``plan_load`` uses the top-view area).
    forces : initial force densities per edge (``mesh.edges`` order); least squares when None.
    force_sign : None, ``"compression"`` (w > 0) or ``"tension"`` (w < 0).
    fair_boundary : second differences along boundary polylines too.
    boundary_curves, boundary_vertices : closed polylines ``(k, 3)`` (the design's boundary)
        and the vertices held on them by the ``boundary`` weight, sliding along them.
    boundary_corners : per boundary curve, the indices of its corners (points of the curve):
        a vertex slides along the side of its curve it started on, between two corners, and
        never round a corner onto the next side (the plan's corners stay corners).
    uneven : vertices whose polyline spacing is uneven by design (a trimmed mesh's cut
        points): the second differences that reach them are weighted by the spacing.
    soft : hard-constraint terms kept as penalties only (not driven to the tolerance), e.g.
        ``("orth",)`` for the soft orthogonality of Fig. 18(e).
    boundary_hard : the ``boundary_vertices`` must end on the ``boundary_curves`` (a hard
        constraint, sliding along them; by default the ``boundary`` weight only pulls them).
    min_spacing : when above 0, no edge may end shorter than this fraction of its length in
        ``mesh`` (a hard constraint, weighted like the planar faces): vertices do not run
        together where the conjugate curves bunch up.
    """

    mesh: QuadMesh
    weights: Weights = field(default_factory=Weights)
    planes: tuple[PlaneConstraint, ...] = ()
    reference: tuple[np.ndarray, np.ndarray] | None = None
    fixed: np.ndarray | Sequence[int] | None = None
    ground: np.ndarray | Sequence[int] | None = None
    handles: np.ndarray | Sequence[int] | None = None
    handle_targets: np.ndarray | None = None
    supports: np.ndarray | Sequence[int] | None = None
    loads: np.ndarray | None = None
    area_load: float | None = None
    plan_load: bool = False
    forces: np.ndarray | None = None
    force_sign: str | None = None
    fair_boundary: bool = True
    soft: tuple[str, ...] = ()
    boundary_curves: tuple[np.ndarray, ...] = ()
    boundary_vertices: np.ndarray | Sequence[int] | None = None
    boundary_corners: tuple[np.ndarray, ...] = ()
    uneven: np.ndarray | Sequence[int] | None = None
    boundary_hard: bool = False
    min_spacing: float = 0.0

    @classmethod
    def create(cls, mesh: QuadMesh, **options) -> "Problem":
        """Like the constructor, but unknown options become an :class:`InputError`."""
        known = {f.name for f in dataclasses.fields(cls)} - {"mesh"}
        unknown = set(options) - known
        if unknown:
            raise InputError(
                f"unknown option {sorted(unknown)[0]!r}; known options: {', '.join(sorted(known))}"
            )
        if isinstance(options.get("weights"), dict):
            options["weights"] = Weights.from_dict(options["weights"])
        return cls(mesh=mesh, **options)

    def __post_init__(self):
        if not isinstance(self.mesh, QuadMesh):
            raise InputError("the problem needs a QuadMesh")
        w = self.weights
        if not isinstance(w, Weights):
            raise InputError("weights must be a Weights instance or a dict of term weights")
        if all(getattr(w, k) == 0 for k in TERM_NAMES):
            raise InputError("all weights are zero: there is nothing to optimise")
        unknown_soft = set(self.soft) - {"pp", "pq", "orth", "static"}
        if unknown_soft:
            raise InputError(
                f"soft: {sorted(unknown_soft)[0]!r} is not a constraint (pp, pq, orth, static)"
            )
        if not (np.isfinite(self.min_spacing) and 0.0 <= self.min_spacing < 1.0):
            raise InputError(f"min_spacing must lie in [0, 1), got {self.min_spacing!r}")
        if self.force_sign not in (None, "compression", "tension"):
            raise InputError(
                f"force_sign must be None, 'compression' or 'tension', got {self.force_sign!r}"
            )
        for pc in self.planes:
            if pc.orientation not in ORIENTATIONS:
                raise InputError(f"unknown plane orientation {pc.orientation!r}")
            if len(pc.vertices) < 3:
                raise InputError(
                    f"a planar polyline needs at least 3 vertices (family {pc.family}, index {pc.index})"
                )
            if pc.orientation == "fixed" and pc.normal is None:
                raise InputError("a plane with orientation 'fixed' needs a normal")
        n = self.mesh.n_vertices
        for k, curve in enumerate(self.boundary_curves):
            c = np.asarray(curve, float)
            if c.ndim != 2 or c.shape[1] != 3 or c.shape[0] < 2 or not np.isfinite(c).all():
                raise InputError(f"boundary curve {k} must be at least 2 finite points (x, y, z)")
        if self.boundary_corners and len(self.boundary_corners) != len(self.boundary_curves):
            raise InputError(
                f"{len(self.boundary_corners)} lists of boundary corners for "
                f"{len(self.boundary_curves)} boundary curves"
            )
        for k, corners in enumerate(self.boundary_corners):
            checked_indices(corners, f"corners of boundary curve {k}", len(self.boundary_curves[k]))
        for name in ("fixed", "ground", "handles", "supports", "boundary_vertices", "uneven"):
            checked_indices(getattr(self, name), name, n)
        if self.handles is not None and len(np.atleast_1d(self.handles)):
            t = (
                None
                if self.handle_targets is None
                else np.asarray(self.handle_targets, float).reshape(-1, 3)
            )
            if (
                t is None
                or t.shape[0] != len(np.atleast_1d(self.handles))
                or not np.isfinite(t).all()
            ):
                raise InputError(
                    "handle_targets must give one finite target (x, y, z) per handle vertex"
                )
        if self.loads is not None:
            lo = np.asarray(self.loads, float)
            if lo.shape != (n,) or not np.isfinite(lo).all():
                raise InputError(f"loads must be {n} finite numbers, one per vertex")
        if self.area_load is not None and not np.isfinite(self.area_load):
            raise InputError("area_load must be finite")
        if self.forces is not None:
            f = np.asarray(self.forces, float)
            if f.shape != (self.mesh.edges.shape[0],) or not np.isfinite(f).all():
                raise InputError(
                    f"forces must be {self.mesh.edges.shape[0]} finite numbers, one per edge"
                )
        if self.reference is not None:
            rv, rf = self.reference
            rv = np.asarray(rv, float)
            rf = np.asarray(rf)
            if (
                rv.ndim != 2
                or rv.shape[1] != 3
                or rf.ndim != 2
                or rf.shape[1] != 3
                or rf.shape[0] == 0
            ):
                raise InputError("reference must be a triangle mesh (vertices (n,3), faces (m,3))")
            if not np.isfinite(rv).all():
                raise InputError("the reference surface has non-finite coordinates")
        if (w.prox > 0 or w.prox_tan > 0) and self.reference is None:
            raise InputError("proximity weights are set but no reference surface is given")


@dataclass(frozen=True, kw_only=True)
class SolveOptions:
    """How :func:`~solver.core.optimize.iter_solve` runs (see its docstring for the phases).

    ``iterations`` caps the weighted phase (0: only the constraint phase runs, a projection
    onto the constraints); ``decrease`` is the relative gain per iteration
    below which its objective has stopped falling.  ``tolerance`` is what the hard constraints
    must reach (δ_f, δ_P, equilibrium over the mean load, diagonal difference over the mean
    diagonal); ``exact`` runs the constraint phase that drives them there, at most
    ``projection_iterations`` steps of Gauss–Newton on the constraints, regularised by
    ``projection_damping`` ‖δ‖² (the distance to the current mesh) and the soft terms at
    ``projection_soft`` of their weight, a hundredfold less each step.  ``closeness`` (mean
    distance to the reference over its bounding-box diagonal) bounds how far a result may lie
    from the design and still be called converged.
    """

    iterations: int = 100
    damping: float = 1e-6
    decrease: float = 5e-3
    tolerance: float = 1e-6
    exact: bool = True
    projection_iterations: int = 20
    projection_damping: float = 1e-6
    projection_soft: float = 1e-4
    closeness: float | None = 2e-3
    backend: str = "auto"
    max_retries: int = 12  # a rejected step is retried with 10x the damping, up to 1e6 x
    # the damping after an accepted step: "relax" tenfold toward ``damping`` each time, or
    # "gain": by the step's gain ratio (Nielsen's rule), which rejects fewer steps where the
    # linear model holds only at a larger damping (P+PQ+F on walls) but, with the weighted
    # phase's stop on a small decrease, may end it earlier (see ``_Stepper.step``)
    damping_rule: str = "relax"
    # Continuation on the soft fairness term: its weight is multiplied by
    # max(fair_floor, fair_decay ** k) in iteration k, so that fairness shapes the first steps
    # and the penalty balance then leaves the constraints close to their tolerance.
    # fair_decay = 1 keeps λ5 fixed.
    fair_decay: float = 0.5
    fair_floor: float = 0.01

    def __post_init__(self):
        if self.iterations < 0 or self.projection_iterations < 0:
            raise InputError("iterations must be >= 0")
        for name in ("damping", "projection_damping"):
            value = getattr(self, name)
            if not (value > 0 and np.isfinite(value)):
                raise InputError(f"{name} must be a positive number")
        if not (np.isfinite(self.tolerance) and self.tolerance > 0):
            raise InputError(f"the tolerance must be a positive number, got {self.tolerance!r}")
        if self.damping_rule not in ("relax", "gain"):
            raise InputError(f"damping_rule must be 'relax' or 'gain', got {self.damping_rule!r}")
        if not (np.isfinite(self.decrease) and self.decrease >= 0):
            raise InputError(f"decrease must be a number >= 0, got {self.decrease!r}")
        if not (np.isfinite(self.projection_soft) and self.projection_soft >= 0):
            raise InputError("projection_soft must be a number >= 0")
        if self.closeness is not None and not (np.isfinite(self.closeness) and self.closeness > 0):
            raise InputError("closeness must be a positive number or None")


PHASES = ("weighted", "constraints")


@dataclass(frozen=True)
class Progress:
    """One accepted iteration: energies per term (unweighted, at unit mean edge length).

    ``phase`` is ``"weighted"`` (the λ-weighted energy of Eq. 16) or ``"constraints"`` (the
    constraint phase); ``violation`` is the worst hard constraint's measure after the step
    (None in the weighted phase, where it is not computed).
    """

    iteration: int
    energies: dict[str, float]
    total: float
    vertices: np.ndarray
    step_norm: float
    damping: float
    seconds: float
    phase: str = "weighted"
    violation: float | None = None


@dataclass(frozen=True)
class Result:
    mesh: QuadMesh
    vertices: np.ndarray
    face_normals: np.ndarray | None
    plane_normals: np.ndarray
    plane_offsets: np.ndarray
    planes: tuple[PlaneConstraint, ...]
    forces: np.ndarray | None
    loads: np.ndarray | None
    energies: dict[str, float]
    history: tuple[dict[str, float], ...]
    iterations: int
    status: str  # "converged" | "stalled" | "max_iterations" | "cancelled" | "diverged"
    message: str
    backend: str
    seconds: float
    n_variables: int
    n_constraints: int
    # the constraint phase: where it starts in ``history`` (None when it did not run), its
    # iterations, the tolerance, each hard constraint's worst measure and the worst of all
    # (:func:`solver.core.optimize.constraint_summary`), and the energies it started from
    phase_start: int | None = None
    phase_iterations: int = 0
    tolerance: float = 1e-6
    constraints: dict[str, dict] = field(default_factory=dict)
    worst: dict | None = None
    weighted_energies: dict[str, float] | None = None
    closeness: float | None = None

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    def summary(self) -> dict:
        """The convergence facts for a report: status, reason, tolerance, iterations, where in
        ``history`` the constraint phase starts, each constraint's worst and the worst."""
        return {
            "status": self.status,
            "converged": self.converged,
            "message": self.message,
            "tolerance": float(self.tolerance),
            "iterations": int(self.iterations),
            "constraint_phase_iterations": int(self.phase_iterations),
            "constraint_phase_start": self.phase_start,
            "constraints": {k: dict(v) for k, v in self.constraints.items()},
            "worst_constraint": None if self.worst is None else dict(self.worst),
        }
