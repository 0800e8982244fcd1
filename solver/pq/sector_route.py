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
from solver.pq.chain import ChainLayout, chain_mesh
from solver.pq.chain_search import chain_report, rank_chains
from solver.pq.extension import extend_surface, signed_plan_areas
from solver.pq.outline import OutlineError, design_outline, points_inside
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
    AlphaTable,
    SectorLayout,
    SectorSpec,
    fan_mesh,
    piece_constraints,
    rank_layouts,
    sector_report,
)

__all__ = ["CHAIN_RESCALE", "CHAIN_TRIES", "SECTOR_TRIES", "Sectored", "iter_sectors"]

# layouts optimised in turn until one is usable within the targets: the best of each kind
# (valence, or the pencil), best first.  On a bumpy roof whose every direction meets
# asymptotic ones here and there (the lilium example), which valence works is not told by
# the layouts' figures: measured, 6 sectors did and 3 and 5 folded a face
SECTOR_TRIES = 4
CHAIN_TRIES = 3  # chains of singular vertices optimised in turn, best first
# a chain whose result folds a face: its edge once more at these multiples, while it folds
CHAIN_RESCALE = (0.96, 1.04)


@dataclass(frozen=True, eq=False)
class Sectored:
    """The sectors of a surface that no single family of planes fits (Sec. 2.2.2, Fig. 8) and
    the grid made on them; ``reason`` says why the route was taken (the single family's
    refusal), empty when the sectors were asked for."""

    layout: SectorLayout | ChainLayout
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
    chained = spec.centres is not None or spec.kind == "chain"
    # the conjugate angles of every direction of planes, for the sectors and any chain
    table = AlphaTable(surface, analysis.curvature)
    layouts = (
        []
        if chained
        else rank_layouts(surface, analysis.curvature, spec, edge_length=h, table=table)
    )
    no_centre = (
        "no centre for the singular vertex is inside the design's outline by "
        f"{CENTRE_CLEARANCE:g} edge lengths (the plan's centroid and its most umbilic point "
        "were tried): give one (--singularity X Y)"
    )
    if not layouts and not chained:
        raise InputError(no_centre)
    clear_of = _clearance(outline, h)
    if layouts and outline is not None:
        # the singular vertex must lie on the roof, clear of its boundary (a centre chosen
        # here may fall outside a concave plan or at the edge of a courtyard, where the cut
        # folds the faces around it), or, for a pencil of meridian planes, deep in a
        # courtyard: the cut takes it and the faces around it away, and the planes radiate
        # from the courtyard to the outer walls (measured at 12 planes: the courtyard roof
        # converged, its boundary within 0.43 % of the diagonal; the courtyard vault, for
        # which no centre was found before, 0.6 %).  Sectors of parallel planes around a
        # centre there leave the walls (0.8 % and 4–5 %, faces turned over on the vault).
        centres = np.array([lay.centre for lay in layouts])
        pencil = np.array([lay.kind == "pencil" for lay in layouts])
        clear = clear_of(centres) | (pencil & clear_of(centres, holes=True))
        if spec.centre is not None and not clear.any():
            c = spec.centre
            raise InputError(
                f"the singularity ({c[0]:.4g}, {c[1]:.4g}) is not inside the design's outline "
                f"by {CENTRE_CLEARANCE:g} edge lengths ({CENTRE_CLEARANCE * h:.3g} m) at least"
                + (", nor that deep in a courtyard for a pencil of planes" if pencil.any() else "")
            )
        if not clear.any():
            raise InputError(no_centre)
        layouts = [lay for lay, ok in zip(layouts, clear, strict=True) if ok]
    floor = np.radians(MIN_QUALITY_DEG)
    usable: list[Any] = []
    for lay in layouts:
        kind = (lay.kind, lay.valence)
        if lay.worst_alpha.min() >= floor and all((u.kind, u.valence) != kind for u in usable):
            usable.append(lay)
    usable = usable[:SECTOR_TRIES]
    # a chain of two singular vertices (solver.pq.chain): asked for, or where the sectors
    # around one give no mesh within the targets and the program chooses
    chains_allowed = chained or (
        spec.centre is None and spec.sectors is None and spec.kind == "auto"
    )
    warning = ""
    if layouts and not usable:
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
        if not chains_allowed:
            usable = [best]  # the designer's own choice: made, and the report says where it is poor
    target = surface
    if outline is not None:
        yield Stage("extend", "Extending the design past its boundary and over its holes")
        target = extend_surface(
            surface, outline, margin=EXTENSION_MARGIN * h, spacing=EXTENSION_SPACING * h
        )
    times["sectors"] = time.perf_counter() - t
    run = _Attempts(surface, analysis, opts, given, reason, times, spec, target, outline, h)
    run.trim_note = trim_note
    for attempt, layout in enumerate(usable):
        if (yield from run.attempt(layout, attempt, len(usable))):
            return (yield from run.finish(warning))
    if chains_allowed:
        t = time.perf_counter()
        yield Stage(
            "sectors",
            "Choosing a chain of singular vertices"
            if chained
            else "Sectors around one singular vertex gave no mesh within the targets: "
            "choosing sectors around two",
        )
        chains = rank_chains(
            surface, analysis.curvature, edge_length=h, centres=spec.centres, table=table
        )
        if outline is not None:
            ok = [bool(clear_of(lay.centres).all()) for lay in chains]
            if chained and not any(ok):
                raise InputError(
                    "a singularity is not inside the design's outline by "
                    f"{CENTRE_CLEARANCE:g} edge lengths ({CENTRE_CLEARANCE * h:.3g} m) at least"
                )
            chains = [lay for lay, good in zip(chains, ok, strict=True) if good]
        if chained and not chains and spec.centres is not None:
            raise InputError(
                "the singularities given make no chain of sectors: their strips and sectors "
                "would cross or be slivers; place them farther apart"
            )
        if chained and not chains:
            raise InputError(
                "no two places for singular vertices were found inside the design's outline "
                f"by {CENTRE_CLEARANCE:g} edge lengths with a chain of sectors between them: "
                "give them (--singularity X Y, twice)"
            )
        good = [lay for lay in chains if lay.worst_alpha.min() >= floor]
        if chained and not good:
            good = chains[:1]  # the designer's own choice: made, the report says where it is poor
        good = good[:CHAIN_TRIES]
        times["sectors"] += time.perf_counter() - t
        for attempt, layout in enumerate(good):
            if (yield from run.attempt(layout, attempt, len(good))):
                return (yield from run.finish(""))
    if run.best_result is None and layouts and not usable:
        raise InputError(
            f"{warning}; give the singularity (--singularity X Y) or the number of sectors "
            "(--sectors N)"
        )
    return (yield from run.finish(warning))


