"""The force densities of a funicular design (P+F stage 1, paper Section 3.2.3).

:func:`design_forces` takes the design's force densities as given, or solves Eq. (3) for them
by least squares, preferring one sign (compression or tension) when the loads allow it, and
refuses a design that cannot be balanced, naming its worst vertices.
"""

from __future__ import annotations

import numpy as np
import scipy.optimize
import scipy.sparse as sp

from solver.core.equilibrium import equilibrium_residual, support_mask
from solver.core.errors import InputError
from solver.core.surface import TriangleSurface
from solver.funicular.forces import (
    ForceResult,
    equilibrium_matrix,
    force_densities,
    require_equilibrium,
)

__all__ = [
    "FORCE_SIGNS",
    "design_forces",
]

FORCE_SIGNS = ("auto", "compression", "tension", "free")


# ---------------------------------------------------------------------------------- helpers
def _force_result(v, edges, w, supp: np.ndarray, loads: np.ndarray) -> ForceResult:
    """A :class:`ForceResult` for given force densities (residual relative to the mean load)."""
    res = equilibrium_residual(v, edges, w, supp, loads)
    free = ~supp
    ref = float(np.abs(loads[free]).mean()) if free.any() else 0.0
    if not ref > 0.0:
        raise InputError("the free vertices carry no load: a funicular design needs vertical loads")
    norms = np.linalg.norm(res[free], axis=1)
    return ForceResult(
        np.asarray(w, np.float64).copy(),
        res,
        float(norms.max()) / ref,
        float(norms.mean()) / ref,
        ref,
        supp.copy(),
    )


def _sign_constrained(
    A: sp.csr_matrix, b: np.ndarray, w_ls: np.ndarray, sign: int
) -> np.ndarray | None:
    """Force densities of one sign that balance exactly, as close to ``w_ls`` as a segment allows.

    A linear programme (HiGHS) finds the balanced ``sign · w ≥ τ`` with the largest margin
    τ (an interior point of the feasible set, bounded by the median |w_ls|); the result is the
    point of the segment from the least-squares ``w_ls`` (balanced too) to it, a tenth of the way
    past the first point where every sign holds.  Both ends solve A w = b, so every point of the
    segment does.  Returns None when no balanced forces of that sign exist.
    (``force_densities(sign=...)`` solves the same problem by dense bounded least squares, which
    took minutes for a thousand edges.)
    """
    # unit scales (lengths ~ 1, loads ~ 1) keep HiGHS's absolute tolerances relative
    length = float(np.abs(A.data).mean()) if A.nnz else 1.0
    load = float(np.abs(b).mean()) or 1.0
    A = A * (1.0 / length)
    b = b / load
    to_unit = length / load
    w_ls = w_ls * to_unit
    ne = A.shape[1]
    tau_max = float(np.median(np.abs(w_ls))) or 1.0
    c = np.zeros(ne + 1)
    c[-1] = -1.0
    a_eq = sp.hstack([A * sign, sp.csr_matrix((A.shape[0], 1))], format="csr")
    # τ − sign·w_e ≤ 0  (the variables are u = sign · w)
    a_ub = sp.hstack(
        [-sp.identity(ne, format="csr"), sp.csr_matrix(np.ones((ne, 1)))], format="csr"
    )
    bounds = [(0.0, None)] * ne + [(0.0, tau_max)]
    # infeasibility first, by the interior point method: on the L-shaped vault of the tests
    # under a plan load (971 vertices, no compression-only balance) it proves it in 0.2 s,
    # where HiGHS's default dual simplex ran 45–63 s and then gave up (status 4).  Its
    # solutions are less exact than the simplex's, so a feasible problem is solved again by the
    # default method.
    args = {"A_ub": a_ub, "b_ub": np.zeros(ne), "A_eq": a_eq, "b_eq": b, "bounds": bounds}
    probe = scipy.optimize.linprog(c, method="highs-ipm", **args)
    if probe.status == 2:
        return None
    lp = scipy.optimize.linprog(c, method="highs", **args)
    if lp.status != 0 or lp.x is None:
        return None
    w_int = sign * lp.x[:ne]
    bad = sign * w_ls < 0
    if not bad.any():
        return w_ls / to_unit
    with np.errstate(divide="ignore", invalid="ignore"):
        need = -sign * w_ls[bad] / (sign * (w_int[bad] - w_ls[bad]))
    t = float(np.clip(np.nanmax(need), 0.0, 1.0))
    t = t + 0.1 * (1.0 - t)
    w = (1.0 - t) * w_ls + t * w_int
    return np.where(sign * w < 0, 0.0, w) / to_unit


