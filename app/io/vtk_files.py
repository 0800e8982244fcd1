"""Legacy VTK and XML VTP files checked before VTK reads them, and VTK read in a child process.

VTK's readers trust their input: an out-of-range cell index makes them crash, a huge declared
grid abort, a damaged array allocate without bound.  :func:`read_vtk` therefore checks the
header and, for legacy ``.vtk`` files, the geometry sections' counts against the file's size and
the limits of :mod:`app.io.mesh_readers` (:data:`~app.io.mesh_readers.MAX_TRIANGLES`,
:data:`~app.io.mesh_readers.MAX_VERTICES`) first; then VTK reads the file in a child process
with a time and a memory limit (as :func:`app.io.rhino.read_3dm` reads 3dm files), and a crash
or a hang becomes a :class:`~app.io.mesh_readers.GarbledFile`.

The child is this module run as a script, ``python -m app.io.vtk_files PATH MEMORY FOLDER``: it
reads the file with VTK under the memory limit, checks every cell's point indices, and writes
the surface's arrays (``mesh.npz``) and a ``status.json`` to the folder.

:func:`read_vtk` returns the flat polygon form of :func:`app.io.surfaces.parse_obj`: vertices
``(n, 3)`` of float64, the faces' vertex indices in a row ``(k,)`` and their start offsets
``(m + 1,)``, int64.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import re
import signal
import subprocess
import sys
import tempfile
from collections.abc import Sequence

import numpy as np

from app.io.child_limits import limit_memory
from app.io.mesh_readers import GarbledFile, ascii_numbers, check_mesh_size

__all__ = ["read_vtk"]

# the VTK child is stopped after this many seconds, or when it has taken this much memory
# beyond what it needs to start (a real file needs well under 10 times its size)
VTK_BASE_SECONDS, VTK_SECONDS_PER_MB = 60.0, 2.0
VTK_BASE_MEMORY, VTK_MEMORY_PER_FILE_BYTE = 1024**3, 20


# ---------------------------------------------------------------------------- the checks
_VTK_MAGIC = b"# vtk DataFile Version"
_VTK_DATASETS = ("POLYDATA", "UNSTRUCTURED_GRID", "STRUCTURED_GRID", "STRUCTURED_POINTS",
                 "RECTILINEAR_GRID")  # fmt: skip
# the values of a legacy binary file (big-endian); other types are not walked past
_VTK_TYPES = {
    "unsigned_char": "u1", "char": "i1", "unsigned_short": "u2", "short": "i2",
    "unsigned_int": "u4", "int": "i4", "float": "f4", "double": "f8", "vtkidtype": "i4",
    "vtktypeint64": "i8", "vtktypeuint64": "u8", "vtktypeint32": "i4", "vtktypeuint32": "u4",
    "vtktypeint16": "i2", "vtktypeuint16": "u2", "vtktypeint8": "i1", "vtktypeuint8": "u1",
    "vtktypefloat32": "f4", "vtktypefloat64": "f8",
}  # fmt: skip
_VTK_CELLS = ("VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS", "CELLS")
_VTK_KEYWORDS = re.compile(
    rb"(?mi)^[ \t]*(POINTS|VERTICES|LINES|POLYGONS|TRIANGLE_STRIPS|CELLS|CELL_TYPES|OFFSETS"
    rb"|CONNECTIVITY|DIMENSIONS|SPACING|ORIGIN|ASPECT_RATIO|[XYZ]_COORDINATES|METADATA|FIELD"
    rb"|POINT_DATA|CELL_DATA)\b[^\n]*"
)
_VTP_PIECE = re.compile(rb"<Piece\b([^>]*)>")


def read_vtk(
    path, *, time_limit: float | None = None, memory_limit: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices, faces and offsets of a legacy ``.vtk`` or XML ``.vtp`` file's surface.

    The header is checked here (for legacy files also the geometry sections' counts against the
    file's size and the limits; for VTP files the pieces' counts against the limits); then VTK
    reads the file in a child process that checks every cell's point indices before building
    the surface (:meth:`pyvista.DataSet.extract_surface` for grids).

    Parameters
    ----------
    path : str or os.PathLike
        The file; ``.vtp`` is read as XML PolyData, anything else as legacy VTK.
    time_limit, memory_limit : optional
        Seconds and bytes (beyond its start) the child may take; by default
        :data:`VTK_BASE_SECONDS` + :data:`VTK_SECONDS_PER_MB` per MB and
        :data:`VTK_BASE_MEMORY` + :data:`VTK_MEMORY_PER_FILE_BYTE` times the file's size.

    Raises
    ------
    GarbledFile
        A damaged header or section, counts the file cannot hold, a cell index out of range,
        nothing VTK can read, or a child that crashed, ran out of memory or time.
    MeshTooLarge
        Over :data:`~app.io.mesh_readers.MAX_VERTICES` points or
        :data:`~app.io.mesh_readers.MAX_TRIANGLES` polygons or cells.
    """
    p = pathlib.Path(path)
    data = p.read_bytes()
    (_check_vtp if p.suffix.lower() == ".vtp" else _check_legacy_vtk)(data)
    size = len(data)
    del data  # the child reads the file itself
    if time_limit is None:
        time_limit = VTK_BASE_SECONDS + VTK_SECONDS_PER_MB * size / 1e6
    if memory_limit is None:
        memory_limit = VTK_BASE_MEMORY + VTK_MEMORY_PER_FILE_BYTE * size
    return _read_vtk_in_child(p, time_limit=time_limit, memory_limit=memory_limit)


