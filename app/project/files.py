"""Project files: one versioned zip holding a :class:`~app.project.state.ProjectState`.

Layout of a project file (schema 1)::

    roof.plproj  (zip)
    ├── project.json   {"format": "planarlines-project", "schema_version": 1, ...}
    └── arrays.npz     the arrays, named by the references in project.json

``project.json`` holds the scalars, the picks, weights, options, camera and solver history;
every array-bearing field is either ``null`` or an object whose values name arrays in
``arrays.npz`` (``"mesh": {"vertices": "mesh.vertices", "faces": "mesh.faces"}``).
``"modes"`` holds the states of the funicular and PP+90° panels (:mod:`app.project.mode_states`),
free-form objects in which an array appears as ``{"$array": "modes.pp90.mesh.vertices"}``;
a file without it (written before the panels were saved) has every panel in its initial
state.  The key was added within schema 1: it is optional, and readers ignore keys they do
not know, so files of either kind open in either version.  The arrays
are written as ``float64`` (geometry) and ``int64`` (indices) and come back bit-identical;
floats in JSON are written with ``repr`` precision, so they round-trip exactly too.  Entries
carry a fixed timestamp, so the same state always gives the same bytes.

Older files are brought up to date by pure ``dict -> dict`` migrations registered in
:data:`app.project.migrations.MIGRATIONS` (``MIGRATIONS[v]`` turns schema ``v`` into ``v + 1``); a file from a newer
schema, a damaged zip or JSON, a missing array or an array of the wrong shape raises
:class:`ProjectError` with a message naming the file and the problem.  Loading only reads, and
reads within limits (:mod:`app.project.archive`): only a regular file, members no larger than
a project's, and of ``arrays.npz`` only the arrays the document names.

Saves are atomic (:mod:`app.io.atomic`): a crash leaves either the old file or the new one,
never half of one.  Autosave and recovery are in :mod:`app.project.autosave`.
"""

from __future__ import annotations

import copy
import io
import json
import os
import zipfile
from collections.abc import Mapping
from dataclasses import fields as dataclass_fields
from pathlib import Path
from typing import Any

import numpy as np

from app.cli.limits import MAX_ITERATIONS, MAX_PICKS, MAX_PLANES
from app.io.atomic import atomic_write
from app.project.archive import ArchiveError, open_archive, read_arrays, read_json
from app.project.migrations import FIXED_ARRAYS, FORMAT, SCHEMA_VERSION, migrate, schema_of
from app.project.mode_states import check_mode_state
from app.project.sectors import check_sector_options, check_sector_record
from app.project.state import (
    MODES,
    PANEL_MODES,
    PLANE_MODES,
    Camera,
    Forces,
    Loads,
    MeshArrays,
    Planes,
    ProjectState,
    TrimArrays,
    finite_number,
)
from solver.pq.pipeline import FACE_KINDS

__all__ = [
    "FORMAT",
    "PROJECT_SUFFIX",
    "SCHEMA_VERSION",
    "ProjectError",
    "load_project",
    "raw_to_state",
    "read_raw",
    "save_project",
    "state_from_raw",
    "state_to_raw",
    "write_raw",
]

PROJECT_SUFFIX = ".plproj"
# the arrays of a quad mesh's "trim" section (app.project.state.TrimArrays), by field name
TRIM_ARRAYS = tuple(f.name for f in dataclass_fields(TrimArrays))

_JSON_NAME = "project.json"
_ARRAYS_NAME = "arrays.npz"
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # fixed, so identical states give identical files


class ProjectError(Exception):
    """A project file cannot be read or written; the message names the file and the problem."""


# --------------------------------------------------------------------------------------------
# Raw files: (document, arrays) <-> zip bytes
# --------------------------------------------------------------------------------------------


