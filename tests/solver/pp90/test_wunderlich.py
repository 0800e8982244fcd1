import numpy as np
import pytest

from solver.core.angles import midline_angles
from solver.core.errors import InputError
from solver.pp90.wunderlich import base_curve, wunderlich_mesh, wunderlich_surface

# a base curve about 20 m across, as in Fig. 15(f)
ARCH = np.array([[-10.0, 0.0], [-5.0, 4.0], [0.0, 5.0], [5.0, 3.5], [10.0, 0.0]])


def _extent(grid):
    p = grid.reshape(-1, 3)
    return float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))


@pytest.mark.parametrize("a0,a1,side", [(-0.3, 1.0, 1), (1.0, 0.0, -1), (0.4, -0.7, 1)])
def test_v_lines_are_horizontal_and_u_lines_planar_parabolas(a0, a1, side):
    r = wunderlich_mesh(ARCH, (0.0, -6.0), a0, a1, 10, 21, side=side)
    g = r.grid
    ext = _extent(g)
    # family V: z = a0 u² + a1 u on the whole line
    z = a0 * r.u_values**2 + a1 * r.u_values
    assert np.abs(g[:, :, 2] - z[:, None]).max() <= 1e-13 * ext
    assert np.allclose(r.v_planes.normals, [0, 0, 1]) and np.allclose(r.v_planes.offsets, z)
    # family U: in the reported planes, and planar by an independent best fit
    dist = np.einsum("bk,abk->ab", r.u_planes.normals, g) - r.u_planes.offsets[None, :]
    assert np.abs(dist).max() <= 1e-12 * ext
    for b in range(g.shape[1]):
        col = g[:, b] - g[:, b].mean(axis=0)
        sv = np.linalg.svd(col, compute_uv=False)
        assert sv[2] <= 1e-12 * sv[0]
    # each u-line is quadratic in u (third differences vanish on the uniform u samples): a parabola
    third = np.diff(g, n=3, axis=0)
    assert np.abs(third).max() <= 1e-11 * ext
    # the mesh's families are the grid lines
    fu, fv = r.mesh.families
    assert len(fu) == g.shape[1] and len(fv) == g.shape[0]
    assert all(np.ptp(r.mesh.vertices[p.vertices, 2]) <= 1e-13 * ext for p in fv.polylines)
    # the surface passes through the base curve
    assert np.allclose(g[0], r.base, atol=1e-12 * ext)
    assert r.report.planarity_u_max <= 1e-12 and r.report.planarity_v_max <= 1e-13


def _ellipse(v, a=7.0, b=4.0, centre=(2.0, 9.0)):
    c = centre[0] + a * np.cos(v) + 1j * (centre[1] + b * np.sin(v))
    d = -a * np.sin(v) + 1j * b * np.cos(v)
    return c, d / np.abs(d)


@pytest.mark.parametrize("side", [1, -1])
def test_u_lines_are_curves_of_steepest_descent(side):
    """x_v is horizontal and x_u ⟂ x_v in space and in the top view (finite differences on an
    analytic base curve): the u-lines follow the gradient of the height, i.e. they cross the
    contour lines at right angles."""
    a0, a1 = -0.3, 1.0
    v = np.linspace(-1.0, 1.0, 7)
    u = np.array([0.2, 0.5, 0.8])
    h = 1e-5

    def x(vv, uu):
        c, t = _ellipse(vv)
        return wunderlich_surface(c, t, uu, a0, a1, side=side)

    xv = (x(v + h, u) - x(v - h, u)) / (2 * h)
    xu = (x(v, u + h) - x(v, u - h)) / (2 * h)
    assert np.abs(xv[..., 2]).max() < 1e-12  # contour lines: constant height
    cos_top = np.einsum("...k,...k->...", xu[..., :2], xv[..., :2]) / (
        np.linalg.norm(xu[..., :2], axis=-1) * np.linalg.norm(xv[..., :2], axis=-1)
    )
    assert np.abs(cos_top).max() < 1e-8
    cos_3d = np.einsum("...k,...k->...", xu, xv) / (
        np.linalg.norm(xu, axis=-1) * np.linalg.norm(xv, axis=-1)
    )
    assert np.abs(cos_3d).max() < 1e-8
    # the top view of x_u is parallel to the gradient of the height over the top view:
    # gradient ∝ the top-view normal of the contour, i.e. xv rotated by 90°
    grad_dir = np.stack([-xv[..., 1], xv[..., 0]], axis=-1)
    cr = xu[..., 0] * grad_dir[..., 1] - xu[..., 1] * grad_dir[..., 0]
    assert (
        np.abs(cr) / (np.linalg.norm(xu[..., :2], axis=-1) * np.linalg.norm(grad_dir, axis=-1))
    ).max() < 1e-8


