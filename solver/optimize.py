"""The constrained-mesh optimiser of paper Section 5.

Regularised Gauss–Newton (Levenberg–Marquardt with a fixed small damping) after Tang et al.
2014: every term contributes residuals r_t and a sparse Jacobian J_t, weighted by sqrt(λ_t)
(Eq. 16), and each iteration solves

    (JᵀJ + μ I) δ = −Jᵀ r,      μ = 1e-6 by default.

Inside the solver the mesh is translated to its centroid and scaled to mean edge length 1; all
results are scaled back.  The Jacobian's sparsity pattern is fixed for a problem, so the pattern
of JᵀJ and the map from pairs of Jacobian entries to its entries are built once
(:class:`_NormalEquations`) and the linear solver's symbolic analysis is reused.

A step that produces non-finite values or raises the total energy is rejected; the damping is
raised tenfold and the step retried a few times, and if that fails the run stops with status
``"diverged"`` and the last accepted state (never the rejected one).

Long work is a generator: :func:`iter_solve` yields a :class:`Progress` once per iteration and
returns a :class:`Result`; close the generator to cancel; :func:`solve` is the plain wrapper.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Generator, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .energies import (
    Equilibrium,
    FacePlanarity,
    Fairness,
    Handles,
    Layout,
    Orthogonality,
    PolylinePlanarity,
    Proximity,
    ReferenceSurface,
    TangentProximity,
    Term,
)
from .errors import InputError
from .linalg import SPDSolver
from .mesh import QuadMesh

__all__ = [
    "PlaneConstraint",
    "Problem",
    "Progress",
    "Result",
    "SolveOptions",
    "Weights",
    "iter_solve",
    "plane_constraints",
    "solve",
]

TERM_NAMES = ("pp", "pq", "orth", "static", "fair", "prox", "prox_tan", "handle")
ORIENTATIONS = ("free", "vertical", "horizontal", "fixed")


@dataclass(frozen=True, kw_only=True)
class Weights:
    """The λ of Eq. (16), one per term.

    ``pp`` λ1 planar polylines (Eq. 8), ``pq`` λ2 planar faces (Eq. 9), ``orth`` λ3 equal
    diagonals (Eq. 10), ``static`` λ4 equilibrium (Eq. 11), ``fair`` λ5 fairness (Eqs. 12–13,
    an order of magnitude lower than the constraints), ``prox`` λ6 closest point (Eq. 14),
    ``prox_tan`` λ7 tangent plane (Eq. 15), ``handle`` the pull of handle vertices.
    """

    pp: float = 1.0
    pq: float = 0.0
    orth: float = 0.0
    static: float = 0.0
    fair: float = 0.1
    prox: float = 0.0
    prox_tan: float = 0.0
    handle: float = 1.0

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


def _int_array(a, name: str, n: int) -> np.ndarray:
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
        for name in ("fixed", "ground", "handles", "supports"):
            _int_array(getattr(self, name), name, n)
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
    iterations: int = 10
    damping: float = 1e-6
    tolerance: float = 1e-14  # stop when the relative decrease of the total energy is below this
    backend: str = "auto"
    max_retries: int = 6
    # Continuation on the soft fairness term: its weight is multiplied by
    # max(fair_floor, fair_decay ** k) in iteration k, so that fairness shapes the first steps
    # and the constraints are then met to the paper's tolerances (a fixed penalty would leave
    # them off by an amount proportional to λ5).  fair_decay = 1 keeps λ5 fixed.
    fair_decay: float = 0.5
    fair_floor: float = 0.01

    def __post_init__(self):
        if self.iterations < 0:
            raise InputError("iterations must be >= 0")
        if not (self.damping > 0 and np.isfinite(self.damping)):
            raise InputError("damping must be a positive number")


@dataclass(frozen=True)
class Progress:
    """One accepted iteration: energies per term (unweighted, at unit mean edge length)."""

    iteration: int
    energies: dict[str, float]
    total: float
    vertices: np.ndarray
    step_norm: float
    damping: float
    seconds: float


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
    status: str  # "converged" | "max_iterations" | "cancelled" | "diverged"
    message: str
    backend: str
    seconds: float
    n_variables: int
    n_constraints: int


# ---------------------------------------------------------------------------- internals
class _NormalEquations:
    """JᵀJ and Jᵀr with a pattern computed once (pairs of Jacobian entries sharing a row)."""

    def __init__(self, rows: np.ndarray, cols: np.ndarray, n_rows: int, n_cols: int):
        # deduplicate (row, col) pairs: raw entry -> unique entry
        key = rows * n_cols + cols
        ukey, self.dedup = np.unique(key, return_inverse=True)
        self.nnz = ukey.size
        self.j_rows = ukey // n_cols
        self.j_cols = ukey % n_cols
        self.n_rows, self.n_cols = n_rows, n_cols
        # group the unique entries by row; all pairs (a <= b) within each row
        counts = np.bincount(self.j_rows, minlength=n_rows)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        pa_list, pb_list = [], []
        for k in np.unique(counts[counts > 0]):
            rk = np.flatnonzero(counts == k)
            base = starts[rk][:, None] + np.arange(k)  # (r, k) entry indices
            ia, ib = np.triu_indices(k)
            pa_list.append(base[:, ia].ravel())
            pb_list.append(base[:, ib].ravel())
        pa = np.concatenate(pa_list) if pa_list else np.zeros(0, np.int64)
        pb = np.concatenate(pb_list) if pb_list else np.zeros(0, np.int64)
        ca, cb = self.j_cols[pa], self.j_cols[pb]
        lo, hi = np.minimum(ca, cb), np.maximum(ca, cb)
        diag = np.arange(n_cols)
        akey = np.concatenate([lo * n_cols + hi, diag * n_cols + diag])
        ua, inv = np.unique(akey, return_inverse=True)
        self.pair_a, self.pair_b = pa, pb
        self.pair_target = inv[: pa.size]
        self.diag_target = inv[pa.size :]
        # off-diagonal pairs (a != b in the same row but same column cannot happen after dedup)
        self.a_nnz = ua.size
        a_rows = ua // n_cols
        a_cols = ua % n_cols
        indptr = np.concatenate([[0], np.cumsum(np.bincount(a_rows, minlength=n_cols))])
        self.upper = sp.csr_matrix((np.zeros(ua.size), a_cols, indptr), shape=(n_cols, n_cols))
        self.upper.has_sorted_indices = True

    def jacobian_values(self, raw_vals: np.ndarray) -> np.ndarray:
        return np.bincount(self.dedup, weights=raw_vals, minlength=self.nnz)

    def normal_matrix(self, jv: np.ndarray, damping: float) -> np.ndarray:
        prod = jv[self.pair_a] * jv[self.pair_b]
        data = np.bincount(self.pair_target, weights=prod, minlength=self.a_nnz).astype(np.float64)
        data[self.diag_target] += float(damping)
        return data

    def gradient(self, jv: np.ndarray, r: np.ndarray) -> np.ndarray:
        return np.bincount(self.j_cols, weights=jv * r[self.j_rows], minlength=self.n_cols)

    def apply(self, jv: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """J δ."""
        return np.bincount(self.j_rows, weights=jv * delta[self.j_cols], minlength=self.n_rows)

    def jacobian(self, jv: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix((jv, (self.j_rows, self.j_cols)), shape=(self.n_rows, self.n_cols))


def _best_fit_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    n = vt[-1]
    return n, float(n @ c)


class _Assembly:
    """Variables, terms and their fixed Jacobian pattern for one problem (scaled units)."""

    def __init__(self, problem: Problem):
        self.problem = problem
        mesh = problem.mesh
        w = problem.weights
        v0 = mesh.vertices.copy()
        ground = _int_array(problem.ground, "ground", mesh.n_vertices)
        v0[ground, 2] = 0.0
        self.v_start = v0
        self.center = v0.mean(axis=0)
        self.scale = mesh.mean_edge_length(v0)
        vs = (v0 - self.center) / self.scale

        use_pq = w.pq > 0
        planes = problem.planes if w.pp > 0 else ()
        use_static = w.static > 0
        n_e = mesh.edges.shape[0] if use_static else 0
        self.layout = lay = Layout(
            n_vertices=mesh.n_vertices,
            n_face_normals=mesh.n_faces if use_pq else 0,
            n_planes=len(planes),
            n_force=n_e,
        )
        x = np.zeros(lay.size)
        x[: 3 * mesh.n_vertices] = vs.ravel()
        fixed_var = np.zeros(lay.size, bool)
        fixed_v = _int_array(problem.fixed, "fixed", mesh.n_vertices)
        fixed_var[(3 * fixed_v[:, None] + np.arange(3)).ravel()] = True
        fixed_var[3 * ground + 2] = True

        terms: list[tuple[Term, float]] = []
        if planes:
            pn = np.zeros((len(planes), 3))
            po = np.zeros(len(planes))
            for k, pc in enumerate(planes):
                pts = vs[pc.vertices]
                n, d = _best_fit_plane(pts)
                if pc.normal is not None:
                    n = np.asarray(pc.normal, float)
                    n = n / np.linalg.norm(n)
                if pc.orientation == "vertical":
                    n = np.array([n[0], n[1], 0.0])
                    if np.linalg.norm(n) < 1e-9:  # best fit plane horizontal: use the spread
                        c = pts - pts.mean(axis=0)
                        _, _, vt = np.linalg.svd(c[:, :2])
                        n = np.array([vt[-1, 0], vt[-1, 1], 0.0])
                    n /= np.linalg.norm(n)
                elif pc.orientation == "horizontal":
                    n = np.array([0.0, 0.0, 1.0])
                d = float(np.mean(pts @ n))
                if pc.offset is not None and pc.normal is not None:
                    d = (float(pc.offset) - n @ self.center) / self.scale
                pn[k], po[k] = n, d
                base = lay.off_plane_normals + 3 * k
                if pc.orientation == "vertical":
                    fixed_var[base + 2] = True
                elif pc.orientation == "horizontal":
                    fixed_var[base : base + 2] = True
                elif pc.orientation == "fixed":
                    fixed_var[base : base + 3] = True
            x[lay.off_plane_normals : lay.off_plane_offsets] = pn.ravel()
            x[lay.off_plane_offsets : lay.off_force] = po
            terms.append((PolylinePlanarity(lay, [pc.vertices for pc in planes]), w.pp))
        self.planes = planes
        if use_pq:
            f = mesh.faces
            fnrm = np.cross(vs[f[:, 2]] - vs[f[:, 0]], vs[f[:, 3]] - vs[f[:, 1]])
            fnrm /= np.maximum(np.linalg.norm(fnrm, axis=1, keepdims=True), 1e-300)
            x[lay.off_face_normals : lay.off_plane_normals] = fnrm.ravel()
            terms.append((FacePlanarity(lay, f), w.pq))
        if w.orth > 0:
            terms.append((Orthogonality(lay, mesh.faces), w.orth))
        self.static = None
        self.load_scale = 1.0
        if use_static:
            supports = _int_array(problem.supports, "supports", mesh.n_vertices)
            free = np.setdiff1d(np.arange(mesh.n_vertices), supports)
            loads = None if problem.loads is None else np.asarray(problem.loads, float)
            if loads is None and problem.area_load is not None:
                loads = problem.area_load * mesh.vertex_areas(v0, plan=problem.plan_load)
            if loads is None:
                loads = np.zeros(mesh.n_vertices)
            mean_load = float(np.abs(loads[free]).mean()) if free.size else 0.0
            self.load_scale = mean_load if mean_load > 0 else 1.0
            sign = {None: 0, "compression": 1, "tension": -1}[problem.force_sign]
            st = Equilibrium(
                lay,
                mesh,
                free,
                sign=sign,
                loads=loads / self.load_scale,
                area_load=problem.area_load if problem.loads is None else None,
                plan_area=problem.plan_load,
                load_scale=self.load_scale,
                length_scale=self.scale,
            )
            if problem.forces is not None:
                ws = np.asarray(problem.forces, float) * self.scale / self.load_scale
            else:
                ws = self._initial_forces(st, x)
            if sign != 0:
                ws = np.sqrt(np.maximum(sign * ws, 1e-4))
            x[lay.off_force :] = ws
            self.static = st
            terms.append((st, w.static))
        if w.fair > 0:
            terms.append((Fairness(lay, mesh, boundary_polylines=problem.fair_boundary), w.fair))
        movable = np.setdiff1d(np.arange(mesh.n_vertices), fixed_v)
        self.reference = None
        if problem.reference is not None and (w.prox > 0 or w.prox_tan > 0):
            rv, rf = problem.reference
            self.reference = ReferenceSurface(
                (np.asarray(rv, float) - self.center) / self.scale, np.asarray(rf)
            )
            if w.prox > 0:
                terms.append((Proximity(lay, self.reference, movable), w.prox))
            if w.prox_tan > 0:
                terms.append((TangentProximity(lay, self.reference, movable), w.prox_tan))
        if problem.handles is not None and len(np.atleast_1d(problem.handles)) and w.handle > 0:
            hv = np.asarray(problem.handles, np.int64).ravel()
            ht = (
                np.asarray(problem.handle_targets, float).reshape(-1, 3) - self.center
            ) / self.scale
            terms.append((Handles(lay, hv, ht), w.handle))
        if not terms:
            raise InputError(
                "no energy term is active: give planes, faces, forces or a reference with non-zero weights"
            )
        self.terms = [t for t, _ in terms]
        self.sqrt_w = np.array([np.sqrt(wt) for _, wt in terms])
        self.x0 = x
        self.fixed_var = fixed_var
        free_idx = np.flatnonzero(~fixed_var)
        if free_idx.size == 0:
            raise InputError("every variable is fixed: there is nothing to optimise")
        self.free_idx = free_idx
        col_map = -np.ones(lay.size, np.int64)
        col_map[free_idx] = np.arange(free_idx.size)
        rows, cols, self._keep, self.row_offsets = [], [], [], [0]
        for t in self.terms:
            rows.append(t.rows + self.row_offsets[-1])
            c = col_map[t.cols]
            self._keep.append(c >= 0)
            cols.append(c)
            self.row_offsets.append(self.row_offsets[-1] + t.n_residuals)
        rows_a = np.concatenate(rows)
        cols_a = np.concatenate(cols)
        keep = np.concatenate(self._keep)
        self._keep_all = keep
        self.n_rows = self.row_offsets[-1]
        self.normal = _NormalEquations(rows_a[keep], cols_a[keep], self.n_rows, free_idx.size)
        self._fair_factor = 1.0
        self._set_weights(self.sqrt_w)

    def _initial_forces(self, st: Equilibrium, x: np.ndarray) -> np.ndarray:
        """Least-squares force densities for the initial geometry (Eq. 3)."""
        import scipy.sparse.linalg as spla

        st.update(x)
        v = self.layout.vertices(x)
        d = v[st.vi] - v[st.vj]
        rows = (3 * st.row_of[st.vi][:, None] + np.arange(3)).ravel()
        cols = np.repeat(st.ee, 3)
        a = sp.csr_matrix((d.ravel(), (rows, cols)), shape=(3 * st.free.size, self.layout.n_force))
        b = np.zeros((st.free.size, 3))
        b[:, 2] = st.loads[st.free]
        rhs = b.ravel()
        # the best constant force density first, then a damped correction around it: on a
        # perturbed mesh the plain least-squares forces are noisy and a poor start
        one = a @ np.ones(a.shape[1])
        w_bar = float(one @ rhs / max(one @ one, 1e-300))
        if st.sign != 0 and st.sign * w_bar <= 0:
            w_bar = st.sign * 1.0
        dw = spla.lsqr(a, rhs - w_bar * one, damp=0.1, atol=1e-12, btol=1e-12, iter_lim=20000)[0]
        w = w_bar + dw
        if st.sign != 0:
            w = st.sign * np.maximum(st.sign * w, 1e-2 * abs(w_bar))
        return w

    def set_fair_factor(self, factor: float) -> bool:
        """Scale the fairness weight by ``factor``; True when the weights changed."""
        is_fair = np.array([t.name == "fair" for t in self.terms])
        if not is_fair.any() or factor == self._fair_factor:
            return False
        self._fair_factor = factor
        self._set_weights(np.where(is_fair, self.sqrt_w * np.sqrt(factor), self.sqrt_w))
        return True

    def _set_weights(self, sqrt_w: np.ndarray) -> None:
        self._row_weight = np.concatenate(
            [np.full(t.n_residuals, s) for t, s in zip(self.terms, sqrt_w, strict=True)]
        )
        self._entry_weight = np.concatenate(
            [np.full(t.rows.size, s) for t, s in zip(self.terms, sqrt_w, strict=True)]
        )[self._keep_all]

    def update(self, x: np.ndarray) -> None:
        for t in self.terms:
            t.update(x)

    def evaluate(self, x: np.ndarray, *, jacobian: bool = True):
        rs, vs = [], []
        for t in self.terms:
            r, v = t.evaluate(x)
            rs.append(r)
            vs.append(v)
        r = np.concatenate(rs)
        energies = {t.name: float(ri @ ri) for t, ri in zip(self.terms, rs, strict=True)}
        rw = r * self._row_weight
        if not jacobian:
            return rw, energies, None
        raw = np.concatenate(vs)[self._keep_all] * self._entry_weight
        return rw, energies, self.normal.jacobian_values(raw)

    def n_constraints(self) -> int:
        return int(self.n_rows)

    def unscale(self, x: np.ndarray) -> dict:
        lay = self.layout
        verts = lay.vertices(x) * self.scale + self.center
        # fixed coordinates come back bit-identical, not through the scaling round trip
        fixed = self.fixed_var[: 3 * lay.n_vertices].reshape(-1, 3)
        verts[fixed] = self.v_start[fixed]
        out = {"vertices": verts}
        out["face_normals"] = None
        if lay.n_face_normals:
            fn = lay.face_normals(x).copy()
            out["face_normals"] = fn / np.linalg.norm(fn, axis=1, keepdims=True)
        pn = lay.plane_normals(x).copy()
        nn = np.linalg.norm(pn, axis=1, keepdims=True) if pn.size else np.ones((0, 1))
        out["plane_normals"] = pn / np.maximum(nn, 1e-300)
        out["plane_offsets"] = (
            lay.plane_offsets(x) * self.scale / nn.ravel() + out["plane_normals"] @ self.center
            if pn.size
            else np.zeros(0)
        )
        out["forces"] = None
        out["loads"] = None
        if self.static is not None:
            out["forces"] = self.static.forces(x) * self.load_scale / self.scale
            out["loads"] = self.static.loads * self.load_scale
        return out


def iter_solve(
    problem: Problem, *, options: SolveOptions | None = None, **kw
) -> Generator[Progress, None, Result]:
    """Optimise ``problem``; yield a :class:`Progress` per accepted iteration, return a Result.

    Keyword arguments are :class:`SolveOptions` fields (``iterations``, ``damping``, ...).
    Closing the generator cancels the run between iterations.
    """
    if options is None:
        try:
            options = SolveOptions(**kw)
        except TypeError as exc:
            raise InputError(f"unknown solver option: {exc}") from None
    elif kw:
        options = dataclasses.replace(options, **kw)
    t_start = time.perf_counter()
    asm = _Assembly(problem)
    x = asm.x0.copy()
    free = asm.free_idx
    solver = SPDSolver(asm.normal.upper, backend=options.backend)
    history: list[dict[str, float]] = []
    status, message = "max_iterations", ""
    it = 0
    mu_next = options.damping
    try:
        asm.update(x)
        r, energies, jv = asm.evaluate(x)
        history.append(energies)
        total = float(r @ r)
        if not np.isfinite(total):
            raise InputError(
                "the initial mesh gives non-finite energies (check coordinates, loads and forces)"
            )
        while it < options.iterations:
            t0 = time.perf_counter()
            g = asm.normal.gradient(jv, r)
            mu = mu_next
            accepted = False
            for _ in range(options.max_retries + 1):
                a_data = asm.normal.normal_matrix(jv, mu)
                delta = solver.solve(a_data, -g)
                if np.all(np.isfinite(delta)):
                    x_new = x.copy()
                    x_new[free] += delta
                    r_new, e_new, _ = asm.evaluate(x_new, jacobian=False)
                    t_new = float(r_new @ r_new)
                    if np.isfinite(t_new) and t_new <= total * (1 + 1e-10) + 1e-300:
                        accepted = True
                        break
                mu *= 10.0
            if not accepted:
                status = "diverged"
                message = (
                    f"iteration {it + 1}: no step reduced the energy even with damping "
                    f"{mu / 10:.1e}; the last accepted state is returned"
                )
                break
            it += 1
            # Marquardt's rule: after a rejected step the damping rose tenfold; after an accepted
            # one it relaxes tenfold toward the base value for the next iteration
            mu_next = max(options.damping, mu / 10.0)
            step = float(np.linalg.norm(delta))
            decrease = (total - t_new) / max(total, 1e-300)  # both at this iteration's weights
            x = x_new
            # the next iteration's fairness weight (continuation) before the one evaluation
            asm.set_fair_factor(max(options.fair_floor, options.fair_decay**it))
            asm.update(x)
            r, energies, jv = asm.evaluate(x)
            new_total = float(r @ r)
            history.append(energies)
            yield Progress(
                iteration=it,
                energies=dict(energies),
                total=new_total,
                vertices=asm.unscale(x)["vertices"],
                step_norm=step,
                damping=mu,
                seconds=time.perf_counter() - t0,
            )
            total = new_total
            if total < 1e-28 or (0 <= decrease < options.tolerance):
                status = "converged"
                message = f"converged after {it} iterations"
                break
        else:
            message = f"stopped after {it} iterations"
    except GeneratorExit:
        solver.close()
        raise
    finally:
        solver.close()
    if status == "max_iterations" and not message:
        message = f"stopped after {it} iterations"
    out = asm.unscale(x)
    return Result(
        mesh=problem.mesh.with_vertices(out["vertices"]),
        vertices=out["vertices"],
        face_normals=out["face_normals"],
        plane_normals=out["plane_normals"],
        plane_offsets=out["plane_offsets"],
        planes=asm.planes,
        forces=out["forces"],
        loads=out["loads"],
        energies=history[-1],
        history=tuple(history),
        iterations=it,
        status=status,
        message=message,
        backend=solver.backend,
        seconds=time.perf_counter() - t_start,
        n_variables=int(free.size),
        n_constraints=asm.n_constraints(),
    )


def solve(problem: Problem, *, options: SolveOptions | None = None, **kw) -> Result:
    """Run :func:`iter_solve` to the end and return its :class:`Result`."""
    gen = iter_solve(problem, options=options, **kw)
    while True:
        try:
            next(gen)
        except StopIteration as stop:
            return stop.value
