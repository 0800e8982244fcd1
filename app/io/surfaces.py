"""Reading and writing reference surfaces (OBJ, PLY, STL, OFF, VTK, VTP, Rhino 3dm).

:func:`load_surface` reads OBJ, PLY, STL, OFF, VTK/VTP and 3dm files into a validated
:class:`solver.core.surface.TriangleSurface`: polygons are fan-triangulated, the exactly repeated
vertices of STL files are merged, and every problem (a missing file, an unknown extension, a
garbled file, no faces, and everything the validator finds) is an
:class:`solver.core.errors.InputError` whose message starts with the file name.

OBJ and OFF are read in numpy by :func:`~app.io.text_meshes.read_obj_fast` and
:func:`~app.io.text_meshes.read_off_fast` (not by VTK, whose OBJ reader splits vertices at
texture seams, which would cut the surface apart); a file those do not read exactly
(negative OBJ indices, comments in OFF, a damaged line) is parsed line by line here, which
names the line at fault.  PLY and STL by :mod:`app.io.mesh_readers` in
numpy, VTK and VTP by VTK in a child process (:func:`app.io.vtk_files.read_vtk`); 3dm files
through :func:`app.io.rhino.read_3dm` (rhino3dm).  No file may be larger than
:data:`~app.io.mesh_readers.MAX_FILE_BYTES` or give more than
:data:`~app.io.mesh_readers.MAX_TRIANGLES` triangles; both are judged before parsing.
"""

from __future__ import annotations

import pathlib

import numpy as np

from app.io.atomic import replacing
from app.io.mesh_readers import (
    MAX_FILE_BYTES,
    GarbledFile,
    MeshTooLarge,
    check_mesh_size,
    count_obj_lines,
    read_off_counts,
    read_ply,
    read_stl,
)
from app.io.text_meshes import read_obj_fast, read_off_fast
from app.io.vtk_files import read_vtk
from solver.core.errors import InputError
from solver.core.surface import TriangleSurface, fan_triangulate_flat

__all__ = [
    "SURFACE_EXTENSIONS",
    "GarbledFile",
    "load_surface",
    "parse_obj",
    "parse_off",
    "save_surface",
]

SURFACE_EXTENSIONS = (".obj", ".ply", ".stl", ".off", ".vtk", ".vtp", ".3dm")


