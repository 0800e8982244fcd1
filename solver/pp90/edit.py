r"""Editing PP+90° meshes with the optimiser (paper Section 4.2, Figs. 18–20, 26).

A PP+90° mesh has both families of polylines planar and discretely orthogonal faces: every quad
has diagonals of equal length, so the lines joining opposite edge midpoints cross at 90°
(Fig. 16, Eq. 10).  Shape editing moves handle vertices toward targets while the optimiser of
Section 5 keeps

    λ1 E_PP (both families, Eq. 8)  +  λ3 E_orth (Eq. 10)  +  λ5 E_fairness (Eqs. 12–13)
    + the pull of the handles,

with pink (fixed) vertices held and, optionally, one family kept in horizontal planes
(Fig. 19(b)), a ground boundary kept on z = 0 (Fig. 18(d)), a soft orthogonality
(λ3 = 0.1, Fig. 18(e)) where both boundaries are prescribed, or one family only piecewise planar
(Fig. 20(e)).  The default weights are those of Table 2 for Fig. 20(b): λ1 = 1, λ3 = 1,
λ5 = 0.03; the optimiser's fairness continuation (``SolveOptions.fair_decay``) lets the
constraints reach the paper's tolerances after the first steps have been shaped by fairness.

Entering the design space (Fig. 26).  Starting from a PP mesh that is far from orthogonal and
optimising for orthogonality is likely to fail: the constraints are too many for a local
method to find a fair solution.  The design space is entered through shapes that already satisfy
the constraints — a sampled Wunderlich surface (:func:`solver.pp90.wunderlich.wunderlich_mesh`) or a
propagation result (:func:`solver.pp90.propagation.propagate`) — and explored by editing.
:func:`edit_pp90` therefore refuses a start whose mean midline-angle deviation exceeds
``start_tolerance_deg`` (5°) unless ``allow_non_orthogonal_start=True``, and then warns.

Quality figures (:class:`PP90Report`): δ_P per family (Section 5.2: largest distance from the
best-fit plane over the bounding-box diameter, per planar polyline or piece), the deviation of
the midline angles from 90° (max and mean), the equal-diagonal residual of Eq. (10), the angle
histogram of Fig. 18(f), and the node crossing angles of the smooth network of Fig. 25
(:func:`solver.pp90.splines.smooth_network`), which are 90° by construction.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Generator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solver.core.angles import angle_histogram, equal_diagonal_residual, midline_angles
from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.metrics import polyline_planarity
from solver.core.optimize import iter_solve
from solver.core.planes import PlaneFamily
from solver.core.problem import (
    PlaneConstraint,
    Problem,
    Progress,
    Result,
    SolveOptions,
    Weights,
    plane_constraints,
)
from solver.core.stages import Stage, drain
from solver.pp90.splines import SmoothNetwork, node_angles, smooth_network

__all__ = [
    "DEFAULT_WEIGHTS",
    "SOFT_ORTHOGONALITY",
    "START_TOLERANCE_DEG",
    "TARGETS",
    "PP90Report",
    "PP90Result",
    "bottom_boundary",
    "edit_pp90",
    "iter_edit_pp90",
    "family_planes",
    "ground_vertices",
    "planes_from_families",
    "pp90_network",
    "project_pp90",
    "pp90_report",
]

#: Table 2, Fig. 20(b): λ1 (PP) = 1, λ3 (orth) = 1, λ5 (fairness) = 0.03.
DEFAULT_WEIGHTS = Weights(pp=1.0, orth=1.0, fair=0.03, handle=1.0)
#: λ3 of the soft orthogonality of Fig. 18(e) (Table 2).
SOFT_ORTHOGONALITY = 0.1
#: Largest mean midline-angle deviation [degrees] accepted in a starting mesh (Fig. 26).
START_TOLERANCE_DEG = 5.0
#: What an edit with hard orthogonality must reach: δ_P per family, the mean midline
#: deviation from 90° [degrees], the deviation of the smooth network's node angles [degrees].
TARGETS = {"delta_P_max": 1e-3, "midline_deviation_mean": 1.0, "node_angle_deviation_max": 1e-6}

_HIST_LO, _HIST_HI, _HIST_BINS = 80.0, 90.0, 20


# ---------------------------------------------------------------------------------- report
@dataclass(frozen=True)
class PP90Report:
    """Quality of a PP+90° mesh (Sections 4.2 and 5.2, Figs. 18(f) and 25).

    Attributes
    ----------
    delta_P_max : dict
        Per family ``"U"``/``"V"``: the largest δ_P over its planar polylines (or pieces, for a
        piecewise-planar family).
    midline_deviation_max, midline_deviation_mean : float
        ``90° − α`` over the faces, α the midline angle of Fig. 16 [degrees].
    equal_diagonal_relative_max, equal_diagonal_relative_mean : float
        ``| |d1| − |d2| | / mean(|d1|, |d2|)`` over the faces (scale free).
    equal_diagonal_energy : float
        E_orth of Eq. (10), ``Σ (|d1|² − |d2|²)²``, at unit mean edge length (as the optimiser
        measures it).
    histogram_counts, histogram_edges : tuple
        Midline angles in ``[80°, 90°]`` (Fig. 18(f)); ``histogram_below`` counts the faces
        under 80°.
    node_angle_deviation_max : float or None
        ``max |angle − 90°|`` at the nodes of the smooth network (None without a network).
    node_angle_min, node_angle_max : float or None
    n_nodes : int
    piecewise : dict or None
        ``{"family": ..., "pieces": K}`` when one family is only piecewise planar.
    warnings : tuple of str
    """

    delta_P_max: dict[str, float]
    midline_deviation_max: float
    midline_deviation_mean: float
    equal_diagonal_relative_max: float
    equal_diagonal_relative_mean: float
    equal_diagonal_energy: float
    histogram_counts: tuple[int, ...]
    histogram_edges: tuple[float, ...]
    histogram_below: int
    node_angle_deviation_max: float | None
    node_angle_min: float | None
    node_angle_max: float | None
    n_nodes: int
    piecewise: dict[str, Any] | None = None
    warnings: tuple[str, ...] = ()

    def meets_targets(self) -> dict[str, bool]:
        """Which of :data:`TARGETS` hold (the node angles count as met without a network only
        when there is none to check: ``None``)."""
        out = {
            "delta_P_max": max(self.delta_P_max.values(), default=0.0) < TARGETS["delta_P_max"],
            "midline_deviation_mean": self.midline_deviation_mean
            < TARGETS["midline_deviation_mean"],
        }
        if self.node_angle_deviation_max is not None:
            out["node_angle_deviation_max"] = (
                self.node_angle_deviation_max < TARGETS["node_angle_deviation_max"]
            )
        return out

    def as_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["histogram"] = {
            "edges_deg": list(self.histogram_edges),
            "counts": list(self.histogram_counts),
            "below": self.histogram_below,
        }
        for k in ("histogram_counts", "histogram_edges", "histogram_below"):
            del d[k]
        d["warnings"] = list(self.warnings)
        d["targets"] = dict(TARGETS)
        d["meets_targets"] = self.meets_targets()
        return d


def _planar_sets(mesh: QuadMesh, planes: Sequence[PlaneConstraint]) -> dict[str, list[np.ndarray]]:
    """Vertex sets whose planarity is measured, per family: the plane constraints of a family
    where there are any (pieces count separately), its polylines otherwise."""
    out: dict[str, list[np.ndarray]] = {}
    for fam in mesh.families:
        own = [pc.vertices for pc in planes if pc.family == fam.name]
        out[fam.name] = own if own else [pl.vertices for pl in fam.polylines]
    return out


def pp90_report(
    mesh: QuadMesh,
    *,
    planes: Sequence[PlaneConstraint] = (),
    network: SmoothNetwork | None = None,
    piecewise: dict[str, Any] | None = None,
    warnings: Sequence[str] = (),
) -> PP90Report:
    """Measure a PP+90° mesh (see :class:`PP90Report`).

    Parameters
    ----------
    mesh : QuadMesh
    planes : plane constraints, optional
        The planar sets of an optimised mesh (pieces of a piecewise-planar family are measured
        one by one); without them every polyline of both families is measured whole.
    network : SmoothNetwork, optional
        Its node crossing angles are reported.
    """
    v, f = mesh.vertices, mesh.faces
    sets = _planar_sets(mesh, planes)
    delta_p = {name: float(polyline_planarity(v, s).max(initial=0.0)) for name, s in sets.items()}
    alpha = midline_angles(v, f)
    dev = 90.0 - alpha
    residual, relative = equal_diagonal_residual(v, f)
    scale = mesh.mean_edge_length()
    counts, edges = angle_histogram(alpha, bins=_HIST_BINS, lo=_HIST_LO, hi=_HIST_HI)
    if network is not None and network.node_vertices.size:
        ang = node_angles(network)
        node_dev: float | None = float(np.abs(ang - 90.0).max())
        node_min: float | None = float(ang.min())
        node_max: float | None = float(ang.max())
        n_nodes = int(ang.size)
    else:
        node_dev = node_min = node_max = None
        n_nodes = 0
    return PP90Report(
        delta_P_max=delta_p,
        midline_deviation_max=float(dev.max()),
        midline_deviation_mean=float(dev.mean()),
        equal_diagonal_relative_max=float(np.abs(relative).max()),
        equal_diagonal_relative_mean=float(np.abs(relative).mean()),
        equal_diagonal_energy=float(np.sum((residual / scale**2) ** 2)),
        histogram_counts=tuple(int(c) for c in counts),
        histogram_edges=tuple(float(e) for e in edges),
        histogram_below=int((alpha < _HIST_LO).sum()),
        node_angle_deviation_max=node_dev,
        node_angle_min=node_min,
        node_angle_max=node_max,
        n_nodes=n_nodes,
        piecewise=piecewise,
        warnings=tuple(warnings),
    )


# ---------------------------------------------------------------------------------- planes
def family_planes(
    planes: Sequence[PlaneConstraint], plane_normals, plane_offsets, family: str
) -> PlaneFamily | None:
    """The planes of one family as a :class:`PlaneFamily` indexed by ``Polyline.index``.

    ``None`` when the family is piecewise planar (several planes share an index) or an index
    has no plane.
    """
    ks = [k for k, pc in enumerate(planes) if pc.family == family]
    if not ks:
        return None
    idx = np.array([planes[k].index for k in ks], np.int64)
    if np.unique(idx).size != idx.size or idx.min() < 0:
        return None
    n = int(idx.max()) + 1
    if idx.size != n:
        return None
    normals = np.zeros((n, 3))
    offsets = np.zeros(n)
    normals[idx] = np.asarray(plane_normals, np.float64)[ks]
    offsets[idx] = np.asarray(plane_offsets, np.float64)[ks]
    return PlaneFamily(normals, offsets)


def planes_from_families(
    mesh: QuadMesh, u_planes: PlaneFamily, v_planes: PlaneFamily
) -> tuple[tuple[PlaneConstraint, ...], np.ndarray, np.ndarray]:
    """Plane constraints, normals and offsets for an unedited mesh whose polylines lie in the
    given plane families (a Wunderlich sample or a propagation result), for ``polylines.json``.

    Each mesh family is matched to the plane family its polylines lie closer to, and each
    polyline to its nearest plane of that family (the one with its grid index when that fits).
    """
    v = mesh.vertices
    size = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))

    def nearest(fam, planes: PlaneFamily):
        ks, dist = [], []
        for pl in fam.polylines:
            d = np.abs(planes.signed_distances(v[pl.vertices])).max(axis=0)
            k = int(np.argmin(d))
            if (
                mesh.grid_ij is not None
                and 0 <= pl.index < len(planes)
                and d[pl.index] <= d[k] + 1e-9 * size
            ):
                k = int(pl.index)
            ks.append(k)
            dist.append(float(d[k]))
        return np.asarray(ks, np.int64), float(np.max(dist, initial=0.0))

    fu, fv = mesh.families
    straight = (nearest(fu, u_planes), nearest(fv, v_planes))
    crossed = (nearest(fu, v_planes), nearest(fv, u_planes))
    swap = max(crossed[0][1], crossed[1][1]) < max(straight[0][1], straight[1][1])
    pairs = (
        ((fu, v_planes, crossed[0][0]), (fv, u_planes, crossed[1][0]))
        if swap
        else ((fu, u_planes, straight[0][0]), (fv, v_planes, straight[1][0]))
    )
    out, normals, offsets = [], [], []
    for fam, planes, ks in pairs:
        for pl, k in zip(fam.polylines, ks, strict=True):
            out.append(
                PlaneConstraint(vertices=pl.vertices.copy(), family=fam.name, index=int(pl.index))
            )
            normals.append(planes.normals[k])
            offsets.append(float(planes.offsets[k]))
    return tuple(out), np.asarray(normals).reshape(-1, 3), np.asarray(offsets)


def pp90_network(
    mesh: QuadMesh, planes: Sequence[PlaneConstraint], plane_normals, plane_offsets
) -> SmoothNetwork:
    """The smooth network of Fig. 25 on the given planes: each polyline takes the nearest plane
    of its own family's constraints (a family without constraints gets best-fit planes)."""
    fams = []
    for fam in mesh.families:
        ks = [k for k, pc in enumerate(planes) if pc.family == fam.name]
        fams.append(
            PlaneFamily(
                np.asarray(plane_normals, np.float64)[ks], np.asarray(plane_offsets, np.float64)[ks]
            )
            if ks
            else None
        )
    return smooth_network(mesh, fams[0], fams[1])


