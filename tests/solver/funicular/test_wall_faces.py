"""The wall panels of a P+PQ+F mesh cut to its walls made triangles (solver.funicular.walls)."""

import numpy as np
import pytest

from solver.core.mesh import Polyline, PolylineFamily, QuadMesh
from solver.core.problem import PlaneConstraint
from solver.core.surface import TriangleSurface
from solver.funicular.walls import (
    merge_coincident,
    merge_folded_rim,
    split_wall_faces,
    turned_over,
    unfold_rim,
)
from solver.pq.outline import design_outline
from tests.solver.meshes import grid


def _strip():
    """Two quads and a pentagon in a row, the top row of points on a wall (y = 1) but for
    the pentagon's corner cut: vertices 0-3 at y = 0, 4-6 on the wall, 7 and 8 where a
    slanted wall cuts the last cell."""
    v = np.array(
        [
            [0, 0, 0],
            [1, 0, 0],
            [2, 0, 0],
            [3, 0, 0],
            [0, 1, 0],
            [1, 1, 0],
            [2, 1, 0],
            [3, 0.6, 0],
            [2.6, 1, 0],
        ],
        float,
    )
    quads = [[0, 1, 5, 4], [1, 2, 6, 5]]
    pentagon = [2, 3, 7, 8, 6]
    wall = np.zeros(len(v), bool)
    wall[[4, 5, 6, 7, 8]] = True
    lines = lambda name, runs: PolylineFamily(  # noqa: E731
        name, tuple(Polyline(np.array(r), index=k) for k, r in enumerate(runs))
    )
    families = (lines("U", [[0, 1, 2, 3, 7], [4, 5, 6, 8]]), lines("V", [[0, 4], [1, 5], [2, 6]]))
    return QuadMesh(v, quads, polygons=[pentagon], families=families), wall


def test_every_face_at_the_walls_becomes_triangles_of_its_own_area():
    mesh, wall = _strip()
    out, struts = split_wall_faces(mesh, wall)
    assert out.n_faces == 0 and all(len(p) == 3 for p in out.polygons)
    # two triangles per quad, three for the pentagon; one new edge per extra triangle
    assert len(out.polygons) == 7 and struts.size == 4
    assert np.allclose(out.vertices, mesh.vertices)
    for new_family, old_family in zip(out.families, mesh.families, strict=True):
        assert [list(p.vertices) for p in new_family.polylines] == [
            list(p.vertices) for p in old_family.polylines
        ]
    xy = out.vertices[:, :2]

    def area(face):
        p = xy[face]
        return 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])

    areas = np.array([area(p) for p in out.polygons])
    assert (areas > 0).all()  # turning as the faces did
    assert np.isclose(areas.sum(), sum(area(f) for f in mesh.face_lists()))
    # every new edge runs from the wall into the mesh, and is new
    new = out.edges[struts]
    assert (wall[new].sum(axis=1) == 1).all()
    old = {tuple(e) for e in np.sort(mesh.edges, axis=1)}
    assert not any(tuple(e) in old for e in np.sort(new, axis=1))
    # no triangle has two wall points and a wall-to-wall edge it did not have before
    for tri in out.polygons:
        for a, b in zip(tri, np.roll(tri, -1), strict=True):
            if wall[a] and wall[b]:
                assert tuple(sorted((int(a), int(b)))) in old


def test_faces_off_the_walls_are_kept():
    mesh, _ = _strip()
    out, struts = split_wall_faces(mesh, np.zeros(mesh.n_vertices, bool))
    assert out is mesh and struts.size == 0


def test_a_panel_that_folds_back_in_plan_is_found():
    """``turned_over`` counts the faces whose top view turns against the others' (a wall
    triangle whose wall points slid past each other), quads and polygons, and says where."""
    flat = grid(4, 3)
    assert turned_over(flat)[0] == 0
    v = flat.vertices.copy()
    v[4, :2] = [-1.5, 1.0]  # an interior vertex pushed past the boundary: two quads fold
    n, where, area = turned_over(flat.with_vertices(v))
    assert (n, area) == (2, 0.25) and where[0] < 0.5
    mesh, wall = _strip()
    out, _ = split_wall_faces(mesh, wall)
    assert turned_over(out)[0] == 0
    w = out.vertices.copy()
    w[8, 0] = 1.5  # the wall point at x = 2.6 slid past its neighbour at x = 2
    n, where, area = turned_over(out.with_vertices(w))
    assert n == 1 and area == pytest.approx(0.25) and 1.5 < where[0] < 2.0


def test_wall_points_that_slid_past_each_other_are_put_back_in_order():
    """A wall point slid along the wall past its neighbour folds a wall triangle back;
    ``unfold_rim`` puts it back on the walls halfway between its rim neighbours, and nothing
    is turned over then.  A held point is not moved."""
    mesh, wall = _strip()
    out, _ = split_wall_faces(mesh, wall)
    design = TriangleSurface(out.vertices, out.triangulated())  # its outline: the walls
    outline = design_outline(design, edge_length=0.1)
    v = out.vertices.copy()
    v[8, 0] = 1.5  # the wall point at (2.6, 1) slid past its neighbour at (2, 1)
    folded = out.with_vertices(v)
    assert turned_over(folded)[0] == 1
    back = unfold_rim(folded, outline, fixed=None)
    assert back is not None and turned_over(folded.with_vertices(back))[0] == 0
    # between its rim neighbours (2, 1) and (3, 0.6), on a wall (here the top one, y = 1)
    assert 2.0 < back[8, 0] < 3.0 and back[8, 1] == pytest.approx(1.0)
    moved = np.flatnonzero(np.any(back != v, axis=1))
    assert set(moved.tolist()) <= {2, 6, 8}  # the folded triangle's rim points only
    assert unfold_rim(folded, outline, fixed=np.flatnonzero(out.boundary_vertex_mask)) is None


