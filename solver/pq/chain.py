"""Piecewise-planar P+PQ around two or more singular vertices (paper Sec. 2.2.2, Fig. 8 and its
future work): a chain of centres, for roofs with more than one hill or saddle where the sectors
around one vertex (:mod:`solver.pq.sectors`) fold a face or leave the planes along asymptotic
directions.

**The layout.**  Centres ``c_0 … c_{N-1}`` are joined in that order by segments; segment ``j``
runs from ``c_j`` along ``e_θ`` and is ``m_j`` edges long (the later centre is moved onto the
lattice: ``c_{j+1} = c_j + m_j h e_θ``).  Each segment has a *top* ray direction ``u_j`` (to its
left) and a *bottom* one ``d_j`` (to its right), the same at both of its ends, so that on each
side the plan between the two parallel rays is a half-strip, the lattice
``c_j + h (i e_θ + k e_u)`` with ``0 ≤ i ≤ m_j``.  Around each centre, the angles its strips and
segments leave are split by further rays into sectors, each the lattice of its two rays as in
:func:`solver.pq.sectors.fan_mesh`.  Every lattice shares its boundary points with its
neighbours', so the grid welds into one quad mesh whose interior vertices other than the
centres have valence 4; a centre's valence is its number of rays.

**The planar family.**  In a sector, the lines along its counter-clockwise ray lie in vertical
planes (as around one vertex); in a strip, either the lines across it (along ``u_j`` or
``d_j``) or those along the segment, whichever keeps farther from the asymptotic directions.
Each region's planes are parallel; its other lines are the free family.

**The choice** (:func:`solver.pq.chain_search.rank_chains`): pairs of centres (the design's
two most umbilic or flat points far enough apart, and two points on the plan's long axis),
the strips' angles, and the sectors or pencils about each end, judged by the regions'
qualities as sectors are.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from solver.core.errors import InputError
from solver.core.mesh import QuadMesh
from solver.core.surface import TriangleSurface
from solver.pq.sectors import (
    MAX_GRID_POINTS,
    MAX_PENCIL_RAYS,
    MAX_SECTOR_DEG,
    MIN_SECTOR_DEG,
    finish_grid,
)

__all__ = [
    "MAX_CENTRES",
    "ChainLayout",
    "Region",
    "chain_layout",
    "chain_mesh",
    "chain_rays",
]

MAX_CENTRES = 3  # the search tries every strip angle of each segment: 3 centres, 16^2 pairs
_TWO_PI = 2.0 * np.pi


def _unit(a) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    return np.stack([np.cos(a), np.sin(a)], axis=-1)


def _same(a: float, b: float) -> bool:
    d = np.mod(a - b + np.pi, _TWO_PI) - np.pi
    return bool(abs(d) <= 1e-7)


@dataclass(frozen=True)
class Region:
    """One lattice of a chain layout: ``origin + h (i a + k b)`` with ``i ≥ 0`` (``i ≤ span``
    for a strip), ``k ≥ 0``; its planar lines run along ``b`` (``across``) or along ``a``."""

    origin: np.ndarray
    a: float  # angle of the first lattice direction
    b: float  # angle of the second
    span: int | None  # a strip's length in edges; None for a sector (a cone)
    across: bool  # the planar lines run along b (i = const)
    centre: int  # the centre it starts at
    name: str
    # a half-pencil (or any part of one): the meridian rays from a to b, the rings free
    rays: np.ndarray | None = None

    @property
    def polar(self) -> bool:
        return self.rays is not None

    @property
    def meridians(self) -> np.ndarray:
        """A pencil's ray angles (none for a strip or a sector)."""
        return np.zeros(0) if self.rays is None else self.rays

    @property
    def planes(self) -> float:
        return self.b if self.across else self.a


