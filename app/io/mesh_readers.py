"""Mesh files read without trusting them: PLY and STL in numpy, and the size checks of every format.

A reference surface comes from elsewhere (a CAD program, a scanner, a download), so these
readers take every file as hostile.  The counts a header declares are checked against the
file's size before anything is allocated, every vertex index against the vertices, and no file
may give more than :data:`MAX_TRIANGLES` triangles or :data:`MAX_VERTICES` vertices, judged from
the header or a cheap count of the raw bytes before parsing (:func:`check_mesh_size`, with
:func:`count_obj_lines` and :func:`read_off_counts` for the formats parsed in
:mod:`app.io.surfaces`).  A damaged file raises :class:`GarbledFile`, one over the limits
:class:`MeshTooLarge`; :func:`app.io.surfaces.load_surface` turns either into one InputError
naming the file.

* :func:`read_ply` reads ASCII and binary PLY (both byte orders).  Faces whose lists all have
  the length of the first face (triangles, quads) are one strided view of the bytes; mixed
  polygons are walked face by face, as many faces as the header declares and the file holds.
* :func:`read_stl` reads binary STL (the triangle count must give the file's size exactly) and
  ASCII STL (keywords all lower or all upper case), three corners per facet.
* :func:`ascii_numbers` parses a run of whitespace-separated numbers in bounded chunks, for
  these readers and for the legacy VTK checks of :mod:`app.io.vtk_files`.

Legacy VTK and VTP files are checked and read (by VTK, in a child process) in
:mod:`app.io.vtk_files`, with the same limits and exceptions.

Both readers return the flat polygon form of :func:`app.io.surfaces.parse_obj`: vertices
``(n, 3)`` of float64, the faces' vertex indices in a row ``(k,)`` and their start offsets
``(m + 1,)``, int64.
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Sequence

import numpy as np

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_TRIANGLES",
    "MAX_VERTICES",
    "GarbledFile",
    "MeshTooLarge",
    "ascii_numbers",
    "check_mesh_size",
    "count_obj_lines",
    "read_off_counts",
    "read_ply",
    "read_stl",
]

# a reference surface is an architect's roof, not a scan: a mesh of more triangles than this
# is refused (from its header's counts before parsing), with advice to decimate it
MAX_TRIANGLES = 2_000_000
MAX_VERTICES = 3 * MAX_TRIANGLES  # every triangle its own three corners, as STL stores them
MAX_FILE_BYTES = 1 << 30  # an ASCII STL of MAX_TRIANGLES facets is about 500 MB

_DECIMATE = (
    "decimate the mesh in the CAD program (Rhino: ReduceMesh, Blender: Decimate) "
    "and export it again"
)


class GarbledFile(Exception):
    """A file a parser cannot read; the callers turn it into an InputError naming the file."""


class MeshTooLarge(Exception):
    """A mesh over :data:`MAX_TRIANGLES` or :data:`MAX_VERTICES`; the message says by how much."""


def check_mesh_size(n_vertices: int, n_triangles: int, counted: str) -> None:
    """Raise :class:`MeshTooLarge` for a mesh over the limits; ``counted`` says, for the
    message, where the numbers come from ("declared in its header")."""
    for n, limit, what in (
        (n_triangles, MAX_TRIANGLES, "triangles"),
        (n_vertices, MAX_VERTICES, "vertices"),
    ):
        if n > limit:
            raise MeshTooLarge(
                f"too large: {n:,} {what} ({counted}), more than the {limit:,} a reference "
                f"surface may have; {_DECIMATE}"
            )


def count_obj_lines(raw: bytes) -> tuple[int, int]:
    """The number of ``v`` and ``f`` lines of an OBJ file's bytes, counted without parsing."""
    vertices = raw.count(b"\nv ") + raw.startswith(b"v ")
    faces = raw.count(b"\nf ") + raw.startswith(b"f ")
    return vertices, faces


