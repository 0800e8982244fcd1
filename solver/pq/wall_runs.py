"""Grid lines that run along a straight wall for a while, found before a mesh is cut.

A grid line that runs beside a straight side of the plan, within the snapping distance of it
for two or more of its vertices, has those vertices snapped onto the side.  Its plane must
then hold the side's line, and every other vertex of the line is pulled onto that line in
plan, so the faces between the line and the wall stand vertically once optimised (no area in
plan) unless the line is the wall's own, from one end of the side to the other:

- a line that leaves the side into the design before the side ends (it touched, grazed or
  crossed the wall, over at most :data:`LONGEST_RUN` vertices) keeps one of those vertices
  on the wall, its vertex inside the design closest to the wall, and the others where they
  were, inside or outside (seen on a courtyard whose wall a U line passed within 7 mm of at
  the courtyard's corner and 7 cm of further along);
- a line that is the wall's own but whose next vertex, past a corner of the plan that turns
  into the design (a courtyard's corner), steps past that corner takes the corner: that
  vertex moves onto it (else the line's edge passes the corner and the triangle between
  them stands vertically).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.pq.outline import Outline

__all__ = ["WallRuns", "plan_sides", "wall_runs"]

STRAIGHT = 0.01  # a side bowing less than this many edge lengths off its chord is straight
# a run left beside the wall has at most this many vertices (a line touching or grazing the
# wall over one or two edges); a longer one follows the wall for a stretch, and its vertices
# left beside it made a strip of slivers that turned over in plan once optimised (measured on
# the L vault at 24 planes, a run of 5: two faces turned over, its cut refused; kept on the
# wall it has no face turned over and none standing vertically)
LONGEST_RUN = 3


def plan_sides(
    outline: Outline, h: float
) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray], np.ndarray]:
    """Per loop of ``outline``: its corners in their order along the loop (indices into
    ``outline.corner_points()``) and their plan arc positions, which sides (corner k to corner
    k + 1 in that order) are straight within ``STRAIGHT`` edge lengths ``h``, and the loops'
    plan lengths."""
    order, arcs, straight, totals = [], [], [], []
    first = 0
    for lp, c in zip(outline.loops, outline.corners, strict=True):
        xy = lp[:, :2]
        s = np.cumsum(np.r_[0.0, np.linalg.norm(np.diff(xy, axis=0), axis=1)])
        totals.append(s[-1] + float(np.linalg.norm(xy[0] - xy[-1])))
        c = np.asarray(c, np.int64)
        along = np.argsort(c, kind="stable")
        order.append(first + along)
        first += c.size
        c = c[along]
        arcs.append(s[c])
        ok = np.zeros(c.size, bool)
        for k in range(c.size):
            a, b = c[k], c[(k + 1) % c.size]
            idx = np.arange(a, b + 1) if b > a else np.r_[np.arange(a, len(xy)), np.arange(b + 1)]
            p, q = xy[a], xy[b]
            d = q - p
            length = float(np.hypot(*d))
            if length <= 0.0:
                continue
            off = np.abs((xy[idx] - p) @ np.array([-d[1], d[0]])) / length
            ok[k] = bool(off.max() <= STRAIGHT * h)
        straight.append(ok)
    return order, arcs, straight, np.array(totals)


def _side(arcs: np.ndarray, s: float) -> int:
    """The side (corner k to k + 1) that arc position ``s`` lies on."""
    return int((np.searchsorted(arcs, s, side="right") - 1) % arcs.size)


@dataclass(frozen=True)
class WallRuns:
    """What :func:`wall_runs` found: snapped vertices to leave where they were, and vertices
    to move onto a corner (``to_corner`` vertex, ``corner`` its index in the outline's
    corner points)."""

    leave: np.ndarray
    to_corner: np.ndarray
    corner: np.ndarray


def wall_runs(
    polylines,
    outline: Outline,
    h: float,
    *,
    xy: np.ndarray,
    snapped: np.ndarray,
    snap_distance: np.ndarray,
    is_corner: np.ndarray,
    corner_taken: np.ndarray,
    arc_loop: np.ndarray,
    arc_pos: np.ndarray,
    was_inside: np.ndarray,
    near_loop: np.ndarray,
    near_arc: np.ndarray,
    margin: float,
) -> WallRuns:
    """Runs of two or more consecutive vertices of one grid line snapped onto one straight
    side (see the module notes).

    Where the line's vertex next to a run lies beside the side inside the design (its closest
    boundary point more than ``margin`` from the side's ends, not snapped), the run keeps, of
    its vertices that were inside the design, the one closest to the side (and its corners);
    the others go back where they were, inside (beside the wall) or outside (cut off: the
    line crosses the wall at a small angle there, and its one point on the wall is its first
    vertex inside; keeping the one closest to the wall, outside, left the next one 0.1 m
    beside it and stalled a rectangle's vault at 1e-4, which converges so).  Otherwise, where
    that vertex lies inside the design within half an edge of one of the side's corners that
    no vertex was snapped onto (``corner_taken``, per corner point), it moves onto that
    corner.

    ``xy`` are the vertices in plan and ``was_inside`` where they were before any was
    snapped; ``is_corner`` marks the vertices snapped onto a corner (on both its sides),
    ``arc_loop``/``arc_pos`` where a snapped vertex lies on the outline,
    ``near_loop``/``near_arc`` where every vertex's closest boundary point lies."""
    order, arcs, straight, totals = plan_sides(outline, h)
    corner_pts = outline.corner_points()[:, :2]
    taken = corner_taken.copy()

    def sides_of(i: int) -> set[tuple[int, int]]:
        k = int(arc_loop[i])
        if k < 0 or arcs[k].size == 0:
            return set()
        j = _side(arcs[k], float(arc_pos[i]))
        out = {(k, j), (k, (j - 1) % arcs[k].size)} if is_corner[i] else {(k, j)}
        return {s for s in out if straight[s[0]][s[1]]}

    def beside(i: int, side: tuple[int, int]) -> bool:
        k, j = side
        if snapped[i] or near_loop[i] != k:
            return False
        a = arcs[k]
        total = float(totals[k])
        s, lo, hi = float(near_arc[i]), float(a[j]), float(a[(j + 1) % a.size])
        along = (s - lo) % total
        length = (hi - lo) % total or total
        return margin < along < length - margin

    leave: list[int] = []
    moved: list[int] = []
    onto: list[int] = []
    for pl in polylines:
        vs = np.asarray(pl.vertices, np.int64)
        hits = [sides_of(int(i)) if snapped[i] else set() for i in vs]
        for side in set().union(*hits) if hits else set():
            on = np.array([side in s for s in hits])
            edges = np.flatnonzero(np.diff(np.r_[0, on.astype(int), 0]))
            for a, b in zip(edges[::2], edges[1::2], strict=True):  # runs vs[a:b]
                if b - a < 2:
                    continue
                run = vs[a:b]
                ends = [j for j in (a - 1, b) if 0 <= j < vs.size]
                off = [int(vs[j]) for j in ends if beside(int(vs[j]), side)]
                inner = run[was_inside[run]]
                if run.size <= LONGEST_RUN and inner.size and any(was_inside[j] for j in off):
                    keep = inner[int(np.argmin(snap_distance[inner]))]
                    leave.extend(int(i) for i in run if i != keep and not is_corner[i])
                    continue
                for j in ends:
                    i = int(vs[j])
                    if snapped[i] or not was_inside[i] or i in moved:
                        continue
                    loop, first = side  # the side's two corners
                    c = order[loop][[first, (first + 1) % order[loop].size]]
                    d = np.linalg.norm(corner_pts[c] - xy[i], axis=1)
                    q = int(c[int(np.argmin(d))])
                    if d.min() < 0.5 * h and not taken[q]:
                        taken[q] = True
                        moved.append(i)
                        onto.append(q)
    return WallRuns(
        np.unique(np.asarray(leave, np.int64)),
        np.asarray(moved, np.int64),
        np.asarray(onto, np.int64),
    )
