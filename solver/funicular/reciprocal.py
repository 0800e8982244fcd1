"""The reciprocal force diagram of a mesh in equilibrium (paper Sections 3.1 and 3.2.1).

Convention (used everywhere in planarlines): at every free vertex i,

    Σ_j w_ij (v_i − v_j) = (0, 0, p_i),                                           (Eq. 3)

with p_i > 0 a downward load and w_ij > 0 compression, w_ij < 0 tension.  The horizontal part
says that the top view M̄ is in equilibrium without loads with the forces
f̄_ij = w_ij (v̄_i − v̄_j), so the forces around each vertex close up into a polygon.  These
polygons make the reciprocal diagram M̄*: one vertex per face of M̄ and one edge per interior
edge, whose vector is the force rotated by −90° (R(x, y) = (y, −x)):

    v̄*_L − v̄*_R = w_ab R(v̄_a − v̄_b)       for an edge a → b with faces L (left) and R (right)

in the top view.  The diagram is built by walking a spanning tree of the dual graph; the
equations of the other dual edges then hold exactly when the top view is balanced, and the
closing error around each vertex is the rotated horizontal equilibrium residual.  With
``mode="space"`` the forces are not rotated and keep their z component (the reciprocal M* of a
net in equilibrium *without* loads, Eq. 2, Fig. 9(b)); for a PQ mesh M* is an A-net (planar
vertex stars, Section 3.1), checked by :func:`anet_deviation`.

With ``supports`` the boundary edges get dual edges too: each run of boundary edges between
two supported vertices bounds one exterior region, which becomes one more diagram vertex (so
the forces around an unsupported boundary vertex close up as well, as in Fig. 9(b)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph

from solver.core.equilibrium import as_vertices, per_edge, support_mask
from solver.core.errors import InputError
from solver.funicular.forces import (
    Halfedges,
    StarPlanarity,
    edge_lookup,
    polygon_halfedges,
    star_planarity,
)

__all__ = ["Reciprocal", "anet_deviation", "reciprocal_diagram"]


@dataclass(frozen=True, eq=False)
class Reciprocal:
    """A reciprocal force diagram.

    Attributes
    ----------
    vertices : (N, 3) diagram vertices: the first ``n_faces`` belong to the faces of the mesh
        (in order), the rest to exterior regions (only with supports); z = 0 in plan mode.
    edges : (K, 2) dual edges ``(L, R)`` between diagram vertices.
    halfedge : (K,) the mesh halfedge (see :func:`solver.funicular.forces.polygon_halfedges`) each dual
        edge comes from; its face is the dual edge's L end.
    primal_edge : (K,) the edge (index into the ``edges`` passed in, or into the faces' own
        edges when none were passed) each dual edge crosses; −1 for a face edge missing from
        the given edges (it carries no force).
    intended : (K, 3) the dual edge vectors the forces ask for, v*_L − v*_R.
    mismatch : (K, 3) actual minus intended dual edge vector (zero on spanning-tree edges).
    closing_error : (n, 3) per mesh vertex, the sum of the forces around it as drawn in the
        diagram: the rotated horizontal equilibrium residual R(Σ_j w_ij (v̄_i − v̄_j)) in plan
        mode, the resultant Σ_j w_ij (v_i − v_j) in space mode; zero where ``closed`` is False.
    closed : (n,) bool, vertices whose dual cycle closes (interior vertices, and unsupported
        boundary vertices when supports were given; never supports).
    max_closing_error : float, the largest ‖closing_error‖.
    tree_parent, tree_edge : (N,) spanning tree of the dual graph: parent diagram vertex and the
        dual edge to it (−1 at the roots).
    n_faces : int
    orientation : +1 when the faces run counter-clockwise in the top view, −1 otherwise.
    mode : "plan" or "space"
    """

    vertices: np.ndarray
    edges: np.ndarray
    halfedge: np.ndarray
    primal_edge: np.ndarray
    intended: np.ndarray
    mismatch: np.ndarray
    closing_error: np.ndarray
    closed: np.ndarray
    max_closing_error: float
    tree_parent: np.ndarray
    tree_edge: np.ndarray
    n_faces: int
    orientation: int
    mode: str


def _face_forces(v, he: Halfedges, w, edges, n):
    """Force density per face edge (``he.edges``) and the map to the given edges."""
    if edges is None:
        wf = per_edge(w, he.edges.shape[0], "force densities")
        return wf, np.arange(he.edges.shape[0])
    e = np.asarray(edges, np.int64)
    if e.ndim != 2 or e.shape[1] != 2 or e.shape[0] == 0:
        raise InputError(f"edges must have shape (E, 2), got {e.shape}")
    if e.min() < 0 or e.max() >= n:
        raise InputError(f"edge indices must lie in [0, {n - 1}]")
    wu = per_edge(w, e.shape[0], "force densities")
    absent = edge_lookup(he.edges, e[:, 0], e[:, 1], n) < 0
    if absent.any():
        k = int(np.flatnonzero(absent)[0])
        raise InputError(
            f"{int(absent.sum())} edges are not edges of any face, so they have no dual "
            f"(first: edge {k}, {int(e[k, 0])}-{int(e[k, 1])})"
        )
    idx = edge_lookup(e, he.edges[:, 0], he.edges[:, 1], n)
    wf = np.where(idx >= 0, wu[np.maximum(idx, 0)], 0.0)
    return wf, idx


def plan_orientation(v: np.ndarray, he: Halfedges) -> int:
    """+1 when the faces' top views are counter-clockwise on the whole, −1 otherwise."""
    cross = v[he.tail, 0] * v[he.head, 1] - v[he.head, 0] * v[he.tail, 1]
    return 1 if float(cross.sum()) >= 0.0 else -1


