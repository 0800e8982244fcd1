"""A network of planar C¹ splines with exact right node angles (paper Section 6.2, Fig. 25).

A PP+90° mesh has planar polylines whose edges meet at *nearly* right angles.  Replacing every
polyline by a smooth curve in its own plane through the polyline's vertices, with tangents chosen
so that the two curves through every node cross at exactly 90°, gives a network of long planar
beams with one repetitive right-angled node (Fig. 25(b)).

Per node ``p`` with plane normals ``n_U`` and ``n_V`` the tangents must satisfy

    t_U · n_U = 0,    t_V · n_V = 0,    t_U · t_V = 0.

A unit ``t_U`` in ``U`` is ``cos α a_U + sin α e_U`` with ``a_U`` the polyline's own discrete
(Bessel) tangent projected into ``U`` and ``e_U = n_U × a_U``; likewise ``t_V(β)``.  We take the
smallest rotations: ``min α² + β²`` subject to ``t_U(α) · t_V(β) = 0`` — a two-unknown problem per
node, solved for all nodes at once: for given ``α`` the constraint gives ``β`` in closed form
(``β = atan2(−t_U·a_V, t_U·e_V)`` mod π), and the remaining one-dimensional minimisation over
``α`` is a scan plus golden-section search.  There is always a solution (for any ``t_U`` the
vectors of ``V`` orthogonal to it form at least a line).

Each curve is a cubic Hermite spline in the chord-length parameter ``τ``: on the segment from
node ``k`` to ``k + 1`` (chord ``L_k``) with ``w = (τ − τ_k) / L_k``,

    P(w) = h00(w) P_k + h10(w) L_k t_k + h01(w) P_{k+1} + h11(w) L_k t_{k+1},

so ``dP/dτ = t_k`` from both sides of every node (C¹, unit speed at the nodes), and since the
nodes lie in the plane and the tangents are parallel to it the whole curve lies in the plane.
Nodes are first put exactly on their planes (on the line ``U ∩ V`` for a node of both families);
the shift is reported (zero up to rounding for a PP mesh).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.planes import PlaneFamily

__all__ = ["SmoothNetwork", "SplineCurve", "node_angles", "smooth_network"]


@dataclass(frozen=True, eq=False)
class SplineCurve:
    """One planar C¹ cubic Hermite spline of the network.

    Attributes
    ----------
    family : "U" or "V"
    index : int
        The mesh polyline's ``Polyline.index``.
    plane_normal : (3,) ndarray, plane_offset : float
        Its plane ``plane_normal · x = plane_offset``.
    vertex_ids : (k,) int64
        Mesh vertices at the nodes.
    points : (k, 3)
        Node positions.
    tangents : (k, 3)
        Unit node tangents ``dP/dτ``.
    knots : (k,) or (k + 1,) for a closed curve
        Chord-length parameter of the nodes (a closed curve repeats node 0 at the end).
    closed : bool
    samples : (s, 3)
        The curve sampled (``samples_per_segment`` points per segment plus the end node).
    """

    family: str
    index: int
    plane_normal: np.ndarray
    plane_offset: float
    vertex_ids: np.ndarray
    points: np.ndarray
    tangents: np.ndarray
    knots: np.ndarray
    closed: bool
    samples: np.ndarray

    def evaluate(self, tau, derivative: int = 0) -> np.ndarray:
        """Points (``derivative=0``) or ``d/dτ`` (1) at chord-length parameters ``tau``."""
        tau = np.atleast_1d(np.asarray(tau, np.float64))
        p0, p1, m0, m1, length, w = self._segments_at(tau)
        return _hermite(p0, p1, m0, m1, length, w, derivative)

    def _segments_at(self, tau):
        k = self.points.shape[0]
        nseg = k if self.closed else k - 1
        knots = self.knots
        if self.closed:
            tau = np.mod(tau - knots[0], knots[-1] - knots[0]) + knots[0]
        seg = np.clip(np.searchsorted(knots, tau, side="right") - 1, 0, nseg - 1)
        a, b = seg, (seg + 1) % k
        length = knots[seg + 1] - knots[seg]
        w = (tau - knots[seg]) / length
        return self.points[a], self.points[b], self.tangents[a], self.tangents[b], length, w

    def as_dict(self) -> dict[str, Any]:
        return {
            "family": self.family,
            "index": int(self.index),
            "closed": bool(self.closed),
            "plane": {"normal": self.plane_normal.tolist(), "offset": float(self.plane_offset)},
            "vertex_ids": self.vertex_ids.tolist(),
            "knots": self.knots.tolist(),
            "points": self.points.tolist(),
            "tangents": self.tangents.tolist(),
            "samples": self.samples.tolist(),
        }


@dataclass(frozen=True, eq=False)
class SmoothNetwork:
    """The smooth beam network (Fig. 25(b)).

    Attributes
    ----------
    curves : tuple of SplineCurve
        Family U first, then V, in the mesh's family order.
    node_vertices : (q,) int64
        Mesh vertices where one U curve and one V curve cross (the orthogonalised nodes).
    node_u_tangents, node_v_tangents : (q, 3)
        The two unit tangents there.
    node_curves : (q, 2) int64
        Indices into ``curves`` of the U and V curve through each node.
    stats : dict
        ``n_nodes``, ``n_other_nodes`` (vertices on fewer or more than one curve per family:
        tangents only projected), ``max_tangent_rotation_deg`` / ``mean_tangent_rotation_deg``
        (how far the node tangents turned from the polylines' own), ``max_node_shift`` (moving
        the vertices onto their planes), ``max_plane_distance`` (of the mesh polylines from the
        planes they were matched to), ``fitted_planes`` (bool).
    """

    curves: tuple[SplineCurve, ...]
    node_vertices: np.ndarray
    node_u_tangents: np.ndarray
    node_v_tangents: np.ndarray
    node_curves: np.ndarray
    stats: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict: ``{"format": "planarlines-splines", "version": 1, "curves": [...],
        "nodes": {...}, "stats": {...}}`` — per curve its plane, the Hermite control data
        (knots, points, unit tangents ``dP/dτ``) and the sampled polyline."""
        return {
            "format": "planarlines-splines",
            "version": 1,
            "parameterisation": "cubic Hermite, chord-length parameter, tangents are dP/dtau",
            "curves": [c.as_dict() for c in self.curves],
            "nodes": {
                "vertices": self.node_vertices.tolist(),
                "angles_deg": node_angles(self).tolist(),
                "u_tangents": self.node_u_tangents.tolist(),
                "v_tangents": self.node_v_tangents.tolist(),
            },
            "stats": {
                k: (float(v) if isinstance(v, (np.floating, float)) else v)
                for k, v in self.stats.items()
            },
        }


