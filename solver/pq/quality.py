"""The quality map f(U) of vertical planes over (d, θ) (paper Section 2.2.1, Fig. 7(a)).

A vertical plane U is given by its signed distance ``d`` to the barycentre ``c`` of the surface
and its direction angle ``θ ∈ [0, π)`` against the x axis: its unit normal is
``n(θ) = (−sin θ, cos θ, 0)`` and it holds the points ``x`` with ``n · (x − c) = d``.  For every
triangle Δ_i that U meets, ``t1`` is the direction of the intersection line Δ_i ∩ U (the plane
cut with the tangent plane, ``t1 ∝ n × N``), ``t2`` its conjugate direction (Eq. 1) and α_i the
angle between them.  The quality of the plane is ``f(U) = min α_i``: small where U is nearly
tangent to an asymptotic direction (Section 2.1.2), NaN where U misses the surface.

The angle has a closed form.  With the orthonormal tangent frame ``(t1, b = N × t1)`` the shape
operator gives ``S t1 = a t1 + c b`` with ``a = κ_n(t1) = t1ᵀ S t1`` and ``c = bᵀ S t1`` (the
geodesic torsion of t1); the conjugate direction is ``t2 ∝ −c t1 + a b`` and therefore

    α = atan2(|a|, |c|) ∈ [0, π/2].

Where ``|S t1|`` vanishes (a planar point, or t1 along the ruling of a parabolic point)
every direction is conjugate to t1 and α = π/2 is reported, the same convention as
:func:`solver.pq.conjugate.conjugate_directions` (which then takes t2 orthogonal to t1).

For one θ, α on a face depends only on θ and the face, and the face meets exactly the planes
whose d lies in the interval spanned by its three vertices' signed distances, so the map is
an interval-stabbing minimum: α is computed once per (θ, face) and scattered onto the d grid
with ``np.minimum.at``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.core.errors import InputError
from solver.core.planes import vertical_normal

__all__ = [
    "QualityMap",
    "alpha_for_planes",
    "conjugate_angle_closed_form",
    "face_alpha",
    "quality_map",
]

# |S t1| below this times the largest |S| counts as zero (as in solver.pq.conjugate).
_FLAT_TOL = 1e-9
# Faces (almost) parallel to the cutting plane have no intersection direction.
_PARALLEL_SINE = 1e-9
# Bound the (θ, face) work arrays to roughly this many entries per chunk.
_CHUNK_ENTRIES = 2_000_000


def conjugate_angle_closed_form(
    t1: np.ndarray,
    normals: np.ndarray,
    second_form: np.ndarray,
    *,
    flat_tol: float = 1e-9,
    reference: float | None = None,
) -> np.ndarray:
    """Angle α between tangent directions ``t1`` and their conjugates (Eq. 1, Fig. 6).

    Parameters
    ----------
    t1 : (..., 3) ndarray
        Unit tangent directions (orthogonal to ``normals``).
    normals : (..., 3) ndarray
        Unit normals of the tangent planes (broadcast against ``t1``).
    second_form : (..., 3, 3) ndarray
        World second fundamental form S (symmetric, ``S n = 0``).
    flat_tol : float, keyword-only
        Where ``|S t1| <= flat_tol * reference`` every direction is conjugate to t1 and
        α = π/2 (the convention of :func:`solver.pq.conjugate.conjugate_directions`).
    reference : float, keyword-only, optional
        Curvature scale; default the largest Frobenius norm of ``second_form``.

    Returns
    -------
    (...,) ndarray
        ``α = atan2(|t1ᵀ S t1|, |(N × t1)ᵀ S t1|)`` in [0, π/2].
    """
    st1 = np.einsum("...ij,...j->...i", second_form, t1)
    a = np.einsum("...i,...i->...", t1, st1)
    b = np.cross(normals, t1)
    c = np.einsum("...i,...i->...", b, st1)
    alpha = np.arctan2(np.abs(a), np.abs(c))
    if reference is None:
        norms = np.sqrt(np.einsum("...ij,...ij->...", second_form, second_form))
        reference = float(np.nanmax(norms)) if norms.size else 0.0
    flat = np.hypot(a, c) <= flat_tol * reference
    return np.where(flat, 0.5 * np.pi, alpha)


@dataclass(frozen=True, eq=False)
class QualityMap:
    """The sampled quality function f(U) over vertical planes (d, θ) (Section 2.2.1).

    Attributes
    ----------
    d : (n_d,) ndarray
        Signed distances of the planes to :attr:`centroid`, metres, increasing and uniform.
    theta : (n_theta,) ndarray
        Direction angles in [0, π), uniform with step π / n_theta.
    values : (n_theta, n_d) ndarray
        f(U) = min over the triangles the plane meets of the conjugate angle α, radians;
        NaN where the plane misses the surface.
    centroid : (3,) ndarray
        The barycentre of the surface, the origin for d.
    miss : (n_theta, n_d) bool ndarray
        True where the plane meets no triangle.
    """

    d: np.ndarray
    theta: np.ndarray
    values: np.ndarray
    centroid: np.ndarray
    miss: np.ndarray

    def plane(self, d: float, theta: float) -> tuple[np.ndarray, float]:
        """The plane (d, θ) as ``(normal, offset)`` with points ``normal · x = offset``."""
        normal = vertical_normal(float(theta))
        return normal, float(d) + float(normal @ self.centroid)

    def value_at(self, d, theta) -> np.ndarray | float:
        """f at arbitrary (d, θ), bilinear on the grid, periodic in θ.

        The plane (d, θ + π) is the plane (−d, θ) with its normal reversed, so θ is reduced to
        [0, π) (flipping d's sign when it moves by an odd multiple of π) and the cell between
        the last θ row and θ = π interpolates towards the first row read at −d.

        Parameters
        ----------
        d, theta : float or array_like (broadcast together)

        Returns
        -------
        ndarray (or float for scalar input)
            NaN outside the d range or next to a miss.
        """
        d_arr, t_arr = np.broadcast_arrays(
            np.asarray(d, dtype=np.float64), np.asarray(theta, dtype=np.float64)
        )
        shape = d_arr.shape
        dd = d_arr.ravel().copy()
        tt = t_arr.ravel()
        half_turns = np.floor(tt / np.pi)
        tt = tt - half_turns * np.pi
        odd = np.mod(half_turns, 2.0) == 1.0
        dd[odd] = -dd[odd]
        n_theta = self.theta.size
        step = np.pi / n_theta
        pos = tt / step
        i0 = np.minimum(np.floor(pos).astype(np.int64), n_theta - 1)
        w = pos - i0
        i1 = i0 + 1
        wrap = i1 == n_theta
        i1[wrap] = 0
        d1 = np.where(wrap, -dd, dd)
        v0 = self._interp_rows(i0, dd)
        v1 = self._interp_rows(i1, d1)
        out = (1.0 - w) * v0 + w * v1
        # an exact grid row must not be spoilt by a NaN neighbour it has zero weight on
        out = np.where(w == 0.0, v0, out)
        out = out.reshape(shape)
        return float(out) if out.ndim == 0 else out

    def _interp_rows(self, rows: np.ndarray, d: np.ndarray) -> np.ndarray:
        n_d = self.d.size
        step = (self.d[-1] - self.d[0]) / (n_d - 1)
        pos = (d - self.d[0]) / step
        inside = (pos >= 0.0) & (pos <= n_d - 1)
        pos = np.clip(pos, 0.0, n_d - 1)
        j0 = np.minimum(np.floor(pos).astype(np.int64), n_d - 2)
        w = pos - j0
        a = self.values[rows, j0]
        b = self.values[rows, j0 + 1]
        v = np.where(w == 0.0, a, np.where(w == 1.0, b, (1.0 - w) * a + w * b))
        return np.where(inside, v, np.nan)

    def worst_over_d(self) -> np.ndarray:
        """(n_theta,) min over d of f for each θ (NaN-aware; NaN where a row misses entirely)."""
        v = np.where(self.miss, np.inf, self.values)
        v = np.where(np.isnan(v), np.inf, v)
        worst = v.min(axis=1)
        return np.where(np.isinf(worst), np.nan, worst)


def _curvature_scale(curvature) -> float:
    s = np.asarray(curvature.second_form, dtype=np.float64)
    norms = np.sqrt(np.einsum("mij,mij->m", s, s))
    finite = norms[np.isfinite(norms)]
    return float(finite.max()) if finite.size else 0.0


def _angle_coefficients(curvature) -> np.ndarray:
    """Per-face quadratic forms in the plane normal ``n`` behind α (shape (3, 6, m)).

    With ``t1 = n × N = K n`` (``K = −[N]×``) and ``b = N × t1 = B n`` (``B = [N]× K``), the
    quantities ``a = t1ᵀ S t1``, ``c = bᵀ S t1`` and ``g = |t1|²`` are quadratic forms
    ``nᵀ A n``, ``nᵀ C n``, ``nᵀ G n`` in the plane normal.  α = atan2(|a|, |c|) does not depend
    on the length of t1, so the whole (plane, face) table is three small matrix products with
    the monomials of n.
    """
    normals = np.asarray(curvature.normals, dtype=np.float64)
    second_form = np.asarray(curvature.second_form, dtype=np.float64)
    m = normals.shape[0]
    cross = np.zeros((m, 3, 3))
    cross[:, 0, 1], cross[:, 0, 2] = -normals[:, 2], normals[:, 1]
    cross[:, 1, 0], cross[:, 1, 2] = normals[:, 2], -normals[:, 0]
    cross[:, 2, 0], cross[:, 2, 1] = -normals[:, 1], normals[:, 0]
    k_mat = -cross
    b_mat = cross @ k_mat
    s_k = second_form @ k_mat
    forms = np.stack(
        [
            np.swapaxes(k_mat, 1, 2) @ s_k,
            np.swapaxes(b_mat, 1, 2) @ s_k,
            np.swapaxes(k_mat, 1, 2) @ k_mat,
        ]
    )  # (3, m, 3, 3)
    forms = 0.5 * (forms + np.swapaxes(forms, 2, 3))
    return np.stack(
        [
            forms[:, :, 0, 0],
            forms[:, :, 1, 1],
            forms[:, :, 2, 2],
            2.0 * forms[:, :, 0, 1],
            2.0 * forms[:, :, 0, 2],
            2.0 * forms[:, :, 1, 2],
        ],
        axis=1,
    )  # (3, 6, m)


def _monomials(plane_normals: np.ndarray) -> np.ndarray:
    n0, n1, n2 = plane_normals[:, 0], plane_normals[:, 1], plane_normals[:, 2]
    return np.stack([n0 * n0, n1 * n1, n2 * n2, n0 * n1, n0 * n2, n1 * n2], axis=1)


def _outer_sum(mono: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
    """``mono @ coefficients`` for an inner dimension of 6, without BLAS.

    A threaded BLAS call on such a thin product is slower than six fused multiply-adds
    (and fights other processes for the cores), so the product is spelled out.
    """
    out = mono[:, :1] * coefficients[0]
    for j in range(1, mono.shape[1]):  # the six monomials of n, not a loop over faces
        out += mono[:, j : j + 1] * coefficients[j]
    return out


def _face_alpha(coefficients: np.ndarray, plane_normals: np.ndarray, scale: float) -> np.ndarray:
    """α for every (unit plane normal, face) pair: (k, m); +inf where undefined.

    Undefined means the face is parallel to the plane (no intersection direction) or its
    curvature is not finite.  Where ``|S t1| <= 1e-9 · scale`` α = π/2 (see
    :func:`conjugate_angle_closed_form`).
    """
    mono = _monomials(plane_normals)
    a, c, g = (_outer_sum(mono, coefficients[q]) for q in range(3))
    return _alpha_of(a, c, g, scale)


def _alpha_of(a: np.ndarray, c: np.ndarray, g: np.ndarray, scale: float) -> np.ndarray:
    """α = atan2(|a|, |c|) from the quadratic forms of :func:`_angle_coefficients`: π/2 where
    the face is flat along the section, +inf where it is undefined."""
    alpha = np.arctan2(np.abs(a), np.abs(c))
    alpha[np.hypot(a, c) <= _FLAT_TOL * scale * g] = 0.5 * np.pi
    alpha[(g <= _PARALLEL_SINE**2) | np.isnan(alpha)] = np.inf
    return alpha


def face_alpha(curvature, plane_normals, *, pairwise: bool = False) -> np.ndarray:
    """Conjugate angle α on faces for the intersection directions with planes (Sec. 2.2.1).

    Parameters
    ----------
    curvature : SurfaceCurvature
        Per-face ``normals`` and ``second_form`` (m faces).
    plane_normals : (k, 3) array_like
        Plane normals (normalised here).  The direction on a face is ``t1 ∝ n × N``.
    pairwise : bool, keyword-only
        False: the full table, shape (k, m).  True: ``k == m`` and plane normal ``i`` goes
        with face ``i``, shape (m,) (the α of an interpolated plane field, one plane per face).

    Returns
    -------
    ndarray of radians in [0, π/2]
        +inf where a face is parallel to its plane (no intersection direction) or has no
        finite curvature; π/2 where every direction is conjugate to t1 (flat).
    """
    n = np.asarray(plane_normals, dtype=np.float64).reshape(-1, 3)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    coefficients = _angle_coefficients(curvature)
    scale = _curvature_scale(curvature)
    if not pairwise:
        return _face_alpha(coefficients, n, scale)
    if n.shape[0] != coefficients.shape[2]:
        raise InputError(
            f"pairwise face_alpha needs one plane normal per face: {n.shape[0]} normals, "
            f"{coefficients.shape[2]} faces"
        )
    mono = _monomials(n)  # (m, 6)
    a = np.einsum("mc,cm->m", mono, coefficients[0])
    c = np.einsum("mc,cm->m", mono, coefficients[1])
    g = np.einsum("mc,cm->m", mono, coefficients[2])
    alpha = np.arctan2(np.abs(a), np.abs(c))
    alpha[np.hypot(a, c) <= _FLAT_TOL * scale * g] = 0.5 * np.pi
    alpha[(g <= _PARALLEL_SINE**2) | np.isnan(alpha)] = np.inf
    return alpha


def _check_curvature(surface, curvature) -> None:
    m = surface.faces.shape[0]
    s = np.shape(curvature.second_form)
    if s != (m, 3, 3) or np.shape(curvature.normals) != (m, 3):
        raise InputError(
            f"the curvature has second forms {s} and normals {np.shape(curvature.normals)}; "
            f"the surface has {m} faces, so ({m}, 3, 3) and ({m}, 3) are needed"
        )


def quality_map(
    surface,
    curvature,
    *,
    n_d: int = 200,
    n_theta: int = 180,
    d_range: tuple[float, float] | None = None,
) -> QualityMap:
    """Sample the quality function f(U) of vertical planes over (d, θ) (Section 2.2.1).

    Parameters
    ----------
    surface : TriangleSurface
        The reference surface (its area-weighted centroid is the origin for d).
    curvature : SurfaceCurvature
        Per-face ``normals`` (m, 3) and ``second_form`` (m, 3, 3).
    n_d, n_theta : int, keyword-only
        Grid size: d uniform over ``d_range``, θ = k π / n_theta, k = 0 .. n_theta − 1.
    d_range : (float, float), keyword-only, optional
        Default ``(−R, R)`` with R the largest horizontal distance of a vertex from the
        centroid, so every vertical plane that meets the surface is inside the map.

    Returns
    -------
    QualityMap
    """
    _check_curvature(surface, curvature)
    if n_d < 2 or n_theta < 1:
        raise InputError(f"the quality map needs n_d >= 2 and n_theta >= 1, got {n_d}, {n_theta}")
    centroid = np.array(surface.centroid, dtype=np.float64)
    rel = np.asarray(surface.vertices, dtype=np.float64)[:, :2] - centroid[:2]
    if d_range is None:
        radius = float(np.sqrt((rel**2).sum(axis=1)).max())
        d_range = (-radius, radius)
    d0, d1 = float(d_range[0]), float(d_range[1])
    if not (np.isfinite(d0) and np.isfinite(d1) and d1 > d0):
        raise InputError(f"d_range must be increasing and finite, got {d_range}")
    d = np.linspace(d0, d1, n_d)
    step = (d1 - d0) / (n_d - 1)
    theta = np.arange(n_theta, dtype=np.float64) * (np.pi / n_theta)
    faces = np.asarray(surface.faces)
    m = faces.shape[0]

    scale = _curvature_scale(curvature)
    coefficients = _angle_coefficients(curvature)
    values: np.ndarray = np.full(n_theta * n_d, np.inf)
    covered = np.zeros(n_theta * n_d, dtype=bool)
    chunk = max(1, _CHUNK_ENTRIES // max(m, 1))
    for start in range(0, n_theta, chunk):  # chunks of θ rows bound the memory
        rows = np.arange(start, min(start + chunk, n_theta))
        normals_theta = vertical_normal(theta[rows])  # (k, 3)
        alpha = _face_alpha(coefficients, normals_theta, scale)  # (k, m)
        signed = normals_theta[:, :2] @ rel.T  # (k, n)
        s0, s1, s2 = signed[:, faces[:, 0]], signed[:, faces[:, 1]], signed[:, faces[:, 2]]
        s_min = np.minimum(np.minimum(s0, s1), s2)
        s_max = np.maximum(np.maximum(s0, s1), s2)
        lo = np.ceil((s_min - d0) / step).astype(np.int64)
        hi = np.floor((s_max - d0) / step).astype(np.int64)
        lo = np.maximum(lo, 0)
        hi = np.minimum(hi, n_d - 1)
        count = np.maximum(hi - lo + 1, 0).ravel()
        total = int(count.sum())
        if total == 0:
            continue
        # rasterise every face's interval [lo, hi] of d-cells: one entry per covered cell
        owner = np.repeat(np.arange(count.size), count)
        first = np.cumsum(count) - count
        offset_in_run = np.arange(total) - first[owner]
        row_of = rows[owner // m]
        cell = row_of * n_d + lo.ravel()[owner] + offset_in_run
        np.minimum.at(values, cell, alpha.ravel()[owner])
        covered[cell] = True

    values = values.reshape(n_theta, n_d)
    miss = ~covered.reshape(n_theta, n_d)
    values = np.where(np.isinf(values), np.nan, values)
    return QualityMap(d=d, theta=theta, values=values, centroid=centroid, miss=miss)


def alpha_for_planes(surface, curvature, normals, offsets) -> tuple[np.ndarray, np.ndarray]:
    """Quality f(U) = min α over the faces each (general) plane meets (Section 2.2.1).

    Parameters
    ----------
    surface : TriangleSurface
    curvature : SurfaceCurvature
    normals : (N, 3) array_like
        Plane normals (normalised here).
    offsets : (N,) array_like
        Plane k holds the points ``normals[k] · x = offsets[k]`` (after normalisation of the
        normal, the offset is divided by the same length).

    Returns
    -------
    alpha : (N,) ndarray
        Min conjugate angle, radians; NaN for a plane that meets no face.
    face : (N,) ndarray of int64
        The face where the minimum occurs, −1 for a miss.
    """
    _check_curvature(surface, curvature)
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    o = np.asarray(offsets, dtype=np.float64).reshape(-1)
    if o.size != n.shape[0]:
        raise InputError(f"{n.shape[0]} plane normals but {o.size} offsets")
    length = np.linalg.norm(n, axis=1)
    if n.shape[0] and (not np.isfinite(n).all() or np.any(length == 0) or not np.isfinite(o).all()):
        k = int(np.flatnonzero(~np.isfinite(length) | (length == 0) | ~np.isfinite(o))[0])
        raise InputError(f"plane {k} has a zero or non-finite normal or offset")
    n = n / length[:, None]
    o = o / length
    vertices = np.asarray(surface.vertices, dtype=np.float64)
    faces = np.asarray(surface.faces)
    m = faces.shape[0]
    scale = _curvature_scale(curvature)
    coefficients = _angle_coefficients(curvature)
    alpha_out = np.full(n.shape[0], np.nan)
    face_out = np.full(n.shape[0], -1, dtype=np.int64)
    chunk = max(1, _CHUNK_ENTRIES // max(m, 1))
    for start in range(0, n.shape[0], chunk):
        sl = slice(start, min(start + chunk, n.shape[0]))
        signed = vertices @ n[sl].T - o[sl]  # (n_v, k)
        signed = signed.T
        s0, s1, s2 = signed[:, faces[:, 0]], signed[:, faces[:, 1]], signed[:, faces[:, 2]]
        meets = (np.minimum(np.minimum(s0, s1), s2) <= 0.0) & (
            np.maximum(np.maximum(s0, s1), s2) >= 0.0
        )
        # α only on the faces each plane meets (a plane section crosses a thin band of the
        # faces: the whole (plane, face) table took 60 ms of the window's GUI thread at 68
        # planes on a 6,000-face roof)
        k_hit, f_hit = np.nonzero(meets)
        alpha = np.full(k_hit.size, np.inf)
        if k_hit.size:
            alpha = _pair_alpha(coefficients[:, :, f_hit], n[sl][k_hit], scale)
        # the smallest α per plane, the first face of it in face order (as an argmin would)
        order = np.lexsort((f_hit, alpha, k_hit))
        k_sorted = k_hit[order]
        first = np.r_[True, k_sorted[1:] != k_sorted[:-1]] if k_sorted.size else k_sorted
        planes = sl.start + k_sorted[first]
        val = alpha[order][first]
        face_out[planes] = f_hit[order][first]
        alpha_out[planes] = np.where(np.isfinite(val), val, np.nan)
    return alpha_out, face_out


def _pair_alpha(coefficients: np.ndarray, plane_normals: np.ndarray, scale: float) -> np.ndarray:
    """α for the pairs (``plane_normals[p]``, the face of ``coefficients[:, :, p]``): (P,);
    +inf where undefined (as :func:`_face_alpha`, one pair per column)."""
    mono = _monomials(plane_normals)  # (P, 6)
    a, c, g = (np.einsum("pj,jp->p", mono, coefficients[q]) for q in range(3))
    return _alpha_of(a, c, g, scale)
