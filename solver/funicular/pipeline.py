"""Funicular meshes with planar parameter lines: P+F and P+PQ+F (paper Section 3.2.3, Figs. 11–14).

The remeshing routes of the Airy surface (automatic vertical planes, non-vertical planes,
boundary-conforming grids, the net conjugate for both surfaces) are in :mod:`solver.funicular.routes`;
this module holds the pipeline around them: the design's forces, Φ, the projection back onto
the design, the optimisation and its report.

Convention (used everywhere in planarlines): at every free (unsupported) vertex i,

    Σ_j w_ij (v_i − v_j) = (0, 0, p_i),                                           (Eq. 3)

with p_i > 0 a downward (gravity) load and w_ij > 0 compression, w_ij < 0 tension (Section 3.1).
Supports carry no equilibrium condition.

P+F remeshing (Section 3.2.3, Fig. 11(c)) of a funicular triangle mesh M (the *design*):

1. force densities of M (given, or least squares for Eq. 3 — preferring one sign when the
   loads allow it), refused with the worst vertices named when M cannot be balanced;
2. the Airy stress surface Φ of M (Section 3.2.1, :mod:`solver.funicular.airy`), mapped by the affine
   map (x, y, φ) → (x, y, s φ + a x + b y + c) that brings it closest to M.  The map keeps the
   top view, vertical planes, planar faces and conjugacy, and scales the isotropic angles
   (Eq. 4) by s, so Φ' stays a valid stress surface of the same forces divided by s; it only
   makes lengths on Φ' comparable with lengths on M (the remeshing's edge length);
3. P+PQ remeshing of Φ' along vertical planes — the whole pipeline of Section 2.2.1
   (:func:`solver.pq.pipeline.rationalize`), giving a PQ mesh Φ₁ whose U-lines lie in vertical
   planes;
4. Φ₁ projected vertically onto M: a polyline lies in a vertical plane on M exactly when it
   does on Φ₁, so the projection M₁ is a P-mesh; the forces start from the isotropic angles of
   Φ₁ (``forces_from_airy``, Eq. 4) divided by s, with a damped least-squares correction that
   also gives the free boundary edges (which Φ does not see) their forces;
5. optimisation of M₁ (Section 5): E_static (Eq. 11) with the area load (differentiated in the
   Jacobian), planar polylines (vertical planes), fairness, proximity to M, and with ``pq``
   planar faces (P+PQ+F, Fig. 13).

Non-vertical planes (Fig. 11(d)): the plane parameter of the planes on M is carried to Φ' by
the shared top view (its iso-lines on Φ' are the vertical projections of the planar sections
of M), the conjugate field is computed on Φ' for those curves, Φ' is remeshed along it and
optimised for planar faces; after the projection onto M the plane constraints are free.

Automatic vertical planes (``auto``, Section 2.2.1 on Φ'): :func:`vertical_plane_choice` scores
the plan directions by the smallest conjugate angle α on Φ' and takes a principal axis of the
plan (:func:`plan_axes`) when it keeps sin α within 5 % of the best direction's — on a vault on a
rectangle Φ' is nearly a paraboloid of revolution and every direction is as good, so a
diagonal family would cut the rectangle into ragged strips.  A design supported along a
four-sided boundary is then remeshed boundary-conforming with vertical planes
(:func:`supported_patch_sides`): the grid's boundary rows are the supported sides, the U-planes
a pencil of vertical planes through two opposite sides.  Unless given, the edge length is the
plane spacing (square quads).

The optimisation runs passes of ``iterations`` while the targets (equilibrium, δ_P, with ``pq`` δ_f) are not met and
each pass still gains, up to ``max_iterations`` (10 × ``iterations`` by default).

Free edges (Section 3.1, Fig. 9): a design supported at exactly four boundary corners, with
planes chosen automatically (``auto``), is remeshed boundary-conforming
(:func:`solver.funicular.routes.remesh_airy_conforming`, :mod:`solver.pq.patch`): the U-planes are a pencil through the
best-fit planes of two opposite free edges, the V-lines follow the conjugate direction on Φ',
and the grid's boundary rows and columns are the four free edges, so every free boundary vertex
sits on a force-carrying boundary polyline and the corners are the supports.  Given planes keep
the field-aligned remesh, whose staircase boundary cannot balance (the report says why).

P+PQ+F on a surface that is not self-Airy (Fig. 13): a mesh PQ on M whose Airy mesh is PQ on Φ
follows a net conjugate for both second forms, the eigenvectors of H_Φ⁻¹ H_M of the top-view
forms (:func:`common_conjugate_directions`; real where Φ is convex or concave).  With ``pq`` and
``auto`` the vertical planes follow the more coherent of the two families when its plan lines
are nearly parallel (:func:`common_conjugate_plane_angle`).

Self-Airy surfaces (Fig. 12): a paraboloid z = c − (x² + y²)/a under a load uniform over the
plan is its own Airy surface up to scale, φ = −(q a² / 8) z + affine, so a grid of two families
of vertical planes in orthogonal plan directions is a PP+PQ+F mesh; :func:`pp_pq_f_paraboloid`
builds a perturbed such grid and optimises it back.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Generator

import numpy as np

from solver.core.errors import InputError, SolverError
from solver.core.metrics import face_planarity
from solver.core.optimize import iter_solve
from solver.core.planes import surface_d_span
from solver.core.problem import (
    PlaneConstraint,
    Problem,
    Progress,
    Result,
    SolveOptions,
    Weights,
)
from solver.core.stages import Stage, drain, passing
from solver.core.surface import TriangleSurface
from solver.funicular.airy import airy_surface, forces_from_airy
from solver.funicular.design import design_forces
from solver.funicular.forces import corrected_forces, force_densities, vertex_loads
from solver.funicular.options import FunicularOptions
from solver.funicular.pp import iter_pp_f
from solver.funicular.pq_retries import (
    PQ_PASS_DECAY,
    PQ_PASS_FLOOR,
    PQ_RELAX_CLOSENESS,
    iter_pq_retries,
    passes_stall,
)
from solver.funicular.projection import map_supports, project_vertically
from solver.funicular.report import FunicularResult, funicular_report, route_record, target_ratio
from solver.funicular.routes import (
    common_conjugate_plane_angle,
    corner_patch_sides,
    remesh_airy_conforming,
    remesh_airy_general,
    remesh_common_net,
    supported_patch_sides,
    vertical_plane_choice,
)
from solver.funicular.walls import (
    COLLAPSE_ROUNDS,
    COLLAPSED,
    SHORT_EDGE,
    Merged,
    merge_coincident,
    merge_collapsed_rim,
    merge_folded_rim,
    off_the_walls,
    rim_onto_walls,
    split_wall_faces,
    turned_over,
    unfold_rim,
)
from solver.funicular.weights import default_weights
from solver.pq.outline import design_outline
from solver.pq.pipeline import (
    BOUNDARY_WEIGHT,
    DEFAULT_WEIGHTS,
    PlaneSpec,
    RationalizeOptions,
    Trimmed,
    iter_rationalize,
)

__all__ = [
    "FunicularOptions",
    "iter_pf_remesh",
    "pf_remesh",
]

_MIN_COHERENCE = 0.9
_SIGNED_BOUND = 0.1


# ---------------------------------------------------------------------------------- P+F pipeline
def _design_loads(design: TriangleSurface, area_load: float, plan_load: bool) -> np.ndarray:
    return vertex_loads(design.vertices, design.faces, area_load, plan=plan_load)


def _final_sign(force_sign: str, w: np.ndarray) -> str | None:
    if force_sign == "free":
        return None
    if force_sign in ("compression", "tension"):
        return force_sign
    if (w >= 0).all() and (w > 0).any():
        return "compression"
    if (w <= 0).all() and (w < 0).any():
        return "tension"
    return None


def iter_pf_remesh(
    design: TriangleSurface, forces, supports, options: FunicularOptions, *, loads=None
) -> Generator[Stage | Progress, None, FunicularResult]:
    """P+F remeshing of a funicular triangle mesh, as a generator (Section 3.2.3, Fig. 11).

    ``forces`` are the design's force densities per ``design.edges`` (None: computed,
    :func:`~solver.funicular.design.design_forces`), ``supports`` its supported vertices
    (indices or a mask), ``loads`` its vertex loads for its equilibrium check (default: the
    area load × its barycentric vertex areas).  Yields a :class:`~solver.core.stages.Stage`
    when a stage starts and every optimiser :class:`~solver.core.problem.Progress` (those of
    the Airy remeshing first), and returns a :class:`FunicularResult`.
    """
    o = options
    area_load, planes, plan_load, edge_length = o.area_load, o.planes, o.plan_load, o.edge_length
    pq, iterations, airy_iterations, weights = o.pq, o.iterations, o.airy_iterations, o.weights
    force_sign, fix_supports, equilibrium_tol = o.force_sign, o.fix_supports, o.equilibrium_tol
    conforming, max_iterations, weight_overrides = (
        o.conforming,
        o.max_iterations,
        o.weight_overrides,
    )
    t_start = time.perf_counter()
    times: dict[str, float] = {}
    diag = float(design.bbox_diagonal)
    h = float(edge_length) if edge_length is not None else diag / 30.0

    t = time.perf_counter()
    yield Stage("forces", f"force densities of the design ({design.n_faces} triangles)")
    p_design = (
        _design_loads(design, area_load, plan_load)
        if loads is None
        else np.asarray(loads, np.float64)
    )
    fr, source = design_forces(
        design, supports, p_design, forces=forces, sign=force_sign, tol=equilibrium_tol
    )
    times["forces"] = time.perf_counter() - t

    t = time.perf_counter()
    yield Stage("airy", "Airy stress surface of the design")
    airy = airy_surface(design, fr.w)
    phi_surf = airy.surface
    s = airy.scale
    times["airy"] = time.perf_counter() - t

    design_boundary = np.unique(np.concatenate(design.boundary_loops))
    # supported along its whole boundary (the walls): a mesh on any plan is cut to it
    walls = bool(fr.supports[design_boundary].all())
    sides = corner_patch_sides(design, fr.supports)
    plane_choice = None
    auto_spec = None
    supported = False  # boundary-conforming on a supported boundary (vertical planes)
    if sides is None and planes.auto is not None and not pq and conforming is not False:
        yield Stage("planes", "vertical planes: the plan's axes where they are as good")
        auto_spec, plane_choice = vertical_plane_choice(design, phi_surf, planes.auto)
        if auto_spec is not None:
            sides = supported_patch_sides(
                design, fr.supports, np.radians(plane_choice["theta_deg"])
            )
            supported = sides is not None
    if conforming is None:
        conforming = sides is not None and planes.auto is not None
    elif conforming and sides is None:
        raise InputError(
            "a boundary-conforming remesh needs a design with one boundary loop "
            "supported at exactly four corners"
        )
    free_edges = bool(conforming) and not supported
    vertical = not conforming and (
        planes.normals is None
        or bool(
            np.all(
                np.abs(np.asarray(planes.normals, float).reshape(-1, 3)[:, 2])
                <= 1e-12 * np.linalg.norm(np.asarray(planes.normals, float).reshape(-1, 3), axis=1)
            )
        )
    )
    rat = None
    conforming_info = None
    common_info = None
    curved = False
    n_auto = planes.auto
    if pq and n_auto is not None and not conforming:
        # P+PQ+F: vertical planes along the common conjugate net of M and Φ (Fig. 13)
        t = time.perf_counter()
        yield Stage("curvature", "common conjugate directions of the design and its Airy surface")
        theta, common_info = common_conjugate_plane_angle(design, phi_surf)
        times["common_conjugate"] = time.perf_counter() - t
        # parallel vertical planes can follow the family only where its plan lines are nearly
        # parallel (measured: coherence 0.9999 on a rotated elliptic paraboloid, 0.64 on the
        # form-found vault on a rectangle, whose common net turns by 45° into the corners);
        # otherwise the grid follows the curved net.  Where H_M ∝ H_Φ everywhere (self-Airy)
        # every Φ-conjugate net is M-conjugate and the usual remeshing of Φ applies.
        common_info["used"] = bool(
            np.isfinite(theta)
            and (
                o.pq_net == "vertical"
                or (o.pq_net == "auto" and max(common_info["coherence"]) >= _MIN_COHERENCE)
            )
        )
        if not np.isfinite(theta):
            common_info["route"] = "self-Airy: the Airy remeshing"
        elif common_info["used"]:
            common_info["route"] = "vertical planes"
            planes = PlaneSpec(picks=((0.0, theta),), n_planes=n_auto)
            if edge_length is None:  # square quads: the edge length of the plane spacing
                lo, hi = surface_d_span(phi_surf, theta)
                h = (hi - lo) / n_auto
        else:
            yield Stage("remesh", "grid along the common conjugate net (its lines curve in plan)")
            q_mesh, plane_list, net_info = remesh_common_net(design, phi_surf, n_auto, h)
            common_info.update({"route": "curved", **net_info})
            curved, vertical = True, False
            times["airy_remesh"] = time.perf_counter() - t
    if conforming:
        assert sides is not None  # refused above otherwise
        t = time.perf_counter()
        n_planes = planes.auto if planes.auto is not None else (planes.n_planes or 0)
        if not n_planes:
            n_planes = max(3, int(round(diag / (np.sqrt(2.0) * h))) + 1)
        elif edge_length is None:
            # square quads: V-edges as long as the U-lines' spacing along sides 1 and 3 (where
            # the U-lines end)
            ends = [
                float(np.linalg.norm(np.diff(design.vertices[sd], axis=0), axis=1).sum())
                for sd in (sides[1], sides[3])
            ]
            h = 0.5 * sum(ends) / (max(3, int(n_planes)) - 1)
        q_mesh, plane_list, conforming_info = yield from remesh_airy_conforming(
            design, phi_surf, sides, n_planes, h, vertical=supported
        )
        times["airy_remesh"] = time.perf_counter() - t
    elif curved:
        pass  # q_mesh and plane_list from the common conjugate net above
    elif vertical:
        if planes.auto is not None and not pq:
            if plane_choice is None:
                yield Stage("planes", "vertical planes: the plan's axes where they are as good")
                auto_spec, plane_choice = vertical_plane_choice(design, phi_surf, planes.auto)
            planes = auto_spec if auto_spec is not None else planes
            if edge_length is None:  # square quads: the edge length of the plane spacing
                h = plane_choice["spacing"]
        opts = RationalizeOptions(
            planes=planes,
            edge_length=h,
            weights=DEFAULT_WEIGHTS,
            plane_mode="vertical",
            iterations=airy_iterations,
            # one family of vertical planes, the best even near an asymptotic direction of Φ'
            # (its warnings say where): no sectors (the courtyard vault failed with them)
            sector_fallback=False,
            best_effort_auto=True,
            # a design on walls: the Airy mesh is cut to the outline (the design's and Φ's
            # plan is one), its rim vertices on the walls become the supports; otherwise the
            # grid of whole quads (a free edge must be a force-carrying polyline, Sec. 3.1).
            # P+PQ+F is cut too; its rim then slides along the walls (a hard constraint) and
            # its faces at the walls become triangles (below): with the supports fixed on the
            # walls the ellipse vault of the tests stalled at delta_f 5.2e-3, and held there
            # by the boundary term alone its rim ended 1.9 % of the diagonal off them
            trim=walls and o.trim,
            # (measured: the vault on a rectangle cut to its walls with planes at 30°, 13
            # slivers merged left 13 free vertices of valence 3, equilibrium 2.2e-3 of the mean
            # load; kept, 1.5e-7)
            merge_slivers=False,
            # the Airy grid keeps its measured path: with the floor on edge lengths of P+PQ
            # the elliptical vault of the tests, cut to its walls, stalled at delta_P 2.1e-3
            # (4.5e-8 of the mean load and converged without it)
            min_spacing=0.0,
        )
        try:
            rat = yield from passing(iter_rationalize(phi_surf, opts), Stage, Progress)
        except SolverError as exc:
            raise SolverError(f"the P+PQ remeshing of the Airy surface failed: {exc}") from None
        q_mesh = rat.optimized.mesh
        plane_list = [
            PlaneConstraint(
                vertices=pc.vertices,
                orientation="vertical",
                normal=nrm,
                offset=float(off),
                family="U",
                index=pc.index,
            )
            for pc, nrm, off in zip(
                rat.optimized.planes,
                rat.optimized.plane_normals,
                rat.optimized.plane_offsets,
                strict=True,
            )
        ]
        times.update({f"airy_{k}": v for k, v in rat.report["seconds"].items()})
    else:
        t = time.perf_counter()
        q_mesh, plane_list = yield from remesh_airy_general(
            design, phi_surf, planes, h, airy_iterations
        )
        times["airy_remesh"] = time.perf_counter() - t
    plane_tuple = tuple(plane_list)
    trimmed = rat.trimmed if rat is not None else None
    walls_outline = design_outline(design, edge_length=h) if trimmed is not None else None
    if trimmed is not None and walls_outline is not None:
        # a vertex the Airy run carried onto a wall point (2 mm of noise on the courtyard
        # vault): the two are one, else their wall triangle has no top view to balance
        if joined := merge_coincident(q_mesh, plane_tuple, walls_outline, COLLAPSED * h):
            q_mesh, plane_tuple = joined.mesh, joined.planes
            trimmed = dataclasses.replace(trimmed, result=joined.cut(trimmed.result, "joined"))
    wall_struts = 0
    if pq and trimmed is not None:
        # P+PQ+F cut to the walls: the panels at the walls are triangles (their planarity
        # and the walls conflict otherwise, solver.funicular.walls)
        q_mesh, struts = split_wall_faces(q_mesh, q_mesh.boundary_vertex_mask)
        wall_struts = int(struts.size)

    t = time.perf_counter()
    yield Stage("project", f"vertical projection of {q_mesh.n_vertices} vertices onto the design")
    qv = q_mesh.vertices
    w_airy = forces_from_airy(qv, q_mesh.face_lists(), qv[:, 2], edges=q_mesh.edges) / s
    m1v, _ = project_vertically(qv, design)
    if walls_outline is not None:
        # the cut mesh's rim onto the walls exactly (the Airy run held it there by a penalty)
        corners = trimmed.result.corner_vertices if trimmed is not None else None
        m1v = rim_onto_walls(m1v, q_mesh, plane_tuple, walls_outline, h, held=corners)
    m1 = q_mesh.with_vertices(m1v)
    supp1, support_offsets = map_supports(design, fr.supports, m1)
    wall_lines = 0
    if trimmed is not None:
        # the cut mesh's rim lies on the walls: all of it is supported
        supp1 = np.union1d(supp1, np.flatnonzero(m1.boundary_vertex_mask))
        # a polyline cut down to wall points alone is part of the wall: no plane
        plane_tuple, wall_lines = off_the_walls(plane_tuple, m1.boundary_vertex_mask)
    loads0 = area_load * m1.vertex_areas(plan=plan_load)
    w0 = corrected_forces(m1, w_airy, supp1, loads0)
    sign = _final_sign(force_sign, fr.w)
    if free_edges and sign is not None:
        # the optimiser keeps the sign by w = ±u², which cannot leave u ≈ 0: start from the
        # best balance of one sign bounded away from zero instead of clipping w0 there
        # (measured, 10 x 10 corner shell, 11 planes: stuck at 3.2e-3 with an edge at w = 2e-7)
        bound = _SIGNED_BOUND * float(np.median(np.abs(w0)))
        w0 = force_densities(m1v, m1.edges, supp1, loads0, sign=sign, bound=bound).w
    times["project"] = time.perf_counter() - t

    if fix_supports is None:
        fix_supports = (vertical and not pq) or bool(conforming)
    t = time.perf_counter()
    wts = (
        weights
        if weights is not None
        else default_weights(pq=pq, conforming=free_edges, supported=supported)
    )
    if weight_overrides and weights is None:  # the route's defaults, some terms replaced
        wts = Weights.from_dict(
            {**wts.as_dict(), **{k: float(v) for k, v in weight_overrides.items()}}
        )
    if pq and wts.pq == 0:
        wts = Weights(**{**wts.as_dict(), "pq": 1.0})
    if not pq and weights is None:
        wts = Weights(**{**wts.as_dict(), "pq": 0.0})
    if wts.static == 0:
        raise InputError("the static weight must be positive for a funicular mesh")
    if o.closeness_scale != 1.0:  # P+PQ+F's continuation (see the end of this function)
        wts = wts.relaxed(o.closeness_scale)
    yield Stage(
        "optimize",
        f"optimising {m1.n_vertices} vertices: E_static + P"
        + (" + PQ" if pq else "")
        + " + fairness + proximity",
    )
    # the polylines' last segments at the walls are cut short: fairness with uneven spacing
    uneven = trimmed.result.cut_vertices if trimmed is not None else None
    rim_terms: dict = {}
    fixed1 = supp1 if fix_supports else None
    if trimmed is not None and walls_outline is not None and not fix_supports:
        # the cut rim slides along the walls (a hard constraint), the plan's corners held
        rim_terms = {
            "boundary_curves": walls_outline.loops,
            "boundary_corners": walls_outline.corners,
            "boundary_vertices": np.flatnonzero(m1.boundary_vertex_mask),
            "boundary_hard": True,
        }
        fixed1 = trimmed.result.corner_vertices if trimmed.result.corner_vertices.size else None
        if wts.boundary == 0:
            wts = Weights(**{**wts.as_dict(), "boundary": BOUNDARY_WEIGHT})
    problem = Problem(
        mesh=m1,
        weights=wts,
        planes=plane_tuple,
        reference=(design.vertices, design.faces),
        fixed=fixed1,
        supports=supp1,
        area_load=float(area_load),
        plan_load=plan_load,
        forces=w0,
        force_sign=sign,
        uneven=uneven,
        **rim_terms,
    )
    # continuation: fairness and proximity pull the mesh off the balanced planar state they
    # compete with; on the boundary-conforming and curved grids a pass with a tenth of them
    # removes most of that bias (measured: 12 x 8 corner shell, 15 planes, equilibrium 1.3e-3
    # -> 5e-5 with the mean distance unchanged at 7e-4 of the diagonal; vault of the tests on
    # the curved common net, 12 planes, 100 iterations, δ_f 5.5e-3 -> 5.8e-4, equilibrium 5.6e-4
    # -> 1.4e-4).  There the first pass stops at its penalty balance and the second one ends
    # with the constraint phase.  Further passes run while the run has not converged and the
    # passes still gain, up to ``max_iterations`` weighted iterations in all.
    pending = bool(conforming or curved)  # the continuation pass is always run there
    cap = int(max_iterations) if max_iterations is not None else 3 * int(iterations)
    solve_opts = SolveOptions(
        iterations=iterations,
        tolerance=o.tolerance,
        exact=o.exact,
        closeness=PQ_RELAX_CLOSENESS if o.closeness_scale < 1.0 else SolveOptions.closeness,
        # P+PQ+F: the damping by the steps' gain ratio (measured on the ellipse vault cut to
        # its walls: 30 planes in 17 s instead of 44 s, 40 planes in 43 s instead of 60 s,
        # both within the targets)
        damping_rule="gain" if pq else "relax",
    )
    result = yield from iter_solve(
        problem,
        options=dataclasses.replace(
            solve_opts, iterations=min(iterations, cap), exact=o.exact and not pending
        ),
    )

    def ratio_of(run: Result) -> float:
        """A pass's worst target over its bound (with the supports of the mesh it ran on)."""
        return target_ratio(run, supp1, area_load, plan_load, pq, equilibrium_tol)

    def unfolds(run: Result, ratio: float) -> bool:
        """A pass after wall points were moved or merged: kept when it folds less than the
        kept one and meets the targets, or misses them by no more."""
        return (
            run.status != "diverged"
            and run.forces is not None
            and turned_over(run.mesh)[0] < turned_over(result.mesh)[0]
            and ratio <= max(1.0, ratios[kept_pass - 1])
        )

    # the passes' factor on fairness and closeness
    relaxed = 0.1 if conforming or curved else 1.0
    used, passes = result.iterations - result.phase_iterations, 1
    phase_total = result.phase_iterations
    history = tuple(result.history)
    phase_start = result.phase_start
    ratios = [ratio_of(result)]
    # a pass may end worse than the one before (measured: the form-found vault on an ellipse
    # cut to its walls, 12 planes, equilibrium 1.7e-4 after the third pass, 9e-4 after the
    # fourth): the best one is kept
    best, best_pass = result, 0

    def absorb(second: Result) -> None:
        """A further pass's history and constraint phase joined to the run's."""
        nonlocal history, phase_start, phase_total
        if second.phase_start is not None:
            phase_start = len(history) - 1 + second.phase_start
        phase_total += second.phase_iterations
        history = history + tuple(second.history[1:])

    def polish(result: Result) -> Problem:
        return Problem(
            mesh=result.mesh,
            weights=wts.relaxed(relaxed),
            planes=result.planes,
            reference=(design.vertices, design.faces),
            fixed=fixed1,
            supports=supp1,
            area_load=float(area_load),
            plan_load=plan_load,
            forces=result.forces,
            force_sign=sign,
            uneven=uneven,
            **rim_terms,
        )

    while (
        result.status != "diverged"
        and result.forces is not None
        and iterations > 0
        and used < cap
        and (pending or not result.converged)
    ):
        if not pending and passes_stall(ratios, pq):
            break
        yield Stage(
            "optimize",
            "continuation with a tenth of the fairness and proximity"
            if conforming or curved
            else "continuation: the constraints are not met yet",
        )
        if pq and not pending and relaxed * PQ_PASS_DECAY >= PQ_PASS_FLOOR * (1 - 1e-9):
            # P+PQ+F: each further pass with a tenth of the last one's fairness and closeness
            relaxed *= PQ_PASS_DECAY
        second = yield from iter_solve(
            polish(result),
            options=dataclasses.replace(solve_opts, iterations=min(iterations, cap - used)),
        )
        if second.status == "diverged" or second.forces is None:
            break
        absorb(second)
        used += second.iterations - second.phase_iterations
        passes, pending = passes + 1, False
        result = second
        ratios.append(ratio_of(result))
        if ratios[-1] < ratios[best_pass]:
            best, best_pass = result, len(ratios) - 1
    kept_pass = len(ratios)
    if best is not result and not result.converged:
        result, kept_pass = best, best_pass + 1
    repaired_from = kept_pass  # the passes after it are on wall points moved or merged

    def keep(second: Result, ratio: float) -> None:
        """A further pass kept: joined to the run, its ratio recorded, the run's result."""
        nonlocal passes, result, kept_pass
        absorb(second)
        passes += 1
        ratios.append(ratio)
        result, kept_pass = second, len(ratios)

    def on_merged(m: Merged) -> tuple:
        """The kept result on a mesh whose wall points were merged (its mesh, planes and
        forces), and the supports, the held vertices, the uneven ones and the rim terms on its
        vertices."""
        return (
            dataclasses.replace(result, mesh=m.mesh, planes=m.planes, forces=m.forces),
            m.remap(supp1),
            m.remap(fixed1) if fixed1 is not None else None,
            m.remap(uneven) if uneven is not None else None,
            {**rim_terms, "boundary_vertices": m.remap(rim_terms["boundary_vertices"])},
        )

    # wall points that slid past each other fold a wall triangle back: each goes back between
    # its neighbours on the rim, and one more pass runs from there; it is kept when it folds
    # less and still meets the targets (or misses them by no more)
    moved = (
        unfold_rim(result.mesh, walls_outline, fixed1)
        if rim_terms and walls_outline is not None and used < cap and result.forces is not None
        else None
    )
    if moved is not None:
        yield Stage("optimize", "wall points that slid past each other put back in order")
        again = yield from iter_solve(
            dataclasses.replace(polish(result), mesh=result.mesh.with_vertices(moved)),
            options=dataclasses.replace(solve_opts, iterations=min(iterations, cap - used)),
        )
        ratio = ratio_of(again)
        if unfolds(again, ratio):
            keep(again, ratio)
    # folds left: a wall triangle whose two wall points want to end together (two V lines
    # landing on one support, the L vault at 24 planes: put back in order they slid past each
    # other again) has them merged, and passes run from there as above (kept when they fold
    # less and meet the targets or miss them by no more); then, folds left, also one whose two
    # vertices inside do (two polylines that crossed before the wall)
    for inner in (False, True):
        merged = (
            merge_folded_rim(
                result.mesh, result.planes, result.forces, walls_outline, fixed1, inner=inner
            )
            if rim_terms
            and walls_outline is not None
            and used < cap
            and result.forces is not None
            and turned_over(result.mesh)[0] > 0
            else None
        )
        if merged is None or trimmed is None:
            continue
        yield Stage("optimize", f"{merged.merged} pair(s) of folded wall triangles merged")
        before = (result, supp1, fixed1, uneven, rim_terms)
        trial, supp1, fixed1, uneven, rim_terms = on_merged(merged)
        tried: list[tuple[Result, float]] = []
        while used < cap:
            second = yield from iter_solve(
                polish(trial),
                options=dataclasses.replace(solve_opts, iterations=min(iterations, cap - used)),
            )
            if second.status == "diverged" or second.forces is None:
                break
            used += second.iterations - second.phase_iterations
            trial = second
            tried.append((second, ratio_of(second)))
            if second.converged or passes_stall([r for _, r in tried], pq):
                break
        pick = min(range(len(tried)), key=lambda k: tried[k][1]) if tried else None
        if pick is not None and unfolds(*tried[pick]):
            for second, ratio in tried[: pick + 1]:
                absorb(second)
                ratios.append(ratio)
            passes += pick + 1
            result, kept_pass = tried[pick][0], len(ratios)
            trimmed = dataclasses.replace(
                trimmed, result=merged.cut(trimmed.result, "merged_wall_points")
            )
            # each merge takes a wall triangle's edge into the mesh (a strut) into the
            # polyline's last edge beside it
            wall_struts -= merged.merged
        else:
            result, supp1, fixed1, uneven, rim_terms = before
    # a wall point that slid onto its neighbour or a corner of the plan (their wall triangle has
    # no area), two V polylines together: merged; points that run together then merge in a
    # further round (the courtyard handed over, 20 planes: two 0.25 mm apart after the first)
    for _ in range(COLLAPSE_ROUNDS + 1):
        collapsed = None
        if rim_terms and walls_outline is not None and result.forces is not None:
            at = (result.mesh, result.planes, result.forces, walls_outline, fixed1, COLLAPSED * h)
            # the wall points first; then (P+PQ+F) two V polylines together inside too
            collapsed = merge_collapsed_rim(*at) or (
                merge_collapsed_rim(*at, inner=SHORT_EDGE * h) if pq else None
            )
        if collapsed is None or trimmed is None:
            break
        yield Stage("optimize", f"{collapsed.merged} vertices on a neighbour merged")
        before = (result, supp1, fixed1, uneven, rim_terms)
        trial, supp1, fixed1, uneven, rim_terms = on_merged(collapsed)
        # the constraint phase, a whole pass where it ends farther from the targets (the L with
        # its forces, 20 planes: 1.5e-3), kept if it turns no more faces over (at 30: 1 more)
        folds = turned_over(result.mesh)[0]
        for its in (0, min(iterations, cap - used)):
            second = yield from iter_solve(
                polish(trial), options=dataclasses.replace(solve_opts, iterations=its)
            )
            used += second.iterations - second.phase_iterations
            ratio = ratio_of(second) if second.forces is not None else float("inf")
            ok = second.status != "diverged" and ratio <= max(1.0, ratios[kept_pass - 1])
            if ok := ok and turned_over(second.mesh)[0] <= folds:
                break
        if not ok:
            result, supp1, fixed1, uneven, rim_terms = before
            break
        keep(second, ratio)
        trimmed = dataclasses.replace(
            trimmed, result=collapsed.cut(trimmed.result, "collapsed_wall_points")
        )
        wall_struts -= collapsed.merged - collapsed.inner
    if (
        kept_pass > repaired_from
        and ratios[kept_pass - 1] > ratios[repaired_from - 1]
        and not result.converged
        and used < cap
    ):
        # wall points moved or merged left it farther from the targets (the ellipse vault at
        # 42 planes: 0.2 of the targets before, 0.3-0.5 after): one more pass, kept if closer
        yield Stage("optimize", "one more pass on the merged wall points")
        second = yield from iter_solve(
            polish(result),
            options=dataclasses.replace(solve_opts, iterations=min(iterations, cap - used)),
        )
        used += second.iterations - second.phase_iterations
        ratio = ratio_of(second) if second.forces is not None else float("inf")
        folds = turned_over(second.mesh)[0] - turned_over(result.mesh)[0]  # none more
        if second.status != "diverged" and ratio < ratios[kept_pass - 1] and folds <= 0:
            keep(second, ratio)
    if (
        o.exact
        and result.phase_start is None
        and not result.converged
        and result.status != "diverged"
        and result.forces is not None
    ):
        # the cap ended the passes before one with the constraint phase: run it alone
        yield Stage("optimize", "constraint phase")
        second = yield from iter_solve(
            polish(result), options=dataclasses.replace(solve_opts, iterations=0)
        )
        if second.status != "diverged" and second.forces is not None:
            absorb(second)
            result = second
    result = dataclasses.replace(result, history=history, phase_start=phase_start)
    times["optimize"] = time.perf_counter() - t
    if result.status == "diverged":
        raise SolverError(f"the P+F optimisation failed: {result.message}")
    if result.forces is None:
        raise SolverError("the optimiser returned no forces")
    forces1 = result.forces
    mesh = result.mesh
    loads1 = area_load * mesh.vertex_areas(plan=plan_load)
    report = funicular_report(
        mesh,
        forces1,
        supp1,
        loads1,
        result.planes,
        reference=(design.vertices, design.faces),
        pq=pq,
    )
    notes, boundary = route_record(
        design,
        mesh,
        pq=pq,
        walls=walls,
        conforming=bool(conforming),
        supported=supported,
        curved=curved,
        cut=(
            Trimmed(outline=walls_outline, result=trimmed.result, planes=())
            if trimmed is not None and walls_outline is not None
            else None
        ),
        wall_struts=wall_struts,
        wall_lines=wall_lines,
    )
    report.update(
        {
            "notes": notes,
            "boundary": boundary,
            "force_sign": sign or "free",
            "weights": wts.as_dict(),  # the λ of the route taken, overrides applied
            "plan_load": bool(plan_load),
            "area_load": float(area_load),
            "edge_length_target": h,
            "vertical_planes": bool(vertical),
            "boundary_conforming": conforming_info,
            "plane_choice": plane_choice,
            "common_conjugate": common_info,
            "design": {
                "V": design.n_vertices,
                "F": design.n_faces,
                "E": int(design.edges.shape[0]),
                "forces": source,
                "equilibrium_max_over_mean_load": fr.max_residual,
                "equilibrium_mean_over_mean_load": fr.mean_residual,
                "compression_edges": fr.n_compression,
                "tension_edges": fr.n_tension,
                "supports": int(fr.supports.sum()),
            },
            "airy": {
                "scale": s,
                "fit_rms_over_diagonal": airy.fit_rms / diag,
                "closing_spread": float(airy.airy.max_spread),
            },
            "airy_remesh": (
                {
                    "delta_f_max": rat.report["delta_f_max"],
                    "V": rat.report["V"],
                    "family": rat.report["family"],
                    "auto": rat.report.get("auto"),
                    "warnings": rat.report["warnings"],
                }
                if rat is not None
                else {
                    "delta_f_max": float(face_planarity(q_mesh.vertices, q_mesh.faces).max()),
                    "V": q_mesh.n_vertices,
                }
            ),
            "support_offset_max": float(support_offsets.max()) if support_offsets.size else 0.0,
            "planes": [
                {"normal": nrm.tolist(), "offset": float(off)}
                for nrm, off in zip(result.plane_normals, result.plane_offsets, strict=True)
            ],
            **result.summary(),
            "iterations": used + phase_total,
            "constraint_phase_iterations": phase_total,
            "optimizer_passes": passes,
            "target_ratio_per_pass": ratios,
            "kept_pass": kept_pass,
            # P+PQ+F's continuation: the factor on the route's fairness and closeness
            "closeness_scale": o.closeness_scale,
            "energies": result.energies,
            "backend": result.backend,
            "seconds": {**times, "total": time.perf_counter() - t_start},
        }
    )
    out = FunicularResult(
        mesh=mesh,
        forces=forces1,
        loads=loads1,
        supports=supp1,
        planes=result.planes,
        plane_normals=result.plane_normals,
        plane_offsets=result.plane_offsets,
        optimized=result,
        design=design,
        design_forces=fr,
        airy=airy,
        airy_mesh=q_mesh,
        rationalized=rat,
        report=report,
    )
    if pq:
        out = yield from iter_pq_retries(
            out,
            lambda again: iter_pf_remesh(design, forces, supports, again, loads=loads),
            o,
            result=result,
            weights_given=weights is not None,
            curved=curved,
            walls=walls,
        )
    if o.pp:
        out = yield from iter_pp_f(
            out,
            area_load=float(area_load),
            plan_load=bool(plan_load),
            walls=trimmed is not None or bool(supported),
            v_planes=o.v_planes,
            weight_overrides=weight_overrides,
            iterations=iterations,
            tolerance=o.tolerance,
            exact=o.exact,
        )
    return out


def pf_remesh(
    design: TriangleSurface,
    forces,
    supports,
    *,
    loads=None,
    options: FunicularOptions | None = None,
    **kwargs,
) -> FunicularResult:
    """Remesh a funicular triangle mesh by a P+F (``pq``: P+PQ+F) quad mesh (Section 3.2.3).

    :func:`iter_pf_remesh` run to its result; ``options`` or the keyword arguments of a
    :class:`FunicularOptions`.

    Raises
    ------
    InputError
        For a design that cannot be balanced (naming the worst vertices), a folded top view,
        bad planes or options.
    SolverError
        When an optimisation diverges.
    """
    if options is None:
        options = FunicularOptions(**kwargs)
    elif kwargs:
        options = dataclasses.replace(options, **kwargs)
    return drain(iter_pf_remesh(design, forces, supports, options, loads=loads))
