"""Project file migrations: pure ``dict -> dict`` steps from one schema to the next.

A step takes and returns ``{"project": document, "arrays": {name: array}}``;
``MIGRATIONS[v]`` turns schema ``v`` into ``v + 1`` and :func:`migrate` chains them up to
:data:`SCHEMA_VERSION`.  A file from a newer schema is refused with a message.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from app.project.state import WEIGHT_TERMS

__all__ = [
    "FIXED_ARRAYS",
    "FORMAT",
    "MIGRATIONS",
    "SCHEMA_VERSION",
    "migrate",
    "register_migration",
    "schema_of",
]

FORMAT = "planarlines-project"
SCHEMA_VERSION = 2


Migration = Callable[[dict[str, Any]], dict[str, Any]]
MIGRATIONS: dict[int, Migration] = {}


def register_migration(from_version: int) -> Callable[[Migration], Migration]:
    """Register ``step`` as the migration from schema ``from_version`` to ``from_version + 1``."""

    def decorate(step: Migration) -> Migration:
        if from_version in MIGRATIONS:
            raise RuntimeError(f"a migration from schema {from_version} is registered already")
        MIGRATIONS[from_version] = step
        return step

    return decorate


def schema_of(document: Mapping[str, Any]) -> int:
    """The schema version a document declares (schema 0 called the key ``"version"``)."""
    version = document.get("schema_version", document.get("version"))
    if isinstance(version, bool) or not isinstance(version, int):
        raise ValueError(f"the schema version is missing or not a whole number ({version!r})")
    return version


def migrate(raw: dict[str, Any]) -> dict[str, Any]:
    """Bring ``{"project": document, "arrays": arrays}`` up to :data:`SCHEMA_VERSION`.

    Each step is pure: it returns new dicts and leaves its input (and the arrays) unchanged.
    """
    version = schema_of(raw["project"])
    if version > SCHEMA_VERSION:
        raise ValueError(
            f"made by a newer planarlines (schema {version}); this one reads up to {SCHEMA_VERSION}"
        )
    if version < 0:
        raise ValueError(f"unknown schema version {version}")
    while version < SCHEMA_VERSION:
        raw = MIGRATIONS[version](raw)
        new_version = schema_of(raw["project"])
        if new_version != version + 1:  # a broken migration is a programming error
            raise RuntimeError(f"the migration from schema {version} produced schema {new_version}")
        version = new_version
    return raw


# Schema 0, the layout before this one (P+PQ only):
#   {"format": "planarlines-project", "version": 0, "name": ...,
#    "planes": [{"d": metres, "theta_deg": degrees}, ...],
#    "lambdas": [lambda_1, ..., lambda_7]          (the columns of Table 2, by position),
#    "iterations": int, "damping": float, "vertical_planes": bool,
#    "edge_length": float | null, "n_planes": int,
#    "camera": [position, focal_point, view_up] | null}
#   arrays.npz: surface_vertices, surface_faces, and optionally quad_vertices, quad_faces, fixed.
_V0_ARRAYS = {
    "surface_vertices": "surface.vertices",
    "surface_faces": "surface.faces",
    "quad_vertices": "mesh.vertices",
    "quad_faces": "mesh.faces",
    "fixed": "fixed",
}

# The arrays a schema keeps under fixed names instead of naming them in the document (a
# reader reads only the arrays a document names, and these).
FIXED_ARRAYS: dict[int, tuple[str, ...]] = {0: tuple(_V0_ARRAYS)}


@register_migration(0)
def _migrate_v0_to_v1(raw: dict[str, Any]) -> dict[str, Any]:
    old = raw["project"]
    arrays = {_V0_ARRAYS.get(name, name): array for name, array in raw["arrays"].items()}
    lambdas = list(old.get("lambdas", []))
    if len(lambdas) > len(WEIGHT_TERMS):
        raise ValueError(
            f"'lambdas' has {len(lambdas)} entries, schema 0 had at most {len(WEIGHT_TERMS)}"
        )
    camera = old.get("camera")
    if camera is not None and not (isinstance(camera, list) and len(camera) == 3):
        got = f"{len(camera)} entries" if isinstance(camera, list) else type(camera).__name__
        raise ValueError(f"'camera' must be [position, focal_point, view_up], got {got}")
    has_mesh = "mesh.vertices" in arrays
    document = {
        "format": FORMAT,
        "schema_version": 1,
        "generator": old.get("generator", "planarlines (schema 0)"),
        "name": old.get("name", "Untitled"),
        "surface": {"vertices": "surface.vertices", "faces": "surface.faces"}
        if "surface.vertices" in arrays
        else None,
        "picks": [
            [plane["d"], math.radians(plane["theta_deg"])] for plane in old.get("planes", [])
        ],
        "plane_family": None,
        "general_planes": None,
        "weights": dict(zip(WEIGHT_TERMS, lambdas, strict=False)),
        "options": {
            "iterations": old.get("iterations", 10),
            "damping": old.get("damping", 1e-6),
            "plane_mode": "vertical" if old.get("vertical_planes", True) else "free",
            "edge_length": old.get("edge_length"),
            "n_planes": old.get("n_planes", 12),
            "mode": "pq",
        },
        "mesh": {"vertices": "mesh.vertices", "faces": "mesh.faces", "grid_ij": None}
        if has_mesh
        else None,
        "fixed": "fixed" if "fixed" in arrays else None,
        "handles": None,
        "supports": None,
        "loads": None,
        "forces": None,
        "camera": None
        if camera is None
        else {"position": camera[0], "focal_point": camera[1], "view_up": camera[2]},
        "history": [],
    }
    return {"project": document, "arrays": arrays}


# Schema 1 held quad meshes only; schema 2 lets the quad mesh (``"mesh"``) carry a ``"trim"``
# section: the polygons, polylines and boundary vertices of a mesh cut to its design's boundary
# (see app/project/files.py).  A schema-1 file has none, so the step only renumbers it; a
# reader of schema 1 refuses a schema-2 file rather than dropping its polygons.
@register_migration(1)
def _migrate_v1_to_v2(raw: dict[str, Any]) -> dict[str, Any]:
    return {"project": {**raw["project"], "schema_version": 2}, "arrays": raw["arrays"]}
