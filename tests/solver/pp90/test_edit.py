"""Editing PP+90° meshes (paper Section 4.2, Figs. 18–20, 26): solver.pp90."""

import numpy as np
import pytest

from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.pp90.edit import (
    SOFT_ORTHOGONALITY,
    bottom_boundary,
    edit_pp90,
    ground_vertices,
    planes_from_families,
    pp90_network,
    pp90_report,
)
from solver.pp90.propagation import PlaneFamily, propagate
from solver.pp90.wunderlich import wunderlich_mesh

# a base curve about 20 m across, as in Fig. 15(f)
ARCH = np.array([[-10.0, 0.0], [-5.0, 4.0], [0.0, 5.0], [5.0, 3.5], [10.0, 0.0]])


@pytest.fixture(scope="module")
def wunderlich():
    return wunderlich_mesh(ARCH, (0.0, -6.0), -0.3, 1.0, 10, 21)


def _vertex(mesh, i, j):
    return int(np.flatnonzero((mesh.grid_ij == [i, j]).all(axis=1))[0])


def _extent(v):
    return float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))


def _delta_p(v, polylines):
    """δ_P (Section 5.2) from first principles: largest distance from the least-squares plane
    (smallest singular vector) over the bounding-box diameter."""
    out = []
    for idx in polylines:
        p = v[idx]
        c = p - p.mean(axis=0)
        n = np.linalg.svd(c, full_matrices=False)[2][-1]
        out.append(np.abs(c @ n).max() / np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    return max(out)


def _midline_deviation(v, f):
    """90° − the angle between the lines joining opposite edge midpoints (Fig. 16)."""
    m01, m12 = (v[f[:, 0]] + v[f[:, 1]]) / 2, (v[f[:, 1]] + v[f[:, 2]]) / 2
    m23, m30 = (v[f[:, 2]] + v[f[:, 3]]) / 2, (v[f[:, 3]] + v[f[:, 0]]) / 2
    a, b = m12 - m30, m23 - m01
    ang = np.degrees(
        np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.abs(np.einsum("ij,ij->i", a, b)))
    )
    return 90.0 - ang


def _check_network(res):
    """The smooth network: node tangents at exactly 90°, each curve in its plane, tangents in it."""
    net = res.network
    tu, tv = net.node_u_tangents, net.node_v_tangents
    ang = np.degrees(
        np.arctan2(np.linalg.norm(np.cross(tu, tv), axis=1), np.einsum("ij,ij->i", tu, tv))
    )
    assert net.node_vertices.size == res.mesh.n_vertices
    assert np.abs(ang - 90.0).max() < 1e-6
    size = _extent(res.vertices)
    for c in net.curves:
        assert np.abs(c.samples @ c.plane_normal - c.plane_offset).max() < 1e-9 * size
        assert np.abs(c.tangents @ c.plane_normal).max() < 1e-12
        # the curve passes through (near) the mesh vertices: the planes fit the polylines
        assert np.linalg.norm(c.points - res.vertices[c.vertex_ids], axis=1).max() < 1e-3 * size
    assert res.report.node_angle_deviation_max == pytest.approx(np.abs(ang - 90).max(), abs=1e-12)


def _check_targets(res, hard=True):
    v, f = res.vertices, res.mesh.faces
    for fam in res.mesh.families:
        assert _delta_p(v, [p.vertices for p in fam.polylines]) < 1e-3
    dev = _midline_deviation(v, f)
    if hard:
        assert dev.mean() < 1.0
    assert res.report.midline_deviation_mean == pytest.approx(dev.mean(), abs=1e-9)
    assert res.report.midline_deviation_max == pytest.approx(dev.max(), abs=1e-9)
    d1 = np.linalg.norm(v[f[:, 2]] - v[f[:, 0]], axis=1)
    d2 = np.linalg.norm(v[f[:, 3]] - v[f[:, 1]], axis=1)
    rel = np.abs(d1 - d2) / (0.5 * (d1 + d2))
    assert res.report.equal_diagonal_relative_max == pytest.approx(rel.max(), rel=1e-9, abs=1e-15)