def read_off_counts(raw: bytes) -> tuple[int, int] | None:
    """The vertex and face counts an OFF header declares, or None where it cannot be read
    (:func:`app.io.surfaces.parse_off` then says why)."""
    text = raw[:4096].decode("ascii", "replace")
    words = " ".join(line.split("#", 1)[0] for line in text.splitlines()).split()
    if len(words) < 3 or not words[0].endswith("OFF"):
        return None
    try:
        return int(words[1]), int(words[2])
    except ValueError:
        return None


def ascii_numbers(data: bytes, start: int, limit: int, chunk: int = 1 << 23) -> np.ndarray:
    """The whitespace-separated numbers of ``data[start:]``, parsed in chunks until there are at
    least ``limit`` (or the data ends), so that trailing junk costs no memory."""
    parts, total, pos, n = [], 0, start, len(data)
    while pos < n and total < limit:
        end = min(pos + chunk, n)
        if end < n:  # cut after the last separator, not inside a number
            end = 1 + max(data.rfind(space, pos, end) for space in (b" ", b"\n", b"\r", b"\t"))
            if end <= pos:
                raise GarbledFile(f"a word of more than {chunk:,} bytes where numbers belong")
        try:
            part = np.fromstring(data[pos:end], sep=" ")
        except ValueError:
            raise GarbledFile("something that is not a number where numbers belong") from None
        parts.append(part)
        total, pos = total + part.size, end
    return np.concatenate(parts) if parts else np.zeros(0)


# ---------------------------------------------------------------------------- PLY
_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
_PLY_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}
PLY_HEADER_BYTES = 1 << 20
_FACE_LISTS = ("vertex_indices", "vertex_index")


class _Property:
    """A PLY property: a scalar of ``dtype``, or a list of them after a ``count`` integer."""

    def __init__(self, name: str, dtype: np.dtype, count: np.dtype | None = None):
        self.name, self.dtype, self.count = name, dtype, count
        if count is not None:
            self.unpack = struct.Struct(count.byteorder.replace("|", "<") + count.char).unpack_from


class _Element:
    def __init__(self, name: str, count: int):
        self.name, self.count = name, count
        self.properties: list[_Property] = []


def _ply_header(data: bytes) -> tuple[str, list[_Element], int]:
    """The byte order (``""`` for ASCII), the elements and where the data starts."""
    if not data.startswith(b"ply"):
        raise GarbledFile("not a PLY file (it does not start with 'ply')")
    order, elements, pos, lineno = None, [], 0, 0
    while True:
        end = data.find(b"\n", pos, PLY_HEADER_BYTES)
        if end < 0:
            raise GarbledFile("no 'end_header' line in the first 1 MB of the file")
        lineno += 1
        try:
            words = data[pos:end].decode("ascii").split()
        except UnicodeDecodeError:
            raise GarbledFile(f"header line {lineno} is not text") from None
        pos = end + 1
        if lineno == 1:
            if words != ["ply"]:
                raise GarbledFile("not a PLY file (its first line is not 'ply')")
            continue
        key = words[0] if words else ""
        if key in ("", "comment", "obj_info"):
            continue
        if key == "end_header":
            break
        where = f"header line {lineno}"
        if key == "format":
            if len(words) != 3 or words[1] not in _PLY_FORMATS:
                raise GarbledFile(f"{where}: unknown format {' '.join(words[1:])!r}")
            order = _PLY_FORMATS[words[1]]
        elif key in ("element", "property") and order is None:
            raise GarbledFile(f"{where}: an element before the 'format' line")
        elif key == "element":
            if len(words) != 3 or not re.fullmatch(r"[+-]?[0-9]{1,30}", words[2]):
                raise GarbledFile(f"{where}: expected 'element NAME COUNT'")
            count = int(words[2])
            if count < 0:
                raise GarbledFile(f"{where}: a negative count of {words[1]} elements ({count})")
            elements.append(_Element(words[1], count))
        elif key == "property":
            if not elements:
                raise GarbledFile(f"{where}: a property before any element")
            elements[-1].properties.append(_ply_property(words, where, order or "<"))
        else:
            raise GarbledFile(f"{where}: unknown keyword {key!r}")
    if order is None:
        raise GarbledFile("the header has no 'format' line")
    for element in elements:
        names = [prop.name for prop in element.properties]
        if len(set(names)) < len(names):
            raise GarbledFile(f"element {element.name!r} declares a property twice")
        if element.count and not names:
            raise GarbledFile(
                f"element {element.name!r} declares {element.count} items and no properties"
            )
    return order, elements, pos