# ---------------------------------------------------------------------------- parsers
def parse_obj(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices ``(n, 3)``, the faces' vertex indices in a row and their start offsets, as an
    OBJ text holds them (0-based; texture and normal indices dropped).  :class:`GarbledFile`
    names the line it cannot read."""
    coords: list[list[str]] = []
    conn: list[int] = []
    sizes: list[int] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line[0] == "#":
            continue
        tag, _, rest = line.partition(" ")
        if tag == "v":
            parts = rest.split()
            if len(parts) < 3:
                raise GarbledFile(f"line {lineno}: a vertex needs three coordinates: {raw!r}")
            coords.append(parts[:3])
        elif tag == "f":
            parts = rest.split()
            try:
                idx = [int(p.split("/", 1)[0]) for p in parts]
            except ValueError:
                raise GarbledFile(f"line {lineno}: bad face indices: {raw!r}") from None
            if 0 in idx:
                raise GarbledFile(f"line {lineno}: face index 0 (OBJ counts from 1): {raw!r}")
            nv = len(coords)
            # OBJ indices are 1-based; negative ones count back from the latest vertex
            idx = [i - 1 if i > 0 else nv + i for i in idx]
            if any(i < 0 for i in idx):
                raise GarbledFile(f"line {lineno}: face index before the first vertex: {raw!r}")
            if any(i >= 1 << 62 for i in idx):
                raise GarbledFile(f"line {lineno}: a face index is out of any range: {raw[:80]!r}")
            conn.extend(idx)
            sizes.append(len(idx))
        # vt, vn, l, g, o, s, usemtl, mtllib ... carry no geometry of the surface
    try:
        vertices = np.array(coords, dtype=np.float64).reshape(-1, 3)
    except ValueError as exc:
        raise GarbledFile(f"a vertex coordinate is not a number ({exc})") from None
    offsets = np.concatenate([[0], np.cumsum(np.asarray(sizes, np.int64))]).astype(np.int64)
    return vertices, np.asarray(conn, np.int64), offsets


def parse_off(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices, faces and offsets as :func:`parse_obj` gives them, from an OFF text."""
    tokens: list[str] = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if line:
            tokens.append(line)
    if not tokens:
        raise GarbledFile("the file is empty")
    header = tokens[0].split()
    kind = header[0]
    if not kind.endswith("OFF"):
        raise GarbledFile(f"not an OFF file (first word {kind!r}, expected 'OFF')")
    if kind not in ("OFF", "COFF", "NOFF", "CNOFF"):
        raise GarbledFile(f"unsupported OFF variant {kind!r}")
    rest = header[1:]
    body = tokens[1:]
    if not rest:
        if not body:
            raise GarbledFile("the vertex and face counts are missing")
        rest = body[0].split()
        body = body[1:]
    try:
        nv, nf = int(rest[0]), int(rest[1])
    except (ValueError, IndexError):
        raise GarbledFile(f"bad counts line {' '.join(rest)!r}") from None
    if nv < 0 or nf < 0 or len(body) < nv + nf:
        raise GarbledFile(f"the header announces {nv} vertices and {nf} faces, the file is shorter")
    try:
        vertices = np.array([ln.split()[:3] for ln in body[:nv]], dtype=np.float64).reshape(-1, 3)
    except ValueError:
        raise GarbledFile("a vertex line does not hold three numbers") from None
    conn: list[int] = []
    sizes: list[int] = []
    for k, ln in enumerate(body[nv : nv + nf]):
        parts = ln.split()
        try:
            count = int(parts[0])
            idx = [int(p) for p in parts[1 : 1 + count]]
        except (ValueError, IndexError):
            raise GarbledFile(f"face {k}: bad line {ln!r}") from None
        if len(idx) != count:
            raise GarbledFile(f"face {k}: announces {count} vertices, lists {len(idx)}")
        if any(not 0 <= i < 1 << 62 for i in idx):
            raise GarbledFile(f"face {k}: a vertex index is out of any range: {ln[:80]!r}")
        conn.extend(idx)
        sizes.append(count)
    offsets = np.concatenate([[0], np.cumsum(np.asarray(sizes, np.int64))]).astype(np.int64)
    return vertices, np.asarray(conn, np.int64), offsets


def _merge_duplicate_vertices(vertices: np.ndarray, conn: np.ndarray):
    """Merge exactly equal vertices, keeping them in order of first appearance."""
    _, first, inverse = np.unique(vertices, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return vertices[first[order]], rank[inverse.ravel()][conn]


def _read_mesh_file(path: pathlib.Path, ext: str):
    """The flat polygons of a surface file other than 3dm; its size checked before it is
    read, and the counts its header or its lines declare before it is parsed."""
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise MeshTooLarge(
            f"too large: the file has {size / 2**30:.1f} GiB, more than the "
            f"{MAX_FILE_BYTES / 2**30:.1f} GiB a reference surface may have; decimate the mesh "
            "in the CAD program and export it again"
        )
    if ext in (".vtk", ".vtp"):
        return read_vtk(path)
    raw = path.read_bytes()
    if ext == ".ply":
        return read_ply(raw)
    if ext == ".stl":
        return read_stl(raw)
    if ext == ".obj":
        n_vertices, n_faces = count_obj_lines(raw)
        check_mesh_size(n_vertices, n_faces, "counted from its v and f lines")
    else:
        counts = read_off_counts(raw)
        if counts is not None:
            check_mesh_size(*counts, "declared in its header")
    fast = (read_obj_fast if ext == ".obj" else read_off_fast)(raw)
    if fast is not None:
        return fast
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise GarbledFile("not a text file") from None
    del raw
    return (parse_obj if ext == ".obj" else parse_off)(text)


# ---------------------------------------------------------------------------- public API
def load_surface(path) -> TriangleSurface:
    """Read and validate a reference surface.

    Parameters
    ----------
    path : str or os.PathLike
        An ``.obj``, ``.ply``, ``.stl``, ``.off``, ``.vtk``, ``.vtp`` or ``.3dm`` file.

    Returns
    -------
    TriangleSurface
        Named after the file; polygons fan-triangulated; for STL, exactly repeated vertices
        merged (STL stores every triangle's corners separately).

    Raises
    ------
    InputError
        With the file name in the message: the file is missing, has an unknown extension,
        cannot be parsed (damaged, truncated, or VTK's reader crashed or ran out of time or
        memory in its child process), is too large (over
        :data:`~app.io.mesh_readers.MAX_TRIANGLES` triangles,
        :data:`~app.io.mesh_readers.MAX_VERTICES` vertices or
        :data:`~app.io.mesh_readers.MAX_FILE_BYTES`), has no faces, or fails validation (see
        :class:`solver.core.surface.TriangleSurface`).
    """
    p = pathlib.Path(path)
    label = p.name or str(p)
    ext = p.suffix.lower()
    if ext not in SURFACE_EXTENSIONS:
        raise InputError(
            f"{label}: unknown surface format {ext or '(no extension)'!r}; "
            f"use one of {', '.join(SURFACE_EXTENSIONS)}"
        )
    if not p.exists():
        raise InputError(f"{label}: no such file ({p})")
    if not p.is_file():
        raise InputError(f"{label}: not a file ({p})")
    try:
        if ext == ".3dm":
            from app.io.rhino import read_3dm  # rhino3dm loads only for Rhino files

            vertices, conn, offsets = read_3dm(p)
        else:
            vertices, conn, offsets = _read_mesh_file(p, ext)
        if offsets.size <= 1:
            raise InputError(f"{label}: the file has no faces")
        triangles = int(np.maximum(np.diff(offsets) - 2, 0).sum())
        check_mesh_size(vertices.shape[0], triangles, "as read")
        if ext == ".stl":
            vertices, conn = _merge_duplicate_vertices(vertices, conn)
        try:
            faces, _ = fan_triangulate_flat(conn, offsets)
        except InputError as exc:
            raise InputError(f"{label}: {exc}") from None
        return TriangleSurface(vertices, faces, name=label)
    except GarbledFile as exc:
        raise InputError(f"{label}: cannot read the {ext[1:].upper()} file: {exc}") from None
    except MeshTooLarge as exc:
        raise InputError(f"{label}: {exc}") from None
    except OSError as exc:
        raise InputError(f"{label}: cannot read the file: {exc.strerror or exc}") from None


def save_surface(path, surface: TriangleSurface, *, float_format: str = "%.17g") -> None:
    """Write a surface as OBJ, OFF, PLY, STL, VTK, VTP or 3dm (chosen by the extension).

    OBJ and OFF are text written with ``float_format`` (the default round-trips float64
    exactly); 3dm is written by rhino3dm (double precision); the others are binary files
    written by pyvista (STL stores float32).  The file is written to a temporary name first
    and then moved into place.

    Raises
    ------
    InputError
        For an unknown extension or a directory that cannot be written.
    """
    p = pathlib.Path(path)
    ext = p.suffix.lower()
    if ext not in SURFACE_EXTENSIONS:
        raise InputError(
            f"{p.name}: unknown surface format {ext or '(no extension)'!r}; "
            f"use one of {', '.join(SURFACE_EXTENSIONS)}"
        )
    v = surface.vertices
    f = surface.faces
    try:
        with replacing(p) as tmp:
            if ext == ".obj":
                fmt = f"v {float_format} {float_format} {float_format}"
                with tmp.open("w", encoding="ascii") as fh:
                    fh.write(
                        f"# {surface.name}: {surface.n_vertices} vertices, "
                        f"{surface.n_faces} triangles\n"
                    )
                    np.savetxt(fh, v, fmt=fmt)
                    np.savetxt(fh, f + 1, fmt="f %d %d %d")
            elif ext == ".off":
                with tmp.open("w", encoding="ascii") as fh:
                    fh.write(f"OFF\n{surface.n_vertices} {surface.n_faces} 0\n")
                    np.savetxt(fh, v, fmt=f"{float_format} {float_format} {float_format}")
                    np.savetxt(fh, f, fmt="3 %d %d %d")
            elif ext == ".3dm":
                from app.io.rhino import write_model_3dm

                write_model_3dm(tmp, surface=(v, f))
            else:
                import pyvista as pv

                cells = np.column_stack([np.full(f.shape[0], 3, np.int64), f]).ravel()
                pv.PolyData(np.array(v), cells).save(str(tmp))
    except FileNotFoundError:
        raise InputError(
            f"{p.name}: cannot write into {p.parent}: the folder does not exist"
        ) from None
    except OSError as exc:
        raise InputError(f"{p.name}: cannot write the file: {exc.strerror or exc}") from None
