"""TriangleSurface: validation, cached geometry, neighbourhoods, closest points."""

import numpy as np
import pytest
from scipy.sparse.csgraph import shortest_path

from solver.core.errors import InputError
from solver.core.surface import TriangleSurface, fan_triangulate, fan_triangulate_flat


def grid(nx=6, ny=5, height=None, *, size=1.0):
    """A triangulated (nx x ny)-vertex grid over [0, size]^2, normals up."""
    x, y = np.meshgrid(np.linspace(0, size, nx), np.linspace(0, size, ny), indexing="ij")
    z = np.zeros_like(x) if height is None else height(x, y)
    vertices = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    idx = np.arange(nx * ny).reshape(nx, ny)
    quads = np.stack(
        [idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()],
        axis=1,
    )
    return vertices, fan_triangulate(quads)


def signed_area_xy(points):
    x, y = points[:, 0], points[:, 1]
    return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)


# ------------------------------------------------------------------ geometry
def test_flat_grid_geometry():
    v, f = grid(6, 5, size=2.0)
    s = TriangleSurface(v, f, name="grid")
    assert s.vertices.dtype == np.float64 and s.faces.dtype == np.int64
    assert s.n_faces == 2 * 5 * 4
    np.testing.assert_allclose(s.face_normals, np.tile([0.0, 0.0, 1.0], (s.n_faces, 1)))
    np.testing.assert_allclose(s.vertex_normals, np.tile([0.0, 0.0, 1.0], (s.n_vertices, 1)))
    assert s.area == pytest.approx(4.0)
    np.testing.assert_allclose(s.centroid, [1.0, 1.0, 0.0], atol=1e-14)
    assert s.bbox_diagonal == pytest.approx(np.sqrt(8.0))
    np.testing.assert_allclose(s.barycenters, v[f].mean(axis=1))
    # Euler characteristic of a disk
    assert s.n_vertices - len(s.edges) + s.n_faces == 1
    assert s.n_components == 1


def test_arrays_are_read_only():
    s = TriangleSurface(*grid())
    for a in (s.vertices, s.faces, s.face_normals, s.barycenters, s.edges):
        with pytest.raises(ValueError):
            a[0] = 0


def test_centroid_is_area_weighted():
    # one big and one small triangle: the centroid is the area-weighted barycentre
    v = np.array([[0, 0, 0], [4, 0, 0], [0, 4, 0], [3, 3, 0.0]])
    f = np.array([[0, 1, 2], [1, 3, 2]])
    s = TriangleSurface(v, f)
    expected = (s.barycenters * s.face_areas[:, None]).sum(0) / s.face_areas.sum()
    np.testing.assert_allclose(s.centroid, expected)
    assert s.face_areas[0] != pytest.approx(s.face_areas[1])
    assert not np.allclose(s.centroid, s.barycenters.mean(0))


def test_boundary_loop_of_grid_is_ordered_counter_clockwise():
    v, f = grid(7, 4)
    s = TriangleSurface(v, f)
    (loop,) = s.boundary_loops
    assert loop.size == 2 * (7 - 1) + 2 * (4 - 1)
    assert set(loop.tolist()) == set(np.flatnonzero(s.boundary_vertex_mask).tolist())
    # consecutive loop vertices are boundary edges
    boundary_edges = {tuple(e) for e in s.edges[s.boundary_edge_mask].tolist()}
    for a, b in zip(loop, np.roll(loop, -1), strict=True):
        assert (min(a, b), max(a, b)) in boundary_edges
    assert signed_area_xy(s.vertices[loop]) > 0  # normals up: counter-clockwise from above
    loop_flipped = s.flipped().boundary_loops[0]
    assert signed_area_xy(s.vertices[loop_flipped]) < 0
    np.testing.assert_allclose(s.flipped().face_normals, -s.face_normals)