def test_surface_does_not_depend_on_the_branch_and_matches_the_closed_form():
    """Across the principal branch cut (the curve crosses the negative real axis seen from the
    origin) the continued branch gives a smooth surface equal to the branch-free expansion
    ζ = c + 2 s u |c|^½ iτ − u² τ² c̄/|c|."""
    pts = np.array([[-6.0, -3.0], [-7.0, 0.0], [-6.0, 3.0], [-4.0, 5.0]])
    r = wunderlich_mesh(pts, (0.0, 0.0), 0.5, 0.3, 6, 30, side=-1, u_max=0.6)
    c = r.base[:, 0] + 1j * r.base[:, 1]
    assert (c.real < 0).all() and c.imag.min() < 0 < c.imag.max()  # crosses the cut
    # recover the tangents the construction used from c* and the rulings: n* = i τ*, τ = τ* c*/|c*|
    cs = r.base_star[:, 0] + 1j * r.base_star[:, 1]
    n_star = (r.rulings_star[:, 0] + 1j * r.rulings_star[:, 1]) * r.side
    tau = (-1j * n_star) * cs / np.abs(cs)
    u = r.u_values[:, None]
    zeta = (
        c + 2 * r.side * u * np.sqrt(np.abs(c)) * 1j * tau - u**2 * tau**2 * np.conj(c) / np.abs(c)
    )
    assert np.allclose(r.grid[..., 0], zeta.real, atol=1e-12) and np.allclose(
        r.grid[..., 1], zeta.imag, atol=1e-12
    )
    # the other branch −c* gives the same surface
    alt = wunderlich_surface(c, tau, r.u_values, 0.5, 0.3, side=-1, c_star=-cs)
    assert np.allclose(alt, r.grid, atol=1e-12)
    # and the tangents are those of the base curve (spline), checked against its chords
    chords = np.diff(c)
    mid_t = tau[:-1] + tau[1:]
    assert np.abs(np.angle(mid_t / chords)).max() < 0.05


def test_midline_deviation_decreases_with_refinement():
    coarse = wunderlich_mesh(ARCH, (0.0, -6.0), -0.3, 1.0, 9, 17, u_max=1.5)
    fine = wunderlich_mesh(ARCH, (0.0, -6.0), -0.3, 1.0, 17, 33, u_max=1.5)
    dc = 90.0 - midline_angles(coarse.mesh.vertices, coarse.mesh.faces)
    df = 90.0 - midline_angles(fine.mesh.vertices, fine.mesh.faces)
    assert df.max() < 0.5 * dc.max() and df.mean() < 0.5 * dc.mean()
    assert coarse.report.midline_deviation_max == pytest.approx(dc.max())
    # same surface: the fine grid contains the coarse one
    assert np.allclose(fine.grid[::2, ::2], coarse.grid, atol=1e-9)


def test_automatic_range_stops_before_the_fold():
    """Closed ellipse, origin outside, surface inside: the rulings of Φ* converge.  The automatic
    range is half the fold distance; just past the fold the top view of a fine sampling has
    inverted quads, just before it none."""
    th = np.linspace(0, 2 * np.pi, 9)[:-1]
    pts = np.stack([8 * np.cos(th), 5 * np.sin(th)], 1)
    auto = wunderlich_mesh(pts, (15.0, 0.0), 1.0, 0.0, 8, 40, closed=True)
    rep = auto.report
    assert rep.automatic and rep.limit == "fold" and "converge" in rep.fold_reason
    assert rep.u_max == pytest.approx(0.5 * rep.u_fold)

    def min_signed_top_area(u_max):
        r = wunderlich_mesh(pts, (15.0, 0.0), 1.0, 0.0, 40, 240, closed=True, u_max=u_max)
        v, f = r.mesh.vertices, r.mesh.faces
        d1 = v[f[:, 2], :2] - v[f[:, 0], :2]
        d2 = v[f[:, 3], :2] - v[f[:, 1], :2]
        return (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) * np.sign(
            (d1[:1, 0] * d2[:1, 1] - d1[:1, 1] * d2[:1, 0])
        ), r.report

    before, _ = min_signed_top_area(0.9 * rep.u_fold)
    after, rep_after = min_signed_top_area(1.1 * rep.u_fold)
    assert before.min() > 0
    assert after.min() < 0
    assert rep_after.warnings and "fold" in rep_after.warnings[0]
    # midline deviations are worse near the fold than in the automatic range
    near = wunderlich_mesh(pts, (15.0, 0.0), 1.0, 0.0, 8, 40, closed=True, u_max=0.97 * rep.u_fold)
    assert near.report.midline_deviation_max > 2 * rep.midline_deviation_max