def _ply_property(words: list[str], where: str, order: str) -> _Property:
    def dtype(word: str) -> np.dtype:
        if word not in _PLY_TYPES:
            raise GarbledFile(f"{where}: unknown type {word!r}")
        return np.dtype(order + _PLY_TYPES[word])

    if len(words) == 5 and words[1] == "list":
        count = dtype(words[2])
        if count.kind not in "iu":
            raise GarbledFile(f"{where}: a list count of type {words[2]!r} (it must be an integer)")
        return _Property(words[4], dtype(words[3]), count)
    if len(words) != 3:
        raise GarbledFile(f"{where}: expected 'property TYPE NAME' or 'property list ...'")
    return _Property(words[2], dtype(words[1]))


class _BinaryBody:
    """The data of a binary PLY file: positions are bytes."""

    def __init__(self, data: bytes):
        self.data, self.end = data, len(data)
        self.bytes = np.frombuffer(data, np.uint8)

    def size(self, dtype: np.dtype) -> int:
        return dtype.itemsize

    def count(self, prop: _Property, pos: int) -> int:
        """The length of the list at ``pos``; None where the data ends first."""
        if pos + prop.count.itemsize > self.end:
            return None
        n = prop.unpack(self.data, pos)[0]
        if n < 0:
            raise GarbledFile(f"a list of {n} entries (property {prop.name!r})")
        return n

    def columns(self, pos: int, k: int, rec: int, fields) -> dict:
        dtype = np.dtype(
            {
                "names": [key for key, _, _, _ in fields],
                "formats": [dt if width is None else (dt, (width,)) for _, _, dt, width in fields],
                "offsets": [off for _, off, _, _ in fields],
                "itemsize": rec,
            }
        )
        records = np.frombuffer(self.data, dtype, count=k, offset=pos)
        return {key: records[key] for key, _, _, _ in fields}

    def gather(self, positions: np.ndarray, dtype: np.dtype) -> np.ndarray:
        lanes = np.empty((positions.size, dtype.itemsize), np.uint8)
        for b in range(dtype.itemsize):  # the values need not be aligned
            lanes[:, b] = self.bytes[positions + b]
        return lanes.reshape(-1).view(dtype)


class _AsciiBody:
    """The numbers of an ASCII PLY file, read as one stream: positions are numbers."""

    def __init__(self, values: np.ndarray):
        self.values, self.end = values, values.size

    def size(self, dtype: np.dtype) -> int:
        return 1

    def count(self, prop: _Property, pos: int) -> int:
        if pos >= self.end:
            return None
        n = float(self.values[pos])
        if not (0 <= n <= 2**53 and n == math.floor(n)):
            raise GarbledFile(f"a list of {n:g} entries (property {prop.name!r})")
        return int(n)

    def columns(self, pos: int, k: int, rec: int, fields) -> dict:
        block = self.values[pos : pos + k * rec].reshape(k, rec)
        return {
            key: block[:, off] if width is None else block[:, off : off + width]
            for key, off, _, width in fields
        }

    def gather(self, positions: np.ndarray, dtype: np.dtype) -> np.ndarray:
        return self.values[positions]


