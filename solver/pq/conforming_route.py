"""The boundary-conforming route of P+PQ on a four-sided plan (:mod:`solver.pq.conforming`).

Where the plan has four corners and two opposite walls in planes of the family (automatic
planes turn to them where planes along them meet no asymptotic direction), the grid is built
from wall to wall instead of remeshed past the outline and cut: its first and last planar
polylines are those walls, every face is a quad, the rim vertices are pulled onto the walls and
slide along them, and the four corners are held.  A result that misses the targets, or whose
planar faces lift its rim off the walls (the other two walls do not follow the conjugate
direction), is made again the cut way.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Generator
from typing import Any

import numpy as np

from solver.core.stages import Stage
from solver.pq.conforming import (
    CONFORMING_TARGETS,
    SIDE_ANGLE_DEG,
    conforming_grid,
    fitted_family,
    side_family,
    side_pairs,
)
from solver.pq.pipeline import (
    FamilyChosen,
    RationalizeResult,
    Trimmed,
    iter_rationalize,
    plane_constraints_of,
    rationalize_result,
    solve_mesh,
)
from solver.pq.plane_choice import check_family
from solver.pq.report import broken_mesh_message
from solver.pq.trim import TrimResult

__all__ = ["END_TOLERANCE", "conforming_miss", "conforming_sides", "iter_conforming"]

# the designer's first and last planes count as on the walls within this part of a spacing
END_TOLERANCE = 0.1


def _automatic(opts) -> bool:
    """The planes are chosen by the run (``--auto``), not given by the designer."""
    return opts.planes is not None and opts.planes.auto is not None


def conforming_sides(surface, analysis, family, opts) -> tuple[np.ndarray, ...] | None:
    """The sides of a four-sided plan the grid can conform to (sides 0 and 2 straight and in
    planes of the family), or None.  Planes the designer chose must already run along those
    walls, their first and last on them (within :data:`END_TOLERANCE` of a spacing: the grid
    keeps the designer's planes); automatic planes turn to them where planes along them meet
    no asymptotic direction (Eq. 1)."""
    auto = _automatic(opts)
    for sides, angle in side_pairs(surface, family):
        if not auto:
            if angle > SIDE_ANGLE_DEG:
                continue
            along = side_family(surface, sides, len(family))
            spacing = float(np.ptp(family.offsets)) / max(len(family) - 1, 1)
            ends = family.normals[[0, -1]] @ along.normals[[0, -1]].T
            shift = np.abs(
                np.array(
                    [
                        family.offsets[0] * np.sign(ends[0, 0]) - along.offsets[0],
                        family.offsets[-1] * np.sign(ends[1, 1]) - along.offsets[-1],
                    ]
                )
            )
            if shift.max() <= END_TOLERANCE * spacing:
                return sides
            continue
        if angle <= SIDE_ANGLE_DEG or not check_family(
            surface,
            analysis.curvature,
            side_family(surface, sides, len(family)),
            min_alpha_deg=opts.min_alpha_deg,
        ):
            return sides
    return None


def iter_conforming(
    surface, analysis, opts, given, family, warnings, outline, sides, h, times, info
) -> Generator[Any, None, RationalizeResult]:
    """The boundary-conforming route of a four-sided plan (:mod:`solver.pq.conforming`): the
    grid's rows on the sides, every face a quad, the rim vertices sliding along the sides and
    the four corners held; made again cut to the outline when it misses the targets."""
    t = time.perf_counter()
    yield Stage(
        "remesh",
        f"Boundary-conforming grid: {len(family)} planes from side to side (edge length {h:.3g} m)",
    )
    mesh, _, grid_info = conforming_grid(surface, analysis.curvature, sides, len(family), h)
    grid_family = fitted_family(mesh)
    turn = float(
        np.degrees(
            np.arccos(
                np.clip(np.abs(family.normals[:, :2] @ grid_family.normals[0, :2]).min(), 0, 1)
            )
        )
    )
    turned = turn > SIDE_ANGLE_DEG
    if turned:  # automatic planes turned to run along the walls
        warnings = tuple(
            check_family(surface, analysis.curvature, grid_family, min_alpha_deg=opts.min_alpha_deg)
        )
    # automatic planes: the planes the grid follows are the run's choice (from wall to wall,
    # where the map's choice stopped half a spacing inside), so the window's map shows them
    announced = _automatic(opts)
    if announced:
        yield FamilyChosen(
            grid_family,
            (f"the planes turned {turn:.1f}° to the walls; " if turned else "")
            + "a grid from wall to wall, every face a quad",
            info,
        )
    planes = plane_constraints_of(
        mesh, opts.plane_mode, family=grid_family, plane_index=np.arange(len(grid_family))
    )
    nj = grid_info["U_lines"]
    corners = np.array([0, nj - 1, mesh.n_vertices - nj, mesh.n_vertices - 1], np.int64)
    cut = TrimResult(
        mesh=mesh,
        boundary_vertices=np.flatnonzero(mesh.boundary_vertex_mask),
        corner_vertices=corners,
        cut_vertices=np.zeros(0, np.int64),
        stats={"conforming": True},
    )
    trimmed = Trimmed(outline=outline, result=cut, planes=planes, continued=0)
    times["remesh"] = time.perf_counter() - t
    yield trimmed
    t = time.perf_counter()
    # the rim vertices are pulled onto the walls and slide along them, as those of a cut mesh
    # (held there exactly, the wave example's 16 planes stalled at delta_f 1.8e-5 instead of
    # converging, with the same deviation from the walls); a side the families do not follow
    # lets the planar faces lift them (17 cm off a trapezoid's side on a 30 m diagonal), and
    # the deviation check below sends that plan to the cut route
    result, kept = yield from solve_mesh(surface, mesh, planes, trimmed, opts, given)
    times["optimize"] = time.perf_counter() - t
    res = rationalize_result(
        surface,
        analysis,
        opts,
        family=grid_family,
        warnings=warnings,
        result=result,
        planes=planes,
        h=h,
        times=times,
        info=info,
        trimmed=kept,
    )
    report = res.report
    rim = result.vertices[cut.boundary_vertices]
    _, on_wall, _, _ = outline.segment_set(max_length=outline.diagonal / 200, plan=False).closest(
        rim
    )
    report["boundary"]["conforming"] = {
        **grid_info,
        "turned_from_family_deg": turn,
        "rim_off_walls_max_over_diagonal": float(
            np.linalg.norm(rim - on_wall, axis=1).max() / surface.bbox_diagonal
        ),
    }
    why = conforming_miss(report)
    if why:
        yield Stage("remesh", f"The boundary-conforming grid missed the targets ({why}): cut")
        if announced:  # back to the planes chosen first
            yield FamilyChosen(family, f"a grid from wall to wall missed the targets ({why})", info)
        again = yield from iter_rationalize(
            surface,
            dataclasses.replace(opts, conforming=False),
            dataclasses.replace(given, analysis=analysis, family=family),
        )
        again.report["boundary"]["conforming_tried"] = why
        return again
    return res


def conforming_miss(report: dict) -> str:
    """Why a boundary-conforming result is not kept ("" when it is)."""
    broken = broken_mesh_message(report)
    if broken is not None:
        return broken
    if not report["meets_tolerances"]:
        return (
            f"delta_f {report['delta_f_max']:.1e}, delta_P {report['delta_P_constrained_max']:.1e}"
        )
    b = report["boundary"]
    both = b["boundary_deviation_over_diagonal"]
    deviation = max(float(both["design_to_mesh"]), float(both["mesh_to_design"]))
    if deviation > CONFORMING_TARGETS["boundary_deviation"]:
        return (
            f"it ends {100 * deviation:.2f} % of the diagonal from the design's boundary "
            f"(at most {100 * CONFORMING_TARGETS['boundary_deviation']:g} %)"
        )
    off = float(b["conforming"]["rim_off_walls_max_over_diagonal"])
    if off > CONFORMING_TARGETS["on_walls"]:
        return (
            f"its planar faces lift its rim {100 * off:.2f} % of the diagonal off the walls "
            f"(at most {100 * CONFORMING_TARGETS['on_walls']:g} %): the walls do not follow the "
            "families"
        )
    if b["area_ratio"] < CONFORMING_TARGETS["area_ratio"]:
        return f"it covers {100 * b['area_ratio']:.1f} % of the design's area"
    return ""
