"""A project's sector layout (paper Sec. 2.2.2, Fig. 8): the singular vertex and the rays of a
P+PQ mesh made in sectors (:mod:`solver.pq.sectors`), as the plain record kept in
``options["sectors"]`` and saved in ``project.json``.

The record holds what the mesh's planar pieces are made from — the centre in plan, the ray
angles (radians), the kind (sectors of parallel planes or a pencil of meridian planes), the
grid's stride (sector ``k``'s pieces are numbered from ``k · stride``) and the pieces per
polyline.  The singular vertex the designer placed is ``options["singularity"]``, ``[x, y]``
in plan (absent: the program chooses it), kept apart from the mesh's layout: a remesh makes
the sectors around it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from app.project.state import finite_number
from solver.core.errors import InputError
from solver.pq.sectors import SectorLayout, SectorSpec

__all__ = [
    "SECTOR_LAYOUTS",
    "check_sector_options",
    "check_sector_record",
    "layout_of_record",
    "sector_record",
    "sector_spec",
]

MAX_STRIDE = 1_000_000
MAX_PIECES = 50
# what the designer asks of automatic planes (``options["sector_layout"]``): sectors only where
# no single family fits, sectors always (the valence chosen, or 3 to 12), or a pencil
SECTOR_LAYOUTS: tuple[str, ...] = ("auto", "sectors", *(str(n) for n in range(3, 13)), "pencil")


def sector_record(layout: SectorLayout, stride: int, *, pieces: int = 1) -> dict[str, Any]:
    """The project's record of ``layout`` (see the module notes)."""
    return {
        "kind": layout.kind,
        "centre": [float(x) for x in layout.centre],
        "angles": [float(a) for a in layout.angles],
        "stride": int(stride),
        "pieces": int(pieces),
    }


def _whole(value, what: str, low: int, high: int, *, where: str = "options.sectors") -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValueError(f"{where}.{what} must be a whole number from {low} to {high:,}")
    return value


def check_sector_record(record) -> dict[str, Any]:
    """``record`` when it is a sector layout's record, else ValueError naming what is wrong."""
    if not isinstance(record, Mapping):
        raise ValueError(f"options.sectors must be an object, got {type(record).__name__}")
    for key in ("kind", "centre", "angles", "stride"):
        if key not in record:
            raise ValueError(f"options.sectors has no '{key}'")
    numbers = []
    for key in ("centre", "angles"):
        value = record[key]
        if not isinstance(value, list) or not all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in value
        ):
            raise ValueError(f"options.sectors.{key} must be a list of numbers")
        numbers.append(value)
    _whole(record["stride"], "stride", 1, MAX_STRIDE)
    _whole(record.get("pieces", 1), "pieces", 1, MAX_PIECES)
    try:
        SectorLayout.of_rays(numbers[0], numbers[1], str(record["kind"]))
    except InputError as exc:
        raise ValueError(f"options.sectors: {exc}") from None
    return dict(record)


def check_sector_options(options: Mapping) -> None:
    """ValueError when ``options["sector_layout"]``, ``options["pieces"]`` or
    ``options["singularity"]`` is not one the window offers."""
    layout = options.get("sector_layout", "auto")
    if layout not in SECTOR_LAYOUTS:
        raise ValueError(
            f"options.sector_layout must be one of {', '.join(SECTOR_LAYOUTS)}, got {layout!r}"
        )
    _whole(options.get("pieces", 1), "pieces", 1, MAX_PIECES, where="options")
    point = options.get("singularity")
    if point is not None:
        if not (isinstance(point, list) and len(point) == 2):
            raise ValueError("options.singularity must be one finite point [x, y] in plan")
        for k, x in enumerate(point):
            finite_number(x, f"options.singularity[{k}]")


def sector_spec(options: Mapping, *, auto: bool) -> SectorSpec | None:
    """The sector layout a run with automatic planes asks for, from the project's options:
    the designer's singular vertex (``options["singularity"]``), the layout asked for and
    the pieces per polyline; None when nothing is asked beyond the defaults."""
    if not auto or options.get("faces", "planar") != "planar":
        return None
    layout = str(options.get("sector_layout", "auto"))
    pieces = int(options.get("pieces", 1))
    point = options.get("singularity")
    centre = None if point is None else (float(point[0]), float(point[1]))
    if centre is None and layout == "auto" and pieces == 1:
        return None
    return SectorSpec(
        centre=centre,
        sectors=int(layout) if layout.isdigit() else None,
        kind="pencil" if layout == "pencil" else "sectors" if layout.isdigit() else "auto",
        pieces=pieces,
        # only where no single family fits, unless the designer placed the vertex or asked
        only_if_needed=centre is None and layout == "auto",
    )


def layout_of_record(record: Mapping) -> tuple[SectorLayout, int, int]:
    """The layout, the stride and the pieces per polyline of a checked record."""
    layout = SectorLayout.of_rays(
        np.asarray(record["centre"], np.float64),
        np.asarray(record["angles"], np.float64),
        str(record["kind"]),
    )
    return layout, int(record["stride"]), int(record.get("pieces", 1))
