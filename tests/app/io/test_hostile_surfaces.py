"""Hostile surface files end in one InputError naming the file: no crash, no hang, no runaway
memory; PLY and STL files written by VTK read back exactly."""

import json
import os
import pathlib
import re
import struct
import subprocess
import sys

import numpy as np
import pytest
import pyvista as pv

from app.io import mesh_readers, surfaces, vtk_files
from app.io.mesh_readers import read_ply, read_stl
from app.io.surfaces import load_surface
from solver.core.errors import InputError

ROOT = pathlib.Path(__file__).resolve().parents[3]


# ------------------------------------------------------------------ making files
def wavy_grid(n=9, seed=0):
    """An n x n grid of points on a gentle wave, jittered, split into triangles."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 8.0, n)
    x, y = np.meshgrid(s, s, indexing="ij")
    x = x + rng.uniform(-0.1, 0.1, x.shape)
    y = y + rng.uniform(-0.1, 0.1, y.shape)
    vertices = np.column_stack([x.ravel(), y.ravel(), 0.3 * np.sin(x + y).ravel()])
    ij = np.arange(n * n).reshape(n, n)
    a, b, c, d = ij[:-1, :-1].ravel(), ij[1:, :-1].ravel(), ij[1:, 1:].ravel(), ij[:-1, 1:].ravel()
    triangles = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return vertices, triangles


def polydata(vertices, faces):
    cells = np.column_stack([np.full(len(faces), faces.shape[1]), faces]).ravel()
    return pv.PolyData(np.array(vertices), cells)


def ply_header(fmt, n_vertices, n_faces):
    return (
        f"ply\nformat {fmt} 1.0\nelement vertex {n_vertices}\nproperty float x\n"
        f"property float y\nproperty float z\nelement face {n_faces}\n"
        "property list uchar int vertex_indices\nend_header\n"
    ).encode()


def binary_ply(vertices, triangles):
    faces = np.zeros(len(triangles), np.dtype([("n", "u1"), ("idx", "<i4", (3,))]))
    faces["n"], faces["idx"] = 3, triangles
    return (
        ply_header("binary_little_endian", len(vertices), len(triangles))
        + vertices.astype("<f4").tobytes()
        + faces.tobytes()
    )


def ascii_ply(n_vertices, n_faces, vertex_lines, face_lines):
    body = "\n".join(vertex_lines + face_lines) + "\n"
    return ply_header("ascii", n_vertices, n_faces) + body.encode()


# a binary STL facet: normal, three corners, attribute byte count
STL_FACET = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])


def binary_stl(vertices, triangles, count=None):
    records = np.zeros(len(triangles), STL_FACET)
    records["corners"] = vertices[triangles]
    count = len(triangles) if count is None else count
    return b"\0" * 80 + struct.pack("<I", count) + records.tobytes()


SQUARE = ["0 0 0", "1 0 0", "1 1 0", "0 1 0"]

LEGACY_UNSTRUCTURED = """# vtk DataFile Version 3.0
a tetrahedron's faces, one pointing past the points
ASCII
DATASET UNSTRUCTURED_GRID
POINTS 4 float
0 0 0 1 0 0 0 1 0 0 0 1
CELLS 2 8
3 0 1 2
3 0 1 99999999
CELL_TYPES 2
5
5
"""

LEGACY_HUGE_FIELD = """# vtk DataFile Version 3.0
a triangle with a field array of 10^15 values
ASCII
DATASET POLYDATA
POINTS 3 float
0 0 0 1 0 0 0 1 0
POLYGONS 1 4
3 0 1 2
POINT_DATA 3
FIELD FieldData 1
big 100000 10000000000 float
0 0 0
"""

LEGACY_HUGE_IMAGE = """# vtk DataFile Version 3.0
ten billion points and no data
ASCII
DATASET STRUCTURED_POINTS
DIMENSIONS 100000 100000 1
SPACING 1 1 1
ORIGIN 0 0 0
"""


def legacy_grid_short_of_points():
    """A binary structured grid of 300 x 300 points holding 4, behind field data (which the
    checks before VTK do not walk in a binary file): VTK's surface filter segfaults on it."""
    return (
        b"# vtk DataFile Version 3.0\nshort grid\nBINARY\nDATASET STRUCTURED_GRID\n"
        b"FIELD FieldData 1\nnote 1 1 float\n" + struct.pack(">f", 1.0) + b"\n"
        b"DIMENSIONS 300 300 1\nPOINTS 4 float\n"
        + struct.pack(">12f", 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0)
        + b"\n"
    )


