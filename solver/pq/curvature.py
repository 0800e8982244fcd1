"""Curvature of a reference surface by jet fitting (paper Section 2.2, after Cazals and Pouget).

Section 2.2 needs, at every face barycentre of the reference mesh, the second fundamental
form, to compute conjugate directions (Eq. 1) and asymptotic directions.  Following Cazals and
Pouget ("Estimating differential quantities using polynomial fitting of osculating jets",
SGP 2003) we fit, at each face, a polynomial height function of degree 2 or 3 over a local
frame to the neighbouring vertices by weighted least squares and take the exact curvature of
that polynomial surface at the face barycentre.

All results are collected in :class:`SurfaceCurvature`, whose central field is the second
fundamental form as a symmetric ``3 x 3`` tensor ``S`` in world coordinates with ``S n = 0``:
for a unit tangent ``t`` the normal curvature is ``kappa_n(t) = t^T S t``, positive when the
surface bends towards the normal ``n``.  For tangents ``t1, t2`` the bilinear form
``t1^T S t2`` is the left-hand side of Eq. (1), so conjugacy needs no parametrisation.

:func:`height_field_curvature` computes the same quantities from exact derivatives of a
height field ``z = f(x, y)``; it is the ground truth of the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from solver.core.errors import InputError
from solver.core.surface import TriangleSurface

__all__ = [
    "SurfaceCurvature",
    "height_field_curvature",
    "jet_fit_curvature",
    "second_form_from_graph",
]

# faces per batch: keeps the padded Vandermonde matrices of a batch to a few tens of MB
_BATCH = 4096


@dataclass(frozen=True, eq=False)
class SurfaceCurvature:
    """Per-face curvature of a surface (paper Section 2.1.2, Eq. 1).

    Attributes
    ----------
    points : (m, 3) ndarray
        Where the curvature is given (the face barycentres for jet fitting).
    normals : (m, 3) ndarray
        Unit normals (oriented like the face normals of the mesh).
    second_form : (m, 3, 3) ndarray
        Symmetric tensors ``S`` with ``S n = 0``; ``kappa_n(t) = t^T S t`` for a unit tangent
        ``t``, positive when the surface bends towards ``n``.
    k1, k2 : (m,) ndarray
        Principal curvatures, ``k1 >= k2``.
    d1, d2 : (m, 3) ndarray
        Unit principal directions (tangent, ``d1 x d2 = n``).
    gaussian, mean : (m,) ndarray
        ``K = k1 k2`` and ``H = (k1 + k2) / 2``.
    """

    points: np.ndarray
    normals: np.ndarray
    second_form: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    gaussian: np.ndarray
    mean: np.ndarray

    def __len__(self) -> int:
        return int(self.points.shape[0])

    @classmethod
    def from_second_form(cls, points, normals, second_form) -> SurfaceCurvature:
        """Complete a curvature record from points, unit normals and tensors ``S``.

        ``S`` is symmetrised and projected onto the tangent planes (so that ``S n = 0``
        holds exactly); principal curvatures and directions come from its restriction to the
        tangent plane.
        """
        p = np.array(points, dtype=np.float64, copy=True).reshape(-1, 3)
        n = np.array(normals, dtype=np.float64, copy=True).reshape(-1, 3)
        s = np.array(second_form, dtype=np.float64, copy=True).reshape(-1, 3, 3)
        if not (p.shape[0] == n.shape[0] == s.shape[0]):
            raise InputError(
                f"points, normals and second_form disagree in length: "
                f"{p.shape[0]}, {n.shape[0]}, {s.shape[0]}"
            )
        nn = np.linalg.norm(n, axis=1)
        if np.any(~(nn > 0)):
            raise InputError(f"normal {int(np.flatnonzero(~(nn > 0))[0])} is zero or not finite")
        n /= nn[:, None]
        b1, b2 = _tangent_basis(n)
        basis = np.stack([b1, b2], axis=2)  # (m, 3, 2)
        t = np.einsum("mia,mij,mjb->mab", basis, s, basis)
        t = 0.5 * (t + np.swapaxes(t, 1, 2))
        s = np.einsum("mia,mab,mjb->mij", basis, t, basis)  # symmetric, S n = 0
        evals, evecs = np.linalg.eigh(t)  # ascending
        k2 = evals[:, 0].copy()
        k1 = evals[:, 1].copy()
        d1 = np.einsum("mia,ma->mi", basis, evecs[:, :, 1])
        d2 = np.cross(n, d1)
        return cls(
            points=p,
            normals=n,
            second_form=s,
            k1=k1,
            k2=k2,
            d1=d1,
            d2=d2,
            gaussian=k1 * k2,
            mean=0.5 * (k1 + k2),
        )

    def normal_curvature(self, tangents) -> np.ndarray:
        """(m,) normal curvature ``t^T S t / t^T t`` of one tangent per face."""
        t = np.asarray(tangents, dtype=np.float64).reshape(-1, 3)
        return np.einsum("mi,mij,mj->m", t, self.second_form, t) / (t * t).sum(1)

    def asymptotic_directions(self) -> np.ndarray:
        """(m, 2, 3) the two unit asymptotic directions per face; NaN where ``K >= 0``.

        At a hyperbolic point ``kappa_n = k1 cos^2(phi) + k2 sin^2(phi)`` vanishes for
        ``tan^2(phi) = -k1 / k2``; the directions are ``cos(phi) d1 +- sin(phi) d2``
        (self-conjugate, Section 2.1.2).
        """
        out = np.full((len(self), 2, 3), np.nan)
        hyp = self.gaussian < 0
        k1 = self.k1[hyp]
        k2 = self.k2[hyp]
        phi = np.arctan(np.sqrt(-k1 / k2))
        c = np.cos(phi)[:, None]
        s = np.sin(phi)[:, None]
        out[hyp, 0] = c * self.d1[hyp] + s * self.d2[hyp]
        out[hyp, 1] = c * self.d1[hyp] - s * self.d2[hyp]
        return out


# ---------------------------------------------------------------------------- helpers
def _tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal tangent bases (b1, b2) with b1 x b2 = n, for unit normals n (m, 3)."""
    # helper axis: the world axis least aligned with n
    axis = np.zeros_like(n)
    axis[np.arange(n.shape[0]), np.argmin(np.abs(n), axis=1)] = 1.0
    b1 = np.cross(axis, n)
    b1 /= np.linalg.norm(b1, axis=1, keepdims=True)
    b2 = np.cross(n, b1)
    return b1, b2


