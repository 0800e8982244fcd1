"""A funicular mesh cut to its walls: its rim put on them, the polylines that are part of them,
and the faces of a P+PQ+F mesh along them made triangles.

:func:`rim_onto_walls` moves the rim of the cut Airy grid's projection onto the walls exactly,
each polyline's end along the wall to its plane's crossing with it.

:func:`off_the_walls` drops the plane constraints of polylines cut down to wall points alone
(a plane grazing a wall): they are part of the wall and carry nothing, and three points of a
curved wall lie on no vertical plane (measured: the ellipse vault at 12 planes, P+PQ+F with its
rim sliding along the walls, stalled at δ_P 1e-2 on its two end planes).

A mesh cut back to the walls (:mod:`solver.pq.trim`) has points on the walls where its edges
crossed them.  Such a wall point slides along its wall, one degree of freedom, and with planar
faces every face through it asks it to lie in that face's plane, while in P+PQ+F the free
vertices' heights are held by the equilibrium too.  Measured on the ellipse vault of
:func:`resources.designs.funicular_designs`, its rim sliding along the walls:

- faces kept as cut: at 24 planes the run stalled at δ_f 1.6e-3, every worst face one with two
  wall points (a quad cut across two opposite edges, a pentagon cut across a corner), all
  other faces within 5e-4;
- a triangle cut off at each pair of wall points: δ_f 4.3e-4, now on faces with one;
- every face at the walls triangles (this module): 12 planes converged to 1e-6 (as the grid of
  whole quads does), 24 planes ended within 2e-4.

:func:`split_wall_faces` therefore cuts a triangle off every face at each pair of neighbouring
wall points (the two wall points and the face's vertex next to one of them, by the shorter new
edge) and fans what is left from its one wall point.  A triangle is always planar.  The new
edges run from the walls into the mesh: panel joints and struts, in neither polyline family,
each carrying a force like any edge.

Wall points slide along the walls while optimised; those that fold their wall triangle are put
back in order (:func:`unfold_rim`) or merged (:func:`merge_folded_rim`), and those that run
onto a neighbour or a corner of the plan are merged with it (:func:`merge_collapsed_rim`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from solver.core.mesh import Polyline, PolylineFamily, QuadMesh
from solver.core.problem import PlaneConstraint
from solver.funicular.forces import edge_lookup
from solver.pq.outline import Outline
from solver.pq.trim import TrimResult

__all__ = [
    "COLLAPSED",
    "COLLAPSE_ROUNDS",
    "SHORT_EDGE",
    "TURNED_OVER",
    "Merged",
    "merge_collapsed_rim",
    "merge_folded_rim",
    "folds_record",
    "off_the_walls",
    "plan_areas",
    "rim_onto_walls",
    "split_wall_faces",
    "turned_over",
    "unfold_rim",
]

# neighbouring wall points closer than this part of the edge length are one (as the P+PQ
# report counts an edge collapsed), in up to so many rounds (merge_collapsed_rim) ...
COLLAPSED = 1e-3
COLLAPSE_ROUNDS = 3
# ... and the ends of an edge inside shorter than this part of it (two V polylines together)
SHORT_EDGE = 1e-2
# a face with less area in plan than this part of the median face's stands vertically
FLAT = 1e-3


def _split(face: list[int], on_wall: np.ndarray, xy: np.ndarray) -> list[list[int]]:
    """``face`` as it is (no wall point, or nothing but wall points), or triangles: one cut
    off at each pair of neighbouring wall points, the rest a fan from its one wall point."""
    k = len(face)
    if k < 4:
        return [face]
    wall = on_wall[face]
    if wall.all() or not wall.any():
        return [face]
    if wall.sum() == 1:  # a fan from the one wall point
        j = int(np.flatnonzero(wall)[0])
        ring = face[j:] + face[:j]
        return [[ring[0], ring[m], ring[m + 1]] for m in range(1, k - 1)]
    # the first pair of neighbouring wall points (i, i + 1) that has a vertex off the wall beside it
    for i in range(k):
        a, b = i, (i + 1) % k
        if not (wall[a] and wall[b]):
            continue
        before, after = (i - 1) % k, (i + 2) % k
        options = []
        if not wall[before]:  # triangle (before, a, b), new edge before–b
            options.append((np.linalg.norm(xy[face[before]] - xy[face[b]]), before, a, b, a))
        if not wall[after]:  # triangle (a, b, after), new edge a–after
            options.append((np.linalg.norm(xy[face[a]] - xy[face[after]]), a, b, after, b))
        if not options:
            continue
        _, p, q, r, drop = min(options)
        tri = [face[p], face[q], face[r]]
        rest = [face[j] for j in range(k) if j != drop]
        return [tri, *_split(rest, on_wall, xy)]
    return [face]


def _area(xy: np.ndarray, face) -> float:
    p = xy[np.asarray(face)]
    return 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))


def _same_turn(face, pieces, xy: np.ndarray) -> bool:
    """Every piece turns in plan as ``face`` does, none of them degenerate."""
    whole = _area(xy, face)
    return all(_area(xy, piece) * whole > 1e-9 * whole * whole for piece in pieces)


def split_wall_faces(mesh: QuadMesh, on_wall: np.ndarray) -> tuple[QuadMesh, np.ndarray]:
    """``mesh`` with its faces at the walls (``on_wall``, a vertex mask) split into triangles
    as the module notes say, and the new edges' indices into the new mesh's ``edges``; the
    vertices and the polyline families are kept."""
    on_wall = np.asarray(on_wall, bool)
    xy = mesh.vertices[:, :2]
    quads: list[list[int]] = []
    polygons: list[list[int]] = []
    cut = 0
    for face in mesh.face_lists():
        pieces = _split(list(face), on_wall, xy)
        if len(pieces) > 1 and not _same_turn(face, pieces, xy):
            pieces = [list(face)]  # a face too bent in plan for these triangles: kept whole
        cut += len(pieces) - 1
        for piece in pieces:
            (quads if len(piece) == 4 else polygons).append(piece)
    if not cut:
        return mesh, np.zeros(0, np.int64)
    out = QuadMesh(
        mesh.vertices,
        np.asarray(quads, np.int64).reshape(-1, 4),
        polygons=polygons,
        families=mesh.families,
    )
    old = {(int(a), int(b)) for a, b in np.sort(mesh.edges, axis=1)}
    new = [k for k, (a, b) in enumerate(np.sort(out.edges, axis=1)) if (int(a), int(b)) not in old]
    return out, np.asarray(new, np.int64)


def rim_onto_walls(
    vertices: np.ndarray,
    mesh: QuadMesh,
    planes: Sequence[PlaneConstraint],
    outline: Outline,
    h: float,
    held: np.ndarray | None = None,
) -> np.ndarray:
    """``vertices`` (of ``mesh``, the cut grid projected onto the design) with the rim on the
    walls (``outline``): each polyline's end along the wall to its plane's crossing with it.
    Two rim vertices never land on one point: they keep their places then; nor do ``held``
    ones (the plan's corners: a plane through a corner nearly along one of its walls crosses
    that wall anywhere, measured on the courtyard vault with 2 mm of noise: 0.87 m from the
    corner, which the solver then held there)."""
    v = np.array(vertices, np.float64, copy=True)
    mask = mesh.boundary_vertex_mask.copy()
    if held is not None:
        mask[np.asarray(held, np.int64)] = False
    rim = np.flatnonzero(mask)
    normals = np.full((mesh.n_vertices, 3), np.nan)
    offsets = np.zeros(mesh.n_vertices)
    for pc in planes:
        if pc.normal is not None and len(pc.vertices) >= 2:
            tips = np.asarray(pc.vertices)[[0, -1]]  # a polyline's tips on the walls
            normals[tips] = pc.normal
            offsets[tips] = pc.offset
    before = v[rim].copy()
    v[rim] = outline.onto(v[rim], normals=normals[rim], offsets=offsets[rim], reach=h)
    be = mesh.edges[mesh.boundary_edge_mask]
    short = np.linalg.norm(v[be[:, 0]] - v[be[:, 1]], axis=1) <= 1e-6 * h
    if short.any():
        back = np.isin(rim, be[short].ravel())
        v[rim[back]] = before[back]
    return v


def off_the_walls(
    planes: Sequence[PlaneConstraint], on_wall: np.ndarray
) -> tuple[tuple[PlaneConstraint, ...], int]:
    """The plane constraints of ``planes`` whose polylines leave the walls (``on_wall``, a
    vertex mask), and how many were dropped (see the module notes)."""
    kept = tuple(pc for pc in planes if not on_wall[np.asarray(pc.vertices)].all())
    return kept, len(planes) - len(kept)


# a face turned over by less than this part of the median face's area in plan is a sliver
TURNED_OVER = 1e-4


def turned_over(mesh: QuadMesh) -> tuple[int, list[float], float]:
    """The faces (quads and polygons) whose top view turns the other way than most do: their
    number, the centroid of the largest and its area in plan (a funicular mesh is a height
    field over its plan, so every face keeps the plan's orientation)."""
    v = mesh.vertices
    f = mesh.faces
    signed = plan_areas(mesh)
    bad = _turned(signed)
    if bad.size == 0:
        return 0, [], 0.0
    k = int(bad[np.argmax(np.abs(signed[bad]))])
    face = f[k] if k < mesh.n_faces else mesh.polygons[k - mesh.n_faces]
    return int(bad.size), [float(c) for c in v[face].mean(axis=0)], float(abs(signed[k]))


def plan_areas(mesh: QuadMesh, plan: np.ndarray | None = None) -> np.ndarray:
    """The signed areas of the faces' top views, the quads then the polygons (``plan``: other
    positions in plan, ``(n, 2)``, for the mesh's vertices)."""
    xy = mesh.vertices[:, :2] if plan is None else np.asarray(plan, np.float64)
    f = mesh.faces
    d1, d2 = xy[f[:, 2]] - xy[f[:, 0]], xy[f[:, 3]] - xy[f[:, 1]]
    quads = 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    if not mesh.n_polygons:
        return quads
    polys = 0.5 * mesh.polygon_vector_areas(np.c_[xy, np.zeros(len(xy))])[:, 2]
    return np.concatenate([quads, polys])


def folds_record(mesh: QuadMesh) -> dict:
    """The ``boundary`` record's count of faces turned over in plan, and where the largest is
    and its area in plan."""
    flipped, where, area = turned_over(mesh)
    more = {"flipped_where": where, "flipped_area_max": area} if flipped else {}
    return {"flipped_faces": flipped, **more}


def _turned(signed: np.ndarray) -> np.ndarray:
    """The faces whose signed area is against the total's; a sliver of no area whose sign is
    rounding is not counted (a cut face at a wall: 3e-7 of the median face's area, measured)."""
    if signed.size == 0:
        return np.zeros(0, np.int64)
    total = float(signed.sum())
    return np.flatnonzero(signed * np.sign(total) < -TURNED_OVER * float(np.median(np.abs(signed))))


def unfold_rim(mesh: QuadMesh, outline: Outline, fixed: np.ndarray | None) -> np.ndarray | None:
    """The vertices with every rim point of a face turned over in plan (a wall triangle whose
    wall points slid past each other along the wall) put back on the wall halfway between its
    two neighbours on the rim, in the rim's order; None when there is nothing to move (no such
    face, or only held points)."""
    bad = _turned(plan_areas(mesh))
    if bad.size == 0:
        return None
    faces = mesh.face_lists()
    rim = mesh.boundary_vertex_mask
    held = np.zeros(mesh.n_vertices, bool)
    if fixed is not None:
        held[np.asarray(fixed, np.int64)] = True
    move = {i for k in bad for i in faces[int(k)] if rim[i] and not held[i]}
    if not move:
        return None
    v = mesh.vertices.copy()
    for loop in mesh.boundary_loops():
        n = loop.size
        for k in range(n):
            i = int(loop[k])
            if i in move:
                mid = 0.5 * (v[loop[k - 1]] + v[loop[(k + 1) % n]])
                v[i] = outline.onto(mid[None], reach=outline.diagonal)[0]
    return v if np.any(v != mesh.vertices) else None


@dataclass(frozen=True)
class Merged:
    """A mesh with pairs of wall points merged (:func:`merge_folded_rim`,
    :func:`merge_collapsed_rim`):
    ``index`` maps every old vertex to its new one, ``planes`` are the plane constraints on
    the new vertices, ``forces`` the force densities on the new edges (``mesh.edges`` order;
    an edge made of two sums theirs), ``merged`` how many wall points went."""

    mesh: QuadMesh
    index: np.ndarray
    planes: tuple[PlaneConstraint, ...]
    forces: np.ndarray
    merged: int
    inner: int = 0  # of them, vertices inside merged along an edge (merge_collapsed_rim)

    def remap(self, vertices) -> np.ndarray:
        """Old vertex ids as new ones."""
        return np.unique(self.index[np.asarray(vertices, np.int64)])

    def cut(self, cut: TrimResult, count: str) -> TrimResult:
        """The trim record on the merged mesh, the merged wall points added to ``count`` (and
        the vertices inside merged to ``merged_short_edges``)."""
        stats = {**cut.stats, count: int(cut.stats.get(count, 0)) + self.merged - self.inner}
        if self.inner:
            stats["merged_short_edges"] = int(cut.stats.get("merged_short_edges", 0)) + self.inner
        return dataclasses.replace(
            cut,
            mesh=self.mesh,
            boundary_vertices=self.remap(cut.boundary_vertices),
            corner_vertices=self.remap(cut.corner_vertices),
            cut_vertices=self.remap(cut.cut_vertices),
            stats=stats,
        )


def merge_folded_rim(
    mesh: QuadMesh,
    planes: Sequence[PlaneConstraint],
    forces: np.ndarray,
    outline: Outline,
    fixed: np.ndarray | None,
    inner: bool = False,
) -> Merged | None:
    """The two wall points of every wall triangle turned over in plan merged into one.

    Such a triangle has two wall points next to each other on the rim and one vertex inside;
    its wall points slid past each other along the wall (two V polylines' ends, measured on
    the L vault at 24 planes: 0.44 m), and putting them back in order (:func:`unfold_rim`)
    does not hold: the faces and the equilibrium beside them want the two polylines to end
    together.  They then end at one wall point (a support two beams land on): the point
    halfway between, on the wall, or the held one of the two; the triangle and its edge into
    the mesh go, the faces beside it keep their other vertices.  A wall triangle turned over
    with one wall point and two vertices inside (two polylines that crossed before the wall:
    the L vault handed over, 20 planes, 0.95 m apart) has those two merged, halfway between
    them, when ``inner`` (tried after the wall points alone: the courtyard vault with 2 mm of
    noise, draw 3, folded 3 faces with both at once, none with the wall points alone).  None
    when there is no such triangle."""
    faces = mesh.face_lists()
    rim = mesh.boundary_vertex_mask
    nxt = _rim_next(mesh)
    pairs = []
    for k in _turned(plan_areas(mesh)):
        f = faces[int(k)]
        pair = [int(i) for i in f if rim[i]]
        if len(f) == 3 and len(pair) == 2:
            a, b = pair
            if nxt.get(a) == b or nxt.get(b) == a:  # neighbours on the rim
                pairs.append((a, b))
        elif inner and len(f) == 3 and len(pair) == 1:
            a, b = (int(i) for i in f if not rim[i])
            pairs.append((a, b))
    return _merge_rim_pairs(mesh, planes, forces, outline, fixed, pairs)


def _rim_next(mesh: QuadMesh) -> dict[int, int]:
    """Each rim vertex's next one along its boundary loop."""
    return {
        int(a): int(b)
        for lp in mesh.boundary_loops()
        for a, b in zip(lp, np.roll(lp, -1), strict=True)
    }


def merge_collapsed_rim(
    mesh: QuadMesh,
    planes: Sequence[PlaneConstraint],
    forces: np.ndarray,
    outline: Outline,
    fixed: np.ndarray | None,
    length: float,
    inner: float = 0.0,
) -> Merged | None:
    """Neighbouring wall points closer than ``length`` merged into one, as
    :func:`merge_folded_rim` does: a wall point that slid along its wall onto the next one, or
    onto a corner of the plan (measured: the courtyard vault at 12 planes, a wall point 6e-7 m
    from the courtyard's corner, its wall triangle of no area); and the ends of the other
    edges shorter than ``inner``: two V polylines that ran together on a U polyline (the L
    vault with its forces, 20 planes: a U edge 0.3 % of the median edge long, its two quads
    triangles with a corner split in two, whose face planarity over so short a side read
    1.1e-3), and with them a vertex inside that ran onto the wall beside a wall point (their
    wall triangle of no area in plan: the two are one).  None when there is none."""
    v = mesh.vertices
    pairs = [(a, b) for a, b in _rim_next(mesh).items() if np.linalg.norm(v[a] - v[b]) < length]
    rim = mesh.boundary_vertex_mask
    taken = {i for pair in pairs for i in pair}
    short: list[tuple[int, int]] = []  # the pairs inside, counted apart
    if inner > 0.0:
        # a vertex inside that ran onto the wall beside a wall point: their wall triangle stands
        # vertically (no area in plan); it is that wall point (the L vault with its forces, 20
        # planes, after the merge below: 3 such triangles, 8 cm from their wall points)
        plan = plan_areas(mesh)
        flat = np.abs(plan) <= FLAT * np.median(np.abs(plan))
        for f in (f for f, k in zip(mesh.face_lists(), flat, strict=True) if k and len(f) == 3):
            if int(rim[f].sum()) == 2:
                i = next(int(x) for x in f if not rim[x])
                w = min((int(x) for x in f if rim[x]), key=lambda x: np.linalg.norm(v[x] - v[i]))
                # (within a tenth of an edge, 10 x inner: merging farther ones too, the courtyard
                # vault with its forces at 24 planes ended at 102.5 % of the area, not kept)
                if i not in taken and w not in taken and np.linalg.norm(v[w] - v[i]) < 10 * inner:
                    pairs.append((w, i))
                    taken |= {i, w}
        for a, b in mesh.edges[mesh.edge_lengths(v) < inner]:
            a, b = (int(a), int(b)) if rim[a] or not rim[b] else (int(b), int(a))
            if not (rim[a] and rim[b]) and a not in taken and b not in taken:
                short.append((a, b))
                taken |= {a, b}
    merged = _merge_rim_pairs(mesh, planes, forces, outline, fixed, pairs + short)
    if merged is None:
        return None
    rim_merged = sum(1 for a, b in pairs if merged.index[a] == merged.index[b])
    return dataclasses.replace(merged, inner=merged.merged - rim_merged)


def merge_coincident(
    mesh: QuadMesh, planes: Sequence[PlaneConstraint], outline: Outline, length: float
) -> Merged | None:
    """The two ends of every edge shorter than ``length`` made one, as
    :func:`merge_folded_rim` does: a vertex inside that ran onto a wall point keeps the wall
    point's place on the wall (measured: the courtyard vault with 2 mm of noise, handed over
    without forces, 12 planes: a vertex 8e-10 m from a wall point on the Airy surface, their
    wall triangle of no top view).  The mesh has no forces yet (zeros).  None when there is no
    such edge."""
    rim = mesh.boundary_vertex_mask
    short = mesh.edges[mesh.edge_lengths(mesh.vertices) < length]
    pairs = [(int(a), int(b)) if rim[a] or not rim[b] else (int(b), int(a)) for a, b in short]
    return _merge_rim_pairs(mesh, planes, np.zeros(mesh.edges.shape[0]), outline, None, pairs)


def _merge_rim_pairs(mesh, planes, forces, outline: Outline, fixed, pairs) -> Merged | None:
    """Each pair of vertices made one (see :func:`merge_folded_rim`): the first of a pair is
    kept (unless only the second is held), at their midpoint, on the walls when it is a wall
    point."""
    if not pairs:
        return None
    rim = mesh.boundary_vertex_mask
    faces = mesh.face_lists()
    held = np.zeros(mesh.n_vertices, bool)
    if fixed is not None:
        held[np.asarray(fixed, np.int64)] = True
    root = np.arange(mesh.n_vertices)
    v = mesh.vertices.copy()
    merged = 0
    for a, b in pairs:
        if root[a] != a or root[b] != b:
            continue
        if held[a] and held[b]:
            continue
        keep, drop = (b, a) if held[b] else (a, b)
        if not held[keep]:
            mid = 0.5 * (v[a] + v[b])
            v[keep] = outline.onto(mid[None], reach=outline.diagonal)[0] if rim[keep] else mid
        root[drop] = keep
        merged += 1
    if not merged:
        return None
    alive = np.unique(root)
    new = -np.ones(mesh.n_vertices, np.int64)
    new[alive] = np.arange(alive.size)
    index = new[root]

    def chain(ids, closed: bool) -> np.ndarray:
        g = index[np.asarray(ids, np.int64)]
        g = g[np.r_[True, g[1:] != g[:-1]]] if g.size else g
        if closed and g.size > 1 and g[0] == g[-1]:
            g = g[:-1]
        return g

    quads: list[np.ndarray] = []
    polys: list[np.ndarray] = []
    for f in faces:
        g = chain(f, True)
        if g.size >= 3 and np.unique(g).size == g.size:
            (quads if g.size == 4 else polys).append(g)
    families = tuple(
        PolylineFamily(
            fam.name,
            tuple(
                Polyline(g, closed=pl.closed, index=pl.index)
                for pl in fam.polylines
                if (g := chain(pl.vertices, pl.closed)).size >= 2
            ),
        )
        for fam in mesh.families
    )
    out = QuadMesh(
        v[alive], np.asarray(quads, np.int64).reshape(-1, 4), polygons=polys, families=families
    )
    new_planes = tuple(
        dataclasses.replace(pc, vertices=g)
        for pc in planes
        if np.unique(g := chain(pc.vertices, False)).size >= 3
    )
    # the old edges' force densities onto the new edges (two made one: their sum)
    e_old = index[mesh.edges]
    at = edge_lookup(out.edges, e_old[:, 0], e_old[:, 1], out.n_vertices)
    ok = (e_old[:, 0] != e_old[:, 1]) & (at >= 0)
    w = np.zeros(out.edges.shape[0])
    np.add.at(w, at[ok], np.asarray(forces, np.float64)[ok])
    return Merged(out, index, new_planes, w, merged)
