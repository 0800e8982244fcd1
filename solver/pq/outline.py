"""The design's boundary in plan and in space: what a trimmed P+PQ mesh ends on (Sec. 2.2.1–2.2.2).

The paper places its vertical planes "boundary to boundary"; a roof's mesh has to reach its
walls.  For vertical planes the plan (the top view) is where the cutting happens, so the
design must be a height field over its plan: :func:`design_outline` checks that (no folds in
the top view) and returns the :class:`Outline`: the boundary loops oriented with the design on
their left in plan (the outer loop counter-clockwise, holes clockwise), their corners, and
closest-point queries on them (:class:`SegmentSet`) in plan and in space.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from solver.core.curves import SegmentSet, points_inside
from solver.core.errors import InputError
from solver.core.surface import TriangleSurface

__all__ = [
    "CORNER_DEG",
    "Outline",
    "OutlineError",
    "SegmentSet",
    "design_outline",
    "points_inside",
    "signed_area",
]

# a boundary that turns by more than this within a quarter of an edge length is a corner of the
# plan (a rectangle's 90°, an L's re-entrant corner); jitter and scan noise turn far less there
CORNER_DEG = 25.0
# a top view whose folded (back-facing) triangles cover more than this fraction of the plan area
# is not a height field over its plan
MAX_FOLDED_FRACTION = 1e-3


class OutlineError(InputError):
    """The design has no usable outline in plan (not a height field over its plan)."""


def signed_area(xy: np.ndarray) -> float:
    """The signed area of a closed plan polygon ``xy`` (k, 2): positive counter-clockwise."""
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _turns(xy: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(turning angle at each vertex of a closed plan loop, measured between the points
    ``reach`` before and after it along the loop; arc length of each vertex; loop length)."""
    k = xy.shape[0]
    seg = np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1)
    total = float(seg.sum())
    s = np.concatenate([[0.0], np.cumsum(seg)])
    reach = min(reach, 0.2 * total)

    def at(arc):  # points on the loop at arc lengths (wrapped)
        arc = np.mod(arc, total)
        i = np.clip(np.searchsorted(s, arc, side="right") - 1, 0, k - 1)
        t = (arc - s[i]) / np.maximum(seg[i], 1e-300)
        return xy[i] + t[:, None] * (xy[(i + 1) % k] - xy[i])

    before = xy - at(s[:-1] - reach)
    after = at(s[:-1] + reach) - xy
    cross = before[:, 0] * after[:, 1] - before[:, 1] * after[:, 0]
    dot = (before * after).sum(axis=1)
    return np.abs(np.arctan2(cross, dot)), s[:-1], total


def _corners(loop: np.ndarray, reach: float, corner_deg: float) -> np.ndarray:
    """Indices of a closed plan loop's corners: where its direction turns by more than
    ``corner_deg`` both within ``reach`` and within four times that (a corner of the plan
    turns at every scale, a jag of a ragged outline only at its own), local maxima only."""
    xy = loop[:, :2]
    k = xy.shape[0]
    if k < 3:
        return np.zeros(0, np.int64)
    turn, s, total = _turns(xy, reach)
    wide, _, _ = _turns(xy, 4.0 * reach)
    reach = min(reach, 0.2 * total)
    big = (turn > np.radians(corner_deg)) & (wide > np.radians(corner_deg))
    order = np.argsort(-turn, kind="stable")
    out: list[int] = []
    for i in order:
        if turn[i] <= np.radians(corner_deg):
            break
        if not big[i]:
            continue
        # the vertices next to a corner turn too (they see it within their reach): a corner
        # turns the most within its reach, and no other corner lies within half of it
        dist = np.abs(s - s[i])
        dist = np.minimum(dist, total - dist)
        if (turn[dist < 0.99 * reach] > turn[i] + 1e-12).any():
            continue
        gap = dist[out] if out else np.zeros(0)
        if (gap < 0.5 * reach).any():
            continue
        out.append(int(i))
    return np.sort(np.asarray(out, np.int64))