def _check_vtp(data: bytes) -> None:
    head = re.match(rb"\s*(<\?xml[^>]*>\s*)?<VTKFile\b([^>]*)>", data[:4096])
    if head is None or re.search(rb"""\btype\s*=\s*["']PolyData["']""", head.group(2)) is None:
        raise GarbledFile(
            'not a VTK PolyData file (it does not start with <VTKFile type="PolyData">)'
        )
    appended = data.find(b"<AppendedData")  # raw binary follows: not to be searched
    points = polygons = pieces = 0
    for match in _VTP_PIECE.finditer(data, 0, appended if appended >= 0 else len(data)):
        pieces += 1
        attributes = dict(re.findall(rb"""(\w+)\s*=\s*["']([^"']*)["']""", match.group(1)))
        counts = {}
        for name in ("NumberOfPoints", "NumberOfPolys", "NumberOfStrips"):
            word = attributes.get(name.encode(), b"0")
            if not re.fullmatch(rb"[0-9]{1,30}", word.strip()):
                raise GarbledFile(
                    f"piece {pieces}: {name}={word.decode('ascii', 'replace')!r} is not a count"
                )
            counts[name] = int(word)
        points += counts["NumberOfPoints"]
        polygons += counts["NumberOfPolys"] + counts["NumberOfStrips"]
    if not pieces:
        raise GarbledFile("the file holds no <Piece>")
    check_mesh_size(points, polygons, "declared in its pieces")