# ---------------------------------------------------------------------------------- vertex sets
def bottom_boundary(mesh: QuadMesh) -> np.ndarray:
    """Vertices of the lowest boundary curve (the pink boundary of Fig. 20(b)).

    On a grid mesh the boundary is cut into its four grid sides (first and last row, first and
    last column); otherwise into its boundary loops.  The piece with the lowest mean height is
    returned, sorted.
    """
    v = mesh.vertices
    if mesh.grid_ij is not None:
        g = mesh.grid_ij
        b = mesh.boundary_vertex_mask
        sides = [
            np.flatnonzero(b & (g[:, c] == val))
            for c in (0, 1)
            for val in (g[:, c].min(), g[:, c].max())
        ]
    else:
        sides = [np.sort(loop) for loop in mesh.boundary_loops()]
    sides = [s for s in sides if s.size >= 2]
    if not sides:
        raise InputError("the mesh has no boundary curve to fix")
    return np.sort(min(sides, key=lambda s: float(v[s, 2].mean())))


def ground_vertices(mesh: QuadMesh, *, tolerance: float = 1e-6) -> np.ndarray:
    """Boundary vertices on the ground plane z = 0 (within ``tolerance`` times the mesh size)."""
    v = mesh.vertices
    size = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    return np.flatnonzero(mesh.boundary_vertex_mask & (np.abs(v[:, 2]) <= tolerance * size))