def _boundary_runs(he: Halfedges, supp: np.ndarray, n: int) -> np.ndarray:
    """Run label of every boundary halfedge (−1 elsewhere); runs break at supported vertices."""
    bnd = np.flatnonzero(he.twin < 0)
    label = -np.ones(he.tail.size, np.int64)
    if bnd.size == 0:
        return label
    out_of = -np.ones(n, np.int64)
    out_of[he.tail[bnd]] = bnd
    nxt = out_of[he.head[bnd]]
    join = (nxt >= 0) & ~supp[he.head[bnd]]
    pos = -np.ones(he.tail.size, np.int64)
    pos[bnd] = np.arange(bnd.size)
    g = sp.coo_matrix(
        (np.ones(int(join.sum())), (np.arange(bnd.size)[join], pos[nxt[join]])),
        shape=(bnd.size, bnd.size),
    )
    _, lab = csgraph.connected_components(g, directed=False)
    label[bnd] = lab
    return label


def spanning_tree(n_nodes: int, dual_edges: np.ndarray, root: int = 0):
    """A breadth-first spanning forest of a graph: ``(parent, tree_edge)`` per node (−1 at roots).

    Every connected component is rooted at its lowest node, ``root``'s component at ``root``.
    """
    parent = -np.ones(n_nodes, np.int64)
    tree_edge = -np.ones(n_nodes, np.int64)
    if n_nodes == 0:
        return parent, tree_edge
    a, b = dual_edges[:, 0], dual_edges[:, 1]
    # one representative dual edge per node pair (parallel dual edges are checked, not walked)
    key = np.minimum(a, b) * n_nodes + np.maximum(a, b)
    _, first = np.unique(key, return_index=True)
    ga, gb = a[first], b[first]
    data = (first + 1).astype(np.float64)
    g = sp.coo_matrix(
        (np.concatenate([data, data]), (np.concatenate([ga, gb]), np.concatenate([gb, ga]))),
        shape=(n_nodes, n_nodes),
    ).tocsr()
    ncomp, label = csgraph.connected_components(g, directed=False)
    roots = np.full(ncomp, n_nodes, np.int64)
    np.minimum.at(roots, label, np.arange(n_nodes))
    roots[label[root]] = root
    # a virtual node joined to every component's root turns the forest into one BFS tree
    virt = n_nodes
    gv = sp.coo_matrix(
        (
            np.concatenate([np.ones(ncomp), np.ones(ncomp)]),
            (
                np.concatenate([np.full(ncomp, virt), roots]),
                np.concatenate([roots, np.full(ncomp, virt)]),
            ),
        ),
        shape=(n_nodes + 1, n_nodes + 1),
    ).tocsr()
    big = sp.block_diag([g, sp.csr_matrix((1, 1))], format="csr") + gv
    _, pred = csgraph.breadth_first_order(big, virt, directed=False, return_predecessors=True)
    pred = pred[:n_nodes].astype(np.int64)
    pred[pred == virt] = -1
    parent[:] = pred
    has = parent >= 0
    nodes = np.flatnonzero(has)
    tree_edge[nodes] = np.asarray(g[nodes, parent[nodes]]).ravel().astype(np.int64) - 1
    return parent, tree_edge


