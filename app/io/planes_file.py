"""PLANES.json: the planes a command is given (paper Sections 2.2.1 and 6.1).

A list (or ``{"planes": [...]}``) of ``{"d": metres, "theta": degrees}`` vertical planes,
points of the quality map interpolated into a family, or ``{"normal": [x, y, z], "offset": o}``
general planes; or ``{"sun": [[dx, dy, dz], ...], "points": [[x, y, z], ...]}``, planes that
contain the sun directions so that light passes between the beams (Fig. 22).
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

from app.io.results import read_json
from solver.core.errors import InputError

__all__ = ["load_planes_file"]

# the largest coordinate, offset, angle or direction component read (a plane 10^9 m away, or a
# direction given as 1e308, is a slip, not a design)
MAX_MAGNITUDE = 1e9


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
        if "d" in it and "theta" in it:
            if not (_coordinate(it["d"]) and _coordinate(it["theta"])):
                raise InputError(
                    f"{p.name}: plane {k} has a missing, non-numeric, zero or too large "
                    f"(beyond {MAX_MAGNITUDE:g}) value: {_shown(it)}"
                )
            picks.append((float(it["d"]), math.radians(float(it["theta"]))))
        else:
            n, scale = _direction(it["normal"])
            if n is None or not _coordinate(it["offset"]):
                raise InputError(
                    f"{p.name}: plane {k} has a missing, non-numeric, zero or too large "
                    f"(beyond {MAX_MAGNITUDE:g}) value: {_shown(it)}"
                )
            normals.append(n)
            offsets.append(float(it["offset"]) / scale)  # n · x = o, both divided by the scale
    if picks and normals:
        raise InputError(
            f"{p.name}: mixes (d, theta) picks and (normal, offset) planes; use one kind"
        )
    if picks:
        n_planes = doc.get("n_planes") if isinstance(doc, dict) else None
        if n_planes is not None and not (
            _finite_number(n_planes) and float(n_planes).is_integer() and n_planes >= 2
        ):
            raise InputError(
                f"{p.name}: 'n_planes' must be a whole number of at least 2, got {_shown(n_planes)}"
            )
        return {"picks": tuple(picks), "n_planes": None if n_planes is None else int(n_planes)}
    return {"normals": np.array(normals), "offsets": np.array(offsets)}


def _finite_number(value) -> bool:
    """A JSON number (not a boolean) that is finite as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:  # an integer beyond the floats
        return False


def _coordinate(value) -> bool:
    """A finite JSON number of at most :data:`MAX_MAGNITUDE` in size."""
    return _finite_number(value) and abs(float(value)) <= MAX_MAGNITUDE


def _shown(value, width: int = 60) -> str:
    """``repr(value)`` cut to ``width`` characters, for a one-line message."""
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def _direction(value) -> tuple[np.ndarray | None, float]:
    """``[x, y, z]`` of numbers up to :data:`MAX_MAGNITUDE`, not all zero, divided by its
    largest component (so that its norm neither overflows nor underflows), and that divisor;
    ``(None, 1.0)`` for anything else."""
    if not (isinstance(value, list) and len(value) == 3 and all(map(_coordinate, value))):
        return None, 1.0
    v = np.array([float(x) for x in value])
    scale = float(np.abs(v).max())
    if scale == 0.0:
        return None, 1.0
    return v / scale, scale


def _sun_planes(label: str, doc: dict) -> dict:
    """{"sun": [[dx, dy, dz], ...], "points": [[x, y, z], ...] (or one point), "axis": [ax, ay, 0]}:
    planes that contain the light directions, so light passes between the beams (Fig. 22)."""
    from solver.core.planes import family_parallel_to_directions

    sun = doc["sun"]
    if not isinstance(sun, list) or not sun:
        raise InputError(f"{label}: 'sun' must be a non-empty list of [x, y, z] directions")
    dirs = []
    for k, item in enumerate(sun):
        direction, _ = _direction(item)
        if direction is None:
            raise InputError(
                f"{label}: sun direction {k} must be three numbers, not all zero, none beyond "
                f"{MAX_MAGNITUDE:g}; got {_shown(item)}"
            )
        dirs.append(direction)
    axis = None
    if doc.get("axis") is not None:
        axis, _ = _direction(doc["axis"])
        if axis is None:
            raise InputError(
                f"{label}: 'axis' must be three numbers, not all zero, none beyond {MAX_MAGNITUDE:g}"
            )
    points = doc.get("points")
    if isinstance(points, list) and len(points) == 3 and all(map(_coordinate, points)):
        points = [points]  # one point for all the planes
    if not (
        isinstance(points, list)
        and len(points) in (1, len(dirs))
        and all(isinstance(q, list) and len(q) == 3 and all(map(_coordinate, q)) for q in points)
    ):
        raise InputError(
            f"{label}: give 'points': one point [x, y, z] on each sun plane (or one point for "
            f"all), of numbers none beyond {MAX_MAGNITUDE:g}"
        )
    pts = np.array([[float(x) for x in q] for q in points])
    try:
        fam = family_parallel_to_directions(np.array(dirs), pts, axis=axis)
    except InputError as exc:
        raise InputError(f"{label}: {exc}") from None
    return {"normals": fam.normals.copy(), "offsets": fam.offsets.copy()}
