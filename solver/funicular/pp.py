"""PP+F: funicular meshes whose two families of polylines are both planar (paper Sec. 6.3,
Table 3, form-finding).

The paper names the route and leaves it: "take a P+F mesh and its respective force density as
initialization, then it would be possible to find the very restricted PP+F meshes with shape
deviation through optimization".  Here a P+F result (:func:`solver.funicular.pipeline.
iter_pf_remesh`) is optimised again with

- E_PP on both families, hard: the U planes of the P+F run, and one plane per V *beam*, a run
  of a V polyline from a support to the next with free vertices between (a V polyline that
  follows a curved wall for a few vertices cannot lie in one plane there, and its wall edges
  carry nothing);
- E_static, hard, with the force densities as variables (their sign kept);
- fairness and a soft closeness to the design (λ7 off: the shape may move, it is form-finding);
- the supports: on a design supported along its walls they slide along them, held exactly on
  them (a hard constraint, :class:`~solver.core.energies.boundary.BoundaryCurve`), since the
  vertical planes of the V beams must reach the walls where the beams end; other supports
  (corners) stay where they are.

With vertical planes in both families the top view is a net of straight lines, and horizontal
equilibrium makes the horizontal thrust constant along each line: the net is a grid of arches,
the shape follows from the thrusts (measured on the vaults of the tests: the mean distance to
the design 0.05–0.08 % of the diagonal).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Generator, Mapping
from typing import Any

import numpy as np

from solver.core.errors import InputError, SolverError
from solver.core.mesh import QuadMesh
from solver.core.metrics import distance_to_reference, polyline_planarity
from solver.core.optimize import iter_solve
from solver.core.problem import PlaneConstraint, Problem, Result, SolveOptions, Weights
from solver.core.stages import Stage
from solver.funicular.arches import ArchGrid, cut_arches, straight_arches
from solver.funicular.report import FunicularResult, funicular_report, one_sign
from solver.funicular.walls import folds_record
from solver.pq.outline import OutlineError, design_outline

__all__ = [
    "PPF_TARGETS",
    "PPF_WEIGHTS",
    "V_PLANE_MODES",
    "beam_constraints",
    "check_v_planes",
    "iter_pp_f",
]

# λ of the PP+F pass: planarity and equilibrium (the constraints, met exactly by the constraint
# phase), fairness as in P+F, closeness to the design soft and without the tangent term, the
# supports pulled onto their walls.  Fairness is higher than P+F's: it keeps the nodes from
# bunching where the straightened V beams meet a wall at a grazing angle (measured, L-plan vault
# at 24 planes, 410 vertices: stalled at 2e-2 of the mean load with λ5 = 0.1, converged with
# 0.5; the ellipse, L and courtyard vaults at 12 planes converge with either).  Finer grids
# still stall: the courtyard at 24 planes at 1.3e-3, the L at 36 planes at 2.4e-2.
PPF_WEIGHTS = Weights(pp=1.0, static=5.0, fair=0.5, prox=0.2, prox_tan=0.0, boundary=10.0)
# what a usable PP+F mesh has at the least: both families planar, balanced, and
# within this mean distance of the design (over its diagonal)
PPF_TARGETS = {"delta_P": 1e-3, "equilibrium": 1e-3, "distance_mean": 0.05}
# constraint-phase steps of the PP+F pass (the optimiser's default is 20): on finer grids the
# equilibrium needs more (measured: the courtyard vault at 24 planes stopped at 3.4e-3 of the
# mean load after 20)
PROJECTION_ITERATIONS = 60
# continuation passes of the PP+F optimisation after its first run (see ``_optimise``)
PP_PASSES = 6
# the V beams' planes: vertical (a grid of arches in plan) or free to tilt
V_PLANE_MODES = ("vertical", "free")


def beam_constraints(
    mesh: QuadMesh, supports, orientation: str = "vertical"
) -> tuple[PlaneConstraint, ...]:
    """One plane constraint per V beam: each run of a V polyline from a support (or its end)
    to the next support (or its end) that holds a free vertex and at least three vertices."""
    if orientation not in V_PLANE_MODES:
        raise InputError(
            f"the V planes must be {' or '.join(map(repr, V_PLANE_MODES))}, not {orientation!r}"
        )
    if len(mesh.families) < 2:
        raise InputError("the mesh has no second family of polylines to make planar")
    support = np.zeros(mesh.n_vertices, bool)
    support[np.asarray(supports, np.int64)] = True
    out = []
    for pl in mesh.families[1].polylines:
        idx = np.asarray(pl.vertices, np.int64)
        bounds = np.unique(np.r_[0, np.flatnonzero(support[idx]), idx.size - 1])
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            run = idx[a : b + 1]
            if run.size >= 3 and (~support[run]).any():
                out.append(
                    PlaneConstraint(
                        vertices=run, orientation=orientation, family="V", index=int(pl.index)
                    )
                )
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class _Run:
    """What one PP+F run works from (its P+F result, planes, supports and load)."""

    pf: FunicularResult
    weights: Weights
    u_planes: tuple[PlaneConstraint, ...]
    beams: tuple[PlaneConstraint, ...]
    supports: np.ndarray
    sign: str | None
    curves: tuple[np.ndarray, ...]
    outline: Any  # the walls' Outline (None: no walls, or none in plan)
    u_normals: np.ndarray  # the P+F U planes, as ``pf.planes`` lists them
    u_offsets: np.ndarray
    area_load: float
    plan_load: bool
    walls: bool
    v_planes: str
    before: np.ndarray
    t0: float


def _iter_pp_f_once(
    pf: FunicularResult,
    *,
    area_load: float,
    plan_load: bool,
    walls: bool,
    v_planes: str,
    weights: Weights = PPF_WEIGHTS,
    weight_overrides: Mapping[str, float] | None = None,
    iterations: int = 100,
    tolerance: float = 1e-6,
    exact: bool = True,
) -> Generator[Any, None, FunicularResult]:
    """One PP+F run with V beam planes ``v_planes`` ("vertical" or "free"): see
    :func:`iter_pp_f`."""
    t0 = time.perf_counter()
    design = pf.design
    if design is None:
        raise InputError("PP+F starts from a P+F result that holds its design surface")
    mesh = pf.mesh
    supports = np.asarray(pf.supports, np.int64)
    beams = beam_constraints(mesh, supports, v_planes)
    if not beams:
        raise InputError(
            "the P+F mesh has no V beam with a free vertex between its supports: there is "
            "nothing to make planar (use more planes or a smaller edge length)"
        )
    u_planes = tuple(p for p in pf.planes if p.family != "V")
    wts = weights
    if weight_overrides:
        wts = Weights.from_dict(
            {**wts.as_dict(), **{k: float(v) for k, v in weight_overrides.items()}}
        )
    if wts.static == 0 or wts.pp == 0:
        raise InputError("PP+F needs the planarity (pp) and static weights above 0")
    sign = pf.report.get("force_sign")
    sign = sign if sign in ("compression", "tension") else None
    curves: tuple[np.ndarray, ...] = ()
    outline = None
    if walls:
        curves = tuple(np.asarray(design.vertices[lp], np.float64) for lp in design.boundary_loops)
        h = float(pf.report.get("edge_length_target") or design.bbox_diagonal / 30.0)
        try:
            outline = design_outline(design, edge_length=h)
        except OutlineError:
            outline = None
    u_rows = [k for k, p in enumerate(pf.planes) if p.family != "V"]
    yield Stage(
        "pp",
        f"PP+F: making {len(beams)} V beams planar ({v_planes} planes) beside the "
        f"{len(u_planes)} U planes, in equilibrium",
    )
    before = polyline_planarity(mesh.vertices, [b.vertices for b in beams])
    run = _Run(
        pf=pf,
        weights=wts,
        u_planes=u_planes,
        beams=beams,
        supports=supports,
        sign=sign,
        curves=curves,
        outline=outline,
        u_normals=np.asarray(pf.plane_normals, np.float64)[u_rows],
        u_offsets=np.asarray(pf.plane_offsets, np.float64)[u_rows],
        area_load=float(area_load),
        plan_load=bool(plan_load),
        walls=bool(walls),
        v_planes=v_planes,
        before=before,
        t0=t0,
    )
    arches: ArchGrid | str | None = None
    if v_planes == "vertical" and walls:
        arches = straight_arches(
            mesh,
            pf.forces,
            supports,
            u_planes,
            run.u_normals,
            run.u_offsets,
            beams,
            outline=outline,
            area_load=float(area_load),
            plan_load=bool(plan_load),
            design=pf.design,
        )
    new_supports = supports
    route = "optimised"
    refused: str | None = None  # why the P+F net itself does not straighten
    if isinstance(arches, ArchGrid):
        route = "straight arches"
    elif arches is not None:
        # the P+F net does not straighten: a grid of straight arches cut to the walls
        cut = _cut_grid(run)
        refused = arches
        if isinstance(cut, str):
            arches = f"{arches}; cut to the walls: {cut}"
        else:
            arches, new_supports = cut
            route = "arches cut to the walls"
    if isinstance(arches, ArchGrid):
        yield Stage("pp", f"PP+F: solved directly as {route}")
        result = _arch_result(arches, time.perf_counter() - t0, route)
    else:
        result = yield from _optimise(run, iterations, tolerance, exact)
    why = arches if isinstance(arches, str) else refused
    trimming = arches.trimming if isinstance(arches, ArchGrid) else None
    return _pp_result(run, result, why, route, new_supports, trimming)


# a family within this angle of a straight wall is turned to run along it: a line that
# grazes a wall cuts a long wedge of thin faces beside it
WALL_SNAP_DEG = 3.0


def _along_a_wall(normal: np.ndarray, design) -> np.ndarray:
    """The plan normal of a family of lines, turned to run along the walls' longest straight
    direction within :data:`WALL_SNAP_DEG` of the lines (unchanged if there is none)."""
    xy = np.asarray(design.vertices, np.float64)[:, :2]
    seg = np.concatenate([np.roll(xy[lp], -1, axis=0) - xy[lp] for lp in design.boundary_loops])
    length = np.linalg.norm(seg, axis=1)
    t = seg[length > 0] / length[length > 0, None]
    length = length[length > 0]
    along = np.abs(t @ normal) < np.sin(np.radians(WALL_SNAP_DEG))  # nearly parallel to the lines
    if not along.any():
        return normal
    angle = np.degrees(np.arctan2(t[:, 1], t[:, 0])) % 180.0
    first = int(np.flatnonzero(along)[np.argmax(length[along])])
    same = along & (np.abs((angle - angle[first] + 90.0) % 180.0 - 90.0) < 0.5)
    d = (t[same] * np.sign(t[same] @ t[first])[:, None] * length[same, None]).sum(axis=0)
    d /= np.linalg.norm(d)
    out = np.array([-d[1], d[0]])
    return out * np.sign(out @ normal)


def _cut_grid(run: _Run):
    """:func:`cut_arches` on the P+F U planes: their spacing, and the median thrust of the
    P+F edges; (grid, supports) or why not."""
    pf, design = run.pf, run.pf.design
    assert design is not None
    if run.outline is None:
        return "the design has no outline in plan"
    normals, offsets = run.u_normals, run.u_offsets
    if normals.shape[0] < 2:
        return "fewer than two U planes"
    scale = np.linalg.norm(normals[:, :2], axis=1)
    unit = normals[:, :2] / scale[:, None]
    signs = np.sign(unit @ unit[0])
    unit, offsets = unit * signs[:, None], signs * offsets / scale
    # nearly parallel (the P+F run turns its planes a little): within 5° of each other
    if np.any(np.abs(normals[:, 2]) > 1e-9) or np.any(unit @ unit[0] < np.cos(np.radians(5.0))):
        return "the U planes are not nearly parallel and vertical"
    # one parallel family: the mean direction, through each plane's point nearest the plan's
    # centre (the P+F run turned its planes by up to 2.7° on the L vault at 60 planes, and
    # lines that far apart in angle cross within the plan)
    mean = unit.mean(axis=0)
    mean /= np.linalg.norm(mean)
    mean = _along_a_wall(mean, design)
    centre = np.asarray(design.vertices, np.float64)[:, :2].mean(axis=0)
    foot = centre - (unit @ centre - offsets)[:, None] * unit
    offsets = foot @ mean
    unit = np.repeat(mean[None], offsets.size, 0)
    spacing = float(np.median(np.diff(np.sort(offsets))))
    mesh = pf.mesh
    edges = mesh.edges
    ell = np.linalg.norm(mesh.vertices[edges[:, 0], :2] - mesh.vertices[edges[:, 1], :2], axis=1)
    thrust = float(np.median(np.asarray(pf.forces) * ell))
    if not spacing > 0 or not thrust > 0:
        return "the P+F planes or thrusts give no spacing or no compression"
    return cut_arches(
        design,
        run.outline,
        unit,
        offsets,
        spacing=spacing,
        thrust=thrust,
        area_load=run.area_load,
        plan_load=run.plan_load,
    )


def _arch_result(arches: ArchGrid, seconds: float, route: str) -> Result:
    """The optimiser's result record for a grid of straight arches (no iteration ran)."""
    mesh = arches.mesh
    return Result(
        mesh=mesh,
        vertices=mesh.vertices,
        face_normals=None,
        plane_normals=arches.normals,
        plane_offsets=arches.offsets,
        planes=arches.planes,
        forces=arches.forces,
        loads=arches.loads,
        energies={},
        history=(),
        iterations=0,
        status="converged",
        message=(
            f"solved directly as {route}: both families in vertical planes "
            f"and the heights from the vertical equilibrium ({arches.load_iterations} load "
            "updates), no optimisation"
        ),
        backend="scipy",
        seconds=seconds,
        n_variables=int(mesh.n_vertices + arches.thrusts.size),
        n_constraints=0,
        weighted_energies=None,
    )


