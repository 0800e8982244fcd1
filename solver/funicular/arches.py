"""PP+F with vertical planes in both families, solved directly: a grid of straight arches.

With both families in vertical planes the top view of a PP+F mesh is a net of straight
lines.  At a free vertex where a U line and a V line cross, horizontal equilibrium (Eq. 3)
splits along the two lines: the horizontal thrust ``H = w · ℓ`` (force density times the
edge's plan length ℓ) is the same on both sides, so it is constant along every line between
supports.  Then the plan is fixed by the lines alone, and with a thrust per line the force
densities are ``w = H / ℓ`` and the heights solve the vertical equilibrium, a linear system
with a weighted graph Laplacian (positive definite for positive thrusts, so every edge is in
compression and the vault stands above its supports).

On a design supported along its walls, every V beam (a run of a V polyline between two
supports) ends at supports on the walls; a support on a U plane is where that plane meets
the wall.  So the lines follow from the P+F result:

- the U lines are its U planes;
- each V beam's line passes through its end supports on U planes; an end support on no U
  plane slides along the wall to where the beam's line (fitted through the beam's P+F
  vertices and its pinned end) meets it;
- every free vertex moves to where its U line and its beam's line cross;
- each line's thrust is the median of ``w · ℓ`` over its P+F edges;
- the heights solve the vertical equilibrium under the area load, the loads recomputed from
  the new areas until they settle.

The result is exact by construction: both families planar to rounding, equilibrium to the
linear solve, all compression.  It exists when the straightened net is a valid mesh: no face
of the plan turns over or shrinks to a sliver.  That fails where a V polyline of the P+F
mesh bends strongly in plan or runs within a sliver of a straight wall; then
:func:`straight_arches` says where and the optimiser's route is taken instead.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from solver.core.mesh import QuadMesh
from solver.core.problem import PlaneConstraint
from solver.funicular.walls import plan_areas

__all__ = ["ArchGrid", "cut_arches", "straight_arches"]

# a face of the straightened plan must keep this share of its P+F plan area (and its sign)
MIN_AREA_RATIO = 0.2
# load iterations: the area load follows the heights
LOAD_ITERATIONS = 30


@dataclasses.dataclass(frozen=True)
class ArchGrid:
    """A PP+F mesh solved as straight arches (see the module docstring).

    ``planes`` are the U planes and the V beams with their vertical planes (``normals``,
    ``offsets``: n · x = o); ``thrusts`` the horizontal thrust of each line (U planes first,
    then the beams); ``forces`` the force densities per ``mesh.edges``; ``loads`` the vertex
    loads at the final shape.
    """

    mesh: QuadMesh
    forces: np.ndarray
    loads: np.ndarray
    planes: tuple[PlaneConstraint, ...]
    normals: np.ndarray
    offsets: np.ndarray
    thrusts: np.ndarray
    load_iterations: int
    trimming: dict | None = None  # the cut's counts (arches cut to the walls)


def straight_arches(
    mesh: QuadMesh,
    forces,
    supports,
    u_planes: tuple[PlaneConstraint, ...],
    u_normals,
    u_offsets,
    beams: tuple[PlaneConstraint, ...],
    *,
    outline,
    area_load: float,
    plan_load: bool = False,
    design=None,
) -> ArchGrid | str:
    """The PP+F mesh of a P+F result on its walls as a grid of straight arches, or why there
    is none (a sentence naming the place).  ``forces`` are the P+F force densities per
    ``mesh.edges``; ``beams`` the V beams (:func:`solver.funicular.pp.beam_constraints`);
    ``outline`` the design's walls (:class:`solver.pq.outline.Outline`, None: no walls).  With
    ``design``
    (its surface) the thrusts start from the P+F medians and are fitted to its heights."""
    v = np.asarray(mesh.vertices, np.float64)
    n = v.shape[0]
    plan = v[:, :2].copy()
    edges = np.asarray(mesh.edges, np.int64)
    w0 = np.asarray(forces, np.float64)
    support = np.zeros(n, bool)
    support[np.asarray(supports, np.int64)] = True
    un = np.asarray(u_normals, np.float64).reshape(-1, 3)
    uo = np.asarray(u_offsets, np.float64).reshape(-1)
    if un.shape[0] != len(u_planes) or np.any(np.abs(un[:, 2]) > 1e-9):
        return "the U planes are not all vertical"
    if outline is None:
        return "the design is not supported along walls with an outline in plan"
    scale = np.linalg.norm(un[:, :2], axis=1)
    un2, uo2 = un[:, :2] / scale[:, None], uo / scale
    uline = -np.ones(n, np.int64)
    for k, pc in enumerate(u_planes):
        idx = np.asarray(pc.vertices, np.int64)
        if np.any(uline[idx] >= 0):
            return "a vertex lies on two U planes"
        uline[idx] = k
    vline = -np.ones(n, np.int64)
    for k, b in enumerate(beams):
        inner = np.asarray(b.vertices, np.int64)[1:-1]
        if np.any(vline[inner] >= 0):
            return "a vertex lies on two V beams"
        vline[inner] = k
    free = np.flatnonzero(~support)
    lost = free[(uline[free] < 0) | (vline[free] < 0)]
    if lost.size:
        where = np.round(v[lost[0], :2], 2).tolist()
        return f"{lost.size} free vertices are not on one U line and one V beam (one at {where})"
    diag = float(np.linalg.norm(np.ptp(v, axis=0)))
    # a support that ends a U line goes onto its plane exactly, along its wall: P+F leaves it
    # off the plane by its tolerance (measured: δ_P 4e-9 on the L vault at 36 planes)
    ends_u = np.flatnonzero(support & (uline >= 0))
    if ends_u.size:
        k_u = uline[ends_u]
        on = outline.onto(
            v[ends_u],
            normals=np.c_[un2[k_u], np.zeros(k_u.size)],
            offsets=uo2[k_u],
            reach=0.1 * diag,
        )
        meets = (np.abs(np.einsum("ij,ij->i", on[:, :2], un2[k_u]) - uo2[k_u]) <= 1e-9 * diag) & (
            np.linalg.norm(on - v[ends_u], axis=1) <= 1e-3 * diag
        )
        v = v.copy()
        plan[ends_u[meets]] = on[meets, :2]
        v[ends_u[meets]] = on[meets]
    # the beams' lines
    vn2 = np.zeros((len(beams), 2))
    vo2 = np.zeros(len(beams))
    slide: dict[int, int] = {}  # an end support on no U plane -> its beam
    for k, b in enumerate(beams):
        idx = np.asarray(b.vertices, np.int64)
        ends = [i for i in (idx[0], idx[-1]) if support[i] and uline[i] >= 0]
        if len(ends) == 2:
            d = plan[ends[1]] - plan[ends[0]]
            origin = plan[ends[0]]
        else:
            pts = plan[idx]
            origin = plan[ends[0]] if ends else pts.mean(axis=0)
            _, _, vt = np.linalg.svd(pts - origin, full_matrices=False)
            d = vt[0]
        length = float(np.linalg.norm(d))
        if length < 1e-9 * diag:
            return f"the V beam at {np.round(origin, 2).tolist()} starts and ends at one point"
        nrm = np.array([-d[1], d[0]]) / length
        vn2[k], vo2[k] = nrm, float(nrm @ origin)
        for i in (idx[0], idx[-1]):
            if support[i] and uline[i] < 0:
                if int(i) in slide:
                    return "a support ends two V beams on no U plane"
                slide[int(i)] = k
    if slide:
        slid = np.fromiter(slide, np.int64)
        beam = np.fromiter(slide.values(), np.int64)
        on = outline.onto(
            v[slid],
            normals=np.c_[vn2[beam], np.zeros(beam.size)],
            offsets=vo2[beam],
            reach=0.1 * diag,
        )
        off = np.abs(np.einsum("ij,ij->i", on[:, :2], vn2[beam]) - vo2[beam])
        if np.any(off > 1e-9 * diag):
            i = slid[int(np.argmax(off))]
            return f"the V beam ending at {np.round(plan[i], 2).tolist()} does not meet the wall"
        plan[slid] = on[:, :2]
        v = v.copy()
        v[slid, 2] = on[:, 2]  # a support that slides along the wall takes its height there
    a = np.stack([un2[uline[free]], vn2[vline[free]]], axis=1)
    rhs = np.stack([uo2[uline[free]], vo2[vline[free]]], axis=1)
    det = np.linalg.det(a)
    if np.any(np.abs(det) < 1e-3):
        i = free[int(np.argmin(np.abs(det)))]
        return f"a V beam runs along its U line at {np.round(v[i, :2], 2).tolist()}"
    plan[free] = np.linalg.solve(a, rhs[..., None])[..., 0]
    faces = np.asarray(mesh.faces, np.int64)
    a0, a1 = plan_areas(mesh, v[:, :2])[: mesh.n_faces], plan_areas(mesh, plan)[: mesh.n_faces]
    ratio = np.divide(a1, a0, out=np.zeros_like(a1), where=np.abs(a0) > 0)
    bad = np.flatnonzero(ratio < MIN_AREA_RATIO)
    if bad.size:
        centre = plan[faces[bad[0]]].mean(axis=0)
        what = "turns over" if ratio[bad[0]] < 0 else "shrinks to a sliver"
        return (
            f"straightened, {bad.size} faces of the plan are not valid (one {what} at "
            f"{np.round(centre, 2).tolist()}, where a V polyline of P+F bends or runs beside "
            "a wall)"
        )
    # one line per edge: a U line, or a beam (its consecutive vertices)
    line = -np.ones(edges.shape[0], np.int64)
    same_u = (uline[edges[:, 0]] == uline[edges[:, 1]]) & (uline[edges[:, 0]] >= 0)
    line[same_u] = uline[edges[same_u, 0]]
    nu = len(u_planes)
    on_beam = _run_edges(edges, n, [b.vertices for b in beams], first=nu)
    line = np.where(line < 0, on_beam, line)
    active = ~(support[edges[:, 0]] & support[edges[:, 1]])
    if np.any(active & (line < 0)):
        i = edges[np.flatnonzero(active & (line < 0))[0], 0]
        return f"an edge at {np.round(v[i, :2], 2).tolist()} is on no U line and no V beam"
    d0 = v[edges[:, 1], :2] - v[edges[:, 0], :2]
    d1 = plan[edges[:, 1]] - plan[edges[:, 0]]
    ell0 = np.linalg.norm(d0, axis=1)
    ell = np.linalg.norm(d1, axis=1)
    # a vertex may not pass its neighbour on a line (a free vertex beyond the wall's support)
    flipped = active & ((np.einsum("ij,ij->i", d0, d1) <= 0) | (ell < MIN_AREA_RATIO * ell0))
    if flipped.any():
        i = edges[np.flatnonzero(flipped)[0], 0]
        return (
            f"straightened, {int(flipped.sum())} edges turn over or shrink (one at "
            f"{np.round(plan[i], 2).tolist()}, where a V polyline of P+F bends or meets a "
            "wall at a grazing angle)"
        )
    n_lines = nu + len(beams)
    thrusts = np.zeros(n_lines)
    h = w0 * ell0
    for k in range(n_lines):
        sel = (line == k) & active
        if sel.any():
            thrusts[k] = float(np.median(h[sel]))
    used = np.unique(line[active])
    sign = np.sign(np.median(thrusts[used]))
    if sign == 0 or np.any(np.sign(thrusts[used]) != sign):
        return "the P+F thrusts change sign along the lines (not all compression or tension)"
    start = np.c_[plan, v[:, 2]]

    def solve(th):
        w = np.where(active & (line >= 0), th[np.maximum(line, 0)], 0.0)
        w = np.divide(w, ell, out=np.zeros_like(w), where=ell > 0)
        w[~active] = w0[~active]  # between two supports: carries nothing to a free vertex, kept
        return w, _heights(mesh, start, w, active, support, area_load, plan_load)

    z_design = None
    if design is not None:  # the thrusts fitted to the design's heights
        from solver.pq.extension import plan_heights

        _, z_design = plan_heights(design, plan[free])
    fitted = _fit_thrusts(thrusts, solve, z_design, free, edges, line, active, ell)
    if isinstance(fitted, str):
        return fitted
    thrusts, w, (new, loads, done) = fitted
    normals = np.zeros((n_lines, 3))
    normals[:nu, :2] = un2
    normals[nu:, :2] = vn2
    offsets = np.r_[uo2, vo2]
    planes = tuple(u_planes) + tuple(
        dataclasses.replace(b, orientation="vertical", normal=normals[nu + k], offset=vo2[k])
        for k, b in enumerate(beams)
    )
    return ArchGrid(
        mesh=new,
        forces=w,
        loads=loads,
        planes=planes,
        normals=normals,
        offsets=offsets,
        thrusts=thrusts,
        load_iterations=done,
    )


def _laplacian(n: int, edges: np.ndarray, w: np.ndarray) -> sp.csr_matrix:
    """The weighted graph Laplacian L z = Σ_j w_ij (z_i − z_j)."""
    rows = np.r_[edges[:, 0], edges[:, 1]]
    cols = np.r_[edges[:, 1], edges[:, 0]]
    adj = sp.coo_matrix((np.r_[w, w], (rows, cols)), shape=(n, n)).tocsr()
    return (sp.diags(np.asarray(adj.sum(axis=1)).ravel()) - adj).tocsr()


def _run_edges(edges: np.ndarray, n: int, runs, first: int = 0) -> np.ndarray:
    """For each edge, the index (from ``first``) of the run of vertices it joins two
    consecutive vertices of, or −1."""
    key = np.minimum(edges[:, 0], edges[:, 1]) * n + np.maximum(edges[:, 0], edges[:, 1])
    runs = [np.asarray(r, np.int64) for r in runs]
    pair = [np.minimum(r[:-1], r[1:]) * n + np.maximum(r[:-1], r[1:]) for r in runs]
    if not pair or not sum(p.size for p in pair):
        return -np.ones(edges.shape[0], np.int64)
    owner = np.repeat(np.arange(len(pair)) + first, [p.size for p in pair])
    keys = np.concatenate(pair)
    order = np.argsort(keys)
    pos = np.clip(np.searchsorted(keys[order], key), 0, keys.size - 1)
    return np.where(keys[order][pos] == key, owner[order][pos], -1)


def _heights(mesh: QuadMesh, start, w, active, support, area_load: float, plan_load: bool):
    """(mesh, loads, load updates) with the free vertices' heights in vertical equilibrium,
    Σ_j w_ij (z_i − z_j) = p_i, the plan of ``start`` kept, the supports' heights kept and the
    area load following the heights; or why not."""
    v = np.asarray(start, np.float64)
    n = v.shape[0]
    edges = np.asarray(mesh.edges, np.int64)
    diag = float(np.linalg.norm(np.ptp(v, axis=0)))
    free = np.flatnonzero(~support)
    held = np.flatnonzero(support)
    lap = _laplacian(n, edges, np.where(active, w, 0.0))
    k_ff = lap[free][:, free].tocsc()
    k_fs = lap[free][:, held]
    try:
        lu = spla.splu(k_ff)
    except RuntimeError:
        return "the vertical equilibrium of the net of arches is singular"
    z = v[:, 2].copy()
    new = mesh.with_vertices(v)
    loads = area_load * new.vertex_areas(plan=plan_load)
    done = 0
    while done < LOAD_ITERATIONS:
        done += 1
        z_f = lu.solve(loads[free] - k_fs @ z[held])
        step = float(np.abs(z_f - z[free]).max(initial=0.0))
        z[free] = z_f
        new = mesh.with_vertices(np.c_[v[:, :2], z])
        loads = area_load * new.vertex_areas(plan=plan_load)
        if plan_load or step <= 1e-12 * diag:
            break
    z[free] = lu.solve(loads[free] - k_fs @ z[held])  # balanced under the final loads exactly
    return mesh.with_vertices(np.c_[v[:, :2], z]), loads, done


# thrust fitting to the design: Gauss–Newton steps on the logarithms of the thrusts
FIT_ITERATIONS = 12
# V line offsets tried (fractions of a spacing) for the one whose nodes keep off the walls
SHIFTS = 16


def _line_grid(u_normals, u_offsets, h_v: float, outline, shift: float):
    """The plan grid of the U lines n_i·x = o_i (unit plan normals, nearly parallel) and the V
    lines at right angles to their mean (spacing ``h_v``, offset ``shift`` of a spacing), one
    line past the outline on every side: (points (nu, nv, 2), U normals (nu, 2), U offsets,
    V offsets, V normal)."""
    un = np.asarray(u_normals, np.float64)
    uo = np.asarray(u_offsets, np.float64)
    order = np.argsort(uo)
    un, uo = un[order], uo[order]
    mean = un.mean(axis=0)
    mean /= np.linalg.norm(mean)
    n_v = np.array([-mean[1], mean[0]])
    pts = np.concatenate(outline.loops)[:, :2]
    sv = pts @ n_v
    gap_lo = uo[1] - uo[0] if uo.size > 1 else h_v
    gap_hi = uo[-1] - uo[-2] if uo.size > 1 else h_v
    # further U lines past the outline, parallel to the end ones
    lo_n = int(max(0.0, np.ceil(((pts @ un[0]).min() - uo[0]) / -gap_lo + 1e-12))) + 1
    hi_n = int(max(0.0, np.ceil(((pts @ un[-1]).max() - uo[-1]) / gap_hi + 1e-12))) + 1
    lo = uo[0] - gap_lo * np.arange(lo_n, 0, -1)
    hi = uo[-1] + gap_hi * np.arange(1, hi_n + 1)
    un = np.r_[np.repeat(un[:1], lo_n, 0), un, np.repeat(un[-1:], hi_n, 0)]
    uo = np.r_[lo, uo, hi]
    first = (np.floor(sv.min() / h_v) - 1.0 + shift) * h_v
    vo = first + h_v * np.arange(int(np.ceil((sv.max() - first) / h_v)) + 2)
    # node (i, j): n_i · p = o_i and n_v · p = vo_j
    a = np.stack([un, np.repeat(n_v[None], un.shape[0], 0)], axis=1)  # (nu, 2, 2)
    inv = np.linalg.inv(a)
    rhs = np.stack(np.broadcast_arrays(uo[:, None], vo[None, :]), axis=-1)  # (nu, nv, 2)
    grid = np.einsum("iab,ijb->ija", inv, rhs)
    return grid, un, uo, vo, n_v


def cut_arches(
    design,
    outline,
    u_normals,
    u_offsets,
    *,
    spacing: float,
    thrust: float,
    area_load: float,
    plan_load: bool = False,
    fit: bool = True,
):
    """A grid of straight arches cut to the walls: the U lines n_i·x = o_i (unit plan normals),
    V lines at right angles to their mean ``spacing`` apart (placed so that their nodes keep off the walls), the grid
    cut to ``outline`` (:func:`solver.pq.trim.trim_to_outline`: planar polygons along the walls,
    every rim vertex on them and a support), one thrust per line piece, fitted to the design's
    heights, and the heights in vertical equilibrium.  Returns (:class:`ArchGrid`, supports) or
    why there is none."""
    from solver.pq.extension import plan_heights
    from solver.pq.trim import trim_to_outline

    h = float(spacing)
    walls = outline.segment_set(max_length=0.5 * h, plan=True)
    best = None
    for k in range(SHIFTS):
        grid, _, _, _, _ = _line_grid(u_normals, u_offsets, h, outline, k / SHIFTS)
        flat = grid.reshape(-1, 2)
        inside = outline.inside(flat)
        if not inside.any():
            continue
        gap = walls.closest(np.c_[flat[inside], np.zeros(int(inside.sum()))])[0].min() / h
        if best is None or gap > best[0]:
            best = (gap, k / SHIFTS)
    if best is None:
        return "the lines do not meet the design"
    grid, gun, guo, vo, n_v = _line_grid(u_normals, u_offsets, h, outline, best[1])
    nu, nv = grid.shape[:2]
    flat = grid.reshape(-1, 2)
    _, z0 = plan_heights(design, flat)
    idx = np.arange(nu * nv).reshape(nu, nv)
    faces = np.stack(
        [idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()],
        axis=1,
    )
    ij = np.stack(np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij"), -1).reshape(-1, 2)
    full = QuadMesh(np.c_[flat, z0], faces, grid_ij=ij)
    cut = trim_to_outline(
        full,
        outline,
        edge_length=h,
        snap=0.0,
        sliver=0.0,
        thin=0.0,
    )
    mesh = cut.mesh
    v = mesh.vertices.copy()
    n = v.shape[0]
    mean_u = np.array([n_v[1], -n_v[0]])
    support = np.zeros(n, bool)
    support[np.asarray(cut.boundary_vertices, np.int64)] = True
    # each polyline piece: its family by its direction, its line by its offset
    pieces: list[tuple[str, np.ndarray, float, np.ndarray]] = []
    uline = -np.ones(n, np.int64)
    vline = -np.ones(n, np.int64)
    for fam in mesh.families:
        for pl in fam.polylines:
            vs = np.asarray(pl.vertices, np.int64)
            if vs.size < 2:
                continue
            d = v[vs[-1], :2] - v[vs[0], :2]
            is_u = abs(float(d @ mean_u)) < abs(float(d @ n_v))
            if is_u:  # the grid's U line the piece lies on
                k = int(np.argmin(np.abs(v[vs, :2] @ gun.T - guo).max(axis=0)))
                nrm, off = gun[k], float(guo[k])
            else:
                nrm, off = n_v, float(np.median(v[vs, :2] @ n_v))
            lines = uline if is_u else vline
            taken = lines[vs] >= 0
            if np.any(taken & ~support[vs]):
                return "a free vertex lies on two pieces of one family after the cut"
            # a rim vertex may end two pieces of one line (a line through a corner of the plan)
            lines[vs[~taken]] = len(pieces)
            pieces.append(("U" if is_u else "V", nrm, off, vs))
    free = np.flatnonzero(~support)
    if free.size == 0:
        return "the cut grid has no free vertex"
    lost = free[(uline[free] < 0) | (vline[free] < 0)]
    if lost.size:
        return (
            f"{lost.size} free vertices of the cut grid are not on a U and a V line (one at "
            f"{np.round(v[lost[0], :2], 2).tolist()})"
        )
    normals2 = np.array([nrm for _, nrm, _, _ in pieces])
    offsets = np.array([o for _, _, o, _ in pieces])
    # every vertex exactly on its lines: a free vertex where its two lines cross, a rim vertex
    # on one line where that line meets the wall
    a2 = np.stack([normals2[uline[free]], normals2[vline[free]]], axis=1)
    r2 = np.stack([offsets[uline[free]], offsets[vline[free]]], axis=1)
    v[free, :2] = np.linalg.solve(a2, r2[..., None])[..., 0]
    rim = np.flatnonzero(support)
    one = rim[(uline[rim] >= 0) ^ (vline[rim] >= 0)]
    line_of = np.where(uline[one] >= 0, uline[one], vline[one])
    pn = np.c_[normals2[line_of], np.zeros(one.size)]
    v[one] = outline.onto(v[one], normals=pn, offsets=offsets[line_of], reach=h)
    both = rim[(uline[rim] >= 0) & (vline[rim] >= 0)]
    if both.size:
        off_wall = walls.closest(v[both])[0]
        if off_wall.max() > 1e-9 * outline.diagonal:
            i = both[int(np.argmax(off_wall))]
            return f"a rim vertex at {np.round(v[i, :2], 2).tolist()} is on two lines off the wall"
    _, z_rim = plan_heights(design, v[rim, :2])
    v[rim, 2] = z_rim
    edges = np.asarray(mesh.edges, np.int64)
    line = _run_edges(edges, n, [vs for *_, vs in pieces])  # each edge's piece
    active = ~(support[edges[:, 0]] & support[edges[:, 1]])
    if np.any(active & (line < 0)):
        i = edges[np.flatnonzero(active & (line < 0))[0], 0]
        return f"an edge at {np.round(v[i, :2], 2).tolist()} is on no line"
    ell = np.linalg.norm(v[edges[:, 0], :2] - v[edges[:, 1], :2], axis=1)
    if np.any(active & (ell <= 1e-9 * h)):
        return "an edge of the cut grid has no length"
    thrusts = np.full(len(pieces), float(thrust))
    z_design = plan_heights(design, v[free, :2])[1] if fit else None

    def solve(th):
        w = np.where(active, th[np.maximum(line, 0)] / np.where(ell > 0, ell, 1.0), 0.0)
        return w, _heights(mesh, v, w, active, support, area_load, plan_load)

    fitted = _fit_thrusts(thrusts, solve, z_design, free, edges, line, active, ell)
    if isinstance(fitted, str):
        return fitted
    thrusts, w, (new, loads, done) = fitted
    normals = np.c_[normals2, np.zeros(len(pieces))]
    planes = tuple(
        PlaneConstraint(
            vertices=vs,
            orientation="vertical",
            normal=normals[k],
            offset=float(o),
            family=f,
            index=k,
        )
        for k, (f, _, o, vs) in enumerate(pieces)
    )
    grid_out = ArchGrid(
        mesh=new,
        forces=w,
        loads=loads,
        planes=planes,
        normals=normals,
        offsets=offsets,
        thrusts=thrusts,
        load_iterations=done,
        trimming=dict(cut.stats),
    )
    return grid_out, rim


def _fit_thrusts(thrusts, solve, z_design, free, edges, line, active, ell):
    """Gauss–Newton on log-thrusts for the free vertices' heights nearest the design's
    ``z_design`` (the loads held at each step): ∂z/∂H_k = −K_ff⁻¹ g_k with g_k the line's
    (z_i − z_j)/ℓ; with ``z_design`` None the thrusts as they are.  ``solve(thrusts)`` gives
    (force densities, :func:`_heights`); returns the best (thrusts, force densities, heights)
    or :func:`_heights`' reason."""
    first = solve(thrusts)
    if isinstance(first[1], str):
        return first[1]
    if z_design is None:
        return (thrusts, *first)
    best: tuple[Any, ...] = (np.inf, thrusts, *first)
    mu = 1e-3
    for _ in range(FIT_ITERATIONS):
        th = best[1]
        w, mesh = best[2], best[3][0]
        z = mesh.vertices[:, 2]
        r = z[free] - z_design
        cost = float(r @ r)
        if cost < best[0]:
            best = (cost, th, w, best[3])
        n = z.size
        fpos = -np.ones(n, np.int64)
        fpos[free] = np.arange(free.size)
        sel = np.flatnonzero(active & (line >= 0))
        e0, e1 = edges[sel, 0], edges[sel, 1]
        g_val = (z[e0] - z[e1]) / ell[sel]
        rows = np.r_[fpos[e0], fpos[e1]]
        vals = np.r_[g_val, -g_val]
        cols = np.r_[line[sel], line[sel]]
        keep = rows >= 0
        g = sp.coo_matrix(
            (vals[keep], (rows[keep], cols[keep])), shape=(free.size, th.size)
        ).toarray()
        lap = _laplacian(n, edges, np.where(active, w, 0.0))
        jac = -spla.splu(lap[free][:, free].tocsc()).solve(g) * th[None, :]  # ∂z/∂log H
        jtj = jac.T @ jac
        step = np.linalg.solve(jtj + mu * np.trace(jtj) / th.size * np.eye(th.size), -jac.T @ r)
        trial = th * np.exp(np.clip(step, -1.0, 1.0))
        w_t, solved_t = solve(trial)
        if isinstance(solved_t, str):
            break
        r_t = solved_t[0].vertices[free, 2] - z_design
        if float(r_t @ r_t) < cost:
            best = (float(r_t @ r_t), trial, w_t, solved_t)
            mu = max(mu / 3.0, 1e-9)
        else:
            mu *= 10.0
        if abs(cost - float(r_t @ r_t)) <= 1e-10 * max(cost, 1e-300):
            break
    return best[1], best[2], best[3]