# ---------------------------------------------------------------------------------- stage 1
def design_forces(
    design: TriangleSurface, supports, loads, *, forces=None, sign: str = "auto", tol: float = 1e-3
) -> tuple[ForceResult, str]:
    """Force densities of the design's edges (``design.edges``) that balance its loads (Eq. 3).

    Parameters
    ----------
    design : TriangleSurface
    supports : int indices or (n,) bool mask
    loads : (n,) vertical loads p_i, positive downward
    forces : (E,) array_like, optional
        Given force densities per ``design.edges``; only checked.
    sign : "auto", "compression", "tension" or "free"
        Without given forces: "free" is the minimum-norm least squares of
        :func:`solver.funicular.forces.force_densities`; "compression"/"tension" require one sign
        (refused when impossible); "auto" takes least squares and, when it mixes signs, the
        majority sign if the loads allow it (a masonry vault gets a compression-only, hence
        convex, Airy surface, Section 3.2.3).
    tol : float
        Largest admissible equilibrium residual relative to the mean load.

    Returns
    -------
    (ForceResult, source) with source one of "given", "least squares", "compression",
    "tension".

    Raises
    ------
    InputError
        When the design cannot be brought into equilibrium (naming the worst vertices, via
        :func:`solver.funicular.forces.require_equilibrium`) or the requested sign is impossible.
    """
    if sign not in FORCE_SIGNS:
        raise InputError(f"force sign must be one of {', '.join(FORCE_SIGNS)}, got {sign!r}")
    v = design.vertices
    e = design.edges
    n = design.n_vertices
    supp = support_mask(supports, n)
    if supp.all():
        raise InputError("every vertex of the design is supported: there is nothing to balance")
    p = np.asarray(loads, np.float64)
    if p.shape != (n,) or not np.isfinite(p).all():
        raise InputError(f"the design loads must be {n} finite numbers, one per vertex")
    if forces is not None:
        w = np.asarray(forces, np.float64)
        if w.shape != (e.shape[0],) or not np.isfinite(w).all():
            raise InputError(f"the design forces must be {e.shape[0]} finite numbers, one per edge")
        fr = _force_result(v, e, w, supp, p)
        require_equilibrium(fr, tol)
        return fr, "given"
    if not np.abs(p[~supp]).sum() > 0:
        raise InputError("the free vertices carry no load: a funicular design needs vertical loads")
    fr = force_densities(v, e, supp, p)
    require_equilibrium(fr, tol)
    w_ls = fr.w
    if sign == "free":
        return fr, "least squares"
    lengths2 = np.sum((v[e[:, 0]] - v[e[:, 1]]) ** 2, axis=1)
    if sign == "auto":
        mass = w_ls * lengths2
        if not (w_ls < 0).any() or not (w_ls > 0).any():
            return fr, "least squares"
        want = 1 if mass[mass > 0].sum() >= -mass[mass < 0].sum() else -1
    else:
        want = 1 if sign == "compression" else -1
        if (want * w_ls >= 0).all():
            return fr, sign
    free = np.flatnonzero(~supp)
    A = equilibrium_matrix(v, e, free)
    b = np.zeros(A.shape[0])
    b[2::3] = p[free]
    w_signed = _sign_constrained(A, b, w_ls, want)
    name = "compression" if want > 0 else "tension"
    if w_signed is None:
        if sign == "auto":
            return fr, "least squares"
        raise InputError(
            f"no {name}-only force densities balance the loads of the design; "
            f"use force sign 'free' or 'auto'"
        )
    out = _force_result(v, e, w_signed, supp, p)
    if out.max_residual > max(tol, 10 * fr.max_residual):
        if sign == "auto":
            return fr, "least squares"
        require_equilibrium(out, tol)
    return out, name