def second_form_from_graph(hu, hv, huu, huv, hvv) -> tuple[np.ndarray, np.ndarray]:
    """Normal and second-form tensor of a graph ``h = h(u, v)`` in its own (u, v, h) frame.

    For ``x(u, v) = (u, v, h)``, ``n = (-h_u, -h_v, 1) / W`` with ``W = sqrt(1 + h_u^2 +
    h_v^2)``, and the second fundamental form ``II = [[h_uu, h_uv], [h_uv, h_vv]] / W``.  The
    tensor is ``S = J^{+T} II J^{+}`` with ``J = [x_u x_v]`` and ``J^+`` its pseudo-inverse,
    so that ``J^T S J = II`` and ``S n = 0``.

    Returns
    -------
    normals : (m, 3) ndarray
    second_form : (m, 3, 3) ndarray
    """
    hu = np.asarray(hu, dtype=np.float64).ravel()
    hv = np.asarray(hv, dtype=np.float64).ravel()
    m = hu.size
    huu, huv, hvv = (np.asarray(a, dtype=np.float64).ravel() for a in (huu, huv, hvv))
    w = np.sqrt(1.0 + hu * hu + hv * hv)
    normals = np.stack([-hu, -hv, np.ones(m)], axis=1) / w[:, None]
    jac = np.zeros((m, 3, 2))
    jac[:, 0, 0] = 1.0
    jac[:, 1, 1] = 1.0
    jac[:, 2, 0] = hu
    jac[:, 2, 1] = hv
    first = np.einsum("mia,mib->mab", jac, jac)
    pinv = np.linalg.solve(first, np.swapaxes(jac, 1, 2))  # (m, 2, 3) = (J^T J)^-1 J^T
    second = np.empty((m, 2, 2))
    second[:, 0, 0] = huu / w
    second[:, 0, 1] = second[:, 1, 0] = huv / w
    second[:, 1, 1] = hvv / w
    s = np.einsum("mai,mab,mbj->mij", pinv, second, pinv)
    return normals, s


