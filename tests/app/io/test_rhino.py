"""Rhino 3dm files: meshes read as a reference surface, refusals, and the layered model."""

import json
import re

import numpy as np
import pytest
import rhino3dm

from app.cli import main
from app.io.results import read_quad_mesh
from app.io.rhino import MAGIC, MAX_FILE_BYTES, read_3dm, write_model_3dm
from app.io.surfaces import load_surface
from solver.core.errors import InputError


# ------------------------------------------------------------------ making 3dm files
def rhino_mesh(vertices, faces, *, double=True):
    """A Rhino mesh; ``double=False`` stores the vertices in single precision only."""
    mesh = rhino3dm.Mesh()
    for x, y, z in np.asarray(vertices, dtype=float).tolist():
        if double:
            mesh.Vertices.AddPoint3d(x, y, z)
        else:
            mesh.Vertices.Add(x, y, z)
    for face in faces:
        mesh.Faces.AddFace(*[int(i) for i in face])
    return mesh


def write_3dm(path, *objects, units=rhino3dm.UnitSystem.Meters):
    """Write ``(geometry, attributes or None)`` pairs, or bare geometry, to ``path``."""
    model = rhino3dm.File3dm()
    model.Settings.ModelUnitSystem = units
    for obj in objects:
        geometry, attributes = obj if isinstance(obj, tuple) else (obj, None)
        model.Objects.Add(geometry, attributes)
    assert model.Write(str(path), 7)
    return path


def irregular_roof(n=9, seed=3):
    """A jittered n x n grid of quads on z = 0.1 (x^2 - y^2) over 8 x 8 m, in millimetres."""
    rng = np.random.default_rng(seed)
    s = np.linspace(-4.0, 4.0, n)
    x, y = np.meshgrid(s, s, indexing="ij")
    x = x + rng.uniform(-0.2, 0.2, x.shape)
    y = y + rng.uniform(-0.2, 0.2, y.shape)
    vertices = 1000.0 * np.column_stack([x.ravel(), y.ravel(), 0.1 * (x**2 - y**2).ravel()])
    ij = np.arange(n * n).reshape(n, n)
    quads = np.column_stack(
        [ij[:-1, :-1].ravel(), ij[1:, :-1].ravel(), ij[1:, 1:].ravel(), ij[:-1, 1:].ravel()]
    )
    return vertices, quads


def write_obj(path, vertices, faces):
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in vertices]
    lines += ["f " + " ".join(str(i + 1) for i in face) for face in faces]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return path


def hidden_attributes(*, layer=0):
    attributes = rhino3dm.ObjectAttributes()
    attributes.Visible = False
    attributes.LayerIndex = layer
    return attributes


def unit_box_brep():
    return rhino3dm.Brep.CreateFromBox(rhino3dm.Box(rhino3dm.BoundingBox(0, 0, 0, 1, 1, 1)))


def one_line(exc_info):
    message = str(exc_info.value)
    assert "\n" not in message
    return message


# ------------------------------------------------------------------ reading meshes
def test_a_quad_roof_in_millimetres_loads_as_its_obj_does(tmp_path):
    vertices, quads = irregular_roof()
    path = write_3dm(
        tmp_path / "roof.3dm", rhino_mesh(vertices, quads), units=rhino3dm.UnitSystem.Millimeters
    )
    v, conn, offsets = read_3dm(path)
    assert v.dtype == np.float64 and conn.dtype == offsets.dtype == np.int64
    np.testing.assert_array_equal(np.diff(offsets), 4)  # quads stay quads
    np.testing.assert_array_equal(conn.reshape(-1, 4), quads)

    s = load_surface(path)
    ref = load_surface(write_obj(tmp_path / "roof.obj", vertices, quads))
    assert s.name == "roof.3dm"
    assert s.n_faces == ref.n_faces == 2 * quads.shape[0]
    np.testing.assert_array_equal(s.faces, ref.faces)
    # double-precision vertices: the file's units are kept, and the coordinates are exact
    diagonal = np.linalg.norm(np.ptp(ref.vertices, axis=0))
    np.testing.assert_allclose(s.vertices, ref.vertices, rtol=0, atol=1e-9 * diagonal)
    np.testing.assert_array_equal(s.vertices, vertices)


