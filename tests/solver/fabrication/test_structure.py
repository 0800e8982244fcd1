"""Beams, panels and nodes against geometry whose answer is known."""

import numpy as np
import pytest

from solver.core.errors import InputError
from solver.fabrication.beams import PolylineSpec, build_beams, unroll
from solver.fabrication.nodes import node_types
from solver.fabrication.panels import build_panels
from solver.fabrication.structure import build_structure, planar_polylines


def _grid(nx, ny, height=None, shear=0.0):
    """A grid over [0, nx-1] x [0, ny-1]; z = height(x, y); U lines j = const run along x."""
    x, y = np.meshgrid(np.arange(nx, dtype=float), np.arange(ny, dtype=float))
    x = x + shear * y
    z = np.zeros_like(x) if height is None else height(x, y)
    v = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    idx = np.arange(nx * ny).reshape(ny, nx)
    quads = np.column_stack(
        [idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()]
    )
    faces = [q for q in quads]
    u_lines = [idx[j] for j in range(ny)]
    v_lines = [idx[:, i] for i in range(nx)]
    return v, faces, u_lines, v_lines


def _specs(v, lines, family, plane_normal=None):
    out = []
    for k, line in enumerate(lines):
        normal = offset = None
        if plane_normal is not None:
            normal = np.asarray(plane_normal(k), float)
            offset = float(normal @ v[line[0]])
        out.append(
            PolylineSpec(family=family, index=k, vertices=line, normal=normal, offset=offset)
        )
    return out


def _vault(x, y):
    return 3.0 - 0.08 * (x - 4.0) ** 2  # a cylinder along y: U lines (y = const) are arches


def test_beams_lie_in_their_planes_at_their_height_below_the_panels():
    v, faces, u_lines, _ = _grid(9, 5, height=_vault)
    specs = _specs(v, u_lines, "U", plane_normal=lambda k: (0.0, 1.0, 0.0))
    height = 0.35
    beams = build_beams(v, faces, specs, height=height)
    assert [b.name for b in beams] == [f"U{k}" for k in range(5)]
    diag = np.linalg.norm(np.ptp(v, axis=0))
    for b in beams:
        pts = b.strip_points
        assert np.abs(pts @ b.normal - b.offset).max() <= 1e-9 * diag
        # every offset segment is parallel to its edge segment, at exactly the height
        d = np.diff(b.edge, axis=0)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        for s in range(len(d)):
            for p in (b.lower[s], b.lower[s + 1]):
                w = p - b.edge[s]
                dist = np.linalg.norm(w - (w @ d[s]) * d[s])
                assert dist == pytest.approx(height, rel=1e-12)
        # the panels sit on top of this vault: the beam hangs below its edge
        assert (b.lower[:, 2] < b.edge[:, 2]).all()
        assert b.planarity < 1e-15
        assert b.strip_quads.shape == (len(b.edge) - 1, 4)


def test_unrolled_outline_keeps_every_length():
    v, faces, u_lines, _ = _grid(9, 5, height=_vault)
    tilted = [(0.0, np.cos(0.3), np.sin(0.3))] * 5  # planes tilted against the grid
    specs = _specs(v, u_lines, "U", plane_normal=lambda k: tilted[k])
    for b in build_beams(v, faces, specs, height=0.5):
        outline = unroll(b)
        k = len(b.edge)
        edge2d, low2d = outline[:k], outline[k:][::-1]
        for a3, a2 in ((b.edge, edge2d), (b.lower, low2d)):
            len3 = np.linalg.norm(np.diff(a3, axis=0), axis=1)
            len2 = np.linalg.norm(np.diff(a2, axis=0), axis=1)
            np.testing.assert_allclose(len2, len3, rtol=0, atol=1e-12)
        # across the strip too (an isometry, not only along it)
        np.testing.assert_allclose(
            np.linalg.norm(edge2d - low2d, axis=1),
            np.linalg.norm(b.edge - b.lower, axis=1),
            atol=1e-12,
        )
        assert (edge2d[:, 1] > low2d[:, 1]).all()  # the edge on top of the drawing
        # not mirrored: the 2D outline turns the way the 3D one does seen against the normal
        area2d = 0.5 * np.sum(
            outline[:, 0] * np.roll(outline[:, 1], -1) - outline[:, 1] * np.roll(outline[:, 0], -1)
        )
        p = np.vstack([b.edge, b.lower[::-1]])
        area3d = 0.5 * np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0) @ b.normal
        assert np.sign(area2d) == np.sign(area3d)
        assert b.area == pytest.approx(abs(area2d), rel=1e-12)