def test_wall_points_of_a_folded_wall_triangle_are_merged():
    """Two wall points that slid past each other (the triangle between them and a vertex
    inside turned over) become one: halfway between them on the wall, or where the held one
    is.  The triangle goes, the polylines and planes follow the new numbering, and the two
    edges into the mesh that became one carry the sum of their force densities."""
    mesh = grid(5, 4)  # 4 x 3 cells, its whole outline the walls
    out, _ = split_wall_faces(mesh, mesh.boundary_vertex_mask)
    design = TriangleSurface(out.vertices, out.triangulated())
    outline = design_outline(design, edge_length=0.1)
    assert any(sorted(p.tolist()) == [4, 8, 9] for p in out.polygons)  # (1,0) (2,0) | (2,1)
    v = out.vertices.copy()
    v[8, 0] = 0.7  # the wall point at (2, 0) slid past its neighbour at (1, 0)
    folded = out.with_vertices(v)
    assert turned_over(folded)[0] == 1
    forces = np.arange(1.0, folded.edges.shape[0] + 1.0)
    plane = PlaneConstraint(vertices=np.array([0, 4, 8, 12, 16]), orientation="vertical")
    m = merge_folded_rim(folded, (plane,), forces, outline, fixed=None)
    assert m is not None and m.merged == 1
    assert m.mesh.n_vertices == folded.n_vertices - 1
    assert m.index[4] == m.index[8] and np.unique(m.index).size == m.mesh.n_vertices
    assert turned_over(m.mesh)[0] == 0
    assert len(m.mesh.polygons) == len(folded.polygons) - 1
    np.testing.assert_allclose(m.mesh.vertices[m.index[4]], [0.85, 0.0, 0.0], atol=1e-12)
    # the V line that ended at the slid point now starts at the merged one
    v_lines = [pl.vertices.tolist() for pl in m.mesh.families[1].polylines]
    assert m.index[[8, 9, 10, 11]].tolist() in v_lines
    assert m.planes[0].vertices.tolist() == m.index[[0, 4, 12, 16]].tolist()
    # the edge from (2, 1) to the merged point carries both old edges' force densities
    e = {tuple(sorted(p)): k for k, p in enumerate(folded.edges.tolist())}
    e_new = {tuple(sorted(p)): k for k, p in enumerate(m.mesh.edges.tolist())}
    merged_edge = e_new[tuple(sorted((int(m.index[4]), int(m.index[9]))))]
    assert m.forces[merged_edge] == forces[e[(4, 9)]] + forces[e[(8, 9)]]
    assert m.forces.sum() == forces.sum() - forces[e[(4, 8)]]  # the rim edge between them went
    # a held point stays where it is and the other one goes to it
    held = merge_folded_rim(folded, (plane,), forces, outline, fixed=np.array([8]))
    assert held is not None
    np.testing.assert_allclose(held.mesh.vertices[held.index[8]], v[8])
    # nothing folded: nothing to merge
    assert merge_folded_rim(out, (plane,), forces, outline, fixed=None) is None


def test_a_vertex_that_ran_onto_a_wall_point_is_merged_into_it():
    """A vertex inside carried within a hair of a wall point (their edge 1e-9 long) is made
    one with it: the wall point keeps its place on the wall, the quad between them becomes a
    triangle, the polylines and planes follow; vertices inside that run together meet halfway;
    nothing short, nothing merged."""
    mesh = grid(5, 4)  # 4 x 3 cells of 1 m, its whole outline the walls
    design = TriangleSurface(mesh.vertices, mesh.triangulated())
    outline = design_outline(design, edge_length=0.1)
    plane = PlaneConstraint(vertices=np.array([4, 5, 6, 7]), orientation="vertical")
    v = mesh.vertices.copy()
    inner, wall = 5, 4  # (1, 1) and (1, 0)
    v[inner] = v[wall] + [1e-9, 1e-9, 0.0]
    ran = mesh.with_vertices(v)
    m = merge_coincident(ran, (plane,), outline, 1e-3)
    assert m is not None and m.merged == 1 and m.index[inner] == m.index[wall]
    assert m.mesh.n_vertices == mesh.n_vertices - 1
    np.testing.assert_allclose(m.mesh.vertices[m.index[wall]], mesh.vertices[wall], atol=1e-12)
    assert m.mesh.boundary_vertex_mask[m.index[wall]]
    # the two quads with both become triangles; the others are whole
    assert len(m.mesh.polygons) == 2 and all(len(p) == 3 for p in m.mesh.polygons)
    assert len(m.mesh.face_lists()) == len(mesh.face_lists())
    assert m.planes[0].vertices.tolist() == m.index[[4, 6, 7]].tolist()
    assert np.all(m.mesh.edge_lengths(m.mesh.vertices) > 0.5)
    # two vertices inside: halfway, not onto a wall
    v2 = mesh.vertices.copy()
    v2[6] = v2[5] + [2e-4, 0.0, 0.0]  # (1, 2) onto (1, 1)
    both = merge_coincident(mesh.with_vertices(v2), (plane,), outline, 1e-3)
    assert both is not None and both.index[5] == both.index[6]
    np.testing.assert_allclose(both.mesh.vertices[both.index[5]], [1.0001, 1.0, 0.0], atol=1e-12)
    assert merge_coincident(mesh, (plane,), outline, 1e-3) is None
