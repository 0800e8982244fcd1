"""Closeness of a trimmed mesh's boundary vertices to the design's boundary curves, sliding
allowed (beyond the paper: the boundary-true meshes of Sec. 2.2.1–2.2.2's "boundary to
boundary").

The closest point c_i on the curves and the curve's unit tangent t_i there are recomputed once
per iteration and held during the step; the residual is the part of v_i − c_i across the curve,

    (I − t_i t_iᵀ) (v_i − c_i)          (three residuals per boundary vertex),

so a vertex is pulled onto the curve but free to slide along it (past the end of a segment,
where c_i is that end, the whole of v_i − c_i), held back only by a weak
anchor along the curve, ``μ t_i t_iᵀ (v_i − v_i⁰)`` (``v_i⁰`` where the vertex started, μ =
:data:`SLIDE_ANCHOR`): without it the rim vertices of a coarse mesh slide together and whole
columns of faces collapse.

With the curves' corners given (:func:`curve_sides`), c_i is the closest point on the side the
vertex started on, between two corners: a vertex beside a re-entrant corner (a courtyard's)
would otherwise slide round it onto the next wall, and its faces then cover the courtyard
(measured: the courtyard vault handed over without its forces, 24 planes, a wall point 0.26 m
past the corner (4, 3), the boundary 0.76 % of the diagonal off the courtyard).
"""

from __future__ import annotations

import numpy as np

from solver.core.curves import SegmentSet
from solver.core.energies.base import Layout, Term, xyz_cols

# how strongly a boundary vertex is held where it started, along the curve, relative to the
# pull onto the curve (a move of 1 along the curve costs what 0.1 across it does)
SLIDE_ANCHOR = 0.1


def curve_sides(lengths, corners) -> np.ndarray | None:
    """The side of each segment of closed curves of ``lengths`` points (segment ``j`` of a
    curve runs from its point ``j`` to ``j + 1``), the sides running from one corner to the
    next (``corners[k]``: point indices of curve ``k``; a curve without corners is one side).
    None without corners."""
    if not corners or not any(len(c) for c in corners):
        return None
    sides, first = [], 0
    for n, c in zip(lengths, corners, strict=True):
        c = np.unique(np.asarray(c, np.int64))
        if c.size == 0:
            sides.append(np.full(int(n), first, np.int64))
            first += 1
            continue
        # segments before the first corner belong to the side that ends there (the last)
        side = np.searchsorted(c, np.arange(int(n)), side="right") - 1
        sides.append(first + np.mod(side, c.size))
        first += c.size
    return np.concatenate(sides)


class BoundaryCurve(Term):
    """See the module docstring.  With ``hard`` the vertices must end on the curves (a hard
    constraint, measured as the distance off them in the layout's units, mean edge lengths):
    the anchor then holds each step, not the whole run, where it started (the supports of a
    PP+F mesh slide along their walls as far as the planes need)."""

    def __init__(
        self,
        layout: Layout,
        curves: SegmentSet,
        vertices: np.ndarray,
        start: np.ndarray,
        *,
        hard: bool = False,
        sides: np.ndarray | None = None,
    ):
        super().__init__(
            name="boundary",
            constraint=hard,
            measure="distance off the boundary" if hard else "",
            element="vertex" if hard else "",
        )
        self.hard = hard
        self.layout = layout
        self.curves = curves
        self.vert = np.asarray(vertices, np.int64)
        k = self.vert.size
        self.n_residuals = 3 * k
        # residual row 3i + a depends on x, y, z of vertex i: a dense 3 x 3 block per vertex
        self.rows = np.repeat(np.arange(3 * k), 3)
        self.cols = np.repeat(xyz_cols(0, self.vert), 3, axis=0).ravel()
        self.closest = np.zeros((k, 3))
        self.start = np.asarray(start, np.float64).reshape(k, 3).copy()
        self.projector = np.repeat(np.eye(3)[None], k, axis=0)
        self.along = np.zeros((k, 3, 3))
        # each vertex's side of the curves (the one of its closest segment at the start), and
        # each side's segments on their own, to find the closest point on a vertex's own side
        self.sides = None if sides is None else np.asarray(sides, np.int64)
        if self.sides is not None:
            _, _, seg, _ = curves.closest(self.start)
            self.own = self.sides[seg]
            self.side_sets = {}
            for side in np.unique(self.own):
                segs = np.flatnonzero(self.sides == side)
                self.side_sets[int(side)] = (
                    segs,
                    SegmentSet(
                        curves.a_of(segs),
                        curves.b_of(segs),
                        max_length=curves.max_length,
                        plan=curves.plan,
                    ),
                )

    def _closest(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(distance, closest point, segment) of each vertex on its own side."""
        d, c, seg, _ = self.curves.closest(v)
        if self.sides is None:
            return d, c, seg
        off = np.flatnonzero(self.sides[seg] != self.own)
        for side in np.unique(self.own[off]):
            mine = off[self.own[off] == side]
            segs, own_set = self.side_sets[int(side)]
            d[mine], c[mine], local, _ = own_set.closest(v[mine])
            seg[mine] = segs[local]
        return d, c, seg

    def update(self, x):
        v = self.layout.vertices(x)[self.vert]
        _, self.closest, seg = self._closest(v)
        t = self.curves.b_of(seg) - self.curves.a_of(seg)
        t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
        tt = t[:, :, None] * t[:, None, :]
        self.projector = np.eye(3)[None] - tt
        # past the end of its segment (beyond a corner of the curve, or of its side) the
        # closest point is that end: the vertex is pulled onto it whole, not only across the
        # segment's line, along which it would otherwise stay off the curve unseen
        beyond = np.abs(np.einsum("kd,kd->k", v - self.closest, t)) > 1e-9
        self.projector[beyond] = np.eye(3)
        self.along = SLIDE_ANCHOR * tt
        if self.hard:
            self.start = v.copy()

    def violation(self, x):
        d, _, _ = self._closest(self.layout.vertices(x)[self.vert])
        return d, self.vert

    def evaluate(self, x):
        v = self.layout.vertices(x)[self.vert]
        r = np.einsum("kab,kb->ka", self.projector, v - self.closest) + np.einsum(
            "kab,kb->ka", self.along, v - self.start
        )
        return r.ravel(), (self.projector + self.along).reshape(-1)
