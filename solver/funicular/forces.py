"""Force densities and static equilibrium under vertical loads (paper Section 3, Eqs. 2–3).

Convention (used everywhere in planarlines): at every free (unsupported) vertex i,

    Σ_j w_ij (v_i − v_j) = (0, 0, p_i),                                           (Eq. 3)

with p_i > 0 a downward (gravity) load and w_ij > 0 compression, w_ij < 0 tension
(Section 3.1).  ``w_ij (v_i − v_j)`` is the force the member exerts on v_i.  Supports carry no
equilibrium condition: their residual is reported as zero and their loads are ignored.
Without loads (Eq. 2) the same equations describe prestressed nets.

Meshes are general: vertices ``(n, 3)`` and an edge list ``(E, 2)``; faces (for loads and for
the star checks) are an ``(m, k)`` integer array or a sequence of index arrays (polygons of
any size).  The residual is measured relative to the *reference load*: the mean |p_i| over the
free vertices, or — when there are no loads — the mean axial force |w_e| ‖v_a − v_b‖ over the
edges at free vertices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from solver.core.equilibrium import (
    as_edges,
    as_vertices,
    per_vertex,
    static_residual,
    support_mask,
)
from solver.core.errors import InputError, SolverError
from solver.core.mesh import QuadMesh

__all__ = [
    "ForceResult",
    "Halfedges",
    "StarPlanarity",
    "boundary_is_asymptotic",
    "corrected_forces",
    "edge_lookup",
    "equilibrium_matrix",
    "force_densities",
    "polygon_halfedges",
    "require_equilibrium",
    "star_planarity",
    "vertex_loads",
]


# ---------------------------------------------------------------------------------- polygon faces
@dataclass(frozen=True, eq=False)
class Halfedges:
    """The halfedges of a polygon mesh: face ``face[h]`` runs ``tail[h] → head[h]``.

    ``edge[h]`` indexes the unique undirected face edges ``edges`` (sorted pairs), and ``twin[h]``
    is the opposite halfedge or −1 on the boundary.
    """

    tail: np.ndarray
    head: np.ndarray
    face: np.ndarray
    edge: np.ndarray
    twin: np.ndarray
    edges: np.ndarray
    face_sizes: np.ndarray

    @property
    def n_faces(self) -> int:
        return int(self.face_sizes.shape[0])


def polygon_halfedges(faces, n_vertices: int) -> Halfedges:
    """Halfedges of polygon faces given as an ``(m, k)`` array or a sequence of index arrays.

    Raises :class:`InputError` for indices out of range, degenerate faces, edges shared by more
    than two faces, and faces that are not consistently oriented.
    """
    if isinstance(faces, np.ndarray) and faces.ndim == 2:
        polys = [faces]
    else:
        try:
            polys = [np.asarray(f) for f in faces]
        except TypeError as exc:  # not iterable
            raise InputError("faces must be an (m, k) array or a list of index arrays") from exc
    if len(polys) == 0:
        raise InputError("the mesh has no faces")
    if len(polys) == 1 and polys[0].ndim == 2:
        f = polys[0]
        if f.shape[0] == 0 or f.shape[1] < 3:
            raise InputError(f"faces must have at least 3 vertices each, got shape {f.shape}")
        sizes = np.full(f.shape[0], f.shape[1], np.int64)
        flat = f.reshape(-1)
        nxt = np.roll(f, -1, axis=1).reshape(-1)
    else:
        if any(p.ndim != 1 for p in polys):
            raise InputError("each face must be a one-dimensional array of vertex indices")
        sizes = np.array([p.size for p in polys], np.int64)
        if (sizes < 3).any():
            k = int(np.flatnonzero(sizes < 3)[0])
            raise InputError(f"face {k} has {int(sizes[k])} vertices (at least 3 are needed)")
        flat = np.concatenate(polys)
        nxt = np.concatenate([np.roll(p, -1) for p in polys])
    if flat.size and not np.issubdtype(flat.dtype, np.integer):
        if not np.all(np.equal(np.mod(flat, 1), 0)):
            raise InputError("face indices must be integers")
    flat = flat.astype(np.int64)
    nxt = nxt.astype(np.int64)
    if flat.min() < 0 or flat.max() >= n_vertices:
        raise InputError(
            f"face indices must lie in [0, {n_vertices - 1}], found {flat.min()}..{flat.max()}"
        )
    face = np.repeat(np.arange(sizes.size), sizes)
    if (flat == nxt).any():
        k = int(face[np.flatnonzero(flat == nxt)[0]])
        raise InputError(f"face {k} repeats a vertex (a degenerate face)")
    lo = np.minimum(flat, nxt)
    hi = np.maximum(flat, nxt)
    ukey, edge, counts = np.unique(lo * n_vertices + hi, return_inverse=True, return_counts=True)
    edge = edge.ravel()
    if (counts > 2).any():
        e = int(np.flatnonzero(counts > 2)[0])
        raise InputError(
            f"non-manifold edge between vertices {int(ukey[e] // n_vertices)} and "
            f"{int(ukey[e] % n_vertices)} (shared by {int(counts[e])} faces)"
        )
    fwd = np.bincount(edge, weights=(flat < nxt).astype(np.float64), minlength=ukey.size)
    bad = (counts == 2) & (fwd != 1)
    if bad.any():
        e = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"faces are not consistently oriented across the edge "
            f"{int(ukey[e] // n_vertices)}-{int(ukey[e] % n_vertices)}"
        )
    order = np.argsort(edge, kind="stable")
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    twin = -np.ones(flat.size, np.int64)
    two = counts == 2
    h0 = order[starts[two]]
    h1 = order[starts[two] + 1]
    twin[h0] = h1
    twin[h1] = h0
    uedges = np.stack([ukey // n_vertices, ukey % n_vertices], axis=1).astype(np.int64)
    return Halfedges(flat, nxt, face, edge, twin, uedges, sizes)


def edge_lookup(edges: np.ndarray, a: np.ndarray, b: np.ndarray, n_vertices: int) -> np.ndarray:
    """Index into ``edges`` of each undirected pair ``(a[k], b[k])``, or −1 when absent."""
    keys = np.minimum(edges[:, 0], edges[:, 1]) * n_vertices + np.maximum(edges[:, 0], edges[:, 1])
    order = np.argsort(keys, kind="stable")
    sk = keys[order]
    q = np.minimum(a, b) * n_vertices + np.maximum(a, b)
    pos = np.clip(np.searchsorted(sk, q), 0, max(sk.size - 1, 0))
    found = sk[pos] == q
    return np.where(found, order[pos], -1).astype(np.int64)


# ---------------------------------------------------------------------------------- loads
def vertex_loads(vertices, faces, area_load, *, plan: bool = False) -> np.ndarray:
    """Vertical vertex loads p_i = area load × barycentric vertex area (Section 5.1, Eq. 11).

    Every face gives an equal share (1/k) of its area to each of its k corners (a third of a
    triangle, a quarter of a quad, as :meth:`solver.core.mesh.QuadMesh.vertex_areas`).  A polygon's
    area is the norm of its vector area, which for a quad is half the cross product of its
    diagonals.

    Parameters
    ----------
    vertices : (n, 3) array_like
    faces : (m, k) int array or sequence of index arrays
    area_load : float or (m,) array_like
        Load per unit area (per face when an array), positive downward.
    plan : bool, keyword-only
        Use the area of the faces' top views (a load uniform over the plan, e.g. snow).

    Returns
    -------
    (n,) float64 array of loads p_i.
    """
    v = as_vertices(vertices)
    n = v.shape[0]
    he = polygon_halfedges(faces, n)
    if plan:
        v[:, 2] = 0.0
    # vector area: 1/2 Σ v_tail × v_head, taken relative to the first corner for accuracy
    first = np.concatenate([[0], np.cumsum(he.face_sizes)[:-1]])
    origin = v[he.tail[first]][he.face]
    cross = np.cross(v[he.tail] - origin, v[he.head] - origin)
    vec_area = np.zeros((he.n_faces, 3))
    np.add.at(vec_area, he.face, 0.5 * cross)
    area = np.linalg.norm(vec_area, axis=1)
    q = np.asarray(area_load, dtype=np.float64)
    if q.ndim == 0:
        q = np.full(he.n_faces, float(q))
    if q.shape != (he.n_faces,) or not np.isfinite(q).all():
        raise InputError(f"area_load must be a finite number or have shape ({he.n_faces},)")
    share = (q * area / he.face_sizes)[he.face]
    return np.bincount(he.tail, weights=share, minlength=n)


# ---------------------------------------------------------------------------------- equilibrium
@dataclass(frozen=True, eq=False)
class ForceResult:
    """Force densities and how well they balance the loads (Eq. 3).

    Attributes
    ----------
    w : (E,) force densities in the order of the edges (w > 0 compression, w < 0 tension).
    residual : (n, 3) Σ_j w_ij (v_i − v_j) − (0, 0, p_i) per vertex, zero at supports.
    max_residual, mean_residual : largest and mean ‖residual_i‖ over the free vertices,
        divided by ``reference``.
    reference : the mean |p_i| over the free vertices, or the mean axial force when unloaded.
    supports : (n,) bool mask of the supported vertices.
    """

    w: np.ndarray
    residual: np.ndarray
    max_residual: float
    mean_residual: float
    reference: float
    supports: np.ndarray

    @property
    def n_compression(self) -> int:
        return int((self.w > 0).sum())

    @property
    def n_tension(self) -> int:
        return int((self.w < 0).sum())

    def relative_residual(self) -> np.ndarray:
        """‖residual_i‖ / reference per vertex ``(n,)`` (zero at supports)."""
        return np.linalg.norm(self.residual, axis=1) / self.reference

    def worst_vertices(self, count: int = 5) -> np.ndarray:
        """Indices of the free vertices with the largest residual, worst first."""
        r = np.linalg.norm(self.residual, axis=1)
        r[self.supports] = -1.0
        order = np.argsort(-r, kind="stable")
        return order[: min(count, int((~self.supports).sum()))]


def equilibrium_matrix(v: np.ndarray, edges: np.ndarray, free: np.ndarray) -> sp.csr_matrix:
    """The matrix A of Eq. (3) as a linear map of w: (A w)[3 r + c] = Σ_j w_ij (v_i − v_j)_c at
    the r-th vertex of ``free`` (sorted indices of the free vertices)."""
    n = v.shape[0]
    free_row = -np.ones(n, np.int64)
    free_row[free] = np.arange(free.size)
    ne = edges.shape[0]
    vi = np.concatenate([edges[:, 0], edges[:, 1]])
    vj = np.concatenate([edges[:, 1], edges[:, 0]])
    ee = np.concatenate([np.arange(ne), np.arange(ne)])
    keep = free_row[vi] >= 0
    vi, vj, ee = vi[keep], vj[keep], ee[keep]
    rows = (3 * free_row[vi][:, None] + np.arange(3)).ravel()
    cols = np.repeat(ee, 3)
    data = (v[vi] - v[vj]).ravel()
    return sp.csr_matrix((data, (rows, cols)), shape=(3 * free.size, ne))


def corrected_forces(
    mesh: QuadMesh, w0: np.ndarray, supports: np.ndarray, loads: np.ndarray
) -> np.ndarray:
    """w0 plus the damped least-squares correction min ‖A(w0 + δ) − b‖² + μ²‖δ‖² (Eq. 3).

    The Airy forces w0 leave the free boundary edges at zero (Φ does not see them) and the
    vertical equilibrium of the projected mesh open; the correction fixes both as far as a small
    change allows, so the optimiser starts near equilibrium.
    """
    v = mesh.vertices
    free = np.setdiff1d(np.arange(mesh.n_vertices), supports)
    A = equilibrium_matrix(v, mesh.edges, free)
    b = np.zeros(A.shape[0])
    b[2::3] = loads[free]
    col = np.sqrt(np.asarray(A.multiply(A).sum(axis=0)).ravel())
    scale = np.where(col > 0, 1.0 / np.maximum(col, 1e-300), 0.0)
    As = A @ sp.diags(scale)
    r = b - A @ w0
    y = spla.lsqr(As, r, damp=0.05, atol=1e-12, btol=1e-12, iter_lim=20 * A.shape[1] + 100)[0]
    return w0 + y * scale


def _least_squares(
    A: sp.csr_matrix, b: np.ndarray, row: np.ndarray | None = None, rhs: float = 0.0
) -> np.ndarray:
    """Least squares for ``[A; row] x ≈ [b; rhs]``, smallest Σ (‖A_e‖ x_e)² among the minimisers.

    Columns are scaled to unit norm (by A's columns); the normal equations are regularised,
    (AᵀA + εI) with ε = 1e-6, factorised once (the optional dense ``row`` enters by
    Sherman–Morrison) and refined (iterated Tikhonov) until the normal-equation residual stops
    falling.  The iterates stay in the row space, so they converge to the minimum-norm
    least-squares solution; round-off amplified by 1/ε leaves about 1e-10 of drift along
    self-stress states.  lsqr polishes whatever the refinement leaves.
    """
    col = np.sqrt(np.asarray(A.multiply(A).sum(axis=0)).ravel())
    scale = np.zeros_like(col)
    scale[col > 0] = 1.0 / col[col > 0]
    As = (A @ sp.diags(scale)).tocsr()
    rs = None if row is None else row * scale
    ne = A.shape[1]
    N = (As.T @ As + 1e-6 * sp.identity(ne, format="csr")).tocsc()
    lu = spla.splu(N, permc_spec="MMD_AT_PLUS_A")
    if rs is None:
        solve = lu.solve
    else:
        u = lu.solve(rs)
        denom = 1.0 + float(rs @ u)

        def solve(g):
            y = lu.solve(g)
            return y - (float(rs @ y) / denom) * u

    def gradient(y):
        r = b - As @ y
        g = As.T @ r
        if rs is not None:
            g = g + rs * (rhs - float(rs @ y))
        return g

    y = np.zeros(ne)
    g = gradient(y)
    g0 = float(np.linalg.norm(g))
    if g0 == 0.0:
        return y
    prev = np.inf
    gn = g0
    for _ in range(60):
        y += solve(g)
        g = gradient(y)
        gn = float(np.linalg.norm(g))
        if gn <= 1e-15 * g0 or gn > 0.7 * prev:
            break
        prev = gn
    if gn > 1e-13 * g0:
        M = As if rs is None else sp.vstack([As, sp.csr_matrix(rs[None, :])], format="csr")
        bb = b if rs is None else np.concatenate([b, [rhs]])
        y += spla.lsqr(M, bb - M @ y, atol=1e-15, btol=1e-15, conlim=1e15, iter_lim=20 * ne + 100)[
            0
        ]
    return y * scale


def force_densities(
    vertices,
    edges,
    supports,
    loads,
    *,
    sign: str | None = None,
    mean_w: float | None = None,
    bound: float = 0.0,
) -> ForceResult:
    """Force densities that best balance vertical loads: least squares for Eq. (3).

    Unknowns are the force densities of all edges; the equations are the three components of
    Eq. (3) at every free vertex.  Without a sign constraint the sparse system is solved by
    regularised normal equations with iterative refinement (minimum-norm least squares on the
    column-scaled matrix), so when the equilibrium is not unique (self-stress states, edges
    between two supports) the solution with the least sum of squared column-weighted forces
    Σ (‖A_e‖ w_e)² is returned; ‖A_e‖ is about √2 × the edge length.  With ``sign`` the force
    densities are bounded (exact bounded least squares by block principal pivoting) to ``w ≥ bound`` ("compression") or ``w ≤ −bound``
    ("tension").

    When all loads vanish (Eq. 2, prestressed nets), w = 0 balances trivially; the scale is then
    fixed by one more equation, mean(w) = ``mean_w`` over the edges at free vertices (default
    +1, or −1 for "tension").  Edges between two supports enter no equation and get w = 0.

    Parameters
    ----------
    vertices : (n, 3) array_like
    edges : (E, 2) int array_like
    supports : int indices or (n,) bool mask
    loads : float or (n,) array_like, positive downward (ignored at supports)
    sign : None, "compression" or "tension", keyword-only
    mean_w : float, keyword-only
        Mean force density to impose; by default only imposed when there are no loads.
    bound : float, keyword-only
        Smallest admissible |w| under a sign constraint.

    Returns
    -------
    ForceResult
        Check it with :func:`require_equilibrium`.
    """
    v = as_vertices(vertices)
    n = v.shape[0]
    e = as_edges(edges, n)
    supp = support_mask(supports, n)
    free = ~supp
    if not free.any():
        raise InputError("every vertex is supported: there is no equilibrium to compute")
    p = per_vertex(loads, n, "loads")
    if sign not in (None, "compression", "tension"):
        raise InputError(f"sign must be None, 'compression' or 'tension', got {sign!r}")
    if bound < 0 or not np.isfinite(bound):
        raise InputError(f"bound must be a finite number >= 0, got {bound}")
    A = equilibrium_matrix(v, e, np.flatnonzero(free))
    b = np.zeros(A.shape[0])
    b[2::3] = p[free]
    unloaded = not np.any(p[free] != 0.0)
    if mean_w is None and unloaded:
        mean_w = -1.0 if sign == "tension" else 1.0
    row = None
    rhs = 0.0
    if mean_w is not None:
        if not np.isfinite(mean_w) or mean_w == 0.0:
            raise InputError(f"mean_w must be a finite non-zero number, got {mean_w}")
        # mean(w) = mean_w over the edges at free vertices, weighted like one equilibrium row
        at_free = free[e[:, 0]] | free[e[:, 1]]
        weight = float(np.abs(A.data).mean()) if A.nnz else 1.0
        row = np.where(at_free, weight / max(int(at_free.sum()), 1), 0.0)
        rhs = weight * float(mean_w)

    w = _least_squares(A, b, row, rhs)
    if sign is not None:
        lo, hi = (bound, np.inf) if sign == "compression" else (-np.inf, -bound)
        if not ((w >= lo) & (w <= hi)).all():
            A_sys = A if row is None else sp.vstack([A, sp.csr_matrix(row[None, :])], format="csr")
            b_sys = b if row is None else np.concatenate([b, [rhs]])
            w = _bounded(A_sys, b_sys, lo, hi, start=w)

    res = static_residual(v, e, w, free, p)
    return _result(v, e, w, res, supp, p)


def _bounded(A, b, lo, hi, start=None):
    """Bounded least squares min ‖A w − b‖² with lo ≤ w ≤ hi, one bound infinite.

    Substituting w = σ (β + u) (σ = ±1, β the finite bound) gives a non-negative least-squares
    problem in u, solved exactly by block principal pivoting (Kim & Park 2011, with Júdice and
    Pires' backup rule) on the sparse normal equations of the column-scaled matrix: each step
    solves N_FF u_F = c_F for the passive set F (one sparse LU) and exchanges every variable
    that breaks u ≥ 0 or the KKT sign of the gradient.  ``start`` (the unconstrained solution)
    seeds the passive set.  It replaced dense BVLS / sparse trust-region reflective
    ``scipy.optimize.lsq_linear`` (measured 10 s and 3 s for 808 edges, 230 s for 1192 with BVLS).
    """
    if np.isfinite(lo):
        sigma, beta = 1.0, float(lo)
    else:
        sigma, beta = -1.0, -float(hi)
    ne = A.shape[1]
    Au = (A * sigma).tocsc()
    bu = b - Au @ np.full(ne, beta)
    col = np.sqrt(np.asarray(Au.multiply(Au).sum(axis=0)).ravel())
    live = col > 0
    scale = np.where(live, 1.0 / np.where(live, col, 1.0), 0.0)
    As = (Au @ sp.diags(scale)).tocsc()
    N = (As.T @ As).tocsc()
    c = As.T @ bu
    # a tiny ridge keeps N_FF invertible along self-stress states (scaled columns: diag N = 1)
    ridge = 1e-12
    tol = 1e-12 * max(float(np.abs(c).max()), 1e-300)
    passive = np.zeros(ne, bool)
    if start is not None:
        passive = (sigma * np.asarray(start, np.float64) - beta > 0) & live

    def solve(passive):
        x = np.zeros(ne)
        f = np.flatnonzero(passive)
        if f.size:
            nff = N[f][:, f] + ridge * sp.identity(f.size, format="csc")
            try:
                x[f] = spla.splu(nff.tocsc(), permc_spec="MMD_AT_PLUS_A").solve(c[f])
            except RuntimeError as exc:  # pragma: no cover - singular factor
                raise SolverError(f"the sign-constrained force densities failed: {exc}") from exc
        y = N @ x - c
        y[passive] = 0.0
        return x, y

    x, y = solve(passive)
    best, backup = ne + 1, 3
    for _ in range(10 * ne + 10):
        bad = (passive & (x < -tol)) | (~passive & live & (y < -tol))
        n_bad = int(bad.sum())
        if n_bad == 0:
            break
        if n_bad < best:
            best, backup = n_bad, 3
            passive ^= bad
        elif backup > 0:
            backup -= 1
            passive ^= bad
        else:
            k = int(np.flatnonzero(bad)[-1])
            passive[k] = not passive[k]
        x, y = solve(passive)
    else:  # pragma: no cover - block principal pivoting terminates with the backup rule
        raise SolverError("the sign-constrained force densities did not converge")
    u = np.maximum(x, 0.0) * scale
    return sigma * (beta + u)


def _result(v, e, w, res, supp, p) -> ForceResult:
    free = ~supp
    ref = float(np.abs(p[free]).mean())
    if ref == 0.0:
        at_free = free[e[:, 0]] | free[e[:, 1]]
        forces = np.abs(w) * np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
        ref = float(forces[at_free].mean()) if at_free.any() else 0.0
    if ref == 0.0:
        ref = 1.0
    norms = np.linalg.norm(res[free], axis=1)
    return ForceResult(w, res, float(norms.max()) / ref, float(norms.mean()) / ref, ref, supp)


def require_equilibrium(result: ForceResult, tol: float = 1e-3, *, count: int = 5) -> None:
    """Raise :class:`InputError` naming the worst vertices unless max residual ≤ ``tol``.

    ``tol`` is relative to the result's reference load (the mean load over the free vertices).
    """
    if result.max_residual <= tol:
        return
    worst = result.worst_vertices(count)
    rel = result.relative_residual()
    where = ", ".join(f"vertex {int(i)} ({rel[i]:.3g})" for i in worst)
    n_bad = int((rel > tol).sum())
    raise InputError(
        f"the structure cannot be brought into equilibrium: the residual reaches "
        f"{result.max_residual:.3g} of the mean load (tolerance {tol:g}) at {n_bad} free "
        f"vertices; worst: {where}"
    )


# ---------------------------------------------------------------------------------- stars
@dataclass(frozen=True, eq=False)
class StarPlanarity:
    """Coplanarity of vertex stars.

    ``deviation[k]`` is the largest angle (radians) between an edge of the star of
    ``vertices[k]`` and the best-fit plane through that vertex (0 for stars of ≤ 2 edges).
    """

    vertices: np.ndarray
    deviation: np.ndarray
    max_deviation: float
    planar: bool


def star_planarity(vertices, edges, centers, *, tol: float = 1e-8) -> StarPlanarity:
    """How far the vertex star at each of ``centers`` is from lying in one plane.

    The plane is the least-squares plane through the centre vertex spanned by the unit edge
    vectors (their smallest right singular vector is its normal).
    """
    v = as_vertices(vertices)
    n = v.shape[0]
    e = as_edges(edges, n)
    c = np.asarray(getattr(centers, "vertices", centers), np.int64).ravel()
    if c.size and (c.min() < 0 or c.max() >= n):
        raise InputError(f"star centres must lie in [0, {n - 1}]")
    vi = np.concatenate([e[:, 0], e[:, 1]])
    vj = np.concatenate([e[:, 1], e[:, 0]])
    d = v[vj] - v[vi]
    length = np.linalg.norm(d, axis=1, keepdims=True)
    if (length == 0.0).any():
        k = int(np.flatnonzero(length.ravel() == 0.0)[0]) % e.shape[0]
        raise InputError(f"edge {k} ({int(e[k, 0])}-{int(e[k, 1])}) has zero length")
    d /= length
    # scatter matrices Σ d dᵀ per vertex; the normal is the eigenvector of the smallest eigenvalue
    outer = d[:, :, None] * d[:, None, :]
    scatter = np.zeros((n, 3, 3))
    np.add.at(scatter, vi, outer)
    valence = np.bincount(vi, minlength=n)
    _, vecs = np.linalg.eigh(scatter)
    normal = vecs[:, :, 0]  # (n, 3): the eigenvector of the smallest eigenvalue
    # the largest angle out of the plane over the edges of each star
    s = np.abs(np.einsum("ij,ij->i", d, normal[vi]))
    dev_all = np.zeros(n)
    np.maximum.at(dev_all, vi, np.arcsin(np.clip(s, 0.0, 1.0)))
    dev_all[valence <= 2] = 0.0
    dev = dev_all[c]
    mx = float(dev.max()) if dev.size else 0.0
    return StarPlanarity(c, dev, mx, mx <= tol)


def boundary_is_asymptotic(vertices, edges, polyline, *, tol: float = 1e-8) -> StarPlanarity:
    """Check that an unsupported boundary polyline is a discrete asymptotic curve (Section 3.1).

    In equilibrium without loads (Eq. 2) an unsupported boundary vertex balances the forces of
    its (three) edges, so its vertex star is planar and contains the polyline's discrete
    osculating plane (inset of Fig. 9).  Returns the planarity deviation of the star of every
    polyline vertex (radians); ``planar`` is True when all are below ``tol``.
    """
    return star_planarity(vertices, edges, polyline, tol=tol)