def test_automatic_range_can_stop_at_the_ground():
    # a0 < 0 < a1: the parabolas come back to z = 0 at u = −a1/a0 before the fold range
    r = wunderlich_mesh(ARCH, (0.0, -30.0), -2.0, 1.0, 8, 15)
    assert r.report.limit == "ground" and r.report.u_max == pytest.approx(0.5)
    assert np.abs(r.grid[-1, :, 2]).max() < 1e-12


def test_closed_curve_mesh_wraps_and_has_closed_horizontal_lines():
    th = np.linspace(0, 2 * np.pi, 9)[:-1]
    pts = np.stack([8 * np.cos(th), 5 * np.sin(th)], 1)
    r = wunderlich_mesh(pts, (15.0, 0.0), 1.0, 0.0, 6, 24, closed=True, side=-1)
    fu, fv = r.mesh.families
    assert r.mesh.n_faces == 5 * 24
    assert len(fv) == 6 and all(p.closed and len(p) == 24 for p in fv.polylines)
    assert len(fu) == 24 and all(not p.closed and len(p) == 6 for p in fu.polylines)
    assert np.allclose(r.mesh.vertices.reshape(6, 24, 3), r.grid)


def test_polyline_base_curve():
    r = wunderlich_mesh(ARCH, (0.0, -6.0), -0.3, 1.0, 6, 9, smooth=False, u_max=1.0)
    # the base samples lie on the polyline (equal arc length, endpoints kept)
    assert np.allclose(r.base[0, :2], ARCH[0]) and np.allclose(r.base[-1, :2], ARCH[-1])
    seg_a, seg_b = ARCH[:-1], ARCH[1:]
    p = r.base[:, :2]
    t = np.clip(
        np.einsum("pik,ik->pi", p[:, None] - seg_a, seg_b - seg_a)
        / np.sum((seg_b - seg_a) ** 2, 1),
        0,
        1,
    )
    dist = np.linalg.norm(p[:, None] - (seg_a + t[..., None] * (seg_b - seg_a)), axis=2).min(axis=1)
    assert dist.max() < 1e-12
    assert r.report.planarity_u_max < 1e-12


def test_base_curve_spline():
    th = np.linspace(0, 2 * np.pi, 13)[:-1]
    circle = np.stack([3 * np.cos(th), 3 * np.sin(th), np.zeros(12)], 1)
    s = base_curve(circle, closed=True, samples=50)
    assert s.shape == (50, 3) and np.all(s[:, 2] == 0)
    assert np.abs(np.linalg.norm(s[:, :2], axis=1) - 3).max() < 3e-3 * 3
    steps = np.linalg.norm(np.diff(np.vstack([s, s[:1]]), axis=0), axis=1)
    assert np.ptp(steps) < 1e-3 * steps.mean()
    o = base_curve(ARCH, samples=20)
    assert np.allclose(o[0, :2], ARCH[0]) and np.allclose(o[-1, :2], ARCH[-1])


def test_bad_inputs_are_refused_with_a_reason():
    with pytest.raises(InputError, match="lies on the base curve"):
        wunderlich_mesh(ARCH, (0.0, 5.0), 1.0, 0.0, 4, 8)
    th = np.linspace(0, 2 * np.pi, 9)[:-1]
    ellipse = np.stack([8 * np.cos(th), 5 * np.sin(th)], 1)
    with pytest.raises(InputError, match="winds"):
        wunderlich_mesh(ellipse, (1.0, 0.5), 1.0, 0.0, 4, 20, closed=True)
    s = np.linspace(0.5, 3 * np.pi, 30)
    spiral = np.stack([s * np.cos(s), s * np.sin(s)], 1)
    with pytest.raises(InputError, match="wind around"):
        wunderlich_mesh(spiral, (0.0, 0.0), 1.0, 0.0, 4, 40)
    with pytest.raises(InputError, match="both zero"):
        wunderlich_mesh(ARCH, (0.0, -6.0), 0.0, 0.0, 4, 8)
    with pytest.raises(InputError, match="side"):
        wunderlich_mesh(ARCH, (0.0, -6.0), 1.0, 0.0, 4, 8, side=0)
    with pytest.raises(InputError, match="z = 0"):
        wunderlich_mesh(np.c_[ARCH, np.ones(5)], (0.0, -6.0), 1.0, 0.0, 4, 8)
    with pytest.raises(InputError, match="coincide"):
        wunderlich_mesh(np.vstack([ARCH[:2], ARCH[1:]]), (0.0, -6.0), 1.0, 0.0, 4, 8)
