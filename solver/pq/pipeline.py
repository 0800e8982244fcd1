"""P+PQ rationalisation of a given surface, end to end (paper Section 2.2.1, Fig. 7).

The stages, each a function of its own module:

1. curvature by jet fitting at the face barycentres (:mod:`solver.pq.curvature`);
2. the (d, θ) quality map of vertical planes (:mod:`solver.quality`);
3. the plane family: from picked (d, θ) points (interpolated), from general planes, or chosen
   automatically (:mod:`solver.planes`), with the envelope and asymptotic warnings;
4. the conjugate field guided by the planes and the field-aligned quad grid
   (:mod:`solver.pq.field`, :mod:`solver.pq.remesh`);
5. optimisation: planar U-lines (P), planar faces (PQ), fairness, closest-point and
   tangent-plane proximity (:mod:`solver.optimize`), the planes kept vertical or freed.

:func:`iter_rationalize` is a generator that yields a :class:`Stage` when a stage starts and
every optimiser :class:`~solver.optimize.Progress`, and returns a :class:`RationalizeResult`.
"""

from __future__ import annotations

import time
from collections.abc import Generator
from dataclasses import dataclass
from dataclasses import field as dc_field

import numpy as np

from solver.core.errors import InputError
from solver.core.metrics import distance_to_reference, face_planarity, polyline_planarity
from solver.core.optimize import iter_solve
from solver.core.planes import PlaneFamily, family_from_planes, surface_d_span
from solver.core.problem import PlaneConstraint, Problem, Progress, Result, Weights
from solver.core.stages import Stage, drain
from solver.core.surface import TriangleSurface
from solver.pq.curvature import SurfaceCurvature, jet_fit_curvature
from solver.pq.field import ConjugateField, conjugate_field, plane_parameter
from solver.pq.plane_choice import (
    FamilyWarning,
    auto_vertical_family,
    check_family,
    interpolate_vertical,
    spacing_for_edge_length,
)
from solver.pq.quality import QualityMap, quality_map
from solver.pq.remesh import RemeshResult, remesh

__all__ = [
    "DEFAULT_WEIGHTS",
    "broken_mesh_message",
    "PlaneSpec",
    "RationalizeOptions",
    "RationalizeResult",
    "iter_rationalize",
    "rationalize",
]

# After Table 2, Figs. 8(b, d): λ1 = 1 (P), λ2 = 5 (PQ), λ5 = 0.1 (fairness), λ7 = 0.3 (tangent
# proximity); a little closest-point proximity keeps vertices from sliding along the surface.
# Measured on the examples (edge length = diagonal / 40): δ_f max 2e-5 (dome) to 3e-4 (wave)
# with these weights, against 7e-5 to 1e-3 with λ2 = 1, λ5 = 0.15.
DEFAULT_WEIGHTS = Weights(pp=1.0, pq=5.0, fair=0.1, prox=0.02, prox_tan=0.3)


@dataclass(frozen=True, kw_only=True)
class PlaneSpec:
    """How the planes are chosen: exactly one of ``picks``, ``normals``/``offsets`` or ``auto``.

    ``picks``: (d, θ) points of the quality map (θ in radians), interpolated into a family of
    ``n_planes`` vertical planes (by default as many as give the target edge length);
    ``normals``/``offsets``: general planes, used as given (sorted along the family);
    ``auto``: the number of vertical planes to choose automatically.
    """

    picks: tuple[tuple[float, float], ...] | None = None
    normals: np.ndarray | None = None
    offsets: np.ndarray | None = None
    auto: int | None = None
    n_planes: int | None = None

    def __post_init__(self):
        given = [self.picks is not None, self.normals is not None, self.auto is not None]
        if sum(given) != 1:
            raise InputError(
                "give the planes in exactly one way: picks (d, theta), planes (normal, offset) or auto K"
            )
        if self.picks is not None and len(self.picks) == 0:
            raise InputError("no planes were picked")
        if self.auto is not None and self.auto < 2:
            raise InputError("--auto needs at least 2 planes")
        if self.n_planes is not None and self.n_planes < 2:
            raise InputError("a plane family needs at least 2 planes")


@dataclass(frozen=True, kw_only=True)
class RationalizeOptions:
    planes: PlaneSpec
    edge_length: float | None = None  # default: bounding-box diagonal / 40
    weights: Weights = DEFAULT_WEIGHTS
    plane_mode: str = "vertical"  # "vertical" keeps n_z = 0; "free" lets the planes tilt
    iterations: int = 10
    jet_degree: int = 2
    jet_rings: int = 2
    n_d: int = 200
    n_theta: int = 180
    min_alpha_deg: float = 10.0

    def __post_init__(self):
        if self.plane_mode not in ("vertical", "free"):
            raise InputError(f"plane mode must be 'vertical' or 'free', got {self.plane_mode!r}")
        if self.edge_length is not None and not (
            np.isfinite(self.edge_length) and self.edge_length > 0
        ):
            raise InputError(f"the edge length must be a positive number, got {self.edge_length!r}")
        if self.iterations < 0:
            raise InputError("iterations must be >= 0")


