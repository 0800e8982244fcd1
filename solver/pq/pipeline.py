"""P+PQ rationalisation of a given surface, end to end (paper Section 2.2.1, Fig. 7).

The one P+PQ pipeline: ``planarlines rationalize`` and the window's runs both call
:func:`iter_rationalize` with a :class:`RationalizeOptions` record.  The stages, each a
function of its own module:

1. curvature by jet fitting at the face barycentres (:mod:`solver.pq.curvature`), the (d, θ)
   quality map of vertical planes (:mod:`solver.pq.quality`) and, for the window, the
   asymptotic net (:mod:`solver.pq.asymptotic`): the :class:`Analysis`;
2. the plane family: from picked (d, θ) points (interpolated), from general planes, or chosen
   automatically (:mod:`solver.pq.plane_choice`), with the envelope and asymptotic warnings;
3. the conjugate field guided by the planes and the field-aligned quad grid
   (:mod:`solver.pq.field`, :mod:`solver.pq.remesh`), with one plane constraint per plane;
   when the design is a height field over its plan (a roof), the grid is made on the design
   extended past its boundary and over its holes (:mod:`solver.pq.extension`), with the family
   continued past its ends, and then cut back to the design's outline
   (:mod:`solver.pq.trim`): whole quads inside, planar polygons along the boundary, every
   planar polyline from boundary to boundary (``trim``, on by default);
4. optimisation (:mod:`solver.core.optimize`): planar U-lines (P), planar faces (PQ),
   fairness, closest-point and tangent-plane proximity, fixed vertices and handles, the planes
   kept vertical or freed; a trimmed mesh's boundary vertices held on the design's boundary
   (sliding along it) and its plan corners fixed;
5. the report of Section 5.2 (:func:`solver.pq.report.pq_report`), with the coverage figures of a trimmed mesh
   (:mod:`solver.pq.coverage`).

A run may start from parts made before (:class:`Given`: the analysis, the family, a quad mesh
with its plane constraints, fixed vertices and handles): the window keeps them between runs
and edits.  :func:`iter_rationalize` yields a :class:`~solver.core.stages.Stage` when a stage
starts, the :class:`Analysis`, a :class:`FamilyChosen` when it chose the planes, the
:class:`Remeshed` grid and every optimiser :class:`~solver.core.problem.Progress`, and returns
a :class:`RationalizeResult`.
"""

from __future__ import annotations

import dataclasses
import numbers
import time
from collections.abc import Generator
from dataclasses import dataclass
from dataclasses import field as dc_field
from typing import Any

import numpy as np

from solver.core.errors import InputError, SolverError
from solver.core.mesh import QuadMesh
from solver.core.optimize import iter_solve
from solver.core.planes import PlaneFamily, family_from_planes, surface_d_span
from solver.core.problem import PlaneConstraint, Problem, Result, SolveOptions, Weights
from solver.core.stages import Stage, drain
from solver.core.surface import TriangleSurface
from solver.pq.asymptotic import AsymptoticNet, asymptotic_net
from solver.pq.curvature import SurfaceCurvature, jet_fit_curvature
from solver.pq.extension import extend_family, extend_surface
from solver.pq.field import ConjugateField, guide_field, plane_parameter
from solver.pq.outline import Outline, OutlineError, design_outline
from solver.pq.plane_choice import (
    FamilyWarning,
    NoFamilyError,
    auto_vertical_family,
    check_family,
    interpolate_vertical,
    spacing_for_edge_length,
)
from solver.pq.quality import QualityMap, quality_map
from solver.pq.remesh import RemeshResult, remesh
from solver.pq.report import (
    ORTHOGONAL_TARGETS,
    TARGETS,
    boundary_report,
    broken_mesh_message,
    mesh_figures,
    midline_report,
    pq_report,
)
from solver.pq.sectors import SectorSpec
from solver.pq.trim import TrimResult, trim_to_outline

