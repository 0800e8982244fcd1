"""Choosing the plane family of a P+PQ mesh (paper Sections 2.1.1, 2.1.2 and 2.2.1).

* :func:`interpolate_vertical` — the designer picks a few points on the quality map (Fig. 7(a));
  they are interpolated, in order, into a smooth family of N vertical planes, with θ's
  periodicity handled (the plane (d, θ + π) is the plane (−d, θ));
* :func:`spacing_for_edge_length` — how many planes give a target spacing on the surface;
* :func:`check_family` — warnings, with location, where consecutive planes meet in a line that
  crosses the surface (the envelope condition of Section 2.1.1) and where a plane comes close
  to an asymptotic direction (a small angle α between conjugate directions, Section 2.1.2);
* :func:`auto_vertical_family` — choose K vertical planes by itself (the paper leaves this as
  future work): the direction θ* whose parallel planes keep the smallest α over the whole
  surface largest, then, where it helps, a θ that varies smoothly across the family without
  letting its envelope touch the surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.spatial import ConvexHull, QhullError

from solver.core.errors import InputError
from solver.core.planes import PlaneFamily, surface_d_span, vertical_normal
from solver.pq.quality import QualityMap, alpha_for_planes, face_alpha

__all__ = [
    "AutoFamilyReport",
    "FamilyWarning",
    "NoFamilyError",
    "auto_vertical_family",
    "check_family",
    "interpolate_vertical",
    "spacing_for_edge_length",
]

_PARALLEL_TOL = 1e-9


def _canonical_picks(picks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Representatives (d', θ') of the picks with θ' within π/2 of their mean direction.

    (d, θ) and (−d, θ + π) are the same plane; the mean is the circular mean of 2θ, so picks
    at 175° and 5° become 175° and 185° (or −5° and 5°), never a sweep through 90°.
    """
    d = picks[:, 0]
    theta = picks[:, 1]
    z = np.exp(2j * theta).sum()
    ref = 0.5 * np.angle(z) if abs(z) > 1e-9 * theta.size else float(theta[0])
    k = np.round((theta - ref) / np.pi)
    theta_c = theta - k * np.pi
    d_c = np.where(np.mod(k, 2.0) == 1.0, -d, d)
    return d_c, theta_c


def _allocate(lengths: np.ndarray, intervals: int) -> np.ndarray:
    """Split ``intervals`` among segments in proportion to their lengths, at least one each."""
    p = lengths.size
    total = float(lengths.sum())
    share = lengths / total * intervals if total > 0 else np.full(p, intervals / p)
    counts = np.maximum(np.floor(share).astype(np.int64), 1)
    while counts.sum() > intervals:  # at most p corrections
        i = int(np.argmax(np.where(counts > 1, counts - share, -np.inf)))
        counts[i] -= 1
    while counts.sum() < intervals:
        i = int(np.argmax(share - counts))
        counts[i] += 1
    return counts


