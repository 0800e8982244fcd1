"""Field-aligned remeshing into a quad grid whose U-lines lie in the chosen planes (Section 2.2.1).

The paper remeshes the reference surface along the conjugate field with libigl's mixed-integer
quadrangulation (MIQ), which the PyPI libigl does not ship.  A plane family gives one of the two
parameters for free, so the parametrisation is built directly:

1. The first coordinate is the plane parameter ``phi`` (:func:`solver.pq.field.plane_parameter`);
   the U-lines ``j = const`` are the **exact** sections of the triangle mesh with plane ``j``:
   their points are interpolated along the triangle edges where the plane's signed distance
   changes sign, so they lie in the plane to machine precision before any optimisation.
2. The second coordinate ``psi`` (a length) minimises
   ``sum_f A_f [w sin^2(alpha) (grad psi . t2)^2 + (grad psi . t1 - 1)^2]``: a sparse
   symmetric positive definite system on the vertices.  With ``w >> 1`` the gradient of ``psi``
   is orthogonal to ``t2``, so the iso-lines of ``psi`` -- the V-lines ``i = const`` -- follow
   the conjugate direction ``t2``; the second term sets their spacing: ``psi`` grows by one
   unit per unit of length along ``t1``, i.e. along the U-lines.  (The ideal gradient has
   length ``1 / sin(alpha)``, so ``sin(alpha) (grad psi . t2)`` is the angle between the
   iso-line and ``t2``: the first term weighs that angle, not the raw product, which would
   overrule the spacing wherever the planes come close to an asymptotic direction.)  Where
   ``t2`` turns so that no family of lines follows it, the two terms conflict and a large
   ``w`` spreads the V-lines apart; ``w`` is then lowered until they are within twice the
   step on nine tenths of the area (the optimiser makes the faces planar again).
3. Grid vertex ``(i, j)`` is where ``psi = psi_0 + i h`` on the section of plane ``j``.  A face
   ``(i, j)`` is kept when its four corners exist and each of its edges runs *through the
   surface* -- a U-edge along its piece of the plane section, a V-edge along its level of
   ``psi`` between the two planes -- so no face bridges a notch or a hole and two pieces of one
   plane section never share a face; it must also be convex and agree with the surface's
   orientation.  Bow-tie vertices and small islands are trimmed away.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from solver.core.errors import InputError, SolverError
from solver.core.linalg import SPDSolver
from solver.core.mesh import QuadMesh
from solver.core.metrics import face_planarity
from solver.core.surface import TriangleSurface
from solver.pq.field import ConjugateField, checked_phi, face_gradients, plane_arrays

__all__ = ["RemeshResult", "RemeshStats", "remesh", "solve_psi", "stretched_share"]

# slack in the closed (phi, psi) boxes of triangles, in units of a plane spacing / a grid step;
# it only makes the connectivity test of grid edges more generous, never stricter
_BOX_TOL = 1e-7
# the psi solve's alignment weight is lowered (by sqrt(10) at a time, down to ALIGNMENT_FLOOR)
# while more than STRETCHED_MAX of the area has its V-lines over twice the step apart (see
# remesh); the designer-style roofs of the tests have none such, at w = 100
STRETCHED_MAX = 0.1
ALIGNMENT_FLOOR = 1.0


@dataclass(frozen=True)
class RemeshStats:
    """Figures of a remeshing run.

    ``edge_length`` is the grid step ``h`` along the U-lines (``psi`` spacing); ``u_edges`` and
    ``v_edges`` are ``(min, mean, max)`` lengths of the U-line (``j`` constant) and V-line (``i``
    constant) edges; ``planarity_max`` / ``planarity_mean`` are ``delta_f`` (distance between
    the diagonals over their mean length); ``alignment_rms`` is the area-weighted RMS of
    ``sin`` of the angle between the iso-lines of ``psi`` and ``t2`` on the reference surface;
    ``alignment_weight`` is the ``w`` the grid was made with and ``stretched`` the share of the
    surface's area where its V-lines are more than twice the step apart (see :func:`remesh`).
    The ``dropped_*`` counts say what the trimming removed: grid vertices whose level ``psi``
    meets one section twice (ambiguous), faces with all four corners but an edge that does not
    run through the surface (disconnected), faces that are flipped, non-convex or degenerate
    (flipped), faces removed to undo bow-tie vertices, and faces outside the largest
    edge-connected piece (islands).
    """

    edge_length: float
    psi_offset: float
    exact_sections: bool
    n_vertices: int
    n_faces: int
    n_u_lines: int
    n_v_lines: int
    u_edges: tuple[float, float, float]
    v_edges: tuple[float, float, float]
    planarity_max: float
    planarity_mean: float
    alignment_rms: float
    alignment_weight: float
    stretched: float
    dropped_ambiguous_vertices: int
    dropped_disconnected_faces: int
    dropped_flipped_faces: int
    dropped_bowtie_faces: int
    dropped_island_faces: int
    seconds: float


@dataclass(frozen=True, eq=False)
class RemeshResult:
    """The quad grid of :func:`remesh`.

    Attributes
    ----------
    mesh : QuadMesh
        Grid combinatorics (``mesh.grid_ij``): U-lines ``j = const`` lie in plane
        ``plane_index[j]``, V-lines ``i = const`` follow ``t2``.  Faces are oriented like the
        reference surface.
    plane_index : (nj,) ndarray of int64
        The plane of the family that holds grid line ``j``.
    psi : (n,) ndarray
        The second coordinate on the reference surface's vertices (a length along ``t1``).
    points : (ni, nj, 3) ndarray
        All grid points found (NaN where none), before trimming.
    mask : (ni, nj) ndarray of bool
        The grid points that the mesh uses (same grid indices as ``mesh.grid_ij``).
    stats : RemeshStats
    """

    mesh: QuadMesh
    plane_index: np.ndarray
    psi: np.ndarray
    points: np.ndarray
    mask: np.ndarray
    stats: RemeshStats


# ---------------------------------------------------------------------------- the psi solve
def solve_psi(
    surface: TriangleSurface,
    field: ConjugateField,
    *,
    alignment_weight: float = 100.0,
    grads: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """The second coordinate ``psi``: iso-lines along ``t2``, unit growth along ``t1``.

    Minimises ``E = sum_f A_f [w sin^2(alpha_f) (grad psi . t2)^2 + (grad psi . t1 - 1)^2]``
    over the piecewise-linear ``psi`` (Section 2.2.1; NOTES "A field-aligned grid without
    MIQ"; the factor ``sin^2(alpha)`` makes the first term the squared angle between the
    iso-lines and ``t2``, see the module notes).  The normal equations
    ``(D2^T A W D2 + D1^T A D1 + eps M) psi = D1^T A 1`` are sparse SPD; the
    tiny mass term ``eps M`` only pins the free constant of each connected component, which is
    then set so that the area-weighted mean of ``psi`` is zero there.  ``grads`` are the
    surface's :func:`~solver.pq.field.face_gradients`, when the caller has them.

    Returns
    -------
    psi : (n,) ndarray
    alignment_rms : float
        Area-weighted RMS of ``(grad psi . t2) / |grad psi|``.
    """
    if not alignment_weight > 0:
        raise InputError(f"alignment_weight must be positive, got {alignment_weight}")
    m = surface.n_faces
    n = surface.n_vertices
    if len(field) != m:
        raise InputError(f"the field has {len(field)} faces but the surface {m}")
    if grads is None:
        grads = face_gradients(surface)  # (m, 3, 3)
    g1 = np.einsum("fcd,fd->fc", grads, field.t1)
    g2 = np.einsum("fcd,fd->fc", grads, field.t2)
    area = surface.face_areas
    rows = np.repeat(np.arange(m), 3)
    cols = surface.faces.reshape(-1)
    d1 = sp.csr_matrix((g1.reshape(-1), (rows, cols)), shape=(m, n))
    d2 = sp.csr_matrix((g2.reshape(-1), (rows, cols)), shape=(m, n))
    align = sp.diags(area * alignment_weight * np.sin(field.alpha) ** 2)
    k = (d1.T @ sp.diags(area) @ d1 + d2.T @ align @ d2).tocsr()
    mass = np.bincount(cols, weights=np.repeat(area / 3.0, 3), minlength=n)
    eps = 1e-10 * float(k.diagonal().mean()) / float(mass.mean())
    upper = sp.triu(k + sp.diags(eps * mass)).tocsr()
    upper.sort_indices()
    rhs = d1.T @ area
    # a sparse Cholesky-type solve (PARDISO where installed): SuperLU's LU took minutes on
    # the long thin triangles of a simplified scan, where this takes seconds
    solver = SPDSolver(upper)
    try:
        psi = solver.solve(upper.data, rhs)
    except RuntimeError as exc:  # pragma: no cover - singular factor
        raise SolverError(f"the psi system could not be solved: {exc}") from exc
    finally:
        solver.close()
    if not np.isfinite(psi).all():
        raise SolverError("the psi system gave non-finite values")
    comp = np.zeros(n, np.int64)
    comp[surface.faces.reshape(-1)] = np.repeat(surface.face_components, 3)
    weight = np.bincount(comp, weights=mass)
    psi = psi - (np.bincount(comp, weights=mass * psi) / weight)[comp]
    gp = np.einsum("fc,fcd->fd", psi[surface.faces], grads)
    gl = np.linalg.norm(gp, axis=1)
    sin = np.abs((gp * field.t2).sum(1)) / np.maximum(gl, 1e-300)
    rms = float(np.sqrt((area * sin * sin).sum() / area.sum()))
    return psi, rms


def stretched_share(
    surface: TriangleSurface,
    field: ConjugateField,
    psi: np.ndarray,
    *,
    grads: np.ndarray | None = None,
) -> float:
    """The share of the surface's area where ``psi`` grows along ``t1`` by less than half a
    unit per unit of length: its V-lines are more than twice the step apart there
    (``grads`` as for :func:`solve_psi`)."""
    if grads is None:
        grads = face_gradients(surface)
    growth = np.einsum("fc,fcd,fd->f", psi[surface.faces], grads, field.t1)
    area = surface.face_areas
    return float(area[growth < 0.5].sum() / area.sum())


# ---------------------------------------------------------------------------- helpers
def _plane_family(planes) -> tuple[np.ndarray, np.ndarray]:
    if hasattr(planes, "normals") and hasattr(planes, "offsets"):
        return np.asarray(planes.normals, np.float64), np.asarray(planes.offsets, np.float64)
    try:
        normals, offsets = planes
    except (TypeError, ValueError) as exc:
        raise InputError("planes must be a PlaneFamily or a (normals, offsets) pair") from exc
    return np.asarray(normals, np.float64), np.asarray(offsets, np.float64)


def _plane_values(points, normals, offsets) -> np.ndarray:
    """``n . x - o`` elementwise; one formula everywhere, so that the sign seen by a triangle and
    the crossing parameter computed on its edge agree to the last bit."""
    return (
        points[..., 0] * normals[..., 0]
        + points[..., 1] * normals[..., 1]
        + points[..., 2] * normals[..., 2]
    ) - offsets


def _ranges(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Expand integer ranges ``lo[r]..hi[r]`` (inclusive): (owner row, value) per entry."""
    count = np.maximum(hi - lo + 1, 0)
    owner = np.repeat(np.arange(lo.size), count)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    value = lo[owner] + (np.arange(owner.size) - start[owner])
    return owner, value