# ---------------------------------------------------------------------------------- editing
@dataclass(frozen=True, eq=False)
class PP90Result:
    """An edited PP+90° mesh.

    Attributes
    ----------
    mesh : QuadMesh
        The edited mesh (same combinatorics as the input).
    vertices : (n, 3) ndarray
    planes : tuple of PlaneConstraint
        The planar sets (both families; pieces for a piecewise-planar family).
    plane_normals, plane_offsets : ndarray
        Their planes after the optimisation, ``normal · x = offset``.
    u_planes, v_planes : PlaneFamily or None
        The planes of each family indexed by ``Polyline.index`` (None for a piecewise family).
    network : SmoothNetwork or None
        The smooth network with right node angles (Fig. 25); None when a family is piecewise
        planar (a spline lies in one plane).
    report : PP90Report
    start_report : PP90Report
        The same figures for the starting mesh.
    solve : Result
        The optimiser's result (energies, history, status).
    fixed, ground, handles : (k,) int64
    handle_targets : (h, 3) ndarray
    weights : Weights
    """

    mesh: QuadMesh
    vertices: np.ndarray
    planes: tuple[PlaneConstraint, ...]
    plane_normals: np.ndarray
    plane_offsets: np.ndarray
    u_planes: PlaneFamily | None
    v_planes: PlaneFamily | None
    network: SmoothNetwork | None
    report: PP90Report
    start_report: PP90Report
    solve: Result
    fixed: np.ndarray
    ground: np.ndarray
    handles: np.ndarray
    handle_targets: np.ndarray
    weights: Weights
    warnings: tuple[str, ...] = field(default=())