def hostile_files(folder: pathlib.Path) -> dict[str, tuple[pathlib.Path, str]]:
    """Each hostile case of the fuzz campaign: its file and the message it must give."""
    rng = np.random.default_rng(7)
    vertices, triangles = wavy_grid()
    good_ply = binary_ply(vertices, triangles)
    vertex_bytes = len(ply_header("binary_little_endian", 0, 0)) + 12 * len(vertices)
    cases = {
        "ply_ascii_1e9_vertices": (
            "billion.ply",
            ascii_ply(10**9, 1, SQUARE, ["3 0 1 2"]),
            r"declares 1,000,000,000 vertex elements.*truncated",
        ),
        "ply_binary_4e9_vertices": (
            "four_billion.ply",
            ply_header("binary_little_endian", 4 * 10**9, 1) + bytes(64),
            r"declares 4,000,000,000 vertex elements.*truncated",
        ),
        "ply_negative_vertex_count": (
            "negative.ply",
            ascii_ply(-5, 1, SQUARE, ["3 0 1 2"]),
            r"negative count of vertex elements \(-5\)",
        ),
        "ply_truncated_in_faces": (
            "cut_faces.ply",
            good_ply[: vertex_bytes + 13 * 40 + 7],
            r"ends inside face 40 of the 128",
        ),
        "ply_truncated_in_vertices": (
            "cut_vertices.ply",
            good_ply[: vertex_bytes - 100],
            r"needs at least .* bytes.*truncated",
        ),
        "ply_index_out_of_range": (
            "far.ply",
            ascii_ply(4, 2, SQUARE, ["3 0 1 2", "3 0 2 99"]),
            r"face 1 refers to vertex 99, but the file has 4 vertices",
        ),
        "ply_binary_index_out_of_range": (
            "far_binary.ply",
            binary_ply(vertices, np.where(triangles == 5, -7, triangles)),
            r"refers to vertex -7, but the file has 81 vertices",
        ),
        "stl_binary_wrong_count": (
            "count.stl",
            binary_stl(vertices, triangles, count=10**9),
            r"declaring 1,000,000,000 triangles has 50,000,000,084 bytes, this one 6,484",
        ),
        "stl_ascii_garbage": (
            "garbage.stl",
            b"solid roof\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 zero\n"
            b"   vertex 1 0 0\n   vertex 0 1 0\n  endloop\n endfacet\nendsolid roof\n",
            r"not a number",
        ),
        "stl_ascii_random_words": (
            "words.stl",
            b"solid " + rng.integers(33, 127, 3000).astype(np.uint8).tobytes(),
            r"cannot read the STL file",
        ),
        "vtk_cell_index_out_of_range": (
            "tet.vtk",
            LEGACY_UNSTRUCTURED.encode(),
            r"cell 1 refers to point 99999999, but the file has 4 points",
        ),
        "vtk_grid_short_of_points": (
            "short_grid.vtk",
            legacy_grid_short_of_points(),
            r"cannot read the VTK file: the reader crashed \(SIGSEGV\); the file is damaged",
        ),
        "vtk_field_array_of_1e15_values": (
            "field.vtk",
            LEGACY_HUGE_FIELD.encode(),
            r"cannot read the VTK file: reading it needs more memory than the 1024 MB allowed",
        ),
        "vtk_structured_points_1e5_squared": (
            "image.vtk",
            LEGACY_HUGE_IMAGE.encode(),
            r"too large: .* \(a grid of 100000 x 100000 x 1 points\)",
        ),
        "vtk_random_bytes": (
            "noise.vtk",
            rng.integers(0, 256, 4096).astype(np.uint8).tobytes(),
            r"cannot read the VTK file: not a legacy VTK file",
        ),
        "vtk_header_then_random_bytes": (
            "noise_body.vtk",
            b"# vtk DataFile Version 3.0\nnoise\nBINARY\nDATASET POLYDATA\nPOINTS 100 float\n"
            + rng.integers(0, 256, 1200).astype(np.uint8).tobytes()
            + b"\nPOLYGONS 50 200\n"
            + rng.integers(0, 256, 800).astype(np.uint8).tobytes(),
            r"cannot read the VTK file",
        ),
        "vtp_random_bytes": (
            "noise.vtp",
            b'<VTKFile type="PolyData">' + rng.integers(0, 256, 2000).astype(np.uint8).tobytes(),
            r"cannot read the VTP file",
        ),
    }
    made = {}
    for case, (name, content, pattern) in cases.items():
        (folder / name).write_bytes(content)
        made[case] = (folder / name, pattern)
    return made


