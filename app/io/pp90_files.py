"""Input files of the PP+90° commands (paper Section 4): CURVE.json, plane families,
BOUNDARY.json and EDITS.json (their layout is in :mod:`app.cli.pp90`)."""

from __future__ import annotations

import pathlib
from typing import Any

import numpy as np

from app.io.planes_file import MAX_MAGNITUDE
from app.io.results import read_json
from solver.core.errors import InputError

__all__ = ["EDIT_KEYS", "load_boundary", "load_curve", "load_edits", "load_planes"]

EDIT_KEYS = (
    "fixed",
    "fix_boundary",
    "ground",
    "handles",
    "horizontal",
    "soft_orthogonality",
    "piecewise",
    "weights",
    "iterations",
    "tolerance",
)
FIX_BOUNDARY = ("given", "bottom", "all", "none")


def _points(value, label: str, *, dims=(3,)) -> np.ndarray:
    try:
        p = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{label}: the points must be a list of [x, y, z] numbers") from None
    if p.ndim != 2 or p.shape[1] not in dims or p.shape[0] == 0:
        raise InputError(
            f"{label}: the points must be a non-empty list of [x, y, z], got shape {p.shape}"
        )
    if not np.isfinite(p).all():
        k = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise InputError(f"{label}: point {k} is not finite")
    if np.abs(p).max() > MAX_MAGNITUDE:
        k = int(np.flatnonzero(np.abs(p).max(axis=1) > MAX_MAGNITUDE)[0])
        raise InputError(f"{label}: point {k} has a coordinate beyond {MAX_MAGNITUDE:g}")
    return p


def _largest_number(doc) -> float:
    """The largest magnitude of a number anywhere in a JSON document (0 without numbers);
    without recursion, so that a document nested as deep as the parser allows is walked."""
    largest, todo = 0.0, [doc]
    while todo:
        item = todo.pop()
        if isinstance(item, dict):
            todo.extend(item.values())
        elif isinstance(item, list):
            todo.extend(item)
        elif isinstance(item, (int, float)) and not isinstance(item, bool):
            largest = max(largest, abs(float(item)))
    return largest


def load_curve(path) -> tuple[np.ndarray, bool]:
    name = pathlib.Path(path).name
    doc = read_json(path, "--curve")
    if isinstance(doc, list):
        doc = {"points": doc}
    if not isinstance(doc, dict) or "points" not in doc:
        raise InputError(f'--curve {name}: expected {{"points": [[x, y, 0], ...]}}')
    closed = doc.get("closed", False)
    if not isinstance(closed, bool):
        raise InputError(f"--curve {name}: 'closed' must be true or false")
    return _points(doc["points"], f"--curve {name}", dims=(2, 3)), closed


def load_planes(path, option: str):
    from solver.core.planes import PlaneFamily

    name = pathlib.Path(path).name
    doc = read_json(path, option)
    if _largest_number(doc) > MAX_MAGNITUDE:
        raise InputError(
            f"{option} {name}: a number beyond {MAX_MAGNITUDE:g} (a normal, an offset, a point "
            "or an angle)"
        )
    try:
        return PlaneFamily.from_json(doc)
    except InputError as exc:
        raise InputError(f"{option} {name}: {exc}") from None


def load_boundary(path) -> tuple[np.ndarray, np.ndarray | None]:
    name = pathlib.Path(path).name
    doc = read_json(path, "--boundary")
    if isinstance(doc, list):
        doc = {"points": doc}
    if not isinstance(doc, dict) or "points" not in doc:
        raise InputError(f'--boundary {name}: expected {{"points": [[x, y, z], ...]}}')
    first = doc.get("first_v")
    if first is not None:
        try:
            first = np.asarray(first, np.float64)
        except (TypeError, ValueError):
            raise InputError(
                f"--boundary {name}: 'first_v' must be [x, y, z] or a list of them"
            ) from None
        if first.size and not (np.isfinite(first).all() and np.abs(first).max() <= MAX_MAGNITUDE):
            raise InputError(
                f"--boundary {name}: 'first_v' must hold finite numbers up to {MAX_MAGNITUDE:g}"
            )
    return _points(doc["points"], f"--boundary {name}"), first