def _optimise(
    run: _Run, iterations: int, tolerance: float, exact: bool
) -> Generator[Any, None, Result]:
    """The PP+F optimisation (the route where straight arches do not exist)."""
    pf, wts, supports, walls, curves = run.pf, run.weights, run.supports, run.walls, run.curves
    u_planes, beams, sign = run.u_planes, run.beams, run.sign
    area_load, plan_load = run.area_load, run.plan_load
    design = pf.design
    assert design is not None
    mesh = pf.mesh
    problem = Problem(
        mesh=mesh,
        weights=wts,
        planes=u_planes + beams,
        reference=(design.vertices, design.faces),
        fixed=None if walls else supports,
        supports=supports,
        area_load=float(area_load),
        plan_load=bool(plan_load),
        forces=np.asarray(pf.forces, np.float64),
        force_sign=sign,
        boundary_curves=curves,
        boundary_vertices=supports if walls else None,
        boundary_hard=bool(walls),
    )
    # fairness is kept through the run (as for P+90°): the planes leave the vertices free to
    # slide along their lines, and only fairness holds the nodes evenly spaced
    options = SolveOptions(
        iterations=iterations,
        tolerance=tolerance,
        exact=exact,
        fair_decay=1.0,
        closeness=None,
        projection_iterations=PROJECTION_ITERATIONS,
    )
    result = yield from iter_solve(problem, options=options)
    if result.status == "diverged":
        raise SolverError(f"the PP+F optimisation failed: {result.message}")
    if result.forces is None:
        raise SolverError("the optimiser returned no forces")
    # continuation: fairness and closeness hold the run at their penalty balance short of the
    # constraints; passes from the last mesh with a tenth of them each time reach them
    # (measured on shells form-found on four corners, 10 x 10 and 12 x 8, 11–20 planes: the
    # one run met the targets on 2 of 8, with the passes 7 of 8 did, the worst at 1.3e-3 of
    # the mean load; the mesh lies 0.24–0.93 % of the diagonal from the design on average).
    # Four passes (down to 1e-4 of the weights) met them on 14 of 16 corner shells (8 x 8 m
    # with 2 m rise, 12 x 8 m with 3 m, 10 x 10 and 12 x 8 m with 14 m; 9–20 planes; the worst
    # δ_P 1.3e-3 and equilibrium 1.1e-3), six passes on 16 of 16 (the worst 5.1e-4, 18 s at
    # most, the mean distance 0.15–3.9 % of the diagonal), eight too but farther from the
    # design (up to 4.9 %)
    best = result
    for k in range(1, PP_PASSES + 1):
        if result.converged or not exact:
            break
        yield Stage("pp", "PP+F: continuation with a tenth of the fairness and closeness")
        again = yield from iter_solve(
            dataclasses.replace(
                problem,
                mesh=result.mesh,
                weights=wts.relaxed(0.1**k),
                forces=result.forces,
                planes=result.planes,
            ),
            options=options,
        )
        if again.status == "diverged" or again.forces is None:
            break
        # every pass runs (the worst measure may rise in one while the residuals fall)
        result = again
        if _worst(result) < _worst(best):
            best = result
    return best