__all__ = [
    "Analysis",
    "DEFAULT_DIVISIONS",
    "DEFAULT_WEIGHTS",
    "FACE_KINDS",
    "ORTHOGONAL_TARGETS",
    "TARGETS",
    "ORTHOGONAL_WEIGHTS",
    "FamilyChosen",
    "Given",
    "PLANE_MODES",
    "PlaneSpec",
    "RationalizeOptions",
    "RationalizeResult",
    "Remeshed",
    "Trimmed",
    "analyse",
    "boundary_report",
    "broken_mesh_message",
    "rationalize_result",
    "choose_family",
    "extension_margin",
    "family_spacing",
    "family_from_picks",
    "iter_rationalize",
    "plane_constraints_of",
    "mesh_figures",
    "midline_report",
    "pq_report",
    "rationalize",
]

# After Table 2, Figs. 8(b, d): λ1 = 1 (P), λ2 = 5 (PQ), λ5 = 0.1 (fairness), λ7 = 0.3 (tangent
# proximity); a little closest-point proximity keeps vertices from sliding along the surface.
# Measured on the examples (edge length = diagonal / 40): δ_f max 2e-5 (dome) to 3e-4 (wave)
# with these weights, against 7e-5 to 1e-3 with λ2 = 1, λ5 = 0.15.
DEFAULT_WEIGHTS = Weights(pp=1.0, pq=5.0, fair=0.1, prox=0.02, prox_tan=0.3)
# P+90° (Sec. 6.3, Table 3): the U polylines planar (λ1), the V polylines crossing them at
# right angles through equal diagonals (λ3, Eq. 10), the faces free to twist; the same fairness
# and proximity as P+PQ
ORTHOGONAL_WEIGHTS = Weights(pp=1.0, orth=1.0, fair=0.1, prox=0.02, prox_tan=0.3)
# "planar": planar faces (P+PQ, the conjugate field); "orthogonal": parameter lines crossing at
# right angles (P+90°, the orthogonal field)
FACE_KINDS = ("planar", "orthogonal")
DEFAULT_DIVISIONS = 40  # the edge length is the bounding-box diagonal / 40 unless given
# "vertical" keeps n_z = 0 while optimising, "free" lets the planes tilt (horizontal planes
# belong to the PP+90° and funicular modes, Fig. 19(b))
PLANE_MODES = ("vertical", "free")
# the extension reaches this many edge lengths past the design's outline (the grid's staircase
# of whole quads then lies outside the outline everywhere; more where strips meet it obliquely,
# :func:`extension_margin`), on collar points half an edge length apart (the collar is smooth:
# its sections need no finer points); a trimmed mesh's boundary vertices are held on the
# outline with this λ
EXTENSION_MARGIN = 2.5
EXTENSION_SPACING = 0.5
EXTENSION_STRIPS = 1.25
BOUNDARY_WEIGHT = 10.0
# no edge ends shorter than this fraction of its length in the remeshed grid (a hard
# constraint, solver.core.energies.spacing): where the planes meet nearly asymptotic directions
# the conjugate curves bunch up, and without it the optimiser met planar faces by running two
# vertices together (seen on a holed saddle at 3 planes and on the lilium roof in sectors)
MIN_SPACING = 0.2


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
        for name, value in (("auto", self.auto), ("n_planes", self.n_planes)):
            if value is not None and (
                not isinstance(value, numbers.Integral) or isinstance(value, bool)
            ):
                raise InputError(f"{name} must be a whole number of planes, got {value!r}")
        if self.auto is not None and self.auto < 2:
            raise InputError("--auto needs at least 2 planes")
        if self.n_planes is not None and self.n_planes < 2:
            raise InputError("a plane family needs at least 2 planes")


