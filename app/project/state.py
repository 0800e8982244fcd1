"""The application's model: everything a project holds, as plain data.

A :class:`ProjectState` is what the main window edits and what :mod:`app.project` saves.  It
holds numpy arrays (``float64`` geometry, ``int64`` indices) inside small frozen records, so a
record handed to the solver thread or to the 3D view cannot change under it; the window
replaces records instead of mutating them.  Arrays are copied and coerced on construction.

Angles: a pick ``(d, theta)`` is a vertical plane at signed distance ``d`` [m] from the
surface's barycentre whose trace on the ground makes the angle ``theta`` [rad] with the x
axis, ``theta`` in ``[0, pi)`` (paper Sec. 2.2.1).  Degrees appear only in widgets.

Equality (``==``) of states and records is exact: arrays compare by dtype, shape and bytes,
so a save/load round trip is checked bit for bit.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from solver.pq.pipeline import DEFAULT_WEIGHTS as PQ_DEFAULT_WEIGHTS

__all__ = [
    "DEFAULT_OPTIONS",
    "DEFAULT_WEIGHTS",
    "MODES",
    "MODE_INFO",
    "ModeInfo",
    "PANEL_MODES",
    "PLANE_MODES",
    "WEIGHT_TERMS",
    "TRIM_ARRAYS",
    "TrimArrays",
    "Camera",
    "Forces",
    "Loads",
    "MeshArrays",
    "Planes",
    "ProjectState",
    "arrays_identical",
    "finite_number",
    "mode_state",
    "plain",
    "same_mode_states",
]

# Energy terms of Eq. (16) (and Table 2's lambda_7, the tangent-plane proximity of Eq. 15),
# named as solver/core/energies names them.
WEIGHT_TERMS: tuple[str, ...] = ("pp", "pq", "orth", "static", "fair", "prox", "prox_tan")

# A new project's weights: the P+PQ route's, defined once in the solver.
DEFAULT_WEIGHTS: dict[str, float] = {
    k: float(v) for k, v in PQ_DEFAULT_WEIGHTS.as_dict().items() if k in WEIGHT_TERMS
}


@dataclass(frozen=True)
class ModeInfo:
    """A design mode of the window: its key (``options["mode"]``), its name and a short one."""

    key: str
    label: str
    short: str


# The one list of the design modes, in the order the window offers them.
MODE_INFO: tuple[ModeInfo, ...] = (
    ModeInfo("pq", "P+PQ or P+90°: planar lines on a given surface", "P+PQ"),
    ModeInfo("funicular", "P+F: funicular shells (forces, Airy surface)", "funicular"),
    ModeInfo("pp90", "PP+90°: orthogonal planar lines (Wunderlich)", "PP+90°"),
)
MODES: tuple[str, ...] = tuple(m.key for m in MODE_INFO)
# The modes whose designs the project holds in ProjectState.modes[key] (P+PQ's are the
# project's own fields); their layouts are in app/project/mode_states.py.
PANEL_MODES: tuple[str, ...] = ("funicular", "pp90")
PLANE_MODES: tuple[str, ...] = ("vertical", "free", "horizontal")

DEFAULT_OPTIONS: dict[str, Any] = {
    "iterations": 100,  # a cap: a run stops when it converges
    "damping": 1e-6,  # Sec. 5.2: Levenberg-Marquardt with a fixed damping of 1e-6
    "plane_mode": "vertical",
    "edge_length": None,  # None: the remesher picks a spacing from the surface size
    "n_planes": 12,
    "mode": "pq",
}


def arrays_identical(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    """True when both are None or both have the same dtype, shape and bytes (NaNs included)."""
    if a is None or b is None:
        return a is None and b is None
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def finite_number(value, what: str, *, integer: bool = False) -> float | int:
    """``value`` when it is a finite number (a whole one with ``integer``), else ValueError
    naming ``what`` (the project file's and the panel states' checks)."""
    kinds = (int,) if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kinds) or not math.isfinite(value):
        raise ValueError(
            f"{what} must be a finite {'whole number' if integer else 'number'}, got {value!r}"
        )
    return value


def _float_array(value, shape_tail: tuple[int, ...], what: str) -> np.ndarray:
    arr = np.array(value, dtype=np.float64, copy=True)
    if arr.size == 0 and arr.ndim < 1 + len(shape_tail):
        arr = arr.reshape((0, *shape_tail))
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = ", ".join(["k", *map(str, shape_tail)])
        raise ValueError(f"{what} must have shape ({want}), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{what} hold non-finite numbers")
    return arr


def _index_array(value, shape_tail: tuple[int, ...], what: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.size == 0:
        arr = arr.reshape((0, *shape_tail)) if arr.ndim < 1 + len(shape_tail) else arr
        arr = arr.astype(np.int64)
    if arr.dtype.kind not in "iu":
        raise ValueError(f"{what} must be integer indices, got dtype {arr.dtype}")
    arr = np.array(arr, dtype=np.int64, copy=True)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = ", ".join(["k", *map(str, shape_tail)])
        raise ValueError(f"{what} must have shape ({want}), got {arr.shape}")
    return arr


def _records_equal(a, b) -> bool:
    if type(a) is not type(b):
        return NotImplemented
    for f in fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not (isinstance(x, np.ndarray) and isinstance(y, np.ndarray)):
                return False
            if not arrays_identical(x, y):
                return False
        elif x != y:
            return False
    return True


def _offsets_array(value, n_items: int, what: str) -> np.ndarray:
    o = _index_array(value, (), what)
    if o.size == 0 or o[0] != 0 or o[-1] != n_items or np.any(np.diff(o) < 0):
        raise ValueError(f"{what} must rise from 0 to {n_items}")
    return o


@dataclass(frozen=True, eq=False)
class TrimArrays:
    """What a mesh cut to its design's boundary holds besides its quads (solver/pq/trim.py).

    Its polygons: ``polygon_vertices`` split at ``polygon_offsets``; its polylines:
    ``line_vertices`` split at ``line_offsets``, each of ``line_family`` 0 (U) or 1 (V) and
    grid line ``line_index``; and its vertices on the design's boundary (``boundary``), at the
    plan's corners (``corners``) and where the boundary crosses an edge (``cuts``).
    """

    polygon_vertices: np.ndarray
    polygon_offsets: np.ndarray
    line_vertices: np.ndarray
    line_offsets: np.ndarray
    line_family: np.ndarray
    line_index: np.ndarray
    boundary: np.ndarray
    corners: np.ndarray
    cuts: np.ndarray

    def __post_init__(self):
        pv = _index_array(self.polygon_vertices, (), "trim polygon_vertices")
        po = _offsets_array(self.polygon_offsets, pv.size, "trim polygon_offsets")
        if np.any(np.diff(po) < 3):
            raise ValueError("trim polygons need at least 3 vertices each")
        lv = _index_array(self.line_vertices, (), "trim line_vertices")
        lo = _offsets_array(self.line_offsets, lv.size, "trim line_offsets")
        fam = _index_array(self.line_family, (), "trim line_family")
        idx = _index_array(self.line_index, (), "trim line_index")
        if fam.size != lo.size - 1 or idx.size != lo.size - 1:
            raise ValueError("trim line_family and line_index need one entry per polyline")
        if fam.size and (fam.min() < 0 or fam.max() > 1):
            raise ValueError("trim line_family holds 0 (U) or 1 (V)")
        for name, value in (("polygon_vertices", pv), ("polygon_offsets", po)):
            object.__setattr__(self, name, value)
        for name, value in (
            ("line_vertices", lv),
            ("line_offsets", lo),
            ("line_family", fam),
            ("line_index", idx),
        ):
            object.__setattr__(self, name, value)
        for name in ("boundary", "corners", "cuts"):
            object.__setattr__(self, name, _index_array(getattr(self, name), (), f"trim {name}"))

    def largest_vertex(self) -> int:
        """The largest vertex index any of the arrays names (-1 when none)."""
        parts = [self.polygon_vertices, self.line_vertices, self.boundary, self.corners, self.cuts]
        return max((int(a.max()) for a in parts if a.size), default=-1)

    def polygons(self) -> list[np.ndarray]:
        o = self.polygon_offsets
        return [self.polygon_vertices[o[k] : o[k + 1]] for k in range(o.size - 1)]

    def lines(self) -> list[tuple[int, int, np.ndarray]]:
        """(family 0/1, grid line index, vertices) of every polyline."""
        o = self.line_offsets
        return [
            (int(self.line_family[k]), int(self.line_index[k]), self.line_vertices[o[k] : o[k + 1]])
            for k in range(o.size - 1)
        ]

    __eq__ = _records_equal
    __hash__ = None  # type: ignore[assignment]


# the arrays of a TrimArrays, by name (a mode state that keeps a cut mesh holds them flat)
TRIM_ARRAYS = tuple(f.name for f in fields(TrimArrays))


@dataclass(frozen=True, eq=False)
class MeshArrays:
    """A polygon mesh as arrays: vertices ``(n, 3) float64``, faces ``(m, k) int64``.

    ``k`` is 3 for the reference surface and 4 for the quad mesh.  ``grid_ij`` ``(n, 2) int64``
    holds the grid index of every vertex when the mesh came from a grid (solver/core/mesh.py);
    ``trim`` the polygons, polylines and boundary vertices of a quad mesh cut to its design's
    boundary.
    """

    vertices: np.ndarray
    faces: np.ndarray
    grid_ij: np.ndarray | None = None
    trim: TrimArrays | None = None

    def __post_init__(self):
        v = _float_array(self.vertices, (3,), "mesh vertices")
        f = np.asarray(self.faces)
        if f.ndim != 2 or f.shape[1] < 3:
            raise ValueError(f"mesh faces must have shape (m, k) with k >= 3, got {f.shape}")
        f = _index_array(f, (f.shape[1],), "mesh faces")
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise ValueError(f"mesh faces refer to vertex {int(f.max())} of {len(v)} vertices")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)
        if self.grid_ij is not None:
            g = _index_array(self.grid_ij, (2,), "mesh grid_ij")
            if len(g) != len(v):
                raise ValueError(f"mesh grid_ij has {len(g)} rows for {len(v)} vertices")
            object.__setattr__(self, "grid_ij", g)
        if self.trim is not None and self.trim.largest_vertex() >= len(v):
            raise ValueError(
                f"the mesh's trim names vertex {self.trim.largest_vertex()} of {len(v)} vertices"
            )

    __eq__ = _records_equal
    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Planes:
    """Planes ``n · x = offset``: unit ``normals (k, 3) float64`` and ``offsets (k,) float64``."""

    normals: np.ndarray
    offsets: np.ndarray

    def __post_init__(self):
        n = _float_array(self.normals, (3,), "plane normals")
        d = _float_array(self.offsets, (), "plane offsets")
        if len(n) != len(d):
            raise ValueError(f"{len(n)} plane normals but {len(d)} offsets")
        object.__setattr__(self, "normals", n)
        object.__setattr__(self, "offsets", d)

    def __len__(self) -> int:
        return int(self.offsets.shape[0])

    __eq__ = _records_equal
    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Loads:
    """Vertical vertex loads ``p_i`` (> 0 downward, Eq. 11): ``indices (k,)``, ``values (k,)``."""

    indices: np.ndarray
    values: np.ndarray

    def __post_init__(self):
        i = _index_array(self.indices, (), "load indices")
        p = _float_array(self.values, (), "load values")
        if len(i) != len(p):
            raise ValueError(f"{len(i)} load indices but {len(p)} load values")
        object.__setattr__(self, "indices", i)
        object.__setattr__(self, "values", p)

    __eq__ = _records_equal
    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Forces:
    """Force densities ``w`` per edge (Eq. 2; w > 0 compression): ``edges (e, 2)``, ``w (e,)``."""

    edges: np.ndarray
    w: np.ndarray

    def __post_init__(self):
        e = _index_array(self.edges, (2,), "force edges")
        w = _float_array(self.w, (), "force densities")
        if len(e) != len(w):
            raise ValueError(f"{len(e)} force edges but {len(w)} force densities")
        object.__setattr__(self, "edges", e)
        object.__setattr__(self, "w", w)

    __eq__ = _records_equal
    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True)
class Camera:
    """A 3D view: camera position, focal point and view-up vector (pyvista's camera_position)."""

    position: tuple[float, float, float]
    focal_point: tuple[float, float, float]
    view_up: tuple[float, float, float]

    def __post_init__(self):
        for name in ("position", "focal_point", "view_up"):
            value = tuple(float(c) for c in getattr(self, name))
            if len(value) != 3 or not all(math.isfinite(c) for c in value):
                raise ValueError(f"camera {name} must be 3 finite numbers, got {value}")
            object.__setattr__(self, name, value)


def _handle_target(index, target) -> np.ndarray:
    t = np.array(target, dtype=np.float64, copy=True)
    if t.shape != (3,) or not np.isfinite(t).all():
        raise ValueError(f"handle {index}: target must be 3 finite numbers, got {target!r}")
    return t


def plain(value):
    """``value`` as JSON-like Python data: numpy scalars and arrays become floats, ints, lists."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    return _python_scalar(value)


def _python_scalar(value):
    """A numpy scalar as the Python bool, int or float; anything else as it is."""
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def mode_state(value, what: str = "mode state"):
    """A copy of a mode panel's state as JSON-like data with float64 / int64 arrays.

    Mappings (string keys), lists, numbers, strings, booleans and None are kept as plain
    Python data (numpy scalars become numbers); arrays are copied as ``float64`` (floats) or
    ``int64`` (integers) and may appear as values of mappings only, not inside lists (a
    project file names each array by its path of keys).

    Raises
    ------
    ValueError
        Naming the entry that is of an unsupported type or dtype.
    """
    if isinstance(value, Mapping):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise ValueError(f"{what}: keys must be text, got {key!r}")
            out[key] = mode_state(item, f"{what}.{key}")
        return out
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f":
            return np.array(value, dtype=np.float64, copy=True)
        if value.dtype.kind in "iu":
            return np.array(value, dtype=np.int64, copy=True)
        raise ValueError(f"{what}: arrays must hold floats or integers, got dtype {value.dtype}")
    if isinstance(value, list | tuple):
        items = []
        for k, item in enumerate(value):
            if isinstance(item, np.ndarray):
                raise ValueError(f"{what}[{k}]: arrays inside lists are not supported")
            items.append(mode_state(item, f"{what}[{k}]"))
        return items
    value = _python_scalar(value)
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise ValueError(f"{what}: {type(value).__name__} cannot be stored in a project")


def same_mode_states(a, b) -> bool:
    """Exact equality of mode states: arrays by dtype, shape and bytes, floats bit for bit."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and arrays_identical(a, b)
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(same_mode_states(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(same_mode_states(x, y) for x, y in zip(a, b, strict=True))
    return _same_plain(a, b)


def _empty_indices() -> np.ndarray:
    return np.zeros(0, dtype=np.int64)


@dataclass(eq=False)
class ProjectState:
    """Everything a planarlines project holds (what File › Save writes).

    Attributes
    ----------
    name : str
    surface : MeshArrays or None
        The designer's reference surface, triangles ``(m, 3)``.
    picks : list of (d, theta)
        Planes picked on the (d, theta) quality map (Sec. 2.2.1), theta in radians.
    plane_family : Planes or None
        The family interpolated through the picks (or chosen otherwise), in order.
    general_planes : Planes or None
        Planes given directly by normal and offset (non-vertical, sun directions, Fig. 22).
    weights : dict of str to float
        lambda per energy term of Eq. (16), keyed as :data:`WEIGHT_TERMS`; 0 switches a term off.
    options : dict
        ``iterations``, ``damping``, ``plane_mode`` (``"vertical" | "free" | "horizontal"``),
        ``edge_length`` (float or None), ``n_planes``, ``mode`` (``"pq" | "funicular" | "pp90"``).
    mesh : MeshArrays or None
        The quad mesh ``(m, 4)`` (remeshed or optimised).
    fixed : (k,) int64
        Fixed vertex indices of the quad mesh (pink in the editor, Figs. 19-20).
    handles : dict of int to (3,) float64
        Handle vertices and the targets they are pulled to (yellow).
    supports : (k,) int64
        Supported vertices (Sec. 3: no equilibrium condition there).
    loads : Loads or None
    forces : Forces or None
    camera : Camera or None
    history : list of dict
        Solver reports (JSON-compatible dicts), oldest first.
    modes : dict of str to dict
        The designs of the panel modes (:data:`PANEL_MODES`), keyed by mode: what each
        panel's ``mode_state()`` returned (see :func:`mode_state`).  A mode without an entry
        is in its initial state.
    """

    name: str = "Untitled"
    surface: MeshArrays | None = None
    picks: list[tuple[float, float]] = field(default_factory=list)
    plane_family: Planes | None = None
    general_planes: Planes | None = None
    weights: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_WEIGHTS))
    options: dict[str, Any] = field(default_factory=lambda: dict(DEFAULT_OPTIONS))
    mesh: MeshArrays | None = None
    fixed: np.ndarray = field(default_factory=_empty_indices)
    handles: dict[int, np.ndarray] = field(default_factory=dict)
    supports: np.ndarray = field(default_factory=_empty_indices)
    loads: Loads | None = None
    forces: Forces | None = None
    camera: Camera | None = None
    history: list[dict[str, Any]] = field(default_factory=list)
    modes: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self):
        self.name = str(self.name)
        self.picks = [(float(d), float(t)) for d, t in self.picks]
        self.weights = {str(k): float(v) for k, v in self.weights.items()}
        self.options = plain({**DEFAULT_OPTIONS, **dict(self.options)})
        self.fixed = _index_array(self.fixed, (), "fixed vertices")
        self.supports = _index_array(self.supports, (), "supports")
        self.handles = {int(i): _handle_target(i, t) for i, t in self.handles.items()}
        self.history = [plain(report) for report in self.history]
        modes = {}
        for key, value in dict(self.modes).items():
            if key not in PANEL_MODES:
                raise ValueError(f"unknown mode {key!r} in modes (known: {', '.join(PANEL_MODES)})")
            if not isinstance(value, Mapping):
                raise ValueError(f"modes.{key} must be a mapping, got {type(value).__name__}")
            modes[key] = mode_state(value, f"modes.{key}")
        self.modes = modes

    def copy(self) -> ProjectState:
        """A deep copy (arrays included), e.g. for an undo snapshot."""
        return copy.deepcopy(self)

    def __eq__(self, other):
        if not isinstance(other, ProjectState):
            return NotImplemented
        for f in fields(self):
            x, y = getattr(self, f.name), getattr(other, f.name)
            if f.name == "handles":
                if x.keys() != y.keys() or not all(arrays_identical(x[k], y[k]) for k in x):
                    return False
            elif isinstance(x, np.ndarray):
                if not arrays_identical(x, y):
                    return False
            elif f.name == "modes":
                if not same_mode_states(x, y):
                    return False
            elif f.name in ("weights", "options", "history", "picks"):
                if not _same_plain(x, y):
                    return False
            elif x != y:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]


def _same_plain(a, b) -> bool:
    """Exact equality of JSON-like data, treating NaN as equal to NaN and 0.0 != -0.0."""
    if isinstance(a, float) and isinstance(b, float):
        return a.hex() == b.hex() if not (math.isnan(a) and math.isnan(b)) else True
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(_same_plain(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same_plain(x, y) for x, y in zip(a, b, strict=True))
    return type(a) is type(b) and a == b