def test_single_precision_vertices_are_read_to_float32_accuracy(tmp_path):
    vertices, quads = irregular_roof()
    path = write_3dm(tmp_path / "roof.3dm", rhino_mesh(vertices, quads, double=False))
    v, _, _ = read_3dm(path)
    assert v.dtype == np.float64
    np.testing.assert_array_equal(v, vertices.astype(np.float32).astype(np.float64))
    assert not np.array_equal(v, vertices)  # float32 loses the jitter's last digits


def test_two_meshes_join_into_one_surface_and_triangles_stay_triangles(tmp_path):
    roof, quads = irregular_roof(n=5)
    tri_vertices = np.array([[0, 0, 9], [1, 0, 9], [0, 1, 9.5]], dtype=float)
    path = write_3dm(
        tmp_path / "two.3dm", rhino_mesh(roof, quads), rhino_mesh(tri_vertices, [[0, 1, 2]])
    )
    v, conn, offsets = read_3dm(path)
    assert v.shape == (roof.shape[0] + 3, 3)
    np.testing.assert_array_equal(v[-3:], tri_vertices)
    assert np.diff(offsets).tolist() == [4] * quads.shape[0] + [3]
    np.testing.assert_array_equal(conn[-3:], roof.shape[0] + np.arange(3))
    s = load_surface(path)
    assert s.n_vertices == roof.shape[0] + 3 and s.n_faces == 2 * quads.shape[0] + 1


def test_hidden_meshes_curves_and_points_are_skipped(tmp_path):
    roof, quads = irregular_roof(n=4)
    model = rhino3dm.File3dm()
    off = rhino3dm.Layer()
    off.Name = "construction"
    off.Visible = False
    off_index = model.Layers.Add(off)
    on_layer = rhino3dm.ObjectAttributes()
    on_layer.LayerIndex = off_index
    model.Objects.AddMesh(rhino_mesh(roof, quads))
    model.Objects.AddMesh(rhino_mesh(roof + 100.0, quads), hidden_attributes())
    model.Objects.AddMesh(rhino_mesh(roof + 200.0, quads), on_layer)
    model.Objects.AddLine(rhino3dm.Point3d(0, 0, 0), rhino3dm.Point3d(1, 1, 1))
    model.Objects.AddPoint(rhino3dm.Point3d(5, 5, 5))
    path = tmp_path / "mixed.3dm"
    assert model.Write(str(path), 7)
    v, _, offsets = read_3dm(path)
    np.testing.assert_array_equal(v, roof)
    assert offsets.size - 1 == quads.shape[0]


# ------------------------------------------------------------------ refusals
def test_a_file_of_curves_has_no_meshes(tmp_path):
    curves = [
        rhino3dm.LineCurve(rhino3dm.Point3d(0, 0, 0), rhino3dm.Point3d(1, 0, 0)),
        rhino3dm.LineCurve(rhino3dm.Point3d(0, 1, 0), rhino3dm.Point3d(1, 1, 0)),
        rhino3dm.Circle(rhino3dm.Point3d(0, 0, 0), 2.0).ToNurbsCurve(),
    ]
    path = write_3dm(tmp_path / "curves.3dm", *curves)
    with pytest.raises(InputError) as exc:
        load_surface(path)
    message = one_line(exc)
    assert message.startswith("curves.3dm: holds 3 curves and no meshes")
    assert "export a Mesh" in message


def test_only_hidden_meshes_say_so(tmp_path):
    roof, quads = irregular_roof(n=3)
    path = write_3dm(tmp_path / "hidden.3dm", (rhino_mesh(roof, quads), hidden_attributes()))
    with pytest.raises(InputError, match=r"hidden\.3dm: holds 1 hidden mesh and no meshes; show"):
        read_3dm(path)


@pytest.mark.parametrize(
    ("geometry", "kind"),
    [
        (unit_box_brep, "1 Brep"),
        (
            lambda: rhino3dm.Extrusion.Create(
                rhino3dm.Circle(rhino3dm.Point3d(0, 0, 0), 1.0).ToNurbsCurve(), 2.0, True
            ),
            "1 extrusion",
        ),
    ],
)
def test_breps_without_render_meshes_are_refused_with_advice(tmp_path, geometry, kind):
    roof, quads = irregular_roof(n=3)
    path = write_3dm(tmp_path / "solid.3dm", rhino_mesh(roof, quads), geometry())
    with pytest.raises(InputError) as exc:
        load_surface(path)
    message = one_line(exc)
    assert message.startswith(f"solid.3dm: {kind} without render meshes")
    assert "cannot mesh a Brep" in message and "render meshes" in message and "Mesh on" in message


