"""PP+90° meshes by propagation from a boundary polyline (paper Section 4.2.1, Fig. 17).

Two families of planes are prescribed, ``U_0, U_1, …`` and ``V_0, V_1, …`` (the paper counts from
1; indices here start at 0).  The vertex ``v_ij`` of the mesh must lie on the line
``l_ij = U_i ∩ V_j``, so that the polyline ``v_i0, v_i1, …`` lies in ``U_i`` and the polyline
``v_0j, v_1j, …`` in ``V_j``: a PP mesh by construction.  Discrete orthogonality asks for equal
diagonals in every face (Eq. 10, Fig. 16):

    |v_{i,j} − v_{i−1,j−1}| = |v_{i−1,j} − v_{i,j−1}|,

so, given ``v_{i−1,j−1}``, ``v_{i−1,j}`` and ``v_{i,j−1}``, the vertex ``v_ij`` lies on the sphere
about ``v_{i−1,j−1}`` whose radius is the known diagonal — and on ``l_ij``: a quadratic equation
with two, one or no solutions (Fig. 17(a)).  Two: the fairer one is kept (smaller second
differences, i.e. closer to the linear extrapolations); none: the centre is projected orthogonally
onto the line and the vertex is flagged.  Each new polyline is then re-optimised for fairness
under its constraints — every vertex keeps to its line (one parameter ``t_j`` per vertex,
``v_ij = p_ij + t_j d_ij``) and every new face keeps equal diagonals — which moves the first vertex
(on ``V_0``) along its line; this is a small equality-constrained least-squares problem solved by
sequential quadratic programming.  The row is then rebuilt by the sphere construction from the
moved first vertex and optimised again, keeping the fairer feasible result, so that the root
choices along the row agree with the optimised start.  Where the construction breaks down (no line, no equal-diagonal
position, a fold, a collapsed edge) the propagation stops and says where and why.

Index conventions: ``points[i, j]`` is the paper's ``v_{i+1, j+1}`` and lies on ``U_i ∩ V_j``; the
mesh is built as ``QuadMesh.from_grid(points.transpose(1, 0, 2))`` so that its family ``U`` (lines
``grid j = const``) are the polylines in the planes ``U_i`` and its ``Polyline.index`` is ``i``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.planes import PlaneFamily  # the one plane family of the package (re-exported here)

__all__ = [
    "PlaneFamily",
    "PropagationFailure",
    "PropagationResult",
    "plane_lines",
    "propagate",
]


def plane_lines(u_planes: PlaneFamily, v_planes: PlaneFamily, reference=None):
    """The lines ``l_ij = U_i ∩ V_j`` for all pairs.

    Parameters
    ----------
    reference : (3,) or (nu, nv, 3) array_like, optional
        Each line's base point is the foot of the reference point on it (default: the origin).

    Returns
    -------
    points : (nu, nv, 3)
        Base points ``p_ij`` on the lines (NaN where the planes are parallel).
    directions : (nu, nv, 3)
        Unit directions ``d_ij ∝ n_U × n_V``.
    sines : (nu, nv)
        ``|n_U × n_V|``, the sine of the angle between the planes (0: no line).
    """
    nu, nv = u_planes.normals, v_planes.normals
    cr = np.cross(nu[:, None, :], nv[None, :, :])
    s = np.linalg.norm(cr, axis=2)
    ok = s > 1e-9
    d = np.where(ok[..., None], cr / np.where(ok, s, 1.0)[..., None], np.nan)
    ou = u_planes.offsets[:, None, None]
    ov = v_planes.offsets[None, :, None]
    # the point of the line nearest the origin: (o_U (n_V × c) + o_V (c × n_U)) / |c|²
    p0 = (
        ou * np.cross(np.broadcast_to(nv[None], cr.shape), cr)
        + ov * np.cross(cr, np.broadcast_to(nu[:, None], cr.shape))
    ) / np.where(ok, s * s, 1.0)[..., None]
    if reference is not None:
        r = np.broadcast_to(np.asarray(reference, np.float64), p0.shape)
        p0 = p0 + np.einsum("ijk,ijk->ij", r - p0, d)[..., None] * d
    p0 = np.where(ok[..., None], p0, np.nan)
    return p0, d, s


# ---------------------------------------------------------------------------------- results
@dataclass(frozen=True)
class PropagationFailure:
    """Where and why the propagation broke down: vertex ``v_ij`` on ``U_i ∩ V_j`` (0-based)."""

    u_index: int
    v_index: int
    reason: str
    value: float = float("nan")

    def as_dict(self) -> dict[str, Any]:
        value = self.value if np.isfinite(self.value) else None
        return {
            "u_index": self.u_index,
            "v_index": self.v_index,
            "reason": self.reason,
            "value": value,
        }


@dataclass(frozen=True, eq=False)
class PropagationResult:
    """Outcome of :func:`propagate`.

    Attributes
    ----------
    mesh : QuadMesh or None
        The PP+90° mesh, ``None`` when the propagation broke down.
    points : (nu, nv, 3) ndarray
        ``points[i, j]`` on ``U_i ∩ V_j``; rows that could not be completed are NaN.
    failures : tuple of PropagationFailure
        Empty on success.
    stats : dict
        ``rows_completed``, ``two_roots``, ``one_root``, ``projected`` (list of ``(i, j)`` whose
        sphere missed the line during the construction; the re-optimisation may have repaired
        them), ``iterations`` (per row), ``first_vertex_moves`` (how far the re-optimisation
        moved ``v_i0`` along its line), ``max_relative_diagonal_residual``,
        ``max_line_distance``, ``boundary_shift``, ``warnings``.
    """

    mesh: QuadMesh | None
    points: np.ndarray
    failures: tuple[PropagationFailure, ...]
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.failures

    @property
    def grid(self) -> np.ndarray:
        """``points`` in the ``QuadMesh.from_grid`` layout, ``(nv, nu, 3)``."""
        return self.points.transpose(1, 0, 2)


# ---------------------------------------------------------------------------------- the row solve
class _RowProblem:
    """Vertices ``v_j = p_j + t_j d_j`` of a new row ``i`` and its equal-diagonal constraints.

    Face ``j`` (between columns ``j`` and ``j + 1``) has the corners ``prev_j, prev_{j+1},
    v_{j+1}, v_j``; its constraint is ``C_j = |v_{j+1} − prev_j|² − |v_j − prev_{j+1}|²``.
    """

    def __init__(self, p, d, prev, prev2, *, row_weight, offset_weight, column_weight):
        self.p, self.d, self.prev = p, d, prev
        n = p.shape[0]
        self.n = n
        rows, cols, vals, rhs = [], [], [], []
        r0 = 0
        # second differences along the new row, of the points and of the offsets to ``prev``
        if n >= 3:
            k = np.arange(1, n - 1)
            for w, base in ((row_weight, 0.0), (offset_weight, 1.0)):
                if w <= 0:
                    continue
                sw = np.sqrt(w)
                for c in range(3):
                    rr = r0 + (k - 1) * 3 + c
                    for off, coef in ((-1, 1.0), (0, -2.0), (1, 1.0)):
                        rows.append(rr)
                        cols.append(k + off)
                        vals.append(sw * coef * d[k + off, c])
                    const = p[k - 1, c] - 2 * p[k, c] + p[k + 1, c]
                    const = const - base * (prev[k - 1, c] - 2 * prev[k, c] + prev[k + 1, c])
                    rhs.append((rr, -sw * const))
                r0 += 3 * (n - 2)
        # second differences across the rows: v_j − 2 prev_j + prev2_j
        if prev2 is not None and column_weight > 0:
            sw = np.sqrt(column_weight)
            k = np.arange(n)
            for c in range(3):
                rr = r0 + k * 3 + c
                rows.append(rr)
                cols.append(k)
                vals.append(sw * d[k, c])
                rhs.append((rr, -sw * (p[k, c] - 2 * prev[k, c] + prev2[k, c])))
            r0 += 3 * n
        self.n_res = r0
        if r0:
            self.A = sp.csr_matrix(
                (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(r0, n)
            )
            b = np.zeros(r0)
            for rr, val in rhs:
                b[rr] = val
            self.b = b
        else:
            self.A = sp.csr_matrix((0, n))
            self.b = np.zeros(0)

    def vertices(self, t):
        return self.p + t[:, None] * self.d

    def constraints(self, t):
        v = self.vertices(t)
        d1 = v[1:] - self.prev[:-1]
        d2 = v[:-1] - self.prev[1:]
        c = np.einsum("ij,ij->i", d1, d1) - np.einsum("ij,ij->i", d2, d2)
        m = self.n - 1
        j = np.arange(m)
        jac = sp.csr_matrix(
            (
                np.concatenate(
                    [
                        2 * np.einsum("ij,ij->i", d1, self.d[1:]),
                        -2 * np.einsum("ij,ij->i", d2, self.d[:-1]),
                    ]
                ),
                (np.concatenate([j, j]), np.concatenate([j + 1, j])),
            ),
            shape=(m, self.n),
        )
        scale = 0.5 * (np.einsum("ij,ij->i", d1, d1) + np.einsum("ij,ij->i", d2, d2))
        return c, jac, scale

    def fairness(self, t) -> float:
        if not self.n_res:
            return 0.0
        r = self.A @ t - self.b
        return float(r @ r)


def _solve_kkt(kkt, rhs):
    """Sparse LU; a rank-deficient system (a constraint with zero gradient, e.g. where the line
    touches the sphere) falls back to the dense minimum-norm least-squares solution."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", spla.MatrixRankWarning)
        try:
            sol = spla.spsolve(kkt, rhs)
            if np.isfinite(sol).all():
                return sol
        except (spla.MatrixRankWarning, RuntimeError):
            pass
    sol, *_ = np.linalg.lstsq(kkt.toarray(), rhs, rcond=None)
    return sol if np.isfinite(sol).all() else None