def interpolate_vertical(
    picks,
    n_planes: int,
    *,
    centroid,
    d_span: tuple[float, float] | None = None,
    radius: float | None = None,
) -> PlaneFamily:
    """A smooth family of N vertical planes through picked (d, θ) points (Section 2.2.1).

    Parameters
    ----------
    picks : (p, 2) array_like
        Picked ``(d, θ)`` points of the quality map, θ in radians, any order and any
        representative modulo π.  They are brought to a common half-turn (see below), sorted
        along the family by d and interpolated with a centripetal, monotone (PCHIP) spline of
        d and θ; the family runs from the first to the last pick and contains every pick.
    n_planes : int
        N, at least the number of distinct picks.
    centroid : (3,) array_like, keyword-only
        The origin of d (the quality map's :attr:`~solver.pq.quality.QualityMap.centroid`).
    d_span : (float, float), keyword-only, optional
        The range of d the surface covers in the pick's direction (:func:`surface_d_span`).
        Required for a single pick: N parallel planes with spacing ``(max − min) / N``
        spread over it, one of them through the pick.
    radius : float, keyword-only, optional
        Length that converts an angle change to a distance in the spline's parameter (an
        angle change Δθ moves the far end of a plane by about radius · Δθ); default half the
        width of ``d_span``, else half the spread of the picks' d, else 1.

    Returns
    -------
    PlaneFamily
        Vertical, ordered by increasing d along consistently oriented normals.

    Notes
    -----
    The plane (d, θ) equals (−d, θ + π).  Each pick is replaced by the representative whose θ
    lies within π/2 of the circular mean direction of the picks (mean of 2θ), flipping d's sign
    when θ moves by π.  Picks at 175° and 5° thus give a family near 180°/0°, never one sweeping
    through 90°.
    """
    pk = np.asarray(picks, dtype=np.float64).reshape(-1, 2)
    if pk.shape[0] == 0:
        raise InputError("no planes were picked: at least one (d, theta) point is needed")
    if not np.isfinite(pk).all():
        raise InputError(
            f"pick {int(np.flatnonzero(~np.isfinite(pk).all(axis=1))[0])} is not finite"
        )
    n_planes = int(n_planes)
    if n_planes < 1:
        raise InputError(f"the number of planes must be at least 1, got {n_planes}")
    if pk.shape[0] == 1:
        if d_span is None:
            raise InputError(
                "a single picked plane needs the surface's extent in its direction (d_span) "
                "to spread parallel planes over the surface"
            )
        lo, hi = float(d_span[0]), float(d_span[1])
        if not hi > lo:
            raise InputError(f"d_span must be increasing, got {d_span}")
        spacing = (hi - lo) / n_planes
        d_pick, theta = float(pk[0, 0]), float(pk[0, 1])
        k0 = int(np.clip(np.round((d_pick - lo) / spacing - 0.5), 0, n_planes - 1))
        d = d_pick + spacing * (np.arange(n_planes) - k0)
        return PlaneFamily.from_d_theta(d, np.full(n_planes, theta), centroid=centroid)

    d_c, theta_c = _canonical_picks(pk)
    order = np.lexsort((theta_c, d_c))
    d_c, theta_c = d_c[order], theta_c[order]
    if radius is None:
        if d_span is not None and float(d_span[1]) > float(d_span[0]):
            radius = 0.5 * (float(d_span[1]) - float(d_span[0]))
        elif np.ptp(d_c) > 0:
            radius = 0.5 * float(np.ptp(d_c))
        else:
            radius = 1.0
    chord = np.hypot(np.diff(d_c), float(radius) * np.diff(theta_c))
    distinct = np.concatenate([[True], chord > 1e-12 * max(float(radius), 1e-300)])
    d_c, theta_c = d_c[distinct], theta_c[distinct]
    chord = chord[distinct[1:]]
    p = d_c.size
    if p == 1:  # every pick is the same plane
        return interpolate_vertical(pk[:1], n_planes, centroid=centroid, d_span=d_span)
    if n_planes < p:
        raise InputError(f"{p} distinct planes were picked but only {n_planes} planes asked for")
    knots = np.concatenate([[0.0], np.cumsum(np.sqrt(chord))])  # centripetal parameter
    spline_d = PchipInterpolator(knots, d_c)
    spline_theta = PchipInterpolator(knots, theta_c)
    counts = _allocate(chord, n_planes - 1)
    params = np.concatenate(
        [
            knots[i] + (knots[i + 1] - knots[i]) * np.arange(counts[i]) / counts[i]
            for i in range(p - 1)
        ]
        + [knots[-1:]]
    )
    return PlaneFamily.from_d_theta(spline_d(params), spline_theta(params), centroid=centroid)