def _check_legacy_vtk(data: bytes) -> None:
    """Check a legacy file's header, its geometry sections' counts against its size and the
    limits, and its cells' point indices; attribute data (and, in a binary file, anything after
    a section of a type it cannot size) is left to the child's limits."""
    if not data.startswith(_VTK_MAGIC):
        raise GarbledFile(f"not a legacy VTK file (it does not start with {_VTK_MAGIC.decode()!r})")
    lines, pos = [], 0
    for _ in range(3):  # the version, the title, ASCII or BINARY
        end = data.find(b"\n", pos, pos + 1024)
        if end < 0:
            raise GarbledFile("the header is not three lines of text")
        lines.append(data[pos:end].decode("ascii", "replace").strip())
        pos = end + 1
    try:
        version = float(lines[0][len(_VTK_MAGIC) :].split()[0])
    except (ValueError, IndexError):
        raise GarbledFile(f"a version line without a version: {lines[0]!r}") from None
    mode = lines[2].upper()
    if mode not in ("ASCII", "BINARY"):
        raise GarbledFile(f"the third line says {lines[2][:40]!r}, not ASCII or BINARY")
    while data[pos : pos + 1] in (b" ", b"\t", b"\r", b"\n"):
        pos += 1
    end = data.find(b"\n", pos, pos + 256)
    words = _words(data[pos : end if end >= 0 else pos + 256])
    pos = end + 1 if end >= 0 else len(data)
    if not words or words[0] != "DATASET" or len(words) < 2:
        raise GarbledFile("no 'DATASET' line after the header")
    words[1] = words[1].upper()
    if words[1] not in _VTK_DATASETS:
        raise GarbledFile(
            f"a dataset of type {words[1][:40]!r}, not one of {', '.join(_VTK_DATASETS)}"
        )
    dataset = words[1]
    walk = _LegacyWalk(data, binary=mode == "BINARY")
    points, triangles, pending, grid = 0, 0, [], None
    while True:
        words, pos = walk.keyword(pos)
        if not words or words[0] in ("POINT_DATA", "CELL_DATA"):
            break  # attribute data: the child's limits guard it
        key, numbers = words[0], _counts(words)
        if key in ("SPACING", "ORIGIN", "ASPECT_RATIO"):
            continue
        if key == "DIMENSIONS":
            if len(numbers) != 3 or min(numbers) < 1:
                raise GarbledFile(f"DIMENSIONS {' '.join(words[1:4])}: three counts of 1 or more")
            sides = [d - 1 for d in numbers if d > 1]  # the boundary's quads, two triangles each
            quads = math.prod(sides) if len(sides) == 2 else 0
            if len(sides) == 3:
                quads = 2 * (sides[0] * sides[1] + sides[1] * sides[2] + sides[0] * sides[2])
            grid = numbers
            shown = " x ".join(map(str, grid))
            check_mesh_size(math.prod(grid), 2 * quads, f"a grid of {shown} points")
        elif key == "POINTS" or key.endswith("_COORDINATES"):
            n = _count(numbers, 0, words)
            # a grid's points are read by their place in the grid: they must all be there
            needs = None
            if grid is not None and key != "POINTS":
                needs = grid["XYZ".index(key[0])]
            elif grid is not None and dataset == "STRUCTURED_GRID":
                needs = math.prod(grid)
            if needs is not None and n != needs:
                shown = " x ".join(map(str, grid))
                raise GarbledFile(f"{key} {n}: a grid of {shown} points needs {needs:,}")
            points = n if key == "POINTS" else points
            check_mesh_size(points, 0, "declared in its header")
            pos = walk.skip(pos, (3 if key == "POINTS" else 1) * n, words[2:3], key)
        elif key in _VTK_CELLS:
            n, size = _count(numbers, 0, words), _count(numbers, 1, words)
            if version >= 5:  # the counts of the OFFSETS and CONNECTIVITY arrays that follow
                pending, offsets = [("OFFSETS", n), ("CONNECTIVITY", size)], None
                cells = max(n - 1, 0)
            else:  # each cell its point count, then its points
                if n > size:
                    raise GarbledFile(
                        f"{key} {n} {size}: {n:,} cells cannot fit in {size:,} numbers"
                    )
                end = walk.skip(pos, size, ["int"], key)
                _check_counted_cells(walk.values(pos, end, size, "int", key), n, points, key)
                pos, cells = end, n
            if key in ("POLYGONS", "TRIANGLE_STRIPS"):  # a polygon of k points: k - 2 triangles
                triangles += max(size - 2 * cells - (0 if version >= 5 else cells), cells)
            elif key == "CELLS":
                triangles += cells
            check_mesh_size(points, triangles, "declared in its header")
        elif key in ("OFFSETS", "CONNECTIVITY"):
            if not pending or pending[0][0] != key:
                raise GarbledFile(f"an {key} array without the cells line before it")
            n = pending.pop(0)[1]
            end = walk.skip(pos, n, words[1:2], key)
            values = walk.values(pos, end, n, words[1] if len(words) > 1 else "", key)
            if key == "OFFSETS":
                offsets = values
            elif offsets is not None and values is not None:
                _check_cells(offsets.astype(np.int64), values.astype(np.int64), points)
            pos = end
        elif key == "CELL_TYPES":
            pos = walk.skip(pos, _count(numbers, 0, words), ["int"], key)
        else:  # METADATA or FIELD: their layout is not walked here
            if walk.binary:
                break
    # nothing to return: the child reads the file


def _words(line: bytes) -> list[str]:
    """The words of a line of text, the first upper-cased; none for a line that is not text."""
    try:
        words = line.decode("ascii").split()
    except UnicodeDecodeError:
        return []
    return [words[0].upper(), *words[1:]] if words else []


def _counts(words: list[str]) -> list[int]:
    return [int(w) for w in words[1:] if re.fullmatch(r"-?[0-9]{1,30}", w)]


def _count(numbers: list[int], i: int, words: list[str]) -> int:
    if len(numbers) <= i or numbers[i] < 0:
        raise GarbledFile(f"the line {' '.join(words)[:60]!r} lacks a count of 0 or more")
    return numbers[i]


