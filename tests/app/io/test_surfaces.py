"""Loading and saving reference surfaces; the shipped example roofs."""

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components

from app.io.surfaces import SURFACE_EXTENSIONS, load_surface, save_surface
from resources import EXAMPLE_CURVATURE, EXAMPLES, example_path
from solver.core.errors import InputError
from solver.core.surface import TriangleSurface
from solver.pq.curvature import jet_fit_curvature

# a unit square split into a quad and two triangles, z = x y (a small open patch)
SQUARE_VERTICES = np.array(
    [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 1], [2, 1, 2]], dtype=float
)


def write(path, text):
    path.write_text(text, encoding="ascii")
    return path


def small_surface():
    v = SQUARE_VERTICES
    f = np.array([[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]])
    return TriangleSurface(v, f, name="small")


def total_area(s):
    return s.face_areas.sum()


# ------------------------------------------------------------------ formats
def test_obj_with_polygons_texture_indices_negative_indices_and_comments(tmp_path):
    text = """# a comment
o roof
v 0 0 0
v 1 0 0
v 2 0 0
v 0 1 0
v 1 1 1
v 2 1 2
v 9 9 9
vt 0 0
vn 0 0 1
f 1/1/1 2/1/1 5/1/1 4/1/1
f -6 -5 -2
f 2 6 5
"""
    s = load_surface(write(tmp_path / "roof.obj", text))
    assert s.name == "roof.obj"
    assert s.n_faces == 4  # quad -> 2, two triangles
    assert s.n_vertices == 6  # the unused vertex 9 9 9 is dropped
    np.testing.assert_array_equal(s.vertices, SQUARE_VERTICES)
    assert total_area(s) == pytest.approx(total_area(small_surface()))
    assert (s.face_normals[:, 2] > 0).all()


def test_off_with_quads_colours_and_counts_on_their_own_line(tmp_path):
    text = """OFF
# counts follow
6 3 0
0 0 0
1 0 0
2 0 0
0 1 0
1 1 1
2 1 2
4 0 1 4 3  255 0 0
3 1 2 5
3 1 5 4
"""
    s = load_surface(write(tmp_path / "roof.off", text))
    assert s.n_faces == 4 and s.n_vertices == 6
    np.testing.assert_array_equal(s.vertices, SQUARE_VERTICES)
    assert total_area(s) == pytest.approx(total_area(small_surface()))


def test_ascii_ply_with_a_quad(tmp_path):
    lines = [
        "ply",
        "format ascii 1.0",
        "element vertex 6",
        "property float x",
        "property float y",
        "property float z",
        "element face 3",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    lines += [" ".join(map(str, p)) for p in SQUARE_VERTICES]
    lines += ["4 0 1 4 3", "3 1 2 5", "3 1 5 4"]
    s = load_surface(write(tmp_path / "roof.ply", "\n".join(lines) + "\n"))
    assert s.n_faces == 4
    np.testing.assert_allclose(s.vertices, SQUARE_VERTICES)


def test_ascii_stl_merges_repeated_vertices(tmp_path):
    ref = small_surface()
    facets = []
    for tri in ref.faces:
        n = np.cross(*(ref.vertices[tri[1:]] - ref.vertices[tri[0]]))
        facets.append(f"facet normal {n[0]} {n[1]} {n[2]}\n outer loop")
        facets += [f"  vertex {x} {y} {z}" for x, y, z in ref.vertices[tri]]
        facets.append(" endloop\nendfacet")
    text = "solid roof\n" + "\n".join(facets) + "\nendsolid roof\n"
    s = load_surface(write(tmp_path / "roof.stl", text))
    assert s.n_vertices == 6  # 12 corners merged into 6 vertices
    assert s.n_faces == 4 and len(s.boundary_loops) == 1
    np.testing.assert_array_equal(s.vertices[s.faces], ref.vertices[ref.faces])
    np.testing.assert_array_equal(s.vertices[:3], ref.vertices[ref.faces[0]])  # first seen first


def test_legacy_vtk_polydata(tmp_path):
    text = "# vtk DataFile Version 3.0\nroof\nASCII\nDATASET POLYDATA\nPOINTS 6 float\n"
    text += "\n".join(" ".join(map(str, p)) for p in SQUARE_VERTICES)
    text += "\nPOLYGONS 3 13\n4 0 1 4 3\n3 1 2 5\n3 1 5 4\n"
    s = load_surface(write(tmp_path / "roof.vtk", text))
    assert s.n_faces == 4
    np.testing.assert_allclose(s.vertices, SQUARE_VERTICES)


@pytest.mark.parametrize("ext", SURFACE_EXTENSIONS)
def test_save_and_load_round_trip(tmp_path, ext):
    ref = load_surface(example_path("saddle"))
    path = tmp_path / f"saddle{ext}"
    save_surface(path, ref)
    s = load_surface(path)
    assert s.n_faces == ref.n_faces and s.n_vertices == ref.n_vertices
    atol = 1e-5 if ext in (".stl", ".ply") else 0.0  # float32 formats
    np.testing.assert_allclose(s.vertices[s.faces], ref.vertices[ref.faces], atol=atol)
    if ext != ".stl":  # STL stores triangle corners; merging renumbers the vertices
        np.testing.assert_array_equal(s.faces, ref.faces)
    assert not list(tmp_path.glob(".tmp-*"))


def test_save_refuses_unknown_extension(tmp_path):
    with pytest.raises(InputError, match=r"roof\.dxf: unknown surface format"):
        save_surface(tmp_path / "roof.dxf", small_surface())


# ------------------------------------------------------------------ errors
def test_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"nothere\.obj: no such file"):
        load_surface(tmp_path / "nothere.obj")