def _indices(values, name: str, n: int) -> np.ndarray:
    try:
        arr = np.asarray(list(values) if not isinstance(values, np.ndarray) else values).ravel()
    except TypeError:
        raise InputError(f"{name} must be a list of vertex indices") from None
    if arr.size == 0:
        return np.zeros(0, np.int64)
    if not np.issubdtype(arr.dtype, np.integer):
        if not (np.issubdtype(arr.dtype, np.floating) and np.all(np.mod(arr, 1) == 0)):
            raise InputError(f"{name} must hold integer vertex indices")
    arr = arr.astype(np.int64)
    bad = (arr < 0) | (arr >= n)
    if bad.any():
        raise InputError(
            f"{name}: vertex {int(arr[bad][0])} does not exist (the mesh has {n} vertices)"
        )
    return np.unique(arr)


def _handles(handles, n: int) -> tuple[np.ndarray, np.ndarray]:
    if handles is None:
        return np.zeros(0, np.int64), np.zeros((0, 3))
    if not isinstance(handles, Mapping):
        raise InputError("handles must map vertex indices to targets (x, y, z)")
    idx, tgt = [], []
    for k, t in handles.items():
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
            raise InputError(f"handle vertex {k!r} must be an integer index")
        if not 0 <= int(k) < n:
            raise InputError(f"handle vertex {int(k)} does not exist (the mesh has {n} vertices)")
        try:
            p = np.asarray(t, np.float64).reshape(3)
        except (TypeError, ValueError):
            raise InputError(
                f"handle {int(k)}: the target must be three numbers (x, y, z), got {t!r}"
            ) from None
        if not np.isfinite(p).all():
            raise InputError(f"handle {int(k)}: the target must be finite")
        idx.append(int(k))
        tgt.append(p)
    return np.asarray(idx, np.int64), np.asarray(tgt).reshape(-1, 3)


