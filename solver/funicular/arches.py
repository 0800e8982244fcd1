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

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from solver.core.mesh import QuadMesh
from solver.core.problem import PlaneConstraint

__all__ = ["ArchGrid", "straight_arches"]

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


def _plan_areas(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    q = points[faces]
    return 0.5 * np.sum(
        q[..., 0] * np.roll(q[..., 1], -1, 1) - np.roll(q[..., 0], -1, 1) * q[..., 1], 1
    )


def _line_wall_hit(point, normal, offset, walls: tuple[np.ndarray, ...]):
    """Where the plan line n · x = o meets the walls nearest ``point`` (None if nowhere)."""
    best, best_d = None, np.inf
    for loop in walls:
        a = loop[:, :2]
        b = np.roll(a, -1, axis=0)
        sa, sb = a @ normal - offset, b @ normal - offset
        hit = (sa * sb <= 0) & (sa != sb)
        if not hit.any():
            continue
        t = sa[hit] / (sa[hit] - sb[hit])
        x = a[hit] + t[:, None] * (b[hit] - a[hit])
        d = np.linalg.norm(x - point, axis=1)
        k = int(np.argmin(d))
        if d[k] < best_d:
            best, best_d = x[k], d[k]
    return best


def straight_arches(
    mesh: QuadMesh,
    forces,
    supports,
    u_planes: tuple[PlaneConstraint, ...],
    u_normals,
    u_offsets,
    beams: tuple[PlaneConstraint, ...],
    *,
    walls: tuple[np.ndarray, ...],
    area_load: float,
    plan_load: bool = False,
) -> ArchGrid | str:
    """The PP+F mesh of a P+F result on its walls as a grid of straight arches, or why there
    is none (a sentence naming the place).  ``forces`` are the P+F force densities per
    ``mesh.edges``; ``beams`` the V beams (:func:`solver.funicular.pp.beam_constraints`);
    ``walls`` the design's boundary loops (3D points, their plan is used)."""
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
    if not walls:
        return "the design is not supported along its walls"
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
    # the beams' lines
    vn2 = np.zeros((len(beams), 2))
    vo2 = np.zeros(len(beams))
    slide: dict[int, tuple[int, int]] = {}  # end support on no U plane -> (beam, end)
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
        for end, i in ((0, idx[0]), (1, idx[-1])):
            if support[i] and uline[i] < 0:
                if int(i) in slide:
                    return "a support ends two V beams on no U plane"
                slide[int(i)] = (k, end)
    for i, (k, _) in slide.items():
        hit = _line_wall_hit(plan[i], vn2[k], vo2[k], walls)
        if hit is None or np.linalg.norm(hit - plan[i]) > 0.1 * diag:
            return f"the V beam ending at {np.round(plan[i], 2).tolist()} does not meet the wall"
        plan[i] = hit
    a = np.stack([un2[uline[free]], vn2[vline[free]]], axis=1)
    rhs = np.stack([uo2[uline[free]], vo2[vline[free]]], axis=1)
    det = np.linalg.det(a)
    if np.any(np.abs(det) < 1e-3):
        i = free[int(np.argmin(np.abs(det)))]
        return f"a V beam runs along its U line at {np.round(v[i, :2], 2).tolist()}"
    plan[free] = np.linalg.solve(a, rhs[..., None])[..., 0]
    faces = np.asarray(mesh.faces, np.int64)
    a0, a1 = _plan_areas(v[:, :2], faces), _plan_areas(plan, faces)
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
    key = np.minimum(edges[:, 0], edges[:, 1]) * n + np.maximum(edges[:, 0], edges[:, 1])
    nu = len(u_planes)
    for k, b in enumerate(beams):
        idx = np.asarray(b.vertices, np.int64)
        bk = np.minimum(idx[:-1], idx[1:]) * n + np.maximum(idx[:-1], idx[1:])
        hit = np.isin(key, bk) & (line < 0)
        line[hit] = nu + k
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
    w = np.where(active & (line >= 0), thrusts[np.maximum(line, 0)], 0.0)
    w = np.divide(w, ell, out=np.zeros_like(w), where=ell > 0)
    w[~active] = w0[~active]  # between two supports: carries nothing to a free vertex, kept
    # vertical equilibrium: Σ_j w_ij (z_i − z_j) = p_i at the free vertices
    rows = np.r_[edges[:, 0], edges[:, 1]]
    cols = np.r_[edges[:, 1], edges[:, 0]]
    wa = np.where(active, w, 0.0)
    lap = sp.coo_matrix((np.r_[wa, wa], (rows, cols)), shape=(n, n)).tocsr()
    lap = (sp.diags(np.asarray(lap.sum(axis=1)).ravel()) - lap).tocsr()
    held = np.flatnonzero(support)
    k_ff = lap[free][:, free].tocsc()
    k_fs = lap[free][:, held]
    try:
        lu = spla.splu(k_ff)
    except RuntimeError:
        return "the vertical equilibrium of the straightened net is singular"
    z = v[:, 2].copy()
    new = mesh.with_vertices(np.c_[plan, z])
    loads = area_load * new.vertex_areas(plan=plan_load)
    done = 0
    while done < LOAD_ITERATIONS:
        done += 1
        z_f = lu.solve(loads[free] - k_fs @ z[held])
        step = float(np.abs(z_f - z[free]).max(initial=0.0))
        z[free] = z_f
        new = mesh.with_vertices(np.c_[plan, z])
        loads = area_load * new.vertex_areas(plan=plan_load)
        if plan_load or step <= 1e-12 * diag:
            break
    z_f = lu.solve(loads[free] - k_fs @ z[held])  # balanced under the final loads exactly
    z[free] = z_f
    new = mesh.with_vertices(np.c_[plan, z])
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
