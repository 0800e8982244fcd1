"""Four-sided patch grids whose boundary rows are the sides of the surface (paper Sec. 3.1, Fig. 9).

A structure on corner supports has free (unsupported) edges, and a free boundary vertex can only
be in equilibrium when the boundary is a mesh polyline that carries force (Section 3.1: an
unsupported boundary polyline is a discrete asymptotic-like curve; the corners, where only two
edges meet, must be supported).  A field-aligned remesh cut by the boundary gives a staircase
that follows neither family, so for a topological disc with four corners the grid is built in
coordinates that are fixed on the sides instead:

* ``t`` = 0 on side 0 and 1 on side 2, ``s`` = 0 on side 1 and 1 on side 3 (Dirichlet data), each
  the minimiser of a sparse quadratic energy on the surface (:func:`dirichlet_field`);
* grid vertex ``(l, k)`` is the point where ``(s, t) = (b_l, a_k)``, found by inverting the
  piecewise-linear map ``(s, t)`` triangle by triangle (:func:`grid_in_coordinates`), so the
  rows ``k = 0, K`` run along sides 0 and 2 and the columns ``l = 0, L`` along sides 1 and 3.

What the fields follow (planes of a pencil, a conjugate direction) is the caller's choice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from solver.core.errors import InputError, SolverError
from solver.core.surface import TriangleSurface
from solver.pq.field import face_gradients

__all__ = [
    "PatchGrid",
    "arc_length_levels",
    "boundary_sides",
    "dirichlet_field",
    "grid_in_coordinates",
]


def boundary_sides(
    surface: TriangleSurface, corners
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Split the single boundary loop at four corner vertices into four sides.

    Side k runs from corner k to corner k + 1 (both included) in the loop's order, starting at
    the corner that comes first in the loop.

    Raises
    ------
    InputError
        When the surface has more than one boundary loop, or ``corners`` are not four distinct
        vertices of it.
    """
    loops = surface.boundary_loops
    if len(loops) != 1:
        raise InputError(
            f"a four-sided patch needs one boundary loop, {surface.name} has {len(loops)}"
        )
    loop = np.asarray(loops[0], np.int64)
    c = np.unique(np.asarray(corners, np.int64))
    if c.size != 4:
        raise InputError(f"a four-sided patch needs four corners, got {c.size}")
    pos = np.flatnonzero(np.isin(loop, c))
    if pos.size != 4:
        raise InputError("the corners of a four-sided patch must lie on its boundary loop")
    sides = []
    for k in range(4):
        a, b = pos[k], pos[(k + 1) % 4]
        idx = (
            np.arange(a, b + 1)
            if b > a
            else np.concatenate([np.arange(a, loop.size), np.arange(0, b + 1)])
        )
        if idx.size < 2:
            raise InputError("two corners of the patch are neighbours on the boundary")
        sides.append(loop[idx])
    return sides[0], sides[1], sides[2], sides[3]


def _gradient_operators(surface: TriangleSurface) -> tuple[np.ndarray, sp.csr_matrix]:
    """Face areas and the stacked gradient operator G with (G u)[3f + c] = (∇u|_f)_c."""
    m, n = surface.n_faces, surface.n_vertices
    grads = face_gradients(surface)  # (m, 3 corners, 3)
    rows = (3 * np.arange(m)[:, None, None] + np.arange(3)[None, None, :]).repeat(3, axis=1)
    cols = np.broadcast_to(surface.faces[:, :, None], (m, 3, 3))
    G = sp.csr_matrix((grads.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * m, n))
    return surface.face_areas, G


def dirichlet_field(
    surface: TriangleSurface,
    fixed,
    values,
    *,
    directions=None,
    weights=None,
    smoothness: float = 1.0,
) -> np.ndarray:
    """The piecewise-linear u with u = ``values`` at ``fixed`` that minimises
    Σ_f A_f [W_f (∇u · d_f)² + μ |∇u|²].

    With ``directions`` d_f (unit, in the face planes) and large weights W_f the level sets of u
    follow d_f (∇u ⊥ d_f); μ = ``smoothness`` keeps the problem well posed where the data do not
    decide (without directions u is harmonic).  One sparse SPD solve.
    """
    n = surface.n_vertices
    fixed = np.asarray(fixed, np.int64)
    vals = np.asarray(values, np.float64)
    if fixed.shape != vals.shape or fixed.size == 0:
        raise InputError("dirichlet_field needs as many values as fixed vertices, at least one")
    area, G = _gradient_operators(surface)
    K = smoothness * (G.T @ sp.diags(np.repeat(area, 3)) @ G)
    if directions is not None:
        d = np.asarray(directions, np.float64)
        W = np.ones(surface.n_faces) if weights is None else np.asarray(weights, np.float64)
        m = surface.n_faces
        P = sp.csr_matrix(
            (d.ravel(), (np.repeat(np.arange(m), 3), np.arange(3 * m))), shape=(m, 3 * m)
        )
        D = (P @ G).tocsr()
        K = K + D.T @ sp.diags(area * W) @ D
    K = K.tocsr()
    is_fixed = np.zeros(n, bool)
    is_fixed[fixed] = True
    free = np.flatnonzero(~is_fixed)
    u = np.zeros(n)
    u[fixed] = vals
    if free.size:
        rhs = -(K[free][:, fixed] @ vals)
        try:
            u[free] = spla.spsolve(K[free][:, free].tocsc(), rhs)
        except RuntimeError as exc:  # pragma: no cover - singular factor
            raise SolverError(f"the patch coordinate could not be solved: {exc}") from exc
    if not np.isfinite(u).all():
        raise SolverError(
            "the patch coordinate is not finite (a part of the surface touches no side?)"
        )
    return u


