"""Cutting a quad mesh made on the extended design back to the design's outline (Sec. 2.2.1-2.2.2).

A planar quad cut by a line lying in its own plane stays planar: where the design's boundary
crosses a face, the face keeps its part inside the outline, bounded by the points where the
boundary crosses its edges (interpolated along the edges, so they lie in the face's plane) and
by the plan's corners that fall inside it.  The result is a mesh of whole quads inside and
planar polygons along the boundary (triangles, quads, pentagons), with every vertex of its rim
on the design's boundary.  In plan (the top view), where vertical planes act:

1. vertices within ``snap`` edge lengths of a plan corner move onto it, and those within
   ``snap`` of the boundary onto the boundary (no sliver between a vertex and the boundary);
2. every edge from inside to outside gets the point where the boundary crosses it;
3. each face is walked around; where it leaves the outline and comes back, the boundary's
   corners in between (along the boundary) are inserted (also where an edge between two
   boundary vertices runs outside the design, across a hole's corner);
4. boundary edges shorter than ``snap`` edge lengths are collapsed (a corner next to a cut
   point), and faces smaller than ``sliver`` edge lengths squared are merged into their
   neighbour across their longest edge (the report counts them); a face with every vertex on
   the boundary that turns over in plan outside the design (a grid point in a hole snapped
   onto its wall by the hole's corner) is dropped (``dropped_outside_faces``);
5. where the mesh stops short of the outline (its own rim runs inside the design: a corner the
   remeshed extension does not reach, a notch where the grid has no points), the gap between
   that rim and the outline, with the plan's corners on it, is filled with triangles (planar
   by construction), so that every rim vertex lies on the boundary and every corner of the
   plan is a vertex; the report counts the gaps and their triangles;
6. the U- and V-lines are clipped the same way: each piece inside the outline runs from the
   boundary to the boundary, and the pieces of one grid line keep its index (so the pieces of a
   plane section interrupted by a hole share the plane U_j).

The boundary is checked on the way: an edge with both ends inside that the boundary crosses
(a slit, a spike or a hole narrower than an edge), or a face that holds a whole hole, is a
:class:`TrimWarning` with its place.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from solver.core.errors import InputError, SolverError
from solver.core.mesh import Polyline, PolylineFamily, QuadMesh
from solver.pq.outline import Outline, signed_area
from solver.pq.slivers import merge_slivers, quad_widths
from solver.pq.wall_runs import wall_runs

__all__ = [
    "TrimResult",
    "TrimWarning",
    "merge_slivers",
    "trim_to_outline",
]

OUT, ON, IN = 0, 1, 2


@dataclass(frozen=True)
class TrimWarning:
    kind: str  # "narrow" (slit, spike or hole narrower than an edge), "hole" (inside one face)
    message: str
    location: np.ndarray


@dataclass(frozen=True, eq=False)
class TrimResult:
    """The trimmed mesh and what its optimisation needs.

    ``boundary_vertices`` lie on the design's boundary (the cut points, the snapped vertices
    and the corners), ``corner_vertices`` are the plan's corners (held fixed),
    ``cut_vertices`` the points where the boundary crosses an edge (their spacing along the
    polylines is uneven); ``stats`` counts what the trimming did.
    """

    mesh: QuadMesh
    boundary_vertices: np.ndarray
    corner_vertices: np.ndarray
    cut_vertices: np.ndarray
    warnings: tuple[TrimWarning, ...] = ()
    stats: dict = field(default_factory=dict)


def _arc_tables(outline: Outline):
    """Per input segment of the outline: its loop, and the plan arc length at its start."""
    a, b, loop, _ = outline.segments
    length = np.linalg.norm((b - a)[:, :2], axis=1)
    start = np.zeros_like(length)
    totals = np.zeros(len(outline.loops))
    for k in range(len(outline.loops)):
        sel = loop == k
        c = np.cumsum(length[sel])
        start[sel] = c - length[sel]
        totals[k] = c[-1] if c.size else 0.0
    return loop, start, length, totals


def _intersections(p0, p1, q0, q1):
    """Plan intersection parameters of segments p (k, 2) with candidate segments q (k, c, 2):
    (u along p, w along q, valid)."""
    r = (p1 - p0)[:, None, :]
    s = q1 - q0
    qp = q0 - p0[:, None, :]
    den = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
    ok = np.abs(den) > 1e-300
    den = np.where(ok, den, 1.0)
    u = (qp[..., 0] * s[..., 1] - qp[..., 1] * s[..., 0]) / den
    w = (qp[..., 0] * r[..., 1] - qp[..., 1] * r[..., 0]) / den
    eps = 1e-12
    valid = ok & (u >= -eps) & (u <= 1 + eps) & (w >= -eps) & (w <= 1 + eps)
    return u, w, valid


def _edge_crossings(v, edges, outline: Outline, pieces):
    """For each edge: all its plan crossings with the outline, as (edge row, u, segment, w)."""
    if edges.shape[0] == 0:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64), np.zeros(0)
    p0 = v[edges[:, 0], :2]
    p1 = v[edges[:, 1], :2]
    length = np.linalg.norm(p1 - p0, axis=1)
    mid = 0.5 * (p0 + p1)
    # candidate pieces: every piece whose midpoint is within half the edge plus one piece
    radius = 0.5 * length + pieces.max_piece
    cand = pieces.tree.query_ball_point(mid, radius)
    rows, cols = [], []
    for k, c in enumerate(cand):
        rows.append(np.full(len(c), k, np.int64))
        cols.append(np.asarray(c, np.int64))
    row = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    col = np.concatenate(cols) if cols else np.zeros(0, np.int64)
    if row.size == 0:
        return row, np.zeros(0), row, np.zeros(0)
    u, w, valid = _intersections(
        p0[row], p1[row], pieces.a[col][:, None, :2], pieces.b[col][:, None, :2]
    )
    u, w, valid = u[:, 0], w[:, 0], valid[:, 0]
    row, col, u, w = row[valid], col[valid], u[valid], w[valid]
    seg = pieces.segment[col]
    w = pieces.t0[col] + w * (pieces.t1[col] - pieces.t0[col])
    # one crossing per (edge, place): pieces that share an end report it twice
    key = np.round(u * 1e9).astype(np.int64)
    _, first = np.unique(np.column_stack([row, key]), axis=0, return_index=True)
    return row[first], u[first], seg[first], w[first]


class _Pieces:
    """The outline's segments split into short pieces, with a k-d tree over their midpoints."""

    def __init__(self, outline: Outline, max_length: float):
        ss = outline.segment_set(max_length=max_length, plan=True)
        self.a, self.b = ss.a, ss.b
        self.segment, self.t0, self.t1 = ss.segment, ss.t0, ss.t1
        self.max_piece = float(np.linalg.norm((ss.b - ss.a)[:, :2], axis=1).max())
        self.tree = cKDTree(0.5 * (ss.a + ss.b)[:, :2])
        self.set = ss


