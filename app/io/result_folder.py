"""Reading a result folder back: what ``fabricate`` and ``shading`` start from.

Every optimising command (``rationalize``, ``funicular``, ``wunderlich``, ``propagate``,
``optimize``) and the window's exports write ``mesh.obj`` (polygons: quads, and triangles or
pentagons where a boundary trims the mesh), ``polylines.json`` (each polyline with its plane
where the result constrained it, planar pieces one by one) and ``report.json``; a funicular
result adds ``forces.json``.  :func:`load_result` reads them with the project's clear errors
(the file and the place), checks every index against the mesh, and finds the design surface
named in the report when it still exists.
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass

import numpy as np

from app.io.results import read_json
from app.io.surfaces import GarbledFile, parse_obj
from solver.core.errors import InputError
from solver.fabrication.beams import PolylineSpec

__all__ = [
    "MAX_MESH_BYTES",
    "ResultFolder",
    "forces_from_document",
    "load_result",
    "polylines_from_document",
    "result_from_documents",
]

MAX_MESH_BYTES = 1 << 30  # a mesh.obj past 1 GiB is no result of this program


@dataclass(frozen=True, eq=False)
class ResultFolder:
    """A result read back; ``faces`` are index arrays of any size; ``forces`` is the parsed
    ``forces.json`` (``edges (e, 2)``, ``w (e,)``, ``supports``, ``loads (n,)``) or None;
    ``surface_path`` the design surface named in the report, if it is found."""

    path: pathlib.Path | None
    vertices: np.ndarray
    faces: list[np.ndarray]
    polylines: list[PolylineSpec]
    report: dict
    forces: dict | None
    surface_path: pathlib.Path | None
    surface: tuple[np.ndarray, np.ndarray] | None = None  # (vertices, triangles), if in memory

    @property
    def command(self) -> str:
        return str(self.report.get("command", "unknown"))

    @property
    def diagonal(self) -> float:
        return float(np.linalg.norm(np.ptp(self.vertices, axis=0)))


def load_result(path) -> ResultFolder:
    """Read a result folder (``mesh.obj``, ``polylines.json``, ``report.json``, optional
    ``forces.json``); every problem is an :class:`InputError` naming the file."""
    folder = pathlib.Path(path)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such result folder")
    mesh_path = folder / "mesh.obj"
    if not mesh_path.is_file():
        raise InputError(f"{folder}: holds no mesh.obj; give a folder a planarlines command wrote")
    if mesh_path.stat().st_size > MAX_MESH_BYTES:
        raise InputError(f"{mesh_path.name}: larger than 1 GiB; not a result of planarlines")
    try:
        vertices, conn, offsets = parse_obj(mesh_path.read_text(encoding="utf-8"))
    except GarbledFile as exc:
        raise InputError(f"mesh.obj: cannot read the file: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"mesh.obj: cannot read the file: {exc}") from None
    n = len(vertices)
    if n == 0 or offsets.size <= 1:
        raise InputError("mesh.obj: the file has no faces")
    if not np.isfinite(vertices).all():
        raise InputError("mesh.obj: a vertex coordinate is not finite")
    if conn.max() >= n:
        raise InputError(f"mesh.obj: a face uses vertex {int(conn.max()) + 1} of {n}")
    sizes = np.diff(offsets)
    if (sizes < 3).any():
        k = int(np.flatnonzero(sizes < 3)[0])
        raise InputError(f"mesh.obj: face {k} has {int(sizes[k])} vertices; a face needs 3")
    faces = np.split(conn, offsets[1:-1])
    report = _json_object(folder / "report.json", required=False)
    polylines = _polylines(folder / "polylines.json", n)
    forces = _forces(folder / "forces.json", n)
    return ResultFolder(
        path=folder,
        vertices=vertices,
        faces=faces,
        polylines=polylines,
        report=report,
        forces=forces,
        surface_path=_surface(folder, report),
    )


def result_from_documents(
    vertices,
    faces,
    polylines: dict,
    *,
    forces: dict | None = None,
    report: dict | None = None,
    surface: tuple[np.ndarray, np.ndarray] | None = None,
) -> ResultFolder:
    """A result held in memory (the window's), as the documents a folder would hold: the
    same checks as :func:`load_result`, no files."""
    v = np.asarray(vertices, np.float64).reshape(-1, 3)
    n = len(v)
    return ResultFolder(
        path=None,
        vertices=v,
        faces=[np.asarray(f, np.int64) for f in faces],
        polylines=polylines_from_document(polylines, n),
        report=dict(report or {}),
        forces=None if forces is None else forces_from_document(forces, n),
        surface_path=None,
        surface=surface,
    )


def _json_object(path: pathlib.Path, *, required: bool) -> dict:
    if not path.exists():
        if required:
            raise InputError(f"{path.parent}: holds no {path.name}")
        return {}
    doc = read_json(path, finite=False)  # a report may record a NaN
    if not isinstance(doc, dict):
        raise InputError(f"{path.name}: expected a JSON object")
    return doc


def _index_list(value, n: int, label: str) -> np.ndarray:
    if not isinstance(value, list) or not all(
        isinstance(i, int) and not isinstance(i, bool) for i in value
    ):
        raise InputError(f"{label}: 'vertices' must be a list of vertex indices")
    idx = np.asarray(value, np.int64)
    if idx.size and (idx.min() < 0 or idx.max() >= n):
        raise InputError(f"{label}: a vertex index is outside the mesh's {n} vertices")
    return idx


def _plane(entry: dict, label: str) -> tuple[np.ndarray | None, float | None]:
    plane = entry.get("plane")
    if plane is None:
        return None, None
    try:
        normal = np.asarray(plane["normal"], np.float64).reshape(3)
        offset = float(plane["offset"])
    except (TypeError, KeyError, ValueError):
        raise InputError(
            f"{label}: 'plane' must hold a 'normal' [x, y, z] and an 'offset'"
        ) from None
    if not (np.isfinite(normal).all() and math.isfinite(offset)) or np.linalg.norm(normal) == 0:
        raise InputError(f"{label}: the plane's normal must be finite and not zero")
    return normal, offset


def _polylines(path: pathlib.Path, n: int) -> list[PolylineSpec]:
    return polylines_from_document(_json_object(path, required=True), n)


def polylines_from_document(doc: dict, n: int) -> list[PolylineSpec]:
    """The polylines of a ``polylines.json`` document, checked against ``n`` vertices."""
    families = doc.get("families")
    if not isinstance(families, list):
        raise InputError("polylines.json: expected {'families': [...]}")
    out = []
    for fam in families:
        if not isinstance(fam, dict) or not isinstance(fam.get("polylines"), list):
            raise InputError("polylines.json: every family needs a 'name' and 'polylines'")
        name = str(fam.get("name", "?"))
        index = -1
        for k, entry in enumerate(fam["polylines"]):
            label = f"polylines.json: family {name} entry {k}"
            if not isinstance(entry, dict):
                raise InputError(f"{label}: expected an object")
            piece = entry.get("piece")
            if piece is not None and (not isinstance(piece, int) or isinstance(piece, bool)):
                raise InputError(f"{label}: 'piece' must be an integer")
            if piece is None or piece == 0:
                index += 1  # pieces of one polyline follow each other, from piece 0
            normal, offset = _plane(entry, label)
            delta = entry.get("delta_P")
            out.append(
                PolylineSpec(
                    family=name,
                    index=index,
                    vertices=_index_list(entry.get("vertices"), n, label),
                    normal=normal,
                    offset=offset,
                    piece=piece,
                    closed=bool(entry.get("closed", False)),
                    delta_P=None if delta is None else float(delta),
                )
            )
    return out


def _forces(path: pathlib.Path, n: int) -> dict | None:
    if not path.exists():
        return None
    return forces_from_document(_json_object(path, required=True), n)


def forces_from_document(doc: dict, n: int) -> dict:
    """A ``forces.json`` document as arrays (``edges``, ``w``, ``supports``, ``loads``)."""
    try:
        edges = np.asarray([e[:2] for e in doc["edges"]], np.int64).reshape(-1, 2)
        w = np.asarray([e[2] for e in doc["edges"]], np.float64)
        supports = np.asarray(doc.get("supports", []), np.int64).reshape(-1)
        loads = np.zeros(n)
        for i, p in doc.get("loads", []):
            if not 0 <= int(i) < n:
                raise IndexError(i)
            loads[int(i)] = float(p)
    except (TypeError, KeyError, ValueError, IndexError):
        raise InputError(
            "forces.json: expected {'edges': [[i, j, w], ...], 'supports': [...], "
            "'loads': [[i, p], ...]}"
        ) from None
    for what, idx in (("an edge", edges), ("a support", supports)):
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            raise InputError(f"forces.json: {what} uses a vertex outside the mesh's {n}")
    return {"edges": edges, "w": w, "supports": supports, "loads": loads}


def _surface(folder: pathlib.Path, report: dict) -> pathlib.Path | None:
    name = report.get("surface")
    if not isinstance(name, str) or not name:
        return None
    given = pathlib.Path(name)
    for candidate in (given, folder / given, folder / given.name):
        if candidate.is_file():
            return candidate
    return None