def arc_length_levels(
    vertices: np.ndarray, side_a: np.ndarray, side_b: np.ndarray, u: np.ndarray, count: int
) -> np.ndarray:
    """``count`` levels of u spaced evenly by arc length along two opposite sides (averaged).

    Both sides must run in the direction in which u grows from 0 to 1; the ends are 0 and 1.
    """
    out = np.zeros(count)
    frac = np.linspace(0.0, 1.0, count)
    for side in (side_a, side_b):
        p = vertices[side]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        out += np.interp(frac * s[-1], s, u[side])
    out *= 0.5
    out[0], out[-1] = 0.0, 1.0
    if np.any(np.diff(out) <= 0):
        raise InputError(
            "the patch coordinate does not grow along the sides: the sides are not opposite"
        )
    return out


@dataclass(frozen=True, eq=False)
class PatchGrid:
    """Grid points given by a triangle and barycentric coordinates each, shape (L+1, K+1).

    ``violation`` is the largest negative barycentric coordinate of each target's best triangle
    (0 inside the surface's image); ``miss`` its maximum.
    """

    face: np.ndarray
    bary: np.ndarray
    miss: float
    violation: np.ndarray  # (L+1, K+1) how far each target lies outside its triangle (0 inside)

    def points(self, vertices, faces) -> np.ndarray:
        """(L+1, K+1, 3) points on the triangle mesh ``(vertices, faces)`` (same triangles)."""
        tri = np.asarray(faces, np.int64)[self.face]
        return np.einsum("lkc,lkcd->lkd", self.bary, np.asarray(vertices, np.float64)[tri])


def grid_in_coordinates(surface: TriangleSurface, s, t, s_levels, t_levels) -> PatchGrid:
    """Grid point (l, k) where the piecewise-linear (s, t) equals (s_levels[l], t_levels[k]).

    Each target is looked up in every triangle's (s, t) image (chunked, vectorised); the
    triangle whose barycentric coordinates are least negative is taken and the coordinates are
    clipped to it.  ``miss`` is the largest violation (0 when every target was inside).
    """
    f = surface.faces
    st = np.column_stack([np.asarray(s, np.float64), np.asarray(t, np.float64)])
    a = st[f[:, 0]]
    e1 = st[f[:, 1]] - a
    e2 = st[f[:, 2]] - a
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    ok = np.abs(det) > 1e-14 * max(float(np.abs(det).max()), 1e-300)
    inv_det = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    S, T = np.meshgrid(np.asarray(s_levels, float), np.asarray(t_levels, float), indexing="ij")
    q = np.column_stack([S.ravel(), T.ravel()])
    nq = q.shape[0]
    face = np.zeros(nq, np.int64)
    bary = np.zeros((nq, 3))
    worst = np.zeros(nq)
    step = max(1, 2_000_000 // max(f.shape[0], 1))
    for lo in range(0, nq, step):  # chunks bound the (targets x triangles) table
        r = q[lo : lo + step, None, :] - a[None, :, :]
        lb = (r[..., 0] * e2[None, :, 1] - r[..., 1] * e2[None, :, 0]) * inv_det[None, :]
        lc = (e1[None, :, 0] * r[..., 1] - e1[None, :, 1] * r[..., 0]) * inv_det[None, :]
        la = 1.0 - lb - lc
        m = np.minimum(np.minimum(la, lb), lc)
        m[:, ~ok] = -np.inf
        j = np.argmax(m, axis=1)
        rows = np.arange(j.size)
        face[lo : lo + step] = j
        bary[lo : lo + step] = np.column_stack([la[rows, j], lb[rows, j], lc[rows, j]])
        worst[lo : lo + step] = m[rows, j]
    bary = np.clip(bary, 0.0, None)
    bary /= bary.sum(axis=1, keepdims=True)
    shape = (S.shape[0], S.shape[1])
    violation = np.maximum(0.0, -worst).reshape(shape)
    return PatchGrid(
        face.reshape(shape), bary.reshape(*shape, 3), float(violation.max()), violation
    )