def test_annulus_has_two_loops_outer_first():
    v, f = grid(7, 7)
    centre = [(i, j) for i in (2, 3) for j in (2, 3)]
    ij = np.stack(np.unravel_index(np.arange(49), (7, 7)), 1)
    # remove the faces touching the central 2x2 cells
    bary_ij = ij[f].mean(axis=1)
    keep = ~np.any([(np.abs(bary_ij - np.array(c) - 0.5) < 0.5).all(1) for c in centre], axis=0)
    s = TriangleSurface(v, f[keep])
    assert len(s.boundary_loops) == 2
    outer, inner = s.boundary_loops
    assert outer.size == 24 and inner.size == 8
    assert signed_area_xy(s.vertices[outer]) > 0 > signed_area_xy(s.vertices[inner])


def test_unreferenced_vertices_are_dropped():
    v, f = grid(4, 4)
    v_extra = np.vstack([[[9.0, 9.0, np.nan]], v, [[5.0, 5.0, 5.0]]])
    s = TriangleSurface(v_extra, f + 1)
    assert s.n_vertices == v.shape[0]
    np.testing.assert_array_equal(s.source_vertex_index, np.arange(1, v.shape[0] + 1))
    np.testing.assert_array_equal(s.vertices, v)
    np.testing.assert_array_equal(s.faces, f)


# ------------------------------------------------------------------ validation errors
def tetrahedron():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    f = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    return v, f


@pytest.mark.parametrize(
    "make, pattern",
    [
        (
            lambda v, f: (np.where(np.arange(v.size).reshape(v.shape) == 7, np.inf, v), f),
            r"non-finite.*vertex 2",
        ),
        (lambda v, f: (v, f[:0]), r"no faces"),
        (lambda v, f: (v, np.vstack([f, [[0, 1, 99]]])), r"face 30 refers to vertex 99"),
        (lambda v, f: (v, np.vstack([f, [[0, 0, 1]]])), r"face 30 repeats a vertex"),
        (lambda v, f: (v, f[:, :2]), r"shape \(m, 3\)"),
        (lambda v, f: (v[:, :2], f), r"shape \(n, 3\)"),
        (lambda v, f: (v, np.vstack([f, f[3:4]])), r"faces 3 and 30 are duplicates"),
        (lambda v, f: (v, np.vstack([f[:-1], f[-1:, ::-1]])), r"not consistently oriented"),
        (lambda v, f: (v, f + 0.5), r"non-integer"),
    ],
)
def test_invalid_arrays_are_refused_with_location(make, pattern):
    v, f = grid(4, 6)
    assert f.shape[0] == 30
    with pytest.raises(InputError, match=pattern):
        TriangleSurface(*make(v, f), name="roof")


def test_error_message_names_the_surface():
    v, f = grid()
    with pytest.raises(InputError, match=r"^roof\.obj: "):
        TriangleSurface(v, f[:0], name="roof.obj")


def test_zero_area_triangle_is_refused():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0.0]])
    f = np.array([[0, 1, 2], [0, 3, 1]])  # the second is collinear, flat
    with pytest.raises(InputError, match=r"zero area.*face 1"):
        TriangleSurface(v, f)


def test_non_manifold_edge_is_refused():
    v = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1.0]])
    f = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])  # edge 0-1 carries three faces
    with pytest.raises(InputError, match=r"non-manifold edge between vertices 0 and 1.*3 faces"):
        TriangleSurface(v, f)


def test_non_manifold_vertex_is_refused():
    # a bow tie: two triangles touching at vertex 2 only
    v = np.array([[0, 0, 0], [1, 0, 0], [0.5, 0.5, 0], [0, 1, 0], [1, 1, 0.0]])
    f = np.array([[0, 1, 2], [2, 4, 3]])
    with pytest.raises(InputError, match=r"non-manifold vertex 2.*2 separate fans"):
        TriangleSurface(v, f)


def test_non_manifold_vertex_reports_the_callers_index():
    v = np.array([[7, 7, 7], [0, 0, 0], [1, 0, 0], [0.5, 0.5, 0], [0, 1, 0], [1, 1, 0.0]])
    f = np.array([[1, 2, 3], [3, 5, 4]])
    with pytest.raises(InputError, match=r"non-manifold vertex 3"):
        TriangleSurface(v, f)