def _worst(result: Result) -> float:
    """A run's worst constraint measure (0 converged)."""
    return 0.0 if result.converged else float((result.worst or {}).get("max", np.inf))


def _boundary_figures(boundary: dict, mesh: QuadMesh, design, planes, outline, trimming) -> dict:
    """The P+F report's boundary figures measured again on the PP+F mesh (its coverage and
    distance to the walls; with a new cut, its counts)."""
    from solver.pq.coverage import coverage_figures

    if outline is None:
        return boundary
    figures = coverage_figures(
        mesh,
        mesh.vertices,
        outline,
        design_area=float(design.area),
        planar_polylines=[p.vertices for p in planes if p.family != "V"],
    )
    out = {**boundary, **figures}
    if trimming is not None:
        out["trimming"] = dict(trimming)
        out["on_boundary"] = int(np.unique(np.concatenate(mesh.boundary_loops())).size)
    return out


def _pp_result(
    run: _Run,
    result: Result,
    refused: str | None,
    route: str,
    supports: np.ndarray,
    trimming: dict | None = None,
) -> FunicularResult:
    """The PP+F result and its report from the solved mesh (any route; ``supports`` are the
    new mesh's; ``refused`` why the P+F net itself has no straight arches)."""
    pf, wts, walls, curves = run.pf, run.weights, run.walls, run.curves
    sign, before = run.sign, run.before
    area_load, plan_load, v_planes, t0 = run.area_load, run.plan_load, run.v_planes, run.t0
    design = pf.design
    assert design is not None
    mesh = pf.mesh
    assert result.forces is not None
    new = result.mesh
    loads = area_load * new.vertex_areas(plan=plan_load)
    figures = funicular_report(
        new,
        result.forces,
        supports,
        loads,
        result.planes,
        reference=(design.vertices, design.faces),
    )
    diag = float(design.bbox_diagonal)
    if new.n_vertices == mesh.n_vertices:
        moved = np.linalg.norm(new.vertices - mesh.vertices, axis=1)
    else:  # a new grid: how far from the P+F mesh
        moved = distance_to_reference(new.vertices, mesh.vertices, mesh.triangulated())
    fam = {
        name: float(
            polyline_planarity(
                new.vertices, [p.vertices for p in result.planes if p.family == name]
            ).max(initial=0.0)
        )
        for name in ("U", "V")
    }
    off_walls = 0.0
    if walls and curves:
        from solver.core.curves import SegmentSet

        a = np.concatenate(curves)
        b = np.concatenate([np.roll(c, -1, axis=0) for c in curves])
        dist, _, _, _ = SegmentSet(a, b, max_length=diag / 50).closest(new.vertices[supports])
        off_walls = float(dist.max() / diag) if dist.size else 0.0
    compression_only = one_sign(figures, "compression") if sign == "compression" else None
    meets = bool(
        max(fam.values()) <= PPF_TARGETS["delta_P"]
        and figures["equilibrium_max_over_mean_load"] <= PPF_TARGETS["equilibrium"]
        and figures["distance_mean_over_diagonal"] <= PPF_TARGETS["distance_mean"]
        and compression_only is not False
    )
    pf_figures = {
        k: pf.report[k]
        for k in (
            "equilibrium_max_over_mean_load",
            "delta_P_max",
            "delta_P_family_max",
            "distance_mean_over_diagonal",
            "distance_max_over_diagonal",
            "iterations",
        )
        if k in pf.report
    }
    pf_figures["delta_P_V_beams_max"] = float(before.max(initial=0.0))
    report = {
        **pf.report,
        **figures,
        **result.summary(),
        "pp": {
            "v_planes": v_planes,
            # straight arches (solved directly) or the optimiser, and why not the former
            "route": route,
            "straight_arches": refused,
            "v_beams": sum(p.family == "V" for p in result.planes),
            "u_planes": sum(p.family != "V" for p in result.planes),
            "delta_P_max": fam,
            "supports": "slide along the walls" if walls else "fixed",
            "supports_off_walls_max_over_diagonal": off_walls,
            "shape_moved": {
                "distance_to_design_mean_over_diagonal": figures["distance_mean_over_diagonal"],
                "distance_to_design_max_over_diagonal": figures["distance_max_over_diagonal"],
                "from_pf_mean_over_diagonal": float(moved.mean() / diag),
                "from_pf_max_over_diagonal": float(moved.max() / diag),
            },
            "compression_only": compression_only,
            "meets_targets": meets,
            "weights": wts.as_dict(),
            "seconds": time.perf_counter() - t0,
        },
        "pf": pf_figures,
        "planes": [
            {"normal": n.tolist(), "offset": float(o), "family": p.family, "index": int(p.index)}
            for n, o, p in zip(
                result.plane_normals, result.plane_offsets, result.planes, strict=True
            )
        ],
        "energies": result.energies,
    }
    report["seconds"] = {**pf.report.get("seconds", {}), "pp": report["pp"]["seconds"]}
    if route == "arches cut to the walls":
        # the grid's U lines are one parallel family: say how far they turned from P+F's
        before_u = run.u_normals[:, :2]
        after_u = np.asarray(result.plane_normals, np.float64)[
            [k for k, p in enumerate(result.planes) if p.family != "V"]
        ][:1, :2]
        cos = np.abs(before_u @ after_u[0]) / np.linalg.norm(before_u, axis=1)
        turned = float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max(initial=0.0))
        report["pp"]["u_planes_turned_deg_max"] = turned
        report["notes"] = [
            *pf.report.get("notes", []),
            "PP+F: the P+F mesh did not straighten into arches, so a grid of straight arches "
            "was cut to the walls; its U planes are one parallel family, turned by up to "
            f"{turned:.2g}° from the P+F planes, and its V planes run at right angles to them",
        ]
    boundary = pf.report.get("boundary")
    if isinstance(boundary, dict) and boundary.get("trimmed"):
        report["boundary"] = _boundary_figures(
            boundary, new, design, result.planes, run.outline, trimming
        )
    # the faces turned over in plan, counted on the PP+F mesh (not the P+F one's count)
    stale = ("flipped_faces", "flipped_where", "flipped_area_max")
    report["boundary"] = {
        **{k: x for k, x in (report.get("boundary") or {}).items() if k not in stale},
        **folds_record(new),
    }
    return dataclasses.replace(
        pf,
        mesh=new,
        supports=np.asarray(supports, np.int64),
        forces=result.forces,
        loads=loads,
        planes=result.planes,
        plane_normals=result.plane_normals,
        plane_offsets=result.plane_offsets,
        optimized=result,
        report=report,
    )