def damaged_plies(folder: pathlib.Path, n=30) -> list[pathlib.Path]:
    """A binary PLY with 50 random bytes replaced, ``n`` times with different bytes: anywhere
    in every other file, after the header in the others."""
    rng = np.random.default_rng(2024)
    good = bytearray(binary_ply(*wavy_grid()))
    header = len(ply_header("binary_little_endian", 0, 0))
    paths = []
    for k in range(n):
        damaged = good.copy()
        where = rng.integers(0 if k % 2 else header, len(good), 50)
        for at, value in zip(where, rng.integers(0, 256, 50), strict=True):
            damaged[at] = value
        paths.append(folder / f"damaged{k}.ply")
        paths[-1].write_bytes(bytes(damaged))
    return paths


def one_line(exc_info):
    message = str(exc_info.value)
    assert "\n" not in message
    return message


# ------------------------------------------------------------------ in this process
@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    return hostile_files(tmp_path_factory.mktemp("hostile"))


HOSTILE_CASES = [
    "ply_ascii_1e9_vertices",
    "ply_binary_4e9_vertices",
    "ply_negative_vertex_count",
    "ply_truncated_in_faces",
    "ply_truncated_in_vertices",
    "ply_index_out_of_range",
    "ply_binary_index_out_of_range",
    "stl_binary_wrong_count",
    "stl_ascii_garbage",
    "stl_ascii_random_words",
    "vtk_cell_index_out_of_range",
    "vtk_grid_short_of_points",
    "vtk_field_array_of_1e15_values",
    "vtk_structured_points_1e5_squared",
    "vtk_random_bytes",
    "vtk_header_then_random_bytes",
    "vtp_random_bytes",
]


@pytest.mark.parametrize("case", HOSTILE_CASES)
def test_hostile_file_gives_one_input_error_naming_it(hostile, case):
    path, pattern = hostile[case]
    with pytest.raises(InputError) as info:
        load_surface(path)
    message = one_line(info)
    assert message.startswith(f"{path.name}: ")
    assert re.search(pattern, message), message


def test_the_cases_are_all_tested(hostile):
    assert sorted(hostile) == sorted(HOSTILE_CASES)


def test_damaged_binary_plies_are_refused_or_read(tmp_path):
    refused = 0
    for path in damaged_plies(tmp_path):
        try:
            surface = load_surface(path)
        except InputError as exc:
            assert str(exc).startswith(f"{path.name}: ") and "\n" not in str(exc)
            refused += 1
        else:  # the bytes hit only coordinates: still a surface
            assert surface.n_faces == 128
    assert refused >= 20