def accumulate(parent: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Sum ``delta`` along tree paths: x[v] = x[parent[v]] + delta[v], and x = 0 at the roots.

    Pointer jumping keeps x[v] = acc[v] + x[anc[v]] while ``anc`` doubles its reach, so it takes
    ⌈log2 depth⌉ vectorised rounds.
    """
    node = np.arange(parent.size)
    is_root = parent < 0
    anc = np.where(is_root, node, parent)
    acc = np.array(delta, dtype=np.float64, copy=True)
    acc[is_root] = 0.0
    while not is_root[anc].all():
        acc = acc + acc[anc]
        anc = anc[anc]
    return acc


def reciprocal_diagram(
    vertices, faces, w, *, edges=None, supports=None, mode: str = "plan", root: int = 0
) -> Reciprocal:
    """The reciprocal force diagram M̄* (plan) or M* (space) of a mesh with force densities.

    Parameters
    ----------
    vertices : (n, 3) array_like
    faces : (m, k) int array or sequence of index arrays (consistently oriented)
    w : float or (E,) array_like
        Force densities on ``edges``, or on the faces' own edges (sorted pairs, the order of
        :class:`solver.funicular.forces.Halfedges` ``edges``) when ``edges`` is None.
    edges : (E, 2) int array_like, optional
        Face edges missing from it carry no force.
    supports : int indices or (n,) bool mask, optional
        When given, boundary edges get dual edges to exterior regions (see the module notes).
    mode : "plan" or "space"
        Top view with forces rotated by −90° (Section 3.2.1), or 3D forces (Section 3.1).
    root : int
        The face whose diagram vertex is placed at the origin.

    Returns
    -------
    Reciprocal
    """
    if mode not in ("plan", "space"):
        raise InputError(f"mode must be 'plan' or 'space', got {mode!r}")
    v = as_vertices(vertices)
    n = v.shape[0]
    he = polygon_halfedges(faces, n)
    m = he.n_faces
    if not 0 <= int(root) < m:
        raise InputError(f"root must be a face index in [0, {m - 1}], got {root}")
    wf, idx = _face_forces(v, he, w, edges, n)
    sigma = plan_orientation(v, he) if mode == "plan" else 1
    supp = np.zeros(n, bool) if supports is None else support_mask(supports, n)

    # the force each halfedge t → h's edge exerts on its tail, as drawn: σ R f̄ or f
    f = wf[he.edge][:, None] * (v[he.tail] - v[he.head])
    if mode == "plan":
        drawn = sigma * np.stack([f[:, 1], -f[:, 0], np.zeros(f.shape[0])], axis=1)
    else:
        drawn = f
    inner = np.flatnonzero((he.twin >= 0) & (np.arange(he.tail.size) < he.twin))
    dual_h = [inner]
    dual_ab = [np.stack([he.face[inner], he.face[he.twin[inner]]], axis=1)]
    n_ext = 0
    if supports is not None:
        run = _boundary_runs(he, supp, n)
        bnd = np.flatnonzero(he.twin < 0)
        if bnd.size:
            n_ext = int(run.max()) + 1
            dual_h.append(bnd)
            dual_ab.append(np.stack([he.face[bnd], m + run[bnd]], axis=1))
    hs = np.concatenate(dual_h)
    dual = np.concatenate(dual_ab).astype(np.int64)
    intended = drawn[hs]
    n_nodes = m + n_ext

    parent, tree_edge = spanning_tree(n_nodes, dual, int(root))
    delta = np.zeros((n_nodes, 3))
    has = parent >= 0
    te = tree_edge[has]
    # child is the L end: x_child = x_parent + D; child is the R end: x_child = x_parent − D
    child_is_left = dual[te, 0] == np.flatnonzero(has)
    delta[has] = np.where(child_is_left[:, None], intended[te], -intended[te])
    xs = accumulate(parent, delta)

    actual = xs[dual[:, 0]] - xs[dual[:, 1]]
    mismatch = actual - intended
    # around a closed cycle the drawn vectors telescope, so Σ ± intended = −Σ ± mismatch
    close = np.zeros((n, 3))
    for c in range(3):
        close[:, c] = np.bincount(he.head[hs], weights=mismatch[:, c], minlength=n) - np.bincount(
            he.tail[hs], weights=mismatch[:, c], minlength=n
        )
    if mode == "plan":
        close *= sigma  # report R(residual) whatever the orientation
    interior_vertex = np.ones(n, bool)
    interior_vertex[he.tail[he.twin < 0]] = False
    interior_vertex[he.head[he.twin < 0]] = False
    in_face = np.zeros(n, bool)
    in_face[he.tail] = True
    closed = in_face & ~supp & (interior_vertex | (supports is not None))
    close[~closed] = 0.0
    mx = float(np.linalg.norm(close, axis=1).max()) if n else 0.0
    prim = idx[he.edge[hs]]
    return Reciprocal(
        xs, dual, hs, prim, intended, mismatch, close, closed, mx, parent, tree_edge, m, sigma, mode
    )


def anet_deviation(
    reciprocal: Reciprocal, *, tol: float = 1e-8, min_length: float | None = None
) -> StarPlanarity:
    """Planarity of the diagram's vertex stars at the face vertices (an A-net, Section 3.1).

    The star of a face's diagram vertex consists of the dual edges of the face's edges; for a
    PQ mesh in equilibrium without loads they are parallel to the planar face, so M* has planar
    vertex stars.  Dual edges no longer than ``min_length`` (zero forces; default 1e-9 of the
    longest dual edge) are left out.
    """
    x = reciprocal.vertices
    d = reciprocal.edges
    length = np.linalg.norm(x[d[:, 0]] - x[d[:, 1]], axis=1)
    if min_length is None:
        min_length = 1e-9 * float(length.max()) if length.size else 0.0
    keep = length > min_length
    return star_planarity(x, d[keep], np.arange(reciprocal.n_faces), tol=tol)