def test_unknown_extension(tmp_path):
    path = write(tmp_path / "roof.dxf", "0\nSECTION\n")
    with pytest.raises(InputError, match=r"roof\.dxf: unknown surface format '\.dxf'.*\.obj"):
        load_surface(path)


@pytest.mark.parametrize(
    "name, content, pattern",
    [
        ("bad.obj", "v 0 0 zero\nf 1 2 3\n", r"bad\.obj: cannot read the OBJ file"),
        ("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", r"bad\.obj: .*line 4"),
        ("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", r"bad\.obj: .*index 0"),
        ("bad.obj", b"\xff\xfe\x00garbage", r"bad\.obj: .*not a text file"),
        ("bad.off", "NOT AN OFF\n", r"bad\.off: .*not an OFF file"),
        ("bad.off", "OFF\n4 2 0\n0 0 0\n", r"bad\.off: .*shorter"),
        ("bad.ply", "garbage\n1 2 3\n", r"bad\.ply: cannot read the PLY file"),
        ("bad.stl", b"\x00\x01garbage", r"bad\.stl: cannot read the STL file"),
        ("bad.vtk", "nonsense\n", r"bad\.vtk: cannot read the VTK file"),
        ("bad.vtp", "<VTKFile nonsense", r"bad\.vtp: cannot read the VTP file"),
    ],
)
def test_garbled_files(tmp_path, name, content, pattern):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="ascii")
    with pytest.raises(InputError, match=pattern):
        load_surface(path)


def test_file_without_faces(tmp_path):
    with pytest.raises(InputError, match=r"points\.obj: the file has no faces"):
        load_surface(write(tmp_path / "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"))
    lines = [
        "ply",
        "format ascii 1.0",
        "element vertex 3",
        "property float x",
        "property float y",
        "property float z",
        "end_header",
        "0 0 0",
        "1 0 0",
        "0 1 0",
    ]
    with pytest.raises(InputError, match=r"points\.ply: .*no faces"):
        load_surface(write(tmp_path / "points.ply", "\n".join(lines) + "\n"))


@pytest.mark.parametrize(
    "faces, pattern",
    [
        ("f 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n", r"tet\.obj: the surface is closed"),
        ("f 1 2 3\nf 1 2 4\nf 2 1 5\n", r"tet\.obj: non-manifold edge between vertices 0 and 1"),
        ("f 1 2 3\nf 1 3 2\n", r"tet\.obj: faces 0 and 1 are duplicates"),
        ("f 1 2 3\nf 1 3 9\n", r"tet\.obj: face 1 refers to vertex 8"),
        ("f 1 2 3 4 5\nf 1 2\n", r"tet\.obj: .*polygon 1 has 2 vertices"),
    ],
)
def test_validation_errors_name_the_file(tmp_path, faces, pattern):
    verts = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 1 1 1\n"
    with pytest.raises(InputError, match=pattern):
        load_surface(write(tmp_path / "tet.obj", verts + faces))


def test_directory_is_not_a_file(tmp_path):
    (tmp_path / "dir.obj").mkdir()
    with pytest.raises(InputError, match=r"dir\.obj: not a file"):
        load_surface(tmp_path / "dir.obj")


# ------------------------------------------------------------------ examples
def test_unknown_example_lists_the_known_ones():
    with pytest.raises(InputError, match=r"unknown example 'tower'.*dome.*lilium.*saddle"):
        example_path("tower")


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_example_loads_and_has_its_curvature_sign(name):
    surface = load_surface(example_path(name))
    assert 4000 <= surface.n_faces <= 10000
    extent = surface.vertices.max(0) - surface.vertices.min(0)
    assert 20.0 <= max(extent[:2]) <= 40.0
    # an open disk: one boundary loop, Euler characteristic 1, normals up
    assert len(surface.boundary_loops) == 1
    assert surface.n_vertices - len(surface.edges) + surface.n_faces == 1
    assert (surface.face_normals[:, 2] > 0).all()
    curvature = jet_fit_curvature(surface, degree=3)
    k = curvature.gaussian
    claim = EXAMPLE_CURVATURE[name]
    if claim == "positive":
        assert (k > 0).mean() > 0.99
    elif claim == "negative":
        assert (k < 0).mean() > 0.99
    else:
        assert claim == "mixed"
        assert (k > 0).mean() > 0.2 and (k < 0).mean() > 0.2
    if name == "lilium":
        # several elliptic islands in a hyperbolic sea: complicated asymptotic curves
        positive = k > 0
        adjacency = surface.face_adjacency[positive][:, positive]
        islands, labels = connected_components(adjacency, directed=False)
        big = np.bincount(labels) > 50
        assert big.sum() >= 3


def test_examples_match_their_script():
    from resources.make_examples import HEIGHTS, build_example

    for name in EXAMPLES:
        built = build_example(name)
        shipped = load_surface(example_path(name))
        np.testing.assert_array_equal(shipped.faces, built.faces)
        np.testing.assert_allclose(shipped.vertices, built.vertices, atol=1e-6)
        # the mesh samples its smooth height field
        x, y, z = shipped.vertices.T
        np.testing.assert_allclose(z, HEIGHTS[name](x, y), atol=2e-6)
