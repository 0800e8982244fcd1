"""A project's sector layout (paper Sec. 2.2.2, Fig. 8): the singular vertex and the rays of a
P+PQ mesh made in sectors (:mod:`solver.pq.sectors`), as the plain record kept in
``options["sectors"]`` and saved in ``project.json``.

The record holds what the mesh's planar pieces are made from — the centre in plan, the ray
angles (radians), the kind (sectors of parallel planes or a pencil of meridian planes), the
grid's stride (sector ``k``'s pieces are numbered from ``k · stride``) and the pieces per
polyline.  A chain of singular vertices (kind ``"chain"``, :mod:`solver.pq.chain`) holds their
centres, each one's ray angles, which strips have their planes across, which centres are
pencils', and the edge length.  The singular vertex the designer placed is
``options["singularity"]``, ``[x, y]`` in plan, or a list of such points for a chain (absent:
the program chooses), kept apart from the mesh's layout: a remesh makes the sectors around it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from app.project.state import finite_number
from solver.core.errors import InputError
from solver.pq.chain import MAX_CENTRES, ChainLayout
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
SECTOR_LAYOUTS: tuple[str, ...] = (
    "auto",
    "sectors",
    *(str(n) for n in range(3, 13)),
    "pencil",
    "chain",  # sectors around two singular vertices
)


def sector_record(
    layout: SectorLayout | ChainLayout, stride: int, *, pieces: int = 1
) -> dict[str, Any]:
    """The project's record of ``layout`` (see the module notes)."""
    if isinstance(layout, ChainLayout):
        return {
            "kind": "chain",
            "centres": [[float(x) for x in c] for c in layout.centres],
            "angles": [[float(a) for a in rays] for rays in layout.angles],
            "across": [bool(x) for x in layout.across],
            "pencils": [bool(x) for x in layout.pencil],
            "edge_length": float(layout.edge_length),
            "stride": int(stride),
            "pieces": int(pieces),
        }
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
    if record.get("kind") == "chain":
        return _check_chain_record(record)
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


def _numbers(value, where: str) -> list:
    if not isinstance(value, list) or not all(
        isinstance(x, int | float) and not isinstance(x, bool) for x in value
    ):
        raise ValueError(f"{where} must be a list of numbers")
    return value


def _check_chain_record(record: Mapping) -> dict[str, Any]:
    """A chain layout's record (several singular vertices), checked."""
    for key in ("centres", "angles", "across", "pencils", "edge_length", "stride"):
        if key not in record:
            raise ValueError(f"options.sectors has no '{key}'")
    for key in ("centres", "angles"):
        if not isinstance(record[key], list):
            raise ValueError(f"options.sectors.{key} must be a list of lists of numbers")
        for k, x in enumerate(record[key]):
            _numbers(x, f"options.sectors.{key}[{k}]")
    for key in ("across", "pencils"):
        value = record[key]
        if not isinstance(value, list) or not all(isinstance(x, bool) for x in value):
            raise ValueError(f"options.sectors.{key} must be a list of true or false")
    finite_number(record["edge_length"], "options.sectors.edge_length")
    _whole(record["stride"], "stride", 1, MAX_STRIDE)
    _whole(record.get("pieces", 1), "pieces", 1, MAX_PIECES)
    try:
        _chain_of_record(record)
    except (InputError, ValueError) as exc:
        raise ValueError(f"options.sectors: {exc}") from None
    return dict(record)


def _chain_of_record(record: Mapping) -> ChainLayout:
    if any(len(c) != 2 for c in record["centres"]):
        raise ValueError("each singular vertex of a chain is one point [x, y]")
    return ChainLayout.of_rays(
        np.asarray(record["centres"], np.float64),
        [np.asarray(a, np.float64) for a in record["angles"]],
        record["across"],
        float(record["edge_length"]),
        pencil=record["pencils"],
    )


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
        if isinstance(point, list) and point and all(isinstance(p, list) for p in point):
            # several singular vertices, in the order of their chain
            if not 2 <= len(point) <= MAX_CENTRES:
                raise ValueError(
                    f"options.singularity holds one point [x, y] or 2 to {MAX_CENTRES} of them"
                )
            for i, p in enumerate(point):
                if len(p) != 2:
                    raise ValueError(f"options.singularity[{i}] must be one point [x, y]")
                for k, x in enumerate(p):
                    finite_number(x, f"options.singularity[{i}][{k}]")
            return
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
    if point is not None and isinstance(point[0], list):
        return SectorSpec(
            centres=tuple((float(p[0]), float(p[1])) for p in point), kind="chain", pieces=pieces
        )
    centre = None if point is None else (float(point[0]), float(point[1]))
    if layout == "chain":
        return SectorSpec(kind="chain", pieces=pieces)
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


def layout_of_record(record: Mapping) -> tuple[SectorLayout | ChainLayout, int, int]:
    """The layout, the stride and the pieces per polyline of a checked record."""
    if record.get("kind") == "chain":
        return _chain_of_record(record), int(record["stride"]), int(record.get("pieces", 1))
    layout = SectorLayout.of_rays(
        np.asarray(record["centre"], np.float64),
        np.asarray(record["angles"], np.float64),
        str(record["kind"]),
    )
    return layout, int(record["stride"]), int(record.get("pieces", 1))