def load_edits(path, *, default_horizontal: str | None) -> dict[str, Any]:
    """Read and check EDITS.json (see the module docstring); returns the normalised dict with
    every key present."""
    name = pathlib.Path(path).name
    label = f"--edit {name}"
    doc = read_json(path, "--edit")
    if not isinstance(doc, dict):
        raise InputError(f"{label}: expected a JSON object with keys such as 'fixed' and 'handles'")
    unknown = sorted(set(doc) - set(EDIT_KEYS))
    if unknown:
        raise InputError(f"{label}: unknown key {unknown[0]!r}; known keys: {', '.join(EDIT_KEYS)}")
    out: dict[str, Any] = {
        "fixed": doc.get("fixed", []),
        "fix_boundary": doc.get("fix_boundary", "given"),
        "ground": doc.get("ground", False),
        "handles": doc.get("handles", []),
        "horizontal": doc.get("horizontal", default_horizontal),
        "soft_orthogonality": doc.get("soft_orthogonality", False),
        "piecewise": doc.get("piecewise"),
        "weights": doc.get("weights", {}),
        "iterations": doc.get("iterations", 100),
        "tolerance": doc.get("tolerance", 1e-6),
    }
    if out["fix_boundary"] is None:
        out["fix_boundary"] = "none"
    if out["fix_boundary"] not in FIX_BOUNDARY:
        raise InputError(
            f"{label}: 'fix_boundary' must be one of {', '.join(FIX_BOUNDARY)}, "
            f"got {out['fix_boundary']!r}"
        )
    if not isinstance(out["fixed"], list) or not all(
        isinstance(k, int) and not isinstance(k, bool) for k in out["fixed"]
    ):
        raise InputError(f"{label}: 'fixed' must be a list of vertex indices (integers)")
    for key in ("ground", "soft_orthogonality"):
        if not isinstance(out[key], bool):
            raise InputError(f"{label}: '{key}' must be true or false")
    if out["horizontal"] not in (None, "U", "V"):
        raise InputError(
            f'{label}: \'horizontal\' must be "U", "V" or null, got {out["horizontal"]!r}'
        )
    if not isinstance(out["weights"], dict):
        raise InputError(f"{label}: 'weights' must be an object such as {{\"fair\": 0.05}}")
    it = out["iterations"]
    if not isinstance(it, int) or isinstance(it, bool) or it < 1:
        raise InputError(f"{label}: 'iterations' must be a whole number >= 1, got {it!r}")
    tol = out["tolerance"]
    if (
        not isinstance(tol, (int, float))
        or isinstance(tol, bool)
        or not (np.isfinite(tol) and tol > 0)
    ):
        raise InputError(f"{label}: 'tolerance' must be a positive number, got {tol!r}")
    pw = out["piecewise"]
    if pw is not None and not (isinstance(pw, dict) and set(pw) == {"family", "pieces"}):
        raise InputError(f'{label}: \'piecewise\' must be {{"family": "U" or "V", "pieces": K}}')
    if not isinstance(out["handles"], list):
        raise InputError(
            f'{label}: \'handles\' must be a list of {{"vertex" or "grid", "target" or "offset"}}'
        )
    for k, h in enumerate(out["handles"]):
        if (
            not isinstance(h, dict)
            or len({"vertex", "grid"} & set(h)) != 1
            or len({"target", "offset"} & set(h)) != 1
        ):
            raise InputError(
                f"{label}: handle {k} needs one of 'vertex'/'grid' and one of 'target'/'offset'"
            )
        extra = set(h) - {"vertex", "grid", "target", "offset"}
        if extra:
            raise InputError(f"{label}: handle {k} has an unknown key {sorted(extra)[0]!r}")
    out["_label"] = label
    return out
