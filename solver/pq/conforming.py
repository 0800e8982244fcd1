"""Boundary-conforming grids on four-sided plans (paper Sec. 2.2.1, Sec. 3.1, Fig. 9).

A plan with four corners whose two opposite sides lie in planes of the family (a rectangular
roof with planes parallel to two of its walls) needs no cutting: the grid is built in
coordinates fixed on the sides (:mod:`solver.pq.patch`), so its first and last U-lines *are*
those sides, its first and last V-lines run along the other two, and every face is a quad.

* ``t`` is 0 on side 0 and 1 on side 2: the pencil of the two sides' planes (parallel planes
  for parallel sides), t = f0 / (f0 + f2) with the signed distances f0, f2 to them, whose
  level sets are the planes of the pencil, corrected harmonically to be exactly 0 and 1 on the
  sides;
* ``s`` is 0 on side 1 and 1 on side 3 and by arc length along sides 0 and 2, its level sets
  along the direction conjugate to the t-lines (Eq. 1), so the grid is close to PQ.

P+PQ uses it on the design itself (:func:`side_pairs`, :func:`conforming_grid`); the
funicular routes on the Airy surface Φ' (``solver.funicular.routes``).
"""

from __future__ import annotations

import numpy as np

from solver.core.errors import InputError, SolverError
from solver.core.mesh import QuadMesh
from solver.core.metrics import best_fit_plane, polyline_planarity
from solver.core.planes import PlaneFamily
from solver.core.problem import PlaneConstraint
from solver.core.surface import TriangleSurface
from solver.pq.curvature import SurfaceCurvature
from solver.pq.field import conjugate_field
from solver.pq.patch import arc_length_levels, boundary_sides, dirichlet_field, grid_in_coordinates

__all__ = [
    "ALIGN_WEIGHT",
    "CONFORMING_TARGETS",
    "SIDE_ANGLE_DEG",
    "SIDE_STRAIGHTNESS",
    "arc_fraction",
    "conforming_grid",
    "side_family",
    "side_pairs",
    "corner_vertices",
    "fitted_family",
    "side_plane",
    "side_planes",
    "vertical_side_plane",
]

# the weight pulling the s-lines along the conjugate direction (against plain smoothness)
ALIGN_WEIGHT = 100.0
# sides 0 and 2 of a plan a P+PQ grid conforms to: in plan at most this far from straight
# (over the design's diagonal), and for planes the designer chose at most this far from their
# direction (degrees; automatic planes turn to the sides where that family is as good)
SIDE_STRAIGHTNESS = 2e-3
SIDE_ANGLE_DEG = 1.0
# a conforming grid is kept when it ends this close to the design's boundary (both ways, over
# the diagonal) and covers this much of its area: along a side curved in space its edges are
# chords as long as the planes' spacing, and a grid cut to the outline follows it closer
# ("on_walls": its rim vertices at most this far from the walls, over the diagonal: a side the
# families do not follow lets the planar faces lift them off it)
CONFORMING_TARGETS = {"boundary_deviation": 5e-3, "area_ratio": 0.98, "on_walls": 1e-3}


def corner_vertices(surface: TriangleSurface, *, min_turn_deg: float = 40.0) -> np.ndarray:
    """Boundary vertices where the top view of the boundary turns by at least ``min_turn_deg``."""
    out = []
    v = surface.vertices[:, :2]
    for loop in surface.boundary_loops:
        prev = v[loop] - v[np.roll(loop, 1)]
        nxt = v[np.roll(loop, -1)] - v[loop]
        cos = np.einsum("ij,ij->i", prev, nxt) / np.maximum(
            np.linalg.norm(prev, axis=1) * np.linalg.norm(nxt, axis=1), 1e-300
        )
        turn = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        out.append(loop[turn >= min_turn_deg])
    corners = np.unique(np.concatenate(out)) if out else np.zeros(0, np.int64)
    if corners.size == 0:
        raise InputError(
            f"the boundary of {surface.name} has no corners (no turn of "
            f"{min_turn_deg:g}° or more); give the supports as a file"
        )
    return corners


def side_plane(points: np.ndarray, inside: np.ndarray) -> tuple[np.ndarray, float]:
    """Best-fit plane n · x = o of a side, oriented so that ``inside`` lies on its positive side."""
    n, o, _ = best_fit_plane(points)
    return (-n, -o) if inside @ n < o else (n, o)


def _vertical_fit(points: np.ndarray) -> tuple[np.ndarray, float]:
    """The vertical plane n · x = o (n horizontal, either way round) best fitting the top view
    of ``points``."""
    c = points[:, :2].mean(axis=0)
    _, _, vt = np.linalg.svd(points[:, :2] - c)
    n = np.array([vt[-1, 0], vt[-1, 1], 0.0])
    return n, float(n[:2] @ c)