def _solve_row(prob: _RowProblem, t, *, free, tol, max_iterations):
    """Newton–KKT (SQP with the exact Hessian of the Lagrangian) on ``min |A t − b|²`` subject
    to ``C(t) = 0`` over the free parameters, then a few minimum-norm Newton steps on ``C``
    alone to polish the constraints to machine precision.

    Returns ``(t, iterations, stationary, feasible)``: ``stationary`` when the steps became
    negligible, ``feasible`` when every ``|C_j| ≤ tol · mean(d1², d2²)``.
    """
    idx = np.flatnonzero(free)
    nf = idx.size
    m = prob.n - 1
    if prob.n_res:
        hess_f = (2.0 * (prob.A.T @ prob.A)).tocsr()[idx][:, idx]
    else:
        hess_f = sp.csr_matrix((nf, nf))
    reg = 1e-12 * max(1.0, float(abs(hess_f.diagonal()).max()) if nf else 1.0)
    t = t.copy()
    lam = np.zeros(m)
    length = float(np.abs(prob.prev).max()) + 1.0
    stationary = False
    it = 0
    while it < max_iterations:
        it += 1
        c, jac, scale = prob.constraints(t)
        jf = jac[:, idx]
        g = (2.0 * (prob.A.T @ (prob.A @ t - prob.b)))[idx] if prob.n_res else np.zeros(nf)
        # ∂²C_j/∂t_{j+1}² = 2, ∂²C_j/∂t_j² = −2 (unit line directions)
        hc = np.zeros(prob.n)
        hc[1:] += 2.0 * lam
        hc[:-1] -= 2.0 * lam
        hess = hess_f + sp.diags(hc[idx] + reg)
        kkt = sp.bmat([[hess, jf.T], [jf, None]], format="csc")
        sol = _solve_kkt(kkt, np.concatenate([-g, -c]))
        if sol is None:
            break
        step = sol[:nf]
        # keep steps modest: a long step would jump to the other sphere-line intersection
        cap = 0.25 * float(np.min(np.linalg.norm(np.diff(prob.vertices(t), axis=0), axis=1)))
        big = float(np.abs(step).max()) if nf else 0.0
        if big > cap > 0:
            step = step * (cap / big)
        t[idx] += step
        lam = sol[nf:]
        if big < 1e-12 * length and (np.abs(c) <= tol * scale).all():
            stationary = True
            break
    for _ in range(6):
        c, jac, scale = prob.constraints(t)
        if (np.abs(c) <= 1e-3 * tol * scale).all():
            break
        step, *_ = np.linalg.lstsq(jac[:, idx].toarray(), -c, rcond=None)
        if not np.isfinite(step).all():
            break
        t[idx] += step
    c, _, scale = prob.constraints(t)
    return t, it, stationary, bool((np.abs(c) <= tol * scale).all())


