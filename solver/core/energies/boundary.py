"""Closeness of a trimmed mesh's boundary vertices to the design's boundary curves, sliding
allowed (beyond the paper: the boundary-true meshes of Sec. 2.2.1–2.2.2's "boundary to
boundary").

The closest point c_i on the curves and the curve's unit tangent t_i there are recomputed once
per iteration and held during the step; the residual is the part of v_i − c_i across the curve,

    (I − t_i t_iᵀ) (v_i − c_i)          (three residuals per boundary vertex),

so a vertex is pulled onto the curve but free to slide along it, held back only by a weak
anchor along the curve, ``μ t_i t_iᵀ (v_i − v_i⁰)`` (``v_i⁰`` where the vertex started, μ =
:data:`SLIDE_ANCHOR`): without it the rim vertices of a coarse mesh slide together and whole
columns of faces collapse.
"""

from __future__ import annotations

import numpy as np

from solver.core.curves import SegmentSet
from solver.core.energies.base import Layout, Term, xyz_cols

# how strongly a boundary vertex is held where it started, along the curve, relative to the
# pull onto the curve (a move of 1 along the curve costs what 0.1 across it does)
SLIDE_ANCHOR = 0.1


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

    def update(self, x):
        v = self.layout.vertices(x)[self.vert]
        _, self.closest, seg, _ = self.curves.closest(v)
        t = self.curves.b_of(seg) - self.curves.a_of(seg)
        t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
        tt = t[:, :, None] * t[:, None, :]
        self.projector = np.eye(3)[None] - tt
        self.along = SLIDE_ANCHOR * tt
        if self.hard:
            self.start = v.copy()

    def violation(self, x):
        d, _, _, _ = self.curves.closest(self.layout.vertices(x)[self.vert])
        return d, self.vert

    def evaluate(self, x):
        v = self.layout.vertices(x)[self.vert]
        r = np.einsum("kab,kb->ka", self.projector, v - self.closest) + np.einsum(
            "kab,kb->ka", self.along, v - self.start
        )
        return r.ravel(), (self.projector + self.along).reshape(-1)
