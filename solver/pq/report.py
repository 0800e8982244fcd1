"""The report of a P+PQ or P+90° run (paper Sec. 5.2): the mesh's figures, the targets a usable
mesh meets, the coverage of a mesh cut to its design's boundary, and why a result is no mesh.

:func:`pq_report` is what :func:`solver.pq.pipeline.iter_rationalize` returns in its result;
:func:`mesh_figures` and :func:`midline_report` measure a mesh the window shows without a run's
own report.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from solver.core.angles import angle_histogram, midline_angles
from solver.core.mesh import QuadMesh
from solver.core.metrics import (
    distance_to_reference,
    face_planarity,
    polygon_planarity,
    polyline_planarity,
)
from solver.core.planes import PlaneFamily
from solver.core.problem import Result
from solver.core.surface import TriangleSurface
from solver.pq.coverage import coverage_figures
from solver.pq.plane_choice import FamilyWarning
from solver.pq.remesh import RemeshResult

if TYPE_CHECKING:  # pragma: no cover
    from solver.pq.pipeline import Trimmed

__all__ = [
    "MIN_AREA_COVERED",
    "MIN_TRIMMED_COVERED",
    "ORTHOGONAL_TARGETS",
    "TARGETS",
    "boundary_report",
    "broken_mesh_message",
    "mesh_figures",
    "midline_report",
    "pq_report",
]

# what a usable P+PQ mesh has at the least (the paper's tolerances, Sec. 5.2), whether or not the
# run converged to its own tolerance (``RationalizeOptions.tolerance``, 1e-6 by default)
TARGETS = {"delta_f": 1e-3, "delta_P": 1e-3, "distance_mean": 5e-3}
# what a usable P+90° mesh has at the least: its midlines' deviation from 90° (Fig. 16)
ORTHOGONAL_TARGETS = {"midline_mean_deg": 0.5, "midline_max_deg": 2.0}
# a result covering less than this of the design's area between the first and the last plane
# is not a rationalisation of it (a grid broken by a hole, planes that cut the surface in
# closed loops): the remesh keeps only the largest connected piece of the grid
MIN_AREA_COVERED = 0.5
# a mesh cut to the design's outline covers all of it (measured on the designer-style roofs:
# 99.6-100 %); less than this is a grid broken by the remesh (planes along asymptotic
# directions: the saddle of the examples at 45° keeps 59 %)
MIN_TRIMMED_COVERED = 0.9


def mesh_figures(surface: TriangleSurface, vertices: np.ndarray, mesh, planes) -> dict:
    """The figures of a P+PQ mesh at ``vertices`` (Sec. 5.2), as :func:`pq_report` gives them:
    its counts, δ_f of the quads and of the boundary polygons, δ_P of the ``planes``' polylines
    and the distance to the reference over its diagonal."""
    v = vertices
    df = face_planarity(v, mesh.faces)
    dpoly = polygon_planarity(v, mesh.polygons)
    dp = polyline_planarity(v, [pc.vertices for pc in planes])
    dist = distance_to_reference(v, surface.vertices, surface.faces)
    diag = float(surface.bbox_diagonal)
    return {
        "V": int(mesh.n_vertices),
        "F": int(mesh.n_faces + mesh.n_polygons),
        "quads": int(mesh.n_faces),
        "polygons": int(mesh.n_polygons),
        "delta_f_max": float(df.max()) if df.size else 0.0,
        "delta_f_mean": float(df.mean()) if df.size else 0.0,
        "delta_f_polygons_max": float(dpoly.max()) if dpoly.size else 0.0,
        "delta_P_constrained_max": float(dp.max()) if dp.size else 0.0,
        "distance_mean_over_diagonal": float(dist.mean() / diag),
        "distance_max_over_diagonal": float(dist.max() / diag),
    }


def pq_report(
    surface: TriangleSurface,
    result: Result,
    *,
    remeshed: RemeshResult | None = None,
    family: PlaneFamily | None = None,
    warnings: Sequence[FamilyWarning] = (),
    seconds: dict[str, float] | None = None,
    edge_length: float | None = None,
    trimmed: Trimmed | None = None,
    trim_note: str = "",
    face_kind: str = "planar",
) -> dict:
    """The figures of a P+PQ result (Sec. 5.2): δ_f, δ_P, distance to the reference, faults;
    of a P+90° result also the midline angles (Fig. 16), which then
    take the place of δ_f in ``meets_tolerances`` (``face_kind="orthogonal"``).

    ``delta_P_max`` gives δ_P per family (of every polyline), ``delta_P_constrained_max`` over
    the planar polylines, measured per plane (the pieces of one section share it).  Flipped
    faces have a normal against the reference's at their closest point; degenerate ones an
    area below 1e-6 h² (h the target edge length, or the mean edge length).
    """
    v = result.vertices
    mesh = result.mesh
    faces = mesh.faces
    figures = mesh_figures(surface, v, mesh, result.planes)
    families = {f.name: f for f in mesh.families}
    dp = {
        name: polyline_planarity(v, [pl.vertices for pl in f.polylines])
        for name, f in families.items()
    }
    centres = v[faces].mean(axis=1)
    _, _, ref_normals = surface.closest_points(centres)
    cross = np.cross(v[faces[:, 2]] - v[faces[:, 0]], v[faces[:, 3]] - v[faces[:, 1]])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    mesh_area = float(area.sum() + mesh.polygon_areas(v).sum())
    h = edge_length if edge_length is not None else mesh.mean_edge_length(v)
    report: dict[str, Any] = {
        "mode": "pq",
        **figures,
        "edge_length_target": float(h),
        "delta_P_max": {
            name: float(dp[name].max()) if dp[name].size else 0.0 for name in ("U", "V")
        },
        "flipped_faces": int(np.sum(np.einsum("ij,ij->i", cross, ref_normals) <= 0))
        + _flipped_polygons(surface, v, mesh),
        "degenerate_faces": int(np.sum(area < 1e-6 * h * h)),
        # two vertices run together (a strip closed between two planes)
        "collapsed_edges": int(np.sum(mesh.edge_lengths(v) < 1e-3 * h)),
        "planar_polylines": len(result.planes),
        "area_covered": (
            mesh_area / float(surface.area)
            if trimmed is not None
            else _area_covered(surface, mesh_area, family)
        ),
        "planes": [
            {"normal": n.tolist(), "offset": float(o)}
            for n, o in zip(result.plane_normals, result.plane_offsets, strict=True)
        ],
        "warnings": [
            {
                "kind": w.kind,
                "message": w.message,
                "location": np.asarray(w.location).tolist(),
                "plane": int(w.plane),
            }
            for w in warnings
        ],
        **result.summary(),
        "energies": {k: float(x) for k, x in result.energies.items()},
        "backend": result.backend,
        "seconds": dict(seconds or {"optimize": float(result.seconds)}),
    }
    if family is not None:
        report["family"] = {"n_planes": len(family), "vertical": bool(family.vertical)}
        if trimmed is not None:
            # the family continued at its end planes' spacing so the mesh reaches the boundary
            report["family"]["continued_past_the_ends"] = int(trimmed.continued)
    if remeshed is not None:
        report["remesh"] = {
            "delta_f_max_before": float(remeshed.stats.planarity_max),
            "alignment_rms": float(remeshed.stats.alignment_rms),
            "alignment_weight": float(remeshed.stats.alignment_weight),
            "stretched_share": float(remeshed.stats.stretched),
        }
    report["boundary"] = boundary_report(surface, v, mesh, trimmed, trim_note)
    report["faces"] = face_kind
    common = bool(
        figures["delta_P_constrained_max"] <= TARGETS["delta_P"]
        and figures["distance_mean_over_diagonal"] <= TARGETS["distance_mean"]
    )
    if face_kind == "orthogonal":
        report["midline_deviation_deg"] = midline_report(v, faces_of=mesh.faces)
        m = report["midline_deviation_deg"]
        report["meets_tolerances"] = bool(
            common
            and m["mean"] <= ORTHOGONAL_TARGETS["midline_mean_deg"]
            and m["max"] <= ORTHOGONAL_TARGETS["midline_max_deg"]
        )
    else:
        report["meets_tolerances"] = bool(
            common
            and figures["delta_f_max"] <= TARGETS["delta_f"]
            and figures["delta_f_polygons_max"] <= TARGETS["delta_f"]
        )
    return report


def midline_report(v: np.ndarray, *, faces_of: np.ndarray, bins: int = 9) -> dict:
    """The deviation of the quads' midline angles from 90° in degrees (Fig. 16): mean, max
    and a histogram over 0–``bins``° in 1° bins (the last bin holds everything above)."""
    dev = 90.0 - midline_angles(v, faces_of) if len(faces_of) else np.zeros(0)
    counts, edges = angle_histogram(np.minimum(dev, bins - 1e-9), bins=bins, lo=0.0, hi=bins)
    return {
        "mean": float(dev.mean()) if dev.size else 0.0,
        "max": float(dev.max()) if dev.size else 0.0,
        "histogram": {"counts": counts.tolist(), "edges_deg": edges.tolist()},
    }


def boundary_report(
    surface: TriangleSurface, v: np.ndarray, mesh: QuadMesh, trimmed: Trimmed | None, note: str
) -> dict:
    """Whether the mesh was cut to the design's outline, and its coverage figures."""
    if trimmed is None:
        return {"trimmed": False, "reason": note or "the mesh was not cut to the outline"}
    cut = trimmed.result
    figures = coverage_figures(
        mesh,
        v,
        trimmed.outline,
        design_area=float(surface.area),
        planar_polylines=[pl.vertices for pl in mesh.families[0].polylines],
    )
    return {
        "trimmed": True,
        **figures,
        "corners": int(cut.corner_vertices.size),
        "on_boundary": int(cut.boundary_vertices.size),
        "trimming": dict(cut.stats),
        "warnings": [
            {"kind": w.kind, "message": w.message, "location": np.asarray(w.location).tolist()}
            for w in cut.warnings
        ],
    }