@dataclass(frozen=True, kw_only=True)
class RationalizeOptions:
    """The options of a P+PQ run, the same record for the command and the window.

    ``planes`` is None when the run is given its family (:class:`Given`).  When every
    direction of automatic planes comes close to an asymptotic direction somewhere, the run
    takes sectors around a singular vertex (``sector_fallback``); where the sectors refuse
    too, ``best_effort_auto`` takes the best single family anyway and its warnings say where
    (the window's way); without it that is an :class:`InputError` (the command's).
    """

    planes: PlaneSpec | None = None
    edge_length: float | None = None  # default: bounding-box diagonal / DEFAULT_DIVISIONS
    weights: Weights = DEFAULT_WEIGHTS
    plane_mode: str = "vertical"
    iterations: int = 100  # a cap: the run stops when it converges
    damping: float = 1e-6
    tolerance: float = 1e-6  # the constraints' tolerance (δ_f, δ_P)
    exact: bool = True  # the constraint phase after the weighted one
    jet_degree: int = 2
    jet_rings: int = 2
    n_d: int = 200
    n_theta: int = 180
    min_alpha_deg: float = 10.0
    asymptotic: bool = False  # trace the asymptotic net in the analysis (the window shows it)
    best_effort_auto: bool = False
    trim: bool = True  # extend, remesh and cut back to the design's outline (height fields)
    # a four-sided plan whose two opposite sides lie in planes of the family gets a grid whose
    # first and last U-lines are those sides (solver.pq.conforming) instead of a cut one; a run
    # of it that misses the targets is made again cut
    conforming: bool = True
    # merge the cut faces that are slivers into their neighbours (a merge drops the edge they
    # share: the funicular route keeps them, since a free vertex that loses its edge to the
    # wall cannot be balanced)
    merge_slivers: bool = True
    faces: str = "planar"  # one of FACE_KINDS: P+PQ or P+90°
    # piecewise-planar P+PQ in sectors around a singular vertex (solver.pq.sectors): always
    # when given; with automatic planes also when no single family avoids the asymptotic
    # directions (``sector_fallback``)
    sectors: SectorSpec | None = None
    sector_fallback: bool = True
    min_spacing: float = MIN_SPACING  # no edge ends shorter than this part of its start

    def __post_init__(self):
        if self.faces not in FACE_KINDS:
            raise InputError(
                f"the faces must be 'planar' (P+PQ) or 'orthogonal' (P+90°), not {self.faces!r}"
            )
        if self.faces == "orthogonal" and not self.weights.orth > 0:
            raise InputError(
                "a P+90° mesh needs the orthogonality weight orth above 0 (its V polylines cross "
                "the planar ones at right angles through equal diagonals, Eq. 10)"
            )
        if self.plane_mode not in PLANE_MODES:
            raise InputError(
                f"the plane mode must be 'vertical' or 'free', not {self.plane_mode!r}: the "
                "planes of a P+PQ family come from the quality map of vertical planes "
                "(horizontal planes belong to the PP+90° and funicular modes, Fig. 19(b))"
            )
        if self.edge_length is not None and not (
            np.isfinite(self.edge_length) and self.edge_length > 0
        ):
            raise InputError(f"the edge length must be a positive number, got {self.edge_length!r}")
        if self.sectors is not None and (
            self.faces != "planar" or self.planes is None or self.planes.auto is None
        ):
            raise InputError(
                "sectors around a singularity go with automatic planes (--auto K) of a P+PQ "
                "mesh: each sector's planes are chosen for it"
            )
        if not (np.isfinite(self.min_spacing) and 0.0 <= self.min_spacing < 1.0):
            raise InputError(f"min_spacing must lie in [0, 1), got {self.min_spacing!r}")
        self.solve_options()  # checks iterations, damping and tolerance

    def solve_options(self) -> SolveOptions:
        return SolveOptions(
            iterations=self.iterations,
            damping=self.damping,
            tolerance=self.tolerance,
            exact=self.exact,
            # P+90°: equal diagonals and planar U-lines leave each vertex free to slide along
            # its U-line, and only fairness holds the V-lines smooth, so λ5 is kept through
            # the run instead of decaying (decayed, the V-lines zigzag and some quads fold
            # into bow-ties: 3 flipped faces on the elliptical roof, none kept)
            fair_decay=1.0 if self.faces == "orthogonal" else SolveOptions.fair_decay,
        )


# ------------------------------------------------------------------------------ the items


@dataclass(frozen=True, eq=False)
class Analysis:
    """What the surface alone determines (Sec. 2.2.1): curvature, quality map, asymptotic net."""

    curvature: SurfaceCurvature
    quality: QualityMap
    asymptotic: AsymptoticNet | None = None
    seconds: dict[str, float] = dc_field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class FamilyChosen:
    """The run chose the planes automatically; ``note`` says why they may be poor (or "")."""

    family: PlaneFamily
    note: str = ""
    info: dict = dc_field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Remeshed:
    """The conjugate field and the field-aligned grid (Sec. 2.2.1) with its plane constraints;
    ``surface`` is what was remeshed (the design, or the design extended past its boundary,
    which the field lives on)."""

    field: ConjugateField
    remesh: RemeshResult
    mesh: QuadMesh
    planes: tuple[PlaneConstraint, ...]
    surface: TriangleSurface | None = None