def _intersect(p, d, centre, radius):
    """Roots ``t`` of ``|p + t d − centre| = radius`` (unit ``d``), and the miss distance."""
    q = p - centre
    b = float(d @ q)
    dist2 = float(np.sum(np.cross(q, d) ** 2))
    disc = radius * radius - dist2
    if disc > 1e-14 * (radius * radius + dist2):
        s = np.sqrt(disc)
        return (-b - s, -b + s), 0.0
    if disc >= -1e-14 * (radius * radius + dist2):
        return (-b,), 0.0
    return (), float(np.sqrt(dist2) - radius)


def _construct_row(p, d, prev, prev2, t0):
    """The sphere–line construction of a row from its first parameter ``t0`` (Fig. 17(a)).

    Returns ``(t, misses, (two, one))``: the parameters, ``{j: miss distance}`` where the sphere
    missed the line (the centre was projected), and how many steps had two or one roots.  The
    loop is inherently serial along the row (each vertex needs the previous one).
    """
    nv = p.shape[0]
    t = np.zeros(nv)
    t[0] = t0
    row = np.empty((nv, 3))
    row[0] = p[0] + t0 * d[0]
    misses: dict[int, float] = {}
    two = one = 0
    for j in range(1, nv):
        radius = float(np.linalg.norm(prev[j] - row[j - 1]))
        roots, miss = _intersect(p[j], d[j], prev[j - 1], radius)
        if len(roots) == 2:
            two += 1
            scores = [_fairness_score(p[j] + r * d[j], row, j, prev, prev2) for r in roots]
            t[j] = roots[int(np.argmin(scores))]
        elif len(roots) == 1:
            one += 1
            t[j] = roots[0]
        else:
            t[j] = float(d[j] @ (prev[j - 1] - p[j]))  # projection of the centre onto the line
            misses[j] = miss
        row[j] = p[j] + t[j] * d[j]
    return t, misses, (two, one)


