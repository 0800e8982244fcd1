"""Handle vertices pulled toward target positions (shape editing, paper Figs. 18–20).

Residuals v_h − target_h; the weight sets how hard the pull is against the constraints.
"""

from __future__ import annotations

import numpy as np

from solver.core.energies.base import Layout, Term, xyz_cols


class Handles(Term):
    def __init__(self, layout: Layout, vertices: np.ndarray, targets: np.ndarray):
        super().__init__(name="handle", constraint=False)
        self.layout = layout
        self.vert = np.asarray(vertices, np.int64)
        self.targets = np.asarray(targets, np.float64).reshape(-1, 3)
        k = self.vert.size
        self.n_residuals = 3 * k
        self.rows = np.arange(3 * k)
        self.cols = xyz_cols(0, self.vert).ravel()
        self._vals = np.ones(3 * k)

    def evaluate(self, x):
        return (self.layout.vertices(x)[self.vert] - self.targets).ravel(), self._vals