# ---------------------------------------------------------------------------------- helpers
def _hermite(p0, p1, m0, m1, length, w, derivative):
    w = w[:, None]
    L = np.asarray(length, np.float64).reshape(-1, 1)
    if derivative == 0:
        h00 = (1 + 2 * w) * (1 - w) ** 2
        h10 = w * (1 - w) ** 2
        h01 = w * w * (3 - 2 * w)
        h11 = w * w * (w - 1)
        return h00 * p0 + h10 * L * m0 + h01 * p1 + h11 * L * m1
    if derivative == 1:  # d/dτ = (d/dw) / L
        d00 = 6 * w * w - 6 * w
        d10 = 3 * w * w - 4 * w + 1
        d01 = -d00
        d11 = 3 * w * w - 2 * w
        return (d00 * p0 + d01 * p1) / L + d10 * m0 + d11 * m1
    raise InputError(f"derivative must be 0 or 1, got {derivative}")


def _unit(x):
    n = np.linalg.norm(x, axis=-1, keepdims=True)
    return x / np.where(n > 0, n, 1.0)


def _fit_plane(points: np.ndarray, fallback_normal: np.ndarray) -> tuple[np.ndarray, float]:
    c = points.mean(axis=0)
    if points.shape[0] >= 3:
        _, s, vt = np.linalg.svd(points - c, full_matrices=False)
        if s.size >= 2 and s[1] > 1e-9 * max(s[0], 1e-300):
            return vt[-1], float(vt[-1] @ c)
    # collinear: the plane through the line containing the surface normal
    d = _unit(points[-1] - points[0])
    n = np.cross(d, fallback_normal)
    if np.linalg.norm(n) < 1e-9:
        n = np.cross(d, np.eye(3)[int(np.argmin(np.abs(d)))])
    n = _unit(n)
    return n, float(n @ c)


def _vertex_normals(mesh: QuadMesh) -> np.ndarray:
    v, f = mesh.vertices, mesh.faces
    fn = np.cross(v[f[:, 2]] - v[f[:, 0]], v[f[:, 3]] - v[f[:, 1]])
    vn = np.zeros_like(v)
    for k in range(4):
        np.add.at(vn, f[:, k], fn)
    return _unit(vn)