def trim_to_outline(
    mesh: QuadMesh,
    outline: Outline,
    *,
    edge_length: float,
    snap: float = 0.15,
    sliver: float = 0.05,
    thin: float = 0.3,
) -> TrimResult:
    """Cut ``mesh`` (made on the extended design, faces counter-clockwise or clockwise in plan
    alike) back to ``outline``; see the module notes."""
    h = float(edge_length)
    v = mesh.vertices.copy()
    n = v.shape[0]
    faces = mesh.faces
    d1 = v[faces[:, 2], :2] - v[faces[:, 0], :2]
    d2 = v[faces[:, 3], :2] - v[faces[:, 1], :2]
    ccw = float(np.sum(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])) >= 0
    pieces = _Pieces(outline, 0.5 * h)
    seg_loop, seg_start, seg_len, loop_total = _arc_tables(outline)
    warnings: list[TrimWarning] = []
    stats: dict = {}

    # 1. classify and snap, corners first
    status = np.where(outline.inside(v), IN, OUT)
    was_inside = status == IN
    corner_pts = outline.corner_points()
    corner_loop = (
        np.concatenate([np.full(c.size, k, np.int64) for k, c in enumerate(outline.corners)])
        if corner_pts.size
        else np.zeros(0, np.int64)
    )
    corner_arc = (
        np.concatenate(
            [
                np.cumsum(np.r_[0.0, np.linalg.norm(np.diff(lp[:, :2], axis=0), axis=1)])[c]
                for lp, c in zip(outline.loops, outline.corners, strict=True)
            ]
        )
        if corner_pts.size
        else np.zeros(0)
    )
    is_corner = np.zeros(n, bool)
    arc_loop = -np.ones(n, np.int64)
    arc_pos = np.zeros(n)
    tree = cKDTree(v[:, :2])
    corner_of = -np.ones(n, np.int64)  # the corner a vertex was snapped onto
    for k in range(corner_pts.shape[0]):
        d, i = tree.query(corner_pts[k, :2])
        if d < snap * h and not is_corner[i]:
            v[i] = corner_pts[k]
            status[i] = ON
            is_corner[i] = True
            corner_of[i] = k
            arc_loop[i], arc_pos[i] = corner_loop[k], corner_arc[k]
    dist, cp, seg, t = pieces.set.closest(v)
    near = (dist < snap * h) & ~is_corner
    # two ends of one edge never snap to (nearly) the same point
    e = mesh.edges
    both = near[e[:, 0]] & near[e[:, 1]]
    close = both & (np.linalg.norm(cp[e[:, 0], :2] - cp[e[:, 1], :2], axis=1) < snap * h)
    if close.any():
        a, b = e[close, 0], e[close, 1]
        far = np.where(dist[a] >= dist[b], a, b)
        near[far] = False
    v[near] = cp[near]
    status[near] = ON
    arc_loop[near] = seg_loop[seg[near]]
    arc_pos[near] = seg_start[seg[near]] + t[near] * seg_len[seg[near]]
    stats["left_beside_walls"] = stats["moved_onto_corners"] = 0
    if snap > 0.0 and corner_pts.size:
        # a U line (the family held in planes) snapped onto a straight side at two vertices is
        # held in the side's plane: where it leaves the side again it keeps one of them there,
        # and where it is the side's own line its next vertex past a courtyard's corner takes
        # that corner
        corner_d = np.linalg.norm(mesh.vertices[:, :2] - v[:, :2], axis=1)
        taken = np.zeros(corner_pts.shape[0], bool)
        taken[corner_of[corner_of >= 0]] = True
        runs = wall_runs(
            mesh.families[0].polylines if mesh.families else (),
            outline,
            h,
            xy=mesh.vertices[:, :2],
            snapped=near | is_corner,
            snap_distance=np.where(is_corner, corner_d, dist),
            is_corner=is_corner,
            corner_taken=taken,
            arc_loop=arc_loop,
            arc_pos=arc_pos,
            was_inside=was_inside,
            near_loop=seg_loop[seg],
            near_arc=seg_start[seg] + t * seg_len[seg],
            margin=snap * h,
        )
        leave = runs.leave
        v[leave] = mesh.vertices[leave]
        status[leave] = np.where(was_inside[leave], IN, OUT)
        near[leave] = False
        is_corner[leave] = False
        corner_of[leave] = -1
        arc_loop[leave] = -1
        moved, onto = runs.to_corner, runs.corner
        v[moved] = corner_pts[onto]
        status[moved] = ON
        is_corner[moved] = True
        corner_of[moved] = onto
        arc_loop[moved], arc_pos[moved] = corner_loop[onto], corner_arc[onto]
        stats["left_beside_walls"] = int(leave.size)
        stats["moved_onto_corners"] = int(moved.size)
    stats["snapped_vertices"] = int(near.sum() + is_corner.sum())

    # 2. crossings of inside-outside edges (and the check of the others)
    e = mesh.edges
    se = status[e]
    mixed = ((se[:, 0] == IN) & (se[:, 1] == OUT)) | ((se[:, 0] == OUT) & (se[:, 1] == IN))
    reach = np.linalg.norm(v[e[:, 1], :2] - v[e[:, 0], :2], axis=1)
    d_end = np.minimum(dist[e[:, 0]], dist[e[:, 1]])
    check = (~mixed) & (se != ON).all(axis=1) & (d_end < reach)
    rows = np.flatnonzero(mixed | check)
    r, u, cseg, cw = _edge_crossings(v, e[rows], outline, pieces)
    edge_row = rows[r]
    cross_u = np.full(e.shape[0], np.nan)
    cross_arc = np.zeros(e.shape[0])
    cross_loop = -np.ones(e.shape[0], np.int64)
    count = np.bincount(edge_row, minlength=e.shape[0])
    for crossed in np.flatnonzero(check & (count > 0)):
        # a hole, or the outline turning back within the edge (a slit, a spike: its arc
        # between two crossings much longer than their distance); an edge that only cuts
        # across a convex corner or a bulge of the outline is no warning (its arc is at most
        # about 1.4 times the chord at a right angle)
        here = np.flatnonzero(edge_row == crossed)
        here = here[np.argsort(u[here])]  # the crossings along the edge
        loops = seg_loop[cseg[here]]
        arcs = seg_start[cseg[here]] + cw[here] * seg_len[cseg[here]]
        total = loop_total[loops]
        span = np.abs(np.diff(arcs)) % total[1:]
        span = np.minimum(span, total[1:] - span)
        chord = np.abs(np.diff(u[here])) * reach[crossed]
        # a hole within the edge (its loop no longer than 4 edges), or two loops crossed (a
        # strip between them narrower than the edge); an edge from the roof to the roof across
        # a courtyard's corner is neither (it was named a slit: the courtyard vault, 2 mm of
        # noise, P+90°)
        small_hole = np.any((loops != outline.outer) & (total <= 4.0 * reach[crossed]))
        if not (small_hole or np.any(loops[1:] != loops[:-1]) or np.any(span > 2.0 * chord)):
            continue
        p = 0.5 * (v[e[crossed, 0]] + v[e[crossed, 1]])
        warnings.append(
            TrimWarning(
                "narrow",
                f"the boundary has a slit, spike or hole narrower than an edge near "
                f"({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g}): the mesh bridges it",
                p,
            )
        )
    # an inside-outside edge takes the crossing nearest to its inside end
    from_in = se[edge_row, 0] == IN
    dist_in = np.where(from_in, u, 1.0 - u)
    sel = mixed[edge_row]
    order = np.lexsort((dist_in[sel], edge_row[sel]))
    er, uu = edge_row[sel][order], u[sel][order]
    sg, ww = cseg[sel][order], cw[sel][order]
    first = np.r_[True, er[1:] != er[:-1]] if er.size else np.zeros(0, bool)
    er, uu, sg, ww = er[first], uu[first], sg[first], ww[first]
    cross_u[er] = uu
    cross_loop[er] = seg_loop[sg]
    cross_arc[er] = seg_start[sg] + ww * seg_len[sg]
    missing = np.flatnonzero(mixed & np.isnan(cross_u))
    if missing.size:  # round-off at a vertex of the outline: bisect the inside test
        a, b = v[e[missing, 0]], v[e[missing, 1]]
        lo, hi = np.zeros(missing.size), np.ones(missing.size)
        a_in = status[e[missing, 0]] == IN
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            ins = outline.inside(a + mid[:, None] * (b - a))
            same = ins == a_in
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
        cross_u[missing] = 0.5 * (lo + hi)
        pts = a + cross_u[missing][:, None] * (b - a)
        _, _, sg, ww = pieces.set.closest(pts)
        cross_loop[missing] = seg_loop[sg]
        cross_arc[missing] = seg_start[sg] + ww * seg_len[sg]

    # 3. walk the faces: refs are vertex i, crossing n + edge, corner n + n_edges + k
    n_e = e.shape[0]
    c_base = n + n_e
    face_edges = mesh.face_edges
    # an edge between two boundary vertices that runs outside the design (two vertices snapped
    # onto the two walls of a hole's corner: the edge cuts across the corner) leaves it at one
    # end and comes back at the other, and the corners in between are inserted as for a cut
    both_on = np.flatnonzero((status[e[:, 0]] == ON) & (status[e[:, 1]] == ON))
    mid = 0.5 * (v[e[both_on, 0]] + v[e[both_on, 1]])
    off = pieces.set.closest(mid)[0] > 1e-3 * h
    leaves = np.zeros(e.shape[0], bool)
    leaves[both_on[off & ~outline.inside(mid)]] = True
    cut = np.flatnonzero(
        (status[faces] == OUT).any(axis=1)
        | (~np.isnan(cross_u[face_edges])).any(axis=1)
        | leaves[face_edges].any(axis=1)
    )
    keep_whole = np.ones(faces.shape[0], bool)
    keep_whole[cut] = False
    out_faces: list[list[int]] = [f.tolist() for f in faces[keep_whole]]
    # each face's width before the cut (a cut face much narrower than it is a sliver)
    widths = quad_widths(v, faces)
    out_widths: list[float] = widths[keep_whole].tolist()

    def arc_of(ref: int) -> tuple[int, float]:
        if ref < n:
            return int(arc_loop[ref]), float(arc_pos[ref])
        if ref < c_base:
            return int(cross_loop[ref - n]), float(cross_arc[ref - n])
        k = ref - c_base
        return int(corner_loop[k]), float(corner_arc[k])

    for fi in cut:
        f = faces[fi]
        fe = face_edges[fi]
        order4 = range(4) if ccw else range(3, -1, -1)
        # (only a face with no vertex outside has the corners an edge across a hole's corner
        # carves out inserted, below; elsewhere such an edge is an exit and an entry)
        inside_face = not (status[f] == OUT).any()
        items: list[list] = []  # [ref, tag] with tag 0 none, 1 exit, 2 entry
        for k in order4:
            a = int(f[k])
            if ccw:
                b = int(f[(k + 1) % 4])
                ed = int(fe[k])
            else:
                b = int(f[(k - 1) % 4])
                ed = int(fe[(k - 1) % 4])
            sa, sb = status[a], status[b]
            if sa != OUT:
                items.append([a, 0])
            if not np.isnan(cross_u[ed]):
                items.append([n + ed, 1 if sa == IN else 2])
            elif sa == ON and sb == OUT:
                items[-1][1] |= 1
            elif sa == OUT and sb == ON:
                items.append([b, 2])  # the ON vertex b opens the next side; tagged here
            elif leaves[ed]:
                items[-1][1] |= 1
                items.append([b, 2])
        # drop the duplicate ON entries (b was appended twice: here and as the next a)
        dedup: list[list] = []
        for it in items:
            if dedup and dedup[-1][0] == it[0]:
                dedup[-1][1] |= it[1]
            else:
                dedup.append(it)
        if len(dedup) > 1 and dedup[0][0] == dedup[-1][0]:
            dedup[0][1] |= dedup[-1][1]
            dedup.pop()
        # a boundary vertex where the face comes in from outside and leaves again at once only
        # touches the design there (both its edges run outside: a grid point in a courtyard
        # snapped onto one wall, its face reaching the other wall past the corner); kept, the
        # face would run along the boundary from it and back (two faces round the corner both
        # ways: the courtyard's Airy surface with 2 mm of noise)
        dedup = [it for it in dedup if not (it[1] == 3 and it[0] < n and not is_corner[it[0]])]
        if not dedup:
            continue
        poly: list[int] = []
        m_it = len(dedup)
        for idx, (ref, tag) in enumerate(dedup):
            poly.append(ref)
            if not tag & 1:
                continue
            # the next entry along the face: the boundary runs from here to there
            nxt = next(
                (
                    dedup[(idx + j) % m_it]
                    for j in range(1, m_it + 1)
                    if dedup[(idx + j) % m_it][1] & 2
                ),
                None,
            )
            if nxt is None or corner_pts.size == 0:
                continue
            la, sa_ = arc_of(ref)
            lb, sb_ = arc_of(nxt[0])
            if la < 0 or la != lb:
                continue
            total = loop_total[la]
            span = (sb_ - sa_) % total
            # the boundary inside a face is no longer than the face's rim, unless it turns
            # back on itself in there (a spike or a slit)
            rim_length = float(
                np.linalg.norm(np.diff(v[np.r_[f, f[:1]], :2], axis=0), axis=1).sum()
            )
            if span > rim_length:
                p = v[f].mean(axis=0)
                warnings.append(
                    TrimWarning(
                        "narrow",
                        "the boundary runs far inside one face near "
                        f"({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g}) (a spike or slit narrower than "
                        "an edge): its corners there are cut off",
                        p,
                    )
                )
                continue
            ks = np.flatnonzero(corner_loop == la)
            rel = (corner_arc[ks] - sa_) % total
            tol = 1e-9 * max(total, 1.0)
            inner = ks[(rel > tol) & (rel < span - tol)]
            if inside_face and inner.size and ref < n and nxt[0] < n:
                # an edge across a hole's corner: the corner carves the hole out of the face
                # (it lies on the face's side of the edge); where the outline only bulges
                # out past the edge (a ragged one), the face beyond it has that part
                side = _turn(v[ref, :2], v[nxt[0], :2], corner_pts[inner, :2], 1.0 if ccw else -1.0)
                if not (side > 0).all():
                    continue
            for k in inner[np.argsort(((corner_arc[inner] - sa_) % total))]:
                poly.append(c_base + int(k))
        if not ccw:
            poly = poly[::-1]
        if len(poly) >= 3:
            out_faces.append(poly)
            out_widths.append(float(widths[fi]))
    # a whole hole inside one face (no edge crosses it): the face covers it
    for k, lp in enumerate(outline.loops):
        if k == outline.outer:
            continue
        if not ((cross_loop == k).any() or (arc_loop == k).any()):
            p = lp.mean(axis=0)
            warnings.append(
                TrimWarning(
                    "hole",
                    f"a hole smaller than a face near ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g}) is "
                    "covered by the mesh",
                    p,
                )
            )

    # positions of every ref used
    used = (
        np.unique(np.concatenate([np.asarray(fc, np.int64) for fc in out_faces]))
        if out_faces
        else np.zeros(0, np.int64)
    )
    if used.size == 0:
        raise SolverError(
            "the mesh does not reach into the design's outline: nothing is left after trimming"
        )
    pos = np.zeros((used.size, 3))
    kind = np.zeros(used.size, np.int64)  # 0 vertex, 1 cut point, 2 corner
    vv = used < n
    pos[vv] = v[used[vv]]
    cc = (used >= n) & (used < c_base)
    ed = used[cc] - n
    a, b = v[e[ed, 0]], v[e[ed, 1]]
    pos[cc] = a + cross_u[ed][:, None] * (b - a)
    kind[cc] = 1
    kk = used >= c_base
    pos[kk] = corner_pts[used[kk] - c_base]
    kind[kk] = 2
    on_rim = np.zeros(used.size, bool)
    on_rim[vv] = status[used[vv]] == ON
    on_rim[~vv] = True
    corner = np.zeros(used.size, bool)
    corner[vv] = is_corner[used[vv]]
    corner[kk] = True
    new_id = -np.ones(c_base + corner_pts.shape[0], np.int64)
    new_id[used] = np.arange(used.size)
    faces_new = [new_id[np.asarray(fc, np.int64)] for fc in out_faces]

    # 4. collapse short rim edges, then merge slivers
    parent = np.arange(used.size)

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    rank = np.where(corner, 2, np.where(kind == 0, 1, 0))
    which = -np.ones(used.size, np.int64)  # the plan corner a vertex is
    which[vv] = corner_of[used[vv]]
    which[kk] = used[kk] - c_base
    # a corner inserted by a face's walk that a vertex was also snapped onto (the face that held
    # the corner before the snap does not have that vertex) is that vertex
    snapped_to = -np.ones(corner_pts.shape[0], np.int64)
    snapped_to[which[vv][which[vv] >= 0]] = np.flatnonzero(vv)[which[vv] >= 0]
    twin = snapped_to[which[kk]] if kk.any() else np.zeros(0, np.int64)
    parent[np.flatnonzero(kk)[twin >= 0]] = twin[twin >= 0]
    collapsed = 0
    for fc in faces_new:
        for a_, b_ in zip(fc, np.roll(fc, -1), strict=True):
            if not (on_rim[a_] and on_rim[b_]):
                continue
            ra, rb = find(int(a_)), find(int(b_))
            if ra == rb or np.linalg.norm(pos[ra] - pos[rb]) >= snap * h:
                continue
            if corner[ra] and corner[rb]:
                continue
            keep, drop = (ra, rb) if rank[ra] >= rank[rb] else (rb, ra)
            parent[drop] = keep
            collapsed += 1
    root = np.array([find(i) for i in range(used.size)])
    merged_faces = []
    merged_widths = []
    for fc, width in zip(faces_new, out_widths, strict=True):
        g = root[fc]
        g = g[np.r_[True, g[1:] != g[:-1]]]
        if g.size > 1 and g[0] == g[-1]:
            g = g[:-1]
        if g.size >= 3 and np.unique(g).size == g.size:
            merged_faces.append(g)
            merged_widths.append(width)
    stats["collapsed_rim_edges"] = collapsed
    # a face with every vertex on the boundary that turns the other way in plan lies outside
    # the design: a grid point in a hole snapped onto its wall beside the hole's corner (seen
    # at a courtyard's corner, a triangle of the corner, a wall point and the snapped point);
    # it goes before the slivers are merged (merged, it would turn its neighbour over)
    stays = _not_turned_over_outside(merged_faces, pos, on_rim, outline, ccw)
    merged_faces = [fc for fc, k in zip(merged_faces, stays, strict=True) if k]
    merged_widths = [w for w, k in zip(merged_widths, stays, strict=True) if k]
    stats["dropped_outside_faces"] = len(stays) - int(sum(stays))
    merged_faces, n_slivers, n_dropped = merge_slivers(
        merged_faces, pos, sliver * h * h, widths=np.asarray(merged_widths), thin=thin
    )
    stats["merged_slivers"] = n_slivers
    stats["dropped_slivers"] = n_dropped

    # 5. the gaps between the mesh's own rim and the outline
    arc_l = -np.ones(used.size, np.int64)
    arc_p = np.zeros(used.size)
    arc_l[vv], arc_p[vv] = arc_loop[used[vv]], arc_pos[used[vv]]
    arc_l[cc], arc_p[cc] = cross_loop[ed], cross_arc[ed]
    arc_l[kk], arc_p[kk] = corner_loop[which[kk]], corner_arc[which[kk]]
    rim = _Rim(pos, on_rim, arc_l, arc_p, which)
    merged_faces, added, n_gaps, n_fill = _fill_gaps(
        merged_faces, rim, corner_pts, corner_loop, corner_arc, loop_total, ccw
    )
    stats["filled_gaps"] = n_gaps
    stats["fill_triangles"] = n_fill
    if added.size:
        extra = used.size + np.arange(added.size)
        pos = np.vstack([pos, corner_pts[added]])
        on_rim = np.r_[on_rim, np.ones(added.size, bool)]
        corner = np.r_[corner, np.ones(added.size, bool)]
        kind = np.r_[kind, np.full(added.size, 2, np.int64)]
        root = np.r_[root, extra]
        used = np.r_[used, c_base + added]

    # compact: only vertices that a face uses
    if not merged_faces:
        raise SolverError("nothing is left of the mesh after trimming it to the design's outline")
    alive = np.unique(np.concatenate(merged_faces))
    final = -np.ones(used.size, np.int64)
    final[alive] = np.arange(alive.size)
    quads: list[np.ndarray] = []
    polys: list[np.ndarray] = []
    for g in merged_faces:
        (quads if g.size == 4 else polys).append(final[g])
    ref_final = -np.ones(c_base + corner_pts.shape[0], np.int64)
    ref_final[used] = final[root]
    families = _clip_families(mesh, status, cross_u, ref_final, n, e)
    try:
        tmesh = QuadMesh(
            pos[alive],
            np.asarray(quads, np.int64).reshape(-1, 4),
            polygons=polys,
            families=families,
        )
    except InputError as exc:
        # the cut's own faces, not the user's input (seen once: a courtyard's Airy surface
        # with 2 mm of noise, two cut faces walking round a corner of the courtyard both ways)
        raise SolverError(
            f"cutting the mesh to the design's boundary made overlapping faces ({exc}); "
            "try another number of planes or --no-trim"
        ) from None
    bverts = np.flatnonzero(on_rim[alive])
    sizes = np.bincount([p.size for p in polys], minlength=9) if polys else np.zeros(9, np.int64)
    stats.update(
        {
            "quads": len(quads),
            "polygons": len(polys),
            "triangles": int(sizes[3]),
            "pentagons": int(sizes[5]),
            "other_polygons": int(sizes[6:].sum()),
            "cut_faces": int(cut.size),
        }
    )
    return TrimResult(
        mesh=tmesh,
        boundary_vertices=bverts,
        corner_vertices=np.flatnonzero(corner[alive]),
        cut_vertices=np.flatnonzero((kind[alive] != 0)),
        warnings=tuple(warnings),
        stats=stats,
    )


