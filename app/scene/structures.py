"""Pyvista data of the structures the funicular and PP+90° modes draw (no Qt).

* :func:`edge_force_style` and :func:`tubes` — the force-carrying edges of a funicular mesh as
  tubes whose radius grows with the axial force |w| · length (Section 3.1);
* :func:`load_arrows` and :func:`arrow_glyphs` — the vertical vertex loads p_i;
* :func:`airy_display` — the Airy stress surface Φ scaled for the view (Eq. 4);
* :func:`edge_lines` — a line element per edge (the reciprocal force diagram M̄*).

Polygon meshes come from :func:`widgets.plotting.to_polydata`.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "MAX_LOAD_ARROWS",
    "airy_display",
    "arrow_glyphs",
    "edge_force_style",
    "edge_lines",
    "load_arrows",
    "tubes",
]


def edge_force_style(vertices, edges, forces, *, diagonal: float):
    """Tube data of the force-carrying edges: compression and tension separately.

    Returns ``{"compression": (segments (k, 2, 3), radii (k,)), "tension": ...}`` with the
    radius proportional to |w| · length (the axial force), from 0.15 % to 0.8 % of the
    bounding-box diagonal; edges with w = 0 carry no force and are left out.
    """
    v = np.asarray(vertices, np.float64)
    e = np.asarray(edges, np.int64).reshape(-1, 2)
    w = np.asarray(forces, np.float64).reshape(-1)
    length = np.linalg.norm(v[e[:, 1]] - v[e[:, 0]], axis=1)
    force = np.abs(w) * length
    top = float(force.max()) if force.size and force.max() > 0 else 1.0
    radius = diagonal * (0.0015 + 0.0065 * force / top)
    out = {}
    for name, mask in (("compression", w > 0), ("tension", w < 0)):
        out[name] = (v[e[mask]], radius[mask])
    return out


MAX_LOAD_ARROWS = 600  # more free vertices than this: an even sample of them gets arrows


def load_arrows(vertices, supports, loads, *, diagonal: float) -> np.ndarray:
    """Segments (k, 2, 3) of the loads: one per free vertex, from the vertex upwards (where the
    load is applied from, downward for p > 0), its length ∝ p_i, the largest 8 % of the
    bounding-box diagonal; vertices with p_i = 0 get none.

    Past :data:`MAX_LOAD_ARROWS` free vertices, one vertex per cell of a plan grid of about
    that many cells gets its arrow, and the longest is at most two cells long (3,442 arrows
    of 2.6 m on the L vault's fine grid hid the shell).  The lengths stay ∝ p_i."""
    v = np.asarray(vertices, np.float64)
    p = np.asarray(loads, np.float64).reshape(-1)
    free = np.setdiff1d(np.arange(v.shape[0]), np.asarray(supports, np.int64))
    free = free[p[free] != 0]
    top = float(np.abs(p[free]).max()) if free.size else 1.0
    longest = 0.08 * diagonal
    if free.size > MAX_LOAD_ARROWS:
        xy = v[free, :2]
        lo, span = xy.min(axis=0), np.maximum(np.ptp(xy, axis=0), 1e-300)
        cell = float(np.sqrt(span[0] * span[1] / MAX_LOAD_ARROWS)) or float(span.max())
        cells = np.maximum(np.floor(span / cell), 1).astype(np.int64)  # at most the maximum
        key = np.minimum(np.floor((xy - lo) / span * cells).astype(np.int64), cells - 1)
        _, first = np.unique(key[:, 0] * cells[1] + key[:, 1], return_index=True)
        free = free[np.sort(first)]
        longest = min(longest, 2.0 * cell)
    tail = v[free].copy()
    tail[:, 2] += longest * p[free] / top
    return np.stack([tail, v[free]], axis=1)


def airy_display(airy) -> np.ndarray:
    """The Airy surface (x, y, Φ) with Φ scaled for the view: its range becomes 40 % of the
    plan's size (Φ is in force units, often thousands of times the plan's metres).  The
    scaling is uniform, so the surface keeps its shape up to one vertical factor."""
    p = np.asarray(airy, np.float64).copy()
    plan = float(np.max(np.ptp(p[:, :2], axis=0))) if p.shape[0] else 0.0
    span = float(np.ptp(p[:, 2])) if p.shape[0] else 0.0
    if plan > 0 and span > 0:
        p[:, 2] = (p[:, 2] - p[:, 2].min()) * (0.4 * plan / span)
    return p


def tubes(segments: np.ndarray, radii: np.ndarray):
    """One pyvista mesh of tubes, one per segment with its radius (None when empty)."""
    import pyvista as pv

    if segments.shape[0] == 0:
        return None
    pts = segments.reshape(-1, 3)
    n = segments.shape[0]
    cells = np.column_stack([np.full(n, 2), 2 * np.arange(n), 2 * np.arange(n) + 1]).ravel()
    lines = pv.PolyData(pts, lines=cells)
    lines.point_data["radius"] = np.repeat(radii, 2)
    return lines.tube(scalars="radius", absolute=True, n_sides=8, capping=False)


def arrow_glyphs(segments: np.ndarray):
    """One arrow per segment (tail, head), scaled to its length (pyvista glyphs)."""
    import pyvista as pv

    tails = pv.PolyData(np.ascontiguousarray(segments[:, 0]))
    tails["load"] = segments[:, 1] - segments[:, 0]
    arrow = pv.Arrow(tip_length=0.3, tip_radius=0.09, shaft_radius=0.03)
    return tails.glyph(orient="load", scale="load", factor=1.0, geom=arrow)


def edge_lines(points: np.ndarray, edges: np.ndarray):
    """A ``PolyData`` of one line cell per edge ``(a, b)`` of ``points``."""
    import pyvista as pv

    e = np.asarray(edges, np.int64).reshape(-1, 2)
    cells = np.column_stack([np.full(e.shape[0], 2), e]).ravel()
    return pv.PolyData(np.asarray(points, np.float64), lines=cells)
