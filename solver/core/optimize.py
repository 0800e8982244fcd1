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

A run has two phases.

1. **Weighted**: the λ-weighted energy of Eq. (16), with the fairness continuation, until the
   objective has stopped falling (an iteration gains less than ``SolveOptions.decrease``) or
   ``iterations`` is reached.  A penalty balance leaves the hard constraints at 1e-5–1e-4.
2. **Constraints** (guided projection, Tang et al. 2014): Gauss–Newton on the hard constraints
   (E_PP, E_PQ, E_orth, E_static, whichever are active and not listed in ``Problem.soft``),

       min ‖J_c δ + r_c‖² + ε² ‖δ‖² + κ_k Σ_soft λ_t ‖J_t δ + r_t‖²,

   with ε² = ``projection_damping`` (the distance to the current mesh) and the soft terms
   (fairness, closeness, handles) at κ_k = ``projection_soft`` · 100^−k.  The normal equations
   have the pattern of the weighted phase, so its symbolic analysis is reused.  It stops when
   every constraint is within ``tolerance`` in its own scale-free measure (δ_f, δ_P,
   equilibrium over the mean load, diagonal difference over the mean diagonal): the run has
   ``"converged"``.  A phase that stops gaining, finds no step, or uses up
   ``projection_iterations`` leaves the run ``"stalled"``, with the worst constraint and where
   it is (:attr:`Result.worst`); so does a result whose mean distance to the reference exceeds
   ``closeness`` of its diagonal (the constraints were met by leaving the design).

Long work is a generator: :func:`iter_solve` yields a :class:`Progress` once per iteration and
returns a :class:`Result`; close the generator to cancel; :func:`solve` is the plain wrapper.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Generator

import numpy as np
import scipy.sparse as sp

from solver.core.curves import SegmentSet
from solver.core.energies import (
    BoundaryCurve,
    EdgeSpacing,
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
    curve_sides,
)
from solver.core.errors import InputError
from solver.core.linalg import SPDSolver
from solver.core.metrics import best_fit_plane
from solver.core.problem import (
    PlaneConstraint,
    Problem,
    Progress,
    Result,
    SolveOptions,
    Weights,
    checked_indices,
    plane_constraints,
)
from solver.core.stages import drain

