"""The faces of a P+PQ+F mesh cut to its walls, made triangles.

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
"""

from __future__ import annotations

import numpy as np

from solver.core.mesh import QuadMesh

__all__ = ["split_wall_faces"]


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
