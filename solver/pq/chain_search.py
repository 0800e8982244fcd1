"""The choice of a chain of singular vertices (:mod:`solver.pq.chain`): each region's quality
on the quality map, the search over strip angles and ways of making the ends
(:func:`rank_chains`), the candidate pairs of centres, and the report's ``sectors`` entry of
a mesh made on a chain.

A chain is judged as sectors are (:func:`solver.pq.sectors.better_layout`): every region
keeping its planes' α above :data:`~solver.pq.sectors.MIN_QUALITY_DEG` over all but
:data:`~solver.pq.sectors.QUANTILE` of its area first, then the one whose worst region
needs its free family bent least.
"""

from __future__ import annotations

import numpy as np

from solver.core.errors import InputError
from solver.core.surface import TriangleSurface
from solver.pq.chain import ChainLayout, chain_layout
from solver.pq.curvature import SurfaceCurvature
from solver.pq.layout_report import layout_report
from solver.pq.sectors import (
    CENTRE_CLEARANCE,
    MAX_PENCIL_RAYS,
    MAX_SECTOR_DEG,
    MIN_SECTOR_DEG,
    AlphaTable,
    better_layout,
    rim_gap,
    score_regions,
    umbilic_spread,
)

__all__ = ["chain_quality", "chain_report", "long_axis_pair", "rank_chains"]

_STRIP_STEP_DEG = 10.0
TWO_PI = 2.0 * np.pi


def chain_quality(
    surface: TriangleSurface,
    curvature: SurfaceCurvature,
    layout: ChainLayout,
    *,
    table: AlphaTable | None = None,
    choose_strips: bool = True,
) -> ChainLayout | None:
    """``layout`` with each region's quality (as a sector's, :func:`solver.pq.sectors.score_regions`);
    with ``choose_strips`` each strip's planar lines run across it or along it, whichever
    scores better.  Faces within an edge of a centre do not count.  None when two regions
    overlap over the design (the rays cross)."""
    table = table if table is not None else AlphaTable(surface, curvature)
    xy = table.points[:, :2]
    region, crossed = layout.classify(xy)
    if crossed.any():
        return None
    near = (
        np.min(np.linalg.norm(xy[:, None, :] - layout.centres[None, :, :], axis=2), axis=1)
        < layout.edge_length
    )
    regs = layout.regions
    across = layout.across.copy()

    polar = np.array([r.polar for r in regs])
    radial = np.zeros(xy.shape[0])
    if polar.any():
        origin = np.array([r.origin for r in regs])[np.maximum(region, 0)]
        radial = np.arctan2(xy[:, 1] - origin[:, 1], xy[:, 0] - origin[:, 0])
    on_polar = polar[np.maximum(region, 0)] & (region >= 0)

    def scored(acr: np.ndarray):
        planes = np.array([r.b if r.span is None or acr[k] else r.a for k, r in enumerate(regs)])
        free = np.array([r.a if r.span is None or acr[k] else r.b for k, r in enumerate(regs)])
        # per face: a pencil's plane through the face is the radial one, its rings free
        pf = np.where(on_polar, radial, planes[np.maximum(region, 0)])
        ff = np.where(on_polar, radial + np.pi / 2, free[np.maximum(region, 0)])
        return score_regions(table, region, pf, ff, near, count=len(regs))

    quality, where, smallest, mismatch = scored(across)
    if choose_strips:
        flipped = scored(~across)
        for s in range(across.size):  # the strips come first in regions
            a = (quality[s], mismatch[s])
            b = (flipped[0][s], flipped[3][s])
            if _region_better(b, a):
                across[s] = ~across[s]
        quality, where, smallest, mismatch = scored(across)
    return ChainLayout(
        layout.centres,
        layout.angles,
        across,
        layout.pencil,
        layout.edge_length,
        quality,
        smallest,
        mismatch,
        table.points[where],
    )


def _region_better(a, b) -> bool:
    """One region's (quality, mismatch) against another's, as layouts are compared."""
    return better_layout(_Figures(a), _Figures(b))


class _Figures:
    """A region's figures in the shape :func:`~solver.pq.sectors.better_layout` reads."""

    def __init__(self, figures):
        self.worst_alpha = np.array([figures[0]])
        self.mismatch = np.array([figures[1]])


def long_axis_pair(surface: TriangleSurface) -> np.ndarray:
    """Two plan points ``(2, 2)`` on the plan's long axis (the principal axis of its faces'
    barycentres weighted by area), a quarter of its length either side of its centroid."""
    v = np.asarray(surface.vertices, np.float64)
    xy = v[surface.faces].mean(axis=1)[:, :2]
    w = np.asarray(surface.face_areas)
    centroid = (xy * w[:, None]).sum(axis=0) / w.sum()
    d = xy - centroid
    axis = np.linalg.eigh((d * w[:, None]).T @ d / w.sum())[1][:, -1]
    extent = float(np.abs(d @ axis).max())
    return np.array([centroid - 0.5 * extent * axis, centroid + 0.5 * extent * axis])


