"""The Airy stress surface Φ of a mesh under vertical loads (paper Section 3.2.1, Eq. 4).

Convention (used everywhere in planarlines): at every free vertex i,

    Σ_j w_ij (v_i − v_j) = (0, 0, p_i),                                           (Eq. 3)

with p_i > 0 a downward load and w_ij > 0 compression, w_ij < 0 tension.

Φ = (x, y, φ(x, y)) is a polyhedral surface with the same top view M̄ as the mesh, one plane per
face, whose gradients ∇φ|_f are the vertices of the reciprocal diagram M̄*
(:mod:`solver.funicular.reciprocal`).  Across an edge v̄_i → v̄_j with face k on its left and l on its right
(faces counter-clockwise in the top view) the gradient jump is the force rotated by −90°, and

    β(ē_ij) = J (∇φ|_k − ∇φ|_l) · ē_ij = w_ij ‖v̄_i − v̄_j‖,                         (Eq. 4)

with ē_ij = (v̄_i − v̄_j)/‖v̄_i − v̄_j‖ and J the +90° rotation: β is the isotropic angle between
the two face planes.  With this orientation
compression (w > 0) makes Φ convex across the edge and tension concave, so a compression dome
has a convex Airy surface: the paraboloid z = c − (x² + y²)/a under a load uniform over the plan,
form-found on a square grid with constant w, has φ = −(w a / 2) z + affine (it is self-Airy).

Φ is defined up to an affine function: the root face's plane is φ = 0.  Faces may be any
polygons (their top views are planar, so no triangulation is needed); Φ's vertex heights agree
between the faces of a vertex exactly when its top view is balanced, and their spread is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.core.equilibrium import as_vertices
from solver.core.errors import InputError, SolverError
from solver.core.surface import TriangleSurface
from solver.funicular.forces import edge_lookup, polygon_halfedges
from solver.funicular.projection import check_top_view
from solver.funicular.reciprocal import Reciprocal, accumulate, plan_orientation, reciprocal_diagram

__all__ = [
    "AirySurface",
    "airy_surface",
    "AiryResult",
    "airy_from_forces",
    "airy_from_reciprocal",
    "face_planes",
    "forces_from_airy",
    "isotropic_angles",
]


@dataclass(frozen=True, eq=False)
class AiryResult:
    """An Airy stress surface over the top view of a mesh.

    Attributes
    ----------
    heights : (n,) φ at every vertex (the mean over its faces' planes).
    planes : (m, 3) per face (g_x, g_y, c): φ = g_x x + g_y y + c, (g_x, g_y) = ∇φ|_f.
    spread : (n,) largest minus smallest value the vertex's face planes give it: zero everywhere
        when the top view is balanced.  Otherwise the tree walk pushes the disagreement to the
        dual edges off the tree; ``reciprocal.closing_error`` says which vertices are unbalanced.
    max_spread : float
    reciprocal : the plan reciprocal diagram the gradients come from.
    """

    heights: np.ndarray
    planes: np.ndarray
    spread: np.ndarray
    max_spread: float
    reciprocal: Reciprocal

    def surface(self, vertices) -> np.ndarray:
        """The Airy surface's vertices (x, y, φ) ``(n, 3)`` over the mesh's top view."""
        v = as_vertices(vertices)
        v[:, 2] = self.heights
        return v


def airy_from_reciprocal(vertices, faces, reciprocal: Reciprocal) -> AiryResult:
    """Build Φ from a plan reciprocal diagram: face gradients = diagram vertices (Sec. 3.2.1).

    Fix the root face's plane (φ = 0) and walk the diagram's spanning tree, giving each next face
    the plane with its gradient that agrees with its parent along their shared edge.
    """
    if reciprocal.mode != "plan":
        raise InputError("the Airy surface needs a plan reciprocal diagram (mode='plan')")
    v = as_vertices(vertices)
    n = v.shape[0]
    he = polygon_halfedges(faces, n)
    m = he.n_faces
    if reciprocal.n_faces != m:
        raise InputError(f"the diagram has {reciprocal.n_faces} face vertices, the mesh {m} faces")
    in_face = np.zeros(n, bool)
    in_face[he.tail] = True
    if not in_face.all():
        raise InputError(
            f"{int((~in_face).sum())} vertices belong to no face, so Φ has no height there "
            f"(first: vertex {int(np.flatnonzero(~in_face)[0])})"
        )
    if reciprocal.vertices.shape[0] != m:
        raise InputError(
            "build the diagram for the Airy surface without supports (no exterior vertices)"
        )
    grad = reciprocal.vertices[:, :2]
    parent = reciprocal.tree_parent
    tree_edge = reciprocal.tree_edge
    # the offset jump across the shared edge, evaluated at its midpoint (exact on tree edges)
    has = np.flatnonzero(parent >= 0)
    te = tree_edge[has]
    hs = reciprocal.halfedge[te]
    mid = 0.5 * (v[he.tail[hs], :2] + v[he.head[hs], :2])
    delta = np.zeros(m)
    delta[has] = np.einsum("ij,ij->i", grad[parent[has]] - grad[has], mid)
    offset = accumulate(parent, delta)
    planes = np.concatenate([grad, offset[:, None]], axis=1)
    at_corner = (
        planes[he.face, 0] * v[he.tail, 0] + planes[he.face, 1] * v[he.tail, 1] + planes[he.face, 2]
    )
    count = np.bincount(he.tail, minlength=n)
    heights = np.bincount(he.tail, weights=at_corner, minlength=n) / count
    hi = np.full(n, -np.inf)
    lo = np.full(n, np.inf)
    np.maximum.at(hi, he.tail, at_corner)
    np.minimum.at(lo, he.tail, at_corner)
    spread = hi - lo
    return AiryResult(heights, planes, spread, float(spread.max()), reciprocal)


def airy_from_forces(vertices, faces, edges, w, *, root: int = 0) -> AiryResult:
    """The Airy stress surface of a mesh with force densities (Section 3.2.1).

    Parameters
    ----------
    vertices : (n, 3) array_like
    faces : (m, k) int array or sequence of index arrays: triangles, quads or polygons,
        consistently oriented (``QuadMesh.faces`` works as is; no triangulation is needed since
        the top view of every face is planar).
    edges : (E, 2) int array_like, or None for the faces' own edges
        Face edges missing from ``edges`` carry no force.
    w : float or (E,) array_like of force densities
    root : int, keyword-only
        The face whose plane is φ = 0.

    Returns
    -------
    AiryResult
        ``max_spread`` measures how far the top view is from horizontal equilibrium.
    """
    rec = reciprocal_diagram(vertices, faces, w, edges=edges, mode="plan", root=root)
    return airy_from_reciprocal(vertices, faces, rec)


def face_planes(vertices, faces, heights) -> np.ndarray:
    """Least-squares planes φ = g_x x + g_y y + c through each face's heights ``(m, 3)``.

    Exact for triangles and for faces whose heights are coplanar.
    """
    v = as_vertices(vertices)
    n = v.shape[0]
    phi = np.asarray(heights, np.float64)
    if phi.shape != (n,) or not np.isfinite(phi).all():
        raise InputError(f"heights must be finite with shape ({n},)")
    he = polygon_halfedges(faces, n)
    m = he.n_faces
    centre = np.zeros((m, 2))
    np.add.at(centre, he.face, v[he.tail, :2])
    centre /= he.face_sizes[:, None]
    d = v[he.tail, :2] - centre[he.face]
    # each face's plan offsets over its own size (the root mean square distance from its
    # centre), so that the test of a degenerate top view does not depend on the units: in
    # millimetres the unscaled matrix (entries of size², size and 1) flagged slender but
    # sound cut triangles of a vault (measured: the courtyard vault in mm)
    size = np.zeros(m)
    np.add.at(size, he.face, np.einsum("ij,ij->i", d, d))
    size = np.sqrt(size / he.face_sizes)
    size = np.where(size > 0, size, 1.0)
    p = np.concatenate([d / size[he.face, None], np.ones((he.tail.size, 1))], axis=1)
    normal = np.zeros((m, 3, 3))
    np.add.at(normal, he.face, p[:, :, None] * p[:, None, :])
    rhs = np.zeros((m, 3))
    np.add.at(rhs, he.face, p * phi[he.tail, None])
    det = np.linalg.det(normal)
    degenerate = np.abs(det) <= 1e-14 * np.maximum(np.abs(normal).max(axis=(1, 2)), 1e-300) ** 3
    if degenerate.any():
        k = int(np.flatnonzero(degenerate)[0])
        raise InputError(f"face {k} has a degenerate top view (its vertices are collinear in plan)")
    sol = np.linalg.solve(normal, rhs[:, :, None])[:, :, 0]
    sol[:, :2] /= size[:, None]
    c = sol[:, 2] - np.einsum("ij,ij->i", sol[:, :2], centre)
    return np.concatenate([sol[:, :2], c[:, None]], axis=1)


def isotropic_angles(vertices, faces, heights, *, edges=None) -> np.ndarray:
    """The isotropic angle β across every edge of the Airy surface (Eq. 4).

    β = J(∇φ|_k − ∇φ|_l) · ē_ij with k the face left of v̄_i → v̄_j in the top view (the value does
    not depend on the edge's direction).  In equilibrium β = w_ij ‖v̄_i − v̄_j‖, the horizontal
    force in the edge.  Face gradients come from :func:`face_planes`.

    Returns
    -------
    (E,) float64 per edge of ``edges`` (or of the faces' own edges when None); 0 on boundary
    edges, which separate a face from no other.
    """
    v = as_vertices(vertices)
    n = v.shape[0]
    he = polygon_halfedges(faces, n)
    planes = face_planes(v, faces, heights)
    sigma = plan_orientation(v, he)
    inner = np.flatnonzero((he.twin >= 0) & (np.arange(he.tail.size) < he.twin))
    t, h = he.tail[inner], he.head[inner]
    d = v[h, :2] - v[t, :2]
    length = np.linalg.norm(d, axis=1)
    if (length == 0).any():
        k = int(np.flatnonzero(length == 0)[0])
        raise InputError(f"the edge {int(t[k])}-{int(h[k])} is vertical: it has no top view")
    left_normal = np.stack([-d[:, 1], d[:, 0]], axis=1) / length[:, None]
    jump = planes[he.face[inner], :2] - planes[he.face[he.twin[inner]], :2]
    beta_face_edge = np.zeros(he.edges.shape[0])
    beta_face_edge[he.edge[inner]] = sigma * np.einsum("ij,ij->i", jump, left_normal)
    if edges is None:
        return beta_face_edge
    e = np.asarray(edges, np.int64)
    if e.ndim != 2 or e.shape[1] != 2:
        raise InputError(f"edges must have shape (E, 2), got {e.shape}")
    idx = edge_lookup(he.edges, e[:, 0], e[:, 1], n)
    if (idx < 0).any():
        k = int(np.flatnonzero(idx < 0)[0])
        raise InputError(f"edge {k} ({int(e[k, 0])}-{int(e[k, 1])}) is not an edge of any face")
    return beta_face_edge[idx]


def forces_from_airy(vertices, faces, heights, *, edges=None) -> np.ndarray:
    """Force densities w_ij = β(ē_ij) / ‖v̄_i − v̄_j‖ read off the Airy surface (Eq. 4).

    Zero on boundary edges.  Used to start the forces of a P+F mesh (Section 3.2.3).
    """
    v = as_vertices(vertices)
    n = v.shape[0]
    beta = isotropic_angles(v, faces, heights, edges=edges)
    e = polygon_halfedges(faces, n).edges if edges is None else np.asarray(edges, np.int64)
    plan_length = np.linalg.norm(v[e[:, 1], :2] - v[e[:, 0], :2], axis=1)
    return beta / plan_length


# ---------------------------------------------------------------------------------- fitted to the design
@dataclass(frozen=True, eq=False)
class AirySurface:
    """The design's Airy stress surface Φ, mapped affinely close to the design (Section 3.2.1).

    ``surface`` has vertices (x, y, s φ + a x + b y + c) over the design's top view and the
    design's triangles; ``coefficients`` = (s, a, b, c) minimise Σ (z_i − s φ_i − a x_i − b y_i
    − c)²; forces read off ``surface`` by Eq. (4) are s times the design's.  ``fit_rms`` is the
    root-mean-square height difference to the design (zero for a self-Airy surface).
    """

    surface: TriangleSurface
    airy: AiryResult
    coefficients: np.ndarray
    fit_rms: float

    @property
    def scale(self) -> float:
        return float(self.coefficients[0])


def airy_surface(design: TriangleSurface, w, *, name: str = "airy") -> AirySurface:
    """Φ of the design with force densities ``w`` (per ``design.edges``), fitted to the design."""
    v = design.vertices
    check_top_view(v, design.faces, what="the design")
    ai = airy_from_forces(v, design.faces, design.edges, w)
    phi = ai.heights
    if not np.ptp(phi) > 1e-12 * max(1.0, float(np.abs(phi).max())):
        raise InputError("the Airy stress surface of the design is flat: its forces vanish")
    A = np.column_stack([phi, v[:, 0], v[:, 1], np.ones(v.shape[0])])
    coef, *_ = np.linalg.lstsq(A, v[:, 2], rcond=None)
    if abs(coef[0]) < 1e-300:
        raise SolverError("the Airy surface could not be scaled to the design")
    z = A @ coef
    pv = v.copy()
    pv[:, 2] = z
    surf = TriangleSurface(pv, design.faces, name=name)
    return AirySurface(surf, ai, coef, float(np.sqrt(np.mean((z - v[:, 2]) ** 2))))