class _LegacyWalk:
    """Finding a legacy file's sections: by their sizes in a binary file, by their keywords in
    an ASCII one (where a section's numbers need at least two bytes each)."""

    def __init__(self, data: bytes, *, binary: bool):
        self.data, self.binary = data, binary

    def keyword(self, pos: int) -> tuple[list[str], int]:
        """The words (the first upper-cased) of the next section line and the position after
        it; no words at the end of the file."""
        data = self.data
        if not self.binary:  # the next line that starts with a keyword
            match = _VTK_KEYWORDS.search(data, pos)
            if match is None:
                return [], len(data)
            return _words(match.group(0)), match.end() + 1
        while pos < len(data) and data[pos] in b" \t\r\n":
            pos += 1
        if pos >= len(data):
            return [], pos
        end = data.find(b"\n", pos, pos + 256)
        if end < 0 and len(data) - pos < 256:
            end = len(data)
        words = _words(data[pos:end]) if end >= 0 else []
        if not words:
            raise GarbledFile(f"no section keyword where one belongs (byte {pos:,})")
        return words, end + 1

    def skip(self, pos: int, n_values: int, dtype: list[str], key: str) -> int:
        """The position after ``n_values`` values of ``dtype`` from ``pos``."""
        data = self.data
        if self.binary:
            code = _VTK_TYPES.get(dtype[0].lower()) if dtype else None
            if code is None:
                return len(data)  # a type not walked past: stop checking here
            end = pos + n_values * np.dtype(code).itemsize
            if end > len(data):
                raise GarbledFile(
                    f"{key} declares {n_values:,} values ({end - pos:,} bytes), but the file "
                    f"has {len(data) - pos:,} bytes left (it is truncated or damaged)"
                )
            return end
        match = _VTK_KEYWORDS.search(data, pos)
        end = match.start() if match else len(data)
        if 2 * n_values - 1 > end - pos:
            raise GarbledFile(
                f"{key} declares {n_values:,} values, but its section has {end - pos:,} bytes "
                "(it is truncated or damaged)"
            )
        return end

    def values(self, pos: int, end: int, n_values: int, dtype: str, key: str):
        """The ``n_values`` integers of a cell section between ``pos`` and ``end``; None for a
        binary section of a type not walked past."""
        if self.binary:
            code = _VTK_TYPES.get(dtype.lower())
            if code is None:  # not walked past (see skip)
                return None
            if code[0] == "f":
                raise GarbledFile(f"{key} holds values of type {dtype!r}, not integers")
            return np.frombuffer(self.data, np.dtype(">" + code), count=n_values, offset=pos)
        values = ascii_numbers(self.data[pos:end], 0, n_values + 1)
        if values.size != n_values:
            raise GarbledFile(
                f"{key} declares {n_values:,} values, its section holds {values.size:,}"
            )
        if (values != np.floor(values)).any():
            raise GarbledFile(f"{key} holds a value that is not an integer")
        return values


def _check_counted_cells(values, n_cells: int, n_points: int, key: str) -> None:
    """Cells stored as counts and points (``3 i j k 4 i j k l ...``) that a reader can walk:
    as many as declared, using all the numbers, every point below ``n_points``."""
    if values is None:
        return
    size = values.size
    width = int(values[0]) + 1 if size else 1
    if width >= 1 and n_cells * width == size and np.all(values[::width] == width - 1):
        starts = np.arange(n_cells, dtype=np.int64) * width  # all cells alike: one view
    else:
        starts, p = np.empty(n_cells, np.int64), 0
        for c in range(n_cells):
            if p >= size:
                raise GarbledFile(f"{key}: the numbers end inside cell {c} of {n_cells:,}")
            k = int(values[p])
            if k < 0:
                raise GarbledFile(f"{key}: cell {c} has {k} points")
            starts[c], p = p, p + 1 + k
        if p != size:
            raise GarbledFile(
                f"{key}: {n_cells:,} cells take {p:,} numbers, not the {size:,} declared"
            )
    lengths = values[starts].astype(np.int64)
    is_point = np.ones(size, bool)
    is_point[starts] = False
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    _check_cells(offsets, values[is_point].astype(np.int64), n_points)


