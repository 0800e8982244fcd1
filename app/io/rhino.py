"""Rhino ``.3dm`` files: meshes read as a reference surface, and a model written in layers.

:func:`read_3dm` joins the visible meshes of a 3dm file (Mesh objects, and the render meshes
saved with Breps and Extrusions) into the flat polygon form of
:func:`app.io.surfaces.parse_obj`; :func:`app.io.surfaces.load_surface` reads ``.3dm`` through
it.  :func:`write_model_3dm` writes a result — design surface, quad mesh, planar polylines,
beams, supports, forces — as a 3dm model with one layer for each, for Rhino.

Both go through rhino3dm (openNURBS).  Two of its traits shape this module:

* ``File3dm.Read`` returns None for an empty, truncated or garbled file, but a file damaged
  inside a chunk (bytes inserted into its render-content XML, for one) makes it loop while
  its memory grows without bound, and it dies of SIGSEGV when an allocation then fails.  It
  holds the GIL all the while, so no thread can stop it.  The file is therefore read in a
  child process with a time limit and a memory limit (the address space, where the system
  has one), and a hang or a crash becomes an :class:`~solver.core.errors.InputError`; the
  header magic and the size are checked before the child starts.
* Mesh vertices are single precision (``Point3f``) unless the mesh carries its
  double-precision copy (``Mesh.Vertices.UseDoublePrecisionVertices``, set by
  ``AddPoint3d``, written to and read from the file since format 6).
  ``Vertices.ToPoint3dArray()`` gives the double-precision vertices where the mesh has them
  (the float32 ones widened otherwise), so meshes from this module and from Rhino's own
  double-precision meshes round-trip exactly; indexing ``Vertices`` gives ``Point3f``.

Coordinates are kept in the file's units, as Rhino's own OBJ export keeps them.
"""

from __future__ import annotations

import io
import json
import os
import pathlib
import signal
import subprocess
import sys
from collections import Counter
from collections.abc import Sequence

import numpy as np
import rhino3dm

from app.io.atomic import replacing
from app.io.child_limits import limit_memory
from solver.core.errors import InputError

__all__ = [
    "BEAMS_LAYER",
    "FORCES_LAYER",
    "MAGIC",
    "MAX_FILE_BYTES",
    "MESH_LAYER",
    "POLYLINES_LAYER",
    "SUPPORTS_LAYER",
    "SURFACE_LAYER",
    "UNITS",
    "read_3dm",
    "write_model_3dm",
]

MAGIC = b"3D Geometry File Format "  # the first 24 bytes of every 3dm file
MAX_FILE_BYTES = 2 * 1024**3
# a runaway read is stopped after this many seconds, or when it has taken this much memory
# beyond what the child needs to start (a real file needs well under 10 times its size)
BASE_SECONDS, SECONDS_PER_MB = 60.0, 2.0
BASE_MEMORY, MEMORY_PER_FILE_BYTE = 1024**3, 20

UNITS = {
    "m": rhino3dm.UnitSystem.Meters,
    "cm": rhino3dm.UnitSystem.Centimeters,
    "mm": rhino3dm.UnitSystem.Millimeters,
    "ft": rhino3dm.UnitSystem.Feet,
    "in": rhino3dm.UnitSystem.Inches,
}
WRITE_VERSION = 7  # a Rhino 7 file: Rhino 7 and 8 open it, double-precision meshes included

SURFACE_LAYER = "Design surface"
MESH_LAYER = "Quad mesh"
POLYLINES_LAYER = "Planar polylines"  # parent of one sub-layer per family: "...::U"
BEAMS_LAYER = "Beams"  # likewise, "Beams::U"
SUPPORTS_LAYER = "Supports"
FORCES_LAYER = "Forces"

