"""The net of asymptotic curves over the negatively curved part of a surface (Fig. 7(b)).

At a hyperbolic point (K < 0) the two asymptotic directions are self-conjugate (Section
2.1.2), so a family of planes must stay away from them; the rationalisation workflow of
Section 2.2.1 shows the designer the *net of asymptotic curves* as a guide.  This module traces
that net on a triangle mesh:

* the field: :meth:`SurfaceCurvature.asymptotic_directions` gives two unit directions per
  hyperbolic face, labelled consistently (``cos φ d1 ± sin φ d2`` in the right-handed principal
  frame, i.e. by the sign of the geodesic torsion); at a point it is interpolated from the
  nearest face barycentres (inverse squared distance weights), each neighbour's line oriented
  along the current direction of travel, since a line field has no sign;
* the integrator: midpoint (RK2) steps, each new point projected back to the surface with an
  AABB closest-point query;
* the stopping rules: the point reaches a face with K ≥ 0, the boundary (the projection
  clamps the step or leaves the surface), a sharp turn (a singularity of the line field), or it
  comes closer than half the spacing to an existing curve of the same family;
* the seeding: Jobard and Lefer's evenly spaced streamlines ("Creating evenly-spaced
  streamlines of arbitrary density", 1997): new seeds are placed one spacing to either side of
  the curves already accepted, traced in batches (one vectorised step for all curves of a
  round), then accepted greedily.  When that front dies out, the hyperbolic face farthest
  from all curves seeds the next one, so disconnected negatively curved regions are covered.
"""

from __future__ import annotations

from dataclasses import dataclass

import igl
import numpy as np
from scipy.spatial import cKDTree

from solver.core.errors import InputError

__all__ = ["AsymptoticNet", "asymptotic_net"]

# a curve turning more than this between two steps has run into a singularity of the field
_MAX_TURN_COS = np.cos(np.radians(45.0))
_NEIGHBOURS = 6
# a step whose projection slides along the surface by more than this fraction of the step has
# crossed the boundary
_BOUNDARY_SLACK = 0.01


@dataclass(frozen=True, eq=False)
class AsymptoticNet:
    """Two families of asymptotic curves as polylines on the surface (Fig. 7(b)).

    Attributes
    ----------
    first, second : tuple of (k, 3) ndarray
        Polylines of the families ``cos φ d1 + sin φ d2`` and ``cos φ d1 − sin φ d2`` of
        :meth:`SurfaceCurvature.asymptotic_directions`; points lie on the surface.
    spacing : float
        The separation the seeding aimed for.
    """

    first: tuple[np.ndarray, ...]
    second: tuple[np.ndarray, ...]
    spacing: float

    @property
    def families(self) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
        return self.first, self.second

    @property
    def is_empty(self) -> bool:
        """True when the surface has no negatively curved region to trace."""
        return not self.first and not self.second

    def __len__(self) -> int:
        return len(self.first) + len(self.second)