def test_obj_over_the_triangle_limit_is_refused_before_parsing(tmp_path, monkeypatch):
    monkeypatch.setattr(mesh_readers, "MAX_TRIANGLES", 100)

    def must_not_parse(text):
        raise AssertionError("the OBJ was parsed")

    monkeypatch.setattr(surfaces, "parse_obj", must_not_parse)
    vertices, triangles = wavy_grid()
    lines = [f"v {x} {y} {z}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in triangles]
    path = tmp_path / "roof.obj"
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    with pytest.raises(InputError) as info:
        load_surface(path)
    message = one_line(info)
    assert message.startswith("roof.obj: too large: 128 triangles")
    assert "more than the 100 a reference surface may have" in message
    assert "decimate the mesh in the CAD program" in message


@pytest.mark.parametrize("ext", [".ply", ".stl", ".vtk", ".off"])
def test_other_formats_over_the_limit_are_refused(tmp_path, monkeypatch, ext):
    monkeypatch.setattr(mesh_readers, "MAX_TRIANGLES", 100)
    vertices, triangles = wavy_grid()
    path = tmp_path / f"roof{ext}"
    if ext == ".off":
        body = [f"{x} {y} {z}" for x, y, z in vertices] + [
            f"3 {a} {b} {c}" for a, b, c in triangles
        ]
        path.write_text(f"OFF\n{len(vertices)} {len(triangles)} 0\n" + "\n".join(body) + "\n")
    else:
        polydata(vertices, triangles).save(str(path))
    with pytest.raises(InputError, match=rf"roof\{ext}: too large: 128 triangles"):
        load_surface(path)


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path, monkeypatch):
    monkeypatch.setattr(surfaces, "MAX_FILE_BYTES", 1000)
    path = tmp_path / "big.stl"
    path.write_bytes(binary_stl(*wavy_grid()))
    with pytest.raises(InputError, match=r"big\.stl: too large: the file has .* GiB"):
        load_surface(path)


def test_a_crashing_vtk_reader_becomes_an_input_error(tmp_path, monkeypatch):
    # the child runs this module as a script; make it die as a segfaulting reader would
    path = tmp_path / "roof.vtk"
    polydata(*wavy_grid()).save(str(path))
    real_run = subprocess.run

    def crashing(command, **kwargs):
        kill = "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)"
        return real_run([sys.executable, "-c", kill], **kwargs)

    monkeypatch.setattr(vtk_files.subprocess, "run", crashing)
    with pytest.raises(InputError) as info:
        load_surface(path)
    message = one_line(info)
    assert message.startswith("roof.vtk: cannot read the VTK file: the reader crashed (SIGSEGV)")


def test_a_vtk_read_over_its_memory_limit_is_stopped(tmp_path):
    path = tmp_path / "roof.vtp"
    polydata(*wavy_grid(n=200)).save(str(path))
    assert vtk_files.read_vtk(path)[0].shape == (40000, 3)
    with pytest.raises(mesh_readers.GarbledFile, match=r"more memory than the 1 MB allowed"):
        vtk_files.read_vtk(path, memory_limit=2**20)


def test_a_hanging_vtk_reader_is_stopped(tmp_path):
    path = tmp_path / "roof.vtk"
    polydata(*wavy_grid()).save(str(path))
    with pytest.raises(mesh_readers.GarbledFile, match=r"did not finish in 0 s"):
        vtk_files.read_vtk(path, time_limit=0.01)


# ------------------------------------------------------------------ in a child process
RUNNER = """
import json, resource, sys
# a runaway allocation fails here instead of taking the machine
resource.setrlimit(resource.RLIMIT_AS, (6 * 2**30, resource.getrlimit(resource.RLIMIT_AS)[1]))
from app.io.surfaces import load_surface
from solver.core.errors import InputError
results = []
for path in sys.argv[1:]:
    try:
        results.append({"faces": load_surface(path).n_faces})
    except InputError as exc:
        results.append({"error": str(exc)})
peak = max(resource.getrusage(who).ru_maxrss for who in
           (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
print(json.dumps({"results": results, "peak_kib": peak}))
"""