def test_a_polyline_without_its_plane_is_fitted_and_its_planarity_measured():
    v, faces, u_lines, _ = _grid(6, 3, height=_vault)
    v = v.copy()
    line = u_lines[1]
    v[line[2], 1] += 0.01  # one vertex off the plane y = 1
    beams = build_beams(v, faces, _specs(v, [line], "U"), height=0.2)
    b = beams[0]
    diameter = np.linalg.norm(np.ptp(v[line], axis=0))
    assert 0.001 / diameter < b.planarity < 0.01 / diameter
    assert np.abs(b.strip_points @ b.normal - b.offset).max() < 1e-12


def test_planar_polylines_skips_those_without_a_plane_and_fitted_ones_above_the_limit():
    v, _, u_lines, v_lines = _grid(4, 3)
    n = np.array([0.0, 1.0, 0.0])
    specs = [
        PolylineSpec("U", 0, u_lines[0], normal=n, offset=0.0),
        PolylineSpec("U", 1, u_lines[1], normal=n, offset=1.0, delta_P=5e-4),
        PolylineSpec("U", 2, u_lines[2], normal=n, offset=2.0, delta_P=5e-3),
        PolylineSpec("V", 0, v_lines[0]),
    ]
    beams, skipped = planar_polylines(specs)
    assert [b.name for b in beams] == ["U0", "U1"]
    assert skipped == ["U2", "V0"]


def test_panels_of_a_planar_quad_mesh_flatten_exactly_with_a_pentagon_among_them():
    # a translational surface z = f(x) + g(y) has planar quads on the grid
    v, faces, _, _ = _grid(5, 4, height=lambda x, y: 0.1 * x**2 + 0.05 * y**3)
    v = np.vstack([v, [[4.5, 1.5, v[9, 2]]]])
    # replace the quad 3 (corners 3, 4, 9, 8) by a pentagon 3, 4, 20, 9, 8 (20 on its plane)
    n = np.cross(v[4] - v[3], v[8] - v[3])
    n /= np.linalg.norm(n)
    p20 = 0.5 * (v[4] + v[9]) + 0.3 * np.cross(n, v[9] - v[4])
    v[20] = p20
    faces = list(faces)
    faces[3] = np.array([3, 4, 20, 9, 8])
    edge_beams = {(3, 4): ["U0"], (8, 9): ["U1"], (3, 8): ["V3"]}
    panels = build_panels(v, faces, edge_beams=edge_beams)
    assert len(panels) == len(faces)
    for p in panels:
        len2d = np.linalg.norm(np.roll(p.outline_2d, -1, axis=0) - p.outline_2d, axis=1)
        if p.delta_f is not None and p.delta_f <= 1e-6 or len(p.vertices) == 5:
            np.testing.assert_allclose(len2d, p.edge_lengths, atol=1e-6)
    pent = panels[3]
    assert len(pent.vertices) == 5 and pent.delta_f is None
    assert set(pent.beams) == {"U0", "U1", "V3"}
    assert pent.planarity < 0.05  # p20 is near, not on, the plane of 4, 9 and 3
    flat = panels[0]
    assert flat.delta_f < 1e-12 and flat.planarity < 1e-12
    # the area of a planar quad: the shoelace of its outline equals half the cross of diagonals
    c = flat.corners_3d
    assert flat.area == pytest.approx(0.5 * np.linalg.norm(np.cross(c[2] - c[0], c[3] - c[1])))