class _Tracer:
    """Batched integration of one asymptotic family on a triangle mesh."""

    def __init__(self, surface, curvature, family: int, *, step: float, max_steps: int):
        self.vertices = np.ascontiguousarray(surface.vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(surface.faces, dtype=np.int64)
        self.tree = igl.AABB()
        self.tree.init(self.vertices, self.faces)
        self.centres = np.asarray(surface.barycenters, dtype=np.float64)
        self.face_normals = np.asarray(surface.face_normals, dtype=np.float64)
        self.kdtree = cKDTree(self.centres)
        directions = np.asarray(curvature.asymptotic_directions(), dtype=np.float64)[:, family]
        self.hyperbolic = np.isfinite(directions).all(axis=1) & (np.asarray(curvature.gaussian) < 0)
        self.directions = np.where(self.hyperbolic[:, None], directions, 0.0)
        self.step = float(step)
        self.max_steps = int(max_steps)
        self.n_neighbours = min(_NEIGHBOURS, self.centres.shape[0])
        self.smoothing2 = (0.5 * float(surface.mean_edge_length)) ** 2

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closest points on the mesh: (points, faces, squared distances)."""
        sq, face, closest = self.tree.squared_distance(
            self.vertices, self.faces, np.ascontiguousarray(points)
        )
        return np.asarray(closest), np.asarray(face, dtype=np.int64), np.asarray(sq)

    def field(self, points: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interpolated unit directions oriented along ``reference``, and a validity mask."""
        dist, nbr = self.kdtree.query(points, k=self.n_neighbours)
        dist = dist.reshape(points.shape[0], -1)
        nbr = nbr.reshape(points.shape[0], -1)
        dirs = self.directions[nbr]  # (b, k, 3)
        sign = np.sign(np.einsum("bkj,bj->bk", dirs, reference))
        weights = self.hyperbolic[nbr] / (dist * dist + self.smoothing2)
        v = np.einsum("bk,bkj->bj", weights * sign, dirs)
        length = np.linalg.norm(v, axis=1)
        valid = length > 1e-12 * np.maximum(weights.sum(axis=1), 1e-300)
        v = v / np.where(valid, length, 1.0)[:, None]
        return v, valid

    def trace(self, seeds, seed_faces, initial, avoid: cKDTree | None, avoid_distance: float):
        """Trace from every seed along ``initial``; return per trace (points, faces) lists."""
        b = seeds.shape[0]
        h = self.step
        p = seeds.copy()
        r = initial.copy()
        active = self.hyperbolic[seed_faces].copy()
        points = [p.copy()]
        faces = [seed_faces.copy()]
        length = np.where(active, 1, 0)
        for _ in range(self.max_steps):  # steps of a batch: each one is vectorised
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            v1, ok1 = self.field(p[idx], r[idx])
            v2, ok2 = self.field(p[idx] + 0.5 * h * v1, v1)
            ok = ok1 & ok2 & ((v2 * r[idx]).sum(axis=1) > _MAX_TURN_COS)
            raw = p[idx] + h * v2
            new, face, sq = self.project(raw)
            # inside a face the projection moves along the face normal; a residual along the
            # surface means the step left the mesh across its boundary and was clamped
            residual = raw - new
            normal = self.face_normals[face]
            tangential = residual - (residual * normal).sum(axis=1)[:, None] * normal
            off = np.linalg.norm(tangential, axis=1) > _BOUNDARY_SLACK * h
            ok &= ~off & (sq < (0.5 * h) ** 2) & self.hyperbolic[face]
            if avoid is not None:
                near, _ = avoid.query(new, k=1, distance_upper_bound=avoid_distance)
                ok &= ~np.isfinite(near)
            go = idx[ok]
            active[idx[~ok]] = False
            step_points = np.full((b, 3), np.nan)
            step_faces = np.full(b, -1, dtype=np.int64)
            step_points[go] = new[ok]
            step_faces[go] = face[ok]
            tangent = new[ok] - p[go]
            r[go] = tangent / np.linalg.norm(tangent, axis=1)[:, None]
            p[go] = new[ok]
            length[go] += 1
            points.append(step_points)
            faces.append(step_faces)
        pts = np.stack(points, axis=1)  # (b, steps + 1, 3)
        fcs = np.stack(faces, axis=1)
        return [(pts[i, : length[i]], fcs[i, : length[i]]) for i in range(b)]


def _thin(points: np.ndarray, cell: float) -> np.ndarray:
    """Indices of points keeping one per cubic cell of the given size (first one wins)."""
    if points.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    keys = np.floor(points / cell).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return np.sort(first)


def _cut_near(points: np.ndarray, seed_index: int, tree: cKDTree | None, distance: float):
    """Keep the run of points around ``seed_index`` that stays farther than distance from tree."""
    if tree is None or points.shape[0] == 0:
        return 0, points.shape[0]
    near, _ = tree.query(points, k=1, distance_upper_bound=distance)
    bad = np.isfinite(near)
    if bad[seed_index]:
        return seed_index, seed_index
    before = np.flatnonzero(bad[:seed_index])
    after = np.flatnonzero(bad[seed_index:])
    start = int(before[-1]) + 1 if before.size else 0
    stop = seed_index + int(after[0]) if after.size else points.shape[0]
    return start, stop


def _trace_family(surface, curvature, family, *, spacing, step, max_curves, min_length):
    diag = float(surface.bbox_diagonal)
    tracer = _Tracer(
        surface, curvature, family, step=step, max_steps=int(np.ceil(4.0 * diag / step))
    )
    hyp_faces = np.flatnonzero(tracer.hyperbolic)
    if hyp_faces.size == 0:
        return []
    sep = spacing
    test = 0.5 * spacing
    gaussian = np.asarray(curvature.gaussian)
    accepted: list[np.ndarray] = []
    tried: list[np.ndarray] = []

    def accepted_tree() -> cKDTree | None:
        return cKDTree(np.concatenate(accepted)) if accepted else None

    def fallback_seed() -> tuple[np.ndarray, np.ndarray]:
        # the most negatively curved hyperbolic face far from every curve and every tried seed
        centres = tracer.centres[hyp_faces]
        far = np.ones(hyp_faces.size, dtype=bool)
        for pts, radius in ((accepted, sep), (tried, 0.5 * sep)):
            if pts:
                near, _ = cKDTree(np.concatenate(pts)).query(
                    centres, k=1, distance_upper_bound=radius
                )
                far &= ~np.isfinite(near)
        if not far.any():
            return np.zeros((0, 3)), np.zeros(0, np.int64)
        cand = hyp_faces[far]
        best = cand[np.argmin(gaussian[cand])]
        point, face, _ = tracer.project(tracer.centres[best][None])
        return point, face

    seeds, seed_faces = fallback_seed()
    rounds = 0
    while seeds.shape[0] and len(accepted) < max_curves and rounds < 4 * max_curves:
        rounds += 1
        tried.append(seeds)
        tree = accepted_tree()
        initial = tracer.directions[seed_faces]
        both = np.concatenate([seeds, seeds])
        both_faces = np.concatenate([seed_faces, seed_faces])
        traces = tracer.trace(both, both_faces, np.concatenate([initial, -initial]), tree, test)
        s = seeds.shape[0]
        new_curves: list[np.ndarray] = []
        new_faces: list[np.ndarray] = []
        round_tree: cKDTree | None = None
        for i in range(s):  # greedy acceptance in seed order: a handful of curves per round
            fwd_p, fwd_f = traces[i]
            bwd_p, bwd_f = traces[s + i]
            if fwd_p.shape[0] == 0:
                continue
            pts = np.concatenate([bwd_p[:0:-1], fwd_p])
            fcs = np.concatenate([bwd_f[:0:-1], fwd_f])
            seed_index = bwd_p.shape[0] - 1
            if round_tree is not None:
                near, _ = round_tree.query(pts[seed_index], k=1, distance_upper_bound=0.99 * sep)
                if np.isfinite(near):
                    continue
            start, stop = _cut_near(pts, seed_index, round_tree, test)
            pts, fcs = pts[start:stop], fcs[start:stop]
            if pts.shape[0] < 2:
                continue
            arc = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
            if arc < min_length:
                continue
            new_curves.append(pts)
            new_faces.append(fcs)
            round_tree = cKDTree(np.concatenate(new_curves))
            if len(accepted) + len(new_curves) >= max_curves:
                break
        accepted.extend(new_curves)
        seeds, seed_faces = _next_seeds(tracer, new_curves, new_faces, accepted_tree(), sep)
        if seeds.shape[0] == 0:
            seeds, seed_faces = fallback_seed()
    return accepted


def _next_seeds(tracer, curves, curve_faces, tree, sep):
    """Candidate seeds one spacing to either side of the new curves (Jobard and Lefer)."""
    if not curves:
        return np.zeros((0, 3)), np.zeros(0, np.int64)
    cands = []
    for pts, fcs in zip(curves, curve_faces, strict=True):  # one array operation per curve
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        at = (
            np.arange(0.5 * sep, arc[-1], sep) if arc[-1] > 0.5 * sep else np.array([0.5 * arc[-1]])
        )
        k = np.clip(np.searchsorted(arc, at), 1, pts.shape[0] - 1)
        tangent = pts[k] - pts[k - 1]
        tangent /= np.linalg.norm(tangent, axis=1)[:, None]
        base = pts[k]
        side = np.cross(tracer.face_normals[fcs[k]], tangent)
        side /= np.linalg.norm(side, axis=1)[:, None]
        cands.append(base + sep * side)
        cands.append(base - sep * side)
    raw = np.concatenate(cands)
    points, faces, sq = tracer.project(raw)
    keep = (sq < (0.25 * sep) ** 2) & tracer.hyperbolic[faces]
    if tree is not None and keep.any():
        near, _ = tree.query(points, k=1, distance_upper_bound=0.9 * sep)
        keep &= ~np.isfinite(near)
    points, faces = points[keep], faces[keep]
    first = _thin(points, 0.5 * sep)
    return points[first], faces[first]


def asymptotic_net(
    surface,
    curvature,
    *,
    spacing: float | None = None,
    max_curves: int = 100,
    step: float | None = None,
    min_length: float | None = None,
) -> AsymptoticNet:
    """Trace both families of asymptotic curves over the region K < 0 (Fig. 7(b)).

    Parameters
    ----------
    surface : TriangleSurface
    curvature : SurfaceCurvature
        Per-face curvature (``asymptotic_directions()`` and ``gaussian`` are used).
    spacing : float, keyword-only, optional
        Target distance between neighbouring curves of a family; default 1/20 of the
        bounding-box diagonal.  Curves stop when closer than half of it to another one.
    max_curves : int, keyword-only
        At most this many curves per family.
    step : float, keyword-only, optional
        Integration step; default a quarter of the spacing.
    min_length : float, keyword-only, optional
        Shorter curves are dropped; default half the spacing.

    Returns
    -------
    AsymptoticNet
        Empty when the surface has no face with K < 0.
    """
    m = surface.faces.shape[0]
    if np.shape(curvature.gaussian) != (m,):
        raise InputError(
            f"the curvature has {np.shape(curvature.gaussian)[0]} faces, the surface {m}"
        )
    diag = float(surface.bbox_diagonal)
    spacing = diag / 20.0 if spacing is None else float(spacing)
    if not (np.isfinite(spacing) and spacing > 0):
        raise InputError(f"the spacing of the asymptotic net must be positive, got {spacing}")
    step = 0.25 * spacing if step is None else float(step)
    if not (np.isfinite(step) and 0 < step <= spacing):
        raise InputError(f"the integration step must be in (0, spacing], got {step}")
    min_length = 0.5 * spacing if min_length is None else float(min_length)
    if max_curves < 1:
        raise InputError(f"max_curves must be at least 1, got {max_curves}")
    families = [
        tuple(
            _trace_family(
                surface,
                curvature,
                family,
                spacing=spacing,
                step=step,
                max_curves=int(max_curves),
                min_length=min_length,
            )
        )
        for family in (0, 1)
    ]
    return AsymptoticNet(first=families[0], second=families[1], spacing=spacing)
