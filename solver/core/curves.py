"""Closest points on straight segments and the even-odd test against closed loops, in space or
in plan: the design's boundary curves of a trimmed mesh (:mod:`solver.pq.outline`) and the
term that keeps a trimmed mesh's boundary on them (:mod:`solver.core.energies.boundary`)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["SegmentSet", "points_inside"]


class SegmentSet:
    """Closest points on a set of straight segments (in space, or in plan with ``plan=True``).

    Long segments are split so that no piece is longer than ``max_length``; a k-d tree over
    the pieces' midpoints then finds the candidates of each query, which are tested exactly.
    """

    def __init__(self, a: np.ndarray, b: np.ndarray, *, max_length: float, plan: bool = False):
        a = np.asarray(a, np.float64).reshape(-1, 3)
        b = np.asarray(b, np.float64).reshape(-1, 3)
        self.plan = plan
        self.max_length = float(max_length)
        length = np.linalg.norm((b - a)[:, :2] if plan else (b - a), axis=1)
        pieces = np.maximum(1, np.ceil(length / max(max_length, 1e-300)).astype(np.int64))
        seg = np.repeat(np.arange(a.shape[0]), pieces)
        first = np.repeat(np.cumsum(pieces) - pieces, pieces)
        k = np.arange(seg.size) - first
        t0 = (k / pieces[seg])[:, None]
        t1 = ((k + 1) / pieces[seg])[:, None]
        d = b[seg] - a[seg]
        self.a = a[seg] + t0 * d
        self.b = a[seg] + t1 * d
        self.segment = seg  # the input segment each piece belongs to
        self._a_in, self._b_in = a, b
        self.t0 = t0[:, 0]
        self.t1 = t1[:, 0]
        mid = 0.5 * (self.a + self.b)
        self._tree = cKDTree(mid[:, :2] if plan else mid)

    def a_of(self, segment) -> np.ndarray:
        """The start points of input segments."""
        return self._a_in[np.asarray(segment, np.int64)]

    def b_of(self, segment) -> np.ndarray:
        """The end points of input segments."""
        return self._b_in[np.asarray(segment, np.int64)]

    def closest(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(distance, closest point (k, 3), input segment, parameter along it in [0, 1])."""
        p = np.asarray(points, np.float64).reshape(-1, 3)
        if p.shape[0] == 0:
            z = np.zeros(0)
            return z, np.zeros((0, 3)), z.astype(np.int64), z
        n_cand = min(8, self.a.shape[0])
        q = p[:, :2] if self.plan else p
        _, cand = self._tree.query(q, k=n_cand)
        cand = np.asarray(cand).reshape(p.shape[0], n_cand)
        a, b = self.a[cand], self.b[cand]  # (k, c, 3)
        ab = b - a
        ap = p[:, None, :] - a
        if self.plan:
            ab2, ap2 = ab[..., :2], ap[..., :2]
        else:
            ab2, ap2 = ab, ap
        den = np.maximum(np.einsum("kcd,kcd->kc", ab2, ab2), 1e-300)
        t = np.clip(np.einsum("kcd,kcd->kc", ap2, ab2) / den, 0.0, 1.0)
        c = a + t[..., None] * ab
        diff = (p[:, None, :] - c)[..., :2] if self.plan else p[:, None, :] - c
        dist = np.linalg.norm(diff, axis=2)
        best = np.argmin(dist, axis=1)
        rows = np.arange(p.shape[0])
        piece = cand[rows, best]
        tt = t[rows, best]
        param = self.t0[piece] + tt * (self.t1[piece] - self.t0[piece])
        return dist[rows, best], c[rows, best], self.segment[piece], param


def points_inside(points_xy: np.ndarray, loops_xy, *, chunk: int = 2_000_000) -> np.ndarray:
    """Even-odd test of plan points against closed loops (a region with holes), vectorised."""
    p = np.asarray(points_xy, np.float64).reshape(-1, 2)
    a = np.concatenate([np.asarray(lp, np.float64)[:, :2] for lp in loops_xy])
    b = np.concatenate([np.roll(np.asarray(lp, np.float64)[:, :2], -1, axis=0) for lp in loops_xy])
    inside = np.zeros(p.shape[0], bool)
    step = max(1, chunk // max(1, a.shape[0]))
    for s in range(0, p.shape[0], step):
        x = p[s : s + step, 0:1]
        y = p[s : s + step, 1:2]
        straddle = (a[None, :, 1] > y) != (b[None, :, 1] > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = a[None, :, 0] + (y - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / (
                b[None, :, 1] - a[None, :, 1]
            )
        inside[s : s + step] = (np.count_nonzero(straddle & (x < xc), axis=1) % 2) == 1
    return inside
