"""Files of the funicular commands (paper Section 3): supports, FORCES.json and line OBJs.

``FORCES.json`` is ``{"edges": [[i, j, w], ...], "supports": [i, ...], "loads": [[i, p], ...]}``
with 0-based indices into the surface file (w > 0 compression, p > 0 downward); a supports file
is a JSON list, ``{"supports": [...]}`` or whitespace-separated vertex indices.
"""

from __future__ import annotations

import math
import pathlib
import re

import numpy as np

from app.io.atomic import atomic_write
from app.io.results import MAX_INPUT_BYTES, read_json
from solver.core.errors import InputError

__all__ = ["read_forces_file", "read_supports_file", "write_lines_obj"]


def _index_map(surface):
    """File vertex index -> surface vertex index (the loader drops unreferenced vertices)."""
    src = np.asarray(surface.source_vertex_index, np.int64)
    inv = -np.ones(int(src.max()) + 1 if src.size else 0, np.int64)
    inv[src] = np.arange(src.size)
    return inv


def _map_indices(idx, inv, label: str, what: str) -> np.ndarray:
    idx = np.asarray(idx, np.int64)
    bad = (idx < 0) | (idx >= inv.size)
    if bad.any():
        k = int(np.flatnonzero(bad.ravel())[0])
        raise InputError(
            f"{label}: {what} refers to vertex {int(idx.ravel()[k])}, outside 0..{inv.size - 1}"
        )
    out = inv[idx]
    if (out < 0).any():
        k = int(np.flatnonzero((out < 0).ravel())[0])
        raise InputError(
            f"{label}: {what} refers to vertex {int(idx.ravel()[k])}, which belongs to no face"
        )
    return out