def _piecewise(piecewise, mesh: QuadMesh) -> tuple[str, int] | None:
    if piecewise is None:
        return None
    if isinstance(piecewise, Mapping):
        piecewise = (piecewise.get("family"), piecewise.get("pieces"))
    try:
        fam, k = piecewise
        k_int = int(k)
    except (TypeError, ValueError):
        raise InputError(
            f"piecewise must be (family, pieces), e.g. ('U', 2), got {piecewise!r}"
        ) from None
    names = [f.name for f in mesh.families]
    if fam not in names:
        raise InputError(f"piecewise: unknown family {fam!r}; this mesh has {names}")
    if k_int != k or k_int < 1:
        raise InputError(f"piecewise: pieces must be a whole number >= 1, got {k!r}")
    return str(fam), k_int


def iter_edit_pp90(
    mesh: QuadMesh,
    *,
    fixed: Sequence[int] | np.ndarray = (),
    handles: Mapping[int, Sequence[float]] | None = None,
    horizontal_family: str | None = None,
    ground_boundary: bool = False,
    soft_orthogonality: bool = False,
    piecewise: tuple[str, int] | Mapping[str, Any] | None = None,
    weights: Weights | Mapping[str, float] | None = None,
    iterations: int = 100,
    options: SolveOptions | None = None,
    allow_non_orthogonal_start: bool = False,
    start_tolerance_deg: float = START_TOLERANCE_DEG,
) -> Generator[Stage | Progress, None, PP90Result]:
    """Edit a PP+90° mesh under planarity of both families and discrete orthogonality
    (Section 4.2, Eqs. 8, 10, 12–13; Figs. 18–20), as a generator.

    Yields a :class:`~solver.core.stages.Stage` and the optimiser's
    :class:`~solver.core.problem.Progress` once per iteration (closing the generator stops the
    edit between iterations), and returns the :class:`PP90Result`; :func:`edit_pp90` runs it
    to its result.

    Parameters
    ----------
    mesh : QuadMesh
        The start: a PP+90° mesh such as a sampled Wunderlich surface or a propagation result.
        A start whose mean midline-angle deviation exceeds ``start_tolerance_deg`` is refused
        (Fig. 26) unless ``allow_non_orthogonal_start``.
    fixed : vertex indices held in place (pink in Figs. 19–20).
    handles : ``{vertex: (x, y, z)}``, vertices pulled to targets (yellow).
    horizontal_family : None, "U" or "V"
        Keep the planes of that family horizontal (floor slabs, Fig. 19(b)).
    ground_boundary : bool
        Keep the boundary vertices lying on z = 0 on the ground (they may slide along it,
        Fig. 18(d)).
    soft_orthogonality : bool
        λ3 = 0.1 instead of 1 (Fig. 18(e)): for edits with both boundaries prescribed, where
        exact orthogonality would cost fairness.
    piecewise : ("U" | "V", K), optional
        That family need only be planar in K pieces per polyline (Fig. 20(e)); the smooth
        network is then not built.
    weights : Weights or dict, optional
        A :class:`Weights` replaces :data:`DEFAULT_WEIGHTS`; a dict overrides some of them
        (an ``orth`` given here wins over ``soft_orthogonality``).
    iterations : int
        Cap on the weighted Gauss–Newton iterations (Table 2 uses 10): the edit stops when its
        objective stops falling, and the constraint phase then makes both families planar and
        the diagonals equal to the tolerance (with ``soft_orthogonality`` the diagonals stay a
        penalty only).
    options : SolveOptions, optional
        Further solver options (tolerance, fairness continuation, damping); ``iterations``
        overrides.

    Returns
    -------
    PP90Result
    """
    if not isinstance(mesh, QuadMesh):
        raise InputError("edit_pp90 needs a QuadMesh")
    n = mesh.n_vertices
    names = [f.name for f in mesh.families]
    if horizontal_family is not None and horizontal_family not in names:
        raise InputError(
            f"horizontal_family must be None or one of {names}, got {horizontal_family!r}"
        )
    fixed_v = _indices(fixed, "fixed", n)
    hv, ht = _handles(handles, n)
    both = np.intersect1d(fixed_v, hv)
    if both.size:
        raise InputError(f"vertex {int(both[0])} is both fixed and a handle")
    pw = _piecewise(piecewise, mesh)
    w = DEFAULT_WEIGHTS.as_dict()
    if soft_orthogonality:
        w["orth"] = SOFT_ORTHOGONALITY
    if isinstance(weights, Weights):
        w = weights.as_dict()
    elif weights is not None:
        if not isinstance(weights, Mapping):
            raise InputError("weights must be a Weights instance or a dict of term weights")
        w.update(weights)
    wts = Weights.from_dict(w)

    start = pp90_report(mesh)
    notes: list[str] = []
    if start.midline_deviation_mean > start_tolerance_deg:
        msg = (
            f"the starting mesh is far from orthogonal: its mean midline-angle deviation is "
            f"{start.midline_deviation_mean:.2f}° (more than {start_tolerance_deg:g}°); optimising a PP mesh "
            "for orthogonality is likely to fail (paper Fig. 26) — start from a Wunderlich surface "
            "(wunderlich_mesh) or a propagation result (propagate), which are PP+90° already"
        )
        if not allow_non_orthogonal_start:
            raise InputError(msg)
        notes.append(msg)
    start_dp = max(start.delta_P_max.values(), default=0.0)
    if start_dp > 1e-2:
        notes.append(
            f"the starting mesh is not PP: δ_P reaches {start_dp:.2g}; start from a PP+90° mesh"
        )
    ground = ground_vertices(mesh) if ground_boundary else np.zeros(0, np.int64)
    if ground_boundary and ground.size == 0:
        raise InputError("ground_boundary: no boundary vertex lies on the ground plane z = 0")
    if horizontal_family is not None:
        fam = mesh.families[names.index(horizontal_family)]
        spread = max(float(np.ptp(mesh.vertices[pl.vertices, 2])) for pl in fam.polylines)
        if spread > 0.1 * mesh.mean_edge_length():
            notes.append(
                f"family {horizontal_family} is not horizontal at the start (its polylines span up to "
                f"{spread:.3g} in height); keeping it horizontal will move the mesh a lot"
            )
    if hv.size and fixed_v.size == 0 and ground.size == 0:
        notes.append(
            "nothing anchors the mesh (no fixed or ground vertices): the handles may just move it rigidly"
        )

    planes: tuple[PlaneConstraint, ...] = ()
    for name in names:
        orient = "horizontal" if name == horizontal_family else "free"
        pieces = pw[1] if pw is not None and pw[0] == name else 1
        planes += plane_constraints(mesh, name, orientation=orient, pieces=pieces)
    problem = Problem(
        mesh=mesh,
        weights=wts,
        planes=planes,
        fixed=fixed_v,
        ground=ground,
        handles=hv if hv.size else None,
        handle_targets=ht if hv.size else None,
        soft=("orth",) if soft_orthogonality and wts.orth < DEFAULT_WEIGHTS.orth else (),
    )
    opts = (
        dataclasses.replace(options, iterations=iterations)
        if options is not None
        else SolveOptions(iterations=iterations)
    )
    yield Stage(
        "edit", f"PP+90° edit: {n} vertices, {len(planes)} planar polylines, {hv.size} handles"
    )
    res = yield from iter_solve(problem, options=opts)
    if res.status == "diverged":
        notes.append(f"the optimiser stopped early: {res.message}")
    elif res.status == "stalled":
        notes.append(f"the edit {res.message}")
    out_mesh = res.mesh
    u_pl = family_planes(res.planes, res.plane_normals, res.plane_offsets, names[0])
    v_pl = family_planes(res.planes, res.plane_normals, res.plane_offsets, names[1])
    network = None
    if pw is None:
        network = smooth_network(out_mesh, u_pl, v_pl)
    piece_info = None if pw is None else {"family": pw[0], "pieces": pw[1]}
    report = pp90_report(
        out_mesh, planes=res.planes, network=network, piecewise=piece_info, warnings=notes
    )
    return PP90Result(
        mesh=out_mesh,
        vertices=res.vertices,
        planes=res.planes,
        plane_normals=res.plane_normals,
        plane_offsets=res.plane_offsets,
        u_planes=u_pl,
        v_planes=v_pl,
        network=network,
        report=report,
        start_report=start,
        solve=res,
        fixed=fixed_v,
        ground=ground,
        handles=hv,
        handle_targets=ht,
        weights=wts,
        warnings=tuple(notes),
    )