__all__ = [
    "Assembly",
    "constraint_summary",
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

    def jacobian(self, jv: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix((jv, (self.j_rows, self.j_cols)), shape=(self.n_rows, self.n_cols))


class Assembly:
    """Variables, terms and their fixed Jacobian pattern for one problem (scaled units)."""

    def __init__(self, problem: Problem):
        self.problem = problem
        mesh = problem.mesh
        w = problem.weights
        v0 = mesh.vertices.copy()
        ground = checked_indices(problem.ground, "ground", mesh.n_vertices)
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
            n_face_normals=mesh.n_faces + mesh.n_polygons if use_pq else 0,
            n_planes=len(planes),
            n_force=n_e,
        )
        x = np.zeros(lay.size)
        x[: 3 * mesh.n_vertices] = vs.ravel()
        fixed_var = np.zeros(lay.size, bool)
        fixed_v = checked_indices(problem.fixed, "fixed", mesh.n_vertices)
        fixed_var[(3 * fixed_v[:, None] + np.arange(3)).ravel()] = True
        fixed_var[3 * ground + 2] = True

        terms: list[tuple[Term, float]] = []
        if planes:
            pn = np.zeros((len(planes), 3))
            po = np.zeros(len(planes))
            for k, pc in enumerate(planes):
                pts = vs[pc.vertices]
                n, d, _ = best_fit_plane(pts)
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
            # a polygon's vector area (Newell) gives its normal
            pnrm = [np.cross(vs[p], vs[np.roll(p, -1)]).sum(axis=0) for p in mesh.polygons]
            fnrm = np.concatenate([fnrm, np.reshape(pnrm, (-1, 3))])
            fnrm /= np.maximum(np.linalg.norm(fnrm, axis=1, keepdims=True), 1e-300)
            x[lay.off_face_normals : lay.off_plane_normals] = fnrm.ravel()
            terms.append((FacePlanarity(lay, f, mesh.polygons), w.pq))
        if w.orth > 0:
            terms.append((Orthogonality(lay, mesh.faces), w.orth))
        self.static = None
        self.load_scale = 1.0
        if use_static:
            supports = checked_indices(problem.supports, "supports", mesh.n_vertices)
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
            terms.append(
                (
                    Fairness(
                        lay,
                        mesh.with_vertices(vs),
                        boundary_polylines=problem.fair_boundary,
                        uneven=problem.uneven,
                    ),
                    w.fair,
                )
            )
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
        on_curve = checked_indices(problem.boundary_vertices, "boundary_vertices", mesh.n_vertices)
        on_curve = np.setdiff1d(on_curve, fixed_v)
        if problem.boundary_curves and on_curve.size and w.boundary > 0:
            a = np.concatenate([np.asarray(c, float) for c in problem.boundary_curves])
            b = np.concatenate(
                [np.roll(np.asarray(c, float), -1, axis=0) for c in problem.boundary_curves]
            )
            curves = SegmentSet(
                (a - self.center) / self.scale, (b - self.center) / self.scale, max_length=1.0
            )
            terms.append(
                (
                    BoundaryCurve(
                        lay,
                        curves,
                        on_curve,
                        vs[on_curve],
                        hard=bool(problem.boundary_hard),
                        sides=curve_sides(
                            [len(c) for c in problem.boundary_curves], problem.boundary_corners
                        ),
                    ),
                    w.boundary,
                )
            )
        if problem.min_spacing > 0:
            length = np.linalg.norm(vs[mesh.edges[:, 1]] - vs[mesh.edges[:, 0]], axis=1)
            terms.append(
                (
                    EdgeSpacing(lay, mesh.edges, problem.min_spacing * length),
                    w.pq if w.pq > 0 else 1.0,
                )
            )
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
        soft = set(problem.soft)
        self.hard = np.array([t.constraint and t.name not in soft for t in self.terms], bool)
        self.x0 = x
        self.fixed_var = fixed_var
        free_idx = np.flatnonzero(~fixed_var)
        if free_idx.size == 0:
            raise InputError("every variable is fixed: there is nothing to optimise")
        self.free_idx = free_idx
        col_map = -np.ones(lay.size, np.int64)
        col_map[free_idx] = np.arange(free_idx.size)
        # the face normals, 3 × 3 blocks of the normal equations coupled only to their face's
        # vertices: the linear solver eliminates them first (a Schur complement)
        normal_cols = col_map[lay.off_face_normals : lay.off_plane_normals].reshape(-1, 3)
        self.eliminable = normal_cols[(normal_cols >= 0).all(axis=1)]
        rows, cols, self._keep, self.row_offsets = [], [], [], [0]
        for t in self.terms:
            rows.append(t.rows + self.row_offsets[-1])
            c = col_map[t.cols]
            zero = t.always_zero(x, fixed_var)
            self._keep.append((c >= 0) if zero is None else (c >= 0) & ~zero)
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

    def set_phase_weights(self, soft_factor: float) -> None:
        """The constraint phase's weights: hard terms as given, soft ones times ``soft_factor``
        (fairness also keeps its continuation factor)."""
        factor = np.where(self.hard, 1.0, soft_factor)
        is_fair = np.array([t.name == "fair" for t in self.terms])
        factor = np.where(is_fair, factor * self._fair_factor, factor)
        self._set_weights(self.sqrt_w * np.sqrt(factor))

    def violations(self, x: np.ndarray) -> dict[str, tuple[Term, np.ndarray, np.ndarray]]:
        """``{term name: (term, violation per element, element ids)}`` of the hard terms."""
        out = {}
        for t, hard in zip(self.terms, self.hard, strict=True):
            if hard:
                values, ids = t.violation(x)
                out[t.name] = (t, np.nan_to_num(values, nan=np.inf), ids)
        return out

    def worst_violation(self, x: np.ndarray) -> float:
        viol = self.violations(x)
        return max((float(v.max()) for _, v, _ in viol.values() if v.size), default=0.0)

    def distance_to_reference(self, x: np.ndarray) -> float | None:
        """Mean distance of the movable vertices to the reference over its diagonal, or None."""
        if self.reference is None:
            return None
        rv = self.reference.vertices
        diag = float(np.linalg.norm(rv.max(axis=0) - rv.min(axis=0)))
        sq, _, _ = self.reference.closest_points(self.layout.vertices(x))
        return float(np.sqrt(sq).mean() / max(diag, 1e-300))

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
        rw = r * self._row_weight
        if not jacobian:  # a trial step: its total only
            return rw, None, None
        energies = {t.name: float(ri @ ri) for t, ri in zip(self.terms, rs, strict=True)}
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
            # (a face whose normal variable went to zero, a degenerate face, keeps a zero one)
            out["face_normals"] = fn / np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)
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