def _number(value) -> float | None:
    """A JSON number (not a boolean) as a finite float, else None."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        x = float(value)
    except OverflowError:  # an integer beyond the floats
        return None
    return x if math.isfinite(x) else None


def _is_index(value, n: int) -> bool:
    """A whole number from 0 to n - 1 (checked before any conversion to int64, so that 1e20
    or an integer beyond int64 is refused rather than overflowing)."""
    x = _number(value)
    return x is not None and x.is_integer() and 0 <= x < n


def _int_list(items, label: str, what: str, n: int) -> np.ndarray:
    """Vertex indices of the file, each a whole number from 0 to n - 1."""
    if not isinstance(items, list):
        raise InputError(f"{label}: {what} must be a list of vertex indices")
    out = []
    for k, it in enumerate(items):
        x = _number(it)
        if x is None or not x.is_integer():
            raise InputError(f"{label}: {what} entry {k} is not a vertex index: {_shown(it)}")
        if not 0 <= x < n:
            raise InputError(f"{label}: {what} refers to vertex {_shown(it)}, outside 0..{n - 1}")
        out.append(int(x))
    return np.asarray(out, np.int64)


def _shown(value, width: int = 40) -> str:
    """``repr(value)`` cut to ``width`` characters, for a one-line message."""
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def read_supports_file(path, surface) -> np.ndarray:
    """Support vertex indices from a file: a JSON list, ``{"supports": [...]}`` (a FORCES.json
    works) or whitespace-separated integers; 0-based indices into the surface file."""
    p = pathlib.Path(path)
    try:
        if p.stat().st_size > MAX_INPUT_BYTES:
            raise InputError(
                f"{p.name}: the supports file has more than {MAX_INPUT_BYTES // 2**20} MB"
            )
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{p.name}: no such supports file ({p})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p.name}: cannot read the supports file: {exc}") from None
    if not text.lstrip().startswith(("[", "{")):  # whitespace-separated indices
        doc = []
        for t in text.split():
            if not re.fullmatch(r"[+-]?[0-9]{1,30}", t):
                raise InputError(
                    f"{p.name}: a supports file holds vertex indices (JSON or "
                    f"whitespace-separated); found {_shown(t)}"
                )
            doc.append(int(t))
    else:
        doc = read_json(p, "supports file")
    if isinstance(doc, dict):
        if "supports" not in doc:
            raise InputError(
                f'{p.name}: expected a list of vertex indices or {{"supports": [...]}}'
            )
        doc = doc["supports"]
    inv = _index_map(surface)
    idx = _int_list(doc, p.name, "supports", inv.size)
    if idx.size == 0:
        raise InputError(f"{p.name}: the supports file lists no vertex")
    return np.unique(_map_indices(idx, inv, p.name, "supports"))


def read_forces_file(path, surface) -> dict:
    """Parse FORCES.json for ``surface``.

    Returns a dict with ``w`` (per ``surface.edges``; absent edges 0), and optionally
    ``supports`` (indices) and ``loads`` (per vertex, unlisted vertices 0).
    """
    from solver.funicular.forces import edge_lookup

    p = pathlib.Path(path)
    doc = read_json(p, "forces file")
    if not isinstance(doc, dict) or "edges" not in doc:
        raise InputError(
            f'{p.name}: expected {{"edges": [[i, j, w], ...], "supports": [...], "loads": [[i, p], ...]}}'
        )
    items = doc["edges"]
    if not isinstance(items, list) or not items:
        raise InputError(f"{p.name}: 'edges' must be a non-empty list of [i, j, w]")
    inv = _index_map(surface)
    ij, w = [], []
    for k, it in enumerate(items):
        ok = isinstance(it, list) and len(it) == 3 and all(_number(x) is not None for x in it)
        if not ok or not all(float(x).is_integer() for x in it[:2]):
            raise InputError(
                f"{p.name}: edge entry {k} must be [i, j, w] with vertex indices i, j and a "
                f"finite w; got {_shown(it)}"
            )
        if not (_is_index(it[0], inv.size) and _is_index(it[1], inv.size)):
            raise InputError(
                f"{p.name}: edge entry {k} refers to a vertex outside 0..{inv.size - 1}: {_shown(it)}"
            )
        ij.append((int(it[0]), int(it[1])))
        w.append(float(it[2]))
    ij = _map_indices(np.asarray(ij, np.int64), inv, p.name, "an edge")
    n = surface.n_vertices
    pos = edge_lookup(surface.edges, ij[:, 0], ij[:, 1], n)
    if (pos < 0).any():
        k = int(np.flatnonzero(pos < 0)[0])
        a, b = items[k][0], items[k][1]
        raise InputError(f"{p.name}: edge entry {k} ({a}-{b}) is not an edge of the surface")
    if np.unique(pos).size != pos.size:
        dup = np.flatnonzero(np.bincount(pos) > 1)[0]
        raise InputError(
            f"{p.name}: the edge {int(surface.edges[dup, 0])}-{int(surface.edges[dup, 1])} is listed twice"
        )
    wf = np.zeros(surface.edges.shape[0])
    wf[pos] = w
    out = {"w": wf}
    if "supports" in doc:
        out["supports"] = np.unique(
            _map_indices(
                _int_list(doc["supports"], p.name, "supports", inv.size), inv, p.name, "supports"
            )
        )
    if "loads" in doc:
        lo = doc["loads"]
        if not isinstance(lo, list):
            raise InputError(f"{p.name}: 'loads' must be a list of [i, p]")
        loads = np.zeros(n)
        for k, it in enumerate(lo):
            ok = isinstance(it, list) and len(it) == 2 and all(_number(x) is not None for x in it)
            if not ok or not float(it[0]).is_integer():
                raise InputError(
                    f"{p.name}: load entry {k} must be [i, p] with a vertex index and a finite "
                    f"load; got {_shown(it)}"
                )
            if not _is_index(it[0], inv.size):
                raise InputError(
                    f"{p.name}: load entry {k} refers to vertex {_shown(it[0])}, outside "
                    f"0..{inv.size - 1}"
                )
            i = int(_map_indices(np.array([int(it[0])]), inv, p.name, "a load")[0])
            loads[i] += float(it[1])
        out["loads"] = loads
    return out


def write_lines_obj(path, vertices, lines, *, header: str = "") -> None:
    """OBJ with vertices and 1-based line elements ``l a b`` (17 significant digits)."""

    out = [f"# {line}" for line in header.splitlines()] if header else []
    out += [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in np.asarray(vertices, np.float64)]
    out += [f"l {int(a) + 1} {int(b) + 1}" for a, b in np.asarray(lines, np.int64)]
    atomic_write(path, "\n".join(out) + "\n")