@dataclass(frozen=True)
class _Rim:
    """Per vertex of the cut mesh: plan position, on the outline, where along it (loop, arc
    length; -1 off it) and which plan corner it is (-1 none)."""

    pos: np.ndarray
    on: np.ndarray
    loop: np.ndarray
    arc: np.ndarray
    corner: np.ndarray


def _boundary_loops(faces: list[np.ndarray]) -> list[list[int]]:
    """The mesh's boundary loops, each along its half-edges (the faces on the same side)."""
    half = {(int(a), int(b)) for f in faces for a, b in zip(f, np.roll(f, -1), strict=True)}
    nxt: dict[int, int] = {}
    pinched = set()
    for a, b in half:
        if (b, a) not in half:
            if a in nxt:
                pinched.add(a)
            nxt[a] = b
    loops: list[list[int]] = []
    seen: set[int] = set()
    for start in nxt:
        if start in seen:
            continue
        loop: list[int] = []
        x = start
        while x not in seen and x in nxt and len(loop) <= len(nxt):
            seen.add(x)
            loop.append(x)
            x = nxt[x]
        if x == start and not pinched.intersection(loop):
            loops.append(loop)
    return loops


def _turn(o, a, q: np.ndarray, sign: float) -> np.ndarray:
    """``sign`` times the turn from o -> a to o -> q in plan, for each point of ``q`` (k, 2)."""
    return sign * ((a[0] - o[0]) * (q[:, 1] - o[1]) - (a[1] - o[1]) * (q[:, 0] - o[0]))


