"""P+PQ+F's retries after a run of :func:`solver.funicular.pipeline.iter_pf_remesh`.

Planar faces, planar U-lines and equilibrium meet only on a net conjugate for both the design
and its Airy surface (Sec. 3.2.2), which the route's planes follow only approximately, so a
P+PQ+F run can stall short of its targets:

- a run that misses them is made again from the start with a tenth of the fairness and
  closeness (down to :data:`PQ_RELAX_FLOOR`), letting the shape move;
- on walls, whole quads along the curved common net that cover less than
  :data:`PQ_MIN_COVER` of the design are tried again with parallel vertical planes cut to the
  walls;
- the outermost run that still misses its targets says why.

The run itself is passed in (``run``: options to a run's generator), so this module does not
import the pipeline.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Generator
from typing import Any

import numpy as np

from solver.core.errors import InputError, SolverError
from solver.core.problem import Result
from solver.core.stages import Stage
from solver.funicular.options import FunicularOptions
from solver.funicular.report import FunicularResult

__all__ = [
    "PQ_MIN_COVER",
    "PQ_PASS_DECAY",
    "PQ_PASS_FLOOR",
    "PQ_RELAX_CLOSENESS",
    "PQ_RELAX_FLOOR",
    "PQ_RELAX_MARGIN",
    "PQ_VERTICAL_FLOOR",
    "WALL_DEVIATION",
    "iter_pq_retries",
    "on_the_walls",
    "passes_stall",
    "worst_ratio",
]

# P+PQ+F's continuation on the closeness (:func:`iter_pq_retries`): the smallest factor
# on the route's fairness and closeness, and the mean distance to the design (over its
# diagonal) a relaxed run may end at and still be converged (the project's P+PQ+F target),
# and the share of its targets a run that stalls must reach not to be made again (nor its
# passes to go on gaining little: :func:`passes_stall`).  A tenth
# made the ellipse vault at 42 planes (2,004 vertices) run three times: its run at a tenth of
# the closeness met the targets after 4 passes (0.30 of them) and took 9 more towards the
# 1e-6 tolerance, and then a run at a hundredth that came no closer (78 s in all, 2 cores;
# with half: 2 runs)
PQ_RELAX_FLOOR = 1e-2
PQ_RELAX_CLOSENESS = 0.02
PQ_RELAX_MARGIN = 0.5
# ... and the vertical planes cut to the walls, when they miss the targets at PQ_RELAX_FLOOR,
# once more at this factor (their mean distance is still within the project's 2 % there)
PQ_VERTICAL_FLOOR = 1e-3
# P+PQ+F's passes (solver.funicular.pipeline): each pass after the first (after the
# continuation pass on the boundary-conforming and curved grids) has a tenth of the last one's
# fairness and closeness, down to PQ_PASS_FLOOR of the run's.  With the same weights in every
# pass a stalled run gained 5–10 % a pass; relaxed so, it reaches the targets (measured with
# parallel vertical planes cut to the walls: the courtyard vault at 20 planes δ_f 2.4e-3 ->
# 3e-4, the L at 16 3.2e-3 -> 4.7e-4)
PQ_PASS_DECAY = 0.1
PQ_PASS_FLOOR = 1e-3
# a P+PQ+F mesh of whole quads on walls that covers less of the design than this is tried
# again with parallel vertical planes cut to the walls (the project's area target: within 2 %)
PQ_MIN_COVER = 0.98
# ... and a cut mesh whose boundary is farther from the walls than this (over the diagonal)
# is not kept (the project's boundary target)
WALL_DEVIATION = 0.005


def passes_stall(ratios: list[float], pq: bool) -> bool:
    """Whether the last of the passes' worst targets (over their bounds) gained too little on
    the one before to go on.  Less than 3 % stops them (a design that cannot be balanced on the
    grid, a staircase boundary, does not run to the cap); P+PQ+F within half the targets
    (:data:`PQ_RELAX_MARGIN`) less than 30 % (the cut mesh does not reach the 1e-6 tolerance
    past 12 planes, and its passes then gain 3–10 % each: the ellipse vault at 30 planes took
    36 passes from 1.5e-5 to 4e-6, at 42 planes 9 passes from 0.30 of the targets to 0.08)."""
    if len(ratios) < 2:
        return False
    slow = 0.7 if pq and ratios[-1] <= PQ_RELAX_MARGIN else 0.97
    return ratios[-1] > slow * ratios[-2]


def worst_ratio(report: dict) -> float:
    """A run's worst target over its bound (converged runs first)."""
    ratios = report.get("target_ratio_per_pass") or [float("inf")]
    return (
        0.0 if report.get("converged") else float(ratios[min(report["kept_pass"], len(ratios)) - 1])
    )


