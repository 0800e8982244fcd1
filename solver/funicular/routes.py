"""Remeshing the Airy stress surface for P+F and P+PQ+F: the routes of paper Sec. 3.2.3.

:func:`solver.funicular.pipeline.iter_pf_remesh` remeshes the Airy surface Φ' of a funicular design and
maps the grid back onto the design.  This module holds the ways it remeshes Φ':

- automatic vertical planes (:func:`vertical_plane_choice`): the plan directions scored by the
  smallest conjugate angle on Φ', with a principal axis of the plan (:func:`plan_axes`)
  preferred while it is within 5 % of the best;
- non-vertical planes (Fig. 11(d), :func:`remesh_airy_general`): the planar sections of the
  design carried to Φ' by the shared top view and the conjugate field computed there;
- boundary-conforming grids (:func:`remesh_airy_conforming`, :mod:`solver.pq.patch`): a design on
  four corner supports (free edges, Sec. 3.1 / Fig. 9: the planes a pencil through the best-fit
  planes of two opposite free edges, :func:`corner_patch_sides`) or supported along a
  four-sided boundary (:func:`supported_patch_sides`), so the grid's boundary rows are its sides;
- the net conjugate for both the design and Φ' (P+PQ+F on a surface that is not self-Airy,
  Fig. 13): :func:`common_conjugate_directions`, :func:`remesh_common_net`.
"""

from __future__ import annotations

import numpy as np

from solver.core.equilibrium import support_mask
from solver.core.errors import InputError, SolverError
from solver.core.mesh import QuadMesh
from solver.core.metrics import polyline_planarity
from solver.core.optimize import iter_solve
from solver.core.planes import PlaneFamily, surface_d_span, vertical_normal
from solver.core.problem import PlaneConstraint, Problem, Weights
from solver.core.stages import Stage
from solver.core.surface import TriangleSurface
from solver.funicular.projection import check_top_view
from solver.pq.conforming import conforming_grid, corner_vertices
from solver.pq.conjugate import conjugate_angle
from solver.pq.curvature import jet_fit_curvature
from solver.pq.field import ConjugateField, conjugate_field, plane_parameter
from solver.pq.patch import (
    boundary_sides,
    grid_in_coordinates,
)
from solver.pq.pipeline import PlaneSpec
from solver.pq.quality import face_alpha
from solver.pq.remesh import remesh, solve_psi

__all__ = [
    "remesh_airy_conforming",
    "remesh_airy_general",
    "remesh_common_net",
    "common_conjugate_directions",
    "common_conjugate_plane_angle",
    "corner_patch_sides",
    "corner_vertices",
    "plan_axes",
    "supported_patch_sides",
    "vertical_plane_choice",
]


# the PQ remeshing of the Airy surface for non-vertical planes: no planar polylines on Φ
_AIRY_PQ_WEIGHTS = Weights(pp=0.0, pq=5.0, fair=0.1, prox=0.02, prox_tan=0.3)

# vertical planes along a plan axis are preferred while they keep sin α within 5 % of the best
# direction's (measured on the form-found 12 x 8 vault: worst α 78° along the sides, 82° at 45°,
# the difference being the jet fit's noise at the corners of Φ, a paraboloid on which every
# direction is as good)
_AXIS_SINE_RATIO = 0.95