def _check_cells(offsets, conn, n_points: int, types=None) -> None:
    """Cells given by ``offsets`` into ``conn`` that VTK's filters can walk safely."""
    if offsets.size == 0:
        offsets = np.zeros(1, np.int64)
    sizes = np.diff(offsets)
    if offsets[0] != 0 or offsets[-1] != conn.size or (sizes < 0).any():
        raise GarbledFile("the cells' offsets do not rise from 0 to the number of cell points")
    bad = np.flatnonzero((conn < 0) | (conn >= n_points))
    if bad.size:
        cell = int(np.searchsorted(offsets, bad[0], side="right")) - 1
        raise GarbledFile(
            f"cell {cell} refers to point {int(conn[bad[0]])}, but the file has {n_points:,} points"
        )
    if types is None:
        return
    types = np.asarray(types, np.int64)
    expected = np.full(types.size, -1, np.int64)
    for kind, size in _CELL_SIZES.items():
        expected[types == kind] = size
    unknown = np.flatnonzero((expected < 0) & ~np.isin(types, _ANY_SIZE))
    if unknown.size:
        cell = int(unknown[0])
        raise GarbledFile(f"cell {cell} is of VTK type {int(types[cell])}, which is not read here")
    wrong = np.flatnonzero((expected >= 0) & (expected != sizes))
    if wrong.size:
        cell = int(wrong[0])
        raise GarbledFile(
            f"cell {cell} (VTK type {int(types[cell])}) has {int(sizes[cell])} points, "
            f"not {int(expected[cell])}"
        )


def _read_vtk_in_child(path: pathlib.Path, *, time_limit: float, memory_limit: int):
    """Run :func:`_child_main` on ``path`` in a fresh interpreter; its arrays."""
    root = pathlib.Path(__file__).resolve().parents[2]  # the folder holding the app package
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(root), env.get("PYTHONPATH")]))
    allowed = f"the {memory_limit / 2**20:.0f} MB allowed"
    with tempfile.TemporaryDirectory(prefix="planarlines-vtk-") as tmp:
        folder = pathlib.Path(tmp)
        command = [sys.executable, "-m", "app.io.vtk_files", os.fspath(path.resolve())]
        command += [str(memory_limit), os.fspath(folder)]
        with open(folder / "stderr", "w+b") as stderr:
            try:
                done = subprocess.run(
                    command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                    stderr=stderr, timeout=time_limit, env=env, check=False,
                )  # fmt: skip
            except subprocess.TimeoutExpired:
                raise GarbledFile(
                    f"the VTK reader did not finish in {time_limit:.0f} s; the file is "
                    "probably damaged"
                ) from None
            stderr.seek(max(0, stderr.seek(0, os.SEEK_END) - 65536))
            tail = stderr.read().decode("utf-8", "replace")
        if any(sign in tail for sign in ("MemoryError", "bad_alloc", "Unable to allocate")):
            raise GarbledFile(f"reading it needs more memory than {allowed}")
        if done.returncode < 0:
            try:
                name = signal.Signals(-done.returncode).name
            except ValueError:
                name = f"signal {-done.returncode}"
            raise GarbledFile(
                f"the reader crashed ({name}); the file is damaged, or reading it needs more "
                f"than {allowed}"
            )
        if done.returncode != 0:
            last = tail.strip().splitlines()[-1:] or [f"exit code {done.returncode}"]
            if "Traceback" in tail:  # the child's Python failed: a fault of this module
                raise RuntimeError(f"{path.name}: the VTK reader failed: {last[0]}")
            raise GarbledFile(
                f"the reader crashed (exit code {done.returncode}); the file is probably damaged"
            )
        status = json.loads((folder / "status.json").read_text(encoding="utf-8"))
        if status["status"] != "ok":
            raise GarbledFile(status["message"])
        with np.load(folder / "mesh.npz", allow_pickle=False) as npz:
            return npz["vertices"], npz["conn"], npz["offsets"]


# ---------------------------------------------------------------------------- the child
# the point count of each fixed-size VTK cell type; POLY_VERTEX (2), POLY_LINE (4),
# TRIANGLE_STRIP (6) and POLYGON (7) take any number
_CELL_SIZES = {
    1: 1, 3: 2, 5: 3, 8: 4, 9: 4, 10: 4, 11: 8, 12: 8, 13: 6, 14: 5, 15: 10, 16: 12,
    21: 3, 22: 6, 23: 8, 24: 10, 25: 20, 26: 15, 27: 13, 28: 9, 29: 27, 30: 6, 31: 12,
    32: 18, 33: 24, 34: 7, 35: 4, 37: 19,
}  # fmt: skip
_ANY_SIZE = (2, 4, 6, 7)