def spacing_for_edge_length(surface, family_or_picks, edge_length: float, *, centroid=None) -> int:
    """How many planes give a spacing of about ``edge_length`` on the surface.

    Parameters
    ----------
    surface : TriangleSurface
    family_or_picks : PlaneFamily or (p, 2) array_like of (d, θ) picks
        For a family, the width it spans on the surface is the sum of the gaps between
        consecutive planes, each the median over the vertices between them of the distance
        between the two planes (exact for parallel planes).  One pick: the surface's extent
        in its direction, as :func:`interpolate_vertical` spreads it.  Several picks: the
        family they interpolate.
    edge_length : float
        Target distance between neighbouring planes.
    centroid : (3,) array_like, keyword-only, optional
        Origin of the picks' d (default the surface centroid).

    Returns
    -------
    int
        The number of planes N (at least 2, or 1 for a single pick on a tiny surface, and at
        least the number of picks).
    """
    h = float(edge_length)
    if not (np.isfinite(h) and h > 0):
        raise InputError(f"the target edge length must be positive, got {edge_length}")
    c = np.asarray(surface.centroid if centroid is None else centroid, dtype=np.float64)
    if isinstance(family_or_picks, PlaneFamily):
        family = family_or_picks
        minimum = 2
    else:
        pk = np.asarray(family_or_picks, dtype=np.float64).reshape(-1, 2)
        if pk.shape[0] == 1:
            lo, hi = surface_d_span(surface, float(pk[0, 1]), centroid=c)
            return max(1, int(np.round((hi - lo) / h)))
        family = interpolate_vertical(pk, max(200, pk.shape[0]), centroid=c)
        minimum = pk.shape[0]
    if len(family) == 1:
        return 1
    s = family.signed_distances(surface.vertices)  # (n, N)
    gap_all = np.abs(s[:, :-1] - s[:, 1:])
    between = s[:, :-1] * s[:, 1:] <= 0
    masked = np.where(between, gap_all, np.nan)
    has = between.any(axis=0)
    gaps = np.where(
        has, np.nanmedian(np.where(has[None], masked, 0.0), axis=0), np.median(gap_all, axis=0)
    )
    width = float(gaps.sum())
    return max(minimum, int(np.round(width / h)) + 1)


# ---------------------------------------------------------------------------- checks
@dataclass(frozen=True, eq=False)
class FamilyWarning:
    """A problem with a plane family, with where it is.

    Attributes
    ----------
    kind : str
        ``"envelope"``: planes ``plane`` and ``plane + 1`` meet in a line that crosses the
        surface (Section 2.1.1); ``"asymptotic"``: plane ``plane`` meets the surface where its
        intersection direction makes an angle below the threshold with its conjugate (close to
        an asymptotic direction, Section 2.1.2); ``"miss"``: plane ``plane`` does not meet the
        surface.
    message : str
    location : (3,) ndarray
        The crossing point on the surface, the face barycentre of the smallest angle, or (for
        a miss) the surface centroid projected onto the plane.
    plane : int
    """

    kind: str
    message: str
    location: np.ndarray
    plane: int