# ---------------------------------------------------------------------------------- supports
# ---------------------------------------------------------------------------------- auto planes
def plan_axes(design: TriangleSurface) -> tuple[np.ndarray, float]:
    """The principal plan directions of the design's boundary: (angles (2,) in [0, π), coherence).

    Each boundary segment votes for its plan direction modulo 90° (the length-weighted mean of
    4θ), so the sides of a rectangle give its axes exactly whatever their lengths; the coherence
    in [0, 1] is 1 for a boundary made of two perpendicular directions only.  Below 0.5 (a
    round plan) the axes of the top view's second moment are taken instead.  The first angle is
    the direction of the plan's *shorter* extent (planes along it cut across the long side, so
    their polylines span the short way, as the arches of a barrel vault).
    """
    xy = design.vertices[:, :2]
    segs = [np.roll(loop, -1) for loop in design.boundary_loops]
    a = np.concatenate(design.boundary_loops) if segs else np.zeros(0, np.int64)
    b = np.concatenate(segs) if segs else np.zeros(0, np.int64)
    d = xy[b] - xy[a]
    length = np.linalg.norm(d, axis=1)
    z = (length * np.exp(4j * np.arctan2(d[:, 1], d[:, 0]))).sum() if length.size else 0.0
    coherence = float(abs(z) / length.sum()) if length.size and length.sum() > 0 else 0.0
    if coherence >= 0.5:
        first = float(np.angle(z) / 4.0)
    else:
        rel = xy - xy.mean(axis=0)
        _, vecs = np.linalg.eigh(rel.T @ rel)
        first = float(np.arctan2(vecs[1, 0], vecs[0, 0]))
    angles = np.mod(np.array([first, first + 0.5 * np.pi]), np.pi)
    angles[angles > np.pi * (1.0 - 1e-12)] = 0.0  # round-off below π is 0
    rel = xy - xy.mean(axis=0)
    extent = [float(np.ptp(rel @ np.array([np.cos(t), np.sin(t)]))) for t in angles]
    if extent[1] < extent[0]:
        angles = angles[::-1]
    return angles, coherence


def vertical_plane_choice(
    design: TriangleSurface, phi_surf: TriangleSurface, n_planes: int, *, curvature=None
) -> tuple[PlaneSpec | None, dict]:
    """K parallel vertical planes for the P+F remeshing of Φ', preferring the plan's axes.

    The remeshing of Φ' needs planes whose sections keep the conjugate angle α on Φ' large
    (Section 2.2.1); the score of a direction θ is the smallest α over all faces (parallel
    planes across the plan meet every face).  On a funicular design the best direction is
    often only marginally best — on a vault on a rectangle Φ' is close to a paraboloid of
    revolution, where every direction scores 90° up to the jet fit's noise — and a diagonal
    family then cuts a rectangle into ragged strips.  So a plan axis (:func:`plan_axes`) is
    taken when it keeps sin α within 5 % of the best direction's (the one across the plan's
    long side first); otherwise the choice is left to
    :func:`solver.pq.plane_choice.auto_vertical_family` (returned spec None).  ``info["spacing"]`` is
    the plane spacing, the edge length that gives square quads.

    Returns
    -------
    (PlaneSpec of the K planes at the middles of K equal strips of the plan, or None; info)
    """
    k = int(n_planes)
    curv = jet_fit_curvature(phi_surf) if curvature is None else curvature
    axes, coherence = plan_axes(design)
    grid = np.linspace(0.0, np.pi, 180, endpoint=False)
    thetas = np.concatenate([axes, grid])
    score = face_alpha(curv, vertical_normal(thetas)).min(axis=1)
    best = int(np.argmax(score))
    sine_best = np.sin(min(float(score[best]), 0.5 * np.pi))
    good = [
        i
        for i in (0, 1)
        if np.sin(min(float(score[i]), 0.5 * np.pi)) >= _AXIS_SINE_RATIO * sine_best
    ]
    pick = good[0] if good else best
    theta = float(thetas[pick])
    lo, hi = surface_d_span(phi_surf, theta)
    spacing = (hi - lo) / k
    info = {
        "theta_deg": float(np.degrees(theta)),
        "worst_alpha_deg": float(np.degrees(score[pick])),
        "best_theta_deg": float(np.degrees(thetas[best])),
        "best_alpha_deg": float(np.degrees(score[best])),
        "plan_axes_deg": np.degrees(axes).tolist(),
        "plan_axes_coherence": coherence,
        "along_plan_axis": bool(good),
        "spacing": float(spacing),
    }
    if not good:
        return None, info
    return PlaneSpec(picks=((lo + 0.5 * spacing, theta),), n_planes=k), info


