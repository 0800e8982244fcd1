"""The plane parameter and the conjugate direction field of a plane family (paper Section 2.2.1).

Section 2.2.1 rationalises a surface ``S`` with a family of planes ``U_0, ..., U_{N-1}``: one
direction ``t1`` of the guiding frame field lies in the (interpolated) plane through a face, the
other, ``t2``, is conjugate to it (Eq. 1).  Here the family is turned into a scalar on the
surface, the *plane parameter* ``phi``: the fractional index of the plane through each vertex
(``phi = k`` on plane ``k``, linear in the signed distances between two consecutive planes).
Its level sets are the intersection curves of the interpolated planes with ``S``; on each
triangle ``phi`` is linear, so ``t1`` is the direction of its level set there and ``t2`` the
conjugate direction.  :mod:`solver.pq.remesh` builds the quad grid from ``phi`` and a second
coordinate aligned with ``t2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.core.errors import InputError
from solver.core.surface import TriangleSurface
from solver.pq.conjugate import conjugate_angle, conjugate_directions
from solver.pq.curvature import SurfaceCurvature

__all__ = [
    "ConjugateField",
    "plane_arrays",
    "checked_phi",
    "conjugate_field",
    "guide_field",
    "orthogonal_field",
    "face_gradients",
    "plane_parameter",
    "signed_plane_distances",
]


def plane_arrays(normals, offsets) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``(unit normals (N, 3), offsets (N,))`` of planes ``n_k . x = o_k``, N >= 2."""
    n = np.array(normals, dtype=np.float64, copy=True)
    o = np.array(offsets, dtype=np.float64, copy=True).ravel()
    if n.ndim != 2 or n.shape[1] != 3:
        raise InputError(f"plane normals must have shape (N, 3), got {n.shape}")
    if o.shape[0] != n.shape[0]:
        raise InputError(
            f"{n.shape[0]} plane normals but {o.shape[0]} offsets: one offset per plane is needed"
        )
    if n.shape[0] < 2:
        raise InputError(f"a plane family needs at least 2 planes, got {n.shape[0]}")
    if not (np.isfinite(n).all() and np.isfinite(o).all()):
        k = int(np.flatnonzero(~(np.isfinite(n).all(1) & np.isfinite(o)))[0])
        raise InputError(f"plane {k} has a non-finite normal or offset")
    length = np.linalg.norm(n, axis=1)
    if (length <= 0).any():
        raise InputError(f"plane {int(np.flatnonzero(length <= 0)[0])} has a zero normal")
    return n / length[:, None], o / length


def signed_plane_distances(points, normals, offsets) -> np.ndarray:
    """Signed distances of points to the planes ``n_k . x = o_k`` (as :class:`PlaneFamily`).

    Normals and offsets are divided by ``|n_k|``, so the result is ``n_k . x / |n_k| - o_k /
    |n_k|``, the Euclidean signed distance (the convention of
    :meth:`solver.core.planes.PlaneFamily.signed_distances`).

    Parameters
    ----------
    points : (p, 3) array_like
    normals : (N, 3) array_like
        Plane normals, not necessarily unit.
    offsets : (N,) array_like
        Plane ``k`` is ``{x : n_k . x = o_k}``.

    Returns
    -------
    (p, N) ndarray
    """
    n, o = plane_arrays(normals, offsets)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return p @ n.T - o[None, :]