def constraint_summary(asm: Assembly, x: np.ndarray) -> tuple[dict[str, dict], dict | None]:
    """Each hard constraint's worst measure and where it is, and the worst of all.

    ``{term: {"measure", "max", <element>: id, "position": [x, y, z]}}``, the element being a
    face (its centroid), a plane (the centroid of its vertices; also its family and index) or a
    vertex; the worst is the same record with ``"term"``.
    """
    verts = asm.unscale(x)["vertices"]
    mesh = asm.problem.mesh
    out: dict[str, dict] = {}
    for name, (term, values, ids) in asm.violations(x).items():
        if values.size == 0:
            continue
        k = int(np.argmax(values))
        el = int(ids[k])
        rec: dict = {"measure": term.measure, "max": float(values[k]), term.element: el}
        if term.element == "face":
            face = mesh.faces[el] if el < mesh.n_faces else mesh.polygons[el - mesh.n_faces]
            pos = verts[face].mean(axis=0)
        elif term.element == "plane":
            pc = asm.planes[el]
            pos = verts[pc.vertices].mean(axis=0)
            rec["family"], rec["index"] = pc.family, int(pc.index)
        else:
            pos = verts[el]
        rec["position"] = [float(c) for c in pos]
        out[name] = rec
    if not out:
        return out, None
    name = max(out, key=lambda k: out[k]["max"])
    return out, {"term": name, **out[name]}


def _where(worst: dict | None) -> str:
    if worst is None:
        return ""
    el = next(k for k in ("face", "plane", "vertex") if k in worst)
    at = f"{el} {worst[el]}"
    if el == "plane" and worst.get("family"):
        at += f" (family {worst['family']}, index {worst['index']})"
    return f"{worst['measure']} = {worst['max']:.2e} at {at}"


class _Stepper:
    """Damped Gauss–Newton steps on one assembly: a step is accepted when it lowers the total."""

    def __init__(self, asm: Assembly, solver: SPDSolver, options: SolveOptions):
        self.asm, self.solver, self.options = asm, solver, options

    def evaluate(self, x: np.ndarray):
        self.asm.update(x)
        r, energies, jv = self.asm.evaluate(x)
        return r, energies, jv, float(r @ r)

    def step(self, x, r, jv, total, mu, *, line_search: bool = False):
        """(accepted, x_new, delta, total_new at these weights, damping used, the damping for
        the next step).

        A rejected step raises the damping tenfold and is solved again; with ``line_search``
        shorter steps along the same direction are tried first (the constraint phase: its
        Gauss–Newton direction is good where the full step overshoots a curved constraint).

        The next damping (``SolveOptions.damping_rule``): "relax", a tenth of the one used;
        "gain", by the accepted step's gain ratio ρ, its decrease of the total over the
        decrease its linear model predicts (Nielsen's rule: μ · max(1/3, 1 − (2ρ − 1)³), four
        times μ for ρ ≤ 0).  Relaxing tenfold after every accepted step had most steps of a
        P+PQ+F run on walls rejected once (the ellipse vault cut to its walls, 30 planes: 557
        factorisations for 283 weighted steps; by the gain ratio 187 for 158, and the whole
        run in 17 s instead of 44 s).  On P+PQ in sectors the gain rule's smaller steps ended
        the weighted phase early and the faces missed planarity (the lilium roof, δ_f 7e-2),
        so it is not the default.
        """
        g = self.asm.normal.gradient(jv, r)
        fractions = (1.0, 0.5, 0.25) if line_search else (1.0,)
        for _ in range(self.options.max_retries + 1):
            a_data = self.asm.normal.normal_matrix(jv, mu)
            delta = self.solver.solve(a_data, -g)
            if np.all(np.isfinite(delta)):
                gd, dd = float(g @ delta), float(delta @ delta)
                for a in fractions:
                    x_new = x.copy()
                    x_new[self.asm.free_idx] += a * delta
                    r_new, _, _ = self.asm.evaluate(x_new, jacobian=False)
                    t_new = float(r_new @ r_new)
                    if np.isfinite(t_new) and t_new <= total * (1 + 1e-10) + 1e-300:
                        if self.options.damping_rule == "relax":
                            return True, x_new, a * delta, t_new, mu, mu / 10.0
                        # the model's decrease for the step a·δ: (JᵀJ + μI)δ = −g gives
                        # ‖r‖² − ‖r + aJδ‖² = −(2a − a²) g·δ + a² μ ‖δ‖²
                        predicted = -(2 * a - a * a) * gd + a * a * mu * dd
                        rho = (total - t_new) / predicted if predicted > 0 else 0.0
                        nxt = mu * max(1 / 3, 1 - (2 * rho - 1) ** 3) if rho > 0 else 4.0 * mu
                        return True, x_new, a * delta, t_new, mu, nxt
            mu *= 10.0
        return False, x, None, total, mu / 10.0, mu / 10.0