@dataclass(frozen=True, eq=False)
class RationalizeResult:
    surface: TriangleSurface
    curvature: SurfaceCurvature
    quality: QualityMap
    family: PlaneFamily
    warnings: tuple[FamilyWarning, ...]
    field: ConjugateField
    remeshed: RemeshResult
    optimized: Result
    planes: tuple[PlaneConstraint, ...]
    report: dict = dc_field(default_factory=dict)


def _choose_family(surface, curv, qmap, opts: RationalizeOptions, edge_length: float):
    spec = opts.planes
    info: dict = {}
    if spec.auto is not None:
        fam, rep = auto_vertical_family(
            surface, curv, qmap, spec.auto, min_alpha_deg=opts.min_alpha_deg
        )
        info = {
            "auto": {
                "theta_deg": float(np.degrees(rep.theta)),
                "worst_alpha_deg": float(np.degrees(rep.worst_alpha)),
                "worst_location": rep.worst_location.tolist(),
                "varied": bool(rep.varied),
            }
        }
        return fam, info
    if spec.normals is not None:
        fam = family_from_planes(spec.normals, spec.offsets, centroid=qmap.centroid)
        return fam, info
    picks = np.asarray(spec.picks, float).reshape(-1, 2)
    n = spec.n_planes
    if n is None:
        n = spacing_for_edge_length(surface, picks, edge_length, centroid=qmap.centroid)
    n = max(int(n), len(np.unique(picks, axis=0)), 2)
    d_span = (
        surface_d_span(surface, float(picks[0, 1]), centroid=qmap.centroid)
        if len(picks) == 1
        else None
    )
    fam = interpolate_vertical(picks, n, centroid=qmap.centroid, d_span=d_span)
    return fam, info


def iter_rationalize(
    surface: TriangleSurface, options: RationalizeOptions
) -> Generator[Stage | Progress, None, RationalizeResult]:
    """Run the P+PQ pipeline; yield stages and optimiser progress; return the result."""
    opts = options
    times: dict[str, float] = {}
    diag = float(surface.bbox_diagonal)
    h = opts.edge_length if opts.edge_length is not None else diag / 40.0

    t = time.perf_counter()
    yield Stage(
        "curvature", f"jet fitting (degree {opts.jet_degree}) on {surface.n_faces} triangles"
    )
    curv = jet_fit_curvature(surface, degree=opts.jet_degree, rings=opts.jet_rings)
    times["curvature"] = time.perf_counter() - t

    t = time.perf_counter()
    yield Stage("quality", f"quality map {opts.n_theta} x {opts.n_d}")
    qmap = quality_map(surface, curv, n_d=opts.n_d, n_theta=opts.n_theta)
    times["quality_map"] = time.perf_counter() - t

    t = time.perf_counter()
    yield Stage("planes", "choosing the plane family")
    family, info = _choose_family(surface, curv, qmap, opts, h)
    warnings = tuple(check_family(surface, curv, family, min_alpha_deg=opts.min_alpha_deg))
    times["planes"] = time.perf_counter() - t

    t = time.perf_counter()
    yield Stage("remesh", f"conjugate field and field-aligned remeshing (edge length {h:.3g})")
    phi = plane_parameter(surface, family.normals, family.offsets)
    cfield = conjugate_field(surface, curv, phi)
    rem = remesh(surface, cfield, phi, planes=family, edge_length=h)
    times["remesh"] = time.perf_counter() - t
    mesh = rem.mesh

    constraints: list[PlaneConstraint] = []
    u_family = mesh.families[0]
    by_index: dict[int, list] = {}
    for pl in u_family.polylines:
        by_index.setdefault(pl.index, []).append(pl.vertices)
    for j, parts in sorted(by_index.items()):
        verts = np.unique(np.concatenate(parts))
        if len(verts) < 3:
            continue
        k = int(rem.plane_index[j])
        constraints.append(
            PlaneConstraint(
                vertices=verts,
                orientation=opts.plane_mode,
                normal=family.normals[k],
                offset=float(family.offsets[k]),
                family="U",
                index=int(j),
            )
        )
    planes = tuple(constraints)

    t = time.perf_counter()
    yield Stage(
        "optimize", f"optimising {mesh.n_vertices} vertices, {len(planes)} planar polylines"
    )
    problem = Problem(
        mesh=mesh, weights=opts.weights, planes=planes, reference=(surface.vertices, surface.faces)
    )
    result = yield from iter_solve(problem, iterations=opts.iterations)
    times["optimize"] = time.perf_counter() - t

    report = _report(surface, mesh, result, rem, family, warnings, times, diag, h, info)
    return RationalizeResult(
        surface=surface,
        curvature=curv,
        quality=qmap,
        family=family,
        warnings=warnings,
        field=cfield,
        remeshed=rem,
        optimized=result,
        planes=planes,
        report=report,
    )


