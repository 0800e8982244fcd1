"""PLANES.json: the planes a command is given (paper Sections 2.2.1 and 6.1).

A list (or ``{"planes": [...]}``) of ``{"d": metres, "theta": degrees}`` vertical planes,
points of the quality map interpolated into a family, or ``{"normal": [x, y, z], "offset": o}``
general planes; or ``{"sun": [[dx, dy, dz], ...], "points": [[x, y, z], ...]}``, planes that
contain the sun directions so that light passes between the beams (Fig. 22).
"""

from __future__ import annotations

import pathlib

import numpy as np

from app.io.results import read_json
from solver.core.errors import InputError

__all__ = ["load_planes_file"]


def load_planes_file(path) -> dict:
    """PLANES.json: a list (or {"planes": [...]}) of {"d", "theta" (degrees)} vertical planes or
    {"normal": [x, y, z], "offset": o} general planes, or {"sun": [...], "points": [...]} planes
    parallel to sun directions (Fig. 22); returns PlaneSpec keyword arguments."""
    p = pathlib.Path(path)
    doc = read_json(p)
    if isinstance(doc, dict) and "sun" in doc:
        return _sun_planes(p.name, doc)
    items = doc.get("planes") if isinstance(doc, dict) else doc
    if not isinstance(items, list) or not items:
        raise InputError(f'{p.name}: expected a non-empty list of planes (or {{"planes": [...]}})')
    picks, normals, offsets = [], [], []
    for k, it in enumerate(items):
        if not isinstance(it, dict):
            raise InputError(f"{p.name}: plane {k} is not an object")
        if not ({"d", "theta"} <= set(it) or {"normal", "offset"} <= set(it)):
            raise InputError(
                f"{p.name}: plane {k} needs either 'd' and 'theta' or 'normal' and 'offset'"
            )
        try:
            if "d" in it and "theta" in it:
                d, th = float(it["d"]), float(it["theta"])
                if not (np.isfinite(d) and np.isfinite(th)):
                    raise ValueError
                picks.append((d, np.radians(th)))
            else:
                n = np.asarray(it["normal"], float).reshape(3)
                o = float(it["offset"])
                if not (np.isfinite(n).all() and np.isfinite(o)) or np.linalg.norm(n) == 0:
                    raise ValueError
                normals.append(n)
                offsets.append(o)
        except (TypeError, ValueError):
            raise InputError(
                f"{p.name}: plane {k} has a missing, non-numeric or zero value: {it}"
            ) from None
    if picks and normals:
        raise InputError(
            f"{p.name}: mixes (d, theta) picks and (normal, offset) planes; use one kind"
        )
    if picks:
        return {
            "picks": tuple(picks),
            "n_planes": doc.get("n_planes") if isinstance(doc, dict) else None,
        }
    return {"normals": np.array(normals), "offsets": np.array(offsets)}


def _sun_planes(label: str, doc: dict) -> dict:
    """{"sun": [[dx, dy, dz], ...], "points": [[x, y, z], ...] (or one point), "axis": [ax, ay, 0]}:
    planes that contain the light directions, so light passes between the beams (Fig. 22)."""
    from solver.core.planes import family_parallel_to_directions

    try:
        dirs = np.asarray(doc["sun"], float).reshape(-1, 3)
        pts = np.asarray(doc.get("points"), float)
        axis = None if doc.get("axis") is None else np.asarray(doc["axis"], float).reshape(3)
    except (TypeError, ValueError):
        raise InputError(
            f"{label}: 'sun' must be a list of [x, y, z] directions and 'points' a list of points"
        ) from None
    if doc.get("points") is None or pts.size not in (3, dirs.size):
        raise InputError(
            f"{label}: give 'points': one point on each sun plane (or one point for all)"
        )
    if not (np.isfinite(dirs).all() and np.isfinite(pts).all()):
        raise InputError(f"{label}: sun directions and points must be finite numbers")
    fam = family_parallel_to_directions(dirs, pts, axis=axis)
    return {"normals": fam.normals.copy(), "offsets": fam.offsets.copy()}