def vertical_side_plane(points: np.ndarray, inside: np.ndarray) -> tuple[np.ndarray, float]:
    """The vertical plane n · x = o (n horizontal) best fitting a side's top view, ``inside``
    on its positive side."""
    n, o = _vertical_fit(points)
    return (-n, -o) if inside[:2] @ n[:2] < o else (n, o)


def side_planes(v: np.ndarray, sides, *, vertical: bool = True):
    """The planes ``(n, o)`` of sides 0 and 2 (vertical planes through their top views, or
    their best-fit planes), each with the opposite side on its positive side: the pencil a
    boundary-conforming grid's U-planes belong to."""
    plane_of = vertical_side_plane if vertical else side_plane
    return (
        plane_of(v[sides[0]], v[sides[2]].mean(axis=0)),
        plane_of(v[sides[2]], v[sides[0]].mean(axis=0)),
    )


def arc_fraction(points: np.ndarray) -> np.ndarray:
    """Arc length along a polyline from 0 at its first point to 1 at its last."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    return s / s[-1]


def side_pairs(
    surface: TriangleSurface, family: PlaneFamily
) -> list[tuple[tuple[np.ndarray, ...], float]]:
    """The ways the plan's four sides can be taken with sides 0 and 2 straight, with their
    angle (degrees) to the planes of ``family``, the closest first; empty unless the design is
    a topological disc (one boundary loop) with four plan corners (turns of 40° or more) and
    opposite sides straight in plan within :data:`SIDE_STRAIGHTNESS` of the diagonal."""
    normals = np.asarray(family.normals, np.float64)
    if len(surface.boundary_loops) != 1 or len(family) < 2 or np.abs(normals[:, 2]).max() > 1e-9:
        return []  # vertical planes only
    try:
        corners = corner_vertices(surface)
        if corners.size != 4:
            return []
        sides = boundary_sides(surface, corners)
    except InputError:
        return []
    if len(sides) != 4 or min(len(sd) for sd in sides) < 3:
        return []
    v = surface.vertices[:, :2]
    normal = normals[:, :2].mean(axis=0)
    direction = np.array([-normal[1], normal[0]]) / max(float(np.linalg.norm(normal)), 1e-300)
    diag = float(surface.bbox_diagonal)

    def angle(side: np.ndarray) -> float:
        """The side's angle to the planes, or inf when it is not straight in plan."""
        chord = v[side[-1]] - v[side[0]]
        length = float(np.linalg.norm(chord))
        if length <= 1e-9 * diag:
            return np.inf
        u = chord / length
        off = np.abs((v[side] - v[side[0]]) @ np.array([-u[1], u[0]]))
        if off.max() > SIDE_STRAIGHTNESS * diag:
            return np.inf
        return float(np.degrees(np.arccos(min(1.0, abs(float(u @ direction))))))

    out = []
    for first in (0, 1):
        worst = max(angle(sides[first]), angle(sides[first + 2]))
        if np.isfinite(worst):
            out.append((tuple(sides[first:]) + tuple(sides[:first]), worst))
    return sorted(out, key=lambda pair: pair[1])


def side_family(surface: TriangleSurface, sides, count: int) -> PlaneFamily:
    """``count`` vertical planes from side 0 to side 2: the pencil of their planes (parallel
    planes for parallel sides), at even steps of its parameter."""
    (n0, o0), (n2, o2) = side_planes(surface.vertices, sides)
    a = np.linspace(0.0, 1.0, max(2, int(count)))[:, None]
    # t = f0 / (f0 + f2) = a  <=>  ((1 - a) n0 - a n2) · x = (1 - a) o0 - a o2
    normals = (1.0 - a) * n0 - a * n2
    offsets = (1.0 - a[:, 0]) * o0 - a[:, 0] * o2
    return PlaneFamily(normals, offsets, vertical=True)


