"""The headless output conventions shared by every command.

Results go to ``--out DIR`` as ``mesh.obj`` (the quad mesh), ``polylines.json`` and
``report.json``.  ``polylines.json`` is::

    {"families": [{"name": "U", "polylines": [{"vertices": [i, ...],
                   "plane": {"normal": [x, y, z], "offset": d}}]}]}

with 0-based indices into mesh.obj; ``plane`` is present for every polyline constrained to be
planar (points x of the plane satisfy normal · x = offset).
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from app.io.atomic import atomic_write
from solver.core.errors import InputError
from solver.core.mesh import QuadMesh

__all__ = [
    "prepare_out_dir",
    "read_quad_mesh",
    "polylines_document",
    "write_json",
    "write_quad_obj",
]


def prepare_out_dir(path) -> pathlib.Path:
    out = pathlib.Path(path)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out {out}: cannot create the folder: {exc.strerror or exc}") from None
    return out


def read_json(path, what: str = "") -> object:
    """Parse a JSON input file; every failure is an InputError naming the file and the place."""
    p = pathlib.Path(path)
    label = f"{what} {p.name}" if what else p.name
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{label}: no such file ({p})") from None
    except IsADirectoryError:
        raise InputError(f"{label}: is a folder, not a file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{label}: cannot read the file: {exc}") from None
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{label}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from None


def write_json(path, document, *, compact: bool = False) -> None:
    """Write JSON atomically; ``compact`` for large index lists (polylines.json)."""
    if compact:
        text = json.dumps(document, separators=(",", ":"), default=_json_default)
    else:
        text = json.dumps(document, indent=2, default=_json_default)
    atomic_write(path, text + "\n")


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.bool_):
        return bool(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_quad_obj(path, vertices: np.ndarray, faces: np.ndarray, *, header: str = "") -> None:
    """OBJ with 1-based quad faces; coordinates with 17 significant digits (exact float64)."""
    lines = [f"# {line}" for line in header.splitlines()] if header else []
    lines += [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in np.asarray(vertices, np.float64)]
    lines += ["f " + " ".join(str(int(i) + 1) for i in f) for f in np.asarray(faces, np.int64)]
    atomic_write(path, "\n".join(lines) + "\n")


def read_quad_mesh(path) -> QuadMesh:
    """Read a quad mesh from OBJ or OFF (every face must be a quad)."""
    from app.io.surfaces import GarbledFile, parse_obj, parse_off

    p = pathlib.Path(path)
    label = p.name
    if p.suffix.lower() not in (".obj", ".off"):
        raise InputError(f"{label}: a quad mesh must be an .obj or .off file")
    if not p.is_file():
        raise InputError(f"{label}: no such file ({p})")
    try:
        v, conn, offsets = (parse_obj if p.suffix.lower() == ".obj" else parse_off)(
            p.read_text(encoding="utf-8")
        )
    except GarbledFile as exc:
        raise InputError(f"{label}: cannot read the file: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{label}: cannot read the file: {exc}") from None
    sizes = np.diff(offsets)
    if sizes.size == 0:
        raise InputError(f"{label}: the file has no faces")
    if np.any(sizes != 4):
        k = int(np.flatnonzero(sizes != 4)[0])
        raise InputError(
            f"{label}: face {k} has {int(sizes[k])} vertices; a quad mesh needs 4 per face"
        )
    try:
        return QuadMesh(v, conn.reshape(-1, 4))
    except InputError as exc:
        raise InputError(f"{label}: {exc}") from None


def polylines_document(
    mesh: QuadMesh, *, planes=(), plane_normals=None, plane_offsets=None, families=("U", "V")
) -> dict:
    """The polylines.json document; every polyline that a plane constraint covers gets its plane.

    A polyline split into planar pieces is listed piece by piece, each with its plane.
    """
    by_family: dict[str, dict[int, list]] = {}
    for k, pc in enumerate(planes):
        by_family.setdefault(pc.family, {}).setdefault(pc.index, []).append(k)
    out = []
    for fam in mesh.families:
        if fam.name not in families:
            continue
        entries = []
        constrained = by_family.get(fam.name, {})
        for pl in fam.polylines:
            ks = constrained.get(pl.index, [])
            whole = [k for k in ks if np.isin(pl.vertices, planes[k].vertices).all()]
            pieces = [k for k in ks if not whole and np.isin(planes[k].vertices, pl.vertices).all()]
            if len(pieces) <= 1:
                e = {"vertices": pl.vertices.tolist()}
                if pl.closed:
                    e["closed"] = True
                k = (whole or pieces or [None])[0]
                if k is not None:
                    e["plane"] = _plane(plane_normals[k], plane_offsets[k])
                entries.append(e)
            else:  # a piecewise-planar polyline: one entry per planar piece
                for n, k in enumerate(pieces):
                    entries.append(
                        {
                            "vertices": planes[k].vertices.tolist(),
                            "piece": n,
                            "plane": _plane(plane_normals[k], plane_offsets[k]),
                        }
                    )
        out.append({"name": fam.name, "polylines": entries})
    return {"families": out}


def fitted_polylines_document(mesh: QuadMesh, *, families=("U", "V")) -> dict:
    """polylines.json for a mesh without plane constraints (the result of a design mode): each
    polyline with its best-fit plane and its δ_P (max distance to that plane over the
    polyline's bounding-box diameter), so fabrication sees how planar each beam is."""
    from solver.core.metrics import best_fit_plane, polyline_planarity

    out = []
    for fam in mesh.families:
        if fam.name not in families:
            continue
        lines = [pl.vertices for pl in fam.polylines]
        delta = polyline_planarity(mesh.vertices, lines)
        entries = []
        for pl, d in zip(fam.polylines, delta, strict=True):
            normal, offset, _ = best_fit_plane(mesh.vertices[pl.vertices])
            e = {"vertices": pl.vertices.tolist(), "plane": _plane(normal, offset)}
            e["delta_P"] = float(d)
            if pl.closed:
                e["closed"] = True
            entries.append(e)
        out.append({"name": fam.name, "polylines": entries})
    return {"families": out}


FORCE_CONVENTION = (
    "sum_j w_ij (v_i - v_j) = (0, 0, p_i) at free vertices; p > 0 downward; w > 0 compression"
)


def forces_document(edges, w, supports, loads) -> dict:
    """forces.json: ``{"edges": [[i, j, w], ...], "supports": [...], "loads": [[i, p], ...]}``."""
    supp = np.asarray(supports, np.int64)
    free = np.setdiff1d(np.arange(len(loads)), supp)
    return {
        "convention": FORCE_CONVENTION,
        "edges": [
            [int(a), int(b), float(x)]
            for (a, b), x in zip(np.asarray(edges), np.asarray(w), strict=True)
        ],
        "supports": [int(i) for i in supp],
        "loads": [[int(i), float(loads[i])] for i in free],
    }


def _plane(normal, offset) -> dict:
    return {"normal": [float(c) for c in normal], "offset": float(offset)}