def plane_parameter(surface: TriangleSurface, normals, offsets) -> np.ndarray:
    """The fractional plane index ``phi`` of every vertex (the first remeshing coordinate).

    Between consecutive planes ``k`` and ``k + 1`` with signed distances ``s_k`` and
    ``s_{k+1}`` of opposite signs, ``phi = k + s_k / (s_k - s_{k+1})``, so ``phi = k`` exactly
    on plane ``k`` and the level set ``phi = c`` is the interpolated plane of the family through
    the point (Section 2.2.1, "the user-defined planes are then interpolated").  Outside the
    family ``phi`` is extrapolated linearly with the first (last) pair of planes.  For a family
    that is not parallel several pairs may bracket a far-away point; the pair closest to the
    point (smallest ``|s_k| + |s_{k+1}|``) is taken.

    Parameters
    ----------
    surface : TriangleSurface
    normals : (N, 3) array_like
        Plane normals in family order, ``N >= 2``; consistently oriented along the family.
    offsets : (N,) array_like
        Plane ``k`` is ``{x : n_k . x = o_k}`` (as in :class:`solver.core.planes.PlaneFamily`, whose
        ``normals`` and ``offsets`` can be passed directly).

    Returns
    -------
    (n,) ndarray of float64

    Raises
    ------
    InputError
        For malformed planes, or when two consecutive planes give equal signed distances at a
        vertex that they would have to bracket or extrapolate (coincident planes).
    """
    s = signed_plane_distances(surface.vertices, normals, offsets)
    nv, n_planes = s.shape
    a = s[:, :-1]
    b = s[:, 1:]
    den = a - b
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = a / den
    bracket = (a * b <= 0) & (den != 0)
    # choose the bracketing pair nearest to the point
    cost = np.where(bracket, np.abs(a) + np.abs(b), np.inf)
    k = np.argmin(cost, axis=1)
    rows = np.arange(nv)
    has = np.isfinite(cost[rows, k])
    phi = np.where(has, k + frac[rows, k], np.nan)
    # beyond the family: extrapolate with the first or the last pair, whichever lies outside
    out = ~has
    if out.any():
        first = frac[out, 0]
        last = (n_planes - 2) + frac[out, -1]
        use_first = np.abs(np.where(np.isfinite(first), first, np.inf)) <= np.abs(
            np.where(np.isfinite(last), last - (n_planes - 1), np.inf)
        )
        phi[out] = np.where(use_first, first, last)
    bad = ~np.isfinite(phi)
    if bad.any():
        vi = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"plane_parameter: vertex {vi} cannot be placed in the family "
            "(consecutive planes coincide there)"
        )
    return phi


def face_gradients(surface: TriangleSurface) -> np.ndarray:
    """Gradients of the three hat functions on every triangle, ``(m, 3 corners, 3)``.

    ``grad B_c = n x (v_{c+2} - v_{c+1}) / (2 A)``: a piecewise-linear ``u`` has gradient
    ``sum_c u_c grad B_c`` on the face, lying in the face's plane.
    """
    v = surface.vertices
    f = surface.faces
    n = surface.face_normals
    two_area = 2.0 * surface.face_areas
    out = np.empty((f.shape[0], 3, 3))
    for c in range(3):  # three corners, not a loop over faces
        opposite = v[f[:, (c + 2) % 3]] - v[f[:, (c + 1) % 3]]
        out[:, c] = np.cross(n, opposite) / two_area[:, None]
    return out


@dataclass(frozen=True, eq=False)
class ConjugateField:
    """A conjugate direction pair per face (paper Section 2.2.1, Eq. 1).

    Attributes
    ----------
    t1 : (m, 3) ndarray
        Unit direction of the level set of ``phi`` in each face: the intersection of the
        interpolated plane with the face.  Oriented so that ``(t1, grad phi, n)`` is
        right-handed (``t1 = grad phi x n / |...|``).
    t2 : (m, 3) ndarray
        Unit tangent conjugate to ``t1`` (``t1^T S t2 = 0``, Eq. 1), computed in the jet's
        tangent plane and projected to the face's plane; oriented towards increasing ``phi``
        (``(t1 x t2) . n > 0``).
    alpha : (m,) ndarray
        The angle in ``[0, pi/2]`` between the lines of ``t1`` and ``t2`` (radians).
    phi_gradient : (m, 3) ndarray
        ``grad phi`` on each face (its inverse length is the local plane spacing).
    """

    t1: np.ndarray
    t2: np.ndarray
    alpha: np.ndarray
    phi_gradient: np.ndarray

    def __len__(self) -> int:
        return int(self.t1.shape[0])