def _area_covered(surface: TriangleSurface, mesh_area: float, family: PlaneFamily | None) -> float:
    """The mesh's area over the design's between the family's first and last plane (the part
    a grid between those planes can cover; all of it without a family)."""
    areas = surface.face_areas
    if family is not None and len(family) >= 2:
        phi = family.fractional_index(surface.barycenters)
        areas = areas[(phi >= 0.0) & (phi <= len(family) - 1)]
    design = float(areas.sum())
    return mesh_area / design if design > 0 else 1.0


def _flipped_polygons(surface: TriangleSurface, v: np.ndarray, mesh: QuadMesh) -> int:
    """The polygons (faces that are not quads) whose normal (their vector area) turns away
    from the design's at their centre."""
    if not mesh.polygons:
        return 0
    flat, _, _, pid = mesh.polygon_corners()
    count = np.bincount(pid)
    centre = np.stack([np.bincount(pid, weights=v[flat, k]) for k in range(3)], 1)
    _, _, ref = surface.closest_points(centre / count[:, None])
    normal = mesh.polygon_vector_areas(v)
    return int(np.sum(np.einsum("ij,ij->i", normal, ref) <= 0))


def broken_mesh_message(report: dict) -> str | None:
    """Why a result is not a usable mesh, naming the cause, or None.

    Flipped or degenerate faces always make it unusable, and so do no planar polyline at all
    and a mesh covering less than :data:`MIN_AREA_COVERED` of the design's area (what is left
    of a grid broken by a hole or cut by planes in closed loops; :data:`MIN_TRIMMED_COVERED` for
    a mesh cut to the design's boundary); missing the tolerances does
    when the plane family has asymptotic or envelope warnings (the planes, not the optimiser,
    are the cause: the user should choose others).
    """
    bad = []
    if report.get("planar_polylines", 1) == 0:
        bad.append("no planar polyline")
    covered = report.get("area_covered", 1.0)
    trimmed = bool(report.get("boundary", {}).get("trimmed"))
    if trimmed and covered < MIN_TRIMMED_COVERED:
        bad.append(
            f"{report['F']} faces covering only {100 * covered:.0f} % of the design's area "
            f"(a mesh cut to the design's boundary covers at least "
            f"{100 * MIN_TRIMMED_COVERED:.0f} %)"
        )
    elif not trimmed and covered < MIN_AREA_COVERED:
        bad.append(
            f"{report['F']} faces covering only {100 * covered:.0f} % of the design's area "
            f"between the first and the last plane (at least {100 * MIN_AREA_COVERED:.0f} %)"
        )
    causes = [
        w["message"] for w in report.get("warnings", []) if w["kind"] in ("asymptotic", "envelope")
    ]
    if not report.get("meets_tolerances", True) and causes:
        if report.get("faces") == "orthogonal":
            m = report["midline_deviation_deg"]
            bad.append(
                f"polylines planar to delta_P = {report['delta_P_constrained_max']:.1e} and "
                f"midlines within {m['max']:.2g}° of 90°"
            )
        else:
            bad.append(
                f"faces planar only to delta_f = {report['delta_f_max']:.1e} "
                f"(target {TARGETS['delta_f']:.0e})"
            )
    if report["flipped_faces"]:
        bad.append(f"{report['flipped_faces']} flipped faces")
    holes = report.get("boundary", {}).get("holes_in_the_mesh", 0)
    if holes:
        p = report["boundary"]["hole_place"]
        bad.append(
            f"{holes} hole(s) where the design has none (one near "
            f"({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g}): the remeshed grid has no faces there)"
        )
    if report["degenerate_faces"]:
        bad.append(f"{report['degenerate_faces']} degenerate faces")
    if report.get("collapsed_edges"):
        bad.append(f"{report['collapsed_edges']} edges collapsed to less than 1e-3 of an edge")
    if not bad:
        return None
    why = (
        (
            " — the planes are not a good family for this surface: "
            + causes[0]
            + (f" (and {len(causes) - 1} more warnings)" if len(causes) > 1 else "")
        )
        if causes
        else ""
    )
    return (
        "the optimised mesh has "
        + " and ".join(bad)
        + why
        + "; choose other planes on the quality map"
    )