def on_the_walls(boundary: dict) -> bool:
    """A mesh cut to the walls that covers the design (its area within 2 %, its boundary
    within 0.5 % of the diagonal of the walls both ways: the project's targets), no face
    turned over in plan."""
    dev = boundary.get("boundary_deviation_over_diagonal") or {}
    return (
        bool(boundary.get("trimmed"))
        and boundary.get("flipped_faces", 0) == 0
        and abs(boundary.get("area_ratio", 0.0) - 1.0) <= 1.0 - PQ_MIN_COVER
        and max(dev.get("design_to_mesh", np.inf), dev.get("mesh_to_design", np.inf))
        <= WALL_DEVIATION
    )


def _attempt(
    run: Callable[[FunicularOptions], Generator[Any, None, FunicularResult]],
    options: FunicularOptions,
) -> Generator[Any, None, tuple[FunicularResult | None, Exception | None]]:
    """A further route's run: its result, or None and the input or solver error it ended
    with."""
    try:
        return (yield from run(options)), None
    except (InputError, SolverError) as exc:
        return None, exc


def iter_pq_retries(
    out: FunicularResult,
    run: Callable[[FunicularOptions], Generator[Any, None, FunicularResult]],
    o: FunicularOptions,
    *,
    result: Result,
    weights_given: bool,
    curved: bool,
    walls: bool,
) -> Generator[Any, None, FunicularResult]:
    """``out`` (a P+PQ+F run with options ``o`` that ended with the optimiser's ``result``), or
    the better run of its retries (see the module notes); ``curved``: the run followed the
    curved common net, ``walls``: its design stands on walls."""
    if (
        not result.converged
        # not within half the targets (1e-3): a run that ends stalled just under them
        # (measured: a graded compas_fd vault at 9.3e-4 of the mean load) is made again too,
        # one well within them that only misses the 1e-6 tolerance is not (that costs a whole
        # run)
        and worst_ratio(out.report) > PQ_RELAX_MARGIN
        and not weights_given
        and o.max_iterations is None  # a cap bounds the whole run
        and o.closeness_scale * 0.1 >= PQ_RELAX_FLOOR * (1 - 1e-9)
    ):
        # P+PQ+F on a vault that is not self-Airy: planar faces, planar U-lines and
        # equilibrium meet only on a net conjugate for both the design and its Airy surface,
        # which the planes follow only approximately.  The run is made again from the start
        # with a tenth of the fairness and closeness (down to PQ_RELAX_FLOOR), so that the
        # shape moves as far as the constraints need; the better run is kept (measured on the
        # L-shaped vault, 12 planes: stalled at δ_f 3.8e-3 with the route's weights, converged
        # with a tenth, the mean distance 0.1 % of the diagonal).  Relaxing the weights in
        # further passes of the stalled run instead did not get there (δ_f 1.9e-3 after 286
        # iterations): its mesh had settled where the constraints cannot be met.
        yield Stage(
            "optimize",
            f"P+PQ+F not met ({result.message}): again with {o.closeness_scale * 0.1:g} of "
            "the fairness and closeness, letting the shape move",
        )
        again = yield from run(
            dataclasses.replace(o, closeness_scale=o.closeness_scale * 0.1, pp=False)
        )
        if worst_ratio(again.report) < worst_ratio(out.report):
            out = again
    covered = out.report["boundary"].get("area_ratio", 1.0)
    if (
        curved
        and walls
        and o.trim
        and o.pq_net == "auto"
        and o.closeness_scale == 1.0
        and covered < PQ_MIN_COVER
    ):
        # on walls the curved net's whole quads may cover little of the plan (the L vault at
        # 12 planes: 57 %); parallel vertical planes cut to the walls are tried too and kept
        # when they meet the targets (measured on the L at 12: equilibrium 3.9e-4, δ_f 8.5e-4,
        # 99.9 % of the area; at 16 and 20 they miss, δ_f 2.4e-3 and 4e-3)
        yield Stage(
            "remesh",
            f"the curved net covers {100 * covered:.0f} % of the design: parallel vertical "
            "planes cut to the walls instead",
        )
        # one run, at the most relaxed closeness (the L at 12 planes gets there only so), its
        # passes capped (and within the caller's cap): a failed attempt costs one run, not the
        # whole continuation.  Five times the iterations: the passes after folded wall points
        # are merged need their share (the L at 24 planes, cut: 3 times left them none, and
        # its whole quads covering 58 % were kept)
        vertical = dataclasses.replace(
            o,
            pq_net="vertical",
            pp=False,
            closeness_scale=PQ_RELAX_FLOOR,
            max_iterations=5 * int(o.iterations)
            if o.max_iterations is None
            else min(5 * int(o.iterations), int(o.max_iterations)),
        )
        cut, failed = yield from _attempt(run, vertical)
        if cut is None:
            # a second route that fails does not take the first one's result with it (seen:
            # the courtyard vault with 2 mm of noise, whose Airy surface's cut made two faces
            # that overlap at a corner of the courtyard)
            out.report.setdefault("notes", []).append(
                "P+PQ+F: parallel vertical planes cut to the walls were tried too and failed "
                f"({failed}); the curved net's whole quads were kept"
            )
            return out
        cut_ratio = worst_ratio(cut.report)
        if cut_ratio > 1.0 and on_the_walls(cut.report["boundary"]):
            # cut to the walls but short of the targets: once more with a tenth of that
            # closeness (PQ_VERTICAL_FLOOR), kept when it comes closer and still lies on the
            # walls (measured: the courtyard vault at 24 planes δ_f 1.4e-3 -> 3.3e-4, at 30
            # 1.3e-3 -> 5.7e-4, the mean distance 0.25 % and 0.3 % of the diagonal)
            yield Stage(
                "optimize",
                f"the cut misses the targets ({cut_ratio:.2g} of a target): again with "
                f"{PQ_VERTICAL_FLOOR:g} of the fairness and closeness",
            )
            closer_cut, _ = yield from _attempt(
                run, dataclasses.replace(vertical, closeness_scale=PQ_VERTICAL_FLOOR)
            )
            closer_ratio = worst_ratio(closer_cut.report) if closer_cut else float("inf")
            if (
                closer_cut
                and closer_ratio < cut_ratio
                and on_the_walls(closer_cut.report["boundary"])
            ):
                cut, cut_ratio = closer_cut, closer_ratio
        # the whole quads miss the area target too (within 2 % of the design's): 60 % covered
        # is 20 of that target
        net_ratio = max(worst_ratio(out.report), (1.0 - covered) / (1.0 - PQ_MIN_COVER))
        net_folds = int(out.report["boundary"].get("flipped_faces", 0) or 0)
        # kept when it meets the targets, or when it comes closer to them (it covers the
        # design, the whole quads do not: the courtyard at 24 planes, 1.4 of a target against
        # 22), or when the whole quads fold in plan and cannot be built as they are
        closer = cut_ratio <= 1.0 or cut_ratio < net_ratio
        if on_the_walls(cut.report["boundary"]) and (closer or net_folds):
            cut.report.setdefault("notes", []).append(
                f"P+PQ+F: the curved common conjugate net covered {100 * covered:.0f} % of the "
                "design with whole quads; parallel vertical planes cut to the walls "
                + (
                    "met the targets and were kept"
                    if cut_ratio <= 1.0
                    else f"came closer to the targets ({cut_ratio:.2g} of a target against "
                    f"{net_ratio:.2g}) and were kept"
                    if closer
                    else f"miss the targets ({cut_ratio:.2g} of a target) but no face of them "
                    f"turns over in plan, where {net_folds} of the whole quads do: they were "
                    "kept"
                )
            )
            out = cut
        else:
            b = cut.report["boundary"]
            dev = b.get("boundary_deviation_over_diagonal") or {}
            off = max(dev.get("design_to_mesh", np.nan), dev.get("mesh_to_design", np.nan))
            out.report.setdefault("notes", []).append(
                "P+PQ+F: parallel vertical planes cut to the walls were tried too and "
                + (
                    f"missed the targets (worst {cut_ratio:.2g} of a target; "
                    if cut_ratio > 1.0
                    else f"met the targets ({cut_ratio:.2g} of a target) but do not lie on the "
                    "walls as a built roof must ("
                )
                + f"area {100 * b.get('area_ratio', float('nan')):.1f} % of the design's, "
                f"boundary {100 * off:.2g} % of the diagonal off the walls, "
                f"{b.get('flipped_faces', 0)} face(s) turned over in plan); the curved net's "
                "whole quads were kept"
            )
    if o.closeness_scale == 1.0 and worst_ratio(out.report) > 1.0:
        # (the outermost run only) why no P+PQ+F mesh was found near the design
        worst = out.report.get("worst_constraint") or {}
        where = worst.get("position")
        out.report.setdefault("notes", []).append(
            "P+PQ+F: the targets (1e-3) were not met, not even with the fairness and closeness "
            f"relaxed to {PQ_RELAX_FLOOR:g} of the route's"
            + (
                f"; the worst is {worst['measure']} {worst['max']:.1e} near "
                f"({where[0]:.3g}, {where[1]:.3g}, {where[2]:.3g})"
                if where
                else ""
            )
            + ": planar faces, planar polylines and equilibrium meet only on a net conjugate on "
            "both the design and its Airy surface (Sec. 3.2.2), and these planes do not follow "
            "one closely enough there — try other planes, more planes, or P+F"
        )
    return out