def test_a_3dm_without_objects(tmp_path):
    path = write_3dm(tmp_path / "empty.3dm")
    with pytest.raises(InputError, match=r"empty\.3dm: the 3dm file holds no objects"):
        load_surface(path)


def test_meshes_without_faces(tmp_path):
    path = write_3dm(tmp_path / "dots.3dm", rhino_mesh([[0, 0, 0], [1, 0, 0]], []))
    with pytest.raises(InputError, match=r"dots\.3dm: holds 1 mesh but no faces"):
        load_surface(path)


def test_a_face_index_out_of_range(tmp_path):
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=float)
    mesh = rhino_mesh(vertices, [[0, 1, 3, 2]])
    mesh.Vertices.SetCount(3)  # the quad now points past the last vertex
    path = write_3dm(tmp_path / "broken.3dm", mesh)
    with pytest.raises(InputError) as exc:
        load_surface(path)
    assert one_line(exc) == (
        "broken.3dm: object 0 (a mesh): face 0 uses vertex 3, but the mesh has 3 vertices"
    )


def real_file_bytes(tmp_path):
    roof, quads = irregular_roof()
    path = write_3dm(tmp_path / "real.3dm", rhino_mesh(roof, quads), unit_box_brep())
    return path.read_bytes()


@pytest.mark.parametrize(
    ("make", "pattern"),
    [
        (lambda real: b"", r"the file is empty \(0 bytes\)"),
        (
            lambda real: np.random.default_rng(1).bytes(5000),
            r"not a Rhino 3dm file \(it does not start with '3D Geometry File Format'\)",
        ),
        (lambda real: b"hello\n", "not a Rhino 3dm file"),
        (lambda real: real[:40], "damaged or truncated"),
        (lambda real: real[: len(real) // 2], "damaged or truncated"),
        (lambda real: real[:32] + np.random.default_rng(2).bytes(4000), "damaged or truncated"),
    ],
    ids=["zero-bytes", "random-bytes", "text", "header-only", "truncated", "garbage-after-header"],
)
def test_bad_files_are_refused_in_one_line(tmp_path, make, pattern):
    path = tmp_path / "bad.3dm"
    path.write_bytes(make(real_file_bytes(tmp_path)))
    with pytest.raises(InputError) as exc:
        load_surface(path)
    message = one_line(exc)
    assert message.startswith("bad.3dm: ")
    assert re.search(pattern, message)


@pytest.mark.parametrize(
    ("limits", "pattern"),
    [
        ({"time_limit": 5.0}, r"did not finish reading the file in 5 s"),
        ({"memory_limit": 50 * 2**20}, r"crashed reading the file|needs more memory"),
    ],
    ids=["hangs", "runs-out-of-memory"],
)
def test_a_file_that_makes_rhino3dm_run_away_is_stopped(tmp_path, limits, pattern):
    # ten bytes pushed into the render-content XML: File3dm.Read loops, its memory growing,
    # and dies of SIGSEGV when an allocation fails; it runs in a child process with limits
    real = real_file_bytes(tmp_path)
    at = real.index(b"<xml") + 1
    path = tmp_path / "damaged.3dm"
    path.write_bytes(real[:at] + b"\xff" * 10 + real[at:])
    with pytest.raises(InputError) as exc:
        read_3dm(path, **limits)
    message = one_line(exc)
    assert message.startswith("damaged.3dm: ")
    # should rhino3dm ever refuse the file instead, it says so
    assert re.search(pattern + "|damaged or truncated", message)


def test_files_over_the_size_limit_are_refused_before_reading(tmp_path):
    path = tmp_path / "huge.3dm"
    with path.open("wb") as fh:
        fh.write(MAGIC)
        fh.truncate(MAX_FILE_BYTES + 1)  # sparse: takes no disk space
    with pytest.raises(InputError, match=r"huge\.3dm: the file has 2\.1 GB, more than the 2\.1 GB"):
        read_3dm(path)


def test_missing_3dm(tmp_path):
    with pytest.raises(InputError, match=r"nothere\.3dm: no such file"):
        load_surface(tmp_path / "nothere.3dm")


# ------------------------------------------------------------------ writing a model
def model_layers(model):
    """Layer full name -> number of objects on it."""
    counts = {layer.FullPath: 0 for layer in model.Layers}
    names = [layer.FullPath for layer in model.Layers]
    for obj in model.Objects:
        counts[names[obj.Attributes.LayerIndex]] += 1
    return counts


def objects_on(model, full_name):
    names = [layer.FullPath for layer in model.Layers]
    return [obj for obj in model.Objects if names[obj.Attributes.LayerIndex] == full_name]


def curve_points(curve):
    return np.array([[p.X, p.Y, p.Z] for p in (curve.Point(i) for i in range(curve.PointCount))])


def full_model():
    rng = np.random.default_rng(7)
    surface_v, surface_quads = irregular_roof(n=4)
    surface_t = np.concatenate([surface_quads[:, [0, 1, 2]], surface_quads[:, [0, 2, 3]]])
    # a 3 x 3 grid of quads whose middle face is a pentagon (a vertex inserted on an edge)
    grid = np.array([[i, j, 0.1 * i * j] for j in range(4) for i in range(4)], dtype=float)
    grid = np.vstack([grid + rng.normal(0, 1e-3, grid.shape), [[1.5, 1.0, 0.15]]])
    faces = [
        np.array([j * 4 + i, j * 4 + i + 1, j * 4 + i + 5, j * 4 + i + 4])
        for j in range(3)
        for i in range(3)
    ]
    faces[4] = np.array([5, 16, 6, 10, 9])
    u_points = [grid[[4 * j + i for i in range(4)]] for j in range(4)]
    v_points = [grid[[4 * j + i for j in range(4)]] for i in range(4)]
    polylines = [(f"U{j}", "U", p, False) for j, p in enumerate(u_points)]
    polylines += [(f"V{i}", "V", p, False) for i, p in enumerate(v_points)]
    polylines.append(("V-ring", "V", grid[[0, 3, 15, 12]], True))
    beam_points = np.array([[0, 0, 0], [3, 0, 0], [3, 0, 0.3], [0, 0, 0.3]], dtype=float)
    beams = [
        ("beam U0", "U", beam_points, np.array([[0, 1, 2, 3]])),
        ("beam V0", "V", beam_points[:, [1, 0, 2]], np.array([[0, 1, 2, 3]])),
    ]
    supports = grid[[0, 3, 12, 15]]
    segments = np.stack([grid[[0, 1, 2]], grid[[1, 2, 3]]], axis=1)
    forces = (segments, np.array([0.123, -0.5, 0.0]))
    return {
        "surface": (surface_v, surface_t),
        "mesh": (grid, faces),
        "polylines": polylines,
        "beams": beams,
        "supports": supports,
        "forces": forces,
    }


def test_a_model_with_every_layer_round_trips(tmp_path):
    data = full_model()
    path = tmp_path / "model.3dm"
    write_model_3dm(path, units="mm", notes="planarlines test model", **data)
    assert [p.name for p in tmp_path.glob("*model.3dm*")] == ["model.3dm"]  # no temporary left
    model = rhino3dm.File3dm.Read(str(path))
    assert model.Settings.ModelUnitSystem == rhino3dm.UnitSystem.Millimeters
    assert model.Strings["notes"] == "planarlines test model"
    assert model_layers(model) == {
        "Design surface": 1,
        "Quad mesh": 1,
        "Planar polylines": 0,
        "Planar polylines::U": 4,
        "Planar polylines::V": 5,
        "Beams": 0,
        "Beams::U": 1,
        "Beams::V": 1,
        "Supports": 4,
        "Forces": 3,
    }
    colours = [layer.Color for layer in model.Layers]
    assert len(set(colours)) == len(colours)

    (surface,) = objects_on(model, "Design surface")
    assert len(surface.Geometry.Faces) == data["surface"][1].shape[0]
    np.testing.assert_array_equal(
        np.array([[p.X, p.Y, p.Z] for p in surface.Geometry.Vertices.ToPoint3dArray()]),
        data["surface"][0],
    )
    (quad_mesh,) = objects_on(model, "Quad mesh")
    faces = list(quad_mesh.Geometry.Faces)
    assert len(faces) == 8 + 3  # eight quads, the pentagon as three triangles
    assert sum(f[2] != f[3] for f in faces) == 8

    polylines = objects_on(model, "Planar polylines::U") + objects_on(model, "Planar polylines::V")
    by_name = {obj.Attributes.Name: obj.Geometry for obj in polylines}
    assert sorted(by_name) == ["U0", "U1", "U2", "U3", "V-ring", "V0", "V1", "V2", "V3"]
    for name, _, points, closed in data["polylines"]:
        curve = by_name[name]
        assert isinstance(curve, rhino3dm.PolylineCurve) and curve.IsClosed == closed
        expected = np.vstack([points, points[:1]]) if closed else points
        np.testing.assert_allclose(curve_points(curve), expected, rtol=0, atol=1e-12)

    assert [o.Attributes.Name for o in objects_on(model, "Beams::U")] == ["beam U0"]
    assert [o.Attributes.Name for o in objects_on(model, "Beams::V")] == ["beam V0"]
    supports = objects_on(model, "Supports")
    assert all(isinstance(o.Geometry, rhino3dm.Point) for o in supports)

    forces = objects_on(model, "Forces")
    assert [o.Attributes.Name for o in forces] == ["w=0.123", "w=-0.5", "w=0"]
    values = [float(o.Attributes.GetUserString("force_density")) for o in forces]
    assert values == [0.123, -0.5, 0.0]
    compression, tension, _ = (o.Attributes.ObjectColor for o in forces)
    assert compression != tension


def test_the_written_meshes_read_back_as_a_surface(tmp_path):
    data = full_model()
    path = tmp_path / "model.3dm"
    write_model_3dm(path, mesh=data["mesh"], polylines=data["polylines"])
    v, conn, offsets = read_3dm(path)
    np.testing.assert_array_equal(v, data["mesh"][0])
    assert sorted(np.diff(offsets).tolist()) == [3] * 3 + [4] * 8


@pytest.mark.parametrize(
    ("units", "system"),
    [
        ("m", rhino3dm.UnitSystem.Meters),
        ("cm", rhino3dm.UnitSystem.Centimeters),
        ("ft", rhino3dm.UnitSystem.Feet),
        ("in", rhino3dm.UnitSystem.Inches),
    ],
)
def test_units(tmp_path, units, system):
    path = tmp_path / "pts.3dm"
    write_model_3dm(path, units=units, supports=np.zeros((1, 3)))
    assert rhino3dm.File3dm.Read(str(path)).Settings.ModelUnitSystem == system


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"units": "yd"}, r"out\.3dm: unknown units 'yd'; use one of m, cm, mm, ft, in"),
        (
            {"mesh": (np.zeros((3, 3)), [np.array([0, 1, 3])])},
            r"out\.3dm: the quad mesh: face 0 uses vertex 3, but there are 3 vertices",
        ),
        ({"mesh": (np.zeros((3, 3)), [np.array([0, 1])])}, r"face 0 is not a polygon"),
        ({"supports": np.zeros((2, 2))}, r"the supports need shape \(k, 3\)"),
        ({"forces": (np.zeros((2, 2, 3)), np.zeros(3))}, r"forces need segments"),
    ],
)
def test_bad_model_data_is_refused(tmp_path, kwargs, pattern):
    with pytest.raises(InputError, match=pattern):
        write_model_3dm(tmp_path / "out.3dm", **kwargs)
    assert not list(tmp_path.glob("*out.3dm*"))