@dataclass(frozen=True, eq=False)
class Trimmed:
    """The grid cut back to the design's outline: the mesh (quads and boundary polygons), its
    plane constraints and what the optimiser needs to keep it on the boundary."""

    outline: Outline
    result: TrimResult
    planes: tuple[PlaneConstraint, ...]
    # planes of the family continued past its first and last one to the design's boundary
    continued: int = 0

    @property
    def mesh(self) -> QuadMesh:
        return self.result.mesh


@dataclass(frozen=True, kw_only=True, eq=False)
class Given:
    """What a run starts from besides the surface: the parts made before (all optional).

    With ``mesh`` the run optimises that quad mesh instead of remeshing; ``planes`` are its
    plane constraints (those of its remesh, starting from the family's planes), else one per
    U-line group with a fitted plane.  ``fixed`` vertices stay where they are and ``handles``
    are pulled to ``handle_targets`` (Figs. 19-20).
    """

    analysis: Analysis | None = None
    family: PlaneFamily | None = None
    mesh: QuadMesh | None = None
    planes: tuple[PlaneConstraint, ...] = ()
    fixed: np.ndarray = dc_field(default_factory=lambda: np.zeros(0, np.int64))
    handles: np.ndarray = dc_field(default_factory=lambda: np.zeros(0, np.int64))
    handle_targets: np.ndarray = dc_field(default_factory=lambda: np.zeros((0, 3)))
    trimmed: Trimmed | None = None  # the trimming of ``mesh``, when it was cut to the outline


@dataclass(frozen=True, eq=False)
class RationalizeResult:
    """A P+PQ run: what it used and made; ``remeshed`` is None when it optimised a given mesh."""

    surface: TriangleSurface
    analysis: Analysis
    family: PlaneFamily | None
    warnings: tuple[FamilyWarning, ...]
    remeshed: Remeshed | None
    optimized: Result
    planes: tuple[PlaneConstraint, ...]
    report: dict = dc_field(default_factory=dict)
    trimmed: Trimmed | None = None

    @property
    def curvature(self) -> SurfaceCurvature:
        return self.analysis.curvature

    @property
    def quality(self) -> QualityMap:
        return self.analysis.quality

    @property
    def field(self) -> ConjugateField | None:
        return None if self.remeshed is None else self.remeshed.field


# ----------------------------------------------------------------------------- the stages


def analyse(
    surface: TriangleSurface, options: RationalizeOptions
) -> Generator[Stage, None, Analysis]:
    """Curvature by jet fitting, the quality map and (with ``options.asymptotic``) the
    asymptotic net (Sec. 2.2.1, Fig. 7(a-c))."""
    opts = options
    seconds = {}
    yield Stage(
        "curvature",
        f"Curvature: jet fitting (degree {opts.jet_degree}) on {surface.n_faces:,} triangles",
    )
    t = time.perf_counter()
    curvature = jet_fit_curvature(surface, degree=opts.jet_degree, rings=opts.jet_rings)
    seconds["curvature"] = time.perf_counter() - t
    yield Stage("quality", f"Quality map of vertical planes ({opts.n_theta} × {opts.n_d})")
    t = time.perf_counter()
    quality = quality_map(surface, curvature, n_d=opts.n_d, n_theta=opts.n_theta)
    seconds["quality_map"] = time.perf_counter() - t
    net = None
    if opts.asymptotic:
        yield Stage("asymptotic", "Tracing the asymptotic curves")
        t = time.perf_counter()
        net = asymptotic_net(surface, curvature)
        seconds["asymptotic"] = time.perf_counter() - t
    return Analysis(curvature=curvature, quality=quality, asymptotic=net, seconds=seconds)