def _chain_candidates(surface: TriangleSurface, curvature: SurfaceCurvature, h: float):
    """Pairs of centres: the two most umbilic (or flat) points of the interior at least a
    quarter of the plan's length apart, and :func:`long_axis_pair`; each clear of the boundary
    by :data:`~solver.pq.sectors.CENTRE_CLEARANCE` edges (two at least)."""
    if not surface.boundary_loops:
        return []
    xy = np.asarray(curvature.points)[:, :2]
    gap = rim_gap(surface, h)

    def clear(p):
        return gap(p) >= max(CENTRE_CLEARANCE, 2.0) * h

    pair = long_axis_pair(surface)
    quarter = 0.5 * float(np.linalg.norm(pair[1] - pair[0]))
    out = []
    ok = clear(xy)
    if ok.sum() >= 2:
        spread = umbilic_spread(curvature)
        idx = np.flatnonzero(ok)
        i = idx[np.argmin(spread[idx])]
        far = idx[np.linalg.norm(xy[idx] - xy[i], axis=1) >= max(quarter, 4 * h)]
        if far.size:
            j = far[np.argmin(spread[far])]
            out.append((xy[i].copy(), xy[j].copy()))
    if clear(pair).all():
        out.append((pair[0], pair[1]))
    return out


def rank_chains(
    surface: TriangleSurface,
    curvature: SurfaceCurvature,
    *,
    edge_length: float,
    centres=None,
    table: AlphaTable | None = None,
) -> list[ChainLayout]:
    """Chain layouts, best first (by :func:`solver.pq.sectors.better_layout`): for the given
    ``centres`` (two or more, in chain order) or for each candidate pair, the best of
    :class:`_Search`.  Layouts whose rays cross over the design are dropped."""
    from functools import cmp_to_key

    h = float(edge_length)
    table = table if table is not None else AlphaTable(surface, curvature)
    sets = (
        [tuple(np.asarray(c, np.float64) for c in centres)]
        if centres is not None
        else _chain_candidates(surface, curvature, h)
    )
    out = [lay for cs in sets for lay in _Search(surface, curvature, table, cs, h).best()]

    def order(a, b):
        return -1 if better_layout(a, b) else (1 if better_layout(b, a) else 0)

    return sorted(out, key=cmp_to_key(order))


class _Search:
    """The best chain through given centres: every strip angle (the same along the chain) on
    a :data:`_STRIP_STEP_DEG` grid, with sectors (every number around each centre that keeps
    them within bounds) or pencils about the centres, then the best's strip angles refined
    by 3° with its sectors kept: the best of each way of making the ends (sectors about
    every centre, pencils about every one, a pencil at one end), as one may fold a face
    where the next does not.  A centre of valence 4 is no singular vertex: such layouts are
    not taken."""

    def __init__(self, surface, curvature, table, centres, h: float):
        self.surface, self.curvature, self.table = surface, curvature, table
        self.cs, self.h = centres, h
        self.step = _pencil_steps(surface, centres, h)
        # per way of making the ends: the best layout, its sectors' numbers
        self.found: dict[tuple, tuple[ChainLayout, list]] = {}

    def consider(self, strips, counts=None, pencils=None) -> None:
        cs = self.cs
        for pen in [pencils] if pencils is not None else _pencil_choices(len(cs)):
            if counts is not None:
                choices = counts
            elif all(pen):
                choices = [[()] * len(cs)]
            else:
                choices = _wedge_counts(cs, strips)
            for wedges in choices:
                try:
                    made = chain_layout(
                        cs, self.h, strips, wedges, pencil=pen, pencil_step=self.step
                    )
                    if 4 in made.valences:
                        continue
                    lay = chain_quality(self.surface, self.curvature, made, table=self.table)
                except InputError:
                    continue
                old = self.found.get(pen)
                if lay is not None and better_layout(lay, old[0] if old else None):  # None: crossed
                    self.found[pen] = (lay, wedges)

    def best(self) -> list[ChainLayout]:
        import itertools

        lo, hi = np.radians(MIN_SECTOR_DEG + 10.0), np.radians(170.0 - MIN_SECTOR_DEG)
        nseg = len(self.cs) - 1
        if nseg == 1:
            grid = np.arange(lo, hi + 1e-9, np.radians(_STRIP_STEP_DEG))
            for top in grid:
                for bottom in grid:
                    self.consider([(top, bottom)])
        else:
            # each segment its own angles (equal ones leave a middle vertex of valence 4), on
            # a coarse grid, the ends sectors or pencils, the fewest sectors and one more
            grid = np.radians([60.0, 90.0, 120.0])
            pairs = list(itertools.product(grid, grid))
            ends = [(False,) * (nseg + 1), (True,) + (False,) * (nseg - 1) + (True,)]
            for strips in itertools.product(pairs, repeat=nseg):
                for pen in ends:
                    counts = None if all(pen) else list(_wedge_counts(self.cs, strips, few=2))
                    self.consider(list(strips), counts, pen)
            return [lay for lay, _ in self.found.values()]
        steps = np.radians(np.arange(-6.0, 7.0, 3.0))
        for pen, (lay, wedges) in list(self.found.items()):
            t0, b0 = _strip_angles(lay)
            for dt in steps:
                for db in steps:
                    t, b = t0 + dt, b0 + db
                    if lo - 1e-9 <= min(t, b) and max(t, b) <= hi + 1e-9:
                        self.consider([(t, b)] * nseg, [wedges], pen)
        return [lay for lay, _ in self.found.values()]