def remesh_airy_general(
    design: TriangleSurface, phi_surf: TriangleSurface, planes: PlaneSpec, h: float, iterations: int
):
    """Fig. 11(d): remesh Φ' along the conjugate field of the projected planar sections of M.

    The plane parameter of the planes on M lives on the shared vertices, so on Φ' its iso-lines
    are the vertical projections of M's planar sections; t1 follows them on Φ', t2 is conjugate
    on Φ'.  The grid is optimised for planar faces with proximity to Φ' (no planar polylines on
    Φ'); the planes become free plane constraints after the projection onto M.
    """
    if planes.normals is None or planes.offsets is None:
        raise InputError("non-vertical planes need normals and offsets")
    family = PlaneFamily(planes.normals, planes.offsets)
    order = np.argsort(family.offsets)
    nrm = family.normals[order]
    off = family.offsets[order]
    # consistently oriented normals (neighbours positive), so the fractional index is monotone
    flip = np.concatenate([[1.0], np.sign(np.einsum("ij,ij->i", nrm[1:], nrm[:-1]))])
    flip = np.cumprod(np.where(flip == 0, 1.0, flip))
    nrm = nrm * flip[:, None]
    off = off * flip
    yield Stage("curvature", f"jet fitting on the Airy surface ({phi_surf.n_faces} triangles)")
    curv = jet_fit_curvature(phi_surf)
    yield Stage("remesh", "conjugate field of the projected plane sections on the Airy surface")
    phi = plane_parameter(design, nrm, off)
    cfield = conjugate_field(phi_surf, curv, phi)
    rem = remesh(phi_surf, cfield, phi, planes=None, edge_length=h)
    mesh = rem.mesh
    yield Stage(
        "optimize", f"planar faces of the remeshed Airy surface ({mesh.n_vertices} vertices)"
    )
    prob = Problem(
        mesh=mesh, weights=_AIRY_PQ_WEIGHTS, reference=(phi_surf.vertices, phi_surf.faces)
    )
    res = yield from iter_solve(prob, iterations=iterations)
    if res.status == "diverged":
        raise SolverError(f"the PQ remeshing of the Airy surface failed: {res.message}")
    plane_list = []
    by_index: dict[int, list] = {}
    for pl in mesh.families[0].polylines:
        by_index.setdefault(pl.index, []).append(pl.vertices)
    for j, parts in sorted(by_index.items()):
        verts = np.unique(np.concatenate(parts))
        k = int(rem.plane_index[j])
        if len(verts) < 3 or not 0 <= k < len(off):
            continue
        plane_list.append(
            PlaneConstraint(
                vertices=verts,
                orientation="free",
                normal=nrm[k],
                offset=float(off[k]),
                family="U",
                index=int(j),
            )
        )
    return res.mesh, plane_list


def corner_patch_sides(design: TriangleSurface, supports) -> tuple[np.ndarray, ...] | None:
    """The four sides of a design supported at exactly four boundary corners, else None.

    Such a design has free edges between its corners (Section 3.1, Fig. 9); the sides are
    returned with the pair of opposite sides that is closer to planar first (sides 0 and 2 become
    the boundary U-lines of a boundary-conforming remesh).
    """
    supp = support_mask(supports, design.n_vertices)
    idx = np.flatnonzero(supp)
    loops = design.boundary_loops
    if idx.size != 4 or len(loops) != 1 or not np.isin(idx, loops[0]).all():
        return None
    try:
        sides = boundary_sides(design, idx)
    except InputError:
        return None
    if min(len(sd) for sd in sides) < 3:
        return None
    dp = polyline_planarity(design.vertices, list(sides))
    if max(dp[1], dp[3]) < max(dp[0], dp[2]):
        sides = sides[1:] + sides[:1]
    return sides


def supported_patch_sides(
    design: TriangleSurface, supports, theta: float
) -> tuple[np.ndarray, ...] | None:
    """The four sides of a design supported along its whole boundary with four plan corners.

    Such a plan (a rectangle, a quadrilateral) is remeshed boundary-conforming with vertical
    planes (:func:`remesh_airy_conforming` with ``vertical``), its grid's boundary rows on the
    supported sides.  Sides 0 and 2 are the opposite pair closer to the plane direction θ; None
    when the boundary is not fully supported, not one loop or has not four corners (turns of 40°
    or more).
    """
    supp = support_mask(supports, design.n_vertices)
    loops = design.boundary_loops
    if len(loops) != 1 or not supp[loops[0]].all():
        return None
    try:
        corners = corner_vertices(design)
        sides = boundary_sides(design, corners)
    except InputError:
        return None
    if min(len(sd) for sd in sides) < 3:
        return None
    v = design.vertices[:, :2]
    direction = np.array([np.cos(theta), np.sin(theta)])

    def along(sd):
        d = v[sd[-1]] - v[sd[0]]
        return abs(float(d @ direction)) / max(float(np.linalg.norm(d)), 1e-300)

    if along(sides[1]) + along(sides[3]) > along(sides[0]) + along(sides[2]):
        sides = sides[1:] + sides[:1]
    return sides