def _ear_clip(p: np.ndarray, sign: float) -> list[tuple[int, int, int]] | None:
    """Triangles of a simple plan polygon ``p`` (m, 2) turning the way ``sign`` says, each
    time the ear with the largest smallest angle; None when the polygon is not simple."""
    idx = list(range(p.shape[0]))
    tris: list[tuple[int, int, int]] = []

    while len(idx) > 3:
        best, best_q = -1, -1.0
        m = len(idx)
        for k in range(m):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % m]
            a, b, c = p[i0], p[i1], p[i2]
            twice = float(_turn(a, b, c[None], sign)[0])  # twice the triangle's area
            if twice <= 1e-12 * max(float(np.ptp(p, axis=0).max()) ** 2, 1e-300):
                continue
            q = p[[j for j in idx if j not in (i0, i1, i2)]]
            if (
                q.size
                and (
                    (_turn(a, b, q, sign) >= 0)
                    & (_turn(b, c, q, sign) >= 0)
                    & (_turn(c, a, q, sign) >= 0)
                ).any()
            ):
                continue  # another vertex of the polygon in the ear
            # the smallest angle's sine: twice the area over the two longest sides
            s2 = np.sort(np.linalg.norm(np.array([b - a, c - b, a - c]), axis=1))
            quality = twice / max(s2[1] * s2[2], 1e-300)
            if quality > best_q:
                best, best_q = k, quality
        if best < 0:
            return None
        tris.append((idx[best - 1], idx[best], idx[(best + 1) % m]))
        idx.pop(best)
    a, b, c = (p[i] for i in idx)
    if _turn(a, b, c[None], sign)[0] <= 0:
        return None
    tris.append((idx[0], idx[1], idx[2]))
    return tris