def _read_element(body, element: _Element, pos: int, scalars: Sequence[str], list_name):
    """Read ``element`` from ``pos``: the ``scalars`` columns, the ``list_name`` list as
    ``(lengths, entries)`` and the position after the element."""
    k = element.count
    if k == 0:
        empty = np.zeros(0, np.int64)
        return {name: empty for name in scalars}, (empty, empty) if list_name else None, pos
    # the first item's list lengths fix a layout; when every item has them, all do, and the
    # element is one strided view of the data
    layout, p = [], pos
    for prop in element.properties:
        n = 0
        if prop.count is not None:
            n = body.count(prop, p)
            if n is None:
                raise _truncated(element, 0)
            p += body.size(prop.count) + n * body.size(prop.dtype)
        else:
            p += body.size(prop.dtype)
        layout.append((prop, n))
    rec = p - pos
    fields, offset = [], 0
    for i, (prop, n) in enumerate(layout):
        if prop.count is None:
            if prop.name in scalars:
                fields.append((prop.name, offset, prop.dtype, None))
            offset += body.size(prop.dtype)
            continue
        fields.append((f"#{i}", offset, prop.count, None))
        offset += body.size(prop.count)
        if prop.name == list_name and n:
            fields.append((prop.name, offset, prop.dtype, n))
        offset += n * body.size(prop.dtype)
    if k * rec <= body.end - pos:
        columns = body.columns(pos, k, rec, fields)
        lengths = [(columns[f"#{i}"], n) for i, (prop, n) in enumerate(layout) if prop.count]
        if all(np.all(column == n) for column, n in lengths):
            values = {name: columns[name] for name in scalars}
            entries = None
            if list_name is not None:
                n = next(n for prop, n in layout if prop.name == list_name)
                _check_triangles(k * max(n - 2, 0))
                entries = columns[list_name].reshape(-1) if n else np.zeros(0, np.int64)
                entries = (np.full(k, n, np.int64), entries)
            return values, entries, pos + k * rec
    return _walk_element(body, element, pos, scalars, list_name)


def _walk_element(body, element: _Element, pos: int, scalars: Sequence[str], list_name):
    """:func:`_read_element` for lists of varying lengths: item by item, as many items as
    the header declares and the data holds."""
    k = element.count
    steps = []  # runs of scalars (their size, the wanted ones' offsets) and lists
    for prop in element.properties:
        if prop.count is not None:
            steps.append(prop)
            continue
        if not steps or isinstance(steps[-1], _Property):
            steps.append([0, []])
        if prop.name in scalars:
            steps[-1][1].append((prop.name, steps[-1][0]))
        steps[-1][0] += body.size(prop.dtype)
    where = {name: np.empty(k, np.int64) for name in scalars}
    starts, lengths = np.empty(k, np.int64), np.empty(k, np.int64)
    p = pos
    for i in range(k):
        for step in steps:
            if isinstance(step, _Property):
                n = body.count(step, p)
                if n is None:
                    raise _truncated(element, i)
                p += body.size(step.count)
                if step.name == list_name:
                    starts[i], lengths[i] = p, n
                p += n * body.size(step.dtype)
            else:
                for name, offset in step[1]:
                    where[name][i] = p + offset
                p += step[0]
        if p > body.end:
            raise _truncated(element, i)
    values = {name: body.gather(where[name], prop.dtype) for name, prop in _named(element, scalars)}
    entries = None
    if list_name is not None:
        _check_triangles(int(np.maximum(lengths - 2, 0).sum()))
        dtype = next(prop.dtype for prop in element.properties if prop.name == list_name)
        first = np.cumsum(lengths) - lengths
        local = np.arange(int(lengths.sum()), dtype=np.int64) - np.repeat(first, lengths)
        positions = np.repeat(starts, lengths) + local * body.size(dtype)
        entries = (lengths, body.gather(positions, dtype))
    return values, entries, p


def _named(element: _Element, names: Sequence[str]):
    return [(prop.name, prop) for prop in element.properties if prop.name in names]


def _truncated(element: _Element, i: int) -> GarbledFile:
    return GarbledFile(
        f"the data ends inside {element.name} {i} of the {element.count:,} the header declares "
        "(the file is truncated or damaged)"
    )