@dataclass(frozen=True, eq=False)
class Outline:
    """A design's boundary loops in space, oriented with the design on their left in plan.

    ``loops[outer]`` is the outer boundary (counter-clockwise in plan), the others are holes
    (clockwise); ``corners[k]`` indexes the corners of loop ``k``.
    """

    loops: tuple[np.ndarray, ...]
    outer: int
    corners: tuple[np.ndarray, ...]
    plan_area: float
    diagonal: float

    @cached_property
    def segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(start (s, 3), end (s, 3), loop of each segment, index of its start in the loop)."""
        a = np.concatenate(self.loops)
        b = np.concatenate([np.roll(lp, -1, axis=0) for lp in self.loops])
        loop = np.concatenate([np.full(len(lp), k, np.int64) for k, lp in enumerate(self.loops)])
        index = np.concatenate([np.arange(len(lp), dtype=np.int64) for lp in self.loops])
        return a, b, loop, index

    @cached_property
    def loop_lengths(self) -> np.ndarray:
        return np.array(
            [np.linalg.norm(np.roll(lp, -1, axis=0) - lp, axis=1).sum() for lp in self.loops]
        )

    def segment_set(self, *, max_length: float, plan: bool) -> SegmentSet:
        a, b, _, _ = self.segments
        return SegmentSet(a, b, max_length=max_length, plan=plan)

    def inside(self, points) -> np.ndarray:
        """Whether plan points lie in the design (inside the outer loop, outside the holes)."""
        return points_inside(np.asarray(points)[..., :2], self.loops)

    def onto(self, points, *, normals=None, offsets=None, reach: float) -> np.ndarray:
        """Points moved onto the outline: where a point has a plane (``normals[k] · x =
        offsets[k]``, NaN normal for none) onto the outline's crossing with that plane nearest
        to it (within ``reach`` in plan: the end of a planar polyline stays in its plane),
        else onto its closest point in plan; the height is the outline's there."""
        p = np.asarray(points, np.float64).reshape(-1, 3)
        a, b, _, _ = self.segments
        _, cp, _, _ = self.segment_set(max_length=self.diagonal / 200, plan=True).closest(p)
        out = cp.copy()
        if normals is None:
            return out
        nrm = np.asarray(normals, np.float64).reshape(-1, 3)
        off = np.asarray(offsets, np.float64).reshape(-1)
        for k in np.flatnonzero(np.isfinite(nrm).all(axis=1)):
            sa, sb = a @ nrm[k] - off[k], b @ nrm[k] - off[k]
            hit = np.flatnonzero((sa * sb <= 0) & (sa != sb))
            if hit.size == 0:
                continue
            t = sa[hit] / (sa[hit] - sb[hit])
            x = a[hit] + t[:, None] * (b[hit] - a[hit])
            d = np.linalg.norm(x[:, :2] - p[k, :2], axis=1)
            j = int(np.argmin(d))
            if d[j] <= reach:
                out[k] = x[j]
        return out

    def corner_points(self) -> np.ndarray:
        """(c, 3) the corners of every loop."""
        pts = [lp[c] for lp, c in zip(self.loops, self.corners, strict=True) if c.size]
        return np.concatenate(pts) if pts else np.zeros((0, 3))


def design_outline(
    surface: TriangleSurface, *, edge_length: float, corner_deg: float = CORNER_DEG
) -> Outline:
    """The outline of a design that is a height field over its plan.

    Raises
    ------
    OutlineError
        When the top view folds over (triangles facing the other way cover more than
        :data:`MAX_FOLDED_FRACTION` of the plan), naming where.
    """
    v = np.asarray(surface.vertices)
    f = np.asarray(surface.faces)
    e1 = v[f[:, 1], :2] - v[f[:, 0], :2]
    e2 = v[f[:, 2], :2] - v[f[:, 0], :2]
    plan = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    sign = 1.0 if plan.sum() >= 0 else -1.0
    total = float(np.abs(plan).sum())
    folded = sign * plan < 0
    folded_area = float(np.abs(plan[folded]).sum())
    if total <= 0 or folded_area > MAX_FOLDED_FRACTION * total:
        where = ""
        if folded.any():
            k = int(np.argmax(np.where(folded, np.abs(plan), -1.0)))
            c = v[f[k]].mean(axis=0)
            where = f", for example at ({c[0]:.4g}, {c[1]:.4g}, {c[2]:.4g})"
        raise OutlineError(
            f"{surface.name}: the surface is not a height field over its plan (its top view "
            f"folds over on {100 * folded_area / max(total, 1e-300):.2g} % of the area{where}), "
            "so it cannot be trimmed to its boundary by vertical planes"
        )
    loops = []
    for lp in surface.boundary_loops:
        pts = v[lp]
        if sign < 0:
            pts = pts[::-1]
        loops.append(np.ascontiguousarray(pts))
    areas = np.array([signed_area(lp[:, :2]) for lp in loops])
    outer = int(np.argmax(areas))
    # the turn is measured over a quarter of an edge length, or two boundary segments where the
    # design's own boundary is coarser (a staircase of triangles is not a row of corners)
    seg = np.concatenate([np.linalg.norm(np.roll(lp, -1, axis=0) - lp, axis=1) for lp in loops])
    reach = max(0.25 * float(edge_length), 2.0 * float(np.median(seg)))
    corners = tuple(_corners(lp, reach, corner_deg) for lp in loops)
    return Outline(
        loops=tuple(loops),
        outer=outer,
        corners=corners,
        plan_area=float(sign * plan.sum()),
        diagonal=float(surface.bbox_diagonal),
    )