def test_wunderlich_with_fixed_bottom_and_a_lifted_handle(wunderlich):
    """Fig. 20(b): the base curve held, one vertex lifted by 1 m."""
    m = wunderlich.mesh
    bottom = bottom_boundary(m)
    # the lowest boundary side of a Wunderlich sample is its base curve, row a = 0 at z = 0
    assert np.array_equal(bottom, np.flatnonzero(m.grid_ij[:, 0] == 0))
    h = _vertex(m, 6, 10)
    target = m.vertices[h] + [0.0, 0.0, 1.0]
    res = edit_pp90(m, fixed=bottom, handles={h: target})
    assert np.array_equal(res.vertices[bottom], m.vertices[bottom])  # bit-identical
    assert np.linalg.norm(res.vertices[h] - target) < 1e-2
    moved = np.linalg.norm(res.vertices - m.vertices, axis=1)
    assert moved.max() > 0.9 and np.count_nonzero(moved > 0.1) > 10  # a real edit, not a spike
    _check_targets(res)
    _check_network(res)
    assert all(res.report.meets_targets().values())
    assert res.weights.orth == 1.0 and not res.warnings
    # the start was a Wunderlich sample: PP exactly, and already close to orthogonal
    assert max(res.start_report.delta_P_max.values()) < 1e-12
    assert res.start_report.midline_deviation_mean == pytest.approx(
        wunderlich.report.midline_deviation_mean
    )


def test_one_family_kept_horizontal(wunderlich):
    """Fig. 19(b): the contour lines (family V) stay in horizontal planes while editing; left
    free, the same edit tilts them."""
    m = wunderlich.mesh
    bottom = bottom_boundary(m)
    h = _vertex(m, 6, 10)
    handles = {h: m.vertices[h] + [0.0, 0.0, 1.0]}
    res = edit_pp90(m, fixed=bottom, handles=handles, horizontal_family="V")
    vn = np.array([res.plane_normals[k] for k, pc in enumerate(res.planes) if pc.family == "V"])
    assert np.abs(vn[:, :2]).max() == 0.0 and np.allclose(np.abs(vn[:, 2]), 1.0)
    size = _extent(res.vertices)
    for pl in res.mesh.families[1].polylines:
        assert np.ptp(res.vertices[pl.vertices, 2]) < 1e-3 * size
    _check_targets(res)
    _check_network(res)
    free = edit_pp90(m, fixed=bottom, handles=handles)
    fn = np.array([free.plane_normals[k] for k, pc in enumerate(free.planes) if pc.family == "V"])
    assert np.abs(fn[:, :2]).max() > 0.05


def test_propagation_result_with_fixed_boundary_and_handle():
    """Fig. 18(b): a propagated mesh (a sphere's meridian pencil and parallel planes), its
    prescribed boundary in U_0 held, one vertex pulled outward."""
    phis = np.radians(np.linspace(0.0, 60.0, 9))
    zs = np.linspace(-3.0, 3.0, 11)
    r = np.sqrt(25.0 - zs**2)
    meridians = PlaneFamily.pencil([0, 0, 0], [0, 0, 1], phis + np.pi / 2, reference=[1, 0, 0])
    parallels = PlaneFamily.parallel([0, 0, 1], zs)
    prop = propagate(meridians, parallels, np.stack([r, 0 * r, zs], 1))
    assert prop.ok
    m = prop.mesh
    given = np.flatnonzero(m.grid_ij[:, 1] == 0)
    assert np.abs(m.vertices[given, 1]).max() < 1e-12  # the boundary in U_0: y = 0
    h = _vertex(m, 5, 6)
    radial = m.vertices[h] * [1, 1, 0] / np.linalg.norm(m.vertices[h, :2])
    res = edit_pp90(m, fixed=given, handles={h: m.vertices[h] + 0.5 * radial})
    assert np.array_equal(res.vertices[given], m.vertices[given])
    assert np.linalg.norm(res.vertices[h] - (m.vertices[h] + 0.5 * radial)) < 1e-2
    _check_targets(res)
    _check_network(res)