def _fill_gaps(faces, rim: _Rim, corner_pts, corner_loop, corner_arc, loop_total, ccw: bool):
    """Step 5 of the module notes: (faces with the fill triangles, the plan corners added as
    new vertices (numbered after ``rim``'s), gaps filled, triangles added)."""
    n0 = rim.pos.shape[0]
    if not faces:
        return faces, np.zeros(0, np.int64), 0, 0
    alive = np.zeros(n0, bool)
    alive[np.concatenate(faces)] = True
    have = set(rim.corner[alive & (rim.corner >= 0)].tolist())
    sign = 1.0 if ccw else -1.0
    added: list[int] = []
    new_faces: list[np.ndarray] = []
    gaps = 0
    on_alive = alive & rim.on & (rim.loop >= 0)

    def along(loop: int, s_from: float, s) -> np.ndarray:
        """How far along the outline arc positions ``s`` lie from ``s_from``, the way the
        mesh runs along it (forward if ccw)."""
        return ((np.asarray(s) - s_from) * sign) % loop_total[loop]

    def between(loop: int, s_from: float, s_to: float, ids: np.ndarray) -> np.ndarray:
        """Which of the arc positions ``ids`` lie strictly inside the arc from s_from to s_to."""
        tol = 1e-9 * max(loop_total[loop], 1.0)
        rel = along(loop, s_from, ids)
        return (rel > tol) & (rel < along(loop, s_from, s_to) - tol)

    # the vertices on each loop of the outline
    on_loop = {int(k): np.flatnonzero(on_alive & (rim.loop == k)) for k in np.unique(rim.loop)}

    for loop in _boundary_loops(faces):
        lp = np.asarray(loop, np.int64)
        on = on_alive[lp]
        if on.sum() < 1 or on.all() and len(have) == corner_pts.shape[0]:
            continue
        start = int(np.flatnonzero(on)[0])
        lp = np.roll(lp, -start)
        on = np.roll(on, -start)
        heads = np.flatnonzero(on)
        for h_i, k in enumerate(heads):
            k_next = heads[(h_i + 1) % heads.size]
            a, b = int(lp[k]), int(lp[k_next])
            chain = lp[k + 1 : k_next] if k_next > k else lp[k + 1 :]
            la, lb = int(rim.loop[a]), int(rim.loop[b])
            if la != lb or a == b:
                continue
            ks = np.flatnonzero(corner_loop == la)
            ks = ks[between(la, rim.arc[a], rim.arc[b], corner_arc[ks])]
            ks = np.array([c for c in ks if c not in have], np.int64)
            if chain.size == 0 and ks.size == 0:
                continue
            # no other vertex of the mesh on the outline between a and b
            others = on_loop[la][(on_loop[la] != a) & (on_loop[la] != b)]
            if between(la, rim.arc[a], rim.arc[b], rim.arc[others]).any():
                continue
            ks = ks[np.argsort(along(la, rim.arc[a], corner_arc[ks]))]
            ring = np.r_[a, n0 + len(added) + np.arange(ks.size), b, chain[::-1]].astype(np.int64)
            p = np.vstack([rim.pos[[a]], corner_pts[ks], rim.pos[[b]], rim.pos[chain[::-1]]])[:, :2]
            tris = _ear_clip(p, sign)
            if tris is None:
                continue
            added.extend(int(c) for c in ks)
            have.update(int(c) for c in ks)
            new_faces.extend(ring[list(t)] for t in tris)
            gaps += 1
    return faces + new_faces, np.asarray(added, np.int64), gaps, len(new_faces)