def check_v_planes(value: str) -> str:
    """``value`` when it is a choice of V beam planes ("auto", "vertical", "free")."""
    if value not in ("auto", *V_PLANE_MODES):
        raise InputError(
            f"the V planes must be 'auto', {' or '.join(map(repr, V_PLANE_MODES))}, not {value!r}"
        )
    return value


def _rank(report: dict) -> tuple[bool, float]:
    """Orders PP+F runs: those meeting the targets first, then by the worst of equilibrium
    and δ_P over their bounds."""
    pp = report["pp"]
    worst = max(
        report["equilibrium_max_over_mean_load"] / PPF_TARGETS["equilibrium"],
        max(pp["delta_P_max"].values()) / PPF_TARGETS["delta_P"],
    )
    return (not pp["meets_targets"], worst)


def iter_pp_f(
    pf: FunicularResult, *, v_planes: str = "auto", **options
) -> Generator[Any, None, FunicularResult]:
    """Optimise a P+F result into a PP+F mesh (see the module docstring); yields stages and
    the optimiser's progress and returns the P+F result with the PP+F mesh, forces, planes
    and report (the P+F figures kept in ``report["pf"]``).

    ``v_planes``: "vertical" or "free" V beam planes, or "auto": vertical, and free ones when
    those miss the targets (measured, L-shaped vault at 36 planes: vertical stalled at 2.4e-2
    of the mean load where a V beam grazes a wall; free converged); the better run is kept.
    The other ``options`` are those of one run: ``area_load``, ``plan_load``, ``walls`` (the
    supports are the design's whole boundary and slide along it; otherwise they stay where
    they are), ``weights``, ``weight_overrides``, ``iterations``, ``tolerance``, ``exact``.
    """
    check_v_planes(v_planes)
    chosen: FunicularResult | None = None
    refused = None  # why the vertical run found no straight arches
    for mode in ("vertical", "free") if v_planes == "auto" else (v_planes,):
        if chosen is not None:
            yield Stage(
                "pp", "PP+F missed its targets with vertical V planes: again with free ones"
            )
        run = yield from _iter_pp_f_once(pf, v_planes=mode, **options)
        refused = run.report["pp"]["straight_arches"] or refused
        if chosen is None or _rank(run.report) < _rank(chosen.report):
            chosen = run
        if run.report["pp"]["meets_targets"]:
            break
    assert chosen is not None
    if chosen.report["pp"]["route"] == "optimised":
        chosen.report["pp"]["straight_arches"] = refused
    return chosen
