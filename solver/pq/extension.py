"""The design extended past its boundary and over its holes, to remesh before trimming.

A planar quad cut by a curve lying in its own plane stays planar (NOTES "Meshes that end on
the design's boundary"); so the P+PQ mesh is made on a surface that reaches a margin past the
design's outline and covers its holes, and is then cut back to the outline
(:mod:`solver.pq.trim`).  The extension keeps the design's own triangles and adds a collar:

* points on a plan grid of ``spacing`` that lie outside the design, within ``margin`` of it
  in plan or over a hole, are triangulated together with the outline's vertices (Shewchuk's
  Triangle through libigl, the outline held as constrained segments), so the collar meets the
  design edge to edge;
* the collar's heights come from moving least squares: at each point the quadratic fitted to
  the nearest design vertices, so the extension continues the design's slope *and curvature*
  past its edge and spans a hole smoothly.  (A harmonic or thin-plate extension flattens:
  past the edge the normal curvature along the planes fades, the plane sections become
  asymptotic there and their conjugate directions collapse onto them.  libigl's tri-harmonic
  solve, tried too, bent the collar's rim by its natural boundary conditions.)
"""

from __future__ import annotations

import numpy as np

from solver.core.errors import InputError, SolverError
from solver.core.planes import PlaneFamily
from solver.core.surface import TriangleSurface, triangle_barycentric
from solver.pq.outline import Outline, points_inside

__all__ = [
    "MAX_COLLAR_POINTS",
    "PAST",
    "extend_family",
    "extend_surface",
    "plan_distance",
    "plan_heights",
    "signed_plan_areas",
]

# the collar's plan grid has at most this many nodes (its spacing grows to fit)
MAX_COLLAR_POINTS = 400_000


def _plan_query(surface: TriangleSurface, xy: np.ndarray):
    """libigl's closest points of plan points on the design's top view: (squared distances,
    faces, closest points, the top view's vertices)."""
    import igl

    v = np.asarray(surface.vertices)
    f = np.ascontiguousarray(surface.faces, dtype=np.int64)
    flat = np.ascontiguousarray(np.column_stack([v[:, :2], np.zeros(v.shape[0])]))
    q = np.ascontiguousarray(np.column_stack([xy, np.zeros(xy.shape[0])]))
    sq, face, closest = igl.point_mesh_squared_distance(q, flat, f)
    return np.asarray(sq), np.asarray(face, dtype=np.int64), np.asarray(closest), flat


def plan_distance(surface: TriangleSurface, xy: np.ndarray) -> np.ndarray:
    """The distance in plan from points to the design's top view."""
    return np.sqrt(_plan_query(surface, xy)[0])