def test_nodes_of_a_flat_square_grid_are_three_types_with_right_angles_and_no_torsion():
    v, faces, u_lines, v_lines = _grid(6, 5)
    specs = _specs(v, u_lines, "U", plane_normal=lambda k: (0.0, 1.0, 0.0))
    specs += _specs(v, v_lines, "V", plane_normal=lambda k: (1.0, 0.0, 0.0))
    s = build_structure(v, faces, specs, height=0.2)
    assert len(s.nodes) == 30  # every vertex is on a U and a V beam
    for node in s.nodes:
        assert node.angles_deg == pytest.approx([90.0])
        assert node.plane_angles_deg == pytest.approx([90.0])
        assert node.torsion_deg == pytest.approx([0.0, 0.0], abs=1e-9)
    summary = s.summary()
    # interior (valence 4), edge (3) and corner (2) nodes
    assert summary["counts"]["node_types"] == 3
    counts = sorted(t["count"] for t in summary["node_types"])
    assert counts == [4, 12, 14]
    assert summary["counts"]["beams_by_family"] == {"U": 5, "V": 6}
    assert summary["longest_beam"]["length"] == pytest.approx(5.0)


def test_node_angles_of_a_sheared_grid_and_the_torsion_of_tilted_planes():
    v, faces, u_lines, v_lines = _grid(5, 5, shear=np.tan(np.radians(30)))
    sv = np.array([np.tan(np.radians(30)), 1.0, 0.0])
    nv = np.cross(sv, [0.0, 0.0, 1.0])
    tilt = np.radians(10)
    nu = np.array([0.0, np.cos(tilt), np.sin(tilt)])  # U planes hold the x axis, tilted 10°
    specs = _specs(v, u_lines, "U", plane_normal=lambda k: nu)
    specs += _specs(v, v_lines, "V", plane_normal=lambda k: nv)
    s = build_structure(v, faces, specs, height=0.2)
    inner = [n for n in s.nodes if n.valence == 4]
    for node in inner:
        assert node.angles_deg[0] == pytest.approx(60.0, abs=1e-9)
        assert node.torsion_deg == pytest.approx([10.0, 0.0], abs=1e-9)


def test_node_types_merge_within_the_tolerance_and_split_beyond_it():
    v, faces, u_lines, v_lines = _grid(6, 6)
    rng = np.random.default_rng(3)
    v = v.copy()
    # jitter the interior in z so angles wander by less than 0.1°
    inner = (v[:, 0] > 0) & (v[:, 0] < 5) & (v[:, 1] > 0) & (v[:, 1] < 5)
    v[inner, 2] += rng.uniform(-1e-3, 1e-3, inner.sum())
    # the jitter is in z: the vertices stay in their vertical planes
    specs = _specs(v, u_lines, "U", plane_normal=lambda k: (0.0, 1.0, 0.0))
    specs += _specs(v, v_lines, "V", plane_normal=lambda k: (1.0, 0.0, 0.0))
    s = build_structure(v, faces, specs, height=0.2)
    assert s.summary()["counts"]["node_types"] == 3
    s_fine = build_structure(v, faces, specs, height=0.2, node_tolerance_deg=1e-4)
    assert s_fine.summary()["counts"]["node_types"] > 10
    assert (node_types(s.nodes, tolerance_deg=0.5) >= 0).all()


def test_bad_geometry_is_refused_with_its_place():
    v, faces, u_lines, _ = _grid(3, 3)
    with pytest.raises(InputError, match="beam height"):
        build_beams(v, faces, _specs(v, u_lines, "U"), height=0.0)
    with pytest.raises(InputError, match="face 0"):
        build_structure(v, [np.array([0, 1, 99])], [], height=1.0)
    with pytest.raises(InputError, match="polyline U0"):
        build_beams(v, faces, [PolylineSpec("U", 0, np.array([0, 50]))], height=1.0)