def _fairness_score(x, row, j, prev, prev2) -> float:
    """Squared distances of a candidate to the available linear extrapolations (Sec. 4.2.1)."""
    score = float(np.sum((x - (prev[j] + row[j - 1] - prev[j - 1])) ** 2))  # parallelogram
    if j >= 2:
        score += float(np.sum((x - (2 * row[j - 1] - row[j - 2])) ** 2))
    if prev2 is not None:
        score += float(np.sum((x - (2 * prev[j] - prev2[j])) ** 2))
    return score


def _extrapolated_first(p, d, prev, prev2) -> float:
    """``t_0`` of the linear extrapolation ``2 v_{i−1,0} − v_{i−2,0}`` projected onto ``l_i0``."""
    return float(d[0] @ (2 * prev[0] - prev2[0] - p[0]))


def _orthogonal_departure(p, d, prev, v_normal, u_normal, u_offset) -> float:
    """``t_0`` of the derived first vertex of row 1 on ``l_10``.

    Leave ``v_00`` at a right angle to the boundary inside ``V_0``, along ``n_V0 × (v_01 − v_00)``,
    until the plane ``U_1``.  When that direction is undefined (the boundary crosses ``V_0`` at a
    right angle) or runs parallel to ``U_1``, fall back to the foot of ``v_00`` on the line.
    """
    e = prev[1] - prev[0]
    g = np.cross(v_normal, e)
    gn = float(np.linalg.norm(g))
    denom = float(g @ u_normal)
    if gn < 1e-6 * np.linalg.norm(e) or abs(denom) < 1e-3 * gn:
        return 0.0
    s = (u_offset - float(u_normal @ prev[0])) / denom
    x = prev[0] + s * g
    return float(d[0] @ (x - p[0]))