def test_closed_surface_is_refused():
    with pytest.raises(InputError, match=r"closed"):
        TriangleSurface(*tetrahedron())


def test_closed_component_beside_an_open_one_is_refused():
    v1, f1 = grid(3, 3)
    v2, f2 = tetrahedron()
    v = np.vstack([v1, v2 + 5.0])
    f = np.vstack([f1, f2 + v1.shape[0]])
    with pytest.raises(InputError, match=rf"component containing face {f1.shape[0]} is closed"):
        TriangleSurface(v, f)


def test_tetrahedron_with_a_hole_is_accepted():
    v, f = tetrahedron()
    s = TriangleSurface(v, f[:3])
    assert len(s.boundary_loops) == 1 and s.boundary_loops[0].size == 3


# ------------------------------------------------------------------ neighbourhoods
def test_k_rings_match_graph_distances():
    v, f = grid(9, 8)
    s = TriangleSurface(v, f)
    dist = shortest_path(s.vertex_adjacency.astype(float), unweighted=True)
    for k in (0, 1, 2, 3):
        ring = s.k_ring(k).toarray()
        np.testing.assert_array_equal(ring, dist <= k)
    # an interior vertex of this triangulation has 6 neighbours and 18 within two rings
    centre = 4 * 8 + 4
    assert s.k_ring(1)[[centre], :].sum() == 7
    assert s.k_ring(2)[[centre], :].sum() == 19


def test_face_rings_are_unions_of_corner_rings():
    v, f = grid(7, 7)
    s = TriangleSurface(v, f)
    np.testing.assert_array_equal(s.face_k_ring(0).toarray(), s.vertex_face_adjacency.toarray().T)
    ring2 = s.k_ring(2).toarray()
    expected = ring2[f[:, 0]] | ring2[f[:, 1]] | ring2[f[:, 2]]
    np.testing.assert_array_equal(s.face_k_ring(2).toarray(), expected)


def test_edge_and_face_adjacency():
    v, f = grid(5, 5)
    s = TriangleSurface(v, f)
    # interior edges have two faces, each sharing the edge's two vertices
    two = s.edge_faces[:, 1] >= 0
    assert (two == ~s.boundary_edge_mask).all()
    for (a, b), (f0, f1) in zip(s.edges[two], s.edge_faces[two], strict=True):
        assert {a, b} <= set(f[f0]) and {a, b} <= set(f[f1])
    assert s.face_adjacency.sum() == 2 * int(two.sum())
    np.testing.assert_allclose(
        s.edge_lengths, np.linalg.norm(v[s.edges[:, 0]] - v[s.edges[:, 1]], axis=1)
    )


# ------------------------------------------------------------------ closest points
def test_closest_points_on_a_plane(rng):
    v, f = grid(6, 6, size=3.0)
    s = TriangleSurface(v, f)
    q = np.column_stack([rng.uniform(0.1, 2.9, (50, 2)), rng.uniform(-2, 2, 50)])
    closest, face, normal = s.closest_points(q)
    np.testing.assert_allclose(closest, np.column_stack([q[:, :2], np.zeros(50)]), atol=1e-12)
    np.testing.assert_allclose(normal, np.tile([0.0, 0.0, 1.0], (50, 1)))
    bary = s.barycentric_coordinates(closest, face)
    assert (bary > -1e-12).all() and np.allclose(bary.sum(1), 1.0)
    # outside the patch: the nearest boundary point
    closest, _, _ = s.closest_points([[4.0, 1.5, 1.0]])
    np.testing.assert_allclose(closest[0], [3.0, 1.5, 0.0], atol=1e-12)