def conforming_grid(
    surface: TriangleSurface,
    curvature: SurfaceCurvature,
    sides,
    n_planes: int,
    h: float,
    *,
    vertical: bool = True,
    design: TriangleSurface | None = None,
) -> tuple[QuadMesh, list[PlaneConstraint], dict]:
    """The grid in coordinates fixed on the four ``sides`` (index arrays of the vertices of
    ``design``, the surface the sides belong to; ``surface`` by default) of ``surface``, with
    ``n_planes`` U-lines (rows 0 and K on sides 0 and 2) and V-lines about ``h`` apart.

    ``surface`` carries the conjugate field (the design itself for P+PQ, the Airy surface Φ'
    for the funicular routes; same vertices in plan); ``curvature`` is its curvature.  With
    ``vertical`` the pencil is of the vertical planes through the top views of sides 0 and 2
    and the U-lines are vertical planar polylines.  Returns the mesh, its U plane constraints
    and a dict of figures.
    """
    design = surface if design is None else design
    v = design.vertices
    s0, s1, s2, s3 = sides
    (n0, o0), (n2, o2) = side_planes(v, sides, vertical=vertical)
    f0 = v @ n0 - o0
    f2 = v @ n2 - o2
    den = f0 + f2
    if not (den > 1e-9 * design.bbox_diagonal).all():
        raise InputError(
            "the planes of two opposite sides cross inside the design; "
            "give the planes or the supports as files"
        )
    t_pencil = f0 / den
    edge_fix = np.concatenate([s0, s2])
    t = t_pencil + dirichlet_field(
        design, edge_fix, np.concatenate([-t_pencil[s0], 1.0 - t_pencil[s2]])
    )
    cfield = conjugate_field(surface, curvature, t)
    # s is fixed on all four sides (by arc length along sides 0 and 2): harmonic-like
    # coordinates grow like r^(π / 2θ) from a corner of angle θ < 90°, which would crowd the
    # V-lines at the sides' ends
    fixed_s = np.concatenate([s1, s3, s0, s2])
    vals_s = np.concatenate(
        [
            np.zeros(s1.size),
            np.ones(s3.size),
            arc_fraction(v[s0[::-1]])[::-1],
            arc_fraction(v[s2]),
        ]
    )
    fixed_s, first = np.unique(fixed_s, return_index=True)
    s = dirichlet_field(
        surface,
        fixed_s,
        vals_s[first],
        directions=cfield.t2,
        weights=ALIGN_WEIGHT * np.sin(cfield.alpha) ** 2,
    )
    k_count = max(3, int(n_planes))
    lengths = [float(np.linalg.norm(np.diff(v[sd], axis=0), axis=1).sum()) for sd in (s0, s2)]
    l_count = max(3, int(round(0.5 * sum(lengths) / h)) + 1)
    t_levels = arc_length_levels(v, s1, s3[::-1], t, k_count)
    s_levels = np.linspace(0.0, 1.0, l_count)
    grid = grid_in_coordinates(surface, s, t, s_levels, t_levels)
    pts = grid.points(surface.vertices, surface.faces)
    # the corners are where two sides meet; s and t are only near 0 or 1 along a whole side
    # there, so the lookup may slide along it: pin them to the corners
    pv = surface.vertices
    pts[0, 0], pts[0, -1], pts[-1, 0], pts[-1, -1] = pv[s0[-1]], pv[s1[-1]], pv[s0[0]], pv[s2[-1]]
    a = pts[1, 0, :2] - pts[0, 0, :2]
    b = pts[0, 1, :2] - pts[0, 0, :2]
    if a[0] * b[1] - a[1] * b[0] < 0:
        pts = pts[::-1]
    mesh = QuadMesh.from_grid(pts)
    plane_list = [
        PlaneConstraint(
            vertices=pl.vertices,
            orientation="vertical" if vertical else "free",
            family="U",
            index=int(pl.index),
        )
        for pl in mesh.families[0].polylines
        if len(pl.vertices) >= 3
    ]
    info = {
        "U_lines": int(pts.shape[1]),
        "V_lines": int(pts.shape[0]),
        "grid_miss": grid.miss,
        "side_planarity": [float(x) for x in polyline_planarity(v, [s0, s1, s2, s3])],
        "pencil_normals": [n0.tolist(), n2.tolist()],
    }
    return mesh, plane_list, info


def fitted_family(mesh: QuadMesh) -> PlaneFamily:
    """The vertical planes the U-lines of ``mesh`` start in, one per polyline in their order:
    each the best fit to its top view, the normals turned one way."""
    lines = sorted(mesh.families[0].polylines, key=lambda pl: int(pl.index))
    if len(lines) < 2:
        raise SolverError("the boundary-conforming grid has fewer than two U-lines")
    fits = [_vertical_fit(mesh.vertices[pl.vertices]) for pl in lines]
    nrm = np.array([n for n, _ in fits])
    off = np.array([o for _, o in fits])
    # one orientation: along the family, from the first line to the last
    step = mesh.vertices[lines[-1].vertices, :2].mean(axis=0) - mesh.vertices[
        lines[0].vertices, :2
    ].mean(axis=0)
    flip = nrm[:, :2] @ step < 0
    nrm[flip] *= -1.0
    off[flip] *= -1.0
    return PlaneFamily(nrm, off, vertical=True)