def _child_main(argv: Sequence[str]) -> None:
    """In the child: read the file with VTK, check its cells, write its surface's arrays."""
    path, memory_limit, folder = argv[0], int(argv[1]), pathlib.Path(argv[2])
    # everything loaded before the memory limit: a library mapped later might not fit
    import vtkmodules.util.numpy_support  # noqa: F401
    import vtkmodules.vtkFiltersCore  # noqa: F401
    import vtkmodules.vtkFiltersGeometry  # noqa: F401
    from vtkmodules.vtkCommonCore import vtkOutputWindow, vtkStringOutputWindow
    from vtkmodules.vtkIOLegacy import vtkDataSetReader
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    log = vtkStringOutputWindow()  # VTK reports failure by printing: keep it to judge
    vtkOutputWindow.SetInstance(log)
    limit_memory(memory_limit)
    try:
        reader = vtkXMLPolyDataReader() if path.lower().endswith(".vtp") else vtkDataSetReader()
        reader.SetFileName(path)
        reader.Update()
        errors = re.findall(
            r"ERROR: In [^\n]*\n[^\n]*?\(0x[0-9a-fA-F]+\): ([^\n]*)", log.GetOutput()
        )
        if any("allocate" in error for error in errors):
            raise MemoryError
        if errors:  # a partial dataset, as far as the reader got
            raise GarbledFile(f"VTK's reader says: {errors[0][:200]}")
        mesh = reader.GetOutputDataObject(0)
        if mesh is None or not mesh.IsA("vtkDataSet"):
            raise GarbledFile("unreadable, or it holds no points")
        arrays = _surface_arrays(mesh)
    except GarbledFile as exc:
        status = {"status": "garbled", "message": str(exc)}
    except MemoryError:
        allowed = f"the {memory_limit / 2**20:.0f} MB allowed"
        status = {"status": "garbled", "message": f"reading it needs more memory than {allowed}"}
    else:
        np.savez(folder / "mesh.npz", **arrays)
        status = {"status": "ok"}
    (folder / "status.json").write_text(json.dumps(status), encoding="utf-8")


def _surface_arrays(mesh) -> dict:
    """The vertices, conn and offsets of a VTK dataset's surface, its cells checked first."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkFiltersCore import vtkTriangleFilter
    from vtkmodules.vtkFiltersGeometry import vtkDataSetSurfaceFilter

    def flat(cells):
        return (
            vtk_to_numpy(cells.GetOffsetsArray()).astype(np.int64),
            vtk_to_numpy(cells.GetConnectivityArray()).astype(np.int64),
        )

    n = mesh.GetNumberOfPoints()
    if n == 0:
        raise GarbledFile("unreadable, or it holds no points")
    if mesh.IsA("vtkPolyData"):
        for cells in (mesh.GetVerts(), mesh.GetLines(), mesh.GetPolys(), mesh.GetStrips()):
            _check_cells(*flat(cells), n)
    elif mesh.IsA("vtkUnstructuredGrid"):
        if mesh.GetCells() is not None:
            types = vtk_to_numpy(mesh.GetCellTypesArray())
            _check_cells(*flat(mesh.GetCells()), n, types)
    if not mesh.IsA("vtkPolyData"):  # a grid: its outer surface
        surface = vtkDataSetSurfaceFilter()
        surface.SetInputData(mesh)
        surface.Update()
        mesh = surface.GetOutput()
    if mesh.GetNumberOfStrips():
        triangles = vtkTriangleFilter()
        triangles.SetInputData(mesh)
        triangles.Update()
        mesh = triangles.GetOutput()
    offsets, conn = flat(mesh.GetPolys())
    points = mesh.GetPoints()
    vertices = np.zeros((0, 3)) if points is None else vtk_to_numpy(points.GetData())
    return {
        "vertices": np.asarray(vertices, dtype=np.float64).reshape(-1, 3),
        "conn": conn,
        "offsets": offsets if offsets.size else np.zeros(1, np.int64),
    }


if __name__ == "__main__":  # the reading child of read_vtk
    _child_main(sys.argv[1:])
