"""Edges that may not shrink past a floor: the vertices of a line stay apart.

Where a family of planes meets a nearly asymptotic direction, the conjugate curves crossing it
bunch up (Sec. 2.2.1: the conjugate angle goes to zero), and the optimiser can meet planar
faces by running vertices together: an edge of zero length, two beams' nodes at one point.
This constraint holds every edge at least ``floor_e`` long (a fraction of its length at the
start), so that the faces there are made planar by leaving the surface a little instead.

The residual of edge e = (a, b) is ``max(0, floor_e² − |v_b − v_a|²) / (2 floor_e)``, about
``floor_e − |v_b − v_a|`` near the floor and 0 above it.  Its violation is the shortfall below
``(1 − BAND) floor_e``: at the kink of the max Gauss–Newton steps back and forth across the
floor, and a holed saddle at 3 planes ended 4e-6 of it short, which is no collapse.  (Aiming
the residual past the floor instead changed the optimiser's path on the lilium roof, where
then no layout of sectors converged.)
"""

from __future__ import annotations

import numpy as np

from solver.core.energies.base import Layout, Term, xyz_cols

BAND = 1e-3


class EdgeSpacing(Term):
    def __init__(self, layout: Layout, edges: np.ndarray, floor: np.ndarray):
        super().__init__(name="spacing", measure="edge shortfall", element="vertex")
        self.layout = layout
        self.e = np.asarray(edges, np.int64)
        self.floor = np.asarray(floor, np.float64)
        k = self.e.shape[0]
        self.n_residuals = k
        r = np.repeat(np.arange(k), 3)
        self.rows = np.concatenate([r, r])
        self.cols = np.concatenate(
            [xyz_cols(0, self.e[:, 0]).ravel(), xyz_cols(0, self.e[:, 1]).ravel()]
        )

    def evaluate(self, x):
        v = self.layout.vertices(x)
        d = v[self.e[:, 1]] - v[self.e[:, 0]]
        short = self.floor**2 - np.einsum("ij,ij->i", d, d)
        active = short > 0
        r = np.where(active, short, 0.0) / (2.0 * self.floor)
        g = np.where(active[:, None], d / self.floor[:, None], 0.0)
        return r, np.concatenate([g.ravel(), (-g).ravel()])

    def violation(self, x):
        v = self.layout.vertices(x)
        length = np.linalg.norm(v[self.e[:, 1]] - v[self.e[:, 0]], axis=1)
        return np.maximum((1.0 - BAND) * self.floor - length, 0.0) / self.floor, self.e[:, 0]