def _clearance(outline, h: float):
    """Which plan points lie inside ``outline`` by :data:`CENTRE_CLEARANCE` edges (all, with
    no outline); with ``holes`` also those that deep inside one of its holes."""

    # the outline's segments, made once for every point asked about
    segments = None if outline is None else outline.segment_set(max_length=h, plan=True)

    def clear(points, holes: bool = False) -> np.ndarray:
        p = np.asarray(points, np.float64).reshape(-1, 2)
        if outline is None or segments is None:
            return np.ones(p.shape[0], bool)
        p3 = np.column_stack([p, np.zeros(p.shape[0])])
        where = np.asarray(outline.inside(p3), bool)
        if holes:  # inside the outer loop: on the roof or in a courtyard
            where |= np.asarray(points_inside(p, (outline.loops[outline.outer],)), bool)
        return where & (segments.closest(p3)[0] >= CENTRE_CLEARANCE * h)

    return clear


class _Attempts:
    """The layouts of one run optimised in turn: the best result so far and what the stream
    showed of it."""

    def __init__(self, surface, analysis, opts, given, reason, times, spec, target, outline, h):
        self.surface, self.analysis, self.opts, self.given = surface, analysis, opts, given
        self.reason, self.times, self.spec, self.target = reason, times, spec, target
        self.outline, self.h = outline, h
        self.trim_note = ""
        self.tried: list[dict] = []
        self.best_result: RationalizeResult | None = None
        self.best_rank: tuple = ()
        self.best_items: tuple = ()  # the Sectored and Trimmed items of the best result
        self.shown: tuple = ()  # the grid the stream showed last
        self.first_centre = None

    def attempt(self, layout, attempt: int, count: int):
        """Optimise ``layout``'s grid; True when it is usable within the targets.  A chain
        whose result folds a face is tried again with its edge :data:`CHAIN_RESCALE` times
        as long, while it folds (its grid then meets the boundary elsewhere: measured on the
        twin hills at --auto 16, a thin row of quads under the boundary turned over at
        2.38 m and not at 2.28 m or 2.2 m)."""
        ok = yield from self._attempt(layout, attempt, count, self.h)
        if layout.kind != "chain":
            return ok
        # the designer's vertices, or the layout's (its later ones on the first's lattice)
        asked = np.asarray(self.spec.centres if self.spec.centres else layout.centres, float)
        for scale in CHAIN_RESCALE:
            if ok or not self.tried[-1].get("folded"):
                return ok
            h = scale * self.h
            centres = [layout.centres[0]]
            for j in range(layout.centres.shape[0] - 1):
                theta, _ = layout.segment(j)
                d = float(np.linalg.norm(asked[j + 1] - asked[j]))
                step = max(1, round(d / h)) * h
                centres.append(centres[-1] + step * np.r_[np.cos(theta), np.sin(theta)])
            again = ChainLayout.of_rays(
                np.asarray(centres), layout.angles, layout.across, h, pencil=layout.pencil
            )
            ok = yield from self._attempt(again, attempt, count, h)
        return ok

    def _attempt(self, layout, attempt: int, count: int, h: float):
        t = time.perf_counter()
        opts, spec, target, outline = self.opts, self.spec, self.target, self.outline
        times = self.times
        if self.first_centre is None:
            self.first_centre = layout.centre
        yield Stage(
            "remesh",
            f"A grid on {layout.describe()} (edge length {h:.3g} m)"
            + (f", layout {attempt + 1} of {count}" if attempt else ""),
        )
        chain = layout.kind == "chain"
        # every lattice reaches over the whole (extended) design from its centre
        reach = float(np.linalg.norm(target.vertices[:, :2] - layout.centre, axis=1).max()) + h
        if chain:
            mesh, stride = chain_mesh(layout, target, reach=reach)
        else:
            mesh, stride = fan_mesh(layout, h, target, reach=reach)
        sectored = Sectored(
            layout=layout, mesh=mesh, stride=stride, edge_length=h, reason=self.reason
        )
        yield sectored
        self.shown = (sectored,)
        cut = None
        if outline is not None:
            yield Stage("trim", "Cutting the mesh back to the design's boundary")
            try:
                cut = trim_grid(mesh, outline, h, opts)
            except InputError as exc:
                # the cut folded the grid (seen beside a courtyard, where snapping the rim
                # turned a face over): this layout gives no mesh, the next may
                self.tried.append(
                    {"layout": layout.describe(), "usable": False, "failure": f"the cut: {exc}"}
                )
                return False
            mesh = cut.mesh
        planes = piece_constraints(
            mesh, layout, stride, pieces=spec.pieces, orientation=opts.plane_mode
        )
        trimmed = None
        if outline is not None and cut is not None:
            trimmed = Trimmed(outline=outline, result=cut, planes=planes)
            yield trimmed
            self.shown = (sectored, trimmed)
        times["remesh"] = times.get("remesh", 0.0) + time.perf_counter() - t
        t = time.perf_counter()
        run_given = self.given
        placed = [spec.centre] if spec.centre is not None else list(spec.centres or ())
        if placed:
            # the designer's singular vertices stay where they were put (free, the optimiser
            # moved one an edge length on the lilium roof)
            at = [
                int(np.argmin(np.linalg.norm(mesh.vertices[:, :2] - c, axis=1)))
                for c in (layout.centres if chain else layout.centre[None])
            ]
            run_given = dataclasses.replace(
                run_given, fixed=np.union1d(run_given.fixed, at).astype(np.int64)
            )
        result, kept = yield from solve_mesh(self.surface, mesh, planes, trimmed, opts, run_given)
        times["optimize"] = times.get("optimize", 0.0) + time.perf_counter() - t
        report = pq_report(
            self.surface,
            result,
            seconds=dict(times),
            edge_length=h,
            trimmed=kept,
            trim_note=self.trim_note,
        )
        broken = broken_mesh_message(report)
        self.tried.append(
            {
                "layout": layout.describe(),
                "edge_length": float(h),
                "status": result.status,
                "usable": broken is None,
                "meets_tolerances": bool(report["meets_tolerances"]),
                **({"failure": broken} if broken else {}),
                **({"folded": True} if report["flipped_faces"] else {}),
            }
        )
        report["sectors"] = (
            chain_report(layout, stride, result, reason=self.reason)
            if chain
            else sector_report(layout, stride, result, reason=self.reason)
        )
        report["sectors"]["tried"] = self.tried
        candidate = RationalizeResult(
            surface=self.surface,
            analysis=self.analysis,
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
        if self.best_result is None or rank < self.best_rank:
            self.best_result, self.best_rank, self.best_items = candidate, rank, self.shown
        return broken is None and bool(report["meets_tolerances"])

    def finish(self, warning: str):
        """The best result (the last grid shown is its own)."""
        if self.best_result is None:
            place = self.first_centre if self.first_centre is not None else (np.nan, np.nan)
            failure = self.tried[-1]["failure"] if self.tried else "no layout was usable"
            raise InputError(
                f"the grid in sectors around ({place[0]:.4g}, {place[1]:.4g}) folded where it "
                f"was cut to the design's boundary ({failure}): place the singular vertex "
                "elsewhere"
            )
        if warning:
            self.best_result.report["sectors"]["warning"] = warning
        if self.best_items != self.shown:
            # a later layout was tried and is not kept: the grid of the result once more, so
            # that the last grid the stream showed is the result's (the window keeps it)
            yield from self.best_items
        return self.best_result