def _npz_bytes(arrays: Mapping[str, np.ndarray]) -> bytes:
    """An ``.npz`` archive (what ``np.savez_compressed`` writes) with fixed entry timestamps."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as npz:
        for name, array in arrays.items():
            info = zipfile.ZipInfo(name + ".npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            with npz.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asarray(array), allow_pickle=False)
    return buffer.getvalue()


def write_raw(
    path: str | os.PathLike, document: Mapping[str, Any], arrays: Mapping[str, np.ndarray]
) -> Path:
    """Write a project zip from a JSON document and named arrays, atomically.

    The lower layer of :func:`save_project`; also used to write golden files of old schemas.
    """
    try:
        text = json.dumps(document, indent=1, sort_keys=False, allow_nan=True)
    except (TypeError, ValueError) as exc:
        raise ProjectError(
            f"cannot save {os.fspath(path)}: the project holds data that JSON cannot store ({exc})"
        ) from exc
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        info = zipfile.ZipInfo(_JSON_NAME, date_time=_ZIP_DATE)
        info.compress_type = zipfile.ZIP_DEFLATED
        archive.writestr(info, text.encode("utf-8"))
        info = zipfile.ZipInfo(_ARRAYS_NAME, date_time=_ZIP_DATE)
        info.compress_type = zipfile.ZIP_STORED  # its members are compressed already
        archive.writestr(info, _npz_bytes(arrays))
    return _atomic_write(Path(path), buffer.getvalue())


def _atomic_write(path: Path, data: bytes) -> Path:
    path = Path(os.path.abspath(path))
    if not path.parent.is_dir():
        raise ProjectError(f"cannot save {path}: the folder {path.parent} does not exist")
    try:
        return atomic_write(path, data)
    except OSError as exc:
        raise ProjectError(f"cannot save {path}: {exc.strerror or exc}") from exc


def read_raw(path: str | os.PathLike) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read a project zip into its JSON document and its arrays, checking only the envelope.

    Of ``arrays.npz`` only the arrays the document can refer to are read: those named by a
    text value anywhere in it, and those its schema names implicitly
    (:data:`~app.project.migrations.FIXED_ARRAYS`).  The others are never inflated.

    Raises
    ------
    ProjectError
        The file is missing, not a regular file, not a zip, damaged, has no readable
        ``project.json``, or a member beyond the limits of :mod:`app.project.archive`.
    """
    path = Path(path)
    where = str(path)
    try:
        with open_archive(path) as archive:
            names = set(archive.namelist())
            if _JSON_NAME not in names:
                raise ProjectError(f"{where}: not a planarlines project (no {_JSON_NAME} inside)")
            document, texts = read_json(archive, _JSON_NAME)
            arrays: dict[str, np.ndarray] = {}
            if _ARRAYS_NAME in names:
                arrays = read_arrays(archive, _ARRAYS_NAME, texts | _fixed_arrays(document))
    except ArchiveError as exc:
        raise ProjectError(f"{where}: {exc}") from None
    return document, arrays


def _fixed_arrays(document: Mapping[str, Any]) -> set[str]:
    try:
        return set(FIXED_ARRAYS.get(schema_of(document), ()))
    except ValueError:  # no schema version: refused when the document is read
        return set()


# --------------------------------------------------------------------------------------------
# State <-> (document, arrays)
# --------------------------------------------------------------------------------------------


def _generator() -> str:
    try:
        from importlib.metadata import version

        return f"planarlines {version('planarlines')}"
    except Exception:  # not installed (running from a source tree)
        return "planarlines"