def height_field_curvature(points_xy, fx, fy, fxx, fxy, fyy, *, z=None) -> SurfaceCurvature:
    """Exact curvature of a height field ``z = f(x, y)`` from its derivatives (normal up).

    Parameters
    ----------
    points_xy : (m, 2) or (m, 3) array_like
        Where the derivatives are taken.  With three columns they are the points.
    fx, fy, fxx, fxy, fyy : (m,) array_like
        First and second partial derivatives of ``f`` there.
    z : (m,) array_like, keyword-only, optional
        Heights ``f(x, y)``, used for ``points`` when ``points_xy`` has two columns; without
        them ``points[:, 2]`` is NaN.

    Returns
    -------
    SurfaceCurvature
        With normals pointing up (``n_z > 0``).
    """
    p = np.asarray(points_xy, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise InputError(f"points_xy must have shape (m, 2) or (m, 3), got {p.shape}")
    if p.shape[1] == 2:
        zz = np.full(p.shape[0], np.nan) if z is None else np.asarray(z, np.float64).ravel()
        p = np.column_stack([p, zz])
    derivs = [
        np.broadcast_to(np.asarray(a, np.float64), (p.shape[0],)) for a in (fx, fy, fxx, fxy, fyy)
    ]
    normals, s = second_form_from_graph(*derivs)
    return SurfaceCurvature.from_second_form(p, normals, s)


def _monomials(degree: int) -> list[tuple[int, int]]:
    return [(i, d - i) for d in range(degree + 1) for i in range(d, -1, -1)]


def _padded_neighbourhoods(surface: TriangleSurface, rings: int | None, radius: float | None):
    """Neighbour vertex indices per face as a padded (m, k) array and a validity mask."""
    m = surface.n_faces
    if radius is not None:
        tree = cKDTree(surface.vertices)
        lists = tree.query_ball_point(surface.barycenters, r=radius)
        counts = np.fromiter((len(q) for q in lists), dtype=np.int64, count=m)
        flat = np.fromiter((i for q in lists for i in q), dtype=np.int64, count=int(counts.sum()))
        # a face always sees its own corners, even when the radius is smaller than the face
        own = surface.faces
        rows = np.concatenate([np.repeat(np.arange(m), counts), np.repeat(np.arange(m), 3)])
        cols = np.concatenate([flat, own.ravel()])
        ring = sp.coo_array(
            (np.ones(rows.size, bool), (rows, cols)), shape=(m, surface.n_vertices)
        ).tocsr()
    else:
        ring = surface.face_k_ring(2 if rings is None else rings)
    ring.sum_duplicates()
    ring.sort_indices()
    counts = np.diff(ring.indptr)
    k = int(counts.max())
    pos = np.arange(ring.indices.size) - np.repeat(ring.indptr[:-1], counts)
    idx = np.zeros((m, k), np.int64)
    valid = np.zeros((m, k), bool)
    row = np.repeat(np.arange(m), counts)
    idx[row, pos] = ring.indices
    valid[row, pos] = True
    return idx, valid, counts


def jet_fit_curvature(
    surface: TriangleSurface,
    *,
    degree: int = 2,
    rings: int = 2,
    radius: float | None = None,
    weighting: str = "gaussian",
    known: SurfaceCurvature | None = None,
) -> SurfaceCurvature:
    """Curvature at the face barycentres by jet fitting (Section 2.2, Cazals and Pouget).

    For each face: a local frame (PCA of the neighbourhood, its normal oriented like the
    face normal; the face normal when PCA is degenerate), a polynomial height function
    ``h(u, v)`` of ``degree`` 2 or 3 fitted to the neighbour vertices by weighted least squares
    in that frame (coordinates scaled by the neighbourhood radius for conditioning), and the
    exact normal and second fundamental form of the fitted graph at the barycentre's
    projection (:func:`second_form_from_graph`), rotated to world coordinates.  All faces are
    fitted at once in batches (padded Vandermonde matrices, batched normal equations).

    Parameters
    ----------
    surface : TriangleSurface
    degree : {2, 3}, keyword-only
        Degree of the jet.  Faces with too few neighbours for a cubic fit fall back to 2.
    rings : int, keyword-only
        Neighbourhood: the vertices within ``rings`` rings of the face's three corners.
    radius : float, keyword-only, optional
        Instead of rings: the vertices within this (Euclidean) distance of the barycentre.
    weighting : {"gaussian", "uniform"}, keyword-only
        Least-squares weights ``exp(-r^2 / (2 sigma^2))`` with ``sigma`` the neighbourhood's
        root-mean-square radius, or all ones.
    known : SurfaceCurvature, keyword-only, optional
        The curvature of the surface's first ``len(known)`` faces, fitted before (a design
        whose extension past its boundary adds faces after its own): only the others are
        fitted.

    Returns
    -------
    SurfaceCurvature
        ``points`` are the barycentres; ``normals`` the fitted normals (oriented like the
        face normals).
    """
    if degree not in (2, 3):
        raise InputError(f"jet fitting degree must be 2 or 3, got {degree}")
    if weighting not in ("gaussian", "uniform"):
        raise InputError(f"weighting must be 'gaussian' or 'uniform', got {weighting!r}")
    if radius is not None:
        if not (np.isfinite(radius) and radius > 0):
            raise InputError(f"the neighbourhood radius must be positive, got {radius}")
    elif int(rings) < 1:
        raise InputError(f"the neighbourhood needs at least 1 ring, got {rings}")
    m = surface.n_faces
    start = 0 if known is None else len(known)
    if start > m:
        raise InputError(f"the known curvature has {start} faces but the surface only {m}")
    idx, valid, counts = _padded_neighbourhoods(
        surface, None if radius is not None else int(rings), radius
    )
    normals = np.empty((m, 3))
    second = np.empty((m, 3, 3))
    if known is not None:
        normals[:start] = known.normals
        second[:start] = known.second_form
    for lo in range(start, m, _BATCH):
        hi = min(m, lo + _BATCH)
        normals[lo:hi], second[lo:hi] = _fit_batch(
            surface, np.arange(lo, hi), idx[lo:hi], valid[lo:hi], counts[lo:hi], degree, weighting
        )
    return SurfaceCurvature.from_second_form(surface.barycenters, normals, second)


def _fit_batch(surface, faces, idx, valid, counts, degree, weighting):
    b = faces.size
    center = surface.barycenters[faces]  # (b, 3)
    d = surface.vertices[idx] - center[:, None, :]  # (b, k, 3)
    d = np.where(valid[:, :, None], d, 0.0)
    cnt = counts[:, None].astype(np.float64)
    r2 = (d * d).sum(2)
    scale = np.sqrt(r2.sum(1) / counts)  # rms radius
    scale = np.where(scale > 0, scale, 1.0)
    d = d / scale[:, None, None]
    # local frame from PCA; the smallest axis, oriented like the face normal, is "up"
    mu = d.sum(1) / cnt
    dc = np.where(valid[:, :, None], d - mu[:, None, :], 0.0)
    cov = np.einsum("bki,bkj->bij", dc, dc)
    _, evecs = np.linalg.eigh(cov)
    w_axis = evecs[:, :, 0]
    fn = surface.face_normals[faces]
    dots = (w_axis * fn).sum(1)
    w_axis = np.where(dots[:, None] < 0, -w_axis, w_axis)
    # degenerate PCA (nearly collinear or too few points): use the face normal
    bad = (np.abs(dots) < 0.5) | (counts < 4)
    w_axis[bad] = fn[bad]
    e1, e2 = _tangent_basis(w_axis)
    rot = np.stack([e1, e2, w_axis], axis=2)  # columns: local axes in world coordinates
    loc = np.einsum("bki,bij->bkj", d, rot)
    u, v, h = loc[..., 0], loc[..., 1], loc[..., 2]
    if weighting == "gaussian":
        wts = np.exp(-0.5 * (u * u + v * v + h * h))  # scaled coordinates: sigma = rms radius
    else:
        wts = np.ones_like(u)
    wts = np.where(valid, wts, 0.0)
    mons = _monomials(degree)
    a = np.stack([u**i * v**j for i, j in mons], axis=2)  # (b, k, p)
    p = len(mons)
    # cubic columns only where there are enough points for a well-posed cubic fit
    colmask = np.ones((b, p), bool)
    if degree == 3:
        few = counts < 15
        colmask[few, 6:] = False
    a = a * colmask[:, None, :]
    aw = a * wts[:, :, None]
    normal_mat = np.einsum("bkp,bkq->bpq", aw, a)
    rhs = np.einsum("bkp,bk->bp", aw, h)
    # masked columns get a unit diagonal (coefficient 0); a tiny ridge keeps rank-deficient
    # neighbourhoods solvable instead of failing the whole batch
    tr = np.trace(normal_mat, axis1=1, axis2=2) / p
    ridge = np.where(colmask, 1e-12 * tr[:, None], 1.0)
    normal_mat = normal_mat + ridge[:, :, None] * np.eye(p)[None]
    coef = np.linalg.solve(normal_mat, rhs[:, :, None])[:, :, 0]
    # monomial order: 1, u, v, u^2, uv, v^2, (u^3, u^2 v, u v^2, v^3)
    hu = coef[:, 1]
    hv = coef[:, 2]
    huu = 2.0 * coef[:, 3] / scale
    huv = coef[:, 4] / scale
    hvv = 2.0 * coef[:, 5] / scale
    n_loc, s_loc = second_form_from_graph(hu, hv, huu, huv, hvv)
    n_world = np.einsum("bij,bj->bi", rot, n_loc)
    s_world = np.einsum("bia,bac,bjc->bij", rot, s_loc, rot)
    return n_world, s_world