def test_ground_boundary_slides_on_z0(wunderlich):
    """Fig. 18(d): the ground boundary keeps z = 0 exactly while it may move along the ground."""
    m = wunderlich.mesh
    ground = ground_vertices(m)
    assert np.array_equal(ground, np.flatnonzero(m.grid_ij[:, 0] == 0))  # the base curve
    h = _vertex(m, 9, 10)
    res = edit_pp90(
        m,
        ground_boundary=True,
        fixed=[_vertex(m, 0, 0)],
        handles={h: m.vertices[h] + [0.0, 1.5, 0.5]},
    )
    assert np.array_equal(res.ground, ground)
    assert np.all(res.vertices[ground, 2] == 0.0)
    assert np.linalg.norm(res.vertices[ground, :2] - m.vertices[ground, :2], axis=1).max() > 1e-2
    _check_targets(res)
    # lifted off the ground, the mesh has no ground boundary
    lifted = m.with_vertices(m.vertices + [0.0, 0.0, 1.0])
    with pytest.raises(InputError, match="ground"):
        edit_pp90(lifted, ground_boundary=True)


def test_soft_orthogonality_with_two_prescribed_boundaries(wunderlich):
    """Fig. 18(e): the bottom and a side boundary prescribed; λ3 = 0.1 keeps the mesh PP and
    near-orthogonal, with a larger orthogonality residual than the hard constraint."""
    m = wunderlich.mesh
    g = m.grid_ij
    side = np.flatnonzero((g[:, 1] == 0) & (g[:, 0] > 0))
    v = m.vertices.copy()
    v[side, 0] -= (g[side, 0] / 9.0) ** 2  # the user's side boundary leans outward
    start = m.with_vertices(v)
    fixed = np.union1d(bottom_boundary(m), side)
    soft = edit_pp90(start, fixed=fixed, soft_orthogonality=True)
    hard = edit_pp90(start, fixed=fixed)
    assert soft.weights.orth == SOFT_ORTHOGONALITY and hard.weights.orth == 1.0
    assert np.array_equal(soft.vertices[fixed], v[fixed])
    _check_targets(soft, hard=False)
    assert soft.report.midline_deviation_mean < 1.0
    assert soft.report.equal_diagonal_energy > hard.report.equal_diagonal_energy
    # the histogram of Fig. 18(f): 0.5° bins over [80°, 90°], every face counted once
    ang = 90.0 - _midline_deviation(soft.vertices, m.faces)
    counts = np.array(soft.report.histogram_counts)
    edges = np.array(soft.report.histogram_edges)
    assert edges[0] == 80.0 and edges[-1] == 90.0 and np.allclose(np.diff(edges), 0.5)
    assert counts.sum() + soft.report.histogram_below == m.n_faces
    k = np.minimum(((ang - 80.0) / 0.5).astype(int), counts.size - 1)
    assert np.array_equal(np.bincount(k[ang >= 80], minlength=counts.size), counts)


def test_piecewise_planar_family(wunderlich):
    """Fig. 20(e): family U planar in two pieces per polyline, sharing the joint vertex."""
    m = wunderlich.mesh
    h = _vertex(m, 6, 10)
    res = edit_pp90(
        m,
        fixed=bottom_boundary(m),
        handles={h: m.vertices[h] + [0.0, 0.0, 2.0]},
        piecewise=("U", 2),
    )
    pieces = [pc for pc in res.planes if pc.family == "U"]
    assert len(pieces) == 2 * len(m.families[0])
    by_index = {}
    for pc in pieces:
        by_index.setdefault(pc.index, []).append(pc.vertices)
    whole = []
    for idx, (a, b) in by_index.items():
        assert a[-1] == b[0]
        line = next(p for p in m.families[0].polylines if p.index == idx).vertices
        assert np.array_equal(np.concatenate([a, b[1:]]), line)
        whole.append(line)
    piece_dp = _delta_p(res.vertices, [pc.vertices for pc in pieces])
    assert piece_dp < 1e-3 and res.report.delta_P_max["U"] == pytest.approx(piece_dp, rel=1e-6)
    assert _delta_p(res.vertices, [p.vertices for p in res.mesh.families[1].polylines]) < 1e-3
    # the pieces used their freedom: whole polylines are much less planar than the pieces
    assert _delta_p(res.vertices, whole) > 10 * piece_dp
    assert res.network is None and res.u_planes is None and res.v_planes is not None
    assert res.report.piecewise == {"family": "U", "pieces": 2}
    assert res.report.midline_deviation_mean < 1.0