def checked_phi(surface: TriangleSurface, phi) -> np.ndarray:
    """``phi`` as float64, one finite value per vertex of ``surface`` (else an InputError)."""
    p = np.asarray(phi, dtype=np.float64).ravel()
    if p.shape[0] != surface.n_vertices:
        raise InputError(
            f"phi has {p.shape[0]} values but the surface {surface.n_vertices} vertices"
        )
    if not np.isfinite(p).all():
        raise InputError(f"phi is not finite at vertex {int(np.flatnonzero(~np.isfinite(p))[0])}")
    return p


def _level_set_directions(
    surface: TriangleSurface, phi
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t1, grad phi, face normals)``: the unit direction of the level set of ``phi`` in each
    face (an edge's direction where ``phi`` is constant on the face), oriented so that
    ``(t1, grad phi, n)`` is right-handed."""
    p = checked_phi(surface, phi)
    n = surface.face_normals
    grad = np.einsum("fc,fcd->fd", p[surface.faces], face_gradients(surface))
    t1 = np.cross(grad, n)
    length = np.linalg.norm(t1, axis=1)
    scale = float(np.median(length[length > 0])) if (length > 0).any() else 1.0
    flat = ~(length > 1e-12 * scale)
    if flat.any():
        # phi constant on the face (it lies in an interpolated plane): any tangent will do; take
        # the direction of the first edge so the face still has a frame
        v = surface.vertices
        f = surface.faces[flat]
        t1[flat] = v[f[:, 1]] - v[f[:, 0]]
        length[flat] = np.linalg.norm(t1[flat], axis=1)
    t1 /= length[:, None]
    return t1, grad, n


def conjugate_field(surface: TriangleSurface, curvature: SurfaceCurvature, phi) -> ConjugateField:
    """The conjugate field guided by a plane family (Section 2.2.1, Fig. 7(c)).

    Parameters
    ----------
    surface : TriangleSurface
    curvature : SurfaceCurvature
        Per-face second form ``S`` and normals (e.g. from jet fitting at the barycentres).
    phi : (n,) array_like
        The plane parameter of the vertices (:func:`plane_parameter`).

    Returns
    -------
    ConjugateField

    Raises
    ------
    InputError
        When the array sizes disagree, or ``phi`` is not finite.
    """
    if len(curvature) != surface.n_faces:
        raise InputError(
            f"the curvature has {len(curvature)} faces but the surface {surface.n_faces}"
        )
    t1, grad, n = _level_set_directions(surface, phi)
    t2 = conjugate_directions(curvature.second_form, curvature.normals, t1)
    # back into the face's plane, where the piecewise-linear parametrisation lives
    t2 = t2 - (t2 * n).sum(1, keepdims=True) * n
    t2 /= np.linalg.norm(t2, axis=1, keepdims=True)
    t2[(np.cross(t1, t2) * n).sum(1) < 0] *= -1.0
    return ConjugateField(t1=t1, t2=t2, alpha=conjugate_angle(t1, t2), phi_gradient=grad)


def orthogonal_field(surface: TriangleSurface, phi) -> ConjugateField:
    """The orthogonal field guided by a plane family, for P+90° meshes (Sec. 6.3, Table 3).

    ``t1`` runs along the plane sections as in :func:`conjugate_field`; ``t2 = n x t1`` crosses
    them at right angles in each face (towards increasing ``phi``), so the grid's second
    family follows the orthogonal trajectories of the plane sections and ``alpha`` is 90°
    everywhere.  No curvature is needed: the faces of such a mesh are not planar.
    """
    t1, grad, n = _level_set_directions(surface, phi)
    t2 = np.cross(n, t1)
    t2 /= np.linalg.norm(t2, axis=1, keepdims=True)
    alpha = np.full(t1.shape[0], 0.5 * np.pi)
    return ConjugateField(t1=t1, t2=t2, alpha=alpha, phi_gradient=grad)


def guide_field(
    surface: TriangleSurface, curvature: SurfaceCurvature, phi, *, faces: str = "planar"
) -> ConjugateField:
    """The field a grid follows: conjugate for planar faces (P+PQ), orthogonal for
    ``faces="orthogonal"`` (P+90°)."""
    if faces == "orthogonal":
        return orthogonal_field(surface, phi)
    return conjugate_field(surface, curvature, phi)