def family_from_picks(
    surface: TriangleSurface, picks, *, n_planes: int | None = None, edge_length: float
) -> PlaneFamily:
    """The family of vertical planes through picked (d, θ) points of the quality map (θ in
    radians, d about the surface's centroid): ``n_planes`` of them, by default as many as
    give a spacing of ``edge_length`` on the surface (Sec. 2.2.1)."""
    p = np.asarray(picks, dtype=np.float64).reshape(-1, 2)
    if p.shape[0] == 0:
        raise InputError("no planes were picked")
    centroid = surface.centroid
    n = n_planes
    if n is None:
        n = spacing_for_edge_length(surface, p, edge_length, centroid=centroid)
    n = max(int(n), len(np.unique(p, axis=0)), 2)
    d_span = surface_d_span(surface, float(p[0, 1]), centroid=centroid) if len(p) == 1 else None
    return interpolate_vertical(p, n, centroid=centroid, d_span=d_span)


def choose_family(
    surface: TriangleSurface,
    analysis: Analysis,
    spec: PlaneSpec,
    options: RationalizeOptions,
    edge_length: float,
) -> tuple[PlaneFamily, str, dict]:
    """The family ``spec`` asks for: ``(family, note, report entries)``; ``note`` is not empty
    when automatic planes had to accept a direction close to an asymptotic one."""
    if spec.auto is not None and options.faces == "orthogonal":
        # P+90° needs no conjugate directions: any direction of parallel planes will do, and the
        # one of P+PQ (the planes' conjugate angle largest, that is the planes closest to the
        # principal directions) makes the twist of the orthogonal faces smallest
        family, rep = auto_vertical_family(
            surface, analysis.curvature, analysis.quality, spec.auto, min_alpha_deg=0.0, vary=False
        )
        info = {"auto": {"theta_deg": float(np.degrees(rep.theta)), "varied": False}}
        return family, "", info
    if spec.auto is not None:
        note = ""
        try:
            family, rep = auto_vertical_family(
                surface,
                analysis.curvature,
                analysis.quality,
                spec.auto,
                min_alpha_deg=options.min_alpha_deg,
            )
        except InputError as exc:
            if not options.best_effort_auto or (
                isinstance(exc, NoFamilyError) and options.sector_fallback
            ):
                raise
            note = str(exc)
            family, rep = auto_vertical_family(
                surface, analysis.curvature, analysis.quality, spec.auto, min_alpha_deg=0.0
            )
        info = {
            "auto": {
                "theta_deg": float(np.degrees(rep.theta)),
                "worst_alpha_deg": float(np.degrees(rep.worst_alpha)),
                "worst_location": rep.worst_location.tolist(),
                "varied": bool(rep.varied),
            }
        }
        return family, note, info
    if spec.normals is not None:
        family = family_from_planes(spec.normals, spec.offsets, centroid=analysis.quality.centroid)
        return family, "", {}
    family = family_from_picks(surface, spec.picks, n_planes=spec.n_planes, edge_length=edge_length)
    return family, "", {}


def plane_constraints_of(
    mesh: QuadMesh,
    orientation: str,
    *,
    family: PlaneFamily | None = None,
    plane_index: np.ndarray | None = None,
) -> tuple[PlaneConstraint, ...]:
    """One constraint per plane of the U-lines (Eq. 8): the pieces of one plane section (a
    hole or a concave outline splits it) share their plane.

    With the remesh's ``plane_index`` and its ``family`` the planes start as the family's;
    otherwise the optimiser fits them.  Groups of fewer than three vertices are left out.
    """
    groups: dict[int, list[np.ndarray]] = {}
    for pl in mesh.families[0].polylines:
        groups.setdefault(int(pl.index), []).append(pl.vertices)
    out = []
    for j, parts in sorted(groups.items()):
        vertices = np.unique(np.concatenate(parts))
        if vertices.size < 3:
            continue
        normal = offset = None
        if plane_index is not None and family is not None and j < len(plane_index):
            k = int(plane_index[j])
            normal, offset = family.normals[k].copy(), float(family.offsets[k])
        out.append(
            PlaneConstraint(
                vertices=vertices,
                orientation=orientation,
                normal=normal,
                offset=offset,
                family="U",
                index=j,
            )
        )
    return tuple(out)