def _match_planes(mesh, polylines, planes: PlaneFamily | None, normals_v, size):
    """Plane normal and offset for each polyline: the family's plane it lies closest to
    (preferring the plane with the polyline's grid index when that one fits), or a fitted one."""
    out_n, out_o, dist = [], [], []
    v = mesh.vertices
    for pl in polylines:
        pts = v[pl.vertices]
        if planes is None:
            n, o = _fit_plane(pts, normals_v[pl.vertices].mean(axis=0))
        else:
            d = np.abs(planes.signed_distances(pts)).max(axis=0)
            k = int(np.argmin(d))
            if (
                mesh.grid_ij is not None
                and 0 <= pl.index < len(planes)
                and d[pl.index] <= d[k] + 1e-9 * size
            ):
                k = int(pl.index)
            n, o = planes.normals[k], float(planes.offsets[k])
        out_n.append(n)
        out_o.append(o)
        dist.append(float(np.abs(pts @ n - o).max()))
    return np.asarray(out_n).reshape(-1, 3), np.asarray(out_o), np.asarray(dist)


def _orthogonal_tangents(a_u, n_u, a_v, n_v, *, scan: int = 181, refine: int = 48):
    """Unit ``t_U ⟂ n_U``, ``t_V ⟂ n_V`` with ``t_U · t_V = 0`` closest (smallest rotations
    ``α, β`` in their planes) to the unit in-plane tangents ``a_U``, ``a_V``; vectorised over
    nodes.

    For a given ``α`` the constraint fixes ``β`` in closed form (the root of
    ``p cos β + r sin β = 0`` nearest 0, ``p = t_U(α)·a_V``, ``r = t_U(α)·e_V``), so the problem is
    the one-dimensional ``min_α α² + β(α)²``: a scan of ``α ∈ [−π/2, π/2]`` finds the global
    minimum's bracket and a golden-section search refines it.  The constraint then holds to
    rounding.
    """
    e_u = np.cross(n_u, a_u)
    e_v = np.cross(n_v, a_v)

    def beta_of(alpha):  # alpha (q, k) -> beta (q, k)
        ca, sa = np.cos(alpha)[..., None], np.sin(alpha)[..., None]
        tu = ca * a_u[:, None, :] + sa * e_u[:, None, :]
        p = np.einsum("qkj,qj->qk", tu, a_v)
        r = np.einsum("qkj,qj->qk", tu, e_v)
        beta = np.arctan2(-p, r)
        beta = beta - np.pi * np.round(beta / np.pi)  # the root nearest 0
        return np.where(np.hypot(p, r) < 1e-12, 0.0, beta)  # t_U ∥ n_V: any t_V in V works

    def cost(alpha):
        return alpha**2 + beta_of(alpha) ** 2

    q = a_u.shape[0]
    grid = np.linspace(-0.5 * np.pi, 0.5 * np.pi, scan)
    c = cost(np.broadcast_to(grid, (q, scan)))
    k = np.argmin(c, axis=1)
    h = grid[1] - grid[0]
    lo, hi = grid[k] - h, grid[k] + h
    g = 0.5 * (np.sqrt(5.0) - 1.0)
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = cost(x1[:, None])[:, 0], cost(x2[:, None])[:, 0]
    for _ in range(refine):
        left = f1 < f2
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        x2n = np.where(left, x1, lo + g * (hi - lo))
        x1n = np.where(left, hi - g * (hi - lo), x2)
        x1, x2 = x1n, x2n
        fn = cost(np.where(left, x1, x2)[:, None])[:, 0]
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
    alpha = 0.5 * (lo + hi)
    # keep the exact start when it already satisfies the constraint
    alpha = np.where(c[:, scan // 2] <= cost(alpha[:, None])[:, 0], 0.0, alpha)
    beta = beta_of(alpha[:, None])[:, 0]
    tu = np.cos(alpha)[:, None] * a_u + np.sin(alpha)[:, None] * e_u
    tv = np.cos(beta)[:, None] * a_v + np.sin(beta)[:, None] * e_v
    return tu, tv


# ---------------------------------------------------------------------------------- the network
def smooth_network(
    mesh: QuadMesh,
    u_planes: PlaneFamily | None = None,
    v_planes: PlaneFamily | None = None,
    *,
    samples_per_segment: int = 8,
) -> SmoothNetwork:
    """Replace every polyline of both families by a planar C¹ cubic spline with right node
    angles (Section 6.2, Fig. 25).

    Parameters
    ----------
    mesh : QuadMesh
        A PP(+90°) mesh; its ``families`` give the polylines.
    u_planes, v_planes : PlaneFamily, optional
        The planes of the two families.  Each polyline takes the plane it lies closest to
        (the one with its grid index when that fits); without planes each polyline gets its
        best-fit plane.
    samples_per_segment : int
        Points per spline segment in the sampled polylines.

    Returns
    -------
    SmoothNetwork
    """
    if not isinstance(mesh, QuadMesh):
        raise InputError("smooth_network needs a QuadMesh")
    if samples_per_segment < 1:
        raise InputError(f"samples_per_segment must be at least 1, got {samples_per_segment}")
    v = mesh.vertices
    size = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    normals_v = _vertex_normals(mesh)
    fam_u, fam_v = mesh.families
    polys = list(fam_u.polylines) + list(fam_v.polylines)
    fam_of = np.array([0] * len(fam_u) + [1] * len(fam_v), np.int64)
    nu_, ou_, du_ = _match_planes(mesh, fam_u.polylines, u_planes, normals_v, size)
    nv_, ov_, dv_ = _match_planes(mesh, fam_v.polylines, v_planes, normals_v, size)
    pn = np.concatenate([nu_, nv_])
    po = np.concatenate([ou_, ov_])
    plane_dist = np.concatenate([du_, dv_])

    # flat records: one per (curve, node)
    lengths = np.array([len(p) for p in polys], np.int64)
    closed = np.array([p.closed for p in polys], bool)
    if (lengths < 2).any():
        raise InputError("a polyline with fewer than 2 vertices cannot carry a spline")
    start = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    rec_curve = np.repeat(np.arange(len(polys)), lengths)
    rec_pos = np.arange(int(lengths.sum())) - start[rec_curve]
    rec_vertex = np.concatenate([p.vertices for p in polys]).astype(np.int64)
    L = lengths[rec_curve]
    cl = closed[rec_curve]
    has_prev = cl | (rec_pos > 0)
    has_next = cl | (rec_pos < L - 1)
    prev = start[rec_curve] + (rec_pos - 1) % L
    nxt = start[rec_curve] + (rec_pos + 1) % L

    # node positions: on the line U ∩ V for nodes of both families, else on the one plane
    n_rec = rec_vertex.size
    rec_fam = fam_of[rec_curve]
    u_rec = -np.ones(v.shape[0], np.int64)
    v_rec = -np.ones(v.shape[0], np.int64)
    cnt = np.zeros((v.shape[0], 2), np.int64)
    np.add.at(cnt, (rec_vertex, rec_fam), 1)
    u_rec[rec_vertex[rec_fam == 0]] = np.flatnonzero(rec_fam == 0)
    v_rec[rec_vertex[rec_fam == 1]] = np.flatnonzero(rec_fam == 1)
    is_node = (cnt[:, 0] == 1) & (cnt[:, 1] == 1)
    node_vertices = np.flatnonzero(is_node)
    P = v[rec_vertex].copy()
    rn, ro = pn[rec_curve], po[rec_curve]
    P -= (np.einsum("ij,ij->i", P, rn) - ro)[:, None] * rn  # onto the own plane
    ru, rv = u_rec[node_vertices], v_rec[node_vertices]
    x = v[node_vertices]
    n1, o1, n2, o2 = pn[rec_curve[ru]], po[rec_curve[ru]], pn[rec_curve[rv]], po[rec_curve[rv]]
    # closest point to x on both planes: x − [n1 n2] G⁻¹ (Nᵀ x − o)
    g12 = np.einsum("ij,ij->i", n1, n2)
    det = 1.0 - g12 * g12
    ok_line = det > 1e-12
    r1 = np.einsum("ij,ij->i", n1, x) - o1
    r2 = np.einsum("ij,ij->i", n2, x) - o2
    c1 = (r1 - g12 * r2) / np.where(ok_line, det, 1.0)
    c2 = (r2 - g12 * r1) / np.where(ok_line, det, 1.0)
    on_line = x - c1[:, None] * n1 - c2[:, None] * n2
    on_line = np.where(ok_line[:, None], on_line, P[ru])
    P[ru] = on_line
    P[rv] = on_line
    node_shift = np.linalg.norm(P - v[rec_vertex], axis=1)

    # discrete (Bessel) tangents, projected into the planes
    fwd = P[nxt] - P
    bwd = P - P[prev]
    lf = np.linalg.norm(fwd, axis=1)
    lb = np.linalg.norm(bwd, axis=1)
    if (np.where(has_next, lf, 1.0) <= 1e-12 * size).any():
        k = int(np.flatnonzero(has_next & (lf <= 1e-12 * size))[0])
        raise InputError(f"two consecutive nodes coincide at mesh vertex {int(rec_vertex[k])}")
    lf_s = np.where(has_next, lf, 1.0)
    lb_s = np.where(has_prev, lb, 1.0)
    inner = has_prev & has_next
    tan = np.where(
        inner[:, None],
        (lf_s[:, None] * bwd / lb_s[:, None] + lb_s[:, None] * fwd / lf_s[:, None])
        / (lf_s + lb_s)[:, None],
        0.0,
    )
    # Bessel ends: the end slope of the parabola through the first (last) three nodes
    start_rec = ~has_prev
    end_rec = ~has_next
    nb_next = start_rec & inner[nxt]
    nb_prev = end_rec & inner[prev]
    tan = np.where(start_rec[:, None], fwd / lf_s[:, None], tan)
    tan = np.where(end_rec[:, None], bwd / lb_s[:, None], tan)
    tan = np.where(nb_next[:, None], 2 * fwd / lf_s[:, None] - tan[nxt], tan)
    tan = np.where(nb_prev[:, None], 2 * bwd / lb_s[:, None] - tan[prev], tan)
    tan = _unit(tan - np.einsum("ij,ij->i", tan, rn)[:, None] * rn)
    discrete = tan.copy()

    # orthogonalise at the nodes
    tu, tv = _orthogonal_tangents(tan[ru], rn[ru], tan[rv], rn[rv])
    tan[ru] = tu
    tan[rv] = tv
    turned = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", tan, discrete), -1.0, 1.0)))

    # curves: knots, samples
    seg_len = np.where(has_next, lf, 0.0)
    curves = []
    ts = np.linspace(0.0, 1.0, samples_per_segment, endpoint=False)
    for c, pl in enumerate(polys):
        r = np.arange(start[c], start[c] + lengths[c])
        nseg = lengths[c] if closed[c] else lengths[c] - 1
        knots = np.concatenate([[0.0], np.cumsum(seg_len[r][:nseg])])
        a = r[:nseg]
        b = nxt[a]
        w = np.tile(ts, nseg)
        ia, ib = np.repeat(a, ts.size), np.repeat(b, ts.size)
        samp = _hermite(P[ia], P[ib], tan[ia], tan[ib], np.repeat(seg_len[a], ts.size), w, 0)
        samp = np.vstack([samp, P[b[-1]][None]])
        curves.append(
            SplineCurve(
                family="U" if fam_of[c] == 0 else "V",
                index=int(pl.index),
                plane_normal=pn[c].copy(),
                plane_offset=float(po[c]),
                vertex_ids=rec_vertex[r].copy(),
                points=P[r].copy(),
                tangents=tan[r].copy(),
                knots=knots,
                closed=bool(closed[c]),
                samples=samp,
            )
        )

    stats = {
        "n_nodes": int(node_vertices.size),
        "n_other_nodes": int(((cnt[:, 0] + cnt[:, 1]) > 0).sum() - node_vertices.size),
        "max_tangent_rotation_deg": float(turned.max(initial=0.0)),
        "mean_tangent_rotation_deg": float(turned.mean()) if turned.size else 0.0,
        "max_node_shift": float(node_shift.max(initial=0.0)),
        "max_plane_distance": float(plane_dist.max(initial=0.0)),
        "fitted_planes": u_planes is None or v_planes is None,
        "n_records": int(n_rec),
    }
    return SmoothNetwork(
        curves=tuple(curves),
        node_vertices=node_vertices,
        node_u_tangents=tan[ru].copy(),
        node_v_tangents=tan[rv].copy(),
        node_curves=np.stack([rec_curve[ru], rec_curve[rv]], 1).astype(np.int64),
        stats=stats,
    )


def node_angles(network: SmoothNetwork) -> np.ndarray:
    """Crossing angle in degrees, in [0, 180], of the U and V curve at every node (Fig. 25)."""
    tu, tv = network.node_u_tangents, network.node_v_tangents
    cross = np.linalg.norm(np.cross(tu, tv), axis=1)
    dot = np.einsum("ij,ij->i", tu, tv)
    return np.degrees(np.arctan2(cross, dot))
