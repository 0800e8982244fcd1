"""The report of a singular layout's grid (:mod:`solver.pq.sectors`, :mod:`solver.pq.chain`):
its singular vertices, each layout centre's own, and its planar pieces per region."""

from __future__ import annotations

import numpy as np

__all__ = ["grid_singularities", "layout_report", "singularity_records"]


def grid_singularities(result, wanted) -> tuple[np.ndarray, list[int]]:
    """The singular vertices of a layout's optimised grid — interior vertices of quads only
    whose valence is not 4 (a merged sliver along the boundary leaves a vertex of valence 3 in
    a polygon, which is no singularity of the grid) — and, for each ``(centre, valence)`` the
    layout was made with, its own vertex: of that valence the nearest to the centre in plan
    (a trimming renumbers the grid and the optimiser moves it); none for a centre the cut took
    away with its faces (in a courtyard)."""
    mesh = result.mesh
    v = result.vertices
    valence = mesh.valence
    skip = mesh.boundary_vertex_mask.copy()
    if mesh.polygons:
        skip[np.concatenate([np.asarray(p, np.int64) for p in mesh.polygons])] = True
    singular = np.flatnonzero((valence != 4) & ~skip)
    centres = []
    for c, n in wanted:
        pick = np.flatnonzero((valence == n) & ~mesh.boundary_vertex_mask)
        if n != 4:
            pick = np.intersect1d(pick, singular)
        if not pick.size and n != 4:
            # no vertex of the centre's valence: the cut took it away (a centre in a
            # courtyard), and the nearest rim vertex is no singularity
            continue
        pick = pick if pick.size else np.arange(mesh.n_vertices)
        centres.append(int(pick[np.argmin(np.linalg.norm(v[pick, :2] - c, axis=1))]))
    return np.union1d(singular, centres), centres


def singularity_records(result, singular, centres) -> list[dict]:
    """The report's ``singularities``: position and valence of each, the layout's own ones
    marked ``centre``."""
    v, valence = result.vertices, result.mesh.valence
    return [
        {
            "vertex": int(i),
            "position": v[i].tolist(),
            "valence": int(valence[i]),
            "centre": bool(i in centres),
        }
        for i in singular
    ]


def layout_report(
    out: dict, result, wanted, *, reason: str = "", entries=None, region_of=None
) -> dict:
    """``out`` (a layout's ``as_dict``) completed for the report: the grid's singular vertices
    (``wanted``: (centre, expected valence) pairs, see :func:`grid_singularities`), the planar
    pieces in all and, with ``entries`` (the layout's regions), per region (``region_of``: the
    region of a piece's plane index)."""
    singular, centres = grid_singularities(result, wanted)
    if entries is not None:
        pieces = np.zeros(len(entries), np.int64)
        for pc in result.planes:
            pieces[region_of(pc.index)] += 1
        for entry, count in zip(entries, pieces, strict=True):
            entry["planar_pieces"] = int(count)
    out.update(
        {
            "reason": reason or "asked for",
            "singularities": singularity_records(result, singular, centres),
            "planar_pieces": len(result.planes),
        }
    )
    return out