def iter_rationalize(
    surface: TriangleSurface,
    options: RationalizeOptions,
    given: Given | None = None,
) -> Generator[Any, None, RationalizeResult]:
    """Run the P+PQ pipeline from what is ``given``; yield stages, the intermediate results and
    the optimiser's progress; return the :class:`RationalizeResult`."""
    opts = options
    given = given if given is not None else Given()
    times: dict[str, float] = {}
    diag = float(surface.bbox_diagonal)
    h = opts.edge_length if opts.edge_length is not None else diag / DEFAULT_DIVISIONS
    family, mesh, planes = given.family, given.mesh, tuple(given.planes)
    if mesh is None and family is None and opts.planes is None:
        raise InputError("no planes are picked: pick planes on the quality map or choose them")

    analysis = given.analysis
    if analysis is None:
        analysis = yield from analyse(surface, opts)
        times.update(analysis.seconds)
        yield analysis

    info: dict = {}
    trimmed = given.trimmed
    trim_note = ""
    if mesh is None and family is None:
        assert opts.planes is not None
        t = time.perf_counter()
        spec = opts.planes
        reason = ""
        if opts.sectors is None or opts.sectors.only_if_needed:
            yield Stage(
                "planes",
                f"Choosing {spec.auto} vertical planes automatically"
                if spec.auto is not None
                else "Choosing the plane family",
            )
            try:
                family, note, info = choose_family(surface, analysis, spec, opts, h)
            except NoFamilyError as exc:
                if not (spec.auto is not None and opts.sector_fallback):
                    raise
                reason = str(exc)
            times["planes"] = time.perf_counter() - t
            if family is not None and spec.auto is not None:
                yield FamilyChosen(family, note, info)
        if family is None:
            from solver.pq.sector_route import iter_sectors  # it builds on this module

            try:
                return (yield from iter_sectors(surface, analysis, opts, given, reason, times))
            except InputError as exc:
                if not (reason and opts.best_effort_auto):
                    raise
                # the window's way: the best single family, and the note says why
                family, note, info = choose_family(
                    surface, analysis, spec, dataclasses.replace(opts, sector_fallback=False), h
                )
                yield FamilyChosen(family, f"{note}; no sectors either: {exc}", info)
    warnings: tuple[FamilyWarning, ...] = ()
    orthogonal = opts.faces == "orthogonal"
    if family is not None:
        # asymptotic directions matter to planar faces only (Eq. 1): none for P+90°
        warnings = tuple(
            check_family(
                surface,
                analysis.curvature,
                family,
                min_alpha_deg=0.0 if orthogonal else opts.min_alpha_deg,
            )
        )

    remeshed = None
    if mesh is None:
        assert family is not None
        t = time.perf_counter()
        outline = None
        if opts.trim:
            try:
                outline = design_outline(surface, edge_length=h)
            except OutlineError as exc:
                trim_note = str(exc)
        if outline is not None and opts.conforming and not orthogonal and not given.fixed.size:
            from solver.pq.conforming_route import (
                conforming_sides,
                iter_conforming,
            )  # builds on this

            sides = conforming_sides(surface, analysis, family, opts)
            if sides is not None:
                return (
                    yield from iter_conforming(
                        surface,
                        analysis,
                        opts,
                        given,
                        family,
                        warnings,
                        outline,
                        sides,
                        h,
                        times,
                        info,
                    )
                )
        target, target_family, target_curvature = surface, family, analysis.curvature
        before = 0
        if outline is not None:
            yield Stage("extend", "Extending the design past its boundary and over its holes")
            margin = extension_margin(family, surface, h, outline)
            target = extend_surface(surface, outline, margin=margin, spacing=EXTENSION_SPACING * h)
            target_family, before = extend_family(family, surface.vertices, margin=margin)
            # the design's own faces come first in the extension: their curvature is known
            # (the orthogonal field needs none)
            target_curvature = (
                analysis.curvature
                if orthogonal
                else jet_fit_curvature(
                    target,
                    degree=opts.jet_degree,
                    rings=opts.jet_rings,
                    known=analysis.curvature,
                )
            )
            times["extend"] = time.perf_counter() - t
        t = time.perf_counter()
        yield Stage(
            "remesh",
            f"{'Orthogonal' if orthogonal else 'Conjugate'} field and field-aligned remeshing "
            f"(edge length {h:.3g} m)",
        )
        phi = plane_parameter(target, target_family.normals, target_family.offsets)
        cfield = guide_field(target, target_curvature, phi, faces=opts.faces)
        rem = remesh(target, cfield, phi, planes=target_family, edge_length=h)
        mesh = rem.mesh
        planes = plane_constraints_of(
            mesh, opts.plane_mode, family=target_family, plane_index=rem.plane_index
        )
        remeshed = Remeshed(field=cfield, remesh=rem, mesh=mesh, planes=planes, surface=target)
        times["remesh"] = time.perf_counter() - t
        yield remeshed
        if outline is not None:
            t = time.perf_counter()
            yield Stage("trim", "Cutting the mesh back to the design's boundary")
            cut = trim_grid(mesh, outline, h, opts)
            mesh = cut.mesh
            planes = plane_constraints_of(
                mesh, opts.plane_mode, family=target_family, plane_index=rem.plane_index
            )
            trimmed = Trimmed(
                outline=outline,
                result=cut,
                planes=planes,
                continued=len(
                    {
                        pc.index
                        for pc in planes
                        if pc.family == "U" and not before <= pc.index < before + len(family)
                    }
                ),
            )
            times["trim"] = time.perf_counter() - t
            yield trimmed
    if not planes:
        planes = plane_constraints_of(mesh, opts.plane_mode)
    planes = tuple(dataclasses.replace(p, orientation=opts.plane_mode) for p in planes)
    t = time.perf_counter()
    # the floor on edge lengths is for a grid made here: a given mesh (an edit with fixed
    # vertices and handles) keeps its own path (with the floor a 1 m handle pull on the wave
    # example moved its vertex 0.3 m instead of most of the way)
    result, trimmed = yield from solve_mesh(
        surface,
        mesh,
        planes,
        trimmed,
        opts,
        given,
        min_spacing=0.0 if given.mesh is not None else None,
    )
    times["optimize"] = time.perf_counter() - t
    return rationalize_result(
        surface,
        analysis,
        opts,
        family=family,
        warnings=warnings,
        result=result,
        planes=planes,
        h=h,
        times=times,
        info=info,
        remeshed=remeshed,
        trimmed=trimmed,
        trim_note=trim_note,
    )


