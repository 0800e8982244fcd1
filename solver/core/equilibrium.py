"""Static equilibrium under vertical loads, the convention of the whole project (Eqs. 3, 11).

At every free (unsupported) vertex i,

    Σ_j w_ij (v_i − v_j) = (0, 0, p_i),                                           (Eq. 3)

with p_i > 0 a downward (gravity) load and w_ij > 0 compression, w_ij < 0 tension
(Section 3.1).  ``w_ij (v_i − v_j)`` is the force the member exerts on v_i.  Supports carry no
equilibrium condition: their residual is zero and their loads are ignored.

The checks of the arrays that equilibrium is computed on (vertices, edges, per-vertex and
per-edge values, supports) are here too, shared by the form-finding of Section 3 and the
E_static term of the optimiser (Section 5).
"""

from __future__ import annotations

import numpy as np

from solver.core.errors import InputError

__all__ = [
    "as_edges",
    "as_vertices",
    "equilibrium_residual",
    "per_edge",
    "per_vertex",
    "static_residual",
    "support_mask",
]


def as_vertices(vertices) -> np.ndarray:
    v = np.array(vertices, dtype=np.float64, copy=True)
    if v.ndim != 2 or v.shape[1] not in (2, 3):
        raise InputError(f"vertices must have shape (n, 3), got {v.shape}")
    if v.shape[1] == 2:
        v = np.concatenate([v, np.zeros((v.shape[0], 1))], axis=1)
    if v.shape[0] == 0:
        raise InputError("the mesh has no vertices")
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        raise InputError(
            f"{int(bad.sum())} vertices have non-finite coordinates "
            f"(first: vertex {int(np.flatnonzero(bad)[0])})"
        )
    return v


def as_edges(edges, n: int) -> np.ndarray:
    e = np.asarray(edges)
    if e.ndim != 2 or e.shape[1] != 2:
        raise InputError(f"edges must have shape (E, 2), got {e.shape}")
    if e.size and not np.issubdtype(e.dtype, np.integer):
        if not np.all(np.equal(np.mod(e, 1), 0)):
            raise InputError("edge indices must be integers")
    e = e.astype(np.int64)
    if e.shape[0] == 0:
        raise InputError("the mesh has no edges")
    if e.min() < 0 or e.max() >= n:
        raise InputError(f"edge indices must lie in [0, {n - 1}], found {e.min()}..{e.max()}")
    loop = e[:, 0] == e[:, 1]
    if loop.any():
        k = int(np.flatnonzero(loop)[0])
        raise InputError(f"edge {k} joins vertex {int(e[k, 0])} to itself")
    return e


def support_mask(supports, n: int) -> np.ndarray:
    """A boolean ``(n,)`` mask from support indices or from a boolean mask."""
    s = np.asarray(supports)
    if s.dtype == bool:
        if s.shape != (n,):
            raise InputError(f"a support mask must have shape ({n},), got {s.shape}")
        return s.copy()
    s = s.astype(np.int64).ravel()
    if s.size and (s.min() < 0 or s.max() >= n):
        raise InputError(f"support indices must lie in [0, {n - 1}], found {s.min()}..{s.max()}")
    mask = np.zeros(n, bool)
    mask[s] = True
    return mask


def per_vertex(values, n: int, what: str) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise InputError(f"{what} must be a number or have shape ({n},), got {a.shape}")
    if not np.isfinite(a).all():
        raise InputError(
            f"{what} are not finite (first at vertex {int(np.flatnonzero(~np.isfinite(a))[0])})"
        )
    return a.copy()


def per_edge(values, n_edges: int, what: str) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n_edges, float(a))
    if a.shape != (n_edges,):
        raise InputError(f"{what} must be a number or have shape ({n_edges},), got {a.shape}")
    if not np.isfinite(a).all():
        raise InputError(
            f"{what} are not finite (first at edge {int(np.flatnonzero(~np.isfinite(a))[0])})"
        )
    return a.copy()


def static_residual(v, edges, w, free, loads) -> np.ndarray:
    """The residual of Eq. (3) on checked arrays: ``free`` a boolean mask, zero at supports."""
    n = v.shape[0]
    d = v[edges[:, 0]] - v[edges[:, 1]]
    f = w[:, None] * d
    res = np.zeros((n, 3))
    for c in range(3):
        res[:, c] = np.bincount(edges[:, 0], weights=f[:, c], minlength=n) - np.bincount(
            edges[:, 1], weights=f[:, c], minlength=n
        )
    res[:, 2] -= loads
    res[~free] = 0.0
    return res


def equilibrium_residual(vertices, edges, w, supports, loads) -> np.ndarray:
    """Σ_j w_ij (v_i − v_j) − (0, 0, p_i) at every vertex, zero at supports (Eq. 3).

    Parameters
    ----------
    vertices : (n, 3) array_like
    edges : (E, 2) int array_like
    w : float or (E,) array_like of force densities
    supports : int indices or (n,) bool mask
    loads : float or (n,) array_like, positive downward

    Returns
    -------
    (n, 3) float64 array.
    """
    v = as_vertices(vertices)
    n = v.shape[0]
    e = as_edges(edges, n)
    free = ~support_mask(supports, n)
    return static_residual(
        v, e, per_edge(w, e.shape[0], "force densities"), free, per_vertex(loads, n, "loads")
    )