def _line_hits(surface, points, directions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First face crossed by each infinite line (p_k + t u_k): (hit, face, location).

    Möller–Trumbore without a range on t, vectorised over (line, face) in chunks.  For a
    vertical line this is the top-view point-in-triangle test.
    """
    v = np.asarray(surface.vertices, dtype=np.float64)
    f = np.asarray(surface.faces)
    v0 = v[f[:, 0]]
    e1 = v[f[:, 1]] - v0
    e2 = v[f[:, 2]] - v0
    k = points.shape[0]
    m = f.shape[0]
    hit = np.zeros(k, dtype=bool)
    face = np.full(k, -1, dtype=np.int64)
    location = np.full((k, 3), np.nan)
    chunk = max(1, 2_000_000 // max(m, 1))
    for start in range(0, k, chunk):
        sl = slice(start, min(start + chunk, k))
        u = directions[sl][:, None, :]
        pvec = np.cross(u, e2[None])
        det = (e1[None] * pvec).sum(-1)
        scale = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
        ok = np.abs(det) > 1e-12 * scale[None]
        inv = 1.0 / np.where(ok, det, 1.0)
        tvec = points[sl][:, None, :] - v0[None]
        beta = (tvec * pvec).sum(-1) * inv
        qvec = np.cross(tvec, e1[None])
        gamma = (u * qvec).sum(-1) * inv
        inside = ok & (beta >= 0) & (gamma >= 0) & (beta + gamma <= 1)
        any_hit = inside.any(axis=1)
        first = np.argmax(inside, axis=1)
        rows = np.arange(first.size)
        t = (e2[first] * qvec[rows, first]).sum(-1) * inv[rows, first]
        hit[sl] = any_hit
        face[sl] = np.where(any_hit, first, -1)
        loc = points[sl] + t[:, None] * directions[sl]
        location[sl] = np.where(any_hit[:, None], loc, np.nan)
    return hit, face, location


def _consecutive_lines(family: PlaneFamily) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lines U_k ∩ U_{k+1}: (point closest to the origin, direction, defined mask)."""
    n1, n2 = family.normals[:-1], family.normals[1:]
    o1, o2 = family.offsets[:-1], family.offsets[1:]
    u = np.cross(n1, n2)
    uu = (u * u).sum(axis=1)
    defined = np.sqrt(uu) > _PARALLEL_TOL
    c = (n1 * n2).sum(axis=1)
    den = np.where(defined, 1.0 - c * c, 1.0)
    point = ((o1 - o2 * c) / den)[:, None] * n1 + ((o2 - o1 * c) / den)[:, None] * n2
    direction = u / np.where(defined, np.sqrt(uu), 1.0)[:, None]
    return point, direction, defined


def check_family(
    surface, curvature, family: PlaneFamily, *, min_alpha_deg: float = 10.0
) -> list[FamilyWarning]:
    """Warnings for a plane family: envelope on the surface, near-asymptotic planes, misses.

    Parameters
    ----------
    surface : TriangleSurface
    curvature : SurfaceCurvature
    family : PlaneFamily
    min_alpha_deg : float, keyword-only
        A plane whose smallest conjugate angle α on the faces it meets is below this (degrees)
        gets an ``"asymptotic"`` warning.

    Returns
    -------
    list of FamilyWarning
        Envelope warnings first (in plane order), then asymptotic ones, then misses.
    """
    warnings: list[FamilyWarning] = []
    if len(family) >= 2:
        point, direction, defined = _consecutive_lines(family)
        idx = np.flatnonzero(defined)
        if idx.size:
            hit, face, location = _line_hits(surface, point[idx], direction[idx])
            for j in np.flatnonzero(hit):  # one message per offending pair
                k = int(idx[j])
                loc = location[j]
                warnings.append(
                    FamilyWarning(
                        kind="envelope",
                        message=(
                            f"planes {k} and {k + 1} meet in a line that crosses the surface at "
                            f"({loc[0]:.4g}, {loc[1]:.4g}, {loc[2]:.4g}) (face {int(face[j])}): the "
                            "envelope of the family touches the surface (Section 2.1.1)"
                        ),
                        location=loc.copy(),
                        plane=k,
                    )
                )
    alpha, face = alpha_for_planes(surface, curvature, family.normals, family.offsets)
    limit = np.radians(float(min_alpha_deg))
    centres = np.asarray(surface.barycenters)
    for k in np.flatnonzero(np.isfinite(alpha) & (alpha < limit)).tolist():
        loc = centres[face[k]]
        warnings.append(
            FamilyWarning(
                kind="asymptotic",
                message=(
                    f"plane {int(k)} comes within {np.degrees(alpha[k]):.2f}° of an asymptotic "
                    f"direction at ({loc[0]:.4g}, {loc[1]:.4g}, {loc[2]:.4g}) (face {int(face[k])}): "
                    f"the angle between conjugate directions is below {float(min_alpha_deg):g}°"
                ),
                location=loc.copy(),
                plane=int(k),
            )
        )
    c = np.asarray(surface.centroid, dtype=np.float64)
    for k in np.flatnonzero(face < 0).tolist():
        n, o = family.normals[k], family.offsets[k]
        loc = c - (n @ c - o) * n
        warnings.append(
            FamilyWarning(
                kind="miss",
                message=f"plane {int(k)} does not meet the surface",
                location=loc,
                plane=int(k),
            )
        )
    return warnings


# ---------------------------------------------------------------------------- automatic choice
class NoFamilyError(InputError):
    """No family of parallel (or slowly turning) vertical planes avoids the asymptotic
    directions: the surface needs sectors around a singularity (:mod:`solver.pq.sectors`)."""


@dataclass(frozen=True, eq=False)
class AutoFamilyReport:
    """What :func:`auto_vertical_family` chose and how good it is.

    Attributes
    ----------
    theta : float
        The best direction θ* of parallel planes, radians in [0, π).
    worst_alpha : float
        Smallest conjugate angle α over all faces for the chosen family's plane field (each
        face cut by the family's interpolated plane through it), radians.
    worst_location : (3,) ndarray
        The barycentre of the face where it occurs.
    worst_face : int
    varied : bool
        True when θ varies along the family (it improved the worst angle).
    parallel_worst_alpha : float
        ``worst_alpha`` of the parallel family at θ*, radians.
    """

    theta: float
    worst_alpha: float
    worst_location: np.ndarray
    worst_face: int
    varied: bool
    parallel_worst_alpha: float


def _field_worst(surface, curvature, family: PlaneFamily) -> tuple[float, int]:
    """Smallest α over all faces when each face is cut by the family's plane through it."""
    centres = np.asarray(surface.barycenters)
    normals = family.normal_at(family.fractional_index(centres))
    alpha = face_alpha(curvature, normals, pairwise=True)
    face = int(np.argmin(alpha))
    return float(alpha[face]), face


def _best_parallel_theta(surface, curvature, qmap: QualityMap) -> tuple[float, float]:
    """θ* maximising the smallest α over all faces for parallel planes; refined locally."""
    worst = qmap.worst_over_d()
    score = np.where(np.isnan(worst), -np.inf, worst)
    if not np.isfinite(score).any():
        raise InputError("the quality map has no plane that meets the surface")
    i = int(np.argmax(score))
    step = np.pi / qmap.theta.size
    # parallel planes over the whole surface meet every face, so the exact score of θ is the
    # minimum of α over all faces: refine θ* on a fine grid around the map's best row
    fine = qmap.theta[i] + np.linspace(-step, step, 21)
    exact = face_alpha(curvature, vertical_normal(fine)).min(axis=1)
    j = int(np.argmax(exact))
    return float(np.mod(fine[j], np.pi)), float(exact[j])


def _vary_theta(surface, qmap: QualityMap, theta_star: float, k: int, centroid: np.ndarray):
    """Control-point search for a smoothly varying θ(d) that raises the map's worst value."""
    lo, hi = surface_d_span(surface, theta_star, centroid=centroid)
    n_ctrl = int(min(5, max(2, k)))
    fraction = np.linspace(0.0, 1.0, n_ctrl)
    xy = np.asarray(surface.vertices)[:, :2] - centroid[:2]
    try:
        hull = ConvexHull(xy)
        equations = hull.equations
        extreme = xy[hull.vertices]  # a linear function is extreme on the hull's corners
    except QhullError:
        equations = None
        extreme = xy
    n_dense = max(2 * k, 32)
    radius = 0.5 * (hi - lo)

    def controls(delta) -> np.ndarray:
        # control planes at fixed fractions of the surface's extent in their own direction,
        # the end ones half a spacing inside it (as the parallel family), so that the end
        # planes still meet the surface when their θ changes
        theta = theta_star + delta
        s = extreme @ vertical_normal(theta)[:, :2].T  # (corners, n_ctrl)
        lo_c, hi_c = s.min(axis=0), s.max(axis=0)
        inset = 0.5 * (hi_c - lo_c) / k
        d = lo_c + inset + fraction * (hi_c - lo_c - 2.0 * inset)
        return np.column_stack([d, theta])

    def family_of(delta):
        return interpolate_vertical(controls(delta), n_dense, centroid=centroid, radius=radius)

    centres = np.asarray(surface.barycenters)
    samples = centres[:: max(1, centres.shape[0] // 2000)]

    def objective(delta) -> tuple[float, float]:
        # every sample point is cut by the family's interpolated plane through it (the end
        # planes extended parallel beyond the ends); that plane's value on the quality map
        fam = family_of(delta)
        normals = fam.normal_at(fam.fractional_index(samples))
        theta = np.arctan2(-normals[:, 0], normals[:, 1])
        d = ((samples - centroid) * normals).sum(axis=1)
        v = np.atleast_1d(qmap.value_at(d, theta))
        v = np.sort(v[np.isfinite(v)])
        if v.size == 0:
            return -np.inf, -np.inf
        if equations is not None:
            point, _, defined = _consecutive_lines(fam)
            p = point[defined, :2]
            inside = (p @ equations[:, :2].T + equations[:, 2] <= 0).all(axis=1)
            if inside.any():  # conservative envelope test on the top-view hull
                return -np.inf, -np.inf
        # the worst value, then the mean of the worst tenth: a max-min search stalls where two
        # regions tie for the minimum, the second key lets one of them improve first
        return float(v[0]), float(v[: max(1, v.size // 10)].mean())

    def better(a: tuple[float, float], b: tuple[float, float]) -> bool:
        return a[0] > b[0] + 1e-9 or (a[0] >= b[0] - 1e-9 and a[1] > b[1] + 1e-9)

    base = objective(np.zeros(n_ctrl))
    # a trend and a bend of θ across the family first (a coarse-to-fine grid over two
    # parameters), then every control value on its own
    t = np.linspace(-1.0, 1.0, n_ctrl)
    delta, best = np.zeros(n_ctrl), base
    centre, half = np.zeros(2), np.radians(24.0)
    for _ in range(3):
        grid = centre[None, :] + half * np.stack(
            np.meshgrid(np.linspace(-1, 1, 7), np.linspace(-1, 1, 7)), axis=-1
        ).reshape(-1, 2)
        for trend, bend in grid:  # 49 cheap evaluations per level
            trial = trend * t + bend * (t * t - t @ t / n_ctrl)
            value = objective(trial)
            if better(value, best):
                best, delta, centre = value, trial, np.array([trend, bend])
        half /= 3.0
    for size in np.radians([4.0, 2.0, 1.0, 0.5]):  # coordinate search, coarse to fine
        improved = True
        while improved:
            improved = False
            for j in range(n_ctrl):
                for sgn in (1.0, -1.0):
                    trial = delta.copy()
                    trial[j] += sgn * size
                    value = objective(trial)
                    if better(value, best):
                        best, delta, improved = value, trial, True
    return controls(delta), best[0], base[0]


def auto_vertical_family(
    surface,
    curvature,
    quality_map: QualityMap,
    k: int,
    *,
    min_alpha_deg: float = 10.0,
    vary: bool = True,
    improvement_deg: float = 1.0,
) -> tuple[PlaneFamily, AutoFamilyReport]:
    """Choose K vertical planes automatically (beyond the paper, which leaves it open).

    1. θ*: the direction whose parallel planes keep the smallest α over the whole surface
       largest (the map's best row of min-over-d, refined exactly: parallel planes covering
       the surface meet every face, so the score is the minimum of α over all faces).
       Parallel planes never violate the envelope condition.
    2. If ``vary``: θ is allowed to change smoothly along the family (a monotone spline through
       a few control values, coordinate search on the quality map), rejecting any family whose
       consecutive planes meet inside the top-view hull of the surface; kept only when it
       improves the worst angle by ``improvement_deg`` and passes :func:`check_family`'s
       envelope test.

    Parameters
    ----------
    surface : TriangleSurface
    curvature : SurfaceCurvature
    quality_map : QualityMap
        The map of :func:`solver.pq.quality.quality_map` for this surface.
    k : int
        Number of planes K.
    min_alpha_deg : float, keyword-only
        Below this worst angle no family is acceptable.
    vary : bool, keyword-only
        Try a varying θ after the parallel family.
    improvement_deg : float, keyword-only
        Least improvement of the worst angle for the varying family to be preferred.

    Returns
    -------
    family : PlaneFamily
        K vertical planes spanning the surface, ordered.
    report : AutoFamilyReport

    Raises
    ------
    InputError
        When no family keeps α above ``min_alpha_deg``: the message names the best direction,
        the angle it reaches and where it meets an asymptotic direction.
    """
    k = int(k)
    if k < 1:
        raise InputError(f"--auto needs at least one plane, got {k}")
    centroid = np.asarray(quality_map.centroid, dtype=np.float64)
    theta_star, _ = _best_parallel_theta(surface, curvature, quality_map)
    span = surface_d_span(surface, theta_star, centroid=centroid)
    first = span[0] + 0.5 * (span[1] - span[0]) / k  # planes at the middles of k strips
    parallel = interpolate_vertical([[first, theta_star]], k, centroid=centroid, d_span=span)
    parallel_worst, parallel_face = _field_worst(surface, curvature, parallel)
    family, worst, face, varied = parallel, parallel_worst, parallel_face, False

    if vary and k >= 2:
        picks, best, base = _vary_theta(surface, quality_map, theta_star, k, centroid)
        if best > base + np.radians(improvement_deg):
            radius = 0.5 * (span[1] - span[0])
            trial = interpolate_vertical(picks, k, centroid=centroid, radius=radius)
            dense = interpolate_vertical(picks, max(4 * k, 48), centroid=centroid, radius=radius)
            # judged as the remeshing will use it: each face cut by the interpolated plane of
            # the K planes through it; the envelope checked on the K planes and a denser run
            trial_worst, trial_face = _field_worst(surface, curvature, trial)
            envelope = [
                w
                for fam in (trial, dense)
                for w in check_family(surface, curvature, fam, min_alpha_deg=0.0)
                if w.kind in ("envelope", "miss")
            ]
            if not envelope and trial_worst > parallel_worst + np.radians(improvement_deg):
                family, worst, face, varied = trial, trial_worst, trial_face, True

    location = np.asarray(surface.barycenters)[face].copy()
    if not worst >= np.radians(min_alpha_deg):
        gauss = float(np.asarray(curvature.gaussian)[face])
        raise NoFamilyError(
            f"no family of vertical planes keeps the angle between conjugate directions above "
            f"{float(min_alpha_deg):g}°: the best direction, theta = {np.degrees(theta_star):.1f}°, "
            f"comes within {np.degrees(worst):.2f}° of an asymptotic direction at "
            f"({location[0]:.4g}, {location[1]:.4g}, {location[2]:.4g}) (face {face}, K = {gauss:.3g}); "
            "every direction of vertical planes is close to an asymptotic direction somewhere on "
            "the surface, so choose planes by hand from the quality map or split the surface "
            "(Section 2.2.2)"
        )
    report = AutoFamilyReport(
        theta=theta_star,
        worst_alpha=worst,
        worst_location=location,
        worst_face=face,
        varied=varied,
        parallel_worst_alpha=parallel_worst,
    )
    return family, report