def rationalize_result(
    surface: TriangleSurface,
    analysis: Analysis,
    opts: RationalizeOptions,
    *,
    family: PlaneFamily | None,
    warnings: tuple[FamilyWarning, ...],
    result: Result,
    planes: tuple[PlaneConstraint, ...],
    h: float,
    times: dict[str, float],
    info: dict,
    remeshed: Remeshed | None = None,
    trimmed: Trimmed | None = None,
    trim_note: str = "",
) -> RationalizeResult:
    """A run's result with its report (Sec. 5.2, :func:`solver.pq.report.pq_report`), the
    family choice's ``info`` merged in."""
    report = pq_report(
        surface,
        result,
        remeshed=None if remeshed is None else remeshed.remesh,
        family=family,
        warnings=warnings,
        seconds=times,
        edge_length=h,
        trimmed=trimmed,
        trim_note=trim_note,
        face_kind=opts.faces,
    )
    report.update(info)
    return RationalizeResult(
        surface=surface,
        analysis=analysis,
        family=family,
        warnings=warnings,
        remeshed=remeshed,
        optimized=result,
        planes=planes,
        report=report,
        trimmed=trimmed,
    )


def trim_grid(mesh: QuadMesh, outline: Outline, h: float, opts: RationalizeOptions) -> TrimResult:
    """The grid cut back to the design's outline (merging slivers unless the options keep them)."""
    return trim_to_outline(
        mesh, outline, edge_length=h, **({} if opts.merge_slivers else {"sliver": 0.0, "thin": 0.0})
    )


