"""What the funicular and PP+90° modes save: the layout of their states, and its checks.

A mode's ``mode_state()`` (:class:`app.gui.funicular.controller.FunicularController`,
:class:`app.gui.pp90.controller.PP90Controller`) returns a dict of JSON-like values and
``float64`` / ``int64`` arrays (:func:`app.project.state.mode_state`); the project keeps it in
``ProjectState.modes[key]`` and :mod:`app.project.files` saves it.  This module holds no Qt: it
says which entries a state has and checks a state read from a file, so a damaged one is
refused with a message naming the entry (``modes.funicular.supports refer to vertex 99, but
the design has 40 vertices``) before a panel sees it.  Unknown extra entries are kept.

The widget ranges live here too, so that what the check accepts is what the widgets can show
exactly (a value outside a slider's range would come back clamped).

Funicular (Section 3)::

    design_kind "vault" | "corners" | "cable" | "surface",  nx, ny (grid), lx, ly, rise [m],
    area_load [kN/m²], n_planes, iterations, pq (P+PQ+F), weights {term: λ} (the sliders),
    user_weights {term: λ} (optional: the terms the designer set, overrides of the route's
    defaults; a state without it takes the weights that differ from the defaults),
    design    null | {vertices (n, 3), faces (t, 3)}        the funicular design surface
    supports  (k,) int64                                     vertices of the design
    found     null | {forces (e,), loads (n,), area_load, supports (k,)}   form-found FDM
    outcome   null | {vertices (N, 3), faces (F, 4), edges (E, 2), forces (E,), supports,
                      loads (N,), airy (N, 3), reciprocal_vertices (F, 3),
                      reciprocal_edges (R, 2), report {...}, history [{...}, ...],
                      and for a mesh cut to its walls (optional) the arrays of a
                      TrimArrays by their names (state.TRIM_ARRAYS)}

PP+90° (Section 4)::

    curve (k, 2), closed, origin [x, y], a0, a1 (Eq. 6), m, n (samples),
    horizontal_family null | "U" | "V", ground_boundary, soft_orthogonality, iterations,
    weights {term: λ},
    mesh      null | {vertices (n, 3), faces (f, 4), grid_ij null | (n, 2)}   the edited mesh
    fixed (k,) int64,  handle_indices (h,) int64,  handle_targets (h, 3),
    report    null | {...}      the last committed edit (PP90Report.as_dict())
    history   [{...}, ...]      its energies per iteration
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from app.project.state import TRIM_ARRAYS, TrimArrays, finite_number

__all__ = [
    "A_RANGE",
    "FUNICULAR_DESIGNS",
    "FUNICULAR_ITERATIONS",
    "FUNICULAR_LENGTH_RANGE",
    "FUNICULAR_PLANES",
    "GRID_RANGE",
    "LOAD_RANGE",
    "ORIGIN_RANGE",
    "PP90_ITERATIONS",
    "PP90_SAMPLES",
    "check_mode_state",
]

FUNICULAR_DESIGNS = ("vault", "corners", "cable", "surface")
GRID_RANGE = (2, 60)  # nx, ny
FUNICULAR_LENGTH_RANGE = (0.5, 200.0)  # lx, ly, rise [m]
LOAD_RANGE = (0.1, 10.0)  # the area load slider [kN/m²], logarithmic
FUNICULAR_PLANES = (3, 60)
FUNICULAR_ITERATIONS = (1, 500)

ORIGIN_RANGE = (-20.0, 20.0)  # each coordinate of the origin of zeta -> sqrt(zeta)
A_RANGE = (-1.0, 2.0)  # a0 and a1 of Eq. (6)
PP90_SAMPLES = (3, 80)  # m, n
PP90_ITERATIONS = (1, 500)
HORIZONTAL_FAMILIES = (None, "U", "V")


class _Entries:
    """Typed access to one state; every failure names the entry (``modes.pp90.fixed``)."""

    def __init__(self, state: Mapping[str, Any], where: str):
        if not isinstance(state, Mapping):
            raise ValueError(f"{where} must be an object, got {type(state).__name__}")
        self.state = state
        self.where = where

    def get(self, key: str):
        if key not in self.state:
            raise ValueError(f"{self.where}.{key} is missing")
        return self.state[key]

    def number(self, key, lo=None, hi=None, *, integer: bool = False, positive: bool = False):
        value = finite_number(self.get(key), f"{self.where}.{key}", integer=integer)
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise ValueError(f"{self.where}.{key} must be in [{lo}, {hi}], got {value!r}")
        if positive and not value > 0:
            raise ValueError(f"{self.where}.{key} must be positive, got {value!r}")
        return value

    def flag(self, key: str) -> bool:
        value = self.get(key)
        if not isinstance(value, bool):
            raise ValueError(f"{self.where}.{key} must be true or false, got {value!r}")
        return value

    def choice(self, key: str, choices) -> Any:
        value = self.get(key)
        if value not in choices or isinstance(value, bool):
            known = ", ".join("null" if c is None else repr(c) for c in choices)
            raise ValueError(f"{self.where}.{key} must be one of {known}, got {value!r}")
        return value

    def array(self, key: str, kind: str, tail: tuple[int, ...], *, rows: int | None = None):
        value = self.get(key)
        what = f"{self.where}.{key}"
        dtype = np.float64 if kind == "f" else np.int64
        if not isinstance(value, np.ndarray) or value.dtype != dtype:
            got = value.dtype if isinstance(value, np.ndarray) else type(value).__name__
            raise ValueError(f"{what} must be an array of {np.dtype(dtype)}, got {got}")
        if value.ndim != 1 + len(tail) or value.shape[1:] != tail:
            want = ", ".join(["k", *map(str, tail)])
            raise ValueError(f"{what} has shape {value.shape}, expected ({want})")
        if rows is not None and value.shape[0] != rows:
            raise ValueError(f"{what} has {value.shape[0]} rows, expected {rows}")
        if kind == "f" and not np.isfinite(value).all():
            raise ValueError(f"{what} holds non-finite numbers")
        return value

    def indices(self, key: str, n: int, of: str, tail: tuple[int, ...] = ()) -> np.ndarray:
        value = self.array(key, "i", tail)
        if value.size and (value.min() < 0 or value.max() >= n):
            bad = int(value.max() if value.max() >= n else value.min())
            raise ValueError(
                f"{self.where}.{key} refer to vertex {bad}, but the {of} has {n} vertices"
            )
        return value

    def section(self, key: str) -> _Entries | None:
        value = self.get(key)
        if value is None:
            return None
        return _Entries(value, f"{self.where}.{key}")

    def mapping(self, key: str) -> Mapping:
        value = self.get(key)
        if not isinstance(value, Mapping):
            raise ValueError(f"{self.where}.{key} must be an object, got {type(value).__name__}")
        return value

    def weights(self, key: str = "weights") -> None:
        for term, value in self.mapping(key).items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{self.where}.{key}.{term} must be a number, got {value!r}")
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{self.where}.{key}.{term} must be ≥ 0, got {value!r}")

    def reports(self, key: str) -> None:
        value = self.get(key)
        if not isinstance(value, list) or not all(isinstance(h, Mapping) for h in value):
            raise ValueError(f"{self.where}.{key} must be a list of objects")

    def mesh(self, key: str, corners: int, of: str) -> tuple[int, _Entries] | None:
        section = self.section(key)
        if section is None:
            return None
        vertices = section.array("vertices", "f", (3,))
        n = vertices.shape[0]
        section.indices("faces", n, of, (corners,))
        return n, section


def _check_funicular(e: _Entries) -> None:
    e.choice("design_kind", FUNICULAR_DESIGNS)
    for key in ("nx", "ny"):
        e.number(key, *GRID_RANGE, integer=True)
    for key in ("lx", "ly", "rise"):
        e.number(key, *FUNICULAR_LENGTH_RANGE)
    e.number("area_load", *LOAD_RANGE)
    e.number("n_planes", *FUNICULAR_PLANES, integer=True)
    e.number("iterations", *FUNICULAR_ITERATIONS, integer=True)
    e.flag("pq")
    if "pp" in e.state:  # (saved before PP+F: P+F)
        e.flag("pp")
    e.weights()
    if "user_weights" in e.state:
        e.weights("user_weights")
    design = e.mesh("design", 3, "design")
    n = 0 if design is None else design[0]
    e.indices("supports", n, "design")
    found = e.section("found")
    if found is not None:
        if design is None:
            raise ValueError(f"{e.where}.found is set but there is no design")
        found.array("forces", "f", ())
        found.array("loads", "f", (), rows=n)
        found.number("area_load", positive=True)
        found.indices("supports", n, "design")
    outcome = e.section("outcome")
    if outcome is None:
        return
    mesh = e.mesh("outcome", 4, "result mesh")
    assert mesh is not None
    n_out = mesh[0]
    edges = outcome.indices("edges", n_out, "result mesh", (2,))
    outcome.array("forces", "f", (), rows=edges.shape[0])
    outcome.indices("supports", n_out, "result mesh")
    outcome.array("loads", "f", (), rows=n_out)
    outcome.array("airy", "f", (3,), rows=n_out)
    rv = outcome.array("reciprocal_vertices", "f", (3,))
    outcome.indices("reciprocal_edges", rv.shape[0], "force diagram", (2,))
    outcome.mapping("report")
    outcome.reports("history")
    if TRIM_ARRAYS[0] in outcome.state:  # a mesh cut to its walls (optional)
        try:
            trim = TrimArrays(**{key: outcome.get(key) for key in TRIM_ARRAYS})
        except ValueError as exc:
            raise ValueError(f"{outcome.where}: {exc}") from None
        if trim.largest_vertex() >= n_out:
            raise ValueError(
                f"{outcome.where}: the trim names vertex {trim.largest_vertex()}, but the "
                f"result mesh has {n_out} vertices"
            )


def _check_pp90(e: _Entries) -> None:
    e.array("curve", "f", (2,))
    e.flag("closed")
    origin = e.get("origin")
    if not isinstance(origin, list) or len(origin) != 2:
        raise ValueError(f"{e.where}.origin must be a pair [x, y], got {origin!r}")
    xy = _Entries({"x": origin[0], "y": origin[1]}, f"{e.where}.origin")
    xy.number("x", *ORIGIN_RANGE)
    xy.number("y", *ORIGIN_RANGE)
    e.number("a0", *A_RANGE)
    e.number("a1", *A_RANGE)
    e.number("m", *PP90_SAMPLES, integer=True)
    e.number("n", *PP90_SAMPLES, integer=True)
    e.choice("horizontal_family", HORIZONTAL_FAMILIES)
    e.flag("ground_boundary")
    e.flag("soft_orthogonality")
    e.number("iterations", *PP90_ITERATIONS, integer=True)
    e.weights()
    mesh = e.mesh("mesh", 4, "mesh")
    n = 0 if mesh is None else mesh[0]
    if mesh is not None and mesh[1].get("grid_ij") is not None:
        mesh[1].array("grid_ij", "i", (2,), rows=n)
    e.indices("fixed", n, "mesh")
    handles = e.indices("handle_indices", n, "mesh")
    e.array("handle_targets", "f", (3,), rows=handles.shape[0])
    if e.get("report") is not None:
        e.mapping("report")
    e.reports("history")


_CHECKS = {"funicular": _check_funicular, "pp90": _check_pp90}


def check_mode_state(key: str, state: Mapping[str, Any], where: str | None = None) -> None:
    """Check a panel state read from a file (its layout is in the module docstring).

    Raises
    ------
    ValueError
        For an unknown mode, or naming the entry that is missing, of the wrong type, dtype
        or shape, out of its widget's range, or referring to a vertex that does not exist.
    """
    if key not in _CHECKS:
        raise ValueError(f"unknown mode {key!r} in modes (known: {', '.join(_CHECKS)})")
    _CHECKS[key](_Entries(state, where or f"modes.{key}"))
