"""Between the design and its Airy surface: the shared top view (paper Section 3.2.3).

* :func:`check_top_view` — a structure under vertical loads needs a top view without folds;
* :func:`project_vertically` — the map Φ₁ → M₁: each point keeps its (x, y) and takes the
  design's height there, so vertical planar polylines stay planar;
* :func:`map_supports` — the design's supports carried over to the remeshed quad mesh.
"""

from __future__ import annotations

import numpy as np

from solver.core.equilibrium import support_mask
from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.surface import TriangleSurface

__all__ = [
    "check_top_view",
    "map_supports",
    "project_vertically",
]


def check_top_view(v: np.ndarray, faces: np.ndarray, *, what: str) -> None:
    """Refuse a mesh whose top view folds (its faces' plan orientations disagree)."""
    a = v[faces[:, 1], :2] - v[faces[:, 0], :2]
    b = v[faces[:, 2], :2] - v[faces[:, 0], :2]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    sgn = 1.0 if cross.sum() >= 0 else -1.0
    scale = float(np.abs(cross).max())
    bad = sgn * cross <= 1e-12 * scale
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"the top view of {what} folds over or is degenerate at {int(bad.sum())} faces "
            f"(first: face {k}); a structure under vertical loads needs a top view without overlaps"
        )


# ---------------------------------------------------------------------------------- projection
def project_vertically(points, surface: TriangleSurface) -> tuple[np.ndarray, np.ndarray]:
    """Move points vertically onto the surface (the map Φ₁ → M₁ of Section 3.2.3).

    The surface must be a graph over its top view.  Each point keeps its (x, y); its z is the
    surface's height there, interpolated barycentrically in the triangle whose top view holds
    the point (found with libigl's AABB on the flattened surface).  Points outside the top
    view take the height at the nearest point of its boundary.

    Returns
    -------
    (k, 3) projected points, (k,) bool mask of the points inside the top view.
    """
    import igl

    p = np.asarray(points, np.float64).reshape(-1, 3)
    v = surface.vertices
    f = surface.faces
    flat = np.ascontiguousarray(v.copy())
    flat[:, 2] = 0.0
    q = np.ascontiguousarray(p.copy())
    q[:, 2] = 0.0
    sq, fi, cp = igl.point_mesh_squared_distance(q, flat, np.ascontiguousarray(f))
    fi = np.asarray(fi, np.int64)
    cp = np.ascontiguousarray(cp, dtype=np.float64)
    tri = f[fi]
    bc = igl.barycentric_coordinates(
        cp,
        np.ascontiguousarray(flat[tri[:, 0]]),
        np.ascontiguousarray(flat[tri[:, 1]]),
        np.ascontiguousarray(flat[tri[:, 2]]),
    )
    out = p.copy()
    out[:, 2] = np.einsum("ij,ij->i", bc, v[tri, 2])
    tol = 1e-9 * surface.bbox_diagonal
    return out, np.sqrt(np.maximum(sq, 0.0)) <= tol


def _nearest_segments(
    points: np.ndarray, a: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Index of and distance to the nearest 2D segment [a_s, b_s] for every point (chunked)."""
    k = points.shape[0]
    idx = np.zeros(k, np.int64)
    dist = np.zeros(k)
    d = b - a
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    step = max(1, 2_000_000 // max(a.shape[0], 1))
    for lo in range(0, k, step):  # chunks bound the (points x segments) table, not a vertex loop
        p = points[lo : lo + step]
        rel = p[:, None, :] - a[None, :, :]
        t = np.clip(np.einsum("psj,sj->ps", rel, d) / dd[None, :], 0.0, 1.0)
        diff = rel - t[:, :, None] * d[None, :, :]
        d2 = np.einsum("psj,psj->ps", diff, diff)
        j = np.argmin(d2, axis=1)
        idx[lo : lo + step] = j
        dist[lo : lo + step] = np.sqrt(d2[np.arange(p.shape[0]), j])
    return idx, dist


def map_supports(
    design: TriangleSurface, supports, mesh: QuadMesh
) -> tuple[np.ndarray, np.ndarray]:
    """Carry the design's supports over to the remeshed quad mesh (in the top view).

    A boundary vertex of ``mesh`` is supported when the design boundary edge nearest to it has
    both ends supported (a supported boundary stays supported); every other design support
    (an isolated point such as a corner, or an interior support) supports the ``mesh`` vertex
    nearest to it.

    Returns
    -------
    (sorted support indices of ``mesh``, plan distances from the isolated design supports to the
    mesh vertices that replace them)
    """
    supp = support_mask(supports, design.n_vertices)
    dv = design.vertices[:, :2]
    mv = mesh.vertices[:, :2]
    seg_a, seg_b = [], []
    for loop in design.boundary_loops:
        seg_a.append(loop)
        seg_b.append(np.roll(loop, -1))
    sa = np.concatenate(seg_a)
    sb = np.concatenate(seg_b)
    seg_supported = supp[sa] & supp[sb]
    out = []
    if seg_supported.any():
        bnd = np.flatnonzero(mesh.boundary_vertex_mask)
        j, _ = _nearest_segments(mv[bnd], dv[sa], dv[sb])
        out.append(bnd[seg_supported[j]])
    on_edge = np.zeros(design.n_vertices, bool)
    on_edge[sa[seg_supported]] = True
    on_edge[sb[seg_supported]] = True
    isolated = np.flatnonzero(supp & ~on_edge)
    offsets = np.zeros(0)
    if isolated.size:
        d2 = np.sum((mv[None, :, :] - dv[isolated][:, None, :]) ** 2, axis=2)
        nearest = np.argmin(d2, axis=1)
        offsets = np.sqrt(d2[np.arange(isolated.size), nearest])
        out.append(nearest)
    result = np.unique(np.concatenate(out)) if out else np.zeros(0, np.int64)
    if result.size == 0:
        raise InputError("none of the design's supports reaches the remeshed grid")
    if result.size == mesh.n_vertices:
        raise InputError("every vertex of the remeshed grid is supported: refine the edge length")
    return result.astype(np.int64), offsets
