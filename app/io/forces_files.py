"""Files of the funicular commands (paper Section 3): supports, FORCES.json and line OBJs.

``FORCES.json`` is ``{"edges": [[i, j, w], ...], "supports": [i, ...], "loads": [[i, p], ...]}``
with 0-based indices into the surface file (w > 0 compression, p > 0 downward); a supports file
is a JSON list, ``{"supports": [...]}`` or whitespace-separated vertex indices.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from app.io.atomic import atomic_write
from app.io.results import read_json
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


def _int_list(items, label: str, what: str) -> np.ndarray:
    if not isinstance(items, list):
        raise InputError(f"{label}: {what} must be a list of vertex indices")
    out = []
    for k, it in enumerate(items):
        if isinstance(it, bool) or not isinstance(it, (int, float)) or not float(it).is_integer():
            raise InputError(f"{label}: {what} entry {k} is not a vertex index: {it!r}")
        out.append(int(it))
    return np.asarray(out, np.int64)


def read_supports_file(path, surface) -> np.ndarray:
    """Support vertex indices from a file: a JSON list, ``{"supports": [...]}`` (a FORCES.json
    works) or whitespace-separated integers; 0-based indices into the surface file."""
    p = pathlib.Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{p.name}: no such supports file ({p})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p.name}: cannot read the supports file: {exc}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError:
        tokens = text.split()
        try:
            doc = [int(t) for t in tokens]
        except ValueError:
            bad = next(t for t in tokens if not t.lstrip("-").isdigit())
            raise InputError(
                f"{p.name}: a supports file holds vertex indices (JSON or whitespace-separated); "
                f"found {bad!r}"
            ) from None
    if isinstance(doc, dict):
        if "supports" not in doc:
            raise InputError(
                f'{p.name}: expected a list of vertex indices or {{"supports": [...]}}'
            )
        doc = doc["supports"]
    idx = _int_list(doc, p.name, "supports")
    if idx.size == 0:
        raise InputError(f"{p.name}: the supports file lists no vertex")
    return np.unique(_map_indices(idx, _index_map(surface), p.name, "supports"))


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
    ij, w = [], []
    for k, it in enumerate(items):
        ok = (
            isinstance(it, list)
            and len(it) == 3
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in it)
        )
        if (
            not ok
            or not float(it[0]).is_integer()
            or not float(it[1]).is_integer()
            or not np.isfinite(it[2])
        ):
            raise InputError(
                f"{p.name}: edge entry {k} must be [i, j, w] with vertex indices i, j and a finite w; got {it!r}"
            )
        ij.append((int(it[0]), int(it[1])))
        w.append(float(it[2]))
    inv = _index_map(surface)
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
            _map_indices(_int_list(doc["supports"], p.name, "supports"), inv, p.name, "supports")
        )
    if "loads" in doc:
        lo = doc["loads"]
        if not isinstance(lo, list):
            raise InputError(f"{p.name}: 'loads' must be a list of [i, p]")
        loads = np.zeros(n)
        for k, it in enumerate(lo):
            ok = (
                isinstance(it, list)
                and len(it) == 2
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in it)
            )
            if not ok or not float(it[0]).is_integer() or not np.isfinite(it[1]):
                raise InputError(
                    f"{p.name}: load entry {k} must be [i, p] with a vertex index and a finite load; got {it!r}"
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