# the layers' colours, in the order the layers are made, so each has its own
_LAYER_COLOURS = (
    (216, 210, 196),
    (74, 163, 223),
    (192, 57, 43),
    (213, 94, 0),
    (0, 114, 178),
    (0, 158, 115),
    (204, 121, 167),
    (230, 159, 0),
    (86, 180, 233),
    (94, 60, 153),
    (32, 32, 32),
    (120, 120, 120),
    (178, 24, 43),
    (102, 166, 30),
)
# compression (w > 0) and tension (w < 0) as the window's funicular panel shows them
COMPRESSION_RGB, TENSION_RGB, ZERO_FORCE_RGB = (33, 102, 172), (214, 96, 77), (150, 150, 150)


# ---------------------------------------------------------------------------- reading
def read_3dm(
    path, *, time_limit: float | None = None, memory_limit: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The visible meshes of a Rhino 3dm file, joined, as flat polygons.

    Every visible Mesh object is taken, and every visible Brep and Extrusion through the
    render (or analysis) meshes saved with it, its faces' meshes welded where their vertices
    are equal.  Hidden objects (hidden, on a layer that is off, or inside a block
    definition) and geometry without faces (curves, points, annotations, block instances)
    are skipped and counted for the messages.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.3dm`` file.
    time_limit, memory_limit : optional
        Seconds and bytes (beyond its start) the reading child process may take; by default
        60 s + 2 s per MB and 1 GiB + 20 times the file size.

    Returns
    -------
    vertices : (n, 3) ndarray of float64
        In the file's units, meshes one after the other in the file's order.
    conn : (k,) ndarray of int64
        The faces' vertex indices in a row: 3 for a triangle, 4 for a quad.
    offsets : (m + 1,) ndarray of int64
        Face ``i`` is ``conn[offsets[i]:offsets[i + 1]]``.

    Raises
    ------
    InputError
        One line naming the file: missing, empty, larger than :data:`MAX_FILE_BYTES`, not a
        3dm file, damaged (rhino3dm returns nothing, hangs or crashes), no objects, no mesh
        content, Breps without render meshes, or a face index out of range.
    """
    p = pathlib.Path(path)
    label = p.name or str(p)
    try:
        size = p.stat().st_size
        with p.open("rb") as fh:
            head = fh.read(len(MAGIC))
    except FileNotFoundError:
        raise InputError(f"{label}: no such file ({p})") from None
    except OSError as exc:
        raise InputError(f"{label}: cannot read the file: {exc.strerror or exc}") from None
    if size == 0:
        raise InputError(f"{label}: the file is empty (0 bytes)")
    if size > MAX_FILE_BYTES:
        raise InputError(
            f"{label}: the file has {size / 1e9:.1f} GB, more than the "
            f"{MAX_FILE_BYTES / 1e9:.1f} GB a 3dm surface may have"
        )
    if head != MAGIC:
        raise InputError(
            f"{label}: not a Rhino 3dm file (it does not start with {MAGIC.decode().strip()!r})"
        )
    if time_limit is None:
        time_limit = BASE_SECONDS + SECONDS_PER_MB * size / 1e6
    if memory_limit is None:
        memory_limit = BASE_MEMORY + MEMORY_PER_FILE_BYTE * size
    summary, arrays = _read_in_child(p, label, time_limit=time_limit, memory_limit=memory_limit)
    _refuse_unusable(label, summary)
    return arrays["vertices"], arrays["conn"], arrays["offsets"]


def _read_in_child(path: pathlib.Path, label: str, *, time_limit: float, memory_limit: int):
    """Run :func:`_child_main` on ``path`` in a fresh interpreter; its summary and arrays."""
    root = pathlib.Path(__file__).resolve().parents[2]  # the folder holding the app package
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(root), env.get("PYTHONPATH")]))
    command = [sys.executable, "-m", "app.io.rhino", os.fspath(path.resolve()), str(memory_limit)]
    try:
        done = subprocess.run(
            command, capture_output=True, timeout=time_limit, env=env, check=False
        )
    except subprocess.TimeoutExpired:
        raise InputError(
            f"{label}: rhino3dm did not finish reading the file in {time_limit:.0f} s; "
            "the file is probably damaged"
        ) from None
    stderr = done.stderr.decode("utf-8", "replace")
    allowed = f"the {memory_limit / 2**20:.0f} MB allowed"
    if done.returncode < 0:
        try:
            name = signal.Signals(-done.returncode).name
        except ValueError:
            name = f"signal {-done.returncode}"
        raise InputError(
            f"{label}: rhino3dm crashed reading the file ({name}); the file is damaged, "
            f"or reading it needs more than {allowed}"
        )
    if done.returncode != 0:
        if any(sign in stderr for sign in ("MemoryError", "bad_alloc", "cannot allocate")):
            raise InputError(f"{label}: reading the file needs more memory than {allowed}")
        last = stderr.strip().splitlines()[-1:] or [f"exit code {done.returncode}"]
        if "Traceback" in stderr:  # the child's Python failed: a fault of this module
            raise RuntimeError(f"{label}: the 3dm reader failed: {last[0]}")
        raise InputError(  # a native abort (or, on Windows, a crash): no traceback
            f"{label}: rhino3dm crashed reading the file (exit code {done.returncode}); "
            "the file is probably damaged"
        )
    header, _, payload = done.stdout.partition(b"\n")
    try:
        summary = json.loads(header)
    except ValueError:
        raise RuntimeError(
            f"{label}: the 3dm reader sent no summary ({stderr.strip()[-200:]})"
        ) from None
    arrays = {}
    if payload:
        with np.load(io.BytesIO(payload), allow_pickle=False) as npz:
            arrays = {name: npz[name] for name in npz.files}
    return summary, arrays


def _refuse_unusable(label: str, summary: dict) -> None:
    """Raise the InputError the child's summary calls for, if any."""
    status = summary["status"]
    if status == "unreadable":
        raise InputError(
            f"{label}: a damaged or truncated 3dm file (rhino3dm cannot read it; "
            "open it in Rhino and save it again)"
        )
    if status == "failed":
        raise InputError(f"{label}: cannot read the 3dm file: {summary['message']}")
    if summary["objects"] == 0:
        raise InputError(f"{label}: the 3dm file holds no objects")
    bad = summary["bad_face"]
    if bad is not None:
        named = f" {bad['name']!r}" if bad["name"] else ""
        raise InputError(
            f"{label}: object {bad['object']} (a {bad['kind']}{named}): face {bad['face']} "
            f"uses vertex {bad['index']}, but the mesh has {bad['n_vertices']} vertices"
        )
    unmeshed = summary["unmeshed"]
    if unmeshed:
        what = _describe(unmeshed)
        raise InputError(
            f"{label}: {what} without render meshes (rhino3dm cannot mesh a Brep itself); "
            "save the file in Rhino with render meshes (shade the model before saving, not "
            "SaveSmall), or run Mesh on them and save the meshes"
        )
    if summary["faces"] == 0:
        if summary["meshes"]:
            raise InputError(
                f"{label}: holds {_describe({'mesh': summary['meshes']})} but no faces"
            )
        hidden = {f"hidden {kind}": n for kind, n in summary["hidden"].items()}
        what = _describe({**summary["skipped"], **hidden}) or "nothing with faces"
        advice = "export a Mesh or save the Breps with render meshes"
        if any(kind in ("mesh", "Brep", "extrusion") for kind in summary["hidden"]):
            advice = "show the hidden meshes, or " + advice
        raise InputError(f"{label}: holds {what} and no meshes; {advice}")


# the plural of a kind of object, where it is not the singular and "s"
_PLURALS = {"mesh": "meshes", "hatch": "hatches", "hidden mesh": "hidden meshes"}


def _describe(counts: dict[str, int]) -> str:
    """``{"curve": 3, "point": 1}`` -> ``"3 curves and 1 point"``."""
    parts = []
    for kind, n in counts.items():
        if n:
            name = kind if n == 1 else _PLURALS.get(kind, kind + "s")
            parts.append(f"{n} {name}")
    if len(parts) > 1:
        return ", ".join(parts[:-1]) + " and " + parts[-1]
    return "".join(parts)


# ---------------------------------------------------------------------------- the child
# the kinds named in the messages, for the geometry types that hold no faces
_KIND_NAMES = {
    "Curve": "curve",
    "Point": "point",
    "PointSet": "point cloud",
    "Surface": "surface",
    "SubD": "SubD",
    "InstanceReference": "block instance",
    "Annotation": "annotation",
    "TextDot": "text dot",
    "Hatch": "hatch",
    "Light": "light",
    "ClipPlane": "clipping plane",
}


def _child_main(argv: Sequence[str]) -> None:
    """In the child: read the file, write a JSON summary line and an npz of the arrays."""
    path, memory_limit = argv[0], int(argv[1])
    # the results go to the original stdout; whatever openNURBS prints goes to stderr
    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    limit_memory(memory_limit)
    with out:
        model = rhino3dm.File3dm.Read(path)
        if model is None:
            out.write(json.dumps({"status": "unreadable"}).encode() + b"\n")
            return
        try:
            summary, pieces = _extract(model)
        except Exception as exc:  # rhino3dm choked on an object of a damaged file
            message = f"rhino3dm failed on it ({type(exc).__name__}: {exc})"
            out.write(json.dumps({"status": "failed", "message": message}).encode() + b"\n")
            return
        vertices, conn, offsets = _join(pieces)
        summary["faces"] = int(offsets.size - 1)
        out.write(json.dumps(summary).encode() + b"\n")
        buffer = io.BytesIO()
        np.savez(buffer, vertices=vertices, conn=conn, offsets=offsets)
        out.write(buffer.getbuffer())


def _visible_layers(model) -> list[bool]:
    """Per layer index: on, with every parent layer on."""
    layers = list(model.Layers)
    by_id = {str(layer.Id): layer for layer in layers}
    visible = []
    for layer in layers:
        on, parent, steps = bool(layer.Visible), layer, 0
        while on and steps < len(layers):
            parent = by_id.get(str(parent.ParentLayerId))
            if parent is None:
                break
            on, steps = bool(parent.Visible), steps + 1
        visible.append(on)
    return visible


def _extract(model):
    """The summary of the model's objects and the ``(vertices, conn, sizes)`` of each mesh."""
    layer_on = _visible_layers(model)
    skipped: Counter = Counter()
    hidden: Counter = Counter()
    unmeshed: Counter = Counter()
    pieces = []
    bad_face = None
    n_objects = 0
    for k, obj in enumerate(model.Objects):
        n_objects += 1
        geometry, attributes = obj.Geometry, obj.Attributes
        if isinstance(geometry, rhino3dm.Mesh):
            kind = "mesh"
        elif isinstance(geometry, rhino3dm.Brep):
            kind = "Brep"
        elif isinstance(geometry, rhino3dm.Extrusion):
            kind = "extrusion"
        else:
            kind = _KIND_NAMES.get(geometry.ObjectType.name, "other object")
        layer = attributes.LayerIndex
        # hidden, inside a block definition, or on a layer that is off
        if (
            not attributes.Visible
            or attributes.Mode not in (rhino3dm.ObjectMode.Normal, rhino3dm.ObjectMode.Locked)
            or (0 <= layer < len(layer_on) and not layer_on[layer])
        ):
            hidden[kind] += 1
            continue
        if kind == "mesh":
            meshes = [geometry]
        elif kind == "Brep":
            meshes = [
                geometry.Faces[i].GetMesh(rhino3dm.MeshType.Any) for i in range(len(geometry.Faces))
            ]
        elif kind == "extrusion":
            meshes = [geometry.GetMesh(rhino3dm.MeshType.Any)]
        else:
            skipped[kind] += 1
            continue
        if kind != "mesh" and (not meshes or any(m is None for m in meshes)):
            unmeshed[kind] += 1
            continue
        parts = [_mesh_arrays(m) for m in meshes]
        for part in parts:
            if bad_face is None and part[3] is not None:
                face, index = part[3]
                bad_face = {
                    "kind": kind,
                    "object": k,
                    "name": attributes.Name or "",
                    "face": face,
                    "index": index,
                    "n_vertices": int(part[0].shape[0]),
                }
        vertices, conn, sizes = _concatenate([part[:3] for part in parts])
        if kind != "mesh":  # the faces of a Brep meet at their shared edges' vertices
            vertices, conn = _weld_equal(vertices, conn)
        pieces.append((vertices, conn, sizes))
    summary = {
        "status": "ok",
        "objects": n_objects,
        "skipped": dict(skipped),
        "hidden": dict(hidden),
        "unmeshed": dict(unmeshed),
        "meshes": len(pieces),
        "bad_face": bad_face,
    }
    return summary, pieces


def _mesh_arrays(mesh):
    """A Rhino mesh's vertices (double precision where it has them), its faces as flat
    polygons (a face whose last two indices are equal is a triangle) and the first face with
    an index out of range, ``(face, index)``, or None."""
    points = mesh.Vertices.ToPoint3dArray()
    vertices = np.array([(q.X, q.Y, q.Z) for q in points], dtype=np.float64).reshape(-1, 3)
    quads = np.array(list(mesh.Faces), dtype=np.int64).reshape(-1, 4)
    triangle = quads[:, 2] == quads[:, 3]
    keep = np.ones(quads.shape, dtype=bool)
    keep[triangle, 3] = False
    conn = quads[keep]
    sizes = np.where(triangle, 3, 4).astype(np.int64)
    bad = None
    out_of_range = (quads < 0) | (quads >= vertices.shape[0])
    if out_of_range.any():
        face = int(np.flatnonzero(out_of_range.any(axis=1))[0])
        bad = (face, int(quads[face][out_of_range[face]][0]))
    return vertices, conn, sizes, bad


def _concatenate(parts):
    """Join ``(vertices, conn, sizes)`` parts into one, renumbering the vertex indices."""
    if not parts:
        return np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0, np.int64)
    shift = np.cumsum([0] + [v.shape[0] for v, _, _ in parts[:-1]])
    vertices = np.concatenate([v for v, _, _ in parts])
    conn = np.concatenate([c + s for (_, c, _), s in zip(parts, shift, strict=True)])
    sizes = np.concatenate([z for _, _, z in parts])
    return vertices, conn, sizes