def load_in_child(paths):
    """load_surface on each path in a fresh interpreter: the outcomes and the peak memory
    (KiB) of that interpreter and of the VTK readers it ran."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    done = subprocess.run(
        [sys.executable, "-c", RUNNER, *map(str, paths)],
        capture_output=True,
        timeout=300,  # a hang fails the test; the whole batch takes seconds
        env=env,
        check=False,
    )
    # a negative code is a signal: a native crash
    assert done.returncode == 0, (done.returncode, done.stderr.decode()[-2000:])
    report = json.loads(done.stdout.decode().strip().splitlines()[-1])
    return report["results"], report["peak_kib"]


def test_hostile_files_end_cleanly_in_a_fresh_interpreter(hostile, tmp_path):
    paths = [hostile[case][0] for case in HOSTILE_CASES] + damaged_plies(tmp_path)
    results, peak_kib = load_in_child(paths)
    for path, outcome in zip(paths, results, strict=True):
        if "error" in outcome:
            assert outcome["error"].startswith(f"{path.name}: ")
            assert "\n" not in outcome["error"]
        else:
            assert path.name.startswith("damaged"), (path.name, outcome)
    assert peak_kib < 2 * 2**20  # under 2 GiB (a VTK child may fill its own capped memory)


def test_optimize_reference_with_a_truncated_ply_exits_2(tmp_path, capsys):
    from app.cli import main
    from app.io.results import write_quad_obj

    reference = tmp_path / "roof.ply"
    reference.write_bytes(binary_ply(*wavy_grid())[:900])
    s = np.linspace(0.0, 8.0, 4)
    x, y = np.meshgrid(s, s, indexing="ij")
    ij = np.arange(16).reshape(4, 4)
    quads = np.column_stack(
        [ij[:-1, :-1].ravel(), ij[1:, :-1].ravel(), ij[1:, 1:].ravel(), ij[:-1, 1:].ravel()]
    )
    mesh = tmp_path / "mesh.obj"
    write_quad_obj(mesh, np.column_stack([x.ravel(), y.ravel(), np.zeros(16)]), quads)
    out = tmp_path / "out"
    assert main(["optimize", str(mesh), "--reference", str(reference), "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "roof.ply: cannot read the PLY file: " in lines[0]
    assert "truncated" in lines[0]


# ------------------------------------------------------------------ round trips
@pytest.mark.parametrize("binary", [True, False])
def test_ply_written_by_vtk_reads_back(tmp_path, binary):
    vertices, triangles = wavy_grid(seed=3)
    path = tmp_path / "roof.ply"
    polydata(vertices, triangles).save(str(path), binary=binary)
    v, conn, offsets = read_ply(path.read_bytes())
    np.testing.assert_array_equal(v, vertices.astype(np.float32))  # PLY stores float
    np.testing.assert_array_equal(offsets, np.arange(0, 3 * len(triangles) + 1, 3))
    np.testing.assert_array_equal(conn.reshape(-1, 3), triangles)
    surface = load_surface(path)
    np.testing.assert_array_equal(surface.faces, triangles)


@pytest.mark.parametrize("binary", [True, False])
def test_stl_written_by_vtk_reads_back(tmp_path, binary):
    vertices, triangles = wavy_grid(seed=4)
    path = tmp_path / "roof.stl"
    polydata(vertices, triangles).save(str(path), binary=binary)
    v, conn, offsets = read_stl(path.read_bytes())
    # binary STL stores float32; VTK's ASCII STL prints the doubles in full
    expected = vertices.astype(np.float32) if binary else vertices
    np.testing.assert_array_equal(v, expected[triangles].reshape(-1, 3))
    np.testing.assert_array_equal(conn, np.arange(3 * len(triangles)))
    surface = load_surface(path)
    assert surface.n_vertices == len(vertices)  # the corners merged again
    np.testing.assert_array_equal(surface.vertices[surface.faces], expected[triangles])


def test_big_endian_ply_with_doubles_mixed_polygons_and_extra_data(tmp_path):
    # quads and triangles (faces of varying length), colours, an element with lists before
    # the faces, a scalar before and a list after the vertex indices
    vertices = np.array([[0, 0, 0], [1, 0, 0.5], [2, 0, 0], [0, 1, 0], [1, 1, 0.25], [2, 1, 1]])
    faces = [[0, 1, 4, 3], [1, 2, 5], [1, 5, 4]]
    header = (
        "ply\nformat binary_big_endian 1.0\ncomment mixed\nelement vertex 6\n"
        "property double x\nproperty double y\nproperty double z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\n"
        "element material 2\nproperty list ushort float rgb\nproperty int id\n"
        "element face 3\nproperty short flags\nproperty list uchar uint vertex_indices\n"
        "property list uchar float texcoord\nend_header\n"
    ).encode()
    body = b"".join(struct.pack(">dddBBB", *p, 9, 8, 7) for p in vertices.tolist())
    body += struct.pack(">H3fi", 3, 0.1, 0.2, 0.3, 1) + struct.pack(">Hi", 0, 2)
    for k, face in enumerate(faces):
        uv = [0.5] * (2 * len(face))
        body += struct.pack(f">hB{len(face)}IB{len(uv)}f", k, len(face), *face, len(uv), *uv)
    path = tmp_path / "mixed.ply"
    path.write_bytes(header + body)
    v, conn, offsets = read_ply(path.read_bytes())
    np.testing.assert_array_equal(v, vertices)
    np.testing.assert_array_equal(conn, np.concatenate(faces))
    np.testing.assert_array_equal(offsets, [0, 4, 7, 10])
    assert load_surface(path).n_faces == 4


def test_ascii_ply_with_crlf_lines_and_varying_faces(tmp_path):
    text = (
        "ply\r\nformat ascii 1.0\r\nelement vertex 5\r\nproperty float x\r\n"
        "property float y\r\nproperty float z\r\nelement face 2\r\n"
        "property list uchar int vertex_index\r\nend_header\r\n"
        "0 0 0\r\n1 0 0\r\n1 1 0\r\n0 1 0\r\n2 0.5 0\r\n4 0 1 2 3\r\n3 1 4 2\r\n"
    )
    v, conn, offsets = read_ply(text.encode())
    assert v.shape == (5, 3)
    np.testing.assert_array_equal(conn, [0, 1, 2, 3, 1, 4, 2])
    np.testing.assert_array_equal(offsets, [0, 4, 7])


def test_a_mesh_with_polygons_is_read_only_when_asked_for(tmp_path):
    # a square cut by a diagonal boundary: one quad, one pentagon, one triangle, as
    # rationalize writes a trimmed mesh (quads first)
    from app.io.results import read_quad_mesh, write_quad_obj

    v = np.array(
        [
            [0, 0, 0],
            [1, 0, 0],
            [1, 1, 0],
            [0, 1, 0],
            [2, 0, 0],
            [2, 0.5, 0],
            [1.5, 1, 0],
            [0, 1.5, 0],
        ],
        float,
    )
    path = tmp_path / "cut.obj"
    write_quad_obj(path, v, np.array([[0, 1, 2, 3]]), polygons=[[1, 4, 5, 6, 2], [3, 2, 7]])
    with pytest.raises(InputError, match=r"cut.obj: face 1 has 5 vertices.*--no-trim"):
        read_quad_mesh(path)
    mesh = read_quad_mesh(path, polygons=True)
    assert mesh.n_faces == 1 and mesh.n_polygons == 2
    assert [len(p) for p in mesh.polygons] == [5, 3]
    assert np.isclose(mesh.area(), 1 + 0.875 + 0.25)
    bad = tmp_path / "edge.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nf 1 2\n")
    with pytest.raises(InputError, match=r"edge.obj: face 1 has 2 vertices"):
        read_quad_mesh(bad, polygons=True)