@dataclass(frozen=True, eq=False)
class ChainLayout:
    """Centres joined by segments and the rays around each (module notes).  ``angles[i]`` are
    the rays at centre ``i`` (increasing within a turn); ``across[s]`` says, for strip ``s``
    (segment ``s // 2``, its top side for even ``s``), whether its planar lines run across it.
    The quality figures are per region, in :attr:`regions` order, as a
    :class:`~solver.pq.sectors.SectorLayout`'s are per sector."""

    centres: np.ndarray  # (N, 2), the later ones on the lattice of the first
    angles: tuple[np.ndarray, ...]
    across: np.ndarray  # (2 (N - 1),) bool
    pencil: np.ndarray  # (N,) bool: the centre's gaps are parts of a pencil, not sectors
    edge_length: float
    worst_alpha: np.ndarray
    smallest_alpha: np.ndarray
    mismatch: np.ndarray
    worst_location: np.ndarray
    kind: str = "chain"

    @classmethod
    def of_rays(cls, centres, angles, across, edge_length, pencil=None) -> ChainLayout:
        """A layout from what a project saves, its quality unknown (NaN)."""
        c = np.asarray(centres, dtype=np.float64)
        if c.ndim != 2 or c.shape[1] != 2 or not 2 <= c.shape[0] <= MAX_CENTRES:
            raise InputError(f"a chain of singular vertices has 2 to {MAX_CENTRES} points X Y")
        if not np.isfinite(c).all():
            raise InputError("a chain's singular vertices must be finite points")
        a = tuple(np.asarray(x, dtype=np.float64).reshape(-1) for x in angles)
        if len(a) != c.shape[0]:
            raise InputError("a chain has one list of ray angles per singular vertex")
        for x in a:
            if not (2 <= x.size <= MAX_PENCIL_RAYS and np.isfinite(x).all()):
                raise InputError(
                    f"a chain's singular vertex has 2 to {MAX_PENCIL_RAYS} finite ray angles"
                )
            if not (np.all(np.diff(x) > 0) and x[-1] - x[0] < _TWO_PI):
                raise InputError("a chain's ray angles must increase within one turn")
        s = np.asarray(across, dtype=bool).reshape(-1)
        if s.size != 2 * (c.shape[0] - 1):
            raise InputError("a chain has two strips per segment")
        h = float(edge_length)
        if not (np.isfinite(h) and h > 0):
            raise InputError("a chain's edge length must be a positive number")
        pen = (
            np.zeros(c.shape[0], bool)
            if pencil is None
            else np.asarray(pencil, dtype=bool).reshape(-1)
        )
        if pen.size != c.shape[0]:
            raise InputError("a chain says of each singular vertex whether it is a pencil's")
        lay = cls(c, a, s, pen, h, *_unknown(0))
        n = len(lay.regions)  # checks the rays
        return cls(c, a, s, pen, h, *_unknown(n))

    # ----------------------------------------------------------------------- geometry
    @property
    def centre(self) -> np.ndarray:
        """The first centre (where a single-centre caller looks)."""
        return self.centres[0]

    @property
    def valences(self) -> tuple[int, ...]:
        """Each centre's valence in the grid: its rays, less a pencil's odd meridians (they
        stop at the first ring)."""
        out = [int(x.size) for x in self.angles]
        for reg in self.regions:
            if reg.polar:
                out[reg.centre] -= (reg.meridians.size - 1) // 2
        return tuple(out)

    def segment(self, j: int) -> tuple[float, int]:
        """Segment ``j``'s direction (radians) and length in edges."""
        d = self.centres[j + 1] - self.centres[j]
        return float(np.arctan2(d[1], d[0])), int(round(np.linalg.norm(d) / self.edge_length))

    @cached_property
    def regions(self) -> tuple[Region, ...]:
        """The strips (top and bottom of each segment), then each centre's sectors."""
        n = self.centres.shape[0]
        out: list[Region] = []
        strip_pairs: list[set[tuple[int, int]]] = [set() for _ in range(n)]

        def position(i: int, angle: float) -> int:
            hits = [k for k, x in enumerate(self.angles[i]) if _same(x, angle)]
            if not hits:
                raise InputError(
                    f"singular vertex {i + 1} has no ray at {np.degrees(angle) % 360:.1f}°, "
                    "where its segment or strip needs one"
                )
            return hits[0]

        for j in range(n - 1):
            theta, m = self.segment(j)
            if m < 1:
                raise InputError(
                    f"singular vertices {j + 1} and {j + 2} are less than an edge apart"
                )
            rays0, rays1 = self.angles[j], self.angles[j + 1]
            k0 = position(j, theta)
            k1 = position(j + 1, theta + np.pi)
            u, d = rays0[(k0 + 1) % rays0.size], rays0[k0 - 1]
            # the same directions at the segment's other end, on the other sides of its ray
            if not (_same(rays1[k1 - 1], u) and _same(rays1[(k1 + 1) % rays1.size], d)):
                raise InputError(
                    f"the strips along the segment from singular vertex {j + 1} to {j + 2} "
                    "need the same ray directions at both of its ends"
                )
            strip_pairs[j] |= {(k0, (k0 + 1) % rays0.size), ((k0 - 1) % rays0.size, k0)}
            strip_pairs[j + 1] |= {((k1 - 1) % rays1.size, k1), (k1, (k1 + 1) % rays1.size)}
            c = self.centres[j]
            for side, ray in ((0, u), (1, d)):
                width = np.mod(ray - theta, _TWO_PI) if side == 0 else np.mod(theta - ray, _TWO_PI)
                if not (
                    np.radians(MIN_SECTOR_DEG) - 1e-9
                    <= width
                    <= np.pi - np.radians(MIN_SECTOR_DEG) + 1e-9
                ):
                    raise InputError(
                        f"a strip along the segment from singular vertex {j + 1} meets it at "
                        f"{np.degrees(width):.0f}°: its faces would be slivers"
                    )
                out.append(
                    Region(
                        origin=c,
                        a=theta,
                        b=float(ray),
                        span=m,
                        across=bool(self.across[2 * j + side]),
                        centre=j,
                        name=f"strip {'left' if side == 0 else 'right'} of segment {j + 1}",
                    )
                )
        for i in range(n):
            rays = self.angles[i]
            if self.pencil[i]:
                out += self._pencil_regions(i, strip_pairs[i])
                continue
            for k in range(rays.size):
                nxt = (k + 1) % rays.size
                if (k, nxt) in strip_pairs[i]:
                    continue
                width = np.mod(rays[nxt] - rays[k], _TWO_PI) or _TWO_PI
                if width >= np.pi - 1e-9:
                    raise InputError(
                        f"a sector at singular vertex {i + 1} spans half a turn or more "
                        f"({np.degrees(width):.0f}°): its rays cannot make a grid"
                    )
                out.append(
                    Region(
                        origin=self.centres[i],
                        a=float(rays[k]),
                        b=float(rays[k] + width),
                        span=None,
                        across=True,
                        centre=i,
                        name=f"sector {k} at singular vertex {i + 1}",
                    )
                )
        return tuple(out)

    def _pencil_regions(self, i: int, strips: set) -> list[Region]:
        """The runs of rays at centre ``i`` between its strips, each a part of a pencil of
        meridian planes (its rays, an even number of gaps apart, are the meridians)."""
        rays = self.angles[i]
        n = rays.size
        starts = [
            k for k in range(n) if ((k - 1) % n, k) in strips and (k, (k + 1) % n) not in strips
        ]
        out = []
        for k0 in starts:
            run = [k0]
            while (run[-1], (run[-1] + 1) % n) not in strips:
                run.append((run[-1] + 1) % n)
                if len(run) > n:
                    raise InputError(f"singular vertex {i + 1} has no strip to end its pencil")
            a = rays[run[0]] + np.mod(rays[run] - rays[run[0]], _TWO_PI)
            a[-1] = a[-1] if a[-1] > a[0] else a[-1] + _TWO_PI
            if (len(run) - 1) % 2:
                raise InputError(
                    f"the pencil at singular vertex {i + 1} has an odd number of gaps "
                    f"({len(run) - 1}): every other meridian reaches the vertex"
                )
            if (np.diff(a) >= np.radians(MAX_SECTOR_DEG)).any():
                raise InputError(f"the pencil at singular vertex {i + 1} has too few meridians")
            out.append(
                Region(
                    origin=self.centres[i],
                    a=float(a[0]),
                    b=float(a[-1]),
                    span=None,
                    across=True,
                    centre=i,
                    name=f"pencil at singular vertex {i + 1}",
                    rays=a,
                )
            )
        return out

    def classify(self, xy: np.ndarray, *, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
        """Per plan point: its region (the first that holds it within ``tol`` edges, −1 for
        none), and whether it lies inside two regions at once (the rays cross: no grid)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        h = self.edge_length
        region = -np.ones(xy.shape[0], np.int64)
        count = np.zeros(xy.shape[0], np.int64)
        inner = 1e-6
        for r, reg in enumerate(self.regions):
            px, py = (xy[:, 0] - reg.origin[0]) / h, (xy[:, 1] - reg.origin[1]) / h
            if reg.polar:
                rel = np.mod(np.arctan2(py, px) - reg.a, _TWO_PI)
                width = reg.b - reg.a
                slack = tol / np.maximum(np.hypot(px, py), 1e-12)
                ok = (rel <= width + slack) | (rel >= _TWO_PI - slack)
                strict = (rel > inner) & (rel < width - inner)
                region[(region < 0) & ok] = r
                count += strict
                continue
            (ax, ay), (bx, by) = _unit(reg.a), _unit(reg.b)
            det = ax * by - ay * bx
            s = (px * by - py * bx) / det
            t = (ax * py - ay * px) / det
            ok = (s >= -tol) & (t >= -tol)
            strict = (s > inner) & (t > inner)
            if reg.span is not None:
                ok &= s <= reg.span + tol
                strict &= s < reg.span - inner
            region[(region < 0) & ok] = r
            count += strict
        return region, count > 1

    # ----------------------------------------------------------------------- pieces
    def sector_of_piece(self, index: int, stride: int) -> int:
        return min(int(index) // max(int(stride), 1), len(self.regions) - 1)

    def piece_angle(self, index: int, stride: int) -> float:
        reg = self.regions[self.sector_of_piece(index, stride)]
        if reg.polar:
            return float(reg.meridians[int(index) % max(int(stride), 1)])
        return reg.planes

    def describe(self) -> str:
        pts = ", ".join(f"({c[0]:.4g}, {c[1]:.4g})" for c in self.centres)
        vals = "/".join(str(v) for v in self.valences)
        return f"{len(self.regions)} regions around {self.centres.shape[0]} singular vertices {pts} (valence {vals})"

    def as_dict(self) -> dict:
        return {
            "kind": "chain",
            "centres": self.centres.tolist(),
            "valences": list(self.valences),
            "rays_deg": [np.degrees(a).tolist() for a in self.angles],
            "pencils": [bool(x) for x in self.pencil],
            "regions": [
                {
                    "name": reg.name,
                    "kind": "pencil" if reg.polar else "sector" if reg.span is None else "strip",
                    **({"meridians": int(reg.meridians.size)} if reg.polar else {}),
                    "from_deg": float(np.degrees(reg.a)),
                    "to_deg": float(np.degrees(reg.b)),
                    "planes_deg": float(np.degrees(reg.planes) % 180.0),
                    "alpha_quality_deg": float(np.degrees(self.worst_alpha[r])),
                    "alpha_smallest_deg": float(np.degrees(self.smallest_alpha[r])),
                    "mismatch_deg": float(np.degrees(self.mismatch[r])),
                    "worst_location": self.worst_location[r].tolist(),
                }
                for r, reg in enumerate(self.regions)
            ],
        }


def _unknown(n: int):
    nan = np.full(n, np.nan)
    return nan, nan.copy(), nan.copy(), np.full((n, 3), np.nan)


def chain_layout(
    centres, edge_length: float, strips, wedges, *, pencil=None, pencil_step=np.pi / 12
) -> ChainLayout:
    """The rays of a chain: ``strips[j] = (top, bottom)``, the angles (radians) between segment
    ``j`` and its top and bottom rays; ``wedges[i]``, the number of sectors around centre ``i``
    in each angle its segments and strips leave (one count per such gap, in the order of their
    angles from 0; a gap without one gets as few as keep its sectors within bounds), split
    evenly.  Where ``pencil[i]``, centre ``i``'s gaps are
    parts of a pencil of meridian planes instead, an even number of meridian gaps each at most
    ``pencil_step`` wide (one for all, or one per centre).  The later centres move onto the
    lattice."""
    h = float(edge_length)
    c = [np.asarray(centres[0], np.float64)]
    thetas = []
    for p in centres[1:]:
        d = np.asarray(p, np.float64) - c[-1]
        theta = float(np.arctan2(d[1], d[0]))
        m = int(round(np.linalg.norm(d) / h))
        if m < 1:
            raise InputError(
                f"singular vertices {len(c)} and {len(c) + 1} are less than an edge "
                f"({h:.3g} m) apart"
            )
        c.append(c[-1] + m * h * _unit(theta))
        thetas.append(theta)
    n = len(c)
    fixed: list[list[float]] = [[] for _ in range(n)]
    for j, theta in enumerate(thetas):
        top, bottom = strips[j]
        u, d = theta + top, theta - bottom
        fixed[j] += [theta, u, d]
        fixed[j + 1] += [theta + np.pi, u, d]
    angles = []
    for i in range(n):
        base = np.unique(np.round(np.mod(fixed[i], _TWO_PI), 12))
        # the gaps that are no strip or segment: split into sectors
        gaps = []
        pairs = set()
        for j, theta in enumerate(thetas):
            top, bottom = strips[j]
            if j == i:
                pairs |= {(theta, theta + top), (theta - bottom, theta)}
            if j + 1 == i:
                pairs |= {(theta + top, theta + np.pi), (theta + np.pi, theta - bottom)}
        rays = list(base)
        for k in range(base.size):
            a0, a1 = base[k], base[(k + 1) % base.size] + (_TWO_PI if k + 1 == base.size else 0)
            if any(_same(a0, p) and _same(a1, q) for p, q in pairs):
                continue
            gaps.append((a0, a1))
        pen = pencil is not None and bool(pencil[i])
        counts = () if pen else (wedges[i] if i < len(wedges) else ())
        counts = list(counts)[: len(gaps)] + [None] * max(0, len(gaps) - len(counts))
        for (a0, a1), cnt in zip(gaps, counts, strict=True):
            if pen:
                step = float(np.broadcast_to(np.asarray(pencil_step, float), (n,))[i])
                cnt = 2 * max(1, int(np.ceil((a1 - a0) / step / 2 - 1e-9)))
            elif cnt is None:
                cnt = max(1, int(np.ceil((a1 - a0) / np.radians(MAX_SECTOR_DEG))))
            rays += list(a0 + (a1 - a0) * np.arange(1, int(cnt)) / int(cnt))
        r = np.sort(np.mod(np.asarray(rays), _TWO_PI))
        angles.append(r)
    across = np.ones(2 * (n - 1), bool)
    pens = np.zeros(n, bool) if pencil is None else np.asarray(pencil, bool)
    return ChainLayout.of_rays(np.asarray(c), angles, across, h, pencil=pens)


def chain_mesh(
    layout: ChainLayout, surface: TriangleSurface, *, reach: float
) -> tuple[QuadMesh, int]:
    """The grid of ``layout`` (module notes): every region's lattice out to ``reach`` from its
    centre, welded along the shared rays, the faces over ``surface``'s plan lifted onto it.
    Returns the mesh (U: the planar pieces, one index per plane; V: the free lines) and the
    stride of the U indices."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    h = layout.edge_length
    regs = layout.regions
    widths = np.array([np.mod(r.b - r.a, _TWO_PI) for r in regs if not r.polar] or [np.pi / 2])
    m = int(np.ceil(reach / (h * np.sin(min(widths.min(), np.pi / 2))))) + 1
    total = sum(
        (r.meridians.size * m + 1)
        if r.polar
        else ((r.span if r.span is not None else m) + 1) * (m + 1)
        for r in regs
    )
    if total > MAX_GRID_POINTS:
        raise InputError(
            f"an edge of {h:.3g} m makes {total:,} grid points over the plan: choose a longer edge"
        )
    points, quads, lines = [], [], []
    base = 0
    stride = max(
        m + 2,
        max((r.span or 0) + 2 for r in regs),
        max(r.meridians.size + 1 for r in regs),
    )
    for r, reg in enumerate(regs):
        if reg.polar:
            # rings t = 1..m on the meridians; every other meridian goes on to the pole
            rays = reg.meridians
            k = rays.size
            tt, ll = np.meshgrid(np.arange(1, m + 1), np.arange(k), indexing="ij")
            ring = base + 1 + np.arange(m * k).reshape(m, k)
            pole = base
            points.append(
                np.concatenate(
                    [
                        reg.origin[None],
                        reg.origin + h * tt.reshape(-1, 1) * _unit(rays[ll.reshape(-1)]),
                    ]
                )
            )
            even = np.arange(0, k - 2, 2)
            quads.append(
                np.concatenate(
                    [
                        np.column_stack(
                            [
                                np.full(even.size, pole),
                                ring[0, even],
                                ring[0, even + 1],
                                ring[0, even + 2],
                            ]
                        ),
                        np.stack(
                            [ring[:-1, :-1], ring[1:, :-1], ring[1:, 1:], ring[:-1, 1:]], axis=-1
                        ).reshape(-1, 4),
                    ]
                )
            )
            for li in range(k):
                lines.append((np.r_[pole, ring[:, li]], True, r * stride + li))
            for ti in range(m):
                lines.append((ring[ti], False, r * stride + ti))
            base += 1 + m * k
            continue
        ni = (reg.span if reg.span is not None else m) + 1
        ii, kk = np.meshgrid(np.arange(ni), np.arange(m + 1), indexing="ij")
        ids = base + np.arange(ni * (m + 1)).reshape(ni, m + 1)
        ea, eb = _unit(reg.a), _unit(reg.b)
        points.append(reg.origin + h * (ii.reshape(-1, 1) * ea + kk.reshape(-1, 1) * eb))
        q = np.stack([ids[:-1, :-1], ids[1:, :-1], ids[1:, 1:], ids[:-1, 1:]], axis=-1).reshape(
            -1, 4
        )
        if ea[0] * eb[1] - ea[1] * eb[0] < 0:
            q = q[:, ::-1]  # counter-clockwise in plan
        quads.append(q)
        for i in range(ni):  # along b
            lines.append((ids[i], reg.across, r * stride + i))
        for k in range(m + 1):  # along a
            lines.append((ids[:, k], not reg.across, r * stride + k))
        base += ni * (m + 1)
    xy = np.concatenate(points)
    pairs = cKDTree(xy).query_pairs(1e-6 * h, output_type="ndarray")
    g = coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])) if len(pairs) else ([], ([], [])),
        shape=(xy.shape[0],) * 2,
    )
    _, label = connected_components(g, directed=False)
    first = np.full(label.max() + 1, xy.shape[0])
    np.minimum.at(first, label, np.arange(xy.shape[0]))
    weld = first[label]
    quads_w = weld[np.concatenate(quads)]
    singular = [int(weld[np.argmin(np.linalg.norm(xy - c, axis=1))]) for c in layout.centres]
    near = np.zeros(xy.shape[0], bool)
    for c in layout.centres:
        near |= np.linalg.norm(xy - c, axis=1) <= reach
    # a line on a shared ray is made by both regions: once, planar where either plans it
    seen: set[tuple] = set()
    planar: list[tuple[np.ndarray, int]] = []
    free: list[tuple[np.ndarray, int, bool]] = []
    for ids, is_planar, key in sorted(lines, key=lambda x: not x[1]):
        row = weld[ids]
        same = tuple(sorted(row.tolist()))
        if same in seen:
            continue
        seen.add(same)
        if is_planar:
            planar.append((row, key))
        else:
            free.append((row, key, False))
    mesh = finish_grid(xy, quads_w, planar, free, surface, near=near, singular=singular)
    return mesh, stride


def chain_rays(
    surface: TriangleSurface, layout: ChainLayout, *, samples: int = 80
) -> list[np.ndarray]:
    """The rays of every centre and the segments, drawn on the design (as
    :func:`solver.pq.sectors.ray_polylines`)."""
    from solver.pq.extension import plan_heights

    xy = np.asarray(surface.vertices, dtype=np.float64)[:, :2]
    out = []
    for i, c in enumerate(layout.centres):
        reach = float(np.linalg.norm(xy - c, axis=1).max())
        t = np.linspace(0.0, reach, samples)
        pts = c + t[None, :, None] * _unit(layout.angles[i])[:, None, :]
        gap, z = plan_heights(surface, pts.reshape(-1, 2))
        inside = (gap <= 1e-3 * max(reach, 1e-12)).reshape(pts.shape[:2])
        z = z.reshape(pts.shape[:2])
        for k in range(pts.shape[0]):
            off = np.flatnonzero(~inside[k])
            stop = int(off[0]) if off.size else samples
            if stop >= 2:
                out.append(np.column_stack([pts[k, :stop], z[k, :stop]]))
    return out