def _not_turned_over_outside(faces, pos, on_rim, outline: Outline, ccw: bool) -> list[bool]:
    """Per face, False where its vertices all lie on the rim, its top view turns against the
    mesh's (``ccw``) and its middle lies outside the design."""
    sign = 1.0 if ccw else -1.0
    keep = []
    for fc in faces:
        p = pos[fc, :2]
        keep.append(
            not (
                on_rim[fc].all()
                and sign * signed_area(p) < 0
                and not outline.inside(p.mean(0)[None])[0]
            )
        )
    return keep


def _clip_families(mesh: QuadMesh, status, cross_u, ref_final, n: int, edges) -> tuple:
    """The U- and V-lines cut to the outline: pieces from boundary to boundary, same index."""
    key_of = edges[:, 0] * n + edges[:, 1]
    order = np.argsort(key_of)
    sorted_keys = key_of[order]

    def edge_ids(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        k = lo * n + hi
        i = np.searchsorted(sorted_keys, k)
        return order[np.clip(i, 0, order.size - 1)]

    out = []
    for fam in mesh.families:
        polys: list[Polyline] = []
        for pl in fam.polylines:
            vs = np.asarray(pl.vertices, np.int64)
            if pl.closed:
                vs = np.r_[vs, vs[:1]]
            eids = edge_ids(vs[:-1], vs[1:]) if vs.size > 1 else np.zeros(0, np.int64)
            pieces: list[list[int]] = []
            cur: list[int] = []
            for i, a in enumerate(vs):
                if status[a] != OUT:
                    cur.append(int(ref_final[a]))
                if i == vs.size - 1:
                    break
                ed = int(eids[i])
                b = vs[i + 1]
                if not np.isnan(cross_u[ed]):
                    if status[a] != OUT:
                        cur.append(int(ref_final[n + ed]))
                        pieces.append(cur)
                        cur = []
                    else:
                        cur = [int(ref_final[n + ed])]
                elif status[a] != OUT and status[b] == OUT:
                    pieces.append(cur)
                    cur = []
            pieces.append(cur)
            for piece in pieces:
                run = [x for x in piece if x >= 0]
                # split where a vertex was removed, drop repeats from collapsed rim edges
                clean: list[int] = []
                for x in run:
                    if not clean or clean[-1] != x:
                        clean.append(x)
                if len(clean) >= 2:
                    polys.append(Polyline(np.asarray(clean, np.int64), False, int(pl.index)))
        out.append(PolylineFamily(fam.name, tuple(polys)))
    return out[0], out[1]
