"""Quad meshes between the solver and the project: :class:`~solver.core.mesh.QuadMesh` to
:class:`~app.project.state.MeshArrays` and back, the polygons and polylines of a mesh cut to
its design's boundary included (:class:`~app.project.state.TrimArrays`)."""

from __future__ import annotations

import numpy as np

from app.project.state import MeshArrays, TrimArrays
from solver.core.mesh import Polyline, PolylineFamily, QuadMesh

__all__ = ["mesh_arrays", "quad_mesh"]


def mesh_arrays(
    mesh: QuadMesh,
    vertices: np.ndarray | None = None,
    *,
    boundary=(),
    corners=(),
    cuts=(),
) -> MeshArrays:
    """The project's arrays of ``mesh`` (at ``vertices``); a mesh with polygons keeps them, its
    polylines and the vertices on the design's boundary (``boundary``, ``corners``, ``cuts``)."""
    v = mesh.vertices if vertices is None else vertices
    if not mesh.polygons and not len(boundary):
        return MeshArrays(v, mesh.faces, grid_ij=mesh.grid_ij)
    lines = [(k, pl) for k, fam in enumerate(mesh.families) for pl in fam.polylines if len(pl) >= 1]
    sizes = [p.size for p in mesh.polygons]
    trim = TrimArrays(
        polygon_vertices=np.concatenate(mesh.polygons) if sizes else np.zeros(0, np.int64),
        polygon_offsets=np.concatenate([[0], np.cumsum(sizes, dtype=np.int64)]).astype(np.int64),
        line_vertices=np.concatenate([pl.vertices for _, pl in lines])
        if lines
        else np.zeros(0, np.int64),
        line_offsets=np.concatenate(
            [[0], np.cumsum([len(pl) for _, pl in lines], dtype=np.int64)]
        ).astype(np.int64),
        line_family=np.array([k for k, _ in lines], np.int64),
        line_index=np.array([int(pl.index) for _, pl in lines], np.int64),
        boundary=np.asarray(boundary, np.int64),
        corners=np.asarray(corners, np.int64),
        cuts=np.asarray(cuts, np.int64),
    )
    return MeshArrays(v, mesh.faces, grid_ij=mesh.grid_ij, trim=trim)


def quad_mesh(arrays: MeshArrays | None) -> QuadMesh | None:
    """The solver's mesh of the project's arrays (families traced, or given by the trim)."""
    if arrays is None:
        return None
    trim = arrays.trim
    if trim is None:
        return QuadMesh(arrays.vertices, arrays.faces, grid_ij=arrays.grid_ij)
    by_family: list[list[Polyline]] = [[], []]
    for family, index, verts in trim.lines():
        by_family[family].append(Polyline(np.array(verts, np.int64), False, index))
    families = (PolylineFamily("U", tuple(by_family[0])), PolylineFamily("V", tuple(by_family[1])))
    return QuadMesh(
        arrays.vertices,
        arrays.faces,
        grid_ij=arrays.grid_ij,
        polygons=trim.polygons(),
        families=families,
    )