def test_writing_into_a_missing_folder(tmp_path):
    with pytest.raises(InputError, match=r"out\.3dm: cannot write into .*does not exist"):
        write_model_3dm(tmp_path / "nowhere" / "out.3dm", supports=np.zeros((1, 3)))


# ------------------------------------------------------------------ the command
def test_rationalize_a_roof_from_rhino(tmp_path):
    # a hyperbolic paraboloid over 20 x 16 m as 14 x 14 quads (392 triangles), saved by Rhino
    n = 15
    x, y = np.meshgrid(np.linspace(-10, 10, n), np.linspace(-8, 8, n), indexing="ij")
    vertices = np.column_stack([x.ravel(), y.ravel(), (6 + (x**2 - y**2) / 40).ravel()])
    ij = np.arange(n * n).reshape(n, n)
    quads = np.column_stack(
        [ij[:-1, :-1].ravel(), ij[1:, :-1].ravel(), ij[1:, 1:].ravel(), ij[:-1, 1:].ravel()]
    )
    roof = write_3dm(tmp_path / "roof.3dm", rhino_mesh(vertices, quads))
    out = tmp_path / "out"
    assert main(["rationalize", str(roof), "--auto", "6", "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "converged"
    mesh = read_quad_mesh(out / "mesh.obj", polygons=True)
    assert mesh.vertices.shape[0] > 50
    assert np.ptp(mesh.vertices[:, 0]) > 10  # the roof's extent, in metres as written
