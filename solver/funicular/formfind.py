"""Form-finding of funicular meshes by the force density method (Schek 1974; paper Section 3).

Convention (used everywhere in planarlines): at every free vertex i,

    Σ_j w_ij (v_i − v_j) = (0, 0, p_i),                                           (Eq. 3)

with p_i > 0 a downward load and w_ij > 0 compression, w_ij < 0 tension; supports carry no
equilibrium condition.  With the force densities w fixed, Eq. (3) is linear in the free
coordinates: with the branch–node matrix C (row e: +1 at a, −1 at b) and D = Cᵀ diag(w) C,

    D_ff X_f = P_f − D_fs X_s,        P = (0, 0, p),

one sparse solve with three right-hand sides.  With w > 0 and p > 0 the shell rises above its
supports (a vault); w < 0 hangs below them.

The helpers build test inputs and examples on a rectangular plan: :func:`vault_on_rectangle`
(supports on the boundary), :func:`shell_on_corners` (supports at the four corners, free edges)
and :func:`cable_net` (prestressed, no load, tension).  With constant force densities and a
supported boundary the plan stays the regular grid, so every row lies in a vertical plane: such
a vault is already a P+F mesh (NOTES.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from solver.core.equilibrium import as_edges, as_vertices, per_edge, per_vertex, support_mask
from solver.core.errors import InputError
from solver.core.mesh import QuadMesh

__all__ = [
    "FunicularModel",
    "cable_net",
    "fdm",
    "rectangular_grid",
    "scaled_to_rise",
    "shell_on_corners",
    "vault_on_rectangle",
]


def fdm(plan_or_vertices, edges, supports, w, loads) -> np.ndarray:
    """Solve the force density method for the free vertices, supports fixed (Eq. 3).

    Parameters
    ----------
    plan_or_vertices : (n, 2) or (n, 3) array_like
        Vertex positions; the supports keep theirs (z = 0 for a plan), the free vertices'
        values are ignored.
    edges : (E, 2) int array_like
    supports : int indices or (n,) bool mask
    w : float or (E,) array_like
        Force densities; edges with w = 0 are absent.
    loads : float or (n,) array_like
        Vertical loads p_i, positive downward.

    Returns
    -------
    (n, 3) float64 vertices in equilibrium.

    Raises
    ------
    InputError
        When some free vertices are not connected to a support, or the system is singular
        (possible with mixed signs of w).
    """
    v = as_vertices(plan_or_vertices)
    n = v.shape[0]
    e = as_edges(edges, n)
    ne = e.shape[0]
    wd = per_edge(w, ne, "force densities")
    p = per_vertex(loads, n, "loads")
    supp = support_mask(supports, n)
    if not supp.any():
        raise InputError("the force density method needs at least one support")
    free = np.flatnonzero(~supp)
    if free.size == 0:
        return v
    active = wd != 0.0
    graph = sp.coo_matrix((np.ones(int(active.sum())), (e[active, 0], e[active, 1])), shape=(n, n))
    ncomp, label = csgraph.connected_components(graph, directed=False)
    anchored = np.zeros(ncomp, bool)
    anchored[label[supp]] = True
    loose = ~anchored[label] & ~supp
    if loose.any():
        idx = np.flatnonzero(loose)
        raise InputError(
            f"{idx.size} free vertices are not connected to any support by edges with w != 0 "
            f"(first: vertex {int(idx[0])})"
        )
    C = sp.csr_matrix(
        (
            np.concatenate([np.ones(ne), -np.ones(ne)]),
            (np.concatenate([np.arange(ne)] * 2), np.concatenate([e[:, 0], e[:, 1]])),
        ),
        shape=(ne, n),
    )
    D = (C.T @ sp.diags(wd) @ C).tocsr()
    fixed = np.flatnonzero(supp)
    Dff = D[free][:, free].tocsc()
    Dfs = D[free][:, fixed]
    rhs = -(Dfs @ v[fixed])
    rhs[:, 2] += p[free]
    try:
        lu = spla.splu(Dff)
        x = lu.solve(rhs)
    except RuntimeError as exc:
        raise InputError(
            f"the force density system is singular ({exc}); check the signs of w"
        ) from exc
    if not np.isfinite(x).all():
        raise InputError("the force density system is singular; check the signs of w")
    out = v.copy()
    out[free] = x
    return out


# ---------------------------------------------------------------------------------- inputs
@dataclass(frozen=True, eq=False)
class FunicularModel:
    """A form-found mesh with what keeps it in equilibrium (Eq. 3).

    ``w`` is aligned with ``mesh.edges``; ``loads`` (n,) are the loads used (supports ignore
    theirs); ``supports`` are sorted vertex indices.
    """

    mesh: QuadMesh
    supports: np.ndarray
    w: np.ndarray
    loads: np.ndarray


def rectangular_grid(nx: int, ny: int, lx: float, ly: float) -> QuadMesh:
    """A flat grid of ``nx × ny`` quads on [−lx/2, lx/2] × [−ly/2, ly/2] at z = 0.

    Grid index i runs along x (U-lines, j = const), j along y; faces are counter-clockwise
    seen from above.
    """
    if int(nx) < 1 or int(ny) < 1:
        raise InputError(f"a grid needs at least one quad each way, got {nx} × {ny}")
    if not (np.isfinite(lx) and np.isfinite(ly) and lx > 0 and ly > 0):
        raise InputError(f"grid side lengths must be positive, got {lx} × {ly}")
    x = np.linspace(-0.5 * lx, 0.5 * lx, int(nx) + 1)
    y = np.linspace(-0.5 * ly, 0.5 * ly, int(ny) + 1)
    X, Y = np.meshgrid(x, y, indexing="ij")
    pts = np.stack([X, Y, np.zeros_like(X)], axis=2)
    return QuadMesh.from_grid(pts)


def _corners(mesh: QuadMesh) -> np.ndarray:
    ij = mesh.grid_ij
    assert ij is not None  # a rectangular grid
    imax, jmax = ij.max(axis=0)
    is_corner = np.isin(ij[:, 0], [0, imax]) & np.isin(ij[:, 1], [0, jmax])
    return np.flatnonzero(is_corner)


def _edge_w(mesh: QuadMesh, w: float, boundary_w: float | None) -> np.ndarray:
    wd = np.full(mesh.edges.shape[0], float(w))
    if boundary_w is not None:
        wd[mesh.boundary_edge_mask] = float(boundary_w)
    return wd


def scaled_to_rise(v: np.ndarray, wd: np.ndarray, supports: np.ndarray, rise: float | None):
    """Scale w (and the heights above the supports ∝ 1/w, Eq. 3) so that the point farthest
    from the supports' mean height lies ``rise`` from it; ``rise=None`` changes nothing.

    Returns the scaled ``(vertices, force densities)``.
    """
    if rise is None:
        return v, wd
    if not (np.isfinite(rise) and rise != 0):
        raise InputError(f"the rise must be a finite non-zero number, got {rise}")
    base = float(np.mean(v[np.asarray(supports, np.int64), 2])) if len(supports) else 0.0
    top = float(np.max(np.abs(v[:, 2] - base)))
    if top == 0.0:
        raise InputError("the form-found surface is flat, so it cannot be scaled to a rise")
    factor = abs(rise) / top
    out = v.copy()
    out[:, 2] = base + (v[:, 2] - base) * factor
    return out, wd / factor


def vault_on_rectangle(
    nx: int,
    ny: int,
    lx: float,
    ly: float,
    *,
    area_load: float = 1.0,
    w: float = 1.0,
    rise: float | None = None,
) -> FunicularModel:
    """A compression vault on a rectangle, supported along its whole boundary at z = 0.

    Constant force densities keep the plan the regular grid (rows in vertical planes); the loads
    are ``area_load`` × the plan vertex areas, exact for the form-found mesh.  With ``rise`` the
    force densities are scaled so the crown is that high.
    """
    mesh = rectangular_grid(nx, ny, lx, ly)
    supports = np.flatnonzero(mesh.boundary_vertex_mask)
    loads = area_load * mesh.vertex_areas(plan=True)
    wd = _edge_w(mesh, w, None)
    v = fdm(mesh.vertices, mesh.edges, supports, wd, loads)
    v, wd = scaled_to_rise(v, wd, supports, rise)
    return FunicularModel(mesh.with_vertices(v), supports, wd, loads)


def shell_on_corners(
    nx: int,
    ny: int,
    lx: float,
    ly: float,
    *,
    area_load: float = 1.0,
    w: float = 1.0,
    boundary_w: float | None = 4.0,
    rise: float | None = None,
) -> FunicularModel:
    """A compression shell on its four corners, with free (unsupported) edges.

    The boundary edges get force density ``boundary_w`` (stiffer edge arches keep the free edges
    from pulling far inwards).  The plan moves during form-finding; the loads are ``area_load``
    × the vertex areas of the *initial* regular plan and are the ones the mesh balances.
    """
    mesh = rectangular_grid(nx, ny, lx, ly)
    supports = _corners(mesh)
    loads = area_load * mesh.vertex_areas(plan=True)
    wd = _edge_w(mesh, w, None if boundary_w is None else boundary_w * w)
    v = fdm(mesh.vertices, mesh.edges, supports, wd, loads)
    v, wd = scaled_to_rise(v, wd, supports, rise)
    return FunicularModel(mesh.with_vertices(v), supports, wd, loads)


def cable_net(
    nx: int,
    ny: int,
    lx: float,
    ly: float,
    *,
    supports: str = "corners",
    height: float = 1.0,
    w: float = -1.0,
    boundary_w: float | None = None,
    support_height: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    area_load: float = 0.0,
) -> FunicularModel:
    """A prestressed cable net, without external loads (Eq. 2, Fig. 9) or under a small one.

    Parameters
    ----------
    supports : "corners" or "boundary"
        Supports at the four corners (free boundary cables, which come out as discrete
        asymptotic curves) or along the whole boundary.
    height : float
        Support heights follow the saddle z = height · (2x/lx)(2y/ly) (corners alternately ±height).
    w : float
        Force density of the net (negative: tension).
    boundary_w : float, optional
        Force density of the boundary cables (default ``4 w`` with corner supports, ``w``
        otherwise).
    support_height : callable (x, y) -> z, optional
        Replaces the saddle (for example a hyperbolic paraboloid (x² − y²)/c, whose regular grid
        with constant w is a PQ net in equilibrium).
    area_load : float
        A downward load per unit plan area (default 0: prestress only, Eq. 2) times the vertex
        areas of the regular plan; with w < 0 the net sags under it by about q L² / (8 · 2|w|)
        over a span L between cables one unit apart, so a small load on a stiff prestress keeps
        the saddle.  The loads are returned in ``loads``.
    """
    if w == 0:
        raise InputError("a cable net needs non-zero force densities")
    mesh = rectangular_grid(nx, ny, lx, ly)
    if supports == "corners":
        idx = _corners(mesh)
        bw = 4.0 * w if boundary_w is None else boundary_w
    elif supports == "boundary":
        idx = np.flatnonzero(mesh.boundary_vertex_mask)
        bw = w if boundary_w is None else boundary_w
    else:
        raise InputError(f"supports must be 'corners' or 'boundary', got {supports!r}")
    if support_height is None:

        def support_height(x, y):
            return height * (2.0 * x / lx) * (2.0 * y / ly)

    start = mesh.vertices.copy()
    start[idx, 2] = np.asarray(support_height(start[idx, 0], start[idx, 1]), np.float64)
    if not np.isfinite(area_load):
        raise InputError(f"the area load must be a finite number, got {area_load!r}")
    wd = _edge_w(mesh, w, bw)
    loads = float(area_load) * mesh.vertex_areas(plan=True)
    v = fdm(start, mesh.edges, idx, wd, loads)
    return FunicularModel(mesh.with_vertices(v), idx, wd, loads)