def remesh_airy_conforming(
    design: TriangleSurface,
    phi_surf: TriangleSurface,
    sides,
    n_planes: int,
    h: float,
    *,
    vertical: bool = False,
):
    """A remesh of Φ' whose boundary rows are the design's free edges (Section 3.1, Fig. 11(d)).

    The U-planes are the pencil through the best-fit planes P0, P2 of two opposite free edges
    (sides 0 and 2): t = f0 / (f0 − f2) with the signed distances f0, f2, whose level sets are
    the planes of the pencil, so on Φ' they are the vertical projections of planar sections of
    M.  A harmonic correction makes t exactly 0 on side 0 and 1 on side 2.  The second
    coordinate s is 0 on side 1, 1 on side 3, with level sets along the direction conjugate to
    the t-lines on Φ' (so the Airy grid is close to PQ and the top view close to horizontal
    equilibrium).  U-line k is the level t = a_k, V-line l the level s = b_l, spaced by arc
    length along the sides; the rows k = 0 and K run along the free edges, so every free
    boundary vertex sits on a force-carrying boundary polyline and the corners are the
    supports.  Φ₁ is not optimised for planar faces before the projection: measured on the
    corner shells of the tests, that pulled the first V-edges of the middle U-lines (where the
    free edges pinch the plan) to a thousandth of their length and left the P+F optimisation
    stuck at an equilibrium residual of 1.5e-2 (12 x 8 shell, 9 planes), against 1.2e-4 from
    the unoptimised grid.

    With ``vertical`` (a design supported along its whole boundary, :func:`supported_patch_sides`)
    the pencil is of the vertical planes through the top views of sides 0 and 2 (parallel
    planes for a rectangle), and the U-planes are kept vertical.
    """
    yield Stage(
        "remesh", "boundary-conforming coordinates: a pencil of planes through the free edges"
    )
    yield Stage("curvature", f"jet fitting on the Airy surface ({phi_surf.n_faces} triangles)")
    curv = jet_fit_curvature(phi_surf)
    mesh, plane_list, info = conforming_grid(
        phi_surf, curv, sides, n_planes, h, vertical=vertical, design=design
    )
    check_top_view(mesh.vertices, mesh.triangulated(), what="the boundary-conforming grid")
    info = {**info, "supported_boundary": bool(vertical)}
    return mesh, plane_list, info


# ---------------------------------------------------------------------------------- P+PQ+F
def _plan_second_form(surface: TriangleSurface, curv) -> np.ndarray:
    """(m, 2, 2) second form on plan vectors: S applied to the lifts (dx, dy, ∇z · d) (Eq. 1).

    Conjugacy of two plan directions on the graph z(x, y) is d1ᵀ H d2 = 0 with H this form (the
    top-view Hessian up to a positive factor per face).
    """
    n = curv.normals
    nz = np.where(np.abs(n[:, 2]) > 1e-12, n[:, 2], 1e-12)
    J = np.zeros((surface.n_faces, 3, 2))
    J[:, 0, 0] = 1.0
    J[:, 1, 1] = 1.0
    J[:, 2, 0] = -n[:, 0] / nz
    J[:, 2, 1] = -n[:, 1] / nz
    return np.einsum("fai,fab,fbj->fij", J, curv.second_form, J)


