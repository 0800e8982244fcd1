"""What a P+F run gives: the :class:`FunicularResult` and its figures (Section 3, Sec. 5.2)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solver.core.equilibrium import equilibrium_residual
from solver.core.mesh import QuadMesh
from solver.core.metrics import (
    distance_to_reference,
    face_planarity,
    polygon_planarity,
    polyline_planarity,
)
from solver.core.problem import PlaneConstraint, Result
from solver.core.surface import TriangleSurface
from solver.funicular.airy import AirySurface
from solver.funicular.forces import ForceResult
from solver.funicular.walls import folds_record
from solver.pq.pipeline import RationalizeResult, Trimmed, boundary_report

__all__ = [
    "FunicularResult",
    "funicular_report",
    "one_sign",
    "route_record",
    "target_ratio",
]


@dataclass(frozen=True, eq=False)
class FunicularResult:
    """A P+F (or P+PQ+F) mesh with its forces (Section 3.2.3).

    Attributes
    ----------
    mesh : the optimised quad mesh M₁.
    forces : (E,) force densities per ``mesh.edges`` (w > 0 compression).
    loads : (n,) vertex loads p_i of the area load at the optimised vertices.
    supports : sorted support vertex indices.
    planes, plane_normals, plane_offsets : the plane constraints and their planes n · x = o.
    optimized : the optimiser's :class:`~solver.core.problem.Result`.
    design : the design surface M (None for :func:`pp_pq_f_paraboloid`).
    design_forces : the design's force densities (per ``design.edges``) and their residual.
    airy : the design's Airy surface Φ', fitted to the design.
    airy_mesh : the remeshed Airy quad mesh Φ₁ (before the projection).
    rationalized : the P+PQ run on Φ' (vertical planes), or None.
    report : see :func:`funicular_report`.
    """

    mesh: QuadMesh
    forces: np.ndarray
    loads: np.ndarray
    supports: np.ndarray
    planes: tuple[PlaneConstraint, ...]
    plane_normals: np.ndarray
    plane_offsets: np.ndarray
    optimized: Result
    design: TriangleSurface | None = None
    design_forces: ForceResult | None = None
    airy: AirySurface | None = None
    airy_mesh: QuadMesh | None = None
    rationalized: RationalizeResult | None = None
    report: dict = field(default_factory=dict)

    @property
    def vertices(self) -> np.ndarray:
        return self.mesh.vertices


def funicular_report(
    mesh: QuadMesh, forces, supports, loads, planes, *, reference=None, pq: bool = False
) -> dict:
    """The figures of a funicular quad mesh (Section 3, Sec. 5.2).

    ``equilibrium_max_over_mean_load`` / ``..._mean_...``: ‖Σ_j w_ij (v_i − v_j) − (0, 0, p_i)‖
    over the free vertices, divided by their mean load; ``delta_P_max``: δ_P of the constrained
    planes (and per family); ``delta_f_max`` (the target with ``pq``; ``delta_f_polygons_max``
    of the boundary polygons of a mesh cut to its supported boundary); distance to the
    reference over its bounding-box diagonal; counts of compression (w > 0), tension (w < 0)
    and zero edges, and of the edges between two supports (which carry nothing to a free
    vertex).
    """
    v = mesh.vertices
    w = np.asarray(forces, np.float64)
    supp = np.asarray(supports, np.int64)
    free = np.setdiff1d(np.arange(mesh.n_vertices), supp)
    res = equilibrium_residual(v, mesh.edges, w, supp, loads)
    mean_load = float(np.abs(loads[free]).mean()) if free.size else 0.0
    norms = np.linalg.norm(res[free], axis=1)
    ref = mean_load if mean_load > 0 else 1.0
    df = face_planarity(v, mesh.faces)
    dpoly = polygon_planarity(v, mesh.polygons) if mesh.n_polygons else np.zeros(0)
    dp = polyline_planarity(v, [pc.vertices for pc in planes]) if planes else np.zeros(0)
    fams = {
        f.name: polyline_planarity(v, [pl.vertices for pl in f.polylines]) for f in mesh.families
    }
    supported = np.zeros(mesh.n_vertices, bool)
    supported[supp] = True
    inactive = supported[mesh.edges[:, 0]] & supported[mesh.edges[:, 1]]
    rep = {
        "V": mesh.n_vertices,
        "F": int(mesh.n_faces + mesh.n_polygons),
        "quads": int(mesh.n_faces),
        "polygons": int(mesh.n_polygons),
        "E": int(mesh.edges.shape[0]),
        "supports": int(supp.size),
        "mean_load": mean_load,
        "total_load": float(np.asarray(loads, float)[free].sum()),
        "equilibrium_max_over_mean_load": float(norms.max() / ref) if norms.size else 0.0,
        "equilibrium_mean_over_mean_load": float(norms.mean() / ref) if norms.size else 0.0,
        "delta_P_max": float(dp.max()) if dp.size else 0.0,
        "delta_P_family_max": {k: float(a.max()) if a.size else 0.0 for k, a in fams.items()},
        "delta_f_max": float(df.max()),
        "delta_f_mean": float(df.mean()),
        "delta_f_polygons_max": float(dpoly.max()) if dpoly.size else 0.0,
        "pq": bool(pq),
        "compression_edges": int((w > 0).sum()),
        "tension_edges": int((w < 0).sum()),
        "zero_edges": int((w == 0).sum()),
        "compression_edges_active": int(((w > 0) & ~inactive).sum()),
        "tension_edges_active": int(((w < 0) & ~inactive).sum()),
        "zero_edges_active": int(((w == 0) & ~inactive).sum()),
        "edges_between_supports": int(inactive.sum()),
        "force_density_range": [float(w.min()), float(w.max())],
    }
    if reference is not None:
        rv, rf = reference
        rv = np.asarray(rv, np.float64)
        diag = float(np.linalg.norm(rv.max(axis=0) - rv.min(axis=0)))
        d = distance_to_reference(v, rv, np.asarray(rf, np.int64))
        rep["distance_mean_over_diagonal"] = float(d.mean() / diag)
        rep["distance_max_over_diagonal"] = float(d.max() / diag)
    return rep


def one_sign(figures: dict, sign: str) -> bool:
    """Whether every edge with a free end carries force of ``sign`` ("compression" or
    "tension") in :func:`funicular_report`'s ``figures`` (an edge between two supports carries
    nothing to a free vertex and is not counted)."""
    other = "tension" if sign == "compression" else "compression"
    return figures[f"{other}_edges_active"] + figures.get("zero_edges_active", 0) == 0


def target_ratio(
    result: Result, supports: np.ndarray, area_load: float, plan_load: bool, pq: bool, tol: float
) -> float:
    """The worst of the targets as a ratio to its bound (below 1: all met): the
    equilibrium residual over ``tol`` times the mean load, δ_P and with ``pq`` δ_f over 1e-3."""
    mesh = result.mesh
    loads = area_load * mesh.vertex_areas(plan=plan_load)
    free = np.setdiff1d(np.arange(mesh.n_vertices), supports)
    if free.size == 0 or result.forces is None:
        return 0.0
    res = equilibrium_residual(mesh.vertices, mesh.edges, result.forces, supports, loads)
    ref = float(np.abs(loads[free]).mean()) or 1.0
    ratios = [float(np.linalg.norm(res[free], axis=1).max()) / ref / tol]
    planes = [pc.vertices for pc in result.planes]
    if planes:
        ratios.append(float(polyline_planarity(mesh.vertices, planes).max()) / 1e-3)
    if pq:
        ratios.append(float(face_planarity(mesh.vertices, mesh.faces).max()) / 1e-3)
        if mesh.n_polygons:
            ratios.append(float(polygon_planarity(mesh.vertices, mesh.polygons).max()) / 1e-3)
    return max(ratios)


def route_record(
    design: TriangleSurface,
    mesh: QuadMesh,
    *,
    pq: bool,
    walls: bool,
    conforming: bool,
    supported: bool,
    curved: bool,
    cut: Trimmed | None,
    wall_struts: int,
    wall_lines: int,
) -> tuple[list[str], dict]:
    """The notes on the route a P+F run took and the ``boundary`` record of its mesh: cut to
    the walls (``cut``, with the wall struts and wall polylines of P+PQ+F), boundary-conforming
    (``supported``: on a four-sided supported plan; otherwise free edges), or whole quads and
    why (``curved``: P+PQ+F along the curved common conjugate net)."""
    notes = []
    if cut is not None:
        notes.append(
            "the design is supported along its whole boundary: the mesh was cut to the walls "
            "(planar polylines from wall to wall, the faces along the walls "
            + (
                "triangles, whose edges into the mesh are struts in neither family; the rim "
                "slides along the walls while optimised"
                if pq
                else "polygons"
            )
            + "), every vertex on the walls is a support"
        )
    if supported:
        notes.append(
            "the design is supported along its whole boundary, a four-sided plan: the quad mesh was "
            "built boundary-conforming, its boundary rows on the supported sides, with vertical "
            "planes parallel to (in a pencil through) two opposite sides — the plan's axis that keeps "
            "the conjugate angle on the Airy surface as large as the best direction's"
        )
    elif conforming:
        notes.append(
            "the design is supported at four corners with free edges between them: the quad mesh was "
            "built boundary-conforming, its boundary rows run along the free edges (U-lines in a "
            "pencil of planes through the best-fit planes of two opposite free edges, V-lines "
            "conjugate on the Airy surface), so every free boundary vertex lies on a force-carrying "
            "boundary polyline and the corners are the supports (paper Sec. 3.1, Fig. 9)"
        )
    elif not walls:
        notes.append(
            "the design has unsupported boundary vertices and the given planes do not follow its "
            "free edges: a V-line that ends at a free vertex carries no force there (its only V-edge "
            "must have no component across the U-plane), and a U-line that ends at a free vertex "
            "needs V-edges with force; a remeshed boundary that follows neither family (a staircase) "
            "therefore cannot be in equilibrium exactly (Sec. 3.1: a free edge must be a "
            "force-carrying mesh polyline, its ends supported).  For a design supported at four "
            "corners, --auto K (planes not given) builds a boundary-conforming remesh instead"
        )
    if cut is not None:
        boundary = boundary_report(design, mesh.vertices, mesh, cut, "")
        # P+PQ+F: the wall panels made triangles (new edges from the walls into the mesh), and
        # the polylines grazing a wall that are part of it (no plane constraint, no beam)
        boundary["wall_struts"] = wall_struts
        boundary["wall_polylines"] = wall_lines
    elif conforming:
        boundary = {
            "trimmed": False,
            "reason": "boundary-conforming: the grid's boundary rows follow the design's",
        }
    elif not walls:
        boundary = {
            "trimmed": False,
            "reason": "the design is not supported along its whole boundary (walls)",
        }
    elif pq and curved:
        covered = float(mesh.vertex_areas().sum() / design.face_areas.sum())
        boundary = {
            "trimmed": False,
            "reason": (
                "P+PQ+F along the curved common conjugate net: a grid of whole quads, not cut "
                "to the walls (the net is not continued past them)"
            ),
            "area_ratio": covered,
        }
        if covered < 0.98:
            notes.append(
                f"P+PQ+F: the mesh covers {100 * covered:.0f} % of the design's area: the "
                "common conjugate net of the design and its Airy surface turns into the "
                "plan's corners, and its cells that fold in plan were left out (Sec. 3.2.2)"
            )
    else:
        boundary = {
            "trimmed": False,
            "reason": "not cut (--no-trim), or the route keeps a grid of whole quads",
        }
    boundary.update(folds_record(mesh))
    if boundary["flipped_faces"]:
        where = boundary["flipped_where"]
        notes.append(
            f"{boundary['flipped_faces']} face(s) of the mesh turn over in plan (the largest, "
            f"{boundary['flipped_area_max']:.2g} m², at ({where[0]:.3g}, {where[1]:.3g})): a "
            "panel there folds back over its neighbour, "
            "it cannot be built as it is (on a mesh cut to its walls mostly a wall triangle "
            "whose wall points slid past each other)"
        )
    return notes, boundary