def _to_json(value):
    """JSON-compatible data: numpy scalars to Python numbers (a solver report may hold them)."""
    if isinstance(value, Mapping):
        return {str(k): _to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_to_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return _to_json(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def state_to_raw(state: ProjectState) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The schema-:data:`SCHEMA_VERSION` document and arrays of ``state``."""
    arrays: dict[str, np.ndarray] = {}

    def put(name: str, array: np.ndarray | None) -> str | None:
        if array is None:
            return None
        arrays[name] = array
        return name

    def mesh(prefix: str, record: MeshArrays | None):
        if record is None:
            return None
        out = {
            "vertices": put(f"{prefix}.vertices", record.vertices),
            "faces": put(f"{prefix}.faces", record.faces),
            "grid_ij": put(f"{prefix}.grid_ij", record.grid_ij),
        }
        if record.trim is not None:
            out["trim"] = {
                name: put(f"{prefix}.trim.{name}", getattr(record.trim, name))
                for name in TRIM_ARRAYS
            }
        return out

    def planes(prefix: str, record: Planes | None):
        if record is None:
            return None
        return {
            "normals": put(f"{prefix}.normals", record.normals),
            "offsets": put(f"{prefix}.offsets", record.offsets),
        }

    handles = None
    if state.handles:
        indices = np.fromiter(state.handles.keys(), dtype=np.int64, count=len(state.handles))
        targets = np.stack([state.handles[int(i)] for i in indices]).astype(np.float64)
        handles = {
            "indices": put("handles.indices", indices),
            "targets": put("handles.targets", targets),
        }
    camera = state.camera
    document = {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "generator": _generator(),
        "name": state.name,
        "surface": mesh("surface", state.surface),
        "picks": [[d, theta] for d, theta in state.picks],
        "plane_family": planes("plane_family", state.plane_family),
        "general_planes": planes("general_planes", state.general_planes),
        "weights": dict(state.weights),
        "options": _to_json(state.options),
        "mesh": mesh("mesh", state.mesh),
        "fixed": put("fixed", state.fixed),
        "handles": handles,
        "supports": put("supports", state.supports),
        "loads": None
        if state.loads is None
        else {
            "indices": put("loads.indices", state.loads.indices),
            "values": put("loads.values", state.loads.values),
        },
        "forces": None
        if state.forces is None
        else {
            "edges": put("forces.edges", state.forces.edges),
            "w": put("forces.w", state.forces.w),
        },
        "camera": None
        if camera is None
        else {
            "position": list(camera.position),
            "focal_point": list(camera.focal_point),
            "view_up": list(camera.view_up),
        },
        "history": _to_json(state.history),
        "modes": _modes_to_json(state.modes, arrays),
    }
    return document, arrays


_ARRAY_REF = "$array"  # {"$array": name}: an array of arrays.npz inside a mode state


def _modes_to_json(modes: Mapping[str, Any], arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The panels' states as JSON, their arrays put into ``arrays`` named by their key path."""

    def encode(value, path: str):
        if isinstance(value, np.ndarray):
            if path in arrays:  # a key holding a dot could name the same path twice
                raise ProjectError(f"cannot save: two arrays of the modes are named {path!r}")
            arrays[path] = value
            return {_ARRAY_REF: path}
        if isinstance(value, Mapping):
            return {str(k): encode(v, f"{path}.{k}") for k, v in value.items()}
        return _to_json(value)

    return {key: encode(state, f"modes.{key}") for key, state in modes.items()}


def _modes_from_json(section, arrays: Mapping[str, np.ndarray]) -> dict[str, dict[str, Any]]:
    """The panels' states of a document: array references resolved, each state checked."""
    if section is None:
        return {}
    if not isinstance(section, Mapping):
        raise ValueError(f"'modes' must be an object of mode: state, got {type(section).__name__}")

    def decode(value, where: str):
        if isinstance(value, Mapping):
            if _ARRAY_REF in value:
                ref = value[_ARRAY_REF]
                if len(value) != 1 or not isinstance(ref, str):
                    raise ValueError(f'{where} must be {{"{_ARRAY_REF}": name}}, got {value!r}')
                if ref not in arrays:
                    raise ValueError(f"the array '{ref}' ({where}) is missing from {_ARRAYS_NAME}")
                array = arrays[ref]
                if array.dtype not in (np.dtype(np.float64), np.dtype(np.int64)):
                    raise ValueError(
                        f"the array '{ref}' ({where}) has dtype {array.dtype}, "
                        "expected float64 or int64"
                    )
                return array
            return {str(k): decode(v, f"{where}.{k}") for k, v in value.items()}
        if isinstance(value, list):
            return [decode(v, f"{where}[{k}]") for k, v in enumerate(value)]
        return value

    modes = {}
    for key, state in section.items():
        if key not in PANEL_MODES:
            raise ValueError(f"modes: unknown mode {key!r} (known: {', '.join(PANEL_MODES)})")
        if not isinstance(state, Mapping):
            raise ValueError(f"modes.{key} must be an object, got {type(state).__name__}")
        decoded = decode(state, f"modes.{key}")
        check_mode_state(key, decoded)
        modes[key] = decoded
    return modes


class _Reader:
    """Typed access to a schema-1 document; every failure names the field or the array."""

    def __init__(self, document: Mapping[str, Any], arrays: Mapping[str, np.ndarray]):
        self.document = document
        self.arrays = arrays

    def array(self, ref, what: str, dtype: str, tail: tuple[int | None, ...]) -> np.ndarray:
        if not isinstance(ref, str):
            raise ValueError(f"'{what}' must name an array in {_ARRAYS_NAME}, got {ref!r}")
        if ref not in self.arrays:
            raise ValueError(f"the array '{ref}' ({what}) is missing from {_ARRAYS_NAME}")
        array = self.arrays[ref]
        if array.dtype != np.dtype(dtype):
            raise ValueError(
                f"the array '{ref}' ({what}) has dtype {array.dtype}, expected {dtype}"
            )
        ok = array.ndim == 1 + len(tail) and all(
            t is None or s == t for s, t in zip(array.shape[1:], tail, strict=True)
        )
        if not ok:
            want = ", ".join(["k", *("k" if t is None else str(t) for t in tail)])
            raise ValueError(
                f"the array '{ref}' ({what}) has shape {array.shape}, expected ({want})"
            )
        if array.dtype.kind == "f" and not np.isfinite(array).all():
            raise ValueError(f"the array '{ref}' ({what}) holds non-finite numbers")
        return array

    def section(self, key: str) -> Mapping[str, Any] | None:
        value = self.document.get(key)
        if value is not None and not isinstance(value, Mapping):
            raise ValueError(f"'{key}' must be an object or null, got {type(value).__name__}")
        return value

    def mesh(self, key: str, corners: int | None) -> MeshArrays | None:
        section = self.section(key)
        if section is None:
            return None
        vertices = self.array(section.get("vertices"), f"{key} vertices", "float64", (3,))
        faces = self.array(section.get("faces"), f"{key} faces", "int64", (corners,))
        if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
            raise ValueError(
                f"{key} faces refer to vertex {int(faces.max())} but there are {len(vertices)} vertices"
            )
        grid = section.get("grid_ij")
        grid = None if grid is None else self.array(grid, f"{key} grid_ij", "int64", (2,))
        if grid is not None and len(grid) != len(vertices):
            raise ValueError(f"{key} grid_ij has {len(grid)} rows for {len(vertices)} vertices")
        trim = section.get("trim")
        if trim is not None:
            if not isinstance(trim, Mapping):
                raise ValueError(f"'{key}.trim' must be an object, got {type(trim).__name__}")
            missing = [name for name in TRIM_ARRAYS if name not in trim]
            if missing:
                raise ValueError(f"'{key}.trim' has no '{missing[0]}'")
            trim = TrimArrays(
                **{
                    name: self.array(trim[name], f"{key} trim {name}", "int64", ())
                    for name in TRIM_ARRAYS
                }
            )
        return MeshArrays(vertices, faces, grid, trim)

    def planes(self, key: str) -> Planes | None:
        section = self.section(key)
        if section is None:
            return None
        normals = self.array(section.get("normals"), f"{key} normals", "float64", (3,))
        offsets = self.array(section.get("offsets"), f"{key} offsets", "float64", ())
        if len(normals) != len(offsets):
            raise ValueError(f"{key} has {len(normals)} normals but {len(offsets)} offsets")
        return Planes(normals, offsets)

    def indices(self, key: str) -> np.ndarray:
        ref = self.document.get(key)
        if ref is None:
            return np.zeros(0, dtype=np.int64)
        return self.array(ref, key, "int64", ())


def _check_options(options) -> dict[str, Any]:
    if not isinstance(options, Mapping):
        raise ValueError(f"'options' must be an object, got {type(options).__name__}")
    options = dict(options)
    if (
        "iterations" in options
        and not 1
        <= finite_number(options["iterations"], "options.iterations", integer=True)
        <= MAX_ITERATIONS
    ):
        raise ValueError(
            f"options.iterations must be from 1 to {MAX_ITERATIONS:,}, got {options['iterations']}"
        )
    if "damping" in options and finite_number(options["damping"], "options.damping") < 0:
        raise ValueError(f"options.damping must not be negative, got {options['damping']}")
    if (
        "n_planes" in options
        and not 1
        <= finite_number(options["n_planes"], "options.n_planes", integer=True)
        <= MAX_PLANES
    ):
        raise ValueError(
            f"options.n_planes must be from 1 to {MAX_PLANES:,}, got {options['n_planes']}"
        )
    if (
        options.get("edge_length") is not None
        and finite_number(options["edge_length"], "options.edge_length") <= 0
    ):
        raise ValueError(f"options.edge_length must be positive, got {options['edge_length']}")
    if "plane_mode" in options and options["plane_mode"] not in PLANE_MODES:
        raise ValueError(
            f"options.plane_mode must be one of {', '.join(PLANE_MODES)}, got {options['plane_mode']!r}"
        )
    if "faces" in options and options["faces"] not in FACE_KINDS:
        raise ValueError(
            f"options.faces must be one of {', '.join(FACE_KINDS)}, got {options['faces']!r}"
        )
    if "mode" in options and options["mode"] not in MODES:
        raise ValueError(f"options.mode must be one of {', '.join(MODES)}, got {options['mode']!r}")
    if options.get("sectors") is not None:
        options["sectors"] = check_sector_record(options["sectors"])
    check_sector_options(options)
    return options


_CAMERA_KEYS = ("position", "focal_point", "view_up")


def _camera_vector(section: Mapping[str, Any], key: str) -> tuple[float, float, float]:
    if key not in section:
        raise ValueError(f"'camera' needs {', '.join(_CAMERA_KEYS)} (no {key})")
    value = section[key]
    if not isinstance(value, list) or len(value) != 3:
        got = f"{len(value)} entries" if isinstance(value, list) else type(value).__name__
        raise ValueError(f"camera {key} must be a list of 3 numbers, got {got}")
    x, y, z = (float(finite_number(c, f"camera {key}[{k}]")) for k, c in enumerate(value))
    return x, y, z


def raw_to_state(document: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> ProjectState:
    """Build a :class:`ProjectState` from a schema-:data:`SCHEMA_VERSION` document and arrays.

    Raises
    ------
    ValueError
        Naming the field or array that is missing, of the wrong type, shape or dtype, or out
        of range.  :func:`load_project` adds the file name and raises :class:`ProjectError`.
    """
    read = _Reader(document, arrays)
    name = document.get("name", "Untitled")
    if not isinstance(name, str):
        raise ValueError(f"'name' must be text, got {name!r}")
    picks_raw = document.get("picks", [])
    if not isinstance(picks_raw, list):
        raise ValueError("'picks' must be a list of [d, theta] pairs")
    if len(picks_raw) > MAX_PICKS:
        raise ValueError(
            f"'picks' holds {len(picks_raw):,} picks, more than the {MAX_PICKS:,} allowed"
        )
    picks = []
    for k, pick in enumerate(picks_raw):
        if not isinstance(pick, list) or len(pick) != 2:
            raise ValueError(f"pick {k} must be a [d, theta] pair, got {pick!r}")
        picks.append(
            (
                float(finite_number(pick[0], f"pick {k} d")),
                float(finite_number(pick[1], f"pick {k} theta")),
            )
        )
    weights_raw = document.get("weights", {})
    if not isinstance(weights_raw, Mapping):
        raise ValueError("'weights' must be an object of term: lambda")
    weights = {}
    for term, value in weights_raw.items():
        if finite_number(value, f"weight '{term}'") < 0:
            raise ValueError(f"weight '{term}' must not be negative, got {value}")
        weights[term] = float(value)

    surface = read.mesh("surface", 3)
    mesh = read.mesh("mesh", 4)
    # Vertex sets refer to the quad mesh when there is one, else to the reference surface.
    target = mesh if mesh is not None else surface
    n_vertices = 0 if target is None else len(target.vertices)
    what_target = "quad mesh" if mesh is not None else "reference surface"

    def in_range(indices: np.ndarray, what: str) -> np.ndarray:
        if indices.size and (indices.min() < 0 or indices.max() >= n_vertices):
            bad = int(indices.max() if indices.max() >= n_vertices else indices.min())
            raise ValueError(
                f"{what} refer to vertex {bad}, but the {what_target} has {n_vertices} vertices"
            )
        return indices

    fixed = in_range(read.indices("fixed"), "fixed vertices")
    supports = in_range(read.indices("supports"), "supports")
    handles = {}
    section = read.section("handles")
    if section is not None:
        indices = in_range(
            read.array(section.get("indices"), "handle indices", "int64", ()), "handles"
        )
        targets = read.array(section.get("targets"), "handle targets", "float64", (3,))
        if len(indices) != len(targets):
            raise ValueError(f"{len(indices)} handle indices but {len(targets)} handle targets")
        handles = {int(i): t for i, t in zip(indices, targets, strict=True)}
    loads = None
    section = read.section("loads")
    if section is not None:
        indices = in_range(read.array(section.get("indices"), "load indices", "int64", ()), "loads")
        values = read.array(section.get("values"), "load values", "float64", ())
        if len(indices) != len(values):
            raise ValueError(f"{len(indices)} load indices but {len(values)} load values")
        loads = Loads(indices, values)
    forces = None
    section = read.section("forces")
    if section is not None:
        edges = read.array(section.get("edges"), "force edges", "int64", (2,))
        in_range(edges.reshape(-1), "force edges")
        w = read.array(section.get("w"), "force densities", "float64", ())
        if len(edges) != len(w):
            raise ValueError(f"{len(edges)} force edges but {len(w)} force densities")
        forces = Forces(edges, w)
    camera = None
    section = read.section("camera")
    if section is not None:
        camera = Camera(*(_camera_vector(section, key) for key in _CAMERA_KEYS))
    history = document.get("history", [])
    if not isinstance(history, list) or not all(isinstance(h, Mapping) for h in history):
        raise ValueError("'history' must be a list of solver reports")

    return ProjectState(
        name=name,
        surface=surface,
        picks=picks,
        plane_family=read.planes("plane_family"),
        general_planes=read.planes("general_planes"),
        weights=weights,
        options=_check_options(document.get("options", {})),
        mesh=mesh,
        fixed=fixed,
        handles=handles,
        supports=supports,
        loads=loads,
        forces=forces,
        camera=camera,
        history=copy.deepcopy(history),
        modes=_modes_from_json(document.get("modes"), arrays),
    )


# --------------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------------


def save_project(
    path: str | os.PathLike, state: ProjectState, *, extra: Mapping[str, Any] | None = None
) -> Path:
    """Save ``state`` to ``path`` atomically and return the absolute path written.

    ``extra`` adds top-level keys to ``project.json`` (the autosave records its origin there);
    readers ignore keys they do not know.

    Raises
    ------
    ProjectError
        The folder does not exist or cannot be written, or the history holds data JSON cannot
        store.  The previous file, if any, is left as it was.
    """
    document, arrays = state_to_raw(state)
    if extra:
        document.update({k: v for k, v in extra.items() if k not in document})
    return write_raw(path, document, arrays)


def load_project(path: str | os.PathLike) -> ProjectState:
    """Read the project at ``path`` (any schema up to :data:`SCHEMA_VERSION`); the file is only read.

    Raises
    ------
    ProjectError
        The file is missing, damaged, not a planarlines project, from a newer schema, or holds
        a missing or malformed array or field; the message names the file and the problem.
    """
    document, arrays = read_raw(path)
    return state_from_raw(document, arrays, where=str(path))


_MESSAGE_LENGTH = 400  # a message quotes values from the file, which may be of any length


def state_from_raw(
    document: Mapping[str, Any], arrays: Mapping[str, np.ndarray], *, where: str
) -> ProjectState:
    """The state of a document and arrays read by :func:`read_raw` from the file ``where``.

    Checks the format, migrates from any schema up to :data:`SCHEMA_VERSION` and checks every
    field and array (:func:`raw_to_state`).

    Raises
    ------
    ProjectError
        As :func:`load_project`.
    """
    fmt = document.get("format")
    if fmt != FORMAT:
        raise ProjectError(
            _shorten(f"{where}: not a planarlines project (format {fmt!r}, expected {FORMAT!r})")
        )
    try:
        raw = migrate({"project": document, "arrays": arrays})
        return raw_to_state(raw["project"], raw["arrays"])
    except (ValueError, KeyError, TypeError, IndexError, OverflowError) as exc:
        message = str(exc) if not isinstance(exc, KeyError) else f"the field {exc} is missing"
        raise ProjectError(_shorten(f"{where}: {message}")) from None


def _shorten(message: str) -> str:
    if len(message) <= _MESSAGE_LENGTH:
        return message
    return message[: _MESSAGE_LENGTH - 1] + "…"