def _sheared_pp_mesh():
    """A PP mesh far from orthogonal: x = i + 0.6 j, y = j, z = f(i) + g(j).  Rows lie in
    y = j, columns in x − 0.6 y = i (both planar), the midlines cross at about 60°."""
    i, j = np.meshgrid(np.arange(8.0), np.arange(7.0), indexing="ij")
    pts = np.stack([i + 0.6 * j, j, 0.05 * (i - 3.5) ** 2 - 0.04 * (j - 3) ** 2], -1)
    return QuadMesh.from_grid(pts)


def test_a_non_orthogonal_start_is_refused():
    """Fig. 26: the design space is entered through PP+90° shapes, not by orthogonalising a PP
    mesh; the refusal says where to start instead."""
    m = _sheared_pp_mesh()
    assert pp90_report(m).midline_deviation_mean > 20.0
    with pytest.raises(InputError, match=r"Fig\. 26.*Wunderlich.*propagat"):
        edit_pp90(m)
    res = edit_pp90(m, allow_non_orthogonal_start=True, iterations=2)
    assert any("Fig. 26" in w for w in res.report.warnings)


def test_reports_on_unedited_meshes(wunderlich):
    """A raw Wunderlich sample: each polyline lies on its plane of the construction, and its
    report and smooth network agree with the construction's own figures."""
    m = wunderlich.mesh
    planes, normals, offsets = planes_from_families(m, wunderlich.u_planes, wunderlich.v_planes)
    size = _extent(m.vertices)
    for pc, n, o in zip(planes, normals, offsets, strict=True):
        assert np.abs(m.vertices[pc.vertices] @ n - o).max() < 1e-12 * size
        if pc.family == "V":
            assert np.allclose(n, [0, 0, 1])
    net = pp90_network(m, planes, normals, offsets)
    rep = pp90_report(m, planes=planes, network=net)
    assert rep.midline_deviation_mean == pytest.approx(wunderlich.report.midline_deviation_mean)
    assert rep.node_angle_deviation_max < 1e-6 and rep.n_nodes == m.n_vertices
    assert max(rep.delta_P_max.values()) < 1e-12
    # a closed base curve: no grid indices; the families are matched to the planes by distance
    th = np.linspace(0, 2 * np.pi, 9)[:-1]
    ellipse = np.stack([2 + 7 * np.cos(th), 12 + 4 * np.sin(th)], 1)
    wc = wunderlich_mesh(ellipse, (0.0, 0.0), -0.3, 1.0, 6, 24, closed=True)
    assert wc.mesh.grid_ij is None
    planes, normals, offsets = planes_from_families(wc.mesh, wc.u_planes, wc.v_planes)
    for pc, n, o in zip(planes, normals, offsets, strict=True):
        assert np.abs(wc.mesh.vertices[pc.vertices] @ n - o).max() < 1e-12 * _extent(
            wc.mesh.vertices
        )
    assert np.array_equal(bottom_boundary(wc.mesh), np.arange(24))  # the base loop


def test_bad_edits_are_refused(wunderlich):
    m = wunderlich.mesh
    with pytest.raises(InputError, match="both fixed and a handle"):
        edit_pp90(m, fixed=[3], handles={3: [0.0, 0.0, 1.0]})
    with pytest.raises(InputError, match="does not exist"):
        edit_pp90(m, fixed=[m.n_vertices])
    with pytest.raises(InputError, match="does not exist"):
        edit_pp90(m, handles={-1: [0.0, 0.0, 0.0]})
    with pytest.raises(InputError, match="three numbers"):
        edit_pp90(m, handles={5: [0.0, 1.0]})
    with pytest.raises(InputError, match="horizontal_family"):
        edit_pp90(m, horizontal_family="W")
    with pytest.raises(InputError, match="piecewise"):
        edit_pp90(m, piecewise=("U", 0))
    with pytest.raises(InputError, match="unknown weight"):
        edit_pp90(m, weights={"bogus": 1.0})