def plan_heights(surface: TriangleSurface, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For plan points: their distance in plan to the design's top view, and the design's
    height (a height field) over them, from the triangle they fall in or the nearest one."""
    sq, face, closest, flat = _plan_query(surface, xy)
    tri = np.asarray(surface.faces)[face]
    w = triangle_barycentric(flat[tri, :2], closest[:, :2])
    w = np.where(np.isfinite(w), w, 1.0 / 3.0)  # a degenerate triangle in plan: its mean
    return np.sqrt(sq), (w * np.asarray(surface.vertices)[tri, 2]).sum(axis=1)


def signed_plan_areas(xy: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The triangles' areas in plan, positive counter-clockwise."""
    e1 = xy[f[:, 1]] - xy[f[:, 0]]
    e2 = xy[f[:, 2]] - xy[f[:, 0]]
    return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def _quadratic_extrapolation(v: np.ndarray, xy: np.ndarray, neighbours: int = 48) -> np.ndarray:
    """Heights at plan points from moving least squares: at each point, the quadratic
    ``z(x, y)`` fitted to its nearest design vertices in plan with Gaussian weights (half the
    distance to the farthest of them), evaluated there.  A quadratic keeps its curvature
    however far it is continued, and the fits change smoothly from point to point."""
    from scipy.spatial import cKDTree

    k = int(min(neighbours, v.shape[0]))
    dist, idx = cKDTree(v[:, :2]).query(xy, k=k)
    sigma = np.maximum(0.5 * dist[:, -1:], 1e-300)
    d = (v[idx, :2] - xy[:, None, :]) / sigma[..., None]  # (q, k, 2), scaled about the point
    w = np.exp(-((dist / sigma) ** 2))
    x, y = d[..., 0], d[..., 1]
    basis = np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=-1)  # (q, k, 6)
    bw = basis * w[..., None]
    normal = np.einsum("qki,qkj->qij", bw, basis)
    rhs = np.einsum("qki,qk->qi", bw, v[idx, 2])
    # a little ridge on the curvature terms keeps nearly collinear neighbourhoods solvable
    # (and leaves a quadratic reproduced to about 1e-9 of its curvature)
    ridge = (1e-11 * np.trace(normal, axis1=1, axis2=2))[:, None, None] * np.diag(
        [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
    )
    coef = np.linalg.solve(normal + ridge, rhs[..., None])[..., 0]
    return coef[:, 0]  # the fit at the point itself (x = y = 0)


def _collar_cleanup(faces: np.ndarray, fixed_faces: int, n: int) -> np.ndarray:
    """Drop collar triangles (those after ``fixed_faces``) at vertices where the surface is not
    one fan, or on edges of three triangles, until none is left (the collar's ragged rim)."""
    f = faces
    for _ in range(50):
        he_a = f.reshape(-1)
        he_b = f[:, [1, 2, 0]].reshape(-1)
        key = np.minimum(he_a, he_b) * n + np.maximum(he_a, he_b)
        _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
        boundary = cnt[inv] == 1
        per_vertex = np.bincount(he_a[boundary], minlength=n) + np.bincount(
            he_b[boundary], minlength=n
        )
        bad_vertex = per_vertex > 2
        bad_face = bad_vertex[f].any(axis=1) | (cnt[inv] > 2).reshape(-1, 3).any(axis=1)
        bad_face[:fixed_faces] = False
        if not bad_face.any():
            return f
        f = f[~bad_face]
    return f


def extend_surface(
    surface: TriangleSurface, outline: Outline, *, margin: float, spacing: float
) -> TriangleSurface:
    """The design with a collar reaching ``margin`` past its outline (in plan) and caps over
    its holes, on points ``spacing`` apart (see the module notes)."""
    import igl
    import igl.triangle

    if not (margin > 0 and spacing > 0):
        raise InputError("the extension needs a positive margin and grid spacing")
    v = np.asarray(surface.vertices)
    f = np.asarray(surface.faces)
    n = v.shape[0]
    lo = v[:, :2].min(axis=0) - margin - spacing
    hi = v[:, :2].max(axis=0) + margin + spacing
    extent = hi - lo
    if extent[0] * extent[1] / spacing**2 > MAX_COLLAR_POINTS:
        spacing = float(np.sqrt(extent[0] * extent[1] / MAX_COLLAR_POINTS))
    gx = np.arange(lo[0], hi[0] + 0.5 * spacing, spacing)
    gy = np.arange(lo[1], hi[1] + 0.5 * spacing, spacing)
    xy = np.stack(np.meshgrid(gx, gy, indexing="ij"), axis=-1).reshape(-1, 2)
    dist = plan_distance(surface, xy)
    outer = [outline.loops[outline.outer]]
    region = points_inside(xy, outer) | (dist <= margin)
    # the collar's points: outside the design, no closer to its outline than half a spacing
    extra = xy[region & (dist > 0.5 * spacing)]
    loops = surface.boundary_loops
    rim = np.concatenate(loops)
    seg = np.concatenate([np.column_stack([lp, np.roll(lp, -1)]) for lp in loops])
    local = -np.ones(n, np.int64)
    local[rim] = np.arange(rim.size)
    pts = np.ascontiguousarray(np.concatenate([v[rim, :2], extra]))
    v2, f2, _, _, _ = igl.triangle.triangulate(
        pts, np.ascontiguousarray(local[seg], dtype=np.int64), flags="pcQ"
    )
    if v2.shape[0] != pts.shape[0]:
        raise SolverError(
            "the design's outline crosses itself in plan, so it cannot be extended past its "
            "boundary: check the boundary for loops and overlaps"
        )
    centre = v2[f2].mean(axis=1)
    near = points_inside(centre, outer) | (plan_distance(surface, centre) <= margin + spacing)
    # (the convex hull's collinear grid points leave needle triangles: not part of the collar)
    fat = np.abs(signed_plan_areas(v2, f2)) > 1e-6 * spacing * spacing
    collar = f2[~outline.inside(centre) & near & fat]
    to_ext = np.concatenate([rim, n + np.arange(extra.shape[0])])
    collar = to_ext[collar]
    all_xy = np.concatenate([v[:, :2], extra])
    # the design's orientation: counter-clockwise in plan when its normals point up
    up = 1.0 if signed_plan_areas(v[:, :2], f).sum() >= 0 else -1.0
    flip = np.sign(signed_plan_areas(all_xy, collar)) != up
    collar[flip] = collar[flip][:, ::-1]
    faces = _collar_cleanup(np.concatenate([f, collar]), f.shape[0], all_xy.shape[0])
    used = np.unique(faces[f.shape[0] :])
    used = used[used >= n]
    alive = np.concatenate([np.arange(n), used])
    renum = -np.ones(all_xy.shape[0], np.int64)
    renum[alive] = np.arange(alive.size)
    faces = renum[faces]
    z = np.zeros(alive.size)
    z[:n] = v[:, 2]
    if used.size:
        z[n:] = _quadratic_extrapolation(v, all_xy[used])
    return TriangleSurface(
        np.column_stack([all_xy[alive], z]), faces, name=f"{surface.name} (extended)"
    )


# the plane continued past the design's farthest point lies this part of the margin past it:
# where the end plane runs at an angle to the wall beyond it, the plane is farther from the
# wall elsewhere (half the margin left a trapezoid's last strip outside the extension along
# a third of its wall, an uncovered wedge 2 % of the diagonal deep)
PAST = 0.25


def extend_family(
    family: PlaneFamily, points, *, margin: float, max_extra: int = 12
) -> tuple[PlaneFamily, int]:
    """The family continued past both ends (parallel to the end planes, at their spacing)
    until it covers ``points`` (the design), and one plane more that lies past them within
    ``margin`` (on the extension), so that the grid's last strip reaches past the boundary;
    returns the family and the number of planes added before the first."""
    p = np.asarray(points, np.float64).reshape(-1, 3)
    normals, offsets = list(family.normals), list(family.offsets)
    if len(normals) < 2:
        raise InputError("a plane family needs at least 2 planes to be extended")

    def extra(n_end, o_end, n_next, o_next):
        # a point of the end plane near the points, and its distance to the next plane
        s = p @ n_end - o_end
        c = p[np.argsort(np.abs(s))[: max(3, p.shape[0] // 200)]].mean(axis=0)
        c = c - (c @ n_end - o_end) * n_end
        step = float(c @ n_next - o_next)  # the next plane lies on the side of -step
        spacing = abs(step)
        if spacing <= 0:
            return []
        outward = np.sign(step)  # away from the next plane
        beyond = max(float((outward * (p @ n_end - o_end)).max()), 0.0)  # reach past the end
        out = []
        j = 1
        while spacing * (j - 1) < beyond and j <= max_extra:
            # planes through the design at the family's spacing, then one past it that the
            # extension still holds (closer than the spacing where the margin is narrower)
            d = min(spacing * j, beyond + PAST * margin) if spacing * j >= beyond else spacing * j
            out.append((n_end, o_end + outward * d))
            j += 1
        return out

    before = extra(normals[0], offsets[0], normals[1], offsets[1])
    after = extra(normals[-1], offsets[-1], normals[-2], offsets[-2])
    n_all = [n for n, _ in before[::-1]] + normals + [n for n, _ in after]
    o_all = [o for _, o in before[::-1]] + offsets + [o for _, o in after]
    return PlaneFamily(np.asarray(n_all), np.asarray(o_all)), len(before)