def common_conjugate_directions(
    design: TriangleSurface, airy: TriangleSurface
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plan directions conjugate on the design M *and* on its Airy surface Φ, per face.

    A quad mesh that is PQ on M and whose Airy mesh is PQ on Φ (P+PQ+F, Fig. 13) follows a net
    conjugate for both second forms.  With the top-view forms H_M, H_Φ (Φ convex or concave,
    i.e. H_Φ definite, as for a compression-only or tension-only structure) the two common
    conjugate directions are the eigenvectors of H_Φ⁻¹ H_M (simultaneous diagonalisation;
    d1ᵀ H_Φ d2 = d1ᵀ H_M d2 = 0).

    Returns
    -------
    angles : (m, 2) plan angles in [0, π) of the two directions; column 0 is the one nearer to
        the mean orientation of the cross (the same family on every face).
    weight : (m,) face area × relative eigenvalue gap (0 where H_Φ is not definite, or where
        H_M ∝ H_Φ and every Φ-conjugate net is M-conjugate, as on a self-Airy surface).
    anisotropy : (m,) the relative eigenvalue gap |λ2 − λ1| / (|λ1| + |λ2|).
    """
    hm = _plan_second_form(design, jet_fit_curvature(design))
    hp = _plan_second_form(airy, jet_fit_curvature(airy))
    det = hp[:, 0, 0] * hp[:, 1, 1] - hp[:, 0, 1] ** 2
    definite = det > 1e-12 * np.einsum("fii->f", hp) ** 2
    sgn = np.sign(np.einsum("fii->f", hp))
    hp = hp * np.where(sgn == 0, 1.0, sgn)[:, None, None]
    safe = np.where(definite[:, None, None], hp, np.eye(2)[None])
    lam, vec = np.linalg.eig(np.linalg.solve(safe, hm))
    lam, vec = lam.real, vec.real
    order = np.argsort(lam, axis=1)
    lam = np.take_along_axis(lam, order, axis=1)
    vec = np.take_along_axis(vec, order[:, None, :], axis=2)
    angles = np.mod(np.arctan2(vec[:, 1, :], vec[:, 0, :]), np.pi)
    gap = np.abs(lam[:, 1] - lam[:, 0]) / np.maximum(np.abs(lam).sum(axis=1), 1e-300)
    weight = np.where(definite, design.face_areas * gap, 0.0)
    # label the families by direction, not by eigenvalue: the order of the eigenvalues swaps
    # between regions (on a vault the stronger curvature is across the nearer edge), the
    # directions do not; the reference is the weighted mean of the cross (angles × 4)
    z4 = (weight[:, None] * np.exp(4j * angles)).sum()
    if abs(z4) > 0:
        ref = np.angle(z4) / 4.0
        dev = np.abs(np.mod(angles - ref + 0.5 * np.pi, np.pi) - 0.5 * np.pi)
        swap = dev[:, 1] < dev[:, 0]
        angles[swap] = angles[swap][:, ::-1]
    return angles, weight, gap


def remesh_common_net(design: TriangleSurface, phi_surf: TriangleSurface, n_planes: int, h: float):
    """Fig. 13: a grid along the common conjugate net of M and Φ' whose lines curve in plan.

    The two families of :func:`common_conjugate_directions` are lifted into the design's faces
    and oriented along their mean directions; each family's lines are the level sets of a
    coordinate with unit growth across them (:func:`solver.pq.remesh.solve_psi` with the roles of
    t1 and t2 set by the family).  The grid points are looked up in the (p_V, p_U) image of the
    design (:func:`solver.pq.patch.grid_in_coordinates`); targets outside it are dropped.  The
    U-lines get free planes fitted to them (the P constraint), the faces become planar in the
    optimisation (PQ on M and, by the net's conjugacy on Φ', balanced).
    """
    angles, weight, _ = common_conjugate_directions(design, phi_surf)
    n = design.face_normals
    nz = np.where(np.abs(n[:, 2]) > 1e-12, n[:, 2], 1e-12)
    grad = np.column_stack([-n[:, 0] / nz, -n[:, 1] / nz])
    dirs = []
    for k in range(2):
        z = (weight * np.exp(2j * angles[:, k])).sum()
        ref = np.angle(z) / 2.0
        a = angles[:, k] + np.where(np.cos(angles[:, k] - ref) < 0, np.pi, 0.0)
        d = np.column_stack([np.cos(a), np.sin(a), grad[:, 0] * np.cos(a) + grad[:, 1] * np.sin(a)])
        dirs.append(d / np.linalg.norm(d, axis=1, keepdims=True))
    alpha = conjugate_angle(dirs[0], dirs[1])
    dummy = np.zeros_like(dirs[0])
    p_u, _ = solve_psi(
        design, ConjugateField(t1=dirs[1], t2=dirs[0], alpha=alpha, phi_gradient=dummy)
    )
    p_v, _ = solve_psi(
        design, ConjugateField(t1=dirs[0], t2=dirs[1], alpha=alpha, phi_gradient=dummy)
    )
    k_count = max(3, int(n_planes))
    t_levels = np.linspace(p_u.min(), p_u.max(), k_count + 2)[1:-1]
    spacing = t_levels[1] - t_levels[0]
    lo, hi = p_v.min(), p_v.max()
    l_count = max(3, int(np.ceil((hi - lo) / h)))
    s_levels = np.linspace(lo, hi, l_count + 2)[1:-1]
    grid = grid_in_coordinates(design, p_v, p_u, s_levels, t_levels)
    pts = grid.points(phi_surf.vertices, phi_surf.faces)
    inside = grid.violation <= 1e-9

    def _cross(o, a, b):
        return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (
            b[..., 0] - o[..., 0]
        )

    complete = inside[:-1, :-1] & inside[1:, :-1] & inside[1:, 1:] & inside[:-1, 1:]
    area = _cross(pts[:-1, :-1, :2], pts[1:, :-1, :2], pts[1:, 1:, :2])
    if (area[complete] < 0).sum() > (area[complete] > 0).sum():
        pts, inside, complete = pts[::-1], inside[::-1], complete[::-1]
    # cells whose top view folds (where the two coordinates lose their transversality) lose
    # their corners
    p00, p10, p11, p01 = pts[:-1, :-1, :2], pts[1:, :-1, :2], pts[1:, 1:, :2], pts[:-1, 1:, :2]
    folded = (_cross(p00, p10, p11) <= 0) | (_cross(p00, p11, p01) <= 0)
    folded |= (_cross(p10, p11, p01) <= 0) | (_cross(p10, p01, p00) <= 0)
    folded &= complete
    for dl, dk in ((0, 0), (1, 0), (1, 1), (0, 1)):
        inside[dl : dl + folded.shape[0], dk : dk + folded.shape[1]] &= ~folded
    mesh = QuadMesh.from_grid(pts, mask=inside)
    check_top_view(mesh.vertices, mesh.triangulated(), what="the common conjugate grid")
    by_index: dict[int, list] = {}
    for pl in mesh.families[0].polylines:
        by_index.setdefault(int(pl.index), []).append(pl.vertices)
    plane_list = [
        PlaneConstraint(
            vertices=np.unique(np.concatenate(parts)), orientation="free", family="U", index=j
        )
        for j, parts in sorted(by_index.items())
        if sum(len(p) for p in parts) >= 3
    ]
    info = {"U_levels": int(k_count), "V_levels": int(l_count), "U_spacing": float(spacing)}
    return mesh, plane_list, info


def common_conjugate_plane_angle(
    design: TriangleSurface, airy: TriangleSurface
) -> tuple[float, dict]:
    """The plan direction of vertical planes along the more coherent common conjugate family.

    Each family's axial mean (doubled angles, weighted as in :func:`common_conjugate_directions`)
    has a coherence R in [0, 1] (1: the family's lines are parallel in plan, so vertical planes
    follow it exactly).  Returns (angle, info) with info holding both angles, coherences and the
    mean anisotropy; the angle is None-like (nan) when the forms are proportional everywhere.
    """
    angles, weight, gap = common_conjugate_directions(design, airy)
    total = float(weight.sum())
    info: dict = {"mean_anisotropy": float(np.average(gap, weights=design.face_areas))}
    if not total > 0:
        info.update({"angle_deg": None, "coherence": [0.0, 0.0]})
        return float("nan"), info
    z = (weight[:, None] * np.exp(2j * angles)).sum(axis=0) / total
    coherence = np.abs(z)
    mean = np.mod(np.angle(z) / 2.0, np.pi)
    k = int(np.argmax(coherence))
    info.update(
        {
            "family_angles_deg": np.degrees(mean).tolist(),
            "coherence": coherence.tolist(),
            "angle_deg": float(np.degrees(mean[k])),
        }
    )
    return float(mean[k]), info