def solve_mesh(
    surface: TriangleSurface,
    mesh: QuadMesh,
    planes: tuple[PlaneConstraint, ...],
    trimmed: Trimmed | None,
    opts: RationalizeOptions,
    given: Given,
    *,
    min_spacing: float | None = None,
) -> Generator[Any, None, tuple[Result, Trimmed | None]]:
    """The optimisation of Section 5 on ``mesh``: its result and the trimming it kept the
    boundary of (None when the mesh is not that trimming's)."""
    yield Stage(
        "optimize", f"Optimising {mesh.n_vertices:,} vertices, {len(planes)} planar polylines"
    )
    handles = given.handles if given.handles.size else None
    fixed = given.fixed
    weights = opts.weights
    rim: dict = {}
    if trimmed is not None and trimmed.mesh.n_vertices == mesh.n_vertices:
        fixed = np.union1d(fixed, trimmed.result.corner_vertices)
        if weights.boundary == 0:
            weights = dataclasses.replace(weights, boundary=BOUNDARY_WEIGHT)
        rim = {
            "boundary_curves": trimmed.outline.loops,
            "boundary_corners": trimmed.outline.corners,
            "boundary_vertices": trimmed.result.boundary_vertices,
            "uneven": trimmed.result.cut_vertices,
        }
    else:
        trimmed = None
    problem = Problem(
        mesh=mesh,
        weights=weights,
        planes=planes,
        reference=(surface.vertices, surface.faces),
        fixed=fixed if fixed.size else None,
        handles=handles,
        handle_targets=given.handle_targets if handles is not None else None,
        # P+90° faces are twisted: planar faces, if asked for at all, only as far as they go
        soft=("pq",) if opts.faces == "orthogonal" and weights.pq > 0 else (),
        min_spacing=opts.min_spacing if min_spacing is None else min_spacing,
        **rim,
    )
    result = yield from iter_solve(problem, options=opts.solve_options())
    if result.status == "diverged":
        raise SolverError(result.message)
    return result, trimmed


def rationalize(
    surface: TriangleSurface, options: RationalizeOptions, given: Given | None = None
) -> RationalizeResult:
    """:func:`iter_rationalize` run to its result."""
    return drain(iter_rationalize(surface, options, given))


def extension_margin(
    family: PlaneFamily, surface: TriangleSurface, h: float, outline: Outline
) -> float:
    """How far the extension reaches past the outline: :data:`EXTENSION_MARGIN` edge lengths,
    and more where the outer boundary crosses the strips between the planes obliquely.

    The grid's staircase steps by an edge length along the planes but by a whole strip across
    them: where the boundary runs at an angle β to the planes' direction in plan, a strip's
    last quad reaches ``spacing · |cos β|`` past it (measured: 8 planes at 45° on a 10 m
    dome, quads 0.35 m x 1.8 m, covered 94 % with a margin of 2.5 edge lengths). The parts
    of the boundary past the first and the last plane do not count (the family is continued
    there by a plane just past the design), nor do holes (the extension covers them whole).
    The margin takes :data:`EXTENSION_STRIPS` times the strip's reach at the 90th percentile
    of the boundary's length.
    """
    base = EXTENSION_MARGIN * h
    loop = outline.loops[outline.outer]
    a, b = loop, np.roll(loop, -1, axis=0)
    mid = 0.5 * (a + b)
    d = (b - a)[:, :2]
    length = np.linalg.norm(d, axis=1)
    phi = family.fractional_index(mid)
    keep = (phi >= 0.0) & (phi <= len(family) - 1) & (length > 0)
    if not keep.any():
        return base
    j = np.clip(np.rint(phi[keep]).astype(np.int64), 0, len(family) - 1)
    n = np.asarray(family.normals)[j, :2]
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    t = np.column_stack([-n[:, 1], n[:, 0]])
    cos_b = np.abs((d[keep] * t).sum(axis=1)) / length[keep]
    order = np.argsort(cos_b)
    w = np.cumsum(length[keep][order])
    c = float(cos_b[order][np.searchsorted(w, 0.9 * w[-1])])
    return max(base, EXTENSION_STRIPS * family_spacing(family, surface) * c)


def family_spacing(family: PlaneFamily, surface: TriangleSurface) -> float:
    """The widest spacing of the family's consecutive planes, at the design's centroid."""
    c = surface.vertices.mean(axis=0)
    s = np.asarray(family.normals) @ c - np.asarray(family.offsets)
    return float(np.abs(np.diff(s)).max()) if s.size >= 2 else 0.0
