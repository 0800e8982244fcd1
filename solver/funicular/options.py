"""The options of a P+F run (:func:`solver.funicular.pipeline.iter_pf_remesh`), one record
for the command and the window: the load, the planes, the route's choices and P+PQ+F / PP+F."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from solver.core.errors import InputError
from solver.core.problem import SolveOptions, Weights
from solver.funicular.design import FORCE_SIGNS
from solver.funicular.pp import check_v_planes
from solver.pq.pipeline import PlaneSpec

__all__ = ["FunicularOptions"]


@dataclass(frozen=True, kw_only=True)
class FunicularOptions:
    """The options of a P+F run (:func:`iter_pf_remesh`), one record for the command and the
    window.

    Attributes
    ----------
    area_load : float
        Load per unit area (positive downward) for the quad mesh, times its barycentric vertex
        areas (of the top view with ``plan_load``), differentiated in the optimiser.
    planes : PlaneSpec
        (d, θ) picks, ``auto=K`` vertical planes, or normals/offsets; for picks and auto the
        quality map is the Airy surface's (d about its centroid).  Non-vertical planes follow
        Fig. 11(d).
    plan_load : bool
        Area load over the top view (default) or over the surface.
    edge_length : float, optional
        Target edge length (default: the spacing of the planes with ``auto`` on the vertical
        and boundary-conforming routes, else the design's bounding-box diagonal / 30).
    pq : bool
        Planar faces too (P+PQ+F, Fig. 13).
    iterations : int
        Cap on the weighted optimiser iterations for M₁ per pass: a pass stops when its
        objective stops falling, and its constraint phase then drives equilibrium, δ_P and with
        ``pq`` δ_f to ``tolerance``.  More passes follow while the run has not converged and
        the passes still gain, up to ``max_iterations`` in all (default 3 × ``iterations``);
        the report gives ``iterations`` used and ``optimizer_passes``.
    tolerance : float
        What the constraints must reach: equilibrium over the mean load, δ_P, δ_f.
    exact : bool
        Run the optimiser's constraint phase (False: stop at the penalty balance).
    airy_iterations : int
        Optimiser iterations for the PQ remeshing Φ₁ of the Airy surface.
    weights : Weights, optional
        λ of Eq. (16) for M₁; by default those of the route taken (:func:`default_weights`).
    weight_overrides : mapping of term to λ, optional
        Without ``weights``: these terms replace the route's defaults (the route — free edges,
        a supported boundary, field-aligned — is only known here, after Φ is built).
    force_sign : "auto", "compression", "tension" or "free"
        Sign of the design forces (see :func:`~solver.funicular.design.design_forces`) and of
        the optimised ones ("auto": the design's sign when it has one).
    fix_supports : bool, optional
        Keep the supports of M₁ where the projection put them.  By default only for vertical
        planes without ``pq``; otherwise they move, held near the design by proximity only: a
        face whose four corners are fixed supports (at a corner of the remeshed boundary) cannot
        be made planar (measured: δ_f 1.9e-3 fixed against 3.8e-4 free on the paraboloid of the
        tests, planes at 60°), and a polyline with four fixed supports off its tilted plane
        cannot be made planar (δ_P 2.9e-3 fixed against 6e-5 free, vault, planes tilted 10°).
    equilibrium_tol : float
        Largest equilibrium residual of the design, relative to its mean load.
    max_iterations : int, optional
        Largest number of weighted iterations in all passes (default 3 × ``iterations``).
    conforming : bool, optional
        Remesh boundary-conforming, with the free edges as boundary rows (Section 3.1; needs a
        design supported at exactly four boundary corners).  By default when ``planes`` is
        ``auto`` and the design is such a shell; the supports are then fixed, the optimisation
        uses :data:`FUNICULAR_FREE_EDGE_WEIGHTS` (unless ``weights`` are given) and a second pass
        with a tenth of the fairness and proximity.  With ``pq`` and ``auto`` (and no free
        edges) the planes follow the common conjugate net of M and Φ (Fig. 13): parallel
        vertical planes when its lines are nearly parallel in plan, otherwise a grid along the
        curved net with free planes (and the same second pass).  Without ``pq``, with ``auto``,
        a design supported along a four-sided boundary whose plan axis is a good plane
        direction is remeshed boundary-conforming on its supported sides (vertical planes,
        :data:`FUNICULAR_GRID_WEIGHTS`); ``conforming=False`` keeps the field-aligned remesh.
    trim : bool
        A design supported along its whole boundary (its walls) on a vertical-plane route:
        cut the mesh to the walls (planar polylines from wall to wall, polygons along them,
        with ``pq`` triangles, every vertex on the walls a support) instead of keeping the
        grid of whole quads inside.
    pq_net : "auto", "vertical" or "curved"
        With ``pq`` and ``auto`` planes: parallel vertical planes along the more coherent
        common conjugate family, the grid along the curved common net, or (auto) vertical
        planes where the family's plan lines are nearly parallel and the curved net
        otherwise, tried again with vertical planes cut to the walls where its whole quads
        cover less than 98 % of a design on walls.
    pp : bool
        PP+F (Table 3): after P+F, optimise the mesh and its forces until the V beams are
        planar too (:func:`solver.funicular.pp.iter_pp_f`); not with ``pq``.
    v_planes : "auto", "vertical" or "free"
        The V beams' planes with ``pp`` ("auto": vertical, then free when those miss the
        targets).
    closeness_scale : float
        A factor on the route's fairness and closeness (P+PQ+F's continuation sets it when a
        run misses its targets: the run is made again with a tenth).
    """

    area_load: float
    planes: PlaneSpec
    plan_load: bool = True
    edge_length: float | None = None
    pq: bool = False
    iterations: int = 100
    tolerance: float = 1e-6
    exact: bool = True
    airy_iterations: int = 10
    weights: Weights | None = None
    weight_overrides: Mapping[str, float] | None = None
    force_sign: str = "auto"
    fix_supports: bool | None = None
    equilibrium_tol: float = 1e-3
    conforming: bool | None = None
    max_iterations: int | None = None
    trim: bool = True
    pp: bool = False
    v_planes: str = "auto"
    closeness_scale: float = 1.0
    pq_net: str = "auto"

    def __post_init__(self):
        if self.pp and self.pq:
            raise InputError(
                "PP+F and P+PQ+F cannot be asked together: both families planar and planar "
                "faces too would leave only principal nets (choose --pp or --pq)"
            )
        if not (np.isfinite(self.closeness_scale) and 0 < self.closeness_scale <= 1):
            raise InputError(f"the closeness scale must be in (0, 1], got {self.closeness_scale!r}")
        check_v_planes(self.v_planes)
        if self.pq_net not in ("auto", "vertical", "curved"):
            raise InputError(
                f"the P+PQ+F net must be auto, vertical or curved, got {self.pq_net!r}"
            )
        if self.force_sign not in FORCE_SIGNS:
            raise InputError(
                f"force sign must be one of {', '.join(FORCE_SIGNS)}, got {self.force_sign!r}"
            )
        if not (np.isfinite(self.area_load) and self.area_load != 0):
            raise InputError(
                f"the area load must be a finite non-zero number, got {self.area_load!r}"
            )
        if not isinstance(self.planes, PlaneSpec):
            raise InputError("planes must be a PlaneSpec (picks, normals/offsets or auto)")
        SolveOptions(iterations=self.iterations, tolerance=self.tolerance)  # checks them
        if self.edge_length is not None and not (
            np.isfinite(self.edge_length) and self.edge_length > 0
        ):
            raise InputError(f"the edge length must be a positive number, got {self.edge_length!r}")
