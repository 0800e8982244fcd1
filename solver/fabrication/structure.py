"""The supporting structure of a result: its beams, panels and nodes, and their figures.

:func:`build_structure` turns any result's mesh and polylines (``rationalize``,
``funicular``, ``wunderlich``, ``propagate``, ``optimize``, a window export) into a
:class:`Structure`; :meth:`Structure.summary` gives the counts, the longest beam, the
planarity of every beam, the panel sizes and the node types for ``report.json``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from solver.core.errors import InputError
from solver.fabrication.beams import (
    Beam,
    PolylineSpec,
    build_beams,
    polygon_vertex_normals,
)
from solver.fabrication.nodes import Node, build_nodes
from solver.fabrication.panels import Panel, build_panels, edge_key

__all__ = ["PLANARITY_LIMIT", "Structure", "build_structure", "planar_polylines"]

PLANARITY_LIMIT = 1e-3  # δ_P above which a fitted (unconstrained) polyline is no beam


@dataclass(frozen=True, eq=False)
class Structure:
    """Beams, panels and nodes of one result; ``skipped`` names the polylines that are not
    planar (no plane in the result, or a fitted plane with δ_P above the limit)."""

    beams: tuple[Beam, ...]
    panels: tuple[Panel, ...]
    nodes: tuple[Node, ...]
    skipped: tuple[str, ...]
    diagonal: float

    def summary(self) -> dict:
        """The figures of ``report.json`` (lengths and areas in the mesh's units)."""
        beams = self.beams
        panels = self.panels
        lengths = np.array([b.length for b in beams]) if beams else np.zeros(0)
        areas = np.array([p.area for p in panels]) if panels else np.zeros(0)
        edges = np.concatenate([p.edge_lengths for p in panels]) if panels else np.zeros(0)
        types: dict[int, dict] = {}
        for node in self.nodes:
            t = types.setdefault(
                node.type,
                {
                    "type": node.type,
                    "count": 0,
                    "valence": node.valence,
                    "beams": len(node.beams),
                    "angles_deg": node.angles_deg.tolist(),
                    "plane_angles_deg": node.plane_angles_deg.tolist(),
                    "torsion_deg": node.torsion_deg.tolist(),
                },
            )
            t["count"] += 1
        longest = int(np.argmax(lengths)) if beams else None
        planarity = np.array([b.planarity for b in beams]) if beams else np.zeros(0)
        by_size: dict[str, int] = {}
        for p in panels:
            key = str(len(p.vertices))
            by_size[key] = by_size.get(key, 0) + 1
        return {
            "counts": {
                "beams": len(beams),
                "beams_by_family": _count(b.family for b in beams),
                "panels": len(panels),
                "panels_by_corners": by_size,
                "nodes": len(self.nodes),
                "node_types": len(types),
                "skipped_polylines": len(self.skipped),
            },
            "skipped_polylines": list(self.skipped),
            "longest_beam": None
            if longest is None
            else {"name": beams[longest].name, "length": float(lengths[longest])},
            "beam_length_total": float(lengths.sum()),
            "beam_height": beams[0].height if beams else None,
            "beam_thickness": beams[0].thickness if beams else None,
            "beam_planarity_max": float(planarity.max()) if beams else None,
            "beams": [
                {"name": b.name, "length": float(lengths[i]), "planarity": b.planarity}
                for i, b in enumerate(beams)
            ],
            "panels": {
                "area_min": float(areas.min()) if panels else None,
                "area_max": float(areas.max()) if panels else None,
                "area_total": float(areas.sum()),
                "edge_min": float(edges.min()) if panels else None,
                "edge_max": float(edges.max()) if panels else None,
                "planarity_max": max((p.planarity for p in panels), default=None),
            },
            "node_types": sorted(types.values(), key=lambda t: -t["count"]),
        }


def _count(names) -> dict[str, int]:
    out: dict[str, int] = {}
    for n in names:
        out[n] = out.get(n, 0) + 1
    return out


def planar_polylines(
    polylines: Sequence[PolylineSpec], *, limit: float = PLANARITY_LIMIT
) -> tuple[list[PolylineSpec], list[str]]:
    """The polylines that are beams, and the names of those that are not.

    A polyline is a beam when the result constrained it to a plane, or when its fitted plane
    holds it within ``limit`` (δ_P); polylines without a plane (the V lines of a P+PQ mesh)
    are not planar and are no beams.
    """
    beams: list[PolylineSpec] = []
    skipped: list[str] = []
    for pl in polylines:
        planar = pl.normal is not None and (pl.delta_P is None or pl.delta_P <= limit)
        if planar:
            beams.append(pl)
        else:
            skipped.append(pl.name)
    return beams, skipped


def build_structure(
    vertices: np.ndarray,
    faces: Sequence[np.ndarray],
    polylines: Sequence[PolylineSpec],
    *,
    height: float,
    thickness: float = 0.0,
    node_tolerance_deg: float = 0.5,
    planarity_limit: float = PLANARITY_LIMIT,
) -> Structure:
    """Beams of the planar polylines, a panel per face, and the nodes where beams meet."""
    v = np.asarray(vertices, np.float64)
    if v.ndim != 2 or v.shape[1] != 3 or not np.isfinite(v).all():
        raise InputError("the mesh's vertices must be finite (n, 3) coordinates")
    for i, f in enumerate(faces):
        f = np.asarray(f)
        if len(f) < 3 or f.min() < 0 or f.max() >= len(v):
            raise InputError(f"face {i} has fewer than 3 vertices or an index outside the mesh")
    specs, skipped = planar_polylines(polylines, limit=planarity_limit)
    beams = build_beams(v, faces, specs, height=height, thickness=thickness)
    edge_beams: dict[tuple[int, int], list[str]] = {}
    for b in beams:
        idx = b.vertices
        nxt = np.roll(idx, -1) if b.closed else idx[1:]
        for a, c in zip(idx, nxt, strict=False):
            edge_beams.setdefault(edge_key(a, c), []).append(b.name)
    panels = build_panels(v, faces, edge_beams=edge_beams)
    valence = _valence(len(v), faces)
    normals = polygon_vertex_normals(v, faces)
    nodes = build_nodes(v, beams, normals, valence, tolerance_deg=node_tolerance_deg)
    diagonal = float(np.linalg.norm(np.ptp(v, axis=0))) if len(v) else 0.0
    return Structure(
        beams=tuple(beams),
        panels=tuple(panels),
        nodes=tuple(nodes),
        skipped=tuple(skipped),
        diagonal=diagonal,
    )


def _valence(n_vertices: int, faces: Sequence[np.ndarray]) -> np.ndarray:
    """Number of distinct mesh edges at each vertex."""
    if not faces:
        return np.zeros(n_vertices, np.int64)
    conn = np.concatenate([np.asarray(f, np.int64) for f in faces])
    sizes = np.fromiter((len(f) for f in faces), np.int64, len(faces))
    starts = np.repeat(np.cumsum(sizes) - sizes, sizes)
    nxt = np.arange(conn.size) + 1
    last = np.cumsum(sizes) - 1
    nxt[last] = starts[last]  # each face's last corner closes to its first
    e = np.unique(np.sort(np.column_stack([conn, conn[nxt]]), axis=1), axis=0)
    return np.bincount(e.ravel(), minlength=n_vertices)