def _pencil_steps(surface: TriangleSurface, centres, h: float) -> np.ndarray:
    """Per centre, the angle between a pencil's meridians there: about an edge apart at 0.6
    of the design's reach beyond it (its vertices on the far side from the next centre; the
    whole design's reach made the meridians at the twin hills' ends 6° apart, and the thin
    faces about the pole turned over)."""
    c = np.asarray(centres, np.float64)
    v = np.asarray(surface.vertices, np.float64)[:, :2]
    out = np.zeros(c.shape[0])
    for i in range(c.shape[0]):
        d = v - c[i]
        away = np.ones(v.shape[0], bool)
        for j in (i - 1, i + 1):
            if 0 <= j < c.shape[0]:
                away &= d @ (c[i] - c[j]) >= 0
        reach = float(np.linalg.norm(d[away], axis=1).max()) if away.any() else h
        n = 4 * int(np.ceil(2 * np.pi * 0.6 * reach / h / 4))
        out[i] = TWO_PI / int(np.clip(n, 8, MAX_PENCIL_RAYS))
    return out


def _pencil_choices(n: int):
    """Which centres of a chain of ``n`` are pencils': none, all, or one end."""
    out = [(False,) * n, (True,) * n]
    if n >= 2:
        out += [(True,) + (False,) * (n - 1), (False,) * (n - 1) + (True,)]
    return out


def _strip_angles(lay: ChainLayout) -> tuple[float, float]:
    theta, _ = lay.segment(0)
    top = lay.regions[0]
    bottom = lay.regions[1]
    return float(np.mod(top.b - theta, TWO_PI)), float(np.mod(theta - bottom.b, TWO_PI))


def _wedge_counts(centres, strips, few: int | None = None):
    """The numbers of sectors in each gap around each centre that keep the sectors within
    :data:`MIN_SECTOR_DEG` and :data:`MAX_SECTOR_DEG` (ends of a straight chain: one gap); with
    ``few``, only the ``few`` smallest numbers of each gap."""
    import itertools

    n = len(centres)
    thetas = []
    for j in range(n - 1):
        d = np.asarray(centres[j + 1]) - np.asarray(centres[j])
        thetas.append(float(np.arctan2(d[1], d[0])))
    options = []
    for i in range(n):
        gaps = []
        if i == 0:
            top, bottom = strips[0]
            gaps.append(TWO_PI - top - bottom)
        elif i == n - 1:
            top, bottom = strips[-1]
            gaps.append(top + bottom)
        else:
            turn = np.mod(thetas[i] - thetas[i - 1] + np.pi, TWO_PI) - np.pi
            t0, b0 = strips[i - 1]
            t1, b1 = strips[i]
            gaps.append(
                np.mod((thetas[i - 1] + t0) - (thetas[i] + t1), TWO_PI) if turn or t0 != t1 else 0.0
            )
            gaps.append(
                np.mod((thetas[i] - b1) - (thetas[i - 1] - b0), TWO_PI) if turn or b0 != b1 else 0.0
            )
        per = []
        for g in gaps:
            if g <= 1e-9:
                per.append([0])
                continue
            low = int(np.ceil(g / np.radians(MAX_SECTOR_DEG) - 1e-9))
            high = int(np.floor(g / np.radians(MIN_SECTOR_DEG) + 1e-9))
            per.append(list(range(max(low, 1), high + 1))[:few])
        options.append([tuple(x) for x in itertools.product(*per)])
    for combo in itertools.product(*options):
        yield [tuple(c for c in x if c) for x in combo]


def chain_report(layout: ChainLayout, stride: int, result, *, reason: str = "") -> dict:
    """The report's ``sectors`` entry for a chain: the layout, its singular vertices (interior
    vertices of valence other than 4; each centre's own marked ``centre``) and the planar pieces
    of each region."""
    out = layout.as_dict()
    return layout_report(
        out,
        result,
        list(zip(layout.centres, layout.valences, strict=True)),
        reason=reason,
        entries=out["regions"],
        region_of=lambda j: layout.sector_of_piece(j, stride),
    )