def _weld_equal(vertices, conn):
    """Merge exactly equal vertices, keeping them in order of first appearance."""
    if vertices.shape[0] == 0:
        return vertices, conn
    _, first, inverse = np.unique(vertices, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return vertices[first[order]], rank[inverse.ravel()][conn]


def _join(pieces):
    vertices, conn, sizes = _concatenate(pieces)
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    return vertices.astype(np.float64), conn.astype(np.int64), offsets


# ---------------------------------------------------------------------------- writing
def write_model_3dm(
    path,
    *,
    units: str = "m",
    surface=None,
    mesh=None,
    polylines=(),
    beams=(),
    supports=None,
    forces=None,
    notes: str | None = None,
) -> None:
    """Write a model as a Rhino 3dm file (format 7), one layer for each kind of object.

    Layers are made only for what is given, each in its own colour; families are sub-layers
    (Rhino's nested layers, full names ``"Planar polylines::U"``, ``"Beams::V"``).
    Coordinates are written in double precision, as given: ``units`` only labels them.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; written to a temporary file beside it and moved into place.
    units : {"m", "cm", "mm", "ft", "in"}
        The model's unit system.
    surface : ((n, 3), (m, 3)) arrays, optional
        The design surface's vertices and triangles: a Mesh on layer ``"Design surface"``.
    mesh : ((n, 3) array, sequence of int arrays), optional
        The quad mesh's vertices and faces: a Mesh on layer ``"Quad mesh"``; triangles and
        quads are kept, a face of five or more vertices is fan-triangulated (Rhino meshes
        hold triangles and quads only).
    polylines : sequence of (name, family, points (k, 3), closed)
        Each a PolylineCurve named ``name`` on layer ``"Planar polylines::<family>"``; a
        closed one ends at its first point.
    beams : sequence of (name, family, points (p, 3), quads (q, 4))
        Each a Mesh named ``name`` on layer ``"Beams::<family>"``.
    supports : (k, 3) array, optional
        Point objects on layer ``"Supports"``.
    forces : ((e, 2, 3) segments, (e,) force densities), optional
        One LineCurve per edge on layer ``"Forces"``, named ``"w=<value>"`` and carrying the
        user string ``force_density``; compression (w > 0, Eq. 3) drawn blue, tension red.
    notes : str, optional
        Stored as the document user text ``notes`` (rhino3dm cannot write the file's Notes).

    Raises
    ------
    InputError
        For unknown units, arrays of the wrong shape, face indices out of range, a folder that
        does not exist or a file that cannot be written; the message names the file.
    """
    p = pathlib.Path(path)
    label = p.name or str(p)
    if units not in UNITS:
        raise InputError(f"{label}: unknown units {units!r}; use one of {', '.join(UNITS)}")
    try:
        model = _build_model(
            units=units,
            surface=surface,
            mesh=mesh,
            polylines=polylines,
            beams=beams,
            supports=supports,
            forces=forces,
            notes=notes,
        )
    except InputError as exc:
        raise InputError(f"{label}: {exc}") from None
    try:
        with replacing(p) as tmp:
            if not model.Write(os.fspath(tmp), WRITE_VERSION):
                raise OSError(f"rhino3dm could not write {tmp.name}")
    except FileNotFoundError:
        raise InputError(
            f"{label}: cannot write into {p.parent}: the folder does not exist"
        ) from None
    except OSError as exc:
        raise InputError(f"{label}: cannot write the file: {exc.strerror or exc}") from None


class _Layers:
    """The model's layers by full name, made on first use, each in the next colour."""

    def __init__(self, model):
        self.model = model
        self.index: dict[str, int] = {}

    def __call__(self, name: str, parent: str | None = None) -> int:
        full = name if parent is None else f"{parent}::{name}"
        if full not in self.index:
            layer = rhino3dm.Layer()
            layer.Name = name
            if parent is not None:
                layer.ParentLayerId = self.model.Layers[self(parent)].Id
            layer.Color = (*_LAYER_COLOURS[len(self.index) % len(_LAYER_COLOURS)], 255)
            self.index[full] = self.model.Layers.Add(layer)
        return self.index[full]


def _attributes(layer: int, name: str = "", colour=None) -> rhino3dm.ObjectAttributes:
    attributes = rhino3dm.ObjectAttributes()
    attributes.LayerIndex = layer
    if name:
        attributes.Name = name
    if colour is not None:
        attributes.ObjectColor = (*colour, 255)
        attributes.ColorSource = rhino3dm.ObjectColorSource.ColorFromObject
    return attributes


def _build_model(*, units, surface, mesh, polylines, beams, supports, forces, notes):
    model = rhino3dm.File3dm()
    model.Settings.ModelUnitSystem = UNITS[units]
    model.ApplicationName = "planarlines"
    layers = _Layers(model)
    if surface is not None:
        vertices, triangles = surface
        faces = _index_array(triangles, 3, "the design surface's triangles")
        rh = _rhino_mesh(vertices, list(faces), "the design surface")
        model.Objects.AddMesh(rh, _attributes(layers(SURFACE_LAYER), SURFACE_LAYER))
    if mesh is not None:
        vertices, faces = mesh
        rh = _rhino_mesh(vertices, faces, "the quad mesh")
        model.Objects.AddMesh(rh, _attributes(layers(MESH_LAYER), MESH_LAYER))
    for name, family, points, closed in polylines:
        pts = _points(points, f"polyline {name!r}")
        if pts.shape[0] < 2:
            raise InputError(f"polyline {name!r} has {pts.shape[0]} points; it needs two")
        if closed and not np.array_equal(pts[0], pts[-1]):
            pts = np.concatenate([pts, pts[:1]])
        curve = rhino3dm.PolylineCurve([rhino3dm.Point3d(*q) for q in pts.tolist()])
        model.Objects.AddCurve(curve, _attributes(layers(str(family), POLYLINES_LAYER), name))
    for name, family, points, quads in beams:
        faces = _index_array(quads, 4, f"beam {name!r}'s quads")
        rh = _rhino_mesh(points, list(faces), f"beam {name!r}")
        model.Objects.AddMesh(rh, _attributes(layers(str(family), BEAMS_LAYER), name))
    if supports is not None:
        layer = layers(SUPPORTS_LAYER)
        for q in _points(supports, "the supports").tolist():
            model.Objects.AddPoint(rhino3dm.Point3d(*q), _attributes(layer))
    if forces is not None:
        _add_forces(model, layers(FORCES_LAYER), *forces)
    if notes:
        model.Strings["notes"] = str(notes)
    return model


def _add_forces(model, layer: int, segments, values) -> None:
    seg = np.asarray(segments, dtype=np.float64)
    w = np.asarray(values, dtype=np.float64).ravel()
    if seg.ndim != 3 or seg.shape[1:] != (2, 3) or seg.shape[0] != w.size:
        raise InputError(
            f"forces need segments (e, 2, 3) and e values, got {seg.shape} and {w.size}"
        )
    if not (np.isfinite(seg).all() and np.isfinite(w).all()):
        raise InputError("the forces hold a value that is not a finite number")
    for (a, b), value in zip(seg.tolist(), w.tolist(), strict=True):
        colour = COMPRESSION_RGB if value > 0 else TENSION_RGB if value < 0 else ZERO_FORCE_RGB
        attributes = _attributes(layer, f"w={value:.4g}", colour)
        attributes.SetUserString("force_density", repr(value))
        line = rhino3dm.LineCurve(rhino3dm.Point3d(*a), rhino3dm.Point3d(*b))
        model.Objects.AddCurve(line, attributes)


def _points(points, what: str) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InputError(f"{what} need shape (k, 3), got {pts.shape}")
    if not np.isfinite(pts).all():
        raise InputError(f"{what} hold a coordinate that is not a finite number")
    return pts


def _index_array(faces, width: int, what: str) -> np.ndarray:
    f = np.asarray(faces)
    if f.size == 0:
        f = f.reshape(0, width)
    if f.ndim != 2 or f.shape[1] != width or not np.issubdtype(f.dtype, np.integer):
        raise InputError(f"{what} need integer shape (m, {width}), got {f.shape} {f.dtype}")
    return f.astype(np.int64)


def _rhino_mesh(vertices, faces, what: str) -> rhino3dm.Mesh:
    """A Rhino mesh with double-precision vertices; polygons of 5+ vertices as fans."""
    v = _points(vertices, f"{what}'s vertices")
    rh = rhino3dm.Mesh()
    for x, y, z in v.tolist():
        rh.Vertices.AddPoint3d(x, y, z)  # AddPoint3d keeps the double-precision copy
    for k, face in enumerate(faces):
        idx = np.asarray(face).ravel()
        if idx.size < 3 or not np.issubdtype(idx.dtype, np.integer):
            raise InputError(f"{what}: face {k} is not a polygon of 3 or more vertex indices")
        outside = idx[(idx < 0) | (idx >= v.shape[0])]
        if outside.size:
            raise InputError(
                f"{what}: face {k} uses vertex {int(outside[0])}, "
                f"but there are {v.shape[0]} vertices"
            )
        ids = idx.tolist()
        if len(ids) <= 4:
            rh.Faces.AddFace(*ids)
        else:
            for i in range(1, len(ids) - 1):
                rh.Faces.AddFace(ids[0], ids[i], ids[i + 1])
    rh.Normals.ComputeNormals()
    return rh


if __name__ == "__main__":  # the reading child of read_3dm
    _child_main(sys.argv[1:])
