"""How well a mesh covers its design (the figures of a boundary-true result, Sec. 2.2.1-2.2.2).

* the area ratio, the mesh's area over the design's;
* the boundary deviation both ways, as a fraction of the design's bounding-box diagonal: the
  farthest point of the design's boundary from the mesh's boundary, and the farthest point of
  the mesh's boundary from the design's (both sampled along the curves);
* the mesh's holes that the design does not have: boundary loops of the mesh that keep off
  the design's boundary (every vertex farther than :data:`HOLE_OFF` of the diagonal);
* the distance of the planar polylines' ends from the design's boundary;
* the planarity of the faces that are not quads (:func:`solver.core.metrics.polygon_planarity`).
"""

from __future__ import annotations

import numpy as np

from solver.core.curves import SegmentSet
from solver.core.mesh import QuadMesh
from solver.core.metrics import polygon_planarity
from solver.pq.outline import Outline

__all__ = ["HOLE_OFF", "coverage_figures"]

# a boundary loop of the mesh with every vertex farther than this part of the diagonal from the
# design's boundary is a hole in the mesh (ten times the boundary target)
HOLE_OFF = 5e-2


def _samples(a: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
    length = np.linalg.norm(b - a, axis=1)
    k = np.maximum(1, np.ceil(length / step).astype(np.int64))
    seg = np.repeat(np.arange(a.shape[0]), k)
    t = (np.arange(seg.size) - np.repeat(np.cumsum(k) - k, k)) / k[seg]
    return a[seg] + t[:, None] * (b - a)[seg]


def coverage_figures(
    mesh: QuadMesh,
    vertices: np.ndarray,
    outline: Outline,
    *,
    design_area: float,
    planar_polylines=(),
) -> dict:
    """The coverage figures of ``mesh`` (at ``vertices``) against the design's ``outline``."""
    v = np.asarray(vertices, np.float64)
    diag = float(outline.diagonal)
    step = diag / 2000.0
    loops = mesh.with_vertices(v).boundary_loops()
    a_d, b_d, _, _ = outline.segments
    design_curve = SegmentSet(a_d, b_d, max_length=10 * step)
    figures: dict = {"area_ratio": float(mesh.area(v) / design_area) if design_area > 0 else 1.0}
    if loops:
        a_m = np.concatenate([v[lp] for lp in loops])
        b_m = np.concatenate([v[np.roll(lp, -1)] for lp in loops])
        mesh_curve = SegmentSet(a_m, b_m, max_length=10 * step)
        d_mesh, _, _, _ = design_curve.closest(_samples(a_m, b_m, step))
        d_design, where, _, _ = mesh_curve.closest(_samples(a_d, b_d, step))
        worst = int(np.argmax(d_design))
        figures["boundary_deviation_over_diagonal"] = {
            "design_to_mesh": float(d_design.max() / diag),
            "mesh_to_design": float(d_mesh.max() / diag),
            "worst_place": _samples(a_d, b_d, step)[worst].tolist(),
        }
        del where
        off = [lp for lp in loops if design_curve.closest(v[lp])[0].min() > HOLE_OFF * diag]
        figures["holes_in_the_mesh"] = len(off)
        if off:
            figures["hole_place"] = v[off[0]].mean(axis=0).tolist()
    ends = [np.asarray(p)[[0, -1]] for p in planar_polylines if len(p) >= 2]
    if ends:
        pts = v[np.concatenate(ends)]
        d, _, _, _ = design_curve.closest(pts)
        figures["polyline_end_distance_max_over_diagonal"] = float(d.max() / diag)
        figures["polyline_ends_off_boundary"] = int(np.sum(d > 5e-3 * diag))
    dpoly = polygon_planarity(v, mesh.polygons)
    figures["polygons"] = int(mesh.n_polygons)
    figures["delta_f_polygons_max"] = float(dpoly.max()) if dpoly.size else 0.0
    sizes = np.bincount([p.size for p in mesh.polygons], minlength=6)
    figures["polygon_sizes"] = {str(k): int(c) for k, c in enumerate(sizes) if c and k != 4}
    return figures