def project_pp90(
    mesh: QuadMesh,
    planes: Sequence[PlaneConstraint],
    normals: np.ndarray,
    offsets: np.ndarray,
    *,
    fixed=None,
    tolerance: float = 1e-6,
    keep_directions=None,
) -> Result:
    """The optimiser's constraint phase alone on an unedited PP+90° mesh (a propagation, a
    sampled Wunderlich surface).

    The polylines of the families in ``keep_directions`` (default: all) keep the directions
    of their given planes (``normals``; the offsets may shift), the others' planes may turn,
    and the diagonals are made equal to ``tolerance``, ``fixed`` vertices held.  A mesh that
    meets the constraints already comes back unchanged (``phase_iterations == 0``) with their
    measures (:meth:`~solver.core.problem.Result.summary`).
    """
    keep = None if keep_directions is None else set(keep_directions)
    pcs = tuple(
        dataclasses.replace(
            pc,
            orientation="fixed" if keep is None or pc.family in keep else "free",
            normal=np.asarray(n, float),
            offset=float(o),
        )
        for pc, n, o in zip(planes, normals, offsets, strict=True)
    )
    problem = Problem(
        mesh=mesh,
        weights=Weights(pp=1.0, orth=1.0, fair=DEFAULT_WEIGHTS.fair),
        planes=pcs,
        fixed=fixed,
    )
    res = drain(iter_solve(problem, options=SolveOptions(iterations=0, tolerance=tolerance)))
    if res.phase_iterations == 0:  # nothing moved: the exact input, not its scaling round trip
        res = dataclasses.replace(res, mesh=mesh, vertices=mesh.vertices.copy())
    return res


def edit_pp90(mesh: QuadMesh, **kwargs) -> PP90Result:
    """:func:`iter_edit_pp90` run to its result (the same keyword arguments)."""
    return drain(iter_edit_pp90(mesh, **kwargs))