def propagate(
    u_planes: PlaneFamily,
    v_planes: PlaneFamily,
    boundary,
    first_v=None,
    *,
    optimize_first: bool = True,
    row_weight: float = 0.0,
    offset_weight: float = 1.0,
    column_weight: float = 1.0,
    tol: float = 1e-11,
    max_iterations: int = 50,
    boundary_tol: float = 1e-6,
) -> PropagationResult:
    """Propagate a PP+90° mesh from a boundary polyline in ``U_0`` (Section 4.2.1, Fig. 17).

    Parameters
    ----------
    u_planes, v_planes : PlaneFamily
        The planes ``U_0 … U_{nu−1}`` of the polylines ``i = const`` and ``V_0 … V_{nv−1}``.
    boundary : (nv, 3) array_like
        The boundary polyline in ``U_0``; vertex ``j`` must lie on ``U_0 ∩ V_j`` (within
        ``boundary_tol`` times the boundary's size; it is projected onto the line).
    first_v : (3,) or (nu − 1, 3) or (nu, 3) array_like, optional
        A guess of the first vertex ``v_10`` of the other boundary (on ``V_0``), or one guess
        per row; each is projected onto its line ``U_i ∩ V_0``.  Derived when omitted: row 1
        leaves the boundary at a right angle inside ``V_0``, later rows extrapolate linearly.
    optimize_first : bool
        Re-optimise each new row for fairness including its first vertex (the paper's
        procedure; moves the guess along its line).  With ``False`` the first vertices stay at
        the guesses and every row is fully determined by equal diagonals.
    row_weight, offset_weight, column_weight : float
        Fairness weights of the re-optimisation: second differences along the new row, second
        differences of the offsets ``v_ij − v_{i−1,j}`` along the row (makes the new row bend like
        the previous one), and second differences across the rows ``v_ij − 2 v_{i−1,j} + v_{i−2,j}``.
        The row term is off by default: on its own it shrinks a row towards the axis of a pencil
        (a circle's second differences scale with its radius); the other two are scale-neutral.
    tol : float
        Largest accepted ``|C_j| / mean(d1², d2²)`` of the equal-diagonal constraint.

    Returns
    -------
    PropagationResult
    """
    if not isinstance(u_planes, PlaneFamily) or not isinstance(v_planes, PlaneFamily):
        raise InputError("u_planes and v_planes must be PlaneFamily objects")
    nu, nv = len(u_planes), len(v_planes)
    if nu < 2 or nv < 2:
        raise InputError(f"need at least 2 planes in each family, got {nu} U and {nv} V planes")
    bnd = np.asarray(boundary, np.float64)
    if bnd.shape != (nv, 3):
        raise InputError(
            f"the boundary must have one vertex per V plane, shape ({nv}, 3), got {bnd.shape}"
        )
    if not np.isfinite(bnd).all():
        raise InputError("the boundary has non-finite coordinates")
    size = float(np.linalg.norm(bnd.max(axis=0) - bnd.min(axis=0)))
    if size <= 0:
        raise InputError("the boundary polyline has zero extent")

    # the boundary on the lines U_0 ∩ V_j
    p0, d0, s0 = plane_lines(
        PlaneFamily(u_planes.normals[:1], u_planes.offsets[:1]), v_planes, reference=bnd[None]
    )
    if (s0[0] <= 1e-9).any():
        j = int(np.flatnonzero(s0[0] <= 1e-9)[0])
        raise InputError(f"planes U_0 and V_{j} are parallel: the boundary vertex {j} has no line")
    shift = np.linalg.norm(p0[0] - bnd, axis=1)
    if (shift > boundary_tol * size).any():
        j = int(np.argmax(shift))
        raise InputError(
            f"boundary vertex {j} is {shift[j]:.3g} away from the line U_0 ∩ V_{j} "
            f"(allowed {boundary_tol * size:.3g}): the boundary must lie on those lines"
        )
    points = np.full((nu, nv, 3), np.nan)
    points[0] = p0[0]

    guesses = None
    if first_v is not None:
        g = np.asarray(first_v, np.float64)
        if g.shape == (3,):
            guesses = {1: g}
        elif g.shape in ((nu - 1, 3), (nu, 3)):
            off = 1 if g.shape[0] == nu - 1 else 0
            guesses = {i: g[i - off] for i in range(1, nu)}
        else:
            raise InputError(
                f"first_v must have shape (3,), ({nu - 1}, 3) or ({nu}, 3), got {g.shape}"
            )
        if not np.isfinite(np.stack(list(guesses.values()))).all():
            raise InputError("first_v has non-finite coordinates")

    stats: dict[str, Any] = {
        "rows_completed": 1,
        "two_roots": 0,
        "one_root": 0,
        "projected": [],
        "iterations": [],
        "first_vertex_moves": [],
        "warnings": [],
        "boundary_shift": float(shift.max()),
    }
    failures: list[PropagationFailure] = []

    for i in range(1, nu):
        prev = points[i - 1]
        prev2 = points[i - 2] if i >= 2 else None
        u_i = PlaneFamily(u_planes.normals[i : i + 1], u_planes.offsets[i : i + 1])
        p, d, s = plane_lines(u_i, v_planes, reference=prev[None])
        p, d, s = p[0], d[0], s[0]
        if (s <= 1e-9).any():
            j = int(np.flatnonzero(s <= 1e-9)[0])
            failures.append(
                PropagationFailure(i, j, f"planes U_{i} and V_{j} are parallel: no line")
            )
            break
        # first vertex of the row
        if guesses is not None and i in guesses:
            t0 = float(d[0] @ (guesses[i] - p[0]))
        elif i == 1:
            t0 = _orthogonal_departure(
                p, d, prev, v_planes.normals[0], u_planes.normals[1], float(u_planes.offsets[1])
            )
        else:
            t0 = _extrapolated_first(p, d, prev, prev2)
        t, misses, counts = _construct_row(p, d, prev, prev2, t0)
        stats["two_roots"] += counts[0]
        stats["one_root"] += counts[1]
        stats["projected"].extend((i, j) for j in misses)

        prob = _RowProblem(
            p,
            d,
            prev,
            prev2,
            row_weight=row_weight,
            offset_weight=offset_weight,
            column_weight=column_weight,
        )
        free = np.ones(nv, bool)
        if not optimize_first:
            free[0] = False
        t_seq = t.copy()
        t_opt, iters, stationary, ok = _solve_row(
            prob, t, free=free, tol=tol, max_iterations=max_iterations
        )
        # the optimisation moved v_i0: rebuild the row from there with fair root choices (the
        # first pass may have taken other branches, or projected where the sphere missed) and
        # keep the fairer feasible result
        for _ in range(3 if optimize_first else 0):
            t_re, misses_re, _ = _construct_row(p, d, prev, prev2, float(t_opt[0]))
            if misses_re:
                break
            cand, it2, st2, ok2 = _solve_row(
                prob, t_re, free=free, tol=tol, max_iterations=max_iterations
            )
            iters += it2
            if ok2 and (not ok or prob.fairness(cand) < prob.fairness(t_opt) * (1 - 1e-9)):
                t_opt, ok, stationary = cand, True, st2
                continue
            break
        stats["iterations"].append(iters)
        if not ok and not misses:
            # the construction itself satisfied the constraints: keep it
            c, _, scale = prob.constraints(t_seq)
            if (np.abs(c) <= tol * scale).all():
                stats["warnings"].append(
                    f"row {i}: the fairness re-optimisation lost the constraints; kept the sphere construction"
                )
                t_opt, ok, stationary = t_seq, True, True
        elif ok and not stationary:
            stats["warnings"].append(
                f"row {i}: the fairness re-optimisation stopped after {iters} iterations before "
                "converging (constraints hold)"
            )
        if not ok:
            c, _, scale = prob.constraints(t_opt)
            rel = np.abs(c) / np.maximum(scale, 1e-300)
            bad = np.flatnonzero(rel > tol)
            for jf in bad:
                jj = int(jf) + 1
                if jj in misses:
                    reason = (
                        f"no equal-diagonal position on U_{i} ∩ V_{jj}: the sphere about v[{i - 1},{jj - 1}] "
                        f"misses the line by {misses[jj]:.4g}"
                    )
                    value = misses[jj]
                else:
                    reason = (
                        f"equal diagonals not reached in face ({i - 1},{jj - 1})-({i},{jj}): "
                        f"relative residual {rel[jf]:.3g}"
                    )
                    value = float(rel[jf])
                failures.append(PropagationFailure(i, jj, reason, value))
            break
        row = prob.vertices(t_opt)
        stats["first_vertex_moves"].append(float(abs(t_opt[0] - t_seq[0])))
        # breakdowns the constraints cannot see: collapsed edges and folds
        across = np.linalg.norm(row - prev, axis=1)
        along = np.linalg.norm(np.diff(row, axis=0), axis=1)
        tiny = 1e-9 * size
        if (across < tiny).any():
            j = int(np.flatnonzero(across < tiny)[0])
            failures.append(
                PropagationFailure(
                    i,
                    j,
                    f"v[{i},{j}] coincides with v[{i - 1},{j}]: the row collapsed onto the previous one",
                    float(across[j]),
                )
            )
            break
        if (along < tiny).any():
            j = int(np.flatnonzero(along < tiny)[0])
            failures.append(
                PropagationFailure(
                    i,
                    j + 1,
                    f"v[{i},{j}] and v[{i},{j + 1}] coincide: the row collapsed",
                    float(along[j]),
                )
            )
            break
        fn = np.cross(row[1:] - prev[:-1], row[:-1] - prev[1:])  # face normals from the diagonals
        if prev2 is not None:
            fprev = np.cross(prev[1:] - prev2[:-1], prev[:-1] - prev2[1:])
            flip = np.einsum("ij,ij->i", fn, fprev) < 0
        else:
            flip = np.concatenate([[False], np.einsum("ij,ij->i", fn[1:], fn[:-1]) < 0])
        if flip.any():
            j = int(np.flatnonzero(flip)[0])
            failures.append(
                PropagationFailure(
                    i, j + 1, f"face ({i - 1},{j})-({i},{j + 1}) folds over its neighbour"
                )
            )
            break
        points[i] = row
        stats["rows_completed"] = i + 1

    done = points[: stats["rows_completed"]]
    # quality of what was built
    if stats["rows_completed"] >= 2:
        a, b = done[:-1, :-1], done[:-1, 1:]
        c_, d_ = done[1:, 1:], done[1:, :-1]
        l1 = np.linalg.norm(c_ - a, axis=2)
        l2 = np.linalg.norm(d_ - b, axis=2)
        stats["max_relative_diagonal_residual"] = float(
            (np.abs(l1 - l2) / np.maximum(0.5 * (l1 + l2), 1e-300)).max()
        )
    else:
        stats["max_relative_diagonal_residual"] = 0.0
    du = np.abs(
        np.einsum("ik,ijk->ij", u_planes.normals[: len(done)], done)
        - u_planes.offsets[: len(done), None]
    )
    dv = np.abs(np.einsum("jk,ijk->ij", v_planes.normals, done) - v_planes.offsets[None, :])
    stats["max_line_distance"] = float(np.maximum(du, dv).max())

    mesh = None
    if not failures:
        mesh = QuadMesh.from_grid(points.transpose(1, 0, 2))
    return PropagationResult(mesh=mesh, points=points, failures=tuple(failures), stats=stats)
