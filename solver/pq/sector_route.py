"""The sector route of P+PQ (paper Sec. 2.2.2, Fig. 8): a surface that no single family of
vertical planes fits is meshed around a singular vertex, in sectors of parallel planes or in a
pencil of meridian planes (:mod:`solver.pq.sectors`), then cut to the design and optimised as
the single family's grid is (:mod:`solver.pq.pipeline`).  :func:`iter_sectors` is the branch
of :func:`solver.pq.pipeline.iter_rationalize` that takes it."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Generator
from dataclasses import dataclass
from typing import Any

import numpy as np

from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.stages import Stage
from solver.core.surface import TriangleSurface
from solver.pq.extension import extend_surface, signed_plan_areas
from solver.pq.outline import OutlineError, design_outline
from solver.pq.pipeline import (
    EXTENSION_MARGIN,
    EXTENSION_SPACING,
    Analysis,
    Given,
    RationalizeOptions,
    RationalizeResult,
    Trimmed,
    solve_mesh,
    trim_grid,
)
from solver.pq.report import broken_mesh_message, pq_report
from solver.pq.sectors import (
    CENTRE_CLEARANCE,
    MIN_QUALITY_DEG,
    QUANTILE,
    SectorLayout,
    SectorSpec,
    fan_mesh,
    piece_constraints,
    rank_layouts,
    sector_report,
)

__all__ = ["SECTOR_TRIES", "Sectored", "iter_sectors"]

# layouts optimised in turn until one is usable within the targets: the best of each kind
# (valence, or the pencil), best first.  On a bumpy roof whose every direction meets
# asymptotic ones here and there (the lilium example), which valence works is not told by
# the layouts' figures: measured, 6 sectors did and 3 and 5 folded a face
SECTOR_TRIES = 4


@dataclass(frozen=True, eq=False)
class Sectored:
    """The sectors of a surface that no single family of planes fits (Sec. 2.2.2, Fig. 8) and
    the grid made on them; ``reason`` says why the route was taken (the single family's
    refusal), empty when the sectors were asked for."""

    layout: SectorLayout
    mesh: QuadMesh
    stride: int
    edge_length: float
    reason: str = ""


def iter_sectors(
    surface: TriangleSurface,
    analysis: Analysis,
    opts: RationalizeOptions,
    given: Given,
    reason: str,
    times: dict[str, float],
) -> Generator[Any, None, RationalizeResult]:
    """The sector route (:mod:`solver.pq.sectors`): the layouts ranked, and for the best few
    in turn (:data:`SECTOR_TRIES`) the grid, made on the design extended past its boundary
    and cut back to it as the single family's is, and optimised; the first result that is a
    usable mesh within the targets is kept, else the best of them."""
    t = time.perf_counter()
    spec = opts.sectors or SectorSpec()
    assert opts.planes is not None and opts.planes.auto is not None
    k = opts.planes.auto
    plan_area = float(np.abs(signed_plan_areas(surface.vertices[:, :2], surface.faces)).sum())
    # K edges across the design (its diameter as that of a disc of its plan's area)
    h = opts.edge_length if opts.edge_length is not None else 2.0 * np.sqrt(plan_area / np.pi) / k
    yield Stage(
        "sectors",
        "No single family of planes fits: choosing sectors around a singular vertex"
        if reason
        else "Choosing sectors around a singular vertex",
    )
    outline = None
    trim_note = ""
    if opts.trim:
        try:
            outline = design_outline(surface, edge_length=h)
        except OutlineError as exc:
            trim_note = str(exc)
    layouts = rank_layouts(surface, analysis.curvature, spec, edge_length=h)
    no_centre = (
        "no centre for the singular vertex is inside the design's outline by "
        f"{CENTRE_CLEARANCE:g} edge lengths (the plan's centroid and its most umbilic point "
        "were tried): give one (--singularity X Y)"
    )
    if not layouts:
        raise InputError(no_centre)
    if outline is not None:
        # the singular vertex must lie on the roof, clear of its boundary (a centre chosen
        # here may fall outside a concave plan, in a courtyard or at its edge, where the cut
        # folds the faces around it)
        centres = np.array([np.r_[lay.centre, 0.0] for lay in layouts])
        clear = np.asarray(outline.inside(centres), bool) & (
            outline.segment_set(max_length=h, plan=True).closest(centres)[0] >= CENTRE_CLEARANCE * h
        )
        if spec.centre is not None and not clear.any():
            c = spec.centre
            raise InputError(
                f"the singularity ({c[0]:.4g}, {c[1]:.4g}) is not inside the design's outline "
                f"by {CENTRE_CLEARANCE:g} edge lengths ({CENTRE_CLEARANCE * h:.3g} m) at least"
            )
        if not clear.any():
            raise InputError(no_centre)
        layouts = [lay for lay, ok in zip(layouts, clear, strict=True) if ok]
    floor = np.radians(MIN_QUALITY_DEG)
    usable: list[SectorLayout] = []
    for lay in layouts:
        kind = (lay.kind, lay.valence)
        if lay.worst_alpha.min() >= floor and all((u.kind, u.valence) != kind for u in usable):
            usable.append(lay)
    usable = usable[:SECTOR_TRIES]
    warning = ""
    if not usable:
        best = layouts[0]
        s = int(np.argmin(best.worst_alpha))
        x, y, z = best.worst_location[s]
        warning = (
            f"no layout of sectors keeps the angle between conjugate directions above "
            f"{MIN_QUALITY_DEG:g}° over {100 * (1 - QUANTILE):g} % of every sector: the "
            f"best, {best.describe()}, has planes within "
            f"{np.degrees(best.worst_alpha.min()):.2f}° of an asymptotic direction "
            f"{'' if best.kind == 'pencil' else f'in sector {s} '}at ({x:.4g}, {y:.4g}, {z:.4g})"
        )
        if spec.centre is None and spec.sectors is None and spec.kind == "auto":
            raise InputError(
                f"{warning}; give the singularity (--singularity X Y) or the number of sectors "
                "(--sectors N)"
            )
        usable = [best]  # the designer's own choice: made, and the report says where it is poor
    target = surface
    if outline is not None:
        yield Stage("extend", "Extending the design past its boundary and over its holes")
        target = extend_surface(
            surface, outline, margin=EXTENSION_MARGIN * h, spacing=EXTENSION_SPACING * h
        )
    times["sectors"] = time.perf_counter() - t
    tried: list[dict] = []
    best_result: RationalizeResult | None = None
    best_rank: tuple = ()
    best_items: tuple = ()  # the Sectored and Trimmed items of the best result
    for attempt, layout in enumerate(usable):
        t = time.perf_counter()
        yield Stage(
            "remesh",
            f"A grid on {layout.describe()} (edge length {h:.3g} m)"
            + (f", layout {attempt + 1} of {len(usable)}" if attempt else ""),
        )
        reach = float(np.linalg.norm(target.vertices[:, :2] - layout.centre, axis=1).max()) + h
        mesh, stride = fan_mesh(layout, h, target, reach=reach)
        sectored = Sectored(layout=layout, mesh=mesh, stride=stride, edge_length=h, reason=reason)
        yield sectored
        shown: tuple = (sectored,)  # the grid the stream showed last
        cut = None
        if outline is not None:
            yield Stage("trim", "Cutting the mesh back to the design's boundary")
            try:
                cut = trim_grid(mesh, outline, h, opts)
            except InputError as exc:
                # the cut folded the grid (seen beside a courtyard, where snapping the rim
                # turned a face over): this layout gives no mesh, the next may
                tried.append(
                    {"layout": layout.describe(), "usable": False, "failure": f"the cut: {exc}"}
                )
                continue
            mesh = cut.mesh
        planes = piece_constraints(
            mesh, layout, stride, pieces=spec.pieces, orientation=opts.plane_mode
        )
        trimmed = None
        if outline is not None and cut is not None:
            trimmed = Trimmed(outline=outline, result=cut, planes=planes)
            yield trimmed
            shown = (sectored, trimmed)
        times["remesh"] = times.get("remesh", 0.0) + time.perf_counter() - t
        t = time.perf_counter()
        run_given = given
        if spec.centre is not None:
            # the designer's singular vertex stays where it was put (free, the optimiser
            # moved it an edge length on the lilium roof)
            at = int(np.argmin(np.linalg.norm(mesh.vertices[:, :2] - layout.centre, axis=1)))
            run_given = dataclasses.replace(
                given, fixed=np.union1d(given.fixed, [at]).astype(np.int64)
            )
        result, kept = yield from solve_mesh(surface, mesh, planes, trimmed, opts, run_given)
        times["optimize"] = times.get("optimize", 0.0) + time.perf_counter() - t
        report = pq_report(
            surface,
            result,
            seconds=dict(times),
            edge_length=h,
            trimmed=kept,
            trim_note=trim_note,
        )
        broken = broken_mesh_message(report)
        tried.append(
            {
                "layout": layout.describe(),
                "status": result.status,
                "usable": broken is None,
                "meets_tolerances": bool(report["meets_tolerances"]),
                **({"failure": broken} if broken else {}),
            }
        )
        report["sectors"] = sector_report(layout, stride, result, reason=reason)
        report["sectors"]["tried"] = tried
        if warning:
            report["sectors"]["warning"] = warning
        candidate = RationalizeResult(
            surface=surface,
            analysis=analysis,
            family=None,
            warnings=(),
            remeshed=None,
            optimized=result,
            planes=planes,
            report=report,
            trimmed=kept,
        )
        # usable before broken, within the targets before not, then the closer to the design
        rank = (
            broken is not None,
            not report["meets_tolerances"],
            report["distance_mean_over_diagonal"],
        )
        if best_result is None or rank < best_rank:
            best_result, best_rank, best_items = candidate, rank, shown
        if broken is None and report["meets_tolerances"]:
            break
    if best_result is None:
        place = usable[0].centre
        raise InputError(
            f"the grid in sectors around ({place[0]:.4g}, {place[1]:.4g}) folded where it was cut to the "
            f"design's boundary ({tried[-1]['failure']}): place the singular vertex elsewhere"
        )
    if best_items != shown:
        # a later layout was tried and is not kept: the grid of the result once more, so that
        # the last grid the stream showed is the result's (the window keeps it)
        yield from best_items
    return best_result