def iter_solve(
    problem: Problem, *, options: SolveOptions | None = None, **kw
) -> Generator[Progress, None, Result]:
    """Optimise ``problem``; yield a :class:`Progress` per accepted iteration, return a Result.

    Keyword arguments are :class:`SolveOptions` fields (``iterations``, ``tolerance``, ...).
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
    asm = Assembly(problem)
    x = asm.x0.copy()
    solver = SPDSolver(asm.normal.upper, backend=options.backend, blocks=asm.eliminable)
    stepper = _Stepper(asm, solver, options)
    history: list[dict[str, float]] = []
    status, message = "", ""
    it = 0
    phase_start: int | None = None
    phase_its = 0
    weighted_energies: dict[str, float] | None = None
    fair_settled_at = (
        int(np.ceil(np.log(options.fair_floor) / np.log(options.fair_decay)))
        if 0 < options.fair_decay < 1 and options.fair_floor > 0
        else 0
    )
    has_fair = any(t.name == "fair" for t in asm.terms)
    try:
        r, energies, jv, total = stepper.evaluate(x)
        history.append(energies)
        if not np.isfinite(total):
            raise InputError(
                "the initial mesh gives non-finite energies (check coordinates, loads and forces)"
            )
        # ---------------------------------------------------------------- weighted phase
        mu_next = options.damping
        stopped_falling = False
        while it < options.iterations:
            t0 = time.perf_counter()
            ok, x_new, delta, t_new, mu, mu_next = stepper.step(x, r, jv, total, mu_next)
            if not ok:
                status = "diverged"
                message = (
                    f"iteration {it + 1}: no step reduced the energy even with damping "
                    f"{mu:.1e}; the last accepted state is returned"
                )
                break
            it += 1
            # Marquardt's rule: after a rejected step the damping rose tenfold; after an accepted
            # one it follows the step's gain ratio, not below the base value
            mu_next = max(options.damping, mu_next)
            decrease = (total - t_new) / max(total, 1e-300)  # both at this iteration's weights
            x = x_new
            # the next iteration's fairness weight (continuation) before the one evaluation
            asm.set_fair_factor(max(options.fair_floor, options.fair_decay**it))
            r, energies, jv, total = stepper.evaluate(x)
            history.append(energies)
            yield Progress(
                iteration=it,
                energies=dict(energies),
                total=total,
                vertices=asm.unscale(x)["vertices"],
                step_norm=float(np.linalg.norm(delta)),
                damping=mu,
                seconds=time.perf_counter() - t0,
            )
            settled = not has_fair or it >= fair_settled_at
            if total < 1e-28 or (settled and 0 <= decrease < options.decrease):
                stopped_falling = True
                break
        weighted_energies = dict(energies)
        # ------------------------------------------------------------- constraint phase
        hard = bool(asm.hard.any())
        reason = ""
        worst = asm.worst_violation(x) if hard else 0.0
        if status != "diverged" and hard and worst > options.tolerance:
            if not options.exact:
                reason = "the constraint phase is off and the penalty balance leaves them there"
            elif options.projection_iterations == 0:
                reason = "the constraint phase has no iterations"
            else:
                phase_start = len(history) - 1
                kappa = options.projection_soft
                asm.set_phase_weights(kappa)
                solver.invalidate()  # the weights changed: factorise
                r, energies, jv, total = stepper.evaluate(x)
                mu = options.projection_damping
                best, slow = total, 0
                while True:
                    t0 = time.perf_counter()
                    ok, x_new, delta, _, mu_used, mu = stepper.step(
                        x, r, jv, total, mu, line_search=True
                    )
                    if not ok:
                        reason = "no step of the constraint phase reduced the constraint residuals"
                        break
                    x = x_new
                    it += 1
                    phase_its += 1
                    mu = max(options.projection_damping, mu)
                    kappa *= 0.01
                    asm.set_phase_weights(kappa)
                    solver.invalidate()  # weights changed a hundredfold: factorise
                    r, energies, jv, total = stepper.evaluate(x)
                    worst = asm.worst_violation(x)
                    history.append(energies)
                    yield Progress(
                        iteration=it,
                        energies=dict(energies),
                        total=total,
                        vertices=asm.unscale(x)["vertices"],
                        step_norm=float(np.linalg.norm(delta)),
                        damping=mu_used,
                        seconds=time.perf_counter() - t0,
                        phase="constraints",
                        violation=worst,
                    )
                    if worst <= options.tolerance:
                        break
                    # a step that gains less than 10 % on the residual norm (the phase's
                    # objective, its constraints' residuals with a trace of the soft terms) is
                    # slow; four in a row mean the constraints cannot be met from here.  The
                    # worst measure alone may rise while the residuals fall as a whole.
                    slow = slow + 1 if total > 0.81 * best else 0
                    best = min(best, total)
                    if slow >= 4:
                        reason = "the constraint phase stopped gaining"
                        break
                    if phase_its >= options.projection_iterations:
                        reason = (
                            f"the constraints were not met in {phase_its} iterations of the "
                            "constraint phase"
                        )
                        break
    except GeneratorExit:
        solver.close()
        raise
    finally:
        solver.close()
    constraints, worst_rec = constraint_summary(asm, x)
    closeness = asm.distance_to_reference(x)
    met = worst_rec is None or worst_rec["max"] <= options.tolerance
    counts = f"{it - phase_its} weighted" + (
        f" + {phase_its} constraint iterations" if phase_its else " iterations"
    )
    if status == "diverged":
        pass
    elif not met:
        status = "stalled"
        message = (
            f"stalled after {counts}: {reason or 'the constraints are not met'}; worst "
            f"{_where(worst_rec)} (tolerance {options.tolerance:.0e})"
        )
    elif closeness is not None and options.closeness is not None and closeness > options.closeness:
        status = "stalled"
        message = (
            f"stalled after {counts}: the constraints hold, but the mesh lies "
            f"{100 * closeness:.2g} % of the diagonal from the design on average (more than "
            f"{100 * options.closeness:.2g} %): it left the design to meet them"
        )
    elif stopped_falling or worst_rec is not None:
        status = "converged"
        message = f"converged after {counts}" + (
            f": constraints within {options.tolerance:.0e}" if worst_rec is not None else ""
        )
        if not stopped_falling and options.iterations > 0:
            message += (
                f"; the weighted phase reached its cap of {options.iterations} iterations while "
                "its objective was still falling"
            )
    else:
        status = "max_iterations"
        message = f"stopped after {counts}"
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
        n_variables=int(asm.free_idx.size),
        n_constraints=asm.n_constraints(),
        phase_start=phase_start,
        phase_iterations=phase_its,
        tolerance=options.tolerance,
        constraints=constraints,
        worst=worst_rec,
        weighted_energies=weighted_energies,
        closeness=closeness,
    )


def solve(problem: Problem, *, options: SolveOptions | None = None, **kw) -> Result:
    """Run :func:`iter_solve` to the end and return its :class:`Result`."""
    return drain(iter_solve(problem, options=options, **kw))