def _check_triangles(n_triangles: int) -> None:
    check_mesh_size(0, n_triangles, "in its face lists")


def read_ply(data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices, faces and offsets as :func:`app.io.surfaces.parse_obj` gives them, from the
    bytes of an ASCII or binary PLY file.

    Raises
    ------
    GarbledFile
        A damaged header (unknown keyword, type or format, a negative count), counts the file's
        size cannot hold, data that ends early or is not numbers, a list of negative length, a
        vertex index outside the vertices, no ``x y z`` vertex properties.
    MeshTooLarge
        More than :data:`MAX_VERTICES` vertices or :data:`MAX_TRIANGLES` triangles.
    """
    order, elements, start = _ply_header(data)
    binary = bool(order)
    available, needed = len(data) - start, 0
    for element in elements:
        props = element.properties
        if binary:  # an item holds its scalars and its lists' lengths at least
            least = sum((p.dtype if p.count is None else p.count).itemsize for p in props)
        else:  # a number and a separator each
            least = 2 * len(props)
        needed += element.count * least
        if needed > available + (not binary):
            raise GarbledFile(
                f"the header declares {element.count:,} {element.name} elements, so the data "
                f"needs at least {needed:,} bytes, but the file holds {available:,} after its "
                "header (it is truncated or damaged)"
            )
    by_name = {element.name: element for element in elements}
    vertex, face = by_name.get("vertex"), by_name.get("face")
    if vertex is None:
        raise GarbledFile("the header declares no 'element vertex'")
    kinds = {prop.name: prop.count is None for prop in vertex.properties}
    if not all(kinds.get(axis) for axis in "xyz"):
        raise GarbledFile("the vertices have no x, y and z properties")
    list_name = None
    if face is not None:
        lists = [p for p in face.properties if p.name in _FACE_LISTS and p.count is not None]
        if not lists:
            raise GarbledFile("the faces have no 'vertex_indices' list")
        if lists[0].dtype.kind not in "iu":
            raise GarbledFile("the faces' vertex indices are not integers")
        list_name = lists[0].name
    elif "tristrips" in by_name:
        raise GarbledFile("the file holds triangle strips, not faces; export it with faces")
    check_mesh_size(vertex.count, face.count if face else 0, "declared in its header")
    # read up to the last element needed: those after it are never looked at
    last = max(elements.index(vertex), elements.index(face) if face else -1)
    wanted = elements[: last + 1]
    if binary:
        body, pos = _BinaryBody(data), start
    else:
        limit = 1 + sum(  # numbers enough for these counts, and lists no longer than allowed
            e.count * len(e.properties)
            + sum(8 * e.count + MAX_TRIANGLES for p in e.properties if p.count is not None)
            for e in wanted
        )
        body, pos = _AsciiBody(ascii_numbers(data, start, limit)), 0
    vertices, lists = None, None
    for element in wanted:
        if element is vertex:
            columns, _, pos = _read_element(body, element, pos, ("x", "y", "z"), None)
            vertices = np.column_stack([columns[a] for a in "xyz"]).astype(np.float64)
        elif element is face:
            _, lists, pos = _read_element(body, element, pos, (), list_name)
        else:
            _, _, pos = _read_element(body, element, pos, (), None)
    vertices = vertices.reshape(-1, 3)
    if lists is None:
        return vertices, np.zeros(0, np.int64), np.zeros(1, np.int64)
    lengths, entries = lists
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    _check_indices(entries, vertices.shape[0], offsets)
    return vertices, entries.astype(np.int64), offsets


def _check_indices(entries: np.ndarray, n_vertices: int, offsets: np.ndarray) -> None:
    """Every entry an integer in ``[0, n_vertices)``; else name the first face that is not."""
    bad = ~((entries >= 0) & (entries < n_vertices))
    if entries.dtype.kind == "f":
        bad |= entries != np.floor(entries)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        face = int(np.searchsorted(offsets, i, side="right")) - 1
        value = float(entries[i])
        shown = f"{int(value)}" if value.is_integer() else f"{value:g}"
        raise GarbledFile(
            f"face {face} refers to vertex {shown}, but the file has {n_vertices:,} vertices"
        )


# ---------------------------------------------------------------------------- STL
_STL_RECORD = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
_STL_WORDS = (b"endfacet", b"facet", b"normal", b"endloop", b"outer", b"loop", b"vertex")


def read_stl(data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (three corners per facet, not merged), faces and offsets from the bytes of a
    binary or ASCII STL file.

    A file is binary when its triangle count (the ``uint32`` after the 80-byte header) gives
    its size exactly, ASCII when it starts with ``solid`` and holds no NUL byte in its first
    4 KB.

    Raises
    ------
    GarbledFile
        A binary file whose size does not match its count; an ASCII file whose facets do not
        each hold a normal and three vertices of three numbers.
    MeshTooLarge
        More than :data:`MAX_TRIANGLES` facets.
    """
    size = len(data)
    count = struct.unpack_from("<I", data, 80)[0] if size >= 84 else None
    if count is not None and 84 + 50 * count == size:
        check_mesh_size(3 * count, count, "declared in its header")
        records = np.frombuffer(data, _STL_RECORD, count=count, offset=84)
        return _corners(records["corners"].reshape(-1, 3))
    if re.match(rb"\s*solid", data[:1024], re.IGNORECASE) and b"\x00" not in data[:4096]:
        return _read_ascii_stl(data)
    if count is None:
        raise GarbledFile(
            f"not an ASCII STL file (it does not start with 'solid') and too short for a binary "
            f"one ({size} bytes, less than 84)"
        )
    raise GarbledFile(
        f"a binary STL file declaring {count:,} triangles has {84 + 50 * count:,} bytes, "
        f"this one {size:,} (it is truncated or damaged)"
    )


def _read_ascii_stl(data: bytes):
    words = _STL_WORDS if b"vertex" in data else tuple(w.upper() for w in _STL_WORDS)
    n = data.count(words[0])
    check_mesh_size(3 * n, n, "counted from its facets")
    text = data[data.find(b"\n") + 1 :] if b"\n" in data else b""  # the 'solid NAME' line
    if text.count(b"solid") + text.count(b"SOLID") > 1:  # several solids, names in between
        text = re.sub(rb"(?im)^[ \t]*(?:end)?solid\b[^\n]*", b" ", text)
    else:
        end = max(text.rfind(b"endsolid"), text.rfind(b"ENDSOLID"))
        text = text[:end] if end >= 0 else text
    counts = {}
    for word in words:  # each word counted by how much shorter the text gets without it
        length, text = len(text), text.replace(word, b" ")
        counts[word.lower().decode()] = (length - len(text)) // (len(word) - 1)
    if n == 0:
        raise GarbledFile("no facets in the file (an ASCII STL file lists 'facet normal ...')")
    if counts["facet"] != n or counts["vertex"] != 3 * n or counts["normal"] != n:
        raise GarbledFile(
            f"{counts['facet']:,} 'facet', {counts['endfacet']:,} 'endfacet' and "
            f"{counts['vertex']:,} 'vertex' lines; each facet needs one of each and three vertices"
        )
    values = ascii_numbers(text, 0, 12 * n + 1)
    if values.size != 12 * n:
        raise GarbledFile(
            f"{n:,} facets need {12 * n:,} numbers (a normal and three corners each), the "
            f"file holds {values.size:,}{' or more' if values.size > 12 * n else ''}"
        )
    return _corners(values.reshape(n, 12)[:, 3:].reshape(-1, 3))


def _corners(corners: np.ndarray):
    m = corners.shape[0] // 3
    return (
        corners.astype(np.float64),
        np.arange(3 * m, dtype=np.int64),
        np.arange(0, 3 * m + 1, 3, dtype=np.int64),
    )
