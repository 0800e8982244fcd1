"""Piecewise-planar P+PQ around a combinatorial singularity (paper Sec. 2.2.2, Fig. 8, Fig. 21(b)).

Where the surface has a hyperbolic zone around a point (a hill's saddle-shaped flanks, a
monkey saddle, the Lilium top), the asymptotic directions take every horizontal direction
somewhere, so no family of parallel vertical planes runs boundary to boundary without meeting
one (Sec. 2.2.2).  The paper solved Fig. 8 by hand, with pieces of P+PQ meshes around a
vertex of valence 8, and names an automatic solution as future work.  This module is one.

**The layout.**  Around a centre ``c`` (the singular vertex) ``n`` rays at angles
``a_0 < ... < a_{n-1}`` split the plan into sectors; sector ``k`` lies between rays ``k`` and
``k+1``, with ``e_k = (cos a_k, sin a_k)``.  In each sector the quad grid is the lattice
``c + h (i e_k + j e_{k+1})`` (i, j ≥ 0), and sector ``k``'s row ``j = 0`` is ray ``k``, shared
with sector ``k-1``.  So ``c`` has valence ``n`` and every other vertex valence 4.

**The planar family.**  In sector ``k`` the lines ``i = const`` (direction ``e_{k+1}``) lie in
vertical planes: they are the planar pieces, one plane each (ray ``k+1`` is the piece
``i = 0``).  The lines ``j = const`` are the free family, which the optimiser bends until it
is conjugate to the planar one (Sec. 2.2.1).  A polyline of the mesh crossing ray ``k``
changes sector there: it is a free piece in sector ``k-1`` and a planar piece in sector ``k``
(so half of every polyline is planar, as in Fig. 8(b)), and the rays are the planar polylines
through the singular vertex (Fig. 21(b)).

**The pencil.**  Or the meridian planes through the vertical axis at ``c``, with the rings
free (on a surface of revolution its principal curves); every other meridian reaches the
pole, so the faces there are quads and the pole has valence n/2.

**The choice.**  A sector works when its planes stay away from the asymptotic directions over
it: its quality α_q is the angle between the planes' sections and their conjugate directions
(the quality ``f(U)`` of Sec. 2.2.1) that all but :data:`QUANTILE` of its area keeps, and its
mismatch how far the free family must bend from its starting direction.
:func:`rank_layouts` tries centres (the plan's centroid and the interior's most umbilic or
flat point), valences and rotations, moves each ray on its own, adds the pencils, and ranks
them by :func:`better_layout`; :mod:`solver.pq.sector_route` optimises the best in turn.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from functools import cmp_to_key

import numpy as np

from solver.core.errors import InputError
from solver.core.mesh import Polyline, PolylineFamily, QuadMesh
from solver.core.planes import vertical_normal
from solver.core.problem import PlaneConstraint
from solver.core.surface import TriangleSurface
from solver.pq.conjugate import conjugate_directions
from solver.pq.curvature import SurfaceCurvature
from solver.pq.layout_report import layout_report
from solver.pq.quality import face_alpha

__all__ = [
    "CENTRE_CLEARANCE",
    "AlphaTable",
    "better_layout",
    "finish_grid",
    "rim_gap",
    "score_regions",
    "umbilic_spread",
    "LAYOUT_KINDS",
    "SECTOR_COUNTS",
    "SectorLayout",
    "SectorSpec",
    "fan_mesh",
    "layout_quality",
    "pencil_quality",
    "piece_constraints",
    "design_point",
    "rank_layouts",
    "ray_polylines",
    "sector_report",
]

# "chain": sectors around two or more singular vertices (solver.pq.chain), chosen or given
LAYOUT_KINDS = ("auto", "sectors", "pencil", "chain")
SECTOR_COUNTS = (3, 5, 6, 7, 8)  # valences tried by default (4 is no singularity)
MAX_SECTORS = 12
MIN_QUALITY_DEG = 3.0  # below this α_q a sector's planes run along asymptotic directions
QUANTILE = 0.02  # the share of a sector's area whose α does not count in its quality
# a sector's grid is of rhombi with its angle: narrower or wider sectors make them too thin
MIN_SECTOR_DEG = 40.0
MAX_SECTOR_DEG = 130.0
MAX_GRID_POINTS = 4_000_000
MAX_PENCIL_RAYS = 96
CENTRE_CLEARANCE = 1.5  # edge lengths from the singular vertex to the design's boundary
_DIRECTIONS = 180  # directions of vertical planes tabulated, one per degree
_ROTATION_STEP_DEG = 1.0


@dataclass(frozen=True, kw_only=True)
class SectorSpec:
    """What the user fixes of a sector layout: the singular vertex's place in plan, the number
    of sectors, how many planar pieces each sector's polylines are cut into, and whether the
    planes are sectors of parallel planes or a pencil through the vertical axis at the
    singularity (all optional; the rest is chosen by :func:`rank_layouts`).  With
    ``only_if_needed`` a run takes the sectors only where no single family of planes fits."""

    centre: tuple[float, float] | None = None
    # two or more singular vertices, joined in this order (solver.pq.chain); not with centre
    centres: tuple[tuple[float, float], ...] | None = None
    sectors: int | None = None
    pieces: int = 1
    kind: str = "auto"  # one of LAYOUT_KINDS: sectors of parallel planes, or a pencil
    # the sectors only where no single family fits (the spec then says how to make them)
    only_if_needed: bool = False

    def __post_init__(self):
        if self.kind not in LAYOUT_KINDS:
            raise InputError(
                f"the layout must be one of {', '.join(LAYOUT_KINDS)}, not {self.kind!r}"
            )
        if self.kind == "pencil" and self.sectors is not None:
            raise InputError(
                "a pencil of meridian planes has no sectors to count: give one or the other"
            )
        if self.kind == "chain" and (self.sectors is not None or self.centre is not None):
            raise InputError(
                "sectors around several singular vertices are chosen for each: a number of "
                "sectors or one singularity goes with one singular vertex"
            )
        if self.only_if_needed and (
            self.centre is not None
            or self.centres is not None
            or self.sectors is not None
            or self.kind != "auto"
        ):
            raise InputError(
                "a singular vertex, a number of sectors or a pencil asks for sectors: they "
                "cannot be taken only where no single family fits"
            )
        if self.centres is not None:
            cs = np.asarray(self.centres, dtype=np.float64)
            if cs.ndim != 2 or cs.shape[1] != 2 or cs.shape[0] < 2 or not np.isfinite(cs).all():
                raise InputError("several singularities must be two or more finite points X Y")
            if cs.shape[0] > 3:
                raise InputError(f"at most 3 singularities, got {cs.shape[0]}")
            if self.centre is not None:
                raise InputError("give one singularity or a chain of them, not both")
            if self.sectors is not None or self.kind not in ("auto", "chain"):
                raise InputError(
                    "with several singularities the sectors around each are chosen: --sectors "
                    "and a pencil go with one singularity"
                )
            if (np.linalg.norm(np.diff(cs, axis=0), axis=1) <= 0).any():
                raise InputError("two singularities in a row are at one point")
        if self.centre is not None:
            c = np.asarray(self.centre, dtype=np.float64)
            if c.shape != (2,) or not np.isfinite(c).all():
                raise InputError("the singularity must be one finite point X Y in plan")
        for name, value, low, high in (
            ("sectors", self.sectors, 3, MAX_SECTORS),
            ("pieces", self.pieces, 1, 50),
        ):
            if value is None:
                continue
            if not isinstance(value, numbers.Integral) or isinstance(value, bool):
                raise InputError(f"{name} must be a whole number, got {value!r}")
            if not low <= value <= high:
                raise InputError(f"{name} must lie in [{low}, {high}], got {value}")


@dataclass(frozen=True, eq=False)
class SectorLayout:
    """A centre and the rays that split the plan into sectors (see the module notes).

    ``worst_alpha`` is each sector's quality α_q (radians): the angle between its planes'
    sections and their conjugate directions that all but :data:`QUANTILE` of its area keeps,
    reached at ``worst_location``; ``smallest_alpha`` the smallest over it; ``mismatch`` the
    mean angle the free family must turn from its starting direction to be conjugate.
    """

    centre: np.ndarray  # (2,)
    angles: np.ndarray  # (n,) increasing, in [a_0, a_0 + 2π)
    worst_alpha: np.ndarray  # (n,) the quality α_q
    smallest_alpha: np.ndarray  # (n,)
    mismatch: np.ndarray  # (n,) radians
    worst_location: np.ndarray  # (n, 3)
    # "sectors": parallel planes in each sector; "pencil": the meridian planes through the
    # vertical axis at the centre (one quality for all of them, arrays of length 1)
    kind: str = "sectors"

    @classmethod
    def of_rays(cls, centre, angles, kind: str = "sectors") -> SectorLayout:
        """A layout from its centre, rays and kind alone (as a project saves it), its
        quality unknown (NaN): enough for its grid's plane constraints and its picture."""
        c = np.asarray(centre, dtype=np.float64).reshape(-1)
        a = np.asarray(angles, dtype=np.float64).reshape(-1)
        if c.shape != (2,) or not np.isfinite(c).all():
            raise InputError("a sector layout's centre must be one finite point X Y in plan")
        if kind not in ("sectors", "pencil"):
            raise InputError(f"a sector layout is 'sectors' or 'pencil', not {kind!r}")
        if not (3 <= a.size <= MAX_PENCIL_RAYS and np.isfinite(a).all()):
            raise InputError(
                f"a sector layout has 3 to {MAX_PENCIL_RAYS} finite ray angles, got {a.size}"
            )
        if not (np.all(np.diff(a) > 0) and a[-1] - a[0] < 2.0 * np.pi):
            raise InputError("a sector layout's ray angles must increase within one turn")
        m = 1 if kind == "pencil" else a.size
        nan = np.full(m, np.nan)
        return cls(c, a, nan, nan.copy(), nan.copy(), np.full((m, 3), np.nan), kind=kind)

    @property
    def valence(self) -> int:
        return int(self.angles.size)

    @property
    def directions(self) -> np.ndarray:
        """(n, 2) unit plan directions of the rays."""
        return np.column_stack([np.cos(self.angles), np.sin(self.angles)])

    def planar_angle(self, k: int) -> float:
        """The plan direction of sector ``k``'s planes (that of ray ``k+1``), radians."""
        return float(self.angles[(k + 1) % self.valence])

    def sector_of_piece(self, index: int, stride: int) -> int:
        """The sector of the planar piece with U index ``index`` of the grid (:func:`fan_mesh`
        numbers sector k's pieces from k · stride)."""
        return min(int(index) // max(int(stride), 1), self.valence - 1)

    def piece_angle(self, index: int, stride: int) -> float:
        """The plan direction of the planar piece with U index ``index`` of the grid: that of
        its sector's planes, or of the meridian ``index`` of a pencil."""
        if self.kind == "pencil":
            return float(self.angles[index % self.valence])
        return self.planar_angle(self.sector_of_piece(index, stride))

    def describe(self) -> str:
        c = self.centre
        if self.kind == "pencil":
            return (
                f"a pencil of {self.valence // 2} meridian planes through ({c[0]:.4g}, {c[1]:.4g})"
            )
        return f"{self.valence} sectors around ({c[0]:.4g}, {c[1]:.4g})"

    def as_dict(self) -> dict:
        n = self.valence
        a = np.degrees(self.angles)
        if self.kind == "pencil":
            return {
                "kind": "pencil",
                "centre": self.centre.tolist(),
                "valence": n,
                "meridian_planes": n // 2,
                "alpha_quality_deg": float(np.degrees(self.worst_alpha[0])),
                "alpha_smallest_deg": float(np.degrees(self.smallest_alpha[0])),
                "mismatch_deg": float(np.degrees(self.mismatch[0])),
                "worst_location": self.worst_location[0].tolist(),
            }
        return {
            "kind": "sectors",
            "centre": self.centre.tolist(),
            "valence": n,
            "rays_deg": a.tolist(),
            "sectors": [
                {
                    "from_deg": float(a[k]),
                    "to_deg": float(a[k] + np.degrees(_widths(self.angles)[k])),
                    "planes_deg": float(np.degrees(self.planar_angle(k)) % 180.0),
                    "alpha_quality_deg": float(np.degrees(self.worst_alpha[k])),
                    "alpha_smallest_deg": float(np.degrees(self.smallest_alpha[k])),
                    "mismatch_deg": float(np.degrees(self.mismatch[k])),
                    "worst_location": self.worst_location[k].tolist(),
                }
                for k in range(n)
            ],
        }


def _widths(angles: np.ndarray) -> np.ndarray:
    return np.diff(np.r_[angles, angles[0] + 2 * np.pi])


class AlphaTable:
    """Per face of the surface, the conjugate angle α of the vertical plane section of every
    direction (one per degree): the data behind every layout's quality."""

    def __init__(self, surface: TriangleSurface, curvature: SurfaceCurvature):
        if len(curvature) != surface.n_faces:
            raise InputError(
                f"the curvature has {len(curvature)} faces, the surface {surface.n_faces}"
            )
        self.points = np.asarray(curvature.points, dtype=np.float64)
        beta = np.pi * np.arange(_DIRECTIONS) / _DIRECTIONS
        # the quality map's α (Sec. 2.2.1) of the vertical planes of every direction
        table = face_alpha(curvature, vertical_normal(beta)).T
        # a face parallel to its plane has no section: it does not limit the sector
        self.table = np.where(np.isfinite(table), table, np.pi / 2)
        self.areas = np.asarray(surface.face_areas, dtype=np.float64)
        # the plan direction (mod π) of the direction conjugate to each plane section
        normals = np.asarray(curvature.normals, dtype=np.float64)
        conj = np.zeros_like(table)
        for b, nrm in enumerate(vertical_normal(beta)):  # 180 vectorised passes
            t1 = np.cross(normals, nrm)
            bad = ~(np.linalg.norm(t1, axis=1) > 1e-9)
            t1[bad] = np.cross(normals[bad], [1.0, 0.0, 0.0])  # a vertical face: any tangent
            t2 = conjugate_directions(curvature.second_form, normals, t1)
            conj[:, b] = np.arctan2(t2[:, 1], t2[:, 0])
        self.conjugate = conj

    def column(self, angles: np.ndarray) -> np.ndarray:
        """Table columns of plan directions (radians, any turn)."""
        return np.mod(np.rint(np.degrees(angles)).astype(np.int64), 180)


def _sector_of(points_xy: np.ndarray, centre: np.ndarray, angles: np.ndarray) -> np.ndarray:
    phi = np.arctan2(points_xy[:, 1] - centre[1], points_xy[:, 0] - centre[0])
    phi = np.mod(phi - angles[0], 2 * np.pi)
    return np.searchsorted(np.mod(angles - angles[0], 2 * np.pi), phi, side="right") - 1


def score_regions(
    table: AlphaTable,
    sector: np.ndarray,
    planes: np.ndarray,
    free: np.ndarray,
    near: np.ndarray,
    *,
    count: int | None = None,
):
    """Per sector: its quality α_q (radians), the angle that all but :data:`QUANTILE` of the
    sector's area keeps (spots of a small bump, whose parabolic rim turns through every
    direction, do not decide a sector); the face where α_q is reached; its smallest α; and its
    mismatch, the mean angle in plan between its grid's second direction ``free`` and the
    direction conjugate to its planes (plan direction ``planes``), which the optimiser must
    bend the grid through.  Faces ``near`` a centre, where sectors meet, do not count; a face
    with ``sector`` −1 lies in none.  With ``count`` (the number of sectors), ``planes`` and
    ``free`` are given per face instead (a pencil's planes turn across its sector)."""
    n = planes.size if count is None else int(count)
    inside = sector >= 0
    sector = np.where(inside, sector, 0)
    near = near | ~inside
    rows = np.arange(sector.size)
    face_cols = table.column(planes)[sector] if count is None else table.column(planes)
    face_free = free[sector] if count is None else free
    alpha = table.table[rows, face_cols]
    turn = np.mod(table.conjugate[rows, face_cols] - face_free, np.pi)
    turn = np.minimum(turn, np.pi - turn)
    keep = ~near
    alpha, sec, idx, turn = alpha[keep], sector[keep], np.flatnonzero(keep), turn[keep]
    w = table.areas[keep]
    total = np.bincount(sec, weights=w, minlength=n)
    mismatch = np.bincount(sec, weights=w * turn, minlength=n) / np.maximum(total, 1e-300)
    order = np.lexsort((alpha, sec))
    sec_o, w_o = sec[order], w[order]
    start = np.searchsorted(sec_o, np.arange(n))
    stop = np.searchsorted(sec_o, np.arange(n), side="right")
    before = np.r_[0.0, np.cumsum(w_o)]
    quality = np.full(n, np.pi / 2)
    smallest = np.full(n, np.pi / 2)
    where = np.zeros(n, np.int64)
    for k in np.flatnonzero(stop > start):
        s0, s1 = start[k], stop[k]
        j = min(
            int(np.searchsorted(before[s0 + 1 : s1 + 1], before[s0] + QUANTILE * total[k])) + s0,
            s1 - 1,
        )
        quality[k] = alpha[order[j]]
        smallest[k] = alpha[order[s0]]
        where[k] = idx[order[j]]
    return quality, where, smallest, mismatch


def layout_quality(
    surface: TriangleSurface,
    curvature: SurfaceCurvature,
    centre,
    angles,
    *,
    table: AlphaTable | None = None,
    skip_radius: float = 0.0,
) -> SectorLayout:
    """The :class:`SectorLayout` of given rays about ``centre`` with each sector's quality."""
    table = table if table is not None else AlphaTable(surface, curvature)
    c = np.asarray(centre, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    order = np.argsort(np.mod(a - a[0], 2 * np.pi))
    a = a[0] + np.mod(a[order] - a[0], 2 * np.pi)
    sector = _sector_of(table.points[:, :2], c, a)
    near = np.linalg.norm(table.points[:, :2] - c, axis=1) < skip_radius
    quality, where, smallest, mismatch = score_regions(table, sector, np.roll(a, -1), a, near)
    return SectorLayout(
        centre=c,
        angles=a,
        worst_alpha=quality,
        smallest_alpha=smallest,
        mismatch=mismatch,
        worst_location=table.points[where],
    )


def pencil_quality(
    surface: TriangleSurface,
    curvature: SurfaceCurvature,
    centre,
    rays: int,
    *,
    table: AlphaTable | None = None,
    skip_radius: float = 0.0,
) -> SectorLayout:
    """The pencil of ``rays`` // 2 meridian planes through the vertical axis at ``centre``
    (paper Fig. 5(b)), judged as a sector is: the plane through each face is the radial one,
    and its second direction is the ring's."""
    table = table if table is not None else AlphaTable(surface, curvature)
    c = np.asarray(centre, dtype=np.float64)
    d = table.points[:, :2] - c
    beta = np.arctan2(d[:, 1], d[:, 0])
    keep = np.linalg.norm(d, axis=1) >= skip_radius
    rows = np.flatnonzero(keep)
    cols = table.column(beta[rows])
    alpha = table.table[rows, cols]
    turn = np.mod(table.conjugate[rows, cols] - beta[rows] - np.pi / 2, np.pi)
    turn = np.minimum(turn, np.pi - turn)
    w = table.areas[rows]
    order = np.argsort(alpha)
    j = min(int(np.searchsorted(np.cumsum(w[order]), QUANTILE * w.sum())), order.size - 1)
    n = 4 * max(int(rays) // 4, 2)
    return SectorLayout(
        centre=c,
        angles=2 * np.pi * np.arange(n) / n,
        worst_alpha=np.array([alpha[order[j]]]),
        smallest_alpha=np.array([alpha[order[0]]]),
        mismatch=np.array([float((w * turn).sum() / w.sum())]),
        worst_location=table.points[rows[order[j]]][None],
        kind="pencil",
    )


def rim_gap(surface: TriangleSurface, h: float):
    """A function of plan points ``(k, 2)``: their distance in plan from the design's boundary
    curves (infinite where it has none), its segments split at ``h``."""
    from solver.core.curves import SegmentSet

    v = surface.vertices
    loops = surface.boundary_loops
    if not loops:
        return lambda p: np.full(np.asarray(p).reshape(-1, 2).shape[0], np.inf)
    a = np.concatenate([v[lp] for lp in loops])
    b = np.concatenate([v[np.roll(lp, -1)] for lp in loops])
    rim = SegmentSet(a, b, max_length=h, plan=True)

    def gap(p) -> np.ndarray:
        p = np.asarray(p, np.float64).reshape(-1, 2)
        return rim.closest(np.column_stack([p, np.zeros(p.shape[0])]))[0]

    return gap


def umbilic_spread(curvature: SurfaceCurvature) -> np.ndarray:
    """Per face, how far from umbilic (or flat) it is: |k1 − k2| over the largest |k|."""
    k1, k2 = np.asarray(curvature.k1), np.asarray(curvature.k2)
    return np.abs(k1 - k2) / max(float(np.abs(np.r_[k1, k2]).max()), 1e-300)


def _centre_candidates(
    surface: TriangleSurface, curvature: SurfaceCurvature, h: float
) -> list[np.ndarray]:
    """The plan's area centroid and the interior's most umbilic (or flat) point, those at least
    :data:`CENTRE_CLEARANCE` edge lengths ``h`` from the design's boundary (in plan)."""
    xy = np.asarray(curvature.points)[:, :2]
    w = np.asarray(surface.face_areas)
    centroid = (xy * w[:, None]).sum(axis=0) / w.sum()
    radius = np.sqrt(w.sum() / np.pi)
    gap = rim_gap(surface, h)

    def clear(p: np.ndarray) -> np.ndarray:
        return gap(p) >= CENTRE_CLEARANCE * h

    out = [centroid] if clear(centroid[None])[0] else []
    interior = (np.linalg.norm(xy - centroid, axis=1) < 0.35 * radius) & clear(xy)
    if interior.any():
        spread = umbilic_spread(curvature)
        i = np.flatnonzero(interior)[np.argmin(spread[interior])]
        if not out or np.linalg.norm(xy[i] - centroid) > 1e-6 * radius:
            out.append(xy[i].copy())
    return out


def better_layout(a, b) -> bool:
    """Layouts whose sectors all keep α_q above :data:`MIN_QUALITY_DEG` first, then the one
    whose worst sector needs the grid bent least (a :class:`SectorLayout`, or any layout with
    its ``worst_alpha`` and ``mismatch`` per region; ``b`` may be None)."""
    if b is None:
        return True
    floor = np.radians(MIN_QUALITY_DEG)
    oka, okb = bool(a.worst_alpha.min() >= floor), bool(b.worst_alpha.min() >= floor)
    if oka != okb:
        return oka
    if not oka:
        return float(a.worst_alpha.min()) > float(b.worst_alpha.min())
    return float(a.mismatch.max()) < float(b.mismatch.max()) - 1e-12


def rank_layouts(
    surface: TriangleSurface,
    curvature: SurfaceCurvature,
    spec: SectorSpec | None = None,
    *,
    edge_length: float,
    table: AlphaTable | None = None,
) -> list[SectorLayout]:
    """The layouts the spec allows, best first (by :func:`better_layout`): for each centre and
    valence the best rotation of uniform rays, then each ray moved on its own (within a third
    of its sectors) while the layout improves; and the pencil of meridian planes about each
    centre, whose rays are about ``edge_length`` apart at 0.6 of the design's radius.  Faces
    within an edge of the centre do not count."""
    spec = spec if spec is not None else SectorSpec()
    table = table if table is not None else AlphaTable(surface, curvature)
    centres = (
        [np.asarray(spec.centre, dtype=np.float64)]
        if spec.centre is not None
        else _centre_candidates(surface, curvature, float(edge_length))
    )
    h = float(edge_length)
    out: list[SectorLayout] = []
    if spec.kind != "sectors" and spec.sectors is None:
        out += [
            pencil_quality(
                surface, curvature, c, _pencil_rays(surface, c, h), table=table, skip_radius=h
            )
            for c in centres
        ]
    if spec.kind != "pencil":
        counts = (spec.sectors,) if spec.sectors is not None else SECTOR_COUNTS
        out += [_best_sectors(table, surface, curvature, c, n, h) for c in centres for n in counts]
    return sorted(out, key=cmp_to_key(_order))


def _order(a: SectorLayout, b: SectorLayout) -> int:
    return -1 if better_layout(a, b) else (1 if better_layout(b, a) else 0)


def _pencil_rays(surface: TriangleSurface, centre: np.ndarray, h: float) -> int:
    radius = float(np.linalg.norm(surface.vertices[:, :2] - centre, axis=1).max())
    n = 4 * int(np.ceil(2 * np.pi * 0.6 * radius / h / 4))
    return int(np.clip(n, 8, MAX_PENCIL_RAYS))  # a multiple of 4 (_polar_mesh)


def _best_sectors(table, surface, curvature, c, n: int, h: float) -> SectorLayout:
    skip_radius = h
    best: SectorLayout | None = None
    w = 2 * np.pi / n
    for r in np.arange(0.0, np.degrees(w), _ROTATION_STEP_DEG):
        lay = layout_quality(
            surface,
            curvature,
            c,
            np.radians(r) + w * np.arange(n),
            table=table,
            skip_radius=skip_radius,
        )
        if better_layout(lay, best):
            best = lay
    assert best is not None
    for _ in range(3):  # each ray on its own
        moved = False
        for k in range(best.valence):
            widths = _widths(best.angles)
            # ray k may move within a third of both its sectors, keeping them within bounds
            lo = -min(
                widths[k - 1] - np.radians(MIN_SECTOR_DEG),
                np.radians(MAX_SECTOR_DEG) - widths[k],
                widths[k - 1] / 3,
            )
            hi = min(
                widths[k] - np.radians(MIN_SECTOR_DEG),
                np.radians(MAX_SECTOR_DEG) - widths[k - 1],
                widths[k] / 3,
            )
            base = best.angles
            for step in np.radians(np.arange(np.degrees(lo), np.degrees(hi), 1.0)):
                a = base.copy()
                a[k] += step
                lay = layout_quality(
                    surface, curvature, best.centre, a, table=table, skip_radius=skip_radius
                )
                if better_layout(lay, best):
                    best, moved = lay, True
        if not moved:
            break
    return best


# -------------------------------------------------------------------------------- the mesh


def finish_grid(
    xy: np.ndarray,
    quads: np.ndarray,
    planar: list[tuple[np.ndarray, int]],
    free: list[tuple[np.ndarray, int, bool]],
    surface: TriangleSurface,
    *,
    near: np.ndarray,
    singular=(0,),
) -> QuadMesh:
    """The faces of a layout's grid whose corners are ``near`` (a mask: within reach of the
    centres) and over ``surface``'s plan, lifted onto it, with its lines cut to runs along the
    kept edges.

    ``planar``: (vertices, number) of the lines in planes (the runs of one line keep its
    number, so they share the plane); ``free``: (vertices, number, closed) of the others.
    ``singular``: the singular vertices, which must be kept.
    """
    from solver.pq.extension import plan_heights

    distance, heights = plan_heights(surface, xy)
    keep_v = np.asarray(near, bool).copy()
    keep_v &= distance <= 1e-9 * max(1.0, float(surface.bbox_diagonal))
    quads = quads[keep_v[quads].all(axis=1)]
    if quads.shape[0] == 0:
        raise InputError("no quad of the sector grid lies on the surface: the edge is too long")
    used = np.zeros(xy.shape[0], bool)
    used[quads] = True
    if not used[np.asarray(singular, np.int64)].all():
        raise InputError("a singular vertex is not on the surface")
    remap = -np.ones(xy.shape[0], np.int64)
    nv = int(used.sum())
    remap[used] = np.arange(nv)
    quads, xy, z = remap[quads], xy[used], heights[used]
    e_all = np.concatenate([quads[:, [0, 1]], quads[:, [1, 2]], quads[:, [2, 3]], quads[:, [3, 0]]])
    edge_keys = np.unique(
        np.minimum(e_all[:, 0], e_all[:, 1]) * nv + np.maximum(e_all[:, 0], e_all[:, 1])
    )

    def runs(line: np.ndarray, closed: bool = False) -> tuple[list[np.ndarray], bool]:
        """The runs of a line along kept edges; a closed line kept whole stays closed."""
        row = remap[line]
        if closed:
            row = np.r_[row, row[:1]]
        a, b = row[:-1], row[1:]
        key = np.minimum(a, b) * nv + np.maximum(a, b)
        pos = np.clip(np.searchsorted(edge_keys, key), 0, edge_keys.size - 1)
        ok = (a >= 0) & (b >= 0) & (edge_keys[pos] == key)
        if closed and ok.all():
            return [row[:-1].copy()], True
        d = np.diff(np.r_[0, ok.astype(np.int8), 0])
        return [
            row[s0 : s1 + 1].copy()
            for s0, s1 in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True)
        ], False

    u = [Polyline(r, False, number) for line, number in planar for r in runs(line)[0]]
    v: list[Polyline] = []
    for line, number, closed in free:
        pieces, whole = runs(line, closed)
        v += [Polyline(r, whole, number) for r in pieces]
    return QuadMesh(
        np.column_stack([xy, z]),
        quads,
        families=(PolylineFamily("U", tuple(u)), PolylineFamily("V", tuple(v))),
    )


def fan_mesh(
    layout: SectorLayout, edge_length: float, surface: TriangleSurface, *, reach: float
) -> tuple[QuadMesh, int]:
    """The grid of ``layout`` (module notes) with edge ``edge_length``: the faces whose
    corners lie within ``reach`` of the centre and over ``surface``'s plan, lifted onto it.

    Its U family holds the planar pieces (one index per plane), its V family the free
    pieces.  Returns the mesh and the stride of the U indices (see
    :meth:`SectorLayout.piece_angle`).
    """
    h = float(edge_length)
    if not (np.isfinite(h) and h > 0):
        raise InputError(f"the edge length must be a positive number, got {edge_length!r}")
    if layout.kind == "pencil":
        return _polar_mesh(layout, h, surface, reach=reach), 1
    n = layout.valence
    e = layout.directions
    c = layout.centre
    widths = _widths(layout.angles)
    if (widths >= np.pi - 1e-9).any():
        raise InputError("a sector spans half a turn or more: its rays cannot make a grid")
    # lines i = const reach `reach` in at most m steps across a sector of angle w
    m = int(np.ceil(reach / (h * np.sin(min(widths.min(), np.pi / 2))))) + 1
    if n * (m + 1) ** 2 > MAX_GRID_POINTS:
        raise InputError(
            f"an edge of {h:.3g} m makes {n * (m + 1) ** 2:,} grid points over the plan: "
            "choose a longer edge"
        )
    # vertex ids: 0 the centre, then ray r's point t (1..m), then each sector's interior
    ii, jj = np.meshgrid(np.arange(m + 1), np.arange(m + 1), indexing="ij")
    ids = np.zeros((n, m + 1, m + 1), np.int64)
    ray_id = 1 + np.arange(n)[:, None] * m + (np.arange(1, m + 1)[None, :] - 1)
    interior = (ii >= 1) & (jj >= 1)
    count = int(interior.sum())
    base = 1 + n * m
    points = [
        c[None, :],
        (c + h * np.arange(1, m + 1)[None, :, None] * e[:, None, :]).reshape(-1, 2),
    ]
    for k in range(n):
        nxt = (k + 1) % n
        ids[k, 1:, 0] = ray_id[k]  # j = 0: ray k
        ids[k, 0, 1:] = ray_id[nxt]  # i = 0: ray k+1
        ids[k][interior] = base + k * count + np.arange(count)
        points.append(c + h * (ii[interior][:, None] * e[k] + jj[interior][:, None] * e[nxt]))
    xy = np.concatenate(points)
    quads = np.concatenate(
        [
            np.stack(
                [ids[k, :-1, :-1], ids[k, 1:, :-1], ids[k, 1:, 1:], ids[k, :-1, 1:]], axis=-1
            ).reshape(-1, 4)
            for k in range(n)
        ]
    )
    # rows i = const of sector k lie in planes along e_{k+1} (row 0 is ray k+1); its columns
    # j >= 1 are the free lines along e_k
    planar = [(ids[k, i], k * (m + 1) + i) for k in range(n) for i in range(m + 1)]
    free = [(ids[k, :, j], k * m + j, False) for k in range(n) for j in range(1, m + 1)]
    mesh = finish_grid(
        xy, quads, planar, free, surface, near=np.linalg.norm(xy - c, axis=1) <= reach
    )
    return mesh, m + 1


def _polar_mesh(
    layout: SectorLayout, h: float, surface: TriangleSurface, *, reach: float
) -> QuadMesh:
    """The pencil's grid: rings ``h`` apart crossing the rays.  At the pole every other ray
    goes on to it, so that the faces there are quads too (the pole and three consecutive
    points of the first ring), and the pole has valence n/2.  The two opposite rays of a
    meridian plane are one polyline through the pole, or two pieces of one plane."""
    n = layout.valence
    if n % 4:
        raise InputError(f"a pencil needs a multiple of 4 rays, got {n}")
    c = layout.centre
    m = int(np.ceil(reach / h)) + 1
    if n * m > MAX_GRID_POINTS:
        raise InputError(f"an edge of {h:.3g} m makes {n * m:,} grid points: choose a longer edge")
    ids = 1 + np.arange(m)[:, None] * n + np.arange(n)[None, :]  # (ring i-1, ray k)
    r = h * np.arange(1, m + 1)
    xy = np.concatenate(
        [c[None, :], (c + r[:, None, None] * layout.directions[None, :, :]).reshape(-1, 2)]
    )
    nxt = np.roll(np.arange(n), -1)
    even = np.arange(0, n, 2)
    pole = np.column_stack(
        [np.zeros(even.size, np.int64), ids[0, even], ids[0, even + 1], ids[0, (even + 2) % n]]
    )
    rings = np.stack([ids[:-1], ids[1:], ids[1:, nxt], ids[:-1, nxt]], axis=-1).reshape(-1, 4)
    half = n // 2
    # an odd meridian has no edge to the pole: finish_grid cuts it there into two pieces
    planar = [(np.r_[ids[::-1, k + half], 0, ids[:, k]], k) for k in range(half)]
    free = [(ids[i], i, True) for i in range(m)]
    near = np.linalg.norm(xy - c, axis=1) <= reach
    return finish_grid(xy, np.concatenate([pole, rings]), planar, free, surface, near=near)


def piece_constraints(
    mesh: QuadMesh,
    layout: SectorLayout,
    stride: int,
    *,
    pieces: int = 1,
    orientation: str = "vertical",
) -> tuple[PlaneConstraint, ...]:
    """The plane constraints of the U pieces of a :func:`fan_mesh` (perhaps trimmed), each
    starting as the vertical plane of its sector's direction through its vertices: those with
    one index (a piece cut apart by a hole) share a plane; with ``pieces`` > 1 each run is cut
    into that many planar pieces of about equal length (fewer where it is short: each piece
    has 3 vertices at least), sharing their joint vertices."""
    groups: dict[int, list[np.ndarray]] = {}
    for pl in mesh.families[0].polylines:
        groups.setdefault(int(pl.index), []).append(np.asarray(pl.vertices, np.int64))
    out: list[PlaneConstraint] = []

    def constraint(vertices: np.ndarray, key: int) -> PlaneConstraint:
        normal = vertical_normal(layout.piece_angle(key, stride))
        return PlaneConstraint(
            vertices=vertices,
            orientation=orientation,
            normal=normal,
            offset=float(np.mean(mesh.vertices[vertices] @ normal)),
            family="U",
            index=key,
        )

    for key in sorted(groups):
        runs = groups[key]
        if pieces == 1:
            verts = np.unique(np.concatenate(runs))
            if verts.size >= 3:
                out.append(constraint(verts, key))
            continue
        for run in runs:
            if run.size < 3:
                continue
            # pieces of 3 vertices at least (fewer on a short run: a piece of two is no
            # constraint, and the run's vertical plane would be lost)
            k = max(1, min(pieces, (run.size - 1) // 2))
            b = np.round(np.linspace(0, run.size - 1, k + 1)).astype(int)
            for p0, p1 in zip(b[:-1], b[1:], strict=True):
                out.append(constraint(run[p0 : p1 + 1].copy(), key))
    return tuple(out)


def design_point(surface: TriangleSurface, xy=None) -> np.ndarray:
    """The design's point (``(3,)``) over the plan point ``xy`` (default: the mean of the
    design's vertices in plan); where that is over no part of the design, the design's vertex
    nearest to it in plan."""
    from solver.pq.extension import plan_heights

    v = np.asarray(surface.vertices, dtype=np.float64)
    p = v[:, :2].mean(axis=0) if xy is None else np.asarray(xy, np.float64).reshape(2)
    gap, z = plan_heights(surface, p[None])
    if gap[0] <= 1e-9 * max(1.0, float(surface.bbox_diagonal)):
        return np.r_[p, z[0]]
    return v[int(np.argmin(np.linalg.norm(v[:, :2] - p, axis=1)))].copy()


def ray_polylines(
    surface: TriangleSurface, layout: SectorLayout, *, samples: int = 80
) -> list[np.ndarray]:
    """The layout's rays drawn on the design: for each ray, the points of the design over it
    from the centre to where its plan leaves the design's top view (``(k, 3)`` arrays)."""
    from solver.pq.extension import plan_heights

    xy = np.asarray(surface.vertices, dtype=np.float64)[:, :2]
    c = layout.centre
    reach = float(np.linalg.norm(xy - c, axis=1).max())
    t = np.linspace(0.0, reach, samples)
    pts = c + t[None, :, None] * layout.directions[:, None, :]  # (n, samples, 2)
    gap, z = plan_heights(surface, pts.reshape(-1, 2))
    tol = 1e-3 * max(reach, 1e-12)
    inside = (gap <= tol).reshape(pts.shape[:2])
    z = z.reshape(pts.shape[:2])
    out = []
    for k in range(layout.valence):
        # from the centre to the first sample off the design
        off = np.flatnonzero(~inside[k])
        stop = int(off[0]) if off.size else samples
        if stop >= 2:
            out.append(np.column_stack([pts[k, :stop], z[k, :stop]]))
    return out


def sector_report(layout: SectorLayout, stride: int, result, *, reason: str = "") -> dict:
    """The report's ``sectors`` entry: the layout, its singular vertices (interior vertices of
    valence other than 4: position and valence), and the planar pieces of each sector."""
    # a pencil's pole has valence n / 2 (4 with 8 rays; the vertices where its other rays
    # start, valence 3, are listed too)
    expected = layout.valence // 2 if layout.kind == "pencil" else layout.valence
    out = layout.as_dict()
    return layout_report(
        out,
        result,
        [(layout.centre, expected)],
        reason=reason,
        entries=out["sectors"] if layout.kind == "sectors" else None,
        region_of=lambda j: layout.sector_of_piece(j, stride),
    )