def _box_ranges(
    lo: np.ndarray, hi: np.ndarray, n: int, interval: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Lattice boxes ``0 .. n-1`` met by the closed ranges ``[lo, hi]`` (inclusive bounds).

    Box ``k`` is the interval ``[k, k + 1]`` or, with ``interval=False``, the point ``k``.
    """
    first = np.ceil(lo - _BOX_TOL) - (1 if interval else 0)
    last = np.floor(hi + _BOX_TOL)
    return np.maximum(first, 0).astype(np.int64), np.minimum(last, n - 1).astype(np.int64)


def _box_pairs(lo, hi, shape, intervals) -> tuple[np.ndarray, np.ndarray]:
    """(owner, box id) for every box of a 2D lattice met by the closed boxes ``[lo, hi]``.

    ``lo, hi`` are ``(k, 2)`` in lattice coordinates ``(q, phi)``; ``shape`` the lattice size;
    ``intervals`` says per axis whether its boxes are intervals or points.  Box id is
    ``a * shape[1] + b``.
    """
    a0, a1 = _box_ranges(lo[:, 0], hi[:, 0], shape[0], intervals[0])
    b0, b1 = _box_ranges(lo[:, 1], hi[:, 1], shape[1], intervals[1])
    na = np.maximum(a1 - a0 + 1, 0)
    nb = np.maximum(b1 - b0 + 1, 0)
    owner, flat = _ranges(np.zeros(na.size, np.int64), na * nb - 1)
    width = np.maximum(nb[owner], 1)
    return owner, (a0[owner] + flat // width) * shape[1] + (b0[owner] + flat % width)


def _box_components(tri_lo, tri_hi, edge_lo, edge_hi, edge_faces, shape, intervals):
    """Connected pieces of the surface inside each lattice box, triangle by triangle.

    A triangle belongs to every box its closed ``(q, phi)`` bounding box meets; two triangles
    of a box are joined when they share an edge whose bounding box meets the box.  The
    bounding boxes over-estimate the pieces by at most a triangle, so two points joined through
    the surface inside a box are always reported joined.

    Returns
    -------
    keys : (k,) ndarray
        Sorted ``triangle * n_boxes + box`` of the memberships.
    labels : (k,) ndarray
        Component label of each membership.
    """
    n_boxes = shape[0] * shape[1]
    owner, box = _box_pairs(tri_lo, tri_hi, shape, intervals)
    keys = np.unique(owner * n_boxes + box)
    e_own, e_box = _box_pairs(edge_lo, edge_hi, shape, intervals)
    k1 = np.searchsorted(keys, edge_faces[e_own, 0] * n_boxes + e_box)
    k2 = np.searchsorted(keys, edge_faces[e_own, 1] * n_boxes + e_box)
    graph = sp.coo_matrix((np.ones(k1.size), (k1, k2)), shape=(keys.size, keys.size))
    _, labels = connected_components(graph, directed=False)
    return keys, labels


def _joined(keys, labels, n_boxes, box, tri_a, tri_b) -> np.ndarray:
    """Whether triangles ``tri_a`` and ``tri_b`` lie in one piece of their ``box``."""
    if keys.size == 0:
        return np.zeros(np.shape(box), bool)
    found = []
    label = []
    for tri in (tri_a, tri_b):  # the two ends
        key = tri * n_boxes + box
        pos = np.minimum(np.searchsorted(keys, key), keys.size - 1)
        found.append(keys[pos] == key)
        label.append(labels[pos])
    return found[0] & found[1] & (label[0] == label[1])


def _bowtie_faces(face_mask: np.ndarray) -> np.ndarray:
    """Faces to drop so that no grid vertex is shared by two faces that share no edge."""
    f = np.pad(face_mask, 1)
    # around grid vertex (a, b) (padded coordinates): SW f[a-1, b-1], SE f[a, b-1],
    # NE f[a, b], NW f[a-1, b]
    sw = f[:-1, :-1]
    se = f[1:, :-1]
    ne = f[1:, 1:]
    nw = f[:-1, 1:]
    nb = np.zeros_like(f, dtype=np.int64)
    nb[1:, :] += f[:-1, :]
    nb[:-1, :] += f[1:, :]
    nb[:, 1:] += f[:, :-1]
    nb[:, :-1] += f[:, 1:]
    drop = np.zeros_like(f)
    diag = sw & ne & ~se & ~nw
    anti = se & nw & ~sw & ~ne
    a, b = np.nonzero(diag)
    # drop the face with fewer edge neighbours (the first on a tie)
    first = nb[a, b] <= nb[a + 1, b + 1]
    drop[a[first], b[first]] = True
    drop[a[~first] + 1, b[~first] + 1] = True
    a, b = np.nonzero(anti)
    first = nb[a + 1, b] <= nb[a, b + 1]
    drop[a[first] + 1, b[first]] = True
    drop[a[~first], b[~first] + 1] = True
    return drop[1:-1, 1:-1] & face_mask


def _largest_component(face_mask: np.ndarray) -> np.ndarray:
    ni, nj = face_mask.shape
    ids = -np.ones((ni, nj), np.int64)
    ids[face_mask] = np.arange(int(face_mask.sum()))
    pairs = []
    both = face_mask[1:, :] & face_mask[:-1, :]
    pairs.append(np.stack([ids[:-1, :][both], ids[1:, :][both]], 1))
    both = face_mask[:, 1:] & face_mask[:, :-1]
    pairs.append(np.stack([ids[:, :-1][both], ids[:, 1:][both]], 1))
    pr = np.concatenate(pairs)
    nf = int(face_mask.sum())
    graph = sp.coo_matrix((np.ones(pr.shape[0]), (pr[:, 0], pr[:, 1])), shape=(nf, nf))
    _, label = connected_components(graph, directed=False)
    keep_label = np.argmax(np.bincount(label))
    out = np.zeros_like(face_mask)
    out[face_mask] = label == keep_label
    return out


def _length_stats(lengths: np.ndarray) -> tuple[float, float, float]:
    if lengths.size == 0:
        return (float("nan"),) * 3
    return float(lengths.min()), float(lengths.mean()), float(lengths.max())


# ---------------------------------------------------------------------------- remeshing
def remesh(
    surface: TriangleSurface,
    field: ConjugateField,
    phi,
    *,
    planes=None,
    edge_length: float | None = None,
    counts: int | None = None,
    alignment_weight: float = 100.0,
) -> RemeshResult:
    """Remesh the surface into a quad grid aligned with the conjugate field (Section 2.2.1).

    Parameters
    ----------
    surface : TriangleSurface
        The reference surface.
    field : ConjugateField
        ``t1`` along the plane sections, ``t2`` conjugate (:func:`solver.pq.field.conjugate_field`).
    phi : (n,) array_like
        The plane parameter of the vertices (:func:`solver.pq.field.plane_parameter`).
    planes : PlaneFamily or (normals (N, 3), offsets (N,)), keyword-only, optional
        The plane family behind ``phi`` (plane ``k`` is ``n_k . x = o_k``).  With it the U-lines
        are exact plane sections; without it they are the iso-lines ``phi = j`` of the
        piecewise-linear ``phi`` (planar only for equally spaced parallel planes), for
        ``j = 0 .. floor(max phi)``.
    edge_length : float, keyword-only, optional
        Target edge length ``h`` along the U-lines (the spacing of the V-lines, which follow
        ``t2``).  The spacing of the U-lines is that of the planes.
    counts : int, keyword-only, optional
        Instead of ``edge_length``: the number of V-lines across the range of ``psi``.  Without
        either, ``h`` is the median plane spacing ``1 / |grad phi|``.
    alignment_weight : float, keyword-only
        ``w`` in the ``psi`` energy (see :func:`solve_psi`) to start from: it is lowered while
        the V-lines are more than twice the step apart on over a tenth of the area
        (:func:`stretched_share`); the stats say which was used.

    Returns
    -------
    RemeshResult

    Raises
    ------
    InputError
        For inconsistent input (sizes, both ``edge_length`` and ``counts``, non-positive
        spacing), or when the grid has no complete face.
    """
    t0 = time.perf_counter()
    v = surface.vertices
    f = surface.faces
    p = checked_phi(surface, phi)
    if edge_length is not None and counts is not None:
        raise InputError("give edge_length or counts, not both")
    if planes is not None:
        normals, offsets = plane_arrays(*_plane_family(planes))
        n_planes = normals.shape[0]
    else:
        n_planes = int(np.floor(p.max())) + 1
    if n_planes < 2:
        raise InputError("the surface meets fewer than two planes of the family: no grid")

    # where t2 is not the direction of any family of lines (its field turns), following it
    # exactly and spacing the lines by the step conflict, and a large w spreads the V-lines
    # apart: by up to 10 times on the courtyard vault handed over without its forces (vertical
    # planes, its plan load), whose grid then missed 10 % of the plan.  The weight is lowered
    # until at most STRETCHED_MAX of the area has its lines more than twice the step apart.
    weight = float(alignment_weight)
    grads = face_gradients(surface)
    while True:
        psi, alignment_rms = solve_psi(surface, field, alignment_weight=weight, grads=grads)
        stretched = stretched_share(surface, field, psi, grads=grads)
        if stretched <= STRETCHED_MAX or weight <= ALIGNMENT_FLOOR * (1 + 1e-9):
            break
        weight = max(weight / np.sqrt(10.0), ALIGNMENT_FLOOR)

    # ---- sections: (triangle, plane) pairs with a sign change of the plane's signed distance
    fp = p[f]
    owner, jj = _ranges(
        np.maximum(np.floor(fp.min(1)), 0).astype(np.int64),
        np.minimum(np.ceil(fp.max(1)), n_planes - 1).astype(np.int64),
    )
    if planes is not None:
        val = _plane_values(v[f[owner]], normals[jj][:, None, :], offsets[jj][:, None])
    else:
        val = fp[owner] - jj[:, None]
    pos = val >= 0  # a point on the plane counts as positive: a consistent tie-break
    crossing = pos != np.roll(pos, -1, axis=1)  # local edge c runs from corner c to c + 1
    hit = crossing.any(1)
    owner, jj, crossing = owner[hit], jj[hit], crossing[hit]
    if owner.size == 0:
        raise InputError("no plane of the family meets the surface")
    local = np.sort(np.argsort(~crossing, axis=1, kind="stable")[:, :2], axis=1)  # the two edges
    seg_tri = owner
    seg_edges = surface.face_edges[seg_tri[:, None], local]  # (s, 2) global edges
    # nodes: unique (edge, plane); positions from the canonical edge orientation
    node_key, node_of = np.unique(seg_edges * n_planes + jj[:, None], return_inverse=True)
    node_of = node_of.reshape(-1, 2)
    node_edge = node_key // n_planes
    node_plane = node_key % n_planes
    ea = surface.edges[node_edge, 0]
    eb = surface.edges[node_edge, 1]
    if planes is not None:
        sa = _plane_values(v[ea], normals[node_plane], offsets[node_plane])
        sb = _plane_values(v[eb], normals[node_plane], offsets[node_plane])
    else:
        sa = p[ea] - node_plane
        sb = p[eb] - node_plane
    t = sa / (sa - sb)
    node_xyz = v[ea] + t[:, None] * (v[eb] - v[ea])
    node_psi = psi[ea] + t * (psi[eb] - psi[ea])

    # ---- spacing and levels
    if counts is not None:
        if int(counts) < 2:
            raise InputError(f"counts must be at least 2, got {counts}")
        h = (node_psi.max() - node_psi.min()) / int(counts)
        psi0 = node_psi.min() + 0.5 * h
    else:
        if edge_length is None:
            gl = np.linalg.norm(field.phi_gradient, axis=1)
            inside = (fp.max(1) >= 0) & (fp.min(1) <= n_planes - 1) & (gl > 0)
            h = float(np.median(1.0 / gl[inside])) if inside.any() else float("nan")
        else:
            h = float(edge_length)
        if not (np.isfinite(h) and h > 0):
            raise InputError(f"the edge length must be positive and finite, got {h}")
        span = node_psi.max() - node_psi.min()
        psi0 = node_psi.min() + 0.5 * (span - h * np.floor(span / h))
    if not h > 0:
        raise InputError("the surface has no extent along t1: no grid")
    node_q = (node_psi - psi0) / h  # grid coordinate i along the sections
    vertex_q = (psi - psi0) / h

    # ---- grid vertices: crossings of integer q along each section segment
    q1 = node_q[node_of[:, 0]]
    q2 = node_q[node_of[:, 1]]
    lo = np.ceil(np.minimum(q1, q2)).astype(np.int64)
    hi = np.ceil(np.maximum(q1, q2)).astype(np.int64) - 1  # half-open [min, max)
    seg, gi = _ranges(lo, hi)
    a_node = node_of[seg, 0]
    b_node = node_of[seg, 1]
    s_t = (gi - node_q[a_node]) / (node_q[b_node] - node_q[a_node])
    g_xyz = node_xyz[a_node] + s_t[:, None] * (node_xyz[b_node] - node_xyz[a_node])
    g_j = jj[seg]
    g_tri = seg_tri[seg]
    if gi.size == 0:
        raise InputError("the grid step is larger than the surface: no grid vertex")
    i_min = int(gi.min())
    ni = int(gi.max()) - i_min + 1
    nj = n_planes
    flat = (gi - i_min) * nj + g_j
    uniq, inv, cnt = np.unique(flat, return_inverse=True, return_counts=True)
    # a level met twice on one section (a fold of psi, or two pieces of the section claiming
    # the same index) is ambiguous: no vertex there
    single = cnt[inv] == 1
    ambiguous = int(uniq[cnt > 1].size)
    points = np.full((ni * nj, 3), np.nan)
    host = -np.ones(ni * nj, np.int64)
    points[flat[single]] = g_xyz[single]
    host[flat[single]] = g_tri[single]
    points = points.reshape(ni, nj, 3)
    host = host.reshape(ni, nj)
    exists = host >= 0

    # ---- faces: each grid edge must run through the surface -- a U-edge along its section
    # between two levels of psi, a V-edge along its level of psi between two planes
    fq = vertex_q[f] - i_min
    tri_lo = np.stack([fq.min(1), fp.min(1)], 1)
    tri_hi = np.stack([fq.max(1), fp.max(1)], 1)
    inner = surface.edge_faces[:, 1] >= 0
    e = surface.edges[inner]
    ef = surface.edge_faces[inner]
    qe = vertex_q[e] - i_min
    pe = p[e]
    edge_lo = np.stack([qe.min(1), pe.min(1)], 1)
    edge_hi = np.stack([qe.max(1), pe.max(1)], 1)
    host0 = np.maximum(host, 0)
    # U-edges (i, j)-(i+1, j): boxes q in [i, i+1], phi = j
    shape_u = (ni - 1, nj)
    keys, labels = _box_components(tri_lo, tri_hi, edge_lo, edge_hi, ef, shape_u, (True, False))
    ui_, uj_ = np.meshgrid(np.arange(ni - 1), np.arange(nj), indexing="ij")
    u_ok = (
        exists[:-1, :]
        & exists[1:, :]
        & _joined(
            keys, labels, shape_u[0] * shape_u[1], ui_ * nj + uj_, host0[:-1, :], host0[1:, :]
        )
    )
    # V-edges (i, j)-(i, j+1): boxes q = i, phi in [j, j+1]
    shape_v = (ni, nj - 1)
    keys, labels = _box_components(tri_lo, tri_hi, edge_lo, edge_hi, ef, shape_v, (False, True))
    vi_, vj_ = np.meshgrid(np.arange(ni), np.arange(nj - 1), indexing="ij")
    v_ok = (
        exists[:, :-1]
        & exists[:, 1:]
        & _joined(
            keys, labels, shape_v[0] * shape_v[1], vi_ * (nj - 1) + vj_, host0[:, :-1], host0[:, 1:]
        )
    )
    ci, cj = np.meshgrid(np.arange(ni - 1), np.arange(nj - 1), indexing="ij")
    corners = [(ci, cj), (ci + 1, cj), (ci + 1, cj + 1), (ci, cj + 1)]
    complete = exists[:-1, :-1] & exists[1:, :-1] & exists[1:, 1:] & exists[:-1, 1:]
    face_mask = complete & u_ok[:, :-1] & u_ok[:, 1:] & v_ok[:-1, :] & v_ok[1:, :]
    dropped_disconnected = int(complete.sum() - face_mask.sum())

    # ---- orientation and shape: convex, agreeing with the surface normal
    corner_xyz = [points[a, b] for a, b in corners]
    ref_normal = sum(
        surface.face_normals[np.where(exists[a, b], host[a, b], 0)] for a, b in corners
    )
    ok = np.ones_like(face_mask)
    diag = np.cross(corner_xyz[2] - corner_xyz[0], corner_xyz[3] - corner_xyz[1])
    with np.errstate(invalid="ignore"):
        for k in range(4):  # the four corners of every quad at once
            e_in = corner_xyz[k] - corner_xyz[k - 1]
            e_out = corner_xyz[(k + 1) % 4] - corner_xyz[k]
            turn = (np.cross(e_in, e_out) * ref_normal).sum(-1)
            scale = np.linalg.norm(e_in, axis=-1) * np.linalg.norm(e_out, axis=-1)
            ok &= turn > 1e-6 * scale
        ok &= np.linalg.norm(diag, axis=-1) > 1e-10 * h * h
    ok = np.where(face_mask, ok, False)
    dropped_flipped = int(face_mask.sum() - ok.sum())
    face_mask = ok

    # ---- trimming: no bow-tie vertices, one connected piece
    dropped_bowtie = 0
    while True:
        drop = _bowtie_faces(face_mask)
        if not drop.any():
            break
        dropped_bowtie += int(drop.sum())
        face_mask &= ~drop
    if not face_mask.any():
        raise InputError(
            "the grid has no complete face: the edge length is too large, or the field folds"
        )
    before = int(face_mask.sum())
    face_mask = _largest_component(face_mask)
    dropped_islands = before - int(face_mask.sum())

    # ---- compact grid and mesh
    used = np.zeros((ni, nj), bool)
    used[:-1, :-1] |= face_mask
    used[1:, :-1] |= face_mask
    used[1:, 1:] |= face_mask
    used[:-1, 1:] |= face_mask
    ui = np.flatnonzero(used.any(1))
    uj = np.flatnonzero(used.any(0))
    sl = (slice(ui[0], ui[-1] + 1), slice(uj[0], uj[-1] + 1))
    used_c = used[sl]
    fm_c = face_mask[ui[0] : ui[-1], uj[0] : uj[-1]]
    pts_c = points[sl]
    would = used_c[:-1, :-1] & used_c[1:, :-1] & used_c[1:, 1:] & used_c[:-1, 1:]
    if np.array_equal(would, fm_c):
        mesh = QuadMesh.from_grid(np.where(used_c[..., None], pts_c, 0.0), used_c)
    else:
        # a face whose corners all exist was refused (it bridges a gap): same construction and
        # ordering as QuadMesh.from_grid, but with the faces chosen here
        index = -np.ones(used_c.shape, np.int64)
        index[used_c] = np.arange(int(used_c.sum()))
        a, b = np.nonzero(fm_c)
        faces = np.stack([index[a, b], index[a + 1, b], index[a + 1, b + 1], index[a, b + 1]], 1)
        gi_c, gj_c = np.nonzero(used_c)
        mesh = QuadMesh(pts_c[used_c], faces, grid_ij=np.stack([gi_c, gj_c], 1))

    # ---- statistics
    delta = face_planarity(mesh.vertices, mesh.faces)
    grid = mesh.grid_ij
    assert grid is not None  # the remesh made it from its grid
    d = grid[mesh.edges[:, 1]] - grid[mesh.edges[:, 0]]
    lengths = mesh.edge_lengths()
    u_len = lengths[d[:, 1] == 0]
    v_len = lengths[d[:, 0] == 0]
    stats = RemeshStats(
        edge_length=float(h),
        psi_offset=float(psi0 + i_min * h + ui[0] * h),
        exact_sections=planes is not None,
        n_vertices=mesh.n_vertices,
        n_faces=mesh.n_faces,
        n_u_lines=int(uj.size),
        n_v_lines=int(ui.size),
        u_edges=_length_stats(u_len),
        v_edges=_length_stats(v_len),
        planarity_max=float(delta.max()),
        planarity_mean=float(delta.mean()),
        alignment_rms=alignment_rms,
        alignment_weight=weight,
        stretched=stretched,
        dropped_ambiguous_vertices=ambiguous,
        dropped_disconnected_faces=dropped_disconnected,
        dropped_flipped_faces=dropped_flipped,
        dropped_bowtie_faces=dropped_bowtie,
        dropped_island_faces=dropped_islands,
        seconds=time.perf_counter() - t0,
    )
    return RemeshResult(
        mesh=mesh,
        plane_index=np.arange(uj[0], uj[-1] + 1, dtype=np.int64),
        psi=psi,
        points=pts_c.copy(),
        mask=used_c.copy(),
        stats=stats,
    )