def rationalize(surface: TriangleSurface, options: RationalizeOptions) -> RationalizeResult:
    return drain(iter_rationalize(surface, options))


def _report(
    surface,
    mesh,
    result: Result,
    rem: RemeshResult,
    family: PlaneFamily,
    warnings,
    times,
    diag,
    h,
    info,
) -> dict:
    v = result.vertices
    df = face_planarity(v, mesh.faces)
    fams = {f.name: f for f in result.mesh.families}
    dp = {
        name: polyline_planarity(v, [pl.vertices for pl in f.polylines]) for name, f in fams.items()
    }
    # the planar family is measured per plane (pieces of one section share it)
    dp_planes = polyline_planarity(v, [pc.vertices for pc in result.planes])
    dist = distance_to_reference(v, surface.vertices, surface.faces)
    # flipped or degenerate faces: normal against the reference normal at the closest point
    fc = v[mesh.faces].mean(axis=1)
    _, _, ref_n = surface.closest_points(fc)
    d1 = v[mesh.faces[:, 2]] - v[mesh.faces[:, 0]]
    d2 = v[mesh.faces[:, 3]] - v[mesh.faces[:, 1]]
    fn = np.cross(d1, d2)
    area = 0.5 * np.linalg.norm(fn, axis=1)
    flipped = int(np.sum(np.einsum("ij,ij->i", fn, ref_n) <= 0))
    degenerate = int(np.sum(area < 1e-6 * h * h))
    rep = {
        "V": mesh.n_vertices,
        "F": mesh.n_faces,
        "edge_length_target": h,
        "delta_f_max": float(df.max()),
        "delta_f_mean": float(df.mean()),
        "delta_P_max": {
            "U": float(dp_planes.max()) if dp_planes.size else 0.0,
            "V": float(dp["V"].max()) if dp["V"].size else 0.0,
        },
        "delta_P_constrained_max": float(dp_planes.max()) if dp_planes.size else 0.0,
        "distance_mean_over_diagonal": float(dist.mean() / diag),
        "distance_max_over_diagonal": float(dist.max() / diag),
        "flipped_faces": flipped,
        "degenerate_faces": degenerate,
        "planes": [
            {"normal": n.tolist(), "offset": float(o)}
            for n, o in zip(result.plane_normals, result.plane_offsets, strict=True)
        ],
        "family": {"n_planes": len(family), "vertical": bool(family.vertical)},
        "warnings": [
            {
                "kind": w.kind,
                "message": w.message,
                "location": np.asarray(w.location).tolist(),
                "plane": int(w.plane),
            }
            for w in warnings
        ],
        "iterations": result.iterations,
        "status": result.status,
        "energies": result.energies,
        "backend": result.backend,
        "remesh": {
            "delta_f_max_before": float(rem.stats.planarity_max),
            "alignment_rms": float(rem.stats.alignment_rms),
        },
        "seconds": times,
    }
    rep.update(info)
    rep["meets_tolerances"] = bool(
        rep["delta_f_max"] < 1e-3
        and rep["delta_P_constrained_max"] < 1e-3
        and rep["distance_mean_over_diagonal"] < 5e-3
    )
    return rep


def broken_mesh_message(report: dict) -> str | None:
    """Why a result is not a usable mesh, naming the cause, or None.

    Flipped or degenerate faces always make it unusable; missing the tolerances does when the
    plane family has asymptotic or envelope warnings (the planes, not the optimiser, are the
    cause: the user should choose others).
    """
    bad = []
    causes = [
        w["message"] for w in report.get("warnings", []) if w["kind"] in ("asymptotic", "envelope")
    ]
    if not report.get("meets_tolerances", True) and causes:
        bad.append(f"faces planar only to delta_f = {report['delta_f_max']:.1e} (target 1e-3)")
    if report["flipped_faces"]:
        bad.append(f"{report['flipped_faces']} flipped faces")
    if report["degenerate_faces"]:
        bad.append(f"{report['degenerate_faces']} degenerate faces")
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