def test_smooth_normals_are_closer_to_the_sphere_normal(rng):
    radius = 2.0

    def cap(x, y):
        return np.sqrt(radius**2 - (x - 0.5) ** 2 - (y - 0.5) ** 2)

    s = TriangleSurface(*grid(7, 7, cap))
    dirs = np.column_stack([rng.normal(scale=0.08, size=(200, 2)), np.ones(200)])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    q = np.array([0.5, 0.5, 0.0]) + rng.uniform(0.5, 1.5, (200, 1)) * radius * dirs
    closest, face, n_face = s.closest_points(q)
    # away from the boundary, where vertex normals are one-sided
    inside = ~s.boundary_vertex_mask[s.faces[face]].any(axis=1)
    assert inside.sum() > 100
    q, closest, face, n_face = q[inside], closest[inside], face[inside], n_face[inside]
    _, face2, n_smooth = s.closest_points(q, smooth_normals=True)
    np.testing.assert_array_equal(face, face2)
    exact = closest - [0.5, 0.5, 0.0]
    exact /= np.linalg.norm(exact, axis=1, keepdims=True)
    err_face = np.linalg.norm(n_face - exact, axis=1)
    err_smooth = np.linalg.norm(n_smooth - exact, axis=1)
    np.testing.assert_allclose(np.linalg.norm(n_smooth, axis=1), 1.0)
    assert err_smooth.mean() < 0.5 * err_face.mean()
    # the closest point is no farther than any vertex
    d = np.linalg.norm(q - closest, axis=1)
    d_vertices = np.linalg.norm(q[:, None, :] - s.vertices[None], axis=2).min(1)
    assert (d <= d_vertices + 1e-12).all()


def test_closest_points_refuses_non_finite_queries():
    s = TriangleSurface(*grid())
    with pytest.raises(InputError, match="query point 1"):
        s.closest_points([[0, 0, 0], [np.nan, 0, 0]])


# ------------------------------------------------------------------ triangulation
def test_fan_triangulate_mixed_polygons_keeps_area_and_orientation():
    hexagon = [(np.cos(a), np.sin(a), 0.0) for a in np.linspace(0, 2 * np.pi, 6, endpoint=False)]
    v = np.array(hexagon + [(3, 0, 0), (4, 0, 0), (4, 1, 0), (3, 1, 0), (5, 0, 0)])
    polygons = [[0, 1, 2, 3, 4, 5], [6, 7, 8, 9], [7, 10, 8]]
    tris = fan_triangulate(polygons)
    assert tris.shape == (4 + 2 + 1, 3) and tris.dtype == np.int64
    cross = np.cross(v[tris[:, 1]] - v[tris[:, 0]], v[tris[:, 2]] - v[tris[:, 0]])
    assert (cross[:, 2] > 0).all()  # all polygons were counter-clockwise
    area_hexagon = 1.5 * np.sqrt(3)
    assert 0.5 * cross[:4, 2].sum() == pytest.approx(area_hexagon)
    tris2, source = fan_triangulate_flat(np.concatenate(polygons), np.array([0, 6, 10, 13]))
    np.testing.assert_array_equal(tris, tris2)
    np.testing.assert_array_equal(source, [0, 0, 0, 0, 1, 1, 2])


def test_fan_triangulate_refuses_short_polygons():
    with pytest.raises(InputError, match="polygon 1 has 2 vertices"):
        fan_triangulate([[0, 1, 2], [3, 4]])


def test_a_surface_pickles_after_distance_queries():
    import pickle

    x, y = np.meshgrid(np.linspace(-1, 1, 6), np.linspace(-1, 1, 5), indexing="ij")
    vertices = np.stack([x.ravel(), y.ravel(), (x**2 - y**2).ravel()], axis=1)
    idx = np.arange(30).reshape(6, 5)
    a, b, c, d = (
        idx[:-1, :-1].ravel(),
        idx[1:, :-1].ravel(),
        idx[1:, 1:].ravel(),
        idx[:-1, 1:].ravel(),
    )
    surface = TriangleSurface(
        vertices, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    )
    query = np.array([[0.1, 0.2, 1.0], [-0.5, 0.4, -1.0]])
    before = surface.closest_points(query)
    again = pickle.loads(pickle.dumps(surface))  # the cached AABB tree stays behind
    after = again.closest_points(query)
    for x0, x1 in zip(before, after, strict=True):
        assert np.array_equal(x0, x1)
